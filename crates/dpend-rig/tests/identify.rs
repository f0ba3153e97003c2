//! The filter against SciPy and NumPy, the regressor against the rig's own
//! equations and dpend's pendulum, identification of a synthetic log made
//! by dpend from known parameters, and the targets on the real recordings
//! (`data/dfki/`).
//!
//! The SciPy/NumPy reference values are `tests/data/scipy_filter.txt`;
//! regenerate them with
//! `python3 scripts/filter_reference.py > crates/dpend-rig/tests/data/scipy_filter.txt`
//! (NumPy and SciPy needed; the file's first line names the versions).

#![allow(clippy::unwrap_used)]

use dpend_models::{RigParams, RIG_COULOMB_SHARPNESS};
use dpend_ode::{solve, Dop853, Dopri5Options, Output};
use dpend_rig::filter::{derivative, lfilter_zi, Butterworth};
use dpend_rig::identify::{
    base_parameters, fit, fitted_params, parse_fix, prepare, regressor, torque_rmse, Known,
    Preprocess, Status, BASE_KEYS,
};
use dpend_rig::{read_params, Log, RigError, TorqueSource};
use std::collections::HashMap;
use std::path::PathBuf;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// The fixture's lines: `KIND ARGS` → values.
fn scipy() -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/scipy_filter.txt"),
    )
    .unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (k, v) = l.split_once(" : ").unwrap();
            let v = v.split(' ').map(|x| x.parse::<f64>().unwrap()).collect();
            (k.trim().to_string(), v)
        })
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    let scale = max_abs(want).max(1e-300);
    let worst = got
        .iter()
        .zip(want)
        .fold(0.0f64, |m, (g, w)| m.max((g - w).abs()))
        / scale;
    eprintln!("{what}: worst relative difference {worst:.2e}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= rel * scale,
            "{what}[{k}]: {g} vs SciPy's {w} (scale {scale})"
        );
    }
}

#[test]
fn butterworth_designs_match_scipy() {
    let r = scipy();
    let mut n = 0;
    for (key, b) in r.iter().filter(|(k, _)| k.starts_with("butter.b ")) {
        let args: Vec<f64> = key[9..].split(' ').map(|x| x.parse().unwrap()).collect();
        let f = Butterworth::low_pass(args[0] as usize, args[1], args[2]).unwrap();
        let rest = &key[9..];
        assert_close(key, &f.b, b, 1e-13);
        assert_close(
            &format!("butter.a {rest}"),
            &f.a,
            &r[&format!("butter.a {rest}")],
            1e-13,
        );
        // The steady state of SciPy's coefficients (it depends on their
        // last bits: Σa is tiny at a low cut-off) against the exact
        // solution of lfilter_zi's system, and against SciPy's LU solution
        // of it, which loses up to ~1e-10 there (condition number ~1e8).
        let zi = lfilter_zi(b, &r[&format!("butter.a {rest}")]);
        assert_close(
            &format!("zi.exact {rest}"),
            &zi,
            &r[&format!("zi.exact {rest}")],
            1e-14,
        );
        assert_close(&format!("zi {rest}"), &zi, &r[&format!("zi {rest}")], 1e-9);
        n += 1;
    }
    assert_eq!(n, 8, "the fixture's designs");
}

#[test]
fn filtfilt_matches_scipy() {
    let r = scipy();
    let x = &r["signal.x"];
    let mut n = 0;
    for (key, y) in r.iter().filter(|(k, _)| k.starts_with("filtfilt.y ")) {
        let args: Vec<f64> = key[11..].split(' ').map(|x| x.parse().unwrap()).collect();
        let f = Butterworth::low_pass(args[0] as usize, args[1], args[2]).unwrap();
        let got = f.filtfilt(&x[..y.len()]).unwrap();
        // Order 8 loses a few more digits in the recursion (6e-12).
        assert_close(key, &got, y, 2e-11);
        n += 1;
    }
    assert_eq!(n, 6);
    // One sample fewer than SciPy's shortest input is refused, as SciPy does.
    let f = Butterworth::low_pass(2, 10.0, 100.0).unwrap();
    assert_eq!(f.padlen(), 9);
    let e = f.filtfilt(&x[..9]).unwrap_err().to_string();
    assert!(e.contains("more than 9"), "{e}");
}

#[test]
fn derivative_matches_numpy_gradient() {
    let r = scipy();
    let d = derivative(&r["gradient.t"], &r["gradient.f"]).unwrap();
    assert_close("gradient", &d, &r["gradient.d"], 1e-12);
}

#[test]
fn designs_outside_their_range_are_refused() {
    let e = |o: usize, fc: f64, fs: f64| Butterworth::low_pass(o, fc, fs).unwrap_err();
    assert!(e(0, 5.0, 500.0).to_string().contains("order 0"));
    assert!(e(9, 5.0, 500.0).to_string().contains("1 to 8"));
    assert!(e(4, 250.0, 500.0).to_string().contains("below half"));
    assert!(e(4, -1.0, 500.0).to_string().contains("> 0"));
    assert!(e(4, f64::NAN, 500.0).to_string().contains("cut-off"));
    assert!(e(4, 5.0, 0.0).to_string().contains("rate"));
    // Order 8 at a cut-off 1/1000 of the rate: the transfer function's
    // coefficients no longer hold a low-pass (SciPy returns them anyway).
    let err = e(8, 0.25, 500.0);
    assert!(
        matches!(err, RigError::Filter { .. }) && err.to_string().contains("lower the order"),
        "{err}"
    );
}

/// The transient of order 1 in closed form: `h_k = b0 (1 + p) p^(k−1)`
/// for `k >= 1` (pole `p = −a1`), its peak at `k = 1`, so the last sample
/// above 1e-3 of the peak is `k = 1 + ⌊ln 1e-3 / ln p⌋` (for `0 < p < 1`,
/// cut-offs below a quarter of the rate).
#[test]
fn the_transient_is_where_the_impulse_response_ends() {
    for (fc, fs) in [(5.0, 500.0), (1.0, 1000.0), (20.0, 100.0)] {
        let f = Butterworth::low_pass(1, fc, fs).unwrap();
        let p = -f.a[1];
        let last = 1.0 + (1e-3f64.ln() / p.ln()).floor();
        assert_eq!(f.transient(), (last + 1.0) / fs, "{fc} {fs}");
    }
    // Longer for higher orders and lower cut-offs; refused below a millionth.
    let t = |o: usize, fc: f64| Butterworth::low_pass(o, fc, 500.0).unwrap().transient();
    assert!(t(4, 5.0) > t(2, 5.0) && t(4, 5.0) > t(4, 10.0));
    assert!((0.5..0.7).contains(&t(4, 5.0)), "{}", t(4, 5.0));
    assert!(Butterworth::low_pass(1, 1e-4, 500.0).is_err());
}

