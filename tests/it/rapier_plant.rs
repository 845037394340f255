//! The Rapier plant against the model and the analytic plant, and its force
//! sensor against the surface law (48). Run with `--nocapture` to see the
//! measured figures.

use adpsim::model::{self, Data, Model};
use adpsim::plant::{
    AnalyticConfig, AnalyticPlant, Integrator, Observation, Plant, PlantConfig, PlantError,
    RapierConfig, RapierPlant, Surface,
};
use std::sync::Arc;

fn two_link() -> Arc<Model> {
    Arc::new(
        Model::from_urdf_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/urdf/two_link_planar.urdf"
        ))
        .unwrap(),
    )
}

const Q0: [f64; 2] = [0.08211, 1.897];
const L: f64 = 0.5;

fn config(model: &Model, q0: &[f64], qd0: &[f64], surface: Option<Surface>) -> PlantConfig {
    PlantConfig {
        control_period: 1e-3,
        torque_limit: model.effort_limits(),
        surface,
        q0: q0.to_vec(),
        qd0: qd0.to_vec(),
        joint_friction: Vec::new(),
        link_collisions: false,
    }
}

use crate::common;
use common::Rng;

/// Closed-form inverse kinematics of the 2-link rods, elbow `q2 > 0` (the
/// paper's branch).
fn ik(x: f64, y: f64) -> [f64; 2] {
    let c2 = ((x * x + y * y - 2.0 * L * L) / (2.0 * L * L)).clamp(-1.0, 1.0);
    let q2 = c2.acos();
    let q1 = y.atan2(x) - (L * q2.sin()).atan2(L + L * q2.cos());
    [q1, q2]
}

/// Joint rates for an end-effector velocity `(vx, vy)` at `q`.
fn ik_rate(q: [f64; 2], vx: f64, vy: f64) -> [f64; 2] {
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let j = [[-L * s1 - L * s12, -L * s12], [L * c1 + L * c12, L * c12]];
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    [
        (j[1][1] * vx - j[0][1] * vy) / det,
        (-j[1][0] * vx + j[0][0] * vy) / det,
    ]
}

/// Joint-space PD: `τ = Kp (q_ref − q) + Kd (q̇_ref − q̇)` (the plant clamps).
fn pd(obs: &Observation, q_ref: [f64; 2], qd_ref: [f64; 2], kp: f64, kd: f64) -> [f64; 2] {
    [
        kp * (q_ref[0] - obs.q[0]) + kd * (qd_ref[0] - obs.qd[0]),
        kp * (q_ref[1] - obs.q[1]) + kd * (qd_ref[1] - obs.qd[1]),
    ]
}

/// The open-loop torque profile of test 2: sums of sinusoids, |τ| ≤ 5 N·m.
fn torque_profile(t: f64) -> [f64; 2] {
    use std::f64::consts::TAU;
    [
        3.0 * (TAU * 0.7 * t).sin() + 2.0 * (TAU * 1.9 * t + 0.3).sin(),
        2.5 * (TAU * 1.1 * t + 1.0).sin() + 2.0 * (TAU * 2.3 * t).cos(),
    ]
}

