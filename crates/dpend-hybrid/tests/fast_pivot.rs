//! Stick–slip under a fast-shaken pivot (issue 16): the pivot's inertial
//! force dominates gravity, the drives and friction by orders of magnitude.
#![allow(clippy::unwrap_used)]

use dpend_hybrid::{solve, HybridPendulum, JointMode, Options, Sample};
use dpend_models::{Drives, Friction, JointFriction, Pendulum, PivotMotion, TorqueDrive};
use dpend_ode::Output;
use std::f64::consts::{PI, TAU};

fn jf(b: f64, k: f64, s: f64) -> JointFriction {
    JointFriction::new(b, k, s).unwrap()
}

fn unit_rods() -> Pendulum {
    Pendulum::rods(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

fn tol(t: f64) -> Options {
    Options {
        rtol: t,
        atol: t,
        ..Options::default()
    }
}

/// What every sample of a run must satisfy, measured: the largest excess of
/// a stuck joint's holding torque over its breakaway limit (relative to the
/// limit), the largest velocity of a slipping joint against the sense of
/// its slip (rad/s), and the largest decrease of either dissipated energy.
struct Consistency {
    stuck_excess: f64,
    wrong_way: f64,
    dissipation_decrease: f64,
    stuck_samples: usize,
}

fn consistency(m: &HybridPendulum, s: &[Sample]) -> Consistency {
    let mut c = Consistency {
        stuck_excess: 0.0,
        wrong_way: 0.0,
        dissipation_decrease: 0.0,
        stuck_samples: 0,
    };
    for (k, smp) in s.iter().enumerate() {
        let tq = m.joint_torques(smp.t, &smp.x, smp.mode);
        for j in 0..2 {
            if smp.mode[j].is_stuck() {
                let lim = m.friction().joints[j].breakaway();
                c.stuck_samples += 1;
                c.stuck_excess = c.stuck_excess.max((tq[j].constraint.abs() - lim) / lim);
            } else {
                c.wrong_way = c.wrong_way.max(-smp.mode[j].sign() * smp.x[2 + j]);
            }
        }
        if k > 0 {
            for i in [4, 5] {
                c.dissipation_decrease = c.dissipation_decrease.max(s[k - 1].x[i] - smp.x[i]);
            }
        }
    }
    c
}

/// Largest `|balance − balance(0)|` over the samples, relative to the
/// energy scale (the largest of the mechanical energy, the dissipated energy
/// and the work, and the potential well).
fn ledger_drift(m: &HybridPendulum, s: &[Sample]) -> f64 {
    let [_, _, _, g1, g2] = m.pendulum().coefficients();
    let b0 = m.ledger(&s[0].x).balance();
    let mut scale = g1 + g2;
    let mut worst: f64 = 0.0;
    for smp in s {
        let l = m.ledger(&smp.x);
        scale = scale
            .max(l.mechanical.abs())
            .max(l.dissipated())
            .max(l.work().abs());
        worst = worst.max((l.balance() - b0).abs());
    }
    worst / scale
}

/// The stick–slip example of `docs/friction.md` with a 50 Hz pivot: it used
/// to stop at t = 0 ("the stick-slip switching did not settle at t = 0: 17
/// switches at this instant"). Both joints start to slip from rest, and the
/// pivot's acceleration (0 at t = 0, 200 g a quarter period later) reverses
/// them within microseconds, inside the integrator's first step: the
/// switching function `sign · v`, zero where the segment starts, was found
/// to cross zero at the segment's start again and again.
#[test]
fn the_docs_example_with_a_50_hz_pivot_runs_to_the_end_and_balances() {
    let f = Friction::exact(jf(0.05, 1.4, 2.0), jf(0.02, 0.3, 0.5));
    for (name, pivot) in [
        ("vertical", PivotMotion::vertical(0.02, 50.0).unwrap()),
        ("horizontal", PivotMotion::horizontal(0.02, 50.0).unwrap()),
    ] {
        let d = Drives {
            torque: [
                TorqueDrive::sine(8.0, 0.05, 0.0).unwrap(),
                TorqueDrive::None,
            ],
            pivot,
            ..Drives::default()
        };
        let m = HybridPendulum::new(&unit_rods(), f, d).unwrap();
        let x0 = HybridPendulum::state([1.0, 1.0], [0.0, 0.0]);
        let mut counts = Vec::new();
        let mut drifts = Vec::new();
        for t in [1e-10, 1e-12] {
            let (s, w, rep) = solve(&m, 0.0, x0, 10.0, &Output::Steps, &tol(t)).unwrap();
            assert_eq!(rep.t, 10.0);
            // Both joints keep reversing with the drive (100 times a second
            // at most), neither is ever held long against 200 g.
            assert!(
                w.len() > 500 && w.len() < 2 * 2 * 100 * 10,
                "{name}: {}",
                w.len()
            );
            // The first switches: a slipping joint's velocity returns to
            // zero after t = 0, not at t = 0.
            assert!(w[0].t > 0.0);
            let c = consistency(&m, &s);
            assert!(c.stuck_excess < 1e-9, "{name}: {:e}", c.stuck_excess);
            assert!(c.wrong_way < 1e-9, "{name}: {:e}", c.wrong_way);
            assert_eq!(c.dissipation_decrease, 0.0, "{name}");
            let drift = ledger_drift(&m, &s);
            eprintln!(
                "{name} 50 Hz pivot, tol {t:e}: {} switches {:?}, relative ledger drift {drift:.2e}, {} stuck samples",
                w.len(),
                rep.switches,
                c.stuck_samples
            );
            counts.push(rep.switches);
            drifts.push(drift);
        }
        // The same switching history at both tolerances, and a ledger that
        // converges with the tolerance.
        assert_eq!(counts[0], counts[1], "{name}");
        assert!(drifts[0] < 1e-7 && drifts[1] < 1e-9, "{name}: {drifts:?}");
    }
}

/// Both joints held at rest by stiction on a shaken pivot: the holding
/// torques follow the pivot's acceleration `a = −A Ω² sin Ω t` in closed
/// form, so whether and when a joint breaks loose is known. These used to
/// stay stuck above the threshold (the state does not change while both are
/// stuck, so the integrator's steps grew past the drive's peaks and the
/// holding torque exceeded the breakaway limit between step ends).
#[test]
fn a_shaken_pivot_holds_both_joints_below_the_threshold_and_breaks_them_loose_above() {
    let p = unit_rods();
    // S1 = m1 l1/2 + m2 l1 = 1.5 kg m, S2 = m2 l2/2 = 0.5 kg m.
    let (s1, s2) = (1.5, 0.5);
    let g = 9.81;
    for freq in [50.0, 5.0] {
        let w = TAU * freq;
        // Horizontal, hanging straight down: λ1 = (S1 + S2) a_x, λ2 = S2 a_x.
        // Shoulder breakaway 20 N m (threshold A Ω² = 10 m/s²), elbow 10 N m.
        let f = Friction::exact(jf(0.0, 15.0, 20.0), jf(0.0, 10.0, 10.0));
        let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
        for ratio in [0.98, 1.02] {
            let a = ratio * 20.0 / (s1 + s2) / (w * w);
            let d = Drives {
                pivot: PivotMotion::horizontal(a, freq).unwrap(),
                ..Drives::default()
            };
            let m = HybridPendulum::new(&p, f, d).unwrap();
            let (s, sw, _) = solve(&m, 0.0, x0, 2.0, &Output::Every(1e-4), &tol(1e-10)).unwrap();
            let c = consistency(&m, &s);
            assert!(
                c.stuck_excess <= 1e-12,
                "{freq} Hz, {ratio}: {:e}",
                c.stuck_excess
            );
            if ratio < 1.0 {
                assert!(sw.is_empty(), "{sw:?}");
                assert!(s.iter().all(|s| s.x == x0));
            } else {
                // First at sin Ω t* = 1 / ratio; the pivot accelerates to −x,
                // so the pendulum swings to +x: slip forward.
                let t_star = (1.0 / ratio).asin() / w;
                let first = sw[0];
                eprintln!(
                    "horizontal {freq} Hz: breaks loose at {} (closed form {t_star}), error {:.1e} s",
                    first.t,
                    (first.t - t_star).abs()
                );
                assert_eq!(first.to, JointMode::SlipPositive);
                assert_eq!(first.joint, HybridPendulum::joint(0));
                assert!((first.t - t_star).abs() < 1e-12, "{} vs {t_star}", first.t);
            }
        }

        // Vertical, both links tilted by θ0: λ1 = (g + a_y)(S1 + S2) sin θ0,
        // λ2 = (g + a_y) S2 sin θ0 (an effective gravity g + a_y). With the
        // shoulder's breakaway τs, the threshold is A Ω² = τs / ((S1 + S2)
        // sin θ0) − g, reached where the effective gravity is largest: the
        // pivot at its highest point, moving down (3/4 of a period).
        let theta0: f64 = 0.1;
        let ts = 3.0;
        let f = Friction::exact(jf(0.0, 2.5, ts), jf(0.0, 5.0, 5.0));
        let x0 = HybridPendulum::state([theta0, theta0], [0.0, 0.0]);
        let threshold = ts / ((s1 + s2) * theta0.sin()) - g;
        for ratio in [0.98, 1.02] {
            let a = ratio * threshold / (w * w);
            let d = Drives {
                pivot: PivotMotion::vertical(a, freq).unwrap(),
                ..Drives::default()
            };
            let m = HybridPendulum::new(&p, f, d).unwrap();
            let (s, sw, _) = solve(&m, 0.0, x0, 2.0, &Output::Every(1e-4), &tol(1e-10)).unwrap();
            let c = consistency(&m, &s);
            assert!(
                c.stuck_excess <= 1e-12,
                "{freq} Hz, {ratio}: {:e}",
                c.stuck_excess
            );
            if ratio < 1.0 {
                assert!(sw.is_empty(), "{sw:?}");
                assert!(s.iter().all(|s| s.x == x0));
            } else {
                // g − A Ω² sin Ω t* = g + threshold: sin Ω t* = −1 / ratio,
                // first in the third quarter period; gravity, grown, pulls
                // the links back towards the vertical: slip backward.
                let t_star = (PI + (1.0 / ratio).asin()) / w;
                let first = sw[0];
                eprintln!(
                    "vertical {freq} Hz: breaks loose at {} (closed form {t_star}), error {:.1e} s",
                    first.t,
                    (first.t - t_star).abs()
                );
                assert_eq!(first.to, JointMode::SlipNegative);
                assert_eq!(first.joint, HybridPendulum::joint(0));
                assert!((first.t - t_star).abs() < 1e-12, "{} vs {t_star}", first.t);
            }
        }
    }
}
