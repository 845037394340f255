//! URDF → [`Model`]: parse with `urdf-rs`, check the chain, fold fixed joints.

use super::inertia_check::{InertiaFlaw, InertiaPolicy, Place};
use super::resolve::Resolver;
use super::urdf_shapes::{add_shapes, Shapes};
use super::{Collision, EndEffector, Inertia, Joint, JointKind, LockedJoint, Model};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// Everything that can be wrong with a robot description.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// Any of the others, in a named file.
    #[error("URDF `{path}`: {source}")]
    InFile {
        /// The file.
        path: String,
        /// What is wrong in it.
        source: Box<ModelError>,
    },
    /// The file could not be read.
    #[error("cannot read URDF file `{path}`: {message}")]
    Io {
        /// The path as given.
        path: String,
        /// The operating system's reason.
        message: String,
    },
    /// Not well-formed XML, or not a URDF document.
    #[error("not a valid URDF document: {message}")]
    Parse {
        /// The parser's message.
        message: String,
    },
    /// A `type` that is not a URDF joint type at all.
    #[error("joint `{joint}` (line {line}) has type `{kind}`, which is not a URDF joint type (revolute, continuous, prismatic, fixed, floating, planar, spherical); adpsim supports revolute, continuous, prismatic and fixed, not floating, planar or spherical")]
    UnknownJointType {
        /// The joint's name.
        joint: String,
        /// The type as written.
        kind: String,
        /// Line in the file.
        line: u32,
    },
    /// A number attribute that does not read as a number.
    #[error("{element}: {attribute} (line {line}): `{value}` is not a number")]
    BadNumber {
        /// The link or joint holding it (`link `arm``).
        element: String,
        /// The element and attribute, `<mass value>`.
        attribute: String,
        /// The offending text.
        value: String,
        /// Line in the file.
        line: u32,
    },
    /// A joint type other than revolute, continuous, prismatic or fixed on
    /// the chain (or a floating/planar joint anywhere).
    #[error("joint `{joint}` has type `{kind}`, which adpsim does not support on the chain (it supports revolute, continuous, prismatic and fixed joints; not floating, planar, spherical, or mimic joints on the chain)")]
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint names a link that does not exist.
    #[error("joint `{joint}` names {role} link `{link}`, which is not defined")]
    UnknownLink {
        /// The joint's name.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// `tip` names no link of the description.
    #[error("tip link `{tip}` is not in the description; links that end a chain: {}", candidates.join(", "))]
    UnknownTip {
        /// The link asked for.
        tip: String,
        /// The leaves with a moving joint above them.
        candidates: Vec<String>,
    },
    /// The tree has more than one end and none was chosen.
    #[error("the description branches and has {} possible tip links ({}): choose one with `robot.tip` / `--tip`", candidates.len(), candidates.join(", "))]
    AmbiguousTip {
        /// The leaves with a moving joint above them.
        candidates: Vec<String>,
    },
    /// The links do not form one serial chain.
    #[error("URDF is not a serial chain: {reason}")]
    NotSerialChain {
        /// Where the chain branches, loops or breaks.
        reason: String,
    },
    /// A moving link without a positive mass.
    #[error("link `{link}` moves (joint `{joint}`) but has no <inertial> with positive mass")]
    MissingInertial {
        /// The link's name.
        link: String,
        /// The joint that moves it.
        joint: String,
    },
    /// A negative `<mass value>`.
    #[error("link `{link}`: <mass value> {mass} kg is negative")]
    NegativeMass {
        /// The link's name.
        link: String,
        /// The mass as written, kg.
        mass: f64,
    },
    /// An inertia tensor no rigid body has (see [`InertiaFlaw`]).
    #[error("link `{link}`: inertia is not physical: {flaw}; set robot.balance_inertia = true (adpsim inspect: --balance-inertia) to repair it")]
    BadInertia {
        /// The link's name.
        link: String,
        /// What is wrong, with the principal moments.
        flaw: InertiaFlaw,
    },
    /// A zero or non-finite joint axis.
    #[error("joint `{joint}` has an invalid axis {axis:?}")]
    BadAxis {
        /// The joint's name.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// Lower limit above upper limit on a revolute joint.
    #[error("joint `{joint}`: lower limit {lower} is above upper limit {upper}")]
    BadLimits {
        /// The joint's name.
        joint: String,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
    /// A number in the file is NaN or infinite.
    #[error("{element}: value is not finite")]
    NotFinite {
        /// The element holding it.
        element: String,
    },
    /// No moving joint at all.
    #[error("URDF has no revolute or continuous joint: nothing to simulate")]
    NoMovingJoint,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

pub(super) fn finite_pose(
    p: &urdf_rs::Pose,
    element: impl Fn() -> String,
) -> Result<Isometry3<f64>, ModelError> {
    if p.xyz.0.iter().chain(p.rpy.0.iter()).all(|v| v.is_finite()) {
        Ok(pose(p))
    } else {
        Err(ModelError::NotFinite { element: element() })
    }
}

fn link_inertia(
    link: &urdf_rs::Link,
    place: Place,
    policy: &InertiaPolicy,
) -> Result<Inertia, ModelError> {
    let i = &link.inertial;
    let t = &i.inertia;
    let vals = [i.mass.value, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NotFinite {
            element: format!("link `{}` <inertial>", link.name),
        });
    }
    let origin = finite_pose(&i.origin, || {
        format!("link `{}` <inertial><origin>", link.name)
    })?;
    if i.mass.value < 0.0 {
        return Err(ModelError::NegativeMass {
            link: link.name.clone(),
            mass: i.mass.value,
        });
    }
    let local = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let local = policy.admit(&link.name, i.mass.value, local, place)?;
    // Express in the link frame: com at origin.translation, axes rotated.
    let r = origin.rotation.to_rotation_matrix();
    Ok(Inertia {
        mass: i.mass.value,
        com: origin.translation.vector,
        inertia: r.matrix() * local * r.matrix().transpose(),
    })
}

/// The links a chain could end at: the leaves with a moving joint between
/// them and the root (a fixed frame on the base is none), sorted. A
/// description with one such leaf needs no `tip`; with several (a gripper's
/// fingers, a flange beside `tool0`) the choice is the user's.
fn tip_candidates<'a>(
    robot: &'a urdf_rs::Robot,
    children: &HashMap<&str, Vec<&urdf_rs::Joint>>,
    path_to: &dyn Fn(&str) -> Vec<&'a urdf_rs::Joint>,
    moving: &dyn Fn(&urdf_rs::Joint) -> bool,
) -> Vec<String> {
    let leaves: Vec<(&str, usize)> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| children.get(l).is_none_or(Vec::is_empty))
        .map(|l| (l, path_to(l).iter().filter(|j| moving(j)).count()))
        .collect();
    let mut out: Vec<String> = leaves
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(l, _)| l.to_string())
        .collect();
    out.sort();
    out
}

