//! Running a campaign (or one shard of it) in parallel, keeping only each run's metrics, and
//! writing its table.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::shard::Shard;
use crate::sweep::Sweep;
use crate::table::{ShardHeader, Table, SHARD_MAGIC};
use crate::{write_atomic, CampaignError, Engine, Located, Outcome, VERSION};

/// How to run a campaign.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// The slice to run; `None` runs everything and writes `results.csv`.
    pub shard: Option<Shard>,
    /// Worker threads (≥ 1).
    pub jobs: usize,
    /// Show a progress bar with ETA on stderr (it is hidden anyway when stderr is not a
    /// terminal).
    pub progress: bool,
}

/// Name of the table an unsharded campaign (and `gantry merge` by default) writes.
pub const RESULTS_FILE: &str = "results.csv";

/// The same table as Parquet, written beside [`RESULTS_FILE`] ([`crate::parquet`]).
pub const RESULTS_PARQUET: &str = "results.parquet";

/// Where the Parquet copy of the CSV table `csv` goes: the same name with `.parquet`.
pub fn parquet_beside(csv: &Path) -> PathBuf {
    csv.with_extension("parquet")
}

/// Refuses to overwrite a file at `path` that is not a Parquet table gantry wrote.
pub fn check_parquet_output(path: &Path) -> Result<(), CampaignError> {
    if std::fs::symlink_metadata(path).is_ok()
        && !std::fs::read(path).is_ok_and(|b| crate::parquet::is_ours(&b))
    {
        return Err(CampaignError::BadOption(format!(
            "{} exists and is not a table gantry wrote; move it away or choose another --out",
            path.display()
        )));
    }
    Ok(())
}

/// Writes `table` as Parquet to `path` atomically.
pub fn write_parquet(path: &Path, table: &Table) -> Result<(), CampaignError> {
    let out = |e: String| CampaignError::Output(e);
    let bytes = crate::parquet::to_parquet(table).map_err(out)?;
    write_atomic(path, &bytes).map_err(|e| out(format!("cannot write {}: {e}", path.display())))
}

/// Columns after the value columns: status and time of divergence.
pub const STATUS_COLUMNS: [&str; 2] = ["status", "diverged_at_s"];

/// The table's columns for `sweep` run by `engine`.
pub fn columns(sweep: &Sweep, engine: &dyn Engine) -> Vec<String> {
    let mut c = sweep.value_columns();
    c.extend(STATUS_COLUMNS.iter().map(|s| s.to_string()));
    c.extend(engine.metric_columns());
    c
}

fn row_cells(sweep: &Sweep, index: usize, o: &Outcome) -> Vec<String> {
    let mut c = sweep.value_cells(&sweep.point(index));
    c.push(o.status.as_str().into());
    c.push(o.diverged_at_s.map(|t| format!("{t}")).unwrap_or_default());
    c.extend(o.metrics.iter().map(|x| format!("{x}")));
    c
}

/// Runs the runs of `opt.shard` (all when `None`) and returns their table, rows in run order.
/// Every run's scenario is checked first ([`Sweep::check_all`]), so bad input stops the
/// campaign before anything runs. A run that diverges is a row with status `diverged`.
pub fn run_campaign(
    sweep: &Sweep,
    engine: &dyn Engine,
    opt: &RunOptions,
) -> Result<Table, CampaignError> {
    sweep.check_all(engine)?;
    let shard = opt.shard.unwrap_or(Shard::ALL);
    let total = sweep.run_count();
    let indices: Vec<usize> = (0..total).filter(|&i| shard.contains(i)).collect();
    let pb = if opt.progress && std::io::stderr().is_terminal() {
        let pb =
            ProgressBar::with_draw_target(Some(indices.len() as u64), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:32} {pos}/{len} runs, ETA {eta} {msg}",
        ) {
            pb.set_style(style);
        }
        pb
    } else {
        ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opt.jobs)
        .build()
        .map_err(|e| CampaignError::Output(format!("cannot start worker threads: {e}")))?;
    let failed = AtomicBool::new(false);
    let rows: Result<Vec<(usize, Vec<String>)>, CampaignError> = pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                if failed.load(Ordering::Relaxed) {
                    return Err(CampaignError::Output("stopped".into()));
                }
                let outcome = sweep.engine_run(engine, &sweep.point(i))?;
                pb.inc(1);
                Ok((i, row_cells(sweep, i, &outcome)))
            })
            .collect::<Result<Vec<_>, CampaignError>>()
            .inspect_err(|_| failed.store(true, Ordering::Relaxed))
    });
    pb.finish_and_clear();
    Ok(Table {
        columns: columns(sweep, engine),
        rows: rows?,
    })
}

