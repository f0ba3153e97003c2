//! DOP853: Dormand & Prince's explicit Runge–Kutta method of order 8 with
//! Hairer's combined 5th/3rd-order error estimate and a 7th-order continuous
//! extension.
//!
//! *Order:* 8; *stages:* 12 with FSAL (12 evaluations per step); *error
//! estimate:* `err5² / sqrt(err5² + 0.01 err3²)` (Hairer's DOP853), which
//! behaves like an 8th-order estimate; *dense output:* order 7, from 3 extra
//! stages computed only when the interpolant is first used in a step.
//!
//! *Coefficients:* P. J. Prince, J. R. Dormand, "High order embedded
//! Runge–Kutta formulae", J. Comput. Appl. Math. 7 (1981) 67–75; the error
//! estimator and the dense output are those of E. Hairer's code DOP853
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., §II.10), given here
//! to 30 digits as in that code.
//!
//! *Controller defaults* (DOP853's): safety 0.9, step ratio in [1/3, 6],
//! no PI memory (β = 0).

#![allow(clippy::excessive_precision, clippy::unreadable_literal)]

use crate::setup::{attempt_size, check_attempt};
use crate::{
    controller::{PiController, StepDecision},
    dopri5::Dopri5Options,
    error::OdeError,
    stats::Stats,
    stepper::{StepStatus, Stepper},
    system::{all_finite, System},
    tolerance::Tolerance,
};
use std::cell::{Cell, OnceCell};

/// The coefficients of DOP853.
#[allow(missing_docs)]
pub mod tableau {
    pub const ORDER: u32 = 8;
    pub const STAGES: usize = 12;

