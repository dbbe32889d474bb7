//! Reference trajectories with exact first and second derivatives.
//!
//! Used for the beam reference `x_d(t)` and for a prescribed end-effector motion `h(t)`.

use crate::error::ParamError;
use crate::params::{finite, non_negative, positive};

/// A trajectory sample: position (m), velocity (m/s), acceleration (m/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSample {
    /// Position, m.
    pub pos_m: f64,
    /// Velocity, m/s.
    pub vel_mps: f64,
    /// Acceleration, m/s².
    pub acc_mps2: f64,
}

/// A sinusoid faded in by a Gaussian ramp: `A·sin(2πf·t + φ)·(1 − e^(−t²/(2τ²))) + offset`.
///
/// The paper's S1 is `A = 0.2 m, f = 0.5 Hz, τ = 1 s`; S2 is `A = 0.04 m, f = 2 Hz, τ = 1 s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampedSine {
    /// Amplitude `A`, m.
    pub amplitude_m: f64,
    /// Frequency `f`, Hz.
    pub frequency_hz: f64,
    /// Phase `φ`, rad.
    pub phase_rad: f64,
    /// Ramp time constant `τ`, s; 0 means no ramp (the sine starts at full amplitude).
    pub ramp_s: f64,
    /// Constant offset, m.
    pub offset_m: f64,
}

impl RampedSine {
    /// The paper's low-frequency reference `S1 = 0.2·sin(πt)(1 − e^(−t²/2))` m.
    pub const S1: Self = Self {
        amplitude_m: 0.2,
        frequency_hz: 0.5,
        phase_rad: 0.0,
        ramp_s: 1.0,
        offset_m: 0.0,
    };
    /// The paper's high-frequency reference `S2 = 0.04·sin(4πt)(1 − e^(−t²/2))` m.
    pub const S2: Self = Self {
        amplitude_m: 0.04,
        frequency_hz: 2.0,
        phase_rad: 0.0,
        ramp_s: 1.0,
        offset_m: 0.0,
    };

    fn eval(&self, t: f64) -> RefSample {
        let w = 2.0 * core::f64::consts::PI * self.frequency_hz;
        let (s, c) = libm::sincos(w * t + self.phase_rad);
        let (g, g1, g2) = if self.ramp_s > 0.0 {
            let tau2 = self.ramp_s * self.ramp_s;
            let e = libm::exp(-t * t / (2.0 * tau2));
            (
                1.0 - e,
                t / tau2 * e,
                (1.0 / tau2 - t * t / (tau2 * tau2)) * e,
            )
        } else {
            (1.0, 0.0, 0.0)
        };
        let a = self.amplitude_m;
        RefSample {
            pos_m: a * s * g + self.offset_m,
            vel_mps: a * (w * c * g + s * g1),
            acc_mps2: a * (-w * w * s * g + 2.0 * w * c * g1 + s * g2),
        }
    }
}

/// A jerk-limited (double-S, seven-segment) point-to-point move from rest to rest.
///
/// Built with [`PointToPoint::new`], which computes the segment durations once so that
/// evaluation is cheap and allocation-free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointToPoint {
    start_m: f64,
    dir: f64,
    start_time_s: f64,
    jerk: f64,
    /// Durations of the seven segments, s.
    seg_s: [f64; 7],
    /// Position, velocity, acceleration (in the move's direction) at each segment start.
    knots: [[f64; 3]; 8],
}

impl PointToPoint {
    /// A move by `distance_m` (signed) from `start_m`, starting at `start_time_s`, limited to
    /// velocity `v_max_mps`, acceleration `a_max_mps2` and jerk `j_max_mps3` (all > 0).
    pub fn new(
        start_m: f64,
        distance_m: f64,
        start_time_s: f64,
        v_max_mps: f64,
        a_max_mps2: f64,
        j_max_mps3: f64,
    ) -> Result<Self, ParamError> {
        finite("start_m", start_m)?;
        finite("distance_m", distance_m)?;
        non_negative("start_time_s", start_time_s)?;
        positive("v_max_mps", v_max_mps)?;
        positive("a_max_mps2", a_max_mps2)?;
        positive("j_max_mps3", j_max_mps3)?;
        let d = libm::fabs(distance_m);
        let (vm, am, jm) = (v_max_mps, a_max_mps2, j_max_mps3);
        // Accel phase: jerk time tj, total accel time ta (≥ 2tj), cruise time tv.
        let (mut tj, mut ta);
        if vm * jm >= am * am {
            tj = am / jm;
            ta = tj + vm / am;
        } else {
            tj = libm::sqrt(vm / jm);
            ta = 2.0 * tj;
        }
        let mut tv = d / vm - ta;
        if tv < 0.0 {
            tv = 0.0;
            if d >= 2.0 * am * am * am / (jm * jm) {
                tj = am / jm;
                ta = 0.5 * tj + libm::sqrt(0.25 * tj * tj + d / am);
            } else {
                tj = libm::cbrt(d / (2.0 * jm));
                ta = 2.0 * tj;
            }
        }
        let tc = (ta - 2.0 * tj).max(0.0);
        let seg_s = [tj, tc, tj, tv, tj, tc, tj];
        let jerks = [jm, 0.0, -jm, 0.0, -jm, 0.0, jm];
        let mut knots = [[0.0; 3]; 8];
        for (i, (&t, &j)) in seg_s.iter().zip(jerks.iter()).enumerate() {
            let [p, v, a] = knots[i];
            knots[i + 1] = [
                p + v * t + a * t * t / 2.0 + j * t * t * t / 6.0,
                v + a * t + j * t * t / 2.0,
                a + j * t,
            ];
        }
        Ok(Self {
            start_m,
            dir: if distance_m < 0.0 { -1.0 } else { 1.0 },
            start_time_s,
            jerk: jm,
            seg_s,
            knots,
        })
    }

