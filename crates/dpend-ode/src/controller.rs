//! Step-size control.

use crate::error::OdeError;

/// log2(1e-8): the floor of log2(err²) kept for the PI memory (err_prev >= 1e-4).
const LOG2_1E_8: f64 = -26.575_424_759_098_897;

/// What the controller decided about a step attempt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepDecision {
    /// Keep the step; try `next_h` next.
    Accept {
        /// Proposed size of the next step (positive; the caller applies the direction).
        next_h: f64,
    },
    /// Discard the step and retry with `retry_h`.
    Reject {
        /// Size for the retry (positive).
        retry_h: f64,
    },
}

/// The Lund-stabilised PI controller of Hairer's DOPRI5.
///
/// *Options* (with their defaults, those of DOPRI5):
/// - `safety = 0.9`: the factor applied to the optimal step;
/// - `fac_min = 0.2`, `fac_max = 10`: bounds of `h_new / h`;
/// - `beta = 0.04`: the PI (memory) exponent; `0` gives the classical controller.
///
/// *Description.* With `err` the error norm of the attempt and `q` the order of
/// the error estimate plus one (5 for Dormand–Prince 5(4)),
/// `h_new = h * safety * err^-(1/q - 0.75 beta) * err_prev^beta`,
/// clamped to `[fac_min, fac_max] * h`. After a rejection the next accepted step
/// may not grow.
///
/// *References.* E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary
/// Differential Equations I*, 2nd ed., Springer 1993, §II.4 and the code DOPRI5;
/// G. Söderlind, "Automatic control and adaptive time-stepping", Numer.
/// Algorithms 31 (2002).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiController {
    /// Safety factor, in (1e-4, 1) (private: the derived fields depend on it).
    safety: f64,
    /// Smallest allowed `h_new / h`, in (0, 1].
    fac_min: f64,
    /// Largest allowed `h_new / h`, >= 1.
    fac_max: f64,
    /// PI exponent, in [0, 0.2].
    beta: f64,
    expo1: f64,
    /// `log2(safety)`.
    log2_safety: f64,
    /// `log2(safety) + beta * log2(err_prev)`, with `err_prev` the error of
    /// the last accepted step (at least 1e-4; 1e-4 before the first).
    bias_accept: f64,
    last_rejected: bool,
}

impl PiController {
    /// The safety factor.
    pub fn safety(&self) -> f64 {
        self.safety
    }

    /// The bounds `(fac_min, fac_max)` of `h_new / h`.
    pub fn factor_bounds(&self) -> (f64, f64) {
        (self.fac_min, self.fac_max)
    }

    /// The PI exponent.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// DOPRI5's defaults for an error estimate of order `q - 1`.
    pub fn new(q: u32) -> Self {
        Self::with(0.9, 0.2, 10.0, 0.04, q).unwrap_or_else(|_| unreachable!())
    }

    /// A controller with the given constants.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming the constant that is out of range.
    pub fn with(
        safety: f64,
        fac_min: f64,
        fac_max: f64,
        beta: f64,
        q: u32,
    ) -> Result<Self, OdeError> {
        let bad = |field, v: f64, allowed| {
            Err(OdeError::InvalidOption {
                field,
                value: crate::Num(v).to_string(),
                allowed,
            })
        };
        if !(safety > 1e-4 && safety < 1.0) {
            return bad("safety", safety, "must be in (1e-4, 1)");
        }
        if !(fac_min > 0.0 && fac_min <= 1.0) {
            return bad("fac_min", fac_min, "must be in (0, 1]");
        }
        if !(fac_max >= 1.0 && fac_max.is_finite()) {
            return bad("fac_max", fac_max, "must be finite and >= 1");
        }
        if !(0.0..=0.2).contains(&beta) {
            return bad("beta", beta, "must be in [0, 0.2]");
        }
        Ok(Self {
            safety,
            fac_min,
            fac_max,
            beta,
            expo1: 1.0 / q as f64 - 0.75 * beta,
            log2_safety: safety.log2(),
            bias_accept: safety.log2() + beta * 1e-4f64.log2(),
            last_rejected: false,
        })
    }

    /// Decide on an attempt of size `h > 0` whose error norm is `err`.
    ///
    /// A non-finite `err` is a rejection with the largest reduction.
    #[inline]
    pub fn decide(&mut self, err: f64, h: f64) -> StepDecision {
        self.decide_squared(err * err, h)
    }

