//! Cost of a 20 s S1 run with the paper's PD on the paper's bench (default config: 1 µm
//! encoders, filtered velocity, default sub-steps). Prints criterion's figures, then the cost
//! per simulated sample and the real-time factor from a separate timed loop.
//!
//! `cargo bench -p gantry-sim --bench sim`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_core::control::{Pd, PdGains};
use gantry_sim::{run_closed_loop, SimConfig};

fn run_s1(cfg: &SimConfig, pd: &mut Pd) -> usize {
    match run_closed_loop(black_box(cfg), pd) {
        Ok(log) => log.len(),
        Err(e) => panic!("the S1 bench run failed: {e}"),
    }
}

fn bench(c: &mut Criterion) {
    let cfg = SimConfig::default();
    let mut pd = match Pd::new(PdGains::paper(), cfg.limits) {
        Ok(pd) => pd,
        Err(e) => panic!("PD gains: {e}"),
    };
    let mut g = c.benchmark_group("sim");
    g.sample_size(20);
    g.bench_function("s1_pd_20s", |b| b.iter(|| run_s1(&cfg, &mut pd)));
    g.finish();

    // Derived figures, from the best of a few timed runs (the least disturbed one).
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..10 {
        let t0 = Instant::now();
        n = run_s1(&cfg, &mut pd);
        best = best.min(t0.elapsed().as_secs_f64());
    }
    let ns_per_sample = best * 1e9 / n as f64;
    let ns_per_substep = ns_per_sample / f64::from(cfg.substeps);
    println!(
        "S1/PD 20 s, {n} samples, {} RK4 sub-steps/sample: {:.3} ms per run, {ns_per_sample:.0} ns \
         per sample ({ns_per_substep:.0} ns per sub-step), real-time factor {:.0}",
        cfg.substeps,
        best * 1e3,
        cfg.duration_s / best
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