    /// Nodes c_i of the 12 stages and of the 3 dense-output stages.
    pub const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];

    /// The stage matrix, row i = stage i (rows 12..15: the FSAL stage's
    /// weights, i.e. b, and the three dense-output stages).
    pub const A: [[f64; 16]; 16] = {
        let mut a = [[0.0; 16]; 16];
        a[1][0] = 5.26001519587677318785587544488e-2;
        a[2][0] = 1.97250569845378994544595329183e-2;
        a[2][1] = 5.91751709536136983633785987549e-2;
        a[3][0] = 2.95875854768068491816892993775e-2;
        a[3][2] = 8.87627564304205475450678981324e-2;
        a[4][0] = 2.41365134159266685502369798665e-1;
        a[4][2] = -8.84549479328286085344864962717e-1;
        a[4][3] = 9.24834003261792003115737966543e-1;
        a[5][0] = 3.7037037037037037037037037037e-2;
        a[5][3] = 1.70828608729473871279604482173e-1;
        a[5][4] = 1.25467687566822425016691814123e-1;
        a[6][0] = 3.7109375e-2;
        a[6][3] = 1.70252211019544039314978060272e-1;
        a[6][4] = 6.02165389804559606850219397283e-2;
        a[6][5] = -1.7578125e-2;
        a[7][0] = 3.70920001185047927108779319836e-2;
        a[7][3] = 1.70383925712239993810214054705e-1;
        a[7][4] = 1.07262030446373284651809199168e-1;
        a[7][5] = -1.53194377486244017527936158236e-2;
        a[7][6] = 8.27378916381402288758473766002e-3;
        a[8][0] = 6.24110958716075717114429577812e-1;
        a[8][3] = -3.36089262944694129406857109825;
        a[8][4] = -8.68219346841726006818189891453e-1;
        a[8][5] = 2.75920996994467083049415600797e1;
        a[8][6] = 2.01540675504778934086186788979e1;
        a[8][7] = -4.34898841810699588477366255144e1;
        a[9][0] = 4.77662536438264365890433908527e-1;
        a[9][3] = -2.48811461997166764192642586468;
        a[9][4] = -5.90290826836842996371446475743e-1;
        a[9][5] = 2.12300514481811942347288949897e1;
        a[9][6] = 1.52792336328824235832596922938e1;
        a[9][7] = -3.32882109689848629194453265587e1;
        a[9][8] = -2.03312017085086261358222928593e-2;
        a[10][0] = -9.3714243008598732571704021658e-1;
        a[10][3] = 5.18637242884406370830023853209;
        a[10][4] = 1.09143734899672957818500254654;
        a[10][5] = -8.14978701074692612513997267357;
        a[10][6] = -1.85200656599969598641566180701e1;
        a[10][7] = 2.27394870993505042818970056734e1;
        a[10][8] = 2.49360555267965238987089396762;
        a[10][9] = -3.0467644718982195003823669022;
        a[11][0] = 2.27331014751653820792359768449;
        a[11][3] = -1.05344954667372501984066689879e1;
        a[11][4] = -2.00087205822486249909675718444;
        a[11][5] = -1.79589318631187989172765950534e1;
        a[11][6] = 2.79488845294199600508499808837e1;
        a[11][7] = -2.85899827713502369474065508674;
        a[11][8] = -8.87285693353062954433549289258;
        a[11][9] = 1.23605671757943030647266201528e1;
        a[11][10] = 6.43392746015763530355970484046e-1;
        a[12][0] = 5.42937341165687622380535766363e-2;
        a[12][5] = 4.45031289275240888144113950566;
        a[12][6] = 1.89151789931450038304281599044;
        a[12][7] = -5.8012039600105847814672114227;
        a[12][8] = 3.1116436695781989440891606237e-1;
        a[12][9] = -1.52160949662516078556178806805e-1;
        a[12][10] = 2.01365400804030348374776537501e-1;
        a[12][11] = 4.47106157277725905176885569043e-2;
        a[13][0] = 5.61675022830479523392909219681e-2;
        a[13][6] = 2.53500210216624811088794765333e-1;
        a[13][7] = -2.46239037470802489917441475441e-1;
        a[13][8] = -1.24191423263816360469010140626e-1;
        a[13][9] = 1.5329179827876569731206322685e-1;
        a[13][10] = 8.20105229563468988491666602057e-3;
        a[13][11] = 7.56789766054569976138603589584e-3;
        a[13][12] = -8.298e-3;
        a[14][0] = 3.18346481635021405060768473261e-2;
        a[14][5] = 2.83009096723667755288322961402e-2;
        a[14][6] = 5.35419883074385676223797384372e-2;
        a[14][7] = -5.49237485713909884646569340306e-2;
        a[14][10] = -1.08347328697249322858509316994e-4;
        a[14][11] = 3.82571090835658412954920192323e-4;
        a[14][12] = -3.40465008687404560802977114492e-4;
        a[14][13] = 1.41312443674632500278074618366e-1;
        a[15][0] = -4.28896301583791923408573538692e-1;
        a[15][5] = -4.69762141536116384314449447206;
        a[15][6] = 7.68342119606259904184240953878;
        a[15][7] = 4.06898981839711007970213554331;
        a[15][8] = 3.56727187455281109270669543021e-1;
        a[15][12] = -1.39902416515901462129418009734e-3;
        a[15][13] = 2.9475147891527723389556272149;
        a[15][14] = -9.15095847217987001081870187138;
        a
    };

    /// 8th-order weights (row 12 of A).
    pub const B: [f64; 12] = {
        let mut b = [0.0; 12];
        let mut i = 0;
        while i < 12 {
            b[i] = A[12][i];
            i += 1;
        }
        b
    };

    /// Weights of the 3rd-order estimate: b − (bhh1, 0, ..., bhh2, 0, 0, bhh3).
    pub const E3: [f64; 12] = {
        let mut e = B;
        e[0] -= 0.244094488188976377952755905512;
        e[8] -= 0.733846688281611857341361741547;
        e[11] -= 0.220588235294117647058823529412e-1;
        e
    };

    /// Weights of the 5th-order estimate.
    pub const E5: [f64; 12] = [
        0.1312004499419488073250102996e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.1225156446376204440720569753e1,
        -0.4957589496572501915214079952,
        0.1664377182454986536961530415e1,
        -0.3503288487499736816886487290,
        0.3341791187130174790297318841,
        0.8192320648511571246570742613e-1,
        -0.2235530786388629525884427845e-1,
    ];

    /// Dense output: the weights of the 4 upper coefficients over the 16 stages.
    pub const D: [[f64; 16]; 4] = [
        [
            -0.84289382761090128651353491142e1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.56671495351937776962531783590,
            -0.30689499459498916912797304727e1,
            0.23846676565120698287728149680e1,
            0.21170345824450282767155149946e1,
            -0.87139158377797299206789907490,
            0.22404374302607882758541771650e1,
            0.63157877876946881815570249290,
            -0.88990336451333310820698117400e-1,
            0.18148505520854727256656404962e2,
            -0.91946323924783554000451984436e1,
            -0.44360363875948939664310572000e1,
        ],
        [
            0.10427508642579134603413151009e2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.24228349177525818288430175319e3,
            0.16520045171727028198505394887e3,
            -0.37454675472269020279518312152e3,
            -0.22113666853125306036270938578e2,
            0.77334326684722638389603898808e1,
            -0.30674084731089398182061213626e2,
            -0.93321305264302278729567221706e1,
            0.15697238121770843886131091075e2,
            -0.31139403219565177677282850411e2,
            -0.93529243588444783865713862664e1,
            0.35816841486394083752465898540e2,
        ],
        [
            0.19985053242002433820987653617e2,
            0.0,
            0.0,
            0.0,
            0.0,
            -0.38703730874935176555105901742e3,
            -0.18917813819516756882830838328e3,
            0.52780815920542364900561016686e3,
            -0.11573902539959630126141871134e2,
            0.68812326946963000169666922661e1,
            -0.10006050966910838403183860980e1,
            0.77771377980534432092869265740,
            -0.27782057523535084065932004339e1,
            -0.60196695231264120758267380846e2,
            0.84320405506677161018159903784e2,
            0.11992291136182789328035130030e2,
        ],
        [
            -0.25693933462703749003312586129e2,
            0.0,
            0.0,
            0.0,
            0.0,
            -0.15418974869023643374053993627e3,
            -0.23152937917604549567536039109e3,
            0.35763911791061412378285349910e3,
            0.93405324183624310003907691704e2,
            -0.37458323136451633156875139351e2,
            0.10409964950896230045147246184e3,
            0.29840293426660503123344363579e2,
            -0.43533456590011143754432175058e2,
            0.96324553959188282948394950600e2,
            -0.39177261675615439165231486172e2,
            -0.14972683625798562581422125276e3,
        ],
    ];
}
use tableau::*;

