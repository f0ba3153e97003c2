//! `dpend simulate`: one pendulum, one flow. The scenario gives the model —
//! the free pendulum, or the pendulum with joint friction and drives — the
//! start and the integrator; the samples stream to CSV or JSON; a runtime
//! failure ends the output cleanly and says so.

use crate::args::{Format, FrictionArgs, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::note;
use crate::error::{usage, Num, UsageError};
use crate::output::{row, with_exporter, Exporter, COLUMNS};
use crate::scenario::{layered, start_warnings, Forces, Method};
use clap::Args;
use dpend::hybrid::{self, HybridPendulum, JointMode, Options};
use dpend::models::Pendulum;
use dpend::ode::{integrate_until, Dop853, Dopri5, Gauss, OdeError, Output, Record, Rk4};
use serde_json::json;
use std::io;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// `dpend simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub solver: SolverArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub friction: FrictionArgs,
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

/// A checked simulation request.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Preset the run started from, if any.
    pub preset: Option<&'static str>,
    /// The pendulum.
    pub pendulum: Pendulum,
    /// Joint friction and drives, if any (`None`: the free pendulum).
    pub forces: Option<Forces>,
    /// Canonical initial state.
    pub y0: [f64; 4],
    /// The initial velocities as given, if the start was given by them.
    pub omega0: Option<[f64; 2]>,
    /// End time.
    pub t_end: f64,
    /// Output spacing.
    pub dt: f64,
    /// Integrator.
    pub method: Method,
    /// Warnings to show the user.
    pub warnings: Vec<String>,
    /// The rig the model came from (`--params`, `[rig]`), if any.
    pub rig: Option<crate::scenario::Rig>,
}

/// Build the `simulate` configuration from the layers.
///
/// # Errors
/// A [`UsageError`] that names the offending field and its allowed range.
pub fn resolve(args: &SimulateArgs) -> Result<RunConfig, UsageError> {
    let l = layered(&args.scenario.sources(&args.solver))?;
    resolve_layers(&l, &args.friction)
}

/// [`resolve`] from layers already made (the Python package's scenario
/// given as text), with the friction and drive flags `friction`.
///
/// # Errors
/// As [`resolve`].
pub fn resolve_layers(
    l: &crate::scenario::Layered,
    friction: &crate::args::FrictionArgs,
) -> Result<RunConfig, UsageError> {
    let pendulum = l.pendulum()?;
    let y0 = l.initial_state(&pendulum)?;
    let t_end = l.t_end(true, 10.0)?;
    let dt = l.dt()?;
    if t_end / dt > 1e9 {
        return usage(format!(
            "`dt` = {} gives more than 1e9 samples over t_end = {}; choose a larger dt",
            Num(dt),
            Num(t_end)
        ));
    }
    let method = l.method(MethodArg::Dopri5, 1e-10, true)?;
    if let Method::Rk4(h) | Method::Gauss(h, _) = method {
        if t_end / h > 1e10 {
            return usage(format!(
                "`step` = {} needs more than 1e10 steps; choose a larger step",
                Num(h)
            ));
        }
    }
    let forces = l.forces(friction)?;
    if forces.is_some() && !matches!(method, Method::Dopri5(_) | Method::Dop853(_)) {
        let rig = match l.rig() {
            Some(r) => format!(" (the rig's friction comes from {})", r.source),
            None => String::new(),
        };
        return usage(format!(
            "joint friction and drives need an adaptive method (--method dopri5 or dop853), not {}{rig}",
            method.name()
        ));
    }
    let mut warnings = l.model_warnings(&pendulum, None);
    warnings.extend(start_warnings(&pendulum, &y0, l.preset_name()));
    Ok(RunConfig {
        preset: l.preset_name(),
        rig: l.rig().cloned(),
        warnings,
        omega0: l.initial_velocities(),
        pendulum,
        forces,
        y0,
        t_end,
        dt,
        method,
    })
}

