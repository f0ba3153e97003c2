//! LQR designs against SciPy's Riccati solvers, and in closed loop.
#![allow(clippy::unwrap_used)]

use dpend_analysis::linearize::{Input, EQUILIBRIA, UP_UP};
use dpend_control::{
    design, simulate, ControlError, LoopOptions, LqrController, Plant, RiccatiError, Target,
};
use dpend_models::{Friction, Pendulum, RigParams};
use nalgebra::{dvector, DMatrix};
use std::process::Command;

/// The acrobot/pendubot platform of issue 14 (design C.0, no friction, no rotors).
fn platform() -> Pendulum {
    RigParams::platform().pendulum().expect("platform")
}

fn models() -> [(&'static str, Pendulum); 2] {
    [
        ("platform", platform()),
        (
            "point-masses",
            Pendulum::point_masses(1.0, 2.0, 1.0, 0.5, 9.81).expect("model"),
        ),
    ]
}

const INPUTS: [Input; 3] = [Input::Shoulder, Input::Elbow, Input::Both];

fn weights(input: Input) -> (DMatrix<f64>, DMatrix<f64>) {
    let q = DMatrix::from_diagonal(&dvector![10.0, 10.0, 1.0, 1.0]);
    let m = if input == Input::Both { 2 } else { 1 };
    (q, DMatrix::identity(m, m) * 0.5)
}

/// `(A, B, Q, R, period)` of one design (a negative period asks for the discretisation).
type Case = (
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    Option<f64>,
);

fn py_matrix(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            let r: Vec<String> = (0..m.ncols()).map(|j| format!("{:e}", m[(i, j)])).collect();
            format!("[{}]", r.join(","))
        })
        .collect();
    format!("np.array([{}])", rows.join(","))
}

