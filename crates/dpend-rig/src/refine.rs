//! Output-error refinement: the base parameters adjusted so that the rig's
//! model, driven by the logs' torques, reproduces the logs' angles.
//!
//! The equation-error fit ([`fit`](crate::identify::fit)) explains the
//! torques from the filtered motion; what a user of the parameters usually
//! wants is the motion from the torques (`dpend replay`). This refinement
//! minimises that directly, over one or several logs, by Levenberg–Marquardt
//! on
//!
//! ```text
//!   J(θ, s) = Σ_segments Σ_rows |q_sim(t_k; θ, s_seg) − q_meas(t_k)|²
//!             + w² Σ_samples |Y θ − τ|²          (optional, w = torque_weight)
//! ```
//!
//! with `q_sim` the rig's model (`dpend_models::rig`, in joint coordinates
//! with the base parameters `θ` of [`BASE_KEYS`])
//! driven by the log's torques as `dpend replay` drives it: each row's
//! torque clipped to the limits and held to the next row (zero-order hold),
//! one classical RK4 step per log interval. The log is cut into
//! **segments** of [`RefineOptions::segment`] seconds, each simulated from
//! its own starting state ([`SegmentStart`]): the log's measured row, the
//! filtered measured state, or four free unknowns per segment estimated
//! with `θ` (the output-error form of multiple shooting: Bock, "Recent
//! advances in parameter identification techniques for ODE", 1983; the
//! segments' continuity is not imposed, each segment's start is simply a
//! nuisance parameter). Short segments keep the objective well conditioned:
//! a long replay of a lightly damped pendulum drifts in phase, and its error
//! becomes a non-convex function of `θ` dominated by that drift. A segment
//! at least as long as the log is the plain output-error fit (Ljung, *System
//! Identification*, 2nd ed., 1999, §7.3), with [`SegmentStart::Measured`]
//! exactly the objective of `dpend replay`'s whole-record RMS error.
//!
//! The Jacobian is by central finite differences (each segment depends only
//! on `θ`, the torque offsets and its own start, so the normal matrix is
//! assembled segment by segment); the step is Marquardt's
//! `(JᵀJ + λ diag JᵀJ) δ = −Jᵀr`. Parameters a parameter file needs `>= 0`
//! (`Ir`, `b`, `cf`) are projected onto their bound, and a parameter at its
//! bound whose gradient points out of the range is held there for the step;
//! a step to parameters whose mass matrix is not positive definite at every
//! angle ([`RigParams::check`]) is refused like one that raises the cost.
//! Held parameters (`fix`) stay held. The standard errors are
//! `sqrt(diag(σ̂² (JᵀJ)⁻¹))`, `σ̂² = J / (n − p)`, marginal over the
//! segments' starts: they take the residuals as independent, which replay
//! residuals (mostly model error, correlated over seconds) are not, so they
//! understate the uncertainty.
//!
//! ```
//! use dpend_rig::identify::{base_parameters, Known, Preprocess};
//! use dpend_rig::refine::{shooting, JointModel, RefineOptions};
//! use dpend_rig::Log;
//! let rig = dpend_models::RigParams::dfki_c0();
//! // 2 s of the rig hanging still under no torque, at 500 Hz.
//! let mut csv = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
//! for k in 0..1000 {
//!     csv.push_str(&format!("{},0,0,0,0,0,0\n", k as f64 * 0.002));
//! }
//! let log = Log::parse(&csv, "still.csv")?;
//! let opts = RefineOptions { segment: 0.5, ..RefineOptions::default() };
//! let sh = shooting(&log, &Preprocess::default(), rig.torque_limits(), &opts)?;
//! // Filtered starts: the segments that begin within the filter's
//! // transient (0.59 s at each end) start after it, or not at all.
//! assert_eq!(sh.segments.len(), 2);
//! let m = JointModel { theta: base_parameters(&rig), known: Known::of(&rig), offset: [0.0; 2] };
//! let (s, mut r) = (sh.segments[0], Vec::new());
//! assert!(m.residuals(&sh, s.first, s.end, s.start, &mut r));
//! assert!(r.iter().all(|e| *e == 0.0)); // it stays put
//! # Ok::<(), dpend_rig::RigError>(())
//! ```

