//! The env's observation bounds: the range of every observation entry, for given action bounds and
//! rest leg length, that holds for any task and reset option the core accepts (so a Gymnasium space
//! built from it never changes after construction). The Python fronts build their observation space
//! from this and clip to it.

use std::f64::consts::PI;

use crate::env::{ENV_STRIDE_TIMEOUT_PERIODS, JITTER_CLAMP};
use crate::error::{check_range, Result, SimError};
use crate::params::{GAIT_BOUNDS, GAIT_FIELDS, PRESETS};
use crate::records::{Observation, PitchObservation};
use crate::sim::MAX_STANCE_LEG;
use crate::task::{limit, DOMAIN_LIMITS, TASK_LIMITS};
use crate::terrain::MAX_HEIGHT;

/// Bounds of the kinematic entries, which no construction bounds. They sit far outside RHex's physics
/// (its fastest gait runs 1.5 m/s; the core starts no state faster than 10 + 5 m/s; the default motor
/// cannot swing a stance leg faster than V_s/K_s = 40 rad/s, 6.8 m/s at the foot), and the envs clip
/// to them, so only a diverging state can reach one. Any COM velocity component or mean speed, m/s:
pub const SPEED_LIMIT: f64 = 20.0;
/// COM height, m: above the ballistic apex at `SPEED_LIMIT` (20.4 m).
pub const HEIGHT_LIMIT: f64 = 25.0;
/// Foot minus COM, in rest leg lengths: the longest stance leg a restored state may have.
pub const FOOT_LIMIT: f64 = MAX_STANCE_LEG;
/// Pitch at a touchdown, rad: a half turn either way. A level body touching down has its COM within a
/// leg length of the ground, so a body end meets the ground (a fall) once `|sin theta|` passes
/// `2 zeta_0 / length` (0.64 for RHex, 40 degrees); only a body turned over in flight gets near this.
pub const PITCH_LIMIT: f64 = PI;
/// Pitch rate, rad/s: far beyond the body's physics (a 40-degree pitch swing within a 0.1 s stance is
/// 7 rad/s); the envs clip to it, so only a diverging state reaches it.
pub const PITCH_RATE_LIMIT: f64 = 100.0;
/// Relative slack where a bound is a product computed differently in the stepping code.
const ROUNDING: f64 = 1e-6;