/// SciPy's S for each case: `solve_continuous_are`, or with a period
/// `solve_discrete_are` of the same ZOH model (`a`, `b` already discrete);
/// the discretisation itself is compared with SciPy's separately.
fn scipy(cases: &[Case]) -> Vec<Vec<f64>> {
    let mut script =
        String::from("import numpy as np, scipy.linalg as la, scipy.signal as sg\nout=[]\n");
    for (a, b, q, r, dt) in cases {
        let (a, b, q, r) = (py_matrix(a), py_matrix(b), py_matrix(q), py_matrix(r));
        match dt {
            None => script.push_str(&format!(
                "out.append(la.solve_continuous_are({a},{b},{q},{r}))\n"
            )),
            Some(dt) if *dt < 0.0 => script.push_str(&format!(
                "ad,bd,*_=sg.cont2discrete(({a},{b},np.eye(4),np.zeros(({b}).shape)),{:e})\n\
                 out.append(np.hstack([ad.ravel(),bd.ravel()]))\n",
                -dt
            )),
            Some(_) => script.push_str(&format!(
                "out.append(la.solve_discrete_are({a},{b},{q},{r}))\n"
            )),
        }
    }
    script.push_str("for s in out: print(' '.join(repr(float(x)) for x in s.ravel()))\n");
    let python = std::env::var("DPEND_PYTHON").unwrap_or_else(|_| "python3".into());
    let o = Command::new(&python)
        .arg("-c")
        .arg(&script)
        .output()
        .expect("python3 runs (CI installs numpy and scipy)");
    assert!(
        o.status.success(),
        "{python} with scipy failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| l.split(' ').map(|x| x.parse().expect("number")).collect())
        .collect()
}

#[test]
fn riccati_solutions_match_scipy_for_every_equilibrium_input_and_model() {
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for (name, p) in models() {
        for e in EQUILIBRIA {
            for input in INPUTS {
                let (q, r) = weights(input);
                for dt in [None, Some(0.002)] {
                    let lqr = design(&p, Target::Equilibrium(e), input, &q, &r, dt)
                        .unwrap_or_else(|err| panic!("{name} {} {input:?}: {err}", e.name()));
                    assert!(
                        lqr.solution.residual < 1e-10,
                        "{name} {} {input:?} {dt:?}: residual {:e}",
                        e.name(),
                        lqr.solution.residual
                    );
                    let (a, b) = match dt {
                        None => (lqr.point.a.clone(), lqr.point.b.clone()),
                        Some(dt) => {
                            dpend_control::discretize(&lqr.point.a, &lqr.point.b, dt).expect("zoh")
                        }
                    };
                    cases.push((a, b, q.clone(), r.clone(), dt));
                    ours.push((format!("{name} {} {input:?} {dt:?}", e.name()), lqr));
                }
            }
        }
    }
    let theirs = scipy(&cases);

    assert_eq!(theirs.len(), ours.len());
    for ((what, lqr), s_py) in ours.iter().zip(&theirs) {
        let s_py = DMatrix::from_row_slice(4, 4, s_py);
        let rel = (&lqr.solution.s - &s_py).norm() / s_py.norm();
        // Where the two differ by more than 1e-9, SciPy's answer must be the
        // worse one: its residual (ours is below 1e-10, asserted above) at
        // least 100 times larger. The case that needs this is the point-mass
        // pendulum's upright elbow design at 2 ms (S ~ 1e8): SciPy's S is
        // 2.9e-9 from the solution computed in 50-digit arithmetic, ours
        // 5.7e-11 (scripts/riccati-check.py).
        if rel >= 1e-9 {
            let (ca, cb) = match lqr.period {
                None => (lqr.point.a.clone(), lqr.point.b.clone()),
                Some(dt) => dpend_control::discretize(&lqr.point.a, &lqr.point.b, dt).expect("zoh"),
            };
            let theirs = match lqr.period {
                None => dpend_control::riccati::care_residual_of(&ca, &cb, &lqr.q, &lqr.r, &s_py),
                Some(_) => {
                    dpend_control::riccati::dare_residual_of(&ca, &cb, &lqr.q, &lqr.r, &s_py)
                }
            }
            .expect("residual");
            assert!(
                rel < 1e-7 && theirs > 100.0 * lqr.solution.residual,
                "{what}: S differs from SciPy's by {rel:e}; residuals: ours {:e}, SciPy's {theirs:e}",
                lqr.solution.residual
            );
            eprintln!("{what}: S differs from SciPy's by {rel:e}; residuals: ours {:e}, SciPy's {theirs:e}", lqr.solution.residual);
            continue;
        }
        // K from SciPy's S, the same formula either way.
        let (a, b, r) = (&lqr.point.a, &lqr.point.b, &lqr.r);
        let k_py = match lqr.period {
            None => r.clone().try_inverse().expect("R") * b.transpose() * &s_py,
            Some(dt) => {
                let (ad, bd) = dpend_control::discretize(a, b, dt).expect("zoh");
                let m = r + bd.transpose() * &s_py * &bd;
                m.try_inverse().expect("R + BᵀSB") * bd.transpose() * &s_py * ad
            }
        };
        let relk = (&lqr.solution.k - &k_py).norm() / k_py.norm();
        assert!(relk < 1e-9, "{what}: K differs from SciPy's by {relk:e}");
    }
}

#[test]
fn the_zoh_discretisation_matches_scipys() {
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for (_, p) in models() {
        for e in EQUILIBRIA {
            let (q, r) = weights(Input::Both);
            let lqr =
                design(&p, Target::Equilibrium(e), Input::Both, &q, &r, None).expect("design");
            for dt in [0.002, 0.05] {
                let (ad, bd) =
                    dpend_control::discretize(&lqr.point.a, &lqr.point.b, dt).expect("zoh");
                cases.push((
                    lqr.point.a.clone(),
                    lqr.point.b.clone(),
                    q.clone(),
                    r.clone(),
                    Some(-dt),
                ));
                ours.push((ad, bd));
            }
        }
    }
    for ((ad, bd), py) in ours.iter().zip(scipy(&cases)) {
        let pa = DMatrix::from_row_slice(4, 4, &py[..16]);
        let pb = DMatrix::from_row_slice(4, 2, &py[16..]);
        assert!((ad - &pa).norm() < 1e-13 * pa.norm(), "{ad} vs {pa}");
        assert!(
            (bd - &pb).norm() < 1e-13 * pb.norm().max(1e-300),
            "{bd} vs {pb}"
        );
    }
}

#[test]
fn lqr_at_up_up_catches_a_five_degree_push_at_the_rate_of_its_eigenvalues() {
    let p = platform();
    for input in INPUTS {
        let (q, r) = weights(input);
        let lqr = design(&p, Target::Equilibrium(UP_UP), input, &q, &r, None).expect("design");
        let slowest = lqr
            .solution
            .eigenvalues
            .iter()
            .map(|(re, _)| *re)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut c = LqrController::new(&lqr);
        let plant = Plant {
            pendulum: p,
            friction: Friction::default(),
        };
        let opts = LoopOptions {
            t_end: 10.0,
            rate: 4000.0,
            input,
            ..LoopOptions::default()
        };
        let d = 5f64.to_radians();
        let tr = simulate(
            &plant,
            &mut c,
            [std::f64::consts::PI + d, -d, 0.0, 0.0],
            &opts,
        )
        .expect("run");
        let err = |x: &[f64; 4]| c.error(x).iter().map(|v| v * v).sum::<f64>().sqrt();
        let last = err(tr.x.last().expect("samples"));
        assert!(last < 1e-6, "{input:?}: error {last:e} after 10 s");
        // Decay: the envelope of |e| over windows of 0.5 s, fitted between 1 and 4 s.
        let win = |a: f64| {
            tr.t.iter()
                .zip(&tr.x)
                .filter(|(t, _)| **t >= a && **t < a + 0.5)
                .map(|(_, x)| err(x))
                .fold(0.0, f64::max)
        };
        let rate = (win(3.5).ln() - win(1.0).ln()) / 2.5;
        assert!(
            (rate - slowest).abs() < 0.1 * slowest.abs(),
            "{input:?}: decay {rate} vs slowest eigenvalue {slowest}"
        );
    }
}

#[test]
fn unstabilisable_requests_are_refused() {
    // Without gravity the free double link's rigid rotation cannot be moved
    // by the elbow alone: the eigenvalue 0 of A stays.
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 0.0).expect("model");
    let (q, r) = weights(Input::Elbow);
    let e = design(&p, Target::Equilibrium(UP_UP), Input::Elbow, &q, &r, None).unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::Riccati(RiccatiError::NotStabilisable { .. })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("not stabilisable"), "{e}");
    // An acrobot cannot hold link 1 horizontal.
    let e = design(
        &platform(),
        Target::Held([1.0, 0.0]),
        Input::Elbow,
        &q,
        &r,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("needs a shoulder torque"), "{e}");
}
