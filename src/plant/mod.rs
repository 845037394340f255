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
pub mod stability;
pub mod tip;

pub use analytic::{AnalyticConfig, AnalyticPlant};
pub use imperfect::{ActuatorConfig, Imperfect, SensorConfig};
pub use integrator::{Integrator, Tableau};
pub use kind::PlantKind;
pub use rapier::{RapierConfig, RapierPlant};

use crate::config::InvalidSetting;
use crate::model::ModelError;
use nalgebra::Vector3;

/// The environment's surface: a plane face through `point` with unit
/// `normal` (out of the material, toward the robot), `size` across, and law
/// (48) along the normal. With `d = (p − point)·n` the signed distance of a
/// point `p` from the face, the surface pushes with `F = max(0, −C_E ḋ −
/// G_E d) n` when `d ≤ 0` and `p` lies over the face ([`Surface::covers`]),
/// else not at all. The paper's wall is `point = [x0, 0, 0]`,
/// `normal = [1, 0, 0]` ([`Surface::wall`]): `F = max(0, −C_E ẋ − G_E (x −
/// x0))` along +x for `x ≤ x0`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// A point of the face, world frame, m (default `[0.0367, 0, 0]`).
    pub point: [f64; 3],
    /// Unit normal of the face, out of the material (default `[1, 0, 0]`).
    pub normal: [f64; 3],
    /// Stiffness `G_E`, N/m (default 1.0).
    pub stiffness: f64,
    /// Damping `C_E`, N·s/m (default 0.1).
    pub damping: f64,
    /// Coulomb friction coefficient `μ` of the face, ≥ 0 (default 0: none).
    #[serde(default)]
    pub friction: f64,
    /// The face's extent along its tangents `(t_1, t_2)` ([`Surface::tangents`]),
    /// m, > 0: a rectangle centred on `point` (default [`Surface::SIZE`]).
    #[serde(default = "Surface::default_size")]
    pub size: [f64; 2],
}

impl Default for Surface {
    fn default() -> Self {
        Surface::wall(0.0367, 1.0, 0.1)
    }
}

impl Surface {
    /// The face's default extent along `(t_1, t_2)`, m: 3 m by 0.4 m (along
    /// `y` and `z` on the paper's wall, `|y| ≤ 1.5`, `|z| ≤ 0.2`).
    pub const SIZE: [f64; 2] = [3.0, 0.4];

    fn default_size() -> [f64; 2] {
        Self::SIZE
    }

    /// The face's tangents `(t_1, t_2)` for the unit normal `n`: `t_1` is
    /// world `ŷ` projected onto the face (world `x̂` when `n` is within 25°
    /// of `ŷ`), normalised; `t_2 = n × t_1`. The paper's wall has `(ŷ, ẑ)`.
    pub fn tangents_of(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let v = Self::tangent_hint(n);
        let t = v - n * v.dot(n);
        let l = t.norm();
        let t1 = if l == 1.0 { t } else { t / l };
        (t1, n.cross(&t1))
    }

