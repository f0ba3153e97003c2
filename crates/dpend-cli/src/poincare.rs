//! `dpend poincare`.

use crate::args::{
    DirectionArg, Format, ScenarioArgs, SolverArgs, MAP_MAX_CROSSINGS, MAP_SEED_ANGLE,
    MAP_SEED_OMEGA, MAP_T_END,
};
use crate::error::note;
use crate::error::UsageError;
use crate::output::with_exporter;
use crate::scenario::{layered, start_warnings};
use clap::Args;
use dpend::analysis::poincare::{
    fixed_energy_map, seed_grid, stream_orbit, Coord, Crossing, PoincareSection, SectionRun,
};
use dpend::models::Pendulum;
use dpend::ode::Direction;
use serde_json::json;
use std::path::PathBuf;

/// `dpend poincare`.
#[derive(Debug, Args)]
pub struct PoincareArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub solver: SolverArgs,
    /// The section, COORD=VALUE with COORD one of theta1, theta2, omega1, omega2, p1, p2 (angles in rad, or degrees with --degrees) [default: theta2=0].
    #[arg(long, value_name = "COORD=VALUE")]
    pub section: Option<String>,
    /// Which crossings count.
    #[arg(long, value_enum, default_value_t = DirectionArg::Rising)]
    pub direction: DirectionArg,
    /// For an angle section, count only crossings of the value itself, not of value + 2πk.
    #[arg(long)]
    pub no_modulo: bool,
    /// The two coordinates each crossing is projected on [default: theta1,omega1].
    #[arg(long, value_name = "A,B")]
    pub project: Option<String>,
    /// Do not wrap projected angles into (−π, π].
    #[arg(long)]
    pub no_wrap: bool,
    /// Stop each orbit after this many crossings, >= 1 [default: none for one orbit, 500 for a map].
    #[arg(long)]
    pub max_crossings: Option<usize>,
    /// Fixed-energy map: the energy of every orbit, J.
    #[arg(long)]
    pub energy: Option<f64>,
    /// Map seeds: the other angle over FROM:TO:N, rad (degrees with --degrees) [default: -3:3:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_angle: Option<String>,
    /// Map seeds: its angular velocity over FROM:TO:N, rad/s (deg/s with --degrees) [default: -6:6:11].
    #[arg(long, value_name = "FROM:TO:N", allow_hyphen_values = true)]
    pub seed_omega: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write the data here instead of stdout (written whole or not at all).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// No summary or warnings on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// The columns of every crossing row.
pub const COLUMNS: [&str; 11] = [
    "orbit", "t", "theta1", "theta2", "omega1", "omega2", "p1", "p2", "energy", "x", "y",
];

fn usage<T>(msg: impl Into<String>) -> Result<T, UsageError> {
    Err(UsageError(msg.into()))
}

fn coord(name: &str, what: &str) -> Result<Coord, UsageError> {
    Coord::parse(name.trim()).ok_or_else(|| {
        UsageError(format!(
            "unknown coordinate `{name}` in {what}; use one of theta1, theta2, omega1, omega2, p1, p2"
        ))
    })
}

/// Parse `FROM:TO:N`.
pub(crate) fn range(field: &str, text: &str, scale: f64) -> Result<([f64; 2], usize), UsageError> {
    let parts: Vec<&str> = text.split(':').collect();
    let bad = || {
        UsageError(format!(
            "`{field}` = {text}: expected FROM:TO:N (two numbers and a count >= 1)"
        ))
    };
    if parts.len() != 3 {
        return Err(bad());
    }
    let a: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let b: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(a.is_finite() && b.is_finite()) || n == 0 {
        return Err(bad());
    }
    if n > 4096 {
        return usage(format!(
            "`{field}` = {text}: at most 4096 seeds along each axis"
        ));
    }
    Ok(([a * scale, b * scale], n))
}

fn section_of(args: &PoincareArgs) -> Result<PoincareSection, UsageError> {
    let mut sec = PoincareSection::default();
    let deg = if args.scenario.state.degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    if let Some(spec) = &args.section {
        let Some((name, value)) = spec.split_once('=') else {
            return usage(format!(
                "`section` = {spec}: expected COORD=VALUE, e.g. theta2=0"
            ));
        };
        sec.coord = coord(name, "--section")?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| UsageError(format!("`section` = {spec}: the value must be a number")))?;
        if !v.is_finite() {
            return usage(format!("`section` = {spec}: the value must be finite"));
        }
        // Degrees apply to angles and angular velocities.
        sec.value = if matches!(sec.coord, Coord::P1 | Coord::P2) {
            v
        } else {
            v * deg
        };
    }
    sec.direction = match args.direction {
        DirectionArg::Rising => Direction::Rising,
        DirectionArg::Falling => Direction::Falling,
        DirectionArg::Both => Direction::Both,
    };
    sec.modulo_2pi = !args.no_modulo;
    sec.wrap_projection = !args.no_wrap;
    if let Some(spec) = &args.project {
        let parts: Vec<&str> = spec.split(',').collect();
        if parts.len() != 2 {
            return usage(format!(
                "`project` = {spec}: expected two coordinates A,B, e.g. theta1,omega1"
            ));
        }
        sec.projection = [coord(parts[0], "--project")?, coord(parts[1], "--project")?];
    } else if sec.coord == Coord::Theta1 {
        sec.projection = [Coord::Theta2, Coord::Omega2];
    }
    Ok(sec)
}

