//! `dpend merge` checks every part before joining: each defect is a usage
//! error (exit 2) naming the file and what is wrong, and nothing is written.
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

fn dpend() -> Command {
    Command::cargo_bin("dpend").unwrap()
}

/// The axes of the small maps here: 8 × 8, two rows a shard of four.
const AXES: [&str; 6] = [
    "--x",
    "theta1=-3:3:8",
    "--y",
    "theta2=-3:3:8",
    "--t-end",
    "1",
];

/// Run `dpend map KIND` on [`AXES`] (with `extra`) into `dir/name`.
fn map(dir: &Path, kind: &str, extra: &[&str], name: &str) -> PathBuf {
    let out = dir.join(name);
    dpend()
        .args(["map", kind])
        .args(AXES)
        .args(extra)
        .arg("--quiet")
        .arg("--output")
        .arg(&out)
        .assert()
        .success();
    out
}

/// The four shards of a `kind` map, `dir/PREFIX1.npy` … `PREFIX4.npy`.
fn shards(dir: &Path, kind: &str, prefix: &str) -> Vec<PathBuf> {
    (1..=4)
        .map(|k| {
            let s = format!("{k}/4");
            map(dir, kind, &["--shard", &s], &format!("{prefix}{k}.npy"))
        })
        .collect()
}

fn side(p: &Path) -> PathBuf {
    p.with_extension("json")
}

fn read_side(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(side(p)).unwrap()).unwrap()
}

fn write_side(p: &Path, v: &Value) {
    std::fs::write(side(p), serde_json::to_string_pretty(v).unwrap()).unwrap();
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Record the part's present SHA-256 in its side file, as if `dpend map`
/// had written the part as it is now: what merge finds wrong then is in
/// the NPY itself, not a mismatch with the side file.
fn rehash(p: &Path) {
    let mut v = read_side(p);
    v["npy_sha256"] = json!(sha256(&std::fs::read(p).unwrap()));
    write_side(p, &v);
}

/// Copy a part and its side file to `to`.
fn copy_part(from: &Path, to: &Path) {
    std::fs::copy(from, to).unwrap();
    std::fs::copy(side(from), side(to)).unwrap();
}

/// `dpend merge PARTS --output OUT`: a usage error (exit 2) that writes nothing;
/// returns its stderr.
fn merge_error(parts: &[PathBuf], out: &Path) -> String {
    let o = dpend()
        .arg("merge")
        .args(parts)
        .arg("--output")
        .arg(out)
        .assert()
        .code(2)
        .get_output()
        .clone();
    assert!(
        !out.exists() && !side(out).exists(),
        "{} written",
        out.display()
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Where `s` first occurs in `b`.
fn find(b: &[u8], s: &[u8]) -> usize {
    b.windows(s.len()).position(|w| w == s).unwrap()
}

fn has(err: &str, want: &[&str]) {
    for w in want {
        assert!(err.contains(w), "{w:?} not in: {err}");
    }
}

/// `-o` and `--output` both name the merged map; it equals the single run
/// byte for byte, and its side file records the merged file's SHA-256 (and
/// every part's its part's).
#[test]
fn merge_takes_dash_o_and_records_the_hash() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = map(d, "flip", &[], "whole.npy");
    let parts = shards(d, "flip", "p");
    for p in parts.iter().chain([&whole]) {
        assert_eq!(
            read_side(p)["npy_sha256"],
            json!(sha256(&std::fs::read(p).unwrap())),
            "{}",
            p.display()
        );
    }
    for flag in ["-o", "--output"] {
        let out = d.join(format!("merged{flag}.npy"));
        dpend()
            .arg("merge")
            .args(parts.iter().rev())
            .arg(flag)
            .arg(&out)
            .assert()
            .success();
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(bytes, std::fs::read(&whole).unwrap(), "{flag}");
        let meta = read_side(&out);
        assert_eq!(meta["npy_sha256"], json!(sha256(&bytes)));
        assert_eq!(meta["merged_from"], 4);
        assert_eq!(meta["rows"], json!([0, 8]));
        assert!(meta["shard"].is_null());
        // The merged map is a valid part itself (the whole map).
        let again = d.join(format!("again{flag}.npy"));
        dpend()
            .arg("merge")
            .arg(&out)
            .arg("-o")
            .arg(&again)
            .assert()
            .success();
        assert_eq!(std::fs::read(&again).unwrap(), bytes);
    }
}

/// A flip part's NPY copied over an FTLE part's (its side file kept): the
/// NPY no longer is the one its side file describes. And a whole flip part
/// (NPY and side file) among FTLE parts: another map.
#[test]
fn a_part_of_another_map_kind_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ftle = shards(d, "ftle", "f");
    let flip = shards(d, "flip", "g");
    let out = d.join("m.npy");
    std::fs::copy(&flip[1], &ftle[1]).unwrap();
    let err = merge_error(&ftle, &out);
    has(
        &err,
        &["f2.npy does not match its side file", "f2.json", "SHA-256"],
    );
    copy_part(&flip[1], &ftle[1]);
    let err = merge_error(&ftle, &out);
    has(
        &err,
        &[
            "f2.npy is a part of another map than ",
            "f1.npy: `ftle`, `kind`, `unit` differ (kind is \"ftle\" there, \"flip\" here)",
        ],
    );
}

/// NPY parts that are not what their header says, or whose header is not a
/// map's, each with its side file's hash updated to match: refused, naming
/// the part and what is wrong.
#[test]
fn corrupt_npy_parts_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, "flip", "p");
    let good = std::fs::read(&parts[1]).unwrap();
    type Edit = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "zero header length",
            Box::new(|b| b[8..10].copy_from_slice(&[0, 0])),
            &["p2.npy: the NPY header length is 0"],
        ),
        (
            "<i4 dtype",
            Box::new(|b| {
                let i = find(b, b"<f8");
                b[i..i + 3].copy_from_slice(b"<i4");
            }),
            &["p2.npy: dtype '<i4': expected '<f8'"],
        ),
        (
            "trailing data",
            Box::new(|b| b.extend_from_slice(&[0; 8])),
            &["p2.npy: 8 bytes of trailing data after the 128 bytes that shape (2, 8) takes"],
        ),
        (
            "truncated data",
            Box::new(|b| b.truncate(b.len() - 3)),
            &["p2.npy: truncated: shape (2, 8) takes 128 bytes of data, the file has 125"],
        ),
        (
            "truncated header",
            Box::new(|b| b.truncate(40)),
            &["p2.npy: the file ends inside the NPY header"],
        ),
        (
            "header length past the end",
            Box::new(|b| b[8..10].copy_from_slice(&60_000u16.to_le_bytes())),
            &["p2.npy: the file ends inside the NPY header"],
        ),
        (
            "fortran order",
            Box::new(|b| {
                let i = find(b, b"False");
                b[i..i + 5].copy_from_slice(b"True ");
            }),
            &["p2.npy: fortran_order is True"],
        ),
        (
            "not NPY",
            Box::new(|b| b[0] = b'P'),
            &["p2.npy: not an NPY file"],
        ),
        (
            "another shape",
            Box::new(|b| {
                let i = find(b, b"(2, 8)");
                b[i..i + 6].copy_from_slice(b"(8, 2)");
            }),
            &["p2.npy: its NPY header has shape (8, 2), its side file says [2, 8]"],
        ),
    ];
    let out = d.join("m.npy");
    for (what, edit, says) in cases {
        let mut b = good.clone();
        edit(&mut b);
        std::fs::write(&parts[1], &b).unwrap();
        rehash(&parts[1]);
        let err = merge_error(&parts, &out);
        assert!(says.iter().all(|s| err.contains(s)), "{what}: {err}");
    }
}

