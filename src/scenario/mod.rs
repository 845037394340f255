//! Scenarios: every parameter of a run, as a TOML file with the paper's
//! values as defaults, plus `--set section.key=value` overrides.
//!
//! Loading goes TOML text → table → overrides applied → typed [`Scenario`]
//! with unknown keys rejected (nearest valid name suggested) → range checks.

mod error;
pub mod jobs;
pub mod reproduce;
pub mod sweep;
pub mod task;
#[cfg(feature = "render")]
pub mod video;

pub use error::ScenarioError;

use crate::control::critic::CriticConfig;
use crate::control::{ProbeTerm, ReferenceConfig, SineTerm};
use crate::model::Model;
use crate::plant::{
    AnalyticConfig, AnalyticPlant, Imperfect, ImperfectConfig, Integrator, Plant, PlantConfig,
    RapierConfig, RapierPlant, Surface,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The URDFs shipped inside the binary, by name.
pub const BUILTIN_URDFS: &[(&str, &str)] = &[
    (
        "two_link_planar",
        include_str!("../../urdf/two_link_planar.urdf"),
    ),
    (
        "three_link_planar",
        include_str!("../../urdf/three_link_planar.urdf"),
    ),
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
    /// Mass of the surface plate, kg. Default 1e−4 (see `RapierConfig::plate_mass`).
    pub plate_mass: f64,
    /// Natural frequency of the ball–plate contact, Hz. Default 10 000.
    pub contact_frequency: f64,
}

impl Default for RapierSection {
    fn default() -> Self {
        let d = RapierConfig::default();
        Self {
            substeps: d.substeps,
            solver_iterations: d.solver_iterations,
            plate_mass: d.plate_mass,
            contact_frequency: d.contact_frequency,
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

/// Which gain `K_e` the trajectory modifier uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum GainChoice {
    /// `K_e^opt` from the ARE with the true `C_E, G_E` (the paper's comparison gain).
    Opt,
    /// `K_e^pro` learnt in a probing episode, absolute coordinates `ξ = [x, x_d]` (the paper's literal scheme).
    Pro,
    /// `K_e^pro` learnt in contact coordinates `ξ = [x − x̂0, x_d]`.
    ProContact,
    /// `admittance.manual_gain`.
    Manual,
}

impl GainChoice {
    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            GainChoice::Opt => "opt",
            GainChoice::Pro => "pro",
            GainChoice::ProContact => "pro-contact",
            GainChoice::Manual => "manual",
        }
    }
}

/// `[admittance]`: the trajectory modifier (spec §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdmittanceSection {
    /// Tracking weight `Q_E1` of cost (9). Default 1.
    pub q_e1: f64,
    /// Force weight `R_E` of cost (9). Default 1.
    pub r_e: f64,
    /// Which `K_e` to use: `opt`, `pro`, `pro-contact`, `manual`. Default `opt`.
    pub gain: GainChoice,
    /// The gain used when `gain = "manual"`, `[K_e1, K_e2]`. Default `K_e^opt` of the paper.
    pub manual_gain: [f64; 2],
    /// Low-pass time constant on the modification `x_r − x_d`, s. Default 0.05.
    pub filter_time_constant: f64,
    /// Feed the modification's derivative into `ẋ_r`. Default true.
    pub modification_feedforward: bool,
    /// Keep `x_r` this far inside the arm's reach (m). Default 0.01.
    pub workspace_margin: f64,
}

impl Default for AdmittanceSection {
    fn default() -> Self {
        Self {
            q_e1: 1.0,
            r_e: 1.0,
            gain: GainChoice::Opt,
            manual_gain: [-0.41421, 0.68296],
            filter_time_constant: 0.05,
            modification_feedforward: true,
            workspace_margin: 0.01,
        }
    }
}

/// Coordinates in which `K_e^pro` is learnt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coordinates {
    /// `ξ = [x, x_d]`, the paper's literal scheme.
    Absolute,
    /// `ξ = [x − x̂0, x_d]`, `x̂0` the position at first contact.
    Contact,
}

/// `[learning]`: the probing episode and the policy iteration (12)–(14).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearningSection {
    /// Length of the probing episode, s. Default 20.
    pub duration: f64,
    /// Data interval `t_{k+1} − t_k`, s. Default 0.01.
    pub sample_period: f64,
    /// Integrate each interval by the trapezoid rule over every control
    /// step inside it (true) or over its two end samples only (false, the
    /// literal reading). Default true.
    pub fine_integration: bool,
    /// Stop when `‖p̂^(k) − p̂^(k−1)‖ < eps`. Default 1e−8.
    pub eps: f64,
    /// Iteration limit. Default 50.
    pub max_iterations: usize,
    /// Sinusoids added to the x reference during probing (m, Hz, rad).
    /// Default three of 3, 2 and 1.5 mm.
    pub probe: Vec<ProbeTerm>,
}

