//! A lab rig's parameter file wherever a model is accepted (`--params
//! FILE.yml`, a scenario file's `[rig]`), end to end: each command against
//! the library's run of the same rig or an independent formulation, the
//! layering, the conflicts and bad files (exit 2, nothing written).
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use dpend::hybrid::{self, HybridPendulum, Options};
use dpend::models::{Drives, Friction, JointFriction, RigParams, TorqueDrive};
use dpend::ode::Output;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

fn dpend() -> Command {
    Command::cargo_bin("dpend").unwrap()
}

/// The DFKI rig's parameter file in the repository.
fn dfki() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/dfki/model_parameters.yml")
        .to_string_lossy()
        .into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// The header and rows of a CSV output.
fn table(out: &[u8]) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = String::from_utf8(out.to_vec()).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

fn stdout(args: &[&str]) -> Vec<u8> {
    dpend()
        .args(args)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone()
}

fn usage_error(args: &[&str]) -> String {
    let out = dpend().args(args).assert().code(2).get_output().clone();
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The library's run of a rig with friction and drives, sampled as
/// `dpend simulate` samples it: `(t, θ1, θ2, ω1, ω2)` rows.
fn library_run(f: Friction, d: Drives, start: [f64; 4], t_end: f64, dt: f64) -> Vec<[f64; 5]> {
    let p = RigParams::dfki_c0().pendulum().unwrap();
    let m = HybridPendulum::new(&p, f, d).unwrap();
    let x0 = HybridPendulum::state([start[0], start[1]], [start[2], start[3]]);
    let o = Options {
        rtol: 1e-10,
        atol: 1e-10,
        ..Options::default()
    };
    let (s, _, _) = hybrid::solve(&m, 0.0, x0, t_end, &Output::Every(dt), &o).unwrap();
    s.iter()
        .map(|s| {
            let [t1, t2] = HybridPendulum::angles(&s.x);
            let [w1, w2] = HybridPendulum::omegas(&s.x);
            [s.t, t1, t2, w1, w2]
        })
        .collect()
}

fn assert_rows_equal(out: &[u8], want: &[[f64; 5]]) {
    let (h, rows) = table(out);
    assert_eq!(&h[..5], ["t", "theta1", "theta2", "omega1", "omega2"]);
    assert_eq!(rows.len(), want.len());
    for (r, w) in rows.iter().zip(want) {
        for k in 0..5 {
            assert_eq!(r[k].to_bits(), w[k].to_bits(), "{} at t = {}", h[k], w[0]);
        }
    }
}

/// The file's parameters are the DFKI rig's (as `RigParams::dfki_c0`
/// types them in): the library's run of that rig, with its friction
/// (`cf · atan(100 v)`) and its torque limits clipping a 12 N m drive to
/// 10 N m, is `dpend simulate --params`'s to the bit.
#[test]
fn simulate_params_is_the_librarys_run_of_the_rig() {
    let rig = RigParams::dfki_c0();
    assert_eq!(dpend_rig::read_params(Path::new(&dfki())).unwrap(), rig);
    let start = ["--theta1", "0.5", "--theta2", "1.2", "--omega1", "0.3"];
    let base = [
        "simulate",
        "--params",
        &dfki(),
        "--t-end",
        "2",
        "--dt",
        "0.05",
        "-q",
    ];
    let out = stdout(&[&base[..], &start[..]].concat());
    let want = library_run(
        rig.friction().unwrap(),
        Drives::default(),
        [0.5, 1.2, 0.3, 0.0],
        2.0,
        0.05,
    );
    assert_rows_equal(&out, &want);
    // A drive beyond the motor's limit is clipped to tl1 = 10 N m.
    let sine = TorqueDrive::sine(12.0, 1.0, 0.0).unwrap();
    let driven = Drives {
        torque: [sine.clone(), TorqueDrive::None],
        ..Drives::default()
    };
    let out = stdout(&[&base[..], &start[..], &["--shoulder-torque", "sine:12,1"]].concat());
    let clipped = library_run(
        rig.friction().unwrap(),
        driven.clone().with_limits([10.0, 10.0]).unwrap(),
        [0.5, 1.2, 0.3, 0.0],
        2.0,
        0.05,
    );
    assert_rows_equal(&out, &clipped);
    let unclipped = library_run(
        rig.friction().unwrap(),
        driven,
        [0.5, 1.2, 0.3, 0.0],
        2.0,
        0.05,
    );
    assert_ne!(clipped.last(), unclipped.last(), "the limit matters");
    // --torque-limit overrides the rig's; a friction flag overrides its joint.
    let out = stdout(
        &[
            &base[..],
            &start[..],
            &[
                "--shoulder-torque",
                "sine:12,1",
                "--torque-limit",
                "inf,inf",
            ],
            &["--elbow-friction", "0,0,0"],
        ]
        .concat(),
    );
    let mut f = rig.friction().unwrap();
    f.joints[1] = JointFriction::NONE;
    let want = library_run(
        f,
        Drives {
            torque: [sine, TorqueDrive::None],
            ..Drives::default()
        },
        [0.5, 1.2, 0.3, 0.0],
        2.0,
        0.05,
    );
    assert_rows_equal(&out, &want);
}

/// The JSON summary records what the rig gives: its 17 parameters, the
/// rotors and the mass matrix's coupling, the friction law and the limits.
#[test]
fn the_json_summary_records_the_rig() {
    let out = stdout(&[
        "simulate",
        "--params",
        &dfki(),
        "--theta1",
        "0.3",
        "--theta2",
        "0",
        "--t-end",
        "0.1",
        "--format",
        "json",
        "-q",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let m = &v["meta"]["model"];
    assert_eq!(m["kind"], "rig");
    assert_eq!(m["rig"]["Ir"], 9.937281205437459e-05);
    assert_eq!(m["rig"]["tl2"], 10.0);
    assert_eq!(m["rotors"]["gear"], 6.0);
    let p = RigParams::dfki_c0().pendulum().unwrap();
    assert_eq!(m["coupling"], p.coupling());
    assert!(v["meta"]["friction"].as_str().unwrap().contains("Atan"));
    assert_eq!(v["meta"]["torque_limits"], serde_json::json!([10.0, 10.0]));
    assert!(m["rig_source"]
        .as_str()
        .unwrap()
        .contains("model_parameters.yml"));
}

/// A rig without friction is the free pendulum: `simulate` takes the
/// conservative path (any method), and its energy is the rig's, conserved.
#[test]
fn a_frictionless_rig_is_the_free_pendulum() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(dfki()).unwrap();
    let text = text
        .replace("cf1: 0.093", "cf1: 0.0")
        .replace("cf2: 0.078", "cf2: 0.0")
        .replace("b1: 0.001", "b1: 0")
        .replace("b2: 0.001", "b2: 0");
    let f = write(dir.path(), "free.yml", &text);
    let out = stdout(&[
        "simulate", "--params", &f, "--theta1", "2.0", "--theta2", "-1.0", "--t-end", "3",
        "--method", "gauss6", "--step", "1e-3", "-q",
    ]);
    let (h, rows) = table(&out);
    assert_eq!(h.len(), 12, "no friction columns: {h:?}");
    let p = RigParams::dfki_c0().pendulum().unwrap();
    let y0 = p.canonical_from_velocities([2.0, -1.0, 0.0, 0.0]).unwrap();
    let e0 = p.energy(&y0).total;
    for r in &rows {
        assert!((r[11] - e0).abs() < 1e-10, "{} vs {e0}", r[11]);
    }
}

/// `linearize --params`: A from the rig's own mass matrix, the block of
/// `docs/rig.md` in joint coordinates (`RigParams::joint_mass_matrix`),
/// and its gravity terms: in joint coordinates `q̈ = −M⁻¹ K q` with
/// `K = [[G1 + G2, G2], [G2, G2]]`, in absolute angles (θ = (q1, q1 + q2))
/// `M_abs = Bᵀ M B`, `K_abs = diag(G1, G2)`.
#[test]
fn linearize_params_gives_a_from_the_rigs_mass_matrix() {
    let r = RigParams::dfki_c0();
    let g1 = r.g * (r.m1 * r.r1 + r.m2 * r.l1);
    let g2 = r.g * r.m2 * r.r2;
    let mj = r.joint_mass_matrix(0.0);
    let inv = |m: [[f64; 2]; 2]| {
        let d = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        [[m[1][1] / d, -m[0][1] / d], [-m[1][0] / d, m[0][0] / d]]
    };
    let mul = |a: [[f64; 2]; 2], b: [[f64; 2]; 2]| {
        let mut c = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
            }
        }
        c
    };
    // B maps absolute to joint rates: q̇ = B θ̇.
    let b = [[1.0, 0.0], [-1.0, 1.0]];
    let bt = [[1.0, -1.0], [0.0, 1.0]];
    let m_abs = mul(mul(bt, mj), b);
    for (coords, m, k) in [
        ("joint", mj, [[g1 + g2, g2], [g2, g2]]),
        ("absolute", m_abs, [[g1, 0.0], [0.0, g2]]),
    ] {
        let out = stdout(&[
            "linearize",
            "--params",
            &dfki(),
            "--format",
            "json",
            "--coordinates",
            coords,
        ]);
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        let a: Vec<Vec<f64>> = serde_json::from_value(v["A"].clone()).unwrap();
        let want = mul(inv(m), k);
        for i in 0..2 {
            for j in 0..2 {
                let w = -want[i][j];
                let got = a[2 + i][j];
                assert!(
                    (got - w).abs() < 1e-12 * w.abs().max(1.0),
                    "{coords} A[{}][{j}] = {got}, want {w}",
                    2 + i
                );
                assert_eq!(a[i][2 + j], if i == j { 1.0 } else { 0.0 });
            }
        }
        assert_eq!(v["model"]["kind"], "rig");
        assert!(v["model"]["rig"].is_object());
    }
    // `dpend control lqr --params` linearizes the same rig about up-up
    // (q1 = π, q2 = 0): gravity's sign turns, q̈ = +M⁻¹ K q.
    let out = stdout(&["control", "lqr", "--params", &dfki(), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let a: Vec<Vec<f64>> = serde_json::from_value(v["A"].clone()).unwrap();
    let want = mul(inv(mj), [[g1 + g2, g2], [g2, g2]]);
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (a[2 + i][j] - want[i][j]).abs() < 1e-12 * want[i][j].abs(),
                "lqr A"
            );
        }
    }
    // The text says what is not used, once.
    let out = dpend()
        .args(["linearize", "--params", &dfki()])
        .assert()
        .success()
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("warning:").count(), 2, "{err}");
    assert_eq!(err.matches("is not used").count(), 1, "{err}");
    assert_eq!(err.matches("negative").count(), 1, "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("rotors: inertia"));
}

