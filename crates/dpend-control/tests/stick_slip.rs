//! The closed loop on the exact stick–slip plant (`dpend-hybrid`'s
//! automaton): locked joints stay locked to the bit, an open-loop torque
//! through the loop agrees with the open-loop hybrid run, a lagged
//! torque's breakaway instant has its closed form, an LQR at up-up ends
//! inside the stiction deadband, runs are reproducible, bad input is named.
#![allow(clippy::unwrap_used)]

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{
    design, operating_point, simulate, ControlError, Controller, LoopOptions, LqrController, Noise,
    Pd, Plant, Target, Trace,
};
use dpend_hybrid::{solve, HybridPendulum, JointMode};
use dpend_models::{Drives, Friction, Joint, JointFriction, Pendulum, RigParams, TorqueDrive};
use dpend_ode::Output;
use nalgebra::{dvector, DMatrix, Matrix2, Vector2};

fn masses() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

fn jf(b: f64, tk: f64, ts: f64) -> JointFriction {
    JointFriction::new(b, tk, ts).unwrap()
}

/// Piecewise-constant torques: `(from, [shoulder, elbow])`, in time order.
struct Steps(Vec<(f64, [f64; 2])>);

impl Controller for Steps {
    fn torque(&mut self, t: f64, _x: &[f64; 4]) -> [f64; 2] {
        self.0
            .iter()
            .rev()
            .find(|(t0, _)| t >= *t0)
            .map_or([0.0; 2], |s| s.1)
    }
    fn mode(&self) -> &'static str {
        "steps"
    }
}

#[test]
fn a_joint_held_beyond_any_load_stays_locked_to_the_bit() {
    // Shoulder breakaway 50 N m: gravity (≤ 20 N m), the elbow's reaction
    // and a 6 N m limited PD command never reach it; the elbow is free.
    let p = masses();
    let plant = Plant {
        pendulum: p,
        friction: Friction::exact(jf(0.0, 40.0, 50.0), JointFriction::NONE),
    };
    let mut c = Pd {
        target: [0.6, -0.3, 0.0, 0.0],
        kp: [20.0, 20.0],
        kd: [2.0, 2.0],
        model: None,
    };
    let opts = LoopOptions {
        t_end: 4.0,
        input: Input::Both,
        torque_limit: [6.0, 6.0],
        time_constant: 0.01,
        delay: 0.003,
        noise: Noise {
            angle: 0.01,
            velocity: 0.05,
            torque: 0.3,
        },
        seed: 5,
        ..LoopOptions::default()
    };
    let x0 = [0.2, 0.4, 0.0, 0.0];
    let tr = simulate(&plant, &mut c, x0, &opts).unwrap();
    assert_eq!(tr.t.len(), 2001);
    assert_eq!(tr.joint_mode.len(), tr.t.len());
    let mut q2_range = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, x) in tr.x.iter().enumerate() {
        assert_eq!(x[0], x0[0], "q1 moved at t = {}", tr.t[k]);
        assert_eq!(x[2], 0.0, "q1_dot at t = {}", tr.t[k]);
        assert!(tr.joint_mode[k][0].is_stuck());
        assert!(!tr.joint_mode[k][1].is_stuck());
        q2_range = (q2_range.0.min(x[1]), q2_range.1.max(x[1]));
    }
    assert_eq!(tr.switch_counts()[0], 0);
    // The elbow does move (the shoulder's torque saturates, the elbow's PD pulls).
    eprintln!(
        "q2 range {q2_range:?}, elbow switches {}",
        tr.switch_counts()[1]
    );
    assert!(q2_range.1 - q2_range.0 > 0.3, "{q2_range:?}");
    assert!(tr.applied.iter().any(|a| a[0].abs() > 5.5));
}

