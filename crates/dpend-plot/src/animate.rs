//! Animations of the moving pendulum: frames drawn with plotters (as SVG,
//! rasterised by resvg like every PNG), encoded as GIF here, or piped to
//! `ffmpeg` as MP4 or WebM.
//!
//! The workflow: [`sample_motion`] integrates each pendulum once and samples
//! its dense output at exact times `k · dt` ([`AnimationOptions::sample_dt`],
//! a few samples per frame so trails are smooth); [`render`] draws every
//! frame with [`draw_frame`] (rods, bobs sized by mass, the pivot, fading
//! trails, a time and energy overlay) and hands it to a [`FrameSink`] from
//! [`open_sink`].

use crate::error::{DrawResult, PlotError};
use crate::render::{render_svg_with, write_atomic, Rasterizer};
use crate::theme::{ensure_fonts, Theme, FONT};
use dpend::analysis::Integrator;
use dpend::models::Pendulum;
use dpend::ode::{Output, Record};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

/// Smallest animation side, px.
pub const MIN_SIDE: u32 = 64;
/// Largest animation side, px.
pub const MAX_SIDE: u32 = 4096;

/// One pendulum's motion, sampled at equal steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Sample times, s (`k · dt`, exact, from dense output).
    pub t: Vec<f64>,
    /// Elbow (inner bob) positions, m.
    pub elbow: Vec<[f64; 2]>,
    /// Tip (outer bob) positions, m.
    pub tip: Vec<[f64; 2]>,
    /// Total energy, J.
    pub energy: Vec<f64>,
}

/// Integrate `p` from `y0` over `[0, t_end]` and sample positions and
/// energy every `dt` from the dense output.
///
/// # Errors
/// [`PlotError::Simulation`] when the integrator fails.
pub fn sample_motion(
    p: &Pendulum,
    y0: [f64; 4],
    integrator: &Integrator,
    t_end: f64,
    dt: f64,
) -> Result<Motion, PlotError> {
    let n = (t_end / dt).ceil() as usize + 2;
    let mut m = Motion {
        t: Vec::with_capacity(n),
        elbow: Vec::with_capacity(n),
        tip: Vec::with_capacity(n),
        energy: Vec::with_capacity(n),
    };
    integrator
        .run(*p, 0.0, y0, t_end, &Output::Every(dt), &[], |r| {
            if let Record::Sample { t, y } = r {
                let pos = p.positions(y);
                m.t.push(*t);
                m.elbow.push(pos.elbow);
                m.tip.push(pos.tip);
                m.energy.push(p.energy(y).total);
            }
        })
        .map_err(|e| PlotError::Simulation(e.to_string()))?;
    Ok(m)
}

/// Options of an animation.
///
/// *Options* (defaults): `fps` (30 frames per second), `duration` (10 s of
/// playback), `speed` (1: simulated seconds per second of playback), `trail`
/// (2 simulated seconds of fading trail; 0 for none), `size` (480 × 480 px),
/// `substeps` (4 samples per frame interval, for smooth trails).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationOptions {
    /// Frames per second of playback, in [1, 120].
    pub fps: f64,
    /// Playback length, s, > 0.
    pub duration: f64,
    /// Simulated seconds per second of playback, > 0.
    pub speed: f64,
    /// Trail length, simulated seconds, >= 0.
    pub trail: f64,
    /// Width and height, px.
    pub size: (u32, u32),
    /// Samples per frame interval, >= 1.
    pub substeps: usize,
}

impl Default for AnimationOptions {
    fn default() -> Self {
        Self {
            fps: 30.0,
            duration: 10.0,
            speed: 1.0,
            trail: 2.0,
            size: (480, 480),
            substeps: 4,
        }
    }
}

fn bad(field: &'static str, value: impl std::fmt::Display, reason: &'static str) -> PlotError {
    PlotError::InvalidOption {
        field,
        value: value.to_string(),
        reason,
    }
}

