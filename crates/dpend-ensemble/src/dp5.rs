//! Adaptive Dormand–Prince 5(4) on [`LANES`] pendulums, a step size per lane.
//!
//! Every lane is an independent [`dpend_ode::Dopri5`] run on `Pendulum` from
//! t = 0 to `t_end` with scalar tolerances: its own time, step size, PI
//! controller ([`dpend_ode::PiController`], DOPRI5's constants, one per
//! lane) and counters. A chunk makes one *attempt* for all its lanes at
//! once, each with its own step; the stages are the vectorised lane loops
//! (the operations of `Dopri5::step`, per-lane step sizes), and then every
//! lane accepts or rejects on its own error norm. The initial step is the
//! single solver's (Hairer's `HINIT`, read from a `Dopri5` set up for that
//! start), the attempts are clipped to land exactly on `t_end` as `Dopri5`
//! does (within 1 % of the end, the step is stretched to reach it), so each
//! lane's state at `t_end` is bit for bit `Dopri5`'s (tested).
//!
//! A lane that finishes (reaches `t_end`, flips, or fails where `Dopri5`
//! would return an error) is written out and *refilled* with the next
//! pendulum of the tile, so the vectors stay full while lanes need very
//! different numbers of steps; the tile ends when its queue is empty and
//! every lane is done. Which lane a pendulum lands in never changes its
//! bits.

use crate::common::{coefficients, member_rhs, set_coefficients, Member, Quantity};
use crate::lanes::{rhs_guarded, Coeffs, State, LANES, V};
use dpend_models::Pendulum;
use dpend_ode::arith::madd;
use dpend_ode::dopri5::tableau::*;
use dpend_ode::setup::{attempt_size, check_attempt};
use dpend_ode::{Dopri5, Dopri5Options, PiController, PiLanes, Stepper, System};
use std::f64::consts::PI;

/// Chunks of lanes that one tile keeps in flight.
const CHUNKS: usize = 4;
/// `Dopri5Options::default().max_steps`.
const MAX_STEPS: u64 = 100_000_000;

/// `y + h Σ c_j k_j` lane by lane with a step per lane: the operations of
/// `dpend_ode`'s `axpy_n` (older stages first, the newest last).
#[inline(always)]
fn axpy_v<const M: usize>(y: &State, h: &V, coef: [f64; M], k: [&State; M]) -> State {
    // Loops over whole lane vectors, one term at a time (each lane's
    // operations and their order are those of `axpy_n`).
    let mut out = *y;
    for n in 0..4 {
        if M > 1 {
            let mut acc: V = [-0.0; LANES];
            for j in 0..M - 1 {
                for l in 0..LANES {
                    acc[l] = madd(coef[j], k[j][n][l], acc[l]);
                }
            }
            for l in 0..LANES {
                out[n][l] = madd(h[l], acc[l], out[n][l]);
            }
        }
        for l in 0..LANES {
            out[n][l] = madd(h[l] * coef[M - 1], k[M - 1][n][l], out[n][l]);
        }
    }
    out
}

/// The stages of one attempt from `y` with first stage `k1` and steps `hs`
/// (the FTLE twin's): `([k1, ..., k7], y_new)`, through the same row loop
/// as [`stages_major`].
#[inline(always)]
fn stages<F, const C: bool>(
    c: &Coeffs<C>,
    y: &State,
    k1: &State,
    hs: &V,
    scalar: &F,
) -> ([State; 7], State)
where
    F: Fn(usize, &[f64; 4]) -> [f64; 4],
{
    let mut k = [*k1; 7];
    let mut y_new = *y;
    for (s, row) in ROWS.iter().enumerate() {
        let ys = axpy_row(y, hs, row, &k);
        k[s + 1] = rhs_guarded(c, &ys, scalar);
        y_new = ys;
    }
    (k, y_new)
}

