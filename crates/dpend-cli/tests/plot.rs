//! `dpend plot` and `dpend animate`, end to end.
#![allow(clippy::unwrap_used)]

use assert_cmd::Command;
use predicates::prelude::*;

fn dpend() -> Command {
    Command::cargo_bin("dpend").expect("binary")
}

fn png_size(path: &std::path::Path) -> (u32, u32, usize) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let ink = buf[..info.buffer_size()]
        .chunks_exact(ch)
        .filter(|p| p[..3] != [255, 255, 255])
        .count();
    (info.width, info.height, ink)
}

#[test]
fn every_plot_kind_writes_a_png_of_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let runs: &[(&str, &[&str])] = &[
        ("trace", &["--preset", "paper-appendix-b-tilted", "--inner"]),
        ("timeseries", &["--preset", "paper-rods", "--t-end", "5"]),
        ("phase", &["--preset", "problem-s", "--t-end", "10"]),
        ("poincare", &["--preset", "problem-s", "--t-end", "200"]),
        (
            "poincare",
            &[
                "--preset",
                "problem-s",
                "--energy",
                "-10",
                "--seed-angle",
                "-1:1:3",
                "--seed-omega",
                "-2:2:3",
                "--max-crossings",
                "40",
            ],
        ),
        (
            "lyapunov",
            &["--preset", "problem-s", "--t-end", "15", "--average", "30"],
        ),
        ("spectrum", &["--preset", "small-angle", "--t-end", "60"]),
        ("linerr", &["--deflect", "2,5", "--degrees", "--t-end", "3"]),
        (
            "stiction",
            &["--preset", "paper-stiction-slow", "--t-end", "10"],
        ),
        (
            "stiction",
            &[
                "--preset",
                "problem-s",
                "--t-end",
                "3",
                "--elbow-friction",
                "0.01,0.5,0.8",
            ],
        ),
    ];
    for (i, (kind, extra)) in runs.iter().enumerate() {
        let out = dir.path().join(format!("{i}-{kind}.png"));
        dpend()
            .args(["plot", kind, "--width", "420", "--height", "340", "-o"])
            .arg(&out)
            .args(*extra)
            .assert()
            .success()
            .stderr(predicate::str::contains("wrote"));
        let (w, h, ink) = png_size(&out);
        assert_eq!((w, h), (420, 340), "{kind}");
        assert!(ink > 1000, "{kind}: {ink} drawn pixels");
    }
}

#[test]
fn svg_output_is_an_svg_document() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.svg");
    dpend()
        .args([
            "plot",
            "trace",
            "--preset",
            "paper-rods",
            "--width",
            "500",
            "--height",
            "450",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    let s = std::fs::read_to_string(&out).unwrap();
    assert!(s.starts_with("<svg"), "{}", &s[..60]);
    assert!(s.contains("width=\"500\"") && s.contains("height=\"450\""));
    assert!(s.contains("<text") && s.contains("x (m)"));
    assert!(s.trim_end().ends_with("</svg>"));
}

#[test]
fn animate_writes_a_gif_and_an_ensemble() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [&[][..], &["--ensemble", "5", "--spread", "1e-6"][..]] {
        let out = dir.path().join(format!("a{}.gif", extra.len()));
        dpend()
            .args([
                "animate",
                "--preset",
                "paper-appendix-b-tilted",
                "--duration",
                "1",
                "--fps",
                "10",
                "--width",
                "120",
                "--height",
                "100",
                "--speed",
                "2",
                "--trail",
                "1",
                "-o",
            ])
            .arg(&out)
            .args(extra)
            .assert()
            .success()
            .stderr(predicate::str::contains("10 frames"));
        let mut d = gif::DecodeOptions::new();
        d.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = d.read_info(std::fs::File::open(&out).unwrap()).unwrap();
        assert_eq!((dec.width(), dec.height()), (120, 100));
        // Frames after the first hold what changed, over the picture so far.
        let mut canvas = vec![0u8; 4 * 120 * 100];
        let mut n = 0;
        while let Some(f) = dec.read_next_frame().unwrap() {
            for y in 0..f.height as usize {
                for x in 0..f.width as usize {
                    let p = &f.buffer[4 * (y * f.width as usize + x)..][..4];
                    if p[3] > 0 {
                        let i = 4 * ((f.top as usize + y) * 120 + f.left as usize + x);
                        canvas[i..i + 4].copy_from_slice(p);
                    }
                }
            }
            let ink = canvas
                .chunks_exact(4)
                .filter(|p| p[..3] != [255, 255, 255])
                .count();
            assert!(ink > 100, "frame {n} is blank");
            n += 1;
        }
        assert_eq!(n, 10);
    }
}

fn usage_error(args: &[&str], needle: &str) {
    dpend()
        .args(args)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(needle));
}

