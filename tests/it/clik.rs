//! CLIK over a chosen task space ([`TaskSpace`]): the tool frame's 6-D
//! Jacobian against finite differences of the kinematics, the orientation
//! error, the rate at which the task error decays, the null-space posture
//! term, the joint limits, and the inverse kinematics of a pose. References
//! are written here from the equations (docs/scheme.md § 6), not taken from
//! the block's own helpers.

use adpsim::control::clik::{
    inverse_kinematics_pose, orientation_error, Clik, ClikConfig, ClikTarget, TaskSpace,
};
use adpsim::control::ControlError;
use adpsim::model::{self, Data, Model};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use std::sync::Arc;

use crate::common;
use common::Rng;

const DT: f64 = 1e-3;
/// arm7's "ready" pose (scenarios/arm7_hold.toml).
const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

fn urdf(name: &str) -> String {
    format!("{}/urdf/{name}.urdf", env!("CARGO_MANIFEST_DIR"))
}

fn arm7_to(tip: &str) -> Arc<Model> {
    Arc::new(Model::from_urdf_file_with_tip(urdf("arm7"), Some(tip)).unwrap())
}

fn arm7() -> Arc<Model> {
    arm7_to("tool")
}

fn three_link() -> Arc<Model> {
    Arc::new(Model::from_urdf_file(urdf("three_link_planar")).unwrap())
}

/// The tool frame's position and orientation at `q`.
fn pose(m: &Model, q: &[f64]) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let mut d = Data::new(m);
    model::forward_kinematics(m, &mut d, q);
    (d.ee_position, d.ee_orientation())
}

/// The task rows of the 6-D Jacobian at `q`, m × n.
fn task_jacobian(m: &Model, task: TaskSpace, q: &[f64]) -> DMatrix<f64> {
    let mut d = Data::new(m);
    model::ee_frame_jacobian(m, &mut d, q);
    let rows = task.rows();
    DMatrix::from_fn(rows.len(), m.dof(), |i, k| d.frame_jacobian[(rows[i], k)])
}

/// The task rows of `[p(q) − p_r; e_o]`, `e_o = log(R_r R(q)ᵀ)`.
fn task_error(
    m: &Model,
    task: TaskSpace,
    q: &[f64],
    p_r: &Vector3<f64>,
    r_r: &UnitQuaternion<f64>,
) -> DVector<f64> {
    let (p, r) = pose(m, q);
    let dp = p - p_r;
    let e_o = orientation_error(r_r, &r);
    let full = [dp.x, dp.y, dp.z, e_o.x, e_o.y, e_o.z];
    DVector::from_iterator(task.dim(), task.rows().iter().map(|&i| full[i]))
}

fn in_limits(m: &Model, q: &[f64]) -> bool {
    m.joints.iter().zip(q).all(|(j, &v)| match j.limits {
        Some((lo, hi)) => (lo..=hi).contains(&v),
        None => true,
    })
}

/// A random configuration inside the limits, `margin` (rad) clear of them.
fn random_q(m: &Model, rng: &mut Rng, margin: f64) -> Vec<f64> {
    m.joints
        .iter()
        .map(|j| {
            let (lo, hi) = j.limits.unwrap_or((-3.0, 3.0));
            rng.uniform(lo + margin, hi - margin)
        })
        .collect()
}

// ------------------------------------------------------ the 6-D Jacobian ----

