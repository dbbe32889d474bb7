//! Metrics of a run over a time window: max |·|, RMS and settling time of the errors, peak and
//! RMS of the forces.

use crate::error::{ConfigError, MetricsError};
use crate::log::{Sample, SimLog};

/// How the settling time is measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsOptions {
    /// Tolerance above the steady-state envelope, as a fraction. Default 0.1 (10 %). Range: ≥ 0.
    pub settle_tol: f64,
    /// Fraction of the window, at its end, taken as steady state. Default 0.25. Range: (0, 1].
    pub steady_tail_fraction: f64,
}

impl Default for MetricsOptions {
    fn default() -> Self {
        Self {
            settle_tol: 0.1,
            steady_tail_fraction: 0.25,
        }
    }
}

/// Statistics of an error signal over the window, m.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// `max |e|`, m.
    pub max_abs: f64,
    /// `√(mean e²)` over the window's samples, m.
    pub rms: f64,
    /// Settling time, s (absolute, a sample time in the window): the first sample time from
    /// which `|e| ≤ (1 + settle_tol)·E_ss` holds up to the window's end, where `E_ss` is
    /// `max |e|` over the window's last `steady_tail_fraction`. Equals `t0` if it always holds.
    /// For a sinusoidal reference this is when the start-up transient has died down to the
    /// steady tracking envelope.
    pub settling_time_s: f64,
}

/// Statistics of a motor force over the window, N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceStats {
    /// `max |u|`, N.
    pub peak_abs: f64,
    /// `√(mean u²)`, N (compare with the continuous rating).
    pub rms: f64,
}

/// Metrics of a run over `[t0_s, t1_s]` (true state, applied forces).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Window start, s.
    pub t0_s: f64,
    /// Window end, s.
    pub t1_s: f64,
    /// Number of samples in the window.
    pub n_samples: usize,
    /// Synchronous error `e_s = x1 − x2`, m.
    pub e_s: ErrorStats,
    /// Tracking error `e_x = (x1 + x2)/2 − x_d`, m.
    pub e_x: ErrorStats,
    /// Motor errors `x_i − x_d`, m.
    pub e_motor: [ErrorStats; 2],
    /// Applied motor forces `u_i`, N.
    pub u: [ForceStats; 2],
}

impl Metrics {
    /// Metrics over `[t0_s, t1_s]` with default [`MetricsOptions`].
    pub fn compute(log: &SimLog, t0_s: f64, t1_s: f64) -> Result<Self, MetricsError> {
        Self::compute_with(log, t0_s, t1_s, &MetricsOptions::default())
    }

    /// Metrics over the whole run.
    pub fn whole_run(log: &SimLog) -> Result<Self, MetricsError> {
        let (first, last) = match (log.samples.first(), log.samples.last()) {
            (Some(a), Some(b)) => (a.t, b.t),
            _ => return Err(MetricsError::EmptyLog),
        };
        Self::compute(log, first, last)
    }

    /// Metrics over `[t0_s, t1_s]`. The window must be finite, `t0 < t1`, and lie inside the
    /// logged run (within a millionth of a sample period).
    pub fn compute_with(
        log: &SimLog,
        t0_s: f64,
        t1_s: f64,
        opt: &MetricsOptions,
    ) -> Result<Self, MetricsError> {
        if !opt.settle_tol.is_finite() || opt.settle_tol < 0.0 {
            return Err(
                ConfigError::new("settle_tol", opt.settle_tol, "must be finite and >= 0").into(),
            );
        }
        let f = opt.steady_tail_fraction;
        if f.is_nan() || f <= 0.0 || f > 1.0 {
            return Err(ConfigError::new("steady_tail_fraction", f, "must be in (0, 1]").into());
        }
        let (start, end) = match (log.samples.first(), log.samples.last()) {
            (Some(a), Some(b)) => (a.t, b.t),
            _ => return Err(MetricsError::EmptyLog),
        };
        let eps = 1e-6 * log.ts_s.abs();
        let ok = t0_s.is_finite()
            && t1_s.is_finite()
            && t0_s < t1_s
            && t0_s >= start - eps
            && t1_s <= end + eps;
        if !ok {
            return Err(MetricsError::WindowOutsideRun {
                t0_s,
                t1_s,
                start_s: start,
                end_s: end,
            });
        }
        let lo = log.samples.partition_point(|s| s.t < t0_s - eps);
        let hi = log.samples.partition_point(|s| s.t <= t1_s + eps);
        let w = &log.samples[lo..hi];
        if w.is_empty() {
            return Err(MetricsError::WindowOutsideRun {
                t0_s,
                t1_s,
                start_s: start,
                end_s: end,
            });
        }
        let tail_start = t1_s - f * (t1_s - t0_s);
        let es = error_stats(w, t0_s, tail_start, opt.settle_tol, |s| s.e_s);
        let ex = error_stats(w, t0_s, tail_start, opt.settle_tol, |s| s.e_x);
        let e1 = error_stats(w, t0_s, tail_start, opt.settle_tol, |s| s.x1 - s.x_ref);
        let e2 = error_stats(w, t0_s, tail_start, opt.settle_tol, |s| s.x2 - s.x_ref);
        Ok(Self {
            t0_s,
            t1_s,
            n_samples: w.len(),
            e_s: es,
            e_x: ex,
            e_motor: [e1, e2],
            u: [force_stats(w, |s| s.u1), force_stats(w, |s| s.u2)],
        })
    }
}

fn error_stats(
    w: &[Sample],
    t0: f64,
    tail_start: f64,
    tol: f64,
    e: impl Fn(&Sample) -> f64,
) -> ErrorStats {
    let mut max_abs = 0.0f64;
    let mut sq = 0.0;
    let mut e_ss = 0.0f64;
    for s in w {
        let v = e(s).abs();
        max_abs = max_abs.max(v);
        sq += v * v;
        if s.t >= tail_start {
            e_ss = e_ss.max(v);
        }
    }
    let band = (1.0 + tol) * e_ss;
    // The first sample after the last one outside the band.
    let settling_time_s = match w.iter().rposition(|s| e(s).abs() > band) {
        Some(i) if i + 1 < w.len() => w[i + 1].t,
        Some(i) => w[i].t,
        None => t0,
    };
    ErrorStats {
        max_abs,
        rms: (sq / w.len() as f64).sqrt(),
        settling_time_s,
    }
}

fn force_stats(w: &[Sample], u: impl Fn(&Sample) -> f64) -> ForceStats {
    let mut peak_abs = 0.0f64;
    let mut sq = 0.0;
    for s in w {
        let v = u(s);
        peak_abs = peak_abs.max(v.abs());
        sq += v * v;
    }
    ForceStats {
        peak_abs,
        rms: (sq / w.len() as f64).sqrt(),
    }
}
