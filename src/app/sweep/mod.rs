//! Parameter sweeps: a base scenario, a grid or a seeded random sample over
//! any scenario keys, run in parallel, one `sweep.csv` row per run.
//!
//! A sweep file:
//!
//! ```toml
//! name = "surface_stiffness"
//! base = "scenarios/paper.toml"   # optional: the built-in paper scenario
//! plant = "analytic"              # or "rapier" (default)
//! set = ["timing.duration=10"]    # optional overrides applied to every run
//! [grid]                          # every combination, keys in sorted order
//! "surface.stiffness" = [0.5, 1.0, 5.0, 50.0]
//! # or, instead of [grid]:
//! # [random]
//! # samples = 16
//! # seed = 1
//! # ranges = { "surface.stiffness" = [0.5, 50.0] }   # uniform in [lo, hi]
//! ```
//!
//! Runs are numbered in a fixed order, so `--shard K/N` (every N-th run from
//! K) and `merge` give the same table as one unsharded sweep; a run whose
//! `runs/run_NNNNN/row.json` records the same resolved scenario is not run
//! again.

mod merge;
mod plot;

/// A commented example sweep file (`adpsim sweep --example`); a test keeps
/// it valid.
pub const EXAMPLE: &str = include_str!("example.toml");

pub use merge::{merge, MergeOutcome};

use super::output::write_json;
use super::AppError;
use crate::analysis::Summary;
use crate::experiment::{self, TaskRun};
use crate::model::Model;
use crate::plant::PlantKind;
use crate::scenario::{Scenario, ScenarioError};
use crate::setup;
use crate::sim::{CancelToken, SplitMix64};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// Errors of the sweep jobs.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file is unreadable or malformed.
    #[error("sweep file: {0}")]
    File(String),
    /// The base scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Output could not be written or read.
    #[error("sweep output: {0}")]
    Io(#[from] std::io::Error),
}

/// `[random]` of a sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSample {
    /// Number of runs.
    pub samples: usize,
    /// Seed of the sample (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Uniform range `[lo, hi]` per key.
    pub ranges: BTreeMap<String, [f64; 2]>,
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name (default output folder `runs/sweep-<name>/`).
    #[serde(default = "default_name")]
    pub name: String,
    /// Base scenario file; the built-in paper scenario when absent.
    #[serde(default)]
    pub base: Option<PathBuf>,
    /// Plant for every run (default rapier).
    #[serde(default = "default_plant")]
    pub plant: PlantKind,
    /// Overrides applied to every run before the swept values.
    #[serde(default)]
    pub set: Vec<String>,
    /// Values per key; every combination is run.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// A seeded random sample instead of a grid.
    #[serde(default)]
    pub random: Option<RandomSample>,
    /// Also write each run's `timeseries.csv` into its run folder (default
    /// false: a sweep keeps only the summaries). The file is byte-identical
    /// to the one `adpsim run` writes for the same scenario.
    #[serde(default)]
    pub timeseries: bool,
}

fn default_name() -> String {
    "sweep".into()
}
fn default_plant() -> PlantKind {
    PlantKind::Rapier
}

/// One planned run: its index and the `key=value` overrides it sweeps.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Index in the full sweep (0-based).
    pub index: usize,
    /// `(key, value as TOML)` pairs, in key order.
    pub values: Vec<(String, String)>,
}

