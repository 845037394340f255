//! The analytic plant: `M q̈ + C q̇ + G = sat_A(τ) + Jᵀ F_ext` (paper eq. 1
//! with the contact term), `F_ext` from the surface law (48), integrated with
//! a fixed-step explicit Runge–Kutta method (the one routine driven by the
//! method's [`Tableau`](super::Tableau)) over a fixed number of substeps per
//! control period. The torque is held over the period, so the right-hand
//! side does not depend on time; each stage costs one forward-kinematics,
//! RNEA and CRBA pass and one Cholesky solve.

use super::stability::StepChoice;
use super::tip::TipContact;
use super::{Actuator, FaceRect, Integrator, Observation, Plant, PlantConfig, PlantError, Surface};
use crate::config::{check_count, InvalidSetting};
use crate::model::{self, linalg, Data, LinkShape, Model};
use nalgebra::Vector3;
use std::sync::Arc;

/// Settings of the analytic plant beyond [`PlantConfig`]; also the
/// scenario's `[analytic]` section.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticConfig {
    /// Integration method: `ode3` (Bogacki–Shampine, the paper's solver) or
    /// `rk4`. Default `ode3`.
    pub integrator: Integrator,
    /// Integration substeps per control period (each one step of
    /// `integrator`). Integer in 1..=10000; left out, the fewest that keep
    /// the step within half the longest stable step of the arm linearised
    /// at its start pose (see [`super::stability`]): 1 for the paper's arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub substeps: Option<usize>,
}

impl Default for AnalyticConfig {
    fn default() -> Self {
        Self {
            integrator: Integrator::Ode3,
            substeps: None,
        }
    }
}

impl AnalyticConfig {
    /// Check every field against its range (see the field docs); the error's
    /// key is the bare field name.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        match self.substeps {
            Some(k) => check_count("substeps", k, 1, super::stability::MAX_SUBSTEPS),
            None => Ok(()),
        }
    }

    /// The substeps this plant takes for `model` under `cfg`: the set
    /// value, or the automatic choice (see [`AnalyticConfig::substeps`]).
    ///
    /// Errors: [`PlantError::Unstable`] when no count up to
    /// [`MAX_SUBSTEPS`](super::stability::MAX_SUBSTEPS) keeps the step stable.
    pub fn step_choice(&self, model: &Model, cfg: &PlantConfig) -> Result<StepChoice, PlantError> {
        let modes = super::stability::modes(model, cfg, &cfg.q0);
        let h_max = super::stability::longest_stable_step(self.integrator.tableau(), &modes);
        StepChoice::new(
            "analytic.substeps",
            self.substeps,
            cfg.control_period,
            h_max,
            &modes,
        )
    }
}

/// The model's own dynamics, integrated. See the module doc.
///
/// In: torque command per control period (n, N·m). Out: [`Observation`] with
/// the exact end-effector kinematics and the law-(48) force; `contact` is
/// `x ≤ x0`.
pub struct AnalyticPlant {
    model: Arc<Model>,
    data: Data,
    cfg: PlantConfig,
    acfg: AnalyticConfig,
    /// Integration substeps per control period, resolved from `acfg`.
    substeps: usize,
    actuator: Actuator,
    /// State `[q; q̇]`, 2n.
    state: Vec<f64>,
    /// Stage derivatives (one per tableau stage) and the stage state, 2n each.
    k: Vec<Vec<f64>>,
    stage: Vec<f64>,
    /// Applied torque (after saturation), n.
    tau: Vec<f64>,
    /// Right-hand side / acceleration scratch, n.
    rhs: Vec<f64>,
    /// The surface's generalised force on the arm at the current state
    /// (tip and links), n, from [`prepare`] in `update_observation`; with
    /// `prepared`, the next step's first stage starts from it.
    ext: Vec<f64>,
    /// Whether `data` holds [`prepare`]'s results at the current state
    /// (`Some(factor ok)`), for the next step's first stage.
    prepared: Option<bool>,
    /// Viscous damping per joint (URDF damping + joint friction), N·m·s/rad, n.
    damping: Vec<f64>,
    /// The links' contact shapes; empty with link collisions off.
    shapes: Vec<LinkShape>,
    /// What the tip touches with: its shape, or a ball of radius `reach`.
    tip: TipContact,
    /// The surface's rectangle, worked out once.
    rect: Option<FaceRect>,
    obs: Observation,
    steps: u64,
}

