//! `dpend plot KIND` and `dpend animate`: pictures and animations (dpend-plot).

use crate::args::{
    FrictionArgs, IntegratorArg, MethodArg, ScenarioArgs, SolverArgs, MAP_MAX_CROSSINGS,
    MAP_SEED_ANGLE, MAP_SEED_OMEGA, MAP_T_END,
};
use crate::error::note;
use crate::error::{Num, UsageError};
use crate::scenario::{layered, start_warnings, Layered};
use clap::{Args, ValueEnum};
use dpend::analysis::linearize::{linearization_error, LinErrOptions};
use dpend::analysis::lyapunov::{largest_exponent, separation, BenettinOptions, SeparationOptions};
use dpend::analysis::poincare::{
    fixed_energy_map, section_orbit, seed_grid, PoincareSection, SectionRun,
};
use dpend::analysis::spectrum::power_spectrum;
use dpend::analysis::{AnalysisError, Integrator};
use dpend::models::Pendulum;
use dpend::ode::{Output, Record};
use dpend_plot::animate::{self, AnimationOptions, Scene, VideoFormat};
use dpend_plot::{
    check_size, save, Figure, ImageFormat, LinErrPlot, LinErrSeries, LyapunovPlot, PhaseMatrix,
    PlotError, PoincarePlot, SpectrumPlot, Theme, TimeSeries, Trace,
};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The plot kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlotKind {
    /// The path of the outer bob, coloured by time (the paper's Figures 1, 2); --inner adds the inner bob.
    Trace,
    /// Angles, angular velocities, energies and the relative energy error against time (Figure 3).
    Timeseries,
    /// The 4×4 matrix of phase plots of (θ1, θ2, ω1, ω2) (Figure 5).
    Phase,
    /// Poincaré section θ2 = 0 (rising) projected on (θ1, ω1): one orbit, or a fixed-energy map with --energy.
    Poincare,
    /// Separation of two close trajectories (log scale) with its fitted slope, and the running Lyapunov estimate (Figure 4).
    Lyapunov,
    /// Power spectrum of an angle (--angle), with its peaks and the small-angle normal modes.
    Spectrum,
    /// Linearization error for several deflections of the shoulder (--deflect; the paper's §6.3).
    Linerr,
    /// Joint relative velocities with the stuck intervals shaded (Figures 6, 7): needs friction (e.g. --preset paper-stiction-slow).
    Stiction,
    /// A closed-loop run from the file `dpend control simulate -o` wrote (FILE.csv or FILE.json): angles, velocities, commanded and applied torques with the limits, the LQR's stretch and its handover.
    Control,
}

/// The angle whose spectrum is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AngleArg {
    /// θ1, link 1.
    Theta1,
    /// θ2, link 2.
    Theta2,
}

/// `dpend plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// What to draw.
    #[arg(value_enum)]
    pub kind: PlotKind,
    /// control: the run, FILE.csv or FILE.json as `dpend control simulate -o` wrote it.
    #[arg(value_name = "FILE")]
    pub file: Option<PathBuf>,
    /// The picture: FILE.png or FILE.svg (the extension picks the format; written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE.png|svg")]
    pub output: PathBuf,
    /// Width, px, 64..=8192 [default: the kind's, e.g. 900].
    #[arg(long)]
    pub width: Option<u32>,
    /// Height, px, 64..=8192 [default: the kind's, e.g. 600].
    #[arg(long)]
    pub height: Option<u32>,
    /// The title [default: what is drawn, and from which scenario].
    #[arg(long)]
    pub title: Option<String>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub solver: SolverArgs,
    /// trace: also draw the inner bob.
    #[arg(long)]
    pub inner: bool,
    /// phase: do not wrap the angles into (−π, π].
    #[arg(long)]
    pub no_wrap: bool,
    /// poincare: a fixed-energy map of many orbits at this energy, J (else the scenario's orbit).
    #[arg(long)]
    pub energy: Option<f64>,
    /// poincare map: seeds of θ1 over FROM:TO:N, rad (degrees with --degrees) [default: -3:3:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_angle: Option<String>,
    /// poincare map: seeds of ω1 over FROM:TO:N, rad/s (deg/s with --degrees) [default: -6:6:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_omega: Option<String>,
    /// poincare: draw the periodic orbits of this file (`dpend orbits --format json`, at the same energy) on the section: elliptic ones as circles, hyperbolic ones as crosses.
    #[arg(long, value_name = "FILE.json")]
    pub orbits: Option<PathBuf>,
    /// poincare: stop each orbit after this many crossings, >= 1 [default: none for one orbit, 500 per orbit of a map].
    #[arg(long)]
    pub max_crossings: Option<usize>,
    /// spectrum: which angle.
    #[arg(long, value_enum, default_value_t = AngleArg::Theta1)]
    pub angle: AngleArg,
    /// spectrum: highest frequency shown, Hz, > 0 [default: where 99.9 % of the power lies].
    #[arg(long)]
    pub f_max: Option<f64>,
    /// lyapunov: initial separation of the two trajectories, > 0 [default: 1e-8].
    #[arg(long)]
    pub d0: Option<f64>,
    /// lyapunov: averaging time of the running Benettin estimate, s, > 0 [default: 300].
    #[arg(long)]
    pub average: Option<f64>,
    /// linerr: deflections of the shoulder, comma-separated, rad (degrees with --degrees) [default: 2°,5°, the paper's].
    #[arg(long, value_name = "D1,D2,...", allow_hyphen_values = true)]
    pub deflect: Option<String>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub friction: FrictionArgs,
    /// No warnings or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `dpend animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// The animation: FILE.gif (encoded by dpend), FILE.mp4 or FILE.webm (need ffmpeg on PATH).
    #[arg(long, short = 'o', value_name = "FILE.gif|mp4|webm")]
    pub output: PathBuf,
    /// Frames per second, 1..=120.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Playback length, s, > 0.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Width, px, 64..=4096.
    #[arg(long, default_value_t = 480)]
    pub width: u32,
    /// Height, px, 64..=4096.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Playback speed: simulated seconds per second of playback, > 0.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Length of the fading trails, simulated seconds, >= 0 (0: none).
    #[arg(long, default_value_t = 2.0)]
    pub trail: f64,
    /// Animate a closed-loop run instead: the file `dpend control simulate -o` wrote (FILE.csv or FILE.json), with the torque at each driven joint drawn as an arc; the model (its lengths) from the same --config/--preset/model flags as the run; the animation ends with the run.
    #[arg(long, value_name = "FILE")]
    pub control: Option<PathBuf>,
    /// Number of pendulums, 1..=500, started `--spread` apart in θ1.
    #[arg(long, default_value_t = 1)]
    pub ensemble: usize,
    /// Difference of θ1 between neighbouring members of the ensemble, rad (degrees with --degrees), > 0.
    #[arg(long, default_value_t = 1e-6)]
    pub spread: f64,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Integrator [default: dop853].
    #[arg(long, value_enum)]
    pub method: Option<IntegratorArg>,
    /// Relative tolerance, in (0, 1) [default: 1e-10].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, >= 0 [default: 1e-10].
    #[arg(long)]
    pub atol: Option<f64>,
    /// No progress bar, warnings or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// The section points of the periodic orbits in `path` (the JSON of