/// `Pendulum::rhs` in every lane of `ch` ([`rhs_guarded`] with the lanes'
/// own models as the scalar fallback).
#[inline(always)]
fn rhs_of<const C: bool>(members: &[Member], ch: &Chunk<C>, y: &State) -> State {
    rhs_guarded(&ch.c, y, &member_rhs(members, ch.who))
}

/// The stages of one attempt of every chunk `c` with `run[c]`, with steps
/// `hs[c]`, into `st[c]`: the operations of [`stages`], *stage-major* (k2 of
/// every chunk, then k3, ...), so that the right-hand sides of different
/// chunks, independent of one another, overlap in the out-of-order core
/// (one chunk's attempt is a dependency chain of six right-hand sides).
#[inline(always)]
fn stages_major<const C: bool>(
    members: &[Member],
    chunks: &[Chunk<C>],
    run: &[bool],
    hs: &[V],
    st: &mut [Stages],
) {
    let n = chunks.len();
    for c in 0..n {
        if run[c] {
            st[c].k[0] = chunks[c].f;
            st[c].y_old = chunks[c].y;
        }
    }
    // Stages 2 to 7 through one loop over the rows of the tableau, so that
    // the loop body (one inlined right-hand side) stays small enough for
    // the core's decoded-instruction cache.
    for (s, row) in ROWS.iter().enumerate() {
        for c in 0..n {
            if run[c] {
                let ch = &chunks[c];
                let ys = axpy_row(&ch.y, &hs[c], row, &st[c].k);
                if s == ROWS.len() - 1 {
                    st[c].y_new = ys;
                }
                st[c].k[s + 1] = rhs_of(members, ch, &ys);
            }
        }
    }
}

/// The stage combinations of stages 2 to 7 (the last is `y_new`), as
/// `(coefficient, stage index)` terms in `Dopri5::step`'s order.
const ROWS: [&[(f64, usize)]; 6] = [
    &[(A21, 0)],
    &[(A31, 0), (A32, 1)],
    &[(A41, 0), (A42, 1), (A43, 2)],
    &[(A51, 0), (A52, 1), (A53, 2), (A54, 3)],
    &[(A61, 0), (A62, 1), (A63, 2), (A64, 3), (A65, 4)],
    &[(A71, 0), (A73, 2), (A74, 3), (A75, 4), (A76, 5)],
];

/// [`axpy_v`] with the terms `row` of the stages `k` (one term: the
/// second stage's `y + h (a21 k1)` of `Dopri5::step`): the same operations
/// in the same order.
#[inline(always)]
fn axpy_row(y: &State, h: &V, row: &[(f64, usize)], k: &[State; 7]) -> State {
    let m = row.len();
    let mut out = *y;
    if m == 1 {
        let (c1, j1) = row[0];
        for n in 0..4 {
            for l in 0..LANES {
                out[n][l] = madd(h[l], c1 * k[j1][n][l], out[n][l]);
            }
        }
        return out;
    }
    for n in 0..4 {
        let mut acc: V = [-0.0; LANES];
        for &(cj, j) in &row[..m - 1] {
            for l in 0..LANES {
                acc[l] = madd(cj, k[j][n][l], acc[l]);
            }
        }
        for l in 0..LANES {
            out[n][l] = madd(h[l], acc[l], out[n][l]);
        }
        let (cl, jl) = row[m - 1];
        for l in 0..LANES {
            out[n][l] = madd(h[l] * cl, k[jl][n][l], out[n][l]);
        }
    }
    out
}

/// One chunk of lanes: each lane an independent `Dopri5` run (and, for
/// FTLE, its twin, stepped with the lane's steps).
#[derive(Debug, Clone)]
struct Chunk<const C: bool> {
    c: Coeffs<C>,
    t: V,
    h: V,
    y: State,
    f: State,
    /// The lanes' PI controllers (DOPRI5's constants).
    ctrl: PiLanes<LANES>,
    live: [bool; LANES],
    who: [usize; LANES],
    accepted: [u64; LANES],
    rejected: [u64; LANES],
    /// Evaluations of the set-up (`f(y0)` and the initial-step guess).
    evals0: [u64; LANES],
    /// The twin trajectory (FTLE): state, first stage, Σ ln(d/d0), accepted
    /// steps since the last renormalisation.
    ty: State,
    tf: State,
    acc: V,
    since: [usize; LANES],
}

