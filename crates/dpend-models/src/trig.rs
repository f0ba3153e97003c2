//! `sin` and `cos` of one angle together, with one shared range reduction.
//!
//! The right-hand side of the pendulum needs `sin θ` and `cos θ` of both
//! angles, and inside an integrator step the evaluations form one long
//! dependency chain, so what counts is the *latency* of these four values.
//! [`sin_cos2`] computes both pairs at once: one Cody–Waite reduction modulo
//! π/2 (two 33-bit parts of π/2 and a tail, as in fdlibm's `__rem_pio2`
//! medium case, carried out unconditionally so the two angles run side by
//! side), and fdlibm's `__kernel_sin` / `__kernel_cos` minimax polynomials
//! on `[−π/4, π/4]` with the reduction's tail carried into the kernels. The
//! code is arranged for a short critical path: the reduced argument's main
//! part is ready after one subtraction (the rounding errors go into the
//! tail), the polynomials are evaluated in a nested Estrin scheme (in `z`
//! and `z²`, no `z⁴`), the quadrant is applied with a select and sign bits
//! rather than branches, and where the target has FMA the multiply-adds are
//! fused. The same code is the inner loop of `dpend-ensemble`'s vector
//! lanes, which are bound by the multiply/FMA pipes rather than by latency,
//! so it also counts multiplies: 22 multiplies or FMAs per `(sin, cos)`
//! pair (fdlibm's groupings in Estrin form take 24). The result is within
//! 1 ulp of the exact value (tested against the platform's libm on millions
//! of arguments, including neighbours of multiples of π/2). Arguments
//! beyond `2^19 π` (and NaN or infinities) fall back to `f64::sin_cos`.
//!
//! Measured against std's `sin_cos` (glibc) and the `libm` crate in
//! `docs/performance.md` and the crate's benchmark `problem_s`.

// The constants are fdlibm's, quoted digit for digit.
#![allow(clippy::excessive_precision, clippy::approx_constant)]

const TOINT: f64 = 1.5 / f64::EPSILON;
const INVPIO2: f64 = 6.366_197_723_675_813_824_33e-1;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0; // first 33 bits of π/2
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11; // next 33 bits
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21; // π/2 − PIO2_1 − PIO2_2
/// Largest |x| handled by the fast reduction (`n * PIO2_1` exact for |n| < 2^20).
pub const LIMIT: f64 = 823_549.6; // 2^19 π

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

use dpend_ode::arith::madd;

/// fdlibm `__kernel_sin(x, y, 1)` for `x + y` in `[−π/4, π/4]`, with its
/// polynomial: `sin(x + y) ≈ x + v P(z) + y (1 − z/2)` where `z = x²`,
/// `v = z x` and `P(z) = S1 + S2 z + … + S6 z⁵`. `P` is evaluated in a
/// nested Estrin scheme, and the small terms are summed by one FMA before
/// they meet `x` (fdlibm: `x − ((z (y/2 − v r) − y) − v S1)`, the same
/// terms grouped for a machine without FMA, one multiply more). Written as
/// `x − (v (−P) + (z/2 · y − y))`, the same value, so that `sin(−0) = −0`.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let v = z * x;
    let z2 = z * z;
    // −P(z): the coefficients negated (exactly), nested in z and z².
    let p = madd(
        z2,
        madd(z2, madd(z, -S6, -S5), madd(z, -S4, -S3)),
        madd(z, -S2, -S1),
    );
    // z/2 · y − y = −y (1 − z/2) (z/2 is shared with the cos kernel).
    x - madd(v, p, madd(0.5 * z, y, -y))
}

/// fdlibm `__kernel_cos(x, y)` for `x + y` in `[−π/4, π/4]`: the same
/// polynomial `z r(z) = z² p(z)`, `p` evaluated in the nested Estrin scheme
/// `(C1 + C2 z) + z² ((C3 + C4 z) + z² (C5 + C6 z))` (as short a critical
/// path as the plain Estrin scheme, without its `z⁴`).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let z2 = z * z;
    let p = madd(
        z2,
        madd(z2, madd(z, C6, C5), madd(z, C4, C3)),
        madd(z, C2, C1),
    );
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    // fdlibm: w + (((1 − w) − hz) + (z r − x y)); the part without p first.
    let t = madd(-x, y, (1.0 - w) - hz);
    w + madd(z2, p, t)
}

