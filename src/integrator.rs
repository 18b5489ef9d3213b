//! Fixed-step explicit Runge-Kutta steps on a fixed-size state, without allocation.

use crate::params::Integrator;

/// State: `[y, z, vy, vz, motor work, damper loss, electrical energy]`.
pub const DIM: usize = 7;
pub type State = [f64; DIM];

const MAX_STAGES: usize = 6;

struct Tableau {
    stages: usize,
    c: [f64; MAX_STAGES],
    a: [[f64; MAX_STAGES]; MAX_STAGES],
    b: [f64; MAX_STAGES],
}

const HEUN: Tableau = Tableau {
    stages: 2,
    c: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    a: [[0.0; 6], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 6], [0.0; 6], [0.0; 6], [0.0; 6]],
    b: [0.5, 0.5, 0.0, 0.0, 0.0, 0.0],
};

const RK4: Tableau = Tableau {
    stages: 4,
    c: [0.0, 0.5, 0.5, 1.0, 0.0, 0.0],
    a: [
        [0.0; 6],
        [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0; 6],
        [0.0; 6],
    ],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0, 0.0, 0.0],
};

/// Dormand-Prince 5(4): nodes, coefficients and fifth-order weights of its first six stages (the
/// seventh, first-same-as-last stage is evaluated at `c = 1` with these weights). The error-controlled
/// pair in `ode::dopri5` is built from the same constants.
pub(crate) const DP_C: [f64; 6] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0];
pub(crate) const DP_A: [[f64; 6]; 6] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
];
pub(crate) const DP_B: [f64; 6] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0];

/// Dormand-Prince 5(4), fifth-order weights (its seventh, error-estimate stage is not needed).
const DP5: Tableau = Tableau { stages: 6, c: DP_C, a: DP_A, b: DP_B };

fn tableau(m: Integrator) -> &'static Tableau {
    match m {
        Integrator::Rk2 => &HEUN,
        Integrator::Rk4 => &RK4,
        // The error-controlled methods never take a fixed step; asked for one, they give DP5's.
        Integrator::Rk5 | Integrator::Dopri5 | Integrator::Dop853 => &DP5,
    }
}

pub fn order(m: Integrator) -> usize {
    match m {
        Integrator::Rk2 => 2,
        Integrator::Rk4 => 4,
        Integrator::Rk5 | Integrator::Dopri5 | Integrator::Dop853 => 5,
    }
}

pub fn stages(m: Integrator) -> usize {
    tableau(m).stages
}

/// One step of size `h` from `(t, x)`; `f(t, x, dx)` writes the derivative. `k1`, when given, is
/// `f(t, x)` already computed (it is the same for every trial step from one point).
#[inline]
pub fn step<F: FnMut(f64, &State, &mut State)>(
    m: Integrator,
    f: &mut F,
    t: f64,
    x: &State,
    h: f64,
    k1: Option<&State>,
) -> State {
    let tb = tableau(m);
    let mut k = [[0.0; DIM]; MAX_STAGES];
    match k1 {
        Some(d) => k[0] = *d,
        None => f(t, x, &mut k[0]),
    }
    for s in 1..tb.stages {
        let mut xs = *x;
        for (r, a) in tb.a[s].iter().enumerate().take(s) {
            if *a != 0.0 {
                for i in 0..DIM {
                    xs[i] += h * a * k[r][i];
                }
            }
        }
        f(t + tb.c[s] * h, &xs, &mut k[s]);
    }
    let mut out = *x;
    for s in 0..tb.stages {
        let b = tb.b[s];
        if b != 0.0 {
            for i in 0..DIM {
                out[i] += h * b * k[s][i];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Convergence order on x' = -x y, y' = x (a smooth nonlinear test).
    #[test]
    fn observed_order_matches_the_tableau() {
        let mut f = |_t: f64, x: &State, d: &mut State| {
            *d = [0.0; DIM];
            d[0] = x[1];
            d[1] = -x[0] - 0.1 * x[0] * x[0] * x[0];
        };
        for m in [Integrator::Rk2, Integrator::Rk4, Integrator::Rk5] {
            let err = |n: usize, f: &mut dyn FnMut(f64, &State, &mut State)| {
                let run = |n: usize, f: &mut dyn FnMut(f64, &State, &mut State)| {
                    let mut x = [0.0; DIM];
                    x[0] = 1.0;
                    let h = 2.0 / n as f64;
                    for i in 0..n {
                        let mut g = |t: f64, a: &State, b: &mut State| f(t, a, b);
                        x = step(m, &mut g, i as f64 * h, &x, h, None);
                    }
                    x[0]
                };
                (run(n, f) - run(8 * n, f)).abs()
            };
            let (e1, e2) = (err(20, &mut f), err(40, &mut f));
            let p = (e1 / e2).log2();
            assert!((p - order(m) as f64).abs() < 0.3, "{m:?}: observed order {p}");
        }
    }
}
