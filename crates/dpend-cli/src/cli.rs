//! The command line's top level: the subcommands, each owned by its module
//! (its flags and its run); the shared flag groups are in `args`.

use clap::{Parser, Subcommand};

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
    #[command(mut_arg("t_end", |a| a.help("End time of the integration, s, > 0 [default: the preset's, else 10].")))]
    #[command(mut_arg("dt", |a| a.help("Spacing of the output rows, s, > 0 (from the dense output; it never shortens the steps) [default: the preset's, else 0.01].")))]
    #[command(mut_arg("method", |a| a.help("Integrator [default: dopri5].")))]
    #[command(mut_arg("rtol", |a| a.help("Relative tolerance of dopri5 and dop853, in [0, 1) [default: 1e-10].")))]
    #[command(mut_arg("atol", |a| a.help("Absolute tolerance of dopri5 and dop853, >= 0 [default: 1e-10].")))]
    #[command(mut_arg("step", |a| a.help("Fixed step of rk4, gauss4 and gauss6, s, > 0 [default: 1e-3 for rk4, 1e-2 for gauss4 and gauss6].")))]
    Simulate(crate::simulate::SimulateArgs),
    /// Poincaré section of one orbit, or a fixed-energy map of many orbits (--energy).
    ///
    /// One orbit: the crossings of the section by the scenario's orbit. A map
    /// (--energy E): orbits of energy E seeded on the section over a grid of
    /// the other angle and its angular velocity (--seed-angle, --seed-omega),
    /// integrated in parallel. Output rows: orbit id, crossing time, the state,
    /// its energy, and the projected point (x, y).
    #[command(allow_negative_numbers = true)]
    #[command(mut_arg("t_end", |a| a.help("End time of each orbit, s, > 0 [default: 1000 for one orbit, 10000 for a map].")))]
    #[command(mut_arg("dt", |a| a.hide(true)))]
    #[command(mut_arg("step", |a| a.hide(true)))]
    #[command(mut_arg("method", |a| a.help("Integrator: dopri5 or dop853 [default: dop853].").hide_possible_values(true)))]
    #[command(mut_arg("rtol", |a| a.help("Relative tolerance, in [0, 1) [default: 1e-11].")))]
    #[command(mut_arg("atol", |a| a.help("Absolute tolerance, >= 0 [default: 1e-11].")))]
    Poincare(crate::poincare::PoincareArgs),
    /// Lyapunov exponents: the largest (Benettin), the paper's separation fit (§5.4), or the spectrum.
    ///
    /// Output rows: the convergence history (benettin: t, lambda1; spectrum:
    /// t, lambda1..lambda4) or the separation series (separation: t, ln_d,
    /// the paper's Figure 4); the estimate with its uncertainty is in the
    /// JSON summary and on stderr.
    #[command(allow_negative_numbers = true)]
    Lyapunov(crate::lyapunov::LyapunovArgs),
    /// Fast chaos indicators of one orbit: MEGNO, the fast Lyapunov indicator, SALI, GALI_2..4, and the 0–1 test.
    ///
    /// Output rows: t, megno, mean_megno, ln_norm, fli, sali, gali2, gali3,
    /// gali4 every --tau; the final values, the times SALI and GALI fell
    /// below --floor and the 0–1 test's K are in the JSON summary and on
    /// stderr.
    #[command(allow_negative_numbers = true)]
    Indicators(crate::indicators::IndicatorsArgs),
    /// Periodic orbits at a fixed energy: one from a seed on the section θ2 = 0, a search over seeds, or a family continued in the energy; period, Floquet multipliers, stability.
    ///
    /// Output rows: one orbit's trajectory over its period (the simulate
    /// columns); a search's section points (orbit, period, returns, theta1,
    /// omega1, trace, stability: 1 elliptic, −1 hyperbolic, −2 inverse
    /// hyperbolic, 0 parabolic, residual); a family's orbits (energy,
    /// period, trace, stability, theta1, omega1, residual). The orbits and
    /// bifurcations in full are in the JSON summary.
    #[command(allow_negative_numbers = true)]
    Orbits(crate::orbits::OrbitsArgs),
    /// Periodic, quasi-periodic or chaotic? The verdict and the evidence (Lyapunov exponent, Poincaré section, spectrum).
    #[command(allow_negative_numbers = true)]
    Classify(crate::classify::ClassifyArgs),
    /// State-space model (A, B, C, D) about an equilibrium: modes, stability, controllability.
    #[command(allow_negative_numbers = true)]
    Linearize(crate::linearize::LinearizeArgs),
    /// Error of the linear model: nonlinear vs exact linear motion from small deflections (CSV/JSON).
    #[command(allow_negative_numbers = true)]
    Linerr(crate::linearize::LinerrArgs),
    /// Draw a picture (PNG or SVG by the extension of --output): trace, timeseries, phase, poincare, lyapunov, spectrum, linerr, stiction, or control (a closed-loop run from its file).
    #[command(allow_negative_numbers = true)]
    #[command(mut_arg("t_end", |a| a.help("End time, s, > 0 [default: trace, timeseries, phase, stiction: the preset's, else 25; poincare: 1000 (a map: 10000); lyapunov: 30; spectrum: 200; linerr: 10].")))]
    #[command(mut_arg("dt", |a| a.help("Spacing of the samples drawn, s, > 0 [default: the preset's, else 0.01].")))]
    #[command(mut_arg("step", |a| a.hide(true)))]
    #[command(mut_arg("method", |a| a.help("Integrator: dopri5 or dop853 [default: dop853].").hide_possible_values(true)))]
    #[command(mut_arg("rtol", |a| a.help("Relative tolerance, in [0, 1) [default: 1e-10; poincare: 1e-11].")))]
    #[command(mut_arg("atol", |a| a.help("Absolute tolerance, >= 0 [default: 1e-10; poincare: 1e-11].")))]
    Plot(crate::plot::PlotArgs),
    /// Animate the pendulum (or an ensemble of close starts) to GIF, or MP4/WebM with ffmpeg.
    #[command(allow_negative_numbers = true)]
    Animate(crate::plot::AnimateArgs),
    /// A map over a grid of starts or parameters (flip time, FTLE, energy error, final state), a fixed-energy Poincaré map (the first K section crossings of seeds on the section), or an LQR's region of attraction (`dpend map roa`), to NPY + JSON.
    #[command(allow_negative_numbers = true)]
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    // clap leaves the group of a struct with flattened parts empty; a map
    // kind's own arguments tell that it was given (its `Option` is `Some`).
    #[command(mut_group("MapArgs", |g| g.args(["kind", "x", "y", "output", "png", "shard"])))]
    #[command(mut_arg("t_end", |a| a.help("End time of every member, s, > 0 [default: 10, and 1000 for `dpend map poincare`].")))]
    #[command(mut_arg("dt", |a| a.hide(true)))]
    #[command(mut_arg("method", |a| a.help("Integrator: rk4, gauss4 (gl4) or dopri5 [default: rk4].").hide_possible_values(true)))]
    #[command(mut_arg("rtol", |a| a.help("Relative tolerance of dopri5, in (0, 1) [default: 1e-9].")))]
    #[command(mut_arg("atol", |a| a.help("Absolute tolerance of dopri5, >= 0 [default: 1e-9].")))]
    #[command(mut_arg("step", |a| a.help("Fixed step of rk4 and gauss4, s, > 0 [default: 1e-2].")))]
    #[command(mut_arg("h_max", |a| a.hide(true)))]
    #[command(mut_arg("max_steps", |a| a.hide(true)))]
    Map(crate::map::MapCommand),
    /// Replay a rig's measured torques through its model from the log's first state: simulated beside measured angles (CSV/JSON), the error table, --png (docs/rig.md).
    #[command(allow_negative_numbers = true)]
    Replay(crate::replay::ReplayArgs),
    /// Control: LQR designs (K, S, closed-loop eigenvalues), closed-loop runs with torque limits, noise and delay, robustness tables, regions of attraction (docs/control.md).
    #[command(subcommand)]
    Control(crate::control::ControlCommand),
    /// Join `dpend map --shard K/N` parts into the map a single run gives, bit for bit.
    Merge(crate::merge::MergeArgs),
    /// The live browser view: a local web server (127.0.0.1:8080 by default) showing the pendulum computed by dpend.
    Serve(crate::serve::ServeArgs),
    /// Fit a lab rig's parameters to measured logs (least squares on its base parameters) and write them as a parameter file (YAML), with a report: estimates and standard errors, what the data cannot separate, the torque RMSE on logs not used in the fit.
    ///
    /// Angles and torques are low-passed without phase lag (Butterworth
    /// forward-backward, --order, --cutoff) and differentiated on the logs'
    /// time stamps. The masses and lengths, which no recording of the
    /// joints' motion determines, come from the prior file (--params); see
    /// docs/identification.md.
    Identify(crate::identify::IdentifyArgs),
}
