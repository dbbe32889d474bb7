//! Cross-coupled control (Koren; Section 4.2):
//!
//! ```text
//! u = K_P·e_C + K_I·∫e_C dt + K_D·ė_C,   e_C = (I + βT)·e,   T = [[1, −1], [−1, 1]]
//! ```
//!
//! with `e = (x_d − x1, x_d − x2)` the tracking error of each motor, signed so that the command
//! pushes toward the reference (as in [`super::pd`]), and `ė = (ẋ_d − ẋ1, ẋ_d − ẋ2)`.
//! Written out: `e_C,1 = e1 + β(e1 − e2)`, `e_C,2 = e2 + β(e2 − e1)`: the mean error sees the PD
//! gains, the difference `e1 − e2 = −e_s` sees them times `1 + 2β` — CCC stiffens the
//! synchronous mode and leaves the tracking mode alone (for equal gains).
//!
//! **Anti-windup** (conditional integration plus clamping): the integral of motor `i` is advanced
//! by forward Euler, `I_i ← I_i + Ts·e_C,i`, only when the unsaturated command of that motor is
//! inside its force limit, or when it is saturated but `e_C,i` has the sign that drives the
//! command back inside. In addition `|K_I,i·I_i|` is clamped to the peak force, so the integral
//! alone can never demand more than the motor delivers. The paper uses `K_I = 0`.

use super::guard::{GuardParams, MeasurementGuard};
use super::PdGains;
use super::{limit, rejected_signals, tracking_signals, Command, Controller, Measurement, Signals};
use crate::error::ParamError;
use crate::params::{finite, non_negative, positive, ForceLimits};
use crate::trajectory::RefSample;

/// Gains of the cross-coupled controller.
///
/// The paper prints `K_P = diag(600, 500)`, `K_I = 0`, `K_D = diag(30, 20)`, `β = 0.8` without
/// units; as for [`super::PdGains`] they are read as N/mm and N·s/mm ([`CccGains::paper`]); the
/// literal SI numbers are [`CccGains::paper_as_printed`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CccGains {
    /// Proportional gains `K_P = diag(kP1, kP2)`, N/m. Default (6e5, 5e5). Range: ≥ 0.
    pub kp_n_per_m: [f64; 2],
    /// Integral gains `K_I = diag(kI1, kI2)`, N/(m·s). Default (0, 0) as in the paper. Range: ≥ 0.
    pub ki_n_per_m_s: [f64; 2],
    /// Derivative gains `K_D = diag(kD1, kD2)`, N·s/m. Default (3e4, 2e4). Range: ≥ 0.
    pub kd_n_s_per_m: [f64; 2],
    /// Synchronous coefficient `β`, dimensionless. Default 0.8. Range: ≥ 0 (for `β < −½` the
    /// matrix `I + βT`, eigenvalues 1 and `1 + 2β`, is no longer positive).
    pub beta: f64,
    /// Sampling period used by the integral, s. Default 0.5e-3. Range: > 0.
    pub ts_s: f64,
}

impl Default for CccGains {
    fn default() -> Self {
        Self::paper()
    }
}

impl CccGains {
    /// Section 4.2 with the PD gains read in N/mm, N·s/mm; `β = 0.8`, `K_I = 0`, `Ts = 0.5 ms`.
    pub const fn paper() -> Self {
        Self::from_pd(PdGains::paper())
    }

    /// The printed numbers taken literally in SI (N/m, N·s/m): errors of tens of centimetres.
    pub const fn paper_as_printed() -> Self {
        Self::from_pd(PdGains::paper_as_printed_si())
    }

    /// The paper's procedure: each motor's PD gains first, then `β = 0.8`, `K_I = 0`,
    /// `Ts = 0.5 ms`.
    const fn from_pd(pd: PdGains) -> Self {
        Self {
            kp_n_per_m: pd.kp_n_per_m,
            ki_n_per_m_s: [0.0, 0.0],
            kd_n_s_per_m: pd.kd_n_s_per_m,
            beta: 0.8,
            ts_s: 0.5e-3,
        }
    }

    /// Checks every field; the error names the offending field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("kp_n_per_m[0]", self.kp_n_per_m[0])?;
        non_negative("kp_n_per_m[1]", self.kp_n_per_m[1])?;
        non_negative("ki_n_per_m_s[0]", self.ki_n_per_m_s[0])?;
        non_negative("ki_n_per_m_s[1]", self.ki_n_per_m_s[1])?;
        non_negative("kd_n_s_per_m[0]", self.kd_n_s_per_m[0])?;
        non_negative("kd_n_s_per_m[1]", self.kd_n_s_per_m[1])?;
        finite("beta", self.beta)?;
        non_negative("beta", self.beta)?;
        positive("ts_s", self.ts_s)?;
        Ok(())
    }
}

/// Cross-coupled PID controller with anti-windup. See the module docs for the law.
///
/// On a measurement the [`super::guard`] rejects, the integral is not touched and the guard's
/// fallback command (last good, then zero) is returned.
#[derive(Clone, Copy, Debug)]
pub struct Ccc {
    gains: CccGains,
    limits: ForceLimits,
    guard: MeasurementGuard,
    /// `∫e_C dt` of each motor, m·s.
    integral_m_s: [f64; 2],
    sig: Signals,
}

impl Ccc {
    /// A CCC with validated gains and limits.
    pub fn new(gains: CccGains, limits: ForceLimits) -> Result<Self, ParamError> {
        gains.validate()?;
        limits.validate()?;
        Ok(Self {
            gains,
            limits,
            guard: MeasurementGuard::default(),
            integral_m_s: [0.0; 2],
            sig: Signals::default(),
        })
    }

