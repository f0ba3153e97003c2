//! `dpend identify`: the rig's base parameters from measured logs (least
//! squares, `dpend_rig::identify`), written as a parameter file the other
//! commands read, with a report of the estimates, what the data cannot
//! separate, and the torque RMSE on logs not used in the fit; with
//! `--refine output-error`, the estimate refined so that the model replays
//! the logs' motion (`dpend_rig::refine`), validated beside it.

use crate::error::{note, say, UsageError};
use crate::output::Staged;
use clap::{Args, ValueEnum};
use dpend::models::RigParams;
use dpend_rig::identify::{
    base_parameters, fit, fitted_params, parse_fix, prepare, provenance, replay_validation, sig,
    status_lines, torque_rmse, Fit, Known, Prepared, Preprocess, ReplayValidation, Status,
    TorqueRmse, BASE_KEYS, BASE_MEANING, BASE_UNITS,
};
use dpend_rig::offsets::{
    fit_with_offsets, replay_validation_with_offsets, torque_rmse_with_offsets, OffsetOptions,
};
use dpend_rig::refine::{refine_output_error, shooting, RefineOptions, Refined, SegmentStart};
use dpend_rig::{read_params, write_params, Log, RigError, TorqueSource};
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Which torque column the fit explains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TorqueArg {
    /// The torque the motors report (tau_meas1/2; tau1/2 in the plain layout).
    Measured,
    /// The commanded torque (tau_con1/2; the platform layout only).
    Commanded,
}

/// Report format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReportFormat {
    /// A table of the estimates, the warnings and the validation.
    Text,
    /// One JSON document with the same.
    Json,
}

/// What follows the equation-error fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RefineArg {
    /// The equation-error (torque) least squares alone.
    None,
    /// Refine it by output error: the model replays the logs' torques and the parameters are adjusted to its angles (multiple shooting, Levenberg–Marquardt).
    OutputError,
}

/// Whether each fitted log's angle offsets are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AngleOffsetsArg {
    /// The logs' angles are read from the hanging equilibrium.
    None,
    /// Estimate two offsets per fitted log (q_log = q + offset) with the parameters, by the same least squares (the logs less them are then refined and reported).
    Fit,
}

/// Where each segment of the output-error refinement starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SegmentStartArg {
    /// The log's own row: measured angles and velocities.
    Measured,
    /// The low-passed measured state (the fit's filter).
    Filtered,
    /// Four unknowns per segment, estimated with the parameters.
    Free,
}

/// The largest `--max-iterations`.
pub const MAX_ITERATIONS: usize = 100_000;

/// `dpend identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// A log to fit (CSV: the platform's columns, or time,pos1,pos2,vel1,vel2,tau1,tau2); repeat the flag to fit several logs together.
    #[arg(long = "log", value_name = "FILE.csv", required = true)]
    pub logs: Vec<PathBuf>,
    /// The prior parameter file (YAML): l1, gr and g for the fit, m1, m2, l1, l2, gr, tl1, tl2 and g for the fitted file, its values beside the estimates.
    #[arg(long, value_name = "FILE.yml")]
    pub params: PathBuf,
    /// The fitted parameter file to write (YAML; written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE.yml")]
    pub output: PathBuf,
    /// A log to validate on, not used in the fit: the torque RMSE of the fit and of the prior; repeatable.
    #[arg(long = "validate", value_name = "FILE.csv")]
    pub validate: Vec<PathBuf>,
    /// Cut-off of the zero-phase Butterworth low-pass, Hz, > 0 and below half each log's mean rate.
    #[arg(long, value_name = "HZ", default_value_t = 5.0)]
    pub cutoff: f64,
    /// Order of the Butterworth low-pass (each of its two passes), 1 to 8.
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub order: usize,
    /// Hold base parameters at given values: KEY=VALUE[,...], keys L1 (= I1 + m2 l1²), I2, Ir, mr1 (= m1 r1 + m2 l1), mr2 (= m2 r2), b1, b2, cf1, cf2, SI units (e.g. b1=0.001,cf2=0.078); repeatable.
    #[arg(long, value_name = "KEY=VALUE,...")]
    pub fix: Vec<String>,
    /// Which torque the fit explains.
    #[arg(long, value_enum, default_value_t = TorqueArg::Measured)]
    pub torque: TorqueArg,
    /// Refine the equation-error estimate: output-error (the replayed angles' error, minimised over segments of --segment seconds); the file then holds the refined parameters.
    #[arg(long, value_enum, default_value_t = RefineArg::None)]
    pub refine: RefineArg,
    /// Segment length of the output-error refinement, s (> 0), or `whole` (one segment: the plain output-error fit). Default 1.
    #[arg(long, value_name = "SECONDS|whole")]
    pub segment: Option<String>,
    /// Where each segment's replay starts (default filtered).
    #[arg(long, value_enum)]
    pub segment_start: Option<SegmentStartArg>,
    /// Weight of the torque equations beside the angles in the refinement, rad per N m, >= 0 (default 0: the angles alone).
    #[arg(long, value_name = "RAD_PER_NM")]
    pub torque_weight: Option<f64>,
    /// Most Levenberg–Marquardt iterations of the refinement, 1 to 100000 (default 300).
    #[arg(long, value_name = "N")]
    pub max_iterations: Option<usize>,
    /// Estimate each fitted log's angle offsets (an encoder zero away from the hanging equilibrium) beside the parameters; docs/identification.md, "Angle offsets". Validation logs are replayed as logged and with their own offsets fitted.
    #[arg(long, value_enum, default_value_t = AngleOffsetsArg::None)]
    pub angle_offsets: AngleOffsetsArg,
    /// Format of the report on stdout.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub format: ReportFormat,
    /// No notes on stderr (the report still goes to stdout).
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

