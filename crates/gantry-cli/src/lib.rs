//! # gantry-cli
//!
//! The library behind the `gantry` command: scenario files (TOML, validated, with located error
//! messages), running them in the simulator, the paper's experiment, the comparison table and
//! verdict, figures (SVG and PNG) and a self-contained HTML report.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod app;
pub mod bench;
pub mod campaign;
pub mod compare;
pub mod describe;
pub mod diag;
pub mod fault_campaign;
pub mod figures;
pub mod homing;
pub mod html;
pub mod identify;
pub mod locate;
pub mod metrics;
pub mod montecarlo;
pub mod outdir;
pub mod paper;
pub mod plot;
pub mod plotlogs;
pub mod report;
pub mod run;
pub mod say;
pub mod scenario;
pub mod suggest;
pub mod sweepfig;
pub mod trace;
pub mod tune;
pub mod tuned;
