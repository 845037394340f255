//! The Rapier plant: the arm as a reduced-coordinate multibody in Rapier
//! (`rapier3d-f64` 0.36.1), pressing on a real plate whose contact force is
//! read from the contact solver (a force sensor), not computed from law (48).
//!
//! Scene (built in `build.rs`):
//! - A fixed rigid body for the URDF root link (the world frame), and one
//!   dynamic rigid body per [`Joint`](crate::model::Joint) with the joint's
//!   mass, centre of mass and full inertia tensor. They form one
//!   [`Multibody`] of revolute joints: parent anchor = `joint.origin`, child
//!   anchor = identity, so at `q` every body pose equals
//!   [`forward_kinematics`](crate::model::forward_kinematics)'s `body_pose`.
//!   Rapier's default joint damping (0.1 per angular DoF) is replaced by the
//!   URDF `<dynamics damping>` (0 when absent): Rapier's multibody damping is a
//!   generalized force `−d q̇` in N·m·s/rad, the analytic plant's units, made
//!   implicit in the step.
//! - Joint torques: Rapier has no generalized-force input, so each physics
//!   step applies, for joint `i`, the torque `τ_i z_i` (world axis `z_i`) to
//!   body `i` and `−τ_i z_i` to its parent (when the parent is dynamic); for
//!   a prismatic joint the force `τ_i z_i` (N) on body `i` and `−τ_i z_i` on
//!   its parent, both at body `i`'s origin. Each pair does no work on any
//!   other joint, so it is exactly the generalized force `τ_i` on joint `i`.
//! - Colliders: only the end-effector ball (radius `r` =
//!   `model.ee.sphere_radius`, centred on the end-effector point, density 0 so
//!   it leaves the arm's inertia alone) and the plate, in collision groups that
//!   see only each other. No friction, no restitution: law (48) has no
//!   tangential force and no bounce.
//! - The surface ([`Surface`](super::Surface)): a box plate, 0.02 m thick, spanning y ∈ [−1.5,
//!   1.5] m and z ∈ [−0.2, 0.2] m, whose +x face rests at `x0 − r`, so contact
//!   begins when the end-effector point reaches `x0`, as in the law. The plate
//!   (mass [`RapierConfig::plate_mass`]) slides on a prismatic multibody joint
//!   along x to a fixed ground body; a `MotorModel::ForceBased` position
//!   motor with stiffness `G_E` (N/m) and damping `C_E` (N·s/m) holds it at its
//!   rest position (the default `AccelerationBased` model would scale both by
//!   the plate's mass). The plate never sleeps (a sleeping plate is walked
//!   through). With `G_E = C_E = 0` the plate has no motor at all (it is then
//!   only its own mass).
//!
//! Physics: [`RapierConfig::substeps`] Rapier steps of
//! `control_period / substeps` per control period. In Rapier 0.36
//! `IntegrationParameters::num_solver_iterations`
//! ([`RapierConfig::solver_iterations`]) is not a count of Gauss–Seidel
//! sweeps but of *substeps* of its soft-constraint (TGS) solver: each one
//! recomputes the multibody's mass matrix and free accelerations, solves the
//! contact and joint constraints, integrates velocities and positions
//! (semi-implicit Euler), then runs one unbiased relaxation sweep. So the arm's
//! integration step is `control_period / (substeps · solver_iterations)`, and
//! only that product matters: the joint-angle error against the analytic RK4
//! plant is first order in it (`tests/it/rapier_plant.rs` bounds it). The
//! collision detection and the contact points are refreshed once per Rapier
//! step. Contact recycling (reusing last step's contact points while the pair
//! moves less than 5 cm) and CCD are turned off: with one contact pair they
//! buy nothing, and recycled contact points would be stale by up to that
//! drift.
//!
//! The force sensor (`sensor.rs`) is described on [`RapierPlant`].
//!
//! Deterministic: the crate is built without Rapier's `parallel` feature, so
//! the same inputs give bit-identical outputs.

mod build;
mod convert;
mod sensor;

use super::stability::{self, StepChoice, MAX_SUBSTEPS};
use super::{Actuator, Observation, Plant, PlantConfig, PlantError};
use crate::config::{check, check_count, InvalidSetting};
use crate::model::Model;
use convert::{to_iso, to_vec};
use nalgebra::Isometry3;
use rapier3d_f64::math::Vector;
use rapier3d_f64::prelude::{
    ColliderHandle, Group, Multibody, MultibodyIndex, PhysicsWorld, RigidBodyHandle,
};
use std::sync::Arc;

