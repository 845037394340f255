//! Small dense linear algebra without allocation.

use nalgebra::DMatrix;

/// `$f(n, args…)` (or `recv => m` for `recv.m(n, args…)`) with `n` a literal for the common joint counts (1–3, 6,
/// 7), else `n` itself: an `#[inline(always)]` `$f` is then compiled once
/// per count, its loops over the joints unrolled. The arithmetic is the same
/// in every copy.
macro_rules! per_dof {
    // `recv.m(n, args…)`: the same for a method.
    ($n:expr, $recv:expr => $m:ident, $($arg:expr),* $(,)?) => {
        match $n {
            1 => $recv.$m(1, $($arg),*),
            2 => $recv.$m(2, $($arg),*),
            3 => $recv.$m(3, $($arg),*),
            6 => $recv.$m(6, $($arg),*),
            7 => $recv.$m(7, $($arg),*),
            n => $recv.$m(n, $($arg),*),
        }
    };
    ($n:expr, $f:path, $($arg:expr),* $(,)?) => {
        match $n {
            1 => $f(1, $($arg),*),
            2 => $f(2, $($arg),*),
            3 => $f(3, $($arg),*),
            6 => $f(6, $($arg),*),
            7 => $f(7, $($arg),*),
            n => $f(n, $($arg),*),
        }
    };
}
pub(crate) use per_dof;

/// Solve `A x = b` for symmetric positive-definite `A` (n × n) by an
/// in-place Cholesky factorisation; `a` is overwritten by its factor and
/// `b` (n) by the solution. Returns `false` (and leaves garbage) if `A` is
/// not positive definite.
pub fn solve_spd_in_place(a: &mut DMatrix<f64>, b: &mut [f64]) -> bool {
    if !cholesky_in_place(a) {
        return false;
    }
    cholesky_solve(a, b);
    true
}

/// Overwrite the lower triangle of the SPD matrix `a` (n × n) with its
/// Cholesky factor `L` (`A = L Lᵀ`). Returns `false` if `a` is not
/// positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    per_dof!(a.nrows(), cholesky_in_place_n, a)
}

#[inline(always)]
fn cholesky_in_place_n(n: usize, a: &mut DMatrix<f64>) -> bool {
    debug_assert_eq!((a.nrows(), a.ncols()), (n, n));
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solve `L Lᵀ x = b` in place, `l` from [`cholesky_in_place`], `b` (n).
pub fn cholesky_solve(a: &DMatrix<f64>, b: &mut [f64]) {
    per_dof!(a.nrows(), cholesky_solve_n, a, b)
}

#[inline(always)]
fn cholesky_solve_n(n: usize, a: &DMatrix<f64>, b: &mut [f64]) {
    debug_assert_eq!((a.nrows(), b.len()), (n, n));
    // Forward: L y = b.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(i, k)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    // Backward: Lᵀ x = y.
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_system_and_rejects_indefinite() {
        let a0 = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let x_true = [0.3, -1.2, 2.5];
        let b0 = &a0 * nalgebra::DVector::from_row_slice(&x_true);
        let mut a = a0.clone();
        let mut b: Vec<f64> = b0.iter().copied().collect();
        assert!(solve_spd_in_place(&mut a, &mut b));
        for (x, t) in b.iter().zip(x_true) {
            assert!((x - t).abs() < 1e-12);
        }
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!solve_spd_in_place(&mut bad, &mut [1.0, 1.0]));
    }
}
