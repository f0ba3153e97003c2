//! Physics invariants: energy conservation, normal modes, time reversal,
//! geometry.

use dpend_models::{preset, Link, Pendulum, PRESETS};
use dpend_ode::{integrate, Dopri5, Dopri5Options, Output, Record, Stepper};

fn unit() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

/// Largest relative energy error over the run, sampled every 0.01 s.
fn max_drift(p: &Pendulum, y0: [f64; 4], t_end: f64, tol: f64) -> f64 {
    let h0 = p.energy(&y0).total;
    let scale = p.energy_scale(h0);
    let mut s = Dopri5::new(
        *p,
        0.0,
        y0,
        t_end,
        Dopri5Options::with_tol(tol, tol).unwrap(),
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    integrate(&mut s, &Output::Every(0.01), &[], |r| {
        if let Record::Sample { y, .. } = r {
            worst = worst.max((p.energy(y).total - h0).abs() / scale);
        }
    })
    .unwrap();
    worst
}

/// Energy drift of Dormand–Prince 5(4) on chaotic starts (problem S's and
/// eight neighbours, t = 100).
///
/// The drift is systematic (the method's truncation error, not round-off) and
/// proportional to the tolerance, but its value for one start is a chaotic
/// draw: any ulp-level change of the arithmetic moves it by tens of percent.
/// Over these nine starts (measured): 6.5e-11 to 1.0e-10 (median 7.9e-11) at
/// rtol = atol = 1e-13, 5.6e-10 to 1.0e-9 (median 8.1e-10) at 1e-12, a ratio
/// of 7 to 14. So the bars are on the median and the maximum over the
/// starts, with room for such draws. Every 5(4) pair among the peers lands
/// in the same place at 1e-12 (Boost.Odeint dopri5 3.7e-10, SciPy RK45
/// 8.8e-10, ode_solvers 6.1e-10; shared/peers/results.md): the bar
/// of 1e-10 at 1e-12 is met by Dormand–Prince at 1e-13, and at 1e-12 by
/// DOP853 (next test).
#[test]
fn energy_drift_chaotic_start() {
    let p = unit();
    let starts = [
        (2.0, 2.5),
        (2.05, 2.45),
        (1.95, 2.55),
        (2.1, 2.4),
        (1.9, 2.6),
        (2.0, 2.6),
        (2.1, 2.5),
        (1.9, 2.4),
        (2.2, 2.3),
    ];
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mut d13s, mut d12s, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for (a, b) in starts {
        let y0 = [a, b, 0.0, 0.0];
        let d13 = max_drift(&p, y0, 100.0, 1e-13);
        let d12 = max_drift(&p, y0, 100.0, 1e-12);
        let d10 = max_drift(&p, y0, 100.0, 1e-10);
        let d8 = max_drift(&p, y0, 100.0, 1e-8);
        // Smaller with the tolerance, start by start (by factors of ~10).
        assert!(
            d13 < d12 && d12 < d10 && d10 < d8,
            "({a}, {b}): {d13:e} {d12:e} {d10:e} {d8:e}"
        );
        d13s.push(d13);
        d12s.push(d12);
        ratios.push(d12 / d13);
    }
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, &x| m.max(x));
    assert!(max(&d13s) < 2e-10, "drift at 1e-13: {d13s:?}");
    assert!(max(&d12s) < 2e-9, "drift at 1e-12: {d12s:?}");
    let (m13, m12) = (median(d13s.clone()), median(d12s.clone()));
    assert!(m13 < 1.2e-10, "median drift at 1e-13 {m13:e}");
    assert!(m12 < 1.5e-9, "median drift at 1e-12 {m12:e}");
    // Proportional to the tolerance at tight tolerances.
    let ratio = median(ratios);
    assert!(ratio > 5.0 && ratio < 20.0, "median ratio {ratio}");
    // The same for a general rigid pendulum with unequal links.
    let r = Pendulum::rigid(
        Link {
            m: 1.3,
            l: 0.8,
            c: 0.35,
            i: 0.02,
        },
        Link {
            m: 0.6,
            l: 1.1,
            c: 0.7,
            i: 0.05,
        },
        9.81,
    )
    .unwrap();
    let y0 = r.canonical_from_velocities([2.5, -1.0, 1.0, 3.0]).unwrap();
    let d = max_drift(&r, y0, 100.0, 1e-13);
    assert!(d < 1e-9, "rigid drift {d:e}");
}

