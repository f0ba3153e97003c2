//! The server against clients that misbehave: foreign `Host` names (DNS
//! rebinding) and foreign `Origin`s, half-open HTTP requests, idle and
//! non-reading WebSocket clients, oversized messages and protocol
//! violations (each answered with the close code `docs/protocol.md` gives).

use dpend_server::{serve, AppState, Limits, ServerConfig};
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::{self, Message};
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

type Ws = WebSocketStream<MaybeTlsStream<TcpStream>>;

async fn server(config: ServerConfig) -> (SocketAddr, tokio::sync::oneshot::Sender<()>) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve(listener, AppState::with_config(config), async move {
        let _ = rx.await;
    }));
    (addr, tx)
}

fn limits(f: impl FnOnce(&mut Limits)) -> ServerConfig {
    let mut l = Limits::default();
    f(&mut l);
    l.into()
}

/// A raw HTTP/1.1 GET with these headers; the status and body.
async fn get(addr: SocketAddr, path: &str, headers: &[(&str, &str)]) -> (u16, String) {
    let mut s = TcpStream::connect(addr).await.expect("connect");
    let mut req = format!("GET {path} HTTP/1.1\r\nConnection: close\r\n");
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).await.expect("write");
    let mut out = Vec::new();
    tokio::time::timeout(Duration::from_secs(10), s.read_to_end(&mut out))
        .await
        .expect("an answer within 10 s")
        .expect("read");
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status in {text:?}"));
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned();
    (status, body)
}

/// Open the WebSocket with these headers (Host replaced, Origin added).
async fn ws_with(addr: SocketAddr, headers: &[(&str, &str)]) -> Result<Ws, tungstenite::Error> {
    let mut req = format!("ws://{addr}/ws")
        .into_client_request()
        .expect("request");
    for (k, v) in headers {
        req.headers_mut().insert(
            tungstenite::http::HeaderName::from_bytes(k.as_bytes()).expect("name"),
            v.parse().expect("value"),
        );
    }
    tokio_tungstenite::connect_async(req)
        .await
        .map(|(ws, _)| ws)
}

fn http_status(r: Result<Ws, tungstenite::Error>) -> Option<u16> {
    match r {
        Ok(_) => None,
        Err(tungstenite::Error::Http(resp)) => Some(resp.status().as_u16()),
        Err(e) => panic!("not an HTTP refusal: {e}"),
    }
}

async fn send(ws: &mut Ws, v: Value) {
    ws.send(Message::Text(v.to_string().into()))
        .await
        .expect("send");
}

/// The next text message as JSON (within 10 s), skipping pings.
async fn next_json(ws: &mut Ws) -> Value {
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

/// Read until the close frame; its code and reason (within 10 s).
async fn close_frame(ws: &mut Ws) -> (u16, String) {
    let r = tokio::time::timeout(Duration::from_secs(10), async {
        while let Some(m) = ws.next().await {
            match m {
                Ok(Message::Close(Some(f))) => return (u16::from(f.code), f.reason.to_string()),
                Ok(Message::Close(None)) => panic!("a close frame without a code"),
                Ok(_) => {}
                Err(e) => panic!("the connection ended without a close frame: {e}"),
            }
        }
        panic!("the connection ended without a close frame")
    })
    .await;
    r.expect("a close frame within 10 s")
}

/// The close frame among what the server sent on a connection that the
/// client has not read from yet, read and parsed raw (tungstenite would
/// answer the pings first and fail on the closed socket).
async fn raw_close_frame(ws: &mut Ws) -> (u16, String) {
    let MaybeTlsStream::Plain(s) = ws.get_mut() else {
        panic!("not a plain TCP stream")
    };
    let mut bytes = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    let read = tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            match s.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => bytes.extend_from_slice(&buf[..n]),
            }
        }
    })
    .await;
    assert!(read.is_ok(), "the server did not close within 10 s");
    let mut at = 0;
    while at + 2 <= bytes.len() {
        let opcode = bytes[at] & 0x0f;
        let (len, head) = match bytes[at + 1] & 0x7f {
            126 => (
                usize::from(u16::from_be_bytes([bytes[at + 2], bytes[at + 3]])),
                4,
            ),
            127 => {
                let mut b = [0u8; 8];
                b.copy_from_slice(&bytes[at + 2..at + 10]);
                (usize::try_from(u64::from_be_bytes(b)).expect("length"), 10)
            }
            n => (usize::from(n), 2),
        };
        let payload = &bytes[at + head..at + head + len];
        if opcode == 0x8 {
            assert!(payload.len() >= 2, "a close frame without a code");
            let code = u16::from_be_bytes([payload[0], payload[1]]);
            return (code, String::from_utf8_lossy(&payload[2..]).into_owned());
        }
        at += head + len;
    }
    panic!("no close frame in {} bytes", bytes.len())
}

