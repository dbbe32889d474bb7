//! Writes the log of the skew-dither experiment (PD on the closed-loop sine, an 80 N
//! differential chirp 3 → 20 Hz added to its forces) as gantry's CSV log, for
//! `gantry identify`: the experiment that identifies mb and gives both modes' Bode plots.
//!
//! `cargo run --release -p gantry-ident --example skew_log -- out/ident-skew/log.csv [realistic]`
//! then `gantry identify out/ident-skew/log.csv --out out/ident-skew/identify`.

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "out/ident-skew/log.csv".to_string());
    let realistic = args.next().as_deref() == Some("realistic");
    let (_, log) = common::run(&common::Experiment {
        realistic,
        skew_dither_n: common::SKEW_DITHER_N,
        ..common::Experiment::ideal(1)
    });
    let path = std::path::Path::new(&path);
    if let Some(dir) = path.parent() {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("{}: {e}", dir.display());
            std::process::exit(1);
        }
    }
    if let Err(e) = log.write_csv_path(path) {
        eprintln!("{}: {e}", path.display());
        std::process::exit(1);
    }
    println!("wrote {} ({} samples)", path.display(), log.len());
}
