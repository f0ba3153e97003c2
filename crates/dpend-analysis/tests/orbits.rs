//! Periodic orbits against the analytic normal modes, the orbit's own
//! return, the conservative structure of its multipliers, and the search's
//! deduplication.
#![allow(clippy::unwrap_used)]

use dpend_analysis::orbits::{
    find_periodic_orbit, monodromy_trace, search_periodic_orbits, OrbitOptions, Stability,
};
use dpend_analysis::poincare::wrap_angle;
use dpend_analysis::{AnalysisError, Integrator};
use dpend_models::Pendulum;
use dpend_ode::Output;

fn pendulum() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

/// The linear normal modes of m = l = 1: ω² = (2 ∓ √2) g, shapes (1, ±√2);
/// the seed `(θ1 = 0, ω1)` at the zero crossing of θ2 (rising) with energy
/// `eps` above the minimum, and the linear period.
fn mode_seed(p: &Pendulum, in_phase: bool, eps: f64) -> (f64, [f64; 2], f64) {
    let [j1, j2, k, g1, g2] = p.coefficients();
    let r2 = 2f64.sqrt();
    let (w2, a) = if in_phase {
        ((2.0 - r2) * 9.81, [1.0, r2])
    } else {
        ((2.0 + r2) * 9.81, [-1.0, r2])
    };
    let quad = j1 * a[0] * a[0] + 2.0 * k * a[0] * a[1] + j2 * a[1] * a[1];
    let s = (2.0 * eps / quad).sqrt();
    let e_min = -g1 - g2;
    (
        e_min + eps,
        [0.0, s * a[0]],
        std::f64::consts::TAU / w2.sqrt(),
    )
}

#[test]
fn small_orbits_continue_the_normal_modes_with_their_linear_periods() {
    let p = pendulum();
    for in_phase in [true, false] {
        let mut errs = Vec::new();
        for eps in [1e-2, 1e-3, 1e-4] {
            let (e, seed, t_lin) = mode_seed(&p, in_phase, eps);
            let o = find_periodic_orbit(&p, e, seed, &OrbitOptions::default()).unwrap();
            let err = (o.period - t_lin).abs() / t_lin;
            eprintln!(
                "in phase {in_phase}, ε = {eps:e}: T = {:.12}, linear {t_lin:.12}, relative {err:.3e}, \
                 tr DP = {:.6}, {} iterations",
                o.period,
                o.dp[0][0] + o.dp[1][1],
                o.iterations
            );
            assert_eq!(o.stability, Stability::Elliptic);
            assert!(o.residual < 1e-10);
            errs.push(err);
        }
        // The period's shift is first order in the energy (amplitude²):
        // ten times less energy, about ten times less shift.
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (7.0..13.0).contains(&ratio),
                "in phase {in_phase}: {errs:?}"
            );
        }
        assert!(errs[2] < 1e-4, "{errs:?}");
    }
}

#[test]
fn a_found_orbit_returns_to_itself_and_its_multipliers_multiply_to_one() {
    let p = pendulum();
    // A large in-phase oscillation (a fifth of the way to the upright
    // energies) and the anti-phase one.
    for (in_phase, eps) in [(true, 8.0), (false, 3.0)] {
        let (e, seed, _) = mode_seed(&p, in_phase, eps);
        let o = find_periodic_orbit(&p, e, seed, &OrbitOptions::default()).unwrap();
        // One period of the plain flow, at a tighter tolerance.
        let sol = Integrator::dop853(1e-13)
            .run_until(p, 0.0, o.state, o.period, &Output::End, &[], |_| {
                std::ops::ControlFlow::Continue(())
            })
            .unwrap();
        let y = sol.y;
        let back = [
            wrap_angle(y[0] - o.state[0]),
            wrap_angle(y[1] - o.state[1]),
            y[2] - o.state[2],
            y[3] - o.state[3],
        ];
        let gap = back.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let det = o.dp[0][0] * o.dp[1][1] - o.dp[0][1] * o.dp[1][0];
        let tr = o.dp[0][0] + o.dp[1][1];
        let prod = (
            o.multipliers[0].0 * o.multipliers[1].0 - o.multipliers[0].1 * o.multipliers[1].1,
            o.multipliers[0].0 * o.multipliers[1].1 + o.multipliers[0].1 * o.multipliers[1].0,
        );
        eprintln!(
            "in phase {in_phase}, E = {e}: T = {:.10}, return gap {gap:.2e}, det DP − 1 = {:.2e}, \
             tr Φ − 2 − tr DP = {:.2e}, {:?}",
            o.period,
            det - 1.0,
            monodromy_trace(&o) - 2.0 - tr,
            o.stability
        );
        assert!(gap < 1e-10, "{gap}");
        assert!((det - 1.0).abs() < 1e-8, "{det}");
        assert!(
            (prod.0 - 1.0).abs() < 1e-8 && prod.1.abs() < 1e-8,
            "{prod:?}"
        );
        assert!((monodromy_trace(&o) - 2.0 - tr).abs() < 1e-7);
        // The state is on the section at the energy asked for.
        assert!(o.state[1].sin().abs() < 1e-12);
        let h = p.energy(&o.state).total;
        assert!((h - e).abs() < 1e-11 * e.abs().max(1.0), "{h} vs {e}");
    }
}

