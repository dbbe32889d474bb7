//! Wall time of a whole closed-loop run for each case of `benches/common/mod.rs` (criterion),
//! then, from the best of a few timed runs, the cost per simulated sample, the real-time factor
//! and the ratio of a 200 s run to a 20 s one (linear cost gives 10).
//!
//! `cargo bench -p gantry-sim --bench runs`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_core::control::AnyController;
use gantry_sim::{run_closed_loop, SimConfig};

mod common;

fn run(cfg: &SimConfig, ctrl: &mut AnyController) -> usize {
    match run_closed_loop(black_box(cfg), ctrl) {
        Ok(log) => log.len(),
        Err(e) => panic!("the bench run failed: {e}"),
    }
}

/// Best wall time of `n` runs, s, and the number of samples of a run.
fn best_of(n: usize, cfg: &SimConfig, ctrl: &mut AnyController) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut samples = 0;
    for _ in 0..n {
        let t0 = Instant::now();
        samples = run(cfg, ctrl);
        best = best.min(t0.elapsed().as_secs_f64());
    }
    (best, samples)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("run");
    g.sample_size(10);
    for case in common::CASES {
        let (cfg, mut ctrl) = (case.build)();
        g.bench_function(format!("{}_20s", case.name), |b| {
            b.iter(|| run(&cfg, &mut ctrl))
        });
    }
    g.finish();
    for case in common::CASES {
        let (cfg, mut ctrl) = (case.build)();
        let (t20, n20) = best_of(10, &cfg, &mut ctrl);
        let long = SimConfig {
            duration_s: 10.0 * cfg.duration_s,
            ..cfg
        };
        let (t200, _) = best_of(3, &long, &mut ctrl);
        println!(
            "{}: {:.0} s, {n20} samples: {:.2} ms per run (best of 10), {:.0} ns per sample, \
             real-time factor {:.0}; {:.0} s run / {:.0} s run = {:.2}",
            case.name,
            cfg.duration_s,
            t20 * 1e3,
            t20 * 1e9 / n20 as f64,
            cfg.duration_s / t20,
            long.duration_s,
            cfg.duration_s,
            t200 / t20
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
