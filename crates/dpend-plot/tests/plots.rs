//! Every figure and the animation: valid files of the requested size, not
//! blank; the trace stays inside the reachable circle; PNGs are
//! anti-aliased with shaped text; the heatmap's log scale; bad input is
//! refused.
#![allow(clippy::unwrap_used)]

use dpend::analysis::Integrator;
use dpend::models::{preset, Pendulum};
use dpend::ode::{Output, Record};
use dpend_plot::animate::{self, AnimationOptions, Scene, VideoFormat};
use dpend_plot::plotters::coord::Shift;
use dpend_plot::plotters::prelude::*;
use dpend_plot::*;
use std::collections::HashSet;

fn orbit(name: &str, t_end: f64) -> (Pendulum, Vec<f64>, Vec<[f64; 4]>) {
    let pr = preset(name).unwrap();
    let p = pr.model.build(pr.g).unwrap();
    let y0 = pr.start.canonical(&p).unwrap();
    let (mut t, mut y) = (vec![], vec![]);
    Integrator::default()
        .run(p, 0.0, y0, t_end, &Output::Every(0.01), &[], |r| {
            if let Record::Sample { t: a, y: b } = r {
                t.push(*a);
                y.push(*b);
            }
        })
        .unwrap();
    (p, t, y)
}

/// Decode a PNG: (width, height, RGB(A) pixels, channels).
fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>, usize) {
    let dec = png::Decoder::new(bytes);
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf, info.color_type.samples())
}

/// Not blank: many colours, and a good share of non-background pixels.
fn assert_not_blank(px: &[u8], ch: usize, min_colors: usize) {
    let colors: HashSet<&[u8]> = px.chunks_exact(ch).collect();
    let ink = px
        .chunks_exact(ch)
        .filter(|p| p[..3] != [255, 255, 255])
        .count();
    let n = px.len() / ch;
    assert!(colors.len() >= min_colors, "only {} colours", colors.len());
    assert!(ink * 100 > n, "only {ink} of {n} pixels drawn");
}

fn check_png(fig: &impl Figure, size: (u32, u32)) {
    let bytes = render_png(fig, size, &Theme::default()).unwrap();
    let (w, h, px, ch) = decode(&bytes);
    assert_eq!((w, h), size);
    assert_not_blank(&px, ch, 30);
    let svg = render_svg(fig, size, &Theme::default()).unwrap();
    assert!(
        svg.trim_start().starts_with("<svg"),
        "{}",
        &svg[..80.min(svg.len())]
    );
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains(&format!("width=\"{}\"", size.0)));
    assert!(svg.contains("<text"), "SVG has its labels as text");
}

fn trace_of(name: &str, inner: bool) -> (Pendulum, Trace) {
    let (p, t, y) = orbit(name, 25.0);
    let pos: Vec<_> = y.iter().map(|s| p.positions(s)).collect();
    let l = p.links();
    let fig = Trace {
        t,
        tip: pos.iter().map(|q| q.tip).collect(),
        elbow: inner.then(|| pos.iter().map(|q| q.elbow).collect()),
        l: [l[0].l, l[1].l],
        title: "trace".into(),
    };
    (p, fig)
}

#[test]
fn trace_png_svg_and_pixels_inside_the_reachable_circle() {
    let (_, fig) = trace_of("paper-appendix-b-tilted", true);
    check_png(&fig, (640, 600));
    let (p, fig) = trace_of("paper-appendix-b-tilted", false);
    for size in [(700, 700), (900, 500), (400, 800)] {
        let (rgb, map) = render_rgb_with(size, |a| fig.draw_mapped(a, &Theme::default())).unwrap();
        let reach = p.links()[0].l + p.links()[1].l;
        let (cx, cy) = map.to_pixel(0.0, 0.0);
        let (sx, sy) = map.scale();
        assert!(
            (sx - sy).abs() / sx < 0.02,
            "equal axis scales: {sx} vs {sy}"
        );
        let (w, _) = size;
        let mut data = 0;
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            let (x, y) = ((i as u32 % w) as i32, (i as u32 / w) as i32);
            if !map.px.contains(&x) || !map.py.contains(&y) {
                continue;
            }
            let (mx, mn) = (*px.iter().max().unwrap(), *px.iter().min().unwrap());
            // Data pixels are coloured (viridis); grid, axes, circle, pivot are grey.
            if mx as i32 - mn as i32 > 40 {
                data += 1;
                let dx = (x as f64 - cx) / sx;
                let dy = (y as f64 - cy) / sy;
                let r = (dx * dx + dy * dy).sqrt();
                // Slack: the 2 px line width and pixel rounding.
                assert!(
                    r <= reach + 4.0 / sx,
                    "data pixel ({x}, {y}) at r = {r} > {reach}"
                );
            }
        }
        assert!(data > 1000, "{data} data pixels");
    }
}

