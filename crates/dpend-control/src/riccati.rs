//! The algebraic Riccati equations of linear–quadratic regulators.
//!
//! *Continuous* (CARE): `AᵀS + SA − SBR⁻¹BᵀS + Q = 0`, gain `K = R⁻¹BᵀS`,
//! closed loop `ẋ = (A − BK) x`. Solved by the matrix sign function of the
//! Hamiltonian `H = [[A, −BR⁻¹Bᵀ], [−Q, −Aᵀ]]` (Newton's iteration with
//! determinant scaling; Roberts 1971, Byers 1987), whose stable invariant
//! subspace gives `S`, then polished by Newton–Kleinman steps (Kleinman
//! 1968: one Lyapunov equation per step, solved exactly in Kronecker form —
//! the state has four components) until the residual stops falling.
//!
//! *Discrete* (DARE): `S = AᵀSA − AᵀSB(R + BᵀSB)⁻¹BᵀSA + Q`, gain
//! `K = (R + BᵀSB)⁻¹BᵀSA`, closed loop `x⁺ = (A − BK) x`. Solved by the
//! structure-preserving doubling algorithm (Chu, Fan, Lin & Wang 2004),
//! quadratically convergent, then the same kind of polishing (Hewer's
//! iteration, a Stein equation per step).
//!
//! Both check their inputs (square, matching sizes, finite, `Q` symmetric
//! positive semidefinite, `R` symmetric positive definite), verify the
//! stabilising property of the result (every closed-loop eigenvalue in the
//! open left half plane, or inside the unit circle), and report the
//! relative residual; a pair `(A, B)` that cannot be stabilised is refused
//! with the uncontrollable unstable eigenvalue named (the PBH test).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Why a Riccati equation has no stabilising solution, or its inputs are bad.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RiccatiError {
    /// Sizes that do not fit together.
    #[error("`{field}` is {rows}×{cols}; it must be {want}")]
    Shape {
        /// `a`, `b`, `q` or `r`.
        field: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// What it must be, in words.
        want: String,
    },
    /// A matrix with a NaN or infinite entry.
    #[error("`{field}` has a non-finite entry")]
    NotFinite {
        /// `a`, `b`, `q` or `r`.
        field: &'static str,
    },
    /// `Q` or `R` not symmetric or not (semi)definite.
    #[error("`{field}` must be symmetric positive {kind}definite; {why}")]
    NotDefinite {
        /// `q` or `r`.
        field: &'static str,
        /// `semi` for Q, empty for R.
        kind: &'static str,
        /// What fails (an eigenvalue, the asymmetry).
        why: String,
    },
    /// `(A, B)` is not stabilisable.
    #[error(
        "(A, B) is not stabilisable: the eigenvalue {re:.6} {im:+.6}i of A is {where_} and the \
         inputs cannot move it (rank [A − λI, B] < n); choose other inputs or another equilibrium"
    )]
    NotStabilisable {
        /// Its real part.
        re: f64,
        /// Its imaginary part.
        im: f64,
        /// `unstable` or `on the stability boundary`.
        where_: &'static str,
    },
    /// No stabilising solution found (for example `(A, Q)` with an
    /// unobservable mode on the imaginary axis or the unit circle).
    #[error("no stabilising solution: {why}")]
    NoSolution {
        /// What went wrong.
        why: String,
    },
}

/// A Riccati solution, its gain and how well it solves the equation.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// `S`, symmetric positive semidefinite (n × n).
    pub s: DMatrix<f64>,
    /// The gain `K` (m × n): `u = −K x`.
    pub k: DMatrix<f64>,
    /// Closed-loop eigenvalues `(re, im)` of `A − BK`.
    pub eigenvalues: Vec<(f64, f64)>,
    /// `‖residual‖_F / max(1, ‖Q‖_F + ‖AᵀS‖_F + ‖SA‖_F ...)`: the
    /// residual relative to the size of the equation's terms.
    pub residual: f64,
}

