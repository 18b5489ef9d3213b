//! No event missed (issue 22): the default integrator finds every event a fine fixed-step reference
//! finds, at the same time to the reference's resolution, on uneven ground; and the two cases the issue
//! found, constructed: a flight foot grazing a tread (a touchdown the root search gave up on) and a COM
//! passing a riser's corner within the fall height (a fall between step ends).

use _rhex::analysis::map::MapSetup;
use _rhex::analysis::periodic::find_orbit;
use _rhex::analysis::terrain::run_after_step;
use _rhex::params::{Config, GaitSpec, Integrator, LiftoffRule, TouchdownRule, PAPER_GAITS};
use _rhex::sim::{Event, EventKind, StopAt, Termination};
use _rhex::terrain::{TerrainKind, TerrainSpec};
use _rhex::Sim;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;
use common::slip_config;

/// The reference: the classical RK4 at 128 substeps of the 1 kHz tick (128 kHz, 7.8 us steps; at 16 kHz
/// its own error moves tangential liftoffs by up to 0.4 ms).
const REF_SUBSTEPS: u32 = 128;
/// Random cases of the property test.
const CASES: usize = 150;
/// Simulated time per random case, s.
const CASE_TIME: f64 = 2.0;

fn reference(c: &Config) -> Config {
    let mut r = c.clone();
    r.plant.integrator = Integrator::Rk4;
    r.plant.substeps = std::env::var("REF_SUB").map_or(REF_SUBSTEPS, |v| v.parse().unwrap());
    r
}

/// Event times must agree to this, s: one step of RK4 at 16 kHz (the reference). Against the
/// 128 kHz reference the late liftoffs of some cases differ by up to 6e-5 s (after several strides, a
/// tangential crossing amplifies the two solutions' difference; at 16 kHz by up to 4e-4 s).
const TIME_TOL: f64 = 1.0 / 16_000.0;

fn events(c: &Config, time: f64) -> Vec<Event> {
    let mut sim = Sim::new(c).unwrap();
    sim.start_event_log();
    let t_end = sim.t() + time;
    sim.advance(t_end, StopAt::default());
    sim.event_log().unwrap()
}

/// A random case: a paper gait's plant, a gait drawn from the env's action box (or near the preset),
/// a liftoff rule, a perturbed start and a random profile (step, stairs or random treads).
fn random_case(rng: &mut ChaCha8Rng) -> Config {
    let preset = PAPER_GAITS[rng.random_range(0..PAPER_GAITS.len())];
    let mut c = Config::for_preset(preset).unwrap();
    // The env's default action box (rhex_gym/envs/spaces.py DEFAULT_ACTION_BOUNDS).
    let bounds = [(0.2, 1.0), (0.2, 0.8), (0.3, 1.2), (-0.4, 0.4), (5.0, 60.0), (0.1, 2.5)];
    let mut g = c.gait().to_array();
    let near = rng.random_bool(0.5);
    for (v, (lo, hi)) in g.iter_mut().zip(bounds) {
        *v = if near {
            (*v + 0.1 * (hi - lo) * rng.random_range(-1.0..1.0)).clamp(lo, hi)
        } else {
            rng.random_range(lo..hi)
        };
    }
    let [t_c, duty, phi_s, phi_o, k_p, k_d] = g;
    c.gait.preset = None;
    (c.gait.t_c, c.gait.duty, c.gait.phi_s, c.gait.phi_o, c.gait.k_p, c.gait.k_d) =
        (Some(t_c), Some(duty), Some(phi_s), Some(phi_o), Some(k_p), Some(k_d));
    c.plant.lo_rule =
        [LiftoffRule::VerticalForce, LiftoffRule::LegForce, LiftoffRule::RestLength][rng.random_range(0..3)];
    c.initial.speed = Some(c.initial_speed() * rng.random_range(0.8..1.2));
    c.initial.heading += rng.random_range(-0.05..0.05);
    c.initial.phase += rng.random_range(-0.01..0.01);
    let at = rng.random_range(0.35..0.6);
    c.terrain = match rng.random_range(0..3) {
        0 => TerrainSpec { kind: TerrainKind::Step, at, height: rng.random_range(-0.1..0.12), ..Default::default() },
        1 => {
            let n = rng.random_range(3..8);
            TerrainSpec {
                kind: TerrainKind::Stairs,
                at,
                lengths: (0..n).map(|_| rng.random_range(0.03..0.3)).collect(),
                heights: (0..n).map(|_| rng.random_range(-0.06..0.1)).collect(),
                ..Default::default()
            }
        }
        _ => TerrainSpec {
            kind: TerrainKind::RandomSteps,
            at,
            height_std: rng.random_range(0.005..0.03),
            patch_length: [0.03, 0.3],
            extent: 10.0,
            seed: rng.random(),
            ..Default::default()
        },
    };
    c
}

