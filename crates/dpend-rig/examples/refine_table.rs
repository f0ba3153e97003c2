//! The measurements of docs/identification.md's output-error table: fitted
//! on one DFKI recording, the replay error on the other, for segment
//! lengths and starts given on the command line.
//!
//! `cargo run --release -p dpend-rig --example refine_table -- FIT VALIDATE SEGMENT START [WEIGHT] [offset]`
//! (FIT and VALIDATE: 0 or 1; SEGMENT: seconds or `whole`; START:
//! measured|filtered|free; WEIGHT: the torque weight, rad per N m).

use dpend_rig::identify::{
    base_parameters, fit, fitted_params, prepare, replay_validation, torque_rmse, Known, Preprocess,
};
use dpend_rig::refine::{refine_output_error, shooting, RefineOptions, SegmentStart};
use dpend_rig::{read_params, Log, TorqueSource};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a: usize = args.first().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let b: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let segment = match args.get(2).map(String::as_str) {
        Some("whole") | None => f64::INFINITY,
        Some(s) => s.parse()?,
    };
    let start = match args.get(3).map(String::as_str) {
        Some("measured") => SegmentStart::Measured,
        Some("filtered") => SegmentStart::Filtered,
        _ => SegmentStart::Free,
    };
    let torque_weight: f64 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let offset = args.get(5).map(|s| s == "offset").unwrap_or(false);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let prior = read_params(&root.join("data/dfki/model_parameters.yml"))?;
    let known = Known::of(&prior);
    let pre = Preprocess::default();
    let log = |k: usize| Log::read(&root.join(format!("data/dfki/trajectory_0{k}.csv")));
    let (la, lb) = (log(a)?, log(b)?);
    let (da, db) = (prepare(&la, &known, &pre)?, prepare(&lb, &known, &pre)?);
    let ls = fit(std::slice::from_ref(&da), &[])?;
    let opts = RefineOptions {
        segment,
        start,
        torque_weight,
        offset,
        max_iterations: std::env::var("ITER")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(300),
        tolerance: std::env::var("TOL")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1e-6),
    };
    let sh = shooting(&la, &pre, prior.torque_limits(), &opts)?;
    let t = std::time::Instant::now();
    let r = refine_output_error(
        &[sh],
        std::slice::from_ref(&da),
        &ls.theta,
        &[],
        &prior,
        &opts,
    )?;
    let el = t.elapsed().as_secs_f64();
    let show = |name: &str, theta: &[f64; 9]| -> Result<(), Box<dyn std::error::Error>> {
        let p = fitted_params(theta, &prior)?;
        let rv = replay_validation(&lb, &p, TorqueSource::Measured);
        let ra = replay_validation(&la, &p, TorqueSource::Measured);
        let fmt = |r: Option<dpend_rig::identify::ReplayValidation>| {
            r.map(|r| format!("{:.4}, {:.4}", r.rms[0], r.rms[1]))
                .unwrap_or_else(|| "failed".into())
        };
        println!(
            "{name:10} replay on {b}: {}  (on {a}: {})  torque RMSE on {b}: {:.4}  on {a}: {:.4}",
            fmt(rv),
            fmt(ra),
            torque_rmse(&db, theta).total,
            torque_rmse(&da, theta).total
        );
        Ok(())
    };
    println!(
        "fit {a} → {b}, segment {segment} s, start {}, weight {torque_weight}, offset {offset}: \
         {} segments, {} iterations, converged {}, {el:.2} s; objective rms {:.4},{:.4} → \
         {:.4},{:.4}",
        start.name(),
        r.segments,
        r.iterations,
        r.converged,
        r.rms_start[0],
        r.rms_start[1],
        r.rms[0],
        r.rms[1]
    );
    show("file", &base_parameters(&prior))?;
    show("LS", &ls.theta)?;
    show("refined", &r.theta)?;
    println!("theta {:?}", r.theta.map(|v| (v * 1e5).round() / 1e5));
    println!(
        "se    {:?}",
        r.std_error.map(|v| v.map(|v| (v * 1e6).round() / 1e6))
    );
    if let Some(o) = r.offset {
        println!("offset {o:?} ± {:?}", r.offset_std_error);
        // The validation replay with the offsets applied (not the rig's
        // model: a parameter file cannot hold them).
        let whole = RefineOptions {
            segment: f64::INFINITY,
            start: SegmentStart::Measured,
            ..RefineOptions::default()
        };
        let vb = shooting(&lb, &pre, prior.torque_limits(), &whole)?;
        let m = dpend_rig::refine::JointModel {
            theta: r.theta,
            known,
            offset: o,
        };
        let s = vb.segments[0];
        let mut res = Vec::new();
        m.residuals(&vb, s.first, s.end, s.start, &mut res);
        let n = res.len() as f64 / 2.0;
        let ss = |j: usize| (res.iter().skip(j).step_by(2).map(|e| e * e).sum::<f64>() / n).sqrt();
        println!(
            "with the offsets applied: replay on {b}: {:.4}, {:.4}",
            ss(0),
            ss(1)
        );
    }
    for w in &r.warnings {
        println!("warning: {w}");
    }
    Ok(())
}
