//! `dpend identify` end to end: the fitted file reads back as a valid rig,
//! the report holds the estimates and the validation, `--fix` holds, and bad
//! input exits 2 with nothing written.

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::PathBuf;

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

fn traj(k: u32) -> String {
    repo(&format!("data/dfki/trajectory_0{k}.csv"))
}

fn prior() -> String {
    repo("data/dfki/model_parameters.yml")
}

#[test]
fn identify_writes_a_parameter_file_and_reports_the_fit() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("fitted.yml");
    let assert = dpend()
        .args([
            "identify",
            "--log",
            &traj(1),
            "--params",
            &prior(),
            "--output",
        ])
        .arg(&out)
        .args(["--validate", &traj(0)])
        .assert()
        .success()
        .stderr(predicate::str::contains("wrote"));
    let report = String::from_utf8(assert.get_output().stdout.clone()).expect("utf8");
    for key in ["L1 = I1 + m2 l1²", "mr1 = m1 r1 + m2 l1", "Ir", "cf2"] {
        assert!(report.contains(key), "{key}: {report}");
    }
    assert!(report.contains("condition number"), "{report}");
    assert!(report.contains("trajectory_00.csv"), "{report}");
    assert!(report.contains("trajectory_01.csv (fitted)"), "{report}");
    // The file: a rig the other commands accept, its header saying where
    // each value came from.
    let text = std::fs::read_to_string(&out).expect("fitted file");
    assert!(text.starts_with("# identified by dpend identify"), "{text}");
    assert!(
        text.contains(
            "# fitted: I1 (from L1), I2, Ir, r1 (from mr1), r2 (from mr2), b1, b2, cf1, cf2"
        ),
        "{text}"
    );
    assert!(text.contains("m1, m2, l1, l2, gr, tl1, tl2, g"), "{text}");
    let fitted = dpend_rig::read_params(&out).expect("reads back");
    let given = dpend_rig::read_params(std::path::Path::new(&prior())).expect("prior");
    assert_eq!(
        (fitted.m1, fitted.m2, fitted.l1, fitted.l2, fitted.gr, fitted.g),
        (given.m1, given.m2, given.l1, given.l2, given.gr, given.g)
    );
    fitted.pendulum().expect("a valid pendulum");
    // Nothing but the file is left in the folder.
    assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 1);
}

#[test]
fn json_report_holds_the_estimates_and_the_target() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("fitted.yml");
    let assert = dpend()
        .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
        .arg(&out)
        .args(["--validate", &traj(0), "--format", "json", "--quiet"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
    let v: serde_json::Value =
        serde_json::from_slice(&assert.get_output().stdout).expect("one JSON document");
    let params = v["parameters"].as_array().expect("parameters");
    assert_eq!(params.len(), 9);
    for p in params {
        assert_eq!(p["status"], "fitted");
        assert!(p["std_error"].as_f64().expect("se") > 0.0);
        assert!(p["std_error_corr"].as_f64().expect("hac") >= 0.0);
    }
    // The target in this direction: fitted on trajectory_01, no
    // larger a torque RMSE on trajectory_00 than the rig's own file.
    let val = &v["validation"][0];
    let fitted = val["rmse_fitted"]["total"].as_f64().expect("rmse");
    let given = val["rmse_prior"]["total"].as_f64().expect("rmse");
    assert!(fitted <= given, "{fitted} > {given}");
    // The replay errors of both (the file's is the rig simulator's 0.0846,
    // 0.1140 rad on trajectory_00; the fit's is larger: docs/identification.md).
    let rms = |k: &str, j: usize| val[k]["rms_rad"][j].as_f64().expect("replay rms");
    assert!(
        (rms("replay_prior", 0) - 0.084647).abs() < 2e-6,
        "{}",
        val["replay_prior"]
    );
    assert!(
        (rms("replay_prior", 1) - 0.114024).abs() < 2e-6,
        "{}",
        val["replay_prior"]
    );
    assert!(rms("replay", 0) > 0.0 && rms("replay", 1) > 0.0);
    // The estimates are the file's values, through the prior's masses.
    let rig = dpend_rig::read_params(&out).expect("reads back");
    let mr2 = params[4]["estimate"].as_f64().expect("mr2");
    assert!((rig.m2 * rig.r2 - mr2).abs() <= 1e-15 * mr2);
}

#[test]
fn fix_holds_parameters_and_validation_on_a_fitted_log_is_flagged() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("fitted.yml");
    let assert = dpend()
        .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
        .arg(&out)
        .args(["--fix", "b1=0.001,cf2=0.078", "--fix", "Ir=1e-4"])
        .args(["--validate", &traj(1), "--format", "json"])
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).expect("json");
    let p = &v["parameters"];
    assert_eq!(
        (p[5]["key"].as_str(), p[5]["estimate"].as_f64()),
        (Some("b1"), Some(0.001))
    );
    assert_eq!(p[8]["estimate"].as_f64(), Some(0.078));
    assert_eq!(p[2]["estimate"].as_f64(), Some(1e-4));
    for j in [2, 5, 8] {
        assert_eq!(p[j]["status"], "fixed");
        assert_eq!(p[j]["std_error"], serde_json::Value::Null);
    }
    assert_eq!(v["validation"][0]["also_fitted"], true);
    let rig = dpend_rig::read_params(&out).expect("reads back");
    assert_eq!((rig.b1, rig.cf2, rig.ir), (0.001, 0.078, 1e-4));
    let text = std::fs::read_to_string(&out).expect("file");
    assert!(
        text.contains("# held at given values: Ir, b1, cf2"),
        "{text}"
    );
}

