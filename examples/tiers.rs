//! The numerics tiers side by side (docs/BENCHMARKS.md "Numerics tiers"): per preset (from its fixed
//! point) and over 256 seeded random gaits across the env's action box, the env tier's stride-map error
//! against the analysis tier, RHS evaluations and steps per stride, and time per stride in both tiers,
//! timed in interleaved rounds (best kept); then the box's centre and the uniform gaits against jogging.
//!
//! `cargo run --release --example tiers`            the table of the tiers as they are;
//! `cargo run --release --example tiers -- sweep`   candidate env settings (rtol, cap) with their worst
//!                                                  error and evaluations (how the env tier was chosen);
//! `cargo run --release --example tiers -- worst`   the random gaits past the contract, with the contact
//!                                                  changes of a stride far off and other settings' ends;
//! `cargo run --release --example tiers -- profile CASE TIER N`   N strides of a preset or `centre` in
//!                                                  `env` or `analysis`, for `valgrind --tool=callgrind`.

use std::hint::black_box;
use std::time::Instant;

use _rhex::params::{Gait, Numerics, Plant};
use _rhex::sim::Sim;
use _rhex::stride::next_stride;
use _rhex::tiers::{
    compare_run, gait_start, in_tier, preset_names, preset_start, random_gaits, with_plant, ACTION_BOX,
};

const RANDOM_GAITS: usize = 256;
const SEED: u64 = 0;
/// Strides compared per run, each from the analysis tier's state.
const STRIDES: usize = 3;
const ROUNDS: usize = 5;

/// Best-of-rounds time of one stride from each of `starts`, us per stride.
fn time_strides(starts: &[Sim], rounds: usize) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..rounds {
        let t = Instant::now();
        let mut n = 0;
        for _ in 0..(2000 / starts.len()).max(1) {
            for s in starts {
                black_box(next_stride(&mut s.clone()).is_ok());
                n += 1;
            }
        }
        best = best.min(t.elapsed().as_secs_f64() / n as f64 * 1e6);
    }
    best
}

/// The states a stride is timed from: the reference tier's touchdowns of `strides` strides of the run.
fn run_states(start: &Sim, strides: usize) -> Vec<Sim> {
    let mut cur = in_tier(start, Numerics::Analysis);
    let mut out = vec![cur.clone()];
    for _ in 1..strides {
        if next_stride(&mut cur).is_err() {
            break;
        }
        out.push(cur.clone());
    }
    out
}

struct Summary {
    max_error: f64,
    compared: usize,
    mismatched_ends: usize,
    evals: [f64; 2],
    steps: [f64; 2],
    falls: usize,
    ill_conditioned: usize,
}

fn summarise(runs: &[Vec<_rhex::tiers::StrideComparison>]) -> Summary {
    let mut s = Summary {
        max_error: 0.0,
        compared: 0,
        mismatched_ends: 0,
        evals: [0.0; 2],
        steps: [0.0; 2],
        falls: 0,
        ill_conditioned: 0,
    };
    let mut n = 0.0;
    for run in runs {
        for c in run {
            if c.ill_conditioned {
                s.ill_conditioned += 1;
            } else if !c.same_end() {
                s.mismatched_ends += 1;
            } else if c.ends[0].is_none() {
                s.max_error = s.max_error.max(c.error);
                s.compared += 1;
            } else {
                s.falls += 1;
            }
            for k in 0..2 {
                s.evals[k] += c.counters[k].rhs_evals as f64;
                s.steps[k] += (c.counters[k].steps + c.counters[k].rejected_steps) as f64;
            }
            n += 1.0;
        }
    }
    for k in 0..2 {
        s.evals[k] /= n;
        s.steps[k] /= n;
    }
    s
}

fn candidate(sim: &Sim, rtol: f64, cap: f64) -> Sim {
    let mut p: Plant = *sim.plant();
    p.numerics = Some(Numerics::Env);
    p.rtol = Some(rtol);
    p.atol = Some(rtol * 1e-2);
    p.max_step = Some(cap);
    with_plant(sim, p)
}

