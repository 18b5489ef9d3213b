//! The ground: a piecewise-constant height profile h(y) in the sagittal plane (issue 16), beyond the
//! paper's flat ground (Sec. 3.2 and 4 name irregular ground as what the model leaves out).
//!
//! Assumptions (also in docs/TERRAIN.md):
//! - The ground is a sequence of level patches joined by vertical risers; there is no slope and no
//!   friction model. A stance foot is pinned where it touched down (as on flat ground in the paper),
//!   so a foot never slides off a tread or down a riser.
//! - A flight foot touches down where it first meets the ground's surface, a tread *or a riser*: the
//!   contact guard is `clearance`, a continuous function that is zero on the surface. A foot that meets
//!   a riser is pinned on the riser face at the height where it met it (a catch on the step's edge,
//!   the leg at its rest length, so no energy jumps). A tread landing puts the foot at the tread's
//!   height exactly.
//! - The body is a point (the COM): it passes over a step in stance or flight without touching it. A
//!   fall is the COM coming within `plant.min_height` of the ground under it (the same clearance,
//!   shifted), so the fall height is measured against the local ground.
//! - The robot starts at y = 0 on level ground at height 0: every profile is level at 0 for
//!   `y < at`, and `at` is at least two leg lengths.
//! - `random_steps` heights are drawn independently per patch from N(0, height_std^2), clamped to
//!   +-3 height_std, and lengths uniformly from `patch_length`; beyond `at + extent` the ground is
//!   level at 0 again.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{check_range, Result, SimError};

/// The profile of a `[terrain]` section.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerrainKind {
    /// Level ground at height 0 (the paper's; default).
    #[default]
    Flat,
    /// One height change of `height` at `y = at`.
    Step,
    /// Treads from `at`: tread `i` is `lengths[i]` long at height `heights[i]`; the last height goes on.
    Stairs,
    /// Seeded random treads from `at` over `extent`: lengths uniform in `patch_length`, heights
    /// N(0, height_std^2) clamped to +-3 height_std.
    RandomSteps,
}

impl TerrainKind {
    pub const ALL: [TerrainKind; 4] =
        [TerrainKind::Flat, TerrainKind::Step, TerrainKind::Stairs, TerrainKind::RandomSteps];
    pub fn name(self) -> &'static str {
        match self {
            TerrainKind::Flat => "flat",
            TerrainKind::Step => "step",
            TerrainKind::Stairs => "stairs",
            TerrainKind::RandomSteps => "random_steps",
        }
    }
    pub fn parse(s: &str) -> Result<TerrainKind> {
        TerrainKind::ALL.iter().copied().find(|k| k.name() == s).ok_or_else(|| {
            SimError::Config(format!("terrain.kind = {s:?} is unknown; allowed: flat, step, stairs, random_steps"))
        })
    }
}

/// Largest |height| of any tread, m: a step of a leg length is a wall for this robot.
pub const MAX_HEIGHT: f64 = 0.17;
/// Shortest tread, m.
pub const MIN_LENGTH: f64 = 0.01;
/// Most treads in one profile.
pub const MAX_PATCHES: usize = 100_000;
/// Largest `random_steps` height standard deviation, m (3 sigma stays within `MAX_HEIGHT`).
pub const MAX_HEIGHT_STD: f64 = MAX_HEIGHT / 3.0;

/// The `[terrain]` section of a plant config. Fields a kind does not use are ignored by it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainSpec {
    /// Profile (default `"flat"`).
    pub kind: TerrainKind,
    /// Where the profile starts (the step's riser, the first tread), m forward of the start; level at 0
    /// before it (default `1.0`).
    pub at: f64,
    /// `step`: height change, m, positive up (default `0.0`).
    pub height: f64,
    /// `stairs`: tread lengths, m (default `[]`).
    pub lengths: Vec<f64>,
    /// `stairs`: tread heights, m above the start level (default `[]`).
    pub heights: Vec<f64>,
    /// `random_steps`: tread length range `[lo, hi]`, m, uniform (default `[0.1, 0.3]`).
    pub patch_length: [f64; 2],
    /// `random_steps`: standard deviation of the tread heights, m (default `0.01`).
    pub height_std: f64,
    /// `random_steps`: length of the rough stretch, m (default `100`).
    pub extent: f64,
    /// `random_steps`: seed of the draws when the plant runs alone (the env draws a seed per episode
    /// from its own stream instead) (default `0`).
    pub seed: u64,
}

impl Default for TerrainSpec {
    fn default() -> Self {
        TerrainSpec {
            kind: TerrainKind::Flat,
            at: 1.0,
            height: 0.0,
            lengths: Vec::new(),
            heights: Vec::new(),
            patch_length: [0.1, 0.3],
            height_std: 0.01,
            extent: 100.0,
            seed: 0,
        }
    }
}

