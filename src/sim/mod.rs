//! The runner: drives any [`Plant`] with any [`Controller`] at the plant's
//! control period and records every signal.
//!
//! One row per control step (or every k-th): the observation at the start of
//! the period, the command computed from it, the torque the actuator applied,
//! and the controller's own signals. Rows go to [`RowSink`]s in chunks of
//! [`SINK_CHUNK_ROWS`] as the run goes (a file stream, the online
//! [`Summariser`](crate::analysis::Summariser), a bounded [`Envelope`] for
//! plots); the run keeps them all in [`RunResult::record`] only when
//! [`RunOptions::keep_record`] asks, so a run without it holds one chunk,
//! whatever its length.

#[cfg(feature = "arrow")]
mod arrow;
mod cancel;
pub mod envelope;
mod io;
mod record;
mod splitmix;
mod stream;
mod table;

#[cfg(feature = "arrow")]
pub use arrow::ArrowStream;
pub use cancel::CancelToken;
pub use envelope::{Envelope, Sampler, ENVELOPE_BUCKETS, ENVELOPE_MAX_VALUES};
pub use io::{partial_path, write_atomic};
pub use record::{MissingSignal, Record};
pub use splitmix::SplitMix64;
pub use stream::{CsvStream, Fanout, LogRows, RowSink, SINK_CHUNK_ROWS};
pub use table::{column_label, TableLayout};

use crate::control::{Controller, Signal};
use crate::plant::{Plant, PlantError};

/// Runner settings.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Simulated duration, s (> 0).
    pub duration: f64,
    /// Record every k-th step, ≥ 1 (default 1).
    pub log_every: usize,
    /// A joint speed above this stops the run as diverged, rad/s (default 100).
    pub max_joint_speed: f64,
    /// Stops the run from outside (default: a token nobody cancels).
    pub cancel: CancelToken,
    /// Keep every recorded row (and the controller's log) in
    /// [`RunResult`] (default `true`). Without it the rows only reach the
    /// sinks, and memory does not grow with the run's length.
    pub keep_record: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            duration: 2.0,
            log_every: 1,
            max_joint_speed: 100.0,
            cancel: CancelToken::new(),
            keep_record: true,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Every recorded signal; no rows when [`RunOptions::keep_record`] was
    /// off (the sinks had them).
    pub record: Record,
    /// The controller's log of slow internal state (the critic's weights,
    /// [`Controller::log_columns`]); no rows when [`RunOptions::keep_record`]
    /// was off, no columns for controllers without one.
    pub log: Record,
    /// Rows recorded (handed to the sinks), whether kept or not.
    pub rows: u64,
    /// The record's columns with their units and meanings, in order.
    pub columns: Vec<Signal>,
    /// Control steps taken.
    pub steps: u64,
    /// `true` if the run reached its duration.
    pub completed: bool,
    /// Why it stopped early (`None` if completed).
    pub stop_reason: Option<String>,
    /// Wall-clock time of the loop, s.
    pub wall_time_s: f64,
}

/// The signals the runner records for `n` joints before the controller's:
/// the observation at the start of each control period, the command and
/// the torque the actuator applied over it.
pub fn base_signals(n: usize) -> Vec<Signal> {
    let mut v = vec![Signal::new(
        "t",
        "s",
        "time at the start of the control period",
    )];
    let per_joint: [(&str, &'static str, &'static str); 4] = [
        ("q", "rad", "joint angle"),
        ("qd", "rad/s", "joint rate"),
        ("tau_cmd", "N·m", "torque commanded by the controller"),
        (
            "tau",
            "N·m",
            "torque the actuator applied (after its bound ±A, delay)",
        ),
    ];
    for (prefix, unit, meaning) in per_joint {
        v.extend((0..n).map(|i| Signal::new(format!("{prefix}{i}"), unit, meaning)));
    }
    v.extend([
        Signal::new("x", "m", "end-effector position x, world"),
        Signal::new("y", "m", "end-effector position y, world"),
        Signal::new("z", "m", "end-effector position z, world"),
        Signal::new("vx", "m/s", "end-effector velocity x, world"),
        Signal::new("vy", "m/s", "end-effector velocity y, world"),
        Signal::new("vz", "m/s", "end-effector velocity z, world"),
        Signal::new("fx", "N", "sensed interaction force on the arm x, world"),
        Signal::new("fy", "N", "sensed interaction force on the arm y, world"),
        Signal::new("fz", "N", "sensed interaction force on the arm z, world"),
        Signal::new(
            "contact",
            "1",
            "1 while the end effector touches the surface, else 0",
        ),
        Signal::new(
            "surface_x",
            "m",
            "offset of the surface face along its normal, x0 for the paper's wall (moves on Rapier's plate)",
        ),
    ]);
    v
}