/// What an attempt did, lane by lane (its stages, for the dense output, are
/// in its [`Stages`]).
struct Outcome {
    accepted: [bool; LANES],
    finished: [bool; LANES],
    failed: [bool; LANES],
    hs: V,
    t_old: V,
}

/// The per-lane sizes of an attempt ([`Chunk::prepare`]).
#[derive(Clone, Copy)]
struct Prepared {
    hs: V,
    last: [bool; LANES],
    failed: [bool; LANES],
}

/// The stages `k1 … k7` of one chunk's attempt, its old and new states.
#[derive(Clone, Copy)]
struct Stages {
    k: [State; 7],
    y_old: State,
    y_new: State,
}

/// The settings every lane shares.
struct Setup<'a> {
    members: &'a [Member],
    t_end: f64,
    rtol: f64,
    atol: f64,
    opts: Option<Dopri5Options<4>>,
    q: Quantity,
}

impl<const C: bool> Chunk<C> {
    fn empty() -> Self {
        let z = [0.0; LANES];
        let s = [z; 4];
        Self {
            c: Coeffs::ZERO,
            t: z,
            h: z,
            y: s,
            f: s,
            ctrl: PiLanes::new(PiController::new(ERROR_ORDER + 1)),
            live: [false; LANES],
            who: [0; LANES],
            accepted: [0; LANES],
            rejected: [0; LANES],
            evals0: [0; LANES],
            ty: s,
            tf: s,
            acc: z,
            since: [0; LANES],
        }
    }

    /// Start lane `l` on member `m`; false when `Dopri5` rejects the start.
    fn load(&mut self, l: usize, m: usize, s: &Setup) -> bool {
        let Member { pendulum: p, y0 } = s.members[m];
        let Some(opts) = s.opts else { return false };
        let Ok(d) = Dopri5::new(p, 0.0, y0, s.t_end, opts) else {
            return false;
        };
        set_coefficients(&mut self.c, l, &coefficients(&p));
        let f = *d.derivative();
        for j in 0..4 {
            self.y[j][l] = y0[j];
            self.f[j][l] = f[j];
        }
        self.t[l] = 0.0;
        self.h[l] = d.next_step_size();
        self.ctrl.set_lane(l, &PiController::new(ERROR_ORDER + 1));
        self.live[l] = true;
        self.who[l] = m;
        self.accepted[l] = 0;
        self.rejected[l] = 0;
        self.evals0[l] = d.stats().n_eval;
        if let Quantity::Ftle { d0, .. } = s.q {
            let e = 0.5 * d0;
            let ty = [y0[0] + e, y0[1] + e, y0[2] + e, y0[3] + e];
            let tf = p.rhs(0.0, &ty);
            for j in 0..4 {
                self.ty[j][l] = ty[j];
                self.tf[j][l] = tf[j];
            }
            self.acc[l] = 0.0;
            self.since[l] = 0;
        }
        true
    }

    /// Dopri5's clipping and checks of the next attempt of every live lane:
    /// the attempt sizes (0 where not live), whether each ends the
    /// integration, and the lanes that fail here (made not live).
    #[inline(always)]
    fn prepare(&mut self, s: &Setup) -> Prepared {
        let (t_end, h_max) = (s.t_end, s.t_end);
        let mut hs: V = [0.0; LANES];
        let mut last = [false; LANES];
        let mut failed = [false; LANES];
        for l in 0..LANES {
            if !self.live[l] {
                continue;
            }
            // Dopri5's own clipping and checks of an attempt.
            let t = self.t[l];
            let (h, end) = attempt_size(t, t_end, 1.0, self.h[l], h_max, false);
            let attempts = self.accepted[l] + self.rejected[l];
            if check_attempt(t, h, attempts, MAX_STEPS, false).is_err() {
                failed[l] = true;
                self.live[l] = false;
                continue;
            }
            hs[l] = h;
            last[l] = end;
        }
        Prepared { hs, last, failed }
    }