/// Each column of the tool frame's 6-D Jacobian against central differences
/// of forward kinematics: the point's motion `(p(q + h e_j) − p(q − h e_j)) /
/// 2h` and the frame's, `log(R(q + h e_j) R(q − h e_j)ᵀ) / 2h` (world). On
/// arm7 to its tool (seven revolute joints) and to its left finger (the
/// prismatic finger joint: an angular column of 0, a linear one along its
/// axis).
#[test]
fn frame_jacobian_columns_are_the_derivatives_of_forward_kinematics() {
    let mut rng = Rng(3);
    for tip in ["tool", "leftfinger"] {
        let m = arm7_to(tip);
        let n = m.dof();
        let mut d = Data::new(&m);
        for _ in 0..20 {
            let q = random_q(&m, &mut rng, 0.0);
            model::ee_frame_jacobian(&m, &mut d, &q);
            let h = 1e-6;
            for j in 0..n {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[j] += h;
                qm[j] -= h;
                let (pp, rp) = pose(&m, &qp);
                let (pm, rm) = pose(&m, &qm);
                let dv = (pp - pm) / (2.0 * h);
                let dw = orientation_error(&rp, &rm) / (2.0 * h);
                let col = d.frame_jacobian.column(j);
                // Central differences: O(h²) ≈ 1e−12 truncation (third
                // derivatives ≤ ~1 m) plus ε/h ≈ 2e−10 round-off.
                for r in 0..3 {
                    assert!(
                        (col[r] - dv[r]).abs() < 1e-8,
                        "{tip} q = {q:?} joint {j} row {r}: {} vs {}",
                        col[r],
                        dv[r]
                    );
                    assert!(
                        (col[r + 3] - dw[r]).abs() < 1e-8,
                        "{tip} q = {q:?} joint {j} row {}: {} vs {}",
                        r + 3,
                        col[r + 3],
                        dw[r]
                    );
                    assert_eq!(col[r], d.jacobian[(r, j)]);
                }
            }
            if tip == "leftfinger" {
                let w = d.frame_jacobian.fixed_view::<3, 1>(3, n - 1).norm();
                assert_eq!(w, 0.0, "a prismatic joint turns nothing");
            }
        }
    }
}

// ------------------------------------------------ the orientation error ----

#[test]
fn orientation_error_is_the_world_rotation_vector_from_r_to_r_r() {
    let mut rng = Rng(5);
    for _ in 0..50 {
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
        ));
        let axis = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        )
        .normalize();
        // Exact: R_r = exp(θ a) R (turned about the world axis a) gives
        // e_o = θ a, for any angle below π.
        let theta = rng.uniform(0.0, 3.0);
        let r_r = UnitQuaternion::from_scaled_axis(axis * theta) * r;
        let e = orientation_error(&r_r, &r);
        assert!((e - axis * theta).norm() < 1e-12, "{e} vs {}", axis * theta);
        // Small, in the body: R_r = R exp(ω) gives e_o = R ω (ω rotated into
        // the world), exactly (R exp(ω) Rᵀ = exp(R ω)).
        let w = axis * 1e-3;
        let r_r = r * UnitQuaternion::from_scaled_axis(w);
        let e = orientation_error(&r_r, &r);
        assert!((e - r * w).norm() < 1e-15, "{e} vs {}", r * w);
        // And not ω itself, where R turns it.
        if (r * w - w).norm() > 1e-5 {
            assert!((e - w).norm() > 1e-6);
        }
    }
}

/// Through the block: CLIK's reported orientation error at the first step
/// is the angle between the target and the start, and its first rate turns
/// the tool about that axis, at `K_f` times the angle (J q̇ = u to the order
/// of ρ).
#[test]
fn clik_turns_the_tool_towards_the_target_about_the_error_axis() {
    let m = arm7();
    let task = TaskSpace::Spatial { orientation: true };
    let cfg = ClikConfig {
        rho: 1e-12,
        ..ClikConfig::default()
    };
    let (p0, r0) = pose(&m, &READY);
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let theta = 0.02;
    let r_r = UnitQuaternion::from_scaled_axis(axis * theta) * r0;
    let mut c = Clik::with_task(m.clone(), cfg, task, DT, READY.to_vec()).unwrap();
    let out = c.step(&ClikTarget::pose([p0.x, p0.y, p0.z], Some(r_r)));
    assert!((out.orientation_error - theta).abs() < 1e-12);
    let j = task_jacobian(&m, task, &READY);
    let v = j * DVector::from_column_slice(out.qd_r);
    let w = Vector3::new(v[3], v[4], v[5]);
    let want = axis * (cfg.kf * theta);
    assert!((w - want).norm() < 1e-6 * want.norm(), "{w} vs {want}");
    assert!(v.rows(0, 3).norm() < 1e-6 * want.norm(), "{v}");
}

// ---------------------------------------------- decay at the CLIK rate ----

