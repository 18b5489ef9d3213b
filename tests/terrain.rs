//! Terrain checks (issue 16): flat ground is today's plant bit for bit, a step of height 0 changes
//! nothing, energy is conserved over a step down in the conservative limit, a raised step brings the
//! touchdown forward to the analytic parabola time, a foot that meets a riser is caught on it, and rough
//! ground in the env is drawn per episode from the env's own stream (whatever the batch or threads).

use _rhex::batch::{env_seed, Batch};
use _rhex::env::RobotEnv;
use _rhex::params::{preset, Config, Integrator, LiftoffRule, TouchdownRule, PAPER_GAITS};
use _rhex::sim::{Contact, Sample, Stop, StopAt};
use _rhex::stride::run_strides;
use _rhex::task::{Range, TaskSpec};
use _rhex::terrain::{Terrain, TerrainKind, TerrainSpec};
use _rhex::Sim;

mod common;
use common::slip_config;

/// Everything a run leaves behind, as bits: the trajectory samples, the final state and the counters.
fn fingerprint(sim: &Sim) -> Vec<u64> {
    let mut v: Vec<u64> = sim.state().iter().map(|x| x.to_bits()).collect();
    v.push(sim.t().to_bits());
    let c = *sim.counters();
    v.extend([c.steps, c.rhs_evals, c.guard_evals, c.events, c.touchdowns, c.liftoffs, c.rejected_steps]);
    for s in sim.record().unwrap() {
        let Sample { t, y, z, vy, vz, phi, zeta, tau, power, .. } = *s;
        v.extend([t, y, z, vy, vz, phi[0], phi[1], zeta[0], zeta[1], tau[0], tau[1], power].map(f64::to_bits));
    }
    v
}

fn run(c: &Config, terrain: Option<Terrain>, strides: usize) -> Vec<u64> {
    let mut sim = Sim::new(c).unwrap();
    // Both runs go through set_terrain (which re-evaluates the guards, a count in the fingerprint).
    sim.set_terrain(terrain.unwrap_or(Terrain::Flat));
    sim.start_recording();
    run_strides(&mut sim, strides);
    fingerprint(&sim)
}

fn configs() -> Vec<Config> {
    let mut out = Vec::new();
    for name in PAPER_GAITS {
        for integ in [Integrator::Dop853, Integrator::Dopri5, Integrator::Rk4] {
            let mut c = Config::for_preset(name).unwrap();
            c.plant.integrator = integ;
            out.push(c);
        }
    }
    out
}

#[test]
fn flat_ground_through_the_general_tread_code_is_bit_identical() {
    // One level tread at height 0, kept unmerged, takes the tread arithmetic (clearance, foothold,
    // local fall height) that every non-flat profile takes: it must give flat ground's bits exactly.
    let level = Terrain::Treads { edges: vec![], heights: vec![0.0] };
    for c in configs() {
        let flat = run(&c, None, 8);
        assert!(flat.len() > 100);
        let same = flat == run(&c, Some(level.clone()), 8);
        assert!(same, "{:?} {:?}: the level tread differs from flat ground", c.gait.preset, c.plant.integrator);
    }
}

#[test]
fn a_step_of_height_zero_changes_nothing() {
    for c in configs() {
        let flat = run(&c, None, 6);
        let mut z = c.clone();
        z.terrain = TerrainSpec { kind: TerrainKind::Step, at: 0.5, height: 0.0, ..Default::default() };
        assert_eq!(*Sim::new(&z).unwrap().terrain(), Terrain::Flat);
        assert!(flat == run(&z, None, 6), "a zero step changes the run");
        // Stairs whose treads are all at 0 likewise.
        z.terrain =
            TerrainSpec { kind: TerrainKind::Stairs, lengths: vec![0.3; 4], heights: vec![0.0; 4], ..z.terrain };
        assert!(flat == run(&z, None, 6), "zero stairs change the run");
    }
}

/// The classic SLIP (no damping, no hip torque, fixed touchdown angle): the conservative limit.
fn slip() -> Config {
    let mut c = slip_config(TouchdownRule::FixedAngle);
    c.plant.lo_rule = LiftoffRule::LegForce;
    c
}

