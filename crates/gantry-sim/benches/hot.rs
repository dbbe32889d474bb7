//! A plain loop over one case of `benches/common/mod.rs`, for profilers and for checking that
//! a speed-up changed no result: `perf record`/`valgrind` run it without criterion's
//! machinery around it, and it prints
//!
//! - the best wall time and the best CPU time (this thread's, from `/proc/thread-self/schedstat`,
//!   so time the scheduler gave to other processes is not counted) of `RUNS` timed runs, per run
//!   and per sample, and the 1-minute load average; the timed runs hand their samples to a
//!   counter (as `benches/runs.rs`' "simulation only") or the sinks `SINKS` names;
//! - a 64-bit FNV-1a hash of the bits of every field of every sample of one more, untimed run:
//!   equal hashes before and after a change mean bit-identical logs.
//!
//! `cargo bench -p gantry-sim --bench hot -- [CASE] [RUNS] [DURATION_S] [SINKS]`
//! (defaults: `ideal_s1_arscr`, 10, the case's 20 s, `count`). `SINKS` picks what the timed runs
//! feed: `count` (the counter, reading every field, signals included), `lean` (the counter,
//! saying it reads no controller signals, as a campaign's metrics-only run), `metrics` (the
//! two metrics accumulators of `gantry paper` beside the lean counter), `outputs` (those, the
//! figure decimator and the CSV writer into `io::sink()`, as
//! `benches/runs.rs`' second line). The hash run always uses the hashing sink.

use std::hint::black_box;
use std::time::Instant;

use gantry_core::control::AnyController;
use gantry_sim::{simulate_into, CsvSink, Decimator, Drive, Sample, SimConfig, Sink};

mod common;

/// Hashes every sample's bits (FNV-1a over the 64-bit words) and counts the samples.
struct Hash {
    h: u64,
    n: usize,
}

impl Hash {
    fn word(&mut self, v: f64) {
        for b in v.to_bits().to_le_bytes() {
            self.h ^= u64::from(b);
            self.h = self.h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

impl Sink for Hash {
    fn push(&mut self, s: &Sample) {
        let head = [
            s.t,
            s.x1,
            s.x2,
            s.x,
            s.theta,
            s.h,
            s.v1,
            s.v2,
            s.x_ref,
            s.v_ref,
            s.e_s,
            s.e_x,
            s.u1,
            s.u2,
            s.x1_meas,
            s.x2_meas,
            s.v1_est,
            s.v2_est,
            s.u1_unsat,
            s.u2_unsat,
            s.d1,
            s.d2,
            s.f_h,
            s.lyapunov,
            s.lambda,
            s.epsilon_eff,
        ];
        for v in head
            .into_iter()
            .chain(s.xi_hat)
            .chain([s.tool_defl, s.eta_bend, s.eta_tors])
        {
            self.word(v);
        }
        self.n += 1;
    }
}

/// Counts the samples (keeps nothing); `.1` is what it answers to `needs_signals`.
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

/// This thread's CPU time so far, s (`/proc/thread-self/schedstat`, first field, ns).
fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(f64::NAN, |ns| ns as f64 * 1e-9)
}

/// One run feeding the sinks named by `sinks`; returns the number of samples. Not inlined, so
/// callgrind can count it alone (`--toggle-collect=hot::timed_run`).
#[inline(never)]
fn timed_run(cfg: &SimConfig, ctrl: &mut AnyController, sinks: &str) -> usize {
    let (mut whole, mut steady) = common::table_accumulators(cfg);
    // Only the `count` mode asks for the controller's signals (as every sink did before
    // `Sink::needs_signals`); in the others the counter reads nothing.
    let mut count = Count(0, sinks == "count");
    let r = match sinks {
        "count" | "lean" => simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut count),
        "metrics" => {
            let mut s = (&mut count, (&mut whole, &mut steady));
            simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut s)
        }
        "outputs" => {
            let mut thin = Decimator::new(2000);
            let mut csv = CsvSink::new(std::io::sink());
            let r = {
                let mut s = (&mut count, (&mut whole, &mut steady), (&mut thin, &mut csv));
                simulate_into(black_box(cfg), Drive::Closed(ctrl), &mut s)
            };
            black_box(thin.finish().len());
            if let Err(e) = csv.finish() {
                panic!("io::sink failed: {e}");
            }
            r
        }
        other => panic!("unknown SINKS {other:?}: count, lean, metrics or outputs"),
    };
    if let Err(e) = r {
        panic!("the bench run failed: {e}");
    }
    black_box((whole.finish().ok(), steady.finish().ok()));
    count.0
}

fn main() {
    // `cargo bench` passes `--bench`; the other arguments are ours.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let name = args.first().map_or("ideal_s1_arscr", String::as_str);
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let sinks = args.get(3).map_or("count", String::as_str);
    let (mut cfg, mut ctrl) = common::case(name);
    if let Some(d) = args.get(2).and_then(|s| s.parse().ok()) {
        cfg.duration_s = d;
    }
    let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..runs {
        let (w0, c0) = (Instant::now(), cpu_s());
        black_box(timed_run(&cfg, &mut ctrl, sinks));
        best_cpu = best_cpu.min(cpu_s() - c0);
        best_wall = best_wall.min(w0.elapsed().as_secs_f64());
    }
    let mut hash = Hash {
        h: 0xcbf2_9ce4_8422_2325,
        n: 0,
    };
    if let Err(e) = simulate_into(&cfg, Drive::Closed(&mut ctrl), &mut hash) {
        panic!("the bench run failed: {e}");
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let n = hash.n as f64;
    println!(
        "{name} ({sinks}): {} s, {} samples, best of {runs}: wall {:.2} ms ({:.0} ns per sample), \
         CPU {:.2} ms ({:.0} ns per sample); load {}; hash {:016x}",
        cfg.duration_s,
        hash.n,
        best_wall * 1e3,
        best_wall * 1e9 / n,
        best_cpu * 1e3,
        best_cpu * 1e9 / n,
        load.split_whitespace().next().unwrap_or("?"),
        hash.h
    );
}
