//! Drives: joint torque actuators and pivot motion.
//!
//! A joint torque acts like a friction torque (see [`crate::friction`] for
//! the signs): on the outer link, in the sense of positive relative
//! rotation. Frequencies are in hertz (cycles per second) and phases in
//! radians: a sine drive is `amplitude · sin(2π frequency t + phase)`.
//!
//! The pivot motion moves the support by `A sin(2π f t)` vertically or
//! horizontally. In the frame of the pivot (where the pendulum's angles live)
//! its acceleration `a_p` is a uniform inertial force `−m a_p` on every
//! mass element: vertically an effective gravity `g + ÿ_p`, horizontally a
//! sideways force. A fast vertical drive is the Kapitza pendulum.

use std::f64::consts::TAU;
use thiserror::Error;

/// A drive or table that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DriveError {
    /// A parameter is outside its allowed range.
    #[error("invalid drive parameter `{field}` = {}: {allowed}", dpend_ode::Num(*.value))]
    InvalidParameter {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A malformed torque table.
    #[error("torque table, line {line}: {message}")]
    Table {
        /// 1-based line of the text (0 for the table as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

fn finite(field: &'static str, v: f64) -> Result<f64, DriveError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DriveError::InvalidParameter {
            field,
            value: v,
            allowed: "must be a finite number",
        })
    }
}

fn non_negative(field: &'static str, v: f64) -> Result<f64, DriveError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(DriveError::InvalidParameter {
            field,
            value: v,
            allowed: "must be a finite number >= 0",
        })
    }
}

/// A piecewise-linear function of time from a table of `(t, value)` points,
/// constant beyond its ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    t: Vec<f64>,
    v: Vec<f64>,
}

impl Table {
    /// From points with strictly increasing, finite times and finite values.
    ///
    /// # Errors
    /// [`DriveError::Table`] for no points, a non-finite number or times
    /// that do not increase.
    pub fn new(points: &[(f64, f64)]) -> Result<Self, DriveError> {
        if points.is_empty() {
            return Err(DriveError::Table {
                line: 0,
                message: "no points".into(),
            });
        }
        for (k, &(t, v)) in points.iter().enumerate() {
            if !(t.is_finite() && v.is_finite()) {
                return Err(DriveError::Table {
                    line: k + 1,
                    message: format!("not a finite number: ({t}, {v})"),
                });
            }
            if k > 0 && t <= points[k - 1].0 {
                return Err(DriveError::Table {
                    line: k + 1,
                    message: format!(
                        "times must increase strictly ({t} after {})",
                        points[k - 1].0
                    ),
                });
            }
        }
        Ok(Self {
            t: points.iter().map(|p| p.0).collect(),
            v: points.iter().map(|p| p.1).collect(),
        })
    }

    /// From CSV text: two columns `t,torque` per line; blank lines and lines
    /// starting with `#` are skipped, and so is a first line that is not
    /// numeric (a header).
    ///
    /// ```
    /// use dpend_models::drive::Table;
    /// let t = Table::from_csv("t,torque\n0,0\n1,2\n")?;
    /// assert_eq!(t.value(0.5), 1.0);
    /// assert!(Table::from_csv("0,0\n0,1\n").is_err()); // times must increase
    /// # Ok::<(), dpend_models::drive::DriveError>(())
    /// ```
    ///
    /// # Errors
    /// [`DriveError::Table`] naming the line.
    pub fn from_csv(text: &str) -> Result<Self, DriveError> {
        let mut pts = Vec::new();
        let mut lines_of = Vec::new();
        let mut seen_data = false;
        for (k, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let parsed: Vec<Result<f64, _>> = cells.iter().map(|c| c.parse::<f64>()).collect();
            if !seen_data && parsed.iter().all(Result::is_err) {
                seen_data = true; // a header
                continue;
            }
            seen_data = true;
            if cells.len() != 2 {
                return Err(DriveError::Table {
                    line: k + 1,
                    message: format!("expected two columns `t,torque`, found {}", cells.len()),
                });
            }
            let mut num = [0.0; 2];
            for (i, p) in parsed.into_iter().enumerate() {
                num[i] = p.map_err(|_| DriveError::Table {
                    line: k + 1,
                    message: format!("not a number: `{}`", cells[i]),
                })?;
            }
            pts.push((num[0], num[1]));
            lines_of.push(k + 1);
        }
        Self::new(&pts).map_err(|e| match e {
            DriveError::Table { line, message } if line > 0 => DriveError::Table {
                line: lines_of[line - 1],
                message,
            },
            e => e,
        })
    }

