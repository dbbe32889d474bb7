//! Classical stability margins of a sampled single-input single-output loop, from a frequency
//! sweep of its loop transfer `L(z) = c·(zI − A)⁻¹·b + d` on the unit circle.
//!
//! Convention: the loop is closed by **negative** feedback, so the closed loop is
//! `A − b·c/(1 + d)` and it loses stability where `L(e^(jωTs))` meets `−1`. With the loop
//! stable at gain 1:
//!
//! - a crossing of the negative real axis at `L = −r` with `r < 1` bounds the gain from above
//!   (`g < 1/r`), one with `r > 1` from below (`g > 1/r`): the **gain margins** are the nearest
//!   such bounds on each side of 1;
//! - at each gain crossover `|L| = 1`, `L = e^(j(φ − π))`: the **phase margin** is the smallest
//!   phase change, lag or lead, that puts a crossover on `−1` (`min |φ|`, `φ` in `(−π, π]`; a
//!   loop whose gain comes back above 1 near Nyquist has a crossover where a phase *lead*
//!   destabilises); a pure delay `τ` only lags, rotating `L` by `−ωτ`, so the **delay margin**
//!   is `min φ/ω_c` over the crossovers with `φ` taken in `[0, 2π)`.
//!
//! The sweep is [`SWEEP_POINTS`] log-spaced frequencies from [`SWEEP_LOW_FRACTION`] of the
//! Nyquist frequency to Nyquist, every bracketed crossing refined by [`REFINE_STEPS`] bisection
//! steps (on `log f`). Configure-time only (a complex LU per frequency), no allocation, no panic:
//! a crossing the grid does not bracket (two within one grid step) is missed — the tests check
//! the margins against the closed loop's eigenvalues.

use core::f64::consts::PI;

use nalgebra::{Complex, SMatrix, SVector};

use crate::linalg::LinalgError;

/// Frequencies of the sweep.
pub const SWEEP_POINTS: usize = 4000;
/// Lowest frequency of the sweep as a fraction of the Nyquist frequency `1/(2Ts)`.
pub const SWEEP_LOW_FRACTION: f64 = 1e-5;
/// Bisection steps refining each bracketed crossing.
pub const REFINE_STEPS: u32 = 60;

/// The margins of one loop (module docs). A margin with no crossing to define it is infinite
/// (upper gain, phase, delay) or zero (lower gain), and its frequency NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopMargins {
    /// Upper gain margin: the loop stays stable for loop-gain factors up to this (> 1), 1.
    pub gain_up: f64,
    /// Frequency of the phase crossover that sets [`Self::gain_up`], Hz.
    pub gain_up_hz: f64,
    /// Lower gain margin: the loop stays stable for loop-gain factors down to this (< 1), 1.
    pub gain_down: f64,
    /// Frequency of the phase crossover that sets [`Self::gain_down`], Hz.
    pub gain_down_hz: f64,
    /// Phase margin: the smallest phase change (lag or lead) at a gain crossover that puts the
    /// loop on `−1`, degrees.
    pub phase_deg: f64,
    /// Gain-crossover frequency of [`Self::phase_deg`], Hz.
    pub crossover_hz: f64,
    /// Delay margin: the smallest extra pure delay that destabilises the loop, s.
    pub delay_s: f64,
    /// Gain-crossover frequency that sets [`Self::delay_s`], Hz.
    pub delay_crossover_hz: f64,
}

impl LoopMargins {
    /// [`Self::gain_up`] in dB.
    pub fn gain_up_db(&self) -> f64 {
        20.0 * libm::log10(self.gain_up)
    }

    /// [`Self::gain_down`] in dB (negative).
    pub fn gain_down_db(&self) -> f64 {
        20.0 * libm::log10(self.gain_down)
    }
}

/// `L(e^(jθ))`, `θ = ω·Ts` in rad per sample.
pub fn loop_response<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    c: &SMatrix<f64, 1, N>,
    d: f64,
    theta: f64,
) -> Option<Complex<f64>> {
    let (s, co) = libm::sincos(theta);
    let z = Complex::new(co, s);
    let mut m: SMatrix<Complex<f64>, N, N> = a.map(|v| Complex::new(-v, 0.0));
    for i in 0..N {
        m[(i, i)] += z;
    }
    let mut x: SVector<Complex<f64>, N> = b.map(|v| Complex::new(v, 0.0));
    solve_in_place(&mut m, &mut x)?;
    let mut l = Complex::new(d, 0.0);
    for i in 0..N {
        l += x[i] * c[(0, i)];
    }
    (l.re.is_finite() && l.im.is_finite()).then_some(l)
}

