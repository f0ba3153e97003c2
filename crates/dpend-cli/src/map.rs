//! `dpend map KIND`: maps over a grid of starts or parameters
//! (dpend-ensemble), written as NPY with a JSON side file (and a picture
//! with `--png`), all or none of them, optionally one shard (a block of
//! rows) of the map at a time, joined by `dpend merge` (`merge.rs`); and
//! `dpend map poincare`, the fixed-energy Poincaré ensemble.

use crate::args::{DirectionArg, MethodArg, ScenarioArgs, SolverArgs};
use crate::error::note;
use crate::error::{Num, UsageError};
use crate::output::{commit_all, Staged};
use crate::scenario::{layered, Sources};
use clap::{Args, ValueEnum};
use dpend::analysis::poincare::{Coord, PoincareSection};
use dpend::models::Pendulum;
use dpend::ode::Direction;
use dpend_ensemble::{
    section_min_energy, seed_params, shard_rows, Axis, MapSpec, Method, Options, Param, Quantity,
    MAX_CROSSINGS, TILE,
};
use serde_json::{json, Value};
use std::io::{BufWriter, IsTerminal, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MapKind {
    /// Time until |θ1| or |θ2| first exceeds π, s (the end time if never).
    Flip,
    /// Finite-time Lyapunov exponent over [0, T], 1/s (renormalised twin trajectory).
    Ftle,
    /// Relative energy error |H(T) − H(0)| / |H(0)| of the method at T.
    EnergyError,
    /// Canonical state (θ1, θ2, p1, p2) at T: shape (ny, nx, 4).
    Final,
    /// The integrator's work to T: accepted steps, rejected attempts, right-hand-side evaluations; shape (ny, nx, 3).
    Work,
    /// Mean MEGNO ⟨Y⟩ at T (tangent flow on RK4 lanes): about 2 on a torus, 0 near a stable periodic orbit, growing like λ1 T / 2 where chaotic.
    Megno,
    /// Fast Lyapunov indicator sup ln |v| at T (the renormalisation instants; |v(0)| = 1): about ln T regular, λ1 T chaotic.
    Fli,
    /// SALI of two deviation vectors at T (floor 1e-16): away from 0 regular, falls like exp(−(λ1 − λ2) t) chaotic.
    Sali,
    /// GALI_k of k deviation vectors at T (--k 2, 3 or 4; floor 1e-16): regular constant (k = 2) or a power of 1/t, chaotic exponentially small.
    Gali,
    /// Fixed-energy Poincaré map: seeds on the section (--x/--y: theta1 and omega1 on θ2 = 0) at --energy, the first --crossings crossings of each, shape (ny, nx, K, 2).
    Poincare,
}

impl MapKind {
    fn name(self) -> &'static str {
        match self {
            MapKind::Flip => "flip",
            MapKind::Ftle => "ftle",
            MapKind::EnergyError => "energy-error",
            MapKind::Final => "final",
            MapKind::Work => "work",
            MapKind::Poincare => "poincare",
            MapKind::Megno => "megno",
            MapKind::Fli => "fli",
            MapKind::Sali => "sali",
            MapKind::Gali => "gali",
        }
    }

    /// The chaos indicator of this kind (`k` for GALI_k), if it is one.
    fn indicator(self, k: usize) -> Option<dpend_ensemble::Indicator> {
        use dpend_ensemble::Indicator;
        match self {
            MapKind::Megno => Some(Indicator::Megno),
            MapKind::Fli => Some(Indicator::Fli),
            MapKind::Sali => Some(Indicator::Sali),
            MapKind::Gali => Some(Indicator::Gali(k)),
            _ => None,
        }
    }
}

/// `dpend map`: a map of one of the [`MapKind`]s with its flags, or `dpend
/// map roa`, the region of attraction of an LQR (the command `dpend control
/// roa` also names: the same flags, the same run, the same files).
#[derive(Debug, Args)]
pub struct MapCommand {
    /// `roa`.
    #[command(subcommand)]
    pub sub: Option<MapSub>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub args: Option<MapArgs>,
}

/// The map that has flags of its own.
#[derive(Debug, clap::Subcommand)]
pub enum MapSub {
    /// Region of attraction of an LQR: for each start of a grid, the time from which the closed loop stays in the goal box (NPY + JSON, --png); the same command as `dpend control roa`.
    #[command(allow_negative_numbers = true)]
    Roa(crate::control::RoaArgs),
}

/// `dpend map KIND` or `dpend map roa`.
///
/// # Errors
/// As [`map`] and [`crate::control::roa_cmd`].
pub fn map_command(cmd: &MapCommand) -> anyhow::Result<()> {
    match (&cmd.sub, &cmd.args) {
        (Some(MapSub::Roa(a)), _) => crate::control::roa_cmd(a),
        (None, Some(a)) => map(a),
        // clap asks for KIND, --x, --y and --output without a subcommand.
        (None, None) => Err(UsageError(
            "dpend map needs a KIND (flip, ftle, energy-error, final, work, megno, fli, sali, gali, poincare, or roa) and its flags"
                .into(),
        )
        .into()),
    }
}