/// `dpend orbits`: one orbit or a search), `(point, elliptic)`; their
/// energy must be the map's.
fn orbit_points(path: &Path, energy: Option<f64>) -> anyhow::Result<Vec<([f64; 2], bool)>> {
    let name = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| usage(format!("cannot read the orbits file {name}: {e}")))?;
    let doc: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| usage(format!("the orbits file {name} is not JSON: {e}")))?;
    let summary = &doc["summary"];
    let orbits: Vec<&serde_json::Value> = match summary.get("orbits").and_then(|o| o.as_array()) {
        Some(list) => list.iter().collect(),
        None if summary.get("section_points").is_some() => vec![summary],
        None => {
            return Err(usage(format!(
                "the orbits file {name} has no orbits (write it with `dpend orbits --energy E --seed ... --format json` or a search)"
            )))
        }
    };
    let mut out = Vec::new();
    for o in orbits {
        let e = o["energy"].as_f64().unwrap_or(f64::NAN);
        match energy {
            Some(want) if (e - want).abs() <= 1e-9 * want.abs().max(1.0) => {}
            Some(want) => {
                return Err(usage(format!(
                    "the orbits in {name} are at E = {e} J, the map at E = {want} J: they lie on another section"
                )))
            }
            None => {
                return Err(usage(
                    "--orbits draws periodic orbits on a fixed-energy map: give --energy".to_string(),
                ))
            }
        }
        let elliptic = o["stability"].as_str() == Some("elliptic");
        let pts = o["section_points"].as_array().ok_or_else(|| {
            usage(format!(
                "the orbits file {name}: an orbit without section_points"
            ))
        })?;
        for pt in pts {
            let xy = [pt[0].as_f64(), pt[1].as_f64()];
            match xy {
                [Some(x), Some(y)] if x.is_finite() && y.is_finite() => {
                    out.push(([x, y], elliptic))
                }
                _ => {
                    return Err(usage(format!(
                        "the orbits file {name}: a section point is not two numbers"
                    )))
                }
            }
        }
    }
    Ok(out)
}

fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

fn usage_or(e: AnalysisError) -> anyhow::Error {
    match e {
        AnalysisError::InvalidOption { .. } => usage(e.to_string()),
        other => other.into(),
    }
}

/// Bad formats, sizes and options are usage errors (exit code 2).
fn plot_err(e: PlotError) -> anyhow::Error {
    match e {
        PlotError::UnsupportedFormat { .. }
        | PlotError::InvalidSize { .. }
        | PlotError::InvalidOption { .. } => usage(e.to_string()),
        other => other.into(),
    }
}

/// Parse `FROM:TO:N`.
fn range(field: &str, text: &str, scale: f64) -> Result<([f64; 2], usize), UsageError> {
    let bad = || {
        UsageError(format!(
            "`{field}` = {text}: expected FROM:TO:N (two numbers and a count from 1 to 100)"
        ))
    };
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let a: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let b: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) || n == 0 || n > 100 {
        return Err(bad());
    }
    Ok(([a * scale, b * scale], n))
}

