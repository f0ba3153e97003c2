//! # dpend-server: the double pendulum live in a browser
//!
//! `dpend serve` runs this: an [axum] server on `127.0.0.1` (by default)
//! that serves one page (HTML, JS and CSS embedded in the binary with
//! `include_str!`, no external requests) and a WebSocket endpoint, `/ws`,
//! over which the page starts runs and receives frames. The simulation runs
//! here, with dpend's DOP853; the page only draws. The protocol is in
//! [`protocol`] and `docs/protocol.md`.
//!
//! Each client has its own run; each frame is computed on tokio's blocking
//! pool (`spawn_blocking`), so one client's heavy run does not stall another
//! client or the server's I/O. Per client: at most [`Limits::msg_burst`]
//! messages at once and [`Limits::msg_rate`] a second, [`protocol::MAX_PENDULUMS`]
//! pendulums, messages of at most [`Limits::max_message_bytes`]; the server keeps
//! nothing per client but the run itself (no history), and a client that does
//! not read its frames is not sent more (the send waits), so memory per client
//! is bounded.
//!
//! Nobody can hold the server with idle connections: an HTTP connection that
//! has not sent a request head within [`Limits::header_read_timeout`] is
//! closed, at most [`Limits::max_connections`] are served at once, and a
//! WebSocket client that neither sends nor reads (it answers no ping) for
//! [`Limits::idle_timeout`] is closed and frees its slot among
//! [`Limits::max_clients`]. Other web sites cannot use it through the
//! visitor's browser: the `Host` and `Origin` checks are in [`access`].
//!
//! ```no_run
//! # async fn f() -> std::io::Result<()> {
//! let listener = tokio::net::TcpListener::bind("127.0.0.1:8080").await?;
//! dpend_server::serve(listener, dpend_server::AppState::default(), std::future::pending()).await
//! # }
//! ```

pub mod access;
pub mod protocol;
pub mod sim;

pub use access::{AccessParseError, AccessPolicy, HostName, Origin};

use access::Denied;
use axum::{
    extract::{
        ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade},
        Request, State,
    },
    http::{header, HeaderMap, StatusCode},
    middleware::{self, Next},
    response::{IntoResponse, Response},
    routing::get,
    Router,
};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use protocol::{ClientMsg, Close, CloseCode, ErrorCode, Incoming, Refusal, Rejection, ServerMsg};
use sim::Sim;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{watch, OwnedSemaphorePermit, Semaphore};
use tokio::time::Instant;

/// The page.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// The page's script.
pub const APP_JS: &str = include_str!("../assets/app.js");
/// The page's style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");

/// How long the server waits to send a close frame, and then for the
/// client's answer, before it drops the connection.
pub const CLOSE_GRACE: Duration = Duration::from_secs(1);

/// How long [`serve`] waits, once told to stop, for connections to finish
/// and WebSocket clients to close.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(3);

/// The shortest timer period (a zero timeout is taken as this).
const MIN_PERIOD: Duration = Duration::from_millis(1);

/// Limits per client and for the server (the defaults are in
/// `docs/protocol.md`, "Limits").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Messages a client may send in one burst (40).
    pub msg_burst: f64,
    /// Messages a second a client may send on average (20).
    pub msg_rate: f64,
    /// Largest message, bytes; a larger one closes the connection with 1009 (16 KiB).
    pub max_message_bytes: usize,
    /// Most WebSocket clients at once; more get HTTP 503 (64).
    pub max_clients: usize,
    /// Most HTTP connections at once, not counting WebSocket clients; more
    /// wait in the listen queue until one closes (128).
    pub max_connections: usize,
    /// An HTTP connection that has not sent a whole request head this long
    /// after it opened, or after its last response, is closed (10 s).
    pub header_read_timeout: Duration,
    /// A WebSocket client from which nothing (no message, no pong to the
    /// server's pings, sent every third of this) came for this long, or to
    /// which one message could not be written for this long, is closed (30 s).
    pub idle_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            msg_burst: 40.0,
            msg_rate: 20.0,
            max_message_bytes: 16 * 1024,
            max_clients: 64,
            max_connections: 128,
            header_read_timeout: Duration::from_secs(10),
            idle_timeout: Duration::from_secs(30),
        }
    }
}

