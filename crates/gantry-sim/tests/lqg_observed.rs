//! The LQG and an observed ARSCR on the nonlinear simulated bench (true-bench plant, 1 µm
//! encoders, one-sample delay): stable, and within stated steady-state bounds on S1.

use gantry_core::control::{Arscr, ArscrParams, Lqg, LqgParams, Observed, ObservedParams};
use gantry_core::estimator::{Estimator, EstimatorKind, EstimatorParams};
use gantry_core::PlantParams;
use gantry_sim::{run_closed_loop, Metrics, SimConfig};

fn bench(duration_s: f64) -> SimConfig {
    SimConfig {
        plant: PlantParams::paper_true_bench(),
        computation_delay: true,
        duration_s,
        ..SimConfig::default()
    }
}

/// Measured over 10–20 s (docs/ESTIMATORS.md): e_s RMS 3.3 µm, e_x RMS 0.77 µm. Over 4–6 s
/// the bounds below leave about a factor of two.
#[test]
fn lqg_tracks_s1_on_the_true_bench_with_the_delay() {
    let cfg = bench(6.0);
    let mut c = Lqg::new(LqgParams::bench(), cfg.limits).unwrap();
    let log = run_closed_loop(&cfg, &mut c).unwrap();
    let m = Metrics::compute(&log, 4.0, 6.0).unwrap();
    assert!(m.e_s.rms < 8e-6, "e_s RMS {:e} m", m.e_s.rms);
    assert!(m.e_x.rms < 3e-6, "e_x RMS {:e} m", m.e_x.rms);
}

/// The same law without the delay in its model, on the delayed bench: the model is then one
/// sample out of step, and the errors grow (shows the delay option matters).
#[test]
fn lqg_without_the_delay_in_its_model_is_worse() {
    let cfg = bench(6.0);
    let run = |delay: bool| {
        let p = LqgParams {
            delay,
            ..LqgParams::bench()
        };
        let mut c = Lqg::new(p, cfg.limits).unwrap();
        match run_closed_loop(&cfg, &mut c) {
            Ok(log) => Metrics::compute(&log, 4.0, 6.0).unwrap().e_s.rms,
            Err(_) => f64::INFINITY,
        }
    };
    let (with, without) = (run(true), run(false));
    eprintln!("e_s RMS with the delay modelled {with:e} m, without {without:e} m");
    assert!(with < without, "with {with:e} vs without {without:e}");
}

#[test]
fn observed_arscr_with_a_150_hz_dob_is_stable_and_tracks() {
    let cfg = bench(6.0);
    let est = Estimator::new(
        &PlantParams::paper(),
        EstimatorParams {
            kind: EstimatorKind::Disturbance {
                bandwidth_hz: 150.0,
            },
            ..EstimatorParams::default()
        },
    )
    .unwrap();
    let mut c = Observed::new(
        Arscr::new(ArscrParams::bench(), cfg.limits).unwrap(),
        est,
        cfg.limits,
        ObservedParams {
            delay: true,
            compensate: true,
        },
    )
    .unwrap();
    let log = run_closed_loop(&cfg, &mut c).unwrap();
    let m = Metrics::compute(&log, 4.0, 6.0).unwrap();
    eprintln!(
        "observed ARSCR: e_s RMS {:e} m, e_x RMS {:e} m",
        m.e_s.rms, m.e_x.rms
    );
    // Measured over 10–20 s: e_s RMS 1.9 µm, e_x RMS 1.7 µm.
    assert!(
        m.e_s.rms < 6e-6 && m.e_x.rms < 5e-6,
        "{:e} {:e}",
        m.e_s.rms,
        m.e_x.rms
    );
}
