//! The scenario layers, runtime failures on stdout, output files and the
//! numbers in messages, end to end (issue 16's defects, each with the test
//! that would have caught it).

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::Path;

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p.to_string_lossy().into_owned()
}

const DOPRI5_FILE: &str = r#"
preset = "paper-appendix-b"
[solver]
method = "dopri5"
t_end = 2.0
rtol = 1e-10
atol = 1e-10
h_max = 0.1
"#;

#[test]
fn a_method_flag_makes_the_files_other_method_settings_irrelevant() {
    let dir = tempfile::tempdir().expect("tmp");
    let f = write(dir.path(), "s.toml", DOPRI5_FILE);
    for method in ["rk4", "gauss4", "gauss6"] {
        let out = dpend()
            .args([
                "simulate", "--config", &f, "--method", method, "--step", "1e-3",
            ])
            .args(["--t-end", "0.5", "-q"])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        assert_eq!(
            String::from_utf8_lossy(&out).lines().count(),
            52,
            "{method}"
        );
    }
    // The file's own method keeps its settings (the run is the same as with
    // them given as flags).
    let from_file = dpend()
        .args(["simulate", "--config", &f, "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let as_flags = dpend()
        .args(["simulate", "--preset", "paper-appendix-b", "--t-end", "2"])
        .args(["--rtol", "1e-10", "--atol", "1e-10", "--h-max", "0.1", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(from_file, as_flags);
    // A layer that contradicts itself is still an error: a file that picks
    // rk4 and sets rtol, or flags that do.
    let bad = write(
        dir.path(),
        "bad.toml",
        "preset = \"problem-s\"\n[solver]\nmethod = \"rk4\"\nrtol = 1e-8\n",
    );
    dpend()
        .args(["simulate", "--config", &bad])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "`rtol` applies only to the adaptive",
        ));
    dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--method",
            "rk4",
            "--rtol",
            "1e-8",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`rtol`"));
    // And a step in the file does not block an adaptive method chosen by flag.
    let rk4 = write(
        dir.path(),
        "rk4.toml",
        "preset = \"problem-s\"\n[solver]\nmethod = \"rk4\"\nstep = 0.001\nt_end = 1.0\n",
    );
    dpend()
        .args(["simulate", "--config", &rk4, "--method", "dop853", "-q"])
        .assert()
        .success();
}

#[test]
fn a_runtime_failure_ends_stdout_cleanly_and_says_so() {
    // 20 steps are not enough for 10 s: the run fails after a few rows.
    let args = [
        "simulate",
        "--theta1",
        "1",
        "--theta2",
        "1",
        "--t-end",
        "10",
        "--max-steps",
        "20",
    ];
    let out = dpend().args(args).assert().code(1).get_output().clone();
    let text = String::from_utf8(out.stdout).expect("utf8");
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() > 3, "{text}");
    let last = lines.last().expect("last");
    assert!(
        last.starts_with("# dpend: run failed after the sample at t = "),
        "{last}"
    );
    assert!(last.contains("max_steps"), "{last}");
    // Every line before it is a whole row.
    for l in &lines[1..lines.len() - 1] {
        assert_eq!(l.split(',').count(), 12, "{l}");
        for v in l.split(',') {
            v.parse::<f64>().expect("number");
        }
    }
    assert!(String::from_utf8_lossy(&out.stderr).contains("error: integration failed"));
    // JSON stays one valid document that says the rows stop early.
    let out = dpend()
        .args(args)
        .args(["--format", "json"])
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).expect("valid JSON");
    assert_eq!(v["error"]["failed"], true);
    assert!(v.get("summary").is_none());
    let rows = v["rows"].as_array().expect("rows");
    assert!(!rows.is_empty());
    assert_eq!(
        v["error"]["t_last_sample"].as_f64(),
        rows.last().and_then(|r| r[0].as_f64())
    );
    // To a file: nothing is written at all.
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("out.csv");
    dpend().args(args).arg("-o").arg(&path).assert().code(1);
    assert!(!path.exists());
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
}

#[test]
fn analyses_of_the_free_pendulum_refuse_friction_they_would_ignore() {
    for cmd in [
        &["lyapunov", "--preset", "paper-stiction-slow"][..],
        &["poincare", "--preset", "paper-stiction-fast"],
        &["classify", "--preset", "paper-stiction-slow"],
        &[
            "plot",
            "timeseries",
            "--preset",
            "paper-stiction-slow",
            "-o",
            "x.png",
        ],
        &["animate", "--preset", "paper-stiction-slow", "-o", "x.gif"],
    ] {
        dpend()
            .args(cmd)
            .assert()
            .code(2)
            .stderr(predicate::str::contains("friction or drives"));
    }
    dpend()
        .args(["plot", "timeseries", "--preset", "problem-s", "-o", "x.png"])
        .args(["--shoulder-friction", "0.1,0.2,0.3"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("only to `dpend plot stiction`"));
    let dir = tempfile::tempdir().expect("tmp");
    let f = write(
        dir.path(),
        "f.toml",
        "preset = \"problem-s\"\n[friction]\nshoulder = { damping = 0.1, kinetic = 0.2 }\n",
    );
    dpend()
        .args(["lyapunov", "--config", &f])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("[friction]/[drive]"));
    // The same file drives `simulate` with its friction.
    dpend()
        .args(["simulate", "--config", &f, "--t-end", "0.5", "-q"])
        .assert()
        .success()
        .stdout(predicate::str::contains("shoulder_mode"));
}