use crate::error::RigError;
use crate::identify::{
    fitted_params, sig, smooth_log, Known, Prepared, Preprocess, Status, BASE_KEYS, NONNEGATIVE,
};
use crate::log::Log;
use dpend_models::{RigParams, RIG_COULOMB_SHARPNESS};
use nalgebra::{DMatrix, DVector};

/// Where each segment's simulation starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SegmentStart {
    /// The log's own row at the segment's start: measured angles and
    /// velocities (what `dpend replay` starts from).
    Measured,
    /// The low-passed measured state (the angles through the zero-phase
    /// filter, their derivative on the filtered stamps) at the first row of
    /// the segment outside the filter's transient (the default).
    #[default]
    Filtered,
    /// Four unknowns per segment estimated with the parameters, started
    /// from the filtered state (the classic multiple-shooting output-error
    /// form).
    Free,
}

impl SegmentStart {
    /// `measured`, `filtered` or `free`.
    pub fn name(self) -> &'static str {
        match self {
            SegmentStart::Measured => "measured",
            SegmentStart::Filtered => "filtered",
            SegmentStart::Free => "free",
        }
    }
}

/// Options of [`refine_output_error`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// Segment length, s (> 0; `f64::INFINITY` or anything at least the
    /// log's length: the whole record, one segment).
    pub segment: f64,
    /// Where each segment starts.
    pub start: SegmentStart,
    /// The weight `w` of the torque equations, rad per N m (>= 0; 0: the
    /// angles alone).
    pub torque_weight: f64,
    /// Estimate a constant torque offset per joint (a sensor bias, added to
    /// the logged torque) with the parameters. A parameter file cannot hold
    /// it: `dpend replay` with the fitted file does not apply it.
    pub offset: bool,
    /// Most Levenberg–Marquardt iterations (>= 1).
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this
    /// fraction (> 0, < 1).
    pub tolerance: f64,
}

/// The default segment length, s.
pub const DEFAULT_SEGMENT: f64 = 1.0;

impl Default for RefineOptions {
    fn default() -> Self {
        Self {
            segment: DEFAULT_SEGMENT,
            start: SegmentStart::default(),
            torque_weight: 0.0,
            offset: false,
            max_iterations: 300,
            tolerance: 1e-6,
        }
    }
}

/// A segment needs at least this many rows.
pub const MIN_SEGMENT_ROWS: usize = 5;

/// One segment of a log: rows `first..end`, simulated from `start`
/// (`q1, q2, q̇1, q̇2`: held for [`SegmentStart::Measured`] and
/// [`SegmentStart::Filtered`], the initial guess for [`SegmentStart::Free`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First row.
    pub first: usize,
    /// One past the last row.
    pub end: usize,
    /// The state at row `first`.
    pub start: [f64; 4],
}

/// A log cut into segments for [`refine_output_error`].
#[derive(Debug, Clone, PartialEq)]
pub struct Shooting {
    /// The log's path as given.
    pub file: String,
    /// Stamps, s.
    pub t: Vec<f64>,
    /// Measured angles, rad.
    pub q: [Vec<f64>; 2],
    /// The torques applied, clipped to the limits, N m.
    pub tau: [Vec<f64>; 2],
    /// The segments.
    pub segments: Vec<Segment>,
}

impl Shooting {
    /// The rows in the objective (over all segments).
    pub fn rows(&self) -> usize {
        self.segments.iter().map(|s| s.end - s.first).sum()
    }
}

fn fit_error(message: String) -> RigError {
    RigError::Fit { message }
}

