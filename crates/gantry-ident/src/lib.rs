//! # gantry-ident
//!
//! From a machine's log to its parameters: reads a log ([`data`]), filters it without phase lag
//! ([`filter`]), estimates the nine parameters of the design regressor by least squares with
//! standard errors, intervals, the condition number and an identifiability verdict per parameter
//! ([`estimate`]), derives ARSCR's `ξ0`, `ξmin`, `ξmax` from the intervals, and estimates the
//! non-parametric frequency response of the common and differential modes ([`frf`]).
//!
//! ```no_run
//! use gantry_ident::{identify, read_csv_path, ColumnMap, IdentOptions};
//!
//! let data = read_csv_path("out/identification/log.csv", &ColumnMap::default())?;
//! let id = identify(&data, &IdentOptions::default())?;
//! for p in &id.params {
//!     println!("{} = {} ± {} {}", p.name, p.value, p.std_err, p.unit);
//! }
//! # Ok::<(), gantry_ident::IdentError>(())
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod data;
pub mod error;
pub mod estimate;
pub mod excite;
pub mod filter;
pub mod frf;

pub use data::{read_csv, read_csv_path, ColumnMap, Dataset};
pub use error::{IdentError, LogError};
pub use estimate::{
    identify, xi_bounds, IdentOptions, Identification, ParamEstimate, Prior, Status, XiBounds,
};
pub use excite::{skew_chirp_n, Chirp, SkewDither};
pub use frf::{modal_frfs, welch_h1, welch_psd, Frf};
