//! The contact force acts on the arm, through `Jᵀ F`, with the right sign.
//!
//! The arm rests with its end effector 10 mm inside the surface, so the
//! surface pushes it back along +x with `F = G_E · 0.01` (law 48 at rest).
//! With `M q̈ + C q̇ + G = τ + Jᵀ F` (paper eq. 1 with the contact term):
//!
//! - the holding torque `τ = G(q) − Jᵀ F` makes the rest state an exact
//!   equilibrium (`q̈ = 0`), so the arm stays put;
//! - `τ = G(q)` alone leaves `q̈ = M⁻¹ Jᵀ F`, the acceleration the force
//!   alone causes.
//!
//! `M`, `J`, `G` are computed here from `adpsim::model`; the plant only
//! supplies the state and the sensed force.

use adpsim::control::clik::inverse_kinematics;
use adpsim::model::{self, Data, Model};
use adpsim::plant::{Observation, Plant, PlantKind};
use adpsim::scenario::Scenario;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// Depth of the end effector inside the surface, m.
const DEPTH: f64 = 0.01;

/// The default scenario (paper surface: x0 = 0.0367 m, G_E = 1 N/m,
/// C_E = 0.1 N·s/m; 1 ms control period) and its model.
fn scene() -> (Scenario, Arc<Model>) {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    (s, model)
}

/// The joint angles that put the end effector at `(x0 − DEPTH, 0.5)`.
fn pose_inside(s: &Scenario, model: &Model, depth: f64) -> Vec<f64> {
    inverse_kinematics(
        model,
        [s.surface.x0 - depth, 0.5],
        s.robot.q0.as_deref().unwrap(),
    )
    .unwrap()
}

/// What the model says at `q`: `G(q)`, the x row of the point Jacobian,
/// and `M(q)`.
struct AtPose {
    g: DVector<f64>,
    jx: DVector<f64>,
    m: DMatrix<f64>,
}

fn at_pose(model: &Model, q: &[f64]) -> AtPose {
    let mut d = Data::new(model);
    let g = model::gravity_torques(model, &mut d, q).clone();
    model::ee_jacobian(model, &mut d, q);
    let jx = DVector::from_iterator(q.len(), (0..q.len()).map(|i| d.jacobian[(0, i)]));
    let m = model::crba(model, &mut d, q).clone();
    AtPose { g, jx, m }
}

impl AtPose {
    /// `M⁻¹ Jᵀ F` for a force `fx` along x: the acceleration it alone causes.
    fn accel_of(&self, fx: f64) -> DVector<f64> {
        self.m.clone().cholesky().unwrap().solve(&(&self.jx * fx))
    }
    /// `Λ = J_x M⁻¹ J_xᵀ`, 1/kg: how fast the end effector's x speeds up per
    /// newton along x.
    fn lambda_x(&self) -> f64 {
        self.jx
            .dot(&self.m.clone().cholesky().unwrap().solve(&self.jx))
    }
}

fn qd(o: &Observation) -> DVector<f64> {
    DVector::from_column_slice(&o.qd)
}

/// The analytic plant at rest at `q0`, surface on.
fn analytic_at(s: &Scenario, model: &Arc<Model>, q0: &[f64]) -> Box<dyn Plant + Send> {
    let mut s = s.clone();
    s.robot.q0 = Some(q0.to_vec());
    s.robot.qd0 = Some(vec![0.0; q0.len()]);
    adpsim::setup::build_plant(&s, PlantKind::Analytic, model).unwrap()
}

#[test]
fn analytic_plant_reads_the_spring_force_at_rest_inside_the_surface() {
    let (s, model) = scene();
    let q0 = pose_inside(&s, &model, DEPTH);
    let plant = analytic_at(&s, &model, &q0);
    let o = plant.observation();
    assert!(o.contact);
    // IK reaches the point to 1e−9 m, so F = G_E · depth to G_E · 1e−9 N.
    let expect = s.surface.stiffness * DEPTH;
    assert!((o.force.x - expect).abs() < s.surface.stiffness * 1e-9 + 1e-15);
    assert_eq!((o.force.y, o.force.z), (0.0, 0.0));
}

