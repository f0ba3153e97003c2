//! The fuzz targets' corpora as a plain regression test: every file of
//! `fuzz/corpus/<target>/` (the seeds) and `fuzz/regressions/<target>/`
//! (inputs that once failed, kept) goes through the function its target
//! fuzzes (`fuzz/src/lib.rs`, included here), which panics on a defect.
//! Long runs with coverage guidance: `fuzz/README.md`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../../../fuzz/src/lib.rs"]
mod targets;

use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

#[test]
fn every_corpus_and_regression_file_passes_its_target() {
    for (name, target) in targets::TARGETS {
        let seeds = files(&fuzz_dir().join("corpus").join(name));
        assert!(
            seeds.len() >= 2,
            "fuzz/corpus/{name}/ has {} seeds: give every target a few valid inputs",
            seeds.len()
        );
        for f in seeds
            .iter()
            .chain(&files(&fuzz_dir().join("regressions").join(name)))
        {
            let bytes = std::fs::read(f).unwrap();
            let run = std::panic::catch_unwind(|| target(&bytes));
            assert!(
                run.is_ok(),
                "fuzz target {name} panicked on {}",
                f.display()
            );
        }
    }
    // Every target has a binary in fuzz/fuzz_targets/ (the list is the one
    // fuzz/run.sh and the corpus test go by).
    for (name, _) in targets::TARGETS {
        let bin = fuzz_dir().join("fuzz_targets").join(format!("{name}.rs"));
        assert!(bin.is_file(), "{} is missing", bin.display());
    }
}

/// The seeds are valid inputs (so that the fuzzer starts deep inside the
/// formats, not at their first byte): each parses with the parser its
/// target fuzzes.
#[test]
fn the_seeds_are_valid_inputs() {
    let seeds = |name: &str| files(&fuzz_dir().join("corpus").join(name));
    let text = |p: &Path| std::fs::read_to_string(p).unwrap();
    for p in seeds("scenario") {
        dpend_cli::scenario::parse_scenario(&text(&p), &p.display().to_string()).unwrap();
    }
    for p in seeds("torque_table") {
        dpend::models::Table::from_csv(&text(&p)).unwrap();
    }
    for p in seeds("npy") {
        dpend_cli::npy::parse(&std::fs::read(&p).unwrap()).unwrap();
    }
    for p in seeds("side_file") {
        dpend_cli::merge::parse_side(&std::fs::read(&p).unwrap()).unwrap();
    }
    for p in seeds("protocol") {
        for line in text(&p).lines() {
            let msg = dpend_server::protocol::Incoming::Text(line.as_bytes());
            dpend_server::protocol::decode(msg, 16 * 1024)
                .unwrap_or_else(|e| panic!("{}: {line}: {e:?}", p.display()));
        }
    }
    for p in seeds("drive_spec") {
        let bytes = std::fs::read(&p).unwrap();
        let (which, spec) = bytes.split_first().unwrap();
        let spec = std::str::from_utf8(spec).unwrap();
        let joint = dpend::models::Joint::Shoulder;
        let ok = match (which >> 1) % 4 {
            0 => dpend_cli::scenario::parse_friction(joint, spec).is_ok(),
            1 => dpend_cli::scenario::parse_torque(joint, spec).is_ok(),
            2 => dpend_cli::scenario::parse_pivot(spec).is_ok(),
            _ => dpend_cli::scenario::nums(spec, "seed", 1..=3).is_ok(),
        };
        assert!(ok, "{}: {spec}", p.display());
    }
}