/// `|l|` (`Complex::norm` needs num-complex's std or libm feature).
fn abs(l: Complex<f64>) -> f64 {
    libm::hypot(l.re, l.im)
}

/// Solves `m·x = rhs` in place (Gaussian elimination with partial pivoting; `rhs` becomes
/// `x`). `None` on a zero pivot.
fn solve_in_place<const N: usize>(
    m: &mut SMatrix<Complex<f64>, N, N>,
    x: &mut SVector<Complex<f64>, N>,
) -> Option<()> {
    for k in 0..N {
        let mut p = k;
        for r in k + 1..N {
            if m[(r, k)].norm_sqr() > m[(p, k)].norm_sqr() {
                p = r;
            }
        }
        let piv = m[(p, k)];
        let n = piv.norm_sqr();
        if n.is_nan() || n <= 0.0 {
            return None;
        }
        if p != k {
            m.swap_rows(p, k);
            x.swap_rows(p, k);
        }
        let inv = Complex::new(1.0, 0.0) / piv;
        for r in k + 1..N {
            let f = m[(r, k)] * inv;
            if f.re == 0.0 && f.im == 0.0 {
                continue;
            }
            for c in k..N {
                let v = m[(k, c)];
                m[(r, c)] -= f * v;
            }
            let v = x[k];
            x[r] -= f * v;
        }
    }
    for k in (0..N).rev() {
        let mut acc = x[k];
        for c in k + 1..N {
            acc -= m[(k, c)] * x[c];
        }
        x[k] = acc / m[(k, k)];
    }
    Some(())
}

