//! `dpend orbits` end to end: one orbit against the library's, its
//! trajectory closing on itself, a search without duplicates, a family with
//! its bifurcation, the orbits drawn on `dpend plot poincare`, and bad input
//! (exit 2, nothing written).
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use dpend::analysis::orbits::{find_periodic_orbit, OrbitOptions};
use dpend::models::Pendulum;
use predicates::prelude::*;

fn dpend() -> Command {
    Command::cargo_bin("dpend").unwrap()
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = dpend()
        .args(["orbits", "--format", "json", "-q"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn one_orbit_is_the_library_s_and_its_trajectory_closes() {
    let v = json_of(&["--energy", "-20", "--seed", "0,1.2", "--dt", "0.05"]);
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let o = find_periodic_orbit(&p, -20.0, [0.0, 1.2], &OrbitOptions::default()).unwrap();
    let s = &v["summary"];
    assert_eq!(s["period"].as_f64().unwrap(), o.period);
    assert_eq!(s["stability"], "elliptic");
    let rows = v["rows"].as_array().unwrap();
    let row = |i: usize| -> Vec<f64> {
        rows[i]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (first, last) = (row(0), row(rows.len() - 1));
    assert_eq!(first[0], 0.0);
    assert_eq!(last[0], o.period);
    // theta1, theta2, omega1, omega2 back where they started.
    for c in 1..5 {
        assert!(
            (last[c] - first[c]).abs() < 1e-9,
            "column {c}: {} vs {}",
            last[c],
            first[c]
        );
    }
}

#[test]
fn a_search_reports_each_orbit_once_and_a_family_finds_its_bifurcation() {
    let v = json_of(&[
        "--energy",
        "-10",
        "--seed-angle",
        "-1.2:1.2:6",
        "--seed-omega",
        "-5:3:6",
    ]);
    let orbits = v["summary"]["orbits"].as_array().unwrap();
    assert!(orbits.len() >= 3, "{}", orbits.len());
    let mut keys: Vec<(i64, i64, i64)> = orbits
        .iter()
        .map(|o| {
            let pt = &o["section_points"][0];
            (
                (o["period"].as_f64().unwrap() * 1e6).round() as i64,
                (pt[0].as_f64().unwrap() * 1e5).round() as i64,
                (pt[1].as_f64().unwrap() * 1e5).round() as i64,
            )
        })
        .collect();
    let n = keys.len();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), n, "a duplicate orbit");
    for o in orbits {
        assert!(o["residual"].as_f64().unwrap() < 1e-10);
        let det = {
            let d = &o["dp"];
            let g = |i: usize, j: usize| d[i][j].as_f64().unwrap();
            g(0, 0) * g(1, 1) - g(0, 1) * g(1, 0)
        };
        assert!((det - 1.0).abs() < 1e-7, "det DP = {det}");
    }
    // The in-phase family from E = −20 to 12: a multiplier crosses +1 near 10.196.
    let f = json_of(&["--energy", "-20", "--seed", "0,1.2", "--continue-to", "12"]);
    let rows = f["rows"].as_array().unwrap();
    let energies: Vec<f64> = rows.iter().map(|r| r[0].as_f64().unwrap()).collect();
    assert!(energies.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(*energies.last().unwrap(), 12.0);
    let b = f["summary"]["bifurcations"].as_array().unwrap();
    assert_eq!(b.len(), 1, "{b:?}");
    assert!((b[0]["energy"].as_f64().unwrap() - 10.196).abs() < 1e-2);
    assert_eq!(b[0]["multiplier"].as_f64().unwrap(), 1.0);
}

#[test]
fn the_orbits_are_drawn_on_the_poincare_map_of_their_energy() {
    let dir = tempfile::tempdir().unwrap();
    let orb = dir.path().join("orb.json");
    dpend()
        .args([
            "orbits",
            "--energy",
            "-10",
            "--seed-angle",
            "-1.2:1.2:4",
            "--seed-omega",
            "-5:3:4",
        ])
        .args(["--format", "json", "-q", "-o"])
        .arg(&orb)
        .assert()
        .success();
    let (with, without) = (dir.path().join("with.png"), dir.path().join("without.png"));
    let map = [
        "plot",
        "poincare",
        "--energy",
        "-10",
        "--seed-angle",
        "-1.5:1.5:4",
        "--seed-omega",
        "-5:3:4",
        "--max-crossings",
        "50",
        "-q",
    ];
    dpend()
        .args(map)
        .arg("--orbits")
        .arg(&orb)
        .arg("-o")
        .arg(&with)
        .assert()
        .success();
    dpend().args(map).arg("-o").arg(&without).assert().success();
    assert_ne!(
        std::fs::read(&with).unwrap(),
        std::fs::read(&without).unwrap()
    );
    // Another energy: refused, nothing written.
    let other = dir.path().join("other.png");
    dpend()
        .args([
            "plot",
            "poincare",
            "--energy",
            "-5",
            "--max-crossings",
            "10",
            "--orbits",
        ])
        .arg(&orb)
        .arg("-o")
        .arg(&other)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("E = -10"));
    assert!(!other.exists());
}

#[test]
fn bad_requests_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let o = out.to_string_lossy().into_owned();
    for (args, says) in [
        (vec!["--seed", "0,1"], "--energy"),
        (vec!["--energy", "-10"], "--seed"),
        (
            vec!["--energy", "-10", "--seed", "0,1", "--seed-angle", "-1:1:3"],
            "exclude",
        ),
        (vec!["--energy", "-10", "--seed", "zero"], "seed"),
        (vec!["--energy", "-40", "--seed", "0,1"], "energy allows"),
        (vec!["--energy", "nan", "--seed", "0,1"], "energy"),
        (
            vec!["--energy", "-10", "--seed", "0,1", "--returns", "0"],
            "returns",
        ),
        (vec!["--energy", "-10", "--seed", "0,1", "--dt", "0"], "dt"),
        (
            vec!["--energy", "-10", "--seed", "0,1", "--tol", "2"],
            "tol",
        ),
        (
            vec![
                "--energy",
                "-10",
                "--seed-angle",
                "-1:1:3",
                "--seed-omega",
                "0:1:2",
                "--continue-to",
                "0",
            ],
            "continue",
        ),
    ] {
        dpend()
            .args(["orbits", "-o", &o])
            .args(&args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(says));
        assert!(!out.exists(), "{args:?} wrote a file");
    }
}
