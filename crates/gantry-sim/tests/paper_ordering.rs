//! The paper's comparison (Section 4.2) on the simulated bench: S1 and S2 for 20 s with PD,
//! CCC, RSCR and ARSCR, and the orderings the paper reports, asserted on metrics of the last
//! 5 s (after ARSCR's adaptation; the paper: steady after ~10 s on S1, ~6 s on S2).
//!
//! Fairness: every controller runs on the same `SimConfig` — the "true bench" plant
//! ([`PlantParams::paper_true_bench`]: friction and stiffness differ from Table 2, which is
//! ARSCR's `ξ0`), the default sensors (1 µm encoders, backward difference + 500 Hz low-pass),
//! 0.5 ms sampling, ±4000 N — only the controller differs. Gains: the paper's, with the
//! documented interpretation (`docs/CONTROLLERS.md`).
//!
//! Print the metrics table with
//! `cargo test -p gantry-sim --test paper_ordering -- --nocapture`.

use gantry_core::control::{Arscr, ArscrParams, Ccc, CccGains, Controller, Pd, PdGains};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::Trajectory;
use gantry_core::ForceLimits;
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

const NAMES: [&str; 4] = ["PD", "CCC", "RSCR", "ARSCR"];
/// Steady-state window, s.
const STEADY: (f64, f64) = (15.0, 20.0);

fn controller(i: usize, lim: ForceLimits) -> Box<dyn Controller + Send> {
    match i {
        0 => Box::new(Pd::new(PdGains::paper(), lim).unwrap()),
        1 => Box::new(Ccc::new(CccGains::paper(), lim).unwrap()),
        2 => Box::new(Arscr::rscr(ArscrParams::bench(), lim).unwrap()),
        _ => Box::new(Arscr::new(ArscrParams::bench(), lim).unwrap()),
    }
}

/// `(whole run, steady window)` metrics of the four controllers on one reference.
fn run_all(reference: Trajectory) -> Vec<(Metrics, Metrics)> {
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        reference,
        duration_s: 20.0,
        ..SimConfig::default()
    };
    std::thread::scope(|s| {
        let hs: Vec<_> = (0..4)
            .map(|i| {
                s.spawn(move || {
                    let mut c = controller(i, cfg.limits);
                    let log = run_closed_loop(&cfg, c.as_mut())
                        .unwrap_or_else(|e| panic!("{}: {e}", NAMES[i]));
                    (
                        Metrics::whole_run(&log).unwrap(),
                        Metrics::compute(&log, STEADY.0, STEADY.1).unwrap(),
                    )
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn print_table(name: &str, m: &[(Metrics, Metrics)]) {
    println!(
        "\n{name}: errors in µm — whole run 0–20 s | steady state {}–{} s",
        STEADY.0, STEADY.1
    );
    println!(
        "{:<6} | {:>9} {:>9} {:>9} {:>9} | {:>9} {:>9} {:>9} {:>9}",
        "", "e_s max", "e_s rms", "e_x max", "e_x rms", "e_s max", "e_s rms", "e_x max", "e_x rms"
    );
    for (i, (w, s)) in m.iter().enumerate() {
        println!(
            "{:<6} | {:>9.2} {:>9.2} {:>9.2} {:>9.2} | {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
            NAMES[i],
            w.e_s.max_abs * 1e6,
            w.e_s.rms * 1e6,
            w.e_x.max_abs * 1e6,
            w.e_x.rms * 1e6,
            s.e_s.max_abs * 1e6,
            s.e_s.rms * 1e6,
            s.e_x.max_abs * 1e6,
            s.e_x.rms * 1e6,
        );
    }
}

fn check_ordering(name: &str, m: &[(Metrics, Metrics)]) {
    let ss: Vec<&Metrics> = m.iter().map(|(_, s)| s).collect();
    let (pd, ccc, rscr, arscr) = (ss[0], ss[1], ss[2], ss[3]);
    // CCC: clearly smaller synchronous error than PD, tracking error about the same (±10 %).
    assert!(
        ccc.e_s.rms < 0.6 * pd.e_s.rms && ccc.e_s.max_abs < 0.6 * pd.e_s.max_abs,
        "{name}: CCC e_s {:e} vs PD {:e}",
        ccc.e_s.rms,
        pd.e_s.rms
    );
    let ratio = ccc.e_x.rms / pd.e_x.rms;
    assert!(
        (0.9..=1.1).contains(&ratio),
        "{name}: CCC changed e_x by {ratio}"
    );
    // RSCR: reduces both, clearly (at least 2×).
    for (what, r, p) in [
        ("e_s rms", rscr.e_s.rms, pd.e_s.rms),
        ("e_s max", rscr.e_s.max_abs, pd.e_s.max_abs),
        ("e_x rms", rscr.e_x.rms, pd.e_x.rms),
        ("e_x max", rscr.e_x.max_abs, pd.e_x.max_abs),
    ] {
        assert!(r < 0.5 * p, "{name}: RSCR {what} {r:e} vs PD {p:e}");
    }
    // ARSCR: best of all after its adaptation, in both errors, max and RMS.
    for (i, other) in ss.iter().enumerate().take(3) {
        for (what, a, o) in [
            ("e_s rms", arscr.e_s.rms, other.e_s.rms),
            ("e_s max", arscr.e_s.max_abs, other.e_s.max_abs),
            ("e_x rms", arscr.e_x.rms, other.e_x.rms),
            ("e_x max", arscr.e_x.max_abs, other.e_x.max_abs),
        ] {
            assert!(
                a < 0.8 * o,
                "{name}: ARSCR {what} {a:e} not below 0.8 × {} {o:e}",
                NAMES[i]
            );
        }
    }
    // Nothing saturates in steady state: the comparison is not decided by the force limit.
    for (i, s) in ss.iter().enumerate() {
        for u in s.u {
            assert!(u.peak_abs < 4000.0, "{name}: {} saturates", NAMES[i]);
        }
    }
}

#[test]
fn paper_orderings_hold_on_s1_and_s2() {
    let (s1, s2) = std::thread::scope(|s| {
        let a = s.spawn(|| run_all(Trajectory::S1));
        let b = s.spawn(|| run_all(Trajectory::S2));
        (a.join().unwrap(), b.join().unwrap())
    });
    print_table("S1 = 0.2·sin(πt)(1 − e^(−t²/2)) m", &s1);
    print_table("S2 = 0.04·sin(4πt)(1 − e^(−t²/2)) m", &s2);
    check_ordering("S1", &s1);
    check_ordering("S2", &s2);
}