/// Bad input: exit 2, a message naming what is wrong, and no file written
/// (an existing one left as it was).
#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("fitted.yml");
    std::fs::write(&out, "old").expect("write");
    let bad_log = dir.path().join("bad.csv");
    std::fs::write(
        &bad_log,
        "time,pos1,pos2,vel1,vel2,tau1,tau2\n0,0,0,0,0,0,0\n0.002,nan,0,0,0,0,0\n",
    )
    .expect("write");
    let plain = dir.path().join("plain.csv");
    let mut s = String::from("time,pos1,pos2,vel1,vel2,tau1,tau2\n");
    for k in 0..400 {
        let t = 0.002 * k as f64;
        s.push_str(&format!("{t},{},0,0,0,0.1,0\n", (3.0 * t).sin()));
    }
    std::fs::write(&plain, s).expect("write");
    let bad_params = dir.path().join("bad.yml");
    std::fs::write(&bad_params, "m1: 1\n").expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--fix".into(), "b3=1".into()],
            "`b3` is not a base parameter",
        ),
        (vec!["--fix".into(), "b1=1,b1=2".into()], "held twice"),
        (
            vec!["--fix".into(), "b1=1".into(), "--fix".into(), "b1=2".into()],
            "held twice",
        ),
        (vec!["--fix".into(), "cf1=-1".into()], "must be >= 0"),
        (vec!["--cutoff".into(), "300".into()], "below half"),
        (vec!["--cutoff".into(), "0".into()], "--cutoff 0"),
        (vec!["--order".into(), "9".into()], "--order 9"),
        (
            vec!["--validate".into(), "missing.csv".into()],
            "missing.csv",
        ),
        (
            vec!["--validate".into(), bad_log.display().to_string()],
            "line 3",
        ),
    ];
    for (extra, what) in cases {
        dpend()
            .args(["identify", "--log", &traj(0), "--params", &prior(), "-o"])
            .arg(&out)
            .args(&extra)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(what));
        assert_eq!(
            std::fs::read_to_string(&out).expect("old"),
            "old",
            "{extra:?}"
        );
    }
    for (args, what) in [
        (
            vec![
                "--log".to_string(),
                plain.display().to_string(),
                "--torque".into(),
                "commanded".into(),
            ],
            "plain layout",
        ),
        (vec!["--log".into(), "nope.csv".into()], "nope.csv"),
        (
            vec![
                "--log".into(),
                traj(0),
                "--params".into(),
                bad_params.display().to_string(),
            ],
            "lacks the keys",
        ),
    ] {
        let mut cmd = dpend();
        cmd.arg("identify").args(&args).arg("-o").arg(&out);
        if !args.contains(&"--params".to_string()) {
            cmd.args(["--params", &prior()]);
        }
        cmd.assert().code(2).stderr(predicate::str::contains(what));
        assert_eq!(std::fs::read_to_string(&out).expect("old"), "old");
    }
    // Only what the test put there is in the folder: no temporary file.
    assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 4);
    // --log and --params are required.
    dpend()
        .args(["identify", "--params", &prior(), "-o"])
        .arg(&out)
        .assert()
        .code(2);
}

