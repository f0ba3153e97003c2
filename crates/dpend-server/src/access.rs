//! Who may use the server: the `Host` check on every request (against DNS
//! rebinding) and the `Origin` check on the WebSocket upgrade (against other
//! web pages driving it).
//!
//! A web page on another site can make the browser send requests to this
//! server. Two headers tell such requests apart, and the browser sets both
//! itself (a page cannot forge them):
//!
//! - `Host` names the server the browser thinks it talks to. A page at
//!   `http://evil.example:8080/` whose DNS name is rebound to 127.0.0.1 is
//!   same-origin with `evil.example` from the browser's view and sends
//!   `Host: evil.example:8080`; refusing names other than the server's own
//!   stops it. Only names can be rebound, so IP literals are safe.
//! - `Origin` names the page that opens a WebSocket. WebSockets are not
//!   subject to CORS, so any page may open `ws://127.0.0.1:8080/ws`; it sends
//!   its own origin, which the server compares with `Host`.
//!
//! A request without `Host`, or an upgrade without `Origin`, cannot come from
//! a browser (every browser sends both) but from a program the user runs
//! (curl, a test, a script), which could send any value it likes: they are
//! accepted. The port in `Host` is not checked (a port forward such as
//! `ssh -L 9000:127.0.0.1:8080` changes it, and a rebound name is refused by
//! its name); the Origin must match `Host` including the port.

use std::fmt;
use std::net::{IpAddr, Ipv6Addr, SocketAddr};
use std::str::FromStr;

/// A name or address that `Host` may carry, normalised: ASCII lower case,
/// IPv4 dotted, IPv6 in brackets in its shortest form (`[::1]`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct HostName(String);

/// A value that is not a host name or an origin.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct AccessParseError(String);

fn bad(what: impl Into<String>) -> AccessParseError {
    AccessParseError(what.into())
}

fn ip_name(ip: IpAddr) -> String {
    match ip {
        IpAddr::V4(ip) => ip.to_string(),
        IpAddr::V6(ip) => format!("[{ip}]"),
    }
}

impl HostName {
    /// The name of an address (IPv6 in brackets).
    pub fn ip(ip: IpAddr) -> Self {
        Self(ip_name(ip))
    }

    /// The normalised name.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Is it an IP address rather than a DNS name?
    pub fn is_ip(&self) -> bool {
        self.0.starts_with('[') || self.0.parse::<IpAddr>().is_ok()
    }
}

impl fmt::Display for HostName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for HostName {
    type Err = AccessParseError;

    /// A DNS name (letters, digits, `-`, `_` and `.`, at most 253
    /// characters), an IPv4 address, or an IPv6 address with or without
    /// brackets; no port.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if let Ok(ip) = s.parse::<IpAddr>() {
            return Ok(Self::ip(ip));
        }
        if let Some(inner) = s.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            return inner
                .parse::<Ipv6Addr>()
                .map(|ip| Self::ip(IpAddr::V6(ip)))
                .map_err(|_| bad(format!("'{s}' is not an IPv6 address")));
        }
        let valid_label = |l: &str| {
            !l.is_empty()
                && l.len() <= 63
                && l.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
        };
        if s.is_empty() || s.len() > 253 || !s.split('.').all(valid_label) {
            return Err(bad(format!(
                "'{}' is not a host name (letters, digits, '-', '_' and '.', no port) or an IP address",
                s.escape_debug()
            )));
        }
        Ok(Self(s.to_ascii_lowercase()))
    }
}

/// A web origin, `scheme://host[:port]` (the port left out when it is the
/// scheme's default), or `null` (sandboxed frames, `file:` pages).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Origin {
    scheme: String,
    host: Option<HostName>,
    port: Option<u16>,
}

fn default_port(scheme: &str) -> Option<u16> {
    match scheme {
        "http" | "ws" => Some(80),
        "https" | "wss" => Some(443),
        _ => None,
    }
}

impl Origin {
    /// The port the origin talks to: the explicit one or the scheme's default.
    fn effective_port(&self) -> Option<u16> {
        self.port.or_else(|| default_port(&self.scheme))
    }
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.host, self.port) {
            (None, _) => f.write_str("null"),
            (Some(h), None) => write!(f, "{}://{h}", self.scheme),
            (Some(h), Some(p)) => write!(f, "{}://{h}:{p}", self.scheme),
        }
    }
}

