//! The WebSocket message protocol (`docs/protocol.md`): what the page sends,
//! what the server answers, and the checks every client message passes.
//!
//! Messages are JSON text frames with a `type` tag. Unknown fields, unknown
//! types, malformed JSON, non-finite or out-of-range numbers and too many
//! pendulums are answered with an [`ServerMsg::Error`] naming the field; the
//! connection stays open. A message over the size limit, or a text frame that
//! is not UTF-8, closes the connection with a [`CloseCode`].
//!
//! [`decode`] is the whole check of one incoming message, with no state and
//! no I/O: bytes in, a command or a [`Rejection`] out.

use serde::{Deserialize, Serialize};

/// Most pendulums one client may run.
pub const MAX_PENDULUMS: usize = 500;

/// Which model the pendulums follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Point masses on massless rods.
    #[default]
    PointMass,
    /// Uniform rods (the compound pendulum).
    Rods,
    /// The lab rig the server was started with (`dpend serve --params
    /// FILE.yml`): its masses, lengths, inertias about the joints, motor
    /// rotors and gravity. The scenario's `m1`, `m2`, `l1`, `l2`, `g` are then
    /// the rig's (the `state` message shows them; values sent are ignored);
    /// `b1`, `b2` still add viscous damping. A server without a rig refuses
    /// it.
    Rig,
}

/// A scenario: the pendulum, its start, how many copies and how fast.
///
/// Angles in radians (0 hangs down), angular velocities in rad/s, SI units
/// elsewhere. Every field is optional in a `start` message (defaults below).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// `point-mass`, `rods` or `rig` (`point-mass`).
    pub model: Model,
    /// Mass of link 1, kg (1).
    pub m1: f64,
    /// Mass of link 2, kg (1).
    pub m2: f64,
    /// Length of link 1, m (1).
    pub l1: f64,
    /// Length of link 2, m (1).
    pub l2: f64,
    /// Gravity, m/s² (9.81).
    pub g: f64,
    /// Viscous damping at the shoulder, N m s/rad (0).
    pub b1: f64,
    /// Viscous damping at the elbow, N m s/rad (0).
    pub b2: f64,
    /// Start angle of link 1, rad (2.0).
    pub theta1: f64,
    /// Start angle of link 2, rad (2.5).
    pub theta2: f64,
    /// Start angular velocity of link 1, rad/s (0).
    pub omega1: f64,
    /// Start angular velocity of link 2, rad/s (0).
    pub omega2: f64,
    /// Number of pendulums, 1..=500 (1).
    pub n: usize,
    /// Pendulum `i` starts with `theta2 + i * spread`, rad (1e-6).
    pub spread: f64,
    /// Simulated seconds per wall-clock second (1).
    pub speed: f64,
    /// Frames per second the server sends (60).
    pub fps: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            model: Model::PointMass,
            m1: 1.0,
            m2: 1.0,
            l1: 1.0,
            l2: 1.0,
            g: 9.81,
            b1: 0.0,
            b2: 0.0,
            theta1: 2.0,
            theta2: 2.5,
            omega1: 0.0,
            omega2: 0.0,
            n: 1,
            spread: 1e-6,
            speed: 1.0,
            fps: 60.0,
        }
    }
}

/// Parameters a `set` message may change while the run goes on (the start
/// stays as it was; the motion continues from the current angles and
/// angular velocities).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SetParams {
    /// See [`Scenario::model`].
    pub model: Option<Model>,
    /// See [`Scenario::m1`].
    pub m1: Option<f64>,
    /// See [`Scenario::m2`].
    pub m2: Option<f64>,
    /// See [`Scenario::l1`].
    pub l1: Option<f64>,
    /// See [`Scenario::l2`].
    pub l2: Option<f64>,
    /// See [`Scenario::g`].
    pub g: Option<f64>,
    /// See [`Scenario::b1`].
    pub b1: Option<f64>,
    /// See [`Scenario::b2`].
    pub b2: Option<f64>,
    /// See [`Scenario::speed`].
    pub speed: Option<f64>,
    /// See [`Scenario::fps`].
    pub fps: Option<f64>,
}

impl SetParams {
    /// `s` with these changes applied.
    pub fn apply(&self, mut s: Scenario) -> Scenario {
        macro_rules! take {
            ($($f:ident),*) => { $( if let Some(v) = self.$f { s.$f = v; } )* };
        }
        take!(model, m1, m2, l1, l2, g, b1, b2, speed, fps);
        s
    }

