//! The scenario: from a preset, a scenario file and the flags to a checked
//! model (with its friction and drives), start and integrator. Every command
//! goes through here. Flags override the file, which overrides the preset.
//!
//! A lab rig's parameter file (`--params FILE.yml`, or the scenario file's
//! `[rig]`) is the model: it replaces the preset's, and it cannot be
//! combined with model flags or `[model]` keys (which describe the model
//! another way). Its friction (viscous `b`, Coulomb `cf · atan(100 v)`) is
//! the bottom layer of the friction, under `[friction]` and the friction
//! flags, which override it joint by joint; its torque limits are the
//! drives' limits, under `[drive] torque_limit` and `--torque-limit`.

use crate::args::{
    FrictionArgs, MethodArg, ModelArg, ModelArgs, ScenarioArgs, SolverArgs, StateArgs,
};
use crate::error::{usage, Num, UsageError};
use dpend::models::{
    preset, Drives, Friction, FrictionLaw, Joint, JointFriction, Link, ModelSpec, Pendulum,
    PivotMotion, Preset, RigParams, Start, Table, TorqueDrive, DEFAULT_G, PRESETS,
    RIG_COULOMB_SHARPNESS, RIG_KEYS,
};
use dpend::ode::{dop853, Dopri5Options};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The scenario file (TOML).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Base preset.
    pub preset: Option<String>,
    /// `[model]`.
    #[serde(default)]
    pub model: FileModel,
    /// `[initial]`.
    #[serde(default)]
    pub initial: FileInitial,
    /// `[solver]`.
    #[serde(default)]
    pub solver: FileSolver,
    /// `[friction]`.
    #[serde(default)]
    pub friction: FileFriction,
    /// `[drive]`.
    #[serde(default)]
    pub drive: FileDrive,
    /// `[rig]`: a lab rig's parameters (a parameter file and/or its keys).
    pub rig: Option<FileRig>,
    /// The folder `[rig] params` is relative to: the file's own (set by
    /// [`read_scenario`]; the current folder for text).
    #[serde(skip)]
    pub dir: Option<PathBuf>,
    /// The file's name in messages.
    #[serde(skip)]
    pub name: String,
}

/// `[rig]` of a scenario file: `params = "FILE.yml"` (relative to the
/// scenario file's folder) and/or any of the parameter file's 17 keys,
/// which override the file's values (without a file, `m1 m2 l1 l2 r1 r2 I1
/// I2` are required and the others take the parameter file's defaults).
#[derive(Debug, Default, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileRig {
    pub params: Option<PathBuf>,
    pub m1: Option<f64>,
    pub m2: Option<f64>,
    pub l1: Option<f64>,
    pub l2: Option<f64>,
    pub r1: Option<f64>,
    pub r2: Option<f64>,
    #[serde(rename = "I1")]
    pub i1: Option<f64>,
    #[serde(rename = "I2")]
    pub i2: Option<f64>,
    #[serde(rename = "Ir")]
    pub ir: Option<f64>,
    pub gr: Option<f64>,
    pub b1: Option<f64>,
    pub b2: Option<f64>,
    pub cf1: Option<f64>,
    pub cf2: Option<f64>,
    pub tl1: Option<f64>,
    pub tl2: Option<f64>,
    pub g: Option<f64>,
}

impl FileRig {
    /// The keys given, in [`RIG_KEYS`] order.
    fn given(&self) -> [Option<f64>; 17] {
        [
            self.m1, self.m2, self.l1, self.l2, self.r1, self.r2, self.i1, self.i2, self.ir,
            self.gr, self.b1, self.b2, self.cf1, self.cf2, self.tl1, self.tl2, self.g,
        ]
    }
}

/// A rig's parameters, as the layers resolved them, and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// The parameters (checked).
    pub params: RigParams,
    /// Where they came from, in words (`--params FILE`, `scenario file
    /// F, [rig]`).
    pub source: String,
}

/// The largest parameter file read, bytes (a parameter file is 17 lines).
pub const PARAMS_LIMIT: u64 = 1 << 20;

/// Read and check a rig parameter file (YAML, `dpend_rig::parse_params`).
///
/// # Errors
/// A [`UsageError`] naming the file, and the key and its line where one is
/// at fault.
pub fn read_params(path: &Path) -> Result<RigParams, UsageError> {
    let text = read_limited(path, PARAMS_LIMIT, "parameter file")?;
    dpend_rig::parse_params(&text, &path.display().to_string())
        .map_err(|e| UsageError(e.to_string()))
}

/// `[model]` of a scenario file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileModel {
    pub kind: Option<ModelArg>,
    pub m1: Option<f64>,
    pub m2: Option<f64>,
    pub l1: Option<f64>,
    pub l2: Option<f64>,
    pub g: Option<f64>,
    pub c1: Option<f64>,
    pub c2: Option<f64>,
    pub i1: Option<f64>,
    pub i2: Option<f64>,
}

/// `[initial]` of a scenario file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileInitial {
    pub theta1: Option<f64>,
    pub theta2: Option<f64>,
    pub omega1: Option<f64>,
    pub omega2: Option<f64>,
    pub p1: Option<f64>,
    pub p2: Option<f64>,
    #[serde(default)]
    pub degrees: bool,
}

/// `[solver]` of a scenario file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileSolver {
    pub method: Option<MethodArg>,
    pub t_end: Option<f64>,
    pub dt: Option<f64>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub step: Option<f64>,
    pub h_max: Option<f64>,
    pub max_steps: Option<u64>,
}

