//! Controller blocks. Each is a system with stated inputs and outputs that
//! can be exercised alone with fixed inputs, no plant needed.
//!
//! A [`Controller`] maps an [`Observation`] to a joint-torque command once per
//! control period. Blocks that carry state (filters, integrators, learnt
//! weights) advance it in [`Controller::compute`].

pub mod admittance;
pub mod clik;
pub mod critic;
pub mod joint;
pub mod stack;

pub use joint::{JointPd, SineTerm, SinusoidTorque};
pub use stack::{AdpAdmittance, ProbeTerm, ReferenceConfig, StackConfig};

use crate::plant::Observation;

/// A torque controller sampled at the control period.
///
/// In: the plant's latest [`Observation`] (n joints). Out: the commanded
/// torque, n, N·m (the plant's actuator clamps it to `±A`).
pub trait Controller {
    /// Short name for logs and summaries.
    fn name(&self) -> &'static str;
    /// Compute the command for the period starting at `obs.t`.
    fn compute(&mut self, obs: &Observation, tau: &mut [f64]);
    /// Names of the internal signals this controller records (e.g. `x_r`).
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The current values of [`Controller::signal_names`], same order.
    fn write_signals(&self, _out: &mut [f64]) {}
}