    /// Does it change the physics (anything but speed and fps)?
    pub fn changes_physics(&self) -> bool {
        self.model.is_some()
            || [self.m1, self.m2, self.l1, self.l2, self.g, self.b1, self.b2]
                .iter()
                .any(Option::is_some)
    }
}

/// Most torque limit a `control` message may set, N m.
pub const MAX_TORQUE_LIMIT: f64 = 1000.0;

/// Whether a controller drives the pendulums.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    /// No controller: the pendulums swing freely.
    #[default]
    Off,
    /// LQR about up-up (both links upright), designed for the run's model.
    Lqr,
    /// Energy swing-up of the acrobot (input `elbow`) or the pendubot
    /// (`shoulder`), handing over to the LQR near the top
    /// (`dpend_control::SwingUp` with the public platform's gains).
    Swingup,
}

/// Which joints the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlInput {
    /// The shoulder alone (a pendubot).
    Shoulder,
    /// The elbow alone (an acrobot).
    Elbow,
    /// Both joints.
    #[default]
    Both,
}

/// The controller a client asked for: what `control` messages set and the
/// `state` message reports (its `control` object).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlSettings {
    /// `off`, `lqr` or `swingup` (`off`).
    pub mode: ControlMode,
    /// `shoulder`, `elbow` or `both` (`both`).
    pub input: ControlInput,
    /// Torque limit of each driven joint, N m, in (0, 1000]; `None` (JSON
    /// `null`): no limit (the default).
    pub limit: Option<f64>,
}

impl ControlSettings {
    /// Check the torque limit.
    ///
    /// # Errors
    /// An [`ErrorCode::Invalid`] refusal naming `limit`.
    pub fn validate(&self) -> Result<(), Refusal> {
        match self.limit {
            None => Ok(()),
            Some(l) => range("limit", l, 0.0, MAX_TORQUE_LIMIT, true).map_err(|mut r| {
                r.message.push_str(" (N m; null for no limit)");
                r
            }),
        }
    }

    /// `self` with the changes of `p`.
    pub fn apply(&self, p: &ControlParams) -> Self {
        Self {
            mode: p.mode.unwrap_or(self.mode),
            input: p.input.unwrap_or(self.input),
            limit: p.limit.unwrap_or(self.limit),
        }
    }
}

/// A `control` message: the fields sent change the client's controller,
/// the others stay as they are.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlParams {
    /// See [`ControlSettings::mode`].
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "mode")]
    pub mode: Option<ControlMode>,
    /// See [`ControlSettings::input`].
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "input")]
    pub input: Option<ControlInput>,
    /// See [`ControlSettings::limit`]: absent keeps the limit, `null`
    /// removes it, a number sets it.
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "limit")]
    pub limit: Option<Option<f64>>,
}

/// One of the names of `table`, or an error naming `field` and the names
/// allowed (serde's own message for an unknown variant names neither).
fn one_of<'de, D: serde::Deserializer<'de>, T: Copy>(
    d: D,
    field: &str,
    table: &[(&str, T)],
) -> Result<Option<T>, D::Error> {
    let v = serde_json::Value::deserialize(d)?;
    let found = v
        .as_str()
        .and_then(|s| table.iter().find(|(name, _)| *name == s));
    match found {
        Some((_, t)) => Ok(Some(*t)),
        None => {
            let names: Vec<String> = table.iter().map(|(n, _)| format!("\"{n}\"")).collect();
            Err(serde::de::Error::custom(format!(
                "field `{field}` must be one of {}, got {v}",
                names.join(", ")
            )))
        }
    }
}

fn mode<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<ControlMode>, D::Error> {
    one_of(
        d,
        "mode",
        &[
            ("off", ControlMode::Off),
            ("lqr", ControlMode::Lqr),
            ("swingup", ControlMode::Swingup),
        ],
    )
}

fn input<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<ControlInput>, D::Error> {
    one_of(
        d,
        "input",
        &[
            ("shoulder", ControlInput::Shoulder),
            ("elbow", ControlInput::Elbow),
            ("both", ControlInput::Both),
        ],
    )
}

/// The limit: present as `null` (no limit) or a number.
fn limit<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Option<f64>>, D::Error> {
    match serde_json::Value::deserialize(d)? {
        serde_json::Value::Null => Ok(Some(None)),
        serde_json::Value::Number(n) if n.as_f64().is_some() => Ok(Some(n.as_f64())),
        v => Err(serde::de::Error::custom(format!(
            "field `limit` must be a number of N m in (0, {MAX_TORQUE_LIMIT}] or null (no \
             limit), got {v}"
        ))),
    }
}

