//! The truth plant's accelerations: a structured solve of its augmented (saddle-point) system.
//!
//! Per evaluation the plant solves `M·a + Gᵀμ = b`, `G·a = g` for the accelerations
//! `a = (ẍ, θ̈, ḧ, η̈_b, η̈_t)` and the multipliers `μ = (μ_h, μ_1, μ_2)`. `M` (5×5) is the
//! rigid mass matrix bordered by the modes, symmetric positive definite (a switched-off mode's
//! row and column are the identity's); the rows of `G` are the active constraints: `ḧ`
//! prescribed (`G = e_h`) and, for each stuck motor `i`, `ẍ_i = ẍ ∓ (L_b/2)·θ̈ = 0`. An
//! inactive constraint's multiplier is 0.
//!
//! Instead of a dense 8×8 LU (what the plant did until issue 10; kept in the tests as the
//! reference, [`dense_lu`]), [`structured`] eliminates the prescribed `ḧ` (it is known: its
//! column moves to the right-hand side and its row gives `μ_h` afterwards), factors the
//! remaining SPD block by Cholesky, and solves the 0–2 stuck-motor constraints through their
//! Schur complement `S = G·M⁻¹·Gᵀ` (1×1 or 2×2). A non-positive or non-finite pivot, or a
//! singular `S`, gives `None`: the caller turns it into non-finite accelerations, which stop
//! the run with a located "diverged" error, as the LU's failure did.

// Dense linear algebra on fixed 5×5 arrays reads as the textbook's index loops.
#![allow(clippy::needless_range_loop)]

/// One evaluation's augmented system, as the plant builds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Augmented {
    /// The symmetric mass block `M` in `(x, θ, h, η_b, η_t)`, both triangles filled
    /// (kg, kg·m, kg·m²).
    pub m: [[f64; 5]; 5],
    /// Right-hand side of the five dynamic rows (N, N·m).
    pub b: [f64; 5],
    /// Prescribed end-effector acceleration `ḧ`, m/s² (constraint row `h`), if any.
    pub hdd_mps2: Option<f64>,
    /// Which motors are stuck (constraint rows `ẍ_i = 0`).
    pub stuck: [bool; 2],
    /// Half the beam length `L_b/2`, m (the stuck constraints' θ coefficients are `∓L_b/2`).
    pub half_lb_m: f64,
}

/// Solution `z = (a, μ_h, μ_1, μ_2)` in the layout of the dense 8×8 system: accelerations
/// (m/s², rad/s²), then the multipliers (N): `μ_h = −F_h`, `μ_i` the holding friction force of
/// stuck motor `i`; 0 for an inactive constraint.
pub(crate) type Solution = [f64; 8];

impl Augmented {
    /// Row `(1, g_i, 0, 0, 0)` of the constraint of stuck motor `i`: `g = −L_b/2, +L_b/2`.
    #[inline(always)]
    fn theta_coeff(&self, i: usize) -> f64 {
        if i == 0 {
            -self.half_lb_m
        } else {
            self.half_lb_m
        }
    }
}

/// Relative pivot below which the mass block is taken as singular (its condition number would
/// exceed ~1/ε: the accelerations would carry no correct digit).
const PIVOT_REL_TOL: f64 = 1e-14;