#[test]
fn holding_torque_g_minus_jt_f_keeps_the_arm_at_rest() {
    let (s, model) = scene();
    let q0 = pose_inside(&s, &model, DEPTH);
    let mut plant = analytic_at(&s, &model, &q0);
    let dt = s.timing.control_period;
    let fx = plant.observation().force.x;
    let p = at_pose(&model, &q0);
    let tau = &p.g - &p.jx * fx;
    plant.step(tau.as_slice()).unwrap();
    let accel = qd(plant.observation()) / dt;
    let force_alone = p.accel_of(fx).amax();
    eprintln!(
        "holding: |q̈| ≈ {:.3e} rad/s², force alone {force_alone:.3e} rad/s²",
        accel.amax()
    );
    // At rest with τ + Jᵀ F − G = 0 the state is an equilibrium of the
    // exact dynamics (q̇ = 0 keeps ẋ = 0, so F stays G_E · depth), and
    // every stage of the integrator sees q̈ = 0 up to the round-off of
    // forming `Jᵀ F + (G − Jᵀ F) − G` (a few ulps of |Jᵀ F|, i.e. ~1e−16 of
    // the force-alone acceleration). 1e−9 of it leaves a margin of 1e6 and
    // is still seven orders below what a missing or flipped `Jᵀ F` gives
    // (1× or 2× the force-alone acceleration).
    assert!(
        accel.amax() < 1e-9 * force_alone,
        "the arm moved under the holding torque: q̈ ≈ {accel}"
    );
    assert!((plant.observation().force.x - fx).abs() < 1e-15);
}

#[test]
fn gravity_torque_alone_lets_the_force_accelerate_the_arm_by_m_inv_jt_f() {
    let (s, model) = scene();
    let q0 = pose_inside(&s, &model, DEPTH);
    let mut plant = analytic_at(&s, &model, &q0);
    let dt = s.timing.control_period;
    let fx = plant.observation().force.x;
    let p = at_pose(&model, &q0);
    plant.step(p.g.as_slice()).unwrap();
    let accel = qd(plant.observation()) / dt;
    let expect = p.accel_of(fx);
    // During the step the end effector speeds up at ẍ = Λ F, so the damping
    // term of (48) lowers the force: F(t) ≈ F (1 − C_E Λ t), and the mean
    // acceleration over the step is M⁻¹ Jᵀ F (1 − ½ C_E Λ dt). What that
    // leaves out is second order in dt: the stiffness term (G_E Λ dt²/6
    // relative), (C_E Λ dt)², the change of J and M over a displacement of
    // ½ q̈ dt² (~1e−9 rad) and C q̇ ~ q̇² — all below 1e−7 relative here
    // (ode3 integrates a q̈ linear in t exactly).
    let damping = 0.5 * s.surface.damping * p.lambda_x() * dt;
    eprintln!(
        "force alone: q̈ ≈ {:?}, M⁻¹JᵀF = {:?}, ½ C_E Λ dt = {damping:.3e}",
        accel.as_slice(),
        expect.as_slice()
    );
    assert!(damping < 1e-4, "the damping correction is small: {damping}");
    // To first order the arm accelerates by M⁻¹ Jᵀ F itself (well within
    // the "few %" the brief asks: 2e−4 of it, twice the damping correction).
    let rel = (&accel - &expect).amax() / expect.amax();
    assert!(rel < 2.0 * damping.max(1e-9), "q̈ {accel} vs {expect}");
    // And to second order with the damping correction.
    let corrected = &expect * (1.0 - damping);
    let rel2 = (&accel - &corrected).amax() / expect.amax();
    assert!(rel2 < 1e-6, "q̈ {accel} vs {corrected}: {rel2:.3e}");
    // The force pushes the end effector out of the surface (+x).
    let mut d = Data::new(&model);
    let v = model::ee_velocity(
        &model,
        &mut d,
        &plant.observation().q,
        &plant.observation().qd,
    );
    assert!(v.x > 0.0, "{v}");
}