#[test]
fn timeseries_phase_poincare_lyapunov_spectrum_linerr() {
    let (p, t, y) = orbit("paper-appendix-b-tilted", 10.0);
    let e: Vec<_> = y.iter().map(|s| p.energy(s)).collect();
    let vel: Vec<_> = y.iter().map(|s| p.velocity_state(s)).collect();
    check_png(
        &TimeSeries {
            t: t.clone(),
            state: vel.clone(),
            energy: e
                .iter()
                .map(|e| [e.kinetic, e.potential, e.total])
                .collect(),
            energy_scale: p.energy_scale(e[0].total),
            title: "time series".into(),
        },
        (500, 700),
    );
    check_png(
        &PhaseMatrix {
            state: vel.clone(),
            wrap: true,
            title: "phase".into(),
        },
        (600, 600),
    );
    use dpend::analysis::poincare::{section_orbit, PoincareSection, SectionRun};
    let s = preset("problem-s").unwrap();
    let ps = s.model.build(s.g).unwrap();
    let run = SectionRun {
        t_end: 300.0,
        ..SectionRun::default()
    };
    let c = section_orbit(
        &ps,
        s.start.canonical(&ps).unwrap(),
        &PoincareSection::default(),
        &run,
    )
    .unwrap();
    check_png(
        &PoincarePlot {
            points: c
                .iter()
                .enumerate()
                .map(|(i, c)| (i % 5, c.point))
                .collect(),
            x_label: "θ1 (rad)".into(),
            y_label: "ω1 (rad/s)".into(),
            title: "section".into(),
            fixed_points: Vec::new(),
        },
        (500, 400),
    );
    let n = 1500;
    let lt: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    check_png(
        &LyapunovPlot {
            ln_d: lt
                .iter()
                .map(|t| -18.0 + 1.5 * t.min(10.0) + (5.0 * t).sin())
                .collect(),
            t: lt.clone(),
            fit: (1.5, -18.0, 0.5, 9.0),
            history: lt.iter().skip(100).map(|t| (*t, 1.5 + 1.0 / t)).collect(),
            exponent: (1.5, 0.05),
            title: "lyapunov".into(),
        },
        (640, 480),
    );
    let x: Vec<f64> = y.iter().map(|s| s[0]).collect();
    let sp = dpend::analysis::spectrum::power_spectrum(&x, 0.01).unwrap();
    check_png(
        &SpectrumPlot {
            peaks: sp.peaks(3).iter().map(|k| (k.freq, 1e-3)).collect(),
            freq: sp.freq,
            power: sp.power,
            modes: vec![0.4, 0.9],
            signal: "θ1".into(),
            f_max: None,
            title: "spectrum".into(),
        },
        (500, 300),
    );
    use dpend::analysis::linearize::{linearization_error, LinErrOptions};
    let s = linearization_error(
        &ps,
        &[0.03, 0.09],
        &LinErrOptions {
            t_end: 3.0,
            ..Default::default()
        },
    )
    .unwrap();
    check_png(
        &LinErrPlot {
            series: s
                .iter()
                .map(|s| LinErrSeries {
                    label: format!("{}", s.deflection),
                    t: s.t.clone(),
                    theta1: s.nonlinear.iter().map(|v| v[0]).collect(),
                    theta1_lin: s.linear.iter().map(|v| v[0]).collect(),
                    error: (0..s.t.len()).map(|k| s.error(k)).collect(),
                })
                .collect(),
            title: "linerr".into(),
        },
        (600, 500),
    );
}