fn shape(
    field: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), RiccatiError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(RiccatiError::Shape {
            field,
            rows: m.nrows(),
            cols: m.ncols(),
            want: format!("{rows}×{cols}"),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(RiccatiError::NotFinite { field });
    }
    Ok(())
}

/// Check `(A, B, Q, R)`: sizes, finiteness, symmetry and definiteness.
fn check(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(RiccatiError::Shape {
            field: "a",
            rows: a.nrows(),
            cols: a.ncols(),
            want: "square and not empty".into(),
        });
    }
    shape("a", a, n, n)?;
    let m = b.ncols();
    if m == 0 {
        return Err(RiccatiError::Shape {
            field: "b",
            rows: b.nrows(),
            cols: 0,
            want: format!("{n}×m with at least one input"),
        });
    }
    shape("b", b, n, m)?;
    shape("q", q, n, n)?;
    shape("r", r, m, m)?;
    for (field, x, semi) in [("q", q, true), ("r", r, false)] {
        let scale = x.norm().max(f64::MIN_POSITIVE);
        let asym = (x - x.transpose()).norm();
        if asym > 1e-12 * scale {
            return Err(RiccatiError::NotDefinite {
                field,
                kind: if semi { "semi" } else { "" },
                why: format!("it is not symmetric (‖X − Xᵀ‖ = {asym:e})"),
            });
        }
        let sym = (x + x.transpose()) * 0.5;
        let ev = sym.symmetric_eigenvalues();
        let min = ev.iter().copied().fold(f64::INFINITY, f64::min);
        let bad = if semi {
            min < -1e-12 * scale
        } else {
            min <= 1e-14 * scale
        };
        if bad {
            return Err(RiccatiError::NotDefinite {
                field,
                kind: if semi { "semi" } else { "" },
                why: format!("its smallest eigenvalue is {min:e}"),
            });
        }
    }
    Ok(())
}

