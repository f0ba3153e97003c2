//! The `dpend` command, end to end (assert_cmd).

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::PathBuf;

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn csv_rows(out: &[u8]) -> Vec<Vec<f64>> {
    let text = String::from_utf8(out.to_vec()).expect("utf8");
    let mut lines = text.lines();
    assert_eq!(
        lines.next().expect("header"),
        "t,theta1,theta2,omega1,omega2,p1,p2,x1,y1,x2,y2,energy"
    );
    lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect()
}

#[test]
fn presets_lists_the_papers_runs() {
    dpend()
        .arg("presets")
        .assert()
        .success()
        .stdout(predicate::str::contains("paper-ode45"))
        .stdout(predicate::str::contains("paper-appendix-b"))
        .stdout(predicate::str::contains("paper-rods"))
        .stdout(predicate::str::contains("problem-s"));
}

#[test]
fn simulate_preset_csv() {
    let out = dpend()
        .args(["simulate", "--preset", "paper-appendix-b-tilted"])
        .assert()
        .success()
        .stderr(predicate::str::contains("steps"))
        .stderr(predicate::str::contains("relative energy drift"))
        .get_output()
        .stdout
        .clone();
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 2501);
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[2500][0], 25.0);
    // Geometry: the tip lies l1 + l2 = 3 from the pivot at most; the bobs
    // follow the angles (eq. 21 with l1 = 1, l2 = 2).
    let e0 = rows[0][11];
    for r in &rows {
        assert!((r[7] - r[1].sin()).abs() < 1e-12 && (r[8] + r[1].cos()).abs() < 1e-12);
        assert!((r[9] - r[1].sin() - 2.0 * r[2].sin()).abs() < 1e-12);
        assert!(
            (r[11] - e0).abs() / e0.abs() < 1e-7,
            "energy {} vs {e0}",
            r[11]
        );
    }
    // The motion is real: the tilted start falls.
    assert!(rows.iter().any(|r| r[1].cos() > 0.0));
}

