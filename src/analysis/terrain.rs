//! The stride map with a ground-height input (issue 16): `P(x, h)`, one stride from the touchdown `x`
//! with every foothold ahead of the current ones raised by `h` (a single step just ahead of the stance
//! feet). The plant only feels the ground through the footholds, so after that stride the map is the
//! flat one again (shifted by `h`): `dP/dh` at a periodic gait says how a step moves the touchdown
//! state, and the largest step a gait survives bounds the ground it can run on open-loop.

use serde::Serialize;

use super::map::MapSetup;
use super::periodic::{find_orbit, Orbit};
use super::recovery::{orbit_error, strides_within, RECOVERY_TOL};
use super::SETTLE_STRIDES;
use crate::params::Config;
use crate::sim::Sim;
use crate::stride::{next_stride, RunEnd};
use crate::terrain::{Terrain, MAX_HEIGHT};

/// Central-difference step of dP/dh, m.
pub const GROUND_FD_STEP: f64 = 1e-4;
/// The riser stands this far ahead of the foremost stance foot, m.
pub const STEP_MARGIN: f64 = 1e-3;
/// Strides a gait must run after the step, without a fall, to have survived it.
pub const SURVIVE_STRIDES: usize = 40;
/// Grid of the scan for the first failing step, m (then bisection inside the failing cell).
pub const SCAN_STEP: f64 = 0.005;
/// Default bisection tolerance of the largest survivable step, m.
pub const STEP_TOL: f64 = 1e-4;
/// The step of the recovery figure, m (a step down of a few centimetres).
pub const RECOVERY_STEP: f64 = -0.03;

/// A robot at the touchdown `x` with the ground from just ahead of its stance feet at height `h`.
pub fn start_with_step(setup: &MapSetup, x: &[f64], h: f64) -> Result<Sim, RunEnd> {
    let mut sim = setup.start(x)?;
    let front = sim.contact.iter().filter_map(|c| c.foot()).map(|f| f[0]).fold(f64::NEG_INFINITY, f64::max);
    sim.set_terrain(Terrain::step(front + STEP_MARGIN, h));
    Ok(sim)
}

/// P(x, h): the section state after one stride onto ground raised by `h`.
pub fn step_onto(setup: &MapSetup, x: &[f64], h: f64) -> Result<Vec<f64>, RunEnd> {
    let mut sim = start_with_step(setup, x, h)?;
    let s = next_stride(&mut sim)?;
    Ok(setup.section(&s.end))
}

/// dP/dh at `x` by central differences with step `eps`.
pub fn ground_derivative(setup: &MapSetup, x: &[f64], eps: f64) -> Result<Vec<f64>, RunEnd> {
    let (up, down) = (step_onto(setup, x, eps)?, step_onto(setup, x, -eps)?);
    if up.len() != down.len() {
        return Err(RunEnd::NoTouchdown);
    }
    Ok(up.iter().zip(&down).map(|(a, b)| (a - b) / (2.0 * eps)).collect())
}

/// Runs `SURVIVE_STRIDES` strides from the orbit point after a step of `h`; the section states after
/// each stride, or the reason it fell.
pub fn run_after_step(setup: &MapSetup, x: &[f64], h: f64, record: bool) -> (Vec<Vec<f64>>, RunEnd, Option<Sim>) {
    let mut sim = match start_with_step(setup, x, h) {
        Ok(s) => s,
        Err(e) => return (vec![], e, None),
    };
    if record {
        sim.record = Some(vec![sim.sample()]);
    }
    let mut states = Vec::new();
    for _ in 0..SURVIVE_STRIDES {
        match next_stride(&mut sim) {
            Ok(s) => states.push(setup.section(&s.end)),
            Err(e) => return (states, e, Some(sim)),
        }
    }
    (states, RunEnd::Completed, Some(sim))
}

pub fn survives(setup: &MapSetup, x: &[f64], h: f64) -> bool {
    run_after_step(setup, x, h, false).1 == RunEnd::Completed
}

/// The largest step (`sign` +1 up, -1 down), m, that the gait survives: the scan finds the first
/// failing height on a `SCAN_STEP` grid up to `MAX_HEIGHT`, bisection then narrows that cell to `tol`
/// and returns its surviving end. Survival need not be monotone in the height; this is the first
/// boundary from 0. `None` when every height of the scan is survived.
pub fn largest_step(setup: &MapSetup, x: &[f64], sign: f64, tol: f64) -> Option<f64> {
    let n = (MAX_HEIGHT / SCAN_STEP).floor() as usize;
    let mut ok = 0.0;
    for i in 1..=n {
        let h = i as f64 * SCAN_STEP;
        if !survives(setup, x, sign * h) {
            let mut bad = h;
            while bad - ok > tol {
                let mid = 0.5 * (ok + bad);
                if survives(setup, x, sign * mid) {
                    ok = mid;
                } else {
                    bad = mid;
                }
            }
            return Some(ok);
        }
        ok = h;
    }
    None
}

/// The recovery after a step, for the figure: touchdown errors per stride and the COM path with the
/// ground under it.
#[derive(Debug, Clone, Serialize)]
pub struct StepRecovery {
    pub step: f64,
    /// `completed` or why it fell.
    pub outcome: String,
    /// Scaled distance of each stride's touchdown state to the orbit (as `analyze`'s recovery).
    pub errors: Vec<f64>,
    /// First stride after which the error stays within 1% (`None`: not within the strides run).
    pub strides_within_1pct: Option<usize>,
    /// COM path at the control rate (every `SAMPLE_EVERY`-th tick): time (from the step's touchdown),
    /// y, z and the ground height under the COM, m.
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub ground: Vec<f64>,
}

