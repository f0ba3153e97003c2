//! `dpend merge`: join the parts of a map (`dpend map --shard K/N`) into
//! the map a single run writes, after checking every part: its NPY header
//! ([`crate::npy::parse_header`]) against its side file ([`parse_side`]),
//! its bytes against the SHA-256 its side file records, and the parts
//! against each other (one map, every row once). A part that fails is a
//! usage error (exit 2) naming the file and what is wrong with it, and
//! nothing is written.

use crate::error::UsageError;
use crate::map::side_file;
use crate::npy::{self, Header};
use crate::output::{commit_all, Staged};
use clap::Args;
use dpend_ensemble::{shard_rows, Param, MAX_CROSSINGS};
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// `dpend merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The parts (`dpend map --shard K/N` outputs, each with its .json), in any order.
    #[arg(required = true, value_name = "PARTS")]
    pub parts: Vec<PathBuf>,
    /// The joined map (FILE.npy, with FILE.json beside it).
    #[arg(long, short = 'o', value_name = "FILE.npy")]
    pub output: PathBuf,
}

/// The largest side file read, bytes (a map's is about 2 KB).
pub const MAX_SIDE_LEN: u64 = 1 << 20;

/// The map kinds and the trailing dimensions of one grid point's values
/// (`None`: the crossings, from the side file, then 2).
const KINDS: [(&str, Option<&[usize]>); 10] = [
    ("flip", Some(&[])),
    ("ftle", Some(&[])),
    ("megno", Some(&[])),
    ("fli", Some(&[])),
    ("sali", Some(&[])),
    ("gali", Some(&[])),
    ("energy-error", Some(&[])),
    ("final", Some(&[4])),
    ("work", Some(&[3])),
    ("poincare", None),
];

/// The methods a map integrates with.
const METHODS: [&str; 3] = ["rk4", "gauss4", "dopri5"];

/// The keys of a side file that differ between the parts of one map.
const PART_KEYS: [&str; 5] = ["shape", "rows", "shard", "npy_sha256", "merged_from"];

/// What is wrong with a side file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SideError {
    /// Not JSON.
    #[error("not JSON: {0}")]
    NotJson(String),
    /// JSON, but not an object.
    #[error("not a JSON object")]
    NotObject,
    /// A field missing or out of range.
    #[error("`{field}` {problem}")]
    Field {
        /// The key.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
}

/// A checked side file (`FILE.json`) of a map or a part of one.
#[derive(Debug, Clone, PartialEq)]
pub struct Side {
    /// Every key, as read.
    pub meta: Map<String, Value>,
    /// The map's kind (`flip`, …).
    pub kind: String,
    /// The part's shape: its rows, then the map's other dimensions.
    pub shape: Vec<usize>,
    /// The whole map's shape.
    pub full_shape: Vec<usize>,
    /// The part's rows of the map, start..end.
    pub rows: (usize, usize),
    /// `Some((K, N))` for shard K of N (1-based), `None` for a whole map.
    pub shard: Option<(usize, usize)>,
    /// The SHA-256 of the part's NPY file, lower-case hex.
    pub sha256: String,
}

fn field(problem: impl Into<String>, field: &str) -> SideError {
    SideError::Field {
        field: field.to_string(),
        problem: problem.into(),
    }
}

/// A non-negative integer that fits usize.
fn uint(v: &Value, name: &str) -> Result<usize, SideError> {
    v.as_u64()
        .and_then(|n| usize::try_from(n).ok())
        .ok_or_else(|| field(format!("= {v}: expected a non-negative integer"), name))
}

/// An array of non-negative integers.
fn uints(v: &Value, name: &str) -> Result<Vec<usize>, SideError> {
    let a = v.as_array().ok_or_else(|| {
        field(
            format!("= {}: expected an array of integers", short(v)),
            name,
        )
    })?;
    a.iter().map(|d| uint(d, name)).collect()
}

/// `v` as JSON, shortened to 80 characters.
fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}

