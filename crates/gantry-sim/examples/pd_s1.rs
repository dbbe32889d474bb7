//! The paper's S1 on the paper's bench with the per-motor PD: run 20 s, print the metrics.
//!
//! `cargo run --release -p gantry-sim --example pd_s1`

use gantry_core::control::{Pd, PdGains};
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = SimConfig::default(); // paper bench, S1, Ts = 0.5 ms, 1 µm encoders, h = 0.1 m
    let mut pd = Pd::new(PdGains::paper(), cfg.limits)?;
    let log = run_closed_loop(&cfg, &mut pd)?;
    let m = Metrics::compute(&log, 0.0, cfg.duration_s)?;
    println!("S1 / PD, {} samples", log.len());
    println!("e_s: max {:.3e} m, rms {:.3e} m", m.e_s.max_abs, m.e_s.rms);
    println!("e_x: max {:.3e} m, rms {:.3e} m", m.e_x.max_abs, m.e_x.rms);
    for i in 0..2 {
        println!(
            "motor {}: max |e| {:.3e} m, peak |u| {:.1} N, rms u {:.1} N",
            i + 1,
            m.e_motor[i].max_abs,
            m.u[i].peak_abs,
            m.u[i].rms
        );
    }
    Ok(())
}