fn joint_axis(j: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, ModelError> {
    let a = j.axis.xyz.0;
    let axis = Vector3::from(a);
    if !a.iter().all(|v| v.is_finite()) || axis.norm() < 1e-12 {
        return Err(ModelError::BadAxis {
            joint: j.name.clone(),
            axis: a,
        });
    }
    Ok(Unit::new_normalize(axis))
}

/// The branches off the chain, folded into the bodies they hang from.
struct Branches<'a> {
    robot: &'a urdf_rs::Robot,
    links: &'a HashMap<&'a str, &'a urdf_rs::Link>,
    children: &'a HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    on_path: &'a [&'a str],
    resolver: &'a Resolver<'a>,
    policy: &'a InertiaPolicy,
}

impl Branches<'_> {
    /// Fold every joint below `link` that is off the chain, with its whole
    /// subtree: moving joints are locked at 0 clamped into their limits, and
    /// the links become rigid mass (and visuals) of `body` (dropped when
    /// `body` is `None`: the root is welded to the world).
    fn fold_branches(
        &self,
        link: &str,
        body: Option<usize>,
        link_in_body: &Isometry3<f64>,
        joints: &mut [Joint],
        shapes: &mut Shapes,
        locked: &mut Vec<LockedJoint>,
    ) -> Result<(), ModelError> {
        for j in self.children.get(link).into_iter().flatten() {
            if self.on_path.contains(&j.name.as_str()) {
                continue;
            }
            let origin = finite_pose(&j.origin, || format!("joint `{}` <origin>", j.name))?;
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            let clamp = |v: f64| if lo <= hi { v.clamp(lo, hi) } else { v };
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => Isometry3::identity(),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let value = if j.joint_type == urdf_rs::JointType::Revolute {
                        clamp(0.0)
                    } else {
                        0.0
                    };
                    locked.push(LockedJoint {
                        name: j.name.clone(),
                        value,
                    });
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&joint_axis(j)?, value),
                    )
                }
                urdf_rs::JointType::Prismatic => {
                    let value = clamp(0.0);
                    locked.push(LockedJoint {
                        name: j.name.clone(),
                        value,
                    });
                    Isometry3::from_parts(
                        Translation3::from(joint_axis(j)?.into_inner() * value),
                        UnitQuaternion::identity(),
                    )
                }
                ref other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            };
            let child = self.links[j.child.link.as_str()];
            let pose = link_in_body * origin * motion;
            let place = if body.is_some() {
                Place::OffChain
            } else {
                Place::World
            };
            let inertia = link_inertia(child, place, self.policy)?;
            if let Some(b) = body {
                joints[b].inertia = joints[b].inertia.combined(&inertia, &pose);
            }
            add_shapes(self.robot, shapes, child, body, &pose, self.resolver)?;
            self.fold_branches(child.name.as_str(), body, &pose, joints, shapes, locked)?;
        }
        Ok(())
    }
}