/// Rapier: press in with a joint PD loop for 2 s to `DEPTH` inside, at rest;
/// then hold `torque(obs)` for `window` control periods and return the mean
/// joint acceleration `(q̇_end − q̇_start) / window` and the force-alone
/// acceleration `M⁻¹ Jᵀ F` at the start (F the mean sensed force of the
/// last 100 ms of the press).
fn rapier_push(
    torque: &dyn Fn(&AtPose, &Observation) -> DVector<f64>,
    window: usize,
) -> (DVector<f64>, DVector<f64>) {
    let (mut s, model) = scene();
    // Start 10 mm outside, at rest, and press in (as tests/it/rapier_plant.rs).
    s.robot.q0 = Some(pose_inside(&s, &model, -0.01));
    s.robot.qd0 = Some(vec![0.0; 2]);
    let q_ref = pose_inside(&s, &model, DEPTH);
    let mut plant = adpsim::setup::build_plant(&s, PlantKind::Rapier, &model).unwrap();
    let dt = s.timing.control_period;
    let pd = |o: &Observation| -> Vec<f64> {
        (0..2)
            .map(|i| 400.0 * (q_ref[i] - o.q[i]) - 40.0 * o.qd[i])
            .collect()
    };
    let mut fx = 0.0;
    for k in 0..2000 {
        let tau = pd(plant.observation());
        plant.step(&tau).unwrap();
        if k >= 1900 {
            fx += plant.observation().force.x / 100.0;
        }
    }
    let o0 = plant.observation().clone();
    assert!(o0.contact, "pressed in");
    let p = at_pose(&model, &o0.q);
    for _ in 0..window {
        let tau = torque(&p, plant.observation());
        plant.step(tau.as_slice()).unwrap();
    }
    let accel = (qd(plant.observation()) - qd(&o0)) / (window as f64 * dt);
    (accel, p.accel_of(fx))
}

/// Window of the Rapier measurements: 50 periods. Under the force alone the
/// arm gains ~2.5e−4 rad/s and moves ~6e−6 rad (3 µm at the end
/// effector) in it, so the force changes by G_E · 3 µm ≈ 0.03 % — the
/// window is short enough for `M⁻¹ Jᵀ F` at its start to hold throughout.
const WINDOW: usize = 50;

/// Looser than the analytic plant, 1 % of the force-alone acceleration,
/// for what Rapier adds and the window leaves: over the 50 ms window the
/// damping and stiffness terms of (48) lower the mean force by
/// ½ C_E Λ T + G_E Λ T²/6 ≈ 0.09 % (Λ ≈ 0.31 1/kg, see the analytic test);
/// Rapier integrates the arm to first order in its 0.25 ms solver substep,
/// ~0.5 % of a quantity that changes over the 50 ms window; the sensed force
/// is the previous period's average impulse (constant at rest); and 2 s of
/// PD settling at a decay rate of ≥ 20 1/s leaves no measurable motion. A
/// missing or flipped contact term (or sensor sign) is off by 100 % or
/// 200 % of the force-alone acceleration, a hundred times the bound.
const RAPIER_BOUND: f64 = 0.01;

#[test]
fn rapier_holding_torque_keeps_the_arm_at_rest() {
    // τ = G − Jᵀ F with F the force sensed over the previous period.
    let (held, force_alone) = rapier_push(&|p, o| &p.g - &p.jx * o.force.x, WINDOW);
    eprintln!(
        "rapier holding: q̈ ≈ {:?}, M⁻¹JᵀF = {:?}",
        held.as_slice(),
        force_alone.as_slice()
    );
    assert!(
        held.amax() < RAPIER_BOUND * force_alone.amax(),
        "rapier holding: q̈ ≈ {held} vs force alone {force_alone}"
    );
}

#[test]
fn rapier_gravity_torque_alone_lets_the_force_accelerate_the_arm() {
    let (free, force_alone) = rapier_push(&|p, _| p.g.clone(), WINDOW);
    eprintln!(
        "rapier gravity only: q̈ ≈ {:?}, M⁻¹JᵀF = {:?}",
        free.as_slice(),
        force_alone.as_slice()
    );
    let rel = (&free - &force_alone).amax() / force_alone.amax();
    assert!(
        rel < RAPIER_BOUND,
        "rapier gravity only: q̈ ≈ {free} vs M⁻¹JᵀF = {force_alone}"
    );
}

