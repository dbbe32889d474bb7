//! The lean paths of the core give what the plain formulas give.
//!
//! - one `sincos` per plant evaluation: bit-identical to `sin` and `cos`, so the plant's public
//!   functions and `accelerations` are unchanged to the last bit;
//! - ARSCR/RSCR keep Theorem 1's `λ` and the robust-gain cap between samples: every logged
//!   signal and every command equals the straightforward law (written out below from the
//!   public building blocks, as `update()` was before) bit for bit, except `λ`, which is found
//!   by Newton from a different start and agrees to 1e-9 relative;
//! - the reference `RampedSine` (one `sincos`) equals its formula bit for bit.

use gantry_core::control::arscr::theorem1_lambda;
use gantry_core::control::{
    Arscr, ArscrParams, BoxProjection, Controller, Measurement, MeasurementGuard, Signals,
};
use gantry_core::design::{self, DesignSignals, Xi};
use gantry_core::model::{
    accelerations, beam_from_motor, bias_forces, friction_n, generalized_forces, mass_matrix,
    motor_from_beam, EndEffectorInput, PlantInputs, PlantState,
};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::{RampedSine, RefSample, Trajectory};
use gantry_core::ForceLimits;
use nalgebra::{Matrix2, Vector2, Vector3};

/// A small deterministic generator (xorshift64*), uniform in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

#[test]
fn sincos_is_sin_and_cos_to_the_bit() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut xs = vec![
        0.0,
        -0.0,
        1e-320,
        -1e-310,
        f64::MIN_POSITIVE,
        1e-9,
        5e-9, // between the tiny-argument thresholds of sin (2^-26) and sincos (2^-27·√2)
        1.2e-8,
        1.4e-8,
        core::f64::consts::FRAC_PI_4,
        core::f64::consts::PI,
        1e22,
        f64::MAX,
        f64::INFINITY,
        f64::NAN,
    ];
    for _ in 0..20_000 {
        let mag = 10f64.powf(rng.range(-12.0, 6.0));
        xs.push(if rng.next() < 0.5 { mag } else { -mag });
    }
    for x in xs {
        let (s, c) = libm::sincos(x);
        assert_eq!(s.to_bits(), libm::sin(x).to_bits(), "sin({x:e})");
        assert_eq!(c.to_bits(), libm::cos(x).to_bits(), "cos({x:e})");
    }
}

/// `accelerations` as it was: the public mass matrix and bias forces, then the solve.
fn accelerations_plain(p: &PlantParams, s: &PlantState, inp: &PlantInputs) -> Vector3<f64> {
    let (mut q, mut qd) = (s.q, s.qd);
    let hdd = match inp.end_effector {
        EndEffectorInput::Prescribed {
            h_m,
            hd_mps,
            hdd_mps2,
        } => {
            q[2] = h_m;
            qd[2] = hd_mps;
            Some(hdd_mps2)
        }
        EndEffectorInput::Force { .. } => None,
    };
    let fr = friction_n(p, motor_from_beam(p.lb_m, qd[0], qd[1]));
    let net = [
        inp.motor_force_n[0] - fr[0] - inp.disturbance_n[0],
        inp.motor_force_n[1] - fr[1] - inp.disturbance_n[1],
    ];
    let m = mass_matrix(p, &q);
    let c = bias_forces(p, &q, &qd);
    match (hdd, inp.end_effector) {
        (Some(hdd), _) => {
            let gq = generalized_forces(p, net, 0.0);
            let a = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
            let b = Vector2::new(gq[0] - c[0] - m[(0, 2)] * hdd, gq[1] - c[1]);
            let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
            Vector3::new(
                (b[0] * a[(1, 1)] - a[(0, 1)] * b[1]) / det,
                (a[(0, 0)] * b[1] - a[(1, 0)] * b[0]) / det,
                hdd,
            )
        }
        (None, EndEffectorInput::Force { force_n }) => {
            let gq = generalized_forces(p, net, force_n);
            m.cholesky().map(|ch| ch.solve(&(gq - c))).unwrap()
        }
        (None, _) => unreachable!(),
    }
}

