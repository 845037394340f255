//! URDF `<visual>` and `<collision>` elements → the model's [`Visual`]s
//! and [`Collision`]s, posed in their bodies' frames.

use super::resolve::Resolver;
use super::urdf::{finite_pose, ModelError};
use super::{Collision, Geometry, Visual};
use nalgebra::{Isometry3, Vector3};

/// The visual and collision elements gathered so far.
#[derive(Default)]
pub(super) struct Shapes {
    pub(super) visuals: Vec<Visual>,
    pub(super) collisions: Vec<Collision>,
}

/// Add a link's visuals and collision elements, posed in its body's frame.
pub(super) fn add_shapes(
    robot: &urdf_rs::Robot,
    shapes: &mut Shapes,
    link: &urdf_rs::Link,
    body: Option<usize>,
    link_in_body: &Isometry3<f64>,
    resolver: &Resolver<'_>,
) -> Result<(), ModelError> {
    for v in &link.visual {
        let given = v.material.as_ref().and_then(|m| {
            m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
                robot
                    .materials
                    .iter()
                    .find(|g| g.name == m.name)
                    .and_then(|g| g.color.as_ref().map(|c| c.rgba.0))
            })
        });
        let color = given.unwrap_or([0.7, 0.7, 0.7, 1.0]);
        let origin = finite_pose(&v.origin, || {
            format!("link `{}` <visual><origin>", link.name)
        })?;
        shapes.visuals.push(Visual {
            link: link.name.clone(),
            body,
            origin: link_in_body * origin,
            geometry: geometry(&v.geometry, resolver, &link.name)?,
            color: color.map(|c| c.clamp(0.0, 1.0) as f32),
            color_given: given.is_some(),
        });
    }
    for c in &link.collision {
        let origin = finite_pose(&c.origin, || {
            format!("link `{}` <collision><origin>", link.name)
        })?;
        shapes.collisions.push(Collision {
            link: link.name.clone(),
            body,
            origin: link_in_body * origin,
            geometry: geometry(&c.geometry, resolver, &link.name)?,
        });
    }
    Ok(())
}

fn geometry(
    g: &urdf_rs::Geometry,
    resolver: &Resolver<'_>,
    link: &str,
) -> Result<Geometry, ModelError> {
    let bad = || ModelError::NotFinite {
        element: format!("link `{link}` <geometry>"),
    };
    let check = |v: &[f64]| -> Result<(), ModelError> {
        if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
            Ok(())
        } else {
            Err(bad())
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => {
            check(&size.0)?;
            Geometry::Box {
                size: Vector3::from(size.0),
            }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            check(&[*radius, *length])?;
            Geometry::Cylinder {
                radius: *radius,
                length: *length,
            }
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            check(&[*radius, *length])?;
            Geometry::Capsule {
                radius: *radius,
                length: *length,
            }
        }
        urdf_rs::Geometry::Sphere { radius } => {
            check(&[*radius])?;
            Geometry::Sphere { radius: *radius }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            check(&scale)?;
            Geometry::Mesh {
                filename: filename.clone(),
                resolved: resolver.resolve(filename),
                scale: Vector3::from(scale),
            }
        }
    })
}
