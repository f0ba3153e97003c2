//! `dpend linearize` and `dpend linerr`: the state-space model about an
//! equilibrium, and the error of the linear model.

use crate::args::{Format, ModelArgs, SolverArgs, StateArgs};
use crate::error::note;
use crate::error::UsageError;
use crate::output::with_exporter;
use crate::scenario::{add_rig_json, layered, Layered, Sources};
use clap::{Args, ValueEnum};
use dpend::analysis::linearize::{
    equilibrium, linearization_error, linearize as lin, Basis, Complex, Coordinates, Input, Joint,
    LinErrOptions, Linearization, ModeKind, Stability,
};
use dpend::analysis::{AnalysisError, Integrator};
use dpend::models::{Equilibrium, Pendulum};
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The four equilibria.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AboutArg {
    /// θ1 = 0, θ2 = 0: hanging down (stable).
    DownDown,
    /// θ1 = 0, θ2 = π.
    DownUp,
    /// θ1 = π, θ2 = 0.
    UpDown,
    /// θ1 = π, θ2 = π: both up (two unstable directions).
    UpUp,
}

impl AboutArg {
    /// The equilibrium.
    pub fn equilibrium(self) -> Equilibrium {
        let name = match self {
            AboutArg::DownDown => "down-down",
            AboutArg::DownUp => "down-up",
            AboutArg::UpDown => "up-down",
            AboutArg::UpUp => "up-up",
        };
        equilibrium(name).unwrap_or(dpend::analysis::linearize::DOWN_DOWN)
    }
}

/// The angle coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CoordinatesArg {
    /// Absolute angles from the downward vertical: (theta1, theta2, omega1, omega2).
    Absolute,
    /// Joint angles, as Simscape: (phi1 = theta1, phi2 = theta2 - theta1, and their rates).
    Joint,
}

/// The inputs of the state-space model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputArg {
    /// No inputs: B is 4x0, as the paper's linmod returns it.
    None,
    /// Torque tau1 at the shoulder (pivot).
    Shoulder,
    /// Torque tau2 at the elbow (on link 2, reaction on link 1).
    Elbow,
    /// Both torques, u = (tau1, tau2).
    Both,
}

/// Output format of `linearize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LinFormat {
    /// The matrices as MATLAB prints them (format short), then modes, verdict and controllability.
    Text,
    /// One JSON document with every matrix and the modal analysis.
    Json,
    /// A MATLAB/Octave script defining A, B, C, D as linmod returns them.
    Matlab,
}

/// The deflected joint of `linerr`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum JointArg {
    /// The shoulder (upper joint, the paper's case): both links tilt together.
    Shoulder,
    /// The elbow: link 2 alone tilts.
    Elbow,
}

/// `dpend linearize`.
#[derive(Debug, Args)]
pub struct LinearizeArgs {
    /// Start from a named scenario (see `dpend presets`); only its model is used.
    #[arg(long)]
    pub preset: Option<String>,
    /// Scenario file (TOML; see examples/scenario.toml); only its [model] (or [rig]) is used.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// A lab rig's parameter file (YAML; see `dpend simulate --help`): the model (its friction is not used); not with the model flags.
    #[arg(long, value_name = "FILE.yml")]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub model: ModelArgs,
    /// The equilibrium to linearize about.
    #[arg(long, value_enum, default_value_t = AboutArg::DownDown)]
    pub about: AboutArg,
    /// Angle coordinates of the state vector.
    #[arg(long, value_enum, default_value_t = CoordinatesArg::Absolute)]
    pub coordinates: CoordinatesArg,
    /// List the elbow's coordinate first: (q2, q1, q2', q1') [default: off].
    #[arg(long)]
    pub elbow_first: bool,
    /// Joint torques as inputs (B; C = I, D = 0).
    #[arg(long, value_enum, default_value_t = InputArg::None)]
    pub input: InputArg,
    /// Output format.
    #[arg(long, value_enum, default_value_t = LinFormat::Text)]
    pub format: LinFormat,
}

