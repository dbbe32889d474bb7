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

/// Longest text [`push_f64`] writes (ryu's 24 bytes, e.g. `-2.2250738585072014e-308`).
const MAX_NUMBER_BYTES: usize = 24;

/// A column's last value and its text: a column that repeats its value (a constant `h`, a zero
/// disturbance, a held estimate) is copied, not formatted again (the same bytes, by
/// construction). It starts as `0.0` → `0`, so a column of zeros is never formatted.
#[derive(Clone, Copy, Debug)]
struct LastText {
    bits: u64,
    len: u8,
    text: [u8; MAX_NUMBER_BYTES],
}

impl LastText {
    const ZERO: Self = {
        let mut text = [0u8; MAX_NUMBER_BYTES];
        text[0] = b'0';
        Self {
            bits: 0,
            len: 1,
            text,
        }
    };

    /// Makes `text[..len]` the text of `v`, formatting only if `v` differs (in bits) from the
    /// last value.
    #[inline]
    fn set(&mut self, buf: &mut ryu::Buffer, v: f64) {
        let bits = v.to_bits();
        if bits != self.bits {
            let t = f64_text(buf, v);
            let n = t.len().min(MAX_NUMBER_BYTES);
            if n >= 16 {
                // Most texts are 16–24 bytes: two overlapping fixed 16-byte copies instead of
                // a `memcpy` call.
                self.text[..16].copy_from_slice(&t[..16]);
                self.text[n - 16..n].copy_from_slice(&t[n - 16..n]);
            } else {
                self.text[..n].copy_from_slice(&t[..n]);
            }
            self.len = n as u8;
            self.bits = bits;
        }
    }
}

/// Room for a row: every column's longest text and its separator (each text is copied as its
/// whole fixed-size array, a few moves instead of a `memcpy` call, and only `len` bytes count).
const ROW_BYTES: usize = N_COLUMNS * (MAX_NUMBER_BYTES + 1);

/// Writes samples as CSV rows. I/O errors are kept (the first one) and returned by
/// [`CsvSink::finish`]; after an error nothing more is written.
pub struct CsvSink<W: Write> {
    out: BufWriter<W>,
    columns: Option<ColumnSet>,
    idx: Vec<usize>,
    /// Per written column (in `idx` order), its last value and text.
    last: Vec<LastText>,
    fmt: ryu::Buffer,
    /// The row being written.
    row: Box<[u8; ROW_BYTES]>,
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
            last: Vec::new(),
            fmt: ryu::Buffer::new(),
            row: Box::new([0; ROW_BYTES]),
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
        self.last = vec![LastText::ZERO; self.idx.len()];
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

    /// Writes the first `len` bytes of the row buffer.
    fn emit_row(&mut self, len: usize) {
        if self.error.is_none() {
            if let Err(e) = self.out.write_all(&self.row[..len.min(ROW_BYTES)]) {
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
    line.extend_from_slice(f64_text(buf, v));
}

/// `v` in shortest round-trip form (what [`push_f64`] appends).
#[inline]
fn f64_text(buf: &mut ryu::Buffer, v: f64) -> &[u8] {
    if v.is_finite() {
        // ryu writes integers as `1.0`; `1` is shorter and reads back the same.
        match buf.format_finite(v).as_bytes() {
            [head @ .., b'.', b'0'] => head,
            all => all,
        }
    } else if v.is_nan() {
        b"NaN"
    } else if v > 0.0 {
        b"inf"
    } else {
        b"-inf"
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
        let mut pos = 0;
        for (&i, last) in self.idx.iter().zip(self.last.iter_mut()) {
            last.set(&mut self.fmt, v.get(i).copied().unwrap_or(f64::NAN));
            // pos ≤ (columns so far)·(MAX_NUMBER_BYTES + 1): the text and its comma fit.
            if let Some(dst) = self.row.get_mut(pos..pos + MAX_NUMBER_BYTES + 1) {
                dst[..MAX_NUMBER_BYTES].copy_from_slice(&last.text);
                let n = usize::from(last.len);
                dst[n] = b',';
                pos += n + 1;
            }
        }
        // The last column's comma becomes the line's end.
        match pos.checked_sub(1).and_then(|p| self.row.get_mut(p)) {
            Some(end) => *end = b'\n',
            None => {
                self.row[0] = b'\n';
                pos = 1;
            }
        }
        self.emit_row(pos);
        self.rows += 1;
    }
}