/// The structured solve (see the module's documentation). `None`: the system is singular,
/// ill-conditioned beyond [`PIVOT_REL_TOL`] or not finite.
#[inline]
pub(crate) fn structured(sys: &Augmented) -> Option<Solution> {
    let mut a = sys.m;
    let mut rhs = sys.b;
    // Prescribed ḧ: a known unknown. Its column goes to the right-hand side; its row and
    // column become the identity's (so the block stays SPD); row h gives μ_h at the end.
    if let Some(hdd) = sys.hdd_mps2 {
        for r in 0..5 {
            if r != 2 {
                rhs[r] -= a[r][2] * hdd;
                a[r][2] = 0.0;
                a[2][r] = 0.0;
            }
        }
        a[2][2] = 1.0;
        rhs[2] = hdd;
    }
    // Cholesky M = L·Lᵀ in the lower triangle of `a`.
    for j in 0..5 {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if !above(d, PIVOT_REL_TOL * a[j][j].abs()) {
            return None;
        }
        let ljj = d.sqrt();
        a[j][j] = ljj;
        let inv = 1.0 / ljj;
        for i in (j + 1)..5 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s * inv;
        }
    }
    let mut acc = forward(&a, rhs);
    backward(&a, &mut acc);
    // Stuck motors: Schur complement S = G·M⁻¹·Gᵀ = YᵀY with Y = L⁻¹Gᵀ, then
    // S·μ = G·a0 (the constraints ask G·a = 0) and a = a0 − M⁻¹·Gᵀμ = a0 − L⁻ᵀ·(Y·μ).
    let mut mu = [0.0; 2];
    let active = [0, 1].map(|i| sys.stuck[i]);
    let mut y = [[0.0; 5]; 2];
    for i in 0..2 {
        if active[i] {
            let mut g = [0.0; 5];
            g[0] = 1.0;
            g[1] = sys.theta_coeff(i);
            y[i] = forward(&a, g);
        }
    }
    let dot = |u: &[f64; 5], v: &[f64; 5]| -> f64 {
        let mut s = 0.0;
        for k in 0..5 {
            s += u[k] * v[k];
        }
        s
    };
    let ga = |i: usize, v: &[f64; 5]| v[0] + sys.theta_coeff(i) * v[1];
    match active {
        [false, false] => {}
        [true, true] => {
            let (s00, s01, s11) = (dot(&y[0], &y[0]), dot(&y[0], &y[1]), dot(&y[1], &y[1]));
            let det = s00 * s11 - s01 * s01;
            if !above(det, PIVOT_REL_TOL * s00 * s11) {
                return None;
            }
            let (r0, r1) = (ga(0, &acc), ga(1, &acc));
            mu = [(r0 * s11 - s01 * r1) / det, (s00 * r1 - s01 * r0) / det];
        }
        _ => {
            let i = if active[0] { 0 } else { 1 };
            let s = dot(&y[i], &y[i]);
            if !above(s, 0.0) {
                return None;
            }
            mu[i] = ga(i, &acc) / s;
        }
    }
    if active[0] || active[1] {
        let mut w = [0.0; 5];
        for k in 0..5 {
            w[k] = y[0][k] * mu[0] + y[1][k] * mu[1];
        }
        backward(&a, &mut w);
        for k in 0..5 {
            acc[k] -= w[k];
        }
    }
    // Row h of the original system: Σ M_hc·a_c + μ_h = b_h.
    let mu_h = match sys.hdd_mps2 {
        Some(_) => {
            let mut s = sys.b[2];
            for c in 0..5 {
                s -= sys.m[2][c] * acc[c];
            }
            s
        }
        None => 0.0,
    };
    Some([acc[0], acc[1], acc[2], acc[3], acc[4], mu_h, mu[0], mu[1]])
}

/// `v` is finite and greater than `floor` (false for NaN).
#[inline(always)]
fn above(v: f64, floor: f64) -> bool {
    v > floor && v.is_finite()
}

/// `L⁻¹·v` for the Cholesky factor in the lower triangle of `l`.
#[inline(always)]
fn forward(l: &[[f64; 5]; 5], mut v: [f64; 5]) -> [f64; 5] {
    for i in 0..5 {
        let mut s = v[i];
        for k in 0..i {
            s -= l[i][k] * v[k];
        }
        v[i] = s / l[i][i];
    }
    v
}

/// `v ← L⁻ᵀ·v` for the Cholesky factor in the lower triangle of `l`.
#[inline(always)]
fn backward(l: &[[f64; 5]; 5], v: &mut [f64; 5]) {
    for i in (0..5).rev() {
        let mut s = v[i];
        for k in (i + 1)..5 {
            s -= l[k][i] * v[k];
        }
        v[i] = s / l[i][i];
    }
}

/// The dense 8×8 LU the plant used before the structured solve, built exactly as it was (the
/// reference of the tests; `None` where nalgebra's LU found the matrix singular).
#[cfg(test)]
pub(crate) fn dense_lu(sys: &Augmented) -> Option<Solution> {
    use nalgebra::{SMatrix, SVector};
    let mut m = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for r in 0..5 {
        for c in 0..5 {
            m[(r, c)] = sys.m[r][c];
        }
        b[r] = sys.b[r];
    }
    match sys.hdd_mps2 {
        Some(a) => {
            m[(5, 2)] = 1.0;
            m[(2, 5)] = 1.0;
            b[5] = a;
        }
        None => m[(5, 5)] = 1.0,
    }
    for i in 0..2 {
        let r = 6 + i;
        if sys.stuck[i] {
            let g = sys.theta_coeff(i);
            m[(r, 0)] = 1.0;
            m[(0, r)] = 1.0;
            m[(r, 1)] = g;
            m[(1, r)] = g;
        } else {
            m[(r, r)] = 1.0;
        }
    }
    let z = m.lu().solve(&b)?;
    let mut out = [0.0; 8];
    out.copy_from_slice(z.as_slice());
    Some(out)
}
