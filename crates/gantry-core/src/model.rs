//! The rigid-assumed Lagrangian plant in `q = (x, θ, h)` (full nonlinear, no small-angle terms).
//!
//! Derived in `docs/MODEL.md` from
//! `T = ½m1ẋ1² + ½m2ẋ2² + ½mbẋ² + ½Jbθ̇² + ½mh[(ẋ + ḣsinθ + hθ̇cosθ)² + (ḣcosθ − hθ̇sinθ)²]`,
//! `U = ½krθ² + ½kL·L_b²(√(1+θ²) − 1)²`, generalized forces
//! `Q = (F1 + F2, (L_b/2)(F2 − F1), F_h)` with `F_i = u_i − f_i − d_i`.
//! The result is `M(q)q̈ + c(q, q̇) = Q`, where `c` holds the Coriolis, centripetal and spring
//! terms. The plant is a pure function of its state; the state lives with the caller.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::params::PlantParams;

/// Generalized state of the plant: positions `q = (x, θ, h)` in (m, rad, m) and velocities
/// `q̇ = (ẋ, θ̇, ḣ)` in (m/s, rad/s, m/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantState {
    /// `(x, θ, h)`: beam midpoint position (m), beam rotation (rad), end-effector offset along
    /// the beam from its midpoint, positive toward motor 2 (m).
    pub q: Vector3<f64>,
    /// `(ẋ, θ̇, ḣ)` in (m/s, rad/s, m/s).
    pub qd: Vector3<f64>,
}

impl PlantState {
    /// A state at rest with the given positions.
    pub fn at_rest(x_m: f64, theta_rad: f64, h_m: f64) -> Self {
        Self {
            q: Vector3::new(x_m, theta_rad, h_m),
            qd: Vector3::zeros(),
        }
    }

    /// The state as a flat array `(x, θ, h, ẋ, θ̇, ḣ)`.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.q[0], self.q[1], self.q[2], self.qd[0], self.qd[1], self.qd[2],
        ]
    }

    /// The state from a flat array `(x, θ, h, ẋ, θ̇, ḣ)`.
    pub fn from_array(s: &[f64; 6]) -> Self {
        Self {
            q: Vector3::new(s[0], s[1], s[2]),
            qd: Vector3::new(s[3], s[4], s[5]),
        }
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }
}

/// How the end-effector moves along the beam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndEffectorInput {
    /// An ideal Y axis (the paper's assumption): `h`, `ḣ`, `ḧ` are imposed, in m, m/s, m/s².
    /// The state's `h`, `ḣ` are ignored in favour of these.
    Prescribed {
        /// Position along the beam, m.
        h_m: f64,
        /// Velocity along the beam, m/s.
        hd_mps: f64,
        /// Acceleration along the beam, m/s².
        hdd_mps2: f64,
    },
    /// The end-effector is driven by its own force `F_h` along the beam, N.
    Force {
        /// Force along the beam, N.
        force_n: f64,
    },
}

/// Everything that drives the plant at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantInputs {
    /// Motor force commands `(u1, u2)` after saturation, N.
    pub motor_force_n: [f64; 2],
    /// Additive disturbance forces `(d1, d2)` on the motors, N (`F_i = u_i − f_i − d_i`).
    pub disturbance_n: [f64; 2],
    /// End-effector motion or force.
    pub end_effector: EndEffectorInput,
}

impl PlantInputs {
    /// Motor forces only, no disturbance, end-effector free with no force.
    pub fn forces(u: [f64; 2]) -> Self {
        Self {
            motor_force_n: u,
            disturbance_n: [0.0; 2],
            end_effector: EndEffectorInput::Force { force_n: 0.0 },
        }
    }
}

/// Generalized accelerations and the end-effector force that goes with them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantAccel {
    /// `q̈ = (ẍ, θ̈, ḧ)` in (m/s², rad/s², m/s²). Non-finite when the inputs were.
    pub qdd: Vector3<f64>,
    /// Force along the beam on the end-effector, N: the input for [`EndEffectorInput::Force`],
    /// the force the ideal Y axis must exert for [`EndEffectorInput::Prescribed`].
    pub end_effector_force_n: f64,
    /// Friction forces `(f1, f2)` of the motors at this state, N.
    pub friction_n: [f64; 2],
}

