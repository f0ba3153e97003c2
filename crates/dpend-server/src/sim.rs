//! One client's simulation: `n` pendulums integrated by DOP853, sampled at
//! the frame times by dense output, Poincaré crossings located by Brent's
//! method on the interpolant. Plain synchronous code over `dpend`, no I/O.
//!
//! With the controller on, every pendulum has its own sampled loop, as
//! `dpend_control::closed_loop` has it: the controller sees the state every
//! `1 / CONTROL_RATE` s (from the moment it was switched on), its torque is
//! clipped to the limit and held until the next sample (zero-order hold),
//! and DOP853 integrates each hold segment on its own, restarted where the
//! torque jumps, so no step straddles a jump.

use crate::protocol::{
    ControlInput, ControlMode, ControlSettings, ControlState, ErrorCode, Frame, Model, Refusal,
    Scenario, SetParams,
};
use dpend::analysis::linearize::{Input, UP_UP};
use dpend::analysis::poincare::wrap_angle;
use dpend::models::{GeneralizedForces, Pendulum, ViscousDamping};
use dpend::ode::{brent, Dop853, Dopri5Options, Stepper};
use dpend_control::{
    design, wrap, Controller, LqrController, SwingUp, SwingUpGains, Target, Underactuated,
};
use std::f64::consts::PI;

/// The forces on a pendulum: viscous damping plus the joint torques the
/// controller holds (zero with it off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Drive {
    /// The scenario's damping.
    pub damping: ViscousDamping,
    /// Joint torques `[τ1, τ2]`, N m (shoulder; elbow, on link 2 with the
    /// reaction on link 1).
    pub torque: [f64; 2],
}

impl GeneralizedForces for Drive {
    #[inline]
    fn forces(&self, t: f64, y: &[f64; 4], omega: [f64; 2]) -> [f64; 2] {
        let [d1, d2] = self.damping.forces(t, y, omega);
        let [t1, t2] = self.torque;
        [d1 + t1 - t2, d2 + t2]
    }
}

/// The system every pendulum of a run follows.
pub type System = Pendulum<Drive>;

/// The controller's sample rate, Hz (`dpend control simulate`'s default).
pub const CONTROL_RATE: f64 = 500.0;
/// The LQR's state weight `Q = diag(10, 10, 1, 1)` (joint coordinates) and
/// input weight `R = I`, as in `docs/control.md`.
pub const LQR_Q: [f64; 4] = [10.0, 10.0, 1.0, 1.0];
/// See [`LQR_Q`].
pub const LQR_R: f64 = 1.0;

/// Relative and absolute tolerance of the integrator.
pub const TOL: f64 = 1e-10;
/// Largest step, s: keeps two crossings of the section from hiding in one step.
pub const H_MAX: f64 = 0.05;
/// Each stepper integrates towards this horizon ahead of its start, s, and is
/// restarted from where it stands when it gets there.
const HORIZON: f64 = 1e6;
/// Most steps one pendulum may take for one frame.
pub const MAX_STEPS_PER_FRAME: u32 = 20_000;
/// Most Poincaré points sent in one frame (the rest of that frame's are dropped).
pub const MAX_POINCARE_PER_FRAME: usize = 256;

struct Orbit {
    stepper: Dop853<System, 4>,
    /// The section's event function `sin θ2` at the stepper's `t()`.
    g: f64,
    /// State at the last frame time.
    y: [f64; 4],
    /// The joint torques held over the stepper's segment, N m.
    torque: [f64; 2],
    /// Samples of the controller taken so far (the current segment ends at
    /// the next one, `Active::t0 + k / CONTROL_RATE`).
    k: u64,
    /// This pendulum's own copy of the controller (the swing-up has a state:
    /// whether its LQR is in charge).
    law: Option<Law>,
}

/// A feedback law of the live view.
#[derive(Debug, Clone)]
enum Law {
    Lqr(Box<LqrController>),
    SwingUp(Box<SwingUp>),
}

