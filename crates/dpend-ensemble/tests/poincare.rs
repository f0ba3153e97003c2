//! The fixed-energy Poincaré quantity: against `dpend_analysis::poincare`
//! (Dopri5 with event location at tight tolerance), on the section, at the
//! energy, NaN where a seed cannot have it, independent of the tiling.
#![allow(clippy::unwrap_used)]

use dpend_analysis::poincare::{energy_seed, section_orbit, Coord, PoincareSection, SectionRun};
use dpend_analysis::{Integrator, Method};
use dpend_ensemble::engine::{run, Member, Options, Quantity};
use dpend_ensemble::map::{section_min_energy, shard_rows, Axis, MapSpec, Param};
use dpend_models::Pendulum;
use dpend_ode::{Direction, Rk4, Stepper};

fn unit() -> Pendulum {
    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
}

fn quantity(k: usize, e: f64, projection: [Coord; 2]) -> Quantity {
    Quantity::Poincare {
        crossings: k,
        section: PoincareSection {
            projection,
            ..PoincareSection::default()
        },
        energy: e,
    }
}

/// `k` crossings of every start, projected on `projection`.
fn crossings(starts: &[[f64; 4]], k: usize, proj: [Coord; 2], dt: f64, t_end: f64) -> Vec<f64> {
    let p = unit();
    let mut out = vec![0.0; starts.len() * 2 * k];
    run(
        &quantity(k, 0.0, proj),
        starts.len(),
        |i| Member {
            pendulum: p,
            y0: starts[i],
        },
        &Options::rk4(dt, t_end),
        &mut out,
    );
    out
}

fn dopri5(y0: [f64; 4], k: usize) -> Vec<[f64; 2]> {
    let run = SectionRun {
        t_end: 1000.0,
        max_crossings: Some(k),
        solver: Integrator {
            method: Method::Dopri5,
            ..Integrator::dop853(1e-13)
        },
    };
    section_orbit(&unit(), y0, &PoincareSection::default(), &run)
        .unwrap()
        .iter()
        .map(|c| c.point)
        .collect()
}

/// Regular orbits (quasi-periodic at E = −25 J near the bottom, and the
/// island around (0, 1) at E = −10 J): their first 20 crossings (about 50 s)
/// with RK4 at dt = 0.01 agree with Dopri5's events at rtol = atol = 1e-13
/// to within 2e-5 (measured worst over the four orbits: 1.2e-5, in ω1; at
/// the first crossing 1.6e-7 to 1.7e-6), and the error is of RK4's order:
/// halving the step divides it by more than 10 (fourth order: 16; measured
/// 13-16 over the first 10 crossings).
#[test]
fn regular_orbits_agree_with_dopri5_events() {
    let p = unit();
    let sec = PoincareSection::default();
    let k = 20;
    let mut seeds = Vec::new();
    for (e, s) in [
        (-25.0, [0.1, 0.0]),
        (-25.0, [0.3, 0.5]),
        (-25.0, [-0.2, 1.0]),
        (-10.0, [0.0, 1.0]),
    ] {
        seeds.push(energy_seed(&p, &sec, e, s[0], s[1]).unwrap().unwrap());
    }
    let proj = [Coord::Theta1, Coord::Omega1];
    let a = crossings(&seeds, k, proj, 0.01, 1000.0);
    let b = crossings(&seeds, k, proj, 0.005, 1000.0);
    for (i, y0) in seeds.iter().enumerate() {
        let reference = dopri5(*y0, k);
        assert_eq!(reference.len(), k);
        let err = |v: &[f64], n: usize| {
            let (x, y) = (v[i * 2 * k + 2 * n], v[i * 2 * k + 2 * n + 1]);
            (x - reference[n][0]).abs().max((y - reference[n][1]).abs())
        };
        let worst = (0..k).map(|n| err(&a, n)).fold(0.0, f64::max);
        let early = (0..10).map(|n| err(&a, n)).fold(0.0, f64::max);
        let early_half = (0..10).map(|n| err(&b, n)).fold(0.0, f64::max);
        eprintln!("seed {i}: worst {worst:e}, first {:e}, first 10 at dt 0.01 / 0.005: {early:e} / {early_half:e}", err(&a, 0));
        assert!(worst < 2e-5, "seed {i}: {worst:e}");
        assert!(
            early_half * 10.0 < early,
            "seed {i}: {early:e} -> {early_half:e}"
        );
    }
}

