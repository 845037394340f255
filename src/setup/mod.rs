//! The build step: a [`Scenario`] becomes, once, what a run needs — the
//! model, a plant, a controller and the runner's options — so nothing after
//! this consults the scenario.

use crate::analysis::SummaryParams;
use crate::control::admittance::{AdmittanceDesign, Coordinates};
use crate::control::clik::{inverse_kinematics, inverse_kinematics_pose, Clik, TaskSpace};
use crate::control::inner::{AdpCritic, ComputedTorque, InnerLoop};
use crate::control::inner::{CriticConfig, InitialWeights};
use crate::control::outer::{
    FixedAdmittance, ModifierSettings, OptimalModifier, OuterLoop, Passthrough,
};
use crate::control::stack::TaskSetup;
use crate::control::OrientationChoice;
use crate::control::{ControlError, Controller, HoldPose, SinusoidTorque, Stack, TaskFrame};
use crate::model::{Model, ModelError};
use crate::plant::stability::StepChoice;
use crate::plant::{
    AnalyticConfig, AnalyticPlant, Imperfect, Plant, PlantConfig, PlantError, PlantKind,
    RapierConfig, RapierPlant,
};
use crate::scenario::{ControllerKind, Scenario, TargetKind};
use crate::sim::{CancelToken, RunOptions};
use nalgebra::Vector3;
use std::sync::Arc;

