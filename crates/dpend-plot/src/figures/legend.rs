//! Legends that do not cover the data: inside the plot in its emptiest
//! corner, or in a strip above it.

use super::text;
use crate::error::{DrawResult, PlotError};
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;

/// What stands before a legend label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Key {
    /// A line of the colour and width.
    Line(RGBColor, u32),
    /// A dashed line.
    Dashed(RGBColor, u32),
    /// A filled patch (shaded regions).
    Patch(RGBAColor),
}

/// One legend line.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Entry {
    pub label: String,
    pub key: Key,
}

impl Entry {
    pub(crate) fn new(label: impl Into<String>, key: Key) -> Self {
        Self {
            label: label.into(),
            key,
        }
    }
}

/// Which pixels of a plotting area hold data, on a coarse grid (cells of
/// `CELL` px), to find a place for a legend or a label.
#[derive(Debug, Clone)]
pub(crate) struct Occupancy {
    x: Range<i32>,
    y: Range<i32>,
    cols: usize,
    rows: usize,
    cells: Vec<u16>,
}

const CELL: i32 = 3;

impl Occupancy {
    /// An empty area of absolute pixel ranges `x` × `y`.
    pub(crate) fn new(x: Range<i32>, y: Range<i32>) -> Self {
        let cols = ((x.end - x.start).max(1) / CELL + 1) as usize;
        let rows = ((y.end - y.start).max(1) / CELL + 1) as usize;
        Self {
            x,
            y,
            cols,
            rows,
            cells: vec![0; cols * rows],
        }
    }

    /// The plotting area of `chart`.
    pub(crate) fn of<DB: DrawingBackend, X: Ranged, Y: Ranged>(
        chart: &ChartContext<'_, DB, Cartesian2d<X, Y>>,
    ) -> Self {
        let (x, y) = chart.plotting_area().get_pixel_range();
        Self::new(x, y)
    }

    fn mark(&mut self, (x, y): (i32, i32)) {
        if self.x.contains(&x) && self.y.contains(&y) {
            let c = ((x - self.x.start) / CELL) as usize;
            let r = ((y - self.y.start) / CELL) as usize;
            let i = r * self.cols + c;
            self.cells[i] = self.cells[i].saturating_add(1);
        }
    }

    /// Mark a polyline given in pixels (its segments walked in steps of a
    /// cell).
    pub(crate) fn add_path(&mut self, pts: impl IntoIterator<Item = (i32, i32)>) {
        let mut prev: Option<(i32, i32)> = None;
        for p in pts {
            match prev {
                None => self.mark(p),
                Some(q) => {
                    let (dx, dy) = (p.0 - q.0, p.1 - q.1);
                    let n = (dx.abs().max(dy.abs()) / CELL).clamp(1, 4000);
                    for k in 1..=n {
                        self.mark((q.0 + dx * k / n, q.1 + dy * k / n));
                    }
                }
            }
            prev = Some(p);
        }
    }

    /// Mark a polyline of data points of `chart`; non-finite points break it.
    pub(crate) fn add_series<DB: DrawingBackend, X, Y>(
        &mut self,
        chart: &ChartContext<'_, DB, Cartesian2d<X, Y>>,
        pts: impl IntoIterator<Item = (f64, f64)>,
    ) where
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let mut run = Vec::new();
        for (x, y) in pts {
            if x.is_finite() && y.is_finite() {
                run.push(chart.backend_coord(&(x, y)));
            } else if !run.is_empty() {
                self.add_path(std::mem::take(&mut run));
            }
        }
        self.add_path(run);
    }

    /// Mark every cell of a pixel box `[x0, x1) × [y0, y1)`.
    pub(crate) fn add_box(&mut self, (x0, y0): (i32, i32), (x1, y1): (i32, i32)) {
        let mut y = y0;
        while y < y1 {
            let mut x = x0;
            while x < x1 {
                self.mark((x, y));
                x += CELL;
            }
            y += CELL;
        }
    }

    /// How many marks fall in the pixel box `[x0, x1) × [y0, y1)`.
    pub(crate) fn count(&self, (x0, y0): (i32, i32), (x1, y1): (i32, i32)) -> u64 {
        let cl = |v: i32, r: &Range<i32>, n: usize| {
            (((v - r.start).max(0) / CELL) as usize).min(n.saturating_sub(1))
        };
        if x1 <= self.x.start || y1 <= self.y.start || x0 >= self.x.end || y0 >= self.y.end {
            return 0;
        }
        let (c0, c1) = (cl(x0, &self.x, self.cols), cl(x1 - 1, &self.x, self.cols));
        let (r0, r1) = (cl(y0, &self.y, self.rows), cl(y1 - 1, &self.y, self.rows));
        let mut n = 0u64;
        for r in r0..=r1 {
            for c in c0..=c1 {
                n += u64::from(self.cells[r * self.cols + c]);
            }
        }
        n
    }

    /// The plotting area's pixel ranges.
    pub(crate) fn area(&self) -> (Range<i32>, Range<i32>) {
        (self.x.clone(), self.y.clone())
    }
}