#[test]
fn bad_plot_and_animation_input_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("x.png");
    let png = png.to_str().unwrap();
    let gif = dir.path().join("x.gif");
    let gif = gif.to_str().unwrap();
    usage_error(&["plot", "nonsense", "-o", png], "invalid value 'nonsense'");
    usage_error(
        &["plot", "trace", "--preset", "paper-rods", "-o", "x.jpg"],
        "use .png or .svg",
    );
    usage_error(
        &[
            "plot",
            "trace",
            "--preset",
            "paper-rods",
            "-o",
            png,
            "--width",
            "0",
        ],
        "invalid image size 0x",
    );
    usage_error(
        &[
            "plot",
            "trace",
            "--preset",
            "paper-rods",
            "-o",
            png,
            "--height",
            "100000",
        ],
        "between 64 and 8192",
    );
    usage_error(
        &[
            "plot",
            "trace",
            "--preset",
            "paper-rods",
            "-o",
            png,
            "--energy",
            "1",
        ],
        "--energy",
    );
    usage_error(&["plot", "trace", "-o", png], "no initial angles");
    usage_error(
        &["animate", "--preset", "paper-rods", "-o", "x.avi"],
        ".gif, .mp4 or .webm",
    );
    usage_error(
        &[
            "animate",
            "--preset",
            "paper-rods",
            "-o",
            gif,
            "--width",
            "0",
        ],
        "invalid image size",
    );
    usage_error(
        &[
            "animate",
            "--preset",
            "paper-rods",
            "-o",
            gif,
            "--width",
            "5000",
        ],
        "between 64 and 4096",
    );
    usage_error(
        &["animate", "--preset", "paper-rods", "-o", gif, "--fps", "0"],
        "fps",
    );
    usage_error(
        &[
            "animate",
            "--preset",
            "paper-rods",
            "-o",
            gif,
            "--ensemble",
            "0",
        ],
        "ensemble",
    );
    usage_error(
        &[
            "animate",
            "--preset",
            "paper-rods",
            "-o",
            gif,
            "--spread",
            "-1",
        ],
        "spread",
    );
    assert!(!std::path::Path::new(png).exists() && !std::path::Path::new(gif).exists());
}

#[test]
fn mp4_without_ffmpeg_names_it() {
    let empty = tempfile::tempdir().unwrap();
    let out = empty.path().join("x.mp4");
    dpend()
        .env("PATH", empty.path())
        .args([
            "animate",
            "--preset",
            "paper-rods",
            "--duration",
            "0.2",
            "-o",
        ])
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("needs `ffmpeg` on PATH"));
    assert!(!out.exists());
}

#[test]
fn stiction_plot_needs_friction_and_reports_locking() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.png");
    dpend()
        .args([
            "plot",
            "stiction",
            "--preset",
            "paper-stiction-slow",
            "--t-end",
            "20",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains("stuck"));
    // The slow drive locks the joints for long stretches: the shading is there.
    let (w, h, ink) = png_size(&out);
    assert_eq!((w, h), (900, 650));
    assert!(ink > 10_000, "{ink}");
    usage_error(
        &["plot", "stiction", "--preset", "problem-s", "-o", "x.png"],
        "needs friction",
    );
    usage_error(
        &[
            "plot",
            "trace",
            "--preset",
            "problem-s",
            "--elbow-friction",
            "0.1,0.2,0.3",
            "-o",
            "x.png",
        ],
        "stiction",
    );
}

/// With ffmpeg on PATH (`.ci/run` installs it), MP4 and WebM come out with
/// the requested size and frame count (checked with ffprobe).
#[test]
fn mp4_and_webm_with_ffmpeg() {
    let have = |p: &str| {
        std::process::Command::new(p)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    assert!(
        have("ffmpeg") && have("ffprobe"),
        "this test checks MP4/WebM output with ffmpeg and ffprobe: install them \
         (`apt-get install ffmpeg`; .ci/run does)"
    );
    let dir = tempfile::tempdir().unwrap();
    for (ext, codec) in [("mp4", "h264"), ("webm", "vp9")] {
        let out = dir.path().join(format!("a.{ext}"));
        dpend()
            .args([
                "animate",
                "--preset",
                "paper-rods",
                "--duration",
                "1",
                "--fps",
                "20",
            ])
            .args(["--width", "320", "--height", "240", "-o"])
            .arg(&out)
            .assert()
            .success();
        let probe = std::process::Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-count_frames",
                "-show_entries",
                "stream=codec_name,width,height,nb_read_frames",
                "-of",
                "csv=p=0",
            ])
            .arg(&out)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&probe.stdout).trim().to_string();
        assert_eq!(text, format!("{codec},320,240,20"), "{ext}");
    }
}

/// `dpend map … --png`: an energy-error map (errors over many decades) gets
/// a logarithmic colour bar with ticks 10ᵏ; a flip map names its top colour
/// (the cells that never flipped hold T) and keeps a linear bar.
#[test]
fn map_pictures_log_scale_and_flip_label() {
    let dir = tempfile::tempdir().unwrap();
    let svg = |kind: &str, extra: &[&str]| {
        let npy = dir.path().join(format!("{kind}.npy"));
        let pic = dir.path().join(format!("{kind}.svg"));
        dpend()
            .args([
                "map",
                kind,
                "--x",
                "theta1=-3:3:12",
                "--y",
                "theta2=-3:3:10",
            ])
            .args(extra)
            .args(["--quiet", "--output"])
            .arg(&npy)
            .arg("--png")
            .arg(&pic)
            .assert()
            .success();
        std::fs::read_to_string(&pic).unwrap()
    };
    let e = svg("energy-error", &["--t-end", "20"]);
    assert!(e.contains("relative energy error"));
    let powers = e.matches("10⁻").count();
    assert!(powers >= 3, "{powers} colour-bar ticks 10⁻ᵏ");
    let e_notation = e
        .as_bytes()
        .windows(3)
        .any(|w| w[0].is_ascii_digit() && w[1] == b'e' && w[2] == b'-');
    assert!(!e_notation, "no 1e-10 style labels");
    assert!(!e.contains("no flip"));
    let f = svg("flip", &["--t-end", "5"]);
    assert!(
        f.contains("no flip within T = 5 s"),
        "the top colour is named"
    );
    assert!(f.contains("θ1 (rad)") && f.contains("θ2 (rad)"));
    assert!(!f.contains("10⁻"), "a flip map stays linear");
}
