//! Controllers behind one real-time interface.
//!
//! A controller is a struct with explicit state; [`Controller::update`] maps one sample of the
//! bench's measurements and the reference to the two motor forces. It allocates nothing, reads no
//! clock and never panics: a non-finite or absurd measurement gives a finite, force-limited
//! command (see each controller's docs for what it does then).

pub mod arscr;
pub mod ccc;
pub mod guard;
pub mod lqg;
pub mod margins;
pub mod master_slave;
pub mod observed;
pub mod pd;
pub mod projection;

pub use arscr::{Arscr, ArscrParams};
pub use ccc::{Ccc, CccGains};
pub use guard::{GuardParams, MeasurementGuard};
pub use lqg::{Lqg, LqgParams};
pub use master_slave::MasterSlave;
pub use observed::{Observed, ObservedParams};
pub use pd::{Pd, PdGains};
pub use projection::BoxProjection;

use crate::trajectory::RefSample;

/// One sample of what the bench measures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement {
    /// Encoder positions `(x1, x2)` of the motors, m.
    pub x_m: [f64; 2],
    /// Velocity estimates `(ẋ1, ẋ2)` of the motors, m/s (provided by the caller).
    pub v_mps: [f64; 2],
    /// End-effector offset along the beam `h`, m (from the Y axis).
    pub h_m: f64,
    /// End-effector velocity along the beam `ḣ`, m/s.
    pub hd_mps: f64,
}

/// The motor force command `(u1, u2)`, N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Forces of motor 1 and motor 2, N, already limited to the controller's force limits.
    pub u_n: [f64; 2],
}

/// Internal signals a controller exposes for logging (all SI). Fields a controller does not
/// have are `NaN`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Signals {
    /// Tracking errors of the motors as the controller sees them, `x_i − x_d`, m.
    pub e_m: [f64; 2],
    /// Synchronous error `e_s = x1 − x2` as measured, m.
    pub e_s_m: f64,
    /// Tracking error `e_x = (x1 + x2)/2 − x_d` as measured, m.
    pub e_x_m: f64,
    /// ARSCR/RSCR error `z1 = x_θ − x_θd` in (m, rad).
    pub z1: [f64; 2],
    /// ARSCR/RSCR error `z2 = ż1 + K1·z1` in (m/s, rad/s).
    pub z2: [f64; 2],
    /// Parameter estimate `ξ̂` (units of [`crate::params::XI_UNITS`]).
    pub xi_hat: [f64; 9],
    /// Lyapunov function `V = ½z1ᵀMz1 + ½z2ᵀMz2` of Eq. (29), in mixed SI units as the paper
    /// defines it (the `z1` part in kg·m², the `z2` part in J).
    pub lyapunov: f64,
    /// Decay rate `λ = 2σmin(Λ2)/σmax(M)` of Theorem 1, 1/s.
    pub lambda_per_s: f64,
    /// Command before saturation `(u1, u2)`, N.
    pub u_unsat_n: [f64; 2],
    /// True when the last measurement was rejected as non-finite or implausible
    /// (see [`guard`]).
    pub measurement_rejected: bool,
    /// ARSCR/RSCR: gain of the nonlinear robust feedback actually applied, `v_s2,i = −g_i·z2,i`,
    /// in (N·s/m, N·m·s/rad): `min(h_i²/(2ε), cap_i)`.
    pub robust_gain: [f64; 2],
    /// ARSCR/RSCR: the `ε` (W) for which inequality (27) holds with the gain actually applied,
    /// `Σ h_i²/(4·g_i)`; equals the parameter `ε` while no gain is capped.
    pub epsilon_eff_w: f64,
}

impl Default for Signals {
    fn default() -> Self {
        Self {
            e_m: [f64::NAN; 2],
            e_s_m: f64::NAN,
            e_x_m: f64::NAN,
            z1: [f64::NAN; 2],
            z2: [f64::NAN; 2],
            xi_hat: [f64::NAN; 9],
            lyapunov: f64::NAN,
            lambda_per_s: f64::NAN,
            u_unsat_n: [f64::NAN; 2],
            measurement_rejected: false,
            robust_gain: [f64::NAN; 2],
            epsilon_eff_w: f64::NAN,
        }
    }
}

/// The real-time controller interface shared by every controller.
pub trait Controller {
    /// Computes the command for sample time `t_s` (s) from a measurement and the reference
    /// `x_d, ẋ_d, ẍ_d` (m, m/s, m/s²). Real-time safe: no allocation, no I/O, no panic.
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command;
    /// [`Controller::update`] with the measured period `period_s` (s) since the last sample:
    /// integrators, adaptation and filters step by it (clamped by [`clamp_period`]) instead of
    /// the configured `Ts`. Controllers without such state ignore it (the default). With
    /// `period_s` equal to the configured `Ts` the result is bit-identical to `update`.
    fn update_with_period(
        &mut self,
        t_s: f64,
        period_s: f64,
        m: &Measurement,
        r: &RefSample,
    ) -> Command {
        let _ = period_s;
        self.update(t_s, m, r)
    }
    /// Returns the controller to its initial state (integrators, estimates, filters).
    fn reset(&mut self);
    /// The internal signals of the last update.
    fn signals(&self) -> Signals;
    /// A short name for logs and tables, e.g. `"PD"`.
    fn name(&self) -> &'static str;
}

