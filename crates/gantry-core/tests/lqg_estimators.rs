//! LQG and estimators on the control-design model: Riccati residuals, designed closed-loop
//! behaviour, observer convergence with known forces, disturbance step tracking within the
//! documented bandwidth, the quantization-only error bound, and finite limited output on any
//! input.

// Index loops over the two modes and motors read better than zips here.
#![allow(clippy::needless_range_loop)]

use gantry_core::control::{
    Arscr, ArscrParams, Controller, Lqg, LqgParams, Measurement, Observed, ObservedParams,
};
use gantry_core::design::{motor_forces_from_v, v_from_motor_forces};
use gantry_core::estimator::{
    design_modes, mode_model, Estimator, EstimatorKind, EstimatorParams, ModeParams,
};
use gantry_core::linalg;
use gantry_core::model::{beam_from_motor, motor_from_beam};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::{RefSample, Trajectory};
use gantry_core::ForceLimits;
use nalgebra::{Matrix3, SMatrix, Vector2, Vector3};
use proptest::prelude::*;

const TS: f64 = 5e-4;

/// The design plant without Coulomb friction: the mode models are then exactly linear.
fn linear_design() -> PlantParams {
    PlantParams {
        coulomb_n: [0.0; 2],
        ..PlantParams::paper()
    }
}

/// The decoupled linear design model of both modes, exact ZOH, states `(y, ẏ)` per mode, with
/// an optional one-sample delay and an additive motor-force disturbance.
struct ModePlant {
    model: [(Matrix3<f64>, Vector3<f64>); 2],
    y: [Vector3<f64>; 2],
    pending: [f64; 2],
    delay: bool,
    lb: f64,
}

impl ModePlant {
    fn new(design: &PlantParams, delay: bool) -> Self {
        let m = design_modes(design, 0.1);
        Self {
            model: [
                mode_model(&m[0], TS).unwrap(),
                mode_model(&m[1], TS).unwrap(),
            ],
            y: [Vector3::zeros(); 2],
            pending: [0.0; 2],
            delay,
            lb: design.lb_m,
        }
    }
    fn motors(&self) -> [f64; 2] {
        motor_from_beam(self.lb, self.y[0][0], self.y[1][0])
    }
    fn motor_velocities(&self) -> [f64; 2] {
        motor_from_beam(self.lb, self.y[0][1], self.y[1][1])
    }
    /// Holds `u` (motor forces, N) plus disturbance `d` over one sample; returns what acted.
    fn step(&mut self, u: [f64; 2], d: [f64; 2]) -> [f64; 2] {
        let applied = if self.delay {
            std::mem::replace(&mut self.pending, u)
        } else {
            u
        };
        let v = v_from_motor_forces(self.lb, [applied[0] + d[0], applied[1] + d[1]]);
        for j in 0..2 {
            let (phi, gamma) = self.model[j];
            self.y[j] = phi * self.y[j] + gamma * v[j];
            self.y[j][2] = 0.0;
        }
        applied
    }
}

fn quantize(x: [f64; 2], q: f64) -> [f64; 2] {
    x.map(|v| (v / q).round() * q)
}

