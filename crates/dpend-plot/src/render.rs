//! From a figure to a PNG or SVG file.
//!
//! There is one drawing path: every figure draws onto plotters' SVG
//! backend. [`render_svg`] returns that document; PNG files and animation
//! frames are the same document rasterised by `resvg` (anti-aliased shapes,
//! text shaped by `rustybuzz` in the shipped DejaVu Sans, no system fonts),
//! so a PNG looks like the SVG drawn by a browser.

use crate::error::{DrawResult, PlotError};
use crate::theme::{ensure_fonts, font_db, Theme};
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};
use std::path::Path;

/// Smallest width or height, px.
pub const MIN_SIDE: u32 = 64;
/// Largest width or height, px.
pub const MAX_SIDE: u32 = 8192;

/// A picture that draws itself onto any plotters backend.
pub trait Figure {
    /// Draw onto `area` (the whole picture) in `theme`'s look.
    ///
    /// # Errors
    /// [`PlotError::NoData`] when there is nothing finite to draw,
    /// [`PlotError::Draw`] when the backend fails.
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError>;

    /// The size it looks best at, px.
    fn default_size(&self) -> (u32, u32) {
        (900, 600)
    }
}

/// The image formats of [`save`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Portable Network Graphics.
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl ImageFormat {
    /// The format named by `path`'s extension (case-insensitive).
    ///
    /// # Errors
    /// [`PlotError::UnsupportedFormat`] for any other extension.
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(PlotError::UnsupportedFormat {
                path: path.to_path_buf(),
                expected: ".png or .svg",
            }),
        }
    }
}

/// Check a picture's size against [`MIN_SIDE`] and [`MAX_SIDE`].
///
/// # Errors
/// [`PlotError::InvalidSize`].
pub fn check_size((width, height): (u32, u32)) -> Result<(), PlotError> {
    let ok = |v: u32| (MIN_SIDE..=MAX_SIDE).contains(&v);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(PlotError::InvalidSize {
            width,
            height,
            min: MIN_SIDE,
            max: MAX_SIDE,
        })
    }
}

/// Draw with `draw` onto an SVG document of `size`, returning the document
/// and what `draw` returned.
///
/// plotters places everything on whole pixels; a 1 px line centred on a
/// pixel edge would cover two pixels at half strength, so lines and
/// outlines of odd width are moved by half a pixel onto pixel centres
/// (crisp axes and grid lines, as the bitmap backend drew them).
///
/// # Errors
/// A bad size, or whatever `draw` returns.
pub fn render_svg_with<T>(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<T, PlotError>,
) -> Result<(String, T), PlotError> {
    check_size(size)?;
    ensure_fonts();
    let mut s = String::new();
    let out = {
        let area = SVGBackend::with_string(&mut s, size).into_drawing_area();
        let out = draw(&area)?;
        area.present().draw_err()?;
        out
    };
    Ok((crisp(&s), out))
}

/// Tidy plotters' SVG (one element a line): move 1 px (odd-width) lines,
/// polylines and outlined rectangles onto pixel centres (see
/// [`render_svg_with`]), and write an element's `opacity` as its fill and
/// stroke opacity (the same picture for a single shape, but a renderer draws
/// a group `opacity` in a layer of its own: ten times slower for the
/// translucent trails of an animation), dropping `opacity="1"`.
fn crisp(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len() + svg.len() / 16);
    for line in svg.split_inclusive('\n') {
        let line = &opacity_to_paint(line);
        let shape = line.starts_with("<line ")
            || line.starts_with("<polyline ")
            || (line.starts_with("<rect ") && line.contains("fill=\"none\""));
        if shape && odd_stroke(line) {
            if let Some(sp) = line.find(' ') {
                out.push_str(&line[..sp]);
                out.push_str(" transform=\"translate(0.5 0.5)\"");
                out.push_str(&line[sp..]);
                continue;
            }
        }
        out.push_str(line);
    }
    out
}

