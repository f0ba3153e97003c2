//! The controller switch of the live view (`docs/protocol.md`, "The
//! controller"): a pendulum released 5° from upright is caught and held by
//! the LQR and falls without it; the controller is redesigned when the
//! model changes, and switched off, saying why, where it cannot be; the
//! `control` message's checks and its round trip.

use dpend::models::RigParams;
use dpend_server::protocol::{
    decode, ClientMsg, ControlInput, ControlMode, ControlParams, ControlSettings, ControlState,
    ErrorCode, Incoming, Model, Rejection, Scenario, SetParams,
};
use dpend_server::sim::{Sim, CONTROL_RATE};
use std::f64::consts::PI;

const DEG: f64 = PI / 180.0;

/// One frame's `(t, upright, τ)` of pendulum 0.
type Row = (f64, f64, [f64; 2]);

/// Every frame of `secs` s of `sim`.
fn run(sim: &mut Sim, secs: f64) -> Vec<Row> {
    let frames = (secs * sim.scenario().fps).round() as usize;
    (0..frames)
        .map(|_| {
            let f = sim.advance().expect("steps");
            (f.t, f.upright, f.torque)
        })
        .collect()
}

/// At rest with link 1 `d1`° and link 2 `d2`° from upright.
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

/// The public benchmark's platform (`examples/acrobot.toml`: design C.0 to
/// seven digits, no rotors, no friction), as `dpend serve --params` gives it.
fn platform() -> Option<dpend::models::Pendulum> {
    Some(
        RigParams::platform()
            .pendulum()
            .expect("the platform's rig"),
    )
}

/// The real rig of `data/dfki/model_parameters.yml` (design C.0 with its
/// motors' rotors).
fn dfki_rig() -> Option<dpend::models::Pendulum> {
    Some(RigParams::dfki_c0().pendulum().expect("the rig"))
}

/// Caught: never farther than `reach` from upright, within 1e-6 rad of it
/// over the last 3 s (held there, not passing through).
fn assert_caught(rows: &[Row], reach: f64, what: &str) {
    let far = rows.iter().map(|r| r.1).fold(0.0, f64::max);
    let end = rows.iter().rev().take(180).map(|r| r.1).fold(0.0, f64::max);
    assert!(far < reach, "{what}: {far} rad from upright at worst");
    assert!(
        end < 1e-6,
        "{what}: still {end} rad from upright at the end"
    );
}

#[test]
fn released_5_degrees_from_upright_the_lqr_catches_it_and_without_it_it_falls() {
    for (d1, d2) in [(5.0, 5.0), (5.0, 0.0), (0.0, -5.0)] {
        let s = released(Model::PointMass, d1, d2);
        let mut sim = Sim::with_control(s, None, lqr(ControlInput::Both, None)).expect("sim");
        let rows = run(&mut sim, 10.0);
        assert_caught(&rows, 0.1, &format!("both, ({d1}, {d2})°"));
        assert!(rows[0].2 != [0.0, 0.0], "no torque at first");
        // It falls without the controller: over 2.5 rad away within 10 s.
        let mut off = Sim::with_control(s, None, ControlSettings::default()).expect("sim");
        let rows = run(&mut off, 10.0);
        let far = rows.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(far > 2.5, "off, ({d1}, {d2})°: only {far} rad from upright");
        assert!(rows.iter().all(|r| r.2 == [0.0, 0.0]));
    }
}

#[test]
fn the_platforms_acrobot_and_pendubot_are_caught_under_6_n_m() {
    // The benchmark's platform, and the real rig with its rotors.
    for (rig, name) in [(platform(), "platform"), (dfki_rig(), "dfki rig")] {
        for (input, d1, d2) in [
            (ControlInput::Elbow, 5.0, 5.0),
            (ControlInput::Elbow, 5.0, 0.0),
            (ControlInput::Elbow, 0.0, 5.0),
            (ControlInput::Shoulder, 5.0, 0.0),
            (ControlInput::Both, -5.0, 5.0),
        ] {
            let s = released(Model::Rig, d1, d2);
            let mut sim = Sim::with_control(s, rig, lqr(input, Some(6.0))).expect("sim");
            let rows = run(&mut sim, 10.0);
            // The acrobot swings far (1.2 rad) on its way back up.
            assert_caught(&rows, 1.5, &format!("{name}, {input:?}, ({d1}, {d2})°"));
            let idle = match input {
                ControlInput::Elbow => Some(0),
                ControlInput::Shoulder => Some(1),
                ControlInput::Both => None,
            };
            for r in &rows {
                assert!(
                    r.2.iter().all(|t| t.abs() <= 6.0),
                    "{:?} over the limit",
                    r.2
                );
                if let Some(j) = idle {
                    assert_eq!(r.2[j], 0.0, "a joint not driven got torque");
                }
            }
        }
        // Without it, it falls.
        let s = released(Model::Rig, 5.0, 5.0);
        let mut off = Sim::with_control(s, rig, ControlSettings::default()).expect("sim");
        let rows = run(&mut off, 10.0);
        assert!(rows.iter().map(|r| r.1).fold(0.0, f64::max) > 2.5, "{name}");
    }
    // Under a 1 N m limit the elbow saturates and does not catch it.
    let s = released(Model::Rig, 5.0, 5.0);
    let c = lqr(ControlInput::Elbow, Some(1.0));
    let mut sim = Sim::with_control(s, platform(), c).expect("sim");
    let rows = run(&mut sim, 10.0);
    assert!(rows.iter().any(|r| r.2[1].abs() == 1.0));
    assert!(rows.iter().map(|r| r.1).fold(0.0, f64::max) > 2.5);
}

