//! The raw command line (parsed by clap, checked later in `config`).

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Simulate and analyse the double pendulum.
#[derive(Debug, Parser)]
#[command(name = "dpend", version, about, long_about = None, help_expected = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the named scenarios (`--preset NAME`).
    Presets,
    /// Integrate one pendulum and write its trajectory (CSV or JSON).
    ///
    /// Values are layered: flags override the scenario file (--config), which
    /// overrides the preset (--preset or the file's `preset = "..."`).
    #[command(allow_negative_numbers = true)]
    Simulate(SimulateArgs),
    /// Poincaré section of one orbit, or a fixed-energy map of many orbits (--energy).
    ///
    /// One orbit: the crossings of the section by the scenario's orbit. A map
    /// (--energy E): orbits of energy E seeded on the section over a grid of
    /// the other angle and its angular velocity (--seed-angle, --seed-omega),
    /// integrated in parallel. Output rows: orbit id, crossing time, the state,
    /// its energy, and the projected point (x, y).
    #[command(allow_negative_numbers = true)]
    Poincare(PoincareArgs),
    /// Lyapunov exponents: the largest (Benettin), the paper's separation fit (§5.4), or the spectrum.
    ///
    /// Output rows: the convergence history (benettin: t, lambda1; spectrum:
    /// t, lambda1..lambda4) or the separation series (separation: t, ln_d,
    /// the paper's Figure 4); the estimate with its uncertainty is in the
    /// JSON summary and on stderr.
    #[command(allow_negative_numbers = true)]
    Lyapunov(LyapunovArgs),
    /// Periodic, quasi-periodic or chaotic? The verdict and the evidence (Lyapunov exponent, Poincaré section, spectrum).
    #[command(allow_negative_numbers = true)]
    Classify(ClassifyArgs),
    /// State-space model (A, B, C, D) about an equilibrium: modes, stability, controllability.
    #[command(allow_negative_numbers = true)]
    Linearize(crate::linearize::LinearizeArgs),
    /// Error of the linear model: nonlinear vs exact linear motion from small deflections (CSV/JSON).
    #[command(allow_negative_numbers = true)]
    Linerr(crate::linearize::LinerrArgs),
    /// Draw a picture (PNG or SVG by the extension of --output): trace, timeseries, phase, poincare, lyapunov, spectrum, linerr.
    #[command(allow_negative_numbers = true)]
    Plot(crate::plot::PlotArgs),
    /// Animate the pendulum (or an ensemble of close starts) to GIF, or MP4/WebM with ffmpeg.
    #[command(allow_negative_numbers = true)]
    Animate(crate::plot::AnimateArgs),
    /// A map over a grid of starts or parameters (flip time, FTLE, energy error, final state), or a fixed-energy Poincaré map (the first K section crossings of seeds on the section), to NPY + JSON.
    #[command(allow_negative_numbers = true)]
    Map(crate::map::MapArgs),
    /// Join `dpend map --shard K/N` parts into the map a single run gives, bit for bit.
    Merge(crate::merge::MergeArgs),
    /// The live browser view: a local web server (127.0.0.1:8080 by default) showing the pendulum computed by dpend.
    Serve(crate::serve::ServeArgs),
}

