//! Where the simulator's samples go while it runs.
//!
//! The engine hands every sample to a [`Sink`] as soon as it is computed, so what a run keeps in
//! memory is up to its sinks: [`SimLog`] keeps everything (the classic in-memory log), the CSV
//! sink ([`crate::csv_sink::CsvSink`]) writes rows through one buffer, the metrics accumulator
//! ([`crate::metrics::MetricsAccumulator`]) keeps a few sums, the figure decimator
//! ([`crate::decimate::Decimator`]) keeps a min/max pair per pixel bucket. Several sinks are
//! fed at once by a tuple `(a, b)` or `(a, b, c)`.
//!
//! A sink says whether it reads the controller's signals ([`Sink::needs_signals`]): when no
//! sink of a run does, the engine does not ask the controller for them (for ARSCR that skips
//! `V` and Theorem 1's `λ`, about a quarter of a sample's instructions on the ideal bench).
//!
//! Pushing a sample cannot fail: a sink that writes somewhere keeps its first I/O error and
//! reports it when it is finished (the engine's per-sample loop stays free of I/O concerns).

use crate::log::{Sample, SimLog};

/// What is known about a run before its first sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunInfo {
    /// Sample period, s.
    pub ts_s: f64,
    /// Controller name (`Controller::name`), or `"open-loop"`.
    pub controller: &'static str,
    /// Number of samples the run logs if it does not diverge (`t = 0, Ts, …, duration`).
    pub planned_samples: u64,
}

/// Receives the samples of a run, in time order.
pub trait Sink {
    /// Called once, before the first sample.
    fn start(&mut self, info: &RunInfo) {
        let _ = info;
    }

    /// One sample (`t = k·Ts`).
    fn push(&mut self, s: &Sample);

    /// Whether this sink reads the controller-signal fields of a [`Sample`]
    /// ([`Sample::SIGNAL_FIELDS`]: `u1_unsat`, `u2_unsat`, `lyapunov`, `lambda`, `epsilon_eff`,
    /// `xi_hat`). Asked once per run, after [`Sink::start`]. When no sink of a run needs them
    /// the engine skips `Controller::signals()` and those fields are NaN in every sample; the
    /// other fields are the same bits either way. Default `true` (a sink that does not say
    /// gets every field).
    fn needs_signals(&self) -> bool {
        true
    }
}

impl<S: Sink + ?Sized> Sink for &mut S {
    fn start(&mut self, info: &RunInfo) {
        (**self).start(info);
    }

    fn push(&mut self, s: &Sample) {
        (**self).push(s);
    }

    fn needs_signals(&self) -> bool {
        (**self).needs_signals()
    }
}

impl<A: Sink, B: Sink> Sink for (A, B) {
    fn start(&mut self, info: &RunInfo) {
        self.0.start(info);
        self.1.start(info);
    }

    fn push(&mut self, s: &Sample) {
        self.0.push(s);
        self.1.push(s);
    }

    fn needs_signals(&self) -> bool {
        self.0.needs_signals() || self.1.needs_signals()
    }
}

impl<A: Sink, B: Sink, C: Sink> Sink for (A, B, C) {
    fn start(&mut self, info: &RunInfo) {
        self.0.start(info);
        self.1.start(info);
        self.2.start(info);
    }

    fn push(&mut self, s: &Sample) {
        self.0.push(s);
        self.1.push(s);
        self.2.push(s);
    }

    fn needs_signals(&self) -> bool {
        self.0.needs_signals() || self.1.needs_signals() || self.2.needs_signals()
    }
}

impl<S: Sink> Sink for Option<S> {
    fn start(&mut self, info: &RunInfo) {
        if let Some(s) = self {
            s.start(info);
        }
    }

    fn push(&mut self, s: &Sample) {
        if let Some(k) = self {
            k.push(s);
        }
    }

    /// `None` reads nothing.
    fn needs_signals(&self) -> bool {
        self.as_ref().is_some_and(Sink::needs_signals)
    }
}

/// Discards every sample (a run kept only for its other sinks).
impl Sink for () {
    fn push(&mut self, _s: &Sample) {}

    fn needs_signals(&self) -> bool {
        false
    }
}

/// The in-memory log: keeps every sample (memory grows with the duration; use the streaming
/// sinks for long runs).
impl Sink for SimLog {
    fn start(&mut self, info: &RunInfo) {
        self.ts_s = info.ts_s;
        self.controller = info.controller;
        self.samples.clear();
        // Preallocated so that the run never reallocates (capped: a bad estimate must not
        // reserve gigabytes up front).
        let cap = usize::try_from(info.planned_samples)
            .unwrap_or(usize::MAX)
            .min(1 << 24);
        self.samples.reserve(cap);
    }

    fn push(&mut self, s: &Sample) {
        self.samples.push(*s);
    }
}

/// Keeps every `every`-th sample (`k = 0, every, 2·every, …`) for the inner sink.
#[derive(Clone, Debug)]
pub struct Every<S> {
    /// The sink fed with the kept samples.
    pub inner: S,
    every: u64,
    /// Samples to skip before the next kept one (a countdown: no division per sample).
    skip: u64,
}

impl<S> Every<S> {
    /// Feeds `inner` with every `every`-th sample (`every = 0` is taken as 1).
    pub fn new(inner: S, every: u64) -> Self {
        Self {
            inner,
            every: every.max(1),
            skip: 0,
        }
    }
}

impl<S: Sink> Sink for Every<S> {
    fn start(&mut self, info: &RunInfo) {
        self.skip = 0;
        let kept = info.planned_samples.div_ceil(self.every);
        self.inner.start(&RunInfo {
            planned_samples: kept,
            ..*info
        });
    }

    fn push(&mut self, s: &Sample) {
        if self.skip == 0 {
            self.inner.push(s);
            self.skip = self.every - 1;
        } else {
            self.skip -= 1;
        }
    }

    fn needs_signals(&self) -> bool {
        self.inner.needs_signals()
    }
}
