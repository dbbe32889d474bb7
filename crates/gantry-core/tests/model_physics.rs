//! Physics checks of the plant and the control-design model.
//!
//! Each test compares the model against something computed independently: the Lagrangian
//! differentiated numerically, conservation of energy, symmetry, and the regressor written out
//! term by term.

use gantry_core::design::{self, DesignSignals, Xi};
use gantry_core::model::{
    self, accelerations, energy, motor_from_beam, EndEffectorInput, PlantInputs, PlantState,
};
use gantry_core::params::{PlantParams, PAPER_XI};
use nalgebra::{Matrix3, Vector2, Vector3};
use proptest::prelude::*;

type C = num_complex::Complex64;

/// The Lagrangian `L = T − U` written from the body definitions of `docs/MODEL.md`, in complex
/// arithmetic so that derivatives in `q` can be taken by the complex step (no cancellation):
/// motors at `x ∓ (L_b/2)θ`, the beam's centre at `x` turning at `θ̇`, the end-effector at
/// `(x + h·sinθ, h·cosθ)`; springs `½kr·θ²` and `½kL·L_b²(√(1+θ²) − 1)²`.
fn lagrangian_c(p: &PlantParams, q: [C; 3], qd: [f64; 3]) -> C {
    let l = 0.5 * p.lb_m;
    // x is cyclic: L does not depend on it.
    let [_x, th, h] = q;
    let [xd, thd, hd] = qd;
    let jb = p.mb_kg * p.lb_m * p.lb_m / 12.0;
    let v1 = xd - l * thd;
    let v2 = xd + l * thd;
    // End-effector velocity: time derivative of (x + h sinθ, h cosθ).
    let vhx = th.sin() * hd + h * th.cos() * thd + xd;
    let vhy = th.cos() * hd - h * th.sin() * thd;
    let t = (vhx * vhx + vhy * vhy) * (0.5 * p.mh_kg)
        + 0.5 * (p.m1_kg * v1 * v1 + p.m2_kg * v2 * v2 + p.mb_kg * xd * xd + jb * thd * thd);
    let stretch = (th * th + 1.0).sqrt() - 1.0;
    let u = th * th * (0.5 * p.kr_nm_per_rad)
        + stretch * stretch * (0.5 * p.kl_n_per_m * p.lb_m * p.lb_m);
    t - u
}

fn lagrangian(p: &PlantParams, q: &Vector3<f64>, qd: &Vector3<f64>) -> f64 {
    lagrangian_c(
        p,
        [C::from(q[0]), C::from(q[1]), C::from(q[2])],
        [qd[0], qd[1], qd[2]],
    )
    .re
}

/// Complex-step derivative of `L` along direction `dir` in `q`: `Im L(q + i·η·dir)/η`, exact to
/// rounding for this analytic function.
fn dl_dq_along(p: &PlantParams, q: &Vector3<f64>, qd: &Vector3<f64>, dir: &Vector3<f64>) -> f64 {
    let eta = 1e-30;
    let qc = [0, 1, 2].map(|i| C::new(q[i], eta * dir[i]));
    lagrangian_c(p, qc, [qd[0], qd[1], qd[2]]).im / eta
}

fn unit(i: usize) -> Vector3<f64> {
    let mut e = Vector3::zeros();
    e[i] = 1.0;
    e
}

