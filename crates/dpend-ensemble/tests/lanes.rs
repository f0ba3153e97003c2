//! Lanes against the single-trajectory solver, flip times, the lane sin/cos.
#![allow(clippy::unwrap_used)]

use dpend_ensemble::engine::{crossing, run, Member, Options, Quantity};
use dpend_ensemble::lanes::{self, LANES, TRIG_LIMIT};
use dpend_ensemble::map::{shard_rows, Axis, MapSpec, Param};
use dpend_models::{Pendulum, RigParams};
use dpend_ode::{Rk4, Stepper};
use std::f64::consts::PI;

fn rng(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn ulps(a: f64, b: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    let e = b.abs().max(f64::MIN_POSITIVE).log2().floor();
    (a - b).abs() / 2f64.powf(e - 52.0)
}

/// The lane sin/cos is bit for bit dpend-models' scalar one and within 1 ulp
/// of libm over the whole range the pendulum reaches (angles of a pendulum
/// that spins for a long time grow without bound; the lanes cover |x| <= 2^19 π).
#[test]
fn lane_sin_cos_matches_scalar_and_libm() {
    let mut st = 0x1234_5678_9abc_def1_u64;
    let mut worst: f64 = 0.0;
    for i in 0..200_000 {
        let mut x = [0.0; LANES];
        for v in x.iter_mut() {
            let u = rng(&mut st) - 0.5;
            *v = match i % 4 {
                0 => u * 2.0 * PI,
                1 => u * 200.0,
                2 => u * 2.0 * TRIG_LIMIT,
                _ => u * 1e-6 + PI * ((i % 32) as f64 - 16.0) * 0.5,
            };
        }
        let (s, c) = lanes::sin_cos(&x);
        for l in 0..LANES {
            let (ss, cs) = dpend_models::trig::sin_cos(x[l]);
            assert_eq!(s[l].to_bits(), ss.to_bits(), "sin {}", x[l]);
            assert_eq!(c[l].to_bits(), cs.to_bits(), "cos {}", x[l]);
            worst = worst
                .max(ulps(s[l], x[l].sin()))
                .max(ulps(c[l], x[l].cos()));
        }
    }
    assert!(worst <= 1.0, "worst {worst} ulp against libm");
}

fn rk4_final(p: &Pendulum, y0: [f64; 4], t_end: f64, dt: f64) -> [f64; 4] {
    let mut s = Rk4::new(*p, 0.0, y0, t_end, dt).unwrap();
    while !s.finished() {
        s.step().unwrap();
    }
    *s.y()
}

fn starts(n: usize, seed: u64) -> Vec<[f64; 4]> {
    let mut st = seed;
    (0..n)
        .map(|_| {
            [
                (rng(&mut st) - 0.5) * 2.0 * PI,
                (rng(&mut st) - 0.5) * 2.0 * PI,
                (rng(&mut st) - 0.5) * 4.0,
                (rng(&mut st) - 0.5) * 4.0,
            ]
        })
        .collect()
}

/// The lab rig of `data/dfki` (motor rotors: a coupling C ≠ 0, a negative
/// inertia of link 2 about its centre of mass).
fn rig() -> Pendulum {
    RigParams::dfki_c0().pendulum().unwrap()
}

/// Every lane's final state is bit for bit `Rk4` on `Pendulum` (chaotic
/// starts included, where any difference would grow), for a step that
/// divides the span and one that does not, with per-lane parameters: tiles
/// of plain pendulums, and tiles mixing them with rigs (the coupled lanes).
#[test]
fn lanes_equal_the_single_solver_bit_for_bit() {
    let ys = starts(301, 7);
    let mixed: Vec<Pendulum> = (0..ys.len())
        .map(|i| match i % 4 {
            0 => Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap(),
            1 => Pendulum::rods(2.0, 1.0, 1.0, 1.5, 9.81).unwrap(),
            2 => rig(),
            _ => Pendulum::point_masses(1.0 + i as f64 * 0.01, 0.5, 0.7, 1.2, 3.7).unwrap(),
        })
        .collect();
    // The first 128 (one tile) without rigs: the plain lanes.
    let plain: Vec<Pendulum> = (0..ys.len())
        .map(|i| match (i < 128, i % 4) {
            (true, 2) => Pendulum::rods(1.0, 3.0, 0.4, 0.9, 9.81).unwrap(),
            _ => mixed[i],
        })
        .collect();
    assert!(rig().coupling() != 0.0);
    for ((dt, t_end), pends) in [((0.01, 5.0), &mixed), ((0.013, 3.0), &plain)] {
        let opts = Options::rk4(dt, t_end);
        let mut out = vec![0.0; 4 * ys.len()];
        let member = |i: usize| Member {
            pendulum: pends[i],
            y0: ys[i],
        };
        run(&Quantity::FinalState, ys.len(), member, &opts, &mut out);
        for i in 0..ys.len() {
            let want = rk4_final(&pends[i], ys[i], t_end, dt);
            for j in 0..4 {
                assert_eq!(
                    out[4 * i + j].to_bits(),
                    want[j].to_bits(),
                    "lane {i} comp {j}"
                );
            }
        }
        let mut e = vec![0.0; ys.len()];
        run(&Quantity::EnergyError, ys.len(), member, &opts, &mut e);
        for i in 0..ys.len() {
            let p = &pends[i];
            let h0 = p.energy(&ys[i]).total;
            let h = p.energy(&rk4_final(p, ys[i], t_end, dt)).total;
            assert_eq!(e[i], (h - h0).abs() / p.energy_scale(h0));
        }
    }
}

/// Angles beyond the lane sin/cos's range take the scalar path, still bit for bit.
#[test]
fn huge_angles_fall_back_bit_for_bit() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ys = [
        [5e5, 0.3, 1.0, 0.0],
        [9e5, -2e6, 0.0, 1.0],
        [0.1, 0.2, 0.0, 0.0],
    ];
    let opts = Options::rk4(0.01, 1.0);
    let mut out = vec![0.0; 12];
    run(
        &Quantity::FinalState,
        3,
        |i| Member {
            pendulum: p,
            y0: ys[i],
        },
        &opts,
        &mut out,
    );
    for i in 0..3 {
        let want = rk4_final(&p, ys[i], 1.0, 0.01);
        for j in 0..4 {
            assert_eq!(out[4 * i + j].to_bits(), want[j].to_bits());
        }
    }
}

