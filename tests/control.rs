//! Stride-to-stride control on the Poincare map: the controlled stride equals the map when the gait
//! does not change, the design's stride function rebuilt from the gaits in force equals an
//! uninterrupted simulation over changing gaits, the action Jacobian is stable under a halved step,
//! library gaits are periodic at their speed when re-simulated from scratch, and the basin scan.
//! (The predicted closed loop against the one measured on the env: tests/test_control.py.)

use _rhex::analysis::control::{
    basin_along, clock_at_touchdown, closed_loop, control_step, control_step_after, controllability, dlqr,
    linear_design, linearise, ray_basin, run_closed_loop, spectrum, GAIT_MEMORY, GAIT_SCALE,
};
use _rhex::analysis::eigen::eigenvalues;
use _rhex::analysis::library::{entry, trace_branch};
use _rhex::analysis::{find_orbit, MapSetup};
use _rhex::clock::Clock;
use _rhex::params::{Config, Gait, PAPER_GAITS};
use _rhex::sim::{Sim, Stop, StopAt, Tripod2};
use nalgebra::{DMatrix, DVector};

fn fixed_point(name: &str) -> (MapSetup, Vec<f64>) {
    let setup = MapSetup::new(&Config::for_preset(name).unwrap());
    let o = find_orbit(&setup, 100).unwrap();
    assert_eq!(o.period, 1);
    (setup, o.points[0].clone())
}

#[test]
fn a_controlled_stride_with_an_unchanged_gait_is_the_stride_map() {
    for name in PAPER_GAITS {
        let (setup, x) = fixed_point(name);
        let u = setup.gait;
        let a = control_step(&setup, &x, &u, &u).unwrap();
        let b = setup.step(&x).unwrap();
        assert_eq!(a.x.len(), b.x.len());
        for (p, q) in a.x.iter().zip(&b.x) {
            assert!((p - q).abs() < 1e-12, "{name}: {p} vs {q}");
        }
        assert!((a.duration - b.duration).abs() < 1e-12 && (a.distance - b.distance).abs() < 1e-12);
        assert!(a.electrical_energy > 0.0, "the motors draw energy");
    }
}

/// The design's weights (rhex_gym.control's defaults): state in (0.1 m/s, 0.1 rad, 0.01 s, 0.01 m),
/// the gait in force and the input in `GAIT_SCALE` units, the gait before it unweighted.
fn weights(n: usize, rho: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let xs = [0.1, 0.1, 0.01, 0.01];
    let mut q = DMatrix::zeros(n + GAIT_MEMORY, n + GAIT_MEMORY);
    for i in 0..n {
        q[(i, i)] = 1.0 / (xs[i] * xs[i]);
    }
    for i in 0..6 {
        q[(n + i, n + i)] = 1.0 / (GAIT_SCALE[i] * GAIT_SCALE[i]);
    }
    let r = DMatrix::from_diagonal(&DVector::from_iterator(6, GAIT_SCALE.iter().map(|s| rho / (s * s))));
    (q, r)
}

/// The plant with the integrator's tolerance far below the agreement asked for, so that a stride
/// restarted at a touchdown (fresh step-size control) and the uninterrupted run differ by rounding.
fn tight(name: &str) -> Config {
    let mut c = Config::for_preset(name).unwrap();
    c.plant.rtol = Some(1e-13);
    c.plant.atol = Some(1e-15);
    c
}

/// A gait sequence around `u`: every field moved by up to a fifth of its scale, differently each stride.
fn wobble(u: &Gait, k: usize) -> Gait {
    let a = u.to_array();
    Gait::from_array(std::array::from_fn(|i| a[i] + 0.2 * GAIT_SCALE[i] * (1.3 * k as f64 + 0.7 * i as f64).sin()))
}

