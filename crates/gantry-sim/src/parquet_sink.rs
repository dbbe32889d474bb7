//! The Parquet log sink and reader (feature `parquet`): the CSV sink's columns as `DOUBLE`
//! columns, zstd-compressed, in row groups of at most [`ROW_GROUP_ROWS`] rows, so the memory a
//! run holds is one row group whatever its duration.
//!
//! Each column's unit is in the file's key-value metadata under `gantry.unit.<column>`
//! ([`UNIT_KEY_PREFIX`]); `gantry.controller` and `gantry.ts_s` say what wrote it. Files are
//! deterministic: the writer's `created_by` is fixed ([`CREATED_BY`]) and nothing depends on
//! the clock, so the same run gives the same bytes. Uses the `parquet` crate's low-level column
//! writer (no arrow), which is enough for flat numeric tables.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, Encoding, Repetition, Type as PhysicalType, ZstdLevel};
use parquet::column::reader::ColumnReader;
use parquet::data_type::DoubleType;
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::log::{ColumnSet, Sample, COLUMNS};
use crate::logfile::{unit_of_name, LogReadError, LogTable};
use crate::sink::{RunInfo, Sink};

/// Rows per row group: the sink buffers one row group (at most 39 columns × 8 B × this =
/// 1.3 MB) before compressing and writing it. It was 16 384 (5 MB a sink, two sinks at once
/// in `gantry paper -j 2`); 4 096 costs a few percent of file size (docs/PERFORMANCE.md).
pub const ROW_GROUP_ROWS: usize = 4_096;

/// The writer's `created_by`: fixed, so that files do not depend on the parquet crate version.
pub const CREATED_BY: &str = concat!("gantry ", env!("CARGO_PKG_VERSION"));

/// Prefix of the key-value metadata key that holds a column's unit (`gantry.unit.x1_m` = `m`).
pub const UNIT_KEY_PREFIX: &str = "gantry.unit.";

/// zstd level of the pages (3: zstd's default, a good speed/size balance for floats).
pub const ZSTD_LEVEL: i32 = 3;

/// The writer properties of every gantry Parquet file: zstd, plain encoding, no dictionary
/// (floats do not repeat), chunk statistics, the fixed `created_by`, and `kv` as metadata.
pub fn writer_properties(kv: Vec<KeyValue>) -> Result<WriterProperties, ParquetError> {
    Ok(WriterProperties::builder()
        .set_created_by(CREATED_BY.to_string())
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL)?))
        .set_dictionary_enabled(false)
        .set_encoding(Encoding::PLAIN)
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_key_value_metadata(Some(kv))
        .build())
}

/// Writes samples as a Parquet file. Errors are kept (the first one) and returned by
/// [`ParquetSink::finish`]; after an error nothing more is written.
pub struct ParquetSink<W: Write + Send> {
    out: Option<W>,
    writer: Option<SerializedFileWriter<W>>,
    columns: Option<ColumnSet>,
    idx: Vec<usize>,
    buf: Vec<Vec<f64>>,
    group_rows: usize,
    rows: u64,
    info: Option<RunInfo>,
    error: Option<ParquetError>,
}

impl<W: Write + Send> ParquetSink<W> {
    /// A sink writing to `w` (buffered by the parquet writer: pass the file itself). The
    /// columns are chosen at the first sample ([`ColumnSet::for_first_sample`]).
    pub fn new(w: W) -> Self {
        Self::with_row_group_rows(w, ROW_GROUP_ROWS)
    }

    /// A sink whose row groups have at most `rows` rows (`0` is taken as 1).
    pub fn with_row_group_rows(w: W, rows: usize) -> Self {
        Self {
            out: Some(w),
            writer: None,
            columns: None,
            idx: Vec::new(),
            buf: Vec::new(),
            group_rows: rows.max(1),
            rows: 0,
            info: None,
            error: None,
        }
    }

    /// A sink with a fixed column set (the same columns whatever the first sample holds).
    pub fn with_columns(w: W, columns: ColumnSet) -> Self {
        let mut s = Self::new(w);
        s.columns = Some(columns);
        s
    }