/// A side file claiming a shape whose byte count wraps 64 bits (8 ×
/// 2^61 × 8 bytes = 2^67), in the side file alone and in the NPY header
/// too: refused, not a 128-byte map.
#[test]
fn a_wrapped_shape_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = map(d, "flip", &[], "w.npy");
    let huge = 2_305_843_009_213_693_952u64;
    let mut v = read_side(&whole);
    v["full_shape"] = json!([8, huge]);
    v["shape"] = json!([8, huge]);
    write_side(&whole, &v);
    let out = d.join("m.npy");
    let err = merge_error(std::slice::from_ref(&whole), &out);
    has(
        &err,
        &[
            "w.json (the side file of",
            "`full_shape` = [8,2305843009213693952]",
        ],
    );
    // The NPY's header says so too (one 8-byte value: the product wraps to 8).
    let mut dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': (8, {huge}), }}");
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    b.extend_from_slice(dict.as_bytes());
    b.extend_from_slice(&1.0f64.to_le_bytes());
    std::fs::write(&whole, &b).unwrap();
    rehash(&whole);
    let err = merge_error(std::slice::from_ref(&whole), &out);
    has(
        &err,
        &["w.npy: shape (8, 2305843009213693952): its byte count (8 per value) overflows 64 bits"],
    );
}

/// A side file with 30,000 dimensions (more than a version 1.0 NPY header
/// can hold): refused, not a map with a truncated header length.
#[test]
fn a_huge_dimension_count_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = map(d, "flip", &[], "w.npy");
    let mut dims = vec![8, 8];
    dims.resize(30_000, 1);
    let mut v = read_side(&whole);
    v["full_shape"] = json!(dims);
    v["shape"] = json!(dims);
    write_side(&whole, &v);
    let err = merge_error(&[whole], &d.join("m.npy"));
    has(
        &err,
        &[
            "w.json (the side file of",
            "`full_shape` = [8,8,1,1",
            "a flip map of these axes (y n = 8, x n = 8) has shape [8, 8]",
        ],
    );
}

