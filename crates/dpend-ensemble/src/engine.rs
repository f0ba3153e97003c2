//! Tiles of lanes, threads over tiles, and what each lane reports.

use crate::common::{coefficients, coupled, member_rhs, next_step, set_coefficients};
use crate::lanes::{self, Coeffs, State, LANES, TRIG_LIMIT, V};
use dpend_analysis::poincare::{wrap_angle, Coord, PoincareSection};
use dpend_models::Pendulum;
use dpend_ode::arith::madd;
use dpend_ode::{Direction, System};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};

pub use crate::common::{crossing, Member, Quantity};

/// Pendulums per tile: the unit of work of one thread and of the memory a
/// map needs beyond its output rows (a few hundred bytes per pendulum).
pub const TILE: usize = 128;

/// The integrator of every lane; each matches its single-trajectory
/// counterpart in `dpend_ode` for the same start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical RK4 with step `dt`, s (> 0); the last step is shortened to
    /// land on `t_end`, as [`dpend_ode::Rk4`] does. Bit for bit `Rk4`.
    Rk4 {
        /// Step, s.
        dt: f64,
    },
    /// Gauss–Legendre GL4 (implicit, symplectic: no energy drift) with step
    /// `dt`, s (> 0), the last step shortened as for RK4. Bit for bit
    /// [`dpend_ode::Gauss`] with `GaussOrder::Four` (see [`crate::gl4`]).
    Gl4 {
        /// Step, s.
        dt: f64,
    },
    /// Adaptive Dormand–Prince 5(4) with a step size per pendulum and scalar
    /// tolerances (`rtol` in [0, 1), `atol` >= 0, not both 0). Bit for bit
    /// [`dpend_ode::Dopri5`] with `Dopri5Options::with_tol(rtol, atol)`
    /// (see [`crate::dp5`]).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

