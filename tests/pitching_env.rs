//! The env under the pitching body (`[plant] body = "pitching"`): with pitch locked it is the point
//! model's env (rewards and the shared observation entries), its results do not depend on the batch
//! size or the thread count, the new domain keys are checked by name (and refused by the point body), a
//! body end touching the ground is a fall, and a restored state is checked.

use _rhex::batch::Batch;
use _rhex::env::{DomainOverride, DomainValue, ResetOptions, RobotEnv, StepResult};
use _rhex::params::{BodyModel, Config, Gait, Numerics, PRESETS};
use _rhex::sim::Termination;
use _rhex::task::{Range, TaskSpec};

fn pitching(lock_pitch: bool) -> Config {
    let mut c = Config::default();
    c.plant.body = BodyModel::Pitching;
    c.body.lock_pitch = lock_pitch;
    c
}

fn task_for(preset: &str) -> TaskSpec {
    TaskSpec { initial_gait: preset.to_string(), max_strides: 1000, ..TaskSpec::default() }
}

/// Largest difference of the rewards and the shared observation entries of two step results.
fn difference(a: &StepResult, b: &StepResult) -> f64 {
    let (oa, ob) = (a.obs.to_array(), b.obs.to_array());
    let (ra, rb) = (a.rewards.to_array(), b.rewards.to_array());
    oa.iter().zip(ob.iter()).chain(ra.iter().zip(rb.iter())).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Steps two envs with the same gaits; the largest difference per stride (reset included).
fn compare(mut a: RobotEnv, mut b: RobotEnv, gaits: &[Gait]) -> Vec<f64> {
    let mut out = vec![difference(&a.last, &b.last)];
    for g in gaits {
        let (ra, rb) = (a.step(*g), b.step(*g));
        assert_eq!((ra.terminated, ra.truncated), (rb.terminated, rb.truncated));
        out.push(difference(&ra, &rb));
    }
    out
}

/// The locked pitching env against the point env at every preset over `strides` strides, in the
/// numerics tier `tier` (`None`: the env's own).
fn locked_against_point(tier: Option<Numerics>, strides: usize) {
    for p in PRESETS.iter() {
        let (mut point, mut locked) = (Config::default(), pitching(true));
        point.plant.numerics = tier;
        locked.plant.numerics = tier;
        let point = RobotEnv::new(point, task_for(p.name), 11).unwrap();
        let locked = RobotEnv::new(locked, task_for(p.name), 11).unwrap();
        let errors = compare(point, locked, &vec![p.gait; strides]);
        let worst = errors.iter().copied().fold(0.0, f64::max);
        assert!(worst <= 1e-9, "{}: locked pitching env differs from the point env by {worst:e}: {errors:?}", p.name);
    }
}

#[test]
fn with_pitch_locked_the_env_is_the_point_models_env_at_every_preset() {
    // The two plants do different arithmetic (three legs against one lumped leg), each to its tier's
    // tolerances per step, and a gait's stride map amplifies a difference stride by stride (running's
    // about twofold a stride: 3e-12 after one stride, 3e-9 after 8 in the env tier, 1.3e-9 after 11 in
    // the analysis tier): both tiers are held to 1e-9 over 5 and 8 strides.
    locked_against_point(None, 5);
    locked_against_point(Some(Numerics::Analysis), 8);
}

#[test]
fn with_pitch_locked_kicks_and_new_gaits_act_as_on_the_point_model() {
    // The touchdown kick (speed, heading, clock) and a change of gait at the stride boundary.
    let mut t = task_for("jogging");
    t.perturbation.probability = 1.0;
    t.perturbation.speed = Range(-0.1, 0.1);
    t.perturbation.heading = Range(-0.05, 0.05);
    t.perturbation.phase = Range(-0.01, 0.01);
    let jog = PRESETS.iter().find(|p| p.name == "jogging").unwrap().gait;
    let run = PRESETS.iter().find(|p| p.name == "running").unwrap().gait;
    let gaits = [jog, jog, run, run, jog, run];
    let point = RobotEnv::new(Config::default(), t.clone(), 5).unwrap();
    let locked = RobotEnv::new(pitching(true), t, 5).unwrap();
    let errors = compare(point, locked, &gaits);
    assert!(errors.iter().all(|e| *e <= 1e-9), "{errors:?}");
}

#[test]
fn the_free_body_pitches_and_appends_pitch_and_pitch_rate() {
    let jog = PRESETS.iter().find(|p| p.name == "jogging").unwrap().gait;
    let mut env = RobotEnv::new(pitching(false), task_for("jogging"), 3).unwrap();
    assert_eq!(env.obs_dim(), 32);
    let mut pitches = Vec::new();
    for _ in 0..6 {
        let r = env.step(jog);
        assert!(!r.terminated, "{r:?}");
        let p = r.pitch.expect("the pitching body's observation has pitch entries");
        // The observation's pitch is the section's (tripod 1's middle-leg touchdown).
        let td = env.sim.pitching().unwrap().last_touchdown().unwrap();
        assert_eq!((p.pitch, p.pitch_rate), (td.theta, td.omega));
        pitches.push(p.pitch);
    }
    // The hip torques' reaction pitches a free body: it is not held level.
    assert!(pitches.iter().any(|p| p.abs() > 1e-3), "{pitches:?}");
    let point = RobotEnv::new(Config::default(), task_for("jogging"), 3).unwrap();
    assert!(point.last.pitch.is_none() && point.obs_dim() == 30);
}

fn dr_task() -> TaskSpec {
    let mut t = task_for("jogging");
    t.max_strides = 6;
    t.perturbation.probability = 0.5;
    t.domain.inertia = Some(Range(0.05, 0.5));
    t.domain.hip_spacing = Some(Range(0.1, 0.25));
    t.domain.mass = Some(Range(6.5, 7.5));
    t
}

/// Every output of 14 strides (autoreset at the episode limit of 6) of env `i` of a batch, as bits.
fn run_batch(n: usize, threads: usize) -> Vec<Vec<u64>> {
    let seeds: Vec<u64> = (0..n as u64).map(|i| 40 + i).collect();
    let mut b = Batch::new(n, pitching(false), dr_task(), &seeds, threads).unwrap();
    let jog = PRESETS.iter().find(|p| p.name == "jogging").unwrap().gait;
    let mut out = vec![Vec::new(); n];
    for _ in 0..14 {
        let rows = b.step_autoreset(&vec![jog; n], _rhex::batch::Autoreset::SameStep, None).unwrap();
        for (i, r) in rows.iter().enumerate() {
            let p = r.row.pitch.unwrap();
            let vals = r.row.obs.to_array().into_iter().chain(p.to_array()).chain(r.row.diag.to_array());
            out[i].extend(vals.map(f64::to_bits));
            out[i].push(r.reward.to_bits());
        }
    }
    out
}

#[test]
fn results_do_not_depend_on_the_batch_size_or_the_thread_count() {
    let one = run_batch(1, 1);
    let eight = run_batch(8, 2);
    let eight_one = run_batch(8, 1);
    assert_eq!(one[0], eight[0]);
    assert_eq!(eight, eight_one);
    // The draws differ between envs (the randomised inertia and hip spacing are in force).
    assert_ne!(eight[0], eight[1]);
}

#[test]
fn the_randomised_inertia_and_hip_spacing_are_the_plants() {
    let mut env = RobotEnv::new(pitching(false), dr_task(), 9).unwrap();
    for seed in 0..5 {
        env.reset(Some(seed)).unwrap();
        let (d, body) = (env.domain, *env.sim.pitching().unwrap().body());
        assert!((0.05..=0.5).contains(&d.inertia) && (0.1..=0.25).contains(&d.hip_spacing), "{d:?}");
        assert_eq!((body.inertia, body.hip_spacing), (d.inertia, d.hip_spacing));
    }
}

fn config_error(r: _rhex::error::Result<RobotEnv>) -> String {
    r.expect_err("accepted").to_string()
}

#[test]
fn the_new_domain_keys_are_checked_by_name() {
    let mut t = task_for("jogging");
    t.domain.inertia = Some(Range(0.0, 0.3));
    let e = config_error(RobotEnv::new(pitching(false), t, 1));
    assert!(e.contains("domain.inertia[0]") && e.contains("0.001"), "{e}");
    let mut t = task_for("jogging");
    t.domain.hip_spacing = Some(Range(0.1, 0.3)); // beyond half the 0.53 m body
    let e = config_error(RobotEnv::new(pitching(false), t, 1));
    assert!(e.contains("task.domain.hip_spacing[1] = 0.3") && e.contains("body.length / 2"), "{e}");
    let e = DomainOverride::default().with(&[("inertia".into(), Some(DomainValue::Number(1e9)))]).unwrap_err();
    assert!(e.to_string().contains("inertia = 1000000000"), "{e}");
    let mut env = RobotEnv::new(pitching(false), task_for("jogging"), 1).unwrap();
    let once =
        ResetOptions { domain: vec![("hip_spacing".into(), Some(DomainValue::Number(0.4)))], ..Default::default() };
    let e = env.reset_with(None, &once).unwrap_err().to_string();
    assert!(e.contains("hip_spacing = 0.4"), "{e}");
    // A valid override is the episode's body.
    let once = ResetOptions { domain: vec![("inertia".into(), Some(DomainValue::Number(2.5)))], ..Default::default() };
    env.reset_with(None, &once).unwrap();
    assert_eq!(env.sim.pitching().unwrap().body().inertia, 2.5);
}

#[test]
fn the_point_body_refuses_the_pitching_keys_by_name() {
    for key in ["inertia", "hip_spacing"] {
        let mut t = task_for("jogging");
        let r = Some(Range(0.1, 0.2));
        if key == "inertia" {
            t.domain.inertia = r;
        } else {
            t.domain.hip_spacing = r;
        }
        let e = config_error(RobotEnv::new(Config::default(), t, 1));
        assert!(e.contains(&format!("task.domain.{key}")) && e.contains("plant.body = \"pitching\""), "{e}");
        let mut env = RobotEnv::new(Config::default(), task_for("jogging"), 1).unwrap();
        let once = ResetOptions { domain: vec![(key.into(), Some(DomainValue::Number(0.1)))], ..Default::default() };
        let e = env.reset_with(None, &once).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("point body"), "{e}");
        let e = env.set_com(&[("pitch".into(), 0.1)]).unwrap_err().to_string();
        assert!(e.contains("state.pitch") && e.contains("point body"), "{e}");
    }
}

