//! A run's time series as the CLI uses them (tables, figures, CSV), independent of the
//! simulator's log layout. SI units throughout.

/// Per-sample signals of one run; all vectors have the length of `t_s`, except the optional
/// controller signals, which are empty when the controller does not have them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Sample times `k·Ts`, s.
    pub t_s: Vec<f64>,
    /// True position of motor 1, m.
    pub x1_m: Vec<f64>,
    /// True position of motor 2, m.
    pub x2_m: Vec<f64>,
    /// Beam position `x = (x1 + x2)/2`, m.
    pub x_m: Vec<f64>,
    /// Reference `x_d`, m.
    pub x_ref_m: Vec<f64>,
    /// Synchronous error `e_s = x1 − x2`, m.
    pub e_s_m: Vec<f64>,
    /// Tracking error `e_x = x − x_d`, m.
    pub e_x_m: Vec<f64>,
    /// Force applied by motor 1 (after saturation), N.
    pub u1_n: Vec<f64>,
    /// Force applied by motor 2 (after saturation), N.
    pub u2_n: Vec<f64>,
    /// End-effector offset along the beam `h`, m.
    pub h_m: Vec<f64>,
    /// Parameter estimate `ξ̂` per sample (ARSCR/RSCR), units of `gantry_core::params::XI_UNITS`.
    pub xi_hat: Vec<[f64; 9]>,
    /// Lyapunov function `V` of Eq. (29) per sample (ARSCR/RSCR).
    pub lyapunov: Vec<f64>,
    /// Theorem-1 decay rate `λ` per sample, 1/s (ARSCR/RSCR).
    pub lambda_per_s: Vec<f64>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The Theorem-1 bound `V(0)·e^(−λt) + (ε/λ)(1 − e^(−λt))` at every sample, with the
    /// smallest `λ` seen over the run (the conservative choice when `λ` varies with `h`) and
    /// `ε` in the units of `V`/s. Empty when the run has no `V`.
    pub fn lyapunov_bound(&self, epsilon: f64) -> Vec<f64> {
        let Some(&v0) = self.lyapunov.first() else {
            return Vec::new();
        };
        let lambda = self
            .lambda_per_s
            .iter()
            .copied()
            .filter(|l| l.is_finite() && *l > 0.0)
            .fold(f64::INFINITY, f64::min);
        if !lambda.is_finite() {
            return Vec::new();
        }
        let t0 = self.t_s.first().copied().unwrap_or(0.0);
        self.t_s
            .iter()
            .map(|&t| {
                let d = (-lambda * (t - t0)).exp();
                v0 * d + epsilon / lambda * (1.0 - d)
            })
            .collect()
    }
}

impl Trace {
    /// The comparison-principle bound for `V̇ ≤ −λ(t)V + ε(t)` with per-sample `λ_k`, `ε_k`:
    /// `g_0 = V(0)`, `g_(k+1) = g_k·e^(−λ_k·Δt) + (ε_k/λ_k)(1 − e^(−λ_k·Δt))`. With the
    /// controller's effective `ε` (its robust gain is capped in discrete time) this is the bound
    /// Theorem 1 guarantees sample by sample. Empty when the run has no `V` or `eps` does not
    /// match the samples.
    pub fn lyapunov_bound_varying(&self, eps: &[f64]) -> Vec<f64> {
        let n = self.lyapunov.len();
        if n == 0 || eps.len() < n || self.lambda_per_s.len() < n {
            return Vec::new();
        }
        let mut out = Vec::with_capacity(n);
        let mut g = self.lyapunov[0];
        let mut lam_prev = f64::NAN;
        for (k, &eps_k) in eps.iter().enumerate().take(n) {
            out.push(g);
            if k + 1 == n {
                break;
            }
            let dt = self.t_s[k + 1] - self.t_s[k];
            let mut lam = self.lambda_per_s[k];
            if !(lam.is_finite() && lam > 0.0) {
                lam = lam_prev;
            }
            lam_prev = lam;
            let e = if eps_k.is_finite() { eps_k } else { 0.0 };
            g = if lam.is_finite() && lam > 0.0 {
                let d = (-lam * dt).exp();
                g * d + e / lam * (1.0 - d)
            } else {
                g + e * dt
            };
        }
        out
    }
}

/// Fraction of samples where `v ≤ bound` (with a relative slack of 1e-9), in [0, 1]; NaN when
/// there is nothing to compare.
pub fn fraction_within(v: &[f64], bound: &[f64]) -> f64 {
    let n = v.len().min(bound.len());
    if n == 0 {
        return f64::NAN;
    }
    let ok = v
        .iter()
        .zip(bound)
        .filter(|(v, b)| **v <= **b * (1.0 + 1e-9) + 1e-300)
        .count();
    ok as f64 / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_starts_at_v0_and_tends_to_eps_over_lambda() {
        let n = 2001;
        let tr = Trace {
            t_s: (0..n).map(|i| i as f64 * 0.01).collect(),
            lyapunov: vec![2.0; n],
            lambda_per_s: vec![3.0; n],
            ..Trace::default()
        };
        let b = tr.lyapunov_bound(0.6);
        assert_eq!(b[0], 2.0);
        assert!((b[n - 1] - 0.2).abs() < 1e-12);
        // With constant ε the sample-wise bound is the closed form at the samples.
        let bv = tr.lyapunov_bound_varying(&vec![0.6; n]);
        for (a, c) in b.iter().zip(&bv) {
            assert!((a - c).abs() < 1e-12, "{a} vs {c}");
        }
        assert_eq!(fraction_within(&tr.lyapunov, &b), 1.0 / n as f64);
    }
}
