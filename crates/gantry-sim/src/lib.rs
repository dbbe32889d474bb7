//! # gantry-sim
//!
//! Sampled-data simulator of an H-type gantry stage, run the way the bench runs: the controller
//! is sampled at `Ts` (integer ticks `t = k·Ts`), its command is saturated, optionally delayed
//! one sample and held (ZOH) while the nonlinear plant of [`gantry_core::model`] is integrated
//! by fixed-step RK4 sub-steps. Sensors model 1 µm encoders, optional seeded noise and a
//! filtered finite-difference velocity; an ideal option reads the true state.
//!
//! The plant is the controllers' design model unless [`SimConfig::truth`] switches on the truth
//! plant's effects ([`truth`]); [`SimConfig::realistic`] switches all of them on, with the
//! one-sample delay and encoder noise.
//!
//! ```
//! use gantry_core::control::{Pd, PdGains};
//! use gantry_sim::{run_closed_loop, Metrics, SimConfig};
//!
//! let cfg = SimConfig { duration_s: 1.0, ..SimConfig::default() }; // paper bench, S1
//! let mut pd = Pd::new(PdGains::paper(), cfg.limits).unwrap();
//! let log = run_closed_loop(&cfg, &mut pd).unwrap();
//! let m = Metrics::compute(&log, 0.0, 1.0).unwrap();
//! assert!(m.e_x.max_abs < 1e-3);
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod config;
pub mod csv_sink;
pub mod decimate;
pub mod engine;
pub mod error;
pub mod faults;
pub mod integrator;
pub mod log;
pub mod logfile;
pub mod metrics;
#[cfg(feature = "parquet")]
pub mod parquet_sink;
pub mod profile;
pub mod sensors;
pub mod sink;
pub mod truth;

pub use config::{
    EndEffectorMotion, InitialConditions, SanityLimits, SensorConfig, SimConfig, VelocityFilter,
    DEFAULT_H_M, DEFAULT_RESOLUTION_M, DEFAULT_SUBSTEPS, DEFAULT_TS_S, DEFAULT_VELOCITY_CUTOFF_HZ,
    REALISTIC_NOISE_STD_M,
};
pub use csv_sink::CsvSink;
pub use decimate::Decimator;
pub use engine::{run_closed_loop, run_open_loop, simulate, simulate_into, Drive};
pub use error::{ConfigError, Divergence, MetricsError, SimError, TableError};
pub use faults::{Fault, FaultKind, FaultList};
pub use log::{
    column_index, Column, ColumnSet, Sample, SimLog, COLUMNS, CSV_HEADER, LEGACY_HEADER,
};
pub use logfile::{read_log, LogReadError, LogTable};
pub use metrics::{
    ErrorStats, ForceStats, Metrics, MetricsAccumulator, MetricsOptions, RunStatus, Window,
};
#[cfg(feature = "parquet")]
pub use parquet_sink::ParquetSink;
pub use profile::{Disturbance, ForceProfile, ForceTable, OpenLoop};
pub use sink::{Every, RunInfo, Sink};
pub use truth::TruthConfig;