impl Limits {
    /// Check every limit.
    ///
    /// # Errors
    /// The first limit out of range, named.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a finite number > 0, got {v}"))
            }
        };
        pos("msg_burst", self.msg_burst)?;
        pos("msg_rate", self.msg_rate)?;
        let count = |name: &str, v: usize, max: usize| {
            if (1..=max).contains(&v) {
                Ok(())
            } else {
                Err(format!("{name} must be in 1..={max}, got {v}"))
            }
        };
        count("max_message_bytes", self.max_message_bytes, 1 << 30)?;
        count("max_clients", self.max_clients, MAX_SLOTS)?;
        count("max_connections", self.max_connections, MAX_SLOTS)?;
        let dur = |name: &str, v: Duration| {
            if v >= MIN_PERIOD && v <= Duration::from_secs(86_400) {
                Ok(())
            } else {
                Err(format!("{name} must be between 1 ms and 1 day, got {v:?}"))
            }
        };
        dur("header_read_timeout", self.header_read_timeout)?;
        dur("idle_timeout", self.idle_timeout)?;
        Ok(())
    }
}

/// Most clients or connections a limit may allow (a semaphore's permits).
const MAX_SLOTS: usize = 1 << 20;

/// The server's configuration: limits, and who may use it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServerConfig {
    /// Limits.
    pub limits: Limits,
    /// Names accepted in `Host` besides the bound address's own
    /// (`dpend serve --allow-host`).
    pub allow_hosts: Vec<HostName>,
    /// Origins whose pages may open the WebSocket besides the server's own
    /// page (`dpend serve --allow-origin`).
    pub allow_origins: Vec<Origin>,
    /// A lab rig (`dpend serve --params FILE.yml`): the page's model `rig`.
    pub rig: Option<dpend::models::Pendulum>,
    /// The controller each client starts with (`dpend serve --controller
    /// lqr --input elbow --torque-limit 6`); off by default.
    pub control: protocol::ControlSettings,
}

impl From<Limits> for ServerConfig {
    fn from(limits: Limits) -> Self {
        Self {
            limits,
            ..Self::default()
        }
    }
}

/// What the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    config: Arc<ServerConfig>,
    access: Arc<AccessPolicy>,
    /// One permit per WebSocket client slot.
    clients: Arc<Semaphore>,
    slots: usize,
    shutdown: watch::Receiver<bool>,
    // Keeps the channel open when no shutdown sender was given.
    _keep: Option<Arc<watch::Sender<bool>>>,
}

impl Default for AppState {
    fn default() -> Self {
        Self::new(Limits::default())
    }
}

impl AppState {
    /// State with these limits (and no extra hosts or origins).
    pub fn new(limits: Limits) -> Self {
        Self::with_config(limits.into())
    }