fn meta(cfg: &RunConfig) -> serde_json::Value {
    let p = &cfg.pendulum;
    let [a, b] = p.links();
    let [j1, j2, k, g1, g2] = p.coefficients();
    let solver = match cfg.method {
        Method::Dopri5(o) | Method::Dop853(o) => json!({
            "method": cfg.method.name(), "rtol": o.tol.rtol()[0], "atol": o.tol.atol()[0],
            "h_max": o.h_max, "max_steps": o.max_steps,
        }),
        Method::Rk4(h) | Method::Gauss(h, _) => json!({"method": cfg.method.name(), "step": h}),
    };
    let mut model = json!({
        "kind": p.kind().name(), "g": p.g(),
        "links": [
            {"m": a.m, "l": a.l, "c": a.c, "i": a.i},
            {"m": b.m, "l": b.l, "c": b.c, "i": b.i},
        ],
        "coefficients": {"J1": j1, "J2": j2, "K": k, "G1": g1, "G2": g2},
    });
    crate::scenario::add_rig_json(&mut model, p, cfg.rig.as_ref());
    let mut m = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": cfg.preset,
        "model": model,
        "initial": {"theta1": cfg.y0[0], "theta2": cfg.y0[1], "p1": cfg.y0[2], "p2": cfg.y0[3]},
        "t_end": cfg.t_end, "dt": cfg.dt,
        "solver": solver,
        "units": "SI; angles in rad, angular velocities in rad/s, momenta in kg m^2/s, torques in N m, forces in N, energy in J",
    });
    if let Some(f) = &cfg.forces {
        m["friction"] = json!(format!("{:?}", f.friction));
        m["drives"] = json!(format!("{:?}", f.drives));
        m["torque_limits"] = json!(f.drives.limits.map(|l| if l.is_finite() {
            json!(l)
        } else {
            serde_json::Value::Null
        }));
        m["modes"] = json!("1 slipping forward, -1 slipping backward, 0 stuck");
    }
    m
}

/// What a finished run reports: its JSON summary and its stderr line.
struct Done {
    summary: serde_json::Value,
    line: String,
}

/// A run's failure after it may have written rows: the message and the time.
struct Failed {
    t: Option<f64>,
    error: anyhow::Error,
}

/// `dpend simulate`: returns an error for runtime failures; usage errors come
/// back as [`UsageError`] inside the anyhow error.
pub fn simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    let cfg = resolve(args)?;
    if !args.quiet {
        for w in &cfg.warnings {
            note!("warning: {w}");
        }
    }
    // About 20 characters a value, 12 (or 21, 33 with friction, sensors) a row.
    let rows = cfg.t_end / cfg.dt + 1.0;
    let width = match &cfg.forces {
        None => COLUMNS.len(),
        Some(f) => {
            COLUMNS.len() + JOINT_COLUMNS.len() + if f.sensors { SENSOR_COLUMNS.len() } else { 0 }
        }
    };
    let bytes = rows * width as f64 * 20.0;
    if let Some(path) = &args.output {
        crate::budget::fits_on_disk(path, bytes, "output")?;
    }
    crate::budget::announce(
        &format!("{} rows", Num(rows.round())),
        bytes,
        None,
        args.quiet,
    );
    let done = with_exporter(args.format, args.output.as_deref(), |exp| {
        let mut columns: Vec<&str> = COLUMNS.to_vec();
        if let Some(f) = &cfg.forces {
            columns.extend(JOINT_COLUMNS);
            if f.sensors {
                columns.extend(SENSOR_COLUMNS);
            }
        }
        exp.begin(&meta(&cfg), &columns)?;
        let result = match &cfg.forces {
            None => run_free(&cfg, exp),
            Some(f) => run_forced(&cfg, f, exp),
        };
        match result {
            Ok(done) => {
                exp.end(&done.summary)?;
                Ok(done)
            }
            Err(Failed { t, error }) => {
                if !is_broken_pipe(&error) {
                    // The rows so far stay (stdout cannot take them back);
                    // the output ends cleanly and says the run failed.
                    exp.fail(&format!("{error:#}"), t)?;
                }
                Err(error)
            }
        }
    })?;
    if !args.quiet {
        note!("{}", done.line);
    }
    Ok(())
}

