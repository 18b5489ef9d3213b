//! Parameters of the plant: Tables 1-3 of the paper as serde structs with the paper's values as
//! defaults, plus the modelling switches. Every value is validated with an error naming the field,
//! the value and the allowed range; unknown TOML keys are errors.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::{check_range, Result, SimError};
use crate::terrain::TerrainSpec;

/// Physical parameters, Table 1 (per leg; a tripod has three legs, eq. 11).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Robot {
    /// Gravitational acceleration g, m/s^2 (default `9.8`).
    pub gravity: f64,
    /// Body mass m, kg (default `7.0`).
    pub mass: f64,
    /// Unloaded leg length zeta_0, m (default `0.17`).
    pub leg_length: f64,
    /// Linear spring constant k of one leg, N/m (default `1500`).
    pub k: f64,
    /// Linear damping constant c of one leg, N s/m (default `17.5`).
    pub c: f64,
    /// Legs per tripod, the factor 3 of eq. (11) (default `3`).
    pub legs_per_tripod: f64,
}

impl Default for Robot {
    fn default() -> Self {
        Robot { gravity: 9.8, mass: 7.0, leg_length: 0.17, k: 1500.0, c: 17.5, legs_per_tripod: 3.0 }
    }
}

/// DC motor and amplifier constants, Table 2, used by eqs. (9)-(10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Motor {
    /// Gear ratio N (default `33`).
    pub gear_ratio: f64,
    /// Motor-gear efficiency eta (default `0.80`).
    pub efficiency: f64,
    /// Source voltage V_s, V (default `25`); also the saturation of eq. (9).
    pub supply_voltage: f64,
    /// Armature resistance R_a, ohm (default `1.65`).
    pub armature_resistance: f64,
    /// Amplifier resistance R_amp, ohm (default `0.44`).
    pub amplifier_resistance: f64,
    /// Torque constant K_t, N m/A (default `0.0160`).
    pub torque_constant: f64,
    /// Back-EMF constant K_s referred to the leg shaft, V s/rad (default `0.625`).
    pub speed_constant: f64,
}

impl Default for Motor {
    fn default() -> Self {
        Motor {
            gear_ratio: 33.0,
            efficiency: 0.80,
            supply_voltage: 25.0,
            armature_resistance: 1.65,
            amplifier_resistance: 0.44,
            torque_constant: 0.0160,
            speed_constant: 0.625,
        }
    }
}

/// One stride's clock parameters and PD gains (Sec. 2.1, eq. 8, Table 3): the action of the env.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gait {
    /// Clock (stride) period t_c, s.
    pub t_c: f64,
    /// Duty factor t_s / t_c.
    pub duty: f64,
    /// Leg angle swept during the slow (stance) sweep phi_s, rad.
    pub phi_s: f64,
    /// Angle offset phi_o, rad: the centre of the slow sweep, read by `[plant] phi_o_positive` and
    /// `sweep_anchor` (by default the sweep is centred on `-phi_o` in eq. (3)'s leg angle).
    pub phi_o: f64,
    /// Proportional gain K_p, V/rad.
    pub k_p: f64,
    /// Derivative gain K_d, V s/rad.
    pub k_d: f64,
}

/// Names of the action components, in the order of `Gait::to_array`.
pub const GAIT_FIELDS: [&str; 6] = ["t_c", "duty", "phi_s", "phi_o", "k_p", "k_d"];

/// Allowed range of each gait field (lo, hi, open_lo, open_hi), in `GAIT_FIELDS` order. The lower
/// ends keep every clock segment at least 1 ms long (t_c >= 0.05 s, duty in [0.02, 0.98]), so no
/// gait can make the simulator crawl through corners.
pub const GAIT_BOUNDS: [(f64, f64, bool, bool); 6] = [
    (0.05, 5.0, false, false),
    (0.02, 0.98, false, false),
    (0.01, 3.1, false, false),
    (-PI / 2.0, PI / 2.0, false, false),
    (0.0, 1000.0, false, false),
    (0.0, 100.0, false, false),
];

impl Gait {
    pub fn t_s(&self) -> f64 {
        self.duty * self.t_c
    }
    pub fn to_array(&self) -> [f64; 6] {
        [self.t_c, self.duty, self.phi_s, self.phi_o, self.k_p, self.k_d]
    }
    pub fn from_array(a: [f64; 6]) -> Gait {
        Gait { t_c: a[0], duty: a[1], phi_s: a[2], phi_o: a[3], k_p: a[4], k_d: a[5] }
    }
    /// Validates every field; `prefix` names the place (e.g. `gait` or `action[3]`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        for (i, v) in self.to_array().iter().enumerate() {
            let (lo, hi, ol, oh) = GAIT_BOUNDS[i];
            check_range(&format!("{prefix}.{}", GAIT_FIELDS[i]), *v, lo, hi, ol, oh)?;
        }
        Ok(())
    }
}