impl Default for LearningSection {
    fn default() -> Self {
        Self {
            duration: 20.0,
            sample_period: 0.01,
            fine_integration: true,
            eps: 1e-8,
            max_iterations: 50,
            probe: vec![
                ProbeTerm {
                    amplitude: 0.003,
                    frequency: 0.7,
                    phase: 0.0,
                },
                ProbeTerm {
                    amplitude: 0.002,
                    frequency: 1.9,
                    phase: 0.4,
                },
                ProbeTerm {
                    amplitude: 0.0015,
                    frequency: 3.3,
                    phase: 1.1,
                },
            ],
        }
    }
}

/// `[clik]`: closed-loop inverse kinematics (spec §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClikSection {
    /// `K_f`, 1/s. Default 30.
    pub kf: f64,
    /// `ρ` of the damped pseudo-inverse. Default 1e−6.
    pub rho: f64,
    /// Filter time constant on `q̈_r`, s. Default 0.05.
    pub accel_filter: f64,
}

impl Default for ClikSection {
    fn default() -> Self {
        Self {
            kf: 30.0,
            rho: 1e-6,
            accel_filter: 0.05,
        }
    }
}

/// Which controller drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's scheme: optimal admittance + CLIK + saturated ADP critic.
    Adp,
    /// Baseline: optimal admittance + CLIK + computed torque
    /// (`[computed_torque]`), saturated at `±A`.
    ComputedTorque,
    /// Baseline: fixed mass–damper–spring admittance (`[fixed_admittance]`)
    /// + CLIK + the ADP critic.
    FixedAdmittance,
    /// `[open_loop]` torque profile.
    OpenLoop,
}

impl ControllerKind {
    /// The scenario spelling (`adp`, `computed_torque`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Adp => "adp",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::FixedAdmittance => "fixed_admittance",
            ControllerKind::OpenLoop => "open_loop",
        }
    }
}

/// `[computed_torque]`: the computed-torque baseline's gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComputedTorqueSection {
    /// Natural frequency `ω` of the joint error dynamics, rad/s
    /// (`K_p = ω²`, `K_d = 2ζω`). Default 30.
    pub natural_frequency: f64,
    /// Damping ratio `ζ`. Default 1 (critical).
    pub damping_ratio: f64,
}

impl Default for ComputedTorqueSection {
    fn default() -> Self {
        Self {
            natural_frequency: 30.0,
            damping_ratio: 1.0,
        }
    }
}

/// `[fixed_admittance]`: the fixed-admittance baseline,
/// `M_a ë + D_a ė + K_a e = F`, `x_r = x_d + e`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixedAdmittanceSection {
    /// Virtual mass `M_a`, kg. Default 0.1.
    pub mass: f64,
    /// Virtual damping `D_a`, N·s/m. Default 0.7 (ζ ≈ 1.1 with the defaults).
    pub damping: f64,
    /// Virtual stiffness `K_a`, N/m. Default 1.
    pub stiffness: f64,
}

impl Default for FixedAdmittanceSection {
    fn default() -> Self {
        Self {
            mass: 0.1,
            damping: 0.7,
            stiffness: 1.0,
        }
    }
}

/// `[sensor]`: force-sensor imperfections, all off by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSection {
    /// Standard deviation of Gaussian noise on each force axis, per
    /// control-step sample, N. Default 0 (none).
    pub noise_std: f64,
    /// Constant bias added to the sensed force `[x, y, z]`, N. Default zeros.
    pub bias: [f64; 3],
    /// Time constant of a first-order low-pass filter on the sensed force,
    /// s. Default 0 (no filter).
    pub filter_time_constant: f64,
    /// Seed of the noise generator. Default 0.
    pub seed: u64,
}

impl Default for SensorSection {
    fn default() -> Self {
        Self {
            noise_std: 0.0,
            bias: [0.0; 3],
            filter_time_constant: 0.0,
            seed: 0,
        }
    }
}

/// `[actuator]`: actuator and joint imperfections, all off by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSection {
    /// Control steps between a torque command and its application. Default 0.
    pub delay_steps: usize,
    /// Viscous friction at every joint (torque `−b q̇`), added to the URDF's
    /// `<dynamics damping>`, N·m·s/rad. Default 0. The controllers do not
    /// know it.
    pub joint_friction: f64,
}

