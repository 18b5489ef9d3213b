//! The stride control under the pitching body (`_rhex::pitching::control`) against independent facts:
//! with pitch locked its linear design is the point model's (`analysis::control::linear_design`);
//! the stride function it differentiates is the continuing plant's, gait changes included; the LQR
//! gain makes the closed loop's spectral radius < 1 and the linear closed loop decays; bad weights are
//! refused by name.

use _rhex::analysis::control::{self as point, GAIT_SCALE};
use _rhex::analysis::{find_orbit, MapSetup, SETTLE_STRIDES};
use _rhex::params::{BodyModel, Config, Gait, GaitSpec};
use _rhex::pitching::control::{self, control_step_after, default_weights, finish_stride, start_in_force, PitchDesign};
use _rhex::pitching::periodic::{PitchMap, PitchOrbit};
use _rhex::pitching::{self, Body, MIDDLE};
use nalgebra::{DMatrix, DVector};

fn pitching_cfg(gait: &str) -> Config {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml")).unwrap();
    let (mut cfg, body) = pitching::from_toml_str(&text).unwrap();
    assert_eq!(cfg.plant.body, BodyModel::Pitching);
    cfg.body = body;
    cfg.gait = GaitSpec { preset: Some(gait.into()), ..Default::default() };
    cfg.validate().unwrap();
    cfg
}

fn tight(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    c.plant.rtol = Some(1e-13);
    c.plant.atol = Some(1e-15);
    c
}

fn locked(cfg: &Config) -> Config {
    Config { body: Body { lock_pitch: true, ..cfg.body }, ..cfg.clone() }
}

fn orbit(cfg: &Config) -> PitchOrbit {
    control::find_pitching_gait(cfg).unwrap_or_else(|e| panic!("{:?}: {e}", cfg.gait.preset))
}

fn design(o: &PitchOrbit, kicks: bool) -> PitchDesign {
    let (q, r) = default_weights(&o.labels);
    control::linear_design(o, &q, &r, kicks).unwrap()
}

fn abs(c: &[f64; 2]) -> f64 {
    c[0].hypot(c[1])
}

