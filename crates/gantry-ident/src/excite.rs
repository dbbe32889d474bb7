//! Excitation for identification: a differential (skew) force added to any controller.
//!
//! A position loop holds the skew still, so the skew acceleration that tells the beam mass `mb`
//! from `m1 + m2` (the off-diagonal `mb/6` of the mass matrix in motor coordinates) and the skew
//! angle that shows `kr` are both missing from an ordinary tracking log. [`SkewDither`] wraps the
//! loop and adds `−d(t)` to motor 1 and `+d(t)` to motor 2: the common mode still tracks the
//! reference, the skew mode is shaken by `d` (the loop fights it only with its own gains, so the
//! response is the closed-loop skew mode's). A chirp below and across the skew resonance
//! ([`skew_chirp_n`]) gives both acceleration (mb) and angle (kr) at a few hundred µm of skew.
//!
//! On a real machine the same signal is added to the drive's force command; `gantry identify`
//! needs nothing more than the log of the applied forces.

use std::f64::consts::PI;

use gantry_core::control::{Command, Controller, Measurement, Signals};
use gantry_core::trajectory::RefSample;

/// A linear chirp `A·sin(2π(f0·τ + ½·k·τ²))`, `k = (f1 − f0)/T`, for `τ = t − start` in
/// `[0, T]`, faded in and out over `fade_s` (a raised cosine, so the dither starts and ends
/// without a force step), 0 outside. N for `amplitude_n` in N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chirp {
    /// Amplitude, N.
    pub amplitude_n: f64,
    /// Start frequency, Hz.
    pub f0_hz: f64,
    /// End frequency, Hz.
    pub f1_hz: f64,
    /// Start time, s.
    pub start_s: f64,
    /// Sweep duration, s (> 0).
    pub duration_s: f64,
    /// Fade-in and fade-out time, s (≥ 0).
    pub fade_s: f64,
}

/// The chirp's value at `t_s`, N (see [`Chirp`]).
pub fn skew_chirp_n(c: &Chirp, t_s: f64) -> f64 {
    let tau = t_s - c.start_s;
    if c.duration_s.is_nan() || c.duration_s <= 0.0 || !(0.0..=c.duration_s).contains(&tau) {
        return 0.0;
    }
    let k = (c.f1_hz - c.f0_hz) / c.duration_s;
    let fade = |x: f64| {
        if c.fade_s > 0.0 && x < c.fade_s {
            0.5 - 0.5 * (PI * x / c.fade_s).cos()
        } else {
            1.0
        }
    };
    c.amplitude_n
        * fade(tau)
        * fade(c.duration_s - tau)
        * (2.0 * PI * (c.f0_hz * tau + 0.5 * k * tau * tau)).sin()
}

/// A controller with a differential force `d(t)` added: `u1 − d`, `u2 + d`, then limited to
/// `±max_force_n` (the sum stays within the drive's range).
#[derive(Clone, Debug)]
pub struct SkewDither<C> {
    /// The wrapped position loop.
    pub inner: C,
    /// The differential force.
    pub chirp: Chirp,
    /// Force limit of each motor, N.
    pub max_force_n: f64,
}

impl<C: Controller> Controller for SkewDither<C> {
    fn update(&mut self, t_s: f64, m: &Measurement, r: &RefSample) -> Command {
        let mut c = self.inner.update(t_s, m, r);
        let d = skew_chirp_n(&self.chirp, t_s);
        let lim = self.max_force_n.abs();
        c.u_n[0] = (c.u_n[0] - d).clamp(-lim, lim);
        c.u_n[1] = (c.u_n[1] + d).clamp(-lim, lim);
        c
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn signals(&self) -> Signals {
        self.inner.signals()
    }

    fn name(&self) -> &'static str {
        "skew-dither"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chirp_fades_and_stays_within_its_amplitude() {
        let c = Chirp {
            amplitude_n: 80.0,
            f0_hz: 2.0,
            f1_hz: 20.0,
            start_s: 1.0,
            duration_s: 8.0,
            fade_s: 0.5,
        };
        assert_eq!(skew_chirp_n(&c, 0.5), 0.0);
        assert_eq!(skew_chirp_n(&c, 9.5), 0.0);
        assert!(skew_chirp_n(&c, 1.01).abs() < 1.0);
        let peak = (0..80_000)
            .map(|k| skew_chirp_n(&c, k as f64 * 1e-4).abs())
            .fold(0.0, f64::max);
        assert!(peak <= 80.0 && peak > 79.0, "peak {peak}");
    }
}
