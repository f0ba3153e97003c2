//! Angle offsets: logs whose angles are read from a zero that is not the
//! hanging equilibrium.
//!
//! A rig's encoders read its joints from some zero: where they were at
//! power-up, or where a calibration put it. When that zero is not the
//! gravity-referenced one (link 1 hanging straight down, link 2 in line with
//! it), every angle of the log is off by a constant, `q_log = q + offset`,
//! and a model that takes the log's angles as the true ones sees gravity
//! pull toward the wrong place: its replay oscillates about a different
//! mean from the rig's (a *bias*, [`crate::WindowError::mean`]), and its
//! least squares must explain a torque that is really gravity's.
//!
//! This module estimates the two offsets of a log in two independent ways:
//!
//! - [`fit_with_offsets`], by equation error: the least squares of
//!   [`crate::identify::fit`] on the log's angles less the offsets, with the
//!   offsets chosen to minimise its residual (variable projection: the base
//!   parameters are solved exactly for every pair of offsets, the offsets by
//!   Levenberg–Marquardt on the projected residual);
//! - [`replay_offsets`], by output error: the replay of
//!   [`crate::replay()`] from the log's first row less the offsets, compared
//!   with the log's angles less the offsets, with the offsets chosen to
//!   minimise the whole record's squared angle error.
//!
//! On the DFKI recordings the two agree (docs/identification.md, "Angle
//! offsets").

use crate::identify::{fit, prepare, Fit, Known, Prepared, Preprocess};
use crate::log::{Layout, Log};
use crate::replay::{replay, Replay, ReplayOptions};
use crate::RigError;
use dpend_models::RigParams;
use nalgebra::{DMatrix, DVector};

/// The largest offset the estimates accept, rad (a quarter turn): beyond
/// it a log is not a rig read from a shifted zero but something else.
pub const MAX_OFFSET: f64 = std::f64::consts::FRAC_PI_2;

/// The log's angle columns less `offset` (`[q1, q2]`, rad): `pos_meas*`
/// and `pos_filt*` of the platform layout, `pos*` of the plain one. The
/// velocities, torques and stamps are unchanged. `q_log = q + offset`, so
/// the result reads the angles from the hanging equilibrium.
pub fn shift_angles(log: &Log, offset: [f64; 2]) -> Log {
    let mut out = log.clone();
    let prefixes: &[&str] = match log.layout {
        Layout::Platform => &["pos_meas", "pos_filt"],
        Layout::Plain => &["pos"],
    };
    for (name, col) in out.names.iter().zip(out.columns.iter_mut()) {
        for p in prefixes {
            for (j, d) in offset.iter().enumerate() {
                if *name == format!("{p}{}", j + 1) {
                    for v in col.iter_mut() {
                        *v -= d;
                    }
                }
            }
        }
    }
    out
}

/// Options of the offset estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetOptions {
    /// Most Levenberg–Marquardt iterations (30).
    pub max_iterations: usize,
    /// Stop when a step moves no offset by more than this, rad (1e-7).
    pub tolerance: f64,
    /// The central-difference step of the Jacobian, rad (1e-5).
    pub step: f64,
}

impl Default for OffsetOptions {
    fn default() -> Self {
        Self {
            max_iterations: 30,
            tolerance: 1e-7,
            step: 1e-5,
        }
    }
}

/// A Levenberg–Marquardt result: the minimiser, its residual, `(JᵀJ)⁻¹`
/// with the Jacobian at the minimiser (`None` if singular) and the
/// iterations used.
type Minimum = (Vec<f64>, Vec<f64>, Option<DMatrix<f64>>, usize);

