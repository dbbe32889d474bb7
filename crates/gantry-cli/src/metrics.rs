//! The per-run numbers of the comparison table, computed with the simulator's
//! [`gantry_sim::Metrics`] so that the CLI and the library report the same values.
//!
//! All errors are the true (plant) values, not the encoder readings: `e_s = x1 − x2`,
//! `e_x = (x1 + x2)/2 − x_d`. The settling time is the simulator's: the first sample from which
//! `|e|` stays within 10 % above its envelope over the last quarter of the run.

use gantry_core::ForceLimits;
use gantry_sim::metrics::Window;
use gantry_sim::{ErrorStats, Metrics, MetricsAccumulator, MetricsOptions, Sample, SimLog, Sink};

/// The numbers of one row of the comparison table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunMetrics {
    /// Over everything logged (the whole run, or up to a divergence).
    pub whole: Option<Metrics>,
    /// Over the steady-state window (`None` when the log does not cover it).
    pub steady: Option<Metrics>,
    /// The steady-state window asked for, `(t0, t1)` in s.
    pub steady_window_s: (f64, f64),
}

/// NaN statistics, for a window without data.
pub const NAN_STATS: ErrorStats = ErrorStats {
    max_abs: f64::NAN,
    rms: f64::NAN,
    settling_time_s: f64::NAN,
    settle_s: None,
};

impl RunMetrics {
    /// Computes the metrics of `log` with the steady-state window `[t0, t1]` s, forces judged
    /// against the default limits.
    pub fn compute(log: &SimLog, steady_window_s: (f64, f64)) -> Self {
        Self::compute_with_limits(log, steady_window_s, &ForceLimits::default())
    }

    /// Computes the metrics of `log` with the steady-state window `[t0, t1]` s, forces judged
    /// against `limits`.
    pub fn compute_with_limits(
        log: &SimLog,
        steady_window_s: (f64, f64),
        limits: &ForceLimits,
    ) -> Self {
        let opt = MetricsOptions {
            limits: *limits,
            ..MetricsOptions::default()
        };
        let whole = match (log.samples.first(), log.samples.last()) {
            (Some(a), Some(b)) => Metrics::compute_with(log, a.t, b.t, &opt).ok(),
            _ => None,
        };
        Self {
            whole,
            steady: Metrics::compute_with(log, steady_window_s.0, steady_window_s.1, &opt).ok(),
            steady_window_s,
        }
    }

    /// The streaming form of [`RunMetrics::compute_with_limits`]: a sink (whole run and steady
    /// window) whose [`TableMetrics::finish`] gives the same bits without a kept log. It reads
    /// no controller signals.
    pub fn streamed(steady_window_s: (f64, f64), limits: &ForceLimits) -> TableMetrics {
        let opt = MetricsOptions {
            limits: *limits,
            ..MetricsOptions::default()
        };
        let (t0_s, t1_s) = steady_window_s;
        TableMetrics {
            whole: MetricsAccumulator::new(Window::WholeRun, &opt),
            steady: MetricsAccumulator::new(Window::Span { t0_s, t1_s }, &opt),
            steady_window_s,
        }
    }

    /// `e_s` over the whole run, m.
    pub fn es_whole(&self) -> ErrorStats {
        self.whole.map_or(NAN_STATS, |m| m.e_s)
    }

    /// `e_x` over the whole run, m.
    pub fn ex_whole(&self) -> ErrorStats {
        self.whole.map_or(NAN_STATS, |m| m.e_x)
    }

    /// `e_s` over the steady-state window, m.
    pub fn es_steady(&self) -> ErrorStats {
        self.steady.map_or(NAN_STATS, |m| m.e_s)
    }

    /// `e_x` over the steady-state window, m.
    pub fn ex_steady(&self) -> ErrorStats {
        self.steady.map_or(NAN_STATS, |m| m.e_x)
    }

    /// Largest applied `|u1|` or `|u2|` over the run, N.
    pub fn peak_force_n(&self) -> f64 {
        self.whole
            .map_or(f64::NAN, |m| m.u[0].peak_abs.max(m.u[1].peak_abs))
    }

    /// Largest RMS force of the two motors over the run, N (compare with the continuous rating).
    pub fn rms_force_n(&self) -> f64 {
        self.whole.map_or(f64::NAN, |m| m.u[0].rms.max(m.u[1].rms))
    }

    /// Time after which both `e_s` and `e_x` have settled, s.
    pub fn settle_s(&self) -> f64 {
        self.whole.map_or(f64::NAN, |m| {
            m.e_s.settling_time_s.max(m.e_x.settling_time_s)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gantry_sim::Sample;

    #[test]
    fn window_outside_the_log_gives_nan_not_a_panic() {
        let mut log = SimLog::with_capacity(0.01, "test", 101);
        for k in 0..=100 {
            let t = k as f64 * 0.01;
            log.samples.push(Sample {
                t,
                e_s: 1e-6 * (-t).exp(),
                e_x: 2e-6,
                u1: 10.0,
                u2: -30.0,
                ..Sample::default()
            });
        }
        let m = RunMetrics::compute(&log, (0.5, 1.0));
        assert!((m.ex_steady().rms - 2e-6).abs() < 1e-18);
        assert!((m.es_whole().max_abs - 1e-6).abs() < 1e-18);
        assert_eq!(m.peak_force_n(), 30.0);
        let m = RunMetrics::compute(&log, (0.5, 5.0));
        assert!(m.es_steady().rms.is_nan());
    }
}

/// The table's metrics accumulated while a run runs ([`RunMetrics::streamed`]).
#[derive(Clone, Debug)]
pub struct TableMetrics {
    whole: MetricsAccumulator,
    steady: MetricsAccumulator,
    steady_window_s: (f64, f64),
}

impl TableMetrics {
    /// The metrics of the samples pushed so far.
    pub fn finish(&self) -> RunMetrics {
        RunMetrics {
            whole: self.whole.finish().ok(),
            steady: self.steady.finish().ok(),
            steady_window_s: self.steady_window_s,
        }
    }
}

impl Sink for TableMetrics {
    fn start(&mut self, info: &gantry_sim::RunInfo) {
        self.whole.start(info);
        self.steady.start(info);
    }

    fn push(&mut self, s: &Sample) {
        self.whole.push(s);
        self.steady.push(s);
    }

    fn needs_signals(&self) -> bool {
        false
    }
}