fn sweep() {
    let gaits = random_gaits(SEED, RANDOM_GAITS);
    let presets: Vec<Sim> = preset_names().iter().map(|n| preset_start(n)).collect();
    let randoms: Vec<Sim> = gaits.iter().map(gait_start).collect();
    println!(
        "{:>7}{:>7}{:>12}{:>12}{:>9}{:>9}{:>10}{:>7}",
        "rtol", "cap", "preset err", "random err", "jog RHS", "max RHS", "rand RHS", "ends/ill"
    );
    for cap in [0.0125, 0.02, 0.03] {
        for rtol in [3e-11, 1e-10, 3e-10, 1e-9] {
            let f = |s: &Sim| candidate(s, rtol, cap);
            let pr: Vec<_> = presets.iter().map(|s| compare_run(s, f, STRIDES)).collect();
            let rr: Vec<_> = randoms.iter().map(|s| compare_run(s, f, STRIDES)).collect();
            let (ps, rs) = (summarise(&pr), summarise(&rr));
            let jog = summarise(&pr[2..3]).evals[1];
            let max_preset = pr.iter().map(|r| summarise(std::slice::from_ref(r)).evals[1]).fold(0.0, f64::max);
            println!(
                "{:>7.0e}{:>7}{:>12.2e}{:>12.2e}{:>9.0}{:>9.0}{:>10.0}{:>7}",
                rtol,
                cap,
                ps.max_error,
                rs.max_error,
                jog,
                max_preset,
                rs.evals[1],
                format!("{}/{}", ps.mismatched_ends + rs.mismatched_ends, ps.ill_conditioned + rs.ill_conditioned)
            );
        }
    }
}

fn table() {
    let env = |s: &Sim| in_tier(s, Numerics::Env);
    let ana = |s: &Sim| in_tier(s, Numerics::Analysis);
    println!("env tier: {:?}; analysis tier: {:?}", Numerics::Env.stepping(), Numerics::Analysis.stepping());
    println!(
        "{:<18}{:>11}{:>10}{:>10}{:>9}{:>9}{:>10}{:>10}{:>7}",
        "case", "map error", "RHS ana", "RHS env", "steps a", "steps e", "us ana", "us env", "ratio"
    );
    let row = |name: &str, runs: &[Vec<_rhex::tiers::StrideComparison>], starts: &[Sim]| -> f64 {
        let s = summarise(runs);
        let (sa, se): (Vec<Sim>, Vec<Sim>) = (starts.iter().map(ana).collect(), starts.iter().map(env).collect());
        let (mut ta, mut te) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..ROUNDS {
            ta = ta.min(time_strides(&sa, 1));
            te = te.min(time_strides(&se, 1));
        }
        let err = if s.compared > 0 { format!("{:.2e}", s.max_error) } else { "-".into() };
        println!(
            "{:<18}{:>11}{:>10.0}{:>10.0}{:>9.1}{:>9.1}{:>10.1}{:>10.1}{:>7.2}",
            name,
            err,
            s.evals[0],
            s.evals[1],
            s.steps[0],
            s.steps[1],
            ta,
            te,
            ta / te
        );
        if s.mismatched_ends > 0 || s.falls > 0 || s.ill_conditioned > 0 {
            println!(
                "{:<18}{} strides compared, {} ended alike without a touchdown, {} ended differently, {} ill-conditioned",
                "", s.compared, s.falls, s.mismatched_ends, s.ill_conditioned
            );
        }
        te
    };
    let mut jog_us = 0.0;
    for name in preset_names() {
        let start = preset_start(name);
        let runs = vec![compare_run(&start, env, STRIDES)];
        let us = row(name, &runs, &run_states(&start, STRIDES));
        if name == "jogging" {
            jog_us = us;
        }
    }
    let centre: Vec<f64> = ACTION_BOX.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
    let centre = gait_start(&Gait::from_array(centre.try_into().expect("six fields")));
    let centre_us = row("box centre", &[compare_run(&centre, env, STRIDES)], &run_states(&centre, STRIDES));
    let gaits = random_gaits(SEED, RANDOM_GAITS);
    let starts: Vec<Sim> = gaits.iter().map(gait_start).collect();
    let runs: Vec<_> = starts.iter().map(|s| compare_run(s, env, STRIDES)).collect();
    let states: Vec<Sim> = starts.iter().flat_map(|s| run_states(s, STRIDES)).collect();
    let uniform_us = row(&format!("{RANDOM_GAITS} random gaits"), &runs, &states);
    println!(
        "env tier, against its jogging stride: box centre {:.2}x, uniform over the box {:.2}x",
        centre_us / jog_us,
        uniform_us / jog_us
    );
}

