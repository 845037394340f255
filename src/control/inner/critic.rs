//! The saturated ADP critic controller, paper eq. (19)–(46).
//!
//! Critic `Ĵ(s) = ŵᵀ S(s)` with Gaussian radial basis nodes
//! `S_j(s) = exp(−‖s − c_j‖² / η²)`; control (39)
//! `τ = −A tanh(B2)`, `B2 = (1/(2A)) R⁻¹ gᵀ ∇Sᵀ ŵ`, bounded by `±A` by
//! construction; weights by the update law (45)–(46).

use crate::config::{check, InvalidSetting};

/// Critic settings (paper Sec. 4.1 values as defaults). Scenario section `[critic]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CriticConfig {
    /// Torque bound `A`, N·m (default 6). Not a scenario key: the scenario
    /// sets it to `robot.torque_limit`, the actuator's bound.
    #[serde(skip)]
    pub torque_bound: f64,
    /// Per-axis node coordinates; the centres are their n-fold grid
    /// (default `[−1.5, −0.5, −0.1, 0, 0.1, 0.5, 1.5]`: 49 nodes for n = 2).
    pub centres: Vec<f64>,
    /// RBF width `η` of `S_j(s) = exp(−‖s − c_j‖²/η²)`, > 0 (default 0.6).
    pub eta: f64,
    /// Learning rate `α_H` of the update (45), ≥ 0 (default 30).
    pub alpha_h: f64,
    /// State weight: `Q = q I` in `ψ(s) = sᵀ Q s`, ≥ 0 (default 200).
    pub q: f64,
    /// Control weight: `R = r I` in `U(τ)` (21), > 0 (default 0.006).
    pub r: f64,
    /// Robustifying term `F1` of (45), every entry, finite (default 1e−6).
    pub f1: f64,
    /// Robustifying term `F2 = f2 I` of (45), finite (default 1e−8).
    pub f2: f64,
    /// Initial weights `ŵ(0)`, every entry, finite (default 0).
    pub w0: f64,
}

impl Default for CriticConfig {
    fn default() -> Self {
        Self {
            torque_bound: 6.0,
            centres: vec![-1.5, -0.5, -0.1, 0.0, 0.1, 0.5, 1.5],
            eta: 0.6,
            alpha_h: 30.0,
            q: 200.0,
            r: 0.006,
            f1: 1e-6,
            f2: 1e-8,
            w0: 0.0,
        }
    }
}

impl CriticConfig {
    /// Range checks (keys are the field names).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("torque_bound", self.torque_bound, |v| v > 0.0, "> 0 N·m")?;
        check("eta", self.eta, |v| v > 0.0, "> 0")?;
        check("alpha_h", self.alpha_h, |v| v >= 0.0, "≥ 0")?;
        check("q", self.q, |v| v >= 0.0, "≥ 0")?;
        check("r", self.r, |v| v > 0.0, "> 0")?;
        check("f1", self.f1, |_| true, "finite")?;
        check("f2", self.f2, |_| true, "finite")?;
        check("w0", self.w0, |_| true, "finite")?;
        if self.centres.is_empty() || self.centres.iter().any(|v| !v.is_finite()) {
            return Err(InvalidSetting::new(
                "centres",
                format!("{:?}", self.centres),
                "a non-empty list of finite numbers",
            ));
        }
        Ok(())
    }
}

/// `ln(1 − tanh² b)` without overflow (eq. 43–44):
/// `ln 4 − 2|b| − 2 ln(1 + e^(−2|b|))`. Finite for any finite `b`.
pub fn ln_one_minus_tanh2(b: f64) -> f64 {
    let a = b.abs();
    4f64.ln() - 2.0 * a - 2.0 * (-2.0 * a).exp().ln_1p()
}

/// The sign function with `sgn(0) = 0` (Rust's `signum(0.0)` is 1).
fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// What one critic step reports besides the torque.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CriticStep {
    /// Approximate Hamiltonian `Ĥ` (40).
    pub hamiltonian: f64,
    /// The stabilising switch `h` (0 or 1).
    pub h: f64,
    /// `‖ŵ‖` after the update.
    pub weights_norm: f64,
    /// The state cost `ψ(s) = sᵀ Q s`.
    pub psi: f64,
    /// The control cost `U(τ)` of (21), evaluated in closed form.
    pub control_cost: f64,
}

/// The critic and its weights.
///
/// In (each control step): the sliding variable `s` (n), the drift `f`
/// (n) and input matrix `g = M⁻¹` (n × n, row-major) of the error dynamics
/// (4)–(5), and the period `dt` (s). Out: the torque `τ` (n, N·m, in
/// `[−A, A]`) and a [`CriticStep`]; the weights advance by explicit Euler.
#[derive(Debug, Clone)]
pub struct Critic {
    cfg: CriticConfig,
    n: usize,
    /// Node centres, l × n row-major.
    centres: Vec<f64>,
    /// Weights ŵ, l.
    w: Vec<f64>,
    // Scratch: S (l), ∇S (l × n), ∇Sᵀŵ (n), B2 (n), tanh B2 (n), u = f − A g tanh B2 (n), φ (l), ẇ (l).
    s_val: Vec<f64>,
    grad: Vec<f64>,
    grad_w: Vec<f64>,
    b2: Vec<f64>,
    th: Vec<f64>,
    closed: Vec<f64>,
    phi: Vec<f64>,
    wdot: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
}

