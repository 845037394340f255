//! The Rapier plant: the arm as a reduced-coordinate multibody in Rapier
//! (`rapier3d-f64` 0.36.1), pressing on a real plate whose contact force is
//! read from the contact solver (a force sensor), not computed from law (48).
//!
//! Scene:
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
//!   body `i` and `−τ_i z_i` to its parent (when the parent is dynamic). The
//!   pair does no work on any other joint, so it is exactly the generalized
//!   force `τ_i` on joint `i`.
//! - Colliders: only the end-effector ball (radius `r` =
//!   `model.ee.sphere_radius`, centred on the end-effector point, density 0 so
//!   it leaves the arm's inertia alone) and the plate, in collision groups that
//!   see only each other. No friction, no restitution: law (48) has no
//!   tangential force and no bounce.
//! - The surface ([`Surface`]): a box plate, 0.02 m thick, spanning y ∈ [−1.5,
//!   1.5] m and z ∈ [−0.2, 0.2] m, whose +x face rests at `x0 − r`, so contact
//!   begins when the end-effector point reaches `x0`, as in the law. The plate
//!   (mass [`RapierConfig::plate_mass`]) slides on a prismatic multibody joint
//!   along x to a fixed ground body; a [`MotorModel::ForceBased`] position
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
//! plant is first order in it (1.5e−3 rad at 1 ms, 3.7e−4 rad at 0.25 ms over
//! 2 s of a ±5 N·m profile, `tests/rapier_plant.rs`). The collision detection
//! and the contact points are refreshed once per Rapier step. Contact recycling
//! (reusing last step's contact points while the pair moves less than 5 cm)
//! and CCD are turned off: with one contact pair they buy nothing, and
//! recycled contact points would be stale by up to that drift.
//!
//! Deterministic: the crate is built without Rapier's `parallel` feature, so
//! the same inputs give bit-identical outputs.

use super::{Actuator, Observation, Plant, PlantConfig, PlantError, Surface};
use crate::model::Model;
use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode, JointAxesMask,
    JointAxis, MassProperties, MotorModel, Multibody, MultibodyIndex, PhysicsWorld,
    RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_f64::{dynamics::GenericJointBuilder, math::Pose, math::Rotation, math::Vector};
use std::sync::Arc;

/// Settings of the Rapier plant beyond [`PlantConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RapierConfig {
    /// Physics steps per control period, ≥ 1 (default 1).
    pub substeps: usize,
    /// Rapier solver iterations per physics step, ≥ 1 (default 4). In Rapier
    /// 0.36 each iteration is a solver substep (see the module doc).
    pub solver_iterations: usize,
    /// Mass of the surface plate, kg, > 0 (default 1e−4). Law (48) is the
    /// massless limit: when the end effector arrives at speed `v` the plate
    /// must be set moving, an impulse `m v` that the sensor reads as a spike
    /// `m v / dt`. At 0.01 kg and the paper's 0.018 m/s that spike (0.18 N,
    /// 17× the steady contact force) made the modifier (16) throw the arm
    /// off the surface; at 1e−4 kg the paper scenario matches the analytic
    /// plant (measured: see the README).
    pub plate_mass: f64,
    /// Natural frequency of Rapier's soft contact between the ball and the
    /// plate, Hz, > 0 (default 10 000; Rapier's own default is 30). The
    /// contact acts as a spring of stiffness `m (2π f)²`, where `m` ≈
    /// `plate_mass` is the pair's effective mass, in series with the plate's
    /// `G_E`: at 30 Hz and 0.01 kg it is only 355 N/m and the ball sinks
    /// 2.8 mm per newton into the plate (the sensed force then reads 36 %
    /// below `G_E·depth` at `G_E` = 200 N/m). The default keeps
    /// `m (2π f)²` ≈ 3.9e5 N/m with the default 1e−4 kg plate: 2.5 µm per
    /// newton.
    pub contact_frequency: f64,
}

impl Default for RapierConfig {
    fn default() -> Self {
        Self {
            substeps: 1,
            solver_iterations: 4,
            plate_mass: 1e-4,
            contact_frequency: 10000.0,
        }
    }
}

