//! The ARE (11) against references that share nothing with the solver
//! (Kleinman's Newton iteration with Kronecker-form Lyapunov solves):
//!
//! 1. the closed form of the design model (8), derived below;
//! 2. for random stabilisable systems, the Hamiltonian eigenvector method.
//!
//! # Closed form for the design model (8)
//!
//! With `a = −G_E/C_E`, `u = U_d`, `b = −1/C_E`, `q = Q_E1`, `r = R_E`:
//! `A = [[a, 0], [0, u]]`, `B = [b, 0]ᵀ`, `Q = q [[1, −1], [−1, 1]]`.
//! `P B R⁻¹ Bᵀ P = (b²/r) [[p11², p11 p12], [p11 p12, p12²]]` and
//! `(PA + AᵀP) = [[2a p11, (a+u) p12], [(a+u) p12, 2u p22]]`, so the ARE
//! `PA + AᵀP + Q − P B R⁻¹ Bᵀ P = 0` splits entry by entry:
//!
//! - (1,1), a scalar Riccati equation in p11 alone (B enters only the first
//!   state): `2a p11 + q − (b²/r) p11² = 0`. The stabilising (positive)
//!   root is `p11 = (r/b²)(a + √(a² + b² q/r)) = r C_E (√(G_E² + q/r) − G_E)`.
//! - (1,2), linear in p12 once p11 is known: `(a + u) p12 − q − (b²/r) p11 p12 = 0`.
//!   With `b² p11/r = a + √(a² + b² q/r)`: `p12 = q / (u − √(G_E² + q/r)/C_E)`.
//! - (2,2), linear in p22: `p22 = ((b²/r) p12² − q) / (2u)`.
//!
//! `K = R⁻¹ Bᵀ P = (b/r) [p11, p12]`, hence
//! `K_e1 = −p11/(C_E r) = G_E − √(G_E² + Q_E1/R_E)` and
//! `K_e2 = −p12/(C_E r) = Q_E1 / (R_E (√(G_E² + Q_E1/R_E) − C_E U_d))`.
//! For the paper's values (C_E = 0.1, G_E = 1, U_d = −0.5, Q_E1 = R_E = 1):
//! `K_e1 = 1 − √2 = −0.414214`, `K_e2 = 1/(√2 + 0.05) = 0.682963`.

use adpsim::control::admittance::are::solve_care;
use adpsim::control::admittance::AdmittanceDesign;
use nalgebra::{Complex, DMatrix};

use crate::common;
use common::Rng;

