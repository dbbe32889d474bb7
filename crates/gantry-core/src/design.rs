//! The control-design (small-angle) model and its linear-in-parameters regressor.
//!
//! With `sinθ ≈ 0`, `cosθ ≈ 1`, `θ² ≈ 0` and the end-effector row dropped, the plant becomes
//! (Eq. 14 with errata 4–5 applied)
//!
//! `M(h)ẏ2 + [H + P⁻ᵀB P⁻¹]y2 + K y1 + P⁻ᵀA·S(P⁻¹y2) = v − d`,  `v = P⁻ᵀu`,
//!
//! with `y1 = (x, θ)`, `y2 = (ẋ, θ̇)`,
//! `M = [[m1+m2+mb+mh, (m2−m1)L_b/2 + mh·h], [·, (m1+m2)L_b²/4 + mb·L_b²/12 + mh·h²]]`,
//! `H = [[0, 2mh·ḣ], [0, 2mh·h·ḣ]]`, `K = diag(0, kr)`. The left side is linear in
//! `ξ = (m1, m2, mb, mh, B1, B2, A1, A2, kr)`: it equals `Φ(y1, y2, a, h, ḣ)·ξ` with `a = ẏ2`,
//! where `Φ = Ξᵀ` is the 2×9 regressor of [`regressor`].

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

use crate::model::{smooth_sign, solve2};

/// The 2×9 regressor `Ξᵀ`: rows are the `x` force and the `θ` torque, columns the entries of ξ.
pub type Regressor = SMatrix<f64, 2, 9>;

/// A parameter vector `ξ` of nine entries (see [`crate::params::XI_NAMES`]).
pub type Xi = SVector<f64, 9>;

/// Signals the control-design model depends on, in beam coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DesignSignals {
    /// `y1 = (x, θ)` in (m, rad).
    pub y1: Vector2<f64>,
    /// `y2 = (ẋ, θ̇)` in (m/s, rad/s).
    pub y2: Vector2<f64>,
    /// Acceleration-like argument `a` in (m/s², rad/s²): `ẏ2` for the model, `ẏ2eq` in ARSCR.
    pub a: Vector2<f64>,
    /// End-effector offset along the beam, m.
    pub h_m: f64,
    /// End-effector velocity along the beam, m/s.
    pub hd_mps: f64,
}

/// The regressor `Φ = Ξᵀ` so that `Φ·ξ` is the left-hand side of the control-design model:
/// `M(ξ,h)·a + [H(ξ,ḣ,h) + P⁻ᵀB P⁻¹]y2 + K y1 + P⁻ᵀA·S(P⁻¹y2)`.
///
/// `lb_m` is the motor distance `L_b` (m); `sign_width_mps` the velocity scale of the Coulomb
/// sign (`≤ 0` for the exact sign), see [`smooth_sign`].
///
/// Columns (with `ℓ = L_b/2`, motor accelerations `a1,2 = a_x ∓ ℓ·a_θ`, motor velocities
/// `v1,2 = ẋ ∓ ℓ·θ̇`, `s_i = sign(v_i)`):
/// `m1: (a1, −ℓa1)`, `m2: (a2, ℓa2)`, `mb: (a_x, L_b²/12·a_θ)`,
/// `mh: (a_x + h·a_θ + 2ḣθ̇, h·a_x + h²·a_θ + 2hḣθ̇)`, `B1: (v1, −ℓv1)`, `B2: (v2, ℓv2)`,
/// `A1: (s1, −ℓs1)`, `A2: (s2, ℓs2)`, `kr: (0, θ)`.
pub fn regressor(lb_m: f64, sign_width_mps: f64, s: &DesignSignals) -> Regressor {
    let l = 0.5 * lb_m;
    let (ax, at) = (s.a[0], s.a[1]);
    let (xd, thd) = (s.y2[0], s.y2[1]);
    let (h, hd) = (s.h_m, s.hd_mps);
    let a1 = ax - l * at;
    let a2 = ax + l * at;
    let v1 = xd - l * thd;
    let v2 = xd + l * thd;
    let s1 = smooth_sign(v1, sign_width_mps);
    let s2 = smooth_sign(v2, sign_width_mps);
    let cor = 2.0 * hd * thd;
    #[rustfmt::skip]
    let phi = Regressor::from_row_slice(&[
        a1,      a2,     ax,                        ax + h * at + cor,             v1,      v2,     s1,      s2,     0.0,
        -l * a1, l * a2, lb_m * lb_m / 12.0 * at,   h * ax + h * h * at + h * cor, -l * v1, l * v2, -l * s1, l * s2, s.y1[1],
    ]);
    phi
}