impl ScenarioFile {
    /// `[model]`, `[initial]` and `[solver]` as the flags would give them.
    fn as_args(&self) -> (ModelArgs, StateArgs, SolverArgs) {
        let (m, i, s) = (&self.model, &self.initial, &self.solver);
        (
            ModelArgs {
                model: m.kind,
                m1: m.m1,
                m2: m.m2,
                l1: m.l1,
                l2: m.l2,
                g: m.g,
                c1: m.c1,
                c2: m.c2,
                i1: m.i1,
                i2: m.i2,
            },
            StateArgs {
                theta1: i.theta1,
                theta2: i.theta2,
                omega1: i.omega1,
                omega2: i.omega2,
                p1: i.p1,
                p2: i.p2,
                degrees: i.degrees,
            },
            SolverArgs {
                t_end: s.t_end,
                dt: s.dt,
                method: s.method,
                rtol: s.rtol,
                atol: s.atol,
                step: s.step,
                h_max: s.h_max,
                max_steps: s.max_steps,
            },
        )
    }
}

/// Read and parse a scenario file.
///
/// # Errors
/// A [`UsageError`] naming the file and, for TOML errors, the line and field.
pub fn read_scenario(path: &Path) -> Result<ScenarioFile, UsageError> {
    let text = read_limited(path, SCENARIO_LIMIT, "scenario file")?;
    let mut file = parse_scenario(&text, &path.display().to_string())?;
    file.dir = Some(path.parent().map(Path::to_path_buf).unwrap_or_default());
    Ok(file)
}

/// Parse the text of a scenario file (`name` names it in errors).
///
/// # Errors
/// A [`UsageError`] naming the file and, for TOML errors, the line and field.
pub fn parse_scenario(text: &str, name: &str) -> Result<ScenarioFile, UsageError> {
    let mut file: ScenarioFile =
        toml::from_str(text).map_err(|e| UsageError(format!("scenario file {name}: {e}")))?;
    file.name = name.to_string();
    Ok(file)
}

/// The largest scenario file read, bytes (1 MiB: a scenario is a page).
pub const SCENARIO_LIMIT: u64 = 1 << 20;
/// The largest torque table read, bytes (64 MiB: ~2 million rows).
pub const TABLE_LIMIT: u64 = 64 << 20;

