//! The files a run writes.

use super::plot;
use super::AppError;
use crate::analysis::{self, LearnedGain};
use crate::experiment::{self, TaskRun};
use crate::model::Model;
use crate::plant::PlantKind;
use crate::scenario::{ControllerKind, Scenario, TimeseriesFormat};
use crate::setup;
use crate::sim::{self, CancelToken, Record};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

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

/// The timeseries file a run streams into while it goes, in the
/// scenario's `output.format`.
pub enum TimeseriesStream {
    /// `timeseries.csv`.
    Csv(sim::CsvStream),
    /// `timeseries.arrow`.
    Arrow(Box<sim::ArrowStream>),
}

impl TimeseriesStream {
    /// Start the stream in `dir`, keeping every `output.log_every`-th row
    /// and leaving out the columns in `omit`.
    pub fn create(s: &Scenario, dir: &Path, omit: &[String]) -> std::io::Result<Self> {
        let path = dir.join(s.output.format.file_name());
        let every = s.output.log_every;
        Ok(match s.output.format {
            TimeseriesFormat::Csv => Self::Csv(sim::CsvStream::create(&path, every, omit)?),
            TimeseriesFormat::Arrow => {
                Self::Arrow(Box::new(sim::ArrowStream::create(&path, every, omit)?))
            }
        })
    }

    /// As the runner feeds it.
    pub fn sink(&mut self) -> &mut dyn sim::RowSink {
        match self {
            Self::Csv(c) => c,
            Self::Arrow(a) => a.as_mut(),
        }
    }

    /// Finish the file and give it its final name.
    pub fn finish(self) -> std::io::Result<()> {
        match self {
            Self::Csv(c) => c.finish(),
            Self::Arrow(a) => a.finish(),
        }
    }
}

/// What a task run streamed into its folder and kept for pictures.
pub struct FolderRun {
    /// The run (no rows kept: they went to the files) and its summary.
    pub run: TaskRun,
    /// The bounded record plots are drawn from
    /// ([`plot_envelope`](crate::analysis::plot_envelope)).
    pub plot: Record,
    /// The rows at the video's frame times, when frames were asked for.
    pub frames: Option<Record>,
}

/// Run the scenario's task on `kind` with gain `k` into the folder `out`,
/// streaming as it goes: the timeseries (`output.format`) and `weights.csv`
/// are written row by row, the summary computed online, the plots drawn
/// from a bounded envelope, so that memory does not grow with the run's
/// length. `frames` (`(from, …)`) keeps the rows at the video's frame times
/// from `from` s; `extra` receives the rows too. Then `summary.json`,
/// `scenario.toml`, `provenance.json` and Figs. 4–5 (`output.plots`). On an
/// error the partial files are removed (and `out`, if this made it).
#[allow(clippy::too_many_arguments)]
pub fn run_into_folder(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    (k, learned): ([f64; 2], Option<LearnedGain>),
    cancel: &CancelToken,
    out: &Path,
    frames: Option<f64>,
    extra: Option<&mut dyn sim::RowSink>,
) -> Result<FolderRun, AppError> {
    let fresh = !out.exists();
    std::fs::create_dir_all(out)?;
    let weights_path = out.join("weights.csv");
    let partials = [
        sim::partial_path(&out.join(s.output.format.file_name())),
        sim::partial_path(&weights_path),
    ];
    let cleanup = || {
        for p in &partials {
            let _ = std::fs::remove_file(p);
        }
        if fresh {
            let _ = std::fs::remove_dir(out);
        }
    };
    let streams = (|| {
        Ok::<_, std::io::Error>((
            TimeseriesStream::create(s, out, &setup::constant_columns(model))?,
            sim::CsvStream::log(&weights_path)?,
        ))
    })();
    let (mut series, mut weights) = match streams {
        Ok(v) => v,
        Err(e) => {
            cleanup();
            return Err(e.into());
        }
    };
    let dt = s.timing.control_period;
    let mut envelope = analysis::plot_envelope(
        s.admittance.q_e1,
        s.admittance.force_weight(s.surface.stiffness),
        dt,
        model.dof(),
        &setup::task_frame(s),
    );
    let mut weight_envelope = sim::LogRows(sim::Envelope::new(sim::ENVELOPE_BUCKETS, vec![]));
    let mut sampler = frames.map(|from| sim::Sampler::new(s.render.fps, dt, from));
    let mut sinks: Vec<&mut dyn sim::RowSink> = vec![
        series.sink(),
        &mut weights,
        &mut envelope,
        &mut weight_envelope,
    ];
    if let Some(sm) = sampler.as_mut() {
        sinks.push(sm);
    }
    if let Some(e) = extra {
        sinks.push(e);
    }
    let run = match experiment::run_task_streamed(
        s,
        kind,
        model,
        k,
        learned,
        cancel,
        &mut sim::Fanout(sinks),
    ) {
        Ok(r) => r,
        Err(e) => {
            drop((series, weights));
            cleanup();
            return Err(e.into());
        }
    };
    series.finish()?;
    weights.finish()?;
    let plot = envelope.record();
    write_provenance(out, s, &run.summary, model)?;
    write_json(&out.join("summary.json"), &run.summary)?;
    let hold = s.controller.target == crate::scenario::TargetKind::Hold;
    if s.output.plots && s.controller.kind != ControllerKind::OpenLoop {
        if hold {
            plot::hold_errors(
                &out.join("hold_errors.png"),
                &plot,
                run.summary.plant.as_str(),
                model.dof(),
            )?;
        } else {
            plot::fig4_tracking(
                &out.join("fig4_tracking.png"),
                &plot,
                run.summary.plant.as_str(),
                &setup::task_frame(s),
            )?;
        }
        plot::fig5_control(
            &out.join("fig5_control.png"),
            &plot,
            &weight_envelope.0.record(),
            &model.effort_limits(),
            model.dof(),
        )?;
    }
    Ok(FolderRun {
        run,
        plot,
        frames: sampler.map(|sm| sm.record()),
    })
}

