//! Stride-map analysis checks: the conservative limit's invariant, fixed points that a fresh
//! simulation keeps, eigenvalues robust to the difference step and the tick, and decay rates that
//! match the largest eigenvalue.

use _rhex::analysis::eigen::{eigen, jacobian, EIGEN_FD_STEP};
use _rhex::analysis::map::{distance, MapSetup};
use _rhex::analysis::periodic::find_orbit;
use _rhex::analysis::recovery::{perturbed, recover, Perturbation};
use _rhex::params::{Config, PdMode, TorqueModel, TouchdownRule, PAPER_GAITS};
use _rhex::sim::Tripod2;
use _rhex::stride::next_stride;
use _rhex::Sim;

fn slip() -> Config {
    let mut c = Config::for_preset("jogging").unwrap();
    c.plant.torque = TorqueModel::Off;
    c.plant.touchdown = TouchdownRule::FixedAngle;
    c.plant.touchdown_angle = -0.3;
    c.robot.c = 0.0;
    c.robot.k = 6000.0;
    c.plant.substeps = 4;
    c
}

#[test]
fn conservative_map_conserves_touchdown_speed_and_has_an_eigenvalue_one() {
    let setup = MapSetup::new(&slip());
    assert!(!setup.clock_driven(), "the clock plays no part in the SLIP: tau is not a coordinate");
    let x = [1.6, -0.25];
    let p = setup.step(&x).unwrap();
    // The touchdown height is fixed by the angle, so energy conservation fixes the speed.
    assert!((p.x[0] - x[0]).abs() < 1e-9, "speed changed by {:e}", p.x[0] - x[0]);
    let j = jacobian(&setup, &x, 1, 1e-6).unwrap();
    assert!((j[(0, 0)] - 1.0).abs() < 1e-6 && j[(0, 1)].abs() < 1e-6, "{j}");
    let ev = _rhex::analysis::eigen::eigenvalues(&j);
    assert!(ev.iter().any(|e| (e[0] - 1.0).abs() < 1e-6 && e[1].abs() < 1e-9), "{ev:?}");
}

#[test]
fn newton_fixed_points_are_fixed_points_of_a_fresh_simulation() {
    for name in PAPER_GAITS {
        let cfg = Config::for_preset(name).unwrap();
        let setup = MapSetup::new(&cfg);
        let orbit = find_orbit(&setup, 100).unwrap();
        assert_eq!(orbit.period, 1, "{name}");
        assert!(orbit.residual <= 1e-9);
        let x = &orbit.points[0];
        // A continuous run (not map restarts) from the fixed point, five strides.
        let t2 = if x.len() == 4 { Tripod2::Stance(x[3]) } else { Tripod2::Flight };
        let mut sim = Sim::at_touchdown(&cfg, cfg.gait(), x[0], x[1], x[2], t2).unwrap();
        for _ in 0..5 {
            let s = next_stride(&mut sim).unwrap();
            let d = distance(&setup.section(&s.end), x);
            assert!(d < 1e-8, "{name}: drifted {d:e} from the fixed point");
            assert!((s.duration() - cfg.gait().t_c).abs() < 1e-8, "entrained to the clock");
        }
    }
}

#[test]
fn eigenvalues_are_robust_to_the_difference_step_and_the_tick() {
    for name in ["jogging", "medium_walking"] {
        let mut cfg = Config::for_preset(name).unwrap();
        let setup = MapSetup::new(&cfg);
        let orbit = find_orbit(&setup, 100).unwrap();
        let e = eigen(&setup, &orbit.points[0], 1, EIGEN_FD_STEP).unwrap();
        assert!(e.precision < 1e-5, "{name}: precision {:e}", e.precision);
        // Central differences err as h^2: if halving the step moves the eigenvalues by `precision`,
        // doubling it moves them by about four times that, plus the map's noise over the step (about
        // 1e-11 / 4e-5, a few 1e-7).
        let double = eigen(&setup, &orbit.points[0], 1, EIGEN_FD_STEP * 2.0).unwrap();
        for (a, b) in e.eigenvalues_abs.iter().zip(&double.eigenvalues_abs) {
            assert!((a - b).abs() <= 6.0 * e.precision + 2e-6, "{name}: step*2 moved |lambda| by {:e}", a - b);
        }
        // Tighter integration: a hundredth of the tolerances.
        let s = cfg.plant.stepping();
        cfg.plant.rtol = Some(s.rtol * 0.01);
        cfg.plant.atol = Some(s.atol * 0.01);
        let fine = MapSetup::new(&cfg);
        let orbit2 = find_orbit(&fine, 100).unwrap();
        let e2 = eigen(&fine, &orbit2.points[0], 1, EIGEN_FD_STEP).unwrap();
        for (a, b) in e.eigenvalues_abs.iter().zip(&e2.eigenvalues_abs) {
            assert!((a - b).abs() < 1e-6, "{name}: tighter numerics moved |lambda| by {:e}", a - b);
        }
    }
}

