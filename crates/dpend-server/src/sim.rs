//! One client's simulation: `n` pendulums integrated by DOP853, sampled at
//! the frame times by dense output, Poincaré crossings located by Brent's
//! method on the interpolant. Plain synchronous code over `dpend`, no I/O.

use crate::protocol::{ErrorCode, Frame, Model, Refusal, Scenario, SetParams};
use dpend::analysis::poincare::wrap_angle;
use dpend::models::{Pendulum, ViscousDamping};
use dpend::ode::{brent, Dop853, Dopri5Options, Stepper};

/// The system every pendulum of a run follows.
pub type System = Pendulum<ViscousDamping>;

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
    Ok(p.with_forces(ViscousDamping::new(s.b1, s.b2).map_err(model_error)?))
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

fn orbit(sys: System, t: f64, y: [f64; 4]) -> Result<Orbit, Refusal> {
    Ok(Orbit {
        stepper: stepper(sys, t, y)?,
        g: y[1].sin(),
        y,
    })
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
        })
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
            self.sys = sys;
            self.orbits = orbits;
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
        Frame {
            t: self.t,
            frame: self.frame,
            bobs,
            energy,
            state,
            poincare: Vec::new(),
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
        for (i, o) in self.orbits.iter_mut().enumerate() {
            let mut steps = 0;
            while o.stepper.t() < target {
                if o.stepper.finished() {
                    let (t, y) = (o.stepper.t(), *o.stepper.y());
                    o.stepper = stepper(sys, t, y)?;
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