/// Plate thickness along x, m.
const PLATE_THICKNESS: f64 = 0.02;
/// Plate half-extents along y and z, m.
const PLATE_HALF_Y: f64 = 1.5;
const PLATE_HALF_Z: f64 = 0.2;
/// Collision group of the end-effector ball and of the plate.
const EE_GROUP: Group = Group::GROUP_1;
const PLATE_GROUP: Group = Group::GROUP_2;

/// The plate, when the scene has a surface.
struct Plate {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    /// x of the plate's +x face at rest, m (= `x0 − r`).
    face_rest: f64,
    /// Rest x of the plate body's origin (its centre), m.
    centre_rest: f64,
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
/// micrometres) none were seen while pressing, holding, pushing in or
/// hitting the plate at up to 0.5 m/s (`tests/rapier_plant.rs`), and the only
/// one seen was a true release (a free plate, `G_E = C_E = 0`, flying off
/// after an impact). So the sensor reports the solver's impulse as is — the
/// force the simulated arm actually felt — with no hold or filter, and
/// [`RapierPlant::sensor_dropouts`] counts drop-outs so a run can check.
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
    ee_radius: f64,
    plate: Option<Plate>,
    /// Physics step length, s.
    dt: f64,
    substeps: usize,
    /// Applied torque (after saturation), n.
    tau: Vec<f64>,
    /// Net torque per body this step, world frame, n (scratch).
    body_torque: Vec<Vector>,
    /// Impulse on the end effector in the last physics step, N·s.
    last_impulse: Vector,
    /// Force-sensor drop-outs counted so far (see [`RapierPlant`]).
    dropouts: u64,
    obs: Observation,
    steps: u64,
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

fn to_iso(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::new_unchecked(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Mass properties from a mass, a body-frame COM and the inertia tensor about
/// it; diagonal tensors are passed exactly, others diagonalised by Rapier.
fn mass_properties(mass: f64, com: &Vector3<f64>, inertia: &Matrix3<f64>) -> MassProperties {
    let c = to_vec(com);
    let off = inertia[(0, 1)] != 0.0
        || inertia[(0, 2)] != 0.0
        || inertia[(1, 2)] != 0.0
        || inertia[(1, 0)] != 0.0
        || inertia[(2, 0)] != 0.0
        || inertia[(2, 1)] != 0.0;
    if off {
        let m = rapier3d_f64::math::Matrix::from_cols(
            Vector::new(inertia[(0, 0)], inertia[(1, 0)], inertia[(2, 0)]),
            Vector::new(inertia[(0, 1)], inertia[(1, 1)], inertia[(2, 1)]),
            Vector::new(inertia[(0, 2)], inertia[(1, 2)], inertia[(2, 2)]),
        );
        MassProperties::with_inertia_matrix(c, mass, m)
    } else {
        MassProperties::new(
            c,
            mass,
            Vector::new(inertia[(0, 0)], inertia[(1, 1)], inertia[(2, 2)]),
        )
    }
}

impl RapierPlant {
    /// Build the scene at `cfg.q0, cfg.qd0`, t = 0.
    ///
    /// Errors: [`PlantError::BadConfig`] for out-of-range settings, or when
    /// `cfg.surface` is set and the model has no end-effector sphere (the
    /// contact needs its radius).
    pub fn new(
        model: Arc<Model>,
        cfg: PlantConfig,
        rcfg: RapierConfig,
    ) -> Result<Self, PlantError> {
        let n = model.dof();
        cfg.validate(n)?;
        let bad = |key, value: String, expected: &str| {
            Err(PlantError::BadConfig {
                key,
                value,
                expected: expected.to_string(),
            })
        };
        if rcfg.substeps == 0 {
            return bad("rapier.substeps", "0".into(), "at least 1");
        }
        if rcfg.solver_iterations == 0 {
            return bad("rapier.solver_iterations", "0".into(), "at least 1");
        }
        if !(rcfg.plate_mass.is_finite() && rcfg.plate_mass > 0.0) {
            return bad(
                "rapier.plate_mass",
                rcfg.plate_mass.to_string(),
                "a positive mass, kg",
            );
        }
        if !(rcfg.contact_frequency.is_finite() && rcfg.contact_frequency > 0.0) {
            return bad(
                "rapier.contact_frequency",
                rcfg.contact_frequency.to_string(),
                "a positive frequency, Hz",
            );
        }
        let ee_radius =
            match (model.ee.sphere_radius, &cfg.surface) {
                (Some(r), _) if r.is_finite() && r > 0.0 => r,
                (_, Some(_)) => return bad(
                    "surface",
                    format!(
                        "{:?} with end-effector sphere radius {:?}",
                        cfg.surface, model.ee.sphere_radius
                    ),
                    "a model whose end-effector link has a sphere (its radius sets the contact)",
                ),
                // No surface: the ball touches nothing, any small radius will do.
                _ => 0.01,
            };

        let dt = cfg.control_period / rcfg.substeps as f64;
        let mut world = PhysicsWorld::new();
        world.gravity = to_vec(&model.gravity);
        let p = &mut world.integration_parameters;
        p.dt = dt;
        p.num_solver_iterations = rcfg.solver_iterations;
        p.contact_recycling = false;
        p.max_ccd_substeps = 0;
        p.contact_softness.natural_frequency = rcfg.contact_frequency;

        // The arm: fixed root, one dynamic body per joint.
        let root = world.bodies.insert(RigidBodyBuilder::fixed());
        let mut bodies = Vec::with_capacity(n);
        let mut parent_body = root;
        let mut parent_pose = Isometry3::identity();
        for (i, joint) in model.joints.iter().enumerate() {
            let frame = parent_pose * joint.origin;
            let pose = frame * UnitQuaternion::from_axis_angle(&joint.axis, cfg.q0[i]);
            let inertia = &joint.inertia;
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&pose))
                    .additional_mass_properties(mass_properties(
                        inertia.mass,
                        &inertia.com,
                        &inertia.inertia,
                    ))
                    .can_sleep(false),
            );
            // Rapier's revolute joint turns about the joint frames' local x:
            // rotate x onto the URDF axis in both frames, so the child frame
            // is the joint frame rotated by q about `joint.axis`.
            let a = Rotation::from_rotation_arc(Vector::X, to_vec(&joint.axis));
            let data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(to_pose(&joint.origin) * Pose::from_rotation(a))
                .local_frame2(Pose::from_rotation(a))
                .contacts_enabled(false)
                .build();
            if world
                .multibody_joints
                .insert(parent_body, body, data, true)
                .is_none()
            {
                return bad(
                    "model",
                    model.name.clone(),
                    "a serial chain Rapier accepts as a multibody",
                );
            }
            bodies.push(body);
            parent_body = body;
            parent_pose = pose;
        }
        let arm = world
            .multibody_joints
            .rigid_body_link(bodies[0])
            .expect("the first joint's body is in the arm multibody")
            .multibody;
        let links: Vec<usize> = bodies
            .iter()
            .map(|b| {
                world
                    .multibody_joints
                    .rigid_body_link(*b)
                    .expect("arm link")
                    .id
            })
            .collect();

        // The end-effector ball: density 0, sees only the plate.
        let ee_collider = world.colliders.insert_with_parent(
            ColliderBuilder::ball(ee_radius)
                .translation(to_vec(&model.ee.offset))
                .density(0.0)
                .friction(0.0)
                .restitution(0.0)
                .collision_groups(InteractionGroups::new(
                    EE_GROUP,
                    PLATE_GROUP,
                    InteractionTestMode::And,
                ))
                .solver_groups(InteractionGroups::new(
                    EE_GROUP,
                    PLATE_GROUP,
                    InteractionTestMode::And,
                )),
            bodies[model.ee.body],
            &mut world.bodies,
        );

        let plate = cfg
            .surface
            .as_ref()
            .map(|s| Self::build_plate(&mut world, s, ee_radius, rcfg.plate_mass));

        // Collapse the free roots into fixed ones (their DoFs go away), then
        // set the damping, q0 and q̇0 and place the bodies.
        let mut plate_mb = None;
        if let Some(pl) = &plate {
            plate_mb = world
                .multibody_joints
                .rigid_body_link(pl.body)
                .map(|l| l.multibody);
        }
        for mb_index in std::iter::once(arm).chain(plate_mb) {
            let mb = world
                .multibody_joints
                .get_multibody_mut(mb_index)
                .expect("multibody");
            mb.forward_kinematics(&world.bodies, true);
            mb.damping_mut().fill(0.0);
        }
        {
            let mb = world
                .multibody_joints
                .get_multibody_mut(arm)
                .expect("arm multibody");
            if mb.ndofs() != n {
                return bad(
                    "model",
                    format!("{} DoFs in Rapier", mb.ndofs()),
                    &format!("{n} revolute DoFs"),
                );
            }
            let mut disp = vec![0.0; n];
            for (i, &l) in links.iter().enumerate() {
                let a = mb.link(l).expect("arm link").assembly_id();
                disp[a] = cfg.q0[i];
                mb.damping_mut()[a] = cfg.joint_damping(&model, i);
                mb.generalized_velocity_mut()[a] = cfg.qd0[i];
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }
        if let Some(mb_index) = plate_mb {
            let mb = world
                .multibody_joints
                .get_multibody_mut(mb_index)
                .expect("plate multibody");
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }

        let mut plant = Self {
            actuator: Actuator {
                limit: cfg.torque_limit.clone(),
            },
            world,
            arm,
            bodies,
            links,
            ee_collider,
            ee_radius,
            plate,
            dt,
            substeps: rcfg.substeps,
            tau: vec![0.0; n],
            body_torque: vec![Vector::ZERO; n],
            last_impulse: Vector::ZERO,
            dropouts: 0,
            obs: Observation::zeros(n),
            steps: 0,
            model,
            cfg,
        };
        plant.set_initial_body_velocities();
        plant.update_observation(Vector::ZERO, false);
        Ok(plant)
    }

    fn build_plate(world: &mut PhysicsWorld, s: &Surface, r: f64, mass: f64) -> Plate {
        let face_rest = s.x0 - r;
        let centre_rest = face_rest - 0.5 * PLATE_THICKNESS;
        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let (hx, hy, hz) = (0.5 * PLATE_THICKNESS, PLATE_HALF_Y, PLATE_HALF_Z);
        let box_inertia = Vector::new(
            mass / 3.0 * (hy * hy + hz * hz),
            mass / 3.0 * (hx * hx + hz * hz),
            mass / 3.0 * (hx * hx + hy * hy),
        );
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(centre_rest, 0.0, 0.0))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, mass, box_inertia))
                .can_sleep(false),
        );
        let mut joint = GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
            .local_frame1(Pose::from_translation(Vector::new(centre_rest, 0.0, 0.0)))
            .local_frame2(Pose::IDENTITY)
            .contacts_enabled(false);
        if s.stiffness > 0.0 || s.damping > 0.0 {
            joint = joint
                .motor_model(JointAxis::LinX, MotorModel::ForceBased)
                .motor_position(JointAxis::LinX, 0.0, s.stiffness, s.damping);
        }
        world
            .multibody_joints
            .insert(ground, body, joint.build(), true)
            .expect("plate joint");
        let collider = world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(hx, hy, hz)
                .density(0.0)
                .friction(0.0)
                .restitution(0.0)
                .collision_groups(InteractionGroups::new(
                    PLATE_GROUP,
                    EE_GROUP,
                    InteractionTestMode::And,
                ))
                .solver_groups(InteractionGroups::new(
                    PLATE_GROUP,
                    EE_GROUP,
                    InteractionTestMode::And,
                )),
            body,
            &mut world.bodies,
        );
        Plate {
            body,
            collider,
            face_rest,
            centre_rest,
        }
    }

    /// Give the arm bodies the velocities of `q̇0` (Rapier only derives them
    /// from the generalized velocities inside a step), from the multibody's
    /// own body Jacobians.
    fn set_initial_body_velocities(&mut self) {
        let mb = &self.world.multibody_joints[self.arm];
        let qd = mb.generalized_velocity();
        for (i, &l) in self.links.iter().enumerate() {
            let jac = mb.body_jacobian(l);
            let v = jac * qd;
            let vels = rapier3d_f64::dynamics::RigidBodyVelocity::new(
                Vector::new(v[0], v[1], v[2]),
                Vector::new(v[3], v[4], v[5]),
            );
            self.world.bodies[self.bodies[i]].set_vels(vels, false);
        }
    }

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

    /// Physics step length `control_period / substeps`, s.
    pub fn physics_dt(&self) -> f64 {
        self.dt
    }

    /// x of the plate's +x face now, m; `None` with no surface.
    fn plate_face(&self) -> Option<f64> {
        self.plate.as_ref().map(|pl| {
            let x = self.world.bodies[pl.body].translation().x;
            pl.face_rest + (x - pl.centre_rest)
        })
    }

    fn ee_point(&self) -> Vector {
        let rb = &self.world.bodies[self.bodies[self.model.ee.body]];
        rb.position().transform_point(to_vec(&self.model.ee.offset))
    }

    /// Set each body's user torque for the coming physics step.
    fn apply_joint_torques(&mut self) {
        for t in self.body_torque.iter_mut() {
            *t = Vector::ZERO;
        }
        for (i, joint) in self.model.joints.iter().enumerate() {
            // Body i is joint i's frame rotated about its own axis, so its
            // rotation maps the axis to the world axis.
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
            rb.reset_torques(false);
            rb.add_torque(self.body_torque[i], false);
        }
    }

    /// Impulse the contact solver applied to the end effector in the last
    /// physics step, N·s, world frame.
    fn contact_impulse(&self) -> Vector {
        let Some(pl) = &self.plate else {
            return Vector::ZERO;
        };
        match self
            .world
            .narrow_phase
            .contact_pair(self.ee_collider, pl.collider)
        {
            // `total_impulse` is the impulse on the pair's second collider.
            Some(pair) if pair.collider2 == self.ee_collider => pair.total_impulse(),
            Some(pair) => -pair.total_impulse(),
            None => Vector::ZERO,
        }
    }

    fn diverged(&self, signal: String) -> PlantError {
        PlantError::Diverged {
            signal,
            t: self.obs.t,
        }
    }

    fn update_observation(&mut self, force: Vector, contact: bool) {
        let mb = &self.world.multibody_joints[self.arm];
        let qd = mb.generalized_velocity();
        for (i, &l) in self.links.iter().enumerate() {
            let link = mb.link(l).expect("arm link");
            // The revolute DoF is the joint frame's angular x coordinate.
            self.obs.q[i] = link.joint().coords()[3];
            self.obs.qd[i] = qd[link.assembly_id()];
        }
        // End-effector velocity from the multibody's body Jacobian (computed
        // by Rapier at the final pose of the step) times its final
        // generalized velocity: in Rapier 0.36 `RigidBody::vels` of a
        // multibody link is not refreshed after the last solver substep, so
        // it lags `q̇` (by ~1e-3 m/s here).
        let p = self.ee_point();
        let link = self.links[self.model.ee.body];
        let jac = mb.body_jacobian(link);
        let mut lin = Vector::ZERO;
        let mut ang = Vector::ZERO;
        for (j, &w) in qd.iter().enumerate() {
            lin += Vector::new(jac[(0, j)], jac[(1, j)], jac[(2, j)]) * w;
            ang += Vector::new(jac[(3, j)], jac[(4, j)], jac[(5, j)]) * w;
        }
        let rb = &self.world.bodies[self.bodies[self.model.ee.body]];
        let com = rb.position().transform_point(rb.local_center_of_mass());
        self.obs.t = self.steps as f64 * self.cfg.control_period;
        self.obs.ee_position = to_na(p);
        self.obs.ee_velocity = to_na(lin + ang.cross(p - com));
        self.obs.force = to_na(force);
        self.obs.contact = contact;
        self.obs.surface_x = match self.plate_face() {
            Some(face) => face + self.ee_radius,
            None => f64::INFINITY,
        };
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
        for _ in 0..self.substeps {
            self.apply_joint_torques();
            self.world.step();
            if !self.world.quarantine().is_empty() {
                return Err(
                    self.diverged("Rapier quarantined a body whose state became non-finite".into())
                );
            }
            let imp = self.contact_impulse();
            if !imp.is_finite() {
                return Err(self.diverged("contact impulse is not finite".into()));
            }
            if imp == Vector::ZERO && self.last_impulse != Vector::ZERO {
                let overlap = self
                    .plate_face()
                    .is_some_and(|face| self.ee_point().x - face < self.ee_radius);
                self.dropouts += overlap as u64;
            }
            self.last_impulse = imp;
            impulse_sum += imp;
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
