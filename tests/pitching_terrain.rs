//! The pitching body on uneven ground (`[terrain]`): flat ground is its exact limit (a step of height 0,
//! or one far ahead, gives the flat strides to the bit), with pitch locked and the hips together it is
//! the point model on the same step, and a body end that meets a raised step is a fall at the time
//! closed-form ballistic flight gives.

use _rhex::params::{Config, PRESETS};
use _rhex::pitching::{next_stride, run_strides, Body, Pitching, Section};
use _rhex::sim::{Sim, Termination, Touchdown};
use _rhex::stride::{self, RunEnd};
use _rhex::terrain::{Terrain, TerrainKind, TerrainSpec};

fn pitching_config() -> (Config, Body) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml");
    _rhex::pitching::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn step(at: f64, height: f64) -> TerrainSpec {
    TerrainSpec { kind: TerrainKind::Step, at, height, ..Default::default() }
}

fn with_terrain(cfg: &Config, t: TerrainSpec) -> Config {
    let mut c = cfg.clone();
    c.terrain = t;
    c
}

fn tight(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    c.plant.rtol = Some(1e-13);
    c.plant.atol = Some(1e-15);
    c
}

/// Every section and counter of `n` strides, and how the run ended.
fn strides(cfg: &Config, body: &Body, n: usize) -> (Vec<(Section, String)>, RunEnd) {
    let mut p = Pitching::new(cfg, body).unwrap();
    let (s, end) = run_strides(&mut p, n);
    (s.iter().map(|s| (s.end, format!("{:?}", s.counters))).collect(), end)
}

#[test]
fn a_zero_step_and_a_step_never_reached_give_the_flat_strides_bit_for_bit() {
    let (cfg, body) = pitching_config();
    let slow = Config { gait: Config::for_preset("slow_walking").unwrap().gait, ..cfg.clone() };
    for (name, c) in [("jogging", &cfg), ("slow_walking", &slow)] {
        let (flat, end) = strides(c, &body, 6);
        assert_eq!(end, RunEnd::Completed, "{name}: six flat strides");
        for t in [step(1.0, 0.0), step(50.0, 0.05), step(50.0, -0.1)] {
            let (s, e) = strides(&with_terrain(c, t.clone()), &body, 6);
            assert_eq!(e, end, "{name} on {t:?}");
            // Sections (every field, pitch and feet included) and the stepping's counters, to the bit.
            assert_eq!(s, flat, "{name} on {t:?}");
        }
        println!("{name}: 6 strides to y = {:.3} m, bit-identical on the zero and the far steps", flat[5].0.y);
    }
}

/// Largest difference between a point-model touchdown and a pitching section (time, speed, heading,
/// phase, position, height, ground under the foot, tripod 2's foot).
fn section_error(a: &Touchdown, b: &Section) -> f64 {
    let p = match (a.p_rel, b.p_rel()) {
        (Some(x), Some(y)) => (x - y).abs(),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    };
    [a.t - b.t, a.v - b.v, a.delta - b.delta, a.tau - b.tau, a.y - b.y, a.z - b.z, a.ground - b.ground]
        .iter()
        .map(|d| d.abs())
        .fold(p, f64::max)
}

/// `n` strides of the point model and of the pitching body on `cfg`: section errors, the last
/// sections, and how each run ended.
fn compare(cfg: &Config, body: &Body, n: usize) -> (Vec<f64>, Option<(Touchdown, Section)>, RunEnd, RunEnd) {
    let mut sim = Sim::new(cfg).unwrap();
    let mut p = Pitching::new(cfg, body).unwrap();
    let mut errs = vec![section_error(&sim.last_touchdown().unwrap(), &p.last_touchdown().unwrap())];
    let mut last = None;
    for _ in 0..n {
        match (stride::next_stride(&mut sim), next_stride(&mut p)) {
            (Ok(a), Ok(b)) => {
                errs.push(section_error(&a.end, &b.end));
                last = Some((a.end, b.end));
            }
            (a, b) => {
                let end = |e: Option<RunEnd>| e.unwrap_or(RunEnd::Completed);
                return (errs, last, end(a.err()), end(b.err()));
            }
        }
    }
    (errs, last, RunEnd::Completed, RunEnd::Completed)
}