impl Default for ActuatorSection {
    fn default() -> Self {
        Self {
            delay_steps: 0,
            joint_friction: 0.0,
        }
    }
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `adp` (default, the paper's), `computed_torque`, `fixed_admittance`
    /// (the baselines) or `open_loop`.
    pub kind: ControllerKind,
    /// `Λ = λ I` of the sliding variable, 1/s. Default 10 (spec §1 [choice]).
    pub lambda: f64,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Adp,
            lambda: 10.0,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Write every k-th control step to `timeseries.csv`. Default 1.
    pub log_every: usize,
    /// Record the critic weights every this many steps (`weights.csv`). Default 10.
    pub weight_log_every: usize,
    /// Write the PNG plots. Default true.
    pub plots: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            log_every: 1,
            weight_log_every: 10,
            plots: true,
        }
    }
}

/// `[render]`: frames and video (`adpsim run --render/--video`, `reproduce`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSection {
    /// Image width, pixels (even). Default 1280.
    pub width: u32,
    /// Image height, pixels (even). Default 720.
    pub height: u32,
    /// Frames per second of simulated time, also the video's rate. Default 50.
    pub fps: f64,
    /// `perspective` (default) or `top_down`.
    pub camera: String,
    /// Force arrow length per newton, m/N. Default 5.
    pub force_scale: f64,
    /// Graphics backends: `auto` (default), `all`, `gl`, `vulkan`, …
    pub backends: String,
}

impl Default for RenderSection {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            fps: 50.0,
            camera: "perspective".into(),
            force_scale: 5.0,
            backends: "auto".into(),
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
    /// Desired trajectory (Sec. 4.1).
    pub reference: ReferenceConfig,
    /// Trajectory modifier.
    pub admittance: AdmittanceSection,
    /// Probing episode and policy iteration.
    pub learning: LearningSection,
    /// CLIK.
    pub clik: ClikSection,
    /// The ADP critic (spec §5).
    pub critic: CriticConfig,
    /// Which controller.
    pub controller: ControllerSection,
    /// Computed-torque baseline.
    pub computed_torque: ComputedTorqueSection,
    /// Fixed-admittance baseline.
    pub fixed_admittance: FixedAdmittanceSection,
    /// Open-loop profile.
    pub open_loop: OpenLoopSection,
    /// Force-sensor imperfections.
    pub sensor: SensorSection,
    /// Actuator imperfections.
    pub actuator: ActuatorSection,
    /// What to write.
    pub output: OutputSection,
    /// Frames and video.
    pub render: RenderSection,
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
            reference: ReferenceConfig::default(),
            admittance: AdmittanceSection::default(),
            learning: LearningSection::default(),
            clik: ClikSection::default(),
            critic: CriticConfig::default(),
            controller: ControllerSection::default(),
            computed_torque: ComputedTorqueSection::default(),
            fixed_admittance: FixedAdmittanceSection::default(),
            open_loop: OpenLoopSection::default(),
            sensor: SensorSection::default(),
            actuator: ActuatorSection::default(),
            output: OutputSection::default(),
            render: RenderSection::default(),
        }
    }
}

