//! Zero-phase filtering and derivatives for offline identification.
//!
//! A Butterworth low-pass is built as a cascade of second-order sections (bilinear transform,
//! pre-warped at the cut-off) and run forward then backward ([`filtfilt`]): no phase lag, the
//! squared magnitude response, and the same filter on every signal, so that filtering both sides
//! of the linear-in-parameters model keeps it exact for the columns that are linear in the
//! signals. Derivatives of the filtered positions are central differences, also zero-phase.

use std::f64::consts::PI;

use crate::error::IdentError;

/// One second-order section, direct form II transposed, `a0 = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad {
    /// Numerator `b0, b1, b2`.
    pub b: [f64; 3],
    /// Denominator `a1, a2` (`a0 = 1`).
    pub a: [f64; 2],
}

/// A Butterworth low-pass of even order as second-order sections.
#[derive(Clone, Debug, PartialEq)]
pub struct Butterworth {
    /// The sections, applied in order.
    pub sections: Vec<Biquad>,
}

impl Butterworth {
    /// A low-pass of `order` (even, 2..=8) with cut-off `cutoff_hz` (−3 dB per pass) at the
    /// sample rate `fs_hz`. The cut-off must lie in `(0, 0.45·fs)`.
    pub fn lowpass(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<Self, IdentError> {
        if !(2..=8).contains(&order) || order % 2 != 0 {
            return Err(IdentError::option(
                "filter_order",
                order,
                "must be 2, 4, 6 or 8",
            ));
        }
        if !fs_hz.is_finite() || fs_hz <= 0.0 {
            return Err(IdentError::option(
                "sample rate (Hz)",
                fs_hz,
                "must be finite and > 0",
            ));
        }
        if !cutoff_hz.is_finite() || cutoff_hz <= 0.0 || cutoff_hz >= 0.45 * fs_hz {
            return Err(IdentError::option(
                "cutoff_hz",
                cutoff_hz,
                format!(
                    "must be in (0, {}) Hz: below 0.45 of the log's sample rate {fs_hz} Hz",
                    0.45 * fs_hz
                ),
            ));
        }
        let w0 = 2.0 * PI * cutoff_hz / fs_hz;
        let (sw, cw) = w0.sin_cos();
        let n = order as f64;
        let sections = (0..order / 2)
            .map(|k| {
                // Butterworth pole pair k: Q = 1 / (2 cos((2k+1)π / (2N))).
                let q = 1.0 / (2.0 * ((2.0 * k as f64 + 1.0) * PI / (2.0 * n)).cos());
                let alpha = sw / (2.0 * q);
                let a0 = 1.0 + alpha;
                let b0 = (1.0 - cw) / 2.0 / a0;
                Biquad {
                    b: [b0, 2.0 * b0, b0],
                    a: [-2.0 * cw / a0, (1.0 - alpha) / a0],
                }
            })
            .collect();
        Ok(Self { sections })
    }

    /// Filters `x` once, forward, starting from the steady state of a constant input `x[0]`.
    pub fn forward(&self, x: &mut [f64]) {
        for s in &self.sections {
            let Some(&x0) = x.first() else { return };
            let [b0, b1, b2] = s.b;
            let [a1, a2] = s.a;
            // Steady state for a constant input c (unit DC gain): s1 = c(1 − b0), s2 = c(b2 − a2).
            let mut z1 = x0 * (1.0 - b0);
            let mut z2 = x0 * (b2 - a2);
            for v in x.iter_mut() {
                let xi = *v;
                let y = b0 * xi + z1;
                z1 = b1 * xi - a1 * y + z2;
                z2 = b2 * xi - a2 * y;
                *v = y;
            }
        }
    }
}

/// Zero-phase filtering: `x` padded at both ends by its odd reflection (`pad` samples, at most
/// `len − 1`), filtered forward, reversed, filtered again, reversed, unpadded.
pub fn filtfilt(filter: &Butterworth, x: &[f64], pad: usize) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let pad = pad.min(n - 1);
    let mut buf = Vec::with_capacity(n + 2 * pad);
    // Odd reflection about the end points keeps value and slope continuous.
    buf.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    buf.extend_from_slice(x);
    buf.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    filter.forward(&mut buf);
    buf.reverse();
    filter.forward(&mut buf);
    buf.reverse();
    buf[pad..pad + n].to_vec()
}

/// First and second derivatives by central differences at step `ts_s` (one-sided at the ends).
pub fn derivatives(x: &[f64], ts_s: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut v = vec![0.0; n];
    let mut a = vec![0.0; n];
    if n < 3 {
        return (v, a);
    }
    for k in 1..n - 1 {
        v[k] = (x[k + 1] - x[k - 1]) / (2.0 * ts_s);
        a[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (ts_s * ts_s);
    }
    v[0] = (x[1] - x[0]) / ts_s;
    v[n - 1] = (x[n - 1] - x[n - 2]) / ts_s;
    a[0] = a[1];
    a[n - 1] = a[n - 2];
    (v, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f_hz: f64, fs: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| (2.0 * PI * f_hz * k as f64 / fs).sin())
            .collect()
    }

    fn rms(x: &[f64]) -> f64 {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }

    #[test]
    fn cutoff_gain_and_zero_phase() {
        let fs = 2000.0;
        let f = Butterworth::lowpass(4, 40.0, fs).unwrap();
        // Pass band: a 5 Hz sine comes through unchanged and without phase shift.
        let x = sine(5.0, fs, 8000);
        let y = filtfilt(&f, &x, 600);
        let err: Vec<f64> = x[1000..7000]
            .iter()
            .zip(&y[1000..7000])
            .map(|(a, b)| a - b)
            .collect();
        assert!(rms(&err) < 1e-4, "pass band error {}", rms(&err));
        // At the cut-off one pass gives −3 dB, two passes −6 dB (gain 0.5).
        let x = sine(40.0, fs, 8000);
        let y = filtfilt(&f, &x, 600);
        let g = rms(&y[1000..7000]) / rms(&x[1000..7000]);
        assert!((g - 0.5).abs() < 0.01, "gain at cut-off {g}");
        // Stop band: 200 Hz is attenuated by (40/200)^8 ≈ 2.6e-6.
        let x = sine(200.0, fs, 8000);
        let y = filtfilt(&f, &x, 600);
        assert!(rms(&y[1000..7000]) < 1e-4);
    }

    #[test]
    fn derivatives_of_a_parabola_are_exact() {
        let ts = 1e-3;
        let x: Vec<f64> = (0..50).map(|k| 3.0 * (k as f64 * ts).powi(2)).collect();
        let (v, a) = derivatives(&x, ts);
        for k in 1..49 {
            assert!((v[k] - 6.0 * k as f64 * ts).abs() < 1e-9);
            assert!((a[k] - 6.0).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_filter_options_are_named() {
        let e = Butterworth::lowpass(3, 40.0, 2000.0).unwrap_err();
        assert!(e.to_string().contains("filter_order"));
        let e = Butterworth::lowpass(4, 1500.0, 2000.0).unwrap_err();
        assert!(e.to_string().contains("cutoff_hz = 1500"), "{e}");
    }
}