/// With a fixed target pose, explicit Euler of `ė = −K_f e` through `q`
/// makes the task error contract by `1 − K_f dt` a step; `track` returns the
/// largest deviation from that per step relative to the error, and the error
/// after 100 steps over the first.
fn decay(m: &Arc<Model>, task: TaskSpace, q0: &[f64], posture: Option<&[f64]>) -> (f64, f64) {
    let cfg = ClikConfig::default();
    let (p0, r0) = pose(m, q0);
    // A target 1 mm and (with orientation) 1 mrad away.
    let p_r = p0 + Vector3::new(0.0008, -0.0006, 0.0004);
    let r_r = UnitQuaternion::from_scaled_axis(Vector3::new(0.0006, 0.0008, -0.0005)) * r0;
    let mut c = Clik::with_task(m.clone(), cfg, task, DT, q0.to_vec()).unwrap();
    if let Some(q) = posture {
        c.set_posture(q).unwrap();
    }
    assert!(c.has_null_space_term());
    let target = ClikTarget::pose([p_r.x, p_r.y, p_r.z], Some(r_r));
    let contraction = 1.0 - cfg.kf * DT;
    let mut errs: Vec<DVector<f64>> = Vec::new();
    for _ in 0..101 {
        let out = c.step(&target);
        errs.push(task_error(m, task, out.q_r, &p_r, &r_r));
    }
    let worst = errs
        .windows(2)
        .map(|w| (&w[1] - &w[0] * contraction).norm() / w[0].norm())
        .fold(0.0, f64::max);
    (worst, errs[100].norm() / errs[0].norm())
}

#[test]
fn arm7_pose_error_decays_at_the_clik_rate_in_six_rows() {
    // 6 rows, 7 joints: the posture term acts (posture = the start).
    let (worst, ratio) = decay(
        &arm7(),
        TaskSpace::Spatial { orientation: true },
        &READY,
        None,
    );
    // Left out by e⁺ = (1 − K_f dt) e: the curvature of the kinematics
    // over a step (~½ (K_f dt)² |e|/ℓ), the log map's second order in the
    // orientation rows (~K_f dt |e_o|), and ρ/σ² K_f dt of the damping: each
    // ≤ ~1e−6 |e| here (measured 2.6e−6 in all); 1e−5 is 3000 times below
    // the contraction K_f dt = 0.03 itself.
    assert!(worst < 1e-5, "{worst:.3e}");
    let contraction = 1.0 - ClikConfig::default().kf * DT;
    let want = contraction.powi(100);
    assert!((ratio / want - 1.0).abs() < 1e-4, "{ratio} vs {want}");
}

#[test]
fn three_link_point_error_decays_at_the_clik_rate_with_the_null_space_term_pulling() {
    // 2 rows, 3 joints: the posture term pulls 0.3 rad away from the start
    // all along, in the null space.
    let m = three_link();
    let q0 = [0.3, 1.2, -0.5];
    let post = [0.6, 1.0, -0.3];
    let (worst, ratio) = decay(&m, TaskSpace::PAPER, &q0, Some(&post));
    // As above plus the curvature of φ over the step's null-space motion
    // (k_p |q_post − q| dt ≈ 4e−4 rad a step), which is absolute and grows
    // relative to the shrinking error: measured 3.0e−5 |e| at worst (5e−6
    // at ρ = 1e−6 without the pull), 1e−4 bounds it; a posture term
    // outside the null space moves the point by ~k_p |q_post − q| ℓ dt
    // ≈ 1e−4 m a step, 100 % of the error.
    assert!(worst < 1e-4, "{worst:.3e}");
    let want = (1.0 - ClikConfig::default().kf * DT).powi(100);
    assert!((ratio / want - 1.0).abs() < 1e-3, "{ratio} vs {want}");
}

