//! The pitching plant beside the point model.
//!
//! - `cargo run --release --example pitching -- gaits [strides]`: each Table 3 gait under the point
//!   model and the pitching body (configs/pitching.toml's values): mean speed, stride period and pitch
//!   amplitude over the last strides, how the run ended, and the cost per stride (right-hand-side
//!   evaluations and wall time; timings on a shared machine are indicative only).
//! - `... -- analyze [--lo RULE] [--lock] [--inertia X] [--hip-spacing D]`: each Table 3 preset's
//!   period-1 gait under the point model (`_rhex::analysis`) and the pitching body
//!   (`pitching::periodic`): speed, period, pitch amplitude, Newton residual, eigenvalues; where the
//!   pitching map has no fixed point, how its run from the preset's start ends and how its pitch grows.
//!   `--lo` runs both plants under another named liftoff reading; `--inertia`, `--hip-spacing` override
//!   configs/pitching.toml's readings (a sensitivity study, not a tuning).
//! - `... -- point-bits` prints every preset's first 20 point-model touchdowns as raw bits (to check that
//!   a change to `crate::ode` leaves the point model bit-identical: run before and after, `diff`).

use std::time::Instant;

use _rhex::analysis::{eigen, find_orbit, MapSetup, EIGEN_FD_STEP, SETTLE_STRIDES};
use _rhex::params::{Config, LiftoffRule, Numerics, PAPER_GAITS, PRESETS};
use _rhex::pitching::periodic::{self, PitchMap};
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

fn fmt_eigs(ev: &[[f64; 2]]) -> String {
    ev.iter()
        .map(|c| if c[1].abs() < 1e-12 { format!("{:.4}", c[0]) } else { format!("{:.4}{:+.4}i", c[0], c[1]) })
        .collect::<Vec<_>>()
        .join(", ")
}

fn analyze(args: &[String]) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/pitching.toml")).expect("config");
    let (_, mut body) = pitching::from_toml_str(&text).expect("configs/pitching.toml");
    let mut lo: Option<LiftoffRule> = None;
    let mut cont = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = || it.next().unwrap_or_else(|| panic!("{a} needs a value")).clone();
        match a.as_str() {
            "--lo" => lo = Some(LiftoffRule::parse(&val()).expect("lo rule")),
            "--lock" => body.lock_pitch = true,
            "--continue" => cont = true,
            "--inertia" => body.inertia = val().parse().expect("inertia"),
            "--hip-spacing" => body.hip_spacing = val().parse().expect("hip spacing"),
            s => panic!("unknown option {s}"),
        }
    }
    println!(
        "body: I = {} kg m^2, d = {} m, L = {} m, lock_pitch = {}; lo_rule = {}",
        body.inertia,
        body.hip_spacing,
        body.length,
        body.lock_pitch,
        lo.map(|l| l.name()).unwrap_or("preset default")
    );
    for pr in PRESETS.iter() {
        let mut cfg = Config::for_preset(pr.name).expect("preset");
        if let Some(l) = lo {
            cfg.plant.lo_rule = l;
        }
        let setup = MapSetup::new(&cfg);
        let point = find_orbit(&setup, SETTLE_STRIDES);
        let (pcol, pfp) = match &point {
            Ok(o) => {
                let used = match o.tightened {
                    Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
                    None => setup.clone(),
                };
                let ev = eigen::eigen(&used, &o.points[0], o.period, EIGEN_FD_STEP)
                    .map(|e| fmt_eigs(&e.eigenvalues))
                    .unwrap_or_else(|e| format!("failed: {}", e.name()));
                let fp = (o.period == 1).then(|| o.points[0].clone());
                (
                    format!(
                        "P{} {:.4} m/s, {:.4} s, res {:.1e}, eig [{ev}]",
                        o.period, o.mean_speed, o.stride_period, o.residual
                    ),
                    fp,
                )
            }
            Err(e) => (format!("no orbit: {e}"), None),
        };
        let map = PitchMap::new(&cfg, &body);
        let t = Instant::now();
        let found = periodic::find_fixed_point(&map, pfp.as_deref(), 100);
        let qcol = match &found {
            Ok(o) => {
                let ev = periodic::eigen(&o.map, &o.x, &o.pattern, periodic::EIGEN_FD_STEP);
                let (evs, prec, max) = match &ev {
                    Ok(e) => (fmt_eigs(&e.eigenvalues), e.precision, e.eigenvalues_abs[0]),
                    Err(e) => (format!("failed: {}", e.describe()), f64::NAN, f64::NAN),
                };
                let th = o.labels.iter().position(|l| l == "theta").unwrap();
                format!(
                    "P1 {:.4} m/s, {:.4} s, pitch {:.4}..{:.4} (amp {:.4}) rad, theta_TD {:.4}, omega_TD {:.3}, res {:.1e} ({} it),                      stance at section: {}, max|eig| {:.4} (+-{:.0e}), eig [{evs}]; {}",
                    o.speed,
                    o.period,
                    o.pitch_range.0,
                    o.pitch_range.1,
                    o.pitch_amplitude(),
                    o.x[th],
                    o.x[th + 1],
                    o.residual,
                    o.newton_iters,
                    periodic::pattern_name(&o.pattern),
                    max,
                    prec,
                    o.note
                )
            }
            Err(e) => {
                let s = periodic::settle(&map, 40);
                let th: Vec<String> = s.theta.iter().map(|t| format!("{t:.3}")).collect();
                let amp = s.amplitude.iter().fold(0.0f64, |a, &b| a.max(b));
                format!(
                    "no fixed point ({e}); from the preset's start: {} after {} strides, theta at TD [{}], max amp {amp:.3} rad",
                    s.end,
                    s.strides,
                    th.join(", ")
                )
            }
        };
        println!(
            "\n{} (robot {:.2} m/s)\n  point:    {pcol}\n  pitching: {qcol}\n  ({:.1} s)",
            pr.name,
            pr.robot_speed,
            t.elapsed().as_secs_f64()
        );
        if let Some(fp) = &pfp {
            if cont {
                let factors = [1000.0, 300.0, 100.0, 30.0, 10.0, 5.0, 3.0, 2.0, 1.5, 1.25, 1.1, 1.0];
                let steps = periodic::continue_in_inertia(&map, fp, &factors);
                let parts: Vec<String> = steps
                    .iter()
                    .map(|c| match &c.orbit {
                        Some(o) => format!(
                            "I x {}: {:.4} m/s theta_TD {:.4} amp {:.4} max|eig| {:.4} [{}]",
                            c.factor,
                            o.speed,
                            o.x[o.labels.iter().position(|l| l == "theta").unwrap()],
                            o.pitch_amplitude(),
                            c.max_abs_eig,
                            periodic::pattern_name(&o.pattern)
                        ),
                        None => format!("I x {}: FAILED ({})", c.factor, c.failure.clone().unwrap_or_default()),
                    })
                    .collect();
                println!("  continuation in I from lock_pitch:\n    {}", parts.join("\n    "));
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(|s| s.as_str()) {
        Some("analyze") => analyze(&args[2..]),
        Some("point-bits") => point_bits(),
        Some("gaits") => gaits(std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(40)),
        _ => eprintln!("usage: pitching gaits [strides] | analyze [--lo RULE] [--lock] [--inertia X] [--hip-spacing D] | point-bits"),
    }
}
