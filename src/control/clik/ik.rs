//! Inverse kinematics: of the paper's task-space point (closed form for its
//! two-link arm) and of a pose in any [`TaskSpace`].

use super::{check_len, clamp_to_limits, damped_pinv_2, orientation_error, Dls, TaskSpace};
use crate::control::{ControlError, PoseSearchMiss};
use crate::model::{self, Data, Model};
use nalgebra::{UnitQuaternion, Vector3};

/// Inverse kinematics of a task-space point `(x, y)`: closed form for a
/// planar two-link arm (elbow on the side of `q_guess`), damped Newton
/// (Levenberg–Marquardt) from `q_guess` otherwise. Errors if the point is
/// not reached to 1e−9 m. Joint limits are not looked at (the paper's
/// start); [`inverse_kinematics_pose`] keeps to them.
pub fn inverse_kinematics(
    model: &Model,
    target: [f64; 2],
    q_guess: &[f64],
) -> Result<Vec<f64>, ControlError> {
    let mut data = Data::new(model);
    let n = model.dof();
    let residual = |data: &mut Data, q: &[f64]| {
        model::frame_kinematics(model, data, q);
        [
            data.ee_position.x - target[0],
            data.ee_position.y - target[1],
        ]
    };
    if let Some(q) = two_link_closed_form(model, target, q_guess) {
        let r = residual(&mut data, &q);
        if r[0].hypot(r[1]) < 1e-9 {
            return Ok(q);
        }
    }
    let mut q = q_guess.to_vec();
    let mut step = vec![0.0; n];
    let mut lambda = 1e-6;
    for _ in 0..200 {
        let r = residual(&mut data, &q);
        let err = r[0].hypot(r[1]);
        if err < 1e-12 {
            break;
        }
        model::frame_jacobian(model, &mut data, &q);
        damped_pinv_2(&data.jacobian, lambda, r, &mut step);
        let trial: Vec<f64> = q.iter().zip(&step).map(|(q, s)| q - s).collect();
        let rt = residual(&mut data, &trial);
        if rt[0].hypot(rt[1]) < err {
            q = trial;
            lambda = (lambda * 0.3).max(1e-12);
        } else {
            lambda *= 10.0;
        }
    }
    let r = residual(&mut data, &q);
    if r[0].hypot(r[1]) < 1e-9 {
        Ok(q)
    } else {
        Err(ControlError::OutOfReach {
            target,
            miss: r[0].hypot(r[1]),
        })
    }
}

/// Closed-form IK when the model is a planar 2-link arm with parallel
/// vertical axes (link lengths read from the model).
fn two_link_closed_form(model: &Model, target: [f64; 2], q_guess: &[f64]) -> Option<Vec<f64>> {
    if model.dof() != 2 {
        return None;
    }
    let z = nalgebra::Vector3::z();
    let planar = model.joints.iter().all(|j| {
        (j.origin.rotation * j.axis.into_inner() - z).norm() < 1e-12
            && j.origin.translation.vector.z.abs() < 1e-12
    }) && model.joints[1].origin.translation.vector.y.abs() < 1e-12
        && model.ee.offset.y.abs() < 1e-12
        && model.joints[0].origin.translation.vector.norm() < 1e-12;
    if !planar {
        return None;
    }
    let l1 = model.joints[1].origin.translation.vector.x;
    let l2 = model.ee.offset.x;
    let (x, y) = (target[0], target[1]);
    let c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if !(-1.0..=1.0).contains(&c2) {
        return None;
    }
    let sign = if q_guess.get(1).copied().unwrap_or(1.0) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let q2 = sign * c2.acos();
    let q1 = y.atan2(x) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
    Some(vec![q1, q2])
}

/// What a pose's residual leaves: the task rows of `[p(q) − p; −e_o]` and
/// the position and orientation misses in them (m, rad).
#[derive(Debug, Clone, Copy)]
struct Miss {
    rows: [f64; 6],
    position: f64,
    orientation: f64,
}

impl Miss {
    fn cost(&self) -> f64 {
        self.rows.iter().map(|v| v * v).sum()
    }

    fn reached(&self, tol: f64) -> bool {
        self.position < tol && self.orientation < tol
    }
}

/// The pose problem and its buffers.
struct PoseIk<'a> {
    model: &'a Model,
    task: TaskSpace,
    p: [f64; 3],
    r: UnitQuaternion<f64>,
    data: Data,
    dls: Dls,
    step: Vec<f64>,
    trial: Vec<f64>,
}

