//! A map over two axes (flip time, FTLE, energy error, …) with a perceptual
//! colour map (viridis) and a colour bar, linear or logarithmic.

use super::colorbar::ColorBar;
use super::{lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;

/// How values become colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorScale {
    /// Logarithmic when no value is negative and the positive values span
    /// more than [`AUTO_LOG_DECADES`] decades, linear otherwise.
    #[default]
    Auto,
    /// Linear from the smallest to the largest value.
    Linear,
    /// Logarithmic from the smallest positive value to the largest; zero
    /// and negative values take the bottom colour. Colour-bar ticks at 10ᵏ.
    Log,
}

/// The span, in decades, of positive values beyond which
/// [`ColorScale::Auto`] is logarithmic.
pub const AUTO_LOG_DECADES: f64 = 3.0;

/// Values on a `rows × cols` grid (`values[row * cols + col]`, row = y index,
/// col = x index), drawn as coloured cells; non-finite values are left
/// blank (background).
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// The values, row-major.
    pub values: Vec<f64>,
    /// Columns (x samples).
    pub cols: usize,
    /// Rows (y samples).
    pub rows: usize,
    /// The x axis: label and the values of the first and last column.
    pub x: (String, f64, f64),
    /// The y axis: label and the values of the first and last row.
    pub y: (String, f64, f64),
    /// What the colour means, with its unit.
    pub quantity: String,
    /// Linear or logarithmic colours ([`ColorScale::Auto`] chooses).
    pub scale: ColorScale,
    /// A name for the top colour (the largest value), shown with a swatch
    /// above the colour bar: e.g. "no flip within T" for a flip map, whose
    /// cells that never flipped hold T.
    pub top_label: Option<String>,
    /// The title.
    pub title: String,
}

/// The colour mapping of a map: `lo`, `hi` (log10 of the values when `log`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mapping {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Mapping {
    /// Where `v` lies in [0, 1], `None` for a non-finite value.
    fn at(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        let u = if self.log {
            if v > 0.0 {
                v.log10()
            } else {
                self.lo
            }
        } else {
            v
        };
        Some(((u - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0))
    }
}

impl Heatmap {
    /// Whether the colours are logarithmic (see [`ColorScale`]).
    pub fn is_log(&self) -> bool {
        match self.scale {
            ColorScale::Linear => false,
            ColorScale::Log => true,
            ColorScale::Auto => {
                let finite = || self.values.iter().copied().filter(|v| v.is_finite());
                if finite().any(|v| v < 0.0) {
                    return false;
                }
                let (lo, hi) = finite()
                    .filter(|v| *v > 0.0)
                    .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
                hi > 0.0 && (hi / lo).log10() > AUTO_LOG_DECADES
            }
        }
    }

    /// The colour mapping.
    fn mapping(&self) -> Result<Mapping, PlotError> {
        let log = self.is_log();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in self.values.iter().copied().filter(|v| v.is_finite()) {
            if log && v <= 0.0 {
                continue;
            }
            let u = if log { v.log10() } else { v };
            lo = lo.min(u);
            hi = hi.max(u);
        }
        if lo > hi {
            return Err(if log {
                PlotError::InvalidOption {
                    field: "scale",
                    value: "Log".into(),
                    reason: "a logarithmic colour scale needs positive values",
                }
            } else {
                PlotError::NoData("the map has no finite values".into())
            });
        }
        if hi <= lo {
            let d = if log {
                0.5
            } else {
                0.5 * (1.0 + lo.abs()) * 1e-3
            };
            (lo, hi) = (lo - d, hi + d);
        }
        Ok(Mapping { lo, hi, log })
    }
}

/// The plot's margin and label areas, px.
const MARGIN: u32 = 10;
const X_AREA: u32 = 50;
const Y_AREA: u32 = 70;

/// The cell edges along an axis of `n` samples from `a` to `b`.
fn edges(a: f64, b: f64, n: usize) -> (f64, f64, f64) {
    let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 1.0 };
    (a - 0.5 * step, b + 0.5 * step, step)
}