fn eigenvalues(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    m.complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// The PBH test: an eigenvalue of `A` with `keep(λ)` that the inputs
/// cannot move, if any.
fn uncontrollable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    keep: impl Fn(f64, f64) -> bool,
) -> Option<(f64, f64)> {
    use nalgebra::Complex;
    let n = a.nrows();
    let scale = a.norm().max(b.norm()).max(1.0);
    for (re, im) in eigenvalues(a) {
        if !keep(re, im) {
            continue;
        }
        let mut m = DMatrix::<Complex<f64>>::zeros(n, n + b.ncols());
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            m[(i, i)] -= Complex::new(re, im);
            for j in 0..b.ncols() {
                m[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let sv = m.singular_values();
        let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if smin <= 1e-10 * scale {
            return Some((re, im));
        }
    }
    None
}

/// Solve `M X + X N = C` for X (all n × n) in Kronecker form.
fn sylvester(m: &DMatrix<f64>, nn: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = m.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    // vec(M X) = (I ⊗ M) vec X, vec(X N) = (Nᵀ ⊗ I) vec X (column-major vec).
    let big = eye.kronecker(m) + nn.transpose().kronecker(&eye);
    let rhs = DVector::from_column_slice(c.as_slice());
    let x = big.lu().solve(&rhs)?;
    Some(DMatrix::from_column_slice(n, n, x.as_slice()))
}

fn sym(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

/// The CARE's residual, relative to its terms' size.
fn care_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, s: &DMatrix<f64>) -> f64 {
    let ats = a.transpose() * s;
    let sgs = s * g * s;
    let res = &ats + ats.transpose() - &sgs + q;
    res.norm() / (2.0 * ats.norm() + sgs.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

/// Solve the continuous-time algebraic Riccati equation for its
/// stabilising solution.
///
/// ```
/// use nalgebra::dmatrix;
/// // A double integrator, Q = I, R = 1: S = [[√3, 1], [1, √3]], K = [1, √3].
/// let (a, b) = (dmatrix![0.0, 1.0; 0.0, 0.0], dmatrix![0.0; 1.0]);
/// let s = dpend_control::care(&a, &b, &dmatrix![1.0, 0.0; 0.0, 1.0], &dmatrix![1.0])?;
/// assert!((s.k[(0, 0)] - 1.0).abs() < 1e-12 && (s.k[(0, 1)] - 3f64.sqrt()).abs() < 1e-12);
/// assert!(s.residual < 1e-14);
/// # Ok::<(), dpend_control::RiccatiError>(())
/// ```
///
/// # Errors
/// [`RiccatiError`]: bad shapes or values, `Q` not positive semidefinite,
/// `R` not positive definite, `(A, B)` not stabilisable, or no stabilising
/// solution (an unobservable mode of `(A, Q)` on the imaginary axis).
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Solution, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let scale = a.norm().max(1.0);
    if let Some((re, im)) = uncontrollable(a, b, |re, _| re >= -1e-9 * scale) {
        return Err(RiccatiError::NotStabilisable {
            re,
            im,
            where_: if re > 1e-9 * scale {
                "unstable"
            } else {
                "on the stability boundary"
            },
        });
    }
    let rinv =
        r.clone()
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| RiccatiError::NotDefinite {
                field: "r",
                kind: "",
                why: "its Cholesky factorisation fails".into(),
            })?;
    let g = sym(&(b * &rinv * b.transpose()));
    // The Hamiltonian and its sign.
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let no = |why: &str| RiccatiError::NoSolution { why: why.into() };
    let mut converged = false;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let zinv = lu.try_inverse().ok_or_else(|| {
            no("the Hamiltonian has eigenvalues on the imaginary axis (an unobservable mode of (A, Q) there)")
        })?;
        let c = if det.is_finite() && det != 0.0 {
            det.abs().powf(-1.0 / (2.0 * n as f64))
        } else {
            1.0
        };
        let next = (&z * c + zinv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm().max(f64::MIN_POSITIVE);
        z = next;
        if change < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged || z.iter().any(|x| !x.is_finite()) {
        return Err(no("the sign iteration of the Hamiltonian did not converge"));
    }
    // The stable subspace (sign −1): (W + I) [I; S] = 0 → [W12; W22 + I] S = −[W11 + I; W21].
    let eye = DMatrix::<f64>::identity(n, n);
    let w11 = z.view((0, 0), (n, n)).clone_owned() + &eye;
    let w12 = z.view((0, n), (n, n)).clone_owned();
    let w21 = z.view((n, 0), (n, n)).clone_owned();
    let w22 = z.view((n, n), (n, n)).clone_owned() + &eye;
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&w22);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-w11));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    let s = lhs
        .svd(true, true)
        .solve(&rhs, 1e-14)
        .map_err(|_| no("the stable subspace is degenerate"))?;
    let mut s = sym(&s);
    // Newton–Kleinman polishing: (A − GS)ᵀ X + X (A − GS) = −(Q + S G S).
    let mut res = care_residual(a, &g, q, &s);
    for _ in 0..8 {
        let acl = a - &g * &s;
        let c = -(q + &s * &g * &s);
        let Some(x) = sylvester(&acl.transpose(), &acl, &c) else {
            break;
        };
        let x = sym(&x);
        let r2 = care_residual(a, &g, q, &x);
        if r2.is_nan() || r2 >= res {
            break;
        }
        s = x;
        res = r2;
    }
    let k = &rinv * b.transpose() * &s;
    let acl = a - b * &k;
    let eigenvalues = eigenvalues(&acl);
    if let Some(&(re, _)) = eigenvalues.iter().find(|(re, _)| *re >= 0.0) {
        return Err(no(&format!(
            "the closed loop keeps an eigenvalue with real part {re:e} >= 0"
        )));
    }
    Ok(Solution {
        s,
        k,
        eigenvalues,
        residual: res,
    })
}

