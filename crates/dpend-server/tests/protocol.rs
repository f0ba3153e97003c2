//! The protocol against a running server on an ephemeral port, and the HTTP
//! routes through `app().oneshot(request)`.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use dpend_server::{app, serve, AppState, Limits};
use futures_util::{SinkExt, StreamExt};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::time::Duration;
use tokio::net::TcpStream;
use tokio_tungstenite::{tungstenite::Message, MaybeTlsStream, WebSocketStream};
use tower::ServiceExt;

type Ws = WebSocketStream<MaybeTlsStream<TcpStream>>;

async fn server(limits: Limits) -> (String, tokio::sync::oneshot::Sender<()>) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve(listener, AppState::new(limits), async move {
        let _ = rx.await;
    }));
    (format!("ws://{addr}/ws"), tx)
}

async fn connect(url: &str) -> Ws {
    tokio_tungstenite::connect_async(url)
        .await
        .expect("connect")
        .0
}

async fn send(ws: &mut Ws, v: Value) {
    ws.send(Message::Text(v.to_string().into()))
        .await
        .expect("send");
}

async fn send_raw(ws: &mut Ws, s: &str) {
    ws.send(Message::Text(s.to_owned().into()))
        .await
        .expect("send");
}

/// The next JSON message (within 10 s).
async fn next(ws: &mut Ws) -> Value {
    loop {
        let m = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .expect("a message within 10 s")
            .expect("open")
            .expect("ok");
        if let Message::Text(t) = m {
            return serde_json::from_str(t.as_str()).expect("json");
        }
    }
}

/// The next message of type `ty`, skipping others (frames in flight).
async fn next_of(ws: &mut Ws, ty: &str) -> Value {
    for _ in 0..10_000 {
        let v = next(ws).await;
        if v["type"] == ty {
            return v;
        }
    }
    panic!("no {ty} message")
}

#[tokio::test]
async fn pages_are_served_without_a_socket() {
    let a = app(AppState::default());
    let r = a
        .clone()
        .oneshot(Request::get("/").body(Body::empty()).expect("request"))
        .await
        .expect("response");
    assert_eq!(r.status(), StatusCode::OK);
    let body = r.into_body().collect().await.expect("body").to_bytes();
    let html = String::from_utf8_lossy(&body);
    assert!(html.contains("<canvas"), "{html}");
    for path in ["/app.js", "/style.css"] {
        let r = a
            .clone()
            .oneshot(Request::get(path).body(Body::empty()).expect("request"))
            .await
            .expect("response");
        assert_eq!(r.status(), StatusCode::OK, "{path}");
    }
    let r = a
        .oneshot(Request::get("/nope").body(Body::empty()).expect("request"))
        .await
        .expect("response");
    assert_eq!(r.status(), StatusCode::NOT_FOUND);
}

