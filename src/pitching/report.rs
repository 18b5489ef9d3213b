//! The pitching plant's analysis record (`rhex-gym analyze` with `plant.body = "pitching"`, schema
//! `rhex-gym.analyze.pitching/1`): the period-1 gait of the pitching stride map beside the point model's
//! at the same config, or, where Newton finds none, what a run from the preset's start does.

use serde::Serialize;

use super::periodic::{self, PitchMap, Settle, EIGEN_FD_STEP};
use super::Body;
use crate::analysis::{eigen as point_eigen, find_orbit, MapSetup, SETTLE_STRIDES};
use crate::params::{BodyModel, Config};

/// Strides of the settling run that gives Newton its second start, and that a failed search reports.
const SETTLE_PITCHING: usize = 100;
const REPORT_STRIDES: usize = 40;

/// The point model's period-1 gait at the same config (`plant.body = "point"`).
#[derive(Debug, Clone, Serialize)]
pub struct PointSummary {
    pub periodic: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: Option<f64>,
    pub stride_period: Option<f64>,
    pub eigenvalues_abs: Vec<f64>,
    pub stable: Option<bool>,
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct FixedPoint {
    pub labels: Vec<String>,
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PitchAnalysis {
    pub schema: &'static str,
    pub gait: String,
    pub lo_rule: String,
    pub body: Body,
    pub robot_speed: Option<f64>,
    /// A period-1 gait of the pitching map was found (Newton residual <= 1e-10).
    pub periodic: bool,
    pub mean_speed: Option<f64>,
    pub stride_period: Option<f64>,
    /// Peak-to-peak pitch over the periodic stride, rad, and its range.
    pub pitch_amplitude: Option<f64>,
    pub pitch_range: Option<(f64, f64)>,
    pub fixed_point: Option<FixedPoint>,
    pub residual: Option<f64>,
    /// Which legs are in stance at the section (`periodic::pattern_name`).
    pub stance_at_section: Option<String>,
    pub eigenvalues_abs: Vec<f64>,
    pub eigen_precision: Option<f64>,
    pub stable: Option<bool>,
    /// Where Newton started and how it converged, or why no gait was found.
    pub note: String,
    /// Where no gait was found: a run of `REPORT_STRIDES` strides from the preset's start.
    pub run: Option<Settle>,
    pub point_model: PointSummary,
}

fn point_summary(cfg: &Config) -> (PointSummary, Option<Vec<f64>>) {
    let cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&cfg);
    match find_orbit(&setup, SETTLE_STRIDES) {
        Ok(o) => {
            let used = match o.tightened {
                Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
                None => setup.clone(),
            };
            let ev = point_eigen::eigen(&used, &o.points[0], o.period, point_eigen::EIGEN_FD_STEP).ok();
            let summary = PointSummary {
                periodic: true,
                period_strides: Some(o.period),
                mean_speed: Some(o.mean_speed),
                stride_period: Some(o.stride_period),
                eigenvalues_abs: ev.as_ref().map(|e| e.eigenvalues_abs.clone()).unwrap_or_default(),
                stable: ev.as_ref().map(|e| e.stable),
                note: String::new(),
            };
            (summary, (o.period == 1).then(|| o.points[0].clone()))
        }
        Err(e) => (
            PointSummary {
                periodic: false,
                period_strides: None,
                mean_speed: None,
                stride_period: None,
                eigenvalues_abs: vec![],
                stable: None,
                note: e,
            },
            None,
        ),
    }
}

/// The record of `name` (a preset, or the config's own gait) under the pitching body `cfg.body`.
pub fn analyze(cfg: &Config, name: &str) -> PitchAnalysis {
    let (point_model, point_fp) = point_summary(cfg);
    let body = cfg.body;
    let robot_speed = crate::params::preset(name).ok().map(|p| p.robot_speed);
    let mut a = PitchAnalysis {
        schema: "rhex-gym.analyze.pitching/1",
        gait: name.to_string(),
        lo_rule: cfg.plant.lo_rule.name().to_string(),
        body,
        robot_speed,
        periodic: false,
        mean_speed: None,
        stride_period: None,
        pitch_amplitude: None,
        pitch_range: None,
        fixed_point: None,
        residual: None,
        stance_at_section: None,
        eigenvalues_abs: vec![],
        eigen_precision: None,
        stable: None,
        note: String::new(),
        run: None,
        point_model,
    };
    if let Err(e) = super::check_supported(cfg) {
        a.note = e.to_string();
        return a;
    }
    let map = PitchMap::new(cfg, &body);
    match periodic::find_fixed_point(&map, point_fp.as_deref(), SETTLE_PITCHING) {
        Ok(o) => {
            a.periodic = true;
            a.mean_speed = Some(o.speed);
            a.stride_period = Some(o.period);
            a.pitch_amplitude = Some(o.pitch_amplitude());
            a.pitch_range = Some(o.pitch_range);
            a.residual = Some(o.residual);
            a.stance_at_section = Some(periodic::pattern_name(&o.pattern));
            a.note = o.note.clone();
            match periodic::eigen(&o.map, &o.x, &o.pattern, EIGEN_FD_STEP) {
                Ok(e) => {
                    a.eigenvalues_abs = e.eigenvalues_abs;
                    a.eigen_precision = Some(e.precision);
                    a.stable = Some(e.stable);
                }
                Err(e) => a.note = format!("{}; eigenvalues failed: {}", a.note, e.describe()),
            }
            a.fixed_point = Some(FixedPoint { labels: o.labels, values: o.x });
        }
        Err(e) => {
            a.note = format!("no period-1 gait found: {e}");
            a.run = Some(periodic::settle(&map, REPORT_STRIDES));
        }
    }
    a
}

/// One stride of each body from its periodic gait (or, where the pitching map has none, from the preset's
/// start), sampled every `dt`: for `rhex-gym analyze --plot` (the pitching stride beside the point model's).
#[derive(Debug, Clone, Serialize)]
pub struct StrideTrace {
    pub gait: String,
    /// Where the pitching stride starts: "periodic gait" or "preset start".
    pub pitching_start: String,
    /// `[t, y, z, theta]` from the section, s, m, m, rad.
    pub pitching: Vec<[f64; 4]>,
    /// `[t, y, z]` of the point model from its section, s, m, m (empty when it has no periodic gait).
    pub point: Vec<[f64; 3]>,
}

/// `StrideTrace` of `name` under `cfg` (its `[body]`), sampled every `dt` s.
pub fn stride_trace(cfg: &Config, name: &str, dt: f64) -> crate::error::Result<StrideTrace> {
    super::check_supported(cfg)?;
    let dt = dt.clamp(1e-4, 0.05);
    let point_cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&point_cfg);
    let mut point = Vec::new();
    let point_fp = find_orbit(&setup, SETTLE_STRIDES).ok().filter(|o| o.period == 1).map(|o| o.points[0].clone());
    if let Some(x) = &point_fp {
        if let Ok(mut sim) = setup.start(x) {
            let (t0, y0) = (sim.t, sim.x[0]);
            point.push([0.0, 0.0, sim.x[1]]);
            loop {
                let stop = sim.advance(sim.t + dt, crate::sim::StopAt { touchdown_1: true, stride_boundary: false });
                point.push([sim.t - t0, sim.x[0] - y0, sim.x[1]]);
                if stop != crate::sim::Stop::Time || sim.t - t0 > 4.0 {
                    break;
                }
            }
        }
    }
    let map = PitchMap::new(cfg, &cfg.body);
    let found = periodic::find_fixed_point(&map, point_fp.as_deref(), SETTLE_PITCHING).ok();
    let (mut p, pitching_start) = match &found {
        Some(o) => (o.map.start(&o.x, &o.pattern).map_err(|e| crate::SimError::Config(e.describe()))?, "periodic gait"),
        None => (super::Pitching::new(cfg, &cfg.body)?, "preset start"),
    };
    let (t0, y0) = (p.t(), p.state()[0]);
    let mut pitching = vec![[0.0, 0.0, p.state()[1], p.state()[4]]];
    loop {
        let stop = p.advance(p.t() + dt, true);
        let x = p.state();
        pitching.push([p.t() - t0, x[0] - y0, x[1], x[4]]);
        if stop != super::Stop::Time || p.t() - t0 > 4.0 {
            break;
        }
    }
    Ok(StrideTrace { gait: name.to_string(), pitching_start: pitching_start.to_string(), pitching, point })
}

