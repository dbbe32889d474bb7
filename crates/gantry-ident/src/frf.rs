//! Non-parametric frequency response: the H1 estimator with Welch averaging, and coherence.
//!
//! Segments of `nseg` samples overlapping by half, each detrended (least-squares line) and
//! Hann-windowed; `H1(f) = Ŝuy(f)/Ŝuu(f)` and `γ²(f) = |Ŝuy|²/(Ŝuu·Ŝyy)` from the averaged
//! (cross-)spectra. H1 is unbiased for noise on the output; coherence near 1 says the output is
//! explained linearly by the input at that frequency, low coherence flags noise, nonlinearity
//! (Coulomb friction) or no excitation there.
//!
//! [`modal_frfs`] gives the two modes of the gantry: common (input `u1 + u2`, N; output the beam
//! midpoint `x = (x1 + x2)/2`, m) and differential (input the skew torque `τ = (L_b/2)(u2 − u1)`,
//! N·m; output `θ = (x2 − x1)/L_b`, rad).

use std::f64::consts::PI;

pub use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

use crate::data::Dataset;
use crate::error::IdentError;

/// A frequency-response estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Frf {
    /// Frequencies, Hz (DC excluded).
    pub f_hz: Vec<f64>,
    /// `H1(f)`, output unit per input unit.
    pub h: Vec<Complex64>,
    /// Coherence `γ²(f)` in [0, 1].
    pub coherence: Vec<f64>,
    /// Number of averaged segments.
    pub averages: usize,
}

fn segments(n: usize, nseg: usize) -> Vec<usize> {
    let hop = nseg / 2;
    if nseg == 0 || n < nseg {
        return Vec::new();
    }
    (0..=(n - nseg) / hop).map(|i| i * hop).collect()
}

fn hann(nseg: usize) -> Vec<f64> {
    (0..nseg)
        .map(|k| 0.5 - 0.5 * (2.0 * PI * k as f64 / nseg as f64).cos())
        .collect()
}

/// Detrends and windows `x[start..start+nseg]` into a complex buffer.
fn prepare(x: &[f64], start: usize, w: &[f64]) -> Vec<Complex64> {
    let n = w.len();
    let seg = &x[start..start + n];
    let nf = n as f64;
    let tm = (nf - 1.0) / 2.0;
    let mean = seg.iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, &v) in seg.iter().enumerate() {
        let dt = k as f64 - tm;
        sxy += dt * (v - mean);
        sxx += dt * dt;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    seg.iter()
        .enumerate()
        .map(|(k, &v)| Complex64::new((v - mean - slope * (k as f64 - tm)) * w[k], 0.0))
        .collect()
}

fn check(n: usize, nseg: usize, fs_hz: f64) -> Result<(), IdentError> {
    if nseg < 16 || !nseg.is_power_of_two() {
        return Err(IdentError::option(
            "segment length",
            nseg,
            "must be a power of two >= 16",
        ));
    }
    if n < nseg {
        return Err(IdentError::option(
            "segment length",
            nseg,
            format!("longer than the {n} samples of the signal"),
        ));
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(IdentError::option("fs_hz", fs_hz, "must be finite and > 0"));
    }
    Ok(())
}

/// H1 estimate of the response of `y` to `u` (equal lengths, sample rate `fs_hz`), segments of
/// `nseg` samples (a power of two).
pub fn welch_h1(u: &[f64], y: &[f64], fs_hz: f64, nseg: usize) -> Result<Frf, IdentError> {
    let n = u.len().min(y.len());
    check(n, nseg, fs_hz)?;
    let w = hann(nseg);
    let fft = FftPlanner::<f64>::new().plan_fft_forward(nseg);
    let nf = nseg / 2 + 1;
    let mut suu = vec![0.0; nf];
    let mut syy = vec![0.0; nf];
    let mut suy = vec![Complex64::new(0.0, 0.0); nf];
    let starts = segments(n, nseg);
    for &s in &starts {
        let mut a = prepare(u, s, &w);
        let mut b = prepare(y, s, &w);
        fft.process(&mut a);
        fft.process(&mut b);
        for k in 0..nf {
            suu[k] += a[k].norm_sqr();
            syy[k] += b[k].norm_sqr();
            suy[k] += a[k].conj() * b[k];
        }
    }
    let mut out = Frf {
        f_hz: Vec::with_capacity(nf - 1),
        h: Vec::with_capacity(nf - 1),
        coherence: Vec::with_capacity(nf - 1),
        averages: starts.len(),
    };
    for k in 1..nf {
        out.f_hz.push(k as f64 * fs_hz / nseg as f64);
        let (h, c) = if suu[k] > 0.0 && syy[k] > 0.0 {
            (
                suy[k] / suu[k],
                (suy[k].norm_sqr() / (suu[k] * syy[k])).clamp(0.0, 1.0),
            )
        } else {
            (Complex64::new(0.0, 0.0), 0.0)
        };
        out.h.push(h);
        out.coherence.push(c);
    }
    Ok(out)
}

