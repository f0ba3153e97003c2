//! `dpend simulate` with joint friction and drives: flags, scenario-file
//! sections, and the run through the stick–slip automaton (`dpend-hybrid`).

use crate::cli::SimulateArgs;
use crate::config::{read_scenario, Method, RunConfig, UsageError};
use crate::output::{with_exporter, Exporter, COLUMNS};
use dpend::hybrid::{self, HybridPendulum, JointMode, Options, Record};
use dpend::models::{Drives, Friction, Joint, JointFriction, PivotMotion, Table, TorqueDrive};
use dpend::ode::Output;
use serde::Deserialize;
use serde_json::json;
use std::io;
use std::ops::ControlFlow;

/// Friction and drive flags of `dpend simulate`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FrictionArgs {
    /// Shoulder friction DAMPING,KINETIC,BREAKAWAY (N m s/rad, N m, N m; breakaway >= kinetic).
    #[arg(long, value_name = "B,TK,TS")]
    pub shoulder_friction: Option<String>,
    /// Elbow friction DAMPING,KINETIC,BREAKAWAY (as --shoulder-friction).
    #[arg(long, value_name = "B,TK,TS")]
    pub elbow_friction: Option<String>,
    /// Use the smooth friction law -kinetic*tanh(v/WIDTH) (rad/s) instead of exact stick-slip.
    #[arg(long, value_name = "WIDTH")]
    pub smooth_friction: Option<f64>,
    /// Shoulder drive torque: constant:T | sine:AMPLITUDE,FREQUENCY_HZ[,PHASE_RAD] | step:TIME,BEFORE,AFTER | table:FILE.csv | none.
    #[arg(long, value_name = "SPEC")]
    pub shoulder_torque: Option<String>,
    /// Elbow drive torque (as --shoulder-torque).
    #[arg(long, value_name = "SPEC")]
    pub elbow_torque: Option<String>,
    /// Pivot motion: vertical:AMPLITUDE_M,FREQUENCY_HZ | horizontal:AMPLITUDE_M,FREQUENCY_HZ | fixed.
    #[arg(long, value_name = "SPEC")]
    pub pivot: Option<String>,
    /// Add the joint sensors to each row: angular accelerations, reaction forces, torque split.
    #[arg(long)]
    pub sensors: bool,
}

/// One joint of `[friction]`.
#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileJoint {
    #[serde(default)]
    pub damping: f64,
    #[serde(default)]
    pub kinetic: f64,
    pub breakaway: Option<f64>,
}

/// `[friction]` of a scenario file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileFriction {
    pub shoulder: Option<FileJoint>,
    pub elbow: Option<FileJoint>,
    pub smooth_width: Option<f64>,
}

/// `[drive]` of a scenario file (the flags' spellings).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileDrive {
    pub shoulder: Option<String>,
    pub elbow: Option<String>,
    pub pivot: Option<String>,
}

/// The friction and drives of a run.
#[derive(Debug, Clone)]
pub struct HybridSetup {
    /// Friction.
    pub friction: Friction,
    /// Drives.
    pub drives: Drives,
    /// Sensor columns.
    pub sensors: bool,
}

fn nums(
    spec: &str,
    what: &str,
    n: std::ops::RangeInclusive<usize>,
) -> Result<Vec<f64>, UsageError> {
    let v: Result<Vec<f64>, _> = spec.split(',').map(|s| s.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if n.contains(&v.len()) => Ok(v),
        _ => Err(UsageError(format!(
            "invalid {what} `{spec}`: expected {} comma-separated numbers",
            if n.start() == n.end() {
                n.start().to_string()
            } else {
                format!("{} to {}", n.start(), n.end())
            }
        ))),
    }
}

fn joint_friction(
    joint: Joint,
    b: f64,
    k: f64,
    s: Option<f64>,
) -> Result<JointFriction, UsageError> {
    JointFriction::for_joint(Some(joint), b, k, s.unwrap_or(k))
        .map_err(|e| UsageError(e.to_string()))
}

fn parse_friction(joint: Joint, spec: &str) -> Result<JointFriction, UsageError> {
    let v = nums(spec, &format!("--{}-friction", joint.name()), 3..=3)?;
    joint_friction(joint, v[0], v[1], Some(v[2]))
}