/// Build a [`Model`] from URDF text; `tip` selects the chain's end link
/// (`None`: the one obvious end, see [`ModelError::AmbiguousTip`]);
/// `balance_inertia` repairs a non-physical inertia rather than refusing
/// it.
pub(super) fn build(
    text: &str,
    resolver: &Resolver<'_>,
    tip: Option<&str>,
    balance_inertia: bool,
) -> Result<Model, ModelError> {
    let robot = parse(text)?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    if links.len() != robot.links.len() {
        return Err(ModelError::NotSerialChain {
            reason: "two links share a name".into(),
        });
    }
    if robot.links.is_empty() {
        return Err(ModelError::Parse {
            message: "no <link> element".into(),
        });
    }

    // The tree: each link's child joints (file order) and its parent joint.
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !links.contains_key(link.as_str()) {
                return Err(ModelError::UnknownLink {
                    joint: j.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        if parent_joint.insert(j.child.link.as_str(), j).is_some() {
            return Err(ModelError::NotSerialChain {
                reason: format!("link `{}` is the child of two joints", j.child.link),
            });
        }
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_joint.contains_key(n))
        .collect();
    if roots.len() != 1 {
        return Err(ModelError::NotSerialChain {
            reason: if roots.is_empty() {
                "no root link (the joints form a loop)".into()
            } else {
                format!(
                    "{} root links ({}); expected one",
                    roots.len(),
                    roots.join(", ")
                )
            },
        });
    }
    let root = roots[0];
    // Every link must hang from the root (a loop elsewhere leaves some out).
    let mut reached = 1usize;
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        for j in children.get(l).into_iter().flatten() {
            reached += 1;
            stack.push(j.child.link.as_str());
        }
    }
    if reached != robot.links.len() {
        return Err(ModelError::NotSerialChain {
            reason: format!(
                "{} of {} links do not hang from root `{root}` (the joints form a loop)",
                robot.links.len() - reached,
                robot.links.len()
            ),
        });
    }
    let path_to = |tip: &str| -> Vec<&urdf_rs::Joint> {
        let mut path = Vec::new();
        let mut cur = tip;
        while let Some(j) = parent_joint.get(cur) {
            path.push(*j);
            cur = j.parent.link.as_str();
        }
        path.reverse();
        path
    };
    let moving = |j: &urdf_rs::Joint| j.joint_type != urdf_rs::JointType::Fixed;
    let tip_name: String = match tip {
        Some(t) if links.contains_key(t) => t.to_string(),
        Some(t) => {
            return Err(ModelError::UnknownTip {
                tip: t.to_string(),
                candidates: tip_candidates(&robot, &children, &path_to, &moving),
            })
        }
        None => {
            let mut candidates = tip_candidates(&robot, &children, &path_to, &moving);
            if candidates.len() != 1 {
                return Err(ModelError::AmbiguousTip { candidates });
            }
            candidates.remove(0)
        }
    };
    let path = path_to(&tip_name);
    let on_path: Vec<&str> = path.iter().map(|j| j.name.as_str()).collect();
    // The mass the chain's joints move: every link below the first moving
    // joint, on the chain or off it.
    let mut moving_mass = 0.0;
    let mut stack: Vec<&str> = path
        .iter()
        .find(|j| moving(j))
        .map(|j| j.child.link.as_str())
        .into_iter()
        .collect();
    while let Some(l) = stack.pop() {
        let m = links[l].inertial.mass.value;
        if m.is_finite() && m > 0.0 {
            moving_mass += m;
        }
        stack.extend(
            children
                .get(l)
                .into_iter()
                .flatten()
                .map(|j| j.child.link.as_str()),
        );
    }
    let policy = InertiaPolicy::new(balance_inertia, moving_mass);

    // Walk the chain, folding fixed joints and locked branches into the
    // body they hang from.
    let mut joints: Vec<Joint> = Vec::new();
    let mut shapes = Shapes::default();
    let mut locked: Vec<LockedJoint> = Vec::new();
    // Pose of the current link frame in the current body frame (world if no body yet).
    let mut link_in_body = Isometry3::identity();
    let ctx = Branches {
        robot: &robot,
        links: &links,
        children: &children,
        on_path: &on_path,
        resolver,
        policy: &policy,
    };
    add_shapes(
        &robot,
        &mut shapes,
        links[root],
        None,
        &link_in_body,
        resolver,
    )?;
    // The root is welded to the world: its mass never matters, but a
    // malformed inertial is still reported.
    link_inertia(links[root], Place::World, &policy)?;
    ctx.fold_branches(
        root,
        None,
        &link_in_body,
        &mut joints,
        &mut shapes,
        &mut locked,
    )?;
    for j in &path {
        let child = links[j.child.link.as_str()];
        let origin = finite_pose(&j.origin, || format!("joint `{}` <origin>", j.name))?;
        if j.mimic.is_some() && moving(j) {
            return Err(ModelError::UnsupportedJoint {
                joint: j.name.clone(),
                kind: "mimic".into(),
            });
        }
        let carried = matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        );
        let place = if carried {
            // A moving link without mass is refused as that, before its
            // (then zero) inertia is judged; a negative mass by
            // `link_inertia`.
            if child.inertial.mass.value == 0.0 {
                return Err(ModelError::MissingInertial {
                    link: child.name.clone(),
                    joint: j.name.clone(),
                });
            }
            Place::JointLink
        } else if joints.is_empty() {
            Place::World
        } else {
            Place::Chain
        };
        let inertia = link_inertia(child, place, &policy)?;
        match j.joint_type {
            urdf_rs::JointType::Fixed => {
                link_in_body *= origin;
                if let Some(last) = joints.last_mut() {
                    last.inertia = last.inertia.combined(&inertia, &link_in_body);
                }
            }
            urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic => {
                let axis = joint_axis(j)?;
                let kind = match j.joint_type {
                    urdf_rs::JointType::Revolute => JointKind::Revolute,
                    urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                    _ => JointKind::Continuous,
                };
                let lim = &j.limit;
                let lim_vals = [lim.lower, lim.upper, lim.effort, lim.velocity];
                if !lim_vals.iter().all(|v| v.is_finite()) {
                    return Err(ModelError::NotFinite {
                        element: format!("joint `{}` <limit>", j.name),
                    });
                }
                if kind != JointKind::Continuous && lim.lower > lim.upper {
                    return Err(ModelError::BadLimits {
                        joint: j.name.clone(),
                        lower: lim.lower,
                        upper: lim.upper,
                    });
                }
                let damping = j.dynamics.as_ref().map(|d| d.damping).unwrap_or(0.0);
                if !damping.is_finite() || damping < 0.0 {
                    return Err(ModelError::NotFinite {
                        element: format!("joint `{}` <dynamics damping>", j.name),
                    });
                }
                joints.push(Joint {
                    name: j.name.clone(),
                    kind,
                    origin: link_in_body * origin,
                    axis,
                    limits: (kind != JointKind::Continuous).then_some((lim.lower, lim.upper)),
                    effort_limit: (lim.effort > 0.0).then_some(lim.effort),
                    velocity_limit: (lim.velocity > 0.0).then_some(lim.velocity),
                    damping,
                    inertia,
                });
                link_in_body = Isometry3::identity();
            }
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        }
        let body = joints.len().checked_sub(1);
        add_shapes(&robot, &mut shapes, child, body, &link_in_body, resolver)?;
        ctx.fold_branches(
            child.name.as_str(),
            body,
            &link_in_body,
            &mut joints,
            &mut shapes,
            &mut locked,
        )?;
    }
    if joints.is_empty() {
        return Err(ModelError::NoMovingJoint);
    }
    let tip = links[tip_name.as_str()];
    let at_origin = |o: &urdf_rs::Pose| o.xyz.0.iter().all(|v| v.abs() < 1e-12);
    let sphere = |g: &urdf_rs::Geometry| match g {
        urdf_rs::Geometry::Sphere { radius } => Some(*radius),
        _ => None,
    };
    // The tip's contact sphere: its first sphere about its origin, in a
    // collision element or, failing that, a visual one.
    let ball = tip
        .collision
        .iter()
        .position(|c| at_origin(&c.origin) && sphere(&c.geometry).is_some());
    let sphere_radius = match ball {
        Some(i) => sphere(&tip.collision[i].geometry),
        None => tip
            .visual
            .iter()
            .filter(|v| at_origin(&v.origin))
            .find_map(|v| sphere(&v.geometry)),
    };
    // The element the tip touches with is not a link shape too.
    let of_tip = |shapes: &Shapes, i: usize| {
        shapes
            .collisions
            .iter()
            .enumerate()
            .filter(|(_, c)| c.link == tip.name)
            .nth(i)
            .map(|(k, _)| k)
    };
    let mut contact = None;
    if let Some(i) = ball {
        let k = of_tip(&shapes, i).expect("the tip's collision elements were gathered");
        shapes.collisions.remove(k);
    } else if sphere_radius.is_none() {
        // No ball about the point: the tip touches with its first
        // collision element, else its first visual one.
        contact = match of_tip(&shapes, 0) {
            Some(k) => Some(shapes.collisions.remove(k)),
            None => shapes
                .visuals
                .iter()
                .find(|v| v.link == tip.name)
                .map(|v| Collision {
                    link: v.link.clone(),
                    body: v.body,
                    origin: v.origin,
                    geometry: v.geometry.clone(),
                }),
        };
    }
    let q0 = joints
        .iter()
        .map(|j| j.limits.map_or(0.0, |(lo, hi)| 0.5 * (lo + hi)))
        .collect();
    Ok(Model {
        q0,
        name: robot.name.clone(),
        root_link: root.to_string(),
        locked,
        ee: EndEffector {
            link: tip.name.clone(),
            body: joints.len() - 1,
            offset: link_in_body.translation.vector,
            rotation: link_in_body.rotation,
            sphere_radius,
            contact,
        },
        joints,
        visuals: shapes.visuals,
        collisions: shapes.collisions,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        inertia_warnings: policy.into_warnings(),
    })
}

/// Parse the XML, turning every failure (including a panic inside the
/// parser on hostile input) into a [`ModelError::Parse`].
fn parse(text: &str) -> Result<urdf_rs::Robot, ModelError> {
    let result = std::panic::catch_unwind(|| urdf_rs::read_from_string(text));
    match result {
        Ok(Ok(robot)) => Ok(robot),
        Ok(Err(e)) => Err(super::diagnose::locate(text).unwrap_or(ModelError::Parse {
            message: e.to_string(),
        })),
        Err(_) => Err(ModelError::Parse {
            message: "the XML parser failed on this input".into(),
        }),
    }
}
