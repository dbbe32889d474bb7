//! The figure of docs/IDENTIFICATION.md: ARSCR on the paper's true bench and S1 started from
//! Table 2 against started from the ξ0 and bounds `gantry identify` derived from one
//! `closed-loop-sine` log (seed 1). Writes `DIR/ident_arscr_start.svg` and `.png`:
//!
//! `cargo run --release -p gantry-cli --example ident_arscr_figure -- docs/img`

use std::path::PathBuf;

use gantry_cli::plot::{decimate_minmax, Figure, Panel, Series};
use gantry_core::control::ArscrParams;
use gantry_ident::{identify, IdentOptions};
use plotters::style::RGBColor;

#[path = "../../gantry-ident/tests/common/mod.rs"]
mod common;

fn rel_rms(a: &[f64; 9], truth: &[f64; 9]) -> f64 {
    (a.iter()
        .zip(truth)
        .map(|(x, t)| ((x - t) / t).powi(2))
        .sum::<f64>()
        / 9.0)
        .sqrt()
}

fn main() -> anyhow::Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs/img".into()));
    let (truth, log) = common::experiment(1, true);
    let id = identify(&common::dataset(&log), &IdentOptions::default())?;
    let paper = ArscrParams::bench();
    let ident = ArscrParams {
        xi0: id.bounds.xi0,
        xi_min: id.bounds.xi_min,
        xi_max: id.bounds.xi_max,
        ..paper
    };
    let runs = [
        (
            "Table 2 start",
            RGBColor(214, 39, 40),
            common::arscr_s1(paper),
        ),
        (
            "identified start",
            RGBColor(31, 119, 180),
            common::arscr_s1(ident),
        ),
    ];
    let mut es = Panel::new("synchronous error e_s, first 3 s", "t (s)", "e_s")
        .length()
        .x_fixed(0.0, 3.0);
    let mut ex = Panel::new("tracking error e_x, first 3 s", "t (s)", "e_x")
        .length()
        .x_fixed(0.0, 3.0);
    let mut xi = Panel::new(
        "parameter estimate: rel. RMS error of ξ̂ over the nine entries",
        "t (s)",
        "rel. RMS error (-)",
    )
    .log();
    for (name, color, r) in &runs {
        let s = r.samples();
        let first: Vec<&gantry_sim::Sample> = s.iter().filter(|p| p.t <= 3.0).collect();
        let t: Vec<f64> = first.iter().map(|p| p.t).collect();
        let pts = |f: fn(&gantry_sim::Sample) -> f64| -> Vec<(f64, f64)> {
            decimate_minmax(&t, &first.iter().map(|&p| f(p)).collect::<Vec<_>>(), 1500)
        };
        es = es.with(Series::line(*name, *color, pts(|p| p.e_s)));
        ex = ex.with(Series::line(*name, *color, pts(|p| p.e_x)));
        let err: Vec<(f64, f64)> = s
            .iter()
            .step_by(10)
            .map(|p| (p.t, rel_rms(&p.xi_hat, &truth)))
            .collect();
        xi = xi.with(Series::line(*name, *color, err));
    }
    let fig = Figure::new(
        "ident_arscr_start",
        "ARSCR (bench preset) on the true bench, S1: Table 2 start vs identified start",
        vec![es, ex, xi],
        1,
        (900, 300),
    )
    .note(format!(
        "Identified from one closed-loop-sine log (PD, ideal bench, seed 1): ξ0 rel. RMS error {:.3} \
         against {:.3} for Table 2; mb is not identified and keeps the prior. \
         cargo run --release -p gantry-cli --example ident_arscr_figure",
        rel_rms(&ident.xi0, &truth),
        rel_rms(&paper.xi0, &truth)
    ));
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("ident_arscr_start.svg"), fig.to_svg()?)?;
    std::fs::write(dir.join("ident_arscr_start.png"), fig.to_png()?)?;
    println!(
        "wrote {}",
        dir.join("ident_arscr_start.{svg,png}").display()
    );
    Ok(())
}
