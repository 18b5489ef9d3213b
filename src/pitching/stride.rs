//! Strides of the pitching plant: from one middle-leg touchdown of tripod 1 to the next, as
//! `crate::stride` runs them for the point model.

use super::plant::{Counters, Pitching, Section, Stop};
use crate::stride::{RunEnd, MAX_STRIDE_PERIODS};

/// One stride of the pitching stride map.
#[derive(Debug, Clone, Copy)]
pub struct PitchStride {
    pub start: Section,
    pub end: Section,
    /// Counter differences over the stride.
    pub counters: Counters,
    /// Change of total mechanical energy (translational, rotational, gravitational, springs), J.
    pub energy_change: f64,
    /// Smallest and largest pitch over the stride (at step ends and events), rad.
    pub pitch_range: (f64, f64),
}

impl PitchStride {
    pub fn duration(&self) -> f64 {
        self.end.t - self.start.t
    }
    pub fn distance(&self) -> f64 {
        self.end.y - self.start.y
    }
    /// Peak-to-peak pitch over the stride, rad.
    pub fn pitch_amplitude(&self) -> f64 {
        self.pitch_range.1 - self.pitch_range.0
    }
}

/// Runs one stride from the current section (tripod 1's middle-leg touchdown).
pub fn next_stride(p: &mut Pitching) -> Result<PitchStride, RunEnd> {
    let start = p.last_touchdown.unwrap_or_else(|| panic!("a stride starts at a touchdown"));
    let c0 = p.counters;
    let e0 = p.mechanical_energy();
    p.reset_pitch_range();
    let max_time = MAX_STRIDE_PERIODS * p.clock.active[0].t_c.max(p.clock.commanded.t_c);
    match p.advance(p.t + max_time, true) {
        Stop::Touchdown1 => {}
        Stop::Terminated(t) => return Err(RunEnd::Terminated(t)),
        Stop::Time => return Err(RunEnd::NoTouchdown),
    }
    let end = p.last_touchdown.unwrap_or(start);
    Ok(PitchStride {
        start,
        end,
        counters: p.counters.since(&c0),
        energy_change: p.mechanical_energy() - e0,
        pitch_range: p.pitch_range,
    })
}

/// Runs up to `n` strides; stops at the first failure.
pub fn run_strides(p: &mut Pitching, n: usize) -> (Vec<PitchStride>, RunEnd) {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        match next_stride(p) {
            Ok(s) => out.push(s),
            Err(e) => return (out, e),
        }
    }
    (out, RunEnd::Completed)
}