/// One-sided power spectral density of `x` by Welch's method (unit²/Hz), DC excluded.
pub fn welch_psd(x: &[f64], fs_hz: f64, nseg: usize) -> Result<(Vec<f64>, Vec<f64>), IdentError> {
    check(x.len(), nseg, fs_hz)?;
    let w = hann(nseg);
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(nseg);
    let nf = nseg / 2 + 1;
    let mut p = vec![0.0; nf];
    let starts = segments(x.len(), nseg);
    for &s in &starts {
        let mut a = prepare(x, s, &w);
        fft.process(&mut a);
        for k in 0..nf {
            p[k] += a[k].norm_sqr();
        }
    }
    let norm = 2.0 / (starts.len() as f64 * fs_hz * w2);
    let f = (1..nf).map(|k| k as f64 * fs_hz / nseg as f64).collect();
    Ok((f, p[1..].iter().map(|v| v * norm).collect()))
}

/// The largest power-of-two segment of at most `target_s` seconds that gives at least eight
/// half-overlapping averages of `n` samples at `fs_hz` (never below 16).
pub fn default_segment(n: usize, fs_hz: f64, target_s: f64) -> usize {
    let mut nseg = 16usize;
    while nseg * 2 <= (target_s * fs_hz) as usize && (nseg * 2) * 9 / 2 <= n {
        nseg *= 2;
    }
    nseg
}

/// Common-mode and differential-mode FRFs of a data set (see the module doc); segments of about
/// 2 s.
pub fn modal_frfs(data: &Dataset, lb_m: f64) -> Result<(Frf, Frf), IdentError> {
    let n = data.len();
    let fs = data.fs_hz();
    let nseg = default_segment(n, fs, 2.0);
    let uc: Vec<f64> = (0..n).map(|k| data.u1_n[k] + data.u2_n[k]).collect();
    let xc: Vec<f64> = (0..n)
        .map(|k| 0.5 * (data.x1_m[k] + data.x2_m[k]))
        .collect();
    let tau: Vec<f64> = (0..n)
        .map(|k| 0.5 * lb_m * (data.u2_n[k] - data.u1_n[k]))
        .collect();
    let th: Vec<f64> = (0..n)
        .map(|k| (data.x2_m[k] - data.x1_m[k]) / lb_m)
        .collect();
    Ok((
        welch_h1(&uc, &xc, fs, nseg)?,
        welch_h1(&tau, &th, fs, nseg)?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A discrete mass-damper-spring driven by noise: the H1 estimate matches the exact
    /// frequency response of the simulated difference equation where coherence is high.
    #[test]
    fn h1_recovers_a_known_second_order_system() {
        let fs = 1000.0;
        let ts = 1.0 / fs;
        let (m, c, k) = (2.0, 100.0, 8000.0); // 10 Hz, ζ = 0.4: no leakage bias at 0.5 Hz bins
        let n = 1 << 15;
        // Deterministic broadband input (LCG noise).
        let mut seed = 12345u64;
        let u: Vec<f64> = (0..n)
            .map(|_| {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect();
        // Semi-implicit Euler: v += ts(u − c v − k x)/m; x += ts v.
        let (mut x, mut v) = (0.0, 0.0);
        let mut y = Vec::with_capacity(n);
        for &ui in &u {
            y.push(x);
            v += ts * (ui - c * v - k * x) / m;
            x += ts * v;
        }
        let frf = welch_h1(&u, &y, fs, 2048).unwrap();
        assert!(frf.averages >= 30);
        let z = |f: f64| Complex64::from_polar(1.0, 2.0 * PI * f * ts);
        let mut checked = 0;
        for (i, &f) in frf.f_hz.iter().enumerate() {
            if !(5.0..=100.0).contains(&f) {
                continue;
            }
            // Exact response of the recursion (z-transform of both updates, y_k = x_k).
            let zz = z(f);
            let exact = (zz * (ts * ts / m))
                / ((zz - 1.0) * (zz - 1.0) + (zz - 1.0) * (ts * c / m) + zz * (ts * ts * k / m));
            let rel = (frf.h[i] - exact).norm() / exact.norm();
            assert!(
                frf.coherence[i] > 0.95,
                "coherence {} at {f}",
                frf.coherence[i]
            );
            assert!(rel < 0.05, "{f} Hz: {} vs {}", frf.h[i], exact);
            checked += 1;
        }
        assert!(checked > 100);
    }

    #[test]
    fn psd_of_white_noise_integrates_to_its_variance() {
        let n = 1 << 14;
        let mut seed = 7u64;
        let x: Vec<f64> = (0..n)
            .map(|_| {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect();
        let fs = 100.0;
        let (f, p) = welch_psd(&x, fs, 256).unwrap();
        let df = f[1] - f[0];
        let var: f64 = p.iter().sum::<f64>() * df;
        assert!((var - 1.0 / 12.0).abs() < 0.01, "variance {var}");
    }
}
