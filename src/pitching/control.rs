//! Stride-to-stride control under the pitching body: the linear design of `crate::analysis::control`
//! on the pitching stride map (docs/PITCHING.md, "Stride control under the pitching body").
//!
//! The action timing is the point model's (`analysis::control`'s module doc): the controller observes
//! the section (tripod 1's middle-leg touchdown), a new gait u_k is commanded at the next stride
//! boundary (the end of tripod 1's slow sweep), and each tripod takes the gait commanded last at the
//! start of its own recirculation. So the stride from section k to section k+1 is
//! x_{k+1} = F(x_k, u_{k-2}, u_{k-1}, u_k), with tripod 1 on u_{k-1} and tripod 2's sweep begun under
//! u_{k-2}; at the touchdown the clock is `analysis::control::clock_at_touchdown`'s (the pitching
//! plant's times are the point model's: tripod 1's boundary before the touchdown at 0). Around a
//! period-1 pitching gait (x*, u*), with its stance pattern held:
//!
//! - A = dF/dx is `periodic::jacobian` (central differences, `periodic::EIGEN_FD_STEP`);
//! - B_prev2, B_prev and B are central differences in each of the six gait fields, step
//!   `ACTION_FD_STEP` of `GAIT_SCALE`, as `analysis::control::linearise` takes them;
//! - all checked by halving both steps (`Linearisation::precision`).
//!
//! The augmented system, its controllability, the LQR (`dlqr`), the closed loop (`closed_loop`) and the
//! open loop (`spectrum`) are `analysis::control`'s, called on this `Linearisation`.
//!
//! The state weights and the feedback's saturation are measured in `section_scales`: the point
//! model's `STATE_SCALE` for `v, delta, tau` and every foot anchor (as `p_rel`), and for the pitch and
//! pitch rate 0.1 rad (the heading's) and 1 rad/s (0.1 rad per 0.1 s). These two are readings of this
//! module, not the paper's. The law is `analysis::control::feedback`'s (`pitch_feedback`).
//!
//! Nothing here continues the gaits over speed (`analysis::library` does that for the point model
//! only): the design is at each Table 3 gait's pitching gait (`gait_designs`).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::body::Body;
use super::dynamics::MIDDLE;
use super::periodic::{self, pattern_name, MapError, Pattern, PitchMap, PitchOrbit, EIGEN_FD_STEP};
use super::plant::{Contact, Pitching};
use crate::analysis::control::{
    check_weights, clock_at_touchdown, closed_loop, controllability, deviation, dlqr, feedback, spectrum,
    Controllability, Linearisation, ACTION_FD_STEP, BASIN_STRIDES, GAIT_MEMORY, GAIT_SCALE, PAPER_KICK, RECOVERED_TOL,
    STATE_SCALE, Z_LIMIT,
};
use crate::analysis::{find_orbit, MapSetup, SETTLE_STRIDES};
use crate::clock::SegmentKind;
use crate::error::SimError;
use crate::params::{BodyModel, Config, Gait, GaitSpec, Plant, TouchdownRule};
use crate::sim::{Stop as SimStop, StopAt};
use crate::stride::{RunEnd, MAX_STRIDE_PERIODS};

/// Scale of the pitch at the section, rad (the heading's, `STATE_SCALE[1]`).
pub const PITCH_SCALE: f64 = 0.1;
/// Scale of the pitch rate at the section, rad/s.
pub const PITCH_RATE_SCALE: f64 = 1.0;
/// Strides of the settling run that gives Newton its second start (as `pitching::report`).
pub const SETTLE_PITCHING: usize = 100;
/// Kick sizes the closed loop is simulated from, as multiples of the paper's combined kick
/// (`PAPER_KICK` on `v, delta, tau`), each with both signs.
pub const KICK_SIZES: [f64; 4] = [0.01, 0.03, 0.1, 0.3];

/// The scale of each section coordinate, by its label (`PitchMap::labels`).
pub fn section_scales(labels: &[String]) -> Vec<f64> {
    labels
        .iter()
        .map(|l| match l.as_str() {
            "v" => STATE_SCALE[0],
            "delta" => STATE_SCALE[1],
            "tau" => STATE_SCALE[2],
            "theta" => PITCH_SCALE,
            "omega" => PITCH_RATE_SCALE,
            // Every foot anchor, as the point model's p_rel.
            _ => STATE_SCALE[3],
        })
        .collect()
}

