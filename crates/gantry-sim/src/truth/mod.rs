//! The truth plant: effects the controllers' design model does not contain.
//!
//! [`gantry_core::model`] is what a controller may know (rigid beam, `tanh` Coulomb plus
//! viscous friction, ideal force source). [`TruthConfig`] adds, each switchable and each with
//! its own parameters:
//!
//! - [`friction`]: exact Coulomb with stiction and a Stribeck curve, stick–slip events located;
//! - [`beam_modes`]: the beam's first bending and first torsional mode (modal coordinates);
//! - [`drive`]: force ripple, cogging, current-loop lag, force-constant tolerance;
//! - [`disturbances`]: cable-carrier drag, base vibration, payload change;
//! - [`encoder`]: interpolation error of the scales (noise and quantization are in
//!   [`crate::SensorConfig`]).
//!
//! [`TruthConfig::default`] switches everything off: the simulator then runs today's plant with
//! today's code path, unchanged. [`TruthConfig::realistic`] switches everything on at the
//! defaults documented in `docs/ASSUMPTIONS.md`.

pub mod beam_modes;
pub mod disturbances;
pub mod drive;
pub mod encoder;
pub mod friction;
pub(crate) mod plant;
pub(crate) mod solve;

pub use beam_modes::{mode_shape, BeamMode, BeamModes, BeamSection};
pub use disturbances::{BaseVibration, CableDrag, PayloadChange, TruthDisturbances};
pub use drive::{DriveConfig, Periodic, DEFAULT_MAGNET_PITCH_M};
pub use encoder::Interpolation;
pub use friction::{
    FrictionModel, StictionParams, DEFAULT_BREAKAWAY_RATIO, DEFAULT_STRIBECK_VELOCITY_MPS,
};

use crate::error::ConfigError;

/// Largest `ω·h` (highest beam mode's angular frequency times the RK4 sub-step) the simulator
/// accepts: with beam modes on, the sub-step count is raised to keep `ω_max·h ≤ 0.35`
/// (RK4's phase error per step is `(ωh)⁵/120 ≈ 4·10⁻⁵ rad` there). See
/// [`TruthConfig::substeps_for`].
pub const MAX_MODE_OMEGA_STEP: f64 = 0.35;

/// Every truth-plant effect. Default: all off (today's plant).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthConfig {
    /// Friction law of the plant. Default [`FrictionModel::Smooth`] (the design law).
    pub friction: FrictionModel,
    /// Beam modes. Default off.
    pub beam: BeamModes,
    /// Motors and drives. Default ideal.
    pub drive: DriveConfig,
    /// Disturbances. Default off.
    pub disturbances: TruthDisturbances,
    /// Encoder interpolation error. Default off.
    pub interpolation: Option<Interpolation>,
}

impl TruthConfig {
    /// Every effect on at its documented default (`docs/ASSUMPTIONS.md`).
    pub fn realistic() -> Self {
        Self {
            friction: FrictionModel::Stiction(StictionParams::default()),
            beam: BeamModes::derived(),
            drive: DriveConfig::realistic(),
            disturbances: TruthDisturbances::realistic(),
            interpolation: Some(Interpolation::realistic()),
        }
    }

    /// True when every effect is off: the simulator runs the design model's plant.
    pub fn is_off(&self) -> bool {
        self.friction == FrictionModel::Smooth
            && self.beam.is_off()
            && self.drive.is_off()
            && self.disturbances.is_off()
            && self.interpolation.is_none()
    }

    /// Checks every field; `field` is the dotted path of this struct, `mh_kg` the plant's
    /// end-effector mass.
    pub fn validate(&self, field: &str, mh_kg: f64) -> Result<(), ConfigError> {
        if let FrictionModel::Stiction(s) = &self.friction {
            s.validate(&format!("{field}.friction"))?;
        }
        self.beam.validate(&format!("{field}.beam"))?;
        self.drive.validate(&format!("{field}.drive"))?;
        self.disturbances
            .validate(&format!("{field}.disturbances"), mh_kg)?;
        if let Some(i) = &self.interpolation {
            i.validate(&format!("{field}.interpolation"))?;
        }
        Ok(())
    }

    /// RK4 sub-steps per sample the simulator uses with this truth plant: `requested`, raised
    /// so that the highest beam mode, with the end-effector (`mh_kg`) at its initial offset
    /// `h_m` on a beam of `lb_m`, has `ω·Ts/substeps ≤` [`MAX_MODE_OMEGA_STEP`].
    pub fn substeps_for(&self, requested: u32, ts_s: f64, mh_kg: f64, h_m: f64, lb_m: f64) -> u32 {
        let mut w_max = 0.0f64;
        for m in self.beam.modes().into_iter().flatten() {
            w_max = w_max.max(2.0 * std::f64::consts::PI * m.frequency_hz(mh_kg, h_m, lb_m));
        }
        let need = (w_max * ts_s / MAX_MODE_OMEGA_STEP).ceil();
        if need.is_finite() && need > f64::from(requested) {
            need.min(10_000.0) as u32
        } else {
            requested
        }
    }
}

/// Checks a position-periodic term's `period_m` (finite, > 0) and its two phases (finite);
/// shared by ripple, cogging and the encoder interpolation error.
pub(crate) fn check_period_and_phases(
    field: &str,
    period_m: f64,
    phase_rad: &[f64; 2],
) -> Result<(), crate::ConfigError> {
    if !period_m.is_finite() || period_m <= 0.0 {
        return Err(crate::ConfigError::new(
            format!("{field}.period_m"),
            period_m,
            "must be finite and > 0",
        ));
    }
    for (k, ph) in phase_rad.iter().enumerate() {
        if !ph.is_finite() {
            return Err(crate::ConfigError::new(
                format!("{field}.phase_rad[{k}]"),
                *ph,
                "must be finite",
            ));
        }
    }
    Ok(())
}
