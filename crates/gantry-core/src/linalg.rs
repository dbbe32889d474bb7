//! Small fixed-size linear algebra for configure-time design: the matrix exponential (exact
//! zero-order-hold discretisation), the discrete algebraic Riccati equation (DARE), observer
//! pole placement (Ackermann) and a Schur-stability certificate.
//!
//! Everything works on `nalgebra::SMatrix` of compile-time size, allocates nothing and runs a
//! bounded number of iterations, so a controller can be **configured on the target** (a C or
//! embedded front end changes a weight and re-derives the gains without a host tool). None of it
//! is on the real-time path: controllers call it in their constructors only.
//!
//! The DARE `P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q` is solved by the structured doubling
//! algorithm (SDA; Chu, Fan, Lin & Wang 2004): with `A₀ = A`, `G₀ = BR⁻¹Bᵀ`, `H₀ = Q`,
//! `W = I + GₖHₖ`, `Aₖ₊₁ = AₖW⁻¹Aₖ`, `Gₖ₊₁ = Gₖ + AₖW⁻¹GₖAₖᵀ`, `Hₖ₊₁ = Hₖ + AₖᵀHₖW⁻¹Aₖ`, and
//! `Hₖ → P` quadratically when (A, B) is stabilisable and (A, Q) detectable. Each doubling step
//! covers twice the horizon of the previous one, so [`DARE_MAX_ITERATIONS`] = 64 steps span
//! 2⁶⁴ samples: a design that has not converged by then has no stabilising solution.

use nalgebra::{SMatrix, SVector};

/// Doubling steps the DARE solver takes at most before giving up.
pub const DARE_MAX_ITERATIONS: u32 = 64;

/// Relative change `‖Hₖ₊₁ − Hₖ‖/‖Hₖ₊₁‖` at which the doubling iteration stops.
pub const DARE_TOLERANCE: f64 = 1e-13;

/// Why a configure-time computation failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinalgError {
    /// An input or intermediate result was NaN or infinite.
    NonFinite,
    /// A matrix that must be inverted is singular (e.g. `R`, `I + GH`, the observability matrix).
    Singular,
    /// The doubling iteration did not settle in [`DARE_MAX_ITERATIONS`] steps; `change` is the
    /// last relative change.
    NotConverged {
        /// Steps taken.
        iterations: u32,
        /// Last relative change of the iterate.
        change: f64,
    },
    /// The result exists but the closed loop it gives is not Schur-stable.
    NotStabilizing,
}

impl LinalgError {
    /// A short description, for [`crate::ParamError::reason`].
    pub const fn reason(&self) -> &'static str {
        match self {
            Self::NonFinite => "design gives non-finite matrices",
            Self::Singular => "design needs the inverse of a singular matrix",
            Self::NotConverged { .. } => "Riccati iteration did not converge",
            Self::NotStabilizing => "design does not give a stable closed loop",
        }
    }
}

/// A solved DARE: the solution and how well it satisfies the equation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DareSolution<const N: usize> {
    /// The stabilising solution `P` (symmetric, positive semi-definite).
    pub p: SMatrix<f64, N, N>,
    /// Doubling steps taken.
    pub iterations: u32,
    /// Relative residual `‖P − (AᵀPA − AᵀPB(R+BᵀPB)⁻¹BᵀPA + Q)‖_F / max(‖P‖_F, ‖Q‖_F)`.
    pub residual: f64,
}

fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

fn sym<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (m + m.transpose()) * 0.5
}