/// Levenberg–Marquardt on `r(x)` with a central-difference Jacobian.
fn levenberg_marquardt<F>(r: F, x0: &[f64], opts: &OffsetOptions) -> Result<Minimum, RigError>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, RigError>,
{
    let n = x0.len();
    let mut x = x0.to_vec();
    let mut res = r(&x)?;
    let mut cost: f64 = res.iter().map(|e| e * e).sum();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let jacobian = |x: &[f64]| -> Result<DMatrix<f64>, RigError> {
        let mut cols = Vec::with_capacity(n);
        for i in 0..n {
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[i] += opts.step;
            down[i] -= opts.step;
            let (a, b) = (r(&up)?, r(&down)?);
            cols.push(DVector::from_iterator(
                a.len(),
                a.iter().zip(&b).map(|(p, m)| (p - m) / (2.0 * opts.step)),
            ));
        }
        Ok(DMatrix::from_columns(&cols))
    };
    let mut jac = jacobian(&x)?;
    while iterations < opts.max_iterations {
        iterations += 1;
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * DVector::from_column_slice(&res);
        let mut moved = false;
        let mut small = false;
        while lambda < 1e12 {
            let mut lhs = jtj.clone();
            for i in 0..n {
                lhs[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
            }
            let Some(dx) = lhs.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = x.iter().zip(dx.iter()).map(|(a, d)| a + d).collect();
            if !trial.iter().all(|v| v.abs() <= MAX_OFFSET) {
                lambda *= 10.0;
                continue;
            }
            let rt = r(&trial)?;
            let ct: f64 = rt.iter().map(|e| e * e).sum();
            if ct <= cost {
                small = dx.amax() <= opts.tolerance;
                x = trial;
                res = rt;
                cost = ct;
                lambda = (lambda / 10.0).max(1e-12);
                moved = true;
                jac = jacobian(&x)?;
                break;
            }
            lambda *= 10.0;
        }
        if !moved || small {
            break;
        }
    }
    let jtj = jac.transpose() * &jac;
    let cov = jtj.try_inverse();
    Ok((x, res, cov, iterations))
}

/// The standard errors of the first `n` unknowns: `sqrt(σ̂² cov_ii)` with
/// `σ̂² = ‖res‖² / (len − p)` for `p` unknowns in all (`None` where `cov`
/// is missing or the value is not finite).
fn std_errors(res: &[f64], p: usize, cov: Option<&DMatrix<f64>>, n: usize) -> Vec<Option<f64>> {
    let dof = res.len().saturating_sub(p).max(1);
    let s2 = res.iter().map(|e| e * e).sum::<f64>() / dof as f64;
    (0..n)
        .map(|i| {
            cov.map(|c| (s2 * c[(i, i)]).sqrt())
                .filter(|v| v.is_finite())
        })
        .collect()
}

/// The equation-error fit with each log's angle offsets estimated.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFit {
    /// Each log's `[q1, q2]` offset, rad (`q_log = q + offset`).
    pub offsets: Vec<[f64; 2]>,
    /// Their standard errors, rad, from the projected residual's Jacobian
    /// with `σ̂² = RSS / (n − p)` (independent residuals, as
    /// [`Fit::std_error`]; they allow for the base parameters' adjustment
    /// but not for the filter's correlation of the residuals).
    pub std_error: Vec<[Option<f64>; 2]>,
    /// The least squares at those offsets (its standard errors hold the
    /// offsets fixed).
    pub fit: Fit,
    /// The logs less their offsets, prepared as the fit used them.
    pub data: Vec<Prepared>,
    /// The logs less their offsets.
    pub logs: Vec<Log>,
    /// The residual standard deviation with no offsets, N m.
    pub sigma_without: f64,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
}

/// The residuals `Y θ − τ` of every equation of `data`, N m.
fn residuals(data: &[Prepared], theta: &[f64; 9]) -> Vec<f64> {
    data.iter()
        .flat_map(|d| {
            (0..d.y.len()).flat_map(move |k| (0..2).map(move |e| d.residual(k, e, theta)))
        })
        .collect()
}