/// A Table 3 operating point with the robot's measured mean speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    pub name: &'static str,
    pub gait: Gait,
    /// RHex's average forward speed at this operating point, m/s (Table 3).
    pub robot_speed: f64,
    pub note: &'static str,
}

const fn make_preset(name: &'static str, g: [f64; 6], v: f64, note: &'static str) -> Preset {
    Preset {
        name,
        gait: Gait { t_c: g[0], duty: g[1], phi_s: g[2], phi_o: g[3], k_p: g[4], k_d: g[5] },
        robot_speed: v,
        note,
    }
}

/// The four gaits of Table 3, plus Table 3's printed jogging period as its own preset.
///
/// Jogging: Table 3 prints t_c = 0.23 s, but the text fits <v> = 0.3/t_c "between walking and jogging
/// (t_c in (0.4, 0.9))", and 0.3/0.53 = 0.57 m/s matches jogging's measured 0.58 m/s while 0.3/0.23 =
/// 1.30 m/s does not; 0.23 s would also make jogging the fastest clock of the table, faster than running
/// (0.44 s). We read 0.23 as a misprint of 0.53 (`jogging`) and keep the printed value as
/// `jogging_table3`.
pub const PRESETS: [Preset; 5] = [
    make_preset("slow_walking", [0.9, 0.69, 0.60, -0.15, 24.0, 0.67], 0.34, "Table 3"),
    make_preset("medium_walking", [0.80, 0.69, 0.61, -0.15, 24.0, 0.67], 0.36, "Table 3"),
    make_preset(
        "jogging",
        [0.53, 0.32, 0.70, 0.22, 34.2, 1.19],
        0.58,
        "Table 3 with t_c = 0.53 s (0.23 read as a misprint)",
    ),
    make_preset("running", [0.44, 0.39, 0.84, 0.10, 18.4, 0.42], 1.47, "Table 3"),
    make_preset("jogging_table3", [0.23, 0.32, 0.70, 0.22, 34.2, 1.19], 0.58, "Table 3 as printed, t_c = 0.23 s"),
];

/// The paper's combined touchdown kick (Sec. 3.3): 0.4 m/s of speed, 0.4 rad of heading, 0.04 s of
/// phase. The analysis's perturbations, the controller's basin check and the task's default kick range
/// are built from it.
pub const PAPER_KICK: [f64; 3] = [0.4, 0.4, 0.04];

/// The four gaits the paper analyses (Fig. 10, 11), in Table 3's order.
pub const PAPER_GAITS: [&str; 4] = ["slow_walking", "medium_walking", "jogging", "running"];

