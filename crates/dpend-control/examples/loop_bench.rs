//! Time a 10 s closed-loop run at a 500 Hz controller rate (issue 14's
//! benchmark): the platform's acrobot swung up from rest and caught by
//! LQR, 2 RK4 steps per sample; the best of 20 runs.
//!
//! `cargo run --release -p dpend-control --example loop_bench`

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{
    design, simulate, LoopOptions, Plant, SwingUp, SwingUpGains, Target, Underactuated,
};
use dpend_models::{Friction, RigParams};
use nalgebra::{dvector, DMatrix};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = RigParams::platform().pendulum()?;
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Elbow,
        &q,
        &DMatrix::identity(1, 1),
        Some(0.002),
    )?;
    let plant = Plant {
        pendulum: p,
        friction: Friction::default(),
    };
    let opts = LoopOptions {
        t_end: 10.0,
        rate: 500.0,
        input: Input::Elbow,
        torque_limit: [6.0, 6.0],
        ..LoopOptions::default()
    };
    let mut best = f64::INFINITY;
    let mut samples = 0;
    for _ in 0..20 {
        let mut c = SwingUp::new(
            p,
            Underactuated::Acrobot,
            SwingUpGains::PLATFORM_ACROBOT,
            &lqr,
        )?;
        let t0 = Instant::now();
        let tr = simulate(&plant, &mut c, [0.0; 4], &opts)?;
        best = best.min(t0.elapsed().as_secs_f64());
        samples = tr.t.len();
    }
    println!(
        "10 s closed loop at 500 Hz ({samples} samples, swing-up + LQR, 2 RK4 steps per sample): {:.3} ms (best of 20)",
        best * 1e3
    );
    Ok(())
}
