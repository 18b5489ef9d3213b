use _rhex::params::{Config, LiftoffRule, PRESETS};
use _rhex::stride::{run_strides, summarise};
use _rhex::Sim;
fn main() {
    for rule in LiftoffRule::ALL {
        for p in PRESETS.iter() {
            let mut cfg = Config::for_preset(p.name).unwrap();
            cfg.plant.lo_rule = rule;
            let mut sim = Sim::new(&cfg).unwrap();
            let (s, end) = run_strides(&mut sim, 100);
            let g = summarise(&s, end, 1e-6);
            let last = s.last().map(|s| s.end);
            println!("{:>10} {:>15} per={:?} res={:.1e} v={:.3} (robot {:.2}) T={:.3} fr=({:.2},{:.2},{:.2}) n={} end={} ev={:.1} rhs={:.0} td={:?}",
              rule.name(), p.name, g.period_strides, g.residual, g.mean_speed, p.robot_speed, g.stride_period, g.fractions.flight, g.fractions.single, g.fractions.double, g.strides, g.end, g.events_per_stride, g.rhs_evals_per_stride, last.map(|t| (t.v, t.delta, t.tau, t.p_rel)));
        }
    }
}
