//! `dpend indicators` end to end: the library's run of the same orbit, the
//! verdicts theory gives for a regular orbit and problem S, and bad input
//! (exit 2, nothing written).
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use dpend::analysis::lyapunov::{indicators, IndicatorOptions};
use dpend::models::Pendulum;
use predicates::prelude::*;

fn dpend() -> Command {
    Command::cargo_bin("dpend").unwrap()
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = dpend()
        .args(["indicators", "--format", "json", "-q"])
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
fn the_rows_are_the_library_run_and_the_summary_tells_regular_from_chaotic() {
    let v = json_of(&["--preset", "problem-s", "--t-end", "60"]);
    let cols: Vec<&str> = v["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        cols,
        [
            "t",
            "megno",
            "mean_megno",
            "ln_norm",
            "fli",
            "sali",
            "gali2",
            "gali3",
            "gali4"
        ]
    );
    // The same orbit through the library (problem S: m = l = 1, g = 9.81).
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let o = IndicatorOptions {
        duration: 60.0,
        ..IndicatorOptions::default()
    };
    let r = indicators(&p, 0.0, [2.0, 2.5, 0.0, 0.0], &o).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), r.history.len());
    for (row, s) in rows.iter().zip(&r.history) {
        let row: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let want = [
            s.t,
            s.megno,
            s.mean_megno,
            s.ln_norm,
            s.fli,
            s.sali,
            s.gali[0],
            s.gali[1],
            s.gali[2],
        ];
        assert_eq!(row, want);
    }
    let sum = &v["summary"];
    assert!(sum["mean_megno"].as_f64().unwrap() > 20.0);
    assert!(sum["sali_floor_time"].as_f64().is_some());
    assert!(sum["zero_one_k"].as_f64().unwrap() > 0.8);
    // A regular orbit: <Y> near 2, SALI above the floor.
    let v = json_of(&[
        "--theta1", "0.5", "--theta2", "-0.5", "--t-end", "400", "--tau", "1",
    ]);
    let sum = &v["summary"];
    assert!(
        (sum["mean_megno"].as_f64().unwrap() - 2.0).abs() < 0.2,
        "{sum}"
    );
    assert!(sum["sali_floor_time"].is_null() && sum["sali"].as_f64().unwrap() > 1e-3);
    assert!(sum["zero_one_k"].as_f64().unwrap() < 0.3, "{sum}");
}

#[test]
fn bad_input_is_refused_naming_the_option_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ind.csv");
    let o = out.to_string_lossy().into_owned();
    for (args, field) in [
        (vec!["--tau", "0"], "tau"),
        (vec!["--tau", "nan"], "tau"),
        (vec!["--t-end", "-1"], "t_end"),
        (vec!["--t-end", "5", "--tau", "10"], "tau"),
        (vec!["--floor", "1"], "floor"),
        (vec!["--method", "rk4"], "adaptive"),
        (vec!["--rtol", "2"], "rtol"),
    ] {
        dpend()
            .args(["indicators", "--preset", "problem-s", "-o", &o])
            .args(&args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(field));
        assert!(!out.exists(), "{args:?} wrote a file");
    }
    // Too short for the 0–1 test: said so, the rest is reported.
    dpend()
        .args([
            "indicators",
            "--preset",
            "problem-s",
            "--t-end",
            "10",
            "-o",
            &o,
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("0–1 test not run"));
    assert!(out.exists());
}
