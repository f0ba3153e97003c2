//! `dpend orbits`: periodic orbits at a fixed energy — one from a seed, a
//! search over a grid of seeds, or a family continued in the energy; one
//! orbit by shooting on the flow from the scenario's start (`--flow`), a
//! search from the near-returns of its orbit (`--near-returns`); and the
//! periodic response of a driven (damped) pendulum (`docs/orbits.md`).

use crate::args::{Format, FrictionArgs, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::{note, UsageError};
use crate::output::{row, with_exporter, COLUMNS};
use crate::poincare::range;
use crate::scenario::layered;
use clap::Args;
use dpend::analysis::orbits::{
    continue_orbit, find_forced_orbit, find_periodic_orbit, find_periodic_orbit_flow,
    sample_period, search_near_returns, search_periodic_orbits, Continuation, FlowOptions,
    FlowOrbit, ForcedOrbit, NearReturns, OrbitOptions, PeriodicOrbit, Stability,
};
use dpend::analysis::poincare::seed_grid;
use dpend::analysis::Integrator;
use dpend::models::Pendulum;
use serde_json::{json, Value};
use std::path::PathBuf;

/// `dpend orbits`.
#[derive(Debug, Args)]
pub struct OrbitsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub friction: FrictionArgs,
    /// The energy of the orbits, J (required on the section; --flow: [default: the start's]).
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
    /// Returns to the section per period (period-k orbits), 1..=1000; with a drive, drive periods per orbit [default: 1].
    #[arg(long)]
    pub returns: Option<usize>,
    /// One orbit by shooting on the flow from the scenario's start (--theta1 --theta2 --omega1 --omega2, a --preset or --config), with the period unknown (guess: --period); no section needed.
    #[arg(long)]
    pub flow: bool,
    /// --flow: the period's guess, s, > 0 (required with --flow).
    #[arg(long, value_name = "T")]
    pub period: Option<f64>,
    /// Search from the near-returns of the orbit of the scenario's start: each seed shot on the flow, each orbit once.
    #[arg(long)]
    pub near_returns: bool,
    /// --near-returns: length of the long orbit, s, > 0 [default: 200].
    #[arg(long)]
    pub duration: Option<f64>,
    /// --near-returns: largest scaled distance |x(t_j) − x(t_i)| of a near-return (angles in rad, velocities in units of √((G1+G2)/(J1+J2))), > 0 [default: 0.2].
    #[arg(long)]
    pub threshold: Option<f64>,
    /// --near-returns: most seeds (the closest near-returns), 1..=100000 [default: 64].
    #[arg(long)]
    pub max_seeds: Option<usize>,
    /// --near-returns: shortest return time, s [default: 0.5].
    #[arg(long)]
    pub min_period: Option<f64>,
    /// --near-returns: longest return time, s [default: 10].
    #[arg(long)]
    pub max_period: Option<f64>,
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
    /// Sample spacing of the orbit's trajectory (one orbit), or of the long orbit (--near-returns), s, > 0 [default: 0.01].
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
    check_flags(args)?;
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
    if l.forces_besides_rig(&args.friction)?.is_some() {
        return run_forced(args, &l);
    }
    if args.flow || args.near_returns {
        return run_flow(args, &l);
    }
    let Some(energy) = args.energy else {
        return Err(UsageError(
            "`dpend orbits` needs --energy (the orbits' energy, J) and --seed THETA1,OMEGA1 or --seed-angle and --seed-omega; or --flow --period T or --near-returns from a start (--theta1 --theta2 …)".into(),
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
                "give --seed THETA1,OMEGA1 (one orbit) or --seed-angle and --seed-omega (a search), or --flow --period T (one orbit on the flow from the start)"
                    .into(),
            )
            .into())
        }
        _ => {}
    }
    if args.continue_to.is_some() && grid {
        return Err(UsageError("--continue-to continues the orbit of one --seed".into()).into());
    }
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
    let samples = trajectory(p, orbit.state, orbit.period, args.dt, &opts.integrator)?;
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