impl SweepFile {
    /// Read a sweep file.
    pub fn load(path: &Path) -> Result<SweepFile, SweepError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SweepError::File(format!("{}: {e}", path.display())))?;
        let mut f: SweepFile = toml::from_str(&text)
            .map_err(|e| SweepError::File(format!("{}: {e}", path.display())))?;
        // A relative base is looked for from the working directory, then
        // beside the sweep file.
        if let Some(b) = &f.base {
            if b.is_relative() && !b.exists() {
                if let Some(dir) = path.parent() {
                    f.base = Some(dir.join(b));
                }
            }
        }
        Ok(f)
    }

    /// The swept keys, in column order.
    pub fn keys(&self) -> Vec<String> {
        match &self.random {
            Some(r) => r.ranges.keys().cloned().collect(),
            None => self.grid.keys().cloned().collect(),
        }
    }

    /// Every run of the sweep, in a fixed order.
    pub fn plan(&self) -> Result<Vec<PlannedRun>, SweepError> {
        // A misspelt key would fail every run: refuse the plan instead.
        for k in self.keys() {
            Scenario::check_key(&k)?;
        }
        if self.random.is_some() && !self.grid.is_empty() {
            return Err(SweepError::File(
                "give either [grid] or [random], not both".into(),
            ));
        }
        if let Some(r) = &self.random {
            let mut rng = SplitMix64(r.seed);
            return Ok((0..r.samples)
                .map(|index| PlannedRun {
                    index,
                    values: r
                        .ranges
                        .iter()
                        .map(|(k, [lo, hi])| {
                            (k.clone(), format!("{:?}", lo + (hi - lo) * rng.unit()))
                        })
                        .collect(),
                })
                .collect());
        }
        if self.grid.is_empty() {
            return Err(SweepError::File(
                "no [grid] and no [random]: nothing to sweep".into(),
            ));
        }
        let keys: Vec<&String> = self.grid.keys().collect();
        let mut runs = vec![Vec::new()];
        for k in &keys {
            let vals = &self.grid[*k];
            if vals.is_empty() {
                return Err(SweepError::File(format!("grid key `{k}` has no values")));
            }
            let mut next = Vec::new();
            for r in &runs {
                for v in vals {
                    let mut r2: Vec<(String, String)> = r.clone();
                    r2.push(((*k).clone(), v.to_string()));
                    next.push(r2);
                }
            }
            runs = next;
        }
        Ok(runs
            .into_iter()
            .enumerate()
            .map(|(index, values)| PlannedRun { index, values })
            .collect())
    }

    /// The base scenario text.
    pub fn base_text(&self) -> Result<String, SweepError> {
        match &self.base {
            Some(p) => std::fs::read_to_string(p)
                .map_err(|e| SweepError::File(format!("base `{}`: {e}", p.display()))),
            None => Ok(String::new()),
        }
    }
}

/// How one run of a sweep ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// It ran to the end.
    Ok,
    /// It stopped early (divergence; the message says which signal).
    Diverged,
    /// It could not be built or run (the message says why).
    Error,
}

impl RunStatus {
    /// `ok`, `diverged` or `error`, as in `sweep.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Diverged => "diverged",
            RunStatus::Error => "error",
        }
    }
}

/// The headline numbers of one run (a `sweep.csv` row), or why it failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Run index.
    pub index: usize,
    /// Swept values, as TOML text.
    pub values: Vec<String>,
    /// `ok`, `diverged` or `error`.
    pub status: RunStatus,
    /// Stop reason or error message (empty when ok).
    pub message: String,
    /// What happened to the contact task (`summary.json`'s `task`), empty
    /// when the run produced no summary.
    #[serde(default)]
    pub task: String,
    /// Whether the run did its whole task (`summary.json`'s `verdict`):
    /// `passed`, or `failed:` and the failed checks joined by `+`; empty
    /// when the run produced no summary.
    #[serde(default)]
    pub verdict: String,
    /// The numbers (NaN when the run did not produce them; `null` in JSON).
    #[serde(serialize_with = "nan_as_null", deserialize_with = "null_as_nan")]
    pub numbers: Vec<f64>,
    /// The resolved scenario the run ran, as TOML (what a resume compares).
    #[serde(default)]
    pub scenario: String,
}

fn nan_as_null<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        seq.serialize_element(&x.is_finite().then_some(*x))?;
    }
    seq.end()
}

fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// Names of the numeric `sweep.csv` columns, in order.
pub const NUMBER_COLUMNS: &[&str] = &[
    "steps",
    "contact_onset_s",
    "contact_transitions",
    "peak_force_n",
    "steady_penetration_m",
    "predicted_penetration_m",
    "tracking_rms_x_m",
    "tracking_rms_y_m",
    "tracking_max_x_m",
    "max_abs_torque_max",
    "saturated_fraction",
    "cost_admittance",
    "cost_critic",
    "ke1",
    "ke2",
    "weights_norm_final",
    "weights_rate_final",
    "workspace_clamped_steps",
    "tracking_rms_z_m",
    "tracking_rms_normal_m",
    "tracking_rms_tangential_m",
    "orientation_error_max_rad",
    "contact_onset_predicted_s",
    "command_chatter_max_nm",
    "steady_force_n",
];

