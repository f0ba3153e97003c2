//! Closed-loop simulation: a sampled controller on the pendulum, through
//! realistic actuators and sensors.
//!
//! At each sample instant `t_k = k / rate` the controller sees the state
//! measured with seeded Gaussian noise (angles and velocities); its torque
//! command is clipped to the motors' limits and reaches the joints `delay`
//! seconds later, held constant until the next command takes effect
//! (zero-order hold); with a time constant `T > 0` the applied torque
//! follows the command as a first-order lag, `τ̇ = (τ_cmd − τ)/T`, solved
//! exactly within each hold. Torque noise (seeded, per sample) is added at
//! the joints. Friction acts on the plant only — the controller's model is
//! whatever the controller was built with. With viscous friction and the
//! smooth Coulomb laws the plant is integrated with classic RK4 at
//! `substeps` steps per hold segment, every segment ending at the instants
//! where the applied torque changes, so no step straddles a jump.
//!
//! *The exact stick–slip plant.* With the exact law (a joint with a
//! breakaway torque) the plant is `dpend-hybrid`'s automaton instead: on
//! each piece between two instants where the applied torque jumps (a
//! sample, a delayed command landing) the torque is known in closed form —
//! the held command `τ_c` plus the sample's torque noise, or through the
//! motor's lag `τ(t) = τ_c + (τ(t0) − τ_c) e^{−(t − t0)/T}` — and is handed
//! to the automaton as its external joint torque
//! ([`dpend_hybrid::JointInput`]), which integrates that piece with Dopri5
//! (`tolerance`) and locates every stick and breakaway inside it as an
//! event, exactly as for an open-loop drive. At the piece's start the modes
//! of the joints at rest are decided afresh from the torque balance under
//! the new torque (a torque jump can break a stuck joint loose, or let a
//! stopped one stick). The lag's exponential is smooth inside a piece, so
//! nothing is approximated there: its curvature bound enters the search for
//! a breakaway between step ends while both joints are stuck.

use crate::controller::Controller;
use crate::lqr::ControlError;
use dpend_analysis::linearize::Input;
use dpend_hybrid::{decide, HybridError, HybridPendulum, JointInput, Mode, Record, State, Switch};
use dpend_models::{Drives, Friction, FrictionLaw, GeneralizedForces, Pendulum};
use dpend_ode::Output;
use dpend_ode::System;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::ops::ControlFlow;

/// The most samples one run may have (its [`Trace`] is held in memory).
pub const MAX_SAMPLES: usize = 2_000_000;

/// The most stick–slip mode switches one run may record (they are held in
/// its [`Trace`]).
pub const MAX_SWITCHES: usize = 2_000_000;

/// Measurement and actuation noise: standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Noise {
    /// On the measured angles, rad (>= 0).
    pub angle: f64,
    /// On the measured velocities, rad/s (>= 0).
    pub velocity: f64,
    /// On the applied torques, N m (>= 0).
    pub torque: f64,
}

/// The motors and the loop's timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOptions {
    /// End time, s (> 0).
    pub t_end: f64,
    /// Controller rate, Hz (> 0).
    pub rate: f64,
    /// Which joints are actuated (the others get no torque).
    pub input: Input,
    /// Torque limit per joint, N m (> 0; infinite for none).
    pub torque_limit: [f64; 2],
    /// Input delay, s (>= 0, shorter than the run).
    pub delay: f64,
    /// Time constant of the torque response, s (>= 0; 0 = instantaneous).
    pub time_constant: f64,
    /// Noise levels.
    pub noise: Noise,
    /// Seed of the noise.
    pub seed: u64,
    /// RK4 steps per hold segment (>= 1; smooth friction laws).
    pub substeps: usize,
    /// Relative and absolute tolerance of the exact stick–slip plant's
    /// Dopri5 (in [1e-14, 1e-2]; unused by the RK4 plant).
    pub tolerance: f64,
}

impl Default for LoopOptions {
    fn default() -> Self {
        Self {
            t_end: 10.0,
            rate: 500.0,
            input: Input::Both,
            torque_limit: [f64::INFINITY; 2],
            delay: 0.0,
            time_constant: 0.0,
            noise: Noise::default(),
            seed: 0,
            substeps: 2,
            tolerance: 1e-10,
        }
    }
}

