//! The stick–slip automaton: sticking, slipping, stopping, switch times,
//! the no-chattering rule.
#![allow(clippy::unwrap_used)]

use dpend_hybrid::{solve, HybridPendulum, JointMode, Method, Options, Switch};
use dpend_models::{Drives, Friction, JointFriction, Pendulum, TorqueDrive};
use dpend_ode::Output;

const LOCKED: f64 = 1e4;

fn unit(g: f64) -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, g).unwrap()
}

fn jf(b: f64, k: f64, s: f64) -> JointFriction {
    JointFriction::new(b, k, s).unwrap()
}

fn tight() -> Options {
    Options {
        method: Method::Dop853,
        rtol: 1e-13,
        atol: 1e-13,
        ..Options::default()
    }
}

fn drives(shoulder: f64, elbow: f64) -> Drives {
    Drives {
        torque: [
            TorqueDrive::constant(shoulder).unwrap(),
            TorqueDrive::constant(elbow).unwrap(),
        ],
        ..Drives::default()
    }
}

#[test]
fn held_below_breakaway_stays_stuck_above_slips_at_once() {
    let p = unit(9.81);
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
    let opts = Options::default();
    // Shoulder: breakaway 1 N m, elbow locked.
    let f = Friction::exact(jf(0.0, 0.8, 1.0), jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&p, f, drives(0.999, 0.0)).unwrap();
    let (s, w, rep) = solve(&m, 0.0, x0, 20.0, &Output::Every(0.5), &opts).unwrap();
    assert!(w.is_empty());
    assert!(s.iter().all(|s| s.x[..4] == x0[..4]));
    assert_eq!(rep.mode, [JointMode::Stick; 2]);
    let m = HybridPendulum::new(&p, f, drives(1.001, 0.0)).unwrap();
    let (s, _, _) = solve(&m, 0.0, x0, 0.1, &Output::Every(0.05), &opts).unwrap();
    assert_eq!(s[0].mode, [JointMode::SlipPositive, JointMode::Stick]);
    assert!(s[1].x[0] > 0.0 && s[1].x[1] == 0.0);
    // Elbow: breakaway 1 N m, shoulder locked; a negative drive slips negative.
    let f = Friction::exact(jf(0.0, LOCKED, LOCKED), jf(0.0, 0.5, 1.0));
    let m = HybridPendulum::new(&p, f, drives(0.0, -0.999)).unwrap();
    let (s, w, _) = solve(&m, 0.0, x0, 20.0, &Output::Every(0.5), &opts).unwrap();
    assert!(w.is_empty() && s.iter().all(|s| s.x[..4] == x0[..4]));
    let m = HybridPendulum::new(&p, f, drives(0.0, -1.001)).unwrap();
    let (s, _, _) = solve(&m, 0.0, x0, 0.1, &Output::Every(0.05), &opts).unwrap();
    assert_eq!(s[0].mode, [JointMode::Stick, JointMode::SlipNegative]);
    assert!(s[1].x[1] < 0.0 && s[1].x[0] == 0.0);
}

#[test]
fn damped_pendulum_comes_to_rest_at_the_bottom() {
    let p = unit(9.81);
    let f = Friction::exact(jf(1.0, 0.0, 0.0), jf(1.0, 0.0, 0.0));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([1.0, 0.5], [0.0, 0.0]);
    let (_, w, rep) = solve(&m, 0.0, x0, 120.0, &Output::End, &Options::default()).unwrap();
    assert!(w.is_empty());
    for v in &rep.x[..4] {
        assert!(v.abs() < 1e-4, "{:?}", rep.x);
    }
}

/// Gravity's torque on a joint held still: the holding torque.
fn holding(m: &HybridPendulum, x: &[f64; 8]) -> [f64; 2] {
    m.joint_torques(0.0, x, [JointMode::Stick; 2])
        .map(|t| t.constraint)
}

