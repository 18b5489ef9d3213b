//! Stride-to-stride control on the Poincare map: the controlled stride equals the map when the gait
//! does not change, the action Jacobian is stable under a halved step, the LQR closed loop predicted by
//! the linearisation matches the one measured on the full plant, and library gaits are periodic at
//! their speed when re-simulated from scratch.

use _rhex::analysis::control::{
    basin_along, closed_loop, control_step, controllability, dlqr, linearise, run_closed_loop, GAIT_SCALE,
};
use _rhex::analysis::eigen::eigenvalues;
use _rhex::analysis::library::{entry, trace_branch};
use _rhex::analysis::{find_orbit, MapSetup};
use _rhex::params::{Config, Gait, PAPER_GAITS};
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
/// the gait in force and the input in `GAIT_SCALE` units.
fn weights(n: usize, rho: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let xs = [0.1, 0.1, 0.01, 0.01];
    let mut q = DMatrix::zeros(n + 6, n + 6);
    for i in 0..n {
        q[(i, i)] = 1.0 / (xs[i] * xs[i]);
    }
    for i in 0..6 {
        q[(n + i, n + i)] = 1.0 / (GAIT_SCALE[i] * GAIT_SCALE[i]);
    }
    let r = DMatrix::from_diagonal(&DVector::from_iterator(6, GAIT_SCALE.iter().map(|s| rho / (s * s))));
    (q, r)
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

/// The closed-loop augmented map z -> z' on the full plant with u = u* - K z, by central differences.
fn measured_closed_loop(setup: &MapSetup, x: &[f64], k: &DMatrix<f64>) -> DMatrix<f64> {
    let n = x.len();
    let u0 = setup.gait.to_array();
    let f = |z: &DVector<f64>| -> DVector<f64> {
        let xk: Vec<f64> = (0..n).map(|i| x[i] + z[i]).collect();
        let up = Gait::from_array(std::array::from_fn(|i| u0[i] + z[n + i]));
        let du = -(k * z);
        let uk = Gait::from_array(std::array::from_fn(|i| u0[i] + du[i]));
        let next = control_step(setup, &xk, &up, &uk).unwrap().x;
        DVector::from_iterator(n + 6, (0..n).map(|i| next[i] - x[i]).chain((0..6).map(|i| du[i])))
    };
    let m = n + 6;
    let mut j = DMatrix::zeros(m, m);
    for c in 0..m {
        let h = if c < n { 1e-5 } else { 1e-4 * GAIT_SCALE[c - n] };
        let mut zp = DVector::zeros(m);
        zp[c] = h;
        let (p, q) = (f(&zp), f(&(-zp.clone())));
        for r in 0..m {
            j[(r, c)] = (p[r] - q[r]) / (2.0 * h);
        }
    }
    j
}

#[test]
fn lqr_closed_loop_predicted_by_the_linearisation_matches_the_full_plant() {
    for name in ["jogging", "running", "slow_walking"] {
        let (setup, x) = fixed_point(name);
        let lin = linearise(&setup, &x).unwrap();
        let (a, b) = lin.augmented();
        let (q, r) = weights(x.len(), 1.0);
        let k = dlqr(&a, &b, &q, &r).unwrap();
        let predicted = closed_loop(&a, &b, &k);
        let measured = eigenvalues(&measured_closed_loop(&setup, &x, &k));
        let open = eigenvalues(&a)[0];
        let (closed, open) = (predicted[0][0].hypot(predicted[0][1]), open[0].hypot(open[1]));
        assert!(closed < 1.0, "{name}: the LQR closed loop is stable ({closed})");
        if name != "slow_walking" {
            // Slow walking's open loop (0.08) is already faster than these weights ask for.
            assert!(closed < open, "{name}: LQR speeds up the slowest mode ({closed} vs {open})");
        }
        for (p, m) in predicted.iter().zip(&measured) {
            let d = (p[0] - m[0]).hypot(p[1] - m[1]);
            assert!(d < 1e-3, "{name}: predicted {p:?}, measured {m:?}");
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
    // Deterministic: the same run twice is bit-identical.
    assert_eq!(run_closed_loop(&setup, &x, Some(&k), &x0, 30), run_closed_loop(&setup, &x, Some(&k), &x0, 30));
}
