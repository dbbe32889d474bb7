//! Motors and drives: force ripple and cogging periodic in position, the current loop as a
//! first-order lag, and the force constants' tolerance between the two motors.
//!
//! Force of motor `i` on the carriage:
//! `F_i = (1 + κ_i)·F_lag,i·(1 + r·sin(2π·x_i/p_r + ϕ_i)) + c·sin(2π·x_i/p_c + ψ_i)`, where
//! `F_lag` follows the held command through `τ·Ḟ = u − F` (solved exactly over each sample,
//! the command being held), `κ = (+tol, −tol)`.

use std::f64::consts::PI;

use crate::error::ConfigError;

/// Motor and drive effects. Default: all off (ideal force source).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveConfig {
    /// Force ripple proportional to the force, periodic in position. Default off.
    pub ripple: Option<Periodic>,
    /// Cogging (detent) force, periodic in position, independent of the current. Default off.
    pub cogging: Option<Periodic>,
    /// Current-loop bandwidth, Hz: the force follows the command with a first-order lag of time
    /// constant `1/(2π·f)`. Default off (`None`: instantaneous). Range: > 0.
    pub current_bandwidth_hz: Option<f64>,
    /// Force-constant tolerance `tol`: motor 1 gives `(1 + tol)` and motor 2 `(1 − tol)` times
    /// the commanded force. Default 0. Range: (−0.5, 0.5).
    pub force_constant_tolerance: f64,
}

/// A position-periodic force term, identical on both motors except for the phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periodic {
    /// Amplitude: a fraction of the force for ripple (dimensionless), N for cogging.
    /// Range: ≥ 0 (ripple < 1).
    pub amplitude: f64,
    /// Spatial period, m. Range: > 0.
    pub period_m: f64,
    /// Phases `(ϕ1, ϕ2)` of the two motors, rad.
    pub phase_rad: [f64; 2],
}

impl Periodic {
    /// The periodic factor `amplitude·sin(2π·x/period + phase_i)` at position `x_m` of motor `i`.
    #[inline]
    pub fn at(&self, i: usize, x_m: f64) -> f64 {
        let ph = if i == 0 {
            self.phase_rad[0]
        } else {
            self.phase_rad[1]
        };
        self.amplitude * (2.0 * PI * x_m / self.period_m + ph).sin()
    }

    fn validate(&self, field: &str, max_amplitude: f64) -> Result<(), ConfigError> {
        let a = self.amplitude;
        if !a.is_finite() || a < 0.0 || a >= max_amplitude {
            return Err(ConfigError::new(
                format!("{field}.amplitude"),
                a,
                format!("must be in [0, {max_amplitude})"),
            ));
        }
        super::check_period_and_phases(field, self.period_m, &self.phase_rad)
    }
}

/// Magnet pole pitch assumed for the IC44-075's track, m (32 mm N–N).
pub const DEFAULT_MAGNET_PITCH_M: f64 = 0.032;

impl DriveConfig {
    /// The realistic defaults (see `docs/ASSUMPTIONS.md`): 1.5 % ripple at half the magnet
    /// pitch, 12 N cogging at a sixth of it, 1 kHz current loop, ±3 % force constants.
    pub fn realistic() -> Self {
        Self {
            ripple: Some(Periodic {
                amplitude: 0.015,
                period_m: DEFAULT_MAGNET_PITCH_M / 2.0,
                phase_rad: [0.0, 1.1],
            }),
            cogging: Some(Periodic {
                amplitude: 12.0,
                period_m: DEFAULT_MAGNET_PITCH_M / 6.0,
                phase_rad: [0.4, 2.3],
            }),
            current_bandwidth_hz: Some(1000.0),
            force_constant_tolerance: 0.03,
        }
    }

    /// True when every effect is off.
    pub fn is_off(&self) -> bool {
        self.ripple.is_none()
            && self.cogging.is_none()
            && self.current_bandwidth_hz.is_none()
            && self.force_constant_tolerance == 0.0
    }

    /// Checks every field; `field` is the dotted path of this struct.
    pub fn validate(&self, field: &str) -> Result<(), ConfigError> {
        if let Some(r) = &self.ripple {
            r.validate(&format!("{field}.ripple"), 1.0)?;
        }
        if let Some(c) = &self.cogging {
            c.validate(&format!("{field}.cogging"), f64::INFINITY)?;
        }
        if let Some(b) = self.current_bandwidth_hz {
            if !b.is_finite() || b <= 0.0 {
                return Err(ConfigError::new(
                    format!("{field}.current_bandwidth_hz"),
                    b,
                    "must be finite and > 0",
                ));
            }
        }
        let t = self.force_constant_tolerance;
        if !t.is_finite() || t.abs() >= 0.5 {
            return Err(ConfigError::new(
                format!("{field}.force_constant_tolerance"),
                t,
                "must be in (-0.5, 0.5)",
            ));
        }
        Ok(())
    }

    /// Force on motor `i`'s carriage for the lagged command `f_lag_n` at position `x_m`, N.
    #[inline]
    pub fn force_n(&self, i: usize, f_lag_n: f64, x_m: f64) -> f64 {
        let kf = if i == 0 {
            1.0 + self.force_constant_tolerance
        } else {
            1.0 - self.force_constant_tolerance
        };
        let mut f = kf * f_lag_n;
        if let Some(r) = &self.ripple {
            f *= 1.0 + r.at(i, x_m);
        }
        if let Some(c) = &self.cogging {
            f += c.at(i, x_m);
        }
        f
    }
}
