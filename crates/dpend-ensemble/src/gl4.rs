//! Gauss–Legendre GL4 (the 2-stage implicit symplectic method of
//! [`dpend_ode::Gauss`]) on [`LANES`] pendulums, fixed step.
//!
//! Every lane performs the operations of `dpend_ode::Gauss` with
//! `GaussOrder::Four` on `Pendulum`, in the same order: the starting
//! approximation from the previous step's collocation polynomial (on the
//! first step `Z_i = c_i h f(y0)`), the fixed-point iteration
//! `Z ← h A F(Z)` with its stopping test (`Δ_k ≤ ε`, or `Δ_k ≥ Δ_{k−1}` at the
//! round-off floor), at most [`MAX_ITERATIONS`] iterations, and the
//! compensated update `y + Σ d_i Z_i`.
//!
//! *Per-lane stopping.* The lanes of a chunk need different numbers of
//! iterations. The chunk iterates while any lane is still iterating, and a
//! lane that has met its stopping test is *frozen*: its new iterate is
//! computed with the others (the vector work is the same) but discarded by a
//! per-lane select, so its `Z` (and its iteration count) is exactly what the
//! single-trajectory solver stops with. Each lane therefore matches
//! `dpend_ode::Gauss` bit for bit (tested in `tests/solvers.rs`), at the cost
//! of the slowest lane's iteration count for the whole chunk.
//!
//! A lane whose iteration does not converge or turns non-finite (where the
//! single solver returns an error) is marked failed: its state becomes NaN
//! and it takes no further part.

use crate::engine::{coefficients, crossing, next_step, set_coefficients, Member, Quantity};
use crate::lanes::{self, Coeffs, State, LANES, TRIG_LIMIT, V};
use dpend_ode::gauss::tableau::{lagrange, GL4};
use dpend_ode::System;
use std::f64::consts::PI;

/// The most fixed-point iterations per step, as `dpend_ode::Gauss`'s default.
pub const MAX_ITERATIONS: u32 = dpend_ode::gauss::DEFAULT_MAX_ITERATIONS;
/// `dpend_ode::gauss`'s convergence threshold on `Δ_k`.
const CONVERGED: f64 = f64::EPSILON;
/// `dpend_ode::gauss`'s round-off floor, relative to the state's size.
const ROUND_OFF_FLOOR: f64 = 1000.0 * f64::EPSILON;

/// The right-hand side of every lane, with `scalar(lane, y)` (the model's own
/// `Pendulum::rhs`) for any lane whose angles are beyond the lane
/// `sin_cos`'s range. Bit for bit `Pendulum::rhs` in every lane.
#[inline(always)]
pub fn rhs_guarded<F>(c: &Coeffs, y: &State, scalar: &F) -> State
where
    F: Fn(usize, &[f64; 4]) -> [f64; 4],
{
    let mut f = lanes::rhs(c, y);
    if !lanes::angles_within(y, TRIG_LIMIT) {
        for l in 0..LANES {
            if y[0][l].abs() > TRIG_LIMIT || y[1][l].abs() > TRIG_LIMIT {
                let yl = [y[0][l], y[1][l], y[2][l], y[3][l]];
                let fl = scalar(l, &yl);
                for j in 0..4 {
                    f[j][l] = fl[j];
                }
            }
        }
    }
    f
}

/// True when any lane's mask is set (not 0.0).
#[inline(always)]
fn any(m: &V) -> bool {
    // Lane-wise compares and one mask test (a max-fold compiles to a chain
    // of scalar NaN-aware maxima).
    let mut set = [false; LANES];
    for l in 0..LANES {
        set[l] = m[l] != 0.0;
    }
    set.iter().fold(false, |a, &b| a | b)
}

/// `y + z`, lane by lane.
#[inline(always)]
fn add(y: &State, z: &State) -> State {
    let mut out = *y;
    for n in 0..4 {
        for l in 0..LANES {
            out[n][l] += z[n][l];
        }
    }
    out
}

/// A stage's new increment `hs Σ_j a_j f_j`, summed as `dpend_ode::Gauss`
/// does (from 0, in stage order).
#[inline(always)]
fn stage_increment(a: &[f64; 2], f: &[State; 2], hs: f64) -> State {
    let mut out = [[0.0; LANES]; 4];
    for n in 0..4 {
        for l in 0..LANES {
            let mut acc = 0.0;
            acc += a[0] * f[0][n][l];
            acc += a[1] * f[1][n][l];
            out[n][l] = hs * acc;
        }
    }
    out
}