/// The text of `path`, at most `limit` bytes: a larger file (or an endless
/// one, like /dev/zero) is refused after reading `limit + 1` bytes.
///
/// # Errors
/// A [`UsageError`] naming the file (`what`) and the problem.
pub fn read_limited(path: &Path, limit: u64, what: &str) -> Result<String, UsageError> {
    use std::io::Read;
    let cannot =
        |e: std::io::Error| UsageError(format!("cannot read {what} {}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(cannot)?;
    if file.metadata().map_err(cannot)?.is_dir() {
        return usage(format!(
            "cannot read {what} {}: it is a folder",
            path.display()
        ));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return usage(format!(
            "{what} {} is larger than {} MiB, the most dpend reads",
            path.display(),
            limit >> 20
        ));
    }
    String::from_utf8(bytes)
        .map_err(|_| UsageError(format!("{what} {} is not UTF-8 text", path.display())))
}

/// Velocities or momenta, as a layer gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Omega([f64; 2]),
    Momenta([f64; 2]),
}

/// Everything a layer can set; later layers override earlier ones.
#[derive(Debug, Clone, Default)]
struct Draft {
    kind: Option<ModelArg>,
    m: [Option<f64>; 2],
    l: [Option<f64>; 2],
    c: [Option<f64>; 2],
    i: [Option<f64>; 2],
    g: Option<f64>,
    theta: [Option<f64>; 2],
    motion: Option<Motion>,
    method: Option<MethodArg>,
    t_end: Option<f64>,
    dt: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    step: Option<f64>,
    h_max: Option<f64>,
    max_steps: Option<u64>,
    /// The layer that chose the method (0 preset, 1 file, 2 flags), if any.
    method_from: Option<u8>,
    /// The layers that set rtol, atol, step and h_max.
    opt_from: [u8; 4],
}

fn over<T: Copy>(base: &mut Option<T>, top: Option<T>) {
    if top.is_some() {
        *base = top;
    }
}

impl Draft {
    fn from_preset(p: &Preset) -> Self {
        let mut d = Draft {
            g: Some(p.g),
            t_end: Some(p.t_end),
            dt: Some(p.dt),
            ..Draft::default()
        };
        match p.model {
            ModelSpec::PointMass { m, l } | ModelSpec::Rods { m, l } => {
                d.kind = Some(if matches!(p.model, ModelSpec::Rods { .. }) {
                    ModelArg::Rods
                } else {
                    ModelArg::PointMass
                });
                d.m = m.map(Some);
                d.l = l.map(Some);
            }
            ModelSpec::Rigid { links } => {
                d.kind = Some(ModelArg::Rigid);
                d.m = links.map(|k| Some(k.m));
                d.l = links.map(|k| Some(k.l));
                d.c = links.map(|k| Some(k.c));
                d.i = links.map(|k| Some(k.i));
            }
        }
        let (th, motion) = match p.start {
            Start::Velocities(v) => ([v[0], v[1]], Motion::Omega([v[2], v[3]])),
            Start::Momenta(y) => ([y[0], y[1]], Motion::Momenta([y[2], y[3]])),
        };
        d.theta = th.map(Some);
        d.motion = Some(motion);
        d
    }

    /// Apply one layer of model, state and solver values (`where_` names
    /// the layer in errors).
    fn apply(
        &mut self,
        model: &ModelArgs,
        state: &StateArgs,
        solver: &SolverArgs,
        (layer, where_): (u8, &str),
    ) -> Result<(), UsageError> {
        let kind = model.model;
        let (m, l) = ([model.m1, model.m2], [model.l1, model.l2]);
        let (c, i) = ([model.c1, model.c2], [model.i1, model.i2]);
        let g = model.g;
        let theta = [state.theta1, state.theta2];
        let omega = [state.omega1, state.omega2];
        let p = [state.p1, state.p2];
        let degrees = state.degrees;
        over(&mut self.kind, kind);
        for k in 0..2 {
            over(&mut self.m[k], m[k]);
            over(&mut self.l[k], l[k]);
            over(&mut self.c[k], c[k]);
            over(&mut self.i[k], i[k]);
        }
        over(&mut self.g, g);
        let scale = if degrees {
            std::f64::consts::PI / 180.0
        } else {
            1.0
        };
        for k in 0..2 {
            over(&mut self.theta[k], theta[k].map(|v| v * scale));
        }
        let has_omega = omega.iter().any(Option::is_some);
        let has_p = p.iter().any(Option::is_some);
        if has_omega && has_p {
            return usage(format!(
                "{where_}: give the initial motion either as omega1/omega2 or as p1/p2, not both"
            ));
        }
        // A layer that gives any velocity replaces the whole motion of the
        // layers below; the component it leaves out is 0.
        if has_omega {
            self.motion = Some(Motion::Omega(omega.map(|v| v.unwrap_or(0.0) * scale)));
        } else if has_p {
            self.motion = Some(Motion::Momenta(p.map(|v| v.unwrap_or(0.0))));
        }
        if solver.method.is_some() {
            self.method_from = Some(layer);
        }
        over(&mut self.method, solver.method);
        over(&mut self.t_end, solver.t_end);
        over(&mut self.dt, solver.dt);
        for (k, v) in [solver.rtol, solver.atol, solver.step, solver.h_max]
            .into_iter()
            .enumerate()
        {
            if v.is_some() {
                self.opt_from[k] = layer;
            }
        }
        over(&mut self.rtol, solver.rtol);
        over(&mut self.atol, solver.atol);
        over(&mut self.step, solver.step);
        over(&mut self.h_max, solver.h_max);
        over(&mut self.max_steps, solver.max_steps);
        Ok(())
    }
}

/// Which integrator, with its options.
#[derive(Debug, Clone, Copy)]
pub enum Method {
    /// Dormand–Prince 5(4).
    Dopri5(Dopri5Options<4>),
    /// DOP853.
    Dop853(Dopri5Options<4>),
    /// RK4 with this step.
    Rk4(f64),
    /// Gauss–Legendre with this step and order.
    Gauss(f64, dpend::ode::GaussOrder),
}

impl Method {
    /// Name as on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Dopri5(_) => "dopri5",
            Method::Dop853(_) => "dop853",
            Method::Rk4(_) => "rk4",
            Method::Gauss(_, dpend::ode::GaussOrder::Four) => "gauss4",
            Method::Gauss(_, dpend::ode::GaussOrder::Six) => "gauss6",
        }
    }
}

fn positive(field: &str, v: f64) -> Result<f64, UsageError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        usage(format!(
            "invalid value for `{field}`: {} (must be a finite number > 0)",
            Num(v)
        ))
    }
}

/// Where a command's values come from: the shared flag groups.
pub struct Sources<'a> {
    /// `--preset`.
    pub preset: &'a Option<String>,
    /// `--config`.
    pub config: &'a Option<std::path::PathBuf>,
    /// Model flags.
    pub model: &'a ModelArgs,
    /// Initial-state flags.
    pub state: &'a StateArgs,
    /// Solver flags.
    pub solver: &'a SolverArgs,
    /// `--params`.
    pub params: &'a Option<PathBuf>,
    /// A rig's parameters given as a value (as `--params`).
    pub rig: &'a Option<RigParams>,
}

impl ScenarioArgs {
    /// The layers for [`layered`], with `solver` as the command's solver flags.
    pub fn sources<'a>(&'a self, solver: &'a SolverArgs) -> Sources<'a> {
        Sources {
            preset: &self.preset,
            config: &self.config,
            model: &self.model,
            state: &self.state,
            solver,
            params: &self.params,
            rig: &self.rig,
        }
    }
}

/// The model keys `m` sets, as `prefix` spells them (`--` for flags).
fn model_keys(m: &ModelArgs, prefix: &str, kind: &str) -> Vec<String> {
    let mut keys = Vec::new();
    if m.model.is_some() {
        keys.push(format!("{prefix}{kind}"));
    }
    for (name, v) in [
        ("m1", m.m1),
        ("m2", m.m2),
        ("l1", m.l1),
        ("l2", m.l2),
        ("g", m.g),
        ("c1", m.c1),
        ("c2", m.c2),
        ("i1", m.i1),
        ("i2", m.i2),
    ] {
        if v.is_some() {
            keys.push(format!("{prefix}{name}"));
        }
    }
    keys
}