/// The controller as the `state` message reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlState {
    /// Mode, input and limit.
    #[serde(flatten)]
    pub settings: ControlSettings,
    /// The controller's sample rate, Hz (its torque is held between samples).
    pub rate: f64,
    /// Why the controller was switched off when the model changed (a
    /// `start`, `reset` or `set` for which the design failed); absent
    /// otherwise.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub off_because: Option<String>,
}

/// A message from the page.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ClientMsg {
    /// Start (or restart) a run of this scenario at t = 0, running.
    Start(Scenario),
    /// Stop sending frames; the simulated clock stops.
    Pause {},
    /// Go on after `pause`.
    Resume {},
    /// Back to the start of the last `start` at t = 0 (running state unchanged).
    Reset {},
    /// Change parameters of the current run.
    Set(SetParams),
    /// Switch the controller (on for this run and the runs after it).
    Control(ControlParams),
}

/// Error codes of [`ServerMsg::Error`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not JSON, not an object, unknown `type`, unknown field, wrong type,
    /// or a number JSON cannot hold in an f64 (such as `1e400`).
    Malformed,
    /// A value out of its range (NaN and infinities included).
    Invalid,
    /// Too many pendulums.
    TooMany,
    /// More messages than the per-client rate allows; the message was dropped.
    RateLimited,
    /// A command that needs a run (`pause`, `resume`, `reset`, `set`) before any `start`.
    NoRun,
    /// The integrator failed (the run is paused).
    Solver,
    /// A binary frame (only text frames are understood).
    Binary,
    /// The controller cannot be designed for the run's model (such as an
    /// input that cannot stabilise it); the controller is unchanged.
    Design,
}

/// A message from the server.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ServerMsg {
    /// The run's current scenario and whether it is running: the answer to
    /// every accepted command.
    State {
        /// The scenario (after `set`, with the changes).
        scenario: Scenario,
        /// Frames are being sent.
        running: bool,
        /// Simulated time, s.
        t: f64,
        /// The controller.
        control: ControlState,
    },
    /// One frame.
    Frame(Frame),
    /// A message was refused (the connection stays open).
    Error {
        /// What kind of problem.
        code: ErrorCode,
        /// The field at fault, where there is one.
        #[serde(skip_serializing_if = "Option::is_none")]
        field: Option<String>,
        /// For people.
        message: String,
    },
}

/// One frame of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Frame {
    /// Simulated time, s.
    pub t: f64,
    /// Frame number since the start (0 is the start itself).
    pub frame: u64,
    /// Bob positions, m, 4 numbers per pendulum: elbow x, y, tip x, y
    /// (y up, pivot at the origin), rounded to 0.1 mm.
    pub bobs: Vec<f64>,
    /// Total energy of each pendulum, J (full precision).
    pub energy: Vec<f64>,
    /// `(θ1, θ2, ω1, ω2)` of pendulum 0 (full precision; for the CSV).
    pub state: [f64; 4],
    /// Poincaré points found since the last frame: `[pendulum, θ1, ω1]` at
    /// each crossing of θ2 = 0 (mod 2π) with ω2 > 0, θ1 wrapped into (−π, π].
    pub poincare: Vec<[f64; 3]>,
    /// The joint torques `[τ1, τ2]` acting on pendulum 0 (held since the
    /// controller's last sample, clipped to the limit), N m; zero with the
    /// controller off.
    pub torque: [f64; 2],
    /// Which law drives pendulum 0: `off`, `lqr` or `swing-up` (the
    /// swing-up's LQR, once it has taken over, is `lqr`).
    pub law: &'static str,
    /// How far pendulum 0 is from upright: the larger of |θ1 − π| and
    /// |θ2 − π|, wrapped into [0, π], rad.
    pub upright: f64,
}

/// A refused message: the error sent back.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// The code.
    pub code: ErrorCode,
    /// The field.
    pub field: Option<String>,
    /// The explanation.
    pub message: String,
}

impl Refusal {
    /// A refusal without a field.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            field: None,
            message: message.into(),
        }
    }

    /// The error message to send.
    pub fn to_msg(&self) -> ServerMsg {
        ServerMsg::Error {
            code: self.code,
            field: self.field.clone(),
            message: self.message.clone(),
        }
    }
}

