//! Regions of attraction: from which starts does a controller bring the
//! pendulum to its goal and keep it there?
//!
//! For every start of a grid (offsets of two state components from the
//! target), the closed loop runs as [`crate::closed_loop::simulate`] runs it
//! — sampled at `rate`, zero-order hold, torque limits, no noise — and the
//! result is the time from which the state stays inside the goal box
//! `|e_i| <= tolerance_i` (angles wrapped) until `t_end`, or NaN if it is
//! not inside at the end. A run stops early once the LQR's cost to go
//! `eᵀSe` falls below `settle · c_box`, where `c_box = min_i tol_i² /
//! (S⁻¹)_ii` makes `{eᵀSe <= c_box}` the largest level set of the cost to go
//! inside the goal box: the cost to go never grows along the linear closed
//! loop, so a start inside that ellipsoid stays inside the box; at the
//! default `settle = 10⁻⁴` the ellipsoid is a hundred times smaller than the
//! box in every direction, where the nonlinear terms are of relative size
//! 10⁻⁴ and the torque is far from any limit. Rows of the grid run in
//! parallel.
//!
//! The loop is specialised for linear state feedback `u = u* − K e` (the
//! LQR), without noise or delay, and runs eight starts at once in the SIMD
//! lanes of `dpend-ensemble` (its right-hand side plus each lane's held
//! torque; the control law too is computed lane-wise), bit for bit the
//! scalar [`settle_time`]: one RK4 step per sample by default. A lane whose
//! run ends takes the next start of its block at once (each lane keeps its
//! own sample clock), so a chunk never waits for its slowest start.

use crate::closed_loop::{canonical, input_mask, joint_state, limited, rk4};
use crate::controller::LqrController;
use crate::lqr::{wrap, wrap_reduced, WRAP_EXACT};
use crate::lqr::{ControlError, Lqr};
use dpend_analysis::linearize::Input;
use dpend_ensemble::lanes::{rhs_guarded, Coeffs, State, LANES, V};
use dpend_models::{GeneralizedForces, Pendulum};
use dpend_ode::arith::madd;
use dpend_ode::System;
use rayon::prelude::*;

/// The most starts one map may have (each holds 40 bytes while it runs).
pub const MAX_STARTS: usize = 1 << 22;

/// A grid axis over one state component's offset from the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoaAxis {
    /// 0..=3: `q1, q2, q̇1, q̇2`.
    pub component: usize,
    /// First offset.
    pub from: f64,
    /// Last offset.
    pub to: f64,
    /// Number of points (>= 1).
    pub n: usize,
}

impl RoaAxis {
    /// The `k`-th offset (evenly spaced, both ends included).
    pub fn value(&self, k: usize) -> f64 {
        if self.n <= 1 {
            self.from
        } else {
            self.from + (self.to - self.from) * k as f64 / (self.n - 1) as f64
        }
    }
}

/// What a region-of-attraction map computes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoaOptions {
    /// Run length, s (> 0).
    pub t_end: f64,
    /// Controller rate, Hz (> 0).
    pub rate: f64,
    /// RK4 steps per sample (>= 1).
    pub substeps: usize,
    /// Torque limit per joint, N m (> 0, inf for none).
    pub torque_limit: [f64; 2],
    /// The goal box around the target, per component (> 0).
    pub tolerance: [f64; 4],
    /// Stop a run once `eᵀSe` is below this fraction of the largest cost to
    /// go whose level set fits in the goal box (in [0, 1); 0 never stops
    /// early).
    pub settle: f64,
}

impl Default for RoaOptions {
    fn default() -> Self {
        Self {
            t_end: 5.0,
            rate: 500.0,
            substeps: 1,
            torque_limit: [f64::INFINITY; 2],
            tolerance: [0.05, 0.05, 0.5, 0.5],
            settle: 1e-4,
        }
    }
}

struct Hold {
    tau: [f64; 2],
}

impl GeneralizedForces for Hold {
    #[inline(always)]
    fn forces(&self, _t: f64, _y: &[f64; 4], _w: [f64; 2]) -> [f64; 2] {
        [self.tau[0] - self.tau[1], self.tau[1]]
    }
}