#[test]
fn plant_with_one_sincos_is_unchanged_to_the_bit() {
    let mut rng = Rng(42);
    for p in [PlantParams::paper(), PlantParams::paper_true_bench()] {
        for k in 0..5_000 {
            let s = PlantState {
                q: Vector3::new(
                    rng.range(-0.5, 0.5),
                    rng.range(-0.02, 0.02) * 10f64.powf(rng.range(-6.0, 0.0)),
                    rng.range(-0.4, 0.4),
                ),
                qd: Vector3::new(
                    rng.range(-2.0, 2.0),
                    rng.range(-0.5, 0.5),
                    rng.range(-1.0, 1.0),
                ),
            };
            let ee = if k % 2 == 0 {
                EndEffectorInput::Prescribed {
                    h_m: rng.range(-0.4, 0.4),
                    hd_mps: rng.range(-1.0, 1.0),
                    hdd_mps2: rng.range(-5.0, 5.0),
                }
            } else {
                EndEffectorInput::Force {
                    force_n: rng.range(-50.0, 50.0),
                }
            };
            let inp = PlantInputs {
                motor_force_n: [rng.range(-4e3, 4e3), rng.range(-4e3, 4e3)],
                disturbance_n: [rng.range(-50.0, 50.0), rng.range(-50.0, 50.0)],
                end_effector: ee,
            };
            let want = accelerations_plain(&p, &s, &inp);
            let got = accelerations(&p, &s, &inp).qdd;
            for i in 0..3 {
                assert_eq!(got[i].to_bits(), want[i].to_bits(), "q̈[{i}] at {s:?}");
            }
            // The public functions are the formulas with sin and cos (MODEL.md).
            let (th, h) = (s.q[1], s.q[2]);
            let m = mass_matrix(&p, &s.q);
            let m12 = (p.m2_kg - p.m1_kg) * 0.5 * p.lb_m + p.mh_kg * h * libm::cos(th);
            assert_eq!(m[(0, 1)].to_bits(), m12.to_bits());
            assert_eq!(m[(0, 2)].to_bits(), (p.mh_kg * libm::sin(th)).to_bits());
            let c = bias_forces(&p, &s.q, &s.qd);
            let (thd, hd) = (s.qd[1], s.qd[2]);
            let c1 = p.mh_kg * (2.0 * libm::cos(th) * thd * hd - h * thd * thd * libm::sin(th));
            assert_eq!(c[0].to_bits(), c1.to_bits());
        }
    }
}

#[test]
fn ramped_sine_is_its_formula_to_the_bit() {
    for (k, tr) in [RampedSine::S1, RampedSine::S2].into_iter().enumerate() {
        let phased = RampedSine {
            phase_rad: 0.3,
            ..tr
        };
        for tr in [tr, phased] {
            for i in 0..4000 {
                let t = f64::from(i) * 5e-3 + 1e-3 * k as f64;
                let w = 2.0 * core::f64::consts::PI * tr.frequency_hz;
                let (s, c) = (
                    libm::sin(w * t + tr.phase_rad),
                    libm::cos(w * t + tr.phase_rad),
                );
                let tau2 = tr.ramp_s * tr.ramp_s;
                let e = libm::exp(-t * t / (2.0 * tau2));
                let (g, g1, g2) = (
                    1.0 - e,
                    t / tau2 * e,
                    (1.0 / tau2 - t * t / (tau2 * tau2)) * e,
                );
                let a = tr.amplitude_m;
                let got = Trajectory::Sine(tr).eval(t);
                assert_eq!(got.pos_m.to_bits(), (a * s * g + tr.offset_m).to_bits());
                assert_eq!(got.vel_mps.to_bits(), (a * (w * c * g + s * g1)).to_bits());
                let acc = a * (-w * w * s * g + 2.0 * w * c * g1 + s * g2);
                assert_eq!(got.acc_mps2.to_bits(), acc.to_bits());
            }
        }
    }
}

/// ARSCR's `update()` written out plainly, as it was before the memos: every quantity
/// recomputed every sample, `λ` by `theorem1_lambda` (Newton from the Gershgorin bound).
struct PlainArscr {
    p: ArscrParams,
    lim: ForceLimits,
    guard: MeasurementGuard,
    proj: BoxProjection<9>,
    xi_hat: [f64; 9],
    xi_m_norm: f64,
}

impl PlainArscr {
    fn new(p: ArscrParams) -> Self {
        let xi_m_norm = (0..9)
            .map(|j| (p.xi_max[j] - p.xi_min[j]).powi(2))
            .sum::<f64>()
            .sqrt();
        Self {
            p,
            lim: ForceLimits::default(),
            guard: MeasurementGuard::default(),
            proj: BoxProjection::new(p.xi_min, p.xi_max).unwrap(),
            xi_hat: p.xi0,
            xi_m_norm,
        }
    }

