//! The paper's whole controller (its Fig. 1): desired trajectory →
//! optimal trajectory modifier (16) → CLIK (17)–(18) → saturated ADP
//! critic (39)–(46) → joint torques.

use super::admittance::{
    FixedAdmittance, FixedAdmittanceConfig, ModifierConfig, ModifierOutput, TrajectoryModifier,
};
use super::clik::{inverse_kinematics, Clik, ClikConfig};
use super::critic::{Critic, CriticConfig, CriticStep};
use super::Controller;
use crate::model::{self, linalg, Data, Model};
use crate::plant::Observation;
use std::sync::Arc;

/// The desired trajectory (Sec. 4.1): `x_d(t) = [x_start e^(U_d t), y]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceConfig {
    /// `x_d(0)`, m (default 0.3).
    pub x_start: f64,
    /// `U_d`, 1/s (default −0.5): `ẋ_d = U_d x_d`.
    pub u_d: f64,
    /// Constant `y_d`, m (default 0.5).
    pub y: f64,
}

impl Default for ReferenceConfig {
    fn default() -> Self {
        Self {
            x_start: 0.3,
            u_d: -0.5,
            y: 0.5,
        }
    }
}

impl ReferenceConfig {
    /// `(x_d, ẋ_d)` at `t`, task space (m, m/s).
    pub fn at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let x = self.x_start * (self.u_d * t).exp();
        ([x, self.y], [self.u_d * x, 0.0])
    }
}

/// One sinusoid of the probing signal added to the x reference:
/// `amplitude · sin(2π frequency t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeTerm {
    /// Amplitude, m.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Phase, rad (default 0).
    #[serde(default)]
    pub phase: f64,
}

/// Which block turns `x_d` and the sensed force into `x_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OuterLoop {
    /// The optimal modifier (16) with [`StackConfig::modifier`] (the paper's).
    Optimal,
    /// A fixed mass–damper–spring admittance (baseline).
    Fixed(FixedAdmittanceConfig),
}

/// Which block turns the joint reference into torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InnerLoop {
    /// The saturated ADP critic (39)–(46) (the paper's).
    Critic,
    /// Computed torque, saturated at `±A` (baseline):
    /// `τ = sat_A(M(q)(q̈_r − K_d q̇_e − K_p q_e) + C(q, q̇) q̇ + G(q))`,
    /// `q_e = q − q_r`, `K_p = ω²`, `K_d = 2ζω`.
    ComputedTorque {
        /// Natural frequency `ω` of the error dynamics, rad/s (> 0).
        natural_frequency: f64,
        /// Damping ratio `ζ` (> 0).
        damping_ratio: f64,
    },
}

/// Settings of the whole stack.
#[derive(Debug, Clone, PartialEq)]
pub struct StackConfig {
    /// Desired trajectory.
    pub reference: ReferenceConfig,
    /// Trajectory modifier (gain, filter, workspace).
    pub modifier: ModifierConfig,
    /// The outer loop (default [`OuterLoop::Optimal`]).
    pub outer: OuterLoop,
    /// The inner loop (default [`InnerLoop::Critic`]).
    pub inner: InnerLoop,
    /// CLIK gains.
    pub clik: ClikConfig,
    /// Critic.
    pub critic: CriticConfig,
    /// `Λ = λ I` of the sliding variable `s = q̇_e + Λ q_e` (default 10).
    pub lambda: f64,
    /// Probing signal added to `x_r` (empty for the task run).
    pub probe: Vec<ProbeTerm>,
    /// Record the weights every this many steps into [`AdpAdmittance::weight_log`] (0: never).
    pub weight_log_every: usize,
}

/// The paper's controller as one [`Controller`], and its two baselines
/// (a fixed admittance in place of (16), computed torque in place of the
/// critic) by [`StackConfig::outer`] and [`StackConfig::inner`].
///
/// In: the observation (`q`, `q̇`, sensed `F`, contact). Out: `τ` (n, N·m,
/// `|τ_i| ≤ A` by construction). With computed torque the critic is still
/// built but neither stepped nor used: its signals read its initial state. Signals: `x_d, y_d, x_r, y_r, x_r_law`,
/// `q_r{i}`, `qd_r{i}`, `s{i}`, `w_norm`, `h`, `hamiltonian`, `psi`,
/// `control_cost`, `modified`, `clamped`.
pub struct AdpAdmittance {
    cfg: StackConfig,
    model: Arc<Model>,
    data: Data,
    modifier: TrajectoryModifier,
    fixed: Option<FixedAdmittance>,
    clik: Clik,
    critic: Critic,
    n: usize,
    // Scratch, n (g: n × n row-major).
    s: Vec<f64>,
    f: Vec<f64>,
    g: Vec<f64>,
    col: Vec<f64>,
    q_r: Vec<f64>,
    qd_r: Vec<f64>,
    last_xd: [f64; 2],
    last_mod: ModifierOutput,
    last_critic: CriticStep,
    steps: u64,
    weight_log: Vec<f64>,
}

