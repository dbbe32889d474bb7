//! Truth-plant effects: each one is checked against the behaviour it must have, and switching
//! every effect off must give today's plant.

use gantry_core::control::{Pd, PdGains};
use gantry_core::trajectory::Trajectory;
use gantry_core::PlantParams;
use gantry_sim::truth::{DriveConfig, FrictionModel, Periodic, StictionParams, TruthConfig};
use gantry_sim::{
    run_closed_loop, run_open_loop, ForceProfile, OpenLoop, SensorConfig, SimConfig, SimLog,
};

fn max_motor_difference(a: &SimLog, b: &SimLog) -> f64 {
    assert_eq!(a.len(), b.len());
    a.samples()
        .iter()
        .zip(b.samples())
        .map(|(a, b)| (a.x1 - b.x1).abs().max((a.x2 - b.x2).abs()))
        .fold(0.0, f64::max)
}

fn stiction_only() -> TruthConfig {
    TruthConfig {
        friction: FrictionModel::Stiction(StictionParams::default()),
        ..TruthConfig::default()
    }
}

/// Open loop, constant forces `frac·F_s,i` on each motor, stiction only, for 0.3 s.
fn push(frac: f64) -> SimLog {
    let p = PlantParams::paper();
    let s = StictionParams::default();
    let f = [
        frac * s.breakaway_n(p.coulomb_n[0]),
        frac * s.breakaway_n(p.coulomb_n[1]),
    ];
    let cfg = SimConfig {
        duration_s: 0.3,
        truth: stiction_only(),
        ..SimConfig::default()
    };
    let ol = OpenLoop::Profiles([
        ForceProfile::Constant { force_n: f[0] },
        ForceProfile::Constant { force_n: f[1] },
    ]);
    run_open_loop(&cfg, &ol).unwrap()
}

/// Below breakaway (95 % of `F_s`, i.e. 1.24× the Coulomb level) the motors do not move at all;
/// at 105 % they break away. Fails if the discontinuity is smoothed (a `tanh` law creeps at
/// any force: measured 1.7 mm in 0.3 s at 95 % with the design law) or if release is missing.
#[test]
fn stiction_holds_below_breakaway_and_releases_above() {
    let held = push(0.95);
    let moved = held
        .samples()
        .iter()
        .map(|s| s.x1.abs().max(s.x2.abs()))
        .fold(0.0, f64::max);
    // Round-off of the constrained solve only (measured 1.3e-17 m).
    assert!(moved < 1e-12, "held motors moved by {moved:e} m");
    let released = push(1.05);
    let last = released.samples().last().unwrap();
    assert!(last.x1 > 1e-4 && last.x2 > 1e-4, "{} {}", last.x1, last.x2);

    // The design law at the same 95 % force creeps: the test above is not vacuous.
    let p = PlantParams::paper();
    let s = StictionParams::default();
    let cfg = SimConfig {
        duration_s: 0.3,
        ..SimConfig::default()
    };
    let ol = OpenLoop::Profiles([
        ForceProfile::Constant {
            force_n: 0.95 * s.breakaway_n(p.coulomb_n[0]),
        },
        ForceProfile::Constant {
            force_n: 0.95 * s.breakaway_n(p.coulomb_n[1]),
        },
    ]);
    let smooth = run_open_loop(&cfg, &ol).unwrap();
    assert!(smooth.samples().last().unwrap().x1 > 1e-4);
}

/// A motor driven by a slow 90 N sine force (above the 65 N breakaway) stops at each velocity
/// reversal and stays stuck until the force exceeds breakaway the other way (stick–slip).
#[test]
fn stick_slip_under_a_reversing_force() {
    let cfg = SimConfig {
        duration_s: 2.0,
        truth: stiction_only(),
        ..SimConfig::default()
    };
    let ol = OpenLoop::Profiles([
        ForceProfile::Sine {
            amplitude_n: 90.0,
            frequency_hz: 1.0,
            phase_rad: 0.0,
            offset_n: 0.0,
        },
        ForceProfile::Sine {
            amplitude_n: 90.0,
            frequency_hz: 1.0,
            phase_rad: 0.0,
            offset_n: 0.0,
        },
    ]);
    let log = run_open_loop(&cfg, &ol).unwrap();
    let rest: Vec<bool> = log.samples().iter().map(|s| s.v1.abs() < 1e-12).collect();
    let at_rest = rest.iter().filter(|&&r| r).count();
    let stops = rest.windows(2).filter(|w| !w[0] && w[1]).count();
    let fwd = log.samples().iter().filter(|s| s.v1 > 1e-3).count();
    let back = log.samples().iter().filter(|s| s.v1 < -1e-3).count();
    // Measured: 966 samples at rest in 3 stops (plus the start), 1473 forward, 1465 backward.
    // With a design-law plant no sample is exactly at rest after the start.
    println!("{at_rest} samples at rest, {stops} stops, {fwd} forward, {back} backward");
    assert!(
        at_rest > 20 && stops >= 3,
        "{at_rest} samples at rest, {stops} stops"
    );
    assert!(fwd > 200 && back > 200);
}