#[test]
fn sample_times_are_exact_decimals_and_the_start_is_as_given() {
    let out = dpend()
        .args(["simulate", "--theta1", "1", "--theta2", "0.3"])
        .args(["--omega1", "3", "--omega2", "0.7", "--t-end", "25", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).expect("utf8");
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2501);
    for (k, r) in rows.iter().enumerate() {
        // The shortest text of k/100: "24.99", never "24.990000000000002".
        let t: f64 = r[0].parse().expect("time");
        assert_eq!(t, (k as f64) / 100.0, "row {k}");
        assert!(r[0].len() <= 5, "{}", r[0]);
    }
    assert_eq!(rows[2499][0], "24.99");
    assert_eq!((rows[0][3], rows[0][4]), ("3.0", "0.7"));
    // With friction the automaton starts from the velocities as given too.
    let out = dpend()
        .args([
            "simulate",
            "--preset",
            "paper-stiction-slow",
            "--omega1",
            "2.9",
        ])
        .args(["--t-end", "0.1", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).expect("utf8");
    let first: Vec<&str> = text.lines().nth(1).expect("row").split(',').collect();
    assert_eq!((first[3], first[4]), ("2.9", "0.0"));
    // And its sample times are exact decimals too.
    let out = stdout_of(&["simulate", "--preset", "paper-stiction-slow", "-q"]);
    let text = String::from_utf8(out).expect("utf8");
    for (k, l) in text.lines().skip(1).enumerate() {
        let t = l.split(',').next().expect("t");
        assert!(t.len() <= 6, "row {k}: t = {t}");
    }
}

#[cfg(unix)]
#[test]
fn output_files_get_the_mode_the_umask_gives() {
    use std::os::unix::fs::PermissionsExt;
    let bin = assert_cmd::cargo::cargo_bin("dpend");
    let dir = tempfile::tempdir().expect("tmp");
    for (umask, mode) in [("022", 0o644), ("077", 0o600), ("002", 0o664)] {
        for (name, args) in [
            ("s.csv", "simulate --preset problem-s --t-end 0.1 -q"),
            (
                "s.json",
                "simulate --preset problem-s --t-end 0.1 -q --format json",
            ),
            ("p.csv", "poincare --preset problem-s --t-end 20 -q"),
            (
                "m.npy",
                "map flip --x theta1=-1:1:4 --y theta2=-1:1:4 --t-end 0.1 --quiet",
            ),
        ] {
            let path = dir.path().join(format!("{umask}-{name}"));
            let status = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!("umask {umask} && exec \"$0\" {args} -o \"$1\"",))
                .arg(&bin)
                .arg(&path)
                .status()
                .expect("sh");
            assert!(status.success(), "{args}");
            let got = std::fs::metadata(&path)
                .expect("written")
                .permissions()
                .mode()
                & 0o777;
            assert_eq!(got, mode, "{name} under umask {umask}: {got:o}");
        }
    }
}

/// A run of more than 20 digits in a message: a float printed without an
/// exponent.
fn has_long_numeral(s: &str) -> bool {
    let mut run = 0;
    for c in s.chars() {
        if c.is_ascii_digit() {
            run += 1;
            if run > 20 {
                return true;
            }
        } else if c != '.' {
            run = 0;
        }
    }
    false
}

#[test]
fn errors_print_numbers_compactly() {
    let base = ["simulate", "--theta1", "1", "--theta2", "1"];
    for flag in [
        "--m1", "--m2", "--l1", "--l2", "--dt", "--t-end", "--step", "--h-max", "--g",
    ] {
        for v in ["-1e-300", "-1e300", "1e-300", "1e300"] {
            let mut cmd = dpend();
            cmd.args(base).arg(format!("{flag}={v}"));
            if flag == "--step" {
                cmd.args(["--method", "rk4"]);
            }
            let out = cmd
                .timeout(std::time::Duration::from_secs(20))
                .output()
                .expect("run");
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!has_long_numeral(&err), "{flag}={v}: {err}");
        }
    }
    for args in [
        &["lyapunov", "--preset", "problem-s", "--tau=1e-300"][..],
        &["lyapunov", "--preset", "problem-s", "--d0=-1e300"],
        &["poincare", "--energy=-1e300", "--t-end", "1"],
        &[
            "map",
            "flip",
            "--x",
            "theta1=-1:1:2",
            "--y",
            "theta2=-1:1:2",
            "--step=1e-300",
        ],
    ] {
        let out = dpend()
            .args(args)
            .timeout(std::time::Duration::from_secs(20))
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!has_long_numeral(&err), "{args:?}: {err}");
    }
    dpend()
        .args(base)
        .arg("--m1=-1e-300")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`m1` = -1e-300"));
}

