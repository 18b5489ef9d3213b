//! Dormand-Prince 5(4) with its fourth-order continuous extension (Hairer's `DOPRI5`/`CONTD5`): six
//! new evaluations a step (first same as last), dense output at no extra cost.

use super::{controlled, Control, Controller, Crossing, DenseStep, Method, Stats, System, Tolerances, NORM_DIM};
use crate::integrator::{State, DIM, DP_A, DP_B, DP_C};

/// The tableau of `integrator`'s fixed-step DP5 with the seventh (first-same-as-last) stage: node 1,
/// coefficients the fifth-order weights.
const C: [f64; 7] = {
    let mut c = [1.0; 7];
    let mut i = 0;
    while i < 6 {
        c[i] = DP_C[i];
        i += 1;
    }
    c
};
const A: [[f64; 6]; 7] = {
    let mut a = [[0.0; 6]; 7];
    let mut i = 0;
    while i < 6 {
        a[i] = DP_A[i];
        i += 1;
    }
    a[6] = DP_B;
    a
};
/// Fifth-order minus embedded fourth-order weights.
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];
/// Dense output weights (Hairer's `CONTD5`, fourth-order continuous extension).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

const CONTROL: Control = Control { order: 5.0, safety: 0.9, beta: 0.04, fac_min: 0.2, fac_max: 10.0 };

/// An accepted step with its dense output.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    pub t0: f64,
    pub h: f64,
    pub x0: State,
    pub x1: State,
    /// `f(t0 + h, x1)`: the first stage of the next step (FSAL) while the right-hand side is unchanged.
    pub k_end: State,
    /// Largest |z''| over the stages, m/s^2 (bounds the curvature of a foot-height guard).
    pub max_accel_z: f64,
    cont: [State; 4],
}

impl DenseStep for Step {
    fn t0(&self) -> f64 {
        self.t0
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn x1(&self) -> &State {
        &self.x1
    }
    fn k_end(&self) -> &State {
        &self.k_end
    }
    fn max_accel_z(&self) -> f64 {
        self.max_accel_z
    }
    fn probes(&self) -> [(f64, State); 4] {
        [0.2, 0.4, 0.6, 0.8].map(|th| (th, self.dense(th)))
    }
    fn probe_accel_z(&self) -> Option<[(f64, f64); 4]> {
        None
    }
    fn prepare<S: System + ?Sized>(&mut self, _sys: &S) -> u64 {
        0
    }
    fn at(&self, t: f64) -> State {
        self.dense(((t - self.t0) / self.h).clamp(0.0, 1.0))
    }
    fn extrapolated(&self, t: f64) -> State {
        self.dense((t - self.t0) / self.h)
    }
}

impl Step {
    /// The continuous extension at `th = (t - t0) / h`.
    fn dense(&self, th: f64) -> State {
        let th1 = 1.0 - th;
        let mut out = self.x0;
        for i in 0..DIM {
            out[i] = self.x0[i]
                + th * (self.cont[0][i] + th1 * (self.cont[1][i] + th * (self.cont[2][i] + th1 * self.cont[3][i])));
        }
        out
    }
}

/// The seven stages of one step of size `h` (stage 1 given). Returns the stages and the solution.
fn stages<S: System + ?Sized>(sys: &S, t: f64, x: &State, k1: &State, h: f64) -> ([State; 7], State) {
    let mut k = [[0.0; DIM]; 7];
    k[0] = *k1;
    let mut xs = *x;
    for s in 1..7 {
        for i in 0..DIM {
            let mut acc = 0.0;
            for (r, a) in A[s].iter().enumerate().take(s) {
                acc += a * k[r][i];
            }
            xs[i] = x[i] + h * acc;
        }
        sys.rhs(t + C[s] * h, &xs, &mut k[s]);
    }
    // Stage 7 is evaluated at the fifth-order solution (FSAL), so `xs` is x1.
    (k, xs)
}

fn error_norm(x0: &State, x1: &State, k: &[State; 7], h: f64, tol: &Tolerances) -> f64 {
    let mut sum = 0.0;
    for i in 0..NORM_DIM {
        let mut e = 0.0;
        for (s, w) in E.iter().enumerate() {
            e += w * k[s][i];
        }
        sum += (h * e / tol.scale(i, x0, x1)).powi(2);
    }
    (sum / NORM_DIM as f64).sqrt()
}

fn finish(t: f64, x: &State, x1: State, k: &[State; 7], h: f64) -> Step {
    let mut cont = [[0.0; DIM]; 4];
    for i in 0..DIM {
        let diff = x1[i] - x[i];
        let bspl = h * k[0][i] - diff;
        cont[0][i] = diff;
        cont[1][i] = bspl;
        cont[2][i] = diff - h * k[6][i] - bspl;
        let mut d = 0.0;
        for (s, w) in D.iter().enumerate() {
            d += w * k[s][i];
        }
        cont[3][i] = h * d;
    }
    let max_accel_z = k.iter().map(|s| s[3].abs()).fold(0.0, f64::max);
    Step { t0: t, h, x0: *x, x1, k_end: k[6], max_accel_z, cont }
}

/// Dormand-Prince 5(4).
pub struct Dopri5;

impl Method for Dopri5 {
    type Step = Step;

