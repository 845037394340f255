//! Inverse kinematics: of the paper's task-space point (closed form for its
//! two-link arm) and of a pose in any [`TaskSpace`].

use super::{check_len, clamp_to_limits, damped_pinv_2, orientation_error, Dls, TaskSpace};
use crate::control::ControlError;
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
/// reached to 1e−9 m and 1e−9 rad.
pub fn inverse_kinematics_pose(
    model: &Model,
    task: TaskSpace,
    p: [f64; 3],
    r: Option<UnitQuaternion<f64>>,
    q_guess: &[f64],
) -> Result<Vec<f64>, ControlError> {
    let n = model.dof();
    check_len("q_guess", n, q_guess.len())?;
    let mut data = Data::new(model);
    let r = match r {
        Some(r) => r,
        None => {
            model::frame_kinematics(model, &mut data, q_guess);
            data.ee_orientation()
        }
    };
    let mut ik = PoseIk {
        model,
        task,
        p,
        r,
        data,
        dls: Dls::new(task, n),
        step: vec![0.0; n],
        trial: vec![0.0; n],
    };
    let mut q: Vec<f64> = (0..n)
        .map(|k| clamp_to_limits(model, k, q_guess[k]))
        .collect();
    let miss = ik.newton(&mut q, 500);
    if !miss.reached(1e-9) {
        return Err(ControlError::PoseOutOfReach {
            target: p,
            position_miss: miss.position,
            orientation_miss: task.orientation().then_some(miss.orientation),
        });
    }
    if n > task.dim() {
        let dist = |q: &[f64]| -> f64 {
            q.iter()
                .zip(q_guess)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        let zero = [0.0; 6];
        let mut pull = vec![0.0; n];
        for _ in 0..100 {
            // step = N (½ (q − q_guess)), so q − step moves half-way along
            // the self-motion's tangent.
            ik.residual(&q);
            for k in 0..n {
                pull[k] = 0.5 * (q[k] - q_guess[k]);
            }
            ik.solve_pinned(&q, 1e-12, &zero, Some(&pull));
            let mut next: Vec<f64> = (0..n)
                .map(|k| clamp_to_limits(model, k, q[k] - ik.step[k]))
                .collect();
            let miss = ik.newton(&mut next, 50);
            let (d, d_next) = (dist(&q), dist(&next));
            if !miss.reached(1e-9) || d_next >= d {
                break;
            }
            q = next;
            if d - d_next < 1e-9 * (1.0 + d) {
                break;
            }
        }
    }
    Ok(q)
}