/// `y + h Σ_j a_j k_j` over the first `m` stages.
#[inline(always)]
fn combine<const N: usize>(
    y: &[f64; N],
    h: f64,
    a: &[f64; 16],
    k: &[[f64; N]; 16],
    m: usize,
) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        let mut acc = 0.0;
        for j in 0..m {
            acc += a[j] * k[j][i];
        }
        out[i] += h * acc;
    }
    out
}

/// Default options at these tolerances (the controller is DOP853's, since
/// `controller` is left `None`).
pub fn default_options<const N: usize>(rtol: f64, atol: f64) -> Result<Dopri5Options<N>, OdeError> {
    Ok(Dopri5Options {
        tol: Tolerance::new(rtol, atol)?,
        ..Dopri5Options::default()
    })
}

fn controller() -> PiController {
    PiController::with(0.9, 1.0 / 3.0, 6.0, 0.0, ORDER).unwrap_or_else(|_| unreachable!())
}

/// The DOP853 integrator (see the module documentation).
///
/// It takes the same options as [`crate::Dopri5`]; with `opts.controller`
/// left `None` it uses DOP853's controller constants.
///
/// ```
/// use dpend_ode::{dop853, Dop853, Stepper};
/// // y' = -y, y(0) = 1.
/// let mut s = Dop853::new(|_t: f64, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 1.0,
///                         dop853::default_options(1e-13, 1e-13).unwrap()).unwrap();
/// while !s.finished() { s.step().unwrap(); }
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-14);
/// ```
#[derive(Debug, Clone)]
pub struct Dop853<S, const N: usize> {
    sys: S,
    t: f64,
    y: [f64; N],
    t_end: f64,
    dir: f64,
    h: f64,
    h_max: f64,
    fixed: bool,
    max_steps: u64,
    tol: Tolerance<N>,
    ctrl: PiController,
    stats: Stats,
    dense_evals: Cell<u64>,
    t_prev: f64,
    y_prev: [f64; N],
    h_last: f64,
    h_signed: f64,
    // Stages of the last accepted step: k[0..12], k[12] = f(t, y) (FSAL),
    // k[13..16] filled lazily for the dense output.
    k: [[f64; N]; 16],
    dense: OnceCell<[[f64; N]; 8]>,
}

impl<S: System<N>, const N: usize> Dop853<S, N> {
    /// Set up an integration from `(t0, y0)` to `t_end`.
    ///
    /// # Errors
    /// As [`crate::Dopri5::new`].
    pub fn new(
        sys: S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        opts: Dopri5Options<N>,
    ) -> Result<Self, OdeError> {
        let st = crate::setup::start(&sys, t0, &y0, t_end, &opts, ORDER)?;
        let ctrl = opts.controller.unwrap_or_else(controller);
        let mut k = [[0.0; N]; 16];
        k[12] = st.f0;
        Ok(Self {
            sys,
            t: t0,
            y: y0,
            t_end,
            dir: st.dir,
            h: st.h,
            h_max: st.h_max,
            fixed: st.fixed,
            max_steps: opts.max_steps,
            tol: opts.tol,
            ctrl,
            stats: st.stats,
            dense_evals: Cell::new(0),
            t_prev: t0,
            y_prev: y0,
            h_last: 0.0,
            h_signed: 0.0,
            k,
            dense: OnceCell::new(),
        })
    }

