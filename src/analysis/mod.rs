//! Analysis: a run's record turned into the numbers a person reads —
//! [`Summary`] (`summary.json`), the interval data policy iteration learns
//! from ([`learning`]), and the difference between two plants' runs
//! ([`compare`]).
//!
//! Every function here reads a [`Record`](crate::sim::Record) and settings
//! given to it; none consults a scenario.

pub mod compare;
mod envelope;
pub mod learning;
mod summariser;
mod summary;
mod task_signals;
pub mod verdict;

pub use compare::{joint_difference, JointDifference};
pub use envelope::{plot_envelope, COST9, FORCE_NORM};
pub use learning::{interval_data, LearnedGain};
pub use summariser::Summariser;
pub use summary::{
    cost9, cost9_running, summarise, LinkContact, Summary, SummaryParams, TaskOutcome,
    CHATTER_WARNING, SATURATION_WARNING, STEADY_WINDOW_S,
};
pub use task_signals::{task_column, Affine, TaskSignal};
pub use verdict::{judge, Check, Verdict, VerdictConfig};

use crate::sim::MissingSignal;

/// Why a record could not be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A signal the analysis needs is not in the record.
    #[error(transparent)]
    MissingSignal(#[from] MissingSignal),
}