fn parse_torque(joint: Joint, spec: &str) -> Result<TorqueDrive, UsageError> {
    let what = format!("{} torque", joint.name());
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    let err = |e: dpend::models::DriveError| UsageError(format!("{what}: {e}"));
    match kind.trim() {
        "none" => Ok(TorqueDrive::None),
        "constant" => TorqueDrive::constant(nums(rest, &what, 1..=1)?[0]).map_err(err),
        "sine" => {
            let v = nums(rest, &what, 2..=3)?;
            TorqueDrive::sine(v[0], v[1], v.get(2).copied().unwrap_or(0.0)).map_err(err)
        }
        "step" => {
            let v = nums(rest, &what, 3..=3)?;
            TorqueDrive::step(v[0], v[1], v[2]).map_err(err)
        }
        "table" => {
            let text = std::fs::read_to_string(rest.trim()).map_err(|e| {
                UsageError(format!("{what}: cannot read torque table {}: {e}", rest.trim()))
            })?;
            Table::from_csv(&text)
                .map(TorqueDrive::Table)
                .map_err(|e| UsageError(format!("{what}: {} {e}", rest.trim())))
        }
        _ => Err(UsageError(format!(
            "invalid {what} `{spec}`: expected constant:T, sine:A,F[,PHASE], step:TIME,BEFORE,AFTER, table:FILE.csv or none"
        ))),
    }
}

fn parse_pivot(spec: &str) -> Result<PivotMotion, UsageError> {
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    let err = |e: dpend::models::DriveError| UsageError(format!("pivot: {e}"));
    match kind.trim() {
        "fixed" => Ok(PivotMotion::Fixed),
        "vertical" | "horizontal" => {
            let v = nums(rest, "pivot motion", 2..=2)?;
            if kind.trim() == "vertical" {
                PivotMotion::vertical(v[0], v[1]).map_err(err)
            } else {
                PivotMotion::horizontal(v[0], v[1]).map_err(err)
            }
        }
        _ => Err(UsageError(format!(
            "invalid pivot motion `{spec}`: expected vertical:A,F, horizontal:A,F or fixed"
        ))),
    }
}

