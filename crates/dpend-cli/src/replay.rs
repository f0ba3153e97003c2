//! `dpend replay`: a rig's log replayed through its model (`docs/rig.md`).
//!
//! Reads the log and the parameter file, integrates from the log's first
//! measured state driven by its torques (`dpend_rig::replay`), and writes
//! the simulated and measured signals side by side (CSV or JSON), the error
//! table on stderr, and with `--png` a picture of both. Everything is
//! computed before anything is written, and the files are staged and
//! renamed into place together: a failed run writes nothing.

use crate::args::Format;
use crate::error::{note, usage, Num, UsageError};
use crate::output::{commit_all, Csv, Exporter, Json, Staged};
use clap::{Args, ValueEnum};
use dpend_rig::identify::sig;
use dpend_rig::offsets::{replay_offsets, shift_angles, OffsetOptions};
use dpend_rig::{
    read_params, replay as run_replay, Hold, Layout, Log, Method, Replay, ReplayOptions, RigError,
    TorqueSource,
};
use serde_json::json;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Which torque drives the replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TorqueArg {
    /// The torque the motors report (tau_meas1/2; tau1/2 in the plain layout).
    Measured,
    /// The commanded torque (tau_con1/2; the platform layout only).
    Commanded,
}

/// How the torque between two log rows is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HoldArg {
    /// Zero-order hold: each row's torque until the next row.
    Zoh,
    /// Linear interpolation between rows.
    Linear,
}

/// The integrator of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReplayMethodArg {
    /// Classical RK4, one step per log interval (what the rig's own simulator does).
    Rk4,
    /// Adaptive Dormand–Prince 5(4) stopping at every log time (--rtol, --atol).
    Dopri5,
}

/// `dpend replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The rig's log: CSV with a header, the platform layout (time, pos_meas1, pos_meas2, vel_meas1, vel_meas2, tau_meas1/2, tau_con1/2, ...) or the plain one (time, pos1, pos2, vel1, vel2, tau1, tau2); s, rad, rad/s, N m.
    #[arg(long, value_name = "FILE.csv")]
    pub log: PathBuf,
    /// The rig's parameter file (YAML: m1 m2 l1 l2 r1 r2 I1 I2 Ir gr b1 b2 cf1 cf2 tl1 tl2 g; see docs/rig.md).
    #[arg(long, value_name = "FILE.yml")]
    pub params: PathBuf,
    /// Which torque column drives the model.
    #[arg(long, value_enum, default_value_t = TorqueArg::Measured)]
    pub torque: TorqueArg,
    /// The torque between log rows.
    #[arg(long, value_enum, default_value_t = HoldArg::Zoh)]
    pub hold: HoldArg,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = ReplayMethodArg::Rk4)]
    pub method: ReplayMethodArg,
    /// Relative tolerance of dopri5, in [0, 1) [default: 1e-9].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of dopri5, >= 0 [default: 1e-9].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Write the rows here (.csv or .json, or as --format says) instead of stdout; written whole or not at all.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Output format [default: by the extension of --output, else csv].
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Also draw the simulated and measured angles of both joints and their error (.png or .svg).
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// The log's angles are read from a zero this far from the hanging equilibrium (q_log = q + offset): `Q1,Q2` in rad, or `fit` to estimate them by the replay error (docs/identification.md, "Angle offsets"). The rows then hold the angles less the offsets.
    #[arg(long, value_name = "Q1,Q2|fit", allow_hyphen_values = true)]
    pub angle_offset: Option<String>,
    /// No report (columns, error table) or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `--angle-offset`: given, or to be fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
enum OffsetArg {
    Given([f64; 2]),
    Fit,
}

/// The checked `--angle-offset`.
fn offset_arg(args: &ReplayArgs) -> Result<Option<OffsetArg>, UsageError> {
    let Some(text) = args.angle_offset.as_deref() else {
        return Ok(None);
    };
    if text.trim() == "fit" {
        return Ok(Some(OffsetArg::Fit));
    }
    let bad = || {
        UsageError(format!(
            "--angle-offset {text}: give two angles in rad, `Q1,Q2`, each within ±{} (a quarter \
             turn), or `fit`",
            Num(dpend_rig::offsets::MAX_OFFSET)
        ))
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(bad());
    }
    let mut v = [0.0; 2];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.parse::<f64>().map_err(|_| bad())?;
        if x.is_nan() || x.abs() > dpend_rig::offsets::MAX_OFFSET {
            return Err(bad());
        }
    }
    Ok(Some(OffsetArg::Given(v)))
}