#[test]
fn coulomb_friction_stops_in_finite_time_within_the_breakaway_band() {
    let p = unit(9.81);
    // One rigid body (elbow locked), Coulomb friction alone at the shoulder.
    let f = Friction::exact(jf(0.0, 1.5, 2.0), jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([1.0, 1.0], [0.0, 0.0]);
    let (s, w, rep) = solve(&m, 0.0, x0, 40.0, &Output::Every(0.01), &tight()).unwrap();
    let last = w.last().unwrap();
    assert_eq!(last.to, JointMode::Stick);
    assert!(last.t < 30.0, "stopped at {}", last.t);
    assert_eq!(rep.mode, [JointMode::Stick; 2]);
    // Nothing moves after the stop, and gravity's torque is within the band.
    let after: Vec<_> = s.iter().filter(|s| s.t > last.t).collect();
    assert!(after.iter().all(|s| s.x[..4] == rep.x[..4]));
    let hold = holding(&m, &rep.x);
    assert!(hold[0].abs() <= 2.0, "{hold:?}");
    // Its value: (m1 l1 + m2 (l1 + l2)) g sin θ for the rigid body.
    let expect = 3.0 * 9.81 * rep.x[0].sin();
    assert!((hold[0] - expect).abs() < 1e-12 * expect.abs().max(1.0));
    // Each half swing loses 2 τk |Δθ| of energy: the swings shrink.
    assert!(w.len() >= 2);

    // Both joints free with Coulomb friction: both end stuck, each within its band.
    let f = Friction::exact(jf(0.0, 0.3, 0.4), jf(0.0, 0.2, 0.25));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.8, 1.2], [0.0, 0.0]);
    let (_, w, rep) = solve(&m, 0.0, x0, 300.0, &Output::End, &Options::default()).unwrap();
    assert_eq!(rep.mode, [JointMode::Stick; 2], "{} switches", w.len());
    let hold = holding(&m, &rep.x);
    assert!(hold[0].abs() <= 0.4 && hold[1].abs() <= 0.25, "{hold:?}");
}

#[test]
fn both_stuck_nothing_moves_at_any_tolerance() {
    let p = unit(9.81);
    let f = Friction::exact(jf(0.1, 5.0, 6.0), jf(0.1, 3.0, 4.0));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.2, -0.1], [0.0, 0.0]);
    for (method, tol) in [
        (Method::Dopri5, 1e-3),
        (Method::Dopri5, 1e-12),
        (Method::Dop853, 1e-14),
    ] {
        let o = Options {
            method,
            rtol: tol,
            atol: tol,
            ..Options::default()
        };
        let (s, w, rep) = solve(&m, 0.0, x0, 100.0, &Output::Every(0.1), &o).unwrap();
        assert!(w.is_empty());
        assert_eq!(rep.mode, [JointMode::Stick; 2]);
        assert!(s.iter().all(|s| s.x == x0), "{tol}");
    }
}

/// `t* = (J / b) ln(1 + b ω0 / τk)`: a body of inertia `J` with damping `b`
/// and kinetic friction `τk`, without gravity, stops at `t*`.
fn stop_time(j: f64, b: f64, tk: f64, w0: f64) -> f64 {
    j / b * (1.0 + b * w0 / tk).ln()
}