/// Where a campaign's output goes in `dir`: `results.csv`, or the shard's file.
pub fn output_path(dir: &Path, shard: Option<Shard>) -> PathBuf {
    match shard {
        None => dir.join(RESULTS_FILE),
        Some(s) => dir.join(s.file_name()),
    }
}

/// Refuses to write where something gantry did not write is in the way: `dir` must be a folder
/// (or not exist), and an existing results or shard file must be one gantry wrote. Call before
/// running, so bad input writes nothing.
pub fn check_output(dir: &Path, shard: Option<Shard>) -> Result<(), CampaignError> {
    let refuse = |m: String| CampaignError::BadOption(m);
    if dir.exists() && !dir.is_dir() {
        return Err(refuse(format!(
            "--out {}: exists and is not a folder",
            dir.display()
        )));
    }
    let path = output_path(dir, shard);
    if let Ok(meta) = std::fs::symlink_metadata(&path) {
        let ours = meta.is_file()
            && std::fs::read(&path).is_ok_and(|b| match shard {
                None => b.starts_with(b"run,"),
                Some(_) => b.starts_with(SHARD_MAGIC.as_bytes()),
            });
        if !ours {
            return Err(refuse(format!(
                "{} exists and is not a table gantry wrote; move it away or choose another --out",
                path.display()
            )));
        }
    }
    check_parquet_output(&parquet_beside(&path))?;
    Ok(())
}

/// Writes the table of `shard` (or the whole campaign) into `dir` atomically and returns the
/// file written. A shard file starts with its [`ShardHeader`], and its rows are also written as
/// `shard-IIII-of-NNNN.parquet` (the header in its metadata); the whole campaign's table is
/// also written as [`RESULTS_PARQUET`] (the Parquet first, so that the CSV marks a complete
/// output).
pub fn write_output(
    dir: &Path,
    sweep: &Sweep,
    shard: Option<Shard>,
    table: &Table,
) -> Result<PathBuf, CampaignError> {
    let out = |e: String| CampaignError::Output(e);
    std::fs::create_dir_all(dir)
        .map_err(|e| out(format!("cannot create {}: {e}", dir.display())))?;
    let csv = table.to_csv().map_err(out)?;
    let path = output_path(dir, shard);
    let bytes = match shard {
        None => {
            write_parquet(&parquet_beside(&path), table)?;
            csv
        }
        Some(s) => {
            let header = ShardHeader {
                sweep: sweep.name.clone(),
                sweep_hash: sweep.hash.clone(),
                version: VERSION.into(),
                shard: s,
                runs: table.rows.len(),
                total_runs: sweep.run_count(),
            }
            .render();
            let pq = crate::parquet::shard_to_parquet(table, &header).map_err(out)?;
            let pq_path = dir.join(s.parquet_name());
            write_atomic(&pq_path, &pq)
                .map_err(|e| out(format!("cannot write {}: {e}", pq_path.display())))?;
            let mut b = header.into_bytes();
            b.extend_from_slice(&csv);
            b
        }
    };
    write_atomic(&path, &bytes)
        .map_err(|e| out(format!("cannot write {}: {e}", path.display())))?;
    Ok(path)
}

/// Summary of a table: `(runs, ok, diverged, error)`.
pub fn summary(t: &Table) -> (usize, usize, usize, usize) {
    let col = t.columns.iter().position(|c| c == "status");
    let count = |s: &str| {
        col.map_or(0, |c| {
            t.rows
                .iter()
                .filter(|(_, r)| r.get(c).is_some_and(|x| x == s))
                .count()
        })
    };
    (t.rows.len(), count("ok"), count("diverged"), count("error"))
}

/// Boxes a located error (helper for callers).
pub fn bad(l: Box<Located>) -> CampaignError {
    CampaignError::BadInput(l)
}
