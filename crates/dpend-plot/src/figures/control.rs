//! A closed-loop run: angles, velocities and torques against time, with the
//! torque limits and the stretch where the LQR is in charge.

use super::legend::{self, Entry, Key};
use super::{bounds, lin, mesh, titled, X_TICKS, Y_TICKS};
use crate::error::{DrawResult, PlotError};
use crate::render::Figure;
use crate::theme::Theme;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::f64::consts::PI;

/// Three panels against time: the joint angles, `q1` in [0, 2π) and `q2`
/// in [−π, π) so that upright (`q1 = π`, `q2 = 0`, thin dashed lines) is in
/// the middle and the lines break only where a link passes hanging; the
/// joint velocities; and
/// the torques of the actuated joints — applied (solid) and commanded
/// (dashed, where it differs) — between dashed lines at the torque limits.
/// Where the LQR takes over from another mode (a swing-up), its stretch is
/// shaded in every panel, and the handover for good
/// ([`ControlPlot::handover`]) is a vertical line named in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlPlot {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `q1`, `q2` (rad; `q2` relative to link 1).
    pub q: [Vec<f64>; 2],
    /// `q̇1`, `q̇2` (rad/s).
    pub qd: [Vec<f64>; 2],
    /// The controller's commands, N m.
    pub commanded: [Vec<f64>; 2],
    /// The torques acting on the joints, N m.
    pub applied: [Vec<f64>; 2],
    /// Which joints are driven.
    pub actuated: [bool; 2],
    /// Torque limits, N m (infinite: none drawn).
    pub limit: [f64; 2],
    /// Whether the LQR is in charge at each sample.
    pub lqr: Vec<bool>,
    /// The title.
    pub title: String,
}

impl ControlPlot {
    /// When the LQR takes over for good: the first sample of the stretch in
    /// LQR that lasts to the end, where an earlier sample is in another mode
    /// (a swing-up's handover); `None` for a run that is LQR throughout or
    /// does not end in LQR.
    pub fn handover(t: &[f64], lqr: &[bool]) -> Option<f64> {
        lqr.iter()
            .rposition(|b| !*b)
            .and_then(|k| t.get(k + 1))
            .copied()
    }
}

const LEFT: u32 = 80;
const RIGHT: u32 = 24;

