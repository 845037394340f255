//! Data-driven off-policy policy iteration (Jiang & Jiang 2012), paper
//! eq. (12)–(14): learns the LQ gain of `ξ̇ = A ξ + B u` from measured
//! `ξ, u` alone, without `A` or `B`.

use nalgebra::{DMatrix, DVector};

/// Interval data of eq. (12), built from samples by the trapezoid rule.
///
/// Sizes: `d` intervals, state size `n`, input size `m`.
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalData {
    /// State size n.
    pub n: usize,
    /// Input size m.
    pub m: usize,
    /// `δ_ξξ`: rows `ξ̄(t_{k+1}) − ξ̄(t_k)`, d × n(n+1)/2.
    pub delta_xx: Vec<f64>,
    /// `I_ξξ`: rows `∫ ξ ⊗ ξ dt`, d × n².
    pub i_xx: Vec<f64>,
    /// `I_ξu`: rows `∫ ξ ⊗ u dt`, d × nm.
    pub i_xu: Vec<f64>,
}

/// `ξ̄ = [ξ1², ξ1ξ2, …, ξ1ξn, ξ2², …, ξn²]` (n(n+1)/2).
fn quad_basis(x: &[f64], out: &mut Vec<f64>) {
    for i in 0..x.len() {
        for j in i..x.len() {
            out.push(x[i] * x[j]);
        }
    }
}

impl IntervalData {
    /// Empty data for state size `n`, input size `m`.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            n,
            m,
            delta_xx: Vec::new(),
            i_xx: Vec::new(),
            i_xu: Vec::new(),
        }
    }

    /// Number of intervals `d`.
    pub fn intervals(&self) -> usize {
        self.i_xx.len() / (self.n * self.n).max(1)
    }

    /// Add one interval from `k + 1` samples at step `h` (s): `xs` is
    /// `(k + 1) × n` row-major, `us` is `(k + 1) × m`. Integrals by the
    /// trapezoid rule over the samples.
    pub fn push_interval(&mut self, xs: &[f64], us: &[f64], h: f64) {
        let (n, m) = (self.n, self.m);
        let samples = xs.len() / n;
        debug_assert!(samples >= 2 && us.len() == samples * m);
        let first = &xs[..n];
        let last = &xs[(samples - 1) * n..];
        let mut a = Vec::new();
        let mut b = Vec::new();
        quad_basis(first, &mut a);
        quad_basis(last, &mut b);
        self.delta_xx.extend(b.iter().zip(&a).map(|(b, a)| b - a));
        let mut ixx = vec![0.0; n * n];
        let mut ixu = vec![0.0; n * m];
        for s in 0..samples {
            let w = if s == 0 || s == samples - 1 {
                0.5 * h
            } else {
                h
            };
            let x = &xs[s * n..(s + 1) * n];
            let u = &us[s * m..(s + 1) * m];
            for i in 0..n {
                for j in 0..n {
                    ixx[i * n + j] += w * x[i] * x[j];
                }
                for j in 0..m {
                    ixu[i * m + j] += w * x[i] * u[j];
                }
            }
        }
        self.i_xx.extend(ixx);
        self.i_xu.extend(ixu);
    }

    /// `rank [I_ξξ, I_ξu]` (singular values above a relative 1e-9) and the
    /// rank eq. (13) requires, `n(n+1)/2 + nm`.
    pub fn rank(&self) -> (usize, usize) {
        let (n, m) = (self.n, self.m);
        let d = self.intervals();
        let need = n * (n + 1) / 2 + n * m;
        if d == 0 {
            return (0, need);
        }
        let mut mat = DMatrix::zeros(d, n * n + n * m);
        for r in 0..d {
            for c in 0..n * n {
                mat[(r, c)] = self.i_xx[r * n * n + c];
            }
            for c in 0..n * m {
                mat[(r, n * n + c)] = self.i_xu[r * n * m + c];
            }
        }
        let sv = mat.singular_values();
        let top = sv.iter().cloned().fold(0.0, f64::max);
        let rank = sv.iter().filter(|&&s| s > 1e-9 * top && s > 0.0).count();
        (rank, need)
    }
}

/// Errors of the policy iteration.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum PiError {
    /// Fewer intervals than unknowns.
    #[error("policy iteration: {intervals} data intervals, but at least {needed} are needed (probe longer or sample more often)")]
    TooLittleData {
        /// Intervals given.
        intervals: usize,
        /// Unknowns to solve for.
        needed: usize,
    },
    /// The rank condition (13) fails.
    #[error("policy iteration: rank condition (13) fails: rank [I_xx, I_xu] = {rank}, needs {needed} (the probing signal does not excite the system enough)")]
    RankDeficient {
        /// The rank of `[I_ξξ, I_ξF]`.
        rank: usize,
        /// The rank needed, `n(n+1)/2 + nm`.
        needed: usize,
    },
    /// The least-squares system is singular at some iteration.
    #[error("policy iteration: least-squares system singular at iteration {iteration}")]
    Singular {
        /// The iteration, from 0.
        iteration: usize,
    },
    /// No convergence within the iteration limit.
    #[error("policy iteration did not converge in {iterations} iterations (last change {last_change:.3e})")]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// `‖p̂^(k) − p̂^(k−1)‖` at the end.
        last_change: f64,
    },
    /// A non-finite number appeared.
    #[error("policy iteration produced a non-finite gain at iteration {iteration}")]
    NotFinite {
        /// The iteration, from 0.
        iteration: usize,
    },
}