/// `(sin x, cos x)` for `|x| <= LIMIT`, branch-free (no range check, no
/// fallback: the caller guarantees `|x| <= LIMIT`). The lane-wise sin/cos of
/// `dpend-ensemble` calls it for every lane, so both paths round alike.
#[inline(always)]
pub fn sin_cos_reduced(x: f64) -> (f64, f64) {
    // n = round(x 2/π); its low bits are those of tn's mantissa.
    let tn = madd(x, INVPIO2, TOINT);
    let fn_ = tn - TOINT;
    let q = tn.to_bits();
    // y0 + y1 = x − n π/2 to about 2^-100 absolute (fdlibm's three-part
    // Cody–Waite reduction). fn_ · PIO2_1 and fn_ · PIO2_2 are exact (so
    // r0 is the same fused or not), and
    // the two small parts are summed first so that the main part y0, on
    // which the polynomials wait, is ready after one subtraction; the
    // rounding errors of both sums go into the tail y1.
    let r0 = madd(-fn_, PIO2_1, x);
    let w0 = fn_ * PIO2_2;
    let w1 = fn_ * PIO2_2T;
    let ww = w0 + w1;
    let ew = w1 - (ww - w0); // ww + ew = w0 + w1
    let y0 = r0 - ww;
    let y1 = ((r0 - y0) - ww) - ew;
    let s = kernel_sin(y0, y1);
    let c = kernel_cos(y0, y1);
    // Quadrant q: (sin, cos) of x = (s, c), (c, −s), (−s, −c), (−c, s):
    // a select on q's low bit (a blend in vector code, no branch) and the
    // sign bits from bits 1 of q and of q + 1 (bit 1 of q + 1 is bit 1 of
    // q xor bit 0: two shifts and one xor, where q + 1 took an add and an
    // and more).
    let u = q << 63; // q's low bit, at the sign
    let sign_a = (q << 62) & (1 << 63); // bit 1 of q
    let sign_b = sign_a ^ u; // bit 1 of q + 1 = bit 1 of q xor bit 0
    let odd = (u as i64) < 0;
    let a = if odd { c } else { s };
    let b = if odd { s } else { c };
    (
        f64::from_bits(a.to_bits() ^ sign_a),
        f64::from_bits(b.to_bits() ^ sign_b),
    )
}

/// `(sin x, cos x)`, within 1 ulp.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= LIMIT {
        sin_cos_reduced(x)
    } else {
        x.sin_cos()
    }
}

/// `([sin a, sin b], [cos a, cos b])`, both within 1 ulp; the two reductions
/// are independent, so they overlap (or share SIMD lanes).
#[inline(always)]
pub fn sin_cos2(a: f64, b: f64) -> ([f64; 2], [f64; 2]) {
    if a.abs() <= LIMIT && b.abs() <= LIMIT {
        let (sa, ca) = sin_cos_reduced(a);
        let (sb, cb) = sin_cos_reduced(b);
        ([sa, sb], [ca, cb])
    } else {
        let (sa, ca) = a.sin_cos();
        let (sb, cb) = b.sin_cos();
        ([sa, sb], [ca, cb])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        // Distance in units of the last place of b.
        if a == b {
            return 0.0;
        }
        let ulp = if b == 0.0 {
            f64::MIN_POSITIVE
        } else {
            let e = b.abs().log2().floor();
            2f64.powf(e - 52.0)
        };
        (a - b).abs() / ulp
    }

    /// Max error against the platform libm (glibc's sin/cos are correctly
    /// rounded in practice): a difference of at most 1 ulp.
    #[test]
    fn within_one_ulp_of_libm() {
        let mut x = 0.123_456_789_f64;
        let mut worst: f64 = 0.0;
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        for i in 0..2_000_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            x = match i % 4 {
                0 => (u - 0.5) * 20.0,
                1 => (u - 0.5) * 2000.0,
                2 => (u - 0.5) * 2.0 * LIMIT,
                _ => (u - 0.5) * 1e-3 + std::f64::consts::PI * ((i % 16) as f64 - 8.0),
            };
            let (s, c) = sin_cos(x);
            worst = worst.max(ulps(s, x.sin())).max(ulps(c, x.cos()));
        }
        assert!(worst <= 1.0, "worst error {worst} ulp (last x = {x})");
    }

    /// Arguments next to multiples of π/2 (where the reduction cancels), up
    /// to |k| = 2^16, and a few ulps either side.
    #[test]
    fn within_one_ulp_near_multiples_of_half_pi() {
        let mut worst: f64 = 0.0;
        for k in -65_536i64..=65_536 {
            let k = if k.abs() > 4096 { k * 7 } else { k };
            let x0 = k as f64 * std::f64::consts::FRAC_PI_2;
            let mut x = x0;
            for _ in 0..3 {
                x = f64::from_bits(x.to_bits().wrapping_sub(1));
            }
            for _ in 0..7 {
                if x.abs() <= LIMIT {
                    let (s, c) = sin_cos(x);
                    worst = worst.max(ulps(s, x.sin())).max(ulps(c, x.cos()));
                }
                x = f64::from_bits(x.to_bits().wrapping_add(1));
            }
        }
        assert!(worst <= 1.0, "worst error {worst} ulp");
    }

    #[test]
    fn exact_values_and_specials() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sin_cos(1e-300), (1e-300, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(1e10);
        assert_eq!((s, c), 1e10f64.sin_cos());
        let ([s1, s2], [c1, c2]) = sin_cos2(1.0, 1e9);
        assert_eq!((s1, c1), sin_cos(1.0));
        assert_eq!((s2, c2), 1e9f64.sin_cos());
    }
}
