use _rhex::analysis::analyze;
use _rhex::params::{Config, LiftoffRule, PRESETS};
fn main() {
    for rule in [LiftoffRule::VerticalForce, LiftoffRule::LegForce] {
        for p in PRESETS.iter() {
            let mut cfg = Config::for_preset(p.name).unwrap();
            cfg.plant.lo_rule = rule;
            let t = std::time::Instant::now();
            let a = analyze(&cfg, p.name);
            println!("{} {} per={:?} v={:?} fp={:?} res={:?} |ev|={:?} prec={:?} stable={} rec={:?} note={} [{:?}]", rule.name(), p.name, a.period_strides, a.mean_speed, a.fixed_point.as_ref().map(|f| f.values.clone()), a.residual, a.eigenvalues_abs, a.eigen_precision, a.stable, a.recovery.iter().map(|r| r.strides).collect::<Vec<_>>(), a.note, t.elapsed());
        }
    }
}
