//! The external joint torque (`JointInput`): checked, the same as a drive
//! of the same torque, and in the energy ledger's work.
#![allow(clippy::unwrap_used)]

use dpend_hybrid::{solve, HybridPendulum, JointInput, Options};
use dpend_models::{Drives, Friction, JointFriction, Pendulum, TorqueDrive};
use dpend_ode::Output;

fn model(drives: Drives) -> HybridPendulum {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let f = Friction::exact(
        JointFriction::new(0.05, 1.4, 2.0).unwrap(),
        JointFriction::new(0.02, 0.3, 0.5).unwrap(),
    );
    HybridPendulum::new(&p, f, drives).unwrap()
}

#[test]
fn bad_inputs_are_named_and_leave_the_model_unchanged() {
    let mut m = model(Drives::default());
    for (input, field) in [
        (JointInput::constant([f64::NAN, 0.0]), "input.base"),
        (
            JointInput {
                step: [0.0, f64::INFINITY],
                ..JointInput::default()
            },
            "input.step",
        ),
        (
            JointInput {
                rate: -1.0,
                ..JointInput::default()
            },
            "input.rate",
        ),
        (
            JointInput {
                t0: f64::NAN,
                ..JointInput::default()
            },
            "input.t0",
        ),
    ] {
        let e = m.set_input(input).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
        assert_eq!(m.input(), &JointInput::default());
    }
}

#[test]
fn a_constant_input_is_a_constant_drive_to_the_bit() {
    let x0 = HybridPendulum::state([0.3, -0.2], [0.0, 0.0]);
    let driven = model(Drives {
        torque: [
            TorqueDrive::constant(2.5).unwrap(),
            TorqueDrive::constant(-0.7).unwrap(),
        ],
        ..Drives::default()
    });
    let mut input = model(Drives::default());
    input.set_input(JointInput::constant([2.5, -0.7])).unwrap();
    let out = Output::Every(0.01);
    let (a, sa, ra) = solve(&driven, 0.0, x0, 5.0, &out, &Options::default()).unwrap();
    let (b, sb, rb) = solve(&input, 0.0, x0, 5.0, &out, &Options::default()).unwrap();
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert_eq!(ra.x, rb.x);
    assert!(!sa.is_empty());
}

/// A lagged torque `τ(t) = base + step e^{−rate t}`: its work enters the
/// ledger, which balances (energy + dissipated − work constant) to the
/// integrator's accuracy through the switches.
#[test]
fn a_lagged_input_does_work_the_ledger_balances() {
    let mut m = model(Drives::default());
    m.set_input(JointInput {
        t0: 0.0,
        base: [3.0, -0.8],
        step: [-3.0, 0.8],
        rate: 20.0,
    })
    .unwrap();
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
    let (s, sw, rep) = solve(&m, 0.0, x0, 6.0, &Output::Every(0.01), &Options::default()).unwrap();
    let b0 = m.ledger(&s[0].x).balance();
    let drift = s
        .iter()
        .map(|x| (m.ledger(&x.x).balance() - b0).abs())
        .fold(0.0, f64::max);
    let work = m.ledger(&rep.x).work_drive;
    eprintln!(
        "{} switches, work {work:.4} J, ledger drift {drift:.2e} J",
        sw.len()
    );
    assert!(sw.len() >= 3);
    assert!(work.abs() > 0.5);
    assert!(drift < 1e-8 * work.abs(), "{drift}");
    // Both stuck at rest hanging (no gravity torque), each holding torque
    // is minus its joint's applied torque: the elbow (0.8 N m against 0.5)
    // reaches its limit first, where 0.8 (1 − e^{−20 t}) = 0.5, t =
    // ln(8/3)/20, and its slipping takes the shoulder (then 1.875 N m
    // against 2) loose with it at that instant.
    let t = (8.0f64 / 3.0).ln() / 20.0;
    assert_eq!(sw[0].t, sw[1].t);
    assert!((sw[0].t - t).abs() < 1e-12, "{}", sw[0].t);
    let mut joints = [sw[0].joint, sw[1].joint].map(|j| j.index());
    joints.sort_unstable();
    assert_eq!(joints, [0, 1]);
}