/// `dpend map KIND`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// What each grid point reports (and `roa`, the region of attraction of an LQR, with flags of its own: `dpend map roa --help`).
    #[arg(value_enum)]
    pub kind: MapKind,
    /// Column axis, NAME=FROM:TO:N with NAME one of theta1, theta2, omega1, omega2, m1, m2, l1, l2, g (angles in rad, or degrees with --degrees; N >= 1, ends included).
    #[arg(long, value_name = "NAME=FROM:TO:N")]
    pub x: String,
    /// Row axis, as --x.
    #[arg(long, value_name = "NAME=FROM:TO:N")]
    pub y: String,
    /// Compute only part K of N (1-based): a block of rows; join the parts with `dpend merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// The map, NPY (float64, row-major, shape (ny, nx) or (ny, nx, 4); the name must end in .npy); the axes, parameters and the NPY's SHA-256 go to FILE.json beside it.
    #[arg(long, short = 'o', value_name = "FILE.npy")]
    pub output: PathBuf,
    /// Also draw the map as a picture (FILE.png or FILE.svg: viridis colour map with a colour bar; not for `final`).
    #[arg(long, value_name = "FILE.png|svg")]
    pub png: Option<PathBuf>,
    /// Initial separation of the twin trajectory (ftle).
    #[arg(long, default_value_t = 1e-8)]
    pub d0: f64,
    /// Steps between renormalisations of the twin (ftle; accepted steps of each pendulum with dopri5) or of the deviation vectors (megno, fli, sali, gali), >= 1.
    #[arg(long, default_value_t = 10)]
    pub renorm: usize,
    /// How many deviation vectors GALI_k spans, 2, 3 or 4 (gali) [default: 2].
    #[arg(long, value_name = "K")]
    pub k: Option<usize>,
    /// The energy of every seed, J (poincare; at least the lowest energy on the section, −(G1 + G2) for θ2 = 0).
    #[arg(long, allow_hyphen_values = true)]
    pub energy: Option<f64>,
    /// Crossings recorded per orbit, 1..=100000 (poincare) [default: 200].
    #[arg(long, value_name = "K")]
    pub crossings: Option<usize>,
    /// The section, theta1=VALUE or theta2=VALUE (rad, or degrees with --degrees), crossed modulo 2π (poincare) [default: theta2=0].
    #[arg(long, value_name = "COORD=VALUE", allow_hyphen_values = true)]
    pub section: Option<String>,
    /// Which crossings count and fix the seeds' missing velocity: rising (for θ2: ω2 > 0) or falling (poincare) [default: rising].
    #[arg(long, value_enum)]
    pub direction: Option<DirectionArg>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub solver: SolverArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn usage<T>(msg: impl Into<String>) -> Result<T, UsageError> {
    Err(UsageError(msg.into()))
}

/// One axis of a map as asked: `NAME=FROM:TO:N` as the command line spells
/// it, or its parts (from Python); checked by [`plan`].
#[derive(Debug, Clone, PartialEq)]
pub enum AxisRequest {
    /// `NAME=FROM:TO:N`.
    Text(String),
    /// The same, parsed: a parameter name of [`Param::NAMES`], the ends (rad,
    /// or degrees with `degrees`) and the count.
    Parts {
        /// The parameter's name.
        name: String,
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values, 1..=65536.
        n: usize,
    },
}

impl AxisRequest {
    /// How a message quotes it: as the command line spells it.
    pub fn text(&self) -> String {
        match self {
            AxisRequest::Text(t) => t.clone(),
            AxisRequest::Parts { name, from, to, n } => format!("{name}={from}:{to}:{n}"),
        }
    }
}

/// The largest count of an axis.
pub const MAX_AXIS_POINTS: usize = 65_536;

fn axis(flag: &str, req: &AxisRequest, degrees: bool) -> Result<Axis, UsageError> {
    let text = req.text();
    let bad = || {
        UsageError(format!(
            "`{flag}` = {text}: expected NAME=FROM:TO:N, NAME one of {}",
            Param::NAMES.join(", ")
        ))
    };
    let (param, a, b, n) = match req {
        AxisRequest::Text(text) => {
            let (name, range) = text.split_once('=').ok_or_else(bad)?;
            let param = Param::parse(name.trim()).ok_or_else(bad)?;
            let parts: Vec<&str> = range.split(':').collect();
            if parts.len() != 3 {
                return Err(bad());
            }
            let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
            let (Some(a), Some(b), Ok(n)) = (num(parts[0]), num(parts[1]), parts[2].trim().parse())
            else {
                return Err(bad());
            };
            (param, a, b, n)
        }
        AxisRequest::Parts { name, from, to, n } => {
            let param = Param::parse(name.trim()).ok_or_else(bad)?;
            if !(from.is_finite() && to.is_finite()) {
                return Err(bad());
            }
            (param, *from, *to, *n)
        }
    };
    if n == 0 || n > MAX_AXIS_POINTS {
        return usage(format!("`{flag}` = {text}: N must be in 1..=65536"));
    }
    let s = if degrees && param.is_angular() {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    Ok(Axis {
        param,
        from: a * s,
        to: b * s,
        n,
    })
}

/// Parse `K/N` (1-based) into a 0-based part and a count.
fn shard(text: &str, rows: usize) -> Result<(usize, usize), UsageError> {
    let bad = || UsageError(format!("`shard` = {text}: expected K/N with 1 <= K <= N"));
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    if n > rows {
        return usage(format!(
            "`shard` = {text}: more shards than rows ({rows}); use at most {rows}"
        ));
    }
    Ok((k - 1, n))
}

/// The JSON side file of `npy`: `FILE.npy` → `FILE.json`.
pub fn side_file(npy: &Path) -> PathBuf {
    npy.with_extension("json")
}

/// The base pendulum of a map, as its side file records it: the links (c
/// and i about the centres of mass) and g, and for a rig also its model's
/// parameters as the parameter file names them (`rig`: m1 m2 l1 l2 r1 r2
/// I1 I2 Ir gr g), the rotors and the mass matrix's coupling C. The rig's
/// friction and torque limits, which a map does not use, are under the side
/// file's `rig_not_used`.
fn pendulum_json(p: &Pendulum, rig: Option<&crate::scenario::Rig>) -> Value {
    let [a, b] = p.links();
    let mut v = json!({
        "model": p.kind().name(),
        "m1": a.m, "m2": b.m, "l1": a.l, "l2": b.l, "c1": a.c, "c2": b.c, "i1": a.i, "i2": b.i,
        "g": p.g(),
    });
    if p.kind() == dpend::models::ModelKind::Rig || p.coupling() != 0.0 {
        let r = p.rotors();
        v["rotor_inertia"] = json!(r.inertia);
        v["gear_ratio"] = json!(r.gear);
        v["coupling"] = json!(p.coupling());
    }
    if let Some(r) = rig {
        let all = crate::scenario::rig_json(&r.params);
        let model: serde_json::Map<String, Value> = all
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(k, _)| !RIG_NOT_USED.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        v["rig"] = Value::Object(model);
    }
    v
}

/// The rig's parameters a map does not use (it integrates the conservative
/// pendulum).
const RIG_NOT_USED: [&str; 6] = ["b1", "b2", "cf1", "cf2", "tl1", "tl2"];

/// The rig's friction and torque limits, when it has any, as the side file
/// records them: not used.
fn rig_not_used(rig: Option<&crate::scenario::Rig>) -> Option<Value> {
    let r = rig?;
    let p = &r.params;
    let any = [p.b1, p.b2, p.cf1, p.cf2].iter().any(|&v| v != 0.0)
        || p.tl1.is_finite()
        || p.tl2.is_finite();
    if !any {
        return None;
    }
    let all = crate::scenario::rig_json(p);
    let mut m: serde_json::Map<String, Value> = RIG_NOT_USED
        .iter()
        .map(|k| ((*k).to_string(), all[*k].clone()))
        .collect();
    m.insert(
        "why".into(),
        json!("a map integrates the free, conservative pendulum: the rig's friction and torque limits are not used"),
    );
    Some(Value::Object(m))
}

fn axis_unit(a: &Axis) -> &'static str {
    match a.param {
        Param::Theta1 | Param::Theta2 => "rad",
        Param::Omega1 | Param::Omega2 => "rad/s",
        Param::M1 | Param::M2 => "kg",
        Param::L1 | Param::L2 => "m",
        Param::G => "m/s^2",
    }
}