impl Critic {
    /// A critic for `n` joints: `l = centres.len()ⁿ` nodes.
    pub fn new(cfg: CriticConfig, n: usize) -> Self {
        let k = cfg.centres.len();
        let l = k.pow(n as u32);
        let mut centres = Vec::with_capacity(l * n);
        for idx in 0..l {
            let mut rest = idx;
            let mut c = vec![0.0; n];
            for d in (0..n).rev() {
                c[d] = cfg.centres[rest % k];
                rest /= k;
            }
            centres.extend(c);
        }
        Self {
            w: vec![cfg.w0; l],
            n,
            centres,
            s_val: vec![0.0; l],
            grad: vec![0.0; l * n],
            grad_w: vec![0.0; n],
            b2: vec![0.0; n],
            th: vec![0.0; n],
            closed: vec![0.0; n],
            phi: vec![0.0; l],
            wdot: vec![0.0; l],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            cfg,
        }
    }

    /// Number of nodes `l`.
    pub fn nodes(&self) -> usize {
        self.w.len()
    }

    /// The weights ŵ (l).
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// Replace the weights (l values).
    pub fn set_weights(&mut self, w: &[f64]) {
        self.w.copy_from_slice(w);
    }

    /// The node centres, l × n row-major.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// Evaluate `S(s)` and `∇S(s)` into the scratch buffers.
    fn basis(&mut self, s: &[f64]) {
        let n = self.n;
        let inv = 1.0 / (self.cfg.eta * self.cfg.eta);
        for ((c, sv), grad_row) in self
            .centres
            .chunks_exact(n)
            .zip(self.s_val.iter_mut())
            .zip(self.grad.chunks_exact_mut(n))
        {
            let d2: f64 = s.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
            let sj = (-d2 * inv).exp();
            *sv = sj;
            for ((g, si), ci) in grad_row.iter_mut().zip(s).zip(c) {
                *g = -2.0 * (si - ci) * inv * sj;
            }
        }
    }

    /// The saturated control (39) for the current weights: writes `τ` and
    /// leaves `B2`, `tanh B2` in scratch.
    pub fn torque(&mut self, s: &[f64], g: &[f64], tau: &mut [f64]) {
        let n = self.n;
        self.basis(s);
        // ∇Sᵀ ŵ (n), accumulated node by node (each component's sum in node
        // order from −0.0, as `Iterator::sum`).
        self.grad_w.fill(-0.0);
        for (grad_row, w) in self.grad.chunks_exact(n).zip(&self.w) {
            for (gw, g) in self.grad_w.iter_mut().zip(grad_row) {
                *gw += g * w;
            }
        }
        let a = self.cfg.torque_bound;
        let scale = 1.0 / (2.0 * a * self.cfg.r);
        for i in 0..n {
            // (gᵀ ∇Sᵀŵ)_i = Σ_k g[k][i] (∇Sᵀŵ)_k.
            let v: f64 = (0..n).map(|k| g[k * n + i] * self.grad_w[k]).sum();
            self.b2[i] = scale * v;
            self.th[i] = self.b2[i].tanh();
            tau[i] = -a * self.th[i];
        }
    }