    fn open(&mut self, cols: ColumnSet) -> Result<(), ParquetError> {
        self.idx = cols.indices().collect();
        let names: Vec<&str> = self.idx.iter().map(|&i| COLUMNS[i].name).collect();
        let mut kv: Vec<KeyValue> = self
            .idx
            .iter()
            .map(|&i| {
                let c = &COLUMNS[i];
                KeyValue::new(format!("{UNIT_KEY_PREFIX}{}", c.name), c.unit.to_string())
            })
            .collect();
        if let Some(info) = &self.info {
            kv.push(KeyValue::new(
                "gantry.controller".into(),
                info.controller.to_string(),
            ));
            let mut b = ryu::Buffer::new();
            kv.push(KeyValue::new(
                "gantry.ts_s".into(),
                b.format(info.ts_s).to_string(),
            ));
        }
        let schema = double_schema("gantry_log", &names)?;
        let props = Arc::new(writer_properties(kv)?);
        let out = self
            .out
            .take()
            .ok_or_else(|| ParquetError::General("the sink was opened twice".into()))?;
        self.writer = Some(SerializedFileWriter::new(out, schema, props)?);
        let cap = self.group_rows.min(
            usize::try_from(self.info.map_or(u64::MAX, |i| i.planned_samples.max(1)))
                .unwrap_or(usize::MAX),
        );
        self.buf = (0..self.idx.len())
            .map(|_| Vec::with_capacity(cap))
            .collect();
        Ok(())
    }

    fn flush(&mut self) -> Result<(), ParquetError> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        if self.buf.first().is_none_or(Vec::is_empty) {
            return Ok(());
        }
        write_double_row_group(w, &self.buf)?;
        for c in &mut self.buf {
            c.clear();
        }
        Ok(())
    }

    fn keep<T>(&mut self, r: Result<T, ParquetError>) {
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e);
            }
        }
    }

    /// Writes the last row group and the footer; returns the writer and the number of rows,
    /// or the first error. A run without samples still gets a file (every column, no rows).
    pub fn finish(mut self) -> std::io::Result<(W, u64)> {
        if self.writer.is_none() && self.error.is_none() {
            let r = self.open(self.columns.unwrap_or(ColumnSet::ALL));
            self.keep(r);
        }
        if self.error.is_none() {
            let r = self.flush();
            self.keep(r);
        }
        if let Some(e) = self.error.take() {
            return Err(std::io::Error::other(e));
        }
        let rows = self.rows;
        let w = self
            .writer
            .take()
            .ok_or_else(|| std::io::Error::other("the Parquet writer was never opened"))?;
        let w = w.into_inner().map_err(std::io::Error::other)?;
        Ok((w, rows))
    }
}

impl<W: Write + Send> Sink for ParquetSink<W> {
    fn start(&mut self, info: &RunInfo) {
        self.info = Some(*info);
    }

    fn push(&mut self, s: &Sample) {
        if self.error.is_some() {
            return;
        }
        if self.writer.is_none() {
            let c = self
                .columns
                .unwrap_or_else(|| ColumnSet::for_first_sample(s));
            self.columns = Some(c);
            let r = self.open(c);
            self.keep(r);
            if self.error.is_some() {
                return;
            }
        }
        let v = s.values();
        for (col, &i) in self.buf.iter_mut().zip(&self.idx) {
            col.push(v[i]);
        }
        self.rows += 1;
        if self.buf.first().is_some_and(|c| c.len() >= self.group_rows) {
            let r = self.flush();
            self.keep(r);
        }
    }
}

