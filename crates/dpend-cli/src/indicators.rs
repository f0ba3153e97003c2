//! `dpend indicators`: MEGNO, FLI, SALI, GALI and the 0–1 test of one orbit
//! (`docs/indicators.md`).

use crate::args::{Format, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::{note, UsageError};
use crate::output::with_exporter;
use crate::scenario::{layered, start_warnings};
use clap::{Args, ValueEnum};
use dpend::analysis::lyapunov::{indicators, IndicatorOptions};
use dpend::analysis::zero_one::{zero_one_test, ZeroOneOptions};
use serde_json::json;
use std::path::PathBuf;

/// The observable of the 0–1 test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Observable {
    /// sin θ1.
    SinTheta1,
    /// sin θ2.
    #[default]
    SinTheta2,
    /// The momentum p1.
    P1,
    /// The momentum p2.
    P2,
}

impl Observable {
    fn name(self) -> &'static str {
        match self {
            Observable::SinTheta1 => "sin-theta1",
            Observable::SinTheta2 => "sin-theta2",
            Observable::P1 => "p1",
            Observable::P2 => "p2",
        }
    }
    fn of(self, y: &[f64; 4]) -> f64 {
        match self {
            Observable::SinTheta1 => y[0].sin(),
            Observable::SinTheta2 => y[1].sin(),
            Observable::P1 => y[2],
            Observable::P2 => y[3],
        }
    }
}

/// `dpend indicators`.
#[derive(Debug, Args)]
pub struct IndicatorsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Integrator: dopri5 or dop853 [default: dop853].
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Relative tolerance, in (0, 1) [default: 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, >= 0 [default: 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Integration time, s, > 0 [default: 200].
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Sample and renormalisation interval, s, > 0 and <= t_end [default: 0.5].
    #[arg(long)]
    pub tau: Option<f64>,
    /// SALI and GALI are followed down to this value, in (0, 1) [default: 1e-14].
    #[arg(long)]
    pub floor: Option<f64>,
    /// Seed of the random initial deviation vectors [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Observable of the 0–1 test, sampled every tau.
    #[arg(long, value_enum, default_value_t = Observable::SinTheta2)]
    pub observable: Observable,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `dpend indicators`.
pub fn run(args: &IndicatorsArgs) -> anyhow::Result<()> {
    let solver = SolverArgs {
        method: args.method,
        rtol: args.rtol,
        atol: args.atol,
        ..SolverArgs::default()
    };
    let l = layered(&args.scenario.sources(&solver))?;
    l.require_free("indicators")?;
    let p = l.pendulum()?;
    let y0 = l.initial_state(&p)?;
    if let Some(t) = args.t_end {
        if !(t.is_finite() && t > 0.0) {
            return Err(UsageError(format!(
                "invalid value for `t_end`: {} (must be a finite number > 0)",
                crate::error::Num(t)
            ))
            .into());
        }
    }
    let d = IndicatorOptions::default();
    let opts = IndicatorOptions {
        duration: args.t_end.unwrap_or(d.duration),
        tau: args.tau.unwrap_or(d.tau),
        floor: args.floor.unwrap_or(d.floor),
        seed: args.seed.unwrap_or(d.seed),
        integrator: l.integrator(1e-10)?,
    };
    if let (Some(t), Some(tau)) = (args.t_end, args.tau) {
        if t.is_finite() && tau > 0.0 {
            crate::error::check_memory(t / tau + 1.0, 128.0, "`--t-end` / `--tau`")?;
        }
    }
    if !args.quiet {
        for w in l
            .model_warnings(&p, Some("indicators"))
            .into_iter()
            .chain(start_warnings(&p, &y0, l.preset_name()))
        {
            note!("warning: {w}");
        }
    }
    let r = indicators(&p, 0.0, y0, &opts).map_err(crate::error::analysis_error)?;
    let series: Vec<f64> = r
        .history
        .iter()
        .skip(1)
        .map(|s| args.observable.of(&s.y))
        .collect();
    // The 0–1 test needs 100 samples; fewer: reported as not run.
    let zo = if series.len() >= 100 {
        Some(
            zero_one_test(&series, &ZeroOneOptions::default())
                .map_err(crate::error::analysis_error)?,
        )
    } else {
        None
    };
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    crate::scenario::add_rig_json(&mut model, &p, l.rig());
    let meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": l.preset_name(),
        "model": model,
        "initial": {"theta1": y0[0], "theta2": y0[1], "p1": y0[2], "p2": y0[3]},
        "integrator": {"method": opts.integrator.method.name(), "rtol": opts.integrator.rtol, "atol": opts.integrator.atol},
        "indicators": {"duration": opts.duration, "tau": opts.tau, "floor": opts.floor, "seed": opts.seed,
            "zero_one_observable": args.observable.name()},
    });
    let last = r.last;
    let summary = json!({
        "megno": last.megno, "mean_megno": last.mean_megno, "fli": last.fli,
        "sali": last.sali, "sali_floor_time": r.sali_floor_time,
        "gali": last.gali, "gali_floor_time": r.gali_floor_time,
        "zero_one_k": zo.as_ref().map(|z| z.k), "zero_one_samples": series.len(),
        "evaluations": r.stats.n_eval,
    });
    with_exporter(args.format, args.output.as_deref(), |exp| {
        exp.begin(
            &meta,
            &[
                "t",
                "megno",
                "mean_megno",
                "ln_norm",
                "fli",
                "sali",
                "gali2",
                "gali3",
                "gali4",
            ],
        )?;
        for s in &r.history {
            exp.row(&[
                s.t,
                s.megno,
                s.mean_megno,
                s.ln_norm,
                s.fli,
                s.sali,
                s.gali[0],
                s.gali[1],
                s.gali[2],
            ])?;
        }
        exp.end(&summary)?;
        Ok(())
    })?;
    if !args.quiet {
        let floor = |t: Option<f64>| match t {
            Some(t) => format!(" (below {:e} from t = {t} s)", opts.floor),
            None => String::new(),
        };
        note!(
            "MEGNO <Y> = {:.4} (2: quasi-periodic, 0: stable periodic, growing like λ1 t/2: chaotic); FLI = {:.4}; \
             SALI = {:.3e}{}; GALI_2..4 = {:.3e}{}, {:.3e}{}, {:.3e}{} at t = {} s ({} evaluations)",
            last.mean_megno,
            last.fli,
            last.sali,
            floor(r.sali_floor_time),
            last.gali[0],
            floor(r.gali_floor_time[0]),
            last.gali[1],
            floor(r.gali_floor_time[1]),
            last.gali[2],
            floor(r.gali_floor_time[2]),
            last.t,
            r.stats.n_eval
        );
        match &zo {
            Some(z) => note!(
                "0–1 test on {} every {} s ({} samples): K = {:.3} (0 regular, 1 chaotic)",
                args.observable.name(),
                opts.tau,
                series.len(),
                z.k
            ),
            None => note!(
                "0–1 test not run: {} samples (it needs 100: a longer --t-end or a shorter --tau)",
                series.len()
            ),
        }
    }
    Ok(())
}
