//! Designing the optimal admittance (paper Sec. 3.1, eq. 7–14): the gain
//! `K_e` that the trajectory modifier (16) uses.
//!
//! - [`AdmittanceDesign`]: the design model (8) and cost (9–10), and its
//!   optimal gain `K_e^opt` from the ARE (11).
//! - [`pi`]: the data-driven policy iteration (12)–(14) that learns
//!   `K_e^pro` from measured `ξ` and `F`.
//! - [`AdmittanceConfig`] (`[admittance]`) and [`LearningConfig`]
//!   (`[learning]`): the settings of both.
//!
//! The modifier itself is an outer loop: [`crate::control::outer::OptimalModifier`].

pub mod are;
mod config;
pub mod pi;

pub use config::{AdmittanceConfig, Coordinates, ForceWeightScale, GainChoice, LearningConfig};

use nalgebra::DMatrix;

/// The design model (eq. 6–8) and the cost weights (eq. 9–10), scalar
/// case `m = 1` as in the paper: `ξ = [x, x_d]`,
/// `A_e = [[−G_E/C_E, 0], [0, U_d]]`, `B_e = [−1/C_E, 0]ᵀ`,
/// `Q_E = [[Q_E1, −Q_E1], [−Q_E1, Q_E1]]`, `R_E`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdmittanceDesign {
    /// Environment damping `C_E`, N·s/m (default 0.1). > 0.
    pub damping: f64,
    /// Environment stiffness `G_E`, N/m (default 1.0).
    pub stiffness: f64,
    /// Reference generator `ẋ_d = U_d x_d`, 1/s (default −0.5).
    pub u_d: f64,
    /// Tracking weight `Q_E1` (default 1.0).
    pub q_e1: f64,
    /// Force weight `R_E` (default 1.0). > 0.
    pub r_e: f64,
}

impl Default for AdmittanceDesign {
    fn default() -> Self {
        Self {
            damping: 0.1,
            stiffness: 1.0,
            u_d: -0.5,
            q_e1: 1.0,
            r_e: 1.0,
        }
    }
}

impl AdmittanceDesign {
    /// `A_e` (2 × 2), eq. (8).
    pub fn a_e(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 2, &[-self.stiffness / self.damping, 0.0, 0.0, self.u_d])
    }
    /// `B_e` (2 × 1), eq. (8).
    pub fn b_e(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 1, &[-1.0 / self.damping, 0.0])
    }
    /// `Q_E` (2 × 2), eq. (10).
    pub fn q_e(&self) -> DMatrix<f64> {
        let q = self.q_e1;
        DMatrix::from_row_slice(2, 2, &[q, -q, -q, q])
    }
    /// `R_E` (1 × 1).
    pub fn r_e(&self) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, self.r_e)
    }
    /// `K_e^opt = R_E⁻¹ B_eᵀ P` from the ARE (11) with these parameters.
    pub fn optimal_gain(&self) -> Result<are::AreSolution, are::AreError> {
        are::solve_care(&self.a_e(), &self.b_e(), &self.q_e(), &self.r_e())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optimal_gain_for_the_paper_defaults() {
        let s = AdmittanceDesign::default().optimal_gain().unwrap();
        assert!((s.k[(0, 0)] - -0.41421).abs() < 1e-5, "{}", s.k);
        assert!((s.k[(0, 1)] - 0.68296).abs() < 1e-5, "{}", s.k);
        assert!(s.residual < 1e-10);
    }
}