/// The bar: relative energy drift below 1e-10 over t = 100 for a
/// chaotic start at rtol = atol = 1e-12, with DOP853 (measured 5e-11 at the
/// integrator's steps), and tighter tolerance gives smaller drift. Between
/// the steps the 7th-order interpolant adds its own error, a few times larger
/// in the most violent steps (2.5e-10 at the samples every 0.01 s).
#[test]
fn energy_drift_dop853() {
    let p = unit();
    let y0 = [2.0, 2.5, 0.0, 0.0];
    let drift = |tol: f64, out: Output| {
        let h0 = p.energy(&y0).total;
        let scale = p.energy_scale(h0);
        let opts = dpend_ode::dop853::default_options(tol, tol).unwrap();
        let mut s = dpend_ode::Dop853::new(p, 0.0, y0, 100.0, opts).unwrap();
        let mut worst: f64 = 0.0;
        integrate(&mut s, &out, &[], |r| {
            if let Record::Sample { y, .. } = r {
                worst = worst.max((p.energy(y).total - h0).abs() / scale);
            }
        })
        .unwrap();
        worst
    };
    let d12 = drift(1e-12, Output::Steps);
    assert!(d12 < 1e-10, "drift {d12:e}");
    let d10 = drift(1e-10, Output::Steps);
    assert!(d12 < d10 / 10.0, "{d12:e} vs {d10:e}");
    let dense = drift(1e-12, Output::Every(0.01));
    assert!(dense < 1e-9, "drift at the dense samples {dense:e}");
}

