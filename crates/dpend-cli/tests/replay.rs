//! `dpend replay`, end to end: the real recordings, the outputs, and bad
//! input (exit 2, nothing written).

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn repo(path: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
        .display()
        .to_string()
}

const HEADER: &str = "t,q1,q2,qd1,qd2,q1_sim,q2_sim,qd1_sim,qd2_sim,tau1,tau2,error_q1,error_q2";

fn rows(text: &str) -> Vec<Vec<f64>> {
    let mut lines = text.lines();
    assert_eq!(lines.next().expect("header"), HEADER);
    lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect()
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for x in v {
        s += x * x;
        n += 1.0;
    }
    (s / n).sqrt()
}

/// The files in `dir` (to see that nothing, not even a temporary file, was
/// left behind).
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn replays_trajectory_00_as_the_rigs_own_simulator_does() {
    let dir = tempfile::tempdir().expect("tmp");
    let (csv, png) = (dir.path().join("r.csv"), dir.path().join("r.png"));
    dpend()
        .args(["replay", "--log", &repo("data/dfki/trajectory_00.csv")])
        .args(["--params", &repo("data/dfki/model_parameters.yml")])
        .arg("--output")
        .arg(&csv)
        .arg("--png")
        .arg(&png)
        .assert()
        .success()
        .stdout("")
        .stderr(predicate::str::contains("4993 rows"))
        .stderr(predicate::str::contains(
            "columns used: time (time); pos_meas1, pos_meas2 (angles); vel_meas1, vel_meas2 \
             (velocities); tau_meas1, tau_meas2 (measured torque)",
        ))
        .stderr(predicate::str::contains(
            "link 2's inertia about its centre of mass is negative",
        ))
        .stderr(
            predicate::str::is_match(
                r"whole \(10 s\) +4993 +0\.0846 +0\.1471 +0\.0801 +0\.1140 +0\.2499 +-0\.1002",
            )
            .expect("regex"),
        )
        .stderr(predicate::str::is_match(r"0\.5 s +243 +0\.0626").expect("regex"));
    let r = rows(&std::fs::read_to_string(&csv).expect("csv"));
    assert_eq!(r.len(), 4993);
    // The first row is the start: simulated = measured.
    assert_eq!(r[0][1..5], r[0][5..9]);
    // The errors from the columns themselves, against the rig's simulator
    // (crates/dpend-rig/tests/data/rig_simulator.txt: 0.084646542,
    // 0.114024400) and the issue's figures 0.085 and 0.114.
    for (j, want) in [(0, 0.084646542), (1, 0.114024400)] {
        let e = rms(r.iter().map(|row| row[5 + j] - row[1 + j]));
        assert!((e - want).abs() < 1e-5, "joint {j}: {e}");
        assert_eq!(rms(r.iter().map(|row| row[11 + j])), e);
    }
    // A real picture of the default size.
    let decoder = png::Decoder::new(std::fs::File::open(&png).expect("png"));
    let reader = decoder.read_info().expect("a PNG");
    assert_eq!((reader.info().width, reader.info().height), (1000, 1000));
    assert_eq!(files(dir.path()), ["r.csv", "r.png"]);
}

#[test]
fn json_to_stdout_carries_the_table_and_the_columns() {
    let out = dpend()
        .args(["replay", "--log", &repo("data/dfki/trajectory_01.csv")])
        .args(["--params", &repo("data/dfki/model_parameters.yml")])
        .args(["--format", "json", "--quiet"])
        .assert()
        .success()
        .stderr("")
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["meta"]["columns_used"][5], "tau_meas1");
    assert_eq!(v["meta"]["layout"], "platform");
    assert_eq!(v["meta"]["params"]["Ir"], 9.937281205437459e-05);
    assert_eq!(v["columns"].as_array().expect("columns").len(), 13);
    let rows = v["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 4974);
    let w = v["summary"]["windows"].as_array().expect("windows");
    assert_eq!(w.len(), 4);
    assert_eq!(w[3]["window_s"], serde_json::Value::Null);
    assert_eq!(w[0]["window_s"], 0.5);
    // trajectory_01 against the rig's simulator: 0.060648891, 0.070542208.
    let whole = &w[3]["rms"];
    assert!((whole["q1"].as_f64().expect("q1") - 0.060648891).abs() < 1e-5);
    assert!((whole["q2"].as_f64().expect("q2") - 0.070542208).abs() < 1e-5);
    let e: f64 = rms(rows.iter().map(|r| r[11].as_f64().expect("number")));
    assert_eq!(e, whole["q1"].as_f64().expect("q1"));
}