/// Settings of the Rapier plant beyond [`PlantConfig`]; also the scenario's
/// `[rapier]` section.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct RapierConfig {
    /// Physics (Rapier) steps per control period. Integer in 1..=10000,
    /// default 1.
    pub substeps: usize,
    /// Rapier solver iterations per physics step, an integer in 1..=1000.
    /// In Rapier 0.36 each iteration is a solver substep, so the arm's
    /// integration step is `control_period / (substeps ·
    /// solver_iterations)` (see the module doc). Omitted (the default): the
    /// fewest that keep that step within 0.5 ms (1 at the default 0.5 ms
    /// control period and 2 at 1 ms: a 1 ms step loses the surface's
    /// damping term) and within half the longest step its semi-implicit
    /// Euler keeps stable on the arm's gravity modes at the start pose,
    /// `2 / ω_g` (see [`crate::plant::stability`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver_iterations: Option<usize>,
    /// Mass of the surface plate, kg. > 0, default 1e−4.
    ///
    /// Law (48) is the massless limit: arriving at speed `v`, the end
    /// effector must set the plate moving, an impulse `m v` that the sensor
    /// reads as a spike `m v / dt` (0.18 N for 0.01 kg at the paper's
    /// 0.018 m/s and 1 ms, many times the steady contact force, enough to make
    /// the modifier (16) throw the arm off the surface). A light plate keeps
    /// the spike small.
    pub plate_mass: f64,
    /// Natural frequency of Rapier's soft contact between the ball and the
    /// plate, Hz. > 0, default 10 000 (Rapier's own default is 30).
    ///
    /// The contact acts as a spring of stiffness `m (2π f)²`, where `m` ≈
    /// `plate_mass` is the pair's effective mass, in series with the plate's
    /// `G_E`: at 30 Hz and 0.01 kg it is only 355 N/m, so the ball sinks
    /// 2.8 mm per newton into the plate and the sensed force falls short of
    /// `G_E·depth`. The default gives `m (2π f)²` ≈ 3.9e5 N/m with the
    /// default plate: 2.5 µm per newton.
    pub contact_frequency: f64,
}

impl Default for RapierConfig {
    fn default() -> Self {
        Self {
            substeps: 1,
            solver_iterations: None,
            plate_mass: 1e-4,
            contact_frequency: 10000.0,
        }
    }
}

/// The longest solver substep `control_period / (substeps ·
/// solver_iterations)` that an omitted `solver_iterations` allows, s.
pub const MAX_SOLVER_STEP: f64 = 0.5e-3;

impl RapierConfig {
    /// The solver iterations a physics step takes at `control_period`:
    /// `solver_iterations` when given, else the fewest (at least 1) that keep
    /// the solver substep within [`MAX_SOLVER_STEP`].
    pub fn iterations(&self, control_period: f64) -> usize {
        self.iterations_within(control_period, MAX_SOLVER_STEP)
    }

    /// [`iterations`](Self::iterations) with the solver substep kept within
    /// `max_step` (s) instead.
    fn iterations_within(&self, control_period: f64, max_step: f64) -> usize {
        self.solver_iterations.unwrap_or_else(|| {
            let step = control_period / self.substeps as f64;
            // A hair of slack so that 1 ms / 0.5 ms counts as 2, not 3.
            let k = ((step / max_step) * (1.0 - 1e-12)).ceil().max(1.0);
            if k < (MAX_SUBSTEPS / self.substeps) as f64 {
                k as usize
            } else {
                usize::MAX
            }
        })
    }

    /// The integration step this plant takes for `model` under `cfg`
    /// ([`StepChoice::substeps`] counts `substeps · solver_iterations`).
    /// Rapier's damping, joint motors and contact are implicit in its
    /// step; what it integrates explicitly is gravity, a symplectic Euler
    /// step stable while `h ω_g < 2`.
    ///
    /// Errors: [`PlantError::Unstable`] when no iteration count keeps it
    /// within half of that.
    pub fn step_choice(&self, model: &Model, cfg: &PlantConfig) -> Result<StepChoice, PlantError> {
        let modes = stability::modes(model, cfg, &cfg.q0);
        let h_max = 2.0 / modes.gravity_frequency;
        let cap = MAX_SOLVER_STEP.min(stability::STEP_MARGIN * h_max);
        let iterations = self.iterations_within(cfg.control_period, cap);
        if iterations == usize::MAX {
            return StepChoice::new(
                "rapier.solver_iterations",
                None,
                cfg.control_period,
                h_max,
                &modes,
            );
        }
        let mut choice = StepChoice::new(
            "rapier.solver_iterations",
            Some(self.substeps * iterations),
            cfg.control_period,
            h_max,
            &modes,
        )?;
        choice.automatic = self.solver_iterations.is_none();
        Ok(choice)
    }

