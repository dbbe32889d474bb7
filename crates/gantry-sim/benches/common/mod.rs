//! The simulated benches measured by `benches/instructions.rs` (callgrind) and
//! `benches/runs.rs` (wall time). A new bench is one line in [`CASES`].

use gantry_core::control::{AnyController, Arscr, ArscrParams};
use gantry_core::PlantParams;
use gantry_sim::SimConfig;

/// A named closed-loop run: its configuration (20 s) and its controller.
pub struct Case {
    /// Short name, e.g. `"ideal_s1_arscr"`.
    pub name: &'static str,
    /// The configuration and the controller, built fresh.
    pub build: fn() -> (SimConfig, AnyController),
}

/// Every measured bench.
pub const CASES: &[Case] = &[
    Case {
        name: "ideal_s1_arscr",
        build: ideal_s1_arscr,
    },
    Case {
        name: "realistic_s1_arscr",
        build: realistic_s1_arscr,
    },
];

/// The same run on the realistic bench of `gantry paper --bench realistic`: every truth-plant
/// effect on (`TruthConfig::realistic`), the one-sample delay and 0.1 µm encoder noise.
pub fn realistic_s1_arscr() -> (SimConfig, AnyController) {
    let (mut cfg, c) = ideal_s1_arscr();
    cfg.truth = gantry_sim::TruthConfig::realistic();
    cfg.computation_delay = true;
    cfg.sensors.noise_std_m = gantry_sim::REALISTIC_NOISE_STD_M;
    (cfg, c)
}

/// The paper's `s1-arscr` scenario on the rigid-assumed ("ideal") plant: the true-bench
/// parameters, S1, 20 s, Ts = 0.5 ms, two RK4 sub-steps, 1 µm encoders, filtered velocity.
pub fn ideal_s1_arscr() -> (SimConfig, AnyController) {
    let cfg = SimConfig {
        plant: PlantParams::paper_true_bench(),
        ..SimConfig::default()
    };
    let c = Arscr::new(ArscrParams::bench(), cfg.limits)
        .unwrap_or_else(|e| panic!("ARSCR bench parameters: {e}"));
    (cfg, c.into())
}

/// The case named `name`.
#[allow(dead_code)] // used by one of the two benches only
pub fn case(name: &str) -> (SimConfig, AnyController) {
    match CASES.iter().find(|c| c.name == name) {
        Some(c) => (c.build)(),
        None => panic!("no bench case named {name}"),
    }
}

/// The two metrics accumulators of `gantry paper`'s table: the whole run and the steady window
/// (the second half of the run).
#[allow(dead_code)] // used by two of the three benches
pub fn table_accumulators(
    cfg: &SimConfig,
) -> (
    gantry_sim::MetricsAccumulator,
    gantry_sim::MetricsAccumulator,
) {
    use gantry_sim::metrics::Window;
    let opt = gantry_sim::MetricsOptions::default();
    let steady = Window::Span {
        t0_s: cfg.duration_s / 2.0,
        t1_s: cfg.duration_s,
    };
    (
        gantry_sim::MetricsAccumulator::new(Window::WholeRun, &opt),
        gantry_sim::MetricsAccumulator::new(steady, &opt),
    )
}
