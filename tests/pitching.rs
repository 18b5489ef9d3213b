//! The pitching plant (`_rhex::pitching`) against independent facts: its limit is the point model
//! (`lock_pitch`, and `I -> infinity`), the conservative plant conserves energy and, in flight, angular
//! momentum, a symmetric plant does not pitch, and a pitched landing's touchdowns come in the order and
//! at the times closed-form ballistic flight gives.

use _rhex::clock::Clock;
use _rhex::params::{Config, TorqueModel, TouchdownRule, PRESETS};
use _rhex::pitching::{next_stride, Body, LegEventKind, Pitching, Section, LEGS};
use _rhex::sim::{Sim, Touchdown};
use _rhex::stride::{self, RunEnd};

fn locked() -> Body {
    Body { lock_pitch: true, ..Body::pitching() }
}

/// Largest difference between a point-model touchdown and a pitching section, over the coordinates
/// both have (time, speed, heading, phase, position, height, tripod 2's foot).
fn section_error(a: &Touchdown, b: &Section) -> f64 {
    let p = match (a.p_rel, b.p_rel()) {
        (Some(x), Some(y)) => (x - y).abs(),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    };
    [a.t - b.t, a.v - b.v, a.delta - b.delta, a.tau - b.tau, a.y - b.y, a.z - b.z]
        .iter()
        .map(|d| d.abs())
        .fold(p, f64::max)
}

/// Runs `n` strides of both plants from the same config; the section errors after each stride (or
/// `None` once a run ended, with how each ended).
fn compare(cfg: &Config, body: &Body, n: usize) -> (Vec<f64>, Option<RunEnd>, Option<RunEnd>) {
    let mut sim = Sim::new(cfg).unwrap();
    let mut p = Pitching::new(cfg, body).unwrap();
    let mut errs = vec![section_error(&sim.last_touchdown().unwrap(), &p.last_touchdown().unwrap())];
    for _ in 0..n {
        let (a, b) = (stride::next_stride(&mut sim), next_stride(&mut p));
        match (a, b) {
            (Ok(a), Ok(b)) => errs.push(section_error(&a.end, &b.end)),
            (a, b) => return (errs, a.err(), b.err()),
        }
    }
    (errs, None, None)
}

fn tight(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    c.plant.rtol = Some(1e-13);
    c.plant.atol = Some(1e-15);
    c
}

#[test]
fn locked_pitch_reproduces_the_point_model_on_every_preset() {
    for pr in PRESETS.iter() {
        let cfg = Config::for_preset(pr.name).unwrap();
        // Both plants at tight tolerances: the same model, so the same strides to well below 1e-9.
        let (errs, ea, eb) = compare(&tight(&cfg), &locked(), 3);
        println!("{} (rtol 1e-13): section errors {:?}", pr.name, errs);
        assert_eq!((ea, eb), (None, None), "{}: both run 3 strides", pr.name);
        assert_eq!(errs[0], 0.0, "{}: the same start", pr.name);
        for k in [1, 3] {
            assert!(errs[k] <= 1e-9, "{}: rtol 1e-13, stride {k}: error {:e}", pr.name, errs[k]);
        }
        // Both at the analysis tier: within 1e-9, or, where the point model's own analysis-tier error
        // (against its tight run) is above 1e-10 (running's third stride passes near a grazing event:
        // 4e-10), within ten times that error.
        let (errs, ea, eb) = compare(&cfg, &locked(), 3);
        let (own, _, _) = {
            let mut a = Sim::new(&cfg).unwrap();
            let mut b = Sim::new(&tight(&cfg)).unwrap();
            let e: Vec<f64> = (0..3)
                .map(|_| {
                    let (x, y) = (stride::next_stride(&mut a).unwrap().end, stride::next_stride(&mut b).unwrap().end);
                    [x.t - y.t, x.v - y.v, x.delta - y.delta, x.tau - y.tau].iter().map(|d| d.abs()).fold(0.0, f64::max)
                })
                .collect();
            (e, (), ())
        };
        println!("{} (analysis): section errors {:?}, point model's own {:?}", pr.name, errs, own);
        assert_eq!((ea, eb), (None, None), "{}", pr.name);
        for k in [1, 3] {
            let bound = if own[k - 1] > 1e-10 { 10.0 * own[k - 1] } else { 1e-9 };
            assert!(errs[k] <= bound, "{}: analysis tier, stride {k}: error {:e} > {bound:e}", pr.name, errs[k]);
        }
    }
}