#[test]
fn upright_start_warns_and_offers_the_tilted_preset() {
    dpend()
        .args(["simulate", "--preset", "paper-ode45", "--t-end", "1"])
        .assert()
        .success()
        .stderr(predicate::str::contains("unstable up-up equilibrium"))
        .stderr(predicate::str::contains("--preset paper-ode45-tilted"));
    dpend()
        .args([
            "simulate",
            "--theta1",
            "180",
            "--theta2",
            "0",
            "--degrees",
            "--t-end",
            "1",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("up-down"));
    dpend()
        .args([
            "simulate",
            "--preset",
            "paper-ode45",
            "--t-end",
            "1",
            "--quiet",
        ])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
}

#[test]
fn json_output_has_metadata_rows_and_summary() {
    let out = dpend()
        .args([
            "simulate",
            "--preset",
            "paper-rods",
            "--t-end",
            "2",
            "--dt",
            "0.5",
            "--format",
            "json",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["meta"]["model"]["kind"], "rods");
    assert_eq!(v["meta"]["solver"]["method"], "dopri5");
    assert_eq!(v["columns"][11], "energy");
    assert_eq!(v["rows"].as_array().expect("rows").len(), 5);
    assert!(v["summary"]["evaluations"].as_u64().expect("n") > 0);
    assert!(
        v["summary"]["relative_energy_drift_max"]
            .as_f64()
            .expect("d")
            < 1e-8
    );
    // The rods' coefficients are eq. 8–9's: J1 = 4/3, J2 = 1/3, K = 1/2.
    let c = &v["meta"]["model"]["coefficients"];
    assert!((c["J1"].as_f64().expect("J1") - 4.0 / 3.0).abs() < 1e-15);
    assert!((c["K"].as_f64().expect("K") - 0.5).abs() < 1e-15);
}

#[test]
fn degrees_and_radians_agree_and_flags_override_presets() {
    let a = dpend()
        .args([
            "simulate",
            "--theta1",
            "90",
            "--theta2",
            "45",
            "--omega1",
            "10",
            "--degrees",
            "--t-end",
            "1",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let b = dpend()
        .args([
            "simulate",
            "--theta1",
            &(std::f64::consts::FRAC_PI_2).to_string(),
        ])
        .args(["--theta2", &(std::f64::consts::FRAC_PI_4).to_string()])
        .args([
            "--omega1",
            &(10f64.to_radians()).to_string(),
            "--t-end",
            "1",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let (ra, rb) = (csv_rows(&a), csv_rows(&b));
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        for k in 0..12 {
            assert!((x[k] - y[k]).abs() < 1e-12);
        }
    }
    // --g overrides the preset; momenta can be given instead of velocities.
    let out = dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--g",
            "1.62",
            "--t-end",
            "0.1",
            "--format",
            "json",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["meta"]["model"]["g"], 1.62);
    dpend()
        .args([
            "simulate", "--theta1", "1", "--theta2", "1", "--p1", "0.5", "--t-end", "0.1", "-q",
        ])
        .assert()
        .success();
    // DOP853 at a tight tolerance conserves energy to 1e-10 over problem S
    // (to 1e-9 at the interpolated samples).
    let out = dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--method",
            "dop853",
            "--rtol",
            "1e-12",
            "--atol",
            "1e-12",
        ])
        .args(["--format", "json", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["meta"]["solver"]["method"], "dop853");
    assert!(
        v["summary"]["relative_energy_drift_final"]
            .as_f64()
            .expect("drift")
            .abs()
            < 1e-10
    );
    assert!(
        v["summary"]["relative_energy_drift_max"]
            .as_f64()
            .expect("drift")
            < 1e-9
    );
    // RK4 as an alternative method.
    let out = dpend()
        .args([
            "simulate",
            "--preset",
            "small-angle",
            "--method",
            "rk4",
            "--step",
            "0.001",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows = csv_rows(&out);
    let e0 = rows[0][11];
    assert!(rows
        .iter()
        .all(|r| (r[11] - e0).abs() < 1e-9 * e0.abs().max(1.0)));
}

#[test]
fn scenario_file_documented_example_runs() {
    let out = dpend()
        .args(["simulate", "--config"])
        .arg(repo("examples/scenario.toml"))
        .args(["--t-end", "1", "--dt", "0.25", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 5);
    assert!((rows[0][1] - (std::f64::consts::PI - 1e-3)).abs() < 1e-15);
}

#[test]
fn output_file_is_written_whole_or_not_at_all() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("run.csv");
    dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--t-end",
            "1",
            "-q",
            "-o",
        ])
        .arg(&path)
        .assert()
        .success()
        .stdout(predicate::str::is_empty());
    let text = std::fs::read_to_string(&path).expect("file");
    assert_eq!(text.lines().count(), 102);
    // A failing run leaves no file behind (max_steps too small).
    let bad = dir.path().join("bad.csv");
    dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--max-steps",
            "5",
            "-o",
        ])
        .arg(&bad)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("more than 5 steps"))
        .stderr(predicate::str::contains("t = "));
    assert!(!bad.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).expect("dir").count(),
        1,
        "no temporary files left"
    );
}

fn usage_error(args: &[&str], needle: &str) {
    dpend()
        .args(args)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(needle))
        .stderr(predicate::str::contains("panicked").not());
}