impl Law {
    fn torque(&mut self, t: f64, x: &[f64; 4]) -> [f64; 2] {
        match self {
            Law::Lqr(c) => c.torque(t, x),
            Law::SwingUp(c) => c.torque(t, x),
        }
    }
    fn mode(&self) -> &'static str {
        match self {
            Law::Lqr(c) => c.mode(),
            Law::SwingUp(c) => c.mode(),
        }
    }
}

/// The controller of a run, while on.
struct Active {
    /// The law as designed (each pendulum runs a copy).
    law: Law,
    /// Torque limit per joint, N m (infinite: none); 0 on a joint not driven.
    limit: [f64; 2],
    /// When it was switched on (its first sample), s.
    t0: f64,
}

impl Active {
    /// The torques of `law` at time `t` and the joint state `x`, a
    /// non-finite one taken as 0, clipped to the limit.
    fn torque(&self, law: &mut Law, t: f64, x: &[f64; 4]) -> [f64; 2] {
        // The law's time starts when it was switched on (the swing-up's kick).
        let u = law.torque(t - self.t0, x);
        [0, 1].map(|i| {
            // Not `clamp`, which panics on a NaN bound.
            let c = if u[i].is_finite() { u[i] } else { 0.0 };
            c.max(-self.limit[i]).min(self.limit[i])
        })
    }

    /// The time of sample `k`, s.
    fn sample_time(&self, k: u64) -> f64 {
        self.t0 + k as f64 / CONTROL_RATE
    }
}

/// A run.
pub struct Sim {
    scenario: Scenario,
    /// The server's rig (`dpend serve --params`), for the model `rig`.
    rig: Option<Pendulum>,
    sys: System,
    orbits: Vec<Orbit>,
    t: f64,
    frame: u64,
    control: ControlSettings,
    active: Option<Active>,
    off_because: Option<String>,
}

/// The joint state `(q1, q2, q̇1, q̇2)` of the canonical state `y`.
fn joint_state(p: &System, y: &[f64; 4]) -> [f64; 4] {
    let [w1, w2] = p.velocities(y);
    [y[0], y[1] - y[0], w1, w2 - w1]
}

/// Design the controller `c` for the pendulum `p` (its torques then start
/// at `t0`); `None` with the controller off.
///
/// # Errors
/// An [`ErrorCode::Invalid`] refusal for a bad limit, an
/// [`ErrorCode::Design`] one, naming the input, where the LQR cannot be
/// designed.
fn active(p: &Pendulum, c: &ControlSettings, t0: f64) -> Result<Option<Active>, Refusal> {
    c.validate()?;
    if c.mode == ControlMode::Off {
        return Ok(None);
    }
    let (input, mask) = match c.input {
        ControlInput::Shoulder => (Input::Shoulder, [true, false]),
        ControlInput::Elbow => (Input::Elbow, [false, true]),
        ControlInput::Both => (Input::Both, [true, true]),
    };
    let m = if input == Input::Both { 2 } else { 1 };
    let q = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&LQR_Q));
    let r = nalgebra::DMatrix::identity(m, m) * LQR_R;
    let refusal = |what: &str, e: &dyn std::fmt::Display| Refusal {
        code: ErrorCode::Design,
        field: Some("input".into()),
        message: format!(
            "no {what} with input {} for this model: {e}",
            input_name(c.input)
        ),
    };
    let lqr = design(
        p,
        Target::Equilibrium(UP_UP),
        input,
        &q,
        &r,
        Some(1.0 / CONTROL_RATE),
    )
    .map_err(|e| refusal("LQR about up-up", &e))?;
    let law = match c.mode {
        ControlMode::Swingup => {
            let (kind, gains) =
                match c.input {
                    ControlInput::Elbow => (Underactuated::Acrobot, SwingUpGains::PLATFORM_ACROBOT),
                    ControlInput::Shoulder => {
                        (Underactuated::Pendubot, SwingUpGains::PLATFORM_PENDUBOT)
                    }
                    ControlInput::Both => return Err(refusal(
                        "swing-up",
                        &"it drives one joint: input elbow (an acrobot) or shoulder (a pendubot)",
                    )),
                };
            let s = SwingUp::new(*p, kind, gains, &lqr).map_err(|e| refusal("swing-up", &e))?;
            Law::SwingUp(Box::new(s))
        }
        _ => Law::Lqr(Box::new(LqrController::new(&lqr))),
    };
    let l = c.limit.unwrap_or(f64::INFINITY);
    Ok(Some(Active {
        law,
        limit: mask.map(|driven: bool| if driven { l } else { 0.0 }),
        t0,
    }))
}