fn usage_of(e: RigError) -> anyhow::Error {
    UsageError(e.to_string()).into()
}

/// A validation replay with the log's offsets fitted, and the offsets.
type OffsetReplay = Option<(ReplayValidation, [f64; 2])>;
/// A validation torque RMSE with the log's offsets fitted, and the offsets.
type OffsetTorque = Option<(TorqueRmse, [f64; 2])>;

/// One validation log's result.
struct Validation {
    data: Prepared,
    fitted: TorqueRmse,
    prior: TorqueRmse,
    replay: Option<ReplayValidation>,
    replay_prior: Option<ReplayValidation>,
    refined: Option<(TorqueRmse, Option<ReplayValidation>)>,
    /// With `--angle-offsets fit`: the replays with the log's own offsets
    /// fitted, each parameter set its own (fitted, refined, prior).
    with_offsets: Option<[OffsetReplay; 3]>,
    /// With `--angle-offsets fit`: the torque RMSEs with the log's own
    /// offsets fitted by equation error, each parameter set its own.
    torque_with_offsets: Option<[OffsetTorque; 3]>,
    also_fitted: bool,
}

/// The refinement's options from the flags, checked, naming the flag and
/// its range; `None` without `--refine output-error` (then its flags are a
/// usage error).
fn refine_options(args: &IdentifyArgs) -> Result<Option<RefineOptions>, UsageError> {
    if args.refine == RefineArg::None {
        let given: Vec<&str> = [
            ("--segment", args.segment.is_some()),
            ("--segment-start", args.segment_start.is_some()),
            ("--torque-weight", args.torque_weight.is_some()),
            ("--max-iterations", args.max_iterations.is_some()),
        ]
        .iter()
        .filter(|(_, g)| *g)
        .map(|(f, _)| *f)
        .collect();
        if !given.is_empty() {
            return Err(UsageError(format!(
                "{} only apply with --refine output-error",
                given.join(", ")
            )));
        }
        return Ok(None);
    }
    let mut o = RefineOptions::default();
    if let Some(text) = &args.segment {
        o.segment = if text.trim() == "whole" {
            f64::INFINITY
        } else {
            match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => v,
                _ => {
                    return Err(UsageError(format!(
                        "--segment {text}: the segment length must be a number of seconds > 0, \
                         or `whole`"
                    )))
                }
            }
        };
    }
    o.start = match args.segment_start {
        Some(SegmentStartArg::Measured) => SegmentStart::Measured,
        Some(SegmentStartArg::Free) => SegmentStart::Free,
        Some(SegmentStartArg::Filtered) | None => SegmentStart::Filtered,
    };
    if let Some(w) = args.torque_weight {
        if !(w.is_finite() && w >= 0.0) {
            return Err(UsageError(format!(
                "--torque-weight {w}: the weight must be a finite number >= 0 (rad per N m)"
            )));
        }
        o.torque_weight = w;
    }
    if let Some(n) = args.max_iterations {
        if !(1..=MAX_ITERATIONS).contains(&n) {
            return Err(UsageError(format!(
                "--max-iterations {n} is not one of 1 to {MAX_ITERATIONS}"
            )));
        }
        o.max_iterations = n;
    }
    Ok(Some(o))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// `dpend identify`.
