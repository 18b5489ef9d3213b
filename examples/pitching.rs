//! The pitching plant beside the point model. `cargo run --release --example pitching -- point-bits`
//! prints every preset's first 20 point-model touchdowns as raw bits (to check that a change to
//! `crate::ode` leaves the point model bit-identical: run before and after, `diff`).

use _rhex::params::{Config, Numerics, PRESETS};
use _rhex::sim::Sim;
use _rhex::stride::next_stride;

fn point_bits() {
    for p in PRESETS.iter() {
        for tier in [Numerics::Analysis, Numerics::Env] {
            let mut cfg = Config::for_preset(p.name).expect("preset");
            cfg.plant.numerics = Some(tier);
            let mut sim = Sim::new(&cfg).expect("sim");
            for n in 0..20 {
                match next_stride(&mut sim) {
                    Ok(s) => {
                        let e = s.end;
                        println!(
                            "{} {} {n} {:016x} {:016x} {:016x} {:016x} {:016x} {}",
                            p.name,
                            tier.name(),
                            e.t.to_bits(),
                            e.v.to_bits(),
                            e.delta.to_bits(),
                            e.tau.to_bits(),
                            e.y.to_bits(),
                            s.counters.rhs_evals
                        );
                    }
                    Err(e) => {
                        println!("{} {} {n} end {}", p.name, tier.name(), e.name());
                        break;
                    }
                }
            }
        }
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("point-bits") => point_bits(),
        _ => eprintln!("usage: pitching point-bits"),
    }
}
