//! Instructions per controller `update()`, counted by callgrind through gungraun: stable on a
//! noisy machine (one run, no timing). Needs valgrind and the runner:
//!
//! ```sh
//! apt-get install -y valgrind
//! cargo install gungraun-runner --version 0.20.0
//! cargo bench -p gantry-core --bench instructions
//! ```
//!
//! Each benchmark runs [`N_UPDATES`] updates on the S1 reference (with the measurement of
//! `benches/core.rs`: a small, changing tracking error, `h = 0.1 m`) after [`N_WARMUP`] updates
//! of warm-up done in the setup, which is not counted. Divide the reported `Instructions` by
//! [`N_UPDATES`] for the figure per update (docs/PERFORMANCE.md). A new controller is one line
//! per benchmark function below plus one arm in [`controller`].
//!
//! The `estimators` group counts [`Estimator::step`] alone (every estimator kind, the same
//! positions and plausible applied forces), and `observed` an estimator in front of ARSCR
//! (`Observed<Arscr>`, as `[estimator]` runs it), both per [`N_UPDATES`] calls.

use std::hint::black_box;

use gantry_core::control::{
    AnyController, Arscr, ArscrParams, Ccc, CccGains, Command, Controller, Lqg, LqgParams,
    MasterSlave, Measurement, Observed, ObservedParams, Pd, PdGains,
};
use gantry_core::estimator::{Estimate, Estimator, EstimatorKind, EstimatorParams};
use gantry_core::trajectory::{RefSample, Trajectory};
use gantry_core::{ForceLimits, PlantParams};
use gungraun::{library_benchmark, library_benchmark_group, main};

/// Counted updates per benchmark.
const N_UPDATES: u32 = 1000;
/// Uncounted warm-up updates before them (the guard's history, ARSCR's estimate moving).
const N_WARMUP: u32 = 1000;

/// One sample of S1 at `t_s` with a small tracking error, as `benches/core.rs`.
fn sample(t_s: f64) -> (f64, Measurement, RefSample) {
    let r = Trajectory::S1.eval(t_s);
    let e = 5e-6 * libm::sin(37.0 * t_s);
    let m = Measurement {
        x_m: [r.pos_m + e, r.pos_m - e],
        v_mps: [r.vel_mps + 1e-3, r.vel_mps - 1e-3],
        h_m: 0.1,
        hd_mps: 0.0,
    };
    (t_s, m, r)
}

