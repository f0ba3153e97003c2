//! Time a 10 s closed-loop run at 500 Hz on the exact stick–slip plant:
//! the platform with stiction (kinetic 0.15, breakaway 0.2 N m) in both
//! joints, LQR at up-up on both joints from 0.1 rad off upright, without
//! noise (both joints lock within a second) and with seeded noise (the
//! joints lock and break loose again all along); the best of 5 runs each.
//!
//! `cargo run --release -p dpend-control --example stick_bench`

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{design, simulate, LoopOptions, LqrController, Noise, Plant, Target};
use dpend_models::{Friction, JointFriction, RigParams};
use nalgebra::{dvector, DMatrix};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = RigParams::platform().pendulum()?;
    let q = DMatrix::from_diagonal(&dvector![100.0, 100.0, 0.1, 0.1]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Both,
        &q,
        &DMatrix::identity(2, 2),
        Some(0.002),
    )?;
    let j = JointFriction::new(0.0, 0.15, 0.2)?;
    let plant = Plant {
        pendulum: p,
        friction: Friction::exact(j, j),
    };
    let x0 = [std::f64::consts::PI + 0.1, -0.1, 0.0, 0.0];
    for (name, noise) in [
        ("no noise", Noise::default()),
        (
            "noise 0.001 rad, 0.01 rad/s, 0.05 N m",
            Noise {
                angle: 0.001,
                velocity: 0.01,
                torque: 0.05,
            },
        ),
    ] {
        let opts = LoopOptions {
            t_end: 10.0,
            input: Input::Both,
            torque_limit: [6.0, 6.0],
            noise,
            seed: 1,
            ..LoopOptions::default()
        };
        let mut best = f64::INFINITY;
        let mut switches = [0; 2];
        for _ in 0..5 {
            let mut c = LqrController::new(&lqr);
            let t0 = Instant::now();
            let tr = simulate(&plant, &mut c, x0, &opts)?;
            best = best.min(t0.elapsed().as_secs_f64());
            switches = tr.switch_counts();
        }
        println!(
            "10 s stick-slip closed loop at 500 Hz, {name}: {:.1} ms (best of 5), switches {switches:?}",
            best * 1e3
        );
    }
    Ok(())
}