fn axis_json(a: &Axis) -> Value {
    let unit = match a.param {
        Param::Theta1 | Param::Theta2 => "rad",
        Param::Omega1 | Param::Omega2 => "rad/s",
        Param::M1 | Param::M2 => "kg",
        Param::L1 | Param::L2 => "m",
        Param::G => "m/s^2",
    };
    json!({"name": a.param.name(), "from": a.from, "to": a.to, "n": a.n, "unit": unit})
}

/// Default tolerances of `dpend map --method dopri5`.
const MAP_TOL: f64 = 1e-9;

/// The integrator of `dpend map` from `--method`, `--step`, `--rtol`, `--atol`.
fn map_method(s: &SolverArgs) -> Result<Method, UsageError> {
    for (name, given) in [
        ("dt", s.dt.is_some()),
        ("h_max", s.h_max.is_some()),
        ("max_steps", s.max_steps.is_some()),
    ] {
        if given {
            return usage(format!(
                "`{name}` does not apply to dpend map (its members take --step, or --rtol/--atol with dopri5)"
            ));
        }
    }
    let kind = s.method.unwrap_or(MethodArg::Rk4);
    let method = match kind {
        MethodArg::Rk4 | MethodArg::Gauss4 => {
            for (name, v) in [("rtol", s.rtol), ("atol", s.atol)] {
                if v.is_some() {
                    return usage(format!(
                        "`{name}` applies only to --method dopri5 (rk4 and gauss4 take --step)"
                    ));
                }
            }
            let dt = s.step.unwrap_or(0.01);
            if kind == MethodArg::Rk4 {
                Method::Rk4 { dt }
            } else {
                Method::Gl4 { dt }
            }
        }
        MethodArg::Dopri5 => {
            if s.step.is_some() {
                return usage(
                    "`step` applies only to the fixed-step methods rk4 and gauss4 (dopri5 chooses its own steps; set --rtol, --atol)",
                );
            }
            Method::Dopri5 {
                rtol: s.rtol.unwrap_or(MAP_TOL),
                atol: s.atol.unwrap_or(MAP_TOL),
            }
        }
        MethodArg::Dop853 | MethodArg::Gauss6 => return usage(
            "dpend map integrates with --method rk4, gauss4 (gl4) or dopri5 (not dop853 or gauss6)",
        ),
    };
    if let Err((field, allowed)) = method.check() {
        let (flag, value) = match (field, method) {
            (_, Method::Rk4 { dt } | Method::Gl4 { dt }) => ("step", dt),
            ("atol", Method::Dopri5 { atol, .. }) => ("atol", atol),
            (_, Method::Dopri5 { rtol, .. }) => ("rtol", rtol),
        };
        return usage(format!("`{flag}` = {}: {allowed}", Num(value)));
    }
    Ok(method)
}

/// The section coordinate of an axis parameter (θ and ω only).
fn coord_of(p: Param) -> Coord {
    match p {
        Param::Theta1 => Coord::Theta1,
        Param::Theta2 => Coord::Theta2,
        Param::Omega1 => Coord::Omega1,
        _ => Coord::Omega2,
    }
}

/// A coordinate's label for a picture, with its unit.
fn coord_label(c: Coord) -> &'static str {
    match c {
        Coord::Theta1 => "θ1 (rad)",
        Coord::Theta2 => "θ2 (rad)",
        Coord::Omega1 => "ω1 (rad/s)",
        Coord::Omega2 => "ω2 (rad/s)",
        Coord::P1 => "p1 (kg m²/s)",
        Coord::P2 => "p2 (kg m²/s)",
    }
}

