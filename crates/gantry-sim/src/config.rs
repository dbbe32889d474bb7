//! The simulator's configuration: SI fields, documented defaults, `validate()`.

use gantry_core::trajectory::Trajectory;
use gantry_core::{ForceLimits, PlantParams};

use crate::error::ConfigError;
use crate::profile::{Disturbance, ForceProfile};
use crate::truth::TruthConfig;

/// Default sample period `Ts`, s: the paper's 0.5 ms (Section 4.1).
pub const DEFAULT_TS_S: f64 = 5e-4;

/// Default number of RK4 sub-steps per sample.
///
/// Chosen by the convergence study of `tests/convergence.rs`: 20 s runs on the paper's bench
/// with the paper's PD, `h = 0.1 m`, ideal sensors; max over the run of
/// `max(|x1 − x1_ref|, |x2 − x2_ref|)` against a 200-sub-step run:
///
/// | sub-steps | S1        | S2        |
/// |-----------|-----------|-----------|
/// | 1         | 2.8e-9 m  | 2.2e-8 m  |
/// | 2         | 1.2e-10 m | 6.1e-10 m |
/// | 4         | 6.0e-12 m | 2.1e-11 m |
///
/// Two is the smallest count within 10 nm on both, with a margin of 16 on S2. The fastest
/// dynamics in the step are the regularised Coulomb friction at velocity reversals
/// (`A/w ≈ 6.5e4 N·s/m` on ~30 kg, ~2000 1/s).
pub const DEFAULT_SUBSTEPS: u32 = 2;

/// Default encoder resolution, m: the bench's 1 µm SIKO encoders (Section 4.1).
pub const DEFAULT_RESOLUTION_M: f64 = 1e-6;

/// Default cut-off of the first-order velocity low-pass, Hz.
///
/// A one-count change of the 1 µm encoder over 0.5 ms moves the backward difference by
/// 2 mm/s, i.e. 60 N of derivative action with the paper's `kD = 3e4 N·s/m`: the raw
/// difference makes the force chatter. A low-pass removes chatter but adds phase lag at the
/// derivative loop's cross-over, `kD/m ≈ 900 rad/s ≈ 140 Hz`, which the faster controllers
/// need. Measured with the paper's PD over 5–20 s (RMS of the sample-to-sample change of u1;
/// RMS e_s on S1 / S2):
///
/// | cut-off   | chatter | e_s S1    | e_s S2    |
/// |-----------|---------|-----------|-----------|
/// | none      | 46 N    | 5.20e-5 m | 5.82e-5 m |
/// | 500 Hz    | 32 N    | 5.27e-5 m | 6.23e-5 m |
/// | 300 Hz    | 22 N    | 5.37e-5 m | 6.83e-5 m |
/// | 100 Hz    | 8 N     | 6.10e-5 m | 1.00e-4 m |
///
/// 500 Hz (16° of lag at 140 Hz) cuts the chatter by a third and changes e_s by ≤ 7 %; lower
/// cut-offs start to make the filter, not the controller, what the metrics measure.
pub const DEFAULT_VELOCITY_CUTOFF_HZ: f64 = 500.0;

/// Default end-effector offset along the beam, m: 0.1 m toward motor 2.
///
/// The paper does not give `h(t)`. Off-centre so that the coupling term `mh·h` of the mass
/// matrix is exercised, well inside the ±0.4 m beam of the assumed `L_b = 0.8 m`.
pub const DEFAULT_H_M: f64 = 0.1;