/// `--refine output-error`: the report holds the equation-error and the
/// refined estimates with their standard errors and both validations; the
/// file holds the refined parameters and says so.
#[test]
fn refine_output_error_reports_both_fits_and_writes_the_refined_one() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("refined.yml");
    let assert = dpend()
        .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
        .arg(&out)
        .args(["--validate", &traj(0), "--refine", "output-error"])
        .args(["--format", "json", "--quiet"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
    let v: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).expect("json");
    let r = &v["refined"];
    assert_eq!(r["method"], "output-error");
    assert_eq!(r["segment_s"].as_f64(), Some(1.0));
    assert_eq!(r["segment_start"], "filtered");
    assert_eq!(r["converged"], true);
    assert_eq!(r["segments"].as_u64(), Some(10));
    let params = r["parameters"].as_array().expect("parameters");
    assert_eq!(params.len(), 9);
    for p in params {
        match p["status"].as_str() {
            Some("fitted") => assert!(p["std_error"].as_f64().expect("se") > 0.0, "{p}"),
            Some("at-bound") => assert!(p["std_error"].is_null()),
            s => panic!("{s:?}"),
        }
    }
    // In sample, the replay error over the segments falls.
    let (a, b) = (&r["rms_rad_start"], &r["rms_rad"]);
    for j in 0..2 {
        assert!(b[j].as_f64().expect("rms") < a[j].as_f64().expect("rms"));
    }
    // The validation of both: the refined replay of trajectory_00 is below
    // the equation-error fit's, and (q1) still above the rig's file's.
    let val = &v["validation"][0];
    let rms = |k: &str, j: usize| val[k]["rms_rad"][j].as_f64().expect("replay rms");
    assert!((rms("replay_refined", 0) - 0.0869).abs() < 1.5e-3, "{val}");
    assert!((rms("replay_refined", 1) - 0.1130).abs() < 1.5e-3, "{val}");
    assert!(rms("replay_refined", 0) < rms("replay", 0));
    assert!(rms("replay_refined", 0) > rms("replay_prior", 0));
    assert!(val["rmse_refined"]["total"].as_f64().expect("rmse") > 0.0);
    // The file: the refined estimates, through the prior's masses.
    let rig = dpend_rig::read_params(&out).expect("reads back");
    let mr2 = params[4]["estimate"].as_f64().expect("mr2");
    assert!((rig.m2 * rig.r2 - mr2).abs() <= 1e-15 * mr2);
    let eq_mr2 = v["parameters"][4]["estimate"].as_f64().expect("mr2");
    assert!((mr2 - eq_mr2).abs() > 1e-4, "{mr2} {eq_mr2}");
    let text = std::fs::read_to_string(&out).expect("file");
    assert!(
        text.contains("#   then refined by output error: 10 segment(s) of 1 s, filtered starts"),
        "{text}"
    );
}

