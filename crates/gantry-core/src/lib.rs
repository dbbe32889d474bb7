//! # gantry-core
//!
//! The embedded core of `gantry`: the rigid-assumed Lagrangian model of an H-type (dual-drive)
//! gantry stage, its small-angle control-design model with the linear-in-parameters regressor,
//! reference trajectories, and the controllers (PD, CCC, master-slave, RSCR, ARSCR).
//!
//! `#![no_std]`, no allocation, no `unsafe`, no panics on any numeric input: the same code runs
//! in a 2 kHz real-time loop and in the simulator. All quantities are SI.
//!
//! Coordinates follow `docs/MODEL.md`: `q = (x, θ, h)`, motor positions
//! `x1 = x − (L_b/2)·θ`, `x2 = x + (L_b/2)·θ`.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod control;
pub mod design;
pub mod error;
pub mod estimator;
pub mod lifecycle;
pub mod linalg;
pub mod model;
pub mod params;
pub mod safety;
pub mod trajectory;

pub use error::ParamError;
pub use params::{ForceLimits, PlantParams, PAPER_XI};