impl LoopOptions {
    /// Check every field.
    ///
    /// # Errors
    /// [`ControlError::Invalid`] naming the field and its range.
    pub fn check(&self) -> Result<(), ControlError> {
        let bad = |field: &'static str, v: f64, allowed: &str| {
            Err(ControlError::Invalid {
                field,
                value: v.to_string(),
                allowed: allowed.into(),
            })
        };
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return bad("t_end", self.t_end, "must be a finite number > 0");
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return bad("rate", self.rate, "must be a finite number > 0 (Hz)");
        }
        // A trace holds ~130 bytes a sample: 2·10⁶ samples are ~260 MB.
        if self.rate * self.t_end > MAX_SAMPLES as f64 {
            return bad(
                "rate",
                self.rate,
                "gives more than 2·10⁶ samples over the run (the trace is held in memory, \
                 about 130 bytes a sample); lower the rate or the end time",
            );
        }
        if self.input == Input::None {
            return Err(ControlError::Invalid {
                field: "input",
                value: "none".into(),
                allowed: "must be shoulder, elbow or both".into(),
            });
        }
        for (i, l) in self.torque_limit.iter().enumerate() {
            if l.is_nan() || *l <= 0.0 {
                return bad(
                    ["torque_limit (shoulder)", "torque_limit (elbow)"][i],
                    *l,
                    "must be > 0 (N m; inf for none)",
                );
            }
        }
        if !(self.delay.is_finite() && self.delay >= 0.0) {
            return bad("delay", self.delay, "must be a finite number >= 0 (s)");
        }
        if self.delay >= self.t_end {
            return bad(
                "delay",
                self.delay,
                &format!("must be shorter than the run ({} s)", self.t_end),
            );
        }
        if !(self.time_constant.is_finite() && self.time_constant >= 0.0) {
            return bad(
                "time_constant",
                self.time_constant,
                "must be a finite number >= 0 (s)",
            );
        }
        for (f, v) in [
            ("noise.angle", self.noise.angle),
            ("noise.velocity", self.noise.velocity),
            ("noise.torque", self.noise.torque),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(f, v, "must be a finite number >= 0");
            }
        }
        if self.substeps == 0 || self.substeps > 10_000 {
            return bad("substeps", self.substeps as f64, "must be in 1..=10000");
        }
        if !(self.tolerance >= 1e-14 && self.tolerance <= 1e-2) {
            return bad(
                "tolerance",
                self.tolerance,
                "must be a number in [1e-14, 1e-2] (rtol = atol of the stick-slip plant)",
            );
        }
        Ok(())
    }
}

/// The plant: the pendulum and the friction in its joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// The model (rotors and all).
    pub pendulum: Pendulum,
    /// Joint friction: viscous, a smooth Coulomb law (`tanh` or the rig's
    /// `atan`), or the exact stick–slip law (joints lock and unlock).
    pub friction: Friction,
}

impl Plant {
    /// True when the plant's joints can stick: the exact law with a
    /// breakaway torque at a joint (the stick–slip automaton runs it).
    pub fn sticks(&self) -> bool {
        self.friction.law == FrictionLaw::Exact
            && self.friction.joints.iter().any(|j| j.can_stick())
    }
}

/// One run, sample by sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// True joint state `(q1, q2, q̇1, q̇2)` at each sample.
    pub x: Vec<[f64; 4]>,
    /// What the controller saw.
    pub measured: Vec<[f64; 4]>,
    /// The controller's command (before the limit).
    pub commanded: Vec<[f64; 2]>,
    /// The torque acting on the joints at the sample instant (limited,
    /// delayed, lagged, noisy).
    pub applied: Vec<[f64; 2]>,
    /// The controller's mode at each sample.
    pub mode: Vec<&'static str>,
    /// Total mechanical energy, J.
    pub energy: Vec<f64>,
    /// Per sample, each joint's stick–slip mode (stuck, slipping forward or
    /// backward) as decided at the sample instant for the torque applied
    /// from then on (at the last sample: the mode in force at the end).
    /// Empty unless the plant sticks ([`Plant::sticks`]).
    pub joint_mode: Vec<Mode>,
    /// Every switch of a joint's mode, in time order (those at a sample or
    /// a delayed command's instant included, where the torque jumps). Empty
    /// unless the plant sticks.
    pub switches: Vec<Switch>,
}

