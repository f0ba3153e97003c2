//! Driving a [`Stepper`]: output at requested times from dense output, event
//! location, and streaming to a consumer.
//!
//! [`integrate`] streams every [`Record`] (samples and events, in time order)
//! to a callback and keeps nothing, so a run of 10⁸ steps needs constant
//! memory; [`integrate_until`] lets the consumer stop the run. [`solve`] is
//! the same loop collecting a [`Solution`].

use std::ops::ControlFlow;

use crate::{
    error::OdeError,
    event::{brent, Event, EventHit},
    grid::Grid,
    stats::Stats,
    stepper::{StepStatus, Stepper},
};

/// Which samples a run emits.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// The initial point and the end of every accepted step.
    Steps,
    /// `t0, t0 + dt, t0 + 2 dt, ...` (each computed as `t0 + k dt`, never by
    /// accumulation) and `t_end`, from the dense output. `dt > 0`.
    Every(f64),
    /// These times, from the dense output; they must be monotone in the
    /// direction of integration and inside the span.
    At(Vec<f64>),
    /// The final point only.
    End,
}

/// One item of the stream a run produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record<const N: usize> {
    /// The solution at time `t`.
    Sample {
        /// Time.
        t: f64,
        /// State.
        y: [f64; N],
    },
    /// An event was located.
    Event(EventHit<N>),
}

