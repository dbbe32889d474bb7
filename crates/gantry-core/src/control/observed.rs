//! [`Observed`]: any controller with any [`Estimator`] in front of it.
//!
//! Per sample: feed the encoder positions and the force that acted over the last interval into
//! the estimator; hand the inner controller the measurement with the estimated velocities
//! (positions stay the encoder's, so the measurement guard still sees the raw readings); then,
//! if asked, cancel the estimated disturbance, `u = u_inner − d̂`, within the force limits.
//!
//! The force that acted over `[t_{k−1}, t_k)` is the command computed at `t_{k−1}` without a
//! computation delay, or the one computed at `t_{k−2}` with it ([`ObservedParams::delay`]):
//! the estimator must be told which, or its model runs one sample out of step with the plant.

use super::{limit, Command, Controller, Measurement, Signals};
use crate::error::ParamError;
use crate::estimator::{Estimate, Estimator};
use crate::params::ForceLimits;
use crate::trajectory::RefSample;

/// How an [`Observed`] controller is wired.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObservedParams {
    /// The plant applies each command one sample late (the simulator's `computation_delay`,
    /// or a real loop that writes the command at the next tick). Default false.
    pub delay: bool,
    /// Add `−d̂` (the estimator's disturbance, as motor forces) to the command. Ignored by
    /// estimators without a disturbance state. Default true.
    pub compensate: bool,
}

impl Default for ObservedParams {
    fn default() -> Self {
        Self {
            delay: false,
            compensate: true,
        }
    }
}

/// A controller fed by an estimator (see the module docs).
#[derive(Clone, Debug)]
pub struct Observed<C> {
    inner: C,
    est: Estimator,
    limits: ForceLimits,
    p: ObservedParams,
    /// Commands sent at `t_{k−1}` and `t_{k−2}`, N.
    sent: [[f64; 2]; 2],
    sig: Signals,
}

impl<C: Controller> Observed<C> {
    /// Wraps `inner` with estimator `est`; `limits` bound the compensated command (use the
    /// inner controller's limits).
    pub fn new(
        inner: C,
        est: Estimator,
        limits: ForceLimits,
        p: ObservedParams,
    ) -> Result<Self, ParamError> {
        limits.validate()?;
        Ok(Self {
            inner,
            est,
            limits,
            p,
            sent: [[0.0; 2]; 2],
            sig: Signals::default(),
        })
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The estimator's last output.
    pub fn estimate(&self) -> Estimate {
        self.est.last()
    }

    /// The wiring in use.
    pub fn params(&self) -> &ObservedParams {
        &self.p
    }

    /// One sample; `period_s = None` is the nominal path (`update`), unchanged bit for bit.
    fn run(&mut self, t_s: f64, period_s: Option<f64>, m: &Measurement, r: &RefSample) -> Command {
        let applied = if self.p.delay {
            self.sent[1]
        } else {
            self.sent[0]
        };
        let e = match period_s {
            Some(dt) => self.est.step_with_period(m.x_m, applied, dt),
            None => self.est.step(m.x_m, applied),
        };
        let mi = Measurement {
            v_mps: e.v_mps,
            ..*m
        };
        let c = match period_s {
            Some(dt) => self.inner.update_with_period(t_s, dt, &mi, r),
            None => self.inner.update(t_s, &mi, r),
        };
        let mut sig = self.inner.signals();
        let mut u = c.u_n;
        if self.p.compensate && self.est.has_disturbance() && !sig.measurement_rejected {
            let unsat = [u[0] - e.disturbance_n[0], u[1] - e.disturbance_n[1]];
            sig.u_unsat_n = [
                sig.u_unsat_n[0] - e.disturbance_n[0],
                sig.u_unsat_n[1] - e.disturbance_n[1],
            ];
            u = limit(&self.limits, unsat);
        }
        let u = limit(&self.limits, u);
        self.sent = [u, self.sent[0]];
        self.sig = sig;
        Command { u_n: u }
    }
}

impl<C: Controller> Controller for Observed<C> {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        self.run(t_s, None, m, r)
    }

    /// The period goes to the estimator ([`Estimator::step_with_period`]) and to the inner
    /// controller.
    fn update_with_period(
        &mut self,
        t_s: f64,
        period_s: f64,
        m: &Measurement,
        r: &RefSample,
    ) -> Command {
        self.run(t_s, Some(period_s), m, r)
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.est.reset();
        self.sent = [[0.0; 2]; 2];
        self.sig = Signals::default();
    }

    fn signals(&self) -> Signals {
        self.sig
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}