impl AnalyticPlant {
    /// Build the plant at `cfg.q0, cfg.qd0`, t = 0.
    ///
    /// Errors: [`PlantError::BadConfig`] for an invalid `cfg`,
    /// [`PlantError::Setting`] for an out-of-range `acfg` (keys
    /// `analytic.…`).
    pub fn new(
        model: Arc<Model>,
        cfg: PlantConfig,
        acfg: AnalyticConfig,
    ) -> Result<Self, PlantError> {
        let n = model.dof();
        cfg.validate(n)?;
        acfg.validate().map_err(|e| e.in_section("analytic"))?;
        let substeps = match acfg.substeps {
            Some(k) => k,
            None => acfg.step_choice(&model, &cfg)?.substeps,
        };
        let mut state = cfg.q0.clone();
        state.extend_from_slice(&cfg.qd0);
        let z = vec![0.0; 2 * n];
        let shapes = if cfg.link_collisions {
            model::link_shapes(&model).map_err(|e| PlantError::BadConfig {
                key: "robot.link_collisions",
                value: "true".into(),
                expected: format!("collision shapes that can be read ({e})"),
            })?
        } else {
            Vec::new()
        };
        let tip = TipContact::of(&model, &cfg)?;
        let mut plant = Self {
            shapes,
            tip,
            rect: cfg.surface.as_ref().map(Surface::rect),
            data: Data::new(&model),
            actuator: Actuator {
                limit: cfg.torque_limit.clone(),
            },
            state,
            k: vec![z.clone(); acfg.integrator.tableau().stages],
            stage: z,
            tau: vec![0.0; n],
            rhs: vec![0.0; n],
            ext: vec![0.0; n],
            prepared: None,
            damping: (0..n).map(|i| cfg.joint_damping(&model, i)).collect(),
            obs: Observation::zeros(n),
            steps: 0,
            model,
            cfg,
            acfg,
            substeps,
        };
        plant.update_observation();
        Ok(plant)
    }

    /// The model this plant integrates.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// Observe the current state. This prepares the next step's first
    /// stage too ([`prepare`]): the forward kinematics and Jacobian it
    /// computes are the observation's, and its bias and factor of `M(q)` are
    /// the first stage's (which evaluates the derivative at this state).
    fn update_observation(&mut self) {
        let n = self.model.dof();
        let links = LinkContact {
            model: &self.model,
            surface: self.cfg.surface.as_ref().zip(self.rect.as_ref()),
            shapes: &self.shapes,
            tip: self.tip.shape.as_ref(),
            face: self.face(),
        };
        let (ok, mask) = prepare(
            &self.model,
            &mut self.data,
            &links,
            &self.state,
            &mut self.ext,
        );
        self.prepared = Some(ok);
        let (q, qd) = self.state.split_at(n);
        // ẋ = J q̇, summed as `model::ee_velocity` does.
        let mut v = Vector3::zeros();
        for (j, &w) in qd.iter().enumerate() {
            v += self.data.jacobian.column(j) * w;
        }
        let x = self.data.ee_position;
        self.obs.t = self.steps as f64 * self.cfg.control_period;
        self.obs.q.copy_from_slice(q);
        self.obs.qd.copy_from_slice(qd);
        self.obs.ee_position = x;
        self.obs.ee_velocity = v;
        let tip_shape = links
            .tip
            .map(|shape| links.tip_point(&self.data, shape, qd));
        let (f, contact, sx) = match self.cfg.surface.as_ref().zip(self.rect.as_ref()) {
            // The tip's shape: the law at its deepest point.
            Some((s, _)) if tip_shape.is_some() => match tip_shape.flatten() {
                Some((_, vp, d)) => {
                    let fn_ = s.force(d, vp.dot(&s.n()));
                    let mut f = s.n() * fn_;
                    if s.friction > 0.0 {
                        f += s.friction_force(fn_, &vp);
                    }
                    (f, d <= 0.0, s.offset())
                }
                None => (Vector3::zeros(), false, s.offset()),
            },
            Some((s, rect)) if rect.covers(&x) => {
                let d = s.distance(&x);
                let fn_ = s.force(d, v.dot(&s.n()));
                let mut f = s.n() * fn_;
                if s.friction > 0.0 {
                    f += s.friction_force(fn_, &v);
                }
                (f, d <= 0.0, s.offset())
            }
            // Beside the face: nothing to touch.
            Some((s, _)) => (Vector3::zeros(), false, s.offset()),
            None => (Vector3::zeros(), false, f64::INFINITY),
        };
        self.obs.force = f;
        self.obs.contact = contact;
        self.obs.surface_x = sx;
        self.obs.link_contacts = self.cfg.link_collisions.then_some(mask);
    }

    /// Offset along the normal of the face the links touch: the surface's
    /// less the tip's reach `r`, where the ball of radius `r` about the
    /// end-effector point (or the tip's shape at its start orientation)
    /// touches it (law (48) begins there), m.
    fn face(&self) -> f64 {
        let r = self.tip.reach;
        self.cfg
            .surface
            .as_ref()
            .map_or(f64::INFINITY, |s| s.offset() - r)
    }
}