impl Figure for Heatmap {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        if self.cols == 0 || self.rows == 0 || self.values.len() != self.cols * self.rows {
            return Err(PlotError::NoData(
                "the map's shape does not match its values".into(),
            ));
        }
        let map = self.mapping()?;
        let rest = titled(area, theme, &self.title)?;
        let bar = ColorBar {
            lo: map.lo,
            hi: map.hi,
            log: map.log,
            label: &self.quantity,
            top_label: self.top_label.as_deref(),
        };
        let bar_w = bar.width(&rest, theme)?;
        // Square cells (as an image is shown), within 1:2 and 2:1: the plot
        // and its colour bar are centred in what is left.
        let (w, h) = rest.dim_in_pixel();
        let head = bar.head_height(theme);
        let (fw, fh) = (
            MARGIN + Y_AREA + MARGIN + bar_w,
            MARGIN + head + MARGIN + X_AREA,
        );
        let (pw, ph) = (
            w.saturating_sub(fw).max(1) as f64,
            h.saturating_sub(fh).max(1) as f64,
        );
        let aspect = (self.cols as f64 / self.rows as f64).clamp(0.5, 2.0);
        let (ex, ey) = if pw / ph > aspect {
            ((pw - ph * aspect) as u32, 0)
        } else {
            (0, (ph - pw / aspect) as u32)
        };
        let group = rest.margin(ey / 2, ey - ey / 2, ex / 2, ex - ex / 2);
        let (gw, _) = group.dim_in_pixel();
        let (plot, column) = group.split_horizontally(gw.saturating_sub(bar_w));
        let (x0, x1, dx) = edges(self.x.1, self.x.2, self.cols);
        let (y0, y1, dy) = edges(self.y.1, self.y.2, self.rows);
        let (xr, yr) = (x0.min(x1)..x0.max(x1), y0.min(y1)..y0.max(y1));
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .margin_top(MARGIN + head)
            .x_label_area_size(X_AREA)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(xr.clone(), yr.clone())
            .draw_err()?;
        let (fx, fy) = (lin(xr, X_TICKS), lin(yr, Y_TICKS));
        mesh!(chart, theme, self.x.0.as_str(), self.y.0.as_str(), &fx, &fy)
            .disable_mesh()
            .draw()
            .draw_err()?;
        // At most ~600 cells a side are drawn (every k-th sample beyond).
        let stride = |n: usize| n.div_ceil(600).max(1);
        let (sx, sy) = (stride(self.cols), stride(self.rows));
        let color = |v: f64| match map.at(v) {
            Some(s) => theme.sequential(s).filled(),
            None => theme.background.filled(),
        };
        let cells = (0..self.rows)
            .step_by(sy)
            .flat_map(|r| (0..self.cols).step_by(sx).map(move |c| (r, c)));
        chart
            .draw_series(cells.map(|(r, c)| {
                let xc = self.x.1 + c as f64 * dx;
                let yc = self.y.1 + r as f64 * dy;
                let (hx, hy) = (0.5 * dx * sx as f64, 0.5 * dy * sy as f64);
                Rectangle::new(
                    [
                        (xc - 0.5 * dx, yc - 0.5 * dy),
                        (xc - 0.5 * dx + 2.0 * hx, yc - 0.5 * dy + 2.0 * hy),
                    ],
                    color(self.values[r * self.cols + c]),
                )
            }))
            .draw_err()?;
        let (_, py) = chart.plotting_area().get_pixel_range();
        drop(chart);
        let (cx, _) = column.get_pixel_range();
        bar.draw(&rest, theme, cx, py)
    }

    fn default_size(&self) -> (u32, u32) {
        (760, 640)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(values: Vec<f64>, scale: ColorScale) -> Heatmap {
        Heatmap {
            cols: values.len(),
            rows: 1,
            values,
            x: ("x".into(), 0.0, 1.0),
            y: ("y".into(), 0.0, 1.0),
            quantity: "q".into(),
            scale,
            top_label: None,
            title: String::new(),
        }
    }

    #[test]
    fn auto_scale_is_log_over_more_than_three_decades() {
        assert!(map(vec![1e-16, 1e-9, 1e-4], ColorScale::Auto).is_log());
        assert!(map(vec![0.0, 1e-16, 1e-4, f64::NAN], ColorScale::Auto).is_log());
        assert!(!map(vec![1.0, 10.0, 999.0], ColorScale::Auto).is_log());
        assert!(!map(vec![-1e-16, 1e-9, 1e-4], ColorScale::Auto).is_log());
        assert!(!map(vec![0.0, 0.0], ColorScale::Auto).is_log());
        assert!(!map(vec![1e-16, 1e-4], ColorScale::Linear).is_log());
        assert!(map(vec![1.0, 2.0], ColorScale::Log).is_log());
    }

    #[test]
    fn log_scale_spaces_decades_evenly() {
        let m = map(vec![1e-16, 1e-10, 1e-4, 0.0], ColorScale::Auto)
            .mapping()
            .unwrap_or(Mapping {
                lo: 0.0,
                hi: 0.0,
                log: false,
            });
        assert!(m.log);
        assert_eq!((m.lo, m.hi), (-16.0, -4.0));
        // Each decade is 1/12 of the colour range; 1e-10 sits in the middle.
        assert!((m.at(1e-10).unwrap_or(-1.0) - 0.5).abs() < 1e-12);
        assert!((m.at(1e-15).unwrap_or(-1.0) - 1.0 / 12.0).abs() < 1e-12);
        // Zero takes the bottom colour; NaN none.
        assert_eq!(m.at(0.0), Some(0.0));
        assert_eq!(m.at(f64::NAN), None);
        // A linear scale would put 1e-10 at the bottom, the whole map dark.
        let l = map(vec![1e-16, 1e-10, 1e-4], ColorScale::Linear)
            .mapping()
            .unwrap_or(Mapping {
                lo: 0.0,
                hi: 0.0,
                log: true,
            });
        assert!(l.at(1e-10).unwrap_or(1.0) < 1e-5);
    }

    #[test]
    fn log_without_positive_values_is_refused() {
        let e = map(vec![0.0, -1.0], ColorScale::Log).mapping();
        assert!(matches!(
            e,
            Err(PlotError::InvalidOption { field: "scale", .. })
        ));
    }
}
