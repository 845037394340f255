//! Each controller block alone, with fixed inputs and no plant: CLIK
//! (17)–(18), the saturated critic (39)–(46), computed torque, the optimal
//! modifier (16) with its latch and filter, and the stack that composes
//! them. References are written here from the equations (docs/scheme.md),
//! not taken from the blocks' own helpers.

use adpsim::control::clik::{inverse_kinematics, Clik, ClikConfig, ClikTarget};
use adpsim::control::inner::{
    ComputedTorque, ComputedTorqueConfig, Critic, CriticBasis, CriticConfig, InnerLoop, JointTarget,
};
use adpsim::control::outer::{ModifierSettings, OptimalModifier, OuterInput, OuterLoop};
use adpsim::control::reference::probe_at;
use adpsim::control::Controller;
use adpsim::model::{self, Data, Model};
use adpsim::plant::Observation;
use adpsim::scenario::{ControllerKind, Scenario};
use adpsim::setup::{build_controller, Purpose, TaskController};
use nalgebra::{DVector, Matrix2, Vector2};
use proptest::prelude::*;
use std::sync::Arc;

use crate::common;
use common::Rng;

fn model() -> Arc<Model> {
    adpsim::setup::load_model(&Scenario::default()).unwrap()
}

/// The task-space point φ(q) and the 2 × n task Jacobian, from the model.
fn phi_and_j(m: &Model, q: &[f64]) -> (Vector2<f64>, Matrix2<f64>) {
    let mut d = Data::new(m);
    model::ee_jacobian(m, &mut d, q);
    let j = Matrix2::new(
        d.jacobian[(0, 0)],
        d.jacobian[(0, 1)],
        d.jacobian[(1, 0)],
        d.jacobian[(1, 1)],
    );
    (Vector2::new(d.ee_position.x, d.ee_position.y), j)
}

// ---------------------------------------------------------------- CLIK ----

const DT: f64 = 1e-3;

fn clik(m: &Arc<Model>, cfg: ClikConfig, q0: &[f64]) -> Clik {
    Clik::new(m.clone(), cfg, DT, q0.to_vec()).unwrap()
}

#[test]
fn clik_error_decays_by_one_minus_kf_dt_per_step() {
    let m = model();
    let cfg = ClikConfig {
        rho: 1e-12,
        ..ClikConfig::default()
    };
    let q0 = [0.3, 1.7];
    let (x0, _) = phi_and_j(&m, &q0);
    // A fixed target 1 mm away, at rest.
    let x_r = [x0.x + 0.0008, x0.y - 0.0006];
    let mut c = clik(&m, cfg, &q0);
    let contraction = 1.0 - cfg.kf * DT;
    let mut prev: Option<Vector2<f64>> = None;
    for _ in 0..100 {
        let out = c.step(&ClikTarget::planar(x_r, [0.0, 0.0]));
        let e = Vector2::new(out.x[0] - x_r[0], out.x[1] - x_r[1]);
        if let Some(p) = prev {
            // Explicit Euler of ė = −K_f e through q: e⁺ = (1 − K_f dt) e
            // + ½ φ''(Δq, Δq) + K_f dt ρ (J Jᵀ + ρI)⁻¹ e. With Δq ≈ K_f dt |e|/ℓ
            // (ℓ ≈ 0.5 m the link length) the curvature term is
            // ≈ ½ (K_f dt)² |e|²/ℓ, i.e. ≤ 1e−6 |e| at |e| ≤ 1 mm; the ρ term is
            // ~1e−13 |e|. 1e−5 |e| bounds both with a margin of 10 and is
            // 300 times smaller than the per-step contraction K_f dt |e|.
            let dev = (e - p * contraction).norm();
            assert!(dev < 1e-5 * p.norm(), "e = {e}, prev = {p}: {dev:.3e}");
        }
        prev = Some(e);
    }
    // After 100 steps the error is (1 − K_f dt)^100 ≈ 4.8 % of the start.
    let e = prev.unwrap().norm();
    let start = 0.001;
    assert!((e / start - contraction.powi(99)).abs() < 1e-4, "{e}");
}

#[test]
fn clik_pseudo_inverse_inverts_the_jacobian_when_rho_vanishes() {
    let m = model();
    let rho = 1e-12;
    let cfg = ClikConfig {
        rho,
        ..ClikConfig::default()
    };
    let mut rng = Rng(17);
    for _ in 0..200 {
        let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
        let q = [rng.uniform(-3.1, 3.1), sign * rng.uniform(0.3, 2.8)];
        let (x, j) = phi_and_j(&m, &q);
        let v = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        // x_r = φ(q_r): no error term, so q̇_r = J† ẋ_r and J q̇_r = J J† ẋ_r.
        let mut c = clik(&m, cfg, &q);
        let out = c.step(&ClikTarget::planar([x.x, x.y], v));
        let qd = Vector2::new(out.qd_r[0], out.qd_r[1]);
        let back = j * qd;
        let vv = Vector2::new(v[0], v[1]);
        // J J† = I − ρ (J Jᵀ + ρ I)⁻¹: off by ≤ ρ/σ_min² (1e−10 here at
        // σ_min ≥ 0.07), plus round-off of solving with J Jᵀ, ~ε cond(J)²
        // (cond ≤ 15 for these poses): 1e3 ε cond² is a generous bound.
        let sv = j.singular_values();
        let (smin, smax) = (sv.min(), sv.max());
        let bound = rho / (smin * smin) + 1e3 * f64::EPSILON * (smax / smin).powi(2);
        assert!(
            (back - vv).norm() <= bound * vv.norm(),
            "q = {q:?}: J J† v = {back} vs v = {vv}"
        );
    }
}