/// `a`, `a and b`, `a, b and c`.
fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The rig of the layers: `--params` (or a rig given as a value) over the
/// file's `[rig]`, which is its `params` file under its own keys; and the
/// check that nothing else describes the model.
fn resolve_rig(
    file: Option<&ScenarioFile>,
    file_model: Option<&ModelArgs>,
    src: &Sources<'_>,
) -> Result<Option<Rig>, UsageError> {
    // An empty [rig] (no file, no key) is no rig.
    let given = |r: &FileRig| r.params.is_some() || r.given().iter().any(Option::is_some);
    let file_rig = match file.and_then(|f| f.rig.as_ref().filter(|r| given(r)).map(|r| (f, r))) {
        None => None,
        Some((f, r)) => {
            let base = match &r.params {
                Some(path) => {
                    let full = match &f.dir {
                        Some(dir) if path.is_relative() => dir.join(path),
                        _ => path.clone(),
                    };
                    Some(read_params(&full).map_err(|e| {
                        UsageError(format!("scenario file {}, [rig] params: {e}", f.name))
                    })?)
                }
                None => None,
            };
            let params = dpend_rig::params::complete(&r.given(), base.as_ref(), &f.name).map_err(
                |e| match e {
                    dpend_rig::RigError::Params { message, .. } => {
                        UsageError(format!("scenario file {}: [rig] {message}", f.name))
                    }
                    other => UsageError(other.to_string()),
                },
            )?;
            Some(Rig {
                params,
                source: match &r.params {
                    Some(p) => format!("scenario file {}, [rig] params = {}", f.name, p.display()),
                    None => format!("scenario file {}, [rig]", f.name),
                },
            })
        }
    };
    let cli_rig = match (src.rig, src.params) {
        (Some(r), _) => {
            r.check().map_err(|e| UsageError(format!("`rig`: {e}")))?;
            Some(Rig {
                params: *r,
                source: "the rig's parameters given".into(),
            })
        }
        (None, Some(path)) => Some(Rig {
            params: read_params(path)?,
            source: format!("--params {}", path.display()),
        }),
        (None, None) => None,
    };
    let from_cli = cli_rig.is_some();
    let Some(rig) = cli_rig.or(file_rig) else {
        return Ok(None);
    };
    let what = if from_cli {
        "`--params`".to_string()
    } else {
        format!(
            "the scenario file {}'s [rig]",
            file.map_or("", |f| f.name.as_str())
        )
    };
    let flags = model_keys(src.model, "--", "model");
    if !flags.is_empty() {
        return usage(format!(
            "{what} gives the model (the rig's parameter file is the model), so {} cannot be \
             combined with it: change the value in the parameter file, or give it as a key of a \
             scenario file's [rig] section (m1, m2, l1, l2, r1, r2, I1, I2, Ir, gr, g)",
            and_list(&flags.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>())
        ));
    }
    if let (Some(m), Some(f)) = (file_model, file) {
        let keys = model_keys(m, "", "kind");
        if !keys.is_empty() {
            return usage(format!(
                "{what} gives the model (the rig's parameter file is the model), so the scenario \
                 file {}'s [model] {} {} cannot be combined with it: remove [model], or give the \
                 values as [rig] keys (m1, m2, l1, l2, r1, r2, I1, I2, Ir, gr, g)",
                f.name,
                if keys.len() > 1 { "keys" } else { "key" },
                and_list(&keys.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>())
            ));
        }
    }
    Ok(Some(rig))
}

/// The layers merged: preset, then file, then flags.
pub struct Layered {
    d: Draft,
    preset: Option<&'static Preset>,
    /// The file's `[friction]` and `[drive]`.
    file_forces: Option<(FileFriction, FileDrive)>,
    /// The rig (`--params`, `[rig]`), if any: the model.
    rig: Option<Rig>,
    /// True when `t_end` was set by the file or a flag (not only the preset).
    t_end_explicit: bool,
}

/// Merge the preset, the scenario file and the flags.
///
/// # Errors
/// A [`UsageError`] for an unreadable or malformed file, an unknown preset,
/// or conflicting values.
pub fn layered(src: &Sources<'_>) -> Result<Layered, UsageError> {
    let file = match src.config {
        Some(p) => Some(read_scenario(p)?),
        None => None,
    };
    layered_with(file, src)
}

/// [`layered`] with the scenario file already read (`src.config` is not
/// read).
///
/// # Errors
/// As [`layered`], but for reading the file.
pub fn layered_with(file: Option<ScenarioFile>, src: &Sources<'_>) -> Result<Layered, UsageError> {
    let preset_name = src
        .preset
        .clone()
        .or_else(|| file.as_ref().and_then(|f| f.preset.clone()));
    let preset = match &preset_name {
        Some(n) => Some(preset(n).ok_or_else(|| {
            let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
            UsageError(format!(
                "unknown preset `{n}`; the presets are: {}",
                names.join(", ")
            ))
        })?),
        None => None,
    };
    let mut d = preset.map(Draft::from_preset).unwrap_or_default();
    // The file's sections, in the flags' shapes: one layering for both.
    let file_layer = file.as_ref().map(ScenarioFile::as_args);
    let rig = resolve_rig(file.as_ref(), file_layer.as_ref().map(|(m, _, _)| m), src)?;
    let layers = file_layer
        .iter()
        .map(|(m, st, so)| (m, st, so, (1, "scenario file")))
        .chain(std::iter::once((
            src.model,
            src.state,
            src.solver,
            (2, "command line"),
        )));
    let mut t_end_explicit = false;
    for (model, state, solver, where_) in layers {
        t_end_explicit |= solver.t_end.is_some();
        d.apply(model, state, solver, where_)?;
    }
    Ok(Layered {
        d,
        preset,
        file_forces: file.map(|f| (f.friction, f.drive)),
        rig,
        t_end_explicit,
    })
}

