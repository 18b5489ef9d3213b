//! Dormand-Prince 8(5,3) with its seventh-order continuous extension (Hairer's `DOP853`): twelve
//! evaluations a step (first same as last), three more for the dense output, built only for the steps
//! that need it (an event, a kink, a sampled tick). Coefficients as published by Hairer (also in
//! SciPy's `dop853_coefficients.py`).
#![allow(clippy::excessive_precision)]

use super::{controlled, Control, Controller, Crossing, DenseStep, Method, Stats, System, Tolerances};
use crate::integrator::DIM;

const C: [f64; 16] = [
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
const A: [[f64; 16]; 16] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [5.26001519587677318785587544488e-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [
        1.97250569845378994544595329183e-2,
        5.91751709536136983633785987549e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.95875854768068491816892993775e-2,
        0.0,
        8.87627564304205475450678981324e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.41365134159266685502369798665e-1,
        0.0,
        -8.84549479328286085344864962717e-1,
        9.24834003261792003115737966543e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7037037037037037037037037037e-2,
        0.0,
        0.0,
        1.70828608729473871279604482173e-1,
        1.25467687566822425016691814123e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.7109375e-2,
        0.0,
        0.0,
        1.70252211019544039314978060272e-1,
        6.02165389804559606850219397283e-2,
        -1.7578125e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        5.42937341165687622380535766363e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        4.45031289275240888144113950566,
        1.89151789931450038304281599044,
        -5.8012039600105847814672114227,
        3.1116436695781989440891606237e-1,
        -1.52160949662516078556178806805e-1,
        2.01365400804030348374776537501e-1,
        4.47106157277725905176885569043e-2,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        5.61675022830479523392909219681e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        2.53500210216624811088794765333e-1,
        -2.46239037470802489917441475441e-1,
        -1.24191423263816360469010140626e-1,
        1.5329179827876569731206322685e-1,
        8.20105229563468988491666602057e-3,
        7.56789766054569976138603589584e-3,
        -8.298e-3,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.18346481635021405060768473261e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        2.83009096723667755288322961402e-2,
        5.35419883074385676223797384372e-2,
        -5.49237485713909884646569340306e-2,
        0.0,
        0.0,
        -1.08347328697249322858509316994e-4,
        3.82571090835658412954920192323e-4,
        -3.40465008687404560802977114492e-4,
        1.41312443674632500278074618366e-1,
        0.0,
        0.0,
    ],
    [
        -4.28896301583791923408573538692e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -4.69762141536116384314449447206,
        7.68342119606259904184240953878,
        4.06898981839711007970213554331,
        3.56727187455281109270669543021e-1,
        0.0,
        0.0,
        0.0,
        -1.39902416515901462129418009734e-3,
        2.9475147891527723389556272149,
        -9.15095847217987001081870187138,
        0.0,
    ],
];
const E5: [f64; 13] = [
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
    0.0,
];
/// `E3 = B - BHH`: stage weights of the third-order error estimate.
const BHH: [f64; 3] =
    [0.244094488188976377952755905512, 0.733846688281611857341361741547, 0.220588235294117647058823529412e-1];
const D: [[f64; 16]; 4] = [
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

/// Stages whose states probe the inside of a step (nodes 0.12, 0.33, 0.6, 0.86: no gap wider than 0.27
/// of the step).
const PROBE_STAGES: [usize; 4] = [3, 5, 9, 10];

const CONTROL: Control = Control { order: 8.0, safety: 0.9, beta: 0.0, fac_min: 0.2, fac_max: 10.0 };
const STAGES: usize = 12;
const EXTENDED: usize = 16;

/// An accepted step with its stages; the dense output is built by `prepare` (on `N` components, the
/// point plant's 7 by default).
#[derive(Debug, Clone, Copy)]
pub struct Step<const N: usize = DIM> {
    pub t0: f64,
    pub h: f64,
    pub x0: [f64; N],
    pub x1: [f64; N],
    k: [[f64; N]; EXTENDED],
    max_accel_z: f64,
    cont: Option<[[f64; N]; 7]>,
}

impl<const N: usize> DenseStep<N> for Step<N> {
    fn t0(&self) -> f64 {
        self.t0
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn x1(&self) -> &[f64; N] {
        &self.x1
    }
    fn k_end(&self) -> &[f64; N] {
        &self.k[STAGES]
    }
    fn max_accel_z(&self) -> f64 {
        self.max_accel_z
    }
    fn probes(&self) -> [(f64, [f64; N]); 4] {
        PROBE_STAGES.map(|s| {
            let mut xs = self.x0;
            stage_state(&mut xs, &self.x0, &self.k, s, self.h, N);
            (C[s], xs)
        })
    }
    fn probe_accel_z(&self) -> Option<[(f64, f64); 4]> {
        Some(PROBE_STAGES.map(|s| (C[s], self.k[s][3])))
    }
    fn prepare<S: System<N> + ?Sized>(&mut self, sys: &S) -> u64 {
        if self.cont.is_some() {
            return 0;
        }
        let (t, h) = (self.t0, self.h);
        for s in STAGES + 1..EXTENDED {
            let mut xs = self.x0;
            for i in 0..S::READS {
                let mut acc = 0.0;
                for r in 0..s {
                    acc += A[s][r] * self.k[r][i];
                }
                xs[i] += h * acc;
            }
            let mut d = [0.0; N];
            sys.rhs(t + C[s] * h, &xs, &mut d);
            self.k[s] = d;
        }
        let mut f = [[0.0; N]; 7];
        for i in 0..N {
            let dy = self.x1[i] - self.x0[i];
            f[0][i] = dy;
            f[1][i] = h * self.k[0][i] - dy;
            f[2][i] = 2.0 * dy - h * (self.k[STAGES][i] + self.k[0][i]);
            for m in 0..4 {
                let mut acc = 0.0;
                for s in 0..EXTENDED {
                    acc += D[m][s] * self.k[s][i];
                }
                f[3 + m][i] = h * acc;
            }
        }
        self.cont = Some(f);
        3
    }
    fn at(&self, t: f64) -> [f64; N] {
        self.dense(((t - self.t0) / self.h).clamp(0.0, 1.0))
    }
    fn extrapolated(&self, t: f64) -> [f64; N] {
        self.dense((t - self.t0) / self.h)
    }
}

impl<const N: usize> Step<N> {
    /// The continuous extension at `th = (t - t0) / h`.
    fn dense(&self, th: f64) -> [f64; N] {
        let Some(f) = self.cont.as_ref() else {
            return self.x1;
        };
        let mut out = [0.0; N];
        for i in 0..N {
            let mut y = 0.0;
            for (n, row) in f.iter().rev().enumerate() {
                y += row[i];
                y *= if n % 2 == 0 { th } else { 1.0 - th };
            }
            out[i] = self.x0[i] + y;
        }
        out
    }
}

#[allow(clippy::type_complexity)]
fn stages<const N: usize, S: System<N> + ?Sized>(
    sys: &S,
    t: f64,
    x: &[f64; N],
    k1: &[f64; N],
    h: f64,
) -> ([[f64; N]; EXTENDED], [f64; N]) {
    let mut k = [[0.0; N]; EXTENDED];
    k[0] = *k1;
    let mut xs = *x;
    for s in 1..STAGES {
        stage_state(&mut xs, x, &k, s, h, S::READS);
        sys.rhs(t + C[s] * h, &xs, &mut k[s]);
    }
    // Row 12 of A holds the eighth-order weights: the last stage is evaluated at the solution (FSAL),
    // and is the one whose quadrature components are used.
    stage_state(&mut xs, x, &k, STAGES, h, N);
    sys.rhs(t + C[STAGES] * h, &xs, &mut k[STAGES]);
    (k, xs)
}

/// The state at stage `s`, its first `n` components (A is sparse: its zeros are skipped).
#[inline(always)]
fn stage_state<const N: usize>(xs: &mut [f64; N], x: &[f64; N], k: &[[f64; N]; EXTENDED], s: usize, h: f64, n: usize) {
    let mut acc = [0.0; N];
    for r in 0..s {
        let a = A[s][r];
        if a != 0.0 {
            for i in 0..n {
                acc[i] += a * k[r][i];
            }
        }
    }
    for i in 0..n {
        xs[i] = x[i] + h * acc[i];
    }
}

/// The stages with weight in the solution and the fifth-order error estimate: stages 2-5 have none in
/// either, stage 13 none in the estimate.
const WEIGHTED: [usize; 8] = [0, 5, 6, 7, 8, 9, 10, 11];

/// The error norm over the first `norm` components (`System::NORM`).
fn error_norm<const N: usize>(
    x0: &[f64; N],
    x1: &[f64; N],
    k: &[[f64; N]; EXTENDED],
    h: f64,
    tol: &Tolerances,
    norm: usize,
) -> f64 {
    let (mut e5, mut e3) = (0.0, 0.0);
    for i in 0..norm {
        let inv_sc = 1.0 / tol.scale(i, x0, x1);
        let mut a = 0.0;
        let mut b = 0.0;
        for s in WEIGHTED {
            a += E5[s] * k[s][i];
        }
        for s in WEIGHTED {
            b += A[STAGES][s] * k[s][i];
        }
        b -= BHH[0] * k[0][i] + BHH[1] * k[8][i] + BHH[2] * k[11][i];
        e5 += (a * inv_sc).powi(2);
        e3 += (b * inv_sc).powi(2);
    }
    if e5 == 0.0 && e3 == 0.0 {
        return 0.0;
    }
    h.abs() * e5 / ((e5 + 0.01 * e3) * norm as f64).sqrt()
}

fn finish<const N: usize>(t: f64, x: &[f64; N], x1: [f64; N], k: [[f64; N]; EXTENDED], h: f64) -> Step<N> {
    let max_accel_z = k[..=STAGES].iter().map(|s| s[3].abs()).fold(0.0, f64::max);
    Step { t0: t, h, x0: *x, x1, k, max_accel_z, cont: None }
}

/// Dormand-Prince 8(5,3).
pub struct Dop853;

impl<const N: usize> Method<N> for Dop853 {
    type Step = Step<N>;

    fn step<S: System<N> + ?Sized, K: Fn(&Step<N>) -> Option<Crossing>>(
        sys: &S,
        ctl: &mut Controller,
        tol: &Tolerances,
        t: f64,
        x: &[f64; N],
        k1: &[f64; N],
        h_max: f64,
        kink: K,
    ) -> (Step<N>, Stats) {
        controlled(
            &CONTROL,
            ctl,
            tol,
            h_max,
            STAGES as u64,
            |hs| {
                let (k, x1) = stages(sys, t, x, k1, hs);
                let err = error_norm(x, &x1, &k, hs, tol, S::NORM);
                (finish(t, x, x1, k, hs), err)
            },
            kink,
        )
    }

    fn step_exact<S: System<N> + ?Sized>(sys: &S, t: f64, x: &[f64; N], k1: &[f64; N], h: f64) -> (Step<N>, Stats) {
        let (k, x1) = stages(sys, t, x, k1, h);
        (finish(t, x, x1, k, h), Stats { evals: STAGES as u64, ..Stats::default() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_estimate_skips_only_stages_of_zero_weight() {
        for s in 0..=STAGES {
            if !WEIGHTED.contains(&s) {
                assert_eq!(E5[s], 0.0, "E5[{s}]");
                if s < STAGES {
                    assert_eq!(A[STAGES][s], 0.0, "b[{s}]");
                }
            }
        }
    }
}
