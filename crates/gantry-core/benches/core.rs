//! Cost of one `update()` of each controller and of one `Estimator::step` of each estimator
//! (criterion). Run with `cargo bench -p gantry-core --bench core`.
//!
//! Each iteration feeds a plausible, changing measurement on the S1 reference (so the guard,
//! the regressor and the adaptation do their real work) and advances the sample index.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_core::control::{
    Arscr, ArscrParams, Ccc, CccGains, Controller, MasterSlave, Measurement, Pd, PdGains,
};
use gantry_core::control::{Lqg, LqgParams, Observed, ObservedParams};
use gantry_core::estimator::{Estimator, EstimatorKind, EstimatorParams};
use gantry_core::trajectory::{RefSample, Trajectory};
use gantry_core::{ForceLimits, PlantParams};

/// 4096 precomputed samples of S1 with a small tracking error, so the benchmark measures the
/// controller and not the reference's `sin`/`exp`.
fn inputs() -> Vec<(f64, Measurement, RefSample)> {
    (0..4096)
        .map(|k| {
            let t = 2.0 + f64::from(k) * 5e-4;
            let r = Trajectory::S1.eval(t);
            let e = 5e-6 * libm::sin(37.0 * t);
            let m = Measurement {
                x_m: [r.pos_m + e, r.pos_m - e],
                v_mps: [r.vel_mps + 1e-3, r.vel_mps - 1e-3],
                h_m: 0.1,
                hd_mps: 0.0,
            };
            (t, m, r)
        })
        .collect()
}

fn bench_one(c: &mut Criterion, name: &str, ctrl: &mut dyn Controller) {
    let data = inputs();
    let mut k = 0usize;
    c.bench_function(&format!("update/{name}"), |b| {
        b.iter(|| {
            let (t, m, r) = &data[k & 4095];
            if k & 4095 == 4095 {
                ctrl.reset();
            }
            k += 1;
            black_box(ctrl.update(black_box(*t), black_box(m), black_box(r)))
        })
    });
}

fn controllers(c: &mut Criterion) {
    let lim = ForceLimits::default();
    bench_one(c, "PD", &mut Pd::new(PdGains::paper(), lim).unwrap());
    bench_one(c, "CCC", &mut Ccc::new(CccGains::paper(), lim).unwrap());
    bench_one(
        c,
        "master-slave",
        &mut MasterSlave::new(PdGains::paper(), lim).unwrap(),
    );
    bench_one(
        c,
        "RSCR",
        &mut Arscr::rscr(ArscrParams::bench(), lim).unwrap(),
    );
    bench_one(
        c,
        "ARSCR",
        &mut Arscr::new(ArscrParams::bench(), lim).unwrap(),
    );
    bench_one(c, "LQG", &mut Lqg::new(LqgParams::bench(), lim).unwrap());
    for (name, kind) in [
        (
            "ARSCR+Kalman",
            EstimatorKind::Kalman {
                force_noise_rms_n: 20.0,
            },
        ),
        (
            "ARSCR+DOB",
            EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
        ),
    ] {
        let est = Estimator::new(
            &PlantParams::paper(),
            EstimatorParams {
                kind,
                ..EstimatorParams::default()
            },
        )
        .unwrap();
        let inner = Arscr::new(ArscrParams::bench(), lim).unwrap();
        let p = ObservedParams {
            delay: true,
            compensate: true,
        };
        bench_one(c, name, &mut Observed::new(inner, est, lim, p).unwrap());
    }
}

/// One `Estimator::step` per iteration on the positions of [`inputs`] and a plausible applied
/// force, every estimator kind (`step/<kind>`).
fn estimators(c: &mut Criterion) {
    let data: Vec<([f64; 2], [f64; 2])> = inputs()
        .iter()
        .map(|(t, m, _)| {
            let f = 150.0 * libm::sin(3.0 * t) + 20.0 * libm::sin(91.0 * t);
            (m.x_m, [f + 5.0, f - 5.0])
        })
        .collect();
    for (name, kind) in [
        ("difference", EstimatorKind::Difference),
        ("low-pass", EstimatorKind::LowPass { cutoff_hz: 500.0 }),
        (
            "kalman",
            EstimatorKind::Kalman {
                force_noise_rms_n: 20.0,
            },
        ),
        (
            "kalman-disturbance",
            EstimatorKind::KalmanDisturbance {
                force_noise_rms_n: 20.0,
                drift_n_per_sqrt_s: 2e4,
            },
        ),
        (
            "disturbance",
            EstimatorKind::Disturbance { bandwidth_hz: 40.0 },
        ),
    ] {
        let mut est = Estimator::new(
            &PlantParams::paper(),
            EstimatorParams {
                kind,
                ..EstimatorParams::default()
            },
        )
        .unwrap();
        let mut k = 0usize;
        c.bench_function(&format!("step/{name}"), |b| {
            b.iter(|| {
                let (x, u) = &data[k & 4095];
                k += 1;
                black_box(est.step(black_box(*x), black_box(*u)))
            })
        });
    }
}

criterion_group!(benches, controllers, estimators);
criterion_main!(benches);