#[test]
fn locked_pitch_with_the_hips_together_is_the_point_model_over_a_step() {
    // The point model's three legs act at the COM: the pitching body's limit is theirs with pitch locked
    // and `hip_spacing = 0` (with the hips apart the front foot meets the step before the middle one).
    let body = Body { lock_pitch: true, hip_spacing: 0.0, ..Body::pitching() };
    let at = 0.5;
    let mut crossed = 0;
    for pr in PRESETS.iter() {
        for height in [-0.02, 0.01] {
            let cfg = tight(&with_terrain(&Config::for_preset(pr.name).unwrap(), step(at, height)));
            let (errs, last, ea, eb) = compare(&cfg, &body, 8);
            let worst = errs.iter().cloned().fold(0.0, f64::max);
            println!(
                "{} over a {height} m step: {} strides, worst section error {worst:e}, ends {ea:?} / {eb:?}",
                pr.name,
                errs.len() - 1
            );
            assert_eq!(ea, eb, "{} over {height}: both runs end alike", pr.name);
            assert!(worst <= 1e-9, "{} over {height}: section errors {errs:?}", pr.name);
            if let Some((a, _)) = last {
                if a.foot_y > at {
                    assert_eq!(a.ground, height, "{}: the foot beyond the riser is on the new tread", pr.name);
                    crossed += 1;
                }
            }
        }
    }
    println!("the last section beyond the riser in {crossed} of 10 runs");
    assert_eq!(crossed, 2 * PRESETS.len(), "every run ends with its foot beyond the riser, on the new tread");
}

#[test]
fn with_the_hips_apart_the_locked_body_meets_the_step_leg_by_leg() {
    // A check that the comparison above can fail: the default hip spacing puts the front foot on the
    // raised tread a stride before the middle one, and the strides leave the point model's.
    let body = Body { lock_pitch: true, ..Body::pitching() };
    let cfg = tight(&with_terrain(&Config::for_preset("jogging").unwrap(), step(0.5, 0.01)));
    let (errs, _, _, _) = compare(&cfg, &body, 8);
    let worst = errs.iter().cloned().fold(0.0, f64::max);
    println!("jogging, hips 0.2 m apart, over a 1 cm step: worst section error {worst:e}");
    assert!(worst > 1e-6, "{errs:?}");
}

fn with_gait(cfg: &Config, preset: &str) -> Config {
    Config { gait: Config::for_preset(preset).unwrap().gait, ..cfg.clone() }
}

