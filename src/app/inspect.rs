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
    /// What sets the scheme for this arm.
    pub scheme: SchemeFacts,
}

/// The facts of an arm that its plants' step and its controller's settings
/// follow from, at the inspected pose.
#[derive(Debug, Clone, Serialize)]
pub struct SchemeFacts {
    /// Mass of each moving body (its link and what is welded to it), kg, n.
    pub body_mass_kg: Vec<f64>,
    /// The moving bodies' total mass, kg.
    pub total_mass_kg: f64,
    /// The reachable shell about the first joint, `[inner, outer]`, m.
    pub reach_m: [f64; 2],
    /// Each joint's URDF effort limit, N·m (N for a slide); absent where
    /// the URDF gives none (a run then needs `robot.torque_limit`).
    pub effort_limit: Vec<Option<f64>>,
    /// Each joint's URDF damping, N·m·s/rad.
    pub damping: Vec<f64>,
    /// The highest undamped natural frequency of the arm linearised at the
    /// inspected pose with the torque held (gravity's stiffness), rad/s.
    pub natural_frequency_rad_s: f64,
    /// Its fastest damping rate (joint damping through `M⁻¹`), 1/s.
    pub damping_rate_per_s: f64,
    /// The analytic plant's substeps at the default control period and
    /// integrator, no surface, from this pose (`analytic.substeps` left
    /// out); absent where no count up to 10 000 holds the step.
    pub analytic_substeps: Option<usize>,
    /// The default control period those substeps are for, s.
    pub control_period_s: f64,
    /// What the tip touches a surface with: `ball r = … m`, the shape of its
    /// `<collision>` or `<visual>` element, or `nothing` (a run with a
    /// surface then needs `robot.tip_radius`).
    pub tip_contact: String,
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
    let scheme = scheme_facts(model, &q, &qd);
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
        scheme,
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

/// [`SchemeFacts`] at `(q, q̇)`.
fn scheme_facts(model: &Model, q: &[f64], qd: &[f64]) -> SchemeFacts {
    let defaults = crate::scenario::Scenario::default();
    let cfg = crate::plant::PlantConfig {
        control_period: defaults.timing.control_period,
        torque_limit: model
            .joints
            .iter()
            .map(|j| j.effort_limit.unwrap_or(1.0))
            .collect(),
        surface: None,
        q0: q.to_vec(),
        qd0: qd.to_vec(),
        joint_friction: Vec::new(),
        link_collisions: false,
    };
    let modes = crate::plant::stability::modes(model, &cfg, q);
    let substeps = crate::plant::AnalyticConfig::default()
        .step_choice(model, &cfg)
        .ok()
        .map(|c| c.substeps);
    let body_mass_kg: Vec<f64> = model.joints.iter().map(|j| j.inertia.mass).collect();
    let (inner, outer) = model.reach_radii();
    let tip_contact = match (&model.ee.sphere_radius, &model.ee.contact) {
        (Some(r), _) => format!("ball r = {r} m about the tip's origin"),
        (None, Some(c)) => match c.geometry {
            model::Geometry::Box { .. } => "box",
            model::Geometry::Cylinder { .. } => "cylinder",
            model::Geometry::Capsule { .. } => "capsule",
            model::Geometry::Sphere { .. } => "sphere",
            model::Geometry::Mesh { .. } => "mesh",
        }
        .into(),
        (None, None) => "nothing (a run with a surface needs robot.tip_radius)".into(),
    };
    SchemeFacts {
        total_mass_kg: body_mass_kg.iter().sum(),
        body_mass_kg,
        reach_m: [inner, outer],
        effort_limit: model.joints.iter().map(|j| j.effort_limit).collect(),
        damping: model.joints.iter().map(|j| j.damping).collect(),
        natural_frequency_rad_s: modes.natural_frequency,
        damping_rate_per_s: modes.damping_rate,
        analytic_substeps: substeps,
        control_period_s: cfg.control_period,
        tip_contact,
    }
}
