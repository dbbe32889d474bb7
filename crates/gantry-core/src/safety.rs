//! Skew safety: a skew monitor, a jerk-limited stop profile and a supervisor that wraps any
//! controller and brings both motors to rest together when the skew leaves its limits.
//!
//! Racking — one side stopping or running away while the other keeps pushing — is what breaks
//! a dual-drive gantry. The [`SkewMonitor`] watches the measured skew `e_s = x1 − x2` and the
//! skew rate with a warning and a fault limit each (as vendor gantry modes do). The
//! [`Supervisor`] stops on the first limit crossed (the warning limit by default, see
//! [`StopTrigger`]): it keeps the wrapped controller — and so its synchronisation loop — running
//! and feeds it a jerk-limited decelerating reference ([`StopProfile`]) that starts from the
//! reference the controller was tracking, so the command does not jump. If a side cannot follow
//! the stop (it runs ahead of the decelerating reference: no or too little force), the
//! reference follows that side instead, so the healthy side does not rack the beam against it.
//!
//! Everything here is `no_std`, allocation-free and panic-free on any input.

use crate::control::{Command, Controller, Measurement, Signals};
use crate::error::ParamError;
use crate::params::{finite, positive};
use crate::trajectory::RefSample;

/// Allowed beam yaw behind [`SkewLimits::default`], rad (2 mrad: 1.6 mm of skew on the 0.8 m
/// beam; at `kr = 9500 N·m/rad` the beam joints then carry 19 N·m). The warning at half of it
/// (0.8 mm) clears the largest skew measured in normal runs on the realistic bench, 0.52 mm
/// (master-slave on S2; `cargo run --release -p gantry-cli --example safety_margins`).
pub const DEFAULT_ALLOWED_YAW_RAD: f64 = 2e-3;
/// Motor distance `L_b` behind [`SkewLimits::default`], m (`docs/ASSUMPTIONS.md`).
pub const DEFAULT_LB_M: f64 = 0.8;
/// Time in which the fault skew-rate limit would cover the whole fault skew, s: the rate limit
/// is `fault_skew / DEFAULT_RATE_HORIZON_S` (2.5 ms, 5 samples at 2 kHz: 640 mm/s, warning
/// 320 mm/s). The warning clears the largest measured skew rate of normal runs on the realistic
/// bench, 243 mm/s (CCC's high-frequency chatter; same command as above).
pub const DEFAULT_RATE_HORIZON_S: f64 = 2.5e-3;

/// Warning and fault limits on the skew and the skew rate, with a hysteresis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkewLimits {
    /// Warning limit on `|x1 − x2|`, m. Default half the fault limit (0.8 mm). Range: > 0,
    /// ≤ `fault_skew_m`.
    pub warn_skew_m: f64,
    /// Fault limit on `|x1 − x2|`, m. Default `allowed yaw · L_b` (1.6 mm). Range: > 0.
    pub fault_skew_m: f64,
    /// Warning limit on `|ẋ1 − ẋ2|`, m/s. Default half the fault limit (320 mm/s). Range: > 0,
    /// ≤ `fault_rate_mps`.
    pub warn_rate_mps: f64,
    /// Fault limit on `|ẋ1 − ẋ2|`, m/s. Default `fault_skew / 2.5 ms` (640 mm/s). Range: > 0.
    pub fault_rate_mps: f64,
    /// Hysteresis as a fraction of the warning limits: a warning clears once both signals are
    /// below `(1 − hysteresis)·warn`. Default 0.2. Range: 0 ≤ h < 1.
    pub hysteresis: f64,
}

impl Default for SkewLimits {
    fn default() -> Self {
        Self::from_beam(DEFAULT_LB_M, DEFAULT_ALLOWED_YAW_RAD)
    }
}

impl SkewLimits {
    /// Limits from the beam's allowed yaw `θ_allow` (rad) and motor distance `L_b` (m): fault
    /// skew `θ_allow·L_b`, warning at half of it, rate limits over [`DEFAULT_RATE_HORIZON_S`].
    pub fn from_beam(lb_m: f64, allowed_yaw_rad: f64) -> Self {
        let fault = allowed_yaw_rad * lb_m;
        let fault_rate = fault / DEFAULT_RATE_HORIZON_S;
        Self {
            warn_skew_m: 0.5 * fault,
            fault_skew_m: fault,
            warn_rate_mps: 0.5 * fault_rate,
            fault_rate_mps: fault_rate,
            hysteresis: 0.2,
        }
    }

