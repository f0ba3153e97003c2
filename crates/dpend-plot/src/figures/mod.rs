//! The figures, and what they share.

pub(crate) mod colorbar;
pub mod control;
pub mod heatmap;
pub(crate) mod legend;
pub mod linerr;
pub mod lyapunov;
pub mod phase;
pub mod poincare;
pub mod replay;
pub mod robustness;
pub mod spectrum;
pub mod stiction;
pub mod timeseries;
pub mod trace;

use crate::error::{DrawResult, PlotError};
use crate::theme::{Theme, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A text style of the theme.
pub(crate) fn text(theme: &Theme, size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&theme.foreground)
}

/// Fill the background and draw `title` centred in a band at the top;
/// returns the area below it.
pub(crate) fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    theme: &Theme,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    area.fill(&theme.background).draw_err()?;
    if title.is_empty() {
        return Ok(area.clone());
    }
    let title = &crate::ticks::typeset(title);
    let band = theme.title_size * 2;
    let (top, rest) = area.split_vertically(band);
    let (w, h) = top.dim_in_pixel();
    // Shrink a long title until it fits.
    let mut size = theme.title_size;
    while size > 10 {
        let (tw, _) = top
            .estimate_text_size(title, &text(theme, size))
            .draw_err()?;
        if tw + 16 <= w {
            break;
        }
        size -= 1;
    }
    top.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, h as i32 / 2),
        text(theme, size).pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .draw_err()?;
    Ok(rest)
}

/// `[min, max]` of the finite values, padded by `pad` of the span (a unit
/// span around a constant).
pub(crate) fn bounds(values: impl IntoIterator<Item = f64>, pad: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let c = 0.5 * (lo + hi);
        let d = 0.5 * (1.0 + c.abs()) * 1e-3_f64.max(pad);
        return Some((c - d, c + d));
    }
    let d = (hi - lo) * pad;
    Some((lo - d, hi + d))
}

/// Most tick labels on an x axis.
pub(crate) const X_TICKS: usize = 7;
/// Most tick labels on a y axis.
pub(crate) const Y_TICKS: usize = 6;

/// The tick labels of a linear axis over `range` with at most `n` ticks
/// (see [`crate::ticks::Linear`]).
pub(crate) fn lin(range: std::ops::Range<f64>, n: usize) -> impl Fn(&f64) -> String {
    let l = crate::ticks::Linear::new(range, n);
    move |v: &f64| l.label(v)
}

/// Style the mesh of a chart: light grid, theme fonts, axis descriptions,
/// [`X_TICKS`] and [`Y_TICKS`] labels written by the formatters `$fx`,
/// `$fy` (`&dyn Fn(&f64) -> String`: [`lin`] for a linear axis,
/// [`crate::ticks::log_label`] for a logarithmic one).
macro_rules! mesh {
    ($chart:expr, $theme:expr, $x:expr, $y:expr, $fx:expr, $fy:expr) => {
        $chart
            .configure_mesh()
            .bold_line_style($theme.grid)
            .light_line_style(plotters::style::colors::TRANSPARENT)
            .axis_style($theme.foreground)
            .label_style($crate::figures::text($theme, $theme.tick_size))
            .axis_desc_style($crate::figures::text($theme, $theme.label_size))
            .x_desc($x)
            .y_desc($y)
            .x_labels($crate::figures::X_TICKS)
            .y_labels($crate::figures::Y_TICKS)
            .x_label_formatter($fx)
            .y_label_formatter($fy)
    };
}
pub(crate) use mesh;
