//! Bounded records of a run of any length: the [`Envelope`] (minimum and
//! maximum of every column over buckets of rows, for plots) and the
//! [`Sampler`] (the rows at given times, for video frames).

use super::record::Record;
use super::stream::RowSink;
use crate::control::Signal;

/// Buckets an [`Envelope`] keeps by default: more than the pixel columns of
/// any figure, so that every column of pixels sees its minimum and maximum.
pub const ENVELOPE_BUCKETS: usize = 2048;

/// The most values (buckets × columns) an [`Envelope`] holds: a record so
/// wide (a critic of very many weights) gets fewer buckets.
pub const ENVELOPE_MAX_VALUES: usize = 1 << 22;

/// A column computed from each row before it is bucketed (a difference of
/// two signals, a running integral): min/max of a difference is not the
/// difference of the min/max.
pub type DeriveFn = Box<dyn FnMut(&[f64]) -> f64 + Send>;

/// Builds a [`DeriveFn`] from the record's column names.
pub type DeriveMaker = Box<dyn Fn(&[String]) -> Option<DeriveFn> + Send>;

/// A derived column: its name and how to build its function from the
/// record's column names (`None` when a column it needs is absent: the
/// derived column is then left out).
pub struct Derived {
    /// Column name.
    pub name: String,
    /// Builds the function from the record's column names.
    pub make: DeriveMaker,
}

impl Derived {
    /// `a − b`, named `a-b`.
    pub fn difference(a: &str, b: &str) -> Derived {
        let (a, b) = (a.to_string(), b.to_string());
        Derived {
            name: format!("{a}-{b}"),
            make: Box::new(move |names| {
                let ia = names.iter().position(|n| *n == a)?;
                let ib = names.iter().position(|n| *n == b)?;
                Some(Box::new(move |row: &[f64]| row[ia] - row[ib]))
            }),
        }
    }
}

/// A decimated record whose size is bounded whatever the run's length:
/// rows are gathered into at most `capacity` buckets (fewer when the
/// record is wider than [`ENVELOPE_MAX_VALUES`] allows) of `k` consecutive
/// rows (k doubles, merging neighbours, whenever the buckets are full), and
/// each bucket keeps, per column, its minimum and maximum, so that a spike
/// of one sample stays visible in a plot. [`Envelope::record`] gives two
/// rows per bucket (one while k = 1): at the bucket's first time, each
/// column's extreme that came first; at its last time, the other.
pub struct Envelope {
    capacity: usize,
    derived: Vec<Derived>,
    funcs: Vec<DeriveFn>,
    names: Vec<String>,
    source_width: usize,
    /// Rows per full bucket.
    per: u64,
    rows: u64,
    scratch: Vec<f64>,
    // Per bucket: first and last time, rows in it; per bucket and column
    // (`buckets × width`, row-major): min, max and the row index of each.
    t0: Vec<f64>,
    t1: Vec<f64>,
    count: Vec<u64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    lo_at: Vec<u64>,
    hi_at: Vec<u64>,
}

impl Envelope {
    /// An envelope of at most `capacity` buckets (rounded up to an even
    /// number ≥ 2), with the `derived` columns after the record's.
    pub fn new(capacity: usize, derived: Vec<Derived>) -> Envelope {
        Envelope {
            capacity: capacity.max(2).next_multiple_of(2),
            derived,
            funcs: Vec::new(),
            names: Vec::new(),
            source_width: 0,
            per: 1,
            rows: 0,
            scratch: Vec::new(),
            t0: Vec::new(),
            t1: Vec::new(),
            count: Vec::new(),
            lo: Vec::new(),
            hi: Vec::new(),
            lo_at: Vec::new(),
            hi_at: Vec::new(),
        }
    }

    /// The envelope of a whole record (its first column the time).
    pub fn of_record(record: &Record, capacity: usize, derived: Vec<Derived>) -> Envelope {
        let mut e = Envelope::new(capacity, derived);
        e.header_names(&record.names);
        e.rows(&record.values);
        e
    }

    fn header_names(&mut self, names: &[String]) {
        self.source_width = names.len();
        self.names = names.to_vec();
        self.funcs.clear();
        for d in &self.derived {
            if let Some(f) = (d.make)(names) {
                self.names.push(d.name.clone());
                self.funcs.push(f);
            }
        }
        self.scratch = vec![0.0; self.names.len()];
        let most = (ENVELOPE_MAX_VALUES / self.names.len().max(1)).max(2);
        self.capacity = self.capacity.min(most - most % 2);
    }

    /// Rows seen.
    pub fn rows_seen(&self) -> u64 {
        self.rows
    }