#[test]
fn bad_sizes_formats_and_empty_data_are_refused() {
    let (_, fig) = trace_of("paper-rods", false);
    let th = Theme::default();
    for size in [(0, 100), (100, 0), (10, 10), (MAX_SIDE + 1, 100)] {
        assert!(matches!(
            render_png(&fig, size, &th),
            Err(PlotError::InvalidSize { .. })
        ));
    }
    let dir = tempdir();
    for bad in ["x.jpg", "x", "x.gif"] {
        let e = save(&fig, &dir.join(bad), (200, 200), &th).unwrap_err();
        assert!(e.to_string().contains(".png or .svg"), "{e}");
    }
    save(&fig, &dir.join("x.SVG"), (200, 200), &th).unwrap();
    let empty = PoincarePlot {
        points: vec![],
        x_label: "".into(),
        y_label: "".into(),
        title: "".into(),
        fixed_points: Vec::new(),
    };
    assert!(matches!(
        render_png(&empty, (200, 200), &th),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        VideoFormat::from_path("a.avi".as_ref()),
        Err(PlotError::UnsupportedFormat { .. })
    ));
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("dpend-plot-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn animation_gif_has_the_frames_size_and_motion() {
    let pr = preset("paper-appendix-b-tilted").unwrap();
    let p = pr.model.build(pr.g).unwrap();
    let y0 = pr.start.canonical(&p).unwrap();
    let opts = AnimationOptions {
        duration: 1.0,
        fps: 12.0,
        size: (160, 120),
        ..Default::default()
    };
    assert_eq!(opts.frames(), 12);
    let mut motions = vec![];
    for j in 0..3 {
        let y = [y0[0] + j as f64 * 1e-6, y0[1], y0[2], y0[3]];
        let m = animate::sample_motion(
            &p,
            y,
            &Integrator::default(),
            opts.t_end(),
            opts.sample_dt(),
        )
        .unwrap();
        // Frames at exact times k · speed / fps.
        assert!((m.t[4 * 5] - 5.0 / 12.0).abs() < 1e-15);
        motions.push(m);
    }
    for scene in [
        Scene {
            l: [1.0, 2.0],
            m: [2.0, 1.0],
            motions: motions[..1].to_vec(),
            caption: "one".into(),
            torques: None,
        },
        Scene {
            l: [1.0, 2.0],
            m: [2.0, 1.0],
            motions,
            caption: "three".into(),
            torques: None,
        },
    ] {
        let path = tempdir().join(format!("{}.gif", scene.caption));
        let th = Theme::default();
        let sink = animate::open_sink(
            &path,
            VideoFormat::Gif,
            opts.size,
            opts.fps,
            &animate::scene_colors(&th, &scene),
        )
        .unwrap();
        let timing = animate::render(&scene, &opts, &th, sink, |_, _| {}).unwrap();
        assert_eq!(timing.frames, 12);
        let (size, frames) = gif_frames(&path);
        assert_eq!(size, (160, 120));
        assert_eq!(frames.len(), 12);
        assert_not_blank(&frames[6], 4, 8);
        assert_ne!(frames[0], frames[11], "the pendulum moves");
    }
}

/// The frames of a GIF as a viewer shows them: the first whole, each later
/// one a rectangle drawn over the picture so far, its transparent pixels
/// keeping what was there (RGBA).
fn gif_frames(path: &std::path::Path) -> ((u16, u16), Vec<Vec<u8>>) {
    let mut d = gif::DecodeOptions::new();
    d.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = d.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (dec.width(), dec.height());
    let mut canvas = vec![0u8; 4 * w as usize * h as usize];
    let mut frames = vec![];
    while let Some(f) = dec.read_next_frame().unwrap() {
        if frames.is_empty() {
            assert_eq!(
                (f.left, f.top, f.width, f.height),
                (0, 0, w, h),
                "a whole first frame"
            );
        }
        assert!(f.left + f.width <= w && f.top + f.height <= h);
        for y in 0..f.height as usize {
            for x in 0..f.width as usize {
                let p = &f.buffer[4 * (y * f.width as usize + x)..][..4];
                if p[3] > 0 {
                    let i = 4 * ((f.top as usize + y) * w as usize + f.left as usize + x);
                    canvas[i..i + 4].copy_from_slice(p);
                }
            }
        }
        frames.push(canvas.clone());
    }
    ((w, h), frames)
}

#[test]
fn gif_stores_what_changed_and_shows_every_frame_whole() {
    // A moving pendulum: the frames after the first are smaller than the
    // picture, and every composed frame equals the frame as drawn (up to
    // the palette's rounding).
    let pr = preset("problem-s").unwrap();
    let p = pr.model.build(pr.g).unwrap();
    let y0 = pr.start.canonical(&p).unwrap();
    let opts = AnimationOptions {
        duration: 0.5,
        fps: 10.0,
        size: (200, 160),
        ..Default::default()
    };
    let m = animate::sample_motion(
        &p,
        y0,
        &Integrator::default(),
        opts.t_end(),
        opts.sample_dt(),
    )
    .unwrap();
    let scene = Scene {
        l: [1.0, 1.0],
        m: [1.0, 1.0],
        motions: vec![m],
        caption: "delta".into(),
        torques: None,
    };
    let th = Theme::default();
    let path = tempdir().join("delta.gif");
    let sink = animate::open_sink(
        &path,
        VideoFormat::Gif,
        opts.size,
        opts.fps,
        &animate::scene_colors(&th, &scene),
    )
    .unwrap();
    animate::render(&scene, &opts, &th, sink, |_, _| {}).unwrap();
    let mut d = gif::DecodeOptions::new();
    d.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = d.read_info(std::fs::File::open(&path).unwrap()).unwrap();
    let mut areas = vec![];
    while let Some(f) = dec.read_next_frame().unwrap() {
        areas.push(f.width as usize * f.height as usize);
    }
    assert_eq!(areas.len(), 5);
    assert!(areas[1..].iter().all(|&a| a < 200 * 160), "{areas:?}");
    let (_, shown) = gif_frames(&path);
    for (k, frame) in shown.iter().enumerate() {
        let (drawn, ()) =
            render_rgb_with(opts.size, |a| animate::draw_frame(a, &th, &scene, &opts, k)).unwrap();
        let far = drawn
            .chunks_exact(3)
            .zip(frame.chunks_exact(4))
            .filter(|(a, b)| (0..3).any(|c| (a[c] as i32 - b[c] as i32).abs() > 48))
            .count();
        assert!(
            far * 200 < 200 * 160,
            "frame {k}: {far} pixels far from the drawing"
        );
    }
}

// A missing ffmpeg is named: tested end to end, whether or not this
// machine has ffmpeg, by dpend-cli's tests/plot.rs
// (`mp4_without_ffmpeg_names_it` runs the binary with an empty PATH); a
// test here that returned early when ffmpeg is installed passed untested.

/// A figure of one thing: a straight line, or a text.
enum Probe {
    Line((i32, i32), (i32, i32)),
    Text(&'static str, u32),
}

impl Figure for Probe {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw(e.to_string());
        area.fill(&theme.background).map_err(e)?;
        match self {
            Probe::Line(a, b) => area
                .draw(&PathElement::new(vec![*a, *b], BLACK.stroke_width(1)))
                .map_err(e),
            Probe::Text(s, size) => area
                .draw(&Text::new(*s, (10, 10), ("sans-serif", *size).into_font()))
                .map_err(e),
        }
    }
}

/// Grey levels (the red channel) of a rendered probe, `w` × `h`.
fn grey(fig: &Probe, (w, h): (u32, u32)) -> Vec<Vec<u8>> {
    let (pw, ph, px, ch) = decode(&render_png(fig, (w, h), &Theme::default()).unwrap());
    assert_eq!((pw, ph), (w, h));
    (0..h as usize)
        .map(|y| {
            (0..w as usize)
                .map(|x| px[(y * w as usize + x) * ch])
                .collect()
        })
        .collect()
}

#[test]
fn png_edges_are_anti_aliased() {
    // A 1 px black line of slope 113/180 on white: a rasteriser without
    // anti-aliasing gives only black and white pixels; an anti-aliased one
    // shades the pixels the line crosses in part, in (nearly) every column,
    // and the shades of a column add up to the line's width over cos(slope).
    let img = grey(&Probe::Line((10, 12), (190, 125)), (200, 140));
    let mut shaded_columns = 0;
    for x in 20..180 {
        let col: Vec<u8> = img.iter().map(|r| r[x]).collect();
        let mid = col.iter().filter(|&&v| (8..=247).contains(&v)).count();
        let ink = col.iter().filter(|&&v| v < 250).count();
        assert!((1..=4).contains(&ink), "column {x}: {ink} inked pixels");
        let cover: f64 = col.iter().map(|&v| (255 - v) as f64 / 255.0).sum();
        let expect = (1.0 + (113.0f64 / 180.0).powi(2)).sqrt();
        assert!(
            (cover - expect).abs() < 0.25,
            "column {x}: coverage {cover}, expected {expect}"
        );
        if mid > 0 {
            shaded_columns += 1;
        }
    }
    assert!(
        shaded_columns >= 150,
        "{shaded_columns} of 160 columns have intermediate greys"
    );
}

/// The runs of columns that hold ink (value < 160) in a rendered text:
/// `(first column, last column, top row, bottom row)` of each.
fn glyph_runs(img: &[Vec<u8>]) -> Vec<(usize, usize, usize, usize)> {
    let w = img[0].len();
    let inked = |x: usize| img.iter().any(|r| r[x] < 160);
    let mut runs = vec![];
    let mut x = 0;
    while x < w {
        if inked(x) {
            let a = x;
            while x < w && inked(x) {
                x += 1;
            }
            let rows: Vec<usize> = (0..img.len())
                .filter(|&y| (a..x).any(|c| img[y][c] < 160))
                .collect();
            runs.push((a, x - 1, rows[0], rows[rows.len() - 1]));
        }
        x += 1;
    }
    runs
}

#[test]
fn text_is_shaped_decimal_point_on_the_baseline_and_spaces_kept() {
    // "0.5": the point sits on the baseline with the digits' feet.
    let runs = glyph_runs(&grey(&Probe::Text("0.5", 60), (200, 90)));
    assert_eq!(runs.len(), 3, "{runs:?}");
    let (digit, dot) = (runs[0], runs[1]);
    assert!(
        dot.3.abs_diff(digit.3) <= 2,
        "point bottom {} vs digit bottom {}",
        dot.3,
        digit.3
    );
    assert!(
        dot.2 > digit.2 + (digit.3 - digit.2) / 2,
        "the point is low: {dot:?} {digit:?}"
    );
    // A space is a space: "H H" has a much wider gap than "HH".
    let gap = |s: &'static str| {
        let r = glyph_runs(&grey(&Probe::Text(s, 40), (200, 70)));
        assert_eq!(r.len(), 2, "{s}: {r:?}");
        r[1].0 - r[0].1
    };
    let (tight, spaced) = (gap("HH"), gap("H H"));
    assert!(
        spaced >= tight + 8,
        "gap of HH {tight} px, of H H {spaced} px"
    );
}