/// A server with a rig (`dpend serve --params`) offers the model `rig` on
/// its page and runs it: the state shows the rig's lengths, the bobs move on
/// the rig's circles, its energy is conserved. Without a rig, the page hides
/// the option and the model is refused.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_with_a_rig_runs_it() {
    let rig = dpend::models::RigParams::dfki_c0().pendulum().expect("rig");
    let config = dpend_server::ServerConfig {
        rig: Some(rig),
        ..dpend_server::ServerConfig::default()
    };
    for (state, offered) in [
        (AppState::with_config(config.clone()), true),
        (AppState::default(), false),
    ] {
        let r = app(state)
            .oneshot(Request::get("/").body(Body::empty()).expect("request"))
            .await
            .expect("response");
        let body = r.into_body().collect().await.expect("body").to_bytes();
        let html = String::from_utf8_lossy(&body);
        assert_eq!(html.contains(r#"<option value="rig" selected>"#), offered);
        assert_eq!(
            html.contains(r#"<option value="rig" hidden disabled>"#),
            !offered
        );
    }
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve(listener, AppState::with_config(config), async move {
        let _ = rx.await;
    }));
    let mut ws = connect(&format!("ws://{addr}/ws")).await;
    send(
        &mut ws,
        json!({"type":"start","model":"rig","theta1":0.5,"theta2":1.0,"m1":7.0}),
    )
    .await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["scenario"]["model"], "rig");
    assert_eq!(st["scenario"]["l1"], 0.2);
    assert_eq!(st["scenario"]["m1"], rig.links()[0].m);
    let f0 = next_of(&mut ws, "frame").await;
    let e0 = f0["energy"][0].as_f64().expect("energy");
    let y = rig
        .canonical_from_velocities([0.5, 1.0, 0.0, 0.0])
        .expect("y");
    assert!((e0 - rig.energy(&y).total).abs() < 1e-3, "{e0}");
    for _ in 0..30 {
        let f = next_of(&mut ws, "frame").await;
        let e = f["energy"][0].as_f64().expect("energy");
        assert!((e - e0).abs() < 1e-7, "{e} vs {e0}");
        let b: Vec<f64> = serde_json::from_value(f["bobs"].clone()).expect("bobs");
        assert!((b[0].hypot(b[1]) - 0.2).abs() < 1e-3);
    }
    drop(tx);
    let (url, _stop) = server(Limits::default()).await;
    let mut ws = connect(&url).await;
    send(&mut ws, json!({"type":"start","model":"rig"})).await;
    let e = next_of(&mut ws, "error").await;
    assert!(
        e["message"].as_str().expect("message").contains("--params"),
        "{e}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_stream_and_energy_is_conserved() {
    let (url, _stop) = server(Limits::default()).await;
    let mut ws = connect(&url).await;
    for model in ["point-mass", "rods"] {
        send(
            &mut ws,
            json!({"type":"start","model":model,"n":5,"theta1":2.0,"theta2":2.5,"speed":4.0,"m2":2.0}),
        )
        .await;
        let st = next_of(&mut ws, "state").await;
        assert_eq!(st["running"], true);
        assert_eq!(st["scenario"]["model"], model);
        let f0 = next_of(&mut ws, "frame").await;
        assert_eq!(f0["frame"], 0);
        let e0: Vec<f64> = serde_json::from_value(f0["energy"].clone()).expect("energies");
        assert_eq!(e0.len(), 5);
        assert_eq!(f0["bobs"].as_array().expect("bobs").len(), 20);
        let mut last_t = 0.0;
        let mut crossings = 0;
        for _ in 0..90 {
            let f = next_of(&mut ws, "frame").await;
            let t = f["t"].as_f64().expect("t");
            assert!(t > last_t);
            last_t = t;
            crossings += f["poincare"].as_array().expect("poincare").len();
            let e: Vec<f64> = serde_json::from_value(f["energy"].clone()).expect("energies");
            for (e, e0) in e.iter().zip(&e0) {
                assert!(
                    (e - e0).abs() <= 1e-7 * e0.abs().max(1.0),
                    "{model}: {e} vs {e0}"
                );
            }
            // Bobs stay on their circles.
            let b: Vec<f64> = serde_json::from_value(f["bobs"].clone()).expect("bobs");
            let r1 = b[0].hypot(b[1]);
            assert!((r1 - 1.0).abs() < 1e-3, "{r1}");
        }
        // 90 frames at 4x speed, 60 fps: 6 s of motion.
        assert!((last_t - 6.0).abs() < 1e-9, "{last_t}");
        assert!(crossings > 0, "{model}: no Poincaré points in 6 s");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pause_resume_reset_and_set() {
    let (url, _stop) = server(Limits::default()).await;
    let mut ws = connect(&url).await;
    send(&mut ws, json!({"type":"start","speed":2.0})).await;
    next_of(&mut ws, "frame").await;
    next_of(&mut ws, "frame").await;
    send(&mut ws, json!({"type":"pause"})).await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["running"], false);
    let t = st["t"].as_f64().expect("t");
    // No frames while paused.
    let quiet = tokio::time::timeout(Duration::from_millis(200), async {
        loop {
            if next(&mut ws).await["type"] == "frame" {
                break;
            }
        }
    })
    .await;
    assert!(quiet.is_err(), "a frame came while paused");
    send(&mut ws, json!({"type":"resume"})).await;
    assert_eq!(next_of(&mut ws, "state").await["running"], true);
    let f = next_of(&mut ws, "frame").await;
    assert!(f["t"].as_f64().expect("t") > t);
    send(&mut ws, json!({"type":"set","g":1.62,"speed":1.0})).await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["scenario"]["g"], 1.62);
    assert_eq!(st["scenario"]["speed"], 1.0);
    send(&mut ws, json!({"type":"reset"})).await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["t"], 0.0);
    // Reset goes back to the start: g as started.
    assert_eq!(st["scenario"]["g"], 9.81);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_messages_get_errors_and_the_connection_survives() {
    let (url, _stop) = server(Limits::default()).await;
    let mut ws = connect(&url).await;
    // Before any start.
    send(&mut ws, json!({"type":"pause"})).await;
    assert_eq!(next(&mut ws).await["code"], "no_run");
    let cases: &[(&str, &str, Option<&str>)] = &[
        ("{not json", "malformed", None),
        ("[1,2]", "malformed", None),
        (r#"{"type":"jump"}"#, "malformed", None),
        (r#"{"type":"start","mass":2}"#, "malformed", Some("mass")),
        (r#"{"type":"start","m1":"heavy"}"#, "malformed", None),
        (r#"{"type":"start","m1":NaN}"#, "malformed", None),
        (r#"{"type":"start","theta1":1e400}"#, "malformed", None),
        (r#"{"type":"start","m1":-1}"#, "invalid", Some("m1")),
        (r#"{"type":"start","l2":0}"#, "invalid", Some("l2")),
        (r#"{"type":"start","g":1e300}"#, "invalid", Some("g")),
        (
            r#"{"type":"start","omega1":1e9}"#,
            "invalid",
            Some("omega1"),
        ),
        (r#"{"type":"start","speed":0}"#, "invalid", Some("speed")),
        (r#"{"type":"start","n":0}"#, "invalid", Some("n")),
        (r#"{"type":"start","n":501}"#, "too_many", Some("n")),
        (r#"{"type":"start","n":1e12}"#, "malformed", None),
        (r#"{"type":"start","n":-3}"#, "malformed", None),
        (r#"{"type":"pause","now":true}"#, "malformed", Some("now")),
    ];
    for (text, code, field) in cases {
        send_raw(&mut ws, text).await;
        let e = next(&mut ws).await;
        assert_eq!(e["type"], "error", "{text}");
        assert_eq!(e["code"], *code, "{text}: {e}");
        if let Some(f) = field {
            assert_eq!(e["field"], *f, "{text}: {e}");
        }
        assert!(!e["message"].as_str().expect("message").is_empty());
    }
    ws.send(Message::Binary(vec![1, 2, 3].into()))
        .await
        .expect("send");
    assert_eq!(next(&mut ws).await["code"], "binary");
    // Still works: a start streams frames, and a bad set leaves the run alone.
    send(&mut ws, json!({"type":"start","n":2})).await;
    next_of(&mut ws, "frame").await;
    send(&mut ws, json!({"type":"set","m1":0})).await;
    let e = next_of(&mut ws, "error").await;
    assert_eq!(e["field"], "m1");
    send(&mut ws, json!({"type":"set","theta1":0})).await;
    assert_eq!(next_of(&mut ws, "error").await["field"], "theta1");
    next_of(&mut ws, "frame").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn message_rate_is_capped() {
    let (url, _stop) = server(Limits {
        msg_burst: 5.0,
        msg_rate: 1.0,
        ..Limits::default()
    })
    .await;
    let mut ws = connect(&url).await;
    for _ in 0..20 {
        send(&mut ws, json!({"type":"pause"})).await;
    }
    let mut no_run = 0;
    let mut limited = 0;
    while no_run + limited < 6 {
        match next(&mut ws).await["code"].as_str() {
            Some("no_run") => no_run += 1,
            Some("rate_limited") => limited += 1,
            other => panic!("{other:?}"),
        }
    }
    assert_eq!((no_run, limited), (5, 1));
    // After a while, messages are taken again.
    tokio::time::sleep(Duration::from_millis(1100)).await;
    send(&mut ws, json!({"type":"start"})).await;
    next_of(&mut ws, "state").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn huge_messages_close_only_that_connection() {
    let (url, _stop) = server(Limits::default()).await;
    let mut big = connect(&url).await;
    let mut other = connect(&url).await;
    send(&mut other, json!({"type":"start"})).await;
    next_of(&mut other, "frame").await;
    let pad = "x".repeat(100_000);
    let _ = big
        .send(Message::Text(
            format!(r#"{{"type":"start","pad":"{pad}"}}"#).into(),
        ))
        .await;
    let closed = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(Ok(m)) = big.next().await {
            if let Message::Close(_) = m {
                break;
            }
        }
    })
    .await;
    assert!(closed.is_ok());
    next_of(&mut other, "frame").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn many_clients_at_once_are_independent() {
    let (url, _stop) = server(Limits::default()).await;
    // One heavy client (500 pendulums at 16x) and 20 light ones.
    let mut heavy = connect(&url).await;
    send(
        &mut heavy,
        json!({"type":"start","n":500,"speed":16.0,"theta1":3.0,"theta2":3.1}),
    )
    .await;
    let mut tasks = Vec::new();
    for i in 0..20 {
        let url = url.clone();
        tasks.push(tokio::spawn(async move {
            let mut ws = connect(&url).await;
            let th = 0.1 + 0.1 * f64::from(i);
            send(&mut ws, json!({"type":"start","theta1":th,"theta2":0.0})).await;
            let f0 = next_of(&mut ws, "frame").await;
            let start = std::time::Instant::now();
            let mut f = f0.clone();
            for _ in 0..30 {
                f = next_of(&mut ws, "frame").await;
            }
            // Its own scenario: pendulum starts where it asked.
            let b0: Vec<f64> = serde_json::from_value(f0["bobs"].clone()).expect("bobs");
            assert!((b0[0] - th.sin()).abs() < 1e-3);
            assert_eq!(f["frame"], 30);
            start.elapsed()
        }));
    }
    for t in tasks {
        let took = t.await.expect("client");
        // 30 frames at 60 fps take 0.5 s; allow a loaded CI machine plenty.
        assert!(took < Duration::from_secs(5), "{took:?}");
    }
    let f = next_of(&mut heavy, "frame").await;
    assert_eq!(f["energy"].as_array().expect("energy").len(), 500);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_closes_clients() {
    let (url, stop) = server(Limits::default()).await;
    let mut ws = connect(&url).await;
    send(&mut ws, json!({"type":"start"})).await;
    next_of(&mut ws, "frame").await;
    stop.send(()).expect("stop");
    let closed = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(Ok(m)) = ws.next().await {
            if let Message::Close(_) = m {
                return;
            }
        }
    })
    .await;
    assert!(closed.is_ok(), "client not closed on shutdown");
}

/// The next frame at or after simulated time `t`, and the largest
/// `upright` of the frames up to it.
async fn frame_at(ws: &mut Ws, t: f64) -> (Value, f64) {
    let mut far: f64 = 0.0;
    loop {
        let f = next_of(ws, "frame").await;
        far = far.max(f["upright"].as_f64().expect("upright"));
        if f["t"].as_f64().expect("t") >= t {
            return (f, far);
        }
    }
}

/// The controller switch over the socket: a server started with LQR on
/// (`dpend serve --controller lqr`) catches a pendulum released 5° from
/// upright; bad `control` messages get an error naming the field and the
/// connection goes on; switched off, the pendulum falls.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_controller_switch_catches_a_pendulum_and_off_it_falls() {
    use dpend_server::protocol::{ControlInput, ControlMode, ControlSettings};
    let config = dpend_server::ServerConfig {
        control: ControlSettings {
            mode: ControlMode::Lqr,
            input: ControlInput::Both,
            limit: None,
        },
        ..dpend_server::ServerConfig::default()
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve(listener, AppState::with_config(config), async move {
        let _ = rx.await;
    }));
    let mut ws = connect(&format!("ws://{addr}/ws")).await;

    send(&mut ws, json!({"type":"control","mode":"off"})).await;
    let e = next_of(&mut ws, "error").await;
    assert_eq!(e["code"], "no_run");

    let up = std::f64::consts::PI + 5f64.to_radians();
    send(
        &mut ws,
        json!({"type":"start","theta1":up,"theta2":up,"speed":16,"fps":120}),
    )
    .await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["control"]["mode"], "lqr", "{st}");
    assert_eq!(st["control"]["input"], "both");
    assert_eq!(st["control"]["limit"], Value::Null);
    assert_eq!(st["control"]["rate"], 500.0);
    let f0 = next_of(&mut ws, "frame").await;
    assert_eq!(f0["law"], "lqr");
    assert!(f0["torque"][0].as_f64().expect("τ1").abs() > 0.1, "{f0}");

    for (msg, code, field) in [
        (json!({"type":"control","mode":"pid"}), "malformed", "mode"),
        (
            json!({"type":"control","input":"knee"}),
            "malformed",
            "input",
        ),
        (json!({"type":"control","limit":-1}), "invalid", "limit"),
    ] {
        send(&mut ws, msg).await;
        let e = next_of(&mut ws, "error").await;
        assert_eq!(
            (e["code"].as_str(), e["field"].as_str()),
            (Some(code), Some(field)),
            "{e}"
        );
    }
    let (f, far) = frame_at(&mut ws, 8.0).await;
    assert!(far < 0.1, "{far} rad from upright at worst");
    assert!(f["upright"].as_f64().expect("upright") < 1e-6, "{f}");

    // A limit alone keeps the mode; then off, and it falls.
    send(&mut ws, json!({"type":"control","limit":30})).await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(
        (
            st["control"]["mode"].as_str(),
            st["control"]["limit"].as_f64()
        ),
        (Some("lqr"), Some(30.0))
    );
    send(&mut ws, json!({"type":"control","mode":"off"})).await;
    let st = next_of(&mut ws, "state").await;
    assert_eq!(st["control"]["mode"], "off");
    let t = st["t"].as_f64().expect("t");
    let (f, far) = frame_at(&mut ws, t + 15.0).await;
    assert!(far > 2.5, "only {far} rad from upright");
    assert_eq!(f["torque"], json!([0.0, 0.0]));
    assert_eq!(f["law"], "off");
    let _ = tx.send(());
}
