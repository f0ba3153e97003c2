//! GL4 and Dopri5 lanes against the single-trajectory solvers of dpend-ode.
#![allow(clippy::unwrap_used)]

use dpend_ensemble::engine::{run, run_tile, Member, Options, Quantity};
use dpend_ensemble::lanes::LANES;
use dpend_models::{Pendulum, RigParams};
use dpend_ode::{Dopri5, Dopri5Options, Gauss, GaussOrder, Rk4, Stepper};
use std::f64::consts::PI;

fn rng(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// Random starts, chaotic ones among them, with per-member parameters: every
/// fourth member the lab rig of `data/dfki` (motor rotors, so its tiles take
/// the coupled lanes), with momenta of its size.
fn members(n: usize, seed: u64, spread: f64) -> Vec<Member> {
    let mut st = seed;
    (0..n)
        .map(|i| {
            let (pendulum, p_scale) = match i % 4 {
                0 => (
                    Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap(),
                    1.0,
                ),
                1 => (Pendulum::rods(2.0, 1.0, 1.0, 1.5, 9.81).unwrap(), 1.0),
                2 => (RigParams::dfki_c0().pendulum().unwrap(), 0.05),
                _ => (
                    Pendulum::point_masses(1.0 + i as f64 * 0.01, 0.5, 0.7, 1.2, 3.7).unwrap(),
                    1.0,
                ),
            };
            let y0 = [
                (rng(&mut st) - 0.5) * 2.0 * spread,
                (rng(&mut st) - 0.5) * 2.0 * spread,
                (rng(&mut st) - 0.5) * 4.0 * spread / PI * p_scale,
                (rng(&mut st) - 0.5) * 4.0 * spread / PI * p_scale,
            ];
            Member { pendulum, y0 }
        })
        .collect()
}

fn gauss_run(m: &Member, t_end: f64, dt: f64) -> ([f64; 4], u64) {
    let mut s = Gauss::new(m.pendulum, 0.0, m.y0, t_end, dt, GaussOrder::Four).unwrap();
    while !s.finished() {
        s.step().unwrap();
    }
    (*s.y(), s.stats().n_eval)
}

fn dopri_run(m: &Member, t_end: f64, rtol: f64, atol: f64) -> Dopri5<Pendulum, 4> {
    let opts = Dopri5Options::with_tol(rtol, atol).unwrap();
    let mut s = Dopri5::new(m.pendulum, 0.0, m.y0, t_end, opts).unwrap();
    while !s.finished() {
        s.step().unwrap();
    }
    s
}

fn run_all(q: Quantity, ms: &[Member], opts: &Options) -> Vec<f64> {
    let mut out = vec![0.0; ms.len() * q.width()];
    run(&q, ms.len(), |i| ms[i], opts, &mut out);
    out
}

/// Every GL4 lane's final state is bit for bit `Gauss` (GL4) on `Pendulum`,
/// with the same number of fixed-point iterations (each lane stops on its own
/// test), for chaotic starts too and a step that does not divide the span.
#[test]
fn gl4_lanes_equal_gauss_bit_for_bit() {
    // 203 starts: tiles of 16 and 10 chunks (stepped two by two); 35: one
    // tile of 5 chunks (the last one stepped alone).
    for (n, dt, t_end) in [(203, 0.013, 3.0), (203, 0.01, 2.0), (35, 0.01, 2.0)] {
        let ms = members(n, 11, PI);
        let opts = Options::gl4(dt, t_end);
        let y = run_all(Quantity::FinalState, &ms, &opts);
        let w = run_all(Quantity::Work, &ms, &opts);
        let e = run_all(Quantity::EnergyError, &ms, &opts);
        for (i, m) in ms.iter().enumerate() {
            let (want, evals) = gauss_run(m, t_end, dt);
            for j in 0..4 {
                assert_eq!(
                    y[4 * i + j].to_bits(),
                    want[j].to_bits(),
                    "lane {i} comp {j}"
                );
            }
            assert_eq!(w[3 * i + 2], evals as f64, "evaluations of lane {i}");
            let h0 = m.pendulum.energy(&m.y0).total;
            let h = m.pendulum.energy(&want).total;
            assert_eq!(e[i], (h - h0).abs() / m.pendulum.energy_scale(h0));
        }
        // The lanes do differ in their iteration counts.
        let iters: Vec<f64> = (0..ms.len()).map(|i| w[3 * i + 2]).collect();
        assert!(iters.iter().any(|&v| v != iters[0]));
    }
}

/// Every Dopri5 lane's state at t_end is bit for bit `Dopri5` on `Pendulum`
/// (its own step sizes, accepted and rejected attempts, the last step landing
/// on t_end), for regular and chaotic starts, two tolerances.
#[test]
fn dopri5_lanes_equal_dopri5_bit_for_bit() {
    let ms = members(157, 23, PI);
    for (rtol, atol, t_end) in [(1e-9, 1e-9, 3.0), (1e-5, 1e-7, 4.3)] {
        let opts = Options::dopri5(rtol, atol, t_end);
        let y = run_all(Quantity::FinalState, &ms, &opts);
        let w = run_all(Quantity::Work, &ms, &opts);
        let mut rejected = 0.0;
        for (i, m) in ms.iter().enumerate() {
            let s = dopri_run(m, t_end, rtol, atol);
            for j in 0..4 {
                assert_eq!(
                    y[4 * i + j].to_bits(),
                    s.y()[j].to_bits(),
                    "lane {i} comp {j}"
                );
            }
            let st = s.stats();
            assert_eq!(
                [w[3 * i], w[3 * i + 1], w[3 * i + 2]],
                [st.n_accept as f64, st.n_reject as f64, st.n_eval as f64],
                "work of lane {i}"
            );
            rejected += w[3 * i + 1];
        }
        assert!(rejected > 0.0, "some attempts are rejected");
    }
}

/// A chunk mixing quiet and violent starts: each lane takes its own steps,
/// the quiet ones far fewer, and each is still exactly its `Dopri5` run.
#[test]
fn dopri5_lanes_step_and_reject_independently() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ms: Vec<Member> = (0..LANES)
        .map(|l| Member {
            pendulum: p,
            y0: if l % 2 == 0 {
                [0.01, 0.0, 0.0, 0.0]
            } else {
                [2.5, -3.0, 4.0, -6.0]
            },
        })
        .collect();
    let opts = Options::dopri5(1e-10, 1e-10, 10.0);
    let mut w = vec![0.0; 3 * LANES];
    run_tile(&Quantity::Work, &ms, &opts, &mut w);
    for (l, m) in ms.iter().enumerate() {
        let st = dopri_run(m, 10.0, 1e-10, 1e-10).stats();
        assert_eq!(w[3 * l], st.n_accept as f64);
        assert_eq!(w[3 * l + 1], st.n_reject as f64);
    }
    let (quiet, violent) = (w[0], w[3]);
    assert!(
        violent > 4.0 * quiet,
        "quiet {quiet} vs violent {violent} steps"
    );
    assert!(w[4] > w[1], "rejections: {w:?}");
}

