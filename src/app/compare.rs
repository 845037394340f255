//! `adpsim compare` and `adpsim demo`: one scenario on both plants.

use super::output::{run_into_folder, write_json, FolderRun};
use super::plot;
use super::AppError;
use crate::analysis::{Affine, JointDifference, Summary, TaskSignal};
use crate::control::SinusoidTorque;
use crate::experiment;
use crate::plant::PlantKind;
use crate::scenario::Scenario;
use crate::setup;
use crate::sim::{self, CancelToken, RunResult};
use serde::Serialize;
use std::path::Path;

/// One plant's part of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PlantSummary {
    /// `analytic` or `rapier`.
    pub plant: String,
    /// Steps taken.
    pub steps: u64,
    /// Reached the end.
    pub completed: bool,
    /// Why not, if not.
    pub stop_reason: Option<String>,
    /// Final joint angles, rad.
    pub q_final: Vec<f64>,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

/// `comparison.json` of the open-loop demo.
#[derive(Debug, Clone, Serialize)]
pub struct DemoComparison {
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Largest `|q_rapier − q_analytic|` over all steps and joints, rad.
    pub max_joint_angle_difference_rad: f64,
    /// RMS of the same over all steps and joints, rad.
    pub rms_joint_angle_difference_rad: f64,
    /// Each plant.
    pub plants: Vec<PlantSummary>,
}

fn summarise(plant: PlantKind, r: &RunResult, q_final: Vec<f64>, duration: f64) -> PlantSummary {
    PlantSummary {
        plant: plant.as_str().into(),
        steps: r.steps,
        completed: r.completed,
        stop_reason: r.stop_reason.clone(),
        q_final,
        wall_time_s: r.wall_time_s,
        real_time_factor: duration / r.wall_time_s.max(1e-12),
    }
}

/// Hands chosen columns of every row to the thread that compares two runs
/// going side by side, a chunk at a time through a bounded channel: the
/// time, the task-frame signals of [`plot::comparison_signals`] (computed
/// from the row's world columns in `frame`), the joint angles.
struct ChannelSink {
    want: Vec<String>,
    frame: crate::control::TaskFrame,
    idx: Vec<Pick>,
    width: usize,
    tx: std::sync::mpsc::SyncSender<Vec<f64>>,
}

/// Where a compared value comes from.
enum Pick {
    Column(usize),
    Task(Affine),
    /// Not in the run's columns: NaN.
    Missing,
}

impl sim::RowSink for ChannelSink {
    fn header(&mut self, columns: &[crate::control::Signal]) {
        self.width = columns.len();
        let names: Vec<String> = columns.iter().map(|c| c.name.clone()).collect();
        // Both plants record the runner's columns; a missing one reads NaN.
        self.idx = self
            .want
            .iter()
            .map(|w| {
                match TaskSignal::ALL.into_iter().find(|s| s.name() == w) {
                    Some(s) => Affine::new(s, &self.frame, &names).map(Pick::Task),
                    None => names.iter().position(|c| c == w).map(Pick::Column),
                }
                .unwrap_or(Pick::Missing)
            })
            .collect();
    }

    fn rows(&mut self, rows: &[f64]) {
        let mut chunk = Vec::with_capacity(rows.len() / self.width.max(1) * self.idx.len());
        for row in rows.chunks_exact(self.width.max(1)) {
            chunk.extend(self.idx.iter().map(|p| match p {
                Pick::Column(i) => row[*i],
                Pick::Task(a) => a.eval(row),
                Pick::Missing => f64::NAN,
            }));
        }
        // The comparer hung up only if it failed; the run goes on.
        let _ = self.tx.send(chunk);
    }
}

/// What the comparison of two runs side by side found.
struct Paired {
    joints: JointDifference,
    /// `b − a` of every compared signal, bounded for the plot (`t` is a's).
    diff: sim::Envelope,
    /// Each run's last row of the compared columns.
    last: [Vec<f64>; 2],
}