    /// [`PiController::decide`] for the *square* `err2` of the error norm
    /// (what [`Tolerance::error_norm_sq`](crate::Tolerance::error_norm_sq)
    /// gives), which spares the square root.
    ///
    /// The formula is the one above, evaluated in the log domain:
    /// `h_new / h = 2^(log2(safety) + beta log2(err_prev) − (expo1/2) log2(err2))`,
    /// with `log2` and `exp2` computed inline by short branch-free
    /// polynomials (`log2_parts`, `exp2_approx`) instead of libm calls,
    /// because this computation is on the critical path of the integration
    /// (the next step's stages wait for `h_new`). The step-size ratio is
    /// therefore computed to about 1e-8 relative (with DOPRI5's constants;
    /// in general `3e-9 + 7e-8 |expo1|`), not to the last ulp, and the
    /// step sequences match those of Hairer's DOPRI5 to that relative
    /// precision in `h` (for problem S the accepted and rejected counts to
    /// T = 10 are identical to those of the libm-based controller; see the
    /// integration test `stats`). The accept/reject decision (`err2 <= 1`)
    /// and the clamps are exact. Errors below `f64::MIN_POSITIVE` (including
    /// 0) take the libm path.
    #[inline]
    pub fn decide_squared(&mut self, err2: f64, h: f64) -> StepDecision {
        if !err2.is_finite() {
            self.last_rejected = true;
            return StepDecision::Reject {
                retry_h: h * self.fac_min,
            };
        }
        let c = -0.5 * self.expo1;
        let (l, lg_floor) = if err2 >= f64::MIN_POSITIVE {
            let (e, t, q) = log2_parts(err2);
            // c log2(err2) = c e + (c t) q(t): c t is formed alongside q(t).
            (c * e + (c * t) * q, (e + t * q).max(LOG2_1E_8))
        } else {
            // log2(0) = −inf: the ratio is then clamped.
            let lg = err2.log2();
            (c * lg, lg.max(LOG2_1E_8))
        };
        if err2 <= 1.0 {
            // h_new / h = safety * err_prev^beta / err^expo1, clamped.
            let ratio = exp2_approx(l + self.bias_accept);
            let mut next_h = h * ratio.clamp(self.fac_min, self.fac_max);
            if self.last_rejected {
                next_h = next_h.min(h);
            }
            // err_prev = max(err, 1e-4), kept as log2(safety) + beta * log2(err_prev).
            self.bias_accept = self.log2_safety + (0.5 * self.beta) * lg_floor;
            self.last_rejected = false;
            StepDecision::Accept { next_h }
        } else {
            let ratio = exp2_approx(l + self.log2_safety);
            self.last_rejected = true;
            StepDecision::Reject {
                retry_h: h * ratio.max(self.fac_min),
            }
        }
    }

    /// Forget the history (after a discontinuity or a restart).
    pub fn reset(&mut self) {
        self.bias_accept = self.log2_safety + self.beta * 1e-4f64.log2();
        self.last_rejected = false;
    }
}

/// [`PiController`] for `L` independent step-size sequences at once
/// (structure of arrays, for vectorised ensembles): the constants of one
/// controller shared by every lane, the PI memory and the no-growth flag
/// per lane.
///
/// [`PiLanes::decide_squared`] performs, in every lane, exactly the
/// floating-point operations of [`PiController::decide_squared`], written
/// as branch-free loops over `[f64; L]` (the exponent extraction and the
/// integer-to-float conversion by bit operations, so that they vectorise
/// without AVX-512), so lane `l` decides bit for bit what a
/// `PiController` fed the same attempts decides. Lanes that would take
/// one of the scalar controller's rare paths (a non-finite or subnormal or
/// zero error, or an exponent beyond the polynomial's range) are handed
/// to the scalar controller itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiLanes<const L: usize> {
    /// The constants (its own memory and flag are not used).
    base: PiController,
    /// Per lane, `PiController::bias_accept`.
    bias_accept: [f64; L],
    /// Per lane, `PiController::last_rejected`.
    last_rejected: [bool; L],
}

impl<const L: usize> PiLanes<L> {
    /// `L` lanes, each a fresh copy of `ctrl` (its history included).
    pub fn new(ctrl: PiController) -> Self {
        Self {
            base: ctrl,
            bias_accept: [ctrl.bias_accept; L],
            last_rejected: [ctrl.last_rejected; L],
        }
    }

