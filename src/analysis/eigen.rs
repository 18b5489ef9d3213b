//! Eigenvalues of DP^k at a periodic orbit (Sec. 3.1, Fig. 11) by central finite differences, with
//! the step checked by halving.

use nalgebra::DMatrix;
use serde::Serialize;

use super::map::MapSetup;
use crate::stride::RunEnd;

/// Central-difference step of the stability Jacobian, in each section coordinate's own unit
/// (m/s, rad, s, m). Chosen against both truncation (the map is smooth, error ~ h^2) and the map's
/// noise (~1e-11 at the default numerics: event times to 1e-12 s, rtol 1e-10), and checked by halving.
pub const EIGEN_FD_STEP: f64 = 4e-5;

#[derive(Debug, Clone, Serialize)]
pub struct Eigen {
    /// `[re, im]`, largest magnitude first.
    pub eigenvalues: Vec<[f64; 2]>,
    pub eigenvalues_abs: Vec<f64>,
    /// Largest change of any eigenvalue when the difference step is halved.
    pub precision: f64,
    /// Every |eigenvalue| below one by more than the precision.
    pub stable: bool,
    pub step: f64,
}

/// Central-difference Jacobian of P^k at `x`.
pub fn jacobian(setup: &MapSetup, x: &[f64], k: usize, h: f64) -> Result<DMatrix<f64>, RunEnd> {
    let d = x.len();
    let mut j = DMatrix::zeros(d, d);
    for c in 0..d {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[c] += h;
        xm[c] -= h;
        let (p, m) = (setup.step_k(&xp, k)?.x, setup.step_k(&xm, k)?.x);
        if p.len() != d || m.len() != d {
            return Err(RunEnd::NoTouchdown);
        }
        for r in 0..d {
            j[(r, c)] = (p[r] - m[r]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// Eigenvalues sorted by magnitude (largest first), then by imaginary part.
pub fn eigenvalues(j: &DMatrix<f64>) -> Vec<[f64; 2]> {
    let mut ev: Vec<[f64; 2]> = j.complex_eigenvalues().iter().map(|c| [c.re, c.im]).collect();
    ev.sort_by(|a, b| b[0].hypot(b[1]).total_cmp(&a[0].hypot(a[1])).then(a[1].total_cmp(&b[1])));
    ev
}

fn max_change(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1])).fold(0.0, f64::max)
}

pub fn eigen(setup: &MapSetup, x: &[f64], k: usize, h: f64) -> Result<Eigen, RunEnd> {
    let ev = eigenvalues(&jacobian(setup, x, k, h)?);
    let half = eigenvalues(&jacobian(setup, x, k, 0.5 * h)?);
    let precision = max_change(&ev, &half);
    let abs: Vec<f64> = ev.iter().map(|c| c[0].hypot(c[1])).collect();
    let stable = abs.first().is_some_and(|m| m + precision < 1.0);
    Ok(Eigen { eigenvalues: ev, eigenvalues_abs: abs, precision, stable, step: h })
}
