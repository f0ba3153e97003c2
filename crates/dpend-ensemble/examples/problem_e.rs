//! Problem E (the peers' benchmark): 65,536 point-mass pendulums
//! (m = l = 1, g = 9.81) on a 256×256 grid of θ1, θ2 over [−π, π]² (both
//! ends included, θ1 = x[i], θ2 = x[j], index i·256 + j, as the peers'
//! `py/model.py`), from rest, RK4 with dt = 0.01 for 1000 steps.
//!
//! ```sh
//! cargo run --release -p dpend-ensemble --example problem_e -- [lanes|scalar|all] [THREADS] [REPEATS] [N_SIDE]
//! cargo run --release -p dpend-ensemble --example problem_e -- [gl4-lanes|gl4-scalar|gl4] [THREADS] [REPEATS] [N_SIDE]
//! cargo run --release -p dpend-ensemble --example problem_e -- [dopri5-lanes|dopri5-scalar|dopri5] [THREADS] [REPEATS] [N_SIDE]
//! ```
//!
//! `gl4*`: the same grid with GL4 (`dpend_ode::Gauss`, order four) at
//! dt = 0.01 for 1000 steps; `dopri5*`: `Dopri5` with rtol = atol = 1e-9 to
//! T = 10, pendulum-steps counted as accepted steps (the `Work` quantity /
//! `Stats::n_accept`). These default to a 64×64 grid (N_SIDE).
//!
//! Prints one JSON line per run: wall and process-CPU seconds and
//! pendulum-steps per second by wall time and by CPU time per thread
//! (the peers' CPU-time basis), plus a checksum of the final states.
//! `scalar` is our own one-trajectory-at-a-time loop (`dpend_ode::Rk4`
//! stepping `Pendulum`), `lanes` the ensemble engine.

use dpend_ensemble::{run, Member, Options, Quantity};
use dpend_models::Pendulum;
use dpend_ode::{Dopri5, Dopri5Options, Gauss, GaussOrder, Rk4, Stepper};
use rayon::prelude::*;
use std::time::Instant;

/// Process CPU time (user + system), s, from /proc/self/stat (clock ticks of 1/100 s).
fn cpu_time() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    let after = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Fields 14 and 15 of stat (utime, stime) are 12 and 13 after the name.
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("all", String::as_str).to_string();
    let threads: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(1);
    let repeats: usize = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(3);
    let adaptive_or_implicit = what.starts_with("gl4") || what.starts_with("dopri5");
    let side: usize = args
        .get(4)
        .and_then(|v| v.parse().ok())
        .unwrap_or(if adaptive_or_implicit { 64 } else { 256 });
    let n = side * side;
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).expect("model");
    let x = |i: usize| {
        -std::f64::consts::PI + 2.0 * std::f64::consts::PI * i as f64 / (side - 1) as f64
    };
    let start = |k: usize| [x(k / side), x(k % side), 0.0, 0.0];
    let opts = Options::rk4(0.01, 10.0);
    let (rtol, atol) = (1e-9, 1e-9);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let kinds: Vec<&str> = match what.as_str() {
        "all" => vec!["lanes", "scalar"],
        "gl4" => vec!["gl4-lanes", "gl4-scalar"],
        "dopri5" => vec!["dopri5-lanes", "dopri5-scalar"],
        w => vec![w],
    };
    for kind in kinds {
        for rep in 0..repeats {
            let mut out = vec![0.0; 4 * n];
            let mut work = vec![0.0; 3 * n];
            let member = |k: usize| Member {
                pendulum: p,
                y0: start(k),
            };
            let (c0, t0) = (cpu_time(), Instant::now());
            pool.install(|| match kind {
                "gl4-lanes" => run(
                    &Quantity::FinalState,
                    n,
                    member,
                    &Options::gl4(0.01, 10.0),
                    &mut out,
                ),
                "gl4-scalar" => out.par_chunks_mut(4 * 256).enumerate().for_each(|(ti, o)| {
                    for (i, y) in o.chunks_mut(4).enumerate() {
                        let mut s =
                            Gauss::new(p, 0.0, start(ti * 256 + i), 10.0, 0.01, GaussOrder::Four)
                                .expect("start");
                        while !s.finished() {
                            s.step().expect("step");
                        }
                        y.copy_from_slice(s.y());
                    }
                }),
                "dopri5-lanes" => run(
                    &Quantity::Work,
                    n,
                    member,
                    &Options::dopri5(rtol, atol, 10.0),
                    &mut work,
                ),
                "dopri5-scalar" => work
                    .par_chunks_mut(3 * 256)
                    .enumerate()
                    .for_each(|(ti, o)| {
                        for (i, w) in o.chunks_mut(3).enumerate() {
                            let opts = Dopri5Options::with_tol(rtol, atol).expect("tol");
                            let mut s = Dopri5::new(p, 0.0, start(ti * 256 + i), 10.0, opts)
                                .expect("start");
                            while !s.finished() {
                                s.step().expect("step");
                            }
                            let st = s.stats();
                            w.copy_from_slice(&[
                                st.n_accept as f64,
                                st.n_reject as f64,
                                st.n_eval as f64,
                            ]);
                        }
                    }),
                "lanes" => run(
                    &Quantity::FinalState,
                    n,
                    |k| Member {
                        pendulum: p,
                        y0: start(k),
                    },
                    &opts,
                    &mut out,
                ),
                _ => out.par_chunks_mut(4 * 256).enumerate().for_each(|(ti, o)| {
                    for (i, y) in o.chunks_mut(4).enumerate() {
                        let mut s =
                            Rk4::new(p, 0.0, start(ti * 256 + i), 10.0, 0.01).expect("start");
                        while !s.finished() {
                            s.step().expect("step");
                        }
                        y.copy_from_slice(s.y());
                    }
                }),
            });
            let wall = t0.elapsed().as_secs_f64();
            let cpu = cpu_time() - c0;
            let steps = if kind.starts_with("dopri5") {
                work.chunks(3).map(|w| w[0]).sum::<f64>()
            } else {
                n as f64 * 1000.0
            };
            let sum: f64 = if kind.starts_with("dopri5") {
                work.iter().sum()
            } else {
                out.iter().filter(|v| v.is_finite()).sum()
            };
            println!(
                "{{\"impl\":\"dpend {kind}\",\"threads\":{threads},\"n\":{n},\"rep\":{rep},\"wall_s\":{wall:.4},\"cpu_s\":{cpu:.3},\"msteps_wall\":{:.2},\"msteps_cpu_per_thread\":{:.2},\"checksum\":{sum:.12e}}}",
                steps / wall / 1e6,
                steps / (cpu / threads as f64) / 1e6
            );
        }
    }
}
