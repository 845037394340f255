//! `[admittance]` and `[learning]`: the settings of the modifier's gain and
//! of the probing episode that learns it.

use crate::config::{check, check_count, InvalidSetting};
use crate::control::ProbeTerm;

/// Which gain `K_e` the trajectory modifier uses.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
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

/// Coordinates in which `K_e^pro` is learnt.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Coordinates {
    /// `ξ = [x, x_d]`, the paper's literal scheme.
    Absolute,
    /// `ξ = [x − x̂0, x_d]`, `x̂0` the position at first contact.
    Contact,
}

impl Coordinates {
    /// `"absolute"` or `"contact"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Coordinates::Absolute => "absolute",
            Coordinates::Contact => "contact",
        }
    }
}

/// The trajectory modifier's design and gain. Scenario section `[admittance]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AdmittanceConfig {
    /// Tracking weight `Q_E1` of cost (9), ≥ 0. Default 1 (paper).
    pub q_e1: f64,
    /// Force weight `R_E` of cost (9), > 0. Default 1 (paper).
    pub r_e: f64,
    /// How `R_E` meets the surface's stiffness: `stiffness` weighs the force
    /// by `R_E / G_E²` (the penetration it stands for, `F / G_E`), so that
    /// the design is the same on any surface (the law settles at the same
    /// penetration); `none` weighs newtons as they are. Default `stiffness`
    /// (the same on the paper's `G_E = 1 N/m`).
    pub r_e_scale: ForceWeightScale,
    /// Which `K_e` to use: `opt`, `pro`, `pro-contact`, `manual`. Default `opt`.
    pub gain: GainChoice,
    /// The gain used when `gain = "manual"`, `[K_e1, K_e2]`, `K_e1 ≠ 0`.
    /// Default `K_e^opt` of the paper's design.
    pub manual_gain: [f64; 2],
    /// Low-pass time constant on the modification `x_r − x_d`, s, ≥ 0 (0: no filter). Default 0.05.
    pub filter_time_constant: f64,
    /// Feed the modification's derivative into `ẋ_r`. Default true.
    pub modification_feedforward: bool,
    /// Keep `x_r` this far inside the arm's reach, m, ≥ 0. Default 0.01.
    pub workspace_margin: f64,
}

impl Default for AdmittanceConfig {
    fn default() -> Self {
        Self {
            q_e1: 1.0,
            r_e: 1.0,
            r_e_scale: ForceWeightScale::Stiffness,
            gain: GainChoice::Opt,
            manual_gain: [-0.41421, 0.68296],
            filter_time_constant: 0.05,
            modification_feedforward: true,
            workspace_margin: 0.01,
        }
    }
}

/// `admittance.r_e_scale`: how the force weight of cost (9) meets `G_E`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ForceWeightScale {
    /// `R_E` as given: newtons weighed against metres.
    None,
    /// `R_E / G_E²`: the force weighed as the penetration it stands for.
    Stiffness,
}

impl AdmittanceConfig {
    /// The force weight of cost (9) on a surface of stiffness `g` (N/m):
    /// `R_E`, or `R_E / G_E²` (`R_E` itself where `G_E = 0`).
    pub fn force_weight(&self, g: f64) -> f64 {
        match self.r_e_scale {
            ForceWeightScale::Stiffness if g > 0.0 => self.r_e / (g * g),
            _ => self.r_e,
        }
    }

    /// Range checks (keys are the field names).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("q_e1", self.q_e1, |v| v >= 0.0, "≥ 0")?;
        check("r_e", self.r_e, |v| v > 0.0, "> 0")?;
        check(
            "manual_gain[0]",
            self.manual_gain[0],
            |v| v != 0.0,
            "finite and ≠ 0",
        )?;
        check("manual_gain[1]", self.manual_gain[1], |_| true, "finite")?;
        check(
            "filter_time_constant",
            self.filter_time_constant,
            |v| v >= 0.0,
            "≥ 0 s",
        )?;
        check(
            "workspace_margin",
            self.workspace_margin,
            |v| v >= 0.0,
            "≥ 0 m",
        )
    }
}

/// The probing episode and the policy iteration (12)–(14). Scenario section
/// `[learning]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LearningConfig {
    /// Length of the probing episode, s, in (0, 3600]. Default 20.
    pub duration: f64,
    /// Data interval `t_{k+1} − t_k`, s, ≥ the control period. Default 0.01.
    pub sample_period: f64,
    /// Integrate each interval by the trapezoid rule over every control
    /// step inside it (true) or over its two end samples only (false, the
    /// literal reading). Default true.
    pub fine_integration: bool,
    /// Stop when `‖p̂^(k) − p̂^(k−1)‖ < eps`, > 0. Default 1e−8.
    pub eps: f64,
    /// Iteration limit, 1..=10000. Default 50.
    pub max_iterations: usize,
    /// Sinusoids added to the x reference during probing (m, Hz, rad).
    /// Default three of 3, 2 and 1.5 mm.
    pub probe: Vec<ProbeTerm>,
}

impl Default for LearningConfig {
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

impl LearningConfig {
    /// Range checks (keys are the field names; `probe[i].amplitude` …);
    /// `control_period` bounds the sample period from below.
    pub fn validate(&self, control_period: f64) -> Result<(), InvalidSetting> {
        check(
            "duration",
            self.duration,
            |v| v > 0.0 && v <= 3600.0,
            "0 < value ≤ 3600 s",
        )?;
        check(
            "sample_period",
            self.sample_period,
            |v| v >= control_period,
            "≥ timing.control_period, s",
        )?;
        check("eps", self.eps, |v| v > 0.0, "> 0")?;
        check_count("max_iterations", self.max_iterations, 1, 10_000)?;
        for (i, t) in self.probe.iter().enumerate() {
            t.validate()
                .map_err(|e| e.in_section(&format!("probe[{i}]")))?;
        }
        Ok(())
    }
}