    /// State with this configuration. Until [`serve`] binds it to its
    /// listener's address, the `Host` check is that of a server on 127.0.0.1.
    pub fn with_config(config: ServerConfig) -> Self {
        let (tx, rx) = watch::channel(false);
        let slots = config.limits.max_clients.min(MAX_SLOTS);
        Self {
            access: Arc::new(AccessPolicy::new(
                SocketAddr::from(([127, 0, 0, 1], 0)),
                &config.allow_hosts,
                &config.allow_origins,
            )),
            config: Arc::new(config),
            clients: Arc::new(Semaphore::new(slots)),
            slots,
            shutdown: rx,
            _keep: Some(Arc::new(tx)),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ServerConfig {
        &self.config
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.config.limits
    }

    /// Who may use the server.
    pub fn access(&self) -> &AccessPolicy {
        &self.access
    }

    /// WebSocket clients connected now.
    pub fn clients(&self) -> usize {
        self.slots - self.clients.available_permits()
    }

    /// This state for a server listening on `bound`, its clients closed when
    /// `shutdown` turns true.
    fn serving(mut self, bound: SocketAddr, shutdown: watch::Receiver<bool>) -> Self {
        self.access = Arc::new(AccessPolicy::new(
            bound,
            &self.config.allow_hosts,
            &self.config.allow_origins,
        ));
        self.shutdown = shutdown;
        self._keep = None;
        self
    }
}

/// The page of a server with a rig: the model `rig` offered and selected.
fn index_with_rig() -> Response {
    let page = INDEX_HTML.replace(RIG_OPTION_OFF, RIG_OPTION_ON);
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        page,
    )
        .into_response()
}

/// The page's option for the model `rig`, as the page has it (hidden) and
/// as a server with a rig serves it (selected).
const RIG_OPTION_OFF: &str = r#"<option value="rig" hidden disabled>"#;
const RIG_OPTION_ON: &str = r#"<option value="rig" selected>"#;

/// An HTTP error.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// No such page.
    #[error("not found")]
    NotFound,
    /// Too many clients at once.
    #[error("too many clients (at most {0})")]
    TooManyClients(usize),
    /// A `Host` or `Origin` the server does not accept.
    #[error("{0}")]
    Denied(Denied),
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = match &self {
            ApiError::NotFound => StatusCode::NOT_FOUND,
            ApiError::TooManyClients(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Denied(Denied::BadHost(_)) => StatusCode::BAD_REQUEST,
            ApiError::Denied(Denied::Host(_) | Denied::Origin(_)) => StatusCode::FORBIDDEN,
        };
        (
            status,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            self.to_string(),
        )
            .into_response()
    }
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

/// The `Host` of a request: the header, or the authority of an
/// absolute-form request target.
fn host_of(req_headers: &HeaderMap, uri: &axum::http::Uri) -> Option<Vec<u8>> {
    req_headers
        .get(header::HOST)
        .map(|v| v.as_bytes().to_vec())
        .or_else(|| uri.authority().map(|a| a.as_str().as_bytes().to_vec()))
}

async fn check_host(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let host = host_of(req.headers(), req.uri());
    match state.access.check_host(host.as_deref()) {
        Ok(()) => next.run(req).await,
        Err(d) => ApiError::Denied(d).into_response(),
    }
}

/// The router: `GET /` (the page), `/app.js`, `/style.css`, `/ws` (the
/// WebSocket), anything else 404; every request first passes the `Host`
/// check, the WebSocket upgrade also the `Origin` check ([`access`]).
pub fn app(state: AppState) -> Router {
    Router::new()
        .route(
            "/",
            get(|State(state): State<AppState>| async move {
                match state.config.rig {
                    // The page's model `rig`, offered and chosen.
                    Some(_) => index_with_rig().into_response(),
                    None => asset("text/html; charset=utf-8", INDEX_HTML),
                }
            }),
        )
        .route(
            "/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/style.css",
            get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }),
        )
        .route("/ws", get(ws_handler))
        .fallback(|| async { ApiError::NotFound })
        .layer(middleware::from_fn_with_state(state.clone(), check_host))
        .with_state(state)
}

async fn ws_handler(
    State(state): State<AppState>,
    headers: HeaderMap,
    uri: axum::http::Uri,
    ws: WebSocketUpgrade,
) -> Result<Response, ApiError> {
    let host = host_of(&headers, &uri);
    state
        .access
        .check_origin(
            headers.get(header::ORIGIN).map(|v| v.as_bytes()),
            host.as_deref(),
        )
        .map_err(ApiError::Denied)?;
    // Reserve a slot before upgrading; released when the client's task ends.
    let slot = state
        .clients
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError::TooManyClients(state.slots))?;
    let bytes = state.config.limits.max_message_bytes;
    Ok(ws
        .max_message_size(bytes)
        .max_frame_size(bytes)
        .on_upgrade(move |socket| async move {
            let _slot: OwnedSemaphorePermit = slot;
            client(socket, state).await;
        }))
}