impl Method {
    /// The name, as `dpend map --method` takes it.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rk4 { .. } => "rk4",
            Method::Gl4 { .. } => "gauss4",
            Method::Dopri5 { .. } => "dopri5",
        }
    }

    /// Check the step or the tolerances: `Err((field, allowed))` for the
    /// first bad value.
    pub fn check(&self) -> Result<(), (&'static str, &'static str)> {
        match *self {
            Method::Rk4 { dt } | Method::Gl4 { dt } => {
                if dt > 0.0 && dt.is_finite() {
                    Ok(())
                } else {
                    Err(("dt", "must be a finite number > 0"))
                }
            }
            Method::Dopri5 { rtol, atol } => {
                if !(rtol.is_finite() && (0.0..1.0).contains(&rtol)) {
                    Err(("rtol", "must be finite, >= 0 and < 1"))
                } else if !(atol.is_finite() && atol >= 0.0) {
                    Err(("atol", "must be finite and >= 0"))
                } else if rtol == 0.0 && atol == 0.0 {
                    Err(("rtol", "rtol and atol must not both be zero"))
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// Integration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The integrator.
    pub method: Method,
    /// End time, s (> 0).
    pub t_end: f64,
}

impl Options {
    /// RK4 with step `dt` to `t_end`.
    pub fn rk4(dt: f64, t_end: f64) -> Self {
        Self {
            method: Method::Rk4 { dt },
            t_end,
        }
    }

    /// GL4 with step `dt` to `t_end`.
    pub fn gl4(dt: f64, t_end: f64) -> Self {
        Self {
            method: Method::Gl4 { dt },
            t_end,
        }
    }

    /// Dopri5 with tolerances `rtol`, `atol` to `t_end`.
    pub fn dopri5(rtol: f64, atol: f64, t_end: f64) -> Self {
        Self {
            method: Method::Dopri5 { rtol, atol },
            t_end,
        }
    }
}

/// The RK4 path's settings.
struct Rk4Options {
    dt: f64,
    t_end: f64,
}

/// A scalar RK4 step with `Pendulum`'s own right-hand side (for lanes whose
/// angles are beyond the lane `sin_cos`'s range).
fn rk4_scalar(p: &Pendulum, y: &[f64; 4], k1: &[f64; 4], hs: f64) -> [f64; 4] {
    let ax = |a: f64, k: &[f64; 4]| std::array::from_fn::<f64, 4, _>(|j| madd(a, k[j], y[j]));
    let k2 = p.rhs(0.0, &ax(hs * 0.5, k1));
    let k3 = p.rhs(0.0, &ax(hs * 0.5, &k2));
    let k4 = p.rhs(0.0, &ax(hs, &k3));
    let h6 = hs / 6.0;
    std::array::from_fn(|j| dpend_ode::rk4::increment(y[j], k1[j], k2[j], k3[j], k4[j], h6))
}

/// The working set of one tile: chunks of [`LANES`] lanes (with the rotors'
/// coupling when `C`).
struct Tile<const C: bool> {
    y: Vec<State>,
    k1: Vec<State>,
    /// The inner stages of the step in progress (stage-major stepping).
    k2: Vec<State>,
    k3: Vec<State>,
    k4: Vec<State>,
    /// Chunks whose angles the lane `sin_cos` covers in this step.
    fast: Vec<bool>,
    c: Vec<Coeffs<C>>,
    /// Member index of every lane slot.
    who: Vec<usize>,
    /// Lanes still running.
    n: usize,
}

#[inline(always)]
fn get(s: &[State], slot: usize, j: usize) -> f64 {
    s[slot / LANES][j][slot % LANES]
}
#[inline(always)]
fn set(s: &mut [State], slot: usize, j: usize, v: f64) {
    s[slot / LANES][j][slot % LANES] = v;
}

impl<const C: bool> Tile<C> {
    /// Lanes for `starts` (with their members' pendulums), padded to whole
    /// chunks with copies of the first lane.
    #[inline(always)]
    fn new(members: &[Member], starts: &[(usize, [f64; 4])]) -> Self {
        let nch = starts.len().div_ceil(LANES);
        let zero = [[0.0; LANES]; 4];
        let mut t = Tile {
            y: vec![zero; nch],
            k1: vec![zero; nch],
            k2: vec![zero; nch],
            k3: vec![zero; nch],
            k4: vec![zero; nch],
            fast: vec![true; nch],
            c: vec![Coeffs::ZERO; nch],
            who: vec![0; nch * LANES],
            n: starts.len(),
        };
        for slot in 0..nch * LANES {
            let (m, y0) = starts[if slot < starts.len() { slot } else { 0 }];
            t.who[slot] = m;
            let (ch, l) = (slot / LANES, slot % LANES);
            set_coefficients(&mut t.c[ch], l, &coefficients(&members[m].pendulum));
            for j in 0..4 {
                t.y[ch][j][l] = y0[j];
            }
        }
        for ch in 0..nch {
            t.k1[ch] = t.rhs_guarded(members, ch, &t.y[ch]);
        }
        t
    }

    /// `lanes::rhs` of chunk `ch` at `y`, with `Pendulum::rhs` for any lane
    /// beyond the lane `sin_cos`'s range (a start that has spun 10^5 turns).
    #[inline(always)]
    fn rhs_guarded(&self, members: &[Member], ch: usize, y: &State) -> State {
        let who = std::array::from_fn(|l| self.who[ch * LANES + l]);
        lanes::rhs_guarded(&self.c[ch], y, &member_rhs(members, who))
    }

    #[inline(always)]
    fn chunks(&self) -> usize {
        self.n.div_ceil(LANES)
    }

    /// One step of size `hs` of every running chunk; `y_old` receives the
    /// states before the step when given.
    #[inline(always)]
    fn step(&mut self, members: &[Member], hs: f64, mut y_old: Option<&mut Vec<State>>) {
        // Stage-major: each pass computes one stage of every chunk. The
        // chunks are independent, so consecutive iterations of a pass
        // overlap in the out-of-order core (one chunk's whole step is a
        // dependency chain of four right-hand sides, longer than the core's
        // window); each lane still performs `Rk4::step`'s operations.
        let nch = self.chunks();
        let half = hs * 0.5;
        for ch in 0..nch {
            let y = self.y[ch];
            if let Some(o) = y_old.as_deref_mut() {
                o[ch] = y;
            }
            self.fast[ch] = lanes::angles_within(&y, 0.5 * TRIG_LIMIT);
            if self.fast[ch] {
                self.k2[ch] = lanes::stage(&self.c[ch], &y, half, &self.k1[ch]);
            }
        }
        for ch in 0..nch {
            if self.fast[ch] {
                self.k3[ch] = lanes::stage(&self.c[ch], &self.y[ch], half, &self.k2[ch]);
            }
        }
        for ch in 0..nch {
            if self.fast[ch] {
                self.k4[ch] = lanes::stage(&self.c[ch], &self.y[ch], hs, &self.k3[ch]);
            }
        }
        for ch in 0..nch {
            let y = self.y[ch];
            if self.fast[ch] {
                let (k1, k2, k3, k4) = (&self.k1[ch], &self.k2[ch], &self.k3[ch], &self.k4[ch]);
                let yn = lanes::rk4_combine(&y, k1, k2, k3, k4, hs);
                self.k1[ch] = lanes::rhs(&self.c[ch], &yn);
                self.y[ch] = yn;
            } else {
                for l in 0..LANES {
                    let p = &members[self.who[ch * LANES + l]].pendulum;
                    let yl = [y[0][l], y[1][l], y[2][l], y[3][l]];
                    let k1 = std::array::from_fn(|j| self.k1[ch][j][l]);
                    let yn = rk4_scalar(p, &yl, &k1, hs);
                    let f = p.rhs(0.0, &yn);
                    for j in 0..4 {
                        self.y[ch][j][l] = yn[j];
                        self.k1[ch][j][l] = f[j];
                    }
                }
            }
        }
    }

    /// Move lane `from` into slot `to` (the lane in `to` is finished).
    #[inline(always)]
    fn move_lane(&mut self, from: usize, to: usize, y_old: &mut [State]) {
        for j in 0..4 {
            let (a, b, c) = (
                get(&self.y, from, j),
                get(&self.k1, from, j),
                get(y_old, from, j),
            );
            set(&mut self.y, to, j, a);
            set(&mut self.k1, to, j, b);
            set(y_old, to, j, c);
        }
        let (cf, lf, ct, lt) = (from / LANES, from % LANES, to / LANES, to % LANES);
        let src = self.c[cf];
        let d = &mut self.c[ct];
        d.j1[lt] = src.j1[lf];
        d.j2[lt] = src.j2[lf];
        d.k[lt] = src.k[lf];
        d.g1[lt] = src.g1[lf];
        d.g2[lt] = src.g2[lf];
        d.det0[lt] = src.det0[lf];
        d.c0[lt] = src.c0[lf];
        self.who[to] = self.who[from];
    }
}

/// Integrate one tile of `members` and write `q.width()` values per member to `out`.
///
/// # Panics
/// If `out.len() != members.len() * q.width()`.
///
/// The work runs inside `pulp::Arch::dispatch`: on a CPU with AVX2+FMA
/// (x86-64-v3) or AVX-512 (v4) the whole tile loop is compiled a second and
/// third time with those features enabled and chosen at run time, so the
/// lane loops use 256- or 512-bit vectors in a portable build. The
/// arithmetic is unchanged (Rust never contracts `a * b + c` into an FMA,
/// and the lane `sin_cos` fuses only where the *build* targets FMA), so the
/// bits are the same on every path. `DPEND_SIMD` caps the choice
/// ([`crate::simd`]).
pub fn run_tile(q: &Quantity, members: &[Member], opts: &Options, out: &mut [f64]) {
    run_tile_on(crate::simd::arch(), q, members, opts, out);
}

/// [`run_tile`] on the dispatch target `arch` ([`crate::simd::arch_for`]),
/// whatever `DPEND_SIMD` says: for comparing the targets in one process.
///
/// # Panics
/// If `out.len() != members.len() * q.width()`.
pub fn run_tile_on(
    arch: pulp::Arch,
    q: &Quantity,
    members: &[Member],
    opts: &Options,
    out: &mut [f64],
) {
    assert_eq!(out.len(), members.len() * q.width());
    if members.is_empty() {
        return;
    }
    struct Op<'a> {
        q: &'a Quantity,
        members: &'a [Member],
        opts: &'a Options,
        out: &'a mut [f64],
    }
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) {
            tile_body(self.q, self.members, self.opts, self.out);
        }
    }
    arch.dispatch(Op {
        q,
        members,
        opts,
        out,
    });
}