impl Layered {
    /// The preset's name, if any.
    pub fn preset_name(&self) -> Option<&'static str> {
        self.preset.map(|p| p.name)
    }

    /// The rig (`--params`, `[rig]`), if the model is one.
    pub fn rig(&self) -> Option<&Rig> {
        self.rig.as_ref()
    }

    /// The pendulum: the rig's, or the one the model layers describe.
    ///
    /// # Errors
    /// A [`UsageError`] naming a bad parameter.
    pub fn pendulum(&self) -> Result<Pendulum, UsageError> {
        if let Some(r) = &self.rig {
            return r
                .params
                .pendulum()
                .map_err(|e| UsageError(format!("{}: {e}", r.source)));
        }
        let d = &self.d;
        let kind = d.kind.unwrap_or(ModelArg::PointMass);
        let m = d.m.map(|v| v.unwrap_or(1.0));
        let l = d.l.map(|v| v.unwrap_or(1.0));
        let g = d.g.unwrap_or(DEFAULT_G);
        if kind != ModelArg::Rigid {
            for (name, v) in [
                ("c1", d.c[0]),
                ("c2", d.c[1]),
                ("i1", d.i[0]),
                ("i2", d.i[1]),
            ] {
                if v.is_some() {
                    return usage(format!(
                        "`{name}` applies only to the rigid model (--model rigid)"
                    ));
                }
            }
        }
        match kind {
            ModelArg::PointMass => Pendulum::point_masses(m[0], m[1], l[0], l[1], g),
            ModelArg::Rods => Pendulum::rods(m[0], m[1], l[0], l[1], g),
            ModelArg::Rigid => Pendulum::rigid(
                Link {
                    m: m[0],
                    l: l[0],
                    c: d.c[0].unwrap_or(l[0]),
                    i: d.i[0].unwrap_or(0.0),
                },
                Link {
                    m: m[1],
                    l: l[1],
                    c: d.c[1].unwrap_or(l[1]),
                    i: d.i[1].unwrap_or(0.0),
                },
                g,
            ),
        }
        .map_err(|e| UsageError(e.to_string()))
    }

    /// The canonical initial state.
    ///
    /// # Errors
    /// A [`UsageError`] when no angles were given or a value is not finite.
    pub fn initial_state(&self, pendulum: &Pendulum) -> Result<[f64; 4], UsageError> {
        let (Some(th1), Some(th2)) = (self.d.theta[0], self.d.theta[1]) else {
            return usage(
                "no initial angles: give --preset NAME, a --config file with [initial] theta1/theta2, or \
                 --theta1 and --theta2",
            );
        };
        match self.d.motion.unwrap_or(Motion::Omega([0.0, 0.0])) {
            Motion::Omega(w) => Start::Velocities([th1, th2, w[0], w[1]]),
            Motion::Momenta(p) => Start::Momenta([th1, th2, p[0], p[1]]),
        }
        .canonical(pendulum)
        .map_err(|e| UsageError(e.to_string()))
    }

    /// The initial angular velocities exactly as given (in rad/s), when the
    /// start was given by velocities rather than momenta: the first sample
    /// shows these, not their round trip through the momenta.
    pub fn initial_velocities(&self) -> Option<[f64; 2]> {
        match self.d.motion.unwrap_or(Motion::Omega([0.0, 0.0])) {
            Motion::Omega(w) => Some(w),
            Motion::Momenta(_) => None,
        }
    }

    /// End time: the layers' value if a file or flag set it, else the
    /// preset's if `use_preset`, else `default`.
    ///
    /// # Errors
    /// A [`UsageError`] unless it is finite and > 0.
    pub fn t_end(&self, use_preset: bool, default: f64) -> Result<f64, UsageError> {
        let t = if self.t_end_explicit || use_preset {
            self.d.t_end.unwrap_or(default)
        } else {
            default
        };
        positive("t_end", t)
    }

    /// The integrator, with `default_tol` for rtol and atol unless given.
    ///
    /// A setting of another method than the chosen one is an error when it
    /// comes from the layer that chose the method or one above it (the user
    /// asked for both); from a layer below, it is irrelevant and dropped
    /// (`--method rk4` over a file written for dopri5 takes none of the
    /// file's tolerances).
    ///
    /// # Errors
    /// A [`UsageError`] naming a bad option or one that does not apply.
    pub fn method(
        &self,
        default: MethodArg,
        default_tol: f64,
        allow_rk4: bool,
    ) -> Result<Method, UsageError> {
        let mut d = self.d.clone();
        let kind = d.method.unwrap_or(default);
        let chosen_at = d.method_from.unwrap_or(0);
        let adaptive = matches!(kind, MethodArg::Dopri5 | MethodArg::Dop853);
        // rtol, atol, h_max belong to the adaptive methods; step to the fixed-step ones.
        for (k, slot) in [&mut d.rtol, &mut d.atol, &mut d.step, &mut d.h_max]
            .into_iter()
            .enumerate()
        {
            let applies = (k == 2) != adaptive;
            if !applies && d.opt_from[k] < chosen_at {
                *slot = None;
            }
        }
        match kind {
            MethodArg::Dopri5 | MethodArg::Dop853 => {
                if d.step.is_some() {
                    return usage(
                        "`step` applies only to the fixed-step methods rk4, gauss4, gauss6 (dopri5 and dop853 choose their own steps)",
                    );
                }
                let rtol = d.rtol.unwrap_or(default_tol);
                let atol = d.atol.unwrap_or(default_tol);
                let mut opts = if kind == MethodArg::Dopri5 {
                    Dopri5Options::with_tol(rtol, atol)
                } else {
                    dop853::default_options(rtol, atol)
                }
                .map_err(|e| UsageError(e.to_string()))?;
                opts.h_max = d.h_max.map(|h| positive("h_max", h)).transpose()?;
                opts.max_steps = d.max_steps.unwrap_or(100_000_000);
                if opts.max_steps == 0 {
                    return usage("invalid value for `max_steps`: 0 (must be >= 1)");
                }
                Ok(if kind == MethodArg::Dopri5 {
                    Method::Dopri5(opts)
                } else {
                    Method::Dop853(opts)
                })
            }
            MethodArg::Rk4 | MethodArg::Gauss4 | MethodArg::Gauss6 => {
                if !allow_rk4 {
                    return usage(
                        "this command needs an adaptive method: --method dopri5 or dop853",
                    );
                }
                for (name, v) in [("rtol", d.rtol), ("atol", d.atol), ("h_max", d.h_max)] {
                    if v.is_some() {
                        return usage(format!(
                            "`{name}` applies only to the adaptive methods (the fixed-step \
                             methods take --step)"
                        ));
                    }
                }
                use dpend::ode::GaussOrder;
                let step = |default: f64| positive("step", d.step.unwrap_or(default));
                Ok(match kind {
                    MethodArg::Rk4 => Method::Rk4(step(1e-3)?),
                    MethodArg::Gauss4 => Method::Gauss(step(1e-2)?, GaussOrder::Four),
                    _ => Method::Gauss(step(1e-2)?, GaussOrder::Six),
                })
            }
        }
    }

    /// The adaptive integrator as the analyses take it.
    ///
    /// # Errors
    /// As [`Layered::method`].
    pub fn integrator(&self, default_tol: f64) -> Result<dpend::analysis::Integrator, UsageError> {
        use dpend::analysis::{Integrator, Method as M};
        let (m, o) = match self.method(MethodArg::Dop853, default_tol, false)? {
            Method::Dopri5(o) => (M::Dopri5, o),
            Method::Dop853(o) => (M::Dop853, o),
            Method::Rk4(_) | Method::Gauss(..) => {
                return usage("this command needs an adaptive method: dopri5 or dop853")
            }
        };
        Ok(Integrator {
            method: m,
            rtol: o.tol.rtol()[0],
            atol: o.tol.atol()[0],
            h_max: o.h_max,
            max_steps: o.max_steps,
        })
    }

    /// Output spacing (default 0.01 s).
    ///
    /// # Errors
    /// A [`UsageError`] unless it is finite and > 0.
    pub fn dt(&self) -> Result<f64, UsageError> {
        positive("dt", self.d.dt.unwrap_or(0.01))
    }
}

