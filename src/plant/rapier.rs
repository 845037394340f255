//! The Rapier plant (placeholder: being written).

use super::{Observation, Plant, PlantConfig, PlantError};
use crate::model::Model;
use std::sync::Arc;

/// Settings of the Rapier plant beyond [`PlantConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierConfig {
    /// Physics steps per control period, ≥ 1 (default 1).
    pub substeps: usize,
    /// Rapier solver iterations per physics step, ≥ 1 (default 4).
    pub solver_iterations: usize,
    /// Mass of the surface plate, kg (default 0.01).
    pub plate_mass: f64,
}

impl Default for RapierConfig {
    fn default() -> Self {
        Self { substeps: 1, solver_iterations: 4, plate_mass: 0.01 }
    }
}

/// The arm as a Rapier multibody pressing on a real plate.
pub struct RapierPlant {
    _model: Arc<Model>,
    obs: Observation,
    tau: Vec<f64>,
}

impl RapierPlant {
    /// Build the scene.
    pub fn new(model: Arc<Model>, cfg: PlantConfig, _rcfg: RapierConfig) -> Result<Self, PlantError> {
        let n = model.dof();
        cfg.validate(n)?;
        Ok(Self { _model: model, obs: Observation::zeros(n), tau: vec![0.0; n] })
    }
}

impl Plant for RapierPlant {
    fn name(&self) -> &'static str { "rapier" }
    fn dof(&self) -> usize { self.tau.len() }
    fn control_period(&self) -> f64 { 1e-3 }
    fn observation(&self) -> &Observation { &self.obs }
    fn applied_torque(&self) -> &[f64] { &self.tau }
    fn step(&mut self, _tau: &[f64]) -> Result<(), PlantError> { unimplemented!() }
}
