//! Regions of attraction against the general closed loop, and their shape.
#![allow(clippy::unwrap_used)]

use dpend_analysis::linearize::{Input, UP_UP};
use dpend_control::{
    design, roa_map, simulate, LoopOptions, LqrController, Plant, RoaAxis, RoaOptions, Target,
};
use dpend_models::{Friction, RigParams};
use nalgebra::{dvector, DMatrix};

#[test]
fn settle_times_are_those_of_the_general_closed_loop() {
    let p = RigParams::dfki_c0().pendulum().unwrap();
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
    let opts = RoaOptions {
        t_end: 3.0,
        torque_limit: [1.5, 1.5],
        settle: 0.0,
        ..RoaOptions::default()
    };
    let ax = RoaAxis {
        component: 0,
        from: -0.6,
        to: 0.6,
        n: 7,
    };
    let ay = RoaAxis {
        component: 1,
        from: -0.6,
        to: 0.6,
        n: 5,
    };
    let map = roa_map(&p, &lqr, ax, ay, &opts).unwrap();
    assert_eq!(map.len(), 35);
    let plant = Plant {
        pendulum: p,
        friction: Friction::default(),
    };
    let lopts = LoopOptions {
        t_end: 3.0,
        rate: 500.0,
        input: Input::Elbow,
        torque_limit: [1.5, 1.5],
        substeps: 1,
        ..LoopOptions::default()
    };
    let (mut caught, mut lost) = (0, 0);
    for j in 0..5 {
        for i in 0..7 {
            let x0 = [
                lqr.point.x[0] + ax.value(i),
                lqr.point.x[1] + ay.value(j),
                0.0,
                0.0,
            ];
            let mut c = LqrController::new(&lqr);
            let tr = simulate(&plant, &mut c, x0, &lopts).unwrap();
            // The time from which the trace stays in the box.
            let inside: Vec<bool> =
                tr.x.iter()
                    .map(|x| {
                        c.error(x)
                            .iter()
                            .zip(&opts.tolerance)
                            .all(|(e, t)| e.abs() <= *t)
                    })
                    .collect();
            let want = match inside.iter().rposition(|b| !b) {
                None => 0.0,
                Some(k) if k + 1 < inside.len() => tr.t[k + 1],
                Some(_) => f64::NAN,
            };
            let got = map[j * 7 + i];
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "start {x0:?}: roa {got} vs closed loop {want}"
            );
            if got.is_nan() {
                lost += 1
            } else {
                caught += 1
            }
        }
    }
    // The grid straddles the border of the region under 1.5 N m at the elbow.
    assert!(caught > 0 && lost > 0, "caught {caught}, lost {lost}");
}

#[test]
fn bad_grids_are_refused() {
    let p = RigParams::dfki_c0().pendulum().unwrap();
    let q = DMatrix::identity(4, 4);
    let lqr = design(
        &p,
        Target::Equilibrium(UP_UP),
        Input::Elbow,
        &q,
        &DMatrix::identity(1, 1),
        None,
    )
    .unwrap();
    let ax = RoaAxis {
        component: 0,
        from: -0.5,
        to: 0.5,
        n: 4,
    };
    let o = RoaOptions::default();
    assert!(roa_map(&p, &lqr, ax, ax, &o).is_err());
    assert!(roa_map(&p, &lqr, ax, RoaAxis { component: 4, ..ax }, &o).is_err());
    assert!(roa_map(
        &p,
        &lqr,
        ax,
        RoaAxis {
            component: 1,
            n: 0,
            ..ax
        },
        &o
    )
    .is_err());
    assert!(roa_map(
        &p,
        &lqr,
        ax,
        RoaAxis {
            component: 1,
            to: f64::NAN,
            ..ax
        },
        &o
    )
    .is_err());
    let e = roa_map(
        &p,
        &lqr,
        ax,
        RoaAxis { component: 1, ..ax },
        &RoaOptions {
            torque_limit: [0.0, 1.0],
            ..o
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("torque_limit"), "{e}");
}

#[test]
fn stopping_early_inside_the_small_ellipsoid_changes_no_settle_time() {
    let p = RigParams::dfki_c0().pendulum().unwrap();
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
    let ax = RoaAxis {
        component: 0,
        from: -0.5,
        to: 0.5,
        n: 9,
    };
    let ay = RoaAxis {
        component: 1,
        from: -0.5,
        to: 0.5,
        n: 9,
    };
    let full = RoaOptions {
        t_end: 5.0,
        torque_limit: [2.0, 2.0],
        settle: 0.0,
        ..RoaOptions::default()
    };
    let early = RoaOptions {
        settle: 1e-4,
        ..full
    };
    let a = roa_map(&p, &lqr, ax, ay, &full).unwrap();
    let b = roa_map(&p, &lqr, ax, ay, &early).unwrap();
    assert_eq!(
        a.iter().filter(|v| v.is_nan()).count(),
        b.iter().filter(|v| v.is_nan()).count()
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(
            x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
            "{x} vs {y}"
        );
    }
    assert!(a.iter().any(|v| v.is_nan()) && a.iter().any(|v| !v.is_nan()));
}

#[test]
fn the_lanes_are_the_scalar_loop_bit_for_bit() {
    use dpend_control::roa::{box_cost, settle_time};
    // A rig with rotors (the coupled lanes) and a point-mass pendulum.
    for p in [
        RigParams::dfki_c0().pendulum().unwrap(),
        dpend_models::Pendulum::point_masses(1.0, 2.0, 1.0, 0.5, 9.81).unwrap(),
    ] {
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
        for substeps in [1, 2] {
            let opts = RoaOptions {
                t_end: 2.0,
                torque_limit: [3.0, 3.0],
                substeps,
                ..RoaOptions::default()
            };
            // 75 starts: more than a block of 32 (the lanes refill as runs
            // of different lengths end) and a partial chunk of eight.
            let starts: Vec<[f64; 4]> = (0..75)
                .map(|k| {
                    let a = k as f64 / 74.0 - 0.5;
                    [std::f64::consts::PI + 0.6 * a, -0.8 * a, 0.5 * a, 0.0]
                })
                .collect();
            let lanes = dpend_control::roa_of_starts(&p, &lqr, &starts, &opts).unwrap();
            let ctl = LqrController::new(&lqr);
            let c_box = box_cost(&lqr, &opts.tolerance);
            let (mut caught, mut lost) = (0, 0);
            for (s, got) in starts.iter().zip(&lanes) {
                let want = settle_time(&p, &ctl, Input::Elbow, *s, &opts, c_box);
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "{s:?}: {got} vs {want}"
                );
                if got.is_nan() {
                    lost += 1
                } else {
                    caught += 1
                }
            }
            assert!(caught > 0 && lost > 0, "caught {caught}, lost {lost}");
        }
    }
}
