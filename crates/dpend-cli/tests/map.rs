//! `dpend map` and `dpend merge`, end to end.
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use std::path::Path;

fn dpend() -> Command {
    Command::cargo_bin("dpend").unwrap()
}

/// The float64 values of one of our NPY files (header skipped).
fn values(path: &Path) -> Vec<f64> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let h = 10 + u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!(h % 64, 0);
    b[h..]
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// Run `dpend ARGS`, expect a usage error (exit code 2), return its stderr.
fn usage_error(args: &[&str]) -> String {
    let out = dpend().args(args).assert().code(2).get_output().clone();
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A PNG file's size and how many distinct RGB colours it has.
fn png_size_and_colours(path: &Path) -> ((u32, u32), usize) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let mut colours = std::collections::HashSet::new();
    for p in buf[..info.buffer_size()].chunks_exact(ch) {
        colours.insert([p[0], p[1], p[2]]);
    }
    ((info.width, info.height), colours.len())
}

fn map_cmd(dir: &Path, kind: &str, extra: &[&str], out: &str) {
    let mut args = vec!["map", kind];
    args.extend_from_slice(extra);
    let o = dir.join(out);
    args.extend_from_slice(&["--quiet", "--output", o.to_str().unwrap()]);
    dpend().args(&args).assert().success();
}

#[test]
fn shards_merge_to_the_single_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (kind, axes) in [
        (
            "flip",
            [
                "--x",
                "theta1=-180:180:37",
                "--y",
                "theta2=-180:180:29",
                "--degrees",
            ]
            .as_slice(),
        ),
        (
            "final",
            [
                "--x",
                "m2=0.5:2:11",
                "--y",
                "theta1=-3:3:13",
                "--theta2",
                "1",
                "--t-end",
                "2",
            ]
            .as_slice(),
        ),
        (
            "poincare",
            [
                "--x",
                "theta1=-1.5:1.5:7",
                "--y",
                "omega1=-6:4:9",
                "--energy",
                "-10",
                "--crossings",
                "15",
                "--t-end",
                "60",
            ]
            .as_slice(),
        ),
        (
            "ftle",
            [
                "--x",
                "theta1=-3:3:9",
                "--y",
                "omega2=-1:1:7",
                "--theta2",
                "0.5",
                "--t-end",
                "3",
            ]
            .as_slice(),
        ),
    ] {
        map_cmd(d, kind, axes, "whole.npy");
        let mut parts = Vec::new();
        for k in 1..=4 {
            let name = format!("part{k}.npy");
            let mut a = axes.to_vec();
            let s = format!("{k}/4");
            a.extend_from_slice(&["--shard", &s]);
            map_cmd(d, kind, &a, &name);
            parts.push(d.join(name));
        }
        parts.reverse();
        let merged = d.join("merged.npy");
        dpend()
            .arg("merge")
            .args(&parts)
            .args(["--output", merged.to_str().unwrap()])
            .assert()
            .success();
        assert_eq!(
            std::fs::read(d.join("whole.npy")).unwrap(),
            std::fs::read(&merged).unwrap(),
            "{kind}"
        );
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("merged.json")).unwrap()).unwrap();
        assert_eq!(meta["kind"], kind);
        // A missing part is an error, not a smaller map, and writes nothing.
        dpend()
            .arg("merge")
            .args(&parts[1..])
            .args(["--output", d.join("bad.npy").to_str().unwrap()])
            .assert()
            .code(2);
        assert!(!d.join("bad.npy").exists() && !d.join("bad.json").exists());
        // Merging into one of the parts reads that part whole before the
        // merged map replaces it (the output is staged and renamed).
        let into = parts[0].clone();
        dpend()
            .arg("merge")
            .args(&parts)
            .args(["--output", into.to_str().unwrap()])
            .assert()
            .success();
        assert_eq!(
            std::fs::read(d.join("whole.npy")).unwrap(),
            std::fs::read(&into).unwrap(),
            "{kind} merged into a part"
        );
    }
}

