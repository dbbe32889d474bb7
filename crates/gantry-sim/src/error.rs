//! Errors of the simulator: invalid configuration, bad input tables, divergence, metrics windows.

use crate::log::SimLog;

/// A configuration field failed validation: which field (dotted path), its value, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid config: {field} = {value}: {reason}")]
pub struct ConfigError {
    /// Dotted path of the field, e.g. `"plant.m1_kg"` or `"sensors.resolution_m"`.
    pub field: String,
    /// The offending value (NaN or ±∞ for non-finite input).
    pub value: f64,
    /// The rule the value broke, e.g. `"must be > 0"`.
    pub reason: String,
}

impl ConfigError {
    /// A new error for `field` holding `value`.
    pub fn new(field: impl Into<String>, value: f64, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value,
            reason: reason.into(),
        }
    }

    /// Wraps a core [`gantry_core::ParamError`], prefixing its field with `prefix` (e.g. `"plant"`).
    pub fn from_param(prefix: &str, e: gantry_core::ParamError) -> Self {
        Self::new(format!("{prefix}.{}", e.field), e.value, e.reason)
    }
}

/// A force table (CSV `t,u1,u2`) could not be read: file, line (1-based, 0 if unknown), value.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {reason} (value: {value:?})")]
pub struct TableError {
    /// The file (or `"<reader>"` for an in-memory source).
    pub file: String,
    /// 1-based line number in the file; 0 when the error is about the file as a whole.
    pub line: u64,
    /// The offending text (a field, or the whole record).
    pub value: String,
    /// What is wrong with it.
    pub reason: String,
}

/// Why a run stopped early: which signal left its range, when, with which value; carries the log.
#[derive(Debug)]
pub struct Divergence {
    /// Name of the signal, as in the CSV header (`"x1"`, `"theta"`, `"v2"`, `"u1"`, `"xdd"`, …).
    pub signal: &'static str,
    /// Time at which it was detected, s (a sample time, or a sub-step time inside the interval).
    pub t_s: f64,
    /// The offending value (in the signal's SI unit; NaN or ±∞ when non-finite).
    pub value: f64,
    /// The sanity limit it exceeded (same unit), `∞` when the problem is non-finiteness.
    pub limit: f64,
    /// Every sample logged before the divergence was detected.
    pub log: SimLog,
}

/// An error from a simulation run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The configuration is invalid (checked before the run starts).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The run diverged; the log up to that point is kept in the payload.
    #[error(
        "simulation diverged: {signal} = {value} at t = {t_s} s (limit {limit})",
        signal = .0.signal, value = .0.value, t_s = .0.t_s, limit = .0.limit
    )]
    Diverged(Box<Divergence>),
}

impl SimError {
    /// The partial log of a diverged run, if any.
    pub fn log(&self) -> Option<&SimLog> {
        match self {
            Self::Diverged(d) => Some(&d.log),
            Self::Config(_) => None,
        }
    }
}

/// A metrics request that does not fit the log.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The window `[t0, t1]` is empty, non-finite, or not inside the run `[start, end]`.
    #[error("metrics window [{t0_s}, {t1_s}] s is not inside the run [{start_s}, {end_s}] s")]
    WindowOutsideRun {
        /// Requested window start, s.
        t0_s: f64,
        /// Requested window end, s.
        t1_s: f64,
        /// First logged time, s.
        start_s: f64,
        /// Last logged time, s.
        end_s: f64,
    },
    /// The log has no samples.
    #[error("the log is empty")]
    EmptyLog,
    /// An option is out of range.
    #[error(transparent)]
    Options(#[from] ConfigError),
}
