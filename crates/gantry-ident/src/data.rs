//! The identification data set and how it is read from a CSV log.
//!
//! A log needs five signals — time, the two encoder positions, the two motor forces — and may
//! give the end-effector offset. Which column holds which is a [`ColumnMap`]: by default the
//! names of gantry's own log (`gantry_sim::log::CSV_HEADER`, `docs/LOGS.md`: the *measured*
//! positions `x1_meas_m`, `x2_meas_m`, the *applied* forces `u1_n`, `u2_n`; logs of earlier
//! versions, without the unit suffixes, are read too), overridable for any other log with
//! `time=t,x1=pos1,...` (see [`ColumnMap::parse`]).

use std::path::Path;

use gantry_sim::LogTable;

use crate::error::IdentError;

/// The signals the identification reads, in the order of [`ColumnMap::SIGNALS`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnMap {
    /// Time, s. Default `t_s`.
    pub time: String,
    /// Encoder position of motor 1, m. Default `x1_meas_m`.
    pub x1: String,
    /// Encoder position of motor 2, m. Default `x2_meas_m`.
    pub x2: String,
    /// Force applied by motor 1, N. Default `u1_n`.
    pub u1: String,
    /// Force applied by motor 2, N. Default `u2_n`.
    pub u2: String,
    /// End-effector offset along the beam, m (positive toward motor 2). Default `h_m`; `None`
    /// (`h=none` in the mapping): the offset is the constant of the options.
    pub h: Option<String>,
}

impl Default for ColumnMap {
    fn default() -> Self {
        Self {
            time: "t_s".into(),
            x1: "x1_meas_m".into(),
            x2: "x2_meas_m".into(),
            u1: "u1_n".into(),
            u2: "u2_n".into(),
            h: Some("h_m".into()),
        }
    }
}

impl ColumnMap {
    /// The signal keys a mapping may name, with their units.
    pub const SIGNALS: [(&'static str, &'static str); 6] = [
        ("time", "s"),
        ("x1", "m"),
        ("x2", "m"),
        ("u1", "N"),
        ("u2", "N"),
        ("h", "m"),
    ];

    /// Parses `key=column,key=column,...` on top of the defaults. Keys are those of
    /// [`ColumnMap::SIGNALS`]; `h=none` means the log has no end-effector column. Errors name
    /// the bad entry.
    pub fn parse(spec: &str) -> Result<Self, IdentError> {
        let mut m = Self::default();
        for entry in spec.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let Some((key, col)) = entry.split_once('=') else {
                return Err(IdentError::option(
                    "--columns",
                    entry,
                    "each entry must be key=column, e.g. time=t,x1=pos1",
                ));
            };
            let (key, col) = (key.trim(), col.trim().to_string());
            if col.is_empty() {
                return Err(IdentError::option(
                    "--columns",
                    entry,
                    "the column name is empty",
                ));
            }
            match key {
                "time" => m.time = col,
                "x1" => m.x1 = col,
                "x2" => m.x2 = col,
                "u1" => m.u1 = col,
                "u2" => m.u2 = col,
                "h" => m.h = (col != "none").then_some(col),
                _ => {
                    return Err(IdentError::option(
                        "--columns",
                        entry,
                        format!("unknown key `{key}`: expected time, x1, x2, u1, u2 or h"),
                    ))
                }
            }
        }
        Ok(m)
    }

    fn required(&self) -> [(&'static str, &str); 5] {
        [
            ("time", &self.time),
            ("x1", &self.x1),
            ("x2", &self.x2),
            ("u1", &self.u1),
            ("u2", &self.u2),
        ]
    }
}

/// gantry's log columns the identification reads by default, with the unit-less names of
/// logs written by earlier versions (`docs/LOGS.md`): either name finds the column.
pub const LEGACY_NAMES: [(&str, &str); 6] = [
    ("t_s", "t"),
    ("x1_meas_m", "x1_meas"),
    ("x2_meas_m", "x2_meas"),
    ("u1_n", "u1"),
    ("u2_n", "u2"),
    ("h_m", "h"),
];

