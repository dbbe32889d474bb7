//! Running a scenario in the simulator and collecting what the outputs need.

use std::time::Instant;

use gantry_core::control::{Arscr, Ccc, Controller, Lqg, MasterSlave, Pd};
use gantry_sim::{simulate_into, Decimator, Drive, SimError, SimLog, Sink};

use crate::metrics::RunMetrics;
use crate::scenario::{ControllerSpec, Scenario};
use crate::trace::Trace;

/// The result of one run (complete, or cut short by a divergence).
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The scenario that was run.
    pub scenario: Scenario,
    /// The run thinned for the figures (up to the divergence, if any): every signal's minimum
    /// and maximum per bucket ([`gantry_sim::Decimator`], [`FIGURE_BUCKETS`] buckets). The
    /// full-rate log went to the log sink while the run ran; nothing here grows with the
    /// duration.
    pub log: SimLog,
    /// The same signals as column vectors, for figures.
    pub trace: Trace,
    /// ARSCR/RSCR effective `ε` of inequality (27) per row of [`RunResult::log`], W (empty for
    /// other controllers).
    pub epsilon_eff_w: Vec<f64>,
    /// Table metrics.
    pub metrics: RunMetrics,
    /// What diverged and when, if the run stopped early.
    pub divergence: Option<String>,
    /// When the divergence was detected, s (the time the message names).
    pub diverged_at_s: Option<f64>,
    /// Wall-clock time of the simulation, s.
    pub wall_s: f64,
}

/// Builds the controller of `spec` with the scenario's measurement-guard thresholds
/// ([`Scenario::guard`], the defaults when `None`); parameters were validated when the scenario
/// was loaded. `Ok(None)` for open loop.
pub fn build_controller(
    spec: &ControllerSpec,
    sc: &Scenario,
) -> Result<Option<Box<dyn Controller + Send>>, gantry_core::ParamError> {
    let lim = sc.sim.limits;
    let guard = sc.guard.unwrap_or_default();
    let c: Box<dyn Controller + Send> = match spec {
        ControllerSpec::Pd(g) => Box::new(Pd::new(*g, lim)?.with_guard(guard)?),
        ControllerSpec::Ccc(g) => Box::new(Ccc::new(*g, lim)?.with_guard(guard)?),
        ControllerSpec::MasterSlave(g) => Box::new(MasterSlave::new(*g, lim)?.with_guard(guard)?),
        ControllerSpec::Rscr(p) => Box::new(Arscr::rscr(*p, lim)?.with_guard(guard)?),
        ControllerSpec::Arscr(p) => Box::new(Arscr::new(*p, lim)?.with_guard(guard)?),
        ControllerSpec::Lqg(p) => Box::new(Lqg::new(*p, lim)?.with_guard(guard)?),
        ControllerSpec::OpenLoop(_) => return Ok(None),
    };
    let c = match &sc.estimator {
        Some(e) => crate::scenario::estimation::observe(c, e, &sc.sim.plant, lim)?,
        None => c,
    };
    // `[safety]`: the skew supervisor goes around everything else.
    Ok(Some(match sc.safety {
        Some(p) => Box::new(gantry_core::safety::Supervisor::new(
            crate::scenario::faults::Boxed(c),
            p,
        )?),
        None => c,
    }))
}

/// Converts the simulator's log into column vectors.
pub fn trace_of(log: &SimLog) -> Trace {
    let s = &log.samples;
    let col = |f: fn(&gantry_sim::Sample) -> f64| s.iter().map(f).collect::<Vec<f64>>();
    let has_xi = s.first().is_some_and(|r| r.xi_hat[0].is_finite());
    let has_v = s.first().is_some_and(|r| r.lyapunov.is_finite());
    Trace {
        t_s: col(|r| r.t),
        x1_m: col(|r| r.x1),
        x2_m: col(|r| r.x2),
        x_m: col(|r| r.x),
        x_ref_m: col(|r| r.x_ref),
        e_s_m: col(|r| r.e_s),
        e_x_m: col(|r| r.e_x),
        u1_n: col(|r| r.u1),
        u2_n: col(|r| r.u2),
        h_m: col(|r| r.h),
        xi_hat: if has_xi {
            s.iter().map(|r| r.xi_hat).collect()
        } else {
            Vec::new()
        },
        lyapunov: if has_v {
            col(|r| r.lyapunov)
        } else {
            Vec::new()
        },
        lambda_per_s: if has_v { col(|r| r.lambda) } else { Vec::new() },
    }
}