/// Law (48) acting on the links' contact shapes, each at its deepest point
/// into the surface (its support point along −n), the surface being the
/// region behind the face `p·n ≤ face` and over it ([`Surface::covers`]).
struct LinkContact<'a> {
    model: &'a Model,
    /// The surface and its rectangle.
    surface: Option<(&'a Surface, &'a FaceRect)>,
    shapes: &'a [LinkShape],
    /// The tip's own shape, when it touches with one (else the ball about
    /// the end-effector point, whose law is evaluated at the point).
    tip: Option<&'a LinkShape>,
    /// Offset of the face along the normal, m.
    face: f64,
}

impl LinkContact<'_> {
    /// The tip's shape against the surface at the state `data` holds:
    /// its deepest point, that point's velocity (from `qd`), and its
    /// penetration `d` (≤ 0 in contact), when the point is over the face.
    fn tip_point(
        &self,
        data: &Data,
        shape: &LinkShape,
        qd: &[f64],
    ) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        let (s, rect) = self.surface?;
        let n = s.n();
        let p = super::tip::deepest_point(data, shape, &n);
        if !rect.covers(&p) {
            return None;
        }
        let mut v = Vector3::zeros();
        for (i, w) in qd.iter().enumerate().take(shape.body + 1) {
            v += self.column(data, i, &p) * *w;
        }
        Some((p, v, p.dot(&n) - self.face))
    }

    /// Column `i` of the point `p`'s Jacobian on a body that joint `i`
    /// moves: `z_i × (p − o_i)` about an axis, `z_i` along one.
    fn column(&self, data: &Data, i: usize, p: &Vector3<f64>) -> Vector3<f64> {
        let z = data.joint_axis[i];
        if self.model.joints[i].kind.slides() {
            z
        } else {
            z.cross(&(p - data.joint_origin[i]))
        }
    }

    /// Add each touching shape's generalised force `J_pᵀ F n` to `rhs` (n)
    /// at the state whose forward kinematics `data` holds, with rates `qd`;
    /// return the touching bodies as a bit mask (see
    /// [`Observation::link_contacts`]).
    fn add_forces(&self, data: &Data, qd: &[f64], rhs: &mut [f64]) -> u64 {
        let Some((s, rect)) = self.surface else {
            return 0;
        };
        let n = s.n();
        let mut mask = 0u64;
        for shape in self.shapes {
            let b = shape.body;
            let pose = data.body_pose(b) * shape.origin;
            let p = shape.shape.support_point(&pose, &-n).coords;
            let depth = p.dot(&n) - self.face;
            // As for the tip, the surface is the slab behind the face, as
            // wide as the face (on Rapier the plate is 2 cm thick).
            if depth > 0.0 || !rect.covers(&p) {
                continue;
            }
            // Serial chain: body b is moved by joints 0..=b. Column i of the
            // point's Jacobian: z_i × (p − o_i) about an axis, z_i along one.
            let column = |i: usize| {
                let z = data.joint_axis[i];
                if self.model.joints[i].kind.slides() {
                    z
                } else {
                    z.cross(&(p - data.joint_origin[i]))
                }
            };
            let ddot: f64 = (0..=b).map(|i| column(i).dot(&n) * qd[i]).sum();
            let f = s.force(depth, ddot);
            for (i, r) in rhs.iter_mut().enumerate().take(b + 1) {
                *r += column(i).dot(&n) * f;
            }
            mask |= super::link_contact_bit(b);
        }
        mask
    }
}

/// The part of the derivative at `y = [q; q̇]` that does not depend on the
/// torque: forward kinematics and the end-effector Jacobian; the surface's
/// generalised force on the arm, `Jᵀ F x̂` of the tip's law (48) plus the
/// links', into `ext` (n); the bias `C q̇ + G` (RNEA with `q̈ = 0`) in
/// `data.tau`; the Cholesky factor of `M(q)` in `data.mass_matrix`. Returns
/// whether `M(q)` was positive definite, and the link-contact mask.
fn prepare(
    model: &Model,
    data: &mut Data,
    links: &LinkContact<'_>,
    y: &[f64],
    ext: &mut [f64],
) -> (bool, u64) {
    let n = model.dof();
    let (q, qd) = y.split_at(n);
    model::forward_kinematics(model, data, q);
    model::jacobian_after_fk(model, data);
    if let Some(shape) = links.tip {
        tip_shape_force(links, data, shape, qd, ext);
    } else {
        tip_ball_force(links, data, qd, ext);
    }
    let mask = if links.shapes.is_empty() {
        0
    } else {
        links.add_forces(data, qd, ext)
    };
    model::rnea_after_fk(model, data, Some(qd), None, model.gravity);
    model::crba_after_fk(model, data);
    (linalg::cholesky_in_place(&mut data.mass_matrix), mask)
}

