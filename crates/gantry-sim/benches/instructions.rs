//! Instructions per simulated sample, counted by callgrind through gungraun (one run, no
//! timing, so the figure is stable on a noisy machine). Needs valgrind and the runner:
//!
//! ```sh
//! apt-get install -y valgrind
//! cargo install gungraun-runner --version 0.20.0
//! cargo bench -p gantry-sim --bench instructions
//! ```
//!
//! Each benchmark is one whole closed-loop run of a case of `benches/common/mod.rs` (20 s,
//! 40 001 samples); the setup (configuration, controller) is not counted. Divide the reported
//! `Instructions` by the number of samples for the figure per sample (docs/PERFORMANCE.md).
//! Adding a bench: one line in `common::CASES` and one `#[bench::…]` line below.

use std::hint::black_box;

use gantry_core::control::AnyController;
use gantry_sim::{run_closed_loop, SimConfig, SimLog};
use gungraun::{library_benchmark, library_benchmark_group, main};

mod common;

#[library_benchmark]
#[bench::ideal_s1_arscr(common::case("ideal_s1_arscr"))]
#[bench::realistic_s1_arscr(common::case("realistic_s1_arscr"))]
fn run_20s(case: (SimConfig, AnyController)) -> SimLog {
    let (cfg, mut ctrl) = case;
    match run_closed_loop(black_box(&cfg), &mut ctrl) {
        Ok(log) => black_box(log),
        Err(e) => panic!("the bench run failed: {e}"),
    }
}

library_benchmark_group!(name = runs; benchmarks = run_20s);

main!(library_benchmark_groups = runs);