#[test]
fn the_same_orbit_from_different_seeds_is_reported_once() {
    let p = pendulum();
    let (e, seed, _) = mode_seed(&p, true, 1.0);
    // Seeds around the in-phase orbit, and one near the anti-phase orbit of
    // the same energy (its ω1 is negative).
    let (_, anti, _) = mode_seed(&p, false, 1.0);
    let mut seeds = Vec::new();
    for d in [-0.02, 0.0, 0.02] {
        seeds.push([d, seed[1] * (1.0 + d)]);
    }
    seeds.push([0.0, anti[1] * 1.01]);
    let found = search_periodic_orbits(&p, e, &seeds, &OrbitOptions::default()).unwrap();
    let periods: Vec<f64> = found.iter().map(|o| o.period).collect();
    eprintln!("periods {periods:?}");
    assert_eq!(found.len(), 2, "{periods:?}");
    assert!(found[0].period > found[1].period); // in phase: the slower mode
}

#[test]
fn bad_requests_are_refused_and_a_failed_newton_says_its_residual() {
    let p = pendulum();
    let d = OrbitOptions::default();
    let field = |r: Result<_, AnalysisError>| match r {
        Err(AnalysisError::InvalidOption { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    // Below the minimum energy nothing is allowed.
    assert_eq!(
        field(find_periodic_orbit(&p, -40.0, [0.0, 0.1], &d)),
        "seed"
    );
    assert_eq!(
        field(find_periodic_orbit(&p, f64::NAN, [0.0, 0.1], &d)),
        "energy"
    );
    assert_eq!(
        field(find_periodic_orbit(&p, -29.0, [f64::INFINITY, 0.1], &d)),
        "seed"
    );
    assert_eq!(
        field(find_periodic_orbit(
            &p,
            -29.0,
            [0.0, 0.1],
            &OrbitOptions { returns: 0, ..d }
        )),
        "returns"
    );
    assert_eq!(
        field(find_periodic_orbit(
            &p,
            -29.0,
            [0.0, 0.1],
            &OrbitOptions { tol: 0.0, ..d }
        )),
        "tol"
    );
    // One iteration from a seed far from any orbit: not converged, with
    // the residual.
    let (e, seed, _) = mode_seed(&p, true, 3.0);
    match find_periodic_orbit(
        &p,
        e,
        [seed[0] + 0.3, seed[1]],
        &OrbitOptions {
            max_iterations: 1,
            ..d
        },
    ) {
        Err(AnalysisError::NotConverged {
            iterations,
            residual,
            ..
        }) => assert!(iterations == 1 && residual > 1e-6 && residual.is_finite()),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_normal_mode_families_continue_in_energy_to_their_bifurcations() {
    use dpend_analysis::orbits::{continue_orbit, Continuation};
    let p = pendulum();
    for (in_phase, e_bif) in [(true, 10.196), (false, -15.394)] {
        let (e, seed, _) = mode_seed(&p, in_phase, 0.01);
        let o = find_periodic_orbit(&p, e, seed, &OrbitOptions::default()).unwrap();
        let f = continue_orbit(&p, &o, &Continuation::to(15.0), &OrbitOptions::default()).unwrap();
        assert!(f.stopped.is_none(), "{:?}", f.stopped);
        let last = f.orbits.last().unwrap();
        assert_eq!(last.energy, 15.0);
        // The normal modes' families are symmetric under the mirror
        // (θ, p) → (−θ, p) composed with time reversal: they cross the
        // section at θ1 = 0, all of them (a jump to the asymmetric branch
        // born at the pitchfork would leave it).
        assert!(f.orbits.iter().all(|o| o.section_points[0][0].abs() < 1e-9));
        // Every member is an orbit of its energy; the energies increase and
        // the period is a smooth function of the energy (each interior
        // period within 1 % of the line through its neighbours: no jump to
        // another family).
        for w in f.orbits.windows(3) {
            assert!(w[1].energy > w[0].energy && w[2].energy > w[1].energy);
            assert!(w[1].residual < 1e-10);
            let s = (w[1].energy - w[0].energy) / (w[2].energy - w[0].energy);
            let line = w[0].period + s * (w[2].period - w[0].period);
            let off = (w[1].period / line - 1.0).abs();
            assert!(
                off < 0.01,
                "E {}: period {} vs {line}",
                w[1].energy,
                w[1].period
            );
        }
        // One multiplier crosses +1: elliptic below, hyperbolic above.
        let plus: Vec<_> = f
            .bifurcations
            .iter()
            .filter(|b| b.multiplier == 1.0)
            .collect();
        assert_eq!(
            plus.len(),
            1,
            "{:?}",
            f.bifurcations.iter().map(|b| b.energy).collect::<Vec<_>>()
        );
        let b = plus[0];
        let tr = b.orbit.dp[0][0] + b.orbit.dp[1][1];
        eprintln!(
            "in phase {in_phase}: {} orbits, tr DP = 2 at E = {:.9} ({:.2e})",
            f.orbits.len(),
            b.energy,
            tr - 2.0
        );
        assert!((tr - 2.0).abs() < 1e-6, "{tr}");
        assert!((b.energy - e_bif).abs() < 1e-2, "{}", b.energy);
        // Fresh orbits just below and above (seeded from the bifurcating
        // one): elliptic, then hyperbolic.
        let s = b.orbit.section_points[0];
        let below = find_periodic_orbit(&p, b.energy - 0.05, s, &OrbitOptions::default()).unwrap();
        let above = find_periodic_orbit(&p, b.energy + 0.05, s, &OrbitOptions::default()).unwrap();
        assert_eq!(
            (below.stability, above.stability),
            (Stability::Elliptic, Stability::Hyperbolic)
        );
        assert!(last.stability == Stability::Hyperbolic);
    }
}

/// A weakly driven, damped pendulum: its periodic response against the
/// linear steady state `Re[(G − Ω² M0 + iΩB)⁻¹ F e^{iΩt}]`, and its Floquet
/// multipliers against `e^{μT}` of the linear system's eigenvalues μ.
#[test]
fn a_weakly_driven_damped_pendulum_has_the_linear_steady_state_and_multipliers() {
    use dpend_analysis::orbits::find_forced_orbit;
    use nalgebra::{Complex, Matrix2, Matrix4, Vector2};
    let (b, omega) = (0.3, 2.0);
    let period = std::f64::consts::TAU / omega;
    let p0 = pendulum();
    let [j1, j2, k, g1, g2] = p0.coefficients();
    let m0 = Matrix2::new(j1, k, k, j2);
    let mut errs = Vec::new();
    for amp in [0.04, 0.02] {
        let p = p0.with_forces(move |t: f64, _y: &[f64; 4], w: [f64; 2]| {
            [amp * (omega * t).cos() - b * w[0], -b * w[1]]
        });
        // The linear response: Z = (G − Ω² M0 + iΩ B)⁻¹ F.
        let c = |x: f64| Complex::new(x, 0.0);
        let a = Matrix2::new(
            c(g1) - c(omega * omega * j1) + Complex::new(0.0, omega * b),
            -c(omega * omega * k),
            -c(omega * omega * k),
            c(g2) - c(omega * omega * j2) + Complex::new(0.0, omega * b),
        );
        let z = a.lu().solve(&Vector2::new(c(amp), c(0.0))).unwrap();
        let theta = [z[0].re, z[1].re];
        let w = [-omega * z[0].im, -omega * z[1].im];
        let o = find_forced_orbit(&p, 0.0, period, [0.0; 4], &OrbitOptions::default()).unwrap();
        let v = p.velocities(&o.state);
        let got = [o.state[0], o.state[1], v[0], v[1]];
        let want = [theta[0], theta[1], w[0], w[1]];
        let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = got
            .iter()
            .zip(&want)
            .fold(0.0f64, |m, (g, w)| m.max((g - w).abs()))
            / scale;
        eprintln!(
            "A = {amp}: response {got:?} vs linear {want:?}: relative {err:.3e}; multipliers {:?}",
            o.multipliers
        );
        assert!(o.residual < 1e-10 && o.stable);
        errs.push(err);
        // Multipliers: e^{μ T} of the linear system [[0, I], [−M0⁻¹G, −M0⁻¹B]].
        let mi = m0.try_inverse().unwrap();
        let (kg, kb) = (mi * Matrix2::new(g1, 0.0, 0.0, g2), mi * b);
        let lin = Matrix4::new(
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            -kg[(0, 0)],
            -kg[(0, 1)],
            -kb[(0, 0)],
            -kb[(0, 1)],
            -kg[(1, 0)],
            -kg[(1, 1)],
            -kb[(1, 0)],
            -kb[(1, 1)],
        );
        let mut want_m: Vec<Complex<f64>> = lin
            .complex_eigenvalues()
            .iter()
            .map(|mu| (mu * period).exp())
            .collect();
        for got in o.multipliers {
            let g = Complex::new(got.0, got.1);
            let (i, d) = want_m
                .iter()
                .enumerate()
                .map(|(i, w)| (i, (w - g).norm()))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            assert!(d < 1e-4, "multiplier {g} vs {:?}", want_m);
            want_m.remove(i);
        }
    }
    // The nonlinear correction is of relative order A²: half the drive, a
    // quarter of the difference.
    let ratio = errs[0] / errs[1];
    assert!((3.0..5.0).contains(&ratio), "{errs:?}");
}