/// The time from which one run stays in the goal box (NaN if it is not in
/// it at the end).
pub fn settle_time(
    p: &Pendulum,
    lqr: &LqrController,
    input: Input,
    x0: [f64; 4],
    opts: &RoaOptions,
    c_box: f64,
) -> f64 {
    let settle = opts.settle * c_box;
    let mut y = canonical(p, &x0);
    let period = 1.0 / opts.rate;
    let n = (opts.t_end * opts.rate).floor() as usize;
    let mut entered: Option<f64> = None;
    let mask = input_mask(input);
    for k in 0..=n {
        let t = k as f64 * period;
        let x = joint_state(p, &y);
        if !x.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let e = lqr.error(&x);
        let inside = e
            .iter()
            .zip(&opts.tolerance)
            .all(|(e, tol)| e.abs() <= *tol);
        match (inside, entered) {
            (true, None) => entered = Some(t),
            (false, Some(_)) => entered = None,
            _ => {}
        }
        if inside && lqr.cost_of_error(&e) < settle {
            return entered.unwrap_or(t);
        }
        if k == n {
            break;
        }
        // As the general loop: the command of the measured (here exact) state.
        let tau = limited(lqr.torque_of_error(&e), mask, opts.torque_limit);
        let sys = p.with_forces(Hold { tau });
        // The sample grid exactly as the general loop steps it.
        let h = ((k + 1) as f64 * period - t) / opts.substeps as f64;
        for _ in 0..opts.substeps {
            y = rk4(&sys, 0.0, y, h);
        }
    }
    entered.unwrap_or(f64::NAN)
}

fn check_options(opts: &RoaOptions) -> Result<(), ControlError> {
    let bad = |field: &'static str, value: String, allowed: &str| {
        Err(ControlError::Invalid {
            field,
            value,
            allowed: allowed.into(),
        })
    };
    if !(opts.t_end.is_finite() && opts.t_end > 0.0) {
        return bad(
            "t_end",
            opts.t_end.to_string(),
            "must be a finite number > 0",
        );
    }
    if !(opts.rate.is_finite() && opts.rate > 0.0) || opts.rate * opts.t_end > 1e7 {
        return bad(
            "rate",
            opts.rate.to_string(),
            "must be > 0 with at most 10⁷ samples per run",
        );
    }
    if opts.substeps == 0 || opts.substeps > 1000 {
        return bad("substeps", opts.substeps.to_string(), "must be in 1..=1000");
    }
    if opts.torque_limit.iter().any(|l| l.is_nan() || *l <= 0.0) {
        return bad(
            "torque_limit",
            format!("{:?}", opts.torque_limit),
            "must be > 0 (inf for none)",
        );
    }
    if opts.tolerance.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
        return bad(
            "tolerance",
            format!("{:?}", opts.tolerance),
            "must be finite and > 0",
        );
    }
    if !(opts.settle.is_finite() && (0.0..1.0).contains(&opts.settle)) {
        return bad("settle", opts.settle.to_string(), "must be in [0, 1)");
    }
    Ok(())
}

/// `min_i tol_i² / (S⁻¹)_ii`: the largest `c` whose level set `eᵀSe <= c`
/// lies in the box `|e_i| <= tol_i` (0 if S is singular).
pub fn box_cost(lqr: &Lqr, tol: &[f64; 4]) -> f64 {
    let Some(inv) = lqr.solution.s.clone().try_inverse() else {
        return 0.0;
    };
    (0..4)
        .map(|i| tol[i] * tol[i] / inv[(i, i)])
        .filter(|c| c.is_finite() && *c > 0.0)
        .fold(f64::INFINITY, f64::min)
        .min(f64::MAX)
}

/// `LqrController`'s law lane by lane: the same operations per lane as
/// [`LqrController::error`], [`LqrController::cost_of_error`],
/// [`LqrController::torque_of_error`] and [`limited`], written as loops
/// over the lanes so that they vectorise.
struct LaneLaw<'a> {
    ctl: &'a LqrController,
    mask: [f64; 2],
    limit: [f64; 2],
}