/// [`fit`] on `logs`, with two angle offsets per log estimated beside the
/// base parameters (variable projection; see the module's documentation),
/// starting from no offsets.
///
/// # Errors
/// What [`prepare`] and [`fit`] refuse, at the start or at any offsets
/// tried; [`RigError::Fit`] for no logs or options out of range.
pub fn fit_with_offsets(
    logs: &[Log],
    known: &Known,
    pre: &Preprocess,
    fix: &[(usize, f64)],
    opts: &OffsetOptions,
) -> Result<OffsetFit, RigError> {
    check_options(opts)?;
    if logs.is_empty() {
        return Err(RigError::Fit {
            message: "angle offsets: no log to fit".into(),
        });
    }
    let shifted = |x: &[f64]| -> Vec<Log> {
        logs.iter()
            .enumerate()
            .map(|(i, l)| shift_angles(l, [x[2 * i], x[2 * i + 1]]))
            .collect()
    };
    let solve = |x: &[f64]| -> Result<(Vec<Log>, Vec<Prepared>, Fit), RigError> {
        let logs = shifted(x);
        let data = logs
            .iter()
            .map(|l| prepare(l, known, pre))
            .collect::<Result<Vec<_>, _>>()?;
        let f = fit(&data, fix)?;
        Ok((logs, data, f))
    };
    let x0 = vec![0.0; 2 * logs.len()];
    let sigma_without = solve(&x0)?.2.sigma;
    let (x, res, cov, iterations) = levenberg_marquardt(
        |x| {
            let (_, data, f) = solve(x)?;
            Ok(residuals(&data, &f.theta))
        },
        &x0,
        opts,
    )?;
    let (shifted_logs, data, f) = solve(&x)?;
    let se = std_errors(&res, f.estimated.len() + x.len(), cov.as_ref(), x.len());
    Ok(OffsetFit {
        offsets: (0..logs.len()).map(|i| [x[2 * i], x[2 * i + 1]]).collect(),
        std_error: (0..logs.len())
            .map(|i| [se[2 * i], se[2 * i + 1]])
            .collect(),
        fit: f,
        data,
        logs: shifted_logs,
        sigma_without,
        iterations,
    })
}

/// A replay with the log's angle offsets estimated.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayOffsets {
    /// The `[q1, q2]` offsets, rad (`q_log = q + offset`).
    pub offset: [f64; 2],
    /// Their standard errors, rad (independent residuals: the replay's
    /// errors are strongly correlated in time, so these are optimistic).
    pub std_error: [Option<f64>; 2],
    /// The replay of the log less the offsets (its angles, measured and
    /// simulated, read from the hanging equilibrium).
    pub replay: Replay,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
}