/// An axis's point count, checked (1..=65536, as `dpend map` takes).
fn axis_n(o: &Map<String, Value>, name: &str) -> Result<usize, SideError> {
    let a = o
        .get(name)
        .and_then(Value::as_object)
        .ok_or_else(|| field("is missing or not an object", name))?;
    let param = a.get("name").unwrap_or(&Value::Null);
    if Param::parse(param.as_str().unwrap_or_default()).is_none() {
        return Err(field(
            format!(
                "= {}: expected one of {}",
                short(param),
                Param::NAMES.join(", ")
            ),
            &format!("{name}.name"),
        ));
    }
    let n_name = format!("{name}.n");
    let n = uint(a.get("n").unwrap_or(&Value::Null), &n_name)?;
    if !(1..=65_536).contains(&n) {
        return Err(field(format!("= {n}: must be in 1..=65536"), &n_name));
    }
    Ok(n)
}

/// Parse and check a side file: the keys `dpend map` writes, the shape
/// that its kind and axes give, rows and shard that agree, and the NPY's
/// SHA-256.
///
/// # Errors
/// A [`SideError`] naming the key and what is wrong with it.
pub fn parse_side(bytes: &[u8]) -> Result<Side, SideError> {
    let v: Value = serde_json::from_slice(bytes).map_err(|e| SideError::NotJson(e.to_string()))?;
    let Value::Object(o) = v else {
        return Err(SideError::NotObject);
    };
    let get = |k: &'static str| o.get(k).ok_or_else(|| field("is missing", k));
    let format = get("format")?;
    if format != "dpend-map/1" {
        return Err(field(
            format!("= {}: expected \"dpend-map/1\"", short(format)),
            "format",
        ));
    }
    let kind = get("kind")?;
    let Some(&(kind, trailing)) = KINDS.iter().find(|(k, _)| kind == k) else {
        return Err(field(
            format!(
                "= {}: expected one of {}",
                short(kind),
                KINDS.map(|k| k.0).join(", ")
            ),
            "kind",
        ));
    };
    let method = get("method")?;
    if !METHODS.iter().any(|m| method == m) {
        return Err(field(
            format!(
                "= {}: expected one of {}",
                short(method),
                METHODS.join(", ")
            ),
            "method",
        ));
    }
    let (nx, ny) = (axis_n(&o, "x")?, axis_n(&o, "y")?);
    let mut want = vec![ny, nx];
    match trailing {
        Some(t) => want.extend_from_slice(t),
        None => {
            let k = uint(get("crossings")?, "crossings")?;
            if !(1..=MAX_CROSSINGS).contains(&k) {
                return Err(field(
                    format!("= {k}: must be in 1..={MAX_CROSSINGS}"),
                    "crossings",
                ));
            }
            want.extend_from_slice(&[k, 2]);
        }
    }
    let full = uints(get("full_shape")?, "full_shape")?;
    if full != want {
        return Err(field(
            format!(
                "= {}: a {kind} map of these axes (y n = {ny}, x n = {nx}) has shape {want:?}",
                short(&json!(full))
            ),
            "full_shape",
        ));
    }
    if npy::data_len(&full).is_none() {
        return Err(field(
            format!("= {full:?}: the byte count overflows 64 bits"),
            "full_shape",
        ));
    }
    let rows = uints(get("rows")?, "rows")?;
    let (a, b) = match rows[..] {
        [a, b] if a < b && b <= ny => (a, b),
        _ => {
            return Err(field(
                format!("= {rows:?}: expected [START, END] with START < END <= {ny}"),
                "rows",
            ))
        }
    };
    let mut part = vec![b - a];
    part.extend_from_slice(&full[1..]);
    let shape = uints(get("shape")?, "shape")?;
    if shape != part {
        return Err(field(
            format!(
                "= {}: rows {a}..{b} of a map of shape {full:?} have shape {part:?}",
                short(&json!(shape))
            ),
            "shape",
        ));
    }
    let shard = match get("shard")? {
        Value::Null if (a, b) == (0, ny) => None,
        Value::Null => {
            return Err(field(
                format!("is null (a whole map) but `rows` are {a}..{b} of {ny}"),
                "shard",
            ))
        }
        s => {
            let kn = uints(s, "shard")?;
            let [k, n] = kn[..] else {
                return Err(field(format!("= {kn:?}: expected [K, N]"), "shard"));
            };
            if !(1 <= k && k <= n && n <= ny) {
                return Err(field(
                    format!("= [{k}, {n}]: expected 1 <= K <= N <= {ny} (the rows)"),
                    "shard",
                ));
            }
            let r = shard_rows(ny, k - 1, n);
            if (r.start, r.end) != (a, b) {
                return Err(field(
                    format!(
                        "= [{k}, {n}]: shard {k}/{n} holds rows {}..{}, `rows` says {a}..{b}",
                        r.start, r.end
                    ),
                    "shard",
                ));
            }
            Some((k, n))
        }
    };
    let sha = o.get("npy_sha256").ok_or_else(|| {
        field(
            "is missing (a part written before dpend recorded its NPY's SHA-256: compute it again)",
            "npy_sha256",
        )
    })?;
    let sha256 = sha
        .as_str()
        .filter(|s| {
            s.len() == 64
                && s.bytes()
                    .all(|c| c.is_ascii_digit() || (b'a'..=b'f').contains(&c))
        })
        .ok_or_else(|| {
            field(
                format!("= {}: expected 64 lower-case hex digits", short(sha)),
                "npy_sha256",
            )
        })?
        .to_string();
    Ok(Side {
        kind: kind.to_string(),
        shape,
        full_shape: full,
        rows: (a, b),
        shard,
        sha256,
        meta: o,
    })
}