impl LaneLaw<'_> {
    /// The state errors, angles wrapped as [`wrap`] wraps them (its
    /// branch-free exact reduction lane-wise; the general path for a lane
    /// beyond [`WRAP_EXACT`]).
    #[inline(always)]
    fn error(&self, x: &State) -> State {
        let x0 = self.ctl.target();
        let mut e = [[0.0; LANES]; 4];
        for j in 0..4 {
            for l in 0..LANES {
                e[j][l] = x[j][l] - x0[j];
            }
        }
        for ej in e.iter_mut().take(2) {
            let mut far = [false; LANES];
            for l in 0..LANES {
                far[l] = ej[l].abs() > WRAP_EXACT;
            }
            if far.iter().any(|f| *f) {
                for v in ej.iter_mut() {
                    *v = wrap(*v);
                }
            } else {
                for v in ej.iter_mut() {
                    *v = wrap_reduced(*v);
                }
            }
        }
        e
    }

    /// `eᵀ S e` per lane.
    #[inline(always)]
    fn cost(&self, e: &State) -> V {
        let s = self.ctl.cost_matrix();
        let mut c = [0.0; LANES];
        for i in 0..4 {
            for j in 0..4 {
                let sij = s[i][j];
                for l in 0..LANES {
                    c[l] += e[i][l] * sij * e[j][l];
                }
            }
        }
        c
    }

    /// The limited joint torques `[τ1, τ2]` per lane.
    #[inline(always)]
    fn torque(&self, e: &State) -> [V; 2] {
        let (u0, k, m) = self.ctl.gains();
        let mut u = [[0.0; LANES]; 2];
        for i in 0..m {
            let row = k[i];
            for l in 0..LANES {
                u[i][l] = u0[i]
                    - (row[0] * e[0][l] + row[1] * e[1][l] + row[2] * e[2][l] + row[3] * e[3][l]);
            }
        }
        // `OperatingPoint::torques`: the m inputs onto the two joints.
        let cmd = match self.ctl.input() {
            Input::Shoulder => [u[0], [0.0; LANES]],
            Input::Elbow => [[0.0; LANES], u[0]],
            _ => u,
        };
        let mut tau = [[0.0; LANES]; 2];
        for j in 0..2 {
            for l in 0..LANES {
                let c = if cmd[j][l].is_finite() {
                    cmd[j][l] * self.mask[j]
                } else {
                    0.0
                };
                tau[j][l] = c.clamp(-self.limit[j], self.limit[j]);
            }
        }
        tau
    }
}

