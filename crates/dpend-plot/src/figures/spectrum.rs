//! The power spectrum of an angle.

use super::legend::{self, Entry, Key, Occupancy};
use super::{lin, mesh, text, titled, X_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use crate::ticks::{log_label, num};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Power against frequency on a logarithmic axis, with the strongest peaks
/// marked and the small-angle normal-mode frequencies as reference lines.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumPlot {
    /// Bin frequencies, Hz.
    pub freq: Vec<f64>,
    /// Power per bin (the signal's variance summed over bins), rad².
    pub power: Vec<f64>,
    /// Peaks `(frequency, power)` to mark.
    pub peaks: Vec<(f64, f64)>,
    /// Reference frequencies (the small-angle normal modes), Hz.
    pub modes: Vec<f64>,
    /// The signal's name, e.g. `θ1`.
    pub signal: String,
    /// Highest frequency shown, Hz (`None`: where 99.9 % of the power lies, at least 3 modes' worth).
    pub f_max: Option<f64>,
    /// The title.
    pub title: String,
}

impl Figure for SpectrumPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.freq.len().min(self.power.len());
        if n < 4 {
            return Err(PlotError::NoData(
                "the spectrum has fewer than 4 bins".into(),
            ));
        }
        let total: f64 = self.power[..n].iter().sum();
        let f_max = self.f_max.unwrap_or_else(|| {
            let mut acc = 0.0;
            let mut f = self.freq[n - 1];
            for k in 0..n {
                acc += self.power[k];
                if acc >= 0.999 * total {
                    f = self.freq[k];
                    break;
                }
            }
            let m = self.modes.iter().copied().fold(0.0, f64::max);
            (f * 1.5)
                .max(m * 1.6)
                .min(self.freq[n - 1])
                .max(self.freq[3])
        });
        let shown: Vec<(f64, f64)> = (1..n)
            .filter(|&k| self.freq[k] <= f_max)
            .map(|k| (self.freq[k], self.power[k]))
            .collect();
        let pmax = shown.iter().map(|p| p.1).fold(0.0, f64::max);
        if !(pmax > 0.0 && pmax.is_finite()) {
            return Err(PlotError::NoData("the spectrum has no power".into()));
        }
        let top = 10f64.powf((pmax.log10() + 0.5).ceil());
        let bottom = top * 1e-12;
        let rest = titled(area, theme, &self.title)?;
        let mut chart = ChartBuilder::on(&rest)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..f_max, (bottom..top).log_scale())
            .draw_err()?;
        let ydesc = format!("power of {} (rad² per bin)", self.signal);
        let fx = lin(0.0..f_max, X_TICKS);
        mesh!(
            chart,
            theme,
            "frequency (Hz)",
            ydesc.as_str(),
            &fx,
            &log_label
        )
        .draw()
        .draw_err()?;
        let mut occ = Occupancy::of(&chart);
        let mut entries = Vec::new();
        let modes: Vec<f64> = self
            .modes
            .iter()
            .copied()
            .filter(|f| f.is_finite() && *f <= f_max)
            .collect();
        for f in &modes {
            // Labels keep off the mode lines too.
            occ.add_series(&chart, [(*f, bottom), (*f, top)]);
            chart
                .draw_series(DashedLineSeries::new(
                    [(*f, bottom), (*f, top)],
                    6,
                    5,
                    theme.reference.stroke_width(1),
                ))
                .draw_err()?;
        }
        if !modes.is_empty() {
            entries.push(Entry::new(
                "small-angle normal modes",
                Key::Dashed(theme.reference, 1),
            ));
        }
        let c = theme.color(0);
        let line: Vec<(f64, f64)> = shown.iter().map(|&(f, p)| (f, p.max(bottom))).collect();
        chart
            .draw_series(LineSeries::new(
                line.iter().copied(),
                c.stroke_width(theme.line_width.max(1)),
            ))
            .draw_err()?;
        occ.add_series(&chart, line.iter().copied());
        entries.push(Entry::new(
            format!("power spectrum of {} (Hann window)", self.signal),
            Key::Line(c, 3),
        ));

        // The peaks: a dot and its frequency, placed inside the plot where
        // it covers the least (above the dot, else beside it).
        let c = theme.color(1);
        let style = text(theme, theme.tick_size);
        let fs = theme.tick_size as i32;
        let (px, py) = occ.area();
        let peaks: Vec<(f64, f64)> = self
            .peaks
            .iter()
            .copied()
            .filter(|p| p.0 <= f_max && p.1 > 0.0 && p.1.is_finite())
            .collect();
        for (f, p) in &peaks {
            chart
                .draw_series(std::iter::once(Circle::new((*f, *p), 4, c.filled())))
                .draw_err()?;
            let (x, y) = chart.backend_coord(&(*f, *p));
            occ.add_box((x - 5, y - 5), (x + 5, y + 5));
        }
        let (bx, by) = rest.get_base_pixel();
        for (f, p) in &peaks {
            let label = format!("{} Hz", num(*f, 3));
            let (tw, _) = rest.estimate_text_size(&label, &style).draw_err()?;
            let tw = tw as i32;
            let (x, y) = chart.backend_coord(&(*f, *p));
            // Top-left corners of the candidate boxes: above, right, left, below.
            let candidates = [
                (x - tw / 2, y - 8 - fs),
                (x + 8, y - fs / 2),
                (x - 8 - tw, y - fs / 2),
                (x - tw / 2, y + 8),
            ];
            let fits = |&(lx, ly): &(i32, i32)| {
                lx >= px.start + 2
                    && lx + tw <= px.end - 2
                    && ly >= py.start + 2
                    && ly + fs <= py.end - 2
            };
            let best = candidates
                .iter()
                .filter(|c| fits(c))
                .min_by_key(|&&(lx, ly)| occ.count((lx, ly), (lx + tw, ly + fs)))
                .copied()
                .unwrap_or((
                    (x - tw / 2).clamp(px.start + 2, (px.end - 2 - tw).max(px.start + 2)),
                    (y - 8 - fs).clamp(py.start + 2, (py.end - 2 - fs).max(py.start + 2)),
                ));
            occ.add_box(best, (best.0 + tw, best.1 + fs));
            rest.draw(&Text::new(
                label,
                (best.0 - bx, best.1 + fs / 2 - by),
                style.clone().pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .draw_err()?;
        }
        legend::inside(&rest, theme, &entries, &occ)?;
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (900, 600)
    }
}
