//! Plausibility guard for bench measurements, shared by every controller.
//!
//! Before a controller touches its state it asks the guard whether the sample is believable.
//! A sample is **rejected** when
//!
//! 1. any entry of the measurement or of the reference (`x_d, ẋ_d, ẍ_d`) is NaN or ±∞;
//! 2. a position is beyond `max_abs_position_m` or a speed beyond `max_speed_mps`
//!    (the end-effector's `h`, `ḣ` included);
//! 3. the skew `|x1 − x2|` exceeds `max_skew_m` (a mid-beam cannot bend that far);
//! 4. a motor moved further than its force limit allows since the last good sample: with the
//!    last good position `x_g` (time `t_g`) and the velocity `v_g` from the last two good
//!    positions (time step `Δt_g`), the reading at `t` must satisfy
//!    `|x − x_g − v_g·Δt| ≤ a_max·Δt·(Δt + Δt_g)/2 + jump_tolerance_m`, `Δt = t − t_g`
//!    (the `Δt_g/2` term covers the half-sample lag of the backward difference). With only one
//!    good sample so far the test is `|x − x_g| ≤ max_speed_mps·Δt + jump_tolerance_m`.
//!    The test is skipped when `t` is not finite or not after `t_g`.
//!
//! On a rejected sample a controller leaves every internal state untouched (integrators,
//! estimates, filters: nothing NaN or absurd can reach them) and returns
//! [`MeasurementGuard::fallback`]: the last good command for up to `hold_samples` consecutive
//! rejections (a single glitch does not jerk the stage), zero force after that (a safe stop).
//! Because the jump allowance grows with the time since the last good sample, consistent
//! readings are accepted again after an outage.

use crate::error::ParamError;
use crate::params::positive;
use crate::trajectory::RefSample;

use super::Measurement;

/// Thresholds of the measurement guard. All SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardParams {
    /// Largest plausible `|x_i|` and `|h|`, m. Default 10 (far beyond any stroke of the bench,
    /// so only absurd readings trip it). Range: > 0.
    pub max_abs_position_m: f64,
    /// Largest plausible skew `|x1 − x2|`, m. Default 0.01 (θ = 12.5 mrad on the 0.8 m beam;
    /// the paper's errors are tens of µm). Range: > 0.
    pub max_skew_m: f64,
    /// Largest plausible `|ẋ_i|` and `|ḣ|`, m/s. Default 10 (IC44-075 maximum speed 7.63 m/s,
    /// Table 1). Range: > 0.
    pub max_speed_mps: f64,
    /// Largest plausible motor acceleration for the jump test, m/s². Default 500: the 4000 N
    /// peak force on the lightest plausible mover (ξmin: 25 kg) gives 160 m/s², the beam's
    /// rotation adds at most about as much again, and a factor > 1.5 of margin avoids false
    /// rejections. Range: > 0.
    pub max_accel_mps2: f64,
    /// Extra allowance of the jump test, m (encoder quantisation and noise). Default 1e-5
    /// (ten counts of the 1 µm encoder). Range: > 0.
    pub jump_tolerance_m: f64,
    /// Consecutive rejected samples during which the last good command is held before the
    /// command drops to zero. Default 2 (1 ms at 2 kHz).
    pub hold_samples: u32,
}

impl Default for GuardParams {
    fn default() -> Self {
        Self {
            max_abs_position_m: 10.0,
            max_skew_m: 0.01,
            max_speed_mps: 10.0,
            max_accel_mps2: 500.0,
            jump_tolerance_m: 1e-5,
            hold_samples: 2,
        }
    }
}

impl GuardParams {
    /// Checks every field; the error names the offending field.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("max_abs_position_m", self.max_abs_position_m)?;
        positive("max_skew_m", self.max_skew_m)?;
        positive("max_speed_mps", self.max_speed_mps)?;
        positive("max_accel_mps2", self.max_accel_mps2)?;
        positive("jump_tolerance_m", self.jump_tolerance_m)?;
        Ok(())
    }
}

/// The guard's state: the last good samples and the last good command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementGuard {
    p: GuardParams,
    /// Last good sample `(t, x1, x2)`.
    last: Option<(f64, [f64; 2])>,
    /// Velocity from the last two good samples, m/s, and the time step it spans, s.
    vel: Option<([f64; 2], f64)>,
    rejects: u32,
    last_cmd: [f64; 2],
}