#[test]
fn a_large_inertia_converges_to_the_point_model() {
    for name in ["slow_walking", "jogging", "running"] {
        let cfg = Config::for_preset(name).unwrap();
        let nominal = Body::pitching().inertia;
        let err = |f: f64| {
            let body = Body { inertia: f * nominal, ..Body::pitching() };
            let (e, ea, eb) = compare(&cfg, &body, 1);
            assert_eq!((ea, eb), (None, None), "{name}: I = {f} x nominal");
            e[1]
        };
        let errs: Vec<f64> = [1.0, 10.0, 100.0, 1000.0, 10000.0].iter().map(|&f| err(f)).collect();
        println!("{name}: error after one stride at I x 1, 10, 100, 1000, 10000: {errs:?}");
        // From 10 x nominal on the error falls with every decade, and about as 1/I: three decades of I
        // take at least two decades off it. (At the nominal I the pitching stride is far from the point
        // model's, and not always farther than at 10 x: slow walking, docs/PITCHING.md.)
        for w in errs[1..].windows(2) {
            assert!(w[1] < w[0], "{name}: {errs:?} must fall as I grows");
        }
        assert!(errs[4] < 1e-2 * errs[1], "{name}: {errs:?}");
    }
}

/// The classic SLIP (configs/slip.toml) on the pitching body: no torque, no damping, fixed touchdown angle.
fn conservative() -> Config {
    let mut cfg = Config::default();
    cfg.plant.torque = TorqueModel::Off;
    cfg.plant.touchdown = TouchdownRule::FixedAngle;
    cfg.plant.touchdown_angle = -0.3;
    cfg.robot.k = 6000.0;
    cfg.robot.c = 0.0;
    cfg.initial.speed = Some(2.0);
    cfg.initial.heading = -0.19;
    cfg
}

fn start(cfg: &Config, theta: f64, omega: f64) -> Pitching {
    let body = Body::pitching();
    let (v, d, tau) = (cfg.initial_speed(), cfg.initial.heading, cfg.initial.phase);
    Pitching::at_touchdown(cfg, &body, cfg.gait(), v, d, tau, theta, omega).unwrap()
}

#[test]
fn the_conservative_plant_conserves_energy_and_angular_momentum_in_flight() {
    for lo in ["vertical_force", "leg_force"] {
        let mut cfg = conservative();
        cfg.plant.lo_rule = _rhex::params::LiftoffRule::parse(lo).unwrap();
        // Pitched and turning at the first touchdown: the legs of a tripod land and leave at different
        // times, and the body's pitch oscillates on the front and rear legs (the unforced pitching SLIP is
        // not stable in pitch: it falls within a few strides).
        let mut p = start(&cfg, 0.01, 0.1);
        p.start_event_log();
        let mut strides = 0;
        let mut flights = 0;
        let e_start = p.mechanical_energy();
        'run: for _ in 0..3 {
            let e0 = p.mechanical_energy();
            let mut flight_l: Option<f64> = None;
            let t_end = p.t() + 2.0;
            // In small pieces, so that stance and flight are looked at inside as well as at their ends.
            loop {
                let stop = p.advance((p.t() + 2e-3).min(t_end), true);
                if p.status().is_some() {
                    break 'run;
                }
                let e = p.mechanical_energy();
                assert!((e - e_start).abs() <= 1e-9 * e_start, "{lo}: energy {e} from {e_start} at t = {}", p.t());
                let airborne = p.legs().iter().flatten().all(|c| !c.in_stance());
                match (airborne, flight_l) {
                    (true, None) => {
                        flight_l = Some(p.angular_momentum());
                        flights += 1;
                    }
                    (true, Some(l)) => {
                        let dl = (p.angular_momentum() - l).abs();
                        assert!(dl <= 1e-12 * l.abs().max(1e-3), "{lo}: flight angular momentum moved by {dl:e}");
                    }
                    (false, _) => flight_l = None,
                }
                match stop {
                    _rhex::pitching::Stop::Touchdown1 => break,
                    _rhex::pitching::Stop::Time if p.t() < t_end => continue,
                    s => panic!("{lo}: stride ended {s:?}"),
                }
            }
            let e1 = p.mechanical_energy();
            let rel = (e1 - e0).abs() / e0;
            println!("{lo}: stride energy {e0} -> {e1} (relative {rel:e}), pitch {}", p.state()[4]);
            assert!(rel <= 1e-9, "{lo}: relative energy change {rel:e} in a stride");
            strides += 1;
        }
        println!("{lo}: {strides} strides, {flights} flights, end {:?}", p.status());
        assert!(strides >= 1 && flights >= 1, "{lo}: a stride with a flight phase ({strides}, {flights})");
        let log = p.event_log().unwrap();
        let tds: Vec<f64> =
            log.iter().filter(|e| e.tripod == 1 && e.kind == LegEventKind::Touchdown).map(|e| e.t).collect();
        assert!(tds.len() >= 3 && (tds[1] - tds[0]).abs() > 1e-6, "{lo}: tripod 2 lands leg by leg: {tds:?}");
        let amp = p.pitch_range();
        assert!(amp.1 - amp.0 > 1e-3, "{lo}: the body pitches ({amp:?})");
    }
}

