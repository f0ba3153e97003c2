//! The joints' relative angular velocities with the stuck intervals shaded
//! (the paper's Figures 6 and 7).

use super::legend::{self, Entry, Key};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Two panels, shoulder and elbow: each joint's relative angular velocity
/// (ω1 for the shoulder, ω2 − ω1 for the elbow) against time, with the
/// intervals where the joint is stuck shaded.
#[derive(Debug, Clone, PartialEq)]
pub struct StictionPlot {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Relative angular velocity of each joint at each sample, rad/s.
    pub velocity: [Vec<f64>; 2],
    /// Whether each joint is stuck at each sample.
    pub stuck: [Vec<bool>; 2],
    /// The title.
    pub title: String,
}

/// The stuck intervals `[from, to]` of one joint, from its samples.
fn intervals(t: &[f64], stuck: &[bool]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (k, (&tk, &s)) in t.iter().zip(stuck).enumerate() {
        match (s, start) {
            (true, None) => start = Some(tk),
            (false, Some(a)) => {
                out.push((a, t[k.saturating_sub(1)].max(a)));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(a), Some(&b)) = (start, t.last()) {
        out.push((a, b));
    }
    out
}

impl StictionPlot {
    /// Fraction of the time each joint is stuck.
    pub fn stuck_fraction(&self) -> [f64; 2] {
        let span = match (self.t.first(), self.t.last()) {
            (Some(a), Some(b)) if b > a => b - a,
            _ => return [0.0; 2],
        };
        [0, 1].map(|j| {
            intervals(&self.t, &self.stuck[j])
                .iter()
                .map(|(a, b)| b - a)
                .sum::<f64>()
                / span
        })
    }
}

impl Figure for StictionPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.t.len();
        if n < 2
            || self.velocity.iter().any(|v| v.len() != n)
            || self.stuck.iter().any(|s| s.len() != n)
        {
            return Err(PlotError::NoData(
                "the stiction plot needs at least 2 samples of both joints".into(),
            ));
        }
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let rest = titled(area, theme, &self.title)?;
        let panels = rest.split_evenly((2, 1));
        let names = [
            "shoulder (link 1 against the ground): ω1",
            "elbow (link 2 against link 1): ω2 − ω1",
        ];
        let fractions = self.stuck_fraction();
        let fx = lin(t0..t1, X_TICKS);
        for (j, panel) in panels.iter().enumerate() {
            let (lo, hi) = bounds(self.velocity[j].iter().copied(), 0.08)
                .ok_or_else(|| PlotError::NoData("no finite velocities".into()))?;
            let shade = theme.color(2).mix(0.22);
            let c = theme.color(j);
            let entries = [
                Entry::new(names[j], Key::Line(c, 3)),
                Entry::new(
                    format!("stuck ({:.0} % of the time)", 100.0 * fractions[j]),
                    Key::Patch(shade),
                ),
            ];
            let (w, _) = panel.dim_in_pixel();
            let strip = legend::strip_height(panel, theme, &entries, w.saturating_sub(110) as i32)?;
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .margin_top(8 + strip)
                .margin_right(24)
                .x_label_area_size(44)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, lo..hi)
                .draw_err()?;
            let fy = lin(lo..hi, Y_TICKS);
            mesh!(
                chart,
                theme,
                "time (s)",
                "relative velocity (rad/s)",
                &fx,
                &fy
            )
            .draw()
            .draw_err()?;
            let spans = intervals(&self.t, &self.stuck[j]);
            chart
                .draw_series(
                    spans
                        .iter()
                        .map(|&(a, b)| Rectangle::new([(a, lo), (b, hi)], shade.filled())),
                )
                .draw_err()?;
            chart
                .draw_series(LineSeries::new(
                    self.t.iter().copied().zip(self.velocity[j].iter().copied()),
                    c.stroke_width(theme.line_width.max(1)),
                ))
                .draw_err()?;
            legend::above(
                panel,
                theme,
                &entries,
                chart.plotting_area().get_pixel_range(),
            )?;
        }
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, 650)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stuck_intervals_from_samples() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let s = [false, true, true, false, true, true];
        assert_eq!(intervals(&t, &s), vec![(1.0, 2.0), (4.0, 5.0)]);
        let p = StictionPlot {
            t: t.to_vec(),
            velocity: [vec![0.0; 6], vec![0.0; 6]],
            stuck: [s.to_vec(), vec![false; 6]],
            title: String::new(),
        };
        assert_eq!(p.stuck_fraction(), [0.4, 0.0]);
    }
}