/// `(low, high)` of every observation entry for physical action bounds `low`, `high` (the six gait
/// fields, each inside `GAIT_BOUNDS`) and rest leg length `leg_length`, m.
///
/// Flags, angles, phases, the touchdown height, the stride duration, the gait in force and the target
/// speed are bounded by construction; speeds, heights and foot offsets get the limits above.
pub fn observation_bounds(low: [f64; 6], high: [f64; 6], leg_length: f64) -> Result<(Observation, Observation)> {
    check_range("leg_length", leg_length, 0.0, f64::INFINITY, true, true)?;
    for (i, name) in GAIT_FIELDS.iter().enumerate() {
        let (lo, hi, _, _) = GAIT_BOUNDS[i];
        let (l, h) = (low[i], high[i]);
        if !(l.is_finite() && h.is_finite() && lo <= l && l < h && h <= hi) {
            return Err(SimError::Config(format!(
                "action_bounds.{name} = ({l}, {h}) must have lo < hi inside [{lo}, {hi}]"
            )));
        }
    }
    // The gait in force (and the one before it) is an action or, after reset, a preset (the warm-up gait).
    let (mut g_lo, mut g_hi) = (low, high);
    for p in PRESETS.iter() {
        for (i, v) in p.gait.to_array().into_iter().enumerate() {
            g_lo[i] = g_lo[i].min(v);
            g_hi[i] = g_hi[i].max(v);
        }
    }
    // Clock jitter scales t_c by (1 + j xi), |xi| <= JITTER_CLAMP, and is clamped to its t_c range.
    let j = JITTER_CLAMP * limit(&DOMAIN_LIMITS, "clock_jitter").1;
    let (tc_lo, tc_hi, _, _) = GAIT_BOUNDS[0];
    g_lo[0] = tc_lo.max(g_lo[0] * (1.0 - j) * (1.0 - ROUNDING));
    g_hi[0] = tc_hi.min(g_hi[0] * (1.0 + j) * (1.0 + ROUNDING));
    let t_max = g_hi[0];
    let (v, foot) = (SPEED_LIMIT, FOOT_LIMIT * leg_length);
    let heading = PI + limit(&TASK_LIMITS, "perturbation.heading").1;
    let phase = t_max + limit(&TASK_LIMITS, "perturbation.phase").1;
    let target = limit(&TASK_LIMITS, "target_speed").1;
    let lo = Observation {
        td_speed: 0.0,
        td_heading: -heading,
        td_phase: -phase,
        td_height: 0.0,
        td_other_foot: -foot,
        td_double_stance: 0.0,
        vy: -v,
        vz: -v,
        // A fall is detected within a control tick of crossing fall_height, so z stays above -zeta_0.
        z: -leg_length,
        stance_1: 0.0,
        stance_2: 0.0,
        foot_1: -foot,
        foot_2: -foot,
        stride_mean_speed: -v,
        stride_duration: 0.0,
        t_c: g_lo[0],
        duty: g_lo[1],
        phi_s: g_lo[2],
        phi_o: g_lo[3],
        k_p: g_lo[4],
        k_d: g_lo[5],
        target_speed: 0.0,
        // Differences of two ground heights, each within the terrain's limit.
        td_ground_change: -2.0 * MAX_HEIGHT,
        ground_ahead: -2.0 * MAX_HEIGHT,
        prev_t_c: g_lo[0],
        prev_duty: g_lo[1],
        prev_phi_s: g_lo[2],
        prev_phi_o: g_lo[3],
        prev_k_p: g_lo[4],
        prev_k_d: g_lo[5],
    };
    let hi = Observation {
        td_speed: v,
        td_heading: heading,
        td_phase: phase,
        td_height: leg_length,
        td_other_foot: foot,
        td_double_stance: 1.0,
        vy: v,
        vz: v,
        z: HEIGHT_LIMIT,
        stance_1: 1.0,
        stance_2: 1.0,
        foot_1: foot,
        foot_2: foot,
        stride_mean_speed: v,
        stride_duration: ENV_STRIDE_TIMEOUT_PERIODS * t_max,
        t_c: g_hi[0],
        duty: g_hi[1],
        phi_s: g_hi[2],
        phi_o: g_hi[3],
        k_p: g_hi[4],
        k_d: g_hi[5],
        target_speed: target,
        td_ground_change: 2.0 * MAX_HEIGHT,
        ground_ahead: 2.0 * MAX_HEIGHT,
        prev_t_c: g_hi[0],
        prev_duty: g_hi[1],
        prev_phi_s: g_hi[2],
        prev_phi_o: g_hi[3],
        prev_k_p: g_hi[4],
        prev_k_d: g_hi[5],
    };
    Ok((lo, hi))
}

/// `(low, high)` of the entries the pitching body appends to the observation (`PitchObservation`):
/// the limits above, for any task, action bounds and body the core accepts.
pub fn pitch_bounds() -> (PitchObservation, PitchObservation) {
    let hi = PitchObservation { pitch: PITCH_LIMIT, pitch_rate: PITCH_RATE_LIMIT };
    (hi.map(|v| -v), hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bound_is_ordered_and_a_bad_input_is_an_error() {
        let (low, high) = ([0.2, 0.2, 0.3, -0.4, 5.0, 0.1], [1.0, 0.8, 1.2, 0.4, 60.0, 2.5]);
        let (lo, hi) = observation_bounds(low, high, 0.17).unwrap();
        for (name, (a, b)) in Observation::NAMES.iter().zip(lo.to_array().into_iter().zip(hi.to_array())) {
            assert!(a.is_finite() && b.is_finite() && a < b, "{name}: [{a}, {b}]");
        }
        // Clock jitter widens the period's bound beyond the action's.
        assert!(hi.t_c > 1.0 && lo.t_c < 0.2);
        assert!(observation_bounds(low, high, 0.0).is_err());
        let mut wide = high;
        wide[0] = 1e3;
        let e = observation_bounds(low, wide, 0.17).unwrap_err().to_string();
        assert!(e.contains("action_bounds.t_c"), "{e}");
    }
}