#[test]
fn a_symmetric_plant_without_torque_does_not_pitch() {
    for damping in [0.0, 17.5] {
        let mut cfg = conservative();
        cfg.robot.c = damping;
        let mut p = start(&cfg, 0.0, 0.0);
        for k in 0..3 {
            let s = next_stride(&mut p).unwrap_or_else(|e| panic!("c = {damping}: stride {k}: {e:?}"));
            let (lo, hi) = s.pitch_range;
            assert!(lo.abs() <= 1e-12 && hi.abs() <= 1e-12, "c = {damping}: stride {k}: pitch {lo:e}..{hi:e}");
            assert!(s.end.omega.abs() <= 1e-12, "c = {damping}: omega {:e}", s.end.omega);
        }
    }
}

#[test]
fn a_pitched_landing_touches_down_in_the_order_and_at_the_times_of_ballistic_flight() {
    // Jogging's clock, tripod 1 at the start of its slow sweep, body pitched nose up and turning, falling.
    // The legs are nearly massless springs (k = 1e-9 N/m, no damper, no torque): a touchdown does not
    // change the motion, so every leg's touchdown time follows from the flight parabola alone.
    let mut cfg = Config::for_preset("jogging").unwrap();
    cfg.plant.torque = TorqueModel::Off;
    cfg.plant.lo_rule = _rhex::params::LiftoffRule::LegForce;
    cfg.robot.k = 1e-9;
    cfg.robot.c = 0.0;
    cfg.plant.min_leg_fraction = 0.0;
    let gait = cfg.gait();
    let t0 = gait.t_c - gait.t_s();
    let q = [0.0, 0.2, 0.6, -0.4, 0.06, 0.5];
    let body = Body::pitching();
    let mut p = Pitching::in_flight(&cfg, &body, gait, t0, q).unwrap();
    p.start_event_log();
    // The independent calculation: each leg's foot height on the parabola with theta = theta0 + omega s
    // and the hip angle from the clock, its first root by a fine scan and bisection.
    let clock = Clock::with_convention(gait, t0, 0.0, cfg.plant.sweep_convention());
    let (g, l0, d) = (cfg.robot.gravity, cfg.robot.leg_length, body.hip_spacing);
    let height = |j: usize, i: usize, s: f64| {
        let th = q[4] + q[5] * s;
        let z = q[1] + q[3] * s - 0.5 * g * s * s;
        let off = [d, 0.0, -d][i];
        z + off * th.sin() - l0 * (clock.angle(j, t0 + s) - th).cos()
    };
    let window = 0.1;
    let mut expected: Vec<(f64, usize, usize)> = Vec::new();
    for j in 0..2 {
        for i in 0..LEGS {
            let n = 100_000;
            let first = (1..=n).map(|k| window * k as f64 / n as f64).find(|&s| height(j, i, s) <= 0.0);
            if let Some(b) = first {
                let (mut lo, mut hi) = (b - window / n as f64, b);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if height(j, i, mid) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                expected.push((t0 + hi, j, i));
            }
        }
    }
    expected.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(expected.len() >= 3, "the constructed case lands several legs: {expected:?}");
    let last = expected.last().unwrap().0;
    p.advance(last + 1e-3, false);
    assert_eq!(p.status(), None);
    let got: Vec<(f64, usize, usize)> = p
        .event_log()
        .unwrap()
        .iter()
        .filter(|e| e.kind == LegEventKind::Touchdown)
        .map(|e| (e.t, e.tripod, e.leg))
        .collect();
    println!("expected {expected:?}\ngot      {got:?}");
    assert_eq!(got.len(), expected.len(), "every landing and no other");
    for (e, gt) in expected.iter().zip(&got) {
        assert_eq!((e.1, e.2), (gt.1, gt.2), "order");
        assert!((e.0 - gt.0).abs() <= 1e-9, "time of leg {:?}: {} vs {}", (e.1, e.2), gt.0, e.0);
    }
    // Nose up: the rear leg of tripod 1 lands first, the front last.
    let order: Vec<usize> = got.iter().filter(|e| e.1 == 0).map(|e| e.2).collect();
    assert_eq!(order, vec![2, 1, 0]);
}