/// Pair the rows of two runs as they arrive (`[t, c_n, f_n, q0 …]` each, see
/// [`plot::comparison_signals`]): the joint difference and the difference
/// envelope over every common row; the rows of the longer run past the
/// shorter's end are read and only their last kept.
fn pair_rows(rx: [std::sync::mpsc::Receiver<Vec<f64>>; 2], n: usize) -> Paired {
    let m = 3 + n;
    let mut names = vec!["t".to_string()];
    names.extend(plot::comparison_signals(n));
    let columns: Vec<crate::control::Signal> = names
        .iter()
        .map(|c| crate::control::Signal::new(c.clone(), "", ""))
        .collect();
    let mut diff = sim::Envelope::new(sim::ENVELOPE_BUCKETS, vec![]);
    sim::RowSink::header(&mut diff, &columns);
    let mut joints = JointDifference::default();
    let mut buf: [std::collections::VecDeque<f64>; 2] = Default::default();
    let mut open = [true, true];
    let mut last = [Vec::new(), Vec::new()];
    let mut row = [vec![0.0; m], vec![0.0; m]];
    let mut d = vec![0.0; m];
    loop {
        for j in 0..2 {
            if open[j] && buf[j].is_empty() {
                match rx[j].recv() {
                    Ok(chunk) => buf[j].extend(chunk),
                    Err(_) => open[j] = false,
                }
            }
        }
        if buf[0].is_empty() && buf[1].is_empty() && !open[0] && !open[1] {
            break;
        }
        while buf[0].len() >= m && buf[1].len() >= m {
            for j in 0..2 {
                for v in row[j].iter_mut() {
                    *v = buf[j].pop_front().unwrap_or(f64::NAN);
                }
            }
            joints.add(&row[0][3..], &row[1][3..]);
            d[0] = row[0][0];
            for c in 1..m {
                d[c] = row[1][c] - row[0][c];
            }
            sim::RowSink::rows(&mut diff, &d);
            for j in 0..2 {
                last[j].clone_from(&row[j]);
            }
        }
        // One run has ended: the other's rows have no partner.
        for j in 0..2 {
            if !open[1 - j] && buf[1 - j].len() < m {
                while buf[j].len() >= m {
                    last[j] = buf[j].drain(..m).collect();
                }
                if !open[j] {
                    buf[j].clear();
                }
            }
        }
    }
    Paired { joints, diff, last }
}

/// The columns a side-by-side comparison reads from each run.
fn compared_columns(n: usize) -> Vec<String> {
    let mut v = vec!["t".to_string()];
    v.extend(plot::comparison_signals(n));
    v
}

fn channel(
    n: usize,
    frame: crate::control::TaskFrame,
) -> (ChannelSink, std::sync::mpsc::Receiver<Vec<f64>>) {
    let (tx, rx) = std::sync::mpsc::sync_channel(4);
    let sink = ChannelSink {
        want: compared_columns(n),
        frame,
        idx: Vec::new(),
        width: 0,
        tx,
    };
    (sink, rx)
}

/// A thread's panic as an error.
fn joined<T>(r: std::thread::Result<Result<T, AppError>>) -> Result<T, AppError> {
    r.unwrap_or_else(|_| Err(AppError::Usage("a plant's run panicked".into())))
}

