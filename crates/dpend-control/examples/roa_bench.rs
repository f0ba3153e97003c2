//! Time a 256 × 256 region-of-attraction map of LQR at up-up over ±0.5 rad
//! in each angle to T = 5 s (issue 14's benchmark): the DFKI rig's model,
//! both inputs or the elbow alone, 500 Hz, one RK4 step per sample.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p dpend-control --example roa_bench -- [both|elbow] [N]`

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{design, roa_map, RoaAxis, RoaOptions, Target};
use dpend_models::RigParams;
use nalgebra::{dvector, DMatrix};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let input = match args.next().as_deref() {
        Some("elbow") => Input::Elbow,
        Some("both") | None => Input::Both,
        Some(o) => return Err(format!("unknown input {o:?}: both or elbow").into()),
    };
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(256);
    let p = RigParams::dfki_c0().pendulum()?;
    let m = if input == Input::Both { 2 } else { 1 };
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        input,
        &q,
        &DMatrix::identity(m, m),
        Some(0.002),
    )?;
    let ax = RoaAxis {
        component: 0,
        from: -0.5,
        to: 0.5,
        n,
    };
    let ay = RoaAxis { component: 1, ..ax };
    let opts = RoaOptions {
        torque_limit: [6.0, 6.0],
        ..RoaOptions::default()
    };
    let t0 = Instant::now();
    let map = roa_map(&p, &lqr, ax, ay, &opts)?;
    let dt = t0.elapsed().as_secs_f64();
    let caught = map.iter().filter(|v| !v.is_nan()).count();
    println!(
        "{n}x{n} ROA ({input:?}, 6 N m, T = 5 s, 500 Hz): {dt:.3} s on {} thread(s); {caught} of {} starts caught",
        rayon::current_num_threads(),
        map.len()
    );
    Ok(())
}
