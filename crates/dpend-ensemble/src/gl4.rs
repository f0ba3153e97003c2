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

use crate::common::{
    coefficients, crossing, member_rhs, next_step, set_coefficients, Member, Quantity,
};
use crate::lanes::{rhs_guarded, Coeffs, State, LANES, V};
use dpend_ode::gauss::tableau::{lagrange, GL4};
use std::f64::consts::PI;

/// The most fixed-point iterations per step, as `dpend_ode::Gauss`'s default.
pub const MAX_ITERATIONS: u32 = dpend_ode::gauss::DEFAULT_MAX_ITERATIONS;
/// `dpend_ode::gauss`'s convergence threshold on `Δ_k`.
const CONVERGED: f64 = f64::EPSILON;
/// `dpend_ode::gauss`'s round-off floor, relative to the state's size.
const ROUND_OFF_FLOOR: f64 = 1000.0 * f64::EPSILON;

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
    pub fn new<F, const C: bool>(c: &Coeffs<C>, y: State, scalar: &F) -> Self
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
    pub fn step<F, const C: bool>(
        &mut self,
        c: &Coeffs<C>,
        t: f64,
        hs: f64,
        t_new: f64,
        live: &[bool; LANES],
        scalar: &F,
    ) where
        F: Fn(usize, &[f64; 4]) -> [f64; 4],
    {
        let mut it = self.begin(hs, live);
        while it.running() {
            it.iterate(self, c, hs, scalar);
        }
        self.finish(&it, t, t_new, live);
    }

    /// The start of a step: the starting approximation and the lanes that
    /// iterate.
    #[inline(always)]
    fn begin(&self, hs: f64, live: &[bool; LANES]) -> Iteration {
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
        Iteration {
            z,
            y_norm,
            active,
            failed: [0.0; LANES],
            iterations: [0.0; LANES],
            delta_old: [f64::INFINITY; LANES],
            k: 0,
        }
    }

    /// The end of a step: `y_{n+1} = y_n + Σ d_i Z_i` (compensated) in the
    /// live lanes that did not fail.
    #[inline(always)]
    fn finish(&mut self, it: &Iteration, t: f64, t_new: f64, live: &[bool; LANES]) {
        let z = &it.z;
        for l in 0..LANES {
            self.iterations[l] += it.iterations[l] as u64;
            self.failed[l] |= it.failed[l] != 0.0;
        }
        let y = &self.y;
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

/// The fixed-point iteration of one step of a [`Gl4Chunk`] in progress
/// (apart from the chunk, so that two chunks can iterate side by side: their
/// iterations are independent dependency chains the core overlaps).
struct Iteration {
    /// The stage increments.
    z: [State; 2],
    /// Per lane, the largest |y| component (for the round-off floor).
    y_norm: V,
    /// 1.0 for the lanes still iterating.
    active: V,
    /// 1.0 for the lanes that failed in this step.
    failed: V,
    /// Iterations of every lane in this step.
    iterations: V,
    /// The last iteration's relative change, per lane.
    delta_old: V,
    /// Iterations so far (of the chunk: the most of any lane).
    k: u32,
}

impl Iteration {
    /// True while any lane iterates.
    #[inline(always)]
    fn running(&self) -> bool {
        any(&self.active)
    }

    /// One fixed-point iteration `Z ← h A F(Z)` of the lanes still
    /// iterating, and their stopping test.
    #[inline(always)]
    fn iterate<F, const C: bool>(&mut self, ch: &Gl4Chunk, c: &Coeffs<C>, hs: f64, scalar: &F)
    where
        F: Fn(usize, &[f64; 4]) -> [f64; 4],
    {
        let (y, z) = (&ch.y, &mut self.z);
        self.k += 1;
        // The two stages' arguments and right-hand sides, written out
        // (a loop over the stages compiled to gathers and shuffles).
        let f = [
            rhs_guarded(c, &add(y, &z[0]), scalar),
            rhs_guarded(c, &add(y, &z[1]), scalar),
        ];
        let zn = [
            stage_increment(&GL4.a[0], &f, hs),
            stage_increment(&GL4.a[1], &f, hs),
        ];
        // Per lane, max |Z_new − Z| and max |Z_new| over the 8 components,
        // and `bad`: 0 where every new iterate is finite (x · 0 = ±0), NaN
        // else. Written out component by component: as a loop over the
        // components (the lanes' loop unrolled inside it) it was vectorised
        // across the components, with gathers. (The maxima and the sum of
        // zeros do not depend on the order.)
        let mut t = Track::default();
        t.add(&zn[0][0], &z[0][0]);
        t.add(&zn[0][1], &z[0][1]);
        t.add(&zn[0][2], &z[0][2]);
        t.add(&zn[0][3], &z[0][3]);
        t.add(&zn[1][0], &z[1][0]);
        t.add(&zn[1][1], &z[1][1]);
        t.add(&zn[1][2], &z[1][2]);
        t.add(&zn[1][3], &z[1][3]);
        let Track { diff, z_norm, bad } = t;
        // Frozen lanes keep their converged iterate (component by
        // component, for the same reason).
        let active = &mut self.active;
        let take = |z: &mut V, zn: &V| {
            for l in 0..LANES {
                z[l] = if active[l] != 0.0 { zn[l] } else { z[l] };
            }
        };
        take(&mut z[0][0], &zn[0][0]);
        take(&mut z[0][1], &zn[0][1]);
        take(&mut z[0][2], &zn[0][2]);
        take(&mut z[0][3], &zn[0][3]);
        take(&mut z[1][0], &zn[1][0]);
        take(&mut z[1][1], &zn[1][1]);
        take(&mut z[1][2], &zn[1][2]);
        take(&mut z[1][3], &zn[1][3]);
        // The stopping test of every lane.
        let last = if self.k >= MAX_ITERATIONS { 1.0 } else { 0.0 };
        for l in 0..LANES {
            let q = diff[l] / z_norm[l];
            let delta = if diff[l] == 0.0 { 0.0 } else { q };
            let at_floor = diff[l] <= ROUND_OFF_FLOOR * self.y_norm[l].max(z_norm[l]);
            // `&` and `|`, not `&&` and `||`: no branches in the loop.
            let done = (delta <= CONVERGED) | ((delta >= self.delta_old[l]) & at_floor);
            let act = active[l] != 0.0;
            self.iterations[l] += active[l];
            let fail = act & ((bad[l] != 0.0) | (!done & (last != 0.0)));
            self.failed[l] = if fail { 1.0 } else { self.failed[l] };
            self.delta_old[l] = if act & !done {
                delta
            } else {
                self.delta_old[l]
            };
            active[l] = if act & !done & !fail { 1.0 } else { 0.0 };
        }
    }
}

/// The convergence measures of one iteration, lane by lane.
#[derive(Default)]
struct Track {
    diff: V,
    z_norm: V,
    bad: V,
}

impl Track {
    /// Take one component's new and old iterate into account.
    #[inline(always)]
    fn add(&mut self, znew: &V, zold: &V) {
        for l in 0..LANES {
            self.bad[l] += znew[l] * 0.0;
            self.diff[l] = self.diff[l].max((znew[l] - zold[l]).abs());
            self.z_norm[l] = self.z_norm[l].max(znew[l].abs());
        }
    }
}

/// One step of two chunks side by side (see [`Iteration`]): the same
/// operations, lane for lane, as [`Gl4Chunk::step`] on each.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step_pair<F, G, const C: bool>(
    (a, b): (&mut Gl4Chunk, &mut Gl4Chunk),
    (ca, cb): (&Coeffs<C>, &Coeffs<C>),
    (la, lb): (&[bool; LANES], &[bool; LANES]),
    (sa, sb): (&F, &G),
    t: f64,
    hs: f64,
    t_new: f64,
) where
    F: Fn(usize, &[f64; 4]) -> [f64; 4],
    G: Fn(usize, &[f64; 4]) -> [f64; 4],
{
    let mut ia = a.begin(hs, la);
    let mut ib = b.begin(hs, lb);
    loop {
        let (ra, rb) = (ia.running(), ib.running());
        if !(ra | rb) {
            break;
        }
        if ra {
            ia.iterate(a, ca, hs, sa);
        }
        if rb {
            ib.iterate(b, cb, hs, sb);
        }
    }
    a.finish(&ia, t, t_new, la);
    b.finish(&ib, t, t_new, lb);
}

