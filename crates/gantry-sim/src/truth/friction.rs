//! Truth-plant friction: exact Coulomb with stiction (stick–slip) and a Stribeck curve.
//!
//! Slipping, the friction of motor `i` at velocity `v ≠ 0` is
//! `f = sign(v)·(A + (F_s − A)·exp(−|v/v_s|^δ)) + B·v` (`A`, `B` the plant's Coulomb and
//! viscous levels, `F_s = breakaway_ratio·A`). Sticking (`v = 0`), friction is whatever force
//! keeps the motor at rest, as long as that force does not exceed `F_s`. The simulator keeps a
//! stick flag per motor and locates velocity zero crossings inside each RK4 sub-step
//! (`truth::plant`, private); nothing is smoothed.

use crate::error::ConfigError;

/// Which friction law the truth plant uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum FrictionModel {
    /// The control-design law `B·v + A·tanh(v/w)` of [`gantry_core::model::friction_n`]
    /// (today's plant). Default.
    #[default]
    Smooth,
    /// Stiction, exact Coulomb and a Stribeck curve, with located stick–slip events.
    Stiction(StictionParams),
}

/// Parameters of the stick–slip friction law; Coulomb `A_i` and viscous `B_i` levels come from
/// the plant parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StictionParams {
    /// Breakaway (static) force as a multiple of the Coulomb level, `F_s = ratio·A`.
    /// Default [`DEFAULT_BREAKAWAY_RATIO`]. Range: ≥ 1.
    pub breakaway_ratio: f64,
    /// Stribeck velocity `v_s`, m/s. Default [`DEFAULT_STRIBECK_VELOCITY_MPS`]. Range: > 0.
    pub stribeck_velocity_mps: f64,
    /// Stribeck exponent `δ`. Default 2 (Gaussian). Range: [0.5, 4].
    pub stribeck_exponent: f64,
}

/// Default `F_s/A`: 1.3, the middle of the 1.2–1.5 static-to-kinetic ratio of preloaded
/// profile-rail guides.
pub const DEFAULT_BREAKAWAY_RATIO: f64 = 1.3;

/// Default Stribeck velocity: 2 mm/s, inside the 0.1–10 mm/s range reported for rolling guides.
pub const DEFAULT_STRIBECK_VELOCITY_MPS: f64 = 2e-3;

impl Default for StictionParams {
    fn default() -> Self {
        Self {
            breakaway_ratio: DEFAULT_BREAKAWAY_RATIO,
            stribeck_velocity_mps: DEFAULT_STRIBECK_VELOCITY_MPS,
            stribeck_exponent: 2.0,
        }
    }
}

impl StictionParams {
    /// Checks every field; `field` is the dotted path of this struct.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        let r = self.breakaway_ratio;
        if !r.is_finite() || r < 1.0 {
            return Err(ConfigError::new(
                format!("{field}.breakaway_ratio"),
                r,
                "must be finite and >= 1",
            ));
        }
        let v = self.stribeck_velocity_mps;
        if !v.is_finite() || v <= 0.0 {
            return Err(ConfigError::new(
                format!("{field}.stribeck_velocity_mps"),
                v,
                "must be finite and > 0",
            ));
        }
        let d = self.stribeck_exponent;
        if !(0.5..=4.0).contains(&d) {
            return Err(ConfigError::new(
                format!("{field}.stribeck_exponent"),
                d,
                "must be in [0.5, 4]",
            ));
        }
        Ok(())
    }

    /// Breakaway force `F_s` for a Coulomb level `coulomb_n` (N).
    #[inline]
    pub fn breakaway_n(&self, coulomb_n: f64) -> f64 {
        self.breakaway_ratio * coulomb_n
    }

    /// The Stribeck curve's magnitude `A + (F_s − A)·exp(−|v/v_s|^δ)` at speed `|v|`, N
    /// (without the viscous term). Equals `F_s` at rest and tends to `A` at speed.
    #[inline]
    pub fn stribeck_n(&self, coulomb_n: f64, speed_mps: f64) -> f64 {
        let r = (speed_mps / self.stribeck_velocity_mps).abs();
        let p = if self.stribeck_exponent == 2.0 {
            r * r
        } else {
            r.powf(self.stribeck_exponent)
        };
        coulomb_n + (self.breakaway_n(coulomb_n) - coulomb_n) * (-p).exp()
    }

    /// Slip friction force, N, for a motor moving in direction `dir` (±1) at velocity `v_mps`:
    /// `dir·stribeck(|v|) + B·v`. `dir` is the motion's sign, kept across `v = 0` until a
    /// located event changes it.
    #[inline]
    pub fn slip_n(&self, coulomb_n: f64, viscous: f64, dir: f64, v_mps: f64) -> f64 {
        dir * self.stribeck_n(coulomb_n, v_mps) + viscous * v_mps
    }
}
