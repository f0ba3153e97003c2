//! The energy ledger for every friction and drive kind, the Kapitza
//! pendulum, and the joint sensors.
#![allow(clippy::unwrap_used)]

use dpend_hybrid::{solve, HybridPendulum, JointMode, Method, Options};
use dpend_models::{Drives, Friction, JointFriction, Pendulum, PivotMotion, Table, TorqueDrive};
use dpend_ode::Output;
use std::f64::consts::PI;

fn jf(b: f64, k: f64, s: f64) -> JointFriction {
    JointFriction::new(b, k, s).unwrap()
}

fn rods() -> Pendulum {
    Pendulum::rods(1.0, 0.8, 1.0, 0.7, 9.81).unwrap()
}

/// Largest `|balance − balance(0)|` over the run, relative to the energy
/// scale (the potential well, or the largest ledger entry).
fn ledger_drift(m: &HybridPendulum, x0: [f64; 8], t_end: f64, tol: f64) -> (f64, u64) {
    let o = Options {
        rtol: tol,
        atol: tol,
        ..Options::default()
    };
    let (s, _, rep) = solve(m, 0.0, x0, t_end, &Output::Every(0.01), &o).unwrap();
    let [_, _, _, g1, g2] = m.pendulum().coefficients();
    let b0 = m.ledger(&x0).balance();
    let mut scale = g1 + g2;
    let mut worst: f64 = 0.0;
    for smp in &s {
        let l = m.ledger(&smp.x);
        scale = scale
            .max(l.mechanical.abs())
            .max(l.dissipated())
            .max(l.work().abs());
        worst = worst.max((l.balance() - b0).abs());
    }
    (worst / scale, rep.switches[0] + rep.switches[1])
}

#[test]
fn the_ledger_balances_for_every_friction_and_drive_kind() {
    let p = rods();
    let x0 = HybridPendulum::state([1.2, 2.0], [0.5, -1.0]);
    let sine = TorqueDrive::sine(1.5, 0.4, 0.3).unwrap();
    let table =
        TorqueDrive::Table(Table::from_csv("t,tau\n0,0\n1,2\n2.5,-1.5\n4,0.5\n6,0\n").unwrap());
    let stiction = Friction::exact(jf(0.02, 0.3, 0.45), jf(0.01, 0.1, 0.15));
    let cases: Vec<(&str, Friction, Drives)> = vec![
        ("none", Friction::default(), Drives::default()),
        (
            "viscous",
            Friction::exact(jf(0.2, 0.0, 0.0), jf(0.1, 0.0, 0.0)),
            Drives::default(),
        ),
        ("stick-slip", stiction, Drives::default()),
        ("smooth", stiction.smooth(0.05).unwrap(), Drives::default()),
        (
            "constant torque",
            stiction,
            Drives {
                torque: [TorqueDrive::constant(0.5).unwrap(), TorqueDrive::None],
                ..Drives::default()
            },
        ),
        (
            "sine torque",
            stiction,
            Drives {
                torque: [sine.clone(), sine.clone()],
                ..Drives::default()
            },
        ),
        (
            "step torque",
            stiction,
            Drives {
                torque: [
                    TorqueDrive::None,
                    TorqueDrive::step(3.0, 0.0, -0.8).unwrap(),
                ],
                ..Drives::default()
            },
        ),
        (
            "table torque",
            stiction,
            Drives {
                torque: [table.clone(), TorqueDrive::None],
                ..Drives::default()
            },
        ),
        (
            "clipped sines",
            stiction,
            Drives {
                torque: [sine.clone(), sine.clone()],
                ..Drives::default()
            }
            .with_limits([0.9, 1.1])
            .unwrap(),
        ),
        (
            "clipped table, atan",
            stiction.atan(100.0).unwrap(),
            Drives {
                torque: [table.clone(), TorqueDrive::None],
                ..Drives::default()
            }
            .with_limits([1.0, f64::INFINITY])
            .unwrap(),
        ),
        (
            "vertical pivot",
            stiction,
            Drives {
                pivot: PivotMotion::vertical(0.05, 3.0).unwrap(),
                ..Drives::default()
            },
        ),
        (
            "horizontal pivot",
            stiction,
            Drives {
                pivot: PivotMotion::horizontal(0.05, 2.0).unwrap(),
                ..Drives::default()
            },
        ),
    ];
    for (name, f, d) in cases {
        let m = HybridPendulum::new(&p, f, d).unwrap();
        let (drift, switches) = ledger_drift(&m, x0, 10.0, 1e-10);
        eprintln!("{name:>16}: relative ledger drift {drift:.2e}, {switches} switches");
        assert!(drift < 1e-8, "{name}: {drift:e}");
    }
}

