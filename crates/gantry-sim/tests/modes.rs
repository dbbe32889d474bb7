//! The symmetric, frictionless gantry under equal per-motor PD gains splits into two linear
//! modes; the simulator must reproduce their exact ZOH discretization at the samples.
//!
//! With `m1 = m2 = m`, `h ≡ 0` prescribed (so `ḣ = ḧ = 0`), no friction and `kL = 0`, the
//! plant's x and θ rows are exactly linear at any θ: the coupling `M12 = (m2 − m1)L_b/2 +
//! mh·h·cosθ` is 0, the `M13·ḧ` term vanishes with `ḧ = 0`, every bias term carries `h` or `ḣ`
//! except `kr·θ` (the `kL` term, cubic in θ, is switched off). So
//! `(2m + mb + mh)·ẍ = F1 + F2` and `J·θ̈ + kr·θ = (L_b/2)(F2 − F1)`, `J = 2m(L_b/2)² + Jb`.
//! With equal gains and true velocities the PD gives
//! `F1 + F2 = −2kP(x − x_d) − 2kD(ẋ − ẋ_d)` and `F2 − F1 = −L_b·kP·θ − L_b·kD·θ̇`, both
//! evaluated at the sample and held: each mode is a 2×2 LTI system with a held input, whose
//! exact discrete map `z⁺ = Φz + Γu` is `Φ = e^(A·Ts)`, `Γ = ∫₀^Ts e^(A·s) ds·B` (closed form
//! below; nalgebra's `Matrix::exp` needs its `std` feature, which the workspace keeps off).

use gantry_core::control::{Pd, PdGains};
use gantry_core::trajectory::Trajectory;
use gantry_core::{ForceLimits, PlantParams};
use gantry_sim::{run_closed_loop, EndEffectorMotion, InitialConditions, SensorConfig, SimConfig};
use nalgebra::{Matrix2, Vector2};

/// `(Φ, Γ)` of `θ̈ = −ω²θ + b·u` with `u` held over `ts`, in closed form (the matrix exponential
/// of `[[0, 1], [−ω², 0]]·ts` and its integral); `ω = 0` is the double integrator.
fn zoh(omega2: f64, b: f64, ts: f64) -> (Matrix2<f64>, Vector2<f64>) {
    if omega2 == 0.0 {
        return (
            Matrix2::new(1.0, ts, 0.0, 1.0),
            Vector2::new(0.5 * b * ts * ts, b * ts),
        );
    }
    let w = omega2.sqrt();
    let (s, c) = (w * ts).sin_cos();
    (
        Matrix2::new(c, s / w, -w * s, c),
        Vector2::new(b * (1.0 - c) / omega2, b * s / w),
    )
}

fn check(kr: f64, reference: Trajectory, ic: InitialConditions) {
    let m = 30.0;
    let plant = PlantParams {
        m1_kg: m,
        m2_kg: m,
        viscous_n_s_per_m: [0.0; 2],
        coulomb_n: [0.0; 2],
        kr_nm_per_rad: kr,
        kl_n_per_m: 0.0,
        ..PlantParams::paper()
    };
    let limits = ForceLimits {
        peak_n: [1e12; 2],
        ..ForceLimits::default()
    };
    let cfg = SimConfig {
        plant,
        limits,
        duration_s: 2.0,
        sensors: SensorConfig::ideal(),
        reference,
        end_effector: EndEffectorMotion::Prescribed(Trajectory::Constant { position_m: 0.0 }),
        initial: ic,
        ..SimConfig::default()
    };
    let (kp, kd) = (6.0e5, 3.0e4);
    let gains = PdGains {
        kp_n_per_m: [kp; 2],
        kd_n_s_per_m: [kd; 2],
    };
    let mut pd = Pd::new(gains, limits).unwrap();
    let log = run_closed_loop(&cfg, &mut pd).unwrap();

    let ts = cfg.ts_s;
    let l = 0.5 * plant.lb_m;
    let mx = 2.0 * m + plant.mb_kg + plant.mh_kg;
    let j = 2.0 * m * l * l + plant.jb_kgm2();
    let (phi_x, gam_x) = zoh(0.0, 1.0 / mx, ts);
    let (phi_t, gam_t) = zoh(kr / j, l / j, ts);
    let mut zx = Vector2::new(ic.x_m, ic.xd_mps);
    let mut zt = Vector2::new(ic.skew_m / plant.lb_m, ic.skew_rate_mps / plant.lb_m);
    let mut worst = 0.0f64;
    for (k, s) in log.samples().iter().enumerate() {
        let t = k as f64 * ts;
        let r = reference.eval(t);
        let x1 = zx[0] - l * zt[0];
        let x2 = zx[0] + l * zt[0];
        worst = worst.max((s.x1 - x1).abs()).max((s.x2 - x2).abs());
        let ux = -2.0 * kp * (zx[0] - r.pos_m) - 2.0 * kd * (zx[1] - r.vel_mps);
        let ut = -2.0 * l * kp * zt[0] - 2.0 * l * kd * zt[1];
        zx = phi_x * zx + gam_x * ux;
        zt = phi_t * zt + gam_t * ut;
    }
    println!(
        "kr = {kr}: max |x_sim − x_exact| = {worst:.3e} m over {} samples",
        log.len()
    );
    assert!(worst < 1e-9, "kr = {kr}: deviation {worst:e} m");
}

#[test]
fn modal_response_matches_exact_zoh_discretization_s1_with_skew() {
    let ic = InitialConditions {
        x_m: 1e-3,
        skew_m: 2e-4,
        xd_mps: -0.01,
        skew_rate_mps: 5e-3,
        ..InitialConditions::default()
    };
    // Measured: ~1e-15 m for kr = 0 (RK4 is exact on a double integrator with held input),
    // ~1e-14 m for the paper's kr.
    check(0.0, Trajectory::S1, ic);
    check(11_133.4, Trajectory::S1, ic);
    check(1e6, Trajectory::S2, ic);
}

#[test]
fn modal_response_matches_for_a_step_reference() {
    let ic = InitialConditions {
        skew_m: -1e-4,
        ..InitialConditions::default()
    };
    check(11_133.4, Trajectory::Constant { position_m: 0.01 }, ic);
}
