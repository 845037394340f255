//! Building the Rapier scene, step by step: the settings, the contact
//! radius, the physics world and its solver parameters, the arm multibody
//! from the model, the end-effector ball, the plate on its prismatic
//! spring-damper, and the initial state `q0, q̇0`. The order of the steps is
//! the order of insertion into the world, which Rapier's results depend on.

use super::convert::{mass_properties, to_pose, to_vec};
use super::{Plate, RapierConfig, RapierPlant, EE_GROUP, LINK_GROUP, PLATE_GROUP};
use crate::model::{self, Convex, LinkShape, Model};
use crate::plant::tip::TipContact;
use crate::plant::{Actuator, Observation, PlantConfig, PlantError, Surface};
use nalgebra::{Isometry3, UnitQuaternion};
use rapier3d_f64::dynamics::{GenericJointBuilder, RigidBodyVelocity};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode, JointAxesMask,
    JointAxis, MassProperties, MotorModel, MultibodyIndex, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle,
};
use std::sync::Arc;

/// Plate thickness along x, m.
const PLATE_THICKNESS: f64 = 0.02;

/// The arm in the world: its multibody and, per joint, its body and link.
struct Arm {
    index: MultibodyIndex,
    /// Rigid body of each joint's child link, n.
    bodies: Vec<RigidBodyHandle>,
    /// Multibody link id of each joint's body, n.
    links: Vec<usize>,
}

fn bad(key: &'static str, value: String, expected: &str) -> PlantError {
    PlantError::BadConfig {
        key,
        value,
        expected: expected.to_string(),
    }
}

