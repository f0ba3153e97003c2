//! The energy swing-up over a grid of gains on the public platform (design
//! C.0, 6 N m limit, 500 Hz, LQR Q = diag(10, 10, 1, 1), R = 1 from a cost
//! to go given): which gains swing it up from hanging at rest and hold it.
//!
//! `cargo run -p dpend-control --example swingup_tune -- acrobot 3e5` (or
//! `pendubot 1e4`; the second argument is the cost to go below which the LQR
//! takes over).

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{
    design, metrics, simulate, LoopOptions, Plant, SwingUp, SwingUpGains, Target, Underactuated,
};
use dpend_models::{Friction, RigParams};
use nalgebra::{dvector, DMatrix};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let kind = match std::env::args().nth(1).as_deref() {
        Some("pendubot") => Underactuated::Pendubot,
        Some("acrobot") | None => Underactuated::Acrobot,
        Some(other) => return Err(format!("unknown system {other:?}: acrobot or pendubot").into()),
    };
    let p = RigParams::platform().pendulum()?;
    let input = match kind {
        Underactuated::Acrobot => Input::Elbow,
        Underactuated::Pendubot => Input::Shoulder,
    };
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        input,
        &q,
        &DMatrix::identity(1, 1),
        Some(0.002),
    )?;
    let plant = Plant {
        pendulum: p,
        friction: Friction::default(),
    };
    let opts = LoopOptions {
        t_end: 20.0,
        rate: 500.0,
        input,
        torque_limit: [6.0, 6.0],
        ..LoopOptions::default()
    };
    let switch: f64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e4);
    println!("{kind:?}: kD kP kV -> success, swing-up time (s), time from which LQR holds (s)");
    for kd in [0.3, 0.5, 1.0] {
        for kp in [2.0, 3.0, 5.0] {
            for kv in [0.5, 1.0] {
                let g = SwingUpGains {
                    kd,
                    kp,
                    kv,
                    switch_cost: switch,
                    ..SwingUpGains::PLATFORM_ACROBOT
                };
                let Ok(mut c) = SwingUp::new(p, kind, g, &lqr) else {
                    println!("{kd} {kp} {kv} -> kD below its bound");
                    continue;
                };
                let tr = simulate(&plant, &mut c, [0.0; 4], &opts)?;
                let m = metrics(&p, &tr, [[1.0, 0.0], [0.0, 1.0]]);
                let held = tr
                    .mode
                    .iter()
                    .rposition(|m| *m != "lqr")
                    .and_then(|k| tr.t.get(k + 1).copied());
                println!(
                    "{kd} {kp} {kv} -> {} {:?} {:?}",
                    m.success, m.swingup_time, held
                );
            }
        }
    }
    Ok(())
}