/// Motor positions (or velocities) from beam coordinates: `x1 = x − (L_b/2)θ`,
/// `x2 = x + (L_b/2)θ` (the map `P⁻¹`).
#[inline]
pub fn motor_from_beam(lb_m: f64, x: f64, theta: f64) -> [f64; 2] {
    let l = 0.5 * lb_m;
    [x - l * theta, x + l * theta]
}

/// Beam coordinates `(x, θ)` from motor positions (or velocities): the map `P`.
#[inline]
pub fn beam_from_motor(lb_m: f64, x1: f64, x2: f64) -> [f64; 2] {
    [0.5 * (x1 + x2), (x2 - x1) / lb_m]
}

/// Regularised sign `tanh(v / w)`; `w ≤ 0` (or non-finite) gives the exact sign with `sign(0) = 0`.
///
/// The plant uses a width `w > 0` so the ODE right-hand side is Lipschitz for fixed-step RK4.
#[inline]
pub fn smooth_sign(v: f64, width: f64) -> f64 {
    // `width` finite and > 0 (NaN fails both tests).
    if width > 0.0 && width < f64::INFINITY {
        libm::tanh(v / width)
    } else if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Friction of both motors at motor velocities `v` (m/s): `f_i = B_i·v_i + A_i·sign(v_i)`, N.
#[inline]
pub fn friction_n(p: &PlantParams, v_mps: [f64; 2]) -> [f64; 2] {
    let w = p.friction_width_mps;
    [
        p.viscous_n_s_per_m[0] * v_mps[0] + p.coulomb_n[0] * smooth_sign(v_mps[0], w),
        p.viscous_n_s_per_m[1] * v_mps[1] + p.coulomb_n[1] * smooth_sign(v_mps[1], w),
    ]
}

/// `s = √(1+θ²)` and the cancellation-free `1 − 1/s = θ²/(s(s+1))`.
#[inline]
fn tensile_terms(theta: f64) -> (f64, f64) {
    let t2 = theta * theta;
    let s = libm::sqrt(1.0 + t2);
    (s, t2 / (s * (s + 1.0)))
}

/// The 3×3 mass matrix `M(q)`, kg / kg·m / kg·m².
pub fn mass_matrix(p: &PlantParams, q: &Vector3<f64>) -> Matrix3<f64> {
    let (st, ct) = libm::sincos(q[1]);
    mass_matrix_sc(p, q[2], st, ct)
}

/// [`mass_matrix`] at `h` (m) with `sinθ`, `cosθ` given (one `sincos` per plant evaluation).
#[inline]
fn mass_matrix_sc(p: &PlantParams, h: f64, st: f64, ct: f64) -> Matrix3<f64> {
    let l = 0.5 * p.lb_m;
    let m11 = p.m1_kg + p.m2_kg + p.mb_kg + p.mh_kg;
    let m12 = (p.m2_kg - p.m1_kg) * l + p.mh_kg * h * ct;
    let m13 = p.mh_kg * st;
    let m22 = (p.m1_kg + p.m2_kg) * l * l + p.jb_kgm2() + p.mh_kg * h * h;
    let m33 = p.mh_kg;
    Matrix3::new(m11, m12, m13, m12, m22, 0.0, m13, 0.0, m33)
}

/// Velocity-product and spring terms `c(q, q̇)` of `M q̈ + c = Q`.
///
/// `c1 = mh(2cosθ·θ̇ḣ − hθ̇²sinθ)`, `c2 = 2mh·hḣθ̇ + kr·θ + kL·L_b²(1 − 1/√(1+θ²))θ`,
/// `c3 = −mh·hθ̇²`.
pub fn bias_forces(p: &PlantParams, q: &Vector3<f64>, qd: &Vector3<f64>) -> Vector3<f64> {
    let (st, ct) = libm::sincos(q[1]);
    bias_forces_sc(p, q, qd, st, ct)
}

/// [`bias_forces`] with `sinθ`, `cosθ` given.
#[inline]
fn bias_forces_sc(
    p: &PlantParams,
    q: &Vector3<f64>,
    qd: &Vector3<f64>,
    st: f64,
    ct: f64,
) -> Vector3<f64> {
    let (theta, h) = (q[1], q[2]);
    let (thd, hd) = (qd[1], qd[2]);
    let (_, one_minus_inv_s) = tensile_terms(theta);
    let mh = p.mh_kg;
    Vector3::new(
        mh * (2.0 * ct * thd * hd - h * thd * thd * st),
        2.0 * mh * h * hd * thd
            + p.kr_nm_per_rad * theta
            + p.kl_n_per_m * p.lb_m * p.lb_m * one_minus_inv_s * theta,
        -mh * h * thd * thd,
    )
}

/// [`mass_matrix`] and [`bias_forces`] together, with one `sincos` for both: the same numbers,
/// to the bit, as the two calls (a caller that needs both per evaluation saves a `sincos`).
#[inline]
pub fn mass_matrix_and_bias_forces(
    p: &PlantParams,
    q: &Vector3<f64>,
    qd: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    let (st, ct) = libm::sincos(q[1]);
    (
        mass_matrix_sc(p, q[2], st, ct),
        bias_forces_sc(p, q, qd, st, ct),
    )
}

/// Generalized forces `Q = ((F1 + F2), (L_b/2)(F2 − F1), F_h)` from the net motor forces
/// `F = (F1, F2)` (N) and the end-effector force `F_h` (N).
#[inline]
pub fn generalized_forces(p: &PlantParams, f_n: [f64; 2], f_h_n: f64) -> Vector3<f64> {
    Vector3::new(f_n[0] + f_n[1], 0.5 * p.lb_m * (f_n[1] - f_n[0]), f_h_n)
}

/// Generalized accelerations of the full nonlinear plant for a state and inputs.
///
/// Never panics: a singular or non-finite system gives non-finite accelerations, which the
/// caller is expected to detect. A caller that evaluates the plant many times with the same
/// parameters (an integrator) builds [`PlantCoeffs`] once and calls
/// [`PlantCoeffs::accelerations`]: the same numbers, to the bit.
#[inline]
pub fn accelerations(p: &PlantParams, s: &PlantState, inp: &PlantInputs) -> PlantAccel {
    PlantCoeffs::new(p).accelerations(s, inp)
}

/// The terms of the plant that depend on its parameters only, computed once (the masses of
/// `M(q)` without the end-effector's `h`-terms, `2mh`, `kL·L_b²`, the friction width test)
/// instead of at every evaluation. Each is the same floating-point expression, evaluated in the
/// same order, as in [`mass_matrix`], [`bias_forces`] and [`friction_n`], so
/// [`PlantCoeffs::accelerations`] is [`accelerations`] to the bit (`tests/equivalence.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantCoeffs {
    p: PlantParams,
    /// `L_b/2`, m.
    l: f64,
    /// `M11 = m1 + m2 + mb + mh`, kg.
    m11: f64,
    /// `(m2 − m1)·L_b/2`, the `h`-free part of `M12`, kg·m.
    m12_0: f64,
    /// `(m1 + m2)(L_b/2)² + J_b`, the `h`-free part of `M22`, kg·m².
    m22_0: f64,
    /// `2·mh`, kg.
    two_mh: f64,
    /// `kL·L_b²`, N·m.
    kl_lb2: f64,
    /// The friction width is finite and > 0 (`tanh` sign), else the exact sign.
    smooth: bool,
}