impl TerrainSpec {
    /// Checks the fields the kind uses; `leg_length` bounds `at` (the robot starts on level ground).
    pub fn validate(&self, leg_length: f64) -> Result<()> {
        if self.kind == TerrainKind::Flat {
            return Ok(());
        }
        check_range("terrain.at", self.at, 2.0 * leg_length, 1e4, false, false)?;
        let h = MAX_HEIGHT;
        match self.kind {
            TerrainKind::Flat => {}
            TerrainKind::Step => check_range("terrain.height", self.height, -h, h, false, false)?,
            TerrainKind::Stairs => {
                if self.lengths.len() != self.heights.len() || self.lengths.is_empty() {
                    return Err(SimError::Config(format!(
                        "terrain.lengths has {} entries and terrain.heights {}; allowed: the same number, 1 to {MAX_PATCHES}",
                        self.lengths.len(),
                        self.heights.len()
                    )));
                }
                if self.lengths.len() > MAX_PATCHES {
                    return Err(SimError::Config(format!(
                        "terrain.lengths has {} entries; allowed: at most {MAX_PATCHES}",
                        self.lengths.len()
                    )));
                }
                for (i, (&l, &z)) in self.lengths.iter().zip(&self.heights).enumerate() {
                    check_range(&format!("terrain.lengths[{i}]"), l, MIN_LENGTH, 1e4, false, false)?;
                    check_range(&format!("terrain.heights[{i}]"), z, -h, h, false, false)?;
                }
            }
            TerrainKind::RandomSteps => {
                let [lo, hi] = self.patch_length;
                check_range("terrain.patch_length[0]", lo, MIN_LENGTH, 1e4, false, false)?;
                check_range("terrain.patch_length[1]", hi, MIN_LENGTH, 1e4, false, false)?;
                if lo > hi {
                    return Err(SimError::Config(format!("terrain.patch_length = [{lo}, {hi}] has lo > hi")));
                }
                check_range("terrain.height_std", self.height_std, 0.0, MAX_HEIGHT_STD, false, false)?;
                let max_extent = lo * MAX_PATCHES as f64;
                check_range("terrain.extent", self.extent, 0.0, max_extent.min(1e5), false, false)?;
            }
        }
        Ok(())
    }
}

/// A built profile: level treads between risers. `Flat` is the paper's ground, kept apart so that flat
/// runs take exactly the arithmetic they took before terrain existed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub enum Terrain {
    #[default]
    Flat,
    /// Tread `i` spans `[edges[i-1], edges[i])` (the first from -inf, the last to +inf) at
    /// `heights[i]`; `heights.len() == edges.len() + 1`, edges increasing, neighbours of different
    /// height.
    Treads { edges: Vec<f64>, heights: Vec<f64> },
}

impl Terrain {
    /// The profile of a validated spec. Neighbouring treads of equal height are merged, so a step of
    /// height 0 is flat ground.
    pub fn build(spec: &TerrainSpec) -> Terrain {
        let (mut edges, mut heights) = (Vec::new(), vec![0.0]);
        match spec.kind {
            TerrainKind::Flat => {}
            TerrainKind::Step => {
                edges.push(spec.at);
                heights.push(spec.height);
            }
            TerrainKind::Stairs => {
                let mut y = spec.at;
                for (&l, &z) in spec.lengths.iter().zip(&spec.heights) {
                    edges.push(y);
                    heights.push(z);
                    y += l;
                }
            }
            TerrainKind::RandomSteps => {
                let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
                let [lo, hi] = spec.patch_length;
                let s = spec.height_std;
                let end = spec.at + spec.extent;
                let mut y = spec.at;
                while y < end && edges.len() < MAX_PATCHES {
                    let l = if lo == hi { lo } else { rng.random_range(lo..=hi) };
                    let xi: f64 = StandardNormal.sample(&mut rng);
                    edges.push(y);
                    heights.push(s * xi.clamp(-3.0, 3.0));
                    y += l;
                }
                edges.push(end.max(y));
                heights.push(0.0);
            }
        }
        Terrain::from_treads(edges, heights)
    }

    /// Merges equal neighbours; one tread at height 0 is `Flat`.
    fn from_treads(edges: Vec<f64>, heights: Vec<f64>) -> Terrain {
        let (mut e, mut h) = (Vec::with_capacity(edges.len()), vec![heights[0]]);
        for (i, &edge) in edges.iter().enumerate() {
            if heights[i + 1] != *h.last().unwrap_or(&0.0) {
                e.push(edge);
                h.push(heights[i + 1]);
            }
        }
        if e.is_empty() && h[0] == 0.0 {
            Terrain::Flat
        } else {
            Terrain::Treads { edges: e, heights: h }
        }
    }