#[test]
fn clik_first_acceleration_is_zero() {
    let m = model();
    let q0 = [0.08211, 1.897];
    let (x, _) = phi_and_j(&m, &q0);
    let mut c = clik(&m, ClikConfig::default(), &q0);
    // Even with a target off the start and a moving reference, the first
    // period has no previous q̇_r to difference: q̈_r = 0.
    let out = c.step(&ClikTarget::planar([x.x + 0.01, x.y], [0.2, -0.1]));
    assert_eq!(out.qdd_r, &[0.0, 0.0]);
    assert!(out.qd_r.iter().any(|v| v.abs() > 0.1));
    // The second is not (q̇_r changed).
    let out = c.step(&ClikTarget::planar([x.x + 0.01, x.y], [0.2, -0.1]));
    assert!(out.qdd_r.iter().any(|v| v.abs() > 0.0));
}

/// Track the ramp `x_r(t) = x_a + v t` for `steps` periods, feeding `ẋ_r`
/// (feedforward) or 0; returns the task-space errors `φ(q_r) − x_r` per step.
fn ramp_errors(feedforward: bool, steps: usize) -> (Vec<Vector2<f64>>, f64, Vector2<f64>) {
    let m = model();
    let cfg = ClikConfig::default();
    let x_a = [0.25, 0.45];
    let v = Vector2::new(0.05, -0.02);
    let q0 = inverse_kinematics(&m, x_a, &[0.08211, 1.897]).unwrap();
    let mut c = clik(&m, cfg, &q0);
    let mut errs = Vec::new();
    for k in 0..steps {
        let t = k as f64 * DT;
        let x_r = [x_a[0] + v.x * t, x_a[1] + v.y * t];
        let rate = if feedforward { [v.x, v.y] } else { [0.0, 0.0] };
        let out = c.step(&ClikTarget::planar(x_r, rate));
        errs.push(Vector2::new(out.x[0] - x_r[0], out.x[1] - x_r[1]));
    }
    (errs, cfg.kf, v)
}

#[test]
fn clik_lags_a_ramp_by_its_rate_over_kf_without_feedforward() {
    // e⁺ = (1 − K_f dt) e − v dt for a linear φ: from e₀ = 0,
    // e_k = −(v/K_f)(1 − (1 − K_f dt)^k), settling at the lag −v/K_f
    // (exact in discrete time, not only in the limit dt → 0).
    let (errs, kf, v) = ramp_errors(false, 500);
    let lag = v / kf;
    for (k, e) in errs.iter().enumerate() {
        let predicted = -lag * (1.0 - (1.0 - kf * DT).powi(k as i32));
        // What the linear model leaves out: the curvature of φ over a step,
        // ½ |v dt|²/ℓ ≈ 2.5e−9 m, accumulated over the 1/(K_f dt) ≈ 33
        // steps of the error's memory (≤ 1e−7 m), and ρ/σ² ≈ 1e−5 of the
        // lag (default ρ = 1e−6): ≤ 1e−7 m together against a lag of
        // 1.8 mm. 1e−6 m leaves a margin of 10.
        assert!(
            (e - predicted).norm() < 1e-6,
            "step {k}: e = {e}, predicted {predicted}"
        );
    }
    let last = errs.last().unwrap();
    assert!((last + lag).norm() < 1e-3 * lag.norm() + 1e-6, "{last}");
}

#[test]
fn clik_tracks_a_ramp_without_lag_with_feedforward() {
    // With ẋ_r fed forward, e⁺ = (1 − K_f dt) e: from e₀ = 0 it stays at
    // the curvature residue (≤ 1e−7 m, as above), far below the lag
    // v/K_f = 1.8 mm that leaving ẋ_r out costs.
    let (errs, kf, v) = ramp_errors(true, 500);
    let lag = (v / kf).norm();
    let worst = errs.iter().map(|e| e.norm()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "worst {worst} vs lag {lag}");
    assert!(lag > 1e-3);
}

// -------------------------------------------------------------- critic ----

/// The paper's critic written from (37), (39)–(46), node by node.
struct HandCritic {
    a: f64,
    eta: f64,
    alpha: f64,
    q: f64,
    r: f64,
    f1: f64,
    f2: f64,
    centres: Vec<[f64; 2]>,
}

/// One step's results: `τ`, `Ĥ`, the new weights, `h`.
struct HandStep {
    tau: [f64; 2],
    ham: f64,
    /// `|ŵᵀ∇S f| + ψ + |A² r Σ ln(…)|`: the size of Ĥ's terms.
    ham_scale: f64,
    w_new: Vec<f64>,
    h: f64,
}

fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl HandCritic {
    fn from_config(c: &CriticConfig) -> Self {
        let mut centres = Vec::new();
        for &a in &c.centres {
            for &b in &c.centres {
                centres.push([a, b]);
            }
        }
        Self {
            a: c.torque_bound[0],
            eta: c.eta,
            alpha: c.alpha_h,
            q: c.q,
            r: c.r,
            f1: c.f1,
            f2: c.f2,
            centres,
        }
    }

    /// `S_j(s)` and `∇S_j(s)` (row j of the l × 2 Jacobian).
    fn basis(&self, s: [f64; 2]) -> (Vec<f64>, Vec<[f64; 2]>) {
        let mut sv = Vec::new();
        let mut grad = Vec::new();
        for c in &self.centres {
            let d = [s[0] - c[0], s[1] - c[1]];
            let v = (-(d[0] * d[0] + d[1] * d[1]) / (self.eta * self.eta)).exp();
            sv.push(v);
            grad.push([
                -2.0 * d[0] / (self.eta * self.eta) * v,
                -2.0 * d[1] / (self.eta * self.eta) * v,
            ]);
        }
        (sv, grad)
    }

    /// `B2 = (1/(2A)) R⁻¹ gᵀ ∇Sᵀ ŵ`, `R = r I` (41).
    fn b2(&self, s: [f64; 2], g: &Matrix2<f64>, w: &[f64]) -> Vector2<f64> {
        let (_, grad) = self.basis(s);
        let mut gw = Vector2::zeros();
        for (row, wj) in grad.iter().zip(w) {
            gw += Vector2::new(row[0], row[1]) * *wj;
        }
        g.transpose() * gw / (2.0 * self.a * self.r)
    }

    fn step(&self, s: [f64; 2], f: [f64; 2], g: &Matrix2<f64>, dt: f64, w: &[f64]) -> HandStep {
        let (a, r, alpha) = (self.a, self.r, self.alpha);
        let (_, grad) = self.basis(s);
        let sv = Vector2::new(s[0], s[1]);
        let fv = Vector2::new(f[0], f[1]);
        let b2 = self.b2(s, g, w);
        let th = b2.map(f64::tanh);
        // (39)
        let tau = -th * a;
        // (40) with ln(1 − tanh² b) = −2 ln cosh b (accurate for |b| < 700).
        let wgf: f64 = grad
            .iter()
            .zip(w)
            .map(|(row, wj)| wj * (row[0] * fv.x + row[1] * fv.y))
            .sum();
        let psi = self.q * sv.norm_squared();
        let logs: f64 = b2.iter().map(|b| -2.0 * b.cosh().ln()).sum();
        let ham = wgf + psi + a * a * r * logs;
        // (45): φ = ∇S (f − A g tanh B2), m_s, φ̄, φ1, Z.
        let closed = fv - g * th * a;
        let phi: Vec<f64> = grad
            .iter()
            .map(|row| row[0] * closed.x + row[1] * closed.y)
            .collect();
        let ms = 1.0 + phi.iter().map(|p| p * p).sum::<f64>();
        let phi1_w: f64 = phi.iter().zip(w).map(|(p, wj)| p / ms * wj).sum();
        let one_minus_z = Matrix2::from_diagonal(&th.map(|t| 1.0 - t * t));
        // (46): h = 0 if ∇V_sᵀ (f − A g tanh B2) < 0, ∇V_s = s.
        let h = if sv.dot(&closed) < 0.0 { 0.0 } else { 1.0 };
        let stab_dir = g * one_minus_z * g.transpose() * sv;
        let robust_dir = g * (th - b2.map(sgn));
        let w_new = grad
            .iter()
            .zip(w)
            .zip(&phi)
            .map(|((row, wj), p)| {
                let grad_row = Vector2::new(row[0], row[1]);
                let wdot = -alpha * (p / (ms * ms)) * ham
                    + 0.5 * alpha * h * grad_row.dot(&stab_dir)
                    + alpha
                        * (a * grad_row.dot(&robust_dir) * phi1_w / ms
                            - (self.f2 * wj - self.f1 * phi1_w));
                wj + dt * wdot
            })
            .collect();
        HandStep {
            tau: [tau.x, tau.y],
            ham,
            ham_scale: wgf.abs() + psi + (a * a * r * logs).abs(),
            w_new,
            h,
        }
    }
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(f64::MIN_POSITIVE)
}

/// Both critics, one step from the same weights and inputs; compares τ,
/// `Ĥ`, the new weights and their increments.
fn compare_one_step(cfg: CriticConfig, s: [f64; 2], f: [f64; 2], g: Matrix2<f64>, w: &[f64]) {
    let hand = HandCritic::from_config(&cfg);
    let mut critic = Critic::new(cfg, 2);
    // The grid: the per-axis values' product, first coordinate slowest.
    let flat: Vec<f64> = hand.centres.iter().flatten().copied().collect();
    assert_eq!(critic.centres(), flat.as_slice());
    critic.set_weights(w);
    let g_row = [g[(0, 0)], g[(0, 1)], g[(1, 0)], g[(1, 1)]];
    let dt = 1e-3;
    let mut tau = [0.0; 2];
    let out = critic.step(&s, &f, &g_row, dt, &mut tau);
    let want = hand.step(s, f, &g, dt, w);
    // 1e−12 relative to the size of the terms summed: both evaluate the
    // same sums of a few dozen terms in a different order, each with
    // round-off ~1e−16 of the largest term, so ~1e−15; 1e−12 is a margin
    // of 1000. (Ĥ is measured against its terms, not itself: its terms
    // nearly cancel in the first case, Ĥ ≈ −9e−5 from terms of order 1.)
    let tscale = want.tau[0].abs().max(want.tau[1].abs());
    for i in 0..2 {
        assert!(
            rel(tau[i], want.tau[i], tscale) < 1e-12,
            "τ = {tau:?} vs {:?}",
            want.tau
        );
    }
    assert!(
        rel(out.hamiltonian, want.ham, want.ham_scale) < 1e-12,
        "Ĥ = {} vs {}",
        out.hamiltonian,
        want.ham
    );
    assert_eq!(out.h, want.h);
    let new = critic.weights();
    let wscale = want.w_new.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dscale = want
        .w_new
        .iter()
        .zip(w)
        .fold(0.0f64, |m, (n, o)| m.max((n - o).abs()));
    for j in 0..w.len() {
        assert!(
            rel(new[j], want.w_new[j], wscale) < 1e-12,
            "ŵ_{j}: {} vs {}",
            new[j],
            want.w_new[j]
        );
        // The increment dt ŵ̇ itself, to 1e−10 of the largest: recovering it
        // by subtraction costs ε |ŵ| / |Δŵ| ≤ 1e−14 here, and every term of
        // (45) is at least 1e−6 of the increment (the weights of this test
        // make the robustifying terms visible), so a dropped term shows.
        assert!(
            rel(new[j] - w[j], want.w_new[j] - w[j], dscale) < 1e-10,
            "Δŵ_{j}: {} vs {}",
            new[j] - w[j],
            want.w_new[j] - w[j]
        );
    }
}

/// Non-default values that make every term of (45) a visible share of
/// the update (α_H, F1, F2 of order 1; B2 of order 1).
fn visible_config() -> CriticConfig {
    CriticConfig {
        torque_bound: vec![4.0],
        basis: CriticBasis::Auto,
        centres: vec![-0.5, 0.5],
        eta: 0.8,
        alpha_h: 2.5,
        q: 3.0,
        r: 0.05,
        f1: 0.3,
        f2: 0.2,
        ..CriticConfig::default()
    }
}

