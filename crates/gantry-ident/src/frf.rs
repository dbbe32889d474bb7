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
    /// True when this is the diagonal of a two-input estimate ([`welch_h1_2x2`]: the other
    /// input's contribution removed, `coherence` the multiple coherence); false for a
    /// single-input H1.
    pub two_input: bool,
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
        two_input: false,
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

/// A two-input, two-output frequency-response estimate: `H[i][j]` is the response of output `i`
/// to input `j` with the other input's contribution removed.
#[derive(Clone, Debug, PartialEq)]
pub struct Frf2 {
    /// Frequencies, Hz (DC excluded).
    pub f_hz: Vec<f64>,
    /// `H[i][j](f)`, output `i` unit per input `j` unit.
    pub h: [[Vec<Complex64>; 2]; 2],
    /// Multiple coherence of each output with both inputs, in [0, 1].
    pub coherence: [Vec<f64>; 2],
    /// Ordinary coherence between the two inputs: near 1 the inputs are proportional at that
    /// frequency and the 2×2 estimate is undetermined (then `h` is NaN there).
    pub input_coherence: Vec<f64>,
    /// Number of averaged segments.
    pub averages: usize,
}

/// Largest input coherence at which [`welch_h1_2x2`] still inverts the input spectrum.
pub const MAX_INPUT_COHERENCE: f64 = 0.99;