fn scenario_name(l: &Layered) -> String {
    match (l.preset_name(), l.rig()) {
        (Some(p), Some(r)) => format!("--preset {p}, {}", r.source),
        (None, Some(r)) => r.source.clone(),
        (Some(p), None) => format!("--preset {p}"),
        (None, None) => "custom scenario".into(),
    }
}

/// Sample `(t, canonical state)` every `dt` over `[0, t_end]`.
fn samples(
    p: &Pendulum,
    y0: [f64; 4],
    integ: &Integrator,
    t_end: f64,
    dt: f64,
) -> anyhow::Result<(Vec<f64>, Vec<[f64; 4]>)> {
    if t_end / dt > 2e6 {
        return Err(usage(format!(
            "`--t-end` / `--dt` = {} / {} give more than 2e6 samples, more than a picture can show; \
             raise --dt or lower --t-end",
            Num(t_end),
            Num(dt)
        )));
    }
    let (mut t, mut y) = (Vec::new(), Vec::new());
    integ.run(*p, 0.0, y0, t_end, &Output::Every(dt), &[], |r| {
        if let Record::Sample { t: tt, y: yy } = r {
            t.push(*tt);
            y.push(*yy);
        }
    })?;
    Ok((t, y))
}

fn deg_scale(degrees: bool) -> f64 {
    if degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    }
}

/// The most points a picture takes (samples of a curve, crossings of a
/// section): more cannot be told apart, and memory stays bounded.
const PLOT_MAX_POINTS: usize = 2_000_000;

