//! Robustness of the stepping core: arbitrary parameters and states never panic, hang or return a
//! non-finite state without saying so; Zeno-like event cascades end within a bounded count.
//!
//! The random sweep is a fuzz harness on stable Rust: `RHEX_FUZZ_CASES` sets the number of cases
//! (default 2000 in CI; `make fuzz` runs 10^5).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use _rhex::params::{Config, Gait, Integrator, LiftoffRule, PdMode, TorqueModel, TouchdownRule};
use _rhex::sim::{Stop, StopAt, Termination, Tripod2};
use _rhex::stride::{run_strides, RunEnd};
use _rhex::Sim;

/// A value that is usually plausible, sometimes extreme, sometimes not a number at all.
fn wild(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    match rng.random_range(0..80) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => -f64::INFINITY,
        3 => 0.0,
        4 => -rng.random_range(0.0..1e3),
        5 => rng.random_range(0.0..1e12),
        6 => f64::MIN_POSITIVE,
        _ => rng.random_range(lo..hi),
    }
}

fn random_config(rng: &mut ChaCha8Rng) -> Config {
    let mut c = Config::for_preset(["slow_walking", "jogging", "running"][rng.random_range(0..3)]).unwrap();
    c.robot.k = wild(rng, 200.0, 20000.0);
    c.robot.c = wild(rng, 0.0, 200.0);
    c.robot.mass = wild(rng, 0.5, 30.0);
    c.motor.supply_voltage = wild(rng, 1.0, 60.0);
    c.plant.lo_rule = LiftoffRule::ALL[rng.random_range(0..LiftoffRule::COUNT)];
    c.plant.torque = if rng.random_bool(0.1) { TorqueModel::Off } else { TorqueModel::Motor };
    c.plant.touchdown = if rng.random_bool(0.1) { TouchdownRule::FixedAngle } else { TouchdownRule::Clock };
    c.plant.pd_mode = if rng.random_bool(0.2) { PdMode::ZeroOrderHold } else { PdMode::Continuous };
    c.plant.integrator = Integrator::ALL[rng.random_range(0..Integrator::COUNT)];
    let rtol = 10f64.powf(rng.random_range(-13.0..-4.0));
    c.plant.rtol = Some(rtol);
    c.plant.atol = Some(rtol * 10f64.powf(rng.random_range(-3.0..0.0)));
    c.plant.control_rate = wild(rng, 200.0, 5000.0);
    c
}

fn random_gait(rng: &mut ChaCha8Rng) -> Gait {
    Gait {
        t_c: wild(rng, 0.05, 2.0),
        duty: wild(rng, 0.01, 0.99),
        phi_s: wild(rng, 0.01, 3.1),
        phi_o: wild(rng, -1.5, 1.5),
        k_p: wild(rng, 0.0, 300.0),
        k_d: wild(rng, 0.0, 20.0),
    }
}

#[test]
fn arbitrary_parameters_and_states_never_panic_or_hide_a_nan() {
    let cases: usize = std::env::var("RHEX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000);
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let (mut ran, mut rejected, mut terminated) = (0, 0, 0);
    for case in 0..cases {
        let cfg = random_config(&mut rng);
        let gait = random_gait(&mut rng);
        let (v, d, tau) = (wild(&mut rng, 0.0, 3.0), wild(&mut rng, -1.4, 1.4), wild(&mut rng, -0.05, 0.05));
        if cfg.validate().is_err() {
            rejected += 1;
            assert!(Sim::new(&cfg).is_err(), "case {case}: an invalid config must not build a robot");
            continue;
        }
        let t2 = if rng.random_bool(0.3) { Tripod2::Stance(wild(&mut rng, -0.2, 0.2)) } else { Tripod2::Auto };
        let mut sim = match Sim::at_touchdown(&cfg, gait, v, d, tau, t2) {
            Ok(s) => s,
            Err(_) => {
                rejected += 1;
                continue;
            }
        };
        if sim.command(random_gait(&mut rng)).is_err() {
            rejected += 1;
        }
        ran += 1;
        let t_end = sim.t() + 2.0;
        match sim.advance(t_end, StopAt::default()) {
            Stop::Terminated(_) => terminated += 1,
            Stop::Time => {
                assert!(sim.state().iter().all(|x| x.is_finite()), "case {case}: non-finite state not reported")
            }
            other => panic!("case {case}: unexpected stop {other:?}"),
        }
        assert!(sim.events_in_stride() <= sim.plant().max_events_per_stride + 2, "case {case}: unbounded events");
    }
    eprintln!("fuzz: {cases} cases, {ran} ran ({terminated} terminated), {rejected} rejected with an error");
    assert!(ran > cases / 10 && rejected > cases / 10, "the generator must exercise both paths");
}

#[test]
fn a_zeno_bounce_ends_in_a_bounded_number_of_events() {
    // A damped leg hopping in place: each bounce loses a fixed fraction of its energy, so the bounces
    // accumulate in finite time (Zeno). The storm guard or the arming rule must end it.
    let mut c = Config::for_preset("jogging").unwrap();
    c.plant.torque = TorqueModel::Off;
    c.plant.touchdown = TouchdownRule::FixedAngle;
    c.plant.touchdown_angle = 0.0;
    c.plant.lo_rule = LiftoffRule::LegForce;
    c.robot.c = 60.0;
    c.initial.speed = Some(0.8);
    c.initial.heading = -1.5;
    let mut sim = Sim::new(&c).unwrap();
    let (strides, end) = run_strides(&mut sim, 1000);
    assert!(strides.len() < 1000, "a Zeno cascade cannot go on for 1000 strides: {end:?}");
    match end {
        RunEnd::Terminated(Termination::EventStorm) => {
            assert!(sim.events_in_stride() <= c.plant.max_events_per_stride + 2)
        }
        RunEnd::Terminated(_) | RunEnd::NoTouchdown => {}
        RunEnd::Completed => unreachable!(),
    }
    assert!(sim.counters().events < 100_000);
}

/// Every leaf of a JSON value, as a path of keys and indices.
fn leaves(v: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        serde_json::Value::Array(a) if !a.is_empty() => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(v: &'a mut serde_json::Value, path: &[String]) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, k| match k.parse::<usize>() {
        Ok(i) => &mut v[i],
        Err(_) => &mut v[k.as_str()],
    })
}