#[test]
fn the_stride_function_from_the_gaits_in_force_is_the_uninterrupted_plant_on_the_walking_branch() {
    let cfg = tight("slow_walking");
    let setup = MapSetup::new(&cfg);
    let x_star = find_orbit(&setup, 100).unwrap().points[0].clone();
    assert_eq!(x_star.len(), 4, "walking: tripod 2 in stance at touchdown");
    let u_star = setup.gait;
    // One uninterrupted run: at each stride boundary the next gait is commanded (as the env applies an
    // action), and each touchdown is recorded.
    let mut sim = Sim::at_touchdown(&cfg, u_star, x_star[0], x_star[1], x_star[2], Tripod2::Stance(x_star[3])).unwrap();
    let strides = 8;
    let gaits: Vec<Gait> = (0..strides).map(|k| wobble(&u_star, k)).collect();
    let mut xs = vec![x_star.clone()];
    for u in &gaits {
        assert_eq!(
            sim.advance(sim.t() + 10.0, StopAt { touchdown_1: false, stride_boundary: true }),
            Stop::StrideBoundary
        );
        sim.command(*u).unwrap();
        assert_eq!(sim.to_next_touchdown(10.0), Stop::Touchdown1);
        xs.push(setup.section(&sim.last_touchdown().unwrap()));
    }
    // x_{k+1} = F(x_k, u_{k-2}, u_{k-1}, u_k), with u* in force before the first command.
    let in_force = |k: isize| if k < 0 { u_star } else { gaits[k as usize] };
    let (mut worst, mut worst_steady) = (0.0f64, 0.0f64);
    for k in 0..strides {
        let x = &xs[k];
        assert_eq!(x.len(), 4, "stride {k} left the walking branch");
        let (before, prev, u) = (in_force(k as isize - 2), in_force(k as isize - 1), gaits[k]);
        let model = control_step_after(&setup, x, &before, &prev, &u).unwrap().x;
        let steady = control_step(&setup, x, &prev, &u).unwrap().x;
        for i in 0..4 {
            worst = worst.max((model[i] - xs[k + 1][i]).abs());
            worst_steady = worst_steady.max((steady[i] - xs[k + 1][i]).abs());
        }
    }
    eprintln!("walking, {strides} changing gaits: model {worst:e}, steady restart {worst_steady:e}");
    assert!(worst < 1e-10, "the stride function misses the plant by {worst:e}");
    // The check can tell: a stride function that restarts from a steady clock under the gait in force
    // (u_{k-2} = u_{k-1}) misses the same strides by far more.
    assert!(worst_steady > 1e-6, "the steady restart agrees too ({worst_steady:e}): the test cannot discriminate");
}

#[test]
fn the_clock_rebuilt_through_an_unchanged_gait_is_the_steady_clock() {
    for name in PAPER_GAITS {
        let cfg = Config::for_preset(name).unwrap();
        let g = cfg.gait();
        let conv = cfg.plant.sweep_convention();
        for tau in [-0.3 * (g.t_c - g.t_s()), 0.0, 0.01, 0.5 * g.t_s()] {
            let t = g.t_c - g.t_s() + tau;
            let steady = Clock::with_convention(g, t, 0.0, conv);
            let rebuilt = clock_at_touchdown(conv, &g, &g, t);
            for j in 0..2 {
                let (a, b) = (steady.reference(j, t), rebuilt.reference(j, t));
                let turns = (a.0 - b.0) / std::f64::consts::TAU;
                assert!(
                    (turns - turns.round()).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
                    "{name} {tau} {j}: {a:?} {b:?}"
                );
                assert_eq!(steady.seg[j].kind, rebuilt.seg[j].kind, "{name} {tau} {j}");
                assert!((steady.seg[j].t1 - rebuilt.seg[j].t1).abs() < 1e-12, "{name} {tau} {j}");
            }
        }
    }
}

