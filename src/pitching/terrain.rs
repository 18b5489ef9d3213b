//! `rhex-gym terrain --config configs/pitching.toml`: the largest single step down and up each gait
//! survives under the pitching body, beside the point model's, as `crate::analysis::terrain` finds it for
//! the point model (its constants: the riser `STEP_MARGIN` ahead of the foremost stance foot at the
//! section, `SURVIVE_STRIDES` strides after it without a fall, a `SCAN_STEP` scan up to `MAX_HEIGHT` and
//! bisection inside the first failing cell).
//!
//! The start is the pitching stride map's period-1 gait on flat ground (`periodic::find_fixed_point`, as
//! `rhex-gym analyze` finds it). The pitching body's feet are spread along the body, so the riser lies
//! ahead of the foremost stance foot of any leg at the section: the first feet onto the new height are
//! the flight legs that land ahead of it (tripod 1's front leg, then the others). A gait that does not run
//! `SURVIVE_STRIDES` strides from its own fixed point on flat ground (an unstable one, amplifying the map's
//! rounding) has no largest step: `survives_flat` is false and the steps are not searched. dP/dh and the
//! recovery figure of the point model's analysis are not computed here.

use serde::Serialize;

use super::periodic::{self, find_fixed_point, PitchMap, PitchOrbit, EIGEN_FD_STEP};
use super::plant::Pitching;
use super::stride::run_strides;
use super::Body;
use crate::analysis::terrain::{largest_step as point_largest_step, SCAN_STEP, STEP_MARGIN, SURVIVE_STRIDES};
use crate::analysis::{find_orbit, MapSetup, SETTLE_STRIDES};
use crate::params::{BodyModel, Config, Plant};
use crate::stride::RunEnd;
use crate::terrain::{Terrain, MAX_HEIGHT};

/// Strides of the settling run that seeds Newton when the point model has no period-1 gait (as
/// `pitching::report`).
const SETTLE_PITCHING: usize = 100;

/// One gait's largest steps under the pitching body, and the point model's.
#[derive(Debug, Clone, Serialize)]
pub struct PitchGaitTerrain {
    pub gait: String,
    /// A period-1 gait of the pitching map was found.
    pub periodic: bool,
    pub labels: Vec<String>,
    pub fixed_point: Vec<f64>,
    pub mean_speed: Option<f64>,
    /// Peak-to-peak pitch over the gait's stride, rad.
    pub pitch_amplitude: Option<f64>,
    pub max_abs_eigenvalue: Option<f64>,
    pub stable: Option<bool>,
    /// The gait runs `SURVIVE_STRIDES` strides from its fixed point on flat ground.
    pub survives_flat: bool,
    /// Largest single step down and up survived, m (`None`: not searched, or every step up to
    /// `MAX_HEIGHT` survived; `survives_flat` tells which).
    pub max_step_down: Option<f64>,
    pub max_step_up: Option<f64>,
    /// The same with half the bisection tolerance (the result's stability).
    pub max_step_down_half_tol: Option<f64>,
    pub max_step_up_half_tol: Option<f64>,
    /// The point model's largest steps from its own orbit (`crate::analysis::terrain::largest_step`),
    /// `None` when it has none or survives every step; `point_periodic` says which.
    pub point_periodic: bool,
    pub point_max_step_down: Option<f64>,
    pub point_max_step_up: Option<f64>,
    pub note: String,
}

/// Everything `rhex-gym terrain --config configs/pitching.toml --json` prints (schema
/// `rhex-gym.terrain.pitching/1`).
#[derive(Debug, Clone, Serialize)]
pub struct PitchTerrainReport {
    pub schema: &'static str,
    pub body: Body,
    pub tolerance: f64,
    pub survive_strides: usize,
    pub scan_step: f64,
    pub max_height: f64,
    pub gaits: Vec<PitchGaitTerrain>,
}

/// The plant at the orbit's section with a riser `STEP_MARGIN` ahead of its foremost stance foot, the
/// ground beyond it at `h`.
pub fn start_with_step(orbit: &PitchOrbit, h: f64) -> Option<Pitching> {
    let mut p = orbit.map.start(&orbit.x, &orbit.pattern).ok()?;
    let s = p.last_touchdown()?;
    let front = s.feet.iter().flatten().flatten().fold(f64::NEG_INFINITY, |a, &f| a.max(f));
    p.set_terrain(Terrain::step(s.y + front + STEP_MARGIN, h));
    Some(p)
}

/// Does the gait run `SURVIVE_STRIDES` strides after a step of `h` (m) without a fall?
pub fn survives(orbit: &PitchOrbit, h: f64) -> bool {
    match start_with_step(orbit, h) {
        Some(mut p) => run_strides(&mut p, SURVIVE_STRIDES).1 == RunEnd::Completed,
        None => false,
    }
}