/// The largest relative energy error of RK4's steps (the very trajectory
/// of the lanes: bit for bit `dpend_ode::Rk4`) over `[0, t_end]`.
fn rk4_energy_error(y0: [f64; 4], e: f64, dt: f64, t_end: f64) -> f64 {
    let p = unit();
    let mut s = Rk4::new(p, 0.0, y0, t_end, dt).unwrap();
    let mut worst: f64 = 0.0;
    while !s.finished() {
        s.step().unwrap();
        worst = worst.max((p.energy(s.y()).total - e).abs() / p.energy_scale(e));
    }
    worst
}

/// Every crossing up to T = 200 s lies on the section (θ2 = 0 mod 2π,
/// wrapped to 0), is crossed rising (ω2 > 0) and has the seed's energy to
/// within RK4's own energy error over the run (5 % above the largest at its
/// steps, for the interpolation; measured: at most 1.1 % above, relative
/// errors 2e-7 to 1e-6 at E = −25 J, 4e-6 to 3.4e-4 at E = −10 J), in the regular region at E = −25 J and
/// in the chaotic sea at E = −10 J. Two runs with the projections (θ1, ω1)
/// and (θ2, ω2) give the whole state at each crossing.
#[test]
fn crossings_are_on_the_section_at_the_energy() {
    let p = unit();
    let sec = PoincareSection::default();
    let (k, t_end) = (1000, 200.0);
    for (e, seeds) in [
        (-25.0, [[0.1, 0.0], [0.3, 0.5], [-0.4, -1.0]]),
        (-10.0, [[0.0, 1.0], [1.0, 0.0], [-0.5, -3.0]]),
    ] {
        let starts: Vec<_> = seeds
            .iter()
            .map(|s| energy_seed(&p, &sec, e, s[0], s[1]).unwrap().unwrap())
            .collect();
        let a = crossings(&starts, k, [Coord::Theta1, Coord::Omega1], 0.01, t_end);
        let b = crossings(&starts, k, [Coord::Theta2, Coord::Omega2], 0.01, t_end);
        for (i, y0) in starts.iter().enumerate() {
            let bound = rk4_energy_error(*y0, e, 0.01, t_end);
            let mut worst: f64 = 0.0;
            let mut n = 0;
            while n < k && a[i * 2 * k + 2 * n].is_finite() {
                let at = i * 2 * k + 2 * n;
                let (t1, w1, t2, w2) = (a[at], a[at + 1], b[at], b[at + 1]);
                assert!(t2.abs() < 1e-12, "θ2 = {t2}");
                assert!(w2 > 0.0);
                let y = p.canonical_from_velocities([t1, t2, w1, w2]).unwrap();
                let h = p.energy(&y).total;
                worst = worst.max((h - e).abs() / p.energy_scale(e));
                n += 1;
            }
            // NaN-padded after the last crossing before T.
            assert!(n > 50 && n < k, "{n} crossings");
            assert!(a[i * 2 * k + 2 * n..(i + 1) * 2 * k]
                .iter()
                .all(|v| v.is_nan()));
            eprintln!(
                "E = {e}, seed {i}: {n} crossings, energy error {worst:e} (RK4 steps: {bound:e})"
            );
            assert!(worst <= 1.05 * bound, "{worst:e} > {bound:e}");
        }
    }
}

fn spec(e: f64, k: usize, x: Axis, y: Axis, t_end: f64) -> MapSpec {
    MapSpec {
        x,
        y,
        base: unit(),
        start: [0.0; 4],
        quantity: quantity(
            k,
            e,
            [x.param, y.param].map(|p| match p {
                Param::Theta1 => Coord::Theta1,
                Param::Omega1 => Coord::Omega1,
                Param::Theta2 => Coord::Theta2,
                _ => Coord::Omega2,
            }),
        ),
        options: Options::rk4(0.01, t_end),
    }
}

fn th1(from: f64, to: f64, n: usize) -> Axis {
    Axis {
        param: Param::Theta1,
        from,
        to,
        n,
    }
}

fn om1(from: f64, to: f64, n: usize) -> Axis {
    Axis {
        param: Param::Omega1,
        from,
        to,
        n,
    }
}

