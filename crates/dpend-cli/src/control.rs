//! `dpend control`: LQR designs, closed-loop runs and robustness tables
//! (`docs/control.md`).
//!
//! The model comes from the usual layers (preset, scenario file, model
//! flags); the plant's joint friction from the friction flags or the
//! scenario's `[friction]` (viscous, the smooth laws, or the exact
//! stick–slip law, whose automaton then integrates the plant; the
//! controller drives the joints, so drives are refused). Every controller
//! works in joint coordinates `(q1, q2, q̇1, q̇2)`, `q2` relative to link 1.

use crate::args::{FrictionArgs, ModelArgs, SolverArgs, StateArgs};
use crate::error::{note, say, usage, UsageError};
use crate::output::{commit_all, Staged};
use crate::scenario::{layered, nums, Layered, Sources};
use clap::{Args, Subcommand, ValueEnum};
use dpend::analysis::linearize::Input;
use dpend::models::{Friction, Pendulum, Table};
use dpend_control::{
    design, metrics, robustness, simulate, ControlError, Controller, LoopOptions, Lqr,
    LqrController, Noise, Pd, Plant, Stress, SwingUp, SwingUpGains, Target, TorqueTable, Trace,
    Underactuated,
};
use nalgebra::DMatrix;
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `dpend control` subcommands.
#[derive(Debug, Subcommand)]
pub enum ControlCommand {
    /// Design an LQR about an equilibrium (or a held configuration): K, S, the closed-loop eigenvalues.
    #[command(allow_negative_numbers = true)]
    Lqr(LqrArgs),
    /// Run a controller in closed loop: the trajectory with commanded and applied torques, and the benchmark's metrics.
    #[command(allow_negative_numbers = true)]
    Simulate(SimulateArgs),
    /// Success rates of a controller under model error, noise and delay, over ensembles of runs.
    #[command(allow_negative_numbers = true)]
    Robustness(RobustnessArgs),
    /// Region of attraction of an LQR: for each start of a grid, the time from which the closed loop stays in the goal box (NPY + JSON, --png); the same command as `dpend map roa`.
    #[command(allow_negative_numbers = true)]
    Roa(RoaArgs),
}

pub use crate::linearize::AboutArg;

/// Which joints the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputArg {
    /// The shoulder only (a pendubot).
    Shoulder,
    /// The elbow only (an acrobot).
    Elbow,
    /// Both joints.
    Both,
}

impl InputArg {
    fn input(self) -> Input {
        match self {
            InputArg::Shoulder => Input::Shoulder,
            InputArg::Elbow => Input::Elbow,
            InputArg::Both => Input::Both,
        }
    }
    fn count(self) -> usize {
        if self == InputArg::Both {
            2
        } else {
            1
        }
    }
}

/// Where the model comes from.
#[derive(Debug, Args, Clone, Default)]
pub struct ModelSource {
    /// Start from a named scenario (see `dpend presets`); its model is used.
    #[arg(long)]
    pub preset: Option<String>,
    /// Scenario file (TOML; see examples/scenario.toml): its [model] or [rig] (and [friction] for the plant).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// A lab rig's parameter file (YAML; see `dpend simulate --help`): the model, and for the plant its friction and torque limits; not with the model flags.
    #[arg(long, value_name = "FILE.yml")]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub model: ModelArgs,
}

impl ModelSource {
    fn layers(&self) -> Result<(Layered, Pendulum), UsageError> {
        let l = layered(&Sources {
            preset: &self.preset,
            config: &self.config,
            model: &self.model,
            state: &StateArgs::default(),
            solver: &SolverArgs::default(),
            params: &self.params,
            rig: &None,
        })?;
        let p = l.pendulum()?;
        for w in p.warnings() {
            note!("warning: {w}");
        }
        Ok((l, p))
    }
}

/// The LQR's design: where, with which inputs and weights.
#[derive(Debug, Args, Clone)]
pub struct DesignArgs {
    /// The equilibrium to regulate about.
    #[arg(long, value_enum, default_value_t = AboutArg::UpUp)]
    pub about: AboutArg,
    /// Regulate about this configuration at rest instead, held by constant torques: Q1,Q2 (rad; q2 relative to link 1).
    #[arg(long, value_name = "Q1,Q2", allow_hyphen_values = true)]
    pub hold: Option<String>,
    /// The actuated joints.
    #[arg(long, value_enum, default_value_t = InputArg::Elbow)]
    pub input: InputArg,
    /// State weight Q: one value (times the identity), 4 diagonal entries, or 16 entries row by row (q1, q2, q1_dot, q2_dot).
    #[arg(
        long,
        value_name = "Q",
        default_value = "10,10,1,1",
        allow_hyphen_values = true
    )]
    pub q: String,
    /// Input weight R: one value (times the identity), one diagonal entry per input, or all m×m entries row by row.
    #[arg(
        long,
        value_name = "R",
        default_value = "1",
        allow_hyphen_values = true
    )]
    pub r: String,
}

fn weight(name: &str, spec: &str, n: usize) -> Result<DMatrix<f64>, UsageError> {
    let v = nums(spec, &format!("--{name}"), 1..=16)?;
    if v.len() == 1 {
        Ok(DMatrix::identity(n, n) * v[0])
    } else if v.len() == n {
        Ok(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(v)))
    } else if v.len() == n * n {
        Ok(DMatrix::from_row_slice(n, n, &v))
    } else {
        usage(format!(
            "--{name} has {} values; give 1 (a multiple of the identity), {n} (the diagonal) or {} \
             (the whole {n}×{n} matrix, row by row)",
            v.len(),
            n * n
        ))
    }
}

/// `--torque-limit T` or `T1,T2`; `default` without the flag.
fn torque_limit(spec: &Option<String>, default: [f64; 2]) -> Result<[f64; 2], UsageError> {
    let Some(s) = spec else { return Ok(default) };
    match nums(s, "--torque-limit", 1..=64)?.as_slice() {
        [t] => Ok([*t, *t]),
        [a, b] => Ok([*a, *b]),
        _ => usage("--torque-limit takes one value or two (T1,T2)"),
    }
}

/// A usage error (exit 2) as an `anyhow` result.
fn bad<T>(msg: impl Into<String>) -> anyhow::Result<T> {
    Err(UsageError(msg.into()).into())
}

/// A bad option is a usage error (exit 2); the stick-slip plant's
/// integration failing is a runtime error (exit 1).
fn control_error(e: ControlError) -> anyhow::Error {
    match e {
        ControlError::Plant(_) => anyhow::anyhow!("{e}"),
        e => UsageError(e.to_string()).into(),
    }
}