    fn update(&mut self, t: f64, m: &Measurement, r: &RefSample) -> ([f64; 2], Option<Signals>) {
        if !self.guard.check(t, m, r) {
            return (self.guard.fallback(), None);
        }
        let p = self.p;
        let lb = p.lb_m;
        let [x, th] = beam_from_motor(lb, m.x_m[0], m.x_m[1]);
        let [xd, thd] = beam_from_motor(lb, m.v_mps[0], m.v_mps[1]);
        let (k1, k2) = (p.k1_per_s, p.k2);
        let z1 = Vector2::new(x - r.pos_m, th);
        let z1d = Vector2::new(xd - r.vel_mps, thd);
        let z2 = Vector2::new(z1d[0] + k1[0] * z1[0], z1d[1] + k1[1] * z1[1]);
        let a = Vector2::new(r.acc_mps2 - k1[0] * z1d[0], -k1[1] * z1d[1]);
        let ds = DesignSignals {
            y1: Vector2::new(x, th),
            y2: Vector2::new(xd, thd),
            a,
            h_m: m.h_m,
            hd_mps: m.hd_mps,
        };
        let phi = design::regressor(lb, p.sign_width_mps, &ds);
        let xi_hat = Xi::from_row_slice(&self.xi_hat);
        let va = phi * xi_hat;
        let m_min = design::mass_matrix(&Xi::from_row_slice(&p.xi_min), lb, m.h_m);
        let mut g = [0.0; 2];
        let mut eps_eff = 0.0;
        for i in 0..2 {
            let h = phi.row(i).norm() * self.xi_m_norm + p.delta_d[i];
            let cap = (p.loop_gain_cap * m_min[(i, i)] / p.ts_s - k2[i]).max(0.0);
            let g_unc = h * h / (2.0 * p.epsilon_w);
            g[i] = if g_unc.is_finite() {
                g_unc.min(cap)
            } else {
                cap
            };
            eps_eff += if g[i] > 0.0 {
                h * h / (4.0 * g[i])
            } else if h > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
        }
        let v = Vector2::new(
            va[0] - (k2[0] + g[0]) * z2[0],
            va[1] - (k2[1] + g[1]) * z2[1],
        );
        let u = design::motor_forces_from_v(lb, v);
        let u_n = self.lim.clamp(u);
        let m_hat = design::mass_matrix(&xi_hat, lb, m.h_m);
        let lyap = 0.5 * z1.dot(&(m_hat * z1)) + 0.5 * z2.dot(&(m_hat * z2));
        let lambda = theorem1_lambda(&m_hat, k1, k2);
        if p.adaptation && !(u_n != u && p.freeze_adaptation_when_saturated) {
            let tau = -(phi.transpose() * z2);
            let rate: [f64; 9] = core::array::from_fn(|j| p.gamma[j] * tau[j]);
            self.proj.step(&mut self.xi_hat, &rate, p.ts_s);
        }
        self.guard.record_command(u_n);
        let sig = Signals {
            e_m: [m.x_m[0] - r.pos_m, m.x_m[1] - r.pos_m],
            e_s_m: m.x_m[0] - m.x_m[1],
            e_x_m: 0.5 * (m.x_m[0] + m.x_m[1]) - r.pos_m,
            z1: [z1[0], z1[1]],
            z2: [z2[0], z2[1]],
            xi_hat: self.xi_hat,
            lyapunov: lyap,
            lambda_per_s: lambda,
            u_unsat_n: u,
            measurement_rejected: false,
            robust_gain: g,
            epsilon_eff_w: eps_eff,
        };
        (u_n, Some(sig))
    }
}

/// Bench-like measurements on S1: a moving end-effector (so the cap and `M̂` change with `h`),
/// a synchronous and tracking error that grows to saturate the motors between 1.0 and 1.1 s
/// (the frozen-adaptation path), and glitches (the guard's path).
fn measurement(k: u32) -> (f64, Measurement, RefSample) {
    let t = f64::from(k) * 5e-4;
    let r = Trajectory::S1.eval(t);
    let big = if (1.0..1.1).contains(&t) { 2e-3 } else { 0.0 };
    let e = 5e-6 * libm::sin(37.0 * t) + big;
    let ev = 1e-3 * libm::cos(23.0 * t);
    let mut m = Measurement {
        x_m: [r.pos_m + e + 2e-6, r.pos_m - e],
        v_mps: [r.vel_mps + ev, r.vel_mps - 0.5 * ev],
        h_m: 0.1 + 0.2 * libm::sin(0.7 * t),
        hd_mps: 0.14 * libm::cos(0.7 * t),
    };
    if k % 997 == 500 {
        m.x_m[0] = f64::NAN;
    }
    if k % 1499 == 700 {
        m.h_m = 1e9;
    }
    (t, m, r)
}

