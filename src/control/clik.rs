//! Closed-loop inverse kinematics, paper eq. (17)–(18), over a chosen set of
//! task rows ([`TaskSpace`]):
//!
//! ```text
//! q̇_r = J† u + N k_p (q_post − q_r),   J† = Jᵀ (J Jᵀ + ρ I)⁻¹,   N = I − J† J,
//! u   = [ṗ_r − K_f (p(q_r) − p_r);  ω_r + K_f e_o],             e_o = log(R_r R(q_r)ᵀ),
//! ```
//!
//! `u` and `J` (m × n) restricted to the task's m rows of the tool frame's
//! 6-D motion ([`crate::model::Data::frame_jacobian`]), all evaluated at
//! `q_r`. The paper's task ([`TaskSpace::PAPER`]) is the end effector's
//! `(x, y)`: `J` the first two rows of the point Jacobian, the 2 × 2 system
//! solved in closed form, and on its two-joint arm (n = m) no null space.
//!
//! Joint limits: a joint at a limit whose rate would take it further is
//! pinned for the step (its Jacobian column and posture term are dropped and
//! the rest re-solved, so the other joints take over its share of the task:
//! its rate is exactly 0; one joint at a time, the fastest outward first,
//! and a pinned joint is freed again where the re-solved task would pull it
//! back inside), and `q_r` is clamped into the limits after each
//! Euler step (so a joint that would overshoot stops at its limit).

mod ik;

pub use ik::{
    inverse_kinematics, inverse_kinematics_pose, inverse_kinematics_pose_search,
    POSE_SEARCH_RESTARTS,
};

use super::ControlError;
use crate::config::{check, InvalidSetting};
use crate::model::{self, linalg, Data, Model};
use nalgebra::{DMatrix, Matrix6xX, UnitQuaternion, Vector3};
use std::ops::Index;
use std::sync::Arc;

/// CLIK settings. Scenario section `[clik]`.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct ClikConfig {
    /// Task-space error gain `K_f` of (17), 1/s, > 0 (default 30); the
    /// orientation error, where the task has one, has the same gain.
    pub kf: f64,
    /// Damping `ρ` of the pseudo-inverse (18), m², ≥ 0 (default 1e−6).
    pub rho: f64,
    /// Time constant of the filter on the backward difference that gives
    /// `q̈_r`, s, ≥ 0 (default 0.05; 0: no filter).
    pub accel_filter: f64,
    /// Gain `k_p` of the null-space posture term `N k_p (q_post − q_r)`
    /// that holds a redundant arm near its start configuration `q_r(0)`,
    /// 1/s, ≥ 0 (default 1; 0: off). Only an arm with more joints than task
    /// rows has the term: the paper's two-joint arm with its two rows has
    /// none, whatever this is.
    pub posture_gain: f64,
}

impl Default for ClikConfig {
    fn default() -> Self {
        Self {
            kf: 30.0,
            rho: 1e-6,
            accel_filter: 0.05,
            posture_gain: 1.0,
        }
    }
}

impl ClikConfig {
    /// Range checks (keys `kf`, `rho`, `accel_filter`, `posture_gain`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("kf", self.kf, |v| v > 0.0, "> 0 1/s")?;
        check("rho", self.rho, |v| v >= 0.0, "≥ 0")?;
        check("accel_filter", self.accel_filter, |v| v >= 0.0, "≥ 0 s")?;
        check("posture_gain", self.posture_gain, |v| v >= 0.0, "≥ 0 1/s")
    }
}

/// Which rows of the tool frame's motion CLIK tracks (world frame). Rows
/// are numbered as in [`crate::model::Data::frame_jacobian`]: 0–2 the
/// point's velocity, 3–5 the angular velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskSpace {
    /// The tip's `x, y` (rows 0, 1), and with `orientation` its rotation
    /// about world `z` (row 5).
    Planar {
        /// Whether the rotation about world `z` is a task row.
        orientation: bool,
    },
    /// The tip's `x, y, z` (rows 0–2), and with `orientation` its three
    /// angular rows (3–5).
    Spatial {
        /// Whether the three angular rows are task rows.
        orientation: bool,
    },
}

impl TaskSpace {
    /// The paper's task: the tip's `(x, y)`, no orientation.
    pub const PAPER: TaskSpace = TaskSpace::Planar { orientation: false };

