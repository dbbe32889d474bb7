//! The Rust run the C example is compared with: the simulator's S1 run of ARSCR (bench preset,
//! paper bench, 1 µm encoders, 500 Hz velocity filter), one line per sample with the bits of
//! `u1 u2 x1 x2` (N, N, m, m) in hex — the format `examples/c/s1_arscr.c` prints.
//!
//! `cargo run -p gantry-ffi --release --example s1_reference -- DURATION_S > rust.txt`

use gantry_core::control::{Arscr, ArscrParams};
use gantry_sim::{run_closed_loop, SimConfig};

fn main() {
    let arg = std::env::args().nth(1).unwrap_or_else(|| "20".into());
    let Ok(duration_s) = arg.parse::<f64>() else {
        eprintln!("s1_reference: DURATION_S: expected a number of seconds, got `{arg}`");
        std::process::exit(2);
    };
    let cfg = SimConfig {
        duration_s,
        ..SimConfig::default()
    };
    let run = Arscr::new(ArscrParams::bench(), cfg.limits)
        .map_err(|e| e.to_string())
        .and_then(|mut c| run_closed_loop(&cfg, &mut c).map_err(|e| e.to_string()));
    let log = match run {
        Ok(log) => log,
        Err(e) => {
            eprintln!("s1_reference: {e}");
            std::process::exit(2);
        }
    };
    let mut out = String::with_capacity(log.samples.len() * 70);
    for s in &log.samples {
        use std::fmt::Write;
        let _ = writeln!(
            out,
            "{:016x} {:016x} {:016x} {:016x}",
            s.u1.to_bits(),
            s.u2.to_bits(),
            s.x1.to_bits(),
            s.x2.to_bits()
        );
    }
    print!("{out}");
}
