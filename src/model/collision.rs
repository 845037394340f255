//! The links' contact geometry: each URDF `<collision>` element as a
//! convex shape on its body, and the one query both plants need of it, the
//! shape's support point (its farthest point in a direction: the deepest
//! point into a plane).
//!
//! Primitives keep their exact form. A mesh is its vertices (scaled): the
//! support point of a point set is that of its convex hull, so a mesh
//! collides as its convex hull, as physics engines commonly treat meshes on
//! moving bodies.

use super::{Geometry, Model};
use nalgebra::{Isometry3, Point3, Vector3};

/// A `<collision>` element of a link, attached to a body of the model.
#[derive(Debug, Clone)]
pub struct Collision {
    /// The URDF link it belongs to.
    pub link: String,
    /// Index of the body (joint) it moves with; `None`: fixed to the world.
    pub body: Option<usize>,
    /// Pose in the body frame (or world frame when `body` is `None`).
    pub origin: Isometry3<f64>,
    /// Shape.
    pub geometry: Geometry,
}

/// A convex shape in its own frame.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Convex {
    /// Sphere about the origin.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// Box about the origin.
    Box {
        /// Half side lengths along x, y, z, m.
        half: Vector3<f64>,
    },
    /// Cylinder about the origin along z.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Half length along z, m.
        half_length: f64,
    },
    /// Capsule about the origin along z: a segment of half length
    /// `half_length` swept by a ball of `radius`.
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Half length of the inner segment along z, m.
        half_length: f64,
    },
    /// The convex hull of points (a mesh's vertices, scaled), m.
    Hull {
        /// The points, at least one.
        points: Vec<Point3<f64>>,
    },
}

/// A link's contact shape, ready for the plants.
#[derive(Debug, Clone)]
pub struct LinkShape {
    /// The URDF link it belongs to.
    pub link: String,
    /// Index of the body it moves with.
    pub body: usize,
    /// Pose in the body frame.
    pub origin: Isometry3<f64>,
    /// Shape.
    pub shape: Convex,
}

/// Why a collision mesh could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollisionError {
    /// The mesh file was not found.
    #[error("link `{link}` <collision>: mesh `{filename}` {why}")]
    MeshNotFound {
        /// The link.
        link: String,
        /// The `<mesh filename>` as written.
        filename: String,
        /// Where it was looked for.
        why: super::Unresolved,
    },
    /// The mesh file was found but not read.
    #[error("link `{link}` <collision>: mesh `{filename}` ({path}): {message}")]
    MeshRead {
        /// The link.
        link: String,
        /// The `<mesh filename>` as written.
        filename: String,
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// The contact shapes of every link that moves (shapes of links welded to
/// the world cannot move the arm and are left out), in model order, with
/// each mesh read from its file.
///
/// Errors: a mesh file that was not found, cannot be read, or holds no
/// finite vertex, naming the link and the file.
pub fn link_shapes(model: &Model) -> Result<Vec<LinkShape>, CollisionError> {
    let mut out = Vec::new();
    for c in &model.collisions {
        let Some(body) = c.body else { continue };
        out.push(LinkShape {
            link: c.link.clone(),
            body,
            origin: c.origin,
            shape: convex(c)?,
        });
    }
    Ok(out)
}

/// The shape the tip touches the surface with when it has no ball about
/// its point ([`EndEffector::contact`](super::EndEffector::contact)), its
/// mesh read from its file; `None` without one.
///
/// Errors: as [`link_shapes`], for the tip's mesh.
pub fn tip_shape(model: &Model) -> Result<Option<LinkShape>, CollisionError> {
    let Some(c) = &model.ee.contact else {
        return Ok(None);
    };
    Ok(Some(LinkShape {
        link: c.link.clone(),
        body: c.body.unwrap_or(model.ee.body),
        origin: c.origin,
        shape: convex(c)?,
    }))
}

/// An element's geometry as a convex shape, a mesh read from its file.
fn convex(c: &Collision) -> Result<Convex, CollisionError> {
    Ok(match &c.geometry {
        Geometry::Sphere { radius } => Convex::Sphere { radius: *radius },
        Geometry::Box { size } => Convex::Box { half: size * 0.5 },
        Geometry::Cylinder { radius, length } => Convex::Cylinder {
            radius: *radius,
            half_length: 0.5 * length,
        },
        Geometry::Capsule { radius, length } => Convex::Capsule {
            radius: *radius,
            half_length: 0.5 * length,
        },
        Geometry::Mesh {
            filename,
            resolved,
            scale,
        } => {
            let path = resolved
                .as_ref()
                .map_err(|why| CollisionError::MeshNotFound {
                    link: c.link.clone(),
                    filename: filename.clone(),
                    why: why.clone(),
                })?;
            let read_error = |message: String| CollisionError::MeshRead {
                link: c.link.clone(),
                filename: filename.clone(),
                path: path.display().to_string(),
                message,
            };
            let points = mesh_vertices(path)
                .map_err(read_error)?
                .into_iter()
                .map(|p| Point3::new(p.x * scale.x, p.y * scale.y, p.z * scale.z))
                .collect();
            Convex::Hull { points }
        }
    })
}

/// Every finite vertex of a mesh file (STL, OBJ, COLLADA), in the file's
/// units. Errors (as text): unreadable file, unknown format, malformed
/// content, no vertex. Never panics.
fn mesh_vertices(path: &std::path::Path) -> Result<Vec<Point3<f64>>, String> {
    let scene = read_mesh_scene(path)?;
    let points: Vec<Point3<f64>> = scene
        .meshes
        .iter()
        .flat_map(|m| m.vertices.iter())
        .filter(|v| v.iter().all(|c| c.is_finite()))
        .map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64))
        .collect();
    if points.is_empty() {
        return Err("the file holds no vertex".into());
    }
    Ok(points)
}