impl AnimationOptions {
    /// Check the options.
    ///
    /// # Errors
    /// [`PlotError::InvalidOption`] or [`PlotError::InvalidSize`].
    pub fn validate(&self) -> Result<(), PlotError> {
        if !(self.fps.is_finite() && (1.0..=120.0).contains(&self.fps)) {
            return Err(bad("fps", self.fps, "must be between 1 and 120"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(bad(
                "duration",
                self.duration,
                "must be a finite number > 0",
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(bad("speed", self.speed, "must be a finite number > 0"));
        }
        if !(self.trail.is_finite() && self.trail >= 0.0) {
            return Err(bad("trail", self.trail, "must be a finite number >= 0"));
        }
        if self.substeps == 0 {
            return Err(bad("substeps", 0, "must be >= 1"));
        }
        if self.frames() > 100_000 {
            return Err(bad(
                "duration",
                self.duration,
                "gives more than 100000 frames; shorten it or lower --fps",
            ));
        }
        let (w, h) = self.size;
        let ok = |v: u32| (MIN_SIDE..=MAX_SIDE).contains(&v);
        if !(ok(w) && ok(h)) {
            return Err(PlotError::InvalidSize {
                width: w,
                height: h,
                min: MIN_SIDE,
                max: MAX_SIDE,
            });
        }
        Ok(())
    }

    /// Number of frames: `round(duration · fps)`, at least 1.
    pub fn frames(&self) -> usize {
        ((self.duration * self.fps).round() as usize).max(1)
    }

    /// Simulated time between frames, s.
    pub fn frame_dt(&self) -> f64 {
        self.speed / self.fps
    }

    /// Spacing of the samples, s.
    pub fn sample_dt(&self) -> f64 {
        self.frame_dt() / self.substeps as f64
    }

    /// Simulated time of the last frame, s.
    pub fn t_end(&self) -> f64 {
        (self.frames() - 1).max(1) as f64 * self.frame_dt()
    }
}

/// What an animation shows: one or more pendulums of the same geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Link lengths, m.
    pub l: [f64; 2],
    /// Masses (of the bobs or links), kg: they size the bobs.
    pub m: [f64; 2],
    /// The pendulums' motions, sampled at [`AnimationOptions::sample_dt`].
    pub motions: Vec<Motion>,
    /// A line shown at the bottom (e.g. the preset and the ensemble spread).
    pub caption: String,
    /// The torques at the joints of a controlled run (of the first motion),
    /// drawn as arcs around the joints; `None` for a free pendulum.
    pub torques: Option<JointTorques>,
}

/// The torques acting at the joints of a controlled run, one per sample of
/// the scene's first motion. Each driven joint gets an arc arrow around it,
/// starting along the link it drives (link 1 from the pivot, link 2 from
/// the elbow) and turning the way the torque turns that link —
/// anticlockwise for a positive torque, which raises the joint's angle —
/// over [`FULL_SPAN_DEG`] · |τ| / full scale (at most that), coloured by
/// its sign, with the value beside it in N m.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTorques {
    /// Torques at the shoulder (τ1) and the elbow (τ2), N m.
    pub tau: Vec<[f64; 2]>,
    /// Which joints are driven: only they get an arc.
    pub actuated: [bool; 2],
    /// The torque of a full arc, per joint, N m, finite and > 0 (the
    /// torque limit, where there is one).
    pub full_scale: [f64; 2],
    /// Whether the LQR is in charge at each sample: a run that switches
    /// shows "swing-up" or "LQR" beside the energy (empty: nothing shown).
    pub lqr: Vec<bool>,
}

/// The arc of a torque at full scale, degrees.
pub const FULL_SPAN_DEG: f64 = 300.0;

/// The colour of a positive (anticlockwise) and a negative torque.
fn torque_colors(theme: &Theme) -> [RGBColor; 2] {
    // Okabe & Ito's bluish green and reddish purple, darkened to read as
    // text on white.
    let dark = |c: RGBColor| {
        RGBColor(
            (c.0 as f64 * 0.8) as u8,
            (c.1 as f64 * 0.8) as u8,
            (c.2 as f64 * 0.8) as u8,
        )
    };
    [dark(theme.color(2)), dark(RGBColor(190, 80, 150))]
}

/// An arc arrow of `sweep` radians (signed: anticlockwise > 0) around the
/// pixel `c`, radius `r` px, from the direction `start` (radians, y up),
/// stroke `w` px, with a filled head at its end.
fn arc_arrow<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: (f64, f64),
    r: f64,
    start: f64,
    sweep: f64,
    w: u32,
    color: RGBColor,
) -> Result<(), PlotError> {
    // Pixel y grows downwards: the angle's sine is subtracted.
    let at = |phi: f64, rr: f64| {
        (
            (c.0 + rr * phi.cos()).round() as i32,
            (c.1 - rr * phi.sin()).round() as i32,
        )
    };
    // The head shrinks with a short arc, so a small torque stays small.
    let head = (3.2 * w as f64)
        .max(7.0)
        .min((0.6 * r * sweep.abs()).max(2.0 * w as f64));
    let head_angle = (head / r).min(sweep.abs());
    let body = sweep - sweep.signum() * head_angle * 0.8;
    if body.abs() > 1e-3 {
        let n = ((body.abs() * r / 3.0).ceil() as usize).clamp(2, 400);
        let pts: Vec<(i32, i32)> = (0..=n)
            .map(|k| at(start + body * k as f64 / n as f64, r))
            .collect();
        area.draw(&PathElement::new(pts, color.stroke_width(w)))
            .draw_err()?;
    }
    // The head: its tip on the arc at the end, its base across the arc.
    let end = start + sweep;
    let base = end - sweep.signum() * head_angle;
    let half = 0.55 * head;
    let tri = vec![at(end, r), at(base, r + half), at(base, r - half)];
    area.draw(&Polygon::new(tri, color.filled())).draw_err()?;
    Ok(())
}

/// The middle of the widest gap between the directions `dirs` (radians).
fn widest_gap(dirs: &[f64]) -> f64 {
    use std::f64::consts::TAU;
    let mut a: Vec<f64> = dirs.iter().map(|d| d.rem_euclid(TAU)).collect();
    a.sort_by(f64::total_cmp);
    let mut best = (
        0.0,
        a.first().copied().unwrap_or(0.0) + std::f64::consts::PI,
    );
    for k in 0..a.len() {
        let from = a[k];
        let to = if k + 1 < a.len() {
            a[k + 1]
        } else {
            a[0] + TAU
        };
        if to - from > best.0 {
            best = (to - from, from + 0.5 * (to - from));
        }
    }
    best.1
}

/// Draw frame `k` of `scene` onto `area`.
///
/// # Errors
/// [`PlotError::NoData`] when the motions are too short for frame `k`;
/// drawing errors.
pub fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    theme: &Theme,
    scene: &Scene,
    opts: &AnimationOptions,
    k: usize,
) -> Result<(), PlotError> {
    let i = k * opts.substeps;
    let Some(first) = scene.motions.first() else {
        return Err(PlotError::NoData("no pendulum to animate".into()));
    };
    if scene
        .motions
        .iter()
        .any(|m| m.tip.len() <= i || m.elbow.len() <= i)
    {
        return Err(PlotError::NoData(format!("no sample for frame {k}")));
    }
    area.fill(&theme.background).draw_err()?;
    let (w, h) = area.dim_in_pixel();
    // The text bands: two header lines (time, energy) and the caption. The
    // pendulum's reach fits between them, so an upright bob never covers
    // the text.
    let fs = (h.min(w) / 28).max(11);
    let header = (8 + 2 * (fs + 2) + 4).min(h / 3);
    let footer = if scene.caption.is_empty() {
        0
    } else {
        (fs + 12).min(h / 4)
    };
    let stage = area.margin(header, footer, 0, 0);
    let (sw, sh) = stage.dim_in_pixel();
    let (sw, sh) = (sw.max(1), sh.max(1));
    let reach = scene.l[0] + scene.l[1];
    let half = 1.1 * reach;
    let side = sw.min(sh) as f64;
    let (ax, ay) = (sw as f64 / side, sh as f64 / side);
    let mut chart = ChartBuilder::on(&stage)
        .build_cartesian_2d(-half * ax..half * ax, -half * ay..half * ay)
        .draw_err()?;
    let px_per_m = side / (2.0 * half);
    let n = scene.motions.len();
    let single = n == 1;
    let rod_w = ((side / 160.0).round() as u32).max(2);

    // Trails: fading from old (transparent) to new, in bands of one alpha.
    let back = (opts.trail / opts.sample_dt()).round() as usize;
    if back > 0 {
        let start = i.saturating_sub(back);
        let bands = 12;
        for (j, m) in scene.motions.iter().enumerate() {
            let mut paths: Vec<(&[[f64; 2]], RGBColor)> = Vec::new();
            if single {
                paths.push((&m.elbow[start..=i], theme.color(0)));
                paths.push((&m.tip[start..=i], theme.color(1)));
            } else {
                paths.push((&m.tip[start..=i], theme.distinct(j, n)));
            }
            for (pts, c) in paths {
                let len = pts.len();
                if len < 2 {
                    continue;
                }
                for b in 0..bands {
                    let a = b * (len - 1) / bands;
                    let e = ((b + 1) * (len - 1) / bands).min(len - 1);
                    if e <= a {
                        continue;
                    }
                    // The band's age: 0 (newest) to 1 (oldest); full-length
                    // trails fade to nothing at their end.
                    let age = 1.0 - (b as f64 + 1.0) / bands as f64;
                    let frac = (len - 1) as f64 / back as f64;
                    let alpha = 0.85 * (1.0 - age * frac).clamp(0.0, 1.0);
                    let alpha = if single { alpha } else { alpha * 0.8 };
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            pts[a..=e].iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                            c.mix(alpha).stroke_width(if single { 2 } else { 1 }),
                        )))
                        .draw_err()?;
                }
            }
        }
    }

    // Rods, bobs, pivot.
    let mtot = (scene.m[0] + scene.m[1]).max(f64::MIN_POSITIVE);
    let radius = |mi: f64| {
        // The paper's Appendix C: r = (l1 + l2)/20 · sqrt(m_i / (m1 + m2)).
        ((reach / 20.0 * (mi / mtot).sqrt() * px_per_m * 1.2).round() as u32).max(3)
    };
    let (r1, r2) = if single {
        (radius(scene.m[0]), radius(scene.m[1]))
    } else {
        let s = 0.6;
        (
            ((radius(scene.m[0]) as f64 * s) as u32).max(2),
            ((radius(scene.m[1]) as f64 * s) as u32).max(2),
        )
    };
    for (j, m) in scene.motions.iter().enumerate() {
        let (e, t) = (m.elbow[i], m.tip[i]);
        let rod = if single {
            theme.rod.stroke_width(rod_w)
        } else {
            theme
                .distinct(j, n)
                .mix(0.6)
                .stroke_width((rod_w / 2).max(1))
        };
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (e[0], e[1]), (t[0], t[1])],
                rod,
            )))
            .draw_err()?;
        let (c1, c2) = if single {
            (theme.color(0), theme.color(1))
        } else {
            (theme.distinct(j, n), theme.distinct(j, n))
        };
        chart
            .draw_series([
                Circle::new((e[0], e[1]), r1, c1.filled()),
                Circle::new((t[0], t[1]), r2, c2.filled()),
            ])
            .draw_err()?;
        if single {
            chart
                .draw_series([
                    Circle::new((e[0], e[1]), r1, theme.rod.stroke_width(1)),
                    Circle::new((t[0], t[1]), r2, theme.rod.stroke_width(1)),
                ])
                .draw_err()?;
        }
    }
    chart
        .draw_series(std::iter::once(Circle::new(
            (0.0, 0.0),
            (rod_w + 2).max(4),
            theme.pivot.filled(),
        )))
        .draw_err()?;

    if let Some(tq) = &scene.torques {
        let m = first;
        let Some(tau) = tq.tau.get(i) else {
            return Err(PlotError::NoData(format!("no torque for frame {k}")));
        };
        // The joints in the frame's pixels, and the links' directions as
        // angles in the y-up sense (pixel y grows downwards).
        let base = area.get_base_pixel();
        let to_px = |p: [f64; 2]| {
            let (x, y) = chart.backend_coord(&(p[0], p[1]));
            ((x - base.0) as f64, (y - base.1) as f64)
        };
        let (o, e, t) = (to_px([0.0, 0.0]), to_px(m.elbow[i]), to_px(m.tip[i]));
        let link1 = -(e.1 - o.1).atan2(e.0 - o.0);
        let link2 = -(t.1 - e.1).atan2(t.0 - e.0);
        let r_arc = (r1.max(r2) as f64 * 2.0 + 10.0).max(side / 15.0);
        let w = ((side / 110.0).round() as u32).clamp(2, 10);
        let lfs = (fs * 9 / 10).max(10);
        let [pos, neg] = torque_colors(theme);
        for j in 0..2 {
            if !tq.actuated[j] {
                continue;
            }
            let (c, start) = if j == 0 { (o, link1) } else { (e, link2) };
            let v = tau[j];
            let scale = tq.full_scale[j];
            let frac = if scale.is_finite() && scale > 0.0 {
                (v.abs() / scale).min(1.0)
            } else {
                0.0
            };
            let color = if v >= 0.0 { pos } else { neg };
            let sweep = v.signum() * frac * FULL_SPAN_DEG.to_radians();
            if frac > 0.005 {
                arc_arrow(area, c, r_arc, start, sweep, w, color)?;
            }
            // The value, outside the arc, in the widest gap between what
            // leaves the joint: at the pivot link 1 and the way to the tip
            // (link 2 may fold back over it), at the elbow both links.
            let free = if j == 0 {
                let to_tip = -(t.1 - o.1).atan2(t.0 - o.0);
                widest_gap(&[link1, to_tip])
            } else {
                widest_gap(&[link1 + std::f64::consts::PI, link2])
            };
            let value = crate::ticks::fixed(v, 1);
            let plus = if value.bytes().any(|b| (b'1'..=b'9').contains(&b)) && v > 0.0 {
                "+"
            } else {
                ""
            };
            let label = format!("τ{} = {plus}{value} N m", j + 1);
            let tw = 0.56 * lfs as f64 * label.chars().count() as f64;
            let d = r_arc + 6.0 + 0.5 * tw * free.cos().abs() + 0.6 * lfs as f64 * free.sin().abs();
            let (sw_px, sh_px) = area.dim_in_pixel();
            let lx = (c.0 + d * free.cos()).clamp(tw / 2.0 + 4.0, sw_px as f64 - tw / 2.0 - 4.0);
            let ly = (c.1 - d * free.sin()).clamp(
                header as f64 + lfs as f64,
                sh_px as f64 - footer as f64 - lfs as f64,
            );
            // A pale box under the value keeps it readable over the trails.
            let (bx, by) = (0.5 * tw + 3.0, 0.7 * lfs as f64);
            area.draw(&Rectangle::new(
                [
                    ((lx - bx).round() as i32, (ly - by).round() as i32),
                    ((lx + bx).round() as i32, (ly + by).round() as i32),
                ],
                theme.background.mix(0.85).filled(),
            ))
            .draw_err()?;
            area.draw(&Text::new(
                label,
                (lx.round() as i32, ly.round() as i32),
                (FONT, lfs)
                    .into_font()
                    .color(&color)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))
            .draw_err()?;
        }
    }

    // Overlay: time and energy of the first pendulum.
    let style = (FONT, fs).into_font().color(&theme.foreground);
    let t_now = first.t[i];
    let e0 = first.energy[0];
    let e = first.energy[i];
    let scale = e0.abs().max(1e-300);
    area.draw(&Text::new(
        format!("t = {} s", crate::ticks::fixed(t_now, 2)),
        (8, 6),
        style.clone().pos(Pos::new(HPos::Left, VPos::Top)),
    ))
    .draw_err()?;
    // A controlled run's energy changes by the torques' work: its drift
    // tells nothing; a switching run names who is in charge instead.
    let second = match &scene.torques {
        Some(tq) => {
            let switches = tq.lqr.iter().any(|b| *b) && tq.lqr.iter().any(|b| !*b);
            let mode = match tq.lqr.get(i) {
                Some(true) if switches => "\u{2003}LQR in charge",
                Some(false) if switches => "\u{2003}swing-up",
                _ => "",
            };
            format!("E = {} J{mode}", crate::ticks::fixed(e, 3))
        }
        None => format!(
            // An em space: SVG text collapses runs of plain spaces.
            "E = {} J\u{2003}ΔE/|E₀| = {}",
            crate::ticks::fixed(e, 4),
            crate::ticks::sci((e - e0) / scale, 2)
        ),
    };
    area.draw(&Text::new(
        second,
        (8, 8 + fs as i32 + 2),
        style.clone().pos(Pos::new(HPos::Left, VPos::Top)),
    ))
    .draw_err()?;
    if !scene.caption.is_empty() {
        area.draw(&Text::new(
            crate::ticks::typeset(&scene.caption),
            (8, h as i32 - 8),
            style.pos(Pos::new(HPos::Left, VPos::Bottom)),
        ))
        .draw_err()?;
    }
    Ok(())
}

