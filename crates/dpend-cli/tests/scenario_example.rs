//! `examples/scenario.toml` documents every key of the scenario file, and
//! every key it documents works: the file runs as written, and each block of
//! commented keys, uncommented, runs through `dpend simulate` and changes the
//! run.
//!
//! The schema is the CLI's: `ScenarioFile` and its sections in
//! `src/scenario.rs` (`[model]`, `[initial]`, `[solver]`, `[friction]`,
//! `[drive]`, `[rig]`). A `[rig]` block, uncommented, replaces `[model]`
//! (a rig is the model); its `params` is relative to the file, which is
//! run from a folder beside a copy of the rig's parameter file (`data/`).
//! The file is parsed with `deny_unknown_fields`,
//! so a misspelt or unknown key fails the run (checked below too).

use assert_cmd::Command;
use std::path::PathBuf;

/// Every key of the scenario file, by section ("" is the top level).
const SCHEMA: &[(&str, &[&str])] = &[
    ("", &["preset"]),
    (
        "model",
        &["kind", "m1", "m2", "l1", "l2", "g", "c1", "c2", "i1", "i2"],
    ),
    (
        "initial",
        &[
            "theta1", "theta2", "omega1", "omega2", "p1", "p2", "degrees",
        ],
    ),
    (
        "solver",
        &[
            "method",
            "t_end",
            "dt",
            "rtol",
            "atol",
            "step",
            "h_max",
            "max_steps",
        ],
    ),
    (
        "friction",
        &["shoulder", "elbow", "smooth_width", "law", "sharpness"],
    ),
    ("drive", &["shoulder", "elbow", "pivot", "torque_limit"]),
    (
        "rig",
        &[
            "params", "m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "Ir", "gr", "b1", "b2",
            "cf1", "cf2", "tl1", "tl2", "g",
        ],
    ),
];

/// The keys of a `[friction]` joint (an inline table).
const JOINT_KEYS: &[&str] = &["damping", "kinetic", "breakaway"];

/// The method names `[solver] method` accepts.
const METHODS: &[&str] = &["dopri5", "dop853", "rk4", "gauss4", "gl4", "gauss6"];

fn example() -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenario.toml");
    std::fs::read_to_string(path).expect("examples/scenario.toml")
}

/// The key of a line `key = value` (after an optional `# ` when
/// `commented`), if it is one.
fn key_of(line: &str, commented: bool) -> Option<&str> {
    let rest = if commented {
        let r = line.strip_prefix('#')?;
        r.strip_prefix(' ').unwrap_or(r)
    } else {
        line
    };
    let end = rest
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    let key = &rest[..end];
    // Lower case but for the rig's keys I1, I2, Ir (as its parameter file spells them).
    let first_is_letter = key.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        || ["I1", "I2", "Ir"].contains(&key);
    (first_is_letter && rest[end..].trim_start().starts_with('=')).then_some(key)
}

/// One line of the file: its section and, if it is a key line, the key and
/// whether it is commented out.
struct Line<'a> {
    text: &'a str,
    section: String,
    key: Option<(&'a str, bool)>,
}

fn lines(text: &str) -> Vec<Line<'_>> {
    let mut section = String::new();
    text.lines()
        .map(|l| {
            if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
                section = name.to_string();
            }
            let key = key_of(l, false)
                .map(|k| (k, false))
                .or_else(|| key_of(l, true).map(|k| (k, true)));
            Line {
                text: l,
                section: section.clone(),
                key,
            }
        })
        .collect()
}