/// Accelerations from Lagrange's equations `d/dt ∂L/∂q̇ − ∂L/∂q = Q`, evaluated numerically.
/// `prescribed_hdd`: when set, the third equation is dropped and `ḧ` is imposed.
fn lagrange_accel(
    p: &PlantParams,
    q: &Vector3<f64>,
    qd: &Vector3<f64>,
    gen_force: &Vector3<f64>,
    prescribed_hdd: Option<f64>,
) -> Vector3<f64> {
    // Mass matrix: ∂²L/∂q̇_i∂q̇_j, exact for a quadratic form with unit steps.
    let mut m = Matrix3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            let f = |a: f64, b: f64| lagrangian(p, q, &(qd + unit(i) * a + unit(j) * b));
            m[(i, j)] = (f(1.0, 1.0) - f(1.0, -1.0) - f(-1.0, 1.0) + f(-1.0, -1.0)) / 4.0;
        }
    }
    // Σ_j ∂²L/∂q̇_i∂q_j·q̇_j: the q-derivative along q̇ of ∂L/∂q̇_i, where ∂L/∂q̇_i is an exact
    // unit-step central difference (L is quadratic in q̇) and the q-derivative a complex step.
    let mut rhs = Vector3::zeros();
    for i in 0..3 {
        let mixed =
            0.5 * (dl_dq_along(p, q, &(qd + unit(i)), qd) - dl_dq_along(p, q, &(qd - unit(i)), qd));
        let dl_dq = dl_dq_along(p, q, qd, &unit(i));
        rhs[i] = gen_force[i] - mixed + dl_dq;
    }
    match prescribed_hdd {
        None => m.lu().solve(&rhs).expect("regular mass matrix"),
        Some(hdd) => {
            let a = nalgebra::Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
            let b = Vector2::new(rhs[0] - m[(0, 2)] * hdd, rhs[1] - m[(1, 2)] * hdd);
            let x = a.lu().solve(&b).expect("regular");
            Vector3::new(x[0], x[1], hdd)
        }
    }
}

/// Generalized forces from virtual work `δW = F1·δx1 + F2·δx2 + F_h·δh`, with `∂x_i/∂q_j`
/// taken numerically from the motor map `gantry_core::model::motor_from_beam`.
fn virtual_work_forces(p: &PlantParams, q: &Vector3<f64>, f: [f64; 2], fh: f64) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for j in 0..3 {
        let dx = |e: f64| {
            let qq = q + unit(j) * e;
            motor_from_beam(p.lb_m, qq[0], qq[1])
        };
        // The motor map is linear in q: a unit-step central difference is exact.
        let d1 = 0.5 * (dx(1.0)[0] - dx(-1.0)[0]);
        let d2 = 0.5 * (dx(1.0)[1] - dx(-1.0)[1]);
        out[j] = f[0] * d1 + f[1] * d2 + if j == 2 { fh } else { 0.0 };
    }
    out
}

