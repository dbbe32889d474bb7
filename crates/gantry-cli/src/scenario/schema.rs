//! The TOML schema of a scenario file, as deserialized (before validation and defaults).
//!
//! Every table denies unknown keys; every field is optional so that the file only says what
//! differs from the defaults. [`super::resolve`] turns this into a validated [`super::Scenario`].
//! The fully commented reference is `gantry example` (`src/example.toml`).

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

/// Deserializes an optional array of exactly `N` numbers: more or fewer is an error that names
/// the expected and the actual length (serde's own `[f64; N]` silently drops extra elements).
pub(crate) fn exact<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    struct Exact<const N: usize>;
    impl<'de, const N: usize> Visitor<'de> for Exact<N> {
        type Value = [f64; N];
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "an array of {N} numbers")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = [0.0; N];
            let mut n = 0usize;
            while let Some(v) = seq.next_element::<f64>()? {
                if n < N {
                    out[n] = v;
                }
                n += 1;
            }
            if n != N {
                return Err(de::Error::invalid_length(n, &self));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(Exact::<N>).map(Some)
}

/// The whole scenario file.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name used for output folders and titles. Default: the file name without extension.
    pub name: Option<String>,
    /// Free text shown in the report.
    pub description: Option<String>,
    /// Length of the run, s. Default 20. Range: (0, 3600].
    pub duration_s: Option<f64>,
    /// Plant parameters.
    #[serde(default)]
    pub plant: PlantToml,
    /// Sampling and integration.
    #[serde(default)]
    pub sim: SimToml,
    /// Encoders and velocity estimate.
    #[serde(default)]
    pub sensors: SensorsToml,
    /// Motor force limits.
    #[serde(default)]
    pub actuators: ActuatorsToml,
    /// The controller (or open-loop forces) and its gains.
    #[serde(default)]
    pub controller: ControllerToml,
    /// The beam reference `x_d(t)`.
    #[serde(default)]
    pub reference: TrajectoryToml,
    /// End-effector motion along the beam.
    #[serde(default)]
    pub end_effector: EndEffectorToml,
    /// Additive disturbance forces on the motors.
    #[serde(default)]
    pub disturbance: DisturbanceToml,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialToml,
    /// Divergence detection limits.
    #[serde(default)]
    pub sanity: SanityToml,
    /// What to compute and write.
    #[serde(default)]
    pub output: OutputToml,
    /// Truth-plant effects (`super::truth`). Default: all off.
    #[serde(default)]
    pub truth: super::truth::TruthToml,
    /// Velocity/disturbance estimator in front of the controller.
    pub estimator: Option<super::estimation::EstimatorToml>,
    /// `[[fault]]`: injected faults (`super::faults`).
    #[serde(default)]
    pub fault: Vec<super::faults::FaultToml>,
    /// `[safety]`: the skew supervisor (`super::faults`).
    pub safety: Option<super::faults::SafetyToml>,
    /// `[homing]`: home switches and squaring (`crate::homing`).
    pub homing: Option<crate::homing::HomingToml>,
}

/// Plant presets.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PlantPreset {
    /// Table 2 of the paper plus the documented assumptions (`PlantParams::paper`).
    #[default]
    Paper,
    /// The documented "true bench" of the paper experiment (`PlantParams::paper_true_bench`):
    /// friction and stiffness differ from Table 2, which is the controllers' `ξ0`.
    PaperTrueBench,
}

/// `[plant]`: every field overrides the preset's value.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantToml {
    /// Starting point for the values below.
    pub preset: Option<PlantPreset>,
    /// Mass of motor 1, kg.
    pub m1_kg: Option<f64>,
    /// Mass of motor 2, kg.
    pub m2_kg: Option<f64>,
    /// Mass of the mid-beam, kg.
    pub mb_kg: Option<f64>,
    /// Mass of the end-effector, kg.
    pub mh_kg: Option<f64>,
    /// Viscous friction `(B1, B2)`, N·s/m.
    #[serde(default, deserialize_with = "exact")]
    pub viscous_n_s_per_m: Option<[f64; 2]>,
    /// Coulomb friction `(A1, A2)`, N.
    #[serde(default, deserialize_with = "exact")]
    pub coulomb_n: Option<[f64; 2]>,
    /// Torsional stiffness `kr`, N·m/rad.
    pub kr_nm_per_rad: Option<f64>,
    /// Tensile stiffness `kL`, N/m.
    pub kl_n_per_m: Option<f64>,
    /// Motor distance `L_b`, m.
    pub lb_m: Option<f64>,
    /// Velocity scale of the regularised Coulomb sign, m/s.
    pub friction_width_mps: Option<f64>,
}