/// The relative residual of `s` in the CARE of `(a, b, q, r)` (the measure
/// [`Solution::residual`] reports), to judge another solver's answer.
///
/// # Errors
/// As [`care`]'s checks of the inputs.
pub fn care_residual_of(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<f64, RiccatiError> {
    check(a, b, q, r)?;
    shape("s", s, a.nrows(), a.nrows())?;
    let rinv = r
        .clone()
        .try_inverse()
        .ok_or_else(|| RiccatiError::NoSolution {
            why: "R is singular".into(),
        })?;
    Ok(care_residual(a, &sym(&(b * rinv * b.transpose())), q, s))
}

/// The relative residual of `s` in the DARE of `(a, b, q, r)`.
///
/// # Errors
/// As [`dare`]'s checks of the inputs.
pub fn dare_residual_of(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<f64, RiccatiError> {
    check(a, b, q, r)?;
    shape("s", s, a.nrows(), a.nrows())?;
    dare_residual(a, b, q, r, s).ok_or_else(|| RiccatiError::NoSolution {
        why: "R + BᵀSB is singular".into(),
    })
}

/// The DARE's residual, relative to its terms' size.
fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Option<f64> {
    let atsa = a.transpose() * s * a;
    let bts = b.transpose() * s;
    let w = (r + &bts * b).lu().solve(&(&bts * a))?;
    let corr = (&bts * a).transpose() * w;
    let res = &atsa - &corr + q - s;
    Some(res.norm() / (atsa.norm() + corr.norm() + q.norm() + s.norm()).max(f64::MIN_POSITIVE))
}

/// The structure-preserving doubling algorithm: `H_k → S`.
fn doubling(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), q.clone());
    for _ in 0..100 {
        let w = (&eye + &gk * &hk).lu();
        let (wa, wg) = (w.solve(&ak)?, w.solve(&gk)?);
        let a_next = &ak * &wa;
        let g_next = sym(&(&gk + &ak * &wg * ak.transpose()));
        let h_next = sym(&(&hk + ak.transpose() * &hk * &wa));
        let change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if hk.iter().any(|x| !x.is_finite()) {
            return None;
        }
        if change < 1e-14 || ak.norm() < 1e-300 {
            return Some(hk);
        }
    }
    None
}

