//! The stick–slip automaton: integrate one mode until a switching event,
//! decide the next mode once from the torque balance, restart.

use crate::model::{HybridPendulum, JointMode, Mode, State, STATE_LEN};
use dpend_models::Joint;
use dpend_ode::{
    brent, dop853, Dop853, Dopri5, Dopri5Options, Grid, OdeError, Output, Stats, Stepper,
};
use std::ops::ControlFlow;
use thiserror::Error;

/// Which integrator runs each mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Dormand–Prince 5(4).
    #[default]
    Dopri5,
    /// DOP853 (for tight tolerances).
    Dop853,
}

/// Options of [`run`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Integrator.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step, s (`None`: the segment's length).
    pub h_max: Option<f64>,
    /// Most step attempts in all.
    pub max_steps: u64,
    /// Most mode switches in all.
    pub max_switches: u64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Dopri5,
            rtol: 1e-10,
            atol: 1e-10,
            h_max: None,
            max_steps: 100_000_000,
            max_switches: 10_000_000,
        }
    }
}

/// Why a hybrid run failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HybridError {
    /// The integrator failed.
    #[error(transparent)]
    Ode(#[from] OdeError),
    /// The switching logic kept switching at one instant.
    #[error(
        "the stick-slip switching did not settle at t = {t}: {count} switches at this instant"
    )]
    Stalled {
        /// The instant.
        t: f64,
        /// How many.
        count: u32,
    },
    /// More switches than [`Options::max_switches`].
    #[error("more than {max} mode switches; stopped at t = {t} (raise max_switches)")]
    TooManySwitches {
        /// Time reached.
        t: f64,
        /// The limit.
        max: u64,
    },
    /// A bad state or option.
    #[error("invalid `{field}` = {value}: {allowed}")]
    Invalid {
        /// Name.
        field: &'static str,
        /// Value.
        value: f64,
        /// Allowed range.
        allowed: &'static str,
    },
}

/// A sample of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time.
    pub t: f64,
    /// State.
    pub x: State,
    /// Mode in force (at a switching instant: the mode before the switch).
    pub mode: Mode,
}

/// A mode switch of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Switch {
    /// When.
    pub t: f64,
    /// Which joint.
    pub joint: Joint,
    /// From.
    pub from: JointMode,
    /// To.
    pub to: JointMode,
}

/// One item of the stream a run produces, in time order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record {
    /// A sample.
    Sample(Sample),
    /// A switch (after the samples at the same instant).
    Switch(Switch),
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Final time.
    pub t: f64,
    /// Final state.
    pub x: State,
    /// Final mode.
    pub mode: Mode,
    /// Switches per joint (shoulder, elbow).
    pub switches: [u64; 2],
    /// Integration segments (one per mode interval, breakpoints included).
    pub segments: u64,
    /// Work of all segments together.
    pub stats: Stats,
    /// True when the consumer stopped the run.
    pub interrupted: bool,
}

/// The lazily generated output times.
struct Schedule<'o> {
    out: &'o Output,
    t_end: f64,
    k: usize,
    done_end: bool,
    /// The times of [`Output::Every`], exact to its decimal step.
    grid: Option<Grid>,
}

impl Schedule<'_> {
    fn every(&self, k: usize) -> f64 {
        self.grid.map_or(f64::NAN, |g| g.at(k as u64))
    }

    fn peek(&self) -> Option<f64> {
        match self.out {
            Output::Steps | Output::End => None,
            Output::At(ts) => ts.get(self.k).copied(),
            Output::Every(_) => {
                let t = self.every(self.k);
                if t < self.t_end {
                    Some(t)
                } else if !self.done_end {
                    Some(self.t_end)
                } else {
                    None
                }
            }
        }
    }
    fn advance(&mut self) {
        if let Output::Every(_) = self.out {
            if self.every(self.k) >= self.t_end {
                self.done_end = true;
            }
        }
        self.k += 1;
    }
}

