//! A MEGNO map beside the FTLE map of the same grid and T, one after the
//! other in one process (RK4 lanes, dt = 0.01, renormalised every 10
//! steps), and the other indicator kinds:
//!
//! ```text
//! cargo build --release -p dpend-ensemble --example indicator_maps
//! RAYON_NUM_THREADS=1 target/release/examples/indicator_maps 512 50 1   # N, T, repeats
//! ```
//!
//! Prints the CPU time of each map (the process's user + system time is
//! what one thread spends; wall time is printed too) and MEGNO / FTLE.

use dpend_ensemble::{run, Indicator, Member, Options, Quantity};
use dpend_models::Pendulum;
use std::f64::consts::PI;
use std::time::Instant;

fn cpu_seconds() -> f64 {
    // /proc/self/stat: utime and stime in clock ticks (100 Hz on Linux).
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (tick(11) + tick(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map_or(Ok(512), |s| s.parse())?;
    let t_end: f64 = a.get(2).map_or(Ok(50.0), |s| s.parse())?;
    let reps: usize = a.get(3).map_or(Ok(1), |s| s.parse())?;
    let extra = a.get(4).is_some_and(|s| s == "all");
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
    let member = |i: usize| {
        let (r, c) = (i / n, i % n);
        let v = |k: usize| -PI + 2.0 * PI * k as f64 / (n - 1).max(1) as f64;
        Member {
            pendulum: p,
            y0: [v(c), v(r), 0.0, 0.0],
        }
    };
    let opts = Options::rk4(0.01, t_end);
    let mut kinds = vec![
        ("ftle", Quantity::Ftle { d0: 1e-8, renorm_steps: 10 }),
        ("megno", Quantity::Indicator { which: Indicator::Megno, renorm_steps: 10 }),
    ];
    if extra {
        kinds.push(("sali", Quantity::Indicator { which: Indicator::Sali, renorm_steps: 10 }));
        kinds.push(("gali4", Quantity::Indicator { which: Indicator::Gali(4), renorm_steps: 10 }));
    }
    println!(
        "{n}x{n} starts from rest, T = {t_end}, dt = 0.01, {} threads",
        rayon::current_num_threads()
    );
    let mut best = vec![f64::INFINITY; kinds.len()];
    for _ in 0..reps {
        for (k, (name, q)) in kinds.iter().enumerate() {
            let mut out = vec![0.0; n * n];
            let (c0, w0) = (cpu_seconds(), Instant::now());
            run(q, n * n, member, &opts, &mut out);
            let (cpu, wall) = (cpu_seconds() - c0, w0.elapsed().as_secs_f64());
            best[k] = best[k].min(cpu);
            let sum: f64 = out.iter().filter(|v| v.is_finite()).sum();
            println!("{name:6} cpu {cpu:8.2} s  wall {wall:8.2} s  checksum {sum:.12e}");
        }
    }
    for (k, (name, _)) in kinds.iter().enumerate().skip(1) {
        println!("{name} / ftle (best cpu): {:.3}", best[k] / best[0]);
    }
    Ok(())
}
