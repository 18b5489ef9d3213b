//! Criterion benches of the core (issues 7, 12, 21): one stride of each preset gait at the default numerics
//! (`dop853`, analysis and env tiers) and at the previous default (one RK4 step per 1 ms tick), a batch of 1024 strides on one
//! and two threads, and the right-hand side of eq. (12) alone.
//!
//! `cargo bench --bench core` (about 1.5 minutes with the build); `cargo bench --bench core -- rhs`
//! runs one group. Every measurement is short (a few seconds): compare numbers taken in one run.
//! docs/BENCHMARKS.md explains what each number means.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};

use _rhex::batch::Batch;
use _rhex::integrator::{self, State};
use _rhex::params::{Config, Gait, Integrator, Numerics, PRESETS};
use _rhex::sim::{Sim, StopAt};
use _rhex::stride::{next_stride, run_strides};
use _rhex::task::{Range, TaskSpec};

/// Strides run before a stride is measured, so that it is one of the gait's settled strides.
const SETTLE_STRIDES: usize = 40;

/// A robot at a tripod-1 touchdown after `SETTLE_STRIDES` strides of the preset (or after as many as
/// it managed, for a gait that falls).
fn settled(name: &str, integrator: Integrator, numerics: Numerics) -> Sim {
    let mut cfg = Config::for_preset(name).expect("preset");
    cfg.plant.integrator = integrator;
    cfg.plant.numerics = Some(numerics);
    let mut sim = Sim::new(&cfg).expect("sim");
    let mut probe = sim.clone();
    let (strides, _) = run_strides(&mut probe, SETTLE_STRIDES);
    if !strides.is_empty() {
        let (_, _) = run_strides(&mut sim, strides.len());
    }
    sim
}

/// One stride of each preset gait from a settled touchdown (the same stride every iteration), with the
/// default `dop853` in the analysis tier and in the env tier (`dop853_env`, `params::Numerics`), and with
/// the previous default, RK4 at 1 kHz.
fn bench_strides(c: &mut Criterion) {
    let mut g = c.benchmark_group("stride");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    for p in PRESETS.iter() {
        for (label, m, tier) in [
            ("dop853", Integrator::Dop853, Numerics::Analysis),
            ("dop853_env", Integrator::Dop853, Numerics::Env),
            ("rk4", Integrator::Rk4, Numerics::Analysis),
        ] {
            let sim = settled(p.name, m, tier);
            match next_stride(&mut sim.clone()) {
                Ok(s) => {
                    let c = s.counters;
                    eprintln!(
                        "stride/{}/{label}: {} ticks, {} steps ({} rejected), {} RHS and {} guard evaluations, \
                         {} events per stride",
                        p.name, c.ticks, c.steps, c.rejected_steps, c.rhs_evals, c.guard_evals, c.events
                    );
                }
                Err(_) => {
                    eprintln!("stride/{}/{label}: the settled stride fails; skipped", p.name);
                    continue;
                }
            }
            g.throughput(Throughput::Elements(1));
            g.bench_function(format!("{}/{label}", p.name), |b| {
                b.iter_batched(|| sim.clone(), |mut s| black_box(next_stride(&mut s).is_ok()), BatchSize::SmallInput)
            });
        }
    }
    g.finish();
}

/// 1024 envs stepped one stride each with the jogging gait, on one and two threads (the raw batch of
/// `BatchSim.step`, without Python; in the env tier, an env's default).
fn bench_batch(c: &mut Criterion) {
    const N: usize = 1024;
    let mut g = c.benchmark_group("batch_1024");
    g.sample_size(10).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_millis(500));
    g.throughput(Throughput::Elements(N as u64));
    let jog: Gait = PRESETS.iter().find(|p| p.name == "jogging").expect("jogging").gait;
    let gaits = vec![jog; N];
    // No time limit and starts near the jogging fixed point (v, delta) = (1.073, -0.747), as in
    // `rhex-gym perf`: every env keeps walking, so every iteration simulates N strides.
    let task = TaskSpec {
        max_strides: 1_000_000_000,
        initial_speed: Range(1.0, 1.15),
        initial_heading: Range(-0.8, -0.7),
        ..Default::default()
    };
    let seeds: Vec<u64> = (0..N as u64).collect();
    for threads in [1usize, 2] {
        let mut batch = Batch::new(N, Config::default(), task.clone(), &seeds, threads).expect("batch");
        for _ in 0..3 {
            batch.step(&gaits, None);
        }
        g.bench_function(format!("threads_{threads}"), |b| b.iter(|| black_box(batch.step(&gaits, None).len())));
        let done = batch.envs.iter().filter(|e| e.done).count();
        if done > 0 {
            eprintln!("batch_1024/threads_{threads}: {done} envs ended during the bench (they did not move)");
        }
    }
    g.finish();
}

/// Snapshots of a settled jogging robot at every control tick of one stride.
fn stride_snapshots() -> Vec<Sim> {
    let mut sim = settled("jogging", Integrator::Rk4, Numerics::Analysis);
    let t_end = sim.t() + sim.clock().active[0].t_c;
    let mut out = Vec::new();
    while sim.t() < t_end && sim.status().is_none() {
        out.push(sim.clone());
        let t = sim.t() + sim.dt();
        sim.advance(t, StopAt::default());
    }
    out
}

fn bench_rhs(c: &mut Criterion) {
    let snaps = stride_snapshots();
    let n = snaps.len() as u64;
    let stance = |k: usize| snaps.iter().filter(|s| s.contact().iter().filter(|c| c.in_stance()).count() == k).count();
    eprintln!(
        "rhs: {} states of a jogging stride ({} flight, {} single, {} double stance)",
        n,
        stance(0),
        stance(1),
        stance(2)
    );
    let mut g = c.benchmark_group("rhs");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    // Every tick state, and the states the error-controlled stepper evaluates the right-hand side at:
    // flight is closed form, so its floor is the cost in stance (`rhex-gym perf` takes it from here).
    let all: Vec<&Sim> = snaps.iter().collect();
    let in_stance: Vec<&Sim> = snaps.iter().filter(|s| s.contact().iter().any(|c| c.in_stance())).collect();
    for (name, states) in [("eval", &all), ("eval_stance", &in_stance)] {
        g.throughput(Throughput::Elements(states.len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut d = [0.0; 7];
                let mut acc = 0.0;
                for s in states.iter() {
                    s.rhs(black_box(s.t()), black_box(s.state()), &mut d);
                    acc += d[2];
                }
                black_box(acc)
            })
        });
    }
    // One RK4 step of one tick per state: four RHS evaluations plus the stage arithmetic.
    for m in [Integrator::Rk2, Integrator::Rk4, Integrator::Rk5] {
        g.throughput(Throughput::Elements(n * integrator::stages(m) as u64));
        g.bench_function(format!("{m:?}_step").to_lowercase(), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for s in &snaps {
                    let mut f = |t: f64, x: &State, d: &mut State| s.rhs(t, x, d);
                    let x = integrator::step(m, &mut f, s.t(), black_box(s.state()), s.dt(), None);
                    acc += x[0];
                }
                black_box(acc)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_rhs, bench_strides, bench_batch);
criterion_main!(benches);