/// [`run_tile`]'s work, inlined into each of pulp's feature-specific copies:
/// the lanes with the rotors' coupling if any member of the tile has rotors,
/// the plain lanes otherwise (one choice per tile, so a map without rotors
/// pays nothing for them).
#[inline(always)]
fn tile_body(q: &Quantity, members: &[Member], opts: &Options, out: &mut [f64]) {
    if coupled(members) {
        tile_body_as::<true>(q, members, opts, out)
    } else {
        tile_body_as::<false>(q, members, opts, out)
    }
}

/// [`tile_body`] with the lanes' coupling fixed (`C`).
#[inline(always)]
fn tile_body_as<const C: bool>(q: &Quantity, members: &[Member], opts: &Options, out: &mut [f64]) {
    if matches!(q, Quantity::Poincare { .. } | Quantity::Indicator { .. })
        && !matches!(opts.method, Method::Rk4 { .. })
    {
        // Only the RK4 lanes locate section crossings (MapSpec::validate
        // rejects other methods for this kind with a message).
        out.fill(f64::NAN);
        return;
    }
    let dt = match opts.method {
        Method::Rk4 { dt } => dt,
        Method::Gl4 { dt } => return crate::gl4::tile::<C>(q, members, dt, opts.t_end, out),
        Method::Dopri5 { rtol, atol } => {
            return crate::dp5::tile::<C>(q, members, opts.t_end, rtol, atol, out)
        }
    };
    let opts = &Rk4Options {
        dt,
        t_end: opts.t_end,
    };
    match *q {
        Quantity::FlipTime => flip_tile::<C>(members, opts, out),
        Quantity::Ftle { d0, renorm_steps } => ftle_tile::<C>(members, opts, d0, renorm_steps, out),
        Quantity::Indicator {
            which,
            renorm_steps,
        } => crate::tangent::tile::<C>(which, renorm_steps, members, dt, opts.t_end, out),
        Quantity::Poincare {
            crossings, section, ..
        } => poincare_tile::<C>(members, opts, crossings, &section, out),
        Quantity::EnergyError | Quantity::FinalState | Quantity::Work => {
            let starts: Vec<_> = members.iter().enumerate().map(|(i, m)| (i, m.y0)).collect();
            let mut tile = Tile::<C>::new(members, &starts);
            let mut t = 0.0;
            let mut steps = 0u64;
            while t != opts.t_end {
                let (hs, t_new, _) = next_step(t, opts.dt, opts.t_end);
                tile.step(members, hs, None);
                t = t_new;
                steps += 1;
            }
            for (i, m) in members.iter().enumerate() {
                let y: [f64; 4] = std::array::from_fn(|j| get(&tile.y, i, j));
                if *q == Quantity::Work {
                    let nan = y.iter().any(|v| !v.is_finite());
                    let v = |x: f64| if nan { f64::NAN } else { x };
                    out[3 * i] = v(steps as f64);
                    out[3 * i + 1] = v(0.0);
                    out[3 * i + 2] = v((1 + 4 * steps) as f64);
                } else if *q == Quantity::FinalState {
                    out[4 * i..4 * i + 4].copy_from_slice(&y);
                } else {
                    let h0 = m.pendulum.energy(&m.y0).total;
                    let h = m.pendulum.energy(&y).total;
                    out[i] = (h - h0).abs() / m.pendulum.energy_scale(h0);
                }
            }
        }
    }
}