/// A flat schema of required `DOUBLE` columns named `names`.
pub fn double_schema(message: &str, names: &[&str]) -> Result<Arc<Type>, ParquetError> {
    let fields = names
        .iter()
        .map(|n| {
            Type::primitive_type_builder(n, PhysicalType::DOUBLE)
                .with_repetition(Repetition::REQUIRED)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Arc::new(
        Type::group_type_builder(message)
            .with_fields(fields)
            .build()?,
    ))
}

/// Writes one row group of required `DOUBLE` columns (all of the same length).
pub fn write_double_row_group<W: Write + Send>(
    w: &mut SerializedFileWriter<W>,
    columns: &[Vec<f64>],
) -> Result<(), ParquetError> {
    let mut rg = w.next_row_group()?;
    for col in columns {
        let Some(mut cw) = rg.next_column()? else {
            return Err(ParquetError::General(
                "more columns than the schema has".into(),
            ));
        };
        cw.typed::<DoubleType>().write_batch(col, None, None)?;
        cw.close()?;
    }
    rg.close()?;
    Ok(())
}

/// Reads a Parquet log: every top-level numeric column (`DOUBLE`, `FLOAT`, `INT32`, `INT64`;
/// nulls read as NaN) as `f64`, units from the `gantry.unit.*` metadata or the name's suffix.
pub fn read_parquet_log(path: &Path) -> Result<LogTable, LogReadError> {
    let file = std::fs::File::open(path)
        .map_err(|e| LogReadError::file(path, format!("cannot open: {e}")))?;
    let reader = SerializedFileReader::new(file)
        .map_err(|e| LogReadError::file(path, format!("not a readable Parquet file: {e}")))?;
    let meta = reader.metadata();
    let fm = meta.file_metadata();
    let schema = fm.schema_descr();
    let kv = fm.key_value_metadata();
    let n = schema.num_columns();
    let mut names = Vec::with_capacity(n);
    let mut units = Vec::with_capacity(n);
    for j in 0..n {
        let d = schema.column(j);
        let name = d.path().string();
        if d.path().parts().len() != 1 || d.max_rep_level() > 0 {
            return Err(LogReadError::at(
                path,
                None,
                Some(&name),
                "nested or repeated column: a log is a flat table",
            ));
        }
        if !matches!(
            d.physical_type(),
            PhysicalType::DOUBLE | PhysicalType::FLOAT | PhysicalType::INT32 | PhysicalType::INT64
        ) {
            return Err(LogReadError::at(
                path,
                None,
                Some(&name),
                format!("type {} is not numeric", d.physical_type()),
            ));
        }
        let key = format!("{UNIT_KEY_PREFIX}{name}");
        let unit = kv
            .and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
            .unwrap_or_else(|| unit_of_name(&name).to_string());
        names.push(name);
        units.push(unit);
    }
    // Capped: a corrupt footer must not reserve gigabytes up front.
    let total = usize::try_from(fm.num_rows().max(0))
        .unwrap_or(0)
        .min(1 << 20);
    let mut columns: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(total)).collect();
    let mut first_row = 0usize;
    for g in 0..reader.num_row_groups() {
        let rg = reader.get_row_group(g).map_err(|e| {
            LogReadError::at(
                path,
                Some(first_row as u64 + 1),
                None,
                format!("cannot read row group {g}: {e}"),
            )
        })?;
        let rows = usize::try_from(rg.metadata().num_rows().max(0)).unwrap_or(0);
        for (j, col) in columns.iter_mut().enumerate() {
            let located =
                |e: String| LogReadError::at(path, Some(first_row as u64 + 1), Some(&names[j]), e);
            let cr = rg
                .get_column_reader(j)
                .map_err(|e| located(format!("cannot read (row group {g}): {e}")))?;
            let before = col.len();
            let nullable = schema.column(j).max_def_level() > 0;
            read_column(cr, rows, nullable, col)
                .map_err(|e| located(format!("cannot read (row group {g}): {e}")))?;
            if col.len() - before != rows {
                return Err(located(format!(
                    "row group {g} has {} values for {rows} rows",
                    col.len() - before
                )));
            }
        }
        first_row += rows;
    }
    let controller = kv
        .and_then(|kv| kv.iter().find(|e| e.key == "gantry.controller"))
        .and_then(|e| e.value.clone());
    Ok(LogTable {
        source: path.to_path_buf(),
        names,
        units,
        columns,
        controller,
    })
}

