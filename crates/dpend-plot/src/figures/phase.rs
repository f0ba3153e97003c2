//! The four state variables against each other (Figure 5).

use super::{bounds, lin, text, titled};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A 4×4 matrix of phase plots of `(θ1, θ2, ω1, ω2)`: row `i`, column `j`
/// shows variable `i` against variable `j`; the diagonal holds each
/// variable's histogram (the time the orbit spends at each value), drawn
/// in its cell's row scale so that every row carries its variable's tick
/// labels. All 16 panels have the same size.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseMatrix {
    /// `(θ1, θ2, ω1, ω2)` samples, rad and rad/s (equally spaced in time).
    pub state: Vec<[f64; 4]>,
    /// Wrap the angles into (−π, π] (for orbits that flip over).
    pub wrap: bool,
    /// The title.
    pub title: String,
}

const NAMES: [&str; 4] = ["θ1 (rad)", "θ2 (rad)", "ω1 (rad/s)", "ω2 (rad/s)"];

fn wrap(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        w
    }
}

impl Figure for PhaseMatrix {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        if self.state.len() < 2 {
            return Err(PlotError::NoData("a phase matrix needs samples".into()));
        }
        let v: Vec<[f64; 4]> = self
            .state
            .iter()
            .map(|s| {
                if self.wrap {
                    [wrap(s[0]), wrap(s[1]), s[2], s[3]]
                } else {
                    *s
                }
            })
            .collect();
        let mut range = [(0.0, 1.0); 4];
        for (i, r) in range.iter_mut().enumerate() {
            *r = bounds(v.iter().map(|s| s[i]), 0.04)
                .ok_or_else(|| PlotError::NoData("no finite state values".into()))?;
        }
        let rest = titled(area, theme, &self.title)?;
        // The left column and the bottom row also hold the tick labels:
        // give them that much more room, so that all panels are equal.
        let (left, below, inner) = (60u32, 44u32, 6u32);
        let (w, h) = rest.dim_in_pixel();
        let cw = w.saturating_sub(left - inner) / 4;
        let ch = h.saturating_sub(below - inner) / 4;
        let xs = [
            left - inner + cw,
            left - inner + 2 * cw,
            left - inner + 3 * cw,
        ];
        let ys = [ch, 2 * ch, 3 * ch];
        let cells = rest.split_by_breakpoints(xs, ys);
        let color = theme.color(0);
        let tick = text(theme, theme.tick_size.saturating_sub(1).max(8));
        for (idx, cell) in cells.iter().enumerate() {
            let (row, col) = (idx / 4, idx % 4);
            let (xr, yr) = (range[col], range[row]);
            let bottom = row == 3;
            let left_col = col == 0;
            let diag = row == col;
            let mut chart = ChartBuilder::on(cell)
                .margin(4)
                .x_label_area_size(if bottom { below } else { inner })
                .y_label_area_size(if left_col { left } else { inner })
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .draw_err()?;
            let (fx, fy) = (lin(xr.0..xr.1, 4), lin(yr.0..yr.1, 4));
            let blank = |_: &f64| String::new();
            let mut m = chart.configure_mesh();
            m.bold_line_style(theme.grid)
                .light_line_style(TRANSPARENT)
                .axis_style(theme.foreground)
                .label_style(tick.clone())
                .axis_desc_style(text(theme, theme.tick_size))
                .x_labels(4)
                .y_labels(4)
                .x_label_formatter(if bottom { &fx } else { &blank })
                .y_label_formatter(if left_col { &fy } else { &blank });
            if bottom {
                m.x_desc(NAMES[col]);
            }
            if left_col {
                m.y_desc(NAMES[row]);
            }
            m.draw().draw_err()?;
            if diag {
                // Histogram of variable `col`, its tallest bar at 3/4 of the
                // cell's height (room for its name).
                let bins = 40;
                let mut counts = vec![0usize; bins];
                let bw = (xr.1 - xr.0) / bins as f64;
                for s in &v {
                    let k = ((s[col] - xr.0) / bw).floor();
                    if k.is_finite() && k >= 0.0 {
                        counts[(k as usize).min(bins - 1)] += 1;
                    }
                }
                let most = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
                let hy = |c: usize| yr.0 + 0.75 * (yr.1 - yr.0) * c as f64 / most;
                // Opaque (the series colour at 3/4 over the background), so
                // that neighbouring bars show no seam.
                let (c, b) = (theme.color(1), theme.background);
                let mix = |f: u8, g: u8| (0.75 * f as f64 + 0.25 * g as f64).round() as u8;
                let bar = RGBColor(mix(c.0, b.0), mix(c.1, b.1), mix(c.2, b.2));
                chart
                    .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                        let a = xr.0 + k as f64 * bw;
                        Rectangle::new([(a, yr.0), (a + bw, hy(c))], bar.filled())
                    }))
                    .draw_err()?;
                let (px, py) = chart.plotting_area().get_pixel_range();
                let (bx, by) = cell.get_base_pixel();
                cell.draw(&Text::new(
                    format!(
                        "histogram of {}",
                        NAMES[col].split(' ').next().unwrap_or("")
                    ),
                    (px.start - bx + 6, py.start - by + 4),
                    text(theme, theme.tick_size).pos(Pos::new(HPos::Left, VPos::Top)),
                ))
                .draw_err()?;
                continue;
            }
            chart
                .draw_series(
                    v.iter()
                        .map(|s| Circle::new((s[col], s[row]), 1, color.mix(0.5).filled())),
                )
                .draw_err()?;
        }
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (1000, 1000)
    }
}