/// The orbit over one period, sampled every `--dt` (0.01 s) and at the
/// period, within the memory cap.
fn trajectory<S: dpend::ode::System<4>>(
    sys: S,
    state: [f64; 4],
    period: f64,
    dt: Option<f64>,
    integ: &Integrator,
) -> anyhow::Result<Vec<(f64, [f64; 4])>> {
    let dt = dt.unwrap_or(0.01);
    crate::error::check_memory(period / dt + 1.0, 12.0 * 8.0, "`--dt`")?;
    sample_period(sys, state, period, dt, integ).map_err(crate::error::analysis_error)
}

/// Usage errors for flags that do not go together (exit 2, naming them).
fn check_flags(args: &OrbitsArgs) -> Result<(), UsageError> {
    let section = [
        ("--seed", args.seed.is_some()),
        ("--seed-angle", args.seed_angle.is_some()),
        ("--seed-omega", args.seed_omega.is_some()),
        ("--continue-to", args.continue_to.is_some()),
        ("--step", args.step.is_some()),
        ("--max-step", args.max_step.is_some()),
    ];
    let near = [
        ("--duration", args.duration.is_some()),
        ("--threshold", args.threshold.is_some()),
        ("--max-seeds", args.max_seeds.is_some()),
        ("--min-period", args.min_period.is_some()),
        ("--max-period", args.max_period.is_some()),
    ];
    let first = |set: &[(&'static str, bool)]| set.iter().find(|f| f.1).map(|f| f.0);
    if args.flow && args.near_returns {
        return Err(UsageError(
            "--flow (one orbit) and --near-returns (a search) exclude each other".into(),
        ));
    }
    let mode = if args.flow {
        Some("--flow")
    } else if args.near_returns {
        Some("--near-returns")
    } else {
        None
    };
    if let (Some(m), Some(f)) = (mode, first(&section)) {
        return Err(UsageError(format!(
            "{f} belongs to the section's shooting; {m} shoots on the flow from the scenario's start"
        )));
    }
    if !args.near_returns {
        if let Some(f) = first(&near) {
            return Err(UsageError(format!("{f} is an option of --near-returns")));
        }
    }
    if args.period.is_some() && !args.flow {
        return Err(UsageError(
            "--period is the period's guess of --flow (a driven pendulum's period is the drive's times --returns)"
                .into(),
        ));
    }
    if args.flow && args.period.is_none() {
        return Err(UsageError(
            "--flow needs --period T, a guess of the orbit's period (s)".into(),
        ));
    }
    if args.near_returns && args.energy.is_some() {
        return Err(UsageError(
            "--energy does not apply to --near-returns: the orbits have the start's energy".into(),
        ));
    }
    if mode.is_some() && args.returns.is_some() {
        return Err(UsageError(format!(
            "--returns counts returns to the section; {} has no section",
            mode.unwrap_or_default()
        )));
    }
    Ok(())
}

fn flow_options(args: &OrbitsArgs, integrator: dpend::analysis::Integrator) -> FlowOptions {
    let d = FlowOptions::default();
    FlowOptions {
        tol: args.tol.unwrap_or(d.tol),
        max_iterations: d.max_iterations,
        t_max: args.t_max.unwrap_or(d.t_max),
        integrator,
    }
}

fn complex_json(m: &[(f64, f64)]) -> Vec<Value> {
    m.iter()
        .map(|(re, im)| json!({"re": re, "im": im, "modulus": re.hypot(*im)}))
        .collect()
}

/// An orbit found on the flow, for the JSON summary.
pub fn flow_orbit_json(p: &Pendulum, o: &FlowOrbit) -> Value {
    let [w1, w2] = p.velocities(&o.state);
    json!({
        "energy": o.energy, "period": o.period, "section_returns": o.section_returns,
        "state": {"theta1": o.state[0], "theta2": o.state[1], "omega1": w1, "omega2": w2, "p1": o.state[2], "p2": o.state[3]},
        "trace": o.trace,
        "multipliers": complex_json(&o.multipliers),
        "eigenvalues": complex_json(&o.eigenvalues),
        "stability": o.stability.name(), "residual": o.residual, "iterations": o.iterations,
        "monodromy": o.monodromy,
    })
}

fn describe_flow(o: &FlowOrbit) -> String {
    let mult = if o.multipliers[0].1 != 0.0 {
        let phi = o.multipliers[0].1.atan2(o.multipliers[0].0);
        format!("multipliers e^(±i {phi:.6})")
    } else {
        format!(
            "multipliers {:.6}, {:.6}",
            o.multipliers[0].0, o.multipliers[1].0
        )
    };
    format!(
        "period {:.10} s ({} crossing{} of θ2 = 0), {} ({mult}, tr Φ − 2 = {:.6}), at θ1 = {:.8}, θ2 = {:.8}, p1 = {:.8}, p2 = {:.8}; residual {:.1e} after {} Newton iteration{}",
        o.period,
        o.section_returns,
        if o.section_returns == 1 { "" } else { "s" },
        o.stability.name(),
        o.trace,
        o.state[0],
        o.state[1],
        o.state[2],
        o.state[3],
        o.residual,
        o.iterations,
        if o.iterations == 1 { "" } else { "s" }
    )
}

fn base_meta(
    p: &Pendulum,
    l: &crate::scenario::Layered,
    integ: &dpend::analysis::Integrator,
) -> Value {
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    crate::scenario::add_rig_json(&mut model, p, l.rig());
    json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "model": model,
        "integrator": {"method": integ.method.name(), "rtol": integ.rtol, "atol": integ.atol},
    })
}