/// The GL4 state of one chunk of lanes (all on the same time grid).
#[derive(Debug, Clone, Copy)]
pub struct Gl4Chunk {
    /// The state.
    pub y: State,
    /// Kahan compensation of the update.
    pub comp: State,
    /// The last step's stage increments (the collocation polynomial).
    pub z: [State; 2],
    /// `f(y0)`, for the first step's predictor.
    pub f0: State,
    /// The signed length of the last step (0 before the first).
    pub h_last: f64,
    /// Lanes that failed (no convergence or a non-finite state).
    pub failed: [bool; LANES],
    /// Fixed-point iterations of every lane so far.
    pub iterations: [u64; LANES],
}

impl Gl4Chunk {
    /// A chunk starting from `y` (with coefficients `c`).
    #[inline(always)]
    pub fn new<F>(c: &Coeffs, y: State, scalar: &F) -> Self
    where
        F: Fn(usize, &[f64; 4]) -> [f64; 4],
    {
        let zero = [[0.0; LANES]; 4];
        let f0 = rhs_guarded(c, &y, scalar);
        let mut failed = [false; LANES];
        for l in 0..LANES {
            for j in 0..4 {
                failed[l] |= !(y[j][l].is_finite() && f0[j][l].is_finite());
            }
        }
        let mut ch = Self {
            y,
            comp: zero,
            z: [zero; 2],
            f0,
            h_last: 0.0,
            failed,
            iterations: [0; LANES],
        };
        ch.poison();
        ch
    }

    /// Failed lanes become NaN.
    #[inline(always)]
    fn poison(&mut self) {
        for j in 0..4 {
            for l in 0..LANES {
                if self.failed[l] {
                    self.y[j][l] = f64::NAN;
                }
            }
        }
    }