/// Side files that are not JSON, not a map's, or lack the NPY's hash.
#[test]
fn corrupt_side_files_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, "flip", "p");
    let good = std::fs::read_to_string(side(&parts[2])).unwrap();
    let out = d.join("m.npy");
    let v: Value = serde_json::from_str(&good).unwrap();
    let edited = |f: &dyn Fn(&mut Value)| {
        let mut v = v.clone();
        f(&mut v);
        v.to_string()
    };
    for (text, says) in [
        (good[..36].to_string(), "p3.json (the side file of"),
        (
            good[..36].to_string(),
            "p3.npy): not JSON: EOF while parsing",
        ),
        (
            edited(&|v| {
                v.as_object_mut().unwrap().remove("npy_sha256");
            }),
            "`npy_sha256` is missing",
        ),
        (
            edited(&|v| v["rows"] = json!([4, 5])),
            "`shape` = [2,8]: rows 4..5 of a map of shape [8, 8] have shape [1, 8]",
        ),
        (
            edited(&|v| v["kind"] = json!("flop")),
            "`kind` = \"flop\": expected one of flip, ftle",
        ),
        ("[]".to_string(), "p3.npy): not a JSON object"),
    ] {
        std::fs::write(side(&parts[2]), &text).unwrap();
        let err = merge_error(&parts, &out);
        has(&err, &[says]);
    }
    std::fs::write(side(&parts[2]), &good).unwrap();
    std::fs::remove_file(side(&parts[2])).unwrap();
    has(
        &merge_error(&parts, &out),
        &["cannot read", "p3.json (the side file of", "p3.npy)"],
    );
}

/// A directory given as a part, or as a part's side file.
#[test]
fn a_directory_is_not_a_part() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, "flip", "p");
    let out = d.join("m.npy");
    std::fs::remove_file(&parts[1]).unwrap();
    std::fs::create_dir(&parts[1]).unwrap();
    has(
        &merge_error(&parts, &out),
        &["p2.npy is a directory, not a map part"],
    );
    std::fs::remove_dir(&parts[1]).unwrap();
    std::fs::remove_file(side(&parts[0])).unwrap();
    std::fs::create_dir(side(&parts[0])).unwrap();
    has(
        &merge_error(&parts[..1], &out),
        &["p1.json (the side file of", "p1.npy) is a directory"],
    );
}

/// A part given twice, or two copies of one part: said so, with the rows
/// and the shard (not "rows 2..0 are missing").
#[test]
fn a_duplicated_part_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut parts = shards(d, "flip", "p");
    let out = d.join("m.npy");
    let copy = d.join("copy.npy");
    copy_part(&parts[0], &copy);
    let mut with_copy = parts.clone();
    with_copy.insert(1, copy);
    has(
        &merge_error(&with_copy, &out),
        &[
            "p1.npy and ",
            "copy.npy both hold rows 0..2 (shard 1/4): give each part once",
        ],
    );
    parts.push(parts[2].clone());
    has(
        &merge_error(&parts, &out),
        &["p3.npy is given twice: give each part once"],
    );
    // Overlapping parts of different shard counts.
    let half = map(d, "flip", &["--shard", "1/2"], "h1.npy");
    has(
        &merge_error(&[half, parts[1].clone()], &out),
        &["h1.npy (rows 0..4) and ", "p2.npy (rows 2..4) overlap"],
    );
}

/// Missing shards are named (K/N) with their rows.
#[test]
fn missing_shards_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, "flip", "p");
    let out = d.join("m.npy");
    has(
        &merge_error(&parts[..1], &out),
        &["shards 2/4, 3/4, 4/4 of 4 are missing (rows 2..8 of 8): merge needs all 4 parts"],
    );
    has(
        &merge_error(&[parts[3].clone(), parts[0].clone()], &out),
        &["shards 2/4, 3/4 of 4 are missing (rows 2..6 of 8)"],
    );
    has(
        &merge_error(
            &[parts[0].clone(), parts[1].clone(), parts[3].clone()],
            &out,
        ),
        &["shard 3/4 of 4 is missing (rows 4..6 of 8)"],
    );
    // Parts of different shard counts: the rows.
    let half = map(d, "flip", &["--shard", "2/2"], "h2.npy");
    has(
        &merge_error(&[half, parts[0].clone()], &out),
        &["rows 2..4 of 8 are missing"],
    );
}

/// `--output` must name an NPY file.
#[test]
fn merge_output_must_be_npy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let parts = shards(d, "flip", "p");
    let err = merge_error(&parts, &d.join("m.csv"));
    has(&err, &["`output` = ", "m.csv", "must end in .npy"]);
}