/// Check a part's NPY header against its side file.
///
/// # Errors
/// The disagreement, in words.
pub fn check_part(side: &Side, header: &Header) -> Result<(), String> {
    if header.shape != side.shape {
        return Err(format!(
            "its NPY header has shape {}, its side file says {:?}",
            npy::shape_text(&header.shape),
            side.shape
        ));
    }
    Ok(())
}

/// One part, checked.
struct Part {
    path: PathBuf,
    side: Side,
    header: Header,
    len: u64,
}

fn bad<T>(msg: String) -> anyhow::Result<T> {
    Err(UsageError(msg).into())
}

/// Read and check one part: a regular file, a valid NPY header of
/// float64 and exactly the bytes its shape takes, a valid side file, and
/// the two agree.
fn read_part(path: &Path) -> anyhow::Result<Part> {
    let p = path.display();
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) => return bad(format!("cannot read the part {p}: {e}")),
    };
    if meta.is_dir() {
        return bad(format!(
            "{p} is a directory, not a map part (FILE.npy of `dpend map --shard K/N`)"
        ));
    }
    if !meta.is_file() {
        return bad(format!("{p} is not a regular file"));
    }
    let len = meta.len();
    let mut head = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(npy::PREFIX_LEN as u64).read_to_end(&mut head))
        .map_err(|e| UsageError(format!("cannot read the part {p}: {e}")))?;
    let header = npy::parse_header(&head, len).map_err(|e| UsageError(format!("{p}: {e}")))?;
    let side_path = side_file(path);
    let s = side_path.display();
    let of = format!("{s} (the side file of {p})");
    match std::fs::metadata(&side_path) {
        Err(e) => return bad(format!("cannot read {of}: {e}")),
        Ok(m) if m.is_dir() => return bad(format!("{of} is a directory")),
        Ok(m) if m.len() > MAX_SIDE_LEN => {
            return bad(format!(
                "{of} has {} bytes: more than the {MAX_SIDE_LEN} a side file may have",
                m.len()
            ))
        }
        Ok(_) => {}
    }
    let bytes =
        std::fs::read(&side_path).map_err(|e| UsageError(format!("cannot read {of}: {e}")))?;
    let side = parse_side(&bytes).map_err(|e| UsageError(format!("{of}: {e}")))?;
    check_part(&side, &header).map_err(|e| UsageError(format!("{p}: {e} ({s})")))?;
    Ok(Part {
        path: path.to_path_buf(),
        side,
        header,
        len,
    })
}

/// The side file without the keys that differ between parts of one map.
fn common(side: &Side) -> Map<String, Value> {
    let mut m = side.meta.clone();
    for k in PART_KEYS {
        m.remove(k);
    }
    m
}

