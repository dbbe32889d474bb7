//! ARSCR on the paper's S1, on the simulated bench with the "true bench" plant; prints metrics
//! and the final parameter estimate.
//!
//! `cargo run --release -p gantry-sim --example arscr_s1`

use gantry_core::control::{Arscr, ArscrParams};
use gantry_core::params::{PlantParams, XI_NAMES};
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        ..SimConfig::default() // S1, 20 s, 0.5 ms, 1 µm encoders, ±4000 N
    };
    let mut arscr = Arscr::new(ArscrParams::bench(), cfg.limits)?;
    let log = run_closed_loop(&cfg, &mut arscr)?;
    for (label, m) in [
        ("whole run", Metrics::whole_run(&log)?),
        ("15–20 s", Metrics::compute(&log, 15.0, 20.0)?),
    ] {
        println!(
            "{label:>9}: e_s max {:6.2} µm rms {:5.2} µm | e_x max {:6.2} µm rms {:5.2} µm | u rms {:4.0} N",
            m.e_s.max_abs * 1e6,
            m.e_s.rms * 1e6,
            m.e_x.max_abs * 1e6,
            m.e_x.rms * 1e6,
            m.u[0].rms.max(m.u[1].rms),
        );
    }
    let truth = cfg.plant.xi();
    for (j, name) in XI_NAMES.iter().enumerate() {
        println!(
            "{name:>3}: ξ0 {:9.2} → ξ̂ {:9.2} (true {:9.2})",
            arscr.params().xi0[j],
            arscr.xi_hat()[j],
            truth[j]
        );
    }
    Ok(())
}
