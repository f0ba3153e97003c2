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
//! torque), bit for bit the scalar [`settle_time`]: one RK4 step per sample
//! by default.

use crate::closed_loop::{canonical, input_mask, joint_state, limited, rk4};
use crate::controller::LqrController;
use crate::lqr::{ControlError, Lqr};
use dpend_analysis::linearize::Input;
use dpend_ensemble::lanes::{axpy, rhs_guarded, rk4_combine, Coeffs, State, LANES};
use dpend_models::{GeneralizedForces, Pendulum};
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

/// Eight runs at once in the SIMD lanes of `dpend-ensemble` (its
/// right-hand side, bit for bit `Pendulum::rhs`, plus each lane's held
/// torque as generalised forces): bit for bit [`settle_time`] per lane.
fn settle_lanes<const COUPLED: bool>(
    p: &Pendulum,
    c: &Coeffs<COUPLED>,
    lqr: &LqrController,
    input: Input,
    starts: &[[f64; 4]],
    opts: &RoaOptions,
    c_box: f64,
) -> [f64; LANES] {
    let settle = opts.settle * c_box;
    let used = starts.len().min(LANES);
    let mut y: State = [[0.0; LANES]; 4];
    for l in 0..LANES {
        // Unused lanes repeat the first start (their results are dropped).
        let yl = canonical(p, &starts[l.min(used - 1)]);
        for j in 0..4 {
            y[j][l] = yl[j];
        }
    }
    let mask = input_mask(input);
    let period = 1.0 / opts.rate;
    let n = (opts.t_end * opts.rate).floor() as usize;
    let mut entered: [Option<f64>; LANES] = [None; LANES];
    let mut result = [f64::NAN; LANES];
    let mut done = [false; LANES];
    for l in used..LANES {
        done[l] = true;
    }
    let scalar = |_: usize, yl: &[f64; 4]| p.rhs(0.0, yl);
    let plus = |f: &mut State, q: &[[f64; LANES]; 2]| {
        for l in 0..LANES {
            f[2][l] += q[0][l];
            f[3][l] += q[1][l];
        }
    };
    for k in 0..=n {
        let t = k as f64 * period;
        let f0 = rhs_guarded(c, &y, &scalar);
        let mut q = [[0.0; LANES]; 2];
        for l in 0..LANES {
            if done[l] {
                continue;
            }
            let x = [y[0][l], y[1][l] - y[0][l], f0[0][l], f0[1][l] - f0[0][l]];
            if !x.iter().all(|v| v.is_finite()) {
                done[l] = true;
                continue;
            }
            let e = lqr.error(&x);
            let inside = e
                .iter()
                .zip(&opts.tolerance)
                .all(|(e, tol)| e.abs() <= *tol);
            match (inside, entered[l]) {
                (true, None) => entered[l] = Some(t),
                (false, Some(_)) => entered[l] = None,
                _ => {}
            }
            if inside && lqr.cost_of_error(&e) < settle {
                result[l] = entered[l].unwrap_or(t);
                done[l] = true;
                continue;
            }
            if k == n {
                result[l] = entered[l].unwrap_or(f64::NAN);
                done[l] = true;
                continue;
            }
            let tau = limited(lqr.torque_of_error(&e), mask, opts.torque_limit);
            q[0][l] = tau[0] - tau[1];
            q[1][l] = tau[1];
        }
        if done.iter().all(|d| *d) {
            break;
        }
        let h = ((k + 1) as f64 * period - t) / opts.substeps as f64;
        for s in 0..opts.substeps {
            let mut k1 = if s == 0 {
                f0
            } else {
                rhs_guarded(c, &y, &scalar)
            };
            plus(&mut k1, &q);
            let mut k2 = rhs_guarded(c, &axpy(&y, 0.5 * h, &k1), &scalar);
            plus(&mut k2, &q);
            let mut k3 = rhs_guarded(c, &axpy(&y, 0.5 * h, &k2), &scalar);
            plus(&mut k3, &q);
            let mut k4 = rhs_guarded(c, &axpy(&y, h, &k3), &scalar);
            plus(&mut k4, &q);
            y = rk4_combine(&y, &k1, &k2, &k3, &k4, h);
        }
    }
    result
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
    let input = lqr.point.input;
    let chunks: Vec<[f64; LANES]> = if p.coupling() == 0.0 {
        let c = Coeffs::<false>::splat(p);
        starts
            .par_chunks(LANES)
            .map(|ch| settle_lanes(p, &c, &ctl, input, ch, opts, c_box))
            .collect()
    } else {
        let c = Coeffs::<true>::splat(p);
        starts
            .par_chunks(LANES)
            .map(|ch| settle_lanes(p, &c, &ctl, input, ch, opts, c_box))
            .collect()
    };
    Ok(chunks
        .iter()
        .flatten()
        .copied()
        .take(starts.len())
        .collect())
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
