//! Encoder errors beyond quantization: the interpolation (sub-divisional) error, periodic in
//! the scale's signal period. (White noise is [`crate::SensorConfig::noise_std_m`].)

use std::f64::consts::PI;

use crate::error::ConfigError;

/// Sub-divisional error of an interpolated incremental scale: the reading is
/// `x + a·sin(2π·x/P + ϕ_i)` before noise and quantization.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpolation {
    /// Amplitude `a`, m. Range: ≥ 0.
    pub amplitude_m: f64,
    /// Signal period `P` of the scale, m. Range: > 0.
    pub period_m: f64,
    /// Phases `(ϕ1, ϕ2)` of the two heads, rad.
    pub phase_rad: [f64; 2],
}

impl Interpolation {
    /// The realistic default: ±0.3 µm at a 1 mm magnetic pole pitch.
    pub fn realistic() -> Self {
        Self {
            amplitude_m: 0.3e-6,
            period_m: 1e-3,
            phase_rad: [0.0, 1.9],
        }
    }

    /// Error added to the reading of head `i` at position `x_m`, m.
    #[inline]
    pub fn error_m(&self, i: usize, x_m: f64) -> f64 {
        let ph = if i == 0 {
            self.phase_rad[0]
        } else {
            self.phase_rad[1]
        };
        self.amplitude_m * (2.0 * PI * x_m / self.period_m + ph).sin()
    }

    /// Checks every field; `field` is the dotted path of this struct.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        let a = self.amplitude_m;
        if !a.is_finite() || a < 0.0 {
            return Err(ConfigError::new(
                format!("{field}.amplitude_m"),
                a,
                "must be finite and >= 0",
            ));
        }
        super::check_period_and_phases(field, self.period_m, &self.phase_rad)
    }
}