/// The options of `dpend map poincare`, checked: the quantity.
fn poincare_quantity(
    args: &MapRequest,
    base: &Pendulum,
    x: &Axis,
    y: &Axis,
) -> Result<Quantity, UsageError> {
    let mut section = PoincareSection::default();
    if let Some(spec) = &args.section {
        let bad = || {
            UsageError(format!(
                "`section` = {spec}: expected theta1=VALUE or theta2=VALUE (a fixed-energy map is seeded on an angle section)"
            ))
        };
        let (name, value) = spec.split_once('=').ok_or_else(bad)?;
        section.coord = match name.trim() {
            "theta1" => Coord::Theta1,
            "theta2" => Coord::Theta2,
            _ => return Err(bad()),
        };
        let v: f64 = value.trim().parse().map_err(|_| bad())?;
        if !v.is_finite() {
            return Err(bad());
        }
        section.value = if args.scenario.state.degrees {
            v.to_radians()
        } else {
            v
        };
    }
    section.direction = match args.direction.unwrap_or(DirectionArg::Rising) {
        DirectionArg::Rising => Direction::Rising,
        DirectionArg::Falling => Direction::Falling,
        DirectionArg::Both => {
            return usage(
                "`direction` = both: a fixed-energy map needs rising or falling (the direction picks the seeds' missing velocity)",
            )
        }
    };
    let want = seed_params(&section).unwrap_or([Param::Theta1, Param::Omega1]);
    let mut got = [x.param, y.param];
    got.sort_by_key(|p| *p as usize);
    if got != want {
        return usage(format!(
            "`dpend map poincare` on the section {}={}: --x and --y must be {} and {} (the seed's other angle and its angular velocity), not {} and {}",
            section.coord.name(),
            section.value,
            want[0].name(),
            want[1].name(),
            x.param.name(),
            y.param.name()
        ));
    }
    section.projection = [coord_of(x.param), coord_of(y.param)];
    let Some(energy) = args.energy else {
        return usage("`dpend map poincare` needs --energy E (J): the energy of every seed");
    };
    let e_min = section_min_energy(base, &section);
    if !energy.is_finite() || energy < e_min {
        return usage(format!(
            "`energy` = {energy}: must be a finite number >= {e_min} J, the lowest energy on the section {}={} (at rest, the other link hanging down)",
            section.coord.name(),
            section.value
        ));
    }
    let k = args.crossings.unwrap_or(200);
    if k == 0 || k > MAX_CROSSINGS {
        return usage(format!("`crossings` = {k}: must be in 1..={MAX_CROSSINGS}"));
    }
    let row_bytes = (x.n as f64) * (2 * k) as f64 * 8.0;
    if row_bytes > (1u64 << 30) as f64 {
        return usage(format!(
            "one row of the map (--x count {} × 2 × --crossings {k} values) would take {:.1} GB: lower --crossings or the --x count",
            x.n,
            row_bytes / 1e9
        ));
    }
    Ok(Quantity::Poincare {
        crossings: k,
        section,
        energy,
    })
}

/// The side file's `indicator`: the definition of the value and how it is
/// computed (see `dpend_ensemble::tangent`).
fn indicator_json(which: dpend_ensemble::Indicator, renorm: usize) -> Value {
    use dpend_ensemble::{tangent, Indicator};
    let (name, definition) = match which {
        Indicator::Megno => ("MEGNO", "mean MEGNO <Y>(T) = ybar(T)/T, ytilde' = (v'.v / v.v) t, ybar' = 2 ytilde / t (Gozdziewski et al. 2001), integrated as two more RK4 components of the lane; about 2 on a torus, 0 near a stable periodic orbit, lambda1 T / 2 on a chaotic orbit"),
        Indicator::Fli => ("FLI", "fast Lyapunov indicator: the largest ln |v| at the renormalisation instants up to T, |v(0)| = 1 (natural logarithm); about ln T regular, lambda1 T chaotic"),
        Indicator::Sali => ("SALI", "SALI(T) = min(|u1 + u2|, |u1 - u2|) of the two unit deviation vectors at T, at least the floor; away from 0 regular, exp(-(lambda1 - lambda2) T) chaotic"),
        Indicator::Gali(_) => ("GALI", "GALI_k(T): the volume sqrt(det(U^T U)) of the k unit deviation vectors at T (the product of the diagonal of their QR), at least the floor; constant (k = 2) or falling like T^(-2(k-2)) regular, exponentially small chaotic"),
    };
    let mut v = json!({
        "name": name,
        "definition": definition,
        "vectors": which.vectors(),
        "initial_vectors": format!("dpend_analysis::lyapunov::random_frame({}) (the first {} of the orthonormal set `dpend indicators --seed {}` uses)", tangent::SEED, which.vectors(), tangent::SEED),
        "tangent_flow": "v' = J(y) v, J the analytic Jacobian of the canonical equations, applied as a Jacobian-vector product per lane; RK4 with the map's step, the state and vectors together",
        "renorm_steps": renorm,
        "renormalisation": "every renorm_steps steps and after the last, each vector divided by its own norm (not orthogonalised)",
    });
    if let Indicator::Gali(k) = which {
        v["k"] = json!(k);
    }
    if matches!(which, Indicator::Sali | Indicator::Gali(_)) {
        v["floor"] = json!(tangent::FLOOR);
    }
    v
}

/// What `dpend map` (and `dpend.map` in Python) is asked for: everything
/// but where the results go. [`plan`] checks it.
#[derive(Debug, Clone)]
pub struct MapRequest {
    /// What each grid point reports.
    pub kind: MapKind,
    /// Column axis (`--x`).
    pub x: AxisRequest,
    /// Row axis (`--y`).
    pub y: AxisRequest,
    /// `K/N`: part K of N (1-based), a block of rows (`--shard`).
    pub shard: Option<String>,
    /// Initial separation of the twin trajectory (ftle).
    pub d0: f64,
    /// Steps between renormalisations (ftle, megno, fli, sali, gali), >= 1.
    pub renorm: usize,
    /// GALI_k's k (gali) [default: 2].
    pub k: Option<usize>,
    /// The energy of every seed, J (poincare).
    pub energy: Option<f64>,
    /// Crossings recorded per orbit (poincare) [default: 200].
    pub crossings: Option<usize>,
    /// `theta1=VALUE` or `theta2=VALUE` (poincare) [default: theta2=0].
    pub section: Option<String>,
    /// Rising or falling (poincare) [default: rising].
    pub direction: Option<DirectionArg>,
    /// The scenario: preset, file, model and start.
    pub scenario: ScenarioArgs,
    /// The integrator.
    pub solver: SolverArgs,
}

impl MapArgs {
    /// The request of these flags.
    pub fn request(&self) -> MapRequest {
        MapRequest {
            kind: self.kind,
            x: AxisRequest::Text(self.x.clone()),
            y: AxisRequest::Text(self.y.clone()),
            shard: self.shard.clone(),
            d0: self.d0,
            renorm: self.renorm,
            k: self.k,
            energy: self.energy,
            crossings: self.crossings,
            section: self.section.clone(),
            direction: self.direction,
            scenario: self.scenario.clone(),
            solver: self.solver.clone(),
        }
    }
}

