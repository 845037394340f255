//! The critic beyond the paper's case: the additive basis, per-joint torque
//! bounds `A_i`, and the gravity feed-forward kept within the bounds.
//! References are written here from the equations (docs/scheme.md, §7),
//! with dense gradients and no shared helpers, plus a verbatim copy of the
//! scalar-`A` arithmetic the paper's runs were pinned with.
//!
//! Mutations seen caught (each made in the library, the test run, the
//! change undone): in the additive gradient, `-2.0 * d` → `-2.0 * d * d`
//! (finite differences, dense reference); the additive `φ` pass reading
//! joint `i + 1`'s `closed` (dense reference); the general Hamiltonian's
//! `a * a * r` → `a * r`, the general robust term without `A_k`, the
//! general drift without `A_k` (dense reference, minimised Hamiltonian);
//! `uniform` forced to `None` (bit-identity); `τ` scaled by `A_0` for
//! every joint (per-joint bound, dense reference); `B2`'s gain with `A_0`
//! (dense reference, integration, minimised Hamiltonian); the control cost
//! with `A_0` for every joint (integration); the additive `∇Sᵀŵ` with
//! `|ŵ|`, the additive stabilising and robust terms swapped (dense
//! reference); `auto` taking the grid up to n = 3 (layouts); no
//! `set_bound` under the gravity
//! feed-forward, the feed-forward left unlimited (gravity bound), and the
//! total left unclamped (the rounding case).

use adpsim::control::inner::critic::saturation;
use adpsim::control::inner::{
    AdpCritic, Critic, CriticBasis, CriticConfig, CriticStep, InnerLoop, JointTarget,
};
use adpsim::model::{self, Data, Model};
use adpsim::plant::Observation;
use std::sync::Arc;

use crate::common;
use common::Rng;

