//! Rig parameter files: the YAML a lab rig's identification writes.
//!
//! A flat mapping with the keys of [`RIG_KEYS`] (`m1 m2 l1 l2 r1 r2 I1 I2
//! Ir gr b1 b2 cf1 cf2 tl1 tl2 g`), numbers as values. The masses, lengths,
//! centre-of-mass distances and joint inertias are required; the rotor
//! inertia `Ir` defaults to 0, the gear ratio `gr` to 1, the friction
//! coefficients to 0, the torque limits to `.inf` (none) and `g` to 9.81.
//! An unknown key is an error (a typo must not silently fall back to a
//! default), and so is anything that is not a number.

use crate::error::RigError;
use dpend_models::{RigParams, DEFAULT_G, RIG_KEYS};
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// The keys a parameter file must give.
pub const REQUIRED: [&str; 8] = ["m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2"];

/// The default of an optional key.
fn default_of(key: &str) -> f64 {
    match key {
        "gr" => 1.0,
        "tl1" | "tl2" => f64::INFINITY,
        "g" => DEFAULT_G,
        _ => 0.0,
    }
}

/// The 1-based line on which `key:` appears in `text`, if it does.
fn line_of(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            let l = l
                .strip_prefix('"')
                .or_else(|| l.strip_prefix('\''))
                .unwrap_or(l);
            l.strip_prefix(key)
                .map(|rest| {
                    let rest = rest.trim_start_matches(['"', '\'']).trim_start();
                    rest.starts_with(':')
                })
                .unwrap_or(false)
        })
        .map(|i| i + 1)
}

/// Read and check a parameter file.
///
/// # Errors
/// [`RigError::Params`] naming the file, and the key and its line where one
/// is at fault: unreadable file, bad YAML, not a mapping, unknown or missing
/// key, a value that is not a number, or parameters [`RigParams::check`]
/// refuses.
pub fn read_params(path: &Path) -> Result<RigParams, RigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| RigError::Params {
        file: file.clone(),
        message: format!("cannot read it: {e}"),
    })?;
    parse_params(&text, &file)
}

/// Parse and check the text of a parameter file; `file` names it in errors.
///
/// ```
/// let p = dpend_rig::parse_params("m1: 1\nm2: 1\nl1: 1\nl2: 1\nr1: 1\nr2: 1\nI1: 1\nI2: 1\n", "x.yml")?;
/// assert_eq!((p.gr, p.tl1, p.g), (1.0, f64::INFINITY, 9.81));
/// # Ok::<(), dpend_rig::RigError>(())
/// ```
///
/// # Errors
/// As [`read_params`].
pub fn parse_params(text: &str, file: &str) -> Result<RigParams, RigError> {
    let err = |message: String| RigError::Params {
        file: file.to_string(),
        message,
    };
    let at = |key: &str| {
        line_of(text, key)
            .map(|n| format!(" (line {n})"))
            .unwrap_or_default()
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| err(format!("not valid YAML: {e}")))?;
    let doc = match docs.as_slice() {
        [d] => d,
        [] => return Err(err("is empty: expected the keys m1, m2, l1, ...".into())),
        _ => return Err(err("holds several YAML documents; expected one".into())),
    };
    let Yaml::Hash(map) = doc else {
        return Err(err(
            "is not a mapping of keys to numbers (m1: 0.6, ...)".into()
        ));
    };
    let mut values: [Option<f64>; 17] = [None; 17];
    for (k, v) in map {
        let key = match k {
            Yaml::String(s) => s.as_str(),
            other => {
                return Err(err(format!(
                    "key {other:?} is not a name; the keys are {}",
                    RIG_KEYS.join(", ")
                )))
            }
        };
        let Some(idx) = RIG_KEYS.iter().position(|&r| r == key) else {
            let hint = RIG_KEYS
                .iter()
                .find(|r| r.eq_ignore_ascii_case(key))
                .map(|r| format!(" (did you mean `{r}`?)"))
                .unwrap_or_default();
            return Err(err(format!(
                "unknown key `{key}`{}{hint}; the keys are {}",
                at(key),
                RIG_KEYS.join(", ")
            )));
        };
        let x = match v {
            Yaml::Real(_) | Yaml::Integer(_) => v.as_f64().or_else(|| v.as_i64().map(|i| i as f64)),
            _ => None,
        };
        let Some(x) = x else {
            return Err(err(format!(
                "`{key}`{} must be a number, not {}",
                at(key),
                describe(v)
            )));
        };
        values[idx] = Some(x);
    }
    let missing: Vec<&str> = REQUIRED
        .iter()
        .copied()
        .filter(|k| values[RIG_KEYS.iter().position(|r| r == k).unwrap_or(0)].is_none())
        .collect();
    if !missing.is_empty() {
        return Err(err(format!(
            "lacks the key{} {} (required: {})",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            REQUIRED.join(", ")
        )));
    }
    let mut v = [0.0; 17];
    for (i, key) in RIG_KEYS.iter().enumerate() {
        v[i] = values[i].unwrap_or_else(|| default_of(key));
    }
    let params = RigParams::from_values(v);
    params.check().map_err(|e| {
        let line = match &e {
            dpend_models::ModelError::InvalidParameter { field, .. } => at(field),
            _ => String::new(),
        };
        err(format!("{e}{line}"))
    })?;
    Ok(params)
}

