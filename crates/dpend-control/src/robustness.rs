//! How robust is a controller? Its success rate over ensembles of runs with
//! the plant's parameters off, with noise, or with delay.
//!
//! Each stress level runs `runs` closed loops in parallel (rayon), each
//! with its own seed (derived from the base seed, the stress and the run
//! index, so a table is reproducible and every run independent). The
//! controller is made fresh for each run by the caller's factory, from the
//! *nominal* model; the stresses act on the plant and the loop only.
//! Success is the benchmark's ([`mod@crate::metrics`]): the final state within
//! (0.35, 0.35, 1, 1) of upright.

use crate::closed_loop::{simulate, LoopOptions, Plant};
use crate::controller::Controller;
use crate::lqr::ControlError;
use crate::metrics::metrics;
use dpend_models::{Link, Pendulum};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// One kind of stress, at one level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stress {
    /// None: the nominal loop (with the options' own noise and delay).
    Nominal,
    /// Each of the plant's masses, centre-of-mass distances and inertias
    /// about the joints scaled by an independent uniform factor in
    /// `[1 − level, 1 + level]` (lengths and rotors kept).
    Model(f64),
    /// Velocity measurement noise, rad/s (standard deviation).
    VelocityNoise(f64),
    /// Torque noise at the joints, N m (standard deviation).
    TorqueNoise(f64),
    /// Input delay, s.
    Delay(f64),
}

impl Stress {
    /// `nominal`, `model`, `velocity-noise`, `torque-noise` or `delay`.
    pub fn kind(&self) -> &'static str {
        match self {
            Stress::Nominal => "nominal",
            Stress::Model(_) => "model",
            Stress::VelocityNoise(_) => "velocity-noise",
            Stress::TorqueNoise(_) => "torque-noise",
            Stress::Delay(_) => "delay",
        }
    }
    /// The level (0 for nominal).
    pub fn level(&self) -> f64 {
        match *self {
            Stress::Nominal => 0.0,
            Stress::Model(v)
            | Stress::VelocityNoise(v)
            | Stress::TorqueNoise(v)
            | Stress::Delay(v) => v,
        }
    }
}

/// The outcome of one stress level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustnessRow {
    /// The stress.
    pub stress: Stress,
    /// Runs made.
    pub runs: usize,
    /// Runs that ended at the goal.
    pub successes: usize,
    /// Mean swing-up time of the successful runs, s.
    pub mean_swingup_time: Option<f64>,
}

impl RobustnessRow {
    /// `successes / runs`.
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.runs.max(1) as f64
    }
}

/// The plant's pendulum with its parameters scaled by random factors in
/// `[1 − level, 1 + level]`; `None` if the draw is not a valid pendulum.
pub fn perturbed(p: &Pendulum, level: f64, rng: &mut ChaCha8Rng) -> Option<Pendulum> {
    let mut f = || 1.0 + level * (2.0 * rng.random::<f64>() - 1.0);
    let [a, b] = *p.links();
    let (ja, jb) = (a.i + a.m * a.c * a.c, b.i + b.m * b.c * b.c);
    let (ma, mb, ca, cb, ia, ib) = (
        a.m * f(),
        b.m * f(),
        a.c * f(),
        b.c * f(),
        ja * f(),
        jb * f(),
    );
    let la = Link {
        m: ma,
        l: a.l,
        c: ca,
        i: ia - ma * ca * ca,
    };
    let lb = Link {
        m: mb,
        l: b.l,
        c: cb,
        i: ib - mb * cb * cb,
    };
    Pendulum::general(la, lb, p.g(), p.rotors()).ok()
}

/// Success rates of the controllers `make()` builds, on `plant` from `x0`,
/// under each of `stresses`, `runs` runs each.
///
/// # Errors
/// [`ControlError::Invalid`] for bad options, `runs` of 0, a stress level
/// out of range, or a model stress so large that no valid plant is drawn.
pub fn robustness(
    plant: &Plant,
    make: &(dyn Fn() -> Box<dyn Controller> + Sync),
    x0: [f64; 4],
    opts: &LoopOptions,
    stresses: &[Stress],
    runs: usize,
    seed: u64,
) -> Result<Vec<RobustnessRow>, ControlError> {
    opts.check()?;
    if runs == 0 || runs > 1_000_000 {
        return Err(ControlError::Invalid {
            field: "runs",
            value: runs.to_string(),
            allowed: "must be in 1..=1000000".into(),
        });
    }
    for s in stresses {
        let v = s.level();
        let ok = match s {
            Stress::Model(v) => v.is_finite() && (0.0..1.0).contains(v),
            _ => v.is_finite() && v >= 0.0,
        };
        if !ok {
            return Err(ControlError::Invalid {
                field: "stress",
                value: format!("{} {v}", s.kind()),
                allowed: "model levels in [0, 1), the others finite and >= 0".into(),
            });
        }
    }
    let mut rows = Vec::with_capacity(stresses.len());
    for (si, stress) in stresses.iter().enumerate() {
        let outcomes: Vec<Result<Option<Option<f64>>, ControlError>> = (0..runs)
            .into_par_iter()
            .map(|run| {
                let run_seed = seed
                    .wrapping_mul(0x9e37_79b9_7f4a_7c15)
                    .wrapping_add((si as u64) << 32)
                    .wrapping_add(run as u64);
                let mut rng = ChaCha8Rng::seed_from_u64(run_seed);
                let mut o = *opts;
                o.seed = run_seed;
                let mut pl = *plant;
                match *stress {
                    Stress::Nominal => {}
                    Stress::Model(level) => {
                        let mut drawn = None;
                        for _ in 0..100 {
                            drawn = perturbed(&plant.pendulum, level, &mut rng);
                            if drawn.is_some() {
                                break;
                            }
                        }
                        pl.pendulum = drawn.ok_or_else(|| ControlError::Invalid {
                            field: "stress",
                            value: format!("model {level}"),
                            allowed: "gives no valid pendulum in 100 draws; lower it".into(),
                        })?;
                    }
                    Stress::VelocityNoise(v) => o.noise.velocity = v,
                    Stress::TorqueNoise(v) => o.noise.torque = v,
                    Stress::Delay(v) => o.delay = v,
                }
                let mut c = make();
                let tr = simulate(&pl, c.as_mut(), x0, &o)?;
                let m = metrics(&pl.pendulum, &tr, [[1.0, 0.0], [0.0, 1.0]]);
                Ok(m.success.then_some(m.swingup_time))
            })
            .collect();
        let mut successes = 0;
        let (mut sum, mut n_t) = (0.0, 0usize);
        for o in outcomes {
            if let Some(t) = o? {
                successes += 1;
                if let Some(t) = t {
                    sum += t;
                    n_t += 1;
                }
            }
        }
        rows.push(RobustnessRow {
            stress: *stress,
            runs,
            successes,
            mean_swingup_time: (n_t > 0).then(|| sum / n_t as f64),
        });
    }
    Ok(rows)
}
