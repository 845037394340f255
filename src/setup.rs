//! The build step: a [`Scenario`] becomes, once, what a run needs — the
//! model, a plant, a controller and the runner's options — so nothing after
//! this consults the scenario.

use crate::analysis::SummaryParams;
use crate::control::admittance::{AdmittanceDesign, Coordinates};
use crate::control::clik::{inverse_kinematics, inverse_kinematics_pose, Clik, TaskSpace};
use crate::control::inner::CriticConfig;
use crate::control::inner::{AdpCritic, ComputedTorque, InnerLoop};
use crate::control::outer::{
    FixedAdmittance, ModifierSettings, OptimalModifier, OuterLoop, Passthrough, Workspace,
};
use crate::control::stack::TaskSetup;
use crate::control::OrientationChoice;
use crate::control::{ControlError, Controller, HoldPose, SinusoidTorque, Stack, TaskFrame};
use crate::model::{Model, ModelError, PackagePaths};
use crate::plant::{
    AnalyticPlant, Imperfect, Plant, PlantConfig, PlantError, PlantKind, RapierPlant,
};
use crate::scenario::{ControllerKind, Scenario, TargetKind, TorqueLimit};
use crate::sim::{CancelToken, RunOptions};
use nalgebra::Vector3;
use std::path::PathBuf;
use std::sync::Arc;

/// The URDFs shipped inside the library, by name.
pub const BUILTIN_URDFS: &[(&str, &str)] = &[
    (
        "two_link_planar",
        include_str!("../urdf/two_link_planar.urdf"),
    ),
    (
        "three_link_planar",
        include_str!("../urdf/three_link_planar.urdf"),
    ),
    ("arm7", include_str!("../urdf/arm7.urdf")),
];

