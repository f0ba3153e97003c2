//! `dpend control`, end to end: LQR designs, closed-loop runs, robustness
//! tables, and bad input (exit 2, nothing written).

use assert_cmd::Command;
use nalgebra::DMatrix;
use predicates::prelude::*;
use std::path::Path;

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn matrix(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("matrix");
    let (n, m) = (rows.len(), rows[0].len());
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

#[test]
fn lqr_json_is_a_stabilising_riccati_solution() {
    for input in ["shoulder", "elbow", "both"] {
        let out = dpend()
            .args(["control", "lqr", "--about", "up-up", "--input", input])
            .args(["--q", "10,10,1,1", "--r", "1", "--format", "json"])
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let (a, b, k, s) = (
            matrix(&doc["A"]),
            matrix(&doc["B"]),
            matrix(&doc["K"]),
            matrix(&doc["S"]),
        );
        let (q, r) = (matrix(&doc["Q"]), matrix(&doc["R"]));
        // The CARE, evaluated here: AᵀS + SA − SBR⁻¹BᵀS + Q = 0, K = R⁻¹BᵀS.
        let rinv = r.clone().try_inverse().expect("R");
        let res = a.transpose() * &s + &s * &a - &s * &b * &rinv * b.transpose() * &s + &q;
        assert!(
            res.norm() < 1e-8 * s.norm(),
            "{input}: residual {}",
            res.norm()
        );
        assert!((&k - &rinv * b.transpose() * &s).norm() < 1e-10 * k.norm());
        let eig = (&a - &b * &k).complex_eigenvalues();
        assert!(eig.iter().all(|z| z.re < 0.0), "{input}: {eig}");
        let printed: Vec<[f64; 2]> =
            serde_json::from_value(doc["eigenvalues"].clone()).expect("eig");
        let mut re: Vec<f64> = eig.iter().map(|z| z.re).collect();
        let mut pre: Vec<f64> = printed.iter().map(|z| z[0]).collect();
        re.sort_by(f64::total_cmp);
        pre.sort_by(f64::total_cmp);
        for (x, y) in re.iter().zip(&pre) {
            assert!(
                (x - y).abs() < 1e-8 * x.abs().max(1.0),
                "{input}: {re:?} vs {pre:?}"
            );
        }
        assert!(doc["residual"].as_f64().expect("residual") < 1e-10);
    }
    // Text and MATLAB formats.
    dpend()
        .args(["control", "lqr", "--input", "elbow"])
        .assert()
        .success()
        .stdout(
            predicate::str::contains("K =")
                .and(predicate::str::contains("closed-loop eigenvalues")),
        );
    dpend()
        .args([
            "control", "lqr", "--input", "both", "--period", "0.002", "--format", "matlab",
        ])
        .assert()
        .success()
        .stdout(
            predicate::str::contains("K = [")
                .and(predicate::str::contains("% dpend control lqr: discrete")),
        );
}

#[test]
fn a_closed_loop_run_catches_the_pendulum_within_its_torque_limit() {
    let dir = tempfile::tempdir().expect("tmp");
    let (csv, png) = (dir.path().join("run.csv"), dir.path().join("run.png"));
    dpend()
        .args([
            "control",
            "simulate",
            "--controller",
            "lqr",
            "--input",
            "both",
        ])
        .args([
            "--torque-limit",
            "30",
            "--t-end",
            "6",
            "--start",
            "3.0,0.1,0,0",
        ])
        .arg("-o")
        .arg(&csv)
        .arg("--png")
        .arg(&png)
        .assert()
        .success()
        .stderr(predicate::str::contains("success (at upright) yes"));
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header[0], "t");
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 3001); // 6 s at 500 Hz, both ends
    for r in &rows {
        for j in 1..=2 {
            let (cmd, app) = (r[col(&format!("tau{j}_cmd"))], r[col(&format!("tau{j}"))]);
            assert!((app - cmd.clamp(-30.0, 30.0)).abs() < 1e-12, "{cmd} {app}");
        }
    }
    let last = rows.last().expect("rows");
    assert!((last[col("q1")] - std::f64::consts::PI).abs() < 1e-4 && last[col("q2")].abs() < 1e-4);
    assert!(std::fs::metadata(&png).expect("png").len() > 10_000);
    // JSON to stdout-free file, with the metrics.
    let json = dir.path().join("run.json");
    dpend()
        .args([
            "control",
            "simulate",
            "--controller",
            "pd",
            "--input",
            "both",
            "--about",
            "down-down",
        ])
        .args([
            "--start",
            "0.3,-0.2,0,0",
            "--kp",
            "20,20",
            "--kd",
            "4,4",
            "--t-end",
            "3",
            "-q",
        ])
        .arg("-o")
        .arg(&json)
        .assert()
        .success();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(doc["controller"], "pd");
    assert!(doc["metrics"]["max_torque"].as_f64().expect("max") > 0.0);
}

