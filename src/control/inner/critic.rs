//! The saturated ADP critic controller, paper eq. (19)–(46), with a torque
//! bound `A_i` per joint.
//!
//! Critic `Ĵ(s) = ŵᵀ S(s)` with Gaussian radial basis nodes (a product grid
//! `S_j(s) = exp(−‖s − c_j‖² / η²)`, or one-dimensional nodes
//! `S_{i,c}(s) = exp(−(s_i − c)² / η²)` per joint: [`CriticBasis`]);
//! control (39) `τ_i = −A_i tanh(B2_i)`,
//! `B2_i = (gᵀ ∇Sᵀ ŵ)_i / (2 A_i r)`, bounded by `±A_i` by construction;
//! weights by the update law (45)–(46).
//!
//! # Per-joint bounds, from the paper's structure
//!
//! With `A = diag(A_i)` the control cost (21) becomes
//! `U(τ) = 2 Σ_i ∫₀^{τ_i} A_i r tanh⁻¹(v/A_i) dv`. The stationary point of
//! the Hamiltonian `ŵᵀ∇S (f + g τ) + ψ + U(τ)` in `τ_i` is
//! `(gᵀ∇Sᵀŵ)_i + 2 A_i r tanh⁻¹(τ_i/A_i) = 0`, i.e. (39) with `B2_i` above.
//! In closed form `U = Σ_i A_i² r [2 u_i tanh⁻¹ u_i + ln(1 − u_i²)]`,
//! `u_i = τ_i/A_i`; at the optimum `ŵᵀ∇S g τ = −Σ_i 2 A_i² r B2_i tanh B2_i`
//! cancels the first part of `U`, which leaves (40) as
//! `Ĥ = ŵᵀ∇S f + ψ + Σ_i A_i² r ln(1 − tanh² B2_i)`. The closed-loop drift
//! is `f + g τ = f − g A tanh(B2)` and the robustifying term of (45) reads
//! `∇S g A (tanh B2 − sgn B2)`. The stabilising term keeps its form:
//! `∂τ_i/∂ŵ = −A_i (1 − tanh² B2_i) ∂B2_i/∂ŵ` and `∂B2_i/∂ŵ` carries
//! `1/A_i`, so `A_i` cancels there. With every `A_i` equal the critic runs
//! the scalar arithmetic of the paper's law (`A` factored out of the sums),
//! so the paper's results are unchanged to the bit.

mod basis;
mod grid;
mod settings;

use basis::{eval_additive, eval_basis, AxisScratch};
use grid::{per_row_len, Grid, Rates};

pub use settings::{CriticBasis, CriticConfig, CriticCoordinates, InitialWeights};

/// `ln(1 − tanh² b)` without overflow (eq. 43–44), as the step takes it
/// from [`saturation`]. Finite for any finite `b`.
pub fn ln_one_minus_tanh2(b: f64) -> f64 {
    saturation(b).1
}

