//! Encoder model and velocity estimation (what the controller sees).

use gantry_core::control::Measurement;
use gantry_core::estimator::DiffVelocity;
use gantry_core::model::motor_from_beam;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

use crate::config::{SensorConfig, VelocityFilter};
use crate::truth::Interpolation;

/// Stateful sensor chain of both motors: noise → quantization → backward difference →
/// low-pass. Built from a [`SensorConfig`]; one call per sample. The velocity estimate is the
/// core's [`DiffVelocity`], the one a real loop runs on the bench.
#[derive(Clone, Debug)]
pub struct Sensors {
    cfg: SensorConfig,
    rng: Pcg64Mcg,
    vel: DiffVelocity,
    interp: Option<Interpolation>,
}

impl Sensors {
    /// A sensor chain at sample period `ts_s` (s, > 0, validated with the configuration), with
    /// no history (first estimate is 0 m/s).
    pub fn new(cfg: &SensorConfig, ts_s: f64) -> Self {
        let cutoff = match cfg.velocity {
            VelocityFilter::Difference => None,
            VelocityFilter::FirstOrder { cutoff_hz } => Some(cutoff_hz),
        };
        // The configuration was validated (ts_s > 0, cutoff > 0); should it not have been, the
        // default filter keeps the chain finite.
        let vel = DiffVelocity::new(ts_s, cutoff).unwrap_or_default();
        Self {
            cfg: *cfg,
            rng: Pcg64Mcg::seed_from_u64(cfg.noise_seed),
            vel,
            interp: None,
        }
    }

    /// The same chain with the scales' interpolation error added to each reading (before noise
    /// and quantization); `None` keeps the ideal scale.
    pub fn with_interpolation(mut self, interp: Option<Interpolation>) -> Self {
        self.interp = interp;
        self
    }

    /// Encoder reading of head `i` at true position `x_m`, m: interpolation error and noise
    /// added, then rounded to the resolution.
    #[inline]
    fn encoder(&mut self, i: usize, x_m: f64) -> f64 {
        let mut x = x_m;
        if let Some(ip) = &self.interp {
            x += ip.error_m(i, x_m);
        }
        if self.cfg.noise_std_m > 0.0 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            x += self.cfg.noise_std_m * z;
        }
        let q = self.cfg.resolution_m;
        if q > 0.0 {
            (x / q).round() * q
        } else {
            x
        }
    }

    /// One sample: measurement from the flat plant state `(x, θ, h, ẋ, θ̇, ḣ)` with beam length
    /// `lb_m` (m). `h` and `ḣ` are passed through (an ideal Y axis).
    pub fn measure(&mut self, s: &[f64; 6], lb_m: f64) -> Measurement {
        let x_true = motor_from_beam(lb_m, s[0], s[1]);
        let v_true = motor_from_beam(lb_m, s[3], s[4]);
        if self.cfg.ideal {
            return Measurement {
                x_m: x_true,
                v_mps: v_true,
                h_m: s[2],
                hd_mps: s[5],
            };
        }
        let xm = [self.encoder(0, x_true[0]), self.encoder(1, x_true[1])];
        let v_mps = self.vel.step(xm);
        Measurement {
            x_m: xm,
            v_mps,
            h_m: s[2],
            hd_mps: s[5],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_VELOCITY_CUTOFF_HZ;

    /// The chain before the switch to the core's filter (std `exp` for `α`), written out: the
    /// simulator's velocities must stay bit-identical.
    #[test]
    fn core_filter_is_bit_identical_to_the_old_chain() {
        let ts = 5e-4;
        let cfg = SensorConfig::default();
        assert_eq!(
            cfg.velocity,
            VelocityFilter::FirstOrder {
                cutoff_hz: DEFAULT_VELOCITY_CUTOFF_HZ
            }
        );
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * DEFAULT_VELOCITY_CUTOFF_HZ * ts).exp();
        let mut s = Sensors::new(&cfg, ts);
        let (mut prev, mut v): (Option<[f64; 2]>, [f64; 2]) = (None, [0.0; 2]);
        for k in 0..4000 {
            let t = k as f64 * ts;
            let st = [
                0.2 * (3.1 * t).sin(),
                1e-5 * (7.0 * t).cos(),
                0.1,
                0.0,
                0.0,
                0.0,
            ];
            let m = s.measure(&st, 0.8);
            if let Some(p) = prev {
                for i in 0..2 {
                    let fd = (m.x_m[i] - p[i]) / ts;
                    v[i] += alpha * (fd - v[i]);
                }
            }
            prev = Some(m.x_m);
            assert_eq!(m.v_mps[0].to_bits(), v[0].to_bits(), "sample {k}");
            assert_eq!(m.v_mps[1].to_bits(), v[1].to_bits(), "sample {k}");
        }
    }
}