/// A token bucket.
struct Bucket {
    tokens: f64,
    burst: f64,
    rate: f64,
    last: Instant,
    last_complaint: Option<Instant>,
}

impl Bucket {
    fn new(l: &Limits) -> Self {
        Self {
            tokens: l.msg_burst,
            burst: l.msg_burst,
            rate: l.msg_rate,
            last: Instant::now(),
            last_complaint: None,
        }
    }

    fn take(&mut self) -> bool {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }

    /// Whether to say so (at most once a second).
    fn complain(&mut self) -> bool {
        let now = Instant::now();
        let due = self
            .last_complaint
            .map_or(true, |t| now.duration_since(t) >= Duration::from_secs(1));
        if due {
            self.last_complaint = Some(now);
        }
        due
    }
}

fn encode(msg: &ServerMsg) -> Message {
    // Serialising these plain structs of finite numbers cannot fail; should
    // it, the client gets an error message instead of a dropped frame.
    let text = serde_json::to_string(msg).unwrap_or_else(|e| {
        format!(r#"{{"type":"error","code":"solver","message":"cannot encode: {e}"}}"#)
    });
    Message::Text(text.into())
}

struct Client {
    sim: Option<Box<Sim>>,
    start: Option<protocol::Scenario>,
    running: bool,
    rig: Option<dpend::models::Pendulum>,
    /// The controller every new run of this client starts with.
    control: protocol::ControlSettings,
}

impl Client {
    fn new(config: &ServerConfig) -> Self {
        Self {
            sim: None,
            start: None,
            running: false,
            rig: config.rig,
            control: config.control,
        }
    }

    fn state(&self) -> Option<ServerMsg> {
        let sim = self.sim.as_ref()?;
        Some(ServerMsg::State {
            scenario: *sim.scenario(),
            running: self.running,
            t: sim.t(),
            control: sim.control_state(),
        })
    }

    /// Act on one decoded command; what to send back.
    fn handle(&mut self, msg: ClientMsg) -> Vec<ServerMsg> {
        let result: Result<bool, Refusal> = match msg {
            ClientMsg::Start(s) => Sim::with_control(s, self.rig, self.control).map(|sim| {
                self.sim = Some(Box::new(sim));
                self.start = Some(s);
                self.running = true;
                true
            }),
            ClientMsg::Reset {} => match self.start {
                Some(s) => Sim::with_control(s, self.rig, self.control).map(|sim| {
                    self.sim = Some(Box::new(sim));
                    true
                }),
                None => Err(no_run()),
            },
            ClientMsg::Control(p) => match self.sim.as_mut() {
                Some(sim) => sim.set_control(sim.control().apply(&p)).map(|()| false),
                None => Err(no_run()),
            },
            ClientMsg::Pause {} | ClientMsg::Resume {} if self.sim.is_none() => Err(no_run()),
            ClientMsg::Pause {} => {
                self.running = false;
                Ok(false)
            }
            ClientMsg::Resume {} => {
                self.running = true;
                Ok(false)
            }
            ClientMsg::Set(p) => match self.sim.as_mut() {
                Some(sim) => sim.set(&p).map(|()| false),
                None => Err(no_run()),
            },
        };
        // A model the controller cannot be designed for switches it off:
        // later runs start with it off too.
        if let Some(sim) = &self.sim {
            self.control = *sim.control();
        }
        match result {
            Err(r) => vec![r.to_msg()],
            Ok(send_frame) => {
                let mut out: Vec<ServerMsg> = self.state().into_iter().collect();
                if send_frame {
                    if let Some(sim) = &self.sim {
                        out.push(ServerMsg::Frame(sim.frame()));
                    }
                }
                out
            }
        }
    }
}

fn no_run() -> Refusal {
    Refusal::new(ErrorCode::NoRun, "no run yet: send a start message first")
}

fn frame_period(sim: Option<&Sim>) -> Duration {
    Duration::from_secs_f64(1.0 / sim.map_or(60.0, |s| s.scenario().fps))
}

/// Completes once `rx` says true (never if its sender is gone).
async fn stopping(rx: &mut watch::Receiver<bool>) {
    loop {
        if *rx.borrow_and_update() {
            return;
        }
        if rx.changed().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}

/// Send one message; false when the client is gone or did not take it
/// within `limit` (its buffers are full: it does not read).
async fn send(socket: &mut WebSocket, msg: Message, limit: Duration) -> bool {
    matches!(
        tokio::time::timeout(limit, socket.send(msg)).await,
        Ok(Ok(()))
    )
}

/// Close with `close`: wait (at most [`CLOSE_GRACE`]) for the frame to go
/// out, and, with `answer`, as long for the client's answer; then drop the
/// connection (the server closes TCP first, RFC 6455, section 7.1.1).
async fn close(mut socket: WebSocket, close: Close, answer: bool) {
    let frame = CloseFrame {
        code: close.code.code(),
        reason: close.reason.into(),
    };
    if send(&mut socket, Message::Close(Some(frame)), CLOSE_GRACE).await && answer {
        finish(socket).await;
    }
}

/// Read (and drop) what still comes until the close handshake is over, at
/// most [`CLOSE_GRACE`]; reading is what sends tungstenite's queued answer to
/// the client's close frame.
async fn finish(mut socket: WebSocket) {
    let _ = tokio::time::timeout(CLOSE_GRACE, async {
        while let Some(Ok(_)) = socket.recv().await {}
    })
    .await;
}

/// The close frame for an error reading a message (`None`: the connection
/// is gone, there is nobody to tell).
fn close_for(e: axum::Error, max_bytes: usize) -> Option<Close> {
    use tungstenite::error::{CapacityError, Error as WsError, ProtocolError};
    let inner = e.into_inner();
    match inner.downcast_ref::<WsError>()? {
        WsError::Capacity(CapacityError::MessageTooLong { size, max_size }) => {
            Some(Close::too_big(*size, (*max_size).min(max_bytes)))
        }
        WsError::Capacity(e) => Some(Close::new(CloseCode::TooBig, e.to_string())),
        WsError::Utf8(e) => Some(Close::new(
            CloseCode::InvalidData,
            format!("text message is not UTF-8: {e}"),
        )),
        WsError::Protocol(ProtocolError::ResetWithoutClosingHandshake) => None,
        WsError::Protocol(p) => Some(Close::new(
            CloseCode::ProtocolError,
            format!("protocol error: {p}"),
        )),
        WsError::AttackAttempt => Some(Close::new(CloseCode::ProtocolError, "protocol error")),
        _ => None,
    }
}

/// One client's session: messages in, frames out, until either side closes,
/// the client is idle for [`Limits::idle_timeout`], or the server shuts down.
async fn client(mut socket: WebSocket, state: AppState) {
    let limits = state.config.limits;
    let idle = limits.idle_timeout.max(MIN_PERIOD);
    let mut shutdown = state.shutdown.clone();
    let mut bucket = Bucket::new(&limits);
    let mut c = Client::new(&state.config);
    let mut period = frame_period(None);
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let ping_every = (idle / 3).max(MIN_PERIOD);
    let mut pinger = tokio::time::interval_at(Instant::now() + ping_every, ping_every);
    pinger.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut heard = Instant::now();
    loop {
        let ticking = c.running && c.sim.is_some();
        // Biased: the socket is polled before the idle deadline, so a pong
        // that has arrived always counts.
        let out: Vec<ServerMsg> = tokio::select! {
            biased;
            () = stopping(&mut shutdown) => {
                return close(socket, Close::new(CloseCode::GoingAway, "the server is shutting down"), true).await;
            }
            msg = socket.recv() => {
                heard = Instant::now();
                match msg {
                    None => return,
                    Some(Err(e)) => {
                        // The stream is unusable after an error: no answer to wait for.
                        if let Some(cl) = close_for(e, limits.max_message_bytes) {
                            close(socket, cl, false).await;
                        }
                        return;
                    }
                    Some(Ok(Message::Close(_))) => return finish(socket).await,
                    Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                    Some(Ok(m)) => {
                        if !bucket.take() {
                            if bucket.complain() {
                                vec![Refusal::new(ErrorCode::RateLimited, format!(
                                    "more than {} messages a second: message dropped",
                                    limits.msg_rate
                                )).to_msg()]
                            } else {
                                continue;
                            }
                        } else {
                            let incoming = match &m {
                                Message::Text(t) => Incoming::Text(t.as_str().as_bytes()),
                                Message::Binary(b) => Incoming::Binary(b),
                                _ => continue,
                            };
                            match protocol::decode(incoming, limits.max_message_bytes) {
                                Ok(cmd) => c.handle(cmd),
                                Err(Rejection::Answer(r)) => vec![r.to_msg()],
                                Err(Rejection::Close(cl)) => return close(socket, cl, true).await,
                            }
                        }
                    }
                }
            },
            // It answers no ping: it will not answer the close frame either.
            () = tokio::time::sleep_until(heard + idle) => {
                return close(socket, Close::new(
                    CloseCode::GoingAway,
                    format!("idle: nothing received (no message, no pong) for {idle:?}"),
                ), false).await;
            }
            _ = pinger.tick() => {
                if !send(&mut socket, Message::Ping(Default::default()), idle).await {
                    return;
                }
                continue;
            }
            _ = ticker.tick(), if ticking => {
                let Some(mut sim) = c.sim.take() else { continue };
                match tokio::task::spawn_blocking(move || {
                    let f = sim.advance();
                    (sim, f)
                }).await {
                    Ok((sim, Ok(frame))) => {
                        c.sim = Some(sim);
                        vec![ServerMsg::Frame(frame)]
                    }
                    Ok((sim, Err(r))) => {
                        c.sim = Some(sim);
                        c.running = false;
                        let mut v = vec![r.to_msg()];
                        v.extend(c.state());
                        v
                    }
                    // The task panicked or was cancelled: the run is lost, the connection is not.
                    Err(e) => {
                        c.running = false;
                        vec![Refusal::new(ErrorCode::Solver, format!("the run failed: {e}")).to_msg()]
                    }
                }
            },
        };
        let p = frame_period(c.sim.as_deref());
        if p != period {
            period = p;
            ticker = tokio::time::interval(period);
            ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        }
        for m in &out {
            // A client that takes nothing for the idle timeout does not read.
            if !send(&mut socket, encode(m), idle).await {
                return;
            }
        }
    }
}

/// Whether an `accept` error concerns only that connection (the listener
/// is fine; take the next one at once).
fn is_connection_error(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::ConnectionRefused
            | std::io::ErrorKind::ConnectionAborted
            | std::io::ErrorKind::ConnectionReset
    )
}

fn permits(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Serve [`app`] on `listener` until `shutdown` completes; then the
/// WebSocket clients are closed (1001), and the server returns once every
/// connection is done or after [`SHUTDOWN_GRACE`].
///
/// Each connection is served by hyper's HTTP/1 with the
/// [`Limits::header_read_timeout`]; at most [`Limits::max_connections`] HTTP
/// connections are served at once (more wait in the listen queue), and the
/// `Host` check is that of the listener's address ([`AccessPolicy::new`]).
///
/// # Errors
/// Limits out of range ([`Limits::validate`]) as
/// [`std::io::ErrorKind::InvalidInput`]; the listener's address cannot be
/// read. Errors accepting a connection are not returned: the server waits a
/// second (too many open files) and goes on.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let limits = state.config.limits;
    limits
        .validate()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let bound = listener.local_addr()?;
    let (tx, rx) = watch::channel(false);
    let state = state.serving(bound, rx.clone());
    let router = app(state.clone());
    let conns = Arc::new(Semaphore::new(limits.max_connections));
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let permit = tokio::select! {
            biased;
            () = &mut shutdown => break,
            p = conns.clone().acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => break,
            },
        };
        let stream = tokio::select! {
            biased;
            () = &mut shutdown => break,
            r = listener.accept() => match r {
                Ok((stream, _)) => stream,
                Err(e) if is_connection_error(&e) => continue,
                // Most likely out of file descriptors: let some close.
                Err(_) => {
                    tokio::select! {
                        () = &mut shutdown => break,
                        () = tokio::time::sleep(Duration::from_secs(1)) => continue,
                    }
                }
            },
        };
        let service = TowerToHyperService::new(router.clone());
        let mut stop = rx.clone();
        tokio::spawn(async move {
            let _permit = permit;
            let mut http = hyper::server::conn::http1::Builder::new();
            http.timer(TokioTimer::new())
                .header_read_timeout(limits.header_read_timeout);
            let mut conn = std::pin::pin!(http
                .serve_connection(TokioIo::new(stream), service)
                .with_upgrades());
            tokio::select! {
                _ = conn.as_mut() => return,
                () = stopping(&mut stop) => conn.as_mut().graceful_shutdown(),
            }
            let _ = conn.await;
        });
    }
    drop(listener);
    let _ = tx.send(true);
    let _ = tokio::time::timeout(SHUTDOWN_GRACE, async {
        let _ = conns.acquire_many(permits(limits.max_connections)).await;
        let _ = state.clients.acquire_many(permits(state.slots)).await;
    })
    .await;
    Ok(())
}