#[test]
fn flip_map_values_and_numpy_load() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("flip.npy");
    dpend()
        .args(["map", "flip", "--x", "theta1=-3.1:3.1:21", "--y"])
        .args(["theta2=-3.1:3.1:15", "--t-end", "10", "--quiet", "--output"])
        .arg(&f)
        .assert()
        .success();
    let v = values(&f);
    assert_eq!(v.len(), 21 * 15);
    // Centre (0, 0): at rest at the bottom, never flips: T.
    assert_eq!(v[7 * 21 + 10], 10.0);
    // Low energy (2 cos θ1 + cos θ2 > 1 from rest) never flips; everything within [0, T].
    for r in 0..15 {
        for c in 0..21 {
            let (t1, t2) = (-3.1 + 6.2 * c as f64 / 20.0, -3.1 + 6.2 * r as f64 / 14.0);
            let x = v[r * 21 + c];
            assert!((0.0..=10.0).contains(&x));
            if 2.0 * t1.cos() + t2.cos() > 1.0 + 1e-9 {
                assert_eq!(x, 10.0, "({t1}, {t2})");
            }
        }
    }
    assert!(v.iter().any(|&x| x < 5.0));
    let sum: f64 = v.iter().sum();
    let script = format!(
        "import numpy as np\na = np.load({:?})\nprint(a.shape, a.dtype, repr(float(a.sum())), repr(float(a[7, 10])), repr(float(a[3, 4])))",
        f.to_str().unwrap()
    );
    require_numpy();
    let o = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut it = text.trim().rsplitn(4, ' ');
    let (c, b, s) = (it.next().unwrap(), it.next().unwrap(), it.next().unwrap());
    assert_eq!(it.next().unwrap(), "(15, 21) float64");
    assert_eq!(c.parse::<f64>().unwrap(), v[3 * 21 + 4]);
    assert_eq!(b.parse::<f64>().unwrap(), v[7 * 21 + 10]);
    // NumPy sums pairwise: equal to rounding.
    assert!((s.parse::<f64>().unwrap() - sum).abs() < 1e-9 * sum);
}

#[test]
fn final_map_has_three_dimensions_for_numpy() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("final.npy");
    dpend()
        .args([
            "map",
            "final",
            "--x",
            "theta1=0:1:3",
            "--y",
            "g=1:10:2",
            "--theta2",
            "0.5",
        ])
        .args(["--t-end", "1", "--quiet", "--output"])
        .arg(&f)
        .assert()
        .success();
    let b = std::fs::read(&f).unwrap();
    let header = String::from_utf8_lossy(&b[10..128]);
    assert!(header.contains("'shape': (2, 3, 4)"), "{header}");
    assert_eq!(values(&f).len(), 24);
    // θ1 = 0, θ2 = 0.5 start at row 0 col 0: θ1(1) moved, finite.
    assert!(values(&f).iter().all(|v| v.is_finite()));
}

#[test]
fn bad_map_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x.npy");
    let o = o.to_str().unwrap();
    for args in [
        vec![
            "map",
            "flip",
            "--x",
            "phi=0:1:3",
            "--y",
            "theta2=0:1:3",
            "--output",
            o,
        ],
        vec![
            "map",
            "flip",
            "--x",
            "theta1=0:1:3",
            "--y",
            "theta1=0:1:3",
            "--output",
            o,
        ],
        vec![
            "map",
            "flip",
            "--x",
            "theta1=0:1:0",
            "--y",
            "theta2=0:1:3",
            "--output",
            o,
        ],
        vec![
            "map",
            "flip",
            "--x",
            "theta1=0:1:3",
            "--y",
            "theta2=0:1:3",
            "--shard",
            "4/3",
            "--output",
            o,
        ],
        vec![
            "map",
            "flip",
            "--x",
            "theta1=0:1:3",
            "--y",
            "m1=-1:1:3",
            "--output",
            o,
        ],
        vec![
            "map",
            "flip",
            "--x",
            "theta1=0:1:3",
            "--y",
            "theta2=0:1:3",
            "--method",
            "dop853",
            "--output",
            o,
        ],
    ] {
        dpend().args(&args).assert().code(2);
    }
}