    /// The end of an attempt whose stages are `st` (from
    /// [`stages_major`]): the error norm, every live lane's decision, and
    /// the accepted lanes' new state (and twin's, when `TWIN`).
    #[inline(always)]
    fn conclude<const TWIN: bool>(&mut self, s: &Setup, p: Prepared, st: &Stages) -> Outcome {
        let scalar = member_rhs(s.members, self.who);
        let t_end = s.t_end;
        let Prepared { hs, last, failed } = p;
        let y = self.y;
        let y_new = st.y_new;
        let [k1, _, k3, k4, k5, k6, k7] = &st.k;
        let err_old = axpy_v(
            &[[-0.0; LANES]; 4],
            &hs,
            [E1, E3, E4, E5, E6],
            [k1, k3, k4, k5, k6],
        );
        // Dopri5's error_norm_sq_fsal: the scaled errors, summed pairwise;
        // NaN where y_new or k7 is not finite (as Dopri5's rejection of a
        // non-finite attempt). Only f64 operations, so that it vectorises:
        // `bad` is 0 where every component is finite (x · 0 = ±0), NaN else.
        let mut sq = [[0.0; LANES]; 4];
        let mut bad: V = [0.0; LANES];
        for n in 0..4 {
            for l in 0..LANES {
                let inv = 1.0 / (s.atol + s.rtol * y[n][l].abs().max(y_new[n][l].abs()));
                let e = madd((hs[l] * E7) * inv, k7[n][l], err_old[n][l] * inv);
                sq[n][l] = e * e;
                bad[l] += y_new[n][l] * 0.0 + k7[n][l] * 0.0;
            }
        }
        let mut err2: V = [0.0; LANES];
        for l in 0..LANES {
            let e2 = ((sq[0][l] + sq[1][l]) + (sq[2][l] + sq[3][l])) * (1.0 / 4.0);
            err2[l] = if bad[l] == 0.0 { e2 } else { f64::NAN };
        }
        let twin = if TWIN {
            Some(stages(&self.c, &self.ty, &self.tf, &hs, &scalar))
        } else {
            None
        };
        let t_old = self.t;
        // Every live lane's PiController::decide_squared, vectorised.
        let live = self.live;
        let (acc, h_new) = self.ctrl.decide_squared(&err2, &hs, &live);
        let mut accepted = [false; LANES];
        for l in 0..LANES {
            let a = live[l] && acc[l];
            let r = live[l] && !acc[l];
            accepted[l] = a;
            let t_next = if last[l] { t_end } else { self.t[l] + hs[l] };
            self.t[l] = if a { t_next } else { self.t[l] };
            self.h[l] = if live[l] { h_new[l] } else { self.h[l] };
            self.accepted[l] += u64::from(a);
            self.rejected[l] += u64::from(r);
        }
        for n in 0..4 {
            for l in 0..LANES {
                self.y[n][l] = if accepted[l] { y_new[n][l] } else { y[n][l] };
                self.f[n][l] = if accepted[l] { k7[n][l] } else { self.f[n][l] };
            }
        }
        if let Some((tk, ty_new)) = twin {
            for n in 0..4 {
                for l in 0..LANES {
                    self.ty[n][l] = if accepted[l] {
                        ty_new[n][l]
                    } else {
                        self.ty[n][l]
                    };
                    self.tf[n][l] = if accepted[l] {
                        tk[6][n][l]
                    } else {
                        self.tf[n][l]
                    };
                }
            }
        }
        let mut finished = [false; LANES];
        for l in 0..LANES {
            finished[l] = accepted[l] && last[l];
        }
        Outcome {
            accepted,
            finished,
            failed,
            hs,
            t_old,
        }
    }