/// `--angle-offsets fit` on trajectory_01, then the output-error
/// refinement of the log less its offsets, validated on trajectory_00 (as
/// logged): the offsets come out near (−0.034, +0.036) rad; the
/// equation-error fit explains trajectory_00's torques better than the
/// rig's file (0.133 against 0.141 N m), and the refined fit replays it no
/// worse than the file in either joint (0.0846, 0.1116 against 0.0846,
/// 0.1140 rad) — the two targets, met by the two estimates, not by
/// one (docs/identification.md, "Angle offsets").
#[test]
fn angle_offsets_fitted_with_the_parameters() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("offsets.yml");
    let assert = dpend()
        .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
        .arg(&out)
        .args(["--validate", &traj(0), "--angle-offsets", "fit"])
        .args(["--refine", "output-error", "--format", "json", "--quiet"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
    let v: serde_json::Value = serde_json::from_slice(&assert.get_output().stdout).expect("json");
    let num = |x: &serde_json::Value| x.as_f64().expect("number");
    let a = &v["logs"][0]["angle_offset"];
    assert!((num(&a["q1"]) + 0.0344).abs() < 1e-3, "{a}");
    assert!((num(&a["q2"]) - 0.0362).abs() < 1e-3, "{a}");
    assert!(num(&a["std_error"][0]) > 0.0);
    assert!(num(&v["sigma"]) < 0.75 * num(&v["sigma_without_offsets"]));
    let val = &v["validation"][0];
    assert!(
        num(&val["rmse_fitted"]["total"]) < num(&val["rmse_prior"]["total"]),
        "{val}"
    );
    assert!(
        num(&val["rmse_refined"]["total"]) > num(&val["rmse_prior"]["total"]),
        "{val}"
    );
    for j in 0..2 {
        let (r, p) = (
            num(&val["replay_refined"]["rms_rad"][j]),
            num(&val["replay_prior"]["rms_rad"][j]),
        );
        assert!(r <= p, "{val}");
        // The shared bias of the log's shifted zero, in both.
        let (mr, mp) = (
            num(&val["replay_refined"]["mean_rad"][j]),
            num(&val["replay_prior"]["mean_rad"][j]),
        );
        assert!((mr - mp).abs() < 1e-3 && mp.abs() > 0.07, "{val}");
    }
    // With trajectory_00's own offsets fitted for each set: the refined fit
    // replays it better than the file (0.0237, 0.0458 against 0.0247,
    // 0.0514), with no bias left.
    let w = &val["replay_with_offsets"];
    for j in 0..2 {
        let (r, p) = (
            num(&w["refined"]["rms_rad"][j]),
            num(&w["prior"]["rms_rad"][j]),
        );
        assert!(r < p, "{w}");
        assert!((p - [0.0247, 0.0514][j]).abs() < 5e-4, "{w}");
        assert!(num(&w["prior"]["mean_rad"][j]).abs() < 0.002, "{w}");
    }
    assert!(
        (num(&w["prior"]["offset_rad"][0]) + 0.080).abs() < 0.002,
        "{w}"
    );
    // And the torques with trajectory_00's own offsets fitted by equation
    // error for each set: the least squares explains them better than the
    // file (0.0694 against 0.0735 N m), the refinement worse (0.111): with
    // the log's zero set aside, no one set beats the file at both.
    let t = &val["rmse_with_offsets"];
    let tot = |k: &str| num(&t[k]["total"]);
    assert!((tot("prior") - 0.0735).abs() < 5e-4, "{t}");
    assert!(tot("fitted") < tot("prior"), "{t}");
    assert!(tot("refined") > tot("prior"), "{t}");
    assert!(tot("prior") < 0.6 * num(&val["rmse_prior"]["total"]), "{t}");
    for k in ["fitted", "refined", "prior"] {
        let d = &t[k]["offset_rad"];
        assert!((num(&d[0]) + 0.088).abs() < 0.003, "{t}");
        assert!((num(&d[1]) - 0.114).abs() < 0.003, "{t}");
    }
    let text = std::fs::read_to_string(&out).expect("file");
    assert!(
        text.contains("# angle offsets estimated with the parameters"),
        "{text}"
    );
    assert!(dpend_rig::read_params(&out).is_ok());
}

/// The text report with the refinement (a short run: three iterations of
/// the plain output-error fit).
#[test]
fn refine_text_report_shows_both_estimates() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("refined.yml");
    let assert = dpend()
        .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
        .arg(&out)
        .args(["--validate", &traj(0), "--refine", "output-error"])
        .args(["--segment", "whole", "--segment-start", "measured"])
        .args(["--max-iterations", "3", "--torque-weight", "0.3"])
        .assert()
        .success()
        .stderr(predicate::str::contains("refined by output error"));
    let report = String::from_utf8(assert.get_output().stdout.clone()).expect("utf8");
    for what in [
        "output-error refinement: 1 segment(s) of the whole record, measured starts, torque \
         weight 0.3",
        "3 iterations, not converged",
        "stopped after 3 iterations",
        "the file holds the refined parameters",
        "fitted (eq. error)",
    ] {
        assert!(report.contains(what), "{what}: {report}");
    }
    // Both validations side by side, three columns each.
    let replay = report
        .lines()
        .skip_while(|l| !l.starts_with("replay error"))
        .find(|l| l.contains("trajectory_00.csv"))
        .expect("replay row");
    assert_eq!(replay.split_whitespace().count(), 7, "{replay}");
}

/// The refinement's flags: bad values are usage errors naming the flag and
/// its range; without `--refine output-error` they are refused.
#[test]
fn refine_flags_are_checked() {
    let dir = tempfile::tempdir().expect("dir");
    let out = dir.path().join("fitted.yml");
    for (extra, what) in [
        (
            vec!["--refine", "output-error", "--segment", "0"],
            "--segment 0",
        ),
        (
            vec!["--refine", "output-error", "--segment", "-1"],
            "number of seconds > 0",
        ),
        (
            vec!["--refine", "output-error", "--segment", "soon"],
            "or `whole`",
        ),
        (
            vec!["--refine", "output-error", "--segment", "0.001"],
            "at least 5 rows",
        ),
        (
            vec!["--refine", "output-error", "--torque-weight", "-1"],
            "--torque-weight -1",
        ),
        (
            vec!["--refine", "output-error", "--torque-weight", "inf"],
            "finite number >= 0",
        ),
        (
            vec!["--refine", "output-error", "--max-iterations", "0"],
            "1 to 100000",
        ),
        (
            vec!["--segment", "1"],
            "--segment only apply with --refine output-error",
        ),
        (
            vec!["--segment-start", "free", "--torque-weight", "1"],
            "--segment-start, --torque-weight only apply",
        ),
        (vec!["--refine", "sideways"], "sideways"),
        (
            vec!["--refine", "output-error", "--segment-start", "later"],
            "later",
        ),
    ] {
        dpend()
            .args(["identify", "--log", &traj(1), "--params", &prior(), "-o"])
            .arg(&out)
            .args(&extra)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(what));
        assert!(!out.exists(), "{extra:?}");
    }
}
