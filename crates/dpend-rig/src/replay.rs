//! Replay of measured torques: the rig's model driven by a log's torques
//! from the log's first measured state, beside what the rig did.
//!
//! *Description.* The rig's dynamics (`docs/rig.md`) are dpend's
//! [`Pendulum`] with rotors ([`RigParams::pendulum`]: absolute angles
//! θ1 = q1, θ2 = q1 + q2, canonical momenta), driven through
//! [`GeneralizedForces`] by [`RigForces`]: in joint coordinates
//! (`q̇1 = ω1`, `q̇2 = ω2 − ω1`) the joint torque
//!
//! ```text
//!   u_i = clip(τ_i(t), ±tl_i) − b_i q̇_i − cf_i atan(100 q̇_i)
//! ```
//!
//! enters as `Q1 = u1 − u2`, `Q2 = u2`. The torque `τ_i(t)` comes from the
//! log's rows (each clipped to `±tl_i`) on the log's own time grid: a
//! zero-order hold (row k's value on `[t_k, t_{k+1})`, [`Hold::Zoh`]) or
//! the straight line between rows k and k + 1 ([`Hold::Linear`]). Each log interval is integrated on its own
//! (so the torque is smooth inside every integration), either
//!
//! - [`Method::Rk4`]: one classical RK4 step per log interval (what the
//!   rig's own simulator does), or
//! - [`Method::Dopri5`]: adaptive Dormand–Prince 5(4) that stops at every
//!   log time (the torque's breakpoints), each interval starting with the
//!   step the previous one proposed.
//!
//! The start is row 0's measured angles and velocities. The result has the
//! simulated `q1, q2, q̇1, q̇2` at every log row beside the measured ones,
//! and the RMS and largest angle error per joint over the first 0.5 s, 1 s
//! and 2 s and over the whole record ([`Replay::windows`], [`Replay::whole`]). Errors are plain
//! differences `q_sim − q_meas` (not wrapped to a turn: a replay that
//! swings over where the rig did not is a whole turn off).
//!
//! ```
//! use dpend_models::RigParams;
//! use dpend_rig::{replay, Log, ReplayOptions};
//! let mut csv = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
//! for k in 0..50 {
//!     csv.push_str(&format!("{},0,0,0,0,0,0\n", k as f64 * 0.002));
//! }
//! let log = Log::parse(&csv, "still.csv")?;
//! let r = replay(&RigParams::dfki_c0(), &log, &ReplayOptions::default())?;
//! // Hanging still, no torque: it stays put.
//! assert_eq!(r.whole.rms, [0.0, 0.0]);
//! # Ok::<(), dpend_rig::RigError>(())
//! ```

use crate::error::RigError;
use crate::log::{Log, Signals, TorqueSource};
use dpend_models::{FrictionLaw, GeneralizedForces, Pendulum, RigParams};
use dpend_ode::{Dopri5, Dopri5Options, OdeError, Stats, Stepper, System};

/// How the torque between two log rows is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hold {
    /// Zero-order hold: row k's torque on `[t_k, t_{k+1})` (the default).
    #[default]
    Zoh,
    /// Linear interpolation between rows k and k + 1.
    Linear,
}

impl Hold {
    /// `zoh` or `linear`.
    pub fn name(self) -> &'static str {
        match self {
            Hold::Zoh => "zoh",
            Hold::Linear => "linear",
        }
    }
}

/// The integrator of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Method {
    /// One classical RK4 step per log interval (the default).
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) stopping at every log time.
    Dopri5 {
        /// Relative tolerance, in `[0, 1)`.
        rtol: f64,
        /// Absolute tolerance, >= 0 (not both zero).
        atol: f64,
    },
}

impl Method {
    /// `rk4` or `dopri5`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Dopri5 { .. } => "dopri5",
        }
    }
}

/// Options of [`replay`].
///
/// *Options* (defaults in parentheses): `torque`, the log's torque column
/// (measured); `hold`, the torque between rows (zero-order hold); `method`
/// (RK4, one step per log interval).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplayOptions {
    /// Which torque drives the model.
    pub torque: TorqueSource,
    /// How the torque between rows is formed.
    pub hold: Hold,
    /// The integrator.
    pub method: Method,
}

/// The windows of the error table, s from the log's first row; the whole
/// record follows them.
pub const WINDOWS: [f64; 3] = [0.5, 1.0, 2.0];

