//! `dpend classify`.

use crate::args::{IntegratorArg, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::UsageError;
use crate::error::{note, say};
use crate::scenario::{layered, start_warnings};
use clap::Args;
use dpend::analysis::classify::{classify, ClassifyOptions};
use dpend::analysis::AnalysisError;
use serde_json::json;

/// The output of a command whose normal output is text for people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TextFormat {
    /// Lines for people.
    Text,
    /// One JSON document.
    Json,
}

/// `dpend classify`.
#[derive(Debug, Args)]
pub struct ClassifyArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// End time: the length of the orbit (and the Lyapunov averaging time), s, >= 20 [default: 500]. (Also `--duration`.)
    #[arg(long, alias = "duration")]
    pub t_end: Option<f64>,
    /// Integrator: dopri5 or dop853 [default: dop853]. (Also `--integrator`.)
    #[arg(long, alias = "integrator", value_enum)]
    pub method: Option<IntegratorArg>,
    /// Relative tolerance [default: 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance [default: 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Output format: the verdict and its reasons as text, or everything as JSON.
    #[arg(long, value_enum, default_value_t = TextFormat::Text)]
    pub format: TextFormat,
    /// The old spelling of --format json.
    #[arg(long, hide = true)]
    pub json: bool,
}

/// `dpend classify`: the verdict on stdout, then the evidence, one line each.
pub fn run(args: &ClassifyArgs) -> anyhow::Result<()> {
    let solver = SolverArgs {
        method: args.method.map(|m| match m {
            IntegratorArg::Dopri5 => MethodArg::Dopri5,
            IntegratorArg::Dop853 => MethodArg::Dop853,
        }),
        rtol: args.rtol,
        atol: args.atol,
        ..SolverArgs::default()
    };
    let l = layered(&args.scenario.sources(&solver))?;
    l.require_free("classify")?;
    let p = l.pendulum()?;
    let y0 = l.initial_state(&p)?;
    for w in l
        .model_warnings(&p, Some("classify"))
        .into_iter()
        .chain(start_warnings(&p, &y0, l.preset_name()))
    {
        note!("warning: {w}");
    }
    let opts = ClassifyOptions {
        duration: args.t_end.unwrap_or(ClassifyOptions::default().duration),
        integrator: l.integrator(1e-10)?,
        ..ClassifyOptions::default()
    };
    let c = classify(&p, y0, &opts).map_err(|e| match e {
        AnalysisError::InvalidOption { .. } => anyhow::Error::from(UsageError(e.to_string())),
        other => other.into(),
    })?;
    if args.json || args.format == TextFormat::Json {
        let e = &c.evidence;
        let v = json!({
            "motion": c.motion.name(),
            "initial": y0,
            "duration": opts.duration,
            "evidence": {
                "lyapunov": e.lyapunov, "lyapunov_uncertainty": e.lyapunov_uncertainty,
                "lyapunov_half": e.lyapunov_half, "crossings": e.crossings,
                "occupied_boxes": e.occupied_boxes, "section_dimension": e.section_dimension,
                "spectral_concentration": e.spectral_concentration,
                "peaks_hz": e.peaks.iter().map(|p| p.freq).collect::<Vec<_>>(),
            },
            "reasons": c.reasons,
        });
        say!("{v}");
    } else {
        say!("{}", c.motion.name());
        for r in &c.reasons {
            say!("  - {r}");
        }
    }
    Ok(())
}
