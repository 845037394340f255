//! The robot description: a serial chain of revolute joints read from URDF.
//!
//! A [`Model`] is built once from a URDF and never mutated (Pinocchio's
//! `Model`, MuJoCo's `mjModel`). Everything that changes with the state lives
//! in a [`Data`] buffer beside it, and the algorithms are plain functions over
//! `(&Model, &mut Data, q, …)`:
//!
//! - [`forward_kinematics`], [`ee_jacobian`], [`ee_frame_jacobian`]
//!   (kinematics.rs),
//! - [`rnea`], [`crba`], [`coriolis_matrix`], [`gravity_torques`],
//!   [`kinetic_energy`] (dynamics.rs).
//!
//! Conventions: SI units throughout (m, kg, rad, N·m); all world-frame
//! quantities are expressed in the URDF root link's frame, which is the world.

mod collision;
mod diagnose;
mod dynamics;
pub mod inertia_check;
mod kinematics;
pub mod linalg;
mod planar;
mod resolve;
mod urdf;
mod urdf_shapes;

#[cfg(feature = "render")]
pub(crate) use collision::read_mesh_scene;
pub use collision::{link_shapes, tip_shape, Collision, CollisionError, Convex, LinkShape};
pub use dynamics::{
    bias_torques, coriolis_matrix, crba, gravity_acts, gravity_torques, kinetic_energy,
    mass_matrix_from_jacobians, potential_energy, rnea,
};
pub(crate) use dynamics::{crba_after_fk, rnea_after_fk};
pub use inertia_check::{InertiaAction, InertiaFlaw, InertiaWarning};
pub use kinematics::{
    ee_frame_jacobian, ee_jacobian, ee_velocity, forward_kinematics, is_planar, Data,
};
pub(crate) use kinematics::{frame_jacobian, frame_jacobian6, frame_kinematics, jacobian_after_fk};
pub use resolve::{Looked, PackagePaths, Unresolved, Via};
pub use urdf::ModelError;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

/// Kind of a moving joint. Fixed joints are merged into their parent body and
/// do not appear as [`Joint`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis`, with position limits.
    Revolute,
    /// Rotation about `axis`, no position limits.
    Continuous,
    /// Translation along `axis`, with position limits; `q` in m, its
    /// generalised force in N.
    Prismatic,
}

impl JointKind {
    /// Whether the joint translates (prismatic) rather than rotates.
    pub fn slides(self) -> bool {
        self == JointKind::Prismatic
    }
}

/// Rigid-body inertia of one body, expressed in that body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass, kg. Positive for every moving body.
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body-frame axes, kg·m².
    pub inertia: Matrix3<f64>,
}

impl Inertia {
    /// The zero inertia (no mass).
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// This inertia plus `other`, where `other` is given in a frame placed at
    /// `pose` relative to this body frame (parallel-axis theorem).
    pub fn combined(&self, other: &Inertia, pose: &Isometry3<f64>) -> Inertia {
        let r = pose.rotation.to_rotation_matrix();
        let other_com = pose * nalgebra::Point3::from(other.com);
        let other_inertia = r.matrix() * other.inertia * r.matrix().transpose();
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return Inertia::zero();
        }
        let com = (self.com * self.mass + other_com.coords * other.mass) / mass;
        let shift = |m: f64, d: Vector3<f64>| {
            m * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
        };
        let inertia = self.inertia
            + shift(self.mass, self.com - com)
            + other_inertia
            + shift(other.mass, other_com.coords - com);
        Inertia { mass, com, inertia }
    }
}

/// One moving joint and the rigid body it carries (its child link merged with
/// every link attached to it by fixed joints).
#[derive(Debug, Clone)]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    /// Revolute or continuous.
    pub kind: JointKind,
    /// Pose of the joint frame in the previous body's frame (or in the world
    /// for the first joint), with any fixed joints in between folded in.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame, unit length.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits `(lower, upper)`, rad; `None` for continuous joints.
    pub limits: Option<(f64, f64)>,
    /// Effort limit from the URDF `<limit effort>`, N·m; `None` if absent or 0.
    pub effort_limit: Option<f64>,
    /// Velocity limit from the URDF `<limit velocity>`, rad/s; `None` if absent or 0.
    pub velocity_limit: Option<f64>,
    /// Viscous damping from the URDF `<dynamics damping>`, N·m·s/rad (default 0).
    pub damping: f64,
    /// Inertia of the body this joint moves, in the body (joint) frame.
    pub inertia: Inertia,
}