/// Warnings about a start: at an unstable equilibrium, its motion is round-off.
pub fn start_warnings(pendulum: &Pendulum, y0: &[f64; 4], preset: Option<&str>) -> Vec<String> {
    let mut warnings = Vec::new();
    if let Some(e) = pendulum.near_equilibrium(y0, 1e-9) {
        if !pendulum.is_stable(e) {
            let tilted = preset
                .filter(|p| preset_exists(&format!("{p}-tilted")))
                .map(|p| format!("--preset {p}-tilted"));
            let suggestion = tilted.unwrap_or_else(|| format!("--theta1 {}", y0[0] - 1e-3));
            warnings.push(format!(
                "the start (θ1, θ2) = ({}, {}) at rest is the unstable {} equilibrium: the exact motion \
                 stays there forever. Any motion you see is floating-point round-off growing (sin(π) = 1.2e-16 \
                 in double precision), and a change of one ulp changes it completely. For a physically \
                 meaningful nearby start, tilt the upper link by 1 mrad: {suggestion}",
                y0[0],
                y0[1],
                e.name()
            ));
        }
    }
    warnings
}

fn preset_exists(name: &str) -> bool {
    preset(name).is_some()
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

/// The friction laws a scenario file names (`[friction] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FileLaw {
    /// Exact stick–slip.
    Exact,
    /// `-kinetic · tanh(v / smooth_width)`.
    Smooth,
    /// `-kinetic · atan(sharpness · v)` (the lab rig's; sharpness 100 by default).
    Atan,
}

/// `[friction]` of a scenario file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileFriction {
    pub shoulder: Option<FileJoint>,
    pub elbow: Option<FileJoint>,
    pub law: Option<FileLaw>,
    pub smooth_width: Option<f64>,
    pub sharpness: Option<f64>,
}