    /// Limits from the torque the beam joints may take, N·m, and the beam's yaw stiffness `kr`
    /// (N·m/rad): `θ_allow = torque / kr`, then [`SkewLimits::from_beam`].
    pub fn from_racking_torque(lb_m: f64, kr_nm_per_rad: f64, torque_nm: f64) -> Self {
        Self::from_beam(lb_m, torque_nm / kr_nm_per_rad)
    }

    /// The racking torque `kr·θ` on the beam at the fault skew, N·m.
    pub fn fault_torque_nm(&self, lb_m: f64, kr_nm_per_rad: f64) -> f64 {
        kr_nm_per_rad * self.fault_skew_m / lb_m
    }

    /// Checks every field; the error names the field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("warn_skew_m", self.warn_skew_m)?;
        positive("fault_skew_m", self.fault_skew_m)?;
        positive("warn_rate_mps", self.warn_rate_mps)?;
        positive("fault_rate_mps", self.fault_rate_mps)?;
        if self.warn_skew_m > self.fault_skew_m {
            return Err(ParamError::new(
                "warn_skew_m",
                self.warn_skew_m,
                "must be ≤ fault_skew_m",
            ));
        }
        if self.warn_rate_mps > self.fault_rate_mps {
            return Err(ParamError::new(
                "warn_rate_mps",
                self.warn_rate_mps,
                "must be ≤ fault_rate_mps",
            ));
        }
        finite("hysteresis", self.hysteresis)?;
        if !(0.0..1.0).contains(&self.hysteresis) {
            return Err(ParamError::new(
                "hysteresis",
                self.hysteresis,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }
}

/// What the monitor says about the last sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SkewStatus {
    /// Both signals inside the warning limits (or back below the hysteresis band).
    Normal,
    /// A warning limit reached; clears with the hysteresis.
    Warning,
    /// A fault limit reached, or a non-finite input; latched until [`SkewMonitor::reset`].
    Fault,
}

/// Which limit a status change came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitCause {
    /// `|x1 − x2|` reached its limit.
    Skew,
    /// `|ẋ1 − ẋ2|` reached its limit.
    SkewRate,
    /// The skew or the skew rate was NaN or infinite.
    NonFinite,
}

/// Per-sample skew monitor: two limits on the skew and on the skew rate, with a hysteresis on
/// the warning and a latched fault. Trips when a signal's magnitude reaches a limit (`≥`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkewMonitor {
    limits: SkewLimits,
    status: SkewStatus,
    cause: Option<LimitCause>,
    peak_skew_m: f64,
}

impl SkewMonitor {
    /// A monitor in [`SkewStatus::Normal`]. Validate the limits first
    /// ([`SkewLimits::validate`]); with invalid limits (NaN) a comparison is false and the
    /// monitor reports only non-finite inputs.
    pub fn new(limits: SkewLimits) -> Self {
        Self {
            limits,
            status: SkewStatus::Normal,
            cause: None,
            peak_skew_m: 0.0,
        }
    }

    /// The limits in use.
    pub fn limits(&self) -> &SkewLimits {
        &self.limits
    }

    /// Classifies one sample of the measured skew `x1 − x2` (m) and skew rate `ẋ1 − ẋ2` (m/s).
    pub fn step(&mut self, skew_m: f64, skew_rate_m_per_s: f64) -> SkewStatus {
        let l = &self.limits;
        let (s, r) = (skew_m.abs(), skew_rate_m_per_s.abs());
        if self.status == SkewStatus::Fault {
            if s.is_finite() && s > self.peak_skew_m {
                self.peak_skew_m = s;
            }
            return self.status;
        }
        if !s.is_finite() || !r.is_finite() {
            self.status = SkewStatus::Fault;
            self.cause = Some(LimitCause::NonFinite);
            return self.status;
        }
        if s > self.peak_skew_m {
            self.peak_skew_m = s;
        }
        if s >= l.fault_skew_m || r >= l.fault_rate_mps {
            self.status = SkewStatus::Fault;
            self.cause = Some(if s >= l.fault_skew_m {
                LimitCause::Skew
            } else {
                LimitCause::SkewRate
            });
        } else if s >= l.warn_skew_m || r >= l.warn_rate_mps {
            if self.status == SkewStatus::Normal {
                self.cause = Some(if s >= l.warn_skew_m {
                    LimitCause::Skew
                } else {
                    LimitCause::SkewRate
                });
            }
            self.status = SkewStatus::Warning;
        } else if self.status == SkewStatus::Warning {
            let k = 1.0 - l.hysteresis;
            if s < k * l.warn_skew_m && r < k * l.warn_rate_mps {
                self.status = SkewStatus::Normal;
                self.cause = None;
            }
        }
        self.status
    }