#[test]
fn energy_is_conserved_over_a_step_down() {
    for integ in [Integrator::Rk5, Integrator::Dop853] {
        let mut c = slip();
        c.plant.integrator = integ;
        c.plant.substeps = 4;
        c.plant.rtol = Some(1e-12);
        c.plant.atol = Some(1e-14);
        let drop = -0.03;
        c.terrain = TerrainSpec { kind: TerrainKind::Step, at: 0.4, height: drop, ..Default::default() };
        let mut sim = Sim::new(&c).unwrap();
        let (m, g) = (c.robot.mass, c.robot.gravity);
        let ke = |s: &Sim| 0.5 * m * (s.state()[2] * s.state()[2] + s.state()[3] * s.state()[3]);
        let pe = |s: &Sim| m * g * s.state()[1];
        let (ke0, pe0) = (ke(&sim), pe(&sim));
        // Touchdowns until a foot stands on the lower tread (a touchdown is at rest length: no spring
        // energy), then compare there.
        let mut landed_low = false;
        for _ in 0..12 {
            let stop = sim.to_next_touchdown(2.0);
            if stop != Stop::Touchdown1 {
                break;
            }
            if let Contact::Stance { foot_z, .. } = sim.contact()[0] {
                if foot_z == drop {
                    landed_low = true;
                    break;
                }
            }
        }
        assert!(landed_low, "{integ:?}: tripod 1 never landed on the lower tread ({:?})", sim.status());
        assert!(sim.contact()[1].foot().is_none_or(|f| f[1] == drop));
        let (pe_lost, ke_gained) = (pe0 - pe(&sim), ke(&sim) - ke0);
        // The COM has gone down by about the step (the touchdown height is the same above each tread).
        assert!((pe_lost - m * g * 0.03).abs() < 1e-6 * pe0, "{integ:?}: PE lost {pe_lost}");
        assert!(
            (pe_lost - ke_gained).abs() < 1e-8 * (ke0 + pe0),
            "{integ:?}: PE lost {pe_lost} vs KE gained {ke_gained}"
        );
    }
}

/// A robot in flight at height `z0` going forward at `vy` with vertical speed `vz`, legs at a fixed angle.
fn in_flight(integ: Integrator, z0: f64, vy: f64, vz: f64) -> Sim {
    in_flight_at(integ, -0.2, z0, vy, vz)
}

fn in_flight_at(integ: Integrator, angle: f64, z0: f64, vy: f64, vz: f64) -> Sim {
    in_flight_with(slip(), integ, angle, z0, vy, vz)
}

fn in_flight_with(mut c: Config, integ: Integrator, angle: f64, z0: f64, vy: f64, vz: f64) -> Sim {
    c.plant.touchdown_angle = angle;
    c.plant.integrator = integ;
    let mut sim = Sim::new(&c).unwrap();
    sim.launch_at([1.0, z0, vy, vz]);
    sim
}

#[test]
fn a_raised_step_brings_the_touchdown_forward_to_the_analytic_parabola_time() {
    let (z0, vy, vz, g, l, angle) = (0.25, 0.5, 0.3, 9.8, 0.17, -0.2f64);
    for integ in [Integrator::Dop853, Integrator::Rk4] {
        let mut times = Vec::new();
        for h in [0.0, 0.04] {
            // The foot lands well beyond the riser at 0.8 (on the raised tread when h > 0).
            let fall = z0 - l * angle.cos() - h;
            let t_an = (vz + (vz * vz + 2.0 * g * fall).sqrt()) / g;
            for (delta, landed) in [(-1e-9, false), (1e-9, true)] {
                let mut sim = in_flight(integ, z0, vy, vz);
                sim.set_terrain(Terrain::step(0.8, h));
                let t0 = sim.t();
                sim.advance(t0 + t_an + delta, StopAt::default());
                assert_eq!(sim.contact()[1].in_stance(), landed, "{integ:?} h = {h}: touchdown by {t_an} +- 1e-9 s");
                if landed {
                    let foot = sim.contact()[1].foot().unwrap();
                    assert_eq!(foot[1], h, "the foot stands at the tread's height");
                    let y_foot = 1.0 + vy * t_an - l * angle.sin();
                    assert!((foot[0] - y_foot).abs() < 1e-8, "{integ:?}: foot at {} vs {y_foot}", foot[0]);
                }
            }
            times.push(t_an);
        }
        assert!(times[1] < times[0] - 0.01, "the raised step is met earlier");
    }
}