/// Solve the discrete-time algebraic Riccati equation for its stabilising
/// solution (a controller sampled at a fixed period: `A`, `B` of the
/// zero-order-hold discretisation, [`discretize`]).
///
/// # Errors
/// As [`care`], with the unit circle in place of the imaginary axis.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Solution, RiccatiError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    if let Some((re, im)) = uncontrollable(a, b, |re, im| (re * re + im * im).sqrt() >= 1.0 - 1e-9)
    {
        return Err(RiccatiError::NotStabilisable {
            re,
            im,
            where_: if (re * re + im * im).sqrt() > 1.0 + 1e-9 {
                "unstable"
            } else {
                "on the stability boundary"
            },
        });
    }
    let no = |why: &str| RiccatiError::NoSolution { why: why.into() };
    let rinv = r
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| no("R is not positive definite"))?;
    let g = sym(&(b * &rinv * b.transpose()));
    let gain = |s: &DMatrix<f64>| -> Option<DMatrix<f64>> {
        let bts = b.transpose() * s;
        (r + &bts * b).lu().solve(&(&bts * a))
    };
    let stable = |k: &DMatrix<f64>| {
        eigenvalues(&(a - b * k))
            .iter()
            .all(|(re, im)| (re * re + im * im).sqrt() < 1.0)
    };
    // Doubling from Q; where (A, Q) hides an unstable mode the doubling
    // finds a solution that does not stabilise it, so doubling from Q + δI
    // gives a stabilising start for Hewer's iteration on the true Q.
    let mut s = doubling(a, &g, q).ok_or_else(|| no("the doubling iteration did not converge"))?;
    let mut refine = false;
    if !gain(&s).is_some_and(|k| stable(&k)) {
        let delta = 1e-6 * q.norm().max(1.0);
        let qd = q + DMatrix::<f64>::identity(n, n) * delta;
        s = doubling(a, &g, &qd).ok_or_else(|| no("the doubling iteration did not converge"))?;
        refine = true;
    }
    // Hewer's iteration: X = Aclᵀ X Acl + Q + Kᵀ R K (a Stein equation per
    // step), from a stabilising gain; it converges monotonically, then
    // quadratically.
    let mut res = dare_residual(a, b, q, r, &s).ok_or_else(|| no("R + BᵀSB is singular"))?;
    for _ in 0..60 {
        let Some(k) = gain(&s) else { break };
        let acl = a - b * &k;
        // X − Aclᵀ X Acl = C  ⇔  vec: (I − Aclᵀ ⊗ Aclᵀ) vec X = vec C.
        let c = q + k.transpose() * r * &k;
        let big =
            DMatrix::<f64>::identity(n * n, n * n) - acl.transpose().kronecker(&acl.transpose());
        let Some(x) = big.lu().solve(&DVector::from_column_slice(c.as_slice())) else {
            break;
        };
        let x = sym(&DMatrix::from_column_slice(n, n, x.as_slice()));
        let Some(r2) = dare_residual(a, b, q, r, &x) else {
            break;
        };
        let change = (&x - &s).norm() / x.norm().max(f64::MIN_POSITIVE);
        if !refine && r2 >= res {
            break;
        }
        s = x;
        res = r2;
        if change < 1e-15 {
            break;
        }
    }
    let k = gain(&s).ok_or_else(|| no("R + BᵀSB is singular"))?;
    let eigenvalues = eigenvalues(&(a - b * &k));
    if let Some(&(re, im)) = eigenvalues
        .iter()
        .find(|(re, im)| (re * re + im * im).sqrt() >= 1.0)
    {
        return Err(no(&format!(
            "the closed loop keeps an eigenvalue of modulus {:e} >= 1",
            (re * re + im * im).sqrt()
        )));
    }
    Ok(Solution {
        s,
        k,
        eigenvalues,
        residual: res,
    })
}

/// The zero-order-hold discretisation of `ẋ = Ax + Bu` at period `dt`:
/// `(e^{A dt}, ∫₀^dt e^{As} ds B)`, from the exponential of the block
/// matrix `[[A, B], [0, 0]] dt` (scaling and squaring with a Padé(13)
/// approximant is overkill for these sizes: a Taylor series after scaling
/// to norm < 1/2, to machine precision).
///
/// # Errors
/// [`RiccatiError::Shape`]/[`RiccatiError::NotFinite`] for bad matrices;
/// [`RiccatiError::NoSolution`] for a period that is not finite and > 0.
pub fn discretize(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), RiccatiError> {
    let n = a.nrows();
    shape("a", a, n, n)?;
    shape("b", b, n, b.ncols())?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RiccatiError::NoSolution {
            why: format!("the sample period {dt} must be finite and > 0"),
        });
    }
    let m = b.ncols();
    let mut blk = DMatrix::<f64>::zeros(n + m, n + m);
    blk.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    blk.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = expm(&blk);
    Ok((
        e.view((0, 0), (n, n)).clone_owned(),
        e.view((0, n), (n, m)).clone_owned(),
    ))
}