fn numbers(s: &Summary) -> Vec<f64> {
    vec![
        s.steps as f64,
        s.contact_onset_s.unwrap_or(f64::NAN),
        s.contact_transitions as f64,
        s.peak_force_n,
        s.steady_penetration_m.unwrap_or(f64::NAN),
        s.predicted_penetration_m.unwrap_or(f64::NAN),
        s.tracking_rms_m.map_or(f64::NAN, |v| v[0]),
        s.tracking_rms_m.map_or(f64::NAN, |v| v[1]),
        s.tracking_max_m.map_or(f64::NAN, |v| v[0]),
        s.max_abs_torque.iter().cloned().fold(0.0, f64::max),
        s.saturated_fraction,
        s.cost_admittance.unwrap_or(f64::NAN),
        s.cost_critic.unwrap_or(f64::NAN),
        s.ke[0],
        s.ke[1],
        s.weights_norm_final,
        s.weights_rate_final,
        s.workspace_clamped_steps as f64,
        s.tracking_rms_m.map_or(f64::NAN, |v| v[2]),
        s.tracking_rms_normal_m.unwrap_or(f64::NAN),
        s.tracking_rms_tangential_m.unwrap_or(f64::NAN),
        s.orientation_error_max_rad.unwrap_or(f64::NAN),
        s.contact_onset_predicted_s.unwrap_or(f64::NAN),
        s.command_chatter_nm
            .as_ref()
            .map_or(f64::NAN, |c| c.iter().cloned().fold(0.0, f64::max)),
        s.steady_force_n.unwrap_or(f64::NAN),
    ]
}

/// The overrides of one planned run: the sweep's `set`, then its values.
fn run_sets(sweep: &SweepFile, run: &PlannedRun) -> Vec<String> {
    let mut sets = sweep.set.clone();
    sets.extend(run.values.iter().map(|(k, v)| format!("{k}={v}")));
    sets.push("output.plots=false".into());
    sets
}

/// What identifies a run's work: its whole resolved scenario as TOML (or,
/// when it does not resolve, the base and overrides and why not). A resumed
/// sweep keeps a recorded run only if this is the same.
fn planned_scenario(base: &str, sets: &[String]) -> String {
    identity(&Scenario::from_toml_str(base, sets), base, sets)
}

/// [`planned_scenario`] of an already resolved scenario.
fn identity(resolved: &Result<Scenario, ScenarioError>, base: &str, sets: &[String]) -> String {
    match resolved {
        Ok(s) => s.to_toml(),
        Err(e) => format!("# invalid: {e}\n{base}\n# set: {sets:?}\n"),
    }
}