impl AdpAdmittance {
    /// Build the stack; `q_r(0)` from inverse kinematics of `x_r(0) = x_d(0)`,
    /// starting from `q_guess` (the plant's initial angles).
    pub fn new(model: Arc<Model>, cfg: StackConfig, q_guess: &[f64]) -> Result<Self, String> {
        let n = model.dof();
        let (xd0, _) = cfg.reference.at(0.0);
        let q_r0 = inverse_kinematics(&model, xd0, q_guess)?;
        let modifier = TrajectoryModifier::new(cfg.modifier)?;
        let fixed = match cfg.outer {
            OuterLoop::Optimal => None,
            OuterLoop::Fixed(f) => Some(FixedAdmittance::new(f)?),
        };
        if let InnerLoop::ComputedTorque {
            natural_frequency: w,
            damping_ratio: z,
        } = cfg.inner
        {
            if !(w.is_finite() && w > 0.0 && z.is_finite() && z > 0.0) {
                return Err(format!(
                    "computed torque ω = {w} rad/s, ζ = {z}: both must be positive"
                ));
            }
        }
        let clik = Clik::new(model.clone(), cfg.clik, q_r0.clone());
        let critic = Critic::new(cfg.critic.clone(), n);
        Ok(Self {
            data: Data::new(&model),
            modifier,
            fixed,
            clik,
            critic,
            n,
            s: vec![0.0; n],
            f: vec![0.0; n],
            g: vec![0.0; n * n],
            col: vec![0.0; n],
            q_r: q_r0,
            qd_r: vec![0.0; n],
            last_xd: xd0,
            last_mod: ModifierOutput::default(),
            last_critic: CriticStep::default(),
            steps: 0,
            weight_log: Vec::new(),
            model,
            cfg,
        })
    }

    /// The critic (its weights and centres).
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// Nodes of the critic in use: `l`, or 0 when the inner loop is
    /// computed torque (the critic is then neither stepped nor logged).
    pub fn critic_nodes(&self) -> usize {
        match self.cfg.inner {
            InnerLoop::Critic => self.critic.nodes(),
            InnerLoop::ComputedTorque { .. } => 0,
        }
    }

    /// The trajectory modifier (latch time, clamp count).
    pub fn modifier(&self) -> &TrajectoryModifier {
        &self.modifier
    }

    /// Steps at which the outer loop clamped `x_r` to the workspace.
    pub fn clamped_steps(&self) -> u64 {
        match &self.fixed {
            Some(f) => f.clamped_steps(),
            None => self.modifier.clamped_steps(),
        }
    }

    /// Weights recorded every `weight_log_every` steps: rows of `1 + l`
    /// values `[t, ŵ_1 … ŵ_l]`.
    pub fn weight_log(&self) -> &[f64] {
        &self.weight_log
    }

    /// Reserve room for the weight log of a run of `steps` steps.
    pub fn reserve_weight_log(&mut self, steps: u64) {
        if let Some(rows) = (steps as usize).checked_div(self.cfg.weight_log_every) {
            self.weight_log
                .reserve((rows + 2) * (1 + self.critic.nodes()));
        }
    }
}