impl PoseIk<'_> {
    /// The residual at `q`; leaves `q`'s frame Jacobian in `data`.
    fn residual(&mut self, q: &[f64]) -> Miss {
        model::frame_jacobian6(self.model, &mut self.data, q);
        let e_o = if self.task.orientation() {
            orientation_error(&self.r, &self.data.ee_orientation())
        } else {
            Vector3::zeros()
        };
        let mut e = [0.0; 6];
        for i in 0..3 {
            e[i] = self.data.ee_position[i] - self.p[i];
            e[3 + i] = -e_o[i];
        }
        let mut miss = Miss {
            rows: [0.0; 6],
            position: 0.0,
            orientation: self.task.orientation_error_norm(&e_o),
        };
        for (i, &row) in self.task.rows().iter().enumerate() {
            miss.rows[i] = e[row];
            if row < 3 {
                miss.position += e[row] * e[row];
            }
        }
        miss.position = miss.position.sqrt();
        miss
    }

    /// Load `q`'s Jacobian (in `data`) and solve `step = J_a† rhs + N_a z`
    /// with the joints at a limit kept from moving out by the update `q −
    /// step`.
    fn solve_pinned(&mut self, q: &[f64], lambda: f64, rhs: &[f64], z: Option<&[f64]>) {
        self.dls.load(&self.data.frame_jacobian);
        self.dls
            .solve_within_limits(self.model, q, -1.0, lambda, rhs, z, &mut self.step);
    }

    /// Levenberg–Marquardt from `q` (in the limits) in place, up to `iters`
    /// iterations; the miss left.
    fn newton(&mut self, q: &mut Vec<f64>, iters: usize) -> Miss {
        let n = q.len();
        let mut lambda = 1e-6;
        let mut miss = self.residual(q);
        for _ in 0..iters {
            if miss.reached(1e-12) {
                break;
            }
            let rows = miss.rows;
            self.solve_pinned(q, lambda, &rows, None);
            for k in 0..n {
                self.trial[k] = clamp_to_limits(self.model, k, q[k] - self.step[k]);
            }
            let trial = std::mem::take(&mut self.trial);
            let next = self.residual(&trial);
            self.trial = trial;
            if next.cost() < miss.cost() {
                std::mem::swap(q, &mut self.trial);
                miss = next;
                lambda = (lambda * 0.3).max(1e-12);
            } else {
                // Back to q's Jacobian for the next try.
                miss = self.residual(q);
                lambda *= 10.0;
                if lambda > 1e8 {
                    break;
                }
            }
        }
        miss
    }
}

impl<'a> PoseIk<'a> {
    /// The problem of the pose `(p, r)` in the rows of `task`; `r = None`:
    /// the tool frame's orientation at `q_at`.
    fn new(
        model: &'a Model,
        task: TaskSpace,
        p: [f64; 3],
        r: Option<UnitQuaternion<f64>>,
        q_at: &[f64],
    ) -> Self {
        let n = model.dof();
        let mut data = Data::new(model);
        let r = r.unwrap_or_else(|| {
            model::frame_kinematics(model, &mut data, q_at);
            data.ee_orientation()
        });
        Self {
            model,
            task,
            p,
            r,
            data,
            dls: Dls::new(task, n),
            step: vec![0.0; n],
            trial: vec![0.0; n],
        }
    }