/// Max joint-angle difference, rad, between Rapier and RK4 over 2 s of the
/// profile; on the way, Rapier's body poses and end-effector state must agree
/// with our kinematics at its own `q, q̇`.
fn open_loop_max_diff(rcfg: RapierConfig) -> f64 {
    let model = two_link();
    let cfg = config(&model, &Q0, &[0.0, 0.0], None);
    let mut rapier = RapierPlant::new(model.clone(), cfg.clone(), rcfg).unwrap();
    let acfg = AnalyticConfig {
        integrator: Integrator::Rk4,
        substeps: Some(4),
    };
    let mut analytic = AnalyticPlant::new(model.clone(), cfg, acfg).unwrap();
    let mut data = Data::new(&model);
    let (mut max_diff, mut pose_err, mut x_err, mut v_err) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..2000 {
        let tau = torque_profile(k as f64 * 1e-3);
        rapier.step(&tau).unwrap();
        analytic.step(&tau).unwrap();
        let (a, b) = (rapier.observation(), analytic.observation());
        assert_eq!(a.t, b.t);
        for i in 0..2 {
            max_diff = max_diff.max((a.q[i] - b.q[i]).abs());
        }
        let v = model::ee_velocity(&model, &mut data, &a.q, &a.qd);
        for (i, pose) in rapier.body_poses().iter().enumerate() {
            let want = data.body_pose(i);
            pose_err = pose_err.max((pose.translation.vector - want.translation.vector).norm());
            pose_err = pose_err.max(pose.rotation.angle_to(&want.rotation));
        }
        x_err = x_err.max((a.ee_position - data.ee_position).norm());
        v_err = v_err.max((a.ee_velocity - v).norm());
    }
    eprintln!(
        "  Rapier state vs our kinematics at Rapier's q, q̇: poses {pose_err:.1e}, x {x_err:.1e} m, ẋ {v_err:.1e} m/s"
    );
    assert!(
        pose_err < 1e-9 && x_err < 1e-9,
        "poses {pose_err:e}, x {x_err:e}"
    );
    assert!(v_err < 1e-9, "ẋ {v_err:e}");
    max_diff
}

// 1. Body poses after construction match our FK.
#[test]
fn body_poses_match_forward_kinematics() {
    let model = two_link();
    let mut data = Data::new(&model);
    let mut rng = Rng(7);
    for _ in 0..5 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let plant = RapierPlant::new(
            model.clone(),
            config(&model, &q, &qd, None),
            RapierConfig::default(),
        )
        .unwrap();
        let v = model::ee_velocity(&model, &mut data, &q, &qd);
        let poses = plant.body_poses();
        for (i, pose) in poses.iter().enumerate() {
            let want = data.body_pose(i);
            let dp = (pose.translation.vector - want.translation.vector).norm();
            let dr = pose.rotation.angle_to(&want.rotation);
            assert!(
                dp < 1e-12 && dr < 1e-12,
                "body {i} at q = {q:?}: Δp = {dp:e} m, Δθ = {dr:e} rad"
            );
        }
        let obs = plant.observation();
        assert_eq!(obs.t, 0.0);
        assert!(
            (obs.q[0] - q[0]).abs() < 1e-12 && (obs.q[1] - q[1]).abs() < 1e-12,
            "{:?} vs {q:?}",
            obs.q
        );
        assert_eq!(obs.qd, qd.to_vec());
        assert!((obs.ee_position - data.ee_position).norm() < 1e-9);
        assert!(
            (obs.ee_velocity - v).norm() < 1e-9,
            "{} vs {v}",
            obs.ee_velocity
        );
        assert_eq!(obs.surface_x, f64::INFINITY);
        assert!(!obs.contact && obs.force == nalgebra::Vector3::zeros());
    }
}

#[test]
fn a_surface_needs_something_at_the_tip_to_touch_it_with() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    let start = text.find("<collision>").unwrap();
    let end = text.find("</collision>").unwrap() + "</collision>".len();
    let mut stripped = text[..start].to_string() + &text[end..];
    // Drop the visual sphere too: the tip link has no geometry at all.
    stripped = stripped.replace(
        "<visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><sphere radius=\"0.02\"/></geometry>\n      <material name=\"ee_red\"/>\n    </visual>",
        "",
    );
    let model = Arc::new(Model::from_urdf_str(&stripped, None).unwrap());
    assert_eq!(model.ee.sphere_radius, None);
    assert!(model.ee.contact.is_none(), "{:?}", model.ee.contact);
    // Free space is fine without one.
    assert!(RapierPlant::new(
        model.clone(),
        config(&model, &Q0, &[0.0; 2], None),
        RapierConfig::default()
    )
    .is_ok());
    let err = RapierPlant::new(
        model.clone(),
        config(&model, &Q0, &[0.0; 2], Some(Surface::default())),
        RapierConfig::default(),
    )
    .err()
    .expect("a surface without anything at the tip must be refused");
    assert!(matches!(err, PlantError::NoTipGeometry { .. }), "{err}");
    let zero = RapierConfig {
        substeps: 0,
        ..RapierConfig::default()
    };
    assert!(matches!(
        RapierPlant::new(model.clone(), config(&model, &Q0, &[0.0; 2], None), zero).err(),
        Some(PlantError::Setting(_))
    ));
}