/// Energy over 10^5 steps at h = 0.01 on a regular orbit: GL4's error stays
/// bounded (no drift) while RK4's grows with time.
#[test]
fn gl4_energy_is_bounded_where_rk4_drifts() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ms: Vec<Member> = (0..LANES)
        .map(|l| Member {
            pendulum: p,
            y0: [0.5 + 0.05 * l as f64, 0.3, 0.0, 0.0],
        })
        .collect();
    let err = |opts: Options| {
        let e = run_all(Quantity::EnergyError, &ms, &opts);
        e.iter().fold(0.0f64, |a, &b| a.max(b))
    };
    let (g1, g2) = (
        err(Options::gl4(0.01, 100.0)),
        err(Options::gl4(0.01, 1000.0)),
    );
    let (r1, r2) = (
        err(Options::rk4(0.01, 100.0)),
        err(Options::rk4(0.01, 1000.0)),
    );
    assert!(
        g2 < 1e-7 && g2 < 3.0 * g1.max(1e-12),
        "GL4 {g1:e} -> {g2:e}"
    );
    assert!(r2 > 5.0 * r1, "RK4 {r1:e} -> {r2:e}");
    assert!(r2 > 100.0 * g2, "RK4 {r2:e} vs GL4 {g2:e}");
}

/// The flip time the scalar way with `Dopri5`: after each step, bisection on
/// its dense output where |θ| first exceeds π.
fn dopri_flip(m: &Member, t_end: f64, rtol: f64, atol: f64) -> f64 {
    let y0 = m.y0;
    if y0[0].abs() > PI || y0[1].abs() > PI {
        return 0.0;
    }
    let opts = Dopri5Options::with_tol(rtol, atol).unwrap();
    let mut s = Dopri5::new(m.pendulum, 0.0, y0, t_end, opts).unwrap();
    while !s.finished() {
        s.step().unwrap();
        let y = *s.y();
        let mut best = f64::INFINITY;
        for j in 0..2 {
            if y[j].abs() > PI {
                let (mut a, mut b) = (s.t_prev(), s.t());
                for _ in 0..200 {
                    let c = 0.5 * (a + b);
                    if c <= a || c >= b {
                        break;
                    }
                    if s.dense(c)[j].abs() > PI {
                        b = c;
                    } else {
                        a = c;
                    }
                }
                best = best.min(b);
            }
        }
        if best.is_finite() {
            return best;
        }
    }
    t_end
}

