//! Rows handed out while a run goes, and the CSV file written from them.

use super::table::TableLayout;
use crate::control::Signal;
use std::io::Write;
use std::path::Path;

/// Receives the rows of a [`run_with_sink`](super::run_with_sink) as they are recorded.
pub trait RowSink {
    /// The columns (name, unit, meaning), once, before any rows.
    fn header(&mut self, columns: &[Signal]);
    /// Newly recorded rows, row-major, `names.len()` values each: called
    /// every [`SINK_CHUNK_ROWS`] rows and once at the end with the rest.
    fn rows(&mut self, rows: &[f64]);
    /// The columns of the controller's log
    /// ([`Controller::log_columns`](crate::control::Controller::log_columns)),
    /// once, before any log rows (empty when it keeps none).
    fn log_header(&mut self, _names: &[String]) {}
    /// Newly recorded log rows, handed over with each chunk of rows.
    fn log_rows(&mut self, _rows: &[f64]) {}
}

/// A sink fed the controller's log rows as if they were the rows (so that
/// an [`Envelope`](super::Envelope) of the critic's weights can be kept).
pub struct LogRows<S>(pub S);

impl<S: RowSink> RowSink for LogRows<S> {
    fn header(&mut self, _columns: &[Signal]) {}
    fn rows(&mut self, _rows: &[f64]) {}
    fn log_header(&mut self, names: &[String]) {
        let columns: Vec<Signal> = names
            .iter()
            .map(|n| Signal::new(n.clone(), "1", ""))
            .collect();
        self.0.header(&columns);
    }
    fn log_rows(&mut self, rows: &[f64]) {
        self.0.rows(rows);
    }
}

/// Several sinks fed the same rows, in order.
pub struct Fanout<'a>(pub Vec<&'a mut dyn RowSink>);

impl RowSink for Fanout<'_> {
    fn header(&mut self, columns: &[Signal]) {
        self.0.iter_mut().for_each(|s| s.header(columns));
    }
    fn rows(&mut self, rows: &[f64]) {
        self.0.iter_mut().for_each(|s| s.rows(rows));
    }
    fn log_header(&mut self, names: &[String]) {
        self.0.iter_mut().for_each(|s| s.log_header(names));
    }
    fn log_rows(&mut self, rows: &[f64]) {
        self.0.iter_mut().for_each(|s| s.log_rows(rows));
    }
}

/// Rows per [`RowSink::rows`] call (about 1 s of a 1 kHz run).
pub const SINK_CHUNK_ROWS: usize = 1024;

/// A CSV file written while the run goes: a background thread formats the
/// rows [`run_with_sink`](super::run_with_sink) hands over and appends them to `.<name>.partial`
/// beside `path`, flushed after every chunk, so a crash leaves the data up
/// to the last chunk (≤ [`SINK_CHUNK_ROWS`] rows short) in the partial
/// file. [`CsvStream::finish`] syncs it and renames it to `path`; the
/// bytes equal those of [`Record::write_table`](super::Record::write_table) for the same rows
/// and columns. Keeps every `every`-th row (row 0, `every`, `2·every`, …),
/// and leaves out the columns named in `omit`.
///
/// [`CsvStream::log`] writes the controller's log instead (`weights.csv`):
/// its own column names as they are, every value in shortest round-trip
/// form, as [`Record::write_csv`](super::Record::write_csv) does.
pub struct CsvStream {
    omit: Vec<String>,
    /// Write the log rows, not the rows.
    log: bool,
    /// A log stream whose controller keeps no log writes no file.
    no_log: bool,
    tx: Option<std::sync::mpsc::SyncSender<StreamMsg>>,
    handle: Option<std::thread::JoinHandle<std::io::Result<()>>>,
    partial: std::path::PathBuf,
    path: std::path::PathBuf,
}

enum StreamMsg {
    /// The layout (`None`: the names as they are, values unchanged) and the
    /// full row width.
    Header((Option<TableLayout>, Vec<String>)),
    Rows(Vec<f64>),
}

impl CsvStream {
    /// Start a stream to `path` keeping every `every`-th row (≥ 1) and
    /// every column not named in `omit`.
    pub fn create(path: &Path, every: usize, omit: &[String]) -> std::io::Result<CsvStream> {
        Self::start(path, every, omit, false)
    }

    /// Start a stream of the controller's log rows to `path`; no file is
    /// left when the controller keeps no log.
    pub fn log(path: &Path) -> std::io::Result<CsvStream> {
        Self::start(path, 1, &[], true)
    }

    fn start(path: &Path, every: usize, omit: &[String], log: bool) -> std::io::Result<CsvStream> {
        let omit = omit.to_vec();
        let partial = super::io::partial_path(path);
        let file = std::fs::File::create(&partial)?;
        // A few chunks in flight: a writer slower than the run holds it back
        // rather than letting the queue grow (each chunk is a second of rows).
        let (tx, rx) = std::sync::mpsc::sync_channel::<StreamMsg>(4);
        let every = every.max(1);
        let handle = std::thread::spawn(move || -> std::io::Result<()> {
            let mut w = std::io::BufWriter::new(file);
            let mut width = 0usize;
            let mut index = 0usize;
            let mut layout = None;
            for msg in rx {
                match msg {
                    StreamMsg::Header((l, names)) => {
                        width = names.len();
                        match &l {
                            Some(l) => l.write_header(&mut w)?,
                            None => writeln!(w, "{}", names.join(","))?,
                        }
                        layout = l;
                    }
                    StreamMsg::Rows(values) => {
                        for row in values.chunks_exact(width.max(1)) {
                            if index % every == 0 {
                                match &layout {
                                    Some(l) => l.write_row(&mut w, row)?,
                                    None => super::record::write_csv_row(&mut w, row)?,
                                }
                            }
                            index += 1;
                        }
                    }
                }
                w.flush()?;
            }
            w.into_inner().map_err(|e| e.into_error())?.sync_all()
        });
        Ok(CsvStream {
            omit,
            log,
            no_log: log,
            tx: Some(tx),
            handle: Some(handle),
            partial,
            path: path.to_path_buf(),
        })
    }

    /// Wait for the writer, then move the file to its final name. On error
    /// the partial file is left for inspection and the error returned.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.tx = None;
        let r = match self.handle.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("CSV writer thread panicked"))),
            None => Ok(()),
        };
        r?;
        if self.no_log {
            return std::fs::remove_file(&self.partial);
        }
        std::fs::rename(&self.partial, &self.path)
    }

    fn send(&mut self, msg: StreamMsg) {
        // A writer that failed has hung up; `finish` reports its error.
        if let Some(tx) = &self.tx {
            if tx.send(msg).is_err() {
                self.tx = None;
            }
        }
    }
}

impl RowSink for CsvStream {
    fn header(&mut self, columns: &[Signal]) {
        if !self.log {
            let layout = TableLayout::new(columns, &self.omit);
            let names = columns.iter().map(|s| s.name.clone()).collect();
            self.send(StreamMsg::Header((Some(layout), names)));
        }
    }
    fn rows(&mut self, rows: &[f64]) {
        if !self.log {
            self.send(StreamMsg::Rows(rows.to_vec()));
        }
    }
    fn log_header(&mut self, names: &[String]) {
        if self.log && !names.is_empty() {
            self.no_log = false;
            self.send(StreamMsg::Header((None, names.to_vec())));
        }
    }
    fn log_rows(&mut self, rows: &[f64]) {
        if self.log {
            self.send(StreamMsg::Rows(rows.to_vec()));
        }
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        // Not finished (an error path): stop the writer; the partial file
        // keeps what was written.
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
