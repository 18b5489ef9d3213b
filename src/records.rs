//! The env's per-stride outputs as named records: `Observation`, `Rewards` and `Diagnostics`. Each
//! record is declared once, and that one declaration gives its fields, its name list (the order of
//! the observation vector and of the `info` keys) and its array form, so that adding an entry is one
//! edit and no index can silently point at the wrong entry. Serialised as a plain array.

use serde::{Deserialize, Serialize};

macro_rules! record {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[doc = $fdoc:literal])* $field:ident,)* }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
        #[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
        pub struct $name {
            $($(#[doc = $fdoc])* pub $field: f64,)*
        }

        impl $name {
            /// Entry names, in array order.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($field)),*];
            /// Each entry's doc comment (lines joined by newlines; empty where one comment above a
            /// group of entries covers it), in array order: the core's schema (`crate::schema`).
            pub const DOCS: &'static [&'static str] = &[$(concat!("" $(, $fdoc, "\n")*)),*];
            pub const LEN: usize = $name::NAMES.len();

            pub fn to_array(&self) -> [f64; $name::LEN] {
                [$(self.$field),*]
            }

            pub fn from_array(a: [f64; $name::LEN]) -> Self {
                let [$($field),*] = a;
                $name { $($field),* }
            }

            /// Every entry mapped by `f`.
            pub fn map(&self, f: impl Fn(f64) -> f64) -> Self {
                $name::from_array(self.to_array().map(f))
            }
        }

        impl From<$name> for Vec<f64> {
            fn from(r: $name) -> Vec<f64> {
                r.to_array().to_vec()
            }
        }

        impl TryFrom<Vec<f64>> for $name {
            type Error = String;
            fn try_from(v: Vec<f64>) -> Result<Self, String> {
                let n = v.len();
                let a: [f64; $name::LEN] = v.try_into().map_err(|_| {
                    format!("{} has {n} entries; expected {}", stringify!($name), $name::LEN)
                })?;
                Ok($name::from_array(a))
            }
        }
    };
}

record! {
    /// The observation (documented, with units and bounds, in the env's docstring and docs/PYTHON.md).
    pub struct Observation {
        /// COM speed at tripod 1's last touchdown (the stride map's section), m/s.
        td_speed,
        /// Heading of the COM velocity there, atan2(vz, vy), rad.
        td_heading,
        /// Touchdown time minus the start of tripod 1's slow sweep, s.
        td_phase,
        /// COM height at that touchdown above the foothold's ground, m.
        td_height,
        /// Tripod 2's foot minus the COM at that touchdown (0 if in flight), m.
        td_other_foot,
        /// Tripod 2 in stance at that touchdown (0/1).
        td_double_stance,
        /// COM velocity at the stride boundary, m/s.
        vy,
        vz,
        /// COM height at the stride boundary above tripod 1's last foothold, m (on flat ground: above
        /// the ground).
        z,
        /// Tripods in stance at the stride boundary (0/1).
        stance_1,
        stance_2,
        /// Each tripod's foot minus the COM, forward (0 in flight), m.
        foot_1,
        foot_2,
        /// Mean forward speed over the stride, m/s.
        stride_mean_speed,
        /// Stride duration, s.
        stride_duration,
        /// The gait in force (after clock jitter), in action order.
        t_c,
        duty,
        phi_s,
        phi_o,
        k_p,
        k_d,
        /// Target speed of the episode, m/s.
        target_speed,
        /// Ground height at tripod 1's last foothold minus at its previous one, m: what the legs feel
        /// (the leg's touchdown angle and length give the foot's height below the hip).
        td_ground_change,
        /// Ground height at the predicted next foothold of tripod 1 (the last foothold plus this
        /// stride's mean speed times t_c) minus at the last one, m; 0 unless `task.terrain_sensor` (a
        /// terrain sensor, which RHex does not have).
        ground_ahead,
        /// The gait in force one stride earlier (the action before the last; the warm-up gait for the
        /// first two strides of an episode), in action order. Tripod 2 takes a gait at its own
        /// recirculation, half a period after tripod 1, so the sweep it is in at tripod 1's touchdown
        /// runs on this gait (on the walking branch it spans that touchdown): the stride controller's
        /// design state (docs/STRIDE_CONTROL.md).
        prev_t_c,
        prev_duty,
        prev_phi_s,
        prev_phi_o,
        prev_k_p,
        prev_k_d,
    }
}

record! {
    /// The observation's entries appended under the pitching body (`[plant] body = "pitching"`), after
    /// `Observation`'s: the body's attitude at tripod 1's last touchdown (its middle leg's, the pitching
    /// stride map's section).
    pub struct PitchObservation {
        /// Pitch theta, rad (counter-clockwise, nose up).
        pitch,
        /// Pitch rate, rad/s.
        pitch_rate,
    }
}

record! {
    /// The reward terms of a stride; the reward is their sum, in this order.
    pub struct Rewards {
        /// `-speed_weight |mean speed - target|`.
        reward_speed,
        /// `-stability_weight min(10, |x_k - x_{k-1}|)` of the unperturbed touchdown state.
        reward_stability,
        /// `-energy_weight max(0, CoT)`.
        reward_energy,
        /// `survive_bonus` for a stride that does not terminate.
        reward_survive,
    }
}

record! {
    /// Per-stride diagnostics, returned in `info` beside the reward terms.
    pub struct Diagnostics {
        /// COM position and the stride's mean forward speed, m and m/s.
        x_position,
        x_velocity,
        stride_duration,
        /// The touchdown state after any perturbation (the observation's td_* entries).
        td_speed,
        td_heading,
        td_phase,
        td_height,
        /// Counts within the stride.
        touchdowns,
        events,
        rhs_evals,
        /// Electrical energy of the stride, J, and its cost of transport.
        electrical_energy,
        cost_of_transport,
        /// Whether a touchdown perturbation was applied (0/1), and its speed, heading and clock kick.
        perturbed,
        perturb_speed,
        perturb_heading,
        perturb_phase,
        /// The domain parameters in force this episode.
        c,
        k,
        mass,
        supply_voltage,
        /// Index of the liftoff rule in `LiftoffRule::ALL`.
        lo_rule,
        clock_jitter,
        /// Why the episode ended, `sim::Termination` as its code (0: it did not; a time limit is `truncated`
        /// alone, as under Gymnasium's TimeLimit).
        reason,
        /// Strides of the episode so far.
        strides,
        /// Liftoffs after which the clock put the foot below the ground.
        liftoff_below_ground,
        /// Simulated time, s.
        time,
        /// Accepted integrator steps that ended with a stance leg longer than its rest length.
        stretched_steps,
        /// Ground height at tripod 1's last foothold, m.
        td_ground,
        /// Ground height under the predicted next foothold of tripod 1 (see `ground_ahead`), m.
        next_ground,
        /// The rough ground of the episode (`random_steps`): tread-height standard deviation and mean
        /// tread length, m (0 when the ground is not random).
        terrain_height_std,
        terrain_patch_length,
    }
}