/// The tip's shape's law (48) at its deepest point, with friction, as the
/// generalised force `J_pᵀ F` into `ext` (n).
fn tip_shape_force(
    links: &LinkContact<'_>,
    data: &Data,
    shape: &LinkShape,
    qd: &[f64],
    ext: &mut [f64],
) {
    ext.fill(0.0);
    let (Some((s, _)), Some((p, v, d))) = (links.surface, links.tip_point(data, shape, qd)) else {
        return;
    };
    let n = s.n();
    let f = s.force(d, v.dot(&n));
    if f == 0.0 {
        return;
    }
    let mut force = n * f;
    if s.friction > 0.0 {
        force += s.friction_force(f, &v);
    }
    for (i, e) in ext.iter_mut().enumerate().take(shape.body + 1) {
        *e = links.column(data, i, &p).dot(&force);
    }
}

/// The tip ball's law (48) at the end-effector point, with friction, as
/// the generalised force `Jᵀ F` into `ext` (n).
fn tip_ball_force(links: &LinkContact<'_>, data: &Data, qd: &[f64], ext: &mut [f64]) {
    let n = qd.len();
    // The tip's force along the normal, through the point Jacobian's
    // projection on it.
    let (normal, f, surface) = match links.surface {
        Some((s, rect)) if rect.covers(&data.ee_position) => {
            let nv = s.n();
            let ddot: f64 = (0..n)
                .map(|i| data.jacobian.column(i).dot(&nv) * qd[i])
                .sum();
            (nv, s.force(s.distance(&data.ee_position), ddot), Some(s))
        }
        _ => (Vector3::zeros(), 0.0, None),
    };
    if f != 0.0 {
        for i in 0..n {
            ext[i] = data.jacobian.column(i).dot(&normal) * f;
        }
        // Coulomb friction on the face, against the tip's sliding.
        if let Some(s) = surface.filter(|s| s.friction > 0.0) {
            let mut v = Vector3::zeros();
            for i in 0..n {
                v += data.jacobian.column(i) * qd[i];
            }
            let ft = s.friction_force(f, &v);
            for i in 0..n {
                ext[i] += data.jacobian.column(i).dot(&ft);
            }
        }
    } else {
        ext.fill(0.0);
    }
}

/// `dy = [q̇; q̈]` at a state [`prepare`]d in `data` (and `ext`, which this
/// overwrites), under held torque `tau`:
/// `q̈ = M⁻¹ (ext + τ − (C q̇ + G) − b q̇)`.
fn finish(data: &Data, damping: &[f64], tau: &[f64], y: &[f64], rhs: &mut [f64], dy: &mut [f64]) {
    let n = rhs.len();
    let qd = &y[n..];
    for i in 0..n {
        rhs[i] += tau[i] - data.tau[i] - damping[i] * qd[i];
    }
    linalg::cholesky_solve(&data.mass_matrix, rhs);
    dy[..n].copy_from_slice(qd);
    dy[n..].copy_from_slice(rhs);
}

impl Plant for AnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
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
        let h = self.cfg.control_period / self.substeps as f64;
        let m = &*self.model;
        let links = LinkContact {
            model: m,
            surface: self.cfg.surface.as_ref().zip(self.rect.as_ref()),
            shapes: &self.shapes,
            tip: self.tip.shape.as_ref(),
            face: self.face(),
        };
        let tableau = self.acfg.integrator.tableau();
        // The first stage evaluates the derivative at the current state,
        // which `update_observation` has prepared.
        let mut prepared = self.prepared.take();
        for _ in 0..self.substeps {
            let (data, rhs, ext, damping, tau) = (
                &mut self.data,
                &mut self.rhs,
                &mut self.ext,
                &self.damping,
                &self.tau,
            );
            let ok = tableau.step(h, &mut self.state, &mut self.k, &mut self.stage, |y, dy| {
                let ok = match prepared.take() {
                    Some(ok) => {
                        rhs.copy_from_slice(ext);
                        ok
                    }
                    None => prepare(m, data, &links, y, rhs).0,
                };
                if ok {
                    finish(data, damping, tau, y, rhs, dy);
                }
                ok
            });
            if !ok || self.state.iter().any(|v| !v.is_finite()) {
                return Err(PlantError::Diverged {
                    signal:
                        "analytic plant state is not finite (or M(q) lost positive definiteness)"
                            .into(),
                    t: self.obs.t,
                });
            }
        }
        self.steps += 1;
        self.update_observation();
        Ok(())
    }
}