/// `[sim]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimToml {
    /// Sample period `Ts`, s.
    pub ts_s: Option<f64>,
    /// RK4 sub-steps per sample.
    pub substeps: Option<u32>,
    /// One-sample computation delay.
    pub computation_delay: Option<bool>,
}

/// Velocity estimates.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum VelocityFilterKind {
    /// Backward difference, then a first-order low-pass at `velocity_cutoff_hz`.
    FirstOrder,
    /// The raw backward difference.
    Difference,
}

/// `[sensors]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsToml {
    /// Read the true state (no quantization, noise, filter).
    pub ideal: Option<bool>,
    /// Encoder resolution, m (0 = no quantization).
    pub resolution_m: Option<f64>,
    /// Gaussian position noise, m.
    pub noise_std_m: Option<f64>,
    /// Noise seed.
    pub noise_seed: Option<u64>,
    /// Velocity estimate.
    pub velocity_filter: Option<VelocityFilterKind>,
    /// Low-pass cut-off of the velocity estimate, Hz.
    pub velocity_cutoff_hz: Option<f64>,
}

/// `[actuators]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorsToml {
    /// Saturation of each motor's force, N.
    #[serde(default, deserialize_with = "exact")]
    pub peak_force_n: Option<[f64; 2]>,
    /// Continuous rating of each motor, N (reported only).
    #[serde(default, deserialize_with = "exact")]
    pub continuous_force_n: Option<[f64; 2]>,
}

/// Which controller drives the motors.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Independent PD per motor.
    Pd,
    /// Cross-coupled control.
    Ccc,
    /// Master-slave PD.
    MasterSlave,
    /// Robust synchronous control (ARSCR without adaptation).
    Rscr,
    /// Adaptive robust synchronous control (the paper's controller).
    #[default]
    Arscr,
    /// No controller: given force profiles (identification experiments).
    OpenLoop,
    /// LQG with feedforward (not from the paper; `[controller.lqg]`).
    Lqg,
}

impl ControllerKind {
    /// All kinds, in table order.
    pub const ALL: [Self; 7] = [
        Self::Pd,
        Self::Ccc,
        Self::MasterSlave,
        Self::Rscr,
        Self::Arscr,
        Self::OpenLoop,
        Self::Lqg,
    ];

    /// The key used in the file (`"master_slave"`).
    pub fn key(self) -> &'static str {
        match self {
            Self::Pd => "pd",
            Self::Ccc => "ccc",
            Self::MasterSlave => "master_slave",
            Self::Rscr => "rscr",
            Self::Arscr => "arscr",
            Self::OpenLoop => "open_loop",
            Self::Lqg => "lqg",
        }
    }

    /// The kind a controller's `Controller::name` stands for (`"ARSCR"`, `"master-slave"`,
    /// `"open-loop"`), as logs' metadata carry it; case and `-`/`_`/space are ignored.
    pub fn from_name(name: &str) -> Option<Self> {
        let n: String = name
            .trim()
            .chars()
            .map(|c| match c {
                '-' | ' ' => '_',
                c => c.to_ascii_lowercase(),
            })
            .collect();
        Self::ALL.into_iter().find(|k| k.key() == n)
    }

    /// Display name (`"Master-slave"`).
    pub fn label(self) -> &'static str {
        match self {
            Self::Pd => "PD",
            Self::Ccc => "CCC",
            Self::MasterSlave => "Master-slave",
            Self::Rscr => "RSCR",
            Self::Arscr => "ARSCR",
            Self::OpenLoop => "Open loop",
            Self::Lqg => "LQG",
        }
    }
}

/// Gain presets of the controllers.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GainPreset {
    /// The project's reading of Section 4.2 for the simulated bench: PD/CCC gains in N/mm,
    /// `ArscrParams::bench` for RSCR/ARSCR (see `docs/CONTROLLERS.md`).
    #[default]
    Bench,
    /// Every printed number taken literally in SI.
    PaperAsPrinted,
}

