//! Closed-loop inverse kinematics, paper eq. (17)–(18):
//! `q̇_r = J†(q_r) (ẋ_r − K_f (φ(q_r) − x_r))`, `J† = Jᵀ (J Jᵀ + ρ I)⁻¹`.
//!
//! The task space is the end effector's `(x, y)` in the arm's plane, so `J`
//! is the first two rows of the point Jacobian (2 × n).

use super::ControlError;
use crate::config::{check, InvalidSetting};
use crate::model::{self, Data, Model};
use nalgebra::Matrix3xX;
use std::sync::Arc;

/// CLIK settings. Scenario section `[clik]`.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct ClikConfig {
    /// Task-space error gain `K_f` of (17), 1/s, > 0 (default 30).
    pub kf: f64,
    /// Damping `ρ` of the pseudo-inverse (18), m², ≥ 0 (default 1e−6).
    pub rho: f64,
    /// Time constant of the filter on the backward difference that gives
    /// `q̈_r`, s, ≥ 0 (default 0.05; 0: no filter).
    pub accel_filter: f64,
}

impl Default for ClikConfig {
    fn default() -> Self {
        Self {
            kf: 30.0,
            rho: 1e-6,
            accel_filter: 0.05,
        }
    }
}

impl ClikConfig {
    /// Range checks (keys `kf`, `rho`, `accel_filter`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("kf", self.kf, |v| v > 0.0, "> 0 1/s")?;
        check("rho", self.rho, |v| v >= 0.0, "≥ 0")?;
        check("accel_filter", self.accel_filter, |v| v >= 0.0, "≥ 0 s")
    }
}

/// `Jᵀ (J Jᵀ + ρ I)⁻¹ v` for the first two rows of `j` (2 × n task
/// Jacobian), written into `out` (n): the damped least-squares step of both
/// CLIK (18) and the inverse kinematics.
fn damped_pinv_2(j: &Matrix3xX<f64>, rho: f64, v: [f64; 2], out: &mut [f64]) {
    let n = out.len();
    let (mut a, mut b, mut c) = (rho, 0.0, rho);
    for k in 0..n {
        a += j[(0, k)] * j[(0, k)];
        b += j[(0, k)] * j[(1, k)];
        c += j[(1, k)] * j[(1, k)];
    }
    let det = a * c - b * b;
    let y = [(c * v[0] - b * v[1]) / det, (a * v[1] - b * v[0]) / det];
    for k in 0..n {
        out[k] = j[(0, k)] * y[0] + j[(1, k)] * y[1];
    }
}

/// Output of one CLIK step: the joint reference at the current time.
#[derive(Debug, Clone, PartialEq)]
pub struct ClikOutput<'a> {
    /// `q_r`, rad, n.
    pub q_r: &'a [f64],
    /// `q̇_r`, rad/s, n.
    pub qd_r: &'a [f64],
    /// `q̈_r` (filtered backward difference), rad/s², n.
    pub qdd_r: &'a [f64],
    /// `φ(q_r)`, the task-space point of the reference, m.
    pub x: [f64; 2],
}

/// The CLIK integrator. In: `x_r`, `ẋ_r` (task space, m and m/s) each
/// control step. Out: [`ClikOutput`]; `q_r` is integrated by explicit Euler
/// at the control rate.
#[derive(Debug, Clone)]
pub struct Clik {
    cfg: ClikConfig,
    dt: f64,
    model: Arc<Model>,
    data: Data,
    q_r: Vec<f64>,
    q_out: Vec<f64>,
    qd_r: Vec<f64>,
    qd_prev: Vec<f64>,
    qdd_r: Vec<f64>,
    started: bool,
}

impl Clik {
    /// Start at `q_r(0) = q_r0` (from [`inverse_kinematics`]), stepping
    /// every `dt` (s).
    pub fn new(
        model: Arc<Model>,
        cfg: ClikConfig,
        dt: f64,
        q_r0: Vec<f64>,
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        let n = model.dof();
        Ok(Self {
            cfg,
            dt,
            data: Data::new(&model),
            model,
            q_out: q_r0.clone(),
            q_r: q_r0,
            qd_r: vec![0.0; n],
            qd_prev: vec![0.0; n],
            qdd_r: vec![0.0; n],
            started: false,
        })
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.q_r.len()
    }

    /// Compute `q̇_r, q̈_r` at the current `q_r`, return them, then advance
    /// `q_r` by one period.
    pub fn step(&mut self, x_r: [f64; 2], xr_dot: [f64; 2]) -> ClikOutput<'_> {
        let n = self.model.dof();
        model::frame_jacobian(&self.model, &mut self.data, &self.q_r);
        let p = self.data.ee_position;
        let e = [p.x - x_r[0], p.y - x_r[1]];
        let v = [
            xr_dot[0] - self.cfg.kf * e[0],
            xr_dot[1] - self.cfg.kf * e[1],
        ];
        // q̇_r = Jᵀ (J Jᵀ + ρ I)⁻¹ v.
        damped_pinv_2(&self.data.jacobian, self.cfg.rho, v, &mut self.qd_r);
        let dt = self.dt;
        let alpha = if self.cfg.accel_filter > 0.0 {
            1.0 - (-dt / self.cfg.accel_filter).exp()
        } else {
            1.0
        };
        for k in 0..n {
            let raw = if self.started {
                (self.qd_r[k] - self.qd_prev[k]) / dt
            } else {
                0.0
            };
            self.qdd_r[k] += alpha * (raw - self.qdd_r[k]);
            self.qd_prev[k] = self.qd_r[k];
        }
        self.started = true;
        // Output the reference at t, then integrate to t + dt.
        self.q_out.copy_from_slice(&self.q_r);
        for k in 0..n {
            self.q_r[k] += dt * self.qd_r[k];
        }
        ClikOutput {
            q_r: &self.q_out,
            qd_r: &self.qd_r,
            qdd_r: &self.qdd_r,
            x: [p.x, p.y],
        }
    }
}

/// Inverse kinematics of a task-space point `(x, y)`: closed form for a
/// planar two-link arm (elbow on the side of `q_guess`), damped Newton
/// (Levenberg–Marquardt) from `q_guess` otherwise. Errors if the point is
/// not reached to 1e−9 m.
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
