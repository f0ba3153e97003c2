//! The linearization error for several deflections (the paper's §6.3).

use super::legend::{self, Entry, Key};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use crate::ticks::{log_label, sci};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One deflection's nonlinear and linear motion.
#[derive(Debug, Clone, PartialEq)]
pub struct LinErrSeries {
    /// The deflection, as it is labelled (e.g. `2°`).
    pub label: String,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// θ1 of the nonlinear model, rad.
    pub theta1: Vec<f64>,
    /// θ1 of the linear model, rad.
    pub theta1_lin: Vec<f64>,
    /// The larger of the two angle errors |nonlinear − linear|, rad.
    pub error: Vec<f64>,
}

/// Two panels: θ1 of the nonlinear (solid) and linear (dashed) models for
/// each deflection, and the angle error on a logarithmic axis. The legends
/// sit in strips above the panels, off the data.
#[derive(Debug, Clone, PartialEq)]
pub struct LinErrPlot {
    /// One series per deflection.
    pub series: Vec<LinErrSeries>,
    /// The title.
    pub title: String,
}

const LEFT: u32 = 80;
const RIGHT: u32 = 24;

impl Figure for LinErrPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        if self.series.is_empty() || self.series.iter().any(|s| s.t.len() < 2) {
            return Err(PlotError::NoData("no linearization-error series".into()));
        }
        let rest = titled(area, theme, &self.title)?;
        let (w, h) = rest.dim_in_pixel();
        let (top, bottom) = rest.split_vertically(h / 2);
        let strip_w = w.saturating_sub(LEFT + RIGHT + 20) as i32;
        let t0 = self.series[0].t[0];
        let t1 = self
            .series
            .iter()
            .map(|s| s.t[s.t.len() - 1])
            .fold(t0, f64::max);
        let lw = theme.line_width.max(1);
        let fx = lin(t0..t1, X_TICKS);

        let (lo, hi) = bounds(
            self.series
                .iter()
                .flat_map(|s| s.theta1.iter().chain(&s.theta1_lin).copied()),
            0.06,
        )
        .ok_or_else(|| PlotError::NoData("no finite angles".into()))?;
        let mut entries = Vec::new();
        for (k, s) in self.series.iter().enumerate() {
            let c = theme.color(k);
            entries.push(Entry::new(
                format!("{}: nonlinear", s.label),
                Key::Line(c, 3),
            ));
            entries.push(Entry::new(
                format!("{}: linear", s.label),
                Key::Dashed(c, 3),
            ));
        }
        let strip = legend::strip_height(&top, theme, &entries, strip_w)?;
        let mut chart = ChartBuilder::on(&top)
            .margin(10)
            .margin_top(8 + strip)
            .margin_right(RIGHT)
            .x_label_area_size(40)
            .y_label_area_size(LEFT)
            .build_cartesian_2d(t0..t1, lo..hi)
            .draw_err()?;
        let fy = lin(lo..hi, Y_TICKS);
        mesh!(chart, theme, "time (s)", "θ1 (rad)", &fx, &fy)
            .draw()
            .draw_err()?;
        for (k, s) in self.series.iter().enumerate() {
            let c = theme.color(k);
            chart
                .draw_series(LineSeries::new(
                    s.t.iter().copied().zip(s.theta1.iter().copied()),
                    c.stroke_width(lw),
                ))
                .draw_err()?;
            chart
                .draw_series(DashedLineSeries::new(
                    s.t.iter().copied().zip(s.theta1_lin.iter().copied()),
                    7,
                    5,
                    c.stroke_width(lw),
                ))
                .draw_err()?;
        }
        legend::above(
            &top,
            theme,
            &entries,
            chart.plotting_area().get_pixel_range(),
        )?;
        drop(chart);

        let floor = 1e-12;
        let emax = self
            .series
            .iter()
            .flat_map(|s| s.error.iter().copied())
            .filter(|v| v.is_finite())
            .fold(floor, f64::max);
        let top_e = 10f64.powf(emax.log10().ceil() + 0.2);
        let entries: Vec<Entry> = self
            .series
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let max = s.error.iter().copied().fold(0.0, f64::max);
                Entry::new(
                    format!(
                        "{}: max |nonlinear − linear| = {} rad",
                        s.label,
                        sci(max, 3)
                    ),
                    Key::Line(theme.color(k), 3),
                )
            })
            .collect();
        let strip = legend::strip_height(&bottom, theme, &entries, strip_w)?;
        let mut chart = ChartBuilder::on(&bottom)
            .margin(10)
            .margin_top(8 + strip)
            .margin_right(RIGHT)
            .x_label_area_size(45)
            .y_label_area_size(LEFT)
            .build_cartesian_2d(t0..t1, (floor..top_e).log_scale())
            .draw_err()?;
        mesh!(
            chart,
            theme,
            "time (s)",
            "angle error (rad)",
            &fx,
            &log_label
        )
        .draw()
        .draw_err()?;
        for (k, s) in self.series.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    s.t.iter()
                        .copied()
                        .zip(s.error.iter().map(|e| e.max(floor))),
                    theme.color(k).stroke_width(lw),
                ))
                .draw_err()?;
        }
        legend::above(
            &bottom,
            theme,
            &entries,
            chart.plotting_area().get_pixel_range(),
        )?;
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, 800)
    }
}
