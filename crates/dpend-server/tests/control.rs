//! The controller switch of the live view: a pendulum released 5° from
//! upright is caught and held by the LQR and falls without it; the
//! `control` message's checks; the messages' round trip.

use dpend::models::RigParams;
use dpend_server::protocol::{
    decode, ClientMsg, ControlInput, ControlMode, ControlParams, ControlSettings, ErrorCode,
    Incoming, Model, Rejection, Scenario, SetParams,
};
use dpend_server::sim::{Sim, CONTROL_RATE};
use std::f64::consts::PI;

const DEG: f64 = PI / 180.0;

/// `(t, upright, |τ|max)` of pendulum 0 at every frame of a run of `secs` s.
fn run(sim: &mut Sim, secs: f64) -> Vec<(f64, f64, f64)> {
    let frames = (secs * sim.scenario().fps).round() as usize;
    (0..frames)
        .map_while(|_| {
            let f = sim.advance().ok()?;
            Some((
                f.t,
                f.upright,
                f.torque[0].abs().max(f.torque[1].abs()),
            ))
        })
        .collect()
}

fn released(model: Model, d1: f64, d2: f64) -> Scenario {
    Scenario {
        model,
        theta1: PI + d1 * DEG,
        theta2: PI + d2 * DEG,
        ..Scenario::default()
    }
}

fn lqr(input: ControlInput, limit: Option<f64>) -> ControlSettings {
    ControlSettings {
        mode: ControlMode::Lqr,
        input,
        limit,
    }
}

#[test]
fn probe() {
    for (name, s, rig, c) in [
        ("both", released(Model::PointMass, 5.0, 5.0), None, lqr(ControlInput::Both, None)),
        ("both 5,0", released(Model::PointMass, 5.0, 0.0), None, lqr(ControlInput::Both, None)),
        ("elbow pm 5,5", released(Model::PointMass, 5.0, 5.0), None, lqr(ControlInput::Elbow, None)),
        ("elbow pm 5,0", released(Model::PointMass, 5.0, 0.0), None, lqr(ControlInput::Elbow, None)),
        ("elbow rig 5,5 6Nm", released(Model::Rig, 5.0, 5.0), Some(RigParams::dfki_c0().pendulum().expect("rig")), lqr(ControlInput::Elbow, Some(6.0))),
        ("elbow rig 5,0 6Nm", released(Model::Rig, 5.0, 0.0), Some(RigParams::dfki_c0().pendulum().expect("rig")), lqr(ControlInput::Elbow, Some(6.0))),
        ("elbow rig 0,5 6Nm", released(Model::Rig, 0.0, 5.0), Some(RigParams::dfki_c0().pendulum().expect("rig")), lqr(ControlInput::Elbow, Some(6.0))),
        ("shoulder rig 5,0 6Nm", released(Model::Rig, 5.0, 0.0), Some(RigParams::dfki_c0().pendulum().expect("rig")), lqr(ControlInput::Shoulder, Some(6.0))),
        ("off", released(Model::PointMass, 5.0, 5.0), None, ControlSettings::default()),
    ] {
        let mut sim = Sim::with_control(s, rig, c).expect("sim");
        let t0 = std::time::Instant::now();
        let r = run(&mut sim, 10.0);
        let el = t0.elapsed();
        let maxu = r.iter().map(|x| x.1).fold(0.0, f64::max);
        let last = r.iter().rev().take(120).map(|x| x.1).fold(0.0, f64::max);
        let tmax = r.iter().map(|x| x.2).fold(0.0, f64::max);
        println!("{name}: {} frames t {:.3}", r.len(), sim.t());
        println!("{name}: max upright {maxu:.4} last2s {last:.2e} max torque {tmax:.3} {el:?} {:?}", sim.control_state());
    }
}