/// The complete description of one simulation run (everything except the controller or the
/// open-loop forces). All fields SI; [`SimConfig::validate`] checks them all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// Plant parameters. Default: the paper's bench ([`PlantParams::paper`]).
    pub plant: PlantParams,
    /// Actuator saturation, applied to every command after the controller. Default
    /// [`ForceLimits::default`] (±4000 N peak).
    pub limits: ForceLimits,
    /// Sample period `Ts` of the controller and the sensors, s. Default [`DEFAULT_TS_S`].
    /// Range: > 0.
    pub ts_s: f64,
    /// RK4 sub-steps per sample. Default [`DEFAULT_SUBSTEPS`]. Range: 1 ..= 10 000.
    pub substeps: u32,
    /// Length of the run, s; the run has `n = round(duration/Ts)` intervals and logs the
    /// `n + 1` samples `t = k·Ts`, `k = 0..=n`. Default 20. Range: ≥ Ts, n ≤ [`MAX_SAMPLES`].
    pub duration_s: f64,
    /// One-sample computation delay: the command computed at `t_k` is applied on
    /// `[t_{k+1}, t_{k+2})` (zero force on the first interval). Default false (the command acts
    /// at once, as in the paper's analysis).
    pub computation_delay: bool,
    /// Position and velocity sensors.
    pub sensors: SensorConfig,
    /// Reference `x_d(t)` of the beam midpoint. Default the paper's S1.
    pub reference: Trajectory,
    /// End-effector motion along the beam. Default prescribed constant [`DEFAULT_H_M`].
    pub end_effector: EndEffectorMotion,
    /// Additive disturbance forces `(d1, d2)` on the motors. Default none.
    pub disturbance: [Disturbance; 2],
    /// Initial state. Default at rest at `x = 0`, no skew.
    pub initial: InitialConditions,
    /// Divergence detection limits.
    pub sanity: SanityLimits,
    /// Truth-plant effects the design model lacks. Default all off ([`TruthConfig::default`]):
    /// the plant is then exactly [`gantry_core::model`].
    pub truth: TruthConfig,
    /// Injected faults, each from its time on ([`crate::faults`]). Default none.
    pub faults: crate::faults::FaultList,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            plant: PlantParams::paper(),
            limits: ForceLimits::default(),
            ts_s: DEFAULT_TS_S,
            substeps: DEFAULT_SUBSTEPS,
            duration_s: 20.0,
            computation_delay: false,
            sensors: SensorConfig::default(),
            reference: Trajectory::S1,
            end_effector: EndEffectorMotion::default(),
            disturbance: [Disturbance::None; 2],
            initial: InitialConditions::default(),
            sanity: SanityLimits::default(),
            truth: TruthConfig::default(),
            faults: crate::faults::FaultList::none(),
        }
    }
}

/// Standard deviation of the encoders' white noise in [`SimConfig::realistic`], m (0.1 µm:
/// the interpolator's electrical noise, a tenth of a count).
pub const REALISTIC_NOISE_STD_M: f64 = 1e-7;

impl SimConfig {
    /// The `realistic` bench: [`SimConfig::default`] with every truth effect on at its default
    /// ([`TruthConfig::realistic`]), the one-sample computation delay on and
    /// [`REALISTIC_NOISE_STD_M`] of encoder noise (seed 0).
    pub fn realistic() -> Self {
        let mut c = Self {
            truth: TruthConfig::realistic(),
            computation_delay: true,
            ..Self::default()
        };
        c.sensors.noise_std_m = REALISTIC_NOISE_STD_M;
        c
    }
}

/// How the end-effector moves along the beam.
// Kept `Copy` like the rest of the config; the size difference does not matter here.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndEffectorMotion {
    /// An ideal Y axis imposes `h(t)` (m) with its exact derivatives: the paper's assumption.
    Prescribed(Trajectory),
    /// The end-effector is driven by a force along the beam, N; it starts at
    /// [`InitialConditions::h_m`], [`InitialConditions::hd_mps`].
    Force(ForceProfile),
}

impl Default for EndEffectorMotion {
    fn default() -> Self {
        Self::Prescribed(Trajectory::Constant {
            position_m: DEFAULT_H_M,
        })
    }
}

