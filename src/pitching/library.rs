//! A gait library over speed under the pitching body, as `crate::analysis::library` builds the point
//! model's: each branch starts at a Table 3 seed's period-1 pitching gait (`control::find_pitching_gait`)
//! and moves only the clock period t_c (the other five gait fields at the seed's), by natural-parameter
//! continuation in steps of `analysis::library::LIBRARY_DT`: the fixed point at each t_c is refined by
//! `periodic::newton` from the previous one, on the map the seed converged on, with the seed's stance
//! pattern at the section held. A branch ends where Newton fails, the stance pattern changes (the
//! section changes dimension) or the range ends; a fold is where the speed turns back along t_c. At a
//! target speed the library takes, among every branch segment bracketing it, the stable gait with the
//! smallest largest |eigenvalue|, located by secant bisection in t_c (`analysis::library::entry`'s rule),
//! and, where it exists, the linear design there (`control::linear_design`, default weights).

use serde::Serialize;

use super::body::Body;
use super::control::{default_weights, find_pitching_gait, linear_design, PitchDesign};
use super::periodic::{eigen, newton, pattern_name, Pattern, PitchMap, PitchOrbit, EIGEN_FD_STEP};
use crate::analysis::library::{LIBRARY_DT, SPEED_TOL};
use crate::error::SimError;
use crate::params::{preset, BodyModel, Config, Gait, GaitSpec, GAIT_BOUNDS};

/// One period-1 pitching gait on a branch.
#[derive(Debug, Clone, Serialize)]
pub struct PitchGaitPoint {
    pub t_c: f64,
    pub speed: f64,
    pub period: f64,
    pub pitch_amplitude: f64,
    pub gait: [f64; 6],
    pub x: Vec<f64>,
    pub residual: f64,
    pub eigenvalues_abs: Vec<f64>,
    pub eigen_precision: f64,
    pub stable: bool,
}

/// A branch from one seed, points in increasing t_c.
#[derive(Debug, Clone, Serialize)]
pub struct PitchBranch {
    pub seed: String,
    pub labels: Vec<String>,
    pub stance_at_section: String,
    pub points: Vec<PitchGaitPoint>,
    pub folds: Vec<f64>,
    /// Why the branch ends at its low and its high t_c.
    pub ends: [String; 2],
    #[serde(skip)]
    map: Option<PitchMap>,
    #[serde(skip)]
    pattern: Pattern,
}