///
/// # Errors
/// A usage error (exit 2) for a bad flag, log, parameter file or a fit the
/// data cannot give; an I/O error (exit 1) when the output cannot be written.
pub fn identify(args: &IdentifyArgs) -> anyhow::Result<()> {
    let prior = read_params(&args.params).map_err(usage_of)?;
    let mut fix = Vec::new();
    for text in &args.fix {
        for (i, v) in parse_fix(text).map_err(|e| UsageError(format!("--fix: {e}")))? {
            if fix.iter().any(|(j, _)| *j == i) {
                return Err(UsageError(format!("--fix: `{}` is held twice", BASE_KEYS[i])).into());
            }
            fix.push((i, v));
        }
    }
    let pre = Preprocess {
        order: args.order,
        cutoff: args.cutoff,
        torque: match args.torque {
            TorqueArg::Measured => TorqueSource::Measured,
            TorqueArg::Commanded => TorqueSource::Commanded,
        },
        trim: None,
    };
    // The filter's own checks say what is wrong with the values; these
    // name the flags before any log is read.
    if !(1..=dpend_rig::filter::MAX_ORDER).contains(&pre.order) {
        return Err(UsageError(format!(
            "--order {} is not one of 1 to {}",
            pre.order,
            dpend_rig::filter::MAX_ORDER
        ))
        .into());
    }
    if !(pre.cutoff.is_finite() && pre.cutoff > 0.0) {
        return Err(UsageError(format!(
            "--cutoff {} must be a finite number of Hz > 0 (and below half each log's rate)",
            pre.cutoff
        ))
        .into());
    }
    let refine = refine_options(args)?;
    // Fail on an unwritable output before the work; dropped unwritten on
    // any error below.
    let staged = Staged::new(&args.output)?;
    let known = Known::of(&prior);
    let mut fit_logs = Vec::new();
    let mut data: Vec<Prepared> = Vec::new();
    for path in &args.logs {
        let log = Log::read(path).map_err(usage_of)?;
        data.push(prepare(&log, &known, &pre).map_err(usage_of)?);
        fit_logs.push(log);
    }
    // The validation logs are read before the fit: a bad one fails fast.
    let mut checks = Vec::new();
    for path in &args.validate {
        let log = Log::read(path).map_err(usage_of)?;
        let d = prepare(&log, &known, &pre).map_err(usage_of)?;
        checks.push((path, log, d));
    }
    let (result, offsets) = match args.angle_offsets {
        AngleOffsetsArg::None => (fit(&data, &fix).map_err(usage_of)?, None),
        AngleOffsetsArg::Fit => {
            let o = fit_with_offsets(&fit_logs, &known, &pre, &fix, &OffsetOptions::default())
                .map_err(|e| UsageError(format!("--angle-offsets fit: {e}")))?;
            data = o.data;
            fit_logs = o.logs;
            let summary = Offsets {
                offsets: o.offsets,
                std_error: o.std_error,
                sigma_without: o.sigma_without,
                iterations: o.iterations,
            };
            (o.fit, Some(summary))
        }
    };
    let fitted = fitted_params(&result.theta, &prior).map_err(usage_of)?;
    let refined: Option<(RefineOptions, Refined, RigParams)> = match refine {
        None => None,
        Some(o) => {
            let segs = fit_logs
                .iter()
                .map(|l| shooting(l, &pre, prior.torque_limits(), &o))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| {
                    UsageError(format!(
                        "--refine output-error --segment {}: {e}",
                        args.segment.as_deref().unwrap_or("1")
                    ))
                })?;
            let r = refine_output_error(&segs, &data, &result.theta, &fix, &prior, &o)
                .map_err(|e| UsageError(format!("--refine output-error: {e}")))?;
            let p = fitted_params(&r.theta, &prior).map_err(usage_of)?;
            Some((o, r, p))
        }
    };
    let theta_prior = base_parameters(&prior);
    let validations: Vec<Validation> = checks
        .into_iter()
        .map(|(path, log, d)| Validation {
            fitted: torque_rmse(&d, &result.theta),
            prior: torque_rmse(&d, &theta_prior),
            replay: replay_validation(&log, &fitted, pre.torque),
            replay_prior: replay_validation(&log, &prior, pre.torque),
            refined: refined.as_ref().map(|(_, r, p)| {
                (
                    torque_rmse(&d, &r.theta),
                    replay_validation(&log, p, pre.torque),
                )
            }),
            with_offsets: (args.angle_offsets == AngleOffsetsArg::Fit).then(|| {
                let with = |p: &RigParams| replay_validation_with_offsets(&log, p, pre.torque);
                [
                    with(&fitted),
                    refined.as_ref().and_then(|(_, _, p)| with(p)),
                    with(&prior),
                ]
            }),
            torque_with_offsets: (args.angle_offsets == AngleOffsetsArg::Fit).then(|| {
                let with = |t: &[f64; 9]| torque_rmse_with_offsets(&log, &known, &pre, t);
                [
                    with(&result.theta),
                    refined.as_ref().and_then(|(_, r, _)| with(&r.theta)),
                    with(&theta_prior),
                ]
            }),
            also_fitted: args.logs.iter().any(|l| same_file(l, path)),
            data: d,
        })
        .collect();
    let in_sample: Vec<(TorqueRmse, TorqueRmse)> = data
        .iter()
        .map(|d| (torque_rmse(d, &result.theta), torque_rmse(d, &theta_prior)))
        .collect();
    let in_sample_refined: Vec<TorqueRmse> = match &refined {
        Some((_, r, _)) => data.iter().map(|d| torque_rmse(d, &r.theta)).collect(),
        None => Vec::new(),
    };
    let written = refined.as_ref().map(|(_, _, p)| p).unwrap_or(&fitted);
    let model_notes = written.pendulum().map(|p| p.warnings()).unwrap_or_default();
    let logs: Vec<String> = args.logs.iter().map(|p| p.display().to_string()).collect();
    let log_refs: Vec<&str> = logs.iter().map(String::as_str).collect();
    let mut header = provenance(&log_refs, &args.params.display().to_string(), &pre, &result);
    if let Some(o) = &offsets {
        header.push_str(&offsets_header(&log_refs, o));
    }
    if let Some((o, r, _)) = &refined {
        header = refined_header(&header, o, r);
    }
    let text = write_params(written, &header);
    {
        let mut f = staged.file();
        f.write_all(text.as_bytes())?;
    }
    staged.commit()?;
    let report = Report {
        args,
        prior: &prior,
        pre: &pre,
        fit: &result,
        data: &data,
        in_sample: &in_sample,
        validations: &validations,
        model_notes: &model_notes,
        refined: refined.as_ref().map(|(o, r, _)| (o, r)),
        in_sample_refined: &in_sample_refined,
        offsets: offsets.as_ref(),
    };
    match args.format {
        ReportFormat::Text => {
            let out = report.text();
            say!("{}", out.trim_end());
        }
        ReportFormat::Json => say!("{}", report.json()),
    }
    if !args.quiet {
        note!(
            "wrote {} ({} base parameters fitted, {} held{})",
            args.output.display(),
            result.estimated.len(),
            9 - result.estimated.len(),
            if refined.is_some() {
                "; refined by output error"
            } else {
                ""
            }
        );
    }
    Ok(())
}