impl RapierPlant {
    /// Build the scene at `cfg.q0, cfg.qd0`, t = 0.
    ///
    /// Errors: [`PlantError::Setting`] for an out-of-range `rcfg` (keys
    /// `rapier.…`), [`PlantError::BadConfig`] for an invalid `cfg`, when
    /// `cfg.surface` is set and the model has no end-effector sphere (the
    /// contact needs its radius), or when Rapier does not accept the chain.
    pub fn new(
        model: Arc<Model>,
        cfg: PlantConfig,
        rcfg: RapierConfig,
    ) -> Result<Self, PlantError> {
        let n = model.dof();
        cfg.validate(n)?;
        rcfg.validate().map_err(|e| e.in_section("rapier"))?;
        let tip = TipContact::of(&model, &cfg)?;
        let ee_radius = tip.reach;
        let iterations = match rcfg.solver_iterations {
            Some(k) => k,
            None => rcfg.step_choice(&model, &cfg)?.substeps / rcfg.substeps,
        };
        let mut world = physics_world(&model, &cfg, &rcfg, iterations);
        let arm = build_arm(&mut world, &model, &cfg.q0)?;
        let ee_collider = match &tip.shape {
            None => attach_ball(&mut world, &model, arm.bodies[model.ee.body], ee_radius),
            Some(shape) => attach_tip_shape(&mut world, shape, arm.bodies[shape.body])?,
        };
        let link_colliders = if cfg.link_collisions {
            attach_link_shapes(&mut world, &model, &arm.bodies)?
        } else {
            Vec::new()
        };
        let plate = cfg
            .surface
            .as_ref()
            .map(|s| build_plate(&mut world, s, ee_radius, rcfg.plate_mass));
        let plate_mb = plate.as_ref().and_then(|pl| {
            world
                .multibody_joints
                .rigid_body_link(pl.body)
                .map(|l| l.multibody)
        });
        collapse_free_roots(&mut world, arm.index, plate_mb);
        set_arm_state(&mut world, &model, &cfg, &arm)?;
        if let Some(mb_index) = plate_mb {
            place_bodies(&mut world, mb_index);
        }

        let mut plant = Self {
            actuator: Actuator {
                limit: cfg.torque_limit.clone(),
            },
            world,
            arm: arm.index,
            bodies: arm.bodies,
            links: arm.links,
            ee_collider,
            link_colliders,
            ee_radius,
            tip_shape: tip.shape,
            plate,
            substeps: rcfg.substeps,
            tau: vec![0.0; n],
            body_torque: vec![Vector::ZERO; n],
            last_impulse: Vector::ZERO,
            friction: Vector::ZERO,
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

    /// Give the arm bodies the velocities of `q̇0` (Rapier only derives them
    /// from the generalized velocities inside a step), from the multibody's
    /// own body Jacobians.
    fn set_initial_body_velocities(&mut self) {
        let mb = &self.world.multibody_joints[self.arm];
        let qd = mb.generalized_velocity();
        for (i, &l) in self.links.iter().enumerate() {
            let jac = mb.body_jacobian(l);
            let v = jac * qd;
            let vels = RigidBodyVelocity::new(
                Vector::new(v[0], v[1], v[2]),
                Vector::new(v[3], v[4], v[5]),
            );
            self.world.bodies[self.bodies[i]].set_vels(vels, false);
        }
    }
}

/// An empty world with the model's gravity and the solver parameters: step
/// `control_period / substeps`, `iterations` solver substeps
/// ([`RapierConfig::step_choice`]), the
/// contact's natural frequency, no contact recycling and no CCD (see the
/// module doc).
fn physics_world(
    model: &Model,
    cfg: &PlantConfig,
    rcfg: &RapierConfig,
    iterations: usize,
) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = to_vec(&model.gravity);
    let p = &mut world.integration_parameters;
    p.dt = cfg.control_period / rcfg.substeps as f64;
    p.num_solver_iterations = iterations;
    p.contact_recycling = false;
    p.max_ccd_substeps = 0;
    p.contact_softness.natural_frequency = rcfg.contact_frequency;
    world
}

/// The arm multibody: a fixed root, then per joint a dynamic body with the
/// joint's inertia at its pose for `q0`, attached to the previous body by a
/// revolute multibody joint, or a prismatic one for a sliding joint.
fn build_arm(world: &mut PhysicsWorld, model: &Model, q0: &[f64]) -> Result<Arm, PlantError> {
    let n = model.dof();
    let root = world.bodies.insert(RigidBodyBuilder::fixed());
    let mut bodies = Vec::with_capacity(n);
    let mut parent_body = root;
    let mut parent_pose = Isometry3::identity();
    for (i, joint) in model.joints.iter().enumerate() {
        let frame = parent_pose * joint.origin;
        let motion = if joint.kind.slides() {
            Isometry3::translation(
                joint.axis.x * q0[i],
                joint.axis.y * q0[i],
                joint.axis.z * q0[i],
            )
        } else {
            Isometry3::from_parts(
                nalgebra::Translation3::identity(),
                UnitQuaternion::from_axis_angle(&joint.axis, q0[i]),
            )
        };
        let pose = frame * motion;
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
        // Rapier's revolute and prismatic joints turn about and slide along
        // the joint frames' local x: rotate x onto the URDF axis in both
        // frames, so the child frame is the joint frame moved by q along or
        // about `joint.axis`.
        let a = Rotation::from_rotation_arc(Vector::X, to_vec(&joint.axis));
        let mask = if joint.kind.slides() {
            JointAxesMask::LOCKED_PRISMATIC_AXES
        } else {
            JointAxesMask::LOCKED_REVOLUTE_AXES
        };
        let data = GenericJointBuilder::new(mask)
            .local_frame1(to_pose(&joint.origin) * Pose::from_rotation(a))
            .local_frame2(Pose::from_rotation(a))
            .contacts_enabled(false)
            .build();
        if world
            .multibody_joints
            .insert(parent_body, body, data, true)
            .is_none()
        {
            return Err(bad(
                "model",
                model.name.clone(),
                "a serial chain Rapier accepts as a multibody",
            ));
        }
        bodies.push(body);
        parent_body = body;
        parent_pose = pose;
    }
    let index = world
        .multibody_joints
        .rigid_body_link(bodies[0])
        .expect("the first joint's body is in the arm multibody")
        .multibody;
    let links = bodies
        .iter()
        .map(|b| {
            world
                .multibody_joints
                .rigid_body_link(*b)
                .expect("arm link")
                .id
        })
        .collect();
    Ok(Arm {
        index,
        bodies,
        links,
    })
}

/// Collision and solver groups in which `own` meets only `other`.
fn only_with(own: Group, other: Group) -> InteractionGroups {
    InteractionGroups::new(own, other, InteractionTestMode::And)
}

/// The end-effector ball on `body`: centred on the end-effector point,
/// density 0 (the arm's inertia is the model's), frictionless, no bounce,
/// meeting only the plate.
fn attach_ball(
    world: &mut PhysicsWorld,
    model: &Model,
    body: RigidBodyHandle,
    radius: f64,
) -> ColliderHandle {
    world.colliders.insert_with_parent(
        meeting_the_plate(
            ColliderBuilder::ball(radius).translation(to_vec(&model.ee.offset)),
            EE_GROUP,
        ),
        body,
        &mut world.bodies,
    )
}

/// The tip's own shape ([`TipContact::shape`]) as the end-effector
/// collider on `body`: density 0, frictionless, no bounce, meeting only the
/// plate.
fn attach_tip_shape(
    world: &mut PhysicsWorld,
    shape: &LinkShape,
    body: RigidBodyHandle,
) -> Result<ColliderHandle, PlantError> {
    let builder = meeting_the_plate(link_collider(shape)?, EE_GROUP);
    Ok(world
        .colliders
        .insert_with_parent(builder, body, &mut world.bodies))
}

/// The links' contact shapes ([`model::link_shapes`]) as colliders on
/// their bodies: density 0, frictionless, no bounce, meeting only the plate.
/// Returns each collider with its body index.
fn attach_link_shapes(
    world: &mut PhysicsWorld,
    model: &Model,
    bodies: &[RigidBodyHandle],
) -> Result<Vec<(ColliderHandle, usize)>, PlantError> {
    let shapes = model::link_shapes(model).map_err(|e| {
        bad(
            "robot.link_collisions",
            "true".into(),
            &format!("collision shapes that can be read ({e})"),
        )
    })?;
    let mut out = Vec::with_capacity(shapes.len());
    for shape in &shapes {
        let builder = meeting_the_plate(link_collider(shape)?, LINK_GROUP);
        let handle =
            world
                .colliders
                .insert_with_parent(builder, bodies[shape.body], &mut world.bodies);
        out.push((handle, shape.body));
    }
    Ok(out)
}

/// A collider of the arm in group `own`: density 0 (the arm's inertia is the
/// model's), frictionless, no bounce, meeting only the plate.
fn meeting_the_plate(builder: ColliderBuilder, own: Group) -> ColliderBuilder {
    builder
        .density(0.0)
        .friction(0.0)
        .restitution(0.0)
        .collision_groups(only_with(own, PLATE_GROUP))
        .solver_groups(only_with(own, PLATE_GROUP))
}

/// One link shape as a collider posed in its body's frame. URDF cylinders
/// run along z, Rapier's along y: they are turned a quarter about x.
fn link_collider(shape: &LinkShape) -> Result<ColliderBuilder, PlantError> {
    let pose = to_pose(&shape.origin);
    Ok(match &shape.shape {
        Convex::Sphere { radius } => ColliderBuilder::ball(*radius).position(pose),
        Convex::Box { half } => ColliderBuilder::cuboid(half.x, half.y, half.z).position(pose),
        Convex::Cylinder {
            radius,
            half_length,
        } => ColliderBuilder::cylinder(*half_length, *radius).position(
            pose * Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2)),
        ),
        Convex::Capsule {
            radius,
            half_length,
        } => ColliderBuilder::capsule_z(*half_length, *radius).position(pose),
        Convex::Hull { points } => {
            let pts: Vec<Vector> = points.iter().map(|p| to_vec(&p.coords)).collect();
            ColliderBuilder::convex_hull(&pts)
                .ok_or_else(|| {
                    bad(
                        "robot.link_collisions",
                        "true".into(),
                        &format!(
                            "link `{}`: a collision mesh with a convex hull (its vertices are \
                             flat or too few)",
                            shape.link
                        ),
                    )
                })?
                .position(pose)
        }
        // A new convex form must be taught to this plant.
        #[allow(unreachable_patterns)]
        other => {
            return Err(bad(
                "robot.link_collisions",
                format!("{other:?}"),
                "a shape the Rapier plant knows",
            ))
        }
    })
}

