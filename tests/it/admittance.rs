//! ARE and data-driven policy iteration, tested alone (no plant).

use adpsim::control::admittance::are::{residual, solve_care};
use adpsim::control::admittance::pi::{policy_iteration, IntervalData, PiError};
use adpsim::control::admittance::AdmittanceDesign;
use nalgebra::DMatrix;

use crate::common;
use common::Rng;

#[test]
fn k_opt_for_the_paper_defaults() {
    let s = AdmittanceDesign::default().optimal_gain().unwrap();
    assert!((s.k[(0, 0)] - (-0.41421)).abs() < 1e-5, "{}", s.k);
    assert!((s.k[(0, 1)] - 0.68296).abs() < 1e-5, "{}", s.k);
    assert!(s.residual < 1e-10);
    // The first entry is 1 − √2 for these values (P11 = C_E(√2 − 1)).
    assert!((s.k[(0, 0)] - (1.0 - 2f64.sqrt())).abs() < 1e-12);
}

#[test]
fn are_residual_is_tiny_for_random_stabilisable_systems() {
    let mut rng = Rng(42);
    let mut solved = 0;
    for trial in 0..200 {
        let n = 2 + trial % 2;
        let m = 1 + (trial / 2) % 2;
        let a = DMatrix::from_fn(n, n, |_, _| rng.uniform(-2.0, 2.0));
        let b = DMatrix::from_fn(n, m, |_, _| rng.uniform(-1.0, 1.0));
        let l = DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
        let q = &l * l.transpose() + DMatrix::identity(n, n) * 0.1;
        let r = DMatrix::identity(m, m) * rng.uniform(0.1, 2.0);
        let s = solve_care(&a, &b, &q, &r)
            .unwrap_or_else(|e| panic!("trial {trial}: {e}\nA = {a}B = {b}"));
        let scale = s.p.amax().max(1.0);
        assert!(
            s.residual < 1e-10 * scale,
            "trial {trial}: residual {}",
            s.residual
        );
        assert!((residual(&a, &b, &q, &r, &s.p) - s.residual).abs() < 1e-12 * scale);
        // Stabilising: A − B K is Hurwitz.
        let cl = &a - &b * &s.k;
        assert!(
            cl.complex_eigenvalues().iter().all(|e| e.re < 0.0),
            "trial {trial}"
        );
        solved += 1;
    }
    assert_eq!(solved, 200);
}

/// Simulate the design model (6)/(8) under an exploring input and build
/// the interval data as the plant episode does (0.01 s intervals, 1 ms samples).
fn design_model_data(explore: bool, duration: f64) -> IntervalData {
    let d = AdmittanceDesign::default();
    let (a, b) = (d.a_e(), d.b_e());
    let h: f64 = 1e-4; // integration step
    let sample: f64 = 1e-3;
    let interval = 0.01;
    let per_sample = (sample / h).round() as usize;
    let per_interval = (interval / sample).round() as usize;
    let mut x = [0.05, 0.3];
    let input = |t: f64, x: &[f64; 2]| {
        // Off-policy: any exciting input. A stabilising feedback plus probes.
        let probe = if explore {
            0.02 * (2.3 * t).sin() + 0.015 * (7.1 * t + 0.3).sin() + 0.01 * (13.0 * t).cos()
        } else {
            0.0
        };
        -0.2 * x[0] + probe
    };
    let f = |t: f64, x: &[f64; 2]| {
        let u = input(t, x);
        [a[(0, 0)] * x[0] + b[(0, 0)] * u, a[(1, 1)] * x[1]]
    };
    let mut data = IntervalData::new(2, 1);
    let mut xs = vec![x[0], x[1]];
    let mut us = vec![input(0.0, &x)];
    let steps = (duration / h).round() as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        // RK4.
        let k1 = f(t, &x);
        let x2 = [x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]];
        let k2 = f(t + 0.5 * h, &x2);
        let x3 = [x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]];
        let k3 = f(t + 0.5 * h, &x3);
        let x4 = [x[0] + h * k3[0], x[1] + h * k3[1]];
        let k4 = f(t + h, &x4);
        for i in 0..2 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if (k + 1) % per_sample == 0 {
            let tn = (k + 1) as f64 * h;
            xs.extend_from_slice(&x);
            us.push(input(tn, &x));
            if us.len() == per_interval + 1 {
                data.push_interval(&xs, &us, sample);
                xs.drain(..xs.len() - 2);
                us.drain(..us.len() - 1);
            }
        }
    }
    data
}