fn controller(name: &str) -> AnyController {
    let lim = ForceLimits::default();
    let c: Result<AnyController, _> = match name {
        "PD" => Pd::new(PdGains::paper(), lim).map(Into::into),
        "CCC" => Ccc::new(CccGains::paper(), lim).map(Into::into),
        "master-slave" => MasterSlave::new(PdGains::paper(), lim).map(Into::into),
        "RSCR" => Arscr::rscr(ArscrParams::bench(), lim).map(Into::into),
        "ARSCR" => Arscr::new(ArscrParams::bench(), lim).map(Into::into),
        "LQG" => Lqg::new(LqgParams::bench(), lim).map(Into::into),
        other => panic!("no controller named {other}"),
    };
    c.unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The controller after the warm-up, and the samples of the counted updates.
struct Case {
    ctrl: AnyController,
    samples: Vec<(f64, Measurement, RefSample)>,
    last: Command,
}

fn setup(name: &str) -> Case {
    let mut ctrl = controller(name);
    let t = |k: u32| 2.0 + f64::from(k) * 5e-4;
    for k in 0..N_WARMUP {
        let (t_s, m, r) = sample(t(k));
        black_box(ctrl.update(t_s, &m, &r));
    }
    let samples = (N_WARMUP..N_WARMUP + N_UPDATES)
        .map(|k| sample(t(k)))
        .collect();
    Case {
        ctrl,
        samples,
        last: Command::default(),
    }
}

/// `update()` of the concrete type (static dispatch), over the samples.
fn run<C: Controller>(ctrl: &mut C, samples: &[(f64, Measurement, RefSample)]) -> Command {
    let mut last = Command::default();
    for (t_s, m, r) in samples {
        last = black_box(ctrl.update(black_box(*t_s), black_box(m), black_box(r)));
    }
    last
}

// `update()` alone, N_UPDATES times, called on the concrete type.
#[library_benchmark]
#[bench::pd(setup("PD"))]
#[bench::ccc(setup("CCC"))]
#[bench::master_slave(setup("master-slave"))]
#[bench::rscr(setup("RSCR"))]
#[bench::arscr(setup("ARSCR"))]
#[bench::lqg(setup("LQG"))]
fn update_x1000(mut c: Case) -> Case {
    let s = &c.samples;
    c.last = match &mut c.ctrl {
        AnyController::Pd(x) => run(x, s),
        AnyController::Ccc(x) => run(x, s),
        AnyController::MasterSlave(x) => run(x, s),
        AnyController::Arscr(x) => run(x, s),
        AnyController::Lqg(x) => run(x, s),
        #[allow(unreachable_patterns)] // a variant without its own arm: through the enum
        other => run(other, s),
    };
    c
}

// `update()` then `signals()` through `&mut dyn Controller`, as the simulator calls them every
// sample, N_UPDATES times.
#[library_benchmark]
#[bench::pd(setup("PD"))]
#[bench::ccc(setup("CCC"))]
#[bench::master_slave(setup("master-slave"))]
#[bench::rscr(setup("RSCR"))]
#[bench::arscr(setup("ARSCR"))]
#[bench::lqg(setup("LQG"))]
fn update_and_signals_x1000(mut c: Case) -> Case {
    let ctrl: &mut dyn Controller = black_box(&mut c.ctrl);
    for (t_s, m, r) in &c.samples {
        c.last = black_box(ctrl.update(black_box(*t_s), black_box(m), black_box(r)));
        black_box(ctrl.signals());
    }
    c
}

library_benchmark_group!(
    name = controllers;
    benchmarks = update_x1000, update_and_signals_x1000
);

fn estimator_kind(name: &str) -> EstimatorKind {
    match name {
        "difference" => EstimatorKind::Difference,
        "low-pass" => EstimatorKind::LowPass { cutoff_hz: 500.0 },
        "kalman" => EstimatorKind::Kalman {
            force_noise_rms_n: 20.0,
        },
        "kalman-disturbance" => EstimatorKind::KalmanDisturbance {
            force_noise_rms_n: 20.0,
            drift_n_per_sqrt_s: 2e4,
        },
        "disturbance" => EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
        other => panic!("no estimator named {other}"),
    }
}

/// An estimator after the warm-up, and the `(positions, applied forces)` of the counted steps.
struct EstCase {
    est: Estimator,
    inputs: Vec<([f64; 2], [f64; 2])>,
    last: Estimate,
}

/// Encoder positions of [`sample`] and a plausible applied force (N) at sample `k`.
fn est_input(k: u32) -> ([f64; 2], [f64; 2]) {
    let (t_s, m, _) = sample(2.0 + f64::from(k) * 5e-4);
    let f = 150.0 * libm::sin(3.0 * t_s) + 20.0 * libm::sin(91.0 * t_s);
    (m.x_m, [f + 5.0, f - 5.0])
}

fn est_setup(name: &str) -> EstCase {
    let p = EstimatorParams {
        kind: estimator_kind(name),
        ..EstimatorParams::default()
    };
    let mut est =
        Estimator::new(&PlantParams::paper(), p).unwrap_or_else(|e| panic!("{name}: {e}"));
    for k in 0..N_WARMUP {
        let (x, u) = est_input(k);
        black_box(est.step(x, u));
    }
    EstCase {
        est,
        inputs: (N_WARMUP..N_WARMUP + N_UPDATES).map(est_input).collect(),
        last: Estimate::default(),
    }
}

// `Estimator::step` alone, N_UPDATES times.
#[library_benchmark]
#[bench::difference(est_setup("difference"))]
#[bench::low_pass(est_setup("low-pass"))]
#[bench::kalman(est_setup("kalman"))]
#[bench::kalman_disturbance(est_setup("kalman-disturbance"))]
#[bench::disturbance(est_setup("disturbance"))]
fn step_x1000(mut c: EstCase) -> EstCase {
    for (x, u) in &c.inputs {
        c.last = black_box(c.est.step(black_box(*x), black_box(*u)));
    }
    c
}

library_benchmark_group!(
    name = estimators;
    benchmarks = step_x1000
);

/// ARSCR behind an estimator (`Observed`, delay on, disturbance cancelled), warmed up.
struct ObsCase {
    ctrl: Observed<Arscr>,
    samples: Vec<(f64, Measurement, RefSample)>,
    last: Command,
}

fn obs_setup(name: &str) -> ObsCase {
    let lim = ForceLimits::default();
    let p = EstimatorParams {
        kind: estimator_kind(name),
        ..EstimatorParams::default()
    };
    let est = Estimator::new(&PlantParams::paper(), p).unwrap_or_else(|e| panic!("{name}: {e}"));
    let inner = Arscr::new(ArscrParams::bench(), lim).unwrap_or_else(|e| panic!("{e}"));
    let wiring = ObservedParams {
        delay: true,
        compensate: true,
    };
    let mut ctrl = Observed::new(inner, est, lim, wiring).unwrap_or_else(|e| panic!("{e}"));
    let t = |k: u32| 2.0 + f64::from(k) * 5e-4;
    for k in 0..N_WARMUP {
        let (t_s, m, r) = sample(t(k));
        black_box(ctrl.update(t_s, &m, &r));
    }
    ObsCase {
        ctrl,
        samples: (N_WARMUP..N_WARMUP + N_UPDATES)
            .map(|k| sample(t(k)))
            .collect(),
        last: Command::default(),
    }
}

// `update()` of ARSCR behind an estimator (static dispatch), N_UPDATES times.
#[library_benchmark]
#[bench::arscr_kalman(obs_setup("kalman"))]
#[bench::arscr_disturbance(obs_setup("disturbance"))]
#[bench::arscr_low_pass(obs_setup("low-pass"))]
fn observed_update_x1000(mut c: ObsCase) -> ObsCase {
    c.last = run(&mut c.ctrl, &c.samples);
    c
}

library_benchmark_group!(
    name = observed;
    benchmarks = observed_update_x1000
);

main!(library_benchmark_groups = controllers, estimators, observed);
