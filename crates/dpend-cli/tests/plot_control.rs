//! The control issue's command-line items: `dpend map roa` (the same run
//! and files as `dpend control roa`), `dpend plot control FILE` (the
//! closed-loop figure from a run's file) and `dpend animate --control FILE`
//! (the joint torques drawn as arcs, checked on the decoded GIF's pixels).

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn map_roa_and_control_roa_write_the_same_files() {
    let dir = tempfile::tempdir().expect("tmp");
    let grid = [
        "--input",
        "both",
        "--torque-limit",
        "3",
        "--x",
        "q1=2.9:3.4:4",
        "--y",
        "q2=-0.3:0.3:3",
        "--t-end",
        "1",
        "-q",
    ];
    let a = dir.path().join("a.npy");
    let b = dir.path().join("b.npy");
    dpend()
        .args(["map", "roa", "--controller", "lqr"])
        .args(grid)
        .arg("-o")
        .arg(&a)
        .assert()
        .success();
    dpend()
        .args(["control", "roa"])
        .args(grid)
        .arg("-o")
        .arg(&b)
        .assert()
        .success();
    let read = |p: &Path| std::fs::read(p).expect("file");
    assert_eq!(read(&a), read(&b), "the NPYs differ");
    assert_eq!(
        read(&dir.path().join("a.json")),
        read(&dir.path().join("b.json")),
        "the side files differ"
    );
    // The map is a real one: 12 float64 values after the header, some caught.
    let bytes = read(&a);
    let v: Vec<f64> = bytes[bytes.len() - 12 * 8..]
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
        .collect();
    assert!(v.iter().any(|x| x.is_finite()), "{v:?}");
    // The map kinds still parse beside the subcommand.
    dpend()
        .args([
            "map",
            "flip",
            "--x",
            "theta1=-1:1:3",
            "--y",
            "theta2=-1:1:3",
        ])
        .args(["--t-end", "0.5", "--quiet", "-o"])
        .arg(dir.path().join("flip.npy"))
        .assert()
        .success();
    // Help names it; a bad axis is the same usage error under both names.
    dpend()
        .args(["map", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("roa").and(predicate::str::contains("control roa")));
    dpend()
        .args(["map", "roa", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("--controller"));
    let bad = dir.path().join("bad.npy");
    for cmd in [["map", "roa"], ["control", "roa"]] {
        dpend()
            .args(cmd)
            .args(["--x", "q3=0:1:4", "--y", "q1=0:1:4", "-o"])
            .arg(&bad)
            .assert()
            .code(2)
            .stderr(predicate::str::contains("NAME=FROM:TO:N"));
    }
    assert!(!bad.exists());
}

/// A `dpend control simulate` run of the acrobot's swing-up, to `name`.
fn simulate(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    dpend()
        .arg("control")
        .arg("simulate")
        .arg("--config")
        .arg(examples().join("acrobot.toml"))
        .args(args)
        .args(["-q", "-o"])
        .arg(&out)
        .assert()
        .success();
    out
}

fn png_rgb(path: &Path) -> (usize, usize, Vec<u8>) {
    let dec = png::Decoder::new(std::fs::File::open(path).expect("png"));
    let mut r = dec.read_info().expect("info");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    (info.width as usize, info.height as usize, buf)
}

fn near(px: &[u8], c: [u8; 3], tol: i32) -> bool {
    (0..3).all(|k| (px[k] as i32 - c[k] as i32).abs() <= tol)
}

#[test]
fn plot_control_draws_the_run_from_csv_and_json() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let swing = [
        "--controller",
        "swingup",
        "--input",
        "elbow",
        "--t-end",
        "6",
    ];
    let csv = simulate(d, "run.csv", &swing);
    let json = simulate(d, "run.json", &swing);
    // The CSV carries the joints' limits: the shoulder is not driven.
    let text = std::fs::read_to_string(&csv).expect("csv");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let row: Vec<&str> = text.lines().nth(1).expect("row").split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).expect(name);
    assert_eq!(row[at("tau1_limit")], "0");
    assert_eq!(row[at("tau2_limit")], "6");
    // The handover, from the file's `lqr` column: the sample after the last 0.
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    let last_off = rows
        .iter()
        .rposition(|r| r[at("lqr")] == 0.0)
        .expect("swing-up");
    let handover = rows[last_off + 1][at("t")];
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("json");
    assert_eq!(doc["lqr_from"].as_f64(), Some(handover));
    assert!(handover > 1.0 && handover < 5.0, "{handover}");

    let a = d.join("from-csv.png");
    let b = d.join("from-json.png");
    for (src, out) in [(&csv, &a), (&json, &b)] {
        dpend()
            .args(["plot", "control"])
            .arg(src)
            .args(["--title", "run", "-q", "-o"])
            .arg(out)
            .assert()
            .success();
    }
    // The two files hold the same run: the same picture, byte for byte.
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
    // The handover line (the theme's orange, 230,159,0) is a vertical line
    // through the three panels, where t = handover on the time axis: the
    // plot spans x = 90 .. 966 px of the 1000 px (left margin 10 + 80 px
    // of labels, right 10 + 24), t = 0 .. 6 s.
    let (w, h, rgb) = png_rgb(&a);
    assert_eq!((w, h), (1000, 1000));
    let column_count = |x: usize| {
        (0..h)
            .filter(|&y| near(&rgb[3 * (y * w + x)..], [230, 159, 0], 40))
            .count()
    };
    let (best, count) = (0..w)
        .map(|x| (x, column_count(x)))
        .max_by_key(|&(_, c)| c)
        .expect("columns");
    let expected = 90.0 + handover / 6.0 * 876.0;
    assert!(count > 500, "the handover line has only {count} px");
    assert!(
        (best as f64 - expected).abs() < 6.0,
        "handover line at x = {best}, expected {expected:.0}"
    );
    // A run that is LQR throughout has no handover line.
    let lqr = simulate(
        d,
        "lqr.csv",
        &["--controller", "lqr", "--input", "both", "--t-end", "1"],
    );
    let c = d.join("lqr.png");
    dpend()
        .args(["plot", "control"])
        .arg(&lqr)
        .args(["--width", "600", "--height", "700", "-q", "-o"])
        .arg(&c)
        .assert()
        .success();
    let (w, h, rgb) = png_rgb(&c);
    assert_eq!((w, h), (600, 700));
    let orange = (0..w * h)
        .filter(|&i| near(&rgb[3 * i..], [230, 159, 0], 40))
        .count();
    assert_eq!(orange, 0);
    // A file written before the limit columns still draws.
    let old = d.join("old.csv");
    let stripped: String = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            f[..f.len() - 2].join(",") + "\n"
        })
        .collect();
    std::fs::write(&old, stripped).expect("old");
    dpend()
        .args(["plot", "control"])
        .arg(&old)
        .args(["-q", "-o"])
        .arg(d.join("old.png"))
        .assert()
        .success();
}