/// The default weights (as `rhex_gym.control` gives the point model's): one over each section
/// coordinate's scale squared, 1 per field of the gait in force, and 1 per input field (all in scale
/// units).
pub fn default_weights(labels: &[String]) -> (Vec<f64>, Vec<f64>) {
    let mut q: Vec<f64> = section_scales(labels).iter().map(|s| 1.0 / (s * s)).collect();
    q.extend([1.0; 6]);
    (q, vec![1.0; 6])
}

/// One controlled stride of the pitching body.
#[derive(Debug, Clone)]
pub struct PitchStep {
    /// The next section's coordinates and stance pattern.
    pub x: Vec<f64>,
    pub pattern: Pattern,
    pub duration: f64,
    pub distance: f64,
}

/// The plant at the section `(x, pat)` reached with `u_before` (u_{k-2}) in force until the boundary
/// before it and `u_prev` (u_{k-1}) from there (`analysis::control`'s `start_in_force`, for this body).
pub fn start_in_force(
    map: &PitchMap,
    x: &[f64],
    pat: &Pattern,
    u_before: &Gait,
    u_prev: &Gait,
) -> Result<Pitching, MapError> {
    let m = PitchMap { gait: *u_prev, ..map.clone() };
    let mut p = m.start(x, pat)?;
    if u_before == u_prev {
        // The steady clock of `PitchMap::start` is the clock this history gives.
        return Ok(p);
    }
    let clock = clock_at_touchdown(p.clock.convention, u_before, u_prev, p.t);
    let recirculating = clock.seg[0].kind == SegmentKind::Recirculation;
    p.clock = clock;
    let mut q = [0.0; 6];
    q.copy_from_slice(&p.x[..6]);
    if recirculating && map.cfg.plant.touchdown == TouchdownRule::Clock {
        // Touchdown before tripod 1's slow sweep: the middle leg's angle lies on the recirculation that
        // began where the sweep under u_before ended, and sets the body over the foot (as
        // `Pitching::at_touchdown` places it; the other legs' anchors are section coordinates).
        let l = p.robot.leg_length;
        let phi = p.clock.angle(0, p.t) - q[4];
        q[1] = l * phi.cos();
        let anchor = q[0] + p.level_offset(MIDDLE, q[4]) - l * phi.sin();
        p.legs[0][MIDDLE] = Contact::Stance { anchor, foot_z: 0.0, armed: false };
    }
    // Re-evaluates every switching function on the new clock.
    p.set_coordinates(q);
    p.last_touchdown = Some(p.section());
    Ok(p)
}

/// From a section (the plant stopped at tripod 1's middle-leg touchdown): on to the next stride
/// boundary, `u` commanded there, on to the next section (the env's stride under the pitching body).
pub fn finish_stride(map: &PitchMap, p: &mut Pitching, u: &Gait) -> Result<PitchStep, MapError> {
    u.validate("action").map_err(|_| MapError::Run(RunEnd::NoTouchdown))?;
    let (t0, y0) = (p.t, p.x[0]);
    let horizon = MAX_STRIDE_PERIODS * p.clock.active[0].t_c.max(u.t_c);
    let t_end = p.t + horizon;
    match p.advance_to(t_end, StopAt { touchdown_1: false, stride_boundary: true }) {
        SimStop::StrideBoundary => {}
        SimStop::Terminated(t) => return Err(MapError::Run(RunEnd::Terminated(t))),
        _ => return Err(MapError::Run(RunEnd::NoTouchdown)),
    }
    p.clock.commanded = *u;
    // Boundary stops stay requested so that the pause above is passed (and cleared) at this corner; a
    // later boundary before the touchdown keeps `u` commanded, as the point model's stride does.
    loop {
        match p.advance_to(t_end, StopAt { touchdown_1: true, stride_boundary: true }) {
            SimStop::Touchdown1 => break,
            SimStop::StrideBoundary => continue,
            SimStop::Terminated(t) => return Err(MapError::Run(RunEnd::Terminated(t))),
            SimStop::Time => return Err(MapError::Run(RunEnd::NoTouchdown)),
        }
    }
    let (x, pattern) = map.coords(p);
    Ok(PitchStep { x, pattern, duration: p.t - t0, distance: p.x[0] - y0 })
}