/// Decide the modes at `t`, `x` once from the torque balance.
///
/// A joint that moves slips in the sense of its velocity. A joint at rest
/// (velocity exactly zero) may stick, or slip either way; `forced` makes a
/// joint at rest slip in the given sense (a joint whose holding torque has
/// just reached the breakaway limit slips against that torque's sign). Of the combinations, the first that is
/// consistent wins, those with more stuck joints first (stiction is
/// preferred at a tie): every stuck joint's holding torque is within its
/// breakaway limit, and every joint that starts slipping accelerates in the
/// sense of its slip. If none is (it should not happen for a positive
/// definite mass matrix), the one that violates these conditions least.
pub fn decide(model: &HybridPendulum, t: f64, x: &State, forced: [Option<f64>; 2]) -> Mode {
    let mut options: [Vec<JointMode>; 2] = [Vec::new(), Vec::new()];
    for j in 0..2 {
        let v = x[2 + j];
        options[j] = if !model.switches(j) || v != 0.0 {
            vec![JointMode::slip(v)]
        } else if let Some(s) = forced[j] {
            vec![JointMode::slip(s)]
        } else {
            vec![
                JointMode::Stick,
                JointMode::SlipPositive,
                JointMode::SlipNegative,
            ]
        };
    }
    let mut combos: Vec<Mode> = Vec::with_capacity(9);
    for &a in &options[0] {
        for &b in &options[1] {
            combos.push([a, b]);
        }
    }
    combos.sort_by_key(|m| std::cmp::Reverse(m.iter().filter(|j| j.is_stuck()).count()));
    let mut best = (f64::INFINITY, combos[0]);
    for m in combos {
        let e = model.eval(t, x, m);
        let mut violation = 0.0;
        let mut ok = true;
        for j in 0..2 {
            if !model.switches(j) {
                continue;
            }
            if m[j].is_stuck() {
                let excess = e.constraint[j].abs() - model.friction().joints[j].breakaway();
                if excess > 0.0 {
                    ok = false;
                    violation += excess;
                }
            } else if x[2 + j] == 0.0 {
                let a = m[j].sign() * e.vdot[j];
                let strict = forced[j].is_none();
                if a < 0.0 || (strict && a == 0.0) {
                    ok = false;
                    violation += -a + if strict { f64::MIN_POSITIVE } else { 0.0 };
                }
            }
        }
        if ok {
            return m;
        }
        if violation < best.0 {
            best = (violation, m);
        }
    }
    best.1
}

/// Why a segment ended.
enum SegmentEnd {
    /// At the end of the span or a drive breakpoint.
    Boundary,
    /// Joint `j`'s switching function reached zero.
    Event(usize),
    /// The consumer stopped.
    Interrupted,
}

