//! What the policy iteration (12)–(14) learns from: interval data of a
//! probing episode's record.

use super::AnalysisError;
use crate::control::admittance::pi::IntervalData;
use crate::control::admittance::{Coordinates, LearningConfig};
use crate::control::TaskFrame;
use crate::sim::Record;
use nalgebra::Vector3;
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
    /// `x̂0`, the tip's normal coordinate `(p − o)·n` at first contact (m;
    /// its `x` on the paper's wall), used by `contact` coordinates.
    pub first_contact_x: Option<f64>,
    /// `‖K_e^pro − K_e^opt‖_max`.
    pub distance_to_opt: f64,
}

/// Interval data of eq. (12) from a probing record (control period `dt`,
/// s): intervals of `learning.sample_period` in which every sample reads
/// contact with a force that pushes, from the first contact on; and `x̂0`,
/// the position at first contact (`None`: no contact).
///
/// The design model (7)–(8) is the normal axis of `frame`: `x` is the tip's
/// normal coordinate `(p − o)·n`, `x_d` the desired one, `F` the sensed
/// force along `n` (on the paper's wall, the world frame: the `x`, `x_d`
/// and `fx` columns, to the bit). A tangential column the record lacks
/// (`z_d` for a planar arm) counts as 0.
pub fn interval_data(
    record: &Record,
    learning: &LearningConfig,
    dt: f64,
    coords: Coordinates,
    frame: &TaskFrame,
) -> Result<(IntervalData, Option<f64>), AnalysisError> {
    let rows = record.rows();
    let col = |name: &str| record.column(name);
    let or_zero = |name: &str| record.column(name).unwrap_or_else(|_| vec![0.0; rows]);
    // Along n: a point's normal coordinate, or a vector's normal component.
    let along = |v: [Vec<f64>; 3], point: bool| -> Vec<f64> {
        (0..rows)
            .map(|i| {
                let w = Vector3::new(v[0][i], v[1][i], v[2][i]);
                if point {
                    frame.coords(&w)[0]
                } else {
                    frame.components(&w)[0]
                }
            })
            .collect()
    };
    let x = along([col("x")?, or_zero("y"), or_zero("z")], true);
    let xd = along([col("x_d")?, or_zero("y_d"), or_zero("z_d")], true);
    let f = along([col("fx")?, or_zero("fy"), or_zero("fz")], false);
    let contact = record.column("contact")?;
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
