//! A lifecycle around any [`Controller`], as drives and `ros2_control` run one.
//!
//! ```text
//!   new() (validated params = configured)
//!        │
//!        ▼            activate(t, m, u_before)              fault cause
//!   ┌──────────┐  ───────────────────────────────▶ ┌────────┐ ─────────────▶ ┌───────┐
//!   │ Inactive │                                    │ Active │                │ Fault │
//!   └──────────┘  ◀─────────────────────────────── └────────┘                └───────┘
//!        ▲                 deactivate()                                          │
//!        └───────────────────────────── deactivate() ───────────────────────────┘
//! ```
//!
//! - **Commands only when active.** [`Managed::step`] returns zero force with
//!   [`Status::Inactive`] or the latched fault's status in the other states.
//! - **Bumpless activation.** `activate` resets the controller (it starts from the current
//!   measurement: its guard, estimates and filters have no history) and remembers the force
//!   applied before (`u_before_n`, e.g. the previous controller's or a brake's holding force).
//!   The first active sample sends exactly that force; the difference to the controller's own
//!   command fades out as `e^(−t_active/τ)`, `τ =` [`LifecycleParams::bumpless_tau_s`].
//! - **Faults** latch until `deactivate`: the measurement guard rejected more than
//!   [`LifecycleParams::max_rejected_samples`] samples in a row, the measured skew `|x1 − x2|`
//!   exceeded [`LifecycleParams::max_skew_m`], the command became non-finite, the period was
//!   non-finite or not positive, or [`Managed::fault_input`] was called (the seam for an
//!   external safety monitor).
//! - **Status every step** ([`Status`], a stable integer code for the C ABI).
//!
//! Fixed size, no allocation, no panic.

use crate::control::{Command, Controller, Measurement, Signals};
use crate::error::ParamError;
use crate::params::{non_negative, positive, ForceLimits};
use crate::trajectory::RefSample;

/// The lifecycle state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Configured, not commanding (zero force).
    Inactive,
    /// Commanding.
    Active,
    /// A fault latched; zero force until [`Managed::deactivate`].
    Fault(FaultCause),
}

/// Why a controller faulted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultCause {
    /// The measurement guard rejected too many consecutive samples.
    MeasurementLost,
    /// The measured skew `|x1 − x2|` exceeded the limit.
    Skew,
    /// The controller's command (or its unsaturated command) was NaN or ±∞.
    NonFinite,
    /// The measured period was NaN, ±∞, zero or negative.
    Period,
    /// Raised through [`Managed::fault_input`] (an external monitor).
    External,
}

/// What one call reports. The integer values are the C ABI's status codes and stay fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    /// Active, command computed from an accepted measurement.
    Ok = 0,
    /// Active, the measurement was rejected; the guard's fallback (hold, then zero) was sent.
    Held = 1,
    /// Not active: zero force.
    Inactive = 2,
    /// Fault latched: measurement guard exhausted.
    FaultMeasurementLost = 10,
    /// Fault latched: skew beyond the limit.
    FaultSkew = 11,
    /// Fault latched: non-finite command.
    FaultNonFinite = 12,
    /// Fault latched: bad period.
    FaultPeriod = 13,
    /// Fault latched: external fault input.
    FaultExternal = 14,
    /// The call is not allowed in the current state (e.g. `activate` while active or faulted).
    InvalidTransition = 20,
    /// `activate` with a non-finite measurement or `u_before_n`: stays inactive.
    InvalidMeasurement = 21,
}

impl Status {
    /// The integer code (the C ABI's).
    pub fn code(self) -> i32 {
        self as i32
    }

    /// True for the fault statuses.
    pub fn is_fault(self) -> bool {
        (10..20).contains(&self.code())
    }
}

impl From<FaultCause> for Status {
    fn from(c: FaultCause) -> Self {
        match c {
            FaultCause::MeasurementLost => Status::FaultMeasurementLost,
            FaultCause::Skew => Status::FaultSkew,
            FaultCause::NonFinite => Status::FaultNonFinite,
            FaultCause::Period => Status::FaultPeriod,
            FaultCause::External => Status::FaultExternal,
        }
    }
}

/// Parameters of the lifecycle wrapper. All SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LifecycleParams {
    /// Skew `|x1 − x2|` beyond which the controller faults, m. Default 2e-3 (2.5 mrad on the
    /// 0.8 m beam; the paper's skews are tens of µm, the guard's plausibility limit is 10 mm).
    /// Range: > 0.
    pub max_skew_m: f64,
    /// Consecutive rejected samples tolerated; one more faults. Default 10 (5 ms at 2 kHz).
    pub max_rejected_samples: u32,
    /// Time constant of the bumpless fade, s. Default 0.02. 0 switches the fade off (the first
    /// active sample sends the controller's own command). Range: ≥ 0.
    pub bumpless_tau_s: f64,
}

impl Default for LifecycleParams {
    fn default() -> Self {
        Self {
            max_skew_m: 2e-3,
            max_rejected_samples: 10,
            bumpless_tau_s: 0.02,
        }
    }
}

impl LifecycleParams {
    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("max_skew_m", self.max_skew_m)?;
        non_negative("bumpless_tau_s", self.bumpless_tau_s)?;
        if !self.bumpless_tau_s.is_finite() {
            return Err(ParamError::new(
                "bumpless_tau_s",
                self.bumpless_tau_s,
                "must be finite",
            ));
        }
        Ok(())
    }
}

