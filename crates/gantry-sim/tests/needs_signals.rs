//! A run whose sinks read no controller signals does not ask the controller for them
//! (`Sink::needs_signals`, issue 10): every other field of every sample is the same bits as in
//! a run that reads them, the signal fields are NaN, and the metrics are the same bits.

use gantry_core::control::{Arscr, ArscrParams};
use gantry_core::PlantParams;
use gantry_sim::{
    simulate_into, Drive, Every, MetricsAccumulator, MetricsOptions, Sample, SimConfig, SimLog,
    Sink, Window,
};

/// Keeps every sample but says it reads no signals.
struct NoSignals(SimLog);

impl Sink for NoSignals {
    fn start(&mut self, info: &gantry_sim::RunInfo) {
        self.0.start(info);
    }
    fn push(&mut self, s: &Sample) {
        self.0.push(s);
    }
    fn needs_signals(&self) -> bool {
        false
    }
}

fn cfg() -> SimConfig {
    SimConfig {
        plant: PlantParams::paper_true_bench(),
        duration_s: 1.0,
        ..SimConfig::default()
    }
}

fn run(sink: &mut dyn Sink) {
    run_on(&cfg(), sink);
}

fn run_on(cfg: &SimConfig, sink: &mut dyn Sink) {
    let mut c = Arscr::new(ArscrParams::bench(), cfg.limits).unwrap();
    simulate_into(cfg, Drive::Closed(&mut c), sink).unwrap();
}

/// The sample with the signal fields set to NaN.
fn without_signals(s: &Sample) -> Sample {
    Sample {
        u1_unsat: f64::NAN,
        u2_unsat: f64::NAN,
        lyapunov: f64::NAN,
        lambda: f64::NAN,
        epsilon_eff: f64::NAN,
        xi_hat: [f64::NAN; 9],
        ..*s
    }
}

fn bits(s: &Sample) -> Vec<u64> {
    s.values().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn a_run_without_signal_readers_logs_the_same_bits_and_nan_signals() {
    let mut full = SimLog::default();
    run(&mut full);
    let mut lean = NoSignals(SimLog::default());
    run(&mut lean);
    let lean = lean.0;
    assert_eq!(full.len(), 2001);
    assert_eq!(full.len(), lean.len());
    // The full run has the signals (so the comparison below is not NaN against NaN).
    assert!(full.samples()[100].lambda > 0.0);
    assert!(full.samples()[100].xi_hat[0].is_finite());
    for (k, (a, b)) in full.samples().iter().zip(lean.samples()).enumerate() {
        assert_eq!(bits(&without_signals(a)), bits(b), "sample {k}");
    }
}

#[test]
fn the_realistic_bench_without_signal_readers_logs_the_same_bits_and_nan_signals() {
    let cfg = SimConfig {
        duration_s: 0.5,
        ..SimConfig::realistic()
    };
    let mut full = SimLog::default();
    run_on(&cfg, &mut full);
    let mut lean = NoSignals(SimLog::default());
    run_on(&cfg, &mut lean);
    let lean = lean.0;
    assert_eq!(full.len(), 1001);
    assert_eq!(full.len(), lean.len());
    assert!(full.samples()[100].lambda > 0.0);
    assert!(
        lean.samples()[100].lambda.is_nan(),
        "the truth plant did not skip the signals"
    );
    for (k, (a, b)) in full.samples().iter().zip(lean.samples()).enumerate() {
        assert_eq!(bits(&without_signals(a)), bits(b), "sample {k}");
    }
}

#[test]
fn metrics_and_empty_sinks_do_not_ask_for_signals_but_logs_do() {
    let opt = MetricsOptions::default();
    let m = MetricsAccumulator::new(Window::WholeRun, &opt);
    assert!(!m.needs_signals());
    assert!(!().needs_signals());
    assert!(!None::<SimLog>.needs_signals());
    assert!(SimLog::default().needs_signals());
    assert!((m.clone(), SimLog::default()).needs_signals());
    assert!(!(m.clone(), ()).needs_signals());
    assert!(Every::new(SimLog::default(), 10).needs_signals());
    assert!(!Every::new((), 10).needs_signals());
    assert!(gantry_sim::Decimator::new(10).needs_signals());
    assert!(gantry_sim::CsvSink::new(Vec::new()).needs_signals());
}

#[test]
fn metrics_are_the_same_bits_with_and_without_signals() {
    let opt = MetricsOptions::default();
    let mut alone = MetricsAccumulator::new(Window::WholeRun, &opt);
    run(&mut alone);
    let mut with_log = (
        MetricsAccumulator::new(Window::WholeRun, &opt),
        SimLog::default(),
    );
    run(&mut with_log);
    let (a, b) = (alone.finish().unwrap(), with_log.0.finish().unwrap());
    // Debug prints every f64 in shortest round-trip form: equal strings, equal bits.
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert!(with_log.1.samples()[100].lambda > 0.0);
}