/// The signals the runner records after [`base_signals`] when the plant
/// observes them: `link_contact` with link collisions on
/// ([`Observation::link_contacts`](crate::plant::Observation::link_contacts)).
pub fn link_signals(link_collisions: bool) -> Vec<Signal> {
    if link_collisions {
        vec![Signal::new(
            "link_contact",
            "1",
            "bodies whose link shapes touch the surface, bit b for joint b's body (0: none)",
        )]
    } else {
        Vec::new()
    }
}

/// Drive `plant` with `controller` for `opts.duration` seconds.
///
/// Stops early, with `completed = false` and a `stop_reason` naming the
/// signal and time, when the plant reports divergence, or when a command,
/// a joint angle or a joint speed is non-finite or a speed exceeds
/// `opts.max_joint_speed`, or when `opts.cancel` is cancelled; rows up to
/// the stop are kept.
pub fn run(plant: &mut dyn Plant, controller: &mut dyn Controller, opts: &RunOptions) -> RunResult {
    run_with_sink(plant, controller, opts, None)
}

/// [`run`], handing the recorded rows to `sink` as they accumulate (every
/// [`SINK_CHUNK_ROWS`] rows, and the rest at the end), and the
/// controller's log rows drained at the same moments.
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
    let mut columns = base_signals(n);
    let links = plant.observation().link_contacts.is_some();
    columns.extend(link_signals(links));
    let base = columns.len();
    columns.extend(controller.signals());
    let names: Vec<String> = columns.iter().map(|s| s.name.clone()).collect();
    let log_names = controller.log_columns();
    let width = names.len();
    let kept_rows = if opts.keep_record {
        (steps / log_every + 1) as usize
    } else {
        SINK_CHUNK_ROWS
    };
    // `values`: rows not yet handed to the sink from `sent` on (all rows
    // when kept); `log`: the controller's log likewise from `log_sent`.
    let mut values = Vec::with_capacity(width * kept_rows);
    let mut log = Vec::new();
    let (mut sent, mut log_sent) = (0usize, 0usize);
    let mut rows = 0u64;
    let mut row = vec![0.0; width];
    let mut tau = vec![0.0; n];
    if let Some(k) = sink.as_deref_mut() {
        k.header(&columns);
        k.log_header(&log_names);
    }
    let start = std::time::Instant::now();
    let mut stop_reason = None;
    let mut taken = 0;
    for k in 0..steps {
        let obs = plant.observation();
        if k % 64 == 0 && opts.cancel.is_cancelled() {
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
            if links {
                row[o + 11] = obs.link_contacts.unwrap_or(0) as f64;
            }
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
                rows += 1;
            }
            break;
        }
        taken += 1;
        if logging {
            row[1 + 3 * n..1 + 4 * n].copy_from_slice(plant.applied_torque());
            values.extend_from_slice(&row);
            rows += 1;
            if values.len() - sent >= SINK_CHUNK_ROWS * width {
                let chunk = Chunk {
                    values: &mut values,
                    log: &mut log,
                    sent: &mut sent,
                    log_sent: &mut log_sent,
                };
                chunk.flush(controller, sink.as_deref_mut(), opts.keep_record);
            }
        }
    }
    let chunk = Chunk {
        values: &mut values,
        log: &mut log,
        sent: &mut sent,
        log_sent: &mut log_sent,
    };
    chunk.flush(controller, sink, opts.keep_record);
    RunResult {
        record: Record { names, values },
        log: Record {
            names: log_names,
            values: log,
        },
        rows,
        columns,
        steps: taken,
        completed: stop_reason.is_none(),
        stop_reason,
        wall_time_s: start.elapsed().as_secs_f64(),
    }
}

/// The rows and log rows of a run not yet handed to the sink (from `sent`
/// and `log_sent` on).
struct Chunk<'a> {
    values: &'a mut Vec<f64>,
    log: &'a mut Vec<f64>,
    sent: &'a mut usize,
    log_sent: &'a mut usize,
}

impl Chunk<'_> {
    /// Drain the controller's log, hand the new rows to `sink`, and forget
    /// them unless `keep`.
    fn flush(
        self,
        controller: &mut dyn Controller,
        sink: Option<&mut (dyn RowSink + '_)>,
        keep: bool,
    ) {
        controller.drain_log(self.log);
        if let Some(k) = sink {
            if self.values.len() > *self.sent {
                k.rows(&self.values[*self.sent..]);
            }
            if self.log.len() > *self.log_sent {
                k.log_rows(&self.log[*self.log_sent..]);
            }
        }
        if keep {
            (*self.sent, *self.log_sent) = (self.values.len(), self.log.len());
        } else {
            self.values.clear();
            self.log.clear();
        }
    }
}

fn check_state(obs: &crate::plant::Observation, max_speed: f64) -> Option<String> {
    // A sensor reading that is not finite (an absurd noise level, a solver
    // blow-up) would reach the controller and the record as NaN.
    for (name, v) in [
        ("fx", obs.force.x),
        ("fy", obs.force.y),
        ("fz", obs.force.z),
    ] {
        if !v.is_finite() {
            return Some(format!(
                "sensed force {name} is not finite at t = {:.4} s",
                obs.t
            ));
        }
    }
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
