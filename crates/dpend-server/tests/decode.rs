//! `protocol::decode` under random input: random bytes and random JSON-ish
//! messages never panic it, and every rejection is one that
//! `docs/protocol.md` documents (an error code of its table, or a close code
//! of its table); in-range scenarios are accepted as sent.

use dpend_server::protocol::{
    decode, ClientMsg, CloseCode, ControlSettings, Incoming, Rejection, Scenario, MAX_CLOSE_REASON,
};
use proptest::prelude::*;
use std::sync::OnceLock;

const DOC: &str = include_str!("../../../docs/protocol.md");
const MAX: usize = 16 * 1024;

/// The `code` column of the error table: rows "| `name` | ...".
fn documented_error_codes() -> Vec<String> {
    let section = DOC
        .split("### Error codes")
        .nth(1)
        .expect("docs/protocol.md has an \"### Error codes\" section");
    let section = section.split("\n#").next().unwrap_or(section);
    section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_owned)
        .collect()
}

/// The close-code table: rows "| 1009 | ...".
fn documented_close_codes() -> Vec<u16> {
    let section = DOC
        .split("### Close codes")
        .nth(1)
        .expect("docs/protocol.md has a \"### Close codes\" section");
    let section = section.split("\n#").next().unwrap_or(section);
    section
        .lines()
        .filter_map(|l| l.strip_prefix("| "))
        .filter_map(|l| l.split(' ').next()?.parse().ok())
        .collect()
}

#[test]
fn the_tables_are_found_and_match_the_code() {
    let errors = documented_error_codes();
    for code in [
        "malformed",
        "invalid",
        "too_many",
        "rate_limited",
        "no_run",
        "solver",
        "binary",
        "design",
    ] {
        assert!(errors.iter().any(|e| e == code), "{code} not in {errors:?}");
    }
    let closes = documented_close_codes();
    let ours: Vec<u16> = CloseCode::ALL.iter().map(|c| c.code()).collect();
    let mut sorted = closes.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, ours, "the close-code table and CloseCode differ");
}

/// Check what `decode` made of `msg`; panics on anything undocumented.
fn check(msg: Incoming<'_>, max: usize) {
    static TABLES: OnceLock<(Vec<String>, Vec<u16>)> = OnceLock::new();
    let (errors, closes) =
        TABLES.get_or_init(|| (documented_error_codes(), documented_close_codes()));
    let (bytes, text) = match msg {
        Incoming::Text(b) => (b, true),
        Incoming::Binary(b) => (b, false),
    };
    match decode(msg, max) {
        Ok(ClientMsg::Start(s)) => {
            assert!(bytes.len() <= max && text);
            assert!(s.validate().is_ok(), "accepted an invalid start: {s:?}");
        }
        Ok(ClientMsg::Set(p)) => {
            assert!(bytes.len() <= max && text);
            assert!(p.apply(Scenario::default()).validate().is_ok());
        }
        Ok(ClientMsg::Control(p)) => {
            assert!(bytes.len() <= max && text);
            assert!(ControlSettings::default().apply(&p).validate().is_ok());
        }
        Ok(_) => assert!(bytes.len() <= max && text),
        Err(Rejection::Answer(r)) => {
            let code = serde_json::to_value(r.code).expect("code");
            let code = code.as_str().expect("a string");
            assert!(errors.iter().any(|e| e == code), "undocumented {code}");
            assert!(!r.message.is_empty());
            assert!(
                r.field.as_deref().map_or(true, |f| r.message.contains(f)),
                "{r:?}"
            );
            if !text {
                assert_eq!(code, "binary");
            }
        }
        Err(Rejection::Close(c)) => {
            assert!(closes.contains(&c.code.code()), "undocumented {:?}", c.code);
            assert!(c.reason.len() <= MAX_CLOSE_REASON, "{}", c.reason);
            if bytes.len() > max {
                assert_eq!(c.code, CloseCode::TooBig);
            } else {
                assert!(text && std::str::from_utf8(bytes).is_err());
                assert_eq!(c.code, CloseCode::InvalidData);
            }
        }
    }
}

const FIELDS: &[&str] = &[
    "model", "m1", "m2", "l1", "l2", "g", "b1", "b2", "theta1", "theta2", "omega1", "omega2", "n",
    "spread", "speed", "fps", "type", "pad", "", "M1", "mode", "input", "limit",
];
const TYPES: &[&str] = &[
    "start", "pause", "resume", "reset", "set", "Start", "jump", "", "stop", "control",
];

fn json_string() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(TYPES).prop_map(str::to_owned),
        prop::sample::select(
            &[
                "point-mass",
                "rods",
                "lqr",
                "swingup",
                "elbow",
                "POINT-MASS",
                "\\u0000",
                "\\ud800",
                "é"
            ][..]
        )
        .prop_map(str::to_owned),
        "[a-z\\-]{0,12}",
    ]
    .prop_map(|s| format!("\"{s}\""))
}