fn spectral_radius(m: &Matrix3<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------------
// Riccati equations
// ---------------------------------------------------------------------------------------------

#[test]
fn regulator_dares_are_solved_and_stabilising() {
    for delay in [true, false] {
        let p = LqgParams {
            delay,
            ..LqgParams::bench()
        };
        let c = Lqg::new(p, ForceLimits::default()).unwrap();
        for (j, reg) in c.regulators().iter().enumerate() {
            assert!(
                reg.dare_residual < 1e-9,
                "mode {j}, delay {delay}: DARE residual {:e}",
                reg.dare_residual
            );
            let rho = spectral_radius(&reg.closed_loop());
            assert!(rho < 1.0, "mode {j}: closed-loop spectral radius {rho}");
        }
    }
}

#[test]
fn kalman_dares_are_solved_and_stabilising() {
    let design = PlantParams::paper();
    let modes = design_modes(&design, 0.1);
    let q = 1e-6;
    let meas = [q * q / 24.0, 2.0 * q * q / 12.0 / 0.64];
    for j in 0..2 {
        let (phi, gamma) = mode_model(&modes[j], TS).unwrap();
        let mut qw = gamma * gamma.transpose() * (2.0 * 400.0);
        qw[(2, 2)] += 2.0 * 4e8 * TS;
        let c = SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0);
        let r = SMatrix::<f64, 1, 1>::new(meas[j]);
        let sc = Vector3::new(1e6, 1e6 * TS, TS * TS / (modes[j].inertia * q));
        let sol = linalg::dare_scaled(
            &phi.transpose(),
            &c.transpose(),
            &qw,
            &r,
            &sc,
            &SMatrix::<f64, 1, 1>::new(1e6),
        )
        .unwrap();
        assert!(sol.residual < 1e-9, "mode {j}: residual {:e}", sol.residual);
        assert!(sol
            .p
            .symmetric_eigenvalues()
            .iter()
            .all(|e| *e >= -1e-12 * sol.p.norm()));
    }
    // The estimators built from them are stable (error matrix Φ(I − MC)).
    for kind in [
        EstimatorKind::Kalman {
            force_noise_rms_n: 20.0,
        },
        EstimatorKind::KalmanDisturbance {
            force_noise_rms_n: 20.0,
            drift_n_per_sqrt_s: 2e4,
        },
        EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
    ] {
        let e = Estimator::new(
            &design,
            EstimatorParams {
                kind,
                ..EstimatorParams::default()
            },
        )
        .unwrap();
        for o in e.mode_observers().unwrap() {
            let rho = spectral_radius(&o.error_matrix());
            // The Kalman filter without d leaves d's row as a unit pole it never uses.
            let rho2 = o
                .error_matrix()
                .fixed_view::<2, 2>(0, 0)
                .into_owned()
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            let r = if matches!(kind, EstimatorKind::Kalman { .. }) {
                rho2
            } else {
                rho
            };
            assert!(r < 1.0, "{kind:?}: observer spectral radius {r}");
        }
    }
}

