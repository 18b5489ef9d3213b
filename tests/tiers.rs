//! The numerics tiers (`params::Numerics`): the env tier holds its contract against the analysis tier
//! (stride-map error <= 1e-8 relative at every preset and 256 seeded random gaits across the action box,
//! the same terminations on a seeded 10^4-stride batch run), each tier is deterministic across batch
//! sizes and thread counts, and the defaults are the callers' (analysis for `Sim`, env for an env).

use _rhex::batch::Batch;
use _rhex::env::StepResult;
use _rhex::params::{Config, Gait, Numerics, Plant};
use _rhex::sim::Sim;
use _rhex::task::TaskSpec;
use _rhex::tiers::{
    compare_run, gait_start, in_tier, preset_names, preset_start, random_gaits, switched_env, StrideComparison,
    ACTION_BOX, ENV_CONTRACT, PERTURBED_CAP,
};

fn env(s: &Sim) -> Sim {
    in_tier(s, Numerics::Env)
}

/// Every compared stride within the contract; returns how many strides had a touchdown in both tiers.
fn check(name: &str, run: &[StrideComparison]) -> usize {
    let mut compared = 0;
    for (k, c) in run.iter().enumerate() {
        if c.ill_conditioned {
            continue;
        }
        assert!(c.same_end(), "{name} stride {k}: the tiers end differently: {:?}", c.ends);
        assert!(c.error <= ENV_CONTRACT, "{name} stride {k}: env tier error {:e} > {ENV_CONTRACT:e}", c.error);
        compared += usize::from(c.ends[0].is_none());
    }
    compared
}

#[test]
fn env_tier_keeps_1e8_at_every_preset() {
    for name in preset_names() {
        let run = compare_run(&preset_start(name), env, 3);
        assert_eq!(check(name, &run), 3, "{name}: three strides compared");
        // The tiers really differ (else the test compares a tier with itself).
        assert!(run.iter().any(|c| c.error > 0.0), "{name}: the env tier gives the analysis tier's strides");
    }
}

#[test]
fn env_tier_keeps_1e8_at_256_random_gaits_across_the_action_box() {
    let (mut compared, mut ill) = (0, 0);
    for (i, g) in random_gaits(0, 256).iter().enumerate() {
        let run = compare_run(&gait_start(g), env, 3);
        ill += run.iter().filter(|c| c.ill_conditioned).count();
        compared += check(&format!("gait {i} {:?}", g.to_array()), &run);
    }
    // Most strides of the box have a touchdown (some gaits fall at once); few are ill-conditioned.
    assert!(compared >= 500, "{compared} strides compared");
    assert!(ill <= 8, "{ill} ill-conditioned strides");
}

#[test]
fn random_gaits_fill_the_action_box() {
    let gaits = random_gaits(0, 256);
    for (k, (lo, hi)) in ACTION_BOX.iter().enumerate() {
        let v: Vec<f64> = gaits.iter().map(|g| g.to_array()[k]).collect();
        assert!(v.iter().all(|x| x >= lo && x <= hi), "field {k} outside the box");
        let (mn, mx) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        assert!(mn < lo + 0.05 * (hi - lo) && mx > hi - 0.05 * (hi - lo), "field {k}: [{mn}, {mx}]");
    }
}

#[test]
fn defaults_are_the_callers() {
    // `Sim` and the analyses: the analysis tier, today's contract.
    let p = Plant::default();
    assert_eq!(p.numerics, None);
    assert_eq!(p.tier(), Numerics::Analysis);
    let s = p.stepping();
    assert_eq!((s.rtol, s.atol, s.max_step, s.halve_at_cap), (1e-10, 1e-12, 0.02, true));
    // An env: the env tier, unless its config names one.
    let batch = Batch::new(1, Config::default(), TaskSpec::default(), &[0], 1).unwrap();
    assert_eq!(batch.envs[0].base.plant.tier(), Numerics::Env);
    let mut cfg = Config::default();
    cfg.plant.numerics = Some(Numerics::Analysis);
    let batch = Batch::new(1, cfg, TaskSpec::default(), &[0], 1).unwrap();
    assert_eq!(batch.envs[0].base.plant.tier(), Numerics::Analysis);
    assert_eq!(batch.envs[0].sim.plant().tier(), Numerics::Analysis);
}

#[test]
fn explicit_settings_win_over_the_tier() {
    let c = Config::from_toml_str("[plant]\nnumerics = \"env\"\nrtol = 1e-7\n").unwrap();
    let s = c.plant.stepping();
    let e = Numerics::Env.stepping();
    assert_eq!((s.rtol, s.atol, s.max_step), (1e-7, e.atol, e.max_step));
    let c = Config::from_toml_str("[plant]\nnumerics = \"analysis\"\nmax_step = 0.01\n").unwrap();
    assert_eq!(c.plant.stepping().max_step, 0.01);
    assert!(c.plant.stepping().halve_at_cap);
    let e = Config::from_toml_str("[plant]\nnumerics = \"fast\"\n").unwrap_err().to_string();
    assert!(e.contains("fast") && e.contains("analysis") && e.contains("env"), "{e}");
    let e = Config::from_toml_str("[plant]\nmax_step = 5.0\n").unwrap_err().to_string();
    assert!(e.contains("plant.max_step") && e.contains("5"), "{e}");
}

