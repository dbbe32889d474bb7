//! ARSCR started from an identification against ARSCR started from the paper's Table 2, on
//! the same plant (the paper's true bench) and reference (S1, 20 s).
//!
//! Asserted: the identified ξ0 is closer to the plant's ξ (relative RMS over the nine entries),
//! and the run converges faster: its synchronous and tracking errors over the first 2 s are
//! smaller. The numbers are in docs/IDENTIFICATION.md
//! (`cargo run --release -p gantry-ident --example arscr_start`).

use gantry_core::control::ArscrParams;
use gantry_ident::{identify, IdentOptions};
use gantry_sim::Metrics;

mod common;

fn rel_rms(a: &[f64; 9], truth: &[f64; 9]) -> f64 {
    (a.iter()
        .zip(truth)
        .map(|(x, t)| ((x - t) / t).powi(2))
        .sum::<f64>()
        / 9.0)
        .sqrt()
}

#[test]
fn identified_start_is_closer_and_converges_faster_than_table_2() {
    let (truth, log) = common::experiment(1, true);
    let id = identify(&common::dataset(&log), &IdentOptions::default()).unwrap();
    let paper = ArscrParams::bench();
    let ident = ArscrParams {
        xi0: id.bounds.xi0,
        xi_min: id.bounds.xi_min,
        xi_max: id.bounds.xi_max,
        ..paper
    };
    assert!(rel_rms(&ident.xi0, &truth) < 0.5 * rel_rms(&paper.xi0, &truth));
    let (rp, ri) = (common::arscr_s1(paper), common::arscr_s1(ident));
    let (mp, mi) = (
        Metrics::compute(&rp, 0.0, 2.0).unwrap(),
        Metrics::compute(&ri, 0.0, 2.0).unwrap(),
    );
    assert!(
        mi.e_s.rms < mp.e_s.rms && mi.e_x.rms < mp.e_x.rms,
        "first 2 s: identified e_s {:.3e} e_x {:.3e} vs Table 2 e_s {:.3e} e_x {:.3e}",
        mi.e_s.rms,
        mi.e_x.rms,
        mp.e_s.rms,
        mp.e_x.rms
    );
}
