//! Scenarios: every parameter of a run, as a TOML file with the paper's
//! values as defaults, plus `--set section.key=value` overrides.
//!
//! Loading goes TOML text → table → overrides applied → typed [`Scenario`]
//! with unknown keys rejected (nearest valid name suggested) → range checks.

mod error;
pub mod jobs;

pub use error::ScenarioError;

use crate::control::SineTerm;
use crate::model::Model;
use crate::plant::{
    AnalyticConfig, AnalyticPlant, Integrator, Plant, PlantConfig, RapierConfig, RapierPlant, Surface,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The URDFs shipped inside the binary, by name.
pub const BUILTIN_URDFS: &[(&str, &str)] = &[
    ("two_link_planar", include_str!("../../urdf/two_link_planar.urdf")),
    ("three_link_planar", include_str!("../../urdf/three_link_planar.urdf")),
];

/// `[robot]`: which arm, where it starts, its actuator bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSection {
    /// URDF file path (relative to the working directory), or the name of a
    /// built-in arm (`two_link_planar`, `three_link_planar`).
    /// Default `two_link_planar` (the paper's arm, Table 1).
    pub urdf: String,
    /// Initial joint angles, rad, n. Default `[0.08211, 1.897]` (paper).
    pub q0: Vec<f64>,
    /// Initial joint rates, rad/s, n. Default zeros.
    pub qd0: Vec<f64>,
    /// Actuator torque bound `A`, N·m, every joint. Default 6 (paper).
    pub torque_limit: f64,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            urdf: "two_link_planar".into(),
            q0: vec![0.08211, 1.897],
            qd0: vec![0.0, 0.0],
            torque_limit: 6.0,
        }
    }
}

/// `[timing]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSection {
    /// Control period, s. Default 0.001 (a 1 kHz torque loop; spec §6).
    pub control_period: f64,
    /// Simulated duration, s. Default 20 (paper).
    pub duration: f64,
    /// A joint speed past this stops the run as diverged, rad/s. Default 100.
    pub max_joint_speed: f64,
}

impl Default for TimingSection {
    fn default() -> Self {
        Self {
            control_period: 0.001,
            duration: 20.0,
            max_joint_speed: 100.0,
        }
    }
}

/// `[surface]`: the environment, law (48).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSection {
    /// Whether there is a surface at all. Default true.
    pub enabled: bool,
    /// Face position `x0`, m. Default 0.0367 (spec §2).
    pub x0: f64,
    /// Stiffness `G_E`, N/m. Default 1.0 (paper).
    pub stiffness: f64,
    /// Damping `C_E`, N·s/m. Default 0.1 (paper).
    pub damping: f64,
}

impl Default for SurfaceSection {
    fn default() -> Self {
        let s = Surface::default();
        Self {
            enabled: true,
            x0: s.x0,
            stiffness: s.stiffness,
            damping: s.damping,
        }
    }
}

/// `[analytic]`: the analytic plant's integrator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticSection {
    /// `ode3` (Bogacki–Shampine, the paper's) or `rk4`. Default `ode3`.
    pub integrator: Integrator,
    /// Integration substeps per control period. Default 1.
    pub substeps: usize,
}

impl Default for AnalyticSection {
    fn default() -> Self {
        let d = AnalyticConfig::default();
        Self {
            integrator: d.integrator,
            substeps: d.substeps,
        }
    }
}

/// `[rapier]`: the physics engine plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RapierSection {
    /// Physics steps per control period. Default 1.
    pub substeps: usize,
    /// Solver iterations per physics step. Default 4.
    pub solver_iterations: usize,
    /// Mass of the surface plate, kg. Default 0.01.
    pub plate_mass: f64,
}

impl Default for RapierSection {
    fn default() -> Self {
        let d = RapierConfig::default();
        Self {
            substeps: d.substeps,
            solver_iterations: d.solver_iterations,
            plate_mass: d.plate_mass,
        }
    }
}

