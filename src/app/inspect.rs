//! `adpsim inspect`: what the model believes at one state.

use super::AppError;
use crate::model::{self, Data, Model};
use serde::Serialize;

/// What `adpsim inspect` prints: the model's view of one state.
#[derive(Debug, Clone, Serialize)]
pub struct Inspection {
    /// Joint names, root to tip.
    pub joints: Vec<String>,
    /// Joint angles, rad.
    pub q: Vec<f64>,
    /// Joint rates, rad/s.
    pub qd: Vec<f64>,
    /// `M(q)`, n × n, kg·m².
    pub mass_matrix: Vec<Vec<f64>>,
    /// `C(q, q̇)`, n × n, N·m·s/rad.
    pub coriolis: Vec<Vec<f64>>,
    /// `G(q)`, n, N·m.
    pub gravity: Vec<f64>,
    /// End-effector point, m.
    pub ee_position: [f64; 3],
    /// Orientation of the tip link in the world, 3 × 3 (world from tip).
    pub ee_rotation: Vec<Vec<f64>>,
    /// Jacobian of the tip link's origin, 6 × n, world-aligned: rows
    /// `ẋ, ẏ, ż` (m/rad), then `ω_x, ω_y, ω_z` (rad/rad).
    pub jacobian: Vec<Vec<f64>>,
    /// The chain's tip link.
    pub tip: String,
    /// Joints off the chain and the values they are held at.
    pub locked: Vec<Locked>,
}

/// A locked joint as `inspect` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct Locked {
    /// URDF name.
    pub name: String,
    /// Held value, rad (m for a prismatic joint).
    pub value: f64,
}

/// Evaluate the model at `(q, q̇)`; `None` means the zero pose / at rest.
pub fn inspect(
    model: &Model,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
) -> Result<Inspection, AppError> {
    let n = model.dof();
    let q = q.unwrap_or_else(|| vec![0.0; n]);
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    for (key, v) in [("--q", &q), ("--qd", &qd)] {
        if v.len() != n || v.iter().any(|x| !x.is_finite()) {
            return Err(AppError::Usage(format!(
                "{key} {v:?}: expected {n} finite comma-separated numbers (the URDF has {n} joints)"
            )));
        }
    }
    let mut d = Data::new(model);
    let rows = |m: &nalgebra::DMatrix<f64>| {
        (0..m.nrows())
            .map(|i| m.row(i).iter().copied().collect())
            .collect()
    };
    let mass_matrix = rows(model::crba(model, &mut d, &q));
    let coriolis = rows(model::coriolis_matrix(model, &mut d, &q, &qd));
    let gravity = model::gravity_torques(model, &mut d, &q)
        .iter()
        .copied()
        .collect();
    model::ee_jacobian(model, &mut d, &q);
    let mut jacobian: Vec<Vec<f64>> = (0..3)
        .map(|i| d.jacobian.row(i).iter().copied().collect())
        .collect();
    // Angular rows: a revolute joint at or before the tip's body turns it
    // about its world axis; a prismatic one does not turn it.
    for k in 0..3 {
        jacobian.push(
            (0..n)
                .map(|j| {
                    if j <= model.ee.body && !model.joints[j].kind.slides() {
                        d.joint_axis[j][k]
                    } else {
                        0.0
                    }
                })
                .collect(),
        );
    }
    let r = d.ee_rotation;
    let ee_rotation = (0..3)
        .map(|i| (0..3).map(|j| r[(i, j)]).collect())
        .collect();
    Ok(Inspection {
        joints: model.joint_names(),
        q,
        qd,
        mass_matrix,
        coriolis,
        gravity,
        ee_position: [d.ee_position.x, d.ee_position.y, d.ee_position.z],
        ee_rotation,
        jacobian,
        tip: model.ee.link.clone(),
        locked: model
            .locked
            .iter()
            .map(|l| Locked {
                name: l.name.clone(),
                value: l.value,
            })
            .collect(),
    })
}
