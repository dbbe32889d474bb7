//! Encoder model and velocity estimation (what the controller sees).

use gantry_core::control::Measurement;
use gantry_core::model::motor_from_beam;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

use crate::config::{SensorConfig, VelocityFilter};
use crate::truth::Interpolation;

/// Stateful sensor chain of both motors: noise → quantization → backward difference →
/// low-pass. Built from a [`SensorConfig`]; one call per sample.
#[derive(Clone, Debug)]
pub struct Sensors {
    cfg: SensorConfig,
    ts_s: f64,
    alpha: f64,
    rng: Pcg64Mcg,
    prev_m: Option<[f64; 2]>,
    v_mps: [f64; 2],
    interp: Option<Interpolation>,
}

impl Sensors {
    /// A sensor chain at sample period `ts_s` (s), with no history (first estimate is 0 m/s).
    pub fn new(cfg: &SensorConfig, ts_s: f64) -> Self {
        let alpha = match cfg.velocity {
            VelocityFilter::Difference => 1.0,
            VelocityFilter::FirstOrder { cutoff_hz } => {
                1.0 - (-2.0 * std::f64::consts::PI * cutoff_hz * ts_s).exp()
            }
        };
        Self {
            cfg: *cfg,
            ts_s,
            alpha,
            rng: Pcg64Mcg::seed_from_u64(cfg.noise_seed),
            prev_m: None,
            v_mps: [0.0; 2],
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
        if let Some(prev) = self.prev_m {
            for i in 0..2 {
                let fd = (xm[i] - prev[i]) / self.ts_s;
                self.v_mps[i] += self.alpha * (fd - self.v_mps[i]);
            }
        }
        self.prev_m = Some(xm);
        Measurement {
            x_m: xm,
            v_mps: self.v_mps,
            h_m: s[2],
            hd_mps: s[5],
        }
    }
}
