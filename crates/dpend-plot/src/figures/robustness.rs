//! The success rates of a controller under stresses (model error, noise,
//! delay): one horizontal bar per stress level, grouped by stress.

use super::{text, titled};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One bar: a stress level and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessBar {
    /// The label, e.g. `model error ±25 %`.
    pub label: String,
    /// The stress group (one colour per group).
    pub group: usize,
    /// Successful runs.
    pub successes: usize,
    /// Runs.
    pub runs: usize,
}

/// Success rates, top to bottom in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessPlot {
    /// The bars.
    pub bars: Vec<RobustnessBar>,
    /// The title.
    pub title: String,
}

impl Figure for RobustnessPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        if self.bars.is_empty() || self.bars.iter().any(|b| b.runs == 0) {
            return Err(PlotError::NoData("no stress levels with runs".into()));
        }
        let n = self.bars.len() as f64;
        let rest = titled(area, theme, &self.title)?;
        // Room on the left for the longest label.
        let longest = self
            .bars
            .iter()
            .map(|b| b.label.chars().count())
            .max()
            .unwrap_or(8);
        let left = (longest as u32 * theme.label_size * 55 / 100 + 24).clamp(90, 360);
        let mut chart = ChartBuilder::on(&rest)
            .margin(12)
            .margin_right(70)
            .x_label_area_size(50)
            .y_label_area_size(left)
            .build_cartesian_2d(0.0..100.0, 0.0..n)
            .draw_err()?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .y_labels(0)
            .x_labels(6)
            .x_desc("success rate (%)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .axis_desc_style(text(theme, theme.label_size))
            .label_style(text(theme, theme.tick_size))
            .light_line_style(theme.background)
            .bold_line_style(theme.grid)
            .axis_style(theme.foreground)
            .draw()
            .draw_err()?;
        for (i, b) in self.bars.iter().enumerate() {
            let rate = 100.0 * b.successes as f64 / b.runs as f64;
            // Row i from the top: y from n − i − 1 to n − i, the bar in its middle.
            let (y0, y1) = (n - i as f64 - 0.82, n - i as f64 - 0.18);
            let c = theme.color(b.group);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y0), (rate, y1)],
                    c.filled(),
                )))
                .draw_err()?;
            let (px, py) = chart.backend_coord(&(rate, 0.5 * (y0 + y1)));
            let (lx, _) = chart.backend_coord(&(0.0, 0.0));
            let style = text(theme, theme.tick_size).pos(Pos::new(HPos::Left, VPos::Center));
            area.draw_text(&format!("{}/{}", b.successes, b.runs), &style, (px + 6, py))
                .draw_err()?;
            let style = text(theme, theme.label_size).pos(Pos::new(HPos::Right, VPos::Center));
            area.draw_text(&b.label, &style, (lx - 10, py)).draw_err()?;
        }
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, (140 + 46 * self.bars.len() as u32).min(2000))
    }
}