/// An element's ` opacity="v"` as ` fill-opacity="v" stroke-opacity="v"`,
/// or nothing for `v` = 1 (see [`crisp`]).
fn opacity_to_paint(element: &str) -> std::borrow::Cow<'_, str> {
    const KEY: &str = " opacity=\"";
    if !element.starts_with('<') || element.starts_with("<svg") {
        return element.into();
    }
    let Some(i) = element.find(KEY) else {
        return element.into();
    };
    let rest = &element[i + KEY.len()..];
    let Some(end) = rest.find('"') else {
        return element.into();
    };
    let v = &rest[..end];
    let tail = &rest[end + 1..];
    let head = &element[..i];
    if v == "1" {
        format!("{head}{tail}").into()
    } else {
        format!("{head} fill-opacity=\"{v}\" stroke-opacity=\"{v}\"{tail}").into()
    }
}

/// Whether an element's stroke width (1 when not given) is an odd integer.
fn odd_stroke(element: &str) -> bool {
    const KEY: &str = "stroke-width=\"";
    match element.find(KEY) {
        None => true,
        Some(i) => {
            let rest = &element[i + KEY.len()..];
            let v = rest.split('"').next().unwrap_or("");
            v.parse::<u32>().is_ok_and(|w| w % 2 == 1)
        }
    }
}

/// Rasterises SVG documents of one size into RGB pixels (anti-aliased,
/// text in the shipped font), reusing its pixel buffer between calls.
pub struct Rasterizer {
    options: resvg::usvg::Options<'static>,
    pixmap: resvg::tiny_skia::Pixmap,
    background: resvg::tiny_skia::Color,
}

impl Rasterizer {
    /// A rasteriser for pictures of `size` on `theme`'s background.
    ///
    /// # Errors
    /// [`PlotError::InvalidSize`] for an empty size.
    pub fn new(size: (u32, u32), theme: &Theme) -> Result<Self, PlotError> {
        let pixmap =
            resvg::tiny_skia::Pixmap::new(size.0, size.1).ok_or(PlotError::InvalidSize {
                width: size.0,
                height: size.1,
                min: 1,
                max: MAX_SIDE,
            })?;
        let options = resvg::usvg::Options {
            font_family: crate::theme::FONT_NAME.to_string(),
            fontdb: font_db(),
            ..resvg::usvg::Options::default()
        };
        let b = theme.background;
        Ok(Self {
            options,
            pixmap,
            background: resvg::tiny_skia::Color::from_rgba8(b.0, b.1, b.2, 255),
        })
    }

    /// Draw `svg` and write its pixels, RGB row-major, into `rgb`
    /// (`3 · width · height` bytes).
    ///
    /// # Errors
    /// [`PlotError::Draw`] when the document does not parse, or `rgb` has
    /// the wrong length.
    pub fn rasterize_into(&mut self, svg: &str, rgb: &mut [u8]) -> Result<(), PlotError> {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        if rgb.len() != 3 * w as usize * h as usize {
            return Err(PlotError::Draw(format!(
                "pixel buffer of {} bytes for a {w}x{h} picture",
                rgb.len()
            )));
        }
        let tree = resvg::usvg::Tree::from_str(svg, &self.options)
            .map_err(|e| PlotError::Draw(format!("SVG: {e}")))?;
        self.pixmap.fill(self.background);
        let sx = w as f32 / tree.size().width();
        let sy = h as f32 / tree.size().height();
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::from_scale(sx, sy),
            &mut self.pixmap.as_mut(),
        );
        // The background is opaque, so premultiplied RGBA is plain RGBA.
        for (px, out) in self
            .pixmap
            .data()
            .chunks_exact(4)
            .zip(rgb.chunks_exact_mut(3))
        {
            out.copy_from_slice(&px[..3]);
        }
        Ok(())
    }

    /// Draw `svg` as RGB pixels.
    ///
    /// # Errors
    /// As [`Rasterizer::rasterize_into`].
    pub fn rasterize(&mut self, svg: &str) -> Result<Vec<u8>, PlotError> {
        let mut rgb = vec![0; 3 * self.pixmap.width() as usize * self.pixmap.height() as usize];
        self.rasterize_into(svg, &mut rgb)?;
        Ok(rgb)
    }
}

/// Draw with `draw` and rasterise the result: RGB pixels (`3 · width ·
/// height` bytes, row-major) and what `draw` returned.
///
/// # Errors
/// A bad size, or whatever `draw` returns.
pub fn render_rgb_with<T>(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<T, PlotError>,
) -> Result<(Vec<u8>, T), PlotError> {
    let (svg, out) = render_svg_with(size, draw)?;
    let rgb = Rasterizer::new(size, &Theme::default())?.rasterize(&svg)?;
    Ok((rgb, out))
}