/// The columns of every output row.
pub const COLUMNS: [&str; 13] = [
    "t", "q1", "q2", "qd1", "qd2", "q1_sim", "q2_sim", "qd1_sim", "qd2_sim", "tau1", "tau2",
    "error_q1", "error_q2",
];

/// The default tolerances of `--method dopri5`.
const DEFAULT_TOL: f64 = 1e-9;

/// The output format: `--format`, else `--output`'s extension, else CSV.
fn format(args: &ReplayArgs) -> Result<Format, UsageError> {
    let by_ext = args.output.as_deref().map(|p| {
        match p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("csv") => Some(Format::Csv),
            Some("json") => Some(Format::Json),
            _ => None,
        }
    });
    match (args.format, by_ext) {
        (Some(f), Some(Some(e))) if f != e => usage(format!(
            "--format {} contradicts --output {}: leave one out",
            if f == Format::Csv { "csv" } else { "json" },
            args.output
                .as_deref()
                .map(Path::display)
                .map(|d| d.to_string())
                .unwrap_or_default()
        )),
        (Some(f), _) => Ok(f),
        (None, Some(Some(e))) => Ok(e),
        (None, Some(None)) => usage(format!(
            "--output {}: name a .csv or .json file, or say which with --format csv|json",
            args.output
                .as_deref()
                .map(Path::display)
                .map(|d| d.to_string())
                .unwrap_or_default()
        )),
        (None, None) => Ok(Format::Csv),
    }
}

/// The checked options.
fn options(args: &ReplayArgs) -> Result<ReplayOptions, UsageError> {
    let method = match args.method {
        ReplayMethodArg::Rk4 => {
            if args.rtol.is_some() || args.atol.is_some() {
                return usage(
                    "--rtol and --atol set the tolerances of --method dopri5; rk4 takes one step \
                     per log interval",
                );
            }
            Method::Rk4
        }
        ReplayMethodArg::Dopri5 => {
            let (rtol, atol) = (
                args.rtol.unwrap_or(DEFAULT_TOL),
                args.atol.unwrap_or(DEFAULT_TOL),
            );
            dpend::ode::Tolerance::<4>::new(rtol, atol).map_err(|e| UsageError(e.to_string()))?;
            Method::Dopri5 { rtol, atol }
        }
    };
    Ok(ReplayOptions {
        torque: match args.torque {
            TorqueArg::Measured => TorqueSource::Measured,
            TorqueArg::Commanded => TorqueSource::Commanded,
        },
        hold: match args.hold {
            HoldArg::Zoh => Hold::Zoh,
            HoldArg::Linear => Hold::Linear,
        },
        method,
    })
}

/// A rig error as the command reports it: bad input is a usage error
/// (exit 2), a replay that blew up is a runtime error (exit 1).
fn rig_err(e: RigError) -> anyhow::Error {
    match e {
        RigError::Replay { t: Some(_), .. } => anyhow::Error::from(e),
        other => UsageError(other.to_string()).into(),
    }
}

fn layout_name(l: Layout) -> &'static str {
    match l {
        Layout::Platform => "platform",
        Layout::Plain => "plain",
    }
}

fn meta(
    args: &ReplayArgs,
    log: &Log,
    r: &Replay,
    params: &dpend::models::RigParams,
    offset: Option<[f64; 2]>,
    fitted: bool,
) -> serde_json::Value {
    let o = &r.options;
    let solver = match o.method {
        Method::Rk4 => json!({"method": "rk4", "steps": "one per log interval"}),
        Method::Dopri5 { rtol, atol } => json!({"method": "dopri5", "rtol": rtol, "atol": atol,
            "stops": "at every log time"}),
    };
    let values: serde_json::Map<String, serde_json::Value> = dpend::models::RIG_KEYS
        .iter()
        .zip(params.values())
        .map(|(k, v)| {
            // JSON has no infinity: a torque limit of .inf is written as null.
            (
                k.to_string(),
                if v.is_finite() {
                    json!(v)
                } else {
                    serde_json::Value::Null
                },
            )
        })
        .collect();
    json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "command": "replay",
        "log": args.log.display().to_string(),
        "layout": layout_name(log.layout),
        "rows": r.t.len(),
        "params_file": args.params.display().to_string(),
        "params": values,
        "columns_used": r.used,
        "torque": o.torque.name(),
        "hold": o.hold.name(),
        "solver": solver,
        "angle_offset": offset.map(|d| json!({"q1": d[0], "q2": d[1], "fitted": fitted,
            "meaning": "q_log = q + offset; q1, q2 and q1_sim, q2_sim are the log's angles less it"})),
        "start": {"q1": r.meas[0][0], "q2": r.meas[1][0], "qd1": r.meas[2][0], "qd2": r.meas[3][0]},
        "conventions": "q1 from the downward vertical, q2 relative to link 1, counter-clockwise positive; \
                        columns without _sim are measured, _sim simulated; tau the applied torque \
                        (clipped to the limits); error = simulated - measured angle",
        "units": "s, rad, rad/s, N m",
    })
}

