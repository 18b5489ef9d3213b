//! Long-run attractors (Sec. 3.2, Fig. 12): thousands of strides for a gait and liftoff rule,
//! classified as periodic (period k), quasi-periodic or apparently chaotic.

use serde::Serialize;

use super::map::MapSetup;
use super::periodic::detect_period;
use crate::sim::Sim;
use crate::stride::{next_stride, RunEnd};

/// Strides at the end of the run used for the period test and the distinct-state count.
pub(crate) const TAIL: usize = 400;
/// Strides of the Lyapunov estimate, and the first of them left out of the average while the tangent
/// vector aligns with the most expanding direction (the estimate is biased by ~1/n otherwise:
/// 0.006, 0.0027, 0.0009 per stride over 300, 1000, 3000 strides on a quasi-periodic attractor).
pub(crate) const LYAP_STRIDES: usize = 2000;
pub(crate) const LYAP_ALIGN: usize = 200;
/// Shadow-trajectory separation of the Lyapunov estimate (Benettin's renormalisation).
pub(crate) const LYAP_EPS: f64 = 1e-7;
/// A largest Lyapunov exponent above this (per stride) counts as apparently chaotic.
pub(crate) const CHAOS_THRESHOLD: f64 = 5e-3;

#[derive(Debug, Clone, Serialize)]
pub struct Attractor {
    pub strides: usize,
    pub end: String,
    /// `periodic`, `quasi_periodic`, `chaotic` or `fell`.
    pub kind: String,
    pub period_strides: Option<usize>,
    /// Distinct touchdown states in the tail (rounded to 1e-6).
    pub distinct_states: usize,
    /// Largest Lyapunov exponent per stride (natural log), from the last strides.
    pub lyapunov: Option<f64>,
    pub mean_speed: f64,
    /// Touchdown speed and height at every stride, the data of Fig. 12(a).
    pub td_speed: Vec<f64>,
    pub td_height: Vec<f64>,
    pub td_time: Vec<f64>,
    pub td_y: Vec<f64>,
    /// Section state at the last touchdown (a start for a trajectory segment).
    pub last_state: Vec<f64>,
}

/// Largest Lyapunov exponent of the stride map along the recorded states.
fn lyapunov(setup: &MapSetup, states: &[Vec<f64>]) -> Option<f64> {
    let d = states.first()?.len();
    let mut u: Vec<f64> = (0..d).map(|i| if i == 0 { 1.0 } else { 0.5 }).collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let n0 = norm(&u);
    u.iter_mut().for_each(|x| *x /= n0);
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, x) in states.iter().enumerate() {
        if x.len() != d {
            continue;
        }
        let xs: Vec<f64> = x.iter().zip(&u).map(|(a, b)| a + LYAP_EPS * b).collect();
        let (Ok(p), Ok(q)) = (setup.step(x), setup.step(&xs)) else {
            continue;
        };
        if p.x.len() != d || q.x.len() != d {
            continue;
        }
        let diff: Vec<f64> = q.x.iter().zip(&p.x).map(|(a, b)| a - b).collect();
        let g = norm(&diff) / LYAP_EPS;
        if g > 0.0 && g.is_finite() {
            if i >= LYAP_ALIGN {
                sum += g.ln();
                count += 1;
            }
            u = diff.iter().map(|v| v / (g * LYAP_EPS)).collect();
        }
    }
    (count > 0).then(|| sum / count as f64)
}

pub fn attractor(setup: &MapSetup, strides: usize) -> Attractor {
    let mut sim = match Sim::new(&setup.cfg) {
        Ok(s) => s,
        Err(e) => {
            return Attractor {
                strides: 0,
                end: e.to_string(),
                kind: "fell".into(),
                period_strides: None,
                distinct_states: 0,
                lyapunov: None,
                mean_speed: 0.0,
                td_speed: vec![],
                td_height: vec![],
                td_time: vec![],
                td_y: vec![],
                last_state: vec![],
            }
        }
    };
    let mut states = Vec::with_capacity(strides);
    let (mut v, mut z, mut t, mut y) = (vec![], vec![], vec![], vec![]);
    let mut end = RunEnd::Completed;
    for _ in 0..strides {
        match next_stride(&mut sim) {
            Ok(s) => {
                states.push(setup.section(&s.end));
                v.push(s.end.v);
                z.push(s.end.z);
                t.push(s.end.t);
                y.push(s.end.y);
            }
            Err(e) => {
                end = e;
                break;
            }
        }
    }
    let n = states.len();
    let tail = &states[n.saturating_sub(TAIL)..];
    let mut keys: Vec<Vec<i64>> = tail.iter().map(|x| x.iter().map(|c| (c * 1e6).round() as i64).collect()).collect();
    keys.sort();
    keys.dedup();
    let period = if end == RunEnd::Completed { detect_period(tail, 1e-6) } else { None };
    let lyap = if end == RunEnd::Completed && period.is_none() {
        lyapunov(setup, &states[n.saturating_sub(LYAP_STRIDES)..])
    } else {
        None
    };
    let kind = match (end, period, lyap) {
        (RunEnd::Completed, Some(_), _) => "periodic",
        (RunEnd::Completed, None, Some(l)) if l > CHAOS_THRESHOLD => "chaotic",
        (RunEnd::Completed, None, _) => "quasi_periodic",
        _ => "fell",
    };
    let mean_speed = if n >= 2 {
        (y[n - 1] - y[n.saturating_sub(TAIL).min(n - 2)]) / (t[n - 1] - t[n.saturating_sub(TAIL).min(n - 2)])
    } else {
        0.0
    };
    Attractor {
        strides: n,
        end: end.name().into(),
        kind: kind.into(),
        period_strides: period,
        distinct_states: keys.len(),
        lyapunov: lyap,
        mean_speed,
        td_speed: v,
        td_height: z,
        td_time: t,
        td_y: y,
        last_state: states.last().cloned().unwrap_or_default(),
    }
}
