//! Metrics of a run over a time window: max |·|, RMS and settling times of the errors (true and
//! as the encoders measured them, both motors, the tool point), peak, RMS, time at the limit and
//! chatter of the forces, and a status ([`RunStatus`]).

use gantry_core::ForceLimits;

use crate::error::{ConfigError, MetricsError};
use crate::log::{Sample, SimLog};

/// How the settling time is measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsOptions {
    /// Tolerance above the steady-state envelope, as a fraction. Default 0.1 (10 %). Range: ≥ 0.
    pub settle_tol: f64,
    /// Fraction of the window, at its end, taken as steady state. Default 0.25. Range: (0, 1].
    pub steady_tail_fraction: f64,
    /// Absolute band of [`ErrorStats::settle_s`], m. Default [`DEFAULT_SETTLE_BAND_M`].
    /// Range: ≥ 0.
    pub settle_band_m: f64,
    /// Force limits the forces are judged against (peak = the saturation). Default
    /// [`ForceLimits::default`].
    pub limits: ForceLimits,
}

/// Default settle band: 10 µm, ten encoder counts (the paper's steady errors are a few µm for
/// ARSCR and tens of µm for PD).
pub const DEFAULT_SETTLE_BAND_M: f64 = 10e-6;

/// A sample counts as at the force limit when `|u| ≥ (1 − 1e-9)·peak`.
pub const AT_LIMIT_REL: f64 = 1.0 - 1e-9;

/// [`RunStatus::Saturating`] when more than this fraction of the window's samples has a force
/// at its limit (0.1 %).
pub const SATURATING_FRACTION: f64 = 1e-3;

/// [`RunStatus::LimitCycle`] when a force's chatter (RMS of the sample-to-sample change) exceeds
/// this fraction of its peak limit (10 %: a sustained swing of 400 N per sample on the bench).
pub const LIMIT_CYCLE_CHATTER_FRACTION: f64 = 0.1;

impl Default for MetricsOptions {
    fn default() -> Self {
        Self {
            settle_tol: 0.1,
            steady_tail_fraction: 0.25,
            settle_band_m: DEFAULT_SETTLE_BAND_M,
            limits: ForceLimits::default(),
        }
    }
}

/// What happened in a run, worst first: the first that applies of
/// diverged → limit cycle → over continuous rating → saturating → ok.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStatus {
    /// The run stopped on a divergence (a sanity limit or a non-finite value).
    Diverged,
    /// A force's chatter exceeds [`LIMIT_CYCLE_CHATTER_FRACTION`] of its peak limit.
    LimitCycle,
    /// A motor's RMS force exceeds its continuous rating (it would overheat).
    OverContinuousRating,
    /// More than [`SATURATING_FRACTION`] of the samples have a force at its limit.
    Saturating,
    /// None of the above.
    Ok,
}

impl RunStatus {
    /// The label used in tables.
    pub fn label(self) -> &'static str {
        match self {
            Self::Diverged => "diverged",
            Self::LimitCycle => "limit cycle",
            Self::OverContinuousRating => "over continuous rating",
            Self::Saturating => "saturating",
            Self::Ok => "ok",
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
    /// Settle time in an absolute band, s: the first sample time from which `|e| ≤
    /// settle_band_m` holds up to the window's end; `None` ("never") when the last sample is
    /// outside the band.
    pub settle_s: Option<f64>,
}

/// Statistics of a motor force over the window, N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceStats {
    /// `max |u|`, N.
    pub peak_abs: f64,
    /// `√(mean u²)`, N (compare with the continuous rating).
    pub rms: f64,
    /// `rms / continuous rating`.
    pub rms_over_continuous: f64,
    /// Fraction of the window's samples with `|u|` at the peak limit.
    pub at_limit_fraction: f64,
    /// Chatter: RMS of the sample-to-sample change `u_k − u_{k−1}` in the window, N.
    pub chatter_rms: f64,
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
    /// `e_s` as the encoders measured it, `x1_meas − x2_meas`, m.
    pub e_s_meas: ErrorStats,
    /// `e_x` as the encoders measured it, `(x1_meas + x2_meas)/2 − x_d`, m.
    pub e_x_meas: ErrorStats,
    /// Tool-point error in x ([`Sample::tool_error`]), m.
    pub e_tool: ErrorStats,
}