/// Second order on non-uniform grids: the error falls 4x when the grid
/// (jittered the same way) is refined 2x, at the interior and at the ends.
#[test]
fn derivative_is_second_order_on_jittered_grids() {
    let f = |t: f64| (3.0 * t).sin() + t * t * t;
    let df = |t: f64| 3.0 * (3.0 * t).cos() + 3.0 * t * t;
    // Spacings h (1 + s[i mod 4]): the same uneven pattern at both ends on
    // every refinement (n − 1 a multiple of 4).
    let s = [0.0, 0.5, -0.3, 0.2];
    let errors = |h: f64| {
        let n = (1.0 / h).round() as usize + 1;
        let mut t = vec![0.0; n];
        for i in 1..n {
            t[i] = t[i - 1] + h * (1.0 + s[i % 4]);
        }
        let v: Vec<f64> = t.iter().map(|&t| f(t)).collect();
        let d = derivative(&t, &v).unwrap();
        let err: Vec<f64> = t.iter().zip(&d).map(|(t, d)| (d - df(*t)).abs()).collect();
        let interior = err[1..n - 1].iter().fold(0.0f64, |m, e| m.max(*e));
        [interior, err[0], err[n - 1]]
    };
    let (a, b) = (errors(1.0 / 40.0), errors(1.0 / 80.0));
    for (k, (ea, eb)) in a.iter().zip(b).enumerate() {
        let order = (ea / eb).log2();
        assert!((1.8..2.3).contains(&order), "part {k}: order {order}");
    }
    // Exact for a quadratic, however uneven the grid.
    let t = [0.0, 0.001, 0.1, 0.13, 0.5, 0.51];
    let v: Vec<f64> = t.iter().map(|t| 2.0 - t + 4.0 * t * t).collect();
    for (t, d) in t.iter().zip(derivative(&t, &v).unwrap()) {
        assert!((d - (8.0 * t - 1.0)).abs() < 1e-9, "{t}: {d}");
    }
    assert!(derivative(&[0.0, 1.0], &[0.0, 1.0]).is_err());
    assert!(derivative(&[0.0, 1.0, 1.0], &[0.0, 1.0, 2.0]).is_err());
}

/// A seeded generator of uniform and normal numbers (splitmix64).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        let u1 = self.uniform(f64::EPSILON, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A rig unlike the DFKI one in every base parameter, with gr = 1.
fn other_rig() -> RigParams {
    RigParams {
        m1: 0.9,
        m2: 0.4,
        l1: 0.25,
        l2: 0.35,
        r1: 0.11,
        r2: 0.2,
        i1: 0.02,
        i2: 0.021,
        ir: 3e-4,
        gr: 1.0,
        b1: 0.02,
        b2: 0.007,
        cf1: 0.05,
        cf2: 0.03,
        tl1: 5.0,
        tl2: 5.0,
        g: 9.8,
    }
}

/// τ from the rig's model as the issue writes it (module doc of
/// `dpend_models::rig`): `M q̈ + C q̇ − G + F`.
fn rig_torque(p: &RigParams, q: [f64; 2], qd: [f64; 2], qdd: [f64; 2]) -> [f64; 2] {
    let m = p.joint_mass_matrix(q[1]);
    let k = p.m2 * p.l1 * p.r2;
    let s2 = q[1].sin();
    let c = [
        [-2.0 * k * s2 * qd[1], -k * s2 * qd[1]],
        [k * s2 * qd[0], 0.0],
    ];
    let s12 = (q[0] + q[1]).sin();
    let g = [
        -p.m1 * p.g * p.r1 * q[0].sin() - p.m2 * p.g * (p.l1 * q[0].sin() + p.r2 * s12),
        -p.m2 * p.g * p.r2 * s12,
    ];
    let f = [
        p.b1 * qd[0] + p.cf1 * (RIG_COULOMB_SHARPNESS * qd[0]).atan(),
        p.b2 * qd[1] + p.cf2 * (RIG_COULOMB_SHARPNESS * qd[1]).atan(),
    ];
    let mut tau = [0.0; 2];
    for i in 0..2 {
        tau[i] =
            m[i][0] * qdd[0] + m[i][1] * qdd[1] + c[i][0] * qd[0] + c[i][1] * qd[1] - g[i] + f[i];
    }
    tau
}

fn y_theta(y: &[[f64; 9]; 2], theta: &[f64; 9]) -> [f64; 2] {
    [0, 1].map(|e| y[e].iter().zip(theta).map(|(a, b)| a * b).sum())
}

#[test]
fn the_regressor_is_the_rigs_equations() {
    let mut rng = Rng(15);
    for p in [RigParams::dfki_c0(), other_rig()] {
        let known = Known::of(&p);
        let theta = base_parameters(&p);
        for _ in 0..200 {
            let q = [rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)];
            let qd = [rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)];
            let qdd = [rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0)];
            let want = rig_torque(&p, q, qd, qdd);
            let got = y_theta(&regressor(&known, q, qd, qdd), &theta);
            let scale = want[0].abs().max(want[1].abs()).max(1.0);
            for e in 0..2 {
                assert!(
                    (got[e] - want[e]).abs() <= 1e-12 * scale,
                    "τ{}: {} vs {} at {q:?} {qd:?} {qdd:?}",
                    e + 1,
                    got[e],
                    want[e]
                );
            }
        }
    }
}

/// The same through dpend's absolute-angle pendulum (canonical momenta):
/// for a random state and torques, its accelerations put into the
/// regressor give back the torques.
#[test]
fn the_regressor_inverts_dpends_pendulum() {
    use dpend_ode::System;
    let mut rng = Rng(42);
    for rig in [RigParams::dfki_c0(), other_rig()] {
        let known = Known::of(&rig);
        let theta = base_parameters(&rig);
        for _ in 0..100 {
            let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            let qd = [rng.uniform(-8.0, 8.0), rng.uniform(-8.0, 8.0)];
            let tau = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
            let fr = |v: f64, b: f64, cf: f64| b * v + cf * (RIG_COULOMB_SHARPNESS * v).atan();
            let f = [fr(qd[0], rig.b1, rig.cf1), fr(qd[1], rig.b2, rig.cf2)];
            // Joint torques net of friction as generalised forces in
            // absolute angles: Q1 = u1 − u2, Q2 = u2.
            let u = [tau[0] - f[0], tau[1] - f[1]];
            let p = rig
                .pendulum()
                .unwrap()
                .with_forces(move |_t: f64, _y: &[f64; 4], _w: [f64; 2]| [u[0] - u[1], u[1]]);
            let (w1, w2) = (qd[0], qd[0] + qd[1]);
            let y = p
                .canonical_from_velocities([q[0], q[0] + q[1], w1, w2])
                .unwrap();
            let dy = p.rhs(0.0, &y);
            // p = M(Δ) ω: ṗ = Ṁ ω + M ω̇, Ṁ = −K sin Δ Δ̇ off the diagonal.
            let delta = y[0] - y[1];
            let m = p.mass_matrix(delta);
            let k = p.coefficients()[2];
            let md = -k * delta.sin() * (w1 - w2);
            let r = [dy[2] - md * w2, dy[3] - md * w1];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            let a1 = (m[1][1] * r[0] - m[0][1] * r[1]) / det;
            let a2 = (m[0][0] * r[1] - m[1][0] * r[0]) / det;
            let qdd = [a1, a2 - a1];
            let got = y_theta(&regressor(&known, q, qd, qdd), &theta);
            for e in 0..2 {
                assert!(
                    (got[e] - tau[e]).abs() <= 1e-11,
                    "τ{}: {} vs {}",
                    e + 1,
                    got[e],
                    tau[e]
                );
            }
        }
    }
}