impl PlantCoeffs {
    /// The coefficients of `p`.
    #[inline]
    pub fn new(p: &PlantParams) -> Self {
        let l = 0.5 * p.lb_m;
        let w = p.friction_width_mps;
        Self {
            p: *p,
            l,
            m11: p.m1_kg + p.m2_kg + p.mb_kg + p.mh_kg,
            m12_0: (p.m2_kg - p.m1_kg) * l,
            m22_0: (p.m1_kg + p.m2_kg) * l * l + p.jb_kgm2(),
            two_mh: 2.0 * p.mh_kg,
            kl_lb2: p.kl_n_per_m * p.lb_m * p.lb_m,
            smooth: w > 0.0 && w < f64::INFINITY,
        }
    }

    /// The parameters these coefficients are of.
    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    /// [`smooth_sign`] with this plant's width (its validity tested once).
    #[inline(always)]
    fn sign(&self, v: f64) -> f64 {
        if self.smooth {
            libm::tanh(v / self.p.friction_width_mps)
        } else {
            smooth_sign(v, 0.0)
        }
    }

    /// [`accelerations`] for these parameters.
    #[inline]
    pub fn accelerations(&self, s: &PlantState, inp: &PlantInputs) -> PlantAccel {
        let p = &self.p;
        let l = self.l;
        let (theta, mut h) = (s.q[1], s.q[2]);
        let (xd, thd, mut hd) = (s.qd[0], s.qd[1], s.qd[2]);
        let prescribed = match inp.end_effector {
            EndEffectorInput::Prescribed {
                h_m,
                hd_mps,
                hdd_mps2,
            } => {
                h = h_m;
                hd = hd_mps;
                Some(hdd_mps2)
            }
            EndEffectorInput::Force { .. } => None,
        };
        let v = [xd - l * thd, xd + l * thd];
        let fr = [
            p.viscous_n_s_per_m[0] * v[0] + p.coulomb_n[0] * self.sign(v[0]),
            p.viscous_n_s_per_m[1] * v[1] + p.coulomb_n[1] * self.sign(v[1]),
        ];
        let net = [
            inp.motor_force_n[0] - fr[0] - inp.disturbance_n[0],
            inp.motor_force_n[1] - fr[1] - inp.disturbance_n[1],
        ];
        // One sincos for the mass matrix and the bias forces (the cost of a plant evaluation).
        let (st, ct) = libm::sincos(theta);
        let mh = p.mh_kg;
        // M(q) (symmetric; M23 = 0, M33 = mh), as mass_matrix_sc.
        let m12 = self.m12_0 + mh * h * ct;
        let m13 = mh * st;
        let m22 = self.m22_0 + mh * h * h;
        // c(q, q̇), as bias_forces_sc.
        let (_, one_minus_inv_s) = tensile_terms(theta);
        let c1 = mh * (2.0 * ct * thd * hd - h * thd * thd * st);
        let c2 = self.two_mh * h * hd * thd
            + p.kr_nm_per_rad * theta
            + self.kl_lb2 * one_minus_inv_s * theta;
        let c3 = -mh * h * thd * thd;
        // Q, as generalized_forces.
        let g1 = net[0] + net[1];
        let g2 = l * (net[1] - net[0]);
        match prescribed {
            Some(hdd) => {
                // Rows x and θ with ḧ known; row h then gives the constraint force F_h.
                let a = Matrix2::new(self.m11, m12, m12, m22);
                let rhs = Vector2::new(g1 - c1 - m13 * hdd, g2 - c2);
                let xt = solve2(&a, &rhs);
                let f_h = m13 * xt[0] + mh * hdd + c3;
                PlantAccel {
                    qdd: Vector3::new(xt[0], xt[1], hdd),
                    end_effector_force_n: f_h,
                    friction_n: fr,
                }
            }
            None => {
                let f_h = match inp.end_effector {
                    EndEffectorInput::Force { force_n } => force_n,
                    EndEffectorInput::Prescribed { .. } => 0.0,
                };
                let m = Matrix3::new(self.m11, m12, m13, m12, m22, 0.0, m13, 0.0, mh);
                let gq = Vector3::new(g1, g2, f_h);
                let c = Vector3::new(c1, c2, c3);
                let qdd = match m.cholesky() {
                    Some(ch) => ch.solve(&(gq - c)),
                    None => Vector3::repeat(f64::NAN),
                };
                PlantAccel {
                    qdd,
                    end_effector_force_n: f_h,
                    friction_n: fr,
                }
            }
        }
    }
}