/// Check the options, naming the field and its range.
///
/// # Errors
/// [`RigError::Fit`] for a segment length that is not a number > 0, a
/// negative or non-finite torque weight, no iterations, or a tolerance
/// outside (0, 1).
pub fn check_options(opts: &RefineOptions) -> Result<(), RigError> {
    if opts.segment.is_nan() || opts.segment <= 0.0 {
        return Err(fit_error(format!(
            "segment {} s: the segment length must be a number of seconds > 0 (or the whole \
             record)",
            opts.segment
        )));
    }
    if !(opts.torque_weight.is_finite() && opts.torque_weight >= 0.0) {
        return Err(fit_error(format!(
            "torque weight {}: it must be a finite number >= 0 (rad per N m)",
            opts.torque_weight
        )));
    }
    if opts.max_iterations == 0 {
        return Err(fit_error(
            "max iterations 0: at least 1 iteration is needed".into(),
        ));
    }
    if !(opts.tolerance > 0.0 && opts.tolerance < 1.0) {
        return Err(fit_error(format!(
            "tolerance {}: it must lie in (0, 1)",
            opts.tolerance
        )));
    }
    Ok(())
}

/// Cut `log` into segments of `opts.segment` seconds (the last one absorbs
/// a remainder shorter than half a segment), with their starting states
/// ([`SegmentStart`]; the filtered state uses `pre`'s filter, and a
/// filtered or free segment starts at its first row outside the filter's
/// transient at the ends and about gaps). The torques (`pre.torque`) are
/// clipped to `limits`.
///
/// # Errors
/// [`RigError::Fit`] for bad options ([`check_options`]), a segment shorter
/// than [`MIN_SEGMENT_ROWS`] rows of the log; [`RigError::Log`] as
/// [`prepare`](crate::identify::prepare) for a log the filter cannot take.
pub fn shooting(
    log: &Log,
    pre: &Preprocess,
    limits: [f64; 2],
    opts: &RefineOptions,
) -> Result<Shooting, RigError> {
    check_options(opts)?;
    let m = smooth_log(log, pre)?;
    let s = &m.signals;
    let n = s.t.len();
    let (t0, t1) = (s.t[0], s.t[n - 1]);
    let span = t1 - t0;
    let min_len = MIN_SEGMENT_ROWS as f64 / m.rate;
    if opts.segment < min_len {
        return Err(fit_error(format!(
            "segment {} s: a segment must span at least {MIN_SEGMENT_ROWS} rows of {} ({} s at \
             its mean rate of {} Hz)",
            opts.segment,
            log.file,
            sig(min_len),
            sig(m.rate)
        )));
    }
    // Row ranges.
    let mut bounds: Vec<usize> = vec![0];
    if opts.segment < span {
        let mut k = 1usize;
        loop {
            let b = t0 + k as f64 * opts.segment;
            if b >= t1 - 0.5 * opts.segment {
                break;
            }
            bounds.push(s.t.partition_point(|&t| t < b));
            k += 1;
        }
    }
    bounds.push(n);
    bounds.dedup();
    let filtered = |k: usize| [m.q[0][k], m.q[1][k], m.qd[0][k], m.qd[1][k]];
    let measured = |k: usize| [s.q[0][k], s.q[1][k], s.v[0][k], s.v[1][k]];
    let mut segments = Vec::new();
    for w in bounds.windows(2) {
        let (a, end) = (w[0], w[1]);
        let (first, start) = match opts.start {
            SegmentStart::Measured => (a, measured(a)),
            SegmentStart::Filtered | SegmentStart::Free => match (a..end).find(|&k| m.keep[k]) {
                Some(k) => (k, filtered(k)),
                None => continue,
            },
        };
        if end - first >= 2 {
            segments.push(Segment { first, end, start });
        }
    }
    if segments.is_empty() {
        return Err(fit_error(format!(
            "{}: no segment of {} s lies outside the filter's transient ({} s at the ends and \
             about each gap): use longer segments or the measured start",
            log.file,
            opts.segment,
            sig(m.trim)
        )));
    }
    let tau = [0, 1].map(|j| {
        s.tau[j]
            .iter()
            .map(|x| x.clamp(-limits[j], limits[j]))
            .collect()
    });
    Ok(Shooting {
        file: log.file.clone(),
        t: s.t.clone(),
        q: s.q.clone(),
        tau,
        segments,
    })
}