/// Appends `rows` values of one column chunk to `out` as `f64` (nulls as NaN).
fn read_column(
    cr: ColumnReader,
    rows: usize,
    nullable: bool,
    out: &mut Vec<f64>,
) -> Result<(), ParquetError> {
    match cr {
        ColumnReader::DoubleColumnReader(r) => read_typed(r, rows, nullable, out, |v| v),
        ColumnReader::FloatColumnReader(r) => read_typed(r, rows, nullable, out, f64::from),
        ColumnReader::Int32ColumnReader(r) => read_typed(r, rows, nullable, out, f64::from),
        #[allow(clippy::cast_precision_loss)]
        ColumnReader::Int64ColumnReader(r) => read_typed(r, rows, nullable, out, |v| v as f64),
        _ => Err(ParquetError::General("not a numeric column".into())),
    }
}

fn read_typed<T>(
    mut r: parquet::column::reader::ColumnReaderImpl<T>,
    rows: usize,
    nullable: bool,
    out: &mut Vec<f64>,
    conv: impl Fn(T::T) -> f64,
) -> Result<(), ParquetError>
where
    T: parquet::data_type::DataType,
    T::T: Copy,
{
    const BATCH: usize = 8192;
    let mut vals: Vec<T::T> = Vec::with_capacity(BATCH);
    let mut defs: Vec<i16> = Vec::with_capacity(BATCH);
    let mut left = rows;
    while left > 0 {
        vals.clear();
        defs.clear();
        let (recs, _, _) = r.read_records(
            left.min(BATCH),
            nullable.then_some(&mut defs),
            None,
            &mut vals,
        )?;
        if recs == 0 {
            break;
        }
        if nullable {
            let mut it = vals.iter();
            for &d in &defs {
                match (d > 0).then(|| it.next()).flatten() {
                    Some(&v) => out.push(conv(v)),
                    None => out.push(f64::NAN),
                }
            }
        } else {
            out.extend(vals.iter().map(|&v| conv(v)));
        }
        left -= recs.min(left);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{simulate_into, CsvSink, Drive, SimConfig};
    use gantry_core::control::{AnyController, Arscr, ArscrParams, Pd, PdGains};

    fn run_both(cfg: &SimConfig, mut c: AnyController, rows: usize) -> (Vec<u8>, Vec<u8>) {
        let mut sinks = (
            CsvSink::new(Vec::new()),
            ParquetSink::with_row_group_rows(Vec::new(), rows),
        );
        simulate_into(cfg, Drive::Closed(&mut c), &mut sinks).unwrap();
        let (csv, n1) = sinks.0.finish().unwrap();
        let (pq, n2) = sinks.1.finish().unwrap();
        assert_eq!(n1, n2);
        (csv, pq)
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    fn cfg() -> SimConfig {
        SimConfig {
            duration_s: 0.2,
            ..SimConfig::default()
        }
    }

    #[test]
    fn csv_and_parquet_logs_of_one_run_hold_the_same_numbers() {
        let cfg = cfg();
        let dir = tempfile::tempdir().unwrap();
        for (name, c) in [
            (
                "pd",
                AnyController::Pd(Pd::new(PdGains::paper(), cfg.limits).unwrap()),
            ),
            (
                "arscr",
                AnyController::Arscr(Arscr::new(ArscrParams::bench(), cfg.limits).unwrap()),
            ),
        ] {
            // 97 rows per group: several groups and a partial last one.
            let (csv, pq) = run_both(&cfg, c, 97);
            let (pc, pp) = (dir.path().join("l.csv"), dir.path().join("l.parquet"));
            std::fs::write(&pc, csv).unwrap();
            std::fs::write(&pp, pq).unwrap();
            let a = crate::read_log(&pc).unwrap();
            let b = crate::read_log(&pp).unwrap();
            assert_eq!(a.names, b.names, "{name}");
            assert_eq!(a.units, b.units, "{name}");
            assert_eq!(a.len(), 401, "{name}");
            assert_eq!(b.len(), 401, "{name}");
            for (j, (ca, cb)) in a.columns.iter().zip(&b.columns).enumerate() {
                for (k, (&x, &y)) in ca.iter().zip(cb).enumerate() {
                    assert!(same(x, y), "{name}: {} row {k}: {x:e} vs {y:e}", a.names[j]);
                }
            }
            let expect = if name == "pd" { 39 - 12 } else { 39 };
            assert_eq!(b.names.len(), expect, "{name}: {:?}", b.names);
            assert_eq!(b.unit("xi_hat"), None);
            assert_eq!(b.unit("u1"), Some("N"));
        }
    }

    #[test]
    fn parquet_logs_are_byte_identical_between_runs() {
        let cfg = SimConfig {
            duration_s: 0.2,
            ..SimConfig::realistic()
        };
        let arscr = || AnyController::Arscr(Arscr::new(ArscrParams::bench(), cfg.limits).unwrap());
        let (c1, p1) = run_both(&cfg, arscr(), ROW_GROUP_ROWS);
        let (c2, p2) = run_both(&cfg, arscr(), ROW_GROUP_ROWS);
        assert!(c1 == c2, "CSV logs differ");
        assert!(p1 == p2, "Parquet logs differ");
        assert!(p1.starts_with(b"PAR1") && p1.ends_with(b"PAR1"));
    }

    #[test]
    fn the_units_are_in_the_metadata_and_row_groups_are_bounded() {
        let (_, pq) = run_both(
            &cfg(),
            AnyController::Pd(Pd::new(PdGains::paper(), cfg().limits).unwrap()),
            100,
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("l.parquet");
        std::fs::write(&p, pq).unwrap();
        let r = SerializedFileReader::new(std::fs::File::open(&p).unwrap()).unwrap();
        let fm = r.metadata().file_metadata();
        assert_eq!(fm.created_by(), Some(CREATED_BY));
        let kv = fm.key_value_metadata().unwrap();
        let get = |k: &str| kv.iter().find(|e| e.key == k).and_then(|e| e.value.clone());
        assert_eq!(get("gantry.unit.x1_m").as_deref(), Some("m"));
        assert_eq!(get("gantry.unit.v1_mps").as_deref(), Some("m/s"));
        assert_eq!(get("gantry.controller").as_deref(), Some("PD"));
        assert_eq!(get("gantry.ts_s").as_deref(), Some("0.0005"));
        assert_eq!(r.num_row_groups(), 5);
        for g in 0..4 {
            assert_eq!(r.metadata().row_group(g).num_rows(), 100);
        }
        assert_eq!(r.metadata().row_group(4).num_rows(), 1);
        let back = crate::read_log(&p).unwrap();
        assert_eq!(
            back.controller.as_deref(),
            Some("PD"),
            "read back by read_log"
        );
    }

    #[test]
    fn a_bad_parquet_file_is_a_located_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.parquet");
        std::fs::write(&p, "t_s,x1_m\n0,1\n").unwrap();
        let e = crate::read_log(&p).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}: not a readable Parquet file", p.display())),
            "{e}"
        );
        let (_, good) = run_both(
            &cfg(),
            AnyController::Pd(Pd::new(PdGains::paper(), cfg().limits).unwrap()),
            100,
        );
        // Truncated, and bytes flipped in turn (150 across the file, every byte of the footer's
        // end): errors, never a panic or a wrong length.
        std::fs::write(&p, &good[..good.len() / 2]).unwrap();
        assert!(crate::read_log(&p).is_err());
        let mut errors = 0;
        let step = good.len() / 150 + 1;
        for i in (0..good.len())
            .step_by(step)
            .chain(good.len() - 400..good.len())
        {
            let mut b = good.clone();
            b[i] ^= 0x5a;
            std::fs::write(&p, b).unwrap();
            let r = crate::read_log(&p);
            match r {
                Ok(t) => assert!(t.columns.iter().all(|c| c.len() == t.len())),
                Err(e) => {
                    assert!(e.to_string().starts_with(&p.display().to_string()), "{e}");
                    errors += 1;
                }
            }
        }
        assert!(errors > 0);
    }
}