/// The same piecewise-constant torques in the loop and as open-loop step
/// drives of the automaton (shifted by the delay): the trajectories and
/// the switches agree to the integration tolerance.
#[test]
fn an_open_loop_torque_through_the_loop_is_the_open_loop_hybrid_run() {
    let p = masses();
    let friction = Friction::exact(jf(0.05, 1.4, 2.0), jf(0.02, 0.3, 0.5));
    let plant = Plant {
        pendulum: p,
        friction,
    };
    let delay = 0.0035;
    let tol = 1e-12;
    let opts = LoopOptions {
        t_end: 5.0,
        rate: 100.0,
        input: Input::Both,
        delay,
        tolerance: tol,
        ..LoopOptions::default()
    };
    let mut c = Steps(vec![
        (0.0, [0.0, 0.0]),
        (0.5, [3.0, 0.0]),
        (2.0, [3.0, -0.8]),
    ]);
    let tr = simulate(&plant, &mut c, [0.0; 4], &opts).unwrap();
    let drives = Drives {
        torque: [
            TorqueDrive::step(0.5 + delay, 0.0, 3.0).unwrap(),
            TorqueDrive::step(2.0 + delay, 0.0, -0.8).unwrap(),
        ],
        ..Drives::default()
    };
    let m = HybridPendulum::new(&p, friction, drives).unwrap();
    let h = dpend_hybrid::Options {
        rtol: tol,
        atol: tol,
        ..dpend_hybrid::Options::default()
    };
    let (samples, switches, _) = solve(
        &m,
        0.0,
        HybridPendulum::state([0.0; 2], [0.0; 2]),
        5.0,
        &Output::At(tr.t.clone()),
        &h,
    )
    .unwrap();
    assert_eq!(samples.len(), tr.t.len());
    let mut err = 0.0f64;
    for (s, x) in samples.iter().zip(&tr.x) {
        for i in 0..4 {
            err = err.max((s.x[i] - x[i]).abs());
        }
    }
    let n = tr.switch_counts();
    eprintln!(
        "open loop vs closed loop: max state difference {err:.2e}; switches {} ({n:?})",
        switches.len()
    );
    assert!(err < 1e-8, "{err}");
    assert_eq!(switches.len(), tr.switches.len());
    assert!(n[0] >= 2 && n[1] >= 4, "{n:?}");
    let mut dt = 0.0f64;
    for (a, b) in switches.iter().zip(&tr.switches) {
        assert_eq!((a.joint, a.from, a.to), (b.joint, b.from, b.to));
        dt = dt.max((a.t - b.t).abs());
    }
    eprintln!("switch times agree to {dt:.2e} s");
    assert!(dt < 1e-8, "{dt}");
    // Both stuck at the start, the shoulder breaks loose when the delayed
    // command lands.
    assert_eq!(tr.joint_mode[0], [JointMode::Stick; 2]);
    let first = tr.switches[0];
    assert_eq!(first.joint, Joint::Shoulder);
    assert_eq!(
        (first.from, first.to),
        (JointMode::Stick, JointMode::SlipPositive)
    );
    assert_eq!(first.t, 0.5 + delay);
}

