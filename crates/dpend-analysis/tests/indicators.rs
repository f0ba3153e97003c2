//! MEGNO, FLI, SALI and GALI against what theory says of regular and chaotic
//! orbits, and against the Lyapunov spectrum computed independently (QR of
//! the tangent flow, `lyapunov::spectrum`).
#![allow(clippy::unwrap_used)]

use dpend_analysis::lyapunov::{
    indicators, spectrum, IndicatorOptions, IndicatorSample, SpectrumOptions,
};
use dpend_analysis::AnalysisError;
use dpend_models::Pendulum;

fn pendulum() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

/// The least-squares slope of `y` against `x`.
fn slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

#[test]
fn a_regular_orbit_has_megno_2_and_the_torus_laws_of_gali() {
    let p = pendulum();
    for y0 in [[0.5, -0.5, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]] {
        let o = IndicatorOptions {
            duration: 1000.0,
            ..IndicatorOptions::default()
        };
        let r = indicators(&p, 0.0, y0, &o).unwrap();
        let m = r.last.mean_megno;
        assert!((m - 2.0).abs() < 0.1, "{y0:?}: <Y> = {m}");
        // Nothing reaches the floor; SALI and GALI_2 stay away from 0.
        assert!(r.sali_floor_time.is_none() && r.gali_floor_time.iter().all(Option::is_none));
        let late: Vec<&IndicatorSample> = r.history.iter().filter(|s| s.t >= 100.0).collect();
        let min_sali = late.iter().map(|s| s.sali).fold(f64::INFINITY, f64::min);
        let min_g2 = late.iter().map(|s| s.gali[0]).fold(f64::INFINITY, f64::min);
        assert!(
            min_sali > 1e-3 && min_g2 > 1e-3,
            "{y0:?}: {min_sali}, {min_g2}"
        );
        // GALI_3 ∝ t⁻², GALI_4 ∝ t⁻⁴ (N = 2 degrees of freedom).
        let fit = |k: usize| {
            let pts: Vec<(f64, f64)> = late.iter().map(|s| (s.t.ln(), s.gali[k].ln())).collect();
            slope(&pts)
        };
        let (s3, s4) = (fit(1), fit(2));
        eprintln!("{y0:?}: <Y> {m:.4}, GALI_3 slope {s3:.3}, GALI_4 slope {s4:.3}");
        assert!((s3 + 2.0).abs() < 0.6, "{y0:?}: GALI_3 ∝ t^{s3}");
        assert!((s4 + 4.0).abs() < 1.0, "{y0:?}: GALI_4 ∝ t^{s4}");
        // The FLI grows like ln t only: far below λ t for any λ ≥ 0.05.
        assert!(r.last.fli < 0.05 * 1000.0, "{y0:?}: FLI {}", r.last.fli);
    }
}