/// `dpend linerr`.
#[derive(Debug, Args)]
pub struct LinerrArgs {
    /// Start from a named scenario (see `dpend presets`); only its model is used.
    #[arg(long)]
    pub preset: Option<String>,
    /// Scenario file (TOML; see examples/scenario.toml); only its [model] (or [rig]) is used.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// A lab rig's parameter file (YAML; see `dpend simulate --help`): the model (its friction is not used); not with the model flags.
    #[arg(long, value_name = "FILE.yml")]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub model: ModelArgs,
    /// Deflections of the joint, comma-separated, rad (degrees with --degrees) [default: 2°,5°, the paper's].
    #[arg(long, value_name = "D1,D2,...", allow_hyphen_values = true)]
    pub deflect: Option<String>,
    /// Read --deflect in degrees.
    #[arg(long, visible_alias = "deg")]
    pub degrees: bool,
    /// The deflected joint.
    #[arg(long, value_enum, default_value_t = JointArg::Shoulder)]
    pub joint: JointArg,
    /// The equilibrium linearized about and deflected from.
    #[arg(long, value_enum, default_value_t = AboutArg::DownDown)]
    pub about: AboutArg,
    /// End time, s, > 0 [default: 10].
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Spacing of the series, s, > 0 [default: 0.01].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Relative and absolute tolerance of DOP853 for the nonlinear model, in (0, 1) [default: 1e-12].
    #[arg(long)]
    pub tol: Option<f64>,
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

/// Memory of one linerr sample: time, the nonlinear and the linear state,
/// the error, with the vectors' slack.
pub const LINERR_SAMPLE_BYTES: f64 = 160.0;

/// The model of the layers (preset, file, `--params`, flags) and what to
/// warn about it (`command`: the rig's friction is not used).
fn model_only(
    preset: &Option<String>,
    config: &Option<PathBuf>,
    params: &Option<PathBuf>,
    model: &ModelArgs,
    command: &str,
) -> Result<(Layered, Pendulum, Vec<String>), UsageError> {
    let l = layered(&Sources {
        preset,
        config,
        model,
        state: &StateArgs::default(),
        solver: &SolverArgs::default(),
        params,
        rig: &None,
    })?;
    let p = l.pendulum()?;
    let w = l.model_warnings(&p, Some(command));
    Ok((l, p, w))
}

fn usage_or(e: AnalysisError) -> anyhow::Error {
    match e {
        AnalysisError::InvalidOption { .. } | AnalysisError::Model(_) => {
            UsageError(e.to_string()).into()
        }
        other => other.into(),
    }
}

/// MATLAB `format short` for one entry: exact zeros as `0`, else 4 decimals.
fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.4}")
    }
}

/// 15 significant digits, shortest form: round-trips the printed matrices
/// and hides the last-ulp noise of `M⁻¹ G` (137.34, not 137.34000000000003).
fn g15(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let r: f64 = format!("{v:.14e}").parse().unwrap_or(v);
    format!("{r}")
}

fn rows4(m: &[[f64; 4]; 4]) -> Vec<Vec<f64>> {
    m.iter().map(|r| r.to_vec()).collect()
}

fn text_matrix(out: &mut String, name: &str, rows: &[Vec<f64>], empty: &str) {
    let _ = writeln!(out, "{name} =\n");
    if rows.first().map_or(true, |r| r.is_empty()) {
        let _ = writeln!(out, "     Empty matrix: {empty}\n");
        return;
    }
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{:>10}", short(*v))).collect();
        let _ = writeln!(out, "{}", line.join(""));
    }
    let _ = writeln!(out);
}

