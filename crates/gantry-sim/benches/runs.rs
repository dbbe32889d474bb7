//! Wall time of a whole closed-loop run for each case of `benches/common/mod.rs` (criterion),
//! then, from the best of a few timed runs, the cost per simulated sample, the real-time factor
//! and the ratio of a 200 s run to a 20 s one (linear cost gives 10). "Simulation only" streams
//! the samples to a counter (no log kept, as `gantry paper` runs now); the line after it adds
//! the sinks `gantry paper` uses: two metrics accumulators, the figure decimator and the CSV
//! writer (into `io::sink()`, so the disk is not timed). Two more lines: the simulation with a
//! counter that reads no controller signals (`Sink::needs_signals` false: the engine skips
//! `signals()`, as for a campaign's metrics-only run), and with the two metrics accumulators
//! only (which read no signals either).
//!
//! `cargo bench -p gantry-sim --bench runs`

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_core::control::AnyController;
use gantry_sim::{simulate_into, CsvSink, Decimator, Drive, Sample, SimConfig, Sink};

mod common;

/// Counts the samples (keeps nothing); `.1` is its answer to `needs_signals`.
struct Count(usize, bool);

impl Sink for Count {
    fn push(&mut self, s: &Sample) {
        black_box(s);
        self.0 += 1;
    }

    fn needs_signals(&self) -> bool {
        self.1
    }
}

/// Simulation only: the samples are counted, nothing is kept (the signals are read, as every
/// sink did before `Sink::needs_signals`).
fn run(cfg: &SimConfig, ctrl: &mut AnyController) -> usize {
    let mut n = Count(0, true);
    match simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut n) {
        Ok(()) => n.0,
        Err(e) => panic!("the bench run failed: {e}"),
    }
}

/// Simulation only, the counter reading no controller signals.
fn run_lean(cfg: &SimConfig, ctrl: &mut AnyController) -> usize {
    let mut n = Count(0, false);
    match simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut n) {
        Ok(()) => n.0,
        Err(e) => panic!("the bench run failed: {e}"),
    }
}

/// The two metrics accumulators of `gantry paper` only (no log, no figures, no signals).
fn run_with_metrics(cfg: &SimConfig, ctrl: &mut AnyController) -> usize {
    let (mut whole, mut steady) = common::table_accumulators(cfg);
    let mut count = Count(0, false);
    let mut sinks = (&mut count, (&mut whole, &mut steady));
    if let Err(e) = simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut sinks) {
        panic!("the bench run failed: {e}");
    }
    black_box((whole.finish().ok(), steady.finish().ok()));
    count.0
}

/// The run with what `gantry paper` attaches: metrics (whole run and steady window), the figure
/// decimator and the full-rate CSV log (written to `io::sink()`).
fn run_with_outputs(cfg: &SimConfig, ctrl: &mut AnyController) -> usize {
    let (mut whole, mut steady) = common::table_accumulators(cfg);
    let mut thin = Decimator::new(2000);
    let mut csv = CsvSink::new(std::io::sink());
    let mut sinks = ((&mut whole, &mut steady), &mut thin, &mut csv);
    if let Err(e) = simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut sinks) {
        panic!("the bench run failed: {e}");
    }
    black_box((
        whole.finish().ok(),
        steady.finish().ok(),
        thin.finish().len(),
    ));
    match csv.finish() {
        Ok((_, rows)) => rows as usize,
        Err(e) => panic!("io::sink failed: {e}"),
    }
}

/// Best wall time of `n` runs, s, and the number of samples of a run.
fn best_of(
    n: usize,
    cfg: &SimConfig,
    ctrl: &mut AnyController,
    f: fn(&SimConfig, &mut AnyController) -> usize,
) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut samples = 0;
    for _ in 0..n {
        let t0 = Instant::now();
        samples = f(cfg, ctrl);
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
        let (t20, n20) = best_of(10, &cfg, &mut ctrl, run);
        let long = SimConfig {
            duration_s: 10.0 * cfg.duration_s,
            ..cfg
        };
        let (t200, _) = best_of(3, &long, &mut ctrl, run);
        let (t_out, _) = best_of(10, &cfg, &mut ctrl, run_with_outputs);
        let (t_lean, _) = best_of(10, &cfg, &mut ctrl, run_lean);
        let (t_met, _) = best_of(10, &cfg, &mut ctrl, run_with_metrics);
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
        println!(
            "{}: with metrics, decimator and CSV (to io::sink): {:.2} ms per run (best of 10), \
             {:.0} ns per sample; the outputs add {:.0} ns per sample",
            case.name,
            t_out * 1e3,
            t_out * 1e9 / n20 as f64,
            (t_out - t20) * 1e9 / n20 as f64
        );
        println!(
            "{}: simulation only, no signals read: {:.2} ms per run (best of 10), {:.0} ns per \
             sample; with the two metrics accumulators only: {:.2} ms, {:.0} ns per sample; load {}",
            case.name,
            t_lean * 1e3,
            t_lean * 1e9 / n20 as f64,
            t_met * 1e3,
            t_met * 1e9 / n20 as f64,
            std::fs::read_to_string("/proc/loadavg")
                .unwrap_or_default()
                .split_whitespace()
                .next()
                .unwrap_or("?")
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