/// The design model's mass matrix `M(ξ, h)` (kg, kg·m, kg·m²).
pub fn mass_matrix(xi: &Xi, lb_m: f64, h_m: f64) -> Matrix2<f64> {
    let l = 0.5 * lb_m;
    let (m1, m2, mb, mh) = (xi[0], xi[1], xi[2], xi[3]);
    let m12 = (m2 - m1) * l + mh * h_m;
    Matrix2::new(
        m1 + m2 + mb + mh,
        m12,
        m12,
        (m1 + m2) * l * l + mb * lb_m * lb_m / 12.0 + mh * h_m * h_m,
    )
}

/// The design model's left-hand side written out term by term (not through the regressor):
/// `M·a + [H + P⁻ᵀB P⁻¹]y2 + K y1 + P⁻ᵀA·S(P⁻¹y2)`, in (N, N·m).
pub fn forces(xi: &Xi, lb_m: f64, sign_width_mps: f64, s: &DesignSignals) -> Vector2<f64> {
    let m = mass_matrix(xi, lb_m, s.h_m);
    let mh = xi[3];
    let hmat = Matrix2::new(0.0, 2.0 * mh * s.hd_mps, 0.0, 2.0 * mh * s.h_m * s.hd_mps);
    let pinv = p_inv(lb_m);
    let pinv_t = pinv.transpose();
    let b = Matrix2::new(xi[4], 0.0, 0.0, xi[5]);
    let v = pinv * s.y2;
    let sv = Vector2::new(
        smooth_sign(v[0], sign_width_mps),
        smooth_sign(v[1], sign_width_mps),
    );
    let a = Vector2::new(xi[6] * sv[0], xi[7] * sv[1]);
    let k = Vector2::new(0.0, xi[8] * s.y1[1]);
    m * s.a + (hmat + pinv_t * b * pinv) * s.y2 + k + pinv_t * a
}

/// Accelerations `ẏ2` of the design model for an equivalent input `v` and uncertainty `d`
/// (N, N·m): solves `M ẏ2 = v − d − (rest)` at the signals `s` (whose `a` is ignored).
/// Non-finite on a singular `M`.
pub fn accelerations(
    xi: &Xi,
    lb_m: f64,
    sign_width_mps: f64,
    s: &DesignSignals,
    v: Vector2<f64>,
    d: Vector2<f64>,
) -> Vector2<f64> {
    let at_rest = DesignSignals {
        a: Vector2::zeros(),
        ..*s
    };
    let rest = forces(xi, lb_m, sign_width_mps, &at_rest);
    solve2(&mass_matrix(xi, lb_m, s.h_m), &(v - d - rest))
}

/// `P = [[½, ½], [−1/L_b, 1/L_b]]`: motor coordinates to beam coordinates.
pub fn p_matrix(lb_m: f64) -> Matrix2<f64> {
    Matrix2::new(0.5, 0.5, -1.0 / lb_m, 1.0 / lb_m)
}

/// `P⁻¹ = [[1, −L_b/2], [1, L_b/2]]`: beam coordinates to motor coordinates.
pub fn p_inv(lb_m: f64) -> Matrix2<f64> {
    let l = 0.5 * lb_m;
    Matrix2::new(1.0, -l, 1.0, l)
}

/// Motor forces from the equivalent input: `u = Pᵀv`, i.e. `u1 = v_x/2 − v_θ/L_b`,
/// `u2 = v_x/2 + v_θ/L_b` (N from N, N·m).
#[inline]
pub fn motor_forces_from_v(lb_m: f64, v: Vector2<f64>) -> [f64; 2] {
    [0.5 * v[0] - v[1] / lb_m, 0.5 * v[0] + v[1] / lb_m]
}

/// Equivalent input from motor forces: `v = P⁻ᵀu = (u1 + u2, (L_b/2)(u2 − u1))`.
#[inline]
pub fn v_from_motor_forces(lb_m: f64, u: [f64; 2]) -> Vector2<f64> {
    Vector2::new(u[0] + u[1], 0.5 * lb_m * (u[1] - u[0]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PAPER_XI;
    use approx::assert_relative_eq;

    #[test]
    fn p_and_inverse() {
        let p = p_matrix(0.8);
        let pi = p_inv(0.8);
        assert_relative_eq!(p * pi, Matrix2::identity(), epsilon = 1e-15);
        let v = Vector2::new(10.0, -3.0);
        let u = motor_forces_from_v(0.8, v);
        assert_relative_eq!(v_from_motor_forces(0.8, u), v, epsilon = 1e-12);
    }

    #[test]
    fn regressor_equals_written_out_model() {
        let xi = Xi::from_row_slice(&PAPER_XI);
        let s = DesignSignals {
            y1: Vector2::new(0.1, 2e-4),
            y2: Vector2::new(0.3, -0.01),
            a: Vector2::new(1.5, 0.2),
            h_m: 0.13,
            hd_mps: -0.4,
        };
        let lhs = regressor(0.8, 1e-3, &s) * xi;
        let rhs = forces(&xi, 0.8, 1e-3, &s);
        assert_relative_eq!(lhs, rhs, max_relative = 1e-12);
    }
}
