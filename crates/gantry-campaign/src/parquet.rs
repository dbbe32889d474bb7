//! The results table as Parquet (`results.parquet` beside `results.csv`): the same columns and
//! rows, typed, zstd-compressed, with each column's unit in the key-value metadata
//! (`gantry.unit.<column>`, `""` for a column without one).
//!
//! Types: `run` and `draw` are `INT64`; a column whose every non-empty cell is a number is a
//! nullable `DOUBLE` (an empty cell, e.g. `diverged_at_s` of a run that did not diverge, is
//! null); any other column is a nullable UTF-8 string. The bytes depend only on the table
//! (fixed `created_by`, no timestamps), so merged shards give the unsharded file.

use std::sync::Arc;

use ::parquet::basic::{
    Compression, Encoding, LogicalType, Repetition, Type as PhysicalType, ZstdLevel,
};
use ::parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use ::parquet::errors::ParquetError;
use ::parquet::file::metadata::KeyValue;
use ::parquet::file::properties::{EnabledStatistics, WriterProperties};
use ::parquet::file::writer::SerializedFileWriter;
use ::parquet::schema::types::Type;

use crate::table::Table;

/// The writer's `created_by`, fixed (not the parquet crate's version string).
pub const CREATED_BY: &str = concat!("gantry ", env!("CARGO_PKG_VERSION"));

/// Prefix of the metadata key holding a column's unit.
pub const UNIT_KEY_PREFIX: &str = "gantry.unit.";

/// Unit suffixes of scenario fields and metric columns, longest first (a field path's last
/// segment is matched: `plant.kr_nm_per_rad` → `N·m/rad`).
const UNIT_SUFFIXES: [(&str, &str); 17] = [
    ("_nm_per_rad", "N·m/rad"),
    ("_n_per_m_s", "N/(m·s)"),
    ("_n_s_per_m", "N·s/m"),
    ("_n_per_m", "N/m"),
    ("_per_s", "1/s"),
    ("_nspm", "N·s/m"),
    ("_mps3", "m/s³"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_s", "s"),
    ("_n", "N"),
    ("_w", "W"),
    ("_j", "J"),
];

/// The unit a column name says by its suffix, `""` if none.
pub fn unit_of_column(name: &str) -> &'static str {
    let last = name.rsplit('.').next().unwrap_or(name);
    UNIT_SUFFIXES
        .iter()
        .find(|(s, _)| last.len() > s.len() && last.ends_with(s))
        .map_or("", |&(_, u)| u)
}

enum Kind {
    Int,
    Double,
    Text,
}

fn kind_of(name: &str, cells: &[&str]) -> Kind {
    if matches!(name, "run" | "draw") && cells.iter().all(|c| c.parse::<i64>().is_ok()) {
        Kind::Int
    } else if cells
        .iter()
        .all(|c| c.is_empty() || c.parse::<f64>().is_ok())
    {
        Kind::Double
    } else {
        Kind::Text
    }
}

/// Metadata key holding a shard's header lines ([`crate::table::ShardHeader::render`]).
pub const SHARD_KEY: &str = "gantry.shard";

/// The table as Parquet bytes.
pub fn to_parquet(table: &Table) -> Result<Vec<u8>, String> {
    write(table, None).map_err(|e| format!("cannot encode the table as Parquet: {e}"))
}

/// A shard's table as Parquet bytes, its header lines in the [`SHARD_KEY`] metadata entry.
pub fn shard_to_parquet(table: &Table, header: &str) -> Result<Vec<u8>, String> {
    write(table, Some(header)).map_err(|e| format!("cannot encode the shard as Parquet: {e}"))
}

/// Reads a Parquet table gantry wrote back into its cells, each formatted as the CSV holds it
/// (a double in the shortest form that reads back to the same `f64`, null as an empty cell),
/// and the [`SHARD_KEY`] metadata entry when present.
pub fn read_table(path: &std::path::Path) -> Result<(Option<String>, Table), String> {
    use ::parquet::file::reader::{FileReader, SerializedFileReader};
    use ::parquet::record::Field;
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let r = SerializedFileReader::new(f).map_err(|e| format!("not a Parquet file: {e}"))?;
    let header = r
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|e| e.key == SHARD_KEY))
        .and_then(|e| e.value.clone());
    let columns: Vec<String> = r
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let rows_iter = r
        .get_row_iter(None)
        .map_err(|e| format!("cannot read its rows: {e}"))?;
    let mut rows = Vec::new();
    for (n, row) in rows_iter.enumerate() {
        let row = row.map_err(|e| format!("bad row {}: {e}", n + 1))?;
        let mut cells = Vec::with_capacity(columns.len());
        for (_, f) in row.get_column_iter() {
            cells.push(match f {
                Field::Null => String::new(),
                Field::Long(i) => i.to_string(),
                Field::Double(x) => format!("{x}"),
                Field::Str(s) => s.clone(),
                other => {
                    return Err(format!(
                        "row {}: a cell of a type gantry does not write ({other})",
                        n + 1
                    ))
                }
            });
        }
        let run = cells
            .first()
            .and_then(|c| c.parse().ok())
            .ok_or_else(|| format!("row {} has no run index", n + 1))?;
        rows.push((run, cells));
    }
    Ok((header, Table { columns, rows }))
}

