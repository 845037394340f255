//! The robot from the scenario: its URDF resolved, the scenario's values
//! checked against it and loaded into the [`Model`] (gravity, actuator
//! bounds, the start pose, solved when `robot.q0` is left out).

use super::{held_orientation, task_frame, SetupError};
use crate::control::clik::{inverse_kinematics_pose_search, TaskSpace};
use crate::control::outer::Workspace;
use crate::control::OrientationChoice;
use crate::model::{Model, PackagePaths, UrdfOptions};
use crate::scenario::{ControllerKind, Scenario, TargetKind, TorqueLimit};
use std::path::PathBuf;
use std::sync::Arc;

/// The URDFs shipped inside the library, by name.
pub const BUILTIN_URDFS: &[(&str, &str)] = &[
    (
        "two_link_planar",
        include_str!("../../urdf/two_link_planar.urdf"),
    ),
    (
        "three_link_planar",
        include_str!("../../urdf/three_link_planar.urdf"),
    ),
    ("arm7", include_str!("../../urdf/arm7.urdf")),
];

/// A URDF path, or a built-in arm's name; `tip` ends the chain at that
/// link (`None`: the description's one obvious end). `package://` meshes
/// are looked for in `ROS_PACKAGE_PATH`, then above the file.
pub fn resolve_urdf(name: &str, tip: Option<&str>) -> Result<Model, SetupError> {
    resolve_urdf_with_packages(name, tip, &PackagePaths::from_env(Vec::new()))
}

/// [`resolve_urdf`] looking for `package://` meshes in `packages`, then
/// above the file.
pub fn resolve_urdf_with_packages(
    name: &str,
    tip: Option<&str>,
    packages: &PackagePaths,
) -> Result<Model, SetupError> {
    resolve_urdf_with_options(
        name,
        &UrdfOptions {
            tip: tip.map(str::to_string),
            packages: packages.clone(),
            balance_inertia: false,
        },
    )
}