#[test]
fn three_link_point_and_angle_decay_at_the_clik_rate() {
    // Planar with orientation: 3 rows on 3 joints (no null space).
    let m = three_link();
    let task = TaskSpace::Planar { orientation: true };
    let q0 = [0.3, 1.2, -0.5];
    let cfg = ClikConfig::default();
    let (p0, r0) = pose(&m, &q0);
    let p_r = p0 + Vector3::new(0.0008, -0.0006, 0.0);
    let r_r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.001) * r0;
    let mut c = Clik::with_task(m.clone(), cfg, task, DT, q0.to_vec()).unwrap();
    assert!(!c.has_null_space_term());
    let target = ClikTarget::pose([p_r.x, p_r.y, 0.0], Some(r_r));
    let contraction = 1.0 - cfg.kf * DT;
    let mut prev: Option<DVector<f64>> = None;
    for _ in 0..100 {
        let out = c.step(&target);
        let e = task_error(&m, task, out.q_r, &p_r, &r_r);
        assert!((out.orientation_error - e[2].abs()).abs() < 1e-15);
        if let Some(p) = prev {
            let dev = (&e - &p * contraction).norm();
            assert!(dev < 1e-5 * p.norm(), "e = {e}, prev = {p}");
        }
        prev = Some(e);
    }
}

// ------------------------------------------------------ the null space ----

/// At the target pose (`u ≈ 0`) the step is the posture term alone, `q̇ =
/// N z`, and `J N z = ρ (J Jᵀ + ρ I)⁻¹ J z`: the task does not move, to
/// `ρ/σ_min²` of `|J z|`, while the joints do.
#[test]
fn the_null_space_term_does_not_move_the_task() {
    let cases: [(Arc<Model>, TaskSpace, Vec<f64>); 3] = [
        (
            arm7(),
            TaskSpace::Spatial { orientation: true },
            READY.to_vec(),
        ),
        (
            arm7(),
            TaskSpace::Spatial { orientation: false },
            READY.to_vec(),
        ),
        (three_link(), TaskSpace::PAPER, vec![0.3, 1.2, -0.5]),
    ];
    for (m, task, q0) in cases {
        let cfg = ClikConfig::default();
        let post: Vec<f64> = q0
            .iter()
            .enumerate()
            .map(|(k, q)| q + 0.2 * (-1f64).powi(k as i32))
            .collect();
        let z: Vec<f64> = post
            .iter()
            .zip(&q0)
            .map(|(a, b)| cfg.posture_gain * (a - b))
            .collect();
        let (p0, r0) = pose(&m, &q0);
        let mut c = Clik::with_task(m.clone(), cfg, task, DT, q0.clone()).unwrap();
        c.set_posture(&post).unwrap();
        let out = c.step(&ClikTarget::pose([p0.x, p0.y, p0.z], Some(r0)));
        let j = task_jacobian(&m, task, &q0);
        let qd = DVector::from_column_slice(out.qd_r);
        let jz = &j * DVector::from_column_slice(&z);
        let sv = j.singular_values();
        let smin = sv.min();
        let moved = (&j * &qd).norm();
        let bound = cfg.rho / (smin * smin) * jz.norm() + 1e-12;
        assert!(
            moved <= bound,
            "{task:?}: |J q̇| = {moved:.3e} > {bound:.3e}"
        );
        assert!(jz.norm() > 0.05, "the posture alone would move the task");
        assert!(qd.norm() > 0.05, "the joints move: |q̇| = {}", qd.norm());
    }
}

/// `N w = (I − J† J) w`, `J† = Jᵀ (J Jᵀ + ρ I)⁻¹`, at `q`.
fn null_projection(m: &Model, task: TaskSpace, q: &[f64], rho: f64, w: &[f64]) -> DVector<f64> {
    let j = task_jacobian(m, task, q);
    let k = j.nrows();
    let jj = &j * j.transpose() + DMatrix::identity(k, k) * rho;
    let w = DVector::from_column_slice(w);
    let y = jj.cholesky().unwrap().solve(&(&j * &w));
    &w - j.transpose() * y
}