/// Integrate `model` from `(t0, x0)` to `t_end`, streaming samples at the
/// times of `output` and every mode switch to `sink`, which may stop the run.
///
/// Each mode is integrated by its own stepper with terminal events for the
/// mode's switching functions ([`HybridPendulum::switching_function`]),
/// located by Brent's method on the dense output to a few ulp of `t`; torque
/// drive breakpoints (steps, table corners, where a torque reaches or leaves
/// its limit: [`dpend_models::Drives::next_breakpoint`]) end segments too. A switching
/// function that is zero where its segment starts (a joint set slipping
/// from rest, a joint held exactly at its limit) belongs to the switch just
/// made: its next crossing, which a fast pivot drive can bring within the
/// first step, is bracketed on the step's dense output. With both joints
/// stuck nothing moves and the steps grow without limit, so the holding
/// torques, functions of time through the drives alone, are also searched
/// between step ends with a bound on their curvature. At a switch a
/// stopping joint's velocity is set to exactly zero and the next mode is
/// chosen by [`decide`]; a stepper restarts from there with the previous
/// step-size proposal. A run that switches more than 16 times at one instant
/// fails with [`HybridError::Stalled`] rather than loop.
///
/// # Errors
/// A non-finite start or span, bad options, an integrator failure, a stall,
/// or more than `max_switches` switches.
pub fn run(
    model: &HybridPendulum,
    t0: f64,
    x0: State,
    t_end: f64,
    output: &Output,
    opts: &Options,
    mut sink: impl FnMut(&Record) -> ControlFlow<()>,
) -> Result<Report, HybridError> {
    for (field, v) in [("t0", t0), ("t_end", t_end)] {
        if !v.is_finite() {
            return Err(HybridError::Invalid {
                field,
                value: v,
                allowed: "must be finite",
            });
        }
    }
    if t_end < t0 {
        return Err(HybridError::Invalid {
            field: "t_end",
            value: t_end,
            allowed: "must not be before the start (runs go forward in time)",
        });
    }
    if let Some(v) = x0.iter().find(|v| !v.is_finite()) {
        return Err(HybridError::Invalid {
            field: "initial state",
            value: *v,
            allowed: "every component must be finite",
        });
    }
    if let Output::Every(dt) = output {
        if !(dt.is_finite() && *dt > 0.0) {
            return Err(HybridError::Invalid {
                field: "dt",
                value: *dt,
                allowed: "output spacing must be finite and > 0",
            });
        }
    }
    let mut sched = Schedule {
        out: output,
        t_end,
        k: 0,
        done_end: false,
        grid: match output {
            Output::Every(dt) => Some(Grid::new(t0, *dt, 1.0)),
            _ => None,
        },
    };
    let mut t = t0;
    let mut x = x0;
    let mut mode = decide(model, t, &x, [None, None]);
    let mut report = Report {
        t,
        x,
        mode,
        switches: [0, 0],
        segments: 0,
        stats: Stats::default(),
        interrupted: false,
    };
    // Samples at t0.
    let mut interrupted = false;
    if matches!(output, Output::Steps) || (t0 == t_end && matches!(output, Output::End)) {
        interrupted |= sink(&Record::Sample(Sample { t, x, mode })).is_break();
    }
    while let Some(ts) = sched.peek() {
        if ts != t0 || interrupted {
            break;
        }
        interrupted |= sink(&Record::Sample(Sample { t, x, mode })).is_break();
        sched.advance();
    }
    let mut h_next: Option<f64> = None;
    let mut same_instant = (t, 0u32);
    let mut total_switches = 0u64;
    while t < t_end && !interrupted {
        let seg_end = model
            .drives()
            .next_breakpoint(t)
            .filter(|&b| b < t_end)
            .unwrap_or(t_end);
        let mut o: Dopri5Options<STATE_LEN> = match opts.method {
            Method::Dopri5 => Dopri5Options::with_tol(opts.rtol, opts.atol)?,
            Method::Dop853 => dop853::default_options(opts.rtol, opts.atol)?,
        };
        o.h_max = opts.h_max;
        o.max_steps = opts
            .max_steps
            .saturating_sub(report.stats.n_attempt())
            .max(1);
        o.h0 = h_next.map(|h| h.min(seg_end - t));
        let m = mode;
        let sys = move |tt: f64, xx: &State| model.rhs(tt, xx, m);
        let (end, seg_stats, proposal) = match opts.method {
            Method::Dopri5 => {
                let mut st = Dopri5::new(sys, t, x, seg_end, o)?;
                let r = segment(model, &mut st, mode, &mut sched, &mut sink)?;
                (r, st.stats(), st.proposed_step())
            }
            Method::Dop853 => {
                let mut st = Dop853::new(sys, t, x, seg_end, o)?;
                let r = segment(model, &mut st, mode, &mut sched, &mut sink)?;
                (r, st.stats(), st.proposed_step())
            }
        };
        report.segments += 1;
        report.stats.n_eval += seg_stats.n_eval;
        report.stats.n_accept += seg_stats.n_accept;
        report.stats.n_reject += seg_stats.n_reject;
        h_next = proposal;
        let (t_new, x_new, kind) = end;
        t = t_new;
        x = x_new;
        let forced = match kind {
            SegmentEnd::Interrupted => {
                interrupted = true;
                break;
            }
            SegmentEnd::Boundary => [None, None],
            SegmentEnd::Event(j) => {
                if mode[j].is_stuck() {
                    let lam = model.eval(t, &x, mode).constraint[j];
                    // Released, the joint moves against the torque that held it.
                    let mut f = [None, None];
                    f[j] = Some(-lam);
                    f
                } else {
                    x[2 + j] = 0.0;
                    [None, None]
                }
            }
        };
        if t >= t_end {
            break;
        }
        let new_mode = decide(model, t, &x, forced);
        for j in 0..2 {
            if new_mode[j] != mode[j] {
                report.switches[j] += 1;
                total_switches += 1;
                let sw = Switch {
                    t,
                    joint: HybridPendulum::joint(j),
                    from: mode[j],
                    to: new_mode[j],
                };
                if sink(&Record::Switch(sw)).is_break() {
                    interrupted = true;
                }
            }
        }
        if total_switches > opts.max_switches {
            return Err(HybridError::TooManySwitches {
                t,
                max: opts.max_switches,
            });
        }
        if t == same_instant.0 {
            same_instant.1 += 1;
            if same_instant.1 > 16 {
                return Err(HybridError::Stalled {
                    t,
                    count: same_instant.1,
                });
            }
        } else {
            same_instant = (t, 1);
        }
        mode = new_mode;
    }
    report.t = t;
    report.x = x;
    report.mode = mode;
    report.interrupted = interrupted;
    Ok(report)
}