fn stdout_of(args: &[&str]) -> Vec<u8> {
    dpend()
        .args(args)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone()
}

#[test]
fn one_vocabulary_with_the_old_spellings_kept() {
    // lyapunov: --estimator picks the estimator, --method the integrator,
    // --t-end the length of the run (transient + averaging time).
    let new = stdout_of(&[
        "lyapunov",
        "--preset",
        "problem-s",
        "--estimator",
        "benettin",
        "--method",
        "dopri5",
        "--t-end",
        "60",
        "--transient",
        "10",
        "-q",
    ]);
    let old = stdout_of(&[
        "lyapunov",
        "--preset",
        "problem-s",
        "--method",
        "benettin",
        "--integrator",
        "dopri5",
        "--duration",
        "50",
        "--transient",
        "10",
        "-q",
    ]);
    assert_eq!(new, old);
    assert!(String::from_utf8_lossy(&new).lines().count() > 40);
    dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--estimator",
            "spectrum",
        ])
        .args(["--method", "separation"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("contradicts --estimator"));
    dpend()
        .args(["lyapunov", "--preset", "problem-s", "--method", "rk4"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("take --estimator"));
    dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--t-end",
            "5",
            "--transient",
            "10",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("exceed the transient"));
    for d0 in ["1e10", "1", "0", "-1e-3"] {
        dpend()
            .args(["lyapunov", "--preset", "problem-s", &format!("--d0={d0}")])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("must be in (0, 1)"));
    }
    // classify: --format json (the old --json kept), --t-end (--duration kept).
    let new = stdout_of(&[
        "classify",
        "--preset",
        "problem-s",
        "--t-end",
        "100",
        "--format",
        "json",
    ]);
    let old = stdout_of(&[
        "classify",
        "--preset",
        "problem-s",
        "--duration",
        "100",
        "--json",
    ]);
    assert_eq!(new, old);
    let v: serde_json::Value = serde_json::from_slice(&new).expect("json");
    assert_eq!(v["duration"], 100.0);
    // linerr defaults to the paper's deflections, as plot linerr does.
    assert_eq!(
        stdout_of(&["linerr", "-q"]),
        stdout_of(&["linerr", "--deflect", "2,5", "--degrees", "-q"])
    );
    // The separation fit's ± says what it is.
    dpend()
        .args([
            "lyapunov",
            "--preset",
            "problem-s",
            "--estimator",
            "separation",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains(
            "standard error of the fitted slope",
        ))
        .stderr(predicate::str::contains("not the exponent's uncertainty"));
}

/// The long help of `dpend ARGS --help`.
fn help(args: &[&str]) -> String {
    String::from_utf8(stdout_of(&[args, &["--help"]].concat())).expect("utf8")
}

#[test]
fn every_help_shows_its_own_defaults_once() {
    let top = help(&[]);
    let plot_line = top
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("plot "))
        .take(3)
        .collect::<Vec<_>>()
        .join(" ");
    for kind in [
        "trace",
        "timeseries",
        "phase",
        "poincare",
        "lyapunov",
        "spectrum",
        "linerr",
        "stiction",
    ] {
        assert!(
            plot_line.contains(kind),
            "dpend --help's plot line lacks {kind}: {plot_line}"
        );
    }
    let commands: Vec<Vec<&str>> = vec![
        vec!["simulate"],
        vec!["poincare"],
        vec!["lyapunov"],
        vec!["classify"],
        vec!["linearize"],
        vec!["linerr"],
        vec!["plot"],
        vec!["animate"],
        vec!["map"],
        vec!["merge"],
        vec!["serve"],
    ];
    let others = [
        "; simulate",
        "; poincare",
        "; map",
        "[simulate",
        "[poincare",
        "[map",
    ];
    for cmd in &commands {
        let text = help(cmd);
        // One option's block: from a line starting with `-` to the next.
        let mut blocks: Vec<String> = Vec::new();
        for line in text.lines() {
            if line.trim_start().starts_with('-') {
                blocks.push(String::new());
            }
            if let Some(b) = blocks.last_mut() {
                b.push_str(line);
                b.push('\n');
            }
        }
        assert!(!blocks.is_empty(), "{cmd:?}");
        for b in &blocks {
            let n = b.matches("[default").count();
            assert!(n <= 1, "{cmd:?}: a default printed twice:\n{b}");
            // Only this command's defaults (the plot kinds may be named).
            if cmd[0] != "plot" {
                for o in others {
                    assert!(
                        !b.contains(o),
                        "{cmd:?} shows another command's default:\n{b}"
                    );
                }
            }
        }
    }
    // The defaults shown are the ones used.
    let sim = help(&["simulate"]);
    assert!(sim.contains("Integrator [default: dopri5]"), "{sim}");
    let poi = help(&["poincare"]);
    assert!(
        poi.contains("Integrator: dopri5 or dop853 [default: dop853]"),
        "{poi}"
    );
    assert!(!poi.contains("--dt"), "poincare takes no --dt");
    let map = help(&["map"]);
    assert!(map.contains("[default: rk4]"), "{map}");
}