fn input_name(i: ControlInput) -> &'static str {
    match i {
        ControlInput::Shoulder => "shoulder",
        ControlInput::Elbow => "elbow",
        ControlInput::Both => "both",
    }
}

fn model_error(e: impl std::fmt::Display) -> Refusal {
    Refusal::new(ErrorCode::Invalid, e.to_string())
}

/// The pendulum of a scenario (`rig`: the server's, for the model `rig`).
///
/// # Errors
/// An [`ErrorCode::Invalid`] refusal when the model rejects a value, or for
/// the model `rig` on a server without one.
pub fn system(s: &Scenario, rig: Option<&Pendulum>) -> Result<System, Refusal> {
    let p = match s.model {
        Model::PointMass => Pendulum::point_masses(s.m1, s.m2, s.l1, s.l2, s.g),
        Model::Rods => Pendulum::rods(s.m1, s.m2, s.l1, s.l2, s.g),
        Model::Rig => rig.copied().ok_or_else(no_rig),
    }
    .map_err(model_error)?;
    Ok(p.with_forces(Drive {
        damping: ViscousDamping::new(s.b1, s.b2).map_err(model_error)?,
        torque: [0.0; 2],
    }))
}

fn no_rig() -> dpend::models::ModelError {
    dpend::models::ModelError::InvalidParameter {
        field: "model",
        value: f64::NAN,
        allowed: "`rig` needs a server started with a rig's parameter file: \
                  dpend serve --params FILE.yml",
    }
}

/// `s` with the rig's masses, lengths and gravity where its model is `rig`
/// (what the page shows and draws).
fn with_rig_values(mut s: Scenario, rig: Option<&Pendulum>) -> Scenario {
    if let (Model::Rig, Some(p)) = (s.model, rig) {
        let [a, b] = p.links();
        (s.m1, s.m2, s.l1, s.l2, s.g) = (a.m, b.m, a.l, b.l, p.g());
    }
    s
}

fn stepper(sys: System, t: f64, y: [f64; 4]) -> Result<Dop853<System, 4>, Refusal> {
    let mut opts = Dopri5Options::with_tol(TOL, TOL).map_err(model_error)?;
    opts.h_max = Some(H_MAX);
    Dop853::new(sys, t, y, t + HORIZON, opts)
        .map_err(|e| Refusal::new(ErrorCode::Solver, e.to_string()))
}

/// A stepper over one hold segment of the controller, to `t_end`, with the
/// joint torques `torque` (its first step tries the whole segment).
fn segment(
    sys: System,
    torque: [f64; 2],
    t: f64,
    y: [f64; 4],
    t_end: f64,
) -> Result<Dop853<System, 4>, Refusal> {
    let mut opts = Dopri5Options::with_tol(TOL, TOL).map_err(model_error)?;
    opts.h_max = Some(H_MAX);
    opts.h0 = Some((t_end - t).min(H_MAX));
    let sys = sys.bare().with_forces(Drive {
        torque,
        ..*sys.forces()
    });
    Dop853::new(sys, t, y, t_end, opts).map_err(|e| Refusal::new(ErrorCode::Solver, e.to_string()))
}

fn orbit(sys: System, t: f64, y: [f64; 4]) -> Result<Orbit, Refusal> {
    Ok(Orbit {
        stepper: stepper(sys, t, y)?,
        g: y[1].sin(),
        y,
        torque: [0.0; 2],
        k: 0,
        law: None,
    })
}