/// `[rig]` in a scenario file: `params` relative to the file's folder,
/// inline keys over the file's values, keys alone (all required ones given)
/// the same as the file; `--params` replaces the file's `[rig]`.
#[test]
fn scenario_rig_sections_layer_like_params() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::copy(dfki(), d.join("sub/rig.yml")).unwrap();
    let start = "[initial]\ntheta1 = 0.4\ntheta2 = -0.2\n[solver]\nt_end = 1.0\ndt = 0.1\n";
    let run = |args: &[&str]| {
        let mut a = vec!["simulate", "-q"];
        a.extend_from_slice(args);
        // From another folder: the path is the scenario file's.
        dpend()
            .current_dir(std::env::temp_dir())
            .args(&a)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone()
    };
    let by_flag = run(&[
        "--params",
        &dfki(),
        "--theta1",
        "0.4",
        "--theta2",
        "-0.2",
        "--t-end",
        "1",
        "--dt",
        "0.1",
    ]);
    let f = write(
        d,
        "sub/a.toml",
        &format!("[rig]\nparams = \"rig.yml\"\n{start}"),
    );
    assert_eq!(run(&["--config", &f]), by_flag);
    // Every key inline: the same rig.
    let r = RigParams::dfki_c0();
    let mut keys = String::new();
    for (k, v) in dpend::models::RIG_KEYS.iter().zip(r.values()) {
        keys.push_str(&format!("{k} = {v:?}\n"));
    }
    let f = write(d, "b.toml", &format!("[rig]\n{keys}{start}"));
    assert_eq!(run(&["--config", &f]), by_flag);
    // An inline key over the file: Ir = 0 is the file with Ir = 0.
    let f = write(
        d,
        "sub/c.toml",
        &format!("[rig]\nparams = \"rig.yml\"\nIr = 0.0\n{start}"),
    );
    let text = std::fs::read_to_string(dfki()).unwrap();
    let no_rotor = write(
        d,
        "norotor.yml",
        &text.replace("Ir: 9.937281205437459e-05", "Ir: 0"),
    );
    let want = run(&[
        "--params", &no_rotor, "--theta1", "0.4", "--theta2", "-0.2", "--t-end", "1", "--dt", "0.1",
    ]);
    assert_eq!(run(&["--config", &f]), want);
    assert_ne!(want, by_flag);
    // --params replaces the file's [rig] (keys and all).
    assert_eq!(run(&["--config", &f, "--params", &dfki()]), by_flag);
}