/// The stretches `[t_a, t_b]` where `on` holds.
fn stretches(t: &[f64], on: &[bool]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (k, &b) in on.iter().enumerate() {
        match (b, start) {
            (true, None) => start = Some(t[k]),
            (false, Some(a)) => {
                out.push((a, t[k]));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(a), Some(&b)) = (start, t.last()) {
        out.push((a, b));
    }
    out
}

impl Figure for ControlPlot {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        theme: &Theme,
    ) -> Result<(), PlotError> {
        let n = self.t.len();
        let same = |v: &Vec<f64>| v.len() == n;
        if n < 2
            || !self
                .q
                .iter()
                .chain(&self.qd)
                .chain(&self.commanded)
                .chain(&self.applied)
                .all(same)
            || self.lqr.len() != n
        {
            return Err(PlotError::NoData(
                "a closed-loop run needs at least two samples, and as many values of every signal \
                 as times"
                    .into(),
            ));
        }
        let rest = titled(area, theme, &self.title)?;
        let (w, _) = rest.dim_in_pixel();
        let panels = rest.split_evenly((3, 1));
        let strip_w = w.saturating_sub(LEFT + RIGHT + 20) as i32;
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let fx = lin(t0..t1, X_TICKS);
        let lw = theme.line_width.max(1);
        let shade = theme.color(4).mix(0.12);
        // Shade the LQR's stretches only where it takes over from another
        // mode (a swing-up): a run that is LQR throughout has nothing to mark.
        let switches = self.lqr.iter().any(|b| *b) && self.lqr.iter().any(|b| !*b);
        let lqr_spans = if switches {
            stretches(&self.t, &self.lqr)
        } else {
            Vec::new()
        };
        let lqr_entry =
            (!lqr_spans.is_empty()).then(|| Entry::new("LQR in charge", Key::Patch(shade)));
        let handover = Self::handover(&self.t, &self.lqr).filter(|_| switches);
        let switch_color = theme.color(4);
        let handover_entry = handover.map(|t| {
            Entry::new(
                format!("LQR from {} s", crate::ticks::fixed(t, 3)),
                Key::Line(switch_color, 2),
            )
        });

        struct Series<'a> {
            label: String,
            values: &'a [f64],
            color: RGBColor,
            dashed: bool,
        }
        let wrapped: [Vec<f64>; 2] = [
            self.q[0].iter().map(|v| v.rem_euclid(2.0 * PI)).collect(),
            self.q[1]
                .iter()
                .map(|v| (v + PI).rem_euclid(2.0 * PI) - PI)
                .collect(),
        ];
        /// A panel: its axis label, its series and its guide lines.
        type Panel<'a> = (String, Vec<Series<'a>>, Vec<(f64, String)>);
        let mut specs: Vec<Panel> = Vec::new();
        specs.push((
            "angle (rad)".into(),
            (0..2)
                .map(|j| Series {
                    label: [
                        "q1 (mod 2π)".to_string(),
                        "q2 (mod 2π, from −π)".to_string(),
                    ][j]
                        .clone(),
                    values: &wrapped[j],
                    color: theme.color(j),
                    dashed: false,
                })
                .collect(),
            vec![(PI, "q1 = π".into()), (0.0, "q2 = 0".into())],
        ));
        specs.push((
            "velocity (rad/s)".into(),
            (0..2)
                .map(|j| Series {
                    label: format!("q{}_dot", j + 1),
                    values: &self.qd[j],
                    color: theme.color(j),
                    dashed: false,
                })
                .collect(),
            vec![],
        ));
        let mut torque = Vec::new();
        let mut limits = Vec::new();
        for j in 0..2 {
            if !self.actuated[j] {
                continue;
            }
            torque.push(Series {
                label: format!("τ{} applied", j + 1),
                values: &self.applied[j],
                color: theme.color(2 + j),
                dashed: false,
            });
            let differs = self.commanded[j]
                .iter()
                .zip(&self.applied[j])
                .any(|(c, a)| (c - a).abs() > 1e-9 * c.abs().max(1.0));
            if differs {
                torque.push(Series {
                    label: format!("τ{} commanded", j + 1),
                    values: &self.commanded[j],
                    color: theme.color(2 + j),
                    dashed: true,
                });
            }
            if self.limit[j].is_finite() {
                limits.push((self.limit[j], format!("±{} N m", self.limit[j])));
            }
        }
        specs.push(("torque (N m)".into(), torque, limits));

        for (panel, (ylabel, series, guides)) in panels.iter().zip(&specs) {
            // Commands beyond the limit would squash the applied torque:
            // the axis covers the applied torques and the limits, and the
            // commands are clipped to it.
            let is_torque = ylabel.starts_with("torque");
            let values = series
                .iter()
                .filter(|s| !(is_torque && s.dashed))
                .flat_map(|s| s.values.iter().copied());
            let mut extra: Vec<f64> = guides.iter().map(|g| g.0).collect();
            if is_torque {
                extra.extend(guides.iter().map(|g| -g.0));
            } else {
                // Only a goal line inside the data's range widens nothing.
                extra.clear();
            }
            let (lo, hi) = bounds(values.chain(extra), 0.08)
                .ok_or_else(|| PlotError::NoData(format!("no finite values of {ylabel}")))?;
            let mut entries: Vec<Entry> = series
                .iter()
                .map(|s| {
                    Entry::new(
                        s.label.clone(),
                        if s.dashed {
                            Key::Dashed(s.color, 3)
                        } else {
                            Key::Line(s.color, 3)
                        },
                    )
                })
                .collect();
            if !is_torque && !guides.is_empty() {
                entries.push(Entry::new(
                    "upright (q1 = π, q2 = 0)",
                    Key::Dashed(theme.foreground, 2),
                ));
            }
            if is_torque && !guides.is_empty() {
                entries.push(Entry::new(
                    format!(
                        "limit {}",
                        guides
                            .iter()
                            .map(|g| g.1.clone())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    Key::Dashed(theme.foreground, 2),
                ));
            }
            if let Some(e) = &lqr_entry {
                entries.push(e.clone());
            }
            if let Some(e) = &handover_entry {
                entries.push(e.clone());
            }
            let strip = legend::strip_height(panel, theme, &entries, strip_w)?;
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .margin_top(8 + strip)
                .margin_right(RIGHT)
                .x_label_area_size(40)
                .y_label_area_size(LEFT)
                .build_cartesian_2d(t0..t1, lo..hi)
                .draw_err()?;
            let fy = lin(lo..hi, Y_TICKS);
            mesh!(chart, theme, "time (s)", ylabel.as_str(), &fx, &fy)
                .draw()
                .draw_err()?;
            for &(a, b) in &lqr_spans {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a, lo), (b, hi)],
                        shade.filled(),
                    )))
                    .draw_err()?;
            }
            if let Some(ts) = handover {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(ts, lo), (ts, hi)],
                        switch_color.stroke_width(2),
                    )))
                    .draw_err()?;
            }
            for (v, _) in guides {
                let vs: Vec<f64> = if is_torque { vec![*v, -*v] } else { vec![*v] };
                for v in vs {
                    if v >= lo && v <= hi {
                        chart
                            .draw_series(DashedLineSeries::new(
                                [(t0, v), (t1, v)],
                                6,
                                4,
                                theme.foreground.mix(0.6).stroke_width(1),
                            ))
                            .draw_err()?;
                    }
                }
            }
            let is_angle = ylabel.starts_with("angle");
            for s in series {
                // Runs between the jumps of a wrapped angle, drawn apart.
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for (t, v) in self.t.iter().copied().zip(s.values.iter().copied()) {
                    if !v.is_finite() {
                        continue;
                    }
                    let v = v.clamp(lo, hi);
                    if let Some(&(_, prev)) = runs.last().and_then(|r| r.last()) {
                        if is_angle && (v - prev).abs() > PI {
                            runs.push(Vec::new());
                        }
                    }
                    if let Some(r) = runs.last_mut() {
                        r.push((t, v));
                    }
                }
                for pts in runs {
                    if s.dashed {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 7, 5, s.color.stroke_width(lw)))
                            .draw_err()?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(pts, s.color.stroke_width(lw)))
                            .draw_err()?;
                    }
                }
            }
            legend::above(
                panel,
                theme,
                &entries,
                chart.plotting_area().get_pixel_range(),
            )?;
        }
        Ok(())
    }

    fn default_size(&self) -> (u32, u32) {
        (1000, 1000)
    }
}
