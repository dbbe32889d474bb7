//! Combining shard files into the campaign's table, byte-identical to the unsharded run.
//!
//! The set is refused (nothing is written) when a shard is missing, present twice, from another
//! sweep (different sweep hash or run count) or another gantry version, or when a file's rows
//! are not exactly the runs its header promises (a truncated or edited file).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::table::{ShardHeader, Table};
use crate::{CampaignError, Located};

fn refuse(file: &Path, message: String) -> CampaignError {
    CampaignError::BadInput(Box::new(Located::file_level(
        &file.display().to_string(),
        message,
    )))
}

/// Whether `name` looks like a shard file (`shard-IIII-of-NNNN.csv` or `.parquet`).
pub fn is_shard_name(name: &str) -> bool {
    name.strip_prefix("shard-")
        .and_then(|r| {
            r.strip_suffix(".csv")
                .or_else(|| r.strip_suffix(".parquet"))
        })
        .and_then(|r| r.split_once("-of-"))
        .is_some_and(|(i, n)| {
            !i.is_empty()
                && !n.is_empty()
                && i.bytes().all(|b| b.is_ascii_digit())
                && n.bytes().all(|b| b.is_ascii_digit())
        })
}

/// The shard files named by `inputs`: each folder's `shard-*-of-*.csv` files, and files given
/// directly, sorted by path.
pub fn shard_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, CampaignError> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|e| {
                CampaignError::BadOption(format!("cannot read folder {}: {e}", p.display()))
            })?;
            let mut here: Vec<PathBuf> = rd
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|f| {
                    f.file_name()
                        .is_some_and(|n| is_shard_name(&n.to_string_lossy()))
                })
                .collect();
            here.sort();
            // A shard written as both CSV and Parquet is read once, from its CSV.
            let csv: Vec<PathBuf> = here
                .iter()
                .filter(|f| f.extension().is_some_and(|e| e == "csv"))
                .cloned()
                .collect();
            here.retain(|f| {
                f.extension().is_some_and(|e| e == "csv") || !csv.contains(&f.with_extension("csv"))
            });
            files.extend(here);
        } else if p.is_file() {
            files.push(p.clone());
        } else {
            return Err(CampaignError::BadOption(format!(
                "{}: no such file or folder",
                p.display()
            )));
        }
    }
    if files.is_empty() {
        return Err(CampaignError::BadOption(format!(
            "no shard files (shard-*-of-*.csv or .parquet) in {}",
            inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(files)
}

/// A shard's header, columns and rows, from its CSV or its Parquet file.
type ShardRows = (ShardHeader, Vec<String>, Vec<Vec<String>>);

fn read_shard(f: &Path) -> Result<ShardRows, CampaignError> {
    if f.extension().is_some_and(|e| e == "parquet") {
        let (header, t) = crate::parquet::read_table(f).map_err(|m| refuse(f, m))?;
        let header = header.ok_or_else(|| {
            refuse(
                f,
                format!(
                    "not a gantry shard file (its metadata has no `{}` entry)",
                    crate::parquet::SHARD_KEY
                ),
            )
        })?;
        let (h, _) = ShardHeader::parse(&header).map_err(|m| refuse(f, m))?;
        return Ok((h, t.columns, t.rows.into_iter().map(|(_, r)| r).collect()));
    }
    let text =
        std::fs::read_to_string(f).map_err(|e| refuse(f, format!("cannot read shard: {e}")))?;
    let (h, csv_text) = ShardHeader::parse(&text).map_err(|m| refuse(f, m))?;
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(csv_text.as_bytes());
    let columns: Vec<String> = rd
        .headers()
        .map_err(|e| refuse(f, format!("its table is not CSV: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| refuse(f, format!("bad CSV row: {e}")))?;
        rows.push(rec.iter().map(str::to_string).collect());
    }
    Ok((h, columns, rows))
}

/// Merges the shards in `inputs` (folders or files) into one table and its header, checking
/// that they are exactly the shards of one sweep.
pub fn merge_dirs(inputs: &[PathBuf]) -> Result<(ShardHeader, Table), CampaignError> {
    let files = shard_files(inputs)?;
    let mut first: Option<(PathBuf, ShardHeader, Vec<String>)> = None;
    let mut seen: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut rows: Vec<(usize, Vec<String>)> = Vec::new();
    for f in &files {
        let (h, columns, records) = read_shard(f)?;
        if let Some((f0, h0, c0)) = &first {
            let foreign = |what: &str, a: &str, b: &str| {
                refuse(
                    f,
                    format!(
                        "shard {}/{} is from another {what} ({a}) than {} ({b}); it does not \
                         belong to this set",
                        h.shard.index,
                        h.shard.count,
                        f0.display(),
                    ),
                )
            };
            if h.sweep_hash != h0.sweep_hash {
                return Err(foreign("sweep: sweep_hash", &h.sweep_hash, &h0.sweep_hash));
            }
            if h.version != h0.version {
                return Err(foreign("gantry version", &h.version, &h0.version));
            }
            if h.shard.count != h0.shard.count {
                return Err(foreign(
                    "split: shard count",
                    &h.shard.count.to_string(),
                    &h0.shard.count.to_string(),
                ));
            }
            if h.total_runs != h0.total_runs || columns != *c0 {
                return Err(foreign(
                    "sweep: run count or columns",
                    &h.total_runs.to_string(),
                    &h0.total_runs.to_string(),
                ));
            }
        }
        if let Some(other) = seen.get(&h.shard.index) {
            return Err(refuse(
                f,
                format!(
                    "duplicate shard {}/{}: {} holds it too",
                    h.shard.index,
                    h.shard.count,
                    other.display()
                ),
            ));
        }
        let mut n = 0;
        for rec in records {
            let run: usize = rec
                .first()
                .and_then(|r| r.parse().ok())
                .ok_or_else(|| refuse(f, format!("row {} has no run index", n + 1)))?;
            if !h.shard.contains(run) || run >= h.total_runs {
                return Err(refuse(
                    f,
                    format!(
                        "run {run} does not belong to shard {}/{}",
                        h.shard.index, h.shard.count
                    ),
                ));
            }
            rows.push((run, rec));
            n += 1;
        }
        if n != h.runs || n != h.shard.len_of(h.total_runs) {
            return Err(refuse(
                f,
                format!(
                    "shard {}/{} holds {n} rows but should hold {} (truncated or edited?)",
                    h.shard.index,
                    h.shard.count,
                    h.shard.len_of(h.total_runs)
                ),
            ));
        }
        seen.insert(h.shard.index, f.clone());
        if first.is_none() {
            first = Some((f.clone(), h, columns));
        }
    }
    let (f0, h0, columns) = first.ok_or_else(|| CampaignError::BadOption("no shards".into()))?;
    let missing: Vec<String> = (0..h0.shard.count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}"))
        .collect();
    if !missing.is_empty() {
        let names: Vec<String> = missing
            .iter()
            .take(10)
            .map(|i| {
                crate::Shard {
                    index: i.parse().unwrap_or(0),
                    count: h0.shard.count,
                }
                .file_name()
            })
            .collect();
        return Err(refuse(
            &f0,
            format!(
                "incomplete set: {} of {} shards missing ({}{}); re-run them with --shard I/{}",
                missing.len(),
                h0.shard.count,
                names.join(", "),
                if missing.len() > 10 { ", …" } else { "" },
                h0.shard.count
            ),
        ));
    }
    rows.sort_by_key(|(i, _)| *i);
    let unique = rows.windows(2).all(|w| w[0].0 != w[1].0);
    if !unique || rows.len() != h0.total_runs {
        return Err(refuse(
            &f0,
            format!(
                "the shards hold {} rows for {} runs",
                rows.len(),
                h0.total_runs
            ),
        ));
    }
    Ok((h0, Table { columns, rows }))
}
