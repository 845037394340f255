//! The product grid's passes over its nodes, factored by axis.
//!
//! Node `j` has one index `c_d` per axis (the first axis varies slowest),
//! `S_j = Π_d F_d[c_d]` with `F_d[c] = exp(−(s_d − c)²/η²)`, and
//! `∂S_j/∂s_d = D_d[c_d] S_j` with `D_d[c] = −2 (s_d − c)/η²`. So every
//! product `∇S_j · x` the law needs is `S_j Σ_d D_d[c_d] x_d`: a row of the
//! grid (the `k` nodes that share all indices but the last) shares all but
//! the last term, and no gradient is stored. The nodes of a row are worked
//! side by side, each sum kept per position in the row (`k` partial sums,
//! added in position order at the end), so the loops over a row have no
//! chain from one node to the next and run as vector operations.

use super::CriticConfig;

/// Per-axis tables and per-position partial sums, sized once.
#[derive(Debug, Clone)]
pub(super) struct Grid {
    n: usize,
    k: usize,
    /// `F_d[c]` then `D_d[c]`, n·k each, axis-major.
    fac: Vec<f64>,
    slope: Vec<f64>,
    /// Partial sums, k each: up to `max(n, 3)` of them.
    lanes: Vec<f64>,
    /// A row's products `S_j ŵ_j` (k).
    row: Vec<f64>,
    /// The row's indices on the first n − 1 axes.
    digits: Vec<usize>,
}

/// The weight update's per-step scalars (46): node `j`'s rate is
/// `c_phi φ_j + c_stab ∇S_j·tmp + c_rob ∇S_j·tmp2 − c_w ŵ_j + c_0`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rates {
    pub c_phi: f64,
    pub c_stab: f64,
    pub c_rob: f64,
    pub c_w: f64,
    pub c_0: f64,
    pub dt: f64,
}

/// The next row's indices on the first n − 1 axes (an odometer, the last
/// of them fastest).
#[inline(always)]
fn advance(digits: &mut [usize], k: usize) {
    for c in digits.iter_mut().rev() {
        *c += 1;
        if *c < k {
            break;
        }
        *c = 0;
    }
}

/// `K` when it is given (a constant: the loops over a row unroll), else `k`.
#[inline(always)]
fn row_len<const K: usize>(k: usize) -> usize {
    debug_assert!(K == 0 || K == k);
    if K == 0 {
        k
    } else {
        K
    }
}

/// `$recv.$m::<K>(args…)` with `K` a constant for the common row lengths
/// (5, 7, 9 values per axis), else `K = 0` (the length read at run time).
/// The arithmetic is the same in every copy.
macro_rules! per_row_len {
    ($k:expr, $recv:expr => $m:ident, $($arg:expr),* $(,)?) => {
        match $k {
            5 => $recv.$m::<5>($($arg),*),
            7 => $recv.$m::<7>($($arg),*),
            9 => $recv.$m::<9>($($arg),*),
            _ => $recv.$m::<0>($($arg),*),
        }
    };
}
pub(super) use per_row_len;

impl Grid {
    /// Values per axis.
    pub(super) fn k(&self) -> usize {
        self.k
    }

    pub(super) fn new(n: usize, k: usize) -> Self {
        Self {
            n,
            k,
            fac: vec![0.0; n * k],
            slope: vec![0.0; n * k],
            lanes: vec![0.0; n.max(3) * k],
            row: vec![0.0; k],
            digits: vec![0; n.saturating_sub(1)],
        }
    }

    /// The per-axis tables at `s` (n): n·k exponentials.
    #[inline(always)]
    pub(super) fn axes(&mut self, n: usize, cfg: &CriticConfig, s: &[f64]) {
        debug_assert_eq!((n, s.len()), (self.n, self.n));
        let k = self.k;
        let inv = 1.0 / (cfg.eta * cfg.eta);
        for (d, &sd) in s.iter().enumerate() {
            for (c, &cc) in cfg.centres.iter().enumerate() {
                let diff = sd - cc;
                self.fac[d * k + c] = (-(diff * diff) * inv).exp();
                self.slope[d * k + c] = -2.0 * diff * inv;
            }
        }
    }