#[inline(always)]
fn flipped(y: &[f64; 2]) -> bool {
    y[0].abs() > PI || y[1].abs() > PI
}

#[inline(always)]
fn flip_tile<const C: bool>(members: &[Member], opts: &Rk4Options, out: &mut [f64]) {
    let mut starts = Vec::with_capacity(members.len());
    for (i, m) in members.iter().enumerate() {
        if flipped(&[m.y0[0], m.y0[1]]) {
            out[i] = 0.0;
        } else {
            out[i] = opts.t_end;
            starts.push((i, m.y0));
        }
    }
    if starts.is_empty() {
        return;
    }
    let mut tile = Tile::<C>::new(members, &starts);
    let mut y_old = tile.y.clone();
    let mut t = 0.0;
    while t != opts.t_end && tile.n > 0 {
        let (hs, t_new, _) = next_step(t, opts.dt, opts.t_end);
        tile.step(members, hs, Some(&mut y_old));
        // Which lanes flipped: a vectorised test per chunk, then the rare
        // finished lanes one by one (swapped out for the last running lane,
        // so that finished lanes cost nothing from the next step on).
        let mut ch = 0;
        while ch < tile.chunks() {
            let y = &tile.y[ch];
            let mut any = [false; LANES];
            for l in 0..LANES {
                any[l] = y[0][l].abs() > PI || y[1][l].abs() > PI;
            }
            if !any.iter().any(|&a| a) {
                ch += 1;
                continue;
            }
            let mut l = 0;
            while l < LANES {
                let slot = ch * LANES + l;
                if slot >= tile.n {
                    break;
                }
                let a = [get(&tile.y, slot, 0), get(&tile.y, slot, 1)];
                if !flipped(&a) {
                    l += 1;
                    continue;
                }
                let b = [get(&y_old, slot, 0), get(&y_old, slot, 1)];
                out[tile.who[slot]] = crossing(t, hs, b, a);
                tile.n -= 1;
                if slot != tile.n {
                    tile.move_lane(tile.n, slot, &mut y_old);
                }
                // Re-examine the lane now in this slot.
            }
            ch += 1;
        }
        t = t_new;
    }
}