/// The stride function F(x, u_{k-2}, u_{k-1}, u_k) from the section `(x, pat)` (module doc); the next
/// section may have another stance pattern (the caller decides).
pub fn control_step_after(
    map: &PitchMap,
    x: &[f64],
    pat: &Pattern,
    u_before: &Gait,
    u_prev: &Gait,
    u: &Gait,
) -> Result<PitchStep, MapError> {
    let mut p = start_in_force(map, x, pat, u_before, u_prev)?;
    finish_stride(map, &mut p, u)
}

fn nudge(g: &Gait, i: usize, d: f64) -> Gait {
    let mut a = g.to_array();
    a[i] += d;
    Gait::from_array(a)
}

/// (B_prev2, B_prev, B) at `(x, pat)` with step `hu` in `GAIT_SCALE` units; a perturbed stride that
/// ends with another pattern is an error.
fn gait_jacobians(map: &PitchMap, x: &[f64], pat: &Pattern, hu: f64) -> Result<[DMatrix<f64>; 3], MapError> {
    let (n, u) = (x.len(), map.gait);
    let f = |w: &[Gait; 3]| -> Result<Vec<f64>, MapError> {
        let s = control_step_after(map, x, pat, &w[0], &w[1], &w[2])?;
        if s.pattern != *pat {
            return Err(MapError::Pattern { start: *pat, end: s.pattern });
        }
        Ok(s.x)
    };
    let mut bs = [DMatrix::zeros(n, 6), DMatrix::zeros(n, 6), DMatrix::zeros(n, 6)];
    for c in 0..6 {
        let h = hu * GAIT_SCALE[c];
        let (up, um) = (nudge(&u, c, h), nudge(&u, c, -h));
        // Which of (u_{k-2}, u_{k-1}, u_k) is nudged.
        for (which, b) in bs.iter_mut().enumerate() {
            let (mut wp, mut wm) = ([u; 3], [u; 3]);
            wp[which] = up;
            wm[which] = um;
            let (p, m) = (f(&wp)?, f(&wm)?);
            for r in 0..n {
                b[(r, c)] = (p[r] - m[r]) / (2.0 * h);
            }
        }
    }
    Ok(bs)
}