/// The random gaits whose env-tier error exceeds the contract, with their strides.
fn worst() {
    let env = |s: &Sim| in_tier(s, Numerics::Env);
    for (i, g) in random_gaits(SEED, RANDOM_GAITS).iter().enumerate() {
        let run = compare_run(&gait_start(g), env, STRIDES);
        for (k, c) in run.iter().enumerate() {
            if c.error > _rhex::tiers::ENV_CONTRACT && !c.ill_conditioned {
                println!(
                    "gait {i} {:?} stride {k}: error {:.2e}, ends {:?}, events {} / {}",
                    g.to_array(),
                    c.error,
                    c.ends,
                    c.counters[0].events,
                    c.counters[1].events
                );
                if c.error > 1e-3 {
                    let mut cur = in_tier(&gait_start(g), Numerics::Analysis);
                    for _ in 0..k {
                        next_stride(&mut cur).unwrap();
                    }
                    for tier in [Numerics::Analysis, Numerics::Env] {
                        let mut s = in_tier(&cur, tier);
                        s.start_recording();
                        let st = next_stride(&mut s).unwrap();
                        let r = s.record().unwrap();
                        for w in r.windows(2) {
                            if w[0].stance != w[1].stance {
                                println!(
                                    "    t {:.6} stance {:?} -> {:?} z {:.5}",
                                    w[1].t, w[0].stance, w[1].stance, w[1].z
                                );
                            }
                        }
                        let fz_min = r.iter().filter(|x| x.stance[0]).map(|x| x.z).fold(1.0, f64::min);
                        println!("    min z in stance {fz_min}");
                        println!("  {tier:?}: end {:?}", st.end);
                    }
                    for (rtol, cap) in
                        [(1e-12, 0.005), (1e-9, 0.005), (1e-9, 0.01), (1e-9, 0.015), (1e-9, 0.02), (1e-12, 0.02)]
                    {
                        let mut s = candidate(&cur, rtol, cap);
                        let st = next_stride(&mut s).unwrap();
                        println!("  rtol {rtol:e} cap {cap}: end t {} v {}", st.end.t, st.end.v);
                    }
                }
            }
        }
    }
}

/// `profile CASE TIER N`: N strides of one case (a preset or `centre`) from its start, for callgrind.
fn profile(args: &[String]) {
    let case = args.get(2).map_or("jogging", |s| s.as_str());
    let tier = if args.get(3).map(|s| s.as_str()) == Some("analysis") { Numerics::Analysis } else { Numerics::Env };
    let n: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(200);
    let start = if case == "centre" {
        let c: Vec<f64> = ACTION_BOX.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
        gait_start(&Gait::from_array(c.try_into().expect("six fields")))
    } else {
        preset_start(case)
    };
    let sim = in_tier(&run_states(&start, 2).pop().expect("a state"), tier);
    let mut evals = 0;
    for _ in 0..n {
        let mut s = sim.clone();
        let c0 = s.counters().rhs_evals;
        black_box(next_stride(&mut s).is_ok());
        evals += s.counters().rhs_evals - c0;
    }
    let st = next_stride(&mut sim.clone()).map(|s| s.counters);
    println!("{case} {tier:?}: {} RHS evaluations per stride; {st:?}", evals / n as u64);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(|s| s.as_str()) == Some("profile") {
        profile(&args);
    } else if std::env::args().any(|a| a == "worst") {
        worst();
    } else if std::env::args().any(|a| a == "sweep") {
        sweep();
    } else {
        table();
    }
}