/// `[open_loop]`: the open-loop torque profile used by `controller.kind = "open_loop"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpenLoopSection {
    /// Sinusoids `{joint, amplitude (N·m), frequency (Hz), phase (rad)}`.
    /// Default: two per joint, peak 4 N·m on joint 0 and 2 N·m on joint 1.
    pub terms: Vec<SineTerm>,
}

impl Default for OpenLoopSection {
    fn default() -> Self {
        Self {
            terms: crate::control::SinusoidTorque::demo(2).terms,
        }
    }
}

/// Which plant to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// The model's own dynamics, integrated.
    Analytic,
    /// The Rapier multibody with a real plate.
    Rapier,
}

impl PlantKind {
    /// `"analytic"` or `"rapier"`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Analytic => "analytic",
            PlantKind::Rapier => "rapier",
        }
    }
}

/// A whole scenario. Every field has the spec's default; see
/// `scenarios/paper.toml` (printed by `adpsim scenario`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    pub analytic: AnalyticSection,
    /// Rapier plant settings.
    pub rapier: RapierSection,
    /// Open-loop profile.
    pub open_loop: OpenLoopSection,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "paper".into(),
            robot: RobotSection::default(),
            timing: TimingSection::default(),
            surface: SurfaceSection::default(),
            analytic: AnalyticSection::default(),
            rapier: RapierSection::default(),
            open_loop: OpenLoopSection::default(),
        }
    }
}