/// The saturated law's three functions of one `B2 = b`, from one `expm1`
/// and one `ln_1p`: `(tanh b, ln(1 − tanh² b), 2 b tanh b + ln(1 − tanh² b))`.
/// The last is the control cost (21) of `τ = −A tanh b` per unit `A² r`,
/// `2 u atanh u + ln(1 − u²)` at `u = −tanh b`, without `atanh` near the
/// bound (where `u` rounds to ±1). With `a = |b|`, `m = e^(−2a) − 1`:
/// `tanh a = −m/(2 + m)`, `ln(1 − tanh² a) = −2a − 2 ln(1 + m/2)`, and
/// `2a tanh a = 2a − 4a (1 + m)/(2 + m)`; all finite for any finite `b`
/// (at `b = 0`: `(0, 0, 0)`; as `|b| → ∞`: `(±1, ln 4 − 2|b|, ln 4)`).
#[inline(always)]
pub fn saturation(b: f64) -> (f64, f64, f64) {
    let a = b.abs();
    let m = (-2.0 * a).exp_m1();
    let t = -m / (2.0 + m);
    let l = 2.0 * (0.5 * m).ln_1p();
    // The cost with the two 2a cancelled: −2 ln(1 + m/2) − 4a (1 + m)/(2 + m).
    (
        t.copysign(b),
        -2.0 * a - l,
        -l - 4.0 * a * (1.0 + m) / (2.0 + m),
    )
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
/// (4)–(5), and the period `dt` (s). Out: the torque `τ` (n, N·m, `τ_i` in
/// `[−A_i, A_i]`) and a [`CriticStep`]; the weights advance by explicit
/// Euler. The bounds `A_i` start as `CriticConfig::torque_bound` and may be
/// changed between steps ([`Critic::set_bound`]).
///
/// Node order: the grid's first coordinate varies slowest; the additive
/// basis lists joint 0's `k` nodes (in the order of `centres`), then joint
/// 1's, and so on (node `j` belongs to joint `j / k`). In the additive basis
/// each node's gradient has a single non-zero entry, which is all that is
/// stored and used: a step costs O(l + n²) there, O(l·n + n²) on the grid.
#[derive(Debug, Clone)]
pub struct Critic {
    cfg: CriticConfig,
    n: usize,
    /// The layout in use (never `Auto`).
    basis: CriticBasis,
    /// Values per axis, `cfg.centres.len()`.
    k: usize,
    /// `A_i` (n).
    bound: Vec<f64>,
    /// `1 / (2 A_i r)` (n).
    gain: Vec<f64>,
    /// `Some(A)` when every `A_i` is `A`: the step then runs the scalar
    /// arithmetic of the paper's law (`A` factored out of the sums), which
    /// the per-joint form would round differently.
    uniform: Option<f64>,
    /// Node centres, l × n row-major (additive: NaN off the node's joint).
    centres: Vec<f64>,
    /// Weights ŵ, l.
    w: Vec<f64>,
    // Scratch: S (l); ∇S (additive: l, the one non-zero entry ∂S_j/∂s_{j/k};
    // the grid stores none); ∇Sᵀŵ (n), B2 (n), tanh B2 (n),
    // closed = f − g A tanh B2 (n), φ (l), ẇ (l).
    s_val: Vec<f64>,
    grad: Vec<f64>,
    grad_w: Vec<f64>,
    b2: Vec<f64>,
    th: Vec<f64>,
    /// `ln(1 − tanh² B2)` and the control cost per unit `A² r` (n each),
    /// from [`saturation`].
    sat_log: Vec<f64>,
    sat_cost: Vec<f64>,
    closed: Vec<f64>,
    phi: Vec<f64>,
    wdot: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    /// The grid's per-axis tables and partial sums.
    grid: Grid,
}

impl Critic {
    /// A critic for `n` joints: `l = kⁿ` nodes on the grid, `k·n` additive
    /// (`k = centres.len()`, the layout [`CriticBasis::resolve`]d for `n`).
    ///
    /// # Panics
    ///
    /// If `torque_bound` has neither 1 nor `n` entries, or a list `w0` not
    /// one per node (a bad setting is refused with its key by
    /// [`CriticConfig::validate_for`]).
    pub fn new(cfg: CriticConfig, n: usize) -> Self {
        let k = cfg.centres.len();
        let basis = cfg.basis.resolve(n);
        let bound = match cfg.torque_bound.len() {
            1 => vec![cfg.torque_bound[0]; n],
            m if m == n => cfg.torque_bound.clone(),
            m => panic!("critic: {m} torque bounds for {n} joints (1 or {n} expected)"),
        };
        let (l, centres, grad_len) = match basis {
            CriticBasis::Additive => {
                let l = k * n;
                let mut centres = vec![f64::NAN; l * n];
                for i in 0..n {
                    for (c, &v) in cfg.centres.iter().enumerate() {
                        centres[(i * k + c) * n + i] = v;
                    }
                }
                (l, centres, l)
            }
            _ => {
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
                (l, centres, 0)
            }
        };
        let mut critic = Self {
            w: cfg.w0.weights(l),
            n,
            basis,
            k,
            gain: vec![0.0; n],
            bound: vec![0.0; n],
            uniform: None,
            centres,
            s_val: vec![0.0; l],
            grad: vec![0.0; grad_len],
            grad_w: vec![0.0; n],
            b2: vec![0.0; n],
            th: vec![0.0; n],
            sat_log: vec![0.0; n],
            sat_cost: vec![0.0; n],
            closed: vec![0.0; n],
            phi: vec![0.0; l],
            wdot: vec![0.0; l],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            grid: Grid::new(n, k),
            cfg,
        };
        critic.set_bound(&bound);
        critic
    }

    /// Number of nodes `l`.
    pub fn nodes(&self) -> usize {
        self.w.len()
    }

    /// The layout in use ([`CriticBasis::Grid`] or [`CriticBasis::Additive`],
    /// never `Auto`).
    pub fn basis(&self) -> CriticBasis {
        self.basis
    }

    /// The torque bounds `A_i` in force (n, N·m).
    pub fn bound(&self) -> &[f64] {
        &self.bound
    }

    /// Set the torque bounds `A_i` for the following steps (n values, each
    /// finite and > 0). The weights are kept.
    ///
    /// # Panics
    ///
    /// If `bound` does not have n entries, or one is not finite and > 0.
    pub fn set_bound(&mut self, bound: &[f64]) {
        assert_eq!(bound.len(), self.n, "critic: one torque bound per joint");
        assert!(
            bound.iter().all(|a| a.is_finite() && *a > 0.0),
            "critic: torque bounds must be finite and > 0: {bound:?}"
        );
        self.bound.copy_from_slice(bound);
        let r = self.cfg.r;
        for (gain, &a) in self.gain.iter_mut().zip(bound) {
            *gain = 1.0 / (2.0 * a * r);
        }
        self.uniform = match bound.split_first() {
            Some((&a, rest)) if rest.iter().all(|&b| b == a) => Some(a),
            _ => None,
        };
    }

    /// The weights ŵ (l).
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// Replace the weights (l values).
    pub fn set_weights(&mut self, w: &[f64]) {
        self.w.copy_from_slice(w);
    }

    /// The node centres, l × n row-major, in node order. For the additive
    /// basis, row `j` (joint `i = j / k`) holds its centre in column `i` and
    /// NaN elsewhere: the node does not depend on the other coordinates.
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// `S(s)` (l) and the dense Jacobian `∇S(s)` (l × n, row-major), for
    /// analysis and tests (the step itself keeps only the non-zero entries
    /// of the additive basis). Allocates.
    pub fn features(&self, s: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (n, l) = (self.n, self.nodes());
        let mut sv = vec![0.0; l];
        let mut grad = vec![
            0.0;
            if self.basis == CriticBasis::Additive {
                l
            } else {
                l * n
            }
        ];
        eval_basis(
            n,
            self.basis,
            &self.cfg,
            s,
            &mut sv,
            &mut grad,
            &mut AxisScratch::new(n, self.k),
        );
        if self.basis == CriticBasis::Additive {
            let mut dense = vec![0.0; l * n];
            for (j, g) in grad.iter().enumerate() {
                dense[j * n + j / self.k] = *g;
            }
            grad = dense;
        }
        (sv, grad)
    }

    /// The critic's value `Ĵ(s) = ŵᵀ S(s)`.
    pub fn value(&self, s: &[f64]) -> f64 {
        let (sv, _) = self.features(s);
        sv.iter().zip(&self.w).map(|(a, b)| a * b).sum()
    }

    /// The saturated control (39) for the current weights: writes `τ` and
    /// leaves `B2`, `tanh B2` in scratch.
    pub fn torque(&mut self, s: &[f64], g: &[f64], tau: &mut [f64]) {
        self.torque_with(self.n, s, g, tau);
    }

    /// [`Critic::torque`] for `n = self.n`, inlined into callers that pass
    /// a constant `n` (the common joint counts), whose loops the compiler
    /// then unrolls.
    #[inline(always)]
    fn torque_with(&mut self, n: usize, s: &[f64], g: &[f64], tau: &mut [f64]) {
        debug_assert_eq!(n, self.n);
        match self.basis {
            CriticBasis::Additive => {
                eval_additive(&self.cfg, s, &mut self.s_val, &mut self.grad);
                // ∇Sᵀ ŵ (n): joint i's nodes alone have ∂S/∂s_i ≠ 0, each
                // component summed in node order from −0.0, in a register.
                for ((gw, gr), ws) in self
                    .grad_w
                    .iter_mut()
                    .zip(self.grad.chunks_exact(self.k))
                    .zip(self.w.chunks_exact(self.k))
                {
                    let mut acc = -0.0;
                    for (g, w) in gr.iter().zip(ws) {
                        acc += g * w;
                    }
                    *gw = acc;
                }
            }
            _ => {
                self.grid.axes(n, &self.cfg, s);
                let k = self.grid.k();
                per_row_len!(k, self.grid => values, n, &self.w, &mut self.s_val, &mut self.grad_w);
            }
        }
        for i in 0..n {
            // (gᵀ ∇Sᵀŵ)_i = Σ_k g[k][i] (∇Sᵀŵ)_k;  B2_i = that / (2 A_i r).
            let v: f64 = (0..n).map(|k| g[k * n + i] * self.grad_w[k]).sum();
            self.b2[i] = self.gain[i] * v;
            let (th, log, cost) = saturation(self.b2[i]);
            self.th[i] = th;
            self.sat_log[i] = log;
            self.sat_cost[i] = cost;
            tau[i] = -self.bound[i] * self.th[i];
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
        // One copy of the step per common joint count, with `n` a constant.
        crate::model::linalg::per_dof!(self.n, self => step_with, s, f, g, dt, tau)
    }

    /// [`Critic::step`] for `n = self.n` (see [`Critic::torque_with`]).
    #[inline(always)]
    fn step_with(
        &mut self,
        n: usize,
        s: &[f64],
        f: &[f64],
        g: &[f64],
        dt: f64,
        tau: &mut [f64],
    ) -> CriticStep {
        debug_assert_eq!(n, self.n);
        self.torque_with(n, s, g, tau);
        let r = self.cfg.r;
        // closed = f − g A tanh(B2)  (= f + g τ, A = diag(A_i)).
        for i in 0..n {
            self.closed[i] = match self.uniform {
                Some(a) => {
                    let gt: f64 = (0..n).map(|k| g[i * n + k] * self.th[k]).sum();
                    f[i] - a * gt
                }
                None => {
                    let gat: f64 = (0..n)
                        .map(|k| g[i * n + k] * (self.bound[k] * self.th[k]))
                        .sum();
                    f[i] - gat
                }
            };
        }
        // One pass over the nodes: φ = ∇S closed (l), ŵᵀ∇S f, Σ φ² and
        // Σ φ ŵ.
        let mut wf = -0.0;
        let mut phi2 = -0.0;
        let mut phi_w = -0.0;
        match self.basis {
            CriticBasis::Additive => {
                let k = self.k;
                for (i, ((phis, gr), ws)) in self
                    .phi
                    .chunks_exact_mut(k)
                    .zip(self.grad.chunks_exact(k))
                    .zip(self.w.chunks_exact(k))
                    .enumerate()
                {
                    let (ci, fi) = (self.closed[i], f[i]);
                    for ((phi, g), w) in phis.iter_mut().zip(gr).zip(ws) {
                        let p = g * ci;
                        *phi = p;
                        wf += w * (g * fi);
                        phi2 += p * p;
                        phi_w += p * w;
                    }
                }
            }
            _ => {
                let k = self.grid.k();
                (wf, phi2, phi_w) = per_row_len!(
                    k, self.grid => regressor, n, &self.w, &self.s_val, &self.closed, f, &mut self.phi
                );
            }
        }
        let psi: f64 = self.cfg.q * s.iter().map(|v| v * v).sum::<f64>();
        // Σ_i A_i² r ln(1 − tanh² B2_i)  (40).
        let log_term = match self.uniform {
            Some(a) => a * a * r * self.sat_log.iter().sum::<f64>(),
            None => self
                .sat_log
                .iter()
                .zip(&self.bound)
                .map(|(&l, &a)| a * a * r * l)
                .sum(),
        };
        let ham = wf + psi + log_term;
        let ms = 1.0 + phi2;
        // φ̄ᵀŵ with φ̄ = φ / m_s, the normalised regressor of (45).
        let phi1_w = phi_w / ms;
        let h = if s.iter().zip(&self.closed).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            0.0
        } else {
            1.0
        };
        // tmp = g (I − Z) gᵀ s  (n);  tmp2 = g A (tanh B2 − sgn B2)  (n),
        // with the uniform A applied per node below instead (`robust_a`).
        for i in 0..n {
            self.tmp2[i] =
                (0..n).map(|k| g[k * n + i] * s[k]).sum::<f64>() * (1.0 - self.th[i] * self.th[i]);
        }
        for i in 0..n {
            self.tmp[i] = (0..n).map(|k| g[i * n + k] * self.tmp2[k]).sum();
        }
        let robust_a = match self.uniform {
            Some(a) => {
                for i in 0..n {
                    self.tmp2[i] = (0..n)
                        .map(|k| g[i * n + k] * (self.th[k] - sgn(self.b2[k])))
                        .sum();
                }
                a
            }
            None => {
                for i in 0..n {
                    self.tmp2[i] = (0..n)
                        .map(|k| g[i * n + k] * (self.bound[k] * (self.th[k] - sgn(self.b2[k]))))
                        .sum();
                }
                1.0
            }
        };
        let alpha = self.cfg.alpha_h;
        let (f1, f2) = (self.cfg.f1, self.cfg.f2);
        // ŵ̇ (46) node by node, ŵ ← ŵ + dt ŵ̇, and ‖ŵ‖² of the new weights,
        // in node order (each node's rate uses only its own old weight).
        // Per node ŵ̇_j = c_φ φ_j + c_s stab_j + c_r robust_j − α F2 ŵ_j + c_0,
        // the step's scalars worked out once.
        let c_phi = -alpha * ham / (ms * ms);
        let c_stab = 0.5 * alpha * h;
        let c_rob = alpha * robust_a * phi1_w / ms;
        let c_w = alpha * f2;
        let c_0 = alpha * f1 * phi1_w;
        let w2 = match self.basis {
            CriticBasis::Additive => {
                let mut w2 = -0.0;
                let mut rate = |wdot: &mut f64, w: &mut f64, phi: f64, stab: f64, robust: f64| {
                    *wdot = c_phi * phi + c_stab * stab + c_rob * robust - c_w * *w + c_0;
                    *w += dt * *wdot;
                    w2 += *w * *w;
                };
                let k = self.k;
                for (i, (((wdots, gr), ws), phis)) in self
                    .wdot
                    .chunks_exact_mut(k)
                    .zip(self.grad.chunks_exact(k))
                    .zip(self.w.chunks_exact_mut(k))
                    .zip(self.phi.chunks_exact(k))
                    .enumerate()
                {
                    let (ti, t2i) = (self.tmp[i], self.tmp2[i]);
                    for (((wdot, g), w), phi) in wdots.iter_mut().zip(gr).zip(ws).zip(phis) {
                        rate(wdot, w, *phi, g * ti, g * t2i);
                    }
                }
                w2
            }
            _ => {
                let rates = Rates {
                    c_phi,
                    c_stab,
                    c_rob,
                    c_w,
                    c_0,
                    dt,
                };
                let k = self.grid.k();
                per_row_len!(
                    k, self.grid => update, n, &mut self.w, &self.s_val, &self.phi, &self.tmp,
                    &self.tmp2, rates
                )
            }
        };
        // U(τ) = 2 Σ_i A_i r ∫0^τ_i tanh⁻¹(v/A_i) dv
        //      = Σ_i A_i² r [2 u_i atanh(u_i) + ln(1 − u_i²)],  u_i = τ_i/A_i
        //      = Σ_i A_i² r [2 B2_i tanh B2_i + ln(1 − tanh² B2_i)]  (τ = −A tanh B2).
        let control_cost: f64 = self
            .sat_cost
            .iter()
            .zip(&self.bound)
            .map(|(&u, &a)| a * a * r * u)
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
    fn the_saturation_terms_match_their_definitions() {
        // Against tanh, atanh and ln where those are accurate (|b| ≤ 5:
        // 1 − tanh² b ≥ 1.8e−4, so the naive forms lose at most ~1e−12).
        for b in [-5.0, -1.3, -0.2, -1e-9, 0.0, 3e-7, 0.05, 0.9, 2.4, 5.0] {
            let (t, log, cost) = saturation(b);
            let tn = f64::tanh(b);
            assert!((t - tn).abs() <= 4e-16 * tn.abs(), "tanh {b}: {t} vs {tn}");
            let ln = (1.0 - tn * tn).ln();
            assert!((log - ln).abs() < 1e-12, "log {b}: {log} vs {ln}");
            let u = -tn;
            let c = 2.0 * u * u.atanh() + (1.0 - u * u).ln();
            assert!((cost - c).abs() < 1e-12, "cost {b}: {cost} vs {c}");
        }
        // Far out: the limits, finite.
        for b in [-40.0, 60.0, 1e6, -1e300] {
            let (t, log, cost) = saturation(b);
            let a: f64 = f64::abs(b);
            assert_eq!(t, b.signum());
            assert!((log - (4f64.ln() - 2.0 * a)).abs() <= 1e-15 * a.max(1.0));
            assert!((cost - 4f64.ln()).abs() < 1e-15, "{b}: {cost}");
        }
    }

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
        // The default (`auto`) is additive beyond two joints: 7·3 nodes.
        assert_eq!(Critic::new(CriticConfig::default(), 3).nodes(), 21);
        let grid = CriticConfig {
            basis: CriticBasis::Grid,
            ..CriticConfig::default()
        };
        assert_eq!(Critic::new(grid, 3).nodes(), 343);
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