/// The generalised forces of the rig on one log interval: the motors'
/// torques (clipped to their limits) less the joint friction
/// `b q̇ + cf atan(k q̇)`, in joint coordinates, turned into the forces
/// conjugate to the absolute angles (`Q1 = u1 − u2`, `Q2 = u2`).
///
/// The torque is `tau + slope · (t − t0)` (per joint), then clipped: a
/// constant for a zero-order hold, a straight line for linear
/// interpolation.
///
/// ```
/// use dpend_models::{GeneralizedForces, RigParams};
/// use dpend_rig::RigForces;
/// let rig = RigParams::dfki_c0();
/// let f = RigForces::new(&rig)?.holding([20.0, 0.5]);
/// // At rest: the shoulder torque clipped to tl1 = 10, the elbow's reaction on link 1.
/// assert_eq!(f.forces(0.0, &[0.0; 4], [0.0, 0.0]), [10.0 - 0.5, 0.5]);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigForces {
    /// Viscous friction per joint, N m s/rad.
    pub b: [f64; 2],
    /// Coulomb friction per joint, N m (in `cf · atan(k q̇)`).
    pub cf: [f64; 2],
    /// The `k` of `atan(k q̇)`, s/rad.
    pub sharpness: f64,
    /// Torque limits per joint, N m.
    pub limit: [f64; 2],
    /// Start of the interval, s.
    pub t0: f64,
    /// Torque at `t0`, N m.
    pub tau: [f64; 2],
    /// Rate of change of the torque, N m/s.
    pub slope: [f64; 2],
}

impl RigForces {
    /// The rig's friction and limits, no torque.
    ///
    /// # Errors
    /// As [`RigParams::check`].
    pub fn new(rig: &RigParams) -> Result<Self, dpend_models::ModelError> {
        let f = rig.friction()?;
        let sharpness = match f.law {
            FrictionLaw::Atan { sharpness } => sharpness,
            _ => dpend_models::RIG_COULOMB_SHARPNESS,
        };
        Ok(Self {
            b: [f.joints[0].damping(), f.joints[1].damping()],
            cf: [f.joints[0].kinetic(), f.joints[1].kinetic()],
            sharpness,
            limit: rig.torque_limits(),
            t0: 0.0,
            tau: [0.0; 2],
            slope: [0.0; 2],
        })
    }

    /// The same friction holding the torque `tau` constant.
    pub fn holding(self, tau: [f64; 2]) -> Self {
        Self {
            t0: 0.0,
            tau,
            slope: [0.0; 2],
            ..self
        }
    }

    /// The same friction with the torque running from `tau0` at `t0` to
    /// `tau1` at `t1` (> `t0`) along a straight line.
    pub fn ramp(self, t0: f64, tau0: [f64; 2], t1: f64, tau1: [f64; 2]) -> Self {
        let dt = t1 - t0;
        Self {
            t0,
            tau: tau0,
            slope: [(tau1[0] - tau0[0]) / dt, (tau1[1] - tau0[1]) / dt],
            ..self
        }
    }

    /// The joint torques `u` (motor less friction) at time `t` and joint
    /// velocities `qd`, N m.
    #[inline(always)]
    pub fn joint_torques(&self, t: f64, qd: [f64; 2]) -> [f64; 2] {
        let s = t - self.t0;
        std::array::from_fn(|i| {
            let motor = (self.tau[i] + self.slope[i] * s).clamp(-self.limit[i], self.limit[i]);
            motor - self.b[i] * qd[i] - self.cf[i] * (self.sharpness * qd[i]).atan()
        })
    }
}

impl GeneralizedForces for RigForces {
    #[inline(always)]
    fn forces(&self, t: f64, _y: &[f64; 4], omega: [f64; 2]) -> [f64; 2] {
        let [u1, u2] = self.joint_torques(t, [omega[0], omega[1] - omega[0]]);
        [u1 - u2, u2]
    }
}

/// The errors of one window of the record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowError {
    /// The window's length, s (`None`: the whole record).
    pub window: Option<f64>,
    /// False when the record is shorter than the window: then the other
    /// fields are those of the whole record, and the table says so.
    pub covered: bool,
    /// The rows in the window.
    pub rows: usize,
    /// The time the rows span, s (last row's time less the first's).
    pub span: f64,
    /// RMS of `q_sim − q_meas` per joint, rad.
    pub rms: [f64; 2],
    /// Largest `|q_sim − q_meas|` per joint, rad.
    pub max: [f64; 2],
    /// When the largest error occurred, per joint, s.
    pub t_max: [f64; 2],
    /// Mean of `q_sim − q_meas` per joint (the bias), rad.
    pub mean: [f64; 2],
    /// RMS of the error about its mean per joint (the standard deviation,
    /// `sd² = rms² − mean²`), rad: the part of the error that is not a
    /// constant offset between the simulated and the measured angle.
    pub sd: [f64; 2],
}