#[test]
fn critic_update_matches_the_equations_written_by_hand() {
    let w = [0.31, -0.12, 0.05, 0.22];
    // A non-symmetric g tells g from gᵀ in (41) and (45) apart.
    let g = Matrix2::new(2.0, -0.4, 0.7, 1.5);
    let s = [0.3, -0.2];
    // f pointing away from the origin (V_s grows: h = 1) and towards it.
    let cfg = visible_config();
    for f in [[1.2, -0.7], [-3.0, 2.0]] {
        compare_one_step(cfg.clone(), s, f, g, &w);
    }
    let hand = HandCritic::from_config(&cfg);
    let hs: Vec<f64> = [[1.2, -0.7], [-3.0, 2.0]]
        .iter()
        .map(|f| hand.step(s, *f, &g, 1e-3, &w).h)
        .collect();
    assert_eq!(hs, [1.0, 0.0], "both branches of (46) are exercised");
    // A symmetric g (g = M⁻¹ in the controller) and the paper's settings
    // on a 2-value grid.
    let paper = CriticConfig {
        centres: vec![-0.5, 0.5],
        ..CriticConfig::default()
    };
    let gs = Matrix2::new(2.0, -0.5, -0.5, 3.0);
    compare_one_step(
        paper,
        [0.4, -0.1],
        [0.8, 0.3],
        gs,
        &[0.004, -0.002, 0.001, 0.003],
    );
}

#[test]
fn critic_update_matches_on_the_default_grid() {
    // The paper's 49 nodes, random weights and state.
    let mut rng = Rng(3);
    let cfg = CriticConfig::default();
    for _ in 0..20 {
        let w = rng.vec(49, -0.01, 0.01);
        let s = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        let f = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let l = Matrix2::new(
            rng.uniform(0.5, 2.0),
            0.0,
            rng.uniform(-1.0, 1.0),
            rng.uniform(0.5, 2.0),
        );
        compare_one_step(cfg.clone(), s, f, l * l.transpose(), &w);
    }
}

/// A symmetric positive definite 2 × 2 from `[a, b, c]`: `L Lᵀ + 1e−3 I`,
/// `L = [[a, 0], [b, c]]`.
fn spd(a: f64, b: f64, c: f64) -> Matrix2<f64> {
    let l = Matrix2::new(a, 0.0, b, c);
    l * l.transpose() + Matrix2::identity() * 1e-3
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, rng_seed: proptest::test_runner::RngSeed::Fixed(20261215), ..ProptestConfig::default() })]

    /// (39): `|τ_i| ≤ A` for any state, input matrix and weights, and
    /// `|τ_i| < A` strictly while `|B2_i| < 18`: `tanh` rounds to exactly 1
    /// in f64 only past b ≈ 19.06 (1 − tanh b ≈ 2e^(−2b) falls below half
    /// the spacing 1.1e−16 of doubles just under 1), so at 18 the margin is
    /// 1 − tanh 18 ≈ 4.6e−16, four ulps, and `A tanh B2` stays below `A`.
    #[test]
    fn critic_torque_is_bounded_by_a(
        // |s_i| ≤ 100, log-spread: the Gaussian nodes sit in [−1.5, 1.5]
        // and are exactly 0 in f64 beyond ~17 from them, so a uniform draw
        // on [−100, 100] would almost never reach a node (B2 = 0). Here
        // |s_i| ≤ 2 in about a third of the cases.
        sv in prop::array::uniform2(-1.0..1.0f64),
        se in prop::array::uniform2(-1.0..2.0f64),
        l in prop::array::uniform3(-3.0..3.0f64),
        unit in prop::collection::vec(-1.0..1.0f64, 49),
        exponent in -6.0..6.0f64,
        a in 0.1..50.0f64,
    ) {
        let s = [sv[0] * 10f64.powf(se[0]), sv[1] * 10f64.powf(se[1])];
        let cfg = CriticConfig { torque_bound: vec![a], ..CriticConfig::default() };
        let hand = HandCritic::from_config(&cfg);
        let mut critic = Critic::new(cfg, 2);
        // |w| ≤ 10^exponent ≤ 1e6: small weights (|B2| < 18) and huge ones.
        let scale = 10f64.powf(exponent);
        let w: Vec<f64> = unit.iter().map(|u| u * scale).collect();
        critic.set_weights(&w);
        let g = spd(l[0], l[1], l[2]);
        let mut tau = [0.0; 2];
        critic.torque(&s, &[g[(0, 0)], g[(0, 1)], g[(1, 0)], g[(1, 1)]], &mut tau);
        let b2 = hand.b2(s, &g, &w);
        for i in 0..2 {
            prop_assert!(tau[i].is_finite(), "τ = {:?}", tau);
            prop_assert!(tau[i].abs() <= a, "τ = {:?}, A = {}", tau, a);
            if b2[i].abs() < 18.0 {
                prop_assert!(tau[i].abs() < a, "τ = {:?} at B2 = {}", tau, b2);
            }
        }
    }
}

// ----------------------------------------------------- computed torque ----

fn obs_at(q: &[f64], qd: &[f64]) -> Observation {
    let mut o = Observation::zeros(q.len());
    o.q.copy_from_slice(q);
    o.qd.copy_from_slice(qd);
    o
}

/// `M(q) a + C(q, q̇) q̇ + G(q)` from the model (CRBA, the Christoffel
/// Coriolis matrix, gravity), and the size of its terms.
fn inverse_dynamics(m: &Model, q: &[f64], qd: &[f64], a: &[f64]) -> (DVector<f64>, f64) {
    let mut d = Data::new(m);
    let mass = model::crba(m, &mut d, q).clone();
    let c = model::coriolis_matrix(m, &mut d, q, qd).clone();
    let g = model::gravity_torques(m, &mut d, q).clone();
    let (a, qd) = (
        DVector::from_column_slice(a),
        DVector::from_column_slice(qd),
    );
    let (ma, cq) = (&mass * &a, &c * &qd);
    let scale = ma.amax() + cq.amax() + g.amax();
    (ma + cq + g, scale)
}

