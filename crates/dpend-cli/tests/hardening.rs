//! Issue 18's command-line defects, each with the test that would have
//! caught it: write errors are not panics, negative numbers in scientific
//! notation parse, files are read with a size limit, requests beyond the
//! memory cap are refused up front.

use assert_cmd::Command;
use predicates::prelude::*;

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn bin() -> String {
    assert_cmd::cargo::cargo_bin("dpend")
        .to_string_lossy()
        .into_owned()
}

/// `bash -c SCRIPT` with `$D` the binary: (exit code, stderr).
fn sh(script: &str) -> (i32, String) {
    let out = std::process::Command::new("bash")
        .arg("-c")
        .arg(script)
        .env("D", bin())
        .output()
        .expect("bash");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_exits_1() {
    // The reader goes away: exit 0, nothing on stderr (PIPESTATUS is dpend's).
    for cmd in [
        "$D presets",
        "$D --help",
        "$D simulate --help",
        "$D classify --preset problem-s --t-end 30",
        "$D simulate --preset problem-s --t-end 100",
        "$D linearize --about up-up --input elbow",
    ] {
        let (code, err) = sh(&format!("{cmd} | true; exit ${{PIPESTATUS[0]}}"));
        assert_eq!(code, 0, "{cmd} | true: {err}");
        assert!(!err.contains("panicked"), "{cmd}: {err}");
    }
    // A full device: exit 1 with a message, never a panic (101).
    for cmd in [
        "$D presets",
        "$D --help",
        "$D classify --preset problem-s --t-end 30",
        "$D simulate --preset problem-s --t-end 1",
        "$D linearize --about up-up",
        "$D serve --port 0",
    ] {
        let (code, err) = sh(&format!("timeout 20 {cmd} > /dev/full"));
        assert_eq!(code, 1, "{cmd} > /dev/full: {err}");
        assert!(err.contains("error:"), "{cmd}: {err}");
        assert!(!err.contains("panicked"), "{cmd}: {err}");
    }
    // stderr full: the run still succeeds, a usage error is still 2.
    let (code, _) = sh("$D simulate --preset problem-s --t-end 1 > /dev/null 2>/dev/full");
    assert_eq!(code, 0);
    let (code, _) = sh("$D simulate --preset problem-s --bogus 2>/dev/full");
    assert_eq!(code, 2);
    let (code, _) = sh("$D simulate --preset problem-s --m1 -1 2>/dev/full");
    assert_eq!(code, 2);
}

#[test]
fn negative_numbers_in_scientific_notation_parse_everywhere() {
    let a = dpend()
        .args([
            "simulate", "--theta1", "-1e-3", "--theta2", "-2.5E-1", "--t-end", "0.1",
        ])
        .args(["--omega1", "-1e0", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let b = dpend()
        .args([
            "simulate",
            "--theta1=-0.001",
            "--theta2=-0.25",
            "--t-end",
            "0.1",
        ])
        .args(["--omega1=-1", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(a, b);
    // In a command that takes a number and a bad one: the field is named.
    dpend()
        .args([
            "simulate", "--theta1", "1", "--theta2", "0", "--m1", "-1e-3",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`m1` = -0.001"));
    for args in [
        &[
            "poincare",
            "--energy",
            "-1.5e1",
            "--t-end",
            "20",
            "--seed-angle",
            "-1:1:2",
            "-q",
        ][..],
        &[
            "lyapunov",
            "--preset",
            "problem-s",
            "--theta1",
            "-2e0",
            "--t-end",
            "30",
            "-q",
        ],
        &[
            "linerr",
            "--deflect",
            "2",
            "--degrees",
            "--g",
            "9.81",
            "--t-end",
            "1e0",
            "-q",
        ],
        &[
            "map",
            "flip",
            "--x",
            "theta1=-1e0:1:3",
            "--y",
            "theta2=-1:1:3",
            "--t-end",
            "1e-1",
            "--quiet",
        ],
    ] {
        let out = dpend().args(args).output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
}

#[test]
fn scenario_files_are_read_with_a_size_limit() {
    // /dev/zero never ends: refused after the limit, quickly.
    let t0 = std::time::Instant::now();
    dpend()
        .args(["simulate", "--config", "/dev/zero"])
        .timeout(std::time::Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("larger than"));
    assert!(t0.elapsed().as_secs() < 10);
    // A directory, a missing file: named, exit 2.
    dpend()
        .args(["simulate", "--config", "/"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("scenario file /"));
    // A torque table that never ends.
    dpend()
        .args([
            "simulate",
            "--preset",
            "problem-s",
            "--shoulder-torque",
            "table:/dev/zero",
        ])
        .timeout(std::time::Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("larger than"));
}

#[test]
fn requests_beyond_the_memory_cap_are_refused_up_front() {
    for (args, flags) in [
        (&["linerr", "--deflect", "2", "--dt", "1e-12"][..], "--dt"),
        (&["linerr", "--deflect", "2", "--t-end", "1e9"], "--t-end"),
        (
            &[
                "plot",
                "stiction",
                "--preset",
                "paper-stiction-slow",
                "--t-end",
                "1e7",
                "--dt",
                "1e-3",
                "-o",
                "s.png",
            ],
            "--t-end",
        ),
        (
            &[
                "lyapunov",
                "--preset",
                "problem-s",
                "--estimator",
                "separation",
                "--t-end",
                "1e7",
                "--dt",
                "0.001",
            ],
            "--t-end",
        ),
    ] {
        let t0 = std::time::Instant::now();
        dpend()
            .args(args)
            .timeout(std::time::Duration::from_secs(30))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(flags))
            .stderr(predicate::str::contains("GiB"));
        assert!(
            t0.elapsed().as_secs() < 10,
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
    dpend()
        .args([
            "plot",
            "poincare",
            "--preset",
            "problem-s",
            "--energy",
            "-10",
        ])
        .args(["--max-crossings", "100000000", "-o", "p.png"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--max-crossings"))
        .stderr(predicate::str::contains("GiB"));
    dpend()
        .args([
            "plot",
            "poincare",
            "--preset",
            "problem-s",
            "--max-crossings",
            "3000000",
        ])
        .args(["-o", "p.png"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("at most 2000000 points"));
    // A picture takes at most 2e6 samples.
    dpend()
        .args([
            "plot",
            "timeseries",
            "--preset",
            "problem-s",
            "--t-end",
            "1e8",
            "-o",
            "t.png",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("more than 2e6 samples"));
    // Absurd animation speeds are out of range.
    dpend()
        .args([
            "animate",
            "--preset",
            "problem-s",
            "--speed",
            "1e300",
            "-o",
            "a.gif",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("speed"));
}

/// Start `args` with the output in a fresh folder, wait until its temporary
/// file exists, send `signal`: the exit code and what is left in the folder.
fn interrupted(args: &[&str], signal: &str) -> (Option<i32>, Vec<String>) {
    let dir = tempfile::tempdir().expect("tmp");
    let mut child = std::process::Command::new(bin())
        .args(args)
        .current_dir(dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    let t0 = std::time::Instant::now();
    let listing = |d: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .expect("dir")
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect();
        v.sort();
        v
    };
    while listing(dir.path()).is_empty() && t0.elapsed().as_secs() < 30 {
        // A run that ends before it writes (refused, say) is reported with
        // what it said, not waited for.
        if let Ok(Some(status)) = child.try_wait() {
            let mut said = String::new();
            if let Some(mut err) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut err, &mut said);
            }
            panic!("{args:?}: ended ({status}) before a temporary file appeared: {said}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(
        !listing(dir.path()).is_empty(),
        "{args:?}: no temporary file appeared"
    );
    // Let it write for a moment.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let status = child.wait().expect("wait");
    (status.code(), listing(dir.path()))
}

#[test]
fn sigint_and_sigterm_remove_the_temporary_files() {
    let runs: [&[&str]; 3] = [
        &[
            // Long (~20 s) but small (24 MB): a machine with little free
            // disk must not refuse it up front.
            "simulate",
            "--preset",
            "problem-s",
            "--t-end",
            "1e6",
            "--dt",
            "10",
            "-q",
            "-o",
            "s.csv",
        ],
        &[
            "poincare",
            "--preset",
            "problem-s",
            "--t-end",
            "1e7",
            "-q",
            "-o",
            "p.csv",
        ],
        &[
            "map",
            "flip",
            "--x",
            "theta1=-3:3:2048",
            "--y",
            "theta2=-3:3:2048",
            "--t-end",
            "100",
            "--quiet",
            "-o",
            "m.npy",
        ],
    ];
    for args in runs {
        for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
            let (got, left) = interrupted(args, signal);
            assert_eq!(got, Some(code), "{args:?} {signal}");
            assert!(left.is_empty(), "{args:?} {signal} left {left:?}");
        }
    }
}

#[test]
fn absurd_work_is_refused_and_large_work_announced() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    // An output larger than the disk (~240 GB of CSV, the most the sample
    // cap allows): refused before anything is written. On a disk with more
    // free than that the run would start writing it, so the check needs a
    // smaller disk.
    let free = fs4::available_space(d).unwrap_or(0) as f64;
    if free < 2.2e11 {
        dpend()
            .current_dir(d)
            .args([
                "simulate",
                "--preset",
                "problem-s",
                "--t-end",
                "9.9e6",
                "--dt",
                "0.01",
            ])
            .args(["-o", "big.csv"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("`output` = big.csv"))
            .stderr(predicate::str::contains("free"));
    } else {
        eprintln!("skipped the full-disk refusal: {free:.3e} bytes free here");
    }
    // Members with absurd velocities need ~10^10 adaptive steps: refused.
    dpend()
        .current_dir(d)
        .args([
            "map",
            "flip",
            "--x",
            "omega1=-1e8:1e8:8",
            "--y",
            "theta2=-3:3:8",
        ])
        .args(["--theta1", "1", "--method", "dopri5", "-o", "v.npy"])
        .timeout(std::time::Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("steps each"));
    // A large map is announced with its size and time, then runs (stopped
    // here by SIGTERM, which leaves nothing).
    let child = std::process::Command::new(bin())
        .current_dir(d)
        .args([
            "map",
            "flip",
            "--x",
            "theta1=-3:3:4096",
            "--y",
            "theta2=-3:3:4096",
        ])
        .args(["--t-end", "100", "-o", "m.npy"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_secs(2));
    let _ = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("note: a 4096 x 4096 map: about"), "{err}");
    assert!(err.contains("of computing (estimated)"), "{err}");
    assert_eq!(out.status.code(), Some(143));
    let left: Vec<_> = std::fs::read_dir(d).expect("dir").collect();
    assert!(left.is_empty(), "{left:?}");
}