/// A checked map request: the map, the rows to compute and the side file.
#[derive(Debug, Clone)]
pub struct MapPlan {
    /// What each grid point reports.
    pub kind: MapKind,
    /// The whole map.
    pub spec: MapSpec,
    /// The rows to compute (all of them, or a shard's).
    pub rows: Range<usize>,
    /// The shard, 0-based part and count ((0, 1) for the whole map).
    pub shard: (usize, usize),
    /// The shape of the rows' values: (rows, nx) and a point's dimensions.
    pub shape: Vec<usize>,
    /// The shape of the whole map.
    pub full_shape: Vec<usize>,
    /// The JSON side file but its `npy_sha256`.
    pub meta: Value,
    /// What to warn about the model (the rig's friction, not used; its
    /// unphysical parameters).
    pub warnings: Vec<String>,
}

/// Check a map request and lay the map out: the defaults, the
/// [`MapSpec`], the shard's rows and the side file, all before computing.
///
/// # Errors
/// A [`UsageError`] naming the flag for a bad request.
pub fn plan(args: &MapRequest) -> Result<MapPlan, UsageError> {
    let poincare = args.kind == MapKind::Poincare;
    if !poincare {
        for (set, flag) in [
            (args.energy.is_some(), "--energy"),
            (args.crossings.is_some(), "--crossings"),
            (args.section.is_some(), "--section"),
            (args.direction.is_some(), "--direction"),
        ] {
            if set {
                return usage(format!("{flag} applies to `dpend map poincare` only"));
            }
        }
    } else {
        let s = &args.scenario.state;
        if s.theta1.is_some()
            || s.theta2.is_some()
            || s.omega1.is_some()
            || s.omega2.is_some()
            || s.p1.is_some()
            || s.p2.is_some()
        {
            return usage(
                "`dpend map poincare` seeds every orbit from --x, --y and --energy: --theta1, --theta2, --omega1, --omega2, --p1, --p2 do not apply",
            );
        }
    }
    let method = map_method(&args.solver)?;
    let gali_k = args.k.unwrap_or(2);
    if args.k.is_some() && args.kind != MapKind::Gali {
        return usage("--k applies to `dpend map gali` only");
    }
    if args.kind == MapKind::Gali && !(2..=4).contains(&gali_k) {
        return usage(format!(
            "`k` = {gali_k}: GALI_k spans k = 2, 3 or 4 deviation vectors"
        ));
    }
    let indicator = args.kind.indicator(gali_k);
    if indicator.is_some() && !matches!(method, Method::Rk4 { .. }) {
        return usage(format!(
            "`dpend map {}` integrates the tangent flow with RK4 lanes only (--method rk4, --step H)",
            args.kind.name()
        ));
    }
    if poincare && !matches!(method, Method::Rk4 { .. }) {
        return usage(
            "`dpend map poincare` integrates with RK4 lanes only (--method rk4, --step H): the crossings are located on RK4's Hermite interpolant",
        );
    }
    let x = axis("x", &args.x, args.scenario.state.degrees)?;
    let y = axis("y", &args.y, args.scenario.state.degrees)?;
    if x.param == y.param {
        return usage(format!("--x and --y both vary {}", x.param.name()));
    }
    // The axes may set the angles: give the layers placeholders where none came.
    let mut state = args.scenario.state.clone();
    let sets = |p: Param| poincare || x.param == p || y.param == p;
    if sets(Param::Theta1) && state.theta1.is_none() {
        state.theta1 = Some(0.0);
    }
    if sets(Param::Theta2) && state.theta2.is_none() {
        state.theta2 = Some(0.0);
    }
    let lay = layered(&Sources {
        preset: &args.scenario.preset,
        config: &args.scenario.config,
        model: &args.scenario.model,
        state: &state,
        solver: &args.solver,
        params: &args.scenario.params,
        rig: &args.scenario.rig,
    })?;
    lay.require_free("map")?;
    let base = lay.pendulum()?;
    let warnings = lay.model_warnings(&base, Some("map"));
    let y0 = lay.initial_state(&base)?;
    let start = base.velocity_state(&y0);
    let t_end = lay.t_end(false, if poincare { 1000.0 } else { 10.0 })?;
    if let Method::Rk4 { dt } | Method::Gl4 { dt } = method {
        if t_end / dt > 1e9 {
            return usage("more than 1e9 steps: raise --step or lower --t-end");
        }
    }
    if !(args.d0 > 0.0 && args.d0 < 1.0) || args.renorm == 0 {
        return usage("--d0 must be in (0, 1) and --renorm >= 1");
    }
    let quantity = match args.kind {
        MapKind::Flip => Quantity::FlipTime,
        MapKind::Ftle => Quantity::Ftle {
            d0: args.d0,
            renorm_steps: args.renorm,
        },
        MapKind::EnergyError => Quantity::EnergyError,
        MapKind::Final => Quantity::FinalState,
        MapKind::Work => Quantity::Work,
        MapKind::Poincare => poincare_quantity(args, &base, &x, &y)?,
        MapKind::Megno | MapKind::Fli | MapKind::Sali | MapKind::Gali => Quantity::Indicator {
            which: args
                .kind
                .indicator(gali_k)
                .unwrap_or(dpend_ensemble::Indicator::Megno),
            renorm_steps: args.renorm,
        },
    };
    let spec = MapSpec {
        x,
        y,
        base,
        start,
        quantity,
        options: Options { method, t_end },
    };
    spec.validate().map_err(|e| UsageError(e.to_string()))?;
    let (k, n) = match &args.shard {
        Some(s) => shard(s, y.n)?,
        None => (0, 1),
    };
    let rows = shard_rows(y.n, k, n);
    let width = quantity.width();
    // The trailing dimensions of one grid point's values.
    let point_shape: Vec<usize> = match quantity {
        Quantity::Poincare { crossings, .. } => vec![crossings, 2],
        _ if width > 1 => vec![width],
        _ => vec![],
    };
    let mut shape = vec![rows.len(), x.n];
    shape.extend(&point_shape);
    let mut full_shape = vec![y.n, x.n];
    full_shape.extend(&point_shape);
    if poincare && y.n.saturating_mul(x.n) <= 10_000_000 {
        // A map of NaN only is a mistake: say so before writing anything.
        let mut reachable = 0usize;
        for r in 0..y.n {
            for c in 0..x.n {
                let m = spec.member(r, c).map_err(|e| UsageError(e.to_string()))?;
                reachable += usize::from(m.y0[0].is_finite());
            }
        }
        if reachable == 0 {
            return usage(format!(
                "no seed of the grid can have `energy` = {} J on the section: raise --energy or move --x/--y into the allowed region",
                args.energy.unwrap_or(f64::NAN)
            ));
        }
    }
    let mut meta = json!({
        "format": "dpend-map/1",
        "kind": args.kind.name(),
        "unit": match args.kind { MapKind::Flip => "s", MapKind::Ftle => "1/s", MapKind::EnergyError => "1", MapKind::Final => "rad, rad, kg m^2/s, kg m^2/s", MapKind::Work => "accepted steps, rejected attempts, evaluations", MapKind::Poincare => "", MapKind::Megno | MapKind::Sali | MapKind::Gali => "1", MapKind::Fli => "1 (natural logarithm)" },
        "shape": shape,
        "full_shape": full_shape,
        "rows": [rows.start, rows.end],
        "shard": if args.shard.is_some() { json!([k + 1, n]) } else { Value::Null },
        "x": axis_json(&x),
        "y": axis_json(&y),
        "layout": if poincare { "value[row][col][n][i]: row = y index, col = x index, n = crossing (time order), i = 0 for the x coordinate, 1 for the y coordinate; NaN after the orbit's last crossing before t_end and for seeds that cannot have the energy" } else { "value[row][col]: row = y index, col = x index; x varies fastest" },
        "pendulum": pendulum_json(&base, lay.rig()),
        "start": {"theta1": start[0], "theta2": start[1], "omega1": start[2], "omega2": start[3]},
        "method": method.name(),
        "step": match method { Method::Rk4 { dt } | Method::Gl4 { dt } => json!(dt), Method::Dopri5 { .. } => Value::Null },
        "rtol": match method { Method::Dopri5 { rtol, .. } => json!(rtol), _ => Value::Null },
        "atol": match method { Method::Dopri5 { atol, .. } => json!(atol), _ => Value::Null },
        "t_end": t_end,
        "ftle": if args.kind == MapKind::Ftle { json!({"d0": args.d0, "renorm_steps": args.renorm, "renorm_counts": if matches!(method, Method::Dopri5 { .. }) { "accepted steps of each pendulum" } else { "steps" }}) } else { Value::Null },
        "flip": if matches!(method, Method::Dopri5 { .. }) {
            "time until |theta1| or |theta2| first exceeds pi (root of the step's dense output), t_end if never"
        } else {
            "time until |theta1| or |theta2| first exceeds pi (linear interpolation within the step), t_end if never"
        },
    });
    if let Quantity::Poincare {
        crossings,
        section,
        energy,
    } = quantity
    {
        meta["energy"] = json!(energy);
        meta["energy_unit"] = json!("J");
        meta["crossings"] = json!(crossings);
        meta["section"] = json!({
            "coord": section.coord.name(), "value": section.value, "modulo_2pi": section.modulo_2pi,
            "direction": format!("{:?}", section.direction).to_lowercase(),
        });
        meta["projection"] = json!({"x": section.projection[0].name(), "y": section.projection[1].name(), "wrapped": section.wrap_projection});
        meta["unit"] = json!(format!("{}, {}", axis_unit(&x), axis_unit(&y)));
        meta["start"] = json!(format!(
            "energy_seed: the seed's {} on the section, its {} from the energy",
            section.projection.map(|c| c.name()).join(" and "),
            match section.coord {
                Coord::Theta1 => "omega1",
                _ => "omega2",
            }
        ));
        meta["crossing"] = json!("band change of the section angle modulo 2 pi over an RK4 step, located on the step's cubic Hermite interpolant (Newton): O(step^4), as RK4");
        if let Some(o) = meta.as_object_mut() {
            o.remove("flip");
            o.remove("ftle");
        }
    }
    if let Some(which) = indicator {
        meta["indicator"] = indicator_json(which, args.renorm);
        if let Some(o) = meta.as_object_mut() {
            o.remove("flip");
            o.remove("ftle");
        }
    }
    if let Some(v) = rig_not_used(lay.rig()) {
        meta["rig_not_used"] = v;
    }
    Ok(MapPlan {
        kind: args.kind,
        spec,
        rows,
        shard: (k, n),
        shape,
        full_shape,
        meta,
        warnings,
    })
}