/// A URDF path, or a built-in arm's name, read as `options` say.
pub fn resolve_urdf_with_options(name: &str, options: &UrdfOptions) -> Result<Model, SetupError> {
    let path = PathBuf::from(name);
    if path.exists() || name.ends_with(".urdf") || name.contains(std::path::MAIN_SEPARATOR) {
        return Ok(Model::from_urdf_file_with_options(&path, options)?);
    }
    match BUILTIN_URDFS.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => Ok(Model::from_urdf_str_with_options(text, None, options)?),
        None => Err(SetupError::OutOfRange {
            key: "robot.urdf".into(),
            value: name.into(),
            expected: format!(
                "an existing URDF file or a built-in arm ({})",
                BUILTIN_URDFS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}

/// Read the URDF the scenario names and check the robot-dependent values
/// against it (sizes of `q0`/`qd0`, joint limits, the reference in reach).
/// Its `package://` meshes are looked for in `ROS_PACKAGE_PATH`, then in
/// `robot.package_paths`, then above the file; one not found is no error
/// here (only rendering needs it). With `robot.balance_inertia` a
/// non-physical inertia is repaired (the model's `inertia_warnings` say
/// how) rather than refused.
pub fn load_model(s: &Scenario) -> Result<Arc<Model>, SetupError> {
    let options = UrdfOptions {
        tip: s.robot.tip.clone(),
        packages: package_paths(s),
        balance_inertia: s.robot.balance_inertia,
    };
    let mut model = resolve_urdf_with_options(&s.robot.urdf, &options)?;
    model.gravity = nalgebra::Vector3::from(s.robot.gravity);
    // A ball given in the scenario replaces the tip's own geometry.
    if let Some(r) = s.robot.tip_radius {
        model.ee.sphere_radius = Some(r);
        model.ee.contact = None;
    }
    let n = model.dof();
    let bad = |key: String, value: String, expected: String| {
        Err(SetupError::OutOfRange {
            key,
            value,
            expected,
        })
    };
    if let Some(q0) = s.robot.q0.as_ref().filter(|q| q.len() != n) {
        return bad(
            "robot.q0".into(),
            format!("{q0:?}"),
            format!("{n} angles (the URDF has {n} joints)"),
        );
    }
    if let Some(qd0) = s.robot.qd0.as_ref().filter(|q| q.len() != n) {
        return bad(
            "robot.qd0".into(),
            format!("{qd0:?}"),
            format!("{n} rates (the URDF has {n} joints)"),
        );
    }
    // The actuator bounds load straight into the model: `robot.torque_limit`
    // overrides the URDF's effort limits.
    let limits: Vec<Option<f64>> = match &s.robot.torque_limit {
        None => model.joints.iter().map(|j| j.effort_limit).collect(),
        Some(TorqueLimit::All(a)) => vec![Some(*a); n],
        Some(TorqueLimit::PerJoint(a)) if a.len() == n => a.iter().map(|v| Some(*v)).collect(),
        Some(TorqueLimit::PerJoint(a)) => {
            return bad(
                "robot.torque_limit".into(),
                format!("{a:?}"),
                format!("one number, or {n} (the URDF has {n} joints)"),
            )
        }
    };
    for (j, a) in model.joints.iter_mut().zip(limits) {
        match a {
            Some(a) => j.effort_limit = Some(a),
            None => {
                return bad(
                    "robot.torque_limit".into(),
                    "unset".into(),
                    format!(
                        "a bound for joint `{}`, which has no <limit effort> in the URDF \
                         (a number for every joint, or one per joint)",
                        j.name
                    ),
                )
            }
        }
    }
    // The critic's sizes follow the joint count (`w0`'s list, the basis's
    // node count): refused here with the section's name.
    if let Err(e) = s.critic.validate_for(n) {
        let e = e.in_section("critic");
        return bad(e.key, e.value, e.expected);
    }
    for (i, (j, q)) in model
        .joints
        .iter()
        .zip(s.robot.q0.iter().flatten())
        .enumerate()
    {
        if let Some((lo, hi)) = j.limits {
            if *q < lo || *q > hi {
                return bad(
                    format!("robot.q0[{i}]"),
                    q.to_string(),
                    format!("within joint `{}` limits [{lo}, {hi}] rad", j.name),
                );
            }
        }
    }
    // The desired trajectory runs along the normal from c_n = x_start to
    // c_n = 0 at the held tangential point: both ends (and so the segment,
    // the reachable shell being convex outward) in reach.
    let frame = task_frame(s);
    let space = workspace(&model, 0.0);
    let task =
        s.controller.target == TargetKind::Task && s.controller.kind != ControllerKind::OpenLoop;
    if space.planar && frame.normal.z != 0.0 && task && s.surface.enabled {
        return bad(
            "surface.normal".into(),
            format!("{:?}", s.surface.normal),
            "a normal in the plane of the planar arm (z = 0): its tip moves in x–y only".into(),
        );
    }
    for (key, x) in [
        ("reference.y", 0.0),
        ("reference.x_start", s.reference.x_start),
    ] {
        let p = frame.point([x, s.reference.y, s.reference.z]);
        let r = space.distance(&p);
        let (inner, reach) = space.radii;
        if s.controller.kind != ControllerKind::OpenLoop && !(inner..=reach).contains(&r) {
            return bad(
                key.into(),
                format!("x_d = ({}, {}, {}) m, {r:.4} m from the base", p.x, p.y, p.z),
                format!(
                    "a desired trajectory within the arm's reach, {inner:.4}–{reach:.4} m from the base"
                ),
            );
        }
    }
    for (i, t) in s.open_loop.terms.iter().enumerate() {
        if t.joint >= n {
            return bad(
                format!("open_loop.terms[{i}].joint"),
                t.joint.to_string(),
                format!("0..{n}"),
            );
        }
    }
    model.q0 = match &s.robot.q0 {
        Some(q0) => q0.clone(),
        None => solve_start_pose(s, &model)?,
    };
    Ok(Arc::new(model))
}

/// The start pose: `robot.q0`, or, omitted, the model's (solved by
/// [`load_model`]).
pub fn start_pose<'a>(s: &'a Scenario, model: &'a Model) -> &'a [f64] {
    s.robot.q0.as_deref().unwrap_or(&model.q0)
}

/// `robot.q0` omitted: the pose with the tool at the desired trajectory's
/// start `x_d(0)` and the orientation the task holds, inside the limits, by
/// inverse kinematics from `model.q0` (the middle of each joint's range),
/// then, if that misses, from seeded random starts, the pose nearest the
/// middle kept ([`inverse_kinematics_pose_search`]).
fn solve_start_pose(s: &Scenario, model: &Model) -> Result<Vec<f64>, SetupError> {
    let planar = crate::model::is_planar(model);
    if s.reference.orientation == OrientationChoice::Start && !planar {
        return Err(SetupError::OutOfRange {
            key: "reference.orientation".into(),
            value: "\"start\"".into(),
            expected: "robot.q0 given (the start orientation is its pose's), or \
                       \"normal\" / \"none\" with robot.q0 omitted"
                .into(),
        });
    }
    let frame = task_frame(s);
    let (cd0, _) = s.reference.at(0.0);
    let pd0 = frame.point(cd0);
    let held = held_orientation(s, model, &frame);
    let task = if planar {
        TaskSpace::Planar { orientation: false }
    } else {
        TaskSpace::Spatial {
            orientation: held.is_some(),
        }
    };
    inverse_kinematics_pose_search(model, task, pd0.into(), held, &model.q0).map_err(|why| {
        SetupError::StartPose {
            target: pd0.into(),
            why,
        }
    })
}

/// The arm's reachable region about its first joint, less `margin` (m)
/// at both radii: in the `x–y` plane for a planar arm.
pub fn workspace(model: &Model, margin: f64) -> Workspace {
    let (inner_r, reach) = model.reach_radii();
    Workspace {
        centre: model.joints[0].origin.translation.vector,
        radii: (inner_r + margin, (reach - margin).max(inner_r + margin)),
        planar: crate::model::is_planar(model),
    }
}

/// Where the scenario's `package://` meshes are looked for:
/// `ROS_PACKAGE_PATH`, then `robot.package_paths`.
pub fn package_paths(s: &Scenario) -> PackagePaths {
    PackagePaths::from_env(s.robot.package_paths.iter().map(PathBuf::from).collect())
}

/// Each body's name for the reports: the links whose collision shapes it
/// carries (`a+b`), or, with none, its joint's name.
pub fn body_names(model: &Model) -> Vec<String> {
    (0..model.dof())
        .map(|b| {
            let mut links: Vec<&str> = Vec::new();
            for c in model.collisions.iter().filter(|c| c.body == Some(b)) {
                if !links.contains(&c.link.as_str()) {
                    links.push(&c.link);
                }
            }
            if links.is_empty() {
                format!("body of joint `{}`", model.joints[b].name)
            } else {
                links.join("+")
            }
        })
        .collect()
}