/// The colours a frame of `scene` is made of (for the GIF palette).
pub fn scene_colors(theme: &Theme, scene: &Scene) -> Vec<RGBColor> {
    let n = scene.motions.len();
    let mut c = vec![theme.background, theme.foreground, theme.rod, theme.pivot];
    if n == 1 {
        c.extend([theme.color(0), theme.color(1)]);
    } else {
        c.extend((0..n).map(|j| theme.distinct(j, n)));
    }
    if scene.torques.is_some() {
        c.extend(torque_colors(theme));
    }
    c
}

/// Where frames go.
pub trait FrameSink {
    /// Add one frame of RGB pixels (`3 · width · height` bytes).
    ///
    /// # Errors
    /// Encoding or writing failures.
    fn push(&mut self, rgb: &[u8]) -> Result<(), PlotError>;
    /// Finish the file.
    ///
    /// # Errors
    /// Encoding or writing failures.
    fn finish(self: Box<Self>) -> Result<(), PlotError>;
}

/// The animation formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VideoFormat {
    /// Animated GIF (encoded here, no external program).
    Gif,
    /// H.264 in MP4 (needs `ffmpeg`).
    Mp4,
    /// VP9 in WebM (needs `ffmpeg`).
    Webm,
}

impl VideoFormat {
    /// The format named by `path`'s extension.
    ///
    /// # Errors
    /// [`PlotError::UnsupportedFormat`].
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("gif") => Ok(VideoFormat::Gif),
            Some("mp4") => Ok(VideoFormat::Mp4),
            Some("webm") => Ok(VideoFormat::Webm),
            _ => Err(PlotError::UnsupportedFormat {
                path: path.to_path_buf(),
                expected: ".gif, .mp4 or .webm",
            }),
        }
    }

    /// The name, as the extension.
    pub fn name(self) -> &'static str {
        match self {
            VideoFormat::Gif => "GIF",
            VideoFormat::Mp4 => "MP4",
            VideoFormat::Webm => "WebM",
        }
    }
}