/// Read a mesh file (STL, OBJ, COLLADA) with `mesh-loader`. Errors (as
/// text): unreadable file, unknown format, malformed content. Never panics.
pub(crate) fn read_mesh_scene(path: &std::path::Path) -> Result<mesh_loader::Scene, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let loader = mesh_loader::Loader::default();
    // The reader indexes its arrays directly in places; a hostile file must
    // not take the program down.
    std::panic::catch_unwind(|| loader.load_from_slice(&bytes, path))
        .map_err(|_| "the mesh reader failed on this file (malformed content)".to_string())?
        .map_err(|e| e.to_string())
}

impl Convex {
    /// The shape's point farthest along `dir` (world frame) when the shape
    /// sits at `pose` (world from shape): `argmax_p p·dir`. `dir` need not
    /// be unit; at a tie any farthest point may be returned.
    pub fn support_point(&self, pose: &Isometry3<f64>, dir: &Vector3<f64>) -> Point3<f64> {
        let d = pose.rotation.inverse() * dir;
        let unit = d.try_normalize(0.0).unwrap_or_else(Vector3::zeros);
        let sign = |v: f64| if v < 0.0 { -1.0 } else { 1.0 };
        let local = match self {
            Convex::Sphere { radius } => Point3::from(unit * *radius),
            Convex::Box { half } => {
                Point3::new(sign(d.x) * half.x, sign(d.y) * half.y, sign(d.z) * half.z)
            }
            Convex::Cylinder {
                radius,
                half_length,
            } => {
                let radial = Vector3::new(d.x, d.y, 0.0)
                    .try_normalize(0.0)
                    .unwrap_or_else(Vector3::zeros);
                Point3::from(radial * *radius + Vector3::z() * (sign(d.z) * half_length))
            }
            Convex::Capsule {
                radius,
                half_length,
            } => Point3::from(Vector3::z() * (sign(d.z) * half_length) + unit * *radius),
            Convex::Hull { points } => *points
                .iter()
                .max_by(|a, b| a.coords.dot(&d).total_cmp(&b.coords.dot(&d)))
                .expect("a hull has at least one point"),
        };
        pose * local
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// The support point of each primitive maximises `p·d` over points
    /// sampled on the shape's surface (an independent check: the maximum
    /// over samples can only approach it from below).
    #[test]
    fn support_points_are_farthest_along_the_direction() {
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1),
        );
        let shapes = [
            Convex::Sphere { radius: 0.05 },
            Convex::Box {
                half: Vector3::new(0.1, 0.02, 0.05),
            },
            Convex::Cylinder {
                radius: 0.04,
                half_length: 0.1,
            },
            Convex::Capsule {
                radius: 0.03,
                half_length: 0.08,
            },
        ];
        // Surface samples of each shape in its own frame.
        let samples = |s: &Convex| -> Vec<Point3<f64>> {
            let mut v = Vec::new();
            let k = 40;
            for i in 0..=k {
                for j in 0..k {
                    let th = std::f64::consts::PI * i as f64 / k as f64;
                    let ph = 2.0 * std::f64::consts::PI * j as f64 / k as f64;
                    let u = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                    let w = 2.0 * i as f64 / k as f64 - 1.0;
                    v.push(match s {
                        Convex::Sphere { radius } => Point3::from(u * *radius),
                        Convex::Box { half } => Point3::new(
                            half.x * (2.0 * i as f64 / k as f64 - 1.0),
                            half.y * ph.cos().signum(),
                            half.z * (2.0 * j as f64 / k as f64 - 1.0),
                        ),
                        Convex::Cylinder {
                            radius,
                            half_length,
                        } => Point3::new(radius * ph.cos(), radius * ph.sin(), half_length * w),
                        Convex::Capsule {
                            radius,
                            half_length,
                        } => Point3::from(
                            u * *radius + Vector3::z() * (half_length * th.cos().signum()),
                        ),
                        Convex::Hull { .. } => unreachable!(),
                    });
                }
            }
            v
        };
        for s in &shapes {
            for dir in [
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(-0.3, 0.8, 0.2),
                Vector3::new(0.0, 0.0, -2.0),
            ] {
                let p = s.support_point(&pose, &dir);
                let best = samples(s)
                    .iter()
                    .map(|q| (pose * q).coords.dot(&dir))
                    .fold(f64::NEG_INFINITY, f64::max);
                let got = p.coords.dot(&dir);
                assert!(got >= best - 1e-12, "{s:?} {dir:?}: {got} < {best}");
                // Within the sampling's resolution of the best sample.
                assert!(
                    got - best < 0.01 * dir.norm(),
                    "{s:?} {dir:?}: {got} ≫ {best}"
                );
            }
        }
    }

    #[test]
    fn a_hull_supports_at_its_farthest_vertex() {
        let hull = Convex::Hull {
            points: vec![
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(1.0, 0.0, 0.0),
                Point3::new(0.0, 2.0, 0.0),
            ],
        };
        let p = hull.support_point(&Isometry3::translation(1.0, 1.0, 1.0), &Vector3::y());
        assert_eq!(p, Point3::new(1.0, 3.0, 1.0));
    }
}