/// Check that the parts are of one map and cover every row once.
fn check_cover(parts: &mut [Part]) -> anyhow::Result<()> {
    let first = common(&parts[0].side);
    for p in parts.iter() {
        let c = common(&p.side);
        if c == first {
            continue;
        }
        let mut keys: Vec<&String> = first.keys().chain(c.keys()).collect();
        keys.sort();
        keys.dedup();
        keys.retain(|k| first.get(*k) != c.get(*k));
        let show = |m: &Map<String, Value>, k: &str| m.get(k).map_or("nothing".into(), short);
        // Show the values of the key that says most.
        let k0 = ["kind", "method", "x", "y", "full_shape"]
            .into_iter()
            .find(|k| keys.iter().any(|key| key == k))
            .or(keys.first().map(|k| k.as_str()))
            .unwrap_or_default();
        return bad(format!(
            "{} is a part of another map than {}: {} differ ({k0} is {} there, {} here)",
            p.path.display(),
            parts[0].path.display(),
            keys.iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", "),
            show(&first, k0),
            show(&c, k0),
        ));
    }
    parts.sort_by_key(|p| p.side.rows);
    for w in parts.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (ra, rb) = (a.side.rows, b.side.rows);
        let same_file = match (a.path.canonicalize(), b.path.canonicalize()) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        };
        if same_file {
            return bad(format!(
                "{} is given twice: give each part once",
                b.path.display()
            ));
        }
        if ra == rb {
            let shard = match a.side.shard {
                Some((k, n)) => format!(" (shard {k}/{n})"),
                None => " (the whole map)".into(),
            };
            return bad(format!(
                "{} and {} both hold rows {}..{}{shard}: give each part once",
                a.path.display(),
                b.path.display(),
                ra.0,
                ra.1
            ));
        }
        if rb.0 < ra.1 {
            return bad(format!(
                "{} (rows {}..{}) and {} (rows {}..{}) overlap",
                a.path.display(),
                ra.0,
                ra.1,
                b.path.display(),
                rb.0,
                rb.1
            ));
        }
    }
    let ny = parts[0].side.full_shape[0];
    let mut gaps = Vec::new();
    let mut next = 0;
    for p in parts.iter() {
        if p.side.rows.0 > next {
            gaps.push((next, p.side.rows.0));
        }
        next = p.side.rows.1;
    }
    if next < ny {
        gaps.push((next, ny));
    }
    if gaps.is_empty() {
        return Ok(());
    }
    let rows = gaps
        .iter()
        .map(|(a, b)| format!("{a}..{b}"))
        .collect::<Vec<_>>()
        .join(", ");
    let given = parts
        .iter()
        .map(|p| p.path.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    // Parts of one shard count: name the missing shards.
    let count = |p: &Part| p.side.shard.map(|s| s.1);
    let n = count(&parts[0]).filter(|n| parts.iter().all(|p| count(p) == Some(*n)));
    if let Some(n) = n {
        let missing: Vec<String> = (1..=n)
            .filter(|k| !parts.iter().any(|p| p.side.shard.map(|s| s.0) == Some(*k)))
            .map(|k| format!("{k}/{n}"))
            .collect();
        return bad(format!(
            "shard{} {} of {n} {} missing (rows {rows} of {ny}): merge needs all {n} parts, got {given}",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "is" } else { "are" },
        ));
    }
    bad(format!(
        "rows {rows} of {ny} are missing: merge needs parts that cover every row, got {given}"
    ))
}

/// Copy a part's data to `out` and check the whole file's SHA-256 against
/// its side file's.
fn copy_part(part: &Part, out: &mut impl Write) -> anyhow::Result<()> {
    let p = part.path.display();
    let io = |e: std::io::Error| UsageError(format!("cannot read the part {p}: {e}"));
    let mut f = std::fs::File::open(&part.path).map_err(io)?;
    if f.metadata().map_err(io)?.len() != part.len {
        return bad(format!("{p} changed while merging"));
    }
    let mut hash = Sha256::new();
    let mut head = vec![0u8; part.header.data_offset];
    f.read_exact(&mut head).map_err(io)?;
    hash.update(&head);
    let mut buf = vec![0u8; 1 << 20];
    let mut left = part.header.data_len;
    while left > 0 {
        let want = buf.len().min(usize::try_from(left).unwrap_or(usize::MAX));
        let n = f.read(&mut buf[..want]).map_err(io)?;
        if n == 0 {
            return bad(format!("{p} changed while merging (it is shorter)"));
        }
        hash.update(&buf[..n]);
        out.write_all(&buf[..n])?;
        left -= n as u64;
    }
    if f.read(&mut buf[..1]).map_err(io)? != 0 {
        return bad(format!("{p} changed while merging (it is longer)"));
    }
    let got = npy::hex(&hash.finalize());
    if got != part.side.sha256 {
        return bad(format!(
            "{p} does not match its side file {}: the NPY's SHA-256 is {got}, the side file records {} (the NPY was replaced or changed after `dpend map` wrote it)",
            side_file(&part.path).display(),
            part.side.sha256
        ));
    }
    Ok(())
}