#[test]
fn a_small_perturbation_decays_at_the_rate_of_the_largest_eigenvalue() {
    for name in ["jogging", "running", "slow_walking"] {
        let cfg = Config::for_preset(name).unwrap();
        let setup = MapSetup::new(&cfg);
        let orbit = find_orbit(&setup, 100).unwrap();
        let lam = eigen(&setup, &orbit.points[0], 1, EIGEN_FD_STEP).unwrap().eigenvalues_abs[0];
        let mut x = perturbed(&setup, &orbit.points[0], &Perturbation { speed: 1e-3, heading: 1e-3, phase: 1e-4 });
        let mut err = Vec::new();
        for _ in 0..12 {
            x = setup.step(&x).unwrap().x;
            err.push(distance(&x, &orbit.points[0]));
        }
        // The longest window, up to stride 12, that stays above the integrator's noise floor (1e-8);
        // it starts no earlier than stride 2, past most of the faster modes.
        let b = err.iter().rposition(|e| *e > 1e-8).unwrap().min(11);
        let a = b.saturating_sub(8).max(1);
        assert!(b >= a + 2, "{name}: too few strides above the noise floor ({err:?})");
        let rate = (err[b] / err[a]).powf(1.0 / (b - a) as f64);
        assert!((rate - lam).abs() < 0.05, "{name}: decay rate {rate} vs |lambda_max| {lam}");
    }
}

#[test]
fn recovery_counts_strides_back_within_one_percent() {
    let cfg = Config::for_preset("jogging").unwrap();
    let setup = MapSetup::new(&cfg);
    let orbit = find_orbit(&setup, 100).unwrap();
    let small = recover(&setup, &orbit, Perturbation { speed: 0.001, heading: 0.0, phase: 0.0 });
    assert_eq!(small.strides, Some(1), "a 0.1% perturbation is within 1% at once");
    let big = recover(&setup, &orbit, Perturbation { speed: 0.4, heading: 0.4, phase: 0.04 });
    let n = big.strides.expect("jogging recovers from the paper's combined perturbation");
    assert!(n > 1 && big.errors[n - 2] > 0.01 && big.errors[n - 1..].iter().all(|e| *e <= 0.01));
}

#[test]
fn attractors_are_classified() {
    use _rhex::analysis::attractor::attractor;
    let jog = attractor(&MapSetup::new(&Config::for_preset("jogging").unwrap()), 600);
    assert_eq!((jog.kind.as_str(), jog.period_strides), ("periodic", Some(1)));
    assert_eq!(jog.td_speed.len(), 600);
    let mut c = Config::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/nonperiodic_leg_force.toml")).unwrap();
    c.plant.lo_rule = _rhex::params::LiftoffRule::LegForce;
    let q = attractor(&MapSetup::new(&c), 3000);
    assert_eq!(q.end, "completed");
    assert!(q.period_strides.is_none() && q.distinct_states > 300, "{} distinct", q.distinct_states);
    let l = q.lyapunov.unwrap();
    assert!(l > 2e-3, "nearby touchdown states separate on this attractor: exponent {l}");
    assert_eq!(q.kind, "chaotic");
}