    /// Lane `l` as a scalar controller (same constants and history).
    pub fn lane(&self, l: usize) -> PiController {
        PiController {
            bias_accept: self.bias_accept[l],
            last_rejected: self.last_rejected[l],
            ..self.base
        }
    }

    /// Replace lane `l`'s history with that of `ctrl` (whose constants must
    /// be this set's; only the history is read).
    pub fn set_lane(&mut self, l: usize, ctrl: &PiController) {
        self.bias_accept[l] = ctrl.bias_accept;
        self.last_rejected[l] = ctrl.last_rejected;
    }

    /// Forget lane `l`'s history, as [`PiController::reset`].
    pub fn reset_lane(&mut self, l: usize) {
        let mut c = self.lane(l);
        c.reset();
        self.set_lane(l, &c);
    }

    /// [`PiController::decide_squared`] in every lane where `live` is set
    /// (the others keep their history; their outputs are meaningless):
    /// `(accepted, h)` per lane, `h` the `next_h` of an acceptance or the
    /// `retry_h` of a rejection. Bit for bit the scalar controller's.
    #[inline(always)]
    pub fn decide_squared(
        &mut self,
        err2: &[f64; L],
        h: &[f64; L],
        live: &[bool; L],
    ) -> ([bool; L], [f64; L]) {
        let b = &self.base;
        let c = -0.5 * b.expo1;
        let (fac_min, fac_max) = (b.fac_min, b.fac_max);
        let (log2_safety, half_beta) = (b.log2_safety, 0.5 * b.beta);
        let mut bias_accept = self.bias_accept;
        let mut last_rejected = self.last_rejected;
        let mut accepted = [false; L];
        let mut h_new = [0.0; L];
        let mut rare = [false; L];
        // Straight-line selects only (f64::clamp/max/min written out with
        // their own comparisons, the same values for the non-NaN ratios of
        // this path), so that the loop vectorises.
        for i in 0..L {
            let e2 = err2[i];
            // The rare paths (non-finite, below MIN_POSITIVE) go scalar; here
            // they get a harmless stand-in.
            let normal = (f64::MIN_POSITIVE..=f64::MAX).contains(&e2);
            let x = if normal { e2 } else { 1.0 };
            let (e, t, q) = log2_parts(x);
            let l = c * e + (c * t) * q;
            let lg_floor = e + t * q;
            let lg_floor = if lg_floor < LOG2_1E_8 {
                LOG2_1E_8
            } else {
                lg_floor
            };
            let acc = x <= 1.0;
            let bias = if acc { bias_accept[i] } else { log2_safety };
            let arg = l + bias;
            let in_range = (-1000.0..=1000.0).contains(&arg);
            rare[i] = live[i] & !(normal & in_range);
            let ratio = exp2_poly(if in_range { arg } else { 0.0 });
            let lo = if ratio < fac_min { fac_min } else { ratio };
            let clamped = if lo > fac_max { fac_max } else { lo };
            let next_h = h[i] * clamped;
            let capped = if next_h < h[i] { next_h } else { h[i] };
            let next_h = if last_rejected[i] { capped } else { next_h };
            let retry_h = h[i] * lo;
            accepted[i] = acc;
            h_new[i] = if acc { next_h } else { retry_h };
            let new_bias = log2_safety + half_beta * lg_floor;
            let upd = live[i] & !rare[i];
            bias_accept[i] = if upd & acc { new_bias } else { bias_accept[i] };
            last_rejected[i] = if upd { !acc } else { last_rejected[i] };
        }
        self.bias_accept = bias_accept;
        self.last_rejected = last_rejected;
        if rare.iter().any(|&r| r) {
            for i in 0..L {
                if rare[i] {
                    let mut ctrl = self.lane(i);
                    let d = ctrl.decide_squared(err2[i], h[i]);
                    self.set_lane(i, &ctrl);
                    (accepted[i], h_new[i]) = match d {
                        StepDecision::Accept { next_h } => (true, next_h),
                        StepDecision::Reject { retry_h } => (false, retry_h),
                    };
                }
            }
        }
        (accepted, h_new)
    }
}

