//! Strides from one tripod-1 touchdown to the next, and what a run of them says about a gait.

use serde::Serialize;

use crate::sim::{Counters, Sim, Stop, Termination, Touchdown};

/// One stride of the stride map: from a tripod-1 touchdown to the next.
#[derive(Debug, Clone, Copy)]
pub struct Stride {
    pub start: Touchdown,
    pub end: Touchdown,
    /// Counter differences over the stride.
    pub counters: Counters,
    /// Change of mechanical energy over the stride, J.
    pub energy_change: f64,
}

impl Stride {
    pub fn duration(&self) -> f64 {
        self.end.t - self.start.t
    }
    pub fn distance(&self) -> f64 {
        self.end.y - self.start.y
    }
}

/// Longest time allowed between two tripod-1 touchdowns, in clock periods.
pub const MAX_STRIDE_PERIODS: f64 = 4.0;

/// Why a run of strides ended early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    Completed,
    Terminated(Termination),
    /// No tripod-1 touchdown within `MAX_STRIDE_PERIODS` clock periods.
    NoTouchdown,
}

impl RunEnd {
    pub fn name(&self) -> &'static str {
        match self {
            RunEnd::Completed => "completed",
            RunEnd::Terminated(t) => t.name(),
            RunEnd::NoTouchdown => "no_touchdown",
        }
    }
}

/// Runs one stride map step from the current tripod-1 touchdown.
pub fn next_stride(sim: &mut Sim) -> Result<Stride, RunEnd> {
    let start = sim.last_touchdown.unwrap_or_else(|| panic!("a stride starts at a touchdown"));
    let c0 = sim.counters;
    let e0 = sim.mechanical_energy();
    let max_time = MAX_STRIDE_PERIODS * sim.clock.active[0].t_c.max(sim.clock.commanded.t_c);
    match sim.to_next_touchdown(max_time) {
        Stop::Touchdown1 => {}
        Stop::Terminated(t) => return Err(RunEnd::Terminated(t)),
        _ => return Err(RunEnd::NoTouchdown),
    }
    let end = sim.last_touchdown.unwrap_or(start);
    Ok(Stride { start, end, counters: sim.counters.since(&c0), energy_change: sim.mechanical_energy() - e0 })
}

/// Runs up to `n` strides; stops at the first failure.
pub fn run_strides(sim: &mut Sim, n: usize) -> (Vec<Stride>, RunEnd) {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        match next_stride(sim) {
            Ok(s) => out.push(s),
            Err(e) => return (out, e),
        }
    }
    (out, RunEnd::Completed)
}

/// Max-norm distance of two section states; infinite when their dimensions differ (tripod 2's
/// contact differs). The stride map's (`analysis::map`) distance too.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The raw touchdown coordinates a run's period is detected on: (v, delta, tau[, p_rel]).
fn touchdown_coords(td: &Touchdown) -> Vec<f64> {
    let mut v = vec![td.v, td.delta, td.tau];
    if let Some(p) = td.p_rel {
        v.push(p);
    }
    v
}

fn section_distance(a: &Touchdown, b: &Touchdown) -> f64 {
    distance(&touchdown_coords(a), &touchdown_coords(b))
}

/// What a run of strides says about a gait.
#[derive(Debug, Clone, Serialize)]
pub struct GaitSummary {
    pub periodic: bool,
    /// The smallest k <= 12 with the last touchdowns repeating every k strides, if any.
    pub period_strides: Option<usize>,
    /// max |x_n - x_{n-k}| over the last k strides for that k (or for k = 1 when not periodic).
    pub residual: f64,
    pub mean_speed: f64,
    pub stride_period: f64,
    pub fractions: Fractions,
    pub strides: usize,
    pub end: String,
    pub events_per_stride: f64,
    pub rhs_evals_per_stride: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Fractions {
    pub flight: f64,
    pub single: f64,
    pub double: f64,
}

pub const MAX_PERIOD: usize = 12;

/// Finds the period of the last strides: the smallest k with all of the last k touchdowns within
/// `tol` of the touchdown k strides before.
pub fn detect_period(strides: &[Stride], tol: f64) -> (Option<usize>, f64) {
    let n = strides.len();
    let mut first_residual = f64::INFINITY;
    for k in 1..=MAX_PERIOD {
        if n < 2 * k {
            break;
        }
        let r = (n - k..n).map(|i| section_distance(&strides[i].end, &strides[i - k].end)).fold(0.0, f64::max);
        if k == 1 {
            first_residual = r;
        }
        if r <= tol {
            return (Some(k), r);
        }
    }
    (None, first_residual)
}

/// Summarises a run: periodicity and, over the last period (or the last quarter of the run when not
/// periodic), mean speed, stride period and time fractions.
pub fn summarise(strides: &[Stride], end: RunEnd, tol: f64) -> GaitSummary {
    let (period, residual) = if end == RunEnd::Completed { detect_period(strides, tol) } else { (None, f64::INFINITY) };
    let n = strides.len();
    let window = period.unwrap_or((n / 4).max(1)).min(n.max(1));
    let tail = &strides[n.saturating_sub(window)..];
    let (time, dist) = tail.iter().fold((0.0, 0.0), |(t, d), s| (t + s.duration(), d + s.distance()));
    let mode = tail.iter().fold([0.0; 3], |m, s| [0, 1, 2].map(|i| m[i] + s.counters.mode_time[i]));
    let total = mode.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let all_events: u64 = strides.iter().map(|s| s.counters.events).sum();
    let all_rhs: u64 = strides.iter().map(|s| s.counters.rhs_evals).sum();
    let per = |x: u64| if n > 0 { x as f64 / n as f64 } else { 0.0 };
    GaitSummary {
        periodic: period.is_some(),
        period_strides: period,
        residual,
        mean_speed: if time > 0.0 { dist / time } else { 0.0 },
        stride_period: if tail.is_empty() { 0.0 } else { time / tail.len() as f64 },
        fractions: Fractions { flight: mode[0] / total, single: mode[1] / total, double: mode[2] / total },
        strides: n,
        end: end.name().to_string(),
        events_per_stride: per(all_events),
        rhs_evals_per_stride: per(all_rhs),
    }
}