#[test]
fn adaptive_and_fixed_8khz_agree_on_every_preset_fixed_point_and_eigenvalues() {
    use _rhex::params::{Integrator, PRESETS};
    for p in PRESETS.iter() {
        let cfg = Config::for_preset(p.name).unwrap();
        let mut fixed = cfg.clone();
        fixed.plant.integrator = Integrator::Rk4;
        fixed.plant.substeps = 8;
        let (a, b) = (MapSetup::new(&cfg), MapSetup::new(&fixed));
        let (oa, ob) = (find_orbit(&a, 100).unwrap(), find_orbit(&b, 100).unwrap());
        assert!(oa.residual <= 1e-10 && oa.note.is_empty(), "{}: residual {:e} {}", p.name, oa.residual, oa.note);
        let d = distance(&oa.points[0], &ob.points[0]);
        assert!(d < 1e-9, "{}: fixed points differ by {d:e}", p.name);
        let (ea, eb) =
            (eigen(&a, &oa.points[0], 1, EIGEN_FD_STEP).unwrap(), eigen(&b, &ob.points[0], 1, EIGEN_FD_STEP).unwrap());
        for (x, y) in ea.eigenvalues_abs.iter().zip(&eb.eigenvalues_abs) {
            assert!((x - y).abs() < 1e-6, "{}: |lambda| {x} vs {y}", p.name);
        }
    }
}

/// `configs/slip_stiff.toml` (k = 10^4 N/m per leg) with another leg stiffness, touchdown angle and start
/// near that SLIP's period-1 orbit.
fn stiff_slip(k: f64, angle: f64, speed: f64, heading: f64) -> Config {
    let mut c = Config::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/slip_stiff.toml")).unwrap();
    c.robot.k = k;
    c.plant.touchdown_angle = angle;
    c.initial.speed = Some(speed);
    c.initial.heading = heading;
    c
}

#[test]
fn stiff_slip_analysis_converges_at_the_defaults_with_the_energy_eigenvalue_one() {
    for (k, angle, speed, heading) in
        [(3000.0, -0.35, 1.5, -0.045), (6000.0, -0.3, 2.0, -0.19), (10000.0, -0.3, 3.0, -0.145)]
    {
        let a = _rhex::analysis::analyze(&stiff_slip(k, angle, speed, heading), "stiff_slip");
        assert!(a.periodic && a.period_strides == Some(1), "k = {k}: {}", a.note);
        assert!(a.note.is_empty(), "k = {k}: needed tighter numerics: {}", a.note);
        assert!(a.residual.unwrap() <= 1e-10, "k = {k}: residual {:?}", a.residual);
        let one = a.eigenvalues.iter().map(|e| (e[0] - 1.0).hypot(e[1])).fold(f64::INFINITY, f64::min);
        assert!(one < 1e-6, "k = {k}: nearest eigenvalue to 1 is {one:e} away: {:?}", a.eigenvalues);
    }
}

#[test]
fn a_stall_from_integration_error_is_retried_tighter_or_explained_never_a_spurious_period() {
    // The old default, one RK4 step per 1 ms tick, on a stiff SLIP: Newton stalls at the integration
    // error there (the "period 12" report), and must now retry tighter or say why.
    let mut c = stiff_slip(6000.0, -0.3, 2.0, -0.19);
    c.plant.integrator = _rhex::params::Integrator::Rk4;
    let a = _rhex::analysis::analyze(&c, "stiff_slip_rk4");
    if a.periodic {
        assert_eq!(a.period_strides, Some(1), "{}", a.note);
        let one = a.eigenvalues.iter().map(|e| (e[0] - 1.0).hypot(e[1])).fold(f64::INFINITY, f64::min);
        assert!(one < 1e-6, "{:?}", a.eigenvalues);
        assert!(a.note.contains("substeps") && a.note.contains("stalled"), "{}", a.note);
    } else {
        assert!(a.note.contains("integration error"), "{}", a.note);
        assert!(!a.note.contains("period 12"), "{}", a.note);
    }
}

#[test]
fn zero_order_hold_analysis_says_its_map_jumps() {
    let mut cfg = Config::for_preset("jogging").unwrap();
    let plain = _rhex::analysis::analyze(&cfg, "jogging");
    assert!(!plain.note.contains("zero_order_hold"), "{}", plain.note);
    cfg.plant.pd_mode = PdMode::ZeroOrderHold;
    let zoh = _rhex::analysis::analyze(&cfg, "jogging");
    assert!(zoh.note.contains("pd_mode = zero_order_hold"), "{}", zoh.note);
}
