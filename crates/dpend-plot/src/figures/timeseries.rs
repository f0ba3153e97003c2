//! Angles, angular velocities and energies against time (Figure 3).

use super::legend::{self, Entry, Key};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use crate::ticks::{log_label, sci};
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Four stacked panels over a common time axis: θ1 and θ2; ω1 and ω2; the
/// kinetic, potential and total energy; and the relative energy error
/// `|E(t) − E(0)| / scale` on a logarithmic axis of its own. Each panel's
/// legend sits in a strip above it, off the data.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `(θ1, θ2, ω1, ω2)` at each time, rad and rad/s.
    pub state: Vec<[f64; 4]>,
    /// `(kinetic, potential, total)` energy at each time, J.
    pub energy: Vec<[f64; 3]>,
    /// The scale the energy error is relative to (|E(0)|, or the depth of
    /// the potential well when E(0) is near zero), J.
    pub energy_scale: f64,
    /// The title.
    pub title: String,
}

/// The smallest relative error drawn (round-off level).
const FLOOR: f64 = 1e-17;

/// Margins and label areas of a panel, px.
const LEFT: u32 = 80;
const RIGHT: u32 = 24;

/// The chart of a panel over the ranges `X` × `Y`.
type Panel<'a, DB, X, Y> = ChartContext<
    'a,
    DB,
    Cartesian2d<<X as AsRangedCoord>::CoordDescType, <Y as AsRangedCoord>::CoordDescType>,
>;

/// A panel's chart with room above it for the legend `entries`.
fn panel<'a, DB: DrawingBackend, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a DrawingArea<DB, Shift>,
    theme: &Theme,
    entries: &[Entry],
    bottom: u32,
    x: X,
    y: Y,
) -> Result<Panel<'a, DB, X, Y>, PlotError> {
    let (w, _) = area.dim_in_pixel();
    let strip = legend::strip_height(
        area,
        theme,
        entries,
        w.saturating_sub(LEFT + RIGHT + 8) as i32,
    )?;
    ChartBuilder::on(area)
        .margin(8)
        .margin_top(6 + strip)
        .margin_right(RIGHT)
        .x_label_area_size(bottom)
        .y_label_area_size(LEFT)
        .build_cartesian_2d(x, y)
        .draw_err()
}

impl Figure for TimeSeries {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.t.len();
        if n < 2 || self.state.len() != n || self.energy.len() != n {
            return Err(PlotError::NoData(
                "time series need at least two samples of state and energy".into(),
            ));
        }
        let rest = titled(area, theme, &self.title)?;
        let panels = rest.split_evenly((4, 1));
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let lw = theme.line_width.max(1);
        let fx = lin(t0..t1, X_TICKS);

        let pairs: [(&str, [(usize, &str); 2]); 2] = [
            ("angle (rad)", [(0, "θ1"), (1, "θ2")]),
            ("angular velocity (rad/s)", [(2, "ω1"), (3, "ω2")]),
        ];
        for (p, (ylabel, comps)) in pairs.iter().enumerate() {
            let (lo, hi) = bounds(
                self.state
                    .iter()
                    .flat_map(|s| [s[comps[0].0], s[comps[1].0]]),
                0.05,
            )
            .ok_or_else(|| PlotError::NoData("no finite state values".into()))?;
            let entries: Vec<Entry> = comps
                .iter()
                .enumerate()
                .map(|(k, (_, name))| Entry::new(*name, Key::Line(theme.color(k), 3)))
                .collect();
            let mut chart = panel(&panels[p], theme, &entries, 26, t0..t1, lo..hi)?;
            let fy = lin(lo..hi, Y_TICKS);
            mesh!(chart, theme, "", *ylabel, &fx, &fy)
                .draw()
                .draw_err()?;
            for (k, (i, _)) in comps.iter().enumerate() {
                chart
                    .draw_series(LineSeries::new(
                        self.t.iter().zip(&self.state).map(|(t, s)| (*t, s[*i])),
                        theme.color(k).stroke_width(lw),
                    ))
                    .draw_err()?;
            }
            legend::above(
                &panels[p],
                theme,
                &entries,
                chart.plotting_area().get_pixel_range(),
            )?;
        }

        // Energies.
        let (lo, hi) = bounds(self.energy.iter().flatten().copied(), 0.05)
            .ok_or_else(|| PlotError::NoData("no finite energies".into()))?;
        let names = ["kinetic T", "potential V", "total E = T + V"];
        let entries: Vec<Entry> = names
            .iter()
            .enumerate()
            .map(|(k, name)| Entry::new(*name, Key::Line(theme.color(k + 2), 3)))
            .collect();
        let mut chart = panel(&panels[2], theme, &entries, 26, t0..t1, lo..hi)?;
        let fy = lin(lo..hi, Y_TICKS);
        mesh!(chart, theme, "", "energy (J)", &fx, &fy)
            .draw()
            .draw_err()?;
        for k in 0..3 {
            chart
                .draw_series(LineSeries::new(
                    self.t.iter().zip(&self.energy).map(|(t, e)| (*t, e[k])),
                    theme
                        .color(k + 2)
                        .stroke_width(if k == 2 { lw + 1 } else { lw }),
                ))
                .draw_err()?;
        }
        legend::above(
            &panels[2],
            theme,
            &entries,
            chart.plotting_area().get_pixel_range(),
        )?;

        // Relative energy error, log scale.
        let e0 = self.energy[0][2];
        let scale = if self.energy_scale > 0.0 {
            self.energy_scale
        } else {
            e0.abs().max(1.0)
        };
        let err: Vec<f64> = self
            .energy
            .iter()
            .map(|e| ((e[2] - e0).abs() / scale).max(FLOOR))
            .collect();
        let emax = err.iter().copied().fold(FLOOR, f64::max);
        let top = 10f64.powf((emax.log10() + 0.5).ceil()).max(1e-14);
        let c = theme.color(1);
        let entries = [Entry::new(
            format!(
                "|E(t) − E(0)| / {} (max {})",
                if (self.energy_scale - e0.abs()).abs() <= 1e-12 * scale {
                    "|E(0)|"
                } else {
                    "well depth G1 + G2"
                },
                sci(emax, 2)
            ),
            Key::Line(c, 3),
        )];
        let mut chart = panel(
            &panels[3],
            theme,
            &entries,
            50,
            t0..t1,
            (FLOOR..top).log_scale(),
        )?;
        mesh!(
            chart,
            theme,
            "time (s)",
            "relative energy error",
            &fx,
            &log_label
        )
        .draw()
        .draw_err()?;
        chart
            .draw_series(LineSeries::new(
                self.t.iter().copied().zip(err.iter().copied()),
                c.stroke_width(lw),
            ))
            .draw_err()?;
        legend::above(
            &panels[3],
            theme,
            &entries,
            chart.plotting_area().get_pixel_range(),
        )?;
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, 1000)
    }
}