#[test]
fn plot_control_refuses_bad_files_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).expect("write");
        p
    };
    let good_header = "t,q1,q2,q1_dot,q2_dot,tau1_cmd,tau2_cmd,tau1,tau2,lqr";
    let cases: Vec<(PathBuf, &str)> = vec![
        (d.join("missing.csv"), "cannot read"),
        (write("empty.csv", ""), "empty"),
        (write("empty.json", "  \n"), "empty"),
        (
            write(
                "cols.csv",
                "t,q1,q2,q1_dot,q2_dot,tau1_cmd,tau2_cmd,tau2\n0,0,0,0,0,0,0,0\n",
            ),
            "no column `tau1`",
        ),
        (
            write(
                "nan.csv",
                &format!("{good_header}\n0,0,0,0,0,0,0,0,0,0\n0.1,0,x,0,0,0,0,0,0,0\n"),
            ),
            "line 3, column `q2`: `x` is not a number",
        ),
        (
            write("one.csv", &format!("{good_header}\n0,0,0,0,0,0,0,0,0,0\n")),
            "at least two",
        ),
        (
            write(
                "nan-torque.csv",
                &format!("{good_header}\n0,0,0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,NaN,0,0\n"),
            ),
            "column `tau1`: sample 2 is not a finite number",
        ),
        (
            write(
                "short.csv",
                &format!("{good_header}\n0,0,0,0,0,0,0,0,0,0\n0.1,0,0,0\n"),
            ),
            "line 3: 4 fields, the header has 10",
        ),
        (
            write(
                "back.csv",
                &format!("{good_header}\n0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0\n"),
            ),
            "must increase",
        ),
        (
            write("keys.json", r#"{"t": [0, 1], "q1": [0, 0]}"#),
            "no key `q2`",
        ),
        (write("run.txt", "whatever"), ".csv or .json"),
    ];
    let out = d.join("out.png");
    for (file, msg) in &cases {
        dpend()
            .args(["plot", "control"])
            .arg(file)
            .arg("-o")
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(*msg));
        assert!(!out.exists(), "{}", file.display());
    }
    // No FILE, and a FILE for another kind.
    dpend()
        .args(["plot", "control", "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("needs the run"));
    dpend()
        .args(["plot", "trace"])
        .arg(d.join("empty.csv"))
        .arg("-o")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("only to `dpend plot control"));
    assert!(!out.exists());
    let before = files(d);
    dpend()
        .args(["animate", "--control"])
        .arg(d.join("empty.csv"))
        .arg("-o")
        .arg(d.join("a.gif"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--control"));
    assert_eq!(files(d), before);
}

/// The frames of a GIF as RGB pixels, each composed over the previous.
fn gif_frames(path: &Path) -> (usize, usize, Vec<Vec<u8>>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::fs::File::open(path).expect("gif"))
        .expect("info");
    let (w, h) = (dec.width() as usize, dec.height() as usize);
    let mut canvas = vec![255u8; 3 * w * h];
    let mut frames = Vec::new();
    while let Some(f) = dec.read_next_frame().expect("frame") {
        let (fw, fh) = (f.width as usize, f.height as usize);
        for y in 0..fh {
            for x in 0..fw {
                let s = 4 * (y * fw + x);
                if f.buffer[s + 3] == 0 {
                    continue;
                }
                let d = 3 * ((f.top as usize + y) * w + f.left as usize + x);
                canvas[d..d + 3].copy_from_slice(&f.buffer[s..s + 3]);
            }
        }
        frames.push(canvas.clone());
    }
    (w, h, frames)
}

/// The centroid of the pixels `is` picks.
fn centroid(w: usize, rgb: &[u8], is: impl Fn(&[u8]) -> bool) -> Option<(f64, f64)> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (i, px) in rgb.chunks_exact(3).enumerate() {
        if is(px) {
            sx += (i % w) as f64;
            sy += (i / w) as f64;
            n += 1.0;
        }
    }
    (n > 0.0).then(|| (sx / n, sy / n))
}

