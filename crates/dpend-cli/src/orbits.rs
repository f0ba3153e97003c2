//! `dpend orbits`: periodic orbits at a fixed energy — one from a seed, a
//! search over a grid of seeds, or a family continued in the energy
//! (`docs/orbits.md`).

use crate::args::{Format, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::{note, UsageError};
use crate::output::{row, with_exporter, COLUMNS};
use crate::poincare::range;
use crate::scenario::layered;
use clap::Args;
use dpend::analysis::orbits::{
    continue_orbit, find_periodic_orbit, search_periodic_orbits, Continuation, OrbitOptions,
    PeriodicOrbit, Stability,
};
use dpend::analysis::poincare::seed_grid;
use dpend::analysis::AnalysisError;
use dpend::models::Pendulum;
use dpend::ode::Output;
use serde_json::{json, Value};
use std::ops::ControlFlow;
use std::path::PathBuf;

/// `dpend orbits`.
#[derive(Debug, Args)]
pub struct OrbitsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// The energy of the orbits, J (required).
    #[arg(long)]
    pub energy: Option<f64>,
    /// One orbit near this point (θ1, ω1) of the section θ2 = 0, ω2 > 0 (rad, rad/s; degrees with --degrees).
    #[arg(long, value_name = "THETA1,OMEGA1", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// Search: seed angles θ1 FROM:TO:N (with --seed-omega).
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_angle: Option<String>,
    /// Search: seed angular velocities ω1 FROM:TO:N (with --seed-angle).
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_omega: Option<String>,
    /// Returns to the section per period (period-k orbits), 1..=1000 [default: 1].
    #[arg(long)]
    pub returns: Option<usize>,
    /// Continue the orbit from --seed in the energy to this one, J: the family and its bifurcations.
    #[arg(long, value_name = "ENERGY")]
    pub continue_to: Option<f64>,
    /// First energy step of the continuation, J, > 0 [default: 0.1].
    #[arg(long)]
    pub step: Option<f64>,
    /// Largest energy step of the continuation, J, >= step [default: 1].
    #[arg(long)]
    pub max_step: Option<f64>,
    /// Newton's tolerance on the section coordinates, in (0, 1) [default: 1e-10].
    #[arg(long)]
    pub tol: Option<f64>,
    /// Longest wait for the returns, s, > 0 [default: 500].
    #[arg(long)]
    pub t_max: Option<f64>,
    /// Integrator of the flow and its monodromy: dopri5 or dop853 [default: dop853].
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Relative tolerance, in (0, 1) [default: 1e-12].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, >= 0 [default: 1e-12].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Sample spacing of the orbit's trajectory (one orbit), s, > 0 [default: 0.01].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// 1 elliptic, −1 hyperbolic, −2 inverse hyperbolic, 0 parabolic.
fn code(s: Stability) -> f64 {
    match s {
        Stability::Elliptic => 1.0,
        Stability::Hyperbolic => -1.0,
        Stability::InverseHyperbolic => -2.0,
        Stability::Parabolic => 0.0,
    }
}

/// An orbit for the JSON summary.
pub fn orbit_json(o: &PeriodicOrbit) -> Value {
    json!({
        "energy": o.energy, "period": o.period, "returns": o.returns,
        "state": {"theta1": o.state[0], "theta2": o.state[1], "p1": o.state[2], "p2": o.state[3]},
        "section_points": o.section_points,
        "trace": o.dp[0][0] + o.dp[1][1], "dp": o.dp,
        "multipliers": o.multipliers.map(|(re, im)| json!({"re": re, "im": im})),
        "stability": o.stability.name(), "residual": o.residual, "iterations": o.iterations,
        "monodromy": o.monodromy,
    })
}

fn describe(o: &PeriodicOrbit) -> String {
    let (l, _) = o.multipliers[0];
    let mult = if o.multipliers[0].1 != 0.0 {
        let phi = o.multipliers[0].1.atan2(o.multipliers[0].0);
        format!("multipliers e^(±i {phi:.6})")
    } else {
        format!("multipliers {l:.6}, {:.6}", o.multipliers[1].0)
    };
    format!(
        "period {:.10} s ({} return{}), {} ({mult}, tr DP = {:.6}), at θ1 = {:.8}, ω1 = {:.8}; residual {:.1e} after {} Newton iteration{}",
        o.period,
        o.returns,
        if o.returns == 1 { "" } else { "s" },
        o.stability.name(),
        o.dp[0][0] + o.dp[1][1],
        o.section_points[0][0],
        o.section_points[0][1],
        o.residual,
        o.iterations,
        if o.iterations == 1 { "" } else { "s" }
    )
}

/// `dpend orbits`.
pub fn run(args: &OrbitsArgs) -> anyhow::Result<()> {
    let Some(energy) = args.energy else {
        return Err(UsageError(
            "`dpend orbits` needs --energy (the orbits' energy, J) and --seed THETA1,OMEGA1 or --seed-angle and --seed-omega".into(),
        )
        .into());
    };
    if !energy.is_finite() {
        return Err(UsageError(format!(
            "invalid value for `energy`: {energy} (must be finite)"
        ))
        .into());
    }
    let grid = args.seed_angle.is_some() || args.seed_omega.is_some();
    match (&args.seed, grid) {
        (Some(_), true) => {
            return Err(UsageError(
                "--seed (one orbit) and --seed-angle/--seed-omega (a search) exclude each other"
                    .into(),
            )
            .into())
        }
        (None, false) => {
            return Err(UsageError(
                "give --seed THETA1,OMEGA1 (one orbit) or --seed-angle and --seed-omega (a search)"
                    .into(),
            )
            .into())
        }
        _ => {}
    }
    if args.continue_to.is_some() && grid {
        return Err(UsageError("--continue-to continues the orbit of one --seed".into()).into());
    }
    if let Some(dt) = args.dt {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(UsageError(format!(
                "invalid value for `dt`: {dt} (must be a finite number > 0)"
            ))
            .into());
        }
    }
    let solver = SolverArgs {
        method: args.method,
        rtol: args.rtol,
        atol: args.atol,
        ..SolverArgs::default()
    };
    let l = layered(&args.scenario.sources(&solver))?;
    l.require_free("orbits")?;
    let p = l.pendulum()?;
    let d = OrbitOptions::default();
    let opts = OrbitOptions {
        returns: args.returns.unwrap_or(d.returns),
        tol: args.tol.unwrap_or(d.tol),
        max_iterations: d.max_iterations,
        t_max: args.t_max.unwrap_or(d.t_max),
        integrator: l.integrator(1e-12)?,
    };
    let deg = if args.scenario.state.degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    crate::scenario::add_rig_json(&mut model, &p, l.rig());
    let mut meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "model": model,
        "energy": energy,
        "section": "theta2 = 0 (mod 2 pi), omega2 > 0; points (theta1, omega1)",
        "returns": opts.returns, "tol": opts.tol, "t_max": opts.t_max,
        "integrator": {"method": opts.integrator.method.name(), "rtol": opts.integrator.rtol, "atol": opts.integrator.atol},
    });
    if grid {
        let (ra, na) = range(
            "seed-angle",
            args.seed_angle.as_deref().unwrap_or("-3:3:16"),
            deg,
        )?;
        let (rw, nw) = range(
            "seed-omega",
            args.seed_omega.as_deref().unwrap_or("-6:6:16"),
            deg,
        )?;
        let seeds = seed_grid(ra, na, rw, nw).map_err(crate::error::analysis_error)?;
        meta["seeds"] = json!({"angle": [ra[0], ra[1], na], "omega": [rw[0], rw[1], nw]});
        let found = search_periodic_orbits(&p, energy, &seeds, &opts)
            .map_err(crate::error::analysis_error)?;
        let summary = json!({"orbits": found.iter().map(orbit_json).collect::<Vec<_>>(), "seeds": seeds.len()});
        with_exporter(args.format, args.output.as_deref(), |exp| {
            exp.begin(
                &meta,
                &[
                    "orbit",
                    "period",
                    "returns",
                    "theta1",
                    "omega1",
                    "trace",
                    "stability",
                    "residual",
                ],
            )?;
            for (i, o) in found.iter().enumerate() {
                for pt in &o.section_points {
                    exp.row(&[
                        i as f64,
                        o.period,
                        o.returns as f64,
                        pt[0],
                        pt[1],
                        o.dp[0][0] + o.dp[1][1],
                        code(o.stability),
                        o.residual,
                    ])?;
                }
            }
            exp.end(&summary)?;
            Ok(())
        })?;
        if !args.quiet {
            let ell = found
                .iter()
                .filter(|o| o.stability == Stability::Elliptic)
                .count();
            note!(
                "{} periodic orbit{} of period {} at E = {} from {} seeds ({} elliptic, {} hyperbolic or parabolic)",
                found.len(),
                if found.len() == 1 { "" } else { "s" },
                opts.returns,
                energy,
                seeds.len(),
                ell,
                found.len() - ell
            );
            for (i, o) in found.iter().enumerate() {
                note!("  {i}: {}", describe(o));
            }
        }
        return Ok(());
    }
    let seed = parse_seed(args.seed.as_deref().unwrap_or_default(), deg)?;
    let orbit =
        find_periodic_orbit(&p, energy, seed, &opts).map_err(crate::error::analysis_error)?;
    if let Some(to) = args.continue_to {
        let dc = Continuation::to(to);
        let cont = Continuation {
            step: args.step.unwrap_or(dc.step),
            max_step: args
                .max_step
                .unwrap_or(dc.max_step.max(args.step.unwrap_or(dc.step))),
            min_step: dc.min_step.min(args.step.unwrap_or(dc.step)),
            ..dc
        };
        meta["continuation"] = json!({"to": to, "step": cont.step, "max_step": cont.max_step});
        let fam = continue_orbit(&p, &orbit, &cont, &opts).map_err(crate::error::analysis_error)?;
        let summary = json!({
            "orbits": fam.orbits.len(),
            "bifurcations": fam.bifurcations.iter().map(|b| json!({"energy": b.energy, "multiplier": b.multiplier, "orbit": orbit_json(&b.orbit)})).collect::<Vec<_>>(),
            "stopped": fam.stopped,
        });
        with_exporter(args.format, args.output.as_deref(), |exp| {
            exp.begin(
                &meta,
                &[
                    "energy",
                    "period",
                    "trace",
                    "stability",
                    "theta1",
                    "omega1",
                    "residual",
                ],
            )?;
            for o in &fam.orbits {
                exp.row(&[
                    o.energy,
                    o.period,
                    o.dp[0][0] + o.dp[1][1],
                    code(o.stability),
                    o.section_points[0][0],
                    o.section_points[0][1],
                    o.residual,
                ])?;
            }
            exp.end(&summary)?;
            Ok(())
        })?;
        if !args.quiet {
            let last = &fam.orbits[fam.orbits.len() - 1];
            note!(
                "family of {} orbits from E = {} to E = {}: period {:.6} → {:.6} s",
                fam.orbits.len(),
                energy,
                last.energy,
                orbit.period,
                last.period
            );
            for b in &fam.bifurcations {
                note!(
                    "  bifurcation at E = {:.9}: a multiplier crosses {:+} ({})",
                    b.energy,
                    b.multiplier,
                    if b.multiplier > 0.0 {
                        "tangent or pitchfork"
                    } else {
                        "period doubling"
                    }
                );
            }
            if let Some(why) = &fam.stopped {
                note!("stopped: {why}");
            }
        }
        return Ok(());
    }
    // One orbit: its trajectory over one period.
    let dt = args.dt.unwrap_or(0.01);
    crate::error::check_memory(orbit.period / dt + 1.0, 12.0 * 8.0, "`--dt`")?;
    let samples = trajectory(&p, &orbit, dt, &opts)?;
    let summary = orbit_json(&orbit);
    with_exporter(args.format, args.output.as_deref(), |exp| {
        exp.begin(&meta, &COLUMNS)?;
        for (t, y) in &samples {
            exp.row(&row(&p, *t, y))?;
        }
        exp.end(&summary)?;
        Ok(())
    })?;
    if !args.quiet {
        note!("periodic orbit at E = {energy}: {}", describe(&orbit));
    }
    Ok(())
}

fn parse_seed(text: &str, scale: f64) -> Result<[f64; 2], UsageError> {
    let bad = || {
        UsageError(format!(
            "`seed` = {text}: expected THETA1,OMEGA1 (two finite numbers)"
        ))
    };
    let (a, b) = text.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok([a * scale, b * scale])
}

/// The orbit over one period, sampled every `dt` (and at the period).
fn trajectory(
    p: &Pendulum,
    o: &PeriodicOrbit,
    dt: f64,
    opts: &OrbitOptions,
) -> anyhow::Result<Vec<(f64, [f64; 4])>> {
    let mut out = Vec::new();
    opts.integrator
        .run_until(*p, 0.0, o.state, o.period, &Output::Every(dt), &[], |r| {
            if let dpend::ode::Record::Sample { t, y } = r {
                out.push((*t, *y));
            }
            ControlFlow::Continue(())
        })
        .map_err(AnalysisError::Ode)
        .map_err(crate::error::analysis_error)?;
    Ok(out)
}
