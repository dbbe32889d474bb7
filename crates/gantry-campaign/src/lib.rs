//! # gantry-campaign
//!
//! Campaigns over gantry scenarios: a *sweep file* (TOML) names base scenario files and
//! controllers, grids over any scenario field path (cartesian product) and Monte Carlo draws
//! (uniform, normal, log-normal, seeded, deterministic per run index). Every run's values are
//! written into the base scenario's TOML document before it is loaded, so they pass the same
//! validation as a hand-written scenario. Runs execute in parallel and keep only their metrics;
//! the result is one table, a row per run ([`table`]).
//!
//! Campaigns split into deterministic shards ([`shard`]) for clusters (Slurm job arrays,
//! Kubernetes indexed Jobs); each shard writes its rows atomically with a header identifying
//! the sweep, and [`merge`] recombines them into a table byte-identical to the unsharded run,
//! refusing missing, duplicate or foreign shards. [`slurm`] writes the job scripts.
//!
//! The crate does not know how to load or run a scenario: the caller supplies an [`Engine`]
//! (the `gantry` command's is `gantry_cli::campaign::CliEngine`). That keeps the dependency
//! pointing one way (the command uses the campaign library, not the reverse).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod exec;
pub mod merge;
pub mod parquet;
pub mod shard;
pub mod slurm;
pub mod sweep;
pub mod table;

use std::fmt;
use std::ops::Range;
use std::path::Path;

pub use exec::{run_campaign, RunOptions};
pub use merge::merge_dirs;
pub use shard::Shard;
pub use sweep::Sweep;
pub use table::Table;

/// The version written into every shard header; shards of different versions do not merge.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// What became of one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The run completed.
    Ok,
    /// The run diverged (a sanity limit was crossed); its metrics cover the samples up to there.
    Diverged,
    /// The simulator or controller rejected the configuration at run time.
    Error,
}

impl Status {
    /// The word written in the table's `status` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Diverged => "diverged",
            Self::Error => "error",
        }
    }
}

/// The result of one run: its status and its metrics, nothing else (no log).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// What became of the run.
    pub status: Status,
    /// When a divergence was detected, s.
    pub diverged_at_s: Option<f64>,
    /// One value per [`Engine::metric_columns`] entry (NaN where undefined).
    pub metrics: Vec<f64>,
}

/// Why a scenario text was rejected: the field (dotted path) when known, the message with the
/// value, and the byte span in the text given to the engine when known.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Dotted path of the offending field, e.g. `plant.mh_kg`.
    pub field: Option<String>,
    /// What is wrong, with the value.
    pub message: String,
    /// Byte range in the scenario text, when known.
    pub span: Option<Range<usize>>,
}

/// One run's scenario as text, with where it came from.
#[derive(Clone, Copy, Debug)]
pub struct ScenarioText<'a> {
    /// Names the scenario in messages.
    pub file: &'a str,
    /// Name used when the scenario has no `name`.
    pub default_name: &'a str,
    /// The TOML text.
    pub src: &'a str,
    /// Folder that relative paths in the scenario resolve against.
    pub base_dir: &'a Path,
    /// Replaces the scenario's `duration_s`, s.
    pub duration_s: Option<f64>,
}

/// Loads and runs scenarios for a campaign.
pub trait Engine: Sync {
    /// Names of the metric columns, each with its SI unit suffix (`e_s_rms_m`).
    fn metric_columns(&self) -> Vec<String>;
    /// Checks scenario text as a run would (parse, validation, controller and simulator
    /// preflight). `file` names it in messages, `default_name` is used when it has no `name`,
    /// relative paths in it resolve against `base_dir`; `duration_s` replaces the scenario's
    /// duration as `gantry run --duration` does (the steady-state window becomes the second
    /// half of the run).
    fn check(&self, sc: &ScenarioText<'_>) -> Result<(), Problem>;
    /// Runs scenario text and returns its metrics only.
    fn run(&self, sc: &ScenarioText<'_>) -> Result<Outcome, Problem>;
}

/// A problem located in a file: file, byte span, field, message and the file's text (for the
/// snippet). The `gantry` command renders it like a scenario diagnostic.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    /// The file as the user named it.
    pub file: String,
    /// Byte range of the offending text, when known.
    pub span: Option<Range<usize>>,
    /// Dotted path of the offending field, when known.
    pub field: Option<String>,
    /// What is wrong, with the value.
    pub message: String,
    /// A hint, when there is one.
    pub help: Option<String>,
    /// The file's text (empty when it could not be read).
    pub source: String,
}

impl Located {
    /// A problem with the file as a whole.
    pub fn file_level(file: &str, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            span: None,
            field: None,
            message: message.into(),
            help: None,
            source: String::new(),
        }
    }

    /// 1-based line and column of the span's start.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        let start = self.span.as_ref()?.start.min(self.source.len());
        let before = self.source.get(..start)?;
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |p| p + 1);
        Some((line, before[line_start..].chars().count() + 1))
    }
}

impl fmt::Display for Located {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_col() {
            Some((l, c)) => write!(f, "{}:{l}:{c}: {}", self.file, self.message)?,
            None => write!(f, "{}: {}", self.file, self.message)?,
        }
        if let Some(h) = &self.help {
            write!(f, "\nhelp: {h}")?;
        }
        Ok(())
    }
}

/// Everything that can stop a campaign command.
#[derive(Debug)]
pub enum CampaignError {
    /// A bad sweep file, base scenario or shard file (exit code 2); nothing was written.
    BadInput(Box<Located>),
    /// A bad option or environment variable (exit code 2); nothing was written.
    BadOption(String),
    /// Writing the outputs failed (exit code 1).
    Output(String),
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadInput(l) => write!(f, "{l}"),
            Self::BadOption(m) | Self::Output(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for CampaignError {}

impl From<Box<Located>> for CampaignError {
    fn from(l: Box<Located>) -> Self {
        Self::BadInput(l)
    }
}

impl From<Located> for CampaignError {
    fn from(l: Located) -> Self {
        Self::BadInput(Box::new(l))
    }
}

/// 64-bit FNV-1a, for identifying a sweep's inputs (not a security hash).
pub(crate) fn fnv1a(data: &[u8], mut h: u64) -> u64 {
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed, then
/// renamed over `path`, so a reader sees the old file or the complete new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp_name = format!(".{name}.tmp-{}", std::process::id());
    let tmp = match dir {
        Some(d) => d.join(tmp_name),
        None => Path::new(&tmp_name).to_path_buf(),
    };
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