/// The first `program` on `PATH`.
pub fn find_program(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// A sink for `path` in `format`: GIF encoded here (palette trained on the
/// first frame and `colors`), MP4/WebM piped to `ffmpeg`.
///
/// # Errors
/// [`PlotError::MissingProgram`] when MP4/WebM is asked for and `ffmpeg` is
/// not on PATH; [`PlotError::Io`] when the file cannot be created.
pub fn open_sink(
    path: &Path,
    format: VideoFormat,
    size: (u32, u32),
    fps: f64,
    colors: &[RGBColor],
) -> Result<Box<dyn FrameSink>, PlotError> {
    match format {
        VideoFormat::Gif => Ok(Box::new(GifSink::new(path, size, fps, colors))),
        VideoFormat::Mp4 | VideoFormat::Webm => {
            Ok(Box::new(FfmpegSink::spawn(path, format, size, fps)?))
        }
    }
}

/// Time spent drawing and encoding (physics is the caller's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderTiming {
    /// Frames drawn.
    pub frames: usize,
    /// Drawing the frames.
    pub draw: Duration,
    /// Quantising, compressing and writing them.
    pub encode: Duration,
}

/// Draw every frame of `scene` and push it to `sink`; `progress(done,
/// total)` after each frame. Finishes the sink.
///
/// # Errors
/// Invalid options, drawing or encoding errors.
pub fn render(
    scene: &Scene,
    opts: &AnimationOptions,
    theme: &Theme,
    mut sink: Box<dyn FrameSink>,
    mut progress: impl FnMut(usize, usize),
) -> Result<RenderTiming, PlotError> {
    opts.validate()?;
    ensure_fonts();
    let (w, h) = opts.size;
    let frames = opts.frames();
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    let mut raster = Rasterizer::new((w, h), theme)?;
    let mut timing = RenderTiming {
        frames,
        ..RenderTiming::default()
    };
    for k in 0..frames {
        let t0 = Instant::now();
        let (svg, ()) = render_svg_with((w, h), |area| draw_frame(area, theme, scene, opts, k))?;
        raster.rasterize_into(&svg, &mut buf)?;
        let t1 = Instant::now();
        sink.push(&buf)?;
        timing.draw += t1 - t0;
        timing.encode += t1.elapsed();
        progress(k + 1, frames);
    }
    let t = Instant::now();
    sink.finish()?;
    timing.encode += t.elapsed();
    Ok(timing)
}