#[test]
fn switch_times_are_exact_to_1e_10() {
    let p = unit(0.0);
    let [j1, j2, k, _, _] = p.coefficients();
    // Shoulder slips, elbow locked: J = J1 + J2 + 2K about the pivot.
    let f = Friction::exact(jf(0.3, 0.4, 0.5), jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.0, 0.0], [2.0, 2.0]);
    let (_, w, _) = solve(&m, 0.0, x0, 20.0, &Output::End, &tight()).unwrap();
    let exact = stop_time(j1 + j2 + 2.0 * k, 0.3, 0.4, 2.0);
    assert_eq!(w.len(), 1);
    let err = (w[0].t - exact).abs();
    eprintln!(
        "shoulder stop: t = {} (exact {exact}), error {err:.2e}",
        w[0].t
    );
    assert!(err < 1e-10, "{err:e}");
    // Elbow slips, shoulder locked: link 2 alone, J = J2.
    let f = Friction::exact(jf(0.0, LOCKED, LOCKED), jf(0.2, 0.1, 0.1));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, -3.0]);
    let (_, w, _) = solve(&m, 0.0, x0, 40.0, &Output::End, &tight()).unwrap();
    let exact = stop_time(j2, 0.2, 0.1, 3.0);
    let err = (w[0].t - exact).abs();
    eprintln!(
        "elbow stop: t = {} (exact {exact}), error {err:.2e}",
        w[0].t
    );
    assert_eq!((w.len(), w[0].to), (1, JointMode::Stick));
    assert!(err < 1e-10, "{err:e}");
    // Dopri5 at rtol 1e-12 too.
    let o = Options {
        rtol: 1e-12,
        atol: 1e-12,
        ..Options::default()
    };
    let (_, w, _) = solve(&m, 0.0, x0, 40.0, &Output::End, &o).unwrap();
    let err = (w[0].t - exact).abs();
    eprintln!("elbow stop, dopri5 1e-12: error {err:.2e}");
    assert!(err < 1e-10, "{err:e}");
}

fn zero_length_stick(w: &[Switch]) -> bool {
    w.windows(2).any(|p| {
        p[0].joint == p[1].joint
            && p[0].to == JointMode::Stick
            && p[1].from == JointMode::Stick
            && p[1].t <= p[0].t
    })
}

#[test]
fn no_chattering_a_joint_that_would_stick_and_unstick_at_once_reverses() {
    let p = unit(9.81);
    // At each turning point gravity's torque far exceeds the breakaway
    // torque: the joint reverses at once, with no stuck interval.
    let f = Friction::exact(jf(0.0, 0.5, 0.6), jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([1.0, 1.0], [0.0, 0.0]);
    let (_, w, rep) = solve(&m, 0.0, x0, 30.0, &Output::End, &Options::default()).unwrap();
    let reversals = w
        .iter()
        .filter(|s| !s.from.is_stuck() && !s.to.is_stuck())
        .count();
    assert!(reversals >= 5, "{w:?}");
    assert!(!zero_length_stick(&w));
    // Only the final stop is a stick.
    let sticks: Vec<_> = w.iter().filter(|s| s.to.is_stuck()).collect();
    assert!(sticks.len() <= 1, "{sticks:?}");
    assert!(rep.switches[0] as usize == w.len());

    // At the limit: held at rest by exactly its breakaway torque (kinetic
    // equal to breakaway), the joint stays stuck and the run does not stall.
    let theta = 0.7_f64;
    let hold = 3.0 * 9.81 * theta.sin();
    let f = Friction::exact(jf(0.0, hold, hold), jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([theta, theta], [0.0, 0.0]);
    let (s, w, rep) = solve(&m, 0.0, x0, 10.0, &Output::Every(1.0), &Options::default()).unwrap();
    let need = holding(&m, &x0)[0].abs();
    if need <= hold {
        assert!(w.is_empty() && s.iter().all(|s| s.x == x0));
        assert_eq!(rep.mode[0], JointMode::Stick);
    } else {
        // Rounding put the need one ulp above: it slips, once.
        assert!(rep.switches[0] <= 2);
    }

    // A drive that pushes the holding torque exactly to the limit and back
    // (tangent at the breakaway torque): no stall, at most a brief slip.
    let f = Friction::exact(jf(0.0, 1.0, 1.0), jf(0.0, LOCKED, LOCKED));
    let d = Drives {
        torque: [TorqueDrive::sine(1.0, 0.5, 0.0).unwrap(), TorqueDrive::None],
        ..Drives::default()
    };
    let m = HybridPendulum::new(&unit(0.0), f, d).unwrap();
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
    let (_, w, _) = solve(&m, 0.0, x0, 10.0, &Output::End, &Options::default()).unwrap();
    assert!(w.len() <= 20, "{w:?}");
    assert!(!zero_length_stick(&w));
}

#[test]
fn one_joint_locking_can_break_the_other_loose_at_the_same_instant() {
    // Elbow slips, shoulder stuck; when the elbow stops, its reaction on
    // link 1 jumps, and the decision at that instant covers both joints.
    let p = unit(9.81);
    let f = Friction::exact(jf(0.0, 2.0, 2.2), jf(0.05, 0.05, 0.08));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.0, 1.2], [0.0, 0.0]);
    let (_, w, rep) = solve(&m, 0.0, x0, 60.0, &Output::End, &Options::default()).unwrap();
    assert!(!w.is_empty());
    assert!(!zero_length_stick(&w));
    let hold = holding(&m, &rep.x);
    if rep.mode == [JointMode::Stick; 2] {
        assert!(hold[0].abs() <= 2.2 && hold[1].abs() <= 0.08);
    }
}