impl Metrics {
    /// The run's status; `diverged` tells whether the run stopped on a divergence.
    pub fn status(&self, diverged: bool, limits: &ForceLimits) -> RunStatus {
        if diverged {
            return RunStatus::Diverged;
        }
        let lc =
            (0..2).any(|i| self.u[i].chatter_rms > LIMIT_CYCLE_CHATTER_FRACTION * limits.peak_n[i]);
        if lc {
            return RunStatus::LimitCycle;
        }
        if self.u.iter().any(|u| u.rms_over_continuous > 1.0) {
            return RunStatus::OverContinuousRating;
        }
        if self
            .u
            .iter()
            .any(|u| u.at_limit_fraction > SATURATING_FRACTION)
        {
            return RunStatus::Saturating;
        }
        RunStatus::Ok
    }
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
        let b = opt.settle_band_m;
        if !b.is_finite() || b < 0.0 {
            return Err(ConfigError::new("settle_band_m", b, "must be finite and >= 0").into());
        }
        opt.limits
            .validate()
            .map_err(|e| ConfigError::from_param("limits", e))?;
        let tail_start = t1_s - f * (t1_s - t0_s);
        let st = |e: &dyn Fn(&Sample) -> f64| error_stats(w, t0_s, tail_start, opt, e);
        let lim = &opt.limits;
        Ok(Self {
            t0_s,
            t1_s,
            n_samples: w.len(),
            e_s: st(&|s| s.e_s),
            e_x: st(&|s| s.e_x),
            e_motor: [st(&|s| s.x1 - s.x_ref), st(&|s| s.x2 - s.x_ref)],
            u: [
                force_stats(w, lim.peak_n[0], lim.continuous_n[0], |s| s.u1),
                force_stats(w, lim.peak_n[1], lim.continuous_n[1], |s| s.u2),
            ],
            e_s_meas: st(&|s| s.x1_meas - s.x2_meas),
            e_x_meas: st(&|s| 0.5 * (s.x1_meas + s.x2_meas) - s.x_ref),
            e_tool: st(&|s| s.tool_error()),
        })
    }
}

fn error_stats(
    w: &[Sample],
    t0: f64,
    tail_start: f64,
    opt: &MetricsOptions,
    e: &dyn Fn(&Sample) -> f64,
) -> ErrorStats {
    let tol = opt.settle_tol;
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
    let band_abs = opt.settle_band_m;
    let settle_s = match w.iter().rposition(|s| {
        let v = e(s);
        v.is_nan() || v.abs() > band_abs
    }) {
        None => Some(t0),
        Some(i) if i + 1 < w.len() => Some(w[i + 1].t),
        Some(_) => None,
    };
    ErrorStats {
        max_abs,
        rms: (sq / w.len() as f64).sqrt(),
        settling_time_s,
        settle_s,
    }
}

fn force_stats(
    w: &[Sample],
    peak_n: f64,
    continuous_n: f64,
    u: impl Fn(&Sample) -> f64,
) -> ForceStats {
    let mut peak_abs = 0.0f64;
    let mut sq = 0.0;
    let mut at_limit = 0usize;
    let mut dsq = 0.0;
    let mut prev: Option<f64> = None;
    for s in w {
        let v = u(s);
        peak_abs = peak_abs.max(v.abs());
        sq += v * v;
        if v.abs() >= AT_LIMIT_REL * peak_n {
            at_limit += 1;
        }
        if let Some(p) = prev {
            dsq += (v - p) * (v - p);
        }
        prev = Some(v);
    }
    let n = w.len() as f64;
    let rms = (sq / n).sqrt();
    ForceStats {
        peak_abs,
        rms,
        rms_over_continuous: rms / continuous_n,
        at_limit_fraction: at_limit as f64 / n,
        chatter_rms: if w.len() > 1 {
            (dsq / (n - 1.0)).sqrt()
        } else {
            0.0
        },
    }
}

/// Which samples a [`MetricsAccumulator`] judges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// From the first to the last sample the run logs (up to a divergence).
    WholeRun,
    /// `[t0_s, t1_s]`, as [`Metrics::compute_with`] takes it.
    Span {
        /// Window start, s.
        t0_s: f64,
        /// Window end, s.
        t1_s: f64,
    },
}

/// Most candidate entries an error statistic keeps for its settling times (24 bytes each).
/// Beyond it neighbours are merged, which can only make a settling time later (see
/// [`MetricsAccumulator::is_exact`]).
pub const MAX_SETTLE_CANDIDATES: usize = 4096;

/// A sample that may still be the last one above a band not known yet: its `|e|`, its time,
/// and the time of the window's next sample (its own time while it is the last one).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    v: f64,
    t: f64,
    t_next: f64,
}