/// The free pendulum through the chosen integrator.
fn run_free(cfg: &RunConfig, exp: &mut dyn Exporter) -> Result<Done, Failed> {
    let p = cfg.pendulum;
    let h0 = p.energy(&cfg.y0).total;
    let scale = p.energy_scale(h0);
    let (mut max_drift, mut final_drift, mut rows, mut last_t) = (0.0f64, 0.0, 0u64, None);
    let mut io_err: Option<io::Error> = None;
    let out = Output::Every(cfg.dt);
    let result = {
        // A failed write (e.g. a closed pipe) stops the run at once.
        let mut sink = |r: &Record<4>| {
            if let Record::Sample { t, y } = r {
                let mut rw = row(&p, *t, y);
                if let (0, Some(w)) = (rows, cfg.omega0) {
                    // The start as given (3, not 2.9999999999999996 from p).
                    rw[3] = w[0];
                    rw[4] = w[1];
                }
                let d = (rw[11] - h0) / scale;
                max_drift = max_drift.max(d.abs());
                final_drift = d;
                rows += 1;
                last_t = Some(*t);
                if let Err(e) = exp.row(&rw) {
                    io_err = Some(e);
                    return ControlFlow::Break(());
                }
            }
            ControlFlow::Continue(())
        };
        let (y0, t_end) = (cfg.y0, cfg.t_end);
        match cfg.method {
            Method::Dopri5(o) => Dopri5::new(p, 0.0, y0, t_end, o)
                .and_then(|mut s| integrate_until(&mut s, &out, &[], &mut sink)),
            Method::Dop853(o) => Dop853::new(p, 0.0, y0, t_end, o)
                .and_then(|mut s| integrate_until(&mut s, &out, &[], &mut sink)),
            Method::Rk4(h) => Rk4::new(p, 0.0, y0, t_end, h)
                .and_then(|mut s| integrate_until(&mut s, &out, &[], &mut sink)),
            Method::Gauss(h, order) => Gauss::new(p, 0.0, y0, t_end, h, order)
                .and_then(|mut s| integrate_until(&mut s, &out, &[], &mut sink)),
        }
    };
    if let Some(e) = io_err {
        return Err(Failed {
            t: last_t,
            error: e.into(),
        });
    }
    let rep = result.map_err(|e: OdeError| Failed {
        t: last_t,
        error: anyhow::Error::new(e).context("integration failed"),
    })?;
    let st = rep.stats;
    let tol = match cfg.method {
        Method::Dopri5(o) | Method::Dop853(o) => {
            format!(" rtol={:e} atol={:e}", o.tol.rtol()[0], o.tol.atol()[0])
        }
        Method::Rk4(h) | Method::Gauss(h, _) => format!(" step={}", Num(h)),
    };
    Ok(Done {
        summary: json!({
            "method": cfg.method.name(),
            "t_final": rep.t,
            "steps": st.n_accept,
            "rejected": st.n_reject,
            "evaluations": st.n_eval,
            "samples": rows,
            "energy_initial": h0,
            "energy_scale": scale,
            "relative_energy_drift_max": max_drift,
            "relative_energy_drift_final": final_drift,
        }),
        line: format!(
            "{}{tol}: t = 0 .. {}, {} steps ({} rejected), {} evaluations, {} samples; relative energy drift: max {:.3e}, final {:.3e}",
            cfg.method.name(),
            Num(rep.t),
            st.n_accept,
            st.n_reject,
            st.n_eval,
            rows,
            max_drift,
            final_drift
        ),
    })
}

const JOINT_COLUMNS: [&str; 9] = [
    "shoulder_mode",
    "shoulder_friction",
    "shoulder_velocity",
    "elbow_mode",
    "elbow_friction",
    "elbow_velocity",
    "dissipated",
    "work",
    "energy_balance",
];

const SENSOR_COLUMNS: [&str; 12] = [
    "alpha1",
    "alpha2",
    "pivot_fx",
    "pivot_fy",
    "elbow_fx",
    "elbow_fy",
    "shoulder_drive",
    "shoulder_kinetic",
    "shoulder_constraint",
    "elbow_drive",
    "elbow_kinetic",
    "elbow_constraint",
];

fn mode_number(m: JointMode) -> f64 {
    m.sign()
}

