//! The CSV log sink: one row per sample, written through one buffer as the run goes.
//!
//! Numbers are the shortest decimal that reads back to the same `f64` (`ryu`: exponent form
//! where it is shorter, `3.926988954987543e-11`), written without quoting checks (a number never
//! needs quotes); non-finite values are `NaN`, `inf`, `-inf` (pandas and Rust read them).
//! The header has the unit-named columns of [`crate::log::COLUMNS`], leaving out the optional
//! columns that are NaN in the first sample (the controller does not have them).

use std::io::{BufWriter, Write};

use crate::log::{ColumnSet, Sample, COLUMNS, N_COLUMNS};
use crate::sink::{RunInfo, Sink};

/// Size of the write buffer, bytes.
const BUF_BYTES: usize = 1 << 16;

/// Writes samples as CSV rows. I/O errors are kept (the first one) and returned by
/// [`CsvSink::finish`]; after an error nothing more is written.
pub struct CsvSink<W: Write> {
    out: BufWriter<W>,
    columns: Option<ColumnSet>,
    idx: Vec<usize>,
    line: Vec<u8>,
    rows: u64,
    error: Option<std::io::Error>,
}

impl<W: Write> CsvSink<W> {
    /// A sink writing to `w` (buffered here: pass the file itself). The columns are chosen at
    /// the first sample ([`ColumnSet::for_first_sample`]).
    pub fn new(w: W) -> Self {
        Self {
            out: BufWriter::with_capacity(BUF_BYTES, w),
            columns: None,
            idx: Vec::new(),
            line: Vec::with_capacity(N_COLUMNS * 24),
            rows: 0,
            error: None,
        }
    }

    /// A sink with a fixed column set (the same header whatever the first sample holds).
    pub fn with_columns(w: W, columns: ColumnSet) -> Self {
        let mut s = Self::new(w);
        s.columns = Some(columns);
        s
    }

    fn write_header(&mut self, cols: ColumnSet) {
        self.idx = cols.indices().collect();
        self.line.clear();
        for (n, i) in cols.indices().enumerate() {
            if n > 0 {
                self.line.push(b',');
            }
            self.line.extend_from_slice(COLUMNS[i].name.as_bytes());
        }
        self.line.push(b'\n');
        self.emit();
    }

    fn emit(&mut self) {
        if self.error.is_none() {
            if let Err(e) = self.out.write_all(&self.line) {
                self.error = Some(e);
            }
        }
    }

    /// Flushes and returns the writer and the number of rows written, or the first I/O error.
    /// A run without samples still gets its header (every column).
    pub fn finish(mut self) -> std::io::Result<(W, u64)> {
        if self.idx.is_empty() {
            self.write_header(self.columns.unwrap_or(ColumnSet::ALL));
        }
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let rows = self.rows;
        let w = self.out.into_inner().map_err(|e| e.into_error())?;
        Ok((w, rows))
    }
}

/// Appends `v` in shortest round-trip form.
#[inline]
pub fn push_f64(line: &mut Vec<u8>, buf: &mut ryu::Buffer, v: f64) {
    if v.is_finite() {
        let s = buf.format_finite(v);
        // ryu writes integers as `1.0`; `1` is shorter and reads back the same.
        let s = s.strip_suffix(".0").unwrap_or(s);
        line.extend_from_slice(s.as_bytes());
    } else if v.is_nan() {
        line.extend_from_slice(b"NaN");
    } else if v > 0.0 {
        line.extend_from_slice(b"inf");
    } else {
        line.extend_from_slice(b"-inf");
    }
}

impl<W: Write> Sink for CsvSink<W> {
    fn start(&mut self, _info: &RunInfo) {}

    fn push(&mut self, s: &Sample) {
        if self.error.is_some() {
            return;
        }
        if self.idx.is_empty() {
            let c = self
                .columns
                .unwrap_or_else(|| ColumnSet::for_first_sample(s));
            self.columns = Some(c);
            self.write_header(c);
        }
        let v = s.values();
        let mut buf = ryu::Buffer::new();
        self.line.clear();
        for (n, &i) in self.idx.iter().enumerate() {
            if n > 0 {
                self.line.push(b',');
            }
            push_f64(&mut self.line, &mut buf, v[i]);
        }
        self.line.push(b'\n');
        self.emit();
        self.rows += 1;
    }
}