    /// The status of the last sample.
    pub fn status(&self) -> SkewStatus {
        self.status
    }

    /// Which limit caused the current warning or fault (`None` in normal state).
    pub fn cause(&self) -> Option<LimitCause> {
        self.cause
    }

    /// Largest finite `|x1 − x2|` seen since the last reset, m.
    pub fn peak_skew_m(&self) -> f64 {
        self.peak_skew_m
    }

    /// Back to [`SkewStatus::Normal`] (clears a latched fault).
    pub fn reset(&mut self) {
        *self = Self::new(self.limits);
    }
}

/// Deceleration and jerk limits of the controlled stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopLimits {
    /// Largest deceleration, m/s². Default 10 (≈ 670 N on the 66.6 kg bench, a sixth of one
    /// motor's peak force, leaving the rest to the synchronisation loop). Range: > 0.
    pub decel_mps2: f64,
    /// Largest jerk, m/s³. Default 500 (the deceleration builds up in 20 ms). Range: > 0.
    pub jerk_mps3: f64,
}

impl Default for StopLimits {
    fn default() -> Self {
        Self {
            decel_mps2: 10.0,
            jerk_mps3: 500.0,
        }
    }
}

impl StopLimits {
    /// Checks every field; the error names the field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("decel_mps2", self.decel_mps2)?;
        positive("jerk_mps3", self.jerk_mps3)
    }
}

/// A jerk-limited stop from any `(x, v, a)` to rest, generated sample by sample.
///
/// Per step the jerk is `−j` (building the deceleration up to its limit), `0` (holding it), or
/// the jerk `a²/(2v) ≤ j` that brings the acceleration and the velocity to zero together; the
/// state is integrated exactly over the step (constant jerk). The end is exact: the last step
/// stops at the instant both reach zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopProfile {
    limits: StopLimits,
    x_m: f64,
    v_mps: f64,
    a_mps2: f64,
    done: bool,
    ramping_out: bool,
}

impl StopProfile {
    /// A profile starting at position `x` (m), velocity `v` (m/s), acceleration `a` (m/s²).
    /// Non-finite values are replaced by a stop at rest at 0 (or at `x` when only `x` is finite);
    /// positions beyond ±1 km, speeds beyond ±1 km/s and accelerations beyond ±10⁶ m/s² (far
    /// outside any stage) are clamped there, so every later sample stays finite.
    pub fn new(limits: StopLimits, x_m: f64, v_mps: f64, a_mps2: f64) -> Self {
        let x = if x_m.is_finite() {
            x_m.clamp(-1e3, 1e3)
        } else {
            0.0
        };
        let ok = v_mps.is_finite() && a_mps2.is_finite();
        let (v, a) = if ok {
            (v_mps.clamp(-1e3, 1e3), a_mps2.clamp(-1e6, 1e6))
        } else {
            (0.0, 0.0)
        };
        Self {
            limits,
            x_m: x,
            v_mps: v,
            a_mps2: a,
            done: v == 0.0 && a == 0.0,
            ramping_out: false,
        }
    }

    /// The current reference sample.
    pub fn sample(&self) -> RefSample {
        RefSample {
            pos_m: self.x_m,
            vel_mps: self.v_mps,
            acc_mps2: self.a_mps2,
        }
    }