impl WindowError {
    /// `0.5 s`, `1 s`, `2 s` or `whole (9.98 s)`.
    pub fn label(&self) -> String {
        match self.window {
            Some(w) => format!("{} s", dpend_ode::Num(w)),
            None => format!("whole ({} s)", dpend_ode::Num(round3(self.span))),
        }
    }
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// A replay's result: the simulated and measured signals at every log row,
/// and the errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// The log's file (for messages).
    pub file: String,
    /// Log times, s.
    pub t: Vec<f64>,
    /// Simulated `q1, q2` (rad) and `q̇1, q̇2` (rad/s), the rig's relative
    /// coordinates.
    pub sim: [Vec<f64>; 4],
    /// Measured `q1, q2, q̇1, q̇2`.
    pub meas: [Vec<f64>; 4],
    /// The torque applied at each row (after clipping), N m.
    pub tau: [Vec<f64>; 2],
    /// How many rows' torque was clipped to the limit, per joint.
    pub clipped: [usize; 2],
    /// The log columns used: time, q1, q2, q̇1, q̇2, τ1, τ2.
    pub used: [String; 7],
    /// The options of the run.
    pub options: ReplayOptions,
    /// Integration work.
    pub stats: Stats,
    /// The errors over the windows of [`WINDOWS`].
    pub windows: Vec<WindowError>,
    /// The errors over the whole record.
    pub whole: WindowError,
}

impl Replay {
    /// The windows of [`WINDOWS`], then the whole record.
    pub fn all_windows(&self) -> impl Iterator<Item = &WindowError> {
        self.windows.iter().chain(std::iter::once(&self.whole))
    }

    /// The error table as text, one row per window (what `dpend replay`
    /// prints): RMS, largest and mean error per joint.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<16} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
            "window", "rows", "rms q1", "max q1", "mean q1", "rms q2", "max q2", "mean q2"
        );
        for w in self.all_windows() {
            let label = if w.covered {
                w.label()
            } else {
                format!("{} s", dpend_ode::Num(w.window.unwrap_or(w.span)))
            };
            if w.covered {
                s.push_str(&format!(
                    "{:<16} {:>6} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4}\n",
                    label, w.rows, w.rms[0], w.max[0], w.mean[0], w.rms[1], w.max[1], w.mean[1]
                ));
            } else {
                s.push_str(&format!(
                    "{:<16} {:>6} longer than the record ({} s): see the whole record\n",
                    label,
                    "-",
                    dpend_ode::Num(round3(w.span))
                ));
            }
        }
        s.push_str(
            "(errors in rad: simulated minus measured angle; mean: its average, the bias)\n",
        );
        s
    }
}

/// The errors over the rows `0..n`.
fn window_error(t: &[f64], sim: &[Vec<f64>; 4], meas: &[Vec<f64>; 4], n: usize) -> WindowError {
    let mut rms = [0.0; 2];
    let mut max = [0.0f64; 2];
    let mut t_max = [t[0]; 2];
    let mut mean = [0.0; 2];
    let mut sd = [0.0; 2];
    for j in 0..2 {
        let mut sum = 0.0;
        let mut sum_e = 0.0;
        for k in 0..n {
            let e = sim[j][k] - meas[j][k];
            sum += e * e;
            sum_e += e;
            if e.abs() > max[j] {
                max[j] = e.abs();
                t_max[j] = t[k];
            }
        }
        rms[j] = (sum / n as f64).sqrt();
        mean[j] = sum_e / n as f64;
        // Two passes: the deviations from the mean, not `rms² − mean²`,
        // which cancels when the error is nearly constant.
        let dev: f64 = (0..n)
            .map(|k| {
                let d = sim[j][k] - meas[j][k] - mean[j];
                d * d
            })
            .sum();
        sd[j] = (dev / n as f64).sqrt();
    }
    WindowError {
        window: None,
        covered: true,
        rows: n,
        span: t[n - 1] - t[0],
        rms,
        max,
        t_max,
        mean,
        sd,
    }
}

/// Replay `log`'s torques through the rig `params` (see the module's
/// documentation).
///
/// # Errors
/// [`RigError::Log`] when the log lacks the columns of `opts.torque`;
/// [`RigError::Params`] (file `"parameters"`) for parameters
/// [`RigParams::check`] refuses; [`RigError::Replay`] for bad tolerances,
/// and naming the time, for a simulated state that becomes non-finite (the
/// model blew up) or an integration that cannot continue.
pub fn replay(params: &RigParams, log: &Log, opts: &ReplayOptions) -> Result<Replay, RigError> {
    let signals = log.signals(opts.torque)?;
    replay_signals(params, &signals, &log.file, opts)
}