/// `surface.size`: past the face's edge nothing pushes, on either plant.
/// The tip 10 mm behind the paper's wall at `y = 0.5`: a face 1.2 m wide
/// (`|y| ≤ 0.6`) pushes it (with the law's `G_E · 0.01` on the analytic
/// plant); one 0.6 m wide
/// (`|y| ≤ 0.3`, the ball's 2 cm radius well clear of the edge) does not
/// touch it.
#[test]
fn a_tip_beside_a_finite_face_feels_nothing_on_either_plant() {
    let (s, model) = scene();
    let q = pose_inside(&s, &model, DEPTH);
    for (width, touches) in [(1.2, true), (0.6, false)] {
        for kind in [PlantKind::Analytic, PlantKind::Rapier] {
            let mut s = s.clone();
            s.surface.size = [width, 0.4];
            s.robot.q0 = Some(q.clone());
            s.robot.qd0 = Some(vec![0.0; 2]);
            let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
            plant.step(&[0.0, 0.0]).unwrap();
            let o = plant.observation();
            let what = format!("{} m wide on {}", width, kind.as_str());
            assert_eq!(o.contact, touches, "{what}");
            if touches && kind == PlantKind::Analytic {
                // The law at 10 mm (the tip moves by µm in one period).
                let want = s.surface.stiffness * DEPTH;
                assert!(
                    (o.force.x - want).abs() < 0.05 * want,
                    "{what}: {}",
                    o.force.x
                );
            } else if touches {
                // Rapier resolves the start's 10 mm overlap by an impulse:
                // it pushes, along +x.
                assert!(o.force.x > 0.0, "{what}: {:?}", o.force);
            } else {
                assert_eq!(o.force.norm(), 0.0, "{what}");
            }
        }
    }
}

/// The face's tangents are the task frame's default ones, and `covers`
/// is the rectangle `size` spans along them (a table: `t_1 = y`, `t_2 = −x`).
#[test]
fn a_face_covers_the_rectangle_its_size_spans_along_its_tangents() {
    use adpsim::plant::Surface;
    use nalgebra::Vector3;
    for n in [
        Vector3::x(),
        Vector3::z(),
        Vector3::new(1.0, 1.0, 0.0).normalize(),
        Vector3::new(0.1, 0.95, 0.3).normalize(),
    ] {
        let frame = adpsim::control::TaskFrame::new(Vector3::zeros(), n, None).unwrap();
        let (t1, t2) = Surface::tangents_of(&frame.normal);
        assert_eq!((t1, t2), (frame.t1, frame.t2), "{n:?}");
        assert!(t1.dot(&n).abs() < 1e-15 && (t1.norm() - 1.0).abs() < 1e-15);
    }
    // Near y the face takes world x: a wall facing −y has t_1 = x, t_2 =
    // n × x = z. The switch is at |n_y| > 0.9 (25.8°); 0.9 itself takes y.
    assert_eq!(
        Surface::tangents_of(&-Vector3::y()),
        (Vector3::x(), Vector3::z())
    );
    let tilted = Vector3::new(0.1, 0.95, 0.3).normalize();
    let (t1, _) = Surface::tangents_of(&tilted);
    let x_on_face = (Vector3::x() - tilted * tilted.x).normalize();
    assert!((t1 - x_on_face).norm() < 1e-15, "{t1:?}");
    assert_eq!(
        Surface::tangent_hint(&Vector3::new(0.0, 0.9, 0.0)),
        Vector3::y()
    );
    assert_eq!(
        Surface::tangent_hint(&Vector3::new(0.0, -0.9001, 0.0)),
        Vector3::x()
    );
    let table = Surface {
        point: [0.3, 0.0, 0.2],
        normal: [0.0, 0.0, 1.0],
        size: [0.5, 0.2],
        ..Surface::default()
    };
    assert_eq!(table.tangents(), (Vector3::y(), -Vector3::x()));
    let at = |x: f64, y: f64| table.covers(&Vector3::new(x, y, 0.19));
    assert!(at(0.3, 0.0) && at(0.3, 0.249) && at(0.399, 0.0) && at(0.201, -0.249));
    assert!(!at(0.3, 0.251) && !at(0.401, 0.0) && !at(0.199, 0.0));
}

/// Law (48) alone, against its closed form `F = max(0, −C_E ḋ − G_E d)`
/// inside the face (`d ≤ 0`) and 0 outside: the spring and the damper
/// add moving in, the damper subtracts moving out, and the face never
/// pulls.
#[test]
fn law_48_is_a_spring_and_damper_that_only_pushes() {
    use adpsim::plant::Surface;
    let (g, c) = (200.0, 3.0);
    let s = Surface::wall(0.0367, g, c);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs().max(1.0);
    // Outside, however fast it moves in: nothing.
    assert_eq!(s.force(1e-9, -10.0), 0.0);
    assert_eq!(s.force(0.01, 0.0), 0.0);
    // At the face moving in: the damper alone.
    assert!(close(s.force(0.0, -0.1), c * 0.1));
    // Inside at rest: the spring alone.
    assert!(close(s.force(-0.002, 0.0), g * 0.002));
    // Inside moving in and out.
    assert!(close(s.force(-0.002, -0.05), g * 0.002 + c * 0.05));
    assert!(close(s.force(-0.002, 0.05), g * 0.002 - c * 0.05));
    // Leaving faster than the spring pushes: no pull.
    assert_eq!(s.force(-0.002, 1.0), 0.0);
}