/// The angle offsets that minimise the whole record's squared replay error
/// (both joints), from no offsets; see the module's documentation.
///
/// # Errors
/// What [`replay`] refuses at the start or at any offsets tried;
/// [`RigError::Fit`] for options out of range.
pub fn replay_offsets(
    params: &RigParams,
    log: &Log,
    replay_opts: &ReplayOptions,
    opts: &OffsetOptions,
) -> Result<ReplayOffsets, RigError> {
    check_options(opts)?;
    let run = |x: &[f64]| replay(params, &shift_angles(log, [x[0], x[1]]), replay_opts);
    let errors = |r: &Replay| -> Vec<f64> {
        (0..2)
            .flat_map(|j| {
                r.sim[j]
                    .iter()
                    .zip(&r.meas[j])
                    .map(|(s, m)| s - m)
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let (x, res, cov, iterations) =
        levenberg_marquardt(|x| Ok(errors(&run(x)?)), &[0.0, 0.0], opts)?;
    let se = std_errors(&res, 2, cov.as_ref(), 2);
    Ok(ReplayOffsets {
        offset: [x[0], x[1]],
        std_error: [se[0], se[1]],
        replay: run(&x)?,
        iterations,
    })
}

/// [`crate::identify::replay_validation`] with the log's angle offsets
/// fitted first ([`replay_offsets`], `dpend replay --angle-offset fit`'s
/// defaults): the whole record's RMS and mean error of the log less its
/// offsets, and the offsets. `None` when a replay cannot be run.
pub fn replay_validation_with_offsets(
    log: &Log,
    params: &RigParams,
    torque: crate::TorqueSource,
) -> Option<(crate::identify::ReplayValidation, [f64; 2])> {
    let opts = ReplayOptions {
        torque,
        ..ReplayOptions::default()
    };
    let r = replay_offsets(params, log, &opts, &OffsetOptions::default()).ok()?;
    Some((
        crate::identify::ReplayValidation {
            rms: r.replay.whole.rms,
            mean: r.replay.whole.mean,
        },
        r.offset,
    ))
}

/// [`crate::identify::torque_rmse`] with the log's angle offsets fitted
/// first, by equation error with the parameters `theta` held: the offsets
/// that minimise the torque residual of `log` less them (prepared as
/// [`prepare`] does), and that RMSE. The torque-side twin of
/// [`replay_validation_with_offsets`]: the offsets are the log's (its
/// encoders' zero), not the parameters', so each parameter set is judged
/// on the log read from the zero that suits it best. `None` when the log
/// cannot be prepared at some offsets tried.
pub fn torque_rmse_with_offsets(
    log: &Log,
    known: &Known,
    pre: &Preprocess,
    theta: &[f64; 9],
) -> Option<(crate::identify::TorqueRmse, [f64; 2])> {
    let data = |x: &[f64]| prepare(&shift_angles(log, [x[0], x[1]]), known, pre);
    let (x, _, _, _) = levenberg_marquardt(
        |x| Ok(residuals(std::slice::from_ref(&data(x)?), theta)),
        &[0.0, 0.0],
        &OffsetOptions::default(),
    )
    .ok()?;
    let d = data(&x).ok()?;
    Some((crate::identify::torque_rmse(&d, theta), [x[0], x[1]]))
}

fn check_options(o: &OffsetOptions) -> Result<(), RigError> {
    let bad = |message: String| Err(RigError::Fit { message });
    if o.max_iterations == 0 || o.max_iterations > 10_000 {
        return bad(format!(
            "angle offsets: max_iterations {} is not one of 1 to 10000",
            o.max_iterations
        ));
    }
    if !(o.tolerance.is_finite() && o.tolerance > 0.0) {
        return bad(format!(
            "angle offsets: tolerance {} must be a finite number of rad > 0",
            o.tolerance
        ));
    }
    if !(o.step.is_finite() && o.step > 0.0 && o.step <= 1e-2) {
        return bad(format!(
            "angle offsets: step {} must be in (0, 0.01] rad",
            o.step
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Refusals name what is wrong; nothing panics on an empty list.
    #[test]
    fn bad_options_and_no_logs_are_refused() {
        let known = Known::of(&RigParams::dfki_c0());
        let pre = Preprocess::default();
        let msg =
            |r: Result<OffsetFit, RigError>| r.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg(fit_with_offsets(
            &[],
            &known,
            &pre,
            &[],
            &OffsetOptions::default()
        ))
        .contains("no log"));
        for (o, what) in [
            (
                OffsetOptions {
                    max_iterations: 0,
                    ..Default::default()
                },
                "max_iterations",
            ),
            (
                OffsetOptions {
                    tolerance: f64::NAN,
                    ..Default::default()
                },
                "tolerance",
            ),
            (
                OffsetOptions {
                    step: 0.5,
                    ..Default::default()
                },
                "step",
            ),
        ] {
            assert!(
                msg(fit_with_offsets(&[], &known, &pre, &[], &o)).contains(what),
                "{what}"
            );
        }
    }

    /// `shift_angles` moves the angle columns of either layout and nothing
    /// else.
    #[test]
    fn shift_angles_moves_only_the_angles() {
        let rows = |header: &str, row: &str| {
            let mut t = format!("{header}\n");
            for k in 0..12 {
                t.push_str(&format!("{},{row}\n", f64::from(k) * 0.01));
            }
            t
        };
        let plain = rows("time,pos1,pos2,vel1,vel2,tau1,tau2", "0.5,0.25,1,2,3,4");
        let platform = rows(
            "time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,pos_filt1,pos_filt2,tau_meas1,tau_meas2",
            "0.5,0.25,1,2,0.5,0.25,3,4",
        );
        for (text, angles) in [
            (plain, vec!["pos1", "pos2"]),
            (
                platform,
                vec!["pos_meas1", "pos_meas2", "pos_filt1", "pos_filt2"],
            ),
        ] {
            let log = Log::parse(&text, "log.csv").unwrap_or_else(|e| panic!("{e}"));
            let s = shift_angles(&log, [0.125, -0.5]);
            for name in &log.names {
                let (a, b) = (log.column(name), s.column(name));
                match angles.iter().position(|n| n == name) {
                    Some(i) => {
                        let want = [0.375, 0.75][i % 2];
                        assert!(b.is_some_and(|c| c.iter().all(|&v| v == want)), "{name}");
                    }
                    None => assert_eq!(a, b, "{name}"),
                }
            }
        }
    }
}