/// Solves a 2×2 system by Cramer's rule; a singular matrix gives NaN.
#[inline]
pub(crate) fn solve2(a: &Matrix2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    if det == 0.0 || !det.is_finite() {
        return Vector2::repeat(f64::NAN);
    }
    Vector2::new(
        (b[0] * a[(1, 1)] - a[(0, 1)] * b[1]) / det,
        (a[(0, 0)] * b[1] - a[(1, 0)] * b[0]) / det,
    )
}

/// Time derivative of the flat state `(x, θ, h, ẋ, θ̇, ḣ)`; for a prescribed end-effector the
/// `h` and `ḣ` rows follow the prescription.
pub fn state_derivative(p: &PlantParams, s: &[f64; 6], inp: &PlantInputs) -> [f64; 6] {
    let st = PlantState::from_array(s);
    let a = accelerations(p, &st, inp);
    let hd = match inp.end_effector {
        EndEffectorInput::Prescribed { hd_mps, .. } => hd_mps,
        EndEffectorInput::Force { .. } => s[5],
    };
    [s[3], s[4], hd, a.qdd[0], a.qdd[1], a.qdd[2]]
}

/// Kinetic energy `T = ½ q̇ᵀ M(q) q̇`, J.
pub fn kinetic_energy(p: &PlantParams, s: &PlantState) -> f64 {
    0.5 * s.qd.dot(&(mass_matrix(p, &s.q) * s.qd))
}