    /// The task rows, indices into the 6-D `[v; ω]` (m of them, m ≤ 6).
    pub fn rows(self) -> &'static [usize] {
        match self {
            TaskSpace::Planar { orientation: false } => &[0, 1],
            TaskSpace::Planar { orientation: true } => &[0, 1, 5],
            TaskSpace::Spatial { orientation: false } => &[0, 1, 2],
            TaskSpace::Spatial { orientation: true } => &[0, 1, 2, 3, 4, 5],
        }
    }

    /// Number of task rows `m`.
    pub fn dim(self) -> usize {
        self.rows().len()
    }

    /// Whether any angular row is a task row.
    pub fn orientation(self) -> bool {
        match self {
            TaskSpace::Planar { orientation } | TaskSpace::Spatial { orientation } => orientation,
        }
    }

    /// The size of `e_o` that this task tracks, rad: `|e_o|` (spatial),
    /// `|e_o,z|` (planar), 0 without orientation rows.
    pub fn orientation_error_norm(self, e_o: &Vector3<f64>) -> f64 {
        match self {
            TaskSpace::Planar { orientation: true } => e_o.z.abs(),
            TaskSpace::Spatial { orientation: true } => e_o.norm(),
            _ => 0.0,
        }
    }
}

impl Default for TaskSpace {
    fn default() -> Self {
        TaskSpace::PAPER
    }
}

/// The orientation error `e_o = log(R_r Rᵀ)`, rad, world frame: the
/// rotation vector (axis · angle, angle in [0, π]) that turns `r` into
/// `r_r`.
pub fn orientation_error(r_r: &UnitQuaternion<f64>, r: &UnitQuaternion<f64>) -> Vector3<f64> {
    (r_r * r.inverse()).scaled_axis()
}

/// What CLIK tracks in one step (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClikTarget {
    /// Position `p_r` of the end-effector point, m (only the task's rows
    /// are read: `z` is ignored by a planar task).
    pub p: [f64; 3],
    /// Its velocity `ṗ_r`, m/s.
    pub p_dot: [f64; 3],
    /// Orientation `R_r` of the tool frame, read only by a task with
    /// orientation rows; `None`: the tool frame's orientation at `q_r(0)`.
    pub r: Option<UnitQuaternion<f64>>,
    /// Angular velocity `ω_r`, rad/s (usually 0).
    pub omega: [f64; 3],
}

impl ClikTarget {
    /// The paper's target: the point `(x_r, y_r)` moving at `ẋ_r`, no
    /// orientation.
    pub fn planar(x_r: [f64; 2], xr_dot: [f64; 2]) -> Self {
        Self {
            p: [x_r[0], x_r[1], 0.0],
            p_dot: [xr_dot[0], xr_dot[1], 0.0],
            r: None,
            omega: [0.0; 3],
        }
    }

    /// A pose at rest.
    pub fn pose(p: [f64; 3], r: Option<UnitQuaternion<f64>>) -> Self {
        Self {
            p,
            p_dot: [0.0; 3],
            r,
            omega: [0.0; 3],
        }
    }
}