/// `dpend plot KIND`.
pub fn plot(args: &PlotArgs) -> anyhow::Result<()> {
    ImageFormat::from_path(&args.output).map_err(plot_err)?;
    if args.kind == PlotKind::Control {
        return plot_control(args);
    }
    if let Some(f) = &args.file {
        return Err(usage(format!(
            "a FILE ({}) applies only to `dpend plot control FILE`",
            f.display()
        )));
    }
    let l = layered(&args.scenario.sources(&args.solver))?;
    if args.kind != PlotKind::Stiction {
        l.require_free("plot")?;
        if l.forces_besides_rig(&args.friction)?.is_some() {
            return Err(usage(
                "the friction and drive flags apply only to `dpend plot stiction`",
            ));
        }
    }
    let p = l.pendulum()?;
    if !args.quiet {
        let analysis = (args.kind != PlotKind::Stiction).then_some("plot");
        for w in l.model_warnings(&p, analysis) {
            note!("warning: {w}");
        }
    }
    let integ = l.integrator(1e-10)?;
    let theme = Theme::default();
    let from = scenario_name(&l);
    let title = |what: &str| {
        args.title
            .clone()
            .unwrap_or_else(|| format!("{what} ({from})"))
    };
    // Kinds that follow one orbit need its start.
    let y0 = match args.kind {
        PlotKind::Linerr => None,
        PlotKind::Poincare if args.energy.is_some() => None,
        _ => {
            let y0 = l.initial_state(&p)?;
            if !args.quiet {
                for w in start_warnings(&p, &y0, l.preset_name()) {
                    note!("warning: {w}");
                }
            }
            Some(y0)
        }
    };
    let y0 = y0.unwrap_or([0.0; 4]);
    let not_for = |given: bool, flag: &str, kinds: &str| -> anyhow::Result<()> {
        if given {
            Err(usage(format!(
                "--{flag} applies only to `dpend plot {kinds}`"
            )))
        } else {
            Ok(())
        }
    };
    let k = args.kind;
    not_for(args.inner && k != PlotKind::Trace, "inner", "trace")?;
    not_for(args.no_wrap && k != PlotKind::Phase, "no-wrap", "phase")?;
    not_for(
        (args.energy.is_some()
            || args.seed_angle.is_some()
            || args.seed_omega.is_some()
            || args.max_crossings.is_some())
            && k != PlotKind::Poincare,
        "energy/--seed-angle/--seed-omega/--max-crossings",
        "poincare",
    )?;
    not_for(
        args.f_max.is_some() && k != PlotKind::Spectrum,
        "f-max",
        "spectrum",
    )?;
    not_for(
        (args.d0.is_some() || args.average.is_some()) && k != PlotKind::Lyapunov,
        "d0/--average",
        "lyapunov",
    )?;
    not_for(
        args.deflect.is_some() && k != PlotKind::Linerr,
        "deflect",
        "linerr",
    )?;

    let has_friction = {
        let f = &args.friction;
        f.shoulder_friction.is_some()
            || f.elbow_friction.is_some()
            || f.smooth_friction.is_some()
            || f.shoulder_torque.is_some()
            || f.elbow_torque.is_some()
            || f.pivot.is_some()
            || f.sensors
    };
    not_for(
        has_friction && k != PlotKind::Stiction,
        "shoulder-friction/--elbow-friction/--smooth-friction/--*-torque/--pivot/--sensors",
        "stiction",
    )?;

    // Size is checked before the (possibly long) computation.
    let probe = |default: (u32, u32)| -> anyhow::Result<()> {
        check_size((
            args.width.unwrap_or(default.0),
            args.height.unwrap_or(default.1),
        ))
        .map_err(plot_err)
    };
    probe((900, 600))?;

    match args.kind {
        PlotKind::Trace | PlotKind::Timeseries | PlotKind::Phase => {
            let t_end = l.t_end(true, 25.0)?;
            let dt = l.dt()?;
            let (t, y) = samples(&p, y0, &integ, t_end, dt)?;
            match args.kind {
                PlotKind::Trace => {
                    let pos: Vec<_> = y.iter().map(|s| p.positions(s)).collect();
                    let links = p.links();
                    let fig = Trace {
                        t,
                        tip: pos.iter().map(|q| q.tip).collect(),
                        elbow: args.inner.then(|| pos.iter().map(|q| q.elbow).collect()),
                        l: [links[0].l, links[1].l],
                        title: title(&format!(
                            "Trace of the {}, t = 0 to {t_end} s",
                            if args.inner { "bobs" } else { "outer bob" }
                        )),
                    };
                    emit(args, &fig, &theme)?;
                }
                PlotKind::Timeseries => {
                    let e: Vec<_> = y.iter().map(|s| p.energy(s)).collect();
                    let fig = TimeSeries {
                        state: y.iter().map(|s| p.velocity_state(s)).collect(),
                        energy_scale: p.energy_scale(e[0].total),
                        energy: e
                            .iter()
                            .map(|e| [e.kinetic, e.potential, e.total])
                            .collect(),
                        t,
                        title: title("Angles, angular velocities and energy"),
                    };
                    emit(args, &fig, &theme)?;
                }
                _ => {
                    let fig = PhaseMatrix {
                        state: y.iter().map(|s| p.velocity_state(s)).collect(),
                        wrap: !args.no_wrap,
                        title: title("The state variables against each other"),
                    };
                    emit(args, &fig, &theme)?;
                }
            }
        }
        PlotKind::Poincare => {
            if args.solver.dt.is_some() || args.solver.step.is_some() {
                return Err(usage(
                    "`dt` and `step` do not apply to poincare (crossings are events)",
                ));
            }
            if args.max_crossings == Some(0) {
                return Err(usage("invalid value for `max_crossings`: 0 (must be >= 1)"));
            }
            let sec = PoincareSection::default();
            let solver = l.integrator(1e-11)?;
            let (points, what) = if let Some(e) = args.energy {
                if !e.is_finite() {
                    return Err(usage(format!(
                        "invalid value for `energy`: {} (must be finite)",
                        Num(e)
                    )));
                }
                let s = deg_scale(args.scenario.state.degrees);
                let (ra, na) = range(
                    "seed-angle",
                    args.seed_angle.as_deref().unwrap_or(MAP_SEED_ANGLE),
                    s,
                )?;
                let (rw, nw) = range(
                    "seed-omega",
                    args.seed_omega.as_deref().unwrap_or(MAP_SEED_OMEGA),
                    s,
                )?;
                let seeds = seed_grid(ra, na, rw, nw).map_err(usage_or)?;
                let run = SectionRun {
                    t_end: l.t_end(false, MAP_T_END)?,
                    max_crossings: {
                        let k = args.max_crossings.unwrap_or(MAP_MAX_CROSSINGS);
                        crate::error::check_memory(
                            seeds.len() as f64 * k as f64,
                            64.0,
                            "the seeds (--seed-angle × --seed-omega) × --max-crossings",
                        )?;
                        Some(k)
                    },
                    solver,
                };
                let map = fixed_energy_map(&p, &sec, e, &seeds, &run).map_err(usage_or)?;
                if !args.quiet {
                    note!(
                        "fixed-energy map at E = {e} J: {} of {} seeds inside the allowed region, {} crossings",
                        map.seeds.len(),
                        seeds.len(),
                        map.crossings.len()
                    );
                }
                (
                    map.crossings
                        .iter()
                        .map(|c| (c.orbit, c.point))
                        .collect::<Vec<_>>(),
                    format!(
                        "Poincaré map at E = {e} J: θ2 = 0, ω2 > 0; {} orbits",
                        map.seeds.len()
                    ),
                )
            } else {
                let run = SectionRun {
                    t_end: l.t_end(false, 1000.0)?,
                    // A picture shows at most 2e6 points: the orbit stops there.
                    max_crossings: match args.max_crossings {
                        Some(k) if k > PLOT_MAX_POINTS => {
                            return Err(usage(format!(
                                "invalid value for `max_crossings`: {k} (a picture shows at most {PLOT_MAX_POINTS} points)"
                            )))
                        }
                        Some(k) => Some(k),
                        None => Some(PLOT_MAX_POINTS),
                    },
                    solver,
                };
                let c = section_orbit(&p, y0, &sec, &run).map_err(usage_or)?;
                if !args.quiet {
                    note!("{} crossings of θ2 = 0 up to t = {} s", c.len(), run.t_end);
                }
                (
                    c.iter().map(|c| (0, c.point)).collect(),
                    format!("Poincaré section θ2 = 0, ω2 > 0 ({} crossings)", c.len()),
                )
            };
            let fixed_points = match &args.orbits {
                Some(path) => orbit_points(path, args.energy)?,
                None => Vec::new(),
            };
            let fig = PoincarePlot {
                points,
                x_label: "θ1 (rad)".into(),
                y_label: "ω1 (rad/s)".into(),
                title: if args.energy.is_some() {
                    args.title.clone().unwrap_or(what)
                } else {
                    title(&what)
                },
                fixed_points,
            };
            emit(args, &fig, &theme)?;
        }
        PlotKind::Lyapunov => {
            let d = SeparationOptions::default();
            let sep = SeparationOptions {
                d0: args.d0.unwrap_or(d.d0),
                duration: l.t_end(false, d.duration)?,
                dt: l.dt()?,
                integrator: integ,
                ..d
            };
            crate::error::check_memory(sep.duration / sep.dt + 1.0, 64.0, "`--t-end` / `--dt`")?;
            let s = separation(&p, 0.0, y0, &sep).map_err(usage_or)?;
            let b = BenettinOptions::default();
            let ben = BenettinOptions {
                d0: sep.d0,
                duration: args.average.unwrap_or(300.0),
                integrator: integ,
                ..b
            };
            let r = largest_exponent(&p, 0.0, y0, &ben).map_err(usage_or)?;
            if !args.quiet {
                note!(
                    "separation slope {:.4} 1/s over [{:.2}, {:.2}] s; Benettin λ1 = {:.4} ± {:.4} 1/s over {} s",
                    s.fit.slope, s.fit.from, s.fit.to, r.exponent, r.uncertainty, ben.duration
                );
            }
            let fig = LyapunovPlot {
                t: s.t,
                ln_d: s.ln_d,
                fit: (s.fit.slope, s.fit.intercept, s.fit.from, s.fit.to),
                history: r.history,
                exponent: (r.exponent, r.uncertainty),
                title: title("Separation of two trajectories and the largest Lyapunov exponent"),
            };
            emit(args, &fig, &theme)?;
        }
        PlotKind::Spectrum => {
            let t_end = l.t_end(false, 200.0)?;
            let dt = l.dt()?;
            let (_, y) = samples(&p, y0, &integ, t_end, dt)?;
            let i = if args.angle == AngleArg::Theta1 { 0 } else { 1 };
            let x: Vec<f64> = y.iter().map(|s| s[i]).collect();
            let sp = power_spectrum(&x, dt).map_err(usage_or)?;
            if let Some(f) = args.f_max {
                if !(f.is_finite() && f > 0.0) {
                    return Err(usage(format!(
                        "invalid value for `f_max`: {} (must be > 0)",
                        Num(f)
                    )));
                }
            }
            let name = if i == 0 { "θ1" } else { "θ2" };
            let fig = SpectrumPlot {
                peaks: sp
                    .peaks(3)
                    .iter()
                    .map(|pk| {
                        let k = ((pk.freq / sp.df).round() as usize).min(sp.power.len() - 1);
                        (pk.freq, sp.power[k])
                    })
                    .collect(),
                freq: sp.freq,
                power: sp.power,
                modes: normal_modes(&p),
                signal: name.into(),
                f_max: args.f_max,
                title: title(&format!("Power spectrum of {name}, t = 0 to {t_end} s")),
            };
            emit(args, &fig, &theme)?;
        }
        PlotKind::Stiction => {
            let fig = stiction(
                args,
                &l,
                &p,
                y0,
                &integ,
                &title("Joint velocities and stiction"),
            )?;
            let [a, b] = fig.stuck_fraction();
            emit(args, &fig, &theme)?;
            if !args.quiet {
                note!(
                    "stuck {:.0} % (shoulder) and {:.0} % (elbow) of the time",
                    100.0 * a,
                    100.0 * b
                );
            }
        }
        PlotKind::Control => return plot_control(args),
        PlotKind::Linerr => {
            let deg = args.scenario.state.degrees;
            let list: Vec<f64> = match &args.deflect {
                None => vec![2f64.to_radians(), 5f64.to_radians()],
                Some(s) => s
                    .split(',')
                    .map(|v| {
                        v.trim()
                            .parse::<f64>()
                            .ok()
                            .filter(|x| x.is_finite())
                            .map(|x| x * deg_scale(deg))
                            .ok_or_else(|| {
                                usage(format!(
                                    "invalid --deflect list `{s}`: `{v}` is not a finite number"
                                ))
                            })
                    })
                    .collect::<anyhow::Result<_>>()?,
            };
            let d = LinErrOptions::default();
            let opts = LinErrOptions {
                t_end: l.t_end(false, d.t_end)?,
                dt: l.dt()?,
                ..d
            };
            crate::error::check_memory(
                list.len() as f64 * (opts.t_end / opts.dt + 1.0),
                crate::linearize::LINERR_SAMPLE_BYTES,
                "`--t-end` / `--dt` (times the deflections)",
            )?;
            let series = linearization_error(&p, &list, &opts).map_err(usage_or)?;
            let fig = LinErrPlot {
                series: series
                    .iter()
                    .map(|s| LinErrSeries {
                        label: format!("{}°", dpend_num(s.deflection.to_degrees())),
                        t: s.t.clone(),
                        theta1: s.nonlinear.iter().map(|v| v[0]).collect(),
                        theta1_lin: s.linear.iter().map(|v| v[0]).collect(),
                        error: (0..s.t.len()).map(|k| s.error(k)).collect(),
                    })
                    .collect(),
                title: title("Linearization error about hanging down, shoulder deflected"),
            };
            emit(args, &fig, &theme)?;
        }
    }
    if !args.quiet {
        note!("wrote {}", args.output.display());
    }
    Ok(())
}