thread_local! {
    /// The largest time difference of two events of the same kind compared, s.
    static MAX_DT: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

/// A stance of zero length: a touchdown of tripod `j` at `i` and its liftoff within 1e-9 s. Under the
/// `rest_length` rule the liftoff guard `l - zeta` is zero at touchdown by construction; when the leg
/// extends at once, whether the guard was armed (positive, by rounding) decides between lifting off
/// at once and staying in stance, in either stepper: a branch of the model that rounding picks.
fn zero_stance(e: &[Event], i: usize) -> bool {
    matches!((e.get(i), e.get(i + 1)), (Some(a), Some(b))
        if matches!((a.kind, b.kind), (EventKind::Touchdown(j), EventKind::Liftoff(k)) if j == k) && b.t - a.t < 1e-9)
}

/// Where two event sequences first disagree (kind, or time beyond `tol`), if they do; the comparison
/// stops at a zero-length stance in either (`zero_stance`), counted in `branches`.
fn first_disagreement(
    a: &[Event],
    b: &[Event],
    tol: f64,
    branches: &mut usize,
    compared: &mut usize,
) -> Option<String> {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        *compared += 1;
        if x.kind == y.kind {
            MAX_DT.with(|m| m.set(m.get().max((x.t - y.t).abs())));
        }
        if zero_stance(a, i) || zero_stance(b, i) {
            *branches += 1;
            return (x.kind != y.kind || (x.t - y.t).abs() > tol)
                .then(|| format!("event {i} (a zero-length stance follows): default {x:?}, reference {y:?}"));
        }
        let tol = match x.kind {
            // The fixed stepper sees a fall at the end of the step it happens in.
            EventKind::End(_) => tol + 1e-9,
            _ => tol,
        };
        if x.kind != y.kind || (x.t - y.t).abs() > tol {
            return Some(format!("event {i}: default {x:?}, reference {y:?}"));
        }
    }
    (a.len() != b.len()).then(|| format!("{} events vs the reference's {}", a.len(), b.len()))
}

#[test]
fn the_default_finds_every_event_the_fine_reference_finds() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let (mut cases, mut compared, mut ends, mut branches, mut failures) = (0, 0, 0, 0, Vec::new());
    let n_cases = std::env::var("EVENTS_CASES").map_or(CASES, |v| v.parse().unwrap());
    while cases < n_cases {
        let c = random_case(&mut rng);
        let (a, b) = (events(&c, CASE_TIME), events(&reference(&c), CASE_TIME));
        cases += 1;
        ends += a.iter().filter(|e| matches!(e.kind, EventKind::End(_))).count();
        // Touchdowns and liftoffs: the reference locates its own to 1e-12 s, its solution is within its
        // truncation error of the true one; a fall it sees only at its step's end.
        if std::env::var("EVENTS_CASE").is_ok_and(|v| v == cases.to_string()) {
            eprintln!("{c:?}\ndefault {a:#?}\nreference {b:#?}");
        }
        if let Some(d) = first_disagreement(&a, &b, TIME_TOL, &mut branches, &mut compared) {
            failures.push(format!("case {cases} ({:?}, {:?}): {d}", c.gait, c.terrain.kind));
        }
    }
    let max_dt = MAX_DT.with(|m| m.get());
    eprintln!("{cases} cases, {compared} events compared, {ends} ends, {branches} stopped at a zero-length stance; largest time difference {max_dt:.2e} s");
    assert!(compared > 1500 && ends > 25, "{compared} events, {ends} ends: the cases are too easy");
    assert!(failures.is_empty(), "{} of {cases} cases disagree:\n{}", failures.len(), failures.join("\n"));
}

