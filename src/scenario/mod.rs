//! Scenarios: every parameter of a run, as a TOML file with the paper's
//! values as defaults, plus `--set section.key=value` overrides. A scenario
//! is data: it loads, takes overrides, validates and saves; turning it into
//! a model, a plant and a controller is [`crate::setup`]'s job.
//!
//! Loading goes TOML text → table → overrides applied → typed [`Scenario`]
//! with unknown keys rejected (nearest valid name suggested) → range checks.
//! Most sections are the settings types of the library blocks they set
//! ([`CriticConfig`], [`ClikConfig`], …), so each setting is defined,
//! defaulted and checked once; [`sections`] holds the scenario's own.

mod doc;
mod error;
mod keys;
pub mod sections;

pub use doc::commented_toml;
pub use error::ScenarioError;
pub use sections::{
    ControllerKind, ControllerSection, OutputSection, RobotSection, SurfaceSection, TargetKind,
    TimeseriesFormat, TimingSection, TorqueLimit,
};

use crate::analysis::VerdictConfig;
use crate::config::InvalidSetting;
use crate::control::admittance::{AdmittanceConfig, LearningConfig};
use crate::control::clik::ClikConfig;
use crate::control::inner::{ComputedTorqueConfig, CriticConfig};
use crate::control::outer::FixedAdmittanceConfig;
use crate::control::{OpenLoopConfig, ReferenceConfig};
use crate::plant::{ActuatorConfig, AnalyticConfig, RapierConfig, SensorConfig};
use crate::render::RenderConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

fn typed(table: &toml::Table) -> Result<Scenario, ScenarioError> {
    toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| ScenarioError::Toml {
            message: e.to_string(),
        })
}

/// Every out-of-range value: validate, and after each error put the
/// offending key back to its default (remove it from the table) and
/// validate again, so one bad value does not hide the next.
fn range_errors(mut scenario: Scenario, table: &mut toml::Table) -> Vec<ScenarioError> {
    let mut errors: Vec<ScenarioError> = Vec::new();
    while let Err(e) = scenario.validate() {
        let key = match &e {
            ScenarioError::OutOfRange { key, .. } => key.clone(),
            _ => String::new(),
        };
        let repeated = errors.contains(&e);
        if !repeated {
            errors.push(e);
        }
        if repeated || errors.len() > 64 || !keys::remove_key(table, &key) {
            break;
        }
        match typed(table) {
            Ok(s) => scenario = s,
            Err(_) => break,
        }
    }
    errors
}

/// A whole scenario. Every field has the paper's value as its default; see
/// `scenarios/paper.toml` (printed by `adpsim scenario`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name, used for the default output folder `runs/<name>/`. Default `paper`.
    pub name: String,
    /// The arm.
    pub robot: RobotSection,
    /// Control period and duration.
    pub timing: TimingSection,
    /// The environment.
    pub surface: SurfaceSection,
    /// Analytic plant settings.
    pub analytic: AnalyticConfig,
    /// Rapier plant settings.
    pub rapier: RapierConfig,
    /// Desired trajectory (Sec. 4.1).
    pub reference: ReferenceConfig,
    /// Trajectory modifier.
    pub admittance: AdmittanceConfig,
    /// Probing episode and policy iteration.
    pub learning: LearningConfig,
    /// CLIK.
    pub clik: ClikConfig,
    /// The ADP critic.
    pub critic: CriticConfig,
    /// Which controller.
    pub controller: ControllerSection,
    /// Computed-torque baseline.
    pub computed_torque: ComputedTorqueConfig,
    /// Fixed-admittance baseline.
    pub fixed_admittance: FixedAdmittanceConfig,
    /// Open-loop profile.
    pub open_loop: OpenLoopConfig,
    /// Force-sensor imperfections.
    pub sensor: SensorConfig,
    /// Actuator imperfections.
    pub actuator: ActuatorConfig,
    /// What to write.
    pub output: OutputSection,
    /// Frames and video.
    pub render: RenderConfig,
    /// What a run is judged by: the thresholds of its verdict's checks.
    pub verdict: VerdictConfig,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "paper".into(),
            robot: RobotSection::default(),
            timing: TimingSection::default(),
            surface: SurfaceSection::default(),
            analytic: AnalyticConfig::default(),
            rapier: RapierConfig::default(),
            reference: ReferenceConfig::default(),
            admittance: AdmittanceConfig::default(),
            learning: LearningConfig::default(),
            clik: ClikConfig::default(),
            critic: CriticConfig::default(),
            controller: ControllerSection::default(),
            computed_torque: ComputedTorqueConfig::default(),
            fixed_admittance: FixedAdmittanceConfig::default(),
            open_loop: OpenLoopConfig::default(),
            sensor: SensorConfig::default(),
            actuator: ActuatorConfig::default(),
            output: OutputSection::default(),
            render: RenderConfig::default(),
            verdict: VerdictConfig::default(),
        }
    }
}