/// Bad `--method` values and tolerances are usage errors naming the flag
/// and the allowed range.
#[test]
fn bad_method_flags_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x.npy");
    let o = o.to_str().unwrap();
    let axes = ["map", "flip", "--x", "theta1=0:1:3", "--y", "theta2=0:1:3"];
    for (extra, want) in [
        (
            vec!["--method", "dopri5", "--rtol", "1.5"],
            "`rtol` = 1.5: must be finite, >= 0 and < 1",
        ),
        (
            vec!["--method", "dopri5", "--atol", "-1"],
            "`atol` = -1: must be finite and >= 0",
        ),
        (
            vec!["--method", "dopri5", "--rtol", "0", "--atol", "0"],
            "rtol and atol must not both be zero",
        ),
        (
            vec!["--method", "dopri5", "--step", "0.01"],
            "`step` applies only to the fixed-step methods",
        ),
        (
            vec!["--method", "gl4", "--step", "-0.1"],
            "`step` = -0.1: must be a finite number > 0",
        ),
        (
            vec!["--method", "rk4", "--rtol", "1e-6"],
            "`rtol` applies only to --method dopri5",
        ),
        (
            vec!["--method", "gauss6"],
            "--method rk4, gauss4 (gl4) or dopri5",
        ),
        (
            vec!["--method", "euler"],
            "invalid value 'euler' for '--method",
        ),
    ] {
        let mut args = axes.to_vec();
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["--output", o]);
        let err = usage_error(&args);
        assert!(err.contains(want), "{extra:?}: {err}");
    }
}