#[test]
fn body_values_are_validated_with_their_names() {
    let e = Body { inertia: -1.0, ..Body::pitching() }.validate().unwrap_err().to_string();
    assert!(e.contains("body.inertia") && e.contains("-1"), "{e}");
    let e = Body { hip_spacing: 0.4, ..Body::pitching() }.validate().unwrap_err().to_string();
    assert!(e.contains("body.hip_spacing") && e.contains("0.265"), "{e}");
    let e = _rhex::pitching::from_toml_str("[plant]\nbody = \"pitching\"\n[body]\ninertai = 0.2\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("inertai"), "{e}");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml")).unwrap();
    let (cfg, body) = _rhex::pitching::from_toml_str(&text).unwrap();
    assert_eq!(cfg.plant.body, _rhex::pitching::BodyModel::Pitching);
    assert_eq!(body, Body::pitching());
    let e = _rhex::pitching::from_toml_str("[plant]\nbody = \"pitchin\"\n").unwrap_err().to_string();
    assert!(e.contains("pitchin") && e.contains("point") && e.contains("pitching"), "{e}");
    // The point-model simulator refuses a pitching config by name instead of running it as a point.
    let e = _rhex::Sim::new(&cfg).unwrap_err().to_string();
    assert!(e.contains("plant.body") && e.contains("pitching"), "{e}");
}

/// The point model's period-1 fixed point and its stride map's eigenvalues (`_rhex::analysis`).
fn point_fixed_point(cfg: &Config) -> (Vec<f64>, Vec<[f64; 2]>) {
    use _rhex::analysis::{eigen, find_orbit, MapSetup, EIGEN_FD_STEP, SETTLE_STRIDES};
    let setup = MapSetup::new(cfg);
    let o = find_orbit(&setup, SETTLE_STRIDES).unwrap();
    assert_eq!(o.period, 1);
    assert!(o.tightened.is_none());
    let e = eigen::eigen(&setup, &o.points[0], 1, EIGEN_FD_STEP).unwrap();
    (o.points[0].clone(), e.eigenvalues)
}

