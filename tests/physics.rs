//! Physics checks against independently known facts: conservation in the conservative limit, the exact
//! flight parabola, work-energy balance, convergence under a smaller tick, and clock entrainment.
#![allow(clippy::needless_range_loop)]

use _rhex::params::{Config, Integrator, LiftoffRule, PdSign, TorqueModel, TouchdownRule, PAPER_GAITS, PRESETS};
use _rhex::sim::{Contact, Stop, StopAt};
use _rhex::stride::{run_strides, summarise, RunEnd};
use _rhex::Sim;

mod common;
use common::slip_config;

#[test]
fn conservative_limit_conserves_energy_through_stance_flight_and_events() {
    for td in [TouchdownRule::FixedAngle, TouchdownRule::Clock] {
        for rule in [LiftoffRule::VerticalForce, LiftoffRule::LegForce] {
            let mut c = slip_config(td);
            if td == TouchdownRule::Clock {
                // A faster clock brings a leg round before the unpowered body falls.
                c.gait.preset = Some("jogging_table3".into());
            }
            c.plant.lo_rule = rule;
            c.plant.substeps = 4;
            c.plant.integrator = Integrator::Rk5;
            let mut sim = Sim::new(&c).unwrap();
            sim.start_recording();
            let e0 = sim.mechanical_energy();
            let (strides, end) = run_strides(&mut sim, 6);
            // The conservative SLIP is unstable and may fall: what counts is that it ran through
            // several touchdowns and liftoffs first.
            let _ = end;
            assert!(
                sim.counters().touchdowns >= 3 && sim.counters().liftoffs >= 3,
                "{td:?} {rule:?}: {:?}",
                sim.counters()
            );
            let mut worst: f64 = 0.0;
            for s in &strides {
                worst = worst.max(s.energy_change.abs() / e0);
            }
            // Every control-rate sample, in flight and in stance.
            let m = c.robot.mass;
            for s in sim.record().unwrap() {
                let mut e = 0.5 * m * (s.vy * s.vy + s.vz * s.vz) + m * c.robot.gravity * s.z;
                for j in 0..2 {
                    if s.stance[j] {
                        e += 1.5 * c.robot.k * (c.robot.leg_length - s.zeta[j]).powi(2);
                    }
                }
                worst = worst.max((e - e0).abs() / e0);
            }
            assert!(worst < 1e-8, "{td:?} {rule:?}: relative energy drift {worst:e}");
            assert!(sim.counters().liftoff_spring_loss.abs() < 1e-9 * e0, "liftoff at rest length loses nothing");
        }
    }
}

#[test]
fn flight_is_the_exact_parabola() {
    let mut sim = Sim::new(&slip_config(TouchdownRule::Clock)).unwrap();
    let vz = 0.8;
    sim.launch(2.0, vz);
    let x = *sim.state();
    let (t0, y0, z0, vy) = (sim.t(), x[0], x[1], x[2]);
    let stop = sim.advance(t0 + 0.3, StopAt::default());
    assert_eq!(stop, Stop::Time);
    let t = sim.t() - t0;
    let g = 9.8;
    let x = sim.state();
    assert!((x[0] - (y0 + vy * t)).abs() < 1e-12);
    assert!((x[1] - (z0 + vz * t - 0.5 * g * t * t)).abs() < 1e-12);
    assert!((x[3] - (vz - g * t)).abs() < 1e-12);
}

#[test]
fn flight_touchdown_lands_where_the_parabola_meets_the_foot_height() {
    // Fixed-angle touchdown from a known apex: the touchdown time solves z(t) = zeta0 cos(alpha).
    let mut c = slip_config(TouchdownRule::FixedAngle);
    c.plant.touchdown_angle = -0.2;
    let mut sim = Sim::new(&c).unwrap();
    let z0 = 0.25;
    sim.launch(z0, 0.0);
    let t0 = sim.t();
    // Tripod 2 is next in turn after the initial tripod-1 touchdown, so it is the one that lands.
    let h = z0 - 0.17 * (0.2f64).cos();
    let t_td = (2.0 * h / 9.8).sqrt();
    let stop = sim.advance(t0 + t_td + 0.01, StopAt::default());
    assert_eq!(stop, Stop::Time);
    assert_eq!(sim.counters().touchdowns, 1);
    let mut sim2 = Sim::new(&c).unwrap();
    sim2.launch(z0, 0.0);
    sim2.advance(t0 + t_td - 1e-9, StopAt::default());
    assert!(!sim2.contact()[1].in_stance(), "no touchdown before the analytic time");
    sim2.advance(t0 + t_td + 1e-9, StopAt::default());
    assert!(sim2.contact()[1].in_stance(), "touchdown by the analytic time (to 1e-9 s)");
}

