//! Parameter identification: least squares on the rig's dynamics written
//! linear in its base parameters.
//!
//! The rig's equations (`dpend_models::rig`, relative angles `q1`, `q2`)
//! are linear in the parameters once the known lengths and ratios are
//! numbers. With `l1`, the gear ratio `gr` and `g` known,
//!
//! ```text
//!   τ = Y(q, q̇, q̈) θ,   θ = [L1, I2, Ir, mr1, mr2, b1, b2, cf1, cf2]
//!   L1 = I1 + m2 l1²,  mr1 = m1 r1 + m2 l1,  mr2 = m2 r2   (K = m2 l1 r2 = l1 mr2)
//!
//!   Y₀ = [q̈1, q̈1+q̈2, (gr²+1) q̈1 − gr q̈2, g sin q1,
//!         l1 (cos q2 (2q̈1 + q̈2) − sin q2 (2q̇1q̇2 + q̇2²)) + g sin(q1+q2),
//!         q̇1, 0, atan(100 q̇1), 0]
//!   Y₁ = [0, q̈1+q̈2, gr² q̈2 − gr q̈1, 0,
//!         l1 (cos q2 q̈1 + sin q2 q̇1²) + g sin(q1+q2),
//!         0, q̇2, 0, atan(100 q̇2)]
//! ```
//!
//! (derivation and why `m2`, `m1`, `r1` alone are not identifiable:
//! `docs/identification.md`). The workflow:
//!
//! 1. [`prepare`] a log: its angles, torques and time stamps low-passed
//!    without phase lag ([`Butterworth::filtfilt`] at the log's mean
//!    rate), velocities and accelerations by [`derivative`] on the filtered
//!    (non-uniform) stamps, the regressor formed from them and filtered
//!    column by column like the torques, the filter's transient left out at
//!    the ends and around gaps in the stamps;
//! 2. [`fit`] one or several prepared logs: the stacked least-squares
//!    problem, with parameters held at given values ([`parse_fix`]) and the
//!    ranges a parameter file allows (`Ir`, `b`, `cf` ≥ 0) kept, each
//!    estimate's standard error, the regressor's condition numbers and
//!    warnings for what the data cannot separate;
//! 3. [`fitted_params`]: the estimate back in the rig's keys (the masses and
//!    lengths, which no recording determines, from a prior file), for
//!    [`write_params`](crate::write_params) with [`provenance`] as its header;
//! 4. [`torque_rmse`] on logs not used in the fit, for the fit and the
//!    prior, and [`replay_validation`]: the replay error of both.
//!
//! ```
//! use dpend_rig::identify::{base_parameters, fitted_params};
//! let rig = dpend_models::RigParams::dfki_c0();
//! let theta = base_parameters(&rig); // [L1, I2, Ir, mr1, mr2, b1, b2, cf1, cf2]
//! assert!((theta[3] - (rig.m1 * rig.r1 + rig.m2 * rig.l1)).abs() < 1e-15);
//! // Any masses give the same dynamics: another split of the same θ.
//! let heavier = dpend_models::RigParams { m2: 0.7, ..rig };
//! let split = fitted_params(&theta, &heavier)?;
//! assert!((split.m2 * split.r2 - rig.m2 * rig.r2).abs() < 1e-15);
//! # Ok::<(), dpend_rig::RigError>(())
//! ```

use crate::error::RigError;
use crate::filter::{derivative, mean_rate, Butterworth};
use crate::log::{Log, TorqueSource};
use dpend_models::{RigParams, RIG_COULOMB_SHARPNESS};
use nalgebra::{DMatrix, DVector};

/// The base parameters' names, in the order of `θ` (also the keys of
/// [`parse_fix`]).
pub const BASE_KEYS: [&str; 9] = ["L1", "I2", "Ir", "mr1", "mr2", "b1", "b2", "cf1", "cf2"];

/// What each base parameter is, in the rig's parameters.
pub const BASE_MEANING: [&str; 9] = [
    "I1 + m2 l1²",
    "I2",
    "Ir",
    "m1 r1 + m2 l1",
    "m2 r2",
    "b1",
    "b2",
    "cf1",
    "cf2",
];

/// The base parameters' units.
pub const BASE_UNITS: [&str; 9] = [
    "kg m²",
    "kg m²",
    "kg m²",
    "kg m",
    "kg m",
    "N m s/rad",
    "N m s/rad",
    "N m",
    "N m",
];

/// The base parameters a parameter file needs `>= 0` (`Ir`, `b1`, `b2`,
/// `cf1`, `cf2`); the fit keeps them there.
pub const NONNEGATIVE: [bool; 9] = [false, false, true, false, false, true, true, true, true];

/// A stamp interval longer than this many times the log's median interval
/// is a gap: the filter, which takes the samples as evenly spaced, rings
/// there, so the samples within the filter's transient of it are left out.
pub const GAP_FACTOR: f64 = 1.5;

/// Singular values of the column-scaled regressor below this fraction of
/// the largest: the combination they belong to is warned about.
pub const WEAK_DIRECTION: f64 = 1e-3;

/// Singular values below this fraction of the largest: the regressor is
/// rank deficient and the fit refused.
pub const RANK_TOLERANCE: f64 = 1e-10;

/// Correlations between two estimates beyond this (in absolute value) are
/// warned about.
pub const CORRELATION_WARNING: f64 = 0.99;

/// What the fit takes as known: from the prior parameter file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Known {
    /// Length of link 1, m.
    pub l1: f64,
    /// The motors' gear ratio.
    pub gr: f64,
    /// Gravity, m/s².
    pub g: f64,
}

