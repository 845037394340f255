//! Inner loops: the block that turns the joint reference from CLIK into
//! joint torques.
//!
//! - [`AdpCritic`]: the paper's saturated ADP critic (39)–(46) on the
//!   sliding variable of the error dynamics (3)–(5).
//! - [`ComputedTorque`]: model-based computed torque, saturated (baseline).
//!
//! Each is an [`InnerLoop`]: an observation and a [`JointTarget`] in,
//! torques out, testable alone with fixed inputs.

mod adp;
mod computed_torque;
pub mod critic;

pub use adp::AdpCritic;
pub use computed_torque::{ComputedTorque, ComputedTorqueConfig};
pub use critic::{
    Critic, CriticBasis, CriticConfig, CriticCoordinates, CriticStep, InitialWeights,
};

use super::Signal;
use crate::plant::Observation;

/// The joint reference an inner loop tracks at one control step (n each).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTarget<'a> {
    /// `q_r`, rad.
    pub q_r: &'a [f64],
    /// `q̇_r`, rad/s.
    pub qd_r: &'a [f64],
    /// `q̈_r`, rad/s².
    pub qdd_r: &'a [f64],
}

/// A block `(q, q̇, q_r, q̇_r, q̈_r) → τ`, stepped once per control period.
pub trait InnerLoop: Send {
    /// Short name (`adp_critic`, `computed_torque`).
    fn name(&self) -> &'static str;
    /// The torque command for the period starting at `obs.t` (n, N·m);
    /// blocks that learn advance their state here.
    fn torque(&mut self, obs: &Observation, target: &JointTarget<'_>, tau: &mut [f64]);
    /// The signals this block records.
    fn signals(&self) -> Vec<Signal> {
        Vec::new()
    }
    /// The current values of [`InnerLoop::signals`], same order.
    fn write_signals(&self, _out: &mut [f64]) {}
    /// The critic, for blocks that have one.
    fn critic(&self) -> Option<&Critic> {
        None
    }
    /// The columns of the block's log ([`Controller::log_columns`](crate::control::Controller::log_columns)): `t`, `w0` … `w{l−1}`
    /// for a critic, recorded every few steps; empty for blocks without one.
    fn log_columns(&self) -> Vec<String> {
        Vec::new()
    }
    /// Move the log rows recorded since the last call (`[t, ŵ_1 … ŵ_l]`)
    /// onto the end of `out`.
    fn drain_log(&mut self, _out: &mut Vec<f64>) {}
}