/// Radians per unit of an angle given in degrees (`--degrees`) or radians.
fn angle_scale(degrees: bool) -> f64 {
    if degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    }
}

impl DesignArgs {
    /// The operating point; `--hold` read in degrees with `degrees`.
    fn target(&self, degrees: bool) -> Result<Target, UsageError> {
        match &self.hold {
            Some(s) => {
                let v = nums(s, "--hold", 2..=2)?;
                let k = angle_scale(degrees);
                Ok(Target::Held([v[0] * k, v[1] * k]))
            }
            None => Ok(Target::Equilibrium(self.about.equilibrium())),
        }
    }

    fn design(&self, p: &Pendulum, period: Option<f64>, degrees: bool) -> anyhow::Result<Lqr> {
        let q = weight("q", &self.q, 4)?;
        let r = weight("r", &self.r, self.input.count())?;
        design(p, self.target(degrees)?, self.input.input(), &q, &r, period).map_err(control_error)
    }

    fn target_name(&self) -> String {
        match &self.hold {
            Some(h) => format!("held ({h})"),
            None => self.about.equilibrium().name().to_string(),
        }
    }
}

/// Output format of `control lqr`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LqrFormat {
    /// K, S and the eigenvalues as text.
    Text,
    /// One JSON document.
    Json,
    /// A MATLAB/Octave script defining K, S, A, B and the eigenvalues.
    Matlab,
}

/// `dpend control lqr`.
#[derive(Debug, Args)]
pub struct LqrArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub source: ModelSource,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub design: DesignArgs,
    /// Design a discrete LQR for a controller sampled every PERIOD seconds (zero-order hold) [default: continuous].
    #[arg(long, value_name = "PERIOD")]
    pub period: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = LqrFormat::Text)]
    pub format: LqrFormat,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn text_matrix(out: &mut String, name: &str, m: &DMatrix<f64>) {
    let _ = writeln!(out, "{name} =");
    for r in rows(m) {
        let line: Vec<String> = r.iter().map(|v| format!("{v:>14.6e}")).collect();
        let _ = writeln!(out, "{}", line.join(" "));
    }
    let _ = writeln!(out);
}

fn matlab_matrix(out: &mut String, name: &str, m: &DMatrix<f64>) {
    let body: Vec<String> = rows(m)
        .iter()
        .map(|r| {
            r.iter()
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    let _ = writeln!(out, "{name} = [{}];", body.join("; "));
}

fn eig_text(e: &[(f64, f64)]) -> String {
    e.iter()
        .map(|(re, im)| {
            if *im == 0.0 {
                format!("{re:.6}")
            } else {
                format!("{re:.6}{im:+.6}i")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `dpend control lqr`.
pub fn lqr(args: &LqrArgs) -> anyhow::Result<()> {
    let (layers, p) = args.source.layers()?;
    if let Some(dt) = args.period {
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("--period {dt}: must be a finite number > 0 (s)"));
        }
    }
    let lqr = args.design.design(&p, args.period, false)?;
    let s = &lqr.solution;
    let inputs = lqr.point.input.names();
    let mut out = String::new();
    match args.format {
        LqrFormat::Json => {
            let doc = json!({
                "dpend": env!("CARGO_PKG_VERSION"),
                "preset": layers.preset_name(),
                "model": {"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients(),
                          "coupling": p.coupling()},
                "about": args.design.target_name(),
                "state": ["q1", "q2", "q1_dot", "q2_dot"],
                "x0": lqr.point.x,
                "inputs": inputs,
                "holding_torque": lqr.point.u,
                "period": lqr.period,
                "Q": rows(&lqr.q), "R": rows(&lqr.r),
                "A": rows(&lqr.point.a), "B": rows(&lqr.point.b),
                "K": rows(&s.k), "S": rows(&s.s),
                "eigenvalues": s.eigenvalues.iter().map(|(re, im)| json!([re, im])).collect::<Vec<_>>(),
                "residual": s.residual,
            });
            let _ = writeln!(out, "{doc}");
        }
        LqrFormat::Matlab => {
            let _ = writeln!(
                out,
                "% dpend control lqr: {} about {}, inputs {}; state (q1, q2, q1_dot, q2_dot); u = u0 - K (x - x0)",
                if lqr.period.is_some() { "discrete" } else { "continuous" },
                args.design.target_name(),
                inputs.join(", ")
            );
            matlab_matrix(&mut out, "A", &lqr.point.a);
            matlab_matrix(&mut out, "B", &lqr.point.b);
            matlab_matrix(&mut out, "Q", &lqr.q);
            matlab_matrix(&mut out, "R", &lqr.r);
            matlab_matrix(&mut out, "K", &s.k);
            matlab_matrix(&mut out, "S", &s.s);
            let x0: Vec<String> = lqr.point.x.iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(out, "x0 = [{}];", x0.join("; "));
            let u0: Vec<String> = lqr.point.u.iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(out, "u0 = [{}];", u0.join("; "));
            let ev: Vec<String> = s
                .eigenvalues
                .iter()
                .map(|(re, im)| format!("{re:e}{im:+e}i"))
                .collect();
            let _ = writeln!(out, "eigenvalues = [{}];", ev.join("; "));
        }
        LqrFormat::Text => {
            let _ = writeln!(
                out,
                "LQR ({}) about {}: state (q1, q2, q1_dot, q2_dot), input {}",
                match lqr.period {
                    Some(dt) => format!("discrete, period {dt} s"),
                    None => "continuous".into(),
                },
                args.design.target_name(),
                inputs.join(", ")
            );
            let _ = writeln!(
                out,
                "u = u0 - K (x - x0), x0 = {:?}, u0 = {:?} N m\n",
                lqr.point.x, lqr.point.u
            );
            text_matrix(&mut out, "K", &s.k);
            text_matrix(&mut out, "S", &s.s);
            let _ = writeln!(
                out,
                "closed-loop eigenvalues ({}): {}",
                if lqr.period.is_some() {
                    "of A_d - B_d K, inside the unit circle"
                } else {
                    "of A - B K, in the left half plane"
                },
                eig_text(&s.eigenvalues)
            );
            let _ = writeln!(out, "Riccati residual (relative): {:.3e}", s.residual);
        }
    }
    say!("{}", out.trim_end());
    Ok(())
}

/// The controller of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// LQR about --about (or --hold), designed discrete at the controller's rate.
    Lqr,
    /// Energy swing-up of the acrobot (--input elbow) or pendubot (--input shoulder), handing over to LQR near the top.
    Swingup,
    /// PD on the joint angles toward --target (with --computed-torque: through the model, both inputs).
    Pd,
    /// Open-loop torque tables (--table-shoulder, --table-elbow: CSV time,torque).
    Table,
}

/// The closed loop: controller, actuators, sensors, run.
#[derive(Debug, Args, Clone)]
pub struct LoopArgs {
    /// The controller.
    #[arg(long, value_enum, default_value_t = ControllerArg::Lqr)]
    pub controller: ControllerArg,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub design: DesignArgs,
    /// Start (q1, q2, q1_dot, q2_dot), rad and rad/s [default: 5° off the target for lqr and pd, hanging at rest otherwise].
    #[arg(long, value_name = "Q1,Q2,QD1,QD2", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Read --start and --hold in degrees.
    #[arg(long, visible_alias = "deg")]
    pub degrees: bool,
    /// End time, s, > 0.
    #[arg(long, default_value_t = 10.0)]
    pub t_end: f64,
    /// Controller rate, Hz, > 0.
    #[arg(long, default_value_t = 500.0)]
    pub rate: f64,
    /// RK4 steps of the plant per controller sample, >= 1 (smooth friction; the stick-slip plant is adaptive, --tolerance).
    #[arg(long, default_value_t = 2)]
    pub substeps: usize,
    /// Tolerance (rtol = atol) of the stick-slip plant's Dopri5, in [1e-14, 1e-2] (with stiction: the exact friction law and a breakaway torque).
    #[arg(long, default_value_t = 1e-10)]
    pub tolerance: f64,
    /// Measurement and torque noise: ANGLE,VELOCITY[,TORQUE] standard deviations (rad, rad/s, N m).
    #[arg(long, value_name = "SA,SV[,ST]", allow_hyphen_values = true)]
    pub noise: Option<String>,
    /// Input delay, s, >= 0 and shorter than the run.
    #[arg(long, default_value_t = 0.0)]
    pub delay: f64,
    /// Time constant of the motors' torque response, s (0: instantaneous).
    #[arg(long, default_value_t = 0.0)]
    pub time_constant: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Swing-up gains KE,KD,KP,KV [default: the platform's, docs/control.md].
    #[arg(long, value_name = "KE,KD,KP,KV", allow_hyphen_values = true)]
    pub gains: Option<String>,
    /// Swing-up: the LQR takes over below this cost to go [default: the platform's].
    #[arg(long)]
    pub switch_cost: Option<f64>,
    /// PD gains KP1,KP2 (N m/rad; 1/s² with --computed-torque).
    #[arg(
        long,
        value_name = "KP1,KP2",
        default_value = "20,20",
        allow_hyphen_values = true
    )]
    pub kp: String,
    /// PD gains KD1,KD2 (N m s/rad; 1/s with --computed-torque).
    #[arg(
        long,
        value_name = "KD1,KD2",
        default_value = "2,2",
        allow_hyphen_values = true
    )]
    pub kd: String,
    /// PD target Q1,Q2 [default: the --about equilibrium].
    #[arg(long, value_name = "Q1,Q2", allow_hyphen_values = true)]
    pub target: Option<String>,
    /// PD through the model (computed torque); needs --input both.
    #[arg(long)]
    pub computed_torque: bool,
    /// Torque table of the shoulder (CSV: time, torque).
    #[arg(long, value_name = "FILE.csv")]
    pub table_shoulder: Option<PathBuf>,
    /// Torque table of the elbow (CSV: time, torque).
    #[arg(long, value_name = "FILE.csv")]
    pub table_elbow: Option<PathBuf>,
}