// 2. Open loop against the analytic plant (RK4, 4 substeps: its error is
// far below Rapier's). Rapier's solver iterations are substeps of a first-
// order (symplectic Euler) integrator, so its error is first order in
// h = control period / (substeps · iterations): halving h halves it.
#[test]
fn open_loop_converges_to_the_analytic_plant_at_first_order() {
    let errs: Vec<f64> = [1usize, 2, 4, 8]
        .iter()
        .map(|&substeps| {
            open_loop_max_diff(RapierConfig {
                substeps,
                solver_iterations: Some(1),
                ..RapierConfig::default()
            })
        })
        .collect();
    eprintln!("open loop, 2 s, h = 1, 1/2, 1/4, 1/8 ms: max |Δq| = {errs:?} rad");
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        // First order: 2, within the O(h²) term's share at these h.
        assert!(
            (1.7..2.3).contains(&ratio),
            "error ratio {ratio} for h → h/2 ({errs:?})"
        );
    }
    // Iterations count as substeps: 1 substep × 4 iterations has the
    // error of h = 0.25 ms, the same first-order constant, within 20 %.
    let d = open_loop_max_diff(RapierConfig {
        substeps: 1,
        solver_iterations: Some(4),
        ..RapierConfig::default()
    });
    let expect = errs[2];
    assert!(
        (d / expect - 1.0).abs() < 0.2,
        "1 × 4 iterations: {d:e} rad; 4 substeps × 1: {expect:e} rad"
    );
}

// 3. Energy conservation with zero torque.
#[test]
fn free_motion_conserves_kinetic_energy() {
    let model = two_link();
    let mut data = Data::new(&model);
    let qd0 = [1.0, -1.5];
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &Q0, &qd0, None),
        RapierConfig::default(),
    )
    .unwrap();
    let e0 = model::kinetic_energy(&model, &mut data, &Q0, &qd0);
    let mut worst = 0.0f64;
    for _ in 0..5000 {
        plant.step(&[0.0, 0.0]).unwrap();
        let o = plant.observation();
        let e = model::kinetic_energy(&model, &mut data, &o.q, &o.qd);
        worst = worst.max((e - e0).abs() / e0);
    }
    eprintln!(
        "free motion 5 s: E0 = {e0:.6} J, max |ΔE|/E0 = {:.4} %",
        100.0 * worst
    );
    assert!(worst < 5e-3, "kinetic energy drift {:.3} %", 100.0 * worst);
}

struct Hold {
    force: f64,
    x: f64,
    surface_x: f64,
    contact_steps: usize,
    zero_force_steps: usize,
    steps: usize,
}

/// Hold the end effector at depth `d` inside `x0` with a joint PD loop; after
/// 2 s, average over the next 0.5 s.
fn hold(surface: Surface, depth: f64, rcfg: RapierConfig) -> (Hold, RapierPlant) {
    let model = two_link();
    let q_start = ik(surface.point[0] + 0.01, 0.5);
    let q_ref = ik(surface.point[0] - depth, 0.5);
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &q_start, &[0.0; 2], Some(surface)),
        rcfg,
    )
    .unwrap();
    assert_eq!(plant.observation().surface_x, surface.point[0]);
    for _ in 0..2000 {
        let tau = pd(plant.observation(), q_ref, [0.0; 2], 400.0, 40.0);
        plant.step(&tau).unwrap();
    }
    let mut h = Hold {
        force: 0.0,
        x: 0.0,
        surface_x: 0.0,
        contact_steps: 0,
        zero_force_steps: 0,
        steps: 500,
    };
    for _ in 0..h.steps {
        let tau = pd(plant.observation(), q_ref, [0.0; 2], 400.0, 40.0);
        plant.step(&tau).unwrap();
        let o = plant.observation();
        h.force += o.force.x / h.steps as f64;
        h.x += o.ee_position.x / h.steps as f64;
        h.surface_x += o.surface_x / h.steps as f64;
        h.contact_steps += o.contact as usize;
        h.zero_force_steps += (o.force.x == 0.0) as usize;
        assert!(o.force.y.abs() < 1e-9 * o.force.x.abs().max(1.0) && o.force.z.abs() < 1e-9);
    }
    (h, plant)
}

