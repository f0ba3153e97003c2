//! Poincaré sections: one orbit, or a fixed-energy map coloured by orbit.

use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The projected crossings of a Poincaré section, one colour per orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct PoincarePlot {
    /// `(orbit id, projected point)` of every crossing.
    pub points: Vec<(usize, [f64; 2])>,
    /// The horizontal axis label, with its unit.
    pub x_label: String,
    /// The vertical axis label, with its unit.
    pub y_label: String,
    /// The title.
    pub title: String,
    /// Periodic orbits' points on the section, drawn on top: `(point,
    /// elliptic)` — elliptic ones (centres of islands) as open circles,
    /// the others (saddles) as crosses.
    pub fixed_points: Vec<([f64; 2], bool)>,
}

impl Figure for PoincarePlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        if self.points.is_empty() {
            return Err(PlotError::NoData(
                "no crossings of the section (a longer run, or another section?)".into(),
            ));
        }
        let xs = self
            .points
            .iter()
            .map(|p| p.1)
            .chain(self.fixed_points.iter().map(|f| f.0));
        let (x0, x1) = bounds(xs.clone().map(|p| p[0]), 0.04)
            .ok_or_else(|| PlotError::NoData("no finite points".into()))?;
        let (y0, y1) = bounds(xs.map(|p| p[1]), 0.04)
            .ok_or_else(|| PlotError::NoData("no finite points".into()))?;
        let rest = titled(area, theme, &self.title)?;
        let mut chart = ChartBuilder::on(&rest)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .draw_err()?;
        let (fx, fy) = (lin(x0..x1, X_TICKS), lin(y0..y1, Y_TICKS));
        mesh!(
            chart,
            theme,
            self.x_label.as_str(),
            self.y_label.as_str(),
            &fx,
            &fy
        )
        .draw()
        .draw_err()?;
        let mut ids: Vec<usize> = self.points.iter().map(|p| p.0).collect();
        ids.sort_unstable();
        ids.dedup();
        let n = ids.len();
        let radius = if self.points.len() > 20_000 { 1 } else { 2 };
        chart
            .draw_series(self.points.iter().map(|(o, p)| {
                let k = ids.binary_search(o).unwrap_or(0);
                Circle::new((p[0], p[1]), radius, theme.distinct(k, n).filled())
            }))
            .draw_err()?;
        if !self.fixed_points.is_empty() {
            let ink = RGBColor(20, 20, 20);
            let halo = WHITE.stroke_width(7);
            let elliptic: Vec<[f64; 2]> = self
                .fixed_points
                .iter()
                .filter(|f| f.1)
                .map(|f| f.0)
                .collect();
            let saddles: Vec<[f64; 2]> = self
                .fixed_points
                .iter()
                .filter(|f| !f.1)
                .map(|f| f.0)
                .collect();
            // A white halo under each marker keeps it readable on the dots.
            chart
                .draw_series(elliptic.iter().map(|p| Circle::new((p[0], p[1]), 7, halo)))
                .draw_err()?;
            chart
                .draw_series(
                    elliptic
                        .iter()
                        .map(|p| Circle::new((p[0], p[1]), 7, ink.stroke_width(3))),
                )
                .draw_err()?
                .label(format!("elliptic periodic orbit ({})", elliptic.len()))
                .legend(move |(x, y)| Circle::new((x, y), 6, ink.stroke_width(3)));
            chart
                .draw_series(saddles.iter().map(|p| Cross::new((p[0], p[1]), 8, halo)))
                .draw_err()?;
            let red = RGBColor(200, 30, 30);
            chart
                .draw_series(
                    saddles
                        .iter()
                        .map(|p| Cross::new((p[0], p[1]), 8, red.stroke_width(3))),
                )
                .draw_err()?
                .label(format!("hyperbolic periodic orbit ({})", saddles.len()))
                .legend(move |(x, y)| Cross::new((x, y), 6, red.stroke_width(3)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(120, 120, 120))
                .label_font(super::text(theme, theme.tick_size))
                .draw()
                .draw_err()?;
        }
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (800, 700)
    }
}