/// Why a scenario could not be built into a run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The robot description is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A scenario value does not fit the robot (the key names it).
    #[error("`{key}` = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// The key, `section.key`.
        key: String,
        /// The value as given.
        value: String,
        /// What would be accepted.
        expected: String,
    },
    /// The plant rejected its configuration.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A controller block could not be built.
    #[error("controller: {0}")]
    Control(#[from] ControlError),
}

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
    let path = PathBuf::from(name);
    if path.exists() || name.ends_with(".urdf") || name.contains(std::path::MAIN_SEPARATOR) {
        return Ok(Model::from_urdf_file_with_packages(&path, tip, packages)?);
    }
    match BUILTIN_URDFS.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => Ok(Model::from_urdf_str_with_packages(
            text, None, tip, packages,
        )?),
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
/// here (only rendering needs it).
pub fn load_model(s: &Scenario) -> Result<Arc<Model>, SetupError> {
    let mut model =
        resolve_urdf_with_packages(&s.robot.urdf, s.robot.tip.as_deref(), &package_paths(s))?;
    model.gravity = nalgebra::Vector3::from(s.robot.gravity);
    let n = model.dof();
    let bad = |key: String, value: String, expected: String| {
        Err(SetupError::OutOfRange {
            key,
            value,
            expected,
        })
    };
    if s.robot.q0.len() != n {
        return bad(
            "robot.q0".into(),
            format!("{:?}", s.robot.q0),
            format!("{n} angles (the URDF has {n} joints)"),
        );
    }
    if s.robot.qd0.len() != n {
        return bad(
            "robot.qd0".into(),
            format!("{:?}", s.robot.qd0),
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
    for (i, (j, q)) in model.joints.iter().zip(&s.robot.q0).enumerate() {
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
    Ok(Arc::new(model))
}

/// The task frame of the scenario: about `reference.origin`, normal
/// `surface.normal`, first tangent along `reference.tangent` (the world's
/// frame on the paper's wall).
pub fn task_frame(s: &Scenario) -> TaskFrame {
    TaskFrame::new(
        Vector3::from(s.reference.origin),
        Vector3::from(s.surface.normal),
        s.reference.tangent.map(Vector3::from),
    )
    .unwrap_or_else(TaskFrame::world)
}

/// The scenario's desired trajectory, with a waypoint path's file read.
pub fn reference(s: &Scenario) -> Result<crate::control::ReferenceConfig, SetupError> {
    let mut r = s.reference.clone();
    if let Some(crate::control::PathConfig::Waypoints { file, points, .. }) = &mut r.path {
        let bad = |expected: String| SetupError::OutOfRange {
            key: "reference.path.file".into(),
            value: file.clone(),
            expected,
        };
        let text = std::fs::read_to_string(&*file)
            .map_err(|e| bad(format!("a readable CSV file of t, c1, c2 ({e})")))?;
        *points = crate::control::reference::parse_waypoints(&text).map_err(|(line, why)| {
            bad(if line > 0 {
                format!("t, c1, c2 on every line; line {line}: {why}")
            } else {
                format!("t, c1, c2 lines: {why}")
            })
        })?;
    }
    Ok(r)
}

/// The tool orientation a spatial task holds (`reference.orientation`), world
/// frame; `None` for a planar arm or `none`.
pub fn held_orientation(
    s: &Scenario,
    model: &Model,
    frame: &TaskFrame,
) -> Option<nalgebra::UnitQuaternion<f64>> {
    if crate::model::is_planar(model) {
        return None;
    }
    let mut data = crate::model::Data::new(model);
    crate::model::forward_kinematics(model, &mut data, &s.robot.q0);
    let start = data.ee_rotation;
    match s.reference.orientation {
        OrientationChoice::None => None,
        OrientationChoice::Auto | OrientationChoice::Start => Some(start),
        OrientationChoice::Normal => {
            // The smallest turn taking the tool's z axis onto −n (a half turn
            // about the tool's x axis when they are opposite).
            let z = start * Vector3::z();
            let turn = nalgebra::UnitQuaternion::rotation_between(&z, &-frame.normal)
                .unwrap_or_else(|| {
                    nalgebra::UnitQuaternion::from_axis_angle(
                        &nalgebra::Unit::new_normalize(start * Vector3::x()),
                        std::f64::consts::PI,
                    )
                });
            Some(turn * start)
        }
    }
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

/// `[critic]` with the torque bound `A` set to the model's actuator bounds
/// (the actuator's bound is the critic's).
pub fn critic_config(s: &Scenario, model: &Model) -> CriticConfig {
    CriticConfig {
        torque_bound: model.effort_limits(),
        ..s.critic.clone()
    }
}

/// Where the scenario's `package://` meshes are looked for:
/// `ROS_PACKAGE_PATH`, then `robot.package_paths`.
pub fn package_paths(s: &Scenario) -> PackagePaths {
    PackagePaths::from_env(s.robot.package_paths.iter().map(PathBuf::from).collect())
}

/// The settings both plants share.
pub fn plant_config(s: &Scenario, model: &Model) -> PlantConfig {
    PlantConfig {
        control_period: s.timing.control_period,
        torque_limit: model.effort_limits(),
        surface: s.surface.surface(),
        q0: s.robot.q0.clone(),
        qd0: s.robot.qd0.clone(),
        joint_friction: if s.actuator.joint_friction > 0.0 {
            vec![s.actuator.joint_friction; model.dof()]
        } else {
            Vec::new()
        },
        link_collisions: s.robot.link_collisions,
    }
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

/// Build the plant of the given kind, wrapped in the sensor and actuator
/// imperfections when any is on (an ideal run is the bare plant).
pub fn build_plant(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
) -> Result<Box<dyn Plant + Send>, SetupError> {
    let cfg = plant_config(s, model);
    let plant: Box<dyn Plant + Send> = match kind {
        PlantKind::Analytic => Box::new(AnalyticPlant::new(model.clone(), cfg, s.analytic)?),
        PlantKind::Rapier => Box::new(RapierPlant::new(model.clone(), cfg, s.rapier)?),
    };
    Ok(if s.sensor.is_ideal() && s.actuator.is_ideal() {
        plant
    } else {
        Box::new(Imperfect::new(plant, s.sensor.clone(), &s.actuator)?)
    })
}

/// The design model of the scenario (true `C_E, G_E`, the cost weights).
pub fn design(s: &Scenario) -> AdmittanceDesign {
    AdmittanceDesign {
        damping: s.surface.damping,
        stiffness: s.surface.stiffness,
        u_d: s.reference.u_d,
        q_e1: s.admittance.q_e1,
        r_e: s.admittance.force_weight(s.surface.stiffness),
    }
}

/// `K_e^opt` of the scenario.
pub fn optimal_gain(s: &Scenario) -> Result<[f64; 2], ControlError> {
    let sol = design(s).optimal_gain()?;
    Ok([sol.k[(0, 0)], sol.k[(0, 1)]])
}

/// What the controller is built for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Purpose {
    /// The task, with the modifier's gain `K_e`.
    Task {
        /// `[K_e1, K_e2]`.
        k: [f64; 2],
    },
    /// The probing episode: `x_r = x_d` plus the probe, no modification.
    Probing,
}

/// The controller a scenario runs, kept typed so that what it learnt can be
/// read after the run.
pub enum TaskController {
    /// Outer loop → CLIK → inner loop.
    Stack(Box<Stack>),
    /// The inner loop alone holding `robot.q0` (`controller.target = "hold"`).
    Hold(Box<HoldPose>),
    /// The open-loop torque profile.
    OpenLoop(SinusoidTorque),
}

impl TaskController {
    /// As the runner drives it.
    pub fn as_controller(&mut self) -> &mut dyn Controller {
        match self {
            TaskController::Stack(c) => c.as_mut(),
            TaskController::Hold(c) => c.as_mut(),
            TaskController::OpenLoop(c) => c,
        }
    }

    /// The signals it records ([`Controller::signals`]).
    pub fn signals(&self) -> Vec<crate::control::Signal> {
        match self {
            TaskController::Stack(c) => c.signals(),
            TaskController::Hold(c) => c.signals(),
            TaskController::OpenLoop(c) => c.signals(),
        }
    }

    /// What runs (`optimal_modifier+clik+adp_critic`, `open_loop`).
    pub fn name(&self) -> String {
        match self {
            TaskController::Stack(c) => c.name().to_string(),
            TaskController::Hold(c) => c.name().to_string(),
            TaskController::OpenLoop(c) => c.name().to_string(),
        }
    }

    /// The critic's node count `l`; 0 without a critic.
    pub fn nodes(&self) -> usize {
        match self {
            TaskController::Stack(c) => c.inner().critic().map_or(0, |k| k.nodes()),
            TaskController::Hold(c) => c.inner().critic().map_or(0, |k| k.nodes()),
            TaskController::OpenLoop(_) => 0,
        }
    }

    /// Steps at which the outer loop clamped `x_r` to the workspace.
    pub fn clamped_steps(&self) -> u64 {
        match self {
            TaskController::Stack(c) => c.clamped_steps(),
            TaskController::Hold(_) | TaskController::OpenLoop(_) => 0,
        }
    }
}

/// Build the scenario's controller (by `controller.kind`) for `purpose`.
pub fn build_controller(
    s: &Scenario,
    model: &Arc<Model>,
    purpose: Purpose,
) -> Result<TaskController, SetupError> {
    let dt = s.timing.control_period;
    if s.controller.kind == ControllerKind::OpenLoop {
        return Ok(TaskController::OpenLoop(SinusoidTorque {
            terms: s.open_loop.terms.clone(),
        }));
    }
    let inner: Box<dyn InnerLoop> = match s.controller.kind {
        ControllerKind::ComputedTorque => Box::new(ComputedTorque::new(
            model.clone(),
            s.computed_torque,
            &model.effort_limits(),
        )?),
        // Where gravity acts, G(q) is fed forward (the paper's arm moves in
        // the horizontal plane: none there, its results unchanged).
        _ => Box::new(
            AdpCritic::new(
                model.clone(),
                critic_config(s, model),
                s.controller.lambda,
                dt,
                s.output.weight_log_every,
            )?
            .with_gravity_feedforward(crate::model::gravity_acts(model)),
        ),
    };
    if s.controller.target == TargetKind::Hold {
        return Ok(TaskController::Hold(Box::new(HoldPose::new(
            s.robot.q0.clone(),
            inner,
        ))));
    }
    let space = workspace(model, s.admittance.workspace_margin);
    let outer: Box<dyn OuterLoop> = match (purpose, s.controller.kind) {
        (Purpose::Probing, _) => Box::new(Passthrough),
        (Purpose::Task { .. }, ControllerKind::FixedAdmittance) => {
            Box::new(FixedAdmittance::new(s.fixed_admittance, dt)?)
        }
        (Purpose::Task { k }, _) => Box::new(OptimalModifier::new(
            k,
            ModifierSettings::from_config(&s.admittance, dt),
        )?),
    };
    // q_r(0) from inverse kinematics of x_r(0) = x_d(0) (and the tool's
    // orientation held), from the plant's start.
    let frame = task_frame(s);
    let (cd0, _) = s.reference.at(0.0);
    let pd0 = frame.point(cd0);
    let held = held_orientation(s, model, &frame);
    let (clik, orientation) = if space.planar {
        let q_r0 = inverse_kinematics(model, [pd0.x, pd0.y], &s.robot.q0)?;
        (Clik::new(model.clone(), s.clik, dt, q_r0)?, None)
    } else {
        let task = TaskSpace::Spatial {
            orientation: held.is_some(),
        };
        let q_r0 = inverse_kinematics_pose(model, task, pd0.into(), held, &s.robot.q0)?;
        let clik = Clik::with_task(model.clone(), s.clik, task, dt, q_r0)?;
        (clik, held.map(|r| (r, model.clone())))
    };
    let probe = match purpose {
        Purpose::Probing => s.learning.probe.clone(),
        Purpose::Task { .. } => Vec::new(),
    };
    Ok(TaskController::Stack(Box::new(Stack::new(
        reference(s)?,
        probe,
        TaskSetup {
            frame,
            workspace: space,
            spatial: !space.planar,
            orientation,
        },
        outer,
        clik,
        inner,
    ))))
}

/// The runner's options for a run of `duration` seconds.
pub fn run_options(s: &Scenario, duration: f64, cancel: &CancelToken) -> RunOptions {
    RunOptions {
        duration,
        log_every: 1,
        max_joint_speed: s.timing.max_joint_speed,
        cancel: cancel.clone(),
        keep_record: true,
    }
}

/// Everything one run needs, built once from a scenario.
pub struct Setup {
    /// The robot.
    pub model: Arc<Model>,
    /// The plant, at its initial state.
    pub plant: Box<dyn Plant + Send>,
    /// The controller.
    pub controller: TaskController,
    /// The runner's options.
    pub options: RunOptions,
    /// What the summary needs to know about the task.
    pub summary: SummaryParams,
}

impl Setup {
    /// The scenario's task on `kind` with gain `k`.
    pub fn task(
        s: &Scenario,
        kind: PlantKind,
        model: &Arc<Model>,
        k: [f64; 2],
        cancel: &CancelToken,
    ) -> Result<Setup, SetupError> {
        let controller = build_controller(s, model, Purpose::Task { k })?;
        let ke_opt = optimal_gain(s)?;
        // Steady contact with x_d → 0: K1 x = −F = −G_E (x0 − x) ⇒ x = G_E x0 / (G_E − K1).
        // With the fixed admittance: K_a x = G_E (x0 − x) ⇒ x = G_E x0 / (G_E + K_a).
        let k1 = if s.controller.kind == ControllerKind::FixedAdmittance {
            -s.fixed_admittance.stiffness.axis(0)
        } else {
            k[0]
        };
        let summary = SummaryParams {
            plant: kind,
            scenario: s.name.clone(),
            controller: s.controller.kind.as_str().into(),
            controller_blocks: controller.name(),
            duration_s: s.timing.duration,
            control_period_s: s.timing.control_period,
            joints: model.dof(),
            torque_limit: model.effort_limits(),
            surface_x0: task_frame(s).coords(&Vector3::from(
                s.surface
                    .surface()
                    .map_or([s.surface.x0, 0.0, 0.0], |f| f.point),
            ))[0],
            surface_normal: s.surface.surface().map_or([1.0, 0.0, 0.0], |f| f.normal),
            task_origin: s.reference.origin,
            surface_stiffness: s.surface.stiffness,
            reference_start: (s.reference.x_start, s.reference.u_d),
            q_e1: s.admittance.q_e1,
            r_e: s.admittance.force_weight(s.surface.stiffness),
            ke: k,
            ke_opt,
            k1_steady: k1,
            surface: s.surface.enabled,
            hold: s.controller.target == TargetKind::Hold
                && s.controller.kind != ControllerKind::OpenLoop,
            body_names: body_names(model),
        };
        Ok(Setup {
            model: model.clone(),
            plant: build_plant(s, kind, model)?,
            controller,
            options: run_options(s, s.timing.duration, cancel),
            summary,
        })
    }

    /// The probing episode on `kind`: the task reference plus the probe, no
    /// modification, for `learning.duration` seconds.
    pub fn probing(
        s: &Scenario,
        kind: PlantKind,
        model: &Arc<Model>,
        cancel: &CancelToken,
    ) -> Result<(Box<dyn Plant + Send>, TaskController, RunOptions), SetupError> {
        Ok((
            build_plant(s, kind, model)?,
            build_controller(s, model, Purpose::Probing)?,
            run_options(s, s.learning.duration, cancel),
        ))
    }
}

/// The coordinates `admittance.gain` learns in, if it is a learnt gain.
pub fn learnt_coordinates(s: &Scenario) -> Option<Coordinates> {
    use crate::control::admittance::GainChoice;
    match s.admittance.gain {
        GainChoice::Pro => Some(Coordinates::Absolute),
        GainChoice::ProContact => Some(Coordinates::Contact),
        GainChoice::Opt | GainChoice::Manual => None,
    }
}

/// The recorded columns that cannot change for this arm and are left out
/// of the written table: for an arm whose revolute axes are all parallel to
/// world `z` and whose prismatic axes lie in the `x–y` plane (a planar arm,
/// such as the paper's), the tip stays at one
/// height and the surface (normal along `x`) pushes in the plane, so `z`,
/// `vz` and `fz` are constant.
pub fn constant_columns(model: &Model) -> Vec<String> {
    if crate::model::is_planar(model) {
        ["z", "vz", "fz"].map(String::from).to_vec()
    } else {
        Vec::new()
    }
}