fn decades_map(scale: ColorScale) -> Heatmap {
    // An energy-error-like field: 10⁻¹⁶ … 10⁻⁴ from left to right.
    let (cols, rows) = (120, 40);
    Heatmap {
        values: (0..rows * cols)
            .map(|i| 10f64.powf(-16.0 + 12.0 * (i % cols) as f64 / (cols - 1) as f64))
            .collect(),
        cols,
        rows,
        x: ("x".into(), 0.0, 1.0),
        y: ("y".into(), 0.0, 1.0),
        quantity: "relative energy error".into(),
        scale,
        top_label: None,
        title: "decades".into(),
    }
}

/// Shares of the coloured pixels across the middle of the picture (the map
/// and the colour bar's middle) that are dark (the bottom of viridis) and
/// bright (its top).
fn dark_and_bright(fig: &Heatmap) -> (f64, f64) {
    let size = (760, 400);
    let rgb = render_rgb(fig, size, &Theme::default()).unwrap();
    let (mut dark, mut bright, mut n) = (0, 0, 0);
    for y in (150..260).step_by(10) {
        for x in 0..size.0 as usize {
            let p = &rgb[3 * (y * size.0 as usize + x)..][..3];
            let (mx, mn) = (*p.iter().max().unwrap(), *p.iter().min().unwrap());
            if mx - mn < 40 {
                continue; // white, black or grey: not the map
            }
            n += 1;
            if p[1] < 60 && p[2] > 60 {
                dark += 1;
            }
            if p[1] > 170 {
                bright += 1;
            }
        }
    }
    assert!(n > 4000, "{n} coloured pixels");
    (dark as f64 / n as f64, bright as f64 / n as f64)
}

