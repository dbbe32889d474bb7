//! The honest-table metrics: measured vs true errors, tool-point error, force statistics, an
//! absolute settle time that can be "never", and the status classification.

use gantry_core::ForceLimits;
use gantry_sim::{Metrics, MetricsOptions, RunStatus, Sample, SimLog};

fn log_with(n: usize, f: impl Fn(usize, f64) -> Sample) -> SimLog {
    let mut log = SimLog::with_capacity(1e-3, "test", n);
    for k in 0..n {
        let t = k as f64 * 1e-3;
        log.samples.push(Sample { t, ..f(k, t) });
    }
    log
}

fn status(log: &SimLog) -> RunStatus {
    Metrics::whole_run(log)
        .unwrap()
        .status(false, &ForceLimits::default())
}

#[test]
fn status_classifies_each_case() {
    let lim = ForceLimits::default();
    // Small smooth forces: ok.
    let ok = log_with(1000, |k, _| Sample {
        u1: 100.0 + k as f64 * 0.01,
        u2: -50.0,
        ..Sample::default()
    });
    assert_eq!(status(&ok), RunStatus::Ok);
    let m = Metrics::whole_run(&ok).unwrap();
    assert!((m.u[0].chatter_rms - 0.01).abs() < 1e-9);
    assert_eq!(m.status(true, &lim), RunStatus::Diverged);
    // 1 % of the samples at +4000 N, the rest small: saturating.
    let sat = log_with(1000, |k, _| Sample {
        u1: if k % 100 == 0 { 4000.0 } else { 0.0 },
        ..Sample::default()
    });
    let ms = Metrics::whole_run(&sat).unwrap();
    assert!((ms.u[0].at_limit_fraction - 0.01).abs() < 1e-12);
    // 10 pulses of 4000 N: chatter √(20·4000²/999) ≈ 566 N > 400 N: a limit cycle already.
    assert_eq!(status(&sat), RunStatus::LimitCycle);
    let sat_smooth = log_with(1000, |k, _| Sample {
        u1: if k >= 990 { 4000.0 } else { 1000.0 },
        ..Sample::default()
    });
    assert_eq!(status(&sat_smooth), RunStatus::Saturating);
    // A steady 2000 N (above the 1732 N rating), no chatter: over continuous rating.
    let hot = log_with(1000, |_, _| Sample {
        u2: 2000.0,
        ..Sample::default()
    });
    let mh = Metrics::whole_run(&hot).unwrap();
    assert!((mh.u[1].rms_over_continuous - 2000.0 / 1732.0).abs() < 1e-12);
    assert_eq!(status(&hot), RunStatus::OverContinuousRating);
    // ±4000 N every other sample: limit cycle.
    let lc = log_with(1000, |k, _| Sample {
        u1: if k % 2 == 0 { 4000.0 } else { -4000.0 },
        ..Sample::default()
    });
    assert_eq!(status(&lc), RunStatus::LimitCycle);
    assert_eq!(RunStatus::LimitCycle.label(), "limit cycle");
}

#[test]
fn settle_is_absolute_and_can_be_never() {
    // e_x decays from 50 µm to 0 by t = 0.5 s, then stays: settles when it enters ±10 µm.
    let decays = log_with(1001, |_, t| Sample {
        e_x: 50e-6 * (1.0 - 2.0 * t).max(0.0),
        ..Sample::default()
    });
    let m = Metrics::whole_run(&decays).unwrap();
    let s = m.e_x.settle_s.unwrap();
    assert!((s - 0.401).abs() < 1.5e-3, "{s}");
    // An error that leaves the band at the very end never settles.
    let late = log_with(1001, |k, _| Sample {
        e_s: if k == 1000 { 11e-6 } else { 0.0 },
        ..Sample::default()
    });
    assert_eq!(Metrics::whole_run(&late).unwrap().e_s.settle_s, None);
    // The old, relative settling time always settles by construction.
    assert!(Metrics::whole_run(&late)
        .unwrap()
        .e_s
        .settling_time_s
        .is_finite());
    // A custom band.
    let opt = MetricsOptions {
        settle_band_m: 20e-6,
        ..MetricsOptions::default()
    };
    let m2 = Metrics::compute_with(&decays, 0.0, 1.0, &opt).unwrap();
    assert!((m2.e_x.settle_s.unwrap() - 0.301).abs() < 1.5e-3);
}

#[test]
fn measured_and_tool_errors_come_from_their_own_signals() {
    let log = log_with(100, |_, _| Sample {
        x1: 1e-6,
        x2: -1e-6,
        e_s: 2e-6,
        x1_meas: 3e-6,
        x2_meas: 0.0,
        x: 0.0,
        theta: 1e-5,
        h: 0.1,
        tool_defl: 0.5e-6,
        ..Sample::default()
    });
    let m = Metrics::whole_run(&log).unwrap();
    assert!((m.e_s.rms - 2e-6).abs() < 1e-18);
    assert!((m.e_s_meas.rms - 3e-6).abs() < 1e-18);
    assert!((m.e_x_meas.rms - 1.5e-6).abs() < 1e-18);
    // x + h·sinθ + deflection − x_d = 1e-6 + 0.5e-6.
    assert!((m.e_tool.rms - 1.5e-6).abs() < 1e-12, "{}", m.e_tool.rms);
}