#[test]
fn restored_states_run_or_are_refused_never_panic_or_hang() {
    use _rhex::batch::Batch;
    use _rhex::env::RobotEnv;
    use _rhex::task::TaskSpec;
    use serde_json::json;

    let cases: usize = std::env::var("RHEX_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000) / 4;
    let mut task = TaskSpec::default();
    task.perturbation.probability = 0.5;
    let mut batch = Batch::new(2, Config::default(), task, &[4, 5], 1).unwrap();
    let jog = Config::default().gait();
    for _ in 0..3 {
        batch.step(&[jog; 2], None);
    }
    let valid = serde_json::to_value((&batch.envs, batch.threads())).unwrap();
    let mut paths = Vec::new();
    leaves(&valid, &mut Vec::new(), &mut paths);
    let mut rng = ChaCha8Rng::seed_from_u64(20261215);
    let (mut ran, mut refused) = (0, 0);
    for case in 0..cases {
        let mut v = valid.clone();
        let mut edits = Vec::new();
        for _ in 0..rng.random_range(1..4) {
            let p = &paths[rng.random_range(0..paths.len())];
            let x = wild(&mut rng, -2.0, 2.0);
            let new = match rng.random_range(0..8) {
                0 => json!(null),
                1 => json!("x"),
                2 => json!(rng.random_range(0u64..u64::MAX)),
                3 => json!([x]),
                _ if x.is_finite() => json!(x),
                _ => json!(1e300),
            };
            edits.push((p.join("."), new.clone()));
            *at(&mut v, p) = new;
        }
        let parsed: Result<(Vec<RobotEnv>, usize), _> = serde_json::from_value(v);
        let restored = parsed.ok().and_then(|(envs, threads)| Batch::from_envs(envs, threads).ok());
        let Some(mut b) = restored else {
            refused += 1;
            continue;
        };
        ran += 1;
        for r in b.step(&vec![jog; b.len()], None) {
            let values = [&r.obs.to_array()[..], &r.diag.to_array(), &r.rewards.to_array()].concat();
            let bad: Vec<usize> = (0..values.len()).filter(|&i| !values[i].is_finite()).collect();
            assert!(bad.is_empty(), "case {case}: non-finite entries {bad:?} after {edits:?}");
        }
    }
    eprintln!("restore fuzz: {cases} cases, {ran} restored and ran a stride, {refused} refused with an error");
    assert!(ran > cases / 20 && refused > cases / 20, "the mutations must exercise both paths");
}

/// A motor of near-zero resistance and a huge torque constant makes stance too stiff for an explicit
/// stepper: without a budget one stride took 10^9 evaluations and minutes inside one call (a review
/// found it through `BatchSim.step`). The stride is cut as `step_budget`, a truncation.
#[test]
fn a_plant_too_stiff_for_the_stepper_is_cut_by_the_step_budget() {
    let mut c = Config::for_preset("jogging").unwrap();
    c.motor.armature_resistance = 0.001;
    c.motor.torque_constant = 10.0;
    c.motor.speed_constant = 0.0;
    c.plant.max_steps_per_stride = 5_000;
    let stiff = Gait { t_c: 5.0, duty: 0.98, phi_s: 0.01, phi_o: -std::f64::consts::FRAC_PI_2, k_p: 0.0, k_d: 90.83 };
    let mut sim = Sim::new(&c).unwrap();
    sim.command(stiff).unwrap();
    let (_, end) = run_strides(&mut sim, 3);
    assert_eq!(end, RunEnd::Terminated(Termination::StepBudget), "{end:?}");
    assert!(!Termination::StepBudget.is_terminal(), "a numerical limit truncates, it does not terminate");
    let steps = sim.counters().steps + sim.counters().rejected_steps;
    assert!(steps <= 3 * 5_001, "{steps} steps");
    // The paper's gaits stay far inside the default budget.
    for name in ["slow_walking", "jogging", "running"] {
        let mut sim = Sim::new(&Config::for_preset(name).unwrap()).unwrap();
        let (strides, end) = run_strides(&mut sim, 3);
        assert_eq!((strides.len(), end), (3, RunEnd::Completed), "{name}");
        assert!(sim.counters().steps < 3 * 1_000, "{name}: {} steps", sim.counters().steps);
    }
}