fn matlab_matrix(out: &mut String, name: &str, rows: &[Vec<f64>], empty: &str) {
    if rows.first().map_or(true, |r| r.is_empty()) {
        let _ = writeln!(out, "{name} = {empty};");
        return;
    }
    let body: Vec<String> = rows
        .iter()
        .map(|r| r.iter().map(|v| g15(*v)).collect::<Vec<_>>().join(" "))
        .collect();
    let _ = writeln!(out, "{name} = [{}];", body.join("; "));
}

fn cstr(c: Complex) -> String {
    if c.im == 0.0 {
        g15(c.re)
    } else if c.re == 0.0 {
        format!("{}i", g15(c.im))
    } else {
        format!("{}{:+}i", g15(c.re), c.im)
    }
}

fn describe(p: &Pendulum) -> String {
    let [a, b] = *p.links();
    let r = p.rotors();
    let rotors = if r == dpend::models::Rotors::NONE {
        String::new()
    } else {
        format!(
            ", rotors: inertia {} kg m^2, gear ratio {} (coupling C = {} kg m^2)",
            r.inertia,
            r.gear,
            p.coupling()
        )
    };
    format!(
        "{} pendulum: m = ({}, {}) kg, l = ({}, {}) m, c = ({}, {}) m, I = ({}, {}) kg m^2, g = {} m/s^2{rotors}",
        p.kind().name(),
        a.m,
        b.m,
        a.l,
        b.l,
        a.c,
        b.c,
        a.i,
        b.i,
        p.g()
    )
}

fn json_doc(p: &Pendulum, layers: &Layered, l: &Linearization) -> serde_json::Value {
    let preset = layers.preset_name();
    let c = |z: Complex| json!([z.re, z.im]);
    let modes: Vec<serde_json::Value> = l
        .modes
        .iter()
        .map(|m| {
            let (kind, value) = match m.kind {
                ModeKind::Oscillation { omega } => ("oscillation", json!(omega)),
                ModeKind::Growth { rate } => ("growth", json!(rate)),
                ModeKind::Neutral => ("neutral", json!(0.0)),
            };
            json!({
                "mu": m.mu, "kind": kind,
                "omega": if kind == "oscillation" { value.clone() } else { serde_json::Value::Null },
                "growth_rate": if kind == "growth" { value } else { serde_json::Value::Null },
                "shape": m.shape,
                "eigenvalues": m.eigenvalues.map(c),
                "eigenvectors": m.eigenvectors.map(|v| v.map(c)),
            })
        })
        .collect();
    let ctrl = l.controllability.map(|k| {
        json!({"rank": k.rank, "singular_values": k.singular_values,
               "condition": if k.condition.is_finite() { json!(k.condition) } else { json!(null) }})
    });
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients(),
                  "links": p.links().map(|k| json!({"m": k.m, "l": k.l, "c": k.c, "i": k.i}))});
    add_rig_json(&mut model, p, layers.rig());
    json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": preset,
        "model": model,
        "about": l.equilibrium.name(),
        "state": l.basis.names(),
        "inputs": l.input.names(),
        "A": rows4(&l.a), "B": l.b, "C": rows4(&l.c), "D": l.d,
        "W": l.w,
        "modes": modes,
        "stability": {"verdict": l.stability.name(),
                      "unstable_directions": match l.stability { Stability::Unstable { directions } => directions, _ => 0 }},
        "controllability": ctrl,
    })
}