#[test]
fn options_the_pitching_plant_lacks_are_refused_by_name() {
    let mut c = pitching(false);
    c.plant.integrator = _rhex::params::Integrator::Dopri5;
    let e = config_error(RobotEnv::new(c, task_for("jogging"), 1));
    assert!(e.contains("plant.integrator") && e.contains("dop853"), "{e}");
    // (Terrain and its randomisation run under the pitching body: tests/pitching_terrain.rs.)
}

#[test]
fn a_body_end_touching_the_ground_is_a_fall() {
    let jog = PRESETS.iter().find(|p| p.name == "jogging").unwrap().gait;
    let mut env = RobotEnv::new(pitching(false), task_for("jogging"), 2).unwrap();
    // Nose down with the front end 8 mm above the ground, turning down at 40 rad/s: the front end reaches
    // the ground within a millisecond, the COM stays up. (The stance legs right a body pitched down at
    // 10 rad/s within 20 ms: they pitch it up at about 470 rad/s^2.)
    let half = 0.5 * env.base.body.length;
    let pitch = -((env.sim.com()[1] - 0.008) / half).asin();
    env.set_com(&[("pitch".into(), pitch), ("pitch_rate".into(), -40.0)]).unwrap();
    let r = env.step(jog);
    assert!(r.terminated && !r.truncated, "{r:?}");
    assert_eq!(r.diag.reason, Termination::code(Some(Termination::Fall)));
    let p = env.sim.pitching().unwrap();
    let [_, z, ..] = env.sim.com();
    let theta = p.state()[4];
    // The COM is well above its fall height; the front end is on the ground.
    assert!(z > env.task.fall_height.max(env.base.plant.min_height) + 0.01, "z = {z}");
    assert!((z + half * theta.sin()).abs() < 1e-9, "front end at {}", z + half * theta.sin());
}