/// WebSocket close codes the server sends (RFC 6455, section 7.4.1; the table
/// in `docs/protocol.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum CloseCode {
    /// 1001: the server is shutting down, or the client neither sent nor read
    /// anything (pongs included) for the idle timeout.
    GoingAway = 1001,
    /// 1002: a frame that breaks RFC 6455 (not masked, reserved bits set, an
    /// unknown opcode, a fragmented or oversized control frame, a continuation
    /// without a start).
    ProtocolError = 1002,
    /// 1007: a text message that is not valid UTF-8.
    InvalidData = 1007,
    /// 1009: a message larger than the limit (16 KiB).
    TooBig = 1009,
}

impl CloseCode {
    /// Every code the server sends.
    pub const ALL: [CloseCode; 4] = [
        CloseCode::GoingAway,
        CloseCode::ProtocolError,
        CloseCode::InvalidData,
        CloseCode::TooBig,
    ];

    /// The number on the wire.
    pub const fn code(self) -> u16 {
        self as u16
    }
}

/// Most bytes of a close frame's reason (125 bytes of payload less the code).
pub const MAX_CLOSE_REASON: usize = 123;

/// A close frame to send: the code and a reason for people (at most
/// [`MAX_CLOSE_REASON`] bytes, cut at a character boundary).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Close {
    /// The code.
    pub code: CloseCode,
    /// Why.
    pub reason: String,
}

impl Close {
    /// A close frame; `reason` is cut to [`MAX_CLOSE_REASON`] bytes.
    pub fn new(code: CloseCode, reason: impl Into<String>) -> Self {
        let mut reason = reason.into();
        if reason.len() > MAX_CLOSE_REASON {
            let mut end = MAX_CLOSE_REASON;
            while !reason.is_char_boundary(end) {
                end -= 1;
            }
            reason.truncate(end);
        }
        Self { code, reason }
    }

    /// The close frame for a message of `size` bytes over the limit `max`.
    pub fn too_big(size: usize, max: usize) -> Self {
        Self::new(
            CloseCode::TooBig,
            format!("message too big: {size} bytes, at most {max}"),
        )
    }
}

/// Why an incoming message is not acted on.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// Answer with this error message; the connection stays open.
    Answer(Refusal),
    /// Close the connection with this frame.
    Close(Close),
}

/// One incoming data message, as it came off the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Incoming<'a> {
    /// A text message (its bytes, not yet known to be UTF-8).
    Text(&'a [u8]),
    /// A binary message.
    Binary(&'a [u8]),
}

/// Check one incoming message completely: size, encoding, JSON, and every
/// value against its range (the checks that need no run: `no_run` and the
/// rate limit are the session's).
///
/// Never panics. Every rejection is one of those `docs/protocol.md` lists:
/// over `max_bytes` closes with [`CloseCode::TooBig`]; a text message that
/// is not UTF-8 closes with [`CloseCode::InvalidData`]; a binary message, bad
/// JSON or a bad value is answered ([`ErrorCode::Binary`],
/// [`ErrorCode::Malformed`], [`ErrorCode::Invalid`], [`ErrorCode::TooMany`])
/// and the connection stays open.
///
/// # Errors
/// The [`Rejection`].
pub fn decode(msg: Incoming<'_>, max_bytes: usize) -> Result<ClientMsg, Rejection> {
    let bytes = match msg {
        Incoming::Text(b) | Incoming::Binary(b) => b,
    };
    if bytes.len() > max_bytes {
        return Err(Rejection::Close(Close::too_big(bytes.len(), max_bytes)));
    }
    let Incoming::Text(bytes) = msg else {
        return Err(Rejection::Answer(Refusal::new(
            ErrorCode::Binary,
            "only text frames with JSON are understood",
        )));
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Rejection::Close(Close::new(
            CloseCode::InvalidData,
            format!("text message is not UTF-8: {e}"),
        ))
    })?;
    let cmd = parse(text).map_err(Rejection::Answer)?;
    match &cmd {
        ClientMsg::Start(s) => s.validate(),
        // Every range is independent of the others, so the changed values
        // can be checked against the defaults.
        ClientMsg::Set(p) => p.apply(Scenario::default()).validate(),
        ClientMsg::Control(p) => ControlSettings::default().apply(p).validate(),
        ClientMsg::Pause {} | ClientMsg::Resume {} | ClientMsg::Reset {} => Ok(()),
    }
    .map_err(Rejection::Answer)?;
    Ok(cmd)
}