impl Scenario {
    /// Parse TOML text, apply `key=value` overrides, type-check, range-check.
    ///
    /// Every problem is reported at once ([`ScenarioError::Many`] when there
    /// is more than one): each bad override, each unknown key, a wrong type
    /// in each section and each value out of range. Only a TOML syntax error
    /// stops the reading at the first.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ScenarioError::Toml {
                    message: e.to_string(),
                })?;
        let mut errors = Vec::new();
        for o in overrides {
            if let Err(e) = keys::apply_override(&mut table, o) {
                errors.push(e);
            }
        }
        errors.extend(keys::remove_unknown_keys(&mut table));
        let scenario = match typed(&table) {
            Ok(s) => s,
            Err(_) => {
                // Find the sections with a wrong type one by one, report
                // each, and check the rest.
                let sections: Vec<String> = table.keys().cloned().collect();
                for name in sections {
                    let mut alone = toml::Table::new();
                    if let Some(v) = table.get(&name) {
                        alone.insert(name.clone(), v.clone());
                    }
                    if let Err(e) = typed(&alone) {
                        errors.push(e);
                        table.remove(&name);
                    }
                }
                typed(&table).unwrap_or_default()
            }
        };
        errors.extend(range_errors(scenario.clone(), &mut table));
        match errors.len() {
            0 => Ok(scenario),
            1 => Err(errors.remove(0)),
            _ => Err(ScenarioError::Many { errors }),
        }
    }

    /// Load a scenario file (or the defaults when `path` is `None`). A
    /// relative `robot.urdf` path (and a waypoint file, and a `critic.w0`
    /// weights file) resolves against the scenario file's folder when the
    /// file is there (as a sweep's `base` does), else against the working
    /// directory.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let text = match path {
            Some(p) => std::fs::read_to_string(p).map_err(|e| ScenarioError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })?,
            None => String::new(),
        };
        let mut s = Scenario::from_toml_str(&text, overrides)?;
        if let Some(dir) = path.and_then(Path::parent) {
            let beside = |file: &mut String| {
                let there = dir.join(&*file);
                if Path::new(file).is_relative() && there.is_file() {
                    *file = there.display().to_string();
                }
            };
            beside(&mut s.robot.urdf);
            if let Some(crate::control::PathConfig::Waypoints { file, .. }) = &mut s.reference.path
            {
                beside(file);
            }
            if let crate::control::inner::InitialWeights::File(file) = &mut s.critic.w0 {
                beside(file);
            }
        }
        Ok(s)
    }

    /// `Ok` when `key` (`section.key`) names a setting of the scenario; else
    /// the error, with the nearest valid key.
    pub fn check_key(key: &str) -> Result<(), ScenarioError> {
        keys::check_key(key)
    }

    /// The scenario as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Range checks on every value, each by the section that defines it;
    /// the error names the key as `section.key`. The robot-dependent checks
    /// (sizes of `q0`, joint limits, reach) need the URDF: see
    /// [`crate::setup::load_model`].
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let sections: [(&str, Result<(), InvalidSetting>); 19] = [
            ("robot", self.robot.validate()),
            ("timing", self.timing.validate()),
            ("surface", self.surface.validate()),
            ("analytic", self.analytic.validate()),
            ("rapier", self.rapier.validate()),
            ("reference", self.reference.validate()),
            ("admittance", self.admittance.validate()),
            (
                "learning",
                self.learning.validate(self.timing.control_period),
            ),
            ("clik", self.clik.validate()),
            ("critic", self.critic.validate()),
            ("controller", self.controller.validate()),
            ("computed_torque", self.computed_torque.validate()),
            ("fixed_admittance", self.fixed_admittance.validate()),
            ("open_loop", self.open_loop.validate()),
            ("sensor", self.sensor.validate()),
            ("actuator", self.actuator.validate()),
            ("output", self.output.validate()),
            ("render", self.render.validate()),
            ("verdict", self.verdict.validate()),
        ];
        for (name, result) in sections {
            result.map_err(|e| ScenarioError::from(e.in_section(name)))?;
        }
        Ok(())
    }
}