/// `(e, t, q)` with `log2(x) ≈ e + t q(t)` for a normal `x > 0`:
/// `x = 2^e (1 + t)` with `1 + t` in `[√½, √2)` (exact, from the bits), and
/// `q` a degree-7 polynomial fit to `log2(1 + t) / t` at Chebyshev nodes
/// (absolute error of `e + t q` below 1e-7), in Estrin's scheme. The
/// exponent `e = ⌊(bits − bits(√½)) / 2^52⌋` is taken with a logical shift
/// of a value made non-negative and turned into a float by bit operations
/// (the same values as an arithmetic shift and a cast), so that
/// [`PiLanes`] vectorises it on AVX2; the scalar controller calls the same
/// function.
#[inline(always)]
fn log2_parts(x: f64) -> (f64, f64, f64) {
    // Bits of √½: subtracting them moves the exponent up by one exactly
    // when the mantissa is >= √2.
    const SQRT_HALF: u64 = 0x3fe6_a09e_667f_3bcd;
    // 2^52 as f64, whose low mantissa bits take a small integer exactly.
    const TWO52: u64 = 0x4330_0000_0000_0000;
    let bits = x.to_bits();
    // (bits − SQRT_HALF) >> 52 (arithmetic) + 1024, by a logical shift of a
    // value made non-negative.
    let kb = bits.wrapping_sub(SQRT_HALF).wrapping_add(1 << 62) >> 52;
    let k = kb.wrapping_sub(1024);
    let m = f64::from_bits(bits.wrapping_sub(k << 52));
    let kf = (f64::from_bits(TWO52 | kb) - f64::from_bits(TWO52)) - 1024.0;
    let t = m - 1.0;
    (kf, t, log2_q(t))
}

/// The polynomial `q(t)` of [`log2_parts`].
#[inline(always)]
fn log2_q(t: f64) -> f64 {
    const Q: [f64; 8] = [
        1.442_694_994_893_046_5,
        -0.721_352_931_362_974_1,
        0.480_916_708_000_231_95,
        -0.360_225_182_460_999,
        0.287_288_882_373_643_64,
        -0.249_271_822_074_526_1,
        0.232_652_578_823_649_3,
        -0.142_759_734_364_193_48,
    ];
    let t2 = t * t;
    let t4 = t2 * t2;
    ((Q[0] + Q[1] * t) + (Q[2] + Q[3] * t) * t2) + ((Q[4] + Q[5] * t) + (Q[6] + Q[7] * t) * t2) * t4
}

/// `log2(x)` to about 1e-7 absolute for a normal `x > 0` (see [`log2_parts`]).
#[cfg(test)]
fn log2_approx(x: f64) -> f64 {
    let (e, t, q) = log2_parts(x);
    e + t * q
}

/// `2^x` to about 3e-9 relative for `|x| <= 1000` (branch-free): `x = n + f`
/// with `n` the nearest integer (the `1.5 · 2^52` trick, `|f| <= 1/2`), a
/// degree-6 polynomial fit to `2^f` at Chebyshev nodes, and `2^n` put in the
/// exponent bits. `x = ±inf` gives `inf` / `0` through the fallback.
#[inline(always)]
fn exp2_approx(x: f64) -> f64 {
    if x.is_nan() || x.abs() > 1000.0 {
        return x.exp2();
    }
    exp2_poly(x)
}

