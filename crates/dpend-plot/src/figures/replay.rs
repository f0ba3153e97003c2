//! A replay of a rig's log: simulated against measured joint angles.

use super::legend::{self, Entry, Key};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Three panels against time: the shoulder angle `q1` and the elbow angle
/// `q2` (relative to link 1), each measured (solid) and simulated (dashed),
/// and the error `simulated − measured` of both joints with its RMS in the
/// legend. The legends sit in strips above the panels, off the data.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayPlot {
    /// Log times, s.
    pub t: Vec<f64>,
    /// Measured `q1`, `q2`, rad.
    pub measured: [Vec<f64>; 2],
    /// Simulated `q1`, `q2`, rad.
    pub simulated: [Vec<f64>; 2],
    /// The title.
    pub title: String,
}

const LEFT: u32 = 80;
const RIGHT: u32 = 24;

impl Figure for ReplayPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.t.len();
        if n < 2
            || self
                .measured
                .iter()
                .chain(&self.simulated)
                .any(|s| s.len() != n)
        {
            return Err(PlotError::NoData(
                "a replay needs at least two rows, and as many values of each angle as times"
                    .into(),
            ));
        }
        let rest = titled(area, theme, &self.title)?;
        let (w, _) = rest.dim_in_pixel();
        let panels = rest.split_evenly((3, 1));
        let strip_w = w.saturating_sub(LEFT + RIGHT + 20) as i32;
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let fx = lin(t0..t1, X_TICKS);
        let lw = theme.line_width.max(1);
        let (meas_c, sim_c) = (theme.color(0), theme.color(1));

        for (j, panel) in panels.iter().take(2).enumerate() {
            let name = ["q1", "q2"][j];
            let (lo, hi) = bounds(
                self.measured[j].iter().chain(&self.simulated[j]).copied(),
                0.06,
            )
            .ok_or_else(|| PlotError::NoData(format!("no finite values of {name}")))?;
            let entries = vec![
                Entry::new(format!("{name} measured"), Key::Line(meas_c, 3)),
                Entry::new(format!("{name} simulated"), Key::Dashed(sim_c, 3)),
            ];
            let strip = legend::strip_height(panel, theme, &entries, strip_w)?;
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .margin_top(8 + strip)
                .margin_right(RIGHT)
                .x_label_area_size(40)
                .y_label_area_size(LEFT)
                .build_cartesian_2d(t0..t1, lo..hi)
                .draw_err()?;
            let fy = lin(lo..hi, Y_TICKS);
            let y_desc = ["q1 (rad, from hanging)", "q2 (rad, against link 1)"][j];
            mesh!(chart, theme, "time (s)", y_desc, &fx, &fy)
                .draw()
                .draw_err()?;
            chart
                .draw_series(LineSeries::new(
                    self.t.iter().copied().zip(self.measured[j].iter().copied()),
                    meas_c.stroke_width(lw),
                ))
                .draw_err()?;
            chart
                .draw_series(DashedLineSeries::new(
                    self.t
                        .iter()
                        .copied()
                        .zip(self.simulated[j].iter().copied()),
                    7,
                    5,
                    sim_c.stroke_width(lw),
                ))
                .draw_err()?;
            legend::above(
                panel,
                theme,
                &entries,
                chart.plotting_area().get_pixel_range(),
            )?;
        }

        let err: [Vec<f64>; 2] = std::array::from_fn(|j| {
            self.simulated[j]
                .iter()
                .zip(&self.measured[j])
                .map(|(s, m)| s - m)
                .collect()
        });
        let (lo, hi) = bounds(err.iter().flatten().copied(), 0.06)
            .ok_or_else(|| PlotError::NoData("no finite errors".into()))?;
        // Zero inside the axis, so the sign of the error reads at a glance.
        let (lo, hi) = (lo.min(0.0), hi.max(0.0));
        let entries: Vec<Entry> = (0..2)
            .map(|j| {
                let finite: Vec<f64> = err[j].iter().copied().filter(|v| v.is_finite()).collect();
                let rms =
                    (finite.iter().map(|e| e * e).sum::<f64>() / finite.len().max(1) as f64).sqrt();
                Entry::new(
                    format!("q{} simulated − measured (RMS {rms:.3} rad)", j + 1),
                    Key::Line(theme.color(2 + j), 3),
                )
            })
            .collect();
        let panel = &panels[2];
        let strip = legend::strip_height(panel, theme, &entries, strip_w)?;
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .margin_top(8 + strip)
            .margin_right(RIGHT)
            .x_label_area_size(45)
            .y_label_area_size(LEFT)
            .build_cartesian_2d(t0..t1, lo..hi)
            .draw_err()?;
        let fy = lin(lo..hi, Y_TICKS);
        mesh!(chart, theme, "time (s)", "error (rad)", &fx, &fy)
            .draw()
            .draw_err()?;
        chart
            .draw_series(LineSeries::new(
                [(t0, 0.0), (t1, 0.0)],
                theme.foreground.stroke_width(1),
            ))
            .draw_err()?;
        for (j, e) in err.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    self.t
                        .iter()
                        .copied()
                        .zip(e.iter().copied())
                        .filter(|(_, v)| v.is_finite()),
                    theme.color(2 + j).stroke_width(lw),
                ))
                .draw_err()?;
        }
        legend::above(
            panel,
            theme,
            &entries,
            chart.plotting_area().get_pixel_range(),
        )?;
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (1000, 1000)
    }
}