#[test]
fn computed_torque_on_and_off_the_reference() {
    let m = model();
    let (w, z) = (7.0, 0.6);
    let (kp, kd) = (w * w, 2.0 * z * w);
    let cfg = ComputedTorqueConfig {
        natural_frequency: w,
        damping_ratio: z,
    };
    // A bound far above every command here: no clamping in this test.
    let mut ct = ComputedTorque::new(m.clone(), cfg, &[1e6]).unwrap();
    let mut rng = Rng(5);
    for _ in 0..100 {
        let q_r = [rng.uniform(-3.0, 3.0), rng.uniform(-2.8, 2.8)];
        let qd_r = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let qdd_r = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let target = JointTarget {
            q_r: &q_r,
            qd_r: &qd_r,
            qdd_r: &qdd_r,
        };
        let mut tau = [0.0; 2];
        // On the reference: M q̈_r + C q̇ + G. RNEA (the block) and CRBA +
        // the Coriolis matrix (here) agree to round-off, ~1e−15 of the terms'
        // size; 1e−12 is a margin of 1000.
        ct.torque(&obs_at(&q_r, &qd_r), &target, &mut tau);
        let (want, scale) = inverse_dynamics(&m, &q_r, &qd_r, &qdd_r);
        for i in 0..2 {
            assert!(
                (tau[i] - want[i]).abs() < 1e-12 * scale,
                "{tau:?} vs {want}"
            );
        }
        // Off it: M(q)(q̈_r − K_d q̇_e − K_p q_e) + C(q, q̇) q̇ + G(q).
        let q = [
            q_r[0] + rng.uniform(-0.2, 0.2),
            q_r[1] + rng.uniform(-0.2, 0.2),
        ];
        let qd = [
            qd_r[0] + rng.uniform(-1.0, 1.0),
            qd_r[1] + rng.uniform(-1.0, 1.0),
        ];
        let a: Vec<f64> = (0..2)
            .map(|i| qdd_r[i] - kd * (qd[i] - qd_r[i]) - kp * (q[i] - q_r[i]))
            .collect();
        ct.torque(&obs_at(&q, &qd), &target, &mut tau);
        let (want, scale) = inverse_dynamics(&m, &q, &qd, &a);
        for i in 0..2 {
            assert!(
                (tau[i] - want[i]).abs() < 1e-12 * scale,
                "{tau:?} vs {want}"
            );
        }
    }
}

#[test]
fn computed_torque_saturates_at_exactly_a() {
    let m = model();
    let a = 6.0;
    let mut ct = ComputedTorque::new(m.clone(), ComputedTorqueConfig::default(), &[a]).unwrap();
    let (kp, kd) = (900.0, 60.0);
    let mut rng = Rng(8);
    let mut saturated = 0;
    for _ in 0..200 {
        let q_r = [rng.uniform(-3.0, 3.0), rng.uniform(-2.8, 2.8)];
        let zero = [0.0; 2];
        let q = [
            q_r[0] + rng.uniform(-1.0, 1.0),
            q_r[1] + rng.uniform(-1.0, 1.0),
        ];
        let qd = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let target = JointTarget {
            q_r: &q_r,
            qd_r: &zero,
            qdd_r: &zero,
        };
        let mut tau = [0.0; 2];
        ct.torque(&obs_at(&q, &qd), &target, &mut tau);
        let acc: Vec<f64> = (0..2).map(|i| -kd * qd[i] - kp * (q[i] - q_r[i])).collect();
        let (v, scale) = inverse_dynamics(&m, &q, &qd, &acc);
        for i in 0..2 {
            assert!(tau[i].abs() <= a, "{tau:?}");
            // Beyond the bound by more than the round-off of v: exactly ±A.
            if v[i].abs() > a + 1e-12 * scale {
                assert_eq!(tau[i], a.copysign(v[i]), "v = {v}");
                saturated += 1;
            } else if v[i].abs() < a - 1e-12 * scale {
                assert!((tau[i] - v[i]).abs() < 1e-12 * scale);
            }
        }
    }
    // Far off the reference (errors up to 1 rad at K_p = 900): most saturate.
    assert!(saturated > 200, "{saturated}");
}

// ------------------------------------------------------------ modifier ----

const K: [f64; 2] = [-0.41421356237309503, 0.6829627191183154];

fn settings(tau: f64, feedforward: bool) -> ModifierSettings {
    ModifierSettings {
        filter_time_constant: tau,
        feedforward,
        dt: DT,
    }
}

fn input(t: f64, x: f64, force: f64, contact: bool) -> OuterInput {
    OuterInput {
        t,
        x_d: [x, 0.5, 0.0],
        xd_dot: [-0.5 * x, 0.0, 0.0],
        force: [force, 0.0, 0.0],
        contact,
    }
}

/// The law (16): `x_r = −K_e1⁻¹ F − K_e1⁻¹ K_e2 x_d`.
fn law(force: f64, x_d: f64) -> f64 {
    -force / K[0] - K[1] / K[0] * x_d
}