#[test]
fn the_locked_pitching_fixed_point_and_eigenvalues_are_the_point_models() {
    use _rhex::analysis::EIGEN_FD_STEP;
    use _rhex::pitching::periodic::{self, PitchMap};
    for pr in PRESETS.iter() {
        // Both plants at rtol 1e-13: a finite-difference Jacobian amplifies the maps' difference by
        // 1 / (2 h) = 12500, and at the analysis tier the two differ by up to ~1e-9 near grazing events
        // (see the stride comparison above), which moves eigenvalues by up to 4e-5.
        let cfg = tight(&Config::for_preset(pr.name).unwrap());
        let (xp, ep) = point_fixed_point(&cfg);
        // Newton on the locked pitching map from its own start: the section after 100 strides of the
        // locked plant from the preset's start (not from the point model's answer).
        let map = PitchMap::new(&cfg, &locked());
        let o = periodic::find_fixed_point(&map, None, 100).unwrap_or_else(|e| panic!("{}: {e}", pr.name));
        assert!(o.residual <= 1e-10, "{}: residual {:e}", pr.name, o.residual);
        let at = |l: &str| o.labels.iter().position(|x| x == l).unwrap();
        let mut common = vec![o.x[at("v")], o.x[at("delta")], o.x[at("tau")]];
        if xp.len() == 4 {
            common.push(o.x[at("a2m")]);
        }
        let err = common.iter().zip(&xp).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("{}: fixed point {:?} vs point {:?}: {err:e} ({})", pr.name, common, xp, o.note);
        assert!(err <= 1e-9, "{}: fixed point differs by {err:e}", pr.name);
        // (Newton's minimum-norm steps may leave rounding in theta and omega, which the lock ignores.)
        let (th0, om0) = (o.x[at("theta")], o.x[at("omega")]);
        assert!(th0.abs() <= 1e-15 && om0.abs() <= 1e-15, "{}: theta {th0:e}, omega {om0:e}", pr.name);
        // Eigenvalues. The locked map's image is the point model's section embedded (theta = omega = 0, a
        // tripod's anchors equal: `PitchMap::level`), so its Jacobian along that embedding is the point
        // model's, and its eigenvalues are the point model's. Off the embedding (one leg's anchor moved
        // alone) a level tripod's three liftoffs are simultaneous and a perturbation reorders them: the
        // map is only piecewise smooth there, so the full Jacobian is not the quantity to compare.
        let h = EIGEN_FD_STEP;
        let n = xp.len();
        let common_out = |c: &[f64]| -> Vec<f64> {
            let (x, pat) = map.level(c).unwrap();
            let s = map.step(&x, &pat).unwrap();
            // The image is on the embedding: tripod 1's and tripod 2's anchors each equal to the bit.
            let (y, lab) = (&s.x, map.labels(&s.pattern));
            let a = |l: &str| y[lab.iter().position(|x| x == l).unwrap()];
            assert_eq!((a("theta"), a("omega")), (0.0, 0.0));
            assert_eq!(a("a1f"), a("a1r"), "{}", pr.name);
            if n == 4 {
                assert!(a("a2f") == a("a2m") && a("a2m") == a("a2r"), "{}", pr.name);
            }
            let mut out = vec![a("v"), a("delta"), a("tau")];
            if n == 4 {
                out.push(a("a2m"));
            }
            out
        };
        let mut jac = nalgebra::DMatrix::zeros(n, n);
        for c in 0..n {
            let (mut up, mut dn) = (xp.clone(), xp.clone());
            up[c] += h;
            dn[c] -= h;
            let (u, d) = (common_out(&up), common_out(&dn));
            for r in 0..n {
                jac[(r, c)] = (u[r] - d[r]) / (2.0 * h);
            }
        }
        let e = _rhex::analysis::eigen::eigenvalues(&jac);
        println!("{}: eigenvalues on the embedding {e:?} vs point {ep:?}", pr.name);
        for (a, b) in e.iter().zip(&ep) {
            let d = (a[0] - b[0]).hypot(a[1] - b[1]);
            assert!(d <= 1e-6, "{}: eigenvalue {a:?} vs the point model's {b:?}: {d:e}", pr.name);
        }
        // The full Jacobian: theta and omega's rows and columns are exactly zero (the lock sets them to 0
        // at the start and keeps them there), so two of its eigenvalues are exactly 0; its rank is the
        // point model's, so the other extra ones are 0 to the differences' precision.
        let full = periodic::jacobian(&map, &o.x, &o.pattern, h).unwrap();
        let (th, om) = (at("theta"), at("omega"));
        for k in 0..o.x.len() {
            assert_eq!([full[(th, k)], full[(om, k)], full[(k, th)], full[(k, om)]], [0.0; 4], "{}", pr.name);
        }
        let fe = _rhex::analysis::eigen::eigenvalues(&full);
        let extra = fe[n..].iter().map(|c| c[0].hypot(c[1])).fold(0.0f64, f64::max);
        let moved = fe[..n].iter().zip(&ep).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0f64, f64::max);
        println!(
            "{}: full {}-coordinate Jacobian: its {} extra eigenvalues are at most {extra:.1e}; its leading {n} are \
             within {moved:.1e} of the point model's (piecewise smooth off the embedding)",
            pr.name,
            o.x.len(),
            o.x.len() - n
        );
        assert!(extra <= 1e-6, "{}: extra eigenvalues up to {extra:e}", pr.name);
    }
}

#[test]
fn every_pitching_fixed_point_found_is_one() {
    use _rhex::pitching::periodic::{self, PitchMap};
    let mut found = 0;
    for pr in PRESETS.iter() {
        let cfg = Config::for_preset(pr.name).unwrap();
        let (xp, _) = point_fixed_point(&cfg);
        let map = PitchMap::new(&cfg, &Body::pitching());
        let Ok(o) = periodic::find_fixed_point(&map, Some(&xp), 100) else { continue };
        found += 1;
        assert!(o.residual <= 1e-10, "{}: residual {:e}", pr.name, o.residual);
        // Independently of Newton's bookkeeping: one stride of the plant from the point returns to it,
        // with the same legs in stance, and the plant's stride gives the reported speed and period.
        let mut p = o.map.start(&o.x, &o.pattern).unwrap();
        let s = next_stride(&mut p).unwrap();
        let (x1, pat1) = o.map.coords(&p);
        assert_eq!(pat1, o.pattern, "{}", pr.name);
        let r = stride::distance(&x1, &o.x);
        println!("{}: pitching fixed point residual {r:e} ({}), speed {}", pr.name, o.note, o.speed);
        assert!(r <= 1e-10, "{}: P(x) - x = {r:e}", pr.name);
        assert!((s.duration() - o.period).abs() <= 1e-12 && (s.distance() / s.duration() - o.speed).abs() <= 1e-12);
        // An entrained period-1 gait: one clock period per stride.
        assert!(
            (o.period - cfg.gait().t_c).abs() <= 1e-9,
            "{}: period {} vs t_c {}",
            pr.name,
            o.period,
            cfg.gait().t_c
        );
    }
    assert!(found > 0, "no preset has a pitching fixed point to check");
}