#[test]
fn on_problem_s_megno_grows_at_half_lambda1_and_sali_falls_at_lambda1_minus_lambda2() {
    let p = pendulum();
    let y0 = [2.0, 2.5, 0.0, 0.0];
    let o = IndicatorOptions {
        duration: 500.0,
        ..IndicatorOptions::default()
    };
    let r = indicators(&p, 0.0, y0, &o).unwrap();
    let s = spectrum(
        &p,
        0.0,
        y0,
        &SpectrumOptions {
            transient: 0.0,
            duration: 500.0,
            tau: 0.5,
            ..SpectrumOptions::default()
        },
    )
    .unwrap();
    let l1 = s.exponents[0];
    // ⟨Y⟩ ≈ λ1 t / 2 and the FLI ≈ λ1 t at large t. The two runs integrate
    // different systems (22 and 20 components), so their adaptive steps
    // differ and after some 20 s they follow different stretches of the
    // chaotic sea: agreement to the exponent's finite-time spread (its
    // standard error over the spectrum's blocks, a few per cent).
    let spread = (3.0 * s.uncertainty[0] / l1).max(0.03);
    let megno_rate = 2.0 * r.last.mean_megno / 500.0;
    let fli_rate = r.last.fli / 500.0;
    eprintln!(
        "λ1 {l1:.4} ± {:.4}; 2<Y>/t {megno_rate:.4}; FLI/t {fli_rate:.4}",
        s.uncertainty[0]
    );
    assert!(
        (megno_rate / l1 - 1.0).abs() < spread,
        "{megno_rate} vs {l1}"
    );
    assert!((fli_rate / l1 - 1.0).abs() < spread, "{fli_rate} vs {l1}");
    // SALI falls like e^{−(λ1 − λ2) t}: its rate against the finite-time
    // exponents of the spectrum over the same stretch of the same orbit.
    let t_floor = r.sali_floor_time.expect("SALI reaches the floor");
    let decay: Vec<(f64, f64)> = r
        .history
        .iter()
        .filter(|x| x.t >= 3.0 && x.t < t_floor - 1.0)
        .map(|x| (x.t, x.sali.ln()))
        .collect();
    let rate = -slope(&decay);
    let w = spectrum(
        &p,
        0.0,
        y0,
        &SpectrumOptions {
            transient: 3.0,
            duration: t_floor - 4.0,
            tau: 0.5,
            segments: 2,
            ..SpectrumOptions::default()
        },
    )
    .unwrap();
    let gap = w.exponents[0] - w.exponents[1];
    eprintln!("SALI below the floor at t = {t_floor}; rate {rate:.4} vs λ1 − λ2 = {gap:.4}");
    assert!((rate / gap - 1.0).abs() < 0.15, "{rate} vs {gap}");
    // GALI_k fall faster with k; GALI_2 behaves as SALI.
    let [g2, g3, g4] = r
        .gali_floor_time
        .map(|t| t.expect("every GALI reaches the floor"));
    assert!(g4 < g3 && g3 < g2, "{g2} {g3} {g4}");
    assert!((g2 - t_floor).abs() <= 1.0, "{g2} vs {t_floor}");
}

/// `Y(t) = (2/s) ∫ σ dΛ = 2 Λ(s) − (2/s) ∫₀ˢ Λ dσ` with `Λ = ln |v1|`: the
/// MEGNO integrals of the ODE against the vector's own growth, sampled.
#[test]
fn megno_is_the_weighted_growth_of_the_first_vector() {
    let p = pendulum();
    for (y0, tol) in [([2.0, 2.5, 0.0, 0.0], 2e-3), ([1.0, 0.0, 0.0, 0.0], 2e-2)] {
        let o = IndicatorOptions {
            duration: 200.0,
            tau: 0.05,
            ..IndicatorOptions::default()
        };
        let r = indicators(&p, 0.0, y0, &o).unwrap();
        let h = &r.history;
        let mut integral = 0.0;
        let mut worst: f64 = 0.0;
        for w in h.windows(2) {
            let (a, b) = (w[0], w[1]);
            integral += 0.5 * (a.ln_norm + b.ln_norm) * (b.t - a.t);
            if b.t >= 50.0 {
                let want = 2.0 * b.ln_norm - 2.0 * integral / b.t;
                let scale = b.megno.abs().max(2.0);
                worst = worst.max((b.megno - want).abs() / scale);
            }
        }
        eprintln!("{y0:?}: largest relative difference {worst:e}");
        assert!(worst < tol, "{y0:?}: {worst}");
    }
}

#[test]
fn the_seed_changes_the_vectors_not_the_verdict() {
    let p = pendulum();
    let base = IndicatorOptions {
        duration: 100.0,
        ..IndicatorOptions::default()
    };
    let a = indicators(&p, 0.0, [2.0, 2.5, 0.0, 0.0], &base).unwrap();
    let b = indicators(
        &p,
        0.0,
        [2.0, 2.5, 0.0, 0.0],
        &IndicatorOptions { seed: 99, ..base },
    )
    .unwrap();
    assert_ne!(a.history[1].sali, b.history[1].sali);
    assert!((a.last.mean_megno / b.last.mean_megno - 1.0).abs() < 0.1);
    // Same seed, same bits.
    let c = indicators(&p, 0.0, [2.0, 2.5, 0.0, 0.0], &base).unwrap();
    assert_eq!(a, c);
}