/// The motors' position sensors and the velocity estimate the controller gets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorConfig {
    /// Read the true motor positions and velocities (no quantization, noise or filter), for
    /// verification. Default false.
    pub ideal: bool,
    /// Encoder resolution, m; positions are rounded to the nearest multiple. 0 disables
    /// quantization. Default [`DEFAULT_RESOLUTION_M`]. Range: ≥ 0.
    pub resolution_m: f64,
    /// Standard deviation of Gaussian position noise added before quantization, m. Default 0.
    /// Range: ≥ 0.
    pub noise_std_m: f64,
    /// Seed of the noise generator (PCG64); equal seeds give identical runs. Default 0.
    pub noise_seed: u64,
    /// Velocity estimate from the measured positions. Default first-order low-pass at
    /// [`DEFAULT_VELOCITY_CUTOFF_HZ`].
    pub velocity: VelocityFilter,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            ideal: false,
            resolution_m: DEFAULT_RESOLUTION_M,
            noise_std_m: 0.0,
            noise_seed: 0,
            velocity: VelocityFilter::FirstOrder {
                cutoff_hz: DEFAULT_VELOCITY_CUTOFF_HZ,
            },
        }
    }
}

impl SensorConfig {
    /// Ideal sensors: the controller sees the true positions and velocities.
    pub fn ideal() -> Self {
        Self {
            ideal: true,
            ..Self::default()
        }
    }
}

/// Velocity estimate: the backward difference `(x_k − x_{k−1})/Ts` of the measured positions
/// (0 at `k = 0`), optionally low-passed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocityFilter {
    /// The raw backward difference.
    Difference,
    /// Backward difference, then a first-order low-pass discretised exactly for a held input:
    /// `v ← v + α(v_fd − v)`, `α = 1 − e^(−2π·f_c·Ts)`.
    FirstOrder {
        /// Cut-off `f_c`, Hz. Range: > 0.
        cutoff_hz: f64,
    },
}

/// Initial state of the plant at `t = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialConditions {
    /// Beam midpoint position `x`, m. Default 0.
    pub x_m: f64,
    /// Initial skew `x2 − x1`, m; `θ0 = skew / L_b`. Default 0.
    pub skew_m: f64,
    /// Beam midpoint velocity `ẋ`, m/s. Default 0.
    pub xd_mps: f64,
    /// Skew rate `ẋ2 − ẋ1`, m/s. Default 0.
    pub skew_rate_mps: f64,
    /// End-effector offset `h`, m; only used with [`EndEffectorMotion::Force`]. Default
    /// [`DEFAULT_H_M`].
    pub h_m: f64,
    /// End-effector velocity `ḣ`, m/s; only used with [`EndEffectorMotion::Force`]. Default 0.
    pub hd_mps: f64,
}

impl Default for InitialConditions {
    fn default() -> Self {
        Self {
            x_m: 0.0,
            skew_m: 0.0,
            xd_mps: 0.0,
            skew_rate_mps: 0.0,
            h_m: DEFAULT_H_M,
            hd_mps: 0.0,
        }
    }
}

/// Limits beyond which a run is declared diverged. Generous on purpose: they catch
/// instability, not bad tracking.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SanityLimits {
    /// Max `|x1|`, `|x2|`, m. Default 5 (several strokes of any bench). Range: > 0.
    pub max_abs_position_m: f64,
    /// Max `|ẋ1|`, `|ẋ2|`, m/s. Default 20 (ten times a fast linear motor). Range: > 0.
    pub max_abs_velocity_mps: f64,
    /// Max `|x2 − x1|`, m. Default 0.02 (θ = 25 mrad on 0.8 m: a real beam's joints fail long
    /// before, and the rigid model means nothing there). Range: > 0.
    pub max_abs_skew_m: f64,
    /// Max `|h|`, m (end-effector driven by force only). Default 5. Range: > 0.
    pub max_abs_h_m: f64,
}

impl Default for SanityLimits {
    fn default() -> Self {
        Self {
            max_abs_position_m: 5.0,
            max_abs_velocity_mps: 20.0,
            max_abs_skew_m: 0.02,
            max_abs_h_m: 5.0,
        }
    }
}

fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, "must be finite"))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, "must be > 0"))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, "must be >= 0"))
    }
}