/// The other name of one of gantry's own columns (new ↔ legacy), if it is one.
fn alias(col: &str) -> Option<&'static str> {
    LEGACY_NAMES.iter().find_map(|&(new, old)| {
        if col == new {
            Some(old)
        } else if col == old {
            Some(new)
        } else {
            None
        }
    })
}

/// Smallest number of samples a log must have.
pub const MIN_SAMPLES: usize = 200;

/// Largest relative deviation of one time step from the median step.
pub const MAX_STEP_JITTER: f64 = 0.05;

/// A validated identification data set: uniformly sampled, finite, time increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The source as the user named it (for messages).
    pub source: String,
    /// Sample period (median time step), s.
    pub ts_s: f64,
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Encoder position of motor 1, m.
    pub x1_m: Vec<f64>,
    /// Encoder position of motor 2, m.
    pub x2_m: Vec<f64>,
    /// Force of motor 1, N.
    pub u1_n: Vec<f64>,
    /// Force of motor 2, N.
    pub u2_n: Vec<f64>,
    /// End-effector offset, m, when logged.
    pub h_m: Option<Vec<f64>>,
    /// Column names the signals came from (for messages).
    pub columns: ColumnMap,
    /// Source line of each sample (1-based; CSV lines count the header).
    pub lines: Vec<u64>,
}

impl Dataset {
    /// A data set from columns of equal length; `lines[i]` is sample `i`'s line for messages
    /// (`None`: `i + 1`). Checks everything [`read_csv`] checks.
    #[allow(clippy::too_many_arguments)]
    pub fn from_columns(
        source: &str,
        columns: ColumnMap,
        t_s: Vec<f64>,
        x1_m: Vec<f64>,
        x2_m: Vec<f64>,
        u1_n: Vec<f64>,
        u2_n: Vec<f64>,
        h_m: Option<Vec<f64>>,
        lines: Option<Vec<u64>>,
    ) -> Result<Self, IdentError> {
        let n = t_s.len();
        let lines = lines.unwrap_or_else(|| (1..=n as u64).collect());
        let lens = [
            x1_m.len(),
            x2_m.len(),
            u1_n.len(),
            u2_n.len(),
            h_m.as_ref().map_or(n, Vec::len),
            lines.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(IdentError::log(
                source,
                0,
                "",
                "",
                format!("columns of unequal length: time has {n} samples, others {lens:?}"),
            ));
        }
        let d = Self {
            source: source.to_string(),
            ts_s: 0.0,
            t_s,
            x1_m,
            x2_m,
            u1_n,
            u2_n,
            h_m,
            columns,
            lines,
        };
        d.check()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Sample rate `1/Ts`, Hz.
    pub fn fs_hz(&self) -> f64 {
        1.0 / self.ts_s
    }

    fn err(&self, i: usize, column: &str, value: f64, reason: impl Into<String>) -> IdentError {
        let line = self.lines.get(i).copied().unwrap_or(0);
        IdentError::log(&self.source, line, column, value.to_string(), reason)
    }

    fn check(mut self) -> Result<Self, IdentError> {
        let n = self.len();
        let c = self.columns.clone();
        let mut cols: Vec<(&str, &Vec<f64>)> = vec![
            (&c.time, &self.t_s),
            (&c.x1, &self.x1_m),
            (&c.x2, &self.x2_m),
            (&c.u1, &self.u1_n),
            (&c.u2, &self.u2_n),
        ];
        if let (Some(name), Some(h)) = (&c.h, &self.h_m) {
            cols.push((name, h));
        }
        for (name, v) in &cols {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(self.err(i, name, v[i], "must be a finite number"));
            }
        }
        if n < MIN_SAMPLES {
            return Err(IdentError::log(
                &self.source,
                0,
                "",
                "",
                format!(
                    "too short: {n} samples, at least {MIN_SAMPLES} are needed (and several \
                     seconds of excitation for a useful estimate)"
                ),
            ));
        }
        for i in 1..n {
            if self.t_s[i] <= self.t_s[i - 1] {
                return Err(self.err(
                    i,
                    &c.time,
                    self.t_s[i],
                    format!(
                        "time must increase strictly: the previous sample (line {}) has {}",
                        self.lines[i - 1],
                        self.t_s[i - 1]
                    ),
                ));
            }
        }
        let mut steps: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        let ts = steps[steps.len() / 2];
        for i in 1..n {
            let dt = self.t_s[i] - self.t_s[i - 1];
            if (dt - ts).abs() > MAX_STEP_JITTER * ts {
                return Err(self.err(
                    i,
                    &c.time,
                    self.t_s[i],
                    format!(
                        "uneven sampling: step {dt} s from the previous sample, the median step \
                         is {ts} s (more than {} % apart); resample the log uniformly",
                        MAX_STEP_JITTER * 100.0
                    ),
                ));
            }
        }
        self.ts_s = ts;
        for (name, v, min_range, unit) in [
            (&c.u1, &self.u1_n, 1e-6, "N"),
            (&c.u2, &self.u2_n, 1e-6, "N"),
            (&c.x1, &self.x1_m, 1e-5, "m"),
            (&c.x2, &self.x2_m, 1e-5, "m"),
        ] {
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            if hi - lo < min_range {
                return Err(IdentError::log(
                    &self.source,
                    0,
                    name,
                    "",
                    format!(
                        "no excitation: the signal spans only {} {unit} (from {lo} to {hi}); \
                         the stage must move under varying forces (see scenarios/identification/)",
                        hi - lo
                    ),
                ));
            }
        }
        Ok(self)
    }
}