/// One RK4 step's cubic Hermite interpolant: the states `ya`, `yb` and
/// their derivatives `fa`, `fb` at both ends of a step of size `h`.
struct HermiteStep {
    ya: [f64; 4],
    fa: [f64; 4],
    yb: [f64; 4],
    fb: [f64; 4],
    h: f64,
}

impl HermiteStep {
    /// Component `j` at `s` in [0, 1], and its derivative with respect to `s`.
    #[inline]
    fn at(&self, j: usize, s: f64) -> (f64, f64) {
        let Self { ya, fa, yb, fb, h } = self;
        let s2 = s * s;
        let s3 = s2 * s;
        let (h00, h10, h01, h11) = (
            2.0 * s3 - 3.0 * s2 + 1.0,
            s3 - 2.0 * s2 + s,
            3.0 * s2 - 2.0 * s3,
            s3 - s2,
        );
        let (d00, d10, d01, d11) = (
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            6.0 * s - 6.0 * s2,
            3.0 * s2 - 2.0 * s,
        );
        (
            h00 * ya[j] + h10 * h * fa[j] + h01 * yb[j] + h11 * h * fb[j],
            d00 * ya[j] + d10 * h * fa[j] + d01 * yb[j] + d11 * h * fb[j],
        )
    }

    /// Where in the step component `j` passes `level`, given that
    /// `ya[j] − level` and `yb[j] − level` have opposite signs (or the
    /// latter is zero): Newton from the linear guess, kept inside the
    /// shrinking bracket by bisection. Returns `s` in [0, 1].
    fn locate(&self, j: usize, level: f64) -> f64 {
        let (ga, gb) = (self.ya[j] - level, self.yb[j] - level);
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut s = if ga != gb {
            (ga / (ga - gb)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for _ in 0..60 {
            let (v, d) = self.at(j, s);
            let g = v - level;
            if g == 0.0 {
                break;
            }
            if (g < 0.0) == (ga < 0.0) {
                lo = s;
            } else {
                hi = s;
            }
            let mut next = s - g / d;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - s).abs() <= 1e-15 || hi - lo <= 1e-15;
            s = next;
            if done {
                break;
            }
        }
        s
    }
}

/// The value of projected coordinate `c` at canonical state `y`.
fn coord_value(p: &Pendulum, c: Coord, y: &[f64; 4], wrap: bool) -> f64 {
    let v = c.of(p, y);
    if wrap && c.is_angle() {
        wrap_angle(v)
    } else {
        v
    }
}

#[inline(always)]
fn poincare_tile<const C: bool>(
    members: &[Member],
    opts: &Rk4Options,
    k: usize,
    sec: &PoincareSection,
    out: &mut [f64],
) {
    out.fill(f64::NAN);
    let w = 2 * k;
    let j = match sec.coord {
        Coord::Theta1 => 0,
        Coord::Theta2 => 1,
        Coord::P1 => 2,
        Coord::P2 => 3,
        Coord::Omega1 | Coord::Omega2 => return,
    };
    if k == 0 || !sec.value.is_finite() {
        return;
    }
    let modulo = sec.modulo_2pi && sec.coord.is_angle();
    let v = sec.value;
    // The band of a value of the section's coordinate: a crossing of the
    // section is a change of band.
    let band = |q: f64| -> f64 {
        if modulo {
            ((q - v) / TAU).floor()
        } else if q >= v {
            1.0
        } else {
            0.0
        }
    };
    let starts: Vec<_> = members
        .iter()
        .enumerate()
        .filter(|(_, m)| m.y0.iter().all(|x| x.is_finite()))
        .map(|(i, m)| (i, m.y0))
        .collect();
    if starts.is_empty() {
        return;
    }
    let mut tile = Tile::<C>::new(members, &starts);
    let mut y_old = tile.y.clone();
    let mut k1_old = tile.k1.clone();
    let mut b_old: Vec<V> = tile
        .y
        .iter()
        .map(|y| std::array::from_fn(|l| band(y[j][l])))
        .collect();
    let mut count = vec![0usize; members.len()];
    let (rising, falling) = match sec.direction {
        Direction::Rising => (true, false),
        Direction::Falling => (false, true),
        Direction::Both => (true, true),
    };
    let mut t = 0.0;
    while t != opts.t_end && tile.n > 0 {
        let (hs, t_new, _) = next_step(t, opts.dt, opts.t_end);
        let nch = tile.chunks();
        k1_old[..nch].copy_from_slice(&tile.k1[..nch]);
        tile.step(members, hs, Some(&mut y_old));
        let mut ch = 0;
        while ch < tile.chunks() {
            // A vectorised test per chunk (live lanes only), then the rare
            // lanes that changed band one by one.
            let mut any = false;
            for l in 0..LANES {
                let changed = band(tile.y[ch][j][l]) != b_old[ch][l];
                any |= changed & (ch * LANES + l < tile.n);
            }
            if !any {
                ch += 1;
                continue;
            }
            let mut l = 0;
            while l < LANES {
                let slot = ch * LANES + l;
                if slot >= tile.n {
                    break;
                }
                let yb: [f64; 4] = std::array::from_fn(|c| get(&tile.y, slot, c));
                let bn = band(yb[j]);
                let bo = b_old[ch][l];
                if bn == bo {
                    l += 1;
                    continue;
                }
                b_old[ch][l] = bn;
                let m = tile.who[slot];
                let mut finished = !yb.iter().all(|x| x.is_finite());
                let up = bn > bo;
                if !finished && ((up && rising) || (!up && falling)) {
                    let level = if modulo {
                        v + TAU * if up { bn } else { bo }
                    } else {
                        v
                    };
                    let step = HermiteStep {
                        ya: std::array::from_fn(|c| get(&y_old, slot, c)),
                        fa: std::array::from_fn(|c| get(&k1_old, slot, c)),
                        yb,
                        fb: std::array::from_fn(|c| get(&tile.k1, slot, c)),
                        h: hs,
                    };
                    let s = step.locate(j, level);
                    let yc: [f64; 4] = std::array::from_fn(|c| step.at(c, s).0);
                    let p = &members[m].pendulum;
                    let o = &mut out[m * w + 2 * count[m]..m * w + 2 * count[m] + 2];
                    o[0] = coord_value(p, sec.projection[0], &yc, sec.wrap_projection);
                    o[1] = coord_value(p, sec.projection[1], &yc, sec.wrap_projection);
                    count[m] += 1;
                    finished = count[m] == k;
                }
                if !finished {
                    l += 1;
                    continue;
                }
                tile.n -= 1;
                if slot != tile.n {
                    let from = tile.n;
                    tile.move_lane(from, slot, &mut y_old);
                    for c in 0..4 {
                        let f = get(&k1_old, from, c);
                        set(&mut k1_old, slot, c, f);
                    }
                    b_old[ch][l] = b_old[from / LANES][from % LANES];
                }
                // Re-examine the lane now in this slot.
            }
            ch += 1;
        }
        t = t_new;
    }
}

#[inline(always)]
fn ftle_tile<const C: bool>(
    members: &[Member],
    opts: &Rk4Options,
    d0: f64,
    every: usize,
    out: &mut [f64],
) {
    let n = members.len();
    let npad = n.div_ceil(LANES) * LANES;
    let e = 0.5 * d0;
    let mut starts = Vec::with_capacity(2 * npad);
    for i in 0..npad {
        let i = i.min(n - 1);
        starts.push((i, members[i].y0));
    }
    for i in 0..npad {
        let i = i.min(n - 1);
        let y = members[i].y0;
        starts.push((i, [y[0] + e, y[1] + e, y[2] + e, y[3] + e]));
    }
    let mut tile = Tile::<C>::new(members, &starts);
    let nch = npad / LANES;
    let mut acc = vec![[0.0f64; LANES]; nch];
    let mut t = 0.0;
    let mut k = 0usize;
    let every = every.max(1);
    while t != opts.t_end {
        let (hs, t_new, last) = next_step(t, opts.dt, opts.t_end);
        tile.step(members, hs, None);
        k += 1;
        if k % every == 0 || last {
            for ch in 0..nch {
                let (a, b) = (tile.y[ch], tile.y[nch + ch]);
                let mut r: V = [0.0; LANES];
                for l in 0..LANES {
                    let mut d2 = 0.0;
                    for j in 0..4 {
                        let dj = b[j][l] - a[j][l];
                        d2 += dj * dj;
                    }
                    let d = d2.sqrt();
                    acc[ch][l] += (d / d0).ln();
                    r[l] = d0 / d;
                }
                let mut nb = b;
                for j in 0..4 {
                    for l in 0..LANES {
                        nb[j][l] = a[j][l] + (b[j][l] - a[j][l]) * r[l];
                    }
                }
                tile.y[nch + ch] = nb;
                tile.k1[nch + ch] = tile.rhs_guarded(members, nch + ch, &nb);
            }
        }
        t = t_new;
    }
    for i in 0..n {
        out[i] = acc[i / LANES][i % LANES] / opts.t_end;
    }
}

/// Integrate `n` pendulums, `member(i)` giving the i-th, on the rayon pool:
/// tiles of [`TILE`] consecutive pendulums, each on one thread. Every
/// pendulum's values depend on its own start only (not on the tiling or the
/// thread count), so any split of `0..n` gives the same bits.
///
/// `out` holds `q.width()` values per pendulum.
///
/// # Panics
/// If `out.len() != n * q.width()`.
pub fn run<M>(q: &Quantity, n: usize, member: M, opts: &Options, out: &mut [f64])
where
    M: Fn(usize) -> Member + Sync,
{
    let w = q.width();
    assert_eq!(out.len(), n * w);
    out.par_chunks_mut(TILE * w)
        .enumerate()
        .for_each(|(ti, o)| {
            let base = ti * TILE;
            let members: Vec<Member> = (0..o.len() / w).map(|i| member(base + i)).collect();
            run_tile(q, &members, opts, o);
        });
}