fn summary(r: &Replay) -> serde_json::Value {
    let windows: Vec<serde_json::Value> = r
        .all_windows()
        .map(|w| {
            json!({
                "window_s": w.window,
                "covered": w.covered,
                "rows": w.rows,
                "span_s": w.span,
                "rms": {"q1": w.rms[0], "q2": w.rms[1]},
                "max": {"q1": w.max[0], "q2": w.max[1]},
                "t_max": {"q1": w.t_max[0], "q2": w.t_max[1]},
                "mean": {"q1": w.mean[0], "q2": w.mean[1]},
                "sd": {"q1": w.sd[0], "q2": w.sd[1]},
            })
        })
        .collect();
    json!({
        "windows": windows,
        "clipped_rows": {"tau1": r.clipped[0], "tau2": r.clipped[1]},
        "stats": {"steps": r.stats.n_accept, "rejected": r.stats.n_reject,
                  "evaluations": r.stats.n_eval},
    })
}

fn write_rows(exp: &mut dyn Exporter, meta: &serde_json::Value, r: &Replay) -> std::io::Result<()> {
    exp.begin(meta, &COLUMNS)?;
    for k in 0..r.t.len() {
        exp.row(&[
            r.t[k],
            r.meas[0][k],
            r.meas[1][k],
            r.meas[2][k],
            r.meas[3][k],
            r.sim[0][k],
            r.sim[1][k],
            r.sim[2][k],
            r.sim[3][k],
            r.tau[0][k],
            r.tau[1][k],
            r.sim[0][k] - r.meas[0][k],
            r.sim[1][k] - r.meas[1][k],
        ])?;
    }
    exp.end(&summary(r))
}