/// The matrix exponential by scaling and squaring with a Taylor series.
pub fn expm(x: &DMatrix<f64>) -> DMatrix<f64> {
    let norm = x.norm();
    let mut sq = 0;
    let mut y = x.clone();
    if norm > 0.5 {
        sq = (norm / 0.5).log2().ceil() as i32;
        y /= 2f64.powi(sq);
    }
    let n = x.nrows();
    let mut term = DMatrix::<f64>::identity(n, n);
    let mut sum = term.clone();
    for k in 1..30 {
        term = &term * &y / k as f64;
        sum += &term;
        if term.norm() < 1e-18 * sum.norm() {
            break;
        }
    }
    for _ in 0..sq {
        sum = &sum * &sum;
    }
    sum
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn scalar_care_and_dare_have_closed_forms() {
        // ẋ = a x + b u: s = (a + √(a² + b² q / r)) r / b².
        for (a, b, q, r) in [
            (1.0, 1.0, 1.0, 1.0),
            (-2.0, 0.5, 3.0, 0.1),
            (5.0, 2.0, 0.0, 1.0),
        ] {
            let sol = care(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap();
            let want = (a + (a * a + b * b * q / r).sqrt()) * r / (b * b);
            assert!(
                (sol.s[(0, 0)] - want).abs() < 1e-12 * want.abs().max(1.0),
                "{a} {b} {q} {r}"
            );
            // x⁺ = a x + b u: b² s² + (r − a² r − q b²) s − q r = 0.
            let sol = dare(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap();
            let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
            let want = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
            assert!(
                (sol.s[(0, 0)] - want).abs() < 1e-12 * want.abs().max(1.0),
                "{a} {b} {q} {r}"
            );
        }
    }

    #[test]
    fn refuses_what_it_cannot_solve() {
        let a = dmatrix![1.0, 0.0; 0.0, -1.0];
        let e = care(
            &a,
            &dmatrix![0.0; 1.0],
            &DMatrix::identity(2, 2),
            &dmatrix![1.0],
        )
        .unwrap_err();
        assert!(
            matches!(e, RiccatiError::NotStabilisable { re, .. } if (re - 1.0).abs() < 1e-12),
            "{e}"
        );
        let e = dare(
            &dmatrix![2.0, 0.0; 0.0, 0.5],
            &dmatrix![0.0; 1.0],
            &DMatrix::identity(2, 2),
            &dmatrix![1.0],
        )
        .unwrap_err();
        assert!(matches!(e, RiccatiError::NotStabilisable { .. }), "{e}");
        let b = dmatrix![0.0; 1.0];
        let e = care(&a, &b, &dmatrix![1.0, 0.0; 0.0, -1.0], &dmatrix![1.0]).unwrap_err();
        assert!(
            e.to_string()
                .contains("`q` must be symmetric positive semidefinite"),
            "{e}"
        );
        let e = care(&a, &b, &dmatrix![1.0, 2.0; 0.0, 1.0], &dmatrix![1.0]).unwrap_err();
        assert!(e.to_string().contains("not symmetric"), "{e}");
        let e = care(&a, &b, &DMatrix::identity(2, 2), &dmatrix![0.0]).unwrap_err();
        assert!(
            e.to_string()
                .contains("`r` must be symmetric positive definite"),
            "{e}"
        );
        let e = care(&a, &b, &DMatrix::identity(3, 3), &dmatrix![1.0]).unwrap_err();
        assert!(e.to_string().contains("`q` is 3×3; it must be 2×2"), "{e}");
        let e = care(
            &a,
            &dmatrix![f64::NAN; 1.0],
            &DMatrix::identity(2, 2),
            &dmatrix![1.0],
        )
        .unwrap_err();
        assert!(matches!(e, RiccatiError::NotFinite { field: "b" }), "{e}");
    }

    #[test]
    fn discretisation_of_a_double_integrator() {
        let (ad, bd) = discretize(&dmatrix![0.0, 1.0; 0.0, 0.0], &dmatrix![0.0; 1.0], 0.1).unwrap();
        let want_a = dmatrix![1.0, 0.1; 0.0, 1.0];
        let want_b = dmatrix![0.005; 0.1];
        assert!((ad - want_a).norm() < 1e-15 && (bd - want_b).norm() < 1e-15);
        // A rotation: e^{[[0, w], [−w, 0]] t}.
        let w = 3.0;
        let e = expm(&dmatrix![0.0, w; -w, 0.0]);
        let want = dmatrix![w.cos(), w.sin(); -w.sin(), w.cos()];
        assert!((e - want).norm() < 1e-14);
    }
}