#[test]
fn bad_input_gives_clear_errors() {
    usage_error(
        &["simulate", "--m1", "-1", "--theta1", "1", "--theta2", "1"],
        "m1",
    );
    usage_error(
        &["simulate", "--l2", "0", "--theta1", "1", "--theta2", "1"],
        "l2",
    );
    usage_error(
        &["simulate", "--g", "nan", "--theta1", "1", "--theta2", "1"],
        "`g`",
    );
    usage_error(&["simulate", "--theta1", "inf", "--theta2", "1"], "theta1");
    usage_error(
        &["simulate", "--preset", "problem-s", "--rtol", "2"],
        "rtol",
    );
    usage_error(
        &["simulate", "--preset", "problem-s", "--atol", "-1"],
        "atol",
    );
    usage_error(&["simulate", "--preset", "problem-s", "--dt", "0"], "dt");
    usage_error(
        &["simulate", "--preset", "problem-s", "--t-end", "-5"],
        "t_end",
    );
    usage_error(&["simulate", "--preset", "nope"], "unknown preset `nope`");
    usage_error(&["simulate"], "no initial angles");
    usage_error(
        &["simulate", "--preset", "problem-s", "--c1", "0.5"],
        "rigid",
    );
    usage_error(
        &[
            "simulate",
            "--preset",
            "problem-s",
            "--omega1",
            "1",
            "--p1",
            "1",
        ],
        "cannot be used with",
    );
    usage_error(
        &["simulate", "--preset", "problem-s", "--method", "leapfrog"],
        "leapfrog",
    );
    usage_error(
        &["simulate", "--preset", "problem-s", "--step", "0.01"],
        "rk4",
    );
    usage_error(
        &[
            "simulate", "--model", "rigid", "--c1", "0", "--theta1", "1", "--theta2", "1",
        ],
        "singular mass matrix",
    );
    usage_error(
        &[
            "simulate",
            "--preset",
            "problem-s",
            "--config",
            "/nonexistent.toml",
        ],
        "cannot read",
    );
    let dir = tempfile::tempdir().expect("tmp");
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("write");
        p.to_string_lossy().into_owned()
    };
    let malformed = write("bad.toml", "[model\nm1 = 1");
    usage_error(&["simulate", "--config", &malformed], "bad.toml");
    let unknown = write("unknown.toml", "[model]\nmass1 = 1.0\n");
    usage_error(&["simulate", "--config", &unknown], "mass1");
    let wrong_type = write("type.toml", "[initial]\ntheta1 = \"up\"\n");
    usage_error(&["simulate", "--config", &wrong_type], "theta1");
    let both = write(
        "both.toml",
        "[initial]\ntheta1 = 1\ntheta2 = 1\nomega1 = 1.0\np2 = 1.0\n",
    );
    usage_error(&["simulate", "--config", &both], "not both");
    let bad_preset = write("preset.toml", "preset = \"paper-nope\"\n");
    usage_error(&["simulate", "--config", &bad_preset], "unknown preset");
}

#[test]
fn broken_pipe_is_not_an_error() {
    // Reading only the first lines of a long run closes the pipe early.
    use std::io::{BufRead, BufReader};
    use std::process::{Command as Std, Stdio};
    let mut child = Std::new(assert_cmd::cargo::cargo_bin("dpend"))
        .args(["simulate", "--preset", "problem-s", "--dt", "0.0001", "-q"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let stdout = child.stdout.take().expect("stdout");
    let first: Vec<String> = BufReader::new(stdout)
        .lines()
        .take(3)
        .map(|l| l.expect("line"))
        .collect();
    assert_eq!(first.len(), 3);
    let out = child.wait_with_output().expect("wait");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn rows_of(out: &[u8], header: &str) -> Vec<Vec<f64>> {
    let text = String::from_utf8(out.to_vec()).expect("utf8");
    let mut lines = text.lines();
    assert_eq!(lines.next().expect("header"), header);
    lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("number"))
                .collect()
        })
        .collect()
}

const POINCARE_HEADER: &str = "orbit,t,theta1,theta2,omega1,omega2,p1,p2,energy,x,y";

