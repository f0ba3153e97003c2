//! Separation of two close trajectories and the running Lyapunov estimate (Figure 4).

use super::legend::{self, Entry, Key, Occupancy};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use crate::ticks::{log_label, num, short};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Two panels: the distance `d(t)` of two trajectories started `d0` apart on
/// a logarithmic axis, with the least-squares line of `ln d` over the growth
/// region (its slope is the paper's §5.4 estimate of λ1); and the running
/// Benettin estimate λ1(t) converging to its final value ± its standard
/// error.
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovPlot {
    /// Sample times of the separation, s.
    pub t: Vec<f64>,
    /// `ln d(t)`.
    pub ln_d: Vec<f64>,
    /// The fit: `(slope, intercept, from, to)` with `ln d ≈ intercept + slope t` over `[from, to]`.
    pub fit: (f64, f64, f64, f64),
    /// The running estimate `(t, λ1(t))`.
    pub history: Vec<(f64, f64)>,
    /// The final estimate and its standard error, 1/s.
    pub exponent: (f64, f64),
    /// The title.
    pub title: String,
}

impl Figure for LyapunovPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.t.len();
        if n < 2 || self.ln_d.len() != n || self.history.is_empty() {
            return Err(PlotError::NoData(
                "the separation series and the running estimate are empty".into(),
            ));
        }
        let rest = titled(area, theme, &self.title)?;
        let (top, bottom) = {
            let (_, h) = rest.dim_in_pixel();
            rest.split_vertically(h * 55 / 100)
        };
        let lw = theme.line_width.max(1);
        let (slope, icept, from, to) = self.fit;

        // d(t) on a log axis.
        let d: Vec<f64> = self.ln_d.iter().map(|v| v.exp()).collect();
        let (lo, hi) = bounds(d.iter().map(|v| v.log10()), 0.05)
            .ok_or_else(|| PlotError::NoData("no finite separations".into()))?;
        let (lo, hi) = (10f64.powf(lo.floor()), 10f64.powf(hi.ceil()));
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let mut chart = ChartBuilder::on(&top)
            .margin(10)
            .margin_right(24)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1, (lo..hi).log_scale())
            .draw_err()?;
        let fx = lin(t0..t1, X_TICKS);
        mesh!(
            chart,
            theme,
            "time (s)",
            "separation |δ(t)|",
            &fx,
            &log_label
        )
        .draw()
        .draw_err()?;
        let shade = theme.color(4).mix(0.18);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(from, lo), (to, hi)],
                shade.filled(),
            )))
            .draw_err()?;
        let (c0, c1) = (theme.color(0), theme.color(1));
        chart
            .draw_series(LineSeries::new(
                self.t.iter().copied().zip(d.iter().copied()),
                c0.stroke_width(lw),
            ))
            .draw_err()?;
        let fit: Vec<(f64, f64)> = (0..=50)
            .map(|k| {
                let t = from + (to - from) * k as f64 / 50.0;
                (t, (icept + slope * t).exp())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(
                fit.iter().copied(),
                c1.stroke_width(lw + 1),
            ))
            .draw_err()?;
        let mut occ = Occupancy::of(&chart);
        occ.add_series(&chart, self.t.iter().copied().zip(d.iter().copied()));
        occ.add_series(&chart, fit.iter().copied());
        legend::inside(
            &top,
            theme,
            &[
                Entry::new("fit region", Key::Patch(shade)),
                Entry::new("distance of the two trajectories", Key::Line(c0, 3)),
                Entry::new(
                    format!(
                        "fit over [{}, {}] s: slope {} 1/s",
                        short(from, 3),
                        short(to, 3),
                        num(slope, 3)
                    ),
                    Key::Line(c1, 3),
                ),
            ],
            &occ,
        )?;
        drop(chart);

        // Running estimate.
        let (lam, err) = self.exponent;
        let h0 = self.history[0].0;
        let h1 = self.history[self.history.len() - 1].0.max(h0 + 1e-9);
        let (ylo, yhi) = bounds(
            self.history
                .iter()
                .skip(self.history.len() / 20)
                .map(|h| h.1)
                .chain([lam - 3.0 * err, lam + 3.0 * err, 0.0]),
            0.08,
        )
        .ok_or_else(|| PlotError::NoData("no finite estimates".into()))?;
        let mut chart = ChartBuilder::on(&bottom)
            .margin(10)
            .margin_right(24)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(h0..h1, ylo..yhi)
            .draw_err()?;
        let (fx, fy) = (lin(h0..h1, X_TICKS), lin(ylo..yhi, Y_TICKS));
        mesh!(chart, theme, "time (s)", "λ1 estimate (1/s)", &fx, &fy)
            .draw()
            .draw_err()?;
        let band = theme.color(1).mix(0.15);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(h0, lam - err), (h1, lam + err)],
                band.filled(),
            )))
            .draw_err()?;
        let (c1, c2) = (theme.color(1), theme.color(2));
        chart
            .draw_series(DashedLineSeries::new(
                [(h0, lam), (h1, lam)],
                8,
                6,
                c1.stroke_width(2),
            ))
            .draw_err()?;
        chart
            .draw_series(LineSeries::new(
                self.history.iter().copied(),
                c2.stroke_width(lw),
            ))
            .draw_err()?;
        let mut occ = Occupancy::of(&chart);
        occ.add_series(&chart, self.history.iter().copied());
        occ.add_series(&chart, [(h0, lam), (h1, lam)]);
        legend::inside(
            &bottom,
            theme,
            &[
                Entry::new(
                    format!("final λ1 = {} ± {} 1/s", num(lam, 4), num(err, 2)),
                    Key::Dashed(c1, 2),
                ),
                Entry::new("± its standard error", Key::Patch(band)),
                Entry::new("running Benettin average", Key::Line(c2, 3)),
            ],
            &occ,
        )?;
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, 800)
    }
}