#[test]
fn bad_options_are_refused_naming_the_field() {
    let p = pendulum();
    let y0 = [0.1, 0.0, 0.0, 0.0];
    let d = IndicatorOptions::default();
    let cases = [
        (IndicatorOptions { duration: 0.0, ..d }, "duration"),
        (
            IndicatorOptions {
                duration: f64::NAN,
                ..d
            },
            "duration",
        ),
        (IndicatorOptions { tau: -1.0, ..d }, "tau"),
        (IndicatorOptions { tau: 300.0, ..d }, "tau"),
        (IndicatorOptions { tau: 1e-6, ..d }, "tau"),
        (IndicatorOptions { floor: 0.0, ..d }, "floor"),
        (IndicatorOptions { floor: 1.0, ..d }, "floor"),
    ];
    for (o, field) in cases {
        match indicators(&p, 0.0, y0, &o) {
            Err(AnalysisError::InvalidOption { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(indicators(&p, 0.0, [f64::NAN, 0.0, 0.0, 0.0], &d).is_err());
    assert!(indicators(&p, f64::INFINITY, y0, &d).is_err());
}

/// sin θ2 of the orbit through `y0` (a bounded observable: θ2 itself
/// drifts as link 2 turns over), sampled every `dt` for `n` samples.
fn samples(y0: [f64; 4], dt: f64, n: usize) -> Vec<f64> {
    use dpend_ode::driver::{solve, Output};
    let p = pendulum();
    let opts = dpend_analysis::Integrator::default()
        .options::<4>(None)
        .unwrap();
    let mut st = dpend_ode::Dop853::new(p, 0.0, y0, dt * n as f64, opts).unwrap();
    let sol = solve(&mut st, &Output::Every(dt), &[]).unwrap();
    sol.y.iter().skip(1).take(n).map(|y| y[1].sin()).collect()
}

#[test]
fn the_zero_one_test_tells_the_regular_orbit_from_problem_s() {
    use dpend_analysis::zero_one::{zero_one_test, ZeroOneOptions};
    let o = ZeroOneOptions::default();
    let regular = zero_one_test(&samples([0.5, -0.5, 0.0, 0.0], 1.0, 2000), &o).unwrap();
    let chaotic = zero_one_test(&samples([2.0, 2.5, 0.0, 0.0], 1.0, 2000), &o).unwrap();
    eprintln!("K regular {:.3}, chaotic {:.3}", regular.k, chaotic.k);
    assert!(regular.k.abs() < 0.2, "{}", regular.k);
    assert!(chaotic.k > 0.8, "{}", chaotic.k);
    assert_eq!((regular.k_c.len(), regular.n_cut), (100, 200));
}

#[test]
fn the_zero_one_test_refuses_bad_series_and_options() {
    use dpend_analysis::zero_one::{zero_one_test, ZeroOneOptions};
    let d = ZeroOneOptions::default();
    let ok: Vec<f64> = (0..200).map(|j| (j as f64).sin()).collect();
    let field = |r: Result<_, AnalysisError>| match r {
        Err(AnalysisError::InvalidOption { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    assert_eq!(field(zero_one_test(&ok[..99], &d)), "samples");
    let mut nan = ok.clone();
    nan[7] = f64::NAN;
    assert_eq!(field(zero_one_test(&nan, &d)), "samples");
    assert_eq!(
        field(zero_one_test(
            &ok,
            &ZeroOneOptions {
                frequencies: 0,
                ..d
            }
        )),
        "frequencies"
    );
    assert_eq!(
        field(zero_one_test(&ok, &ZeroOneOptions { cut: 0.0, ..d })),
        "cut"
    );
    assert_eq!(
        field(zero_one_test(&ok, &ZeroOneOptions { cut: 0.6, ..d })),
        "cut"
    );
    // A constant series: no growth at all, K = 0.
    assert_eq!(zero_one_test(&[1.5; 300], &d).unwrap().k, 0.0);
}