/// The rig's model in joint coordinates and base parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointModel {
    /// Base parameters ([`BASE_KEYS`] order).
    pub theta: [f64; 9],
    /// `l1`, `gr`, `g`.
    pub known: Known,
    /// Torque offsets added to the applied torque, N m.
    pub offset: [f64; 2],
}

impl JointModel {
    /// `(q̇1, q̇2, q̈1, q̈2)` at state `x = (q1, q2, q̇1, q̇2)` under joint
    /// torques `tau` (before the offsets): `M(q2) q̈ = τ + offset − n(q, q̇)`
    /// with the rig's mass matrix, Coriolis, gravity and friction terms.
    #[inline(always)]
    pub fn rhs(&self, x: &[f64; 4], tau: [f64; 2]) -> [f64; 4] {
        let [q1, q2, v1, v2] = *x;
        let [l1_, i2, ir, mr1, mr2, b1, b2, cf1, cf2] = self.theta;
        let Known { l1, gr, g } = self.known;
        let (s2, c2) = q2.sin_cos();
        let (s1, s12) = (q1.sin(), (q1 + q2).sin());
        let k = l1 * mr2;
        let m00 = l1_ + i2 + 2.0 * k * c2 + (gr * gr + 1.0) * ir;
        let m01 = i2 + k * c2 - gr * ir;
        let m11 = i2 + gr * gr * ir;
        let sh = RIG_COULOMB_SHARPNESS;
        let n0 = -k * s2 * (2.0 * v1 * v2 + v2 * v2)
            + g * (mr1 * s1 + mr2 * s12)
            + b1 * v1
            + cf1 * (sh * v1).atan();
        let n1 = k * s2 * v1 * v1 + g * mr2 * s12 + b2 * v2 + cf2 * (sh * v2).atan();
        let r0 = tau[0] + self.offset[0] - n0;
        let r1 = tau[1] + self.offset[1] - n1;
        let det = m00 * m11 - m01 * m01;
        [
            v1,
            v2,
            (m11 * r0 - m01 * r1) / det,
            (m00 * r1 - m01 * r0) / det,
        ]
    }

    /// One classical RK4 step of `h` under the constant torque `tau`.
    #[inline(always)]
    pub fn step(&self, x: &[f64; 4], tau: [f64; 2], h: f64) -> [f64; 4] {
        let add = |a: &[f64; 4], b: &[f64; 4], c: f64| -> [f64; 4] {
            std::array::from_fn(|i| a[i] + c * b[i])
        };
        let k1 = self.rhs(x, tau);
        let k2 = self.rhs(&add(x, &k1, 0.5 * h), tau);
        let k3 = self.rhs(&add(x, &k2, 0.5 * h), tau);
        let k4 = self.rhs(&add(x, &k3, h), tau);
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// Simulate rows `first..end` of `log` from `x0` at row `first`, each
    /// row's torque held to the next, and write `q_sim − q_meas` per row
    /// (two entries per row) into `out`. False when the state becomes
    /// non-finite.
    pub fn residuals(
        &self,
        log: &Shooting,
        first: usize,
        end: usize,
        x0: [f64; 4],
        out: &mut Vec<f64>,
    ) -> bool {
        out.clear();
        let (t, tau, q) = (&log.t, &log.tau, &log.q);
        let mut x = x0;
        for k in first..end {
            out.push(x[0] - q[0][k]);
            out.push(x[1] - q[1][k]);
            if k + 1 < end {
                x = self.step(&x, [tau[0][k], tau[1][k]], t[k + 1] - t[k]);
                if !x.iter().all(|v| v.is_finite()) {
                    return false;
                }
            }
        }
        true
    }
}

/// The result of [`refine_output_error`].
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The refined base parameters ([`BASE_KEYS`] order).
    pub theta: [f64; 9],
    /// Their standard errors, `sqrt(diag(σ̂² (JᵀJ)⁻¹))` marginal over the
    /// segments' starts (`None` where held or at a bound).
    pub std_error: [Option<f64>; 9],
    /// How each came out.
    pub status: [Status; 9],
    /// The torque offsets per joint, N m (with [`RefineOptions::offset`]).
    pub offset: Option<[f64; 2]>,
    /// Their standard errors.
    pub offset_std_error: Option<[f64; 2]>,
    /// The segments over all logs.
    pub segments: usize,
    /// The angle residuals (two per row in the objective).
    pub residuals: usize,
    /// The unknowns estimated (parameters, offsets, segment starts).
    pub unknowns: usize,
    /// The RMS angle error per joint over the objective's rows, rad, at the
    /// start (the equation-error estimate) and at the end.
    pub rms_start: [f64; 2],
    /// The same at the refined parameters.
    pub rms: [f64; 2],
    /// The cost `J` at the start and at the end.
    pub cost_start: f64,
    /// The cost at the end.
    pub cost: f64,
    /// Levenberg–Marquardt iterations done (accepted and refused steps).
    pub iterations: usize,
    /// True when an accepted step lowered the cost by less than the
    /// tolerance, or no step can lower it further; false when the
    /// iterations ran out.
    pub converged: bool,
    /// The segments' starting states at the end (estimated for
    /// [`SegmentStart::Free`]), log by log.
    pub starts: Vec<Vec<[f64; 4]>>,
    /// What the user should know, in words.
    pub warnings: Vec<String>,
}