    /// One riser at `at`: height 0 behind it, `height` from it on (the stride map's ground input).
    pub fn step(at: f64, height: f64) -> Terrain {
        Terrain::from_treads(vec![at], vec![0.0, height])
    }

    pub fn is_flat(&self) -> bool {
        matches!(self, Terrain::Flat)
    }

    /// Has the profile a riser (and so tread corners)?
    pub fn has_corners(&self) -> bool {
        matches!(self, Terrain::Treads { edges, .. } if !edges.is_empty())
    }

    /// Is there a riser at some `y` in `[lo, hi]`? Outside risers the clearance of a point is the
    /// smooth vertical gap to the tread under it wherever that gap is smaller than the point's
    /// horizontal distance to a riser (see `sim::flight::keeps_sign`).
    pub fn has_riser_within(&self, lo: f64, hi: f64) -> bool {
        match self {
            Terrain::Flat => false,
            Terrain::Treads { edges, .. } => {
                let i = edges.partition_point(|&e| e < lo);
                i < edges.len() && edges[i] <= hi
            }
        }
    }

    /// Index of the tread under `y` (a riser belongs to the tread ahead of it).
    fn index(edges: &[f64], y: f64) -> usize {
        edges.partition_point(|&e| e <= y)
    }

    /// Ground height under `y`, m.
    pub fn height(&self, y: f64) -> f64 {
        match self {
            Terrain::Flat => 0.0,
            Terrain::Treads { edges, heights } => heights[Terrain::index(edges, y)],
        }
    }

    /// Clearance of the point `(y, z)` from the ground: positive in the air, zero on a tread or a riser,
    /// negative inside the ground. It is `min_i max(z - h_i, a_i - y, y - b_i)` over the treads
    /// `[a_i, b_i)`: the vertical gap above the tread under the point, or the horizontal gap to a
    /// riser that stands above it, whichever is smaller. Continuous in `(y, z)` (a guard cannot jump
    /// through zero when a foot passes over an edge), and a minimum of functions as smooth as the
    /// point's path, so the flight root search's chord bound holds away from tread corners. Flat
    /// ground gives `z` itself.
    #[inline]
    pub fn clearance(&self, y: f64, z: f64) -> f64 {
        match self {
            Terrain::Flat => z,
            Terrain::Treads { .. } => self.nearest(y, z).0,
        }
    }

    /// The clearance and where the point meets the ground at its smallest term: `(g, foot)`.
    fn nearest(&self, y: f64, z: f64) -> (f64, [f64; 2]) {
        let Terrain::Treads { edges, heights } = self else {
            return (z, [y, 0.0]);
        };
        let n = heights.len();
        let lo = |i: usize| if i == 0 { f64::NEG_INFINITY } else { edges[i - 1] };
        let hi = |i: usize| if i + 1 == n { f64::INFINITY } else { edges[i] };
        // The term of tread i and the surface point it measures to.
        let term = |i: usize| {
            let (v, l, r) = (z - heights[i], lo(i) - y, y - hi(i));
            if v >= l && v >= r {
                (v, [y, heights[i]])
            } else if l >= r {
                (l, [lo(i), z])
            } else {
                (r, [hi(i), z])
            }
        };
        let k = Terrain::index(edges, y);
        let mut best = term(k);
        // Treads further away than the best term so far cannot lower it (their term is at least their
        // horizontal distance).
        let mut i = k + 1;
        while i < n && lo(i) - y < best.0 {
            let t = term(i);
            if t.0 < best.0 {
                best = t;
            }
            i += 1;
        }
        let mut i = k;
        while i > 0 && y - hi(i - 1) < best.0 {
            let t = term(i - 1);
            if t.0 < best.0 {
                best = t;
            }
            i -= 1;
        }
        best
    }

    /// Where a foot at `(y, z)` (at the touchdown root, where the clearance is zero to the root's
    /// tolerance) is pinned: on the tread at its height, or on a riser's face where it met it.
    pub fn foothold(&self, y: f64, z: f64) -> [f64; 2] {
        match self {
            Terrain::Flat => [y, 0.0],
            Terrain::Treads { .. } => self.nearest(y, z).1,
        }
    }