impl Known {
    /// `l1`, `gr` and `g` of `rig`.
    pub fn of(rig: &RigParams) -> Self {
        Self {
            l1: rig.l1,
            gr: rig.gr,
            g: rig.g,
        }
    }
}

/// The base parameters `θ` of a rig ([`BASE_KEYS`] order).
pub fn base_parameters(rig: &RigParams) -> [f64; 9] {
    [
        rig.i1 + rig.m2 * rig.l1 * rig.l1,
        rig.i2,
        rig.ir,
        rig.m1 * rig.r1 + rig.m2 * rig.l1,
        rig.m2 * rig.r2,
        rig.b1,
        rig.b2,
        rig.cf1,
        rig.cf2,
    ]
}

/// The regressor's two rows at one state: `τ1 = Y[0]·θ` (shoulder),
/// `τ2 = Y[1]·θ` (elbow), for joint angles `q`, velocities `qd` and
/// accelerations `qdd` (the module documentation's `Y₀`, `Y₁`).
pub fn regressor(known: &Known, q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> [[f64; 9]; 2] {
    let Known { l1, gr, g } = *known;
    let (s1, s12) = (q[0].sin(), (q[0] + q[1]).sin());
    let (s2, c2) = q[1].sin_cos();
    let k = RIG_COULOMB_SHARPNESS;
    [
        [
            qdd[0],
            qdd[0] + qdd[1],
            (gr * gr + 1.0) * qdd[0] - gr * qdd[1],
            g * s1,
            l1 * (c2 * (2.0 * qdd[0] + qdd[1]) - s2 * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]))
                + g * s12,
            qd[0],
            0.0,
            (k * qd[0]).atan(),
            0.0,
        ],
        [
            0.0,
            qdd[0] + qdd[1],
            gr * gr * qdd[1] - gr * qdd[0],
            0.0,
            l1 * (c2 * qdd[0] + s2 * qd[0] * qd[0]) + g * s12,
            0.0,
            qd[1],
            0.0,
            (k * qd[1]).atan(),
        ],
    ]
}

/// How a log is turned into the samples a fit uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preprocess {
    /// Butterworth order (1 to [`crate::filter::MAX_ORDER`]; default 4).
    pub order: usize,
    /// Cut-off frequency, Hz (default 5; below half the log's mean rate).
    pub cutoff: f64,
    /// Which torque the fit explains (default the measured one).
    pub torque: TorqueSource,
    /// Seconds left out at each end and on each side of a gap (default the
    /// filter's [`Butterworth::transient`]).
    pub trim: Option<f64>,
}

impl Default for Preprocess {
    fn default() -> Self {
        Self {
            order: 4,
            cutoff: 5.0,
            torque: TorqueSource::Measured,
            trim: None,
        }
    }
}

/// A log's samples as a fit uses them: filtered, differentiated, the
/// regressor formed and filtered, trimmed.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// The log's path as given.
    pub file: String,
    /// The columns used: time, q1, q2, v1, v2 (not used), τ1, τ2.
    pub columns: [String; 7],
    /// What the regressor took as known.
    pub known: Known,
    /// The log's mean sampling rate, Hz (the filter's design rate).
    pub rate: f64,
    /// The filter's cut-off, Hz.
    pub cutoff: f64,
    /// The seconds left out at each end and about each gap.
    pub trim: f64,
    /// The log's rows.
    pub rows: usize,
    /// The gaps in its stamps ([`GAP_FACTOR`]).
    pub gaps: usize,
    /// Stamps of the samples kept, s (as logged).
    pub t: Vec<f64>,
    /// Filtered joint angles, rad.
    pub q: [Vec<f64>; 2],
    /// Their derivatives, rad/s.
    pub qd: [Vec<f64>; 2],
    /// Their second derivatives, rad/s².
    pub qdd: [Vec<f64>; 2],
    /// The regressor's two rows at each sample kept, each column filtered
    /// like the torques.
    pub y: Vec<[[f64; 9]; 2]>,
    /// Filtered joint torques, N m.
    pub tau: [Vec<f64>; 2],
}

impl Prepared {
    /// The residual `Y θ − τ` of sample `k`'s equation `e` (0 the
    /// shoulder's, 1 the elbow's), N m.
    #[inline]
    pub fn residual(&self, k: usize, e: usize, theta: &[f64; 9]) -> f64 {
        self.y[k][e]
            .iter()
            .zip(theta)
            .map(|(y, t)| y * t)
            .sum::<f64>()
            - self.tau[e][k]
    }