/// The fitted file's header with the refinement: the status lines of the
/// refined estimate replace the equation-error fit's.
fn refined_header(header: &str, o: &RefineOptions, r: &Refined) -> String {
    let mut h = String::new();
    for line in header.lines() {
        if line.starts_with("fitted:")
            || line.starts_with("held at given values:")
            || line.starts_with("held at 0")
        {
            continue;
        }
        h.push_str(line);
        h.push('\n');
        if line.starts_with("  (") {
            h.push_str(&format!(
                "  then refined by output error: {} segment(s) of {}, {} starts, torque weight {} \
                 rad/(N m); replay RMS over the segments {} → {} (q1), {} → {} (q2) rad\n",
                r.segments,
                segment_name(o.segment),
                o.start.name(),
                o.torque_weight,
                sig(r.rms_start[0]),
                sig(r.rms[0]),
                sig(r.rms_start[1]),
                sig(r.rms[1])
            ));
            h.push_str(&status_lines(&r.status));
        }
    }
    h
}

fn segment_name(s: f64) -> String {
    if s.is_finite() {
        format!("{s} s")
    } else {
        "the whole record".into()
    }
}

/// The fitted logs' angle offsets (`--angle-offsets fit`).
struct Offsets {
    offsets: Vec<[f64; 2]>,
    std_error: Vec<[Option<f64>; 2]>,
    sigma_without: f64,
    iterations: usize,
}