/// Typical magnitudes of the base parameters, for the finite-difference
/// steps near zero.
const TYPICAL: [f64; 9] = [1e-3, 1e-3, 1e-6, 1e-2, 1e-2, 1e-4, 1e-4, 1e-3, 1e-3];
/// The finite-difference step, relative.
const FD_STEP: f64 = 1e-6;

/// The unknowns: free base parameters, offsets, free starts.
struct Layout<'a> {
    free: Vec<usize>,
    fixed: [f64; 9],
    offset: bool,
    logs: &'a [Shooting],
    /// The index of the first start unknown of each log's first segment.
    start_base: Vec<usize>,
    free_starts: bool,
    n: usize,
}

impl Layout<'_> {
    fn n_global(&self) -> usize {
        self.free.len() + if self.offset { 2 } else { 0 }
    }

    fn model(&self, x: &[f64], known: Known) -> JointModel {
        let mut theta = self.fixed;
        for (a, &j) in self.free.iter().enumerate() {
            theta[j] = x[a];
        }
        let offset = if self.offset {
            let o = self.free.len();
            [x[o], x[o + 1]]
        } else {
            [0.0; 2]
        };
        JointModel {
            theta,
            known,
            offset,
        }
    }

    fn start(&self, x: &[f64], log: usize, seg: usize) -> [f64; 4] {
        if self.free_starts {
            let b = self.start_base[log] + 4 * seg;
            [x[b], x[b + 1], x[b + 2], x[b + 3]]
        } else {
            self.logs[log].segments[seg].start
        }
    }
}

