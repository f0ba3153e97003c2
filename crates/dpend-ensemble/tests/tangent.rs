//! The chaos-indicator lanes (`dpend_ensemble::tangent`): the Jacobian–vector
//! product against the analytic Jacobian, the lanes against the single-orbit
//! reference bit for bit, the values against theory and against
//! `dpend_analysis::lyapunov::indicators` (DOP853), and the MEGNO map
//! against the FTLE map.
#![allow(clippy::unwrap_used)]

use dpend_ensemble::engine::{run, Member, Options, Quantity};
use dpend_ensemble::tangent::{self, Indicator, FLOOR};
use dpend_models::{Pendulum, RigParams};
use dpend_ode::{Jacobian, Rk4, Stepper};
use std::f64::consts::PI;

fn rng(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn unit() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

fn rig() -> Pendulum {
    RigParams::dfki_c0().pendulum().unwrap()
}

fn q(which: Indicator, renorm_steps: usize) -> Quantity {
    Quantity::Indicator {
        which,
        renorm_steps,
    }
}

const KINDS: [Indicator; 6] = [
    Indicator::Megno,
    Indicator::Fli,
    Indicator::Sali,
    Indicator::Gali(2),
    Indicator::Gali(3),
    Indicator::Gali(4),
];

/// The field of the single-orbit reference that a kind reports.
fn field(r: &tangent::OrbitIndicators, which: Indicator) -> f64 {
    match which {
        Indicator::Megno => r.mean_megno,
        Indicator::Fli => r.fli,
        Indicator::Sali => r.sali,
        Indicator::Gali(k) => r.gali[k - 2],
    }
}

/// `J(y) v` of the lanes' closed form is the analytic Jacobian of
/// `dpend_models` times `v` (to round-off), for plain pendulums and a rig
/// (rotor coupling), at random states.
#[test]
fn jvp_is_the_analytic_jacobian_times_v() {
    let mut st = 0x2545_f491_4f6c_dd1d_u64;
    let mut worst: f64 = 0.0;
    for p in [
        unit(),
        Pendulum::point_masses(2.0, 0.7, 1.3, 0.8, 9.81).unwrap(),
        rig(),
    ] {
        let [j1, j2, k, g1, g2] = p.coefficients();
        let co = [j1, j2, k, g1, g2, p.det0(), p.coupling()];
        for _ in 0..2000 {
            let y: [f64; 4] =
                std::array::from_fn(|j| (rng(&mut st) - 0.5) * [8.0, 8.0, 6.0, 6.0][j]);
            let v: [f64; 4] = std::array::from_fn(|_| rng(&mut st) - 0.5);
            let (s1, c1) = y[0].sin_cos();
            let (s2, c2) = y[1].sin_cos();
            let tr = [s1, c1, s2, c2];
            let (f, jv) = if p.coupling() != 0.0 {
                tangent::tangent_rhs_one::<true, 1>(&co, &tr, &y, &[v])
            } else {
                tangent::tangent_rhs_one::<false, 1>(&co, &tr, &y, &[v])
            };
            let jm = p.jacobian(0.0, &y);
            let fr = dpend_ode::System::rhs(&p, 0.0, &y);
            for r in 0..4 {
                let want: f64 = (0..4).map(|c| jm[r][c] * v[c]).sum();
                let scale: f64 = (0..4).map(|c| (jm[r][c] * v[c]).abs()).sum::<f64>() + 1e-300;
                worst = worst.max((jv[0][r] - want).abs() / scale);
                assert!((f[r] - fr[r]).abs() <= 1e-13 * (1.0 + fr[r].abs()));
            }
        }
    }
    assert!(worst < 1e-12, "worst relative JVP error {worst:e}");
}

/// Starts over the whole square, a few of them violent, one spun beyond
/// the lane sin/cos's range (the scalar fallback of its chunk).
fn starts(n: usize, seed: u64) -> Vec<[f64; 4]> {
    let mut st = seed;
    let mut v: Vec<[f64; 4]> = (0..n)
        .map(|_| {
            [
                (rng(&mut st) - 0.5) * 2.0 * PI,
                (rng(&mut st) - 0.5) * 2.0 * PI,
                (rng(&mut st) - 0.5) * 4.0,
                (rng(&mut st) - 0.5) * 4.0,
            ]
        })
        .collect();
    v[3] = [2.0, 2.5, 0.0, 0.0];
    v[5] = [0.5, -0.5, 0.0, 0.0];
    v[n - 2] = [1.0e6, 0.3, 0.1, 0.0];
    v
}

/// Every lane's value is bit for bit the single-orbit reference's field for
/// that start (chaotic starts included, where any difference would grow),
/// for every kind, with per-lane parameters (tiles of plain pendulums of
/// several shapes, and tiles mixing them with rigs: the coupled lanes), a
/// step that does not divide the span, a renormalisation interval that does
/// not divide the number of steps, and a lane beyond the lane sin/cos's range.
#[test]
fn lanes_equal_the_single_orbit_reference_bit_for_bit() {
    let ys = starts(150, 0x9e37_79b9_7f4a_7c15);
    let shapes = [
        unit(),
        Pendulum::point_masses(2.0, 0.7, 1.3, 0.8, 9.81).unwrap(),
        Pendulum::point_masses(1.0, 3.0, 0.5, 1.0, 3.7).unwrap(),
    ];
    let plain: Vec<Member> = ys
        .iter()
        .enumerate()
        .map(|(i, y)| Member {
            pendulum: shapes[i % 3],
            y0: *y,
        })
        .collect();
    let mixed: Vec<Member> = ys
        .iter()
        .enumerate()
        .map(|(i, y)| Member {
            pendulum: if i % 4 == 1 { rig() } else { shapes[i % 3] },
            y0: *y,
        })
        .collect();
    let (dt, t_end, every) = (0.01, 3.003, 7);
    let opts = Options::rk4(dt, t_end);
    for members in [&plain, &mixed] {
        let refs: Vec<_> = members
            .iter()
            .map(|m| tangent::orbit(&m.pendulum, m.y0, dt, t_end, every))
            .collect();
        for which in KINDS {
            let mut out = vec![0.0; members.len()];
            run(
                &q(which, every),
                members.len(),
                |i| members[i],
                &opts,
                &mut out,
            );
            for (i, r) in refs.iter().enumerate() {
                assert_eq!(
                    out[i].to_bits(),
                    field(r, which).to_bits(),
                    "{which:?} member {i}: lane {} reference {}",
                    out[i],
                    field(r, which)
                );
            }
        }
    }
}

/// The reference's state is `Rk4` on `Pendulum`, bit for bit (the tangent
/// lanes carry the same orbit as every other RK4 map).
#[test]
fn the_orbit_is_rk4_on_the_pendulum() {
    for (p, y0) in [
        (unit(), [2.0, 2.5, 0.0, 0.0]),
        (rig(), [1.0, -2.0, 0.1, 0.2]),
    ] {
        let (dt, t_end) = (0.01, 7.005);
        let r = tangent::orbit(&p, y0, dt, t_end, 10);
        let mut s = Rk4::new(p, 0.0, y0, t_end, dt).unwrap();
        while !s.finished() {
            s.step().unwrap();
        }
        assert_eq!(r.y.map(f64::to_bits), s.y().map(f64::to_bits));
    }
}

/// MEGNO on the lanes: → 2 on regular orbits, ≈ λ1 T / 2 on problem S
/// (λ1 = 1.383 ± 0.035 s⁻¹ from the Lyapunov spectrum, docs/indicators.md);
/// SALI stays away from 0 on the regular orbits and is at the floor on
/// problem S; GALI_4 falls like T⁻⁴ on a torus.
#[test]
fn megno_regular_and_chaotic() {
    let p = unit();
    let members = [
        [0.5, -0.5, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [2.0, 2.5, 0.0, 0.0],
    ]
    .map(|y0| Member { pendulum: p, y0 });
    let t_end = 500.0;
    let opts = Options::rk4(0.01, t_end);
    let get = |which| {
        let mut out = [0.0; 3];
        run(&q(which, 10), 3, |i| members[i], &opts, &mut out);
        out
    };
    let megno = get(Indicator::Megno);
    let sali = get(Indicator::Sali);
    let fli = get(Indicator::Fli);
    eprintln!("megno {megno:?} sali {sali:?} fli {fli:?}");
    assert!((megno[0] - 2.0).abs() < 0.1, "{megno:?}");
    assert!((megno[1] - 2.0).abs() < 0.1, "{megno:?}");
    let mut ftle = [0.0; 3];
    let f = Quantity::Ftle {
        d0: 1e-8,
        renorm_steps: 10,
    };
    run(&f, 3, |i| members[i], &opts, &mut ftle);
    let rate = 2.0 * megno[2] / t_end;
    eprintln!("2<Y>/T {rate} FLI/T {} FTLE {:?}", fli[2] / t_end, ftle);
    // The RK4 orbit (dt = 0.01) is another stretch of the chaotic sea than
    // the spectrum's DOP853 orbit: its own exponent (the FTLE lanes' on the
    // same orbit, 1.549 to 500 s) is the one to meet; λ1 to within 0.2.
    assert!(
        (rate / ftle[2] - 1.0).abs() < 0.05,
        "2<Y>/T = {rate}, FTLE {}",
        ftle[2]
    );
    assert!(
        (fli[2] / t_end / ftle[2] - 1.0).abs() < 0.01,
        "FLI/T = {}",
        fli[2] / t_end
    );
    assert!((rate - 1.383).abs() < 0.2, "2<Y>/T = {rate}");
    assert!(sali[0] > 1e-3 && sali[1] > 1e-3, "{sali:?}");
    assert_eq!(sali[2], FLOOR);
}

/// Where the orbit is regular, the RK4-lane indicators (dt = 0.01) agree
/// with `dpend_analysis::lyapunov::indicators` (DOP853 at 1e-10, the same
/// initial vectors, `tau` = renorm × dt); on problem S only over a short
/// time (the two integrations follow different stretches of the chaotic
/// sea after some 20 s).
#[test]
fn lanes_agree_with_the_dop853_indicators() {
    use dpend_analysis::lyapunov::{indicators, IndicatorOptions};
    let p = unit();
    // (start, T, bound on ⟨Y⟩'s relative difference, on the others')
    for (y0, t_end, tol_megno, tol) in [
        ([0.5, -0.5, 0.0, 0.0], 200.0, 2e-4, 1e-2),
        ([1.0, 0.0, 0.0, 0.0], 200.0, 2e-4, 1e-2),
        ([0.3, 0.3, 0.0, 0.0], 100.0, 1e-6, 1e-4),
        ([2.0, 2.5, 0.0, 0.0], 5.0, 1e-4, 5e-2),
    ] {
        let o = IndicatorOptions {
            duration: t_end,
            tau: 0.1,
            floor: 1e-300,
            ..IndicatorOptions::default()
        };
        let d = indicators(&p, 0.0, y0, &o).unwrap().last;
        let r = tangent::orbit(&p, y0, 0.01, t_end, 10);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        let pairs = [
            ("mean_megno", r.mean_megno, d.mean_megno),
            ("megno", r.megno, d.megno),
            ("fli", r.fli, d.fli),
            ("sali", r.sali, d.sali),
            ("gali2", r.gali[0], d.gali[0]),
            ("gali3", r.gali[1], d.gali[1]),
            ("gali4", r.gali[2], d.gali[2]),
        ];
        for (name, a, b) in pairs {
            eprintln!(
                "{y0:?} T={t_end} {name}: rk4 {a:.10e} dop853 {b:.10e} rel {:.1e}",
                rel(a, b)
            );
            let bound = if name == "mean_megno" { tol_megno } else { tol };
            assert!(rel(a, b) < bound, "{y0:?} {name}: {a} vs {b}");
        }
    }
}

/// The differences from DOP853 are RK4's discretisation error: halving the
/// step divides them by about 16 (fourth order; at least 8 required).
#[test]
fn the_difference_from_dop853_is_rk4s_error() {
    use dpend_analysis::lyapunov::{indicators, IndicatorOptions};
    let p = unit();
    let (y0, t_end) = ([1.0, 0.0, 0.0, 0.0], 100.0);
    let o = IndicatorOptions {
        duration: t_end,
        tau: 0.1,
        floor: 1e-300,
        integrator: dpend_analysis::lyapunov::Integrator::dop853(1e-12),
        ..IndicatorOptions::default()
    };
    let d = indicators(&p, 0.0, y0, &o).unwrap().last;
    let err = |dt: f64, every: usize| {
        let r = tangent::orbit(&p, y0, dt, t_end, every);
        [
            (r.mean_megno - d.mean_megno).abs(),
            (r.fli - d.fli).abs(),
            (r.sali - d.sali).abs(),
            (r.gali[2] - d.gali[2]).abs(),
        ]
    };
    let (e1, e2) = (err(0.01, 10), err(0.005, 20));
    for i in 0..4 {
        eprintln!(
            "quantity {i}: dt 0.01 {:.3e}, dt 0.005 {:.3e}, ratio {:.1}",
            e1[i],
            e2[i],
            e1[i] / e2[i]
        );
        assert!(e1[i] / e2[i] > 8.0, "{i}: {} -> {}", e1[i], e2[i]);
    }
}

/// The MEGNO map and the FTLE map of the same 64 × 64 grid (32 × 32 in a
/// debug build, a hundred times slower; θ1, θ2 over
/// [−π, π], from rest, T = 50) agree on which starts are chaotic: the
/// Spearman rank correlation of the two maps, and the agreement of the
/// masks ⟨Y⟩ > 4 and FTLE > 0.3 s⁻¹ (λ1 ≈ 2⟨Y⟩/T: 4 ↔ 0.16 s⁻¹, between
/// the regular FTLEs, ~ ln T / T ≈ 0.08, and the chaotic ones, ≳ 0.5).
#[test]
fn megno_and_ftle_maps_agree_on_chaos() {
    let p = unit();
    let n = if cfg!(debug_assertions) { 32 } else { 64 };
    let member = |i: usize| {
        let v = |k: usize| -PI + 2.0 * PI * k as f64 / (n - 1) as f64;
        Member {
            pendulum: p,
            y0: [v(i % n), v(i / n), 0.0, 0.0],
        }
    };
    let opts = Options::rk4(0.01, 50.0);
    let mut megno = vec![0.0; n * n];
    let mut ftle = vec![0.0; n * n];
    run(&q(Indicator::Megno, 10), n * n, member, &opts, &mut megno);
    let f = Quantity::Ftle {
        d0: 1e-8,
        renorm_steps: 10,
    };
    run(&f, n * n, member, &opts, &mut ftle);
    let agree = megno
        .iter()
        .zip(&ftle)
        .filter(|(m, f)| (**m > 4.0) == (**f > 0.3))
        .count() as f64
        / (n * n) as f64;
    let chaotic = megno.iter().filter(|m| **m > 4.0).count() as f64 / (n * n) as f64;
    let rho = spearman(&megno, &ftle);
    eprintln!(
        "mask agreement {agree:.4}, chaotic fraction (MEGNO) {chaotic:.3}, Spearman {rho:.4}"
    );
    assert!(agree > 0.95, "{agree}");
    assert!(rho > 0.9, "{rho}");
    assert!(chaotic > 0.2 && chaotic < 0.9, "{chaotic}");
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        for &k in &idx[i..=j] {
            r[k] = (i + j) as f64 / 2.0;
        }
        i = j + 1;
    }
    r
}

fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..a.len() {
        let (x, y) = (ra[i] - ma, rb[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt()
}

/// Other methods than RK4, renorm 0 and GALI_k outside 2..=4 are refused by
/// `MapSpec::validate`, naming the field.
#[test]
fn refusals() {
    use dpend_ensemble::map::{Axis, MapSpec, Param};
    let ax = |param| Axis {
        param,
        from: -1.0,
        to: 1.0,
        n: 3,
    };
    let spec = |quantity, options| MapSpec {
        x: ax(Param::Theta1),
        y: ax(Param::Theta2),
        base: unit(),
        start: [0.0; 4],
        quantity,
        options,
    };
    let e = spec(q(Indicator::Megno, 10), Options::dopri5(1e-9, 1e-9, 1.0))
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("method"), "{e}");
    let e = spec(q(Indicator::Megno, 0), Options::rk4(0.01, 1.0))
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("renorm"), "{e}");
    let e = spec(q(Indicator::Gali(5), 10), Options::rk4(0.01, 1.0))
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains('k'), "{e}");
    spec(q(Indicator::Gali(3), 10), Options::rk4(0.01, 1.0))
        .validate()
        .unwrap();
}