/// Everything [`run`] checks before it simulates: the guard, the controller's parameters and
/// the simulator's configuration. `gantry check` calls it, so it catches what a run would.
pub fn preflight(sc: &Scenario) -> Result<(), String> {
    if let Some(g) = &sc.guard {
        g.validate().map_err(|e| format!("controller.guard.{e}"))?;
    }
    build_controller(&sc.controller, sc)
        .map_err(|e| format!("controller.{}.{e}", sc.controller.kind().key()))?;
    sc.sim.validate().map_err(|e| e.to_string())?;
    if let ControllerSpec::OpenLoop(o) = &sc.controller {
        o.validate().map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A number rounded for people: four significant digits, exponent only when very small or
/// large (`0.0253`, `1.234e-7`).
pub fn human(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

/// What diverged, in the scenario's own terms: the signal in the unit the user wrote its limit
/// in, and the `[sanity]` field that set the limit.
pub fn divergence_message(sc: &Scenario, signal: &str, value: f64, t_s: f64) -> String {
    let lb = sc.sim.plant.lb_m;
    let sl = &sc.sim.sanity;
    let t = format!("t = {:.4} s", t_s);
    let (what, v, unit, field, lim) = match signal {
        "theta" => (
            "the skew x2 − x1",
            value * lb * 1e3,
            "mm",
            "sanity.max_abs_skew_m",
            sl.max_abs_skew_m * 1e3,
        ),
        "x1" | "x2" => (
            if signal == "x1" {
                "motor 1's position x1"
            } else {
                "motor 2's position x2"
            },
            value,
            "m",
            "sanity.max_abs_position_m",
            sl.max_abs_position_m,
        ),
        "v1" | "v2" => (
            if signal == "v1" {
                "motor 1's velocity"
            } else {
                "motor 2's velocity"
            },
            value,
            "m/s",
            "sanity.max_abs_velocity_mps",
            sl.max_abs_velocity_mps,
        ),
        "h" => (
            "the end-effector position h",
            value,
            "m",
            "sanity.max_abs_h_m",
            sl.max_abs_h_m,
        ),
        other => {
            let name = match other {
                "x" => "the beam position x",
                "xd" => "the beam velocity",
                "thetad" => "the beam's rotation rate",
                "hd" => "the end-effector velocity",
                o => o,
            };
            return format!(
                "{} diverged at {t}: {name} became {value} (not finite); the log up to there is \
                 kept",
                sc.name
            );
        }
    };
    if !value.is_finite() {
        return format!(
            "{} diverged at {t}: {what} became {value}; the log up to there is kept",
            sc.name
        );
    }
    format!(
        "{} diverged at {t}: {what} = {} {unit} exceeds {field} = {} {unit}; the log up to there \
         is kept",
        sc.name,
        human(v),
        human(lim)
    )
}

/// Buckets of the figure decimator: about two per pixel of the widest figure.
pub const FIGURE_BUCKETS: usize = gantry_sim::decimate::DEFAULT_BUCKETS;

/// Runs a scenario, keeping no full-rate log (see [`run_into`]).
pub fn run(sc: &Scenario) -> Result<RunResult, String> {
    run_into(sc, &mut ())
}

/// Runs a scenario, handing every sample to `log` (a CSV or Parquet sink, or `()`) while the
/// metrics accumulators and the figure decimator take what the tables and figures need: memory
/// does not grow with the duration. A divergence is not an error here: the result carries it
/// in [`RunResult::divergence`] and the sinks have every sample up to it. An `Err` means the
/// configuration was rejected by the simulator or a controller (a message naming the field).
pub fn run_into(sc: &Scenario, log: &mut dyn Sink) -> Result<RunResult, String> {
    run_with(sc, log, true)
}

/// Runs a scenario for its metrics alone, as campaigns do: no log, no figure decimator, so no
/// sink reads the controller's signals and the engine skips them (ARSCR's `V` and `λ`;
/// `Sink::needs_signals`). The metrics, the divergence and its message are the same bits as
/// [`run`]'s; [`RunResult::log`], [`RunResult::trace`] and [`RunResult::epsilon_eff_w`] are
/// empty.
pub fn run_for_metrics(sc: &Scenario) -> Result<RunResult, String> {
    run_with(sc, &mut (), false)
}

fn run_with(sc: &Scenario, log: &mut dyn Sink, figures: bool) -> Result<RunResult, String> {
    let start = Instant::now();
    if let Some(g) = &sc.guard {
        g.validate().map_err(|e| format!("controller.guard.{e}"))?;
    }
    let ctrl = build_controller(&sc.controller, sc)
        .map_err(|e| format!("controller.{}.{e}", sc.controller.kind().key()))?;
    let mut table = RunMetrics::streamed(sc.steady_window_s, &sc.sim.limits);
    let mut thin = figures.then(|| Decimator::new(FIGURE_BUCKETS));
    let mut sinks = (log, &mut table, thin.as_mut());
    let outcome = match (ctrl, &sc.controller) {
        (Some(mut c), _) => simulate_into(&sc.sim, Drive::Closed(c.as_mut()), &mut sinks),
        (None, ControllerSpec::OpenLoop(o)) => simulate_into(&sc.sim, Drive::Open(o), &mut sinks),
        (None, _) => return Err("no controller".into()),
    };
    let (divergence, diverged_at_s) = match outcome {
        Ok(()) => (None, None),
        Err(SimError::Diverged(d)) => {
            let msg = divergence_message(sc, d.signal, d.value, d.t_s);
            (Some(msg), Some(d.t_s))
        }
        Err(SimError::Config(e)) => return Err(e.to_string()),
    };
    let log = thin.map_or_else(SimLog::default, Decimator::finish);
    let eps = if log.samples.iter().any(|r| r.epsilon_eff.is_finite()) {
        log.samples.iter().map(|r| r.epsilon_eff).collect()
    } else {
        Vec::new()
    };
    let trace = trace_of(&log);
    let metrics = table.finish();
    Ok(RunResult {
        scenario: sc.clone(),
        log,
        trace,
        epsilon_eff_w: eps,
        metrics,
        divergence,
        diverged_at_s,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use gantry_core::control::Measurement;
    use gantry_core::trajectory::RefSample;

    use super::*;
    use crate::scenario::{load_str, Overrides};

    fn scenario(src: &str) -> Scenario {
        load_str("t.toml", "t", src, Path::new("."), Overrides::default()).unwrap()
    }

    /// Whether the controller of `src` rejects a first sample with a 0.1 mm skew.
    fn rejects_skewed_sample(src: &str) -> bool {
        let sc = scenario(src);
        let mut c = build_controller(&sc.controller, &sc)
            .unwrap()
            .expect("a closed-loop controller");
        let m = Measurement {
            x_m: [1e-4, 0.0],
            ..Default::default()
        };
        c.update(0.0, &m, &RefSample::default());
        c.signals().measurement_rejected
    }

    #[test]
    fn guard_table_reaches_every_built_controller() {
        for kind in ["pd", "ccc", "master_slave", "rscr", "arscr"] {
            let plain = format!("[controller]\nkind = \"{kind}\"\n");
            assert!(!rejects_skewed_sample(&plain), "{kind}: default guard");
            let tight = format!("{plain}[controller.guard]\nmax_skew_m = 1e-5\n");
            assert!(rejects_skewed_sample(&tight), "{kind}: max_skew_m = 1e-5");
        }
    }

    /// The streamed table metrics are those of the full log, to the bit, on the paper's eight
    /// runs on both benches (issue 10: the metrics accumulator replaces the kept log); the
    /// realistic runs shortened to 5 s to keep the test quick.
    #[test]
    fn streamed_metrics_equal_the_full_log_metrics_on_the_papers_runs() {
        use crate::bench::Bench;
        for (bench, duration_s) in [(Bench::Ideal, None), (Bench::Realistic, Some(5.0))] {
            for (file, src) in crate::app::PAPER_SCENARIOS {
                let ov = Overrides { duration_s };
                let mut sc = load_str(file, file, src, Path::new("."), ov).unwrap();
                bench.apply(&mut sc);
                let r = run(&sc).unwrap();
                let mut c = build_controller(&sc.controller, &sc).unwrap().unwrap();
                let full = gantry_sim::run_closed_loop(&sc.sim, c.as_mut()).unwrap();
                let batch =
                    RunMetrics::compute_with_limits(&full, sc.steady_window_s, &sc.sim.limits);
                assert_eq!(
                    format!("{:?}", r.metrics),
                    format!("{batch:?}"),
                    "{file} on {}",
                    bench.label()
                );
                assert!(r.metrics.whole.is_some() && r.metrics.steady.is_some());
                assert!(r.log.len() <= 2 * FIGURE_BUCKETS + 1, "{}", r.log.len());
                // What campaigns run: no decimator, no signals read, the same metrics.
                let lean = run_for_metrics(&sc).unwrap();
                assert_eq!(
                    format!("{:?}", lean.metrics),
                    format!("{batch:?}"),
                    "run_for_metrics: {file} on {}",
                    bench.label()
                );
                assert!(lean.log.is_empty() && lean.epsilon_eff_w.is_empty());
            }
        }
    }

    #[test]
    fn run_for_metrics_reports_a_divergence_as_run_does() {
        let mut sc = scenario("[sanity]\nmax_abs_skew_m = 1e-7\n");
        sc.sim.duration_s = 0.5;
        let (a, b) = (run(&sc).unwrap(), run_for_metrics(&sc).unwrap());
        assert!(
            a.divergence.is_some(),
            "the 0.1 µm skew limit must stop the run"
        );
        assert_eq!(a.divergence, b.divergence);
        assert_eq!(a.diverged_at_s, b.diverged_at_s);
        assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics));
    }

    #[test]
    fn numbers_are_rounded_for_people() {
        assert_eq!(human(0.024999999999999998), "0.025");
        assert_eq!(human(25.3004), "25.3");
        assert_eq!(human(1234.6), "1235");
        assert_eq!(human(3.0e-7), "3.000e-7");
    }

    #[test]
    fn skew_divergence_is_named_in_the_users_field_and_unit() {
        let sc = scenario("[sanity]\nmax_abs_skew_m = 0.025\n");
        let lb = sc.sim.plant.lb_m;
        let m = divergence_message(&sc, "theta", 0.0253 / lb, 0.545);
        assert!(m.contains("t = 0.5450 s"), "{m}");
        assert!(
            m.contains("25.3 mm exceeds sanity.max_abs_skew_m = 25 mm"),
            "{m}"
        );
        assert!(!m.contains("theta"), "{m}");
    }

    #[test]
    fn open_loop_builds_no_controller_and_has_no_guard() {
        let sc =
            scenario("[controller]\nkind = \"open_loop\"\n[controller.guard]\nmax_skew_m = 1\n");
        assert!(sc.guard.is_none());
        assert!(build_controller(&sc.controller, &sc).unwrap().is_none());
        assert_eq!(sc.notes.len(), 1, "{:?}", sc.notes);
        assert!(sc.notes[0].contains("[controller.guard] is not used"));
    }
}