    /// The samples kept.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when no sample was kept (never for a [`prepare`]d log).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The lag, in samples, over which the residuals of a fit stay
    /// correlated (their band ends at the cut-off): `⌈2 rate / cutoff⌉`, the
    /// window of the [`Fit::std_error_hac`] standard errors.
    pub fn correlation_lag(&self) -> usize {
        (2.0 * self.rate / self.cutoff).ceil().max(1.0) as usize
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Filter, differentiate and trim a log for a fit, with `known` (from the
/// prior) for the regressor.
///
/// The angles are low-passed without phase lag at the log's mean rate, and
/// so are its time stamps (the filter takes the samples as evenly spaced:
/// each filtered sample is a weighted mean of its neighbours, at the same
/// weighted mean of their stamps); velocities and accelerations are the
/// [`derivative`]s on those stamps. The regressor formed from them and the
/// torques then pass through the same filter, column by column ("parallel
/// filtering": both sides of `τ = Y θ` get the same linear filter, which
/// also smooths the Coulomb columns' steps at every reversal as it smooths
/// the torques'). The filter's [`Butterworth::transient`] is left out at
/// each end and on each side of every gap in the stamps (an interval over
/// [`GAP_FACTOR`] times the median).
///
/// # Errors
/// [`RigError::Log`] naming the file: no columns for the torque chosen, a
/// filter its rate does not allow (a cut-off at or above half the rate, too
/// few rows), stamps too uneven for the cut-off, or no samples left after
/// the trims.
pub fn prepare(log: &Log, known: &Known, pre: &Preprocess) -> Result<Prepared, RigError> {
    let m = smooth_log(log, pre)?;
    let at_log = |message: String| RigError::Log {
        file: log.file.clone(),
        line: None,
        message,
    };
    let smooth = |x: &[f64]| m.filter.filtfilt(x).map_err(|e| at_log(e.to_string()));
    let (q, qd, qdd) = (&m.q, &m.qd, &m.qdd);
    let n = m.signals.t.len();
    let tau = [smooth(&m.signals.tau[0])?, smooth(&m.signals.tau[1])?];
    // The regressor, then each of its 18 columns through the filter.
    let raw: Vec<[[f64; 9]; 2]> = (0..n)
        .map(|k| {
            regressor(
                known,
                [q[0][k], q[1][k]],
                [qd[0][k], qd[1][k]],
                [qdd[0][k], qdd[1][k]],
            )
        })
        .collect();
    let mut y = raw.clone();
    for e in 0..2 {
        for j in 0..9 {
            let col: Vec<f64> = raw.iter().map(|r| r[e][j]).collect();
            if col.iter().all(|v| *v == 0.0) {
                continue;
            }
            for (k, v) in smooth(&col)?.into_iter().enumerate() {
                y[k][e][j] = v;
            }
        }
    }
    let keep = &m.keep;
    fn pick<T: Copy>(x: &[T], keep: &[bool]) -> Vec<T> {
        x.iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .map(|(v, _)| *v)
            .collect()
    }
    let t = pick(&m.signals.t, keep);
    Ok(Prepared {
        file: log.file.clone(),
        columns: m.signals.used.clone(),
        known: *known,
        rate: m.rate,
        cutoff: pre.cutoff,
        trim: m.trim,
        rows: n,
        gaps: m.gaps,
        t,
        q: [pick(&q[0], keep), pick(&q[1], keep)],
        qd: [pick(&qd[0], keep), pick(&qd[1], keep)],
        qdd: [pick(&qdd[0], keep), pick(&qdd[1], keep)],
        y: pick(&y, keep),
        tau: [pick(&tau[0], keep), pick(&tau[1], keep)],
    })
}

/// A log's motion low-passed and differentiated on its whole grid (the
/// first half of [`prepare`]), with the samples a fit keeps marked.
#[derive(Debug, Clone)]
pub(crate) struct Smoothed {
    /// The log's signals, as logged.
    pub signals: crate::log::Signals,
    /// The filter.
    pub filter: Butterworth,
    /// The log's mean rate, Hz.
    pub rate: f64,
    /// Filtered angles, their derivatives and second derivatives, at every
    /// row.
    pub q: [Vec<f64>; 2],
    pub qd: [Vec<f64>; 2],
    pub qdd: [Vec<f64>; 2],
    /// The seconds left out at each end and about each gap.
    pub trim: f64,
    /// The gaps in the stamps.
    pub gaps: usize,
    /// Rows outside the filter's transient at the ends and about the gaps.
    pub keep: Vec<bool>,
}

/// The filtering, differentiation and trims of [`prepare`], on the whole
/// grid.
pub(crate) fn smooth_log(log: &Log, pre: &Preprocess) -> Result<Smoothed, RigError> {
    let s = log.signals(pre.torque)?;
    let at_log = |message: String| RigError::Log {
        file: log.file.clone(),
        line: None,
        message,
    };
    let rate = mean_rate(&s.t);
    let filter = Butterworth::low_pass(pre.order, pre.cutoff, rate)
        .map_err(|e| at_log(format!("at its mean rate of {rate} Hz, {e}")))?;
    let smooth = |x: &[f64]| filter.filtfilt(x).map_err(|e| at_log(e.to_string()));
    // The stamps through the filter: their deviation from the straight line
    // through the first and last, for precision.
    let n = s.t.len();
    let (t0, t1) = (s.t[0], s.t[n - 1]);
    let line = |k: usize| t0 + (t1 - t0) * k as f64 / (n - 1) as f64;
    let dev: Vec<f64> = s.t.iter().enumerate().map(|(k, t)| t - line(k)).collect();
    let tf: Vec<f64> = smooth(&dev)?
        .iter()
        .enumerate()
        .map(|(k, d)| line(k) + d)
        .collect();
    if let Some(k) =
        (1..n).find(|&k| tf[k].partial_cmp(&tf[k - 1]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(at_log(format!(
            "its time stamps are too uneven for a cut-off of {} Hz: filtered, stamp {} no longer \
             follows stamp {} (raise the cut-off, or resample the log)",
            pre.cutoff,
            k + 1,
            k
        )));
    }
    let diff = |x: &[f64]| derivative(&tf, x).map_err(|e| at_log(e.to_string()));
    let q = [smooth(&s.q[0])?, smooth(&s.q[1])?];
    let qd = [diff(&q[0])?, diff(&q[1])?];
    let qdd = [diff(&qd[0])?, diff(&qd[1])?];
    let trim = match pre.trim {
        Some(t) if t.is_finite() && t >= 0.0 => t,
        Some(t) => {
            return Err(at_log(format!(
                "the trim of {t} s must be a finite number >= 0"
            )))
        }
        None => filter.transient(),
    };
    let mut dt: Vec<f64> = s.t.windows(2).map(|w| w[1] - w[0]).collect();
    let gap = GAP_FACTOR * median(&mut dt);
    let mut keep: Vec<bool> =
        s.t.iter()
            .map(|&t| t >= t0 + trim && t <= t1 - trim)
            .collect();
    let mut gaps = 0;
    for k in 1..n {
        if s.t[k] - s.t[k - 1] > gap {
            gaps += 1;
            let (a, b) = (s.t[k - 1] - trim, s.t[k] + trim);
            for (j, &t) in s.t.iter().enumerate() {
                if t >= a && t <= b {
                    keep[j] = false;
                }
            }
        }
    }
    if !keep.iter().any(|k| *k) {
        return Err(at_log(format!(
            "no samples are left once the filter's transient ({trim} s) is left out at the ends \
             of its {} s and around its {gaps} gap(s) in the time stamps: a fit needs a longer \
             record, or a higher cut-off (a shorter transient)",
            t1 - t0
        )));
    }
    Ok(Smoothed {
        signals: s,
        filter,
        rate,
        q,
        qd,
        qdd,
        trim,
        gaps,
        keep,
    })
}

fn fit_error(message: String) -> RigError {
    RigError::Fit { message }
}

/// The index of a base parameter's key.
pub fn base_index(key: &str) -> Option<usize> {
    BASE_KEYS.iter().position(|k| *k == key)
}

/// Parameters to hold: `KEY=VALUE[,KEY=VALUE...]` with the keys of
/// [`BASE_KEYS`] (`b1=0.001,cf2=0.078`), as (index, value) pairs.
///
/// ```
/// let fix = dpend_rig::identify::parse_fix("b1=0.001, cf2=0.078")?;
/// assert_eq!(fix, vec![(5, 0.001), (8, 0.078)]);
/// # Ok::<(), dpend_rig::RigError>(())
/// ```
///
/// # Errors
/// [`RigError::Fit`] naming the entry: not `KEY=VALUE`, an unknown key, a
/// key given twice, a value that is not a finite number, or a negative
/// value for a parameter that must be `>= 0` ([`NONNEGATIVE`]).
pub fn parse_fix(text: &str) -> Result<Vec<(usize, f64)>, RigError> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for item in text.split(',').map(str::trim) {
        if item.is_empty() {
            continue;
        }
        let Some((key, value)) = item.split_once('=') else {
            return Err(fit_error(format!(
                "`{item}` is not KEY=VALUE (e.g. b1=0.001); the keys are {}",
                BASE_KEYS.join(", ")
            )));
        };
        let (key, value) = (key.trim(), value.trim());
        let Some(idx) = base_index(key) else {
            let hint = BASE_KEYS
                .iter()
                .find(|k| k.eq_ignore_ascii_case(key))
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            return Err(fit_error(format!(
                "`{key}` is not a base parameter{hint}; the base parameters are {} ({})",
                BASE_KEYS.join(", "),
                BASE_KEYS
                    .iter()
                    .zip(BASE_MEANING)
                    .filter(|(k, m)| *k != m)
                    .map(|(k, m)| format!("{k} = {m}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        let Some(v) = value.parse::<f64>().ok().filter(|v| v.is_finite()) else {
            return Err(fit_error(format!(
                "`{key}={value}`: the value must be a finite number"
            )));
        };
        if NONNEGATIVE[idx] && v < 0.0 {
            return Err(fit_error(format!(
                "`{key}={value}`: {key} must be >= 0 (a parameter file allows no less)"
            )));
        }
        if out.iter().any(|(i, _)| *i == idx) {
            return Err(fit_error(format!("`{key}` is held twice")));
        }
        out.push((idx, v));
    }
    Ok(out)
}

/// How a base parameter came out of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Estimated from the data.
    Fitted,
    /// Held at a given value ([`parse_fix`]).
    Fixed,
    /// Held at 0, the least a parameter file allows ([`NONNEGATIVE`]): the
    /// best estimate within the allowed ranges has it there.
    AtBound,
}

impl Status {
    /// `fitted`, `fixed` or `at-bound`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Fitted => "fitted",
            Status::Fixed => "fixed",
            Status::AtBound => "at-bound",
        }
    }
}

/// The result of a [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The base parameters ([`BASE_KEYS`] order): estimates, held values and
    /// bounds.
    pub theta: [f64; 9],
    /// Each estimate's standard error, `sqrt` of the diagonal of
    /// `σ̂² (YᵀY)⁻¹` with `σ̂² = RSS / (n − p)` (`None` where not estimated).
    /// It takes the residuals as independent; filtered, they are correlated
    /// over about [`Prepared::correlation_lag`] samples, and this
    /// understates the uncertainty (see [`Fit::std_error_hac`]).
    pub std_error: [Option<f64>; 9],
    /// Standard errors that allow for the residuals' correlation: the
    /// Newey–West (Bartlett kernel) estimate `(YᵀY)⁻¹ S (YᵀY)⁻¹`, `S` the
    /// weighted autocovariance of the per-sample scores `Σ_e y_e r_e` up to
    /// each log's [`Prepared::correlation_lag`] (Newey and West,
    /// Econometrica 55, 703 (1987)). Still no allowance for model errors.
    pub std_error_hac: [Option<f64>; 9],
    /// How each came out.
    pub status: [Status; 9],
    /// The indices of the estimated parameters (the columns of the
    /// condition numbers and of [`Fit::correlation`]).
    pub estimated: Vec<usize>,
    /// The equations: two per sample kept.
    pub equations: usize,
    /// The residual sum of squares, N² m².
    pub rss: f64,
    /// The residual standard deviation `σ̂`, N m.
    pub sigma: f64,
    /// The condition number of the estimated parameters' regressor.
    pub condition: f64,
    /// The same with every column scaled to unit norm (what the data can
    /// separate, independent of the parameters' units).
    pub condition_scaled: f64,
    /// Singular values of the column-scaled regressor, largest first.
    pub singular_values: Vec<f64>,
    /// Correlations between the estimates (rows and columns as
    /// [`Fit::estimated`]).
    pub correlation: Vec<Vec<f64>>,
    /// What the data cannot separate, in words.
    pub warnings: Vec<String>,
}

/// A solve of the reduced problem for one set of estimated parameters.
struct Solve {
    /// Scaled estimates (one per estimated parameter).
    u: Vec<f64>,
    rss: f64,
    svd: Option<nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>>,
}

/// `min ‖A u − rhs‖` by SVD; `None` for a rank-deficient `A`.
fn solve_reduced(a: DMatrix<f64>, rhs: &DVector<f64>, rss0: f64) -> Option<Solve> {
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if smax.is_nan() || smax <= 0.0 || svd.singular_values.min() <= RANK_TOLERANCE * smax {
        return None;
    }
    let u = svd.solve(rhs, 0.0).ok()?;
    let r = &a * &u - rhs;
    Some(Solve {
        u: u.iter().copied().collect(),
        rss: r.norm_squared() + rss0,
        svd: Some(svd),
    })
}

fn combination(v: &[f64], cols: &[usize]) -> String {
    let mut terms: Vec<(f64, usize)> = v.iter().copied().zip(cols.iter().copied()).collect();
    terms.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
    let mut s = String::new();
    for (k, (c, j)) in terms.iter().filter(|(c, _)| c.abs() >= 0.1).enumerate() {
        let sign = if *c < 0.0 { "−" } else { "+" };
        if k == 0 {
            if *c < 0.0 {
                s.push('−');
            }
        } else {
            s.push_str(&format!(" {sign} "));
        }
        s.push_str(&format!("{:.2} {}", c.abs(), BASE_KEYS[*j]));
    }
    s
}

/// Least squares on the stacked equations of `data` (one or several
/// prepared logs), with the parameters of `fix` held at their values.
///
/// Columns are scaled to unit norm and reduced by one QR factorisation;
/// parameters a parameter file needs `>= 0` whose estimate would be
/// negative are held at 0 (the exact bounded least-squares solution, found
/// over the sets of parameters at their bound), and reported as
/// [`Status::AtBound`].
///
/// # Errors
/// [`RigError::Fit`]: a held parameter out of range or held twice, no more
/// than 9 equations or than parameters to estimate, a value that is not
/// finite, a parameter whose regressor column is zero (a joint that never
/// moves), or a regressor the data leave rank deficient (naming the
/// combination; hold one of its parameters).
pub fn fit(data: &[Prepared], fix: &[(usize, f64)]) -> Result<Fit, RigError> {
    for d in data {
        let k = d.len();
        if d.y.len() != k || d.tau[0].len() != k || d.tau[1].len() != k {
            return Err(fit_error(format!(
                "{}: {} stamps, {} regressor rows and {} and {} torques: a prepared log needs \
                 one of each per sample",
                d.file,
                k,
                d.y.len(),
                d.tau[0].len(),
                d.tau[1].len()
            )));
        }
    }
    let samples: usize = data.iter().map(Prepared::len).sum();
    let n = 2 * samples;
    let mut held: [Option<f64>; 9] = [None; 9];
    for &(i, v) in fix {
        let Some(key) = BASE_KEYS.get(i) else {
            return Err(fit_error(format!(
                "parameter index {i} to hold is not one of 0 to 8 ({})",
                BASE_KEYS.join(", ")
            )));
        };
        if !v.is_finite() || (NONNEGATIVE[i] && v < 0.0) || held[i].is_some() {
            return Err(fit_error(format!(
                "{key} cannot be held at {v}: once, at a finite value{}",
                if NONNEGATIVE[i] { " >= 0" } else { "" }
            )));
        }
        held[i] = Some(v);
    }
    let free: Vec<usize> = (0..9).filter(|&j| held[j].is_none()).collect();
    if n <= free.len().max(9) {
        return Err(fit_error(format!(
            "{n} equations ({samples} samples) are too few to estimate {} parameters",
            free.len()
        )));
    }
    let mut y = DMatrix::<f64>::zeros(n, 9);
    let mut tau = DVector::<f64>::zeros(n);
    let mut row = 0;
    for d in data {
        for (k, r) in d.y.iter().enumerate() {
            for (e, rr) in r.iter().enumerate() {
                for j in 0..9 {
                    y[(row, j)] = rr[j];
                }
                tau[row] = d.tau[e][k];
                row += 1;
            }
        }
    }
    if !y.iter().chain(tau.iter()).all(|v| v.is_finite()) {
        return Err(fit_error(
            "the regressor or the torques hold a value that is not finite".into(),
        ));
    }
    let mut scale = [1.0; 9];
    let mut zero = Vec::new();
    for j in 0..9 {
        let norm = y.column(j).norm();
        if norm > 0.0 {
            scale[j] = norm;
            y.column_mut(j).iter_mut().for_each(|v| *v /= norm);
        } else if held[j].is_none() {
            zero.push(j);
        }
    }
    if !zero.is_empty() {
        let names: Vec<String> = zero
            .iter()
            .map(|&j| {
                if BASE_KEYS[j] == BASE_MEANING[j] {
                    BASE_KEYS[j].to_string()
                } else {
                    format!("{} (= {})", BASE_KEYS[j], BASE_MEANING[j])
                }
            })
            .collect();
        let still = |js: &[usize]| js.iter().any(|j| zero.contains(j));
        let why = match (still(&[5, 7]), still(&[6, 8])) {
            (true, true) => ": neither joint moves",
            (true, false) => ": the shoulder never moves",
            (false, true) => ": the elbow never moves",
            _ => "",
        };
        return Err(fit_error(format!(
            "the logs cannot determine {}: {} of the regressor {} zero{why}; hold {} with fix \
             (e.g. {}=0), or fit on logs where both joints move",
            names.join(", "),
            if zero.len() > 1 {
                "their columns"
            } else {
                "its column"
            },
            if zero.len() > 1 { "are" } else { "is" },
            if zero.len() > 1 { "them" } else { "it" },
            BASE_KEYS[zero[0]]
        )));
    }
    // Ys = Q R; c = Qᵀ τ; the part of τ outside the columns' span is rss0.
    let qr = y.qr();
    let r = qr.r();
    let mut qt = tau.clone();
    qr.q_tr_mul(&mut qt);
    let c = qt.rows(0, 9).into_owned();
    let rss0: f64 = qt.rows(9, n - 9).norm_squared();
    let mut rhs = c.clone();
    for j in 0..9 {
        if let Some(v) = held[j] {
            rhs -= r.column(j) * (v * scale[j]);
        }
    }
    let solve_with = |est: &[usize]| -> Option<Solve> {
        if est.is_empty() {
            // Nothing left to estimate: the residual of the held values.
            return Some(Solve {
                u: Vec::new(),
                rss: rhs.norm_squared() + rss0,
                svd: None,
            });
        }
        let a = DMatrix::from_fn(9, est.len(), |i, k| r[(i, est[k])]);
        solve_reduced(a, &rhs, rss0)
    };
    let unconstrained = match solve_with(&free) {
        Some(s) => s,
        None => {
            // Name the combination the data cannot see.
            let a = DMatrix::from_fn(9, free.len(), |i, k| r[(i, free[k])]);
            let svd = a.svd(false, true);
            let (kmin, _) = svd
                .singular_values
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .unwrap_or((0, &0.0));
            let combo = svd
                .v_t
                .as_ref()
                .map(|vt| {
                    let v: Vec<f64> = vt.row(kmin).iter().copied().collect();
                    combination(&v, &free)
                })
                .unwrap_or_default();
            return Err(fit_error(format!(
                "the logs cannot determine the combination {combo} of the base parameters (the \
                 regressor is rank deficient): hold one of them with fix, or fit on a richer \
                 excitation"
            )));
        }
    };
    let bounded: Vec<usize> = free.iter().copied().filter(|&j| NONNEGATIVE[j]).collect();
    let feasible = |est: &[usize], s: &Solve| {
        est.iter()
            .zip(&s.u)
            .all(|(j, u)| !NONNEGATIVE[*j] || *u >= 0.0)
    };
    let mut best: (Vec<usize>, Vec<usize>, Solve) = (free.clone(), Vec::new(), unconstrained);
    let unconstrained_u: Vec<f64> = best.2.u.clone();
    if !feasible(&free, &best.2) {
        let mut found: Option<(Vec<usize>, Vec<usize>, Solve)> = None;
        for mask in 1u32..(1 << bounded.len()) {
            let zero: Vec<usize> = bounded
                .iter()
                .enumerate()
                .filter(|(b, _)| mask >> b & 1 == 1)
                .map(|(_, j)| *j)
                .collect();
            let est: Vec<usize> = free.iter().copied().filter(|j| !zero.contains(j)).collect();
            let s = solve_with(&est);
            let Some(s) = s else { continue };
            if !feasible(&est, &s) {
                continue;
            }
            let better = match &found {
                Some(f) => s.rss < f.2.rss,
                None => true,
            };
            if better {
                found = Some((est, zero, s));
            }
        }
        match found {
            Some(f) => best = f,
            None => {
                return Err(fit_error(
                    "no estimate keeps Ir, b1, b2, cf1 and cf2 >= 0 with a regressor of full \
                     rank: hold some of them with fix"
                        .into(),
                ))
            }
        }
    }
    let (est, zero, sol) = best;
    let mut theta = [0.0; 9];
    let mut status = [Status::Fitted; 9];
    for j in 0..9 {
        if let Some(v) = held[j] {
            theta[j] = v;
            status[j] = Status::Fixed;
        }
    }
    for &j in &zero {
        theta[j] = 0.0;
        status[j] = Status::AtBound;
    }
    for (k, &j) in est.iter().enumerate() {
        theta[j] = sol.u[k] / scale[j];
    }
    let p = est.len();
    let sigma2 = sol.rss / (n - p) as f64;
    let mut std_error = [None; 9];
    let mut std_error_hac = [None; 9];
    let mut correlation = vec![vec![0.0; p]; p];
    let mut singular_values = Vec::new();
    let (mut condition, mut condition_scaled) = (1.0, 1.0);
    let mut warnings = Vec::new();
    if let (true, Some(svd)) = (p > 0, sol.svd.as_ref()) {
        let sv = &svd.singular_values;
        // Cov(u) = σ̂² V Σ⁻² Vᵀ.
        let vt = svd.v_t.as_ref();
        // P = (AᵀA)⁻¹ = V Σ⁻² Vᵀ (scaled coordinates).
        let mut pm = DMatrix::<f64>::zeros(p, p);
        if let Some(vt) = vt {
            for a in 0..p {
                for b in 0..p {
                    let mut acc = 0.0;
                    for k in 0..sv.len() {
                        acc += vt[(k, a)] * vt[(k, b)] / (sv[k] * sv[k]);
                    }
                    pm[(a, b)] = acc;
                }
            }
        }
        let cov = &pm * sigma2;
        // Newey–West: P S P, S the Bartlett-weighted autocovariance of the
        // per-sample scores g_t = Σ_e y_te r_te up to each log's lag L:
        // S = Σ_{t,s} (1 − |t−s|/(L+1))₊ g_t g_sᵀ, which is exactly
        // Σ_m h_m h_mᵀ / (L+1) with h_m = Σ_{t=m}^{m+L} g_t (windows clipped
        // at the ends), a sum over moving windows: O(n p²).
        let mut sm = DMatrix::<f64>::zeros(p, p);
        for d in data.iter().filter(|d| !d.is_empty()) {
            let n_d = d.len();
            // prefix[k][a] = Σ_{t<k} g_t[a].
            let mut prefix = vec![vec![0.0; p]; n_d + 1];
            for (k, rows) in d.y.iter().enumerate() {
                let mut gk = vec![0.0; p];
                for (e, row) in rows.iter().enumerate() {
                    let res = d.residual(k, e, &theta);
                    for (a, &j) in est.iter().enumerate() {
                        gk[a] += row[j] / scale[j] * res;
                    }
                }
                for a in 0..p {
                    prefix[k + 1][a] = prefix[k][a] + gk[a];
                }
            }
            let lag = d.correlation_lag().min(n_d.saturating_sub(1));
            let w = 1.0 / (lag + 1) as f64;
            let mut h = vec![0.0; p];
            for m in -(lag as isize)..n_d as isize {
                let lo = m.max(0) as usize;
                let hi = ((m + lag as isize) as usize).min(n_d - 1) + 1;
                for a in 0..p {
                    h[a] = prefix[hi][a] - prefix[lo][a];
                }
                for a in 0..p {
                    for b in 0..p {
                        sm[(a, b)] += w * h[a] * h[b];
                    }
                }
            }
        }
        let hac = &pm * sm * &pm;
        for (a, &j) in est.iter().enumerate() {
            std_error[j] = Some(cov[(a, a)].sqrt() / scale[j]);
            std_error_hac[j] = Some(hac[(a, a)].max(0.0).sqrt() / scale[j]);
        }
        for a in 0..p {
            for b in 0..p {
                correlation[a][b] = cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt();
            }
        }
        let mut s: Vec<f64> = sv.iter().copied().collect();
        s.sort_by(|a, b| b.total_cmp(a));
        condition_scaled = s[0] / s[p - 1];
        let raw = DMatrix::from_fn(9, p, |i, k| r[(i, est[k])] * scale[est[k]]);
        let rs = raw.singular_values();
        condition = rs.max() / rs.min();
        // Weak directions.
        if let Some(vt) = vt {
            for k in 0..sv.len() {
                if sv[k] < WEAK_DIRECTION * s[0] {
                    let v: Vec<f64> = vt.row(k).iter().copied().collect();
                    warnings.push(format!(
                        "the data hardly determine the combination {} (its singular value is \
                         {:.1e} of the largest, column-scaled): those parameters trade off \
                         against each other; hold one of them, or fit on a richer excitation",
                        combination(&v, &est),
                        sv[k] / s[0]
                    ));
                }
            }
        }
        singular_values = s;
        for a in 0..p {
            for b in a + 1..p {
                let rho = correlation[a][b];
                if rho.abs() > CORRELATION_WARNING {
                    warnings.push(format!(
                        "the estimates of {} and {} are correlated (r = {rho:.4}): the data \
                         cannot separate them",
                        BASE_KEYS[est[a]], BASE_KEYS[est[b]]
                    ));
                }
            }
        }
        for &j in &est {
            let se = match (std_error[j], std_error_hac[j]) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            if let Some(se) = se {
                if se > theta[j].abs() {
                    warnings.push(format!(
                        "{}'s standard error ({}) exceeds its estimate ({}): the data do not \
                         determine it",
                        BASE_KEYS[j],
                        sig(se),
                        sig(theta[j])
                    ));
                }
            }
        }
    }
    for &j in &zero {
        let k = free.iter().position(|f| *f == j).unwrap_or(0);
        let raw = unconstrained_u.get(k).copied().unwrap_or(0.0) / scale[j];
        warnings.push(format!(
            "{} is held at 0, the least a parameter file allows: the best estimate within the \
             allowed ranges puts it there (with no range kept, it would be {}); a parameter the \
             data push below its range is one they do not determine",
            BASE_KEYS[j],
            sig(raw)
        ));
    }
    Ok(Fit {
        theta,
        std_error,
        std_error_hac,
        status,
        estimated: est,
        equations: n,
        rss: sol.rss,
        sigma: sigma2.sqrt(),
        condition,
        condition_scaled,
        singular_values,
        correlation,
        warnings,
    })
}

/// A number with 4 significant digits, as reports show it.
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        let decimals = (3.0 - e).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The base parameters `theta` in the rig's keys: `I2`, `Ir`, `b`, `cf`
/// directly; `I1 = L1 − m2 l1²`, `r2 = mr2 / m2` and
/// `r1 = (mr1 − m2 l1) / m1` with `m1`, `m2` and `l1` of `prior`, which
/// also gives `l2`, `gr`, the torque limits and `g` (what no recording of
/// the joints' motion determines: `docs/identification.md`).
///
/// # Errors
/// [`RigError::Fit`] when the result is not a valid rig
/// ([`RigParams::check`](dpend_models::RigParams::check): a mass matrix
/// that is not positive definite at some angle, say), naming what is wrong.
pub fn fitted_params(theta: &[f64; 9], prior: &RigParams) -> Result<RigParams, RigError> {
    let [l1_, i2, ir, mr1, mr2, b1, b2, cf1, cf2] = *theta;
    let (m1, m2, l1) = (prior.m1, prior.m2, prior.l1);
    let rig = RigParams {
        i1: l1_ - m2 * l1 * l1,
        i2,
        ir,
        r1: (mr1 - m2 * l1) / m1,
        r2: mr2 / m2,
        b1,
        b2,
        cf1,
        cf2,
        ..*prior
    };
    rig.check().map_err(|e| {
        fit_error(format!(
            "the fitted parameters are not a valid rig ({e}): the estimate is no physical \
             pendulum; check the logs, or hold the doubtful parameters with fix"
        ))
    })?;
    Ok(rig)
}

/// A parameter file's header lines saying which of the rig's keys were
/// fitted, held at given values and held at 0, by `status` (each with the
/// base parameter it comes from where the two differ: `I1 (from L1)`).
pub fn status_lines(status: &[Status; 9]) -> String {
    let rig_key = ["I1", "I2", "Ir", "r1", "r2", "b1", "b2", "cf1", "cf2"];
    let mut h = String::new();
    for (st, what) in [
        (Status::Fitted, "fitted"),
        (Status::Fixed, "held at given values"),
        (
            Status::AtBound,
            "held at 0 (the best estimate within the allowed ranges)",
        ),
    ] {
        let keys: Vec<String> = (0..9)
            .filter(|&j| status[j] == st)
            .map(|j| {
                if rig_key[j] == BASE_KEYS[j] {
                    rig_key[j].to_string()
                } else {
                    format!("{} (from {})", rig_key[j], BASE_KEYS[j])
                }
            })
            .collect();
        if !keys.is_empty() {
            h.push_str(&format!("{what}: {}\n", keys.join(", ")));
        }
    }
    h
}

/// The header comment of a fitted parameter file: where each value came
/// from (`logs` fitted with `pre`, held values, bounds, and the `prior`
/// file's keys).
pub fn provenance(logs: &[&str], prior: &str, pre: &Preprocess, fit: &Fit) -> String {
    let mut h = String::new();
    h.push_str(&format!(
        "identified by dpend identify {} from {}\n",
        env!("CARGO_PKG_VERSION"),
        logs.join(", ")
    ));
    h.push_str(&format!(
        "  ({} torque; zero-phase Butterworth order {} at {} Hz; {} equations, residual {} N m)\n",
        pre.torque.name(),
        pre.order,
        pre.cutoff,
        fit.equations,
        sig(fit.sigma)
    ));
    h.push_str(&status_lines(&fit.status));
    h.push_str(
        "  with L1 = I1 + m2 l1², mr1 = m1 r1 + m2 l1, mr2 = m2 r2 and the prior's m1, m2, l1\n",
    );
    h.push_str(&format!(
        "from the prior {prior}: m1, m2, l1, l2, gr, tl1, tl2, g (not identifiable from the \
         joints' motion, or known)\n"
    ));
    h
}

/// A torque RMSE: per joint and over both, N m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueRmse {
    /// Shoulder and elbow.
    pub joint: [f64; 2],
    /// Over both joints' equations: `sqrt((e1² + e2²) / 2)`.
    pub total: f64,
}

/// The RMS difference between the torques `theta` predicts on `data`
/// (through its filtered regressor) and its filtered torques.
pub fn torque_rmse(data: &Prepared, theta: &[f64; 9]) -> TorqueRmse {
    let mut ss = [0.0; 2];
    let n = data.y.len().min(data.tau[0].len()).min(data.tau[1].len());
    for k in 0..n {
        for (e, s) in ss.iter_mut().enumerate() {
            let d = data.residual(k, e, theta);
            *s += d * d;
        }
    }
    let n = n.max(1) as f64;
    let joint = [(ss[0] / n).sqrt(), (ss[1] / n).sqrt()];
    TorqueRmse {
        joint,
        total: ((ss[0] + ss[1]) / (2.0 * n)).sqrt(),
    }
}

/// A replay error of fitted parameters on a log: the RMS and the mean (the
/// bias) of the angle error per joint over the whole record, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayValidation {
    /// RMS, shoulder and elbow, rad.
    pub rms: [f64; 2],
    /// Mean of `q_sim − q_meas`, shoulder and elbow, rad.
    pub mean: [f64; 2],
}

/// The replay-error validation: `log`'s torques (`torque`) replayed through
/// the rig `params` from its first measured state, as `dpend replay` does
/// by default (zero-order hold, RK4 on the log's grid), and the whole
/// record's RMS and mean angle error per joint. `None` when the replay cannot be run
/// (the log lacks that torque, or the model blows up on it).
pub fn replay_validation(
    log: &Log,
    params: &RigParams,
    torque: TorqueSource,
) -> Option<ReplayValidation> {
    let opts = crate::replay::ReplayOptions {
        torque,
        hold: crate::replay::Hold::Zoh,
        method: crate::replay::Method::Rk4,
    };
    crate::replay::replay(params, log, &opts)
        .ok()
        .map(|r| ReplayValidation {
            rms: r.whole.rms,
            mean: r.whole.mean,
        })
}
