//! Numbers as labels, as a physics report prints them: a real minus sign
//! (U+2212), never "−0.0", a decimal point, the same number of decimals on
//! every tick of an axis, and powers of ten as 10⁻³ (superscript digits),
//! never `1e-3`.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use std::ops::Range;

/// The minus sign (U+2212), not the hyphen.
pub(crate) const MINUS: char = '\u{2212}';

const SUPERSCRIPT: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// `inf`, `−inf`, `NaN`.
fn non_finite(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v > 0.0 {
        "∞".into()
    } else {
        format!("{MINUS}∞")
    }
}

/// `v` with `decimals` decimals; a value that rounds to zero is `0` (with
/// its decimals), never `−0`.
pub(crate) fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return non_finite(v);
    }
    let s = format!("{:.*}", decimals, v.abs());
    if v < 0.0 && s.bytes().any(|b| (b'1'..=b'9').contains(&b)) {
        format!("{MINUS}{s}")
    } else {
        s
    }
}

/// The integer `n` in superscript digits (`−3` → `⁻³`).
pub(crate) fn superscript(n: i32) -> String {
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().bytes() {
        s.push(SUPERSCRIPT[(c - b'0') as usize]);
    }
    s
}

/// `10ᵏ`.
pub(crate) fn ten_to(k: i32) -> String {
    format!("10{}", superscript(k))
}

/// `(mantissa, exponent)` of `|v|` > 0 with the mantissa rounded to `sig`
/// significant digits, in [1, 10).
fn split(v: f64, sig: usize) -> (f64, i32) {
    let a = v.abs();
    let mut e = a.log10().floor() as i32;
    let dec = sig.saturating_sub(1) as i32;
    let mut m = ((a / 10f64.powi(e)) * 10f64.powi(dec)).round() / 10f64.powi(dec);
    if m >= 10.0 {
        m /= 10.0;
        e += 1;
    }
    (m, e)
}

/// Scientific notation with `sig` significant digits: `1.8×10⁻⁹`,
/// `−2.50×10⁴`; `0` for zero, no `×10⁰`.
pub(crate) fn sci(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return non_finite(v);
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    let (m, e) = split(v, sig);
    let sign = if v < 0.0 {
        MINUS.to_string()
    } else {
        String::new()
    };
    let m = format!("{:.*}", sig - 1, m);
    if e == 0 {
        format!("{sign}{m}")
    } else {
        format!("{sign}{m}×{}", ten_to(e))
    }
}

/// The tick label of a logarithmic axis: `10⁻³` for a power of ten,
/// `2×10⁻³` (two significant digits at most) otherwise.
pub(crate) fn power_label(v: f64) -> String {
    if !v.is_finite() {
        return non_finite(v);
    }
    if v == 0.0 {
        return "0".into();
    }
    let (m, e) = split(v, 2);
    let sign = if v < 0.0 {
        MINUS.to_string()
    } else {
        String::new()
    };
    if (m - 1.0).abs() < 1e-9 {
        format!("{sign}{}", ten_to(e))
    } else {
        let m = trim(&format!("{m:.1}"));
        format!("{sign}{m}×{}", ten_to(e))
    }
}

/// Drop trailing zeros after a decimal point (and the point itself).
fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// A number in running text: plain with `sig` significant digits for
/// magnitudes in [10⁻³, 10⁵), scientific (`1.8×10⁻⁹`) otherwise.
pub(crate) fn num(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return non_finite(v);
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        return sci(v, sig);
    }
    let dec = (sig as i32 - 1 - mag).max(0) as usize;
    fixed(v, dec)
}

/// [`num`] without trailing zeros: `0.5`, not `0.500`.
pub(crate) fn short(v: f64, sig: usize) -> String {
    let s = num(v, sig);
    if s.contains('×') {
        s
    } else {
        trim(&s)
    }
}

/// Text with the hyphens that stand for a minus (a hyphen before a digit,
/// not after a letter or digit: `E = -10 J`, `(-3, 2)`) written as minus
/// signs; hyphens in words and flags (`--preset paper-rods`, `x-2`) stay.
pub(crate) fn typeset_minus(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 8);
    let mut prev: Option<char> = None;
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        let before_digit = chars
            .peek()
            .is_some_and(|n| n.is_ascii_digit() || *n == '.');
        let after_word = prev.is_some_and(|p| p.is_alphanumeric() || p == '-' || p == '_');
        if c == '-' && before_digit && !after_word {
            out.push(MINUS);
        } else {
            out.push(c);
        }
        prev = Some(c);
    }
    out
}