/// Integrate one mode until its end, an event or an interruption; returns
/// the final time, state and why it ended.
fn segment<St: Stepper<STATE_LEN>>(
    model: &HybridPendulum,
    st: &mut St,
    mode: Mode,
    sched: &mut Schedule<'_>,
    sink: &mut impl FnMut(&Record) -> ControlFlow<()>,
) -> Result<(f64, State, SegmentEnd), HybridError> {
    let sw = |t: f64, x: &State, j: usize| model.switching_function(t, x, mode, j);
    let t_start = st.t();
    let curvature = model.stuck_curvature_bound(mode);
    let mut g_prev = [sw(st.t(), st.y(), 0), sw(st.t(), st.y(), 1)];
    while !st.finished() {
        st.step()?;
        let (ta, tb) = (st.t_prev(), st.t());
        let mut hit: Option<(f64, usize)> = None;
        for j in 0..2 {
            let (Some(g0), Some(g1)) = (g_prev[j], sw(tb, st.y(), j)) else {
                continue;
            };
            g_prev[j] = Some(g1);
            let xtol = 4.0 * f64::EPSILON * ta.abs().max(tb.abs());
            let mut f = |tt: f64| sw(tt, &st.dense(tt), j).unwrap_or(0.0);
            let bracket = match curvature {
                // Both stuck: the interior of the step too.
                Some(l2) if g0 >= 0.0 => Dips {
                    l2: l2[j],
                    slack: DIP_SLACK * model.friction().joints[j].breakaway(),
                    floor: xtol,
                }
                .first_negative(&mut f, (ta, g0), (tb, g1)),
                _ if g0 >= 0.0 && g1 < 0.0 => Some(if g0 == 0.0 && ta == t_start {
                    // Zero where the segment starts: that is the switch just
                    // decided (a joint leaving rest, a joint held exactly at
                    // its limit), not the next one.
                    leave_zero(&mut f, ta, tb, g1)
                } else {
                    (ta, tb, g0, g1)
                }),
                _ => None,
            };
            if let Some((a, b, fa, fb)) = bracket {
                let tr = brent(f, a, b, fa, fb, xtol);
                if hit.map_or(true, |(th, _)| tr < th) {
                    hit = Some((tr, j));
                }
            }
        }
        let t_stop = hit.map_or(tb, |h| h.0);
        // Samples on (ta, t_stop].
        while let Some(ts) = sched.peek() {
            if ts > t_stop {
                break;
            }
            let x = if ts == tb { *st.y() } else { st.dense(ts) };
            sched.advance();
            if sink(&Record::Sample(Sample { t: ts, x, mode })).is_break() {
                if ts != st.t() {
                    st.truncate(ts);
                }
                return Ok((st.t(), *st.y(), SegmentEnd::Interrupted));
            }
        }
        if matches!(sched.out, Output::Steps) {
            let x = if t_stop == tb {
                *st.y()
            } else {
                st.dense(t_stop)
            };
            if sink(&Record::Sample(Sample { t: t_stop, x, mode })).is_break() {
                st.truncate(t_stop);
                return Ok((st.t(), *st.y(), SegmentEnd::Interrupted));
            }
        }
        if let Some((tr, j)) = hit {
            if tr != tb {
                st.truncate(tr);
            }
            return Ok((st.t(), *st.y(), SegmentEnd::Event(j)));
        }
    }
    if matches!(sched.out, Output::End) && st.t() >= sched.t_end {
        let _ = sink(&Record::Sample(Sample {
            t: st.t(),
            x: *st.y(),
            mode,
        }));
    }
    Ok((st.t(), *st.y(), SegmentEnd::Boundary))
}

/// Between step ends, a holding torque is looked for only where it may
/// exceed the breakaway limit by more than this fraction of the limit.
const DIP_SLACK: f64 = 1e-12;