/// The plate: a box of mass `mass`, `size` across, turned so that its local
/// +x is the surface normal `n` and its y, z the face's tangents, whose +x
/// face rests `r` behind the surface's face
/// (on the plane through `point − r n`), on a prismatic joint along `n` to
/// a fixed ground body, held at rest by a force-based position motor with
/// stiffness `G_E` and damping `C_E` (none when both are 0); weightless,
/// frictionless, no bounce, meeting only the ball (and the links' shapes).
fn build_plate(world: &mut PhysicsWorld, s: &Surface, r: f64, mass: f64) -> Plate {
    let n = to_vec(&s.n());
    let point = Vector::new(s.point[0], s.point[1], s.point[2]);
    // Componentwise, so that the paper's wall (n = x) is placed exactly as
    // `x0 − r − thickness/2`.
    let face_point = point - n * r;
    let centre_rest = face_point - n * (0.5 * PLATE_THICKNESS);
    let face_rest = s.offset() - r;
    // The box's x along n, its y and z along the face's tangents.
    let (t1, t2) = s.tangents();
    let turn = Rotation::from_mat3(&rapier3d_f64::math::Matrix::from_cols(
        n,
        to_vec(&t1),
        to_vec(&t2),
    ));
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    let (hx, hy, hz) = (0.5 * PLATE_THICKNESS, 0.5 * s.size[0], 0.5 * s.size[1]);
    let box_inertia = Vector::new(
        mass / 3.0 * (hy * hy + hz * hz),
        mass / 3.0 * (hx * hx + hz * hz),
        mass / 3.0 * (hx * hx + hy * hy),
    );
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(centre_rest, turn))
            .additional_mass_properties(MassProperties::new(Vector::ZERO, mass, box_inertia))
            // Law (48) holds the face at rest: the plate's own weight would
            // sag a face whose normal is vertical (m g / G_E).
            .gravity_scale(0.0)
            .can_sleep(false),
    );
    let mut joint = GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
        .local_frame1(Pose::from_parts(centre_rest, turn))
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
            .collision_groups(only_with(PLATE_GROUP, EE_GROUP | LINK_GROUP))
            .solver_groups(only_with(PLATE_GROUP, EE_GROUP | LINK_GROUP)),
        body,
        &mut world.bodies,
    );
    Plate {
        body,
        collider,
        normal: n,
        face_rest,
        centre_rest,
    }
}