/// A constant command through a delay and a first-order lag on a pendulum
/// hanging at rest (no gravity torque): the shoulder's holding torque is
/// the applied torque `C (1 − e^{−(t − d)/T})`, so it breaks loose at
/// `t* = d + T ln(C / (C − τs))`, located inside a hold segment.
#[test]
fn a_lagged_torque_breaks_the_joint_loose_at_the_closed_form_instant() {
    let p = masses();
    let plant = Plant {
        pendulum: p,
        friction: Friction::exact(jf(0.0, 1.0, 1.5), jf(0.0, 50.0, 50.0)),
    };
    let (cmd, delay, tc) = (3.0, 0.013, 0.05);
    let opts = LoopOptions {
        t_end: 0.3,
        rate: 500.0,
        input: Input::Shoulder,
        delay,
        time_constant: tc,
        tolerance: 1e-12,
        ..LoopOptions::default()
    };
    let mut c = Steps(vec![(0.0, [cmd, 0.0])]);
    let tr = simulate(&plant, &mut c, [0.0; 4], &opts).unwrap();
    let t_star = delay + tc * (cmd / (cmd - 1.5f64)).ln();
    let s = tr.switches[0];
    eprintln!(
        "breakaway at {} s, closed form {t_star} s: {:.1e} s",
        s.t,
        s.t - t_star
    );
    assert_eq!(s.joint, Joint::Shoulder);
    assert_eq!((s.from, s.to), (JointMode::Stick, JointMode::SlipPositive));
    assert!((s.t - t_star).abs() < 1e-12, "{} vs {t_star}", s.t);
    // Not on a sample: inside a hold segment.
    assert!((s.t * 500.0 - (s.t * 500.0).round()).abs() > 1e-3);
    for (k, &t) in tr.t.iter().enumerate() {
        if t < s.t {
            assert_eq!(tr.x[k][..], [0.0; 4][..], "moved at {t}");
            assert_eq!(tr.joint_mode[k][0], JointMode::Stick);
        }
    }
    assert!(tr.x.last().unwrap()[2] > 0.0);
    // The elbow stays locked throughout.
    assert_eq!(tr.switch_counts()[1], 0);
}

fn platform() -> Pendulum {
    RigParams::platform().pendulum().unwrap()
}

/// The LQR of Q = diag(`w`), R = I, about up-up at 500 Hz, on the platform
/// with stiction `ts` (kinetic 0.75 `ts`) at both joints, for 5 s from 0.1
/// rad off upright at rest.
fn lqr_run(w: [f64; 4], ts: f64, noise: Noise, seed: u64) -> (Trace, DMatrix<f64>) {
    let p = platform();
    let q = DMatrix::from_diagonal(&dvector![w[0], w[1], w[2], w[3]]);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Both,
        &q,
        &DMatrix::identity(2, 2),
        Some(0.002),
    )
    .unwrap();
    let friction = if ts > 0.0 {
        Friction::exact(jf(0.0, 0.75 * ts, ts), jf(0.0, 0.75 * ts, ts))
    } else {
        Friction::default()
    };
    let plant = Plant {
        pendulum: p,
        friction,
    };
    let opts = LoopOptions {
        t_end: 5.0,
        input: Input::Both,
        torque_limit: [6.0, 6.0],
        noise,
        seed,
        ..LoopOptions::default()
    };
    let mut c = LqrController::new(&lqr);
    let x0 = [std::f64::consts::PI + 0.1, -0.1, 0.0, 0.0];
    let k = lqr.gain().clone();
    (simulate(&plant, &mut c, x0, &opts).unwrap(), k)
}

const OVERDAMPED: [f64; 4] = [10.0, 10.0, 1.0, 1.0];
const UNDERDAMPED: [f64; 4] = [100.0, 100.0, 0.1, 0.1];