/// `--angle-offset`: fitted, the error of trajectory_00 loses its bias
/// (0.080, −0.100 rad as logged) and falls to 0.025, 0.051 rad; given, the
/// rows are the log's angles less it; the summary carries the mean and the
/// standard deviation of the error (`rms² = mean² + sd²`).
#[test]
fn angle_offsets_fitted_and_given() {
    let run = |offset: &str| -> serde_json::Value {
        let out = dpend()
            .args(["replay", "--log", &repo("data/dfki/trajectory_00.csv")])
            .args(["--params", &repo("data/dfki/model_parameters.yml")])
            .args(["--format", "json", "--angle-offset", offset])
            .assert()
            .success()
            .stderr(predicate::str::contains("angle offsets"))
            .get_output()
            .stdout
            .clone();
        serde_json::from_slice(&out).expect("json")
    };
    let first_q = [1.907377737087046e-4, 5.722133211261138e-4];
    let v = run("fit");
    let a = &v["meta"]["angle_offset"];
    assert_eq!(a["fitted"], true);
    let d = [a["q1"].as_f64().expect("q1"), a["q2"].as_f64().expect("q2")];
    assert!(
        (-0.09..-0.07).contains(&d[0]) && (0.09..0.11).contains(&d[1]),
        "{a}"
    );
    let whole = &v["summary"]["windows"][3];
    let num = |x: &serde_json::Value| x.as_f64().expect("number");
    for (j, k) in ["q1", "q2"].iter().enumerate() {
        let (r, m, sd) = (
            num(&whole["rms"][k]),
            num(&whole["mean"][k]),
            num(&whole["sd"][k]),
        );
        assert!(r < [0.03, 0.06][j], "{whole}");
        assert!(m.abs() < 0.002, "{whole}");
        assert!((r * r - (m * m + sd * sd)).abs() < 1e-12, "{whole}");
        // Row 0: the log's first angle less the offset, simulated = measured.
        let row0 = &v["rows"][0];
        assert!((num(&row0[1 + j]) - (first_q[j] - d[j])).abs() < 1e-15);
        assert_eq!(row0[1 + j], row0[5 + j]);
    }
    let v = run("-0.08,0.1");
    assert_eq!(v["meta"]["angle_offset"]["fitted"], false);
    assert_eq!(v["meta"]["angle_offset"]["q1"], -0.08);
    let row0 = &v["rows"][0];
    assert!((num(&row0[2]) - (first_q[1] - 0.1)).abs() < 1e-15);
    assert!(num(&v["summary"]["windows"][3]["rms"]["q1"]) < 0.03);
}