/// Run one planned run in its folder; returns its row (a bad value is a row
/// with status `error`), or `None` when `cancel` interrupted it (it writes
/// nothing, so a resumed sweep runs it again).
fn run_one(
    sweep: &SweepFile,
    base: &str,
    run: &PlannedRun,
    dir: &Path,
    cancel: &CancelToken,
) -> Option<RunRow> {
    let values: Vec<String> = run.values.iter().map(|(_, v)| v.clone()).collect();
    let sets = run_sets(sweep, run);
    let resolved = Scenario::from_toml_str(base, &sets);
    let scenario = identity(&resolved, base, &sets);
    let row = |status: RunStatus,
               message: String,
               summary: Option<&crate::analysis::Summary>,
               numbers: Vec<f64>| RunRow {
        index: run.index,
        values: values.clone(),
        status,
        message,
        task: summary.map_or(String::new(), |s| s.task.as_str().to_string()),
        verdict: summary.map_or(String::new(), |s| verdict_cell(&s.verdict)),
        numbers,
        scenario: scenario.clone(),
    };
    let result = (|| -> Result<(Scenario, TaskRun, Arc<Model>), AppError> {
        let s = resolved?;
        let model = setup::load_model(&s)?;
        let (k, learned) = experiment::resolve_gain(&s, sweep.plant, &model, cancel)?;
        // Streamed: a sweep's memory does not grow with its runs' length.
        let mut series = if sweep.timeseries {
            std::fs::create_dir_all(dir)?;
            Some(super::output::TimeseriesStream::create(
                &s,
                dir,
                &setup::constant_columns(&model),
            )?)
        } else {
            None
        };
        let mut sinks: Vec<&mut dyn crate::sim::RowSink> = Vec::new();
        if let Some(t) = series.as_mut() {
            sinks.push(t.sink());
        }
        let r = experiment::run_task_streamed(
            &s,
            sweep.plant,
            &model,
            k,
            learned,
            cancel,
            &mut crate::sim::Fanout(sinks),
        )?;
        if let Some(t) = series {
            t.finish()?;
        }
        Ok((s, r, model))
    })();
    match result {
        Ok((_, r, _)) if !r.summary.completed && cancel.is_cancelled() => None,
        Ok((s, r, model)) => {
            let status = if r.summary.completed {
                RunStatus::Ok
            } else {
                RunStatus::Diverged
            };
            let out = row(
                status,
                r.summary.stop_reason.clone().unwrap_or_default(),
                Some(&r.summary),
                numbers(&r.summary),
            );
            // The run's own files, as `adpsim run` writes them; `row.json`
            // last, as the mark that the run is complete.
            let _ = std::fs::create_dir_all(dir)
                .map_err(AppError::from)
                .and_then(|_| Ok(write_json(&dir.join("summary.json"), &r.summary)?))
                .and_then(|_| super::output::write_provenance(dir, &s, &r.summary, &model))
                .and_then(|_| Ok(write_json(&dir.join(ROW_FILE), &out)?));
            Some(out)
        }
        Err(e) => {
            let out = row(
                RunStatus::Error,
                e.to_string(),
                None,
                vec![f64::NAN; NUMBER_COLUMNS.len()],
            );
            let _ =
                std::fs::create_dir_all(dir).and_then(|_| write_json(&dir.join(ROW_FILE), &out));
            Some(out)
        }
    }
}

/// `sweep.csv`'s `verdict` cell: `passed`, or `failed:` and the failed
/// checks joined by `+`.
fn verdict_cell(v: &crate::analysis::Verdict) -> String {
    if v.passed {
        "passed".into()
    } else {
        let names: Vec<&str> = v.failed().map(|c| c.name.as_str()).collect();
        format!("failed:{}", names.join("+"))
    }
}

/// A run folder's record of its `sweep.csv` row (what a resume reads).
pub const ROW_FILE: &str = "row.json";

/// `plan.json` of a sweep folder: how many runs the whole sweep has, so
/// that `merge` can tell a complete set of shards from a partial one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanInfo {
    /// The sweep's name.
    pub name: String,
    /// Runs in the whole (unsharded) sweep.
    pub total_runs: usize,
    /// `[K, N]`: this folder ran indices `i` with `i mod N = K`.
    pub shard: [usize; 2],
}

/// What a sweep did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutcome {
    /// Rows of this shard (complete, sorted by index).
    pub rows: Vec<RunRow>,
    /// Runs skipped because they were already complete, with the same scenario.
    pub skipped: usize,
    /// Runs recorded in the folder whose scenario differs from the plan's
    /// (the sweep file or its base changed): run again.
    pub stale: usize,
    /// Runs executed now.
    pub executed: usize,
    /// Stopped by Ctrl-C before every run finished.
    pub interrupted: bool,
}

/// Options of [`run_sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Parallel runs (≥ 1).
    pub jobs: usize,
    /// `(K, N)`: run only indices `i` with `i mod N = K`.
    pub shard: (usize, usize),
    /// Show a progress bar (on a terminal) instead of plain lines.
    pub progress_bar: bool,
}