impl FileFriction {
    /// The law `[friction]` chooses, if any: `law`, or the law its
    /// `smooth_width` or `sharpness` implies.
    fn law(&self) -> Result<Option<FrictionLaw>, UsageError> {
        let bad = |m: &str| usage(format!("[friction]: {m}"));
        let law = match (self.law, self.smooth_width, self.sharpness) {
            (None, None, None) => return Ok(None),
            (_, Some(_), Some(_)) => return bad(
                "`smooth_width` (the tanh law) and `sharpness` (the atan law) exclude each other",
            ),
            (Some(FileLaw::Exact), Some(_), _) | (Some(FileLaw::Exact), _, Some(_)) => {
                return bad("law = \"exact\" takes neither `smooth_width` nor `sharpness`")
            }
            (Some(FileLaw::Exact), None, None) => FrictionLaw::Exact,
            (Some(FileLaw::Smooth), None, _) => {
                return bad(
                    "law = \"smooth\" needs `smooth_width` (rad/s), the velocity scale of its tanh",
                )
            }
            (Some(FileLaw::Atan), Some(_), _) => {
                return bad(
                    "`smooth_width` belongs to law = \"smooth\", `sharpness` to law = \"atan\"",
                )
            }
            (Some(FileLaw::Smooth) | None, Some(w), None) => FrictionLaw::Smooth { width: w },
            (Some(FileLaw::Atan) | None, None, k) => FrictionLaw::Atan {
                sharpness: k.unwrap_or(RIG_COULOMB_SHARPNESS),
            },
        };
        Ok(Some(law))
    }
}

/// `law` applied to `f`, checked (`what` names where it came from).
fn with_law(f: Friction, law: FrictionLaw, what: &str) -> Result<Friction, UsageError> {
    match law {
        FrictionLaw::Exact => Ok(Friction {
            law: FrictionLaw::Exact,
            ..f
        }),
        FrictionLaw::Smooth { width } => f.smooth(width),
        FrictionLaw::Atan { sharpness } => f.atan(sharpness),
    }
    .map_err(|e| UsageError(format!("{what}: {e}")))
}

/// `[drive]` of a scenario file (the flags' spellings).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileDrive {
    pub shoulder: Option<String>,
    pub elbow: Option<String>,
    pub pivot: Option<String>,
    pub torque_limit: Option<[f64; 2]>,
}

/// The joint friction and drives of a run: the model's non-conservative part.
#[derive(Debug, Clone)]
pub struct Forces {
    /// Friction.
    pub friction: Friction,
    /// Drives.
    pub drives: Drives,
    /// Sensor columns.
    pub sensors: bool,
}

/// The comma-separated numbers of `spec`, as many as `n` allows (`what`
/// names the value in errors).
pub fn nums(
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

/// A `--shoulder-friction`/`--elbow-friction` spec: `DAMPING,KINETIC,BREAKAWAY`.
pub fn parse_friction(joint: Joint, spec: &str) -> Result<JointFriction, UsageError> {
    let v = nums(spec, &format!("--{}-friction", joint.name()), 3..=3)?;
    joint_friction(joint, v[0], v[1], Some(v[2]))
}

/// A torque drive spec (`constant:T`, `sine:A,F[,PHASE]`, `step:T,B,A`,
/// `table:FILE.csv`, `none`); a table is read from its file.
pub fn parse_torque(joint: Joint, spec: &str) -> Result<TorqueDrive, UsageError> {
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
            let text = read_limited(Path::new(rest.trim()), TABLE_LIMIT, "torque table")
                .map_err(|e| UsageError(format!("{what}: {e}")))?;
            Table::from_csv(&text)
                .map(TorqueDrive::Table)
                .map_err(|e| UsageError(format!("{what}: {} {e}", rest.trim())))
        }
        _ => Err(UsageError(format!(
            "invalid {what} `{spec}`: expected constant:T, sine:A,F[,PHASE], step:TIME,BEFORE,AFTER, table:FILE.csv or none"
        ))),
    }
}