pub fn preset(name: &str) -> Result<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        SimError::Config(format!("gait preset = {name:?} is unknown; allowed: {}", names.join(", ")))
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TorqueModel {
    /// PD voltage, saturating duty factor and DC-motor law, eqs. (8)-(10).
    Motor,
    /// No hip torque (the classic SLIP).
    Off,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TouchdownRule {
    /// Flight legs follow the clock (eq. 4); touchdown when the clock foot reaches the ground (eq. 13).
    Clock,
    /// Flight legs are held at `touchdown_angle` (the classic SLIP); tripods touch down in turn.
    FixedAngle,
}

/// A unit enum whose variants, names and order are written once, in one list: `ALL` and `NAMES`
/// (their length counted from the list, as `COUNT`), `DOCS`, `name`, `index` (the variant's position, so it
/// cannot fall back to another), `parse` (whose error lists the names) and serde through the names.
macro_rules! named_enum {
    ($(#[$m:meta])* pub enum $E:ident ($field:literal) { $($(#[doc = $vd:literal])* $V:ident = $n:literal,)+ }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $E { $($(#[doc = $vd])* $V,)+ }

        impl $E {
            /// Every variant, in the order of `NAMES` (the order of indices and weights).
            pub const ALL: [$E; [$($n),+].len()] = [$($E::$V),+];
            /// The names, as config files and the Python side spell them.
            pub const NAMES: [&'static str; [$($n),+].len()] = [$($n),+];
            pub const COUNT: usize = [$($n),+].len();
            /// Each variant's doc comment (its lines joined by newlines), in the order of `NAMES`:
            /// the one-line docs of the core's schema (`crate::schema::export`).
            pub const DOCS: [&'static str; [$($n),+].len()] = [$(concat!("" $(, $vd, "\n")*)),+];
            pub fn name(self) -> &'static str {
                Self::NAMES[self as usize]
            }
            pub fn index(self) -> usize {
                self as usize
            }
            pub fn parse(s: &str) -> Result<$E> {
                Self::NAMES.iter().position(|n| *n == s).map(|i| Self::ALL[i]).ok_or_else(|| {
                    SimError::Config(format!("{} = {s:?} is unknown; allowed: {}", $field, Self::NAMES.join(", ")))
                })
            }
        }

        impl Serialize for $E {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> Deserialize<'de> for $E {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                let i = Self::NAMES.iter().position(|n| *n == s);
                i.map(|i| Self::ALL[i]).ok_or_else(|| serde::de::Error::unknown_variant(&s, &Self::NAMES))
            }
        }
    };
}

named_enum! {
    /// Which guard ends a tripod's stance (Sec. 3.2, eq. 14). Adding a rule: a line here and its guard in
    /// `sim::dynamics` `liftoff_value` and `pitching::dynamics` `liftoff_value` (exhaustive matches, so the
    /// compiler asks for both); names, indices, docs, the task's weight table and the Python side follow
    /// from this list.
    pub enum LiftoffRule ("lo_rule") {
        /// The tripod's vertical force F_z falls to zero (Sec. 3.2's description of eq. 14).
        VerticalForce = "vertical_force",
        /// The radial leg force f_k falls to zero (Sec. 3.2's modified rule).
        LegForce = "leg_force",
        /// F_z - m g falls to zero, eq. (14) as printed.
        LiteralEq14 = "literal_eq14",
        /// The leg regains its rest length (Sec. 3.2's words "reaches its equilibrium length").
        RestLength = "rest_length",
    }
}

named_enum! {
    /// Which body the plant has (`[plant] body`): the paper's point mass, or the pitching rigid body of
    /// `crate::pitching` (issue 25, docs/PITCHING.md) whose parameters are the `[body]` table.
    pub enum BodyModel ("plant.body") {
        /// The paper's non-pitching body: a point mass with one lumped leg per tripod (`crate::sim`).
        Point = "point",
        /// A rigid body that pitches, three legs per tripod at their own hips (`crate::pitching`).
        Pitching = "pitching",
    }
}

// By hand: `named_enum!` writes the enum, so `#[default]` cannot mark a variant.
#[allow(clippy::derivable_impls)]
impl Default for BodyModel {
    fn default() -> Self {
        BodyModel::Point
    }
}

impl BodyModel {
    fn is_point(&self) -> bool {
        *self == BodyModel::Point
    }
}

/// The rigid body of the pitching plant (`[body]`, read when `plant.body = "pitching"`). The COM sits at
/// the middle hip (the paper's Fig. 1b). Values and sources: configs/pitching.toml, docs/PITCHING.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodySpec {
    /// Pitch moment of inertia about the COM, kg m^2 (default `0.177`: a uniform 7 kg box 0.53 m long and
    /// 0.15 m high, m (L^2 + h^2) / 12; a reading, docs/PITCHING.md).
    pub inertia: f64,
    /// Fore-aft distance d from the middle hip to the front and rear hips, m (default `0.20`; a reading).
    pub hip_spacing: f64,
    /// Body length, m: its ends at +-length/2 from the COM are a fall if they touch the ground (default
    /// `0.53`, RHex 0.0's body, Saranli, Buehler & Koditschek 2001, Table 1).
    pub length: f64,
    /// Hold theta = 0 and omega = 0 (the point model's limit, I -> infinity) (default `false`).
    pub lock_pitch: bool,
}

impl Default for BodySpec {
    fn default() -> Self {
        BodySpec { inertia: 0.177, hip_spacing: 0.20, length: 0.53, lock_pitch: false }
    }
}

impl BodySpec {
    fn is_default(&self) -> bool {
        *self == BodySpec::default()
    }

    /// Every field in range; errors name `body.<field>`, the value and the range.
    pub fn validate(&self) -> Result<()> {
        check_range("body.inertia", self.inertia, 0.0, 1e6, true, false)?;
        check_range("body.length", self.length, 0.0, 10.0, true, false)?;
        check_range("body.hip_spacing", self.hip_spacing, 0.0, 0.5 * self.length, false, false)
    }
}

/// Which way a positive `phi_o` moves the slow sweep. Sec. 2.1 defines `phi_o` only in words ("an angle
/// offset to break symmetry in the gait") and in Fig. 4, which the text does not carry; Table 3 uses
/// both signs. Leg angles themselves are fixed by eqs. (3)-(4): `phi > 0` is the foot behind the hip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhiOPositive {
    /// A positive `phi_o` moves the sweep towards the foot ahead of the hip: the sweep sits at `-phi_o`
    /// in eq. (3)'s angle (default: under it the paper's own numbers agree with each other best,
    /// docs/READINGS.md).
    Ahead,
    /// A positive `phi_o` moves the sweep the way `phi` grows, towards the foot behind the hip.
    Behind,
}