#[test]
fn a_foot_that_meets_a_riser_is_caught_on_its_face() {
    // Falling slowly towards a tall step just ahead of the foot: the foot hits the riser first.
    let (z0, vy, l, angle) = (0.2, 0.6, 0.17, -0.2f64);
    let y_foot0 = 1.0 - l * angle.sin();
    let riser = y_foot0 + 0.03;
    let t_hit = 0.03 / vy;
    let z_foot_hit = z0 - l * angle.cos() - 0.5 * 9.8 * t_hit * t_hit;
    assert!(z_foot_hit > 0.0 && z_foot_hit < 0.1);
    for integ in [Integrator::Dop853, Integrator::Rk4] {
        let mut sim = in_flight(integ, z0, vy, 0.0);
        sim.set_terrain(Terrain::step(riser, 0.1));
        let t0 = sim.t();
        sim.advance(t0 + t_hit - 1e-9, StopAt::default());
        assert!(!sim.contact()[1].in_stance());
        sim.advance(t0 + t_hit + 1e-9, StopAt::default());
        let foot = sim.contact()[1].foot().expect("caught on the riser");
        assert_eq!(foot[0], riser);
        assert!((foot[1] - z_foot_hit).abs() < 1e-8, "{integ:?}: foot at height {} vs {z_foot_hit}", foot[1]);
    }
}

#[test]
fn a_fall_is_measured_against_the_local_ground() {
    let c = Config::default();
    // A body gliding at a fixed height (legs trailing behind) falls exactly when it reaches a riser
    // that puts the ground under it within plant.min_height.
    let mut weightless = slip();
    weightless.robot.gravity = 1e-9;
    let mut sim = in_flight_with(weightless, Integrator::Dop853, 0.5, 0.2, 0.5, 0.0);
    sim.set_terrain(Terrain::step(1.1, 0.2 - c.plant.min_height + 0.01));
    let t0 = sim.t();
    let stop = sim.advance(t0 + 0.5, StopAt::default());
    assert!(matches!(stop, Stop::Terminated(_)), "{stop:?}");
    assert!((sim.t() - t0 - 0.2).abs() < 1e-6, "fall at the riser, {} s", sim.t() - t0);
}

fn rough_task() -> TaskSpec {
    let mut task = TaskSpec::default();
    task.domain.terrain_height_std = Some(Range(0.005, 0.015));
    task.domain.terrain_patch_length = Some(Range(0.1, 0.3));
    task
}

/// Every bit of env `i`'s results over `strides` steps (resets included) in a batch of `n` seeded
/// from `seed` on `threads` threads, with the ground it ran on.
fn rough_run(n: usize, i: usize, seed: u64, threads: usize, strides: usize) -> (Vec<u64>, Vec<Terrain>) {
    let seeds: Vec<u64> = (0..n).map(|k| env_seed(seed, k)).collect();
    let mut b = Batch::new(n, Config::default(), rough_task(), &seeds, threads).unwrap();
    let jog = preset("jogging").unwrap().gait;
    let (mut bits, mut grounds) = (Vec::new(), vec![b.envs[i].sim.terrain().clone()]);
    for _ in 0..strides {
        let r = b.step(&vec![jog; n], None)[i];
        bits.extend(
            r.obs.to_array().iter().chain(&r.rewards.to_array()).chain(&r.diag.to_array()).map(|v| v.to_bits()),
        );
        if r.terminated || r.truncated {
            let mask: Vec<bool> = (0..n).map(|k| k == i).collect();
            b.reset(None, Some(&mask)).unwrap();
            grounds.push(b.envs[i].sim.terrain().clone());
        }
    }
    (bits, grounds)
}