#[test]
fn heatmap_over_many_decades_is_logarithmic() {
    let auto = decades_map(ColorScale::Auto);
    assert!(auto.is_log());
    let (dark, bright) = dark_and_bright(&auto);
    assert!(
        dark < 0.35 && bright > 0.2,
        "log scale: {dark} dark, {bright} bright"
    );
    let (dark, bright) = dark_and_bright(&decades_map(ColorScale::Linear));
    assert!(
        dark > 0.8 && bright < 0.1,
        "linear scale: {dark} dark, {bright} bright"
    );
    // Colour-bar ticks as powers of ten, never 1e-10.
    let svg = render_svg(&auto, (760, 400), &Theme::default()).unwrap();
    assert!(
        svg.contains("10⁻¹⁰") && svg.contains("10⁻⁴"),
        "colour-bar ticks 10ᵏ"
    );
    let e_notation = svg
        .as_bytes()
        .windows(3)
        .any(|w| w[0].is_ascii_digit() && w[1] == b'e' && w[2] == b'-');
    assert!(!e_notation, "no 1e-10 labels");
}

#[test]
fn heatmap_names_its_top_colour() {
    let mut fig = decades_map(ColorScale::Linear);
    fig.top_label = Some("no flip within T = 10 s".into());
    let svg = render_svg(&fig, fig.default_size(), &Theme::default()).unwrap();
    assert!(svg.contains("no flip within T = 10 s"));
    check_png(&fig, fig.default_size());
}