/// The lanes of a GL4 tile: chunks over `idx` (member indices), padded with
/// copies of the last one (not live).
struct Lanes<const C: bool> {
    c: Vec<Coeffs<C>>,
    who: Vec<[usize; LANES]>,
    live: Vec<[bool; LANES]>,
    base: Vec<Gl4Chunk>,
    twin: Vec<Gl4Chunk>,
}

/// Integrate one tile with GL4 lanes at step `dt`; `q.width()` values per member.
#[inline(always)]
pub(crate) fn tile<const C: bool>(
    q: &Quantity,
    members: &[Member],
    dt: f64,
    t_end: f64,
    out: &mut [f64],
) {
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
    let mut ls = Lanes::<C> {
        c: Vec::with_capacity(nch),
        who: Vec::with_capacity(nch),
        live: Vec::with_capacity(nch),
        base: Vec::with_capacity(nch),
        twin: Vec::new(),
    };
    for ch in 0..nch {
        let z = [0.0; LANES];
        let mut c = Coeffs::<C>::ZERO;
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
        let scalar = member_rhs(members, who);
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
        let scalar_of = |cx: usize| member_rhs(members, ls.who[cx]);
        if let Some(d0) = twin_d0 {
            // A chunk and its twin side by side.
            for ch in 0..nch {
                let live = ls.live[ch];
                if !live.iter().any(|&a| a) {
                    continue;
                }
                let scalar = scalar_of(ch);
                let (b, tw) = (&mut ls.base[ch], &mut ls.twin[ch]);
                let c = &ls.c[ch];
                let pair = (&scalar, &scalar);
                step_pair((b, tw), (c, c), (&live, &live), pair, t, hs, t_new);
                if (steps + 1) % every as u64 == 0 || last {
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
        } else {
            // Two chunks side by side (the last one alone when their number
            // is odd). A chunk with no live lane left takes no iteration and
            // keeps its state, so it may be paired like any other.
            let mut ch = 0;
            while ch < nch {
                let end = (ch + 2).min(nch);
                if !(ch..end).any(|cx| ls.live[cx].iter().any(|&a| a)) {
                    ch = end;
                    continue;
                }
                let mut old = [[[0.0; LANES]; 2]; 2];
                for (o, cx) in old.iter_mut().zip(ch..end) {
                    *o = [ls.base[cx].y[0], ls.base[cx].y[1]];
                }
                if end - ch == 2 {
                    let (la, lb) = (ls.live[ch], ls.live[ch + 1]);
                    let (head, tail) = ls.base.split_at_mut(ch + 1);
                    step_pair(
                        (&mut head[ch], &mut tail[0]),
                        (&ls.c[ch], &ls.c[ch + 1]),
                        (&la, &lb),
                        (&scalar_of(ch), &scalar_of(ch + 1)),
                        t,
                        hs,
                        t_new,
                    );
                } else {
                    let la = ls.live[ch];
                    ls.base[ch].step(&ls.c[ch], t, hs, t_new, &la, &scalar_of(ch));
                }
                if *q == Quantity::FlipTime {
                    for (cx, old) in (ch..end).zip(&old) {
                        let (y, who) = (&ls.base[cx].y, ls.who[cx]);
                        for l in 0..LANES {
                            if ls.live[cx][l] && (y[0][l].abs() > PI || y[1][l].abs() > PI) {
                                let a = [y[0][l], y[1][l]];
                                out[who[l]] = crossing(t, hs, [old[0][l], old[1][l]], a);
                                ls.live[cx][l] = false;
                            }
                        }
                    }
                }
                ch = end;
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
            Quantity::Poincare { .. } | Quantity::Indicator { .. } => {
                out[w * i..w * i + w].fill(f64::NAN)
            }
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
