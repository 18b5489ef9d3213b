//! The numerics tiers measured against each other (`params::Numerics`): the same strides from the same
//! states in two tiers, their stride-map error, terminations and cost. `examples/tiers.rs` prints the
//! table (docs/BENCHMARKS.md "Numerics tiers"); `tests/tiers.rs` holds the env tier to its contract.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::params::{Config, Gait, GaitSpec, Numerics, PRESETS};
use crate::sim::{Counters, Sim, Touchdown};
use crate::stride::{next_stride, RunEnd};

/// The env's default action box, physical units, in `GAIT_FIELDS` order (a copy of
/// `rhex_gym/envs/spaces.py`'s `DEFAULT_ACTION_BOUNDS`; tests/test_tiers.py checks they agree).
pub const ACTION_BOX: [(f64, f64); 6] = [(0.2, 1.0), (0.2, 0.8), (0.3, 1.2), (-0.4, 0.4), (5.0, 60.0), (0.1, 2.5)];

/// The env tier's contract: stride-map error relative to the analysis tier.
pub const ENV_CONTRACT: f64 = 1e-8;

/// The step cap of the reference's perturbed twin (`StrideComparison::ill_conditioned`), s.
pub const PERTURBED_CAP: f64 = 0.015;

/// `n` gaits drawn uniformly from `ACTION_BOX` with a seeded generator.
pub fn random_gaits(seed: u64, n: usize) -> Vec<Gait> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut a = [0.0; 6];
            for (v, (lo, hi)) in a.iter_mut().zip(ACTION_BOX) {
                *v = rng.random_range(lo..=hi);
            }
            Gait::from_array(a)
        })
        .collect()
}

/// The section coordinates of a touchdown compared across tiers: `(v, delta, tau[, p_rel])`.
fn coords(td: &Touchdown) -> Vec<f64> {
    let mut v = vec![td.v, td.delta, td.tau];
    v.extend(td.p_rel);
    v
}

/// Relative error of touchdown `b` against the reference `a`: per coordinate, the difference over the
/// reference's magnitude floored at a tenth of the coordinate's scale (0.1 m/s, 0.1 rad, 0.1 t_c,
/// 0.1 zeta_0), so that a coordinate near zero (the phase at a symmetric gait) is not divided by zero;
/// the largest over the coordinates. Infinite when tripod 2's contact differs.
pub fn relative_error(a: &Touchdown, b: &Touchdown, t_c: f64, leg_length: f64) -> f64 {
    let (xa, xb) = (coords(a), coords(b));
    if xa.len() != xb.len() {
        return f64::INFINITY;
    }
    let floor = [0.1, 0.1, 0.1 * t_c, 0.1 * leg_length];
    xa.iter().zip(&xb).zip(floor).map(|((p, q), f)| (p - q).abs() / p.abs().max(f)).fold(0.0, f64::max)
}

/// One stride from the same state in two tiers.
#[derive(Debug, Clone)]
pub struct StrideComparison {
    /// Relative error of the tested tier's end touchdown (`relative_error`); 0 when both ended alike
    /// without a touchdown.
    pub error: f64,
    /// How each stride ended: `None` at a touchdown.
    pub ends: [Option<RunEnd>; 2],
    pub counters: [Counters; 2],
    /// The reference tier disagrees with itself by more than `ENV_CONTRACT` when its steps are placed
    /// differently (`PERTURBED_CAP`): a stride near a grazing event, whose outcome flips with step
    /// placement, has no answer to 1e-8; such strides are counted, not held to the contract.
    pub ill_conditioned: bool,
}

impl StrideComparison {
    /// Both ended the same way (a touchdown each, or the same termination).
    pub fn same_end(&self) -> bool {
        self.ends[0] == self.ends[1]
    }
}

/// `sim`'s plant with numerics `tier` and no explicit tolerances or cap.
pub fn in_tier(sim: &Sim, tier: Numerics) -> Sim {
    let mut s = sim.clone();
    s.plant.numerics = Some(tier);
    s.plant.rtol = None;
    s.plant.atol = None;
    s.plant.max_step = None;
    s
}