/// The Stribeck curve: `F_s` at rest, `A + (F_s − A)/e` at `v_s`, decreasing to `A`; the slip
/// law is odd in the direction and adds `B·v`.
#[test]
fn stribeck_curve_has_the_documented_shape() {
    let s = StictionParams::default();
    let a = 50.0;
    let fs = s.breakaway_n(a);
    assert_eq!(fs, 1.3 * a);
    assert!((s.stribeck_n(a, 0.0) - fs).abs() < 1e-12);
    let at_vs = s.stribeck_n(a, s.stribeck_velocity_mps);
    assert!((at_vs - (a + (fs - a) / std::f64::consts::E)).abs() < 1e-9);
    let mut prev = fs;
    for k in 1..100 {
        let v = k as f64 * 1e-4;
        let f = s.stribeck_n(a, v);
        assert!(f < prev && f > a, "not decreasing to A at {v}");
        prev = f;
    }
    assert!((s.stribeck_n(a, 0.1) - a).abs() < 1e-9);
    let b = 70.0;
    assert!((s.slip_n(a, b, 1.0, 0.01) + s.slip_n(a, b, -1.0, -0.01)).abs() < 1e-12);
    assert!((s.slip_n(a, b, 1.0, 0.1) - (a + b * 0.1)).abs() < 1e-9);
}

/// Ripple and cogging repeat with their documented periods and not at half of them.
#[test]
fn ripple_and_cogging_have_the_documented_period() {
    let d = DriveConfig::realistic();
    let pr = d.ripple.unwrap().period_m;
    let pc = d.cogging.unwrap().period_m;
    assert!((pr - 0.016).abs() < 1e-15 && (pc - 0.032 / 6.0).abs() < 1e-15);
    let ripple_only = DriveConfig { cogging: None, ..d };
    let cog_only = DriveConfig {
        ripple: None,
        force_constant_tolerance: 0.0,
        ..d
    };
    for k in 0..100 {
        let x = -0.2 + 0.004 * k as f64;
        for i in 0..2 {
            let f = ripple_only.force_n(i, 1000.0, x);
            assert!((f - ripple_only.force_n(i, 1000.0, x + pr)).abs() < 1e-9);
            let c = cog_only.force_n(i, 0.0, x);
            assert!((c - cog_only.force_n(i, 0.0, x + pc)).abs() < 1e-9);
        }
    }
    // Amplitudes: 1.5 % of 1000 N (times the ±3 % force constant) and 12 N.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut clo, mut chi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..1000 {
        let x = pr * k as f64 / 1000.0;
        let f = ripple_only.force_n(0, 1000.0, x);
        lo = lo.min(f);
        hi = hi.max(f);
        let c = cog_only.force_n(1, 0.0, x);
        clo = clo.min(c);
        chi = chi.max(c);
    }
    assert!((0.5 * (hi - lo) - 15.0 * 1.03).abs() < 0.01, "{lo} {hi}");
    assert!((0.5 * (hi + lo) - 1030.0).abs() < 0.01);
    assert!((chi - 12.0).abs() < 0.01 && (clo + 12.0).abs() < 0.01);
    // Not periodic at half the period (the check above is not vacuous).
    let f0 = ripple_only.force_n(0, 1000.0, 0.001);
    assert!((f0 - ripple_only.force_n(0, 1000.0, 0.001 + 0.5 * pr)).abs() > 1.0);
}

/// A truth configuration whose effects are present but neutral (zero ripple and cogging
/// amplitude): the simulator takes the truth plant's code path (8×8 coupled solve, its own
/// loop) with today's equations. Its logs must match today's plant within the 10 nm accuracy
/// bound on S1 and S2. Fails if the truth path changes the equations (e.g. a sign in the
/// constraint rows, a dropped bias term, a different command timing).
#[test]
fn every_effect_off_gives_todays_plant() {
    let neutral = TruthConfig {
        drive: DriveConfig {
            ripple: Some(Periodic {
                amplitude: 0.0,
                period_m: 0.016,
                phase_rad: [0.0; 2],
            }),
            ..DriveConfig::default()
        },
        ..TruthConfig::default()
    };
    assert!(!neutral.is_off() && TruthConfig::default().is_off());
    for (name, tr, delay) in [("S1", Trajectory::S1, false), ("S2", Trajectory::S2, true)] {
        let base = SimConfig {
            reference: tr,
            duration_s: 3.0,
            computation_delay: delay,
            sensors: SensorConfig::ideal(),
            ..SimConfig::default()
        };
        let mut pd = Pd::new(PdGains::paper(), base.limits).unwrap();
        let today = run_closed_loop(&base, &mut pd).unwrap();
        let truth = run_closed_loop(
            &SimConfig {
                truth: neutral,
                ..base
            },
            &mut pd,
        )
        .unwrap();
        let d = max_motor_difference(&today, &truth);
        println!("{name}: max |Δx_i| = {d:.3e} m");
        assert!(d < 10e-9, "{name}: {d:e} m");
        let e = today
            .samples()
            .iter()
            .zip(truth.samples())
            .map(|(a, b)| (a.u1 - b.u1).abs())
            .fold(0.0, f64::max);
        assert!(e < 1e-2, "{name}: forces differ by {e} N");
    }
}