/// GIF frames with one global palette: NeuQuant (from `color_quant`)
/// trained on the first frame plus blends of the scene's colours with the
/// background, then a 15-bit lookup table per pixel. One palette keeps
/// colours steady from frame to frame and the per-frame cost at a table
/// look-up per pixel. After the first frame, each frame is stored as the
/// rectangle that changed, its unchanged pixels transparent (index
/// [`TRANSPARENT`]) over the previous frame, which it keeps: anti-aliased
/// frames have many shades, and most of them stay from frame to frame.
struct GifSink {
    path: PathBuf,
    size: (u32, u32),
    fps: f64,
    colors: Vec<RGBColor>,
    data: Vec<u8>,
    encoder: Option<gif::Encoder<Vec<u8>>>,
    nq: Option<color_quant::NeuQuant>,
    lut: Vec<u8>,
    filled: Vec<bool>,
    indices: Vec<u8>,
    /// The picture shown so far (palette indices).
    shown: Vec<u8>,
    /// The changed rectangle of a frame.
    delta: Vec<u8>,
    frame: usize,
}

/// The palette index left free for "unchanged" pixels.
const TRANSPARENT: u8 = 255;

impl GifSink {
    fn new(path: &Path, size: (u32, u32), fps: f64, colors: &[RGBColor]) -> Self {
        Self {
            path: path.to_path_buf(),
            size,
            fps,
            colors: colors.to_vec(),
            data: Vec::new(),
            encoder: None,
            nq: None,
            lut: vec![0; 1 << 15],
            filled: vec![false; 1 << 15],
            indices: vec![0; size.0 as usize * size.1 as usize],
            shown: Vec::new(),
            delta: Vec::new(),
            frame: 0,
        }
    }

