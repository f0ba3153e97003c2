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
    Simulate(crate::simulate::SimulateArgs),
    /// Poincaré section of one orbit, or a fixed-energy map of many orbits (--energy).
    ///
    /// One orbit: the crossings of the section by the scenario's orbit. A map
    /// (--energy E): orbits of energy E seeded on the section over a grid of
    /// the other angle and its angular velocity (--seed-angle, --seed-omega),
    /// integrated in parallel. Output rows: orbit id, crossing time, the state,
    /// its energy, and the projected point (x, y).
    #[command(allow_negative_numbers = true)]
    Poincare(crate::poincare::PoincareArgs),
    /// Lyapunov exponents: the largest (Benettin), the paper's separation fit (§5.4), or the spectrum.
    ///
    /// Output rows: the convergence history (benettin: t, lambda1; spectrum:
    /// t, lambda1..lambda4) or the separation series (separation: t, ln_d,
    /// the paper's Figure 4); the estimate with its uncertainty is in the
    /// JSON summary and on stderr.
    #[command(allow_negative_numbers = true)]
    Lyapunov(crate::lyapunov::LyapunovArgs),
    /// Periodic, quasi-periodic or chaotic? The verdict and the evidence (Lyapunov exponent, Poincaré section, spectrum).
    #[command(allow_negative_numbers = true)]
    Classify(crate::classify::ClassifyArgs),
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
    Merge(crate::map::MergeArgs),
    /// The live browser view: a local web server (127.0.0.1:8080 by default) showing the pendulum computed by dpend.
    Serve(crate::serve::ServeArgs),
}
