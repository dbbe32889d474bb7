//! Integrator convergence: the default sub-steps stay within 10 nm of a 10× finer run.
//!
//! Ideal sensors on purpose. With the 1 µm encoders a difference of 1e-12 m between two runs
//! can flip one count, the PD reacts with a 2 mm/s velocity-estimate step, and from then on the
//! two runs differ by ~0.7 µm whatever the step size (measured: 7.0e-7 m for 1, 2 and 4
//! sub-steps against 200 on S1, 7.9e-7 m on S2): the comparison then measures the quantizer's
//! chaos, not the integrator. The ideal sensors keep the closed loop smooth, so the difference
//! is the integration error alone.

use gantry_core::control::{Pd, PdGains};
use gantry_core::trajectory::Trajectory;
use gantry_sim::{run_closed_loop, SensorConfig, SimConfig, SimLog, DEFAULT_SUBSTEPS};

fn run(reference: Trajectory, substeps: u32) -> SimLog {
    let cfg = SimConfig {
        reference,
        substeps,
        sensors: SensorConfig::ideal(),
        ..SimConfig::default()
    };
    let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
    run_closed_loop(&cfg, &mut pd).unwrap()
}

fn max_motor_difference(a: &SimLog, b: &SimLog) -> f64 {
    assert_eq!(a.len(), b.len());
    a.samples()
        .iter()
        .zip(b.samples())
        .map(|(a, b)| (a.x1 - b.x1).abs().max((a.x2 - b.x2).abs()))
        .fold(0.0, f64::max)
}

/// Measured (20 s, paper bench, PD, h = 0.1 m, 2 vs 20 sub-steps): S1 1.2e-10 m, S2 6.1e-10 m.
/// One sub-step would give 2.8e-9 m (S1) and 2.2e-8 m (S2): S2 fails, hence the default of 2.
#[test]
fn default_substeps_within_10_nm_of_a_10x_finer_run() {
    for (name, tr) in [("S1", Trajectory::S1), ("S2", Trajectory::S2)] {
        let coarse = run(tr, DEFAULT_SUBSTEPS);
        let fine = run(tr, 10 * DEFAULT_SUBSTEPS);
        let d = max_motor_difference(&coarse, &fine);
        println!(
            "{name}: substeps {DEFAULT_SUBSTEPS} vs {}: max |Δx_i| = {d:.3e} m",
            10 * DEFAULT_SUBSTEPS
        );
        assert!(d < 10e-9, "{name}: {d:e} m");
        // Not vacuous: the runs move and the error is above round-off.
        assert!(coarse.samples().iter().any(|s| s.x1.abs() > 0.03));
    }
}
