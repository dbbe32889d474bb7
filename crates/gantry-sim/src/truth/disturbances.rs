//! Disturbances of the truth plant: cable-carrier drag depending on position, base (floor)
//! vibration as a seeded band-limited random acceleration, and a payload change at a time.

use crate::error::ConfigError;

/// Truth-plant disturbances. Default: all off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthDisturbances {
    /// Drag of the cable carrier, on motor 1 (the side that carries it). Default off.
    pub cable: Option<CableDrag>,
    /// Base vibration along x. Default off.
    pub base: Option<BaseVibration>,
    /// Payload change of the end-effector. Default off.
    pub payload: Option<PayloadChange>,
}

/// Cable-carrier drag on motor 1: `d = offset + stiffness·x1`, N (a bending chain pulls
/// toward its fixed end; the force grows with the unrolled length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableDrag {
    /// Drag at `x1 = 0`, N. Range: finite.
    pub offset_n: f64,
    /// Change of the drag per metre of travel, N/m. Range: finite.
    pub stiffness_n_per_m: f64,
}

impl CableDrag {
    /// Drag force on motor 1 at position `x1_m`, N (enters like the disturbance `d1`).
    #[inline]
    pub fn at(&self, x1_m: f64) -> f64 {
        self.offset_n + self.stiffness_n_per_m * x1_m
    }
}

/// Base vibration: the frame's acceleration along x, Gaussian, first-order low-passed,
/// generated at the sample rate and held (like [`crate::Disturbance::Random`]). It acts on every
/// body as the inertial force `−m·a_base`; the encoders measure relative to the base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseVibration {
    /// Standard deviation of the acceleration, m/s². Range: ≥ 0.
    pub std_mps2: f64,
    /// Cut-off of the shaping filter, Hz. Range: > 0.
    pub bandwidth_hz: f64,
    /// Seed of the generator (PCG64).
    pub seed: u64,
}

/// The end-effector's mass changes by `delta_kg` at `t_s` (a part is picked up or put down),
/// from the first sample at or after `t_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadChange {
    /// Time of the change, s. Range: ≥ 0.
    pub t_s: f64,
    /// Mass added to the end-effector, kg; negative removes mass. Range: `mh + delta > 0`.
    pub delta_kg: f64,
}

impl TruthDisturbances {
    /// The realistic defaults (see `docs/ASSUMPTIONS.md`).
    pub fn realistic() -> Self {
        Self {
            cable: Some(CableDrag {
                offset_n: 8.0,
                stiffness_n_per_m: 40.0,
            }),
            base: Some(BaseVibration {
                std_mps2: 0.02,
                bandwidth_hz: 50.0,
                seed: 7,
            }),
            payload: Some(PayloadChange {
                t_s: 12.0,
                delta_kg: 0.5,
            }),
        }
    }

    /// True when every disturbance is off.
    pub fn is_off(&self) -> bool {
        self.cable.is_none() && self.base.is_none() && self.payload.is_none()
    }

    /// Checks every field; `field` is the dotted path of this struct; `mh_kg` is the plant's
    /// end-effector mass.
    pub fn validate(&self, field: &str, mh_kg: f64) -> Result<(), ConfigError> {
        if let Some(c) = &self.cable {
            fin(&format!("{field}.cable.offset_n"), c.offset_n)?;
            fin(
                &format!("{field}.cable.stiffness_n_per_m"),
                c.stiffness_n_per_m,
            )?;
        }
        if let Some(b) = &self.base {
            let s = b.std_mps2;
            if !s.is_finite() || s < 0.0 {
                return Err(ConfigError::new(
                    format!("{field}.base.std_mps2"),
                    s,
                    "must be finite and >= 0",
                ));
            }
            let f = b.bandwidth_hz;
            if !f.is_finite() || f <= 0.0 {
                return Err(ConfigError::new(
                    format!("{field}.base.bandwidth_hz"),
                    f,
                    "must be finite and > 0",
                ));
            }
        }
        if let Some(p) = &self.payload {
            if !p.t_s.is_finite() || p.t_s < 0.0 {
                return Err(ConfigError::new(
                    format!("{field}.payload.t_s"),
                    p.t_s,
                    "must be finite and >= 0",
                ));
            }
            fin(&format!("{field}.payload.delta_kg"), p.delta_kg)?;
            if mh_kg + p.delta_kg <= 0.0 {
                return Err(ConfigError::new(
                    format!("{field}.payload.delta_kg"),
                    p.delta_kg,
                    format!("leaves the end-effector without mass (mh = {mh_kg} kg)"),
                ));
            }
        }
        Ok(())
    }
}

fn fin(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(field, v, "must be finite"))
    }
}