/// `dpend linearize`.
pub fn linearize(args: &LinearizeArgs) -> anyhow::Result<()> {
    let (layers, p, warnings) = model_only(
        &args.preset,
        &args.config,
        &args.params,
        &args.model,
        "linearize",
    )?;
    for w in &warnings {
        note!("warning: {w}");
    }
    let basis = Basis {
        coordinates: match args.coordinates {
            CoordinatesArg::Absolute => Coordinates::Absolute,
            CoordinatesArg::Joint => Coordinates::Joint,
        },
        elbow_first: args.elbow_first,
    };
    let input = match args.input {
        InputArg::None => Input::None,
        InputArg::Shoulder => Input::Shoulder,
        InputArg::Elbow => Input::Elbow,
        InputArg::Both => Input::Both,
    };
    let l = lin(&p, args.about.equilibrium(), basis, input).map_err(usage_or)?;
    let n = l.b[0].len();
    let mut out = String::new();
    match args.format {
        LinFormat::Json => {
            let _ = writeln!(out, "{}", json_doc(&p, &layers, &l));
        }
        LinFormat::Matlab => {
            let _ = writeln!(
                out,
                "% dpend linearize: {}\n% about {}, state x = ({}), inputs u = ({})\n% dx/dt = A x + B u, y = C x + D u  (as [A, B, C, D] = linmod(...))",
                describe(&p),
                l.equilibrium.name(),
                l.basis.names().join(", "),
                l.input.names().join(", ")
            );
            matlab_matrix(&mut out, "A", &rows4(&l.a), "");
            matlab_matrix(&mut out, "B", &l.b, "zeros(4,0)");
            matlab_matrix(&mut out, "C", &rows4(&l.c), "");
            matlab_matrix(&mut out, "D", &l.d, "zeros(4,0)");
        }
        LinFormat::Text => {
            let _ = writeln!(
                out,
                "{}\nabout {}; state x = ({}); inputs u = ({})\n",
                describe(&p),
                l.equilibrium.name(),
                l.basis.names().join(", "),
                if n == 0 {
                    "none".to_string()
                } else {
                    l.input.names().join(", ")
                }
            );
            text_matrix(&mut out, "A", &rows4(&l.a), "");
            text_matrix(&mut out, "B", &l.b, "4-by-0");
            text_matrix(&mut out, "C", &rows4(&l.c), "");
            text_matrix(&mut out, "D", &l.d, "4-by-0");
            let eig: Vec<String> = l.eigenvalues().iter().map(|z| cstr(*z)).collect();
            let _ = writeln!(out, "eigenvalues of A: {}", eig.join(", "));
            let names = l.basis.names();
            for (k, m) in l.modes.iter().enumerate() {
                let what = match m.kind {
                    ModeKind::Oscillation { omega } => format!(
                        "normal mode: omega = {} rad/s (f = {} Hz, period {} s)",
                        g15(omega),
                        g15(omega / std::f64::consts::TAU),
                        g15(std::f64::consts::TAU / omega)
                    ),
                    ModeKind::Growth { rate } => {
                        format!("unstable direction: growth rate {} 1/s", g15(rate))
                    }
                    ModeKind::Neutral => "neutral (zero eigenvalue)".into(),
                };
                let _ = writeln!(
                    out,
                    "mode {}: mu = {} 1/s^2, {what}; shape ({}, {}) = ({}, {})",
                    k + 1,
                    g15(m.mu),
                    names[0],
                    names[1],
                    g15(m.shape[0]),
                    g15(m.shape[1])
                );
            }
            let verdict = match l.stability {
                Stability::Stable => "stable (elliptic: two normal modes)".to_string(),
                Stability::Unstable { directions } => {
                    format!(
                        "unstable ({directions} unstable direction{})",
                        if directions > 1 { "s" } else { "" }
                    )
                }
                Stability::Marginal => "marginal (a zero eigenvalue)".to_string(),
            };
            let _ = writeln!(out, "stability: {verdict}");
            match l.controllability {
                Some(c) => {
                    let s: Vec<String> = c
                        .singular_values
                        .iter()
                        .map(|v| format!("{v:.6e}"))
                        .collect();
                    let _ =
                        writeln!(
                        out,
                        "controllability: rank {} of 4 ({}); singular values {}; condition {:.6e}",
                        c.rank,
                        if c.rank == 4 { "controllable" } else { "not controllable" },
                        s.join(", "),
                        c.condition
                    );
                }
                None => {
                    let _ = writeln!(
                        out,
                        "controllability: no inputs (--input shoulder|elbow|both)"
                    );
                }
            }
        }
    }
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(out.as_bytes())?;
    stdout.flush()?;
    Ok(())
}