/// `[controller]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerToml {
    /// The controller used.
    pub kind: Option<ControllerKind>,
    /// Gain preset the tables below override.
    pub preset: Option<GainPreset>,
    /// `[controller.pd]`.
    pub pd: Option<PdToml>,
    /// `[controller.ccc]`.
    pub ccc: Option<CccToml>,
    /// `[controller.master_slave]`.
    pub master_slave: Option<PdToml>,
    /// `[controller.rscr]`.
    pub rscr: Option<RscrToml>,
    /// `[controller.arscr]`.
    pub arscr: Option<ArscrToml>,
    /// `[controller.open_loop]`.
    pub open_loop: Option<OpenLoopToml>,
    /// `[controller.lqg]`.
    pub lqg: Option<super::estimation::LqgToml>,
    /// `[controller.guard]`: measurement plausibility guard of the selected controller
    /// (not used by `open_loop`).
    pub guard: Option<GuardToml>,
}

/// `[controller.guard]`: thresholds of the measurement plausibility guard
/// (`gantry_core::control::GuardParams`); every field overrides its default.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardToml {
    /// Largest plausible `|x_i|` and `|h|`, m. Default 10. Range: > 0.
    pub max_abs_position_m: Option<f64>,
    /// Largest plausible skew `|x1 − x2|`, m. Default 0.01. Range: > 0.
    pub max_skew_m: Option<f64>,
    /// Largest plausible `|ẋ_i|` and `|ḣ|`, m/s. Default 10. Range: > 0.
    pub max_speed_mps: Option<f64>,
    /// Largest plausible motor acceleration for the jump test, m/s². Default 500. Range: > 0.
    pub max_accel_mps2: Option<f64>,
    /// Extra allowance of the jump test, m. Default 1e-5. Range: > 0.
    pub jump_tolerance_m: Option<f64>,
    /// Consecutive rejected samples during which the last good command is held before the
    /// command drops to zero. Default 2. Range: 0..=4294967295.
    pub hold_samples: Option<u32>,
}

/// PD (and master-slave) gains.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdToml {
    /// `(kP1, kP2)`, N/m.
    #[serde(default, deserialize_with = "exact")]
    pub kp_n_per_m: Option<[f64; 2]>,
    /// `(kD1, kD2)`, N·s/m.
    #[serde(default, deserialize_with = "exact")]
    pub kd_n_s_per_m: Option<[f64; 2]>,
}

/// CCC gains.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CccToml {
    /// `K_P`, N/m.
    #[serde(default, deserialize_with = "exact")]
    pub kp_n_per_m: Option<[f64; 2]>,
    /// `K_I`, N/(m·s).
    #[serde(default, deserialize_with = "exact")]
    pub ki_n_per_m_s: Option<[f64; 2]>,
    /// `K_D`, N·s/m.
    #[serde(default, deserialize_with = "exact")]
    pub kd_n_s_per_m: Option<[f64; 2]>,
    /// Synchronous coefficient `β`.
    pub beta: Option<f64>,
}

/// RSCR parameters (ARSCR's without the adaptation).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RscrToml {
    /// `K1`, 1/s.
    #[serde(default, deserialize_with = "exact")]
    pub k1_per_s: Option<[f64; 2]>,
    /// `K2`, (N·s/m, N·m·s/rad).
    #[serde(default, deserialize_with = "exact")]
    pub k2: Option<[f64; 2]>,
    /// Lower bounds `ξmin` (enter `h_i` through `‖ξmax − ξmin‖`).
    #[serde(default, deserialize_with = "exact")]
    pub xi_min: Option<[f64; 9]>,
    /// Upper bounds `ξmax`.
    #[serde(default, deserialize_with = "exact")]
    pub xi_max: Option<[f64; 9]>,
    /// The constant estimate `ξ0`.
    #[serde(default, deserialize_with = "exact")]
    pub xi0: Option<[f64; 9]>,
    /// `ε`, W.
    pub epsilon_w: Option<f64>,
    /// `δ_d`, (N, N·m).
    #[serde(default, deserialize_with = "exact")]
    pub delta_d: Option<[f64; 2]>,
    /// Discrete-time loop-gain cap `κ`.
    pub loop_gain_cap: Option<f64>,
    /// Coulomb sign width of the regressor, m/s.
    pub sign_width_mps: Option<f64>,
    /// Motor distance the controller assumes, m (default: the plant's `lb_m`).
    pub lb_m: Option<f64>,
}