/// Text as a report prints it: [`typeset_minus`], and numbers in
/// e-notation written with powers of ten (`1e-6` → `10⁻⁶`, `2.5e3` →
/// `2.5×10³`; a number is digits with an optional fraction, not part of a
/// word).
pub(crate) fn typeset(s: &str) -> String {
    let c: Vec<char> = s.chars().collect();
    let mut out = String::with_capacity(s.len() + 8);
    let mut i = 0;
    let word = |ch: char| ch.is_alphanumeric() || ch == '_' || ch == '.';
    while i < c.len() {
        let starts = c[i].is_ascii_digit() && (i == 0 || !word(c[i - 1]));
        if starts {
            // Mantissa.
            let mut j = i;
            while j < c.len() && c[j].is_ascii_digit() {
                j += 1;
            }
            if j + 1 < c.len() && c[j] == '.' && c[j + 1].is_ascii_digit() {
                j += 1;
                while j < c.len() && c[j].is_ascii_digit() {
                    j += 1;
                }
            }
            // Exponent.
            if j < c.len() && (c[j] == 'e' || c[j] == 'E') {
                let mut k = j + 1;
                let neg = k < c.len() && c[k] == '-';
                if k < c.len() && (c[k] == '-' || c[k] == '+') {
                    k += 1;
                }
                let e0 = k;
                while k < c.len() && c[k].is_ascii_digit() {
                    k += 1;
                }
                if k > e0 && (k == c.len() || !word(c[k])) {
                    let m: String = c[i..j].iter().collect();
                    let e: String = c[e0..k].iter().collect();
                    if let Ok(e) = e.parse::<i32>() {
                        let e = if neg { -e } else { e };
                        if m.parse::<f64>() == Ok(1.0) {
                            out.push_str(&ten_to(e));
                        } else {
                            out.push_str(&format!("{m}×{}", ten_to(e)));
                        }
                        i = k;
                        continue;
                    }
                }
            }
            out.extend(&c[i..j]);
            i = j;
            continue;
        }
        out.push(c[i]);
        i += 1;
    }
    typeset_minus(&out)
}

/// The fewest decimals that write `step` exactly (to 10⁻⁶ of itself), at
/// most 12.
fn decimals_of(step: f64) -> usize {
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    (0..=12)
        .find(|&d| {
            let s = step * 10f64.powi(d as i32);
            (s - s.round()).abs() <= 1e-6 * s
        })
        .unwrap_or(12)
}

/// The tick labels of a linear axis: the ticks plotters places on `range`
/// for at most `n` labels, all written with the decimals their spacing
/// needs (`0.0 0.5 1.0`, `0 10 20`); scientific when the ticks are tiny or
/// huge (spacing below 10⁻⁴, or values of 10⁶ and more).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Linear {
    decimals: usize,
    /// The spacing of the ticks (a tick this much closer to 0 than a
    /// millionth of it is 0: plotters' ticks carry rounding noise).
    step: f64,
    /// Significant digits, when the labels are scientific.
    sci: Option<usize>,
}

impl Linear {
    /// The labels of an axis over `range` with at most `n` ticks.
    pub(crate) fn new(range: Range<f64>, n: usize) -> Self {
        let ticks = if range.start.is_finite() && range.end.is_finite() && n > 0 {
            RangedCoordf64::from(range).key_points(n)
        } else {
            Vec::new()
        };
        let step = ticks
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let big = ticks.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let step = if step.is_finite() {
            step
        } else {
            // One tick or none: as many decimals as the value needs.
            ticks.first().map_or(1.0, |v| {
                if *v == 0.0 {
                    1.0
                } else {
                    10f64.powi(v.abs().log10().floor() as i32 - 2)
                }
            })
        };
        if step < 1e-4 || big >= 1e6 {
            // Significant digits that tell neighbouring ticks apart.
            let e_big = if big > 0.0 { big.log10().floor() } else { 0.0 };
            let e_step = step.log10().floor();
            let sig = ((e_big - e_step) as i64 + 1).clamp(1, 12) as usize;
            let sig = sig + usize::from(decimals_of(step / 10f64.powf(e_step)) > 0);
            return Self {
                decimals: 0,
                step,
                sci: Some(sig),
            };
        }
        Self {
            decimals: decimals_of(step),
            step,
            sci: None,
        }
    }

    /// The label of the tick at `v`.
    pub(crate) fn label(&self, v: &f64) -> String {
        let v = if v.abs() < 1e-6 * self.step { &0.0 } else { v };
        match self.sci {
            Some(sig) => {
                // Trailing zeros of the mantissa carry nothing here.
                let s = sci(*v, sig);
                match s.split_once('×') {
                    Some((m, e)) => format!("{}×{e}", trim(m)),
                    None => trim(&s),
                }
            }
            None => fixed(*v, self.decimals),
        }
    }
}