/// `e^A` by scaling and squaring with an 18-term Taylor series (bounded work; accurate to
/// rounding for the small, well-scaled matrices of a sampled plant, `‖A·Ts‖ ≲ 10`).
pub fn expm<const N: usize>(a: &SMatrix<f64, N, N>) -> Result<SMatrix<f64, N, N>, LinalgError> {
    if !all_finite(a) {
        return Err(LinalgError::NonFinite);
    }
    let norm = a.iter().fold(0.0_f64, |m, v| m.max(libm::fabs(*v))) * N as f64;
    let mut s = 0u32;
    let mut scaled = norm;
    while scaled > 0.5 && s < 60 {
        scaled *= 0.5;
        s += 1;
    }
    let x = a * libm::ldexp(1.0, -(s as i32));
    let mut term = SMatrix::<f64, N, N>::identity();
    let mut sum = term;
    for k in 1..=18u32 {
        term = term * x / f64::from(k);
        sum += term;
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    if all_finite(&sum) {
        Ok(sum)
    } else {
        Err(LinalgError::NonFinite)
    }
}

/// Exact zero-order-hold discretisation of `ẋ = A x + B u` over `ts_s`:
/// `Φ = e^(A·Ts)`, `Γ = ∫₀^Ts e^(Aτ)dτ·B`, from the exponential of the block matrix
/// `[[A, B], [0, 0]]·Ts`. `S = N + M` must be given (Rust cannot add const generics yet).
pub fn zoh<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    ts_s: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>), LinalgError> {
    if S != N + M {
        return Err(LinalgError::Singular);
    }
    let mut big = SMatrix::<f64, S, S>::zeros();
    big.fixed_view_mut::<N, N>(0, 0).copy_from(&(a * ts_s));
    big.fixed_view_mut::<N, M>(0, N).copy_from(&(b * ts_s));
    let e = expm(&big)?;
    Ok((
        e.fixed_view::<N, N>(0, 0).into_owned(),
        e.fixed_view::<N, M>(0, N).into_owned(),
    ))
}

/// The DARE residual, relative: see [`DareSolution::residual`].
pub fn dare_residual<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    p: &SMatrix<f64, N, N>,
) -> f64 {
    let bt_p = b.transpose() * p;
    let s = r + bt_p * b;
    let Some(s_inv) = s.try_inverse() else {
        return f64::INFINITY;
    };
    let rhs = a.transpose() * p * a - a.transpose() * bt_p.transpose() * s_inv * bt_p * a + q;
    let scale = p.norm().max(q.norm()).max(f64::MIN_POSITIVE);
    let res = (p - rhs).norm() / scale;
    if res.is_finite() {
        res
    } else {
        f64::INFINITY
    }
}

/// Solves the DARE `P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q` by doubling (module docs), then checks
/// that `A − BK` with `K = (R + BᵀPB)⁻¹BᵀPA` is Schur-stable.
///
/// `Q` must be symmetric positive semi-definite and `R` symmetric positive definite (both are
/// symmetrised). For badly scaled problems use [`dare_scaled`].
pub fn dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<DareSolution<N>, LinalgError> {
    if !(all_finite(a) && all_finite(b) && all_finite(q) && all_finite(r)) {
        return Err(LinalgError::NonFinite);
    }
    let q = sym(q);
    let r = sym(r);
    let r_inv = r.try_inverse().ok_or(LinalgError::Singular)?;
    let eye = SMatrix::<f64, N, N>::identity();
    let mut ak = *a;
    let mut g = sym(&(b * r_inv * b.transpose()));
    let mut h = q;
    let mut change = f64::INFINITY;
    for it in 1..=DARE_MAX_ITERATIONS {
        let w_inv = (eye + g * h).try_inverse().ok_or(LinalgError::Singular)?;
        let a_next = ak * w_inv * ak;
        let g_next = sym(&(g + ak * w_inv * g * ak.transpose()));
        let h_next = sym(&(h + ak.transpose() * h * w_inv * ak));
        if !(all_finite(&a_next) && all_finite(&g_next) && all_finite(&h_next)) {
            return Err(LinalgError::NonFinite);
        }
        let scale = h_next.norm().max(f64::MIN_POSITIVE);
        change = (h_next - h).norm() / scale;
        ak = a_next;
        g = g_next;
        h = h_next;
        if change <= DARE_TOLERANCE {
            let k = lqr_gain(a, b, &r, &h)?;
            if !is_schur_stable(&(a - b * k)) {
                return Err(LinalgError::NotStabilizing);
            }
            return Ok(DareSolution {
                p: h,
                iterations: it,
                residual: dare_residual(a, b, &q, &r, &h),
            });
        }
    }
    Err(LinalgError::NotConverged {
        iterations: DARE_MAX_ITERATIONS,
        change,
    })
}