    /// True once at rest.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Advances the profile by `dt_s` (s; non-finite or ≤ 0 does nothing) and returns the new
    /// reference sample.
    pub fn advance(&mut self, dt_s: f64) -> RefSample {
        if self.done || !(dt_s > 0.0 && dt_s.is_finite()) {
            return self.sample();
        }
        // Work in the direction of motion: σ·v ≥ 0.
        let sigma = if self.v_mps < 0.0 || (self.v_mps == 0.0 && self.a_mps2 > 0.0) {
            -1.0
        } else {
            1.0
        };
        let v = sigma * self.v_mps;
        let a = sigma * self.a_mps2;
        let jm = self.limits.jerk_mps3;
        let am = self.limits.decel_mps2;
        if v <= 0.0 {
            // At rest already (a non-zero acceleration at zero speed is dropped).
            self.finish();
            return self.sample();
        }
        let ramp_now = self.ramping_out || (a < 0.0 && v <= a * a / (2.0 * jm));
        let (dx, v1, a1, end) = if ramp_now {
            Self::ramp_out(v, a, jm, dt_s)
        } else {
            let (dx, v1, a1) = Self::build_up(v, a, jm, am, dt_s);
            if a < 0.0 && a1 < 0.0 && v1 < a1 * a1 / (2.0 * jm) {
                // The build-up would overshoot the ramp-out point: ramp out now, with the
                // jerk a²/(2v), which is ≤ j here because v > a²/(2j).
                self.ramping_out = true;
                Self::ramp_out(v, a, jm, dt_s)
            } else if v1 <= 0.0 {
                // Only reachable when the speed is tiny at the start: stop there.
                (dx.max(0.0), 0.0, 0.0, true)
            } else {
                (dx, v1, a1, false)
            }
        };
        if ramp_now {
            self.ramping_out = true;
        }
        self.x_m += sigma * dx;
        self.v_mps = sigma * v1;
        self.a_mps2 = sigma * a1;
        if end {
            self.finish();
        }
        self.sample()
    }

    /// One step of jerk `−j` until the deceleration reaches `−am`, then held: exact.
    fn build_up(v: f64, a: f64, jm: f64, am: f64, dt: f64) -> (f64, f64, f64) {
        let t1 = if a <= -am {
            0.0
        } else {
            ((a + am) / jm).min(dt)
        };
        let (x1, v1, a1) = Self::integrate(v, a, -jm, t1);
        let a1 = if t1 < dt { -am } else { a1 };
        let (x2, v2, a2) = Self::integrate(v1, a1, 0.0, dt - t1);
        (x1 + x2, v2, a2)
    }

    /// One step of the jerk `a²/(2v)` that ends with `a = v = 0` together; the last step ends
    /// exactly at rest.
    fn ramp_out(v: f64, a: f64, jm: f64, dt: f64) -> (f64, f64, f64, bool) {
        if a >= 0.0 {
            return (0.0, 0.0, 0.0, true);
        }
        let j = a * a / (2.0 * v);
        let j = if j.is_finite() && j > 0.0 { j } else { jm };
        let t_end = -a / j;
        if t_end <= dt {
            let (x, _, _) = Self::integrate(v, a, j, t_end);
            (x, 0.0, 0.0, true)
        } else {
            let (x, v1, a1) = Self::integrate(v, a, j, dt);
            (x, v1, a1, false)
        }
    }

    fn finish(&mut self) {
        self.v_mps = 0.0;
        self.a_mps2 = 0.0;
        self.done = true;
    }

    /// Exact constant-jerk step: (Δx, v, a).
    fn integrate(v: f64, a: f64, j: f64, dt: f64) -> (f64, f64, f64) {
        let x = v * dt + 0.5 * a * dt * dt + j * dt * dt * dt / 6.0;
        (x, v + a * dt + 0.5 * j * dt * dt, a + j * dt)
    }
}

/// When the supervisor starts the controlled stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopTrigger {
    /// On the first limit, the warning limit (vendor practice: the fault limit is then the
    /// one the stop must keep the skew under). The default.
    Warning,
    /// Only on the fault limit.
    Fault,
}

/// Why the supervisor stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The skew reached the limit of the trigger level.
    SkewLimit(SkewStatus),
    /// The skew rate reached the limit of the trigger level.
    SkewRateLimit(SkewStatus),
    /// The skew or skew rate was not finite.
    NonFiniteMeasurement,
    /// The caller asked for a stop ([`Supervisor::request_stop`]).
    External,
}

impl StopReason {
    /// A short stable name for logs and tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::SkewLimit(SkewStatus::Fault) => "skew-fault",
            Self::SkewLimit(_) => "skew-warning",
            Self::SkewRateLimit(SkewStatus::Fault) => "skew-rate-fault",
            Self::SkewRateLimit(_) => "skew-rate-warning",
            Self::NonFiniteMeasurement => "non-finite-measurement",
            Self::External => "external",
        }
    }
}

/// The supervisor's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorState {
    /// Tracking the caller's reference; skew inside the warning limits.
    Normal,
    /// Tracking the caller's reference; a warning limit reached (trigger [`StopTrigger::Fault`]).
    Warning,
    /// Decelerating along the stop profile (or following a side that cannot stop).
    Stopping,
    /// At rest; the controller holds the final position.
    Stopped,
}