/// ARSCR parameters.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArscrToml {
    /// `K1`, 1/s.
    #[serde(default, deserialize_with = "exact")]
    pub k1_per_s: Option<[f64; 2]>,
    /// `K2`, (N·s/m, N·m·s/rad).
    #[serde(default, deserialize_with = "exact")]
    pub k2: Option<[f64; 2]>,
    /// Adaptation rates `Γ` (diagonal).
    #[serde(default, deserialize_with = "exact")]
    pub gamma: Option<[f64; 9]>,
    /// Lower bounds `ξmin`.
    #[serde(default, deserialize_with = "exact")]
    pub xi_min: Option<[f64; 9]>,
    /// Upper bounds `ξmax`.
    #[serde(default, deserialize_with = "exact")]
    pub xi_max: Option<[f64; 9]>,
    /// Initial estimate `ξ0`.
    #[serde(default, deserialize_with = "exact")]
    pub xi0: Option<[f64; 9]>,
    /// `ε`, W.
    pub epsilon_w: Option<f64>,
    /// `δ_d`, (N, N·m).
    #[serde(default, deserialize_with = "exact")]
    pub delta_d: Option<[f64; 2]>,
    /// Discrete-time loop-gain cap `κ`.
    pub loop_gain_cap: Option<f64>,
    /// Coulomb sign width of the regressor, m/s.
    pub sign_width_mps: Option<f64>,
    /// Motor distance the controller assumes, m (default: the plant's `lb_m`).
    pub lb_m: Option<f64>,
    /// Freeze the adaptation while a command saturates.
    pub freeze_adaptation_when_saturated: Option<bool>,
}

/// `[controller.open_loop]`: one force profile per motor, or a CSV table.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopToml {
    /// Force on motor 1.
    pub motor1: Option<ProfileToml>,
    /// Force on motor 2.
    pub motor2: Option<ProfileToml>,
    /// A CSV file `t,u1,u2` (s, N, N), relative to the scenario file; replaces the profiles.
    pub table_csv: Option<String>,
}

/// Kinds of force profiles.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProfileKind {
    /// No force.
    None,
    /// Constant `force_n`.
    Constant,
    /// `before_n` until `t_s`, then `after_n`.
    Step,
    /// `offset_n + amplitude_n·sin(2π·frequency_hz·t + phase_rad)`.
    Sine,
    /// Linear chirp from `f0_hz` to `f1_hz` over `duration_s` starting at `start_s`.
    Chirp,
    /// Low-passed Gaussian noise (disturbances only).
    Random,
}

/// A force profile (open-loop forces, disturbances, end-effector force). Which fields apply
/// depends on `kind`; a field of another kind is an error.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileToml {
    /// The profile's shape.
    pub kind: Option<ProfileKind>,
    /// Constant force, N.
    pub force_n: Option<f64>,
    /// Step time, s.
    pub t_s: Option<f64>,
    /// Force before the step, N.
    pub before_n: Option<f64>,
    /// Force after the step, N.
    pub after_n: Option<f64>,
    /// Sine/chirp amplitude, N.
    pub amplitude_n: Option<f64>,
    /// Sine frequency, Hz.
    pub frequency_hz: Option<f64>,
    /// Sine phase, rad.
    pub phase_rad: Option<f64>,
    /// Sine offset, N.
    pub offset_n: Option<f64>,
    /// Chirp start frequency, Hz.
    pub f0_hz: Option<f64>,
    /// Chirp end frequency, Hz.
    pub f1_hz: Option<f64>,
    /// Chirp start time, s.
    pub start_s: Option<f64>,
    /// Chirp duration, s.
    pub duration_s: Option<f64>,
    /// Random: standard deviation, N.
    pub std_n: Option<f64>,
    /// Random: shaping-filter bandwidth, Hz.
    pub bandwidth_hz: Option<f64>,
    /// Random: seed.
    pub seed: Option<u64>,
}

/// Kinds of trajectories (reference and prescribed end-effector motion).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryKind {
    /// The paper's `S1 = 0.2·sin(πt)(1 − e^(−t²/2))` m.
    S1,
    /// The paper's `S2 = 0.04·sin(4πt)(1 − e^(−t²/2))` m.
    S2,
    /// A ramped sinusoid.
    Sine,
    /// A constant position.
    Constant,
    /// A jerk-limited point-to-point move.
    PointToPoint,
}