impl Trace {
    /// The number of mode switches of the shoulder and of the elbow.
    pub fn switch_counts(&self) -> [usize; 2] {
        let mut n = [0; 2];
        for s in &self.switches {
            n[s.joint.index()] += 1;
        }
        n
    }
}

/// The stick–slip plant: the automaton, its state and mode.
struct HybridPlant {
    model: HybridPendulum,
    x: State,
    /// The mode in force (`None` before the first sample).
    mode: Option<Mode>,
    opts: dpend_hybrid::Options,
}

impl HybridPlant {
    /// The piece's torque from `t0`: `to + noise`, reached from
    /// `from + noise` with decay rate `lag` (0: at once).
    fn set_input(
        &mut self,
        t0: f64,
        from: [f64; 2],
        to: [f64; 2],
        lag: f64,
        noise: [f64; 2],
    ) -> Result<(), ControlError> {
        let input = if lag == 0.0 {
            JointInput::constant([to[0] + noise[0], to[1] + noise[1]])
        } else {
            JointInput {
                t0,
                base: [to[0] + noise[0], to[1] + noise[1]],
                step: [from[0] - to[0], from[1] - to[1]],
                rate: lag,
            }
        };
        self.model
            .set_input(input)
            .map_err(|e| ControlError::Invalid {
                field: "torque",
                value: format!("{input:?}"),
                allowed: e.to_string(),
            })
    }

    /// Decide the modes at `t` under the current input; a change from the
    /// mode in force is recorded as switches at `t`.
    fn decide_at(&mut self, t: f64, switches: &mut Vec<Switch>) -> Mode {
        let m = decide(&self.model, t, &self.x, [None, None]);
        if let Some(old) = self.mode {
            for j in 0..2 {
                if m[j] != old[j] {
                    switches.push(Switch {
                        t,
                        joint: HybridPendulum::joint(j),
                        from: old[j],
                        to: m[j],
                    });
                }
            }
        }
        self.mode = Some(m);
        m
    }