/// `dpend control simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub source: ModelSource,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub friction: FrictionArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: LoopArgs,
    /// Write the trajectory here (.csv or .json) instead of stdout; written whole or not at all.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also draw angles, velocities and torques against time (.png or .svg).
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// No metrics on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// A closed loop ready to run: plant, controller factory inputs, options.
pub struct Setup {
    /// The model (the controller's and, with friction, the plant's).
    pub pendulum: Pendulum,
    /// The plant.
    pub plant: Plant,
    /// The loop's options.
    pub opts: LoopOptions,
    /// The start.
    pub x0: [f64; 4],
    /// The LQR used (lqr and swingup), for R in the metrics and the report.
    pub lqr: Option<Lqr>,
    args: LoopArgs,
}

impl Setup {
    /// Build the closed loop from the arguments.
    ///
    /// # Errors
    /// A usage error naming the bad value.
    pub fn new(source: &ModelSource, fa: &FrictionArgs, args: &LoopArgs) -> anyhow::Result<Self> {
        let (layers, p) = source.layers()?;
        let friction = match layers.forces(fa)? {
            Some(f) => {
                if f.drives.any() {
                    return bad(
                        "the closed loop's controller drives the joints: leave out the drive \
                         torques and pivot motion (--shoulder-torque, --elbow-torque, --pivot, \
                         [drive])",
                    );
                }
                f.friction
            }
            None => Friction::default(),
        };
        // --torque-limit is one of the friction and drive flags; without it
        // a rig's limits apply.
        let rig_limits = layers
            .rig()
            .map_or([f64::INFINITY; 2], |r| r.params.torque_limits());
        let limit = torque_limit(&fa.torque_limit, rig_limits)?;
        let noise = match &args.noise {
            None => Noise::default(),
            Some(s) => {
                let v = nums(s, "--noise", 1..=64)?;
                match v.as_slice() {
                    [a, b] => Noise {
                        angle: *a,
                        velocity: *b,
                        torque: 0.0,
                    },
                    [a, b, c] => Noise {
                        angle: *a,
                        velocity: *b,
                        torque: *c,
                    },
                    _ => return bad("--noise takes ANGLE,VELOCITY or ANGLE,VELOCITY,TORQUE"),
                }
            }
        };
        let opts = LoopOptions {
            t_end: args.t_end,
            rate: args.rate,
            input: args.design.input.input(),
            torque_limit: limit,
            delay: args.delay,
            time_constant: args.time_constant,
            noise,
            seed: args.seed,
            substeps: args.substeps,
            tolerance: args.tolerance,
        };
        opts.check().map_err(control_error)?;
        let scale = angle_scale(args.degrees);
        let design = &args.design;
        let lqr = match args.controller {
            ControllerArg::Lqr | ControllerArg::Swingup => {
                Some(design.design(&p, Some(1.0 / args.rate), args.degrees)?)
            }
            _ => None,
        };
        let target = lqr.as_ref().map(|l| l.point.x).unwrap_or_else(|| {
            let e = design.about.equilibrium();
            let [t1, t2] = dpend::analysis::linearize::equilibrium_angles(e);
            [t1, dpend_control::wrap(t2 - t1), 0.0, 0.0]
        });
        let x0 = match &args.start {
            Some(s) => {
                let v = nums(s, "--start", 4..=4)?;
                [v[0] * scale, v[1] * scale, v[2] * scale, v[3] * scale]
            }
            None => match args.controller {
                ControllerArg::Lqr | ControllerArg::Pd => {
                    let d = 5f64.to_radians();
                    [target[0] + d, target[1] - d, 0.0, 0.0]
                }
                _ => [0.0; 4],
            },
        };
        Ok(Self {
            pendulum: p,
            plant: Plant {
                pendulum: p,
                friction,
            },
            opts,
            x0,
            lqr,
            args: args.clone(),
        })
    }