impl Scenario {
    /// Parse TOML text, apply `key=value` overrides, type-check, range-check.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ScenarioError::Toml {
            message: e.to_string(),
        })?;
        for o in overrides {
            error::apply_override(&mut table, o)?;
        }
        error::check_known_keys(&table)?;
        let scenario: Scenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Toml {
                message: e.to_string(),
            })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Load a scenario file (or the defaults when `path` is `None`).
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let text = match path {
            Some(p) => std::fs::read_to_string(p).map_err(|e| ScenarioError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })?,
            None => String::new(),
        };
        Scenario::from_toml_str(&text, overrides)
    }

    /// The scenario as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Range checks on every value (the robot-dependent ones need the URDF:
    /// see [`Scenario::load_model`]).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        use error::check;
        check("timing.control_period", self.timing.control_period, |v| v > 0.0 && v <= 0.1, "0 < value ≤ 0.1 s")?;
        check("timing.duration", self.timing.duration, |v| v > 0.0 && v <= 3600.0, "0 < value ≤ 3600 s")?;
        check("timing.max_joint_speed", self.timing.max_joint_speed, |v| v > 0.0, "> 0 rad/s")?;
        check("robot.torque_limit", self.robot.torque_limit, |v| v > 0.0, "> 0 N·m")?;
        for (i, v) in self.robot.q0.iter().enumerate() {
            check(&format!("robot.q0[{i}]"), *v, |_| true, "a finite angle, rad")?;
        }
        for (i, v) in self.robot.qd0.iter().enumerate() {
            check(&format!("robot.qd0[{i}]"), *v, |_| true, "a finite rate, rad/s")?;
        }
        check("surface.x0", self.surface.x0, |_| true, "a finite position, m")?;
        check("surface.stiffness", self.surface.stiffness, |v| v >= 0.0, "≥ 0 N/m")?;
        check("surface.damping", self.surface.damping, |v| v >= 0.0, "≥ 0 N·s/m")?;
        error::check_count("analytic.substeps", self.analytic.substeps, 1, 10_000)?;
        error::check_count("rapier.substeps", self.rapier.substeps, 1, 10_000)?;
        error::check_count("rapier.solver_iterations", self.rapier.solver_iterations, 1, 1_000)?;
        check("rapier.plate_mass", self.rapier.plate_mass, |v| v > 0.0, "> 0 kg")?;
        for (i, t) in self.open_loop.terms.iter().enumerate() {
            check(&format!("open_loop.terms[{i}].amplitude"), t.amplitude, |_| true, "finite, N·m")?;
            check(&format!("open_loop.terms[{i}].frequency"), t.frequency, |v| v >= 0.0, "≥ 0 Hz")?;
            check(&format!("open_loop.terms[{i}].phase"), t.phase, |_| true, "finite, rad")?;
        }
        Ok(())
    }

    /// Read the URDF this scenario names and check the robot-dependent
    /// values against it (sizes of `q0`/`qd0`, joint limits).
    pub fn load_model(&self) -> Result<Arc<Model>, ScenarioError> {
        let model = resolve_urdf(&self.robot.urdf)?;
        let n = model.dof();
        if self.robot.q0.len() != n {
            return Err(ScenarioError::OutOfRange {
                key: "robot.q0".into(),
                value: format!("{:?}", self.robot.q0),
                expected: format!("{n} angles (the URDF has {n} joints)"),
            });
        }
        if self.robot.qd0.len() != n {
            return Err(ScenarioError::OutOfRange {
                key: "robot.qd0".into(),
                value: format!("{:?}", self.robot.qd0),
                expected: format!("{n} rates (the URDF has {n} joints)"),
            });
        }
        for (i, (j, q)) in model.joints.iter().zip(&self.robot.q0).enumerate() {
            if let Some((lo, hi)) = j.limits {
                if *q < lo || *q > hi {
                    return Err(ScenarioError::OutOfRange {
                        key: format!("robot.q0[{i}]"),
                        value: q.to_string(),
                        expected: format!("within joint `{}` limits [{lo}, {hi}] rad", j.name),
                    });
                }
            }
        }
        for (i, t) in self.open_loop.terms.iter().enumerate() {
            if t.joint >= n {
                return Err(ScenarioError::OutOfRange {
                    key: format!("open_loop.terms[{i}].joint"),
                    value: t.joint.to_string(),
                    expected: format!("0..{n}"),
                });
            }
        }
        Ok(Arc::new(model))
    }

    /// The settings both plants share.
    pub fn plant_config(&self, model: &Model) -> PlantConfig {
        PlantConfig {
            control_period: self.timing.control_period,
            torque_limit: vec![self.robot.torque_limit; model.dof()],
            surface: self.surface.enabled.then_some(Surface {
                x0: self.surface.x0,
                stiffness: self.surface.stiffness,
                damping: self.surface.damping,
            }),
            q0: self.robot.q0.clone(),
            qd0: self.robot.qd0.clone(),
        }
    }

    /// Build the plant of the given kind.
    pub fn build_plant(&self, kind: PlantKind, model: &Arc<Model>) -> Result<Box<dyn Plant + Send>, ScenarioError> {
        let cfg = self.plant_config(model);
        Ok(match kind {
            PlantKind::Analytic => Box::new(AnalyticPlant::new(
                model.clone(),
                cfg,
                AnalyticConfig {
                    integrator: self.analytic.integrator,
                    substeps: self.analytic.substeps,
                },
            )?),
            PlantKind::Rapier => Box::new(RapierPlant::new(
                model.clone(),
                cfg,
                RapierConfig {
                    substeps: self.rapier.substeps,
                    solver_iterations: self.rapier.solver_iterations,
                    plate_mass: self.rapier.plate_mass,
                    ..RapierConfig::default()
                },
            )?),
        })
    }
}

/// A URDF path, or a built-in arm's name.
pub fn resolve_urdf(name: &str) -> Result<Model, ScenarioError> {
    let path = PathBuf::from(name);
    if path.exists() || name.ends_with(".urdf") || name.contains(std::path::MAIN_SEPARATOR) {
        return Ok(Model::from_urdf_file(&path)?);
    }
    match BUILTIN_URDFS.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => Ok(Model::from_urdf_str(text, None)?),
        None => Err(ScenarioError::OutOfRange {
            key: "robot.urdf".into(),
            value: name.into(),
            expected: format!(
                "an existing URDF file or a built-in arm ({})",
                BUILTIN_URDFS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            ),
        }),
    }
}