/// The open-loop demo: the scenario's torque profile, no contact, on both
/// plants side by side; streams `timeseries_<plant>.csv` and writes
/// `comparison.json` into `out`.
pub fn demo(
    scenario: &Scenario,
    out: &Path,
    cancel: &CancelToken,
) -> Result<DemoComparison, AppError> {
    let model = setup::load_model(scenario)?;
    let n = model.dof();
    let mut s = scenario.clone();
    s.surface.enabled = false;
    let mut opts = setup::run_options(&s, s.timing.duration, cancel);
    opts.keep_record = false;
    std::fs::create_dir_all(out)?;
    let kinds = [PlantKind::Analytic, PlantKind::Rapier];
    let frame = setup::task_frame(&s);
    let (sinks, rxs): (Vec<_>, Vec<_>) = (0..2).map(|_| channel(n, frame)).unzip();
    let rx: [_; 2] = rxs
        .try_into()
        .map_err(|_| AppError::Usage("channels".into()))?;
    let (results, paired) = std::thread::scope(|sc| {
        let handles: Vec<_> = kinds
            .into_iter()
            .zip(sinks)
            .map(|(kind, mut link)| {
                let (s, model, opts) = (&s, &model, &opts);
                sc.spawn(move || -> Result<RunResult, AppError> {
                    let mut plant = setup::build_plant(s, kind, model)?;
                    let mut ctrl = SinusoidTorque {
                        terms: s.open_loop.terms.clone(),
                    };
                    let path = out.join(format!("timeseries_{}.csv", kind.as_str()));
                    let mut csv =
                        sim::CsvStream::create(&path, 1, &setup::constant_columns(model))?;
                    let r = sim::run_with_sink(
                        plant.as_mut(),
                        &mut ctrl,
                        opts,
                        Some(&mut sim::Fanout(vec![&mut csv, &mut link])),
                    );
                    drop(link);
                    csv.finish()?;
                    Ok(r)
                })
            })
            .collect();
        let paired = pair_rows(rx, n);
        let results: Vec<_> = handles.into_iter().map(|h| joined(h.join())).collect();
        (results, paired)
    });
    let results = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    let (max, rms) = paired.joints.result().ok_or_else(|| {
        AppError::Usage("the two plants recorded no common rows to compare".into())
    })?;
    let q_final = |j: usize| {
        paired.last[j]
            .get(3..)
            .map(<[f64]>::to_vec)
            .unwrap_or_default()
    };
    let cmp = DemoComparison {
        duration_s: opts.duration,
        control_period_s: s.timing.control_period,
        max_joint_angle_difference_rad: max,
        rms_joint_angle_difference_rad: rms,
        plants: kinds
            .iter()
            .zip(&results)
            .enumerate()
            .map(|(j, (k, r))| summarise(*k, r, q_final(j), opts.duration))
            .collect(),
    };
    write_json(&out.join("comparison.json"), &cmp)?;
    Ok(cmp)
}

/// `comparison.json` of `adpsim compare`.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The gain both plants used.
    pub ke: [f64; 2],
    /// Largest `|q_rapier − q_analytic|` over all steps and joints, rad.
    pub max_joint_angle_difference_rad: f64,
    /// RMS of the same, rad.
    pub rms_joint_angle_difference_rad: f64,
    /// Each plant's summary, analytic first.
    pub plants: Vec<Summary>,
}

