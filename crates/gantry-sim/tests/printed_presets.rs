//! The reasons given for reading the paper's printed numbers the way `gantry` does, checked on
//! the simulated bench: taken literally in SI, the PD gains give errors of (tens of) centimetres, and the
//! printed adaptation rates leave ARSCR's estimate practically where it started.

use gantry_core::control::{Arscr, ArscrParams, Pd, PdGains};
use gantry_core::params::PlantParams;
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

fn bench() -> SimConfig {
    SimConfig {
        plant: PlantParams::paper_true_bench(),
        ..SimConfig::default() // S1, 20 s, 1 µm, 0.5 ms, ±4000 N
    }
}

#[test]
fn pd_gains_taken_as_n_per_m_give_centimetre_errors() {
    let cfg = bench();
    let mut literal = Pd::new(PdGains::paper_as_printed_si(), cfg.limits).unwrap();
    let lit = Metrics::compute(&run_closed_loop(&cfg, &mut literal).unwrap(), 10.0, 20.0).unwrap();
    let mut per_mm = Pd::new(PdGains::paper(), cfg.limits).unwrap();
    let mm = Metrics::compute(&run_closed_loop(&cfg, &mut per_mm).unwrap(), 10.0, 20.0).unwrap();
    println!(
        "S1 steady e_x max: printed-in-N/m {:.1} mm, N/mm reading {:.3} mm",
        lit.e_x.max_abs * 1e3,
        mm.e_x.max_abs * 1e3
    );
    assert!(
        lit.e_x.max_abs > 0.01,
        "literal gains: e_x max {} m",
        lit.e_x.max_abs
    );
    assert!(
        mm.e_x.max_abs < 1e-3,
        "N/mm reading: e_x max {} m",
        mm.e_x.max_abs
    );
}

#[test]
fn printed_adaptation_rates_barely_move_the_estimate() {
    let cfg = bench();
    let relative_moves = |p: ArscrParams| {
        let mut c = Arscr::new(p, cfg.limits).unwrap();
        run_closed_loop(&cfg, &mut c).unwrap();
        let (start, end) = (p.xi0, c.xi_hat());
        // The friction entries are where the true bench differs most from ξ0.
        [4, 5, 6, 7].map(|j| ((end[j] - start[j]) / start[j]).abs())
    };
    let printed = relative_moves(ArscrParams::paper_as_printed());
    let bench_rates = relative_moves(ArscrParams::bench());
    println!("relative change of B1 B2 A1 A2 over 20 s: printed Γ {printed:?}, bench Γ {bench_rates:.2?}");
    assert!(
        printed.iter().all(|&m| m < 0.01),
        "printed Γ moved {printed:?}"
    );
    // With the bench rates the Coulomb estimates travel most of the way to the true bench.
    assert!(
        bench_rates[2] > 0.5 && bench_rates[3] > 0.3,
        "bench Γ moved {bench_rates:?}"
    );
}