mod robot;
pub use robot::{
    body_names, load_model, package_paths, resolve_urdf, resolve_urdf_with_options,
    resolve_urdf_with_packages, start_pose, workspace, BUILTIN_URDFS,
};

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
    /// `robot.q0` is omitted and inverse kinematics found no start pose.
    #[error(
        "`robot.q0` is omitted and no start pose within the joint limits puts the tool at \
         x_d(0) = ({:.4}, {:.4}, {:.4}) m: {why}; give `robot.q0`, or move the reference",
        target[0], target[1], target[2]
    )]
    StartPose {
        /// The desired trajectory's start, world, m.
        target: [f64; 3],
        /// How inverse kinematics missed: the seeds tried, the closest pose,
        /// its misses and its joints at a limit
        /// ([`ControlError::PoseNotFound`]).
        why: ControlError,
    },
    /// The plant rejected its configuration.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A controller block could not be built.
    #[error("controller: {0}")]
    Control(#[from] ControlError),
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
/// frame, from the start pose `model.q0`; `None` for a planar arm or `none`.
/// `auto` is `start` with `robot.q0` given, `normal` with it solved, and
/// `none` on an arm of fewer than six joints, which cannot hold a tool's
/// whole orientation besides its point (six task rows).
pub fn held_orientation(
    s: &Scenario,
    model: &Model,
    frame: &TaskFrame,
) -> Option<nalgebra::UnitQuaternion<f64>> {
    if crate::model::is_planar(model) {
        return None;
    }
    let mut data = crate::model::Data::new(model);
    crate::model::forward_kinematics(model, &mut data, start_pose(s, model));
    let start = data.ee_orientation();
    match s.reference.orientation {
        OrientationChoice::None => None,
        OrientationChoice::Auto if model.dof() < 6 => None,
        OrientationChoice::Auto | OrientationChoice::Start if s.robot.q0.is_some() => Some(start),
        OrientationChoice::Auto | OrientationChoice::Start | OrientationChoice::Normal => {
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

/// `[critic]` with the torque bound `A` set to the model's actuator bounds
/// (the actuator's bound is the critic's), and a `critic.w0` file read.
pub fn critic_config(s: &Scenario, model: &Model) -> Result<CriticConfig, SetupError> {
    let mut cfg = CriticConfig {
        torque_bound: model.effort_limits(),
        ..s.critic.clone()
    };
    if let InitialWeights::File(file) = &s.critic.w0 {
        cfg.w0 = initial_weights(&s.critic.w0)?;
        cfg.validate_for(model.dof())
            .map_err(|e| SetupError::OutOfRange {
                key: "critic.w0".into(),
                value: file.clone(),
                expected: format!(
                    "the weights of this scenario's critic: it has {}, {}",
                    e.value, e.expected
                ),
            })?;
    }
    Ok(cfg)
}

/// `critic.w0` with a weights file read (its last row, as a list); a
/// number or a list as it is. The length is not checked here.
pub fn initial_weights(w0: &InitialWeights) -> Result<InitialWeights, SetupError> {
    let InitialWeights::File(file) = w0 else {
        return Ok(w0.clone());
    };
    let bad = |expected: String| SetupError::OutOfRange {
        key: "critic.w0".into(),
        value: file.clone(),
        expected,
    };
    let text =
        std::fs::read_to_string(file).map_err(|e| bad(format!("a readable weights.csv ({e})")))?;
    let w = last_weights(&text).map_err(|why| bad(format!("a weights.csv: {why}")))?;
    Ok(InitialWeights::PerNode(w))
}

/// The weights of a `weights.csv`'s last row (`t, w0, w1, …`, the header
/// first), or why it is not one.
fn last_weights(text: &str) -> Result<Vec<f64>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let header: Vec<&str> = lines
        .next()
        .ok_or("empty")?
        .1
        .split(',')
        .map(str::trim)
        .collect();
    let names_ok = header.len() > 1
        && header[0] == "t"
        && header[1..]
            .iter()
            .enumerate()
            .all(|(j, h)| *h == format!("w{j}"));
    if !names_ok {
        return Err("its first line is not the header t, w0, w1, …".into());
    }
    let (line, last) = lines.last().ok_or("a header and no rows")?;
    let row: Result<Vec<f64>, _> = last.split(',').map(|f| f.trim().parse::<f64>()).collect();
    match row {
        Ok(row) if row.len() == header.len() && row.iter().all(|v| v.is_finite()) => {
            Ok(row[1..].to_vec())
        }
        _ => Err(format!(
            "line {line}, its last row, is not {} finite numbers",
            header.len()
        )),
    }
}

/// The settings both plants share.
pub fn plant_config(s: &Scenario, model: &Model) -> PlantConfig {
    PlantConfig {
        control_period: s.timing.control_period,
        torque_limit: model.effort_limits(),
        surface: s.surface.surface(),
        q0: start_pose(s, model).to_vec(),
        qd0: s
            .robot
            .qd0
            .clone()
            .unwrap_or_else(|| vec![0.0; model.dof()]),
        joint_friction: if s.actuator.joint_friction > 0.0 {
            vec![s.actuator.joint_friction; model.dof()]
        } else {
            Vec::new()
        },
        link_collisions: s.robot.link_collisions,
    }
}

/// The integration step the plant of `kind` takes for the scenario's arm:
/// the set substeps (solver iterations on Rapier), or the count chosen from
/// the arm's modes at its start pose (see [`crate::plant::stability`]).
pub fn plant_step(s: &Scenario, kind: PlantKind, model: &Model) -> Result<StepChoice, SetupError> {
    let cfg = plant_config(s, model);
    Ok(match kind {
        PlantKind::Analytic => s.analytic.step_choice(model, &cfg)?,
        PlantKind::Rapier => s.rapier.step_choice(model, &cfg)?,
    })
}

/// Build the plant of the given kind, wrapped in the sensor and actuator
/// imperfections when any is on (an ideal run is the bare plant).
pub fn build_plant(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
) -> Result<Box<dyn Plant + Send>, SetupError> {
    build_plant_stepped(s, kind, model, None)
}

/// [`build_plant`] taking `step` ([`plant_step`]'s choice) where given
/// instead of choosing it again.
fn build_plant_stepped(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    step: Option<&StepChoice>,
) -> Result<Box<dyn Plant + Send>, SetupError> {
    let cfg = plant_config(s, model);
    let plant: Box<dyn Plant + Send> = match kind {
        PlantKind::Analytic => {
            let acfg = AnalyticConfig {
                substeps: step.map_or(s.analytic.substeps, |c| Some(c.substeps)),
                ..s.analytic
            };
            Box::new(AnalyticPlant::new(model.clone(), cfg, acfg)?)
        }
        PlantKind::Rapier => {
            let rcfg = RapierConfig {
                solver_iterations: step.map_or(s.rapier.solver_iterations, |c| {
                    Some(c.substeps / s.rapier.substeps)
                }),
                ..s.rapier
            };
            Box::new(RapierPlant::new(model.clone(), cfg, rcfg)?)
        }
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
                critic_config(s, model)?,
                s.controller.lambda,
                dt,
                s.output.weight_log_every,
            )?
            .with_gravity_feedforward(crate::model::gravity_acts(model)),
        ),
    };
    if s.controller.target == TargetKind::Hold {
        return Ok(TaskController::Hold(Box::new(HoldPose::new(
            start_pose(s, model).to_vec(),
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
    // orientation held), from the plant's start. A solved start is that
    // pose already (inside the limits): used as it is, not solved a second
    // time by another solver (the planar one ignores the limits).
    let frame = task_frame(s);
    let (cd0, _) = s.reference.at(0.0);
    let pd0 = frame.point(cd0);
    let held = held_orientation(s, model, &frame);
    let solved = s.robot.q0.is_none().then(|| model.q0.clone());
    let (clik, orientation) = if space.planar {
        let q_r0 = match solved {
            Some(q) => q,
            None => inverse_kinematics(model, [pd0.x, pd0.y], start_pose(s, model))?,
        };
        (Clik::new(model.clone(), s.clik, dt, q_r0)?, None)
    } else {
        let task = TaskSpace::Spatial {
            orientation: held.is_some(),
        };
        let q_r0 = match solved {
            Some(q) => q,
            None => inverse_kinematics_pose(model, task, pd0.into(), held, start_pose(s, model))?,
        };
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
            q0_solved: s.robot.q0.is_none().then(|| model.q0.clone()),
            surface_x0: task_frame(s).coords(&Vector3::from(
                s.surface
                    .surface()
                    .map_or([s.surface.x0, 0.0, 0.0], |f| f.point),
            ))[0],
            surface_normal: s.surface.surface().map_or([1.0, 0.0, 0.0], |f| f.normal),
            task_origin: s.reference.origin,
            surface_stiffness: s.surface.stiffness,
            reference_start: (s.controller.target != TargetKind::Hold)
                .then_some((s.reference.x_start, s.reference.u_d)),
            q_e1: s.admittance.q_e1,
            r_e: s.admittance.force_weight(s.surface.stiffness),
            ke: k,
            ke_opt,
            k1_steady: k1,
            surface: s.surface.enabled,
            hold: s.controller.target == TargetKind::Hold
                && s.controller.kind != ControllerKind::OpenLoop,
            body_names: body_names(model),
            verdict: s.verdict,
            plant_step: plant_step(s, kind, model)?,
        };
        // The plant takes the step the summary reports, not a second solve.
        let plant = build_plant_stepped(s, kind, model, Some(&summary.plant_step))?;
        Ok(Setup {
            model: model.clone(),
            plant,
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
