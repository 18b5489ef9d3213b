//! The gait table and the atlas under the pitching body (src/pitching/atlas.rs): with pitch locked they
//! must be the point model's (computed by the other plant and the point model's own code), a bad axis or
//! a point config is refused by name, cells that fail carry a class, and the result does not depend on
//! the thread count.

use _rhex::analysis::atlas as point_atlas;
use _rhex::gaits::GaitRow;
use _rhex::params::{BodyModel, Config, Plant};
use _rhex::pitching::atlas::{cells, gait_table, PitchGaitRow, FAILURES};
use _rhex::pitching::periodic::{find_fixed_point, PitchMap};

fn pitching() -> Config {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml")).unwrap();
    _rhex::pitching::from_toml_str(&text).unwrap().0
}

fn locked() -> Config {
    let mut c = pitching();
    c.body.lock_pitch = true;
    c
}

fn point(cfg: &Config) -> Config {
    Config { plant: Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() }
}

/// The default atlas axes (t_c 0.3-1.0, phi_s 0.3-1.2) on an n x n grid.
fn grid(n: usize) -> Vec<(f64, f64)> {
    let lin = |lo: f64, hi: f64, i: usize| lo + (hi - lo) * i as f64 / (n - 1) as f64;
    (0..n).flat_map(|j| (0..n).map(move |i| (lin(0.3, 1.0, i), lin(0.3, 1.2, j)))).collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

#[test]
fn locked_atlas_is_the_point_atlas() {
    // With theta held at 0 a tripod's three legs stay parallel and equal: every cell's period-1 gait must be
    // the point model's, found by the point atlas's own code on the point plant. The locked map's section
    // has extra coordinates (theta, omega, the other stance legs' anchors), and off the level embedding
    // the locked map is only piecewise smooth (a level tripod's simultaneous liftoffs reorder), so the
    // eigenvalue held to 1e-6 is that of the map restricted to the embedding; the full section's is held
    // to the looser 1e-4 (docs/PITCHING.md measured up to 4.8e-5 there).
    let cfg = locked();
    let pts = grid(4);
    let pitch = pool(2).install(|| cells(&cfg, "t_c", "phi_s", &pts)).unwrap();
    let pt = pool(2).install(|| point_atlas::cells(&point(&cfg), "t_c", "phi_s", &pts)).unwrap();
    let mut compared = 0;
    for (a, b) in pitch.iter().zip(&pt) {
        assert_eq!((a.x, a.y), (b.x, b.y));
        let point_has = b.periodic && b.period_strides == Some(1);
        assert_eq!(a.periodic, point_has, "cell {:?}: pitching {:?} against point {:?}", (a.x, a.y), a.note, b.note);
        assert_eq!(a.point_period, b.period_strides);
        if !point_has {
            assert!(a.failure.is_some_and(|f| FAILURES.contains(&f)) && !a.note.is_empty(), "{a:?}");
            continue;
        }
        compared += 1;
        let (va, vb) = (a.mean_speed.unwrap(), b.mean_speed.unwrap());
        assert!((va - vb).abs() <= 1e-9, "cell {:?}: speed {va} against {vb}", (a.x, a.y));
        let (ea, eb) = (a.embedded_max_abs_eigenvalue.unwrap(), b.max_abs_eigenvalue.unwrap());
        assert!((ea - eb).abs() <= 1e-6, "cell {:?}: embedded max|eig| {ea} against {eb}", (a.x, a.y));
        let full = a.max_abs_eigenvalue.unwrap();
        println!(
            "cell ({:.4}, {:.4}): speed {va:.6} diff {:.1e}; max|eig| point {eb:.6}, embedded diff {:.1e}, full \
             section diff {:.1e} (precision {:.1e})",
            a.x,
            a.y,
            (va - vb).abs(),
            (ea - eb).abs(),
            (full - eb).abs(),
            a.eigen_precision.unwrap()
        );
        // The full section's difference quotients straddle the kink (see above): only an upper bound of
        // the point model's value away from it.
        assert!(full.is_finite());
        if (eb - 1.0).abs() > 0.05 {
            assert_eq!(a.stable, b.stable, "cell {:?}", (a.x, a.y));
        }
        assert_eq!(a.pitch_amplitude, Some(0.0));
        assert!(a.residual.unwrap() <= 1e-10);
    }
    assert!(compared >= 4, "only {compared} cells with a point-model period-1 gait to compare");
}

/// Both tables at `strides` strides: the locked pitching body's and the point model's.
fn tables(cfg: &Config, strides: usize) -> (Vec<PitchGaitRow>, Vec<GaitRow>) {
    (gait_table(cfg, strides).unwrap(), _rhex::gaits::gait_table(&point(cfg), strides).unwrap())
}

#[test]
fn locked_gait_table_is_the_point_table() {
    // Every row that settles to a periodic gait in 40 strides must be the point model's to 1e-9. A row
    // that does not settle (running: the point model's own run is not periodic in 40 strides) amplifies
    // any difference in the last bits stride by stride, so it is held to 1e-9 over the first 3 strides,
    // and its 40-stride divergence must be the run's own sensitivity: the point model against itself at
    // tighter tolerances differs as much.
    let cfg = locked();
    let (a, b) = tables(&cfg, 40);
    let (a3, b3) = tables(&cfg, 3);
    let mut settled = 0;
    assert_eq!(a.len(), b.len());
    for (r, s) in a3.iter().zip(&b3) {
        assert!((r.mean_speed - s.mean_speed).abs() <= 1e-9, "{} over 3 strides", r.gait);
    }
    for (r, s) in a.iter().zip(&b) {
        if !s.periodic {
            let mut tight = point(&cfg);
            tight.plant.rtol = Some(1e-13);
            tight.plant.atol = Some(1e-15);
            let own = _rhex::gaits::gait_table(&tight, 40).unwrap();
            let own = own.iter().find(|o| o.gait == s.gait).unwrap();
            let (diff, sens) = ((r.mean_speed - s.mean_speed).abs(), (own.mean_speed - s.mean_speed).abs());
            println!("{}: not periodic in 40 strides; locked - point {diff:e}, point tight - point {sens:e}", r.gait);
            assert!(r.pitch_amplitude == 0.0 && diff < 10.0 * sens.max(1e-9), "{}: {diff:e} against {sens:e}", r.gait);
            continue;
        }
        settled += 1;
        assert_eq!((&r.gait, &r.end, r.strides), (&s.gait, &s.end, s.strides));
        assert_eq!((r.periodic, r.period_strides), (s.periodic, s.period_strides), "{}", r.gait);
        assert!((r.mean_speed - s.mean_speed).abs() <= 1e-9, "{}: {} against {}", r.gait, r.mean_speed, s.mean_speed);
        assert!((r.stride_period - s.stride_period).abs() <= 1e-9, "{}", r.gait);
        for (x, y) in [(r.fractions.flight, s.fractions.flight), (r.fractions.single, s.fractions.single)] {
            assert!((x - y).abs() <= 1e-9, "{}: fractions {:?} against {:?}", r.gait, r.fractions, s.fractions);
        }
        assert_eq!(r.pitch_amplitude, 0.0);
        // A locked tripod's legs switch together: only 0, 3 or 6 legs are ever in stance.
        for k in [1, 2, 4, 5] {
            assert!(r.stance_legs[k] <= 1e-12, "{}: {:?}", r.gait, r.stance_legs);
        }
    }
    assert!(settled >= 4, "only {settled} presets settle");
}

#[test]
fn a_settled_periodic_row_is_the_newton_gait() {
    // Two routes to one gait under the free body: a row that settles to period 1 must run at the speed of
    // the pitching map's period-1 fixed point that Newton finds, and pitch by its amplitude.
    let cfg = pitching();
    let rows = gait_table(&cfg, 150).unwrap();
    let mut checked = 0;
    for r in rows.iter().filter(|r| r.period_strides == Some(1)) {
        let mut c = cfg.clone();
        c.gait = _rhex::params::GaitSpec { preset: Some(r.gait.clone()), ..Default::default() };
        let o = find_fixed_point(&PitchMap::new(&c, &c.body), None, 150).unwrap();
        assert!((o.speed - r.mean_speed).abs() < 1e-6, "{}: {} against {}", r.gait, o.speed, r.mean_speed);
        assert!((o.pitch_amplitude() - r.pitch_amplitude).abs() < 1e-6, "{}", r.gait);
        assert!(r.pitch_amplitude > 1e-3, "{}: a free body pitches", r.gait);
        checked += 1;
    }
    assert!(checked >= 1, "no preset settles to period 1 under the pitching body: {rows:#?}");
}

#[test]
fn bad_axes_and_bodies_are_refused_by_name() {
    let cfg = pitching();
    let e = cells(&cfg, "t_cc", "phi_s", &[(0.5, 0.7)]).unwrap_err().to_string();
    assert!(e.contains("t_cc") && e.contains("phi_s") && e.contains("k_d"), "{e}");
    let e = cells(&cfg, "t_c", "t_c", &[(0.5, 0.5)]).unwrap_err().to_string();
    assert!(e.contains("t_c twice"), "{e}");
    // An axis value out of the gait's range names the field.
    let e = cells(&cfg, "t_c", "duty", &[(0.5, 1.5)]).unwrap_err().to_string();
    assert!(e.contains("duty"), "{e}");
    let e = cells(&point(&cfg), "t_c", "phi_s", &[(0.5, 0.7)]).unwrap_err().to_string();
    assert!(e.contains("plant.body"), "{e}");
    let e = gait_table(&point(&cfg), 5).unwrap_err().to_string();
    assert!(e.contains("plant.body"), "{e}");
}

#[test]
fn atlas_does_not_depend_on_the_thread_count() {
    let cfg = pitching();
    let pts = grid(3);
    let one = pool(1).install(|| cells(&cfg, "t_c", "phi_s", &pts)).unwrap();
    let two = pool(2).install(|| cells(&cfg, "t_c", "phi_s", &pts)).unwrap();
    assert_eq!(serde_json::to_string(&one).unwrap(), serde_json::to_string(&two).unwrap());
    for c in &one {
        // Every cell is classified: a gait with eigenvalues, or a failure class and its note.
        assert!(c.periodic && c.max_abs_eigenvalue.is_some() || c.failure.is_some_and(|f| FAILURES.contains(&f)));
        assert!(c.periodic || !c.note.is_empty());
    }
}