/// LQR at up-up, both joints actuated, stiction τs at both: caught, and at
/// rest at an offset inside the deadband, where the torque the controller
/// applies differs from the torque that holds that configuration (the
/// model's static balance, `operating_point`) by the friction: within ±τs
/// for a locked joint, exactly the kinetic torque for one that creeps.
/// The well-damped design (Q = diag(10, 10, 1, 1)) brings both joints to
/// rest only asymptotically, creeping on their kinetic friction (no
/// velocity crosses zero); the lightly damped one (diag(100, 100, 0.1,
/// 0.1)) overshoots, and both joints lock within a second.
#[test]
fn lqr_with_stiction_is_caught_and_ends_inside_the_deadband() {
    let p = platform();
    for (w, ts, locks) in [
        (OVERDAMPED, 0.05, false),
        (OVERDAMPED, 0.2, false),
        (UNDERDAMPED, 0.05, true),
        (UNDERDAMPED, 0.2, true),
    ] {
        let (free, _) = lqr_run(w, 0.0, Noise::default(), 0);
        let e_free = {
            let x = free.x.last().unwrap();
            (x[0] - std::f64::consts::PI).abs().max(x[1].abs())
        };
        let (tr, k) = lqr_run(w, ts, Noise::default(), 0);
        let x = *tr.x.last().unwrap();
        let e = [x[0] - std::f64::consts::PI, x[1]];
        let n = tr.switch_counts();
        // The time from which both joints stay locked.
        let locked = tr
            .joint_mode
            .iter()
            .rposition(|m| !(m[0].is_stuck() && m[1].is_stuck()))
            .map_or(0.0, |i| tr.t.get(i + 1).copied().unwrap_or(f64::INFINITY));
        // Static balance: the joint torques that hold q at rest.
        let hold = operating_point(&p, Target::Held([x[0], x[1]]), Input::Both).unwrap();
        let tau = tr.applied.last().unwrap();
        let f = [hold.u[0] - tau[0], hold.u[1] - tau[1]];
        // The linear deadband: the stiction torque f = (K_q − ∂u/∂q) e.
        let d = 1e-6;
        let du = |i: usize| {
            let mut a = [x[0], x[1]];
            let mut b = a;
            a[i] += d;
            b[i] -= d;
            let ua = operating_point(&p, Target::Held(a), Input::Both).unwrap().u;
            let ub = operating_point(&p, Target::Held(b), Input::Both).unwrap().u;
            [(ua[0] - ub[0]) / (2.0 * d), (ua[1] - ub[1]) / (2.0 * d)]
        };
        let (c0, c1) = (du(0), du(1));
        let s = Matrix2::new(
            k[(0, 0)] + c0[0],
            k[(0, 1)] + c1[0],
            k[(1, 0)] + c0[1],
            k[(1, 1)] + c1[1],
        );
        let f_lin = s * Vector2::new(e[0], e[1]);
        let bound = s.try_inverse().unwrap().abs() * Vector2::new(ts, ts);
        eprintln!(
            "Q {w:?}, τs = {ts}: offset ({:.3e}, {:.3e}) rad (deadband ±({:.3e}, {:.3e})), stiction torque \
             ({:.4}, {:.4}) N m (linear {:.4}, {:.4}), locked from {locked:.3} s, switches {n:?}; \
             without stiction {e_free:.1e}",
            e[0], e[1], bound[0], bound[1], f[0], f[1], f_lin[0], f_lin[1]
        );
        eprintln!("final {x:?}, modes {:?}", tr.joint_mode.last().unwrap());
        // Caught: at rest (a joint creeping on its kinetic friction comes to
        // rest only asymptotically), inside the deadband.
        assert!(x[2].abs().max(x[3].abs()) < 1e-6, "{x:?}");
        let last = tr.joint_mode.last().unwrap();
        if locks {
            assert_eq!(last, &[JointMode::Stick; 2]);
            assert_eq!(x[2..], [0.0, 0.0][..]);
            assert!(locked < 1.0, "{locked}");
        } else {
            assert_eq!(n, [0, 0]);
        }
        for j in 0..2 {
            assert!(e[j].abs() <= bound[j] * (1.0 + 1e-9), "{e:?} {bound:?}");
            assert!((f[j] - f_lin[j]).abs() < 1e-3 * ts, "{f:?} {f_lin:?}");
            if last[j].is_stuck() {
                assert!(f[j].abs() <= ts * (1.0 + 1e-9), "{f:?}");
            } else {
                // Creeping: the friction is the kinetic torque, against the slip.
                assert!(
                    (f[j] + 0.75 * ts * last[j].sign()).abs() < 1e-3 * ts,
                    "{f:?} {last:?}"
                );
            }
        }
        // Physically expected: an offset, far larger than without stiction.
        assert!(e[0].abs().max(e[1].abs()) > 100.0 * e_free, "{e:?}");
    }
}

#[test]
fn seeded_stick_slip_runs_are_bit_identical() {
    let noise = Noise {
        angle: 0.002,
        velocity: 0.02,
        torque: 0.05,
    };
    let (a, _) = lqr_run(OVERDAMPED, 0.1, noise, 11);
    let (b, _) = lqr_run(OVERDAMPED, 0.1, noise, 11);
    assert_eq!(a, b);
    let (c, _) = lqr_run(OVERDAMPED, 0.1, noise, 12);
    assert_ne!(a.x, c.x);
    eprintln!("noisy run: switches {:?}", a.switch_counts());
    assert!(a.switches.len() > 2);
}

