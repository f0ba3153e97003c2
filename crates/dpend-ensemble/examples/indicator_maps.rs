//! A MEGNO map beside the FTLE map of the same grid and T, one after the
//! other in one process (RK4 lanes, dt = 0.01, renormalised every 10
//! steps), and the other indicator kinds:
//!
//! ```text
//! cargo build --release -p dpend-ensemble --example indicator_maps
//! RAYON_NUM_THREADS=1 target/release/examples/indicator_maps 512 50 1   # N, T, repeats
//! ```
//!
//! `indicator_maps converge 64` measures how short a run gives the FTLE
//! map's chaotic/regular mask at T = 200 (docs/indicators.md, "Maps").
//! `indicator_maps sticky N LO HI T_REF` does the same on the grid
//! [LO, HI]² (from rest) against a long reference, FTLE(T_REF) > 0.05,
//! with the FTLE of shorter runs also at the threshold that agrees best
//! with the reference (chosen in hindsight: the most FTLE can do).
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
    let f: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// How short a run gives the chaotic/regular mask of the FTLE map at
/// T = 200: the masks MEGNO > 4, SALI < 1e-8 and FTLE > 0.3 at shorter T
/// against FTLE(200) > 0.3, on an N × N grid.
fn converge(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
    let member = |i: usize| {
        let (r, c) = (i / n, i % n);
        let v = |k: usize| -PI + 2.0 * PI * k as f64 / (n - 1).max(1) as f64;
        Member {
            pendulum: p,
            y0: [v(c), v(r), 0.0, 0.0],
        }
    };
    let ftle = Quantity::Ftle {
        d0: 1e-8,
        renorm_steps: 10,
    };
    let map = |q: &Quantity, t: f64| {
        let mut out = vec![0.0; n * n];
        let w = Instant::now();
        run(q, n * n, member, &Options::rk4(0.01, t), &mut out);
        (out, w.elapsed().as_secs_f64())
    };
    let (reference, tr) = map(&ftle, 200.0);
    let count = |m: &[bool]| m.iter().filter(|c| **c).count() as f64 / (n * n) as f64;
    let agree = |m: &[bool], r: &[bool]| {
        m.iter().zip(r).filter(|(a, b)| a == b).count() as f64 / (n * n) as f64
    };
    for thr in [0.1, 0.2, 0.3] {
        let chaotic: Vec<bool> = reference.iter().map(|v| *v > thr).collect();
        println!(
            "{n}x{n}, FTLE(T = 200) > {thr}: {:.1} % chaotic ({tr:.1} s); agreement with it:",
            100.0 * count(&chaotic)
        );
        println!("T      MEGNO>3    MEGNO>4    SALI<1e-8  FTLE(T)>{thr}");
        for t in [5.0, 10.0, 20.0, 30.0, 50.0, 100.0] {
            let ind = |which| Quantity::Indicator {
                which,
                renorm_steps: 10,
            };
            let (m, _) = map(&ind(Indicator::Megno), t);
            let (s, _) = map(&ind(Indicator::Sali), t);
            let (f, _) = map(&ftle, t);
            let m3: Vec<bool> = m.iter().map(|v| *v > 3.0).collect();
            let m4: Vec<bool> = m.iter().map(|v| *v > 4.0).collect();
            let sm: Vec<bool> = s.iter().map(|v| *v < 1e-8).collect();
            let fm: Vec<bool> = f.iter().map(|v| *v > thr).collect();
            println!(
                "{t:<6} {:7.2} %  {:7.2} %  {:7.2} %  {:7.2} %",
                100.0 * agree(&m3, &chaotic),
                100.0 * agree(&m4, &chaotic),
                100.0 * agree(&sm, &chaotic),
                100.0 * agree(&fm, &chaotic)
            );
        }
    }
    Ok(())
}