    /// A fresh controller.
    ///
    /// # Errors
    /// A usage error for bad controller options.
    pub fn controller(&self) -> anyhow::Result<Box<dyn Controller + Send>> {
        let a = &self.args;
        let p = self.pendulum;
        match a.controller {
            ControllerArg::Lqr => {
                let lqr = self
                    .lqr
                    .as_ref()
                    .ok_or_else(|| UsageError("no LQR".into()))?;
                Ok(Box::new(LqrController::new(lqr)))
            }
            ControllerArg::Swingup => {
                let lqr = self
                    .lqr
                    .as_ref()
                    .ok_or_else(|| UsageError("no LQR".into()))?;
                let kind =
                    match a.design.input {
                        InputArg::Elbow => Underactuated::Acrobot,
                        InputArg::Shoulder => Underactuated::Pendubot,
                        InputArg::Both => return bad(
                            "--controller swingup is for an acrobot (--input elbow) or a pendubot \
                             (--input shoulder)",
                        ),
                    };
                if a.design.hold.is_some() || a.design.about != AboutArg::UpUp {
                    return bad(
                        "--controller swingup swings up to up-up: leave out --about and --hold",
                    );
                }
                let mut g = match kind {
                    Underactuated::Acrobot => SwingUpGains::PLATFORM_ACROBOT,
                    Underactuated::Pendubot => SwingUpGains::PLATFORM_PENDUBOT,
                };
                if let Some(s) = &a.gains {
                    let v = nums(s, "--gains", 4..=4)?;
                    (g.ke, g.kd, g.kp, g.kv) = (v[0], v[1], v[2], v[3]);
                }
                if let Some(c) = a.switch_cost {
                    g.switch_cost = c;
                }
                Ok(Box::new(
                    SwingUp::new(p, kind, g, lqr).map_err(control_error)?,
                ))
            }
            ControllerArg::Pd => {
                let kp = nums(&a.kp, "--kp", 2..=2)?;
                let kd = nums(&a.kd, "--kd", 2..=2)?;
                let scale = angle_scale(a.degrees);
                let target = match &a.target {
                    Some(s) => {
                        let v = nums(s, "--target", 2..=2)?;
                        [v[0] * scale, v[1] * scale, 0.0, 0.0]
                    }
                    None => {
                        let e = a.design.about.equilibrium();
                        let [t1, t2] = dpend::analysis::linearize::equilibrium_angles(e);
                        [t1, dpend_control::wrap(t2 - t1), 0.0, 0.0]
                    }
                };
                if a.computed_torque && a.design.input != InputArg::Both {
                    return bad("--computed-torque needs both joints actuated: --input both");
                }
                Ok(Box::new(Pd {
                    target,
                    kp: [kp[0], kp[1]],
                    kd: [kd[0], kd[1]],
                    model: a.computed_torque.then_some(p),
                }))
            }
            ControllerArg::Table => {
                let read = |f: &Option<PathBuf>| -> anyhow::Result<Option<Table>> {
                    let Some(path) = f else { return Ok(None) };
                    let text = crate::scenario::read_limited(path, 64 << 20, "torque table")?;
                    Table::from_csv(&text)
                        .map(Some)
                        .map_err(|e| UsageError(format!("{}: {e}", path.display())).into())
                };
                let tables = [read(&a.table_shoulder)?, read(&a.table_elbow)?];
                if tables.iter().all(Option::is_none) {
                    return bad(
                        "--controller table needs --table-shoulder FILE.csv and/or --table-elbow FILE.csv",
                    );
                }
                Ok(Box::new(TorqueTable { tables }))
            }
        }
    }

    /// The torque weight of the metrics: the LQR's R per joint, else I.
    pub fn r_weight(&self) -> [[f64; 2]; 2] {
        let Some(l) = &self.lqr else {
            return [[1.0, 0.0], [0.0, 1.0]];
        };
        match l.point.input {
            Input::Shoulder => [[l.r[(0, 0)], 0.0], [0.0, 0.0]],
            Input::Elbow => [[0.0, 0.0], [0.0, l.r[(0, 0)]]],
            _ => [[l.r[(0, 0)], l.r[(0, 1)]], [l.r[(1, 0)], l.r[(1, 1)]]],
        }
    }
}

/// The columns of a closed-loop trajectory. `lqr` is 1 where the LQR is in
/// charge (the handover of a swing-up is where it turns 1 for good);
/// `tau1_limit` and `tau2_limit` are the most torque each joint can get, N m
/// (`inf`: no limit; 0: the joint is not driven), the same on every row.
pub const COLUMNS: [&str; 18] = [
    "t",
    "q1",
    "q2",
    "q1_dot",
    "q2_dot",
    "q1_meas",
    "q2_meas",
    "q1_dot_meas",
    "q2_dot_meas",
    "tau1_cmd",
    "tau2_cmd",
    "tau1",
    "tau2",
    "energy",
    "lqr",
    "tip_height",
    "tau1_limit",
    "tau2_limit",
];

/// The most torque each joint of the loop can get, N m: its limit where it
/// is driven (infinite without one), 0 where it is not.
pub fn joint_limits(opts: &LoopOptions) -> [f64; 2] {
    let driven = match opts.input {
        Input::Shoulder => [true, false],
        Input::Elbow => [false, true],
        Input::None => [false, false],
        _ => [true, true],
    };
    [0, 1].map(|j| if driven[j] { opts.torque_limit[j] } else { 0.0 })
}

/// The columns a stick-slip plant adds: each joint's mode per sample.
pub const MODE_COLUMNS: [&str; 2] = ["shoulder_mode", "elbow_mode"];

/// `1` slipping forward, `-1` backward, `0` stuck (as `dpend simulate`).
fn mode_number(m: dpend::hybrid::JointMode) -> i8 {
    match m {
        dpend::hybrid::JointMode::SlipPositive => 1,
        dpend::hybrid::JointMode::SlipNegative => -1,
        dpend::hybrid::JointMode::Stick => 0,
    }
}