/// Torque limits: a motor that saturates below the breakaway torque cannot
/// break a stuck joint loose, and a free rigid body's spin is the integral
/// of the clipped torque.
#[test]
fn torque_limits_clip_the_drives() {
    // No gravity, at rest, both joints stuck: the shoulder's holding torque
    // is the drive's, 3 sin(π t); the breakaway torque 1.5 is reached at
    // t = 1/6 unclipped, never when the motor saturates at 1.2.
    let f = Friction::exact(jf(0.0, 1.0, 1.5), jf(0.0, LOCKED, LOCKED));
    let sine = TorqueDrive::sine(3.0, 0.5, 0.0).unwrap();
    let d = Drives {
        torque: [sine.clone(), TorqueDrive::None],
        ..Drives::default()
    };
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
    let free = HybridPendulum::new(&unit(0.0), f, d.clone()).unwrap();
    let (_, w, _) = solve(&free, 0.0, x0, 5.0, &Output::End, &tight()).unwrap();
    assert!((w[0].t - 1.0 / 6.0).abs() < 1e-12, "{w:?}");
    let capped =
        HybridPendulum::new(&unit(0.0), f, d.clone().with_limits([1.2, 1.0]).unwrap()).unwrap();
    let (s, w, rep) = solve(&capped, 0.0, x0, 5.0, &Output::End, &tight()).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(s.last().unwrap().x[..4], [0.0; 4]);
    assert!(rep.mode[0].is_stuck());

    // No friction in the shoulder, the elbow locked: one rigid body about
    // the pivot, J = m1 l1² + m2 (l1 + l2)² = 5 kg m², spun up by the
    // clipped torque: ω(T) = ∫ clip(3 sin(π t), ±1.2) dt / J.
    let f = Friction::exact(JointFriction::NONE, jf(0.0, LOCKED, LOCKED));
    let m = HybridPendulum::new(&unit(0.0), f, d.with_limits([1.2, 1.0]).unwrap()).unwrap();
    let t_end = 2.7;
    let (s, _, rep) = solve(&m, 0.0, x0, t_end, &Output::End, &tight()).unwrap();
    let n = 2_000_000;
    let h = t_end / n as f64;
    let integral: f64 = (0..n)
        .map(|k| (3.0 * (std::f64::consts::PI * (k as f64 + 0.5) * h).sin()).clamp(-1.2, 1.2) * h)
        .sum();
    let omega = s.last().unwrap().x[2];
    assert!(
        (omega - integral / 5.0).abs() < 1e-9,
        "{omega} vs {}",
        integral / 5.0
    );
    // The clip instants end segments: sin(π t) = ±0.4 four times in [0, 2.7].
    assert!(rep.segments >= 5, "{} segments", rep.segments);
}