/// `--method gauss4` (or `gl4`) and `--method dopri5`: the values are the
/// single-trajectory solvers' for each cell, bit for bit; the method and the
/// tolerances are in the side file; shards merge to the whole map.
#[test]
fn map_methods_equal_the_single_solvers() {
    use dpend::models::Pendulum;
    use dpend::ode::{Dopri5, Dopri5Options, Gauss, GaussOrder, Stepper};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let axes = [
        "--x",
        "theta1=-3:3:7",
        "--y",
        "theta2=-1:2:5",
        "--model",
        "point-mass",
        "--m1",
        "1",
        "--m2",
        "1",
        "--l1",
        "1",
        "--l2",
        "1",
        "--g",
        "9.81",
        "--t-end",
        "2",
    ];
    let run = |extra: &[&str], name: &str| {
        let mut a = axes.to_vec();
        a.extend_from_slice(extra);
        map_cmd(d, "final", &a, name);
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join(name).with_extension("json")).unwrap(),
        )
        .unwrap();
        (values(&d.join(name)), meta)
    };
    let (gl, gmeta) = run(&["--method", "gl4", "--step", "0.013"], "gl.npy");
    assert_eq!(gmeta["method"], "gauss4");
    assert_eq!(gmeta["step"], 0.013);
    assert!(gmeta["rtol"].is_null());
    let (dp, dmeta) = run(
        &["--method", "dopri5", "--rtol", "1e-8", "--atol", "1e-10"],
        "dp.npy",
    );
    assert_eq!(dmeta["method"], "dopri5");
    assert_eq!(dmeta["rtol"], 1e-8);
    assert_eq!(dmeta["atol"], 1e-10);
    assert!(dmeta["step"].is_null());
    let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let ax = |from: f64, to: f64, n: usize, i: usize| {
        if i + 1 == n {
            to
        } else {
            from + (to - from) * (i as f64 / (n - 1) as f64)
        }
    };
    for r in 0..5 {
        for c in 0..7 {
            let y0 = p
                .canonical_from_velocities([ax(-3.0, 3.0, 7, c), ax(-1.0, 2.0, 5, r), 0.0, 0.0])
                .unwrap();
            let mut g = Gauss::new(p, 0.0, y0, 2.0, 0.013, GaussOrder::Four).unwrap();
            while !g.finished() {
                g.step().unwrap();
            }
            let opts = Dopri5Options::with_tol(1e-8, 1e-10).unwrap();
            let mut s = Dopri5::new(p, 0.0, y0, 2.0, opts).unwrap();
            while !s.finished() {
                s.step().unwrap();
            }
            let k = 4 * (r * 7 + c);
            for j in 0..4 {
                assert_eq!(gl[k + j].to_bits(), g.y()[j].to_bits(), "gauss4 ({r}, {c})");
                assert_eq!(dp[k + j].to_bits(), s.y()[j].to_bits(), "dopri5 ({r}, {c})");
            }
        }
    }
    // Shards of a dopri5 flip map merge to the whole one, byte for byte.
    let flip = [
        "--x",
        "theta1=-3:3:11",
        "--y",
        "theta2=-3:3:9",
        "--method",
        "dopri5",
    ];
    map_cmd(d, "flip", &flip, "whole.npy");
    let mut parts = Vec::new();
    for k in 1..=3 {
        let mut a = flip.to_vec();
        let s = format!("{k}/3");
        a.extend_from_slice(&["--shard", &s]);
        let name = format!("p{k}.npy");
        map_cmd(d, "flip", &a, &name);
        parts.push(d.join(name));
    }
    let merged = d.join("merged.npy");
    dpend()
        .arg("merge")
        .args(&parts)
        .args(["--output", merged.to_str().unwrap()])
        .assert()
        .success();
    assert_eq!(
        std::fs::read(d.join("whole.npy")).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    // The work map: three values per cell.
    map_cmd(d, "work", &flip, "work.npy");
    let w = values(&d.join("work.npy"));
    assert_eq!(w.len(), 11 * 9 * 3);
    assert!(w
        .chunks(3)
        .all(|c| c[0] >= 1.0 && c[2] == 2.0 + 6.0 * (c[0] + c[1])));
}

/// `--png` draws the map (viridis with a colour bar) beside the NPY; the
/// picture has the figure's size and is not blank; `final` has no picture.
#[test]
fn map_png_picture() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("flip.png");
    let npy = dir.path().join("flip.npy");
    dpend()
        .args([
            "map",
            "flip",
            "--x",
            "theta1=-3:3:40",
            "--y",
            "theta2=-3:3:30",
            "--t-end",
            "3",
            "--quiet",
        ])
        .arg("--output")
        .arg(&npy)
        .arg("--png")
        .arg(&png)
        .assert()
        .success();
    assert_eq!(values(&npy).len(), 1200);
    let (size, colours) = png_size_and_colours(&png);
    assert_eq!(size, (760, 640));
    assert!(colours > 50, "{colours} colours");
    let bad = dir.path().join("final.npy");
    dpend()
        .args([
            "map",
            "final",
            "--x",
            "theta1=-3:3:4",
            "--y",
            "theta2=-3:3:4",
            "--quiet",
            "--png",
            "x.png",
        ])
        .arg("--output")
        .arg(&bad)
        .assert()
        .code(2);
}