    /// Compute the torque and advance the weights by one period.
    pub fn step(
        &mut self,
        s: &[f64],
        f: &[f64],
        g: &[f64],
        dt: f64,
        tau: &mut [f64],
    ) -> CriticStep {
        let n = self.n;
        let l = self.w.len();
        self.torque(s, g, tau);
        let a = self.cfg.torque_bound;
        let r = self.cfg.r;
        // closed = f − A g tanh(B2)  (= f + g τ).
        for i in 0..n {
            let gt: f64 = (0..n).map(|k| g[i * n + k] * self.th[k]).sum();
            self.closed[i] = f[i] - a * gt;
        }
        // One pass over the nodes: φ = ∇S closed (l), ŵᵀ∇S f and Σ φ².
        // Each sum runs in node order from −0.0, as `Iterator::sum` does, so
        // the result is the same to the bit as separate passes.
        let mut wf = -0.0;
        let mut phi2 = -0.0;
        for ((phi, grad_row), w) in self
            .phi
            .iter_mut()
            .zip(self.grad.chunks_exact(n))
            .zip(&self.w)
        {
            let mut p = -0.0;
            let mut gf = -0.0;
            for i in 0..n {
                p += grad_row[i] * self.closed[i];
                gf += grad_row[i] * f[i];
            }
            *phi = p;
            wf += w * gf;
            phi2 += p * p;
        }
        let psi: f64 = self.cfg.q * s.iter().map(|v| v * v).sum::<f64>();
        let log_term: f64 = self.b2.iter().map(|&b| ln_one_minus_tanh2(b)).sum();
        let ham = wf + psi + a * a * r * log_term;
        let ms = 1.0 + phi2;
        let phi1_w: f64 = (0..l).map(|j| self.phi[j] / ms * self.w[j]).sum();
        let h = if s.iter().zip(&self.closed).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            0.0
        } else {
            1.0
        };
        // tmp = g (I − Z) gᵀ s  (n);  tmp2 = g (tanh B2 − sgn B2)  (n).
        for i in 0..n {
            self.tmp2[i] =
                (0..n).map(|k| g[k * n + i] * s[k]).sum::<f64>() * (1.0 - self.th[i] * self.th[i]);
        }
        for i in 0..n {
            self.tmp[i] = (0..n).map(|k| g[i * n + k] * self.tmp2[k]).sum();
        }
        for i in 0..n {
            self.tmp2[i] = (0..n)
                .map(|k| g[i * n + k] * (self.th[k] - sgn(self.b2[k])))
                .sum();
        }
        let alpha = self.cfg.alpha_h;
        // ŵ̇ (46) node by node, ŵ ← ŵ + dt ŵ̇, and ‖ŵ‖² of the new weights,
        // in node order (each node's rate uses only its own old weight).
        let mut w2 = -0.0;
        for (((wdot, grad_row), w), phi) in self
            .wdot
            .iter_mut()
            .zip(self.grad.chunks_exact(n))
            .zip(self.w.iter_mut())
            .zip(&self.phi)
        {
            let stab: f64 = grad_row.iter().zip(&self.tmp).map(|(a, b)| a * b).sum();
            let robust: f64 = grad_row.iter().zip(&self.tmp2).map(|(a, b)| a * b).sum();
            *wdot = -alpha * phi / (ms * ms) * ham
                + 0.5 * alpha * h * stab
                + alpha * (a * robust * phi1_w / ms - (self.cfg.f2 * *w - self.cfg.f1 * phi1_w));
            *w += dt * *wdot;
            w2 += *w * *w;
        }
        // U(τ) = 2 A r Σ ∫0^τ tanh⁻¹(v/A) dv = A² r Σ [2 u atanh(u) + ln(1 − u²)], u = τ/A.
        let control_cost: f64 = tau
            .iter()
            .map(|&t| {
                let u = (t / a).clamp(-1.0, 1.0);
                if u.abs() >= 1.0 {
                    // Limit of the integral at the bound: 2 ln 2 per unit A² r.
                    a * a * r * 2.0 * std::f64::consts::LN_2
                } else {
                    a * a * r * (2.0 * u * u.atanh() + (1.0 - u * u).ln())
                }
            })
            .sum();
        CriticStep {
            hamiltonian: ham,
            h,
            weights_norm: w2.sqrt(),
            psi,
            control_cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_one_minus_tanh2_matches_naive_and_stays_finite() {
        for &b in &[0.0, 0.3, -1.7, 4.0, -5.0] {
            let naive = (1.0 - f64::tanh(b).powi(2)).ln();
            assert!((ln_one_minus_tanh2(b) - naive).abs() < 1e-9, "{b}");
        }
        for &b in &[19.5, 50.0, 1e3, 1e6, -1e6] {
            let v = ln_one_minus_tanh2(b);
            assert!(v.is_finite(), "{b}");
            // Asymptote ln 4 − 2|b|.
            assert!((v - (4f64.ln() - 2.0 * f64::abs(b))).abs() < 1e-9);
        }
        assert_eq!((1.0 - f64::tanh(20.0).powi(2)).ln(), f64::NEG_INFINITY);
    }

    #[test]
    fn grid_has_49_nodes_for_two_joints() {
        let c = Critic::new(CriticConfig::default(), 2);
        assert_eq!(c.nodes(), 49);
        assert_eq!(&c.centres()[..4], &[-1.5, -1.5, -1.5, -0.5]);
        assert_eq!(Critic::new(CriticConfig::default(), 3).nodes(), 343);
    }

    #[test]
    fn zero_weights_give_zero_torque_and_the_switch_pulls_toward_stability() {
        // ψ = 0 isolates the switch term: with ŵ = 0 the Hamiltonian is 0.
        let mut c = Critic::new(
            CriticConfig {
                q: 0.0,
                ..CriticConfig::default()
            },
            2,
        );
        let g = [2.0, -0.5, -0.5, 3.0];
        let s = [0.4, -0.2];
        // Drift pointing away from the origin: V_s grows, so h = 1.
        let f = [1.0, -0.5];
        let mut tau = [0.0; 2];
        let out = c.step(&s, &f, &g, 1e-3, &mut tau);
        assert_eq!(tau, [0.0, 0.0]);
        assert_eq!(out.h, 1.0);
        assert!(out.weights_norm > 0.0);
        // After the update the new torque opposes s (sᵀ g τ < 0).
        let mut tau2 = [0.0; 2];
        c.torque(&s, &g, &mut tau2);
        let gt = [
            g[0] * tau2[0] + g[1] * tau2[1],
            g[2] * tau2[0] + g[3] * tau2[1],
        ];
        assert!(s[0] * gt[0] + s[1] * gt[1] < 0.0, "{tau2:?}");
    }
}