/// Held at a fixed target, a redundant arm's configuration goes to the
/// posture within its self-motion: on the three-link arm (one-dimensional
/// self-motion) the null-space part of `q_post − q` decays (at about `k_p`,
/// 1/s: e^−8 in 8 s), `|q − q_post|` shrinks, and the point stays put.
/// Without the term (`posture_gain = 0`) nothing moves.
#[test]
fn the_null_space_term_draws_a_redundant_arm_towards_its_posture() {
    let m = three_link();
    let task = TaskSpace::PAPER;
    let q0 = [0.3, 1.2, -0.5];
    let post = [0.6, 1.0, -0.3];
    let (p0, _) = pose(&m, &q0);
    let target = ClikTarget::planar([p0.x, p0.y], [0.0, 0.0]);
    let dist = |q: &[f64]| {
        q.iter()
            .zip(&post)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let gap = |q: &[f64]| {
        let w: Vec<f64> = post.iter().zip(q).map(|(a, b)| a - b).collect();
        null_projection(&m, task, q, 1e-6, &w).norm()
    };
    for gain in [1.0, 0.0] {
        let cfg = ClikConfig {
            posture_gain: gain,
            ..ClikConfig::default()
        };
        let mut c = Clik::with_task(m.clone(), cfg, task, DT, q0.to_vec()).unwrap();
        c.set_posture(&post).unwrap();
        let mut q = q0.to_vec();
        for _ in 0..8000 {
            q = c.step(&target).q_r.to_vec();
        }
        let (p, _) = pose(&m, &q);
        // The point lags what the null-space motion leaks into the task:
        // ρ/σ² |J z| / K_f ≈ 3e−8 m from the damping, and the curvature
        // over a step, ½ ℓ |Δq_N|² / (K_f dt) ≤ 4e−7 m (|Δq_N| ≤ k_p |N
        // (q_post − q)| dt ≤ 1.5e−4 rad, ℓ ≤ 1 m); measured 5e−8 m.
        assert!(
            (p - p0).xy().norm() < 1e-6,
            "the point moved: {}",
            (p - p0).xy().norm()
        );
        if gain > 0.0 {
            assert!(gap(&q) < 1e-2 * gap(&q0), "{} vs {}", gap(&q), gap(&q0));
            assert!(dist(&q) < dist(&q0) - 0.01);
        } else {
            assert!(dist(&q) == dist(&q0), "{q:?}");
        }
    }
}

// ------------------------------------------------------ joint limits ----

/// The three-link arm with `limits` (rad), joint by joint.
fn three_link_limited(limits: [(f64, f64); 3]) -> Arc<Model> {
    let mut text = std::fs::read_to_string(urdf("three_link_planar")).unwrap();
    let full = r#"<limit lower="-3.14159" upper="3.14159""#;
    assert_eq!(text.matches(full).count(), 3);
    for (lo, hi) in limits {
        text = text.replacen(full, &format!(r#"<limit lower="{lo}" upper="{hi}" "#), 1);
    }
    let m = Model::from_urdf_str(&text, None).unwrap();
    for (j, l) in m.joints.iter().zip(limits) {
        assert_eq!(j.limits, Some(l));
    }
    Arc::new(m)
}

/// Whether every joint of `q` at a limit has a rate that does not point
/// out of it.
fn no_rate_out_at_limits(m: &Model, q: &[f64], qd: &[f64]) -> bool {
    m.joints.iter().enumerate().all(|(k, j)| {
        let (lo, hi) = j.limits.unwrap();
        !((q[k] == hi && qd[k] > 0.0) || (q[k] == lo && qd[k] < 0.0))
    })
}

/// A point out of reach, in a direction the joints' limits (±0.5 rad) keep
/// the arm from facing: the point (0, 1.2) m, 1.2 m away at 90°, while the
/// arm reaches 1.0 m and turns at most 1.5 rad in all. Every joint goes to
/// its upper limit and stops there (rate exactly 0), none beyond at any
/// step, and the tip ends at the pose of all three at the limit.
#[test]
fn a_point_out_of_reach_drives_the_joints_to_their_limits_and_no_further() {
    let m = three_link_limited([(-0.5, 0.5); 3]);
    let mut c = Clik::new(m.clone(), ClikConfig::default(), DT, vec![0.0, 0.1, -0.1]).unwrap();
    let target = ClikTarget::planar([0.0, 1.2], [0.0, 0.0]);
    let mut last = None;
    for _ in 0..3000 {
        let out = c.step(&target);
        assert!(in_limits(&m, out.q_r), "{:?}", out.q_r);
        assert!(
            no_rate_out_at_limits(&m, out.q_r, out.qd_r),
            "{:?} {:?}",
            out.q_r,
            out.qd_r
        );
        last = Some((out.q_r.to_vec(), out.qd_r.to_vec(), out.p));
    }
    let (q, qd, p) = last.unwrap();
    assert_eq!(q, [0.5; 3]);
    assert_eq!(qd, [0.0; 3]);
    let (p_lim, _) = pose(&m, &[0.5; 3]);
    assert_eq!([p[0], p[1]], [p_lim.x, p_lim.y]);
}

/// arm7 sent 2 m above its base (it reaches ~1.2 m) at the default gains:
/// the pseudo-inverse near the stretched singularity asks for large rates
/// and the arm wanders, several joints hitting their limits; at no step is
/// a joint outside its limits or at a limit with a rate pointing out.
#[test]
fn arm7_driven_out_of_reach_never_leaves_its_joint_limits() {
    let m = arm7();
    let task = TaskSpace::Spatial { orientation: false };
    let mut c =
        Clik::with_task(m.clone(), ClikConfig::default(), task, DT, READY.to_vec()).unwrap();
    let target = ClikTarget::pose([0.0, 0.0, 2.0], None);
    let mut hit = [false; 7];
    for _ in 0..3000 {
        let out = c.step(&target);
        assert!(in_limits(&m, out.q_r), "{:?}", out.q_r);
        assert!(
            no_rate_out_at_limits(&m, out.q_r, out.qd_r),
            "{:?} {:?}",
            out.q_r,
            out.qd_r
        );
        for (k, j) in m.joints.iter().enumerate() {
            let (lo, hi) = j.limits.unwrap();
            hit[k] |= out.q_r[k] == lo || out.q_r[k] == hi;
        }
    }
    let hits = hit.iter().filter(|&&h| h).count();
    assert!(hits >= 3, "joints that reached a limit: {hit:?}");
}

/// The three-link arm with its middle joint limited to ±0.2 rad, sent to a
/// point that it reaches only with that joint at its limit: the joint stops
/// there, and the other two take over its share of the task, so the point
/// is still reached (at the CLIK rate once the joint is pinned).
#[test]
fn a_joint_pinned_at_its_limit_leaves_the_task_to_the_others() {
    let m = three_link_limited([(-3.0, 3.0), (-0.2, 0.2), (-3.0, 3.0)]);
    let q0 = [0.0, 0.1, 0.3];
    // Reached by q = [−0.4, 0.2, 1.2]: joint 2 at its upper limit.
    let (p_goal, _) = pose(&m, &[-0.4, 0.2, 1.2]);
    let target = ClikTarget::planar([p_goal.x, p_goal.y], [0.0, 0.0]);
    // Without the posture term (that would hold joint 2 back anyway).
    let cfg = ClikConfig {
        posture_gain: 0.0,
        ..ClikConfig::default()
    };
    // Unlimited, the path bends joint 2 past 0.2 rad: the limit binds.
    let mut free = Clik::new(three_link(), cfg, DT, q0.to_vec()).unwrap();
    let bent = (0..2000)
        .map(|_| free.step(&target).q_r[1])
        .fold(f64::MIN, f64::max);
    assert!(bent > 0.3, "{bent}");
    let mut c = Clik::new(m.clone(), cfg, DT, q0.to_vec()).unwrap();
    let mut last = None;
    for _ in 0..2000 {
        let out = c.step(&target);
        assert!(in_limits(&m, out.q_r));
        last = Some((out.q_r.to_vec(), out.qd_r.to_vec(), out.p));
    }
    let (q, qd, p) = last.unwrap();
    let miss = ((p[0] - p_goal.x).powi(2) + (p[1] - p_goal.y).powi(2)).sqrt();
    assert_eq!(q[1], 0.2, "{q:?}");
    assert_eq!(qd[1], 0.0);
    // 2 s at K_f = 30: e^−60 of the start, far below round-off.
    assert!(miss < 1e-9, "miss {miss:.3e} m at q = {q:?}");
}

// ------------------------------------------------- IK of a pose ----

#[test]
fn arm7_pose_ik_reaches_a_pose_to_1e9_near_the_guess() {
    let m = arm7();
    let task = TaskSpace::Spatial { orientation: true };
    let mut rng = Rng(11);
    for _ in 0..30 {
        let q_true = random_q(&m, &mut rng, 0.3);
        let q_guess: Vec<f64> = q_true
            .iter()
            .map(|q| q + rng.uniform(-0.15, 0.15))
            .collect();
        let (p, r) = pose(&m, &q_true);
        let q = inverse_kinematics_pose(&m, task, [p.x, p.y, p.z], Some(r), &q_guess)
            .unwrap_or_else(|e| panic!("{q_true:?} from {q_guess:?}: {e}"));
        let (pq, rq) = pose(&m, &q);
        assert!((pq - p).norm() < 1e-9, "{}", (pq - p).norm());
        assert!(orientation_error(&r, &rq).norm() < 1e-9);
        assert!(in_limits(&m, &q));
        // Near the guess: no farther than the pose's own configuration
        // (the answer is the nearest point of the self-motion through it,
        // locally).
        let d = |a: &[f64]| {
            a.iter()
                .zip(&q_guess)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!(d(&q) <= d(&q_true) + 1e-9, "{} vs {}", d(&q), d(&q_true));
    }
}

/// A planar point that the three-link arm, its middle joint limited to
/// ±0.2 rad, reaches; from guesses from which the unlimited arm's answer
/// bends that joint further, the answer keeps to the limits, to 1e−9 m,
/// with the angle too.
#[test]
fn pose_ik_keeps_to_the_joint_limits() {
    let m = three_link_limited([(-3.0, 3.0), (-0.2, 0.2), (-3.0, 3.0)]);
    let q_true = [-0.4, 0.2, 1.2];
    let (p, r) = pose(&m, &q_true);
    let guesses = [
        [0.0, 0.5, 0.3],
        [-1.0, 0.0, 2.0],
        [0.3, 0.1, 0.0],
        [-0.8, 0.6, 1.6],
    ];
    for task in [TaskSpace::PAPER, TaskSpace::Planar { orientation: true }] {
        let mut binds = 0;
        for guess in guesses {
            let free =
                inverse_kinematics_pose(&three_link(), task, [p.x, p.y, 0.0], Some(r), &guess)
                    .unwrap();
            binds += usize::from(free[1].abs() > 0.2);
            let q = inverse_kinematics_pose(&m, task, [p.x, p.y, 0.0], Some(r), &guess).unwrap();
            assert!(in_limits(&m, &q), "{task:?} from {guess:?}: {q:?}");
            let (pq, rq) = pose(&m, &q);
            assert!((pq - p).xy().norm() < 1e-9);
            if task.orientation() {
                assert!(orientation_error(&r, &rq).z.abs() < 1e-9);
            }
        }
        assert!(binds >= 2, "{task:?}: the limit binds from {binds} guesses");
    }
}

#[test]
fn pose_ik_out_of_reach_is_an_error_naming_the_misses() {
    let m = arm7();
    let (_, r) = pose(&m, &READY);
    let e = inverse_kinematics_pose(
        &m,
        TaskSpace::Spatial { orientation: true },
        [2.0, 0.0, 0.5],
        Some(r),
        &READY,
    )
    .unwrap_err();
    assert!(e.to_string().contains(" m and "), "{e}");
    match e {
        ControlError::PoseOutOfReach {
            target,
            position_miss,
            orientation_miss,
        } => {
            assert_eq!(target, [2.0, 0.0, 0.5]);
            assert!(position_miss > 0.5, "{position_miss}");
            assert!(orientation_miss.is_some());
        }
        other => panic!("{other}"),
    }
    let e = inverse_kinematics_pose(
        &m,
        TaskSpace::Spatial { orientation: false },
        [0.0, 0.0, 2.0],
        None,
        &READY,
    )
    .unwrap_err();
    assert!(!e.to_string().contains(" rad"), "{e}");
    assert!(matches!(
        e,
        ControlError::PoseOutOfReach {
            orientation_miss: None,
            ..
        }
    ));
    let e = inverse_kinematics_pose(&m, TaskSpace::PAPER, [0.3, 0.0, 0.0], None, &[0.0; 3])
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::WrongLength {
                expected: 7,
                got: 3,
                ..
            }
        ),
        "{e}"
    );
}

// ------------------------------------------------------- the paper's ----

/// The paper's task (2 rows on its 2-joint arm: no null space) is solved as
/// before, bit for bit: the 2 × 2 system `J Jᵀ + ρ I` in closed form, as
/// written here, over a moving target (tests/it/pinned.rs pins the whole run).
#[test]
fn the_papers_two_rows_are_solved_in_closed_form_bit_for_bit() {
    let s = adpsim::scenario::Scenario::default();
    let m = adpsim::setup::load_model(&s).unwrap();
    let cfg = ClikConfig::default();
    let mut q = s.robot.q0.clone().unwrap();
    let mut c = Clik::new(m.clone(), cfg, DT, q.clone()).unwrap();
    assert!(!c.has_null_space_term());
    let mut d = Data::new(&m);
    for k in 0..500 {
        let t = k as f64 * DT;
        let (x_r, xr_dot) = ([0.3 - 0.05 * t, 0.5 + 0.02 * t], [-0.05, 0.02]);
        let out = c.step(&ClikTarget::planar(x_r, xr_dot));
        model::ee_jacobian(&m, &mut d, &q);
        let (j, p) = (&d.jacobian, d.ee_position);
        let v = [
            xr_dot[0] - cfg.kf * (p.x - x_r[0]),
            xr_dot[1] - cfg.kf * (p.y - x_r[1]),
        ];
        let (mut a, mut b, mut cc) = (cfg.rho, 0.0, cfg.rho);
        for k in 0..2 {
            a += j[(0, k)] * j[(0, k)];
            b += j[(0, k)] * j[(1, k)];
            cc += j[(1, k)] * j[(1, k)];
        }
        let det = a * cc - b * b;
        let y = [(cc * v[0] - b * v[1]) / det, (a * v[1] - b * v[0]) / det];
        let qd: Vec<f64> = (0..2)
            .map(|k| j[(0, k)] * y[0] + j[(1, k)] * y[1])
            .collect();
        assert_eq!(out.q_r, &q[..], "step {k}");
        assert_eq!(out.qd_r, &qd[..], "step {k}");
        assert_eq!(out.x, [p.x, p.y]);
        for k in 0..2 {
            q[k] += DT * qd[k];
        }
    }
}

/// The paper's two-link arm (links 0.5 m and 0.5 m, the URDF's) solved in
/// closed form takes the elbow on the side of the guess's `q_2`: for a
/// point at `r` from the base, `cos q_2 = (r² − l_1² − l_2²) / (2 l_1 l_2)`,
/// `q_2 = ±acos(…)` with the guess's sign (`+` for 0), `q_1 = atan2(y, x) −
/// atan2(l_2 sin q_2, l_1 + l_2 cos q_2)`. Both elbows reach the point, so
/// only this test tells a wrong choice.
#[test]
fn the_two_link_arm_keeps_the_elbow_of_its_guess() {
    use adpsim::control::clik::inverse_kinematics;
    let m = Model::from_urdf_file(urdf("two_link_planar")).unwrap();
    let (l1, l2) = (0.5, 0.5);
    let mut d = Data::new(&m);
    for target in [[0.3, 0.5], [0.6, -0.2], [-0.4, 0.3]] {
        let [x, y] = target;
        let c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        for (guess, sign) in [
            ([0.0, 1.0], 1.0),
            ([2.0, -0.3], -1.0),
            ([-1.0, 0.0], 1.0),
            ([0.5, -2.5], -1.0),
        ] {
            let q = inverse_kinematics(&m, target, &guess).unwrap();
            let q2 = sign * c2.acos();
            let q1 = y.atan2(x) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
            assert!(
                (q[0] - q1).abs() < 1e-12 && (q[1] - q2).abs() < 1e-12,
                "{target:?} from {guess:?}: {q:?}, want [{q1}, {q2}]"
            );
            model::forward_kinematics(&m, &mut d, &q);
            let miss = (d.ee_position.x - x).hypot(d.ee_position.y - y);
            assert!(miss < 1e-12, "{target:?}: misses by {miss}");
        }
    }
}