#[test]
fn random_steps_are_deterministic_per_seed_whatever_the_batch_and_threads() {
    let (alone, ground) = rough_run(1, 0, 12, 1, 60);
    assert!(matches!(ground[0], Terrain::Treads { .. }), "the episode runs on rough ground");
    assert_eq!((alone.clone(), ground.clone()), rough_run(4, 2, 10, 1, 60), "env 2 of a batch seeded 10 is seed 12");
    assert_eq!((alone.clone(), ground.clone()), rough_run(4, 2, 10, 2, 60), "two threads");
    let (other, other_ground) = rough_run(1, 0, 13, 1, 60);
    assert_ne!(ground[0], other_ground[0], "another seed, another ground");
    assert_ne!(alone, other);
}

#[test]
fn each_rough_episode_draws_its_own_ground_and_reports_it() {
    let mut env = RobotEnv::new(Config::default(), rough_task(), 3).unwrap();
    let first = env.sim.terrain().clone();
    let std = env.last.diag.terrain_height_std;
    assert!((0.005..=0.015).contains(&std), "height std {std} drawn from the range");
    let l = env.last.diag.terrain_patch_length;
    assert!((0.1..=0.3).contains(&l), "mean tread length {l}");
    env.reset(None).unwrap();
    assert_ne!(*env.sim.terrain(), first);
    // On flat ground nothing is drawn for the terrain: the same seed gives the same episode as a task
    // without the terrain options.
    let flat = RobotEnv::new(Config::default(), TaskSpec::default(), 3).unwrap();
    assert_eq!(*flat.sim.terrain(), Terrain::Flat);
    assert_eq!(flat.last.diag.terrain_height_std, 0.0);
    // The info's ground heights are those of the ground the robot runs on.
    let jog = preset("jogging").unwrap().gait;
    let mut env = RobotEnv::new(Config::default(), rough_task(), 5).unwrap();
    let mut changes = 0;
    for _ in 0..40 {
        let r = env.step(jog);
        let td = env.sim.last_touchdown().unwrap();
        assert_eq!(r.diag.td_ground, env.sim.terrain().height(td.foot_y));
        assert_eq!(r.obs.ground_ahead, 0.0, "no terrain sensor by default");
        changes += (r.obs.td_ground_change != 0.0) as usize;
        if r.terminated || r.truncated {
            break;
        }
    }
    assert!(changes > 3, "the legs feel the ground change ({changes} strides)");
    let mut task = rough_task();
    task.terrain_sensor = true;
    let mut env = RobotEnv::new(Config::default(), task, 5).unwrap();
    let r = env.step(jog);
    assert_eq!(r.obs.ground_ahead, r.diag.next_ground - r.diag.td_ground);
}

#[test]
fn a_rough_batch_round_trips_through_its_serde_form() {
    let seeds = [1, 2, 3];
    let mut b = Batch::new(3, Config::default(), rough_task(), &seeds, 1).unwrap();
    let jog = preset("jogging").unwrap().gait;
    for _ in 0..5 {
        b.step(&[jog; 3], None);
    }
    let v = serde_json::to_value((&b.envs, b.threads())).unwrap();
    let (envs, threads): (Vec<RobotEnv>, usize) = serde_json::from_value(v.clone()).unwrap();
    let mut c = Batch::from_envs(envs, threads).unwrap();
    let (ra, rc) = (b.step(&[jog; 3], None), c.step(&[jog; 3], None));
    assert_eq!(ra, rc);
}