/// Collapse the multibodies' free roots into fixed ones (their DoFs go
/// away) and clear Rapier's default joint damping.
fn collapse_free_roots(
    world: &mut PhysicsWorld,
    arm: MultibodyIndex,
    plate: Option<MultibodyIndex>,
) {
    for mb_index in std::iter::once(arm).chain(plate) {
        let mb = world
            .multibody_joints
            .get_multibody_mut(mb_index)
            .expect("multibody");
        mb.forward_kinematics(&world.bodies, true);
        mb.damping_mut().fill(0.0);
    }
}

/// Set the arm's joint damping, `q0` and `q̇0`, and place its bodies.
fn set_arm_state(
    world: &mut PhysicsWorld,
    model: &Model,
    cfg: &PlantConfig,
    arm: &Arm,
) -> Result<(), PlantError> {
    let n = model.dof();
    let mb = world
        .multibody_joints
        .get_multibody_mut(arm.index)
        .expect("arm multibody");
    if mb.ndofs() != n {
        return Err(bad(
            "model",
            format!("{} DoFs in Rapier", mb.ndofs()),
            &format!("{n} DoFs, one per joint"),
        ));
    }
    let mut disp = vec![0.0; n];
    for (i, &l) in arm.links.iter().enumerate() {
        let a = mb.link(l).expect("arm link").assembly_id();
        disp[a] = cfg.q0[i];
        mb.damping_mut()[a] = cfg.joint_damping(model, i);
        mb.generalized_velocity_mut()[a] = cfg.qd0[i];
    }
    mb.apply_displacements(&disp);
    place_bodies(world, arm.index);
    Ok(())
}

/// Move a multibody's rigid bodies to the poses of its coordinates.
fn place_bodies(world: &mut PhysicsWorld, mb_index: MultibodyIndex) {
    let mb = world
        .multibody_joints
        .get_multibody_mut(mb_index)
        .expect("multibody");
    mb.forward_kinematics(&world.bodies, false);
    mb.update_rigid_bodies(&mut world.bodies, true);
}