fn csv(tr: &Trace, p: &Pendulum, limits: [f64; 2]) -> String {
    let mut s = String::with_capacity(tr.t.len() * 200);
    let modes = !tr.joint_mode.is_empty();
    let _ = write!(s, "{}", COLUMNS.join(","));
    if modes {
        let _ = write!(s, ",{}", MODE_COLUMNS.join(","));
    }
    let _ = writeln!(s);
    for k in 0..tr.t.len() {
        let (x, m, c, a) = (tr.x[k], tr.measured[k], tr.commanded[k], tr.applied[k]);
        let vals = [
            tr.t[k],
            x[0],
            x[1],
            x[2],
            x[3],
            m[0],
            m[1],
            m[2],
            m[3],
            c[0],
            c[1],
            a[0],
            a[1],
            tr.energy[k],
        ];
        let line: Vec<String> = vals.iter().map(|v| format!("{v}")).collect();
        let _ = write!(
            s,
            "{},{},{},{},{}",
            line.join(","),
            u8::from(tr.mode[k] == "lqr"),
            dpend_control::metrics::tip_height(p, &x),
            limits[0],
            limits[1]
        );
        if let Some(m) = tr.joint_mode.get(k) {
            let _ = write!(s, ",{},{}", mode_number(m[0]), mode_number(m[1]));
        }
        let _ = writeln!(s);
    }
    s
}

/// When the LQR takes over for good (a swing-up's handover; the figure's
/// definition, `dpend_plot::ControlPlot::handover`).
fn lqr_from(tr: &Trace) -> Option<f64> {
    let lqr: Vec<bool> = tr.mode.iter().map(|m| *m == "lqr").collect();
    dpend_plot::ControlPlot::handover(&tr.t, &lqr)
}

fn json_doc(tr: &Trace, p: &Pendulum, m: &dpend_control::Metrics, setup: &Setup) -> String {
    let col = |f: &dyn Fn(usize) -> f64| (0..tr.t.len()).map(f).collect::<Vec<f64>>();
    let mut doc = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "controller": format!("{:?}", setup.args.controller).to_lowercase(),
        "input": setup.opts.input.names(),
        "rate": setup.opts.rate, "torque_limit": setup.opts.torque_limit.map(|v| if v.is_finite() { json!(v) } else { json!(null) }),
        "delay": setup.opts.delay, "time_constant": setup.opts.time_constant,
        "noise": {"angle": setup.opts.noise.angle, "velocity": setup.opts.noise.velocity, "torque": setup.opts.noise.torque},
        "seed": setup.opts.seed,
        "start": setup.x0,
        "metrics": metrics_json(m),
        "lqr_from": lqr_from(tr),
        "t": tr.t,
        "q1": col(&|k| tr.x[k][0]), "q2": col(&|k| tr.x[k][1]),
        "q1_dot": col(&|k| tr.x[k][2]), "q2_dot": col(&|k| tr.x[k][3]),
        "tau1_cmd": col(&|k| tr.commanded[k][0]), "tau2_cmd": col(&|k| tr.commanded[k][1]),
        "tau1": col(&|k| tr.applied[k][0]), "tau2": col(&|k| tr.applied[k][1]),
        "energy": tr.energy,
        "mode": tr.mode,
        "tip_height": col(&|k| dpend_control::metrics::tip_height(p, &tr.x[k])),
    });
    if setup.plant.sticks() {
        let n = tr.switch_counts();
        let mode = |j: usize| {
            tr.joint_mode
                .iter()
                .map(|m| mode_number(m[j]))
                .collect::<Vec<_>>()
        };
        doc["plant"] = json!({"friction": "exact stick-slip", "tolerance": setup.opts.tolerance});
        doc["modes"] = json!("1 slipping forward, -1 slipping backward, 0 stuck");
        doc["shoulder_mode"] = json!(mode(0));
        doc["elbow_mode"] = json!(mode(1));
        doc["switches"] = json!({"shoulder": n[0], "elbow": n[1]});
    }
    doc.to_string()
}

fn metrics_json(m: &dpend_control::Metrics) -> serde_json::Value {
    json!({
        "swingup_time": m.swingup_time, "energy": m.energy, "max_torque": m.max_torque,
        "integrated_torque": m.integrated_torque, "torque_cost": m.torque_cost,
        "smoothness": m.smoothness, "velocity_cost": m.velocity_cost, "success": m.success,
    })
}

fn metrics_text(m: &dpend_control::Metrics) -> String {
    format!(
        "swing-up time {}, energy {:.4} J, max torque {:.4} N m, integrated torque {:.4} N m s, \
         torque cost {:.4}, smoothness {:.4} N m, velocity cost {:.4}, success (at upright) {}",
        m.swingup_time
            .map_or("- (tip not up at the end)".to_string(), |t| format!(
                "{t:.3} s"
            )),
        m.energy,
        m.max_torque,
        m.integrated_torque,
        m.torque_cost,
        m.smoothness,
        m.velocity_cost,
        if m.success { "yes" } else { "no" }
    )
}

fn is_json(path: &Path) -> Result<bool, UsageError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(false),
        Some("json") => Ok(true),
        _ => usage(format!(
            "--output {}: give a .csv or .json file",
            path.display()
        )),
    }
}

/// Render `fig` into the staged file `f` (PNG or SVG by `path`'s extension).
fn render(fig: &dpend_plot::ControlPlot, path: &Path, f: &Staged) -> anyhow::Result<()> {
    use std::io::Write as _;
    let theme = dpend_plot::Theme::default();
    let size = dpend_plot::Figure::default_size(fig);
    let bytes = match dpend_plot::ImageFormat::from_path(path)? {
        dpend_plot::ImageFormat::Png => dpend_plot::render_png(fig, size, &theme)?,
        dpend_plot::ImageFormat::Svg => dpend_plot::render_svg(fig, size, &theme)?.into_bytes(),
    };
    f.file().write_all(&bytes)?;
    Ok(())
}

/// Stage `path` for `--flag`, naming both in the error.
fn stage(flag: &str, path: &Path) -> Result<Staged, UsageError> {
    Staged::new(path).map_err(|e| UsageError(format!("--{flag} {}: {e:#}", path.display())))
}