#[test]
fn poincare_one_orbit() {
    let out = dpend()
        .args(["poincare", "--preset", "problem-s", "--t-end", "100"])
        .assert()
        .success()
        .stderr(predicate::str::contains("crossings of theta2 = 0"))
        .get_output()
        .stdout
        .clone();
    let rows = rows_of(&out, POINCARE_HEADER);
    assert!(rows.len() > 10);
    let e0 = rows[0][8];
    for r in &rows {
        assert_eq!(r[0], 0.0);
        assert!(
            r[3].sin().abs() < 1e-12 && r[5] > 0.0,
            "on the section, rising: {r:?}"
        );
        assert!((r[8] - e0).abs() < 1e-8 * e0.abs());
        // The projection is (θ1 wrapped, ω1).
        assert!(
            (r[9] - (r[2] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                + std::f64::consts::PI)
                .abs()
                < 1e-9
        );
        assert_eq!(r[10], r[4]);
    }
    // Times increase; --max-crossings limits the count.
    assert!(rows.windows(2).all(|w| w[0][1] < w[1][1]));
    let out = dpend()
        .args([
            "poincare",
            "--preset",
            "problem-s",
            "--max-crossings",
            "3",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(rows_of(&out, POINCARE_HEADER).len(), 3);
    // Another section and projection, JSON.
    let out = dpend()
        .args([
            "poincare",
            "--preset",
            "problem-s",
            "--t-end",
            "50",
            "--section",
            "theta1=0",
            "--direction",
            "falling",
        ])
        .args(["--project", "theta2,p2", "--format", "json", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["meta"]["section"]["coord"], "theta1");
    assert_eq!(v["meta"]["projection"]["y"], "p2");
    for r in v["rows"].as_array().expect("rows") {
        let th1 = r[2].as_f64().expect("theta1");
        assert!(th1.sin().abs() < 1e-12);
        assert!(r[4].as_f64().expect("omega1") < 0.0);
        assert_eq!(r[10], r[7]);
    }
}

#[test]
fn poincare_fixed_energy_map() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("map.csv");
    dpend()
        .args([
            "poincare",
            "--energy",
            "-10",
            "--seed-angle",
            "-2:2:5",
            "--seed-omega",
            "-4:4:3",
        ])
        .args(["--max-crossings", "20", "-o"])
        .arg(&path)
        .assert()
        .success()
        .stderr(predicate::str::contains("seeds inside the allowed region"));
    let rows = rows_of(
        std::fs::read_to_string(&path).expect("file").as_bytes(),
        POINCARE_HEADER,
    );
    let mut orbits: Vec<u64> = rows.iter().map(|r| r[0] as u64).collect();
    orbits.dedup();
    assert!(orbits.len() > 3, "{orbits:?}");
    for r in &rows {
        assert!((r[8] + 10.0).abs() < 1e-8, "energy {}", r[8]);
    }
    for o in &orbits {
        assert_eq!(rows.iter().filter(|r| r[0] as u64 == *o).count(), 20);
    }
}

#[test]
fn poincare_bad_input() {
    usage_error(
        &["poincare", "--preset", "problem-s", "--section", "theta3=0"],
        "theta3",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--section", "theta2"],
        "COORD=VALUE",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--project", "theta1"],
        "two coordinates",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--max-crossings", "0"],
        "max_crossings",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--dt", "0.1"],
        "do not apply",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--method", "rk4"],
        "adaptive",
    );
    usage_error(
        &["poincare", "--energy", "1", "--seed-angle", "1:2"],
        "FROM:TO:N",
    );
    usage_error(
        &["poincare", "--energy", "1", "--seed-omega", "1:2:0"],
        "FROM:TO:N",
    );
    usage_error(
        &["poincare", "--energy", "1", "--section", "omega1=0"],
        "theta1 or theta2",
    );
    usage_error(
        &["poincare", "--preset", "problem-s", "--seed-angle", "1:2:3"],
        "need --energy",
    );
    usage_error(&["poincare"], "no initial angles");
}

#[test]
fn lyapunov_estimators() {
    // Benettin: the history converges to the summary's exponent.
    let out = dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--duration",
            "200",
            "--format",
            "json",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("largest Lyapunov exponent"))
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    let lam = v["summary"]["exponent"].as_f64().expect("exponent");
    let unc = v["summary"]["uncertainty"].as_f64().expect("uncertainty");
    assert!(
        lam > 0.8 && lam < 2.5 && unc > 0.0 && unc < 0.3,
        "{lam} ± {unc}"
    );
    let rows = v["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 200);
    assert_eq!(rows[199][1].as_f64().expect("last"), lam);
    // Spectrum: symmetric, sums to zero, and λ1 agrees with Benettin.
    let out = dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--method",
            "spectrum",
            "--duration",
            "200",
        ])
        .args(["--format", "json", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    let ex: Vec<f64> = v["summary"]["exponents"]
        .as_array()
        .expect("exponents")
        .iter()
        .map(|x| x.as_f64().expect("f64"))
        .collect();
    assert!(
        (ex[0] + ex[3]).abs() < 1e-6 && (ex[1] + ex[2]).abs() < 1e-6,
        "{ex:?}"
    );
    assert!(v["summary"]["sum"].as_f64().expect("sum").abs() < 1e-8);
    let u1 = v["summary"]["uncertainty"][0].as_f64().expect("u1");
    assert!((ex[0] - lam).abs() < 3.0 * (u1 + unc), "{} vs {lam}", ex[0]);
    // The paper's separation method: the ln d series and its fitted slope.
    let out = dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--method",
            "separation",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let rows = rows_of(&out, "t,ln_d");
    assert_eq!(rows.len(), 3001);
    assert!((rows[0][1] - 1e-8f64.ln()).abs() < 1e-6);
    assert!(rows[1000][1] > rows[0][1] + 5.0, "the separation grows");
    // A regular start has an exponent near zero.
    let out = dpend()
        .args([
            "lyapunov",
            "--preset",
            "small-angle",
            "--duration",
            "300",
            "--format",
            "json",
            "-q",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert!(v["summary"]["exponent"].as_f64().expect("exponent").abs() < 0.01);
}

#[test]
fn lyapunov_bad_input() {
    usage_error(&["lyapunov", "--preset", "problem-s", "--d0", "0"], "d0");
    usage_error(&["lyapunov", "--preset", "problem-s", "--tau", "-1"], "tau");
    usage_error(
        &["lyapunov", "--preset", "problem-s", "--duration", "nan"],
        "duration",
    );
    usage_error(
        &["lyapunov", "--preset", "problem-s", "--segments", "1"],
        "segments",
    );
    usage_error(
        &[
            "lyapunov",
            "--preset",
            "problem-s",
            "--method",
            "spectrum",
            "--d0",
            "1e-6",
        ],
        "does not apply",
    );
    usage_error(
        &[
            "lyapunov",
            "--preset",
            "problem-s",
            "--method",
            "separation",
            "--fit",
            "1",
        ],
        "FROM:TO",
    );
    usage_error(
        &["lyapunov", "--preset", "problem-s", "--rtol", "2"],
        "rtol",
    );
    usage_error(
        &["lyapunov", "--preset", "problem-s", "--method", "nope"],
        "nope",
    );
}

#[test]
fn symplectic_methods_keep_energy_bounded() {
    for m in ["gauss4", "gauss6"] {
        let out = dpend()
            .args([
                "simulate",
                "--preset",
                "small-angle",
                "--method",
                m,
                "--step",
                "0.01",
                "--t-end",
                "200",
            ])
            .args(["--format", "json", "-q"])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
        assert_eq!(v["meta"]["solver"]["method"], m);
        assert!(
            v["summary"]["relative_energy_drift_final"]
                .as_f64()
                .expect("drift")
                .abs()
                < 1e-8
        );
    }
    usage_error(
        &[
            "simulate",
            "--preset",
            "small-angle",
            "--method",
            "gauss4",
            "--rtol",
            "1e-6",
        ],
        "--step",
    );
}

#[test]
fn classify_prints_verdict_and_evidence() {
    let out = dpend()
        .args(["classify", "--preset", "problem-s", "--duration", "200"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).expect("utf8");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("chaotic"));
    let rest: Vec<&str> = lines.collect();
    assert_eq!(rest.len(), 3);
    assert!(
        rest[0].contains("Lyapunov")
            && rest[1].contains("Poincaré")
            && rest[2].contains("spectrum")
    );
    let out = dpend()
        .args([
            "classify",
            "--theta1",
            "0.1",
            "--theta2",
            "0",
            "--duration",
            "200",
            "--json",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
    assert_eq!(v["motion"], "quasi-periodic");
    assert!(v["evidence"]["lyapunov"].as_f64().expect("l").abs() < 0.02);
    usage_error(
        &["classify", "--preset", "problem-s", "--duration", "5"],
        "duration",
    );
}

// Issue 4: linearization, the linear model's error.

#[test]
fn linearize_paper_linmod_prints_the_papers_a() {
    let out = dpend()
        .args([
            "linearize",
            "--preset",
            "paper-linmod",
            "--about",
            "down-down",
        ])
        .args(["--coordinates", "joint", "--elbow-first"])
        .output()
        .expect("ok");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("ok");
    let a = "         0         0    1.0000         0\n         0         0         0    1.0000\n \
             -137.3400   39.2400         0         0\n   39.2400  -19.6200         0         0\n";
    assert!(text.contains(a), "{text}");
    assert!(text.contains("Empty matrix: 4-by-0"));
    assert!(text.contains("stability: stable"));
    let m = dpend()
        .args([
            "linearize",
            "--preset",
            "paper-linmod",
            "--coordinates",
            "joint",
        ])
        .args(["--elbow-first", "--format", "matlab"])
        .output()
        .expect("ok");
    let m = String::from_utf8(m.stdout).expect("ok");
    assert!(m.contains("A = [0 0 1 0; 0 0 0 1; -137.34 39.24 0 0; 39.24 -19.62 0 0];"));
    assert!(m.contains("B = zeros(4,0);") && m.contains("D = zeros(4,0);"));
}

#[test]
fn linearize_json_modes_stability_and_controllability() {
    let run = |about: &str, input: &str| -> serde_json::Value {
        let out = dpend()
            .args([
                "linearize",
                "--about",
                about,
                "--input",
                input,
                "--format",
                "json",
            ])
            .output()
            .expect("ok");
        assert!(out.status.success());
        serde_json::from_slice(&out.stdout).expect("ok")
    };
    let v = run("down-down", "both");
    let g = 9.81f64;
    let omega: Vec<f64> = v["modes"]
        .as_array()
        .expect("ok")
        .iter()
        .map(|m| m["omega"].as_f64().expect("ok"))
        .collect();
    assert!((omega[0] - (g * (2.0 + 2f64.sqrt())).sqrt()).abs() < 1e-12);
    assert!((omega[1] - (g * (2.0 - 2f64.sqrt())).sqrt()).abs() < 1e-12);
    assert_eq!(v["stability"]["verdict"], "stable");
    assert_eq!(v["controllability"]["rank"], 4);
    assert_eq!(
        v["B"].as_array().expect("ok")[2]
            .as_array()
            .expect("ok")
            .len(),
        2
    );
    let up = run("up-up", "elbow");
    assert_eq!(up["stability"]["unstable_directions"], 2);
    assert_eq!(up["controllability"]["rank"], 4);
    for about in ["down-up", "up-down"] {
        assert_eq!(run(about, "none")["stability"]["unstable_directions"], 1);
    }
}

#[test]
fn linerr_series_grow_with_deflection() {
    let out = dpend()
        .args([
            "linerr",
            "--deflect",
            "2,5",
            "--degrees",
            "--t-end",
            "5",
            "--dt",
            "0.1",
        ])
        .output()
        .expect("ok");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("ok");
    let mut lines = text.lines();
    assert_eq!(
        lines.next().expect("ok"),
        "deflection,t,theta1,theta2,theta1_lin,theta2_lin,error1,error2,error"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().expect("ok")).collect())
        .collect();
    assert_eq!(rows.len(), 2 * 51);
    let max = |d: f64| {
        rows.iter()
            .filter(|r| (r[0] - d.to_radians()).abs() < 1e-15)
            .map(|r| r[8])
            .fold(0.0, f64::max)
    };
    assert!(max(5.0) > 10.0 * max(2.0) && max(2.0) > 0.0);
    let json = dpend()
        .args([
            "linerr",
            "--deflect",
            "0.01",
            "--format",
            "json",
            "--t-end",
            "1",
        ])
        .output()
        .expect("ok");
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("ok");
    assert_eq!(v["summary"]["series"].as_array().expect("ok").len(), 1);
    assert_eq!(v["columns"][8], "error");
}

#[test]
fn linearize_and_linerr_reject_bad_input_with_exit_code_2() {
    for args in [
        vec!["linearize", "--about", "sideways"],
        vec!["linearize", "--coordinates", "polar"],
        vec!["linearize", "--m1", "NaN"],
        vec!["linerr", "--deflect", "2,x"],
        vec!["linerr", "--deflect", "NaN"],
        vec!["linerr", "--deflect", ""],
        vec!["linerr", "--deflect", "2", "--dt", "0"],
    ] {
        let out = dpend().args(&args).output().expect("ok");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).expect("ok");
        assert!(err.contains("error"), "{args:?}: {err}");
    }
}