/// The search for a dip of a smooth function `g` below zero between two
/// points where it is not negative, given a bound `l2` on `|g''|`.
///
/// Depth-first bisection, left half first: on an interval of width `w`, `g`
/// lies above the smaller of its end values less `l2 w² / 8`, so an interval
/// where that lower bound is above `−slack` is not looked into further: a
/// dip below zero shallower than `slack` may go unseen (near a tangency `g`
/// is zero to rounding over a stretch, where bisection without a slack
/// would not end). A negative value at a step end is always a crossing.
/// The search descends to a bracket `floor` wide around the first sign
/// change it finds.
///
/// For the switching function `breakaway − |λ|` of a stuck joint the bound
/// of `|λ̈|` serves: where `λ` changes sign `|λ|` has a kink, but that kink
/// is a maximum of `g`, above the chord.
struct Dips {
    l2: f64,
    slack: f64,
    floor: f64,
}

impl Dips {
    /// A bracket `(a, b, g(a), g(b))` of the first point of `[a, b]` where
    /// `g` is negative, given `(a, g(a))` with `g(a) >= 0` and `(b, g(b))`;
    /// `None` if none is found.
    fn first_negative(
        &self,
        g: &mut impl FnMut(f64) -> f64,
        (a, ga): (f64, f64),
        (b, gb): (f64, f64),
    ) -> Option<(f64, f64, f64, f64)> {
        let w = b - a;
        if gb >= 0.0 && ga.min(gb) - self.l2 * w * w / 8.0 > -self.slack {
            return None;
        }
        let m = a + 0.5 * w;
        if w <= self.floor || m <= a || m >= b {
            return (gb < 0.0).then_some((a, b, ga, gb));
        }
        let gm = g(m);
        if gm < 0.0 {
            return self.first_negative(g, (a, ga), (m, gm));
        }
        // g(m) >= 0: a first sign change on [a, m] or else on [m, b].
        self.first_negative(g, (a, ga), (m, gm))
            .or_else(|| self.first_negative(g, (m, gm), (b, gb)))
    }
}

/// A bracket `(a, b, g(a), g(b))` of the first crossing of `g` from
/// positive to non-positive on `(ta, tb]`, for a switching function that is
/// exactly zero at `ta`, the start of a segment, and negative (`g_tb`) at `tb`.
///
/// The mode was chosen so that `g` rises from that zero: a joint starting to
/// slip from rest accelerates in the sense of its slip, so `sign · v` grows
/// like `sign · v̇ (t − ta)`. Within one step it can still fall back through
/// zero — a fast pivot drive reverses a joint in microseconds, long before
/// an accurate step ends — and that later crossing is the next switch. It is
/// bracketed on the dyadic points `ta + (tb − ta) 2⁻ᵏ`, smallest first. If
/// `g` is not positive at the smallest of them, the mode does not leave the
/// zero as decided and the switch is at `ta` itself (`a = b = ta`).
fn leave_zero(g: &mut impl FnMut(f64) -> f64, ta: f64, tb: f64, g_tb: f64) -> (f64, f64, f64, f64) {
    let h = tb - ta;
    let mut points: Vec<f64> = (1..=60)
        .rev()
        .map(|k| ta + h * 0.5f64.powi(k))
        .filter(|&s| s > ta && s < tb)
        .collect();
    points.dedup();
    let mut last_positive: Option<(f64, f64)> = None;
    for s in points {
        let gs = g(s);
        match last_positive {
            None if gs <= 0.0 => return (ta, ta, 0.0, 0.0),
            Some((a, ga)) if gs <= 0.0 => return (a, s, ga, gs),
            _ => last_positive = Some((s, gs)),
        }
    }
    match last_positive {
        Some((a, ga)) => (a, tb, ga, g_tb),
        None => (ta, ta, 0.0, 0.0),
    }
}

