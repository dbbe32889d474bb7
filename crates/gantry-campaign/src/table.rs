//! The results table (a row per run: run index, every swept value, status, every metric) as
//! CSV, and the header that identifies a shard's file.
//!
//! The table is plain CSV with one header row; numbers are written in the shortest form that
//! reads back to the same `f64` (`NaN` where a metric is undefined, e.g. a steady-state window
//! a diverged run never reached), so the bytes depend only on the values. A shard file is the
//! same CSV preceded by `# key: value` lines ([`ShardHeader`]).

use crate::shard::Shard;

/// A results table, rows in run order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows as `(run index, cells)`, sorted by run index.
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// The table as CSV bytes (header row, then the rows).
    pub fn to_csv(&self) -> Result<Vec<u8>, String> {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        w.write_record(&self.columns).map_err(|e| e.to_string())?;
        for (_, r) in &self.rows {
            w.write_record(r).map_err(|e| e.to_string())?;
        }
        w.into_inner().map_err(|e| e.to_string())
    }
}

/// Marker on the first line of every shard file.
pub const SHARD_MAGIC: &str = "# gantry sweep shard";

/// What identifies a shard's file: the sweep (name, hash of the sweep file and its base
/// scenarios), the gantry version, the shard and its run counts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardHeader {
    /// The sweep's name.
    pub sweep: String,
    /// Hash of the sweep file and its base scenarios.
    pub sweep_hash: String,
    /// The gantry version that wrote the shard.
    pub version: String,
    /// Which shard.
    pub shard: Shard,
    /// Runs in this shard.
    pub runs: usize,
    /// Runs in the whole sweep.
    pub total_runs: usize,
}

impl ShardHeader {
    /// The header lines, each `# key: value\n`.
    pub fn render(&self) -> String {
        format!(
            "{SHARD_MAGIC}\n# sweep: {}\n# sweep_hash: {}\n# gantry_version: {}\n# shard: {}/{}\n\
             # split: run % count == index\n# runs: {}\n# total_runs: {}\n",
            self.sweep.replace('\n', " "),
            self.sweep_hash,
            self.version,
            self.shard.index,
            self.shard.count,
            self.runs,
            self.total_runs
        )
    }

    /// Splits a shard file into its header and the CSV that follows.
    pub fn parse(text: &str) -> Result<(Self, &str), String> {
        if !text.starts_with(SHARD_MAGIC) {
            return Err(format!(
                "not a gantry shard file (its first line is not \"{SHARD_MAGIC}\")"
            ));
        }
        let mut fields = std::collections::BTreeMap::new();
        let mut rest = text;
        while let Some(line_end) = rest.find('\n') {
            let line = &rest[..line_end];
            let Some(body) = line.strip_prefix("# ") else {
                break;
            };
            if let Some((k, v)) = body.split_once(": ") {
                fields.insert(k.to_string(), v.to_string());
            }
            rest = &rest[line_end + 1..];
        }
        let get = |k: &str| {
            fields
                .get(k)
                .cloned()
                .ok_or_else(|| format!("its header has no `{k}` line"))
        };
        let count_of = |k: &str| -> Result<usize, String> {
            let v = get(k)?;
            v.parse()
                .map_err(|_| format!("its header's `{k}: {v}` is not a number"))
        };
        let shard = get("shard")?;
        let parsed = shard
            .split_once('/')
            .and_then(|(i, n)| Some((i.parse().ok()?, n.parse().ok()?)));
        let Some((index, count)) = parsed else {
            return Err(format!("its header's `shard: {shard}` is not I/N"));
        };
        if count == 0 || index >= count {
            return Err(format!("its header's `shard: {shard}` is out of range"));
        }
        Ok((
            Self {
                sweep: get("sweep")?,
                sweep_hash: get("sweep_hash")?,
                version: get("gantry_version")?,
                shard: Shard { index, count },
                runs: count_of("runs")?,
                total_runs: count_of("total_runs")?,
            },
            rest,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trips_and_csv_quotes() {
        let h = ShardHeader {
            sweep: "s".into(),
            sweep_hash: "00ff".into(),
            version: "0.1.0".into(),
            shard: Shard { index: 2, count: 3 },
            runs: 7,
            total_runs: 20,
        };
        let t = Table {
            columns: vec!["run".into(), "base".into()],
            rows: vec![(0, vec!["0".into(), "a,b.toml".into()])],
        };
        let csv = String::from_utf8(t.to_csv().unwrap()).unwrap();
        assert_eq!(csv, "run,base\n0,\"a,b.toml\"\n");
        let text = format!("{}{csv}", h.render());
        let (back, rest) = ShardHeader::parse(&text).unwrap();
        assert_eq!(back, h);
        assert_eq!(rest, csv);
        assert!(ShardHeader::parse("run,base\n").is_err());
    }
}