/// The parameter file's header lines for the offsets (comments).
fn offsets_header(logs: &[&str], o: &Offsets) -> String {
    let mut s = String::from(
        "angle offsets estimated with the parameters (q_log = q + offset, rad; a property of \
         each log, not of the rig, so not a key):\n",
    );
    for (file, d) in logs.iter().zip(&o.offsets) {
        s.push_str(&format!("  {file}: q1 {}, q2 {}\n", sig(d[0]), sig(d[1])));
    }
    s
}

struct Report<'a> {
    offsets: Option<&'a Offsets>,
    refined: Option<(&'a RefineOptions, &'a Refined)>,
    in_sample_refined: &'a [TorqueRmse],
    args: &'a IdentifyArgs,
    prior: &'a RigParams,
    pre: &'a Preprocess,
    fit: &'a Fit,
    data: &'a [Prepared],
    in_sample: &'a [(TorqueRmse, TorqueRmse)],
    validations: &'a [Validation],
    model_notes: &'a [String],
}

fn rmse_json(e: &TorqueRmse) -> serde_json::Value {
    json!({"shoulder": e.joint[0], "elbow": e.joint[1], "total": e.total})
}

fn opt(v: Option<f64>) -> String {
    v.map(sig).unwrap_or_else(|| "-".into())
}

