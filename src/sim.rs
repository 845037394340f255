//! The runner: drives any [`Plant`] with any [`Controller`] at the plant's
//! control period and records every signal.
//!
//! One row per control step (or every k-th): the observation at the start of
//! the period, the command computed from it, the torque the actuator applied,
//! and the controller's own signals. The loop allocates nothing: the record
//! is a preallocated row-major `Vec<f64>`.

use crate::control::Controller;
use crate::plant::{Plant, PlantError};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Process-wide stop request (set by a Ctrl-C handler through
/// [`request_stop`]); every [`run`] polls it every 64 control steps.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

/// Ask every [`run`] in progress (and every later one) to stop at its next
/// check: it ends with `completed = false` and the stop reason
/// `interrupted at t = … s`, keeping the rows recorded so far. Safe to call
/// from a signal handler thread.
pub fn request_stop() {
    STOP_REQUESTED.store(true, Ordering::Relaxed);
}

/// Whether [`request_stop`] has been called (and not [`clear_stop`]).
pub fn stop_requested() -> bool {
    STOP_REQUESTED.load(Ordering::Relaxed)
}

/// Withdraw a stop request.
pub fn clear_stop() {
    STOP_REQUESTED.store(false, Ordering::Relaxed);
}

/// Runner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Simulated duration, s (> 0).
    pub duration: f64,
    /// Record every k-th step, ≥ 1 (default 1).
    pub log_every: usize,
    /// A joint speed above this stops the run as diverged, rad/s (default 100).
    pub max_joint_speed: f64,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            duration: 2.0,
            log_every: 1,
            max_joint_speed: 100.0,
        }
    }
}

/// Recorded signals: named columns, row-major values.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Column names.
    pub names: Vec<String>,
    /// Values, `rows × names.len()`, row-major.
    pub values: Vec<f64>,
}

impl Record {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        if self.names.is_empty() {
            0
        } else {
            self.values.len() / self.names.len()
        }
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column's values (copied), or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.column_index(name)?;
        let w = self.names.len();
        Some(self.values.chunks_exact(w).map(|r| r[c]).collect())
    }

    /// One row.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.names.len();
        &self.values[i * w..(i + 1) * w]
    }

    /// Write as CSV (header + rows, shortest round-trip float formatting) to
    /// `path`, through a temporary file in the same folder renamed at the
    /// end, so no half-written file is ever left under the final name.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        write_atomic(path, |w| {
            writeln!(w, "{}", self.names.join(","))?;
            for row in self.values.chunks_exact(self.names.len()) {
                write_csv_row(w, row)?;
            }
            Ok(())
        })
    }
}

/// One CSV line of values (shortest round-trip formatting), as
/// [`Record::write_csv`] and [`CsvStream`] write them.
fn write_csv_row(w: &mut dyn Write, row: &[f64]) -> std::io::Result<()> {
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{v}")?;
    }
    w.write_all(b"\n")
}

/// Receives the rows of a [`run_with_sink`] as they are recorded.
pub trait RowSink {
    /// The column names, once, before any rows.
    fn header(&mut self, names: &[String]);
    /// Newly recorded rows, row-major, `names.len()` values each: called
    /// every [`SINK_CHUNK_ROWS`] rows and once at the end with the rest.
    fn rows(&mut self, rows: &[f64]);
}

/// Rows per [`RowSink::rows`] call (about 1 s of a 1 kHz run).
pub const SINK_CHUNK_ROWS: usize = 1024;

/// A CSV file written while the run goes: a background thread formats the
/// rows [`run_with_sink`] hands over and appends them to `.<name>.partial`
/// beside `path`, flushed after every chunk, so a crash leaves the data up
/// to the last chunk (≤ [`SINK_CHUNK_ROWS`] rows short) in the partial
/// file. [`CsvStream::finish`] syncs it and renames it to `path`; the
/// bytes equal those of [`Record::write_csv`] for the same rows. Keeps
/// every `every`-th row (row 0, `every`, `2·every`, …).
pub struct CsvStream {
    tx: Option<std::sync::mpsc::SyncSender<StreamMsg>>,
    handle: Option<std::thread::JoinHandle<std::io::Result<()>>>,
    partial: std::path::PathBuf,
    path: std::path::PathBuf,
}

enum StreamMsg {
    Header(Vec<String>),
    Rows(Vec<f64>),
}