fn parse_list(s: &str, degrees: bool) -> Result<Vec<f64>, UsageError> {
    let scale = if degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let mut v = Vec::new();
    for part in s.split(',') {
        let t = part.trim();
        let x: f64 = t.parse().map_err(|_| {
            UsageError(format!(
                "invalid --deflect list `{s}`: `{t}` is not a number (give e.g. --deflect 2,5)"
            ))
        })?;
        if !x.is_finite() {
            return Err(UsageError(format!(
                "invalid --deflect list `{s}`: `{t}` is not a finite number"
            )));
        }
        v.push(x * scale);
    }
    Ok(v)
}

/// `dpend linerr`.
pub fn linerr(args: &LinerrArgs) -> anyhow::Result<()> {
    let (layers, p, warnings) = model_only(
        &args.preset,
        &args.config,
        &args.params,
        &args.model,
        "linerr",
    )?;
    if !args.quiet {
        for w in &warnings {
            note!("warning: {w}");
        }
    }
    let deflections = match &args.deflect {
        Some(list) => parse_list(list, args.degrees)?,
        None => vec![2f64.to_radians(), 5f64.to_radians()],
    };
    let d = LinErrOptions::default();
    let opts = LinErrOptions {
        about: args.about.equilibrium(),
        joint: match args.joint {
            JointArg::Shoulder => Joint::Shoulder,
            JointArg::Elbow => Joint::Elbow,
        },
        t_end: args.t_end.unwrap_or(d.t_end),
        dt: args.dt.unwrap_or(d.dt),
        integrator: args.tol.map_or(d.integrator, Integrator::dop853),
    };
    crate::error::check_memory(
        deflections.len() as f64 * (opts.t_end / opts.dt + 1.0),
        LINERR_SAMPLE_BYTES,
        "`--t-end` / `--dt` (times the deflections)",
    )?;
    let series = linearization_error(&p, &deflections, &opts).map_err(usage_or)?;
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    add_rig_json(&mut model, &p, layers.rig());
    let meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": layers.preset_name(),
        "model": model,
        "about": opts.about.name(),
        "joint": match opts.joint { Joint::Shoulder => "shoulder", Joint::Elbow => "elbow" },
        "deflections_rad": deflections,
        "integrator": {"method": "dop853", "rtol": opts.integrator.rtol, "atol": opts.integrator.atol},
        "linear": "exact matrix exponential exp(A t)",
        "units": "angles in rad, t in s; error = nonlinear - linear",
    });
    let summary: Vec<serde_json::Value> = series
        .iter()
        .map(|s| {
            let last = s.t.len().saturating_sub(1);
            json!({"deflection": s.deflection, "max_error": s.max_error(),
                   "final_error": if s.t.is_empty() { 0.0 } else { s.error(last) }})
        })
        .collect();
    with_exporter(args.format, args.output.as_deref(), |ex| {
        ex.begin(
            &meta,
            &[
                "deflection",
                "t",
                "theta1",
                "theta2",
                "theta1_lin",
                "theta2_lin",
                "error1",
                "error2",
                "error",
            ],
        )?;
        for s in &series {
            for k in 0..s.t.len() {
                let e = s.angle_error(k);
                ex.row(&[
                    s.deflection,
                    s.t[k],
                    s.nonlinear[k][0],
                    s.nonlinear[k][1],
                    s.linear[k][0],
                    s.linear[k][1],
                    e[0],
                    e[1],
                    s.error(k),
                ])?;
            }
        }
        ex.end(&json!({"series": summary}))?;
        Ok(())
    })?;
    if !args.quiet {
        for s in &series {
            note!(
                "deflection {:.6} rad ({:.4} deg): max error {:.3e} rad over {} s",
                s.deflection,
                s.deflection.to_degrees(),
                s.max_error(),
                opts.t_end
            );
        }
    }
    Ok(())
}