/// A rig is the model: model flags or `[model]` keys with it are refused
/// (exit 2, saying why), and so are bad parameter files, naming the file
/// and the key; nothing is written.
#[test]
fn conflicts_and_bad_files_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out.csv");
    let o = out.to_str().unwrap().to_string();
    let sim = |extra: &[&str]| {
        let mut a = vec![
            "simulate", "--theta1", "0.1", "--theta2", "0", "--t-end", "0.1", "-o", &o,
        ];
        a.extend_from_slice(extra);
        let e = usage_error(&a);
        assert!(!out.exists(), "{a:?} wrote its output");
        e
    };
    let e = sim(&["--params", &dfki(), "--m1", "2"]);
    assert!(e.contains("`--m1`") && e.contains("is the model"), "{e}");
    let e = sim(&["--params", &dfki(), "--model", "rods", "--l2", "3"]);
    assert!(e.contains("`--model` and `--l2`"), "{e}");
    let f = write(
        d,
        "m.toml",
        &format!("[rig]\nparams = {:?}\n[model]\nm2 = 3.0\n", dfki()),
    );
    let e = sim(&["--config", &f]);
    assert!(e.contains("[model] key `m2`") && e.contains("[rig]"), "{e}");
    let f = write(d, "n.toml", "[model]\nkind = \"rods\"\n");
    let e = sim(&["--config", &f, "--params", &dfki()]);
    assert!(e.contains("`--params`") && e.contains("`kind`"), "{e}");
    let f = write(d, "r.toml", &format!("[rig]\nparams = {:?}\n", dfki()));
    let e = sim(&["--config", &f, "--g", "3.7"]);
    assert!(e.contains("`--g`"), "{e}");
    // Bad files.
    let text = std::fs::read_to_string(dfki()).unwrap();
    for (bad, needle) in [
        (
            text.replace("m2: 0.563935954099688\n", ""),
            "lacks the key m2",
        ),
        (text.replace("Ir:", "ir:"), "unknown key `ir`"),
        (text.replace("cf1: 0.093", "cf1: -1"), "`cf1`"),
        (
            text.replace("I2: 0.053878129629650884", "I2: 0.001"),
            "positive definite",
        ),
        ("m1: [".to_string(), "not valid YAML"),
    ] {
        let f = write(d, "bad.yml", &bad);
        let e = sim(&["--params", &f]);
        assert!(e.contains("bad.yml") && e.contains(needle), "{needle}: {e}");
    }
    let e = sim(&["--params", &d.join("none.yml").to_string_lossy()]);
    assert!(e.contains("none.yml"), "{e}");
    let f = write(d, "k.toml", "[rig]\nm1 = 1.0\nm2 = 1.0\n");
    let e = sim(&["--config", &f]);
    assert!(
        e.contains("[rig] lacks the keys") && e.contains("r1"),
        "{e}"
    );
    let f = write(d, "u.toml", "[rig]\ni1 = 1.0\n");
    let e = sim(&["--config", &f]);
    assert!(e.contains("i1") && e.contains("I1"), "{e}");
    let f = write(d, "p.toml", "[rig]\nparams = \"nowhere.yml\"\n");
    let e = sim(&["--config", &f]);
    assert!(
        e.contains("[rig] params") && e.contains("nowhere.yml"),
        "{e}"
    );
    // Bad limits and laws.
    let e = sim(&["--params", &dfki(), "--torque-limit", "0,1"]);
    assert!(
        e.contains("--torque-limit") && e.contains("torque_limit.shoulder"),
        "{e}"
    );
    let e = sim(&["--params", &dfki(), "--atan-friction", "-3"]);
    assert!(e.contains("--atan-friction"), "{e}");
    let e = sim(&["--smooth-friction", "0.1", "--atan-friction", "3"]);
    assert!(e.contains("cannot be used with"), "{e}");
    let f = write(d, "l.toml", "[friction]\nlaw = \"smooth\"\n");
    let e = sim(&["--config", &f]);
    assert!(e.contains("needs `smooth_width`"), "{e}");
    // Friction needs an adaptive method: the message says it is the rig's.
    let e = sim(&["--params", &dfki(), "--method", "rk4"]);
    assert!(
        e.contains("adaptive") && e.contains("rig's friction"),
        "{e}"
    );
    // dpend serve reads the file before it listens.
    let e = usage_error(&[
        "serve",
        "--port",
        "0",
        "--params",
        &d.join("none.yml").to_string_lossy(),
    ]);
    assert!(e.contains("none.yml"), "{e}");
}

