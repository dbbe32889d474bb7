//! The lifecycle wrapper and the period-aware update: bumpless activation, every fault cause
//! (and no command after it), and ARSCR under ±20 % period jitter.
//!
//! The plant is the core's own model (`gantry_core::model::accelerations`) integrated by RK4
//! here, with 1 µm encoders read through [`EncoderPipeline`]: the loop a user writes.
#![allow(clippy::needless_range_loop)]

use gantry_core::control::{
    Arscr, ArscrParams, Command, Controller, Measurement, Pd, PdGains, Signals,
};
use gantry_core::estimator::{DiffVelocity, EncoderPipeline};
use gantry_core::lifecycle::{FaultCause, LifecycleParams, Managed, State, Status};
use gantry_core::model::{
    accelerations, motor_from_beam, EndEffectorInput, PlantInputs, PlantState,
};
use gantry_core::params::{ForceLimits, PlantParams};
use gantry_core::trajectory::{RefSample, Trajectory};

const TS: f64 = 5e-4;
const LB: f64 = 0.8;
const RES: f64 = 1e-6;

/// The design plant at `h = 0.1 m`, RK4 with 4 sub-steps over each (possibly jittered) period.
struct Plant {
    p: PlantParams,
    s: [f64; 6],
}

impl Plant {
    fn new(x_m: f64, skew_m: f64) -> Self {
        Self {
            p: PlantParams::paper(),
            s: [x_m, skew_m / LB, 0.1, 0.0, 0.0, 0.0],
        }
    }
    fn deriv(&self, s: &[f64; 6], u: [f64; 2], d: [f64; 2]) -> [f64; 6] {
        let inp = PlantInputs {
            motor_force_n: u,
            disturbance_n: d,
            end_effector: EndEffectorInput::Prescribed {
                h_m: 0.1,
                hd_mps: 0.0,
                hdd_mps2: 0.0,
            },
        };
        let a = accelerations(&self.p, &PlantState::from_array(s), &inp);
        [s[3], s[4], 0.0, a.qdd[0], a.qdd[1], 0.0]
    }
    fn advance(&mut self, dt: f64, u: [f64; 2], d: [f64; 2]) {
        let h = dt / 4.0;
        for _ in 0..4 {
            let y = self.s;
            let ax = |k: &[f64; 6], a: f64| -> [f64; 6] {
                let mut o = y;
                for i in 0..6 {
                    o[i] += a * k[i];
                }
                o
            };
            let k1 = self.deriv(&y, u, d);
            let k2 = self.deriv(&ax(&k1, 0.5 * h), u, d);
            let k3 = self.deriv(&ax(&k2, 0.5 * h), u, d);
            let k4 = self.deriv(&ax(&k3, h), u, d);
            for i in 0..6 {
                self.s[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
        }
    }
    fn counts(&self) -> [i64; 2] {
        let x = motor_from_beam(LB, self.s[0], self.s[1]);
        [(x[0] / RES).round() as i64, (x[1] / RES).round() as i64]
    }
    fn skew_m(&self) -> f64 {
        self.s[1] * LB
    }
}

fn pipeline() -> EncoderPipeline {
    EncoderPipeline::new(
        [RES; 2],
        [0.0; 2],
        DiffVelocity::new(TS, Some(500.0)).unwrap(),
    )
    .unwrap()
}

fn managed_arscr(p: LifecycleParams) -> Managed<Arscr> {
    let c = Arscr::new(ArscrParams::bench(), ForceLimits::default()).unwrap();
    Managed::new(c, p, ForceLimits::default()).unwrap()
}

fn hold(x_m: f64) -> RefSample {
    RefSample {
        pos_m: x_m,
        vel_mps: 0.0,
        acc_mps2: 0.0,
    }
}

/// A PD loop holds the stage against a constant 60 N load on motor 1, then ARSCR takes over.
/// Returns the first active force, the PD's steady force, the largest per-sample force change
/// over the first 50 ms after activation and over [0.2, 0.4] s (ARSCR's own steady chatter: its
/// stiff `z2` feedback turns one encoder count of velocity noise into tens of newtons).
fn handover(tau_s: f64) -> ([f64; 2], [f64; 2], f64, f64) {
    let load = [60.0, 0.0];
    let mut plant = Plant::new(0.05, 0.0);
    let mut pipe = pipeline();
    let mut pd = Pd::new(PdGains::paper(), ForceLimits::default()).unwrap();
    let mut u = [0.0; 2];
    let mut t = 0.0;
    for _ in 0..4000 {
        let m = pipe.measure(plant.counts(), TS, 0.1, 0.0);
        u = pd.update(t, &m, &hold(0.05)).u_n;
        plant.advance(TS, u, load);
        t += TS;
    }
    let steady = u;
    let mut c = managed_arscr(LifecycleParams {
        bumpless_tau_s: tau_s,
        ..Default::default()
    });
    let m = pipe.measure(plant.counts(), TS, 0.1, 0.0);
    assert_eq!(c.activate(&m, steady), Status::Ok);
    let x_hold = 0.5 * (m.x_m[0] + m.x_m[1]);
    let mut first = None;
    let (mut du_start, mut du_steady): (f64, f64) = (0.0, 0.0);
    let mut prev = steady;
    for k in 0..800 {
        let m = if k == 0 {
            m
        } else {
            pipe.measure(plant.counts(), TS, 0.1, 0.0)
        };
        let st = c.step(t, TS, &m, &hold(x_hold));
        assert_eq!(st.status, Status::Ok, "sample {k}");
        first.get_or_insert(st.u_n);
        for i in 0..2 {
            let du = (st.u_n[i] - prev[i]).abs();
            if k < 100 {
                du_start = du_start.max(du);
            } else if k >= 400 {
                du_steady = du_steady.max(du);
            }
        }
        prev = st.u_n;
        plant.advance(TS, st.u_n, load);
        t += TS;
    }
    (first.unwrap(), steady, du_start, du_steady)
}

#[test]
fn bumpless_activation_starts_at_the_steady_force() {
    let (first, steady, du_start, du_steady) = handover(0.02);
    let (first_raw, steady_raw, du_start_raw, _) = handover(0.0);
    eprintln!(
        "handover: steady {steady:?} N, first active {first:?} N (unfaded {first_raw:?} N); \
         largest per-sample change: first 50 ms {du_start:.1} N (unfaded {du_start_raw:.1} N), \
         steady ARSCR {du_steady:.1} N"
    );
    // Stated bound: the first active force equals the force applied before activation (the
    // PD's steady force against the load) to 1e-9 N.
    for i in 0..2 {
        assert!(
            (first[i] - steady[i]).abs() <= 1e-9,
            "motor {i}: first {} vs steady {}",
            first[i],
            steady[i]
        );
    }
    assert!(
        steady[0].abs() > 30.0,
        "the PD must be holding the load: {steady:?}"
    );
    // And no jump afterwards: over the first 50 ms no per-sample change exceeds ARSCR's own
    // steady-state chatter by more than 10 %.
    assert!(
        du_start <= 1.1 * du_steady,
        "first 50 ms: {du_start} N per sample vs steady {du_steady} N"
    );
    // Without the fade, the first sample is the controller's own command: it jumps.
    let jump = (first_raw[0] - steady_raw[0]).abs();
    assert!(jump > 5.0, "the unfaded switch should jump, got {jump} N");
}

#[test]
fn commands_only_when_active_and_transitions_checked() {
    let mut c = managed_arscr(LifecycleParams::default());
    let m = Measurement::default();
    let r = hold(0.0);
    let st = c.step(0.0, TS, &m, &r);
    assert_eq!((st.u_n, st.status), ([0.0; 2], Status::Inactive));
    let bad = Measurement {
        x_m: [f64::NAN, 0.0],
        ..Default::default()
    };
    assert_eq!(c.activate(&bad, [0.0; 2]), Status::InvalidMeasurement);
    assert_eq!(c.state(), State::Inactive);
    assert_eq!(c.activate(&m, [0.0; 2]), Status::Ok);
    assert_eq!(c.activate(&m, [0.0; 2]), Status::InvalidTransition);
    assert_eq!(c.step(0.0, TS, &m, &r).status, Status::Ok);
    assert_eq!(c.deactivate(), Status::Inactive);
    let st = c.step(TS, TS, &m, &r);
    assert_eq!((st.u_n, st.status), ([0.0; 2], Status::Inactive));
    assert!(LifecycleParams {
        max_skew_m: -1.0,
        ..Default::default()
    }
    .validate()
    .is_err());
}

/// A controller that returns NaN after a few samples (a diverged state).
struct Diverging(u32, f64);
impl Controller for Diverging {
    fn update(&mut self, _t: f64, _m: &Measurement, _r: &RefSample) -> Command {
        self.0 += 1;
        self.1 = if self.0 > 3 { f64::NAN } else { 1.0 };
        Command { u_n: [self.1; 2] }
    }
    fn reset(&mut self) {
        self.0 = 0;
    }
    fn signals(&self) -> Signals {
        Signals {
            u_unsat_n: [self.1; 2],
            ..Signals::default()
        }
    }
    fn name(&self) -> &'static str {
        "diverging"
    }
}

/// Runs `k_bad` good samples on a stage at rest, then `bad` until a fault; checks the status,
/// that every later command is zero (whatever the measurement), and that deactivate clears it.
fn assert_fault<C: Controller>(
    mut c: Managed<C>,
    want: Status,
    mut bad: impl FnMut(&mut Managed<C>, f64) -> Status,
) {
    let m = Measurement::default();
    assert_eq!(c.activate(&m, [0.0; 2]), Status::Ok);
    let mut t = 0.0;
    for _ in 0..3 {
        assert_eq!(c.step(t, TS, &m, &hold(0.0)).status, Status::Ok);
        t += TS;
    }
    let mut got = Status::Ok;
    for _ in 0..50 {
        got = bad(&mut c, t);
        t += TS;
        if got.is_fault() {
            break;
        }
    }
    assert_eq!(got, want);
    for _ in 0..5 {
        let st = c.step(t, TS, &m, &hold(0.0));
        assert_eq!(st.u_n, [0.0; 2], "a command after the fault");
        assert_eq!(st.status, want);
        t += TS;
    }
    assert_eq!(c.deactivate(), Status::Inactive);
    assert_eq!(c.activate(&m, [0.0; 2]), Status::Ok);
}

#[test]
fn fault_on_each_cause_and_no_command_after_it() {
    let p = LifecycleParams::default();
    let nan = Measurement {
        x_m: [f64::NAN, f64::NAN],
        ..Default::default()
    };
    // Measurement lost: the guard's fallback is sent for max_rejected_samples, then a fault.
    let mut held = 0;
    assert_fault(managed_arscr(p), Status::FaultMeasurementLost, |c, t| {
        let st = c.step(t, TS, &nan, &hold(0.0));
        if st.status == Status::Held {
            held += 1;
        }
        st.status
    });
    assert_eq!(held, p.max_rejected_samples);
    // Skew beyond the limit (3 mm > 2 mm).
    let skewed = Measurement {
        x_m: [0.0, 3e-3],
        ..Default::default()
    };
    assert_fault(managed_arscr(p), Status::FaultSkew, |c, t| {
        c.step(t, TS, &skewed, &hold(0.0)).status
    });
    // Non-finite command.
    let div = Managed::new(Diverging(0, 0.0), p, ForceLimits::default()).unwrap();
    assert_fault(div, Status::FaultNonFinite, |c, t| {
        c.step(t, TS, &Measurement::default(), &hold(0.0)).status
    });
    // Bad periods: NaN, negative, zero.
    for bad_dt in [f64::NAN, -TS, 0.0, f64::INFINITY] {
        assert_fault(managed_arscr(p), Status::FaultPeriod, |c, t| {
            c.step(t, bad_dt, &Measurement::default(), &hold(0.0))
                .status
        });
    }
    // External fault input (the seam for a safety monitor).
    assert_fault(managed_arscr(p), Status::FaultExternal, |c, _t| {
        c.fault_input(FaultCause::External)
    });
}

/// S1 tracked by ARSCR for 3 s; the loop's period is `TS·(1 + jitter·w_k)`, `w_k` uniform in
/// [−1, 1] (a fixed LCG). `aware`: the controller and the filter get the measured period;
/// otherwise they assume `TS`. Returns (RMS e_x, RMS e_s) over [1, 3] s, m.
fn s1_with_jitter(jitter: f64, aware: bool) -> (f64, f64) {
    let mut plant = Plant::new(0.0, 0.0);
    let mut pipe = pipeline();
    let mut c = managed_arscr(LifecycleParams::default());
    let m0 = pipe.measure(plant.counts(), TS, 0.1, 0.0);
    assert_eq!(c.activate(&m0, [0.0; 2]), Status::Ok);
    let mut lcg: u64 = 0x2545_f491_4f6c_dd1d;
    let (mut t, mut dt) = (0.0, TS);
    let (mut sx, mut ss, mut n) = (0.0, 0.0, 0);
    while t < 3.0 {
        let told = if aware { dt } else { TS };
        let m = pipe.measure(plant.counts(), told, 0.1, 0.0);
        let r = Trajectory::S1.eval(t);
        let st = c.step(t, told, &m, &r);
        assert_eq!(st.status, Status::Ok, "t = {t}");
        if t >= 1.0 {
            let x = plant.s[0];
            sx += (x - r.pos_m).powi(2);
            ss += plant.skew_m().powi(2);
            n += 1;
        }
        lcg = lcg
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let w = ((lcg >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
        dt = TS * (1.0 + jitter * w);
        plant.advance(dt, st.u_n, [0.0; 2]);
        t += dt;
    }
    ((sx / n as f64).sqrt(), (ss / n as f64).sqrt())
}

#[test]
fn jitter_of_20_percent_stays_within_the_stated_bound() {
    let (ex0, es0) = s1_with_jitter(0.0, true);
    let (ex, es) = s1_with_jitter(0.2, true);
    let (ex_n, es_n) = s1_with_jitter(0.2, false);
    eprintln!(
        "S1 RMS over [1,3] s: nominal e_x {ex0:.3e} e_s {es0:.3e}; ±20 % jitter, period-aware \
         e_x {ex:.3e} e_s {es:.3e}; period-unaware e_x {ex_n:.3e} e_s {es_n:.3e} (m)"
    );
    // Stated bound (docs/EMBEDDING.md): with the measured period, ±20 % jitter raises the RMS
    // tracking and synchronous errors by at most 50 % plus one encoder count.
    assert!(ex <= 1.5 * ex0 + RES, "e_x {ex} vs nominal {ex0}");
    assert!(es <= 1.5 * es0 + RES, "e_s {es} vs nominal {es0}");
}