/// Refine base parameters by output error (see the module documentation):
/// from `theta0` (the equation-error estimate, say), on the segments of
/// `logs` ([`shooting`]), with the torque equations of `eq` weighted by
/// `opts.torque_weight` (ignored when it is 0), the parameters of `fix`
/// held, and `prior` (which gives `l1`, `gr`, `g` and what a valid rig
/// needs) for the mass-matrix check.
///
/// # Errors
/// [`RigError::Fit`]: bad options, no logs, a held parameter out of range,
/// a start `theta0` that is not a valid rig or whose replay blows up, more
/// unknowns than residuals, or a problem so degenerate that no step can be
/// solved for.
pub fn refine_output_error(
    logs: &[Shooting],
    eq: &[Prepared],
    theta0: &[f64; 9],
    fix: &[(usize, f64)],
    prior: &RigParams,
    opts: &RefineOptions,
) -> Result<Refined, RigError> {
    check_options(opts)?;
    if logs.is_empty() {
        return Err(fit_error(
            "an output-error refinement needs at least one log".into(),
        ));
    }
    let known = Known::of(prior);
    let mut fixed = *theta0;
    let mut held = [false; 9];
    for &(i, v) in fix {
        let Some(key) = BASE_KEYS.get(i) else {
            return Err(fit_error(format!(
                "parameter index {i} to hold is not one of 0 to 8"
            )));
        };
        if !v.is_finite() || (NONNEGATIVE[i] && v < 0.0) || held[i] {
            return Err(fit_error(format!(
                "{key} cannot be held at {v}: once, at a finite value{}",
                if NONNEGATIVE[i] { " >= 0" } else { "" }
            )));
        }
        fixed[i] = v;
        held[i] = true;
    }
    let free: Vec<usize> = (0..9).filter(|&j| !held[j]).collect();
    let mut x0: Vec<f64> = free
        .iter()
        .map(|&j| {
            if NONNEGATIVE[j] {
                fixed[j].max(0.0)
            } else {
                fixed[j]
            }
        })
        .collect();
    if opts.offset {
        x0.extend([0.0, 0.0]);
    }
    let free_starts = opts.start == SegmentStart::Free;
    let mut start_base = Vec::with_capacity(logs.len());
    for l in logs {
        start_base.push(x0.len());
        if free_starts {
            for s in &l.segments {
                x0.extend(s.start);
            }
        }
    }
    let lay = Layout {
        n: x0.len(),
        free,
        fixed,
        offset: opts.offset,
        logs,
        start_base,
        free_starts,
    };
    let ng = lay.n_global();
    let residuals: usize = logs.iter().map(|l| 2 * l.rows()).sum();
    let w2 = opts.torque_weight * opts.torque_weight;
    let eq: &[Prepared] = if w2 > 0.0 { eq } else { &[] };
    let torque_rows: usize = eq.iter().map(|d| 2 * d.len()).sum();
    let n_obs = residuals + torque_rows;
    if n_obs <= lay.n {
        return Err(fit_error(format!(
            "{n_obs} residuals are too few for {} unknowns: use longer logs or longer segments",
            lay.n
        )));
    }
    let theta_of = |x: &[f64]| lay.model(x, known).theta;
    let valid = |x: &[f64]| fitted_params(&theta_of(x), prior).is_ok();
    if !valid(&x0) {
        return Err(fit_error(
            "the starting parameters of the output-error refinement are not a valid rig (a mass \
             matrix that is not positive definite): start from a valid estimate"
                .into(),
        ));
    }
    let bounded: Vec<bool> = (0..lay.n)
        .map(|a| a < lay.free.len() && NONNEGATIVE[lay.free[a]])
        .collect();
    // Cost and per-joint sums of squares of the angles.
    let mut buf = Vec::new();
    let mut evaluate = |x: &[f64]| -> Option<(f64, [f64; 2])> {
        let m = lay.model(x, known);
        let mut ss = [0.0; 2];
        for (li, l) in logs.iter().enumerate() {
            for (si, s) in l.segments.iter().enumerate() {
                if !m.residuals(l, s.first, s.end, lay.start(x, li, si), &mut buf) {
                    return None;
                }
                for (k, r) in buf.iter().enumerate() {
                    ss[k % 2] += r * r;
                }
            }
        }
        let mut cost = ss[0] + ss[1];
        for d in eq {
            cost += w2 * torque_ss(d, &m.theta, m.offset);
        }
        cost.is_finite().then_some((cost, ss))
    };
    let Some((cost_start, ss_start)) = evaluate(&x0) else {
        return Err(fit_error(
            "the replay of the starting parameters blows up (a non-finite state): start from a \
             better estimate"
                .into(),
        ));
    };
    let rms_of = |ss: [f64; 2]| ss.map(|v| (2.0 * v / residuals as f64).sqrt());
    let steps: Vec<f64> = (0..lay.n)
        .map(|a| {
            let typ = if a < lay.free.len() {
                TYPICAL[lay.free[a]]
            } else if a < ng || (a - ng) % 4 < 2 {
                1e-3
            } else {
                1e-2
            };
            FD_STEP * x0[a].abs().max(typ)
        })
        .collect();
    // The normal equations at x: A = JᵀJ, g = Jᵀr.
    let mut rp = Vec::new();
    let mut rm = Vec::new();
    let mut r0 = Vec::new();
    let mut linearise = |x: &[f64]| -> Option<(DMatrix<f64>, DVector<f64>)> {
        let mut a = DMatrix::<f64>::zeros(lay.n, lay.n);
        let mut g = DVector::<f64>::zeros(lay.n);
        let m0 = lay.model(x, known);
        let mut xp = x.to_vec();
        for (li, l) in logs.iter().enumerate() {
            for (si, s) in l.segments.iter().enumerate() {
                let start = lay.start(x, li, si);
                if !m0.residuals(l, s.first, s.end, start, &mut r0) {
                    return None;
                }
                let rows = r0.len();
                // The columns this segment depends on.
                let mut cols: Vec<usize> = (0..ng).collect();
                if lay.free_starts {
                    let b = lay.start_base[li] + 4 * si;
                    cols.extend(b..b + 4);
                }
                let mut jac = DMatrix::<f64>::zeros(rows, cols.len());
                for (c, &col) in cols.iter().enumerate() {
                    let h = steps[col];
                    xp[col] = x[col] + h;
                    let (mp, sp) = (lay.model(&xp, known), lay.start(&xp, li, si));
                    let okp = mp.residuals(l, s.first, s.end, sp, &mut rp);
                    xp[col] = x[col] - h;
                    let (mm, sm) = (lay.model(&xp, known), lay.start(&xp, li, si));
                    let okm = mm.residuals(l, s.first, s.end, sm, &mut rm);
                    xp[col] = x[col];
                    if !(okp && okm) {
                        return None;
                    }
                    for r in 0..rows {
                        jac[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
                    }
                }
                let rv = DVector::from_column_slice(&r0);
                let jtj = jac.tr_mul(&jac);
                let jtr = jac.tr_mul(&rv);
                for (c, &ci) in cols.iter().enumerate() {
                    g[ci] += jtr[c];
                    for (d, &di) in cols.iter().enumerate() {
                        a[(ci, di)] += jtj[(c, d)];
                    }
                }
            }
        }
        // The torque equations: linear in θ and the offsets.
        if !eq.is_empty() {
            let nf = lay.free.len();
            for d in eq {
                for (k, rows) in d.y.iter().enumerate() {
                    for (e, row) in rows.iter().enumerate() {
                        let res = d.residual(k, e, &m0.theta) - m0.offset[e];
                        let mut jrow = vec![0.0; ng];
                        for (c, &j) in lay.free.iter().enumerate() {
                            jrow[c] = row[j];
                        }
                        if lay.offset {
                            jrow[nf + e] = -1.0;
                        }
                        for c in 0..ng {
                            g[c] += w2 * jrow[c] * res;
                            for dd in 0..ng {
                                a[(c, dd)] += w2 * jrow[c] * jrow[dd];
                            }
                        }
                    }
                }
            }
        }
        Some((a, g))
    };
    let Some((mut a, mut g)) = linearise(&x0) else {
        return Err(fit_error(
            "the replay blows up next to the starting parameters: start from a better estimate"
                .into(),
        ));
    };
    let mut x = x0.clone();
    let (mut cost, mut ss) = (cost_start, ss_start);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < opts.max_iterations {
        iterations += 1;
        // Parameters at their bound with the gradient pointing out of the
        // range stay there for this step.
        let active: Vec<usize> = (0..lay.n)
            .filter(|&c| !(bounded[c] && x[c] <= 0.0 && g[c] > 0.0))
            .collect();
        let k = active.len();
        let mut lhs = DMatrix::<f64>::zeros(k, k);
        let mut rhs = DVector::<f64>::zeros(k);
        for (i, &ci) in active.iter().enumerate() {
            rhs[i] = -g[ci];
            for (j, &cj) in active.iter().enumerate() {
                lhs[(i, j)] = a[(ci, cj)];
            }
            let diag = a[(ci, ci)].max(1e-30);
            lhs[(i, i)] += lambda * diag;
        }
        let delta = lhs.cholesky().map(|c| c.solve(&rhs));
        let Some(delta) = delta else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
            continue;
        };
        let mut xn = x.clone();
        for (i, &ci) in active.iter().enumerate() {
            xn[ci] += delta[i];
            if bounded[ci] && xn[ci] < 0.0 {
                xn[ci] = 0.0;
            }
        }
        let trial = if valid(&xn) { evaluate(&xn) } else { None };
        match trial {
            Some((cn, ssn)) if cn < cost => {
                let gain = (cost - cn) / cost;
                x = xn;
                cost = cn;
                ss = ssn;
                lambda = (lambda / 10.0).max(1e-12);
                match linearise(&x) {
                    Some((an, gn)) => {
                        a = an;
                        g = gn;
                    }
                    None => {
                        return Err(fit_error(
                            "the replay blows up next to the refined parameters (a non-finite \
                             state in the finite differences)"
                                .into(),
                        ))
                    }
                }
                if gain < opts.tolerance {
                    converged = true;
                    break;
                }
            }
            _ => {
                lambda *= 10.0;
                if lambda > 1e12 {
                    // No step lowers the cost: a (local) minimum.
                    converged = true;
                    break;
                }
            }
        }
    }
    // Standard errors: the unknowns not at a bound.
    let est: Vec<usize> = (0..lay.n)
        .filter(|&c| !(bounded[c] && x[c] <= 0.0))
        .collect();
    let p = est.len();
    let sigma2 = cost / (n_obs - p) as f64;
    let sub = DMatrix::from_fn(p, p, |i, j| a[(est[i], est[j])]);
    let inv = sub.clone().cholesky().map(|c| c.inverse());
    let mut var = vec![None; lay.n];
    if let Some(inv) = inv {
        for (i, &c) in est.iter().enumerate() {
            var[c] = Some(sigma2 * inv[(i, i)]);
        }
    }
    let model = lay.model(&x, known);
    let mut status = [Status::Fitted; 9];
    let mut std_error = [None; 9];
    let mut warnings = Vec::new();
    for j in 0..9 {
        if held[j] {
            status[j] = Status::Fixed;
        }
    }
    for (c, &j) in lay.free.iter().enumerate() {
        if bounded[c] && x[c] <= 0.0 {
            status[j] = Status::AtBound;
            warnings.push(format!(
                "{} is held at 0, the least a parameter file allows: the output-error fit \
                 pushes it below its range",
                BASE_KEYS[j]
            ));
        } else {
            std_error[j] = var[c].map(|v| v.max(0.0).sqrt());
        }
    }
    if !converged {
        warnings.push(format!(
            "the output-error refinement stopped after {} iterations without converging (the \
             cost still fell by more than {} per step)",
            opts.max_iterations, opts.tolerance
        ));
    }
    let nf = lay.free.len();
    let (offset, offset_std_error) = if opts.offset {
        (
            Some(model.offset),
            Some([0, 1].map(|e| var[nf + e].map(|v| v.max(0.0).sqrt()).unwrap_or(f64::NAN))),
        )
    } else {
        (None, None)
    };
    let starts = logs
        .iter()
        .enumerate()
        .map(|(li, l)| {
            (0..l.segments.len())
                .map(|si| lay.start(&x, li, si))
                .collect()
        })
        .collect();
    Ok(Refined {
        theta: model.theta,
        std_error,
        status,
        offset,
        offset_std_error,
        segments: logs.iter().map(|l| l.segments.len()).sum(),
        residuals,
        unknowns: p,
        rms_start: rms_of(ss_start),
        rms: rms_of(ss),
        cost_start,
        cost,
        iterations,
        converged,
        starts,
        warnings,
    })
}

/// `Σ |Y θ − τ − offset|²` over a prepared log's samples.
fn torque_ss(d: &Prepared, theta: &[f64; 9], offset: [f64; 2]) -> f64 {
    let mut ss = 0.0;
    for k in 0..d.y.len() {
        for (e, o) in offset.iter().enumerate() {
            let r = d.residual(k, e, theta) - o;
            ss += r * r;
        }
    }
    ss
}