/// The pendulum with friction and drives, through the stick–slip automaton.
fn run_forced(cfg: &RunConfig, f: &Forces, exp: &mut dyn Exporter) -> Result<Done, Failed> {
    let fail = |error: anyhow::Error| Failed { t: None, error };
    let (Method::Dopri5(o) | Method::Dop853(o)) = cfg.method else {
        return Err(fail(
            UsageError("joint friction and drives need an adaptive method".into()).into(),
        ));
    };
    let opts = Options {
        method: if matches!(cfg.method, Method::Dopri5(_)) {
            hybrid::Method::Dopri5
        } else {
            hybrid::Method::Dop853
        },
        rtol: o.tol.rtol()[0],
        atol: o.tol.atol()[0],
        h_max: o.h_max,
        max_steps: o.max_steps,
        ..Options::default()
    };
    let model = HybridPendulum::new(&cfg.pendulum, f.friction, f.drives.clone())
        .map_err(|e| fail(UsageError(e.to_string()).into()))?;
    let x0 = match cfg.omega0 {
        // The automaton's state is (θ, ω): start from the velocities as given.
        Some(w) => HybridPendulum::state([cfg.y0[0], cfg.y0[1]], w),
        None => model.state_from_canonical(&cfg.y0),
    };
    let b0 = model.ledger(&x0).balance();
    let p = model.pendulum();
    let mut io_err: Option<io::Error> = None;
    let (mut drift, mut rows, mut last_t) = (0.0f64, 0u64, None);
    let mut row = Vec::with_capacity(COLUMNS.len() + JOINT_COLUMNS.len() + SENSOR_COLUMNS.len());
    let rep = hybrid::run(
        &model,
        0.0,
        x0,
        cfg.t_end,
        &Output::Every(cfg.dt),
        &opts,
        |r| {
            let hybrid::Record::Sample(s) = r else {
                return ControlFlow::Continue(());
            };
            let [t1, t2] = HybridPendulum::angles(&s.x);
            let [w1, w2] = HybridPendulum::omegas(&s.x);
            let [p1, p2] = p.momenta(t1, t2, w1, w2);
            let pos = p.positions(&[t1, t2, p1, p2]);
            let l = model.ledger(&s.x);
            let tq = model.joint_torques(s.t, &s.x, s.mode);
            row.clear();
            row.extend([
                s.t,
                t1,
                t2,
                w1,
                w2,
                p1,
                p2,
                pos.elbow[0],
                pos.elbow[1],
                pos.tip[0],
                pos.tip[1],
                l.mechanical,
            ]);
            for j in 0..2 {
                row.extend([mode_number(s.mode[j]), tq[j].total_friction(), s.x[2 + j]]);
            }
            row.extend([l.dissipated(), l.work(), l.balance()]);
            drift = drift.max((l.balance() - b0).abs());
            if f.sensors {
                let se = model.sensors(s.t, &s.x, s.mode);
                row.extend(se.alpha);
                row.extend(se.pivot_force);
                row.extend(se.elbow_force);
                for t in se.torques {
                    row.extend([t.drive, t.friction, t.constraint]);
                }
            }
            rows += 1;
            last_t = Some(s.t);
            if let Err(e) = exp.row(&row) {
                io_err = Some(e);
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        },
    );
    if let Some(e) = io_err {
        return Err(Failed {
            t: last_t,
            error: e.into(),
        });
    }
    let rep = rep.map_err(|e| Failed {
        t: last_t,
        error: anyhow::anyhow!("integration failed: {e}"),
    })?;
    Ok(Done {
        summary: json!({
            "method": cfg.method.name(),
            "t_final": rep.t,
            "steps": rep.stats.n_accept,
            "rejected": rep.stats.n_reject,
            "evaluations": rep.stats.n_eval,
            "samples": rows,
            "segments": rep.segments,
            "switches": {"shoulder": rep.switches[0], "elbow": rep.switches[1]},
            "final_mode": [rep.mode[0].name(), rep.mode[1].name()],
            "energy_balance_initial": b0,
            "energy_balance_drift_max": drift,
        }),
        line: format!(
            "{} rtol={:e} atol={:e} with friction/drives: t = 0 .. {}, {} steps ({} rejected), {} evaluations, {} samples; \
             {} switches (shoulder {}, elbow {}) in {} segments; final modes {}/{}; energy ledger drift max {:.3e} J",
            cfg.method.name(),
            opts.rtol,
            opts.atol,
            Num(rep.t),
            rep.stats.n_accept,
            rep.stats.n_reject,
            rep.stats.n_eval,
            rows,
            rep.switches[0] + rep.switches[1],
            rep.switches[0],
            rep.switches[1],
            rep.segments,
            rep.mode[0].name(),
            rep.mode[1].name(),
            drift
        ),
    })
}

/// True when the error is a closed output pipe (`dpend ... | head`): not a failure.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<io::Error>()
            .is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}