#[test]
fn fitted_parameters_map_back_to_the_rigs_keys() {
    for rig in [RigParams::dfki_c0(), other_rig()] {
        let theta = base_parameters(&rig);
        let back = fitted_params(&theta, &rig).unwrap();
        for (k, (a, b)) in dpend_models::RIG_KEYS
            .iter()
            .zip(rig.values().iter().zip(back.values()))
        {
            assert!((a - b).abs() <= 1e-14 * a.abs().max(1e-3), "{k}: {a} {b}");
        }
        // Another split of the same base parameters: the same dynamics.
        let other = RigParams {
            m2: rig.m2 * 1.5,
            m1: rig.m1 * 0.5,
            ..rig
        };
        let split = fitted_params(&theta, &other).unwrap();
        let (bt, st) = (base_parameters(&split), theta);
        for j in 0..9 {
            assert!((bt[j] - st[j]).abs() <= 1e-14, "{}", BASE_KEYS[j]);
        }
    }
    // An estimate that is no pendulum is refused, naming why.
    let mut theta = base_parameters(&RigParams::dfki_c0());
    theta[1] = -0.1;
    let e = fitted_params(&theta, &RigParams::dfki_c0())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a valid rig"), "{e}");
}

#[test]
fn fix_lists_are_checked() {
    assert_eq!(parse_fix("").unwrap(), vec![]);
    assert_eq!(
        parse_fix("Ir=0,L1=0.05").unwrap(),
        vec![(2, 0.0), (0, 0.05)]
    );
    for (text, what) in [
        ("b3=1", "`b3` is not a base parameter"),
        ("l1=1", "did you mean `L1`?"),
        ("b1", "not KEY=VALUE"),
        ("b1=x", "finite number"),
        ("b1=inf", "finite number"),
        ("cf1=-0.1", "must be >= 0"),
        ("b1=1,b1=2", "held twice"),
    ] {
        let e = parse_fix(text).unwrap_err().to_string();
        assert!(e.contains(what), "{text}: {e}");
    }
}

