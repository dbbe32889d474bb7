//! Independent PD per motor (Section 4.2): each motor tracks `x_d` on its own,
//! `u_i = kP_i·(x_d − x_i) + kD_i·(ẋ_d − ẋ_i)`.

use super::guard::{GuardParams, MeasurementGuard};
use super::{limit, rejected_signals, tracking_signals, Command, Controller, Measurement, Signals};
use crate::error::ParamError;
use crate::params::{non_negative, ForceLimits};
use crate::trajectory::RefSample;

/// Gains of the per-motor PD.
///
/// The paper prints `kP = (600, 500)`, `kD = (30, 20)` without units; they are read as N/mm and
/// N·s/mm (see `docs/ASSUMPTIONS.md`), i.e. [`PdGains::paper`] is `kP = (6e5, 5e5)` N/m,
/// `kD = (3e4, 2e4)` N·s/m. [`PdGains::paper_as_printed_si`] keeps the printed numbers in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdGains {
    /// Proportional gains `(kP1, kP2)`, N/m. Range: ≥ 0.
    pub kp_n_per_m: [f64; 2],
    /// Derivative gains `(kD1, kD2)`, N·s/m. Range: ≥ 0.
    pub kd_n_s_per_m: [f64; 2],
}

impl Default for PdGains {
    fn default() -> Self {
        Self::paper()
    }
}

impl PdGains {
    /// The paper's gains read in N/mm and N·s/mm.
    pub const fn paper() -> Self {
        Self {
            kp_n_per_m: [6.0e5, 5.0e5],
            kd_n_s_per_m: [3.0e4, 2.0e4],
        }
    }

    /// The paper's printed numbers taken literally as N/m and N·s/m (errors of tens of centimetres: the stage barely follows S1).
    pub const fn paper_as_printed_si() -> Self {
        Self {
            kp_n_per_m: [600.0, 500.0],
            kd_n_s_per_m: [30.0, 20.0],
        }
    }

    /// Checks every gain; the error names the field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("kp_n_per_m[0]", self.kp_n_per_m[0])?;
        non_negative("kp_n_per_m[1]", self.kp_n_per_m[1])?;
        non_negative("kd_n_s_per_m[0]", self.kd_n_s_per_m[0])?;
        non_negative("kd_n_s_per_m[1]", self.kd_n_s_per_m[1])?;
        Ok(())
    }
}

/// Per-motor PD controller.
///
/// A measurement the [`super::guard`] rejects (non-finite, implausible, a jump the force limit
/// cannot explain) sets [`Signals::measurement_rejected`] and returns the guard's fallback: the
/// last good command for a couple of samples, then zero.
#[derive(Clone, Copy, Debug)]
pub struct Pd {
    gains: PdGains,
    limits: ForceLimits,
    guard: MeasurementGuard,
    sig: Signals,
}

impl Pd {
    /// A PD with validated gains and force limits.
    pub fn new(gains: PdGains, limits: ForceLimits) -> Result<Self, ParamError> {
        gains.validate()?;
        limits.validate()?;
        Ok(Self {
            gains,
            limits,
            guard: MeasurementGuard::default(),
            sig: Signals::default(),
        })
    }

    /// The same controller with other measurement-guard thresholds.
    pub fn with_guard(mut self, g: GuardParams) -> Result<Self, ParamError> {
        self.guard = MeasurementGuard::new(g)?;
        Ok(self)
    }

    /// The gains in use.
    pub fn gains(&self) -> &PdGains {
        &self.gains
    }
}

impl Controller for Pd {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        if !self.guard.check(t_s, m, r) {
            let u = self.guard.fallback();
            self.sig = rejected_signals(u);
            return Command { u_n: u };
        }
        let g = &self.gains;
        let u: [f64; 2] = core::array::from_fn(|i| {
            g.kp_n_per_m[i] * (r.pos_m - m.x_m[i]) + g.kd_n_s_per_m[i] * (r.vel_mps - m.v_mps[i])
        });
        self.sig = tracking_signals(m, r, u);
        let u_n = limit(&self.limits, u);
        self.guard.record_command(u_n);
        Command { u_n }
    }

    fn reset(&mut self) {
        self.guard.reset();
        self.sig = Signals::default();
    }

    fn signals(&self) -> Signals {
        self.sig
    }

    fn name(&self) -> &'static str {
        "PD"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pd_pushes_toward_reference_and_limits() {
        let mut pd = Pd::new(PdGains::paper(), ForceLimits::default()).unwrap();
        let m = Measurement {
            x_m: [-1e-4, 1e-4],
            ..Default::default()
        };
        let c = pd.update(0.0, &m, &RefSample::default());
        assert!(c.u_n[0] > 0.0 && c.u_n[1] < 0.0);
        let far = Measurement {
            x_m: [1.0, 1.005],
            ..Default::default()
        };
        pd.reset();
        let c = pd.update(0.0, &far, &RefSample::default());
        assert_eq!(c.u_n, [-4000.0, -4000.0]);
        let nan = Measurement {
            x_m: [f64::NAN, 0.0],
            ..Default::default()
        };
        // A glitch holds the last good command for `hold_samples` samples, then zero.
        let c = pd.update(5e-4, &nan, &RefSample::default());
        assert_eq!(c.u_n, [-4000.0, -4000.0]);
        assert!(pd.signals().measurement_rejected);
        pd.update(1e-3, &nan, &RefSample::default());
        let c = pd.update(1.5e-3, &nan, &RefSample::default());
        assert_eq!(c.u_n, [0.0, 0.0]);
        let wild = Measurement {
            x_m: [1.0, f64::MAX],
            ..Default::default()
        };
        let c = pd.update(2e-3, &wild, &RefSample::default());
        assert_eq!(c.u_n, [0.0, 0.0]);
    }

    #[test]
    fn negative_gain_is_rejected() {
        let g = PdGains {
            kd_n_s_per_m: [1.0, -2.0],
            ..PdGains::paper()
        };
        assert_eq!(g.validate().unwrap_err().field, "kd_n_s_per_m[1]");
    }
}