/// `dpend map poincare`: NPY of shape (ny, nx, K, 2) with NaN for the seeds
/// that cannot have the energy, the side file, the picture (every crossing
/// a dot), and NumPy reads the shape.
#[test]
fn poincare_map_npy_json_png() {
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("pc.npy");
    let png = dir.path().join("pc.png");
    dpend()
        .args([
            "map",
            "poincare",
            "--x",
            "theta1=-1.5:1.5:6",
            "--y",
            "omega1=-7:4:5",
        ])
        .args([
            "--energy",
            "-10",
            "--crossings",
            "30",
            "--t-end",
            "200",
            "--quiet",
        ])
        .arg("--output")
        .arg(&npy)
        .arg("--png")
        .arg(&png)
        .assert()
        .success();
    let b = std::fs::read(&npy).unwrap();
    let header = String::from_utf8_lossy(&b[10..128]);
    assert!(header.contains("'shape': (5, 6, 30, 2)"), "{header}");
    let v = values(&npy);
    assert_eq!(v.len(), 5 * 6 * 30 * 2);
    let seeds: Vec<&[f64]> = v.chunks(60).collect();
    let nan = seeds
        .iter()
        .filter(|s| s.iter().all(|x| x.is_nan()))
        .count();
    let full = seeds
        .iter()
        .filter(|s| s.iter().all(|x| x.is_finite()))
        .count();
    assert!(
        nan >= 1 && full >= 10,
        "{nan} NaN seeds, {full} with 30 crossings"
    );
    // The crossings lie within the allowed region: |θ1| < π/2 + a bit at
    // E = −10 J (−G1 cos θ1 − G2 <= E).
    for s in &seeds {
        for p in s.chunks(2).filter(|p| p[0].is_finite()) {
            assert!(19.62 * p[0].cos() + 9.81 >= 10.0 - 1e-3, "{p:?}");
        }
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("pc.json")).unwrap())
            .unwrap();
    assert_eq!(meta["kind"], "poincare");
    assert_eq!(meta["energy"], -10.0);
    assert_eq!(meta["crossings"], 30);
    assert_eq!(meta["section"]["coord"], "theta2");
    assert_eq!(meta["section"]["direction"], "rising");
    assert_eq!(meta["projection"]["x"], "theta1");
    assert_eq!(meta["full_shape"], serde_json::json!([5, 6, 30, 2]));
    assert_eq!(meta["t_end"], 200.0);
    assert_eq!(meta["step"], 0.01);
    let (size, colours) = png_size_and_colours(&png);
    assert_eq!(size, (800, 700));
    assert!(colours > 20, "{colours} colours");
    require_numpy();
    let script = format!(
        "import numpy as np\na = np.load({:?})\nprint(a.shape, a.dtype, int(np.isnan(a).all(axis=(2, 3)).sum()), repr(float(a[2, 3, 0, 1])))",
        npy.to_str().unwrap()
    );
    let o = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let (head, last) = text.trim().rsplit_once(' ').unwrap();
    assert_eq!(head, format!("(5, 6, 30, 2) float64 {nan}"));
    assert_eq!(
        last.parse::<f64>().unwrap().to_bits(),
        v[((2 * 6 + 3) * 30) * 2 + 1].to_bits()
    );
}

/// Bad `dpend map poincare` flags: usage errors (exit 2) that name the flag
/// and what is allowed, and no file written.
#[test]
fn bad_poincare_map_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x.npy");
    let o = o.to_str().unwrap();
    let base = [
        "map",
        "poincare",
        "--x",
        "theta1=-1:1:3",
        "--y",
        "omega1=-1:1:3",
    ];
    for (extra, says) in [
        (vec!["--energy", "-30"], "must be a finite number >= -29.43"),
        (
            vec!["--energy", "-10", "--crossings", "0"],
            "`crossings` = 0: must be in 1..=100000",
        ),
        (
            vec!["--energy", "-10", "--crossings", "1000000"],
            "1..=100000",
        ),
        (vec![], "needs --energy"),
        (
            vec!["--energy", "-10", "--direction", "both"],
            "rising or falling",
        ),
        (
            vec!["--energy", "-10", "--section", "omega1=0"],
            "theta1=VALUE or theta2=VALUE",
        ),
        (
            vec!["--energy", "-10", "--section", "theta1=0"],
            "must be theta2 and omega2",
        ),
        (vec!["--energy", "-10", "--theta1", "0.5"], "do not apply"),
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["--output", o]);
        let err = usage_error(&args);
        assert!(err.contains(says), "{extra:?}: {err}");
        assert!(!Path::new(o).exists(), "{extra:?} wrote {o}");
    }
    // Axes, energies and kinds that do not fit together.
    for (args, says) in [
        (
            ["poincare", "theta2=-1:1:3", "omega1=-1:1:3", "-10"],
            "--x and --y must be theta1 and omega1",
        ),
        (
            ["poincare", "theta1=2:3:3", "omega1=-1:1:3", "-15"],
            "no seed of the grid can have `energy` = -15 J",
        ),
        (
            ["flip", "theta1=-1:1:3", "theta2=-1:1:3", "-10"],
            "--energy applies to `dpend map poincare` only",
        ),
    ] {
        let [kind, x, y, energy] = args;
        let args = [
            "map", kind, "--x", x, "--y", y, "--energy", energy, "--output", o,
        ];
        let err = usage_error(&args);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!Path::new(o).exists(), "{args:?} wrote {o}");
    }
}

