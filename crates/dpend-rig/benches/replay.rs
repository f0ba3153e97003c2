//! Criterion benchmarks of `dpend_rig::replay` on the real recording
//! `data/dfki/trajectory_00.csv` (10 s, 4993 rows) with its parameters:
//!
//! - `replay/rk4_zoh`: the default (measured torques held over each
//!   interval, one RK4 step per log interval), the target of
//!   < 10 ms;
//! - `replay/rk4_linear`: the same with the torque interpolated linearly;
//! - `replay/dopri5_1e-8`: adaptive Dormand–Prince at rtol = atol = 1e-8,
//!   stopping at every log time.
//!
//! The log is read once, outside the timing; each iteration is a whole
//! replay (integration, the result's columns and the error windows).
//!
//! Run: `cargo bench -p dpend-rig --bench replay`.
// criterion_group! defines an undocumented pub fn.
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use dpend_rig::{read_params, replay, Hold, Log, Method, ReplayOptions};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/dfki");
    let params = read_params(&root.join("model_parameters.yml")).expect("parameters");
    let log = Log::read(&root.join("trajectory_00.csv")).expect("log");
    let mut g = c.benchmark_group("replay");
    g.sample_size(50);
    for (name, opts) in [
        ("rk4_zoh", ReplayOptions::default()),
        (
            "rk4_linear",
            ReplayOptions {
                hold: Hold::Linear,
                ..ReplayOptions::default()
            },
        ),
        (
            "dopri5_1e-8",
            ReplayOptions {
                method: Method::Dopri5 {
                    rtol: 1e-8,
                    atol: 1e-8,
                },
                ..ReplayOptions::default()
            },
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| replay(black_box(&params), black_box(&log), &opts).expect("replay"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
