//! Controller tests: projection invariants (property tests), ARSCR on a plant equal to its own
//! control-design model (convergence, Theorem 1), robustness to absurd measurements, and
//! parameter validation.

// Index loops over parallel 9-arrays (estimate, bounds, truth) read better than zips here.
#![allow(clippy::needless_range_loop)]

use gantry_core::control::arscr::theorem1_lambda;
use gantry_core::control::{
    AnyController, Arscr, ArscrParams, BoxProjection, Ccc, CccGains, Controller, GuardParams,
    MasterSlave, Measurement, Pd, PdGains,
};
use gantry_core::design::{self, Xi};
use gantry_core::model::{beam_from_motor, motor_from_beam};
use gantry_core::params::{PlantParams, PAPER_XI};
use gantry_core::trajectory::{RefSample, Trajectory};
use gantry_core::ForceLimits;
use nalgebra::Vector2;
use proptest::prelude::*;

// ---------------------------------------------------------------------------------------------
// Projection (19) in discrete time
// ---------------------------------------------------------------------------------------------

/// Any f64 a sensor glitch or an overflow can produce: ordinary, huge, tiny, ±∞, NaN.
fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..1e3f64,
        2 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MAX),
        1 => Just(-f64::MAX),
        1 => Just(1e300),
        1 => Just(-1e-300),
        1 => Just(0.0),
    ]
}