    /// Total duration of the move, s.
    pub fn duration_s(&self) -> f64 {
        self.seg_s.iter().sum()
    }

    fn eval(&self, t: f64) -> RefSample {
        let jerks = [1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0];
        let mut tau = t - self.start_time_s;
        if tau <= 0.0 {
            return RefSample {
                pos_m: self.start_m,
                ..RefSample::default()
            };
        }
        for (i, (&seg, &sj)) in self.seg_s.iter().zip(jerks.iter()).enumerate() {
            if tau <= seg {
                let [p, v, a] = self.knots[i];
                let j = sj * self.jerk;
                let pp = p + v * tau + a * tau * tau / 2.0 + j * tau * tau * tau / 6.0;
                let vv = v + a * tau + j * tau * tau / 2.0;
                let aa = a + j * tau;
                return RefSample {
                    pos_m: self.start_m + self.dir * pp,
                    vel_mps: self.dir * vv,
                    acc_mps2: self.dir * aa,
                };
            }
            tau -= seg;
        }
        RefSample {
            pos_m: self.start_m + self.dir * self.knots[7][0],
            ..RefSample::default()
        }
    }
}

/// A reference trajectory.
// Boxing the large variant is not an option in an allocation-free core; 300 bytes is fine.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trajectory {
    /// A constant position, m.
    Constant {
        /// Position, m.
        position_m: f64,
    },
    /// A (ramped) sinusoid; the paper's S1 and S2 are instances.
    Sine(RampedSine),
    /// A jerk-limited point-to-point move.
    PointToPoint(PointToPoint),
}

impl Trajectory {
    /// The paper's S1.
    pub const S1: Self = Self::Sine(RampedSine::S1);
    /// The paper's S2.
    pub const S2: Self = Self::Sine(RampedSine::S2);

    /// Position, velocity and acceleration at time `t_s`.
    pub fn eval(&self, t_s: f64) -> RefSample {
        match self {
            Self::Constant { position_m } => RefSample {
                pos_m: *position_m,
                ..RefSample::default()
            },
            Self::Sine(s) => s.eval(t_s),
            Self::PointToPoint(p) => p.eval(t_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn check_derivatives(tr: &Trajectory, t0: f64, t1: f64) {
        let h = 1e-5;
        let mut t = t0;
        while t < t1 {
            let s = tr.eval(t);
            let (sp, sm) = (tr.eval(t + h), tr.eval(t - h));
            assert!(
                (s.vel_mps - (sp.pos_m - sm.pos_m) / (2.0 * h)).abs() < 1e-6,
                "vel at {t}"
            );
            assert!(
                (s.acc_mps2 - (sp.vel_mps - sm.vel_mps) / (2.0 * h)).abs() < 1e-4,
                "acc at {t}"
            );
            t += 0.0137;
        }
    }

    #[test]
    fn paper_references_match_their_formulas() {
        for t in [0.0, 0.3, 1.0, 2.7, 13.1] {
            let s1 = Trajectory::S1.eval(t).pos_m;
            let e = libm::exp(-t * t / 2.0);
            assert_relative_eq!(
                s1,
                0.2 * libm::sin(core::f64::consts::PI * t) * (1.0 - e),
                epsilon = 1e-15
            );
            let s2 = Trajectory::S2.eval(t).pos_m;
            assert_relative_eq!(
                s2,
                0.04 * libm::sin(4.0 * core::f64::consts::PI * t) * (1.0 - e),
                epsilon = 1e-15
            );
        }
        check_derivatives(&Trajectory::S1, 0.0, 5.0);
        check_derivatives(&Trajectory::S2, 0.0, 5.0);
    }

    #[test]
    fn point_to_point_reaches_target_within_limits() {
        for (d, v, a, j) in [
            (0.3, 0.5, 3.0, 50.0),
            (-0.01, 0.5, 3.0, 50.0),
            (0.05, 1.0, 20.0, 100.0),
        ] {
            let p = PointToPoint::new(0.1, d, 0.5, v, a, j).unwrap();
            let tr = Trajectory::PointToPoint(p);
            let end = tr.eval(0.5 + p.duration_s() + 1.0);
            assert_relative_eq!(end.pos_m, 0.1 + d, epsilon = 1e-12);
            let mut t = 0.0;
            while t < 0.5 + p.duration_s() + 0.1 {
                let s = tr.eval(t);
                assert!(s.vel_mps.abs() <= v * (1.0 + 1e-9));
                assert!(s.acc_mps2.abs() <= a * (1.0 + 1e-9));
                t += 1e-3;
            }
            check_derivatives(&tr, 0.0, 0.5 + p.duration_s());
        }
    }

    #[test]
    fn point_to_point_rejects_bad_limits() {
        let e = PointToPoint::new(0.0, 0.1, 0.0, 0.0, 1.0, 1.0).unwrap_err();
        assert_eq!(e.field, "v_max_mps");
        let e = PointToPoint::new(0.0, f64::INFINITY, 0.0, 1.0, 1.0, 1.0).unwrap_err();
        assert_eq!(e.field, "distance_m");
    }
}