/// What a stride of each body costs at a gait's periodic gait (`rhex-gym perf`, the pitching section).
#[derive(Debug, Clone, Serialize)]
pub struct StrideCost {
    pub gait: String,
    pub strides: usize,
    /// Per stride of the point model and of the pitching body, each from its own periodic gait.
    pub point_us: f64,
    pub point_rhs_evals: f64,
    pub pitching_us: f64,
    pub pitching_rhs_evals: f64,
}

/// `strides` strides of each body from its periodic gait at `name`, each from the same cloned state, timed
/// in `rounds` interleaved rounds (best round kept, as the rest of `rhex-gym perf` does). `None` when either
/// body has no period-1 gait there.
pub fn stride_cost(cfg: &Config, name: &str, strides: usize, rounds: usize) -> Option<StrideCost> {
    use std::time::Instant;
    super::check_supported(cfg).ok()?;
    let point_cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&point_cfg);
    let fp = find_orbit(&setup, SETTLE_STRIDES).ok().filter(|o| o.period == 1)?.points[0].clone();
    let sim = setup.start(&fp).ok()?;
    let map = PitchMap::new(cfg, &cfg.body);
    let o = periodic::find_fixed_point(&map, Some(&fp), SETTLE_PITCHING).ok()?;
    let plant = o.map.start(&o.x, &o.pattern).ok()?;
    let (n, mut best) = (strides.max(1), [f64::INFINITY; 2]);
    let mut evals = [0u64; 2];
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        evals[0] = 0;
        for _ in 0..n {
            let mut s = sim.clone();
            evals[0] += crate::stride::next_stride(&mut s).ok()?.counters.rhs_evals;
        }
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        evals[1] = 0;
        for _ in 0..n {
            let mut p = plant.clone();
            evals[1] += super::next_stride(&mut p).ok()?.counters.rhs_evals;
        }
        best[1] = best[1].min(t.elapsed().as_secs_f64());
    }
    let per = |v: f64| v / n as f64;
    Some(StrideCost {
        gait: name.to_string(),
        strides: n,
        point_us: per(best[0]) * 1e6,
        point_rhs_evals: per(evals[0] as f64),
        pitching_us: per(best[1]) * 1e6,
        pitching_rhs_evals: per(evals[1] as f64),
    })
}