fn json_value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1.0e4..1.0e4f64).prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        prop::sample::select(
            &[
                "1e400", "-1e400", "NaN", "Infinity", "-0", "0.0", "1e-400", "true", "false",
                "null", "01", "1.", ".5", "+1", "1e", "500", "501", "0",
            ][..]
        )
        .prop_map(str::to_owned),
        json_string(),
    ];
    leaf.prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(","))),
            prop::collection::vec((prop::sample::select(FIELDS), inner), 0..4).prop_map(|kv| {
                let body: Vec<String> = kv.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
                format!("{{{}}}", body.join(","))
            }),
        ]
    })
}

/// A message: an object with a `type` (mostly) and fields, sometimes broken.
fn json_message() -> impl Strategy<Value = String> {
    let fields = prop::collection::vec((prop::sample::select(FIELDS), json_value()), 0..6);
    let obj = (
        prop::option::weighted(0.9, prop::sample::select(TYPES)),
        fields,
    )
        .prop_map(|(ty, fields)| {
            let mut parts: Vec<String> = ty
                .map(|t| format!("\"type\":\"{t}\""))
                .into_iter()
                .collect();
            parts.extend(fields.iter().map(|(k, v)| format!("\"{k}\":{v}")));
            format!("{{{}}}", parts.join(","))
        });
    // Broken: cut short, or a byte changed.
    (obj, 0..4u8, any::<prop::sample::Index>(), any::<u8>()).prop_map(|(s, how, at, b)| {
        let mut bytes = s.into_bytes();
        let i = at.index(bytes.len().max(1));
        match how {
            0 => bytes.truncate(i),
            1 if !bytes.is_empty() => bytes[i] = b,
            _ => {}
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..512), max in 0usize..600) {
        check(Incoming::Text(&bytes), max);
        check(Incoming::Binary(&bytes), max);
        check(Incoming::Text(&bytes), MAX);
    }

    #[test]
    fn random_json(msg in json_message(), max in prop_oneof![Just(MAX), 0usize..200]) {
        check(Incoming::Text(msg.as_bytes()), max);
        check(Incoming::Binary(msg.as_bytes()), max);
    }

    #[test]
    fn in_range_starts_are_accepted_as_sent(
        rods in any::<bool>(),
        m in (1e-3..1000.0f64, 1e-3..1000.0f64),
        l in (0.01..100.0f64, 0.01..100.0f64),
        g in 0.0..100.0f64,
        b in (0.0..100.0f64, 0.0..100.0f64),
        th in (-1000.0..1000.0f64, -1000.0..1000.0f64),
        om in (-100.0..100.0f64, -100.0..100.0f64),
        n in 1usize..=500,
        spread in 0.0..0.1f64,
        speed in 0.01..16.0f64,
        fps in 1.0..120.0f64,
    ) {
        let model = if rods { "rods" } else { "point-mass" };
        let text = format!(
            r#"{{"type":"start","model":"{model}","m1":{:?},"m2":{:?},"l1":{:?},"l2":{:?},"g":{g:?},"b1":{:?},"b2":{:?},"theta1":{:?},"theta2":{:?},"omega1":{:?},"omega2":{:?},"n":{n},"spread":{spread:?},"speed":{speed:?},"fps":{fps:?}}}"#,
            m.0, m.1, l.0, l.1, b.0, b.1, th.0, th.1, om.0, om.1
        );
        let Ok(ClientMsg::Start(s)) = decode(Incoming::Text(text.as_bytes()), MAX) else {
            panic!("refused: {text}")
        };
        prop_assert_eq!((s.m1, s.m2, s.l1, s.l2, s.g), (m.0, m.1, l.0, l.1, g));
        prop_assert_eq!((s.theta1, s.theta2, s.omega1, s.omega2), (th.0, th.1, om.0, om.1));
        prop_assert_eq!((s.n, s.spread, s.speed, s.fps), (n, spread, speed, fps));
    }

    #[test]
    fn one_value_out_of_range_is_named(
        which in 0usize..9,
        low in any::<bool>(),
        by in 1e-6..1e6f64,
        set in any::<bool>(),
    ) {
        // (field, lowest, highest) from the table in docs/protocol.md.
        let (field, lo, hi) = [
            ("m1", 0.0, 1000.0), ("l2", 0.01, 100.0), ("g", 0.0, 100.0),
            ("b1", 0.0, 100.0), ("theta2", -1000.0, 1000.0), ("omega1", -100.0, 100.0),
            ("spread", 0.0, 0.1), ("speed", 0.01, 16.0), ("fps", 1.0, 120.0),
        ][which];
        let set = set && ["m1", "l2", "g", "b1", "speed", "fps"].contains(&field);
        let v = if low { lo - by } else { hi + by };
        let ty = if set { "set" } else { "start" };
        let text = format!(r#"{{"type":"{ty}","{field}":{v:?}}}"#);
        match decode(Incoming::Text(text.as_bytes()), MAX) {
            Err(Rejection::Answer(r)) => {
                prop_assert_eq!(serde_json::to_value(r.code).expect("code"), "invalid");
                prop_assert_eq!(r.field.as_deref(), Some(field));
            }
            other => panic!("{text}: {other:?}"),
        }
        // And in range is fine.
        let text = format!(r#"{{"type":"{ty}","{field}":{:?}}}"#, (lo + hi) / 2.0);
        prop_assert!(decode(Incoming::Text(text.as_bytes()), MAX).is_ok(), "{}", text);
    }
}
