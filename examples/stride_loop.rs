//! A settled preset stride repeated in a loop, for profilers (`perf record`) and quick A/B timings of
//! the core: `cargo run --release --example stride_loop -- jogging 20000` prints us per stride and RHS
//! evaluations. Timings belong in `rhex-gym perf` and `examples/presets.rs`; this is a probe.

use _rhex::params::Config;
use _rhex::sim::Sim;
use _rhex::stride::next_stride;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "jogging".into());
    let n: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let mut sim = Sim::new(&Config::for_preset(&name).expect("a preset name")).expect("sim");
    for _ in 0..10 {
        next_stride(&mut sim).expect("a settled stride");
    }
    let t = std::time::Instant::now();
    let mut evals = 0;
    for _ in 0..n {
        let mut s = sim.clone();
        evals += next_stride(&mut s).expect("a stride").counters.rhs_evals;
    }
    let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    println!("{name}: {us:.2} us/stride, {} evals", evals / n as u64);
}
