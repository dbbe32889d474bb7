//! LQG on the simulated bench (true-bench plant, 1 µm encoders, one-sample delay, S1, steady
//! window 10–20 s) with its design model off: masses scaled, friction known exactly, and a few
//! bandwidths. Prints a Markdown table (errors in µm).
//!
//! `cargo run --release -p gantry-sim --example lqg_robustness [duration_s]`

use gantry_core::control::{Lqg, LqgParams};
use gantry_core::params::PlantParams;
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let duration_s: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20.0);
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        computation_delay: true,
        duration_s,
        ..SimConfig::default()
    };
    let table2 = PlantParams::paper();
    let masses = |s: f64| PlantParams {
        m1_kg: table2.m1_kg * s,
        m2_kg: table2.m2_kg * s,
        mb_kg: table2.mb_kg * s,
        mh_kg: table2.mh_kg * s,
        ..table2
    };
    let cases: Vec<(String, LqgParams)> = vec![
        ("Table 2 (default), 40 Hz".into(), LqgParams::bench()),
        (
            "masses ×0.8".into(),
            LqgParams {
                design: masses(0.8),
                ..LqgParams::bench()
            },
        ),
        (
            "masses ×1.2".into(),
            LqgParams {
                design: masses(1.2),
                ..LqgParams::bench()
            },
        ),
        (
            "friction and kr of the true bench".into(),
            LqgParams {
                design: PlantParams::paper_true_bench(),
                ..LqgParams::bench()
            },
        ),
        (
            "no feedforward".into(),
            LqgParams {
                feedforward: false,
                ..LqgParams::bench()
            },
        ),
        (
            "20 Hz".into(),
            LqgParams {
                bandwidth_hz: [20.0, 20.0],
                ..LqgParams::bench()
            },
        ),
        (
            "80 Hz".into(),
            LqgParams {
                bandwidth_hz: [80.0, 80.0],
                ..LqgParams::bench()
            },
        ),
        (
            "120 Hz".into(),
            LqgParams {
                bandwidth_hz: [120.0, 120.0],
                ..LqgParams::bench()
            },
        ),
        (
            "160 Hz".into(),
            LqgParams {
                bandwidth_hz: [160.0, 160.0],
                ..LqgParams::bench()
            },
        ),
        (
            "120 Hz, masses ×0.8".into(),
            LqgParams {
                bandwidth_hz: [120.0, 120.0],
                design: masses(0.8),
                ..LqgParams::bench()
            },
        ),
        (
            "120 Hz, masses ×1.2".into(),
            LqgParams {
                bandwidth_hz: [120.0, 120.0],
                design: masses(1.2),
                ..LqgParams::bench()
            },
        ),
        (
            "40 Hz, drift ×10 (faster d̂)".into(),
            LqgParams {
                drift_n_per_sqrt_s: 2e5,
                ..LqgParams::bench()
            },
        ),
    ];
    println!("| LQG design | ss e_s RMS | ss e_s max | ss e_x RMS | ss e_x max | u RMS (N) |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (label, p) in cases {
        let mut c = Lqg::new(p, cfg.limits)?;
        match run_closed_loop(&cfg, &mut c) {
            Ok(log) => {
                let m = Metrics::compute(&log, duration_s / 2.0, duration_s)?;
                println!(
                    "| {label} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} |",
                    m.e_s.rms * 1e6,
                    m.e_s.max_abs * 1e6,
                    m.e_x.rms * 1e6,
                    m.e_x.max_abs * 1e6,
                    m.u[0].rms.max(m.u[1].rms)
                );
            }
            Err(e) => println!("| {label} | diverged: {e} | | | | |"),
        }
    }
    Ok(())
}