#[test]
fn the_pitching_body_walks_down_a_two_centimetre_step() {
    let (cfg, body) = pitching_config();
    let (at, drop, n) = (1.0, -0.02, 24);
    // The gaits with a stable period-1 gait under the pitching body (docs/PITCHING.md): past the step the
    // run returns to the flat run's gait, 2 cm lower (the ground is level again, and the gait is
    // entrained to the clock, so stride n of both runs is the same point of the same orbit).
    for preset in ["slow_walking", "medium_walking", "jogging_table3"] {
        let c = with_gait(&cfg, preset);
        let mut flat = Pitching::new(&c, &body).unwrap();
        let (fs, fend) = run_strides(&mut flat, n);
        assert_eq!(fend, RunEnd::Completed, "{preset}: {n} strides on flat ground");
        let mut p = Pitching::new(&with_terrain(&c, step(at, drop)), &body).unwrap();
        let (s, end) = run_strides(&mut p, n);
        let amp = s.iter().map(|s| s.pitch_amplitude()).fold(0.0, f64::max);
        let flat_amp = fs.iter().map(|s| s.pitch_amplitude()).fold(0.0, f64::max);
        println!(
            "{preset} (pitching) down a 2 cm step at {at} m: {} strides, ends {}; largest pitch amplitude {amp:.4} rad \
             (flat {flat_amp:.4})",
            s.len(),
            end.name()
        );
        assert_eq!(end, RunEnd::Completed, "{preset}: walks down the step without falling");
        let (a, b) = (&s[n - 1].end, &fs[n - 1].end);
        assert!(a.y > at + 1.0 && a.ground == drop, "{preset}: {n} strides end on the lower tread ({a:?})");
        let d = [a.v - b.v, (a.z - a.ground) - b.z, a.theta - b.theta, a.omega - b.omega, a.tau - b.tau];
        println!(
            "  stride {n} against flat ground: dv, dz above ground, dtheta, domega, dtau = {:?}",
            d.map(|e| format!("{e:.1e}"))
        );
        assert!(d.iter().all(|e| e.abs() < 1e-4), "{preset}: back on the flat gait, 2 cm lower: {d:?}");
    }
    // The preset of configs/pitching.toml (jogging) has no period-1 gait under the pitching body and falls
    // after 6 strides on flat ground; on the step it falls too (printed, as the report's number).
    let mut p = Pitching::new(&with_terrain(&cfg, step(0.5, drop)), &body).unwrap();
    let (s, end) = run_strides(&mut p, 12);
    println!("jogging (pitching) down a 2 cm step at 0.5 m: {} strides, ends {}", s.len(), end.name());
    if let RunEnd::Terminated(t) = end {
        assert!(matches!(t, Termination::Fall | Termination::LegGeometry), "a named fall: {t:?}");
    }
}

#[test]
fn a_body_end_that_meets_a_raised_step_is_a_fall() {
    let (cfg, body) = pitching_config();
    let (at, height) = (1.0, 0.16);
    let (theta, vy, z): (f64, f64, f64) = (-0.2, 2.0, 0.2);
    let along = 0.5 * body.length * theta.cos();
    let y0 = at - along - 0.02;
    // Nose down: the front end at z - 0.053 m, below the step's top; the feet are 3 cm or more above
    // the ground or below it (not armed), so nothing touches down before the front end reaches the riser.
    let q = [y0, z, vy, 0.0, theta, 0.0];
    let t_hit = (at - y0 - along) / vy;
    let mut p = Pitching::in_flight(&with_terrain(&cfg, step(at, height)), &body, cfg.gait(), 0.0, q).unwrap();
    let stop = p.advance(t_hit + 0.01, false);
    let x = *p.state();
    let front = [x[0] + along, x[1] + 0.5 * body.length * theta.sin()];
    println!("front end at the fall: t = {} (closed form {t_hit}), end at {front:?}", p.t());
    assert_eq!(p.status(), Some(Termination::Fall), "{stop:?}");
    assert!((p.t() - t_hit).abs() < 1e-9, "fall at {} against the ballistic {t_hit}", p.t());
    assert!((front[0] - at).abs() < 1e-9 && front[1] < height, "the front end on the riser's face: {front:?}");
    // The same flight over flat ground (and over the step lowered to the end's height) does not fall then.
    for t in [Terrain::Flat, Terrain::step(at, front[1] - 0.005)] {
        let mut f = Pitching::in_flight(&cfg, &body, cfg.gait(), 0.0, q).unwrap();
        f.set_terrain(t.clone());
        f.advance(t_hit + 0.005, false);
        assert_eq!(f.status(), None, "no fall on {t:?}");
    }
}

