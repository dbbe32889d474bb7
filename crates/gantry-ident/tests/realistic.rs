//! Identification on the realistic bench (`SimConfig::realistic()`, the `[truth]` plant:
//! stiction and Stribeck friction, beam bending and torsion modes, force ripple and cogging,
//! ±3 % force constants, a 1 kHz current loop, cable drag, base vibration, encoder
//! interpolation error, a one-sample computation delay, 0.1 µm noise), with the closed-loop
//! sine of `recovery.rs`.
//!
//! Measured (seed 100; `cargo run --profile test -p gantry-ident --example ident_survey --
//! realistic 1`): m1 −6.4 %, m2 +3.7 %, mh +0.5 %, B1 −3.3 %, B2 +2.1 %, A1 −2.8 %, A2 +3.6 %,
//! mb and kr not identified, motor 1's force offset 7.7 N, residual 2.3 / 2.0 N RMS. The
//! biases are the realistic effects, not the method:
//! - the force constants: motor 1 gives 1.03 and motor 2 0.97 times the logged force, so every
//!   parameter acting at motor 1 comes out 1/1.03 (−2.9 %) and at motor 2 1/0.97 (+3.1 %) of its
//!   value — in the units of the commanded force, which is what a controller needs;
//! - the cable carrier's stiffness (40 N/m on motor 1): on a 1 Hz sine the position is
//!   `−a/ω²`, so the spring looks like −40/(2π)² = −1.0 kg on m1 (−3.2 %);
//! - the cable's 8 N mean pull: estimated as motor 1's force offset (without the offset
//!   columns it went into the residual, 8.3 N RMS, and took mh with it).
//!
//! Stated tolerances (about twice the measured errors): m1, m2 within 8 %, mh within 10 %,
//! viscous and Coulomb within 6 %; after the two known effects are undone (× 1.03, × 0.97,
//! and 1.0 kg added to m1) within 2 %. The 95 % intervals see the noise only and do not contain these
//! biases (measured over seeds 100–102: m1, m2, B1, A1, A2 covered 0 of 3, mh and B2 3 of 3;
//! with the skew dither kr 3 of 3); the ARSCR bounds, ±10 % at least,
//! do contain the truth, and the test asserts that.

use gantry_ident::{identify, IdentOptions, Identification, Status};

mod common;

fn run(skew_dither_n: f64) -> ([f64; 9], Identification) {
    let (truth, log) = common::run(&common::Experiment {
        realistic: true,
        skew_dither_n,
        ..common::Experiment::ideal(100)
    });
    let id = identify(&common::dataset(&log), &IdentOptions::default()).unwrap();
    (truth, id)
}

#[test]
fn recovers_the_realistic_bench_within_its_stated_biases() {
    let (truth, id) = run(0.0);
    let tol = [0.08, 0.08, f64::NAN, 0.10, 0.06, 0.06, 0.06, 0.06, f64::NAN];
    // The two known realistic effects, undone: force constants 1 ± 0.03, the cable spring.
    let kf = 0.03;
    let cable_kg = 40.0 / (2.0 * std::f64::consts::PI).powi(2);
    let undo = |j: usize, v: f64| match j {
        0 => v * (1.0 + kf) + cable_kg,
        4 | 6 => v * (1.0 + kf),
        1 | 5 | 7 => v * (1.0 - kf),
        _ => v,
    };
    for (j, p) in id.params.iter().enumerate() {
        if j == 2 || j == 8 {
            // mb, kr: no skew excitation here, and the model error hides them.
            assert!(
                matches!(p.status, Status::FixedToPrior { .. }),
                "{} should be reported as not identified: {p:?}",
                p.name
            );
            continue;
        }
        assert!(p.is_estimated(), "{} not estimated: {:?}", p.name, p.status);
        let rel = (p.value - truth[j]).abs() / truth[j];
        assert!(rel < tol[j], "{}: {:.2} % off", p.name, rel * 100.0);
        let undone = (undo(j, p.value) - truth[j]).abs() / truth[j];
        assert!(
            undone < 0.02,
            "{}: {:.2} % off after undoing the force constant and cable spring",
            p.name,
            undone * 100.0
        );
        assert!(
            id.bounds.xi_min[j] <= truth[j] && truth[j] <= id.bounds.xi_max[j],
            "{}: {} not in the ARSCR bounds [{}, {}]",
            p.name,
            truth[j],
            id.bounds.xi_min[j],
            id.bounds.xi_max[j]
        );
    }
    // The cable carrier's 8 N pull on motor 1 is found as its offset; motor 2 has none.
    let [o1, o2] = id.force_offset_n;
    assert!(
        (6.0..10.0).contains(&o1) && o2.abs() < 1.0,
        "offsets {o1} / {o2} N"
    );
}

/// With the skew dither kr becomes identifiable on the realistic bench too (measured −4.5 %
/// ± 4 %; stated: within 10 %); mb stays unidentified there (±29 % measured, above the 20 %
/// limit: the beam's flexible modes and the cogging are model error of the size of mb's
/// signal), and is reported as such.
#[test]
fn the_skew_dither_identifies_kr_on_the_realistic_bench() {
    let (truth, id) = run(common::SKEW_DITHER_N);
    let kr = &id.params[8];
    assert!(kr.is_estimated(), "kr: {:?}", kr.status);
    let rel = (kr.value - truth[8]).abs() / truth[8];
    assert!(rel < 0.10, "kr {:.2} % off", rel * 100.0);
    assert!(!id.params[2].is_estimated(), "mb: {:?}", id.params[2]);
}