#[test]
fn bad_stick_slip_settings_are_named() {
    let p = masses();
    let plant = Plant {
        pendulum: p,
        friction: Friction::exact(jf(0.0, 1.0, 1.5), JointFriction::NONE),
    };
    let mut c = Steps(vec![]);
    for (tol, ok) in [
        (0.0, false),
        (-1e-8, false),
        (f64::NAN, false),
        (0.1, false),
        (1e-8, true),
    ] {
        let opts = LoopOptions {
            t_end: 0.1,
            tolerance: tol,
            ..LoopOptions::default()
        };
        match simulate(&plant, &mut c, [0.0; 4], &opts) {
            Ok(_) => assert!(ok, "{tol}"),
            Err(ControlError::Invalid { field, .. }) => {
                assert!(!ok);
                assert_eq!(field, "tolerance");
            }
            Err(e) => panic!("{e}"),
        }
    }
    // Negative levels and a breakaway below the kinetic torque are refused
    // where the friction is built, naming the joint's field.
    let e = JointFriction::for_joint(Some(Joint::Shoulder), 0.0, -1.0, 2.0).unwrap_err();
    assert!(e.to_string().contains("shoulder.kinetic"), "{e}");
    let e = JointFriction::for_joint(Some(Joint::Elbow), 0.0, 1.0, 0.5).unwrap_err();
    assert!(e.to_string().contains("elbow.breakaway"), "{e}");
    // A non-finite start.
    let e = simulate(
        &plant,
        &mut c,
        [f64::NAN, 0.0, 0.0, 0.0],
        &LoopOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("q1"), "{e}");
}

/// With no static band (breakaway = kinetic) the exact law is the limit of
/// the smooth `τk tanh(v / w)` law as `w → 0`: the smooth closed loop (RK4,
/// fine steps) approaches the stick–slip one, the error falling with `w`.
#[test]
fn the_smooth_closed_loop_converges_to_the_stick_slip_one_as_its_width_shrinks() {
    let p = masses();
    let j = [jf(0.01, 0.5, 0.5), jf(0.01, 0.2, 0.2)];
    let pd = || Pd {
        target: [0.4, -0.3, 0.0, 0.0],
        kp: [30.0, 10.0],
        kd: [1.0, 0.5],
        model: None,
    };
    let opts = LoopOptions {
        t_end: 2.0,
        input: Input::Both,
        time_constant: 0.01,
        tolerance: 1e-12,
        substeps: 40,
        ..LoopOptions::default()
    };
    let x0 = [0.0, 0.3, 0.0, 0.0];
    let exact = Plant {
        pendulum: p,
        friction: Friction::exact(j[0], j[1]),
    };
    let reference = simulate(&exact, &mut pd(), x0, &opts).unwrap();
    eprintln!("stick-slip switches {:?}", reference.switch_counts());
    assert!(reference.switches.len() >= 4);
    let mut errs = Vec::new();
    for w in [1e-1, 1e-2, 1e-3] {
        let smooth = Plant {
            pendulum: p,
            friction: Friction::exact(j[0], j[1]).smooth(w).unwrap(),
        };
        let tr = simulate(&smooth, &mut pd(), x0, &opts).unwrap();
        assert!(tr.joint_mode.is_empty() && tr.switches.is_empty());
        let mut e = 0.0f64;
        for (a, b) in tr.x.iter().zip(&reference.x) {
            e = e.max((a[0] - b[0]).abs().max((a[1] - b[1]).abs()));
        }
        eprintln!("width {w}: max angle difference {e:.3e} rad");
        errs.push(e);
    }
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    assert!(errs[2] < 0.1 * errs[0], "{errs:?}");
}