/// `[reference]`: a trajectory. Which fields apply depends on `kind`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryToml {
    /// The trajectory's shape. Default `s1`.
    pub kind: Option<TrajectoryKind>,
    /// Sine amplitude, m.
    pub amplitude_m: Option<f64>,
    /// Sine frequency, Hz.
    pub frequency_hz: Option<f64>,
    /// Sine phase, rad.
    pub phase_rad: Option<f64>,
    /// Sine fade-in time constant, s.
    pub ramp_s: Option<f64>,
    /// Sine offset, m.
    pub offset_m: Option<f64>,
    /// Constant position, m.
    pub position_m: Option<f64>,
    /// Point-to-point: start position, m.
    pub start_m: Option<f64>,
    /// Point-to-point: signed distance, m.
    pub distance_m: Option<f64>,
    /// Point-to-point: start time, s.
    pub start_time_s: Option<f64>,
    /// Point-to-point: velocity limit, m/s.
    pub v_max_mps: Option<f64>,
    /// Point-to-point: acceleration limit, m/s².
    pub a_max_mps2: Option<f64>,
    /// Point-to-point: jerk limit, m/s³.
    pub j_max_mps3: Option<f64>,
}

/// Kinds of end-effector motion.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EndEffectorKind {
    /// Held at `position_m` by an ideal Y axis.
    Constant,
    /// Prescribed ramped sinusoid `h(t)`.
    Sine,
    /// Prescribed jerk-limited move `h(t)`.
    PointToPoint,
    /// Driven by a force along the beam (`[end_effector.force]`), starting at `initial.h_m`.
    Force,
}

/// `[end_effector]`.
// Repeats `TrajectoryToml`'s fields: serde's `flatten` cannot be combined with
// `deny_unknown_fields`, and a misspelled key must stay an error.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndEffectorToml {
    /// The motion's kind. Default `constant`.
    pub kind: Option<EndEffectorKind>,
    /// Sine amplitude, m.
    pub amplitude_m: Option<f64>,
    /// Sine frequency, Hz.
    pub frequency_hz: Option<f64>,
    /// Sine phase, rad.
    pub phase_rad: Option<f64>,
    /// Sine fade-in time constant, s.
    pub ramp_s: Option<f64>,
    /// Sine offset, m.
    pub offset_m: Option<f64>,
    /// Constant position, m.
    pub position_m: Option<f64>,
    /// Point-to-point: start position, m.
    pub start_m: Option<f64>,
    /// Point-to-point: signed distance, m.
    pub distance_m: Option<f64>,
    /// Point-to-point: start time, s.
    pub start_time_s: Option<f64>,
    /// Point-to-point: velocity limit, m/s.
    pub v_max_mps: Option<f64>,
    /// Point-to-point: acceleration limit, m/s².
    pub a_max_mps2: Option<f64>,
    /// Point-to-point: jerk limit, m/s³.
    pub j_max_mps3: Option<f64>,
    /// The force profile for `kind = "force"`.
    pub force: Option<ProfileToml>,
}

/// `[disturbance]`: one profile per motor.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceToml {
    /// Disturbance force `d1` on motor 1 (enters as `F1 = u1 − f1 − d1`).
    pub motor1: Option<ProfileToml>,
    /// Disturbance force `d2` on motor 2.
    pub motor2: Option<ProfileToml>,
}

/// `[initial]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialToml {
    /// Beam midpoint position, m.
    pub x_m: Option<f64>,
    /// Skew `x2 − x1`, m.
    pub skew_m: Option<f64>,
    /// Beam midpoint velocity, m/s.
    pub xd_mps: Option<f64>,
    /// Skew rate `ẋ2 − ẋ1`, m/s.
    pub skew_rate_mps: Option<f64>,
    /// End-effector offset, m (force-driven end-effector only).
    pub h_m: Option<f64>,
    /// End-effector velocity, m/s (force-driven end-effector only).
    pub hd_mps: Option<f64>,
}

/// `[sanity]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SanityToml {
    /// Max `|x1|`, `|x2|`, m.
    pub max_abs_position_m: Option<f64>,
    /// Max `|ẋ1|`, `|ẋ2|`, m/s.
    pub max_abs_velocity_mps: Option<f64>,
    /// Max `|x2 − x1|`, m.
    pub max_abs_skew_m: Option<f64>,
    /// Max `|h|`, m.
    pub max_abs_h_m: Option<f64>,
}

/// `[output]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputToml {
    /// Steady-state window `[t0, t1]` of the metrics, s. Default: the second half of the run.
    #[serde(default, deserialize_with = "exact")]
    pub steady_window_s: Option<[f64; 2]>,
    /// Write the per-sample CSV log.
    pub csv: Option<bool>,
    /// Write every N-th sample to the CSV log (1 = all).
    pub csv_every: Option<u32>,
    /// Write figures (SVG and PNG).
    pub figures: Option<bool>,
    /// Write the HTML report.
    pub report: Option<bool>,
}