/// [`run`] collecting every record.
///
/// # Errors
/// As [`run`].
pub fn solve(
    model: &HybridPendulum,
    t0: f64,
    x0: State,
    t_end: f64,
    output: &Output,
    opts: &Options,
) -> Result<(Vec<Sample>, Vec<Switch>, Report), HybridError> {
    let (mut s, mut w) = (Vec::new(), Vec::new());
    let rep = run(model, t0, x0, t_end, output, opts, |r| {
        match r {
            Record::Sample(x) => s.push(*x),
            Record::Switch(x) => w.push(*x),
        }
        ControlFlow::Continue(())
    })?;
    Ok((s, w, rep))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::{leave_zero, Dips};

    fn dips(l2: f64) -> Dips {
        Dips {
            l2,
            slack: 1e-12,
            floor: 1e-15,
        }
    }

    #[test]
    fn a_dip_between_the_ends_is_found_and_its_first_crossing_bracketed() {
        // (t − 1)² − 1e-6 on [0, 3]: positive at both ends, below zero on
        // (0.999, 1.001).
        let mut n = 0;
        let mut g = |t: f64| {
            n += 1;
            (t - 1.0) * (t - 1.0) - 1e-6
        };
        let (g0, g3) = (g(0.0), g(3.0));
        let (a, b, ga, gb) = dips(2.0)
            .first_negative(&mut g, (0.0, g0), (3.0, g3))
            .unwrap();
        assert!(ga >= 0.0 && gb < 0.0 && a <= 0.999 && 0.999 <= b, "{a} {b}");
        assert!(b - a <= 1e-15, "{a} {b}");
        // Two dips, (t − 1)² (t − 2)² − 1e-8 (|g''| <= 26 on [0, 3]): the first.
        let mut g = |t: f64| ((t - 1.0) * (t - 2.0)).powi(2) - 1e-8;
        let (g0, g3) = (g(0.0), g(3.0));
        let (a, b, _, _) = dips(26.0)
            .first_negative(&mut g, (0.0, g0), (3.0, g3))
            .unwrap();
        assert!((a - (1.0 - 1e-4)).abs() < 1e-6 && b < 1.0, "{a} {b}");
        // A negative end: the first crossing is still the first dip's.
        let g1 = g(1.0);
        assert!(g1 < 0.0);
        let (a, _, _, _) = dips(26.0)
            .first_negative(&mut g, (0.0, g0), (1.0, g1))
            .unwrap();
        assert!((a - (1.0 - 1e-4)).abs() < 1e-6, "{a}");
        assert!(n > 0);
    }

    #[test]
    fn a_tangency_or_no_dip_ends_quickly_without_a_crossing() {
        let mut n = 0;
        let mut g = |t: f64| {
            n += 1;
            1.0 - (std::f64::consts::PI * t).sin().abs()
        };
        let (g0, g9) = (g(0.0), g(9.75));
        // Tangent to zero at t = 0.5, 1.5, ...: no dip below −slack.
        let r = dips(std::f64::consts::PI.powi(2)).first_negative(&mut g, (0.0, g0), (9.75, g9));
        assert!(r.is_none(), "{r:?}");
        eprintln!("tangency: {n} evaluations");
        assert!(n < 20_000, "{n} evaluations");
        // Far from zero: no bisection at all.
        let mut m = 0;
        let mut h = |t: f64| {
            m += 1;
            2.0 + t.sin()
        };
        assert!(dips(1.0)
            .first_negative(&mut h, (0.0, 2.0), (1.0, 2.0 + 1f64.sin()))
            .is_none());
        assert_eq!(m, 0);
    }

    #[test]
    fn leaving_zero_brackets_the_next_crossing_not_the_start() {
        // t (1e-3 − t) on [0, 1]: zero at the start, rising, back at 1e-3.
        let mut g = |t: f64| t * (1e-3 - t);
        let g1 = g(1.0);
        let (a, b, ga, gb) = leave_zero(&mut g, 0.0, 1.0, g1);
        assert!(
            a > 0.0 && ga > 0.0 && gb <= 0.0 && a < 1e-3 && 1e-3 <= b,
            "{a} {b}"
        );
        // Falling from the start: the crossing is the start itself.
        let mut g = |t: f64| -t;
        assert_eq!(leave_zero(&mut g, 0.0, 1.0, -1.0), (0.0, 0.0, 0.0, 0.0));
        // Away from t = 0 too (the points are not rounded to the start).
        let mut g = |t: f64| (t - 5.0) * (5.0 + 1e-6 - t);
        let g1 = g(5.001);
        let (a, b, _, _) = leave_zero(&mut g, 5.0, 5.001, g1);
        assert!(a > 5.0 && a < 5.0 + 1e-6 && 5.0 + 1e-6 <= b, "{a} {b}");
    }
}