/// The figure as RGB pixels.
///
/// # Errors
/// As [`Figure::draw`], or a bad size.
pub fn render_rgb(
    fig: &impl Figure,
    size: (u32, u32),
    theme: &Theme,
) -> Result<Vec<u8>, PlotError> {
    let svg = render_svg(fig, size, theme)?;
    Rasterizer::new(size, theme)?.rasterize(&svg)
}

/// Encode RGB pixels as a PNG file in memory.
pub(crate) fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, PlotError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        wr.write_image_data(rgb)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
    }
    Ok(out)
}

/// The figure as a PNG file in memory.
///
/// # Errors
/// As [`Figure::draw`], or a bad size.
pub fn render_png(
    fig: &impl Figure,
    size: (u32, u32),
    theme: &Theme,
) -> Result<Vec<u8>, PlotError> {
    encode_png(&render_rgb(fig, size, theme)?, size)
}

/// The figure as an SVG document.
///
/// # Errors
/// As [`Figure::draw`], or a bad size.
pub fn render_svg(fig: &impl Figure, size: (u32, u32), theme: &Theme) -> Result<String, PlotError> {
    render_svg_with(size, |area| fig.draw(area, theme)).map(|(s, ())| s)
}

/// Draw `fig` at `size` and write it to `path`, as PNG or SVG by the
/// extension. The file is written whole or not at all (a temporary file in
/// the same folder, renamed).
///
/// # Errors
/// [`PlotError::UnsupportedFormat`], [`PlotError::InvalidSize`], a drawing
/// error, or [`PlotError::Io`].
pub fn save(
    fig: &impl Figure,
    path: &Path,
    size: (u32, u32),
    theme: &Theme,
) -> Result<(), PlotError> {
    let format = ImageFormat::from_path(path)?;
    check_size(size)?;
    let bytes = match format {
        ImageFormat::Png => render_png(fig, size, theme)?,
        ImageFormat::Svg => render_svg(fig, size, theme)?.into_bytes(),
    };
    write_atomic(path, &bytes)
}

/// Write `bytes` to `path` through a temporary file in the same folder.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    let io = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_lines_move_to_pixel_centres_even_ones_stay() {
        let svg = "<svg>\n<line stroke-width=\"1\" x1=\"0\"/>\n<polyline stroke-width=\"2\" points=\"0,0 1,1\"/>\n<rect x=\"1\" fill=\"none\" stroke=\"#000\"/>\n<rect x=\"1\" fill=\"#000\" stroke=\"none\"/>\n<text x=\"0\">\n&lt;line a\n</text>\n</svg>\n";
        let c = crisp(svg);
        assert!(c.contains("<line transform=\"translate(0.5 0.5)\" stroke-width=\"1\""));
        assert!(c.contains("<polyline stroke-width=\"2\""));
        assert!(c.contains("<rect transform=\"translate(0.5 0.5)\" x=\"1\" fill=\"none\""));
        assert!(c.contains("<rect x=\"1\" fill=\"#000\""));
        assert!(c.contains("&lt;line a"));
        assert_eq!(c.matches("translate").count(), 2);
    }

    #[test]
    fn element_opacity_becomes_paint_opacity() {
        let svg = "<polyline fill=\"none\" opacity=\"0.5\" stroke=\"#000\" stroke-width=\"2\"/>\n<circle cx=\"1\" opacity=\"1\" fill=\"#000\"/>\n<text opacity=\"1\" fill=\"#000\">\nopacity=\"0.5\" x\n</text>\n";
        let c = crisp(svg);
        assert!(c.contains(
            "<polyline fill=\"none\" fill-opacity=\"0.5\" stroke-opacity=\"0.5\" stroke=\"#000\""
        ));
        assert!(c.contains("<circle cx=\"1\" fill=\"#000\"/>"));
        assert!(c.contains("<text fill=\"#000\">"));
        assert!(
            c.contains("\nopacity=\"0.5\" x\n"),
            "text content is left alone"
        );
        assert!(!c.contains(" opacity="));
    }
}