impl<const N: usize> Record<N> {
    /// The record's time.
    pub fn t(&self) -> f64 {
        match self {
            Record::Sample { t, .. } => *t,
            Record::Event(h) => h.t,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunReport<const N: usize> {
    /// Work done.
    pub stats: Stats,
    /// Final time (`t_end`, or the time of a terminal event).
    pub t: f64,
    /// Final state.
    pub y: [f64; N],
    /// Index of the terminal event that stopped the run, if any.
    pub stopped_by: Option<usize>,
    /// True when the consumer stopped the run ([`integrate_until`]).
    pub interrupted: bool,
}

/// A whole solution: samples, events, and the run's report.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution<const N: usize> {
    /// Sample times.
    pub t: Vec<f64>,
    /// Sample states.
    pub y: Vec<[f64; N]>,
    /// Located events in time order.
    pub events: Vec<EventHit<N>>,
    /// Work and final state.
    pub report: RunReport<N>,
}

fn check_output(out: &Output, t0: f64, t_end: f64) -> Result<(), OdeError> {
    let dir = if t_end >= t0 { 1.0 } else { -1.0 };
    match out {
        Output::Every(dt) if !(dt.is_finite() && *dt > 0.0) => Err(OdeError::InvalidOption {
            field: "dt",
            value: crate::Num(*dt).to_string(),
            allowed: "output spacing must be finite and > 0",
        }),
        Output::At(ts) => {
            let lo = t0.min(t_end);
            let hi = t0.max(t_end);
            for (i, &t) in ts.iter().enumerate() {
                if !(t >= lo && t <= hi) {
                    return Err(OdeError::InvalidOption {
                        field: "output times",
                        value: crate::Num(t).to_string(),
                        allowed: "must lie inside [t0, t_end]",
                    });
                }
                if i > 0 && (t - ts[i - 1]) * dir < 0.0 {
                    return Err(OdeError::InvalidOption {
                        field: "output times",
                        value: crate::Num(t).to_string(),
                        allowed: "must be monotone in the direction of integration",
                    });
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Output times in order, generated lazily.
struct Schedule<'o> {
    out: &'o Output,
    t_end: f64,
    dir: f64,
    k: usize,
    done_end: bool,
    /// The times of [`Output::Every`].
    grid: Option<Grid>,
}

impl Schedule<'_> {
    /// Next output time, without consuming it.
    fn peek(&self) -> Option<f64> {
        match self.out {
            Output::Steps | Output::End => None,
            Output::At(ts) => ts.get(self.k).copied(),
            Output::Every(_) => {
                let t = self.every(self.k);
                if (t - self.t_end) * self.dir < 0.0 {
                    Some(t)
                } else if !self.done_end {
                    Some(self.t_end)
                } else {
                    None
                }
            }
        }
    }

    /// The `k`-th time of [`Output::Every`]: exact to its decimal step.
    fn every(&self, k: usize) -> f64 {
        self.grid.map_or(f64::NAN, |g| g.at(k as u64))
    }

    fn advance(&mut self) {
        if let Output::Every(_) = self.out {
            let t = self.every(self.k);
            if (t - self.t_end) * self.dir >= 0.0 {
                self.done_end = true;
            }
        }
        self.k += 1;
    }
}

/// Integrate to the end (or a terminal event), streaming records to `sink`.
///
/// Samples come from the dense output at the requested times; events are
/// located on it with [`brent`]; within a step records are emitted in time
/// order. On error, `sink` has seen every record up to the last good step.
///
/// # Errors
/// Invalid output times, or whatever the stepper reports (with its time).
pub fn integrate<St, const N: usize>(
    stepper: &mut St,
    output: &Output,
    events: &[Event<'_, N>],
    mut sink: impl FnMut(&Record<N>),
) -> Result<RunReport<N>, OdeError>
where
    St: Stepper<N>,
{
    integrate_until(stepper, output, events, |r| {
        sink(r);
        ControlFlow::Continue(())
    })
}

/// [`integrate`] with a consumer that can stop the run: when `sink` returns
/// [`ControlFlow::Break`], the run ends at that record's time (the stepper is
/// truncated there) and the report says `interrupted`.
///
/// # Errors
/// As [`integrate`].
pub fn integrate_until<St, const N: usize>(
    stepper: &mut St,
    output: &Output,
    events: &[Event<'_, N>],
    mut sink: impl FnMut(&Record<N>) -> ControlFlow<()>,
) -> Result<RunReport<N>, OdeError>
where
    St: Stepper<N>,
{
    let t0 = stepper.t();
    let t_end = stepper.t_end();
    check_output(output, t0, t_end)?;
    let dir = if t_end >= t0 { 1.0 } else { -1.0 };
    let mut sched = Schedule {
        out: output,
        t_end,
        dir,
        k: 0,
        done_end: false,
        grid: match output {
            Output::Every(dt) => Some(Grid::new(t0, *dt, dir)),
            _ => None,
        },
    };
    let mut g_prev: Vec<f64> = events.iter().map(|e| e.eval(t0, stepper.y())).collect();
    let mut pending: Vec<Record<N>> = Vec::new();

    // Samples at t0.
    let mut interrupted = false;
    let y0 = *stepper.y();
    if matches!(output, Output::Steps) {
        interrupted |= sink(&Record::Sample { t: t0, y: y0 }).is_break();
    }
    while let Some(t) = sched.peek() {
        if t != t0 || interrupted {
            break;
        }
        interrupted |= sink(&Record::Sample { t, y: y0 }).is_break();
        sched.advance();
    }
    if stepper.finished() && matches!(output, Output::End) && !interrupted {
        interrupted |= sink(&Record::Sample { t: t0, y: y0 }).is_break();
    }

    let mut stopped_by = None;
    while !stepper.finished() && !interrupted {
        let status = stepper.step()?;
        let (ta, tb) = (stepper.t_prev(), stepper.t());
        pending.clear();
        // Events on this step.
        for (i, ev) in events.iter().enumerate() {
            let g1 = ev.eval(tb, stepper.y());
            if let Some(rising) = ev.crossing(g_prev[i], g1) {
                let st = &*stepper;
                let xtol = 4.0 * f64::EPSILON * ta.abs().max(tb.abs());
                let tr = brent(|t| ev.eval(t, &st.dense(t)), ta, tb, g_prev[i], g1, xtol);
                let y = if tr == tb { *st.y() } else { st.dense(tr) };
                pending.push(Record::Event(EventHit {
                    index: i,
                    t: tr,
                    y,
                    rising,
                    terminal: ev.terminal,
                }));
            }
            g_prev[i] = g1;
        }
        // The earliest terminal event ends the run; later records are dropped.
        let mut t_stop = tb;
        for r in &pending {
            if let Record::Event(h) = r {
                if h.terminal && (stopped_by.is_none() || (h.t - t_stop) * dir < 0.0) {
                    t_stop = h.t;
                    stopped_by = Some(h.index);
                }
            }
        }
        if let Some(i) = stopped_by {
            pending.retain(|r| (r.t() - t_stop) * dir <= 0.0);
            for r in pending.iter_mut() {
                if let Record::Event(h) = r {
                    h.terminal = h.index == i && h.t == t_stop;
                }
            }
        }
        // Samples on (ta, t_stop].
        while let Some(t) = sched.peek() {
            if (t - t_stop) * dir > 0.0 {
                break;
            }
            let y = if t == tb {
                *stepper.y()
            } else {
                stepper.dense(t)
            };
            pending.push(Record::Sample { t, y });
            sched.advance();
        }
        if stopped_by.is_some() {
            stepper.truncate(t_stop);
        }
        let stop_now = stopped_by.is_some() || status == StepStatus::Finished || stepper.finished();
        if matches!(output, Output::Steps) || (stop_now && matches!(output, Output::End)) {
            // The end of the step (or the stopping point).
            pending.push(Record::Sample {
                t: stepper.t(),
                y: *stepper.y(),
            });
        }
        pending.sort_by(|a, b| ((a.t() - b.t()) * dir).total_cmp(&0.0));
        for r in &pending {
            if sink(r).is_break() {
                interrupted = true;
                // A terminal event after the interruption did not happen.
                if (r.t() - t_stop) * dir < 0.0 {
                    stopped_by = None;
                }
                if r.t() != stepper.t() {
                    stepper.truncate(r.t());
                }
                break;
            }
        }
        if stop_now || interrupted {
            break;
        }
    }
    Ok(RunReport {
        stats: stepper.stats(),
        t: stepper.t(),
        y: *stepper.y(),
        stopped_by,
        interrupted,
    })
}

/// [`integrate`], collecting everything into a [`Solution`].
///
/// # Errors
/// As [`integrate`].
pub fn solve<St, const N: usize>(
    stepper: &mut St,
    output: &Output,
    events: &[Event<'_, N>],
) -> Result<Solution<N>, OdeError>
where
    St: Stepper<N>,
{
    let (mut t, mut y, mut hits) = (Vec::new(), Vec::new(), Vec::new());
    let report = integrate(stepper, output, events, |r| match r {
        Record::Sample { t: ts, y: ys } => {
            t.push(*ts);
            y.push(*ys);
        }
        Record::Event(h) => hits.push(*h),
    })?;
    Ok(Solution {
        t,
        y,
        events: hits,
        report,
    })
}