#[test]
fn the_terrain_analysis_finds_a_largest_step_for_a_stable_pitching_gait() {
    // `rhex-gym terrain --config configs/pitching.toml` on slow walking (a stable period-1 gait under the
    // pitching body): the largest step down and up are found, and a step just inside each is survived and
    // one just beyond it is not (the bisection's bracket, checked by running it again).
    let (cfg, _) = pitching_config();
    let cfg = with_gait(&cfg, "slow_walking");
    let tol = 1e-3;
    let g = _rhex::pitching::terrain::analyze_gait(&cfg, "slow_walking", tol);
    println!("{}", serde_json::to_string(&g).unwrap());
    assert!(g.periodic && g.survives_flat && g.stable == Some(true), "{}", g.note);
    let map = _rhex::pitching::periodic::PitchMap::new(&cfg, &cfg.body);
    let orbit = _rhex::pitching::periodic::find_fixed_point(&map, None, 100).unwrap();
    for (sign, h) in [(-1.0, g.max_step_down), (1.0, g.max_step_up)] {
        let Some(h) = h else { continue };
        assert!(h > 0.0 && h < 0.17, "{h}");
        assert!(_rhex::pitching::terrain::survives(&orbit, sign * h), "{sign} {h}");
        assert!(!_rhex::pitching::terrain::survives(&orbit, sign * (h + tol)), "{sign} {h} + tol");
    }
}

fn env_task(preset: &str, rough: bool) -> _rhex::task::TaskSpec {
    let mut t = _rhex::task::TaskSpec { initial_gait: preset.to_string(), max_strides: 1000, ..Default::default() };
    if rough {
        t.domain.terrain_height_std = Some(_rhex::task::Range(0.0, 0.01));
        t.domain.terrain_patch_length = Some(_rhex::task::Range(0.1, 0.3));
    }
    t
}

#[test]
fn the_env_runs_the_pitching_body_on_rough_ground_and_its_locked_limit_is_the_point_env() {
    use _rhex::env::RobotEnv;
    use _rhex::params::BodyModel;
    // Rough-ground randomisation reaches the pitching plant through `[terrain]`, as the point plant's:
    // locked, with the hips together, the env is the point model's env on the same episode's ground.
    let p = PRESETS.iter().find(|p| p.name == "slow_walking").unwrap();
    let mut locked = Config::default();
    locked.plant.body = BodyModel::Pitching;
    locked.body.lock_pitch = true;
    locked.body.hip_spacing = 0.0;
    let mut a = RobotEnv::new(Config::default(), env_task(p.name, true), 5).unwrap();
    let mut b = RobotEnv::new(locked, env_task(p.name, true), 5).unwrap();
    assert!(!a.sim.terrain().is_flat() && a.sim.terrain() == b.sim.terrain(), "one rough ground for both");
    let diff = |x: &_rhex::env::StepResult, y: &_rhex::env::StepResult| {
        let (oa, ob) = (x.obs.to_array(), y.obs.to_array());
        oa.iter().zip(ob.iter()).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max)
    };
    let mut worst = diff(&a.last, &b.last);
    for _ in 0..12 {
        let (ra, rb) = (a.step(p.gait), b.step(p.gait));
        assert_eq!((ra.terminated, ra.truncated), (rb.terminated, rb.truncated));
        worst = worst.max(diff(&ra, &rb));
    }
    let y = a.sim.com()[0];
    println!(
        "slow walking, 12 strides on rough ground to y = {y:.3} m: locked pitching env against point env {worst:e}"
    );
    assert!(y > 1.2, "the run reaches the rough stretch (from 1 m)");
    assert!(worst <= 1e-9, "{worst:e}");
    // The free body on the same randomised ground steps, its plant on the episode's ground.
    let mut free = Config::default();
    free.plant.body = BodyModel::Pitching;
    let mut c = RobotEnv::new(free, env_task(p.name, true), 5).unwrap();
    assert_eq!(c.sim.terrain(), a.sim.terrain());
    for _ in 0..12 {
        if c.step(p.gait).terminated {
            break;
        }
    }
    println!("free pitching body, same ground: y = {:.3} m after {} strides", c.sim.com()[0], c.strides);
}