/// The NumPy checks need python3 with numpy: without them the test fails
/// (saying so) rather than passing untested. `.ci/run` installs numpy.
fn require_numpy() {
    let ok = std::process::Command::new("python3")
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "this test loads the map with NumPy: install it (`python3 -m pip install numpy`; .ci/run does)"
    );
}

/// The files in `dir`, sorted.
fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `--output` must end in .npy (the map is NPY whatever the name says):
/// a usage error naming the flag and the extension, and nothing written.
#[test]
fn map_output_must_be_npy() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["x.csv", "x.NPY.json", "x"] {
        let o = dir.path().join(name);
        let err = usage_error(&[
            "map",
            "flip",
            "--x",
            "theta1=0:1:3",
            "--y",
            "theta2=0:1:3",
            "--quiet",
            "--output",
            o.to_str().unwrap(),
        ]);
        assert!(
            err.contains(&format!("`output` = {}", o.display()))
                && err.contains("must end in .npy"),
            "{name}: {err}"
        );
        assert!(files_in(dir.path()).is_empty(), "{name}");
    }
    // Any case of the extension is NPY.
    map_cmd(
        dir.path(),
        "flip",
        &[
            "--x",
            "theta1=0:1:3",
            "--y",
            "theta2=0:1:3",
            "--t-end",
            "0.1",
        ],
        "x.NPY",
    );
    assert_eq!(files_in(dir.path()), ["x.NPY", "x.json"]);
}

/// Every output path is checked before computing: a `--png` in a folder
/// that does not exist, or a side file whose path is a directory, is a
/// usage error at once (the map here would take hours) naming the flag,
/// and nothing is written.
#[test]
fn output_paths_are_checked_before_computing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let npy = d.join("big.npy");
    let run = |extra: &[&str]| {
        let out = dpend()
            .args([
                "map",
                "flip",
                "--x",
                "theta1=-3:3:4096",
                "--y",
                "theta2=-3:3:4096",
            ])
            .args(["--t-end", "10000", "--quiet", "--output"])
            .arg(&npy)
            .args(extra)
            .timeout(std::time::Duration::from_secs(60))
            .assert()
            .code(2)
            .get_output()
            .clone();
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let png = d.join("no-such-folder").join("big.png");
    let err = run(&["--png", png.to_str().unwrap()]);
    assert!(
        err.contains(&format!(
            "`png` = {}: cannot create a file in",
            png.display()
        )),
        "{err}"
    );
    assert!(files_in(d).is_empty(), "{:?}", files_in(d));
    std::fs::create_dir(d.join("big.json")).unwrap();
    let err = run(&[]);
    assert!(
        err.contains("`output` = ") && err.contains("big.json is a directory"),
        "{err}"
    );
    assert_eq!(files_in(d), ["big.json"]);
}

