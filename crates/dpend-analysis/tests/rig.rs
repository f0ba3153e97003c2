//! A lab rig's model (motor rotors, inertias about the joints, a negative
//! inertia about link 2's centre of mass) linearized: against the rig's own
//! equations in relative coordinates, differentiated numerically.

use dpend_analysis::linearize::{linearize, velocity_field, Basis, Input, EQUILIBRIA};
use dpend_models::RigParams;

/// The rig's q̈ from its own equations (`M q̈ = τ − C q̇ + G`, no friction).
fn rig_accel(r: &RigParams, x: [f64; 4], tau: [f64; 2]) -> [f64; 2] {
    let [q1, q2, v1, v2] = x;
    let m = r.joint_mass_matrix(q2);
    let (k, s2) = (r.m2 * r.l1 * r.r2, q2.sin());
    let cq = [-2.0 * k * s2 * v2 * v1 - k * s2 * v2 * v2, k * s2 * v1 * v1];
    let g = r.g;
    let gg = [
        -r.m1 * g * r.r1 * q1.sin() - r.m2 * g * (r.l1 * q1.sin() + r.r2 * (q1 + q2).sin()),
        -r.m2 * g * r.r2 * (q1 + q2).sin(),
    ];
    let f = [tau[0] - cq[0] + gg[0], tau[1] - cq[1] + gg[1]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    [
        (m[1][1] * f[0] - m[0][1] * f[1]) / det,
        (m[0][0] * f[1] - m[1][0] * f[0]) / det,
    ]
}

#[test]
fn the_vector_field_is_the_rigs() {
    let r = RigParams::dfki_c0();
    let p = r.pendulum().expect("rig");
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut rnd = |s: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        s * ((seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
    };
    for _ in 0..1000 {
        let x = [rnd(4.0), rnd(4.0), rnd(8.0), rnd(8.0)];
        let tau = [rnd(5.0), rnd(5.0)];
        let want = rig_accel(&r, x, tau);
        // Absolute angles, and the joint torques as generalised forces.
        let xa = [x[0], x[0] + x[1], x[2], x[2] + x[3]];
        let f = velocity_field(&p, &xa, [tau[0] - tau[1], tau[1]]);
        let got = [f[2], f[3] - f[2]];
        for i in 0..2 {
            let scale = want[i].abs().max(1.0);
            assert!(
                (got[i] - want[i]).abs() < 1e-12 * scale,
                "{x:?} {tau:?}: {got:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn a_and_b_at_every_equilibrium_match_the_rigs_equations() {
    let r = RigParams::dfki_c0();
    let p = r.pendulum().expect("rig");
    for e in EQUILIBRIA {
        let lin = linearize(&p, e, Basis::JOINT, Input::Both).expect("linearize");
        let q = [
            if e.upper_up {
                std::f64::consts::PI
            } else {
                0.0
            },
            match (e.upper_up, e.lower_up) {
                (a, b) if a == b => 0.0,
                (false, true) => std::f64::consts::PI,
                _ => -std::f64::consts::PI,
            },
        ];
        let x0 = [q[0], q[1], 0.0, 0.0];
        let h = 1e-6;
        for j in 0..4 {
            let (mut xp, mut xm) = (x0, x0);
            xp[j] += h;
            xm[j] -= h;
            let (ap, am) = (rig_accel(&r, xp, [0.0; 2]), rig_accel(&r, xm, [0.0; 2]));
            for i in 0..2 {
                let d = (ap[i] - am[i]) / (2.0 * h);
                assert!(
                    (lin.a[2 + i][j] - d).abs() < 1e-6 * d.abs().max(1.0),
                    "{} A[{}][{j}]",
                    e.name(),
                    2 + i
                );
            }
        }
        for u in 0..2 {
            let mut tau = [0.0; 2];
            tau[u] = 1.0;
            let d = rig_accel(&r, x0, tau);
            for i in 0..2 {
                assert!(
                    (lin.b[2 + i][u] - d[i]).abs() < 1e-12 * d[i].abs().max(1.0),
                    "{} B",
                    e.name()
                );
            }
        }
    }
}

#[test]
fn fixed_energy_seeds_of_a_rig_have_that_energy() {
    use dpend_analysis::poincare::{energy_seed, PoincareSection};
    let p = RigParams::dfki_c0().pendulum().expect("rig");
    let section = PoincareSection::default();
    let mut n = 0;
    for (angle, omega) in [(0.3, 2.0), (-1.0, -3.0), (2.0, 0.5), (0.0, 6.0)] {
        let e = 0.4;
        if let Some(y) = energy_seed(&p, &section, e, angle, omega).expect("seed") {
            let v = p.velocity_state(&y);
            assert!(
                (v[0] - angle).abs() < 1e-15 && (v[2] - omega).abs() < 1e-12,
                "{v:?}"
            );
            assert!(
                (p.energy(&y).total - e).abs() < 1e-12,
                "{}",
                p.energy(&y).total
            );
            n += 1;
        }
    }
    assert!(n >= 2, "only {n} seeds in the allowed region");
}