/// Write a raw client frame (masked unless `mask` is false) under tungstenite.
async fn raw_frame(ws: &mut Ws, first: u8, payload: &[u8], mask: bool) {
    let key = [0x37, 0xfa, 0x21, 0x3d];
    let mut f = vec![first];
    let m = if mask { 0x80 } else { 0 };
    match payload.len() {
        n if n < 126 => f.push(m | n as u8),
        n if n <= 0xffff => {
            f.push(m | 126);
            f.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            f.push(m | 127);
            f.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    if mask {
        f.extend_from_slice(&key);
        f.extend(payload.iter().enumerate().map(|(i, b)| b ^ key[i % 4]));
    } else {
        f.extend_from_slice(payload);
    }
    let MaybeTlsStream::Plain(s) = ws.get_mut() else {
        panic!("not a plain TCP stream")
    };
    s.write_all(&f).await.expect("write frame");
}

// ---- Host and Origin -------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foreign_host_names_are_refused() {
    let (addr, _stop) = server(ServerConfig::default()).await;
    let port = addr.port();
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        format!("LocalHost:{port}"),
        format!("[::1]:{port}"),
        "127.0.0.1".to_owned(),
    ] {
        let (status, body) = get(addr, "/", &[("Host", &host)]).await;
        assert_eq!(status, 200, "{host}");
        assert!(body.contains("<canvas"), "{host}");
    }
    // A DNS rebinding page: evil.example resolves to 127.0.0.1 now.
    for path in ["/", "/app.js", "/ws", "/nope"] {
        let (status, body) = get(addr, path, &[("Host", &format!("evil.example:{port}"))]).await;
        assert_eq!(status, 403, "{path}: {body}");
        assert!(
            body.contains("'evil.example'") && body.contains("--allow-host evil.example"),
            "{body}"
        );
    }
    let (status, _) = get(addr, "/", &[("Host", "evil.example")]).await;
    assert_eq!(status, 403);
    let (status, body) = get(addr, "/", &[("Host", "a b")]).await;
    assert_eq!(status, 400, "{body}");
    // The WebSocket too, whatever the Origin says.
    let host = format!("evil.example:{port}");
    let origin = format!("http://evil.example:{port}");
    let r = ws_with(addr, &[("Host", &host), ("Origin", &origin)]).await;
    assert_eq!(http_status(r), Some(403));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn allowed_host_names_and_origins() {
    let config = ServerConfig {
        allow_hosts: vec!["dpend.test".parse().expect("name")],
        allow_origins: vec!["https://viewer.test".parse().expect("origin")],
        ..ServerConfig::default()
    };
    let (addr, _stop) = server(config).await;
    let port = addr.port();
    let host = format!("dpend.test:{port}");
    assert_eq!(get(addr, "/", &[("Host", &host)]).await.0, 200);
    assert_eq!(get(addr, "/", &[("Host", "other.test")]).await.0, 403);
    let mut ws = ws_with(
        addr,
        &[
            ("Host", &host),
            ("Origin", &format!("http://dpend.test:{port}")),
        ],
    )
    .await
    .expect("same origin by an allowed name");
    send(&mut ws, json!({"type":"pause"})).await;
    assert_eq!(next_json(&mut ws).await["code"], "no_run");
    ws_with(addr, &[("Origin", "https://viewer.test")])
        .await
        .expect("an allowed origin");
    let r = ws_with(addr, &[("Origin", "https://other.test")]).await;
    assert_eq!(http_status(r), Some(403));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn websockets_from_other_origins_are_refused() {
    let (addr, _stop) = server(limits(|l| l.max_clients = 3)).await;
    let port = addr.port();
    for origin in [
        "http://evil.example".to_owned(),
        format!("http://evil.example:{port}"),
        // Another local port: a different site.
        "http://127.0.0.1:3000".to_owned(),
        // The same host by another name is another origin.
        format!("http://localhost:{port}"),
        format!("ws://127.0.0.1:{port}"),
        "null".to_owned(),
        "garbage".to_owned(),
    ] {
        let r = ws_with(addr, &[("Origin", &origin)]).await;
        assert_eq!(http_status(r), Some(403), "{origin}");
    }
    // The page's own origin, by each loopback name, is accepted (and a
    // refused upgrade took no client slot: three fit).
    let mut open = Vec::new();
    for (host, origin) in [
        (
            format!("127.0.0.1:{port}"),
            format!("http://127.0.0.1:{port}"),
        ),
        (
            format!("localhost:{port}"),
            format!("http://LOCALHOST:{port}"),
        ),
        (format!("[::1]:{port}"), format!("http://[::1]:{port}")),
    ] {
        let mut ws = ws_with(addr, &[("Host", &host), ("Origin", &origin)])
            .await
            .unwrap_or_else(|e| panic!("{origin}: {e}"));
        send(&mut ws, json!({"type":"start"})).await;
        assert_eq!(next_json(&mut ws).await["type"], "state");
        open.push(ws);
    }
    // No Origin at all: not a browser (a program like this test).
    drop(open.pop());
    tokio::time::sleep(Duration::from_millis(100)).await;
    ws_with(addr, &[]).await.expect("no Origin");
}

// ---- HTTP timeouts and the connection cap ----------------------------------

/// Wait until the server closes `s`; how long that took from `t0`.
async fn closed_after(s: &mut TcpStream, t0: Instant) -> Duration {
    let mut buf = [0u8; 1024];
    loop {
        match tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf)).await {
            Err(_) => panic!("still open after 10 s"),
            Ok(Ok(0) | Err(_)) => return t0.elapsed(),
            Ok(Ok(_)) => {}
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_open_requests_are_closed() {
    let timeout = Duration::from_millis(400);
    let (addr, _stop) = server(limits(|l| l.header_read_timeout = timeout)).await;
    // A request head that never ends.
    let t0 = Instant::now();
    let mut partial = TcpStream::connect(addr).await.expect("connect");
    partial
        .write_all(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        .await
        .expect("write");
    // Nothing at all.
    let mut silent = TcpStream::connect(addr).await.expect("connect");
    // One byte at a time (slowloris): the deadline is not pushed back.
    let mut slow = TcpStream::connect(addr).await.expect("connect");
    let trickle = tokio::spawn(async move {
        for b in b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-A: aaaaaaaaaaaaaaaaaaa" {
            if slow.write_all(&[*b]).await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        closed_after(&mut slow, t0).await
    });
    for (name, took) in [
        ("partial", closed_after(&mut partial, t0).await),
        ("silent", closed_after(&mut silent, t0).await),
        ("slow", trickle.await.expect("task")),
    ] {
        assert!(
            took >= timeout - Duration::from_millis(50) && took < timeout + Duration::from_secs(3),
            "{name}: closed after {took:?}, timeout {timeout:?}"
        );
    }
    // A kept-alive connection is closed the same time after its last answer.
    let mut s = TcpStream::connect(addr).await.expect("connect");
    s.write_all(b"GET /style.css HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .await
        .expect("write");
    let mut buf = vec![0u8; 64 * 1024];
    let n = s.read(&mut buf).await.expect("read");
    assert!(buf[..n].starts_with(b"HTTP/1.1 200"));
    let t1 = Instant::now();
    let took = closed_after(&mut s, t1).await;
    assert!(took < timeout + Duration::from_secs(3), "{took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_open_requests_cannot_hold_the_connection_cap() {
    let timeout = Duration::from_millis(400);
    let (addr, _stop) = server(limits(|l| {
        l.header_read_timeout = timeout;
        l.max_connections = 8;
    }))
    .await;
    // Many more half-open connections than the cap.
    let t0 = Instant::now();
    let mut held = Vec::new();
    for _ in 0..40 {
        let mut s = TcpStream::connect(addr).await.expect("connect");
        s.write_all(b"GET / HTTP/1.1\r\n").await.expect("write");
        held.push(s);
    }
    // The page is still served, once the half-open ones time out: at most
    // 40 / 8 = 5 rounds of the timeout.
    let (status, _) = get(addr, "/", &[("Host", "127.0.0.1")]).await;
    let took = t0.elapsed();
    assert_eq!(status, 200);
    assert!(
        took >= timeout - Duration::from_millis(50),
        "served at {took:?}: no cap"
    );
    assert!(took < 5 * timeout + Duration::from_secs(3), "{took:?}");
}

// ---- Idle WebSocket clients ------------------------------------------------

/// Connect as soon as a client slot is free (503 until then), before `deadline`.
async fn connect_when_free(addr: SocketAddr, deadline: Instant) -> Ws {
    loop {
        match ws_with(addr, &[]).await {
            Ok(ws) => return ws,
            Err(tungstenite::Error::Http(r)) if r.status() == 503 => {
                assert!(Instant::now() < deadline, "no client slot came free");
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            Err(e) => panic!("{e}"),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_websocket_clients_are_closed_and_free_their_slots() {
    let idle = Duration::from_millis(600);
    let (addr, _stop) = server(limits(|l| {
        l.max_clients = 2;
        l.idle_timeout = idle;
    }))
    .await;
    let t0 = Instant::now();
    // One never sends nor reads; one starts a run and then reads nothing.
    let mut silent = ws_with(addr, &[]).await.expect("first");
    let mut deaf = ws_with(addr, &[]).await.expect("second");
    send(&mut deaf, json!({"type":"start","n":5})).await;
    assert_eq!(http_status(ws_with(addr, &[]).await), Some(503));
    // Within the idle timeout (and some slack), both slots are free again.
    let _third = connect_when_free(addr, t0 + idle + Duration::from_secs(5)).await;
    assert!(t0.elapsed() >= idle - Duration::from_millis(50));
    let _fourth = connect_when_free(addr, t0 + idle + Duration::from_secs(5)).await;
    // They were told why (after the pings they did not answer).
    let (code, reason) = raw_close_frame(&mut silent).await;
    assert_eq!(code, 1001, "{reason}");
    assert!(reason.contains("idle"), "{reason}");
    assert_eq!(raw_close_frame(&mut deaf).await.0, 1001);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_that_read_stay_open() {
    let idle = Duration::from_millis(900);
    let (addr, _stop) = server(limits(|l| l.idle_timeout = idle)).await;
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    // Four idle timeouts without a message; reading answers the pings.
    let mut pings = 0;
    let quiet = tokio::time::timeout(4 * idle, async {
        while let Some(m) = ws.next().await {
            match m.expect("open") {
                Message::Ping(_) => pings += 1,
                Message::Close(c) => panic!("closed: {c:?}"),
                _ => {}
            }
        }
    })
    .await;
    assert!(quiet.is_err(), "the stream ended");
    assert!(pings >= 3, "{pings} pings");
    send(&mut ws, json!({"type":"start"})).await;
    assert_eq!(next_json(&mut ws).await["type"], "state");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_reading_is_closed() {
    // 500 pendulums at 120 fps: about 4 MB/s of frames, more than the
    // socket buffers hold for long.
    let idle = Duration::from_millis(800);
    let (addr, _stop) = server(limits(|l| {
        l.max_clients = 1;
        l.idle_timeout = idle;
    }))
    .await;
    let mut hog = ws_with(addr, &[]).await.expect("connect");
    send(&mut hog, json!({"type":"start","n":500,"fps":120})).await;
    assert_eq!(http_status(ws_with(addr, &[]).await), Some(503));
    connect_when_free(addr, Instant::now() + idle + Duration::from_secs(8)).await;
    drop(hog);
}

// ---- Close codes ------------------------------------------------------------

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_messages_close_with_1009() {
    let (addr, _stop) = server(ServerConfig::default()).await;
    // Exactly 16 KiB is a message (answered: an unknown field).
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    let frame = |len: usize| {
        let head = r#"{"type":"start","pad":""#;
        let pad = "x".repeat(len - head.len() - 2);
        format!(r#"{head}{pad}"}}"#)
    };
    assert_eq!(frame(16 * 1024).len(), 16 * 1024);
    ws.send(Message::Text(frame(16 * 1024).into()))
        .await
        .expect("send");
    let e = next_json(&mut ws).await;
    assert_eq!(
        (&e["code"], &e["field"]),
        (&json!("malformed"), &json!("pad"))
    );
    // One byte more closes, with 1009 and the limit in the reason.
    ws.send(Message::Text(frame(16 * 1024 + 1).into()))
        .await
        .expect("send");
    let (code, reason) = close_frame(&mut ws).await;
    assert_eq!(code, 1009, "{reason}");
    assert!(reason.contains("16384"), "{reason}");
    // Much more, in one frame.
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    let _ = ws.send(Message::Text(frame(100_000).into())).await;
    assert_eq!(close_frame(&mut ws).await.0, 1009);
    // Small frames that add up to more than 16 KiB.
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    let chunk = vec![b' '; 6000];
    raw_frame(&mut ws, 0x01, &chunk, true).await; // text, not final
    raw_frame(&mut ws, 0x00, &chunk, true).await; // continuation
    raw_frame(&mut ws, 0x80, &chunk, true).await; // final continuation
    assert_eq!(close_frame(&mut ws).await.0, 1009);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_utf8_closes_with_1007() {
    let (addr, _stop) = server(ServerConfig::default()).await;
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    raw_frame(&mut ws, 0x81, b"{\"type\":\"\xff\xfe\"}", true).await;
    let (code, reason) = close_frame(&mut ws).await;
    assert_eq!(code, 1007, "{reason}");
    // Split over fragments too.
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    raw_frame(&mut ws, 0x01, b"{\"a\":\"\xe2\x82", true).await;
    raw_frame(&mut ws, 0x80, b"\"}", true).await;
    assert_eq!(close_frame(&mut ws).await.0, 1007);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn protocol_violations_close_with_1002() {
    let (addr, _stop) = server(ServerConfig::default()).await;
    let pause = br#"{"type":"pause"}"#;
    let cases: &[(&str, u8, &[u8], bool)] = &[
        ("unmasked", 0x81, pause, false),
        ("reserved bit", 0xC1, pause, true),
        ("unknown data opcode", 0x83, pause, true),
        ("unknown control opcode", 0x8B, b"", true),
        ("continuation without a start", 0x80, pause, true),
        ("fragmented ping", 0x09, b"", true),
    ];
    let mut other = ws_with(addr, &[]).await.expect("connect");
    send(&mut other, json!({"type":"start"})).await;
    for (name, first, payload, mask) in cases {
        let mut ws = ws_with(addr, &[]).await.expect("connect");
        raw_frame(&mut ws, *first, payload, *mask).await;
        let (code, reason) = close_frame(&mut ws).await;
        assert_eq!(code, 1002, "{name}: {reason}");
    }
    // A control frame over 125 bytes.
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    raw_frame(&mut ws, 0x89, &[0u8; 200], true).await;
    assert_eq!(close_frame(&mut ws).await.0, 1002);
    // Other clients go on.
    for _ in 0..3 {
        assert!(next_json(&mut other).await["type"].is_string());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_closes_with_1001() {
    let (addr, stop) = server(ServerConfig::default()).await;
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    send(&mut ws, json!({"type":"start"})).await;
    next_json(&mut ws).await;
    stop.send(()).expect("stop");
    let (code, reason) = close_frame(&mut ws).await;
    assert_eq!(code, 1001, "{reason}");
    assert!(reason.contains("shutting down"), "{reason}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_close_is_answered() {
    let (addr, _stop) = server(ServerConfig::default()).await;
    let mut ws = ws_with(addr, &[]).await.expect("connect");
    ws.close(None).await.expect("close");
    // The server answers the close frame, then closes the connection.
    let r = tokio::time::timeout(Duration::from_secs(5), async {
        let mut answered = false;
        while let Some(m) = ws.next().await {
            if let Ok(Message::Close(_)) = m {
                answered = true;
            }
        }
        answered
    })
    .await;
    assert_eq!(r, Ok(true));
}
