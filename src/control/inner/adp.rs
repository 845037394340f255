//! The paper's inner loop: the saturated ADP critic driven by the sliding
//! variable of the joint error dynamics.

use super::critic::{Critic, CriticConfig, CriticStep};
use super::{InnerLoop, JointTarget};
use crate::control::{ControlError, Signal};
use crate::model::{self, linalg, Data, Model};
use crate::plant::Observation;
use std::sync::Arc;

/// The saturated ADP inner loop, eq. (3)–(5) and (39)–(46).
///
/// With `q_e = q − q_r`: the sliding variable `s = q̇_e + Λ q_e` (Λ = λI),
/// its drift `f = −M⁻¹(C q̇ + G) − q̈_r + Λ q̇_e` and input matrix `g = M⁻¹`
/// from the model, then the [`Critic`]'s torque (39) and weight update
/// (45)–(46). In: observation and joint target. Out: `τ`, `|τ_i| ≤ A_i`
/// by construction (`A_i` the critic's `torque_bound`), with or without the
/// gravity feed-forward. Signals: `s{i}`, `w_norm`, `h`, `hamiltonian`,
/// `psi`, `control_cost`.
///
/// # With the gravity feed-forward
///
/// The command is `τ = G̃(q) + τ_c`, where `G̃_i` is `G_i(q)` limited to
/// `±(1 − ρ) A_i` (`ρ` = [`AdpCritic::GRAVITY_RESERVE`]), and every step the
/// critic's bound is set to the residual `A_i − |G̃_i| ≥ ρ A_i`, so
/// `|τ_i| ≤ A_i` whatever the weights: the actuator never clamps. The drift
/// the critic sees is `f = −M⁻¹(C q̇ + G − G̃) − q̈_r + Λ q̇_e`. The critic then
/// learns the value of the error dynamics with gravity cancelled (all of it
/// while `|G_i| ≤ (1 − ρ) A_i`), under a saturated law whose bound moves with
/// the pose: its cost (19)–(21) is that of the residual torque `τ_c`, not of
/// `τ`, and its `U(τ_c)` is measured against the residual bounds.
pub struct AdpCritic {
    model: Arc<Model>,
    data: Data,
    critic: Critic,
    lambda: f64,
    dt: f64,
    weight_log_every: usize,
    n: usize,
    // Scratch: s, f, col (n each); g (n × n, row-major).
    s: Vec<f64>,
    f: Vec<f64>,
    g: Vec<f64>,
    col: Vec<f64>,
    last: CriticStep,
    steps: u64,
    weight_log: Vec<f64>,
    /// Add the model's `G(q)` to the critic's torque (and leave it out of
    /// the drift the critic sees).
    gravity_feedforward: bool,
    /// The feed-forward `G̃(q)` of the last step, n (zero without it).
    gravity: Vec<f64>,
    /// The bounds `A_i` (n): the critic's `torque_bound`, one per joint.
    limit: Vec<f64>,
    /// The critic's residual bounds `A_i − |G̃_i|` (n, scratch).
    residual: Vec<f64>,
}

impl AdpCritic {
    /// The inner loop for `model` with `Λ = lambda I` (1/s, > 0) at control
    /// period `dt` (s), recording the weights every `weight_log_every` steps
    /// (0: never).
    pub fn new(
        model: Arc<Model>,
        critic: CriticConfig,
        lambda: f64,
        dt: f64,
        weight_log_every: usize,
    ) -> Result<Self, ControlError> {
        let n = model.dof();
        critic.validate_for(n)?;
        crate::config::check("lambda", lambda, |v| v > 0.0, "> 0 1/s")?;
        let critic = Critic::new(critic, n);
        Ok(Self {
            data: Data::new(&model),
            limit: critic.bound().to_vec(),
            residual: vec![0.0; n],
            critic,
            lambda,
            dt,
            weight_log_every,
            n,
            s: vec![0.0; n],
            f: vec![0.0; n],
            g: vec![0.0; n * n],
            col: vec![0.0; n],
            last: CriticStep::default(),
            steps: 0,
            weight_log: Vec::new(),
            gravity_feedforward: false,
            gravity: vec![0.0; n],
            model,
        })
    }

    /// The same with the model's gravity torque `G(q)` fed forward when
    /// `on`: the command is `τ = G(q) + τ_critic`, and the critic sees the
    /// drift without gravity, `f = −M⁻¹ C q̇ − q̈_r + Λ q̇_e` (what is left
    /// once `G` is cancelled). Off (the default), `τ = τ_critic`, as in the
    /// paper, whose arm moves in the horizontal plane. On, the critic's
    /// bound follows the pose so that the sum stays within `±A_i` (see the
    /// type's docs).
    pub fn with_gravity_feedforward(mut self, on: bool) -> Self {
        self.gravity_feedforward = on;
        self
    }