    /// Renormalise lane `l`'s twin back to `d0` (Benettin), adding ln(d/d0).
    fn renormalise(&mut self, l: usize, d0: f64, p: &Pendulum) {
        let mut d2 = 0.0;
        for j in 0..4 {
            let dj = self.ty[j][l] - self.y[j][l];
            d2 += dj * dj;
        }
        let d = d2.sqrt();
        self.acc[l] += (d / d0).ln();
        let r = d0 / d;
        let mut ty = [0.0; 4];
        for (j, v) in ty.iter_mut().enumerate() {
            *v = self.y[j][l] + (self.ty[j][l] - self.y[j][l]) * r;
        }
        let tf = p.rhs(0.0, &ty);
        for j in 0..4 {
            self.ty[j][l] = ty[j];
            self.tf[j][l] = tf[j];
        }
        self.since[l] = 0;
    }
}

/// Where |θ| first passes π within an accepted step of lane `l`: Brent on
/// `Dopri5`'s continuous extension (the dense output of the step, order 4)
/// for each angle that ended beyond π, the earlier one.
fn dense_crossing(o: &Outcome, st: &Stages, y_new: &State, l: usize) -> f64 {
    let hs = o.hs[l];
    let [k1, _, k3, k4, k5, k6, k7] = &st.k;
    let mut best = f64::INFINITY;
    for j in 0..2 {
        if y_new[j][l].abs() <= PI {
            continue;
        }
        // Dopri5's CONTD5 coefficients for this component.
        let y = st.y_old[j][l];
        let ydiff = y_new[j][l] - y;
        let bspl = hs * k1[j][l] - ydiff;
        let r3 = ydiff - hs * k7[j][l] - bspl;
        let r4 = hs
            * (D1 * k1[j][l]
                + D3 * k3[j][l]
                + D4 * k4[j][l]
                + D5 * k5[j][l]
                + D6 * k6[j][l]
                + D7 * k7[j][l]);
        let u = |th: f64| {
            let th1 = 1.0 - th;
            y + th * (ydiff + th1 * (bspl + th * (r3 + th1 * r4)))
        };
        let g = |th: f64| u(th).abs() - PI;
        let (g0, g1) = (g(0.0), g(1.0));
        let th = if g1 <= 0.0 {
            1.0
        } else {
            dpend_ode::brent(g, 0.0, 1.0, g0, g1, 1e-15)
        };
        best = best.min(o.t_old[l] + th * hs);
    }
    best
}

/// Write the values of the finished lane `l` of `ch`.
fn finish<const C: bool>(ch: &Chunk<C>, l: usize, s: &Setup, out: &mut [f64], flip: Option<f64>) {
    let i = ch.who[l];
    let m = &s.members[i];
    let y: [f64; 4] = std::array::from_fn(|j| ch.y[j][l]);
    match s.q {
        Quantity::FlipTime => out[i] = flip.unwrap_or(s.t_end),
        Quantity::Ftle { .. } => out[i] = ch.acc[l] / s.t_end,
        Quantity::EnergyError => {
            let h0 = m.pendulum.energy(&m.y0).total;
            let h = m.pendulum.energy(&y).total;
            out[i] = (h - h0).abs() / m.pendulum.energy_scale(h0);
        }
        Quantity::FinalState => out[4 * i..4 * i + 4].copy_from_slice(&y),
        // Not reached: `engine::tile_body` keeps this kind on the RK4 lanes.
        Quantity::Poincare { crossings, .. } => {
            out[2 * crossings * i..2 * crossings * (i + 1)].fill(f64::NAN)
        }
        Quantity::Indicator { .. } => out[i] = f64::NAN,
        Quantity::Work => {
            let attempts = ch.accepted[l] + ch.rejected[l];
            out[3 * i] = ch.accepted[l] as f64;
            out[3 * i + 1] = ch.rejected[l] as f64;
            out[3 * i + 2] = (ch.evals0[l] + 6 * attempts) as f64;
        }
    }
}

