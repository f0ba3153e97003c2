//! Energy swing-up of the public platform's acrobot and pendubot under a
//! 6 N m limit, handed to LQR; the benchmark's metrics by hand.
#![allow(clippy::unwrap_used)]

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::metrics::tip_height;
use dpend_control::{
    design, metrics, simulate, LoopOptions, Plant, SwingUp, SwingUpGains, Target, Trace,
    Underactuated,
};
use dpend_models::{Friction, Pendulum, RigParams};
use nalgebra::{dvector, DMatrix};

fn platform() -> Pendulum {
    RigParams::platform().pendulum().expect("platform")
}

fn swing_up(kind: Underactuated, gains: SwingUpGains) -> (Pendulum, Trace) {
    let p = platform();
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
    )
    .unwrap();
    let mut c = SwingUp::new(p, kind, gains, &lqr).unwrap();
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
    (p, simulate(&plant, &mut c, [0.0; 4], &opts).unwrap())
}

fn check_swing_up(kind: Underactuated, gains: SwingUpGains) {
    let (p, tr) = swing_up(kind, gains);
    // The LQR takes over and keeps the pendulum for the last 10 s at least.
    let caught = tr
        .mode
        .iter()
        .rposition(|m| *m != "lqr")
        .map_or(0, |k| k + 1);
    assert!(caught < tr.t.len(), "{kind:?}: never handed to the LQR");
    let t_caught = tr.t[caught];
    assert!(
        t_caught <= 10.0,
        "{kind:?}: LQR from {t_caught} s, less than 10 s of holding"
    );
    let m = metrics(&p, &tr, [[1.0, 0.0], [0.0, 1.0]]);
    assert!(m.success, "{kind:?}: final state {:?}", tr.x.last());
    let up = m.swingup_time.expect("tip up at the end");
    // The LQR may catch the pendulum before the tip is that high.
    assert!(up <= 10.0, "{kind:?}: swing-up time {up}");
    assert!(m.max_torque <= 6.0 + 1e-12, "{kind:?}: {}", m.max_torque);
    // The energy ends at the upright's.
    let [_, _, _, g1, g2] = p.coefficients();
    let e_end = *tr.energy.last().unwrap();
    assert!((e_end - (g1 + g2)).abs() < 1e-6, "{kind:?}: energy {e_end}");
    eprintln!("{kind:?}: caught at {t_caught} s, swing-up time {up} s, {m:?}");
}

#[test]
fn the_acrobot_swings_up_under_six_newton_metres_and_lqr_holds_it() {
    check_swing_up(Underactuated::Acrobot, SwingUpGains::PLATFORM_ACROBOT);
}

#[test]
fn the_pendubot_swings_up_under_six_newton_metres_and_lqr_holds_it() {
    check_swing_up(Underactuated::Pendubot, SwingUpGains::PLATFORM_PENDUBOT);
}

#[test]
fn a_too_small_kd_is_refused_with_its_bound() {
    let p = platform();
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Elbow,
        &q,
        &DMatrix::identity(1, 1),
        None,
    )
    .unwrap();
    let g = SwingUpGains {
        kd: 0.01,
        ..SwingUpGains::PLATFORM_ACROBOT
    };
    let e = SwingUp::new(p, Underactuated::Acrobot, g, &lqr).unwrap_err();
    assert!(e.to_string().contains("must exceed"), "{e}");
}

#[test]
fn metrics_by_hand_on_a_short_trajectory() {
    let p = platform();
    let tr = Trace {
        t: vec![0.0, 0.5, 1.0],
        x: vec![
            [0.0, 0.0, 1.0, 2.0],
            [0.1, -0.2, 0.0, 1.0],
            [std::f64::consts::PI, 0.1, 0.5, -0.5],
        ],
        applied: vec![[1.0, -2.0], [3.0, 0.5], [0.0, 0.0]],
        ..Trace::default()
    };
    let r = [[2.0, 0.0], [0.0, 0.5]];
    let m = metrics(&p, &tr, r);
    // Σ|Δq τ| = |0.1·1| + |−0.2·(−2)| + |(π − 0.1)·3| + |0.3·0.5|.
    let energy = 0.1 + 0.4 + (std::f64::consts::PI - 0.1) * 3.0 + 0.15;
    assert!((m.energy - energy).abs() < 1e-12, "{}", m.energy);
    assert_eq!(m.max_torque, 3.0);
    // Σ|τ|Δt = (1 + 2)·0.5 + (3 + 0.5)·0.5.
    assert!((m.integrated_torque - 3.25).abs() < 1e-12);
    // Σ τᵀRτ Δt = (2·1 + 0.5·4)·0.5 + (2·9 + 0.5·0.25)·0.5.
    assert!(
        (m.torque_cost - (2.0 + 9.0625)).abs() < 1e-12,
        "{}",
        m.torque_cost
    );
    // Δτ1 = (2, −3): std 2.5; Δτ2 = (2.5, −0.5): std 1.5.
    assert!((m.smoothness - 4.0).abs() < 1e-12, "{}", m.smoothness);
    // Σ q̇ᵀq̇ Δt = (1 + 4)·0.5 + (0 + 1)·0.5.
    assert!((m.velocity_cost - 3.0).abs() < 1e-12);
    // The final state: q1 = π, q2 = 0.1, velocities within 1: success; the
    // tip is above 0.9 (l1 + l2) only at the last sample.
    assert!(m.success);
    assert!(tip_height(&p, &tr.x[2]) > 0.45);
    assert_eq!(m.swingup_time, Some(1.0));
}

#[test]
fn robustness_table_of_the_acrobot_swing_up() {
    use dpend_control::{robustness, Controller, Stress};
    let p = platform();
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Elbow,
        &q,
        &DMatrix::identity(1, 1),
        Some(0.002),
    )
    .unwrap();
    let make = || -> Box<dyn Controller> {
        Box::new(
            SwingUp::new(
                p,
                Underactuated::Acrobot,
                SwingUpGains::PLATFORM_ACROBOT,
                &lqr,
            )
            .unwrap(),
        )
    };
    let plant = Plant {
        pendulum: p,
        friction: Friction::default(),
    };
    let opts = LoopOptions {
        t_end: 15.0,
        rate: 500.0,
        input: Input::Elbow,
        torque_limit: [6.0, 6.0],
        ..LoopOptions::default()
    };
    let stresses = [
        Stress::Nominal,
        Stress::Model(0.25),
        Stress::VelocityNoise(0.2),
        Stress::Delay(0.2),
    ];
    let rows = robustness(&plant, &make, [0.0; 4], &opts, &stresses, 8, 7).unwrap();
    for r in &rows {
        eprintln!(
            "{} {}: {}/{} {:?}",
            r.stress.kind(),
            r.stress.level(),
            r.successes,
            r.runs,
            r.mean_swingup_time
        );
    }
    // Without stress every run is the same deterministic success.
    assert_eq!(rows[0].successes, 8);
    // A 0.2 s delay (100 samples) loses every catch.
    assert_eq!(rows[3].successes, 0);
    // Reproducible: the same seed gives the same table.
    let again = robustness(&plant, &make, [0.0; 4], &opts, &stresses, 8, 7).unwrap();
    assert_eq!(rows, again);
    // Bad requests.
    assert!(robustness(&plant, &make, [0.0; 4], &opts, &[Stress::Model(1.5)], 8, 7).is_err());
    assert!(robustness(&plant, &make, [0.0; 4], &opts, &stresses, 0, 7).is_err());
}