/// Stiction in the plant (the friction flags of `dpend simulate`, exact
/// law): the CSV gains each joint's mode, the JSON the switch counts; a
/// joint held beyond its load does not move; a seeded noisy run repeats
/// byte for byte.
#[test]
fn a_stick_slip_plant_in_the_loop() {
    let dir = tempfile::tempdir().expect("tmp");
    let csv = dir.path().join("run.csv");
    // The platform with 0.15 / 0.2 N m stiction in both joints.
    let config = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/acrobot-stiction.toml"
    );
    let base = [
        "control",
        "simulate",
        "--config",
        config,
        "--controller",
        "lqr",
        "--input",
        "both",
        "--q",
        "100,100,0.1,0.1",
        "--start",
        "3.2,-0.1,0,0",
        "--t-end",
        "3",
    ];
    dpend()
        .args(base)
        .arg("-o")
        .arg(&csv)
        .assert()
        .success()
        .stderr(predicate::str::contains("stick-slip switches"))
        .stderr(predicate::str::contains("final modes stick/stick"));
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header[header.len() - 2..], ["shoulder_mode", "elbow_mode"]);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 1501);
    let last = rows.last().expect("rows");
    let n = header.len();
    assert_eq!((last[n - 2], last[n - 1]), (0.0, 0.0));
    assert_eq!((last[3], last[4]), (0.0, 0.0)); // locked: velocities exactly 0
                                                // Caught near upright, with an offset (the stiction's deadband).
    let e = (last[1] - std::f64::consts::PI).abs().max(last[2].abs());
    assert!(e < 0.05 && e > 1e-4, "{e}");
    // A shoulder that cannot break away: its angle stays put to the bit.
    let json = dir.path().join("run.json");
    dpend()
        .args(base)
        .args(["--shoulder-friction", "0,100,100", "-q"])
        .arg("-o")
        .arg(&json)
        .assert()
        .success();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(doc["switches"]["shoulder"], 0);
    let q1: Vec<f64> = serde_json::from_value(doc["q1"].clone()).expect("q1");
    assert!(q1.iter().all(|&q| q == 3.2));
    let modes: Vec<i64> = serde_json::from_value(doc["shoulder_mode"].clone()).expect("modes");
    assert!(modes.iter().all(|&m| m == 0));
    // Reproducible: the same seed, the same bytes.
    let run = |seed: &str| {
        dpend()
            .args(base)
            .args(["--noise", "0.001,0.01,0.05", "--delay", "0.003"])
            .args(["--time-constant", "0.005", "--seed", seed, "-q"])
            .output()
            .expect("run")
    };
    let (a, b, c) = (run("4"), run("4"), run("5"));
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert_eq!(a.stdout, b.stdout);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn robustness_table_rows() {
    let out = dpend()
        .args([
            "control",
            "robustness",
            "--controller",
            "lqr",
            "--input",
            "both",
            "--t-end",
            "3",
        ])
        .args([
            "--runs",
            "3",
            "--model-error",
            "0.1",
            "--velocity-noise",
            "0.01",
        ])
        .args(["--torque-noise", "none", "--delays", "0.002"])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "stress,level,successes,runs,rate,mean_swingup_time"
    );
    assert_eq!(lines.len(), 5, "{text}");
    assert!(lines[1].starts_with("nominal,0,3,3,1,"), "{text}");
}