impl MapPlan {
    /// The members' steps each (estimated for dopri5 from a pilot) and the
    /// rate the time estimate assumes, pendulum-steps per second per thread.
    ///
    /// # Errors
    /// A [`UsageError`] for members that would need more than
    /// [`crate::budget::MAX_STEPS_PER_MEMBER`] steps.
    pub fn work(&self) -> Result<(f64, f64), UsageError> {
        let t_end = self.spec.options.t_end;
        let (steps, rate) = match self.spec.options.method {
            Method::Rk4 { dt } => match self.spec.quantity {
                // The tangent lanes: about (1 + vectors) right-hand sides' work a step.
                Quantity::Indicator { which, .. } => {
                    (t_end / dt, RK4_RATE / (1 + which.vectors()) as f64)
                }
                _ => (t_end / dt, RK4_RATE),
            },
            Method::Gl4 { dt } => (t_end / dt, GL4_RATE),
            Method::Dopri5 { rtol, atol } => {
                (pilot_steps(&self.spec, rtol, atol, t_end)?, DOPRI5_RATE)
            }
        };
        crate::budget::steps_in_range(
            steps,
            "estimated from the grid's corners, edges and centre",
        )?;
        Ok((steps, rate))
    }

    /// Rows per band: a few tiles per thread each, and at most 256 MiB, so
    /// that memory stays bounded by the band whatever the map's size.
    pub fn band_rows(&self, threads: usize) -> usize {
        (4 * TILE * threads)
            .div_ceil(self.spec.x.n)
            .min((256 << 20) / (8 * self.spec.row_len()).max(1))
            .max(1)
    }