/// A parameter set from values given key by key (in [`RIG_KEYS`] order,
/// `None` where a key is not given) over `base`: a given key overrides the
/// base's value, a missing one keeps it; without a base the keys of
/// [`REQUIRED`] must be given and the others take a parameter file's
/// defaults. `source` names where the values come from in errors (a
/// scenario file's `[rig]`, say).
///
/// ```
/// use dpend_models::RigParams;
/// let mut given = [None; 17];
/// given[8] = Some(0.0); // Ir: no rotors
/// let p = dpend_rig::params::complete(&given, Some(&RigParams::dfki_c0()), "[rig]")?;
/// assert_eq!((p.ir, p.m1), (0.0, RigParams::dfki_c0().m1));
/// assert!(dpend_rig::params::complete(&given, None, "[rig]").is_err()); // m1 ... I2 missing
/// # Ok::<(), dpend_rig::RigError>(())
/// ```
///
/// # Errors
/// [`RigError::Params`] naming `source` and the keys: required keys missing
/// without a base, or a set [`RigParams::check`] refuses.
pub fn complete(
    given: &[Option<f64>; 17],
    base: Option<&RigParams>,
    source: &str,
) -> Result<RigParams, RigError> {
    let err = |message: String| RigError::Params {
        file: source.to_string(),
        message,
    };
    if base.is_none() {
        let missing: Vec<&str> = RIG_KEYS
            .iter()
            .zip(given)
            .filter(|(k, v)| v.is_none() && REQUIRED.contains(k))
            .map(|(k, _)| *k)
            .collect();
        if !missing.is_empty() {
            return Err(err(format!(
                "lacks the key{} {} (required without a parameter file: {})",
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", "),
                REQUIRED.join(", ")
            )));
        }
    }
    let base_values = base.map(RigParams::values);
    let mut v = [0.0; 17];
    for (i, key) in RIG_KEYS.iter().enumerate() {
        v[i] = given[i]
            .or(base_values.map(|b| b[i]))
            .unwrap_or_else(|| default_of(key));
    }
    let params = RigParams::from_values(v);
    params.check().map_err(|e| err(e.to_string()))?;
    Ok(params)
}

fn describe(v: &Yaml) -> String {
    match v {
        Yaml::String(s) => format!("the text {s:?}"),
        Yaml::Boolean(b) => format!("the boolean {b}"),
        Yaml::Null => "empty (null)".into(),
        Yaml::Array(_) => "a list".into(),
        Yaml::Hash(_) => "a mapping".into(),
        _ => "that value".into(),
    }
}