fn write(table: &Table, shard_header: Option<&str>) -> Result<Vec<u8>, ParquetError> {
    let n = table.columns.len();
    let cells: Vec<Vec<&str>> = (0..n)
        .map(|j| {
            table
                .rows
                .iter()
                .map(|(_, r)| r.get(j).map_or("", String::as_str))
                .collect()
        })
        .collect();
    let kinds: Vec<Kind> = table
        .columns
        .iter()
        .zip(&cells)
        .map(|(name, c)| kind_of(name, c))
        .collect();
    let mut fields = Vec::with_capacity(n);
    for (name, kind) in table.columns.iter().zip(&kinds) {
        let f = match kind {
            Kind::Int => Type::primitive_type_builder(name, PhysicalType::INT64)
                .with_repetition(Repetition::REQUIRED),
            Kind::Double => Type::primitive_type_builder(name, PhysicalType::DOUBLE)
                .with_repetition(Repetition::OPTIONAL),
            Kind::Text => Type::primitive_type_builder(name, PhysicalType::BYTE_ARRAY)
                .with_repetition(Repetition::OPTIONAL)
                .with_logical_type(Some(LogicalType::String)),
        };
        fields.push(Arc::new(f.build()?));
    }
    let schema = Arc::new(
        Type::group_type_builder("gantry_results")
            .with_fields(fields)
            .build()?,
    );
    let mut kv: Vec<KeyValue> = table
        .columns
        .iter()
        .map(|c| {
            KeyValue::new(
                format!("{UNIT_KEY_PREFIX}{c}"),
                unit_of_column(c).to_string(),
            )
        })
        .collect();
    if let Some(h) = shard_header {
        kv.push(KeyValue::new(SHARD_KEY.to_string(), h.to_string()));
    }
    let props = WriterProperties::builder()
        .set_created_by(CREATED_BY.to_string())
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
        .set_dictionary_enabled(false)
        .set_encoding(Encoding::PLAIN)
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_key_value_metadata(Some(kv))
        .build();
    let mut w = SerializedFileWriter::new(Vec::new(), schema, Arc::new(props))?;
    // One row group: a results table holds one row per run (kilobytes per thousand runs).
    let mut rg = w.next_row_group()?;
    for (col, kind) in cells.iter().zip(&kinds) {
        let Some(mut cw) = rg.next_column()? else {
            return Err(ParquetError::General("schema has fewer columns".into()));
        };
        match kind {
            Kind::Int => {
                let v: Vec<i64> = col.iter().map(|c| c.parse().unwrap_or(0)).collect();
                cw.typed::<Int64Type>().write_batch(&v, None, None)?;
            }
            Kind::Double => {
                let v: Vec<f64> = col.iter().filter_map(|c| c.parse().ok()).collect();
                let def: Vec<i16> = col.iter().map(|c| i16::from(!c.is_empty())).collect();
                cw.typed::<DoubleType>().write_batch(&v, Some(&def), None)?;
            }
            Kind::Text => {
                let v: Vec<ByteArray> = col.iter().map(|c| ByteArray::from(*c)).collect();
                let def = vec![1i16; col.len()];
                cw.typed::<ByteArrayType>()
                    .write_batch(&v, Some(&def), None)?;
            }
        }
        cw.close()?;
    }
    rg.close()?;
    w.into_inner()
}

/// Whether `bytes` are a Parquet file gantry wrote (magic and `created_by`).
pub fn is_ours(bytes: &[u8]) -> bool {
    bytes.starts_with(b"PAR1")
        && bytes.ends_with(b"PAR1")
        && bytes
            .windows(CREATED_BY.len())
            .any(|w| w == CREATED_BY.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_the_names() {
        for (name, unit) in [
            ("e_s_rms_m", "m"),
            ("peak_force_n", "N"),
            ("settle_s", "s"),
            ("diverged_at_s", "s"),
            ("plant.kr_nm_per_rad", "N·m/rad"),
            ("plant.m1_kg", "kg"),
            ("controller.arscr.k1_per_s", "1/s"),
            ("controller.pd.kd_n_s_per_m", "N·s/m"),
            ("run", ""),
            ("status", ""),
            ("draw", ""),
        ] {
            assert_eq!(unit_of_column(name), unit, "{name}");
        }
    }

    #[test]
    fn typed_columns_and_deterministic_bytes() {
        let t = Table {
            columns: vec!["run".into(), "base".into(), "diverged_at_s".into()],
            rows: vec![
                (0, vec!["0".into(), "a.toml".into(), "".into()]),
                (1, vec!["1".into(), "b.toml".into(), "0.25".into()]),
            ],
        };
        let a = to_parquet(&t).unwrap();
        assert_eq!(a, to_parquet(&t).unwrap());
        assert!(is_ours(&a));
        assert!(!is_ours(b"run,base\n"));
    }
}