#[test]
fn dopri5_flip_times_equal_the_scalar_loop() {
    let ms = members(131, 5, PI);
    let (rtol, atol, t_end) = (1e-8, 1e-8, 6.0);
    let out = run_all(Quantity::FlipTime, &ms, &Options::dopri5(rtol, atol, t_end));
    let mut flipped = 0;
    for (i, m) in ms.iter().enumerate() {
        let want = dopri_flip(m, t_end, rtol, atol);
        assert!(
            (out[i] - want).abs() <= 1e-12 * t_end,
            "lane {i}: {} vs {want}",
            out[i]
        );
        flipped += usize::from(out[i] < t_end);
    }
    assert!(flipped > 10 && flipped < ms.len(), "{flipped} flipped");
}

/// GL4 flip times: the RK4 path's rule (linear interpolation within the
/// step) on `Gauss`'s steps.
#[test]
fn gl4_flip_times_equal_the_scalar_loop() {
    let ms = members(97, 3, PI);
    let (dt, t_end) = (0.01, 5.0);
    let out = run_all(Quantity::FlipTime, &ms, &Options::gl4(dt, t_end));
    for (i, m) in ms.iter().enumerate() {
        let mut want = t_end;
        let mut s = Gauss::new(m.pendulum, 0.0, m.y0, t_end, dt, GaussOrder::Four).unwrap();
        if m.y0[0].abs() > PI || m.y0[1].abs() > PI {
            want = 0.0;
        } else {
            while !s.finished() {
                let (t, old) = (s.t(), [s.y()[0], s.y()[1]]);
                s.step().unwrap();
                let y = s.y();
                if y[0].abs() > PI || y[1].abs() > PI {
                    let hs = if s.finished() { t_end - t } else { dt };
                    want = dpend_ensemble::engine::crossing(t, hs, old, [y[0], y[1]]);
                    break;
                }
            }
        }
        assert_eq!(out[i].to_bits(), want.to_bits(), "lane {i}");
    }
}