impl Scenario {
    /// Parse TOML text, apply `key=value` overrides, type-check, range-check.
    pub fn from_toml_str(text: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ScenarioError::Toml {
                    message: e.to_string(),
                })?;
        for o in overrides {
            error::apply_override(&mut table, o)?;
        }
        error::check_known_keys(&table)?;
        let scenario: Scenario =
            toml::Value::Table(table)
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
        check(
            "timing.control_period",
            self.timing.control_period,
            |v| v > 0.0 && v <= 0.1,
            "0 < value ≤ 0.1 s",
        )?;
        check(
            "timing.duration",
            self.timing.duration,
            |v| v > 0.0 && v <= 3600.0,
            "0 < value ≤ 3600 s",
        )?;
        check(
            "timing.max_joint_speed",
            self.timing.max_joint_speed,
            |v| v > 0.0,
            "> 0 rad/s",
        )?;
        check(
            "robot.torque_limit",
            self.robot.torque_limit,
            |v| v > 0.0,
            "> 0 N·m",
        )?;
        for (i, v) in self.robot.q0.iter().enumerate() {
            check(
                &format!("robot.q0[{i}]"),
                *v,
                |_| true,
                "a finite angle, rad",
            )?;
        }
        for (i, v) in self.robot.qd0.iter().enumerate() {
            check(
                &format!("robot.qd0[{i}]"),
                *v,
                |_| true,
                "a finite rate, rad/s",
            )?;
        }
        check(
            "surface.x0",
            self.surface.x0,
            |_| true,
            "a finite position, m",
        )?;
        check(
            "surface.stiffness",
            self.surface.stiffness,
            |v| v >= 0.0,
            "≥ 0 N/m",
        )?;
        check(
            "surface.damping",
            self.surface.damping,
            |v| v >= 0.0,
            "≥ 0 N·s/m",
        )?;
        error::check_count("analytic.substeps", self.analytic.substeps, 1, 10_000)?;
        error::check_count("rapier.substeps", self.rapier.substeps, 1, 10_000)?;
        error::check_count(
            "rapier.solver_iterations",
            self.rapier.solver_iterations,
            1,
            1_000,
        )?;
        check(
            "rapier.plate_mass",
            self.rapier.plate_mass,
            |v| v > 0.0,
            "> 0 kg",
        )?;
        check(
            "rapier.contact_frequency",
            self.rapier.contact_frequency,
            |v| v > 0.0,
            "> 0 Hz",
        )?;
        check(
            "reference.x_start",
            self.reference.x_start,
            |_| true,
            "a finite position, m",
        )?;
        check(
            "reference.u_d",
            self.reference.u_d,
            |v| v < 0.0,
            "< 0 1/s (a decaying reference)",
        )?;
        check(
            "reference.y",
            self.reference.y,
            |_| true,
            "a finite position, m",
        )?;
        check("admittance.q_e1", self.admittance.q_e1, |v| v >= 0.0, "≥ 0")?;
        check("admittance.r_e", self.admittance.r_e, |v| v > 0.0, "> 0")?;
        check(
            "admittance.manual_gain[0]",
            self.admittance.manual_gain[0],
            |v| v != 0.0,
            "finite and ≠ 0",
        )?;
        check(
            "admittance.manual_gain[1]",
            self.admittance.manual_gain[1],
            |_| true,
            "finite",
        )?;
        check(
            "admittance.filter_time_constant",
            self.admittance.filter_time_constant,
            |v| v >= 0.0,
            "≥ 0 s",
        )?;
        check(
            "admittance.workspace_margin",
            self.admittance.workspace_margin,
            |v| v >= 0.0,
            "≥ 0 m",
        )?;
        check(
            "learning.duration",
            self.learning.duration,
            |v| v > 0.0 && v <= 3600.0,
            "0 < value ≤ 3600 s",
        )?;
        check(
            "learning.sample_period",
            self.learning.sample_period,
            |v| v >= self.timing.control_period,
            "≥ timing.control_period, s",
        )?;
        check("learning.eps", self.learning.eps, |v| v > 0.0, "> 0")?;
        error::check_count(
            "learning.max_iterations",
            self.learning.max_iterations,
            1,
            10_000,
        )?;
        for (i, t) in self.learning.probe.iter().enumerate() {
            check(
                &format!("learning.probe[{i}].amplitude"),
                t.amplitude,
                |_| true,
                "finite, m",
            )?;
            check(
                &format!("learning.probe[{i}].frequency"),
                t.frequency,
                |v| v >= 0.0,
                "≥ 0 Hz",
            )?;
            check(
                &format!("learning.probe[{i}].phase"),
                t.phase,
                |_| true,
                "finite, rad",
            )?;
        }
        check("clik.kf", self.clik.kf, |v| v > 0.0, "> 0 1/s")?;
        check("clik.rho", self.clik.rho, |v| v >= 0.0, "≥ 0")?;
        check(
            "clik.accel_filter",
            self.clik.accel_filter,
            |v| v >= 0.0,
            "≥ 0 s",
        )?;
        let c = &self.critic;
        check("critic.eta", c.eta, |v| v > 0.0, "> 0")?;
        check("critic.alpha_h", c.alpha_h, |v| v >= 0.0, "≥ 0")?;
        check("critic.q", c.q, |v| v >= 0.0, "≥ 0")?;
        check("critic.r", c.r, |v| v > 0.0, "> 0")?;
        check("critic.f1", c.f1, |_| true, "finite")?;
        check("critic.f2", c.f2, |_| true, "finite")?;
        check("critic.w0", c.w0, |_| true, "finite")?;
        if c.centres.is_empty() || c.centres.iter().any(|v| !v.is_finite()) {
            return Err(ScenarioError::OutOfRange {
                key: "critic.centres".into(),
                value: format!("{:?}", c.centres),
                expected: "a non-empty list of finite numbers".into(),
            });
        }
        check(
            "controller.lambda",
            self.controller.lambda,
            |v| v > 0.0,
            "> 0 1/s",
        )?;
        check(
            "computed_torque.natural_frequency",
            self.computed_torque.natural_frequency,
            |v| v > 0.0,
            "> 0 rad/s",
        )?;
        check(
            "computed_torque.damping_ratio",
            self.computed_torque.damping_ratio,
            |v| v > 0.0,
            "> 0",
        )?;
        check(
            "fixed_admittance.mass",
            self.fixed_admittance.mass,
            |v| v > 0.0,
            "> 0 kg",
        )?;
        check(
            "fixed_admittance.damping",
            self.fixed_admittance.damping,
            |v| v >= 0.0,
            "≥ 0 N·s/m",
        )?;
        check(
            "fixed_admittance.stiffness",
            self.fixed_admittance.stiffness,
            |v| v >= 0.0,
            "≥ 0 N/m",
        )?;
        check(
            "sensor.noise_std",
            self.sensor.noise_std,
            |v| v >= 0.0,
            "≥ 0 N",
        )?;
        for (i, b) in self.sensor.bias.iter().enumerate() {
            check(&format!("sensor.bias[{i}]"), *b, |_| true, "finite, N")?;
        }
        check(
            "sensor.filter_time_constant",
            self.sensor.filter_time_constant,
            |v| v >= 0.0,
            "≥ 0 s",
        )?;
        error::check_count(
            "actuator.delay_steps",
            self.actuator.delay_steps,
            0,
            100_000,
        )?;
        check(
            "actuator.joint_friction",
            self.actuator.joint_friction,
            |v| v >= 0.0,
            "≥ 0 N·m·s/rad",
        )?;
        error::check_count("output.log_every", self.output.log_every, 1, 1_000_000)?;
        error::check_count(
            "output.weight_log_every",
            self.output.weight_log_every,
            0,
            1_000_000,
        )?;
        for (i, t) in self.open_loop.terms.iter().enumerate() {
            check(
                &format!("open_loop.terms[{i}].amplitude"),
                t.amplitude,
                |_| true,
                "finite, N·m",
            )?;
            check(
                &format!("open_loop.terms[{i}].frequency"),
                t.frequency,
                |v| v >= 0.0,
                "≥ 0 Hz",
            )?;
            check(
                &format!("open_loop.terms[{i}].phase"),
                t.phase,
                |_| true,
                "finite, rad",
            )?;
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
        // The desired trajectory runs from (x_start, y) to (0, y): both ends
        // (and so the segment, the annulus being convex outward) in reach.
        let (inner, reach) = model.reach_radii();
        let base = model.joints[0].origin.translation.vector;
        for (key, x) in [
            ("reference.y", 0.0),
            ("reference.x_start", self.reference.x_start),
        ] {
            let r = (x - base.x).hypot(self.reference.y - base.y);
            if self.controller.kind != ControllerKind::OpenLoop && !(inner..=reach).contains(&r) {
                return Err(ScenarioError::OutOfRange {
                    key: key.into(),
                    value: format!(
                        "x_d = ({x}, {}) m, {r:.4} m from the base",
                        self.reference.y
                    ),
                    expected: format!(
                        "a desired trajectory within the arm's reach, {inner:.4}–{reach:.4} m from the base"
                    ),
                });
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
            joint_friction: if self.actuator.joint_friction > 0.0 {
                vec![self.actuator.joint_friction; model.dof()]
            } else {
                Vec::new()
            },
        }
    }

    /// The sensor and actuator imperfections of `[sensor]` and `[actuator]`.
    pub fn imperfections(&self) -> ImperfectConfig {
        ImperfectConfig {
            force_noise_std: self.sensor.noise_std,
            force_bias: self.sensor.bias,
            force_filter_time_constant: self.sensor.filter_time_constant,
            torque_delay_steps: self.actuator.delay_steps,
            seed: self.sensor.seed,
        }
    }

    /// Build the plant of the given kind.
    pub fn build_plant(
        &self,
        kind: PlantKind,
        model: &Arc<Model>,
    ) -> Result<Box<dyn Plant + Send>, ScenarioError> {
        let cfg = self.plant_config(model);
        let plant: Box<dyn Plant + Send> = match kind {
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
                    contact_frequency: self.rapier.contact_frequency,
                },
            )?),
        };
        let imperfect = self.imperfections();
        Ok(if imperfect.is_ideal() {
            plant
        } else {
            Box::new(Imperfect::new(plant, imperfect)?)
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
                BUILTIN_URDFS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}