    /// One step of signed size `hs` from time `t` to `t_new` (`t_new − t`
    /// is the step actually taken, as the single solver records it) for the
    /// lanes in `live` (others are left as they are).
    #[inline(always)]
    pub fn step<F>(
        &mut self,
        c: &Coeffs,
        t: f64,
        hs: f64,
        t_new: f64,
        live: &[bool; LANES],
        scalar: &F,
    ) where
        F: Fn(usize, &[f64; 4]) -> [f64; 4],
    {
        let y = &self.y;
        // Starting approximation: the previous collocation polynomial at the
        // new nodes, Z_i = u(t + c_i hs) − u(t); on the first step c_i hs f0.
        let mut z = [[[0.0; LANES]; 4]; 2];
        if self.h_last != 0.0 {
            let r = hs / self.h_last;
            for (i, zi) in z.iter_mut().enumerate() {
                let lg = lagrange(&GL4.c, 1.0 + GL4.c[i] * r);
                for (j, lj) in lg.iter().enumerate() {
                    let w = lj - GL4.d[j];
                    for n in 0..4 {
                        for l in 0..LANES {
                            zi[n][l] += w * self.z[j][n][l];
                        }
                    }
                }
            }
        } else {
            for (i, zi) in z.iter_mut().enumerate() {
                let ch = GL4.c[i] * hs;
                for n in 0..4 {
                    for l in 0..LANES {
                        zi[n][l] = ch * self.f0[n][l];
                    }
                }
            }
        }
        let mut y_norm: V = [0.0; LANES];
        for n in 0..4 {
            for l in 0..LANES {
                y_norm[l] = y_norm[l].max(y[n][l].abs());
            }
        }
        // The bookkeeping is in f64 masks (1.0 true, 0.0 false) and selects
        // only, so that it compiles to vector compares and blends (bool
        // arrays here had it scalarised, divisions included).
        let mut active: V = [0.0; LANES];
        for l in 0..LANES {
            active[l] = if live[l] & !self.failed[l] { 1.0 } else { 0.0 };
        }
        let mut failed: V = [0.0; LANES];
        let mut iterations: V = [0.0; LANES];
        let mut delta_old: V = [f64::INFINITY; LANES];
        let mut k = 0u32;
        while any(&active) {
            k += 1;
            let f = [
                rhs_guarded(c, &add(y, &z[0]), scalar),
                rhs_guarded(c, &add(y, &z[1]), scalar),
            ];
            let zn = [
                stage_increment(&GL4.a[0], &f, hs),
                stage_increment(&GL4.a[1], &f, hs),
            ];
            let mut diff: V = [0.0; LANES];
            let mut z_norm: V = [0.0; LANES];
            // 0 where every new iterate is finite (x · 0 = ±0), NaN else: f64
            // operations only, like the selects on `active`, so that the
            // bookkeeping vectorises at full width.
            let mut bad: V = [0.0; LANES];
            for i in 0..2 {
                for n in 0..4 {
                    for l in 0..LANES {
                        let znew = zn[i][n][l];
                        bad[l] += znew * 0.0;
                        diff[l] = diff[l].max((znew - z[i][n][l]).abs());
                        z_norm[l] = z_norm[l].max(znew.abs());
                    }
                }
            }
            // Frozen lanes keep their converged iterate.
            for i in 0..2 {
                for n in 0..4 {
                    for l in 0..LANES {
                        z[i][n][l] = if active[l] != 0.0 {
                            zn[i][n][l]
                        } else {
                            z[i][n][l]
                        };
                    }
                }
            }
            // The stopping test of every lane.
            let last = if k >= MAX_ITERATIONS { 1.0 } else { 0.0 };
            for l in 0..LANES {
                let q = diff[l] / z_norm[l];
                let delta = if diff[l] == 0.0 { 0.0 } else { q };
                let at_floor = diff[l] <= ROUND_OFF_FLOOR * y_norm[l].max(z_norm[l]);
                // `&` and `|`, not `&&` and `||`: no branches in the loop.
                let done = (delta <= CONVERGED) | ((delta >= delta_old[l]) & at_floor);
                let act = active[l] != 0.0;
                iterations[l] += active[l];
                let fail = act & ((bad[l] != 0.0) | (!done & (last != 0.0)));
                failed[l] = if fail { 1.0 } else { failed[l] };
                delta_old[l] = if act & !done { delta } else { delta_old[l] };
                active[l] = if act & !done & !fail { 1.0 } else { 0.0 };
            }
        }
        for l in 0..LANES {
            self.iterations[l] += iterations[l] as u64;
            self.failed[l] |= failed[l] != 0.0;
        }
        // y_{n+1} = y_n + Σ d_i Z_i with compensated summation.
        let mut y_new = *y;
        let mut comp = self.comp;
        for n in 0..4 {
            for l in 0..LANES {
                let mut inc = 0.0;
                inc += GL4.d[0] * z[0][n][l];
                inc += GL4.d[1] * z[1][n][l];
                let a = inc + self.comp[n][l];
                let yn = y[n][l] + a;
                let take = live[l] && !self.failed[l];
                y_new[n][l] = if take { yn } else { y[n][l] };
                comp[n][l] = if take { (y[n][l] - yn) + a } else { comp[n][l] };
            }
        }
        for l in 0..LANES {
            for n in 0..4 {
                self.failed[l] |= live[l] && !y_new[n][l].is_finite();
            }
        }
        for i in 0..2 {
            for n in 0..4 {
                for l in 0..LANES {
                    self.z[i][n][l] = if live[l] { z[i][n][l] } else { self.z[i][n][l] };
                }
            }
        }
        self.h_last = t_new - t;
        self.y = y_new;
        self.comp = comp;
        self.poison();
    }
}

/// The lanes of a GL4 tile: chunks over `idx` (member indices), padded with
/// copies of the last one (not live).
struct Lanes {
    c: Vec<Coeffs>,
    who: Vec<[usize; LANES]>,
    live: Vec<[bool; LANES]>,
    base: Vec<Gl4Chunk>,
    twin: Vec<Gl4Chunk>,
}