/// What happened during a stop, for the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopEvent {
    /// Why.
    pub reason: StopReason,
    /// Sample time of the trip, s.
    pub t_s: f64,
    /// Measured skew `x1 − x2` at the trip, m.
    pub skew_m: f64,
    /// Reference position at the trip (start of the stop profile), m.
    pub start_pos_m: f64,
    /// The side (0 or 1) found not to follow the stop, whose position the reference then
    /// followed, and the time it was found, s.
    pub follow: Option<(usize, f64)>,
    /// Time the reference came to rest, s (`NaN` while stopping).
    pub rest_t_s: f64,
    /// Final reference position, m (`NaN` while stopping).
    pub rest_pos_m: f64,
}

/// Supervisor settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorParams {
    /// Skew monitor limits.
    pub limits: SkewLimits,
    /// Stop profile limits.
    pub stop: StopLimits,
    /// Which level starts the stop. Default [`StopTrigger::Warning`].
    pub trigger: StopTrigger,
    /// A side more than this away from the stop reference (the farther of the two), with the
    /// beam skewed by more than half of it, is taken as unable to follow the stop, m; the
    /// reference then follows that side. Default: half the warning skew (0.4 mm).
    /// Range: > 0.
    pub follow_error_m: f64,
    /// Nominal sample period, s, used for the first step and when the measured period is not
    /// usable. Default 0.5 ms. Range: > 0.
    pub ts_s: f64,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        let limits = SkewLimits::default();
        Self {
            limits,
            stop: StopLimits::default(),
            trigger: StopTrigger::Warning,
            follow_error_m: 0.5 * limits.warn_skew_m,
            ts_s: 5e-4,
        }
    }
}

impl SupervisorParams {
    /// Checks every field; the error names the field and value.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.limits.validate()?;
        self.stop.validate()?;
        positive("follow_error_m", self.follow_error_m)?;
        positive("ts_s", self.ts_s)
    }
}

/// Wraps any controller with the skew monitor and the controlled stop:
/// normal → (warning) → stopping → stopped, the stop reason recorded.
///
/// It is itself a [`Controller`], so it runs wherever the wrapped one runs. The wrapped
/// controller is updated every sample, also while stopping (its synchronisation loop keeps
/// controlling the skew); only its reference changes.
#[derive(Clone, Debug)]
pub struct Supervisor<C: Controller> {
    inner: C,
    params: SupervisorParams,
    monitor: SkewMonitor,
    state: SupervisorState,
    profile: StopProfile,
    event: Option<StopEvent>,
    last_ref: RefSample,
    last_t_s: f64,
    stop_requested: bool,
}