#[test]
fn modifier_latches_at_first_contact_and_holds_after_contact_is_lost() {
    let mut m = OptimalModifier::new(K, settings(0.0, true)).unwrap();
    let x = 0.04;
    // Before contact, even with a force reading: x_r = x_d exactly.
    let o = m.step(&input(0.0, x, 0.3, false));
    assert_eq!(
        (o.x_r, o.xr_dot, o.active),
        ([x, 0.5, 0.0], [-0.5 * x, 0.0, 0.0], false)
    );
    // Contact: the law, unfiltered (τ = 0).
    let o = m.step(&input(DT, x, 0.02, true));
    assert!(o.active);
    // x_r = x_d + (law − x_d): two roundings of numbers below 0.1 m.
    assert!((o.x_r[0] - law(0.02, x)).abs() < 1e-16, "{o:?}");
    // Contact lost, no force: the law stays on, −K_e1⁻¹ K_e2 x_d = 1.65 x_d.
    for k in 2..50 {
        let xd = x * (1.0 - 1e-3 * k as f64);
        let o = m.step(&input(k as f64 * DT, xd, 0.0, false));
        assert!(o.active, "latched");
        assert!((o.x_r[0] - law(0.0, xd)).abs() < 1e-16, "{o:?}");
        assert!(o.x_r[0] > 1.6 * xd);
    }
    assert_eq!(m.latched_at(), Some(DT));
}

#[test]
fn modifier_filter_is_exactly_first_order_with_alpha_one_minus_exp() {
    let tau = 0.05;
    let mut m = OptimalModifier::new(K, settings(tau, true)).unwrap();
    let (x, f) = (0.03, 0.02);
    let target = law(f, x) - x;
    let mut prev = 0.0;
    for k in 1..=300 {
        let o = m.step(&input((k - 1) as f64 * DT, x, f, true));
        let mk = o.x_r[0] - x;
        // m_k = m_(k−1) + α (target − m_(k−1)), α = 1 − e^(−dt/τ), from 0:
        // m_k = target (1 − (1 − α)^k) = target (1 − e^(−k dt/τ)). Round-off:
        // ~1 ulp of target per step of the recursion, plus the subtraction
        // of x_d above: ≤ (k + 2) ε |target| + ε x; 1e−12 covers k ≤ 300 with
        // a margin of ten.
        let want = target * (1.0 - (-(k as f64) * DT / tau).exp());
        assert!(
            (mk - want).abs() < 1e-12 * target.abs(),
            "step {k}: {mk} vs {want}"
        );
        // The feed-forward rate is the difference quotient of the filtered
        // modification: target (e^(−(k−1)dt/τ) − e^(−k dt/τ))/dt. Round-off of
        // m_k and m_(k−1) divided by dt: ≤ 2 (k + 2) ε |target| / dt.
        let rate = o.xr_dot[0] - (-0.5 * x);
        let want_rate =
            target * ((-((k - 1) as f64) * DT / tau).exp() - (-(k as f64) * DT / tau).exp()) / DT;
        let bound = 2.0 * (k as f64 + 2.0) * f64::EPSILON * target.abs() / DT * 10.0;
        assert!(
            (rate - want_rate).abs() < bound,
            "step {k}: {rate} vs {want_rate}"
        );
        assert!((rate - (mk - prev) / DT).abs() < bound);
        prev = mk;
        if k == (tau / DT).round() as usize {
            // One time constant: 1 − e^(−1) = 63.2 % of the step.
            assert!((mk / target - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        }
    }
    assert!((tau / DT).round() as usize <= 300, "t = τ_f was reached");
    // Without feed-forward the rate is ẋ_d alone.
    let mut m = OptimalModifier::new(K, settings(tau, false)).unwrap();
    let o = m.step(&input(0.0, x, f, true));
    assert_eq!(o.xr_dot, [-0.5 * x, 0.0, 0.0]);
}

// --------------------------------------------------------------- stack ----

fn stack_of(s: &Scenario, m: &Arc<Model>, purpose: Purpose) -> TaskController {
    build_controller(s, m, purpose).unwrap()
}

#[test]
fn stack_names_its_blocks() {
    let m = model();
    let k = adpsim::setup::optimal_gain(&Scenario::default()).unwrap();
    for (kind, name) in [
        (ControllerKind::Adp, "optimal_modifier+clik+adp_critic"),
        (
            ControllerKind::FixedAdmittance,
            "fixed_admittance+clik+adp_critic",
        ),
        (
            ControllerKind::ComputedTorque,
            "optimal_modifier+clik+computed_torque",
        ),
    ] {
        let mut s = Scenario::default();
        s.controller.kind = kind;
        let mut c = stack_of(&s, &m, Purpose::Task { k });
        assert_eq!(c.name(), name);
        assert_eq!(c.as_controller().name(), name);
    }
    let mut c = stack_of(&Scenario::default(), &m, Purpose::Probing);
    assert_eq!(c.as_controller().name(), "passthrough+clik+adp_critic");
}

/// The stack's signals by name after one `compute`.
fn signals(c: &mut dyn Controller) -> impl Fn(&str) -> f64 {
    let names: Vec<String> = c.signals().into_iter().map(|s| s.name).collect();
    let mut v = vec![0.0; names.len()];
    c.write_signals(&mut v);
    move |n: &str| v[names.iter().position(|x| x == n).unwrap()]
}

/// Drive the stack built for `purpose` and, beside it, the blocks it should
/// be made of, with the same fixed observation (the arm held at `q0`,
/// at rest, a constant force with contact from step 100 on); compare
/// `x_r`, `y_r`, `q_r*`, `qd_r*` every step.
fn stack_matches_its_blocks(purpose: Purpose) {
    let s = Scenario::default();
    let m = model();
    let dt = s.timing.control_period;
    let mut ctrl = stack_of(&s, &m, purpose);
    let mut outer: Box<dyn OuterLoop> = match purpose {
        Purpose::Task { k } => Box::new(
            OptimalModifier::new(k, ModifierSettings::from_config(&s.admittance, dt)).unwrap(),
        ),
        Purpose::Probing => Box::new(adpsim::control::outer::Passthrough),
    };
    let probe = match purpose {
        Purpose::Task { .. } => Vec::new(),
        Purpose::Probing => s.learning.probe.clone(),
    };
    let (xd0, _) = s.reference.at(0.0);
    let q_r0 = inverse_kinematics(&m, [xd0[0], xd0[1]], s.robot.q0.as_deref().unwrap()).unwrap();
    let mut clik = Clik::new(m.clone(), s.clik, dt, q_r0).unwrap();
    let mut o = obs_at(s.robot.q0.as_deref().unwrap(), &[0.0, 0.0]);
    let mut tau = [0.0; 2];
    for k in 0..300 {
        o.t = k as f64 * dt;
        o.contact = k >= 100;
        o.force.x = if o.contact { 0.02 } else { 0.0 };
        let c = ctrl.as_controller();
        c.compute(&o, &mut tau);
        let sig = signals(c);
        let (x_d, xd_dot) = s.reference.at(o.t);
        let mo = outer.step(&OuterInput {
            t: o.t,
            x_d,
            xd_dot,
            force: [o.force.x, 0.0, 0.0],
            contact: o.contact,
        });
        let (p, pdot) = probe_at(&probe, o.t);
        let x_r = [mo.x_r[0] + p, mo.x_r[1]];
        let out = clik.step(&ClikTarget::planar(
            x_r,
            [mo.xr_dot[0] + pdot, mo.xr_dot[1]],
        ));
        // The same arithmetic in the same order: equal to the bit.
        assert_eq!(sig("x_d"), x_d[0]);
        assert_eq!((sig("x_r"), sig("y_r")), (x_r[0], x_r[1]), "step {k}");
        assert_eq!(
            (sig("q_r0"), sig("q_r1")),
            (out.q_r[0], out.q_r[1]),
            "step {k}"
        );
        assert_eq!((sig("qd_r0"), sig("qd_r1")), (out.qd_r[0], out.qd_r[1]));
        assert_eq!(sig("modified"), if mo.active { 1.0 } else { 0.0 });
        if let Purpose::Probing = purpose {
            // x_r = x_d + probe(t), and never modified.
            assert!((sig("x_r") - (x_d[0] + p)).abs() < 1e-15, "step {k}");
            assert_eq!(sig("modified"), 0.0);
        }
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= 6.0));
    }
    if let Purpose::Task { .. } = purpose {
        // The modification switched on at the first contact.
        let sig = signals(ctrl.as_controller());
        assert_eq!(sig("modified"), 1.0);
        assert!(sig("x_r") > sig("x_d"));
    }
}

