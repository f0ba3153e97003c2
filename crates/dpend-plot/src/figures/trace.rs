//! The path of the bobs (the paper's Figures 1 and 2).

use super::colorbar::ColorBar;
use super::legend::{self, Entry, Key, Occupancy};
use super::{lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;

/// The trace of the outer bob (and optionally the inner one), coloured by
/// time, with the circle of radius `l1 + l2` that bounds it and the pivot.
///
/// The axes have equal scales and reach at least ±1.1 (l1 + l2) in each
/// direction; [`Trace::draw_mapped`] returns the exact pixel mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Positions of the outer bob (the tip of link 2), m.
    pub tip: Vec<[f64; 2]>,
    /// Positions of the inner bob (the elbow), m, to draw it too.
    pub elbow: Option<Vec<[f64; 2]>>,
    /// Link lengths `l1`, `l2`, m.
    pub l: [f64; 2],
    /// The title.
    pub title: String,
}

/// Where data coordinates land in the picture.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    /// Pixel columns of the plotting area.
    pub px: Range<i32>,
    /// Pixel rows of the plotting area (top to bottom).
    pub py: Range<i32>,
    /// Data range along x (left to right), m.
    pub x: (f64, f64),
    /// Data range along y (bottom to top), m.
    pub y: (f64, f64),
}

impl Mapping {
    /// The pixel `(column, row)` of the point `(x, y)`.
    pub fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = (y - self.y.0) / (self.y.1 - self.y.0);
        (
            self.px.start as f64 + fx * (self.px.end - self.px.start) as f64,
            self.py.end as f64 - fy * (self.py.end - self.py.start) as f64,
        )
    }

    /// Pixels per metre along x and y.
    pub fn scale(&self) -> (f64, f64) {
        (
            (self.px.end - self.px.start) as f64 / (self.x.1 - self.x.0),
            (self.py.end - self.py.start) as f64 / (self.y.1 - self.y.0),
        )
    }
}

const X_LABELS: u32 = 50;
const Y_LABELS: u32 = 65;

impl Trace {
    /// Draw, and say where the data went.
    ///
    /// # Errors
    /// As [`Figure::draw`].
    pub fn draw_mapped<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<Mapping, PlotError> {
        if self.tip.is_empty() || self.t.len() != self.tip.len() {
            return Err(PlotError::NoData(
                "the trace needs as many times as positions, at least one".into(),
            ));
        }
        let reach = self.l[0] + self.l[1];
        if !(reach.is_finite() && reach > 0.0) {
            return Err(PlotError::NoData(format!("link lengths {:?}", self.l)));
        }
        let rest = titled(area, theme, &self.title)?;
        let (w, _) = rest.dim_in_pixel();
        let t0 = self.t[0];
        let span = (self.t[self.t.len() - 1] - t0).max(f64::MIN_POSITIVE);
        let colorbar = ColorBar {
            lo: t0,
            hi: t0 + span,
            log: false,
            label: "time (s)",
            top_label: None,
        };
        let bar_w = colorbar.width(&rest, theme)?;
        let (plot, bar) = rest.split_horizontally(w.saturating_sub(bar_w));
        let build = |xr: Range<f64>, yr: Range<f64>| {
            ChartBuilder::on(&plot)
                .margin(10)
                .x_label_area_size(X_LABELS)
                .y_label_area_size(Y_LABELS)
                .build_cartesian_2d(xr, yr)
        };
        let half = 1.1 * reach;
        let probe = build(-half..half, -half..half).draw_err()?;
        let (pxr, pyr) = probe.plotting_area().get_pixel_range();
        drop(probe);
        let (pw, ph) = (
            (pxr.end - pxr.start).max(1) as f64,
            (pyr.end - pyr.start).max(1) as f64,
        );
        let per_px = (2.0 * half / pw).max(2.0 * half / ph);
        let (hx, hy) = (0.5 * per_px * pw, 0.5 * per_px * ph);
        let mut chart = build(-hx..hx, -hy..hy).draw_err()?;
        let (fx, fy) = (lin(-hx..hx, X_TICKS), lin(-hy..hy, Y_TICKS));
        mesh!(chart, theme, "x (m)", "y (m)", &fx, &fy)
            .draw()
            .draw_err()?;

        // The reachable circle and the pivot.
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 360.0;
                (reach * a.cos(), reach * a.sin())
            })
            .collect();
        chart
            .draw_series(DashedLineSeries::new(
                circle.iter().copied(),
                6,
                5,
                theme.reference.stroke_width(1),
            ))
            .draw_err()?;

        let several = self.elbow.is_some();
        let mut occ = Occupancy::of(&chart);
        if let Some(elbow) = &self.elbow {
            let series = self.colored(elbow, t0, span, theme, 0.45, 1);
            for (pts, c) in series {
                occ.add_series(&chart, pts.iter().copied());
                chart.draw_series(LineSeries::new(pts, c)).draw_err()?;
            }
        }
        let series = self.colored(&self.tip, t0, span, theme, 1.0, theme.line_width.max(1));
        for (pts, c) in series {
            occ.add_series(&chart, pts.iter().copied());
            chart.draw_series(LineSeries::new(pts, c)).draw_err()?;
        }
        chart
            .draw_series(std::iter::once(Circle::new(
                (0.0, 0.0),
                4,
                theme.pivot.filled(),
            )))
            .draw_err()?;
        if several {
            occ.add_series(&chart, circle.iter().copied());
            let mid = theme.sequential(0.5);
            legend::inside(
                &plot,
                theme,
                &[
                    Entry::new("inner bob (elbow)", Key::Line(mid, 1)),
                    Entry::new("outer bob (tip)", Key::Line(mid, 3)),
                    Entry::new(
                        "reachable circle r = l1 + l2",
                        Key::Dashed(theme.reference, 1),
                    ),
                ],
                &occ,
            )?;
        }
        let (px, py) = chart.plotting_area().get_pixel_range();
        let mapping = Mapping {
            px,
            py,
            x: (-hx, hx),
            y: (-hy, hy),
        };
        drop(chart);

        // The colour bar: time.
        let (bx, _) = bar.get_pixel_range();
        colorbar.draw(&rest, theme, bx, mapping.py.clone())?;
        Ok(mapping)
    }

    /// The path cut into pieces of one colour each (by time).
    fn colored(
        &self,
        pts: &[[f64; 2]],
        t0: f64,
        span: f64,
        theme: &Theme,
        alpha: f64,
        width: u32,
    ) -> Vec<(Vec<(f64, f64)>, ShapeStyle)> {
        let n = pts.len().min(self.t.len());
        let pieces = 160.min(n.max(1));
        let mut out = Vec::with_capacity(pieces);
        for k in 0..pieces {
            let a = k * n / pieces;
            let b = ((k + 1) * n / pieces + 1).min(n);
            if b <= a {
                continue;
            }
            let tm = self.t[(a + b - 1) / 2];
            let color = theme.sequential((tm - t0) / span);
            let style = if alpha < 1.0 {
                color.mix(alpha).stroke_width(width)
            } else {
                color.stroke_width(width)
            };
            out.push((
                pts[a..b]
                    .iter()
                    .filter(|p| p[0].is_finite() && p[1].is_finite())
                    .map(|p| (p[0], p[1]))
                    .collect(),
                style,
            ));
        }
        out
    }
}

impl Figure for Trace {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        self.draw_mapped(area, theme).map(|_| ())
    }

    fn default_size(&self) -> (u32, u32) {
        (760, 700)
    }
}
