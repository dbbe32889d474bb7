//! The figure decimator: a run thinned to a few thousand rows while it runs, keeping each
//! signal's minimum and maximum per bucket (a bucket is about one pixel of a figure), so that a
//! plot of the thinned log shows every peak the full log has. Sample 0 is kept unchanged.

use crate::log::{Sample, SimLog, N_COLUMNS};
use crate::sink::{RunInfo, Sink};

/// Default number of buckets: 2000 (the figures are at most about 1000 px wide; two rows per
/// bucket).
pub const DEFAULT_BUCKETS: usize = 2000;

/// One bucket being filled: per column its extremes and which came first.
#[derive(Clone, Copy, Debug)]
struct Bucket {
    n: u64,
    first: Sample,
    t_last: f64,
    min: [f64; N_COLUMNS],
    max: [f64; N_COLUMNS],
    /// Sample number in the bucket of each column's min and max.
    k_min: [u64; N_COLUMNS],
    k_max: [u64; N_COLUMNS],
}

/// Thins a run to at most `2·buckets + 2` rows: the first and the last sample unchanged, and for
/// each bucket of consecutive samples two rows, at the bucket's first and last sample time,
/// holding each column's minimum and maximum in the order they occurred (NaN only when the
/// column is NaN throughout the bucket). Memory: the rows kept, whatever the duration.
#[derive(Clone, Debug)]
pub struct Decimator {
    buckets: usize,
    planned: u64,
    k: u64,
    current: u64,
    /// First sample number of the next bucket (`u64::MAX`: the current one is the last), so
    /// the bucket formula is evaluated once per bucket, not once per sample.
    next_start: u64,
    bucket: Option<Box<Bucket>>,
    out: SimLog,
}

impl Decimator {
    /// A decimator into `buckets` buckets (at least 1).
    pub fn new(buckets: usize) -> Self {
        Self {
            buckets: buckets.max(1),
            planned: 0,
            k: 0,
            current: 0,
            next_start: 0,
            bucket: None,
            out: SimLog::default(),
        }
    }

    /// The bucket of sample `k`.
    pub fn bucket_of(&self, k: u64) -> u64 {
        // Sample 0 is a bucket of its own (V(0), the initial errors are kept exactly).
        if k == 0 || self.planned <= 1 {
            return 0;
        }
        let b = self.buckets as u128;
        let idx = (u128::from(k - 1) * b) / u128::from(self.planned - 1);
        1 + idx.min(b - 1) as u64
    }

    /// The first sample number after `k` whose bucket differs from `bucket_of(k)`, `u64::MAX`
    /// when there is none: the smallest `k'` with `(k' − 1)·B ≥ (idx + 1)·(P − 1)`.
    pub fn next_bucket_start(&self, k: u64) -> u64 {
        if self.planned <= 1 {
            return u64::MAX;
        }
        if k == 0 {
            return 1;
        }
        let idx = self.bucket_of(k) - 1;
        let b = self.buckets as u128;
        if u128::from(idx) + 1 >= b {
            return u64::MAX;
        }
        let num = (u128::from(idx) + 1) * u128::from(self.planned - 1);
        let start = 1 + num.div_ceil(b);
        u64::try_from(start).unwrap_or(u64::MAX)
    }

    fn flush(&mut self) {
        let Some(b) = self.bucket.take() else {
            return;
        };
        if b.n == 1 {
            self.out.samples.push(b.first);
            return;
        }
        let mut a = [0.0; N_COLUMNS];
        let mut z = [0.0; N_COLUMNS];
        for j in 0..N_COLUMNS {
            if b.k_min[j] <= b.k_max[j] {
                (a[j], z[j]) = (b.min[j], b.max[j]);
            } else {
                (a[j], z[j]) = (b.max[j], b.min[j]);
            }
        }
        a[0] = b.first.t;
        z[0] = b.t_last;
        self.out.samples.push(Sample::from_values(&a));
        self.out.samples.push(Sample::from_values(&z));
    }

    /// The thinned log (the last bucket flushed).
    pub fn finish(mut self) -> SimLog {
        self.flush();
        self.out
    }
}

impl Sink for Decimator {
    fn start(&mut self, info: &RunInfo) {
        *self = Self::new(self.buckets);
        self.planned = info.planned_samples;
        self.out.ts_s = info.ts_s;
        self.out.controller = info.controller;
        self.out.samples.reserve(2 * self.buckets + 2);
    }

    fn push(&mut self, s: &Sample) {
        if self.k >= self.next_start {
            let b = self.bucket_of(self.k);
            self.next_start = self.next_bucket_start(self.k);
            if b != self.current {
                self.flush();
                self.current = b;
            }
        }
        self.k += 1;
        let v = s.values();
        match self.bucket.as_deref_mut() {
            None => {
                self.bucket = Some(Box::new(Bucket {
                    n: 1,
                    first: *s,
                    t_last: s.t,
                    min: v,
                    max: v,
                    k_min: [0; N_COLUMNS],
                    k_max: [0; N_COLUMNS],
                }));
            }
            Some(bk) => {
                let n = bk.n;
                bk.n += 1;
                bk.t_last = s.t;
                for (j, &x) in v.iter().enumerate() {
                    // A NaN extreme is replaced by the first number; NaN never replaces one.
                    if x < bk.min[j] || bk.min[j].is_nan() && !x.is_nan() {
                        bk.min[j] = x;
                        bk.k_min[j] = n;
                    }
                    if x > bk.max[j] || bk.max[j].is_nan() && !x.is_nan() {
                        bk.max[j] = x;
                        bk.k_max[j] = n;
                    }
                }
            }
        }
    }
}