/// Take the controller's sample `k` of `o` at its stepper's end (time
/// `t`, state `y`) and start the next hold segment.
fn sample(
    sys: System,
    a: &Active,
    o: &mut Orbit,
    t: f64,
    y: [f64; 4],
    k: u64,
) -> Result<(), Refusal> {
    let law = o.law.get_or_insert_with(|| a.law.clone());
    o.torque = a.torque(law, t, &joint_state(&sys, &y));
    o.k = k + 1;
    o.stepper = segment(sys, o.torque, t, y, a.sample_time(o.k))?;
    Ok(())
}

/// How far the state `(θ1, θ2, ...)` is from upright: the larger of
/// |θ1 − π| and |θ2 − π|, wrapped, rad.
pub fn upright(state: &[f64; 4]) -> f64 {
    wrap(state[0] - PI).abs().max(wrap(state[1] - PI).abs())
}

impl Sim {
    /// A run of `scenario` at t = 0 (validated here).
    ///
    /// # Errors
    /// The first value out of range.
    pub fn new(scenario: Scenario) -> Result<Self, Refusal> {
        Self::with_rig(scenario, None)
    }

    /// [`Sim::new`] on a server with the rig `rig` (`dpend serve
    /// --params`), the model `rig` of a scenario.
    ///
    /// # Errors
    /// As [`Sim::new`]; the model `rig` without one.
    pub fn with_rig(scenario: Scenario, rig: Option<Pendulum>) -> Result<Self, Refusal> {
        scenario.validate()?;
        let scenario = with_rig_values(scenario, rig.as_ref());
        let sys = system(&scenario, rig.as_ref())?;
        let orbits = (0..scenario.n)
            .map(|i| {
                let v = [
                    scenario.theta1,
                    scenario.theta2 + i as f64 * scenario.spread,
                    scenario.omega1,
                    scenario.omega2,
                ];
                orbit(
                    sys,
                    0.0,
                    sys.canonical_from_velocities(v).map_err(model_error)?,
                )
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            scenario,
            rig,
            sys,
            orbits,
            t: 0.0,
            frame: 0,
            control: ControlSettings::default(),
            active: None,
            off_because: None,
        })
    }

    /// [`Sim::with_rig`] with the controller `control` on from t = 0; where
    /// it cannot be designed for this model the run starts with it off and
    /// [`Sim::control_state`] says why.
    ///
    /// # Errors
    /// As [`Sim::with_rig`]; a torque limit out of range.
    pub fn with_control(
        scenario: Scenario,
        rig: Option<Pendulum>,
        control: ControlSettings,
    ) -> Result<Self, Refusal> {
        control.validate()?;
        let mut sim = Self::with_rig(scenario, rig)?;
        if let Err(r) = sim.set_control(control) {
            if r.code != ErrorCode::Design {
                return Err(r);
            }
            sim.control = ControlSettings {
                mode: ControlMode::Off,
                ..control
            };
            sim.off_because = Some(r.message);
        }
        Ok(sim)
    }

    /// The controller as the `state` message reports it.
    pub fn control_state(&self) -> ControlState {
        ControlState {
            settings: self.control,
            rate: CONTROL_RATE,
            off_because: self.off_because.clone(),
        }
    }

    /// The controller's settings now.
    pub fn control(&self) -> &ControlSettings {
        &self.control
    }

    /// Switch the controller to `c` from the current time on: designed for
    /// the run's model (without its damping), sampled from now on.
    ///
    /// # Errors
    /// A limit out of range ([`ErrorCode::Invalid`]) or a design that fails
    /// ([`ErrorCode::Design`]); the run and its controller are unchanged
    /// then.
    pub fn set_control(&mut self, c: ControlSettings) -> Result<(), Refusal> {
        let a = active(&self.sys.bare(), &c, self.t)?;
        self.control = c;
        self.active = a;
        self.off_because = None;
        self.restart()
    }