/// `--flow` and `--near-returns`: the conservative pendulum from the
/// scenario's start.
fn run_flow(args: &OrbitsArgs, l: &crate::scenario::Layered) -> anyhow::Result<()> {
    let p = l.pendulum()?;
    let x0 = l.initial_state(&p)?;
    let integ = l.integrator(1e-12)?;
    let opts = flow_options(args, integ);
    let mut meta = base_meta(&p, l, &integ);
    meta["start"] = json!({"theta1": x0[0], "theta2": x0[1], "p1": x0[2], "p2": x0[3]});
    meta["tol"] = json!(opts.tol);
    if args.near_returns {
        let d = NearReturns::default();
        let nr = NearReturns {
            duration: args.duration.unwrap_or(d.duration),
            dt: args.dt.unwrap_or(d.dt),
            min_period: args.min_period.unwrap_or(d.min_period),
            max_period: args.max_period.unwrap_or(d.max_period),
            threshold: args.threshold.unwrap_or(d.threshold),
            max_seeds: args.max_seeds.unwrap_or(d.max_seeds),
        };
        meta["near_returns"] = json!({
            "duration": nr.duration, "dt": nr.dt, "min_period": nr.min_period,
            "max_period": nr.max_period, "threshold": nr.threshold, "max_seeds": nr.max_seeds,
            "velocity_scale": dpend::analysis::orbits::velocity_scale(&p),
        });
        let s = search_near_returns(&p, x0, &nr, &opts).map_err(crate::error::analysis_error)?;
        let summary = json!({
            "energy": s.energy,
            "orbits": s.orbits.iter().map(|o| flow_orbit_json(&p, o)).collect::<Vec<_>>(),
            "seeds": s.seeds.iter().map(|n| json!({"t": n.t, "period": n.period, "distance": n.distance})).collect::<Vec<_>>(),
            "found_by": s.found_by,
        });
        with_exporter(args.format, args.output.as_deref(), |exp| {
            exp.begin(
                &meta,
                &[
                    "orbit",
                    "period",
                    "section_returns",
                    "theta1",
                    "theta2",
                    "omega1",
                    "omega2",
                    "trace",
                    "stability",
                    "residual",
                ],
            )?;
            for (i, o) in s.orbits.iter().enumerate() {
                let [w1, w2] = p.velocities(&o.state);
                exp.row(&[
                    i as f64,
                    o.period,
                    o.section_returns as f64,
                    o.state[0],
                    o.state[1],
                    w1,
                    w2,
                    o.trace,
                    code(o.stability),
                    o.residual,
                ])?;
            }
            exp.end(&summary)?;
            Ok(())
        })?;
        if !args.quiet {
            note!(
                "{} periodic orbit{} at E = {} from {} near-return{} of the orbit over {} s",
                s.orbits.len(),
                if s.orbits.len() == 1 { "" } else { "s" },
                s.energy,
                s.seeds.len(),
                if s.seeds.len() == 1 { "" } else { "s" },
                nr.duration
            );
            for (i, o) in s.orbits.iter().enumerate() {
                note!("  {i}: {}", describe_flow(o));
            }
        }
        return Ok(());
    }
    let t_guess = args.period.unwrap_or_default();
    if let Some(e) = args.energy {
        if !e.is_finite() {
            return Err(
                UsageError(format!("invalid value for `energy`: {e} (must be finite)")).into(),
            );
        }
    }
    let o = find_periodic_orbit_flow(&p, x0, t_guess, args.energy, &opts)
        .map_err(crate::error::analysis_error)?;
    meta["period_guess"] = json!(t_guess);
    meta["energy"] = json!(o.energy);
    let samples = trajectory(p, o.state, o.period, args.dt, &integ)?;
    let summary = flow_orbit_json(&p, &o);
    with_exporter(args.format, args.output.as_deref(), |exp| {
        exp.begin(&meta, &COLUMNS)?;
        for (t, y) in &samples {
            exp.row(&row(&p, *t, y))?;
        }
        exp.end(&summary)?;
        Ok(())
    })?;
    if !args.quiet {
        note!("periodic orbit at E = {}: {}", o.energy, describe_flow(&o));
    }
    Ok(())
}