/// [`replay`] on signals already taken from a log; `file` names it in
/// errors.
///
/// # Errors
/// As [`replay`]; also [`RigError::Log`] for signals of unequal lengths,
/// fewer than two rows, non-finite values or times that do not increase.
pub fn replay_signals(
    params: &RigParams,
    s: &Signals,
    file: &str,
    opts: &ReplayOptions,
) -> Result<Replay, RigError> {
    let log_err = |line: Option<usize>, message: String| RigError::Log {
        file: file.to_string(),
        line,
        message,
    };
    let n = s.t.len();
    let lens = [
        s.q[0].len(),
        s.q[1].len(),
        s.v[0].len(),
        s.v[1].len(),
        s.tau[0].len(),
        s.tau[1].len(),
    ];
    if lens.iter().any(|&l| l != n) {
        return Err(log_err(
            None,
            format!("signals of unequal lengths: time {n}, the others {lens:?}"),
        ));
    }
    if n < 2 {
        return Err(log_err(
            None,
            format!("has {n} rows; a replay needs at least 2"),
        ));
    }
    for k in 0..n {
        let row = [
            s.t[k],
            s.q[0][k],
            s.q[1][k],
            s.v[0][k],
            s.v[1][k],
            s.tau[0][k],
            s.tau[1][k],
        ];
        if let Some(c) = row.iter().position(|v| !v.is_finite()) {
            return Err(log_err(
                None,
                format!(
                    "data row {} (0-based {k}): `{}` is {}, not a finite number",
                    k + 1,
                    s.used[c],
                    row[c]
                ),
            ));
        }
        if k > 0 && s.t[k] <= s.t[k - 1] {
            return Err(log_err(
                None,
                format!(
                    "data row {}: time {} does not increase after {}",
                    k + 1,
                    s.t[k],
                    s.t[k - 1]
                ),
            ));
        }
    }
    let params_err = |e: dpend_models::ModelError| RigError::Params {
        file: "parameters".into(),
        message: e.to_string(),
    };
    let pendulum = params.pendulum().map_err(params_err)?;
    let forces = RigForces::new(params).map_err(params_err)?;
    let replay_err = |t: Option<f64>, message: String| RigError::Replay {
        file: file.to_string(),
        t,
        message,
    };
    let dopri = match opts.method {
        Method::Rk4 => None,
        Method::Dopri5 { rtol, atol } => Some(
            Dopri5Options::<4>::with_tol(rtol, atol)
                .map_err(|e| replay_err(None, e.to_string()))?,
        ),
    };

    // The applied torques, clipped row by row.
    let mut clipped = [0usize; 2];
    let tau: [Vec<f64>; 2] = std::array::from_fn(|j| {
        let lim = forces.limit[j];
        s.tau[j]
            .iter()
            .map(|&x| {
                if x.abs() > lim {
                    clipped[j] += 1;
                }
                x.clamp(-lim, lim)
            })
            .collect()
    });

    let theta = |q1: f64, q2: f64| [q1, q1 + q2];
    let [th1, th2] = theta(s.q[0][0], s.q[1][0]);
    let mut y = pendulum
        .canonical_from_velocities([th1, th2, s.v[0][0], s.v[0][0] + s.v[1][0]])
        .map_err(|e| log_err(None, format!("first row: {e}")))?;
    let mut sim: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(n));
    let push = |sim: &mut [Vec<f64>; 4], y: &[f64; 4], p: &Pendulum<RigForces>| {
        let [w1, w2] = p.velocities(y);
        sim[0].push(y[0]);
        sim[1].push(y[1] - y[0]);
        sim[2].push(w1);
        sim[3].push(w2 - w1);
    };
    let mut stats = Stats::default();
    let mut h_next: Option<f64> = None;
    for k in 0..n {
        let f = match (opts.hold, k + 1 < n) {
            (Hold::Linear, true) => forces.ramp(
                s.t[k],
                [tau[0][k], tau[1][k]],
                s.t[k + 1],
                [tau[0][k + 1], tau[1][k + 1]],
            ),
            _ => forces.holding([tau[0][k], tau[1][k]]),
        };
        let sys = pendulum.with_forces(f);
        if k == 0 {
            // The start is the measured state itself (its round trip
            // through the momenta would differ in the last bit).
            let start = [s.q[0][0], s.q[1][0], s.v[0][0], s.v[1][0]];
            for (c, v) in sim.iter_mut().zip(start) {
                c.push(v);
            }
        } else {
            push(&mut sim, &y, &sys);
        }
        if k + 1 == n {
            break;
        }
        let (t0, t1) = (s.t[k], s.t[k + 1]);
        let blew_up = |e: OdeError| match e {
            OdeError::NonFinite { t } => replay_err(
                Some(t),
                format!(
                    "the simulated state became non-finite (the model blew up) at t = {t} s, \
                     data row {}",
                    k + 1
                ),
            ),
            e => replay_err(Some(t0), format!("at t = {t0} s, data row {}: {e}", k + 1)),
        };
        match dopri {
            None => {
                // One RK4 step over the interval (dpend-ode's step, without a
                // stepper: a new one per interval would also evaluate the
                // end point, which the next interval's torque makes stale).
                dpend_ode::interrupt::check(t0).map_err(blew_up)?;
                let k1 = sys.rhs(t0, &y);
                y = dpend_ode::rk4::step_from(&sys, t0, &y, &k1, t1 - t0);
                stats.n_eval += 4;
                stats.n_accept += 1;
            }
            Some(o) => {
                let o = Dopri5Options { h0: h_next, ..o };
                let mut st = Dopri5::new(sys, t0, y, t1, o).map_err(blew_up)?;
                while !st.finished() {
                    st.step().map_err(blew_up)?;
                }
                let w = st.stats();
                stats.n_eval += w.n_eval;
                stats.n_accept += w.n_accept;
                stats.n_reject += w.n_reject;
                h_next = st.proposed_step();
                y = *st.y();
            }
        }
        if !y.iter().all(|v| v.is_finite()) {
            return Err(replay_err(
                Some(t1),
                format!(
                    "the simulated state became non-finite (the model blew up) at t = {t1} s, \
                     data row {}",
                    k + 2
                ),
            ));
        }
    }
    let meas = [
        s.q[0].clone(),
        s.q[1].clone(),
        s.v[0].clone(),
        s.v[1].clone(),
    ];
    let t = s.t.clone();
    let duration = t[n - 1] - t[0];
    let mut windows = Vec::with_capacity(WINDOWS.len());
    for &w in &WINDOWS {
        if w > duration {
            windows.push(WindowError {
                window: Some(w),
                covered: false,
                ..window_error(&t, &sim, &meas, n)
            });
        } else {
            // Rows with t − t0 <= w (at least one, the first).
            let rows = t.partition_point(|&x| x - t[0] <= w);
            windows.push(WindowError {
                window: Some(w),
                ..window_error(&t, &sim, &meas, rows)
            });
        }
    }
    let whole = window_error(&t, &sim, &meas, n);
    Ok(Replay {
        file: file.to_string(),
        t,
        sim,
        meas,
        tau,
        clipped,
        used: s.used.clone(),
        options: *opts,
        stats,
        windows,
        whole,
    })
}