    /// The value at `t` (linear between points, constant outside).
    pub fn value(&self, t: f64) -> f64 {
        let n = self.t.len();
        if t <= self.t[0] {
            return self.v[0];
        }
        if t >= self.t[n - 1] {
            return self.v[n - 1];
        }
        let k = self.t.partition_point(|&x| x <= t); // t[k-1] <= t < t[k]
        let (t0, t1, v0, v1) = (self.t[k - 1], self.t[k], self.v[k - 1], self.v[k]);
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }

    /// The table's times (where the slope changes).
    pub fn times(&self) -> &[f64] {
        &self.t
    }
}

/// A joint torque actuator, N m.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum TorqueDrive {
    /// No torque.
    #[default]
    None,
    /// A constant torque.
    Constant(f64),
    /// `amplitude · sin(2π frequency t + phase)`.
    Sine {
        /// N m.
        amplitude: f64,
        /// Hz.
        frequency: f64,
        /// rad.
        phase: f64,
    },
    /// `before` until `time`, `after` from then on.
    Step {
        /// Switching time, s.
        time: f64,
        /// N m.
        before: f64,
        /// N m.
        after: f64,
    },
    /// Piecewise linear in time.
    Table(Table),
}

impl TorqueDrive {
    /// A checked sine drive.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] for a non-finite value or a negative
    /// frequency.
    pub fn sine(amplitude: f64, frequency: f64, phase: f64) -> Result<Self, DriveError> {
        Ok(TorqueDrive::Sine {
            amplitude: finite("amplitude", amplitude)?,
            frequency: non_negative("frequency", frequency)?,
            phase: finite("phase", phase)?,
        })
    }

    /// A checked constant drive.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] for a non-finite torque.
    pub fn constant(torque: f64) -> Result<Self, DriveError> {
        Ok(TorqueDrive::Constant(finite("torque", torque)?))
    }

    /// A checked step.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] for a non-finite value.
    pub fn step(time: f64, before: f64, after: f64) -> Result<Self, DriveError> {
        Ok(TorqueDrive::Step {
            time: finite("time", time)?,
            before: finite("before", before)?,
            after: finite("after", after)?,
        })
    }

    /// Check a drive built directly from the enum.
    ///
    /// # Errors
    /// As the constructors.
    pub fn validate(&self) -> Result<(), DriveError> {
        match *self {
            TorqueDrive::None | TorqueDrive::Table(_) => Ok(()),
            TorqueDrive::Constant(c) => finite("torque", c).map(|_| ()),
            TorqueDrive::Sine {
                amplitude,
                frequency,
                phase,
            } => Self::sine(amplitude, frequency, phase).map(|_| ()),
            TorqueDrive::Step {
                time,
                before,
                after,
            } => Self::step(time, before, after).map(|_| ()),
        }
    }

    /// The torque at time `t`.
    #[inline]
    pub fn torque(&self, t: f64) -> f64 {
        match self {
            TorqueDrive::None => 0.0,
            TorqueDrive::Constant(c) => *c,
            TorqueDrive::Sine {
                amplitude,
                frequency,
                phase,
            } => amplitude * (TAU * frequency * t + phase).sin(),
            TorqueDrive::Step {
                time,
                before,
                after,
            } => {
                if t < *time {
                    *before
                } else {
                    *after
                }
            }
            TorqueDrive::Table(tab) => tab.value(t),
        }
    }

    /// Times where the torque or its slope jumps (an integrator should stop
    /// there rather than step across).
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            TorqueDrive::Step { time, .. } => vec![*time],
            TorqueDrive::Table(tab) => tab.times().to_vec(),
            _ => Vec::new(),
        }
    }

    /// True unless the drive is [`TorqueDrive::None`].
    pub fn is_active(&self) -> bool {
        !matches!(self, TorqueDrive::None)
    }
}

/// Motion of the support (the shoulder pivot).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum PivotMotion {
    /// A fixed pivot.
    #[default]
    Fixed,
    /// `y_p = amplitude · sin(2π frequency t)` (y up).
    Vertical {
        /// m.
        amplitude: f64,
        /// Hz.
        frequency: f64,
    },
    /// `x_p = amplitude · sin(2π frequency t)`.
    Horizontal {
        /// m.
        amplitude: f64,
        /// Hz.
        frequency: f64,
    },
}