#[test]
fn the_point_mass_acrobot_is_not_caught_from_5_degrees() {
    // The default model (point masses, 1 kg, 1 m) driven at the elbow only:
    // the design exists, but its gains are huge (S ~ 1e8) and 5° is far
    // outside where it holds: under a 20 N m limit it falls.
    let s = released(Model::PointMass, 5.0, 0.0);
    let mut sim = Sim::with_control(s, None, lqr(ControlInput::Elbow, Some(20.0))).expect("sim");
    assert_eq!(sim.control().mode, ControlMode::Lqr);
    let rows = run(&mut sim, 10.0);
    assert!(rows.iter().map(|r| r.1).fold(0.0, f64::max) > 2.5);
}

#[test]
fn switched_on_mid_run_it_samples_from_then_on() {
    let s = released(Model::PointMass, 3.0, 3.0);
    let mut sim = Sim::with_control(s, None, ControlSettings::default()).expect("sim");
    run(&mut sim, 0.5);
    let t_on = sim.t();
    sim.set_control(lqr(ControlInput::Both, Some(50.0)))
        .expect("designed");
    assert!(sim.frame().torque != [0.0, 0.0], "sample 0 at the switch");
    let rows = run(&mut sim, 10.0);
    assert!(rows[0].0 > t_on);
    assert_caught(&rows, 0.5, "switched on at 0.5 s");
    // And off again: it falls.
    sim.set_control(ControlSettings::default()).expect("off");
    assert_eq!(sim.frame().torque, [0.0, 0.0]);
    let rows = run(&mut sim, 20.0);
    assert!(rows.iter().map(|r| r.1).fold(0.0, f64::max) > 2.5);
    assert_eq!(CONTROL_RATE, 500.0);
}

#[test]
fn a_model_change_redesigns_and_a_failed_design_switches_it_off() {
    let s = released(Model::PointMass, 2.0, 2.0);
    let mut sim = Sim::with_control(s, None, lqr(ControlInput::Both, None)).expect("sim");
    run(&mut sim, 1.0);
    // Heavier link 2: redesigned, still caught.
    sim.set(&SetParams {
        m2: Some(3.0),
        ..SetParams::default()
    })
    .expect("valid");
    assert_eq!(sim.control().mode, ControlMode::Lqr);
    assert_caught(&run(&mut sim, 10.0), 0.1, "after m2 = 3");

    // Without gravity the elbow alone cannot move the rigid rotation: the
    // design fails, the controller goes off and says why.
    sim.set_control(lqr(ControlInput::Elbow, None))
        .expect("designed with gravity");
    sim.set(&SetParams {
        g: Some(0.0),
        ..SetParams::default()
    })
    .expect("the change itself is valid");
    let c: ControlState = sim.control_state();
    assert_eq!(c.settings.mode, ControlMode::Off);
    assert_eq!(c.settings.input, ControlInput::Elbow);
    let why = c.off_because.expect("a reason");
    assert!(why.contains("elbow") && why.contains("input"), "{why}");
    assert_eq!(sim.frame().torque, [0.0, 0.0]);
    // Switching it on again is refused, and it stays off.
    let e = sim
        .set_control(lqr(ControlInput::Elbow, None))
        .expect_err("no design without gravity");
    assert_eq!(e.code, ErrorCode::Design);
    assert_eq!(e.field.as_deref(), Some("input"));
    assert_eq!(sim.control().mode, ControlMode::Off);
    // A run that starts on such a model starts with it off.
    let zero_g = Scenario { g: 0.0, ..s };
    let sim = Sim::with_control(zero_g, None, lqr(ControlInput::Elbow, None)).expect("sim");
    assert_eq!(sim.control().mode, ControlMode::Off);
    assert!(sim.control_state().off_because.is_some());
}

fn decoded(text: &str) -> Result<ClientMsg, dpend_server::protocol::Refusal> {
    match decode(Incoming::Text(text.as_bytes()), 16 * 1024) {
        Ok(m) => Ok(m),
        Err(Rejection::Answer(r)) => Err(r),
        Err(Rejection::Close(c)) => panic!("closed: {c:?}"),
    }
}

