//! One look for every picture.

use plotters::style::{FontStyle, RGBColor};
use std::sync::{Arc, Once, OnceLock};

/// DejaVu Sans (fonts/DejaVuSans.ttf, Bitstream Vera licence, see
/// fonts/LICENSE-DejaVu): compiled in, so no system fonts are needed.
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The font family name the theme's text uses; registered with plotters on
/// first use.
pub const FONT: &str = "sans-serif";

/// The family name inside the shipped font file.
pub(crate) const FONT_NAME: &str = "DejaVu Sans";

static FONTS: Once = Once::new();

static FONT_DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();

/// The fonts the rasteriser knows: the shipped one alone, also standing for
/// the generic families (`sans-serif`, which the SVG names), never a system
/// font.
pub(crate) fn font_db() -> Arc<resvg::usvg::fontdb::Database> {
    FONT_DB
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_font_data(DEJAVU_SANS.to_vec());
            db.set_sans_serif_family(FONT_NAME);
            db.set_serif_family(FONT_NAME);
            db.set_monospace_family(FONT_NAME);
            Arc::new(db)
        })
        .clone()
}

/// Register the shipped font with plotters (once per process).
pub(crate) fn ensure_fonts() {
    FONTS.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic] {
            // The file is compiled in and known to parse; a failure would
            // show as missing text, not as a crash.
            let _ = plotters::style::register_font(FONT, style, DEJAVU_SANS);
        }
    });
}

/// Colours, fonts and sizes of every picture.
///
/// *Options* (defaults): a white background, near-black text and axes, a
/// light grey grid, a colour-blind-safe series palette (Okabe–Ito), title
/// 23 px, axis labels 17 px, tick labels 14 px, lines 2 px (plotters' text
/// sizes: the em is a size / 1.24).
#[derive(Debug, Clone, PartialEq)]
pub struct Theme {
    /// Background.
    pub background: RGBColor,
    /// Text, axes and tick marks.
    pub foreground: RGBColor,
    /// Grid lines.
    pub grid: RGBColor,
    /// Reference lines and shapes (the reachable circle, fits, equilibria).
    pub reference: RGBColor,
    /// Series colours, in order.
    pub series: [RGBColor; 7],
    /// The rods of the animation.
    pub rod: RGBColor,
    /// The pivot.
    pub pivot: RGBColor,
    /// Title size, px.
    pub title_size: u32,
    /// Axis label size, px.
    pub label_size: u32,
    /// Tick label size, px.
    pub tick_size: u32,
    /// Line width, px.
    pub line_width: u32,
}

impl Default for Theme {
    fn default() -> Self {
        Self {
            background: RGBColor(255, 255, 255),
            foreground: RGBColor(34, 34, 34),
            grid: RGBColor(225, 225, 225),
            reference: RGBColor(140, 140, 140),
            // Okabe & Ito (2008), "Color universal design".
            series: [
                RGBColor(0, 114, 178),
                RGBColor(213, 94, 0),
                RGBColor(0, 158, 115),
                RGBColor(204, 121, 167),
                RGBColor(230, 159, 0),
                RGBColor(86, 180, 233),
                RGBColor(120, 120, 120),
            ],
            rod: RGBColor(50, 50, 50),
            pivot: RGBColor(0, 0, 0),
            title_size: 23,
            label_size: 17,
            tick_size: 14,
            line_width: 2,
        }
    }
}

impl Theme {
    /// The `i`-th series colour (cycling).
    pub fn color(&self, i: usize) -> RGBColor {
        self.series[i % self.series.len()]
    }

    /// A distinct colour for item `i` of `n` (orbits, ensemble members):
    /// the series palette for up to 7, evenly spaced hues beyond.
    pub fn distinct(&self, i: usize, n: usize) -> RGBColor {
        if n <= self.series.len() {
            return self.color(i);
        }
        let h = (i as f64 / n as f64 * 0.85 + 0.55).fract();
        hsl(h, 0.75, 0.45)
    }

    /// The colour of a value `s` in [0, 1] on the sequential map (viridis).
    pub fn sequential(&self, s: f64) -> RGBColor {
        use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
        ViridisRGB.get_color(s.clamp(0.0, 1.0) as f32)
    }
}

/// HSL to RGB (h, s, l in [0, 1]).
fn hsl(h: f64, s: f64, l: f64) -> RGBColor {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let u = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    RGBColor(u(r), u(g), u(b))
}
