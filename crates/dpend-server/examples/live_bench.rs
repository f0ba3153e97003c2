//! The live view's cost: time per frame on the server and bytes per frame
//! sent, for 200 pendulums in "many pendulums" mode, and with the LQR
//! holding them upright (docs/performance.md, "Live view").
//!
//! `cargo run --release -p dpend-server --example live_bench`

use dpend_server::protocol::{ControlMode, ControlSettings, Scenario, ServerMsg};
use dpend_server::sim::Sim;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "control  n    speed  frames  sim_s  mean_ms  p99_ms  max_ms  bytes_per_frame  budget_used_at_60fps"
    );
    let lqr = ControlSettings {
        mode: ControlMode::Lqr,
        ..ControlSettings::default()
    };
    for (control, n, speed) in [
        (ControlSettings::default(), 1, 1.0),
        (ControlSettings::default(), 200, 1.0),
        (ControlSettings::default(), 200, 4.0),
        (ControlSettings::default(), 200, 16.0),
        (ControlSettings::default(), 500, 1.0),
        (lqr, 1, 1.0),
        (lqr, 200, 1.0),
        (lqr, 200, 16.0),
        (lqr, 500, 1.0),
    ] {
        // Chaotic without the controller; 5° from upright with it.
        let (theta1, theta2) = if control.mode == ControlMode::Off {
            (150f64.to_radians(), 170f64.to_radians())
        } else {
            (185f64.to_radians(), 185f64.to_radians())
        };
        let scenario = Scenario {
            n,
            spread: 1e-6,
            theta1,
            theta2,
            speed,
            ..Scenario::default()
        };
        let mut sim = Sim::with_control(scenario, None, control).map_err(|e| e.message)?;
        let frames = 1200; // 20 s of wall-clock time at 60 fps
        let mut times = Vec::with_capacity(frames);
        let mut bytes = 0usize;
        for _ in 0..frames {
            let t0 = Instant::now();
            let f = sim.advance().map_err(|e| e.message)?;
            let text = serde_json::to_string(&ServerMsg::Frame(f))?;
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            bytes += text.len();
        }
        let mean = times.iter().sum::<f64>() / frames as f64;
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        let p99 = sorted[frames * 99 / 100];
        let max = sorted[frames - 1];
        let name = if control.mode == ControlMode::Off {
            "off"
        } else {
            "lqr"
        };
        println!(
            "{name:<8} {n:<4} {speed:<6} {frames:<7} {:<6.1} {mean:<8.3} {p99:<7.3} {max:<7.3} {:<16} {:.1}%",
            sim.t(),
            bytes / frames,
            100.0 * mean / (1000.0 / 60.0)
        );
    }
    Ok(())
}
