//! # dpend-ensemble: many double pendulums at once
//!
//! Maps over grids of initial conditions or parameters (flip time, finite-time
//! Lyapunov exponent, energy error, final state) and fixed-energy Poincaré
//! maps (the first K section crossings of every seed) need millions of
//! independent trajectories. This crate integrates them together:
//!
//! - [`lanes`]: [`lanes::LANES`] pendulums in structure-of-arrays form,
//!   stepped by classical RK4 with a branch-free lane-wise `sin_cos`, in
//!   loops that LLVM vectorises; each lane is bit for bit the
//!   single-trajectory result of [`dpend_ode::Rk4`] on
//!   [`dpend_models::Pendulum`];
//! - [`gl4`] and [`dp5`]: the same lanes stepped by Gauss–Legendre GL4
//!   (symplectic, per-lane stopping of the fixed-point iteration) and by
//!   adaptive Dormand–Prince 5(4) with a step size per lane; each lane bit for
//!   bit [`dpend_ode::Gauss`] / [`dpend_ode::Dopri5`] for its start (chosen
//!   with [`engine::Method`]);
//! - rigs (`dpend_models::RigParams`: motor rotors, a constant coupling C
//!   in the mass matrix) take the lanes' coupled right-hand side
//!   ([`lanes::Coeffs`]`<true>`), still bit for bit `Pendulum::rhs`; the
//!   choice is made once per tile, so tiles without rotors run the plain
//!   kernel at its full speed;
//! - [`engine`]: tiles of [`engine::TILE`] pendulums on the rayon pool, no
//!   allocation inside the step loop, early exit per lane for flip times
//!   (a flipped lane, or one with all its Poincaré crossings, is swapped
//!   out, so it costs nothing afterwards and a tile stops when all its
//!   lanes have);
//! - [`tangent`]: the chaos indicators (MEGNO, FLI, SALI, GALI_k) from the
//!   state and its deviation vectors on RK4 lanes, with a lane-wise
//!   Jacobian–vector product; each lane bit for bit the single-orbit
//!   reference [`tangent::orbit`];
//! - [`map`]: grids over two axes among θ1, θ2, ω1, ω2, m1, m2, l1, l2, g,
//!   computed row block by row block (so a map can be sharded and its rows
//!   streamed to a file); for [`Quantity::Poincare`] the grid is one of
//!   seeds on the section at one energy ([`map::seed_params`]).
//!
//! Every pendulum's result depends only on its own start and parameters,
//! never on the tiling, the shard, the thread count or the vector
//! instructions the lanes run on ([`simd`]: AVX-512, AVX2 or the baseline,
//! picked at run time and capped by `DPEND_SIMD`).
//!
//! ```
//! use dpend_ensemble::{engine::{run, Member, Options, Quantity}};
//! use dpend_models::Pendulum;
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let starts = [[0.1, 0.0, 0.0, 0.0], [3.0, 3.0, 0.0, 0.0]];
//! let mut flip = [0.0; 2];
//! let opts = Options::rk4(0.01, 10.0);
//! run(&Quantity::FlipTime, 2, |i| Member { pendulum: p, y0: starts[i] }, &opts, &mut flip);
//! assert_eq!(flip[0], 10.0); // too little energy to flip: capped at T
//! assert!(flip[1] < 10.0);
//! # Ok::<(), dpend_models::ModelError>(())
//! ```

mod common;
pub mod dp5;
pub mod engine;
pub mod gl4;
pub mod lanes;
pub mod map;
pub mod simd;
pub mod tangent;

pub use engine::{run, run_tile, Member, Method, Options, Quantity, TILE};
pub use map::{
    section_min_energy, seed_params, shard_rows, with_param, Axis, MapSpec, Param, MAX_CROSSINGS,
};
pub use tangent::Indicator;