    /// The decimated record: the columns (then the derived ones), two rows
    /// per bucket of more than one row, one per bucket of one.
    pub fn record(&self) -> Record {
        let w = self.names.len();
        let mut values = Vec::with_capacity(2 * self.t0.len() * w);
        for b in 0..self.t0.len() {
            let r = b * w..(b + 1) * w;
            if self.count[b] == 1 {
                values.extend_from_slice(&self.lo[r]);
                continue;
            }
            let first = values.len();
            for c in r.clone() {
                let lo_first = self.lo_at[c] <= self.hi_at[c];
                values.push(if lo_first { self.lo[c] } else { self.hi[c] });
            }
            for c in r {
                let lo_first = self.lo_at[c] <= self.hi_at[c];
                values.push(if lo_first { self.hi[c] } else { self.lo[c] });
            }
            // The time column (0) at the bucket's ends, not its extremes.
            values[first] = self.t0[b];
            values[first + w] = self.t1[b];
        }
        Record {
            names: self.names.clone(),
            values,
        }
    }

    fn push(&mut self) {
        let w = self.names.len();
        let full = self.count.last().is_none_or(|&c| c >= self.per);
        if full && self.t0.len() == self.capacity {
            self.merge_pairs();
        }
        let i = self.rows;
        let t = self.scratch[0];
        let full = self.count.last().is_none_or(|&c| c >= self.per);
        if full {
            self.t0.push(t);
            self.t1.push(t);
            self.count.push(1);
            self.lo.extend_from_slice(&self.scratch);
            self.hi.extend_from_slice(&self.scratch);
            self.lo_at.extend(std::iter::repeat_n(i, w));
            self.hi_at.extend(std::iter::repeat_n(i, w));
        } else {
            let b = self.t0.len() - 1;
            self.t1[b] = t;
            self.count[b] += 1;
            for (c, &v) in self.scratch.iter().enumerate() {
                let k = b * w + c;
                // NaN only while every value was NaN (f64::min's rule).
                if v < self.lo[k] || self.lo[k].is_nan() {
                    self.lo[k] = v;
                    self.lo_at[k] = i;
                }
                if v > self.hi[k] || self.hi[k].is_nan() {
                    self.hi[k] = v;
                    self.hi_at[k] = i;
                }
            }
        }
        self.rows += 1;
    }

    /// Halve the buckets: each pair becomes one of twice the rows.
    fn merge_pairs(&mut self) {
        let w = self.names.len();
        let m = self.t0.len() / 2;
        for j in 0..m {
            let (a, b) = (2 * j, 2 * j + 1);
            self.t0[j] = self.t0[a];
            self.t1[j] = self.t1[b];
            self.count[j] = self.count[a] + self.count[b];
            for c in 0..w {
                let (ka, kb, kj) = (a * w + c, b * w + c, j * w + c);
                let (lo, lo_at) = if self.lo[kb] < self.lo[ka] || self.lo[ka].is_nan() {
                    (self.lo[kb], self.lo_at[kb])
                } else {
                    (self.lo[ka], self.lo_at[ka])
                };
                let (hi, hi_at) = if self.hi[kb] > self.hi[ka] || self.hi[ka].is_nan() {
                    (self.hi[kb], self.hi_at[kb])
                } else {
                    (self.hi[ka], self.hi_at[ka])
                };
                (self.lo[kj], self.lo_at[kj], self.hi[kj], self.hi_at[kj]) = (lo, lo_at, hi, hi_at);
            }
        }
        self.t0.truncate(m);
        self.t1.truncate(m);
        self.count.truncate(m);
        for v in [&mut self.lo, &mut self.hi] {
            v.truncate(m * w);
        }
        for v in [&mut self.lo_at, &mut self.hi_at] {
            v.truncate(m * w);
        }
        self.per *= 2;
    }
}

impl RowSink for Envelope {
    fn header(&mut self, columns: &[Signal]) {
        let names: Vec<String> = columns.iter().map(|s| s.name.clone()).collect();
        self.header_names(&names);
    }

    fn rows(&mut self, rows: &[f64]) {
        let sw = self.source_width;
        if sw == 0 {
            return;
        }
        for row in rows.chunks_exact(sw) {
            self.scratch[..sw].copy_from_slice(row);
            for (k, f) in self.funcs.iter_mut().enumerate() {
                self.scratch[sw + k] = f(row);
            }
            self.push();
        }
    }
}

/// The rows of a run at the times `from, from + 1/rate, …` (the row whose
/// index is nearest `t / period`), for video frames: `rate` rows per
/// simulated second whatever the control period.
pub struct Sampler {
    rate: f64,
    period: f64,
    next_frame: u64,
    index: u64,
    names: Vec<String>,
    values: Vec<f64>,
}