#[test]
fn the_largest_survivable_step_is_stable_under_a_halved_bisection_tolerance() {
    use _rhex::analysis::{find_orbit, terrain, MapSetup};
    let setup = MapSetup::new(&Config::for_preset("running").unwrap());
    let orbit = find_orbit(&setup, 100).unwrap();
    let x = &orbit.points[0];
    // The map with a ground input at h = 0 is the flat map: the fixed point maps to itself.
    let p0 = terrain::step_onto(&setup, x, 0.0).unwrap();
    assert!(_rhex::stride::distance(&p0, x) < 1e-8, "{p0:?} vs {x:?}");
    let tol = 1e-3;
    let up = terrain::largest_step(&setup, x, 1.0, tol).expect("a step up that running cannot take");
    let up_half = terrain::largest_step(&setup, x, 1.0, 0.5 * tol).unwrap();
    assert!((up - up_half).abs() <= tol, "{up} vs {up_half}");
    // It is a boundary: survived there, not a tolerance above it.
    assert!(terrain::survives(&setup, x, up) && !terrain::survives(&setup, x, up + tol));
    assert!(up > 0.02 && up < 0.17, "{up}");
    // dP/dh is converged in its difference step.
    let (a, b) =
        (terrain::ground_derivative(&setup, x, 1e-4).unwrap(), terrain::ground_derivative(&setup, x, 5e-5).unwrap());
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 1e-3 * scale), "{a:?} vs {b:?}");
}

#[test]
fn the_error_controlled_and_the_fine_fixed_stepper_land_on_the_same_treads() {
    // No touchdown is missed by the closed-form flight and dense-output searches, also where a foot
    // clips a tread's corner (running, seed 1, stride 8: a riser caught 0.3 mm below the tread's top,
    // which the search missed before the corner term of `flight_guard_curvature`): dop853 and RK4 at a
    // 16x finer tick put every foot on the same tread at the same time, to the chaos of a near-fall.
    for name in ["jogging", "running"] {
        for seed in [1, 2, 3] {
            let mut c = Config::for_preset(name).unwrap();
            c.terrain = TerrainSpec {
                kind: TerrainKind::RandomSteps,
                height_std: 0.01,
                patch_length: [0.05, 0.2],
                extent: 20.0,
                seed,
                ..Default::default()
            };
            let footholds = |integ: Integrator, rate: f64| {
                let mut c = c.clone();
                c.plant.integrator = integ;
                c.plant.control_rate = rate;
                let mut sim = Sim::new(&c).unwrap();
                let (strides, end) = run_strides(&mut sim, 12);
                (strides.iter().map(|s| (s.end.t, s.end.foot_y, s.end.ground)).collect::<Vec<_>>(), end)
            };
            let ((a, end_a), (b, end_b)) = (footholds(Integrator::Dop853, 1000.0), footholds(Integrator::Rk4, 16000.0));
            assert!(a.len() >= 6, "{name} seed {seed}: {} strides", a.len());
            assert_eq!((a.len(), end_a), (b.len(), end_b), "{name} seed {seed}");
            for (x, y) in a.iter().zip(&b) {
                let d = [(x.0 - y.0).abs(), (x.1 - y.1).abs(), (x.2 - y.2).abs()];
                assert!(d.iter().all(|&e| e < 1e-3), "{name} seed {seed}: {x:?} vs {y:?}");
            }
        }
    }
}

#[test]
fn a_state_below_the_start_level_passes_the_restore_checks_against_its_local_ground() {
    // Jogging down a 15 cm step: on the lower tread the COM is below the start level's fall height but
    // well above its own ground, and its stance feet are at -0.15 m. The restore checks measure both
    // against the local ground, as the simulator does.
    let mut c = Config::for_preset("jogging").unwrap();
    c.terrain = TerrainSpec { kind: TerrainKind::Step, at: 0.5, height: -0.15, ..TerrainSpec::default() };
    let mut sim = Sim::new(&c).unwrap();
    let (strides, end) = run_strides(&mut sim, 12);
    assert!(sim.status().is_none(), "jogging survives the step ({} strides, {end:?})", strides.len());
    assert!(sim.state()[0] > 1.0 && sim.state()[1] < c.plant.min_height, "on the lower tread: {:?}", sim.state());
    assert!(sim.contact().iter().any(|k| matches!(k, Contact::Stance { foot_z, .. } if *foot_z == -0.15)));
    sim.check_invariants(10.0).unwrap();
}
