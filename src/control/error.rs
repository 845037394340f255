//! Errors of building a controller block.

use crate::config::InvalidSetting;

/// Why a controller block could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A setting out of range (the key names the field).
    #[error(transparent)]
    Setting(#[from] InvalidSetting),
    /// A gain that law (16) cannot use.
    #[error("gain K_e = {k:?} cannot be used in law (16): K_e1 must be finite and non-zero")]
    UnusableGain {
        /// The gain `[K_e1, K_e2]`.
        k: [f64; 2],
    },
    /// Inverse kinematics found no joint angles for a task-space point.
    #[error("inverse kinematics: the point ({:.4}, {:.4}) m is out of the arm's reach (closest {miss:.3e} m off)", target[0], target[1])]
    OutOfReach {
        /// The point, m.
        target: [f64; 2],
        /// The distance left at the best joint angles found, m.
        miss: f64,
    },
    /// Inverse kinematics found no joint angles within the joint limits for
    /// a pose ([`crate::control::clik::inverse_kinematics_pose`]).
    #[error("inverse kinematics: the pose at ({:.4}, {:.4}, {:.4}) m is out of the arm's reach within its joint limits (closest {position_miss:.3e} m{} off)", target[0], target[1], target[2], rad_part(orientation_miss))]
    PoseOutOfReach {
        /// The target position, m (world).
        target: [f64; 3],
        /// The distance left in the task's position rows at the best joint
        /// angles found, m.
        position_miss: f64,
        /// The orientation error left in the task's angular rows, rad;
        /// `None` for a task without them.
        orientation_miss: Option<f64>,
    },
    /// No seed of a pose search
    /// ([`crate::control::clik::inverse_kinematics_pose_search`]) led
    /// inverse kinematics to the pose within the joint limits (boxed: the
    /// closest pose and its joints keep the error small where it passes).
    #[error("{0}")]
    PoseNotFound(Box<PoseSearchMiss>),
    /// A joint vector of the wrong length.
    #[error("{what}: {got} values for an arm of {expected} joints")]
    WrongLength {
        /// What it is (`q_r(0)`, `posture`, `q_guess`).
        what: &'static str,
        /// The arm's number of joints.
        expected: usize,
        /// The vector's length.
        got: usize,
    },
    /// The ARE (11) has no stabilising solution for the design.
    #[error(transparent)]
    Are(#[from] super::admittance::are::AreError),
    /// Policy iteration (12)–(14) failed.
    #[error(transparent)]
    PolicyIteration(#[from] super::admittance::pi::PiError),
}

/// `" and 1.000e-3 rad"`, or nothing without an orientation miss.
fn rad_part(miss: &Option<f64>) -> String {
    miss.map(|o| format!(" and {o:.3e} rad"))
        .unwrap_or_default()
}

/// `[0.1000, -1.5708]`: a pose to 4 decimals.
fn angles(q: &[f64]) -> String {
    let q: Vec<String> = q.iter().map(|v| format!("{v:.4}")).collect();
    format!("[{}]", q.join(", "))
}

/// `" (`joint4` at its upper limit -0.0698)"`, or `" (no joint at a
/// limit)"`.
fn limits_part(at: &[String]) -> String {
    if at.is_empty() {
        " (no joint at a limit)".into()
    } else {
        format!(" ({})", at.join(", "))
    }
}

/// What a pose search that found nothing tried, and how close it came.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "inverse kinematics from {seeds} seeds (the middle of the joint ranges, then {} random \
     starts inside the limits) came no closer than {position_miss:.3e} m{} off, at q = {} rad{}",
    seeds - 1,
    rad_part(orientation_miss),
    angles(closest),
    limits_part(at_limits)
)]
pub struct PoseSearchMiss {
    /// The target position, m (world).
    pub target: [f64; 3],
    /// How many seeds were tried.
    pub seeds: usize,
    /// The distance left in the task's position rows at the closest pose
    /// found, m.
    pub position_miss: f64,
    /// The orientation error left there in the task's angular rows, rad;
    /// `None` for a task without them.
    pub orientation_miss: Option<f64>,
    /// The closest pose found (least sum of squared misses, m and rad
    /// alike), rad.
    pub closest: Vec<f64>,
    /// The joints at a limit in that pose, each `` `name` at its
    /// lower/upper limit value``; empty if none.
    pub at_limits: Vec<String>,
}