/// The conservative SLIP with a riser far ahead (2 m), its flight foot at a fixed angle, launched in
/// flight at `(0, z)` with vertical velocity `vz` and forward speed `vy`.
fn slip_graze(z: f64, vy: f64, vz: f64) -> (Sim, f64) {
    let mut c = slip_config(TouchdownRule::FixedAngle);
    c.terrain = TerrainSpec { kind: TerrainKind::Step, at: 2.0, height: 0.05, ..Default::default() };
    let mut sim = Sim::new(&c).unwrap();
    sim.launch_at([0.0, z, vy, vz]);
    let foot_drop = c.robot.leg_length * c.plant.touchdown_angle.cos();
    (sim, foot_drop)
}

#[test]
fn a_shallow_graze_of_a_tread_touches_down_at_the_parabola_root() {
    let g = slip_config(TouchdownRule::FixedAngle).robot.gravity;
    // The foot 6 um above the tread, rising to 0.2 mm and back (12.5 ms), or starting 0.2 mm above at
    // its apex: either way it lands on the tread at the parabola's root.
    let rise = |h0: f64, top: f64| (2.0 * g * (top - h0)).sqrt();
    // At the SLIP's 2 m/s (configs/slip.toml) and at 4 m/s.
    let cases = [(6e-6, rise(6e-6, 2e-4)), (2e-4, 0.0), (6e-6, 0.0), (2e-4, rise(2e-4, 2.2e-4))];
    for (vy, (h0, vz)) in [2.0, 4.0].into_iter().flat_map(|v| cases.map(|c| (v, c))) {
        let (mut sim, drop) = slip_graze(0.0, vy, 0.0);
        let t0 = sim.t();
        sim.launch_at([0.0, drop + h0, vy, vz]);
        sim.start_event_log();
        let t_root = (vz + (vz * vz + 2.0 * g * h0).sqrt()) / g;
        // Just past the root: the foot is in stance on the tread.
        sim.advance(t0 + t_root + 1e-4, StopAt::default());
        let log = sim.event_log().unwrap();
        let first = log.first().unwrap_or_else(|| panic!("vy {vy}, h0 {h0}, vz {vz}: no event by the root"));
        assert_eq!(first.kind, EventKind::Touchdown(1), "vy {vy}, h0 {h0}, vz {vz}: {log:?}");
        assert!(
            (first.t - t0 - t_root).abs() < 1e-9,
            "vy {vy}, h0 {h0}: touchdown at {} s, the root at {t_root} s",
            first.t - t0
        );
        assert!(sim.contact()[1].foot().unwrap()[1] == 0.0, "the foot lands on the lower tread");
    }
}

