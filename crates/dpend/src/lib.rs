//! # dpend: the double pendulum, simulated correctly and fast
//!
//! The whole numerical engine of dpend as one library, with no I/O, CLI,
//! plotting or server dependencies. Each part is a crate of its own,
//! re-exported here as a module, so one dependency on `dpend` gives all of
//! them:
//!
//! | module | crate | what |
//! |---|---|---|
//! | [`ode`] | `dpend-ode` | integrators on `[f64; N]` states, knowing nothing about pendulums: [`ode::Dopri5`] (Dormand–Prince 5(4), dense output), [`ode::Dop853`] (order 8, for tight tolerances), [`ode::Rk4`], [`ode::Gauss`] (implicit symplectic Gauss–Legendre of order 4 and 6); [`ode::Event`] location on the dense output; the streaming driver [`ode::integrate`] and the collecting [`ode::solve`] |
//! | [`models`] | `dpend-models` | [`models::Pendulum`]: every planar double pendulum of two rigid links (point masses, uniform rods, general bodies) in canonical form, its energy, geometry, equilibria and analytic Jacobian; the friction and drive parameters ([`models::Friction`], [`models::Drives`]); the [`models::presets`] |
//! | [`analysis`] | `dpend-analysis` | [`analysis::poincare`] sections and fixed-energy maps, [`analysis::lyapunov`] exponents (Benettin, the paper's separation fit, the spectrum), [`analysis::classify`] (periodic, quasi-periodic or chaotic, with the evidence), power [`analysis::spectrum`]s, [`analysis::linearize`] (state-space models about the equilibria, modes, controllability, the linear model's error) |
//! | [`hybrid`] | `dpend-hybrid` | joint friction with exact stick–slip ([`hybrid::HybridPendulum`], [`hybrid::run()`], [`hybrid::solve`]), drives and pivot motion, the energy ledger and the joint sensors |
//! | [`ensemble`] | `dpend-ensemble` | many pendulums at once in SIMD lanes (RK4, GL4, Dopri5, each lane bit for bit the single solver), threads over tiles, and maps over grids of starts or parameters ([`ensemble::MapSpec`]) |
//!
//! [`prelude`] brings the types and functions of the common tasks below into
//! scope. The pictures (`dpend-plot`) and the live view (`dpend-server`) are
//! crates of their own on top of this one; the `dpend` command line
//! (`dpend-cli`) uses all of them.
//!
//! ## Simulate, and check the energy
//!
//! ```
//! use dpend::prelude::*;
//! // The paper's Appendix B pendulum, tilted 1 mrad from upright, for 5 s.
//! let p = Pendulum::point_masses(2.0, 1.0, 1.0, 2.0, 9.81)?;
//! let y0 = [std::f64::consts::PI - 1e-3, std::f64::consts::PI, 0.0, 0.0];
//! let mut s = Dopri5::new(p, 0.0, y0, 5.0, Dopri5Options::with_tol(1e-10, 1e-10)?)?;
//! let sol = solve(&mut s, &Output::Every(0.01), &[])?;
//! let h0 = p.energy(&y0).total;
//! let drift = sol.y.iter().map(|y| (p.energy(y).total - h0).abs()).fold(0.0, f64::max);
//! assert!(drift / p.energy_scale(h0) < 1e-8);
//! // The same run with DOP853, and with the symplectic GL6 at a fixed step.
//! let mut s8 = Dop853::new(p, 0.0, y0, 5.0, Dopri5Options::with_tol(1e-10, 1e-10)?)?;
//! let end8 = solve(&mut s8, &Output::End, &[])?.report.y;
//! let mut g6 = Gauss::new(p, 0.0, y0, 5.0, 1e-3, GaussOrder::Six)?;
//! let end6 = solve(&mut g6, &Output::End, &[])?.report.y;
//! assert!((end8[0] - end6[0]).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## How chaotic: classification and Lyapunov exponents
//!
//! ```
//! use dpend::prelude::*;
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let opts = ClassifyOptions { duration: 100.0, ..ClassifyOptions::default() };
//! let small = classify(&p, [0.1, 0.1, 0.0, 0.0], &opts)?;
//! assert_ne!(small.motion, Motion::Chaotic);
//! let opts = BenettinOptions { duration: 20.0, ..BenettinOptions::default() };
//! let l1 = largest_exponent(&p, 0.0, [2.0, 2.5, 0.0, 0.0], &opts)?;
//! assert!(l1.exponent > 0.5); // problem S: λ1 ≈ 1.4 /s
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Poincaré sections, linearization
//!
//! ```
//! use dpend::prelude::*;
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! // Crossings of θ2 = 0 (mod 2π) with ω2 > 0, projected on (θ1, ω1).
//! let run = SectionRun { t_end: 50.0, ..SectionRun::default() };
//! let hits = section_orbit(&p, [2.0, 2.5, 0.0, 0.0], &PoincareSection::default(), &run)?;
//! assert!(!hits.is_empty());
//! // Upright is unstable, with two unstable directions; both torques control it.
//! let lin = linearize(&p, UP_UP, Basis::ABSOLUTE, Input::Both)?;
//! assert_ne!(lin.stability, Stability::Stable);
//! assert_eq!(lin.controllability.map(|c| c.rank), Some(4));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Friction and drives: joints that lock
//!
//! ```
//! use dpend::prelude::*;
//! use dpend::hybrid::{solve, Options};
//! // Coulomb friction at the shoulder and a locked elbow: it comes to rest.
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let f = Friction::exact(JointFriction::new(0.0, 2.0, 2.5)?, JointFriction::new(0.0, 100.0, 100.0)?);
//! let m = HybridPendulum::new(&p, f, Drives::default())?;
//! let x0 = HybridPendulum::state([1.0, 1.0], [0.0, 0.0]);
//! let (_, switches, rep) = solve(&m, 0.0, x0, 60.0, &Output::End, &Options::default())?;
//! assert!(rep.mode[0].is_stuck() && rep.mode[1].is_stuck());
//! assert!(!switches.is_empty());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Many pendulums at once: a flip-time map
//!
//! ```
//! use dpend::prelude::*;
//! use dpend::ensemble::Options;
//! use std::f64::consts::PI;
//! let spec = MapSpec {
//!     x: Axis { param: Param::Theta1, from: -PI, to: PI, n: 16 },
//!     y: Axis { param: Param::Theta2, from: -PI, to: PI, n: 16 },
//!     base: Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?,
//!     start: [0.0; 4],
//!     quantity: Quantity::FlipTime,
//!     options: Options::rk4(0.01, 5.0),
//! };
//! spec.validate()?;
//! let mut flip = vec![0.0; spec.len()];
//! spec.compute_rows(0..spec.y.n, &mut flip);
//! assert_eq!(flip[8 * 16 + 8], 5.0); // near hanging at rest: never flips (capped at T)
//! assert!(flip.iter().any(|&t| t < 5.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## As a dependency
//!
//! From another Cargo project, by the path of the `crates/dpend` folder of a
//! checkout (or with `git = "…"` and the repository's URL):
//!
//! ```toml
//! [dependencies]
//! dpend = { path = "../dpend/crates/dpend" }
//! ```
//!
//! The dependent project's build settings apply: build it in release mode,
//! and for x86-64-v3 (`RUSTFLAGS="-C target-cpu=x86-64-v3"`, as this
//! workspace's `.cargo/config.toml` does) for the speed and the bits of the
//! `dpend` binary.