    /// Check every field against its range (see the field docs); the error's
    /// key is the bare field name.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_count("substeps", self.substeps, 1, 10_000)?;
        if let Some(n) = self.solver_iterations {
            check_count("solver_iterations", n, 1, 1_000)?;
        }
        check("plate_mass", self.plate_mass, |v| v > 0.0, "> 0 kg")?;
        check(
            "contact_frequency",
            self.contact_frequency,
            |v| v > 0.0,
            "> 0 Hz",
        )
    }
}

/// Collision group of the end-effector ball.
const EE_GROUP: Group = Group::GROUP_1;
/// Collision group of the plate.
const PLATE_GROUP: Group = Group::GROUP_2;
/// Collision group of the links' own shapes (`robot.link_collisions`).
const LINK_GROUP: Group = Group::GROUP_3;

/// The plate, when the scene has a surface.
struct Plate {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    /// The surface normal, unit, world frame.
    normal: Vector,
    /// Offset along the normal of the plate's face at rest, m (the
    /// surface's less `r`; `x0 − r` for the paper's wall).
    face_rest: f64,
    /// Rest position of the plate body's origin (its centre), world, m.
    centre_rest: Vector,
}

/// The arm as a Rapier multibody pressing on a real plate. See the module doc.
///
/// In: torque command per control period (n, N·m; clamped to `±A`). Out:
/// [`Observation`] with `q, q̇` read from the multibody's generalized
/// coordinates, the end-effector point from the last body's Rapier pose and
/// its velocity from Rapier's body Jacobian and `q̇` (world frame), and the
/// force sensor below.
///
/// Force sensor: the impulse the contact solver applied to the end-effector
/// ball through the (ball, plate) contact pair, `ContactPair::total_impulse`
/// signed so that it is the impulse *on the end effector* (+x when the plate
/// pushes it back), summed over the physics steps of a control period and
/// divided by the control period: the average contact force over the period,
/// N, world frame. `contact` is true when the last physics step of the period
/// applied a nonzero impulse (Rapier's speculative contacts exist up to 2 cm
/// before touching but push only on touch, so "the pair exists" would be
/// wrong). `surface_x` is the plate face's current x plus `r` (its rest value
/// is `x0`); with no surface it is `+∞`, the force 0 and `contact` false.
///
/// Drop-outs: a physics step whose pair reports a zero impulse right after a
/// step that pushed, while the ball still overlaps the plate (its centre is
/// within `r` of the face after the step). With Rapier's default soft contact
/// (30 Hz) a ball can sink millimetres into the light plate and such steps
/// occur; at the default [`RapierConfig::contact_frequency`] (overlaps of
/// micrometres) the tests find none while pressing, holding, pushing in or
/// hitting the plate, only true releases (a free plate, `G_E = C_E = 0`,
/// flying off after an impact). So the sensor reports the solver's impulse as
/// is — the force the simulated arm actually felt — with no hold or filter,
/// and [`RapierPlant::sensor_dropouts`] counts drop-outs so a run can check.
pub struct RapierPlant {
    model: Arc<Model>,
    cfg: PlantConfig,
    actuator: Actuator,
    world: PhysicsWorld,
    arm: MultibodyIndex,
    /// Rigid body of each joint's child link, n.
    bodies: Vec<RigidBodyHandle>,
    /// Multibody link id of each joint's body, n.
    links: Vec<usize>,
    ee_collider: ColliderHandle,
    /// The links' contact shapes with their body index; empty with link
    /// collisions off.
    link_colliders: Vec<(ColliderHandle, usize)>,
    ee_radius: f64,
    /// The tip's own shape, when it touches with one instead of a ball
    /// of radius `ee_radius` ([`TipContact`](crate::plant::tip::TipContact)).
    tip_shape: Option<crate::model::LinkShape>,
    plate: Option<Plate>,
    substeps: usize,
    /// Applied torque (after saturation), n.
    tau: Vec<f64>,
    /// Net torque per body this step, world frame, n (scratch).
    body_torque: Vec<Vector>,
    /// Impulse on the end effector in the last physics step, N·s.
    last_impulse: Vector,
    /// The face's Coulomb friction on the tip applied over the coming
    /// physics step, N (zero without friction).
    friction: Vector,
    /// Force-sensor drop-outs counted so far (see [`RapierPlant`]).
    dropouts: u64,
    obs: Observation,
    steps: u64,
}

impl RapierPlant {
    /// The model this plant simulates.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The arm's Rapier multibody (read-only).
    pub fn multibody(&self) -> &Multibody {
        &self.world.multibody_joints[self.arm]
    }

    /// World pose of each joint's body as Rapier holds it, n.
    pub fn body_poses(&self) -> Vec<Isometry3<f64>> {
        self.bodies
            .iter()
            .map(|b| to_iso(self.world.bodies[*b].position()))
            .collect()
    }