/// A driven pendulum with smooth friction in `(θ1, θ2, ω1, ω2)`: the
/// automaton's equations with both joints slipping (no stick–slip).
struct Driven(dpend::hybrid::HybridPendulum);

impl dpend::ode::System<4> for Driven {
    fn rhs(&self, t: f64, y: &[f64; 4]) -> [f64; 4] {
        use dpend::hybrid::{HybridPendulum, JointMode};
        let x = HybridPendulum::state([y[0], y[1]], [y[2], y[3]]);
        let mode = [JointMode::slip(x[2]), JointMode::slip(x[3])];
        let e = self.0.eval(t, &x, mode);
        [y[2], y[3], e.vdot[0], e.vdot[0] + e.vdot[1]]
    }
}

/// The drives' common period, s, or why there is none.
fn drive_period(d: &dpend::models::Drives) -> Result<f64, UsageError> {
    use dpend::models::{PivotMotion, TorqueDrive};
    let mut freqs = Vec::new();
    for (name, t) in [
        ("--shoulder-torque", &d.torque[0]),
        ("--elbow-torque", &d.torque[1]),
    ] {
        match t {
            TorqueDrive::Sine {
                amplitude,
                frequency,
                ..
            } => {
                if *amplitude != 0.0 && *frequency > 0.0 {
                    freqs.push(*frequency);
                }
            }
            TorqueDrive::Step { .. } | TorqueDrive::Table(_) => {
                return Err(UsageError(format!(
                    "`dpend orbits` needs periodic drives: the {name} step or table is not periodic"
                )))
            }
            TorqueDrive::None | TorqueDrive::Constant(_) => {}
        }
    }
    if let PivotMotion::Vertical { frequency, .. } | PivotMotion::Horizontal { frequency, .. } =
        d.pivot
    {
        if d.pivot.is_moving() {
            freqs.push(frequency);
        }
    }
    let Some(f0) = freqs.iter().copied().reduce(f64::min) else {
        return Err(UsageError(
            "a damped pendulum without a periodic drive has no periodic response: give a sine \
             torque (--shoulder-torque sine:A,F) or a --pivot motion"
                .into(),
        ));
    };
    for f in &freqs {
        let r = f / f0;
        if (r - r.round()).abs() > 1e-9 * r {
            return Err(UsageError(format!(
                "the drive frequencies {freqs:?} Hz are not multiples of the lowest: no common period"
            )));
        }
    }
    Ok(1.0 / f0)
}

/// A forced orbit for the JSON summary (state in (θ1, θ2, ω1, ω2)).
fn forced_json(p: &Pendulum, o: &ForcedOrbit, drive: f64) -> Value {
    let [p1, p2] = p.momenta(o.state[0], o.state[1], o.state[2], o.state[3]);
    json!({
        "period": o.period, "drive_period": drive, "drive_periods": (o.period / drive).round(),
        "state": {"theta1": o.state[0], "theta2": o.state[1], "omega1": o.state[2], "omega2": o.state[3], "p1": p1, "p2": p2},
        "multipliers": complex_json(&o.multipliers),
        "stable": o.stable, "residual": o.residual, "iterations": o.iterations,
        "monodromy": o.monodromy,
        "coordinates": "theta1, theta2, omega1, omega2 at t = 0 (the drive's phase zero)",
    })
}