/// Potential energy `U = ½kr·θ² + ½kL·L_b²(√(1+θ²) − 1)²`, J.
pub fn potential_energy(p: &PlantParams, s: &PlantState) -> f64 {
    let theta = s.q[1];
    let (s_, _) = tensile_terms(theta);
    let stretch = theta * theta / (s_ + 1.0); // = √(1+θ²) − 1 without cancellation
    0.5 * p.kr_nm_per_rad * theta * theta + 0.5 * p.kl_n_per_m * p.lb_m * p.lb_m * stretch * stretch
}

/// Total mechanical energy `T + U`, J.
pub fn energy(p: &PlantParams, s: &PlantState) -> f64 {
    kinetic_energy(p, s) + potential_energy(p, s)
}

/// Kinetic energy computed straight from the definition in `docs/MODEL.md` (body velocities),
/// independent of [`mass_matrix`]; used to cross-check the model.
pub fn kinetic_energy_from_bodies(p: &PlantParams, s: &PlantState) -> f64 {
    let (x_d, th, h) = (s.qd[0], s.q[1], s.q[2]);
    let (thd, hd) = (s.qd[1], s.qd[2]);
    let v = motor_from_beam(p.lb_m, x_d, thd);
    let (st, ct) = (libm::sin(th), libm::cos(th));
    let vhx = x_d + hd * st + h * thd * ct;
    let vhy = hd * ct - h * thd * st;
    0.5 * p.m1_kg * v[0] * v[0]
        + 0.5 * p.m2_kg * v[1] * v[1]
        + 0.5 * p.mb_kg * x_d * x_d
        + 0.5 * p.jb_kgm2() * thd * thd
        + 0.5 * p.mh_kg * (vhx * vhx + vhy * vhy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mass_matrix_matches_body_energy() {
        let p = PlantParams::paper();
        let s = PlantState {
            q: Vector3::new(0.1, 0.03, -0.2),
            qd: Vector3::new(0.5, -0.7, 0.9),
        };
        assert_relative_eq!(
            kinetic_energy(&p, &s),
            kinetic_energy_from_bodies(&p, &s),
            max_relative = 1e-13
        );
    }

    /// The combined function is the two separate ones, to the bit (one `sincos` shared).
    #[test]
    fn mass_matrix_and_bias_forces_equal_the_separate_functions_to_the_bit() {
        let p = PlantParams::paper_true_bench();
        for (th, h) in [(0.0, 0.0), (0.03, -0.2), (-1.3, 0.37), (2.9, 1e-9)] {
            let q = Vector3::new(0.1, th, h);
            let qd = Vector3::new(0.5, -0.7, 0.9);
            let (m, c) = mass_matrix_and_bias_forces(&p, &q, &qd);
            assert_eq!(m, mass_matrix(&p, &q));
            assert_eq!(c, bias_forces(&p, &q, &qd));
        }
    }

    #[test]
    fn motor_beam_maps_invert() {
        let [x1, x2] = motor_from_beam(0.8, 0.3, 1e-3);
        let [x, th] = beam_from_motor(0.8, x1, x2);
        assert_relative_eq!(x, 0.3, max_relative = 1e-15);
        assert_relative_eq!(th, 1e-3, max_relative = 1e-12);
    }

    #[test]
    fn nan_input_gives_nan_not_panic() {
        let p = PlantParams::paper();
        let s = PlantState::at_rest(0.0, 0.0, 0.0);
        let a = accelerations(&p, &s, &PlantInputs::forces([f64::NAN, 0.0]));
        assert!(!a.qdd[0].is_finite());
    }
}
