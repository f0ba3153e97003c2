//! The flag groups that several commands share: where a scenario comes from
//! (preset, file, model and start flags), the integrator, friction and
//! drives, the output format. Each command's own flags live in its module.

use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// The adaptive integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Dormand–Prince 5(4).
    Dopri5,
    /// DOP853, order 8.
    Dop853,
}

/// The crossing directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DirectionArg {
    /// The section's coordinate increases (for θ2: ω2 > 0).
    Rising,
    /// It decreases.
    Falling,
    /// Either.
    Both,
}

/// Where a command's scenario comes from, in layers: a preset, then a
/// scenario file, then the model and start flags (see `scenario::layered`).
#[derive(Debug, Args, Default, Clone)]
pub struct ScenarioArgs {
    /// Start from a named scenario (see `dpend presets`).
    #[arg(long)]
    pub preset: Option<String>,
    /// Scenario file (TOML; see examples/scenario.toml): model, start and solver settings, under the flags.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// A lab rig's parameter file (YAML: m1 m2 l1 l2 r1 r2 I1 I2 Ir gr b1 b2 cf1 cf2 tl1 tl2 g): the model (inertias about the joints, motor rotors), its friction b, cf·atan(100 v) and torque limits; not with the model flags. Overrides the scenario file's [rig].
    #[arg(long, value_name = "FILE.yml")]
    pub params: Option<PathBuf>,
    /// A rig's parameters given as a value (the Python package): as `--params` would give them.
    #[arg(skip)]
    pub rig: Option<dpend::models::RigParams>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub model: ModelArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub state: StateArgs,
}

/// The model's parameters.
#[derive(Debug, Args, Default, Clone)]
pub struct ModelArgs {
    /// Model: point masses on massless rods, uniform rods, or general rigid links (then also --c1 --c2 --i1 --i2).
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Mass of link 1 (or bob 1), kg, > 0 [default: 1].
    #[arg(long)]
    pub m1: Option<f64>,
    /// Mass of link 2 (or bob 2), kg, > 0 [default: 1].
    #[arg(long)]
    pub m2: Option<f64>,
    /// Length of link 1 (pivot to elbow), m, > 0 [default: 1].
    #[arg(long)]
    pub l1: Option<f64>,
    /// Length of link 2 (elbow to tip), m, > 0 [default: 1].
    #[arg(long)]
    pub l2: Option<f64>,
    /// Gravity, m/s², >= 0 [default: 9.81].
    #[arg(long)]
    pub g: Option<f64>,
    /// Rigid links: centre of mass of link 1, distance from the pivot, m [default: l1].
    #[arg(long)]
    pub c1: Option<f64>,
    /// Rigid links: centre of mass of link 2, distance from the elbow, m [default: l2].
    #[arg(long)]
    pub c2: Option<f64>,
    /// Rigid links: inertia of link 1 about its centre of mass, kg m², >= 0 [default: 0].
    #[arg(long)]
    pub i1: Option<f64>,
    /// Rigid links: inertia of link 2 about its centre of mass, kg m², >= 0 [default: 0].
    #[arg(long)]
    pub i2: Option<f64>,
}

/// The model kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelArg {
    /// Point masses on massless rods (the paper's eq. 21–34).
    PointMass,
    /// Uniform rods (the paper's compound pendulum, eq. 1–17).
    Rods,
    /// General rigid links (mass, length, centre of mass, inertia).
    Rigid,
}

/// The initial state.
#[derive(Debug, Args, Default, Clone)]
pub struct StateArgs {
    /// Initial angle of link 1 from the downward vertical, rad (degrees with --degrees).
    #[arg(long)]
    pub theta1: Option<f64>,
    /// Initial angle of link 2 from the downward vertical, rad (degrees with --degrees).
    #[arg(long)]
    pub theta2: Option<f64>,
    /// Initial angular velocity of link 1, rad/s (deg/s with --degrees) [default: 0].
    #[arg(long, conflicts_with_all = ["p1", "p2"])]
    pub omega1: Option<f64>,
    /// Initial angular velocity of link 2, rad/s (deg/s with --degrees) [default: 0].
    #[arg(long, conflicts_with_all = ["p1", "p2"])]
    pub omega2: Option<f64>,
    /// Initial canonical momentum of link 1, kg m²/s (not affected by --degrees).
    #[arg(long)]
    pub p1: Option<f64>,
    /// Initial canonical momentum of link 2, kg m²/s (not affected by --degrees).
    #[arg(long)]
    pub p2: Option<f64>,
    /// Read --theta1/--theta2 in degrees and --omega1/--omega2 in degrees per second.
    #[arg(long)]
    pub degrees: bool,
}

