//! Uniform output times `t0 + k·dt`, exact to the decimal step.
//!
//! `k as f64 * dt` rounds twice (once when `dt = 0.01` is stored, once in
//! the product), so the 2499th sample of `dt = 0.01` lands on
//! `24.990000000000002`. A [`Grid`] reads `dt` as the shortest decimal that
//! round-trips to it (`0.01` = 1 / 10²) and computes `k·dt` as the single,
//! correctly rounded division `(k·1) / 10²`: the double nearest the exact
//! decimal time, which prints as `24.99`. Steps with no short decimal form
//! (or grids beyond 2⁵³ ticks) fall back to `k as f64 * dt`.

/// The times `t0 + dir·k·dt`, `k = 0, 1, 2, …`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    t0: f64,
    dir: f64,
    dt: f64,
    /// `dt = num / den` exactly in decimal, both exact in `f64`.
    decimal: Option<(u64, f64)>,
}

/// Largest integer every smaller one of which is exact in `f64`.
const EXACT: u64 = 1 << 53;

/// `dt` as `(m, 10^e)` with `dt`'s shortest decimal `m · 10^-e`, when `m`
/// and `10^e` are exact doubles (`m < 2^53`, `0 <= e <= 22`).
fn decimal_of(dt: f64) -> Option<(u64, f64)> {
    if !(dt.is_finite() && dt > 0.0) {
        return None;
    }
    // `{:e}` is the shortest round-trip form: "1e-2", "2.5e-3", "1.25e1".
    let text = format!("{dt:e}");
    let (mantissa, exp) = text.split_once('e')?;
    let exp: i32 = exp.parse().ok()?;
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{int}{frac}");
    let mut m: u64 = digits.parse().ok()?;
    // dt = m · 10^(exp − frac digits)
    let mut e = i32::try_from(frac.len()).ok()? - exp;
    while e < 0 {
        m = m.checked_mul(10)?;
        e += 1;
    }
    if m >= EXACT || e > 22 {
        return None;
    }
    Some((m, 10f64.powi(e)))
}

impl Grid {
    /// The grid from `t0` with spacing `dt` (> 0) in the direction `dir`
    /// (+1 or −1).
    pub fn new(t0: f64, dt: f64, dir: f64) -> Self {
        Grid {
            t0,
            dir,
            dt,
            decimal: decimal_of(dt),
        }
    }

    /// The `k`-th time.
    pub fn at(&self, k: u64) -> f64 {
        let offset = match self.decimal {
            Some((m, den)) => match k.checked_mul(m) {
                Some(km) if km < EXACT => km as f64 / den,
                _ => k as f64 * self.dt,
            },
            None => k as f64 * self.dt,
        };
        self.t0 + self.dir * offset
    }
}

#[cfg(test)]
mod tests {
    use super::Grid;

    #[test]
    fn decimal_steps_give_the_decimal_times() {
        let g = Grid::new(0.0, 0.01, 1.0);
        assert_eq!(g.at(2499), 24.99);
        assert_eq!(g.at(2499).to_string(), "24.99");
        // The naive product is one ulp off here.
        assert_ne!(2499.0 * 0.01, 24.99);
        let g = Grid::new(0.0, 0.1, 1.0);
        for k in 0..10_000u64 {
            // Every time is the double nearest the decimal k/10.
            let want: f64 = format!("{}.{}", k / 10, k % 10).parse().expect("decimal");
            assert_eq!(g.at(k), want, "k = {k}");
        }
        let g = Grid::new(0.0, 2.5e-3, -1.0);
        assert_eq!(g.at(3), -0.0075);
        let g = Grid::new(0.0, 100.0, 1.0);
        assert_eq!(g.at(7), 700.0);
    }

    #[test]
    fn other_steps_fall_back_to_the_product() {
        let dt = std::f64::consts::PI / 7.0;
        let g = Grid::new(1.0, dt, 1.0);
        assert_eq!(g.at(5), 1.0 + 5.0 * dt);
        let g = Grid::new(0.0, 1e-30, 1.0);
        assert_eq!(g.at(3), 3.0 * 1e-30);
        // Past 2^53 ticks the product is used too.
        let g = Grid::new(0.0, 0.5, 1.0);
        assert_eq!(g.at(1 << 60), (1u64 << 60) as f64 * 0.5);
    }
}