    /// The same controller with other measurement-guard thresholds.
    pub fn with_guard(mut self, g: GuardParams) -> Result<Self, ParamError> {
        self.guard = MeasurementGuard::new(g)?;
        Ok(self)
    }

    /// The gains in use.
    pub fn gains(&self) -> &CccGains {
        &self.gains
    }

    /// The integral state `∫e_C dt` of each motor, m·s.
    pub fn integral_m_s(&self) -> [f64; 2] {
        self.integral_m_s
    }
}

impl Controller for Ccc {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        self.update_with_period(t_s, self.gains.ts_s, m, r)
    }

    fn update_with_period(
        &mut self,
        t_s: f64,
        period_s: f64,
        m: &Measurement,
        r: &RefSample,
    ) -> Command {
        if !self.guard.check(t_s, m, r) {
            let u = self.guard.fallback();
            self.sig = rejected_signals(u);
            return Command { u_n: u };
        }
        let g = &self.gains;
        let dt = super::clamp_period(period_s, g.ts_s);
        let e = [r.pos_m - m.x_m[0], r.pos_m - m.x_m[1]];
        let ed = [r.vel_mps - m.v_mps[0], r.vel_mps - m.v_mps[1]];
        let b = g.beta;
        let ec = [e[0] + b * (e[0] - e[1]), e[1] + b * (e[1] - e[0])];
        let ecd = [ed[0] + b * (ed[0] - ed[1]), ed[1] + b * (ed[1] - ed[0])];
        let mut u = [0.0; 2];
        for i in 0..2 {
            u[i] = g.kp_n_per_m[i] * ec[i]
                + g.ki_n_per_m_s[i] * self.integral_m_s[i]
                + g.kd_n_s_per_m[i] * ecd[i];
        }
        let u_n = limit(&self.limits, u);
        // Anti-windup: conditional integration, then clamp the integral's force to the peak.
        for i in 0..2 {
            let peak = self.limits.peak_n[i];
            let inside = u[i].abs() <= peak;
            let unwinding = (u[i] > peak && ec[i] < 0.0) || (u[i] < -peak && ec[i] > 0.0);
            if (inside || unwinding) && g.ki_n_per_m_s[i] > 0.0 {
                let next = self.integral_m_s[i] + dt * ec[i];
                let max_i = peak / g.ki_n_per_m_s[i];
                if next.is_finite() {
                    self.integral_m_s[i] = next.clamp(-max_i, max_i);
                }
            }
        }
        self.sig = tracking_signals(m, r, u);
        self.guard.record_command(u_n);
        Command { u_n }
    }

    fn reset(&mut self) {
        self.integral_m_s = [0.0; 2];
        self.guard.reset();
        self.sig = Signals::default();
    }

    fn signals(&self) -> Signals {
        self.sig
    }

    fn name(&self) -> &'static str {
        "CCC"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_stiffens_sync_mode_only() {
        let mut c = Ccc::new(
            CccGains {
                kp_n_per_m: [1e5, 1e5],
                kd_n_s_per_m: [0.0, 0.0],
                ..CccGains::paper()
            },
            ForceLimits::default(),
        )
        .unwrap();
        let r = RefSample::default();
        // Pure skew: x1 = +1e-3, x2 = −1e-3 → e = (−1e-3, 1e-3).
        let u = c
            .update(
                0.0,
                &Measurement {
                    x_m: [1e-3, -1e-3],
                    ..Default::default()
                },
                &r,
            )
            .u_n;
        assert!((u[0] + 100.0 * 2.6).abs() < 1e-9 && (u[1] - 260.0).abs() < 1e-9);
        c.reset();
        // Pure common-mode error: unchanged by β.
        let u = c
            .update(
                0.0,
                &Measurement {
                    x_m: [1e-3, 1e-3],
                    ..Default::default()
                },
                &r,
            )
            .u_n;
        assert!((u[0] + 100.0).abs() < 1e-9 && (u[1] + 100.0).abs() < 1e-9);
    }

    #[test]
    fn integral_does_not_wind_up_when_saturated() {
        let mut c = Ccc::new(
            CccGains {
                ki_n_per_m_s: [1e6, 1e6],
                ..CccGains::paper()
            },
            ForceLimits::default(),
        )
        .unwrap();
        let r = RefSample {
            pos_m: 0.05,
            ..Default::default()
        };
        // 50 mm error: saturated; the integral must not grow.
        for k in 0..1000 {
            c.update(k as f64 * 5e-4, &Measurement::default(), &r);
        }
        assert_eq!(c.integral_m_s(), [0.0, 0.0]);
        // Small error: not saturated; it integrates, and stays below the force limit.
        let r = RefSample {
            pos_m: 1e-4,
            ..Default::default()
        };
        c.reset();
        for k in 0..100_000 {
            c.update(k as f64 * 5e-4, &Measurement::default(), &r);
        }
        let i = c.integral_m_s();
        assert!(i[0] > 0.0 && 1e6 * i[0] <= 4000.0 + 1e-9);
    }

    #[test]
    fn negative_beta_rejected() {
        let g = CccGains {
            beta: -0.1,
            ..CccGains::paper()
        };
        assert_eq!(g.validate().unwrap_err().field, "beta");
        let g = CccGains {
            ts_s: 0.0,
            ..CccGains::paper()
        };
        assert_eq!(g.validate().unwrap_err().field, "ts_s");
    }
}