const SAMPLE_EVERY: usize = 5;
/// Strides of the recovery figure's path.
const PATH_STRIDES: usize = 10;

pub fn step_recovery(setup: &MapSetup, orbit: &Orbit, h: f64) -> StepRecovery {
    let x = &orbit.points[0];
    let (states, end, sim) = run_after_step(setup, x, h, true);
    let errors: Vec<f64> = states.iter().map(|s| orbit_error(setup, orbit, s)).collect();
    let within = strides_within(&errors, RECOVERY_TOL);
    let mut r = StepRecovery {
        step: h,
        outcome: end.name().into(),
        errors,
        strides_within_1pct: within,
        t: vec![],
        y: vec![],
        z: vec![],
        ground: vec![],
    };
    if let Some(sim) = sim {
        let samples = sim.record.as_deref().unwrap_or_default();
        let t0 = samples.first().map_or(0.0, |s| s.t);
        let t_end = t0 + PATH_STRIDES as f64 * setup.gait.t_c;
        for s in samples.iter().step_by(SAMPLE_EVERY).take_while(|s| s.t <= t_end) {
            r.t.push(s.t - t0);
            r.y.push(s.y);
            r.z.push(s.z);
            r.ground.push(sim.terrain.height(s.y));
        }
    }
    r
}

/// One gait's terrain analysis.
#[derive(Debug, Clone, Serialize)]
pub struct GaitTerrain {
    pub gait: String,
    pub periodic: bool,
    pub labels: Vec<&'static str>,
    pub fixed_point: Vec<f64>,
    /// dP/dh at the fixed point (per section coordinate, per m of step height).
    pub dp_dh: Option<Vec<f64>>,
    /// The change of dP/dh when the difference step is halved (its precision).
    pub dp_dh_precision: Option<f64>,
    /// Largest single step down and up survived, m (`None`: every step up to `MAX_HEIGHT` survived).
    pub max_step_down: Option<f64>,
    pub max_step_up: Option<f64>,
    /// The same with half the bisection tolerance (the result's stability).
    pub max_step_down_half_tol: Option<f64>,
    pub max_step_up_half_tol: Option<f64>,
    pub recovery: Option<StepRecovery>,
    pub note: String,
}

/// Everything `rhex-gym terrain --json` prints (schema `rhex-gym.terrain/1`).
#[derive(Debug, Clone, Serialize)]
pub struct TerrainReport {
    pub schema: &'static str,
    pub tolerance: f64,
    pub survive_strides: usize,
    pub scan_step: f64,
    pub max_height: f64,
    pub fd_step: f64,
    pub recovery_step: f64,
    pub gaits: Vec<GaitTerrain>,
}

/// The terrain analysis of one gait. The periodic gait is that of flat ground: a `[terrain]` of `cfg`
/// is replaced by flat ground, the step being the map's only ground input.
pub fn analyze_gait(cfg: &Config, name: &str, tol: f64, recovery_step: f64) -> GaitTerrain {
    let cfg = &Config { terrain: Default::default(), ..cfg.clone() };
    let setup = MapSetup::new(cfg);
    let mut g = GaitTerrain {
        gait: name.into(),
        periodic: false,
        labels: vec![],
        fixed_point: vec![],
        dp_dh: None,
        dp_dh_precision: None,
        max_step_down: None,
        max_step_up: None,
        max_step_down_half_tol: None,
        max_step_up_half_tol: None,
        recovery: None,
        note: String::new(),
    };
    let orbit = match find_orbit(&setup, SETTLE_STRIDES) {
        Ok(o) => o,
        Err(e) => {
            g.note = e;
            return g;
        }
    };
    let setup = match orbit.tightened {
        Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
        None => setup,
    };
    let x = orbit.points[0].clone();
    g.periodic = true;
    g.labels = setup.labels(x.len());
    g.fixed_point = x.clone();
    match (ground_derivative(&setup, &x, GROUND_FD_STEP), ground_derivative(&setup, &x, 0.5 * GROUND_FD_STEP)) {
        (Ok(a), Ok(b)) => {
            g.dp_dh_precision = Some(a.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max));
            g.dp_dh = Some(a);
        }
        (Err(e), _) | (_, Err(e)) => g.note = format!("dP/dh: a stride onto the step failed ({})", e.name()),
    }
    g.max_step_down = largest_step(&setup, &x, -1.0, tol);
    g.max_step_up = largest_step(&setup, &x, 1.0, tol);
    g.max_step_down_half_tol = largest_step(&setup, &x, -1.0, 0.5 * tol);
    g.max_step_up_half_tol = largest_step(&setup, &x, 1.0, 0.5 * tol);
    g.recovery = Some(step_recovery(&setup, &orbit, recovery_step));
    g
}

pub fn report(gaits: Vec<GaitTerrain>, tol: f64, recovery_step: f64) -> TerrainReport {
    TerrainReport {
        schema: "rhex-gym.terrain/1",
        tolerance: tol,
        survive_strides: SURVIVE_STRIDES,
        scan_step: SCAN_STEP,
        max_height: MAX_HEIGHT,
        fd_step: GROUND_FD_STEP,
        recovery_step,
        gaits,
    }
}