/// Integrate one tile with GL4 lanes at step `dt`; `q.width()` values per member.
#[inline(always)]
pub(crate) fn tile(q: &Quantity, members: &[Member], dt: f64, t_end: f64, out: &mut [f64]) {
    let idx: Vec<usize> = (0..members.len())
        .filter(|&i| {
            let y = members[i].y0;
            if *q == Quantity::FlipTime && (y[0].abs() > PI || y[1].abs() > PI) {
                out[i] = 0.0;
                false
            } else {
                true
            }
        })
        .collect();
    if idx.is_empty() {
        return;
    }
    let nch = idx.len().div_ceil(LANES);
    let (twin_d0, every) = match *q {
        Quantity::Ftle { d0, renorm_steps } => (Some(d0), renorm_steps.max(1)),
        _ => (None, 1),
    };
    let mut ls = Lanes {
        c: Vec::with_capacity(nch),
        who: Vec::with_capacity(nch),
        live: Vec::with_capacity(nch),
        base: Vec::with_capacity(nch),
        twin: Vec::new(),
    };
    for ch in 0..nch {
        let z = [0.0; LANES];
        let mut c = Coeffs {
            j1: z,
            j2: z,
            k: z,
            g1: z,
            g2: z,
            det0: z,
        };
        let mut who = [0; LANES];
        let mut live = [false; LANES];
        let mut y = [z; 4];
        let mut ty = [z; 4];
        for l in 0..LANES {
            let slot = ch * LANES + l;
            live[l] = slot < idx.len();
            let i = idx[slot.min(idx.len() - 1)];
            who[l] = i;
            set_coefficients(&mut c, l, &coefficients(&members[i].pendulum));
            let y0 = members[i].y0;
            let e = 0.5 * twin_d0.unwrap_or(0.0);
            for j in 0..4 {
                y[j][l] = y0[j];
                ty[j][l] = y0[j] + e;
            }
        }
        let scalar = |l: usize, y: &[f64; 4]| members[who[l]].pendulum.rhs(0.0, y);
        ls.base.push(Gl4Chunk::new(&c, y, &scalar));
        if twin_d0.is_some() {
            ls.twin.push(Gl4Chunk::new(&c, ty, &scalar));
        }
        ls.c.push(c);
        ls.who.push(who);
        ls.live.push(live);
    }
    let mut acc = vec![[0.0f64; LANES]; nch];
    let mut t = 0.0;
    let mut steps = 0u64;
    while t != t_end {
        let (hs, t_new, last) = next_step(t, dt, t_end);
        for ch in 0..nch {
            let live = ls.live[ch];
            if !live.iter().any(|&a| a) {
                continue;
            }
            let who = ls.who[ch];
            let scalar = |l: usize, y: &[f64; 4]| members[who[l]].pendulum.rhs(0.0, y);
            let old = [ls.base[ch].y[0], ls.base[ch].y[1]];
            ls.base[ch].step(&ls.c[ch], t, hs, t_new, &live, &scalar);
            if *q == Quantity::FlipTime {
                let y = &ls.base[ch].y;
                for l in 0..LANES {
                    if live[l] && (y[0][l].abs() > PI || y[1][l].abs() > PI) {
                        let a = [y[0][l], y[1][l]];
                        out[who[l]] = crossing(t, hs, [old[0][l], old[1][l]], a);
                        ls.live[ch][l] = false;
                    }
                }
            }
            if let Some(d0) = twin_d0 {
                let tw = &mut ls.twin[ch];
                tw.step(&ls.c[ch], t, hs, t_new, &live, &scalar);
                if (steps + 1) % every as u64 == 0 || last {
                    let b = &ls.base[ch];
                    for l in 0..LANES {
                        let mut d2 = 0.0;
                        for j in 0..4 {
                            let dj = tw.y[j][l] - b.y[j][l];
                            d2 += dj * dj;
                        }
                        let d = d2.sqrt();
                        acc[ch][l] += (d / d0).ln();
                        let r = d0 / d;
                        for j in 0..4 {
                            tw.y[j][l] = b.y[j][l] + (tw.y[j][l] - b.y[j][l]) * r;
                            tw.comp[j][l] = 0.0;
                        }
                    }
                }
            }
        }
        steps += 1;
        t = t_new;
    }
    for (slot, &i) in idx.iter().enumerate() {
        let (ch, l) = (slot / LANES, slot % LANES);
        let b = &ls.base[ch];
        let w = q.width();
        if b.failed[l] || twin_d0.is_some() && ls.twin[ch].failed[l] {
            out[w * i..w * i + w].fill(f64::NAN);
            continue;
        }
        let y: [f64; 4] = std::array::from_fn(|j| b.y[j][l]);
        let m = &members[i];
        match *q {
            Quantity::FlipTime => {
                if ls.live[ch][l] {
                    out[i] = t_end;
                }
            }
            Quantity::Ftle { .. } => out[i] = acc[ch][l] / t_end,
            // Not reached: `engine::tile_body` keeps this kind on the RK4 lanes.
            Quantity::Poincare { .. } => out[w * i..w * i + w].fill(f64::NAN),
            Quantity::EnergyError => {
                let h0 = m.pendulum.energy(&m.y0).total;
                let h = m.pendulum.energy(&y).total;
                out[i] = (h - h0).abs() / m.pendulum.energy_scale(h0);
            }
            Quantity::FinalState => out[4 * i..4 * i + 4].copy_from_slice(&y),
            Quantity::Work => {
                out[3 * i] = steps as f64;
                out[3 * i + 1] = 0.0;
                out[3 * i + 2] = (1 + 2 * b.iterations[l]) as f64;
            }
        }
    }
}
