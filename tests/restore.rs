//! Trust boundaries of the env: a batch restored from bytes (an unpickled `BatchSim`) is checked as
//! construction checks its arguments, and the clock kick records the phase the simulator has.

use serde_json::{json, Value};

use _rhex::batch::Batch;
use _rhex::env::RobotEnv;
use _rhex::params::{preset, Config};
use _rhex::task::{Range, TaskSpec};

fn task() -> TaskSpec {
    let mut t = TaskSpec::default();
    t.perturbation.probability = 0.5;
    t.domain.mass = Some(Range(6.5, 7.5));
    t
}

/// The serde form of a batch of three envs after a few strides, as `BatchSim.__getstate__` writes it.
fn state() -> Value {
    let mut b = Batch::new(3, Config::default(), task(), &[1, 2, 3], 1).unwrap();
    let jog = preset("jogging").unwrap().gait;
    for _ in 0..3 {
        b.step(&[jog; 3], None);
    }
    serde_json::to_value((&b.envs, b.threads())).unwrap()
}

fn restore(v: &Value) -> Result<Batch, String> {
    let (envs, threads): (Vec<RobotEnv>, usize) = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
    Batch::from_envs(envs, threads).map_err(|e| e.to_string())
}

fn set(v: &mut Value, path: &str, x: Value) {
    let mut at = v;
    for key in path.split('.') {
        at = match key.parse::<usize>() {
            Ok(i) => &mut at[i],
            Err(_) => &mut at[key],
        };
    }
    *at = x;
}

#[test]
fn a_valid_state_round_trips_bit_identically() {
    let v = state();
    let mut a = restore(&v).unwrap();
    let mut b = restore(&v).unwrap();
    assert_eq!(serde_json::to_value((&a.envs, a.threads())).unwrap(), v, "restore changes nothing");
    let run = preset("running").unwrap().gait;
    for _ in 0..5 {
        let (ra, rb) = (a.step(&[run; 3], None), b.step(&[run; 3], None));
        for (x, y) in ra.iter().zip(&rb) {
            assert_eq!(x.obs.to_array().map(f64::to_bits), y.obs.to_array().map(f64::to_bits));
            assert_eq!(x.diag.to_array().map(f64::to_bits), y.diag.to_array().map(f64::to_bits));
        }
    }
}

#[test]
fn every_tampered_field_is_refused_with_its_name() {
    // (path in the state, tampered value, what the error must name)
    let cases: Vec<(&str, Value, &str)> = vec![
        ("0.1.base.robot.mass", json!(-5.0), "robot.mass = -5"),
        ("0.1.base.robot.leg_length", json!(0.0), "robot.leg_length = 0"),
        ("0.1.base.robot.gravity", json!(1e300), "robot.gravity"),
        ("0.1.sim.robot.gravity", json!(1e300), "envs[1].sim.robot.gravity"),
        ("0.1.sim.robot.mass", json!(9.5), "sim.robot differs"),
        ("0.1.sim.motor.supply_voltage", json!(-1.0), "sim.motor.supply_voltage"),
        ("0.1.sim.plant.control_rate", json!(1e9), "sim.plant.control_rate"),
        ("0.1.task.fall_height", json!(0.5), "task.fall_height"),
        ("0.1.task.perturbation.probability", json!(2.0), "task.perturbation.probability"),
        ("0.1.domain.mass", json!(-5.0), "domain.mass = -5"),
        ("0.1.overrides.k", json!(0.0), "overrides.k = 0"),
        ("0.1.target_speed", json!(50.0), "target_speed = 50"),
        ("0.1.strides", json!(100000), "strides = 100000"),
        ("0.1.last.obs.3", json!(1e30), "last.obs[3]"),
        ("0.1.sim.x.1", json!(-1.0), "sim.x[1] (height) = -1"),
        ("0.1.sim.contact.0", json!({"Stance": {"foot_y": 1e3, "armed": true}}), "sim.contact[0]"),
        ("0.1.sim.clock.commanded.t_c", json!(100.0), "sim.clock.commanded.t_c = 100"),
        ("0.1.sim.clock.active.1.duty", json!(0.0), "sim.clock.active[1].duty = 0"),
        ("0.1.sim.clock.seg.0.t1", json!(-1e9), "sim.clock.seg[0]"),
        ("0.1.sim.clock.seg.1.a1", json!(1e9), "sim.clock.seg[1]"),
        ("0.1.sim.clock.sweep_start_1", json!(-1e9), "sim.clock.sweep_start_1"),
        ("0.1.sim.next_sub", json!(0), "sim.next_sub = 0"),
        ("0.1.sim.anchor", json!(1e6), "sim.next_sub"),
        ("0.1.sim.td_turn", json!(7), "sim.td_turn = 7"),
        ("1", json!(0), "num_threads = 0"),
        ("1", json!(1_000_000), "num_threads = 1000000"),
        ("0.2.base.robot.c", json!(3.0), "envs[2] has another config"),
    ];
    for (path, x, named) in cases {
        let mut v = state();
        set(&mut v, path, x.clone());
        match restore(&v) {
            Ok(_) => panic!("{path} = {x} was accepted"),
            Err(e) => {
                assert!(e.contains(named), "{path} = {x}: the error {e:?} does not name {named:?}");
                assert!(e.contains("BatchSim state") || !path.starts_with("0."), "{e}");
            }
        }
    }
    let mut v = state();
    set(&mut v, "0", json!([]));
    assert!(restore(&v).err().is_some_and(|e| e.contains("num_envs = 0")));
}

