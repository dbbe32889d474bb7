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

use std::hint::black_box;

use gantry_core::control::{
    AnyController, Arscr, ArscrParams, Ccc, CccGains, Command, Controller, MasterSlave,
    Measurement, Pd, PdGains,
};
use gantry_core::trajectory::{RefSample, Trajectory};
use gantry_core::ForceLimits;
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
fn update_x1000(mut c: Case) -> Case {
    let s = &c.samples;
    c.last = match &mut c.ctrl {
        AnyController::Pd(x) => run(x, s),
        AnyController::Ccc(x) => run(x, s),
        AnyController::MasterSlave(x) => run(x, s),
        AnyController::Arscr(x) => run(x, s),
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

main!(library_benchmark_groups = controllers);