/// `dpend plot control FILE`: the figure of `dpend control simulate --png`,
/// from the run's file.
fn plot_control(args: &PlotArgs) -> anyhow::Result<()> {
    let Some(path) = &args.file else {
        return Err(usage(
            "`dpend plot control` needs the run: dpend plot control FILE.csv|FILE.json -o FILE.png \
             (the file `dpend control simulate -o` writes)",
        ));
    };
    check_size((args.width.unwrap_or(1000), args.height.unwrap_or(1000))).map_err(plot_err)?;
    let run = crate::run_file::read(path, "FILE")?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = args.title.clone().unwrap_or_else(|| {
        format!(
            "Closed loop{}: {} driven ({name})",
            run.controller
                .as_deref()
                .map(|c| format!(", {c}"))
                .unwrap_or_default(),
            run.inputs()
        )
    });
    let fig = control_figure(&run, title);
    emit(args, &fig, &Theme::default())?;
    if !args.quiet {
        let handover = dpend_plot::ControlPlot::handover(&fig.t, &fig.lqr)
            .map(|t| format!("; LQR from {t:.3} s"))
            .unwrap_or_default();
        note!(
            "wrote {} ({} samples, t = {} to {} s{handover})",
            args.output.display(),
            run.t.len(),
            run.t[0],
            run.t[run.t.len() - 1]
        );
    }
    Ok(())
}