/// [`dare`] in scaled coordinates `x = diag(sx)·x̃`, `u = diag(su)·ũ`, chosen by the caller so
/// that the scaled states and inputs are of order one (e.g. one encoder count, one count per
/// sample, one newton). The solution is returned in the original units, its residual evaluated
/// there. Every scale must be finite and non-zero.
pub fn dare_scaled<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    sx: &SVector<f64, N>,
    su: &SVector<f64, M>,
) -> Result<DareSolution<N>, LinalgError> {
    if sx
        .iter()
        .chain(su.iter())
        .any(|s| !s.is_finite() || *s == 0.0)
    {
        return Err(LinalgError::Singular);
    }
    let dx = SMatrix::<f64, N, N>::from_diagonal(sx);
    let dx_inv = SMatrix::<f64, N, N>::from_diagonal(&sx.map(|s| 1.0 / s));
    let du = SMatrix::<f64, M, M>::from_diagonal(su);
    let at = dx_inv * a * dx;
    let bt = dx_inv * b * du;
    let qt = dx * q * dx;
    let rt = du * r * du;
    let sol = dare(&at, &bt, &qt, &rt)?;
    let p = sym(&(dx_inv * sol.p * dx_inv));
    Ok(DareSolution {
        p,
        iterations: sol.iterations,
        residual: dare_residual(a, b, q, r, &p),
    })
}

/// The regulator gain `K = (R + BᵀPB)⁻¹BᵀPA` of a DARE solution (`u = −Kx`).
pub fn lqr_gain<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    r: &SMatrix<f64, M, M>,
    p: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, M, N>, LinalgError> {
    let bt_p = b.transpose() * p;
    let s_inv = (r + bt_p * b).try_inverse().ok_or(LinalgError::Singular)?;
    let k = s_inv * bt_p * a;
    if all_finite(&k) {
        Ok(k)
    } else {
        Err(LinalgError::NonFinite)
    }
}

/// True when every eigenvalue of `a` lies strictly inside the unit circle, certified by
/// repeated squaring: `ρ(A) ≤ ‖A^(2^j)‖^(1/2^j)`, so `‖A^(2^j)‖_F < 1` for some `j ≤ 40`
/// proves stability. False for a spectral radius ≥ 1 or for poles so slow that 2⁴⁰ samples do
/// not contract (`ρ > 1 − 1e-12`), and for non-finite input.
pub fn is_schur_stable<const N: usize>(a: &SMatrix<f64, N, N>) -> bool {
    if !all_finite(a) {
        return false;
    }
    let mut m = *a;
    for _ in 0..=40 {
        let n = m.norm();
        if !n.is_finite() || n > 1e150 {
            return false;
        }
        if n < 1.0 {
            return true;
        }
        // Keep the iterate bounded; the ratio test above only needs its norm's growth.
        m = m * m;
    }
    false
}