#[test]
fn the_other_torque_hold_and_integrator() {
    let run = |extra: &[&str]| {
        let out = dpend()
            .args(["replay", "--log", &repo("data/dfki/trajectory_00.csv")])
            .args(["--params", &repo("data/dfki/model_parameters.yml")])
            .args(extra)
            .assert()
            .success();
        let o = out.get_output();
        (
            rows(&String::from_utf8_lossy(&o.stdout)),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (r, err) = run(&["--torque", "commanded"]);
    assert!(
        err.contains("tau_con1, tau_con2 (commanded torque)"),
        "{err}"
    );
    assert!(rms(r.iter().map(|x| x[11])) > 0.1);
    let (r, err) = run(&[
        "--method", "dopri5", "--rtol", "1e-8", "--atol", "1e-8", "--hold", "linear",
    ]);
    assert!(
        err.contains("dopri5 (rtol 1e-8, atol 1e-8), stopping at every log time"),
        "{err}"
    );
    assert!(err.contains("interpolated linearly"), "{err}");
    let e = rms(r.iter().map(|x| x[11]));
    assert!((e - 0.0846).abs() < 0.003, "{e}");
}

/// A plain log of `n` rows, 2 ms apart, hanging still.
fn plain(n: usize, tau1: &str) -> String {
    let mut s = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    for k in 0..n {
        s.push_str(&format!("{},0.1,0,0,0,{tau1},0\n", k as f64 * 0.002));
    }
    s
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let params = repo("data/dfki/model_parameters.yml");
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).expect("write");
        p.display().to_string()
    };
    let good = write("good.csv", &plain(20, "0"));
    let back = write("back.csv", &plain(20, "0").replace("\n0.01,", "\n0.001,"));
    let nan = write(
        "nan.csv",
        &plain(20, "0").replace("\n0.012,0.1", "\n0.012,NaN"),
    );
    let short = write("short.csv", &plain(3, "0"));
    let missing = write(
        "missing.csv",
        &plain(20, "0").replace("vel2,", "velocity2,"),
    );
    let bad_params = write(
        "bad.yml",
        &std::fs::read_to_string(&params)
            .expect("yml")
            .replace("m1: 0.64", "m1: -0.64"),
    );
    // An older output that a failed run must leave as it was.
    std::fs::write(d.join("out.csv"), "old").expect("old");
    let before = files(d);
    // The flags, what the message says, and the file it names.
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (vec!["--log", &back, "--params", &params], "line 7", &back),
        (vec!["--log", &nan, "--params", &params], "line 8", &nan),
        (
            vec!["--log", &short, "--params", &params],
            "3 data rows",
            &short,
        ),
        (
            vec!["--log", &missing, "--params", &params],
            "lacks the column vel2",
            &missing,
        ),
        (
            vec!["--log", &good, "--params", &bad_params],
            "`m1`",
            &bad_params,
        ),
        (
            vec!["--log", &good, "--params", "no-such.yml"],
            "cannot read",
            "no-such.yml",
        ),
        (
            vec!["--log", "no-such.csv", "--params", &params],
            "cannot read",
            "no-such.csv",
        ),
        (
            vec!["--log", &good, "--params", &params, "--torque", "commanded"],
            "plain layout",
            &good,
        ),
        (
            vec!["--log", &good, "--params", &params, "--rtol", "1e-6"],
            "--method dopri5",
            "",
        ),
        (
            vec![
                "--log", &good, "--params", &params, "--method", "dopri5", "--rtol", "2",
            ],
            "rtol",
            "",
        ),
        (
            vec!["--log", &good, "--params", &params, "--angle-offset", "3,0"],
            "--angle-offset 3,0: give two angles in rad",
            "",
        ),
        (
            vec!["--log", &good, "--params", &params, "--angle-offset", "0.1"],
            "--angle-offset 0.1",
            "",
        ),
        (
            vec![
                "--log",
                &good,
                "--params",
                &params,
                "--angle-offset",
                "nan,0",
            ],
            "a quarter turn",
            "",
        ),
    ];
    for (args, what, file) in &cases {
        dpend()
            .arg("replay")
            .args(args)
            .arg("--output")
            .arg(d.join("out.csv"))
            .arg("--png")
            .arg(d.join("out.png"))
            .assert()
            .code(2)
            .stdout("")
            .stderr(predicate::str::contains(*what))
            .stderr(predicate::str::contains(*file));
        assert_eq!(files(d), before, "{args:?}");
        assert_eq!(
            std::fs::read_to_string(d.join("out.csv")).expect("old"),
            "old"
        );
    }
    for (flags, what) in [
        (vec!["--output", "x.txt"], "name a .csv or .json file"),
        (vec!["--output", "x.csv", "--format", "json"], "contradicts"),
        (vec!["--png", "x.gif"], ".png or .svg"),
    ] {
        dpend()
            .current_dir(d)
            .args(["replay", "--log", &good, "--params", &params])
            .args(flags)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(what));
        assert_eq!(files(d), before);
    }
}

#[test]
fn a_blow_up_exits_1_naming_the_time_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let log = d.join("huge.csv");
    std::fs::write(&log, plain(20, "1e200")).expect("log");
    let params = d.join("nolimit.yml");
    std::fs::write(
        &params,
        std::fs::read_to_string(repo("data/dfki/model_parameters.yml"))
            .expect("yml")
            .replace("tl1: 10.0", "tl1: .inf"),
    )
    .expect("params");
    dpend()
        .arg("replay")
        .arg("--log")
        .arg(&log)
        .arg("--params")
        .arg(&params)
        .arg("--output")
        .arg(d.join("out.csv"))
        .assert()
        .code(1)
        .stderr(predicate::str::contains("huge.csv"))
        .stderr(
            predicate::str::is_match(r"non-finite \(the model blew up\) at t = [0-9.e-]+ s")
                .expect("regex"),
        );
    assert_eq!(files(d), ["huge.csv", "nolimit.yml"]);
    // With the rig's limit the torque is clipped, and the run says so.
    dpend()
        .arg("replay")
        .arg("--log")
        .arg(&log)
        .args(["--params", &repo("data/dfki/model_parameters.yml")])
        .assert()
        .success()
        .stderr(predicate::str::contains(
            "20 of 20 rows of tau1 exceed the torque limit tl1 = 10 N m and were clipped",
        ));
}