/// Run the sweep into `out`: `out/runs/run_NNNNN/` per run (its
/// `summary.json`, `scenario.toml` and `provenance.json` as `adpsim run`
/// writes them, and `row.json`, its `sweep.csv` row),
/// `out/sweep.csv` for this shard, and `out/sweep.png`. `stop` set: start
/// no new run; `cancel` cancelled: stop the runs in progress too.
pub fn run_sweep(
    sweep: &SweepFile,
    out: &Path,
    opts: SweepOptions,
    stop: &AtomicBool,
    cancel: &CancelToken,
) -> Result<SweepOutcome, SweepError> {
    let (k, n) = opts.shard;
    if n == 0 || k >= n {
        return Err(SweepError::File(format!("--shard {k}/{n}: need 0 ≤ K < N")));
    }
    let base = sweep.base_text()?;
    // Fail early on a broken base scenario.
    Scenario::from_toml_str(&base, &sweep.set)?;
    let full = sweep.plan()?;
    let total_planned = full.len();
    let plan: Vec<PlannedRun> = full.into_iter().filter(|r| r.index % n == k).collect();
    std::fs::create_dir_all(out.join("runs"))?;
    write_json(
        &out.join("plan.json"),
        &PlanInfo {
            name: sweep.name.clone(),
            total_runs: total_planned,
            shard: [k, n],
        },
    )?;
    let dir_of = |r: &PlannedRun| out.join("runs").join(format!("run_{:05}", r.index));
    let mut done: Vec<RunRow> = Vec::new();
    let mut todo = Vec::new();
    let mut stale = 0;
    for r in &plan {
        let f = dir_of(r).join(ROW_FILE);
        match std::fs::read_to_string(&f)
            .ok()
            .and_then(|t| serde_json::from_str::<RunRow>(&t).ok())
        {
            // A row of an older sweep.csv layout (other columns) is run again.
            Some(row)
                if row.scenario == planned_scenario(&base, &run_sets(sweep, r))
                    && row.numbers.len() == NUMBER_COLUMNS.len() =>
            {
                done.push(row)
            }
            Some(_) => {
                stale += 1;
                todo.push(r.clone());
            }
            None => todo.push(r.clone()),
        }
    }
    let skipped = done.len();
    let total = todo.len();
    let bar = if opts.progress_bar {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let finished = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| SweepError::File(e.to_string()))?;
    let new_rows: Vec<Option<RunRow>> = pool.install(|| {
        use rayon::prelude::*;
        todo.par_iter()
            .map(|r| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                if bar.is_none() {
                    eprintln!("run {:>5} started: {}", r.index, describe(&r.values));
                }
                let row = run_one(sweep, &base, r, &dir_of(r), cancel)?;
                let i = finished.fetch_add(1, Ordering::Relaxed) + 1;
                match &bar {
                    Some(b) => b.inc(1),
                    None => eprintln!(
                        "run {:>5} ({i}/{total}) {}: {}",
                        r.index,
                        row.status.as_str(),
                        describe(&r.values)
                    ),
                }
                Some(row)
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let interrupted = new_rows.iter().any(|r| r.is_none());
    let executed = new_rows.iter().filter(|r| r.is_some()).count();
    done.extend(new_rows.into_iter().flatten());
    done.sort_by_key(|r| r.index);
    write_csv(&out.join("sweep.csv"), &sweep.keys(), &done)?;
    if !done.is_empty() {
        let _ = plot::plot_sweep(&out.join("sweep.png"), &sweep.keys(), &done);
    }
    Ok(SweepOutcome {
        rows: done,
        skipped,
        stale,
        executed,
        interrupted,
    })
}

fn describe(values: &[(String, String)]) -> String {
    values
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn csv_field(s: &str) -> String {
    if s.contains(',') || s.contains('"') || s.contains('\n') {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// Write `sweep.csv`: `run`, the swept keys, `status`, `message`, `task`,
/// `verdict`,
/// the numbers.
pub fn write_csv(path: &Path, keys: &[String], rows: &[RunRow]) -> std::io::Result<()> {
    crate::sim::write_atomic(path, |w| {
        let mut header = vec!["run".to_string()];
        header.extend(keys.iter().cloned());
        header.extend(["status", "message", "task", "verdict"].map(String::from));
        header.extend(NUMBER_COLUMNS.iter().map(|s| s.to_string()));
        writeln!(
            w,
            "{}",
            header
                .iter()
                .map(|h| csv_field(h))
                .collect::<Vec<_>>()
                .join(",")
        )?;
        for r in rows {
            let mut f = vec![r.index.to_string()];
            f.extend(r.values.iter().map(|v| csv_field(v)));
            f.push(r.status.as_str().to_string());
            f.push(csv_field(&r.message));
            f.push(r.task.clone());
            f.push(r.verdict.clone());
            // A number the run did not produce (no contact, no path, a
            // failed run) is an empty cell, not a number.
            f.extend(r.numbers.iter().map(|v| {
                if v.is_nan() {
                    String::new()
                } else {
                    v.to_string()
                }
            }));
            writeln!(w, "{}", f.join(","))?;
        }
        Ok(())
    })
}