fn trajectory_ok(field: &str, tr: &Trajectory) -> Result<(), ConfigError> {
    let s = tr.eval(0.0);
    finite(&format!("{field}.pos_m(0)"), s.pos_m)?;
    finite(&format!("{field}.vel_mps(0)"), s.vel_mps)?;
    finite(&format!("{field}.acc_mps2(0)"), s.acc_mps2)
}

/// Largest number of samples a run may have: the log keeps every sample (280 bytes each), so
/// 2·10⁷ samples (10 000 s at 0.5 ms) is about 5.6 GB — beyond that a run would exhaust memory
/// rather than fail cleanly.
pub const MAX_SAMPLES: u64 = 20_000_000;

impl SimConfig {
    /// Number of sample intervals `n = round(duration/Ts)`; the log has `n + 1` rows.
    /// Meaningful after [`SimConfig::validate`].
    pub fn n_intervals(&self) -> u64 {
        let n = (self.duration_s / self.ts_s).round();
        if n.is_finite() && n >= 0.0 {
            n as u64
        } else {
            0
        }
    }

    /// Checks every field; the error names the first offending field (dotted path) and value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.plant
            .validate()
            .map_err(|e| ConfigError::from_param("plant", e))?;
        self.limits
            .validate()
            .map_err(|e| ConfigError::from_param("limits", e))?;
        positive("ts_s", self.ts_s)?;
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(ConfigError::new(
                "substeps",
                f64::from(self.substeps),
                "must be in 1..=10000",
            ));
        }
        positive("duration_s", self.duration_s)?;
        let n = (self.duration_s / self.ts_s).round();
        if n < 1.0 {
            return Err(ConfigError::new(
                "duration_s",
                self.duration_s,
                format!("must be at least one sample period ({} s)", self.ts_s),
            ));
        }
        if n > MAX_SAMPLES as f64 {
            return Err(ConfigError::new(
                "duration_s",
                self.duration_s,
                format!("gives more than {MAX_SAMPLES} samples"),
            ));
        }
        let s = &self.sensors;
        non_negative("sensors.resolution_m", s.resolution_m)?;
        non_negative("sensors.noise_std_m", s.noise_std_m)?;
        if let VelocityFilter::FirstOrder { cutoff_hz } = s.velocity {
            positive("sensors.velocity.cutoff_hz", cutoff_hz)?;
        }
        trajectory_ok("reference", &self.reference)?;
        match &self.end_effector {
            EndEffectorMotion::Prescribed(tr) => trajectory_ok("end_effector", tr)?,
            EndEffectorMotion::Force(p) => p.validate("end_effector")?,
        }
        self.disturbance[0].validate("disturbance[0]")?;
        self.disturbance[1].validate("disturbance[1]")?;
        let ic = &self.initial;
        finite("initial.x_m", ic.x_m)?;
        finite("initial.skew_m", ic.skew_m)?;
        finite("initial.xd_mps", ic.xd_mps)?;
        finite("initial.skew_rate_mps", ic.skew_rate_mps)?;
        finite("initial.h_m", ic.h_m)?;
        finite("initial.hd_mps", ic.hd_mps)?;
        let sl = &self.sanity;
        positive("sanity.max_abs_position_m", sl.max_abs_position_m)?;
        positive("sanity.max_abs_velocity_mps", sl.max_abs_velocity_mps)?;
        positive("sanity.max_abs_skew_m", sl.max_abs_skew_m)?;
        positive("sanity.max_abs_h_m", sl.max_abs_h_m)?;
        if ic.skew_m.abs() > sl.max_abs_skew_m {
            return Err(ConfigError::new(
                "initial.skew_m",
                ic.skew_m,
                format!("exceeds sanity.max_abs_skew_m = {}", sl.max_abs_skew_m),
            ));
        }
        self.truth.validate("truth", self.plant.mh_kg)?;
        self.faults.validate(self.duration_s, self.plant.mh_kg)?;
        Ok(())
    }
}