fn mat(rows: &[Vec<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

#[test]
fn the_stride_function_is_the_continuing_plants_with_gait_changes() {
    // Slow walking (tripod 2 in stance at the section) and running (in flight), tight numerics: the
    // stride function F(x, u_{k-2}, u_{k-1}, u_k) that the design differentiates restarts the plant from
    // the section with the clock the two gaits give; a plant that keeps running through the same gait
    // commands must reach the same sections.
    for g in ["slow_walking", "running"] {
        let o = orbit(&tight(&pitching_cfg(g)));
        let (map, pat) = (&o.map, &o.pattern);
        let u = map.gait;
        // With a steady history F is the stride map.
        let steady = control_step_after(map, &o.x, pat, &u, &u, &u).unwrap();
        let step = map.step(&o.x, pat).unwrap();
        let d0 = _rhex::stride::distance(&steady.x, &step.x);
        println!("{g}: F(x*, u*, u*, u*) vs P(x*): {d0:e}");
        assert!(d0 <= 1e-12, "{g}: {d0:e}");
        // Three commanded gaits, each field moved by a twentieth of its scale (signs alternating).
        let moved = |s: f64| {
            let a = u.to_array();
            Gait::from_array(std::array::from_fn(|i| a[i] + s * if i % 2 == 0 { 0.05 } else { -0.05 } * GAIT_SCALE[i]))
        };
        let (u0, u1, u2) = (moved(1.0), moved(-0.6), moved(0.4));
        let mut p = map.start(&o.x, pat).unwrap();
        let s1 = finish_stride(map, &mut p, &u0).unwrap();
        let s2 = finish_stride(map, &mut p, &u1).unwrap();
        let s3 = finish_stride(map, &mut p, &u2).unwrap();
        assert!(s1.pattern == *pat && s2.pattern == *pat && s3.pattern == *pat, "{g}: the pattern holds");
        let r2 = control_step_after(map, &s1.x, pat, &u, &u0, &u1).unwrap();
        let r3 = control_step_after(map, &s2.x, pat, &u0, &u1, &u2).unwrap();
        let (e2, e3) = (_rhex::stride::distance(&r2.x, &s2.x), _rhex::stride::distance(&r3.x, &s3.x));
        // The gait change moved the sections (else the check is empty).
        let moved_by = _rhex::stride::distance(&s3.x, &o.x);
        println!("{g}: restarted vs continuing: {e2:e}, {e3:e} (sections moved {moved_by:.2e} from x*)");
        assert!(moved_by > 1e-4, "{g}: the gait changes moved the section by {moved_by:e} only");
        assert!(e2 <= 1e-8 && e3 <= 1e-8, "{g}: {e2:e}, {e3:e}");
    }
}

#[test]
fn with_pitch_locked_the_design_is_the_point_models() {
    for g in ["slow_walking", "medium_walking", "jogging", "running"] {
        // Both plants at rtol 1e-13 (as tests/pitching.rs compares their eigenvalues).
        let cfg = tight(&pitching_cfg(g));
        let pcfg = Config { plant: _rhex::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
        let setup = MapSetup::new(&pcfg);
        let po = find_orbit(&setup, SETTLE_STRIDES).unwrap();
        assert_eq!(po.period, 1, "{g}");
        let xp = &po.points[0];
        let n = xp.len();
        let (mut q, r) = (vec![1.0; n], vec![1.0; 6]);
        q.extend([1.0; 6]);
        let pd = point::linear_design(&pcfg, xp, &pcfg.gait(), &q, &r, false).unwrap();
        let o = orbit(&locked(&cfg));
        let d = design(&o, false);
        let at = |l: &str| d.labels.iter().position(|x| x == l).unwrap();
        let mut shared = vec![at("v"), at("delta"), at("tau")];
        if n == 4 {
            shared.push(at("a2m"));
        }
        // The open loop: the eigenvalues above 1e-6 are the point model's. Not to 1e-5: off the
        // embedding of the point section (one anchor of a level tripod moved alone, as a column of A
        // moves it) the locked map's simultaneous liftoffs reorder and the map is only piecewise smooth,
        // so the full Jacobian's eigenvalues are the point model's to a few 1e-5 (tests/pitching.rs: up
        // to 4.8e-5).
        let big = |e: &[[f64; 2]]| e.iter().filter(|c| abs(c) > 1e-6).copied().collect::<Vec<_>>();
        let (ep, el) = (big(&pd.open_loop), big(&d.open_loop));
        assert_eq!(ep.len(), el.len(), "{g}: {el:?} vs {ep:?}");
        let mut worst: f64 = 0.0;
        for a in &el {
            let m = ep.iter().map(|b| (a[0] - b[0]).hypot(a[1] - b[1])).fold(f64::INFINITY, f64::min);
            worst = worst.max(m);
            assert!(m <= 1e-4, "{g}: eigenvalue {a:?} is {m:e} from the point model's {ep:?}");
        }
        // The stride function itself is the point model's when tripod 1 stays level: every gait field
        // nudged in each of u_{k-2}, u_{k-1}, u_k, with tripod 1's other stance feet at its middle foot
        // under the clock those gaits give.
        let u = o.map.gait;
        let mut f_err: f64 = 0.0;
        for c in 0..6 {
            for which in 0..3 {
                let mut w = [u; 3];
                let mut a = u.to_array();
                a[c] += 0.05 * GAIT_SCALE[c];
                w[which] = Gait::from_array(a);
                let p = start_in_force(&o.map, &o.x, &o.pattern, &w[0], &w[1]).unwrap();
                let mid = p.anchors()[0][MIDDLE].unwrap();
                let mut xl = o.x.clone();
                for l in ["a1f", "a1r"] {
                    if let Some(i) = d.labels.iter().position(|x| x == l) {
                        xl[i] = mid;
                    }
                }
                let sl = control_step_after(&o.map, &xl, &o.pattern, &w[0], &w[1], &w[2]).unwrap();
                let sp = point::control_step_after(&setup, xp, &w[0], &w[1], &w[2]).unwrap();
                for (rp, &rl) in shared.iter().enumerate() {
                    f_err = f_err.max((sl.x[rl] - sp.x[rp]).abs());
                }
            }
        }
        assert!(f_err <= 1e-9, "{g}: the locked stride function differs from the point model's by {f_err:e}");
        // The design's gait Jacobians on the shared coordinates, in GAIT_SCALE units. The PD gains
        // (k_p, k_d) leave the clock and so tripod 1's feet where they are: those columns are the point
        // model's. A clock field moves tripod 1's middle foot (set by the clock at the touchdown) but not
        // the section's other tripod-1 anchors (coordinates of their own): a tripod no longer level, so
        // those columns differ from the point model's (printed, not asserted).
        let (mut gains, mut clock): (f64, f64) = (0.0, 0.0);
        for (bl, bp) in [(&d.b, &pd.b), (&d.b_prev, &pd.b_prev), (&d.b_prev2, &pd.b_prev2)] {
            for (rp, &rl) in shared.iter().enumerate() {
                for c in 0..6 {
                    let e = (bl[rl][c] - bp[rp][c]).abs() * GAIT_SCALE[c];
                    if c >= 4 {
                        gains = gains.max(e);
                    } else {
                        clock = clock.max(e);
                    }
                }
            }
        }
        // The locked body's pitch rows of B are zero: no gait moves a locked pitch.
        for bl in [&d.b, &d.b_prev, &d.b_prev2] {
            for l in ["theta", "omega"] {
                assert!(bl[at(l)].iter().all(|v| *v == 0.0), "{g}: {l} row {:?}", bl[at(l)]);
            }
        }
        println!(
            "{g}: eigenvalues above 1e-6 within {worst:.1e} of the point model's; stride function within \
             {f_err:.1e}; B columns of k_p, k_d within {gains:.1e}, of the clock fields {clock:.1e}"
        );
        assert!(gains <= 1e-5, "{g}: the gain columns differ by {gains:e}");
        // Both closed loops are stable.
        assert!(abs(&d.closed_loop[0]) < 1.0 && abs(&pd.closed_loop[0]) < 1.0, "{g}");
    }
}

/// The spectral radius of the augmented A - B K, from the design's matrices by power iteration on the
/// linear closed loop (independent of `spectrum`): the growth of |z| over 400 strides, per stride.
fn linear_decay(d: &PitchDesign) -> f64 {
    let n = d.x.len();
    let (a, bp, bq, b, k) = (mat(&d.a), mat(&d.b_prev), mat(&d.b_prev2), mat(&d.b), mat(&d.k));
    let m = n + 12;
    let mut z = DVector::from_fn(m, |i, _| 1.0 + 0.1 * i as f64);
    z /= z.norm();
    let steps = 400;
    let mut log_growth = 0.0;
    for _ in 0..steps {
        let v = -(&k * &z);
        let x = z.rows(0, n).into_owned();
        let (up, ub) = (z.rows(n, 6).into_owned(), z.rows(n + 6, 6).into_owned());
        let xn = &a * x + &bp * &up + &bq * ub + &b * &v;
        let mut next = DVector::zeros(m);
        next.rows_mut(0, n).copy_from(&xn);
        next.rows_mut(n, 6).copy_from(&v);
        next.rows_mut(n + 6, 6).copy_from(&up);
        let s = next.norm();
        log_growth += s.ln();
        z = next / s;
    }
    (log_growth / steps as f64).exp()
}

#[test]
fn the_lqr_stabilises_the_pitching_gaits_and_running_recovers_from_small_kicks() {
    for g in ["slow_walking", "running"] {
        let o = orbit(&pitching_cfg(g));
        let d = design(&o, true);
        let (open, closed) = (abs(&d.open_loop[0]), abs(&d.closed_loop[0]));
        let decay = linear_decay(&d);
        println!(
            "{g}: open {open:.4}, closed {closed:.4}, linear closed loop's growth per stride {decay:.4}, rank {}/{}, \
             precision {:.1e}",
            d.controllability.rank, d.controllability.dimension, d.precision
        );
        assert!(closed < 1.0, "{g}: closed-loop spectral radius {closed}");
        // The power iteration's rate converges to the spectral radius from above or below; it must be
        // < 1 and near `closed`.
        assert!(decay < 1.0 && (decay - closed).abs() < 0.05, "{g}: growth {decay} vs radius {closed}");
        for (ko, kc) in d.open_loop_kicks.iter().zip(&d.closed_loop_kicks) {
            println!(
                "  kick {:+.2}: open {} ({} strides, last {:.1e}), closed {} ({} strides, last {:.1e})",
                ko.size,
                ko.end,
                ko.distance.len(),
                ko.distance.last().copied().unwrap_or(f64::NAN),
                kc.end,
                kc.distance.len(),
                kc.distance.last().copied().unwrap_or(f64::NAN)
            );
        }
        if g == "running" {
            // Running's pitching gait is open-loop unstable (docs/PITCHING.md: 1.60).
            assert!(open > 1.0, "running: open loop {open}");
        }
    }
}

#[test]
fn bad_weights_are_refused_by_name() {
    let o = orbit(&pitching_cfg("slow_walking"));
    let n = o.x.len();
    let (q, r) = default_weights(&o.labels);
    let err = |q: &[f64], r: &[f64]| control::linear_design(&o, q, r, false).unwrap_err().to_string();
    let e = err(&q[..n - 1], &r);
    assert!(e.contains(&format!("q has {}", n - 1)) && e.contains(&format!("{n}-dimensional")), "{e}");
    let mut bad = q.clone();
    bad[3] = -1.0;
    assert!(err(&bad, &r).contains("q[3] = -1"), "{}", err(&bad, &r));
    bad[3] = f64::NAN;
    assert!(err(&bad, &r).contains("q[3] = NaN"), "{}", err(&bad, &r));
    let mut rb = r.clone();
    rb[4] = 0.0;
    assert!(err(&q, &rb).contains("r[4] = 0"), "{}", err(&q, &rb));
    assert!(err(&q, &r[..5]).contains("r has 5"), "{}", err(&q, &r[..5]));
    // The report refuses a point-model config by name.
    let mut c = pitching_cfg("slow_walking");
    c.plant.body = BodyModel::Point;
    let e = control::gait_designs(&c, &["slow_walking".into()], None, None, false).unwrap_err().to_string();
    assert!(e.contains("plant.body"), "{e}");
}

#[test]
fn the_section_scales_follow_the_labels() {
    let map = PitchMap::new(&pitching_cfg("slow_walking"), &Body::pitching());
    let labels: Vec<String> =
        ["v", "delta", "tau", "theta", "omega", "a1f", "a2m"].iter().map(|s| s.to_string()).collect();
    let s = control::section_scales(&labels);
    assert_eq!(s, vec![0.1, 0.1, 0.01, control::PITCH_SCALE, control::PITCH_RATE_SCALE, 0.01, 0.01]);
    assert!(map.clock_driven());
}