#[test]
fn work_energy_balance_with_motor_and_damper() {
    for name in PAPER_GAITS {
        let mut c = Config::for_preset(name).unwrap();
        c.plant.substeps = 4;
        let mut sim = Sim::new(&c).unwrap();
        let e0 = sim.mechanical_energy();
        let (strides, end) = run_strides(&mut sim, 10);
        assert_eq!(end, RunEnd::Completed, "{name}");
        let [.., w_motor, e_damper, _] = *sim.state();
        let loss = sim.counters().liftoff_spring_loss;
        let de = sim.mechanical_energy() - e0;
        let balance = de - (w_motor - e_damper - loss);
        let scale = w_motor.abs() + e_damper + loss;
        assert!(e_damper > 0.0 && w_motor.abs() > 0.0 && strides.len() == 10);
        assert!(balance.abs() < 1e-7 * scale, "{name}: imbalance {balance:e} of {scale}");
    }
}

fn touchdown_states(c: &Config, n: usize) -> Vec<[f64; 4]> {
    let mut sim = Sim::new(c).unwrap();
    let (strides, end) = run_strides(&mut sim, n);
    assert_eq!(end, RunEnd::Completed);
    strides.iter().map(|s| [s.end.t, s.end.v, s.end.delta, s.end.tau]).collect()
}

#[test]
fn event_times_converge_as_the_tick_shrinks() {
    // The fixed-tick stepper: one RK4 step per tick.
    let mut errs = Vec::new();
    let mut c = Config::for_preset("jogging").unwrap();
    c.plant.integrator = Integrator::Rk4;
    c.plant.control_rate = 32000.0;
    let reference = touchdown_states(&c, 3);
    for rate in [1000.0, 2000.0, 4000.0] {
        c.plant.control_rate = rate;
        let s = touchdown_states(&c, 3);
        errs.push((s[2][0] - reference[2][0]).abs());
    }
    assert!(errs[0] < 1e-6, "touchdown time error at 1 kHz: {:e}", errs[0]);
    assert!(errs[1] < errs[0] && errs[2] < errs[1], "{errs:?}");
    assert!(errs[0] / errs[2] > 20.0, "fourth-order convergence expected: {errs:?}");
}

#[test]
fn stride_results_change_by_at_most_1e6_when_the_tick_is_halved() {
    // Fixed ticks converge; the error-controlled default does not depend on the tick at all (its
    // steps are its own and the tick only sets where it samples). RK4 runs three strides from near each
    // orbit: running's transient from the robot's 1.47 m/s (2.5x its model speed) grazes a touchdown
    // within a few strides, where a fixed-tick result jumps (one more tripod-1 touchdown or not).
    for (integ, bound, strides, speed) in [(Integrator::Rk4, 1e-6, 3, Some(0.6)), (Integrator::Dop853, 1e-12, 10, None)]
    {
        for name in PAPER_GAITS {
            let mut c = Config::for_preset(name).unwrap();
            c.plant.integrator = integ;
            c.initial.speed = speed.or(c.initial.speed);
            let a = touchdown_states(&c, strides);
            c.plant.control_rate *= 2.0;
            let b = touchdown_states(&c, strides);
            for k in 0..4 {
                let d = (a[strides - 1][k] - b[strides - 1][k]).abs();
                assert!(d <= bound, "{integ:?} {name}: component {k} changed by {d:e}");
            }
        }
    }
}

/// A flight from a given state (both tripods in flight, armed) to the first touchdown of either:
/// the flight time and the landed foot's position, both fixed at the touchdown instant.
fn flight_to_touchdown(c: &Config, z0: f64, vz0: f64) -> (f64, f64) {
    let mut sim = Sim::new(c).unwrap();
    sim.launch(z0, vz0);
    for _ in 0..1000 {
        if sim.counters().touchdowns > 0 {
            break;
        }
        sim.advance(sim.t() + 1e-3, StopAt::default());
    }
    assert_eq!(sim.counters().touchdowns, 1);
    let foot = sim.contact().into_iter().find_map(|c| match c {
        Contact::Stance { foot_y, .. } => Some(foot_y),
        Contact::Flight { .. } => None,
    });
    (sim.counters().mode_time[0], foot.unwrap())
}