#[test]
fn a_restored_pitching_state_is_checked() {
    let jog = PRESETS.iter().find(|p| p.name == "jogging").unwrap().gait;
    let mut b = Batch::new(2, pitching(false), dr_task(), &[1, 2], 1).unwrap();
    b.step(&[jog; 2], None);
    let good = serde_json::to_value((&b.envs, b.threads())).unwrap();
    let restore = |v: &serde_json::Value| -> Result<Batch, String> {
        let (envs, threads): (Vec<RobotEnv>, usize) = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        Batch::from_envs(envs, threads).map_err(|e| e.to_string())
    };
    let mut again = restore(&good).unwrap();
    assert_eq!(again.step(&[jog; 2], None), b.step(&[jog; 2], None));
    let cases: [(&[&str], serde_json::Value, &str); 7] = [
        (&["sim", "body", "inertia"], serde_json::json!(-1.0), "sim.body.inertia"),
        (&["sim", "body", "inertia"], serde_json::json!(0.3), "sim.body differs"),
        (&["sim", "x", "4"], serde_json::json!(1.4), "rear end below the ground"),
        (&["sim", "x", "4"], serde_json::json!(-1.4), "front end below the ground"),
        (&["domain", "hip_spacing"], serde_json::json!(9.0), "domain.hip_spacing"),
        (&["overrides", "inertia"], serde_json::json!(1e9), "overrides.inertia"),
        (&["sim", "td_turn"], serde_json::json!(5), "sim.td_turn"),
    ];
    for (path, x, named) in cases {
        let mut v = good.clone();
        let mut at = &mut v[0][1];
        for key in path {
            at = match key.parse::<usize>() {
                Ok(i) => &mut at[i],
                Err(_) => &mut at[*key],
            };
        }
        *at = x.clone();
        let e = restore(&v).err().unwrap_or_else(|| panic!("{path:?} = {x} was accepted"));
        assert!(e.contains(named), "{path:?} = {x}: {e}");
    }
    // A pitching plant under a point config is refused (and the pitch entries must match the body).
    let mut v = good.clone();
    v[0][1]["base"]["plant"]["body"] = serde_json::json!("point");
    assert!(restore(&v).is_err());
}