#[test]
fn policy_iteration_on_design_model_data_recovers_k_opt() {
    let d = AdmittanceDesign::default();
    let opt = d.optimal_gain().unwrap();
    let data = design_model_data(true, 6.0);
    assert_eq!(data.intervals(), 600);
    let (rank, need) = data.rank();
    assert_eq!((rank, need), (5, 5));
    let r = policy_iteration(&data, &d.q_e(), &d.r_e(), &DMatrix::zeros(1, 2), 1e-8, 50).unwrap();
    let err = (&r.k - &opt.k).amax();
    eprintln!(
        "learnt K = {} (K_opt = {}), error {err:.2e}, {} iterations",
        r.k, opt.k, r.iterations
    );
    assert!(err < 1e-3, "learnt {} vs opt {}", r.k, opt.k);
    assert!((&r.p - &opt.p).amax() < 1e-3);
    assert!(r.iterations > 1 && r.iterations <= 50);
    assert!(r.residuals.last().unwrap() < &1e-8);
}

#[test]
fn policy_iteration_refuses_rank_deficient_or_short_data() {
    let d = AdmittanceDesign::default();
    // Without the probe the input is a fixed linear feedback of ξ: the
    // columns of I_ξu are combinations of I_ξξ's, and the rank drops.
    let data = design_model_data(false, 6.0);
    let err =
        policy_iteration(&data, &d.q_e(), &d.r_e(), &DMatrix::zeros(1, 2), 1e-8, 50).unwrap_err();
    assert!(
        matches!(err, PiError::RankDeficient { needed: 5, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("rank"));
    let short = design_model_data(true, 0.03);
    let err =
        policy_iteration(&short, &d.q_e(), &d.r_e(), &DMatrix::zeros(1, 2), 1e-8, 50).unwrap_err();
    assert!(
        matches!(
            err,
            PiError::TooLittleData {
                intervals: 3,
                needed: 5
            }
        ),
        "{err}"
    );
}

/// The residual is the ARE's left side, max-abs entry: the scalar
/// `2 a p + q − p² b²/r` at hand-picked `p` (a = b = q = r = 1: 2p + 1 − p²).
#[test]
fn the_are_residual_is_the_equations_left_side() {
    let one = DMatrix::from_element(1, 1, 1.0);
    let at = |p: f64| residual(&one, &one, &one, &one, &DMatrix::from_element(1, 1, p));
    assert_eq!(at(0.0), 1.0);
    assert_eq!(at(1.0), 2.0);
    assert_eq!(at(3.0), 2.0); // |6 + 1 − 9|
    assert!(at(1.0 + 2f64.sqrt()) < 1e-15);
    // A 2 × 2 with one entry off: the max-abs entry, not a norm.
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::from_element(1, 1, 1.0);
    let p = DMatrix::zeros(2, 2);
    assert_eq!(residual(&a, &b, &q, &r, &p), 1.0);
}

/// An input that is a linear function of the state adds no rank: with
/// `u = x_1` the columns `∫ x u` repeat columns of `∫ x xᵀ`, and the data
/// has the three quadratic monomials' rank only, short of the five that
/// (13) needs.
#[test]
fn an_input_fed_back_from_the_state_adds_no_rank() {
    let mut data = IntervalData::new(2, 1);
    let h = 0.01;
    for k in 0..20 {
        let mut xs = Vec::new();
        let mut us = Vec::new();
        for s in 0..=10 {
            let t = (k * 10 + s) as f64 * h;
            let x = [t.sin(), (2.0 * t).cos()];
            xs.extend_from_slice(&x);
            us.push(x[0]);
        }
        data.push_interval(&xs, &us, h);
    }
    assert_eq!(data.rank(), (3, 5));
}
