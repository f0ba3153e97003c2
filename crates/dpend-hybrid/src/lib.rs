//! # dpend-hybrid: joint friction with stiction, drives, and the energy ledger
//!
//! The driven double pendulum of the paper's section VI, whose joints lock
//! and unlock, simulated with the event-driven stick–slip model of
//! `DESIGN.md` §4 — exact at the switching instants, not smoothed.
//!
//! - [`HybridPendulum`]: a [`dpend_models::Pendulum`] with
//!   [`dpend_models::Friction`] (per joint: viscous damping, kinetic and
//!   breakaway torques; exact or smooth law) and [`dpend_models::Drives`]
//!   (joint torques: constant, sine, step, CSV table, each clipped to its
//!   joint's torque limit, `Drives::limits`; vertical or horizontal pivot
//!   motion), plus an external joint torque in closed form
//!   ([`JointInput`]: constant or a first-order lag, how a sampled
//!   controller drives the joints, `dpend-control`'s closed loop);
//! - [`run()`] / [`solve`]: the automaton, streaming [`Sample`]s and
//!   [`Switch`]es; [`decide`] picks a mode from the torque balance;
//! - [`Ledger`]: mechanical energy, energy dissipated (viscous, Coulomb),
//!   work of the drives and of the pivot; [`Sensors`]: angular
//!   accelerations, reaction forces at both joints, torque split.
//!
//! ## Why this architecture
//!
//! *A layer of its own.* A stuck joint removes a degree of freedom: it is a
//! constraint with a computed torque, not a generalised force, so it cannot
//! enter through `dpend_models::GeneralizedForces`. The automaton sits on
//! top of the ODE layer (model → forces → ode → hybrid, `DESIGN.md` §2) and
//! restarts a stepper of `dpend-ode` in each mode; the parameter types
//! (with their validation) stay in `dpend-models`.
//!
//! *Joint coordinates and velocities, not canonical momenta.* The
//! constraints are `v_j = 0` in the joints' relative velocities
//! (`v1 = ω1`, `v2 = ω2 − ω1`). In joint coordinates every mode is the same
//! 2×2 system `A v̇ = f + λ` with rows removed ([`HybridPendulum`]): both
//! slipping the full system, elbow stuck one rigid body, shoulder stuck link
//! 2 alone, both stuck nothing — and the constraint torque of a stuck joint
//! is one row's residual. A stuck joint's angle and velocity are then
//! constant to the bit (the integrator adds exact zeros), so "both stuck,
//! nothing moves" holds at any tolerance, and a stopping joint's velocity
//! can be set to exactly zero at the switch. In canonical momenta a stuck
//! joint would be a linear combination of `p1, p2` with angle-dependent
//! coefficients, drifting at the tolerance.
//!
//! *The ledger as state.* The four ledger integrals are extra components of
//! the state, integrated with the motion under the same error control and
//! dense output; quadrature on the dense output would need the mode's
//! torques re-evaluated at quadrature nodes for the same result.
//!
//! *One decision per switching instant.* At an event, [`decide`] picks all
//! joints' modes at once from the torque balance: a joint that has just
//! stopped sticks if its holding torque is within the breakaway limit and
//! otherwise slips on in the sense of the excess (no zero-length stuck
//! interval: the would-be chattering case); a joint whose holding torque has
//! reached the limit slips; joints that are already stuck are re-checked
//! against the new load (one joint locking can break the other loose at the
//! same instant). Sticking wins ties, so a joint held exactly at its limit
//! stays put instead of switching back and forth.
//!
//! *Events on the dense output, inside a step as well.* A joint that starts
//! to slip from rest has the switching function `sign · v = 0` at the start
//! of its segment; the crossing that counts is the next one, and a fast
//! pivot drive (2 cm at 50 Hz: 200 g) reverses the joint within the
//! integrator's first step, so it is bracketed on the dense output rather
//! than taken at the segment's start. With both joints stuck the state is
//! constant, so the integrator's steps grow without limit, while the
//! holding torques follow the drives; they are searched between step ends
//! by bisection with a bound on their second derivative (the pivot's snap,
//! the sine torques' curvature), so a breakaway between two step ends is
//! not missed.
//!
//! ```
//! use dpend_hybrid::{solve, HybridPendulum, Options};
//! use dpend_models::{Drives, Friction, JointFriction, Pendulum};
//! use dpend_ode::Output;
//! // A pendulum released from 1 rad with Coulomb friction in the shoulder
//! // and a locked elbow comes to rest in finite time.
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let f = Friction::exact(JointFriction::new(0.0, 2.0, 2.5)?, JointFriction::new(0.0, 100.0, 100.0)?);
//! let m = HybridPendulum::new(&p, f, Drives::default())?;
//! let x0 = HybridPendulum::state([1.0, 1.0], [0.0, 0.0]);
//! let (_, switches, rep) = solve(&m, 0.0, x0, 60.0, &Output::End, &Options::default())?;
//! assert!(rep.mode[0].is_stuck() && rep.mode[1].is_stuck());
//! assert!(!switches.is_empty());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod model;
pub mod presets;
pub mod run;
pub mod sensors;

pub use model::{Eval, HybridPendulum, JointInput, JointMode, Mode, State, STATE_LEN};
pub use run::{decide, run, solve, HybridError, Method, Options, Record, Report, Sample, Switch};
pub use sensors::{JointTorques, Ledger, Sensors};