/// A side file that cannot be written leaves no NPY behind.
#[test]
fn a_side_file_failure_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("m.json")).unwrap();
    let o = d.join("m.npy");
    let err = usage_error(&[
        "map",
        "flip",
        "--x",
        "theta1=0:1:3",
        "--y",
        "theta2=0:1:3",
        "--t-end",
        "0.1",
        "--output",
        o.to_str().unwrap(),
    ]);
    assert!(err.contains("m.json is a directory"), "{err}");
    assert_eq!(files_in(d), ["m.json"]);
}

/// A picture that fails after computing (no orbit crosses the section
/// before `--t-end`: nothing to draw) writes none of the files, and an
/// older map of the same name stays as it was.
#[test]
fn a_failed_picture_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "--x",
        "theta1=-1.5:1.5:3",
        "--y",
        "omega1=-6:4:3",
        "--energy",
        "-10",
        "--crossings",
        "5",
    ];
    map_cmd(
        d,
        "poincare",
        &[&args[..], &["--t-end", "20"]].concat(),
        "pc.npy",
    );
    let (npy, json) = (
        std::fs::read(d.join("pc.npy")).unwrap(),
        std::fs::read(d.join("pc.json")).unwrap(),
    );
    let o = d.join("pc.npy");
    let png = d.join("pc.png");
    let mut a = vec!["map", "poincare"];
    a.extend_from_slice(&args);
    a.extend_from_slice(&["--t-end", "0.05", "--quiet", "--output"]);
    a.push(o.to_str().unwrap());
    a.extend_from_slice(&["--png", png.to_str().unwrap()]);
    let err = usage_error(&a);
    assert!(
        err.contains("nothing to draw") && err.contains("nothing is written"),
        "{err}"
    );
    assert_eq!(files_in(d), ["pc.json", "pc.npy"]);
    assert_eq!(std::fs::read(d.join("pc.npy")).unwrap(), npy);
    assert_eq!(std::fs::read(d.join("pc.json")).unwrap(), json);
}