/// `host[:port]` as in a `Host` header.
fn authority(s: &str) -> Result<(HostName, Option<u16>), AccessParseError> {
    let (host, port) = if let Some(rest) = s.strip_prefix('[') {
        let end = rest
            .find(']')
            .ok_or_else(|| bad(format!("'{s}': '[' without ']'")))?;
        let after = &rest[end + 1..];
        let port = match after {
            "" => None,
            p => Some(
                p.strip_prefix(':')
                    .ok_or_else(|| bad(format!("'{s}': junk after ']'")))?,
            ),
        };
        (&s[..end + 2], port)
    } else {
        match s.rsplit_once(':') {
            Some((h, p)) => (h, Some(p)),
            None => (s, None),
        }
    };
    let port = match port {
        None => None,
        Some(p) => Some(
            p.parse::<u16>()
                .map_err(|_| bad(format!("'{s}': the port is not a number 0..=65535")))?,
        ),
    };
    Ok((host.parse()?, port))
}

impl FromStr for Origin {
    type Err = AccessParseError;

    /// `null`, or `scheme://host[:port]` with an optional trailing `/` and
    /// nothing else (no path, no user).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("null") {
            return Ok(Self {
                scheme: "null".into(),
                host: None,
                port: None,
            });
        }
        let (scheme, rest) = s.split_once("://").ok_or_else(|| {
            bad(format!(
                "'{}' is not an origin: scheme://host[:port] (http://127.0.0.1:8080) or null",
                s.escape_debug()
            ))
        })?;
        let scheme = scheme.to_ascii_lowercase();
        let scheme_ok = scheme.starts_with(|c: char| c.is_ascii_alphabetic())
            && scheme
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"+-.".contains(&b));
        if !scheme_ok {
            return Err(bad(format!("'{}': bad scheme", s.escape_debug())));
        }
        let rest = rest.strip_suffix('/').unwrap_or(rest);
        if rest.contains(['/', '?', '#', '@']) {
            return Err(bad(format!(
                "'{}' is not an origin: no path, query or user",
                s.escape_debug()
            )));
        }
        let (host, port) = authority(rest)?;
        let port = port.filter(|p| Some(*p) != default_port(&scheme));
        Ok(Self {
            scheme,
            host: Some(host),
            port,
        })
    }
}

/// Refused: the status's reason and the body for people.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Denied {
    /// A `Host` header that cannot be read (HTTP 400).
    BadHost(String),
    /// A `Host` this server does not answer to (HTTP 403).
    Host(String),
    /// A WebSocket from another origin (HTTP 403).
    Origin(String),
}

impl fmt::Display for Denied {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Denied::BadHost(m) | Denied::Host(m) | Denied::Origin(m) => f.write_str(m),
        }
    }
}

/// A header value for a message: printable ASCII, at most 100 characters.
fn shown(v: &[u8]) -> String {
    let s: String = String::from_utf8_lossy(v).escape_debug().collect();
    if s.chars().count() > 100 {
        s.chars().take(100).chain("...".chars()).collect()
    } else {
        s
    }
}

/// Which `Host` names and WebSocket origins the server accepts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AccessPolicy {
    /// Names accepted in `Host`.
    hosts: Vec<HostName>,
    /// Any IP literal (the server listens on every address).
    any_ip: bool,
    /// Origins accepted besides the same origin.
    origins: Vec<Origin>,
}

impl AccessPolicy {
    /// The policy of a server bound to `bound`: `localhost`, `127.0.0.1`,
    /// `[::1]` and the address itself for a loopback address; `localhost`
    /// and every IP address for the unspecified address (`0.0.0.0`, `::`);
    /// the address itself otherwise; and in every case `extra_hosts`. WebSocket
    /// upgrades from the same origin as `Host`, or from `extra_origins`.
    pub fn new(bound: SocketAddr, extra_hosts: &[HostName], extra_origins: &[Origin]) -> Self {
        let ip = bound.ip();
        let mut hosts = Vec::new();
        if ip.is_loopback() || ip.is_unspecified() {
            hosts.push(HostName("localhost".into()));
        }
        if ip.is_loopback() {
            hosts.push(HostName("127.0.0.1".into()));
            hosts.push(HostName("[::1]".into()));
        }
        if !ip.is_unspecified() {
            hosts.push(HostName::ip(ip));
        }
        hosts.extend(extra_hosts.iter().cloned());
        hosts.sort();
        hosts.dedup();
        Self {
            hosts,
            any_ip: ip.is_unspecified(),
            origins: extra_origins.to_vec(),
        }
    }

    /// The accepted names, for messages.
    pub fn describe_hosts(&self) -> String {
        let mut s: Vec<&str> = self.hosts.iter().map(HostName::as_str).collect();
        if self.any_ip {
            s.push("any IP address");
        }
        s.join(", ")
    }