/// The flip time the scalar way: `Rk4` step by step, the same crossing rule.
fn flip_reference(p: &Pendulum, y0: [f64; 4], t_end: f64, dt: f64) -> f64 {
    if y0[0].abs() > PI || y0[1].abs() > PI {
        return 0.0;
    }
    let mut s = Rk4::new(*p, 0.0, y0, t_end, dt).unwrap();
    while !s.finished() {
        let (t, old) = (s.t(), [s.y()[0], s.y()[1]]);
        s.step().unwrap();
        let y = s.y();
        if y[0].abs() > PI || y[1].abs() > PI {
            // Rk4's step: dt, or the remainder on the last one.
            let hs = if s.finished() { t_end - t } else { dt };
            return crossing(t, hs, old, [y[0], y[1]]);
        }
    }
    t_end
}

#[test]
fn flip_times_equal_the_scalar_loop() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ys = starts(517, 99);
    let opts = Options::rk4(0.01, 10.0);
    let mut out = vec![0.0; ys.len()];
    run(
        &Quantity::FlipTime,
        ys.len(),
        |i| Member {
            pendulum: p,
            y0: ys[i],
        },
        &opts,
        &mut out,
    );
    let mut flipped = 0;
    for i in 0..ys.len() {
        let want = flip_reference(&p, ys[i], 10.0, 0.01);
        assert_eq!(out[i].to_bits(), want.to_bits(), "start {:?}", ys[i]);
        flipped += usize::from(out[i] < 10.0);
    }
    // A mix of lanes that stop early and lanes that run to the end.
    assert!(flipped > 50 && flipped < ys.len() - 50, "{flipped}");
}

