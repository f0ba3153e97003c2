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

fn summary_f(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = &v["summary"];
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap()
}

#[test]
fn flow_shooting_is_the_library_s_orbit_and_closes_off_the_section() {
    use dpend::analysis::orbits::{find_periodic_orbit_flow, FlowOptions};
    // A Lyapunov orbit about the down-up equilibrium: θ2 stays near π.
    let v = json_of(&[
        "--flow", "--theta1", "0.01", "--theta2", "3.1434", "--period", "1.687", "--dt", "0.01",
    ]);
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let o = find_periodic_orbit_flow(
        &p,
        [0.01, 3.1434, 0.0, 0.0],
        1.687,
        None,
        &FlowOptions::default(),
    )
    .unwrap();
    assert_eq!(summary_f(&v, &["period"]), o.period);
    assert_eq!(v["summary"]["section_returns"], 0);
    assert_eq!(v["summary"]["stability"], "hyperbolic");
    assert!(summary_f(&v, &["residual"]) < 1e-10);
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
    assert_eq!(last[0], o.period);
    for c in 1..5 {
        assert!((last[c] - first[c]).abs() < 1e-9, "column {c}");
    }
    assert!(rows.iter().all(|r| r[2].as_f64().unwrap().cos() < 0.0));
    // The same start in degrees: the same orbit.
    let d = json_of(&[
        "--flow",
        "--degrees",
        "--theta1",
        &(0.01f64.to_degrees()).to_string(),
        "--theta2",
        &(3.1434f64.to_degrees()).to_string(),
        "--period",
        "1.687",
    ]);
    assert!((summary_f(&d, &["period"]) - o.period).abs() < 1e-10);
}

#[test]
fn near_returns_of_problem_s_are_the_library_s_each_once() {
    use dpend::analysis::orbits::{search_near_returns, FlowOptions, NearReturns};
    let v = json_of(&[
        "--near-returns",
        "--preset",
        "problem-s",
        "--duration",
        "100",
        "--threshold",
        "0.3",
        "--max-seeds",
        "6",
    ]);
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let nr = NearReturns {
        duration: 100.0,
        threshold: 0.3,
        max_seeds: 6,
        ..NearReturns::default()
    };
    let s = search_near_returns(&p, [2.0, 2.5, 0.0, 0.0], &nr, &FlowOptions::default()).unwrap();
    let orbits = v["summary"]["orbits"].as_array().unwrap();
    assert!(orbits.len() >= 2, "{}", orbits.len());
    assert_eq!(orbits.len(), s.orbits.len());
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), orbits.len());
    for (j, o) in orbits.iter().zip(&s.orbits) {
        assert_eq!(j["period"].as_f64().unwrap(), o.period);
        assert!(j["residual"].as_f64().unwrap() < 1e-10);
        assert!((j["energy"].as_f64().unwrap() - 16.024019801570354).abs() < 1e-9);
    }
    let mut periods: Vec<f64> = s.orbits.iter().map(|o| o.period).collect();
    periods.sort_by(f64::total_cmp);
    assert!(periods.windows(2).all(|w| w[1] - w[0] > 1e-6));
}