impl MeasurementGuard {
    /// A guard with validated thresholds.
    pub fn new(p: GuardParams) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(Self {
            p,
            last: None,
            vel: None,
            rejects: 0,
            last_cmd: [0.0; 2],
        })
    }

    /// The thresholds in use.
    pub fn params(&self) -> &GuardParams {
        &self.p
    }

    /// Forgets all history (after a `reset()` of the controller).
    pub fn reset(&mut self) {
        self.last = None;
        self.vel = None;
        self.rejects = 0;
        self.last_cmd = [0.0; 2];
    }

    /// Consecutive rejected samples so far.
    pub fn consecutive_rejects(&self) -> u32 {
        self.rejects
    }

    fn plausible(&self, t_s: f64, m: &Measurement, r: &RefSample) -> bool {
        let p = &self.p;
        let (pos, spd) = (p.max_abs_position_m, p.max_speed_mps);
        // The thresholds are finite (validated), so a NaN or ±∞ entry fails its range test:
        // these comparisons are the finiteness test of the measurement too. Non-short-circuit
        // `&` keeps the common (good) case free of branches.
        let in_range = (m.x_m[0].abs() <= pos)
            & (m.x_m[1].abs() <= pos)
            & (m.h_m.abs() <= pos)
            & (m.v_mps[0].abs() <= spd)
            & (m.v_mps[1].abs() <= spd)
            & (m.hd_mps.abs() <= spd)
            & ((m.x_m[0] - m.x_m[1]).abs() <= p.max_skew_m)
            & r.pos_m.is_finite()
            & r.vel_mps.is_finite()
            & r.acc_mps2.is_finite();
        if !in_range {
            return false;
        }
        if let Some((t_g, x_g)) = self.last {
            let dt = t_s - t_g;
            if t_s.is_finite() && dt > 0.0 {
                for i in 0..2 {
                    let ok = match self.vel {
                        Some((v_g, dt_g)) => {
                            let pred = x_g[i] + v_g[i] * dt;
                            let allow =
                                p.max_accel_mps2 * dt * (dt + dt_g) * 0.5 + p.jump_tolerance_m;
                            (m.x_m[i] - pred).abs() <= allow
                        }
                        None => {
                            (m.x_m[i] - x_g[i]).abs() <= p.max_speed_mps * dt + p.jump_tolerance_m
                        }
                    };
                    if !ok {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Judges one sample and records it when good. Returns `true` for a good sample.
    pub fn check(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> bool {
        if !self.plausible(t_s, m, r) {
            self.rejects = self.rejects.saturating_add(1);
            return false;
        }
        self.rejects = 0;
        if t_s.is_finite() {
            if let Some((t_g, x_g)) = self.last {
                let dt = t_s - t_g;
                if dt > 0.0 {
                    self.vel = Some(([(m.x_m[0] - x_g[0]) / dt, (m.x_m[1] - x_g[1]) / dt], dt));
                }
            }
            self.last = Some((t_s, m.x_m));
        }
        true
    }

    /// Records the (finite, limited) command sent after a good sample.
    pub fn record_command(&mut self, u_n: [f64; 2]) {
        if u_n.iter().all(|u| u.is_finite()) {
            self.last_cmd = u_n;
        }
    }

    /// The command after a rejected sample: the last good command while the number of
    /// consecutive rejections is at most `hold_samples`, zero after that, N.
    pub fn fallback(&self) -> [f64; 2] {
        if self.rejects <= self.p.hold_samples {
            self.last_cmd
        } else {
            [0.0; 2]
        }
    }
}

impl Default for MeasurementGuard {
    fn default() -> Self {
        Self {
            p: GuardParams::default(),
            last: None,
            vel: None,
            rejects: 0,
            last_cmd: [0.0; 2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meas(x1: f64, x2: f64) -> Measurement {
        Measurement {
            x_m: [x1, x2],
            ..Default::default()
        }
    }

    #[test]
    fn rejects_nan_skew_and_jumps_then_recovers() {
        let mut g = MeasurementGuard::default();
        let r = RefSample::default();
        assert!(g.check(0.0, &meas(0.0, 0.0), &r));
        g.record_command([10.0, 20.0]);
        assert!(g.check(5e-4, &meas(1e-4, 1e-4), &r));
        assert!(!g.check(1e-3, &meas(f64::NAN, 0.0), &r));
        assert_eq!(g.fallback(), [10.0, 20.0]);
        assert!(!g.check(1.5e-3, &meas(0.0, 0.02), &r)); // skew 20 mm
        assert!(!g.check(2e-3, &meas(0.05, 0.05), &r)); // 5 cm jump in 1.5 ms
        assert_eq!(g.fallback(), [0.0, 0.0]);
        // Consistent with the last velocity (0.2 m/s): accepted again.
        assert!(g.check(2.5e-3, &meas(5e-4, 5e-4), &r));
        assert!(!g.check(3e-3, &meas(1e300, 1e300), &r));
    }

    #[test]
    fn bad_threshold_names_field() {
        let p = GuardParams {
            max_skew_m: 0.0,
            ..Default::default()
        };
        assert_eq!(MeasurementGuard::new(p).unwrap_err().field, "max_skew_m");
    }
}
