//! Reading a log back: one reader for gantry's own logs (CSV, and Parquet with the `parquet`
//! feature) and any numeric CSV with a header, shared by every tool that reads logs
//! (`gantry identify`, `gantry plot`, the tests).
//!
//! Every value is read as an `f64` (`NaN`, `inf`, `-inf` included; an empty CSV field is NaN,
//! as pandas writes it); errors name the file and, where they can, the row and the column.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::log::{column_index, COLUMNS};

/// One log read back: column names (as in the file), their units (from the name suffix or the
/// Parquet metadata; "" if none), and the values, column-major.
#[derive(Clone, Debug, PartialEq)]
pub struct LogTable {
    /// The file it was read from.
    pub source: PathBuf,
    /// Column names, as in the file.
    pub names: Vec<String>,
    /// Unit of each column (`"m"`, `"N·s/m"`), `""` when unknown.
    pub units: Vec<String>,
    /// The values, one `Vec` per column, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// The controller that wrote the log, as the file itself says (`Controller::name`, e.g.
    /// `"ARSCR"`, `"master-slave"`: a Parquet log's `gantry.controller` metadata); `None` for
    /// CSV, which carries no metadata.
    pub controller: Option<String>,
}

impl LogTable {
    /// The column by its current unit-named name (`x1_m`) or its legacy name (`x1`).
    ///
    /// An exact match wins; otherwise, for one of gantry's columns ([`COLUMNS`]), the other
    /// name of the same column is tried, so legacy logs and new logs answer the same names.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.index(name).map(|j| self.columns[j].as_slice())
    }

    /// Index of the column [`LogTable::column`] would return.
    pub fn index(&self, name: &str) -> Option<usize> {
        if let Some(j) = self.names.iter().position(|n| n == name) {
            return Some(j);
        }
        let c = &COLUMNS[column_index(name)?];
        self.names.iter().position(|n| n == c.name || n == c.legacy)
    }

    /// The unit of the column [`LogTable::column`] would return.
    pub fn unit(&self, name: &str) -> Option<&str> {
        self.index(name).map(|j| self.units[j].as_str())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True when the log has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A log could not be read: the file, and where it can, the row (1-based line of a CSV file,
/// 1-based row of a Parquet file) and the column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogReadError {
    /// The file.
    pub file: PathBuf,
    /// CSV: 1-based line number (the header is line 1). Parquet: 1-based row. `None`: the file
    /// as a whole.
    pub row: Option<u64>,
    /// The column's name, when the problem is in one column.
    pub column: Option<String>,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for LogReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(r) = self.row {
            write!(f, ":{r}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ": column `{c}`")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for LogReadError {}

impl LogReadError {
    /// An error about `file` as a whole.
    pub fn file(file: &Path, reason: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            row: None,
            column: None,
            reason: reason.into(),
        }
    }

    /// An error at `row` (1-based) of `column`.
    pub fn at(
        file: &Path,
        row: Option<u64>,
        column: Option<&str>,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_path_buf(),
            row,
            column: column.map(str::to_string),
            reason: reason.into(),
        }
    }
}

/// Unit-name suffixes of gantry's column names (`docs/LOGS.md`), longest match first.
pub const UNIT_SUFFIXES: [(&str, &str); 11] = [
    ("_nmprad", "N·m/rad"),
    ("_per_s", "1/s"),
    ("_nspm", "N·s/m"),
    ("_mps", "m/s"),
    ("_rad", "rad"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_n", "N"),
    ("_j", "J"),
    ("_w", "W"),
];

/// The unit a column name's suffix says (`x1_m` → `m`, `lambda_per_s` → `1/s`), `""` if none.
pub fn unit_of_name(name: &str) -> &'static str {
    // Our own columns first: a legacy name such as `e_s` (a length) ends like a time.
    if let Some(i) = column_index(name) {
        return COLUMNS[i].unit;
    }
    UNIT_SUFFIXES
        .iter()
        .find(|(suffix, _)| name.len() > suffix.len() && name.ends_with(suffix))
        .map_or("", |&(_, unit)| unit)
}

/// Reads one of our logs (or any numeric CSV with a header): `.csv`, or `.parquet` with the
/// `parquet` feature; the error names the file, and the row/column where it can.
pub fn read_log(path: &Path) -> Result<LogTable, LogReadError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("parquet") | Some("pq") => read_parquet(path),
        _ => read_csv_log(path),
    }
}

#[cfg(feature = "parquet")]
fn read_parquet(path: &Path) -> Result<LogTable, LogReadError> {
    crate::parquet_sink::read_parquet_log(path)
}

#[cfg(not(feature = "parquet"))]
fn read_parquet(path: &Path) -> Result<LogTable, LogReadError> {
    Err(LogReadError::file(
        path,
        "this build reads no Parquet (gantry-sim built without its `parquet` feature)",
    ))
}