/// `dpend merge`.
///
/// # Errors
/// A [`UsageError`] naming the file for a part that is not a valid part,
/// parts of different maps, missing or overlapping rows, or an output that
/// cannot be written; I/O errors.
pub fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    npy::check_file_name("output", &args.output)?;
    let mut parts = Vec::new();
    for p in &args.parts {
        parts.push(read_part(p)?);
    }
    if parts.is_empty() {
        return bad("dpend merge needs at least one part".into());
    }
    check_cover(&mut parts)?;
    let full = parts[0].side.full_shape.clone();
    let stage = |path: &Path| {
        Staged::new(path)
            .map_err(|e| UsageError(format!("`output` = {}: {e:#}", args.output.display())))
    };
    let npy_out = stage(&args.output)?;
    let side_out = stage(&side_file(&args.output))?;
    let mut out = npy::Writer::new(BufWriter::new(npy_out.file()), &full)?;
    for part in &parts {
        copy_part(part, &mut out)?;
    }
    let digest = out.finish()?;
    let mut meta = common(&parts[0].side);
    meta.insert("shape".into(), json!(full));
    meta.insert("rows".into(), json!([0, full[0]]));
    meta.insert("shard".into(), Value::Null);
    meta.insert("merged_from".into(), json!(parts.len()));
    meta.insert("npy_sha256".into(), json!(digest));
    side_out
        .file()
        .write_all((serde_json::to_string_pretty(&Value::Object(meta))? + "\n").as_bytes())?;
    commit_all(vec![npy_out, side_out])
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    /// The side file of shard `k` of `n` of a flip map of 8 × 6 (or of the
    /// whole map for `None`), with a made-up hash.
    fn side(shard: Option<(usize, usize)>) -> Value {
        let r = match shard {
            Some((k, n)) => shard_rows(6, k - 1, n),
            None => 0..6,
        };
        json!({
            "format": "dpend-map/1", "kind": "flip", "method": "rk4",
            "x": {"name": "theta1", "from": -3.0, "to": 3.0, "n": 8, "unit": "rad"},
            "y": {"name": "theta2", "from": -3.0, "to": 3.0, "n": 6, "unit": "rad"},
            "full_shape": [6, 8], "shape": [r.len(), 8], "rows": [r.start, r.end],
            "shard": shard.map_or(Value::Null, |(k, n)| json!([k, n])),
            "npy_sha256": "0".repeat(64),
        })
    }

    fn parse_value(v: &Value) -> Result<Side, SideError> {
        parse_side(v.to_string().as_bytes())
    }

    fn problem(v: &Value) -> String {
        parse_value(v).unwrap_err().to_string()
    }

    #[test]
    fn valid_side_files_parse() {
        let s = parse_value(&side(Some((2, 4)))).unwrap();
        assert_eq!(
            (s.rows, s.shard, s.shape, s.full_shape),
            ((2, 4), Some((2, 4)), vec![2, 8], vec![6, 8])
        );
        let s = parse_value(&side(None)).unwrap();
        assert_eq!((s.rows, s.shard), ((0, 6), None));
        let mut pc = side(None);
        pc["kind"] = json!("poincare");
        pc["crossings"] = json!(15);
        pc["full_shape"] = json!([6, 8, 15, 2]);
        pc["shape"] = json!([6, 8, 15, 2]);
        assert_eq!(parse_value(&pc).unwrap().full_shape, vec![6, 8, 15, 2]);
    }

    #[test]
    fn bad_side_files_name_the_key() {
        let cases: Vec<(&str, Value, &str)> = vec![
            (
                "kind",
                json!("flop"),
                "`kind` = \"flop\": expected one of flip",
            ),
            ("method", json!("euler"), "`method` = \"euler\""),
            ("format", json!("dpend-map/9"), "`format`"),
            // The shape whose byte count wraps 64 bits (8 × 2^61 × 8 = 2^67).
            (
                "full_shape",
                json!([8u64, 2_305_843_009_213_693_952u64]),
                "a flip map of these axes (y n = 6, x n = 8) has shape [6, 8]",
            ),
            ("full_shape", json!(vec![1; 30_000]), "`full_shape`"),
            ("rows", json!([3, 2]), "`rows` = [3, 2]"),
            ("rows", json!([0, 7]), "END <= 6"),
            (
                "shape",
                json!([3, 8]),
                "rows 2..4 of a map of shape [6, 8] have shape [2, 8]",
            ),
            (
                "shard",
                json!([3, 4]),
                "shard 3/4 holds rows 4..5, `rows` says 2..4",
            ),
            ("shard", json!([5, 4]), "1 <= K <= N <= 6"),
            ("shard", json!([0, 0]), "1 <= K <= N"),
            ("npy_sha256", json!("xyz"), "64 lower-case hex digits"),
        ];
        for (key, value, says) in cases {
            let mut v = side(Some((2, 4)));
            v[key] = value;
            let e = problem(&v);
            assert!(e.contains(says), "{key}: {e}");
        }
        let mut v = side(Some((2, 4)));
        v.as_object_mut().unwrap().remove("npy_sha256");
        assert!(problem(&v).contains("`npy_sha256` is missing"));
        let mut v = side(Some((2, 4)));
        v["x"]["n"] = json!(70_000);
        assert!(problem(&v).contains("`x.n` = 70000: must be in 1..=65536"));
        assert!(matches!(parse_side(b"[1, 2"), Err(SideError::NotJson(_))));
        assert_eq!(parse_side(b"[1, 2]"), Err(SideError::NotObject));
    }

    #[test]
    fn part_header_must_match_the_side_file() {
        let s = parse_value(&side(Some((2, 4)))).unwrap();
        let h = |shape: Vec<usize>| Header {
            data_len: npy::data_len(&shape).unwrap(),
            shape,
            data_offset: 128,
        };
        assert!(check_part(&s, &h(vec![2, 8])).is_ok());
        let e = check_part(&s, &h(vec![8, 1])).unwrap_err();
        assert_eq!(
            e,
            "its NPY header has shape (8, 1), its side file says [2, 8]"
        );
    }

    /// A change to a valid side file's text.
    #[derive(Debug, Clone)]
    enum Mutation {
        Flip(usize, u8),
        Truncate(usize),
        Append(Vec<u8>),
        Insert(usize, String),
    }

    fn mutation() -> impl Strategy<Value = Mutation> {
        prop_oneof![
            (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Mutation::Flip(i, x)),
            any::<usize>().prop_map(Mutation::Truncate),
            proptest::collection::vec(any::<u8>(), 1..20).prop_map(Mutation::Append),
            (
                any::<usize>(),
                prop_oneof![
                    Just("9".to_string()),
                    Just("-1".to_string()),
                    Just("18446744073709551615".to_string()),
                    Just("2305843009213693952".to_string()),
                    Just("null".to_string()),
                    Just("[".to_string()),
                    Just(",".to_string()),
                    "[0-9]{1,25}",
                ]
            )
                .prop_map(|(i, s)| Mutation::Insert(i, s)),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Mutated side files, and parts whose header may or may not match:
        /// no panic; an error, or a side file whose fields agree.
        #[test]
        fn mutated_side_files_parse_or_fail_cleanly(
            k in 1usize..=4,
            muts in proptest::collection::vec(mutation(), 1..4),
            rows in 0usize..8,
        ) {
            let mut b = serde_json::to_vec_pretty(&side(Some((k, 4)))).unwrap();
            for m in &muts {
                if b.is_empty() { break; }
                match m {
                    Mutation::Flip(i, x) => { let n = b.len(); b[i % n] ^= x; }
                    Mutation::Truncate(n) => b.truncate(n % b.len()),
                    Mutation::Append(more) => b.extend_from_slice(more),
                    Mutation::Insert(i, s) => {
                        let at = i % b.len();
                        b.splice(at..at, s.bytes());
                    }
                }
            }
            if let Ok(s) = parse_side(&b) {
                prop_assert!(s.rows.0 < s.rows.1 && s.rows.1 <= s.full_shape[0]);
                prop_assert_eq!(s.shape[0], s.rows.1 - s.rows.0);
                prop_assert_eq!(&s.shape[1..], &s.full_shape[1..]);
                prop_assert!(npy::data_len(&s.full_shape).is_some());
                prop_assert_eq!(s.sha256.len(), 64);
                let h = Header {
                    shape: vec![rows, 8],
                    data_offset: 128,
                    data_len: 64 * rows as u64,
                };
                prop_assert_eq!(check_part(&s, &h).is_ok(), s.shape == h.shape);
            }
        }
    }
}