/// The starts of `starts` run [`LANES`] at a time in the SIMD lanes of
/// `dpend-ensemble` (its right-hand side, bit for bit `Pendulum::rhs`,
/// plus each lane's held torque as generalised forces): bit for bit
/// [`settle_time`] per start. A lane whose run ends takes the next start at
/// once, each lane on its own sample clock, so no lane idles while a slow
/// neighbour finishes.
fn settle_block<const COUPLED: bool>(
    p: &Pendulum,
    c: &Coeffs<COUPLED>,
    ctl: &LqrController,
    starts: &[[f64; 4]],
    opts: &RoaOptions,
    c_box: f64,
) -> Vec<f64> {
    const IDLE: usize = usize::MAX;
    let settle = opts.settle * c_box;
    let law = LaneLaw {
        ctl,
        mask: input_mask(ctl.input()),
        limit: opts.torque_limit,
    };
    let period = 1.0 / opts.rate;
    let n = (opts.t_end * opts.rate).floor() as usize;
    let mut out = vec![f64::NAN; starts.len()];
    let mut next = 0;
    let mut who = [IDLE; LANES];
    // Sample counters as f64 (exact integers: `k as f64` of the scalar
    // loop) and entry times (NaN: not in the box).
    let last = n as f64;
    let mut k = [0.0; LANES];
    let mut entered = [f64::NAN; LANES];
    let mut y: State = [[0.0; LANES]; 4];
    let scalar = |_: usize, yl: &[f64; 4]| p.rhs(0.0, yl);
    let plus = |f: &mut State, q: &[V; 2]| {
        for l in 0..LANES {
            f[2][l] += q[0][l];
            f[3][l] += q[1][l];
        }
    };
    loop {
        for l in 0..LANES {
            if who[l] == IDLE && next < starts.len() {
                let yl = canonical(p, &starts[next]);
                for j in 0..4 {
                    y[j][l] = yl[j];
                }
                who[l] = next;
                k[l] = 0.0;
                entered[l] = f64::NAN;
                next += 1;
            }
        }
        if who.iter().all(|w| *w == IDLE) {
            break;
        }
        let f0 = rhs_guarded(c, &y, &scalar);
        // The joint state (the velocities are the right-hand side's first
        // two components, as `Pendulum::velocities` forms them).
        let mut x = [[0.0; LANES]; 4];
        for l in 0..LANES {
            x[0][l] = y[0][l];
            x[1][l] = y[1][l] - y[0][l];
            x[2][l] = f0[0][l];
            x[3][l] = f0[1][l] - f0[0][l];
        }
        let e = law.error(&x);
        let cost = law.cost(&e);
        let q = {
            let tau = law.torque(&e);
            let mut q = [[0.0; LANES]; 2];
            for l in 0..LANES {
                q[0][l] = tau[0][l] - tau[1][l];
                q[1][l] = tau[1][l];
            }
            q
        };
        // Lane-wise: the sample time, the goal-box test, the time the run
        // entered the box (NaN while outside) and whether the run ends here.
        let mut t = [0.0; LANES];
        let mut ends = [false; LANES];
        for l in 0..LANES {
            t[l] = k[l] * period;
            let finite = x[0][l].is_finite()
                & x[1][l].is_finite()
                & x[2][l].is_finite()
                & x[3][l].is_finite();
            let inside = finite
                & (e[0][l].abs() <= opts.tolerance[0])
                & (e[1][l].abs() <= opts.tolerance[1])
                & (e[2][l].abs() <= opts.tolerance[2])
                & (e[3][l].abs() <= opts.tolerance[3]);
            entered[l] = if !inside {
                f64::NAN
            } else if entered[l].is_nan() {
                t[l]
            } else {
                entered[l]
            };
            ends[l] = !finite | (inside & (cost[l] < settle)) | (k[l] == last);
        }
        for l in 0..LANES {
            if ends[l] && who[l] != IDLE {
                // Not finite: NaN (entered is NaN then); settled: the entry
                // time; at the end: the entry time or NaN.
                out[who[l]] = entered[l];
                who[l] = IDLE;
            }
        }
        // The sample grid exactly as the general loop steps it; ended and
        // idle lanes step with h = 0 (their state stays put until refilled).
        let mut h = [0.0; LANES];
        for l in 0..LANES {
            let hl = (k[l] + 1.0) * period - t[l];
            let hl = if opts.substeps == 1 {
                hl
            } else {
                hl / opts.substeps as f64
            };
            let run = who[l] != IDLE;
            h[l] = if run { hl } else { 0.0 };
            k[l] += if run { 1.0 } else { 0.0 };
        }
        // Ended lanes step with h = 0 (their state stays put until refilled).
        let hh = half(&h);
        for s in 0..opts.substeps {
            let mut k1 = if s == 0 {
                f0
            } else {
                rhs_guarded(c, &y, &scalar)
            };
            plus(&mut k1, &q);
            let mut k2 = rhs_guarded(c, &axpy_lanes(&y, &hh, &k1), &scalar);
            plus(&mut k2, &q);
            let mut k3 = rhs_guarded(c, &axpy_lanes(&y, &hh, &k2), &scalar);
            plus(&mut k3, &q);
            let mut k4 = rhs_guarded(c, &axpy_lanes(&y, &h, &k3), &scalar);
            plus(&mut k4, &q);
            y = rk4_combine_lanes(&y, &k1, &k2, &k3, &k4, &h);
        }
    }
    out
}

/// `0.5 h` per lane.
#[inline(always)]
fn half(h: &V) -> V {
    h.map(|h| 0.5 * h)
}

/// `y + a k` with a step per lane (`dpend_ensemble::lanes::axpy`'s
/// operations).
#[inline(always)]
fn axpy_lanes(y: &State, a: &V, k: &State) -> State {
    let mut out = *y;
    for j in 0..4 {
        for l in 0..LANES {
            out[j][l] = madd(a[l], k[j][l], out[j][l]);
        }
    }
    out
}