#[doc(inline)]
pub use dpend_analysis as analysis;
#[doc(inline)]
pub use dpend_ensemble as ensemble;
#[doc(inline)]
pub use dpend_hybrid as hybrid;
#[doc(inline)]
pub use dpend_models as models;
#[doc(inline)]
pub use dpend_ode as ode;

/// The types and functions most programs need: the integrators and the
/// driver, the model with its friction and drive parameters, the common
/// analyses, the stick–slip model and ensemble maps.
///
/// Names that several parts share (`Method`, `Options`, `run`, `solve` of
/// [`hybrid`] and [`ensemble`]) are left out: use them by path, e.g.
/// `dpend::hybrid::Options`. `solve` here is [`ode::solve`].
pub mod prelude {
    #[doc(no_inline)]
    pub use dpend_analysis::classify::{classify, ClassifyOptions, Motion};
    #[doc(no_inline)]
    pub use dpend_analysis::linearize::{
        linearize, Basis, Input, Linearization, Stability, DOWN_DOWN, DOWN_UP, UP_DOWN, UP_UP,
    };
    #[doc(no_inline)]
    pub use dpend_analysis::lyapunov::{largest_exponent, BenettinOptions, SpectrumOptions};
    #[doc(no_inline)]
    pub use dpend_analysis::poincare::{
        energy_seed, fixed_energy_map, section_orbit, Coord, PoincareSection, SectionRun,
    };
    #[doc(no_inline)]
    pub use dpend_analysis::spectrum::power_spectrum;
    #[doc(no_inline)]
    pub use dpend_analysis::{AnalysisError, Integrator};
    #[doc(no_inline)]
    pub use dpend_ensemble::{Axis, MapSpec, Member, Param, Quantity};
    #[doc(no_inline)]
    pub use dpend_hybrid::{HybridError, HybridPendulum, JointMode};
    #[doc(no_inline)]
    pub use dpend_models::{
        preset, Drives, Energy, Equilibrium, Friction, Joint, JointFriction, Link, ModelError,
        Pendulum, PivotMotion, Positions, Preset, Start, TorqueDrive, PRESETS,
    };
    #[doc(no_inline)]
    pub use dpend_ode::{
        integrate, solve, Direction, Dop853, Dopri5, Dopri5Options, Event, EventHit, Gauss,
        GaussOrder, OdeError, Output, Record, Rk4, RunReport, Solution, Stats, Stepper, System,
        Tolerance,
    };
}

#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
