//! Master-slave control (Introduction, ref. 1): motor 1, the master, tracks `x_d` with its PD;
//! motor 2, the slave, tracks motor 1's *measured* position and velocity with its PD:
//!
//! ```text
//! u1 = kP1·(x_d − x1) + kD1·(ẋ_d − ẋ1)
//! u2 = kP2·(x1 − x2)  + kD2·(ẋ1 − ẋ2)
//! ```
//!
//! The slave accumulates the master's tracking error and adds its own lag: the paper's reason for
//! preferring coupled schemes. Gains are [`PdGains`] (index 0 master, index 1 slave), N/m and
//! N·s/m.

use super::guard::{GuardParams, MeasurementGuard};
use super::{
    limit, rejected_signals, tracking_signals, Command, Controller, Measurement, PdGains, Signals,
};
use crate::error::ParamError;
use crate::params::ForceLimits;
use crate::trajectory::RefSample;

/// Master-slave PD pair. On a measurement the [`super::guard`] rejects it returns the guard's
/// fallback command (last good, then zero).
#[derive(Clone, Copy, Debug)]
pub struct MasterSlave {
    gains: PdGains,
    limits: ForceLimits,
    guard: MeasurementGuard,
    sig: Signals,
}

impl MasterSlave {
    /// A master-slave controller; `gains` index 0 is the master (motor 1), index 1 the slave.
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

impl Controller for MasterSlave {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        if !self.guard.check(t_s, m, r) {
            let u = self.guard.fallback();
            self.sig = rejected_signals(u);
            return Command { u_n: u };
        }
        let g = &self.gains;
        let u = [
            g.kp_n_per_m[0] * (r.pos_m - m.x_m[0]) + g.kd_n_s_per_m[0] * (r.vel_mps - m.v_mps[0]),
            g.kp_n_per_m[1] * (m.x_m[0] - m.x_m[1]) + g.kd_n_s_per_m[1] * (m.v_mps[0] - m.v_mps[1]),
        ];
        let u_n = limit(&self.limits, u);
        self.sig = tracking_signals(m, r, u);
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
        "master-slave"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slave_follows_master_not_reference() {
        let mut c = MasterSlave::new(PdGains::paper(), ForceLimits::default()).unwrap();
        let r = RefSample {
            pos_m: 1e-3,
            ..Default::default()
        };
        // Both motors at the same place: the slave has nothing to do.
        let u = c
            .update(
                0.0,
                &Measurement {
                    x_m: [0.0, 0.0],
                    ..Default::default()
                },
                &r,
            )
            .u_n;
        assert!(u[0] > 0.0);
        assert_eq!(u[1], 0.0);
    }
}