/// The directions (degrees, y up, from +x) of the pixels of colour `c` in
/// the innermost ring of them around `centre`: the arc, not its label
/// farther out.
fn ring_angles(w: usize, rgb: &[u8], centre: (f64, f64), c: [u8; 3]) -> Vec<f64> {
    let pts: Vec<(f64, f64)> = rgb
        .chunks_exact(3)
        .enumerate()
        .filter(|(_, px)| near(px, c, 30))
        .map(|(i, _)| ((i % w) as f64 - centre.0, centre.1 - (i / w) as f64))
        .collect();
    // The innermost 9 px band holding 25 of them (a few blended edge pixels
    // of the bob may match nearer in).
    let mut r: Vec<f64> = pts.iter().map(|p| p.0.hypot(p.1)).collect();
    r.sort_by(f64::total_cmp);
    let inner = r
        .iter()
        .copied()
        .find(|&d| r.iter().filter(|&&x| x >= d && x <= d + 9.0).count() >= 25)
        .unwrap_or(f64::INFINITY);
    pts.iter()
        .filter(|p| {
            let r = p.0.hypot(p.1);
            r >= inner && r <= inner + 9.0
        })
        .map(|p| p.1.atan2(p.0).to_degrees())
        .collect()
}

fn covers(angles: &[f64], at: f64) -> bool {
    angles.iter().any(|a| {
        let d = (a - at).rem_euclid(360.0);
        d.min(360.0 - d) < 8.0
    })
}

const PLUS: [u8; 3] = [0, 126, 92];
const MINUS: [u8; 3] = [152, 64, 120];