#[test]
fn truncated_and_type_confused_states_are_refused() {
    let text = serde_json::to_string(&state()).unwrap();
    for cut in [0, 1, text.len() / 3, text.len() / 2, text.len() - 1] {
        let r: Result<(Vec<RobotEnv>, usize), _> = serde_json::from_str(&text[..cut]);
        assert!(r.is_err(), "a state cut at {cut} bytes parsed");
    }
    for (path, x) in [
        ("0.0.sim.x", json!("a string")),
        ("0.0.sim.contact.0", json!({"Stance": {"foot_y": "x", "armed": true}})),
        ("0.0.domain.lo_rule", json!("no_such_rule")),
        ("0.0.rng", json!(42)),
        ("0.0.sim.clock.seg.0.kind", json!(3)),
        ("1", json!(-1)),
    ] {
        let mut v = state();
        set(&mut v, path, x.clone());
        assert!(restore(&v).is_err(), "{path} = {x} was accepted");
    }
}

#[test]
fn the_clock_kick_records_the_phase_the_simulator_has() {
    let kick = 0.03;
    let mut t = TaskSpec::default();
    t.perturbation.probability = 1.0;
    t.perturbation.speed = Range::fixed(0.0);
    t.perturbation.heading = Range::fixed(0.0);
    t.perturbation.phase = Range::fixed(kick);
    let mut kicked = RobotEnv::new(Config::default(), t, 7).unwrap();
    let mut calm = RobotEnv::new(Config::default(), TaskSpec::default(), 7).unwrap();
    let jog = preset("jogging").unwrap().gait;
    for stride in 0..5 {
        let r = kicked.step(jog);
        let c = calm.step(jog);
        let td = kicked.sim.last_touchdown().unwrap();
        // The stride ends at the end of the slow sweep that follows the touchdown: that sweep started
        // t_s before the boundary, on the kicked clock.
        let simulated = td.t - (kicked.sim.t() - jog.t_s());
        assert!((td.tau - simulated).abs() < 1e-9, "stride {stride}: recorded {} vs simulated {simulated}", td.tau);
        assert!((r.obs.td_phase - simulated).abs() < 1e-9, "the observation carries the simulated phase");
        if stride == 0 {
            // The same touchdown as the unkicked robot's (the kick comes at it), dt earlier in the sweep.
            let calm_td = calm.sim.last_touchdown().unwrap();
            assert!((td.t - calm_td.t).abs() < 1e-12);
            assert!((td.tau - (c.obs.td_phase - kick)).abs() < 1e-9, "{} vs {}", td.tau, c.obs.td_phase);
        }
    }
}