/// The margins of the loop `L(z) = c·(zI − A)⁻¹·b + d` sampled at `ts_s` (module docs).
/// Assumes the loop is stable at gain 1 (check the closed loop `A − b·c/(1 + d)`); errors on
/// non-finite input or a response that cannot be evaluated (a pole on the unit circle at a
/// grid frequency).
pub fn loop_margins<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    c: &SMatrix<f64, 1, N>,
    d: f64,
    ts_s: f64,
) -> Result<LoopMargins, LinalgError> {
    let finite = a
        .iter()
        .chain(b.iter())
        .chain(c.iter())
        .all(|v| v.is_finite());
    if !(finite && d.is_finite() && ts_s.is_finite() && ts_s > 0.0) {
        return Err(LinalgError::NonFinite);
    }
    let l_at = |u: f64| -> Result<Complex<f64>, LinalgError> {
        // u = log10(θ/π): the grid variable.
        let theta = PI * libm::pow(10.0, u);
        loop_response(a, b, c, d, theta.min(PI)).ok_or(LinalgError::Singular)
    };
    let hz = |u: f64| libm::pow(10.0, u) / (2.0 * ts_s);
    let u_lo = libm::log10(SWEEP_LOW_FRACTION);
    let step = -u_lo / (SWEEP_POINTS - 1) as f64;
    // Bisection on u of the sign change of `g` between u0 and u1.
    let refine = |g: &dyn Fn(Complex<f64>) -> f64,
                  mut u0: f64,
                  mut u1: f64|
     -> Result<(f64, Complex<f64>), LinalgError> {
        let mut g0 = g(l_at(u0)?);
        for _ in 0..REFINE_STEPS {
            let um = 0.5 * (u0 + u1);
            let gm = g(l_at(um)?);
            if (gm > 0.0) == (g0 > 0.0) {
                u0 = um;
                g0 = gm;
            } else {
                u1 = um;
            }
        }
        let u = 0.5 * (u0 + u1);
        Ok((u, l_at(u)?))
    };
    let mag = |l: Complex<f64>| libm::log(abs(l));
    let im = |l: Complex<f64>| l.im;
    let mut m = LoopMargins {
        gain_up: f64::INFINITY,
        gain_up_hz: f64::NAN,
        gain_down: 0.0,
        gain_down_hz: f64::NAN,
        phase_deg: f64::INFINITY,
        crossover_hz: f64::NAN,
        delay_s: f64::INFINITY,
        delay_crossover_hz: f64::NAN,
    };
    let phase_crossing = |m: &mut LoopMargins, u: f64, l: Complex<f64>| {
        if l.re >= 0.0 {
            return;
        }
        let g = 1.0 / abs(l);
        if g > 1.0 && g < m.gain_up {
            m.gain_up = g;
            m.gain_up_hz = hz(u);
        } else if g <= 1.0 && g > m.gain_down {
            m.gain_down = g;
            m.gain_down_hz = hz(u);
        }
    };
    let mut u_prev = u_lo;
    let mut l_prev = l_at(u_lo)?;
    for i in 1..SWEEP_POINTS {
        let u = if i + 1 == SWEEP_POINTS {
            0.0
        } else {
            u_lo + step * i as f64
        };
        let l = l_at(u)?;
        if (mag(l) > 0.0) != (mag(l_prev) > 0.0) {
            let (uc, lc) = refine(&mag, u_prev, u)?;
            let mut phi = libm::atan2(lc.im, lc.re) + PI;
            if phi > PI {
                phi -= 2.0 * PI;
            }
            let wc = 2.0 * PI * hz(uc);
            let phi_deg = phi.abs() * 180.0 / PI;
            if phi_deg < m.phase_deg {
                m.phase_deg = phi_deg;
                m.crossover_hz = hz(uc);
            }
            // The delay that first rotates this crossover onto −1 (φ taken in [0, 2π)).
            let tau = if phi >= 0.0 { phi } else { phi + 2.0 * PI } / wc;
            if tau < m.delay_s {
                m.delay_s = tau;
                m.delay_crossover_hz = hz(uc);
            }
        }
        if (l.im > 0.0) != (l_prev.im > 0.0) && (l.re < 0.0 || l_prev.re < 0.0) {
            let (up, lp) = refine(&im, u_prev, u)?;
            phase_crossing(&mut m, up, lp);
        }
        u_prev = u;
        l_prev = l;
    }
    // At Nyquist `L` is real: a negative value there is a phase crossover the sign test may
    // not bracket (Im → 0 from one side).
    let l_ny = l_at(0.0)?;
    if l_ny.im.abs() <= 1e-12 * abs(l_ny) {
        phase_crossing(&mut m, 0.0, l_ny);
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, RowVector2, Vector2};

    /// `L(z) = a/(z(z − 1))` (an integrator `Ts/(z − 1)` behind one sample of delay, gain
    /// `k = a/Ts`): its closed loop `z² − z + g·a` reaches the unit circle at `g·a = 1`, at
    /// `z = e^(±jπ/3)`. Crossover `2 sin(θ_c/2) = a`, phase margin `π/2 − 3θ_c/2`.
    fn delayed_integrator(a: f64) -> (Matrix2<f64>, Vector2<f64>, RowVector2<f64>) {
        // States (plant x, delayed input w_{k−1}): x⁺ = x + a·w_{k−1}, w⁺ = w; output x.
        (
            Matrix2::new(1.0, a, 0.0, 0.0),
            Vector2::new(0.0, 1.0),
            RowVector2::new(1.0, 0.0),
        )
    }

    #[test]
    fn margins_of_a_delayed_integrator_match_the_analytic_values() {
        let ts = 5e-4;
        for a in [0.1, 0.3, 0.5] {
            let (am, bm, cm) = delayed_integrator(a);
            let m = loop_margins(&am, &bm, &cm, 0.0, ts).unwrap();
            assert!((m.gain_up - 1.0 / a).abs() < 1e-9 / a, "{a}: {m:?}");
            assert!(
                (m.gain_up_hz - (PI / 3.0) / (2.0 * PI * ts)).abs() < 1e-6,
                "{m:?}"
            );
            assert_eq!(m.gain_down, 0.0);
            let th_c = 2.0 * libm::asin(a / 2.0);
            let pm = PI / 2.0 - 1.5 * th_c;
            assert!((m.phase_deg - pm * 180.0 / PI).abs() < 1e-7, "{a}: {m:?}");
            assert!(
                (m.crossover_hz - th_c / (2.0 * PI * ts)).abs() < 1e-6,
                "{m:?}"
            );
            assert!((m.delay_s - pm / th_c * ts).abs() < 1e-12, "{a}: {m:?}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let (am, bm, cm) = delayed_integrator(0.1);
        assert!(loop_margins(&am, &bm, &cm, f64::NAN, 5e-4).is_err());
        assert!(loop_margins(&am, &bm, &cm, 0.0, 0.0).is_err());
        let mut bad = am;
        bad[(0, 0)] = f64::INFINITY;
        assert!(loop_margins(&bad, &bm, &cm, 0.0, 5e-4).is_err());
    }
}