#[test]
fn animate_control_draws_each_driven_joints_torque_at_the_joint() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    // Hanging straight down at rest, torques held: written by hand, so the
    // arcs' places are known. With the limit 6 N m, 3 N m is a 150° arc.
    let header = "t,q1,q2,q1_dot,q2_dot,tau1_cmd,tau2_cmd,tau1,tau2,lqr,tau1_limit,tau2_limit";
    let cases = [
        ("acrobot", [0.0, 3.0], [0.0, 6.0]),
        ("pendubot", [-3.0, 0.0], [6.0, 0.0]),
        ("both", [-3.0, 3.0], [6.0, 6.0]),
    ];
    for (name, tau, limit) in cases {
        let row = |t: f64| {
            format!(
                "{t},0,0,0,0,{},{},{},{},0,{},{}\n",
                tau[0], tau[1], tau[0], tau[1], limit[0], limit[1]
            )
        };
        let csv = d.join(format!("{name}.csv"));
        std::fs::write(&csv, format!("{header}\n{}{}", row(0.0), row(1.0))).expect("csv");
        let gif = d.join(format!("{name}.gif"));
        dpend()
            .args(["animate", "--control"])
            .arg(&csv)
            .arg("--config")
            .arg(examples().join("acrobot.toml"))
            .args(["--fps", "2", "--duration", "1", "-q", "-o"])
            .arg(&gif)
            .assert()
            .success();
        let (w, _, frames) = gif_frames(&gif);
        assert_eq!(frames.len(), 2, "{name}");
        let f = &frames[0];
        // The pivot is the darkest (the GIF's palette moves black a little;
        // text is lighter, the rods lighter still); the elbow's bob the
        // only blue (blue above green above red).
        let pivot = centroid(w, f, |p| p.iter().all(|&v| v < 31)).expect("pivot");
        let elbow = centroid(w, f, |p| {
            let [r, g, b] = [p[0] as i32, p[1] as i32, p[2] as i32];
            g > r + 60 && b > g + 5
        })
        .expect("elbow");
        assert!(
            elbow.1 > pivot.1 + 20.0,
            "{name}: the elbow hangs below the pivot"
        );
        // Link 2 points down from the elbow: +3 N m turns it anticlockwise,
        // from -90° through 0° (right) to +60°; nothing on the left.
        if tau[1] != 0.0 {
            let a = ring_angles(w, f, elbow, PLUS);
            assert!(a.len() > 30, "{name}: elbow arc {} px", a.len());
            for at in [-75.0, -30.0, 0.0, 30.0] {
                assert!(covers(&a, at), "{name}: elbow arc misses {at}°");
            }
            for at in [180.0, 135.0, -135.0] {
                assert!(!covers(&a, at), "{name}: elbow arc reaches {at}°");
            }
        } else {
            assert!(
                centroid(w, f, |p| near(p, PLUS, 30)).is_none(),
                "{name}: an elbow arc"
            );
        }
        // Link 1 points down from the pivot: -3 N m turns it clockwise,
        // from -90° through 180° (left) to 120°; nothing on the right.
        if tau[0] != 0.0 {
            let a = ring_angles(w, f, pivot, MINUS);
            assert!(a.len() > 30, "{name}: shoulder arc {} px", a.len());
            for at in [-105.0, -150.0, 180.0, 150.0] {
                assert!(covers(&a, at), "{name}: shoulder arc misses {at}°");
            }
            for at in [0.0, 45.0, -45.0] {
                assert!(!covers(&a, at), "{name}: shoulder arc reaches {at}°");
            }
        } else {
            assert!(
                centroid(w, f, |p| near(p, MINUS, 30)).is_none(),
                "{name}: a shoulder arc"
            );
        }
    }
}

#[test]
fn animate_control_of_a_simulated_run_ends_with_it() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let json = simulate(
        d,
        "pendubot.json",
        &[
            "--controller",
            "swingup",
            "--input",
            "shoulder",
            "--t-end",
            "1",
        ],
    );
    let gif = d.join("p.gif");
    dpend()
        .args(["animate", "--control"])
        .arg(&json)
        .arg("--config")
        .arg(examples().join("acrobot.toml"))
        .args(["--fps", "4", "--width", "200", "--height", "200", "-o"])
        .arg(&gif)
        .assert()
        .success()
        .stderr(
            predicate::str::contains("ends with it").and(predicate::str::contains("warning").not()),
        );
    let (_, _, frames) = gif_frames(&gif);
    // 1 s at 4 frames per second: t = 0, 0.25, .., 1.
    assert_eq!(frames.len(), 5);
    // Another model than the run's is named.
    dpend()
        .args(["animate", "--control"])
        .arg(&json)
        .args(["--fps", "4", "--duration", "0.5", "-o"])
        .arg(d.join("q.gif"))
        .assert()
        .success()
        .stderr(predicate::str::contains("energy column differs"));
    dpend()
        .args(["animate", "--control"])
        .arg(&json)
        .args(["--ensemble", "3", "-o"])
        .arg(d.join("r.gif"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--ensemble"));
    assert!(!d.join("r.gif").exists());
}