/// A start whose energy is below what reaching θ = π needs cannot flip: its
/// flip time is T. For point masses m = l = 1 that bound is H < −|G1 − G2| = −g,
/// i.e. 2 cos θ1 + cos θ2 > 1 from rest. Known starts: near upright flips fast.
#[test]
fn flip_times_of_known_starts() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let [_, _, _, g1, g2] = p.coefficients();
    let bound = -(g1 - g2).abs();
    let spec = MapSpec {
        x: Axis {
            param: Param::Theta1,
            from: -PI,
            to: PI,
            n: 64,
        },
        y: Axis {
            param: Param::Theta2,
            from: -PI,
            to: PI,
            n: 64,
        },
        base: p,
        start: [0.0; 4],
        quantity: Quantity::FlipTime,
        options: Options::rk4(0.01, 20.0),
    };
    spec.validate().unwrap();
    let mut out = vec![0.0; spec.len()];
    spec.compute_rows(0..64, &mut out);
    let mut low = 0;
    for r in 0..64 {
        for c in 0..64 {
            let m = spec.member(r, c).unwrap();
            let h = p.energy(&m.y0).total;
            let v = out[r * 64 + c];
            assert!((0.0..=20.0).contains(&v));
            if h < bound - 1e-9 {
                low += 1;
                assert_eq!(v, 20.0, "low-energy start {:?} flipped at {v}", m.y0);
            }
        }
    }
    assert!(low > 500, "{low}");
    // Slightly off upright (θ1 = θ2 = 3.1): falls and flips within a few seconds.
    let mut f = [0.0; 2];
    let ys = [[3.1, 3.1, 0.0, 0.0], [0.5, -0.5, 0.0, 0.0]];
    run(
        &Quantity::FlipTime,
        2,
        |i| Member {
            pendulum: p,
            y0: ys[i],
        },
        &Options::rk4(0.01, 20.0),
        &mut f,
    );
    assert!(f[0] > 0.0 && f[0] < 10.0, "{}", f[0]);
    assert_eq!(f[1], 20.0);
    // Already beyond π: 0.
    let mut z = [1.0];
    run(
        &Quantity::FlipTime,
        1,
        |_| Member {
            pendulum: p,
            y0: [3.2, 0.0, 0.0, 0.0],
        },
        &Options::rk4(0.01, 1.0),
        &mut z,
    );
    assert_eq!(z[0], 0.0);
}

/// Regular (small-angle) motion has an FTLE near zero, a chaotic start a clearly positive one.
#[test]
fn ftle_separates_regular_from_chaotic() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ys = [
        [0.1, 0.1, 0.0, 0.0],
        [2.5, 2.8, 0.0, 0.0],
        [0.05, -0.05, 0.0, 0.0],
    ];
    let mut out = [0.0; 3];
    run(
        &Quantity::Ftle {
            d0: 1e-8,
            renorm_steps: 10,
        },
        3,
        |i| Member {
            pendulum: p,
            y0: ys[i],
        },
        &Options::rk4(0.01, 50.0),
        &mut out,
    );
    assert!(out[0].abs() < 0.2 && out[2].abs() < 0.2, "{out:?}");
    assert!(out[1] > 0.8, "{out:?}");
}

