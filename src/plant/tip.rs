//! What the tip touches the surface with, the same for both plants: a ball
//! about the end-effector point, or the tip link's own shape.
//!
//! The surface's face (`surface.point`) is where the end-effector *point*
//! begins contact: the material the tip meets lies `reach` behind it, the
//! depth of the tip's deepest point below the end-effector point along the
//! normal at the start pose. For a ball about the point `reach` is its
//! radius; for a shape held at its start orientation (the task holds it)
//! contact begins, as for the ball, when the point reaches the face, so the
//! task's `x0`, the law's prediction and the reference keep their meaning.

use super::{PlantConfig, PlantError};
use crate::model::{self, Data, LinkShape, Model};
use nalgebra::Vector3;

/// The ball's radius when there is no surface: the tip touches nothing
/// then, so any small radius will do, m.
pub const FREE_SPACE_RADIUS: f64 = 0.01;

/// The tip's contact.
#[derive(Debug, Clone)]
pub struct TipContact {
    /// The tip link's shape; `None`: a ball of radius [`reach`](Self::reach)
    /// about the end-effector point.
    pub shape: Option<LinkShape>,
    /// How far the tip reaches beyond the end-effector point against the
    /// surface's normal at the start pose, m (the ball's radius).
    pub reach: f64,
}

impl TipContact {
    /// The tip's contact for `model` under `cfg`: its ball
    /// ([`EndEffector::sphere_radius`](crate::model::EndEffector::sphere_radius)),
    /// else its shape ([`model::tip_shape`]), its reach measured at `cfg.q0`.
    ///
    /// Errors, with a surface only: [`PlantError::NoTipGeometry`] when the
    /// tip has neither; [`PlantError::BadConfig`] (key `robot.tip`) when its
    /// mesh cannot be read.
    pub fn of(model: &Model, cfg: &PlantConfig) -> Result<TipContact, PlantError> {
        if let Some(r) = model.ee.sphere_radius.filter(|r| r.is_finite() && *r > 0.0) {
            return Ok(TipContact {
                shape: None,
                reach: r,
            });
        }
        let Some(surface) = &cfg.surface else {
            return Ok(TipContact {
                shape: None,
                reach: FREE_SPACE_RADIUS,
            });
        };
        let shape = model::tip_shape(model)
            .map_err(|e| PlantError::BadConfig {
                key: "robot.tip",
                value: format!("`{}`", model.ee.link),
                expected: format!("a tip whose contact shape can be read ({e})"),
            })?
            .ok_or_else(|| PlantError::NoTipGeometry {
                link: model.ee.link.clone(),
            })?;
        let mut data = Data::new(model);
        model::forward_kinematics(model, &mut data, &cfg.q0);
        let n = surface.n();
        let deepest = deepest_point(&data, &shape, &n);
        Ok(TipContact {
            reach: (data.ee_position - deepest).dot(&n),
            shape: Some(shape),
        })
    }
}

/// The point of `shape` deepest along `−n` at the poses `data` holds.
pub fn deepest_point(data: &Data, shape: &LinkShape, n: &Vector3<f64>) -> Vector3<f64> {
    let pose = data.body_pose(shape.body) * shape.origin;
    shape.shape.support_point(&pose, &-n).coords
}
