//! The pitching plant beside the point model.
//!
//! - `cargo run --release --example pitching -- gaits [strides]`: each Table 3 gait under the point
//!   model and the pitching body (configs/pitching.toml's values): mean speed, stride period and pitch
//!   amplitude over the last strides, how the run ended, and the cost per stride (right-hand-side
//!   evaluations and wall time; timings on a shared machine are indicative only).
//! - `... -- point-bits` prints every preset's first 20 point-model touchdowns as raw bits (to check that
//!   a change to `crate::ode` leaves the point model bit-identical: run before and after, `diff`).

use std::time::Instant;

use _rhex::params::{Config, Numerics, PAPER_GAITS, PRESETS};
use _rhex::pitching::{self, Body, Pitching};
use _rhex::sim::Sim;
use _rhex::stride::next_stride;

fn gaits(n: usize) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml")).expect("config");
    let (_, body) = pitching::from_toml_str(&text).expect("configs/pitching.toml");
    println!(
        "body: I = {} kg m^2, d = {} m, L = {} m; {n} strides from each preset's start",
        body.inertia, body.hip_spacing, body.length
    );
    println!(
        "{:<16} {:>9} | {:>9} {:>8} {:>8} {:>10} {:>9} {:>8} | {:>9} {:>8} {:>10} {:>9} {:>8} {:>14}",
        "gait",
        "robot m/s",
        "point m/s",
        "period",
        "evals",
        "us/stride",
        "end",
        "",
        "pitch m/s",
        "period",
        "amp rad",
        "evals",
        "us/str",
        "end"
    );
    for name in PAPER_GAITS {
        let cfg = Config::for_preset(name).expect("preset");
        let robot = _rhex::params::preset(name).expect("preset").robot_speed;
        let mut sim = Sim::new(&cfg).expect("sim");
        let t = Instant::now();
        let (strides, end) = _rhex::stride::run_strides(&mut sim, n);
        let us_point = t.elapsed().as_secs_f64() * 1e6 / strides.len().max(1) as f64;
        let tail = &strides[strides.len().saturating_sub(10)..];
        let (tp, dp) = tail.iter().fold((0.0, 0.0), |(t, d), s| (t + s.duration(), d + s.distance()));
        let ep = strides.iter().map(|s| s.counters.rhs_evals).sum::<u64>() as f64 / strides.len().max(1) as f64;
        let mut p = Pitching::new(&cfg, &Body { ..body }).expect("pitching");
        let t = Instant::now();
        let (ps, pend) = pitching::run_strides(&mut p, n);
        let us_pitch = t.elapsed().as_secs_f64() * 1e6 / ps.len().max(1) as f64;
        let ptail = &ps[ps.len().saturating_sub(10)..];
        let (tq, dq) = ptail.iter().fold((0.0, 0.0), |(t, d), s| (t + s.duration(), d + s.distance()));
        let amp = ptail.iter().map(|s| s.pitch_amplitude()).fold(0.0, f64::max);
        let eq = ps.iter().map(|s| s.counters.rhs_evals).sum::<u64>() as f64 / ps.len().max(1) as f64;
        let v = |d: f64, t: f64| if t > 0.0 { d / t } else { f64::NAN };
        let per = |t: f64, k: usize| if k > 0 { t / k as f64 } else { f64::NAN };
        println!(
            "{:<16} {:>9.2} | {:>9.3} {:>8.3} {:>8.0} {:>10.1} {:>9} {:>8} | {:>9.3} {:>8.3} {:>10.4} {:>9.0} {:>8.1} {:>14}",
            name, robot, v(dp, tp), per(tp, tail.len()), ep, us_point, end.name(), "",
            v(dq, tq), per(tq, ptail.len()), amp, eq, us_pitch,
            format!("{} ({})", pend.name(), ps.len())
        );
    }
}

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
        Some("gaits") => gaits(std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(40)),
        _ => eprintln!("usage: pitching gaits [strides] | point-bits"),
    }
}