    fn dense_coefficients(&self) -> [[f64; N]; 8] {
        let (t, y, hs) = (self.t_prev, &self.y_prev, self.h_signed);
        let mut k = self.k;
        // k[12] is f at the step's end; the dense stages use the step's own
        // stage list with that as stage 13 (index 12).
        for s in 13..16 {
            k[s] = self.sys.rhs(t + C[s] * hs, &combine(y, hs, &A[s], &k, s));
        }
        self.dense_evals.set(self.dense_evals.get() + 3);
        let mut r = [[0.0; N]; 8];
        for i in 0..N {
            let ydiff = self.y[i] - y[i];
            let bspl = hs * k[0][i] - ydiff;
            r[0][i] = y[i];
            r[1][i] = ydiff;
            r[2][i] = bspl;
            r[3][i] = ydiff - hs * k[12][i] - bspl;
            for (d, row) in D.iter().enumerate() {
                let mut acc = 0.0;
                for j in 0..16 {
                    acc += row[j] * k[j][i];
                }
                r[4 + d][i] = hs * acc;
            }
        }
        r
    }
}

impl<S: System<N>, const N: usize> Stepper<N> for Dop853<S, N> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64; N] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn t_end(&self) -> f64 {
        self.t_end
    }
    fn stats(&self) -> Stats {
        Stats {
            n_eval: self.stats.n_eval + self.dense_evals.get(),
            ..self.stats
        }
    }

    fn proposed_step(&self) -> Option<f64> {
        (!self.fixed).then_some(self.h)
    }

    fn step(&mut self) -> Result<StepStatus, OdeError> {
        if self.finished() {
            return Ok(StepStatus::Finished);
        }
        crate::interrupt::check(self.t)?;
        let mut nonfinite = false;
        loop {
            let (h, last) =
                attempt_size(self.t, self.t_end, self.dir, self.h, self.h_max, self.fixed);
            check_attempt(self.t, h, self.stats.n_attempt(), self.max_steps, nonfinite)?;
            let hs = h * self.dir;
            let (t, y) = (self.t, self.y);
            let mut k = [[0.0; N]; 16];
            k[0] = self.k[12];
            for s in 1..STAGES {
                k[s] = self.sys.rhs(t + C[s] * hs, &combine(&y, hs, &A[s], &k, s));
            }
            let y_new = combine(&y, hs, &A[12], &k, STAGES);
            let t_new = if last { self.t_end } else { t + hs };
            let f_new = self.sys.rhs(t_new, &y_new);
            self.stats.n_eval += STAGES as u64;
            let finite = all_finite(&y_new) && all_finite(&f_new);
            let decision = if self.fixed {
                if !finite {
                    return Err(OdeError::NonFinite { t });
                }
                StepDecision::Accept { next_h: self.h }
            } else if !finite {
                nonfinite = true;
                self.ctrl.decide(f64::NAN, h)
            } else {
                let (mut e5, mut e3) = (0.0, 0.0);
                for i in 0..N {
                    let sk = self.tol.scale(i, y[i].abs().max(y_new[i].abs()));
                    let (mut a5, mut a3) = (0.0, 0.0);
                    for j in 0..STAGES {
                        a5 += E5[j] * k[j][i];
                        a3 += E3[j] * k[j][i];
                    }
                    e5 += (a5 / sk).powi(2);
                    e3 += (a3 / sk).powi(2);
                }
                let deno = e5 + 0.01 * e3;
                let deno = if deno > 0.0 { deno } else { 1.0 };
                let err = h * e5 / (N as f64 * deno).sqrt();
                self.ctrl.decide(err, h)
            };
            match decision {
                StepDecision::Accept { next_h } => {
                    k[12] = f_new;
                    self.k = k;
                    self.dense = OnceCell::new();
                    self.t_prev = t;
                    self.y_prev = y;
                    self.h_signed = hs;
                    self.h_last = t_new - t;
                    self.t = t_new;
                    self.y = y_new;
                    if !(self.fixed && last) {
                        self.h = next_h;
                    }
                    self.stats.n_accept += 1;
                    return Ok(if last {
                        StepStatus::Finished
                    } else {
                        StepStatus::Stepped
                    });
                }
                StepDecision::Reject { retry_h } => {
                    self.h = retry_h;
                    self.stats.n_reject += 1;
                }
            }
        }
    }

    fn dense(&self, t: f64) -> [f64; N] {
        if self.h_last == 0.0 {
            return self.y;
        }
        let r = self.dense.get_or_init(|| self.dense_coefficients());
        let s = (t - self.t_prev) / self.h_last;
        let s1 = 1.0 - s;
        let mut out = [0.0; N];
        for i in 0..N {
            let conpar = r[4][i] + s * (r[5][i] + s1 * (r[6][i] + s * r[7][i]));
            out[i] = r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * conpar)));
        }
        out
    }

    fn truncate(&mut self, t: f64) {
        let y = self.dense(t);
        let f = self.sys.rhs(t, &y);
        self.stats.n_eval += 1;
        // Keep the interpolant of [t_prev, t_old] (already built); only the end moves.
        self.t = t;
        self.y = y;
        self.k[12] = f;
        self.t_end = t;
    }
}