fn row(p: &Pendulum, c: &Crossing) -> [f64; 11] {
    let [w1, w2] = p.velocities(&c.state);
    let y = &c.state;
    [
        c.orbit as f64,
        c.t,
        y[0],
        y[1],
        w1,
        w2,
        y[2],
        y[3],
        p.energy(y).total,
        c.point[0],
        c.point[1],
    ]
}

/// `dpend poincare`.
pub fn poincare(args: &PoincareArgs) -> anyhow::Result<()> {
    let l = layered(&args.scenario.sources(&args.solver))?;
    l.require_free("poincare")?;
    if args.solver.dt.is_some() || args.solver.step.is_some() {
        return Err(UsageError(
            "`dt` and `step` do not apply to poincare (crossings are events)".into(),
        )
        .into());
    }
    let p = l.pendulum()?;
    if !args.quiet {
        for w in l.model_warnings(&p, Some("poincare")) {
            note!("warning: {w}");
        }
    }
    let sec = section_of(args)?;
    let solver = l.integrator(1e-11)?;
    if args.max_crossings == Some(0) {
        return Err(
            UsageError("invalid value for `max_crossings`: 0 (must be >= 1)".into()).into(),
        );
    }
    let map = args.energy.is_some();
    if !map && (args.seed_angle.is_some() || args.seed_omega.is_some()) {
        return Err(UsageError(
            "--seed-angle and --seed-omega need --energy (a fixed-energy map)".into(),
        )
        .into());
    }
    let run = SectionRun {
        t_end: l.t_end(false, if map { MAP_T_END } else { 1000.0 })?,
        max_crossings: if map {
            Some(args.max_crossings.unwrap_or(MAP_MAX_CROSSINGS))
        } else {
            args.max_crossings
        },
        solver,
    };
    let mut model = json!({"kind": p.kind().name(), "g": p.g(), "coefficients": p.coefficients()});
    crate::scenario::add_rig_json(&mut model, &p, l.rig());
    let mut meta = json!({
        "dpend": env!("CARGO_PKG_VERSION"),
        "preset": l.preset_name(),
        "model": model,
        "section": {
            "coord": sec.coord.name(), "value": sec.value, "modulo_2pi": sec.modulo_2pi,
            "direction": format!("{:?}", sec.direction).to_lowercase(),
        },
        "projection": {"x": sec.projection[0].name(), "y": sec.projection[1].name(), "wrapped": sec.wrap_projection},
        "solver": {"method": run.solver.method.name(), "rtol": run.solver.rtol, "atol": run.solver.atol},
        "t_end": run.t_end, "max_crossings": run.max_crossings,
    });
    if let Some(e) = args.energy {
        if !e.is_finite() {
            return Err(
                UsageError(format!("invalid value for `energy`: {e} (must be finite)")).into(),
            );
        }
        let deg = if args.scenario.state.degrees {
            std::f64::consts::PI / 180.0
        } else {
            1.0
        };
        let (ra, na) = range(
            "seed-angle",
            args.seed_angle.as_deref().unwrap_or(MAP_SEED_ANGLE),
            deg,
        )?;
        let (rw, nw) = range(
            "seed-omega",
            args.seed_omega.as_deref().unwrap_or(MAP_SEED_OMEGA),
            deg,
        )?;
        let seeds = seed_grid(ra, na, rw, nw)?;
        meta["energy"] = json!(e);
        meta["seeds"] = json!({"angle": [ra[0], ra[1], na], "omega": [rw[0], rw[1], nw]});
        let result = fixed_energy_map(&p, &sec, e, &seeds, &run).map_err(|e| match e {
            dpend::analysis::AnalysisError::InvalidOption { .. } => {
                anyhow::Error::from(UsageError(e.to_string()))
            }
            other => anyhow::Error::from(other),
        })?;
        with_exporter(args.format, args.output.as_deref(), |exp| {
            exp.begin(&meta, &COLUMNS)?;
            for c in &result.crossings {
                exp.row(&row(&p, c))?;
            }
            exp.end(&json!({"orbits": result.seeds.len(), "seeds": seeds.len(), "crossings": result.crossings.len()}))?;
            Ok(())
        })?;
        if !args.quiet {
            note!(
                "fixed-energy map at E = {}: {} of {} seeds inside the allowed region, {} crossings ({})",
                crate::error::Num(e),
                result.seeds.len(),
                seeds.len(),
                result.crossings.len(),
                run.solver.method.name()
            );
        }
        return Ok(());
    }
    let y0 = l.initial_state(&p)?;
    if !args.quiet {
        for w in start_warnings(&p, &y0, l.preset_name()) {
            note!("warning: {w}");
        }
    }
    let n = with_exporter(args.format, args.output.as_deref(), |exp| {
        exp.begin(&meta, &COLUMNS)?;
        let mut io_err = None;
        let n = stream_orbit(&p, y0, &sec, &run, 0, |c| {
            if io_err.is_none() {
                if let Err(e) = exp.row(&row(&p, &c)) {
                    io_err = Some(e);
                }
            }
        })
        .map_err(|e| match e {
            dpend::analysis::AnalysisError::InvalidOption { .. } => {
                anyhow::Error::from(UsageError(e.to_string()))
            }
            other => anyhow::Error::from(other),
        })?;
        if let Some(e) = io_err {
            return Err(e.into());
        }
        exp.end(&json!({"orbits": 1, "crossings": n}))?;
        Ok(n)
    })?;
    if !args.quiet {
        note!(
            "{n} crossings of {} = {} up to t = {} ({})",
            sec.coord.name(),
            sec.value,
            run.t_end,
            run.solver.method.name()
        );
    }
    Ok(())
}