#[test]
fn a_com_passing_a_riser_within_the_fall_height_in_flight_is_a_fall() {
    // Both tripods in flight (fixed angle 0.8 rad: the feet trail 0.12 m behind the COM, 0.12 m below),
    // the COM 5 mm above the corner's height and 1 cm short of the riser, moving forward and up at
    // 1 m/s: it passes over the upper tread below min_height (2 cm) for about 6 ms.
    let mut c = slip_config(TouchdownRule::FixedAngle);
    c.plant.touchdown_angle = 0.8;
    let (at, h) = (1.0, 0.12);
    c.terrain = TerrainSpec { kind: TerrainKind::Step, at, height: h, ..Default::default() };
    let mut sim = Sim::new(&c).unwrap();
    let t0 = sim.t();
    sim.launch_at([at - 0.01, h + 0.005, 1.0, 1.0]);
    sim.start_event_log();
    sim.advance(t0 + 0.05, StopAt::default());
    let log = sim.event_log().unwrap();
    assert_eq!(sim.status(), Some(Termination::Fall), "{log:?}");
    // The COM reaches the riser's plane after 10 ms, below the fall height over the tread.
    let end = log.last().unwrap();
    assert!((end.t - t0 - 0.01).abs() < 1e-9, "fall at {} s after launch, not 0.01", end.t - t0);
}

#[test]
fn steps_up_near_jogging_and_running_limits_end_as_the_fine_reference_ends() {
    // The COM passes the riser within min_height for a few ms in stance near these heights (issue 22):
    // the default and the reference must agree on survival and on how each run ends.
    for (name, heights) in [("jogging", [0.146, 0.148, 0.150, 0.1507]), ("running", [0.128, 0.130, 0.1314, 0.132])] {
        let cfg = Config::for_preset(name).unwrap();
        let setup = MapSetup::new(&cfg);
        let orbit = find_orbit(&setup, 60).unwrap();
        let x = orbit.points[0].clone();
        let setup = match orbit.tightened {
            Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
            None => setup,
        };
        let ref_setup = MapSetup::new(&reference(&setup.cfg));
        for h in heights {
            let (sa, ea, _) = run_after_step(&setup, &x, h, false);
            let (sb, eb, _) = run_after_step(&ref_setup, &x, h, false);
            assert_eq!((ea, sa.len()), (eb, sb.len()), "{name}, step up {h} m: default vs RK4 at 128 kHz");
        }
    }
}

#[test]
fn the_conservative_slip_over_a_step_ends_as_the_fine_reference_ends() {
    // configs/slip.toml on slow walking's clock (a row of `rhex-gym terrain --config configs/slip.toml`):
    // steps between the limits reported before (10.63 cm down, 0.66 cm up) and after (10.81, 0.69).
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/slip.toml")).unwrap();
    let mut cfg = Config::from_toml_str(&text).unwrap();
    cfg.gait = GaitSpec { preset: Some("slow_walking".into()), ..Default::default() };
    let setup = MapSetup::new(&cfg);
    let orbit = find_orbit(&setup, 100).unwrap();
    let x = orbit.points[0].clone();
    let setup = match orbit.tightened {
        Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
        None => setup,
    };
    let ref_setup = MapSetup::new(&reference(&setup.cfg));
    for h in [-0.1070, -0.1075, 0.0067, 0.0068] {
        let (sa, ea, _) = run_after_step(&setup, &x, h, false);
        let (sb, eb, _) = run_after_step(&ref_setup, &x, h, false);
        assert_eq!((ea, sa.len()), (eb, sb.len()), "SLIP, step {h} m: default vs RK4 at 128 kHz");
    }
}

#[test]
fn an_endless_graze_is_never_given_up_silently() {
    // A foot skimming a tread for the whole flight: each search either concludes or ends its step
    // where it stopped, so the flight goes on to the touchdown (or the stride ends with a named reason).
    let (mut sim, drop) = slip_graze(0.0, 4.0, 0.0);
    let t0 = sim.t();
    sim.launch_at([0.0, drop + 1e-9, 4.0, (2.0 * 9.81 * 1e-7f64).sqrt()]);
    sim.start_event_log();
    sim.advance(t0 + 0.1, StopAt::default());
    let log = sim.event_log().unwrap();
    assert_eq!(log.first().map(|e| e.kind), Some(EventKind::Touchdown(1)), "{log:?}");
}
