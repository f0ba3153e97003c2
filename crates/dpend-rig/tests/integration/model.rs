//! The rig's model in dpend (absolute angles, canonical momenta, rotors)
//! against the rig's own equations (relative coordinates), conservation,
//! and the reduction to the rigid model without rotors.

use crate::common::{rig_energy, rig_qdd, Rng};
use dpend_models::{Link, Pendulum, RigParams};
use dpend_ode::{Dopri5, Dopri5Options, Stepper, System};
use dpend_rig::RigForces;

/// `q̈` from dpend's absolute-angle form: the rhs gives `ṗ`; with
/// `p = M(Δ) ω`, `ω̇ = M⁻¹ (ṗ − Ṁ ω)` and `Ṁ12 = −K sin Δ (ω1 − ω2)`; then
/// `q̈1 = ω̇1`, `q̈2 = ω̇2 − ω̇1`.
fn dpend_qdd(rig: &RigParams, q: [f64; 2], qd: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
    let p = rig.pendulum().unwrap();
    let w = [qd[0], qd[0] + qd[1]];
    let y = p
        .canonical_from_velocities([q[0], q[0] + q[1], w[0], w[1]])
        .unwrap();
    let sys = p.with_forces(RigForces::new(rig).unwrap().holding(tau));
    let d = sys.rhs(0.0, &y);
    for i in 0..2 {
        assert!(
            (d[i] - w[i]).abs() <= 1e-13 * (1.0 + w[i].abs()),
            "{d:?} {w:?}"
        );
    }
    let delta = y[0] - y[1];
    let m = p.mass_matrix(delta);
    let k = p.coefficients()[2];
    let m12_dot = -k * delta.sin() * (w[0] - w[1]);
    let r = [d[2] - m12_dot * w[1], d[3] - m12_dot * w[0]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let wd = [
        (m[1][1] * r[0] - m[0][1] * r[1]) / det,
        (m[0][0] * r[1] - m[1][0] * r[0]) / det,
    ];
    [wd[0], wd[1] - wd[0]]
}

/// A random rig whose mass matrix is positive definite (some with a
/// negative inertia about a centre of mass, as identified rigs have).
fn random_rig(rng: &mut Rng) -> RigParams {
    loop {
        let m1 = rng.range(0.2, 2.0);
        let m2 = rng.range(0.2, 2.0);
        let l1 = rng.range(0.1, 0.5);
        let l2 = rng.range(0.1, 0.5);
        let r1 = rng.range(0.02, l1);
        let r2 = rng.range(0.02, l2);
        let rig = RigParams {
            m1,
            m2,
            l1,
            l2,
            r1,
            r2,
            i1: m1 * r1 * r1 * rng.range(0.8, 1.5),
            i2: m2 * r2 * r2 * rng.range(0.8, 1.5),
            ir: rng.range(0.0, 1e-3),
            gr: rng.range(-10.0, 10.0),
            b1: rng.range(0.0, 0.05),
            b2: rng.range(0.0, 0.05),
            cf1: rng.range(0.0, 0.3),
            cf2: rng.range(0.0, 0.3),
            tl1: rng.range(1.0, 10.0),
            tl2: rng.range(1.0, 10.0),
            g: 9.81,
        };
        if rig.pendulum().is_ok() {
            return rig;
        }
    }
}

#[test]
fn the_rig_model_is_the_issues_block_at_random_states() {
    let mut rng = Rng::new(15);
    let mut worst = 0.0f64;
    for n in 0..2000 {
        // Half at the identified rig (I2 < m2 r2²), half at random rigs.
        let rig = if n % 2 == 0 {
            RigParams::dfki_c0()
        } else {
            random_rig(&mut rng)
        };
        let q = [rng.range(-7.0, 7.0), rng.range(-7.0, 7.0)];
        // Velocities from the slow (where atan is steep) to the fast.
        let scale = [0.01, 1.0, 10.0][n % 3];
        let qd = [rng.range(-scale, scale), rng.range(-scale, scale)];
        // Torques within and beyond the limits (clipped).
        let tau = [rng.range(-12.0, 12.0), rng.range(-12.0, 12.0)];
        let (want, size) = rig_qdd(&rig, q, qd, tau);
        let got = dpend_qdd(&rig, q, qd, tau);
        for i in 0..2 {
            let rel = (got[i] - want[i]).abs() / size[i];
            worst = worst.max(rel);
            assert!(
                rel <= 1e-12,
                "state {n} joint {i}: {} vs {} (relative {rel:e}) at q {q:?} q̇ {qd:?} τ {tau:?}, {rig:?}",
                got[i],
                want[i]
            );
        }
    }
    eprintln!("worst relative difference of q̈: {worst:e}");
}

#[test]
fn energy_is_conserved_with_rotors_and_no_friction_or_torque() {
    // The identified rig, rotors included, friction and limits irrelevant.
    let rig = RigParams::dfki_c0();
    assert!(rig.ir > 0.0 && rig.gr != 0.0);
    let p = rig.pendulum().unwrap();
    // A large swing: q1 = 2 rad, q2 = −1 rad, moving.
    let (q, qd) = ([2.0, -1.0], [1.5, -3.0]);
    let y0 = p
        .canonical_from_velocities([q[0], q[0] + q[1], qd[0], qd[0] + qd[1]])
        .unwrap();
    let e_rig = |y: &[f64; 4]| {
        let [w1, w2] = p.velocities(y);
        rig_energy(&rig, [y[0], y[1] - y[0]], [w1, w2 - w1])
    };
    let e0 = e_rig(&y0);
    // dpend's Hamiltonian is the rig's energy (rotor terms included).
    assert!((p.energy(&y0).total - e0).abs() <= 1e-14 * e0.abs().max(1.0));
    let scale = (rig.m1 * rig.r1 + rig.m2 * (rig.l1 + rig.r2)) * rig.g;
    let mut s = Dopri5::new(
        p,
        0.0,
        y0,
        20.0,
        Dopri5Options::with_tol(1e-12, 1e-12).unwrap(),
    )
    .unwrap();
    let mut drift = 0.0f64;
    while !s.finished() {
        s.step().unwrap();
        drift = drift.max((e_rig(s.y()) - e0).abs() / scale);
    }
    assert!(
        drift < 1e-9,
        "energy drift {drift:e} of the scale {scale} J"
    );
    // And the motion was not trivial: the elbow swung through a wide range.
    assert!(s.stats().n_accept > 1000);
}

#[test]
fn zero_rotor_inertia_is_the_rigid_model_bit_for_bit() {
    let mut rng = Rng::new(7);
    for n in 0..200 {
        let mut rig = if n == 0 {
            RigParams::dfki_c0()
        } else {
            random_rig(&mut rng)
        };
        rig.ir = 0.0;
        // A physical rigid body: inertia about the joint at least m r².
        rig.i1 = rig.i1.max(rig.m1 * rig.r1 * rig.r1);
        rig.i2 = rig.i2.max(rig.m2 * rig.r2 * rig.r2 + 0.001);
        let from_rig = rig.pendulum().unwrap();
        let link = |m: f64, l: f64, r: f64, i: f64| Link {
            m,
            l,
            c: r,
            i: i - m * r * r,
        };
        let rigid = Pendulum::rigid(
            link(rig.m1, rig.l1, rig.r1, rig.i1),
            link(rig.m2, rig.l2, rig.r2, rig.i2),
            rig.g,
        )
        .unwrap();
        assert!(from_rig.warnings().is_empty());
        for _ in 0..20 {
            let y = [
                rng.range(-7.0, 7.0),
                rng.range(-7.0, 7.0),
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
            ];
            let (a, b) = (from_rig.rhs(0.0, &y), rigid.rhs(0.0, &y));
            assert_eq!(
                a.map(f64::to_bits),
                b.map(f64::to_bits),
                "{y:?}: {a:?} {b:?}"
            );
            assert_eq!(
                from_rig.energy(&y).total.to_bits(),
                rigid.energy(&y).total.to_bits()
            );
        }
    }
}