/// The friction laws for user-given friction: `--atan-friction K` and
/// `[friction] law`/`sharpness` are the same run; `law = "exact"` over a
/// rig restores stick–slip; a torque limit clips a constant drive to the
/// limit exactly.
#[test]
fn friction_laws_and_limits_without_a_rig() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "simulate",
        "--theta1",
        "1",
        "--theta2",
        "0.5",
        "--t-end",
        "2",
        "--dt",
        "0.1",
        "-q",
        "--shoulder-friction",
        "0.1,0.5,0.6",
    ];
    let by_flag = stdout(&[&base[..], &["--atan-friction", "30"]].concat());
    let f = write(
        dir.path(),
        "a.toml",
        "[friction]\nlaw = \"atan\"\nsharpness = 30.0\n",
    );
    assert_eq!(stdout(&[&base[..], &["--config", &f]].concat()), by_flag);
    let f = write(dir.path(), "b.toml", "[friction]\nsharpness = 30.0\n");
    assert_eq!(stdout(&[&base[..], &["--config", &f]].concat()), by_flag);
    assert_ne!(stdout(&base), by_flag);
    // law = "exact" over the rig's atan law: stick–slip (the shoulder sticks).
    let f = write(
        dir.path(),
        "c.toml",
        "[friction]\nlaw = \"exact\"\n[initial]\ntheta1 = 0.0\ntheta2 = 0.0\n",
    );
    let out = stdout(&[
        "simulate",
        "--params",
        &dfki(),
        "--config",
        &f,
        "-q",
        "--t-end",
        "0.5",
        "--shoulder-torque",
        "constant:0.05",
    ]);
    let (h, rows) = table(&out);
    let m = h.iter().position(|c| c == "shoulder_mode").unwrap();
    assert!(
        rows.iter().all(|r| r[m] == 0.0),
        "held by its breakaway torque"
    );
    // A clipped constant torque is the constant at the limit, to the bit.
    let clip = stdout(&[
        "simulate",
        "--theta1",
        "0.2",
        "--theta2",
        "0",
        "--t-end",
        "1",
        "--dt",
        "0.1",
        "-q",
        "--shoulder-torque",
        "constant:5",
        "--torque-limit",
        "2,inf",
    ]);
    let at = stdout(&[
        "simulate",
        "--theta1",
        "0.2",
        "--theta2",
        "0",
        "--t-end",
        "1",
        "--dt",
        "0.1",
        "-q",
        "--shoulder-torque",
        "constant:2",
    ]);
    assert_eq!(clip, at);
    let f = write(
        dir.path(),
        "d.toml",
        "[drive]\nshoulder = \"constant:5\"\ntorque_limit = [2.0, inf]\n",
    );
    let file = stdout(&[
        "simulate", "--theta1", "0.2", "--theta2", "0", "--t-end", "1", "--dt", "0.1", "-q",
        "--config", &f,
    ]);
    assert_eq!(file, at);
}