/// Seeds outside the energetically allowed region give NaN everywhere (and
/// are not integrated), the others a first crossing; the map is the same
/// bits computed whole, by shards of rows, one point at a time, or with the
/// axes swapped (then the projection is swapped too); a shorter T gives a
/// prefix of the crossings, bit for bit, NaN-padded.
#[test]
fn map_seeds_nan_shards_and_prefixes() {
    let p = unit();
    let (e, k) = (-15.0, 12);
    let m = spec(e, k, th1(-2.5, 2.5, 23), om1(-7.0, 7.0, 19), 60.0);
    m.validate().unwrap();
    let w = m.row_len();
    let mut whole = vec![0.0; m.len() * 2 * k];
    m.compute_rows(0..m.y.n, &mut whole);
    let (mut nan, mut ok) = (0, 0);
    for r in 0..m.y.n {
        for c in 0..m.x.n {
            let v = &whole[r * w + c * 2 * k..r * w + (c + 1) * 2 * k];
            let seed = energy_seed(
                &p,
                &PoincareSection::default(),
                e,
                m.x.value(c),
                m.y.value(r),
            )
            .unwrap();
            if seed.is_none() {
                assert!(v.iter().all(|x| x.is_nan()));
                nan += 1;
            } else {
                assert!(v[0].is_finite() && v[1].is_finite(), "({r}, {c})");
                ok += 1;
                // One point alone: the same bits.
                let mut one = vec![0.0; 2 * k];
                run(
                    &m.quantity,
                    1,
                    |_| m.member(r, c).unwrap(),
                    &m.options,
                    &mut one,
                );
                assert!(one.iter().zip(v).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }
    assert!(nan > 50 && ok > 50, "{nan} NaN, {ok} seeded");
    for parts in [2, 5, 19] {
        let mut joined = Vec::new();
        for s in 0..parts {
            let rows = shard_rows(m.y.n, s, parts);
            let mut buf = vec![0.0; rows.len() * w];
            m.compute_rows(rows, &mut buf);
            joined.extend(buf);
        }
        assert!(joined
            .iter()
            .zip(&whole)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
    // Axes swapped: the transposed map with the pair swapped.
    let t = spec(e, k, om1(-7.0, 7.0, 19), th1(-2.5, 2.5, 23), 60.0);
    let mut tr = vec![0.0; t.len() * 2 * k];
    t.compute_rows(0..t.y.n, &mut tr);
    for r in 0..m.y.n {
        for c in 0..m.x.n {
            for n in 0..k {
                let a = &whole[r * w + c * 2 * k + 2 * n..][..2];
                let b = &tr[c * t.row_len() + r * 2 * k + 2 * n..][..2];
                assert_eq!(
                    (a[0].to_bits(), a[1].to_bits()),
                    (b[1].to_bits(), b[0].to_bits())
                );
            }
        }
    }
    // A shorter run: a prefix of the same crossings.
    let s = spec(e, k, th1(-2.5, 2.5, 23), om1(-7.0, 7.0, 19), 7.0);
    let mut short = vec![0.0; s.len() * 2 * k];
    s.compute_rows(0..s.y.n, &mut short);
    let mut cut = 0;
    for (a, b) in short.chunks(2 * k).zip(whole.chunks(2 * k)) {
        let n = a.iter().take_while(|v| v.is_finite()).count();
        assert!(a[n..].iter().all(|v| v.is_nan()));
        assert!(a[..n]
            .iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        cut += usize::from(b[0].is_finite() && n < 2 * k);
    }
    assert!(cut > 50);
}

/// What a fixed-energy map rejects, by name.
#[test]
fn bad_poincare_maps_are_rejected() {
    let good = spec(-10.0, 5, th1(-1.0, 1.0, 3), om1(-1.0, 1.0, 3), 10.0);
    good.validate().unwrap();
    let p = unit();
    assert_eq!(
        section_min_energy(&p, &PoincareSection::default()),
        -9.81 - 19.62
    );
    let field = |m: MapSpec| match m.validate() {
        Err(dpend_models::ModelError::InvalidParameter { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    let with = |f: &dyn Fn(&mut usize, &mut PoincareSection, &mut f64)| {
        let mut m = good;
        if let Quantity::Poincare {
            crossings,
            section,
            energy,
        } = &mut m.quantity
        {
            f(crossings, section, energy);
        }
        m
    };
    assert_eq!(field(with(&|k, _, _| *k = 0)), "crossings");
    assert_eq!(field(with(&|k, _, _| *k = 100_001)), "crossings");
    assert_eq!(field(with(&|_, _, e| *e = -29.5)), "energy");
    assert_eq!(field(with(&|_, _, e| *e = f64::NAN)), "energy");
    assert_eq!(field(with(&|_, s, _| s.coord = Coord::P1)), "section");
    assert_eq!(
        field(with(&|_, s, _| s.direction = Direction::Both)),
        "direction"
    );
    // A θ1 section wants θ2 and ω2.
    assert_eq!(field(with(&|_, s, _| s.coord = Coord::Theta1)), "axes");
    let mut m = good;
    m.y.param = Param::M2;
    assert_eq!(field(m), "axes");
    // The energy at the minimum is allowed (the one seed at rest... has no
    // rising direction: NaN), just below it is not.
    with(&|_, _, e| *e = -29.43).validate().unwrap();
}