#[test]
fn stack_task_signals_equal_its_blocks_alone() {
    let k = adpsim::setup::optimal_gain(&Scenario::default()).unwrap();
    stack_matches_its_blocks(Purpose::Task { k });
}

#[test]
fn stack_probing_adds_the_probe_to_x_d() {
    stack_matches_its_blocks(Purpose::Probing);
}

#[test]
fn clik_acceleration_is_the_filtered_backward_difference_of_its_rate() {
    // cargo mutants: `/ dt` → `% dt` in the difference survived.
    let m = model();
    let q0 = [0.08211, 1.897];
    let (x, _) = phi_and_j(&m, &q0);
    for tau in [0.0, 0.05] {
        let cfg = ClikConfig {
            accel_filter: tau,
            ..ClikConfig::default()
        };
        let mut c = clik(&m, cfg, &q0);
        let first: Vec<f64> = c
            .step(&ClikTarget::planar([x.x + 0.01, x.y], [0.2, -0.1]))
            .qd_r
            .to_vec();
        let out = c.step(&ClikTarget::planar([x.x + 0.01, x.y], [0.3, 0.1]));
        // One step of the first-order low-pass from 0: α = 1 − e^(−dt/τ)
        // (α = 1 without a filter) times the raw difference.
        let alpha = if tau > 0.0 {
            1.0 - (-DT / tau).exp()
        } else {
            1.0
        };
        for ((qd, qd0), qdd) in out.qd_r.iter().zip(&first).zip(out.qdd_r) {
            let raw = (qd - qd0) / DT;
            assert!(raw.abs() > 1.0, "the rate changed: {raw}");
            let want = alpha * raw;
            assert!(
                (qdd - want).abs() <= 1e-12 * want.abs(),
                "τ = {tau}: {qdd} vs {want}"
            );
        }
    }
}

#[test]
fn clik_refuses_out_of_range_settings_by_name() {
    // cargo mutants: `ClikConfig::validate → Ok(())` survived the block tests.
    for (cfg, key) in [
        (
            ClikConfig {
                kf: 0.0,
                ..ClikConfig::default()
            },
            "kf",
        ),
        (
            ClikConfig {
                rho: -1e-6,
                ..ClikConfig::default()
            },
            "rho",
        ),
        (
            ClikConfig {
                accel_filter: -0.1,
                ..ClikConfig::default()
            },
            "accel_filter",
        ),
        (
            ClikConfig {
                posture_gain: -1.0,
                ..ClikConfig::default()
            },
            "posture_gain",
        ),
        (
            ClikConfig {
                kf: f64::NAN,
                ..ClikConfig::default()
            },
            "kf",
        ),
    ] {
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.key, key, "{e}");
    }
    assert!(ClikConfig::default().validate().is_ok());
}