/// The closed-loop figure of a run read back from its file.
pub fn control_figure(run: &crate::run_file::Run, title: String) -> dpend_plot::ControlPlot {
    dpend_plot::ControlPlot {
        t: run.t.clone(),
        q: [0, 1].map(|j| run.x.iter().map(|x| x[j]).collect()),
        qd: [0, 1].map(|j| run.x.iter().map(|x| x[2 + j]).collect()),
        commanded: [0, 1].map(|j| run.commanded.iter().map(|u| u[j]).collect()),
        applied: [0, 1].map(|j| run.applied.iter().map(|u| u[j]).collect()),
        actuated: run.actuated,
        limit: run.limit,
        lqr: run.lqr.clone(),
        title,
    }
}

/// Write `fig` at the requested size (or its own).
fn emit<F: Figure>(args: &PlotArgs, fig: &F, theme: &Theme) -> anyhow::Result<()> {
    let d = fig.default_size();
    let size = (args.width.unwrap_or(d.0), args.height.unwrap_or(d.1));
    save(fig, &args.output, size, theme).map_err(plot_err)
}

fn dpend_num(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Small-angle normal-mode frequencies (Hz) about hanging down: the
/// eigenvalues of M⁻¹ G with M = [[J1, K + C], [K + C, J2]], G = diag(G1, G2).
fn normal_modes(p: &Pendulum) -> Vec<f64> {
    let [j1, j2, k, g1, g2] = p.coefficients();
    let k = k + p.coupling();
    // det(G − μ M) = 0: (J1 J2 − (K + C)²) μ² − (G1 J2 + G2 J1) μ + G1 G2 = 0.
    let a = j1 * j2 - k * k;
    let b = -(g1 * j2 + g2 * j1);
    let c = g1 * g2;
    let disc = b * b - 4.0 * a * c;
    if !(a > 0.0 && disc >= 0.0 && c > 0.0) {
        return vec![];
    }
    let mut v: Vec<f64> = [
        (-b - disc.sqrt()) / (2.0 * a),
        (-b + disc.sqrt()) / (2.0 * a),
    ]
    .iter()
    .filter(|mu| **mu > 0.0)
    .map(|mu| mu.sqrt() / std::f64::consts::TAU)
    .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// `dpend animate`.
pub fn animate(args: &AnimateArgs) -> anyhow::Result<()> {
    let format = VideoFormat::from_path(&args.output).map_err(plot_err)?;
    let opts = AnimationOptions {
        fps: args.fps,
        duration: args.duration,
        speed: args.speed,
        trail: args.trail,
        size: (args.width, args.height),
        ..AnimationOptions::default()
    };
    opts.validate().map_err(plot_err)?;
    // A frame shows speed/fps simulated seconds: beyond 1000x the motion is
    // a blur and the simulated span (duration × speed) unbounded work.
    if !(args.speed > 0.0 && args.speed <= 1000.0) {
        return Err(usage(format!(
            "invalid value for `speed`: {} (must be in (0, 1000] simulated seconds per second of playback)",
            Num(args.speed)
        )));
    }
    if !(1..=500).contains(&args.ensemble) {
        return Err(usage(format!(
            "invalid value for `ensemble`: {} (must be between 1 and 500)",
            args.ensemble
        )));
    }
    let spread = args.spread * deg_scale(args.scenario.state.degrees);
    if !(spread.is_finite() && spread > 0.0) {
        return Err(usage(format!(
            "invalid value for `spread`: {} (must be a finite number > 0)",
            Num(args.spread)
        )));
    }
    let solver = SolverArgs {
        method: args.method.map(|m| match m {
            IntegratorArg::Dopri5 => MethodArg::Dopri5,
            IntegratorArg::Dop853 => MethodArg::Dop853,
        }),
        rtol: args.rtol,
        atol: args.atol,
        ..SolverArgs::default()
    };
    let l = layered(&args.scenario.sources(&solver))?;
    if let Some(path) = &args.control {
        return animate_control(args, path, &l, opts, format);
    }
    l.require_free("animate")?;
    let p = l.pendulum()?;
    let y0 = l.initial_state(&p)?;
    let integ = l.integrator(1e-10)?;
    if !args.quiet {
        for w in l
            .model_warnings(&p, Some("animate"))
            .into_iter()
            .chain(start_warnings(&p, &y0, l.preset_name()))
        {
            note!("warning: {w}");
        }
    }
    // Members start spread apart in θ1 (same velocities).
    let v0 = p.velocity_state(&y0);
    let t_phys = std::time::Instant::now();
    let mut motions = Vec::with_capacity(args.ensemble);
    for j in 0..args.ensemble {
        let v = [v0[0] + j as f64 * spread, v0[1], v0[2], v0[3]];
        let y = p
            .canonical_from_velocities(v)
            .map_err(|e| usage(e.to_string()))?;
        motions.push(
            animate::sample_motion(&p, y, &integ, opts.t_end(), opts.sample_dt())
                .map_err(plot_err)?,
        );
    }
    let physics = t_phys.elapsed();
    let links = p.links();
    let from = match (l.preset_name(), l.rig()) {
        (_, Some(r)) => r.source.clone(),
        (Some(p), None) => p.to_string(),
        (None, None) => "custom scenario".to_string(),
    };
    let from = from.as_str();
    let caption = if args.ensemble > 1 {
        format!(
            "{from}: {} pendulums, θ1 {spread:.0e} rad apart",
            args.ensemble
        )
    } else if args.speed != 1.0 {
        format!("{from}, {}× speed", args.speed)
    } else {
        from.to_string()
    };
    let scene = Scene {
        l: [links[0].l, links[1].l],
        m: [links[0].m, links[1].m],
        motions,
        caption,
        torques: None,
    };
    write_animation(args, &scene, &opts, format, physics)
}

/// A closed-loop run's motion at the animation's sample times `k · dt`
/// (`k = 0..n`): the angles interpolated linearly between the run's samples
/// (along the shorter way round), the energy too; the torques and the mode
/// held from the last sample at or before each time (the controller holds
/// its command between samples).
fn run_motion(
    p: &Pendulum,
    run: &crate::run_file::Run,
    dt: f64,
    n: usize,
) -> (animate::Motion, Vec<[f64; 2]>, Vec<bool>) {
    let t0 = run.t[0];
    let last = run.t.len() - 1;
    let mut m = animate::Motion::default();
    let (mut tau, mut lqr) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let t = (t0 + k as f64 * dt).min(run.t[last]);
        let a = run.at_or_before(t);
        let b = (a + 1).min(last);
        let s = if b > a {
            ((t - run.t[a]) / (run.t[b] - run.t[a])).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let lerp = |u: f64, v: f64| u + s * dpend_control::wrap(v - u);
        let q1 = lerp(run.x[a][0], run.x[b][0]);
        let q2 = lerp(run.x[a][1], run.x[b][1]);
        let pos = p.positions(&[q1, q1 + q2, 0.0, 0.0]);
        m.t.push(t);
        m.elbow.push(pos.elbow);
        m.tip.push(pos.tip);
        m.energy.push(match &run.energy {
            Some(e) => e[a] + s * (e[b] - e[a]),
            // Without the column: the model's energy of the held sample.
            None => {
                let x = run.x[a];
                p.canonical_from_velocities([x[0], x[0] + x[1], x[2], x[2] + x[3]])
                    .map_or(f64::NAN, |y| p.energy(&y).total)
            }
        });
        tau.push(run.applied[a]);
        lqr.push(run.lqr[a]);
    }
    (m, tau, lqr)
}

/// `dpend animate --control FILE`.
fn animate_control(
    args: &AnimateArgs,
    path: &std::path::Path,
    l: &Layered,
    mut opts: AnimationOptions,
    format: VideoFormat,
) -> anyhow::Result<()> {
    if args.ensemble != 1 {
        return Err(usage(format!(
            "--ensemble {} does not apply to --control (the run is one pendulum)",
            args.ensemble
        )));
    }
    if args.method.is_some() || args.rtol.is_some() || args.atol.is_some() {
        return Err(usage(
            "--method, --rtol and --atol do not apply to --control (the run is already integrated)",
        ));
    }
    let run = crate::run_file::read(path, "--control")?;
    let p = l.pendulum()?;
    let t_phys = std::time::Instant::now();
    // The run's energy against the model's: a model other than the run's
    // draws wrong lengths.
    if let Some(e) = &run.energy {
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 1.0;
        for (x, ek) in run.x.iter().zip(e) {
            let v = [x[0], x[0] + x[1], x[2], x[2] + x[3]];
            if let Ok(y) = p.canonical_from_velocities(v) {
                worst = worst.max((p.energy(&y).total - ek).abs());
                scale = scale.max(ek.abs());
            }
        }
        if worst > 1e-6 * scale && !args.quiet {
            note!(
                "warning: --control {}: its energy column differs from the model's by up to {} J: \
                 give the model of the run (the --config, --preset or model flags of `dpend control \
                 simulate`)",
                path.display(),
                Num(worst)
            );
        }
    }
    // The animation ends with the run.
    let span = run.t[run.t.len() - 1] - run.t[0];
    let fit = (span / opts.frame_dt() + 1e-9).floor() as usize + 1;
    if fit < opts.frames() {
        opts.duration = fit as f64 / opts.fps;
        if !args.quiet {
            note!(
                "the run lasts {} s: the animation ends with it after {} s ({fit} frames)",
                Num(span),
                Num(opts.duration)
            );
        }
    }
    opts.validate().map_err(plot_err)?;
    let n = (opts.frames() - 1) * opts.substeps + 1;
    let (motion, tau, lqr) = run_motion(&p, &run, opts.sample_dt(), n);
    let full_scale = [0, 1].map(|j| {
        if run.limit[j].is_finite() && run.limit[j] > 0.0 {
            run.limit[j]
        } else {
            // No limit: the run's largest torque at that joint.
            let m = run.applied.iter().map(|u| u[j].abs()).fold(0.0, f64::max);
            if m > 0.0 {
                m
            } else {
                1.0
            }
        }
    });
    let physics = t_phys.elapsed();
    let links = p.links();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let scale_text = if run
        .limit
        .iter()
        .zip(run.actuated)
        .any(|(l, a)| a && l.is_finite())
    {
        "300° = the limit"
    } else {
        "300° = the largest"
    };
    let caption = format!(
        "{name}{}: torque arcs, {scale_text}{}",
        run.controller
            .as_deref()
            .map(|c| format!(" ({c})"))
            .unwrap_or_default(),
        if args.speed != 1.0 {
            format!("; {}× speed", args.speed)
        } else {
            String::new()
        }
    );
    let scene = Scene {
        l: [links[0].l, links[1].l],
        m: [links[0].m, links[1].m],
        motions: vec![motion],
        caption,
        torques: Some(animate::JointTorques {
            tau,
            actuated: run.actuated,
            full_scale,
            lqr,
        }),
    };
    write_animation(args, &scene, &opts, format, physics)
}

/// Render `scene` into `args.output`, with a progress bar and a summary.
fn write_animation(
    args: &AnimateArgs,
    scene: &Scene,
    opts: &AnimationOptions,
    format: VideoFormat,
    physics: std::time::Duration,
) -> anyhow::Result<()> {
    let theme = Theme::default();
    let sink = animate::open_sink(
        &args.output,
        format,
        opts.size,
        opts.fps,
        &animate::scene_colors(&theme, scene),
    )
    .map_err(plot_err)?;
    let frames = opts.frames() as u64;
    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(frames);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} frames, {elapsed} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b.set_message("rendering");
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let timing = animate::render(scene, opts, &theme, sink, |done, _| {
        bar.set_position(done as u64)
    })
    .map_err(plot_err);
    bar.finish_and_clear();
    let timing = timing?;
    if !args.quiet {
        note!(
            "wrote {} ({} frames, {}x{} at {} fps; physics {:.2} s, drawing {:.2} s, encoding {:.2} s)",
            args.output.display(),
            timing.frames,
            opts.size.0,
            opts.size.1,
            opts.fps,
            physics.as_secs_f64(),
            timing.draw.as_secs_f64(),
            timing.encode.as_secs_f64()
        );
    }
    Ok(())
}

/// The stick–slip run behind `dpend plot stiction`.
fn stiction(
    args: &PlotArgs,
    l: &Layered,
    p: &Pendulum,
    y0: [f64; 4],
    integ: &Integrator,
    title: &str,
) -> anyhow::Result<dpend_plot::StictionPlot> {
    use dpend::hybrid::{self, HybridPendulum, Options};
    let h = l.forces(&args.friction)?.ok_or_else(|| {
        usage(
            "`dpend plot stiction` needs friction: --preset paper-stiction-slow or \
             paper-stiction-fast, a [friction] section in the scenario file, or \
             --shoulder-friction/--elbow-friction",
        )
    })?;
    let model = HybridPendulum::new(p, h.friction, h.drives).map_err(|e| usage(e.to_string()))?;
    let opts = Options {
        method: match integ.method {
            dpend::analysis::Method::Dopri5 => hybrid::Method::Dopri5,
            dpend::analysis::Method::Dop853 => hybrid::Method::Dop853,
        },
        rtol: integ.rtol,
        atol: integ.atol,
        h_max: integ.h_max,
        max_steps: integ.max_steps,
        ..Options::default()
    };
    let t_end = l.t_end(true, 25.0)?;
    let dt = l.dt()?;
    // A sample: the automaton's state, mode and time, and the figure's copy.
    crate::error::check_memory(t_end / dt + 1.0, 160.0, "`--t-end` / `--dt`")?;
    let x0 = model.state_from_canonical(&y0);
    let (samples, _, _) = hybrid::solve(&model, 0.0, x0, t_end, &Output::Every(dt), &opts)?;
    let mut fig = dpend_plot::StictionPlot {
        t: Vec::with_capacity(samples.len()),
        velocity: [Vec::new(), Vec::new()],
        stuck: [Vec::new(), Vec::new()],
        title: title.to_string(),
    };
    for s in &samples {
        fig.t.push(s.t);
        for j in 0..2 {
            fig.velocity[j].push(s.x[2 + j]);
            fig.stuck[j].push(s.mode[j].is_stuck());
        }
    }
    Ok(fig)
}
