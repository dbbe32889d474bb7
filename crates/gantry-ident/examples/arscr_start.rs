//! ARSCR from the paper's Table 2 against ARSCR from an identification, on the paper's true
//! bench and reference S1 (20 s). Prints the table of docs/IDENTIFICATION.md:
//!
//! `cargo run --release -p gantry-ident --example arscr_start`

use gantry_core::control::ArscrParams;
use gantry_ident::{identify, IdentOptions};
use gantry_sim::{Metrics, SimLog};

#[path = "../tests/common/mod.rs"]
mod common;

fn rel_rms(a: &[f64; 9], truth: &[f64; 9]) -> f64 {
    (a.iter()
        .zip(truth)
        .map(|(x, t)| ((x - t) / t).powi(2))
        .sum::<f64>()
        / 9.0)
        .sqrt()
}

fn main() {
    let (truth, log) = common::experiment(1, true);
    let id = identify(&common::dataset(&log), &IdentOptions::default()).expect("identify");
    let paper = ArscrParams::bench();
    let ident = ArscrParams {
        xi0: id.bounds.xi0,
        xi_min: id.bounds.xi_min,
        xi_max: id.bounds.xi_max,
        ..paper
    };
    println!("| start | ‖ξ0 − ξ‖ rel RMS | e_s RMS 0–2 s (µm) | e_x RMS 0–2 s (µm) | e_s RMS 10–20 s (µm) | e_x RMS 10–20 s (µm) | ξ̂ rel RMS error at 2 s | e_x settle (s) |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (name, p) in [("paper Table 2", paper), ("identified", ident)] {
        let r = common::arscr_s1(p);
        let (first, steady) = (
            Metrics::compute(&r, 0.0, 2.0).unwrap(),
            Metrics::compute(&r, 10.0, 20.0).unwrap(),
        );
        let whole = Metrics::whole_run(&r).unwrap();
        println!(
            "| {name} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.2} |",
            rel_rms(&p.xi0, &truth),
            first.e_s.rms * 1e6,
            first.e_x.rms * 1e6,
            steady.e_s.rms * 1e6,
            steady.e_x.rms * 1e6,
            rel_rms(&xi_at(&r, 2.0), &truth),
            whole.e_x.settling_time_s,
        );
    }
}

fn xi_at(log: &SimLog, t_s: f64) -> [f64; 9] {
    let k = (t_s / log.ts_s).round() as usize;
    log.samples()[k.min(log.len() - 1)].xi_hat
}