impl<C: Controller> Supervisor<C> {
    /// Wraps `inner`. The parameters are validated.
    pub fn new(inner: C, params: SupervisorParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            inner,
            params,
            monitor: SkewMonitor::new(params.limits),
            state: SupervisorState::Normal,
            profile: StopProfile::new(params.stop, 0.0, 0.0, 0.0),
            event: None,
            last_ref: RefSample::default(),
            last_t_s: f64::NAN,
            stop_requested: false,
        })
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The settings.
    pub fn params(&self) -> &SupervisorParams {
        &self.params
    }

    /// The supervisor's state after the last update.
    pub fn state(&self) -> SupervisorState {
        self.state
    }

    /// The skew monitor (status, cause, peak skew).
    pub fn monitor(&self) -> &SkewMonitor {
        &self.monitor
    }

    /// The stop, once one has started.
    pub fn stop_event(&self) -> Option<&StopEvent> {
        self.event.as_ref()
    }

    /// Asks for a controlled stop at the next update (reason [`StopReason::External`]), e.g. on
    /// a drive's fault signal.
    pub fn request_stop(&mut self) {
        self.stop_requested = true;
    }

    fn begin_stop(&mut self, t_s: f64, reason: StopReason, skew_m: f64) {
        let r = self.last_ref;
        self.profile = StopProfile::new(self.params.stop, r.pos_m, r.vel_mps, r.acc_mps2);
        self.state = SupervisorState::Stopping;
        self.event = Some(StopEvent {
            reason,
            t_s,
            skew_m,
            start_pos_m: self.profile.sample().pos_m,
            follow: None,
            rest_t_s: f64::NAN,
            rest_pos_m: f64::NAN,
        });
    }

    fn period(&self, t_s: f64) -> f64 {
        let dt = t_s - self.last_t_s;
        let ts = self.params.ts_s;
        if dt.is_finite() && dt > 0.0 && dt <= 100.0 * ts {
            dt
        } else {
            ts
        }
    }

    /// The reference of a stopping or stopped sample.
    fn stop_reference(&mut self, t_s: f64, m: &Measurement) -> RefSample {
        let dt = self.period(t_s);
        let prev = self.profile.sample();
        let mut follow = self.event.and_then(|e| e.follow).map(|f| f.0);
        if follow.is_none() && self.state == SupervisorState::Stopping {
            // The side farther from the stop reference (ahead: it cannot brake; behind: it
            // cannot keep up), when it is that far and the beam is skewed its way.
            let e = [m.x_m[0] - prev.pos_m, m.x_m[1] - prev.pos_m];
            let i = if e[1].abs() > e[0].abs() { 1 } else { 0 };
            let skew = (m.x_m[0] - m.x_m[1]).abs();
            let fe = self.params.follow_error_m;
            if e[i].is_finite() && skew.is_finite() && e[i].abs() > fe && skew > 0.5 * fe {
                follow = Some(i);
                if let Some(ev) = self.event.as_mut() {
                    ev.follow = Some((i, t_s));
                }
            }
        }
        let r = match follow {
            Some(i) if m.x_m[i].is_finite() && m.v_mps[i].is_finite() => {
                // Follow the side that cannot stop: its own measured position and velocity, no
                // acceleration. That side's tracking error is then zero (the reference neither
                // brakes nor pushes it: no feedback through the reference), the other side is
                // pulled along, and both come to rest as the leading side does.
                let f = RefSample {
                    pos_m: m.x_m[i],
                    vel_mps: m.v_mps[i],
                    acc_mps2: 0.0,
                };
                self.profile = StopProfile::new(self.params.stop, f.pos_m, 0.0, 0.0);
                f
            }
            _ => self.profile.advance(dt),
        };
        let at_rest = m.v_mps.iter().all(|v| v.abs() < 1e-3);
        if self.state == SupervisorState::Stopping
            && self.profile.is_done()
            && (follow.is_none() || at_rest)
        {
            self.state = SupervisorState::Stopped;
            if let Some(e) = self.event.as_mut() {
                e.rest_t_s = t_s;
                e.rest_pos_m = r.pos_m;
            }
        }
        r
    }
}

impl<C: Controller> Controller for Supervisor<C> {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        let skew = m.x_m[0] - m.x_m[1];
        let rate = m.v_mps[0] - m.v_mps[1];
        let status = self.monitor.step(skew, rate);
        if matches!(
            self.state,
            SupervisorState::Normal | SupervisorState::Warning
        ) {
            let trip = match self.params.trigger {
                StopTrigger::Warning => status >= SkewStatus::Warning,
                StopTrigger::Fault => status == SkewStatus::Fault,
            };
            let reason = if trip {
                Some(match self.monitor.cause() {
                    Some(LimitCause::SkewRate) => StopReason::SkewRateLimit(status),
                    Some(LimitCause::NonFinite) => StopReason::NonFiniteMeasurement,
                    _ => StopReason::SkewLimit(status),
                })
            } else if self.stop_requested {
                Some(StopReason::External)
            } else {
                None
            };
            match reason {
                Some(reason) => self.begin_stop(t_s, reason, skew),
                None => {
                    self.state = if status == SkewStatus::Normal {
                        SupervisorState::Normal
                    } else {
                        SupervisorState::Warning
                    };
                    if r.pos_m.is_finite() && r.vel_mps.is_finite() && r.acc_mps2.is_finite() {
                        self.last_ref = *r;
                    }
                }
            }
        }
        let reference = match self.state {
            SupervisorState::Normal | SupervisorState::Warning => *r,
            SupervisorState::Stopping | SupervisorState::Stopped => self.stop_reference(t_s, m),
        };
        self.last_t_s = t_s;
        self.inner.update(t_s, m, &reference)
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.monitor.reset();
        self.state = SupervisorState::Normal;
        self.profile = StopProfile::new(self.params.stop, 0.0, 0.0, 0.0);
        self.event = None;
        self.last_ref = RefSample::default();
        self.last_t_s = f64::NAN;
        self.stop_requested = false;
    }

    fn signals(&self) -> Signals {
        self.inner.signals()
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}