/// `Jᵀ (J Jᵀ + ρ I)⁻¹ v` for the first two rows of `j` (2 × n task
/// Jacobian), written into `out` (n): the damped least-squares step of both
/// the paper's CLIK (18) and the planar inverse kinematics.
fn damped_pinv_2<J: Index<(usize, usize), Output = f64>>(
    j: &J,
    rho: f64,
    v: [f64; 2],
    out: &mut [f64],
) {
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

/// The damped least-squares step for m task rows and n joints, with joints
/// pinned at their limits dropped: `out = z + J_aᵀ (J_a J_aᵀ + ρ I)⁻¹ (v −
/// J_a z)`, `J_a` the task rows with the pinned joints' columns zeroed, `z`
/// the posture rate (0 where pinned). With `z` this is `J_a† v + N z`,
/// `N = I − J_a† J_a`: the minimiser of `|J_a x − v|² + ρ |x − z|²`.
/// Buffers sized once.
#[derive(Debug, Clone)]
struct Dls {
    rows: &'static [usize],
    /// The task rows `J`, m × n.
    j_full: DMatrix<f64>,
    /// `J_a`, m × n.
    j: DMatrix<f64>,
    /// `J_a J_aᵀ + ρ I`, then its Cholesky factor, m × m.
    a: DMatrix<f64>,
    /// Right-hand side, then solution, m.
    y: Vec<f64>,
    /// Whether each joint is free (not pinned), n.
    active: Vec<bool>,
}

/// Where joint `k` of `q` stands against its limits: +1 at or above the
/// upper, −1 at or below the lower, 0 inside or unlimited.
fn at_limit(model: &Model, k: usize, q: f64) -> f64 {
    match model.joints[k].limits {
        Some((_, hi)) if q >= hi => 1.0,
        Some((lo, _)) if q <= lo => -1.0,
        _ => 0.0,
    }
}

impl Dls {
    fn new(task: TaskSpace, n: usize) -> Self {
        let m = task.dim();
        Self {
            rows: task.rows(),
            j_full: DMatrix::zeros(m, n),
            j: DMatrix::zeros(m, n),
            a: DMatrix::zeros(m, m),
            y: vec![0.0; m],
            active: vec![true; n],
        }
    }

    /// Take the task rows of a 6 × n frame Jacobian, every joint free.
    fn load(&mut self, jac: &Matrix6xX<f64>) {
        for (i, &r) in self.rows.iter().enumerate() {
            for k in 0..jac.ncols() {
                self.j_full[(i, k)] = jac[(r, k)];
            }
        }
        self.j.copy_from(&self.j_full);
        self.active.fill(true);
    }

    /// [`Dls::solve`] with each joint at a limit kept from moving out of
    /// it, for a joint motion of `sign · out` from `q` (CLIK: +1; a Newton
    /// update `q − out`: −1). A small active-set iteration on the bounds:
    /// pin the free joint that moves out fastest, or else free the pinned
    /// joint whose objective gradient points inward most, re-solve; until
    /// neither is left (at most 4n + 1 solves; no joint at a limit: one).
    #[allow(clippy::too_many_arguments)]
    fn solve_within_limits(
        &mut self,
        model: &Model,
        q: &[f64],
        sign: f64,
        rho: f64,
        v: &[f64],
        z: Option<&[f64]>,
        out: &mut [f64],
    ) {
        let (m, n) = self.j.shape();
        for _ in 0..=4 * n {
            self.solve(rho, v, z, out);
            // The free joint moving out fastest.
            let mut worst: Option<(usize, f64)> = None;
            for k in 0..n {
                let side = at_limit(model, k, q[k]);
                let speed = side * sign * out[k];
                if self.active[k] && speed > 0.0 && worst.is_none_or(|(_, w)| speed > w) {
                    worst = Some((k, speed));
                }
            }
            if let Some((k, _)) = worst {
                self.active[k] = false;
                self.j.column_mut(k).fill(0.0);
                continue;
            }
            // The pinned joint that the objective would move inward most:
            // −½ ∂/∂x_k (|J x − v|² + ρ |x − z|²) = J_kᵀ (v − J x) + ρ z_k.
            let mut best: Option<(usize, f64)> = None;
            for k in (0..n).filter(|&k| !self.active[k]) {
                let mut g = z.map_or(0.0, |z| rho * z[k]);
                for i in 0..m {
                    let jx: f64 = (0..n).map(|c| self.j[(i, c)] * out[c]).sum();
                    g += self.j_full[(i, k)] * (v[i] - jx);
                }
                let inward = -at_limit(model, k, q[k]) * sign * g;
                if inward > 0.0 && best.is_none_or(|(_, b)| inward > b) {
                    best = Some((k, inward));
                }
            }
            match best {
                Some((k, _)) => {
                    self.active[k] = true;
                    for i in 0..m {
                        self.j[(i, k)] = self.j_full[(i, k)];
                    }
                }
                None => break,
            }
        }
    }

    /// `out = z + J_aᵀ (J_a J_aᵀ + ρ I)⁻¹ (v − J_a z)` (see the type).
    fn solve(&mut self, rho: f64, v: &[f64], z: Option<&[f64]>, out: &mut [f64]) {
        let (m, n) = self.j.shape();
        self.y.copy_from_slice(&v[..m]);
        if let Some(z) = z {
            for i in 0..m {
                for k in 0..n {
                    self.y[i] -= self.j[(i, k)] * z[k];
                }
            }
        }
        if m == 2 {
            // The paper's rows: its closed form, bit for bit.
            damped_pinv_2(&self.j, rho, [self.y[0], self.y[1]], out);
        } else {
            self.solve_cholesky(rho, out);
        }
        if let Some(z) = z {
            for k in 0..n {
                if self.active[k] {
                    out[k] += z[k];
                }
            }
        }
    }

    /// `out = J_aᵀ (J_a J_aᵀ + ρ I)⁻¹ y` by Cholesky. If `ρ` is too small
    /// for the factorisation (a singular `J_a` with `ρ = 0`), it is raised
    /// to 1e−12 of the mean diagonal of `J_a J_aᵀ` (plus 1e−300).
    fn solve_cholesky(&mut self, rho: f64, out: &mut [f64]) {
        let (m, n) = self.j.shape();
        let mut rhs = [0.0; 6];
        rhs[..m].copy_from_slice(&self.y);
        let trace: f64 = self.j.iter().map(|v| v * v).sum();
        for damping in [rho, rho.max(1e-12 * trace / m as f64 + 1e-300)] {
            for r in 0..m {
                for c in 0..=r {
                    let mut s = 0.0;
                    for k in 0..n {
                        s += self.j[(r, k)] * self.j[(c, k)];
                    }
                    self.a[(r, c)] = s;
                    self.a[(c, r)] = s;
                }
                self.a[(r, r)] += damping;
            }
            self.y.copy_from_slice(&rhs[..m]);
            if linalg::solve_spd_in_place(&mut self.a, &mut self.y) {
                break;
            }
        }
        for k in 0..n {
            out[k] = (0..m).map(|i| self.j[(i, k)] * self.y[i]).sum();
        }
    }
}

/// `q` clamped into joint `k`'s limits (NaN passes through).
fn clamp_to_limits(model: &Model, k: usize, q: f64) -> f64 {
    match model.joints[k].limits {
        Some((lo, _)) if q < lo => lo,
        Some((_, hi)) if q > hi => hi,
        _ => q,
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
    /// `φ(q_r)`: the end-effector point's `(x, y)` at `q_r`, m.
    pub x: [f64; 2],
    /// The end-effector point at `q_r`, m (world).
    pub p: [f64; 3],
    /// The orientation error at `q_r` in the task's angular rows, rad
    /// ([`TaskSpace::orientation_error_norm`]; 0 without them).
    pub orientation_error: f64,
}

/// The CLIK integrator. In: a [`ClikTarget`] each control step. Out:
/// [`ClikOutput`]; `q_r` is integrated by explicit Euler at the control
/// rate and clamped into the joint limits.
#[derive(Debug, Clone)]
pub struct Clik {
    cfg: ClikConfig,
    task: TaskSpace,
    dt: f64,
    model: Arc<Model>,
    data: Data,
    dls: Dls,
    /// The tool frame's orientation at `q_r(0)`, the target when a step
    /// gives none.
    r0: UnitQuaternion<f64>,
    /// `q_post`, n.
    posture: Vec<f64>,
    /// The posture rate `k_p (q_post − q_r)`, n.
    z: Vec<f64>,
    q_r: Vec<f64>,
    q_out: Vec<f64>,
    qd_r: Vec<f64>,
    qd_prev: Vec<f64>,
    qdd_r: Vec<f64>,
    /// The acceleration filter's weight per step, `1 − e^(−dt/T)` (1 when
    /// `T = 0`: no filter).
    accel_weight: f64,
    started: bool,
}

impl Clik {
    /// The paper's CLIK ([`TaskSpace::PAPER`]), starting at `q_r(0) = q_r0`
    /// (from [`inverse_kinematics`]), stepping every `dt` (s).
    pub fn new(
        model: Arc<Model>,
        cfg: ClikConfig,
        dt: f64,
        q_r0: Vec<f64>,
    ) -> Result<Self, ControlError> {
        Self::with_task(model, cfg, TaskSpace::PAPER, dt, q_r0)
    }

    /// CLIK over the rows of `task`, starting at `q_r(0) = q_r0` (used as
    /// given; from [`inverse_kinematics_pose`]), stepping every `dt` (s).
    /// The posture `q_post` is `q_r0` ([`Clik::set_posture`] changes it).
    pub fn with_task(
        model: Arc<Model>,
        cfg: ClikConfig,
        task: TaskSpace,
        dt: f64,
        q_r0: Vec<f64>,
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        let n = model.dof();
        check_len("q_r(0)", n, q_r0.len())?;
        let mut data = Data::new(&model);
        model::frame_kinematics(&model, &mut data, &q_r0);
        let accel_weight = if cfg.accel_filter > 0.0 {
            1.0 - (-dt / cfg.accel_filter).exp()
        } else {
            1.0
        };
        Ok(Self {
            accel_weight,
            cfg,
            task,
            dt,
            r0: data.ee_orientation(),
            data,
            dls: Dls::new(task, n),
            model,
            posture: q_r0.clone(),
            z: vec![0.0; n],
            q_out: q_r0.clone(),
            q_r: q_r0,
            qd_r: vec![0.0; n],
            qd_prev: vec![0.0; n],
            qdd_r: vec![0.0; n],
            started: false,
        })
    }

    /// Set the posture `q_post` (n, rad) of the null-space term.
    pub fn set_posture(&mut self, q_post: &[f64]) -> Result<(), ControlError> {
        check_len("posture", self.posture.len(), q_post.len())?;
        self.posture.copy_from_slice(q_post);
        Ok(())
    }

    /// The posture `q_post`, n, rad.
    pub fn posture(&self) -> &[f64] {
        &self.posture
    }

    /// The task rows.
    pub fn task(&self) -> TaskSpace {
        self.task
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.q_r.len()
    }

    /// Whether the null-space posture term acts: a redundant arm (n > m)
    /// and `posture_gain > 0`.
    pub fn has_null_space_term(&self) -> bool {
        self.dof() > self.task.dim() && self.cfg.posture_gain > 0.0
    }

    /// Compute `q̇_r, q̈_r` at the current `q_r`, return them, then advance
    /// `q_r` by one period (clamped into the joint limits).
    pub fn step(&mut self, target: &ClikTarget) -> ClikOutput<'_> {
        let n = self.model.dof();
        model::frame_jacobian6(&self.model, &mut self.data, &self.q_r);
        let p = self.data.ee_position;
        let kf = self.cfg.kf;
        // u = [ṗ_r − K_f (p − p_r); ω_r + K_f e_o].
        let mut u = [0.0; 6];
        for i in 0..3 {
            u[i] = target.p_dot[i] - kf * (p[i] - target.p[i]);
        }
        let mut orientation_err = 0.0;
        if self.task.orientation() {
            let e_o = orientation_error(&target.r.unwrap_or(self.r0), &self.data.ee_orientation());
            for i in 0..3 {
                u[3 + i] = target.omega[i] + kf * e_o[i];
            }
            orientation_err = self.task.orientation_error_norm(&e_o);
        }
        let mut v = [0.0; 6];
        for (vi, &r) in v.iter_mut().zip(self.task.rows()) {
            *vi = u[r];
        }
        let null = self.has_null_space_term();
        if null {
            for k in 0..n {
                self.z[k] = self.cfg.posture_gain * (self.posture[k] - self.q_r[k]);
            }
        }
        // q̇_r = J† u + N z, the joints at their limits kept from moving out.
        self.dls.load(&self.data.frame_jacobian);
        let z = if null { Some(&self.z[..]) } else { None };
        self.dls.solve_within_limits(
            &self.model,
            &self.q_r,
            1.0,
            self.cfg.rho,
            &v,
            z,
            &mut self.qd_r,
        );
        let dt = self.dt;
        let alpha = self.accel_weight;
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
            self.q_r[k] = clamp_to_limits(&self.model, k, self.q_r[k] + dt * self.qd_r[k]);
        }
        ClikOutput {
            q_r: &self.q_out,
            qd_r: &self.qd_r,
            qdd_r: &self.qdd_r,
            x: [p.x, p.y],
            p: [p.x, p.y, p.z],
            orientation_error: orientation_err,
        }
    }
}

/// `Err(WrongLength)` unless `got == expected`.
fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), ControlError> {
    if got == expected {
        Ok(())
    } else {
        Err(ControlError::WrongLength {
            what,
            expected,
            got,
        })
    }
}