/// The integrator.
#[derive(Debug, Args, Default, Clone)]
pub struct SolverArgs {
    /// End time of the integration, s, > 0.
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Spacing of the output samples, s, > 0 (from the dense output; it never shortens the steps).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Integrator.
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Relative tolerance of the adaptive methods (dopri5, dop853), in [0, 1).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive methods (dopri5, dop853), >= 0.
    #[arg(long)]
    pub atol: Option<f64>,
    /// Fixed step of rk4, gauss4 and gauss6, s, > 0.
    #[arg(long)]
    pub step: Option<f64>,
    /// Largest step of the adaptive methods, s, > 0 [default: none].
    #[arg(long)]
    pub h_max: Option<f64>,
    /// Most step attempts before giving up, >= 1 [default: 1e8].
    #[arg(long)]
    pub max_steps: Option<u64>,
}

/// The integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MethodArg {
    /// Dormand–Prince 5(4), adaptive, with dense output (MATLAB's ode45).
    Dopri5,
    /// DOP853: Dormand–Prince order 8 with 7th-order dense output, for tight tolerances.
    Dop853,
    /// Classical Runge–Kutta, 4th order, fixed step (--step).
    Rk4,
    /// Gauss–Legendre, 2 stages, order 4: implicit, symplectic, fixed step (--step); energy error stays bounded. Also `gl4`.
    #[value(alias = "gl4")]
    #[serde(alias = "gl4")]
    Gauss4,
    /// Gauss–Legendre, 3 stages, order 6: implicit, symplectic, fixed step (--step).
    Gauss6,
}

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// Comma-separated values with a header row.
    #[default]
    Csv,
    /// One JSON document with metadata, columns and rows.
    Json,
}

/// Joint friction and drives (`dpend simulate`, `dpend plot stiction`).
#[derive(Debug, Clone, Default, Args)]
pub struct FrictionArgs {
    /// Shoulder friction DAMPING,KINETIC,BREAKAWAY (N m s/rad, N m, N m; breakaway >= kinetic).
    #[arg(long, value_name = "B,TK,TS")]
    pub shoulder_friction: Option<String>,
    /// Elbow friction DAMPING,KINETIC,BREAKAWAY (as --shoulder-friction).
    #[arg(long, value_name = "B,TK,TS")]
    pub elbow_friction: Option<String>,
    /// Use the smooth friction law -kinetic*tanh(v/WIDTH) (rad/s) instead of exact stick-slip.
    #[arg(long, value_name = "WIDTH", conflicts_with = "atan_friction")]
    pub smooth_friction: Option<f64>,
    /// Use the lab rig's friction law -kinetic*atan(K v) (K in s/rad, > 0; a rig's --params use it with K = 100) instead of exact stick-slip.
    #[arg(long, value_name = "K")]
    pub atan_friction: Option<f64>,
    /// Torque limits, N m: one value for both joints or T1,T2 (> 0, inf for none); each joint's torque is clipped to ±T [default: the rig's tl1,tl2 with --params, else none].
    #[arg(long, value_name = "T|T1,T2", allow_hyphen_values = true)]
    pub torque_limit: Option<String>,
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

/// The fixed-energy Poincaré map's defaults, shared by `dpend poincare
/// --energy` and `dpend plot poincare --energy`: seeds of the other angle.
pub const MAP_SEED_ANGLE: &str = "-3:3:11";
/// … seeds of its angular velocity.
pub const MAP_SEED_OMEGA: &str = "-6:6:11";
/// … crossings per orbit.
pub const MAP_MAX_CROSSINGS: usize = 500;
/// … end time of each orbit, s.
pub const MAP_T_END: f64 = 10_000.0;