impl PivotMotion {
    /// A checked vertical motion.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] for a negative or non-finite value.
    pub fn vertical(amplitude: f64, frequency: f64) -> Result<Self, DriveError> {
        Ok(PivotMotion::Vertical {
            amplitude: non_negative("pivot.amplitude", amplitude)?,
            frequency: non_negative("pivot.frequency", frequency)?,
        })
    }

    /// A checked horizontal motion.
    ///
    /// # Errors
    /// As [`PivotMotion::vertical`].
    pub fn horizontal(amplitude: f64, frequency: f64) -> Result<Self, DriveError> {
        Ok(PivotMotion::Horizontal {
            amplitude: non_negative("pivot.amplitude", amplitude)?,
            frequency: non_negative("pivot.frequency", frequency)?,
        })
    }

    fn parts(&self) -> Option<(f64, f64, bool)> {
        match *self {
            PivotMotion::Fixed => None,
            PivotMotion::Vertical {
                amplitude,
                frequency,
            } => Some((amplitude, TAU * frequency, true)),
            PivotMotion::Horizontal {
                amplitude,
                frequency,
            } => Some((amplitude, TAU * frequency, false)),
        }
    }

    fn vector(&self, f: impl Fn(f64, f64) -> f64) -> [f64; 2] {
        match self.parts() {
            None => [0.0, 0.0],
            Some((a, w, vertical)) => {
                let s = f(a, w);
                if vertical {
                    [0.0, s]
                } else {
                    [s, 0.0]
                }
            }
        }
    }

    /// Pivot position `[x, y]` at `t`, m.
    pub fn position(&self, t: f64) -> [f64; 2] {
        self.vector(|a, w| a * (w * t).sin())
    }
    /// Pivot velocity, m/s.
    pub fn velocity(&self, t: f64) -> [f64; 2] {
        self.vector(|a, w| a * w * (w * t).cos())
    }
    /// Pivot acceleration, m/s².
    #[inline]
    pub fn acceleration(&self, t: f64) -> [f64; 2] {
        self.vector(|a, w| -a * w * w * (w * t).sin())
    }
    /// True unless fixed.
    pub fn is_moving(&self) -> bool {
        self.parts().is_some_and(|(a, w, _)| a != 0.0 && w != 0.0)
    }
}

/// All drives of a run.
///
/// *Torque limits.* Each joint's drive torque is clipped to `±limits[j]`
/// (N m), as a motor saturates: `limits` are the rig's `tl1`, `tl2`
/// (`RigParams::torque_limits`), infinite (no limit) by default. A clipped
/// torque is continuous with a kink where it reaches its limit; those
/// instants are breakpoints ([`Drives::next_breakpoint`]) so that an
/// integrator stops there rather than steps across.
#[derive(Debug, Clone, PartialEq)]
pub struct Drives {
    /// Torque at the shoulder then the elbow.
    pub torque: [TorqueDrive; 2],
    /// The support's motion.
    pub pivot: PivotMotion,
    /// The largest |torque| of the shoulder then the elbow drive, N m
    /// (> 0; infinite for none, the default).
    pub limits: [f64; 2],
}

impl Default for Drives {
    fn default() -> Self {
        Self {
            torque: [TorqueDrive::None, TorqueDrive::None],
            pivot: PivotMotion::Fixed,
            limits: [f64::INFINITY; 2],
        }
    }
}

/// `v` clipped to `±limit` (`v` itself for an infinite or NaN limit; no
/// panic for any input).
#[inline(always)]
fn clip(v: f64, limit: f64) -> f64 {
    if v > limit {
        limit
    } else if v < -limit {
        -limit
    } else {
        v
    }
}

impl Drives {
    /// The same drives with the torque limits `[shoulder, elbow]`, N m.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] naming `torque_limit.shoulder` or
    /// `torque_limit.elbow` unless it is > 0 (infinite for none).
    pub fn with_limits(self, limits: [f64; 2]) -> Result<Self, DriveError> {
        let d = Self { limits, ..self };
        d.check_limits()?;
        Ok(d)
    }

    /// Check the torque limits (see [`Drives::with_limits`]).
    ///
    /// # Errors
    /// As [`Drives::with_limits`].
    pub fn check_limits(&self) -> Result<(), DriveError> {
        for (field, l) in [
            ("torque_limit.shoulder", self.limits[0]),
            ("torque_limit.elbow", self.limits[1]),
        ] {
            if l.is_nan() || l <= 0.0 {
                return Err(DriveError::InvalidParameter {
                    field,
                    value: l,
                    allowed: "must be a number > 0 (inf for no limit)",
                });
            }
        }
        Ok(())
    }

