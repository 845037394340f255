//! Plants: the robot and its environment, simulated two ways behind one
//! [`Plant`] trait.
//!
//! - [`AnalyticPlant`]: the model's own `M, C, G` integrated with a fixed-step
//!   explicit Runge–Kutta method ([`Integrator`], given by its [`Tableau`]),
//!   contact force from the surface law (48) — the plant the paper's proofs
//!   assume.
//! - [`RapierPlant`]: a reduced-coordinate multibody in Rapier, pressing on a
//!   real plate whose contact force is read from the contact solver.
//!
//! Both clamp the commanded torque to `±A` (the actuator, [`Actuator`]),
//! advance one control period per [`Plant::step`], and report an
//! [`Observation`]. [`Imperfect`] wraps either one in a noisy, biased,
//! filtered force sensor and a delayed actuator.

pub mod analytic;
pub mod imperfect;
pub mod integrator;
mod kind;
pub mod rapier;

pub use analytic::{AnalyticConfig, AnalyticPlant};
pub use imperfect::{ActuatorConfig, Imperfect, SensorConfig};
pub use integrator::{Integrator, Tableau};
pub use kind::PlantKind;
pub use rapier::{RapierConfig, RapierPlant};

use crate::config::InvalidSetting;
use crate::model::ModelError;
use nalgebra::Vector3;

/// The environment's surface law, paper eq. (48) with `F = max(0, ·)`:
/// `F = max(0, −C_E ẋ − G_E (x − x0))` when `x ≤ x0`, else 0, along +x.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// Position of the surface face `x0`, m (default 0.0367).
    pub x0: f64,
    /// Stiffness `G_E`, N/m (default 1.0).
    pub stiffness: f64,
    /// Damping `C_E`, N·s/m (default 0.1).
    pub damping: f64,
}

impl Default for Surface {
    fn default() -> Self {
        Self {
            x0: 0.0367,
            stiffness: 1.0,
            damping: 0.1,
        }
    }
}

impl Surface {
    /// Half the Rapier plate's extent along y, m: it spans `y ∈ [−1.5,
    /// 1.5]`. The analytic plant's surface is the whole half-space.
    pub const HALF_WIDTH: f64 = 1.5;
    /// Half the Rapier plate's extent along z, m: it spans `z ∈ [−0.2, 0.2]`.
    pub const HALF_HEIGHT: f64 = 0.2;

    /// Range checks (keys `x0`, `stiffness`, `damping`).
    pub fn validate(&self) -> Result<(), crate::config::InvalidSetting> {
        use crate::config::check;
        check("x0", self.x0, |_| true, "a finite position, m")?;
        check("stiffness", self.stiffness, |v| v >= 0.0, "≥ 0 N/m")?;
        check("damping", self.damping, |v| v >= 0.0, "≥ 0 N·s/m")
    }

    /// Force the surface exerts along +x on a point at `x` moving at `xdot`, N.
    pub fn force(&self, x: f64, xdot: f64) -> f64 {
        if x <= self.x0 {
            (-self.damping * xdot - self.stiffness * (x - self.x0)).max(0.0)
        } else {
            0.0
        }
    }
}

/// What a plant reports after each step (its sensors). Sizes: `n` = joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Simulated time, s.
    pub t: f64,
    /// Joint angles, rad, n.
    pub q: Vec<f64>,
    /// Joint rates, rad/s, n.
    pub qd: Vec<f64>,
    /// End-effector point, world frame, m.
    pub ee_position: Vector3<f64>,
    /// End-effector velocity, world frame, m/s.
    pub ee_velocity: Vector3<f64>,
    /// Sensed contact force on the end effector, world frame, N.
    pub force: Vector3<f64>,
    /// The force sensor reads contact.
    pub contact: bool,
    /// Current x of the surface face (the plate moves on Rapier), m.
    pub surface_x: f64,
    /// With link collisions on: the bodies whose link shapes touched the
    /// surface at the end of the last period, bit `b` for body `b` (joint
    /// `b`'s; see [`link_contact_bit`]); `None` with link collisions off.
    pub link_contacts: Option<u64>,
}

impl Observation {
    /// All-zero observation for `n` joints.
    pub fn zeros(n: usize) -> Self {
        Self {
            t: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            ee_position: Vector3::zeros(),
            ee_velocity: Vector3::zeros(),
            force: Vector3::zeros(),
            contact: false,
            surface_x: 0.0,
            link_contacts: None,
        }
    }
}

/// The bit of body `b` in [`Observation::link_contacts`]: `1 << b`, with
/// bodies from 52 on sharing bit 52 so that the mask is exact as a float
/// column.
pub fn link_contact_bit(b: usize) -> u64 {
    1u64 << b.min(52)
}

/// The actuator: clamps each commanded torque to `[−A_i, A_i]` (paper eq. 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Torque bound per joint `A_i`, N·m, n. Positive (may be infinite).
    pub limit: Vec<f64>,
}

impl Actuator {
    /// `out = sat_A(cmd)`. A NaN command is passed through (the runner's
    /// divergence check catches it).
    pub fn saturate(&self, cmd: &[f64], out: &mut [f64]) {
        for ((o, &c), &a) in out.iter_mut().zip(cmd).zip(&self.limit) {
            *o = c.clamp(-a, a);
        }
    }
}