#[test]
fn closed_form_flight_equals_rk_flight_to_1e12() {
    // RK4 integrates a parabola exactly (to rounding) and locates the touchdown by re-stepping; the
    // closed form finds it as the first root of the guard. Both rules: the clock guard turns (the leg
    // sweeps), the fixed-angle guard is a parabola.
    for (td, preset, z0, vz0) in [
        (TouchdownRule::Clock, "jogging", 0.2, 0.3),
        (TouchdownRule::Clock, "running", 0.25, -0.1),
        (TouchdownRule::FixedAngle, "jogging", 0.22, 0.5),
    ] {
        let mut c = slip_config(td);
        c.gait.preset = Some(preset.into());
        c.plant.torque = TorqueModel::Motor;
        let closed = flight_to_touchdown(&c, z0, vz0);
        c.plant.integrator = Integrator::Rk4;
        let rk = flight_to_touchdown(&c, z0, vz0);
        assert!(closed.0 > 0.01, "{td:?} {preset}: a real flight");
        assert!((closed.0 - rk.0).abs() < 1e-12, "{td:?} {preset}: flight time {} vs {}", closed.0, rk.0);
        assert!((closed.1 - rk.1).abs() < 1e-12, "{td:?} {preset}: foot at {} vs {}", closed.1, rk.1);
    }
}

#[test]
fn adaptive_results_converge_as_rtol_shrinks() {
    // Above rtol ~1e-9 the step cap (`params::ANALYSIS_MAX_STEP`) and the kinks' location set the error, not
    // rtol, so the error plateaus there (about 1e-9) and is not monotone step by step; what must hold is
    // that the tight settings converge on the reference and that no setting is much worse than a looser one.
    for name in ["jogging", "medium_walking"] {
        let mut c = Config::for_preset(name).unwrap();
        c.plant.rtol = Some(1e-13);
        c.plant.atol = Some(1e-15);
        let reference = touchdown_states(&c, 4);
        let mut errs = Vec::new();
        let rtols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];
        for rtol in rtols {
            c.plant.rtol = Some(rtol);
            c.plant.atol = Some(rtol * 1e-2);
            let s = touchdown_states(&c, 4);
            errs.push((0..4).map(|k| (s[3][k] - reference[3][k]).abs()).fold(0.0, f64::max));
        }
        assert!(errs[0] > 1e-10, "{name}: the loosest setting is not exact: {errs:?}");
        for i in 1..errs.len() {
            // Below 1e-12 the distances are the reference's own error (rtol 1e-13 against 1e-12).
            let looser = errs[..i].iter().cloned().fold(f64::INFINITY, f64::min).max(1e-12);
            assert!(errs[i] <= 10.0 * looser, "{name}: rtol {} is worse than a looser one: {errs:?}", rtols[i]);
        }
        // The floor: 1e-12 to 1.4e-11 at rtol 1e-10 to 1e-12 (the heading; erratic under small changes of
        // the kink handling, docs/BENCHMARKS.md), 1e-9 to 3e-9 at the loosest setting.
        let tight = errs[5..].iter().cloned().fold(0.0, f64::max);
        assert!(tight < 3e-11, "{name}: error at rtol <= 1e-10: {errs:?}");
        assert!(tight < errs[0] / 30.0, "{name}: no convergence: {errs:?}");
    }
}

