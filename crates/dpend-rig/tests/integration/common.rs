//! What the tests share: the rig's equations as the issue's block writes
//! them (relative coordinates), and a seeded generator.

use dpend_models::RigParams;

/// SplitMix64: a small seeded generator (Steele, Lea & Flood 2014).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.unit();
        let v = self.unit();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The rig's model term for term as the issue gives it:
///
/// ```text
/// M00 = I1 + I2 + m2 l1² + 2 m2 l1 r2 cos q2 + gr² Ir + Ir
/// M01 = M10 = I2 + m2 l1 r2 cos q2 − gr Ir,      M11 = I2 + gr² Ir
/// C   = [[−2 m2 l1 r2 sin q2 q̇2, −m2 l1 r2 sin q2 q̇2], [m2 l1 r2 sin q2 q̇1, 0]]
/// G0  = −m1 g r1 sin q1 − m2 g (l1 sin q1 + r2 sin(q1 + q2)),   G1 = −m2 g r2 sin(q1 + q2)
/// F_i = b_i q̇_i + cf_i atan(100 q̇_i)
/// M q̈ = τ − C q̇ + G − F,   τ clipped to ±tl_i
/// ```
///
/// Returns `q̈` and, per component, the size of the terms that make it
/// (`|M⁻¹| (|τ| + |C| |q̇| + |G| + |F|)`), the scale of its rounding error.
pub fn rig_qdd(p: &RigParams, q: [f64; 2], qd: [f64; 2], tau: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let RigParams {
        m1,
        m2,
        l1,
        r1,
        r2,
        i1,
        i2,
        ir,
        gr,
        b1,
        b2,
        cf1,
        cf2,
        tl1,
        tl2,
        g,
        ..
    } = *p;
    let (q1, q2) = (q[0], q[1]);
    let (v1, v2) = (qd[0], qd[1]);
    let m00 = i1 + i2 + m2 * l1 * l1 + 2.0 * m2 * l1 * r2 * q2.cos() + gr * gr * ir + ir;
    let m01 = i2 + m2 * l1 * r2 * q2.cos() - gr * ir;
    let m11 = i2 + gr * gr * ir;
    let s = m2 * l1 * r2 * q2.sin();
    let c = [[-2.0 * s * v2, -s * v2], [s * v1, 0.0]];
    let gv = [
        -m1 * g * r1 * q1.sin() - m2 * g * (l1 * q1.sin() + r2 * (q1 + q2).sin()),
        -m2 * g * r2 * (q1 + q2).sin(),
    ];
    let f = [
        b1 * v1 + cf1 * (100.0 * v1).atan(),
        b2 * v2 + cf2 * (100.0 * v2).atan(),
    ];
    let u = [tau[0].clamp(-tl1, tl1), tau[1].clamp(-tl2, tl2)];
    let rhs = [
        u[0] - (c[0][0] * v1 + c[0][1] * v2) + gv[0] - f[0],
        u[1] - (c[1][0] * v1 + c[1][1] * v2) + gv[1] - f[1],
    ];
    let det = m00 * m11 - m01 * m01;
    let inv = [[m11 / det, -m01 / det], [-m01 / det, m00 / det]];
    let size = [
        u[0].abs() + c[0][0].abs() * v1.abs() + c[0][1].abs() * v2.abs() + gv[0].abs() + f[0].abs(),
        u[1].abs() + c[1][0].abs() * v1.abs() + gv[1].abs() + f[1].abs(),
    ];
    (
        [
            inv[0][0] * rhs[0] + inv[0][1] * rhs[1],
            inv[1][0] * rhs[0] + inv[1][1] * rhs[1],
        ],
        [
            inv[0][0].abs() * size[0] + inv[0][1].abs() * size[1],
            inv[1][0].abs() * size[0] + inv[1][1].abs() * size[1],
        ],
    )
}

/// The rig's energy in its own coordinates: `½ q̇ᵀ M(q2) q̇` (M of the block
/// above) plus `−m1 g r1 cos q1 − m2 g (l1 cos q1 + r2 cos(q1 + q2))`.
pub fn rig_energy(p: &RigParams, q: [f64; 2], qd: [f64; 2]) -> f64 {
    let c = (p.m2 * p.l1 * p.r2) * q[1].cos();
    let m00 = p.i1 + p.i2 + p.m2 * p.l1 * p.l1 + 2.0 * c + p.gr * p.gr * p.ir + p.ir;
    let m01 = p.i2 + c - p.gr * p.ir;
    let m11 = p.i2 + p.gr * p.gr * p.ir;
    let t = 0.5 * (m00 * qd[0] * qd[0] + 2.0 * m01 * qd[0] * qd[1] + m11 * qd[1] * qd[1]);
    let v = -p.m1 * p.g * p.r1 * q[0].cos()
        - p.m2 * p.g * (p.l1 * q[0].cos() + p.r2 * (q[0] + q[1]).cos());
    t + v
}
