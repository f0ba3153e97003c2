//! The lanes give the same bits on every dispatch target: AVX-512 (where
//! the CPU has it), AVX2+FMA and the build's baseline, for every method and
//! for rigs' coupled lanes; and each member is bit for bit the
//! single-trajectory `Rk4`.
#![allow(clippy::unwrap_used)]

use dpend_ensemble::engine::{run_tile_on, Member, Options, Quantity};
use dpend_ensemble::simd::{arch_for, name_for, Cap};
use dpend_models::{Pendulum, RigParams};
use dpend_ode::{Rk4, Stepper};

fn members(n: usize) -> Vec<Member> {
    let mut st = 0x9e37_79b9_7f4a_7c15_u64;
    let mut u = move || {
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        (st >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n)
        .map(|i| {
            let (pendulum, p) = if i % 3 == 2 {
                (RigParams::dfki_c0().pendulum().unwrap(), 0.05)
            } else {
                (
                    Pendulum::rods(1.0 + 0.01 * i as f64, 1.3, 0.8, 1.1, 9.81).unwrap(),
                    2.0,
                )
            };
            Member {
                pendulum,
                y0: [6.0 * u(), 6.0 * u(), p * u(), p * u()],
            }
        })
        .collect()
}

fn on(cap: Cap, q: &Quantity, ms: &[Member], opts: &Options) -> Vec<u64> {
    let mut out = vec![0.0; ms.len() * q.width()];
    // Tiles as the engine cuts them (a tile per call here: 100 < TILE).
    run_tile_on(arch_for(cap), q, ms, opts, &mut out);
    out.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn every_dispatch_target_gives_the_same_bits() {
    let ms = members(100);
    eprintln!(
        "targets here: auto {}, avx2 {}, baseline {}",
        name_for(Cap::Auto),
        name_for(Cap::Avx2),
        name_for(Cap::Baseline)
    );
    for opts in [
        Options::rk4(0.01, 3.0),
        Options::gl4(0.02, 2.0),
        Options::dopri5(1e-8, 1e-8, 2.0),
    ] {
        for q in [
            Quantity::FinalState,
            Quantity::FlipTime,
            Quantity::Ftle {
                d0: 1e-8,
                renorm_steps: 10,
            },
        ] {
            let auto = on(Cap::Auto, &q, &ms, &opts);
            assert_eq!(auto, on(Cap::Avx2, &q, &ms, &opts), "{q:?} {opts:?}");
            assert_eq!(auto, on(Cap::Baseline, &q, &ms, &opts), "{q:?} {opts:?}");
        }
    }
    // And each is the single solver (so no target is merely consistently
    // wrong).
    let (opts, q) = (Options::rk4(0.01, 3.0), Quantity::FinalState);
    let base = on(Cap::Baseline, &q, &ms, &opts);
    for (i, m) in ms.iter().enumerate() {
        let mut s = Rk4::new(m.pendulum, 0.0, m.y0, 3.0, 0.01).unwrap();
        while !s.finished() {
            s.step().unwrap();
        }
        for j in 0..4 {
            assert_eq!(base[4 * i + j], s.y()[j].to_bits(), "member {i} comp {j}");
        }
    }
}