#[test]
fn control_messages_round_trip() {
    for p in [
        ControlParams {
            mode: Some(ControlMode::Lqr),
            input: Some(ControlInput::Elbow),
            limit: Some(Some(6.0)),
        },
        ControlParams {
            mode: Some(ControlMode::Off),
            input: None,
            limit: Some(None),
        },
        ControlParams {
            mode: None,
            input: Some(ControlInput::Shoulder),
            limit: None,
        },
        ControlParams::default(),
    ] {
        let mut v = serde_json::to_value(p).expect("json");
        v["type"] = "control".into();
        assert_eq!(decoded(&v.to_string()), Ok(ClientMsg::Control(p)), "{v}");
    }
    // `null` removes the limit, absent keeps it.
    let six = lqr(ControlInput::Both, Some(6.0));
    let Ok(ClientMsg::Control(p)) = decoded(r#"{"type":"control","limit":null}"#) else {
        panic!("not a control message")
    };
    assert_eq!(six.apply(&p).limit, None);
    let Ok(ClientMsg::Control(p)) = decoded(r#"{"type":"control","mode":"off"}"#) else {
        panic!("not a control message")
    };
    assert_eq!(six.apply(&p).limit, Some(6.0));
    // The state's control object, as sent and read back.
    let c = ControlState {
        settings: six,
        rate: 500.0,
        off_because: Some("why".into()),
    };
    let v = serde_json::to_value(&c).expect("json");
    assert_eq!(v["mode"], "lqr");
    assert_eq!(v["input"], "both");
    assert_eq!(v["limit"], 6.0);
    assert_eq!(serde_json::from_value::<ControlState>(v).expect("back"), c);
}

#[test]
fn bad_control_messages_are_refused_naming_the_field() {
    for (text, code, field, says) in [
        (
            r#"{"type":"control","mode":"pid"}"#,
            ErrorCode::Malformed,
            "mode",
            "\"lqr\"",
        ),
        (
            r#"{"type":"control","mode":3}"#,
            ErrorCode::Malformed,
            "mode",
            "\"off\"",
        ),
        (
            r#"{"type":"control","input":"knee"}"#,
            ErrorCode::Malformed,
            "input",
            "\"elbow\"",
        ),
        (
            r#"{"type":"control","limit":-1}"#,
            ErrorCode::Invalid,
            "limit",
            "(0, 1000]",
        ),
        (
            r#"{"type":"control","limit":0}"#,
            ErrorCode::Invalid,
            "limit",
            "(0, 1000]",
        ),
        (
            r#"{"type":"control","limit":1e6}"#,
            ErrorCode::Invalid,
            "limit",
            "(0, 1000]",
        ),
        (
            r#"{"type":"control","limit":"6"}"#,
            ErrorCode::Malformed,
            "limit",
            "null",
        ),
        (
            r#"{"type":"control","limit":1e400}"#,
            ErrorCode::Malformed,
            "",
            "",
        ),
        (
            r#"{"type":"control","gain":1}"#,
            ErrorCode::Malformed,
            "gain",
            "gain",
        ),
    ] {
        let r = decoded(text).expect_err(text);
        assert_eq!(r.code, code, "{text}: {r:?}");
        if !field.is_empty() {
            assert_eq!(r.field.as_deref(), Some(field), "{text}: {r:?}");
            assert!(
                r.message.contains(field) && r.message.contains(says),
                "{text}: {r:?}"
            );
        }
    }
}

#[test]
fn the_platforms_acrobot_and_pendubot_swing_up_from_hanging_and_are_caught() {
    for input in [ControlInput::Elbow, ControlInput::Shoulder] {
        let s = Scenario {
            model: Model::Rig,
            theta1: 0.0,
            theta2: 0.0,
            ..Scenario::default()
        };
        let c = ControlSettings {
            mode: ControlMode::Swingup,
            input,
            limit: Some(6.0),
        };
        let mut sim = Sim::with_control(s, platform(), c).expect("sim");
        assert_eq!(sim.control().mode, ControlMode::Swingup);
        let mut laws = Vec::new();
        let frames = 900;
        let mut rows = Vec::new();
        for _ in 0..frames {
            let f = sim.advance().expect("steps");
            laws.push(f.law);
            rows.push((f.t, f.upright, f.torque));
        }
        assert_eq!(laws[0], "swing-up", "{input:?}");
        assert_eq!(laws[frames - 1], "lqr", "{input:?}: the LQR has taken over");
        let end = rows.iter().rev().take(180).map(|r| r.1).fold(0.0, f64::max);
        assert!(end < 1e-6, "{input:?}: {end} rad from upright at the end");
        assert!(rows.iter().all(|r| r.2.iter().all(|t| t.abs() <= 6.0)));
        let up = rows.iter().position(|r| r.1 < 0.1).expect("it comes up");
        println!(
            "{input:?}: within 0.1 rad of upright from t = {:.2} s",
            rows[up].0
        );
    }
    // Both joints is not a swing-up of this kind.
    let s = released(Model::Rig, 5.0, 5.0);
    let mut sim = Sim::with_control(s, platform(), ControlSettings::default()).expect("sim");
    let e = sim
        .set_control(ControlSettings {
            mode: ControlMode::Swingup,
            input: ControlInput::Both,
            limit: Some(6.0),
        })
        .expect_err("both");
    assert_eq!(e.code, ErrorCode::Design);
    assert!(
        e.message.contains("elbow") && e.message.contains("input"),
        "{}",
        e.message
    );
}