/// `dpend replay`.
///
/// # Errors
/// A [`UsageError`] for bad flags, an unreadable or bad log or parameter
/// file; a runtime error when the model blows up; I/O errors.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<()> {
    let fmt = format(args)?;
    let opts = options(args)?;
    let offset = offset_arg(args)?;
    if let Some(png) = &args.png {
        dpend_plot::ImageFormat::from_path(png).map_err(|e| UsageError(format!("--png: {e}")))?;
    }
    // Every output is staged before the work (so a bad path fails first)
    // and renamed into place at the end, all together.
    let stage = |flag: &str, path: &Path| {
        Staged::new(path).map_err(|e| UsageError(format!("--{flag} {}: {e:#}", path.display())))
    };
    let out_file = match &args.output {
        Some(p) => Some(stage("output", p)?),
        None => None,
    };
    let png_file = match &args.png {
        Some(p) => Some(stage("png", p)?),
        None => None,
    };
    let params = read_params(&args.params).map_err(rig_err)?;
    let log = Log::read(&args.log).map_err(rig_err)?;
    let pendulum_warnings = params.pendulum().map(|p| p.warnings()).unwrap_or_default();
    // With offsets, the log's angles less them are replayed (and written).
    // `fitted`: the fit's standard errors and iterations.
    let (r, offset_used, fitted) = match offset {
        None => (
            run_replay(&params, &log, &opts).map_err(rig_err)?,
            None,
            None,
        ),
        Some(OffsetArg::Given(d)) => (
            run_replay(&params, &shift_angles(&log, d), &opts).map_err(rig_err)?,
            Some(d),
            None,
        ),
        Some(OffsetArg::Fit) => {
            let f =
                replay_offsets(&params, &log, &opts, &OffsetOptions::default()).map_err(rig_err)?;
            (f.replay, Some(f.offset), Some((f.std_error, f.iterations)))
        }
    };

    if !args.quiet {
        let n = r.t.len();
        note!(
            "dpend replay: {} ({} layout), {n} rows over {} s",
            args.log.display(),
            layout_name(log.layout),
            Num(((r.t[n - 1] - r.t[0]) * 1e3).round() / 1e3)
        );
        note!(
            "columns used: {} (time); {}, {} (angles); {}, {} (velocities); {}, {} ({} torque)",
            r.used[0],
            r.used[1],
            r.used[2],
            r.used[3],
            r.used[4],
            r.used[5],
            r.used[6],
            opts.torque.name()
        );
        let how = match opts.method {
            Method::Rk4 => "rk4, one step per log interval".to_string(),
            Method::Dopri5 { rtol, atol } => format!(
                "dopri5 (rtol {}, atol {}), stopping at every log time",
                Num(rtol),
                Num(atol)
            ),
        };
        note!(
            "model: {}; start at row 1's measured state; torque {}; {how} ({} steps, {} evaluations)",
            args.params.display(),
            match opts.hold {
                Hold::Zoh => "held from row to row (zoh)",
                Hold::Linear => "interpolated linearly",
            },
            r.stats.n_accept,
            r.stats.n_eval
        );
        for w in &pendulum_warnings {
            note!("warning: {w}");
        }
        for j in 0..2 {
            if r.clipped[j] > 0 {
                note!(
                    "warning: {} of {n} rows of {} exceed the torque limit tl{} = {} N m and were clipped",
                    r.clipped[j],
                    r.used[5 + j],
                    j + 1,
                    Num(params.torque_limits()[j])
                );
            }
        }
        match (offset_used, fitted) {
            (Some(d), Some((se, it))) => {
                note!(
                "angle offsets fitted by the replay error ({it} Levenberg–Marquardt iterations): \
                 q1 {} ± {} rad, q2 {} ± {} rad (q_log = q + offset; the ± takes the errors as \
                 independent, which they are not); the rows and errors below are the angles \
                 less them",
                sig(d[0]),
                se[0].map(sig).unwrap_or("?".into()),
                sig(d[1]),
                se[1].map(sig).unwrap_or("?".into()),
            )
            }
            (Some(d), None) => note!(
                "angle offsets q1 {} rad, q2 {} rad (q_log = q + offset): the rows and errors \
                 below are the angles less them",
                Num(d[0]),
                Num(d[1])
            ),
            _ => {}
        }
        for line in r.table().lines() {
            note!("{line}");
        }
    }

    let meta = meta(args, &log, &r, &params, offset_used, fitted.is_some());
    let mut files = Vec::new();
    if let Some(f) = png_file {
        let fig = dpend_plot::ReplayPlot {
            t: r.t.clone(),
            measured: [r.meas[0].clone(), r.meas[1].clone()],
            simulated: [r.sim[0].clone(), r.sim[1].clone()],
            title: format!(
                "dpend replay: {} ({} torque, {}, {}{})",
                args.log
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                opts.torque.name(),
                opts.hold.name(),
                opts.method.name(),
                offset_used
                    .map(|d| format!("; angle offsets {}, {} rad", sig(d[0]), sig(d[1])))
                    .unwrap_or_default()
            ),
        };
        let theme = dpend_plot::Theme::default();
        let size = dpend_plot::Figure::default_size(&fig);
        let path = args.png.as_deref().unwrap_or(Path::new(""));
        let bytes = match dpend_plot::ImageFormat::from_path(path)? {
            dpend_plot::ImageFormat::Png => dpend_plot::render_png(&fig, size, &theme)?,
            dpend_plot::ImageFormat::Svg => {
                dpend_plot::render_svg(&fig, size, &theme)?.into_bytes()
            }
        };
        f.file().write_all(&bytes)?;
        files.push(f);
    }
    match out_file {
        Some(f) => {
            {
                let mut w = BufWriter::with_capacity(1 << 16, f.file());
                match fmt {
                    Format::Csv => write_rows(&mut Csv::new(&mut w), &meta, &r)?,
                    Format::Json => write_rows(&mut Json::new(&mut w), &meta, &r)?,
                }
                w.flush()?;
            }
            files.insert(0, f);
        }
        None => {
            let stdout = std::io::stdout();
            let mut w = BufWriter::with_capacity(1 << 16, stdout.lock());
            match fmt {
                Format::Csv => write_rows(&mut Csv::new(&mut w), &meta, &r)?,
                Format::Json => write_rows(&mut Json::new(&mut w), &meta, &r)?,
            }
            w.flush()?;
        }
    }
    commit_all(files)?;
    if !args.quiet {
        for p in args.output.iter().chain(&args.png) {
            note!("wrote {}", p.display());
        }
    }
    Ok(())
}