/// The friction and drives from the preset, the scenario file and the flags
/// (in that order of precedence, lowest first); `None` when there are none.
///
/// # Errors
/// A [`UsageError`] naming the bad value.
pub fn setup(args: &SimulateArgs, preset: Option<&str>) -> Result<Option<HybridSetup>, UsageError> {
    let fa = &args.friction;
    let (mut friction, mut drives) = preset
        .and_then(dpend::hybrid::presets::forces)
        .unwrap_or_default();
    let mut any = preset.and_then(dpend::hybrid::presets::forces).is_some();
    let mut smooth = None;
    if let Some(path) = &args.scenario.config {
        let f = read_scenario(path)?;
        for (j, fj) in [
            (Joint::Shoulder, f.friction.shoulder),
            (Joint::Elbow, f.friction.elbow),
        ] {
            if let Some(fj) = fj {
                friction.joints[j.index()] =
                    joint_friction(j, fj.damping, fj.kinetic, fj.breakaway)?;
                any = true;
            }
        }
        smooth = smooth.or(f.friction.smooth_width);
        for (j, spec) in [
            (Joint::Shoulder, &f.drive.shoulder),
            (Joint::Elbow, &f.drive.elbow),
        ] {
            if let Some(s) = spec {
                drives.torque[j.index()] = parse_torque(j, s)?;
                any = true;
            }
        }
        if let Some(s) = &f.drive.pivot {
            drives.pivot = parse_pivot(s)?;
            any = true;
        }
    }
    for (j, spec) in [
        (Joint::Shoulder, &fa.shoulder_friction),
        (Joint::Elbow, &fa.elbow_friction),
    ] {
        if let Some(s) = spec {
            friction.joints[j.index()] = parse_friction(j, s)?;
            any = true;
        }
    }
    for (j, spec) in [
        (Joint::Shoulder, &fa.shoulder_torque),
        (Joint::Elbow, &fa.elbow_torque),
    ] {
        if let Some(s) = spec {
            drives.torque[j.index()] = parse_torque(j, s)?;
            any = true;
        }
    }
    if let Some(s) = &fa.pivot {
        drives.pivot = parse_pivot(s)?;
        any = true;
    }
    smooth = fa.smooth_friction.or(smooth);
    if let Some(w) = smooth {
        friction = friction.smooth(w).map_err(|e| UsageError(e.to_string()))?;
        any = true;
    }
    if fa.sensors {
        any = true;
    }
    Ok(any.then_some(HybridSetup {
        friction,
        drives,
        sensors: fa.sensors,
    }))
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

/// `dpend simulate` through the stick–slip automaton.
///
/// # Errors
/// Usage errors (a fixed-step method) and runtime errors.
pub fn simulate(args: &SimulateArgs, cfg: &RunConfig, h: &HybridSetup) -> anyhow::Result<()> {
    let (o, name) = match cfg.method {
        Method::Dopri5(o) => (o, hybrid::Method::Dopri5),
        Method::Dop853(o) => (o, hybrid::Method::Dop853),
        _ => {
            return Err(UsageError(
                "friction and drives need an adaptive method: --method dopri5 or dop853".into(),
            )
            .into())
        }
    };
    let opts = Options {
        method: name,
        rtol: o.tol.rtol()[0],
        atol: o.tol.atol()[0],
        h_max: o.h_max,
        max_steps: o.max_steps,
        ..Options::default()
    };
    let model = HybridPendulum::new(&cfg.pendulum, h.friction, h.drives.clone())
        .map_err(|e| UsageError(e.to_string()))?;
    let x0 = model.state_from_canonical(&cfg.y0);
    let mut columns: Vec<&str> = COLUMNS.to_vec();
    columns.extend(JOINT_COLUMNS);
    if h.sensors {
        columns.extend(SENSOR_COLUMNS);
    }
    let meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": cfg.preset,
        "friction": format!("{:?}", h.friction),
        "drives": format!("{:?}", h.drives),
        "t_end": cfg.t_end, "dt": cfg.dt, "method": cfg.method.name(),
        "rtol": opts.rtol, "atol": opts.atol,
        "modes": "1 slipping forward, -1 slipping backward, 0 stuck",
        "units": "SI; angles in rad, torques in N m, forces in N, energy in J",
    });
    let b0 = model.ledger(&x0).balance();
    let p = model.pendulum();
    let run = |exp: &mut dyn Exporter| -> anyhow::Result<(hybrid::Report, f64, u64)> {
        exp.begin(&meta, &columns)?;
        let mut io_err: Option<io::Error> = None;
        let mut drift: f64 = 0.0;
        let mut rows = 0u64;
        let mut row = Vec::with_capacity(columns.len());
        let rep = hybrid::run(
            &model,
            0.0,
            x0,
            cfg.t_end,
            &Output::Every(cfg.dt),
            &opts,
            |r| {
                let Record::Sample(s) = r else {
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
                if h.sensors {
                    let se = model.sensors(s.t, &s.x, s.mode);
                    row.extend(se.alpha);
                    row.extend(se.pivot_force);
                    row.extend(se.elbow_force);
                    for t in se.torques {
                        row.extend([t.drive, t.friction, t.constraint]);
                    }
                }
                rows += 1;
                if let Err(e) = exp.row(&row) {
                    io_err = Some(e);
                    return ControlFlow::Break(());
                }
                ControlFlow::Continue(())
            },
        );
        if let Some(e) = io_err {
            return Err(e.into());
        }
        let rep = rep.map_err(|e| anyhow::anyhow!("integration failed: {e}"))?;
        exp.end(&json!({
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
        }))?;
        Ok((rep, drift, rows))
    };
    let (rep, drift, rows) = with_exporter(args.format, args.output.as_deref(), run)?;
    if !args.quiet {
        eprintln!(
            "{} rtol={:e} atol={:e} with friction/drives: t = 0 .. {}, {} steps ({} rejected), {} evaluations, {} samples; \
             {} switches (shoulder {}, elbow {}) in {} segments; final modes {}/{}; energy ledger drift max {:.3e} J",
            cfg.method.name(),
            opts.rtol,
            opts.atol,
            rep.t,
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
        );
    }
    Ok(())
}