/// `dpend control simulate`.
pub fn simulate_cmd(args: &SimulateArgs) -> anyhow::Result<()> {
    let setup = Setup::new(&args.source, &args.friction, &args.run)?;
    let json_out = args
        .output
        .as_deref()
        .map(is_json)
        .transpose()?
        .unwrap_or(false);
    if let Some(png) = &args.png {
        dpend_plot::ImageFormat::from_path(png).map_err(|e| UsageError(format!("--png: {e}")))?;
    }
    let mut c = setup.controller()?;
    // Outputs are staged before the run (a bad path fails first) and
    // renamed into place together at the end.
    let out_file = args
        .output
        .as_deref()
        .map(|p| stage("output", p))
        .transpose()?;
    let png_file = args.png.as_deref().map(|p| stage("png", p)).transpose()?;
    let tr = simulate(&setup.plant, c.as_mut(), setup.x0, &setup.opts).map_err(control_error)?;
    let m = metrics(&setup.pendulum, &tr, setup.r_weight());
    let text = if json_out {
        json_doc(&tr, &setup.pendulum, &m, &setup)
    } else {
        csv(&tr, &setup.pendulum, joint_limits(&setup.opts))
    };
    let mut files = Vec::new();
    if let (Some(f), Some(path)) = (png_file, &args.png) {
        render(&control_figure(&tr, &setup), path, &f)?;
        files.push(f);
    }
    match out_file {
        Some(f) => {
            use std::io::Write as _;
            f.file().write_all(text.as_bytes())?;
            files.push(f);
            commit_all(files)?;
        }
        None => {
            commit_all(files)?;
            say!("{}", text.trim_end());
        }
    }
    if !args.quiet {
        let handover = lqr_from(&tr)
            .map(|t| format!("; LQR from {t:.3} s to the end"))
            .unwrap_or_default();
        let stick = if setup.plant.sticks() {
            let n = tr.switch_counts();
            let last = tr.joint_mode.last().map_or("-/-".to_string(), |m| {
                format!("{}/{}", m[0].name(), m[1].name())
            });
            format!(
                "; {} stick-slip switches (shoulder {}, elbow {}), final modes {last}",
                n[0] + n[1],
                n[0],
                n[1]
            )
        } else {
            String::new()
        };
        note!("{}{handover}{stick}", metrics_text(&m));
    }
    Ok(())
}

fn control_figure(tr: &Trace, setup: &Setup) -> dpend_plot::ControlPlot {
    dpend_plot::ControlPlot {
        t: tr.t.clone(),
        q: [0, 1].map(|j| tr.x.iter().map(|x| x[j]).collect()),
        qd: [0, 1].map(|j| tr.x.iter().map(|x| x[2 + j]).collect()),
        commanded: [0, 1].map(|j| tr.commanded.iter().map(|x| x[j]).collect()),
        applied: [0, 1].map(|j| tr.applied.iter().map(|x| x[j]).collect()),
        actuated: match setup.opts.input {
            Input::Shoulder => [true, false],
            Input::Elbow => [false, true],
            _ => [true, true],
        },
        limit: setup.opts.torque_limit,
        lqr: tr.mode.iter().map(|m| *m == "lqr").collect(),
        title: format!(
            "dpend control: {} ({}), {} Hz{}",
            format!("{:?}", setup.args.controller).to_lowercase(),
            setup.opts.input.names().join(", "),
            setup.opts.rate,
            if setup.opts.torque_limit.iter().all(|l| l.is_finite()) {
                format!(
                    ", limit {} N m",
                    setup.opts.torque_limit[0].max(setup.opts.torque_limit[1])
                )
            } else {
                String::new()
            }
        ),
    }
}

/// `dpend control robustness`.
#[derive(Debug, Args)]
pub struct RobustnessArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub source: ModelSource,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub friction: FrictionArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: LoopArgs,
    /// Runs per stress level.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Model error levels (relative, each parameter scaled by a factor in [1 - L, 1 + L]).
    #[arg(long, value_name = "L1,L2,...", default_value = "0.1,0.25")]
    pub model_error: String,
    /// Velocity noise levels, rad/s.
    #[arg(long, value_name = "S1,S2,...", default_value = "0.05,0.2")]
    pub velocity_noise: String,
    /// Torque noise levels, N m.
    #[arg(long, value_name = "S1,S2,...", default_value = "0.1,0.5")]
    pub torque_noise: String,
    /// Delays, s.
    #[arg(long, value_name = "D1,D2,...", default_value = "0.01,0.05")]
    pub delays: String,
    /// Write the table here (.csv or .json) instead of stdout.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also draw the success rates as bars, one per stress level (.png or .svg).
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
}

/// The bar of one robustness row: its label and colour group.
fn robustness_bar(r: &dpend_control::RobustnessRow) -> dpend_plot::RobustnessBar {
    let v = r.stress.level();
    let (label, group) = match r.stress {
        Stress::Nominal => ("nominal".to_string(), 0),
        Stress::Model(_) => (format!("model error ±{} %", 100.0 * v), 1),
        Stress::VelocityNoise(_) => (format!("velocity noise {v} rad/s"), 2),
        Stress::TorqueNoise(_) => (format!("torque noise {v} N m"), 3),
        Stress::Delay(_) => (format!("delay {} ms", 1000.0 * v), 4),
    };
    dpend_plot::RobustnessBar {
        label,
        group,
        successes: r.successes,
        runs: r.runs,
    }
}