#[cfg(test)]
mod tests {
    use super::window_error;

    /// An error `c + a sin(2π t)` over whole periods: mean `c`, standard
    /// deviation `a/√2`, RMS `√(c² + a²/2)`, largest `|c| + a` at the
    /// quarter period; a joint with a constant error has `sd = 0` exactly
    /// up to rounding (the two-pass sum does not cancel).
    #[test]
    fn window_error_splits_the_bias_from_the_rest() {
        let n = 4000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / n as f64 * 3.0).collect();
        let (c, a) = (-0.08, 0.03);
        let meas: [Vec<f64>; 4] = std::array::from_fn(|_| vec![1.0; n]);
        let mut sim = meas.clone();
        for k in 0..n {
            sim[0][k] += c + a * (2.0 * std::f64::consts::PI * t[k]).sin();
            sim[1][k] += 0.25;
        }
        let w = window_error(&t, &sim, &meas, n);
        assert!((w.mean[0] - c).abs() < 1e-15, "{w:?}");
        assert!((w.sd[0] - a / 2f64.sqrt()).abs() < 1e-12, "{w:?}");
        assert!(
            (w.rms[0] - (c * c + a * a / 2.0).sqrt()).abs() < 1e-12,
            "{w:?}"
        );
        assert!((w.max[0] - (c.abs() + a)).abs() < 1e-9, "{w:?}");
        assert!((w.t_max[0] - 0.75).abs() < 1e-3, "{w:?}");
        assert!((w.mean[1] - 0.25).abs() < 1e-15 && w.sd[1] < 1e-15, "{w:?}");
        assert!((w.rms[1] - 0.25).abs() < 1e-15, "{w:?}");
    }
}