/// The linearised pitching stride map at the period-1 gait `(x, pat)` of `map` (its gait u*), as
/// `analysis::control::Linearisation` (A, B_prev2, B_prev, B and the halving precision).
pub fn linearise(map: &PitchMap, x: &[f64], pat: &Pattern) -> Result<Linearisation, MapError> {
    let a = periodic::jacobian(map, x, pat, EIGEN_FD_STEP)?;
    let a2 = periodic::jacobian(map, x, pat, 0.5 * EIGEN_FD_STEP)?;
    let [bq, bp, b] = gait_jacobians(map, x, pat, ACTION_FD_STEP)?;
    let [bq2, bp2, b2] = gait_jacobians(map, x, pat, 0.5 * ACTION_FD_STEP)?;
    let scale = DMatrix::from_diagonal(&DVector::from_row_slice(&GAIT_SCALE));
    let precision = [
        (&a - &a2).amax(),
        ((&bq - &bq2) * &scale).amax(),
        ((&bp - &bp2) * &scale).amax(),
        ((&b - &b2) * &scale).amax(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    Ok(Linearisation { x: x.to_vec(), u: map.gait, a, b_prev2: bq, b_prev: bp, b, precision })
}

/// The law of `analysis::control::feedback` on the pitching section's augmented deviation `z`
/// (`analysis::control::deviation`: the section minus x*, then the gait in force and the one before it
/// minus u*): each section entry saturated at `Z_LIMIT` of its `scales` entry (`feedback` knows the point
/// section's four scales only), the gait entries' saturation and the gait bounds `feedback`'s own (it is
/// called with the section part already applied to u*).
pub fn pitch_feedback(u_star: &Gait, k: &DMatrix<f64>, z: &DVector<f64>, scales: &[f64]) -> Gait {
    let n = scales.len();
    let sat = DVector::from_iterator(n, (0..n).map(|i| z[i].clamp(-Z_LIMIT * scales[i], Z_LIMIT * scales[i])));
    let du = -(k.columns(0, n) * sat);
    let s = u_star.to_array();
    let base = Gait::from_array(std::array::from_fn(|i| s[i] + du[i]));
    // `feedback` on (0, 0, 0, gait memory): three zero section entries contribute nothing.
    let mut kg = DMatrix::zeros(6, 3 + GAIT_MEMORY);
    kg.columns_mut(3, GAIT_MEMORY).copy_from(&k.columns(n, GAIT_MEMORY));
    let zg = DVector::from_iterator(3 + GAIT_MEMORY, (0..3).map(|_| 0.0).chain(z.iter().skip(n).copied()));
    feedback(&base, &kg, &zg)
}

/// A run of the plant from a kicked section under a loop.
#[derive(Debug, Clone, Serialize)]
pub struct KickRun {
    /// The kick as a multiple of the paper's combined kick (`PAPER_KICK` on `v, delta, tau`).
    pub size: f64,
    /// Distance (max-norm) of each section reached to x*; infinite (JSON null) where the stance pattern
    /// differs from the design's.
    pub distance: Vec<f64>,
    /// `completed` or why the run ended (a fall, no touchdown).
    pub end: String,
    /// The run survived `BASIN_STRIDES` strides and its last section is within `RECOVERED_TOL` of x*.
    pub recovered: bool,
}

/// Up to `strides` strides of one continuing plant from the section `x0` (pattern `pat`, the gait u*
/// in force since two boundaries back) under `u_k = pitch_feedback(u*, K, z_k)` (`k = None`: open loop,
/// u* held). A section with another stance pattern than the design's gets u* (as
/// `analysis::control::run_closed_loop` treats another contact mode).
pub fn run_loop(
    map: &PitchMap,
    x_star: &[f64],
    pat: &Pattern,
    k: Option<&DMatrix<f64>>,
    x0: &[f64],
    strides: usize,
) -> (Vec<f64>, String) {
    let u_star = map.gait;
    let labels = map.labels(pat);
    let scales = section_scales(&labels);
    let mut p = match map.start(x0, pat) {
        Ok(p) => p,
        Err(e) => return (vec![], format!("start: {}", e.describe())),
    };
    let (mut u_prev, mut u_before) = (u_star, u_star);
    let (mut x, mut pe) = (x0.to_vec(), *pat);
    let mut dist = Vec::with_capacity(strides);
    for _ in 0..strides {
        let u = match k {
            Some(k) if pe == *pat => {
                pitch_feedback(&u_star, k, &deviation(&x, x_star, &u_prev, &u_before, &u_star), &scales)
            }
            _ => u_star,
        };
        match finish_stride(map, &mut p, &u) {
            Ok(s) => {
                (x, pe) = (s.x, s.pattern);
                (u_before, u_prev) = (u_prev, u);
                dist.push(if pe == *pat { crate::stride::distance(&x, x_star) } else { f64::INFINITY });
            }
            Err(e) => return (dist, e.describe()),
        }
    }
    (dist, "completed".into())
}

fn kick_run(map: &PitchMap, x_star: &[f64], pat: &Pattern, k: Option<&DMatrix<f64>>, size: f64) -> KickRun {
    let labels = map.labels(pat);
    let mut x0 = x_star.to_vec();
    for (name, d) in ["v", "delta", "tau"].iter().zip(PAPER_KICK) {
        if let Some(i) = labels.iter().position(|l| l == name) {
            x0[i] += size * d;
        }
    }
    let (distance, end) = if x0[0] <= 0.0 {
        (vec![], "the kick stops the body (speed <= 0)".to_string())
    } else {
        run_loop(map, x_star, pat, k, &x0, BASIN_STRIDES)
    };
    let recovered = end == "completed" && distance.last().is_some_and(|d| *d < RECOVERED_TOL);
    KickRun { size, distance, end, recovered }
}

/// The linear design at one pitching gait, as `rhex-gym library --config configs/pitching.toml`
/// reports it (the point model's `LinearDesign`, with the pitching section).
#[derive(Debug, Clone, Serialize)]
pub struct PitchDesign {
    pub labels: Vec<String>,
    /// The section's stance pattern (`periodic::pattern_name`).
    pub stance_at_section: String,
    pub x: Vec<f64>,
    pub gait: [f64; 6],
    /// The section coordinates' scales (`section_scales`) and the weights used.
    pub scales: Vec<f64>,
    pub q: Vec<f64>,
    pub r: Vec<f64>,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B_prev2")]
    pub b_prev2: Vec<Vec<f64>>,
    #[serde(rename = "B_prev")]
    pub b_prev: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    pub precision: f64,
    pub controllability: Controllability,
    /// The gain on z = (x - x*, u_{k-1} - u*, u_{k-2} - u*): 6 rows of n + 12.
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
    /// Eigenvalues of the augmented A - B K and A, largest magnitude first.
    pub closed_loop: Vec<[f64; 2]>,
    pub open_loop: Vec<[f64; 2]>,
    /// Runs of the nonlinear plant from kicked sections (`KICK_SIZES`, each sign), open and closed loop.
    pub open_loop_kicks: Vec<KickRun>,
    pub closed_loop_kicks: Vec<KickRun>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|r| m.row(r).iter().copied().collect()).collect()
}

/// The LQR gain of the augmented pair with diagonal weights `q` (section coordinates in their own
/// units, gait weights in `GAIT_SCALE` units) and `r` (`GAIT_SCALE` units), as `linear_design` forms them.
/// The augmented pair (A, B) and the gain K.
type Gain = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

fn lqr(lin: &Linearisation, q: &[f64], r: &[f64]) -> Result<Gain, SimError> {
    let n = lin.dim();
    let (a, b) = lin.augmented();
    let mut qm = DMatrix::zeros(n + GAIT_MEMORY, n + GAIT_MEMORY);
    for (i, w) in q.iter().enumerate() {
        qm[(i, i)] = if i < n { *w } else { w / GAIT_SCALE[(i - n) % 6].powi(2) };
    }
    let rm = DMatrix::from_diagonal(&DVector::from_iterator(6, (0..6).map(|i| r[i] / GAIT_SCALE[i].powi(2))));
    let k = dlqr(&a, &b, &qm, &rm).map_err(SimError::Config)?;
    Ok((a, b, k))
}

/// The linear design at the pitching gait `orbit` (on the map it converged on): A, B_prev2, B_prev,
/// B, their precision, controllability, the LQR gain with weights `q`, `r` (`check_weights`), the closed
/// and open loop's eigenvalues, and with `kicks` the runs of both loops from `KICK_SIZES` of the paper's
/// kick.
pub fn linear_design(orbit: &PitchOrbit, q: &[f64], r: &[f64], kicks: bool) -> Result<PitchDesign, SimError> {
    let (map, x, pat) = (&orbit.map, &orbit.x, &orbit.pattern);
    let n = x.len();
    check_weights(n, q, r)?;
    let lin = linearise(map, x, pat)
        .map_err(|e| SimError::Integration(format!("a perturbed stride failed ({})", e.describe())))?;
    let labels = map.labels(pat);
    let label_refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    let ctrl = controllability(&lin, &label_refs);
    let (a, b, k) = lqr(&lin, q, r)?;
    let runs = |k: Option<&DMatrix<f64>>| -> Vec<KickRun> {
        if !kicks {
            return Vec::new();
        }
        KICK_SIZES.iter().flat_map(|s| [-s, *s]).map(|s| kick_run(map, x, pat, k, s)).collect()
    };
    Ok(PitchDesign {
        scales: section_scales(&labels),
        labels,
        stance_at_section: pattern_name(pat),
        x: x.clone(),
        gait: map.gait.to_array(),
        q: q.to_vec(),
        r: r.to_vec(),
        a: rows(&lin.a),
        b_prev2: rows(&lin.b_prev2),
        b_prev: rows(&lin.b_prev),
        b: rows(&lin.b),
        precision: lin.precision,
        controllability: ctrl,
        k: rows(&k),
        closed_loop: closed_loop(&a, &b, &k).map_err(SimError::Integration)?,
        open_loop: spectrum(&a).map_err(SimError::Integration)?,
        open_loop_kicks: runs(None),
        closed_loop_kicks: runs(Some(&k)),
    })
}

/// The period-1 pitching gait of `cfg`'s gait, as `pitching::report::analyze` finds it: Newton from the
/// point model's period-1 fixed point at the same config made level, else from the settled run.
pub fn find_pitching_gait(cfg: &Config) -> Result<PitchOrbit, String> {
    super::check_supported(cfg).map_err(|e| e.to_string())?;
    let point_cfg = Config { plant: Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let point = find_orbit(&MapSetup::new(&point_cfg), SETTLE_STRIDES)
        .ok()
        .and_then(|o| (o.period == 1).then(|| o.points[0].clone()));
    let map = PitchMap::new(cfg, &cfg.body);
    periodic::find_fixed_point(&map, point.as_deref(), SETTLE_PITCHING)
}

/// One preset's entry of `gait_designs`.
#[derive(Debug, Clone, Serialize)]
pub struct GaitDesign {
    pub gait: String,
    pub found: bool,
    /// How the gait was found, or why not.
    pub note: String,
    pub speed: Option<f64>,
    pub period: Option<f64>,
    pub pitch_amplitude: Option<f64>,
    pub design: Option<PitchDesign>,
    /// Why the design failed at a gait found.
    pub design_error: Option<String>,
}

/// The design at each named preset's pitching gait (`rhex-gym library --config configs/pitching.toml`).
#[derive(Debug, Clone, Serialize)]
pub struct PitchControlReport {
    pub schema: &'static str,
    pub body: Body,
    /// Always false: this report is the design at the named presets; the continuation over speed is
    /// `pitching::library` (`rhex-gym library --speeds`).
    pub speed_continuation: bool,
    pub note: &'static str,
    pub kick: [f64; 3],
    pub kick_sizes: [f64; 4],
    pub recovered_tol: f64,
    pub strides: usize,
    pub gaits: Vec<GaitDesign>,
}

pub const REPORT_NOTE: &str =
    "pitching body: the linear design at each named Table 3 preset's period-1 pitching gait; \
     the library over speed is `--speeds` (pitching::library)";

/// `linear_design` at each preset of `gaits` (its `[gait]` replacing `cfg`'s), with `q` and `r` if
/// given (each gait's section must fit them) and `default_weights` otherwise.
pub fn gait_designs(
    cfg: &Config,
    gaits: &[String],
    q: Option<&[f64]>,
    r: Option<&[f64]>,
    kicks: bool,
) -> Result<PitchControlReport, SimError> {
    if cfg.plant.body != BodyModel::Pitching {
        return Err(SimError::Config(format!(
            "the pitching stride control needs plant.body = \"pitching\" (got \"{}\")",
            cfg.plant.body.name()
        )));
    }
    super::check_supported(cfg)?;
    let mut out = Vec::new();
    for g in gaits {
        crate::params::preset(g)?;
        let mut c = cfg.clone();
        c.gait = GaitSpec { preset: Some(g.clone()), ..Default::default() };
        c.validate()?;
        let mut e = GaitDesign {
            gait: g.clone(),
            found: false,
            note: String::new(),
            speed: None,
            period: None,
            pitch_amplitude: None,
            design: None,
            design_error: None,
        };
        match find_pitching_gait(&c) {
            Err(why) => e.note = format!("no period-1 pitching gait found: {why}"),
            Ok(o) => {
                (e.found, e.note) = (true, o.note.clone());
                (e.speed, e.period, e.pitch_amplitude) = (Some(o.speed), Some(o.period), Some(o.pitch_amplitude()));
                let labels = o.map.labels(&o.pattern);
                let (dq, dr) = default_weights(&labels);
                match linear_design(&o, q.unwrap_or(&dq), r.unwrap_or(&dr), kicks) {
                    Ok(d) => e.design = Some(d),
                    Err(err @ SimError::Config(_)) if q.is_some() || r.is_some() => return Err(err),
                    Err(err) => e.design_error = Some(err.to_string()),
                }
            }
        }
        out.push(e);
    }
    Ok(PitchControlReport {
        schema: "rhex-gym.library.pitching/1",
        body: cfg.body,
        speed_continuation: false,
        note: REPORT_NOTE,
        kick: PAPER_KICK,
        kick_sizes: KICK_SIZES,
        recovered_tol: RECOVERED_TOL,
        strides: BASIN_STRIDES,
        gaits: out,
    })
}
