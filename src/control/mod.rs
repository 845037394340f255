//! Controller blocks. Each is a type with stated inputs and outputs that can
//! be exercised alone with fixed inputs, no plant needed.
//!
//! The task runs in the surface's [`TaskFrame`] (normal and tangents): the
//! paper's x is the normal coordinate.
//!
//! A [`Controller`] maps an [`Observation`] to a joint-torque command once per
//! control period. The paper's controller is a [`Stack`] of three blocks:
//! an outer loop ([`outer`]: the optimal modifier (16), a fixed admittance,
//! or a passthrough), [`clik`], and an inner loop ([`inner`]: the saturated
//! ADP critic or computed torque). [`admittance`] designs the outer loop's
//! gain (ARE, policy iteration); [`joint`] holds whole joint-space
//! controllers used to exercise the plants.

pub mod admittance;
pub mod clik;
mod error;
pub mod hold;
pub mod inner;
pub mod joint;
pub mod outer;
pub mod reference;
pub mod stack;
pub mod task;

pub use error::{ControlError, PoseSearchMiss};
pub use hold::HoldPose;
pub use joint::{JointPd, OpenLoopConfig, SineTerm, SinusoidTorque};
pub use reference::{OrientationChoice, PathConfig, ProbeTerm, ReferenceConfig};
pub use stack::Stack;
pub use task::TaskFrame;

use crate::plant::Observation;

/// A recorded signal: its column name, unit and meaning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Signal {
    /// Column name in the record (`x_r`, `q_r0`, …).
    pub name: String,
    /// Unit (`m`, `rad/s`, `N·m`, `1` for pure numbers and flags).
    pub unit: &'static str,
    /// What it is, with the paper's equation number where it has one.
    pub meaning: &'static str,
}

impl Signal {
    /// A signal.
    pub fn new(name: impl Into<String>, unit: &'static str, meaning: &'static str) -> Self {
        Self {
            name: name.into(),
            unit,
            meaning,
        }
    }
}

/// A torque controller sampled at the control period.
///
/// In: the plant's latest [`Observation`] (n joints). Out: the commanded
/// torque, n, N·m (the plant's actuator clamps it to `±A`).
pub trait Controller: Send {
    /// What runs, for logs and summaries (a stack names its blocks).
    fn name(&self) -> &str;
    /// Compute the command for the period starting at `obs.t`.
    fn compute(&mut self, obs: &Observation, tau: &mut [f64]);
    /// The internal signals this controller records, in column order.
    fn signals(&self) -> Vec<Signal> {
        Vec::new()
    }
    /// The current values of [`Controller::signals`], same order.
    fn write_signals(&self, _out: &mut [f64]) {}
    /// The columns of the controller's log of slow internal state, recorded
    /// every few steps (the critic's weights: `t`, `w0`, …); empty when it
    /// keeps none.
    fn log_columns(&self) -> Vec<String> {
        Vec::new()
    }
    /// Move the log rows recorded since the last call onto the end of `out`
    /// (row-major, `log_columns().len()` values each); the runner calls it
    /// with every chunk of rows, so the log held here stays short.
    fn drain_log(&mut self, _out: &mut Vec<f64>) {}
}