/// A box in absolute pixels: its top-left and bottom-right corners.
pub(crate) type PixelBox = ((i32, i32), (i32, i32));

/// Sizes of a legend's parts, px.
struct Metrics {
    row: i32,
    key: i32,
    gap: i32,
    pad: i32,
}

fn metrics(theme: &Theme) -> Metrics {
    let fs = theme.tick_size as i32;
    Metrics {
        row: fs + 8,
        key: 24,
        gap: 6,
        pad: 6,
    }
}

/// Estimated label widths, px.
fn widths<DB: DrawingBackend>(
    canvas: &DrawingArea<DB, Shift>,
    theme: &Theme,
    entries: &[Entry],
) -> Result<Vec<i32>, PlotError> {
    let style = text(theme, theme.tick_size);
    entries
        .iter()
        .map(|e| {
            canvas
                .estimate_text_size(&e.label, &style)
                .map(|(w, _)| w as i32)
                .draw_err()
        })
        .collect()
}

/// Draw one entry's key and label with the key's left end at `(x, y)`
/// (absolute pixels, `y` the row's middle).
fn draw_entry<DB: DrawingBackend>(
    canvas: &DrawingArea<DB, Shift>,
    theme: &Theme,
    e: &Entry,
    (x, y): (i32, i32),
) -> Result<(), PlotError> {
    let (bx, by) = canvas.get_base_pixel();
    let (x, y) = (x - bx, y - by);
    let m = metrics(theme);
    match e.key {
        Key::Line(c, w) => canvas
            .draw(&PathElement::new(
                vec![(x, y), (x + m.key, y)],
                c.stroke_width(w.max(1)),
            ))
            .draw_err()?,
        Key::Dashed(c, w) => {
            for (a, b) in [(0, 7), (11, 18), (22, m.key)] {
                canvas
                    .draw(&PathElement::new(
                        vec![(x + a, y), (x + b, y)],
                        c.stroke_width(w.max(1)),
                    ))
                    .draw_err()?;
            }
        }
        Key::Patch(c) => canvas
            .draw(&Rectangle::new(
                [(x, y - 6), (x + m.key, y + 6)],
                c.filled(),
            ))
            .draw_err()?,
    }
    canvas
        .draw(&Text::new(
            e.label.clone(),
            (x + m.key + m.gap, y),
            text(theme, theme.tick_size).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .draw_err()
}

/// A boxed legend, one entry a row, in the corner of the plotting area
/// that covers the fewest marks of `occ` (upper right, upper left, lower
/// right, lower left, top and bottom centre, in that order of preference
/// among equals). Returns the box, absolute pixels.
pub(crate) fn inside<DB: DrawingBackend>(
    canvas: &DrawingArea<DB, Shift>,
    theme: &Theme,
    entries: &[Entry],
    occ: &Occupancy,
) -> Result<PixelBox, PlotError> {
    let m = metrics(theme);
    let w = widths(canvas, theme, entries)?;
    let bw = 2 * m.pad + m.key + m.gap + w.iter().copied().max().unwrap_or(0);
    let bh = 2 * m.pad + m.row * entries.len() as i32 - 4;
    let (px, py) = occ.area();
    let inset = 8;
    let (l, r) = (px.start + inset, px.end - inset - bw);
    let (t, b) = (py.start + inset, py.end - inset - bh);
    let cx = (px.start + px.end - bw) / 2;
    let candidates = [(r, t), (l, t), (r, b), (l, b), (cx, t), (cx, b)];
    let best = candidates
        .iter()
        .copied()
        .min_by_key(|&(x, y)| occ.count((x - 3, y - 3), (x + bw + 3, y + bh + 3)))
        .unwrap_or((r, t));
    let (x0, y0) = best;
    let (bx, by) = canvas.get_base_pixel();
    canvas
        .draw(&Rectangle::new(
            [(x0 - bx, y0 - by), (x0 + bw - bx, y0 + bh - by)],
            theme.background.mix(0.9).filled(),
        ))
        .draw_err()?;
    canvas
        .draw(&Rectangle::new(
            [(x0 - bx, y0 - by), (x0 + bw - bx, y0 + bh - by)],
            theme.grid.stroke_width(1),
        ))
        .draw_err()?;
    for (k, e) in entries.iter().enumerate() {
        let y = y0 + m.pad + m.row * k as i32 + (m.row - 4) / 2;
        draw_entry(canvas, theme, e, (x0 + m.pad, y))?;
    }
    Ok(((x0, y0), (x0 + bw, y0 + bh)))
}

/// The rows of a strip legend `width` px wide: entries side by side,
/// wrapped onto as many rows as needed.
fn strip_rows(widths: &[i32], width: i32, m: &Metrics) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut used = 0;
    for (i, w) in widths.iter().enumerate() {
        let need = m.key + m.gap + w + if used > 0 { 18 } else { 0 };
        if used > 0 && used + need > width {
            rows.push(Vec::new());
            used = 0;
        }
        used += m.key + m.gap + w + if used > 0 { 18 } else { 0 };
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
    }
    rows
}

/// The height, px, that [`above`] needs over a plot `width` px wide.
pub(crate) fn strip_height<DB: DrawingBackend>(
    canvas: &DrawingArea<DB, Shift>,
    theme: &Theme,
    entries: &[Entry],
    width: i32,
) -> Result<u32, PlotError> {
    let m = metrics(theme);
    let w = widths(canvas, theme, entries)?;
    Ok((strip_rows(&w, width, &m).len() as i32 * m.row + 2) as u32)
}

/// A legend in a strip just above the plotting area `(px, py)` (absolute
/// pixels), entries side by side, right-aligned, wrapped onto more rows
/// when they do not fit: it never covers data. The chart leaves room for
/// it with a top margin of [`strip_height`].
pub(crate) fn above<DB: DrawingBackend>(
    canvas: &DrawingArea<DB, Shift>,
    theme: &Theme,
    entries: &[Entry],
    (px, py): (Range<i32>, Range<i32>),
) -> Result<(), PlotError> {
    let m = metrics(theme);
    let w = widths(canvas, theme, entries)?;
    let rows = strip_rows(&w, px.end - px.start, &m);
    let n = rows.len() as i32;
    for (r, row) in rows.iter().enumerate() {
        let total: i32 = row
            .iter()
            .enumerate()
            .map(|(j, &i)| m.key + m.gap + w[i] + if j > 0 { 18 } else { 0 })
            .sum();
        let y = py.start - 2 - (n - r as i32) * m.row + m.row / 2;
        let mut x = (px.end - total).max(px.start);
        for (j, &i) in row.iter().enumerate() {
            if j > 0 {
                x += 18;
            }
            draw_entry(canvas, theme, &entries[i], (x, y))?;
            x += m.key + m.gap + w[i];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn occupancy_counts_paths_and_boxes() {
        let mut o = Occupancy::new(0..100, 0..100);
        o.add_path([(0, 0), (99, 99)]);
        assert!(o.count((0, 0), (10, 10)) > 0);
        assert_eq!(
            o.count((60, 0), (100, 30)),
            0,
            "the diagonal misses the corner"
        );
        o.add_box((60, 0), (100, 30));
        assert!(o.count((60, 0), (100, 30)) > 100);
        assert_eq!(o.count((200, 200), (300, 300)), 0);
    }

    /// Where [`inside`] puts a two-entry legend over `occ`, 400 × 300 px.
    fn place(occ: &Occupancy) -> PixelBox {
        crate::theme::ensure_fonts();
        let mut s = String::new();
        let area = SVGBackend::with_string(&mut s, (400, 300)).into_drawing_area();
        let th = Theme::default();
        let entries = [
            Entry::new("one", Key::Line(th.color(0), 3)),
            Entry::new("two", Key::Dashed(th.color(1), 3)),
        ];
        inside(&area, &th, &entries, occ).unwrap_or(((-1, -1), (-1, -1)))
    }

    #[test]
    fn legend_goes_to_the_emptiest_corner_inside_the_plot() {
        // Data over the top half: the legend goes below, in the lower right.
        let mut occ = Occupancy::new(20..380, 10..290);
        occ.add_box((20, 10), (380, 150));
        let ((x0, y0), (x1, y1)) = place(&occ);
        assert!(y0 > 150 && x1 > 300, "({x0}, {y0}) – ({x1}, {y1})");
        assert!(x0 >= 20 && x1 <= 380 && y1 <= 290, "inside the plot");
        assert_eq!(occ.count((x0, y0), (x1, y1)), 0);
        // Data everywhere but the upper left.
        let mut occ = Occupancy::new(20..380, 10..290);
        occ.add_box((200, 10), (380, 290));
        occ.add_box((20, 120), (200, 290));
        let ((x0, y0), (x1, y1)) = place(&occ);
        assert!(x1 < 200 && y1 < 120, "({x0}, {y0}) – ({x1}, {y1})");
        // A rising line from lower left to upper right: upper left is free.
        let mut occ = Occupancy::new(20..380, 10..290);
        occ.add_path([(20, 290), (380, 10)]);
        let ((x0, y0), (x1, y1)) = place(&occ);
        assert_eq!(
            occ.count((x0, y0), (x1, y1)),
            0,
            "({x0}, {y0}) – ({x1}, {y1})"
        );
    }

    #[test]
    fn strip_wraps_entries_that_do_not_fit() {
        let m = Metrics {
            row: 20,
            key: 24,
            gap: 6,
            pad: 6,
        };
        assert_eq!(strip_rows(&[50, 50], 400, &m), vec![vec![0, 1]]);
        assert_eq!(strip_rows(&[300, 300], 400, &m), vec![vec![0], vec![1]]);
    }
}