    /// The treads as `(start, end, height)` over `[y0, y1]`, for drawing.
    pub fn treads_between(&self, y0: f64, y1: f64) -> Vec<(f64, f64, f64)> {
        match self {
            Terrain::Flat => vec![(y0, y1, 0.0)],
            Terrain::Treads { edges, heights } => {
                let mut out = Vec::new();
                let mut i = Terrain::index(edges, y0);
                let mut a = y0;
                loop {
                    let b = if i < edges.len() { edges[i].min(y1) } else { y1 };
                    out.push((a, b, heights[i]));
                    if b >= y1 || i >= edges.len() {
                        break;
                    }
                    a = b;
                    i += 1;
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stairs() -> Terrain {
        Terrain::Treads { edges: vec![1.0, 2.0], heights: vec![0.0, 0.1, -0.05] }
    }

    #[test]
    fn clearance_is_the_gap_to_the_nearest_tread_or_riser() {
        let t = stairs();
        assert_eq!(t.clearance(0.5, 0.3), 0.3); // above tread 0, the riser at 1.0 is 0.5 away
        assert!((t.clearance(0.95, 0.05) - 0.05).abs() < 1e-15); // below tread 1's top: 0.05 to its riser
        assert!((t.clearance(0.98, 0.05) - 0.02).abs() < 1e-15);
        assert!((t.clearance(1.5, 0.12) - 0.02).abs() < 1e-15);
        assert!(t.clearance(1.5, 0.05) < 0.0);
        assert!((t.clearance(2.5, -0.04) - 0.01).abs() < 1e-15);
        assert_eq!(Terrain::Flat.clearance(3.0, -0.25), -0.25);
    }

    #[test]
    fn clearance_is_continuous_across_an_edge() {
        let t = stairs();
        for z in [-0.2, -0.04, 0.0, 0.05, 0.1, 0.2] {
            let (a, b) = (t.clearance(1.0 - 1e-12, z), t.clearance(1.0 + 1e-12, z));
            assert!((a - b).abs() < 1e-9, "z = {z}: {a} vs {b}");
        }
    }

    #[test]
    fn a_foot_meets_a_tread_at_its_height_or_a_riser_at_its_face() {
        let t = stairs();
        assert_eq!(t.foothold(1.5, 0.1 - 1e-13), [1.5, 0.1]);
        assert_eq!(t.foothold(1.0, 0.05), [1.0, 0.05]);
        assert_eq!(Terrain::Flat.foothold(0.3, -1e-13), [0.3, 0.0]);
    }

    #[test]
    fn equal_neighbours_merge_and_a_zero_step_is_flat() {
        let spec = TerrainSpec { kind: TerrainKind::Step, height: 0.0, ..Default::default() };
        assert_eq!(Terrain::build(&spec), Terrain::Flat);
        let spec = TerrainSpec {
            kind: TerrainKind::Stairs,
            lengths: vec![0.5, 0.5, 0.5],
            heights: vec![0.02, 0.02, 0.0],
            ..Default::default()
        };
        assert_eq!(Terrain::build(&spec), Terrain::Treads { edges: vec![1.0, 2.0], heights: vec![0.0, 0.02, 0.0] });
    }

    #[test]
    fn random_steps_are_seeded_and_bounded() {
        let spec = TerrainSpec { kind: TerrainKind::RandomSteps, height_std: 0.02, extent: 20.0, ..Default::default() };
        let (a, b) = (Terrain::build(&spec), Terrain::build(&spec));
        assert_eq!(a, b);
        let c = Terrain::build(&TerrainSpec { seed: 1, ..spec.clone() });
        assert_ne!(a, c);
        let Terrain::Treads { edges, heights } = a else { panic!("not flat") };
        assert!(edges.len() > 60 && heights.iter().all(|h| h.abs() <= 0.06));
        assert!(edges.windows(2).all(|w| w[1] - w[0] >= 0.1 - 1e-12));
        assert_eq!(*heights.last().unwrap(), 0.0);
    }

    #[test]
    fn validation_names_field_value_and_range() {
        let bad = TerrainSpec { kind: TerrainKind::Step, height: 0.5, ..Default::default() };
        let e = bad.validate(0.17).unwrap_err().to_string();
        assert!(e.contains("terrain.height = 0.5") && e.contains("[-0.17, 0.17]"), "{e}");
        let bad = TerrainSpec { kind: TerrainKind::Step, at: 0.1, ..Default::default() };
        assert!(bad.validate(0.17).unwrap_err().to_string().contains("terrain.at = 0.1"));
        let bad = TerrainSpec { kind: TerrainKind::Stairs, lengths: vec![0.2], ..Default::default() };
        assert!(bad.validate(0.17).unwrap_err().to_string().contains("terrain.lengths has 1 entries"));
        let bad = TerrainSpec { kind: TerrainKind::RandomSteps, patch_length: [0.3, 0.1], ..Default::default() };
        assert!(bad.validate(0.17).unwrap_err().to_string().contains("lo > hi"));
    }
}
