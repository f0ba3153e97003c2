//! `dpend lyapunov`.

use crate::args::{Format, IntegratorArg, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::note;
use crate::error::{Num, UsageError};
use crate::output::with_exporter;
use crate::scenario::{layered, start_warnings};
use clap::{Args, ValueEnum};
use dpend::analysis::lyapunov::{
    largest_exponent, separation, spectrum, BenettinOptions, FitRange, SeparationOptions,
    SpectrumOptions,
};
use serde_json::json;
use std::path::PathBuf;

/// The Lyapunov estimators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum LyapunovMethod {
    /// Largest exponent by two-trajectory renormalisation (Benettin et al. 1980).
    #[default]
    Benettin,
    /// The paper's method: slope of ln(separation) of two close trajectories, fitted over the growth region.
    Separation,
    /// All four exponents from the variational equations with QR re-orthonormalisation.
    Spectrum,
}

/// `dpend lyapunov`.
#[derive(Debug, Args)]
pub struct LyapunovArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Estimator.
    #[arg(long, value_enum)]
    pub estimator: Option<LyapunovMethod>,
    /// Integrator: dopri5 or dop853 [default: dop853].
    #[arg(long, value_name = "METHOD", value_parser = parse_method)]
    pub method: Option<MethodOrEstimator>,
    /// The old spelling of the integrator's --method.
    #[arg(long, value_enum, hide = true)]
    pub integrator: Option<IntegratorArg>,
    /// Relative tolerance, in (0, 1) [default: 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, >= 0 [default: 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// End time of the integration, s, > 0: the transient plus the averaging time (benettin, spectrum), or the length of the separation series [default: 1010 = 10 + 1000; separation: 30].
    #[arg(long)]
    pub t_end: Option<f64>,
    /// The averaging time after the transient (benettin, spectrum), s: the old spelling, t_end = transient + duration.
    #[arg(long, hide = true, conflicts_with = "t_end")]
    pub duration: Option<f64>,
    /// Time discarded before averaging, s, >= 0 (benettin, spectrum) [default: 10].
    #[arg(long)]
    pub transient: Option<f64>,
    /// Renormalisation interval, s, > 0 (benettin, spectrum) [default: 1].
    #[arg(long)]
    pub tau: Option<f64>,
    /// Initial separation, in (0, 1) (benettin, separation) [default: 1e-8].
    #[arg(long)]
    pub d0: Option<f64>,
    /// Blocks for the uncertainty (standard error over blocks), >= 2 (benettin, spectrum) [default: 10].
    #[arg(long)]
    pub segments: Option<usize>,
    /// Spacing of the separation series, s, > 0 (separation) [default: 0.01].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Fit range FROM:TO in s (separation) [default: the detected growth region].
    #[arg(long, value_name = "FROM:TO")]
    pub fit: Option<String>,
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

/// `--method`: an integrator, or (the old spelling) an estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodOrEstimator {
    /// dopri5 or dop853.
    Integrator(IntegratorArg),
    /// benettin, separation or spectrum (now `--estimator`).
    Estimator(LyapunovMethod),
}

fn parse_method(s: &str) -> Result<MethodOrEstimator, String> {
    if let Ok(m) = IntegratorArg::from_str(s, false) {
        return Ok(MethodOrEstimator::Integrator(m));
    }
    LyapunovMethod::from_str(s, false)
        .map(MethodOrEstimator::Estimator)
        .map_err(|_| {
            format!("`{s}` is not an integrator (dopri5, dop853); the estimators (benettin, separation, spectrum) take --estimator")
        })
}

/// The averaging time of benettin and spectrum: `t_end − transient`, or the
/// old `--duration`, or `default`.
fn averaging(args: &LyapunovArgs, transient: f64, default: f64) -> Result<f64, UsageError> {
    match args.t_end {
        Some(t) if t.is_finite() && t - transient > 0.0 => Ok(t - transient),
        Some(t) => Err(UsageError(format!(
            "invalid value for `t_end`: {} (must be finite and exceed the transient, {} s)",
            Num(t),
            Num(transient)
        ))),
        None => Ok(args.duration.unwrap_or(default)),
    }
}

impl LyapunovMethod {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LyapunovMethod::Benettin => "benettin",
            LyapunovMethod::Separation => "separation",
            LyapunovMethod::Spectrum => "spectrum",
        }
    }
}