/// Result of [`policy_iteration`].
#[derive(Debug, Clone, PartialEq)]
pub struct PiResult {
    /// Learnt gain `K` (m × n), policy `u = −K ξ`.
    pub k: DMatrix<f64>,
    /// Learnt `P` (n × n, symmetric).
    pub p: DMatrix<f64>,
    /// Iterations taken.
    pub iterations: usize,
    /// `‖p̂^(k) − p̂^(k−1)‖` after each iteration.
    pub residuals: Vec<f64>,
    /// `rank [I_ξξ, I_ξu]` of the data.
    pub rank: usize,
    /// Intervals used `d`.
    pub intervals: usize,
}

/// Iterate eq. (14) from `k0` (m × n, stabilising) until
/// `‖p̂^(k) − p̂^(k−1)‖ < eps` or `max_iter` iterations.
///
/// In: interval data, cost weights `Q` (n × n) and `R` (m × m). Out: `K`,
/// `P`, the iteration count and the residual history; rank-deficient or
/// too little data is an error.
pub fn policy_iteration(
    data: &IntervalData,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    k0: &DMatrix<f64>,
    eps: f64,
    max_iter: usize,
) -> Result<PiResult, PiError> {
    let (n, m) = (data.n, data.m);
    let d = data.intervals();
    let np = n * (n + 1) / 2;
    let unknowns = np + n * m;
    if d < unknowns {
        return Err(PiError::TooLittleData {
            intervals: d,
            needed: unknowns,
        });
    }
    let (rank, needed) = data.rank();
    if rank < needed {
        return Err(PiError::RankDeficient { rank, needed });
    }
    let i_xx = DMatrix::from_row_slice(d, n * n, &data.i_xx);
    let i_xu = DMatrix::from_row_slice(d, n * m, &data.i_xu);
    let delta = DMatrix::from_row_slice(d, np, &data.delta_xx);
    let eye_n = DMatrix::<f64>::identity(n, n);
    let ixu_term = &i_xu * eye_n.kronecker(r) * -2.0;
    let mut k = k0.clone();
    let mut p_hat_prev: Option<DVector<f64>> = None;
    let mut residuals = Vec::new();
    let mut p = DMatrix::zeros(n, n);
    for it in 1..=max_iter {
        let qk = q + k.transpose() * r * &k;
        let mut theta = DMatrix::zeros(d, unknowns);
        theta.columns_mut(0, np).copy_from(&delta);
        let kt_r = k.transpose() * r; // n × m
        let right = &i_xx * eye_n.kronecker(&kt_r) * -2.0 + &ixu_term;
        theta.columns_mut(np, n * m).copy_from(&right);
        let vec_q = DVector::from_column_slice(qk.as_slice());
        let xi = -(&i_xx * vec_q);
        let normal = theta.transpose() * &theta;
        let sol = normal
            .cholesky()
            .map(|c| c.solve(&(theta.transpose() * &xi)))
            .ok_or(PiError::Singular { iteration: it })?;
        if sol.iter().any(|v| !v.is_finite()) {
            return Err(PiError::NotFinite { iteration: it });
        }
        let p_hat = sol.rows(0, np).into_owned();
        // vec(K) is column-major m × n.
        k = DMatrix::from_column_slice(m, n, sol.rows(np, n * m).as_slice());
        // Unpack p̂ = [p11, 2p12, …, 2p1n, p22, …].
        let mut idx = 0;
        for i in 0..n {
            for j in i..n {
                let v = if i == j { p_hat[idx] } else { p_hat[idx] / 2.0 };
                p[(i, j)] = v;
                p[(j, i)] = v;
                idx += 1;
            }
        }
        let change = p_hat_prev
            .as_ref()
            .map(|pp| (&p_hat - pp).norm())
            .unwrap_or(f64::INFINITY);
        residuals.push(change);
        if change < eps {
            return Ok(PiResult {
                k,
                p,
                iterations: it,
                residuals,
                rank,
                intervals: d,
            });
        }
        p_hat_prev = Some(p_hat);
    }
    Err(PiError::NoConvergence {
        iterations: max_iter,
        last_change: residuals.last().copied().unwrap_or(f64::INFINITY),
    })
}