/// The stack on a turned face, with fixed inputs: arm7 at its start pose,
/// a constant force along the tilted wall's normal with contact from step
/// 100. Its world `x_r` is the optimal modifier alone, fed `F·n` and the
/// reference in task coordinates, mapped back through the task frame; the
/// tangential coordinates stay where the reference holds them.
#[test]
fn the_stack_on_a_turned_face_is_the_modifier_in_the_task_frame() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_wall.toml");
    let s = Scenario::load(Some(std::path::Path::new(path)), &[]).unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let mut ctrl = build_controller(&s, &m, Purpose::Task { k }).unwrap();
    let frame = adpsim::setup::task_frame(&s);
    let n = frame.normal;
    let mut outer = OptimalModifier::new(
        k,
        ModifierSettings::from_config(&s.admittance, s.timing.control_period),
    )
    .unwrap();
    let mut o = obs_at(s.robot.q0.as_deref().unwrap(), &[0.0; 7]);
    let mut tau = [0.0; 7];
    for step in 0..300 {
        o.t = step as f64 * s.timing.control_period;
        o.contact = step >= 100;
        // 0.02 N pushing out along n, plus a sideways part the law ignores.
        o.force = if o.contact {
            n * 0.02 + frame.t1 * 0.005
        } else {
            nalgebra::Vector3::zeros()
        };
        let c = ctrl.as_controller();
        c.compute(&o, &mut tau);
        let sig = signals(c);
        let (c_d, cd_dot) = s.reference.at(o.t);
        let mo = outer.step(&OuterInput {
            t: o.t,
            x_d: c_d,
            xd_dot: cd_dot,
            force: frame.components(&o.force),
            contact: o.contact,
        });
        let want = frame.point(mo.x_r);
        let got = nalgebra::Vector3::new(sig("x_r"), sig("y_r"), sig("z_r"));
        assert!((got - want).norm() < 1e-15, "step {step}: {got} vs {want}");
        // Along the face x_r stays at the held (y, z) = (0, 0).
        let c = frame.coords(&got);
        assert!(
            c[1].abs() < 1e-15 && c[2].abs() < 1e-15,
            "step {step}: {c:?}"
        );
        assert_eq!(sig("modified"), if o.contact { 1.0 } else { 0.0 });
        assert!(sig("orientation_error").is_finite());
        assert!(tau.iter().zip(m.effort_limits()).all(|(t, a)| t.abs() <= a));
    }
    // The force along n moved x_r out of the wall: c_n above x_d's.
    let sig = signals(ctrl.as_controller());
    let c = frame.coords(&nalgebra::Vector3::new(sig("x_r"), sig("y_r"), sig("z_r")));
    let (c_d, _) = s.reference.at(299.0 * s.timing.control_period);
    assert!(c[0] > c_d[0], "{} vs {}", c[0], c_d[0]);
}

/// The stack's `orientation_error` on the turned wall, against its closed
/// form: the task holds the tool's start orientation `R(q_0)`, and turning
/// one revolute joint `j` by `δ` from `q_0` turns the tool by exactly `|δ|`
/// (with `R(q) = A R_a(q_j) B`, `A`, `B` the links before and after
/// `j`, `R(q_0) R(q)ᵀ = A R_a(−δ) Aᵀ`, a turn of `|δ|`), whatever the
/// axis and the other joints. (A finite value, all the old check asked,
/// passed with any angle.)
#[test]
fn the_stacks_orientation_error_is_the_angle_one_joint_turns() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_wall.toml");
    let s = Scenario::load(Some(std::path::Path::new(path)), &[]).unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let q0 = s.robot.q0.clone().unwrap();
    let mut tau = [0.0; 7];
    let mut seen = 0;
    for j in 0..7 {
        if m.joints[j].kind.slides() {
            continue;
        }
        for delta in [0.03 * (j + 1) as f64, -0.4] {
            let mut ctrl = build_controller(&s, &m, Purpose::Task { k }).unwrap();
            let mut q = q0.clone();
            q[j] += delta;
            let c = ctrl.as_controller();
            c.compute(&obs_at(&q, &[0.0; 7]), &mut tau);
            let e = signals(c)("orientation_error");
            assert!(
                (e - delta.abs()).abs() < 1e-12,
                "joint {j} turned {delta}: orientation error {e}"
            );
            seen += 1;
        }
    }
    assert_eq!(seen, 14, "arm7's chain turns on seven revolute joints");
}

/// The workspace clamp, counted: the paper's reference `x_d = (0.3 e^(−0.5
/// t), 0.5)` with a margin that leaves the reach `r_max = √(0.2² + 0.5²)`
/// (the arm's links 0.5 m + 0.5 m less the margin) is out of reach while
/// `x_d > 0.2`, i.e. for `t < 2 ln 1.5 = 0.8109 s`: steps `k dt < 0.8109`,
/// 1622 of them at 0.5 ms. Out of contact `x_r = x_d`, so the count does
/// not depend on the arm: the stack alone counts 1622, flags each, puts
/// `x_r` on the reach, and a run's summary reports the same 1622. (No run
/// clamped before: `+=` → `*=` on the count passed every test.)
#[test]
fn the_workspace_clamp_counts_the_steps_the_reference_is_out_of_reach() {
    let r_max = 0.2f64.hypot(0.5);
    let margin = 1.0 - r_max;
    let set = format!("admittance.workspace_margin={margin}");
    let mut s = Scenario::from_toml_str("", &[set, "timing.duration=1.0".into()]).unwrap();
    let m = model();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let dt = s.timing.control_period;
    let t_c = 2.0 * 1.5f64.ln();
    let expected = (t_c / dt).ceil() as u64;
    assert_eq!(expected, 1622);
    let mut ctrl = build_controller(&s, &m, Purpose::Task { k }).unwrap();
    let mut o = obs_at(s.robot.q0.as_deref().unwrap(), &[0.0; 2]);
    let mut tau = [0.0; 2];
    for step in 0..2000u64 {
        o.t = step as f64 * dt;
        let c = ctrl.as_controller();
        c.compute(&o, &mut tau);
        let sig = signals(c);
        let out = step < expected;
        assert_eq!(sig("clamped"), if out { 1.0 } else { 0.0 }, "step {step}");
        let r = sig("x_r").hypot(sig("y_r"));
        if out {
            assert!((r - r_max).abs() < 1e-12, "step {step}: |x_r| = {r}");
        } else {
            assert!(r <= r_max, "step {step}: |x_r| = {r}");
        }
    }
    assert_eq!(ctrl.clamped_steps(), expected);
    s.timing.duration = 1.0;
    let sum = adpsim::experiment::run_task(
        &s,
        adpsim::plant::PlantKind::Analytic,
        &m,
        k,
        None,
        &adpsim::sim::CancelToken::new(),
        None,
    )
    .unwrap()
    .summary;
    assert_eq!(sum.workspace_clamped_steps, expected);
}