/// The blocks of commented keys: runs of consecutive commented key lines,
/// as line indices.
fn blocks(ls: &[Line<'_>]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut current = Vec::new();
    for (i, l) in ls.iter().enumerate() {
        if matches!(l.key, Some((_, true))) {
            current.push(i);
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The file with `block` uncommented; an active line of the same section
/// and key as one of the block's is dropped (the block replaces it), and a
/// `[rig]` block drops the active `[model]` keys (the rig is the model).
fn with_block(ls: &[Line<'_>], block: &[usize]) -> String {
    let replaced: Vec<(&str, &str)> = block
        .iter()
        .filter_map(|&i| ls[i].key.map(|(k, _)| (ls[i].section.as_str(), k)))
        .collect();
    let rig = block.iter().any(|&i| ls[i].section == "rig");
    let mut out = String::new();
    for (i, l) in ls.iter().enumerate() {
        if block.contains(&i) {
            let r = l.text.strip_prefix('#').unwrap_or(l.text);
            out.push_str(r.strip_prefix(' ').unwrap_or(r));
        } else if matches!(l.key, Some((k, false)) if replaced.contains(&(l.section.as_str(), k)))
            || (rig && l.section == "model" && matches!(l.key, Some((_, false))))
        {
            continue;
        } else {
            out.push_str(l.text);
        }
        out.push('\n');
    }
    out
}

/// `dpend simulate --config FILE` for 0.2 s as JSON: the exit code, stdout
/// and stderr.
fn simulate(file: &std::path::Path) -> (Option<i32>, String, String) {
    let out = Command::cargo_bin("dpend")
        .expect("binary")
        .args(["simulate", "--config"])
        .arg(file)
        .args(["--t-end", "0.2", "--dt", "0.1", "--format", "json", "-q"])
        .output()
        .expect("run dpend");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_example_documents_every_key_and_every_method() {
    let text = example();
    let ls = lines(&text);
    for (section, keys) in SCHEMA {
        for key in *keys {
            assert!(
                ls.iter()
                    .any(|l| l.section == *section && matches!(l.key, Some((k, _)) if k == *key)),
                "examples/scenario.toml does not document `{key}` in [{section}]"
            );
        }
    }
    for key in JOINT_KEYS {
        assert!(
            ls.iter().any(|l| l.section == "friction"
                && l.key.is_some()
                && l.text.contains(&format!("{key} ="))),
            "examples/scenario.toml does not document the joint key `{key}` in [friction]"
        );
    }
    for m in METHODS {
        assert!(
            text.contains(&format!("\"{m}\"")),
            "examples/scenario.toml does not name the method \"{m}\""
        );
    }
}

#[test]
fn every_commented_block_of_the_example_runs_and_takes_effect() {
    let text = example();
    let ls = lines(&text);
    let tmp = tempfile::tempdir().expect("tmp");
    // The example's folder and the rig's parameter file beside it.
    let rig_dir = tmp.path().join("data/dfki");
    std::fs::create_dir_all(&rig_dir).expect("mkdir");
    std::fs::copy(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/dfki/model_parameters.yml"),
        rig_dir.join("model_parameters.yml"),
    )
    .expect("copy the parameter file");
    let dir_path = tmp.path().join("examples");
    std::fs::create_dir(&dir_path).expect("mkdir");
    struct Dir(PathBuf);
    impl Dir {
        fn path(&self) -> &std::path::Path {
            &self.0
        }
    }
    let dir = Dir(dir_path);
    let base_path = dir.path().join("base.toml");
    std::fs::write(&base_path, &text).expect("write");
    let (code, base, err) = simulate(&base_path);
    assert_eq!(code, Some(0), "the example as written: {err}");
    let bs = blocks(&ls);
    // Rigid links, omega, p, adaptive options, rk4, gauss6, dop853, three
    // friction blocks, three drive blocks, two rig blocks.
    assert!(bs.len() >= 15, "only {} commented blocks found", bs.len());
    for (n, block) in bs.iter().enumerate() {
        let variant = with_block(&ls, block);
        let path = dir.path().join(format!("block{n}.toml"));
        std::fs::write(&path, &variant).expect("write");
        let shown: Vec<&str> = block.iter().map(|&i| ls[i].text).collect();
        let (code, out, err) = simulate(&path);
        assert_eq!(
            code,
            Some(0),
            "block {shown:?} of examples/scenario.toml, uncommented, fails: {err}"
        );
        assert_ne!(
            out, base,
            "block {shown:?} of examples/scenario.toml, uncommented, changes nothing"
        );
    }
}

#[test]
fn an_unknown_key_in_the_example_is_rejected() {
    // The control for the test above: a key the schema lacks is an error
    // naming it, so "runs" above means "the key is part of the schema".
    let text = example().replace("[solver]\n", "[solver]\nno_such_key = 1\n");
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).expect("write");
    let (code, _, err) = simulate(&path);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no_such_key"), "{err}");
}

#[test]
fn the_documented_commands_run_as_written() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenario.toml");
    let dir = tempfile::tempdir().expect("tmp");
    for extra in [
        &["--t-end", "5"][..],
        &["--t-end", "5", "--method", "rk4", "--step", "1e-3"][..],
    ] {
        Command::cargo_bin("dpend")
            .expect("binary")
            .args(["simulate", "--config"])
            .arg(&file)
            .args(extra)
            .arg("-o")
            .arg(dir.path().join("run.csv"))
            .assert()
            .success();
    }
}
