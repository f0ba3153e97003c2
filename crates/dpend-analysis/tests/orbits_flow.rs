//! Shooting on the flow with the period unknown, against the section
//! method, the analytic normal modes, the analytic Lyapunov orbits about
//! the down-up saddle-centre (which never cross the section), the plain
//! flow's return and `det Φ = 1`; the near-return search on a near-periodic
//! start and on the chaotic problem S.
#![allow(clippy::unwrap_used)]

use dpend_analysis::orbits::{
    find_periodic_orbit, find_periodic_orbit_flow, near_returns, same_orbit, search_near_returns,
    search_periodic_orbits, FlowOptions, FlowOrbit, NearReturns, OrbitOptions, Stability,
};
use dpend_analysis::poincare::wrap_angle;
use dpend_analysis::{AnalysisError, Integrator};
use dpend_models::Pendulum;
use dpend_ode::{Direction, Event, Output, Record};
use std::f64::consts::{PI, TAU};
use std::ops::ControlFlow;

fn pendulum() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

/// `max |φ_T(x0) − x0|` (angles wrapped) by the plain flow at 1e-13.
fn return_gap(p: &Pendulum, x0: [f64; 4], t: f64) -> f64 {
    let r = Integrator::dop853(1e-13)
        .run(*p, 0.0, x0, t, &Output::End, &[], |_| {})
        .unwrap();
    let d = [
        wrap_angle(r.y[0] - x0[0]),
        wrap_angle(r.y[1] - x0[1]),
        r.y[2] - x0[2],
        r.y[3] - x0[3],
    ];
    d.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

fn det4(m: &[[f64; 4]; 4]) -> f64 {
    nalgebra::Matrix4::from_fn(|i, j| m[i][j]).determinant()
}

/// The first crossing of θ2 = 0 (mod 2π), ω2 > 0 after the start: (θ1, ω1).
fn section_point(p: &Pendulum, x0: [f64; 4], t: f64) -> Option<[f64; 2]> {
    let ev = Event::new(|_t, y: &[f64; 4]| y[1].sin()).direction(Direction::Rising);
    let mut out = None;
    Integrator::dop853(1e-13)
        .run_until(*p, 0.0, x0, 1.01 * t, &Output::End, &[ev], |r| {
            if let Record::Event(h) = r {
                if h.t > 0.0 && h.y[1].cos() > 0.0 {
                    out = Some([wrap_angle(h.y[0]), p.velocities(&h.y)[0]]);
                    return ControlFlow::Break(());
                }
            }
            ControlFlow::Continue(())
        })
        .unwrap();
    out
}

/// The conservative structure every orbit must show.
fn check_structure(p: &Pendulum, o: &FlowOrbit) {
    assert!(o.residual < 1e-10, "residual {:e}", o.residual);
    let g = return_gap(p, o.state, o.period);
    assert!(g < 1e-10, "φ_T(x0) − x0 = {g:e}");
    let det = det4(&o.monodromy);
    assert!((det - 1.0).abs() < 1e-8, "det Φ = {det}");
    // Two eigenvalues at 1 (a Jordan block: to about √(error)).
    let ones = o
        .eigenvalues
        .iter()
        .filter(|e| (e.0 - 1.0).hypot(e.1) < 1e-5)
        .count();
    assert!(ones >= 2, "{:?}", o.eigenvalues);
    let (a, b) = (o.multipliers[0], o.multipliers[1]);
    let prod = (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    assert!((prod.0 - 1.0).abs() < 1e-9 && prod.1.abs() < 1e-9);
    assert!((p.energy(&o.state).total - o.energy).abs() < 1e-9);
}

#[test]
fn the_section_s_orbits_are_found_again_on_the_flow_from_perturbed_starts() {
    let p = pendulum();
    let seeds: Vec<[f64; 2]> = (0..4)
        .flat_map(|i| (0..4).map(move |j| [-1.2 + 0.8 * i as f64, -5.0 + 8.0 / 3.0 * j as f64]))
        .collect();
    let found = search_periodic_orbits(&p, -10.0, &seeds, &OrbitOptions::default()).unwrap();
    assert!(found.len() >= 3, "{}", found.len());
    let mut kinds = Vec::new();
    for s in &found {
        let x0 = [
            s.state[0] + 1e-3,
            s.state[1] - 2e-3,
            s.state[2] + 2e-3,
            s.state[3] - 1e-3,
        ];
        let o = find_periodic_orbit_flow(
            &p,
            x0,
            s.period * 1.01,
            Some(-10.0),
            &FlowOptions::default(),
        )
        .unwrap();
        let tr = s.dp[0][0] + s.dp[1][1];
        eprintln!(
            "section T = {:.12} ({}), flow T = {:.12}: ΔT {:.1e}; tr DP = {tr:.10}, tr Φ − 2 = {:.10}; {} iterations",
            s.period,
            s.stability.name(),
            o.period,
            (o.period - s.period).abs(),
            o.trace,
            o.iterations
        );
        assert!((o.period - s.period).abs() < 1e-10 * s.period);
        assert!((o.trace - tr).abs() < 1e-7 * tr.abs().max(1.0));
        assert_eq!(o.stability, s.stability);
        assert_eq!(o.section_returns, s.returns);
        let q = section_point(&p, o.state, o.period).unwrap();
        let d = (q[0] - s.section_points[0][0])
            .abs()
            .max((q[1] - s.section_points[0][1]).abs());
        assert!(d < 1e-9, "section point off by {d:e}");
        check_structure(&p, &o);
        kinds.push(o.stability);
    }
    assert!(kinds.contains(&Stability::Elliptic) && kinds.contains(&Stability::Hyperbolic));
}

#[test]
fn small_orbits_on_the_flow_have_the_normal_modes_linear_periods() {
    let p = pendulum();
    let [j1, j2, k, g1, g2] = p.coefficients();
    let r2 = 2f64.sqrt();
    for in_phase in [true, false] {
        let (w2, a) = if in_phase {
            ((2.0 - r2) * 9.81, [1.0, r2])
        } else {
            ((2.0 + r2) * 9.81, [-1.0, r2])
        };
        let t_lin = TAU / f64::sqrt(w2);
        let mut errs = Vec::new();
        for eps in [1e-2, 1e-3, 1e-4] {
            // At rest on the mode shape, potential energy eps above the
            // minimum: ½ (G1 a1² + G2 a2²) s² = eps.
            let s = (2.0 * eps / (g1 * a[0] * a[0] + g2 * a[1] * a[1])).sqrt();
            let e = -g1 - g2 + eps;
            let x0 = [s * a[0], s * a[1], 0.0, 0.0];
            let o =
                find_periodic_orbit_flow(&p, x0, t_lin, Some(e), &FlowOptions::default()).unwrap();
            let err = (o.period - t_lin).abs() / t_lin;
            // The section's orbit of the same energy (the same mode).
            let quad = j1 * a[0] * a[0] + 2.0 * k * a[0] * a[1] + j2 * a[1] * a[1];
            let sec = find_periodic_orbit(
                &p,
                e,
                [0.0, (2.0 * eps / quad).sqrt() * a[0]],
                &OrbitOptions::default(),
            )
            .unwrap();
            eprintln!(
                "in phase {in_phase}, ε = {eps:e}: T = {:.12}, linear {t_lin:.12}, relative {err:.3e}; section T − flow T = {:.1e}",
                o.period,
                sec.period - o.period
            );
            assert!((sec.period - o.period).abs() < 1e-10 * t_lin);
            assert_eq!(o.stability, Stability::Elliptic);
            assert_eq!(o.section_returns, 1);
            check_structure(&p, &o);
            errs.push(err);
        }
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!((7.0..13.0).contains(&ratio), "{errs:?}");
        }
        assert!(errs[2] < 1e-4, "{errs:?}");
    }
}

/// About the down-up equilibrium (θ1 = 0, θ2 = π, a saddle-centre: the
/// potential's Hessian diag(G1, −G2)) the linearisation has ω² = ±√2 g for
/// m = l = 1 (det(diag(2g, −g) − ω² [[2, −1], [−1, 1]]) = ω⁴ − 2g²): an
/// oscillation of shape (1, 2 − √2) with period 2π/(√2 g)^½, and a saddle
/// with the same rate ν = (√2 g)^½. Its Lyapunov orbits keep θ2 near π, so
/// they never cross the section θ2 = 0 (the section method cannot see
/// them); their multiplier tends to e^{νT} = e^{2π}.
#[test]
fn lyapunov_orbits_about_the_down_up_saddle_never_cross_the_section() {
    let p = pendulum();
    let w = (2f64.sqrt() * 9.81).sqrt();
    let t_lin = TAU / w;
    let (mut errs, mut lams) = (Vec::new(), Vec::new());
    for amp in [3e-2, 3e-3] {
        let x0 = [amp, PI + amp * (2.0 - 2f64.sqrt()), 0.0, 0.0];
        let o = find_periodic_orbit_flow(&p, x0, t_lin, None, &FlowOptions::default()).unwrap();
        let err = (o.period - t_lin).abs() / t_lin;
        let lam = o.multipliers[0].0;
        eprintln!(
            "amplitude {amp:e}: E = {:.9}, T = {:.12} (linear {t_lin:.12}, relative {err:.3e}), λ = {lam:.6} (e^2π = {:.6}), eigenvalues {:?}",
            o.energy,
            o.period,
            TAU.exp(),
            o.eigenvalues
        );
        assert_eq!(o.stability, Stability::Hyperbolic);
        assert_eq!(o.section_returns, 0);
        lams.push((lam / TAU.exp() - 1.0).abs());
        check_structure(&p, &o);
        // θ2 stays within π/2 of π over the whole period.
        let mut far = 0.0f64;
        Integrator::dop853(1e-12)
            .run(p, 0.0, o.state, o.period, &Output::Every(1e-3), &[], |r| {
                if let Record::Sample { y, .. } = r {
                    far = far.max(wrap_angle(y[1] - PI).abs());
                }
            })
            .unwrap();
        assert!(far < 0.1, "θ2 strays {far} from π");
        errs.push(err);
    }
    // The shifts of the period and of the multiplier from e^{2π} are second
    // order in the amplitude.
    for v in [&errs, &lams] {
        let ratio = v[0] / v[1];
        assert!((70.0..130.0).contains(&ratio), "{v:?}");
    }
    assert!(errs[1] < 1e-6 && lams[1] < 2e-5, "{errs:?} {lams:?}");
}

#[test]
fn flow_shooting_refuses_bad_requests_and_says_its_last_residual() {
    let p = pendulum();
    let o = FlowOptions::default();
    let bad = |r: Result<FlowOrbit, AnalysisError>, field: &str| match r {
        Err(AnalysisError::InvalidOption { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{other:?}"),
    };
    let x0 = [0.1, 0.1, 0.0, 0.0];
    bad(find_periodic_orbit_flow(&p, x0, 0.0, None, &o), "period");
    bad(
        find_periodic_orbit_flow(&p, x0, f64::NAN, None, &o),
        "period",
    );
    bad(find_periodic_orbit_flow(&p, x0, 600.0, None, &o), "period");
    bad(
        find_periodic_orbit_flow(&p, [f64::NAN, 0.0, 0.0, 0.0], 1.0, None, &o),
        "start",
    );
    bad(
        find_periodic_orbit_flow(&p, x0, 1.0, Some(-40.0), &o),
        "energy",
    );
    bad(
        find_periodic_orbit_flow(&p, x0, 1.0, Some(f64::INFINITY), &o),
        "energy",
    );
    let t = FlowOptions { tol: 0.0, ..o };
    bad(find_periodic_orbit_flow(&p, x0, 1.0, None, &t), "tol");
    // Far from any orbit of that period, one iteration: not converged,
    // with the residual.
    let one = FlowOptions {
        max_iterations: 1,
        ..o
    };
    match find_periodic_orbit_flow(&p, [2.0, 2.5, 0.0, 0.0], 1.0, None, &one) {
        Err(AnalysisError::NotConverged { residual, .. }) => {
            assert!(residual > 1e-3 && residual.is_finite(), "{residual}")
        }
        other => panic!("{other:?}"),
    }
    // An equilibrium: the flow vanishes.
    match find_periodic_orbit_flow(&p, [0.0; 4], 1.0, None, &o) {
        Err(AnalysisError::NotConverged { what, .. }) => assert!(what.contains("equilibrium")),
        other => panic!("{other:?}"),
    }
    let nr = NearReturns {
        threshold: -1.0,
        ..NearReturns::default()
    };
    assert!(matches!(
        near_returns(&p, x0, &nr, &o.integrator),
        Err(AnalysisError::InvalidOption {
            field: "threshold",
            ..
        })
    ));
    let nr = NearReturns {
        max_period: 300.0,
        ..NearReturns::default()
    };
    assert!(matches!(
        near_returns(&p, x0, &nr, &o.integrator),
        Err(AnalysisError::InvalidOption {
            field: "max_period",
            ..
        })
    ));
}

#[test]
fn the_same_orbit_from_another_phase_or_twice_over_is_the_same() {
    let p = pendulum();
    let x0 = [0.3, 0.3 * 2f64.sqrt(), 0.0, 0.0];
    let t_lin = TAU / ((2.0 - 2f64.sqrt()) * 9.81f64).sqrt();
    let o = FlowOptions::default();
    let a = find_periodic_orbit_flow(&p, x0, t_lin, None, &o).unwrap();
    // A third of a period on.
    let y = Integrator::dop853(1e-13)
        .run(p, 0.0, a.state, a.period / 3.0, &Output::End, &[], |_| {})
        .unwrap()
        .y;
    let b = find_periodic_orbit_flow(&p, y, a.period, Some(a.energy), &o).unwrap();
    let twice = find_periodic_orbit_flow(&p, y, 2.0 * a.period, Some(a.energy), &o).unwrap();
    assert!((twice.period - 2.0 * a.period).abs() < 1e-9);
    // The anti-phase mode at the same energy: another orbit.
    let c = find_periodic_orbit_flow(
        &p,
        [-0.1, 0.1 * 2f64.sqrt(), 0.0, 0.0],
        TAU / ((2.0 + 2f64.sqrt()) * 9.81f64).sqrt(),
        Some(a.energy),
        &o,
    )
    .unwrap();
    let i = &o.integrator;
    assert!(same_orbit(&p, &a, &b, 1e-6, i).unwrap());
    assert!(same_orbit(&p, &a, &twice, 1e-6, i).unwrap());
    assert!(same_orbit(&p, &twice, &b, 1e-6, i).unwrap());
    assert!(!same_orbit(&p, &a, &c, 1e-6, i).unwrap());
    // The mirror image (θ → −θ) has the same period but is another point set
    // only if the orbit is not symmetric; the normal mode is: the same.
    let m =
        find_periodic_orbit_flow(&p, a.state.map(|v| -v), a.period, Some(a.energy), &o).unwrap();
    assert!(same_orbit(&p, &a, &m, 1e-6, i).unwrap());
}

#[test]
fn near_returns_of_a_near_periodic_start_find_the_normal_mode() {
    let p = pendulum();
    // Slightly off the in-phase mode (the small-angle preset has 0.05 on it).
    let x0 = [0.05, 0.05 * 2f64.sqrt() + 0.002, 0.0, 0.0];
    let e = p.energy(&x0).total;
    let nr = NearReturns {
        duration: 30.0,
        max_period: 5.0,
        max_seeds: 4,
        ..NearReturns::default()
    };
    let s = search_near_returns(&p, x0, &nr, &FlowOptions::default()).unwrap();
    eprintln!(
        "{} seeds (closest {:.3e}), {} orbits: {:?}",
        s.seeds.len(),
        s.seeds[0].distance,
        s.orbits.len(),
        s.orbits.iter().map(|o| o.period).collect::<Vec<_>>()
    );
    let sec = find_periodic_orbit(&p, e, [0.0, 0.2], &OrbitOptions::default()).unwrap();
    let mode = s
        .orbits
        .iter()
        .find(|o| (o.period - sec.period).abs() < 1e-10 * sec.period)
        .unwrap_or_else(|| panic!("no orbit of period {}", sec.period));
    assert_eq!(mode.stability, Stability::Elliptic);
    check_structure(&p, mode);
    let q = section_point(&p, mode.state, mode.period).unwrap();
    assert!((q[0] - sec.section_points[0][0]).abs() < 1e-9);
    assert!((q[1] - sec.section_points[0][1]).abs() < 1e-9);
}

#[test]
fn near_returns_on_problem_s_find_distinct_unstable_orbits() {
    let p = pendulum();
    let x0 = [2.0, 2.5, 0.0, 0.0];
    let e = p.energy(&x0).total;
    let nr = NearReturns {
        threshold: 0.3,
        max_seeds: 12,
        ..NearReturns::default()
    };
    let s = search_near_returns(&p, x0, &nr, &FlowOptions::default()).unwrap();
    eprintln!("E = {e}: {} seeds", s.seeds.len());
    for (o, &k) in s.orbits.iter().zip(&s.found_by) {
        eprintln!(
            "  T = {:.10} s, {} returns, tr Φ − 2 = {:.6e}, {}, residual {:.1e}, {} iterations (seed {k}: t = {}, return {} s, distance {:.3})",
            o.period,
            o.section_returns,
            o.trace,
            o.stability.name(),
            o.residual,
            o.iterations,
            s.seeds[k].t,
            s.seeds[k].period,
            s.seeds[k].distance
        );
    }
    assert!(s.orbits.len() >= 3, "{}", s.orbits.len());
    for (i, o) in s.orbits.iter().enumerate() {
        assert!(
            matches!(
                o.stability,
                Stability::Hyperbolic | Stability::InverseHyperbolic
            ),
            "{:?}",
            o.stability
        );
        assert!((o.energy - e).abs() < 1e-12);
        check_structure(&p, o);
        for b in &s.orbits[..i] {
            assert!(!same_orbit(&p, o, b, 1e-6, &Integrator::dop853(1e-12)).unwrap());
        }
    }
}