    /// The number of values of the rows: `rows.len() * spec.row_len()`.
    pub fn len(&self) -> usize {
        self.rows.len() * self.spec.row_len()
    }

    /// No values (never: a plan has at least one row and column).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// `dpend map`.
///
/// # Errors
/// A [`UsageError`] for bad flags; I/O errors.
pub fn map(args: &MapArgs) -> anyhow::Result<()> {
    crate::npy::check_file_name("output", &args.output)?;
    let plan = plan(&args.request())?;
    if !args.quiet {
        for w in &plan.warnings {
            note!("warning: {w}");
        }
    }
    let MapPlan {
        spec, rows, shape, ..
    } = &plan;
    let (rows, x, y) = (rows.clone(), spec.x, spec.y);
    let (t_end, quantity) = (spec.options.t_end, spec.quantity);
    let poincare = args.kind == MapKind::Poincare;
    let width = quantity.width();
    // The job's size before it starts: refuse what cannot finish, announce
    // what is merely large.
    let cells = rows.len() as f64 * x.n as f64;
    let out_bytes = shape.iter().map(|&d| d as f64).product::<f64>() * 8.0 + 256.0;
    crate::budget::fits_on_disk(&args.output, out_bytes, "output")?;
    let (steps, rate) = plan.work()?;
    let threads = rayon::current_num_threads() as f64;
    crate::budget::announce(
        &format!("a {} x {} map", x.n, rows.len()),
        out_bytes,
        Some(cells * steps / (rate * threads)),
        args.quiet,
    );
    if let Some(png) = &args.png {
        if width > 1 && !poincare {
            return usage("--png draws one value per cell: not for `dpend map final` or `work`")
                .map_err(Into::into);
        }
        dpend_plot::ImageFormat::from_path(png).map_err(|e| UsageError(e.to_string()))?;
    }
    // The NPY, its side file and the picture are staged beside their paths
    // (so every path is checked before computing) and renamed into place
    // together at the end: a failed or interrupted run writes none of them
    // (and leaves an older map of the same name intact).
    let stage = |flag: &str, path: &Path| {
        Staged::new(path).map_err(|e| UsageError(format!("`{flag}` = {}: {e:#}", path.display())))
    };
    let npy = stage("output", &args.output)?;
    let side = stage("output", &side_file(&args.output))?;
    let png_out = match &args.png {
        Some(p) => Some(stage("png", p)?),
        None => None,
    };
    let mut out = crate::npy::Writer::new(BufWriter::new(npy.file()), shape)?;
    // Bands of rows, a few tiles per thread each: memory stays bounded by
    // the band, whatever the map's size.
    let per_band = plan.band_rows(rayon::current_num_threads());
    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(rows.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "map [{bar:40}] {pos}/{len} rows, {elapsed} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut buf = Vec::new();
    let mut r = rows.start;
    let started = std::time::Instant::now();
    while r < rows.end {
        let e = (r + per_band).min(rows.end);
        buf.clear();
        buf.resize((e - r) * spec.row_len(), 0.0);
        spec.compute_rows(r..e, &mut buf);
        let bytes: Vec<u8> = buf.iter().flat_map(|v| v.to_le_bytes()).collect();
        out.write_all(&bytes)?;
        bar.set_position((e - rows.start) as u64);
        r = e;
    }
    let digest = out.finish()?;
    bar.finish_and_clear();
    let mut meta = plan.meta.clone();
    meta["npy_sha256"] = json!(digest);
    side.file()
        .write_all((serde_json::to_string_pretty(&meta)? + "\n").as_bytes())?;
    let mut files = vec![npy, side];
    if let (
        Some(png),
        Quantity::Poincare {
            crossings,
            section,
            energy,
        },
    ) = (&args.png, quantity)
    {
        let values = read_values(files[0].tmp_path())?;
        let mut points = Vec::new();
        for (i, orbit) in values.chunks_exact(2 * crossings).enumerate() {
            let id = rows.start * x.n + i;
            for p in orbit.chunks_exact(2) {
                if p[0].is_finite() && p[1].is_finite() {
                    points.push((id, [p[0], p[1]]));
                }
            }
        }
        let orbits = values
            .chunks_exact(2 * crossings)
            .filter(|o| o[0].is_finite())
            .count();
        if points.is_empty() {
            return usage(format!(
                "--png: no orbit crossed the section before `t_end` = {t_end} s, nothing to draw (raise --t-end; nothing is written)"
            ))
            .map_err(Into::into);
        }
        let fig =
            dpend_plot::PoincarePlot {
                points,
                x_label: coord_label(section.projection[0]).into(),
                y_label: coord_label(section.projection[1]).into(),
                title: format!(
                "dpend map poincare: E = {energy} J, {} = {}, {}; {orbits} orbits × {crossings}",
                match section.coord { Coord::Theta1 => "θ1", _ => "θ2" },
                section.value,
                match (section.coord, section.direction) {
                    (Coord::Theta1, Direction::Falling) => "ω1 < 0",
                    (Coord::Theta1, _) => "ω1 > 0",
                    (_, Direction::Falling) => "ω2 < 0",
                    _ => "ω2 > 0",
                },
            ),
                fixed_points: Vec::new(),
            };
        let bytes = picture(&fig, png)?;
        if let Some(f) = png_out {
            f.file().write_all(&bytes)?;
            files.push(f);
        }
    } else if let Some(png) = &args.png {
        let values = read_values(files[0].tmp_path())?;
        let ry = |i: usize| {
            y.from
                + (y.to - y.from)
                    * if y.n > 1 {
                        i as f64 / (y.n - 1) as f64
                    } else {
                        0.0
                    }
        };
        let unit = match args.kind {
            MapKind::Flip => "flip time (s)",
            MapKind::Ftle => "finite-time Lyapunov exponent (1/s)",
            MapKind::Megno => "mean MEGNO ⟨Y⟩ (2: regular)",
            MapKind::Fli => "fast Lyapunov indicator ln |v|",
            MapKind::Sali => "SALI (log scale)",
            MapKind::Gali => "GALI_k (log scale)",
            _ => "relative energy error",
        };
        // MEGNO: a linear scale clipped to [0, MEGNO_TOP] (regular orbits
        // near 2, chaotic ones far above: without the clip a few cells of
        // ⟨Y⟩ ≈ 400 would make the whole regular range one colour).
        let clipped = args.kind == MapKind::Megno && values.iter().any(|v| *v > MEGNO_TOP);
        let values = if args.kind == MapKind::Megno {
            values
                .into_iter()
                .map(|v| v.clamp(0.0, MEGNO_TOP))
                .collect()
        } else {
            values
        };
        let title_kind = match (args.kind, spec.quantity) {
            (
                MapKind::Gali,
                Quantity::Indicator {
                    which: dpend_ensemble::Indicator::Gali(k),
                    ..
                },
            ) => format!("gali (k = {k})"),
            _ => args.kind.name().to_string(),
        };
        // Axis labels as the plots write them: θ1 (rad), g (m/s²).
        let label = |a: &Axis| {
            let name = match a.param {
                Param::Theta1 => "θ1",
                Param::Theta2 => "θ2",
                Param::Omega1 => "ω1",
                Param::Omega2 => "ω2",
                p => p.name(),
            };
            format!("{name} ({})", axis_unit(a).replace("^2", "²"))
        };
        let fig = dpend_plot::Heatmap {
            cols: x.n,
            rows: rows.len(),
            values,
            x: (label(&x), x.from, x.to),
            y: (label(&y), ry(rows.start), ry(rows.end - 1)),
            quantity: unit.to_string(),
            // Energy errors span many decades: Auto draws them on a log scale.
            scale: match args.kind {
                MapKind::Sali | MapKind::Gali => dpend_plot::ColorScale::Log,
                MapKind::Megno => dpend_plot::ColorScale::Linear,
                _ => dpend_plot::ColorScale::Auto,
            },
            // A flip map holds t_end where no arm flipped.
            top_label: match args.kind {
                MapKind::Flip => Some(format!("no flip within T = {t_end} s")),
                MapKind::Megno if clipped => Some(format!("⟨Y⟩ ≥ {MEGNO_TOP}: chaotic")),
                _ => None,
            },
            title: format!(
                "dpend map {title_kind}: {} × {}, t_end = {t_end} s",
                x.n,
                rows.len()
            ),
        };
        let bytes = picture(&fig, png)?;
        if let Some(f) = png_out {
            f.file().write_all(&bytes)?;
            files.push(f);
        }
    }
    commit_all(files)?;
    if !args.quiet {
        note!(
            "map {}: {} x {} rows {}..{} in {:.2} s ({} lanes) -> {}",
            args.kind.name(),
            x.n,
            y.n,
            rows.start,
            rows.end,
            started.elapsed().as_secs_f64(),
            dpend_ensemble::simd::name(),
            args.output.display()
        );
    }
    Ok(())
}

/// The top of the MEGNO picture's colour scale (values above it take the
/// top colour, labelled chaotic).
const MEGNO_TOP: f64 = 8.0;

/// The values of the NPY file just written at `path` (read back for the
/// picture: computing stayed bounded by the band).
fn read_values(path: &Path) -> anyhow::Result<Vec<f64>> {
    let bytes = std::fs::read(path)?;
    let (_, data) = crate::npy::parse(&bytes)?;
    Ok(crate::npy::values(data))
}

/// A figure as the bytes of `path`'s format (PNG or SVG).
fn picture(fig: &impl dpend_plot::Figure, path: &Path) -> anyhow::Result<Vec<u8>> {
    let theme = dpend_plot::Theme::default();
    let size = dpend_plot::Figure::default_size(fig);
    let bytes = match dpend_plot::ImageFormat::from_path(path)? {
        dpend_plot::ImageFormat::Png => dpend_plot::render_png(fig, size, &theme)?,
        dpend_plot::ImageFormat::Svg => dpend_plot::render_svg(fig, size, &theme)?.into_bytes(),
    };
    Ok(bytes)
}

/// Pendulum-steps per second per thread, for the time estimate: a low
/// guess from docs/ensembles.md (RK4 lanes 15-65 M/s, GL4 2-6 M/s, Dopri5
/// lanes 5-18 M/s on the machines measured), so the estimate errs long.
const RK4_RATE: f64 = 15e6;
const GL4_RATE: f64 = 1.5e6;
const DOPRI5_RATE: f64 = 5e6;

/// Steps per member of an adaptive map, from a pilot: the members at the
/// grid's corners, edge midpoints and centre integrated over the first
/// second (bit for bit what the lanes do), scaled to `t_end`; the largest.
fn pilot_steps(spec: &MapSpec, rtol: f64, atol: f64, t_end: f64) -> Result<f64, UsageError> {
    use dpend::ode::{Dopri5, Dopri5Options, Stepper};
    const PILOT_STEPS: u64 = 20_000;
    let span = t_end.min(1.0);
    let (nr, nc) = (spec.y.n, spec.x.n);
    let mut worst: f64 = 0.0;
    for r in [0, nr / 2, nr.saturating_sub(1)] {
        for c in [0, nc / 2, nc.saturating_sub(1)] {
            let Ok(m) = spec.member(r, c) else { continue };
            if !m.y0.iter().all(|v| v.is_finite()) {
                continue;
            }
            let Ok(opts) = Dopri5Options::with_tol(rtol, atol) else {
                return Ok(f64::NAN);
            };
            let Ok(mut s) = Dopri5::new(m.pendulum, 0.0, m.y0, span, opts) else {
                continue;
            };
            let mut n = 0u64;
            while s.t() < span && n < PILOT_STEPS {
                if s.step().is_err() {
                    break;
                }
                n += 1;
            }
            let covered = s.t().max(1e-300);
            worst = worst.max(n as f64 * t_end / covered);
        }
    }
    Ok(worst)
}