/// The pitching plant keeps the point model's step budget: the motor of tests/robustness.rs (near-zero
/// resistance, a huge torque constant) makes stance too stiff for an explicit stepper, and the stride is
/// cut as `step_budget` (reason 7), a truncation, under either body, instead of crawling inside the call.
#[test]
fn a_plant_too_stiff_for_the_stepper_is_cut_by_the_step_budget_under_the_pitching_body() {
    let stiff = Gait { t_c: 5.0, duty: 0.98, phi_s: 0.01, phi_o: -std::f64::consts::FRAC_PI_2, k_p: 0.0, k_d: 90.83 };
    for body in [BodyModel::Pitching, BodyModel::Point] {
        let mut cfg = pitching(false);
        cfg.plant.body = body;
        cfg.motor.armature_resistance = 0.001;
        cfg.motor.torque_constant = 10.0;
        cfg.motor.speed_constant = 0.0;
        cfg.plant.max_steps_per_stride = 2_000;
        let mut env = RobotEnv::new(cfg, task_for("jogging"), 1).unwrap_or_else(|e| panic!("{body:?}: {e}"));
        let mut r = env.last;
        for _ in 0..3 {
            if r.truncated || r.terminated {
                break;
            }
            r = env.step(stiff);
        }
        assert!(r.truncated && !r.terminated, "{body:?}: {r:?}");
        assert_eq!(r.diag.reason, Termination::code(Some(Termination::StepBudget)), "{body:?}");
    }
}