/// The unit suffixes a column of each signal may carry (`t_s`, `x1_meas_m`, `u1_n`): gantry's
/// logs name their units, older ones do not, and either must match the same mapping.
pub fn unit_suffixes(key: &str) -> &'static [&'static str] {
    match key {
        "time" => &["_s"],
        "x1" | "x2" | "h" => &["_m"],
        "u1" | "u2" => &["_n", "_N"],
        _ => &[],
    }
}

/// `name` without the signal's unit suffix, when it carries one.
fn strip_unit<'a>(key: &str, name: &'a str) -> &'a str {
    unit_suffixes(key)
        .iter()
        .find_map(|u| name.strip_suffix(u).filter(|b| !b.is_empty()))
        .unwrap_or(name)
}

/// The header index of signal `key` mapped to `col`: the exact name first, else the one header
/// whose name equals `col` once the signal's unit suffix is stripped from both (`x1_meas`
/// matches `x1_meas_m` and the other way round). Two such headers are an error, not a guess.
fn find_column(
    source: &str,
    headers: &[String],
    key: &str,
    col: &str,
) -> Result<Option<usize>, IdentError> {
    if let Some(i) = headers.iter().position(|h| h == col) {
        return Ok(Some(i));
    }
    let base = strip_unit(key, col);
    let hits: Vec<usize> = headers
        .iter()
        .enumerate()
        .filter(|(_, h)| strip_unit(key, h) == base)
        .map(|(i, _)| i)
        .collect();
    match hits.as_slice() {
        [] => Ok(None),
        [i] => Ok(Some(*i)),
        _ => Err(IdentError::log(
            source,
            1,
            col,
            "",
            format!(
                "ambiguous column for `{key}`: {} all match once their unit suffix is \
                 stripped; name one with --columns {key}=NAME",
                hits.iter()
                    .map(|&i| format!("`{}`", &headers[i]))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// The header indices of the mapped signals (time, x1, x2, u1, u2, then h when mapped), each
/// with its name as the file has it.
fn locate_columns(
    source: &str,
    headers: &[String],
    map: &ColumnMap,
) -> Result<Vec<(usize, String)>, IdentError> {
    let find = |key: &str, col: &str| -> Result<usize, IdentError> {
        let found = match find_column(source, headers, key, col)? {
            Some(i) => Some(i),
            None => alias(col).and_then(|a| headers.iter().position(|h| h == a)),
        };
        found.ok_or_else(|| {
            let have: Vec<&str> = headers.iter().take(12).map(String::as_str).collect();
            IdentError::log(
                source,
                1,
                col,
                "",
                format!(
                    "missing column for `{key}` (the header has {}{}); map it with \
                     --columns {key}=NAME",
                    have.join(", "),
                    if headers.len() > 12 { ", ..." } else { "" }
                ),
            )
        })
    };
    let mut idx = Vec::with_capacity(6);
    for (key, col) in map.required() {
        let j = find(key, col)?;
        idx.push((j, headers[j].clone()));
    }
    if let Some(h) = &map.h {
        let j = find("h", h)?;
        idx.push((j, headers[j].clone()));
    }
    Ok(idx)
}

/// The mapping with the names as the file has them (a legacy log's `x1_meas` rather than
/// `x1_meas_m`), so that messages name the column the user sees.
fn found_map(idx: &[(usize, String)], map: &ColumnMap) -> ColumnMap {
    let found = |i: usize| idx[i].1.clone();
    ColumnMap {
        time: found(0),
        x1: found(1),
        x2: found(2),
        u1: found(3),
        u2: found(4),
        h: map.h.as_ref().map(|_| found(5)),
    }
}

/// The data set of a log read by [`gantry_sim::read_log`] (CSV or Parquet), with the same
/// column matching as [`read_csv`]; messages give 1-based row numbers as lines.
pub fn from_table(table: &LogTable, map: &ColumnMap) -> Result<Dataset, IdentError> {
    let source = table.source.display().to_string();
    let idx = locate_columns(&source, &table.names, map)?;
    let found = found_map(&idx, map);
    let col = |i: usize| table.columns[idx[i].0].clone();
    let h = found.h.as_ref().map(|_| col(5));
    Dataset::from_columns(
        &source,
        found,
        col(0),
        col(1),
        col(2),
        col(3),
        col(4),
        h,
        None,
    )
}

/// Reads a log with the given column mapping: a `.parquet` file through
/// [`gantry_sim::read_log`], anything else as CSV (header row, `#` comment lines allowed).
/// Column names match with or without their unit suffix ([`unit_suffixes`]).
pub fn read_csv_path(path: impl AsRef<Path>, map: &ColumnMap) -> Result<Dataset, IdentError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let parquet = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"));
    if parquet {
        let table = gantry_sim::read_log(path).map_err(|e| {
            IdentError::log(
                &name,
                e.row.unwrap_or(0),
                e.column.as_deref().unwrap_or(""),
                "",
                e.reason,
            )
        })?;
        return from_table(&table, map);
    }
    let file = std::fs::File::open(path)
        .map_err(|e| IdentError::log(&name, 0, "", "", format!("cannot open the log: {e}")))?;
    read_csv(std::io::BufReader::new(file), &name, map)
}

/// Like [`read_csv_path`] from any reader; `source` names it in messages.
pub fn read_csv(
    rdr: impl std::io::Read,
    source: &str,
    map: &ColumnMap,
) -> Result<Dataset, IdentError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(rdr);
    let headers: Vec<String> = r
        .headers()
        .map_err(|e| IdentError::log(source, 1, "", "", format!("cannot read the header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let idx = locate_columns(source, &headers, map)?;
    let map = found_map(&idx, map);
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); idx.len()];
    let mut lines = Vec::new();
    let mut rec = csv::StringRecord::new();
    loop {
        match r.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
                return Err(IdentError::log(
                    source,
                    line,
                    "",
                    "",
                    format!("malformed CSV: {e}"),
                ));
            }
        }
        let line = rec.position().map_or(0, |p| p.line());
        for ((j, name), col) in idx.iter().zip(cols.iter_mut()) {
            let text = rec.get(*j).unwrap_or("");
            let v: f64 = text.parse().map_err(|_| {
                IdentError::log(source, line, name, format!("{text:?}"), "not a number")
            })?;
            col.push(v);
        }
        lines.push(line);
    }
    let h = if map.h.is_some() { cols.pop() } else { None };
    let mut it = cols.into_iter();
    let mut next = || it.next().unwrap_or_default();
    let (t, x1, x2, u1, u2) = (next(), next(), next(), next(), next());
    Dataset::from_columns(source, map.clone(), t, x1, x2, u1, u2, h, Some(lines))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(rows: usize, f: impl Fn(usize) -> String) -> String {
        let mut s = String::from("t,x1_meas,x2_meas,u1,u2,h\n");
        for k in 0..rows {
            s.push_str(&f(k));
            s.push('\n');
        }
        s
    }

    fn good(k: usize) -> String {
        let t = k as f64 * 1e-3;
        let x = (10.0 * t).sin() * 0.01;
        format!("{t},{x},{x},{},{},0.1", 10.0 * x, -5.0 * x)
    }

    fn msg(src: &str) -> String {
        read_csv(src.as_bytes(), "log.csv", &ColumnMap::default())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_parquet_log_reads_as_its_csv_twin() {
        use gantry_sim::parquet_sink::{double_schema, write_double_row_group, writer_properties};
        let text = log(300, good);
        let csv = read_csv(text.as_bytes(), "log.csv", &ColumnMap::default()).unwrap();
        // The same table as a Parquet log with the unit-named columns (in two row groups).
        let table =
            gantry_sim::logfile::read_csv_from(text.as_bytes(), Path::new("l.csv")).unwrap();
        let names = ["t_s", "x1_meas_m", "x2_meas_m", "u1_n", "u2_n", "h_m"];
        let props = std::sync::Arc::new(writer_properties(Vec::new()).unwrap());
        let mut w = parquet::file::writer::SerializedFileWriter::new(
            Vec::new(),
            double_schema("t", &names).unwrap(),
            props,
        )
        .unwrap();
        for rows in [0..100, 100..300] {
            let part: Vec<Vec<f64>> = table
                .columns
                .iter()
                .map(|c| c[rows.clone()].to_vec())
                .collect();
            write_double_row_group(&mut w, &part).unwrap();
        }
        let bytes = w.into_inner().unwrap();
        let path =
            std::env::temp_dir().join(format!("gantry-ident-{}.parquet", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        let pq = read_csv_path(&path, &ColumnMap::default());
        std::fs::write(&path, b"not parquet").unwrap();
        let bad = read_csv_path(&path, &ColumnMap::default())
            .unwrap_err()
            .to_string();
        let _ = std::fs::remove_file(&path);
        let pq = pq.unwrap();
        assert_eq!(
            (&pq.t_s, &pq.x1_m, &pq.x2_m),
            (&csv.t_s, &csv.x1_m, &csv.x2_m)
        );
        assert_eq!(
            (&pq.u1_n, &pq.u2_n, &pq.h_m),
            (&csv.u1_n, &csv.u2_n, &csv.h_m)
        );
        assert_eq!(pq.ts_s, csv.ts_s);
        assert_eq!(pq.columns.x1, "x1_meas_m");
        assert!(bad.contains("not a readable Parquet file"), "{bad}");
    }

    #[test]
    fn reads_a_good_log() {
        let d = read_csv(log(300, good).as_bytes(), "log.csv", &ColumnMap::default()).unwrap();
        assert_eq!(d.len(), 300);
        assert!((d.ts_s - 1e-3).abs() < 1e-12);
        assert_eq!(d.lines[0], 2);
        assert!(d.h_m.is_some());
    }

    #[test]
    fn mapping_renames_and_drops_h() {
        let m = ColumnMap::parse("time=time_s, x1=enc1 ,h=none").unwrap();
        assert_eq!(m.time, "time_s");
        assert_eq!(m.x1, "enc1");
        assert_eq!(m.x2, "x2_meas_m");
        assert_eq!(m.h, None);
        let e = ColumnMap::parse("speed=v").unwrap_err().to_string();
        assert!(e.contains("unknown key `speed`"), "{e}");
        let e = ColumnMap::parse("x1").unwrap_err().to_string();
        assert!(e.contains("key=column"), "{e}");
    }

    /// Logs whose columns carry their units (`t_s`, `x1_meas_m`, `u1_n`, as the Parquet/CSV
    /// logs of the `stream` work name them) read with the default mapping, and a mapping with
    /// unit-suffixed names reads an old log.
    #[test]
    fn unit_suffixed_column_names_match() {
        let new = log(300, good).replacen(
            "t,x1_meas,x2_meas,u1,u2,h",
            "t_s,x1_meas_m,x2_meas_m,u1_n,u2_N,h_m",
            1,
        );
        let d = read_csv(new.as_bytes(), "log.csv", &ColumnMap::default()).unwrap();
        let old = read_csv(log(300, good).as_bytes(), "log.csv", &ColumnMap::default()).unwrap();
        assert_eq!(d.x2_m, old.x2_m);
        assert_eq!(d.u2_n, old.u2_n);
        assert_eq!(d.h_m, old.h_m);
        let m = ColumnMap::parse("x1=x1_meas_m,u1=u1_n").unwrap();
        let d = read_csv(log(300, good).as_bytes(), "log.csv", &m).unwrap();
        assert_eq!(d.x1_m, old.x1_m);
        // The unit of another signal is not stripped: `u1_m` is not a force.
        let wrong = log(300, good).replacen("u1,", "u1_m,", 1);
        let e = msg(&wrong);
        assert!(e.contains("missing column for `u1`"), "{e}");
        // Two candidates are an error naming both, not a guess.
        // (The default name `u1_n` matches exactly, so ask for the bare `u1`.)
        let two = log(300, good).replacen("u1,u2,", "u1_n,u1_N,", 1);
        let m = ColumnMap::parse("u1=u1,u2=u1_N").unwrap();
        let e = read_csv(two.as_bytes(), "log.csv", &m)
            .unwrap_err()
            .to_string();
        assert!(e.contains("ambiguous column for `u1`"), "{e}");
    }

    #[test]
    fn bad_logs_are_located() {
        let no_col = log(300, good).replacen("x2_meas", "x2_enc", 1);
        let e = msg(&no_col);
        assert!(
            e.starts_with("log.csv:1: column `x2_meas_m`: missing column for `x2`"),
            "{e}"
        );

        let nan = log(300, |k| {
            if k == 7 {
                "0.007,NaN,0,1,1,0.1".into()
            } else {
                good(k)
            }
        });
        let e = msg(&nan);
        assert!(
            e.starts_with("log.csv:9: column `x1_meas` = NaN: must be a finite"),
            "{e}"
        );

        let text = log(300, |k| {
            if k == 7 {
                "0.007,abc,0,1,1,0.1".into()
            } else {
                good(k)
            }
        });
        assert!(msg(&text).starts_with("log.csv:9: column `x1_meas` = \"abc\": not a number"));

        let back = log(300, |k| if k == 50 { good(10) } else { good(k) });
        let e = msg(&back);
        assert!(
            e.starts_with("log.csv:52: column `t` = 0.01: time must increase"),
            "{e}"
        );

        let e = msg(&log(100, good));
        assert!(e.contains("too short: 100 samples"), "{e}");

        let still = log(300, |k| format!("{},0.5,0.5,3,3,0.1", k as f64 * 1e-3));
        let e = msg(&still);
        assert!(
            e.contains("column `u1`") && e.contains("no excitation"),
            "{e}"
        );
    }
}