// 4. The plate settles where F / G_E says.
#[test]
fn static_push_reads_the_spring_force() {
    // Also with 2 physics steps per period: the sensor averages their impulses.
    for (stiffness, substeps) in [(1.0, 1), (200.0, 1), (200.0, 2)] {
        let surface = Surface::wall(0.0367, stiffness, 0.1);
        let rcfg = RapierConfig {
            substeps,
            ..RapierConfig::default()
        };
        let (h, plant) = hold(surface, 0.01, rcfg);
        let depth = surface.point[0] - h.x;
        let expected = stiffness * depth;
        let ratio = h.force / expected;
        let moved = surface.point[0] - h.surface_x;
        eprintln!(
            "static push G_E = {stiffness}, {substeps} substep(s): depth {depth:.5} m, F = {:.6} N, F/(G_E·depth) = {ratio:.5}, \
             plate moved {moved:.6} m vs F/G_E = {:.6} m, penetration {:.2e} m, drop-outs {}",
            h.force,
            h.force / stiffness,
            h.surface_x - h.x,
            plant.sensor_dropouts()
        );
        assert!(
            depth > 0.005,
            "the end effector did not press in: depth {depth}"
        );
        assert!((ratio - 1.0).abs() < 0.02, "F/(G_E·depth) = {ratio}");
        assert!(
            (moved / (h.force / stiffness) - 1.0).abs() < 0.02,
            "plate moved {moved} m"
        );
        // The contact itself is stiff: the ball sinks micrometres into the plate.
        assert!(
            (h.surface_x - h.x).abs() < 2e-5,
            "penetration {}",
            h.surface_x - h.x
        );
        assert_eq!(h.contact_steps, h.steps);
    }
}

#[test]
fn plate_rests_at_x0_until_touched() {
    let model = two_link();
    let surface = Surface::wall(0.0367, 1.0, 0.1);
    let q = ik(0.3, 0.5);
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &q, &[0.0; 2], Some(surface)),
        RapierConfig::default(),
    )
    .unwrap();
    for _ in 0..1000 {
        plant.step(&[0.0, 0.0]).unwrap();
        let o = plant.observation();
        assert!(
            (o.surface_x - surface.point[0]).abs() < 1e-12,
            "the plate moved on its own: {}",
            o.surface_x
        );
        assert!(!o.contact && o.force == nalgebra::Vector3::zeros());
        assert!((o.ee_position.x - 0.3).abs() < 1e-9 && o.q[0].to_bits() == q[0].to_bits());
    }
}

#[test]
fn non_finite_torque_is_divergence() {
    let model = two_link();
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &Q0, &[0.0; 2], None),
        RapierConfig::default(),
    )
    .unwrap();
    plant.step(&[1.0, 0.0]).unwrap();
    let err = plant.step(&[f64::NAN, 0.0]).unwrap_err();
    assert!(
        matches!(err, PlantError::Diverged { t, .. } if t == 1e-3),
        "{err}"
    );
}