fn bounds3() -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
    proptest::array::uniform3((-1e6..1e6f64, 0.0..1e6f64)).prop_map(|a| {
        let lo = [a[0].0, a[1].0, a[2].0];
        let hi = [a[0].0 + a[0].1, a[1].0 + a[1].1, a[2].0 + a[2].1];
        (lo, hi)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn projection_keeps_every_estimate_in_bounds(
        (lo, hi) in bounds3(),
        start in proptest::array::uniform3(0.0..1.0f64),
        rates in proptest::collection::vec(proptest::array::uniform3(wild_f64()), 1..200),
        dts in proptest::collection::vec(wild_f64(), 1..200),
    ) {
        let b = BoxProjection::new(lo, hi).unwrap();
        let mut est = [0.0; 3];
        for i in 0..3 {
            est[i] = lo[i] + start[i] * (hi[i] - lo[i]);
        }
        for (k, r) in rates.iter().enumerate() {
            let dt = dts[k % dts.len()];
            b.step(&mut est, r, dt);
            for i in 0..3 {
                prop_assert!(est[i].is_finite());
                prop_assert!(est[i] >= lo[i] && est[i] <= hi[i],
                    "step {k}: est[{i}] = {} outside [{}, {}]", est[i], lo[i], hi[i]);
            }
        }
    }

    #[test]
    fn projection_at_a_bound_moves_inward_when_the_law_says_so(
        (lo, hi) in bounds3(),
        at_upper in proptest::array::uniform3(any::<bool>()),
        mag in proptest::array::uniform3(1e-3..1e9f64),
        dt in 1e-6..1e-1f64,
    ) {
        let b = BoxProjection::new(lo, hi).unwrap();
        let mut est = [0.0; 3];
        let mut inward = [0.0; 3];
        let mut outward = [0.0; 3];
        for i in 0..3 {
            est[i] = if at_upper[i] { hi[i] } else { lo[i] };
            let s = if at_upper[i] { -1.0 } else { 1.0 };
            inward[i] = s * mag[i];
            outward[i] = -s * mag[i];
        }
        // Outward: blocked, the estimate stays on its bound.
        let mut e = est;
        b.step(&mut e, &outward, dt);
        prop_assert_eq!(e, est);
        // Inward: the law passes; the estimate leaves the bound (unless the step is below the
        // float resolution there, or the box is a point) and stays in the box.
        let mut e = est;
        b.step(&mut e, &inward, dt);
        for i in 0..3 {
            let step = dt * mag[i];
            let resolvable = step > 4.0 * f64::EPSILON * est[i].abs().max(f64::MIN_POSITIVE);
            if at_upper[i] {
                prop_assert!(e[i] <= est[i]);
                if resolvable && hi[i] > lo[i] { prop_assert!(e[i] < est[i]); }
            } else {
                prop_assert!(e[i] >= est[i]);
                if resolvable && hi[i] > lo[i] { prop_assert!(e[i] > est[i]); }
            }
            prop_assert!(e[i] >= lo[i] && e[i] <= hi[i]);
        }
    }

    #[test]
    fn arscr_estimate_stays_in_bounds_for_any_measurement(
        xs in proptest::collection::vec(proptest::array::uniform4(wild_f64()), 1..60),
    ) {
        let p = ArscrParams::bench();
        let mut c = Arscr::new(p, ForceLimits::default()).unwrap();
        let r = Trajectory::S1;
        for (k, x) in xs.iter().enumerate() {
            let t = k as f64 * p.ts_s;
            let m = Measurement { x_m: [x[0] * 1e-3, x[1] * 1e-3], v_mps: [x[2], x[3]], h_m: 0.1, hd_mps: 0.0 };
            let u = c.update(t, &m, &r.eval(t)).u_n;
            prop_assert!(u.iter().all(|v| v.is_finite() && v.abs() <= 4000.0));
            let xi = c.xi_hat();
            for j in 0..9 {
                prop_assert!(xi[j] >= p.xi_min[j] && xi[j] <= p.xi_max[j]);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// ARSCR on a plant equal to its control-design model, d = 0
// ---------------------------------------------------------------------------------------------

/// The design-model plant `M(ξ,h)ẏ2 + rest = v` in beam coordinates, state `(y1, y2)`.
struct DesignPlant {
    xi: Xi,
    lb: f64,
    w: f64,
    h: f64,
}

impl DesignPlant {
    fn deriv(&self, s: [f64; 4], v: Vector2<f64>) -> [f64; 4] {
        let ds = design::DesignSignals {
            y1: Vector2::new(s[0], s[1]),
            y2: Vector2::new(s[2], s[3]),
            a: Vector2::zeros(),
            h_m: self.h,
            hd_mps: 0.0,
        };
        let a = design::accelerations(&self.xi, self.lb, self.w, &ds, v, Vector2::zeros());
        [s[2], s[3], a[0], a[1]]
    }

    /// One RK4 step of length `dt` with `v` held (ZOH).
    fn rk4(&self, s: [f64; 4], v: Vector2<f64>, dt: f64) -> [f64; 4] {
        let add = |a: [f64; 4], k: [f64; 4], f: f64| {
            [
                a[0] + f * k[0],
                a[1] + f * k[1],
                a[2] + f * k[2],
                a[3] + f * k[3],
            ]
        };
        let k1 = self.deriv(s, v);
        let k2 = self.deriv(add(s, k1, dt / 2.0), v);
        let k3 = self.deriv(add(s, k2, dt / 2.0), v);
        let k4 = self.deriv(add(s, k3, dt), v);
        let mut o = s;
        for i in 0..4 {
            o[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        o
    }
}

struct Trace {
    t: Vec<f64>,
    e_s: Vec<f64>,
    e_x: Vec<f64>,
    z1: Vec<[f64; 2]>,
    z2: Vec<[f64; 2]>,
    xi_hat: Vec<[f64; 9]>,
    eps_eff: Vec<f64>,
    saturated: usize,
}

/// Runs a controller against the design-model plant with exact measurements, `h` constant.
fn run_design(c: &mut Arscr, xi_true: [f64; 9], s0: [f64; 4], dur_s: f64) -> Trace {
    let p = *c.params();
    let plant = DesignPlant {
        xi: Xi::from_row_slice(&xi_true),
        lb: p.lb_m,
        w: p.sign_width_mps,
        h: 0.1,
    };
    let n = (dur_s / p.ts_s).round() as usize;
    let sub = 4;
    let mut s = s0;
    let mut tr = Trace {
        t: vec![],
        e_s: vec![],
        e_x: vec![],
        z1: vec![],
        z2: vec![],
        xi_hat: vec![],
        eps_eff: vec![],
        saturated: 0,
    };
    for k in 0..=n {
        let t = k as f64 * p.ts_s;
        let r: RefSample = Trajectory::S1.eval(t);
        let x = motor_from_beam(p.lb_m, s[0], s[1]);
        let v = motor_from_beam(p.lb_m, s[2], s[3]);
        let m = Measurement {
            x_m: x,
            v_mps: v,
            h_m: plant.h,
            hd_mps: 0.0,
        };
        let u = c.update(t, &m, &r).u_n;
        let sig = c.signals();
        assert!(!sig.measurement_rejected, "rejected at t = {t}");
        if sig.u_unsat_n != u {
            tr.saturated += 1;
        }
        tr.t.push(t);
        tr.e_s.push(x[0] - x[1]);
        tr.e_x.push(0.5 * (x[0] + x[1]) - r.pos_m);
        tr.z1.push(sig.z1);
        tr.z2.push(sig.z2);
        tr.xi_hat.push(c.xi_hat());
        tr.eps_eff.push(sig.epsilon_eff_w);
        let vv = design::v_from_motor_forces(p.lb_m, u);
        for _ in 0..sub {
            s = plant.rk4(s, vv, p.ts_s / sub as f64);
        }
    }
    tr
}

fn max_abs_window(t: &[f64], e: &[f64], t0: f64, t1: f64) -> f64 {
    t.iter()
        .zip(e)
        .filter(|(t, _)| **t >= t0 && **t <= t1)
        .map(|(_, e)| e.abs())
        .fold(0.0, f64::max)
}

#[test]
fn arscr_converges_on_the_design_model_from_a_wrong_estimate() {
    let xi_true = PlantParams::paper_true_bench().xi();
    let lim = ForceLimits::default();
    let mut a = Arscr::new(ArscrParams::bench(), lim).unwrap();
    let mut r = Arscr::rscr(ArscrParams::bench(), lim).unwrap();
    let ta = run_design(&mut a, xi_true, [0.0; 4], 12.0);
    let tr = run_design(&mut r, xi_true, [0.0; 4], 12.0);
    assert_eq!(ta.saturated, 0);
    let first = (
        max_abs_window(&ta.t, &ta.e_s, 0.0, 2.0),
        max_abs_window(&ta.t, &ta.e_x, 0.0, 2.0),
    );
    let last = (
        max_abs_window(&ta.t, &ta.e_s, 10.0, 12.0),
        max_abs_window(&ta.t, &ta.e_x, 10.0, 12.0),
    );
    let rscr_last = (
        max_abs_window(&tr.t, &tr.e_s, 10.0, 12.0),
        max_abs_window(&tr.t, &tr.e_x, 10.0, 12.0),
    );
    println!("ARSCR first 2 s {first:?}, last 2 s {last:?}; RSCR last 2 s {rscr_last:?}");
    // Errors shrink by an order of magnitude and end far below the non-adaptive law's.
    assert!(last.0 < 0.1 * first.0 && last.1 < 0.1 * first.1);
    assert!(last.0 < 0.1 * rscr_last.0 && last.1 < 0.1 * rscr_last.1);
    // ...and keep shrinking: the last second beats the second-to-last.
    let l1 = max_abs_window(&ta.t, &ta.e_x, 11.0, 12.0);
    let l2 = max_abs_window(&ta.t, &ta.e_x, 9.0, 10.0);
    assert!(l1 <= l2 * 1.05, "{l1} vs {l2}");
    // The Coulomb estimates (the big error of ξ0) moved toward the truth, not away from it:
    // a sign error in τ = −Ξ·z2 drives them to the opposite bound.
    let xi_end = ta.xi_hat.last().unwrap();
    for j in [6, 7] {
        let before = (PAPER_XI[j] - xi_true[j]).abs();
        let after = (xi_end[j] - xi_true[j]).abs();
        assert!(
            after < 0.2 * before,
            "xi[{j}]: {} → {}",
            PAPER_XI[j],
            xi_end[j]
        );
    }
}

/// Result of one Theorem-1 run: the worst `V/bound` over the samples, the worst per-sample rise
/// of `V_θ` relative to `V`, `V_θ` at the start and end, and the initial parameter part of
/// `V_θ` without the (barely excited) `kr` entry.
struct Thm1 {
    worst_v_over_bound: f64,
    worst_vth_rise_over_v: f64,
    vth0: f64,
    vth_end: f64,
    p0_no_kr: f64,
}

/// Theorem 1 on the design model with `d = 0` and constant `h` (so `Ṁ = 0`, `H = 0`, and the
/// paper's `V̇` is exact), controller sampled at `ts` with ZOH, exact measurements, starting
/// 40 µm off in `x` with 20 µm of skew (unsaturated).
///
/// `V`, `λ` are evaluated with the *true* `M` (that is the theorem's `V`); `ε` is the
/// `ε_eff = Σh_i²/(4g_i)` the controller reports for the robust gain it actually applied (the
/// capped gain satisfies (27) with `ε_eff`, not with the parameter `ε`). The comparison function
/// `ġ = −λg + ε_eff` is integrated exactly between samples with the sample's `ε_eff`.
fn theorem1_run(ts: f64, dur_s: f64) -> Thm1 {
    let xi_true = PlantParams::paper_true_bench().xi();
    let p = ArscrParams {
        ts_s: ts,
        ..ArscrParams::bench()
    };
    let mut c = Arscr::new(p, ForceLimits::default()).unwrap();
    let [x0, th0] = beam_from_motor(p.lb_m, 40e-6 - 10e-6, 40e-6 + 10e-6);
    let tr = run_design(&mut c, xi_true, [x0, th0, 0.0, 0.0], dur_s);
    assert_eq!(tr.saturated, 0);
    let m_true = design::mass_matrix(&Xi::from_row_slice(&xi_true), p.lb_m, 0.1);
    let lambda = theorem1_lambda(&m_true, p.k1_per_s, p.k2);
    assert!(lambda > 0.0);
    let v_of = |z1: [f64; 2], z2: [f64; 2]| {
        let (a, b) = (Vector2::from(z1), Vector2::from(z2));
        0.5 * a.dot(&(m_true * a)) + 0.5 * b.dot(&(m_true * b))
    };
    let decay = libm::exp(-lambda * p.ts_s);
    let mut bound = v_of(tr.z1[0], tr.z2[0]);
    let mut worst1 = 0.0f64;
    for k in 1..tr.t.len() {
        bound = decay * bound + tr.eps_eff[k - 1] / lambda * (1.0 - decay);
        worst1 = worst1.max(v_of(tr.z1[k], tr.z2[k]) / bound);
    }
    // V_θ = V + ½ξ̃ᵀΓ⁻¹ξ̃; its per-sample change is formed term by term (the kr term of
    // ξ̃ᵀΓ⁻¹ξ̃ is ~130 J while V is ~1e-3 J or less: differencing the sums would show rounding).
    let param_part = |k: usize, upto: usize| -> f64 {
        (0..upto)
            .filter(|&j| p.gamma[j] > 0.0)
            .map(|j| 0.5 * (tr.xi_hat[k][j] - xi_true[j]).powi(2) / p.gamma[j])
            .sum()
    };
    let vth = |k: usize| v_of(tr.z1[k], tr.z2[k]) + param_part(k, 9);
    let mut worst2 = f64::NEG_INFINITY;
    for k in 1..tr.t.len() {
        let dv = v_of(tr.z1[k], tr.z2[k]) - v_of(tr.z1[k - 1], tr.z2[k - 1]);
        let dp: f64 = (0..9)
            .filter(|&j| p.gamma[j] > 0.0)
            .map(|j| {
                let (a, b) = (
                    tr.xi_hat[k][j] - xi_true[j],
                    tr.xi_hat[k - 1][j] - xi_true[j],
                );
                0.5 * (a - b) * (a + b) / p.gamma[j]
            })
            .sum();
        worst2 = worst2.max((dv + dp) / v_of(tr.z1[k - 1], tr.z2[k - 1]));
    }
    let r = Thm1 {
        worst_v_over_bound: worst1,
        worst_vth_rise_over_v: worst2,
        vth0: vth(0),
        vth_end: vth(tr.t.len() - 1),
        p0_no_kr: param_part(0, 8),
    };
    println!(
        "Ts = {ts:e}: worst V/bound = {:.3e}, worst ΔV_θ/V = {:.3e}, V_θ {:.6e} -> {:.6e} (non-kr part {:.3e})",
        r.worst_v_over_bound, r.worst_vth_rise_over_v, r.vth0, r.vth_end, r.p0_no_kr
    );
    r
}

/// Theorem 1 (1), `V(t) ≤ e^(−λt)V(0) + (ε/λ)(1 − e^(−λt))`, at the bench's `Ts = 0.5 ms` and
/// at `Ts = 0.1 ms`, with no tolerance: the discretisation (held command, Euler adaptation)
/// does not eat the margin (worst `V/bound` ≈ 0.38 and ≈ 0.82 respectively).
/// Plus: the adaptation lowers `V_θ` over the run by at least half its initial non-`kr`
/// parameter energy (a sign error in `τ = −Ξz2` raises it instead).
#[test]
fn lyapunov_stays_under_theorem1_bound() {
    for (ts, dur) in [(0.5e-3, 5.0), (0.1e-3, 1.5)] {
        let r = theorem1_run(ts, dur);
        assert!(
            r.worst_v_over_bound <= 1.0,
            "Ts = {ts}: V exceeds the bound"
        );
    }
    let r = theorem1_run(0.5e-3, 5.0);
    assert!(r.vth_end < r.vth0 - 0.5 * r.p0_no_kr);
}

/// Theorem 1 (2): with `d = 0`, `V_θ = V + ½ξ̃ᵀΓ⁻¹ξ̃` is non-increasing. This holds exactly only
/// in continuous time: at `Ts = 0.5 ms` the held command lags the fast Coulomb-sign change at
/// velocity reversals (an `O(Ts)` disturbance the continuous law would not see) and the Euler
/// step adds `½Ts²‖Ξz2‖²_Γ ≥ 0`, so `V_θ` can rise by a few `V` in a sample there. At
/// `Ts = 0.1 ms` those effects are below the dissipation and `V_θ` must fall at *every*
/// sample — checked with zero tolerance.
#[test]
fn augmented_lyapunov_never_rises_near_continuous_time() {
    let r = theorem1_run(0.1e-3, 1.5);
    assert!(
        r.worst_vth_rise_over_v <= 0.0,
        "V_θ rose by {:e}·V in one sample",
        r.worst_vth_rise_over_v
    );
}

// ---------------------------------------------------------------------------------------------
// Bad measurements
// ---------------------------------------------------------------------------------------------

fn all_controllers() -> Vec<AnyController> {
    let lim = ForceLimits::default();
    vec![
        Pd::new(PdGains::paper(), lim).unwrap().into(),
        Ccc::new(CccGains::paper(), lim).unwrap().into(),
        MasterSlave::new(PdGains::paper(), lim).unwrap().into(),
        Arscr::rscr(ArscrParams::bench(), lim).unwrap().into(),
        Arscr::new(ArscrParams::bench(), lim).unwrap().into(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every controller, fed arbitrary sequences of measurements *and* references (NaN, ±∞,
    /// huge, ordinary), returns a finite command within the force limit at every sample.
    #[test]
    fn every_controller_is_finite_and_limited_for_any_input(
        xs in proptest::collection::vec(proptest::array::uniform9(wild_f64()), 1..40),
    ) {
        for mut c in all_controllers() {
            for (k, x) in xs.iter().enumerate() {
                let t = k as f64 * 5e-4;
                let m = Measurement {
                    x_m: [x[0] * 1e-3, x[1] * 1e-3],
                    v_mps: [x[2] * 1e-3, x[3] * 1e-3],
                    h_m: x[4] * 1e-3,
                    hd_mps: x[5] * 1e-3,
                };
                let r = RefSample { pos_m: x[6] * 1e-3, vel_mps: x[7] * 1e-3, acc_mps2: x[8] };
                let u = c.update(t, &m, &r).u_n;
                prop_assert!(
                    u.iter().all(|v| v.is_finite() && v.abs() <= 4000.0),
                    "{} gave {u:?} at sample {k}", c.name()
                );
            }
        }
    }
}

#[test]
fn absurd_measurements_give_finite_limited_commands() {
    // 5 cm first: a jump test only means something right after good samples (the allowance
    // grows with the time since the last good one).
    let bad = [
        0.05,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        -1e300,
        f64::MAX,
    ];
    for mut c in all_controllers() {
        // Warm up on good samples, then feed garbage in every field, then good samples again.
        let mut k = 0u32;
        let mut t = || {
            k += 1;
            f64::from(k) * 5e-4
        };
        for _ in 0..50 {
            let tt = t();
            let r = Trajectory::S1.eval(tt);
            c.update(tt, &Measurement::default(), &r);
        }
        let xi_before = c.signals().xi_hat;
        for &b in &bad {
            for field in 0..6 {
                if b == 0.05 && !matches!(field, 0 | 1 | 5) {
                    continue; // 5 cm/s or 5 cm of h are plausible; 5 cm of skew or jump are not
                }
                let mut m = Measurement::default();
                match field {
                    0 => m.x_m[0] = b,
                    1 => m.x_m[1] = b,
                    2 => m.v_mps[0] = b,
                    3 => m.v_mps[1] = b * 1e3,
                    4 => m.h_m = b,
                    _ => m.x_m = [b, b],
                }
                let tt = t();
                let u = c.update(tt, &m, &Trajectory::S1.eval(tt)).u_n;
                assert!(
                    u.iter().all(|v| v.is_finite() && v.abs() <= 4000.0),
                    "{}: {u:?} for field {field} = {b}",
                    c.name()
                );
                assert!(
                    c.signals().measurement_rejected,
                    "{} accepted {b}",
                    c.name()
                );
            }
        }
        // Garbage in the reference and the time.
        let u = c
            .update(
                f64::NAN,
                &Measurement::default(),
                &RefSample {
                    pos_m: f64::NAN,
                    vel_mps: 0.0,
                    acc_mps2: f64::INFINITY,
                },
            )
            .u_n;
        assert!(u.iter().all(|v| v.is_finite()));
        // Nothing absurd reached the estimate; after the outage the command is a safe zero.
        let sig = c.signals();
        for j in 0..9 {
            assert!(
                sig.xi_hat[j].is_nan() == xi_before[j].is_nan(),
                "{}",
                c.name()
            );
            if xi_before[j].is_finite() {
                assert_eq!(sig.xi_hat[j], xi_before[j]);
            }
        }
        let tt = t();
        let u = c
            .update(tt, &Measurement::default(), &RefSample::default())
            .u_n;
        assert!(u.iter().all(|v| v.is_finite()));
        assert!(
            !c.signals().measurement_rejected,
            "{} did not recover",
            c.name()
        );
    }
}

#[test]
fn huge_but_plausible_errors_saturate_not_overflow() {
    // Guard thresholds opened wide: the laws themselves must still return limited commands.
    let g = GuardParams {
        max_abs_position_m: 1e305,
        max_skew_m: 1e305,
        max_speed_mps: 1e305,
        max_accel_mps2: 1e305,
        jump_tolerance_m: 1e305,
        hold_samples: 2,
    };
    let lim = ForceLimits::default();
    let cs: Vec<AnyController> = vec![
        Pd::new(PdGains::paper(), lim)
            .unwrap()
            .with_guard(g)
            .unwrap()
            .into(),
        Ccc::new(
            CccGains {
                ki_n_per_m_s: [1e7, 1e7],
                ..CccGains::paper()
            },
            lim,
        )
        .unwrap()
        .with_guard(g)
        .unwrap()
        .into(),
        MasterSlave::new(PdGains::paper(), lim)
            .unwrap()
            .with_guard(g)
            .unwrap()
            .into(),
        Arscr::new(ArscrParams::bench(), lim)
            .unwrap()
            .with_guard(g)
            .unwrap()
            .into(),
    ];
    for mut c in cs {
        for (k, x) in [1e300, -1e300, 1e200, 3.0].iter().enumerate() {
            let m = Measurement {
                x_m: [*x, -*x],
                v_mps: [*x, *x],
                h_m: 0.0,
                hd_mps: 0.0,
            };
            let u = c.update(k as f64 * 5e-4, &m, &RefSample::default()).u_n;
            assert!(
                u.iter().all(|v| v.is_finite() && v.abs() <= 4000.0),
                "{}: {u:?}",
                c.name()
            );
            let xi = c.signals().xi_hat;
            assert!(xi.iter().all(|v| v.is_nan() || v.is_finite()));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Parameter validation names the field
// ---------------------------------------------------------------------------------------------

#[test]
fn parameter_errors_name_the_field() {
    let lim = ForceLimits::default();
    let e = |p: ArscrParams| Arscr::new(p, lim).unwrap_err();

    let mut p = ArscrParams::bench();
    p.k2[1] = -1.0;
    assert_eq!(e(p).field, "k2[1]");
    let mut p = ArscrParams::bench();
    p.k1_per_s[0] = f64::NAN;
    assert_eq!(e(p).field, "k1_per_s[0]");
    assert_eq!(e(p).reason, "must be finite");
    let mut p = ArscrParams::bench();
    p.gamma[8] = -3.0;
    assert_eq!(e(p).field, "gamma[8]");
    let mut p = ArscrParams::bench();
    p.xi_min[4] = p.xi_max[4] + 1.0;
    assert_eq!(e(p).field, "xi_min[4]");
    let mut p = ArscrParams::bench();
    p.xi0[0] = 40.0;
    let err = e(p);
    assert_eq!((err.field, err.value), ("xi0[0]", 40.0));
    let p = ArscrParams {
        ts_s: 0.0,
        ..ArscrParams::bench()
    };
    assert_eq!(e(p).field, "ts_s");
    let p = ArscrParams {
        ts_s: -5e-4,
        ..ArscrParams::bench()
    };
    assert_eq!(e(p).field, "ts_s");
    let p = ArscrParams {
        epsilon_w: -1.0,
        ..ArscrParams::bench()
    };
    assert_eq!(e(p).field, "epsilon_w");
    let p = ArscrParams {
        loop_gain_cap: 2.5,
        ..ArscrParams::bench()
    };
    assert_eq!(e(p).field, "loop_gain_cap");
    let mut p = ArscrParams::bench();
    p.delta_d[0] = -1.0;
    assert_eq!(e(p).field, "delta_d[0]");

    let g = CccGains {
        kp_n_per_m: [1.0, -1.0],
        ..CccGains::paper()
    };
    assert_eq!(Ccc::new(g, lim).unwrap_err().field, "kp_n_per_m[1]");
    let g = CccGains {
        ki_n_per_m_s: [-1.0, 0.0],
        ..CccGains::paper()
    };
    assert_eq!(Ccc::new(g, lim).unwrap_err().field, "ki_n_per_m_s[0]");
    let g = PdGains {
        kp_n_per_m: [-1.0, 0.0],
        ..PdGains::paper()
    };
    assert_eq!(MasterSlave::new(g, lim).unwrap_err().field, "kp_n_per_m[0]");
    let bad_lim = ForceLimits {
        peak_n: [0.0, 1.0],
        ..ForceLimits::default()
    };
    assert_eq!(
        Pd::new(PdGains::paper(), bad_lim).unwrap_err().field,
        "peak_n[0]"
    );
    let e = ParamErrorDisplay(
        Arscr::new(
            ArscrParams {
                epsilon_w: 0.0,
                ..ArscrParams::bench()
            },
            lim,
        )
        .unwrap_err(),
    );
    assert!(e.0.to_string().contains("epsilon_w"));
}

struct ParamErrorDisplay(gantry_core::ParamError);

#[test]
fn presets_validate_and_differ_only_where_documented() {
    ArscrParams::bench().validate().unwrap();
    ArscrParams::paper_as_printed().validate().unwrap();
    CccGains::paper().validate().unwrap();
    CccGains::paper_as_printed().validate().unwrap();
    let a = ArscrParams::bench();
    let b = ArscrParams::paper_as_printed();
    assert_eq!(b.gamma, [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10_000.0]);
    assert_eq!((a.k1_per_s, a.k2), ([200.0, 180.0], [300.0, 200.0]));
    assert_eq!(a.xi0, PAPER_XI);
    assert_eq!(
        ArscrParams {
            gamma: a.gamma,
            ..b
        },
        a
    );
    // The true bench differs from Table 2 but lies inside the printed bounds.
    let t = PlantParams::paper_true_bench();
    t.validate().unwrap();
    let xi = t.xi();
    assert_ne!(xi, PAPER_XI);
    for j in 0..9 {
        assert!(xi[j] >= a.xi_min[j] && xi[j] <= a.xi_max[j]);
    }
}