/// `dpend classify`.
#[derive(Debug, Args)]
pub struct ClassifyArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Length of the orbit (and the Lyapunov averaging time), s, >= 20 [default 500].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Integrator [default dop853].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Relative tolerance [default 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance [default 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Print the evidence as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The Lyapunov estimators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LyapunovMethod {
    /// Largest exponent by two-trajectory renormalisation (Benettin et al. 1980).
    Benettin,
    /// The paper's method: slope of ln(separation) of two close trajectories, fitted over the growth region.
    Separation,
    /// All four exponents from the variational equations with QR re-orthonormalisation.
    Spectrum,
}

/// The adaptive integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Dormand–Prince 5(4).
    Dopri5,
    /// DOP853, order 8.
    Dop853,
}

/// `dpend lyapunov`.
#[derive(Debug, Args)]
pub struct LyapunovArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Estimator [default benettin].
    #[arg(long, value_enum, default_value_t = LyapunovMethod::Benettin)]
    pub method: LyapunovMethod,
    /// Integrator [default dop853].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Relative tolerance, in (0, 1) [default 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, >= 0 [default 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Averaging time after the transient (benettin, spectrum) or integrated time (separation), s [default 1000; separation 30].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Time discarded before averaging, s, >= 0 (benettin, spectrum) [default 10].
    #[arg(long)]
    pub transient: Option<f64>,
    /// Renormalisation interval, s, > 0 (benettin, spectrum) [default 1].
    #[arg(long)]
    pub tau: Option<f64>,
    /// Initial separation, > 0 (benettin, separation) [default 1e-8].
    #[arg(long)]
    pub d0: Option<f64>,
    /// Blocks for the uncertainty (standard error over blocks), >= 2 (benettin, spectrum) [default 10].
    #[arg(long)]
    pub segments: Option<usize>,
    /// Spacing of the separation series, s, > 0 (separation) [default 0.01].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Fit range FROM:TO in s (separation) [default: the detected growth region].
    #[arg(long, value_name = "FROM:TO")]
    pub fit: Option<String>,
    /// Output format [default csv].
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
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

/// `dpend poincare`.
#[derive(Debug, Args)]
pub struct PoincareArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub solver: SolverArgs,
    /// The section, COORD=VALUE with COORD one of theta1, theta2, omega1, omega2, p1, p2 (angles in rad, or degrees with --degrees) [default theta2=0].
    #[arg(long, value_name = "COORD=VALUE")]
    pub section: Option<String>,
    /// Which crossings count [default rising].
    #[arg(long, value_enum, default_value_t = DirectionArg::Rising)]
    pub direction: DirectionArg,
    /// For an angle section, count only crossings of the value itself, not of value + 2πk.
    #[arg(long)]
    pub no_modulo: bool,
    /// The two coordinates each crossing is projected on [default theta1,omega1].
    #[arg(long, value_name = "A,B")]
    pub project: Option<String>,
    /// Do not wrap projected angles into (−π, π].
    #[arg(long)]
    pub no_wrap: bool,
    /// Stop each orbit after this many crossings, >= 1 [default: none for one orbit, 500 for a map].
    #[arg(long)]
    pub max_crossings: Option<usize>,
    /// Fixed-energy map: the energy of every orbit, J.
    #[arg(long)]
    pub energy: Option<f64>,
    /// Map seeds: the other angle over FROM:TO:N, rad (degrees with --degrees) [default -3:3:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_angle: Option<String>,
    /// Map seeds: its angular velocity over FROM:TO:N, rad/s (deg/s with --degrees) [default -6:6:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_omega: Option<String>,
    /// Output format [default csv].
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Where a command's scenario comes from, in layers: a preset, then a
/// scenario file, then the model and start flags (see `config::layered`).
#[derive(Debug, Args, Default, Clone)]
pub struct ScenarioArgs {
    /// Start from a named scenario (see `dpend presets`).
    #[arg(long)]
    pub preset: Option<String>,
    /// Scenario file (TOML; see examples/scenario.toml): model, start and solver settings, under the flags.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub model: ModelArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub state: StateArgs,
}

impl ScenarioArgs {
    /// The layers for `config::layered`, with `solver` as the command's solver flags.
    pub fn sources<'a>(&'a self, solver: &'a SolverArgs) -> crate::config::Sources<'a> {
        crate::config::Sources {
            preset: &self.preset,
            config: &self.config,
            model: &self.model,
            state: &self.state,
            solver,
        }
    }
}

/// The model's parameters.
#[derive(Debug, Args, Default, Clone)]
pub struct ModelArgs {
    /// Model: point masses on massless rods, uniform rods, or general rigid links (then also --c1 --c2 --i1 --i2).
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Mass of link 1 (or bob 1), kg, > 0 [default 1].
    #[arg(long)]
    pub m1: Option<f64>,
    /// Mass of link 2 (or bob 2), kg, > 0 [default 1].
    #[arg(long)]
    pub m2: Option<f64>,
    /// Length of link 1 (pivot to elbow), m, > 0 [default 1].
    #[arg(long)]
    pub l1: Option<f64>,
    /// Length of link 2 (elbow to tip), m, > 0 [default 1].
    #[arg(long)]
    pub l2: Option<f64>,
    /// Gravity, m/s², >= 0 [default 9.81].
    #[arg(long)]
    pub g: Option<f64>,
    /// Rigid links: centre of mass of link 1, distance from the pivot, m [default l1].
    #[arg(long)]
    pub c1: Option<f64>,
    /// Rigid links: centre of mass of link 2, distance from the elbow, m [default l2].
    #[arg(long)]
    pub c2: Option<f64>,
    /// Rigid links: inertia of link 1 about its centre of mass, kg m², >= 0 [default 0].
    #[arg(long)]
    pub i1: Option<f64>,
    /// Rigid links: inertia of link 2 about its centre of mass, kg m², >= 0 [default 0].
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
    /// Initial angular velocity of link 1, rad/s (deg/s with --degrees) [default 0].
    #[arg(long, conflicts_with_all = ["p1", "p2"])]
    pub omega1: Option<f64>,
    /// Initial angular velocity of link 2, rad/s (deg/s with --degrees) [default 0].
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
    /// End time, s, > 0 [simulate: the preset's, else 10; poincare: 1000 for one orbit, 10000 for a map].
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Spacing of the output samples, s, > 0 (taken from dense output; does not shorten steps) [preset's, else 0.01].
    #[arg(long)]
    pub dt: Option<f64>,
    /// Integrator [simulate: dopri5; poincare: dop853; map: rk4 (map takes rk4, gauss4, dopri5)].
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Relative tolerance (dopri5, dop853), in [0, 1) [simulate: 1e-10; poincare: 1e-11; map: 1e-9].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (dopri5, dop853), >= 0 [simulate: 1e-10; poincare: 1e-11; map: 1e-9].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Fixed step size (rk4, gauss4, gauss6), s, > 0 [default 1e-3 for rk4, 1e-2 for gauss4/gauss6; map: 1e-2].
    #[arg(long)]
    pub step: Option<f64>,
    /// Largest step size (dopri5, dop853), s, > 0 [default: none].
    #[arg(long)]
    pub h_max: Option<f64>,
    /// Most step attempts before giving up, >= 1 [default 1e8].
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
    pub friction: crate::friction::FrictionArgs,
    /// Output format [default csv].
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}