/// Small oscillations of point masses m = l = 1 are the normal modes
/// ω² = g (2 ∓ √2) with shapes θ2/θ1 = ±√2. From θ = (ε, 0) at rest the
/// linear motion is θ1 = ε/2 (cos ωs t + cos ωf t), θ2 = ε/√2 (cos ωs t − cos ωf t).
/// The nonlinear motion differs by the neglected cubic terms: O(ε³).
#[test]
fn small_angles_follow_the_normal_modes() {
    let p = unit();
    let g: f64 = 9.81;
    let ws = (g * (2.0 - 2f64.sqrt())).sqrt();
    let wf = (g * (2.0 + 2f64.sqrt())).sqrt();
    let deviation = |eps: f64| {
        let mut s = Dopri5::new(
            p,
            0.0,
            [eps, 0.0, 0.0, 0.0],
            10.0,
            Dopri5Options::with_tol(1e-13, 1e-15).unwrap(),
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        integrate(&mut s, &Output::Every(0.01), &[], |r| {
            if let Record::Sample { t, y } = r {
                let (cs, cf) = ((ws * t).cos(), (wf * t).cos());
                let lin = [0.5 * eps * (cs + cf), eps / 2f64.sqrt() * (cs - cf)];
                worst = worst.max((y[0] - lin[0]).abs()).max((y[1] - lin[1]).abs());
            }
        })
        .unwrap();
        worst
    };
    let (d1, d2) = (deviation(2e-2), deviation(1e-2));
    // Cubic scaling: halving ε divides the deviation by about 8.
    let ratio = d1 / d2;
    assert!(ratio > 7.0 && ratio < 9.0, "ratio {ratio} ({d1:e}, {d2:e})");
    assert!(d2 < 50.0 * 1e-6, "deviation {d2:e} at ε = 1e-2");
    assert!(deviation(1e-4) < 1e-10);
}

/// A regular (non-chaotic) run integrated forward, momenta flipped, and
/// integrated again returns to its start.
#[test]
fn time_reversal() {
    let p = unit();
    let y0 = [0.3, -0.2, 0.1, 0.05];
    let opts = Dopri5Options::with_tol(1e-12, 1e-12).unwrap();
    let mut s = Dopri5::new(p, 0.0, y0, 10.0, opts).unwrap();
    while !s.finished() {
        s.step().unwrap();
    }
    let y = *s.y();
    let mut back = Dopri5::new(p, 0.0, [y[0], y[1], -y[2], -y[3]], 10.0, opts).unwrap();
    while !back.finished() {
        back.step().unwrap();
    }
    let z = back.y();
    let r = [z[0], z[1], -z[2], -z[3]];
    for i in 0..4 {
        assert!(
            (r[i] - y0[i]).abs() < 1e-9,
            "component {i}: {} vs {}",
            r[i],
            y0[i]
        );
    }
    // Backward integration in time gives the same.
    let mut b2 = Dopri5::new(p, 10.0, y, 0.0, opts).unwrap();
    while !b2.finished() {
        b2.step().unwrap();
    }
    for i in 0..4 {
        assert!((b2.y()[i] - y0[i]).abs() < 1e-9);
    }
}

#[test]
fn geometry_and_conversions() {
    let p = Pendulum::rigid(
        Link {
            m: 1.3,
            l: 0.8,
            c: 0.35,
            i: 0.02,
        },
        Link {
            m: 0.6,
            l: 1.1,
            c: 0.7,
            i: 0.05,
        },
        9.81,
    )
    .unwrap();
    let v = [0.7, -2.1, 1.5, -0.4];
    let y = p.canonical_from_velocities(v).unwrap();
    let back = p.velocity_state(&y);
    for i in 0..4 {
        assert!((back[i] - v[i]).abs() < 1e-14);
    }
    let pos = p.positions(&y);
    let norm = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    assert!((norm(pos.elbow, [0.0, 0.0]) - 0.8).abs() < 1e-15);
    assert!((norm(pos.tip, pos.elbow) - 1.1).abs() < 1e-15);
    assert!((norm(pos.com1, [0.0, 0.0]) - 0.35).abs() < 1e-15);
    assert!((norm(pos.com2, pos.elbow) - 0.7).abs() < 1e-15);
    // Straight down: the potential is −(G1 + G2), no kinetic energy.
    let e = p.energy(&[0.0, 0.0, 0.0, 0.0]);
    let [.., g1, g2] = p.coefficients();
    assert_eq!(e.kinetic, 0.0);
    assert!((e.potential + g1 + g2).abs() < 1e-14);
    // Kinetic energy from the link velocities directly: ½ Σ (m |v_com|² + I ω²).
    let (w1, w2) = (v[2], v[3]);
    let (s1, c1, s2, c2) = (v[0].sin(), v[0].cos(), v[1].sin(), v[1].cos());
    let v1 = [0.35 * c1 * w1, 0.35 * s1 * w1];
    let v2 = [0.8 * c1 * w1 + 0.7 * c2 * w2, 0.8 * s1 * w1 + 0.7 * s2 * w2];
    let t = 0.5 * (1.3 * (v1[0].powi(2) + v1[1].powi(2)) + 0.02 * w1 * w1)
        + 0.5 * (0.6 * (v2[0].powi(2) + v2[1].powi(2)) + 0.05 * w2 * w2);
    assert!(
        (p.energy(&y).kinetic - t).abs() < 1e-13,
        "{} vs {t}",
        p.energy(&y).kinetic
    );
}

/// Of the four equilibria only down-down is stable (for links whose centres
/// of mass lie below their joints when hanging).
#[test]
fn equilibria() {
    use std::f64::consts::PI;
    let p = unit();
    let cases = [
        ([0.0, 0.0], "down-down", true),
        ([0.0, PI], "down-up", false),
        ([PI, 0.0], "up-down", false),
        ([PI, -PI], "up-up", false),
    ];
    for (th, name, stable) in cases {
        let e = p.near_equilibrium(&[th[0], th[1], 0.0, 0.0], 1e-9).unwrap();
        assert_eq!(e.name(), name);
        assert_eq!(p.is_stable(e), stable);
    }
    assert!(p.near_equilibrium(&[PI, PI, 1e-3, 0.0], 1e-9).is_none());
    assert!(p
        .near_equilibrium(&[PI - 1e-3, PI, 0.0, 0.0], 1e-9)
        .is_none());
    assert!(p
        .near_equilibrium(&[3.0 * PI, PI + 2.0 * PI, 0.0, 0.0], 1e-9)
        .is_some());
}

/// The exact motion from (π, π, 0, 0) stays there: the right-hand side is
/// zero up to sin(π) ≈ 1.2e-16, which is all that sets the paper's run going.
#[test]
fn upright_start_moves_only_by_round_off() {
    let p = preset("paper-ode45").unwrap();
    let pend = p.model.build(p.g).unwrap();
    let y0 = p.start.canonical(&pend).unwrap();
    use dpend_ode::System;
    let f = pend.rhs(0.0, &y0);
    assert!(f.iter().all(|v| v.abs() < 1e-14), "{f:?}");
}

#[test]
fn every_preset_builds_and_conserves_energy() {
    for pr in PRESETS {
        let p = pr.model.build(pr.g).unwrap();
        let y0 = pr.start.canonical(&p).unwrap();
        let d = max_drift(&p, y0, pr.t_end.min(10.0), 1e-10);
        assert!(d < 1e-7, "{}: drift {d:e}", pr.name);
    }
}