/// A spatial 3-joint arm: tilted joint frames, a skew axis, off-diagonal
/// inertias in rotated inertial frames, URDF damping, and gravity doing work.
const SPATIAL_ARM: &str = r#"<?xml version="1.0"?>
<robot name="spatial3">
  <link name="base"/>
  <link name="a">
    <inertial><origin xyz="0.1 0.02 0.01" rpy="0.3 -0.2 0.5"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial>
  </link>
  <joint name="j1" type="revolute"><origin xyz="0 0 0.1" rpy="0 0 0.3"/><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="20" velocity="10"/><dynamics damping="0.3"/></joint>
  <link name="b">
    <inertial><origin xyz="0.12 0 -0.01" rpy="-0.4 0.1 0.2"/><mass value="1.5"/>
      <inertia ixx="0.01" ixy="-0.0008" ixz="0.0005" iyy="0.02" iyz="0.001" izz="0.018"/></inertial>
  </link>
  <joint name="j2" type="revolute"><origin xyz="0.2 0 0.05" rpy="0.4 0.1 -0.2"/><parent link="a"/><child link="b"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="20" velocity="10"/><dynamics damping="0.1"/></joint>
  <link name="c">
    <inertial><origin xyz="0.07 0.01 0" rpy="0.2 0.3 -0.1"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.006" iyz="-0.0003" izz="0.005"/></inertial>
  </link>
  <joint name="j3" type="continuous"><origin xyz="0.25 0.05 0" rpy="-0.3 0.2 0.1"/><parent link="b"/><child link="c"/>
    <axis xyz="1 0 1"/></joint>
  <link name="tip"><collision><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="tip_joint" type="fixed"><origin xyz="0.15 0 0" rpy="0 0 0"/><parent link="c"/><child link="tip"/></joint>
</robot>"#;

#[test]
fn spatial_arm_matches_kinematics_and_dynamics() {
    let model = Arc::new(Model::from_urdf_str(SPATIAL_ARM, None).unwrap());
    assert_eq!(model.dof(), 3);
    assert!(model.joints[1].inertia.inertia[(0, 1)] != 0.0);
    let mut data = Data::new(&model);
    let mut rng = Rng(11);
    for _ in 0..5 {
        let q: Vec<f64> = (0..3).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let plant = RapierPlant::new(
            model.clone(),
            config(&model, &q, &[0.0; 3], None),
            RapierConfig::default(),
        )
        .unwrap();
        model::forward_kinematics(&model, &mut data, &q);
        for (i, pose) in plant.body_poses().iter().enumerate() {
            let want = data.body_pose(i);
            let dp = (pose.translation.vector - want.translation.vector).norm();
            let dr = pose.rotation.angle_to(&want.rotation);
            assert!(
                dp < 1e-12 && dr < 1e-12,
                "body {i}: Δp = {dp:e}, Δθ = {dr:e}"
            );
        }
        assert!((plant.observation().ee_position - data.ee_position).norm() < 1e-12);
    }
    // 1 s under gravity and a small torque profile, against RK4 with and
    // without the URDF damping; the error must be first order in Rapier's
    // solver substep (4× smaller with 4 physics steps per period).
    let q0 = [0.2, -0.5, 0.7];
    let cfg = config(&model, &q0, &[0.0; 3], None);
    let acfg = AnalyticConfig {
        integrator: Integrator::Rk4,
        substeps: Some(8),
    };
    let mut undamped_model = (*model).clone();
    for j in &mut undamped_model.joints {
        j.damping = 0.0;
    }
    // 4 solver iterations (h = 0.25 ms with 1 substep): the bounds below
    // are for that step.
    let run = |substeps: usize| {
        let rcfg = RapierConfig {
            substeps,
            solver_iterations: Some(4),
            ..RapierConfig::default()
        };
        let mut rapier = RapierPlant::new(model.clone(), cfg.clone(), rcfg).unwrap();
        let mut analytic = AnalyticPlant::new(model.clone(), cfg.clone(), acfg).unwrap();
        let mut undamped =
            AnalyticPlant::new(Arc::new(undamped_model.clone()), cfg.clone(), acfg).unwrap();
        let (mut diff, mut diff_undamped) = (0.0f64, 0.0f64);
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let tau = [
                0.5 * (5.0 * t).sin(),
                0.3 * (3.0 * t).cos(),
                0.1 * (7.0 * t).sin(),
            ];
            rapier.step(&tau).unwrap();
            analytic.step(&tau).unwrap();
            undamped.step(&tau).unwrap();
            for i in 0..3 {
                let a = rapier.observation().q[i];
                diff = diff.max((a - analytic.observation().q[i]).abs());
                diff_undamped = diff_undamped.max((a - undamped.observation().q[i]).abs());
            }
        }
        (diff, diff_undamped)
    };
    let (d1, u1) = run(1);
    let (d4, _) = run(4);
    eprintln!(
        "spatial arm, 1 s under gravity: max |Δq| vs RK4 = {d1:.3e} rad (1 substep), {d4:.3e} rad (4 substeps); \
         vs RK4 without the URDF damping {u1:.3e} rad"
    );
    assert!(
        d1 < 1e-2 && d1 < 0.01 * u1,
        "Rapier vs RK4: {d1:e} rad (vs undamped {u1:e})"
    );
    assert!(d4 < d1 / 3.0, "not first order: {d1:e} → {d4:e}");
}