#[derive(Debug, Clone, Serialize)]
pub struct PitchLibraryEntry {
    pub target_speed: f64,
    pub found: bool,
    pub branch: Option<String>,
    pub point: Option<PitchGaitPoint>,
    pub design: Option<PitchDesign>,
    pub design_error: Option<String>,
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct PitchLibrary {
    pub schema: &'static str,
    pub body: Body,
    pub t_range: [f64; 2],
    pub branches: Vec<PitchBranch>,
    /// Seeds without a period-1 pitching gait, and why.
    pub seeds_without_gait: Vec<[String; 2]>,
    pub entries: Vec<PitchLibraryEntry>,
}

fn at_t_c(map: &PitchMap, t_c: f64) -> PitchMap {
    PitchMap { gait: Gait { t_c, ..map.gait }, ..map.clone() }
}

/// The period-1 gait of `map` by Newton from `x0` with `pat` held, with its speed and eigenvalues.
fn gait_point(map: &PitchMap, x0: &[f64], pat: &Pattern) -> Result<PitchGaitPoint, String> {
    let (x, residual, _) = newton(map, x0, pat).map_err(|e| e.describe())?;
    let s = map.step(&x, pat).map_err(|e| format!("orbit stride: {}", e.describe()))?;
    let e = eigen(map, &x, pat, EIGEN_FD_STEP).map_err(|e| format!("eigenvalues: {}", e.describe()))?;
    Ok(PitchGaitPoint {
        t_c: map.gait.t_c,
        speed: s.distance / s.duration,
        period: s.duration,
        pitch_amplitude: s.pitch_range.1 - s.pitch_range.0,
        gait: map.gait.to_array(),
        x,
        residual,
        eigenvalues_abs: e.eigenvalues_abs,
        eigen_precision: e.precision,
        stable: e.stable,
    })
}

/// The seed preset's branch over t_c in `[t_lo, t_hi]`; `Err` when the seed has no period-1 pitching gait.
pub fn trace_branch(base: &Config, seed: &str, t_lo: f64, t_hi: f64) -> Result<PitchBranch, String> {
    preset(seed).map_err(|e| e.to_string())?;
    let mut cfg = base.clone();
    cfg.gait = GaitSpec { preset: Some(seed.to_string()), ..Default::default() };
    let o = find_pitching_gait(&cfg)?;
    let (map, pat) = (o.map.clone(), o.pattern);
    let first = gait_point(&map, &o.x, &pat)?;
    let (lo_bound, hi_bound) = (GAIT_BOUNDS[0].0.max(t_lo), GAIT_BOUNDS[0].1.min(t_hi));
    let mut ends = [String::new(), String::new()];
    let mut sides: [Vec<PitchGaitPoint>; 2] = [Vec::new(), Vec::new()];
    for (side, dir) in [(0usize, -1.0f64), (1, 1.0)] {
        let mut prev = first.clone();
        loop {
            let t = prev.t_c + dir * LIBRARY_DT;
            if t < lo_bound - 1e-12 || t > hi_bound + 1e-12 {
                ends[side] = format!("range end t_c = {:.3}", prev.t_c);
                break;
            }
            match gait_point(&at_t_c(&map, t), &prev.x, &pat) {
                Ok(pt) => {
                    prev = pt.clone();
                    sides[side].push(pt);
                }
                Err(e) => {
                    ends[side] = format!("t_c = {t:.3}: {e}");
                    break;
                }
            }
        }
    }
    let mut points: Vec<PitchGaitPoint> = sides[0].drain(..).rev().collect();
    points.push(first);
    points.append(&mut sides[1]);
    let folds = points
        .windows(3)
        .filter(|w| (w[1].speed - w[0].speed) * (w[2].speed - w[1].speed) < 0.0)
        .map(|w| w[1].t_c)
        .collect();
    Ok(PitchBranch {
        seed: seed.into(),
        labels: map.labels(&pat),
        stance_at_section: pattern_name(&pat),
        points,
        folds,
        ends,
        map: Some(map),
        pattern: pat,
    })
}

fn lambda(p: &PitchGaitPoint) -> f64 {
    p.eigenvalues_abs.first().copied().unwrap_or(f64::INFINITY)
}

fn bisect(
    map: &PitchMap,
    pat: &Pattern,
    a: &PitchGaitPoint,
    b: &PitchGaitPoint,
    v: f64,
) -> Result<PitchGaitPoint, String> {
    let (mut lo, mut hi) = (a.clone(), b.clone());
    for _ in 0..60 {
        for p in [&lo, &hi] {
            if (p.speed - v).abs() <= SPEED_TOL {
                return Ok(p.clone());
            }
        }
        // Secant guess, kept inside the bracket.
        let f = ((v - lo.speed) / (hi.speed - lo.speed)).clamp(0.1, 0.9);
        let t = lo.t_c + f * (hi.t_c - lo.t_c);
        let x0 = if f < 0.5 { lo.x.clone() } else { hi.x.clone() };
        let mid = gait_point(&at_t_c(map, t), &x0, pat)?;
        if (mid.speed - v) * (lo.speed - v) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Err(format!("bisection did not reach {SPEED_TOL:e} m/s"))
}

/// The library entry at `v`: the best bracketing branch segment, refined by bisection in t_c, and with
/// `design` the linear design there.
pub fn entry(branches: &[PitchBranch], v: f64, design: bool) -> PitchLibraryEntry {
    let mut best: Option<(usize, PitchGaitPoint)> = None;
    let mut notes = Vec::new();
    for (i, br) in branches.iter().enumerate() {
        let Some(map) = &br.map else { continue };
        for w in br.points.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if (a.speed - v) * (b.speed - v) > 0.0 {
                continue;
            }
            match bisect(map, &br.pattern, a, b, v) {
                Ok(pt) => {
                    let better = match &best {
                        None => true,
                        Some((_, q)) => (pt.stable, -lambda(&pt)) > (q.stable, -lambda(q)),
                    };
                    if better {
                        best = Some((i, pt));
                    }
                }
                Err(e) => notes.push(format!("{} near t_c {:.3}: {e}", br.seed, a.t_c)),
            }
        }
    }
    let Some((i, p)) = best else {
        return PitchLibraryEntry {
            target_speed: v,
            found: false,
            branch: None,
            point: None,
            design: None,
            design_error: None,
            note: if notes.is_empty() { "no branch reaches this speed".into() } else { notes.join("; ") },
        };
    };
    let br = &branches[i];
    let (mut d, mut d_err) = (None, None);
    if design {
        let map = at_t_c(br.map.as_ref().expect("a branch with points has its map"), p.t_c);
        let orbit = PitchOrbit {
            x: p.x.clone(),
            pattern: br.pattern,
            labels: br.labels.clone(),
            residual: p.residual,
            newton_iters: 0,
            speed: p.speed,
            period: p.period,
            pitch_range: (0.0, p.pitch_amplitude),
            note: format!("on the branch from {}", br.seed),
            map,
        };
        let (q, r) = default_weights(&br.labels);
        match linear_design(&orbit, &q, &r, false) {
            Ok(x) => d = Some(x),
            Err(e) => d_err = Some(e.to_string()),
        }
    }
    PitchLibraryEntry {
        target_speed: v,
        found: true,
        branch: Some(br.seed.clone()),
        point: Some(p),
        design: d,
        design_error: d_err,
        note: notes.join("; "),
    }
}

/// The branches from `seeds` over t_c in `[t_lo, t_hi]` and the entry at each of `speeds`
/// (`rhex-gym library --config configs/pitching.toml --speeds lo:hi:n`).
pub fn pitching_library(
    cfg: &Config,
    speeds: &[f64],
    seeds: &[String],
    t_lo: f64,
    t_hi: f64,
    design: bool,
) -> Result<PitchLibrary, SimError> {
    if cfg.plant.body != BodyModel::Pitching {
        return Err(SimError::Config(format!(
            "the pitching gait library needs plant.body = \"pitching\" (got \"{}\")",
            cfg.plant.body.name()
        )));
    }
    super::check_supported(cfg)?;
    if !(t_lo.is_finite() && t_hi.is_finite() && t_lo < t_hi) {
        return Err(SimError::Config(format!("t_c range [{t_lo}, {t_hi}] must be finite with lo < hi")));
    }
    if let Some(v) = speeds.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return Err(SimError::Config(format!("target speed {v} must be finite and > 0")));
    }
    let (mut branches, mut without) = (Vec::new(), Vec::new());
    for s in seeds {
        preset(s)?;
        match trace_branch(cfg, s, t_lo, t_hi) {
            Ok(b) => branches.push(b),
            Err(e) => without.push([s.clone(), e]),
        }
    }
    let entries = speeds.iter().map(|&v| entry(&branches, v, design)).collect();
    Ok(PitchLibrary {
        schema: "rhex-gym.library.pitching.speeds/1",
        body: cfg.body,
        t_range: [t_lo, t_hi],
        branches,
        seeds_without_gait: without,
        entries,
    })
}