    /// True when a joint's torque is limited (a finite limit).
    pub fn limited(&self) -> bool {
        self.limits.iter().any(|l| l.is_finite())
    }

    /// Drive torques `[τ1, τ2]` at `t`, each clipped to its limit.
    #[inline]
    pub fn torques(&self, t: f64) -> [f64; 2] {
        [
            clip(self.torque[0].torque(t), self.limits[0]),
            clip(self.torque[1].torque(t), self.limits[1]),
        ]
    }

    /// Every breakpoint of both torque drives, sorted, deduplicated: the
    /// drives' own (steps, table corners), without the instants where a
    /// torque reaches its limit (a clipped sine has infinitely many; see
    /// [`Drives::next_breakpoint`]).
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.torque.iter().flat_map(|d| d.breakpoints()).collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    /// The first breakpoint after `t`: where a drive torque or its slope
    /// jumps (a step, a table corner) or where a torque reaches or leaves
    /// its limit; `None` if there is none.
    ///
    /// ```
    /// use dpend_models::{Drives, TorqueDrive};
    /// // 2 sin(2π t) clipped to ±1: kinks where sin(2π t) = ±1/2.
    /// let d = Drives { torque: [TorqueDrive::sine(2.0, 1.0, 0.0)?, TorqueDrive::None], ..Drives::default() }
    ///     .with_limits([1.0, f64::INFINITY])?;
    /// let t = d.next_breakpoint(0.0).unwrap();
    /// assert!((t - 1.0 / 12.0).abs() < 1e-15);
    /// assert_eq!(d.torques(0.25), [1.0, 0.0]);
    /// # Ok::<(), dpend_models::DriveError>(())
    /// ```
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let a = self.torque[0].next_kink(t, self.limits[0]);
        let b = self.torque[1].next_kink(t, self.limits[1]);
        match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// True when anything is driven.
    pub fn any(&self) -> bool {
        self.torque.iter().any(TorqueDrive::is_active) || self.pivot.is_moving()
    }
}

