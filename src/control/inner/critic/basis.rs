//! The critic's basis functions: the Gaussians `S(s)` and their gradient
//! `∇S(s)` at one state, for both node layouts.

use super::{CriticBasis, CriticConfig};

/// Scratch of a product grid's evaluation for n axes of k values: the
/// per-axis factors `exp(−(s_d − c)²/η²)` then slopes `−2 (s_d − c)/η²`
/// (`table`, 2·n·k, axis-major), and a node's index along each axis
/// (`digits`, n).
#[derive(Debug, Clone)]
pub(super) struct AxisScratch {
    table: Vec<f64>,
    digits: Vec<usize>,
}

impl AxisScratch {
    pub(super) fn new(n: usize, k: usize) -> Self {
        Self {
            table: vec![0.0; 2 * n * k],
            digits: vec![0; n],
        }
    }
}

/// `S(s)` and `∇S(s)` (grid: dense l × n; additive: the l non-zero entries)
/// of the nodes on `cfg.centres` with width `cfg.eta`, into `s_val` and
/// `grad`.
#[inline(always)]
pub(super) fn eval_basis(
    n: usize,
    basis: CriticBasis,
    cfg: &CriticConfig,
    s: &[f64],
    s_val: &mut [f64],
    grad: &mut [f64],
    scratch: &mut AxisScratch,
) {
    debug_assert_eq!(n, s.len());
    let axis = &cfg.centres[..];
    let inv = 1.0 / (cfg.eta * cfg.eta);
    match basis {
        CriticBasis::Additive => eval_additive(cfg, s, s_val, grad),
        _ => {
            // A product grid: S_j = Π_d exp(−(s_d − c_{j,d})² / η²), each
            // factor one of k per axis, so n·k exponentials serve all kⁿ
            // nodes; ∂S_j/∂s_d = −2 (s_d − c_{j,d}) / η² · S_j.
            let k = axis.len();
            let (fac, slope) = scratch.table.split_at_mut(n * k);
            for (d, &sd) in s.iter().enumerate() {
                for (c, &cc) in axis.iter().enumerate() {
                    let diff = sd - cc;
                    fac[d * k + c] = (-(diff * diff) * inv).exp();
                    slope[d * k + c] = -2.0 * diff * inv;
                }
            }
            // Node j's index along each axis (the first axis varies
            // slowest), advanced like an odometer from node to node.
            let digits = &mut scratch.digits[..n];
            digits.fill(0);
            for (sv, grad_row) in s_val.iter_mut().zip(grad.chunks_exact_mut(n)) {
                let mut v = 1.0;
                for (d, &c) in digits.iter().enumerate() {
                    v *= fac[d * k + c];
                }
                *sv = v;
                for ((g, d), &c) in grad_row.iter_mut().zip(0..).zip(digits.iter()) {
                    *g = slope[d * k + c] * v;
                }
                for c in digits.iter_mut().rev() {
                    *c += 1;
                    if *c < k {
                        break;
                    }
                    *c = 0;
                }
            }
        }
    }
}

/// The additive basis's `S(s)` (l) and its one non-zero gradient entry per
/// node (l).
#[inline(always)]
pub(super) fn eval_additive(cfg: &CriticConfig, s: &[f64], s_val: &mut [f64], grad: &mut [f64]) {
    let axis = &cfg.centres[..];
    let inv = 1.0 / (cfg.eta * cfg.eta);
    let k = axis.len();
    for ((si, sv), gr) in s
        .iter()
        .zip(s_val.chunks_exact_mut(k))
        .zip(grad.chunks_exact_mut(k))
    {
        for ((v, g), c) in sv.iter_mut().zip(gr.iter_mut()).zip(axis) {
            let d = si - c;
            let sj = (-(d * d) * inv).exp();
            *v = sj;
            *g = -2.0 * d * inv * sj;
        }
    }
}