/// Settings both plants share.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// Control period: one [`Plant::step`] advances this much, s (default 1e-3).
    pub control_period: f64,
    /// Actuator bound per joint `A`, N·m, n (default: the URDF effort limits).
    pub torque_limit: Vec<f64>,
    /// The contact surface; `None`: free space.
    pub surface: Option<Surface>,
    /// Initial joint angles, rad, n.
    pub q0: Vec<f64>,
    /// Initial joint rates, rad/s, n.
    pub qd0: Vec<f64>,
    /// Viscous joint friction `b_i` (torque `−b_i q̇_i`), added to the URDF's
    /// `<dynamics damping>`, N·m·s/rad, n ≥ 0 each; empty (the default)
    /// means none.
    pub joint_friction: Vec<f64>,
    /// Whether the links' collision shapes ([`crate::model::link_shapes`])
    /// touch the surface too, besides the end-effector ball (default
    /// `false`).
    pub link_collisions: bool,
}

/// Errors from building or stepping a plant.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum PlantError {
    /// The robot model is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A plant-specific setting ([`AnalyticConfig`], [`RapierConfig`]) out of
    /// range; its key is `analytic.…` or `rapier.…`.
    #[error("plant setting {0}")]
    Setting(#[from] InvalidSetting),
    /// A [`PlantConfig`] value out of range, or a model the plant cannot
    /// simulate.
    #[error("plant setting `{key}` = {value} is out of range: {expected}")]
    BadConfig {
        /// The setting, e.g. `torque_limit` or `surface.stiffness`.
        key: &'static str,
        /// The offending value, as written.
        value: String,
        /// What would be accepted.
        expected: String,
    },
    /// A signal became NaN/inf or ran past its bound.
    #[error("simulation diverged at t = {t:.4} s: {signal}")]
    Diverged {
        /// What diverged.
        signal: String,
        /// Simulated time when it was detected, s.
        t: f64,
    },
}

impl PlantConfig {
    /// Total viscous damping of joint `i`: the URDF's `<dynamics damping>`
    /// plus [`joint_friction`](PlantConfig::joint_friction), N·m·s/rad.
    pub fn joint_damping(&self, model: &crate::model::Model, i: usize) -> f64 {
        model.joints[i].damping + self.joint_friction.get(i).copied().unwrap_or(0.0)
    }

    /// Check sizes and ranges against `n` joints.
    pub fn validate(&self, n: usize) -> Result<(), PlantError> {
        let bad = |key, value: String, expected: &str| {
            Err(PlantError::BadConfig {
                key,
                value,
                expected: expected.to_string(),
            })
        };
        if !(self.control_period.is_finite() && self.control_period > 0.0) {
            return bad(
                "control_period",
                self.control_period.to_string(),
                "a positive number of seconds",
            );
        }
        if self.torque_limit.len() != n || self.torque_limit.iter().any(|a| a.is_nan() || *a <= 0.0)
        {
            return bad(
                "torque_limit",
                format!("{:?}", self.torque_limit),
                &format!("{n} positive values, N·m"),
            );
        }
        if self.q0.len() != n || self.q0.iter().any(|v| !v.is_finite()) {
            return bad(
                "q0",
                format!("{:?}", self.q0),
                &format!("{n} finite angles, rad"),
            );
        }
        if self.qd0.len() != n || self.qd0.iter().any(|v| !v.is_finite()) {
            return bad(
                "qd0",
                format!("{:?}", self.qd0),
                &format!("{n} finite rates, rad/s"),
            );
        }
        if !(self.joint_friction.is_empty() || self.joint_friction.len() == n)
            || self
                .joint_friction
                .iter()
                .any(|b| !(b.is_finite() && *b >= 0.0))
        {
            return bad(
                "joint_friction",
                format!("{:?}", self.joint_friction),
                &format!("none, or {n} values ≥ 0 N·m·s/rad"),
            );
        }
        if let Some(s) = &self.surface {
            if !s.x0.is_finite() {
                return bad("surface.x0", s.x0.to_string(), "a finite position, m");
            }
            if !(s.stiffness.is_finite() && s.stiffness >= 0.0) {
                return bad("surface.stiffness", s.stiffness.to_string(), "≥ 0 N/m");
            }
            if !(s.damping.is_finite() && s.damping >= 0.0) {
                return bad("surface.damping", s.damping.to_string(), "≥ 0 N·s/m");
            }
        }
        Ok(())
    }
}

/// A simulated robot in its environment.
///
/// In: a joint-torque command per control period (n, N·m; the plant's
/// actuator clamps it to `±A`). Out: an [`Observation`] after each period.
pub trait Plant {
    /// Short name: `"analytic"` or `"rapier"`.
    fn name(&self) -> &'static str;
    /// Number of joints `n`.
    fn dof(&self) -> usize;
    /// The control period one [`Plant::step`] advances, s.
    fn control_period(&self) -> f64;
    /// The latest sensor readings.
    fn observation(&self) -> &Observation;
    /// The torque actually applied during the last step (after `sat_A`), n, N·m.
    fn applied_torque(&self) -> &[f64];
    /// Hold `sat_A(tau)` for one control period and advance.
    fn step(&mut self, tau: &[f64]) -> Result<(), PlantError>;
}