// 5. Pushing in at constant speed adds C_E·v.
#[test]
fn pushing_in_adds_the_damping_force() {
    let surface = Surface::wall(0.0367, 50.0, 5.0);
    let v = 0.02;
    let model = two_link();
    let x_start = surface.point[0] - 0.005;
    let q_start = ik(x_start, 0.5);
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &q_start, &[0.0; 2], Some(surface)),
        RapierConfig::default(),
    )
    .unwrap();
    // Settle at 5 mm, then move in at v for 1 s; average over its last 0.5 s.
    let (kp, kd) = (2000.0, 80.0);
    let mut sum_excess = 0.0;
    let mut sum_v = 0.0;
    let mut samples = 0;
    for k in 0..2500 {
        let t = k as f64 * 1e-3;
        let (xr, vr) = if t < 1.0 {
            (x_start, 0.0)
        } else {
            (x_start - v * (t - 1.0), -v)
        };
        let q_ref = ik(xr, 0.5);
        let qd_ref = ik_rate(q_ref, vr, 0.0);
        let tau = pd(plant.observation(), q_ref, qd_ref, kp, kd);
        plant.step(&tau).unwrap();
        let o = plant.observation();
        if (1.5..2.0).contains(&t) {
            sum_excess += o.force.x - surface.stiffness * (surface.point[0] - o.ee_position.x);
            sum_v += -o.ee_velocity.x;
            samples += 1;
        }
        if (1.0..2.0).contains(&t) {
            assert!(o.contact, "contact lost at t = {t}");
        }
    }
    let excess = sum_excess / samples as f64;
    let speed = sum_v / samples as f64;
    let ratio = excess / (surface.damping * speed);
    eprintln!(
        "push at {v} m/s: measured speed {speed:.5} m/s, F − G_E·depth = {excess:.5} N, C_E·v = {:.5} N, ratio {ratio:.4}, drop-outs {}",
        surface.damping * speed,
        plant.sensor_dropouts()
    );
    assert!((speed / v - 1.0).abs() < 0.05, "tracking speed {speed}");
    assert!(
        (ratio - 1.0).abs() < 0.1,
        "(F − G_E·depth)/(C_E·v) = {ratio}"
    );
}

// 6. The actuator clamps at A = 6 N·m.
#[test]
fn torque_is_clamped_to_the_effort_limit() {
    let model = two_link();
    let cfg = config(&model, &Q0, &[0.0; 2], None);
    let mut big = RapierPlant::new(model.clone(), cfg.clone(), RapierConfig::default()).unwrap();
    let mut six = RapierPlant::new(model.clone(), cfg.clone(), RapierConfig::default()).unwrap();
    let mut five = RapierPlant::new(model, cfg, RapierConfig::default()).unwrap();
    for _ in 0..500 {
        big.step(&[100.0, -100.0]).unwrap();
        six.step(&[6.0, -6.0]).unwrap();
        five.step(&[5.0, -5.0]).unwrap();
    }
    assert_eq!(big.applied_torque(), [6.0, -6.0]);
    assert_eq!(big.observation(), six.observation());
    assert_ne!(six.observation().q, five.observation().q);
    assert!(
        six.observation().q[0] - Q0[0] > 0.1,
        "the arm barely moved: {:?}",
        six.observation().q
    );
}