/// Multi-input H1 with Welch averaging: `Ĥ(f) = Ŝyu(f)·Ŝuu(f)⁻¹` over the 2×2 input spectral
/// matrix. Unlike two single-input estimates it separates the outputs' responses to two inputs
/// that are correlated but not proportional (a closed loop's forces, or a dither on top of a
/// loop); where the inputs are proportional (coherence > [`MAX_INPUT_COHERENCE`]) no estimator
/// can separate them and `h` is NaN.
#[allow(clippy::needless_range_loop)] // a, b, i index the 2×2 spectra of several arrays
pub fn welch_h1_2x2(
    u: [&[f64]; 2],
    y: [&[f64]; 2],
    fs_hz: f64,
    nseg: usize,
) -> Result<Frf2, IdentError> {
    let n = u.iter().chain(y.iter()).map(|v| v.len()).min().unwrap_or(0);
    check(n, nseg, fs_hz)?;
    let w = hann(nseg);
    let fft = FftPlanner::<f64>::new().plan_fft_forward(nseg);
    let nf = nseg / 2 + 1;
    let zero = Complex64::new(0.0, 0.0);
    // suu[a][b] = Σ conj(U_a)·U_b, syu[i][b] = Σ conj(U_b)·Y_i, syy[i] = Σ |Y_i|².
    let mut suu = [
        [vec![zero; nf], vec![zero; nf]],
        [vec![zero; nf], vec![zero; nf]],
    ];
    let mut syu = [
        [vec![zero; nf], vec![zero; nf]],
        [vec![zero; nf], vec![zero; nf]],
    ];
    let mut syy = [vec![0.0; nf], vec![0.0; nf]];
    let starts = segments(n, nseg);
    for &s in &starts {
        let mut uf = [prepare(u[0], s, &w), prepare(u[1], s, &w)];
        let mut yf = [prepare(y[0], s, &w), prepare(y[1], s, &w)];
        for b in uf.iter_mut().chain(yf.iter_mut()) {
            fft.process(b);
        }
        for k in 0..nf {
            for a in 0..2 {
                for b in 0..2 {
                    suu[a][b][k] += uf[a][k].conj() * uf[b][k];
                    syu[a][b][k] += uf[b][k].conj() * yf[a][k];
                }
                syy[a][k] += yf[a][k].norm_sqr();
            }
        }
    }
    let nan = Complex64::new(f64::NAN, f64::NAN);
    let mut out = Frf2 {
        f_hz: Vec::with_capacity(nf - 1),
        h: Default::default(),
        coherence: Default::default(),
        input_coherence: Vec::with_capacity(nf - 1),
        averages: starts.len(),
    };
    for k in 1..nf {
        out.f_hz.push(k as f64 * fs_hz / nseg as f64);
        let (p, q) = (suu[0][0][k].re, suu[1][1][k].re);
        let c = suu[0][1][k];
        let gamma = if p > 0.0 && q > 0.0 {
            (c.norm_sqr() / (p * q)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        out.input_coherence.push(gamma);
        // E[conj(U_b)·Y_i] = Σ_a H_ia·E[conj(U_b)·U_a]: s_b = Σ_a H_ia·suu[b][a], solved by
        // Cramer's rule (det = p·q − |c|² > 0 unless the inputs are proportional).
        let det = p * q - c.norm_sqr();
        for i in 0..2 {
            let (h0, h1, coh) = if gamma <= MAX_INPUT_COHERENCE && det > 0.0 {
                let (s0, s1) = (syu[i][0][k], syu[i][1][k]);
                let (a00, a01, a10, a11) = (suu[0][0][k], suu[0][1][k], suu[1][0][k], suu[1][1][k]);
                let d = a00 * a11 - a01 * a10;
                let h0 = (s0 * a11 - a01 * s1) / d;
                let h1 = (a00 * s1 - a10 * s0) / d;
                // Explained power: E|Σ_a H_a U_a|² = Σ_ab conj(H_a) H_b suu[a][b].
                let hv = [h0, h1];
                let mut expl = 0.0;
                for a in 0..2 {
                    for b in 0..2 {
                        expl += (hv[a].conj() * hv[b] * suu[a][b][k]).re;
                    }
                }
                let coh = if syy[i][k] > 0.0 {
                    (expl / syy[i][k]).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (h0, h1, coh)
            } else {
                (nan, nan, 0.0)
            };
            out.h[i][0].push(h0);
            out.h[i][1].push(h1);
            out.coherence[i].push(coh);
        }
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

/// Median input coherence below which [`modal_frfs`] uses the two-input estimate.
pub const TWO_INPUT_MEDIAN_COHERENCE: f64 = 0.9;

/// Common-mode and differential-mode FRFs of a data set (see the module doc); segments of about
/// 2 s.
///
/// When the two modal inputs `u1 + u2` and `τ` are not proportional (median input coherence
/// below [`TWO_INPUT_MEDIAN_COHERENCE`]: a closed loop, a skew dither on top of a loop,
/// independent excitation of the motors) each mode is the diagonal of the two-input estimate
/// ([`welch_h1_2x2`]), so the skew that the common mode drives through the motors' asymmetry is
/// not taken for a response to `τ`; at the frequencies where the inputs are proportional the
/// single-input value is kept. Otherwise (the same chirp on both motors) the two inputs cannot
/// be told apart by any estimator and the single-input H1 of each mode is returned.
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
    let mut common = welch_h1(&uc, &xc, fs, nseg)?;
    let mut diff = welch_h1(&tau, &th, fs, nseg)?;
    let two = welch_h1_2x2([&uc, &tau], [&xc, &th], fs, nseg)?;
    let mut ic = two.input_coherence.clone();
    ic.sort_by(f64::total_cmp);
    let median = ic.get(ic.len() / 2).copied().unwrap_or(1.0);
    if median < TWO_INPUT_MEDIAN_COHERENCE {
        for (m, frf) in [&mut common, &mut diff].into_iter().enumerate() {
            frf.two_input = true;
            for k in 0..frf.h.len() {
                let h = two.h[m][m][k];
                if h.re.is_finite() && h.im.is_finite() {
                    frf.h[k] = h;
                    frf.coherence[k] = two.coherence[m][k];
                }
            }
        }
    }
    Ok((common, diff))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two first-order systems driven by two correlated, not proportional inputs
    /// (`u2 = 0.8·u1 + independent noise`): the 2×2 estimate recovers each path, while the
    /// single-input H1 of output 1 on input 1 is biased by the other path.
    #[test]
    fn h1_2x2_separates_correlated_inputs() {
        let n = 1 << 14;
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let u1: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let u2: Vec<f64> = u1.iter().map(|&a| 0.8 * a + 0.6 * rnd()).collect();
        // y1 = 2·u1 + (one-sample delay of) −1·u2; y2 = 0.5·u2.
        let y1: Vec<f64> = (0..n)
            .map(|k| 2.0 * u1[k] - if k > 0 { u2[k - 1] } else { 0.0 })
            .collect();
        let y2: Vec<f64> = u2.iter().map(|&b| 0.5 * b).collect();
        let fs = 1000.0;
        let h = welch_h1_2x2([&u1, &u2], [&y1, &y2], fs, 256).unwrap();
        for (k, f) in h.f_hz.iter().enumerate() {
            let z = Complex64::from_polar(1.0, -2.0 * PI * f / fs);
            // The delayed path leaks a little through each segment's window: 5 %.
            assert!(
                (h.h[0][0][k] - 2.0).norm() < 0.05,
                "{f} Hz: {}",
                h.h[0][0][k]
            );
            assert!((h.h[0][1][k] + z).norm() < 0.05, "{f} Hz: {}", h.h[0][1][k]);
            assert!(h.h[1][0][k].norm() < 1e-9 && (h.h[1][1][k] - 0.5).norm() < 1e-9);
            assert!(h.coherence[0][k] > 0.99 && h.input_coherence[k] < 0.99);
        }
        let siso = welch_h1(&u1, &y1, fs, 256).unwrap();
        assert!(
            (siso.h[10] - 2.0).norm() > 0.3,
            "single-input H1 {}",
            siso.h[10]
        );
        // Proportional inputs: undetermined, reported as NaN.
        let u2p: Vec<f64> = u1.iter().map(|&a| 0.8 * a).collect();
        let h = welch_h1_2x2([&u1, &u2p], [&y1, &y2], fs, 256).unwrap();
        assert!(h.h[0][0].iter().all(|v| v.re.is_nan()));
    }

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
