//! The identification experiment and the ARSCR run shared by the tests and the example.
#![allow(dead_code)]

use gantry_core::control::{Arscr, ArscrParams, Pd, PdGains};
use gantry_core::params::PlantParams;
use gantry_core::trajectory::{RampedSine, Trajectory};
use gantry_ident::{Chirp, ColumnMap, Dataset, SkewDither};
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

/// The identification experiment's knobs.
#[derive(Clone, Copy, Debug)]
pub struct Experiment {
    /// Noise seed of the encoders.
    pub seed: u64,
    /// End-effector moving ±0.15 m at 0.7 Hz (else held at 0.1 m).
    pub moving_end_effector: bool,
    /// The realistic bench (`SimConfig::realistic()`: stiction/Stribeck, beam modes, ripple,
    /// cogging, ±3 % force constants, current loop, cable drag, base vibration, interpolation
    /// error, computation delay, 0.1 µm noise) instead of the ideal one.
    pub realistic: bool,
    /// A differential chirp added to the PD's forces (`SkewDither`), N of amplitude (0: none).
    pub skew_dither_n: f64,
}

impl Experiment {
    /// `scenarios/identification/closed-loop-sine.toml` on the ideal bench, seed `seed`.
    pub fn ideal(seed: u64) -> Self {
        Self {
            seed,
            moving_end_effector: true,
            realistic: false,
            skew_dither_n: 0.0,
        }
    }
}

/// Amplitude of the skew dither of the tests and `closed-loop-skew`, N per motor.
pub const SKEW_DITHER_N: f64 = 80.0;

/// The skew chirp of `scenarios/identification/closed-loop-skew.toml` (and of the tests): 3 to
/// 20 Hz over the record, 0.5 s fades.
pub fn skew_chirp(amplitude_n: f64, duration_s: f64) -> Chirp {
    Chirp {
        amplitude_n,
        f0_hz: 3.0,
        f1_hz: 20.0,
        start_s: 0.5,
        duration_s: duration_s - 1.0,
        fade_s: 0.5,
    }
}

/// `scenarios/identification/closed-loop-sine.toml` in code: PD on a 1 Hz ±0.15 m sine, the
/// end-effector moving ±0.15 m at 0.7 Hz (or held at 0.1 m), 10 s, the paper's true bench,
/// 1 µm quantization and 0.2 µm noise (seeded). Returns the true ξ and the log.
pub fn experiment(seed: u64, moving_end_effector: bool) -> ([f64; 9], SimLog) {
    run(&Experiment {
        moving_end_effector,
        ..Experiment::ideal(seed)
    })
}

/// Runs an experiment; returns the true ξ and the log.
pub fn run(e: &Experiment) -> ([f64; 9], SimLog) {
    let base = if e.realistic {
        SimConfig::realistic()
    } else {
        let mut c = SimConfig::default();
        c.sensors.noise_std_m = 2e-7;
        c
    };
    let mut cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        duration_s: 10.0,
        reference: sine(0.15, 1.0, 0.5),
        ..base
    };
    if e.moving_end_effector {
        cfg.end_effector = EndEffectorMotion::Prescribed(sine(0.15, 0.7, 0.0));
    }
    cfg.sensors.noise_seed = e.seed;
    let pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
    let log = if e.skew_dither_n > 0.0 {
        let mut c = SkewDither {
            inner: pd,
            chirp: skew_chirp(e.skew_dither_n, cfg.duration_s),
            max_force_n: cfg.limits.peak_n[0].min(cfg.limits.peak_n[1]),
        };
        run_closed_loop(&cfg, &mut c).unwrap()
    } else {
        let mut c = pd;
        run_closed_loop(&cfg, &mut c).unwrap()
    };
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