    /// Restart every pendulum's stepper at the current time from its state
    /// there, under the current controller (its sample 0 now, where on).
    fn restart(&mut self) -> Result<(), Refusal> {
        let (sys, t) = (self.sys, self.t);
        if let Some(a) = &mut self.active {
            a.t0 = t;
        }
        for o in &mut self.orbits {
            let y = o.y;
            o.law = None;
            match &self.active {
                Some(a) => sample(sys, a, o, t, y, 0)?,
                None => {
                    o.torque = [0.0; 2];
                    o.stepper = stepper(sys, t, y)?;
                }
            }
            o.g = y[1].sin();
        }
        Ok(())
    }

    /// The scenario now (with the changes of `set`).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Simulated time of the last frame, s.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Change parameters; the pendulums go on from their current angles and
    /// angular velocities.
    ///
    /// # Errors
    /// A value out of range; the run is unchanged then.
    pub fn set(&mut self, params: &SetParams) -> Result<(), Refusal> {
        let next = params.apply(self.scenario);
        next.validate()?;
        let next = with_rig_values(next, self.rig.as_ref());
        if params.changes_physics() {
            let sys = system(&next, self.rig.as_ref())?;
            let orbits = self
                .orbits
                .iter()
                .map(|o| {
                    let v = self.sys.velocity_state(&o.y);
                    orbit(
                        sys,
                        self.t,
                        sys.canonical_from_velocities(v).map_err(model_error)?,
                    )
                })
                .collect::<Result<_, _>>()?;
            // The controller, redesigned for the new model; where that
            // fails it is switched off, and `control_state` says why.
            let redesigned = match active(&sys.bare(), &self.control, self.t) {
                Ok(a) => (a, None),
                Err(r) => (None, Some(r.message)),
            };
            self.sys = sys;
            self.orbits = orbits;
            (self.active, self.off_because) = redesigned;
            if self.off_because.is_some() {
                self.control.mode = ControlMode::Off;
            }
            self.restart()?;
        }
        self.scenario = next;
        Ok(())
    }

    /// The frame at the current time, without advancing.
    pub fn frame(&self) -> Frame {
        let r = |x: f64| (x * 1e4).round() / 1e4;
        let mut bobs = Vec::with_capacity(4 * self.orbits.len());
        let mut energy = Vec::with_capacity(self.orbits.len());
        for o in &self.orbits {
            let p = self.sys.positions(&o.y);
            bobs.extend([r(p.elbow[0]), r(p.elbow[1]), r(p.tip[0]), r(p.tip[1])]);
            energy.push(self.sys.energy(&o.y).total);
        }
        let state = self
            .orbits
            .first()
            .map_or([0.0; 4], |o| self.sys.velocity_state(&o.y));
        let torque = self.orbits.first().map_or([0.0; 2], |o| o.torque);
        let law = self
            .orbits
            .first()
            .and_then(|o| o.law.as_ref())
            .map_or("off", Law::mode);
        Frame {
            t: self.t,
            frame: self.frame,
            bobs,
            energy,
            state,
            poincare: Vec::new(),
            torque,
            law,
            upright: upright(&state),
        }
    }