/// `dpend_ensemble::lanes::rk4_combine` with a step per lane.
#[inline(always)]
fn rk4_combine_lanes(y: &State, k1: &State, k2: &State, k3: &State, k4: &State, h: &V) -> State {
    let mut out = *y;
    for l in 0..LANES {
        let h6 = h[l] / 6.0;
        for j in 0..4 {
            out[j][l] =
                dpend_ode::rk4::increment(out[j][l], k1[j][l], k2[j][l], k3[j][l], k4[j][l], h6);
        }
    }
    out
}

/// The settle times of `lqr` on `p` from each of `starts` (joint states),
/// in parallel, eight at a time in SIMD lanes: [`settle_time`] per start
/// (bit for bit), in order.
///
/// # Errors
/// As [`roa_map`]'s checks of the options.
pub fn roa_of_starts(
    p: &Pendulum,
    lqr: &Lqr,
    starts: &[[f64; 4]],
    opts: &RoaOptions,
) -> Result<Vec<f64>, ControlError> {
    check_options(opts)?;
    if starts.len() > MAX_STARTS {
        return Err(ControlError::Invalid {
            field: "starts",
            value: starts.len().to_string(),
            allowed: format!("at most {MAX_STARTS}"),
        });
    }
    let ctl = LqrController::new(lqr);
    let c_box = box_cost(lqr, &opts.tolerance);
    // Blocks of starts for rayon's threads; within a block the lanes refill.
    let block = starts
        .len()
        .div_ceil(rayon::current_num_threads() * 16)
        .clamp(4 * LANES, 4096);
    let blocks: Vec<Vec<f64>> = if p.coupling() == 0.0 {
        let c = Coeffs::<false>::splat(p);
        starts
            .par_chunks(block)
            .map(|b| settle_block(p, &c, &ctl, b, opts, c_box))
            .collect()
    } else {
        let c = Coeffs::<true>::splat(p);
        starts
            .par_chunks(block)
            .map(|b| settle_block(p, &c, &ctl, b, opts, c_box))
            .collect()
    };
    Ok(blocks.concat())
}

/// The region-of-attraction map of `lqr` on `p` (the plant, which may differ
/// from the model the LQR was designed on) over the grid `x` × `y` (offsets
/// from the LQR's operating point; the other components at the target).
/// Row-major, `y.n` rows of `x.n` values: settle times (s) or NaN.
///
/// # Errors
/// [`ControlError::Invalid`] for bad axes or options.
pub fn roa_map(
    p: &Pendulum,
    lqr: &Lqr,
    x: RoaAxis,
    y: RoaAxis,
    opts: &RoaOptions,
) -> Result<Vec<f64>, ControlError> {
    let bad = |field: &'static str, value: String, allowed: &str| {
        Err(ControlError::Invalid {
            field,
            value,
            allowed: allowed.into(),
        })
    };
    for (name, a) in [("x", &x), ("y", &y)] {
        if a.component > 3 {
            return bad(name, a.component.to_string(), "component must be 0..=3");
        }
        if !(a.from.is_finite() && a.to.is_finite()) || a.n == 0 || a.n > 1 << 16 {
            return bad(
                name,
                format!("{}..{} ({} points)", a.from, a.to, a.n),
                "needs finite ends and 1..=65536 points",
            );
        }
    }
    if x.n * y.n > MAX_STARTS {
        return bad(
            "y",
            format!("{} × {} starts", x.n, y.n),
            "the grid may have at most 2048² = 4194304 starts",
        );
    }
    if x.component == y.component {
        return bad(
            "y",
            y.component.to_string(),
            "must be another component than x's",
        );
    }
    check_options(opts)?;
    let x0 = lqr.point.x;
    let mut starts = Vec::with_capacity(x.n * y.n);
    for j in 0..y.n {
        for i in 0..x.n {
            let mut s = x0;
            s[x.component] += x.value(i);
            s[y.component] += y.value(j);
            starts.push(s);
        }
    }
    roa_of_starts(p, lqr, &starts, opts)
}