/// Write `params` as a parameter file that [`parse_params`] reads back bit
/// for bit, each line after a `# comment` header (one `#` line per line of
/// `header`).
pub fn write_params(params: &RigParams, header: &str) -> String {
    let mut out = String::new();
    for line in header.lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    for (key, v) in RIG_KEYS.iter().zip(params.values()) {
        out.push_str(key);
        out.push_str(": ");
        out.push_str(&yaml_number(v));
        out.push('\n');
    }
    out
}

/// A YAML number: the shortest text that parses back to the same bits.
fn yaml_number(v: f64) -> String {
    if v == f64::INFINITY {
        ".inf".into()
    } else if v == f64::NEG_INFINITY {
        "-.inf".into()
    } else {
        // `{:?}` is the shortest round-trip form and keeps a `.0` or an
        // exponent, so YAML reads it as a float.
        format!("{v:?}")
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DFKI: &str = "I1: 0.02671076499939512\nI2: 0.053878129629650884\nIr: 9.937281205437459e-05\nb1: 0.001\nb2: 0.001\ncf1: 0.093\ncf2: 0.078\ng: 9.81\ngr: 6.0\nl1: 0.2\nl2: 0.3\nm1: 0.6416937799349799\nm2: 0.563935954099688\nr1: 0.2\nr2: 0.3212669909674605\ntl1: 10.0\ntl2: 10.0\n";

    #[test]
    fn reads_the_rigs_file() {
        assert_eq!(parse_params(DFKI, "p.yml").unwrap(), RigParams::dfki_c0());
    }

    #[test]
    fn writes_what_it_reads() {
        let p = RigParams {
            tl1: f64::INFINITY,
            ir: 1e-300,
            ..RigParams::dfki_c0()
        };
        let text = write_params(&p, "identified by dpend\nfrom a.csv");
        assert!(
            text.starts_with("# identified by dpend\n# from a.csv\n"),
            "{text}"
        );
        let back = parse_params(&text, "w.yml").unwrap();
        assert_eq!(
            back.values().map(f64::to_bits),
            p.values().map(f64::to_bits)
        );
    }

    #[test]
    fn errors_name_file_key_and_line() {
        let bad = DFKI.replace("cf2: 0.078", "cf2: fast");
        let e = parse_params(&bad, "p.yml").unwrap_err().to_string();
        assert!(
            e.contains("p.yml") && e.contains("`cf2` (line 7)") && e.contains("\"fast\""),
            "{e}"
        );
        let bad = DFKI.replace("Ir:", "ir:");
        let e = parse_params(&bad, "p.yml").unwrap_err().to_string();
        assert!(
            e.contains("unknown key `ir` (line 3)") && e.contains("`Ir`"),
            "{e}"
        );
        let bad = DFKI.replace("m2: 0.563935954099688\n", "");
        let e = parse_params(&bad, "p.yml").unwrap_err().to_string();
        assert!(e.contains("lacks the key m2"), "{e}");
        let bad = DFKI.replace("m1: 0.6416937799349799", "m1: -0.6");
        let e = parse_params(&bad, "p.yml").unwrap_err().to_string();
        assert!(
            e.contains("`m1`") && e.contains("> 0") && e.contains("line 12"),
            "{e}"
        );
        for (text, what) in [
            ("", "empty"),
            ("[1, 2]", "not a mapping"),
            ("m1: [", "not valid YAML"),
            ("a: 1\n---\nb: 2\n", "several"),
        ] {
            let e = parse_params(text, "p.yml").unwrap_err().to_string();
            assert!(e.contains(what), "{text:?}: {e}");
        }
    }

    #[test]
    fn optional_keys_default() {
        let p = parse_params(
            "m1: 1\nm2: 1\nl1: 1\nl2: 1\nr1: 1\nr2: 1\nI1: 1\nI2: 1\n",
            "x",
        )
        .unwrap();
        assert_eq!(
            (p.ir, p.gr, p.b1, p.cf2, p.tl2, p.g),
            (0.0, 1.0, 0.0, 0.0, f64::INFINITY, 9.81)
        );
    }
}