    /// Advance by one frame (`speed / fps` simulated seconds) and return it.
    ///
    /// # Errors
    /// An [`ErrorCode::Solver`] refusal when a pendulum cannot be integrated
    /// (the run stays at the last good frame).
    pub fn advance(&mut self) -> Result<Frame, Refusal> {
        let target = self.t + self.scenario.speed / self.scenario.fps;
        let mut points = Vec::new();
        let sys = self.sys;
        let active = &self.active;
        for (i, o) in self.orbits.iter_mut().enumerate() {
            let mut steps = 0;
            while o.stepper.t() < target {
                if o.stepper.finished() {
                    let (t, y) = (o.stepper.t(), *o.stepper.y());
                    match active {
                        Some(a) => sample(sys, a, o, t, y, o.k)?,
                        None => o.stepper = stepper(sys, t, y)?,
                    }
                }
                o.stepper
                    .step()
                    .map_err(|e| Refusal::new(ErrorCode::Solver, format!("pendulum {i}: {e}")))?;
                steps += 1;
                if steps > MAX_STEPS_PER_FRAME {
                    return Err(Refusal::new(
                        ErrorCode::Solver,
                        format!(
                            "pendulum {i} needs more than {MAX_STEPS_PER_FRAME} steps in one frame"
                        ),
                    ));
                }
                let g1 = o.stepper.y()[1].sin();
                if o.g < 0.0 && g1 >= 0.0 && points.len() < MAX_POINCARE_PER_FRAME {
                    let (a, b) = (o.stepper.t_prev(), o.stepper.t());
                    let st = &o.stepper;
                    let tc = brent(|t| st.dense(t)[1].sin(), a, b, o.g, g1, 1e-12);
                    let y = st.dense(tc);
                    if y[1].cos() > 0.0 {
                        let w = sys.velocities(&y);
                        points.push([i as f64, wrap_angle(y[0]), w[0]]);
                    }
                }
                o.g = g1;
            }
            o.y = o.stepper.dense(target);
        }
        self.t = target;
        self.frame += 1;
        let mut f = self.frame();
        f.poincare = points;
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_is_conserved_and_sections_found() {
        let mut sim = Sim::new(Scenario {
            n: 3,
            ..Scenario::default()
        })
        .expect("valid");
        let e0 = sim.frame().energy;
        let mut crossings = 0;
        for _ in 0..600 {
            let f = sim.advance().expect("steps");
            crossings += f.poincare.len();
            for (e, e0) in f.energy.iter().zip(&e0) {
                assert!((e - e0).abs() < 1e-7 * e0.abs().max(1.0), "{e} vs {e0}");
            }
        }
        assert!((sim.t() - 10.0).abs() < 1e-9);
        assert!(crossings > 0);
    }

    #[test]
    fn the_rig_model_is_the_servers_rig() {
        let rig = dpend::models::RigParams::dfki_c0().pendulum().expect("rig");
        let s = Scenario {
            model: Model::Rig,
            theta1: 0.3,
            theta2: 0.2,
            ..Scenario::default()
        };
        let e = Sim::new(s).err().expect("no rig on this server");
        assert_eq!(e.code, ErrorCode::Invalid);
        assert!(e.message.contains("--params"), "{}", e.message);
        let mut sim = Sim::with_rig(s, Some(rig)).expect("valid");
        // The scenario shows the rig's values; the energy is the rig's.
        assert_eq!((sim.scenario().l1, sim.scenario().l2), (0.2, 0.3));
        let y = rig
            .canonical_from_velocities([0.3, 0.2, 0.0, 0.0])
            .expect("y");
        let e0 = rig.energy(&y).total;
        assert!((sim.frame().energy[0] - e0).abs() < 1e-12);
        for _ in 0..60 {
            let f = sim.advance().expect("steps");
            assert!((f.energy[0] - e0).abs() < 1e-8, "{} vs {e0}", f.energy[0]);
        }
        // A change of mass leaves the rig as it is.
        sim.set(&SetParams {
            m1: Some(5.0),
            ..SetParams::default()
        })
        .expect("valid");
        assert_eq!(sim.scenario().m1, rig.links()[0].m);
    }

    #[test]
    fn set_keeps_angles() {
        let mut sim = Sim::new(Scenario::default()).expect("valid");
        for _ in 0..10 {
            sim.advance().expect("steps");
        }
        let before = sim.frame().state;
        sim.set(&SetParams {
            m2: Some(3.0),
            ..SetParams::default()
        })
        .expect("valid");
        let after = sim.frame().state;
        for k in 0..4 {
            assert!((before[k] - after[k]).abs() < 1e-12);
        }
        assert!(sim
            .set(&SetParams {
                g: Some(f64::NAN),
                ..SetParams::default()
            })
            .is_err());
    }
}