/// The CLI's driven, damped pendulum (the stick–slip automaton's equations,
/// in joint coordinates) against the library's on `Pendulum::with_forces`
/// (Hamilton's equations): the same periodic response.
#[test]
fn a_driven_damped_pendulum_s_periodic_response_is_the_library_s() {
    use dpend::analysis::orbits::find_forced_orbit;
    let (amp, f, b) = (0.5, 0.3, 0.3);
    let args = [
        "--theta1",
        "0",
        "--theta2",
        "0",
        "--shoulder-torque",
        "sine:0.5,0.3",
        "--shoulder-friction",
        "0.3,0,0",
    ];
    let v = json_of(&args);
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)
        .unwrap()
        .with_forces(move |t: f64, _y: &[f64; 4], w: [f64; 2]| {
            [amp * (std::f64::consts::TAU * f * t).sin() - b * w[0], 0.0]
        });
    let o = find_forced_orbit(&p, 0.0, 1.0 / f, [0.0; 4], &OrbitOptions::default()).unwrap();
    let w = p.velocities(&o.state);
    let want = [o.state[0], o.state[1], w[0], w[1]];
    let s = &v["summary"];
    assert!((s["period"].as_f64().unwrap() - 1.0 / f).abs() < 1e-12);
    assert_eq!(s["stable"], true);
    let diff = ["theta1", "theta2", "omega1", "omega2"]
        .iter()
        .enumerate()
        .fold(0.0f64, |m, (k, n)| {
            m.max((s["state"][n].as_f64().unwrap() - want[k]).abs())
        });
    eprintln!("CLI response vs the library's on Pendulum::with_forces: {diff:.1e}");
    for (k, name) in ["theta1", "theta2", "omega1", "omega2"].iter().enumerate() {
        let got = s["state"][name].as_f64().unwrap();
        assert!((got - want[k]).abs() < 1e-8, "{name}: {got} vs {}", want[k]);
    }
    let mut mods: Vec<f64> = s["multipliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["modulus"].as_f64().unwrap())
        .collect();
    let mut lib: Vec<f64> = o.multipliers.iter().map(|m| m.0.hypot(m.1)).collect();
    mods.sort_by(f64::total_cmp);
    lib.sort_by(f64::total_cmp);
    for (a, l) in mods.iter().zip(&lib) {
        assert!((a - l).abs() < 1e-6, "{mods:?} vs {lib:?}");
    }
    // The trajectory closes after the period.
    let rows = v["rows"].as_array().unwrap();
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    for c in 1..5 {
        assert!((first[c].as_f64().unwrap() - last[c].as_f64().unwrap()).abs() < 1e-9);
    }
    // Two drive periods: the same response, period doubled.
    let mut two = args.to_vec();
    two.extend(["--returns", "2"]);
    let v2 = json_of(&two);
    assert!((v2["summary"]["period"].as_f64().unwrap() - 2.0 / f).abs() < 1e-12);
    assert!((v2["summary"]["state"]["omega2"].as_f64().unwrap() - want[3]).abs() < 1e-8);
}

#[test]
fn bad_combinations_of_the_new_flags_exit_2_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let o = out.to_string_lossy().into_owned();
    let start = ["--theta1", "0.1", "--theta2", "0.1"];
    let drive = [
        "--theta1",
        "0",
        "--theta2",
        "0",
        "--shoulder-torque",
        "sine:0.5,0.3",
    ];
    for (args, says) in [
        (vec!["--flow"], "--period"),
        (
            vec!["--energy", "-10", "--seed", "0,1", "--period", "2"],
            "--period",
        ),
        (vec!["--flow", "--near-returns", "--period", "1"], "exclude"),
        (vec!["--flow", "--period", "1", "--seed", "0,1"], "--seed"),
        (
            vec!["--near-returns", "--continue-to", "3"],
            "--continue-to",
        ),
        (
            vec!["--energy", "-10", "--seed", "0,1", "--threshold", "0.1"],
            "--threshold",
        ),
        (vec!["--near-returns", "--energy", "-10"], "--energy"),
        (
            vec!["--flow", "--period", "1", "--returns", "2"],
            "--returns",
        ),
        (vec!["--flow", "--period", "0"], "period"),
        (vec!["--near-returns", "--duration", "-1"], "duration"),
        (vec!["--near-returns", "--max-seeds", "0"], "max_seeds"),
        (vec!["--energy", "-10"], "--seed"),
        (vec!["--energy", "-40", "--flow", "--period", "1"], "energy"),
    ] {
        let mut a = args.clone();
        a.extend(start);
        dpend()
            .args(["orbits", "-o", &o])
            .args(&a)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(says));
        assert!(!out.exists(), "{a:?} wrote a file");
    }
    // A start far from any orbit of that period: a runtime error (exit 1)
    // with the last residual.
    dpend()
        .args([
            "orbits", "-o", &o, "--flow", "--period", "1", "--energy", "-10",
        ])
        .args(start)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("residual"));
    assert!(!out.exists());
    // No start for --flow.
    dpend()
        .args(["orbits", "-o", &o, "--flow", "--period", "1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("initial angles"));
    for (args, says) in [
        (vec!["--energy", "-10"], "--energy"),
        (vec!["--flow"], "--flow"),
        (vec!["--shoulder-friction", "0.3,0.1,0.1"], "stick"),
        (vec!["--elbow-torque", "sine:0.1,0.45"], "common period"),
        (vec!["--returns", "0"], "returns"),
    ] {
        let mut a: Vec<&str> = drive.to_vec();
        a.extend(args);
        dpend()
            .args(["orbits", "-o", &o])
            .args(&a)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(says));
        assert!(!out.exists(), "{a:?} wrote a file");
    }
    for (args, says) in [
        (
            vec![
                "--theta1",
                "0",
                "--theta2",
                "0",
                "--shoulder-friction",
                "0.3,0,0",
            ],
            "periodic drive",
        ),
        (
            vec![
                "--theta1",
                "0",
                "--theta2",
                "0",
                "--shoulder-torque",
                "step:1,0,1",
            ],
            "not periodic",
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