fn random_params(mut r: impl FnMut() -> f64) -> PlantParams {
    PlantParams {
        m1_kg: 10.0 + 40.0 * r(),
        m2_kg: 10.0 + 40.0 * r(),
        mb_kg: 1.0 + 10.0 * r(),
        mh_kg: 0.5 + 5.0 * r(),
        viscous_n_s_per_m: [100.0 * r(), 100.0 * r()],
        coulomb_n: [100.0 * r(), 100.0 * r()],
        kr_nm_per_rad: 2.0e4 * r(),
        kl_n_per_m: 1e8 * r(),
        lb_m: 0.3 + r(),
        friction_width_mps: 1e-3 + 1e-2 * r(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The coded equations of motion equal Lagrange's equations differentiated numerically,
    /// for random parameters, states and forces, with the end-effector moving (free with its
    /// own force, and prescribed).
    #[test]
    fn equations_of_motion_match_numerical_lagrangian(
        seeds in proptest::collection::vec(0.0f64..1.0, 10),
        q in (-0.5f64..0.5, -0.3f64..0.3, -0.4f64..0.4),
        qd in (-2.0f64..2.0, -3.0f64..3.0, -2.0f64..2.0),
        u in (-2000.0f64..2000.0, -2000.0f64..2000.0, -200.0f64..200.0),
        d in (-100.0f64..100.0, -100.0f64..100.0),
        hdd in -20.0f64..20.0,
    ) {
        let mut k = 0;
        let p = random_params(|| { k += 1; seeds[k % seeds.len()] });
        let s = PlantState { q: Vector3::new(q.0, q.1, q.2), qd: Vector3::new(qd.0, qd.1, qd.2) };
        let v = motor_from_beam(p.lb_m, qd.0, qd.1);
        let fr = model::friction_n(&p, v);
        let net = [u.0 - fr[0] - d.0, u.1 - fr[1] - d.1];

        // End-effector driven by its own force.
        let inp = PlantInputs {
            motor_force_n: [u.0, u.1],
            disturbance_n: [d.0, d.1],
            end_effector: EndEffectorInput::Force { force_n: u.2 },
        };
        let coded = accelerations(&p, &s, &inp).qdd;
        let num = lagrange_accel(&p, &s.q, &s.qd, &virtual_work_forces(&p, &s.q, net, u.2), None);
        let err = (coded - num).norm() / num.norm().max(1e-6);
        prop_assert!(err < 1e-9, "free end-effector: relative error {err:e}, coded {coded:?}, numeric {num:?}");

        // End-effector prescribed (ideal Y axis).
        let inp = PlantInputs {
            end_effector: EndEffectorInput::Prescribed { h_m: q.2, hd_mps: qd.2, hdd_mps2: hdd },
            ..inp
        };
        let acc = accelerations(&p, &s, &inp);
        let num = lagrange_accel(&p, &s.q, &s.qd, &virtual_work_forces(&p, &s.q, net, 0.0), Some(hdd));
        let err = (acc.qdd - num).norm() / num.norm().max(1e-6);
        prop_assert!(err < 1e-9, "prescribed end-effector: relative error {err:e}");
        // The constraint force is what the third Lagrange equation needs.
        let free = PlantInputs { end_effector: EndEffectorInput::Force { force_n: acc.end_effector_force_n }, ..inp };
        let back = accelerations(&p, &s, &free).qdd;
        prop_assert!((back[2] - hdd).abs() < 1e-9 * hdd.abs().max(1.0));
    }

    /// `Ξᵀξ` equals the control-design model's forces written out with M, H, K and P.
    #[test]
    fn regressor_reproduces_design_model_forces(
        xi in proptest::collection::vec(0.1f64..2.0e4, 9),
        y1 in (-1.0f64..1.0, -0.01f64..0.01),
        y2 in (-3.0f64..3.0, -0.5f64..0.5),
        a in (-30.0f64..30.0, -5.0f64..5.0),
        h in -0.4f64..0.4,
        hd in -2.0f64..2.0,
        lb in 0.2f64..2.0,
        width in prop_oneof![Just(0.0), 1e-4f64..1e-1],
    ) {
        let xi = Xi::from_iterator(xi.into_iter());
        let s = DesignSignals {
            y1: Vector2::new(y1.0, y1.1),
            y2: Vector2::new(y2.0, y2.1),
            a: Vector2::new(a.0, a.1),
            h_m: h,
            hd_mps: hd,
        };
        let lhs = design::regressor(lb, width, &s) * xi;
        let rhs = design::forces(&xi, lb, width, &s);
        let err = (lhs - rhs).norm() / rhs.norm().max(1.0);
        prop_assert!(err < 1e-12, "relative error {err:e}");
    }

    /// At θ = 0 with the end-effector prescribed, the full plant and the control-design model
    /// give the same accelerations (the small-angle terms all vanish there).
    #[test]
    fn design_model_is_small_angle_limit_of_plant(
        x in -0.5f64..0.5,
        y2 in (-2.0f64..2.0, -1.0f64..1.0),
        h in -0.4f64..0.4,
        hd in -2.0f64..2.0,
        u in (-2000.0f64..2000.0, -2000.0f64..2000.0),
    ) {
        let p = PlantParams::paper();
        let s = PlantState { q: Vector3::new(x, 0.0, h), qd: Vector3::new(y2.0, y2.1, hd) };
        let inp = PlantInputs {
            motor_force_n: [u.0, u.1],
            disturbance_n: [0.0; 2],
            end_effector: EndEffectorInput::Prescribed { h_m: h, hd_mps: hd, hdd_mps2: 0.0 },
        };
        let full = accelerations(&p, &s, &inp).qdd;
        let xi = Xi::from_row_slice(&p.xi());
        let v = design::v_from_motor_forces(p.lb_m, [u.0, u.1]);
        let sig = DesignSignals {
            y1: Vector2::new(x, 0.0),
            y2: Vector2::new(y2.0, y2.1),
            a: Vector2::zeros(),
            h_m: h,
            hd_mps: hd,
        };
        let des = design::accelerations(&xi, p.lb_m, p.friction_width_mps, &sig, v, Vector2::zeros());
        prop_assert!((full[0] - des[0]).abs() < 1e-9 * full[0].abs().max(1.0));
        prop_assert!((full[1] - des[1]).abs() < 1e-9 * full[1].abs().max(1.0));
    }
}

/// Fixed-step RK4 of the free plant (test-local; the simulator has its own).
fn rk4(p: &PlantParams, s: &mut [f64; 6], inp: &PlantInputs, dt: f64) {
    let f = |y: &[f64; 6]| model::state_derivative(p, y, inp);
    let add = |y: &[f64; 6], k: &[f64; 6], c: f64| core::array::from_fn(|i| y[i] + c * k[i]);
    let k1 = f(s);
    let k2 = f(&add(s, &k1, dt / 2.0));
    let k3 = f(&add(s, &k2, dt / 2.0));
    let k4 = f(&add(s, &k3, dt));
    for i in 0..6 {
        s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// With friction and all forces off, energy is conserved to integrator accuracy while every
/// coordinate (including the end-effector sliding freely) moves; with friction on it decreases.
#[test]
fn energy_conserved_without_friction_and_decreasing_with_it() {
    let frictionless = PlantParams {
        viscous_n_s_per_m: [0.0; 2],
        coulomb_n: [0.0; 2],
        ..PlantParams::paper()
    };
    let start = [0.0, 0.02, 0.1, 0.3, 2.0, -0.5];
    let inp = PlantInputs::forces([0.0; 2]);
    let mut s = start;
    let e0 = energy(&frictionless, &PlantState::from_array(&s));
    let (mut max_drift, mut h_travel): (f64, f64) = (0.0, 0.0);
    for _ in 0..20_000 {
        rk4(&frictionless, &mut s, &inp, 5e-5);
        let e = energy(&frictionless, &PlantState::from_array(&s));
        max_drift = max_drift.max((e - e0).abs() / e0);
        h_travel = h_travel.max((s[2] - start[2]).abs());
    }
    assert!(h_travel > 1e-2, "end-effector moved by {h_travel} m");
    assert!(max_drift < 1e-9, "relative energy drift {max_drift:e}");

    let p = PlantParams::paper();
    let mut s = start;
    let mut e_prev = energy(&p, &PlantState::from_array(&s));
    let e_start = e_prev;
    for _ in 0..20_000 {
        rk4(&p, &mut s, &inp, 5e-5);
        let e = energy(&p, &PlantState::from_array(&s));
        assert!(
            e <= e_prev + 1e-12 * e_start,
            "energy rose from {e_prev} to {e}"
        );
        e_prev = e;
    }
    assert!(
        e_prev < 0.5 * e_start,
        "friction dissipated: {e_start} -> {e_prev}"
    );
}

/// A symmetric gantry (m1 = m2, equal friction, end-effector at the middle) driven by equal
/// forces keeps exactly zero skew.
#[test]
fn symmetric_gantry_keeps_zero_skew() {
    let p = PlantParams {
        m2_kg: 32.0,
        viscous_n_s_per_m: [73.0, 73.0],
        coulomb_n: [50.0, 50.0],
        ..PlantParams::paper()
    };
    for ee in [
        EndEffectorInput::Force { force_n: 0.0 },
        EndEffectorInput::Prescribed {
            h_m: 0.0,
            hd_mps: 0.0,
            hdd_mps2: 0.0,
        },
    ] {
        let mut s = [0.0; 6];
        for k in 0..20_000 {
            let f = 300.0 * (k as f64 * 1e-3).sin();
            let inp = PlantInputs {
                motor_force_n: [f, f],
                disturbance_n: [0.0; 2],
                end_effector: ee,
            };
            rk4(&p, &mut s, &inp, 1e-4);
            assert_eq!(s[1], 0.0, "theta at step {k}");
        }
        assert!(s[0].abs() > 1e-3, "the gantry moved: x = {}", s[0]);
        let [x1, x2] = motor_from_beam(p.lb_m, s[0], s[1]);
        assert_eq!(x1, x2);
    }
}

/// The paper's nominal vector and the plant agree on `ξ`.
#[test]
fn paper_plant_has_paper_xi() {
    assert_eq!(PlantParams::paper().xi(), PAPER_XI);
}