impl TorqueDrive {
    /// The first instant after `t` where the torque clipped to `±limit` has
    /// a jump or a kink.
    fn next_kink(&self, t: f64, limit: f64) -> Option<f64> {
        // Instants closer to `t` than this are `t`'s own (a crossing found
        // again from a time rounded onto it).
        let after = |x: f64| x - t > 4.0 * f64::EPSILON * t.abs().max(1.0);
        match self {
            TorqueDrive::None | TorqueDrive::Constant(_) => None,
            TorqueDrive::Step { time, .. } => after(*time).then_some(*time),
            TorqueDrive::Sine {
                amplitude,
                frequency,
                phase,
            } => {
                let a = amplitude.abs();
                if !(limit.is_finite() && a > limit && *frequency > 0.0) {
                    return None;
                }
                let w = TAU * frequency;
                let alpha = (limit / a).asin();
                let u = w * t + phase;
                let pi = std::f64::consts::PI;
                let mut best = f64::INFINITY;
                for b in [alpha, pi - alpha, pi + alpha, TAU - alpha] {
                    let k = ((u - b) / TAU).ceil();
                    let mut tc = (b + TAU * k - phase) / w;
                    // Rounding may put the crossing at or before `t`: the
                    // next one is a period on (a bounded search: NaN ends it).
                    for _ in 0..3 {
                        if after(tc) {
                            break;
                        }
                        tc += TAU / w;
                    }
                    if after(tc) {
                        best = best.min(tc);
                    }
                }
                best.is_finite().then_some(best)
            }
            TorqueDrive::Table(tab) => {
                let (ts, vs) = (&tab.t, &tab.v);
                let k = ts.partition_point(|&x| x <= t);
                let corner = ts[k..].iter().copied().find(|&x| after(x));
                // A crossing of ±limit inside the piece [t_{k-1}, t_k] that holds t.
                let mut cross = None;
                if limit.is_finite() && k > 0 && k < ts.len() {
                    let (t0, t1, v0, v1) = (ts[k - 1], ts[k], vs[k - 1], vs[k]);
                    for level in [limit, -limit] {
                        if (v0 - level) * (v1 - level) < 0.0 {
                            let tc = t0 + (level - v0) * (t1 - t0) / (v1 - v0);
                            if after(tc) && tc < t1 {
                                cross = Some(cross.map_or(tc, |c: f64| c.min(tc)));
                            }
                        }
                    }
                }
                match (corner, cross) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn tables() {
        let t = Table::from_csv("# torque\nt, tau\n0, 1\n2, 3\n\n4, -1\n").unwrap();
        assert_eq!(t.value(-1.0), 1.0);
        assert_eq!(t.value(1.0), 2.0);
        assert_eq!(t.value(3.0), 1.0);
        assert_eq!(t.value(9.0), -1.0);
        let e = Table::from_csv("t,tau\n0,1\n1,x\n").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("`x`"),
            "{e}"
        );
        let e = Table::from_csv("0,1\n1,2,3\n").unwrap_err();
        assert!(e.to_string().contains("two columns"), "{e}");
        let e = Table::from_csv("0,1\n\n0,2\n").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("increase"),
            "{e}"
        );
        assert!(Table::from_csv("t,tau\n").is_err());
        assert!(Table::from_csv("0,NaN\n").is_err());
    }

    #[test]
    fn drives() {
        assert!(TorqueDrive::sine(1.0, -1.0, 0.0).is_err());
        assert!(TorqueDrive::constant(f64::NAN).is_err());
        assert!(PivotMotion::vertical(-0.1, 1.0).is_err());
        let d = TorqueDrive::sine(2.0, 0.25, 0.0).unwrap();
        assert!((d.torque(1.0) - 2.0).abs() < 1e-15);
        let s = TorqueDrive::step(1.0, 0.0, 5.0).unwrap();
        assert_eq!((s.torque(0.999), s.torque(1.0)), (0.0, 5.0));
        let p = PivotMotion::vertical(0.1, 1.0).unwrap();
        let a = p.acceleration(0.25);
        assert!((a[1] + 0.1 * TAU * TAU).abs() < 1e-12 && a[0] == 0.0);
    }

    /// The clipped torques and the instants where they reach or leave their
    /// limits, against the closed forms.
    #[test]
    fn torque_limits_clip_and_break() {
        let sine = TorqueDrive::sine(2.0, 0.5, 0.3).unwrap();
        let table = TorqueDrive::Table(Table::new(&[(0.0, 0.0), (1.0, 4.0), (3.0, -4.0)]).unwrap());
        let d = Drives {
            torque: [sine.clone(), table],
            ..Drives::default()
        }
        .with_limits([1.5, 1.0])
        .unwrap();
        // Every kink of the clipped sine in [0, 10): ωt + φ = asin(±3/4) + kπ.
        let w = TAU * 0.5;
        let alpha = (0.75f64).asin();
        let mut want: Vec<f64> = Vec::new();
        for k in -2..12 {
            let kp = k as f64 * std::f64::consts::PI;
            for b in [alpha + kp, -alpha + kp] {
                let t = (b - 0.3) / w;
                if t > 0.0 && t < 10.0 {
                    want.push(t);
                }
            }
        }
        // The table: its corners 1 and 3, and where 4t = 1, 4 - 4(t-1) = ±1.
        want.extend([1.0, 3.0, 0.25, 1.75, 2.25]);
        want.sort_by(f64::total_cmp);
        let mut got = Vec::new();
        let mut t = 0.0;
        while let Some(b) = d.next_breakpoint(t) {
            if b >= 10.0 {
                break;
            }
            got.push(b);
            t = b;
        }
        assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-14, "{g} vs {w}");
        }
        for t in [0.1, 0.7, 1.3, 2.0, 2.6, 5.0] {
            let [a, b] = d.torques(t);
            let raw = [sine.torque(t), d.torque[1].torque(t)];
            assert_eq!(a, raw[0].clamp(-1.5, 1.5));
            assert_eq!(b, raw[1].clamp(-1.0, 1.0));
        }
        // No limits: the drives as they are, and only their own breakpoints.
        let free = Drives {
            limits: [f64::INFINITY; 2],
            ..d.clone()
        };
        assert_eq!(free.torques(0.7)[0], sine.torque(0.7));
        assert_eq!(free.next_breakpoint(0.0), Some(1.0));
        assert_eq!(free.next_breakpoint(3.0), None);
        for bad in [0.0, -1.0, f64::NAN] {
            let e = d.clone().with_limits([1.0, bad]).unwrap_err().to_string();
            assert!(e.contains("torque_limit.elbow"), "{e}");
        }
        // A NaN limit set directly clips nothing and does not panic.
        let odd = Drives {
            limits: [f64::NAN; 2],
            ..d
        };
        assert_eq!(odd.torques(0.7)[0], sine.torque(0.7));
    }
}