/// Parse one text message.
///
/// # Errors
/// A [`ErrorCode::Malformed`] refusal naming the field serde complained
/// about, where it names one.
pub fn parse(text: &str) -> Result<ClientMsg, Refusal> {
    serde_json::from_str(text).map_err(|e| {
        let message = e.to_string();
        Refusal {
            code: ErrorCode::Malformed,
            field: field_in(&message),
            message,
        }
    })
}

/// The field a serde message names in backticks after "field" (unknown
/// field `x`, missing field `x`), if any.
fn field_in(message: &str) -> Option<String> {
    let at = message.find("field `")? + "field `".len();
    let rest = &message[at..];
    Some(rest[..rest.find('`')?].to_owned())
}

fn range(field: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), Refusal> {
    let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
    if ok {
        Ok(())
    } else {
        let (b, lo_s) = if lo_open { ('(', lo) } else { ('[', lo) };
        Err(Refusal {
            code: ErrorCode::Invalid,
            field: Some(field.to_owned()),
            message: format!("{field} must be a finite number in {b}{lo_s}, {hi}], got {v}"),
        })
    }
}

impl Scenario {
    /// Check every value against its range.
    ///
    /// Ranges: masses (0, 1000] kg; lengths [0.01, 100] m; g [0, 100];
    /// damping [0, 100]; angles |θ| ≤ 1000 rad; |ω| ≤ 100 rad/s; n 1..=500;
    /// spread [0, 0.1] rad; speed [0.01, 16]; fps [1, 120].
    ///
    /// # Errors
    /// The first value out of range, named.
    pub fn validate(&self) -> Result<(), Refusal> {
        range("m1", self.m1, 0.0, 1000.0, true)?;
        range("m2", self.m2, 0.0, 1000.0, true)?;
        range("l1", self.l1, 0.01, 100.0, false)?;
        range("l2", self.l2, 0.01, 100.0, false)?;
        range("g", self.g, 0.0, 100.0, false)?;
        range("b1", self.b1, 0.0, 100.0, false)?;
        range("b2", self.b2, 0.0, 100.0, false)?;
        range("theta1", self.theta1, -1000.0, 1000.0, false)?;
        range("theta2", self.theta2, -1000.0, 1000.0, false)?;
        range("omega1", self.omega1, -100.0, 100.0, false)?;
        range("omega2", self.omega2, -100.0, 100.0, false)?;
        if self.n == 0 || self.n > MAX_PENDULUMS {
            return Err(Refusal {
                code: if self.n == 0 {
                    ErrorCode::Invalid
                } else {
                    ErrorCode::TooMany
                },
                field: Some("n".into()),
                message: format!(
                    "n must be between 1 and {MAX_PENDULUMS} pendulums, got {}",
                    self.n
                ),
            });
        }
        range("spread", self.spread, 0.0, 0.1, false)?;
        range("speed", self.speed, 0.01, 16.0, false)?;
        range("fps", self.fps, 1.0, 120.0, false)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_with_defaults_and_fields() {
        let m = parse(r#"{"type":"start","n":3,"theta1":1.5}"#).expect("valid");
        let ClientMsg::Start(s) = m else {
            panic!("not a start")
        };
        assert_eq!((s.n, s.theta1, s.m1), (3, 1.5, 1.0));
        assert_eq!(parse(r#"{"type":"pause"}"#), Ok(ClientMsg::Pause {}));
    }

    #[test]
    fn unknown_fields_are_named() {
        let e = parse(r#"{"type":"start","mass":3}"#).expect_err("unknown");
        assert_eq!(e.field.as_deref(), Some("mass"));
        let e = parse(r#"{"type":"pause","x":1}"#).expect_err("unknown");
        assert_eq!(e.code, ErrorCode::Malformed);
        let e = parse(r#"{"type":"set","speed":1,"theta1":2}"#).expect_err("unknown");
        assert_eq!(e.field.as_deref(), Some("theta1"));
    }

    #[test]
    fn huge_numbers_and_ranges() {
        assert!(parse(r#"{"type":"start","m1":1e400}"#).is_err());
        assert!(parse(r#"{"type":"start","m1":NaN}"#).is_err());
        let s = Scenario {
            n: 501,
            ..Scenario::default()
        };
        assert_eq!(s.validate().expect_err("too many").code, ErrorCode::TooMany);
        let s = Scenario {
            l2: -1.0,
            ..Scenario::default()
        };
        assert_eq!(s.validate().expect_err("bad").field.as_deref(), Some("l2"));
        assert!(Scenario::default().validate().is_ok());
    }
}