    fn start(&mut self, rgb: &[u8]) -> Result<(), PlotError> {
        let bg = self
            .colors
            .first()
            .copied()
            .unwrap_or(RGBColor(255, 255, 255));
        // Training set: every 4th pixel of the frame, plus each scene colour
        // blended with the background at 16 levels (repeated, so trails and
        // anti-aliased edges that appear later have their shades).
        let mut sample: Vec<u8> = Vec::with_capacity(rgb.len() / 3 + 4096 * 4);
        for px in rgb.chunks_exact(3).step_by(4) {
            sample.extend_from_slice(&[px[0], px[1], px[2], 255]);
        }
        for _ in 0..24 {
            for c in &self.colors {
                for l in 0..16 {
                    let a = l as f64 / 15.0;
                    let mix = |x: u8, y: u8| (x as f64 * a + y as f64 * (1.0 - a)).round() as u8;
                    sample.extend_from_slice(&[
                        mix(c.0, bg.0),
                        mix(c.1, bg.1),
                        mix(c.2, bg.2),
                        255,
                    ]);
                }
            }
        }
        // 255 colours: index 255 stays free for the transparent pixels.
        let nq = color_quant::NeuQuant::new(10, TRANSPARENT as usize, &sample);
        let mut palette = nq.color_map_rgb();
        palette.resize(768, 0);
        // The background exactly.
        let bi = nq.index_of(&[bg.0, bg.1, bg.2, 255]);
        palette[3 * bi..3 * bi + 3].copy_from_slice(&[bg.0, bg.1, bg.2]);
        let mut enc = gif::Encoder::new(
            Vec::with_capacity(1 << 20),
            self.size.0 as u16,
            self.size.1 as u16,
            &palette,
        )
        .map_err(|e| PlotError::Encode(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        self.encoder = Some(enc);
        self.nq = Some(nq);
        Ok(())
    }
}

impl FrameSink for GifSink {
    fn push(&mut self, rgb: &[u8]) -> Result<(), PlotError> {
        if self.encoder.is_none() {
            self.start(rgb)?;
        }
        let (Some(nq), Some(enc)) = (&self.nq, &mut self.encoder) else {
            return Err(PlotError::Encode("the GIF encoder did not start".into()));
        };
        for (px, out) in rgb.chunks_exact(3).zip(self.indices.iter_mut()) {
            let key = ((px[0] as usize >> 3) << 10)
                | ((px[1] as usize >> 3) << 5)
                | (px[2] as usize >> 3);
            if !self.filled[key] {
                self.lut[key] = nq.index_of(&[px[0], px[1], px[2], 255]) as u8;
                self.filled[key] = true;
            }
            *out = self.lut[key];
        }
        // Delays in 1/100 s, rounded so that their sum keeps the frame rate.
        let cs = |k: usize| (k as f64 * 100.0 / self.fps).round() as u64;
        let delay = (cs(self.frame + 1) - cs(self.frame)).max(1) as u16;
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let frame = if self.shown.is_empty() {
            self.shown = self.indices.clone();
            gif::Frame {
                width: w as u16,
                height: h as u16,
                delay,
                buffer: std::borrow::Cow::Borrowed(&self.indices),
                ..gif::Frame::default()
            }
        } else {
            // The rectangle of changed pixels (one pixel when none changed).
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            for (i, (a, b)) in self.indices.iter().zip(&self.shown).enumerate() {
                if a != b {
                    let (x, y) = (i % w, i / w);
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                }
            }
            if x0 >= x1 {
                (x0, y0, x1, y1) = (0, 0, 1, 1);
            }
            self.delta.clear();
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = y * w + x;
                    let v = self.indices[i];
                    self.delta
                        .push(if v == self.shown[i] { TRANSPARENT } else { v });
                    self.shown[i] = v;
                }
            }
            gif::Frame {
                left: x0 as u16,
                top: y0 as u16,
                width: (x1 - x0) as u16,
                height: (y1 - y0) as u16,
                delay,
                dispose: gif::DisposalMethod::Keep,
                transparent: Some(TRANSPARENT),
                buffer: std::borrow::Cow::Borrowed(&self.delta),
                ..gif::Frame::default()
            }
        };
        enc.write_frame(&frame)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        self.frame += 1;
        Ok(())
    }

