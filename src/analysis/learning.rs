//! What the policy iteration (12)–(14) learns from: interval data of a
//! probing episode's record.

use super::AnalysisError;
use crate::control::admittance::pi::IntervalData;
use crate::control::admittance::{Coordinates, LearningConfig};
use crate::sim::Record;
use serde::Serialize;

/// What the policy iteration learnt, and from what.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnedGain {
    /// `absolute` or `contact`.
    pub coordinates: Coordinates,
    /// `K_e^pro = [K_e1, K_e2]`.
    pub k: [f64; 2],
    /// The learnt `P` (2 × 2).
    pub p: [[f64; 2]; 2],
    /// `rank [I_ξξ, I_ξF]` (eq. 13) and the rank it needs.
    pub rank: usize,
    /// The rank condition's target, `n(n+1)/2 + nm` = 5.
    pub rank_needed: usize,
    /// Data intervals used.
    pub intervals: usize,
    /// Iterations to convergence.
    pub iterations: usize,
    /// `‖p̂^(k) − p̂^(k−1)‖` per iteration.
    pub residuals: Vec<f64>,
    /// `x̂0`, the first-contact position (m), used by `contact` coordinates.
    pub first_contact_x: Option<f64>,
    /// `‖K_e^pro − K_e^opt‖_max`.
    pub distance_to_opt: f64,
}

/// Interval data of eq. (12) from a probing record (control period `dt`,
/// s): intervals of `learning.sample_period` in which every sample reads
/// contact with a force that pushes, from the first contact on; and `x̂0`, the position at first
/// contact (`None`: no contact).
pub fn interval_data(
    record: &Record,
    learning: &LearningConfig,
    dt: f64,
    coords: Coordinates,
) -> Result<(IntervalData, Option<f64>), AnalysisError> {
    let (x, xd, f, contact) = (
        record.column("x")?,
        record.column("x_d")?,
        record.column("fx")?,
        record.column("contact")?,
    );
    let per = ((learning.sample_period / dt).round() as usize).max(1);
    let first = contact.iter().position(|&c| c > 0.5);
    let x0_hat = first.map(|i| x[i]);
    let shift = match coords {
        Coordinates::Absolute => 0.0,
        Coordinates::Contact => x0_hat.unwrap_or(0.0),
    };
    let mut data = IntervalData::new(2, 1);
    let mut xs = Vec::new();
    let mut us = Vec::new();
    let rows = x.len();
    let mut k = first.unwrap_or(rows);
    while k + per < rows {
        // Law (48) is linear only while the surface pushes: an interval with
        // a sample out of contact, or with the force clipped to 0 by its
        // `max(0, ·)`, does not satisfy the design model and would bias the fit.
        if (k..=k + per).all(|i| contact[i] > 0.5 && f[i] > 0.0) {
            xs.clear();
            us.clear();
            let idx: Vec<usize> = if learning.fine_integration {
                (k..=k + per).collect()
            } else {
                vec![k, k + per]
            };
            for &i in &idx {
                xs.push(x[i] - shift);
                xs.push(xd[i]);
                us.push(f[i]);
            }
            let h = if learning.fine_integration {
                dt
            } else {
                dt * per as f64
            };
            data.push_interval(&xs, &us, h);
        }
        k += per;
    }
    Ok((data, x0_hat))
}
