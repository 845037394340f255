//! The files a run writes.

use super::plot;
use super::AppError;
use crate::experiment::TaskRun;
use crate::scenario::{ControllerKind, Scenario};
use crate::sim::{self, Record};
use serde::Serialize;
use std::path::Path;

/// Write a weight log (`[t, ŵ_1 … ŵ_l]` rows) as `weights.csv`.
pub fn write_weights(path: &Path, weights: &[f64], nodes: usize) -> std::io::Result<()> {
    sim::write_atomic(path, |w| {
        let mut header = vec!["t".to_string()];
        header.extend((0..nodes).map(|j| format!("w{j}")));
        writeln!(w, "{}", header.join(","))?;
        if nodes > 0 {
            for row in weights.chunks_exact(nodes + 1) {
                let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
                writeln!(w, "{}", line.join(","))?;
            }
        }
        Ok(())
    })
}

/// Write any serialisable value as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    sim::write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        writeln!(w)
    })
}

/// The rows of a run that `timeseries.csv` holds: every
/// `output.log_every`-th control step.
pub fn logged_record(s: &Scenario, run: &TaskRun) -> Record {
    let mut record = run.result.record.clone();
    let every = s.output.log_every;
    if every > 1 {
        let w = record.names.len();
        record.values = record
            .values
            .chunks_exact(w)
            .step_by(every)
            .flatten()
            .copied()
            .collect();
    }
    record
}

/// Write a task run's files (timeseries, weights, summary, Figs. 4–5) into `out`.
pub fn write_task_outputs(s: &Scenario, run: &TaskRun, out: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(out)?;
    logged_record(s, run).write_csv(&out.join("timeseries.csv"))?;
    write_run_files(s, run, out)
}

/// Write a task run's files other than `timeseries.csv` (weights, summary,
/// Figs. 4–5) into `out`.
pub fn write_run_files(s: &Scenario, run: &TaskRun, out: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(out)?;
    write_weights(&out.join("weights.csv"), &run.weights, run.nodes)?;
    write_json(&out.join("summary.json"), &run.summary)?;
    if s.output.plots && s.controller.kind != ControllerKind::OpenLoop {
        let rec = &run.result.record;
        plot::fig4_tracking(
            &out.join("fig4_tracking.png"),
            rec,
            run.summary.plant.as_str(),
        )?;
        plot::fig5_control(
            &out.join("fig5_control.png"),
            rec,
            &run.weights,
            run.nodes,
            s.robot.torque_limit,
            s.robot.q0.len(),
        )?;
    }
    Ok(())
}
