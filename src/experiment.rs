//! The library's two experiments on a scenario: the probing episode that
//! learns `K_e^pro`, and the task run. Each builds its run once
//! ([`crate::setup`]), runs it ([`crate::sim`]) and analyses the record
//! ([`crate::analysis`]).

use crate::analysis::{self, interval_data, AnalysisError, LearnedGain, Summary};
use crate::control::admittance::pi::policy_iteration;
use crate::control::admittance::{Coordinates, GainChoice};
use crate::control::ControlError;
use crate::model::Model;
use crate::plant::PlantKind;
use crate::scenario::Scenario;
use crate::setup::{self, Setup, SetupError};
use crate::sim::{self, CancelToken, RowSink, RunResult};
use std::sync::Arc;

/// Why an experiment failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The scenario could not be built into a run.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A controller block (the ARE for `K_e^opt`) failed.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The record lacked a signal the analysis needs.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The probing episode gave no usable gain.
    #[error("learning K_e^pro ({coordinates} coordinates): {message}")]
    Learning {
        /// `absolute` or `contact`.
        coordinates: &'static str,
        /// What went wrong.
        message: String,
    },
}

/// The probing episode on the scenario's scene — the task reference plus
/// the probe, no modification — then the policy iteration (12)–(14) on its
/// data in `coords`.
pub fn learn_gain(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    coords: Coordinates,
    cancel: &CancelToken,
) -> Result<(LearnedGain, RunResult), ExperimentError> {
    let (mut plant, mut ctrl, opts) = Setup::probing(s, kind, model, cancel)?;
    let k_opt = setup::optimal_gain(s)?;
    let design = setup::design(s);
    let result = sim::run(plant.as_mut(), ctrl.as_controller(), &opts);
    let fail = |message: String| ExperimentError::Learning {
        coordinates: coords.as_str(),
        message,
    };
    if !result.completed {
        return Err(fail(format!(
            "the probing episode stopped: {}",
            result.stop_reason.clone().unwrap_or_default()
        )));
    }
    let (data, x0_hat) = interval_data(
        &result.record,
        &s.learning,
        s.timing.control_period,
        coords,
        &setup::task_frame(s),
    )?;
    if x0_hat.is_none() {
        return Err(fail(
            "the end effector never touched the surface during probing".into(),
        ));
    }
    let pi = policy_iteration(
        &data,
        &design.q_e(),
        &design.r_e(),
        &nalgebra::DMatrix::zeros(1, 2),
        s.learning.eps,
        s.learning.max_iterations,
    )
    .map_err(|e| fail(e.to_string()))?;
    let k = [pi.k[(0, 0)], pi.k[(0, 1)]];
    let (_, need) = data.rank();
    Ok((
        LearnedGain {
            coordinates: coords,
            k,
            p: [[pi.p[(0, 0)], pi.p[(0, 1)]], [pi.p[(1, 0)], pi.p[(1, 1)]]],
            rank: pi.rank,
            rank_needed: need,
            intervals: pi.intervals,
            iterations: pi.iterations,
            residuals: pi.residuals,
            first_contact_x: x0_hat,
            distance_to_opt: (k[0] - k_opt[0]).abs().max((k[1] - k_opt[1]).abs()),
        },
        result,
    ))
}

/// The gain the scenario asks for (`admittance.gain`), learning it if needed.
pub fn resolve_gain(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    cancel: &CancelToken,
) -> Result<([f64; 2], Option<LearnedGain>), ExperimentError> {
    match s.admittance.gain {
        GainChoice::Opt => Ok((setup::optimal_gain(s)?, None)),
        GainChoice::Manual => Ok((s.admittance.manual_gain, None)),
        GainChoice::Pro | GainChoice::ProContact => {
            let coords = setup::learnt_coordinates(s).unwrap_or(Coordinates::Contact);
            let (g, _) = learn_gain(s, kind, model, coords, cancel)?;
            Ok((g.k, Some(g)))
        }
    }
}

/// Everything a task run produced.
pub struct TaskRun {
    /// The run: its record and the critic's weight log (`[t, ŵ…]` rows) when
    /// kept ([`run_task`]), no rows when streamed ([`run_task_streamed`]).
    pub result: RunResult,
    /// Its summary, computed online as the rows went.
    pub summary: Summary,
    /// Number of critic nodes `l` (0 for controllers without a critic).
    pub nodes: usize,
    /// Columns that are constant for this arm and left out of the written
    /// table ([`setup::constant_columns`]).
    pub constant_columns: Vec<String>,
}

impl TaskRun {
    /// The written table of this run: every column with its unit, less the
    /// arm's constant ones.
    pub fn table_layout(&self) -> sim::TableLayout {
        sim::TableLayout::new(&self.result.columns, &self.constant_columns)
    }
}

/// Run the scenario's task on one plant with gain `k`, keeping every row
/// in the result and handing them to `sink` as the run goes too (e.g. a
/// [`CsvStream`](crate::sim::CsvStream)).
pub fn run_task(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    k: [f64; 2],
    learned: Option<LearnedGain>,
    cancel: &CancelToken,
    sink: Option<&mut dyn RowSink>,
) -> Result<TaskRun, ExperimentError> {
    run(s, kind, model, (k, learned), cancel, sink, true)
}

/// [`run_task`] without keeping the rows: they only reach `sink` (the
/// files, the plots' [`Envelope`](crate::sim::Envelope)), and memory does
/// not grow with the run's length.
pub fn run_task_streamed(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    k: [f64; 2],
    learned: Option<LearnedGain>,
    cancel: &CancelToken,
    sink: &mut dyn RowSink,
) -> Result<TaskRun, ExperimentError> {
    run(s, kind, model, (k, learned), cancel, Some(sink), false)
}

fn run(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    (k, learned): ([f64; 2], Option<LearnedGain>),
    cancel: &CancelToken,
    sink: Option<&mut dyn RowSink>,
    keep_record: bool,
) -> Result<TaskRun, ExperimentError> {
    let mut setup = Setup::task(s, kind, model, k, cancel)?;
    setup.options.keep_record = keep_record;
    let mut summariser = analysis::Summariser::new(&setup.summary);
    let mut sinks: Vec<&mut dyn RowSink> = vec![&mut summariser];
    if let Some(k) = sink {
        sinks.push(k);
    }
    let result = sim::run_with_sink(
        setup.plant.as_mut(),
        setup.controller.as_controller(),
        &setup.options,
        Some(&mut sim::Fanout(sinks)),
    );
    let clamped = setup.controller.clamped_steps();
    let summary = summariser.finish(&result, clamped, learned)?;
    Ok(TaskRun {
        constant_columns: setup::constant_columns(model),
        nodes: setup.controller.nodes(),
        result,
        summary,
    })
}