/// Where `phi_o` sits in the slow sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepAnchor {
    /// `phi_o` is the sweep's centre: it runs over `phi_o -+ phi_s / 2`.
    Centre,
    /// `phi_o` is the sweep's start (the clock's touchdown angle): it runs over `[phi_o, phi_o + phi_s]`.
    Start,
}

/// How the clock reads `phi_o` (the two open conventions of Sec. 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepConvention {
    pub phi_o_positive: PhiOPositive,
    pub anchor: SweepAnchor,
}

impl Default for SweepConvention {
    fn default() -> Self {
        SweepConvention { phi_o_positive: PhiOPositive::Ahead, anchor: SweepAnchor::Centre }
    }
}

impl SweepConvention {
    /// The reference angle at which `g`'s slow sweep starts (before unwrapping).
    pub fn sweep_start(&self, g: &Gait) -> f64 {
        let offset = match self.phi_o_positive {
            PhiOPositive::Behind => g.phi_o,
            PhiOPositive::Ahead => -g.phi_o,
        };
        match self.anchor {
            SweepAnchor::Centre => offset - 0.5 * g.phi_s,
            SweepAnchor::Start => offset,
        }
    }
}

/// Sign of the PD law, eq. (8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PdSign {
    /// V = K_p (phi_r - phi) + K_d (phidot_r - phidot): drives the leg towards its reference.
    Restoring,
    /// V = K_p (phi - phi_r) + K_d (phidot - phidot_r), eq. (8) as printed.
    AsPrinted,
}

/// When the PD voltage is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PdMode {
    /// Continuously, as in the paper.
    Continuous,
    /// Sampled at each control tick and held over it, as a digital controller does.
    ZeroOrderHold,
}

named_enum! {
    /// Integration method: error-controlled Dormand-Prince, or a fixed-order Runge-Kutta step per tick.
    /// Adding one: a line here, then the compiler names the rest (`is_adaptive` below, the dispatch in
    /// `sim::adaptive::advance_adaptive`, `integrator::tableau` and `order`).
    pub enum Integrator ("plant.integrator") {
        /// Dormand-Prince 8(5,3) under `rtol`/`atol` with dense output in stance, flight in closed form
        /// (default).
        Dop853 = "dop853",
        /// Dormand-Prince 5(4), otherwise as `dop853`.
        Dopri5 = "dopri5",
        /// Heun's second-order method, one step per tick (or `substeps`).
        Rk2 = "rk2",
        /// The classical fourth-order method, one step per tick (or `substeps`).
        Rk4 = "rk4",
        /// The fifth-order solution of Dormand-Prince at a fixed step.
        Rk5 = "rk5",
    }
}

impl Integrator {
    /// Error-controlled (steps chosen by the tolerances, not the tick)?
    pub fn is_adaptive(self) -> bool {
        match self {
            Integrator::Dop853 | Integrator::Dopri5 => true,
            Integrator::Rk2 | Integrator::Rk4 | Integrator::Rk5 => false,
        }
    }
}

/// A named accuracy contract of the error-controlled steppers (`dop853`, `dopri5`): the tolerances and
/// the step cap they run at unless `[plant] rtol`, `atol` or `max_step` are given explicitly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Numerics {
    /// The analysis contract: stride-map error <= 1e-10 on every preset and the Newton residuals of the
    /// fixed points (rtol 1e-10, atol 1e-12, steps capped at `ANALYSIS_MAX_STEP` and a proposal near the
    /// cap halved). The default of `Sim`, the map and every analysis (analyze, claims, library, atlas,
    /// control design, terrain analysis).
    Analysis,
    /// The env contract: stride-map error <= 1e-8 relative to the analysis tier at every preset and at
    /// random gaits across the action box (below float32 resolution, 6e-8, with margin), at the cheapest
    /// setting measured to keep it (`examples/tiers.rs`, docs/BENCHMARKS.md "Numerics tiers"). The
    /// default of `BatchSim`, `RHexSLIP-v0`, the vector env and everything that trains or evaluates on them.
    Env,
}