    /// The Rapier world (read-only), for inspection.
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// Force-sensor drop-outs since construction: physics steps whose
    /// contact pair reported a zero impulse right after a step that pushed,
    /// while the ball still overlapped the plate (see [`RapierPlant`]).
    pub fn sensor_dropouts(&self) -> u64 {
        self.dropouts
    }

    /// Set each body's user torque (and force) for the coming physics step.
    fn apply_joint_torques(&mut self) {
        for t in self.body_torque.iter_mut() {
            *t = Vector::ZERO;
        }
        for (i, joint) in self.model.joints.iter().enumerate() {
            if joint.kind.slides() {
                continue;
            }
            // Body i is joint i's frame moved along or about its own axis, so
            // its rotation maps the axis to the world axis.
            let axis = *self.world.bodies[self.bodies[i]].rotation() * to_vec(&joint.axis);
            let t = axis * self.tau[i];
            self.body_torque[i] += t;
            if i > 0 {
                // Serial chain: joint i's parent is body i − 1 (root is fixed).
                self.body_torque[i - 1] -= t;
            }
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let rb = &mut self.world.bodies[*b];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_torque(self.body_torque[i], false);
        }
        // The face's friction, the analytic plant's law: Rapier's own
        // contact friction (a stick–slip constraint) is off, so that the same
        // law acts on both plants. It acts at the tip from the normal force
        // of the last physics step and the tip's last sensed velocity.
        self.friction = match (&self.cfg.surface, &self.plate) {
            (Some(s), Some(pl)) if s.friction > 0.0 => {
                let h = self.cfg.control_period / self.substeps as f64;
                let fn_ = self.last_impulse.dot(pl.normal) / h;
                let f = s.friction_force(fn_, &self.obs.ee_velocity);
                let f = Vector::new(f.x, f.y, f.z);
                let p = self.ee_point();
                self.world.bodies[self.bodies[self.model.ee.body]].add_force_at_point(f, p, false);
                f
            }
            _ => Vector::ZERO,
        };
        // After the resets: a force at a point adds its moment to the torque.
        for (i, joint) in self.model.joints.iter().enumerate() {
            if !joint.kind.slides() {
                continue;
            }
            // A force pair along the axis, on the child and (reversed) on the
            // parent at one point, the child frame's origin: it does work on
            // the slide only, and puts no net force or moment on the chain.
            let rb = &self.world.bodies[self.bodies[i]];
            let f = (*rb.rotation() * to_vec(&joint.axis)) * self.tau[i];
            let point = rb.translation();
            self.world.bodies[self.bodies[i]].add_force_at_point(f, point, false);
            if i > 0 {
                self.world.bodies[self.bodies[i - 1]].add_force_at_point(-f, point, false);
            }
        }
    }

    fn diverged(&self, signal: String) -> PlantError {
        PlantError::Diverged {
            signal,
            t: self.obs.t,
        }
    }
}

impl Plant for RapierPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }
    fn dof(&self) -> usize {
        self.model.dof()
    }
    fn control_period(&self) -> f64 {
        self.cfg.control_period
    }
    fn observation(&self) -> &Observation {
        &self.obs
    }
    fn applied_torque(&self) -> &[f64] {
        &self.tau
    }

    fn step(&mut self, tau_cmd: &[f64]) -> Result<(), PlantError> {
        self.actuator.saturate(tau_cmd, &mut self.tau);
        if let Some(i) = self.tau.iter().position(|t| !t.is_finite()) {
            return Err(self.diverged(format!("joint {i} torque command is {}", self.tau[i])));
        }
        let mut impulse_sum = Vector::ZERO;
        let h = self.cfg.control_period / self.substeps as f64;
        for _ in 0..self.substeps {
            self.apply_joint_torques();
            impulse_sum += self.friction * h;
            self.world.step();
            if !self.world.quarantine().is_empty() {
                return Err(
                    self.diverged("Rapier quarantined a body whose state became non-finite".into())
                );
            }
            impulse_sum += self.sense_contact()?;
        }
        self.steps += 1;
        let force = impulse_sum / self.cfg.control_period;
        let contact = self.last_impulse != Vector::ZERO;
        self.update_observation(force, contact);
        let o = &self.obs;
        if o.q.iter().chain(&o.qd).any(|v| !v.is_finite())
            || !(o
                .ee_position
                .iter()
                .chain(o.ee_velocity.iter())
                .all(|v| v.is_finite()))
            || o.surface_x.is_nan()
        {
            return Err(self.diverged("Rapier plant state is not finite".into()));
        }
        Ok(())
    }
}