#[test]
fn dense_output_samples_match_fixed_tick_samples_to_1e8() {
    // The control-rate trajectory of the default stepper, from its dense output, against RK4 at 8 kHz
    // stepped onto every tick; single stance with flight (jogging) and double stance (walking). Not
    // running from its start: its transient passes eq. (8)'s wrapped error phi_r - phi through pi, where
    // the saturated voltage jumps from +V_s to -V_s; the fixed ticks step across that jump with O(h)
    // error, the error-controlled steps resolve it.
    for name in ["jogging", "medium_walking", "slow_walking"] {
        let record = |integ: Integrator, substeps: u32| {
            let mut c = Config::for_preset(name).unwrap();
            c.plant.integrator = integ;
            c.plant.substeps = substeps;
            let mut sim = Sim::new(&c).unwrap();
            sim.start_recording();
            let (_, end) = run_strides(&mut sim, 3);
            assert_eq!(end, RunEnd::Completed);
            sim.record().unwrap().to_vec()
        };
        let dense = record(Integrator::Dop853, 1);
        let fixed = record(Integrator::Rk4, 8);
        let n = dense.len().min(fixed.len());
        assert!(n > 1000 && dense.len().abs_diff(fixed.len()) <= 1, "{name}: {} vs {}", dense.len(), fixed.len());
        let mut worst: f64 = 0.0;
        for (a, b) in dense.iter().zip(&fixed).take(n) {
            assert!((a.t - b.t).abs() < 1e-12 && a.stance == b.stance, "{name}: sample at {} vs {}", a.t, b.t);
            for (p, q) in
                [(a.y, b.y), (a.z, b.z), (a.vy, b.vy), (a.vz, b.vz), (a.phi[0], b.phi[0]), (a.phi[1], b.phi[1])]
            {
                worst = worst.max((p - q).abs());
            }
        }
        assert!(worst < 1e-8, "{name}: dense output vs fixed ticks differ by {worst:e}");
    }
}

#[test]
fn periodic_gaits_are_entrained_to_the_clock() {
    // A periodic gait of a clock-driven plant must repeat in a whole number of clock periods.
    let mut periodic = 0;
    for p in PRESETS.iter() {
        for rule in LiftoffRule::ALL {
            let mut c = Config::for_preset(p.name).unwrap();
            c.plant.lo_rule = rule;
            let mut sim = Sim::new(&c).unwrap();
            let (strides, end) = run_strides(&mut sim, 100);
            let g = summarise(&strides, end, 1e-6);
            if let Some(k) = g.period_strides {
                periodic += 1;
                let cycles = g.stride_period * k as f64 / p.gait.t_c;
                assert!(
                    (cycles - cycles.round()).abs() < 1e-6 && cycles.round() >= 1.0,
                    "{} {rule:?}: {cycles}",
                    p.name
                );
                let f = g.fractions;
                assert!((f.flight + f.single + f.double - 1.0).abs() < 1e-9);
            }
        }
    }
    assert!(periodic >= 4);
}

#[test]
fn restoring_pd_sign_tracks_the_clock_and_the_printed_sign_does_not() {
    let run = |sign: PdSign| {
        let mut c = Config::for_preset("jogging").unwrap();
        c.plant.pd_sign = sign;
        let mut sim = Sim::new(&c).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..3000 {
            if let Stop::Terminated(_) = sim.advance(sim.t() + 1e-3, StopAt::default()) {
                return f64::INFINITY;
            }
            for j in 0..2 {
                if let Some(leg) = sim.stance_leg(j, sim.t(), sim.state()) {
                    let err = _rhex::clock::wrap_angle(sim.clock().angle(j, sim.t()) - leg.phi);
                    worst = worst.max(err.abs());
                }
            }
        }
        worst
    };
    let restoring = run(PdSign::Restoring);
    let printed = run(PdSign::AsPrinted);
    eprintln!("tracking error: restoring {restoring}, as printed {printed}");
    assert!(restoring < 1.0, "restoring sign: worst tracking error {restoring} rad");
    assert!(printed > 2.0 * restoring, "printed sign: {printed} vs {restoring}");
}

#[test]
fn zero_order_hold_approaches_continuous_pd_as_the_tick_shrinks() {
    // Jogging is periodic under both; a held voltage is a first-order approximation in the tick.
    let speed = |rate: f64, zoh: bool| {
        let mut c = Config::for_preset("jogging").unwrap();
        c.plant.control_rate = rate;
        if zoh {
            c.plant.pd_mode = _rhex::params::PdMode::ZeroOrderHold;
        }
        let mut sim = Sim::new(&c).unwrap();
        let (s, end) = run_strides(&mut sim, 60);
        let g = summarise(&s, end, 1e-6);
        assert!(g.periodic, "rate {rate} zoh {zoh}: {g:?}");
        g.mean_speed
    };
    let cont = speed(1000.0, false);
    let d1 = (speed(1000.0, true) - cont).abs();
    let d4 = (speed(4000.0, true) - cont).abs();
    assert!(d1 > 0.0 && d4 < 0.5 * d1, "ZOH error at 1 kHz {d1:e}, at 4 kHz {d4:e}");
}