/// The step cap of the analysis tier, s. It keeps a step short against the stance dynamics (the leg's
/// spring period is 0.1-0.3 s), so that a liftoff guard cannot cross zero and return inside one step
/// unseen. `Control::fit` halves a proposal between half the cap and the cap, so smooth stance steps
/// settle near 0.01 s. Measured (issue 12): a plain cap at 0.02 s saves 14% of the evaluations at jogging
/// but moves the map error at rtol 1e-10 from 2e-12 to 4e-10, and the finite-difference Jacobians of the
/// analysis (tests/control.rs, 1e-6 on the eigenvalues) see that noise; the analysis tier keeps the halving.
pub const ANALYSIS_MAX_STEP: f64 = 0.02;

/// The settings a numerics tier resolves to (`Plant::stepping`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepping {
    pub rtol: f64,
    pub atol: f64,
    /// Longest step, s.
    pub max_step: f64,
    /// A proposal between half the cap and the cap is halved, as at a step-end constraint (the analysis
    /// tier's contract was measured with it; the env tier steps at the cap).
    pub halve_at_cap: bool,
}

impl Numerics {
    pub fn name(self) -> &'static str {
        match self {
            Numerics::Analysis => "analysis",
            Numerics::Env => "env",
        }
    }

    /// The tier's own settings.
    pub fn stepping(self) -> Stepping {
        match self {
            Numerics::Analysis => {
                Stepping { rtol: 1e-10, atol: 1e-12, max_step: ANALYSIS_MAX_STEP, halve_at_cap: true }
            }
            Numerics::Env => Stepping { rtol: ENV_RTOL, atol: ENV_ATOL, max_step: ENV_MAX_STEP, halve_at_cap: false },
        }
    }
}

/// The env tier's tolerances and cap: the cheapest setting of `examples/tiers.rs -- sweep` (rtol 3e-11
/// to 1e-9, caps 0.0125 to 0.03 s, without the halving) that keeps the contract at every preset and the
/// 256 random gaits (docs/BENCHMARKS.md "Numerics tiers"). Looser tolerances take 5-10% fewer
/// evaluations and reach 2e-8 to 9e-8 at the random gaits; longer caps miss a liftoff at one of them.
const ENV_RTOL: f64 = 1e-10;
const ENV_ATOL: f64 = 1e-12;
const ENV_MAX_STEP: f64 = 0.02;

/// Modelling switches and numerics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Plant {
    /// Hip torque model (default `"motor"`).
    pub torque: TorqueModel,
    /// Touchdown rule (default `"clock"`).
    pub touchdown: TouchdownRule,
    /// Leg angle at touchdown for `touchdown = "fixed_angle"`, rad from vertical, negative = foot
    /// ahead (default `-0.35`).
    pub touchdown_angle: f64,
    /// Liftoff rule (default `"vertical_force"`).
    pub lo_rule: LiftoffRule,
    /// PD sign (default `"restoring"`).
    pub pd_sign: PdSign,
    /// Which way a positive `phi_o` moves the slow sweep (default `"ahead"`).
    pub phi_o_positive: PhiOPositive,
    /// Where `phi_o` sits in the slow sweep (default `"centre"`).
    pub sweep_anchor: SweepAnchor,
    /// PD evaluation (default `"continuous"`).
    pub pd_mode: PdMode,
    /// Control rate, Hz: the simulator advances in ticks of 1/control_rate (default `1000`).
    pub control_rate: f64,
    /// Integrator steps per control tick for the fixed-step integrators (default `1`).
    pub substeps: u32,
    /// Integrator (default `"dop853"`; `"dopri5"` is also error-controlled; `"rk2"`, `"rk4"`, `"rk5"`
    /// take one fixed step per tick or substep).
    pub integrator: Integrator,
    /// Numerics tier of `dop853`/`dopri5`: `"analysis"` or `"env"` (`Numerics`). Absent, the caller's
    /// default: the env tier in `BatchSim`, `RHexSLIP-v0` and the vector env, the analysis tier
    /// everywhere else. Precedence: an explicit `rtol`, `atol` or `max_step` wins over the tier's value
    /// of that one setting; the rest come from the tier.
    pub numerics: Option<Numerics>,
    /// Relative error tolerance per step of `dop853`/`dopri5` (default: the tier's, `1e-10` in the
    /// analysis tier).
    pub rtol: Option<f64>,
    /// Absolute error tolerance per step of `dop853`/`dopri5`, m and m/s (default: the tier's, `1e-12`
    /// in the analysis tier).
    pub atol: Option<f64>,
    /// Longest step of `dop853`/`dopri5`, s (default: the tier's, `0.02` in the analysis tier, where a
    /// proposal between half the cap and the cap is halved).
    pub max_step: Option<f64>,
    /// Events allowed in one stride before it is cut as an event storm (default `64`).
    pub max_events_per_stride: u32,
    /// Steps (accepted and rejected) of `dop853`/`dopri5` allowed in one stride before it is cut as a
    /// `step_budget` truncation (default `100000`; a stride takes 20-150, plus one per tick under
    /// `zero_order_hold`). A plant too stiff for an explicit stepper (a motor of near-zero resistance,
    /// say) would otherwise crawl for minutes inside one call.
    pub max_steps_per_stride: u32,
    /// A COM height below this is a fall, m (default `0.02`).
    pub min_height: f64,
    /// A stance leg shorter than this fraction of zeta_0 is a fall (default `0.3`).
    pub min_leg_fraction: f64,
    /// The body: `"point"` (the paper's, default) or `"pitching"` (`crate::pitching`, with `[body]`).
    /// Left out of a written config when it is the default, so point-model outputs are unchanged.
    #[serde(skip_serializing_if = "BodyModel::is_point")]
    pub body: BodyModel,
}