fn not_for(names: &[(&str, bool)], method: &str) -> Result<(), UsageError> {
    for (name, given) in names {
        if *given {
            return Err(UsageError(format!(
                "`{name}` does not apply to --estimator {method}"
            )));
        }
    }
    Ok(())
}

/// `dpend lyapunov`.
pub fn lyapunov(args: &LyapunovArgs) -> anyhow::Result<()> {
    let (estimator, integrator_arg) = match args.method {
        Some(MethodOrEstimator::Estimator(e)) => {
            if args.estimator.is_some_and(|x| x != e) {
                return Err(UsageError(format!(
                    "--method {} (the old spelling of --estimator) contradicts --estimator",
                    e.name()
                ))
                .into());
            }
            (e, args.integrator)
        }
        Some(MethodOrEstimator::Integrator(i)) => {
            if args.integrator.is_some_and(|x| x != i) {
                return Err(UsageError(
                    "--integrator (the old spelling of --method) contradicts --method".into(),
                )
                .into());
            }
            (args.estimator.unwrap_or_default(), Some(i))
        }
        None => (args.estimator.unwrap_or_default(), args.integrator),
    };
    if let Some(d0) = args.d0 {
        if !(d0 > 0.0 && d0 < 1.0) {
            return Err(UsageError(format!(
                "invalid value for `d0`: {} (must be in (0, 1): a separation much smaller than the motion)",
                Num(d0)
            ))
            .into());
        }
    }
    let solver = SolverArgs {
        method: integrator_arg.map(|m| match m {
            IntegratorArg::Dopri5 => MethodArg::Dopri5,
            IntegratorArg::Dop853 => MethodArg::Dop853,
        }),
        rtol: args.rtol,
        atol: args.atol,
        ..SolverArgs::default()
    };
    let l = layered(&args.scenario.sources(&solver))?;
    l.require_free("lyapunov")?;
    let p = l.pendulum()?;
    let y0 = l.initial_state(&p)?;
    let integrator = l.integrator(1e-10)?;
    if !args.quiet {
        for w in l
            .model_warnings(&p, Some("lyapunov"))
            .into_iter()
            .chain(start_warnings(&p, &y0, l.preset_name()))
        {
            note!("warning: {w}");
        }
    }
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    crate::scenario::add_rig_json(&mut model, &p, l.rig());
    let mut meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": l.preset_name(),
        "model": model,
        "initial": {"theta1": y0[0], "theta2": y0[1], "p1": y0[2], "p2": y0[3]},
        "integrator": {"method": integrator.method.name(), "rtol": integrator.rtol, "atol": integrator.atol},
        "units": "exponents in 1/s",
    });
    match estimator {
        LyapunovMethod::Benettin => {
            not_for(
                &[("dt", args.dt.is_some()), ("fit", args.fit.is_some())],
                "benettin",
            )?;
            let d = BenettinOptions::default();
            let opts = BenettinOptions {
                d0: args.d0.unwrap_or(d.d0),
                tau: args.tau.unwrap_or(d.tau),
                transient: args.transient.unwrap_or(d.transient),
                duration: averaging(args, args.transient.unwrap_or(d.transient), d.duration)?,
                segments: args.segments.unwrap_or(d.segments),
                direction: None,
                integrator,
            };
            meta["estimator"] = json!({"method": "benettin", "d0": opts.d0, "tau": opts.tau,
                "transient": opts.transient, "duration": opts.duration, "segments": opts.segments});
            let r = largest_exponent(&p, 0.0, y0, &opts).map_err(crate::error::analysis_error)?;
            let summary = json!({"exponent": r.exponent, "uncertainty": r.uncertainty,
                "segment_exponents": r.segment_exponents, "averaging_time": r.averaging_time,
                "evaluations": r.stats.n_eval});
            with_exporter(args.format, args.output.as_deref(), |exp| {
                exp.begin(&meta, &["t", "lambda1"])?;
                for (t, lam) in &r.history {
                    exp.row(&[*t, *lam])?;
                }
                exp.end(&summary)?;
                Ok(())
            })?;
            if !args.quiet {
                note!(
                    "largest Lyapunov exponent (Benettin): {:.6} ± {:.6} 1/s over {} s after a {} s transient ({} evaluations)",
                    r.exponent, r.uncertainty, r.averaging_time, opts.transient, r.stats.n_eval
                );
            }
        }
        LyapunovMethod::Separation => {
            not_for(
                &[
                    ("tau", args.tau.is_some()),
                    ("transient", args.transient.is_some()),
                    ("segments", args.segments.is_some()),
                ],
                "separation",
            )?;
            let d = SeparationOptions::default();
            let fit = match &args.fit {
                None => d.fit,
                Some(text) => {
                    let bad = || UsageError(format!("`fit` = {text}: expected FROM:TO (seconds)"));
                    let (a, b) = text.split_once(':').ok_or_else(bad)?;
                    FitRange::Between {
                        from: a.trim().parse().map_err(|_| bad())?,
                        to: b.trim().parse().map_err(|_| bad())?,
                    }
                }
            };
            let opts = SeparationOptions {
                d0: args.d0.unwrap_or(d.d0),
                duration: args.t_end.or(args.duration).unwrap_or(d.duration),
                dt: args.dt.unwrap_or(d.dt),
                fit,
                direction: None,
                integrator,
            };
            // The series (t, ln d) and the fit's copy of it.
            crate::error::check_memory(opts.duration / opts.dt + 1.0, 64.0, "`--t-end` / `--dt`")?;
            meta["estimator"] = json!({"method": "separation", "d0": opts.d0, "duration": opts.duration, "dt": opts.dt});
            let r = separation(&p, 0.0, y0, &opts).map_err(crate::error::analysis_error)?;
            let f = &r.fit;
            let summary = json!({"slope": f.slope, "stderr": f.stderr,
                "stderr_means": "the standard error of the least-squares slope over the fit region; not the exponent's uncertainty",
                "intercept": f.intercept,
                "fit_from": f.from, "fit_to": f.to, "fit_points": f.n_points, "evaluations": r.stats.n_eval});
            with_exporter(args.format, args.output.as_deref(), |exp| {
                exp.begin(&meta, &["t", "ln_d"])?;
                for (t, v) in r.t.iter().zip(&r.ln_d) {
                    exp.row(&[*t, *v])?;
                }
                exp.end(&summary)?;
                Ok(())
            })?;
            if !args.quiet {
                note!(
                    "separation growth rate (the paper's §5.4 fit of ln d over t in [{:.3}, {:.3}] s, {} points): {:.6} 1/s; \
                     standard error of the fitted slope {:.6} 1/s (the scatter of the points about the line, \
                     not the exponent's uncertainty: that is dominated by the choice of --fit and --d0; \
                     --estimator benettin gives an exponent with an uncertainty)",
                    f.from, f.to, f.n_points, f.slope, f.stderr
                );
            }
        }
        LyapunovMethod::Spectrum => {
            not_for(
                &[
                    ("d0", args.d0.is_some()),
                    ("dt", args.dt.is_some()),
                    ("fit", args.fit.is_some()),
                ],
                "spectrum",
            )?;
            let d = SpectrumOptions::default();
            let opts = SpectrumOptions {
                tau: args.tau.unwrap_or(d.tau),
                transient: args.transient.unwrap_or(d.transient),
                duration: averaging(args, args.transient.unwrap_or(d.transient), d.duration)?,
                segments: args.segments.unwrap_or(d.segments),
                integrator,
                parallel: d.parallel,
            };
            meta["estimator"] = json!({"method": "spectrum", "tau": opts.tau, "transient": opts.transient,
                "duration": opts.duration, "segments": opts.segments});
            let r = spectrum(&p, 0.0, y0, &opts).map_err(crate::error::analysis_error)?;
            let summary = json!({"exponents": r.exponents, "uncertainty": r.uncertainty, "sum": r.sum,
                "sum_uncertainty": r.sum_uncertainty, "averaging_time": r.averaging_time,
                "evaluations": r.stats.n_eval});
            with_exporter(args.format, args.output.as_deref(), |exp| {
                exp.begin(&meta, &["t", "lambda1", "lambda2", "lambda3", "lambda4"])?;
                for (t, l) in &r.history {
                    exp.row(&[*t, l[0], l[1], l[2], l[3]])?;
                }
                exp.end(&summary)?;
                Ok(())
            })?;
            if !args.quiet {
                let parts: Vec<String> = r
                    .exponents
                    .iter()
                    .zip(&r.uncertainty)
                    .map(|(l, u)| format!("{l:.5} ± {u:.5}"))
                    .collect();
                note!(
                    "Lyapunov spectrum: {} (sum {:.3e} ± {:.1e}) 1/s over {} s ({} evaluations)",
                    parts.join(", "),
                    r.sum,
                    r.sum_uncertainty,
                    r.averaging_time,
                    r.stats.n_eval
                );
            }
        }
    }
    Ok(())
}