/// Streaming [`ErrorStats`]: sums in sample order (bit-identical to the batch code) and, for
/// the settling times, the samples that are larger than every later one (a decreasing stack).
/// "The last sample above a band" is the topmost candidate above it, and the steady envelope
/// `max |e|` over any tail is the first candidate inside the tail.
#[derive(Clone, Debug, Default)]
struct ErrAcc {
    max_abs: f64,
    sq: f64,
    stack: Vec<Candidate>,
    /// The last sample outside the absolute band (or NaN): `(t, t_next)`.
    last_out: Option<(f64, f64)>,
    /// Whether the newest candidate / `last_out` is the window's previous sample.
    top_is_prev: bool,
    out_is_prev: bool,
    merged: bool,
}

impl ErrAcc {
    #[inline]
    fn push(&mut self, t: f64, e: f64, band_abs: f64) {
        if self.top_is_prev {
            if let Some(c) = self.stack.last_mut() {
                c.t_next = t;
            }
        }
        if self.out_is_prev {
            if let Some(o) = self.last_out.as_mut() {
                o.1 = t;
            }
        }
        let v = e.abs();
        self.max_abs = self.max_abs.max(v);
        self.sq += v * v;
        self.out_is_prev = e.is_nan() || v > band_abs;
        if self.out_is_prev {
            self.last_out = Some((t, t));
        }
        self.top_is_prev = false;
        if v.is_nan() {
            return;
        }
        while self.stack.last().is_some_and(|c| c.v <= v) {
            self.stack.pop();
        }
        if self.stack.len() == MAX_SETTLE_CANDIDATES {
            self.merge();
        }
        self.stack.push(Candidate { v, t, t_next: t });
        self.top_is_prev = true;
    }

    /// Halves the stack: each pair keeps the earlier one's value and time and the later one's
    /// next time (a settling time can only move later; the envelope only down).
    #[cold]
    fn merge(&mut self) {
        self.merged = true;
        let mut out = Vec::with_capacity(MAX_SETTLE_CANDIDATES);
        for p in self.stack.chunks(2) {
            let last = p[p.len() - 1];
            out.push(Candidate {
                v: p[0].v,
                t: p[0].t,
                t_next: last.t_next,
            });
        }
        self.stack = out;
    }

    fn finish(&self, n: usize, t0: f64, tail_start: f64, tol: f64) -> ErrorStats {
        let e_ss = self
            .stack
            .iter()
            .find(|c| c.t >= tail_start)
            .map_or(0.0, |c| c.v);
        let band = (1.0 + tol) * e_ss;
        let settling_time_s = self
            .stack
            .iter()
            .rev()
            .find(|c| c.v > band)
            .map_or(t0, |c| c.t_next);
        let settle_s = match self.last_out {
            None => Some(t0),
            Some((t, t_next)) if t_next != t => Some(t_next),
            Some(_) => None,
        };
        ErrorStats {
            max_abs: self.max_abs,
            rms: (self.sq / n as f64).sqrt(),
            settling_time_s,
            settle_s,
        }
    }
}

/// Streaming [`ForceStats`], the same sums in the same order as the batch code.
#[derive(Clone, Copy, Debug, Default)]
struct ForceAcc {
    peak_abs: f64,
    sq: f64,
    at_limit: usize,
    dsq: f64,
    prev: Option<f64>,
}

impl ForceAcc {
    #[inline]
    fn push(&mut self, v: f64, peak_n: f64) {
        self.peak_abs = self.peak_abs.max(v.abs());
        self.sq += v * v;
        if v.abs() >= AT_LIMIT_REL * peak_n {
            self.at_limit += 1;
        }
        if let Some(p) = self.prev {
            self.dsq += (v - p) * (v - p);
        }
        self.prev = Some(v);
    }

    fn finish(&self, n: usize, continuous_n: f64) -> ForceStats {
        let nf = n as f64;
        let rms = (self.sq / nf).sqrt();
        ForceStats {
            peak_abs: self.peak_abs,
            rms,
            rms_over_continuous: rms / continuous_n,
            at_limit_fraction: self.at_limit as f64 / nf,
            chatter_rms: if n > 1 {
                (self.dsq / (nf - 1.0)).sqrt()
            } else {
                0.0
            },
        }
    }
}

/// The [`Metrics`] of a run computed while it runs (a [`crate::sink::Sink`]): a few sums per
/// signal and the settling-time candidates, so memory does not grow with the duration. Gives
/// the numbers of [`Metrics::compute_with`] on the full log to the bit (tested on the paper's
/// runs), as long as [`MetricsAccumulator::is_exact`]; errors are the same too.
#[derive(Clone, Debug)]
pub struct MetricsAccumulator {
    window: Window,
    opt: MetricsOptions,
    eps: f64,
    first_t: Option<f64>,
    last_t: f64,
    w_first: Option<f64>,
    n: usize,
    err: [ErrAcc; 7],
    force: [ForceAcc; 2],
}