/// FTLE with every method: small on regular orbits, large on a chaotic one,
/// and close to each other.
#[test]
fn ftle_with_every_method() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ms = [
        Member {
            pendulum: p,
            y0: [0.1, 0.1, 0.0, 0.0],
        },
        Member {
            pendulum: p,
            y0: [3.0, 3.0, 0.0, 0.0],
        },
        Member {
            pendulum: p,
            y0: [0.3, -0.2, 0.0, 0.0],
        },
    ];
    let q = Quantity::Ftle {
        d0: 1e-8,
        renorm_steps: 10,
    };
    let rk = run_all(q, &ms, &Options::rk4(0.01, 30.0));
    for opts in [
        Options::gl4(0.01, 30.0),
        Options::dopri5(1e-10, 1e-10, 30.0),
    ] {
        let out = run_all(q, &ms, &opts);
        assert!(
            out[0].abs() < 0.3 && out[2].abs() < 0.3,
            "{opts:?}: {out:?}"
        );
        assert!(out[1] > 0.8, "{opts:?}: {out:?}");
        assert!(
            (out[1] - rk[1]).abs() < 0.5 * rk[1],
            "{opts:?}: {out:?} vs {rk:?}"
        );
    }
}

/// A pendulum's values do not depend on its tile-mates (Dopri5 lanes are
/// refilled in an order that depends on them): any subset gives the same bits.
#[test]
fn values_do_not_depend_on_the_tile() {
    let ms = members(67, 41, PI);
    for opts in [Options::dopri5(1e-7, 1e-9, 2.0), Options::gl4(0.02, 2.0)] {
        for q in [
            Quantity::FlipTime,
            Quantity::FinalState,
            Quantity::Ftle {
                d0: 1e-8,
                renorm_steps: 5,
            },
        ] {
            let w = q.width();
            let all = run_all(q, &ms, &opts);
            for (a, b) in [(0, 13), (13, 50), (50, 51), (51, 67)] {
                let mut part = vec![0.0; (b - a) * w];
                run_tile(&q, &ms[a..b], &opts, &mut part);
                for k in 0..part.len() {
                    assert_eq!(
                        part[k].to_bits(),
                        all[a * w + k].to_bits(),
                        "{q:?} {opts:?} at {}",
                        a * w + k
                    );
                }
            }
        }
    }
}

/// Angles beyond the lane sin/cos's range take the scalar path, bit for bit.
#[test]
fn huge_angles_fall_back_with_gl4_and_dopri5() {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ms: Vec<Member> = [
        [5e5, 0.3, 1.0, 0.0],
        [9e5, -2e6, 0.0, 1.0],
        [0.1, 0.2, 0.0, 0.0],
    ]
    .iter()
    .map(|&y0| Member { pendulum: p, y0 })
    .collect();
    let y = run_all(Quantity::FinalState, &ms, &Options::gl4(0.01, 1.0));
    for (i, m) in ms.iter().enumerate() {
        let (want, _) = gauss_run(m, 1.0, 0.01);
        for j in 0..4 {
            assert_eq!(y[4 * i + j].to_bits(), want[j].to_bits());
        }
    }
    let y = run_all(Quantity::FinalState, &ms, &Options::dopri5(1e-8, 1e-8, 1.0));
    for (i, m) in ms.iter().enumerate() {
        let s = dopri_run(m, 1.0, 1e-8, 1e-8);
        for j in 0..4 {
            assert_eq!(y[4 * i + j].to_bits(), s.y()[j].to_bits());
        }
    }
}

/// RK4's work is what `Rk4` counts.
#[test]
fn rk4_work_counts() {
    let ms = members(9, 1, 1.0);
    let w = run_all(Quantity::Work, &ms, &Options::rk4(0.013, 1.0));
    let mut s = Rk4::new(ms[0].pendulum, 0.0, ms[0].y0, 1.0, 0.013).unwrap();
    while !s.finished() {
        s.step().unwrap();
    }
    let st = s.stats();
    assert_eq!(w[..3], [st.n_accept as f64, 0.0, st.n_eval as f64]);
}