fn assert_same_signals(k: u32, got: &Signals, want: &Signals) -> f64 {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&got.e_m), bits(&want.e_m), "e_m at sample {k}");
    assert_eq!(got.e_s_m.to_bits(), want.e_s_m.to_bits(), "e_s at {k}");
    assert_eq!(got.e_x_m.to_bits(), want.e_x_m.to_bits(), "e_x at {k}");
    assert_eq!(bits(&got.z1), bits(&want.z1), "z1 at {k}");
    assert_eq!(bits(&got.z2), bits(&want.z2), "z2 at {k}");
    assert_eq!(bits(&got.xi_hat), bits(&want.xi_hat), "ξ̂ at {k}");
    assert_eq!(got.lyapunov.to_bits(), want.lyapunov.to_bits(), "V at {k}");
    assert_eq!(
        bits(&got.u_unsat_n),
        bits(&want.u_unsat_n),
        "u_unsat at {k}"
    );
    assert_eq!(bits(&got.robust_gain), bits(&want.robust_gain), "g at {k}");
    assert_eq!(
        got.epsilon_eff_w.to_bits(),
        want.epsilon_eff_w.to_bits(),
        "ε_eff at {k}"
    );
    assert!(!got.measurement_rejected);
    let rel = (got.lambda_per_s - want.lambda_per_s).abs() / want.lambda_per_s.abs();
    assert!(
        rel <= 1e-9,
        "λ at {k}: {} vs {}",
        got.lambda_per_s,
        want.lambda_per_s
    );
    rel
}

#[test]
fn arscr_and_rscr_log_what_the_plain_law_logs() {
    for params in [ArscrParams::bench(), ArscrParams::bench().rscr()] {
        let mut lean = Arscr::new(params, ForceLimits::default()).unwrap();
        let mut first_run = Vec::new();
        for run in 0..2 {
            // The second run follows reset(): it must repeat the first to the bit.
            lean.reset();
            let mut plain = PlainArscr::new(params);
            let (mut worst, mut rejected, mut saturated) = (0.0f64, 0, 0);
            let mut lambdas = Vec::new();
            for k in 0..8000 {
                let (t, m, r) = measurement(k);
                let (u_want, sig_want) = plain.update(t, &m, &r);
                let u = lean.update(t, &m, &r).u_n;
                assert_eq!(u[0].to_bits(), u_want[0].to_bits(), "u1 at {k}");
                assert_eq!(u[1].to_bits(), u_want[1].to_bits(), "u2 at {k}");
                let sig = lean.signals();
                match sig_want {
                    Some(want) => {
                        worst = worst.max(assert_same_signals(k, &sig, &want));
                        if want.u_unsat_n != u {
                            saturated += 1;
                        }
                    }
                    None => {
                        assert!(sig.measurement_rejected, "sample {k} not rejected");
                        rejected += 1;
                    }
                }
                lambdas.push(sig.lambda_per_s.to_bits());
            }
            // Every path was taken (saturated: adaptation frozen), and λ moved (so the memo was re-keyed, not just reused).
            assert!(rejected >= 8, "{rejected} rejected samples");
            assert!(saturated >= 20, "{saturated} saturated samples");
            lambdas.dedup();
            assert!(lambdas.len() > 1000, "λ took {} values", lambdas.len());
            println!(
                "{}: worst relative λ difference {worst:.1e}, {} values of λ",
                lean.name(),
                lambdas.len()
            );
            if run == 0 {
                first_run = lambdas;
            } else {
                assert_eq!(lambdas, first_run, "the run after reset() differs");
            }
        }
    }
}

#[test]
fn projection_step_is_the_projected_rate_then_the_clamp() {
    // The step's usual path (estimate in the box, finite rates) skips the blocking of (19);
    // here it is compared with `project_rate` followed by the clamp, including estimates on
    // the bounds pushed outward and rates that overshoot.
    let lo = [25.0, 0.0, -3.0, 1.5, 40.0, 40.0, 20.0, 20.0, 8000.0];
    let hi = [35.0, 1.0, 3.0, 3.0, 100.0, 100.0, 450.0, 450.0, 15000.0];
    let b = BoxProjection::new(lo, hi).unwrap();
    let mut rng = Rng(7);
    for _ in 0..20_000 {
        let mut est = [0.0; 9];
        let mut rate = [0.0; 9];
        for i in 0..9 {
            est[i] = match (rng.next() * 4.0) as u32 {
                0 => lo[i],
                1 => hi[i],
                _ => rng.range(lo[i], hi[i]),
            };
            let mag = 10f64.powf(rng.range(-3.0, 7.0));
            rate[i] = if rng.next() < 0.5 { mag } else { -mag };
        }
        let dt = 5e-4;
        let p = b.project_rate(&est, &rate);
        let want: [f64; 9] = core::array::from_fn(|i| (est[i] + dt * p[i]).clamp(lo[i], hi[i]));
        let mut got = est;
        b.step(&mut got, &rate, dt);
        assert_eq!(got, want, "from {est:?} at rates {rate:?}");
    }
}
