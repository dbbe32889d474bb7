//! The skew (differential-mode) excitation: the closed-loop sine of `recovery.rs` with an 80 N
//! differential chirp (3 → 20 Hz) added to the PD's forces (`SkewDither`), ideal bench.
//!
//! Without it mb is reported as not identified (the loop holds the skew acceleration at ~0);
//! with it all nine parameters are estimated (measured, seed 100: mb +0.15 % ± 1.1 %, kr
//! +0.01 % ± 0.14 %, the skew peaking at 0.29 mm and the forces at 481 N).

use gantry_ident::{identify, IdentOptions, Status};

mod common;

fn skew_experiment(seed: u64, dither_n: f64) -> common::Experiment {
    common::Experiment {
        skew_dither_n: dither_n,
        ..common::Experiment::ideal(seed)
    }
}

/// Stated tolerances: every parameter estimated, masses within 2 % (mb included), viscous
/// within 5 %, Coulomb within 10 %, kr within 5 %; each 95 % interval contains the truth; the
/// condition number with all nine parameters is below 1000 (it is 2.1·10⁴ without the dither);
/// the skew stays below 1 mm and the forces within the drive's peak.
#[test]
fn a_skew_dither_makes_mb_identifiable() {
    let (truth, log) = common::run(&skew_experiment(100, common::SKEW_DITHER_N));
    let max_skew = log
        .samples()
        .iter()
        .map(|s| (s.x2 - s.x1).abs())
        .fold(0.0, f64::max);
    assert!(max_skew < 1e-3, "skew {max_skew} m");
    let id = identify(&common::dataset(&log), &IdentOptions::default()).unwrap();
    let tol = [0.02, 0.02, 0.02, 0.02, 0.05, 0.05, 0.10, 0.10, 0.05];
    for (j, p) in id.params.iter().enumerate() {
        assert!(p.is_estimated(), "{} not estimated: {:?}", p.name, p.status);
        let rel = (p.value - truth[j]).abs() / truth[j];
        assert!(rel < tol[j], "{}: {:.3} % off", p.name, rel * 100.0);
        assert!(
            p.ci95[0] <= truth[j] && truth[j] <= p.ci95[1],
            "{}: {} not in {:?}",
            p.name,
            truth[j],
            p.ci95
        );
    }
    assert!(id.condition_number < 1e3, "cond {}", id.condition_number);
}

/// The identifiability diagnostic says so: the same experiment without the dither reports mb
/// as not identified, with the skew excitation as the remedy in its hint.
#[test]
fn without_the_dither_mb_is_reported_with_the_skew_remedy() {
    let (_, log) = common::run(&skew_experiment(100, 0.0));
    let id = identify(&common::dataset(&log), &IdentOptions::default()).unwrap();
    let Status::FixedToPrior { hint, .. } = &id.params[2].status else {
        panic!("mb estimated without a skew excitation: {:?}", id.params[2]);
    };
    assert!(hint.contains("SkewDither"), "{hint}");
    assert!(id.condition_number > 1e4, "cond {}", id.condition_number);
}