/// Shortest measured period a controller or filter steps by, as a fraction of its nominal
/// `Ts`: shorter periods are raised to it.
pub const PERIOD_MIN_RATIO: f64 = 0.5;
/// Longest measured period a controller or filter steps by, as a multiple of its nominal `Ts`:
/// longer periods (a missed tick) are cut to it, so one late sample cannot make an Euler step
/// of the adaptation or integrator arbitrarily large.
pub const PERIOD_MAX_RATIO: f64 = 2.0;

/// The step, s, a controller with nominal period `nominal_s` uses for a measured `period_s`:
/// `period_s` clamped to `[PERIOD_MIN_RATIO, PERIOD_MAX_RATIO]·nominal_s`; a non-finite or
/// non-positive `period_s` gives `nominal_s` (the [`crate::lifecycle`] wrapper faults on it).
#[inline]
pub fn clamp_period(period_s: f64, nominal_s: f64) -> f64 {
    if period_s == nominal_s {
        return nominal_s;
    }
    if !(period_s.is_finite() && period_s > 0.0) {
        return nominal_s;
    }
    period_s.clamp(PERIOD_MIN_RATIO * nominal_s, PERIOD_MAX_RATIO * nominal_s)
}

/// True when every entry of the measurement is finite.
pub fn measurement_is_finite(m: &Measurement) -> bool {
    m.x_m.iter().chain(m.v_mps.iter()).all(|v| v.is_finite())
        && m.h_m.is_finite()
        && m.hd_mps.is_finite()
}

/// Any of the six controllers, without allocation (`Box<dyn Controller>` needs `alloc`).
/// The variants differ in size (ARSCR carries its estimate and bounds); boxing them would need
/// `alloc`, so the size difference is accepted.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyController {
    /// Per-motor PD.
    Pd(Pd),
    /// Cross-coupled control.
    Ccc(Ccc),
    /// Master-slave PD.
    MasterSlave(MasterSlave),
    /// ARSCR, or RSCR when its adaptation is off.
    Arscr(Arscr),
    /// LQG with feedforward (not from the paper).
    Lqg(Lqg),
}

impl AnyController {
    fn inner(&self) -> &dyn Controller {
        match self {
            Self::Pd(c) => c,
            Self::Ccc(c) => c,
            Self::MasterSlave(c) => c,
            Self::Arscr(c) => c,
            Self::Lqg(c) => c,
        }
    }

    fn inner_mut(&mut self) -> &mut dyn Controller {
        match self {
            Self::Pd(c) => c,
            Self::Ccc(c) => c,
            Self::MasterSlave(c) => c,
            Self::Arscr(c) => c,
            Self::Lqg(c) => c,
        }
    }
}

impl Controller for AnyController {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        self.inner_mut().update(t_s, m, r)
    }
    fn update_with_period(
        &mut self,
        t_s: f64,
        period_s: f64,
        m: &Measurement,
        r: &RefSample,
    ) -> Command {
        self.inner_mut().update_with_period(t_s, period_s, m, r)
    }
    fn reset(&mut self) {
        self.inner_mut().reset()
    }
    fn signals(&self) -> Signals {
        self.inner().signals()
    }
    fn name(&self) -> &'static str {
        self.inner().name()
    }
}

impl From<Pd> for AnyController {
    fn from(c: Pd) -> Self {
        Self::Pd(c)
    }
}
impl From<Ccc> for AnyController {
    fn from(c: Ccc) -> Self {
        Self::Ccc(c)
    }
}
impl From<MasterSlave> for AnyController {
    fn from(c: MasterSlave) -> Self {
        Self::MasterSlave(c)
    }
}
impl From<Lqg> for AnyController {
    fn from(c: Lqg) -> Self {
        Self::Lqg(c)
    }
}
impl From<Arscr> for AnyController {
    fn from(c: Arscr) -> Self {
        Self::Arscr(c)
    }
}

/// Signals of a rejected sample: everything NaN except the flag and the command sent.
pub(crate) fn rejected_signals(u_n: [f64; 2]) -> Signals {
    Signals {
        measurement_rejected: true,
        u_unsat_n: u_n,
        ..Signals::default()
    }
}

/// The errors every controller reports, as measured: `x_i − x_d`, `e_s = x1 − x2`,
/// `e_x = (x1 + x2)/2 − x_d`, with the unsaturated command; other fields NaN.
pub(crate) fn tracking_signals(m: &Measurement, r: &RefSample, u_unsat_n: [f64; 2]) -> Signals {
    tracking_signals_at(m.x_m, r.pos_m, u_unsat_n)
}

/// [`tracking_signals`] from the measured positions `x_m` and the reference position `pos_m`, m.
#[inline]
pub(crate) fn tracking_signals_at(x_m: [f64; 2], pos_m: f64, u_unsat_n: [f64; 2]) -> Signals {
    Signals {
        e_m: [x_m[0] - pos_m, x_m[1] - pos_m],
        e_s_m: x_m[0] - x_m[1],
        e_x_m: 0.5 * (x_m[0] + x_m[1]) - pos_m,
        u_unsat_n,
        ..Signals::default()
    }
}

/// Limits a command; anything non-finite becomes 0 N (see [`crate::params::clamp_sym`]).
#[inline]
pub(crate) fn limit(limits: &crate::params::ForceLimits, u: [f64; 2]) -> [f64; 2] {
    limits.clamp(u)
}
