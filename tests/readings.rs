//! The open conventions of Sec. 2.1 (how the clock reads `phi_o`): each option changes what it says and
//! nothing else.

use _rhex::params::{Config, PhiOPositive, SweepAnchor, PAPER_GAITS};
use _rhex::stride::run_strides;
use _rhex::Sim;

fn strides(cfg: &Config, n: usize) -> Vec<[f64; 6]> {
    let mut sim = Sim::new(cfg).unwrap();
    let (s, _) = run_strides(&mut sim, n);
    s.iter().map(|s| [s.end.t, s.end.y, s.end.z, s.end.v, s.end.delta, s.end.tau]).collect()
}

#[test]
fn mirrored_phi_o_equals_the_default_reading_of_the_opposite_offset() {
    // `phi_o_positive = "ahead"` with phi_o is, by definition, `"behind"` with -phi_o: the whole
    // trajectory must be bit-identical, for every gait (Table 3 has both signs).
    for name in PAPER_GAITS {
        let mut ahead = Config::for_preset(name).unwrap();
        ahead.plant.phi_o_positive = PhiOPositive::Ahead;
        let mut behind = Config::for_preset(name).unwrap();
        behind.plant.phi_o_positive = PhiOPositive::Behind;
        let same_offset = behind.clone();
        let g = behind.gait();
        behind.gait.phi_o = Some(-g.phi_o);
        assert_eq!(strides(&ahead, 8), strides(&behind, 8), "{name}");
        // And it is a different gait from the other reading of the same offset (phi_o != 0 in every
        // Table 3 row).
        assert_ne!(strides(&ahead, 8), strides(&same_offset, 8), "{name}");
    }
}

#[test]
fn start_anchor_equals_a_centred_sweep_shifted_by_half_the_sweep() {
    // `sweep_anchor = "start"` with phi_o is the centred sweep with phi_o + phi_s/2 (the same clock up
    // to rounding of the angle), so the strides agree to rounding.
    for name in PAPER_GAITS {
        let mut start = Config::for_preset(name).unwrap();
        start.plant.phi_o_positive = PhiOPositive::Behind;
        start.plant.sweep_anchor = SweepAnchor::Start;
        let mut centre = Config::for_preset(name).unwrap();
        centre.plant.phi_o_positive = PhiOPositive::Behind;
        let g = centre.gait();
        centre.gait.phi_o = Some(g.phi_o + 0.5 * g.phi_s);
        let (a, b) = (strides(&start, 6), strides(&centre, 6));
        assert_eq!(a.len(), b.len(), "{name}");
        for (x, y) in a.iter().zip(&b) {
            for k in 0..6 {
                assert!((x[k] - y[k]).abs() < 1e-9, "{name}: {x:?} vs {y:?}");
            }
        }
    }
}

#[test]
fn the_clock_touchdown_angle_follows_the_reading() {
    // A run starts at tripod 1's touchdown at the start of the slow sweep: its leg angle there is the
    // sweep's start: phi_o - phi_s/2 ("behind"), -phi_o - phi_s/2 ("ahead", the default), +-phi_o
    // (start anchor).
    let base = Config::for_preset("jogging").unwrap();
    let g = base.gait();
    let zeta0 = base.robot.leg_length;
    for (sign, anchor, expected) in [
        (PhiOPositive::Behind, SweepAnchor::Centre, g.phi_o - 0.5 * g.phi_s),
        (PhiOPositive::Ahead, SweepAnchor::Centre, -g.phi_o - 0.5 * g.phi_s),
        (PhiOPositive::Behind, SweepAnchor::Start, g.phi_o),
        (PhiOPositive::Ahead, SweepAnchor::Start, -g.phi_o),
    ] {
        let mut c = base.clone();
        c.plant.phi_o_positive = sign;
        c.plant.sweep_anchor = anchor;
        let sim = Sim::new(&c).unwrap();
        let s = sim.sample();
        // z = zeta0 cos(phi) at touchdown; the foot is at y - zeta0 sin(phi) = 0 - ... so phi's sign is
        // that of the hip ahead of the foot.
        assert!((s.z - zeta0 * expected.cos()).abs() < 1e-12, "{sign:?} {anchor:?}");
        let foot_behind = -sim_foot(&sim);
        assert!((foot_behind - zeta0 * expected.sin()).abs() < 1e-12, "{sign:?} {anchor:?}");
    }
}

fn sim_foot(sim: &Sim) -> f64 {
    match sim.contact()[0] {
        _rhex::sim::Contact::Stance { foot_y, .. } => foot_y - sim.state()[0],
        _ => panic!("tripod 1 starts in stance"),
    }
}

#[test]
fn reading_keys_parse_and_reject_unknown_values() {
    assert_eq!(Config::default().plant.phi_o_positive, PhiOPositive::Ahead, "the default reading");
    let c = Config::from_toml_str("[plant]\nphi_o_positive = \"behind\"\nsweep_anchor = \"start\"\n").unwrap();
    assert_eq!(c.plant.phi_o_positive, PhiOPositive::Behind);
    assert_eq!(c.plant.sweep_anchor, SweepAnchor::Start);
    let e = Config::from_toml_str("[plant]\nphi_o_positive = \"up\"\n").unwrap_err().to_string();
    assert!(e.contains("phi_o_positive"), "{e}");
}
