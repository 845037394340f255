//! Continuous-time algebraic Riccati equation (paper eq. 11) for small
//! systems, by Kleinman's Newton iteration with Lyapunov solves.
//!
//! `P A + Aᵀ P + Q − P B R⁻¹ Bᵀ P = 0`,   `K = R⁻¹ Bᵀ P`,   `u = −K x`.

use nalgebra::DMatrix;

/// Errors of the ARE and Lyapunov solvers.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum AreError {
    /// Matrix sizes do not fit together.
    #[error("ARE: matrix sizes do not match ({what})")]
    Shape {
        /// Which sizes disagree.
        what: String,
    },
    /// A Lyapunov equation has no unique solution (e.g. a singular operator).
    #[error("ARE: the Lyapunov equation at iteration {iteration} is singular (is the system stabilisable?)")]
    SingularLyapunov {
        /// The Newton iteration, from 0.
        iteration: usize,
    },
    /// No stabilising initial gain could be built.
    #[error("ARE: could not find a stabilising initial gain ({reason})")]
    NotStabilisable {
        /// Why not.
        reason: String,
    },
    /// Newton did not converge.
    #[error("ARE: Kleinman iteration did not converge in {iterations} iterations (residual {residual:.3e})")]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// The ARE residual at the end.
        residual: f64,
    },
}

/// Solution of the ARE.
#[derive(Debug, Clone, PartialEq)]
pub struct AreSolution {
    /// The stabilising solution `P = Pᵀ ≥ 0`, n × n.
    pub p: DMatrix<f64>,
    /// The optimal gain `K = R⁻¹ Bᵀ P`, m × n.
    pub k: DMatrix<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// `‖P A + Aᵀ P + Q − P B R⁻¹ Bᵀ P‖_max` at the answer.
    pub residual: f64,
}

/// Solve `Aᵀ X + X A + Q = 0` for X (n × n) by the Kronecker form
/// `(I ⊗ Aᵀ + Aᵀ ⊗ I) vec X = −vec Q`. Fine for the n ≤ 10 used here.
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let op = eye.kronecker(&at) + at.kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, q.as_slice());
    let x = op.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    Some((&x + x.transpose()) * 0.5)
}

/// The ARE residual `P A + Aᵀ P + Q − P B R⁻¹ Bᵀ P` (max-abs entry).
pub fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let rinv = r
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(r.nrows(), r.ncols(), f64::NAN));
    let res = p * a + a.transpose() * p + q - p * b * rinv * b.transpose() * p;
    res.amax()
}

fn is_hurwitz(a: &DMatrix<f64>) -> bool {
    a.complex_eigenvalues().iter().all(|e| e.re < 0.0)
}

/// A stabilising gain for (A, B) (Bass's method): with `β > ‖A‖`, solve
/// `(A + βI) W + W (A + βI)ᵀ = 2 B Bᵀ`; then `K = Bᵀ W⁻¹` places the
/// closed loop's eigenvalues left of `−β`. Needs (A, B) controllable.
fn stabilising_gain(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, AreError> {
    let n = a.nrows();
    if is_hurwitz(a) {
        return Ok(DMatrix::zeros(b.ncols(), n));
    }
    let beta = a.norm() + 1.0;
    let shifted = a + DMatrix::<f64>::identity(n, n) * beta;
    // Lyapunov form: (−shiftedᵀ)ᵀ W + W (−shiftedᵀ) + 2BBᵀ = 0.
    let w = lyapunov(&(-shifted.transpose()), &(b * b.transpose() * 2.0)).ok_or_else(|| {
        AreError::NotStabilisable {
            reason: "singular Lyapunov operator".into(),
        }
    })?;
    let winv = w.try_inverse().ok_or_else(|| AreError::NotStabilisable {
        reason: "(A, B) is not controllable".into(),
    })?;
    let k = b.transpose() * winv;
    if !is_hurwitz(&(a - b * &k)) {
        return Err(AreError::NotStabilisable {
            reason: "Bass gain is not stabilising".into(),
        });
    }
    Ok(k)
}

/// Solve the ARE for `(A, B, Q, R)`: A n×n, B n×m, Q n×n (≥ 0), R m×m (> 0).
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<AreSolution, AreError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(AreError::Shape {
            what: format!(
                "A {:?}, B {:?}, Q {:?}, R {:?}",
                a.shape(),
                b.shape(),
                q.shape(),
                r.shape()
            ),
        });
    }
    let rinv = r.clone().try_inverse().ok_or_else(|| AreError::Shape {
        what: "R is singular".into(),
    })?;
    let mut k = stabilising_gain(a, b)?;
    let mut p_prev: Option<DMatrix<f64>> = None;
    let mut prev_change = f64::INFINITY;
    const MAX: usize = 200;
    for it in 1..=MAX {
        let ak = a - b * &k;
        let qk = q + k.transpose() * r * &k;
        let p = lyapunov(&ak, &qk).ok_or(AreError::SingularLyapunov { iteration: it })?;
        k = &rinv * b.transpose() * &p;
        // Newton converges quadratically, then stalls at round-off: stop at
        // a tiny change, or when the change stops shrinking once small.
        let scale = p.amax().max(1.0);
        let change = p_prev
            .as_ref()
            .map(|pp| (&p - pp).amax())
            .unwrap_or(f64::INFINITY);
        let done = change <= 1e-14 * scale || (change >= prev_change && change < 1e-9 * scale);
        prev_change = change;
        if done {
            let res = residual(a, b, q, r, &p);
            return Ok(AreSolution {
                p,
                k,
                iterations: it,
                residual: res,
            });
        }
        p_prev = Some(p);
    }
    let p = p_prev.unwrap_or_else(|| DMatrix::zeros(n, n));
    Err(AreError::NoConvergence {
        iterations: MAX,
        residual: residual(a, b, q, r, &p),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_are_matches_closed_form() {
        // ẋ = a x + b u, cost q x² + r u²: p = r (a + sqrt(a² + b² q / r)) / b².
        for &(a, b, q, r) in &[
            (1.0, 1.0, 1.0, 1.0),
            (-2.0, 0.5, 3.0, 0.1),
            (0.3, -2.0, 1.0, 5.0),
        ] {
            let s = solve_care(
                &DMatrix::from_element(1, 1, a),
                &DMatrix::from_element(1, 1, b),
                &DMatrix::from_element(1, 1, q),
                &DMatrix::from_element(1, 1, r),
            )
            .unwrap();
            let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            assert!(
                (s.p[(0, 0)] - p).abs() < 1e-10 * p.max(1.0),
                "{a} {b}: {} vs {p}",
                s.p[(0, 0)]
            );
        }
    }

    #[test]
    fn lyapunov_solves_its_equation() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
        let q = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let x = lyapunov(&a, &q).unwrap();
        assert!((a.transpose() * &x + &x * &a + &q).amax() < 1e-12);
    }
}