impl Sampler {
    /// Keep the rows at `k / rate` s for `k ≥ from · rate`, from rows
    /// `period` s apart.
    pub fn new(rate: f64, period: f64, from: f64) -> Sampler {
        Sampler {
            rate,
            period,
            next_frame: (from * rate - 1e-9).ceil().max(0.0) as u64,
            index: 0,
            names: Vec::new(),
            values: Vec::new(),
        }
    }

    fn wanted(&self) -> u64 {
        (self.next_frame as f64 / self.rate / self.period).round() as u64
    }

    /// The rows kept.
    pub fn record(&self) -> Record {
        Record {
            names: self.names.clone(),
            values: self.values.clone(),
        }
    }
}

impl RowSink for Sampler {
    fn header(&mut self, columns: &[Signal]) {
        self.names = columns.iter().map(|s| s.name.clone()).collect();
    }

    fn rows(&mut self, rows: &[f64]) {
        let w = self.names.len().max(1);
        for row in rows.chunks_exact(w) {
            if self.index == self.wanted() {
                self.values.extend_from_slice(row);
                // Frames closer together than rows share the row.
                while self.wanted() <= self.index {
                    self.next_frame += 1;
                }
            }
            self.index += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(names: &[&str], rows: impl IntoIterator<Item = Vec<f64>>) -> Record {
        Record {
            names: names.iter().map(|s| s.to_string()).collect(),
            values: rows.into_iter().flatten().collect(),
        }
    }

    #[test]
    fn a_short_record_passes_unchanged() {
        let r = rec(&["t", "a"], (0..10).map(|i| vec![i as f64, (i * i) as f64]));
        let e = Envelope::of_record(&r, 16, vec![]);
        assert_eq!(e.record(), r);
    }

    #[test]
    fn a_one_sample_spike_survives_any_decimation() {
        // 100 000 rows into 64 buckets: 2^11 rows a bucket.
        let n = 100_000;
        let r = rec(
            &["t", "a", "b"],
            (0..n).map(|i| {
                let spike = if i == 77_777 { 5.0 } else { 0.0 };
                let dip = if i == 12_345 { -3.0 } else { 0.0 };
                vec![i as f64 * 1e-3, spike, (i as f64).sin() + dip]
            }),
        );
        let e = Envelope::of_record(&r, 64, vec![Derived::difference("a", "b")]);
        let out = e.record();
        assert!(out.rows() <= 2 * 64, "{} rows", out.rows());
        assert_eq!(out.names, ["t", "a", "b", "a-b"]);
        let max = |c: &str| out.column(c).unwrap().into_iter().fold(f64::MIN, f64::max);
        let min = |c: &str| out.column(c).unwrap().into_iter().fold(f64::MAX, f64::min);
        assert_eq!(max("a"), 5.0);
        assert_eq!(min("b"), -3.0 + (12_345f64).sin());
        // The derived column is the difference row by row, not of extremes.
        let direct = (0..n)
            .map(|i| {
                let a = if i == 77_777 { 5.0 } else { 0.0 };
                let b = (i as f64).sin() + if i == 12_345 { -3.0 } else { 0.0 };
                a - b
            })
            .fold(f64::MIN, f64::max);
        assert_eq!(max("a-b"), direct);
        // The time column spans the run, in order.
        let t = out.column("t").unwrap();
        assert_eq!((t[0], *t.last().unwrap()), (0.0, (n - 1) as f64 * 1e-3));
        assert!(t.windows(2).all(|w| w[0] <= w[1]));
        // The spike comes after its bucket's minimum: it is the later row.
        let a = out.column("a").unwrap();
        let k = a.iter().position(|&v| v == 5.0).unwrap();
        assert_eq!(k % 2, 1, "the maximum after the minimum in its bucket");
    }

    #[test]
    fn nan_is_kept_only_where_every_value_was_nan() {
        let r = rec(
            &["t", "a"],
            (0..8).map(|i| vec![i as f64, if i < 6 { f64::NAN } else { 1.0 }]),
        );
        let out = Envelope::of_record(&r, 2, vec![]).record();
        let a = out.column("a").unwrap();
        assert!(a[0].is_nan() && a[1].is_nan(), "{a:?}");
        assert_eq!(&a[2..], [1.0, 1.0]);
    }

    #[test]
    fn the_sampler_keeps_the_rows_nearest_the_frame_times() {
        let r = rec(
            &["t", "a"],
            (0..1000).map(|i| vec![i as f64 * 1e-3, i as f64]),
        );
        let mut s = Sampler::new(30.0, 1e-3, 0.5);
        s.header(&[Signal::new("t", "s", ""), Signal::new("a", "1", "")]);
        s.rows(&r.values);
        let a = s.record().column("a").unwrap();
        let expect: Vec<f64> = (15..30).map(|k| (k as f64 / 30.0 / 1e-3).round()).collect();
        assert_eq!(a, expect);
    }
}