/// A pivot motion spec (`vertical:A,F`, `horizontal:A,F`, `fixed`).
pub fn parse_pivot(spec: &str) -> Result<PivotMotion, UsageError> {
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

impl Layered {
    /// The joint friction and drives from the preset, the rig, the scenario
    /// file and the flags (in that order of precedence, lowest first);
    /// `None` when there are none, i.e. the pendulum is the free,
    /// conservative one.
    ///
    /// The rig's friction (its law `atan(100 v)`) replaces the preset's;
    /// `[friction]` joints and the friction flags override it joint by
    /// joint, and a law they name (`law`, `--smooth-friction`,
    /// `--atan-friction`) applies to both joints. The rig's torque limits
    /// are the drives' limits unless `[drive] torque_limit` or
    /// `--torque-limit` says otherwise; limits alone (without a drive) make
    /// no forces.
    ///
    /// # Errors
    /// A [`UsageError`] naming the bad value.
    pub fn forces(&self, fa: &FrictionArgs) -> Result<Option<Forces>, UsageError> {
        self.forces_with(fa, true)
    }

    /// [`Layered::forces`] without the rig's own friction (the rig's torque
    /// limits stay): what the preset, the file and the flags add.
    ///
    /// # Errors
    /// As [`Layered::forces`].
    pub fn forces_besides_rig(&self, fa: &FrictionArgs) -> Result<Option<Forces>, UsageError> {
        self.forces_with(fa, false)
    }

    /// [`Layered::forces`], with or without the rig's friction.
    fn forces_with(
        &self,
        fa: &FrictionArgs,
        rig_friction: bool,
    ) -> Result<Option<Forces>, UsageError> {
        let preset = self.preset_name();
        let (mut friction, mut drives) = preset
            .and_then(dpend::hybrid::presets::forces)
            .unwrap_or_default();
        let mut any = preset.and_then(dpend::hybrid::presets::forces).is_some();
        if let Some(r) = &self.rig {
            drives.limits = r.params.torque_limits();
            friction = if rig_friction {
                r.params
                    .friction()
                    .map_err(|e| UsageError(format!("{}: {e}", r.source)))?
            } else {
                Friction::default()
            };
            any = friction.any() || drives.any();
        }
        let mut law = None;
        if let Some((ff, fd)) = &self.file_forces {
            for (j, fj) in [(Joint::Shoulder, ff.shoulder), (Joint::Elbow, ff.elbow)] {
                if let Some(fj) = fj {
                    friction.joints[j.index()] =
                        joint_friction(j, fj.damping, fj.kinetic, fj.breakaway)?;
                    any = true;
                }
            }
            law = ff.law()?;
            for (j, spec) in [(Joint::Shoulder, &fd.shoulder), (Joint::Elbow, &fd.elbow)] {
                if let Some(s) = spec {
                    drives.torque[j.index()] = parse_torque(j, s)?;
                    any = true;
                }
            }
            if let Some(s) = &fd.pivot {
                drives.pivot = parse_pivot(s)?;
                any = true;
            }
            if let Some(tl) = fd.torque_limit {
                drives.limits = tl;
                drives
                    .check_limits()
                    .map_err(|e| UsageError(format!("[drive] torque_limit: {e}")))?;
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
        if let Some(spec) = &fa.torque_limit {
            drives.limits = match nums(spec, "--torque-limit", 1..=64)?.as_slice() {
                [t] => [*t, *t],
                [a, b] => [*a, *b],
                _ => {
                    return usage(format!(
                        "--torque-limit `{spec}`: it takes one value or two (T1,T2), N m"
                    ))
                }
            };
            drives
                .check_limits()
                .map_err(|e| UsageError(format!("--torque-limit: {e}")))?;
        }
        let mut what = "[friction]";
        if let Some(w) = fa.smooth_friction {
            law = Some(FrictionLaw::Smooth { width: w });
            what = "--smooth-friction";
        }
        if let Some(k) = fa.atan_friction {
            law = Some(FrictionLaw::Atan { sharpness: k });
            what = "--atan-friction";
        }
        if let Some(l) = law {
            friction = with_law(friction, l, what)?;
            any = true;
        }
        if fa.sensors {
            any = true;
        }
        Ok(any.then_some(Forces {
            friction,
            drives,
            sensors: fa.sensors,
        }))
    }

    /// For the analyses of the free pendulum: refuse a scenario whose preset
    /// or file adds joint friction or drives (which `command` would ignore).
    /// A rig's own friction is not refused (a parameter file always has
    /// friction coefficients): [`Layered::model_warnings`] says it is not
    /// used.
    ///
    /// # Errors
    /// A [`UsageError`] saying where the forces come from.
    pub fn require_free(&self, command: &str) -> Result<(), UsageError> {
        if self.forces_with(&FrictionArgs::default(), false)?.is_some() {
            let from = match self.preset_name() {
                Some(p) if dpend::hybrid::presets::forces(p).is_some() => {
                    format!("the preset `{p}`")
                }
                _ => "the scenario file's [friction]/[drive]".to_string(),
            };
            return usage(format!(
                "{from} adds joint friction or drives, but `dpend {command}` analyses the free, \
                 conservative pendulum; use `dpend simulate` or `dpend plot stiction` for it"
            ));
        }
        Ok(())
    }

    /// What to warn about the model, once, on stderr (unless `--quiet`):
    /// what is unphysical about a rig's parameters
    /// ([`Pendulum::warnings`]), and, for `analysis` (a command of the
    /// free, conservative pendulum), that the rig's friction is not used.
    pub fn model_warnings(&self, p: &Pendulum, analysis: Option<&str>) -> Vec<String> {
        let mut w = p.warnings();
        if let (Some(r), Some(cmd)) = (&self.rig, analysis) {
            let rp = &r.params;
            if [rp.b1, rp.b2, rp.cf1, rp.cf2].iter().any(|&v| v != 0.0) {
                w.push(format!(
                    "the rig's friction (b1 = {}, b2 = {} N m s/rad, cf1 = {}, cf2 = {} N m) is not \
                     used: `dpend {cmd}` analyses the free, conservative pendulum (with the rig's \
                     inertias and rotors); `dpend simulate` runs it with its friction",
                    Num(rp.b1),
                    Num(rp.b2),
                    Num(rp.cf1),
                    Num(rp.cf2)
                ));
            }
        }
        w
    }
}

/// A number for JSON: `null` where it is not finite (a torque limit of
/// `inf`, none).
fn finite_or_null(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// A rig's parameters as JSON, under the parameter file's key names
/// (`null` for an infinite torque limit: none).
pub fn rig_json(r: &RigParams) -> Value {
    let mut m = serde_json::Map::new();
    for (k, v) in RIG_KEYS.iter().zip(r.values()) {
        m.insert((*k).to_string(), finite_or_null(v));
    }
    Value::Object(m)
}

/// What a JSON summary's `model` records beyond the links for a pendulum
/// with motor rotors and for a rig: `rotors` (inertia, gear ratio), the
/// constant `coupling` C of the mass matrix, and the rig's parameters
/// (`rig`, with `rig_source`, where they came from). Nothing for the other
/// models, whose summaries stay as they were.
pub fn add_rig_json(model: &mut Value, p: &Pendulum, rig: Option<&Rig>) {
    if p.kind() == dpend::models::ModelKind::Rig || p.coupling() != 0.0 {
        let r = p.rotors();
        model["rotors"] = json!({"inertia": r.inertia, "gear": r.gear});
        model["coupling"] = json!(p.coupling());
    }
    if let Some(r) = rig {
        model["rig"] = rig_json(&r.params);
        model["rig_source"] = json!(r.source);
    }
}
