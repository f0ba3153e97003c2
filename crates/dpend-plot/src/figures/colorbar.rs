//! The colour bar beside a map or a trace: the sequential colour map from
//! the lowest value (bottom) to the highest (top), ticks outside its right
//! edge with a gap before their labels, linear or logarithmic (ticks at
//! 10ᵏ), and optionally a labelled swatch for the top colour.

use super::text;
use crate::error::{DrawResult, PlotError};
use crate::theme::Theme;
use crate::ticks::{ten_to, Linear};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;

/// A colour bar.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ColorBar<'a> {
    /// The value of the bottom and the top colour; log10 of the values for
    /// a logarithmic bar.
    pub lo: f64,
    pub hi: f64,
    /// Logarithmic: `lo` and `hi` are exponents, ticks are labelled 10ᵏ.
    pub log: bool,
    /// What the colour means, with its unit (written along the bar).
    pub label: &'a str,
    /// A name for the top colour, shown with a swatch above the bar.
    pub top_label: Option<&'a str>,
}

/// The bar's width, px.
const BAR: i32 = 18;
/// Left margin before the bar, px.
const LEFT: i32 = 12;
/// Tick length and the gap between a tick and its label, px.
const TICK: i32 = 5;
const GAP: i32 = 5;

impl ColorBar<'_> {
    /// `(position in [0, 1] from the bottom, label, major)` of each tick.
    fn ticks(&self) -> Vec<(f64, String, bool)> {
        let span = self.hi - self.lo;
        if !(span.is_finite() && span > 0.0) {
            return vec![(0.5, crate::ticks::num(self.lo, 3), true)];
        }
        let at = |v: f64| (v - self.lo) / span;
        if self.log {
            let (k0, k1) = (self.lo.ceil() as i32, self.hi.floor() as i32);
            let count = (k1 - k0 + 1).max(0);
            let step = ((count + 6) / 7).max(1);
            let mut out: Vec<(f64, String, bool)> = (k0..=k1)
                .filter(|k| k.rem_euclid(step) == 0)
                .map(|k| (at(k as f64), ten_to(k), true))
                .collect();
            if count <= 6 {
                // Minor ticks at 2…9 × 10ᵏ.
                for k in (k0 - 1)..=k1 {
                    for m in 2..10 {
                        let v = k as f64 + (m as f64).log10();
                        if v > self.lo && v < self.hi {
                            out.push((at(v), String::new(), false));
                        }
                    }
                }
            }
            if out.iter().filter(|t| t.2).count() < 2 {
                // Less than a decade: label the ends.
                let end = |e: f64| crate::ticks::power_label(10f64.powf(e));
                out.push((0.0, end(self.lo), true));
                out.push((1.0, end(self.hi), true));
            }
            out
        } else {
            let n = 6;
            let fmt = Linear::new(self.lo..self.hi, n);
            RangedCoordf64::from(self.lo..self.hi)
                .key_points(n)
                .into_iter()
                .map(|v| (at(v), fmt.label(&v), true))
                .collect()
        }
    }

    /// The width of the bar, its ticks and their labels, px.
    fn base_width<DB: DrawingBackend>(
        &self,
        canvas: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<i32, PlotError> {
        let style = text(theme, theme.tick_size);
        let mut w = 0;
        for (_, s, _) in self.ticks() {
            w = w.max(canvas.estimate_text_size(&s, &style).draw_err()?.0 as i32);
        }
        Ok(LEFT + BAR + TICK + GAP + w + 10 + theme.label_size as i32 + 8)
    }

    /// The width the bar, its ticks and labels need, px.
    pub(crate) fn width<DB: DrawingBackend>(
        &self,
        canvas: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<u32, PlotError> {
        Ok(self.base_width(canvas, theme)? as u32)
    }

    /// The height above the bar that the top label needs, px (0 without one).
    pub(crate) fn head_height(&self, theme: &Theme) -> u32 {
        match self.top_label {
            Some(_) => theme.tick_size + 16,
            None => 0,
        }
    }

    /// Draw the bar at the left of the column of absolute pixel columns
    /// `x`, spanning the absolute pixel rows `y` (the plot's height), onto
    /// `canvas`, an area that holds the column and the plot (plotters clips
    /// shapes to the area they are drawn on; the top label may reach left
    /// of the column).
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        canvas: &DrawingArea<DB, Shift>,
        theme: &Theme,
        x: Range<i32>,
        y: Range<i32>,
    ) -> Result<(), PlotError> {
        let (bx, by) = canvas.get_base_pixel();
        let x0 = x.start + LEFT - bx;
        let x1 = x0 + BAR;
        let (top, bottom) = (y.start - by, y.end - by);
        let h = (bottom - top).max(1);
        // The gradient, one band per pixel row.
        for r in 0..h {
            let s = 1.0 - (r as f64 + 0.5) / h as f64;
            canvas
                .draw(&Rectangle::new(
                    [(x0, top + r), (x1, top + r + 1)],
                    theme.sequential(s).filled(),
                ))
                .draw_err()?;
        }
        canvas
            .draw(&Rectangle::new(
                [(x0, top), (x1, bottom)],
                theme.foreground.stroke_width(1),
            ))
            .draw_err()?;
        let style = text(theme, theme.tick_size);
        let mut label_right = x1 + TICK + GAP;
        for (f, s, major) in self.ticks() {
            let ty = bottom - (f * h as f64).round() as i32;
            let len = if major { TICK } else { TICK - 2 };
            canvas
                .draw(&PathElement::new(
                    vec![(x1, ty), (x1 + len, ty)],
                    theme.foreground.stroke_width(1),
                ))
                .draw_err()?;
            if !s.is_empty() {
                let w = canvas.estimate_text_size(&s, &style).draw_err()?.0 as i32;
                label_right = label_right.max(x1 + TICK + GAP + w);
                canvas
                    .draw(&Text::new(
                        s,
                        (x1 + TICK + GAP, ty),
                        style.pos(Pos::new(HPos::Left, VPos::Center)),
                    ))
                    .draw_err()?;
            }
        }
        // The quantity, reading upwards, right of the labels.
        canvas
            .draw(&Text::new(
                self.label.to_string(),
                (label_right + 10, (top + bottom) / 2),
                text(theme, theme.label_size)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .draw_err()?;
        if let Some(name) = self.top_label {
            // A swatch of the top colour and its name on one line just
            // above the bar, ending at the column's right edge (the text
            // may reach left over the empty margin above the plot).
            let fs = theme.tick_size as i32;
            let tw = canvas.estimate_text_size(name, &style).draw_err()?.0 as i32;
            let right = x.end - bx - 6;
            let tx = (right - tw).min(x1 + GAP);
            let (sx1, sy) = (tx - GAP, top - 8 - fs / 2);
            let sx0 = sx1 - BAR;
            for st in [
                theme.sequential(1.0).filled(),
                theme.foreground.stroke_width(1),
            ] {
                canvas
                    .draw(&Rectangle::new(
                        [(sx0, sy - fs / 2), (sx1, sy + fs / 2 + 1)],
                        st,
                    ))
                    .draw_err()?;
            }
            canvas
                .draw(&Text::new(
                    name.to_string(),
                    (tx, sy),
                    style.pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .draw_err()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bar(lo: f64, hi: f64, log: bool) -> ColorBar<'static> {
        ColorBar {
            lo,
            hi,
            log,
            label: "",
            top_label: None,
        }
    }

    #[test]
    fn log_ticks_are_powers_of_ten_at_their_place() {
        let t = bar(-15.5, -3.2, true).ticks();
        let major: Vec<_> = t.iter().filter(|t| t.2).collect();
        assert!(major.len() >= 4 && major.len() <= 7, "{major:?}");
        for (f, s, _) in &major {
            assert!(s.starts_with("10⁻"), "{s}");
            // The exponent read back from the label sits at its place.
            let k: String = s
                .chars()
                .skip(2)
                .map(|c| match c {
                    '⁻' => '-',
                    c => char::from(
                        b'0' + "⁰¹²³⁴⁵⁶⁷⁸⁹".chars().position(|d| d == c).unwrap_or(0) as u8,
                    ),
                })
                .collect();
            let k: f64 = k.parse().unwrap_or(f64::NAN);
            assert!((f - (k + 15.5) / 12.3).abs() < 1e-12, "{s} at {f}");
        }
        // Few decades: minor ticks too.
        let t = bar(-3.0, 0.0, true).ticks();
        assert_eq!(t.iter().filter(|t| t.2).count(), 4);
        assert_eq!(t.iter().filter(|t| !t.2).count(), 24);
    }

    #[test]
    fn linear_ticks_have_one_format() {
        let t = bar(0.0, 10.0, false).ticks();
        let labels: Vec<_> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0", "2", "4", "6", "8", "10"]);
        let t = bar(-1.0, 1.0, false).ticks();
        let labels: Vec<_> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["−1.0", "−0.5", "0.0", "0.5", "1.0"]);
        assert!(t.iter().all(|t| !t.1.contains('-')));
    }
}