/// `dpend control robustness`.
pub fn robustness_cmd(args: &RobustnessArgs) -> anyhow::Result<()> {
    let setup = Setup::new(&args.source, &args.friction, &args.run)?;
    setup.controller()?; // the options are checked before the ensembles start
    if let Some(png) = &args.png {
        dpend_plot::ImageFormat::from_path(png).map_err(|e| UsageError(format!("--png: {e}")))?;
    }
    let mut stresses = vec![Stress::Nominal];
    for (spec, name, f) in [
        (
            &args.model_error,
            "model-error",
            Stress::Model as fn(f64) -> Stress,
        ),
        (
            &args.velocity_noise,
            "velocity-noise",
            Stress::VelocityNoise,
        ),
        (&args.torque_noise, "torque-noise", Stress::TorqueNoise),
        (&args.delays, "delays", Stress::Delay),
    ] {
        if !spec.trim().is_empty() && spec.trim() != "none" {
            stresses.extend(nums(spec, &format!("--{name}"), 1..=64)?.into_iter().map(f));
        }
    }
    let make = || -> Box<dyn Controller> {
        match setup.controller() {
            Ok(c) => c,
            // Checked above: the same options make the same controller.
            Err(_) => Box::new(TorqueTable::default()),
        }
    };
    let json_out = args
        .output
        .as_deref()
        .map(is_json)
        .transpose()?
        .unwrap_or(false);
    let rows = robustness(
        &setup.plant,
        &make,
        setup.x0,
        &setup.opts,
        &stresses,
        args.runs,
        setup.opts.seed,
    )
    .map_err(control_error)?;
    let text = if json_out {
        json!({
            "dpend": env!("CARGO_PKG_VERSION"),
            "controller": format!("{:?}", setup.args.controller).to_lowercase(),
            "runs": args.runs,
            "rows": rows.iter().map(|r| json!({
                "stress": r.stress.kind(), "level": r.stress.level(), "successes": r.successes,
                "runs": r.runs, "rate": r.rate(), "mean_swingup_time": r.mean_swingup_time,
            })).collect::<Vec<_>>(),
        })
        .to_string()
            + "\n"
    } else {
        let mut s = String::from("stress,level,successes,runs,rate,mean_swingup_time\n");
        for r in &rows {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                r.stress.kind(),
                r.stress.level(),
                r.successes,
                r.runs,
                r.rate(),
                r.mean_swingup_time.map_or(String::new(), |t| t.to_string())
            );
        }
        s
    };
    let mut files = Vec::new();
    if let Some(path) = &args.png {
        use std::io::Write as _;
        let f = stage("png", path)?;
        let fig = dpend_plot::RobustnessPlot {
            bars: rows.iter().map(robustness_bar).collect(),
            title: format!(
                "{} controller: success over {} runs per stress",
                format!("{:?}", setup.args.controller).to_lowercase(),
                args.runs
            ),
        };
        let theme = dpend_plot::Theme::default();
        let size = dpend_plot::Figure::default_size(&fig);
        let bytes = match dpend_plot::ImageFormat::from_path(path)? {
            dpend_plot::ImageFormat::Png => dpend_plot::render_png(&fig, size, &theme)?,
            dpend_plot::ImageFormat::Svg => {
                dpend_plot::render_svg(&fig, size, &theme)?.into_bytes()
            }
        };
        f.file().write_all(&bytes)?;
        files.push(f);
    }
    match &args.output {
        Some(path) => {
            use std::io::Write as _;
            let f = stage("output", path)?;
            f.file().write_all(text.as_bytes())?;
            files.push(f);
            commit_all(files)?;
        }
        None => {
            commit_all(files)?;
            say!("{}", text.trim_end())
        }
    }
    Ok(())
}

/// `dpend control`.
pub fn control(cmd: &ControlCommand) -> anyhow::Result<()> {
    match cmd {
        ControlCommand::Lqr(a) => lqr(a),
        ControlCommand::Simulate(a) => simulate_cmd(a),
        ControlCommand::Robustness(a) => robustness_cmd(a),
        ControlCommand::Roa(a) => roa_cmd(a),
    }
}

/// The controller whose region of attraction is mapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RoaControllerArg {
    /// The LQR of --about (or --hold), --input, --q, --r, designed discrete at --rate.
    Lqr,
}

/// `dpend control roa` and `dpend map roa` (one command, two names).
#[derive(Debug, Args)]
pub struct RoaArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub source: ModelSource,
    /// The controller: the LQR (the only one mapped so far).
    #[arg(long, value_enum, default_value_t = RoaControllerArg::Lqr)]
    pub controller: RoaControllerArg,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub design: DesignArgs,
    /// Column axis, NAME=FROM:TO:N: absolute values of theta1, theta2, omega1, omega2, or of the joint coordinates q1, q2, q1_dot, q2_dot (rad, rad/s; degrees with --degrees); the other components at the target's.
    #[arg(long, value_name = "NAME=FROM:TO:N", allow_hyphen_values = true)]
    pub x: String,
    /// Row axis, as --x (the same family: both absolute or both joint).
    #[arg(long, value_name = "NAME=FROM:TO:N", allow_hyphen_values = true)]
    pub y: String,
    /// Read the axes (angles in degrees, velocities in degrees per second) and --hold in degrees.
    #[arg(long, visible_alias = "deg")]
    pub degrees: bool,
    /// End time of every run, s, > 0.
    #[arg(long, default_value_t = 5.0)]
    pub t_end: f64,
    /// Controller rate, Hz (the LQR is designed discrete at it).
    #[arg(long, default_value_t = 500.0)]
    pub rate: f64,
    /// RK4 steps per sample, >= 1.
    #[arg(long, default_value_t = 1)]
    pub substeps: usize,
    /// Torque limit, N m: T or T1,T2 [default: the rig's tl1, tl2, else none].
    #[arg(long, value_name = "T|T1,T2", allow_hyphen_values = true)]
    pub torque_limit: Option<String>,
    /// The goal box around the target: |e| per component (q1, q2, q1_dot, q2_dot).
    #[arg(long, value_name = "E1,E2,E3,E4", default_value = "0.05,0.05,0.5,0.5")]
    pub tolerance: String,
    /// The map, NPY (float64, shape (ny, nx): settle time in s, NaN where not caught); the axes and the design go to FILE.json beside it.
    #[arg(long, short = 'o', value_name = "FILE.npy")]
    pub output: PathBuf,
    /// Also draw the map (.png or .svg).
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// No summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// One parsed ROA axis: the coordinate, whether it is absolute, the values.
struct RoaAxisSpec {
    name: String,
    index: usize,
    absolute: bool,
    from: f64,
    to: f64,
    n: usize,
}

impl RoaAxisSpec {
    fn value(&self, k: usize) -> f64 {
        if self.n <= 1 {
            self.from
        } else {
            self.from + (self.to - self.from) * k as f64 / (self.n - 1) as f64
        }
    }
}

fn roa_axis(flag: &str, spec: &str, degrees: bool) -> Result<RoaAxisSpec, UsageError> {
    let err = || {
        UsageError(format!(
            "--{flag} `{spec}`: expected NAME=FROM:TO:N with NAME one of theta1, theta2, omega1, \
             omega2, q1, q2, q1_dot, q2_dot and N in 1..=4096"
        ))
    };
    let (name, range) = spec.split_once('=').ok_or_else(err)?;
    let (index, absolute) = match name.trim() {
        "theta1" => (0, true),
        "theta2" => (1, true),
        "omega1" => (2, true),
        "omega2" => (3, true),
        "q1" => (0, false),
        "q2" => (1, false),
        "q1_dot" => (2, false),
        "q2_dot" => (3, false),
        _ => return Err(err()),
    };
    let parts: Vec<&str> = range.split(':').collect();
    let [a, b, n] = parts.as_slice() else {
        return Err(err());
    };
    let (from, to): (f64, f64) = (
        a.trim().parse().map_err(|_| err())?,
        b.trim().parse().map_err(|_| err())?,
    );
    let n: usize = n.trim().parse().map_err(|_| err())?;
    if !(from.is_finite() && to.is_finite()) || n == 0 || n > 4096 {
        return Err(err());
    }
    let scale = angle_scale(degrees);
    Ok(RoaAxisSpec {
        name: name.trim().to_string(),
        index,
        absolute,
        from: from * scale,
        to: to * scale,
        n,
    })
}

