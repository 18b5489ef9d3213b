//! Before/after per preset: the stride map at each preset's fixed point under the previous default
//! (one RK4 step per 1 ms tick) and the current one (`dop853`, rtol 1e-10, closed-form flight), against
//! a tight reference of the same code (RK5 at 40 kHz): map error, RHS evaluations, steps and time per
//! stride, timed side by side in interleaved rounds (best round kept), and the RHS-alone cost.
//!
//! `cargo run --release --example presets` (docs/BENCHMARKS.md).

use std::hint::black_box;
use std::time::Instant;

use _rhex::analysis::map::{distance, MapSetup};
use _rhex::analysis::periodic::find_orbit;
use _rhex::params::{Config, Integrator, PRESETS};
use _rhex::Sim;

const ROUNDS: usize = 5;
const REPEATS: usize = 40;

fn setup(name: &str, integ: Integrator, rate: f64) -> MapSetup {
    let mut c = Config::for_preset(name).unwrap();
    c.plant.integrator = integ;
    c.plant.control_rate = rate;
    MapSetup::new(&c)
}

fn main() {
    println!(
        "{:<16}{:<10}{:>11}{:>8}{:>7}{:>6}{:>11}{:>9}",
        "preset", "setting", "map error", "RHS", "steps", "rej", "us/stride", "ns/RHS"
    );
    // RHS alone (the floor's unit cost), at a jogging touchdown.
    let sim = Sim::new(&Config::for_preset("jogging").unwrap()).unwrap();
    let mut d = [0.0; 7];
    let n_rhs = 2_000_000;
    let t = Instant::now();
    for i in 0..n_rhs {
        let mut x = *sim.state();
        x[0] += i as f64 * 1e-12;
        sim.rhs(sim.t(), black_box(&x), &mut d);
        black_box(&d);
    }
    let rhs_ns = t.elapsed().as_secs_f64() / n_rhs as f64 * 1e9;
    for p in PRESETS.iter() {
        let reference = setup(p.name, Integrator::Rk5, 40000.0);
        let Ok(orbit) = find_orbit(&reference, 100) else {
            println!("{:<16}no reference orbit", p.name);
            continue;
        };
        let x = orbit.points[0].clone();
        let p_ref = reference.step(&x).unwrap().x;
        let settings = [
            ("rk4 1 kHz", setup(p.name, Integrator::Rk4, 1000.0)),
            ("dop853", setup(p.name, Integrator::Dop853, 1000.0)),
        ];
        let mut best = [f64::INFINITY; 2];
        for _ in 0..ROUNDS {
            for (i, (_, s)) in settings.iter().enumerate() {
                let t = Instant::now();
                for _ in 0..REPEATS {
                    black_box(s.step(black_box(&x)).unwrap());
                }
                best[i] = best[i].min(t.elapsed().as_secs_f64() / REPEATS as f64 * 1e6);
            }
        }
        for (i, (label, s)) in settings.iter().enumerate() {
            let st = s.step(&x).unwrap();
            let c = st.counters;
            println!(
                "{:<16}{:<10}{:>11.2e}{:>8}{:>7}{:>6}{:>11.1}{:>9.1}",
                p.name,
                label,
                distance(&st.x, &p_ref),
                c.rhs_evals,
                c.steps,
                c.rejected_steps,
                best[i],
                best[i] * 1e3 / c.rhs_evals as f64
            );
        }
    }
    println!("RHS alone: {rhs_ns:.1} ns per evaluation");
}