/// Uniform actions over the action box, one row per env and step (`random_gaits`' stream, row by row).
fn box_actions(seed: u64, n: usize, steps: usize) -> Vec<Vec<Gait>> {
    random_gaits(seed, n * steps).chunks(n).map(<[Gait]>::to_vec).collect()
}

/// A seeded batch run with resets of the ended envs: per step and env (terminated, truncated, reason)
/// and the observations.
fn batch_run(tier: Numerics, n: usize, threads: usize, acts: &[Vec<Gait>]) -> (Vec<(bool, bool, f64)>, Vec<f64>) {
    let mut cfg = Config::default();
    cfg.plant.numerics = Some(tier);
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut batch = Batch::new(n, cfg, TaskSpec::default(), &seeds, threads).unwrap();
    let (mut ends, mut obs) = (Vec::new(), Vec::new());
    for a in acts {
        let res = batch.step(&a[..n], None);
        let done: Vec<bool> = res.iter().map(|r| r.terminated || r.truncated).collect();
        for r in &res {
            ends.push((r.terminated, r.truncated, r.diag.to_array()[diag_index("reason")]));
            obs.extend(r.obs.to_array());
        }
        if done.iter().any(|d| *d) {
            batch.reset(None, Some(&done)).unwrap();
        }
    }
    (ends, obs)
}

fn diag_index(name: &str) -> usize {
    _rhex::records::Diagnostics::NAMES.iter().position(|n| *n == name).expect("a diagnostic")
}

fn end_of(r: &StepResult) -> (bool, bool, f64) {
    (r.terminated, r.truncated, r.diag.to_array()[diag_index("reason")])
}

#[test]
fn the_tiers_end_the_same_strides_on_a_seeded_batch_run() {
    // 64 envs x 160 strides of uniform actions over the box (10^4 strides, many falls and resets) in the
    // analysis tier; every stride also taken in the env tier from the same env state. (A run of its own
    // would drift apart: these random gaits amplify any difference along a long episode.) A stride whose
    // ending flips when the analysis tier's own steps are placed differently (cap 0.015 s) sits on a
    // grazing event and is counted, not compared.
    let (n, steps) = (64, 160);
    let acts = box_actions(1, n, steps);
    let mut cfg = Config::default();
    cfg.plant.numerics = Some(Numerics::Analysis);
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut batch = Batch::new(n, cfg, TaskSpec::default(), &seeds, 2).unwrap();
    let (mut falls, mut ill, mut compared) = (0, 0, 0);
    for (k, a) in acts.iter().enumerate() {
        let tested: Vec<StepResult> = batch
            .envs
            .iter()
            .zip(a)
            .map(|(e, g)| switched_env(e, |p| p.numerics = Some(Numerics::Env)).step(*g))
            .collect();
        let twins: Vec<StepResult> = batch
            .envs
            .iter()
            .zip(a)
            .map(|(e, g)| switched_env(e, |p| p.max_step = Some(PERTURBED_CAP)).step(*g))
            .collect();
        let res = batch.step(a, None);
        for i in 0..n {
            if end_of(&twins[i]) != end_of(&res[i]) {
                ill += 1;
                continue;
            }
            assert_eq!(
                end_of(&res[i]),
                end_of(&tested[i]),
                "step {k}, env {i}: (terminated, truncated, reason) differ"
            );
            falls += usize::from(res[i].terminated);
            compared += 1;
        }
        let done: Vec<bool> = res.iter().map(|r| r.terminated || r.truncated).collect();
        if done.iter().any(|d| *d) {
            batch.reset(None, Some(&done)).unwrap();
        }
    }
    println!("{compared} strides compared, {falls} terminations, {ill} ill-conditioned");
    assert!(falls > 300, "{falls} terminations: the run must exercise them");
    assert!(compared >= 10_000 && ill <= 10, "{compared} strides compared, {ill} ill-conditioned");
}

#[test]
fn each_tier_is_bit_identical_across_batch_sizes_and_threads() {
    let acts = box_actions(2, 16, 12);
    for tier in [Numerics::Env, Numerics::Analysis] {
        let (_, base) = batch_run(tier, 16, 1, &acts);
        let (_, two) = batch_run(tier, 16, 2, &acts);
        assert!(base == two, "{tier:?}: 1 vs 2 threads");
        // The first 5 envs alone: the same rows as in the batch of 16.
        let (_, five) = batch_run(tier, 5, 2, &acts);
        let per_env = base.len() / (16 * 12);
        for step in 0..12 {
            let row =
                |v: &[f64], nn: usize, i: usize| v[(step * nn + i) * per_env..(step * nn + i + 1) * per_env].to_vec();
            for i in 0..5 {
                assert!(row(&base, 16, i) == row(&five, 5, i), "{tier:?}: env {i} at step {step}, batch of 5 vs 16");
            }
        }
    }
}
