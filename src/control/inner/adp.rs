//! The paper's inner loop: the saturated ADP critic driven by the sliding
//! variable of the joint error dynamics.

use super::critic::{Critic, CriticConfig, CriticCoordinates, CriticStep};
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
///
/// # Decoupled coordinates (`critic.coordinates = "decoupled"`)
///
/// Every step, with the Cholesky factor `M(q) = L Lᵀ` written as
/// `M = U D Uᵀ` (`U = L diag(L_kk)⁻¹` unit lower triangular,
/// `D = diag(L_kk²)`), the critic runs its unchanged law (39)–(46) on
/// `s̃ = Uᵀ s`, drift `f̃ = Uᵀ f` and input matrix `g̃ = I`, and returns
/// `u`; the command is `τ_c = U D u`. Since `Uᵀ M⁻¹ U D = I`, `ds̃/dt = f̃ + u`
/// up to `U̇ᵀ s` (left out: second order in the error and the arm's speed):
/// n decoupled integrators, each in rad/s with an input in rad/s², whatever
/// the arm's inertias. Every `u_k` has the bound
/// `c = min_i Â_i / Σ_{j ≤ i} |L_ij| L_jj`, with `Â_i` the bound the joint
/// coordinates would use (`A_i`, or `A_i − |G̃_i|` under the feed-forward):
/// row `i` of `U D` is `L_ij L_jj` for `j ≤ i`, so
/// `|τ_c,i| ≤ Σ_{j ≤ i} |L_ij| L_jj c ≤ Â_i` by construction. (A bound per
/// coordinate, larger on the distal ones, would be feasible too; it
/// tracked worse: docs/findings.md §13.) The recorded `s{i}` stay the joint
/// coordinates' `s`.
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
    /// The coordinates the critic works in.
    coordinates: CriticCoordinates,
    /// Decoupled coordinates' scratch: `s̃`, `f̃`, the bound `c` (n equal
    /// entries, for `Critic::set_bound`), the critic's `u` (n each) and the
    /// identity input matrix (n × n).
    s_dec: Vec<f64>,
    f_dec: Vec<f64>,
    bound_dec: Vec<f64>,
    u_dec: Vec<f64>,
    eye: Vec<f64>,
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
        let coordinates = critic.coordinates;
        let critic = Critic::new(critic, n);
        let mut eye = vec![0.0; n * n];
        for i in 0..n {
            eye[i * n + i] = 1.0;
        }
        Ok(Self {
            data: Data::new(&model),
            limit: critic.bound().to_vec(),
            residual: critic.bound().to_vec(),
            coordinates,
            s_dec: vec![0.0; n],
            f_dec: vec![0.0; n],
            bound_dec: vec![0.0; n],
            u_dec: vec![0.0; n],
            eye,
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

    /// One critic step in decoupled coordinates (see the type's docs), with
    /// `data.mass_matrix` holding the Cholesky factor `L` in its lower
    /// triangle, `s`, `f` in joint coordinates and `residual` the joint
    /// bounds `Â_i`; writes `τ_c = U D u`.
    fn decoupled_step(&mut self, tau: &mut [f64]) {
        let n = self.n;
        let l = &self.data.mass_matrix;
        // s̃_k = Σ_{i≥k} U_ik s_i, f̃_k = Σ_{i≥k} U_ik f_i, U_ik = L_ik / L_kk.
        for k in 0..n {
            let lkk = l[(k, k)];
            let (mut sk, mut fk) = (0.0, 0.0);
            for i in k..n {
                let u = l[(i, k)] / lkk;
                sk += u * self.s[i];
                fk += u * self.f[i];
            }
            self.s_dec[k] = sk;
            self.f_dec[k] = fk;
        }
        // c = min_i Â_i / Σ_{j≤i} |(U D)_ij|, (U D)_ij = L_ij L_jj.
        let mut c = f64::INFINITY;
        for i in 0..n {
            let row: f64 = (0..=i).map(|j| (l[(i, j)] * l[(j, j)]).abs()).sum();
            c = c.min(self.residual[i] / row);
        }
        self.bound_dec.fill(c);
        self.critic.set_bound(&self.bound_dec);
        self.last = self.critic.step(
            &self.s_dec,
            &self.f_dec,
            &self.eye,
            self.dt,
            &mut self.u_dec,
        );
        for (i, t) in tau.iter_mut().enumerate() {
            *t = (0..=i).map(|k| l[(i, k)] * l[(k, k)] * self.u_dec[k]).sum();
        }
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
        // One forward kinematics at q serves G(q), C q̇ + G and M(q).
        model::forward_kinematics(&self.model, &mut self.data, &obs.q);
        let gravity = self.model.gravity;
        if self.gravity_feedforward {
            model::rnea_after_fk(&self.model, &mut self.data, None, None, gravity);
            let g = &self.data.tau;
            for i in 0..n {
                // G̃_i within ±(1 − ρ) A_i; the critic gets the rest of A_i.
                let a = self.limit[i];
                let top = a - Self::GRAVITY_RESERVE * a;
                self.gravity[i] = g[i].clamp(-top, top);
                self.residual[i] = a - self.gravity[i].abs();
            }
            if self.coordinates == CriticCoordinates::Joint {
                self.critic.set_bound(&self.residual);
            }
        }
        model::rnea_after_fk(&self.model, &mut self.data, Some(&obs.qd), None, gravity);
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
        match self.coordinates {
            CriticCoordinates::Joint => {
                // g = M⁻¹, column by column (decoupled coordinates need none).
                for k in 0..n {
                    self.col.fill(0.0);
                    self.col[k] = 1.0;
                    linalg::cholesky_solve(&self.data.mass_matrix, &mut self.col);
                    for i in 0..n {
                        self.g[i * n + k] = self.col[i];
                    }
                }
                self.last = self.critic.step(&self.s, &self.f, &self.g, self.dt, tau);
            }
            CriticCoordinates::Decoupled => self.decoupled_step(tau),
        }
        if self.gravity_feedforward {
            for i in 0..n {
                // |τ_c| ≤ A_i − |G̃_i|, so the clamp only catches the last
                // ulp that rounding the two terms may add.
                let a = self.limit[i];
                tau[i] = (tau[i] + self.gravity[i]).clamp(-a, a);
            }
        } else if self.coordinates == CriticCoordinates::Decoupled {
            // |τ_i| ≤ A_i by the choice of c; the clamp catches rounding.
            for (t, &a) in tau.iter_mut().zip(&self.limit) {
                *t = t.clamp(-a, a);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::inner::CriticBasis;

    fn arm7() -> Arc<Model> {
        let text = include_str!("../../../urdf/arm7.urdf");
        let mut m = Model::from_urdf_str_with_tip(text, None, Some("tool")).unwrap();
        m.gravity = nalgebra::Vector3::new(0.0, 0.0, -9.81);
        Arc::new(m)
    }

    /// A small deterministic generator (xorshift), values in [−1, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn config(model: &Model, coordinates: CriticCoordinates) -> CriticConfig {
        CriticConfig {
            torque_bound: model.effort_limits(),
            basis: CriticBasis::Additive,
            coordinates,
            ..CriticConfig::default()
        }
    }

    /// A state near the ready pose and a joint target that does not match it.
    fn state(rng: &mut Rng, n: usize) -> (Observation, [Vec<f64>; 3]) {
        let q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
        let mut obs = Observation::zeros(n);
        for i in 0..n {
            obs.q[i] = q0[i] + 0.4 * rng.next();
            obs.qd[i] = 0.5 * rng.next();
        }
        let q_r: Vec<f64> = obs.q.iter().map(|q| q + 0.05 * rng.next()).collect();
        let qd_r: Vec<f64> = (0..n).map(|_| 0.3 * rng.next()).collect();
        let qdd_r: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        (obs, [q_r, qd_r, qdd_r])
    }

    /// The decoupled command, recomputed from its definition: `M = L Lᵀ`,
    /// `U = L diag(L_kk)⁻¹`, `D = diag(L_kk²)`, `s̃ = Uᵀ s`, the critic's
    /// `u` for `s̃` with input matrix `I` and bound
    /// `c = min_i Â_i / Σ_j |L_ij| L_jj`, then `τ = G̃ + U D u`; and the
    /// weights advance as the bare critic's do on `s̃`, `f̃ = Uᵀ f`, `I`,
    /// with `f = −M⁻¹(C q̇ + G − G̃) − q̈_r + λ q̇_e`.
    #[test]
    fn decoupled_step_is_the_bare_critic_on_transformed_error_dynamics() {
        let model = arm7();
        let n = model.dof();
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let w: Vec<f64> = (0..7 * n).map(|_| 0.5 * rng.next()).collect();
        for _ in 0..20 {
            let (obs, [q_r, qd_r, qdd_r]) = state(&mut rng, n);
            let target = JointTarget {
                q_r: &q_r,
                qd_r: &qd_r,
                qdd_r: &qdd_r,
            };
            let cfg = config(&model, CriticCoordinates::Decoupled);
            let mut adp = AdpCritic::new(model.clone(), cfg.clone(), 10.0, 1e-3, 0)
                .unwrap()
                .with_gravity_feedforward(true);
            adp.critic_mut().set_weights(&w);
            let mut tau = vec![0.0; n];
            adp.torque(&obs, &target, &mut tau);

            let mut data = Data::new(&model);
            let limit = model.effort_limits();
            let grav: Vec<f64> = model::gravity_torques(&model, &mut data, &obs.q)
                .iter()
                .copied()
                .collect();
            let gt: Vec<f64> = (0..n)
                .map(|i| grav[i].clamp(-0.95 * limit[i], 0.95 * limit[i]))
                .collect();
            let m = model::crba(&model, &mut data, &obs.q).clone();
            let l = m.clone().cholesky().unwrap().l();
            let c = (0..n)
                .map(|i| {
                    let row: f64 = (0..=i).map(|j| (l[(i, j)] * l[(j, j)]).abs()).sum();
                    (limit[i] - gt[i].abs()) / row
                })
                .fold(f64::INFINITY, f64::min);
            let s: Vec<f64> = (0..n)
                .map(|i| obs.qd[i] - qd_r[i] + 10.0 * (obs.q[i] - q_r[i]))
                .collect();
            let st: Vec<f64> = (0..n)
                .map(|k| (k..n).map(|i| l[(i, k)] / l[(k, k)] * s[i]).sum())
                .collect();
            let mut bare = Critic::new(
                CriticConfig {
                    torque_bound: vec![c],
                    ..cfg
                },
                n,
            );
            bare.set_weights(&w);
            let mut eye = vec![0.0; n * n];
            for i in 0..n {
                eye[i * n + i] = 1.0;
            }
            let bias: Vec<f64> = model::bias_torques(&model, &mut data, &obs.q, &obs.qd)
                .iter()
                .copied()
                .collect();
            let rhs = nalgebra::DVector::from_iterator(n, (0..n).map(|i| bias[i] - gt[i]));
            let minv_b = m.clone().cholesky().unwrap().solve(&rhs);
            let f: Vec<f64> = (0..n)
                .map(|i| -minv_b[i] - qdd_r[i] + 10.0 * (obs.qd[i] - qd_r[i]))
                .collect();
            let ft: Vec<f64> = (0..n)
                .map(|k| (k..n).map(|i| l[(i, k)] / l[(k, k)] * f[i]).sum())
                .collect();
            let mut u = vec![0.0; n];
            bare.step(&st, &ft, &eye, 1e-3, &mut u);
            for (j, (a, b)) in adp.critic.weights().iter().zip(bare.weights()).enumerate() {
                assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "ŵ{j}: {a} vs {b}");
            }
            for i in 0..n {
                let want: f64 = gt[i] + (0..=i).map(|k| l[(i, k)] * l[(k, k)] * u[k]).sum::<f64>();
                assert!(
                    (tau[i] - want).abs() <= 1e-9 * (1.0 + want.abs()),
                    "joint {i}: {} vs {want}",
                    tau[i]
                );
            }
        }
    }

    /// Whatever the weights, the decoupled command stays within each
    /// joint's bound, with the feed-forward and without, and large weights
    /// drive some joint to within 1 % of it (the bound is not so
    /// conservative that the critic has no authority).
    #[test]
    fn decoupled_torque_stays_within_the_bounds_and_reaches_them() {
        let model = arm7();
        let n = model.dof();
        let limit = model.effort_limits();
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for ff in [false, true] {
            let mut reached = false;
            for _ in 0..50 {
                let (obs, [q_r, qd_r, qdd_r]) = state(&mut rng, n);
                let target = JointTarget {
                    q_r: &q_r,
                    qd_r: &qd_r,
                    qdd_r: &qdd_r,
                };
                let cfg = config(&model, CriticCoordinates::Decoupled);
                let mut adp = AdpCritic::new(model.clone(), cfg, 10.0, 1e-3, 0)
                    .unwrap()
                    .with_gravity_feedforward(ff);
                let w: Vec<f64> = (0..7 * n).map(|_| 1e3 * rng.next()).collect();
                adp.critic_mut().set_weights(&w);
                let mut tau = vec![0.0; n];
                adp.torque(&obs, &target, &mut tau);
                for i in 0..n {
                    assert!(
                        tau[i].abs() <= limit[i],
                        "joint {i}: {} > {}",
                        tau[i],
                        limit[i]
                    );
                    reached |= tau[i].abs() > 0.99 * limit[i];
                }
            }
            assert!(reached, "feed-forward {ff}: no joint came near its bound");
        }
    }

    #[test]
    fn joint_coordinates_are_the_default() {
        assert_eq!(
            CriticConfig::default().coordinates,
            CriticCoordinates::Joint
        );
    }
}