    /// `S` (l) into `s_val`, and `∇Sᵀŵ` (n) into `grad_w`.
    #[inline(always)]
    pub(super) fn values<const K: usize>(
        &mut self,
        n: usize,
        w: &[f64],
        s_val: &mut [f64],
        grad_w: &mut [f64],
    ) {
        let (k, last) = (row_len::<K>(self.k), n - 1);
        let Grid {
            fac,
            slope,
            lanes,
            row,
            digits,
            ..
        } = self;
        let lanes = &mut lanes[..n * k];
        lanes.fill(0.0);
        let (acc_last, acc) = lanes.split_at_mut(k);
        let (fac_last, sl_last) = (&fac[last * k..], &slope[last * k..]);
        digits.fill(0);
        for (sv, wr) in s_val.chunks_exact_mut(k).zip(w.chunks_exact(k)) {
            let mut sp = 1.0;
            for (d, &c) in digits.iter().enumerate() {
                sp *= fac[d * k + c];
            }
            for (((v, p), &f), &w) in sv.iter_mut().zip(row.iter_mut()).zip(fac_last).zip(wr) {
                *v = sp * f;
                *p = *v * w;
            }
            // Axis `last`: Σ_j S_j ŵ_j by position (D_last applied at the end).
            for (a, &p) in acc_last.iter_mut().zip(row.iter()) {
                *a += p;
            }
            for (d, &c) in digits.iter().enumerate() {
                let sl = slope[d * k + c];
                for (a, &p) in acc[d * k..(d + 1) * k].iter_mut().zip(row.iter()) {
                    *a += sl * p;
                }
            }
            advance(digits, k);
        }
        grad_w[last] = (0..k).map(|b| sl_last[b] * acc_last[b]).sum();
        for d in 0..last {
            grad_w[d] = acc[d * k..(d + 1) * k].iter().sum();
        }
    }

    /// The regressor `φ_j = ∇S_j · closed` (l) into `phi`; returns
    /// `(Σ ŵ_j ∇S_j·f, Σ φ_j², Σ φ_j ŵ_j)`.
    #[inline(always)]
    pub(super) fn regressor<const K: usize>(
        &mut self,
        n: usize,
        w: &[f64],
        s_val: &[f64],
        closed: &[f64],
        f: &[f64],
        phi: &mut [f64],
    ) -> (f64, f64, f64) {
        let (k, last) = (row_len::<K>(self.k), n - 1);
        let Grid {
            slope,
            lanes,
            digits,
            ..
        } = self;
        let lanes = &mut lanes[..3 * k];
        lanes.fill(0.0);
        let (wf, rest) = lanes.split_at_mut(k);
        let (p2, pw) = rest.split_at_mut(k);
        let sl_last = &slope[last * k..];
        let (cl, fl) = (closed[last], f[last]);
        digits.fill(0);
        for ((sv, wr), ph) in s_val
            .chunks_exact(k)
            .zip(w.chunks_exact(k))
            .zip(phi.chunks_exact_mut(k))
        {
            let (mut pc, mut pf) = (0.0, 0.0);
            for (d, &c) in digits.iter().enumerate() {
                let sl = slope[d * k + c];
                pc += sl * closed[d];
                pf += sl * f[d];
            }
            for b in 0..k {
                let p = sv[b] * (pc + sl_last[b] * cl);
                let g = sv[b] * (pf + sl_last[b] * fl);
                ph[b] = p;
                wf[b] += wr[b] * g;
                p2[b] += p * p;
                pw[b] += p * wr[b];
            }
            advance(digits, k);
        }
        let sum = |v: &[f64]| v.iter().sum::<f64>();
        (sum(wf), sum(p2), sum(pw))
    }

    /// ŵ ← ŵ + dt ŵ̇ (46) node by node; returns `‖ŵ‖²` of the new weights.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn update<const K: usize>(
        &mut self,
        n: usize,
        w: &mut [f64],
        s_val: &[f64],
        phi: &[f64],
        tmp: &[f64],
        tmp2: &[f64],
        c: Rates,
    ) -> f64 {
        let (k, last) = (row_len::<K>(self.k), n - 1);
        let Grid {
            slope,
            lanes,
            digits,
            ..
        } = self;
        let w2 = &mut lanes[..k];
        w2.fill(0.0);
        let sl_last = &slope[last * k..];
        // c_stab ∇S_j·tmp + c_rob ∇S_j·tmp2 = S_j (P_row + D_last[c] Q):
        // P_row = Σ_{d<n−1} D_d[c_d] (c_stab tmp_d + c_rob tmp2_d), Q the
        // same for the last axis.
        let mix = |d: usize| c.c_stab * tmp[d] + c.c_rob * tmp2[d];
        let q_last = mix(last);
        digits.fill(0);
        for ((sv, ph), wr) in s_val
            .chunks_exact(k)
            .zip(phi.chunks_exact(k))
            .zip(w.chunks_exact_mut(k))
        {
            let mut p_row = 0.0;
            for (d, &cd) in digits.iter().enumerate() {
                p_row += slope[d * k + cd] * mix(d);
            }
            for b in 0..k {
                let rate =
                    c.c_phi * ph[b] + sv[b] * (p_row + sl_last[b] * q_last) - c.c_w * wr[b] + c.c_0;
                wr[b] += c.dt * rate;
                w2[b] += wr[b] * wr[b];
            }
            advance(digits, k);
        }
        w2.iter().sum()
    }
}