    fn finish(mut self: Box<Self>) -> Result<(), PlotError> {
        let Some(enc) = self.encoder.take() else {
            return Err(PlotError::NoData("no frames".into()));
        };
        self.data = enc
            .into_inner()
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        write_atomic(&self.path, &self.data)
    }
}

/// Frames piped as raw RGB to `ffmpeg`, which writes a temporary file in the
/// target's folder that is renamed when it succeeds.
struct FfmpegSink {
    child: Child,
    stdin: Option<ChildStdin>,
    tmp: PathBuf,
    path: PathBuf,
}

impl FfmpegSink {
    fn spawn(
        path: &Path,
        format: VideoFormat,
        size: (u32, u32),
        fps: f64,
    ) -> Result<Self, PlotError> {
        let Some(ffmpeg) = find_program("ffmpeg") else {
            return Err(PlotError::MissingProgram {
                program: "ffmpeg",
                format: format.name(),
            });
        };
        let ext = if format == VideoFormat::Mp4 {
            "mp4"
        } else {
            "webm"
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.{}.tmp.{ext}", std::process::id()));
        let mut cmd = Command::new(ffmpeg);
        cmd.args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pixel_format",
            "rgb24",
        ])
        .arg("-video_size")
        .arg(format!("{}x{}", size.0, size.1))
        .arg("-framerate")
        .arg(format!("{fps}"))
        .args([
            "-i",
            "-",
            "-an",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ]);
        if format == VideoFormat::Mp4 {
            cmd.args([
                "-c:v",
                "libx264",
                "-preset",
                "medium",
                "-crf",
                "20",
                "-movflags",
                "+faststart",
            ]);
        } else {
            cmd.args([
                "-c:v",
                "libvpx-vp9",
                "-b:v",
                "0",
                "-crf",
                "32",
                "-row-mt",
                "1",
            ]);
        }
        cmd.arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = cmd.spawn().map_err(|source| PlotError::Io {
            path: PathBuf::from("ffmpeg"),
            source,
        })?;
        let stdin = child.stdin.take();
        Ok(Self {
            child,
            stdin,
            tmp,
            path: path.to_path_buf(),
        })
    }

    fn failure(&mut self) -> PlotError {
        let _ = self.stdin.take();
        let mut msg = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            let _ = std::io::Read::read_to_string(&mut e, &mut msg);
        }
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.tmp);
        PlotError::Encode(format!("ffmpeg failed: {}", msg.trim()))
    }
}

impl FrameSink for FfmpegSink {
    fn push(&mut self, rgb: &[u8]) -> Result<(), PlotError> {
        let ok = match &mut self.stdin {
            Some(s) => s.write_all(rgb).is_ok(),
            None => false,
        };
        if ok {
            Ok(())
        } else {
            Err(self.failure())
        }
    }

    fn finish(mut self: Box<Self>) -> Result<(), PlotError> {
        drop(self.stdin.take());
        let status = self.child.wait().map_err(|source| PlotError::Io {
            path: PathBuf::from("ffmpeg"),
            source,
        })?;
        if !status.success() {
            return Err(self.failure());
        }
        std::fs::rename(&self.tmp, &self.path).map_err(|source| PlotError::Io {
            path: self.path.clone(),
            source,
        })
    }
}