/// The warning to print when binding to `addr`: `None` on a loopback address.
pub fn bind_warning(addr: &SocketAddr) -> Option<String> {
    let loopback = match addr.ip() {
        IpAddr::V4(ip) => ip.is_loopback(),
        IpAddr::V6(ip) => ip.is_loopback(),
    };
    (!loopback).then(|| {
        format!(
            "warning: listening on {addr}, which is not a loopback address: anyone who can reach \
             this machine can open the page and run simulations on it (there is no authentication)"
        )
    })
}

/// Wait for Ctrl-C (SIGINT), or forever if it cannot be watched.
pub async fn ctrl_c() {
    if tokio::signal::ctrl_c().await.is_err() {
        std::future::pending::<()>().await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_has_no_warning() {
        assert!(bind_warning(&"127.0.0.1:1".parse().expect("addr")).is_none());
        assert!(bind_warning(&"[::1]:1".parse().expect("addr")).is_none());
        assert!(bind_warning(&"0.0.0.0:1".parse().expect("addr")).is_some());
    }

    #[test]
    fn client_answers_every_message() {
        let mut c = Client::new(&ServerConfig::default());
        let mut handle =
            |text: &str| match protocol::decode(Incoming::Text(text.as_bytes()), 16 * 1024) {
                Ok(cmd) => c.handle(cmd),
                Err(Rejection::Answer(r)) => vec![r.to_msg()],
                Err(Rejection::Close(cl)) => panic!("closed: {cl:?}"),
            };
        let out = handle(r#"{"type":"pause"}"#);
        assert!(matches!(
            out[0],
            ServerMsg::Error {
                code: ErrorCode::NoRun,
                ..
            }
        ));
        let out = handle(r#"{"type":"start","n":2}"#);
        assert!(matches!(out[0], ServerMsg::State { running: true, .. }));
        assert!(matches!(out[1], ServerMsg::Frame(_)));
        let out = handle("{nope");
        assert!(matches!(
            out[0],
            ServerMsg::Error {
                code: ErrorCode::Malformed,
                ..
            }
        ));
        let out = handle(r#"{"type":"start","n":100000}"#);
        assert!(matches!(
            out[0],
            ServerMsg::Error {
                code: ErrorCode::TooMany,
                ..
            }
        ));
    }
}