/// The rig's warnings are printed once on stderr, and not with --quiet.
#[test]
fn warnings_once_and_quiet() {
    let args = [
        "simulate",
        "--params",
        &dfki(),
        "--theta1",
        "0.1",
        "--theta2",
        "0",
        "--t-end",
        "0.1",
    ];
    let out = dpend().args(args).assert().success().get_output().clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("warning:").count(), 1, "{err}");
    assert!(err.contains("link 2's inertia about its centre of mass is negative"));
    dpend()
        .args(args)
        .arg("-q")
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
}

/// The analyses of the conservative pendulum take the rig's inertias and
/// rotors and say its friction is not used: `poincare` crossings lie on the
/// section at the rig's energy, `lyapunov` and `classify` run on it.
#[test]
fn analyses_take_the_rig() {
    let p = RigParams::dfki_c0().pendulum().unwrap();
    let out = dpend()
        .args([
            "poincare",
            "--params",
            &dfki(),
            "--theta1",
            "1.0",
            "--theta2",
            "0.5",
            "--t-end",
            "20",
            "--format",
            "json",
        ])
        .assert()
        .success()
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("friction") && err.contains("not used"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["meta"]["model"]["kind"], "rig");
    let y0 = p.canonical_from_velocities([1.0, 0.5, 0.0, 0.0]).unwrap();
    let e0 = p.energy(&y0).total;
    let cols: Vec<String> = serde_json::from_value(v["columns"].clone()).unwrap();
    let at = |n: &str| cols.iter().position(|c| c == n).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert!(rows.len() > 5);
    for r in rows {
        let r: Vec<f64> = serde_json::from_value(r.clone()).unwrap();
        let y = [r[at("theta1")], r[at("theta2")], r[at("p1")], r[at("p2")]];
        assert!((p.energy(&y).total - e0).abs() < 1e-8, "{r:?}");
        assert!(r[at("theta2")].sin().abs() < 1e-9);
    }
    let out = stdout(&[
        "lyapunov",
        "--params",
        &dfki(),
        "--theta1",
        "2.0",
        "--theta2",
        "2.5",
        "--t-end",
        "20",
        "--format",
        "json",
        "-q",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["meta"]["model"]["rig"]["gr"], 6.0);
    dpend()
        .args([
            "classify",
            "--params",
            &dfki(),
            "--theta1",
            "0.1",
            "--theta2",
            "0.1",
            "--t-end",
            "50",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("not used"));
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("trace.png");
    dpend()
        .args([
            "plot",
            "trace",
            "--params",
            &dfki(),
            "--theta1",
            "2",
            "--theta2",
            "2",
            "--t-end",
            "2",
            "-q",
        ])
        .args(["--output", png.to_str().unwrap()])
        .assert()
        .success();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let png = dir.path().join("stiction.png");
    dpend()
        .args([
            "plot",
            "stiction",
            "--params",
            &dfki(),
            "--theta1",
            "1",
            "--theta2",
            "0",
            "--t-end",
            "2",
            "-q",
        ])
        .args(["--output", png.to_str().unwrap()])
        .assert()
        .success();
    let out = dpend()
        .args([
            "linerr",
            "--params",
            &dfki(),
            "--t-end",
            "1",
            "--format",
            "json",
        ])
        .assert()
        .success()
        .get_output()
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["meta"]["model"]["kind"], "rig");
    // Explicit friction is still refused by the analyses.
    let e = usage_error(&[
        "plot",
        "trace",
        "--params",
        &dfki(),
        "--theta1",
        "1",
        "--theta2",
        "0",
        "--shoulder-friction",
        "0,1,1",
        "-o",
        "x.png",
    ]);
    assert!(e.contains("only to `dpend plot stiction`"), "{e}");
}

/// `dpend map --params`: the values are the library's map of the rig
/// (`MapSpec` with the rig as its base), the side file says what it was
/// computed for (and that the friction was not used), shards merge, and
/// shards of different rigs do not.
#[test]
fn maps_of_a_rig() {
    use dpend::ensemble::{Axis, MapSpec, Options as MapOptions, Param, Quantity};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let npy = d.join("rig.npy");
    let args = |out: &Path, extra: &[&str]| {
        let mut a: Vec<String> = [
            "map",
            "ftle",
            "--params",
            &dfki(),
            "--x",
            "theta1=-2:2:9",
            "--y",
            "m2=0.4:0.8:5",
            "--theta2",
            "0.3",
            "--t-end",
            "3",
            "--quiet",
            "--output",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.push(out.to_string_lossy().into_owned());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    dpend().args(args(&npy, &[])).assert().success();
    let b = std::fs::read(&npy).unwrap();
    let h = 10 + u16::from_le_bytes([b[8], b[9]]) as usize;
    let got: Vec<f64> = b[h..]
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let spec = MapSpec {
        x: Axis {
            param: Param::Theta1,
            from: -2.0,
            to: 2.0,
            n: 9,
        },
        y: Axis {
            param: Param::M2,
            from: 0.4,
            to: 0.8,
            n: 5,
        },
        base: RigParams::dfki_c0().pendulum().unwrap(),
        start: [0.0, 0.3, 0.0, 0.0],
        quantity: Quantity::Ftle {
            d0: 1e-8,
            renorm_steps: 10,
        },
        options: MapOptions::rk4(0.01, 3.0),
    };
    spec.validate().unwrap();
    let mut want = vec![0.0; spec.len()];
    spec.compute_rows(0..5, &mut want);
    assert_eq!(got.len(), want.len());
    for (k, (a, b)) in got.iter().zip(&want).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "cell {k}");
    }
    // The m2 axis keeps r2 and the inertia about the centre of mass: the
    // joint inertia I2 = I2_cm + m2 r2² follows the mass.
    let m = spec.member(4, 0).unwrap().pendulum;
    assert_eq!(m.links()[1].m, 0.8);
    assert_eq!(
        m.rotors(),
        RigParams::dfki_c0().pendulum().unwrap().rotors()
    );
    let side: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("rig.json")).unwrap()).unwrap();
    assert_eq!(side["pendulum"]["model"], "rig");
    assert_eq!(side["pendulum"]["rig"]["I2"], 0.053878129629650884);
    assert!(side["pendulum"]["rig"].get("cf1").is_none());
    assert_eq!(side["pendulum"]["gear_ratio"], 6.0);
    assert_eq!(side["rig_not_used"]["cf1"], 0.093);
    assert_eq!(side["rig_not_used"]["tl1"], 10.0);
    // Shards merge to the whole map; a shard of another rig is refused.
    let parts: Vec<PathBuf> = (1..=2).map(|k| d.join(format!("part{k}.npy"))).collect();
    for (k, p) in parts.iter().enumerate() {
        dpend()
            .args(args(p, &["--shard", &format!("{}/2", k + 1)]))
            .assert()
            .success();
    }
    let merged = d.join("merged.npy");
    dpend()
        .args([
            "merge",
            parts[0].to_str().unwrap(),
            parts[1].to_str().unwrap(),
            "--output",
            merged.to_str().unwrap(),
        ])
        .assert()
        .success();
    assert_eq!(std::fs::read(&merged).unwrap(), b);
    let text = std::fs::read_to_string(dfki()).unwrap();
    let other = write(
        d,
        "other.yml",
        &text.replace("Ir: 9.937281205437459e-05", "Ir: 2e-4"),
    );
    let mut a = args(&parts[1], &["--shard", "2/2"]);
    let at = a.iter().position(|s| s == &dfki()).unwrap();
    a[at] = other;
    dpend().args(&a).assert().success();
    let out = dpend()
        .args([
            "merge",
            parts[0].to_str().unwrap(),
            parts[1].to_str().unwrap(),
            "--output",
            merged.to_str().unwrap(),
        ])
        .assert()
        .failure()
        .get_output()
        .clone();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("`pendulum`"), "{e}");
}
