//! The metrics of the public acrobot/pendubot benchmark of a real hardware
//! platform, on a closed-loop [`Trace`].
//!
//! With samples `k` at times `t_k`, `Δt_k = t_{k+1} − t_k`, the applied
//! torques `τ_k` and joint states `x_k = (q, q̇)`:
//!
//! - *swing-up time*: the first `t_k` from which the end effector stays
//!   above `0.9 (l1 + l2)` (height above the shoulder) until the end;
//! - *energy* `Σ_k Σ_j |Δq_j τ_j|` (J), with `Δq = q_{k+1} − q_k`;
//! - *maximum torque* `max |τ|`;
//! - *integrated torque* `Σ |τ| Δt` (N m s), summed over the joints;
//! - *torque cost* `Σ τᵀ R τ Δt`;
//! - *smoothness*: the standard deviation of `Δτ = τ_{k+1} − τ_k` per joint,
//!   summed over the joints;
//! - *velocity cost* `Σ q̇ᵀ q̇ Δt`;
//! - *success*: the final state within `(0.35, 0.35, 1, 1)` of upright
//!   (`q1 = π`, `q2 = 0`, angles wrapped).

use crate::closed_loop::Trace;
use crate::lqr::wrap;
use dpend_models::Pendulum;
use std::f64::consts::PI;

/// The benchmark's tolerance on the final state for success.
pub const GOAL_TOLERANCE: [f64; 4] = [0.35, 0.35, 1.0, 1.0];

/// The metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Swing-up time, s (`None` if the tip is not up at the end).
    pub swingup_time: Option<f64>,
    /// `Σ |Δq · τ|`, J.
    pub energy: f64,
    /// `max |τ|`, N m.
    pub max_torque: f64,
    /// `Σ |τ| Δt`, N m s.
    pub integrated_torque: f64,
    /// `Σ τᵀ R τ Δt`.
    pub torque_cost: f64,
    /// `Σ_j std(Δτ_j)`, N m.
    pub smoothness: f64,
    /// `Σ q̇ᵀ q̇ Δt`.
    pub velocity_cost: f64,
    /// The final state within [`GOAL_TOLERANCE`] of upright.
    pub success: bool,
}

/// The tip's height above the shoulder at the joint state `x`.
pub fn tip_height(p: &Pendulum, x: &[f64; 4]) -> f64 {
    let [a, b] = *p.links();
    -(a.l * x[0].cos() + b.l * (x[0] + x[1]).cos())
}

/// The metrics of `trace` for the pendulum `p`, with the torque weight
/// `r` (`[[r11, r12], [r21, r22]]`, per joint).
pub fn metrics(p: &Pendulum, trace: &Trace, r: [[f64; 2]; 2]) -> Metrics {
    let n = trace.t.len();
    let [a, b] = *p.links();
    let up = 0.9 * (a.l + b.l);
    let mut swingup_time = None;
    for k in (0..n).rev() {
        if tip_height(p, &trace.x[k]) > up {
            swingup_time = Some(trace.t[k]);
        } else {
            break;
        }
    }
    let (mut energy, mut integrated, mut cost, mut vel) = (0.0, 0.0, 0.0, 0.0);
    let mut max_torque: f64 = 0.0;
    for k in 0..n {
        let tau = trace.applied[k];
        max_torque = max_torque.max(tau[0].abs()).max(tau[1].abs());
        if k + 1 < n {
            let dt = trace.t[k + 1] - trace.t[k];
            let (x, xn) = (&trace.x[k], &trace.x[k + 1]);
            energy += ((xn[0] - x[0]) * tau[0]).abs() + ((xn[1] - x[1]) * tau[1]).abs();
            integrated += (tau[0].abs() + tau[1].abs()) * dt;
            let rt = [
                r[0][0] * tau[0] + r[0][1] * tau[1],
                r[1][0] * tau[0] + r[1][1] * tau[1],
            ];
            cost += (tau[0] * rt[0] + tau[1] * rt[1]) * dt;
            vel += (x[2] * x[2] + x[3] * x[3]) * dt;
        }
    }
    let mut smoothness = 0.0;
    if n > 2 {
        for j in 0..2 {
            let d: Vec<f64> = (0..n - 1)
                .map(|k| trace.applied[k + 1][j] - trace.applied[k][j])
                .collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            let var = d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / d.len() as f64;
            smoothness += var.sqrt();
        }
    }
    let success = trace.x.last().is_some_and(|x| {
        let e = [wrap(x[0] - PI), wrap(x[1]), x[2], x[3]];
        e.iter().zip(GOAL_TOLERANCE).all(|(e, tol)| e.abs() <= tol)
    });
    Metrics {
        swingup_time,
        energy,
        max_torque,
        integrated_torque: integrated,
        torque_cost: cost,
        smoothness,
        velocity_cost: vel,
        success,
    }
}