impl Controller for AdpAdmittance {
    fn name(&self) -> &'static str {
        "adp_admittance"
    }

    fn compute(&mut self, obs: &Observation, tau: &mut [f64]) {
        let n = self.n;
        let dt = self.cfg.modifier.dt;
        let t = obs.t;
        let (xd, xd_dot) = self.cfg.reference.at(t);
        self.last_xd = xd;
        let mo = match self.fixed.as_mut() {
            None => self.modifier.step(t, xd, xd_dot, obs.force.x, obs.contact),
            Some(f) => f.step(xd, xd_dot, obs.force.x, obs.contact),
        };
        let (mut p, mut pdot) = (0.0, 0.0);
        for term in &self.cfg.probe {
            let w = std::f64::consts::TAU * term.frequency;
            p += term.amplitude * (w * t + term.phase).sin();
            pdot += term.amplitude * w * (w * t + term.phase).cos();
        }
        let x_r = [mo.x_r[0] + p, mo.x_r[1]];
        let xr_dot = [mo.xr_dot[0] + pdot, mo.xr_dot[1]];
        self.last_mod = ModifierOutput { x_r, xr_dot, ..mo };
        let out = self.clik.step(x_r, xr_dot);
        self.q_r.copy_from_slice(out.q_r);
        self.qd_r.copy_from_slice(out.qd_r);
        let lambda = self.cfg.lambda;
        // s = q̇_e + Λ q_e; f = −M⁻¹(C q̇ + G) − q̈_r + Λ q̇_e; g = M⁻¹ (eq. 3–5).
        for i in 0..n {
            let qe = obs.q[i] - out.q_r[i];
            let qde = obs.qd[i] - out.qd_r[i];
            self.s[i] = qde + lambda * qe;
            self.f[i] = -out.qdd_r[i] + lambda * qde;
        }
        model::bias_torques(&self.model, &mut self.data, &obs.q, &obs.qd);
        model::crba_after_fk(&self.model, &mut self.data);
        if let InnerLoop::ComputedTorque {
            natural_frequency: w,
            damping_ratio: z,
        } = self.cfg.inner
        {
            let (kp, kd) = (w * w, 2.0 * z * w);
            for i in 0..n {
                let qe = obs.q[i] - out.q_r[i];
                let qde = obs.qd[i] - out.qd_r[i];
                self.col[i] = out.qdd_r[i] - kd * qde - kp * qe;
            }
            let a = self.cfg.critic.torque_bound;
            let m = &self.data.mass_matrix;
            for i in 0..n {
                let mut v = self.data.tau[i];
                for j in 0..n {
                    v += m[(i, j)] * self.col[j];
                }
                tau[i] = v.clamp(-a, a);
            }
            self.steps += 1;
            return;
        }
        let ok = linalg::cholesky_in_place(&mut self.data.mass_matrix);
        if !ok {
            tau.fill(f64::NAN); // the runner stops on a non-finite command
            return;
        }
        self.col.copy_from_slice(self.data.tau.as_slice());
        linalg::cholesky_solve(&self.data.mass_matrix, &mut self.col);
        for i in 0..n {
            self.f[i] -= self.col[i];
        }
        for k in 0..n {
            self.col.fill(0.0);
            self.col[k] = 1.0;
            linalg::cholesky_solve(&self.data.mass_matrix, &mut self.col);
            for i in 0..n {
                self.g[i * n + k] = self.col[i];
            }
        }
        self.last_critic = self.critic.step(&self.s, &self.f, &self.g, dt, tau);
        let every = self.cfg.weight_log_every as u64;
        if every > 0 && self.steps % every == 0 {
            self.weight_log.push(t);
            self.weight_log.extend_from_slice(self.critic.weights());
        }
        self.steps += 1;
    }

    fn signal_names(&self) -> Vec<String> {
        let mut v: Vec<String> = ["x_d", "y_d", "x_r", "y_r", "x_r_law"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for p in ["q_r", "qd_r", "s"] {
            v.extend((0..self.n).map(|i| format!("{p}{i}")));
        }
        v.extend(
            [
                "w_norm",
                "h",
                "hamiltonian",
                "psi",
                "control_cost",
                "modified",
                "clamped",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        v
    }

    fn write_signals(&self, out: &mut [f64]) {
        let n = self.n;
        out[0] = self.last_xd[0];
        out[1] = self.last_xd[1];
        out[2] = self.last_mod.x_r[0];
        out[3] = self.last_mod.x_r[1];
        out[4] = self.last_mod.x_r_law;
        out[5..5 + n].copy_from_slice(&self.q_r);
        out[5 + n..5 + 2 * n].copy_from_slice(&self.qd_r);
        out[5 + 2 * n..5 + 3 * n].copy_from_slice(&self.s);
        let o = 5 + 3 * n;
        let c = &self.last_critic;
        out[o] = c.weights_norm;
        out[o + 1] = c.h;
        out[o + 2] = c.hamiltonian;
        out[o + 3] = c.psi;
        out[o + 4] = c.control_cost;
        out[o + 5] = if self.last_mod.active { 1.0 } else { 0.0 };
        out[o + 6] = if self.last_mod.clamped { 1.0 } else { 0.0 };
    }
}