/// A driven (damped) pendulum: its periodic response from the scenario's
/// start, a fixed point of the stroboscopic map over the drive's period
/// times `--returns`.
fn run_forced(args: &OrbitsArgs, l: &crate::scenario::Layered) -> anyhow::Result<()> {
    for (flag, on) in [
        ("--energy", args.energy.is_some()),
        ("--seed", args.seed.is_some()),
        ("--seed-angle", args.seed_angle.is_some()),
        ("--seed-omega", args.seed_omega.is_some()),
        ("--continue-to", args.continue_to.is_some()),
        ("--flow", args.flow),
        ("--near-returns", args.near_returns),
    ] {
        if on {
            return Err(UsageError(format!(
                "{flag} applies to the conservative pendulum; with friction or drives `dpend orbits` \
                 finds the periodic response to the drive (its period: the drive's times --returns)"
            ))
            .into());
        }
    }
    let Some(forces) = l.forces(&args.friction)? else {
        return Err(UsageError("no friction or drives".into()).into());
    };
    let p = l.pendulum()?;
    let fr = &forces.friction;
    for j in 0..2 {
        if fr.law == dpend::models::FrictionLaw::Exact && fr.joints[j].kinetic() != 0.0 {
            return Err(UsageError(
                "stick–slip (Coulomb) friction makes the flow non-smooth: give it a smooth law \
                 (--smooth-friction WIDTH or --atan-friction K) or viscous damping only \
                 (--shoulder-friction B,0,0)"
                    .into(),
            )
            .into());
        }
    }
    let drive = drive_period(&forces.drives)?;
    let model = dpend::hybrid::HybridPendulum::new(&p, forces.friction, forces.drives.clone())
        .map_err(|e| UsageError(e.to_string()))?;
    let y0 = l.initial_state(&p)?;
    let [w1, w2] = p.velocities(&y0);
    let seed = [y0[0], y0[1], w1, w2];
    let integ = l.integrator(1e-12)?;
    let d = OrbitOptions::default();
    let opts = OrbitOptions {
        returns: args.returns.unwrap_or(1),
        tol: args.tol.unwrap_or(d.tol),
        integrator: integ,
        ..d
    };
    if opts.returns == 0 || opts.returns > 1000 {
        return Err(UsageError(format!(
            "invalid value for `returns`: {} (must be in 1..=1000)",
            opts.returns
        ))
        .into());
    }
    let period = drive * opts.returns as f64;
    let sys = Driven(model);
    let o =
        find_forced_orbit(&sys, 0.0, period, seed, &opts).map_err(crate::error::analysis_error)?;
    let mut meta = base_meta(&p, l, &integ);
    meta["friction"] = json!(format!("{:?}", forces.friction));
    meta["drives"] = json!(format!("{:?}", forces.drives));
    meta["drive_period"] = json!(drive);
    meta["start"] =
        json!({"theta1": seed[0], "theta2": seed[1], "omega1": seed[2], "omega2": seed[3]});
    let samples = trajectory(sys, o.state, period, args.dt, &integ)?;
    let summary = forced_json(&p, &o, drive);
    with_exporter(args.format, args.output.as_deref(), |exp| {
        exp.begin(&meta, &COLUMNS)?;
        for (t, v) in &samples {
            let [p1, p2] = p.momenta(v[0], v[1], v[2], v[3]);
            exp.row(&row(&p, *t, &[v[0], v[1], p1, p2]))?;
        }
        exp.end(&summary)?;
        Ok(())
    })?;
    if !args.quiet {
        let m = o
            .multipliers
            .iter()
            .map(|(re, im)| format!("|{:.6}|", re.hypot(*im)))
            .collect::<Vec<_>>()
            .join(", ");
        note!(
            "periodic response: period {:.10} s ({} drive period{} of {:.10} s), {} (multipliers' moduli {m}), at θ1 = {:.8}, θ2 = {:.8}, ω1 = {:.8}, ω2 = {:.8} (t = 0); residual {:.1e} after {} Newton iteration{}",
            o.period,
            opts.returns,
            if opts.returns == 1 { "" } else { "s" },
            drive,
            if o.stable { "stable" } else { "unstable" },
            o.state[0],
            o.state[1],
            o.state[2],
            o.state[3],
            o.residual,
            o.iterations,
            if o.iterations == 1 { "" } else { "s" }
        );
    }
    Ok(())
}