/// Geometry of a visual or collision element.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// Box with full side lengths, m.
    Box {
        /// Side lengths along x, y, z, m.
        size: Vector3<f64>,
    },
    /// Cylinder along its local z axis, m.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Length along z, m.
        length: f64,
    },
    /// Capsule along its local z axis (cylinder length, without the caps), m.
    Capsule {
        /// Radius of the cylinder and the caps, m.
        radius: f64,
        /// Cylinder length along z, without the caps, m.
        length: f64,
    },
    /// Sphere, m.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// Mesh file and scale.
    Mesh {
        /// The `<mesh filename>` as the URDF writes it (`package://…`,
        /// `file://…` or a path).
        filename: String,
        /// The file it names, or where it was looked for (see
        /// [`PackagePaths`]); only rendering needs the file.
        resolved: Result<std::path::PathBuf, Unresolved>,
        /// Scale along x, y, z.
        scale: Vector3<f64>,
    },
}

/// A visual element of a link, attached to a body of the model.
#[derive(Debug, Clone)]
pub struct Visual {
    /// The URDF link it belongs to.
    pub link: String,
    /// Index of the body (joint) it moves with; `None`: fixed to the world.
    pub body: Option<usize>,
    /// Pose in the body frame (or world frame when `body` is `None`).
    pub origin: Isometry3<f64>,
    /// Shape.
    pub geometry: Geometry,
    /// RGBA colour, each 0–1; grey (0.7, 0.7, 0.7, 1) when the URDF gives none.
    pub color: [f32; 4],
    /// Whether the URDF gives the colour (a `<material>` with a `<color>`,
    /// or naming a robot-level material that has one); when not, a mesh
    /// file's own material colour is drawn instead of the grey.
    pub color_given: bool,
}

/// A joint off the chain, held still.
#[derive(Debug, Clone, PartialEq)]
pub struct LockedJoint {
    /// Its URDF name.
    pub name: String,
    /// The value it is held at, rad (m for a prismatic joint).
    pub value: f64,
}

/// The end-effector point: the origin of the chain's tip link.
#[derive(Debug, Clone)]
pub struct EndEffector {
    /// URDF name of the tip link.
    pub link: String,
    /// Body (joint index) it is attached to.
    pub body: usize,
    /// The point, in that body's frame, m.
    pub offset: Vector3<f64>,
    /// Orientation of the tip link's frame in that body's frame.
    pub rotation: nalgebra::UnitQuaternion<f64>,
    /// Radius of a sphere centred at the point in the tip link's collision
    /// (or, failing that, visual) geometry, m; `None` if there is none.
    pub sphere_radius: Option<f64>,
    /// Without such a sphere, what the tip touches the surface with: the
    /// tip link's first `<collision>` element, else its first `<visual>`
    /// one (a box, cylinder, capsule, sphere off the point, or a mesh,
    /// which touches as its convex hull; see [`collision::tip_shape`]);
    /// `None` when the link has neither. A collision element taken here is
    /// not in [`Model::collisions`].
    pub contact: Option<Collision>,
}

/// A serial-chain robot built once from URDF. Never mutated after
/// construction; per-state quantities live in [`Data`].
#[derive(Debug, Clone)]
pub struct Model {
    /// The URDF `<robot name>`.
    pub name: String,
    /// The root link (fixed to the world).
    pub root_link: String,
    /// Joints off the chain from the root to the tip, held at a fixed value
    /// (0 clamped into their limits); their links are rigid mass of the
    /// chain body they hang from.
    pub locked: Vec<LockedJoint>,
    /// The moving joints, root to tip; `n = joints.len()`.
    pub joints: Vec<Joint>,
    /// Every visual element of every link.
    pub visuals: Vec<Visual>,
    /// Every `<collision>` element of every link, except the one the tip
    /// touches with (the end-effector ball, [`EndEffector::sphere_radius`],
    /// or [`EndEffector::contact`]).
    pub collisions: Vec<Collision>,
    /// The end-effector point.
    pub ee: EndEffector,
    /// Gravity, world frame, m/s². Default `(0, 0, −9.81)`.
    pub gravity: Vector3<f64>,
    /// The start pose `q(0)`, rad (m for a slide), `n`. From the URDF: the
    /// middle of each joint's range (0 for a joint without limits);
    /// `setup::load_model` sets `robot.q0`, or solves it by inverse
    /// kinematics from there.
    pub q0: Vec<f64>,
    /// The model's warnings: the links whose inertia failed the checks of
    /// [`inertia_check`] and loaded anyway, in the file's walk order — of
    /// negligible mass off the chain or welded to the world, or repaired
    /// with [`UrdfOptions::balance_inertia`] — each with what was done and
    /// how much its principal moments moved. Empty for a description
    /// whose inertias are all physical. The commands print them and
    /// record them in `provenance.json`.
    pub inertia_warnings: Vec<InertiaWarning>,
}

/// How a URDF is read into a [`Model`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UrdfOptions {
    /// The link that ends the chain (`None`: the description's one
    /// obvious end, see [`ModelError::AmbiguousTip`]).
    pub tip: Option<String>,
    /// Where `package://` meshes are looked for (then above the file).
    pub packages: PackagePaths,
    /// Repair a non-physical inertia to the nearest physical one
    /// ([`inertia_check::nearest_physical`]) with a warning, rather than
    /// refuse the description (`robot.balance_inertia`, MuJoCo's
    /// `balanceinertia`).
    pub balance_inertia: bool,
}

