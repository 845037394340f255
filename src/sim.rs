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
                for (i, v) in row.iter().enumerate() {
                    if i > 0 {
                        w.write_all(b",")?;
                    }
                    write!(w, "{v}")?;
                }
                w.write_all(b"\n")?;
            }
            Ok(())
        })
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