// 7. Force-sensor drop-outs: none while pressing, holding or hitting the
// plate; the counter does count the one true release of a free plate.
#[test]
fn force_sensor_has_no_dropouts_in_contact() {
    for stiffness in [1.0, 200.0] {
        let surface = Surface::wall(0.0367, stiffness, 0.1);
        let (h, plant) = hold(surface, 0.01, RapierConfig::default());
        eprintln!(
            "press and hold G_E = {stiffness}: {} drop-outs over 2.5 s, {} zero-force steps in the last 0.5 s",
            plant.sensor_dropouts(),
            h.zero_force_steps
        );
        assert_eq!(plant.sensor_dropouts(), 0);
        assert_eq!(h.zero_force_steps, 0);
        assert_eq!(h.contact_steps, h.steps);
    }
    // Hit the plate at 0.2 m/s with zero torque: on a spring plate the arm
    // is pushed back off (contact starts and ends once, no drop-out); a free
    // plate (G_E = C_E = 0) flies off after the impact: one true release.
    for (stiffness, damping, want_dropouts) in [(200.0, 0.1, 0), (0.0, 0.0, 1)] {
        let surface = Surface::wall(0.0367, stiffness, damping);
        let model = two_link();
        let q_start = ik(surface.point[0] + 0.02, 0.5);
        let qd0 = ik_rate(q_start, -0.2, 0.0);
        let mut plant = RapierPlant::new(
            model.clone(),
            config(&model, &q_start, &qd0, Some(surface)),
            // A heavy (10 g) plate, so that the impact impulse m v dominates
            // the spring and damper terms and can be checked against m v / dt.
            RapierConfig {
                plate_mass: 0.01,
                contact_frequency: 1000.0,
                ..RapierConfig::default()
            },
        )
        .unwrap();
        let mut switches = 0;
        let mut was = false;
        let mut impact_force = None;
        for _ in 0..1000 {
            plant.step(&[0.0, 0.0]).unwrap();
            let o = plant.observation();
            switches += (o.contact != was) as usize;
            was = o.contact;
            if o.contact && impact_force.is_none() {
                impact_force = Some(o.force.x);
            }
        }
        let impact_force = impact_force.expect("the ball never hit the plate");
        let o = plant.observation();
        eprintln!(
            "impact at 0.2 m/s, G_E = {stiffness}: {} drop-outs, {switches} contact switches, force at impact {impact_force:.3} N, \
             final clearance {:.4} m",
            plant.sensor_dropouts(),
            o.ee_position.x - o.surface_x
        );
        assert_eq!(plant.sensor_dropouts(), want_dropouts);
        assert_eq!(switches, 2, "contact should start and end once");
        // The impact impulse accelerates the 10 g plate to the ball's speed
        // (0.2 m/s, set above): m v / dt = 2 N over the first 1 ms step, less
        // the little the arm slows in the step and the spring's share.
        assert!(
            (impact_force - 0.01 * 0.2 / 1e-3).abs() < 0.2,
            "force at impact {impact_force}"
        );
        assert!(
            o.surface_x < o.ee_position.x,
            "the ball and the plate should have parted"
        );
    }
}

fn contact_run() -> Vec<Observation> {
    let surface = Surface::wall(0.0367, 50.0, 5.0);
    let model = two_link();
    let q_start = ik(surface.point[0] + 0.01, 0.5);
    let q_ref = ik(surface.point[0] - 0.01, 0.5);
    let mut plant = RapierPlant::new(
        model.clone(),
        config(&model, &q_start, &[0.3, -0.2], Some(surface)),
        RapierConfig {
            substeps: 2,
            ..RapierConfig::default()
        },
    )
    .unwrap();
    let mut out = Vec::with_capacity(1000);
    for k in 0..1000 {
        let mut tau = pd(plant.observation(), q_ref, [0.0; 2], 400.0, 40.0);
        tau[0] += (k as f64 * 0.01).sin();
        plant.step(&tau).unwrap();
        out.push(plant.observation().clone());
    }
    out
}

// 8. Determinism.
#[test]
fn same_inputs_give_bit_identical_trajectories() {
    let a = contact_run();
    let b = contact_run();
    assert!(
        a.iter().any(|o| o.contact),
        "the run never touched the plate"
    );
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "step {k}");
        for (u, v) in x.q.iter().zip(&y.q) {
            assert_eq!(u.to_bits(), v.to_bits());
        }
        assert_eq!(x.force.x.to_bits(), y.force.x.to_bits());
    }
}
