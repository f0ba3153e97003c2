//! Rendering benchmark: a 10 s, 30 fps, 480×480 GIF of the paper's Appendix B
//! pendulum (tilted 1 mrad), timing physics, drawing and encoding apart.
//!
//! ```sh
//! cargo run --release -p dpend-plot --example render_gif [OUT.gif] [ENSEMBLE]
//! cargo run --release -p dpend-plot --example render_gif -- --frame K OUT.png [ENSEMBLE]
//! ```
//!
//! The second form writes frame K alone as a PNG (to look at one frame).

use dpend::analysis::Integrator;
use dpend::models::preset;
use dpend_plot::animate::{self, AnimationOptions, Scene, VideoFormat};
use dpend_plot::{render_rgb_with, Theme};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (frame, rest) = if args.first().map(String::as_str) == Some("--frame") {
        (
            Some(args.get(1).ok_or("--frame K OUT.png")?.parse::<usize>()?),
            &args[2..],
        )
    } else {
        (None, &args[..])
    };
    let out = rest.first().cloned().unwrap_or_else(|| {
        std::env::temp_dir()
            .join("dpend-bench.gif")
            .display()
            .to_string()
    });
    let n: usize = rest.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let pr = preset("paper-appendix-b-tilted").ok_or("preset")?;
    let p = pr.model.build(pr.g)?;
    let y0 = pr.start.canonical(&p)?;
    let opts = AnimationOptions::default();
    let integ = Integrator::default();

    let t = Instant::now();
    let v0 = p.velocity_state(&y0);
    let mut motions = Vec::new();
    for j in 0..n {
        let y = p.canonical_from_velocities([v0[0] + j as f64 * 1e-6, v0[1], v0[2], v0[3]])?;
        motions.push(animate::sample_motion(
            &p,
            y,
            &integ,
            opts.t_end(),
            opts.sample_dt(),
        )?);
    }
    let physics = t.elapsed();
    let l = p.links();
    let scene = Scene {
        l: [l[0].l, l[1].l],
        m: [l[0].m, l[1].m],
        motions,
        caption: "paper-appendix-b-tilted".into(),
        torques: None,
    };
    let theme = Theme::default();
    if let Some(k) = frame {
        let (rgb, ()) = render_rgb_with(opts.size, |area| {
            animate::draw_frame(area, &theme, &scene, &opts, k)
        })?;
        let mut f = std::io::BufWriter::new(std::fs::File::create(&out)?);
        let mut e = png::Encoder::new(&mut f, opts.size.0, opts.size.1);
        e.set_color(png::ColorType::Rgb);
        e.write_header()?.write_image_data(&rgb)?;
        return Ok(());
    }
    let sink = animate::open_sink(
        std::path::Path::new(&out),
        VideoFormat::Gif,
        opts.size,
        opts.fps,
        &animate::scene_colors(&theme, &scene),
    )?;
    let t = Instant::now();
    let timing = animate::render(&scene, &opts, &theme, sink, |_, _| {})?;
    let total = t.elapsed() + physics;
    let size = std::fs::metadata(&out)?.len();
    println!(
        "{} frames {}x{}, {n} pendulum(s): physics {:.4} s, drawing {:.3} s, encoding {:.3} s, total {:.3} s; {} ({:.1} MB)",
        timing.frames,
        opts.size.0,
        opts.size.1,
        physics.as_secs_f64(),
        timing.draw.as_secs_f64(),
        timing.encode.as_secs_f64(),
        total.as_secs_f64(),
        out,
        size as f64 / 1e6
    );
    Ok(())
}