/// The tick label of a logarithmic axis (see [`power_label`]).
pub(crate) fn log_label(v: &f64) -> String {
    power_label(*v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minus_sign_and_no_negative_zero() {
        assert_eq!(fixed(-1.5, 1), "−1.5");
        assert_eq!(fixed(1.5, 1), "1.5");
        assert_eq!(fixed(-0.0, 1), "0.0");
        assert_eq!(fixed(-0.004, 2), "0.00");
        assert_eq!(fixed(-1e-17, 1), "0.0");
        assert_eq!(fixed(-0.006, 2), "−0.01");
        assert!(!fixed(-2.0, 0).contains('-'), "a hyphen is not a minus");
        assert_eq!(num(-0.0, 3), "0");
        assert_eq!(num(-12.345, 3), "−12.3");
        assert_eq!(short(0.5, 3), "0.5");
        assert_eq!(short(9.2, 3), "9.2");
        assert_eq!(short(120.0, 3), "120");
    }

    #[test]
    fn hyphens_before_numbers_become_minus_signs() {
        assert_eq!(
            typeset_minus("Poincaré map at E = -10 J (--preset problem-s)"),
            "Poincaré map at E = −10 J (--preset problem-s)"
        );
        assert_eq!(typeset_minus("(-3, -0.5) x-2 a--1"), "(−3, −0.5) x-2 a--1");
        assert_eq!(typeset_minus("-1"), "−1");
    }

    #[test]
    fn e_notation_in_text_becomes_powers_of_ten() {
        assert_eq!(
            typeset("20 pendulums, θ1 1e-6 rad apart"),
            "20 pendulums, θ1 10⁻⁶ rad apart"
        );
        assert_eq!(typeset("d0 = 2.5e-3, n = 1E6"), "d0 = 2.5×10⁻³, n = 10⁶");
        assert_eq!(typeset("E = -1.5e2 J"), "E = −1.5×10² J");
        // Not numbers: words, hex-like names, a bare e.
        for s in ["rk45e1", "paper-ode45", "1e", "x1e-3", "12 eggs", "3e-x"] {
            assert_eq!(typeset(s), s);
        }
    }

    #[test]
    fn superscript_exponents() {
        assert_eq!(superscript(-3), "⁻³");
        assert_eq!(superscript(12), "¹²");
        assert_eq!(superscript(0), "⁰");
        assert_eq!(power_label(1e-3), "10⁻³");
        assert_eq!(power_label(1.0), "10⁰");
        assert_eq!(power_label(1e15), "10¹⁵");
        assert_eq!(power_label(2e-3), "2×10⁻³");
        assert_eq!(power_label(0.99999999999e-5), "10⁻⁵");
        assert_eq!(sci(1.8e-9, 2), "1.8×10⁻⁹");
        assert_eq!(sci(-2.5e4, 3), "−2.50×10⁴");
        assert_eq!(sci(9.96e-3, 2), "1.0×10⁻²");
        assert_eq!(sci(3.0, 2), "3.0");
        assert_eq!(num(1.234e-7, 2), "1.2×10⁻⁷");
        for s in [power_label(1e-7), sci(1e-7, 2), num(1e-7, 2)] {
            assert!(!s.contains('e'), "{s}");
        }
    }

    /// The labels of the ticks plotters puts on `range`.
    fn labels(range: Range<f64>, n: usize) -> Vec<String> {
        let l = Linear::new(range.clone(), n);
        RangedCoordf64::from(range)
            .key_points(n)
            .iter()
            .map(|v| l.label(v))
            .collect()
    }

    #[test]
    fn one_number_of_decimals_per_axis() {
        assert_eq!(labels(-1.1..1.1, 6), ["−1.0", "−0.5", "0.0", "0.5", "1.0"]);
        assert_eq!(labels(0.0..25.0, 7), ["0", "5", "10", "15", "20", "25"]);
        assert_eq!(
            labels(-0.35..0.35, 7),
            ["−0.3", "−0.2", "−0.1", "0.0", "0.1", "0.2", "0.3"]
        );
        assert_eq!(
            labels(0.0..1.0, 6),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        let l = labels(-2.5e-6..2.5e-6, 6);
        assert_eq!(l, ["−2×10⁻⁶", "−1×10⁻⁶", "0", "1×10⁻⁶", "2×10⁻⁶"]);
        let l = labels(0.0..3e6, 4);
        assert_eq!(l, ["0", "1×10⁶", "2×10⁶", "3×10⁶"]);
        // Never a hyphen, never −0.
        for r in [-3.2..3.2, -41.0..2.0, -1e-3..1e-3, -17.0..-3.0] {
            for s in labels(r, 7) {
                let negative_zero =
                    s.starts_with(MINUS) && !s.chars().any(|c| ('1'..='9').contains(&c));
                assert!(!s.contains('-') && !negative_zero, "{s}");
            }
        }
    }
}