impl MetricsAccumulator {
    /// An accumulator for `window`, judged with `opt` (checked when it finishes, as
    /// [`Metrics::compute_with`] checks them).
    pub fn new(window: Window, opt: &MetricsOptions) -> Self {
        Self {
            window,
            opt: *opt,
            eps: 0.0,
            first_t: None,
            last_t: f64::NAN,
            w_first: None,
            n: 0,
            err: Default::default(),
            force: [ForceAcc::default(); 2],
        }
    }

    /// False when a settling-time candidate list overflowed [`MAX_SETTLE_CANDIDATES`] and was
    /// merged: the settling times are then upper bounds (never earlier than the exact ones).
    pub fn is_exact(&self) -> bool {
        self.err.iter().all(|e| !e.merged)
    }

    /// Candidates held now, all error signals together (the memory that depends on the data).
    pub fn candidates(&self) -> usize {
        self.err.iter().map(|e| e.stack.len()).sum()
    }

    /// The metrics over the window, or why there are none (the errors of
    /// [`Metrics::compute_with`]).
    pub fn finish(&self) -> Result<Metrics, MetricsError> {
        let opt = &self.opt;
        if !opt.settle_tol.is_finite() || opt.settle_tol < 0.0 {
            return Err(
                ConfigError::new("settle_tol", opt.settle_tol, "must be finite and >= 0").into(),
            );
        }
        let f = opt.steady_tail_fraction;
        if f.is_nan() || f <= 0.0 || f > 1.0 {
            return Err(ConfigError::new("steady_tail_fraction", f, "must be in (0, 1]").into());
        }
        let Some(start) = self.first_t else {
            return Err(MetricsError::EmptyLog);
        };
        let end = self.last_t;
        let (t0_s, t1_s) = match self.window {
            Window::WholeRun => (start, end),
            Window::Span { t0_s, t1_s } => (t0_s, t1_s),
        };
        let eps = self.eps;
        let ok = t0_s.is_finite()
            && t1_s.is_finite()
            && t0_s < t1_s
            && t0_s >= start - eps
            && t1_s <= end + eps;
        let outside = MetricsError::WindowOutsideRun {
            t0_s,
            t1_s,
            start_s: start,
            end_s: end,
        };
        if !ok || self.n == 0 {
            return Err(outside);
        }
        let b = opt.settle_band_m;
        if !b.is_finite() || b < 0.0 {
            return Err(ConfigError::new("settle_band_m", b, "must be finite and >= 0").into());
        }
        opt.limits
            .validate()
            .map_err(|e| ConfigError::from_param("limits", e))?;
        let tail_start = t1_s - f * (t1_s - t0_s);
        let n = self.n;
        let st = |i: usize| self.err[i].finish(n, t0_s, tail_start, opt.settle_tol);
        let lim = &opt.limits;
        Ok(Metrics {
            t0_s,
            t1_s,
            n_samples: n,
            e_s: st(0),
            e_x: st(1),
            e_motor: [st(2), st(3)],
            u: [
                self.force[0].finish(n, lim.continuous_n[0]),
                self.force[1].finish(n, lim.continuous_n[1]),
            ],
            e_s_meas: st(4),
            e_x_meas: st(5),
            e_tool: st(6),
        })
    }
}

impl crate::sink::Sink for MetricsAccumulator {
    fn start(&mut self, info: &crate::sink::RunInfo) {
        *self = Self::new(self.window, &self.opt);
        self.eps = 1e-6 * info.ts_s.abs();
    }

    #[inline]
    fn push(&mut self, s: &Sample) {
        if self.first_t.is_none() {
            self.first_t = Some(s.t);
        }
        self.last_t = s.t;
        if let Window::Span { t0_s, t1_s } = self.window {
            if s.t < t0_s - self.eps || s.t > t1_s + self.eps {
                return;
            }
        }
        if self.w_first.is_none() {
            self.w_first = Some(s.t);
        }
        self.n += 1;
        let b = self.opt.settle_band_m;
        let e = [
            s.e_s,
            s.e_x,
            s.x1 - s.x_ref,
            s.x2 - s.x_ref,
            s.x1_meas - s.x2_meas,
            0.5 * (s.x1_meas + s.x2_meas) - s.x_ref,
            s.tool_error(),
        ];
        for (acc, v) in self.err.iter_mut().zip(e) {
            acc.push(s.t, v, b);
        }
        let lim = &self.opt.limits;
        self.force[0].push(s.u1, lim.peak_n[0]);
        self.force[1].push(s.u2, lim.peak_n[1]);
    }

    /// The metrics read positions, references and applied forces only.
    fn needs_signals(&self) -> bool {
        false
    }
}