    fn host_ok(&self, h: &HostName) -> bool {
        (self.any_ip && h.is_ip()) || self.hosts.contains(h)
    }

    /// Check a request's `Host` header (`None`: there is none, accepted).
    ///
    /// # Errors
    /// [`Denied::BadHost`] or [`Denied::Host`], with a message for people.
    pub fn check_host(&self, host: Option<&[u8]>) -> Result<(), Denied> {
        let Some(raw) = host else { return Ok(()) };
        let parsed = std::str::from_utf8(raw)
            .map_err(|_| bad("not ASCII"))
            .and_then(authority);
        match parsed {
            Err(e) => Err(Denied::BadHost(format!(
                "dpend serve: bad Host header '{}': {e}\n",
                shown(raw)
            ))),
            Ok((h, _)) if self.host_ok(&h) => Ok(()),
            Ok((h, _)) => Err(Denied::Host(format!(
                "dpend serve: this server does not answer to the name '{h}' (Host: {}); it \
                 answers to {}. Open it by one of those, or start it with --allow-host {h} \
                 (this check stops other web sites from reaching it by DNS rebinding).\n",
                shown(raw),
                self.describe_hosts()
            ))),
        }
    }

    /// Check a WebSocket upgrade's `Origin` against its `Host` (both already
    /// read from the request; `host` passed [`check_host`](Self::check_host)).
    /// No `Origin`: accepted (not a browser).
    ///
    /// # Errors
    /// [`Denied::Origin`] with a message for people.
    pub fn check_origin(&self, origin: Option<&[u8]>, host: Option<&[u8]>) -> Result<(), Denied> {
        let Some(raw) = origin else { return Ok(()) };
        let o = std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<Origin>().ok());
        let same = |o: &Origin| {
            let Some(((h, port), oh)) = host
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| authority(h).ok())
                .zip(o.host.as_ref())
            else {
                return false;
            };
            matches!(o.scheme.as_str(), "http" | "https")
                && *oh == h
                && port.or_else(|| default_port(&o.scheme)) == o.effective_port()
        };
        match o {
            Some(o) if self.origins.contains(&o) || same(&o) => Ok(()),
            _ => Err(Denied::Origin(format!(
                "dpend serve: a page from '{}' may not open this server's WebSocket: only its \
                 own page may (same origin as Host: {}), or origins given with --allow-origin.\n",
                shown(raw),
                host.map_or_else(|| "none".into(), shown)
            ))),
        }
    }
}