/// `adpsim compare`: the same scenario (and gain) on both plants, side by
/// side on two threads, each streaming into its folder (`out/analytic`,
/// `out/rapier`) while a third pairs their rows, so that memory does not
/// grow with the run's length.
pub fn compare(s: &Scenario, out: &Path, cancel: &CancelToken) -> Result<Comparison, AppError> {
    let model = setup::load_model(s)?;
    let n = model.dof();
    // A learnt gain is learnt once, on the physics engine, and used on both.
    let (k, learned) = experiment::resolve_gain(s, PlantKind::Rapier, &model, cancel)?;
    std::fs::create_dir_all(out)?;
    let kinds = [PlantKind::Analytic, PlantKind::Rapier];
    let frame = setup::task_frame(s);
    let (sinks, rxs): (Vec<_>, Vec<_>) = (0..2).map(|_| channel(n, frame)).unzip();
    let rx: [_; 2] = rxs
        .try_into()
        .map_err(|_| AppError::Usage("channels".into()))?;
    let (runs, paired) = std::thread::scope(|sc| {
        let handles: Vec<_> = kinds
            .into_iter()
            .zip(sinks)
            .map(|(kind, mut link)| {
                let (model, learned) = (&model, learned.clone());
                sc.spawn(move || {
                    let r = run_into_folder(
                        s,
                        kind,
                        model,
                        (k, learned),
                        cancel,
                        &out.join(kind.as_str()),
                        None,
                        Some(&mut link),
                    );
                    drop(link);
                    r
                })
            })
            .collect();
        let paired = pair_rows(rx, n);
        let runs: Vec<_> = handles.into_iter().map(|h| joined(h.join())).collect();
        (runs, paired)
    });
    let runs = runs.into_iter().collect::<Result<Vec<FolderRun>, _>>()?;
    let (max, rms) = paired.joints.result().ok_or_else(|| {
        AppError::Usage("the two plants recorded no common rows to compare".into())
    })?;
    let cmp = Comparison {
        ke: k,
        max_joint_angle_difference_rad: max,
        rms_joint_angle_difference_rad: rms,
        plants: runs.iter().map(|r| r.run.summary.clone()).collect(),
    };
    write_json(&out.join("comparison.json"), &cmp)?;
    if s.output.plots {
        plot::comparison(
            &out.join("comparison.png"),
            ("analytic", &runs[0].plot),
            ("rapier", &runs[1].plot),
            &paired.diff.record(),
            n,
            &frame,
        )?;
    }
    Ok(cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows `[t, c_n, f_n, q0]` of one joint, sent in chunks of `chunk` rows.
    fn send(rows: &[[f64; 4]], chunk: usize) -> std::sync::mpsc::Receiver<Vec<f64>> {
        let (tx, rx) = std::sync::mpsc::sync_channel(1000);
        for c in rows.chunks(chunk) {
            tx.send(c.iter().flatten().copied().collect()).unwrap();
        }
        rx
    }

    #[test]
    fn rows_pair_across_chunks_and_a_longer_run_keeps_only_its_last_row() {
        let a: Vec<[f64; 4]> = (0..7).map(|i| [i as f64, 0.1, 0.0, i as f64]).collect();
        // b stopped after 5 rows; its angles differ from a's by 0.5, then 1.5.
        let b: Vec<[f64; 4]> = (0..5)
            .map(|i| [i as f64, 0.3, 0.0, i as f64 + if i < 4 { 0.5 } else { 1.5 }])
            .collect();
        let p = pair_rows([send(&a, 3), send(&b, 2)], 1);
        let (max, rms) = p.joints.result().unwrap();
        assert_eq!(max, 1.5);
        assert!((rms - ((4.0 * 0.25 + 2.25) / 5.0f64).sqrt()).abs() < 1e-15);
        // The last rows: a's seventh (unpaired), b's fifth.
        assert_eq!(p.last[0], [6.0, 0.1, 0.0, 6.0]);
        assert_eq!(p.last[1], [4.0, 0.3, 0.0, 5.5]);
        // The difference b − a row by row, at a's times.
        let d = p.diff.record();
        assert_eq!(d.names, ["t", "c_n", "f_n", "q0"]);
        assert_eq!(d.rows(), 5);
        assert_eq!(d.column("t").unwrap(), [0.0, 1.0, 2.0, 3.0, 4.0]);
        assert!(d
            .column("c_n")
            .unwrap()
            .iter()
            .all(|v| (v - 0.2).abs() < 1e-15));
        assert_eq!(d.column("q0").unwrap(), [0.5, 0.5, 0.5, 0.5, 1.5]);
    }

    /// The same with the first run the shorter: the second's rows past its
    /// end are read to the last.
    #[test]
    fn a_shorter_first_run_leaves_the_second_read_to_its_end() {
        let a: Vec<[f64; 4]> = (0..3).map(|i| [i as f64, 0.1, 0.0, 0.0]).collect();
        let b: Vec<[f64; 4]> = (0..8).map(|i| [i as f64, 0.1, 0.0, 1.0]).collect();
        let p = pair_rows([send(&a, 2), send(&b, 3)], 1);
        assert_eq!(p.joints.result(), Some((1.0, 1.0)));
        assert_eq!(p.last[0], [2.0, 0.1, 0.0, 0.0]);
        assert_eq!(p.last[1], [7.0, 0.1, 0.0, 1.0]);
        assert_eq!(p.diff.record().rows(), 3);
    }

    #[test]
    fn two_runs_without_rows_compare_to_nothing() {
        let p = pair_rows([send(&[], 1), send(&[], 1)], 1);
        assert_eq!(p.joints.result(), None);
    }
}