impl CsvStream {
    /// Start a stream to `path` keeping every `every`-th row (≥ 1).
    pub fn create(path: &Path, every: usize) -> std::io::Result<CsvStream> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_else(|| "stream.csv".into());
        let partial = path.with_file_name(format!(".{name}.partial"));
        let file = std::fs::File::create(&partial)?;
        let (tx, rx) = std::sync::mpsc::sync_channel::<StreamMsg>(64);
        let every = every.max(1);
        let handle = std::thread::spawn(move || -> std::io::Result<()> {
            let mut w = std::io::BufWriter::new(file);
            let mut width = 0usize;
            let mut index = 0usize;
            for msg in rx {
                match msg {
                    StreamMsg::Header(names) => {
                        width = names.len();
                        writeln!(w, "{}", names.join(","))?;
                    }
                    StreamMsg::Rows(values) => {
                        for row in values.chunks_exact(width.max(1)) {
                            if index % every == 0 {
                                write_csv_row(&mut w, row)?;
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
    fn header(&mut self, names: &[String]) {
        self.send(StreamMsg::Header(names.to_vec()));
    }
    fn rows(&mut self, rows: &[f64]) {
        self.send(StreamMsg::Rows(rows.to_vec()));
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

/// Write a file atomically: `fill` writes into `<path>.tmp`, which is then
/// renamed to `path`. On error the temporary is removed.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Every recorded signal.
    pub record: Record,
    /// Control steps taken.
    pub steps: u64,
    /// `true` if the run reached its duration.
    pub completed: bool,
    /// Why it stopped early (`None` if completed).
    pub stop_reason: Option<String>,
    /// Wall-clock time of the loop, s.
    pub wall_time_s: f64,
}

/// Column names the runner records for `n` joints before the controller's.
pub fn base_columns(n: usize) -> Vec<String> {
    let mut names = vec!["t".to_string()];
    for prefix in ["q", "qd", "tau_cmd", "tau"] {
        names.extend((0..n).map(|i| format!("{prefix}{i}")));
    }
    for s in [
        "x",
        "y",
        "z",
        "vx",
        "vy",
        "vz",
        "fx",
        "fy",
        "fz",
        "contact",
        "surface_x",
    ] {
        names.push(s.to_string());
    }
    names
}

/// Drive `plant` with `controller` for `opts.duration` seconds.
///
/// Stops early, with `completed = false` and a `stop_reason` naming the
/// signal and time, when the plant reports divergence, or when a command,
/// a joint angle or a joint speed is non-finite or a speed exceeds
/// `opts.max_joint_speed`, or when [`request_stop`] was called; rows up to
/// the stop are kept.
pub fn run(plant: &mut dyn Plant, controller: &mut dyn Controller, opts: &RunOptions) -> RunResult {
    run_with_sink(plant, controller, opts, None)
}

/// [`run`], handing the recorded rows to `sink` as they accumulate (every
/// [`SINK_CHUNK_ROWS`] rows, and the rest at the end).
pub fn run_with_sink(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    opts: &RunOptions,
    mut sink: Option<&mut dyn RowSink>,
) -> RunResult {
    let n = plant.dof();
    let dt = plant.control_period();
    let steps = (opts.duration / dt).round().max(0.0) as u64;
    let log_every = opts.log_every.max(1) as u64;
    let mut names = base_columns(n);
    let base = names.len();
    let extra = controller.signal_names();
    names.extend(extra.iter().cloned());
    let width = names.len();
    let mut values = Vec::with_capacity(width * (steps / log_every + 1) as usize);
    let mut row = vec![0.0; width];
    let mut tau = vec![0.0; n];
    if let Some(k) = sink.as_deref_mut() {
        k.header(&names);
    }
    let mut sent = 0usize;
    let start = std::time::Instant::now();
    let mut stop_reason = None;
    let mut taken = 0;
    for k in 0..steps {
        let obs = plant.observation();
        if k % 64 == 0 && stop_requested() {
            stop_reason = Some(format!("interrupted at t = {:.4} s", obs.t));
            break;
        }
        if let Some(reason) = check_state(obs, opts.max_joint_speed) {
            stop_reason = Some(reason);
            break;
        }
        controller.compute(obs, &mut tau);
        if let Some(i) = tau.iter().position(|v| !v.is_finite()) {
            stop_reason = Some(format!(
                "torque command tau_cmd{i} is not finite at t = {:.4} s",
                obs.t
            ));
            break;
        }
        let logging = k % log_every == 0;
        if logging {
            row[0] = obs.t;
            row[1..1 + n].copy_from_slice(&obs.q);
            row[1 + n..1 + 2 * n].copy_from_slice(&obs.qd);
            row[1 + 2 * n..1 + 3 * n].copy_from_slice(&tau);
            let o = 1 + 4 * n;
            row[o..o + 3].copy_from_slice(obs.ee_position.as_slice());
            row[o + 3..o + 6].copy_from_slice(obs.ee_velocity.as_slice());
            row[o + 6..o + 9].copy_from_slice(obs.force.as_slice());
            row[o + 9] = if obs.contact { 1.0 } else { 0.0 };
            row[o + 10] = obs.surface_x;
            controller.write_signals(&mut row[base..]);
        }
        if let Err(e) = plant.step(&tau) {
            stop_reason = Some(match e {
                PlantError::Diverged { signal, t } => format!("{signal} at t = {t:.4} s"),
                other => other.to_string(),
            });
            if logging {
                row[1 + 3 * n..1 + 4 * n].fill(f64::NAN);
                values.extend_from_slice(&row);
            }
            break;
        }
        taken += 1;
        if logging {
            row[1 + 3 * n..1 + 4 * n].copy_from_slice(plant.applied_torque());
            values.extend_from_slice(&row);
            if let Some(k) = sink.as_deref_mut() {
                if values.len() - sent >= SINK_CHUNK_ROWS * width {
                    k.rows(&values[sent..]);
                    sent = values.len();
                }
            }
        }
    }
    if let Some(k) = sink {
        if values.len() > sent {
            k.rows(&values[sent..]);
        }
    }
    RunResult {
        record: Record { names, values },
        steps: taken,
        completed: stop_reason.is_none(),
        stop_reason,
        wall_time_s: start.elapsed().as_secs_f64(),
    }
}

fn check_state(obs: &crate::plant::Observation, max_speed: f64) -> Option<String> {
    for (i, (q, qd)) in obs.q.iter().zip(&obs.qd).enumerate() {
        if !q.is_finite() {
            return Some(format!(
                "joint angle q{i} is not finite at t = {:.4} s",
                obs.t
            ));
        }
        if !qd.is_finite() || qd.abs() > max_speed {
            return Some(format!(
                "joint speed qd{i} = {qd:.3e} rad/s exceeds the bound {max_speed} rad/s at t = {:.4} s",
                obs.t
            ));
        }
    }
    None
}
