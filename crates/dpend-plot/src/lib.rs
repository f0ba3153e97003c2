//! # dpend-plot: pictures of the double pendulum
//!
//! Every figure of the seed paper (and a few it should have had) drawn with
//! [`plotters`](https://docs.rs/plotters/0.3), plus animations:
//!
//! - [`Trace`]: the path of the outer bob (optionally the inner one),
//!   coloured by time, inside the circle it can reach (Figures 1, 2);
//! - [`TimeSeries`]: angles, angular velocities and energies against time,
//!   with the relative energy error on its own (logarithmic) axis (Figure 3);
//! - [`PhaseMatrix`]: the four state variables against each other, a 4×4
//!   matrix with histograms on the diagonal (Figure 5);
//! - [`PoincarePlot`]: a Poincaré section, one orbit or a fixed-energy map
//!   coloured by orbit (Figure 3);
//! - [`LyapunovPlot`]: the separation of two close trajectories on a log
//!   scale with the fitted slope, and the running Lyapunov estimate (Figure 4);
//! - [`LinErrPlot`]: nonlinear against linear motion and their difference
//!   for several deflections (§6.3);
//! - [`SpectrumPlot`]: the power spectrum of an angle, with its peaks and the
//!   small-angle normal modes;
//! - [`ControlPlot`]: a closed-loop run (`dpend control simulate --png`):
//!   angles, velocities, torques with their limits, the LQR's stretch;
//! - [`ReplayPlot`]: a rig's measured joint angles against a replay of its
//!   torques (`dpend replay --png`), and the error;
//! - [`animate`]: frames of the moving pendulum (rods, bobs sized by mass,
//!   fading trails, a time and energy overlay), one or an ensemble, encoded
//!   as GIF here or piped to `ffmpeg` for MP4/WebM.
//!
//! Each figure implements [`Figure`]: it draws onto a plotters
//! `DrawingArea`. Colours, fonts and sizes come from one [`Theme`]. [`save`]
//! picks PNG or SVG by the file's extension.
//!
//! There is one drawing path: plotters' SVG backend. An SVG file is that
//! document; a PNG, and every animation frame, is the same document
//! rasterised by `resvg` ([`Rasterizer`]: anti-aliased shapes, text shaped
//! by `rustybuzz`), so PNG and SVG look the same. Text uses DejaVu Sans,
//! shipped in `fonts/` (its licence beside it) and compiled in; the
//! rasteriser loads no system font.
//!
//! Labels read as in a report: a minus sign (−), never −0.0, one number of
//! decimals per axis, powers of ten as 10⁻³. Legends sit off the data.
//! [`Heatmap`] colours on a linear or logarithmic scale ([`ColorScale`]).

mod error;
mod figures;
mod render;
mod theme;
mod ticks;

pub mod animate;

pub use error::PlotError;
pub use figures::control::ControlPlot;
pub use figures::heatmap::{ColorScale, Heatmap, AUTO_LOG_DECADES};
pub use figures::linerr::{LinErrPlot, LinErrSeries};
pub use figures::lyapunov::LyapunovPlot;
pub use figures::phase::PhaseMatrix;
pub use figures::poincare::PoincarePlot;
pub use figures::replay::ReplayPlot;
pub use figures::robustness::{RobustnessBar, RobustnessPlot};
pub use figures::spectrum::SpectrumPlot;
pub use figures::stiction::StictionPlot;
pub use figures::timeseries::TimeSeries;
pub use figures::trace::{Mapping, Trace};
pub use render::{
    check_size, render_png, render_rgb, render_rgb_with, render_svg, render_svg_with, save, Figure,
    ImageFormat, Rasterizer, MAX_SIDE, MIN_SIDE,
};
pub use theme::Theme;

/// Re-exported so callers can name the drawing types.
pub use plotters;