/// Integrate one tile with Dopri5 lanes; `q.width()` values per member.
#[inline(always)]
pub(crate) fn tile<const C: bool>(
    q: &Quantity,
    members: &[Member],
    t_end: f64,
    rtol: f64,
    atol: f64,
    out: &mut [f64],
) {
    let w = q.width();
    let s = Setup {
        members,
        t_end,
        rtol,
        atol,
        opts: Dopri5Options::with_tol(rtol, atol).ok(),
        q: *q,
    };
    let mut queue = Vec::with_capacity(members.len());
    for (i, m) in members.iter().enumerate() {
        if *q == Quantity::FlipTime && (m.y0[0].abs() > PI || m.y0[1].abs() > PI) {
            out[i] = 0.0;
        } else {
            queue.push(i);
        }
    }
    queue.reverse();
    let fail = |i: usize, out: &mut [f64]| out[w * i..w * i + w].fill(f64::NAN);
    // Load lane l of ch with the next member that starts; false when none is left.
    let next = |ch: &mut Chunk<C>, l: usize, queue: &mut Vec<usize>, out: &mut [f64]| {
        while let Some(i) = queue.pop() {
            if ch.load(l, i, &s) {
                return true;
            }
            fail(i, out);
        }
        ch.live[l] = false;
        false
    };
    let nch = queue.len().div_ceil(LANES).clamp(1, CHUNKS);
    let mut chunks = vec![Chunk::<C>::empty(); nch];
    for ch in chunks.iter_mut() {
        for l in 0..LANES {
            next(ch, l, &mut queue, out);
        }
    }
    let (ftle, every) = match *q {
        Quantity::Ftle { d0, renorm_steps } => (Some(d0), renorm_steps.max(1)),
        _ => (None, 1),
    };
    let zero = [[0.0; LANES]; 4];
    let mut st = vec![
        Stages {
            k: [zero; 7],
            y_old: zero,
            y_new: zero,
        };
        nch
    ];
    let none = Prepared {
        hs: [0.0; LANES],
        last: [false; LANES],
        failed: [false; LANES],
    };
    loop {
        let mut run = [false; CHUNKS];
        let mut prep = [none; CHUNKS];
        for (c, ch) in chunks.iter_mut().enumerate() {
            if ch.live.iter().any(|&a| a) {
                run[c] = true;
                prep[c] = ch.prepare(&s);
            }
        }
        if !run.iter().any(|&r| r) || dpend_ode::interrupt::requested() {
            break;
        }
        let hs: [V; CHUNKS] = std::array::from_fn(|c| prep[c].hs);
        stages_major(members, &chunks, &run, &hs, &mut st);
        for (c, ch) in chunks.iter_mut().enumerate() {
            if !run[c] {
                continue;
            }
            let o = if ftle.is_some() {
                ch.conclude::<true>(&s, prep[c], &st[c])
            } else {
                ch.conclude::<false>(&s, prep[c], &st[c])
            };
            for l in 0..LANES {
                if o.failed[l] {
                    fail(ch.who[l], out);
                    next(ch, l, &mut queue, out);
                    continue;
                }
                if !o.accepted[l] {
                    continue;
                }
                if let Some(d0) = ftle {
                    ch.since[l] += 1;
                    if ch.since[l] >= every || o.finished[l] {
                        let p = members[ch.who[l]].pendulum;
                        ch.renormalise(l, d0, &p);
                    }
                }
                let mut flip = None;
                if *q == Quantity::FlipTime && (ch.y[0][l].abs() > PI || ch.y[1][l].abs() > PI) {
                    flip = Some(dense_crossing(&o, &st[c], &ch.y, l));
                }
                if flip.is_some() || o.finished[l] {
                    finish(ch, l, &s, out, flip);
                    next(ch, l, &mut queue, out);
                }
            }
        }
    }
}