/// [`exp2_approx`] without the fallback: only for `|x| <= 1000`.
#[inline(always)]
fn exp2_poly(x: f64) -> f64 {
    const TOINT: f64 = 1.5 / f64::EPSILON;
    const P: [f64; 7] = [
        1.0,
        0.693_147_206_702_832_1,
        0.240_226_509_222_888_27,
        0.055_503_272_266_709_44,
        0.009_618_056_678_526_09,
        0.001_340_042_817_741_915_3,
        0.000_154_614_446_964_617_2,
    ];
    let tn = x + TOINT;
    let n = tn - TOINT;
    let f = x - n;
    let f2 = f * f;
    let f4 = f2 * f2;
    let p = ((P[0] + P[1] * f) + (P[2] + P[3] * f) * f2) + ((P[4] + P[5] * f) + P[6] * f2) * f4;
    // The low bits of tn's mantissa are n (two's complement): 2^n from them.
    let scale = f64::from_bits(tn.to_bits().wrapping_add(1023) << 52);
    p * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log2_approx_error() {
        let mut worst: f64 = 0.0;
        let mut x = f64::MIN_POSITIVE;
        while x < 1e300 {
            for j in 0..64 {
                let y = x * (1.0 + j as f64 / 64.0);
                worst = worst.max((log2_approx(y) - y.log2()).abs());
            }
            x *= 1.37;
        }
        for &y in &[1.0, 2.0, 0.5, 1e-300, f64::MAX, f64::MIN_POSITIVE] {
            worst = worst.max((log2_approx(y) - y.log2()).abs());
        }
        assert_eq!(log2_approx(1.0), 0.0);
        assert_eq!(log2_approx(0.25), -2.0);
        assert!(worst < 1.2e-7, "worst {worst:e}");
    }

    #[test]
    fn exp2_approx_error() {
        let mut worst: f64 = 0.0;
        for i in -1_000_000..=1_000_000 {
            let x = i as f64 * 1e-3;
            worst = worst.max((exp2_approx(x) / x.exp2() - 1.0).abs());
        }
        assert!(worst < 3e-9, "worst {worst:e}");
        assert_eq!(exp2_approx(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp2_approx(f64::NEG_INFINITY), 0.0);
        assert!(exp2_approx(f64::NAN).is_nan());
    }

    /// The ratio agrees with the direct formula (sqrt, powf, divisions) to
    /// 1e-8 relative with DOPRI5's constants.
    #[test]
    fn ratio_matches_direct_formula() {
        let (safety, fac_min, fac_max, beta) = (0.9, 0.2, 10.0, 0.04);
        let expo1 = 0.2 - 0.75 * beta;
        let mut worst: f64 = 0.0;
        let mut err_prev: f64 = 1e-4;
        let mut c = PiController::new(5);
        let mut err: f64 = 1e-12;
        while err < 1e3 {
            let direct = if err <= 1.0 {
                (safety * err_prev.powf(beta) / err.powf(expo1)).clamp(fac_min, fac_max)
            } else {
                (safety / err.powf(expo1)).max(fac_min)
            };
            let got = match c.decide(err, 1.0) {
                StepDecision::Accept { next_h } => next_h,
                StepDecision::Reject { retry_h } => retry_h,
            };
            worst = worst.max((got / direct - 1.0).abs());
            if err <= 1.0 {
                err_prev = err.max(1e-4);
            }
            // Accept and reject in turn would make the no-growth rule apply;
            // keep the history simple: reset after each rejection.
            if err > 1.0 {
                c.reset();
                err_prev = 1e-4;
            }
            err *= 1.013;
        }
        assert!(worst < 1e-8, "worst {worst:e}");
    }

    /// Every lane of `PiLanes` decides bit for bit what a scalar controller
    /// fed the same attempts decides, the rare paths included.
    #[test]
    fn lanes_match_scalar() {
        const L: usize = 8;
        let base = PiController::new(5);
        let mut lanes = PiLanes::<L>::new(base);
        let mut scalar = [base; L];
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let specials = [
            0.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            1.0,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
            1e-300,
            1e300,
        ];
        for round in 0..20_000 {
            let mut err2 = [0.0; L];
            let mut h = [0.0; L];
            let mut live = [false; L];
            for i in 0..L {
                let r = rand();
                err2[i] = if r % 97 == 0 {
                    specials[(r >> 8) as usize % specials.len()]
                } else {
                    // log-uniform in about [1e-30, 1e10]
                    2f64.powf(((r >> 11) as f64 / (1u64 << 53) as f64) * 133.0 - 100.0)
                };
                h[i] = 1e-3 * (1.0 + (rand() >> 40) as f64 / (1u64 << 24) as f64);
                live[i] = rand() % 8 != 0;
            }
            if round % 1000 == 999 {
                lanes.reset_lane(round % L);
                scalar[round % L].reset();
            }
            let (acc, hn) = lanes.decide_squared(&err2, &h, &live);
            for i in 0..L {
                if !live[i] {
                    continue;
                }
                let (a, x) = match scalar[i].decide_squared(err2[i], h[i]) {
                    StepDecision::Accept { next_h } => (true, next_h),
                    StepDecision::Reject { retry_h } => (false, retry_h),
                };
                assert_eq!(acc[i], a, "lane {i}, err2 {:e}", err2[i]);
                assert_eq!(hn[i].to_bits(), x.to_bits(), "lane {i}, err2 {:e}", err2[i]);
                assert_eq!(lanes.lane(i), scalar[i]);
            }
        }
    }
}