/// `dpend map megno|fli|sali|gali`: each cell bit for bit the single-orbit
/// reference `dpend_ensemble::tangent::orbit` of its start, the side file's
/// definition and parameters, shards merged byte for byte, a picture, and
/// the refusals (exit 2, nothing written).
#[test]
fn indicator_maps() {
    use dpend_ensemble::tangent;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = dpend::models::Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81).unwrap();
    let axes = [
        "--x",
        "theta1=-3:3:5",
        "--y",
        "theta2=-2:2:3",
        "--t-end",
        "1.505",
    ];
    for (kind, extra, field) in [
        ("megno", vec![], 0usize),
        ("fli", vec!["--renorm", "7"], 1),
        ("sali", vec![], 2),
        ("gali", vec!["--k", "3"], 4),
        ("gali", vec![], 3),
    ] {
        let mut args = axes.to_vec();
        args.extend(extra.iter().copied());
        map_cmd(d, kind, &args, "ind.npy");
        let v = values(&d.join("ind.npy"));
        let side: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("ind.json")).unwrap()).unwrap();
        assert_eq!(side["kind"], kind);
        let renorm = if kind == "fli" { 7 } else { 10 };
        assert_eq!(side["indicator"]["renorm_steps"], renorm);
        assert!(side.get("ftle").is_none() && side.get("flip").is_none());
        for r in 0..3 {
            for c in 0..5 {
                let y0 = [-3.0 + 1.5 * c as f64, -2.0 + 2.0 * r as f64, 0.0, 0.0];
                let o = tangent::orbit(&p, y0, 0.01, 1.505, renorm);
                let want = [o.mean_megno, o.fli, o.sali, o.gali[0], o.gali[1]][field];
                assert_eq!(v[r * 5 + c].to_bits(), want.to_bits(), "{kind} ({r}, {c})");
            }
        }
    }
    // Shards merge to the single run byte for byte.
    let ax = [
        "--x",
        "theta1=-3:3:6",
        "--y",
        "theta2=-3:3:5",
        "--t-end",
        "1",
    ];
    map_cmd(d, "sali", &ax, "whole.npy");
    let mut parts = vec![];
    for k in 1..=3 {
        let mut a = ax.to_vec();
        let s = format!("{k}/3");
        a.extend(["--shard", s.as_str()]);
        map_cmd(d, "sali", &a, &format!("part{k}.npy"));
        parts.push(d.join(format!("part{k}.npy")));
    }
    dpend()
        .arg("merge")
        .args(&parts)
        .arg("-o")
        .arg(d.join("joined.npy"))
        .assert()
        .success();
    assert_eq!(
        std::fs::read(d.join("joined.npy")).unwrap(),
        std::fs::read(d.join("whole.npy")).unwrap()
    );
    // A picture on a log scale (SALI) and MEGNO clipped to [0, 8].
    for kind in ["sali", "megno"] {
        let png = d.join(format!("{kind}.png"));
        let mut a = vec![
            "map",
            kind,
            "--x",
            "theta1=-3:3:24",
            "--y",
            "theta2=-3:3:20",
        ];
        a.extend([
            "--t-end",
            "5",
            "--quiet",
            "--png",
            png.to_str().unwrap(),
            "-o",
        ]);
        dpend().args(&a).arg(d.join("pic.npy")).assert().success();
        let (size, colours) = png_size_and_colours(&png);
        assert_eq!(size, (760, 640));
        assert!(colours > 30, "{kind}: {colours} colours");
    }
    // Refusals name the flag; nothing is written.
    let bad = d.join("bad.npy");
    let b = bad.to_str().unwrap();
    for (args, words) in [
        (vec!["gali", "--k", "5"], vec!["`k` = 5", "2, 3 or 4"]),
        (vec!["megno", "--k", "2"], vec!["--k", "gali"]),
        (vec!["sali", "--method", "dopri5"], vec!["rk4"]),
        (vec!["fli", "--method", "gauss4"], vec!["rk4"]),
        (vec!["megno", "--renorm", "0"], vec!["--renorm"]),
    ] {
        let mut a = vec!["map"];
        a.extend(args.iter().copied());
        a.extend(["--x", "theta1=-1:1:3", "--y", "theta2=-1:1:3", "-o", b]);
        let err = usage_error(&a);
        for w in words {
            assert!(err.contains(w), "{args:?}: {w:?} not in {err}");
        }
        assert!(!bad.exists() && !d.join("bad.json").exists());
    }
}

/// `DPEND_SIMD` caps the lanes' vector instructions: every cap writes the
/// same bytes, the report says which lanes ran, and a value outside the
/// table is refused (exit 2) before anything is written.
#[test]
fn the_simd_cap_changes_the_speed_not_the_bits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "map",
        "final",
        "--x",
        "theta1=-3:3:24",
        "--y",
        "theta2=-3:3:16",
        "--t-end",
        "5",
        "--step",
        "0.01",
    ];
    let mut bytes = Vec::new();
    for cap in ["auto", "avx2", "baseline", ""] {
        let out = d.join(format!("m-{cap}.npy"));
        let a = dpend()
            .env("DPEND_SIMD", cap)
            .args(args)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        let lanes = match cap {
            "baseline" => vec!["(baseline lanes)"],
            "avx2" => vec!["(AVX2 lanes)", "(baseline lanes)"],
            _ => vec!["(AVX-512 lanes)", "(AVX2 lanes)", "(baseline lanes)"],
        };
        assert!(lanes.iter().any(|l| err.contains(l)), "{cap}: {err}");
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(bytes.iter().all(|b| *b == bytes[0]));
    let out = d.join("bad.npy");
    let a = dpend()
        .env("DPEND_SIMD", "sse9")
        .args(args)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        err.contains("DPEND_SIMD=\"sse9\"") && err.contains("auto, avx512, avx2 or baseline"),
        "{err}"
    );
    assert!(!out.exists() && !d.join("bad.json").exists());
}