impl Model {
    /// Number of moving joints `n`.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Joint names, root to tip.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Read a model from URDF text. `base_dir` is the folder relative mesh
    /// paths start from (and `package://` packages are looked for above);
    /// packages are looked for in `ROS_PACKAGE_PATH` first
    /// ([`PackagePaths::from_env`]).
    pub fn from_urdf_str(
        text: &str,
        base_dir: Option<&std::path::Path>,
    ) -> Result<Model, ModelError> {
        Model::from_urdf_str_with_tip(text, base_dir, None)
    }

    /// [`Model::from_urdf_str`] with the chain ending at link `tip` (`None`:
    /// the description's one obvious end).
    pub fn from_urdf_str_with_tip(
        text: &str,
        base_dir: Option<&std::path::Path>,
        tip: Option<&str>,
    ) -> Result<Model, ModelError> {
        Model::from_urdf_str_with_packages(text, base_dir, tip, &PackagePaths::from_env(Vec::new()))
    }

    /// [`Model::from_urdf_str_with_tip`] looking for `package://` packages
    /// in `packages` (and then above `base_dir`) rather than in
    /// `ROS_PACKAGE_PATH` alone.
    pub fn from_urdf_str_with_packages(
        text: &str,
        base_dir: Option<&std::path::Path>,
        tip: Option<&str>,
        packages: &PackagePaths,
    ) -> Result<Model, ModelError> {
        urdf::build(
            text,
            &resolve::Resolver::new(packages, base_dir),
            tip,
            false,
        )
    }

    /// Read a model from URDF text as `options` say; `base_dir` as for
    /// [`Model::from_urdf_str`].
    pub fn from_urdf_str_with_options(
        text: &str,
        base_dir: Option<&std::path::Path>,
        options: &UrdfOptions,
    ) -> Result<Model, ModelError> {
        urdf::build(
            text,
            &resolve::Resolver::new(&options.packages, base_dir),
            options.tip.as_deref(),
            options.balance_inertia,
        )
    }

    /// Read a model from a URDF file (packages from `ROS_PACKAGE_PATH`).
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>) -> Result<Model, ModelError> {
        Model::from_urdf_file_with_tip(path, None)
    }

    /// [`Model::from_urdf_file`] with the chain ending at link `tip`.
    pub fn from_urdf_file_with_tip(
        path: impl AsRef<std::path::Path>,
        tip: Option<&str>,
    ) -> Result<Model, ModelError> {
        Model::from_urdf_file_with_packages(path, tip, &PackagePaths::from_env(Vec::new()))
    }

    /// [`Model::from_urdf_file_with_tip`] looking for `package://` packages
    /// in `packages`, then above the file.
    pub fn from_urdf_file_with_packages(
        path: impl AsRef<std::path::Path>,
        tip: Option<&str>,
        packages: &PackagePaths,
    ) -> Result<Model, ModelError> {
        Model::from_urdf_file_with_options(
            path,
            &UrdfOptions {
                tip: tip.map(str::to_string),
                packages: packages.clone(),
                balance_inertia: false,
            },
        )
    }

    /// Read a model from a URDF file as `options` say.
    pub fn from_urdf_file_with_options(
        path: impl AsRef<std::path::Path>,
        options: &UrdfOptions,
    ) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Model::from_urdf_str_with_options(&text, path.parent(), options).map_err(|e| {
            ModelError::InFile {
                path: path.display().to_string(),
                source: Box::new(e),
            }
        })
    }

    /// The mesh visuals whose file was not found, with why:
    /// `(link, filename, why)`. Empty when every mesh resolved.
    pub fn unresolved_meshes(&self) -> Vec<(&str, &str, &Unresolved)> {
        self.visuals
            .iter()
            .filter_map(|v| match &v.geometry {
                Geometry::Mesh {
                    filename,
                    resolved: Err(why),
                    ..
                } => Some((v.link.as_str(), filename.as_str(), why)),
                _ => None,
            })
            .collect()
    }

    /// Per-joint actuator bound `A` from the URDF effort limits, N·m; joints
    /// without one get `f64::INFINITY`.
    pub fn effort_limits(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| j.effort_limit.unwrap_or(f64::INFINITY))
            .collect()
    }

    /// The reachable annulus of a planar arm about its base, `(r_min, r_max)`,
    /// m: `r_max` = the sum of the link lengths and the end-effector offset;
    /// `r_min` = `|l1 − l2|` for two links, 0 for more.
    pub fn reach_radii(&self) -> (f64, f64) {
        let reach: f64 = self
            .joints
            .iter()
            .skip(1)
            .map(|j| j.origin.translation.vector.norm())
            .sum::<f64>()
            + self.ee.offset.norm();
        let inner = if self.dof() == 2 {
            (self.joints[1].origin.translation.vector.norm() - self.ee.offset.norm()).abs()
        } else {
            0.0
        };
        (inner, reach)
    }
}