/// A log in the plain layout: time, pos1, pos2, vel1, vel2, tau1, tau2.
fn plain_log(rows: &[[f64; 7]]) -> String {
    let mut s = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Simulate `rig` (dpend's pendulum with the rig's friction and a
/// multi-sine torque as generalised forces) and sample it at about 500 Hz
/// with jittered stamps and a gap, with seeded noise on the angles and
/// torques.
fn synthetic_log(rig: &RigParams, seed: u64, t_end: f64) -> String {
    let torque = |t: f64| -> [f64; 2] {
        let w = std::f64::consts::TAU;
        [
            0.5 * (w * 0.45 * t).sin()
                + 0.35 * (w * 1.3 * t + 1.0).sin()
                + 0.25 * (w * 2.2 * t + 2.0).sin(),
            0.3 * (w * 0.8 * t + 0.5).sin()
                + 0.2 * (w * 1.7 * t + 1.5).sin()
                + 0.12 * (w * 2.9 * t).sin(),
        ]
    };
    let r = *rig;
    let friction = move |v: f64, b: f64, cf: f64| b * v + cf * (RIG_COULOMB_SHARPNESS * v).atan();
    let p = rig
        .pendulum()
        .unwrap()
        .with_forces(move |t: f64, _y: &[f64; 4], w: [f64; 2]| {
            let tau = torque(t);
            let (qd1, qd2) = (w[0], w[1] - w[0]);
            let u1 = tau[0] - friction(qd1, r.b1, r.cf1);
            let u2 = tau[1] - friction(qd2, r.b2, r.cf2);
            [u1 - u2, u2]
        });
    let mut rng = Rng(seed);
    let mut stamps = Vec::new();
    let mut k = 0usize;
    loop {
        // A gap of 6 missing samples at 3 s.
        if k == 1500 {
            k += 6;
        }
        let t = 0.002 * k as f64 + rng.uniform(-2e-4, 2e-4);
        if t > t_end {
            break;
        }
        stamps.push(t.max(0.0));
        k += 1;
    }
    let y0 = p.canonical_from_velocities([0.0; 4]).unwrap();
    let mut s = Dop853::new(
        p,
        0.0,
        y0,
        t_end,
        Dopri5Options::with_tol(1e-11, 1e-11).unwrap(),
    )
    .unwrap();
    let sol = solve(&mut s, &Output::At(stamps.clone()), &[]).unwrap();
    let rows: Vec<[f64; 7]> = sol
        .t
        .iter()
        .zip(&sol.y)
        .map(|(&t, y)| {
            let [w1, w2] = p.velocities(y);
            let tau = torque(t);
            [
                t,
                y[0] + 6e-5 * rng.normal(),
                y[1] - y[0] + 6e-5 * rng.normal(),
                w1,
                w2 - w1,
                tau[0] + 0.01 * rng.normal(),
                tau[1] + 0.01 * rng.normal(),
            ]
        })
        .collect();
    plain_log(&rows)
}

/// Identification of a log dpend made from known parameters recovers them
/// within a few standard errors.
#[test]
fn identification_recovers_a_synthetic_rigs_parameters() {
    let rig = other_rig();
    let text = synthetic_log(&rig, 7, 20.0);
    let log = Log::parse(&text, "synthetic.csv").unwrap();
    let pre = Preprocess {
        cutoff: 10.0,
        ..Preprocess::default()
    };
    let known = Known::of(&rig);
    let data = prepare(&log, &known, &pre).unwrap();
    assert_eq!(data.gaps, 1);
    let f = fit(std::slice::from_ref(&data), &[]).unwrap();
    let truth = base_parameters(&rig);
    for j in 0..9 {
        let (se, hac) = (f.std_error[j].unwrap(), f.std_error_hac[j].unwrap());
        eprintln!(
            "{:4} {:12.6e} ± {:9.2e} (hac {:9.2e}) truth {:12.6e}  z = {:6.2} (hac {:6.2})",
            BASE_KEYS[j],
            f.theta[j],
            se,
            hac,
            truth[j],
            (f.theta[j] - truth[j]) / se,
            (f.theta[j] - truth[j]) / hac
        );
    }
    eprintln!(
        "cond {} scaled {} sigma {}",
        f.condition, f.condition_scaled, f.sigma
    );
    for j in 0..9 {
        assert_eq!(f.status[j], Status::Fitted);
        let se = f.std_error_hac[j].unwrap();
        let z = (f.theta[j] - truth[j]) / se;
        assert!(z.abs() < 4.0, "{}: z = {z}", BASE_KEYS[j]);
        let rel = (f.theta[j] / truth[j] - 1.0).abs();
        assert!(rel < 0.05, "{}: off by {rel}", BASE_KEYS[j]);
    }
    // What the residuals' correlation does to the plain standard errors:
    // the truth lies many of them away (8.9 for mr2 here).
    let worst = (0..9)
        .map(|j| ((f.theta[j] - truth[j]) / f.std_error[j].unwrap()).abs())
        .fold(0.0f64, f64::max);
    assert!(worst > 4.0, "{worst}");
    // The fit explains the torques to 0.01 N m of the 0.5-1 N m they reach.
    let e = torque_rmse(&data, &f.theta);
    assert!(e.total < 0.012, "{e:?}");
}

fn dfki(name: &str, known: &Known, pre: &Preprocess) -> dpend_rig::identify::Prepared {
    let log = Log::read(&repo(&format!("data/dfki/{name}.csv"))).unwrap();
    prepare(&log, known, pre).unwrap()
}

/// The torque RMSE on `b` of a fit on `a`, and of the given parameters.
fn cross(
    a: usize,
    b: usize,
) -> (
    f64,
    f64,
    dpend_rig::identify::Fit,
    dpend_rig::identify::Prepared,
) {
    let prior = read_params(&repo("data/dfki/model_parameters.yml")).unwrap();
    let known = Known::of(&prior);
    let pre = Preprocess::default();
    let name = |k: usize| format!("trajectory_0{k}");
    let (da, db) = (dfki(&name(a), &known, &pre), dfki(&name(b), &known, &pre));
    let f = fit(std::slice::from_ref(&da), &[]).unwrap();
    let fitted = torque_rmse(&db, &f.theta).total;
    let given = torque_rmse(&db, &base_parameters(&prior)).total;
    eprintln!("fitted on {a}: torque RMSE on {b} {fitted:.4} N m, the given file's {given:.4}");
    (fitted, given, f, da)
}

/// The target: fitted on one recording, the torque RMSE on the
/// other no larger than that of the parameter file identified for the rig
/// (defaults: order 4, 5 Hz). Fitted on trajectory_01: 0.137 N m on
/// trajectory_00 against the file's 0.141.
#[test]
fn fitted_on_trajectory_01_predicts_trajectory_00_as_well_as_the_rigs_file() {
    let (fitted, given, f, _) = cross(1, 0);
    assert!(fitted <= given, "{fitted} > {given}");
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    assert!(f.status.iter().all(|s| *s == Status::Fitted));
}

/// The other way round the target is not met, and cannot be by a fit on
/// trajectory_00 alone: both joints are driven there at one frequency
/// (1.6 Hz), where inertia and gravity trade off (−ω² L1 against g mr1),
/// and the fit lands on a lighter pendulum that predicts trajectory_01
/// (driven at 0.8 Hz) much worse than the file (0.216 against 0.083 N m;
/// docs/identification.md). What the report must do is say that the
/// estimate is doubtful: three estimates come out negative and are held at
/// their bound. (If a better method meets the target here, this test fails:
/// update it and the documented numbers.)
#[test]
fn trajectory_00_alone_does_not_determine_the_rig() {
    let (fitted, given, f, d) = cross(0, 1);
    assert!(fitted > 2.0 * given, "{fitted} vs {given}");
    let at_bound: Vec<&str> = (0..9)
        .filter(|&j| f.status[j] == Status::AtBound)
        .map(|j| BASE_KEYS[j])
        .collect();
    assert_eq!(at_bound, ["Ir", "b1", "cf1"]);
    assert_eq!(f.warnings.len(), 3, "{:?}", f.warnings);
    // The bounded solution is optimal (Karush–Kuhn–Tucker, from the data
    // directly): the gradient of the RSS vanishes for the estimated
    // parameters and points into the allowed range for those at 0.
    let mut grad = [0.0; 9];
    let mut scale = [0.0; 9];
    for (k, rows) in d.y.iter().enumerate() {
        for (e, row) in rows.iter().enumerate() {
            let r: f64 = row.iter().zip(&f.theta).map(|(a, b)| a * b).sum::<f64>() - d.tau[e][k];
            for j in 0..9 {
                grad[j] += row[j] * r;
                scale[j] += row[j] * row[j];
            }
        }
    }
    let rss = f.rss;
    for j in 0..9 {
        // The gradient in units of the column norm and the residual norm.
        let g = grad[j] / (scale[j].sqrt() * rss.sqrt());
        match f.status[j] {
            Status::Fitted => assert!(g.abs() < 1e-9, "{}: {g}", BASE_KEYS[j]),
            Status::AtBound => assert!(g > 0.0, "{}: {g}", BASE_KEYS[j]),
            Status::Fixed => unreachable!(),
        }
    }
    // The gravity moment of link 1 comes out a fifth of the file's, many
    // (correlation-allowing) standard errors away.
    let prior = base_parameters(&read_params(&repo("data/dfki/model_parameters.yml")).unwrap());
    assert!((prior[3] - f.theta[3]) > 10.0 * f.std_error_hac[3].unwrap());
}

/// Gaps in the time stamps and the ends lose the filter's transient; bad
/// logs and options are refused naming the file.
#[test]
fn prepare_trims_ends_and_gaps_and_refuses_what_it_cannot_filter() {
    let rows: Vec<[f64; 7]> = (0..3000)
        .map(|k| {
            let t = 0.002 * k as f64 + if k >= 1000 { 0.05 } else { 0.0 };
            let q = (2.0 * t).sin();
            [t, q, 0.5 * q, 0.0, 0.0, 0.1 * q, 0.05 * q]
        })
        .collect();
    let log = Log::parse(&plain_log(&rows), "gap.csv").unwrap();
    let known = Known::of(&RigParams::dfki_c0());
    let d = prepare(&log, &known, &Preprocess::default()).unwrap();
    assert_eq!((d.rows, d.gaps), (3000, 1));
    let trim = Butterworth::low_pass(4, 5.0, d.rate).unwrap().transient();
    assert_eq!(d.trim, trim);
    let (t_gap0, t_gap1) = (rows[999][0], rows[1000][0]);
    assert!(d.t.iter().all(|&t| t >= trim && t <= rows[2999][0] - trim));
    assert!(d.t.iter().all(|&t| t < t_gap0 - trim || t > t_gap1 + trim));
    // Everything else is kept (to within a sample at each cut).
    let span = rows[2999][0] - 4.0 * trim - (t_gap1 - t_gap0);
    assert!(
        ((d.len() as f64) * 0.002 - span).abs() < 0.01,
        "{}",
        d.len()
    );
    // The derivatives on the filtered stamps: sin(2t) is well below 5 Hz.
    for (k, &t) in d.t.iter().enumerate().step_by(97) {
        assert!((d.qd[0][k] - 2.0 * (2.0 * t).cos()).abs() < 1e-3, "{t}");
        assert!((d.qdd[0][k] + 4.0 * (2.0 * t).sin()).abs() < 1e-2, "{t}");
    }
    let e = |pre: Preprocess| prepare(&log, &known, &pre).unwrap_err().to_string();
    let msg = e(Preprocess {
        cutoff: 300.0,
        ..Preprocess::default()
    });
    assert!(
        msg.contains("gap.csv") && msg.contains("below half"),
        "{msg}"
    );
    let msg = e(Preprocess {
        torque: dpend_rig::TorqueSource::Commanded,
        ..Preprocess::default()
    });
    assert!(msg.contains("plain layout"), "{msg}");
    let msg = e(Preprocess {
        trim: Some(4.0),
        ..Preprocess::default()
    });
    assert!(msg.contains("no samples are left"), "{msg}");
    let short = Log::parse(&plain_log(&rows[..12]), "short.csv").unwrap();
    let msg = prepare(&short, &known, &Preprocess::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("short.csv") && msg.contains("more than 15"),
        "{msg}"
    );
}

/// Held parameters stay where they are put; the rest is fitted as if they
/// were known, and a regressor column that is zero is refused by name.
#[test]
fn held_parameters_and_unmoving_joints() {
    let rig = other_rig();
    let known = Known::of(&rig);
    let log = Log::parse(&synthetic_log(&rig, 3, 8.0), "s.csv").unwrap();
    let pre = Preprocess {
        cutoff: 10.0,
        ..Preprocess::default()
    };
    let d = prepare(&log, &known, &pre).unwrap();
    let truth = base_parameters(&rig);
    let fix = parse_fix("b1=0.02,cf1=0.05").unwrap();
    let f = fit(std::slice::from_ref(&d), &fix).unwrap();
    assert_eq!((f.theta[5], f.theta[7]), (0.02, 0.05));
    assert_eq!((f.status[5], f.status[7]), (Status::Fixed, Status::Fixed));
    assert!(f.std_error[5].is_none() && f.estimated.len() == 7);
    for j in f.estimated.iter().copied() {
        assert!(
            (f.theta[j] / truth[j] - 1.0).abs() < 0.05,
            "{}",
            BASE_KEYS[j]
        );
    }
    for bad in [
        vec![(12, 1.0)],
        vec![(5, -1.0)],
        vec![(0, f64::NAN)],
        vec![(1, 1.0), (1, 2.0)],
    ] {
        let e = fit(std::slice::from_ref(&d), &bad).unwrap_err().to_string();
        assert!(e.contains("held") || e.contains("hold"), "{bad:?}: {e}");
    }
    // A shoulder held still: b1 and cf1 have zero columns.
    let rows: Vec<[f64; 7]> = (0..2000)
        .map(|k| {
            let t = 0.002 * k as f64;
            [t, 0.0, (3.0 * t).sin(), 0.0, 0.0, 0.3, (3.0 * t).sin()]
        })
        .collect();
    let still = Log::parse(&plain_log(&rows), "still.csv").unwrap();
    let d = prepare(&still, &known, &Preprocess::default()).unwrap();
    let e = fit(std::slice::from_ref(&d), &[]).unwrap_err().to_string();
    assert!(
        e.contains("cannot determine L1 (= I1 + m2 l1²), mr1 (= m1 r1 + m2 l1), b1, cf1")
            && e.contains("shoulder never moves"),
        "{e}"
    );
    // Held, they leave the elbow's parameters to fit: the fit goes through.
    let f = fit(&[d], &parse_fix("L1=0.05,mr1=0.2,b1=0,cf1=0").unwrap()).unwrap();
    let held = f.status.iter().filter(|s| **s == Status::Fixed).count();
    assert_eq!((held, f.theta[0], f.theta[3]), (4, 0.05, 0.2));
}

/// The replay validation: the rig's file replays trajectory_00 as the rig's
/// own simulator does (0.084647, 0.114024 rad, the NumPy reference of
/// `tests/data/rig_simulator.py`), and the parameters fitted on
/// trajectory_01 do worse (0.0966, 0.1412 rad): the replay target is
/// not met (docs/identification.md). If a better fit meets it, this test
/// fails: update it and the documented numbers.
#[test]
fn replay_validation_of_the_fit_and_the_file_on_trajectory_00() {
    use dpend_rig::identify::{fitted_params, replay_validation};
    let prior = read_params(&repo("data/dfki/model_parameters.yml")).unwrap();
    let log00 = Log::read(&repo("data/dfki/trajectory_00.csv")).unwrap();
    let given = replay_validation(&log00, &prior, TorqueSource::Measured).unwrap();
    assert!(
        (given.rms[0] - 0.084647).abs() < 2e-6 && (given.rms[1] - 0.114024).abs() < 2e-6,
        "{given:?}"
    );
    let (_, _, f, _) = cross(1, 0);
    let fitted = fitted_params(&f.theta, &prior).unwrap();
    let r = replay_validation(&log00, &fitted, TorqueSource::Measured).unwrap();
    assert!(
        r.rms[0] > given.rms[0] && r.rms[1] > given.rms[1],
        "{r:?} vs {given:?}"
    );
    assert!(
        (r.rms[0] - 0.0966).abs() < 1e-3 && (r.rms[1] - 0.1412).abs() < 1e-3,
        "{r:?}"
    );
}

// ---------------------------------------------------------------------
// The output-error refinement (dpend_rig::refine).

use dpend_rig::refine::{refine_output_error, shooting, JointModel, RefineOptions, SegmentStart};

/// The replay RMS per joint of `theta` on `log` through the refinement's
/// own simulator (whole record, the log's first row as the start).
fn joint_replay(log: &Log, theta: &[f64; 9], prior: &RigParams) -> [f64; 2] {
    let whole = RefineOptions {
        segment: f64::INFINITY,
        start: SegmentStart::Measured,
        ..RefineOptions::default()
    };
    let sh = shooting(log, &Preprocess::default(), prior.torque_limits(), &whole).unwrap();
    let s = sh.segments[0];
    assert_eq!((s.first, s.end), (0, sh.t.len()));
    let m = JointModel {
        theta: *theta,
        known: Known::of(prior),
        offset: [0.0; 2],
    };
    let mut r = Vec::new();
    assert!(m.residuals(&sh, s.first, s.end, s.start, &mut r));
    let n = (r.len() / 2) as f64;
    [0, 1].map(|j| (r.iter().skip(j).step_by(2).map(|e| e * e).sum::<f64>() / n).sqrt())
}

/// The refinement's simulator (joint coordinates, base parameters) is the
/// model `dpend replay` integrates (absolute angles, canonical momenta):
/// the same RK4 on the same grid in other variables, so the whole-record
/// errors agree to the RK4's discretisation error.
#[test]
fn the_refinements_simulator_is_the_replays_model() {
    let prior = read_params(&repo("data/dfki/model_parameters.yml")).unwrap();
    for name in ["trajectory_00", "trajectory_01"] {
        let log = Log::read(&repo(&format!("data/dfki/{name}.csv"))).unwrap();
        let want = dpend_rig::identify::replay_validation(&log, &prior, TorqueSource::Measured)
            .unwrap()
            .rms;
        let got = joint_replay(&log, &base_parameters(&prior), &prior);
        eprintln!("{name}: replay {want:?}, joint-space {got:?}");
        for j in 0..2 {
            assert!(
                (got[j] - want[j]).abs() < 1e-7,
                "{name} q{}: {got:?} {want:?}",
                j + 1
            );
        }
    }
}

/// A synthetic log whose torques act as a zero-order hold on its stamps
/// (as a rig's motor controller applies each command until the next): the
/// multi-sine torques of [`synthetic_log`] at the jittered stamps (with its
/// gap) held through each interval, the motion integrated by `dpend
/// replay`'s adaptive Dormand–Prince at 1e-11 from rest, then the noise of
/// [`synthetic_log`] on the logged angles and torques.
fn synthetic_zoh_log(rig: &RigParams, seed: u64, t_end: f64) -> String {
    let w = std::f64::consts::TAU;
    let mut rng = Rng(seed);
    let mut t = Vec::new();
    let mut k = 0usize;
    loop {
        if k == 1500 {
            k += 6;
        }
        let tk = 0.002 * k as f64 + rng.uniform(-2e-4, 2e-4);
        if tk > t_end {
            break;
        }
        t.push(tk.max(0.0));
        k += 1;
    }
    let tau: [Vec<f64>; 2] = [
        t.iter()
            .map(|&t| {
                0.5 * (w * 0.45 * t).sin()
                    + 0.35 * (w * 1.3 * t + 1.0).sin()
                    + 0.25 * (w * 2.2 * t + 2.0).sin()
            })
            .collect(),
        t.iter()
            .map(|&t| {
                0.3 * (w * 0.8 * t + 0.5).sin()
                    + 0.2 * (w * 1.7 * t + 1.5).sin()
                    + 0.12 * (w * 2.9 * t).sin()
            })
            .collect(),
    ];
    let n = t.len();
    let signals = dpend_rig::Signals {
        t: t.clone(),
        q: [vec![0.0; n], vec![0.0; n]],
        v: [vec![0.0; n], vec![0.0; n]],
        tau: tau.clone(),
        used: ["time", "pos1", "pos2", "vel1", "vel2", "tau1", "tau2"].map(String::from),
    };
    let opts = dpend_rig::ReplayOptions {
        method: dpend_rig::Method::Dopri5 {
            rtol: 1e-11,
            atol: 1e-11,
        },
        ..dpend_rig::ReplayOptions::default()
    };
    let r = dpend_rig::replay_signals(rig, &signals, "synthetic", &opts).unwrap();
    let rows: Vec<[f64; 7]> = (0..n)
        .map(|k| {
            [
                t[k],
                r.sim[0][k] + 6e-5 * rng.normal(),
                r.sim[1][k] + 6e-5 * rng.normal(),
                r.sim[2][k],
                r.sim[3][k],
                tau[0][k] + 0.01 * rng.normal(),
                tau[1][k] + 0.01 * rng.normal(),
            ]
        })
        .collect();
    plain_log(&rows)
}

/// On a log dpend made from known parameters, the torques acting as a
/// zero-order hold as the replay takes them, the refinement recovers them
/// at least as well as the equation-error fit it starts from, and its
/// replay error falls to that of the true parameters (the noise of the
/// logged angles and torques); held parameters stay held.
#[test]
fn output_error_refinement_recovers_a_synthetic_rig() {
    let rig = other_rig();
    let text = synthetic_zoh_log(&rig, 11, 12.0);
    let log = Log::parse(&text, "synthetic.csv").unwrap();
    let pre = Preprocess {
        cutoff: 10.0,
        ..Preprocess::default()
    };
    let known = Known::of(&rig);
    let data = prepare(&log, &known, &pre).unwrap();
    let ls = fit(std::slice::from_ref(&data), &[]).unwrap();
    let truth = base_parameters(&rig);
    let opts = RefineOptions::default();
    let sh = shooting(&log, &pre, rig.torque_limits(), &opts).unwrap();
    // Twelve 1 s segments; the first starts after the filter's transient,
    // the one with the gap (at 3 s) after the transient about it.
    assert_eq!(sh.segments.len(), 12);
    let trim = data.trim;
    assert!(sh.t[sh.segments[0].first] >= sh.t[0] + trim);
    let gap_start = sh.t[sh.segments[3].first];
    assert!(gap_start > 3.012 + trim, "{gap_start}");
    let r = refine_output_error(&[sh], &[], &ls.theta, &[], &rig, &opts).unwrap();
    assert!(r.converged, "{:?}", r.warnings);
    let rel = |t: &[f64; 9], j: usize| (t[j] / truth[j] - 1.0).abs();
    let mut worst = [0.0f64; 2];
    for j in 0..9 {
        eprintln!(
            "{:4} truth {:12.6e}  LS {:12.6e} ({:.2e})  refined {:12.6e} ({:.2e}) ± {:.1e}",
            BASE_KEYS[j],
            truth[j],
            ls.theta[j],
            rel(&ls.theta, j),
            r.theta[j],
            rel(&r.theta, j),
            r.std_error[j].unwrap()
        );
        assert_eq!(r.status[j], Status::Fitted);
        worst[0] = worst[0].max(rel(&ls.theta, j));
        worst[1] = worst[1].max(rel(&r.theta, j));
    }
    eprintln!(
        "worst relative error: LS {:.3e}, refined {:.3e}",
        worst[0], worst[1]
    );
    assert!(worst[1] <= worst[0], "{worst:?}");
    assert!(worst[1] < 0.02, "{worst:?}");
    // The replay error over the whole record, from the first row.
    let truth_rms = joint_replay(&log, &truth, &rig);
    let ls_rms = joint_replay(&log, &ls.theta, &rig);
    let r_rms = joint_replay(&log, &r.theta, &rig);
    eprintln!("replay RMS: truth {truth_rms:?}, LS {ls_rms:?}, refined {r_rms:?}");
    for j in 0..2 {
        assert!(
            r_rms[j] <= 1.5 * truth_rms[j] + 1e-4,
            "q{}: {r_rms:?} vs {truth_rms:?}",
            j + 1
        );
        assert!(r_rms[j] < ls_rms[j], "q{}: {r_rms:?} vs {ls_rms:?}", j + 1);
    }
    // Over the segments, the objective falls from the equation-error
    // estimate's to the true parameters' (what the noise leaves: the torque
    // noise driving the replay, the filtered starts' error), 0.56 and 0.41
    // of the equation-error estimate's here.
    let sh = shooting(&log, &pre, rig.torque_limits(), &opts).unwrap();
    let at_truth = refine_output_error(
        &[sh],
        &[],
        &truth,
        &[],
        &rig,
        &RefineOptions {
            max_iterations: 1,
            ..opts
        },
    )
    .unwrap();
    eprintln!(
        "over the segments: LS {:?}, refined {:?}, truth {:?}",
        r.rms_start, r.rms, at_truth.rms_start
    );
    for j in 0..2 {
        assert!(r.rms[j] <= at_truth.rms_start[j], "q{}", j + 1);
        assert!(r.rms[j] < 0.6 * r.rms_start[j], "q{}", j + 1);
    }
    // Held parameters stay held; the rest is refined as before.
    let fix = parse_fix("b1=0.02,cf2=0.03").unwrap();
    let sh = shooting(&log, &pre, rig.torque_limits(), &opts).unwrap();
    let h = refine_output_error(&[sh], &[], &ls.theta, &fix, &rig, &opts).unwrap();
    assert_eq!((h.theta[5], h.theta[8]), (0.02, 0.03));
    assert_eq!((h.status[5], h.status[8]), (Status::Fixed, Status::Fixed));
    assert!(h.std_error[5].is_none() && h.std_error[8].is_none());
    for j in [0, 1, 3, 4] {
        assert!(rel(&h.theta, j) < 0.02, "{}", BASE_KEYS[j]);
    }
}

/// Bad options are refused naming the option and its range.
#[test]
fn refinement_options_are_checked() {
    let rig = other_rig();
    let log = Log::parse(&synthetic_log(&rig, 5, 3.0), "s.csv").unwrap();
    let pre = Preprocess::default();
    let e = |o: RefineOptions| {
        shooting(&log, &pre, rig.torque_limits(), &o)
            .unwrap_err()
            .to_string()
    };
    let d = RefineOptions::default();
    for (o, what) in [
        (RefineOptions { segment: 0.0, ..d }, "segment 0 s"),
        (
            RefineOptions {
                segment: f64::NAN,
                ..d
            },
            "must be a number of seconds > 0",
        ),
        (
            RefineOptions {
                segment: 0.004,
                ..d
            },
            "at least 5 rows",
        ),
        (
            RefineOptions {
                torque_weight: -1.0,
                ..d
            },
            "torque weight -1",
        ),
        (
            RefineOptions {
                max_iterations: 0,
                ..d
            },
            "at least 1 iteration",
        ),
        (
            RefineOptions {
                tolerance: 1.0,
                ..d
            },
            "(0, 1)",
        ),
    ] {
        let msg = e(o);
        assert!(msg.contains(what), "{what}: {msg}");
    }
    // A start that is no valid rig is refused, not iterated from.
    let sh = shooting(&log, &pre, rig.torque_limits(), &d).unwrap();
    let mut bad = base_parameters(&rig);
    bad[1] = -0.1;
    let msg = refine_output_error(&[sh], &[], &bad, &[], &rig, &d)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("not a valid rig"), "{msg}");
}

/// Fitted on one DFKI recording, refined at the defaults (1 s segments from
/// the filtered state), replayed on the other: the numbers of
/// docs/identification.md. The replay target (no larger an error than the
/// rig's file, 0.0846 and 0.1140 rad on trajectory_00) is met for q2 and
/// missed for q1 by 3 %; the other way round (fitted on trajectory_00) it is
/// missed by far. If a better method meets it, this test fails: update it
/// and the documented numbers.
#[test]
fn output_error_refinement_on_the_dfki_recordings() {
    let prior = read_params(&repo("data/dfki/model_parameters.yml")).unwrap();
    let known = Known::of(&prior);
    let pre = Preprocess::default();
    let read = |k: usize| Log::read(&repo(&format!("data/dfki/trajectory_0{k}.csv"))).unwrap();
    let (log0, log1) = (read(0), read(1));
    let (d0, d1) = (
        prepare(&log0, &known, &pre).unwrap(),
        prepare(&log1, &known, &pre).unwrap(),
    );
    let replay = |log: &Log, theta: &[f64; 9]| {
        let p = fitted_params(theta, &prior).unwrap();
        dpend_rig::identify::replay_validation(log, &p, TorqueSource::Measured)
            .unwrap()
            .rms
    };
    let file = base_parameters(&prior);
    let file_on_0 = replay(&log0, &file);
    let file_on_1 = replay(&log1, &file);
    let refine = |log: &Log, d: &dpend_rig::identify::Prepared, o: RefineOptions| {
        let ls = fit(std::slice::from_ref(d), &[]).unwrap();
        let sh = shooting(log, &pre, prior.torque_limits(), &o).unwrap();
        refine_output_error(&[sh], std::slice::from_ref(d), &ls.theta, &[], &prior, &o).unwrap()
    };
    let near = |got: [f64; 2], want: [f64; 2], what: &str| {
        eprintln!("{what}: {got:?} (documented {want:?})");
        for j in 0..2 {
            assert!(
                (got[j] - want[j]).abs() < 1.5e-3,
                "{what} q{}: {got:?}",
                j + 1
            );
        }
    };
    // Fitted on trajectory_01, the defaults.
    let r = refine(&log1, &d1, RefineOptions::default());
    assert!(r.converged);
    let on0 = replay(&log0, &r.theta);
    near(on0, [0.0869, 0.1130], "fitted on 01, replayed on 00");
    assert!(
        on0[0] > file_on_0[0],
        "the target would be met for q1: {on0:?}"
    );
    assert!(on0[1] < file_on_0[1], "{on0:?} vs {file_on_0:?}");
    // Better than the equation-error fit's 0.0966, 0.1412, and the torque
    // RMSE on trajectory_00 worse than the equation-error fit's 0.137.
    let t0 = torque_rmse(&d0, &r.theta).total;
    assert!((t0 - 0.173).abs() < 2e-3, "{t0}");
    // With the torque equations weighted in (0.3 rad per N m): closest.
    let w = refine(
        &log1,
        &d1,
        RefineOptions {
            torque_weight: 0.3,
            ..RefineOptions::default()
        },
    );
    let on0w = replay(&log0, &w.theta);
    near(
        on0w,
        [0.0855, 0.1133],
        "fitted on 01 with torque weight 0.3, on 00",
    );
    assert!(on0w[0] > file_on_0[0] && on0w[1] < file_on_0[1]);
    // Fitted on trajectory_00: the plain output-error fit from free starts
    // (its best setting) still replays trajectory_01 far worse than the file.
    let f = refine(
        &log0,
        &d0,
        RefineOptions {
            segment: f64::INFINITY,
            start: SegmentStart::Free,
            ..RefineOptions::default()
        },
    );
    let on1 = replay(&log1, &f.theta);
    near(
        on1,
        [0.1192, 0.0923],
        "fitted on 00 (whole record, free start), on 01",
    );
    assert!(
        on1[0] > 1.5 * file_on_1[0] && on1[1] > 1.2 * file_on_1[1],
        "{on1:?} vs {file_on_1:?}"
    );
}

/// A log read from a shifted zero (`q_log = q + δ`, δ = (−0.05, 0.07) rad):
/// the equation-error fit with offsets recovers δ and the parameters
/// (which the plain fit gets wrong), and the replay with offsets recovers δ
/// and brings the replay error down to the noise level.
#[test]
fn angle_offsets_of_a_synthetic_log_are_recovered() {
    use dpend_rig::offsets::{fit_with_offsets, replay_offsets, shift_angles, OffsetOptions};
    use dpend_rig::ReplayOptions;
    let rig = other_rig();
    let delta = [-0.05, 0.07];
    let shift = |log: &Log| shift_angles(log, [-delta[0], -delta[1]]);
    // Equation error.
    let log = shift(&Log::parse(&synthetic_log(&rig, 7, 20.0), "synthetic.csv").unwrap());
    let pre = Preprocess {
        cutoff: 10.0,
        ..Preprocess::default()
    };
    let known = Known::of(&rig);
    let truth = base_parameters(&rig);
    let plain = fit(&[prepare(&log, &known, &pre).unwrap()], &[]).unwrap();
    let o = fit_with_offsets(
        std::slice::from_ref(&log),
        &known,
        &pre,
        &[],
        &OffsetOptions::default(),
    )
    .unwrap();
    eprintln!(
        "offsets {:?} ± {:?}, sigma {} (without {}), {} iterations",
        o.offsets, o.std_error, o.fit.sigma, o.sigma_without, o.iterations
    );
    for j in 0..2 {
        assert!((o.offsets[0][j] - delta[j]).abs() < 1e-3, "{:?}", o.offsets);
        assert!(o.std_error[0][j].unwrap() < 1e-3, "{:?}", o.std_error);
    }
    assert!((o.sigma_without - plain.sigma).abs() < 1e-12);
    assert!(
        o.fit.sigma < 0.5 * plain.sigma,
        "{} {}",
        o.fit.sigma,
        plain.sigma
    );
    let rel = |th: &[f64; 9], j: usize| (th[j] / truth[j] - 1.0).abs();
    for j in 0..9 {
        assert!(
            rel(&o.fit.theta, j) < 0.05,
            "{}: {}",
            BASE_KEYS[j],
            rel(&o.fit.theta, j)
        );
    }
    // The plain fit explains the offsets' gravity torque with wrong
    // parameters.
    let worst = (0..9).map(|j| rel(&plain.theta, j)).fold(0.0, f64::max);
    assert!(worst > 0.1, "{worst}");

    // The validation side: the true parameters held, the log's offsets
    // fitted by equation error. The torque RMSE falls to the fit's own
    // residual level and the offsets come back as the fit's did.
    let (held, d) =
        dpend_rig::offsets::torque_rmse_with_offsets(&log, &known, &pre, &truth).unwrap();
    let logged = torque_rmse(&prepare(&log, &known, &pre).unwrap(), &truth);
    eprintln!(
        "held: offsets {d:?}, RMSE {:?} (as logged {:?})",
        held, logged
    );
    for j in 0..2 {
        assert!((d[j] - delta[j]).abs() < 1e-3, "{d:?}");
    }
    assert!(held.total < 0.2 * logged.total, "{held:?} {logged:?}");
    assert!(held.total < 1.5 * o.fit.sigma, "{held:?} {}", o.fit.sigma);

    // Output error: the replay of a log whose torque is held row to row.
    let log = shift(&Log::parse(&synthetic_zoh_log(&rig, 5, 10.0), "zoh.csv").unwrap());
    let r = replay_offsets(
        &rig,
        &log,
        &ReplayOptions::default(),
        &OffsetOptions::default(),
    )
    .unwrap();
    let plain = dpend_rig::replay(&rig, &log, &ReplayOptions::default()).unwrap();
    eprintln!(
        "replay offsets {:?} ± {:?}; whole {:?} (without {:?})",
        r.offset, r.std_error, r.replay.whole.rms, plain.whole.rms
    );
    for j in 0..2 {
        // Within the replay error itself (the torque noise makes it a
        // random walk of a few mrad), not within the optimistic s.e.
        assert!(
            (r.offset[j] - delta[j]).abs() < r.replay.whole.rms[j],
            "{:?}",
            r.offset
        );
        // The noise on the angles is 6e-5 rad; the torque noise drives
        // the rest.
        assert!(r.replay.whole.rms[j] < 0.01, "{:?}", r.replay.whole);
        assert!(plain.whole.rms[j] > 5.0 * r.replay.whole.rms[j]);
    }
}

/// The DFKI recordings are read from a zero that is not the hanging
/// equilibrium, and each from a different one. On trajectory_00 the
/// equation-error and the output-error estimates (independent: torques
/// explained from the filtered motion, against the motion replayed from the
/// torques) agree to 0.015 rad (to 0.006 on link 2's offset from the
/// vertical, δ1 + δ2), at about (−0.085, +0.11) rad, and with them the rig's
/// file replays trajectory_00 at 0.025, 0.051 rad instead of 0.085, 0.114,
/// with no bias left. On trajectory_01 both put q1's zero 0.01–0.035 rad
/// below the hanging link and q2's 0.035–0.05 above, less than on
/// trajectory_00, but they agree less well (by 0.024 rad on q1): there the
/// model's other errors weigh more beside the offsets'.
#[test]
fn the_dfki_recordings_are_read_from_a_shifted_zero() {
    use dpend_rig::offsets::{fit_with_offsets, replay_offsets, OffsetOptions};
    use dpend_rig::ReplayOptions;
    let prior = read_params(&repo("data/dfki/model_parameters.yml")).unwrap();
    let known = Known::of(&prior);
    let mut found = Vec::new();
    for k in 0..2 {
        let log = Log::read(&repo(&format!("data/dfki/trajectory_0{k}.csv"))).unwrap();
        let o = fit_with_offsets(
            std::slice::from_ref(&log),
            &known,
            &Preprocess::default(),
            &[],
            &OffsetOptions::default(),
        )
        .unwrap();
        let r = replay_offsets(
            &prior,
            &log,
            &ReplayOptions::default(),
            &OffsetOptions::default(),
        )
        .unwrap();
        let plain = dpend_rig::replay(&prior, &log, &ReplayOptions::default()).unwrap();
        eprintln!(
            "trajectory_0{k}: equation error {:?} ± {:?} (sigma {:.4} from {:.4}); output error \
             {:?} ± {:?}: replay {:?} mean {:?} (without {:?} mean {:?})",
            o.offsets[0],
            o.std_error[0],
            o.fit.sigma,
            o.sigma_without,
            r.offset,
            r.std_error,
            r.replay.whole.rms,
            r.replay.whole.mean,
            plain.whole.rms,
            plain.whole.mean
        );
        // Each estimate lowers its own objective.
        assert!(o.fit.sigma < 0.8 * o.sigma_without);
        for j in 0..2 {
            assert!(r.replay.whole.rms[j] < plain.whole.rms[j]);
            assert!(r.replay.whole.mean[j].abs() < plain.whole.mean[j].abs());
        }
        found.push((o.offsets[0], r.offset, r.replay.whole));
    }
    let ((e0, oe0, w0), (e1, oe1, _)) = (found[0], found[1]);
    // trajectory_00: the two methods agree.
    for j in 0..2 {
        assert!((e0[j] - oe0[j]).abs() < 0.015, "{e0:?} {oe0:?}");
        assert!(w0.mean[j].abs() < 0.002, "{w0:?}");
    }
    assert!(
        ((e0[0] + e0[1]) - (oe0[0] + oe0[1])).abs() < 0.006,
        "{e0:?} {oe0:?}"
    );
    assert!((-0.095..-0.075).contains(&oe0[0]) && (0.09..0.12).contains(&oe0[1]));
    assert!(w0.rms[0] < 0.03 && w0.rms[1] < 0.06, "{w0:?}");
    // trajectory_01: the same signs, smaller offsets.
    for x in [e1, oe1] {
        assert!(
            (-0.04..-0.005).contains(&x[0]) && (0.03..0.055).contains(&x[1]),
            "{x:?}"
        );
        assert!(
            x[0] > e0[0].max(oe0[0]) && x[1] < e0[1].min(oe0[1]),
            "{x:?}"
        );
    }
}
