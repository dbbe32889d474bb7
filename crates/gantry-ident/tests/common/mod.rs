//! The identification experiment and the ARSCR run shared by the tests and the example.
#![allow(dead_code)]

use gantry_core::control::{Arscr, ArscrParams, Pd, PdGains};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::{RampedSine, Trajectory};
use gantry_ident::{ColumnMap, Dataset};
use gantry_sim::{run_closed_loop, EndEffectorMotion, SimConfig, SimLog};

/// A ramped sine trajectory.
pub fn sine(amplitude_m: f64, frequency_hz: f64, ramp_s: f64) -> Trajectory {
    Trajectory::Sine(RampedSine {
        amplitude_m,
        frequency_hz,
        phase_rad: 0.0,
        ramp_s,
        offset_m: 0.0,
    })
}

/// `scenarios/identification/closed-loop-sine.toml` in code: PD on a 1 Hz ±0.15 m sine, the
/// end-effector moving ±0.15 m at 0.7 Hz (or held at 0.1 m), 10 s, the paper's true bench,
/// 1 µm quantization and 0.2 µm noise (seeded). Returns the true ξ and the log.
pub fn experiment(seed: u64, moving_end_effector: bool) -> ([f64; 9], SimLog) {
    let mut cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        duration_s: 10.0,
        reference: sine(0.15, 1.0, 0.5),
        ..SimConfig::default()
    };
    if moving_end_effector {
        cfg.end_effector = EndEffectorMotion::Prescribed(sine(0.15, 0.7, 0.0));
    }
    cfg.sensors.noise_std_m = 2e-7;
    cfg.sensors.noise_seed = seed;
    let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
    let log = run_closed_loop(&cfg, &mut pd).unwrap();
    (cfg.plant.xi(), log)
}

/// The data set the identification reads from a simulated log (measured positions, applied
/// forces, end-effector offset).
pub fn dataset(log: &SimLog) -> Dataset {
    let s = log.samples();
    let col = |f: fn(&gantry_sim::Sample) -> f64| s.iter().map(f).collect::<Vec<_>>();
    Dataset::from_columns(
        "sim",
        ColumnMap::default(),
        col(|s| s.t),
        col(|s| s.x1_meas),
        col(|s| s.x2_meas),
        col(|s| s.u1),
        col(|s| s.u2),
        Some(col(|s| s.h)),
        None,
    )
    .unwrap()
}

/// ARSCR with `p` on the paper's experiment (true bench, S1, 20 s, default sensors).
pub fn arscr_s1(p: ArscrParams) -> SimLog {
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        ..SimConfig::default()
    };
    let mut c = Arscr::new(p, cfg.limits).unwrap();
    run_closed_loop(&cfg, &mut c).unwrap()
}