/// The largest step (`sign` +1 up, -1 down), m, survived: the first failing height of a `SCAN_STEP` scan
/// up to `MAX_HEIGHT`, narrowed by bisection to `tol` (its surviving end); `None` when every height of
/// the scan is survived (as `crate::analysis::terrain::largest_step`).
pub fn largest_step(orbit: &PitchOrbit, sign: f64, tol: f64) -> Option<f64> {
    let n = (MAX_HEIGHT / SCAN_STEP).floor() as usize;
    let mut ok = 0.0;
    for i in 1..=n {
        let h = i as f64 * SCAN_STEP;
        if !survives(orbit, sign * h) {
            let mut bad = h;
            while bad - ok > tol {
                let mid = 0.5 * (ok + bad);
                if survives(orbit, sign * mid) {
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

/// The point model's orbit at `cfg` (its body set to the point), and its largest steps.
fn point_steps(cfg: &Config, tol: f64) -> (Option<Vec<f64>>, Option<f64>, Option<f64>) {
    let cfg = Config { plant: Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&cfg);
    match find_orbit(&setup, SETTLE_STRIDES) {
        Ok(o) => {
            let setup = match o.tightened {
                Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
                None => setup,
            };
            let x = &o.points[0];
            let (down, up) = (point_largest_step(&setup, x, -1.0, tol), point_largest_step(&setup, x, 1.0, tol));
            ((o.period == 1).then(|| x.clone()).or(Some(vec![])), down, up)
        }
        Err(_) => (None, None, None),
    }
}

/// The terrain analysis of one gait under the pitching body `cfg.body`. The gaits are flat ground's: a
/// `[terrain]` of `cfg` is replaced by flat ground, the step being the only ground input.
pub fn analyze_gait(cfg: &Config, name: &str, tol: f64) -> PitchGaitTerrain {
    let cfg = &Config { terrain: Default::default(), ..cfg.clone() };
    let mut g = PitchGaitTerrain {
        gait: name.into(),
        periodic: false,
        labels: vec![],
        fixed_point: vec![],
        mean_speed: None,
        pitch_amplitude: None,
        max_abs_eigenvalue: None,
        stable: None,
        survives_flat: false,
        max_step_down: None,
        max_step_up: None,
        max_step_down_half_tol: None,
        max_step_up_half_tol: None,
        point_periodic: false,
        point_max_step_down: None,
        point_max_step_up: None,
        note: String::new(),
    };
    let (point_fp, down, up) = point_steps(cfg, tol);
    g.point_periodic = point_fp.is_some();
    (g.point_max_step_down, g.point_max_step_up) = (down, up);
    if let Err(e) = super::check_supported(cfg) {
        g.note = e.to_string();
        return g;
    }
    let map = PitchMap::new(cfg, &cfg.body);
    let seed = point_fp.filter(|x| !x.is_empty());
    let orbit = match find_fixed_point(&map, seed.as_deref(), SETTLE_PITCHING) {
        Ok(o) => o,
        Err(e) => {
            g.note = format!("no period-1 gait found: {e}");
            return g;
        }
    };
    g.periodic = true;
    g.labels = orbit.labels.clone();
    g.fixed_point = orbit.x.clone();
    g.mean_speed = Some(orbit.speed);
    g.pitch_amplitude = Some(orbit.pitch_amplitude());
    if let Ok(e) = periodic::eigen(&orbit.map, &orbit.x, &orbit.pattern, EIGEN_FD_STEP) {
        g.max_abs_eigenvalue = e.eigenvalues_abs.iter().cloned().reduce(f64::max);
        g.stable = Some(e.stable);
    }
    g.survives_flat = survives(&orbit, 0.0);
    if !g.survives_flat {
        g.note = format!("the gait does not run {SURVIVE_STRIDES} strides from its fixed point on flat ground");
        return g;
    }
    g.max_step_down = largest_step(&orbit, -1.0, tol);
    g.max_step_up = largest_step(&orbit, 1.0, tol);
    g.max_step_down_half_tol = largest_step(&orbit, -1.0, 0.5 * tol);
    g.max_step_up_half_tol = largest_step(&orbit, 1.0, 0.5 * tol);
    g
}

pub fn report(body: Body, gaits: Vec<PitchGaitTerrain>, tol: f64) -> PitchTerrainReport {
    PitchTerrainReport {
        schema: "rhex-gym.terrain.pitching/1",
        body,
        tolerance: tol,
        survive_strides: SURVIVE_STRIDES,
        scan_step: SCAN_STEP,
        max_height: MAX_HEIGHT,
        gaits,
    }
}