/// FTLE lanes (a twin per lane) of rigs and plain pendulums in one tile, bit
/// for bit Benettin's loop the scalar way: both trajectories stepped by
/// `Rk4`, the twin renormalised back to `d0` every `k` steps.
#[test]
fn ftle_lanes_equal_the_scalar_loop_for_rigs() {
    let (d0, k, dt, t_end) = (1e-8, 7usize, 0.01, 3.0);
    let ms: Vec<Member> = starts(37, 5)
        .into_iter()
        .enumerate()
        .map(|(i, y)| {
            let pendulum = if i % 2 == 0 {
                rig()
            } else {
                Pendulum::rods(1.0, 1.0, 1.0, 1.0, 9.81).unwrap()
            };
            // Momenta of the rig's size (its inertias are ~0.05 kg m²).
            let s = if i % 2 == 0 { 0.05 } else { 1.0 };
            Member {
                pendulum,
                y0: [y[0], y[1], s * y[2], s * y[3]],
            }
        })
        .collect();
    let mut out = vec![0.0; ms.len()];
    let q = Quantity::Ftle {
        d0,
        renorm_steps: k,
    };
    run(&q, ms.len(), |i| ms[i], &Options::rk4(dt, t_end), &mut out);
    for (i, m) in ms.iter().enumerate() {
        let e = 0.5 * d0;
        let mut a = Rk4::new(m.pendulum, 0.0, m.y0, t_end, dt).unwrap();
        let tw = m.y0.map(|v| v + e);
        let mut b = Rk4::new(m.pendulum, 0.0, tw, t_end, dt).unwrap();
        let (mut acc, mut n) = (0.0, 0usize);
        while !a.finished() {
            a.step().unwrap();
            b.step().unwrap();
            n += 1;
            if n % k == 0 || a.finished() {
                let (ya, yb) = (*a.y(), *b.y());
                let mut d2 = 0.0;
                for j in 0..4 {
                    let dj = yb[j] - ya[j];
                    d2 += dj * dj;
                }
                let d = d2.sqrt();
                acc += (d / d0).ln();
                let r = d0 / d;
                let nb: [f64; 4] = std::array::from_fn(|j| ya[j] + (yb[j] - ya[j]) * r);
                b = Rk4::new(m.pendulum, a.t(), nb, t_end, dt).unwrap();
            }
        }
        assert_eq!(out[i].to_bits(), (acc / t_end).to_bits(), "member {i}");
    }
}

/// Any split of the rows gives the same bits as the whole map.
#[test]
fn row_blocks_compose_to_the_whole_map() {
    let p = Pendulum::rods(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let spec = MapSpec {
        x: Axis {
            param: Param::M2,
            from: 0.5,
            to: 2.0,
            n: 19,
        },
        y: Axis {
            param: Param::Theta1,
            from: -3.0,
            to: 3.0,
            n: 23,
        },
        base: p,
        start: [0.0, 1.0, 0.0, 0.0],
        quantity: Quantity::FinalState,
        options: Options::rk4(0.02, 2.0),
    };
    spec.validate().unwrap();
    let mut whole = vec![0.0; spec.len() * 4];
    spec.compute_rows(0..23, &mut whole);
    for n in [1, 2, 5, 23] {
        let mut joined = Vec::new();
        for k in 0..n {
            let rows = shard_rows(23, k, n);
            let mut part = vec![0.0; rows.len() * spec.row_len()];
            spec.compute_rows(rows, &mut part);
            joined.extend(part);
        }
        assert_eq!(
            joined.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            whole.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    // And the m2 axis is a real parameter: the point at (row, col) is the rods model with that m2.
    let m = spec.member(4, 7).unwrap();
    assert_eq!(m.pendulum.links()[1].m, spec.x.value(7));
    let want = rk4_final(&m.pendulum, m.y0, 2.0, 0.02);
    assert_eq!(&whole[4 * (4 * 19 + 7)..4 * (4 * 19 + 8)], &want);
}

#[test]
fn shard_rows_cover_every_row_once() {
    for rows in [1, 7, 256, 1000] {
        for n in 1..=9 {
            let mut next = 0;
            for k in 0..n {
                let r = shard_rows(rows, k, n);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, rows);
        }
    }
}
