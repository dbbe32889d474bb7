//! Identification from simulated logs of a plant with known parameters (the ideal bench:
//! the rigid model of gantry-core integrated by gantry-sim, 1 µm encoder quantization and
//! 0.2 µm Gaussian position noise on the measured positions the identification reads).
//!
//! The experiment is `scenarios/identification/closed-loop-sine.toml` written in code: PD on a
//! 1 Hz ±0.15 m sine, end-effector moving ±0.15 m at 0.7 Hz, 10 s, on the paper's true bench.

use gantry_ident::{identify, IdentOptions, Identification, Status};

mod common;

fn run(seed: u64, moving: bool) -> ([f64; 9], Identification) {
    let (truth, log) = common::experiment(seed, moving);
    let id = identify(&common::dataset(&log), &IdentOptions::default()).unwrap();
    (truth, id)
}

/// Stated tolerances (the issue's): masses within 2 %, viscous friction within 5 %, Coulomb
/// within 10 %, and kr within 5 %, for every parameter the identification reports as
/// estimated; mb must be reported as not identified (the loop holds the skew still, so the
/// skew acceleration that tells mb from m1 + m2 is missing) and kept at its prior.
#[test]
fn recovers_the_well_excited_parameters_and_flags_mb() {
    let (truth, id) = run(1, true);
    let tol = [0.02, 0.02, 0.02, 0.02, 0.05, 0.05, 0.10, 0.10, 0.05];
    for (j, p) in id.params.iter().enumerate() {
        if j == 2 {
            assert!(
                matches!(p.status, Status::FixedToPrior { .. }),
                "mb should not be identified: {p:?}"
            );
            assert_eq!(p.value, IdentOptions::default().prior.xi0[2]);
            continue;
        }
        assert!(p.is_estimated(), "{} not estimated: {:?}", p.name, p.status);
        let rel = (p.value - truth[j]).abs() / truth[j];
        assert!(
            rel < tol[j],
            "{}: {} vs true {} ({:.2} %)",
            p.name,
            p.value,
            truth[j],
            rel * 100.0
        );
    }
    assert!(id.r_squared > 0.999, "R² = {}", id.r_squared);
    assert!(id.condition_number_estimated < 100.0);
    // The ARSCR bounds contain the truth for every estimated parameter.
    for j in [0, 1, 3, 4, 5, 6, 7, 8] {
        assert!(
            id.bounds.xi_min[j] <= truth[j] && truth[j] <= id.bounds.xi_max[j],
            "{}: {} not in [{}, {}]",
            id.params[j].name,
            truth[j],
            id.bounds.xi_min[j],
            id.bounds.xi_max[j]
        );
    }
}

/// Coverage of the 95 % intervals over seeded repetitions (the noise seed changes): every
/// estimated parameter's interval contains the true value in at least 7 of 8 repetitions
/// (measured: 8 of 8 for all eight estimated parameters).
///
/// Regression test of the reported failure "m2 showed a +0.016 % bias that made coverage fail":
/// with standstill rows left out only 1/f_c around each stop, m2 came out +0.014…+0.017 % off
/// with a ±0.008…0.013 % interval, 0 of 8 covered. The cause was the friction step at each
/// reversal: it bends the velocity, the zero-phase filter moves the filtered velocity's zero
/// crossing, the sign feature steps there, and the filter spreads that misplaced step over
/// ~2/f_c; the guard is now 2/f_c (`IdentOptions::standstill_guard_periods`), and m2 is within
/// ±0.004 %, 8 of 8 covered.
#[test]
fn m2_bias_made_coverage_fail() {
    let reps = 8;
    let mut hits = [0usize; 9];
    let mut estimated = [0usize; 9];
    let mut worst_m2 = 0.0f64;
    for seed in 0..reps {
        let (truth, id) = run(100 + seed, true);
        for (j, p) in id.params.iter().enumerate() {
            if p.is_estimated() {
                estimated[j] += 1;
                if p.ci95[0] <= truth[j] && truth[j] <= p.ci95[1] {
                    hits[j] += 1;
                }
            }
        }
        worst_m2 = worst_m2.max((id.params[1].value - truth[1]).abs() / truth[1]);
    }
    eprintln!("coverage per parameter (hits / estimated of {reps}): {hits:?} / {estimated:?}");
    for j in [0, 1, 3, 4, 5, 6, 7, 8] {
        assert_eq!(
            estimated[j], reps as usize,
            "parameter {j} not always estimated"
        );
        assert!(
            hits[j] * 8 >= estimated[j] * 7,
            "parameter {j}: {} of {} intervals contain the truth",
            hits[j],
            estimated[j]
        );
    }
    assert!(worst_m2 < 1e-4, "m2 bias {:.4} %", worst_m2 * 100.0);
}

/// The old guard (one cut-off period) brings the m2 bias back: the test above can fail.
#[test]
fn a_one_period_standstill_guard_biases_m2() {
    let (truth, log) = common::experiment(100, true);
    let opt = IdentOptions {
        standstill_guard_periods: 1.0,
        ..IdentOptions::default()
    };
    let id = identify(&common::dataset(&log), &opt).unwrap();
    let p = &id.params[1];
    assert!(
        !(p.ci95[0] <= truth[1] && truth[1] <= p.ci95[1]),
        "m2 {} ± {} now covers {}",
        p.value,
        p.std_err,
        truth[1]
    );
}

/// With the end-effector held still the four masses give only three mass-matrix entries: one
/// of mb, mh must be reported as not identified (not estimated as noise).
#[test]
fn a_still_end_effector_leaves_a_mass_unidentified() {
    let (_, id) = run(3, false);
    let un = id.unidentified();
    assert!(
        un.contains(&"mb") || un.contains(&"mh"),
        "unidentified: {un:?}"
    );
    for p in id.params.iter().filter(|p| !p.is_estimated()) {
        let Status::FixedToPrior { hint, .. } = &p.status else {
            unreachable!()
        };
        assert!(!hint.is_empty());
    }
}

/// The optional nonlinear step, started from a wrong width (20 mm/s), moves below 4 mm/s (the
/// plant's is 1 mm/s) and the Coulomb estimates keep their 10 % tolerance. It cannot pin the
/// width closer: the standstill rule keeps only rows faster than 5 mm/s, where `tanh(v/w)` is
/// ≈ 1 for every `w` below ~1.5 mm/s, so those widths fit alike (measured: 0.25 mm/s with the
/// 2/f_c guard, 3.2 mm/s with the former 1/f_c one). Asserted: 0.1 mm/s < w < 4 mm/s.
#[test]
fn the_coulomb_width_step_moves_toward_the_plants_width() {
    let (truth, log) = common::experiment(5, true);
    let opt = IdentOptions {
        sign_width_mps: 2e-2,
        fit_sign_width: true,
        ..IdentOptions::default()
    };
    let id = identify(&common::dataset(&log), &opt).unwrap();
    let w = id.sign_width_mps;
    assert!((1e-4..4e-3).contains(&w), "fitted width {w} m/s");
    for j in [4, 5, 6, 7] {
        let rel = (id.params[j].value - truth[j]).abs() / truth[j];
        eprintln!("{} {:.3} %", id.params[j].name, rel * 100.0);
        assert!(rel < 0.10, "{}: {:.2} %", id.params[j].name, rel * 100.0);
    }
}