/// `dpend control roa`, also spelled `dpend map roa`.
pub fn roa_cmd(args: &RoaArgs) -> anyhow::Result<()> {
    use std::io::Write as _;
    crate::npy::check_file_name("output", &args.output)?;
    let (layers, p) = args.source.layers()?;
    let ax = roa_axis("x", &args.x, args.degrees)?;
    let ay = roa_axis("y", &args.y, args.degrees)?;
    if ax.absolute != ay.absolute {
        return bad(
            "--x and --y must both be absolute (theta, omega) or both joint (q, q_dot) coordinates",
        );
    }
    if ax.n * ay.n > dpend_control::roa::MAX_STARTS {
        return bad(format!(
            "--x × --y = {} × {} starts; a map may have at most 2048² = {} (they are held in \
             memory): lower the counts",
            ax.n,
            ay.n,
            dpend_control::roa::MAX_STARTS
        ));
    }
    if ax.index == ay.index {
        return bad(format!(
            "--x and --y are both {}: give two coordinates",
            ax.name
        ));
    }
    if let Some(png) = &args.png {
        dpend_plot::ImageFormat::from_path(png).map_err(|e| UsageError(format!("--png: {e}")))?;
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return bad(format!(
            "--rate {}: must be a finite number > 0 (Hz)",
            args.rate
        ));
    }
    let lqr = args
        .design
        .design(&p, Some(1.0 / args.rate), args.degrees)?;
    if !args.quiet
        && layers
            .forces(&FrictionArgs::default())?
            .is_some_and(|f| f.friction.any())
    {
        note!(
            "warning: the region of attraction is mapped on the frictionless plant; the joint \
             friction of the model is not used"
        );
    }
    let rig_limits = layers
        .rig()
        .map_or([f64::INFINITY; 2], |r| r.params.torque_limits());
    let limit = torque_limit(&args.torque_limit, rig_limits)?;
    let tol = nums(&args.tolerance, "--tolerance", 4..=4)?;
    let opts = dpend_control::RoaOptions {
        t_end: args.t_end,
        rate: args.rate,
        substeps: args.substeps,
        torque_limit: limit,
        tolerance: [tol[0], tol[1], tol[2], tol[3]],
        ..dpend_control::RoaOptions::default()
    };
    let x0 = lqr.point.x;
    let mut starts = Vec::with_capacity(ax.n * ay.n);
    for j in 0..ay.n {
        for i in 0..ax.n {
            let mut s = if ax.absolute {
                [x0[0], x0[0] + x0[1], x0[2], x0[2] + x0[3]]
            } else {
                x0
            };
            s[ax.index] = ax.value(i);
            s[ay.index] = ay.value(j);
            if ax.absolute {
                s = [s[0], s[1] - s[0], s[2], s[3] - s[2]];
            }
            starts.push(s);
        }
    }
    let npy = stage("output", &args.output)?;
    let side = stage("output", &crate::map::side_file(&args.output))?;
    let png_out = args.png.as_deref().map(|p| stage("png", p)).transpose()?;
    let started = std::time::Instant::now();
    let values = dpend_control::roa_of_starts(&p, &lqr, &starts, &opts).map_err(control_error)?;
    let elapsed = started.elapsed().as_secs_f64();
    let shape = [ay.n, ax.n];
    let mut w = crate::npy::Writer::new(std::io::BufWriter::new(npy.file()), &shape)?;
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    w.write_all(&bytes)?;
    let digest = w.finish()?;
    let caught = values.iter().filter(|v| !v.is_nan()).count();
    let axis_json = |a: &RoaAxisSpec| json!({"name": a.name, "from": a.from, "to": a.to, "n": a.n, "unit": if a.index < 2 { "rad" } else { "rad/s" }});
    let meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "kind": "roa",
        "quantity": "settle time: from when the closed loop stays in the goal box until t_end, s (NaN: not in it at t_end)",
        "shape": shape,
        "x": axis_json(&ax), "y": axis_json(&ay),
        "model": {"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients(), "coupling": p.coupling()},
        "preset": layers.preset_name(),
        "controller": {"kind": "lqr", "about": args.design.target_name(), "x0": lqr.point.x,
                       "inputs": lqr.point.input.names(), "Q": rows(&lqr.q), "R": rows(&lqr.r),
                       "K": rows(&lqr.solution.k), "period": lqr.period},
        "t_end": opts.t_end, "rate": opts.rate, "substeps": opts.substeps,
        "torque_limit": opts.torque_limit.map(|v| if v.is_finite() { json!(v) } else { json!(null) }),
        "tolerance": opts.tolerance, "settle": opts.settle,
        "caught": caught, "cells": values.len(),
        "npy_sha256": digest,
    });
    side.file()
        .write_all((serde_json::to_string_pretty(&meta)? + "\n").as_bytes())?;
    let mut files = vec![npy, side];
    if let (Some(f), Some(path)) = (png_out, &args.png) {
        let label = |a: &RoaAxisSpec| {
            let pretty = match a.name.as_str() {
                "theta1" => "θ1",
                "theta2" => "θ2",
                "omega1" => "ω1",
                "omega2" => "ω2",
                "q1_dot" => "q̇1",
                "q2_dot" => "q̇2",
                n => n,
            };
            format!("{pretty} ({})", if a.index < 2 { "rad" } else { "rad/s" })
        };
        let fig = dpend_plot::Heatmap {
            cols: ax.n,
            rows: ay.n,
            values: values.clone(),
            x: (label(&ax), ax.from, ax.to),
            y: (label(&ay), ay.from, ay.to),
            quantity: "settle time (s)".into(),
            scale: dpend_plot::ColorScale::Linear,
            top_label: None,
            title: format!(
                "dpend control roa: LQR about {} ({}), {} Hz, T = {} s; blank: not caught",
                args.design.target_name(),
                lqr.point.input.names().join(", "),
                opts.rate,
                opts.t_end
            ),
        };
        let theme = dpend_plot::Theme::default();
        let size = dpend_plot::Figure::default_size(&fig);
        let bytes = match dpend_plot::ImageFormat::from_path(path)? {
            dpend_plot::ImageFormat::Png => dpend_plot::render_png(&fig, size, &theme)?,
            dpend_plot::ImageFormat::Svg => {
                dpend_plot::render_svg(&fig, size, &theme)?.into_bytes()
            }
        };
        f.file().write_all(&bytes)?;
        files.push(f);
    }
    commit_all(files)?;
    if !args.quiet {
        note!(
            "roa: {} x {} starts, {caught} caught, in {elapsed:.2} s on {} threads -> {}",
            ax.n,
            ay.n,
            rayon::current_num_threads(),
            args.output.display()
        );
    }
    Ok(())
}