#[test]
fn disturbance_observer_poles_are_where_the_bandwidth_puts_them() {
    let f_o = 40.0;
    let e = Estimator::new(
        &PlantParams::paper(),
        EstimatorParams {
            kind: EstimatorKind::Disturbance { bandwidth_hz: f_o },
            ..EstimatorParams::default()
        },
    )
    .unwrap();
    let z = (-2.0 * std::f64::consts::PI * f_o * TS).exp();
    for o in e.mode_observers().unwrap() {
        let m = o.error_matrix();
        // Characteristic polynomial (λ − z)³: trace 3z, sum of principal minors 3z², det z³.
        let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
            - m[(0, 2)] * m[(2, 0)]
            + m[(1, 1)] * m[(2, 2)]
            - m[(1, 2)] * m[(2, 1)];
        assert!((m.trace() - 3.0 * z).abs() < 1e-9, "trace {}", m.trace());
        assert!((minors - 3.0 * z * z).abs() < 1e-9, "minors {minors}");
        assert!((m.determinant() - z * z * z).abs() < 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// LQG closed loop on the design model
// ---------------------------------------------------------------------------------------------

/// Initial-condition response of the continuous Butterworth pair `s² + √2ωs + ω²` from
/// `(e0, 0)`.
fn butterworth(e0: f64, w: f64, t: f64) -> f64 {
    let z = std::f64::consts::FRAC_1_SQRT_2;
    let wd = w * z;
    e0 * (-z * w * t).exp() * ((wd * t).cos() + (wd * t).sin())
}

#[test]
fn lqg_closed_loop_on_the_design_model_has_the_designed_response() {
    for delay in [true, false] {
        let design = linear_design();
        let p = LqgParams {
            design,
            delay,
            ..LqgParams::bench()
        };
        let mut c = Lqg::new(p, ForceLimits::default()).unwrap();
        let mut plant = ModePlant::new(&design, delay);
        // 20 µm translation error and a 10 µm skew, at rest; the reference is x_d = 0.
        plant.y[0][0] = 20e-6;
        plant.y[1][0] = 10e-6 / design.lb_m;
        let w = 2.0 * std::f64::consts::PI * 40.0;
        let mut worst = [0.0f64; 2];
        for k in 0..400 {
            let t = k as f64 * TS;
            let x = plant.motors();
            let u = c
                .update(
                    t,
                    &Measurement {
                        x_m: x,
                        v_mps: [0.0; 2],
                        h_m: 0.1,
                        hd_mps: 0.0,
                    },
                    &RefSample::default(),
                )
                .u_n;
            let y = beam_from_motor(design.lb_m, x[0], x[1]);
            let ideal = [
                butterworth(20e-6, w, t),
                butterworth(10e-6 / design.lb_m, w, t),
            ];
            let scale = [20e-6, 10e-6 / design.lb_m];
            for j in 0..2 {
                worst[j] = worst[j].max((y[j] - ideal[j]).abs() / scale[j]);
            }
            plant.step(u, [0.0; 2]);
        }
        // Sampling, the delay and the Kalman filter's transient (it starts at rest, as the
        // plant does) make the discrete loop differ from the continuous Butterworth pair:
        // allow 15 % of the initial error.
        assert!(
            worst[0] < 0.15 && worst[1] < 0.15,
            "delay {delay}: worst deviation from the designed response {worst:?}"
        );
        let e_end = beam_from_motor(design.lb_m, plant.motors()[0], plant.motors()[1]);
        assert!(e_end[0].abs() < 1e-8, "residual {e_end:?}");
    }
}

#[test]
fn lqg_rejects_a_constant_force_without_steady_error() {
    let design = linear_design();
    let p = LqgParams {
        design,
        ..LqgParams::bench()
    };
    let mut c = Lqg::new(p, ForceLimits::default()).unwrap();
    let mut plant = ModePlant::new(&design, true);
    let mut last = [0.0; 2];
    for k in 0..2000 {
        let t = k as f64 * TS;
        let u = c
            .update(
                t,
                &Measurement {
                    x_m: plant.motors(),
                    h_m: 0.1,
                    ..Default::default()
                },
                &RefSample::default(),
            )
            .u_n;
        plant.step(u, [150.0, -60.0]);
        last = plant.motors();
    }
    assert!(
        last.iter().all(|x| x.abs() < 1e-8),
        "steady error with a constant force: {last:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Estimators on the design model
// ---------------------------------------------------------------------------------------------

fn estimator(kind: EstimatorKind, design: &PlantParams) -> Estimator {
    Estimator::new(
        design,
        EstimatorParams {
            kind,
            ..EstimatorParams::default()
        },
    )
    .unwrap()
}

#[test]
fn model_based_estimates_converge_with_known_forces() {
    let design = linear_design();
    for kind in [
        EstimatorKind::Kalman {
            force_noise_rms_n: 20.0,
        },
        EstimatorKind::KalmanDisturbance {
            force_noise_rms_n: 20.0,
            drift_n_per_sqrt_s: 2e4,
        },
        EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
    ] {
        for delay in [false, true] {
            let mut est = estimator(kind, &design);
            let mut plant = ModePlant::new(&design, delay);
            // The plant moves at 50 mm/s and skews; the estimator starts at rest.
            plant.y[0][1] = 0.05;
            plant.y[1][1] = -0.002;
            let mut applied = [0.0; 2];
            let mut err = 0.0f64;
            for k in 0..600 {
                let t = k as f64 * TS;
                let e = est.step(plant.motors(), applied);
                if t > 0.2 {
                    let v = plant.motor_velocities();
                    err = err.max((e.v_mps[0] - v[0]).abs().max((e.v_mps[1] - v[1]).abs()));
                }
                let u = [300.0 * (7.0 * t).sin(), -200.0 * (11.0 * t).cos()];
                applied = plant.step(u, [0.0; 2]);
            }
            assert!(
                err < 1e-7,
                "{kind:?}, delay {delay}: velocity error {err:e} m/s"
            );
        }
    }
}

/// Step response of `ω³/(s+ω)³`: `1 − e^(−ωt)(1 + ωt + (ωt)²/2)`; 95 % at `ωt ≈ 6.30`.
const T95_OMEGA: f64 = 6.2957;

#[test]
fn disturbance_estimate_follows_a_step_within_its_bandwidth() {
    let design = linear_design();
    let f_o = 40.0;
    let w = 2.0 * std::f64::consts::PI * f_o;
    let t95 = T95_OMEGA / w;
    let mut est = estimator(EstimatorKind::Disturbance { bandwidth_hz: f_o }, &design);
    let mut plant = ModePlant::new(&design, false);
    let d = [120.0, -40.0];
    let t_step = 0.05;
    let mut applied = [0.0; 2];
    let (mut at_half, mut at_13, mut after_2) = (None, None, 0.0f64);
    for k in 0..800 {
        let t = k as f64 * TS;
        let e = est.step(plant.motors(), applied);
        let rel = [(e.disturbance_n[0]) / d[0], (e.disturbance_n[1]) / d[1]];
        let dt = t - t_step;
        if at_half.is_none() && dt >= 0.5 * t95 {
            at_half = Some(rel);
        }
        if at_13.is_none() && dt >= 1.3 * t95 {
            at_13 = Some(rel);
        }
        if dt >= 2.0 * t95 {
            after_2 = after_2.max((rel[0] - 1.0).abs()).max((rel[1] - 1.0).abs());
        }
        let dist = if t >= t_step { d } else { [0.0; 2] };
        applied = plant.step([10.0, -10.0], dist);
    }
    let (h, l) = (at_half.unwrap(), at_13.unwrap());
    assert!(
        h.iter().all(|r| *r < 0.9),
        "too fast (not bandwidth-limited): {h:?}"
    );
    assert!(l.iter().all(|r| *r > 0.95), "too slow: {l:?} at 1.3·t95");
    assert!(after_2 < 0.05, "after 2·t95 off by {after_2}");
}

/// The plant follows S1 exactly (positions and forces from the design model's inverse
/// dynamics), the encoder quantizes to 1 µm: the error left is quantization's alone.
fn quantization_only_velocity_error(kind: EstimatorKind) -> (f64, f64) {
    let design = linear_design();
    let modes: [ModeParams; 2] = design_modes(&design, 0.1);
    let mut est = estimator(kind, &design);
    let mut applied = [0.0; 2];
    let (mut sum2, mut max, mut n) = (0.0, 0.0f64, 0);
    for k in 0..8000 {
        let t = k as f64 * TS;
        let r = Trajectory::S1.eval(t);
        let skew = 5e-6 * (3.0 * t).sin() / design.lb_m;
        let x = motor_from_beam(design.lb_m, r.pos_m, skew);
        let e = est.step(quantize(x, 1e-6), applied);
        if t > 1.0 {
            let v = motor_from_beam(
                design.lb_m,
                r.vel_mps,
                15e-6 * (3.0 * t).cos() / design.lb_m,
            );
            for i in 0..2 {
                let err = e.v_mps[i] - v[i];
                sum2 += err * err;
                max = max.max(err.abs());
                n += 1;
            }
        }
        // The mode forces that make the design model follow this motion over the next sample
        // (the midpoint of the interval, close enough at 0.5 ms).
        let tm = t + 0.5 * TS;
        let rm = Trajectory::S1.eval(tm);
        let th = 5e-6 * (3.0 * tm).sin() / design.lb_m;
        let thd = 15e-6 * (3.0 * tm).cos() / design.lb_m;
        let thdd = -45e-6 * (3.0 * tm).sin() / design.lb_m;
        let fx = modes[0].inertia * rm.acc_mps2 + modes[0].damping * rm.vel_mps;
        let ft = modes[1].inertia * thdd + modes[1].damping * thd + modes[1].stiffness * th;
        applied = motor_forces_from_v(design.lb_m, Vector2::new(fx, ft));
    }
    ((sum2 / f64::from(n)).sqrt(), max)
}

#[test]
fn quantization_alone_gives_a_small_velocity_error() {
    let (rms_lp, max_lp) =
        quantization_only_velocity_error(EstimatorKind::LowPass { cutoff_hz: 500.0 });
    let (rms_kf, max_kf) = quantization_only_velocity_error(EstimatorKind::Kalman {
        force_noise_rms_n: 20.0,
    });
    let (rms_do, max_do) =
        quantization_only_velocity_error(EstimatorKind::Disturbance { bandwidth_hz: 40.0 });
    eprintln!(
        "velocity error RMS / max, mm/s: low-pass {:.3}/{:.3}, Kalman {:.3}/{:.3}, DOB {:.3}/{:.3}",
        rms_lp * 1e3,
        max_lp * 1e3,
        rms_kf * 1e3,
        max_kf * 1e3,
        rms_do * 1e3,
        max_do * 1e3
    );
    // Stated bounds (docs/ESTIMATORS.md): the model-based estimators stay below 0.3 mm/s RMS
    // and 1 mm/s peak (one count per sample is 2 mm/s) and below a third of the baseline's RMS.
    // Measured: low-pass 0.76/2.09, Kalman (20 N) 0.21/0.57, DOB (40 Hz) 0.033/0.10 mm/s.
    for (name, rms, max) in [("Kalman", rms_kf, max_kf), ("DOB", rms_do, max_do)] {
        assert!(rms < 3e-4 && max < 1e-3, "{name}: {rms:e} / {max:e} m/s");
        assert!(rms < rms_lp / 3.0, "{name} not better than the baseline");
    }
}

// ---------------------------------------------------------------------------------------------
// Any input
// ---------------------------------------------------------------------------------------------

fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..1e3f64,
        2 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MAX),
        1 => Just(0.0),
    ]
}

fn observed_controllers() -> Vec<Box<dyn Controller>> {
    let lim = ForceLimits::default();
    let design = PlantParams::paper();
    let mut v: Vec<Box<dyn Controller>> =
        vec![Box::new(Lqg::new(LqgParams::bench(), lim).unwrap())];
    for kind in [
        EstimatorKind::LowPass { cutoff_hz: 500.0 },
        EstimatorKind::Kalman {
            force_noise_rms_n: 20.0,
        },
        EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
    ] {
        v.push(Box::new(
            Observed::new(
                Arscr::new(ArscrParams::bench(), lim).unwrap(),
                estimator(kind, &design),
                lim,
                ObservedParams {
                    delay: true,
                    compensate: true,
                },
            )
            .unwrap(),
        ));
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn lqg_and_observed_are_finite_and_limited_for_any_input(
        xs in proptest::collection::vec(proptest::array::uniform9(wild_f64()), 1..40),
    ) {
        for mut c in observed_controllers() {
            for (k, x) in xs.iter().enumerate() {
                let m = Measurement {
                    x_m: [x[0] * 1e-3, x[1] * 1e-3],
                    v_mps: [x[2] * 1e-3, x[3] * 1e-3],
                    h_m: x[4] * 1e-3,
                    hd_mps: x[5] * 1e-3,
                };
                let r = RefSample { pos_m: x[6] * 1e-3, vel_mps: x[7] * 1e-3, acc_mps2: x[8] };
                let u = c.update(k as f64 * TS, &m, &r).u_n;
                prop_assert!(u.iter().all(|v| v.is_finite() && v.abs() <= 4000.0),
                    "{} gave {u:?} at sample {k}", c.name());
            }
        }
    }

    #[test]
    fn estimators_are_finite_for_any_input(
        xs in proptest::collection::vec(proptest::array::uniform4(wild_f64()), 1..60),
    ) {
        for kind in [
            EstimatorKind::Difference,
            EstimatorKind::Kalman { force_noise_rms_n: 20.0 },
            EstimatorKind::KalmanDisturbance { force_noise_rms_n: 20.0, drift_n_per_sqrt_s: 2e4 },
            EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
        ] {
            let mut e = estimator(kind, &PlantParams::paper());
            for x in &xs {
                let o = e.step([x[0], x[1]], [x[2], x[3]]);
                prop_assert!(o.x_m.iter().chain(&o.v_mps).chain(&o.disturbance_n).all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn bad_tuning_names_the_field() {
    let p = LqgParams {
        bandwidth_hz: [40.0, -1.0],
        ..LqgParams::bench()
    };
    let e = Lqg::new(p, ForceLimits::default()).unwrap_err();
    assert_eq!((e.field, e.value), ("bandwidth_hz[1]", -1.0));
    let e = EstimatorParams {
        kind: EstimatorKind::Disturbance {
            bandwidth_hz: 1000.0,
        },
        ..EstimatorParams::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.field, "bandwidth_hz");
    let e = EstimatorParams {
        kind: EstimatorKind::Kalman {
            force_noise_rms_n: f64::NAN,
        },
        ..EstimatorParams::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(e.field, "force_noise_rms_n");
}

// ---------------------------------------------------------------------------------------------
// Robustness over the parameter box
// ---------------------------------------------------------------------------------------------

#[test]
fn nominal_mode_closed_loop_is_the_designed_one_and_stable() {
    let c = Lqg::new(LqgParams::bench(), ForceLimits::default()).unwrap();
    let modes = design_modes(&PlantParams::paper(), 0.1);
    for j in 0..2 {
        let cl = c.mode_closed_loop(j, &modes[j]).unwrap();
        let eig = cl.complex_eigenvalues();
        let rho = eig.iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!(rho < 1.0, "mode {j}: ρ = {rho}");
        // Separation: the regulator's poles are among the loop's.
        for z in c.regulators()[j].closed_loop().complex_eigenvalues().iter() {
            let d = eig
                .iter()
                .map(|e| (e - z).norm())
                .fold(f64::INFINITY, f64::min);
            // Poles at 0 are multiple (the delay and the estimator's dead-beat parts), and a
            // multiple eigenvalue moves by ε^(1/m) under rounding ε: a looser test there.
            let tol = if z.norm() < 1e-3 { 1e-4 } else { 1e-6 };
            assert!(
                d < tol,
                "mode {j}: regulator pole {z} missing (nearest {d:e})"
            );
        }
    }
}

#[test]
fn lqg_is_robust_over_arscrs_parameter_box_but_not_over_any_box() {
    let c = Lqg::new(LqgParams::bench(), ForceLimits::default()).unwrap();
    let p = ArscrParams::bench();
    c.check_robust(&p.xi_min, &p.xi_max).unwrap();
    // A plant with a tenth of the design's masses is outside what a 40 Hz loop with one
    // sample of delay tolerates: the check must say so.
    let mut lo = p.xi_min;
    for m in lo.iter_mut().take(4) {
        *m *= 0.1;
    }
    // Masses fixed at a tenth of ξmin, the other entries over ARSCR's ranges.
    let mut hi = lo;
    hi[4..9].copy_from_slice(&p.xi_max[4..9]);
    assert!(c.check_robust(&lo, &hi).is_err());
}

/// PD alone leaves `d/kP` under a constant force; with the DOB's estimate cancelled the error
/// goes to zero (a flipped cancellation sign would double it instead).
#[test]
fn observed_pd_cancels_a_constant_force_on_the_design_model() {
    use gantry_core::control::{Pd, PdGains};
    let design = linear_design();
    let lim = ForceLimits::default();
    let d = [200.0, -100.0];
    let run = |compensate: bool| {
        let est = estimator(EstimatorKind::Disturbance { bandwidth_hz: 40.0 }, &design);
        let mut c = Observed::new(
            Pd::new(PdGains::paper(), lim).unwrap(),
            est,
            lim,
            ObservedParams {
                delay: true,
                compensate,
            },
        )
        .unwrap();
        let mut plant = ModePlant::new(&design, true);
        for k in 0..2000 {
            let m = Measurement {
                x_m: plant.motors(),
                h_m: 0.1,
                ..Default::default()
            };
            let u = c.update(k as f64 * TS, &m, &RefSample::default()).u_n;
            plant.step(u, d);
        }
        plant.motors()
    };
    let plain = run(false);
    let cancelled = run(true);
    // Without cancellation: the decoupled modes settle where kP balances d (about 3e-4 m).
    assert!(plain[0].abs() > 1e-4, "PD steady error {plain:?}");
    assert!(
        cancelled.iter().all(|x| x.abs() < 1e-8),
        "with cancellation {cancelled:?} (without {plain:?})"
    );
}