    /// The share `ρ` of each bound `A_i` kept for the critic under the
    /// gravity feed-forward: the feed-forward is limited to `±(1 − ρ) A_i`,
    /// so the critic's bound never falls below `ρ A_i`. Some authority must
    /// stay: at a bound of 0 the law (39) has no torque to correct an error
    /// with (and `B2 = …/(2 A_i r)` divides by it), while the feed-forward
    /// alone cannot hold a pose the bound cannot hold anyway. 5 % leaves the
    /// critic a small feedback share at a cost of leaving gravity uncancelled
    /// only in poses that need over 95 % of a joint's torque to hold.
    pub const GRAVITY_RESERVE: f64 = 0.05;

    /// The critic (weights, centres); mutable to set trained weights.
    pub fn critic_mut(&mut self) -> &mut Critic {
        &mut self.critic
    }
}

impl InnerLoop for AdpCritic {
    fn name(&self) -> &'static str {
        "adp_critic"
    }

    fn torque(&mut self, obs: &Observation, target: &JointTarget<'_>, tau: &mut [f64]) {
        let n = self.n;
        let lambda = self.lambda;
        // s = q̇_e + Λ q_e; f = −M⁻¹(C q̇ + G) − q̈_r + Λ q̇_e; g = M⁻¹ (eq. 3–5).
        for i in 0..n {
            let qe = obs.q[i] - target.q_r[i];
            let qde = obs.qd[i] - target.qd_r[i];
            self.s[i] = qde + lambda * qe;
            self.f[i] = -target.qdd_r[i] + lambda * qde;
        }
        if self.gravity_feedforward {
            let g = model::gravity_torques(&self.model, &mut self.data, &obs.q);
            for i in 0..n {
                // G̃_i within ±(1 − ρ) A_i; the critic gets the rest of A_i.
                let a = self.limit[i];
                let top = a - Self::GRAVITY_RESERVE * a;
                self.gravity[i] = g[i].clamp(-top, top);
                self.residual[i] = a - self.gravity[i].abs();
            }
            self.critic.set_bound(&self.residual);
        }
        model::bias_torques(&self.model, &mut self.data, &obs.q, &obs.qd);
        if self.gravity_feedforward {
            // C q̇ + G less the G̃ the feed-forward cancels.
            for i in 0..n {
                self.data.tau[i] -= self.gravity[i];
            }
        }
        model::crba_after_fk(&self.model, &mut self.data);
        if !linalg::cholesky_in_place(&mut self.data.mass_matrix) {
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
        self.last = self.critic.step(&self.s, &self.f, &self.g, self.dt, tau);
        if self.gravity_feedforward {
            for i in 0..n {
                // |τ_c| ≤ A_i − |G̃_i|, so the clamp only catches the last
                // ulp that rounding the two terms may add.
                let a = self.limit[i];
                tau[i] = (tau[i] + self.gravity[i]).clamp(-a, a);
            }
        }
        let every = self.weight_log_every as u64;
        if every > 0 && self.steps % every == 0 {
            self.weight_log.push(obs.t);
            self.weight_log.extend_from_slice(self.critic.weights());
        }
        self.steps += 1;
    }

    fn signals(&self) -> Vec<Signal> {
        let mut v: Vec<Signal> = (0..self.n)
            .map(|i| {
                Signal::new(
                    format!("s{i}"),
                    "rad/s",
                    "sliding variable s = q̇_e + Λ q_e, eq. (3)",
                )
            })
            .collect();
        v.extend([
            Signal::new("w_norm", "1", "‖ŵ‖ after the update"),
            Signal::new("h", "1", "the stabilising switch h of (45), 0 or 1"),
            Signal::new(
                "hamiltonian",
                "1",
                "the approximate Hamiltonian Ĥ, eq. (40)",
            ),
            Signal::new("psi", "1", "state cost ψ(s) = sᵀ Q s"),
            Signal::new("control_cost", "1", "control cost U(τ), eq. (21)"),
        ]);
        v
    }

    fn write_signals(&self, out: &mut [f64]) {
        let n = self.n;
        out[..n].copy_from_slice(&self.s);
        let c = &self.last;
        out[n] = c.weights_norm;
        out[n + 1] = c.h;
        out[n + 2] = c.hamiltonian;
        out[n + 3] = c.psi;
        out[n + 4] = c.control_cost;
    }

    fn critic(&self) -> Option<&Critic> {
        Some(&self.critic)
    }

    fn log_columns(&self) -> Vec<String> {
        if self.weight_log_every == 0 {
            return Vec::new();
        }
        let mut v = vec!["t".to_string()];
        v.extend((0..self.critic.nodes()).map(|j| format!("w{j}")));
        v
    }

    fn drain_log(&mut self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.weight_log);
        self.weight_log.clear();
    }
}