    /// Integrate from `t0` to `t1` under the current input.
    fn advance(
        &mut self,
        t0: f64,
        t1: f64,
        switches: &mut Vec<Switch>,
    ) -> Result<(), ControlError> {
        self.decide_at(t0, switches);
        let mut opts = self.opts;
        opts.max_switches = MAX_SWITCHES.saturating_sub(switches.len()) as u64;
        let rep = dpend_hybrid::run(&self.model, t0, self.x, t1, &Output::End, &opts, |r| {
            if let Record::Switch(s) = r {
                switches.push(*s);
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| match e {
            HybridError::TooManySwitches { t, .. } => too_many_switches(t),
            e => ControlError::Plant(e),
        })?;
        if switches.len() > MAX_SWITCHES {
            return Err(too_many_switches(t1));
        }
        self.x = rep.x;
        self.mode = Some(rep.mode);
        Ok(())
    }
}

/// More than [`MAX_SWITCHES`] switches, stopped at `t`.
fn too_many_switches(t: f64) -> ControlError {
    ControlError::Invalid {
        field: "switches",
        value: format!("more than {MAX_SWITCHES}"),
        allowed: format!(
            "a run records at most {MAX_SWITCHES} stick-slip switches (its trace is held in \
             memory); stopped at t = {t} s: shorten the run"
        ),
    }
}

/// The plant's generalised forces over one segment: lagged torque and
/// friction, in absolute angles.
struct Forces {
    t0: f64,
    /// Torque at `t0` and its target.
    from: [f64; 2],
    to: [f64; 2],
    /// 1/T (0 for an instantaneous response).
    rate: f64,
    noise: [f64; 2],
    friction: Friction,
}

impl Forces {
    fn torque(&self, t: f64) -> [f64; 2] {
        if self.rate == 0.0 {
            return [self.to[0] + self.noise[0], self.to[1] + self.noise[1]];
        }
        let e = (-(t - self.t0) * self.rate).exp();
        [0, 1].map(|i| self.to[i] + (self.from[i] - self.to[i]) * e + self.noise[i])
    }
}

fn joint_friction(f: &Friction, j: usize, v: f64) -> f64 {
    let p = &f.joints[j];
    let coulomb = match f.law {
        FrictionLaw::Exact => 0.0,
        FrictionLaw::Smooth { width } => p.kinetic() * (v / width).tanh(),
        FrictionLaw::Atan { sharpness } => p.kinetic() * (sharpness * v).atan(),
    };
    -(p.damping() * v + coulomb)
}

impl GeneralizedForces for Forces {
    #[inline]
    fn forces(&self, t: f64, _y: &[f64; 4], w: [f64; 2]) -> [f64; 2] {
        let tau = self.torque(t);
        let f1 = joint_friction(&self.friction, 0, w[0]);
        let f2 = joint_friction(&self.friction, 1, w[1] - w[0]);
        let j = [tau[0] + f1, tau[1] + f2];
        [j[0] - j[1], j[1]]
    }
}

/// Joint state `(q1, q2, q̇1, q̇2)` from the canonical state.
pub(crate) fn joint_state(p: &Pendulum, y: &[f64; 4]) -> [f64; 4] {
    let [w1, w2] = p.velocities(y);
    [y[0], y[1] - y[0], w1, w2 - w1]
}

/// The canonical state `(θ1, θ2, p1, p2)` of the joint state `x`.
pub(crate) fn canonical(p: &Pendulum, x: &[f64; 4]) -> [f64; 4] {
    let [p1, p2] = p.momenta(x[0], x[0] + x[1], x[2], x[2] + x[3]);
    [x[0], x[0] + x[1], p1, p2]
}

/// 1 for the actuated joints of `input`, 0 for the others.
pub(crate) fn input_mask(input: Input) -> [f64; 2] {
    match input {
        Input::Shoulder => [1.0, 0.0],
        Input::Elbow => [0.0, 1.0],
        _ => [1.0, 1.0],
    }
}

/// The torque a command becomes at the motors: a non-finite command taken
/// as 0, masked to the actuated joints, clipped to the limits.
#[inline]
pub(crate) fn limited(cmd: [f64; 2], mask: [f64; 2], limit: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|i| {
        let c = if cmd[i].is_finite() {
            cmd[i] * mask[i]
        } else {
            0.0
        };
        c.clamp(-limit[i], limit[i])
    })
}

/// One classical RK4 step (dpend-ode's, whose stages the ensemble lanes
/// form the same way).
#[inline]
pub(crate) fn rk4<S: System<4>>(s: &S, t: f64, y: [f64; 4], h: f64) -> [f64; 4] {
    dpend_ode::rk4::step_from(s, t, &y, &s.rhs(t, &y), h)
}

/// Run `controller` on `plant` from the joint state `x0`.
///
/// # Errors
/// [`ControlError::Invalid`] for bad options, a non-finite start, a state
/// that blows up (naming the time) or more than [`MAX_SWITCHES`] switches;
/// [`ControlError::Plant`] when the stick–slip plant's integration fails.
pub fn simulate(
    plant: &Plant,
    controller: &mut dyn Controller,
    x0: [f64; 4],
    opts: &LoopOptions,
) -> Result<Trace, ControlError> {
    opts.check()?;
    for (i, v) in x0.iter().enumerate() {
        if !v.is_finite() {
            return Err(ControlError::Invalid {
                field: ["q1", "q2", "q1_dot", "q2_dot"][i],
                value: v.to_string(),
                allowed: "must be finite".into(),
            });
        }
    }
    controller.reset();
    let p = plant.pendulum;
    let mut y = canonical(&p, &x0);
    let mut hybrid = if plant.sticks() {
        let model = HybridPendulum::new(&p, plant.friction, Drives::default()).map_err(|e| {
            ControlError::Invalid {
                field: "friction",
                value: format!("{:?}", plant.friction),
                allowed: e.to_string(),
            }
        })?;
        Some(HybridPlant {
            x: HybridPendulum::state([x0[0], x0[0] + x0[1]], [x0[2], x0[2] + x0[3]]),
            model,
            mode: None,
            opts: dpend_hybrid::Options {
                rtol: opts.tolerance,
                atol: opts.tolerance,
                ..dpend_hybrid::Options::default()
            },
        })
    } else {
        None
    };
    let period = 1.0 / opts.rate;
    let n = (opts.t_end * opts.rate).floor() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let normal = |sd: f64| Normal::new(0.0, sd).ok();
    let (na, nv, nt) = (
        normal(opts.noise.angle),
        normal(opts.noise.velocity),
        normal(opts.noise.torque),
    );
    let mask = input_mask(opts.input);
    let lag = if opts.time_constant > 0.0 {
        1.0 / opts.time_constant
    } else {
        0.0
    };
    // Commands waiting for their delay: (time they take effect, torque).
    let mut pending: std::collections::VecDeque<(f64, [f64; 2])> = Default::default();
    let mut target = [0.0; 2]; // the command in effect
    let mut applied = [0.0; 2]; // the (lagged) torque without noise
    let mut trace = Trace::default();
    for k in 0..=n {
        let t = k as f64 * period;
        let x = match &hybrid {
            // (φ1, φ2, v1, v2) are the joint coordinates themselves.
            Some(h) => [h.x[0], h.x[1], h.x[2], h.x[3]],
            None => joint_state(&p, &y),
        };
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::Invalid {
                field: "state",
                value: format!("{x:?}"),
                allowed: format!("blew up before t = {t} s"),
            });
        }
        let mut sample = |d: &Option<Normal<f64>>| d.map_or(0.0, |d| d.sample(&mut rng));
        let meas = [
            x[0] + sample(&na),
            x[1] + sample(&na),
            x[2] + sample(&nv),
            x[3] + sample(&nv),
        ];
        let cmd = controller.torque(t, &meas);
        pending.push_back((t + opts.delay, limited(cmd, mask, opts.torque_limit)));
        let tn = [sample(&nt) * mask[0], sample(&nt) * mask[1]];
        // Commands due now take effect before the sample is recorded.
        while let Some(&(te, c)) = pending.front() {
            if te <= t + 1e-12 * period {
                target = c;
                pending.pop_front();
                if lag == 0.0 {
                    applied = c;
                }
            } else {
                break;
            }
        }
        trace.t.push(t);
        trace.x.push(x);
        trace.measured.push(meas);
        trace.commanded.push(cmd);
        trace.applied.push([applied[0] + tn[0], applied[1] + tn[1]]);
        trace.mode.push(controller.mode());
        match &mut hybrid {
            Some(h) => {
                trace.energy.push(h.model.mechanical_energy(&h.x));
                let m = match h.mode {
                    Some(m) if k == n => m,
                    _ => {
                        h.set_input(t, applied, target, lag, tn)?;
                        h.decide_at(t, &mut trace.switches)
                    }
                };
                trace.joint_mode.push(m);
            }
            None => trace.energy.push(p.energy(&y).total),
        }
        if k == n {
            break;
        }
        // Integrate to the next sample, split where a delayed command lands.
        let t_next = ((k + 1) as f64 * period).min(opts.t_end.max(t));
        let mut t0 = t;
        while t0 < t_next {
            let (t1, switch) = match pending.front() {
                Some(&(te, c)) if te < t_next - 1e-12 * period => (te.max(t0), Some(c)),
                _ => (t_next, None),
            };
            if t1 > t0 {
                if let Some(hp) = &mut hybrid {
                    hp.set_input(t0, applied, target, lag, tn)?;
                    hp.advance(t0, t1, &mut trace.switches)?;
                } else {
                    let f = Forces {
                        t0,
                        from: applied,
                        to: target,
                        rate: lag,
                        noise: tn,
                        friction: plant.friction,
                    };
                    let sys = p.with_forces(f);
                    let h = (t1 - t0) / opts.substeps as f64;
                    for s in 0..opts.substeps {
                        y = rk4(&sys, t0 + s as f64 * h, y, h);
                    }
                }
                if lag > 0.0 {
                    let e = (-(t1 - t0) * lag).exp();
                    applied = [0, 1].map(|i| target[i] + (applied[i] - target[i]) * e);
                }
            }
            if let Some(c) = switch {
                target = c;
                pending.pop_front();
                if lag == 0.0 {
                    applied = c;
                }
            }
            t0 = t1;
        }
    }
    Ok(trace)
}