/// The masks of short runs against a long FTLE reference on [lo, hi]²
/// from rest (a grid across the border of the regular region, where the
/// sticky and weakly chaotic orbits are).
fn sticky(n: usize, lo: f64, hi: f64, t_ref: f64) -> Result<(), Box<dyn std::error::Error>> {
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
    let member = |i: usize| {
        let (r, c) = (i / n, i % n);
        let v = |k: usize| lo + (hi - lo) * k as f64 / (n - 1).max(1) as f64;
        Member {
            pendulum: p,
            y0: [v(c), v(r), 0.0, 0.0],
        }
    };
    let ftle = Quantity::Ftle {
        d0: 1e-8,
        renorm_steps: 10,
    };
    let ind = |which| Quantity::Indicator {
        which,
        renorm_steps: 10,
    };
    let map = |q: &Quantity, t: f64| {
        let mut out = vec![0.0; n * n];
        run(q, n * n, member, &Options::rk4(0.01, t), &mut out);
        out
    };
    let cells = (n * n) as f64;
    let agree =
        |m: &[bool], r: &[bool]| m.iter().zip(r).filter(|(a, b)| a == b).count() as f64 / cells;
    let reference = map(&ftle, t_ref);
    let chaotic: Vec<bool> = reference.iter().map(|v| *v > 0.05).collect();
    let weak = reference.iter().filter(|v| **v > 0.05 && **v < 0.3).count() as f64 / cells;
    let megno_ref = map(&ind(Indicator::Megno), t_ref);
    let m_ref: Vec<bool> = megno_ref.iter().map(|v| *v > 3.0).collect();
    println!(
        "{n}x{n} from rest over [{lo}, {hi}]^2; reference FTLE(T = {t_ref}) > 0.05: {:.1} % chaotic, {:.1} % weakly (0.05 < FTLE < 0.3); MEGNO(T = {t_ref}) > 3 agrees on {:.2} %",
        100.0 * chaotic.iter().filter(|c| **c).count() as f64 / cells,
        100.0 * weak,
        100.0 * agree(&m_ref, &chaotic)
    );
    println!("T      MEGNO>3    SALI<1e-8  FTLE>0.1   FTLE>best (threshold)");
    for t in [5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0] {
        if t >= t_ref {
            break;
        }
        let m = map(&ind(Indicator::Megno), t);
        let s = map(&ind(Indicator::Sali), t);
        let f = map(&ftle, t);
        let m3: Vec<bool> = m.iter().map(|v| *v > 3.0).collect();
        let sm: Vec<bool> = s.iter().map(|v| *v < 1e-8).collect();
        let f1: Vec<bool> = f.iter().map(|v| *v > 0.1).collect();
        let (mut best, mut best_thr) = (0.0, 0.0);
        for k in 1..=200 {
            let thr = 0.005 * k as f64;
            let fm: Vec<bool> = f.iter().map(|v| *v > thr).collect();
            let a = agree(&fm, &chaotic);
            if a > best {
                (best, best_thr) = (a, thr);
            }
        }
        println!(
            "{t:<6} {:7.2} %  {:7.2} %  {:7.2} %  {:7.2} % ({best_thr:.3})",
            100.0 * agree(&m3, &chaotic),
            100.0 * agree(&sm, &chaotic),
            100.0 * agree(&f1, &chaotic),
            100.0 * best
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.get(1).is_some_and(|s| s == "converge") {
        return converge(a.get(2).map_or(Ok(64), |s| s.parse())?);
    }
    if a.get(1).is_some_and(|s| s == "sticky") {
        let num = |i: usize, d: f64| a.get(i).map_or(Ok(d), |s| s.parse::<f64>());
        return sticky(
            a.get(2).map_or(Ok(64), |s| s.parse())?,
            num(3, -2.5)?,
            num(4, 2.5)?,
            num(5, 2000.0)?,
        );
    }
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
        (
            "ftle",
            Quantity::Ftle {
                d0: 1e-8,
                renorm_steps: 10,
            },
        ),
        (
            "megno",
            Quantity::Indicator {
                which: Indicator::Megno,
                renorm_steps: 10,
            },
        ),
    ];
    if extra {
        kinds.push((
            "sali",
            Quantity::Indicator {
                which: Indicator::Sali,
                renorm_steps: 10,
            },
        ));
        kinds.push((
            "gali4",
            Quantity::Indicator {
                which: Indicator::Gali(4),
                renorm_steps: 10,
            },
        ));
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
