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
    /// The ARE (11) has no stabilising solution for the design.
    #[error(transparent)]
    Are(#[from] super::admittance::are::AreError),
    /// Policy iteration (12)–(14) failed.
    #[error(transparent)]
    PolicyIteration(#[from] super::admittance::pi::PiError),
}