/// Observer gain by Ackermann's formula for a single-output pair `(A, C)`: the returned `L`
/// places every eigenvalue of `A − L·C` at `z_pole` (a real pole inside the unit circle):
/// `L = (A − z·I)^N · O⁻¹ · e_N` with the observability matrix `O = [C; CA; …; CA^(N−1)]`.
pub fn place_observer_real<const N: usize>(
    a: &SMatrix<f64, N, N>,
    c: &SMatrix<f64, 1, N>,
    z_pole: f64,
) -> Result<SVector<f64, N>, LinalgError> {
    if !(all_finite(a) && all_finite(c) && z_pole.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let mut o = SMatrix::<f64, N, N>::zeros();
    let mut row = *c;
    for i in 0..N {
        o.set_row(i, &row);
        row *= a;
    }
    let o_inv = o.try_inverse().ok_or(LinalgError::Singular)?;
    let shifted = a - SMatrix::<f64, N, N>::identity() * z_pole;
    let mut phi = SMatrix::<f64, N, N>::identity();
    for _ in 0..N {
        phi *= shifted;
    }
    let mut e_n = SVector::<f64, N>::zeros();
    if N > 0 {
        e_n[N - 1] = 1.0;
    }
    let l = phi * o_inv * e_n;
    if all_finite(&l) {
        Ok(l)
    } else {
        Err(LinalgError::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    #[test]
    fn expm_of_rotation_and_diagonal() {
        let a = Matrix2::new(0.0, -1.0, 1.0, 0.0) * 2.0;
        let e = expm(&a).unwrap();
        let (s, c) = (libm::sin(2.0), libm::cos(2.0));
        assert!((e - Matrix2::new(c, -s, s, c)).norm() < 1e-13);
        let d = Matrix2::new(-30.0, 0.0, 0.0, 0.5);
        let e = expm(&d).unwrap();
        assert!((e[(0, 0)] / libm::exp(-30.0) - 1.0).abs() < 1e-9);
        assert!((e[(1, 1)] - libm::exp(0.5)).abs() < 1e-13);
    }

    #[test]
    fn scalar_dare_matches_closed_form() {
        // p = a²p − a²b²p²/(r + b²p) + q  ⇔  b²p² + (r − a²r − q b²)p − q r = 0.
        let (a, b, q, r) = (1.2, 0.5, 2.0, 0.3);
        let sol = dare(
            &SMatrix::<f64, 1, 1>::new(a),
            &SMatrix::<f64, 1, 1>::new(b),
            &SMatrix::<f64, 1, 1>::new(q),
            &SMatrix::<f64, 1, 1>::new(r),
        )
        .unwrap();
        let bq = r - a * a * r - q * b * b;
        let p = (-bq + libm::sqrt(bq * bq + 4.0 * b * b * q * r)) / (2.0 * b * b);
        assert!((sol.p[(0, 0)] - p).abs() < 1e-12 * p);
    }

    #[test]
    fn unstabilisable_pair_is_an_error() {
        // An unstable mode that the input cannot reach and the cost sees.
        let a = Matrix2::new(1.1, 0.0, 0.0, 0.5);
        let b = Vector2::new(0.0, 1.0);
        let q = Matrix2::identity();
        let r = SMatrix::<f64, 1, 1>::new(1.0);
        assert!(dare(&a, &b, &q, &r).is_err());
        assert_eq!(
            dare(&a, &b, &q, &SMatrix::<f64, 1, 1>::new(f64::NAN)),
            Err(LinalgError::NonFinite)
        );
    }

    #[test]
    fn ackermann_places_the_poles() {
        let a = Matrix2::new(1.0, 0.1, 0.0, 1.0);
        let c = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let l = place_observer_real(&a, &c, 0.6).unwrap();
        let cl = a - l * c;
        // Characteristic polynomial (z − 0.6)²: trace 1.2, determinant 0.36.
        assert!((cl.trace() - 1.2).abs() < 1e-12);
        assert!((cl.determinant() - 0.36).abs() < 1e-12);
    }

    #[test]
    fn schur_certificate() {
        assert!(is_schur_stable(&Matrix2::new(0.99, 5.0, 0.0, 0.9)));
        assert!(!is_schur_stable(&Matrix2::new(1.0, 0.0, 0.0, 0.5)));
        assert!(!is_schur_stable(&Matrix2::new(0.5, 0.0, 0.0, -1.01)));
        assert!(!is_schur_stable(&Matrix2::new(f64::NAN, 0.0, 0.0, 0.0)));
    }
}