/// Reads a CSV log (header line, then one row of numbers per line; `#` lines are comments)
/// from a file.
pub fn read_csv_log(path: &Path) -> Result<LogTable, LogReadError> {
    let file = std::fs::File::open(path)
        .map_err(|e| LogReadError::file(path, format!("cannot open: {e}")))?;
    read_csv_from(std::io::BufReader::new(file), path)
}

/// Like [`read_csv_log`] from any reader; `source` names it in messages.
pub fn read_csv_from<R: std::io::Read>(reader: R, source: &Path) -> Result<LogTable, LogReadError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(reader);
    let headers = r.headers().map_err(|e| csv_error(source, &e))?.clone();
    if headers.is_empty() || headers.iter().all(str::is_empty) {
        return Err(LogReadError::at(source, Some(1), None, "no header line"));
    }
    let names: Vec<String> = headers.iter().map(str::to_string).collect();
    for (j, n) in names.iter().enumerate() {
        if n.is_empty() {
            return Err(LogReadError::at(
                source,
                Some(1),
                None,
                format!("column {} has an empty name", j + 1),
            ));
        }
        if names[..j].contains(n) {
            return Err(LogReadError::at(
                source,
                Some(1),
                Some(n),
                "the name appears twice in the header",
            ));
        }
    }
    let units = names.iter().map(|n| unit_of_name(n).to_string()).collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut rec = csv::StringRecord::new();
    loop {
        match r.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(source, &e)),
        }
        let line = rec.position().map_or(0, csv::Position::line);
        for (j, field) in rec.iter().enumerate() {
            let v = if field.is_empty() {
                f64::NAN
            } else {
                field.parse::<f64>().map_err(|_| {
                    LogReadError::at(
                        source,
                        Some(line),
                        Some(&names[j]),
                        format!("{field:?} is not a number"),
                    )
                })?
            };
            columns[j].push(v);
        }
    }
    Ok(LogTable {
        controller: None,
        source: source.to_path_buf(),
        names,
        units,
        columns,
    })
}

fn csv_error(source: &Path, e: &csv::Error) -> LogReadError {
    let line = e.position().map(csv::Position::line);
    let reason = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields, the header has {expected_len}"),
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_string(),
        csv::ErrorKind::Io(io) => format!("cannot read: {io}"),
        _ => e.to_string(),
    };
    LogReadError::at(source, line, None, reason)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<LogTable, LogReadError> {
        read_csv_from(text.as_bytes(), Path::new("log.csv"))
    }

    #[test]
    fn every_column_unit_follows_from_its_name() {
        for c in &COLUMNS {
            assert_eq!(unit_of_name(c.name), c.unit, "{}", c.name);
        }
        assert_eq!(unit_of_name("pos1"), "");
        assert_eq!(unit_of_name("_m"), "");
    }

    #[test]
    fn reads_numbers_and_finds_legacy_names() {
        let t = read("t_s,x1_m,u1_n\n0,1e-3,NaN\n0.0005,-inf,\n").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.units, ["s", "m", "N"]);
        assert_eq!(t.column("t"), Some(&[0.0, 0.0005][..]));
        assert_eq!(t.column("x1_m").unwrap(), &[1e-3, f64::NEG_INFINITY]);
        assert!(t.column("u1").unwrap().iter().all(|v| v.is_nan()));
        assert_eq!(t.unit("x1"), Some("m"));
        assert!(t.column("x2_m").is_none());
        let old = read("t,x1\n0,1\n").unwrap();
        assert_eq!(old.column("x1_m"), Some(&[1.0][..]));
        assert_eq!(old.units, ["s", "m"]);
    }

    /// Reported at merge: legacy `e_s` (a length, m) was given the unit "s" by its suffix.
    #[test]
    fn legacy_e_s_read_as_seconds() {
        for c in &COLUMNS {
            assert_eq!(unit_of_name(c.legacy), c.unit, "legacy {}", c.legacy);
        }
        assert_eq!(unit_of_name("e_s"), "m");
    }

    #[test]
    fn bad_csv_is_located() {
        let e = read("t_s,x1_m\n0,1\n0.5,abc\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "log.csv:3: column `x1_m`: \"abc\" is not a number"
        );
        let e = read("t_s,x1_m\n0,1\n0.5\n").unwrap_err();
        assert_eq!(e.to_string(), "log.csv:3: 1 fields, the header has 2");
        let e = read("t_s,t_s\n0,1\n").unwrap_err();
        assert!(e.to_string().starts_with("log.csv:1: column `t_s`"), "{e}");
        let e = read("").unwrap_err();
        assert!(e.to_string().starts_with("log.csv:1: no header"), "{e}");
        let e = read_log(Path::new("/nonexistent/log.csv")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/log.csv: cannot open"),
            "{e}"
        );
    }
}