    /// The world axis [`Surface::tangents_of`] projects onto the face.
    pub fn tangent_hint(n: &Vector3<f64>) -> Vector3<f64> {
        if n.y.abs() > 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        }
    }

    /// [`Surface::tangents_of`] this face's normal.
    pub fn tangents(&self) -> (Vector3<f64>, Vector3<f64>) {
        Self::tangents_of(&self.n())
    }

    /// Whether `p` lies over the face: its offsets from `point` along the
    /// tangents within half the `size`.
    pub fn covers(&self, p: &Vector3<f64>) -> bool {
        self.rect().covers(p)
    }

    /// The face's rectangle with its tangents worked out, for a plant that
    /// asks [`FaceRect::covers`] every step.
    pub fn rect(&self) -> FaceRect {
        let (t1, t2) = self.tangents();
        FaceRect {
            point: Vector3::from(self.point),
            t1,
            t2,
            half: [0.5 * self.size[0], 0.5 * self.size[1]],
        }
    }

    /// The paper's wall: the face `x = x0`, normal +x, the material at
    /// `x ≤ x0`.
    pub fn wall(x0: f64, stiffness: f64, damping: f64) -> Surface {
        Surface {
            point: [x0, 0.0, 0.0],
            normal: [1.0, 0.0, 0.0],
            stiffness,
            damping,
            friction: 0.0,
            size: Self::SIZE,
        }
    }

    /// The speed below which the friction law is linear in the sliding
    /// speed, m/s: it regularises Coulomb's sign so that both plants can
    /// integrate it (a sticking tip creeps at `|v_t| ≪ V_STICK`).
    pub const V_STICK: f64 = 1e-3;

    /// Coulomb friction on the tip, N: `F_t = −μ F_n v_t / √(|v_t|² +
    /// V_STICK²)`, with `v_t` the tip's velocity `v` less its normal part and
    /// `F_n` the normal force of law (48). Zero without friction or contact.
    pub fn friction_force(&self, normal_force: f64, v: &Vector3<f64>) -> Vector3<f64> {
        if self.friction == 0.0 || normal_force <= 0.0 {
            return Vector3::zeros();
        }
        let n = self.n();
        let vt = v - n * v.dot(&n);
        let speed = (vt.norm_squared() + Self::V_STICK * Self::V_STICK).sqrt();
        vt * (-self.friction * normal_force / speed)
    }

    /// Whether `normal` is the paper's wall's, along `+x` (drawn and
    /// plotted as the paper's wall; any other is a turned face).
    pub fn is_x_normal(normal: &[f64; 3]) -> bool {
        normal[1] == 0.0 && normal[2] == 0.0 && normal[0] > 0.0
    }

    /// The unit normal `n`.
    pub fn n(&self) -> Vector3<f64> {
        Vector3::from(self.normal)
    }

    /// The face's offset along the normal, `point·n`, m (`x0` for the
    /// paper's wall).
    pub fn offset(&self) -> f64 {
        Vector3::from(self.point).dot(&self.n())
    }

    /// Signed distance `d = p·n − point·n` of a point from the face, m
    /// (negative inside the material).
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        p.dot(&self.n()) - self.offset()
    }

    /// Range checks (keys `point`, `normal`, `stiffness`, `damping`,
    /// `friction`, `size`).
    pub fn validate(&self) -> Result<(), crate::config::InvalidSetting> {
        use crate::config::{check, check_each};
        check_each("point", &self.point, |_| true, "a finite point, m")?;
        check_each("normal", &self.normal, |_| true, "finite")?;
        let len = self.n().norm();
        if (len - 1.0).abs() > 1e-9 {
            return Err(crate::config::InvalidSetting::new(
                "normal",
                format!("{:?}", self.normal),
                "a unit vector (any nonzero vector in a scenario, which normalises it)",
            ));
        }
        check("stiffness", self.stiffness, |v| v >= 0.0, "≥ 0 N/m")?;
        check("damping", self.damping, |v| v >= 0.0, "≥ 0 N·s/m")?;
        check("friction", self.friction, |v| v >= 0.0, "≥ 0")?;
        check_each("size", &self.size, |v| v > 0.0, "> 0 m")
    }

    /// Law (48) along the normal: the force's size, N, on a point at
    /// signed distance `d` (m) moving away from the face at `ḋ` (m/s).
    pub fn force(&self, d: f64, ddot: f64) -> f64 {
        if d <= 0.0 {
            (-self.damping * ddot - self.stiffness * d).max(0.0)
        } else {
            0.0
        }
    }
}

/// A face's rectangle ([`Surface::rect`]): its point, tangents and half
/// sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceRect {
    /// The face's point (its centre), world, m.
    pub point: Vector3<f64>,
    /// First tangent, unit.
    pub t1: Vector3<f64>,
    /// Second tangent, unit.
    pub t2: Vector3<f64>,
    /// Half the extent along `t1`, `t2`, m.
    pub half: [f64; 2],
}

impl FaceRect {
    /// Whether `p` lies over the face ([`Surface::covers`]).
    pub fn covers(&self, p: &Vector3<f64>) -> bool {
        let r = p - self.point;
        r.dot(&self.t1).abs() <= self.half[0] && r.dot(&self.t2).abs() <= self.half[1]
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
    /// A surface, and a tip with nothing to touch it with.
    #[error(
        "the tip link `{link}` has no <collision> or <visual> geometry to touch the \
         surface with: give it one in the URDF (a sphere, box, cylinder, capsule or mesh), \
         or set `robot.tip_radius` (m) for a ball about its origin"
    )]
    NoTipGeometry {
        /// The tip link.
        link: String,
    },
    /// No step count keeps the plant's integration stable at this control
    /// period: refused before simulating.
    #[error(
        "`{key}`: the arm's fastest mode needs a step of at most {step_s:.3e} s \
         (half its longest stable step), more than {max} substeps of the control \
         period {period_s} s; set `timing.control_period` to at most {period_max_s:.3e} s \
         (or check the URDF's damping and inertias: {why})"
    )]
    Unstable {
        /// The setting, e.g. `analytic.substeps`.
        key: &'static str,
        /// The step needed, s.
        step_s: f64,
        /// The control period, s.
        period_s: f64,
        /// The most substeps allowed.
        max: usize,
        /// The longest control period the most substeps would keep stable, s.
        period_max_s: f64,
        /// The fastest modes, in words.
        why: String,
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
            if let Err(e) = s.validate() {
                return Err(PlantError::Setting(e.in_section("surface")));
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