/// A symmetric positive definite n × n (row-major): `L Lᵀ + 0.1 I`.
fn spd(rng: &mut Rng, n: usize) -> Vec<f64> {
    let l: Vec<f64> = (0..n * n)
        .map(|k| {
            if k % n <= k / n {
                rng.uniform(-1.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    let mut g = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            g[i * n + j] = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>()
                + if i == j { 0.1 } else { 0.0 };
        }
    }
    g
}

fn cfg(basis: CriticBasis, bound: Vec<f64>) -> CriticConfig {
    // Non-default values that make every term of (45) a visible share of
    // the update (α_H, F1, F2 of order 1; B2 of order 1).
    CriticConfig {
        torque_bound: bound,
        basis,
        centres: vec![-0.8, -0.1, 0.3, 1.0],
        eta: 0.7,
        alpha_h: 2.5,
        q: 3.0,
        r: 0.05,
        f1: 0.3,
        f2: 0.2,
        ..CriticConfig::default()
    }
}

// ------------------------------------------------------- the references ----

/// `S` (l) and the dense `∇S` (l × n) from the node definitions alone.
fn dense_basis(c: &CriticConfig, basis: CriticBasis, s: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = s.len();
    let e2 = c.eta * c.eta;
    let mut sv = Vec::new();
    let mut grad = Vec::new();
    match basis {
        CriticBasis::Additive => {
            for i in 0..n {
                for &ci in &c.centres {
                    let v = (-(s[i] - ci).powi(2) / e2).exp();
                    let mut row = vec![0.0; n];
                    row[i] = -2.0 * (s[i] - ci) / e2 * v;
                    sv.push(v);
                    grad.push(row);
                }
            }
        }
        _ => {
            let k = c.centres.len();
            for idx in 0..k.pow(n as u32) {
                // First coordinate slowest.
                let centre: Vec<f64> = (0..n)
                    .map(|d| c.centres[(idx / k.pow((n - 1 - d) as u32)) % k])
                    .collect();
                let d2: f64 = (0..n).map(|d| (s[d] - centre[d]).powi(2)).sum();
                let v = (-d2 / e2).exp();
                sv.push(v);
                grad.push((0..n).map(|d| -2.0 * (s[d] - centre[d]) / e2 * v).collect());
            }
        }
    }
    (sv, grad)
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

struct Reference {
    tau: Vec<f64>,
    ham: f64,
    /// The size of `Ĥ`'s terms, to measure its error against.
    ham_scale: f64,
    h: f64,
    w_new: Vec<f64>,
    control_cost: f64,
}

/// One step of (39)–(46) with `A = diag(A_i)`, written out with the dense
/// gradient: `B2_i = (gᵀ∇Sᵀŵ)_i / (2 A_i r)`, `τ_i = −A_i tanh B2_i`,
/// `Ĥ = ŵᵀ∇S f + ψ + Σ A_i² r ln(1 − tanh² B2_i)`, `φ = ∇S (f + g τ)`,
/// the robust term `∇S g A (tanh B2 − sgn B2)`.
#[allow(clippy::too_many_arguments)]
fn reference_step(
    c: &CriticConfig,
    basis: CriticBasis,
    a: &[f64],
    s: &[f64],
    f: &[f64],
    g: &[f64],
    dt: f64,
    w: &[f64],
) -> Reference {
    let n = s.len();
    let r = c.r;
    let (_, grad) = dense_basis(c, basis, s);
    let gw: Vec<f64> = (0..n)
        .map(|d| grad.iter().zip(w).map(|(row, wj)| row[d] * wj).sum())
        .collect();
    let b2: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|k| g[k * n + i] * gw[k]).sum::<f64>() / (2.0 * a[i] * r))
        .collect();
    let th: Vec<f64> = b2.iter().map(|b| b.tanh()).collect();
    let tau: Vec<f64> = (0..n).map(|i| -a[i] * th[i]).collect();
    let wgf: f64 = (0..n).map(|d| gw[d] * f[d]).sum();
    let psi = c.q * s.iter().map(|v| v * v).sum::<f64>();
    // ln(1 − tanh² b) = −2 ln cosh b (accurate for |b| < 700).
    let logs: Vec<f64> = (0..n)
        .map(|i| a[i] * a[i] * r * (-2.0 * b2[i].cosh().ln()))
        .collect();
    let ham = wgf + psi + logs.iter().sum::<f64>();
    let closed: Vec<f64> = (0..n)
        .map(|i| f[i] + (0..n).map(|k| g[i * n + k] * tau[k]).sum::<f64>())
        .collect();
    let phi: Vec<f64> = grad
        .iter()
        .map(|row| (0..n).map(|d| row[d] * closed[d]).sum())
        .collect();
    let ms = 1.0 + phi.iter().map(|p| p * p).sum::<f64>();
    let phi1_w: f64 = phi.iter().zip(w).map(|(p, wj)| p / ms * wj).sum();
    let h = if (0..n).map(|i| s[i] * closed[i]).sum::<f64>() < 0.0 {
        0.0
    } else {
        1.0
    };
    // g (I − Z) gᵀ s and g A (tanh B2 − sgn B2).
    let gts: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|k| g[k * n + i] * s[k]).sum::<f64>() * (1.0 - th[i] * th[i]))
        .collect();
    let stab: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|k| g[i * n + k] * gts[k]).sum())
        .collect();
    let robust: Vec<f64> = (0..n)
        .map(|i| {
            (0..n)
                .map(|k| g[i * n + k] * a[k] * (th[k] - sgn(b2[k])))
                .sum()
        })
        .collect();
    let w_new = grad
        .iter()
        .zip(w)
        .zip(&phi)
        .map(|((row, wj), p)| {
            let dot = |v: &[f64]| (0..n).map(|d| row[d] * v[d]).sum::<f64>();
            let wdot = -c.alpha_h * p / (ms * ms) * ham
                + 0.5 * c.alpha_h * h * dot(&stab)
                + c.alpha_h * (dot(&robust) * phi1_w / ms - (c.f2 * wj - c.f1 * phi1_w));
            wj + dt * wdot
        })
        .collect();
    // U(τ) of (21) at τ_i = −A_i tanh B2_i: u_i = −tanh B2_i, so
    // A_i² r [2 u atanh u + ln(1 − u²)] = A_i² r [2 B2 tanh B2 + ln(1 − tanh² B2)].
    let control_cost = (0..n)
        .map(|i| a[i] * a[i] * r * (2.0 * b2[i] * th[i] + (-th[i] * th[i]).ln_1p()))
        .sum();
    Reference {
        tau,
        ham,
        ham_scale: wgf.abs() + psi + logs.iter().map(|v| v.abs()).sum::<f64>(),
        h,
        w_new,
        control_cost,
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The critic's step against [`reference_step`], from the same weights.
fn compare_with_reference(c: CriticConfig, basis: CriticBasis, a: &[f64], seed: u64) {
    let n = a.len();
    let mut rng = Rng(seed);
    let mut unsaturated = 0;
    for _ in 0..20 {
        let mut critic = Critic::new(c.clone(), n);
        assert_eq!(critic.basis(), basis);
        assert_eq!(critic.bound(), a);
        // Weights from 1e−3 (B2 small) to 0.3 (B2 past saturation).
        let scale = 10f64.powf(rng.uniform(-3.0, -0.5));
        let w = rng.vec(critic.nodes(), -scale, scale);
        critic.set_weights(&w);
        let s = rng.vec(n, -1.0, 1.0);
        let f = rng.vec(n, -3.0, 3.0);
        let g = spd(&mut rng, n);
        let dt = 1e-3;
        let mut tau = vec![0.0; n];
        let out = critic.step(&s, &f, &g, dt, &mut tau);
        let want = reference_step(&c, basis, a, &s, &f, &g, dt, &w);
        // 1e−12 of the size of the terms: the same sums of at most a few
        // hundred terms in another order (round-off ~1e−15).
        let ts = max_abs(&want.tau);
        for i in 0..n {
            assert!(
                (tau[i] - want.tau[i]).abs() <= 1e-12 * ts,
                "τ {tau:?} vs {:?}",
                want.tau
            );
        }
        assert!(
            (out.hamiltonian - want.ham).abs() <= 1e-12 * want.ham_scale,
            "Ĥ {} vs {}",
            out.hamiltonian,
            want.ham
        );
        assert_eq!(out.h, want.h);
        // U from τ (the critic's closed form) loses ε/(1 − u²) in atanh u
        // near the bound: compared where every |u_i| < 0.99, to 1e−12 of
        // itself plus 1e−14 A_i² r per joint (ln(1 − u²) has an absolute
        // error of ε, ~2e−16, from rounding 1 − u²).
        let floor: f64 = a.iter().map(|ai| 1e-14 * ai * ai * c.r).sum();
        if (0..n).all(|i| want.tau[i].abs() < 0.99 * a[i]) {
            assert!(
                (out.control_cost - want.control_cost).abs() <= 1e-12 * want.control_cost + floor,
                "U {} vs {}",
                out.control_cost,
                want.control_cost
            );
            unsaturated += 1;
        }
        // The increments dt ŵ̇, to 1e−9 of the largest (recovering them by
        // subtraction costs ε |ŵ| / |Δŵ|, about 1e−13 here).
        let new = critic.weights();
        let inc: Vec<f64> = want.w_new.iter().zip(&w).map(|(a, b)| a - b).collect();
        let ds = max_abs(&inc);
        for j in 0..w.len() {
            assert!(
                (new[j] - w[j] - inc[j]).abs() <= 1e-9 * ds,
                "Δŵ_{j}: {} vs {}",
                new[j] - w[j],
                inc[j]
            );
        }
    }
    assert!(unsaturated >= 5, "{unsaturated} of 20 compared U");
}

// --------------------------------------------------------- the additive ----

#[test]
fn the_basis_layouts_and_node_counts() {
    let d = CriticConfig::default();
    // Auto: the paper's grid for n ≤ 2, additive above.
    for (n, basis, l) in [
        (1, CriticBasis::Grid, 7),
        (2, CriticBasis::Grid, 49),
        (3, CriticBasis::Additive, 21),
        (7, CriticBasis::Additive, 49),
    ] {
        let c = Critic::new(d.clone(), n);
        assert_eq!((c.basis(), c.nodes()), (basis, l), "n = {n}");
        assert_eq!(c.centres().len(), l * n);
        assert_eq!(d.basis.nodes(7, n), Some(l));
    }
    let grid = |n| {
        Critic::new(
            CriticConfig {
                basis: CriticBasis::Grid,
                ..d.clone()
            },
            n,
        )
    };
    assert_eq!(grid(3).nodes(), 343);
    let add = Critic::new(
        CriticConfig {
            basis: CriticBasis::Additive,
            ..d.clone()
        },
        2,
    );
    assert_eq!(add.nodes(), 14);
    // Joint 0's nodes first, NaN off the node's own joint.
    let c = add.centres();
    assert_eq!((c[0], c[6 * 2], c[8 * 2 + 1]), (-1.5, 1.5, -0.5));
    assert!(c[1].is_nan() && c[8 * 2].is_nan());
    // Too many nodes for a grid is refused by name; additive takes them.
    let e = CriticConfig {
        basis: CriticBasis::Grid,
        ..d.clone()
    }
    .validate_for(9)
    .unwrap_err();
    assert_eq!(e.key, "basis");
    assert!(d.validate_for(9).is_ok());
}

#[test]
fn additive_basis_matches_finite_differences() {
    let c = cfg(CriticBasis::Additive, vec![2.0]);
    let n = 3;
    let critic = Critic::new(c.clone(), n);
    let mut rng = Rng(11);
    let h = 1e-6;
    for _ in 0..20 {
        let s = rng.vec(n, -1.5, 1.5);
        let (sv, grad) = critic.features(&s);
        let (want_s, _) = dense_basis(&c, CriticBasis::Additive, &s);
        assert_eq!(sv.len(), 12);
        for j in 0..sv.len() {
            assert!((sv[j] - want_s[j]).abs() < 1e-15, "S_{j}");
        }
        for d in 0..n {
            let (mut sp, mut sm) = (s.clone(), s.clone());
            sp[d] += h;
            sm[d] -= h;
            let (vp, _) = critic.features(&sp);
            let (vm, _) = critic.features(&sm);
            for j in 0..sv.len() {
                // Central difference: error ~h² |S'''| + ε/h ≈ 1e−10.
                let fd = (vp[j] - vm[j]) / (2.0 * h);
                assert!(
                    (grad[j * n + d] - fd).abs() < 1e-8,
                    "∂S_{j}/∂s_{d}: {} vs {fd}",
                    grad[j * n + d]
                );
            }
        }
        // Ĵ = ŵᵀ S.
        let w = rng.vec(12, -1.0, 1.0);
        let mut cw = critic.clone();
        cw.set_weights(&w);
        let j: f64 = sv.iter().zip(&w).map(|(a, b)| a * b).sum();
        assert!((cw.value(&s) - j).abs() < 1e-14);
    }
}

#[test]
fn additive_step_matches_a_dense_reference() {
    for a in [vec![2.0; 3], vec![0.7, 2.0, 9.0]] {
        compare_with_reference(
            cfg(CriticBasis::Additive, a.clone()),
            CriticBasis::Additive,
            &a,
            21,
        );
    }
    let a = vec![1.0, 0.3, 4.0, 2.0, 0.9, 5.0, 3.0];
    compare_with_reference(
        cfg(CriticBasis::Auto, a.clone()),
        CriticBasis::Additive,
        &a,
        22,
    );
}

#[test]
fn grid_step_with_per_joint_bounds_matches_a_dense_reference() {
    let a = vec![0.7, 3.0];
    compare_with_reference(cfg(CriticBasis::Grid, a.clone()), CriticBasis::Grid, &a, 23);
    let a = vec![0.7, 3.0, 1.5];
    compare_with_reference(cfg(CriticBasis::Grid, a.clone()), CriticBasis::Grid, &a, 24);
}

// ------------------------------------------------------ per-joint bounds ----

#[test]
fn each_torque_stays_within_its_own_bound() {
    let a = [0.5, 3.0, 40.0];
    for basis in [CriticBasis::Grid, CriticBasis::Additive] {
        let mut critic = Critic::new(cfg(basis, a.to_vec()), 3);
        let mut rng = Rng(31);
        let mut near = [false; 3];
        for k in 0..400 {
            // Weights up to 1e6: B2 far past tanh's saturation.
            let scale = 10f64.powf(rng.uniform(-2.0, 6.0));
            let w = rng.vec(critic.nodes(), -scale, scale);
            critic.set_weights(&w);
            let s = rng.vec(3, -1.2, 1.2);
            let g = spd(&mut rng, 3);
            let mut tau = [0.0; 3];
            if k % 2 == 0 {
                critic.torque(&s, &g, &mut tau);
            } else {
                critic.step(&s, &rng.vec(3, -3.0, 3.0), &g, 1e-3, &mut tau);
            }
            for i in 0..3 {
                assert!(tau[i].abs() <= a[i], "{basis:?}: τ = {tau:?}");
                near[i] |= tau[i].abs() > 0.99 * a[i];
            }
        }
        // Each joint reaches its own bound, not another's.
        assert_eq!(near, [true; 3], "{basis:?}");
    }
}

#[test]
fn the_bound_can_change_between_steps() {
    let mut critic = Critic::new(cfg(CriticBasis::Additive, vec![5.0]), 2);
    assert_eq!(critic.bound(), [5.0, 5.0]);
    let w: Vec<f64> = (0..critic.nodes())
        .map(|j| 1e4 * (j as f64 - 3.5))
        .collect();
    critic.set_weights(&w);
    let (s, g) = ([0.2, -0.4], [1.0, 0.2, 0.2, 2.0]);
    let mut tau = [0.0; 2];
    critic.torque(&s, &g, &mut tau);
    assert!(tau.iter().all(|t| t.abs() > 4.9), "{tau:?}");
    critic.set_bound(&[0.25, 1.0]);
    critic.torque(&s, &g, &mut tau);
    assert!(tau[0].abs() <= 0.25 && tau[0].abs() > 0.24, "{tau:?}");
    assert!(tau[1].abs() <= 1.0 && tau[1].abs() > 0.99, "{tau:?}");
}

/// The scalar-`A` critic step of the paper's law, operation for operation
/// (the grid basis only): each node's Gaussian the product of its per-axis
/// factors `F_d[c_d]`, the first n − 1 multiplied in axis order and then
/// the last; each product `∇S_j · x` as `S_j (Σ_{d<n−1} D_d[c_d] x_d +
/// D_{n−1}[c] x_{n−1})`; every sum over nodes kept per position along the
/// last axis (from 0), the positions added in order at the end; the
/// update's scalars worked out once per step. A row's indices come from
/// its number by division here.
// Indexed as the equations are.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn scalar_step(
    c: &CriticConfig,
    a: f64,
    w: &mut [f64],
    s: &[f64],
    f: &[f64],
    g: &[f64],
    dt: f64,
    tau: &mut [f64],
) -> CriticStep {
    let n = s.len();
    let k = c.centres.len();
    let last = n - 1;
    let inv = 1.0 / (c.eta * c.eta);
    let fac = |d: usize, i: usize| (-((s[d] - c.centres[i]) * (s[d] - c.centres[i])) * inv).exp();
    let sl = |d: usize, i: usize| -2.0 * (s[d] - c.centres[i]) * inv;
    let rows = k.pow(last as u32);
    // Row r's index on axis d < n − 1 (the first axis slowest).
    let digit = |r: usize, d: usize| (r / k.pow((last - 1 - d) as u32)) % k;
    let node = |r: usize, b: usize| r * k + b;
    let mut s_val = vec![0.0; w.len()];
    let mut acc = vec![vec![0.0; k]; n];
    for r in 0..rows {
        let mut sp = 1.0;
        for d in 0..last {
            sp *= fac(d, digit(r, d));
        }
        let mut row = vec![0.0; k];
        for b in 0..k {
            s_val[node(r, b)] = sp * fac(last, b);
            row[b] = s_val[node(r, b)] * w[node(r, b)];
        }
        for b in 0..k {
            acc[last][b] += row[b];
        }
        for d in 0..last {
            for b in 0..k {
                acc[d][b] += sl(d, digit(r, d)) * row[b];
            }
        }
    }
    let mut grad_w = vec![0.0; n];
    grad_w[last] = (0..k).map(|b| sl(last, b) * acc[last][b]).sum();
    for d in 0..last {
        grad_w[d] = acc[d].iter().sum();
    }
    let scale = 1.0 / (2.0 * a * c.r);
    let (mut b2, mut th) = (vec![0.0; n], vec![0.0; n]);
    let (mut sat_log, mut sat_cost) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let v: f64 = (0..n).map(|k| g[k * n + i] * grad_w[k]).sum();
        b2[i] = scale * v;
        (th[i], sat_log[i], sat_cost[i]) = saturation(b2[i]);
        tau[i] = -a * th[i];
    }
    let r = c.r;
    let mut closed = vec![0.0; n];
    for i in 0..n {
        let gt: f64 = (0..n).map(|k| g[i * n + k] * th[k]).sum();
        closed[i] = f[i] - a * gt;
    }
    // ∇S_j · x from the row's prefix sum and the last axis's term.
    let dot = |r: usize, b: usize, x: &[f64]| {
        let mut p = 0.0;
        for d in 0..last {
            p += sl(d, digit(r, d)) * x[d];
        }
        s_val[node(r, b)] * (p + sl(last, b) * x[last])
    };
    let mut phi = vec![0.0; w.len()];
    let (mut wf, mut p2, mut pw) = (vec![0.0; k], vec![0.0; k], vec![0.0; k]);
    for r in 0..rows {
        for b in 0..k {
            let p = dot(r, b, &closed);
            let gf = dot(r, b, f);
            let wj = w[node(r, b)];
            phi[node(r, b)] = p;
            wf[b] += wj * gf;
            p2[b] += p * p;
            pw[b] += p * wj;
        }
    }
    let (wf, phi2, phi_w): (f64, f64, f64) = (wf.iter().sum(), p2.iter().sum(), pw.iter().sum());
    let psi: f64 = c.q * s.iter().map(|v| v * v).sum::<f64>();
    let log_term: f64 = sat_log.iter().sum();
    let ham = wf + psi + a * a * r * log_term;
    let ms = 1.0 + phi2;
    let phi1_w = phi_w / ms;
    let h = if s.iter().zip(&closed).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
        0.0
    } else {
        1.0
    };
    let (mut tmp, mut tmp2) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        tmp2[i] = (0..n).map(|k| g[k * n + i] * s[k]).sum::<f64>() * (1.0 - th[i] * th[i]);
    }
    for i in 0..n {
        tmp[i] = (0..n).map(|k| g[i * n + k] * tmp2[k]).sum();
    }
    for i in 0..n {
        tmp2[i] = (0..n).map(|k| g[i * n + k] * (th[k] - sgn(b2[k]))).sum();
    }
    let alpha = c.alpha_h;
    let (c_stab, c_rob) = (0.5 * alpha * h, alpha * a * phi1_w / ms);
    // c_stab ∇S_j·tmp + c_rob ∇S_j·tmp2 as one product with the mixed vector.
    let mix: Vec<f64> = (0..n).map(|d| c_stab * tmp[d] + c_rob * tmp2[d]).collect();
    let mut w2 = vec![0.0; k];
    for r in 0..rows {
        for b in 0..k {
            let j = node(r, b);
            let wdot = (-alpha * ham / (ms * ms)) * phi[j] + dot(r, b, &mix)
                - (alpha * c.f2) * w[j]
                + alpha * c.f1 * phi1_w;
            w[j] += dt * wdot;
            w2[b] += w[j] * w[j];
        }
    }
    let w2: f64 = w2.iter().sum();
    let control_cost: f64 = sat_cost.iter().map(|&u| a * a * r * u).sum();
    CriticStep {
        hamiltonian: ham,
        h,
        weights_norm: w2.sqrt(),
        psi,
        control_cost,
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn equal_bounds_give_the_scalar_law_to_the_bit() {
    let mut rng = Rng(41);
    for (n, c) in [
        (2, CriticConfig::default()),
        (2, cfg(CriticBasis::Grid, vec![1.0])),
        (3, cfg(CriticBasis::Grid, vec![1.0])),
    ] {
        for trial in 0..6 {
            let a = rng.uniform(0.5, 20.0);
            // One entry broadcast, or n equal entries, or equal bounds set
            // later over others.
            let mut critic = Critic::new(
                CriticConfig {
                    torque_bound: if trial % 2 == 0 { vec![a] } else { vec![a; n] },
                    ..c.clone()
                },
                n,
            );
            if trial % 3 == 2 {
                critic.set_bound(&vec![2.0 * a; n]);
                critic.set_bound(&vec![a; n]);
            }
            let mut w = rng.vec(critic.nodes(), -0.05, 0.05);
            critic.set_weights(&w);
            // 50 steps on: the weights move by the update, from random states.
            for _ in 0..50 {
                let s = rng.vec(n, -1.0, 1.0);
                let f = rng.vec(n, -5.0, 5.0);
                let g = spd(&mut rng, n);
                let (mut t1, mut t2) = (vec![0.0; n], vec![0.0; n]);
                let got = critic.step(&s, &f, &g, 1e-3, &mut t1);
                let want = scalar_step(&c, a, &mut w, &s, &f, &g, 1e-3, &mut t2);
                assert_eq!(bits(&t1), bits(&t2), "τ");
                assert_eq!(
                    bits(&[
                        got.hamiltonian,
                        got.h,
                        got.weights_norm,
                        got.psi,
                        got.control_cost
                    ]),
                    bits(&[
                        want.hamiltonian,
                        want.h,
                        want.weights_norm,
                        want.psi,
                        want.control_cost
                    ]),
                    "step"
                );
                assert_eq!(bits(critic.weights()), bits(&w), "ŵ");
            }
        }
    }
}

/// Composite Simpson of `v ↦ 2 a r atanh(v/a)` over `[0, t]`.
fn integrated_cost(a: f64, r: f64, t: f64) -> f64 {
    let m = 20_000;
    let h = t / m as f64;
    let fv = |v: f64| 2.0 * a * r * (v / a).atanh();
    let mut sum = fv(0.0) + fv(t);
    for k in 1..m {
        sum += fv(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

#[test]
fn control_cost_is_the_integral_per_joint() {
    let a = [0.7, 2.0, 9.0];
    let c = cfg(CriticBasis::Additive, a.to_vec());
    let mut critic = Critic::new(c.clone(), 3);
    let mut rng = Rng(51);
    let mut checked = 0;
    for _ in 0..60 {
        let scale = 10f64.powf(rng.uniform(-1.0, 1.0));
        let w = rng.vec(critic.nodes(), -scale, scale);
        critic.set_weights(&w);
        let s = rng.vec(3, -1.0, 1.0);
        let g = spd(&mut rng, 3);
        let mut tau = [0.0; 3];
        let out = critic.step(&s, &rng.vec(3, -1.0, 1.0), &g, 1e-3, &mut tau);
        // Away from the bound, where the integrand's log singularity would
        // need a finer rule.
        if (0..3).any(|i| tau[i].abs() > 0.995 * a[i]) {
            continue;
        }
        let want: f64 = (0..3).map(|i| integrated_cost(a[i], c.r, tau[i])).sum();
        assert!(
            (out.control_cost - want).abs() <= 1e-9 * want.max(1e-12),
            "U = {} vs ∫ = {want}, τ = {tau:?}",
            out.control_cost
        );
        checked += 1;
    }
    assert!(checked > 20, "{checked}");
}

#[test]
fn the_hamiltonian_is_the_minimised_hamiltonian() {
    // (40) at the law (39): Ĥ = ŵᵀ∇S (f + g τ) + ψ + U(τ), every A_i its own.
    let a = [0.7, 2.0, 9.0];
    for basis in [CriticBasis::Additive, CriticBasis::Grid] {
        let c = cfg(basis, a.to_vec());
        let mut critic = Critic::new(c.clone(), 3);
        let mut rng = Rng(61);
        let mut checked = 0;
        for _ in 0..60 {
            let scale = 10f64.powf(rng.uniform(-2.0, 0.0));
            let w = rng.vec(critic.nodes(), -scale, scale);
            critic.set_weights(&w);
            let s = rng.vec(3, -1.0, 1.0);
            let f = rng.vec(3, -2.0, 2.0);
            let g = spd(&mut rng, 3);
            let (_, grad) = critic.features(&s);
            let mut tau = [0.0; 3];
            let out = critic.step(&s, &f, &g, 1e-3, &mut tau);
            // U from τ is ill-conditioned at the bound (see above).
            if (0..3).any(|i| tau[i].abs() > 0.99 * a[i]) {
                continue;
            }
            checked += 1;
            let xdot: Vec<f64> = (0..3)
                .map(|i| f[i] + (0..3).map(|k| g[i * 3 + k] * tau[k]).sum::<f64>())
                .collect();
            let wgx: f64 = (0..w.len())
                .map(|j| w[j] * (0..3).map(|d| grad[j * 3 + d] * xdot[d]).sum::<f64>())
                .sum();
            let want = wgx + out.psi + out.control_cost;
            let scale = wgx.abs() + out.psi + out.control_cost;
            assert!(
                (out.hamiltonian - want).abs() <= 1e-11 * scale,
                "{basis:?}: Ĥ = {} vs {want}",
                out.hamiltonian
            );
        }
        assert!(checked >= 15, "{basis:?}: {checked}");
    }
}

// ------------------------------------------------ gravity within bounds ----

fn planar_model(gravity: [f64; 3]) -> Arc<Model> {
    let mut m =
        Model::from_urdf_str(include_str!("../../urdf/two_link_planar.urdf"), None).unwrap();
    m.gravity = nalgebra::Vector3::from(gravity);
    Arc::new(m)
}

fn obs(q: &[f64], qd: &[f64]) -> Observation {
    let mut o = Observation::zeros(q.len());
    o.q.copy_from_slice(q);
    o.qd.copy_from_slice(qd);
    o
}

#[test]
fn the_gravity_feedforward_keeps_the_total_within_each_bound() {
    // Gravity in the arm's plane: G(q) of tens of N·m.
    let m = planar_model([0.0, -9.81, 0.0]);
    let q = [0.3, 0.6];
    let grav = model::gravity_torques(&m, &mut Data::new(&m), &q).clone();
    assert!(grav[0].abs() > 10.0 && grav[1].abs() > 1.0, "{grav}");
    // Bounds just above |G_i| / (1 − ρ) (the critic keeps 6 %, G cancelled
    // in full), then ones at |G_i| and below it (G̃ limited to (1 − ρ) A_i).
    let rho = AdpCritic::GRAVITY_RESERVE;
    assert_eq!(rho, 0.05);
    for a in [
        [1.06 * grav[0].abs(), 1.06 * grav[1].abs()],
        [1.5 * grav[0].abs(), 1.01 * grav[1].abs()],
        [0.8 * grav[0].abs(), 1.0 * grav[1].abs()],
    ] {
        let c = CriticConfig {
            torque_bound: a.to_vec(),
            ..CriticConfig::default()
        };
        let mut ctl = AdpCritic::new(m.clone(), c, 10.0, 1e-3, 0)
            .unwrap()
            .with_gravity_feedforward(true);
        let mut rng = Rng(71);
        let mut near = [false; 2];
        for _ in 0..300 {
            let scale = 10f64.powf(rng.uniform(-3.0, 4.0));
            let nodes = ctl.critic().unwrap().nodes();
            ctl.critic_mut().set_weights(&rng.vec(nodes, -scale, scale));
            let qd = rng.vec(2, -2.0, 2.0);
            let q_r = [q[0] + rng.uniform(-0.3, 0.3), q[1] + rng.uniform(-0.3, 0.3)];
            let zero = [0.0; 2];
            let target = JointTarget {
                q_r: &q_r,
                qd_r: &rng.vec(2, -1.0, 1.0),
                qdd_r: &zero,
            };
            let mut tau = [0.0; 2];
            ctl.torque(&obs(&q, &qd), &target, &mut tau);
            for i in 0..2 {
                assert!(tau[i].abs() <= a[i], "τ = {tau:?}, A = {a:?}, G = {grav}");
                // The total reaches the bound on the side gravity pulls
                // (critic and feed-forward together), or the far side.
                near[i] |= tau[i].abs() > 0.999 * a[i];
            }
            // The critic's bound is what the feed-forward left of A_i.
            let b = ctl.critic().unwrap().bound();
            for i in 0..2 {
                let want = if grav[i].abs() <= (1.0 - rho) * a[i] {
                    a[i] - grav[i].abs()
                } else {
                    rho * a[i]
                };
                assert!((b[i] - want).abs() < 1e-9 * a[i], "{b:?} vs {want}");
            }
        }
        assert_eq!(near, [true; 2], "A = {a:?}");
    }
}

#[test]
fn without_gravity_the_feedforward_changes_nothing() {
    let m = planar_model([0.0, 0.0, 0.0]);
    let c = CriticConfig {
        torque_bound: vec![6.0, 6.0],
        ..CriticConfig::default()
    };
    let mut off = AdpCritic::new(m.clone(), c.clone(), 10.0, 1e-3, 0).unwrap();
    let mut on = AdpCritic::new(m, c, 10.0, 1e-3, 0)
        .unwrap()
        .with_gravity_feedforward(true);
    let mut rng = Rng(81);
    for _ in 0..200 {
        let q = rng.vec(2, -1.0, 1.0);
        let qd = rng.vec(2, -1.0, 1.0);
        let q_r = rng.vec(2, -1.0, 1.0);
        let zero = [0.0; 2];
        let target = JointTarget {
            q_r: &q_r,
            qd_r: &zero,
            qdd_r: &zero,
        };
        let (mut t1, mut t2) = ([0.0; 2], [0.0; 2]);
        off.torque(&obs(&q, &qd), &target, &mut t1);
        on.torque(&obs(&q, &qd), &target, &mut t2);
        // Equal (G̃ + τ_c turns a −0 torque into +0), the weights to the bit.
        assert_eq!(t1, t2);
        assert_eq!(
            bits(off.critic().unwrap().weights()),
            bits(on.critic().unwrap().weights())
        );
        assert_eq!(on.critic().unwrap().bound(), [6.0, 6.0]);
    }
}

#[test]
fn the_total_stays_within_the_bound_when_rounding_would_pass_it() {
    // Where |G| < A/2, A − |G| rounds, and |G| + (A − |G|) can come out one
    // ulp above A: with a saturated critic (tanh B2 = ±1 exactly) on the
    // side gravity pulls, only the final clamp keeps |τ| ≤ A.
    // That takes a tie in rounding A − |G|, so it depends on G's last bits:
    // search the poses for one where both joints have such a bound.
    let m = planar_model([0.0, -9.81, 0.0]);
    let overshoots = |g: f64| {
        (0..1000)
            .map(|k| 2.5 * g + 1e-3 * k as f64)
            .find(|&a: &f64| (a - g) + g > a)
    };
    let mut data = Data::new(&m);
    let (q, grav, a) = (0..2500)
        .find_map(|k| {
            let q = [-1.0 + 0.04 * (k / 50) as f64, -1.0 + 0.04 * (k % 50) as f64];
            let grav = model::gravity_torques(&m, &mut data, &q).clone();
            let a = [overshoots(grav[0].abs())?, overshoots(grav[1].abs())?];
            Some((q, grav, a))
        })
        .expect("a pose where rounding passes both bounds");
    let c = CriticConfig {
        torque_bound: a.to_vec(),
        ..CriticConfig::default()
    };
    let mut ctl = AdpCritic::new(m, c, 10.0, 1e-3, 0)
        .unwrap()
        .with_gravity_feedforward(true);
    let mut rng = Rng(91);
    let mut on_the_bound = [false; 2];
    for _ in 0..200 {
        let nodes = ctl.critic().unwrap().nodes();
        ctl.critic_mut().set_weights(&rng.vec(nodes, -1e6, 1e6));
        let q_r = [q[0] + rng.uniform(-0.3, 0.3), q[1] + rng.uniform(-0.3, 0.3)];
        let zero = [0.0; 2];
        let target = JointTarget {
            q_r: &q_r,
            qd_r: &zero,
            qdd_r: &zero,
        };
        let mut tau = [0.0; 2];
        ctl.torque(&obs(&q, &[0.0; 2]), &target, &mut tau);
        for i in 0..2 {
            assert!(tau[i].abs() <= a[i], "τ = {tau:?}, A = {a:?}");
            on_the_bound[i] |= tau[i] == a[i].copysign(grav[i]);
        }
    }
    assert_eq!(on_the_bound, [true; 2]);
}