/// `provenance.json`: what made a folder — the program, its version and git
/// commit, the plant and its settings (the scenario itself is `scenario.toml`).
#[derive(Debug, Clone, Serialize)]
pub struct Provenance {
    /// `adpsim`.
    pub program: &'static str,
    /// The crate version.
    pub version: &'static str,
    /// The git commit built from (`-modified` when the tree had changes).
    pub git_commit: &'static str,
    /// The plant that ran.
    pub plant: crate::plant::PlantKind,
    /// Its settings: `[analytic]` or `[rapier]` of the scenario, with the
    /// counts the run took where the scenario left them to the model
    /// (`analytic.substeps`, Rapier's `solver_iterations`).
    pub plant_settings: serde_json::Value,
    /// The plant's integration step and what set it (as `summary.json`'s).
    pub plant_step: crate::plant::stability::StepChoice,
    /// The links whose inertia was not physical and loaded anyway (repaired
    /// by `robot.balance_inertia`, or of negligible mass), with what was
    /// done and by how much; absent when there are none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub inertia_warnings: Vec<crate::model::InertiaWarning>,
}

/// Write what made a run folder: `out/scenario.toml`, the exact scenario
/// (`adpsim run scenario.toml` runs it again; a `critic.w0` file is written
/// as the weights it held), and `out/provenance.json` (with `model`'s
/// inertia warnings).
pub fn write_provenance(
    out: &Path,
    s: &Scenario,
    summary: &analysis::Summary,
    model: &Model,
) -> Result<(), AppError> {
    let plant = summary.plant;
    let step = &summary.plant_step;
    let mut exact = s.clone();
    exact.critic.w0 = crate::setup::initial_weights(&s.critic.w0)?;
    sim::write_atomic(&out.join("scenario.toml"), |w| {
        w.write_all(exact.to_toml().as_bytes())
    })?;
    // The counts the run took, also where the scenario left them to the
    // model and the control period.
    let plant_settings = match plant {
        crate::plant::PlantKind::Analytic => serde_json::to_value(crate::plant::AnalyticConfig {
            substeps: Some(step.substeps),
            ..s.analytic
        })?,
        crate::plant::PlantKind::Rapier => serde_json::to_value(crate::plant::RapierConfig {
            solver_iterations: Some(step.substeps / s.rapier.substeps),
            ..s.rapier
        })?,
    };
    write_json(
        &out.join("provenance.json"),
        &Provenance {
            program: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            git_commit: env!("ADPSIM_GIT_COMMIT"),
            plant,
            plant_settings,
            plant_step: step.clone(),
            inertia_warnings: model.inertia_warnings.clone(),
        },
    )?;
    Ok(())
}

/// The names a command of adpsim writes into its output folder.
const OUTPUT_NAMES: &[&str] = &[
    "timeseries.csv",
    ".timeseries.csv.partial",
    "timeseries.arrow",
    ".timeseries.arrow.partial",
    "weights.csv",
    ".weights.csv.partial",
    "summary.json",
    "scenario.toml",
    "provenance.json",
    "fig4_tracking.png",
    "hold_errors.png",
    "fig5_control.png",
    "fig6_gains.png",
    "comparison.json",
    "comparison.png",
    "timeseries_analytic.csv",
    "timeseries_rapier.csv",
    "video.mp4",
    "frames",
    "report.md",
    "reproduce.json",
    "opt",
    "pro",
    "pro-contact",
    "baselines",
    "analytic",
    "rapier",
];

/// Make `out` this run's folder: a run never mixes its files with another
/// run's. A missing or empty folder is taken as it is; one that holds
/// another run's outputs is refused unless `force`, which removes them
/// first; one that holds anything adpsim did not write is refused always.
pub fn claim_folder(out: &Path, force: bool) -> Result<(), AppError> {
    if !out.exists() {
        return Ok(());
    }
    if !out.is_dir() {
        return Err(AppError::Usage(format!(
            "--out {}: a file is there, not a folder",
            out.display()
        )));
    }
    let mut ours = Vec::new();
    let mut foreign = Vec::new();
    for e in std::fs::read_dir(out)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().to_string();
        if OUTPUT_NAMES.contains(&name.as_str()) || name.ends_with(".tmp") {
            ours.push(e.path());
        } else {
            foreign.push(name);
        }
    }
    if !foreign.is_empty() {
        foreign.sort();
        return Err(AppError::Usage(format!(
            "--out {}: it holds files adpsim did not write ({}); choose another folder",
            out.display(),
            foreign.join(", ")
        )));
    }
    if ours.is_empty() {
        return Ok(());
    }
    if !force {
        let mut names: Vec<String> = ours
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().to_string()))
            .collect();
        names.sort();
        return Err(AppError::Usage(format!(
            "--out {}: it holds an earlier run's files ({}); pass --force to replace them, or choose another folder",
            out.display(),
            names.join(", ")
        )));
    }
    for p in ours {
        if p.is_dir() {
            std::fs::remove_dir_all(&p)?;
        } else {
            std::fs::remove_file(&p)?;
        }
    }
    Ok(())
}