    fn step<S: System + ?Sized, K: Fn(&Step) -> Option<Crossing>>(
        sys: &S,
        ctl: &mut Controller,
        tol: &Tolerances,
        t: f64,
        x: &State,
        k1: &State,
        h_max: f64,
        kink: K,
    ) -> (Step, Stats) {
        controlled(
            &CONTROL,
            ctl,
            tol,
            h_max,
            6,
            |hs| {
                let (k, x1) = stages(sys, t, x, k1, hs);
                let err = error_norm(x, &x1, &k, hs, tol);
                (finish(t, x, x1, &k, hs), err)
            },
            kink,
        )
    }

    fn step_exact<S: System + ?Sized>(sys: &S, t: f64, x: &State, k1: &State, h: f64) -> (Step, Stats) {
        let (k, x1) = stages(sys, t, x, k1, h);
        (finish(t, x, x1, &k, h), Stats { evals: 6, ..Stats::default() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::dop853::Dop853;

    struct Osc;
    impl System for Osc {
        fn rhs(&self, _t: f64, x: &State, d: &mut State) {
            *d = [0.0; DIM];
            d[0] = x[2];
            d[1] = x[3];
            d[2] = -x[0];
            d[3] = -4.0 * x[1];
        }
    }

    fn run<M: Method>(rtol: f64) -> (State, u64, f64) {
        let tol = Tolerances { rtol, atol: rtol * 1e-2, h_max: 1.0, halve_at_cap: true };
        let mut ctl = Controller::default();
        let (mut t, mut x) = (0.0, [1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut k1 = [0.0; DIM];
        Osc.rhs(t, &x, &mut k1);
        let mut evals = 1;
        let mut dense_err: f64 = 0.0;
        while t < 3.0 {
            let (mut s, st) = M::step(&Osc, &mut ctl, &tol, t, &x, &k1, 3.0 - t, |_| None);
            evals += st.evals + s.prepare(&Osc);
            let tm = s.t0() + 0.37 * s.h();
            let xm = s.at(tm);
            dense_err = dense_err.max((xm[0] - tm.cos()).abs()).max((xm[1] - 0.5 * (2.0 * tm).cos()).abs());
            t = s.t1();
            x = *s.x1();
            k1 = *s.k_end();
        }
        (x, evals, dense_err)
    }

    #[test]
    fn error_falls_with_the_tolerance_and_the_dense_output_is_accurate() {
        check::<Dopri5>();
        check::<Dop853>();
    }

    fn check<M: Method>() {
        let exact = [3.0f64.cos(), 0.5 * 6.0f64.cos()];
        let mut last = f64::INFINITY;
        let mut last_evals = 0;
        for rtol in [1e-6, 1e-8, 1e-10] {
            let (x, evals, dense) = run::<M>(rtol);
            let err = (x[0] - exact[0]).abs().max((x[1] - exact[1]).abs());
            assert!(err < 100.0 * rtol, "rtol {rtol}: error {err:e}");
            assert!(err < last && evals > last_evals, "rtol {rtol}: {err:e}, {evals}");
            assert!(dense < 300.0 * rtol, "rtol {rtol}: dense output error {dense:e}");
            last = err;
            last_evals = evals;
        }
    }
}

#[cfg(test)]
mod kink_tests {
    use super::*;
    use crate::ode::dop853::Dop853;
    use crate::ode::KINK_SHORT_FIRST;

    /// A mass pushed by a force that saturates: `z'' = min(t, T_SAT)`, a kink in the right-hand side at
    /// `t = T_SAT`, where the switching function `T_SAT - t` changes sign.
    const T_SAT: f64 = 0.3;
    struct Saturating;
    impl System for Saturating {
        fn rhs(&self, t: f64, x: &State, d: &mut State) {
            *d = [0.0; DIM];
            d[1] = x[3];
            d[3] = t.min(T_SAT);
        }
    }

    /// Rejections over `[0, 1]`, the end of the first step, whether it said the kink is ahead, and the
    /// error of `z(1)` (exact: `1 + T^3/6 + (T^2/2)(1 - T) + T(1 - T)^2/2` for `T = T_SAT`). After a step
    /// that says the kink is ahead, the next ends on it, as the plant's look-ahead does (here the
    /// switching function's root is known in closed form).
    fn over_kink<M: Method>(hint: bool) -> (u64, f64, bool, f64) {
        let tol = Tolerances { rtol: 1e-10, atol: 1e-12, h_max: 1.0, halve_at_cap: true };
        let mut ctl = Controller { h: 1.0, err_old: 1e-4 };
        let (mut t, mut x) = (0.0, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let (mut rejected, mut first, mut end) = (0, None, 1.0);
        while t < 1.0 {
            let mut k1 = [0.0; DIM];
            Saturating.rhs(t, &x, &mut k1);
            let secant = |st: &M::Step| {
                let (g0, g1) = (T_SAT - st.t0(), T_SAT - st.t1());
                (hint && g0 > 0.0 && g1 < 0.0).then_some(Crossing { which: 0, g0, g1 })
            };
            let (st, stats) = M::step(&Saturating, &mut ctl, &tol, t, &x, &k1, end - t, secant);
            rejected += stats.rejected;
            first.get_or_insert((st.t1(), stats.kink_ahead));
            (t, x) = (if st.t1() >= end - 1e-15 { end } else { st.t1() }, *st.x1());
            end = if stats.kink_ahead { T_SAT } else { 1.0 };
        }
        let c = T_SAT;
        let exact = 1.0 + c.powi(3) / 6.0 + 0.5 * c * c * (1.0 - c) + 0.5 * c * (1.0 - c).powi(2);
        let (t1, ahead) = first.unwrap();
        (rejected, t1, ahead, (x[1] - exact).abs())
    }

    #[test]
    fn a_rejected_step_over_a_kink_is_retried_short_of_the_kink_not_shrunk_by_its_error() {
        for (hinted, plain) in [
            (over_kink::<Dopri5>(true), over_kink::<Dopri5>(false)),
            (over_kink::<Dop853>(true), over_kink::<Dop853>(false)),
        ] {
            // With the hint the first retry ends 2% short of the kink (`KINK_SHORT_FIRST`; the secant is
            // exact here, the switching function being linear) and says the kink is ahead; the next step
            // ends on it and the rest is smooth. Without, the error-driven shrink stops further short, and
            // the steps that cross the kink later are rejected again.
            assert_eq!(hinted.0, 1, "{hinted:?}");
            assert!((hinted.1 - KINK_SHORT_FIRST * T_SAT).abs() < 1e-12 && hinted.2, "{hinted:?}");
            assert!(plain.0 > hinted.0 && plain.1 < T_SAT - 1e-3 && !plain.2, "{plain:?} vs {hinted:?}");
            assert!(hinted.3 < 1e-12 && plain.3 < 1e-8, "{hinted:?} {plain:?}");
        }
    }
}