/// The result of one [`Managed::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Motor forces to apply, N (zero unless active).
    pub u_n: [f64; 2],
    /// What happened.
    pub status: Status,
}

/// The bumpless fade after activation.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fade {
    /// No fade (off, or finished).
    None,
    /// The next active sample sends this force and starts the fade from it, N.
    Pending([f64; 2]),
    /// Offset at activation, N, and time since, s.
    Running([f64; 2], f64),
}

/// A controller with a lifecycle (see the module docs).
#[derive(Clone, Debug)]
pub struct Managed<C> {
    inner: C,
    p: LifecycleParams,
    limits: ForceLimits,
    state: State,
    rejects: u32,
    fade: Fade,
}

impl<C: Controller> Managed<C> {
    /// Configures: validated parameters, state [`State::Inactive`]. `limits` bound the faded
    /// command (use the controller's).
    pub fn new(inner: C, p: LifecycleParams, limits: ForceLimits) -> Result<Self, ParamError> {
        p.validate()?;
        limits.validate()?;
        Ok(Self {
            inner,
            p,
            limits,
            state: State::Inactive,
            rejects: 0,
            fade: Fade::None,
        })
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The wrapper's parameters.
    pub fn params(&self) -> &LifecycleParams {
        &self.p
    }

    /// The controller's signals of the last step.
    pub fn signals(&self) -> Signals {
        self.inner.signals()
    }

    /// Inactive → active, from measurement `m` (finite, skew within the limit) with the force
    /// `u_before_n` (N, finite) that was applied until now. Resets the controller.
    pub fn activate(&mut self, m: &Measurement, u_before_n: [f64; 2]) -> Status {
        if self.state != State::Inactive {
            return Status::InvalidTransition;
        }
        if !crate::control::measurement_is_finite(m) || !u_before_n.iter().all(|u| u.is_finite()) {
            return Status::InvalidMeasurement;
        }
        if (m.x_m[0] - m.x_m[1]).abs() > self.p.max_skew_m {
            return Status::FaultSkew;
        }
        self.inner.reset();
        self.rejects = 0;
        self.fade = if self.p.bumpless_tau_s > 0.0 {
            Fade::Pending(self.limits.clamp(u_before_n))
        } else {
            Fade::None
        };
        self.state = State::Active;
        Status::Ok
    }

    /// Active or fault → inactive (zero force). Clears a latched fault.
    pub fn deactivate(&mut self) -> Status {
        self.state = State::Inactive;
        self.fade = Fade::None;
        Status::Inactive
    }

    /// Latches `cause` if active (the seam for an external safety monitor); returns the state's
    /// status afterwards.
    pub fn fault_input(&mut self, cause: FaultCause) -> Status {
        match self.state {
            State::Active => {
                self.state = State::Fault(cause);
                cause.into()
            }
            State::Fault(c) => c.into(),
            State::Inactive => Status::Inactive,
        }
    }

    fn trip(&mut self, cause: FaultCause) -> Step {
        self.state = State::Fault(cause);
        self.fade = Fade::None;
        Step {
            u_n: [0.0; 2],
            status: cause.into(),
        }
    }

    /// One sample at `t_s` (s), `period_s` (s) after the last, with measurement `m` and
    /// reference `r`. Zero force unless active.
    pub fn step(&mut self, t_s: f64, period_s: f64, m: &Measurement, r: &RefSample) -> Step {
        match self.state {
            State::Inactive => {
                return Step {
                    u_n: [0.0; 2],
                    status: Status::Inactive,
                }
            }
            State::Fault(c) => {
                return Step {
                    u_n: [0.0; 2],
                    status: c.into(),
                }
            }
            State::Active => {}
        }
        if !(period_s.is_finite() && period_s > 0.0) {
            return self.trip(FaultCause::Period);
        }
        let skew = (m.x_m[0] - m.x_m[1]).abs();
        if skew > self.p.max_skew_m {
            // A NaN skew is the guard's business (a rejected sample), not a skew fault.
            return self.trip(FaultCause::Skew);
        }
        let Command { u_n } = self.inner.update_with_period(t_s, period_s, m, r);
        let sig = self.inner.signals();
        if !u_n.iter().all(|u| u.is_finite())
            || (!sig.measurement_rejected && !sig.u_unsat_n.iter().all(|u| u.is_finite()))
        {
            return self.trip(FaultCause::NonFinite);
        }
        let status = if sig.measurement_rejected {
            self.rejects = self.rejects.saturating_add(1);
            if self.rejects > self.p.max_rejected_samples {
                return self.trip(FaultCause::MeasurementLost);
            }
            Status::Held
        } else {
            self.rejects = 0;
            Status::Ok
        };
        let u_n = match self.fade {
            Fade::None => u_n,
            Fade::Pending(u0) => {
                let off = [u0[0] - u_n[0], u0[1] - u_n[1]];
                self.fade = Fade::Running(off, 0.0);
                u0
            }
            Fade::Running(off, t_act) => {
                let t_act = t_act + period_s;
                let w = libm::exp(-t_act / self.p.bumpless_tau_s);
                // After ~35 τ the offset is below 1e-15 of itself: the fade is over.
                self.fade = if w < 1e-15 {
                    Fade::None
                } else {
                    Fade::Running(off, t_act)
                };
                self.limits
                    .clamp([u_n[0] + w * off[0], u_n[1] + w * off[1]])
            }
        };
        Step { u_n, status }
    }
}