/// On a turned face (the paper's arm against a wall whose normal is 30°
/// off x, the tip 2 mm in and sliding along the face while it moves in),
/// the analytic plant's two evaluations of law (48) agree with its closed
/// form: the sensed force is `n · (−C_E v·n − G_E d)` at the state's own
/// `d` and `v = J q̇`, and the force on the arm is `Jᵀ` of it — the step's
/// `q̇` with the face on, less the same step's with it off, over `dt`, is
/// `M⁻¹ Jᵀ F`. At rest, or on the x-wall, a damping rate read along the
/// wrong axis gave the same numbers; here `v·n = −0.02 m/s` while
/// `v_x = −0.067 m/s`.
#[test]
fn both_evaluations_of_law_48_agree_on_a_turned_face_in_motion() {
    use nalgebra::{Vector2, Vector3};
    let (mut s, model) = scene();
    let q0 = s.robot.q0.clone().unwrap();
    let th = 30f64.to_radians();
    let n = Vector3::new(th.cos(), th.sin(), 0.0);
    let t = Vector3::new(-th.sin(), th.cos(), 0.0);
    let (depth, v_n, v_t) = (0.002, -0.02, 0.1);
    let mut d = Data::new(&model);
    model::ee_jacobian(&model, &mut d, &q0);
    let p0 = d.ee_position;
    let v = n * v_n + t * v_t;
    let j = d.jacobian.fixed_view::<2, 2>(0, 0).into_owned();
    let qd0 = j.lu().solve(&Vector2::new(v.x, v.y)).unwrap();
    // 0.1 ms: the force changes by (G_E |v·n| + C_E |a·n|) dt ≈ 1e−4 N
    // over a step of a 0.2 N force (see below).
    s.timing.control_period = 1e-4;
    s.surface.point = Some((p0 + n * depth).into());
    s.surface.normal = n.into();
    (s.surface.stiffness, s.surface.damping) = (50.0, 5.0);
    s.robot.q0 = Some(q0.clone());
    s.robot.qd0 = Some(qd0.as_slice().to_vec());
    let step = |enabled: bool| {
        let mut s = s.clone();
        s.surface.enabled = enabled;
        let mut plant = adpsim::setup::build_plant(&s, PlantKind::Analytic, &model).unwrap();
        let o = plant.observation().clone();
        plant.step(&[0.0, 0.0]).unwrap();
        (o, qd(plant.observation()))
    };
    let (o, qd_on) = step(true);
    let (_, qd_off) = step(false);
    // The sensed force: G_E · 2 mm + C_E · 0.02 m/s = 0.1 + 0.1 N along n.
    let f = s.surface.stiffness * depth - s.surface.damping * v_n;
    assert!(o.contact);
    assert!((o.force - n * f).norm() < 1e-12, "{} vs {}", o.force, n * f);
    // The force on the arm. Over the step F changes at
    // Ḟ = −G_E v·n − C_E a·n: |G_E v·n| = 1 N/s, and a·n (from M⁻¹ Jᵀ F and
    // the tip's centripetal part, |q̇|² L ≈ 0.05 m/s²) under 0.5 m/s², so
    // the mean force is F (1 ± ½ |Ḟ| dt / F) = F (1 ± 1e−3); the two runs'
    // states part by q̈ dt² (1e−8 rad), far below that. A wrong damping
    // rate (v_x for v·n) is off by C_E |v_x − v·n| = 0.23 N, 117 %.
    let got = (&qd_on - &qd_off) / s.timing.control_period;
    let jf = DVector::from_iterator(2, (0..2).map(|i| d.jacobian.column(i).dot(&(n * f))));
    let m = model::crba(&model, &mut d, &q0).clone();
    let want = m.cholesky().unwrap().solve(&jf);
    let rel = (&got - &want).amax() / want.amax();
    assert!(
        rel < 1e-3,
        "q̈ from the face {got} vs M⁻¹JᵀF {want}: {rel:.2e}"
    );
}