#[test]
fn the_action_jacobian_is_stable_under_a_halved_step_and_the_pair_is_controllable() {
    for name in PAPER_GAITS {
        let (setup, x) = fixed_point(name);
        let lin = linearise(&setup, &x).unwrap();
        assert!(lin.precision < 1e-4, "{name}: halving the steps moved A/B by {:e}", lin.precision);
        // A is the open-loop DP: its eigenvalues are the analysis's.
        let ev = eigenvalues(&lin.a);
        let open = _rhex::analysis::eigen::eigen(&setup, &x, 1, 1e-5).unwrap();
        for (p, q) in ev.iter().zip(&open.eigenvalues) {
            assert!((p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-6, "{name}: {p:?} vs {q:?}");
        }
        let c = controllability(&lin, &setup.labels(x.len()));
        assert_eq!(c.rank, c.dimension, "{name}: {:?}", c.singular_values);
    }
}

#[test]
fn the_lqr_closes_a_stable_loop_and_the_older_gait_matters_on_the_walking_branch_only() {
    for name in ["jogging", "running", "slow_walking"] {
        let (setup, x) = fixed_point(name);
        let lin = linearise(&setup, &x).unwrap();
        let (a, b) = lin.augmented();
        let (q, r) = weights(x.len(), 1.0);
        let k = dlqr(&a, &b, &q, &r).unwrap();
        let predicted = closed_loop(&a, &b, &k).unwrap();
        let open = spectrum(&a).unwrap()[0];
        let (closed, open) = (predicted[0][0].hypot(predicted[0][1]), open[0].hypot(open[1]));
        assert!(closed < 1.0, "{name}: the LQR closed loop is stable ({closed})");
        if name != "slow_walking" {
            // Slow walking's open loop (0.08) is already faster than these weights ask for.
            assert!(closed < open, "{name}: LQR speeds up the slowest mode ({closed} vs {open})");
        }
        // Tripod 2 is in its slow sweep under u_{k-2} at a walking touchdown, in flight at the others'
        // (where it touches down in its next sweep, under u_{k-1}).
        let b2 = (&lin.b_prev2 * DMatrix::from_diagonal(&DVector::from_row_slice(&GAIT_SCALE))).amax();
        if x.len() == 4 {
            assert!(b2 > 1e-3, "{name}: B_prev2 = {b2:e}");
        } else {
            assert!(b2 < 1e-8, "{name}: B_prev2 = {b2:e}");
        }
    }
}

#[test]
fn library_gaits_are_periodic_at_their_speed_when_simulated_from_scratch() {
    let cfg = Config::default();
    let br = trace_branch(&cfg, "jogging", 0.45, 0.6).unwrap();
    assert!(br.points.len() >= 5, "{:?}", br.ends);
    for v in [0.5, 0.6] {
        let e = entry(&cfg, std::slice::from_ref(&br), v);
        let p = e.point.unwrap_or_else(|| panic!("{v}: {}", e.note));
        assert!((p.speed - v).abs() <= 1e-6);
        let mut c = cfg.clone();
        c.gait.preset = Some("jogging".into());
        c.gait.t_c = Some(p.gait[0]);
        let setup = MapSetup::new(&c);
        let s = setup.step(&p.x).unwrap();
        let d = s.x.iter().zip(&p.x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(d < 1e-6, "{v}: not periodic, moved {d:e}");
        assert!((s.distance / s.duration - v).abs() < 1e-6, "{v}: speed {}", s.distance / s.duration);
    }
}

#[test]
fn the_controller_recovers_a_kick_the_open_loop_gait_does_not_where_its_basin_says_so() {
    // Running, along the paper's combined kick (0.4 m/s, 0.4 rad, 0.04 s): the basin of each loop along
    // that ray by bisection, then a kick between the two edges. (Along several other rays the linear
    // law shrinks running's basin: docs/RL.md.)
    let (setup, x) = fixed_point("running");
    let lin = linearise(&setup, &x).unwrap();
    let (a, b) = lin.augmented();
    let (q, r) = weights(x.len(), 1.0);
    let k = dlqr(&a, &b, &q, &r).unwrap();
    let dir = [0.4, 0.4, 0.04];
    let open = basin_along(&setup, &x, None, &dir, 3.0, 0.01);
    let closed = basin_along(&setup, &x, Some(&k), &dir, 3.0, 0.01);
    assert!(closed > open + 0.05, "the controller enlarges running's basin along the kick: {open} vs {closed}");
    // Survival along the ray need not be monotone: look for a kick between the two edges that the
    // open loop does not come back from and the controller does.
    let back = |k: Option<&DMatrix<f64>>, s: f64| {
        let x0: Vec<f64> = x.iter().zip(&dir).map(|(p, d)| p + s * d).collect();
        matches!(run_closed_loop(&setup, &x, k, &x0, 30), Ok(e) if e.last().is_some_and(|v| *v < 1e-3))
    };
    let n = ((closed - open) / 0.01).ceil() as usize;
    let s = (0..=n)
        .map(|i| open + 0.01 * i as f64)
        .find(|s| !back(None, *s) && back(Some(&k), *s))
        .unwrap_or_else(|| panic!("no kick in [{open}, {closed}] separates the loops"));
    let x0: Vec<f64> = x.iter().zip(&dir).map(|(p, d)| p + s * d).collect();
    // The scan: its recovered sizes are its trials, its edge lies inside the first failing interval.
    let scan = ray_basin(&setup, &x, Some(&k), &dir, 3.0, 0.1, 0.01);
    let first = scan.recovered.iter().position(|ok| !ok).unwrap();
    let lo = if first == 0 { 0.0 } else { scan.sizes[first - 1] };
    assert!(lo <= scan.edge && scan.edge <= scan.sizes[first], "{scan:?}");
    for (s, ok) in scan.sizes.iter().zip(&scan.recovered) {
        assert_eq!(*ok, scan.intervals.iter().any(|iv| iv[0] <= *s && *s <= iv[1]), "{s}: {scan:?}");
        assert_eq!(*ok, back(Some(&k), *s), "{s}");
    }
    // Deterministic: the same run twice is bit-identical.
    assert_eq!(run_closed_loop(&setup, &x, Some(&k), &x0, 30), run_closed_loop(&setup, &x, Some(&k), &x0, 30));
}

#[test]
fn the_design_checks_its_inputs_in_the_core() {
    let (setup, x) = fixed_point("jogging");
    let g = setup.gait;
    let (q, r) = (vec![1.0; 3], vec![1.0; 6]);
    let err = |q: &[f64], r: &[f64], x: &[f64]| linear_design(&setup.cfg, x, &g, q, r, false).unwrap_err().to_string();
    assert!(err(&[1.0; 5], &r, &x).contains("q has 5 weights"));
    assert!(err(&q, &[1.0; 5], &x).contains("r has 5"));
    assert!(err(&[1.0, -1.0, 1.0], &r, &x).contains("q[1] = -1"));
    assert!(err(&q, &[1.0, 1.0, 0.0, 1.0, 1.0, 1.0], &x).contains("r[2] = 0"));
    assert!(err(&q, &r, &[f64::NAN, 0.0, 0.0]).contains("x[0] (v)"));
    let d = linear_design(&setup.cfg, &x, &g, &q, &r, false).unwrap();
    assert_eq!((d.k.len(), d.k[0].len()), (6, x.len() + GAIT_MEMORY));
}