/// `--png`: one bar per stress level, each as long as its success rate
/// (measured in pixels of the bar's colour against the nominal bar), beside
/// the table.
#[test]
fn robustness_bars_are_the_success_rates() {
    let dir = tempfile::tempdir().expect("tmp");
    let (csv, png) = (dir.path().join("r.csv"), dir.path().join("r.png"));
    let out = dpend()
        .args([
            "control",
            "robustness",
            "--controller",
            "lqr",
            "--input",
            "both",
        ])
        .args([
            "--t-end",
            "2",
            "--runs",
            "4",
            "--model-error",
            "0.9",
            "--velocity-noise",
            "20",
        ])
        .args(["--torque-noise", "none", "--delays", "0.3", "-o"])
        .arg(&csv)
        .arg("--png")
        .arg(&png)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = std::fs::read_to_string(&csv).expect("table");
    let rates: Vec<f64> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).expect("rate").parse().expect("number"))
        .collect();
    assert_eq!(rates.len(), 4);
    assert!(
        rates[0] == 1.0 && rates.iter().any(|r| *r < 1.0),
        "{rates:?}"
    );
    let dec = png::Decoder::new(std::fs::File::open(&png).expect("png"));
    let mut reader = dec.read_info().expect("header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("frame");
    assert_eq!((info.width, info.height), (900, 140 + 46 * 4));
    let ch = info.color_type.samples();
    let px = |x: u32, y: u32| {
        let i = (y as usize * info.width as usize + x as usize) * ch;
        [buf[i], buf[i + 1], buf[i + 2]]
    };
    // The longest run of each group colour in any row: the bar's length.
    let colours = [[0u8, 114, 178], [213, 94, 0], [0, 158, 115], [230, 159, 0]];
    let longest = |c: [u8; 3]| {
        (0..info.height)
            .map(|y| (0..info.width).filter(|x| px(*x, y) == c).count())
            .max()
            .unwrap_or(0) as f64
    };
    let full = longest(colours[0]);
    assert!(full > 300.0, "nominal bar {full} px");
    // Groups: nominal, model error, velocity noise, delay (torque noise none).
    for (k, c) in colours.iter().enumerate().skip(1) {
        let want = rates[k] * full;
        let got = longest(*c);
        assert!(
            (got - want).abs() <= 2.0,
            "bar {k}: {got} px, rate {} of {full}",
            rates[k]
        );
    }
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("x.csv");
    let cases: &[(&[&str], &str)] = &[
        (&["--torque-limit", "0"], "torque_limit"),
        (&["--torque-limit", "1,2,3"], "one value or two"),
        (&["--noise", "-1,0"], "noise.angle"),
        (&["--noise", "1"], "ANGLE,VELOCITY"),
        (&["--delay", "20"], "shorter than the run"),
        (&["--rate", "0"], "rate"),
        (&["--t-end", "-1"], "t_end"),
        (&["--q", "1,1,-1,1"], "positive semidefinite"),
        (&["--q", "1,2,3"], "--q has 3 values"),
        (&["--r", "0"], "positive definite"),
        (&["--controller", "swingup", "--input", "both"], "acrobot"),
        (&["--controller", "pd", "--computed-torque"], "--input both"),
        (&["--controller", "table"], "--table-shoulder"),
        (&["--start", "1,2"], "--start"),
        (&["--elbow-torque", "constant:1"], "drives the joints"),
        (&["--substeps", "0"], "substeps"),
        (&["--t-end", "5000"], "2·10⁶ samples"),
        (&["--shoulder-friction", "0,-1,2"], "shoulder.kinetic"),
        (&["--elbow-friction", "0,1,0.5"], "elbow.breakaway"),
        (&["--shoulder-friction", "0,1,-2"], "shoulder.breakaway"),
        (
            &["--shoulder-friction", "0,1,2", "--tolerance", "0"],
            "tolerance",
        ),
        (
            &["--shoulder-friction", "0,1,2", "--tolerance", "nan"],
            "tolerance",
        ),
    ];
    for (args, msg) in cases {
        dpend()
            .args(["control", "simulate"])
            .args(*args)
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(*msg));
        assert!(
            files(dir.path()).is_empty(),
            "{args:?} left {:?}",
            files(dir.path())
        );
    }
    dpend()
        .args([
            "control", "lqr", "--m1", "1", "--g", "0", "--input", "elbow",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not stabilisable"));
    dpend()
        .args(["control", "lqr", "--hold", "1,0", "--input", "elbow"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("needs a shoulder torque"));
}

#[test]
fn roa_map_npy_side_file_and_picture() {
    let dir = tempfile::tempdir().expect("tmp");
    let npy = dir.path().join("roa.npy");
    let png = dir.path().join("roa.png");
    dpend()
        .args(["control", "roa", "--input", "both", "--torque-limit", "3"])
        .args([
            "--x",
            "q1=2.6:3.7:6",
            "--y",
            "q2=-0.6:0.6:5",
            "--t-end",
            "3",
            "-q",
        ])
        .arg("-o")
        .arg(&npy)
        .arg("--png")
        .arg(&png)
        .assert()
        .success();
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("roa.json")).expect("side"))
            .expect("json");
    assert_eq!(side["shape"], serde_json::json!([5, 6]));
    assert_eq!(side["torque_limit"], serde_json::json!([3.0, 3.0]));
    // The NPY: a header, then 30 float64 values; the start at the target
    // (q1 = π is not on the grid, the nearest settles fast) is caught.
    let bytes = std::fs::read(&npy).expect("npy");
    assert!(bytes.starts_with(b"\x93NUMPY"));
    let data = &bytes[bytes.len() - 30 * 8..];
    let v: Vec<f64> = data
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let caught = v.iter().filter(|x| !x.is_nan()).count();
    assert_eq!(side["caught"].as_u64(), Some(caught as u64));
    assert!(caught > 0, "{v:?}");
    assert!(std::fs::metadata(&png).expect("png").len() > 5_000);
    // Bad axes: exit 2, nothing written.
    let out = dir.path().join("bad.npy");
    for (x, y, msg) in [
        ("q1=0:1:4", "theta2=0:1:4", "must both be absolute"),
        ("q1=0:1:4", "q1=0:1:4", "give two coordinates"),
        ("q3=0:1:4", "q1=0:1:4", "NAME=FROM:TO:N"),
        ("q1=0:1:0", "q2=0:1:4", "NAME=FROM:TO:N"),
        ("q1=0:1:4096", "q2=0:1:4096", "at most 2048²"),
    ] {
        dpend()
            .args(["control", "roa", "--x", x, "--y", y])
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(msg));
        assert!(!out.exists());
    }
}