#[test]
fn kapitza_a_fast_vertical_drive_holds_the_inverted_pendulum_up() {
    // Point masses m = 1 at 0.5 m and 1 m on a stiff (locked) elbow: one
    // rigid body with J = 1.25 kg m², S = 1.5 kg m about the pivot. The
    // inverted position is stable when (a Ω)² > 2 g J / S = 16.35 m²/s².
    let p = Pendulum::point_masses(1.0, 1.0, 0.5, 0.5, 9.81).unwrap();
    let locked = Friction::exact(JointFriction::NONE, jf(0.0, 1e6, 1e6));
    let x0 = HybridPendulum::state([PI - 0.1, PI - 0.1], [0.0, 0.0]);
    let o = Options::default();
    let shaken = Drives {
        pivot: PivotMotion::vertical(0.02, 50.0).unwrap(), // a Ω = 6.3 m/s
        ..Drives::default()
    };
    let m = HybridPendulum::new(&p, locked, shaken).unwrap();
    let (s, w, _) = solve(&m, 0.0, x0, 5.0, &Output::Every(0.005), &o).unwrap();
    assert!(w.is_empty());
    let worst = s.iter().map(|s| (s.x[0] - PI).abs()).fold(0.0, f64::max);
    eprintln!("Kapitza: rigid body stays within {worst:.3} rad of upright");
    assert!(worst < 0.25, "{worst}");
    assert!(s.iter().all(|s| s.mode[1] == JointMode::Stick));
    // Without the drive it falls.
    let m = HybridPendulum::new(&p, locked, Drives::default()).unwrap();
    let (s, _, _) = solve(&m, 0.0, x0, 5.0, &Output::Every(0.005), &o).unwrap();
    assert!(s.iter().any(|s| (s.x[0] - PI).abs() > 2.0));
    // Too slow a drive ((a Ω)² = 3.9 < 16.35) does not hold it.
    let slow = Drives {
        pivot: PivotMotion::vertical(0.02, 15.7).unwrap(),
        ..Drives::default()
    };
    let m = HybridPendulum::new(&p, locked, slow).unwrap();
    let (s, _, _) = solve(&m, 0.0, x0, 5.0, &Output::Every(0.005), &o).unwrap();
    assert!(s.iter().any(|s| (s.x[0] - PI).abs() > 1.0));
}

#[test]
fn hanging_at_rest_the_pivot_carries_the_whole_weight() {
    let p = rods();
    let f = Friction::exact(jf(0.0, 0.5, 0.6), jf(0.0, 0.5, 0.6));
    let m = HybridPendulum::new(&p, f, Drives::default()).unwrap();
    let x0 = HybridPendulum::state([0.0, 0.0], [0.0, 0.0]);
    let (s, _, _) = solve(&m, 0.0, x0, 1.0, &Output::Every(0.5), &Options::default()).unwrap();
    for smp in &s {
        let se = m.sensors(smp.t, &smp.x, smp.mode);
        let w = (1.0 + 0.8) * 9.81;
        assert!((se.pivot_force[1] - w).abs() < 1e-12 && se.pivot_force[0].abs() < 1e-12);
        assert!((se.elbow_force[1] - 0.8 * 9.81).abs() < 1e-12);
        assert_eq!(se.alpha, [0.0, 0.0]);
        assert!(se.torques.iter().all(|t| t.constraint == 0.0));
    }
    // Tilted and stuck: the shoulder holds gravity's torque on the whole
    // body, the elbow that on link 2.
    let x0 = HybridPendulum::state([0.02, 0.03], [0.0, 0.0]);
    let se = m.sensors(0.0, &x0, [JointMode::Stick; 2]);
    let g = 9.81;
    let hold2 = 0.8 * g * 0.35 * 0.03f64.sin();
    let hold1 = hold2 + (1.0 * 0.5 + 0.8 * 1.0) * g * 0.02f64.sin();
    assert!((se.torques[1].constraint - hold2).abs() < 1e-14);
    assert!((se.torques[0].constraint - hold1).abs() < 1e-14);
}

#[test]
fn pivot_force_plus_gravity_is_mass_times_centre_of_mass_acceleration() {
    // A driven, damped, shaken pendulum; the centre of mass's acceleration
    // by central differences of its position on fine output.
    let p = rods();
    let d = Drives {
        torque: [
            TorqueDrive::sine(2.0, 0.7, 0.0).unwrap(),
            TorqueDrive::constant(-0.3).unwrap(),
        ],
        pivot: PivotMotion::horizontal(0.03, 1.5).unwrap(),
        ..Drives::default()
    };
    let f = Friction::exact(jf(0.05, 0.0, 0.0), jf(0.02, 0.0, 0.0));
    let m = HybridPendulum::new(&p, f, d).unwrap();
    let x0 = HybridPendulum::state([0.5, -0.4], [1.0, 0.0]);
    let o = Options {
        method: Method::Dop853,
        rtol: 1e-13,
        atol: 1e-13,
        ..Options::default()
    };
    let h = 1e-3;
    let (s, _, _) = solve(&m, 0.0, x0, 4.0, &Output::Every(h), &o).unwrap();
    let mt = 1.8;
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    for k in 1..s.len() - 1 {
        let c = |i: usize| m.com_position(s[i].t, &s[i].x);
        let (a, b, cc) = (c(k - 1), c(k), c(k + 1));
        let fd = [0, 1].map(|i| (a[i] - 2.0 * b[i] + cc[i]) / (h * h));
        let se = m.sensors(s[k].t, &s[k].x, s[k].mode);
        // F_pivot + M g = M a_cm, with g = (0, −9.81).
        let lhs = [se.pivot_force[0], se.pivot_force[1] - mt * 9.81];
        for i in 0..2 {
            worst = worst.max((lhs[i] - mt * fd[i]).abs());
            largest = largest.max(lhs[i].abs());
            assert!((se.com_acceleration[i] - fd[i]).abs() < 1e-4 * (1.0 + fd[i].abs()));
        }
    }
    // Central differences at h = 1e-3 s are good to ~h² a'''' / 12.
    eprintln!(
        "pivot force + gravity vs M a_cm (finite differences): {worst:.2e} N of {largest:.2} N"
    );
    assert!(worst < 1e-4 * largest, "{worst} of {largest}");
}