    /// Newton from `start` clamped into the limits; once the pose is reached
    /// to 1e−9 on a redundant arm, the slide along its self-motion towards
    /// `rest`. The pose and its miss, reached or not.
    fn solve(&mut self, start: &[f64], rest: &[f64]) -> (Vec<f64>, Miss) {
        let model = self.model;
        let n = model.dof();
        let mut q: Vec<f64> = (0..n)
            .map(|k| clamp_to_limits(model, k, start[k]))
            .collect();
        let miss = self.newton(&mut q, 500);
        if !miss.reached(1e-9) || n <= self.task.dim() {
            return (q, miss);
        }
        let dist = |q: &[f64]| -> f64 {
            q.iter()
                .zip(rest)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        let zero = [0.0; 6];
        let mut pull = vec![0.0; n];
        let mut kept = miss;
        for _ in 0..100 {
            // step = N (½ (q − rest)), so q − step moves half-way along
            // the self-motion's tangent.
            self.residual(&q);
            for k in 0..n {
                pull[k] = 0.5 * (q[k] - rest[k]);
            }
            self.solve_pinned(&q, 1e-12, &zero, Some(&pull));
            let mut next: Vec<f64> = (0..n)
                .map(|k| clamp_to_limits(model, k, q[k] - self.step[k]))
                .collect();
            let miss = self.newton(&mut next, 50);
            let (d, d_next) = (dist(&q), dist(&next));
            if !miss.reached(1e-9) || d_next >= d {
                break;
            }
            q = next;
            kept = miss;
            if d - d_next < 1e-9 * (1.0 + d) {
                break;
            }
        }
        (q, kept)
    }
}

/// Inverse kinematics of a pose in the rows of `task`: the end-effector
/// point at `p` (m, world; a planar task reads `x, y` only) and, for a task
/// with orientation rows, the tool frame at `r` (`None`: its orientation at
/// `q_guess`).
///
/// Levenberg–Marquardt (damped least-squares steps) from `q_guess` clamped
/// into the joint limits; a joint at a limit that a step would take further
/// is pinned for that step and every trial is clamped into the limits, so
/// the answer keeps to them. A redundant arm (more joints than task rows)
/// then moves along its self-motion towards `q_guess`: half the null-space
/// projection of `q_guess − q` a round, Newton back onto the pose, kept
/// while the pose holds and `|q − q_guess|` shrinks. Errors
/// ([`ControlError::PoseOutOfReach`], naming both misses) unless the pose is
/// reached to 1e−9 m and 1e−9 rad. One seed: a local method, it can miss a
/// pose that exists (a limit in the way); [`inverse_kinematics_pose_search`]
/// tries more.
pub fn inverse_kinematics_pose(
    model: &Model,
    task: TaskSpace,
    p: [f64; 3],
    r: Option<UnitQuaternion<f64>>,
    q_guess: &[f64],
) -> Result<Vec<f64>, ControlError> {
    check_len("q_guess", model.dof(), q_guess.len())?;
    let (q, miss) = PoseIk::new(model, task, p, r, q_guess).solve(q_guess, q_guess);
    if !miss.reached(1e-9) {
        return Err(ControlError::PoseOutOfReach {
            target: p,
            position_miss: miss.position,
            orientation_miss: task.orientation().then_some(miss.orientation),
        });
    }
    Ok(q)
}

/// How many seeded random starts [`inverse_kinematics_pose_search`] tries
/// after its first seed. If a share `f` of the joint box leads the solver
/// to a pose, all of them miss with probability `(1 − f)³²`: 3.4 % at
/// `f = 0.1`, 8e−4 at `f = 0.2` (arm7's share and a try's cost:
/// docs/scheme.md §6); the search runs once, when a model loads.
pub const POSE_SEARCH_RESTARTS: usize = 32;

/// The seed of the random starts' generator (ChaCha8): fixed, so a search
/// gives the same pose every time.
const POSE_SEARCH_SEED: u64 = 25;

/// [`inverse_kinematics_pose`] from several seeds, for a start pose that
/// exists but that one seed misses. First from `q_mid` (the middle of the
/// joint ranges, `Model::q0` as loaded): its pose, if reached, is the
/// answer, as one seed gives it. Else from [`POSE_SEARCH_RESTARTS`] starts
/// drawn uniformly inside the limits (a joint without limits in
/// `[−π, π]`) by ChaCha8 from a fixed seed, each sliding along a redundant
/// arm's self-motion towards `q_mid`; of the poses reached, the one nearest
/// `q_mid` in `√Σ ((q_k − q_mid,k) / range_k)²` (`range_k` the joint's
/// span, 2π without limits), the earliest of equals. Every try runs, so
/// the answer does not hang on which try succeeds first, and the same
/// arguments give the same pose bit for bit.
///
/// Errors ([`ControlError::PoseNotFound`]) unless some try reaches the pose
/// to 1e−9 m and 1e−9 rad, naming the tries, the closest pose (least sum of
/// squared misses, m and rad alike) with its misses, and the joints at a
/// limit there.
pub fn inverse_kinematics_pose_search(
    model: &Model,
    task: TaskSpace,
    p: [f64; 3],
    r: Option<UnitQuaternion<f64>>,
    q_mid: &[f64],
) -> Result<Vec<f64>, ControlError> {
    let n = model.dof();
    check_len("q_mid", n, q_mid.len())?;
    let mut ik = PoseIk::new(model, task, p, r, q_mid);
    let (first, miss) = ik.solve(q_mid, q_mid);
    if miss.reached(1e-9) {
        return Ok(first);
    }
    let mut closest = (first, miss);
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut seeds = 1;
    for seed in restart_seeds(model) {
        seeds += 1;
        let (q, miss) = ik.solve(&seed, q_mid);
        if miss.reached(1e-9) {
            let d = scaled_distance(model, &q, q_mid);
            if best.as_ref().is_none_or(|(_, b)| d < *b) {
                best = Some((q, d));
            }
        } else if miss.cost() < closest.1.cost() {
            closest = (q, miss);
        }
    }
    if let Some((q, _)) = best {
        return Ok(q);
    }
    let (q, miss) = closest;
    let at_limits = (0..n)
        .filter_map(|k| {
            let (lo, hi) = model.joints[k].limits?;
            let tol = 1e-9 * (hi - lo).max(1.0);
            let side = if q[k] <= lo + tol {
                ("lower", lo)
            } else if q[k] >= hi - tol {
                ("upper", hi)
            } else {
                return None;
            };
            Some(format!(
                "`{}` at its {} limit {}",
                model.joints[k].name, side.0, side.1
            ))
        })
        .collect();
    Err(ControlError::PoseNotFound(Box::new(PoseSearchMiss {
        target: p,
        seeds,
        position_miss: miss.position,
        orientation_miss: task.orientation().then_some(miss.orientation),
        closest: q,
        at_limits,
    })))
}

/// Joint `k`'s lower end and span: its limits, or `[−π, π]` without.
fn joint_span(model: &Model, k: usize) -> (f64, f64) {
    use std::f64::consts::{PI, TAU};
    model.joints[k]
        .limits
        .map_or((-PI, TAU), |(lo, hi)| (lo, hi - lo))
}

/// `√Σ ((a_k − b_k) / span_k)²`: a joint distance in which each joint's
/// whole range counts alike.
fn scaled_distance(model: &Model, a: &[f64], b: &[f64]) -> f64 {
    (0..a.len())
        .map(|k| ((a[k] - b[k]) / joint_span(model, k).1).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The [`POSE_SEARCH_RESTARTS`] random starts, in order: uniform in each
/// joint's span, from ChaCha8 seeded with [`POSE_SEARCH_SEED`].
fn restart_seeds(model: &Model) -> Vec<Vec<f64>> {
    use rand::{RngCore, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(POSE_SEARCH_SEED);
    (0..POSE_SEARCH_RESTARTS)
        .map(|_| {
            (0..model.dof())
                .map(|k| {
                    // 53 bits of one draw, uniform in [0, 1): fixed by
                    // ChaCha8's stream alone (rand's float sampling may
                    // change between its versions).
                    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    let (lo, width) = joint_span(model, k);
                    lo + u * width
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each joint's whole range counts 1 in the distance, 2π for a joint
    /// without limits; the restarts lie inside the limits, in `[−π, π)`
    /// without.
    #[test]
    fn the_restarts_and_the_distance_follow_each_joints_range() {
        let mut m = crate::model::Model::from_urdf_str_with_tip(
            include_str!("../../../urdf/arm7.urdf"),
            None,
            Some("tool"),
        )
        .unwrap();
        m.joints[2].limits = None;
        let mid = vec![0.1; 7];
        for k in 0..7 {
            let span = m.joints[k]
                .limits
                .map_or(std::f64::consts::TAU, |(lo, hi)| hi - lo);
            let mut q = mid.clone();
            q[k] += 0.5 * span;
            assert!(
                (scaled_distance(&m, &q, &mid) - 0.5).abs() < 1e-15,
                "joint {k}"
            );
        }
        let seeds = restart_seeds(&m);
        assert_eq!(seeds.len(), POSE_SEARCH_RESTARTS);
        for seed in &seeds {
            for (j, q) in m.joints.iter().zip(seed) {
                let (lo, hi) = j
                    .limits
                    .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI));
                assert!(lo <= *q && *q < hi, "{}: {q}", j.name);
            }
        }
        // Spread over the range, not all at one end.
        let below = seeds.iter().filter(|s| s[2] < 0.0).count();
        assert!((4..=28).contains(&below), "{below}");
    }

    /// A tool-down pose behind arm7's base: the middle seed misses it, the
    /// restarts reach it on several branches, and the search keeps the one
    /// nearest the middle (not the first reached, not the last).
    #[test]
    fn the_search_keeps_the_reached_pose_nearest_the_middle() {
        let m = crate::model::Model::from_urdf_str_with_tip(
            include_str!("../../../urdf/arm7.urdf"),
            None,
            Some("tool"),
        )
        .unwrap();
        let task = TaskSpace::Spatial { orientation: true };
        let (p, r) = (
            [-0.4, 0.0, 0.4],
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let mid = m.q0.clone();
        assert!(inverse_kinematics_pose(&m, task, p, Some(r), &mid).is_err());
        let mut ik = PoseIk::new(&m, task, p, Some(r), &mid);
        let reached: Vec<(Vec<f64>, f64)> = restart_seeds(&m)
            .iter()
            .map(|seed| ik.solve(seed, &mid))
            .filter(|(_, miss)| miss.reached(1e-9))
            .map(|(q, _)| {
                let d = scaled_distance(&m, &q, &mid);
                (q, d)
            })
            .collect();
        let nearest = reached.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let (first, last) = (&reached[0], &reached[reached.len() - 1]);
        assert!(first.1 > nearest.1 && last.1 > nearest.1, "{reached:?}");
        let q = inverse_kinematics_pose_search(&m, task, p, Some(r), &mid).unwrap();
        assert_eq!(q, nearest.0);
    }
}
