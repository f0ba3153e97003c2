//! Numbers in messages: compact, and exact.

use std::fmt;

/// A number as a message shows it: the shortest text that reads back to the
/// same value, in scientific notation when it is very large or very small
/// (`1e-300`, not a 300-digit decimal; `2.5`, `0.001`, `1e20`).
#[derive(Debug, Clone, Copy)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-4..1e16).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Num;

    #[test]
    fn numbers_are_compact_and_round_trip() {
        for (v, s) in [
            (1e-300, "1e-300"),
            (1e300, "1e300"),
            (-2.5e-7, "-2.5e-7"),
            (0.001, "0.001"),
            (2.5, "2.5"),
            (0.0, "0"),
            (-0.0, "-0"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
            (123456.0, "123456"),
        ] {
            assert_eq!(Num(v).to_string(), s);
        }
        for v in [
            1e-300,
            0.1 + 0.2,
            1.0 / 3.0,
            6.02e23,
            f64::MIN_POSITIVE,
            f64::MAX,
        ] {
            let back: f64 = Num(v).to_string().parse().expect("reads back");
            assert_eq!(back, v);
            assert!(Num(v).to_string().len() <= 24);
        }
    }
}