impl Default for AccessPolicy {
    /// The policy of a server on 127.0.0.1.
    fn default() -> Self {
        Self::new(SocketAddr::from(([127, 0, 0, 1], 0)), &[], &[])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(s: &str) -> SocketAddr {
        s.parse().expect("addr")
    }

    fn host(p: &AccessPolicy, h: &str) -> bool {
        p.check_host(Some(h.as_bytes())).is_ok()
    }

    #[test]
    fn names_are_normalised_and_checked() {
        let n = |s: &str| s.parse::<HostName>().map(|h| h.to_string());
        assert_eq!(n("LocalHost").as_deref(), Ok("localhost"));
        assert_eq!(n("::1").as_deref(), Ok("[::1]"));
        assert_eq!(n("[0:0::1]").as_deref(), Ok("[::1]"));
        assert_eq!(n("10.0.0.2").as_deref(), Ok("10.0.0.2"));
        assert_eq!(n("my-box.local").as_deref(), Ok("my-box.local"));
        for b in [
            "",
            "a b",
            "host:80",
            "a/b",
            "u@h",
            "a..b",
            ".",
            "[::1",
            "[nope]",
            "é.example",
        ] {
            assert!(n(b).is_err(), "{b:?} accepted");
        }
        let long = "a".repeat(64);
        assert!(n(&long).is_err());
    }

    #[test]
    fn origins_are_normalised_and_checked() {
        let o = |s: &str| s.parse::<Origin>().map(|o| o.to_string());
        assert_eq!(o("http://LOCALHOST:80").as_deref(), Ok("http://localhost"));
        assert_eq!(o("https://x.test:443/").as_deref(), Ok("https://x.test"));
        assert_eq!(o("http://[::1]:8080").as_deref(), Ok("http://[::1]:8080"));
        assert_eq!(o("NULL").as_deref(), Ok("null"));
        for b in [
            "localhost:8080",
            "http://",
            "http://a/b",
            "http://u@a",
            "1http://a",
            "http://a:x",
        ] {
            assert!(o(b).is_err(), "{b:?} accepted");
        }
    }

    #[test]
    fn loopback_bind_answers_to_loopback_names_only() {
        let p = AccessPolicy::new(addr("127.0.0.1:8080"), &[], &[]);
        for h in [
            "127.0.0.1:8080",
            "localhost:8080",
            "[::1]:8080",
            "LOCALHOST",
            "127.0.0.1:9000",
        ] {
            assert!(host(&p, h), "{h}");
        }
        for h in [
            "evil.example",
            "evil.example:8080",
            "127.0.0.2:8080",
            "10.0.0.1",
            "localhost.evil.example",
        ] {
            assert!(!host(&p, h), "{h}");
        }
        assert!(matches!(
            p.check_host(Some(b"a b")),
            Err(Denied::BadHost(_))
        ));
        assert!(matches!(
            p.check_host(Some(b"host:99999")),
            Err(Denied::BadHost(_))
        ));
        // No Host at all: not a browser.
        assert!(p.check_host(None).is_ok());
        let e = p
            .check_host(Some(b"evil.example:8080"))
            .expect_err("refused");
        assert!(e.to_string().contains("--allow-host evil.example"), "{e}");
        // An IPv6 loopback bind is a loopback bind.
        let p6 = AccessPolicy::new(addr("[::1]:8080"), &[], &[]);
        assert!(
            host(&p6, "127.0.0.1:8080") && host(&p6, "[::1]:8080") && !host(&p6, "evil.example")
        );
    }

    #[test]
    fn other_binds_and_extra_names() {
        let lan = AccessPolicy::new(addr("192.168.1.5:80"), &[], &[]);
        assert!(host(&lan, "192.168.1.5"));
        assert!(!host(&lan, "localhost") && !host(&lan, "10.0.0.1") && !host(&lan, "box.lan"));
        let any = AccessPolicy::new(addr("0.0.0.0:80"), &[], &[]);
        for h in ["10.1.2.3:80", "[fe80::1]:80", "localhost", "127.0.0.1"] {
            assert!(host(&any, h), "{h}");
        }
        assert!(!host(&any, "box.lan") && !host(&any, "evil.example"));
        let named = AccessPolicy::new(addr("0.0.0.0:80"), &["Box.LAN".parse().expect("name")], &[]);
        assert!(host(&named, "box.lan:80") && host(&named, "BOX.lan"));
        assert!(!host(&named, "evil.example"));
    }

    #[test]
    fn websockets_only_from_the_same_origin_or_allowed_ones() {
        let p = AccessPolicy::new(
            addr("127.0.0.1:8080"),
            &[],
            &["https://proxy.test".parse().expect("origin")],
        );
        let ok = |o: &str, h: &str| {
            p.check_origin(Some(o.as_bytes()), Some(h.as_bytes()))
                .is_ok()
        };
        assert!(ok("http://127.0.0.1:8080", "127.0.0.1:8080"));
        assert!(ok("http://localhost:8080", "localhost:8080"));
        assert!(ok("http://[::1]:8080", "[::1]:8080"));
        assert!(ok("http://LOCALHOST:8080", "localhost:8080"));
        assert!(ok("http://localhost", "localhost:80"));
        assert!(ok("https://proxy.test", "127.0.0.1:8080"));
        assert!(!ok("http://evil.example", "127.0.0.1:8080"));
        assert!(!ok("http://localhost:8080", "127.0.0.1:8080"));
        assert!(!ok("http://127.0.0.1:3000", "127.0.0.1:8080"));
        assert!(!ok("null", "127.0.0.1:8080"));
        assert!(!ok("ftp://127.0.0.1:8080", "127.0.0.1:8080"));
        assert!(!ok("not an origin", "127.0.0.1:8080"));
        assert!(p
            .check_origin(Some(b"http://127.0.0.1:8080"), None)
            .is_err());
        // No Origin: not a browser.
        assert!(p.check_origin(None, Some(b"127.0.0.1:8080")).is_ok());
        let e = p
            .check_origin(Some(b"http://evil.example"), Some(b"127.0.0.1:8080"))
            .expect_err("refused");
        assert!(e.to_string().contains("--allow-origin"), "{e}");
        let null = AccessPolicy::new(
            addr("127.0.0.1:8080"),
            &[],
            &["null".parse().expect("null")],
        );
        assert!(null
            .check_origin(Some(b"null"), Some(b"127.0.0.1:8080"))
            .is_ok());
    }
}