impl Report<'_> {
    fn log_line(d: &Prepared) -> String {
        format!(
            "{}: {} rows at {} Hz, {} gap(s), {} samples kept ({} s left out at the ends and \
             about each gap); columns {}, {}, {}, {}, {}",
            d.file,
            d.rows,
            sig(d.rate),
            d.gaps,
            d.len(),
            sig(d.trim),
            d.columns[0],
            d.columns[1],
            d.columns[2],
            d.columns[5],
            d.columns[6]
        )
    }

    fn text(&self) -> String {
        let f = self.fit;
        let prior = base_parameters(self.prior);
        let mut o = String::new();
        let _ = writeln!(
            o,
            "dpend identify: {} log(s), {} equations; {} torque; zero-phase Butterworth order {} \
             at {} Hz",
            self.data.len(),
            f.equations,
            self.pre.torque.name(),
            self.pre.order,
            self.pre.cutoff
        );
        for (k, d) in self.data.iter().enumerate() {
            let _ = writeln!(o, "  {}", Self::log_line(d));
            if let Some(x) = self.offsets {
                let (d, se) = (x.offsets[k], x.std_error[k]);
                let _ = writeln!(
                    o,
                    "    angle offsets (q_log = q + offset): q1 {} ± {} rad, q2 {} ± {} rad",
                    sig(d[0]),
                    opt(se[0]),
                    sig(d[1]),
                    opt(se[1])
                );
            }
        }
        if let Some(x) = self.offsets {
            let _ = writeln!(
                o,
                "  (offsets fitted with the parameters, {} Levenberg–Marquardt iterations; the \
                 residual σ without them {} N m; their ± takes the residuals as independent)",
                x.iterations,
                sig(x.sigma_without)
            );
        }
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "{:<20} {:>11} {:>10} {:>12} {:>11}  {:<9} unit",
            "base parameter", "estimate", "± s.e.", "± s.e.(corr)", "prior", "status"
        );
        for j in 0..9 {
            let name = base_label(j);
            let _ = writeln!(
                o,
                "{:<20} {:>11} {:>10} {:>12} {:>11}  {:<9} {}",
                name,
                sig(f.theta[j]),
                opt(f.std_error[j]),
                opt(f.std_error_hac[j]),
                sig(prior[j]),
                f.status[j].name(),
                BASE_UNITS[j]
            );
        }
        let _ = writeln!(
            o,
            "\nresidual σ = {} N m; condition number {} (columns scaled to unit norm: {})",
            sig(f.sigma),
            sig(f.condition),
            sig(f.condition_scaled)
        );
        let _ = writeln!(
            o,
            "(± s.e. takes the residuals as independent; ± s.e.(corr) allows for their \
             correlation, which the filter makes; neither allows for model errors)"
        );
        let mut warnings: Vec<String> = f.warnings.clone();
        for v in self.validations {
            if v.also_fitted {
                warnings.push(format!(
                    "{} is also fitted: its RMSE is no validation",
                    v.data.file
                ));
            }
        }
        if !warnings.is_empty() {
            let _ = writeln!(o, "\nwarnings:");
            for w in &warnings {
                let _ = writeln!(o, "  - {w}");
            }
        }
        if !self.model_notes.is_empty() {
            let _ = writeln!(o, "\nthe fitted parameters:");
            for w in self.model_notes {
                let _ = writeln!(o, "  - {w}");
            }
        }
        if let Some((ro, r)) = self.refined {
            let _ = writeln!(
                o,
                "\noutput-error refinement: {} segment(s) of {}, {} starts, torque weight {} rad/(N \
                 m); {} angle residuals, {} unknowns; {} iterations, {}",
                r.segments,
                segment_name(ro.segment),
                ro.start.name(),
                ro.torque_weight,
                r.residuals,
                r.unknowns,
                r.iterations,
                if r.converged {
                    "converged"
                } else {
                    "not converged"
                }
            );
            let _ = writeln!(
                o,
                "{:<20} {:>11} {:>10} {:>11} {:>11}  {:<9} unit",
                "base parameter", "refined", "± s.e.", "eq. error", "prior", "status"
            );
            for j in 0..9 {
                let name = base_label(j);
                let _ = writeln!(
                    o,
                    "{:<20} {:>11} {:>10} {:>11} {:>11}  {:<9} {}",
                    name,
                    sig(r.theta[j]),
                    opt(r.std_error[j]),
                    sig(f.theta[j]),
                    sig(prior[j]),
                    r.status[j].name(),
                    BASE_UNITS[j]
                );
            }
            let _ = writeln!(
                o,
                "replay RMS over the segments, rad: q1 {} → {}, q2 {} → {} (equation error → \
                 refined)",
                sig(r.rms_start[0]),
                sig(r.rms[0]),
                sig(r.rms_start[1]),
                sig(r.rms[1])
            );
            let _ = writeln!(
                o,
                "(± s.e. from σ̂² (JᵀJ)⁻¹ of the Levenberg–Marquardt Jacobian; replay residuals \
                 are correlated over seconds, so it understates the uncertainty)"
            );
            for w in &r.warnings {
                let _ = writeln!(o, "  - {w}");
            }
            let _ = writeln!(o, "the file holds the refined parameters");
        }
        let refined = self.refined.is_some();
        let _ = writeln!(
            o,
            "\ntorque RMSE against the filtered measured torques, N m (shoulder, elbow, total):"
        );
        if refined {
            let _ = writeln!(
                o,
                "{:<36} {:>8}   {:<26} {:<26} {:<26}",
                "log", "samples", "fitted (eq. error)", "refined", "prior"
            );
        } else {
            let _ = writeln!(
                o,
                "{:<36} {:>8}   {:<26} {:<26}",
                "log", "samples", "fitted", "prior"
            );
        }
        let row = |e: &TorqueRmse| {
            format!(
                "{:>8} {:>8} {:>8}",
                sig(e.joint[0]),
                sig(e.joint[1]),
                sig(e.total)
            )
        };
        let mid = |e: Option<&TorqueRmse>| match e {
            Some(e) => format!("{:<26} ", row(e)),
            None => String::new(),
        };
        for v in self.validations {
            let _ = writeln!(
                o,
                "{:<36} {:>8}   {:<26} {}{:<26}",
                v.data.file,
                v.data.len(),
                row(&v.fitted),
                mid(v.refined.as_ref().map(|r| &r.0)),
                row(&v.prior)
            );
        }
        for (k, (d, (a, b))) in self.data.iter().zip(self.in_sample).enumerate() {
            let _ = writeln!(
                o,
                "{:<36} {:>8}   {:<26} {}{:<26}",
                format!("{} (fitted)", d.file),
                d.len(),
                row(a),
                mid(self.in_sample_refined.get(k)),
                row(b)
            );
        }
        if !self.validations.is_empty() {
            let _ = writeln!(
                o,
                "\nreplay error (whole record, RMS q1, q2, rad; measured torque replayed from the \
                 first row, zero-order hold, RK4 on the log grid):"
            );
            let cell = |r: &Option<ReplayValidation>| match r {
                Some(r) => format!("{:>9} {:>9}", sig(r.rms[0]), sig(r.rms[1])),
                None => "(replay failed)".to_string(),
            };
            if refined {
                let _ = writeln!(
                    o,
                    "{:<36} {:<22} {:<22} {:<22}",
                    "log", "fitted (eq. error)", "refined", "prior"
                );
            } else {
                let _ = writeln!(o, "{:<36} {:<22} {:<22}", "log", "fitted", "prior");
            }
            for v in self.validations {
                let r = match &v.refined {
                    Some((_, rv)) => format!("{:<22} ", cell(rv)),
                    None => String::new(),
                };
                let _ = writeln!(
                    o,
                    "{:<36} {:<22} {}{:<22}",
                    v.data.file,
                    cell(&v.replay),
                    r,
                    cell(&v.replay_prior)
                );
            }
            if self.validations.iter().any(|v| v.with_offsets.is_some()) {
                let _ = writeln!(
                    o,
                    "\nthe same with each log's angle offsets fitted by the replay, for each \
                     parameter set (dpend replay --angle-offset fit; RMS q1, q2, rad):"
                );
                // The cells of one log's row for the three sets (fitted,
                // refined when there is a refinement, prior).
                fn sets<T>(w: &[T; 3], refined: bool, c: impl Fn(&T) -> String) -> String {
                    let r = if refined { c(&w[1]) } else { String::new() };
                    format!("{}{r}{}", c(&w[0]), c(&w[2]))
                }
                for v in self.validations {
                    let Some(w) = &v.with_offsets else { continue };
                    let c = |r: &OffsetReplay| format!("{:<22} ", cell(&r.map(|x| x.0)));
                    let _ = writeln!(o, "{:<36} {}", v.data.file, sets(w, refined, c));
                }
                let _ = writeln!(
                    o,
                    "and the torque RMSE with each log's angle offsets fitted by equation error, \
                     for each parameter set (N m, shoulder, elbow, total):"
                );
                for v in self.validations {
                    let Some(w) = &v.torque_with_offsets else {
                        continue;
                    };
                    let c = |r: &OffsetTorque| match r {
                        Some((e, _)) => format!("{:<26} ", row(e)),
                        None => format!("{:<26} ", "(failed)"),
                    };
                    let _ = writeln!(
                        o,
                        "{:<36} {:>8}   {}",
                        v.data.file,
                        v.data.len(),
                        sets(w, refined, c)
                    );
                }
            }
        }
        let _ = writeln!(o, "\nwrote {}", self.args.output.display());
        o
    }

    fn json(&self) -> serde_json::Value {
        let f = self.fit;
        let prior = base_parameters(self.prior);
        let parameters: Vec<serde_json::Value> = (0..9)
            .map(|j| {
                json!({
                    "key": BASE_KEYS[j],
                    "meaning": BASE_MEANING[j],
                    "unit": BASE_UNITS[j],
                    "estimate": f.theta[j],
                    "std_error": f.std_error[j],
                    "std_error_corr": f.std_error_hac[j],
                    "prior": prior[j],
                    "status": f.status[j].name(),
                })
            })
            .collect();
        let est: Vec<&str> = f.estimated.iter().map(|&j| BASE_KEYS[j]).collect();
        let logs: Vec<serde_json::Value> = self
            .data
            .iter()
            .zip(self.in_sample)
            .enumerate()
            .map(|(k, (d, (a, b)))| {
                json!({
                    "file": d.file, "rows": d.rows, "rate_hz": d.rate, "gaps": d.gaps,
                    "samples": d.len(), "trim_s": d.trim, "columns": d.columns,
                    "rmse_fitted": rmse_json(a), "rmse_prior": rmse_json(b),
                    "angle_offset": self.offsets.map(|x| json!({
                        "q1": x.offsets[k][0], "q2": x.offsets[k][1],
                        "std_error": x.std_error[k],
                        "meaning": "q_log = q + offset, rad",
                    })),
                })
            })
            .collect();
        let validation: Vec<serde_json::Value> = self
            .validations
            .iter()
            .map(|v| {
                json!({
                    "file": v.data.file, "samples": v.data.len(), "also_fitted": v.also_fitted,
                    "rmse_fitted": rmse_json(&v.fitted), "rmse_prior": rmse_json(&v.prior),
                    "replay": v.replay.map(|r| json!({"rms_rad": r.rms, "mean_rad": r.mean})),
                    "replay_prior": v.replay_prior.map(|r| json!({"rms_rad": r.rms, "mean_rad": r.mean})),
                    "rmse_refined": v.refined.as_ref().map(|r| rmse_json(&r.0)),
                    "replay_refined": v.refined.as_ref().and_then(|r| r.1).map(|r| json!({"rms_rad": r.rms, "mean_rad": r.mean})),
                    "replay_with_offsets": v.with_offsets.map(|w| {
                        let one = |r: OffsetReplay| r.map(|(r, d)| {
                            json!({"rms_rad": r.rms, "mean_rad": r.mean, "offset_rad": d})
                        });
                        json!({"fitted": one(w[0]), "refined": one(w[1]), "prior": one(w[2])})
                    }),
                    "rmse_with_offsets": v.torque_with_offsets.map(|w| {
                        let one = |r: OffsetTorque| r.map(|(e, d)| {
                            let mut j = rmse_json(&e);
                            j["offset_rad"] = json!(d);
                            j
                        });
                        json!({"fitted": one(w[0]), "refined": one(w[1]), "prior": one(w[2])})
                    }),
                })
            })
            .collect();
        json!({
            "meta": {
                "dpend": env!("CARGO_PKG_VERSION"),
                "command": "identify",
                "params": self.args.params.display().to_string(),
                "output": self.args.output.display().to_string(),
                "torque": self.pre.torque.name(),
                "filter": {"kind": "butterworth", "order": self.pre.order,
                           "cutoff_hz": self.pre.cutoff, "zero_phase": true},
            },
            "logs": logs,
            "sigma_without_offsets": self.offsets.map(|x| x.sigma_without),
            "parameters": parameters,
            "equations": f.equations,
            "sigma": f.sigma,
            "rss": f.rss,
            "condition": f.condition,
            "condition_scaled": f.condition_scaled,
            "singular_values_scaled": f.singular_values,
            "correlation": {"keys": est, "matrix": f.correlation},
            "warnings": f.warnings,
            "fitted_parameter_notes": self.model_notes,
            "validation": validation,
            "refined": self.refined.map(|(ro, r)| {
                let parameters: Vec<serde_json::Value> = (0..9)
                    .map(|j| {
                        json!({
                            "key": BASE_KEYS[j],
                            "estimate": r.theta[j],
                            "std_error": r.std_error[j],
                            "status": r.status[j].name(),
                        })
                    })
                    .collect();
                json!({
                    "method": "output-error",
                    "segment_s": ro.segment.is_finite().then_some(ro.segment),
                    "segment_start": ro.start.name(),
                    "torque_weight": ro.torque_weight,
                    "segments": r.segments,
                    "residuals": r.residuals,
                    "unknowns": r.unknowns,
                    "iterations": r.iterations,
                    "converged": r.converged,
                    "rms_rad_start": r.rms_start,
                    "rms_rad": r.rms,
                    "cost_start": r.cost_start,
                    "cost": r.cost,
                    "parameters": parameters,
                    "warnings": r.warnings,
                    "rmse_fitted_logs": self.in_sample_refined.iter().map(rmse_json).collect::<Vec<_>>(),
                })
            }),
            "status_counts": {
                "fitted": f.status.iter().filter(|s| **s == Status::Fitted).count(),
                "fixed": f.status.iter().filter(|s| **s == Status::Fixed).count(),
                "at_bound": f.status.iter().filter(|s| **s == Status::AtBound).count(),
            },
        })
    }
}

/// Base parameter `j` as the report's tables name it (`L1 = I1 + m2 l1²`).
fn base_label(j: usize) -> String {
    if BASE_KEYS[j] == BASE_MEANING[j] {
        BASE_KEYS[j].to_string()
    } else {
        format!("{} = {}", BASE_KEYS[j], BASE_MEANING[j])
    }
}
