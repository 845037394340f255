//! The `adpsim` command line (feature `cli`): one module per command, the
//! files they write, and the plots. Everything here may print; the library
//! beneath it does not.

pub mod cli;
pub mod compare;
pub mod inspect;
pub mod output;
pub mod plot;
pub mod reproduce;
pub mod run;
pub mod sweep;
#[cfg(feature = "render")]
pub mod video;

use crate::analysis::AnalysisError;
use crate::experiment::ExperimentError;
use crate::scenario::ScenarioError;
use crate::setup::SetupError;
use crate::sim::MissingSignal;

pub use cli::main;

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AppError {
    /// The scenario file or an override is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario does not fit the robot, or a block could not be built.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// An experiment failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A record lacked a signal.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A plot failed.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// A sweep failed.
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    /// Rendering failed.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// A bad command-line argument.
    #[error("{0}")]
    Usage(String),
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Writing JSON failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl From<MissingSignal> for AppError {
    fn from(e: MissingSignal) -> Self {
        AppError::Analysis(e.into())
    }
}

impl From<crate::control::ControlError> for AppError {
    fn from(e: crate::control::ControlError) -> Self {
        AppError::Setup(e.into())
    }
}