impl Plant {
    /// The numerics tier in force: the configured one, or the analysis tier.
    pub fn tier(&self) -> Numerics {
        self.numerics.unwrap_or(Numerics::Analysis)
    }

    /// The tier's settings with the explicit `rtol`, `atol` and `max_step` on top.
    pub fn stepping(&self) -> Stepping {
        let mut s = self.tier().stepping();
        if let Some(v) = self.rtol {
            s.rtol = v;
        }
        if let Some(v) = self.atol {
            s.atol = v;
        }
        if let Some(v) = self.max_step {
            s.max_step = v;
        }
        s
    }

    /// The same plant with `tier` where no tier is configured (a caller's default).
    pub fn with_default_numerics(mut self, tier: Numerics) -> Plant {
        self.numerics.get_or_insert(tier);
        self
    }

    /// The clock's reading of `phi_o`.
    pub fn sweep_convention(&self) -> SweepConvention {
        SweepConvention { phi_o_positive: self.phi_o_positive, anchor: self.sweep_anchor }
    }
}

impl Default for Plant {
    fn default() -> Self {
        Plant {
            torque: TorqueModel::Motor,
            touchdown: TouchdownRule::Clock,
            touchdown_angle: -0.35,
            lo_rule: LiftoffRule::VerticalForce,
            pd_sign: PdSign::Restoring,
            phi_o_positive: PhiOPositive::Ahead,
            sweep_anchor: SweepAnchor::Centre,
            pd_mode: PdMode::Continuous,
            control_rate: 1000.0,
            substeps: 1,
            integrator: Integrator::Dop853,
            numerics: None,
            rtol: None,
            atol: None,
            max_step: None,
            max_events_per_stride: 64,
            max_steps_per_stride: 100_000,
            min_height: 0.02,
            min_leg_fraction: 0.3,
            body: BodyModel::Point,
        }
    }
}

/// The state at the first touchdown of tripod 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// COM speed at the first touchdown, m/s (default: the gait's robot speed, or `0.5`).
    pub speed: Option<f64>,
    /// Velocity heading above horizontal at the first touchdown, rad (default `0`).
    pub heading: f64,
    /// Touchdown time minus the start of tripod 1's slow sweep, s (default `0`).
    pub phase: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Initial { speed: None, heading: 0.0, phase: 0.0 }
    }
}

/// Gait section of a config: a preset name, explicit values, or a preset with some values replaced.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitSpec {
    pub preset: Option<String>,
    pub t_c: Option<f64>,
    pub duty: Option<f64>,
    pub phi_s: Option<f64>,
    pub phi_o: Option<f64>,
    pub k_p: Option<f64>,
    pub k_d: Option<f64>,
}

impl GaitSpec {
    /// Resolves to a gait: the preset (default `jogging`) with any explicit values on top.
    pub fn resolve(&self) -> Result<(Gait, Option<&'static Preset>)> {
        let p = preset(self.preset.as_deref().unwrap_or("jogging"))?;
        let mut g = p.gait;
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v
            }
        };
        set(&mut g.t_c, self.t_c);
        set(&mut g.duty, self.duty);
        set(&mut g.phi_s, self.phi_s);
        set(&mut g.phi_o, self.phi_o);
        set(&mut g.k_p, self.k_p);
        set(&mut g.k_d, self.k_d);
        g.validate("gait")?;
        Ok((g, Some(p)))
    }
}