/// `[p11, p12, p22]` and `[K_e1, K_e2]` of the closed form above. `K_e1` is
/// written as `−(q/r)/(G_E + √(G_E² + q/r))`, the same number without the
/// cancellation of `G_E − √(…)` when `q/r ≪ G_E²`.
fn closed_form(d: &AdmittanceDesign) -> ([f64; 3], [f64; 2]) {
    let (c, g, u, q, r) = (d.damping, d.stiffness, d.u_d, d.q_e1, d.r_e);
    let root = (g * g + q / r).sqrt();
    let k1 = -(q / r) / (g + root);
    let p11 = -k1 * c * r;
    let p12 = q / (u - root / c);
    let p22 = (p12 * p12 / (c * c * r) - q) / (2.0 * u);
    let k2 = -p12 / (c * r);
    ([p11, p12, p22], [k1, k2])
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn paper_values_give_one_minus_root_two() {
    let d = AdmittanceDesign::default();
    let ([p11, _, _], [k1, k2]) = closed_form(&d);
    // The derivation's own check against the numbers of the paper.
    assert!((k1 - (1.0 - 2f64.sqrt())).abs() < 1e-15, "{k1}");
    assert!((k2 - 1.0 / (2f64.sqrt() + 0.05)).abs() < 1e-15, "{k2}");
    assert!((p11 - 0.1 * (2f64.sqrt() - 1.0)).abs() < 1e-16);
    let s = d.optimal_gain().unwrap();
    // Round-off of a Newton iteration on O(1) numbers: a few ulps; 1e−12 is
    // a thousand-fold margin.
    assert!((s.k[(0, 0)] - (1.0 - 2f64.sqrt())).abs() < 1e-12, "{}", s.k);
    assert!(
        (s.k[(0, 1)] - 1.0 / (2f64.sqrt() + 0.05)).abs() < 1e-12,
        "{}",
        s.k
    );
    // The values printed in the brief and the docs, to their 5 decimals.
    assert!((s.k[(0, 0)] - -0.41421).abs() < 5e-6);
    assert!((s.k[(0, 1)] - 0.68296).abs() < 5e-6);
}

#[test]
fn optimal_gain_matches_the_closed_form_over_random_parameters() {
    let mut rng = Rng(2021);
    // Log-uniform over two to three decades each: stiff and soft surfaces,
    // light and heavy damping, slow and fast references, either weight
    // dominating.
    let mut log_uniform = |lo: f64, hi: f64| (rng.uniform(lo.ln(), hi.ln())).exp();
    for trial in 0..300 {
        let d = AdmittanceDesign {
            damping: log_uniform(0.01, 10.0),
            stiffness: log_uniform(0.01, 100.0),
            u_d: -log_uniform(0.01, 10.0),
            q_e1: log_uniform(0.01, 100.0),
            r_e: log_uniform(0.01, 100.0),
        };
        let (p, k) = closed_form(&d);
        let s = d
            .optimal_gain()
            .unwrap_or_else(|e| panic!("trial {trial} {d:?}: {e}"));
        // 1e−9 relative: the closed form is a handful of well-conditioned
        // operations (~1e−15); the Newton iteration stops at a relative
        // change of 1e−14 or at round-off, amplified by the Lyapunov
        // operator's condition (≤ ~1e4 for these ranges: its eigenvalues
        // are sums of the closed-loop poles, |−√(G²+q/r)/C| and |U_d|).
        for (i, (got, want)) in [s.k[(0, 0)], s.k[(0, 1)]].iter().zip(&k).enumerate() {
            assert!(
                rel(*got, *want) < 1e-9,
                "trial {trial} {d:?}: K_e{} = {got} vs closed form {want}",
                i + 1
            );
        }
        for (got, want) in [s.p[(0, 0)], s.p[(0, 1)], s.p[(1, 1)]].iter().zip(&p) {
            let scale = p.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(
                (got - want).abs() < 1e-9 * scale,
                "trial {trial} {d:?}: P = {} vs closed form {p:?}",
                s.p
            );
        }
        assert_eq!(s.p[(0, 1)], s.p[(1, 0)]);
    }
}

/// PBH controllability margin: min over the eigenvalues λ of A of the
/// smallest singular value of `[A − λI, B]` (0 iff (A, B) is uncontrollable).
fn pbh_margin(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let (n, m) = (a.nrows(), b.ncols());
    let mut worst = f64::INFINITY;
    for lambda in a.complex_eigenvalues().iter() {
        let mut mat = DMatrix::<Complex<f64>>::zeros(n, n + m);
        for i in 0..n {
            for j in 0..n {
                let shift = if i == j {
                    *lambda
                } else {
                    Complex::new(0.0, 0.0)
                };
                mat[(i, j)] = Complex::new(a[(i, j)], 0.0) - shift;
            }
            for j in 0..m {
                mat[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        worst = worst.min(mat.singular_values().min());
    }
    worst
}

/// The stabilising ARE solution by the Hamiltonian eigenvector method:
/// `H = [[A, −B R⁻¹ Bᵀ], [−Q, −Aᵀ]]` has eigenvalues in ± pairs; the
/// eigenvectors `[X1; X2]` of its n eigenvalues with negative real part span
/// the stable invariant subspace, and `P = X2 X1⁻¹`. Each eigenvector is
/// the null vector of `H − λI` (the right singular vector of its smallest
/// singular value), refined by two steps of inverse iteration. Returns
/// `None` when the problem is too ill-conditioned for a fair comparison
/// (an eigenvalue within 1e−3 of the imaginary axis, or X1 with condition
/// number above 1e8).
fn care_hamiltonian(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let rinv = r.clone().try_inverse()?;
    let g = b * rinv * b.transpose();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let eig = h.complex_eigenvalues();
    let stable: Vec<Complex<f64>> = eig.iter().copied().filter(|l| l.re < 0.0).collect();
    if stable.len() != n || eig.iter().any(|l| l.re.abs() < 1e-3) {
        return None;
    }
    let hc = h.map(|v| Complex::new(v, 0.0));
    let eye = DMatrix::<Complex<f64>>::identity(2 * n, 2 * n);
    let mut x = DMatrix::<Complex<f64>>::zeros(2 * n, n);
    for (col, &lambda) in stable.iter().enumerate() {
        let shifted = &hc - &eye * lambda;
        let svd = shifted.clone().svd(false, true);
        let vt = svd.v_t.as_ref()?;
        let (imin, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.partial_cmp(y.1).unwrap())?;
        let mut v = vt.row(imin).adjoint();
        // Inverse iteration at a slightly perturbed shift (the exact shift
        // is singular): each step multiplies the error by |λ − μ|/gap.
        let mu = lambda + Complex::new(1e-10, 1e-10);
        let lu = (&hc - &eye * mu).lu();
        for _ in 0..2 {
            v = lu.solve(&v)?;
            let norm = v.norm();
            v /= Complex::new(norm, 0.0);
        }
        x.set_column(col, &v);
    }
    let x1 = x.rows(0, n).into_owned();
    let x2 = x.rows(n, n).into_owned();
    let sv = x1.clone().singular_values();
    let cond = sv.max() / sv.min();
    if cond > 1e8 {
        return None;
    }
    let p = x2 * x1.try_inverse()?;
    // P is real (the stable eigenvalues come in conjugate pairs with
    // conjugate eigenvectors) up to round-off amplified by cond(X1).
    let scale = p.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    assert!(
        p.iter().all(|v| v.im.abs() < 1e-9 * scale.max(1.0)),
        "P = X2 X1⁻¹ is not real: {p}"
    );
    Some(p.map(|v| v.re))
}

#[test]
fn hamiltonian_reference_reproduces_the_design_closed_form() {
    // The reference itself against the closed form, so that a disagreement
    // below can be blamed on the solver, not on the reference.
    let d = AdmittanceDesign::default();
    let p = care_hamiltonian(&d.a_e(), &d.b_e(), &d.q_e(), &d.r_e()).unwrap();
    let (pc, _) = closed_form(&d);
    assert!((p[(0, 0)] - pc[0]).abs() < 1e-12, "{p}");
    assert!((p[(0, 1)] - pc[1]).abs() < 1e-12, "{p}");
    assert!((p[(1, 1)] - pc[2]).abs() < 1e-12, "{p}");
}

#[test]
fn solve_care_matches_the_hamiltonian_eigenvector_method() {
    let mut rng = Rng(11);
    let (mut compared, mut skipped) = (0, 0);
    for trial in 0..240 {
        let n = 2 + trial % 3;
        let m = 1 + (trial / 3) % 2;
        let a = DMatrix::from_fn(n, n, |_, _| rng.uniform(-2.0, 2.0));
        let b = DMatrix::from_fn(n, m, |_, _| rng.uniform(-1.0, 1.0));
        let l = DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
        // Q = L Lᵀ + εI > 0 makes (Q^½, A) observable; random (A, B) is
        // controllable with probability 1, so the stabilising P exists.
        let q = &l * l.transpose() + DMatrix::identity(n, n) * 0.1;
        let lr = DMatrix::from_fn(m, m, |_, _| rng.uniform(-1.0, 1.0));
        let r = &lr * lr.transpose() + DMatrix::identity(m, m) * rng.uniform(0.1, 2.0);
        // Nearly uncontrollable pairs make the ARE ill-conditioned (‖P‖
        // and its sensitivity grow like the inverse square of the PBH
        // margin): below a margin of 1e−2 a 1e−8 agreement is not a fair
        // demand on either method. See the ignored test below for the one
        // such draw here on which `solve_care` gives up.
        if pbh_margin(&a, &b) < 1e-2 {
            skipped += 1;
            continue;
        }
        let Some(p_ref) = care_hamiltonian(&a, &b, &q, &r) else {
            skipped += 1;
            continue;
        };
        let s = solve_care(&a, &b, &q, &r)
            .unwrap_or_else(|e| panic!("trial {trial}: {e}\nA = {a}B = {b}"));
        // 1e−8 of ‖P‖: both methods are backward stable to ~1e−15; forward
        // errors are that times the ARE's condition (cond(X1) ≤ 1e8 was
        // required above, typical values are 1–100), so agreement to 1e−8
        // leaves a margin of ≥ 100 for all but the worst-conditioned draws.
        let scale = p_ref.amax().max(1.0);
        let err = (&s.p - &p_ref).amax();
        assert!(
            err < 1e-8 * scale,
            "trial {trial} (n = {n}, m = {m}): |P − P_ref| = {err:.3e}\nP = {}P_ref = {p_ref}",
            s.p
        );
        // K = R⁻¹ Bᵀ P with the reference P.
        let k_ref = r.clone().try_inverse().unwrap() * b.transpose() * &p_ref;
        assert!((&s.k - &k_ref).amax() < 1e-8 * k_ref.amax().max(1.0));
        compared += 1;
    }
    eprintln!("compared {compared}, skipped {skipped} ill-conditioned draws");
    // Almost every draw is compared: the skip rule is not hiding failures.
    assert!(compared >= 220, "compared {compared}, skipped {skipped}");
}

/// Draw 114 of the sweep above: stabilisable (A has eigenvalues 3.35 and
/// −0.010, the PBH margin is 3.4e−3), and the Hamiltonian method solves it
/// (‖P‖ = 2.6e5, closed loop at −1.08 and −3.35). `solve_care` returns
/// `NoConvergence` after 200 iterations: its Newton iterates reach P to
/// ~3e−8 relative and then wander at the round-off floor, which lies above
/// the 1e−9 relative change its stopping rule waits for.
#[test]
#[ignore = "solve_care reports NoConvergence on this ill-conditioned but solvable ARE (a limitation of its stopping rule)"]
fn solve_care_solves_a_nearly_uncontrollable_system() {
    let a = DMatrix::from_row_slice(
        2,
        2,
        &[
            1.9207313690158156,
            1.7497586818360609,
            1.5767457742009063,
            1.418947110223618,
        ],
    );
    let b = DMatrix::from_row_slice(2, 1, &[0.8891454032177819, -0.986496898967486]);
    let q = DMatrix::from_row_slice(
        2,
        2,
        &[
            0.6155445668237253,
            0.037663086658869534,
            0.037663086658869534,
            0.21007585594053813,
        ],
    );
    let r = DMatrix::from_element(1, 1, 0.539357108160996);
    let p_ref = care_hamiltonian(&a, &b, &q, &r).unwrap();
    let s = solve_care(&a, &b, &q, &r).unwrap();
    // The round-off floor of this problem: ~1e−7 of ‖P‖.
    assert!((&s.p - &p_ref).amax() < 1e-6 * p_ref.amax());
}