/// `sim` with its plant replaced (a candidate setting of `examples/tiers.rs`).
pub fn with_plant(sim: &Sim, plant: crate::params::Plant) -> Sim {
    let mut s = sim.clone();
    s.plant = plant;
    s
}

/// A copy of `env` with `change` applied to its plant (its episode config and its robot's).
pub fn switched_env(env: &crate::env::RobotEnv, change: impl Fn(&mut crate::params::Plant)) -> crate::env::RobotEnv {
    let mut e = env.clone();
    change(&mut e.base.plant);
    change(e.sim.plant_mut());
    e
}

/// The next stride of `reference` and of `tested` (two copies of one state in different numerics).
pub fn compare_stride(reference: &Sim, tested: &Sim) -> (StrideComparison, Sim) {
    let (mut a, mut b) = (reference.clone(), tested.clone());
    let (ra, rb) = (next_stride(&mut a), next_stride(&mut b));
    let t_c = reference.clock.active[0].t_c;
    let l = reference.robot.leg_length;
    let (error, ends, counters) = match (&ra, &rb) {
        (Ok(sa), Ok(sb)) => (relative_error(&sa.end, &sb.end, t_c, l), [None, None], [sa.counters, sb.counters]),
        _ => {
            let end = |r: &Result<crate::stride::Stride, RunEnd>| r.as_ref().err().copied();
            let (ea, eb) = (end(&ra), end(&rb));
            let err = if ea == eb { 0.0 } else { f64::INFINITY };
            let cnt = |r: &Result<crate::stride::Stride, RunEnd>, s: &Sim, s0: &Sim| match r {
                Ok(st) => st.counters,
                Err(_) => s.counters.since(&s0.counters),
            };
            (err, [ea, eb], [cnt(&ra, &a, reference), cnt(&rb, &b, tested)])
        }
    };
    let mut twin = reference.clone();
    twin.plant.max_step = Some(PERTURBED_CAP);
    let rt = next_stride(&mut twin);
    let ill_conditioned = match (&ra, &rt) {
        (Ok(sa), Ok(st)) => relative_error(&sa.end, &st.end, t_c, l) > ENV_CONTRACT,
        (Err(ea), Err(et)) => ea != et,
        _ => true,
    };
    (StrideComparison { error, ends, counters, ill_conditioned }, a)
}

/// Strides of one gait compared: `strides` strides from `start`, each from the reference tier's state
/// (so the errors measure the map, not their growth along an unstable run), until the reference ends.
pub fn compare_run(start: &Sim, tested: impl Fn(&Sim) -> Sim, strides: usize) -> Vec<StrideComparison> {
    let mut cur = in_tier(start, Numerics::Analysis);
    let mut out = Vec::with_capacity(strides);
    for _ in 0..strides {
        let (c, next) = compare_stride(&cur, &tested(&cur));
        let ended = c.ends[0].is_some();
        out.push(c);
        if ended {
            break;
        }
        cur = next;
    }
    out
}

/// The start of a random gait's run: the default config (jogging's initial speed) with `gait`.
pub fn gait_start(gait: &Gait) -> Sim {
    let [t_c, duty, phi_s, phi_o, k_p, k_d] = gait.to_array();
    let spec = GaitSpec {
        preset: Some("jogging".into()),
        t_c: Some(t_c),
        duty: Some(duty),
        phi_s: Some(phi_s),
        phi_o: Some(phi_o),
        k_p: Some(k_p),
        k_d: Some(k_d),
    };
    let cfg = Config { gait: spec, ..Config::default() };
    Sim::new(&cfg).unwrap_or_else(|e| panic!("a gait inside the action box is valid: {e}"))
}

/// The start of a preset's run: its fixed point if the analysis finds one, else its default start.
pub fn preset_start(name: &str) -> Sim {
    let cfg = Config::for_preset(name).unwrap_or_else(|e| panic!("{e}"));
    let setup = crate::analysis::map::MapSetup::new(&cfg);
    match crate::analysis::periodic::find_orbit(&setup, 100) {
        Ok(orbit) => setup.start(&orbit.points[0]).unwrap_or_else(|_| Sim::new(&cfg).unwrap()),
        Err(_) => Sim::new(&cfg).unwrap_or_else(|e| panic!("{e}")),
    }
}

/// The preset names, in Table 3's order.
pub fn preset_names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}