/// A whole plant configuration, as read from `configs/*.toml`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub robot: Robot,
    pub motor: Motor,
    pub plant: Plant,
    pub gait: GaitSpec,
    pub initial: Initial,
    /// The ground (default flat, the paper's).
    pub terrain: TerrainSpec,
    /// The pitching body's parameters (used when `plant.body = "pitching"`; left out of a written config
    /// at their defaults).
    #[serde(skip_serializing_if = "BodySpec::is_default")]
    pub body: BodySpec,
}

impl Config {
    pub fn from_toml_str(s: &str) -> Result<Config> {
        let err = |e: &dyn std::fmt::Display| SimError::Config(e.to_string().trim().to_string());
        let table: toml::Table = toml::from_str(s).map_err(|e| err(&e))?;
        crate::schema::check_tables::<Config>("config", &serde_json::to_value(&table).map_err(|e| err(&e))?)?;
        let c: Config = toml::from_str(s).map_err(|e| err(&e))?;
        c.validate()?;
        Ok(c)
    }

    pub fn from_file(path: &str) -> Result<Config> {
        let s = std::fs::read_to_string(path).map_err(|e| SimError::Config(format!("config file {path:?}: {e}")))?;
        Config::from_toml_str(&s).map_err(|e| match e {
            SimError::Config(m) => SimError::Config(format!("{path}: {m}")),
            other => other,
        })
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    pub fn validate(&self) -> Result<()> {
        let r = &self.robot;
        check_range("robot.gravity", r.gravity, 0.0, 100.0, false, false)?;
        check_range("robot.mass", r.mass, 0.1, 1e3, false, false)?;
        check_range("robot.leg_length", r.leg_length, 0.0, 10.0, true, false)?;
        check_range("robot.k", r.k, 0.0, 1e7, true, false)?;
        check_range("robot.c", r.c, 0.0, 1e5, false, false)?;
        check_range("robot.legs_per_tripod", r.legs_per_tripod, 0.0, 10.0, true, false)?;
        let m = &self.motor;
        check_range("motor.gear_ratio", m.gear_ratio, 0.0, 1e4, true, false)?;
        check_range("motor.efficiency", m.efficiency, 0.0, 1.0, true, false)?;
        check_range("motor.supply_voltage", m.supply_voltage, 0.0, 1e3, true, false)?;
        check_range("motor.armature_resistance", m.armature_resistance, 0.0, 1e3, true, false)?;
        check_range("motor.amplifier_resistance", m.amplifier_resistance, 0.0, 1e3, false, false)?;
        check_range("motor.torque_constant", m.torque_constant, 0.0, 10.0, false, false)?;
        check_range("motor.speed_constant", m.speed_constant, 0.0, 100.0, false, false)?;
        let p = &self.plant;
        check_range("plant.touchdown_angle", p.touchdown_angle, -PI / 2.0, PI / 2.0, true, true)?;
        check_range("plant.control_rate", p.control_rate, 1.0, 1e6, false, false)?;
        check_range("plant.substeps", p.substeps as f64, 1.0, 1000.0, false, false)?;
        // At most a million integrator steps per simulated second, so no config can make a stride crawl.
        let rate = p.control_rate * p.substeps as f64;
        if rate > 1e6 {
            return Err(SimError::Config(format!(
                "plant.control_rate * plant.substeps = {rate} is outside the allowed range [1, 1000000]"
            )));
        }
        if let Some(v) = p.rtol {
            check_range("plant.rtol", v, 1e-14, 1e-3, false, false)?;
        }
        if let Some(v) = p.atol {
            check_range("plant.atol", v, 1e-16, 1e-3, false, false)?;
        }
        if let Some(v) = p.max_step {
            check_range("plant.max_step", v, 1e-4, 1.0, false, false)?;
        }
        check_range("plant.max_events_per_stride", p.max_events_per_stride as f64, 4.0, 1e6, false, false)?;
        check_range("plant.max_steps_per_stride", p.max_steps_per_stride as f64, 100.0, 1e9, false, false)?;
        check_range("plant.min_height", p.min_height, 0.0, 10.0, false, false)?;
        if p.min_height >= r.leg_length {
            return Err(SimError::Config(format!(
                "plant.min_height = {} must be below robot.leg_length = {}",
                p.min_height, r.leg_length
            )));
        }
        check_range("plant.min_leg_fraction", p.min_leg_fraction, 0.0, 1.0, false, true)?;
        let (g, _) = self.gait.resolve()?;
        if let Some(v) = self.initial.speed {
            check_range("initial.speed", v, 0.0, 20.0, false, false)?;
        }
        check_range("initial.heading", self.initial.heading, -PI / 2.0, PI / 2.0, true, true)?;
        // The range follows the gait: within tripod 1's cycle, around its slow sweep.
        let phase = format!("initial.phase (gait t_c = {}, duty = {})", g.t_c, g.duty);
        check_range(&phase, self.initial.phase, -(g.t_c - g.t_s()), g.t_s(), false, true)?;
        self.terrain.validate(r.leg_length)?;
        self.body.validate()?;
        Ok(())
    }

    pub fn gait(&self) -> Gait {
        self.gait.resolve().map(|(g, _)| g).unwrap_or(PRESETS[2].gait)
    }

    /// Initial speed: the configured one, or the preset's robot speed.
    pub fn initial_speed(&self) -> f64 {
        self.initial
            .speed
            .unwrap_or_else(|| self.gait.resolve().ok().and_then(|(_, p)| p).map_or(0.5, |p| p.robot_speed))
    }

    /// A config for a named preset with every other value at its default.
    pub fn for_preset(name: &str) -> Result<Config> {
        preset(name)?;
        let c =
            Config { gait: GaitSpec { preset: Some(name.to_string()), ..Default::default() }, ..Default::default() };
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_liftoff_rule_round_trips_by_name_index_and_serde() {
        for (i, r) in LiftoffRule::ALL.iter().enumerate() {
            assert_eq!(r.index(), i);
            assert_eq!(LiftoffRule::parse(r.name()).unwrap(), *r);
            let toml = format!("[plant]\nlo_rule = \"{}\"\n", r.name());
            assert_eq!(Config::from_toml_str(&toml).unwrap().plant.lo_rule, *r);
            assert_eq!(serde_json::to_string(r).unwrap(), format!("\"{}\"", r.name()));
        }
        let e = LiftoffRule::parse("sideways").unwrap_err().to_string();
        assert!(e.contains("sideways") && LiftoffRule::NAMES.iter().all(|n| e.contains(n)), "{e}");
        let e = Config::from_toml_str("[plant]\nlo_rule = \"sideways\"\n").unwrap_err().to_string();
        assert!(e.contains("lo_rule") && e.contains("sideways") && e.contains("rest_length"), "{e}");
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let e = Config::from_toml_str("[robot]\nmas = 7.0\n").unwrap_err();
        assert!(e.to_string().contains("mas"), "{e}");
    }

    #[test]
    fn out_of_range_names_field_value_and_range() {
        let e = Config::from_toml_str("[robot]\nmass = -1.0\n").unwrap_err().to_string();
        assert!(e.contains("robot.mass") && e.contains("-1") && e.contains("[0.1, 1000]"), "{e}");
        let e = Config::from_toml_str("[gait]\nduty = 1.0\n").unwrap_err().to_string();
        assert!(e.contains("gait.duty") && e.contains("[0.02, 0.98]"), "{e}");
    }

    #[test]
    fn slip_keys_parse() {
        let c = Config::from_toml_str(
            "[plant]\ntorque = \"off\"\ntouchdown = \"fixed_angle\"\ntouchdown_angle = -0.3\n\
             [robot]\nk = 2000.0\nc = 0.0\n[initial]\nspeed = 1.0\nheading = -0.1\n",
        )
        .unwrap();
        assert_eq!(c.plant.torque, TorqueModel::Off);
        assert_eq!(c.plant.touchdown, TouchdownRule::FixedAngle);
        assert_eq!(c.robot.c, 0.0);
        assert_eq!(c.initial_speed(), 1.0);
    }

    #[test]
    fn defaults_are_the_papers_tables() {
        let r = Robot::default();
        assert_eq!((r.mass, r.leg_length, r.k, r.c, r.gravity), (7.0, 0.17, 1500.0, 17.5, 9.8));
        let m = Motor::default();
        assert_eq!((m.gear_ratio, m.supply_voltage, m.speed_constant), (33.0, 25.0, 0.625));
        assert_eq!(preset("running").unwrap().gait.k_p, 18.4);
        assert_eq!(preset("jogging_table3").unwrap().gait.t_c, 0.23);
    }
}
