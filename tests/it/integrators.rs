//! The analytic plant's integrators have the order they claim, measured by
//! step halving on the paper's two-link arm in free space (no surface).
//!
//! The torque is held constant over each control period (zero-order hold),
//! so within a period the right-hand side is smooth and the Runge–Kutta
//! error expansion holds; the kinks at period boundaries are the same for
//! every run with the same control period. Halving the step is therefore
//! done with `substeps` inside one control period (2, 4, 8, 16), never by
//! changing the control period (that would change the held torque, i.e.
//! the problem being solved). The reference is RK4 with 256 substeps.
//!
//! For a method of order p the global error after a fixed time is
//! `e(h) = c h^p (1 + O(h))`, so `e(h)/e(h/2) = 2^p (1 + O(h))`: 8 for
//! Bogacki–Shampine (`ode3`), 16 for classical RK4.

use adpsim::control::{Controller, SinusoidTorque};
use adpsim::model::Model;
use adpsim::plant::{AnalyticConfig, AnalyticPlant, Integrator, Plant, PlantConfig};
use adpsim::scenario::Scenario;
use std::sync::Arc;

/// Final time, s.
const T: f64 = 0.5;
/// Control period, s; the compared substeps 2, 4, 8, 16 give steps of
/// 25, 12.5, 6.25 and 3.125 ms. The fastest time scales here are the torque's
/// 2.1 Hz component (ω ≈ 13 1/s) and joint rates of 1–3 rad/s, so h·ω ≤ 0.33
/// at the coarsest step and the O(h) correction to the ratio is a few per
/// cent, shrinking with h. The smallest error compared (RK4 at 3.125 ms,
/// ~1e−11 rad) is three orders above the round-off of ≤ 160 steps on O(1)
/// states (~1e−14, measured below as the reference's self-difference), so
/// round-off moves no ratio by more than ~0.2 %.
const HC: f64 = 0.05;

fn model() -> Arc<Model> {
    adpsim::setup::load_model(&Scenario::default()).unwrap()
}

/// `[q; q̇]` at `T` from `q0`, `qd0` under the held torque profile `torque`.
fn integrate(
    model: &Arc<Model>,
    qd0: [f64; 2],
    torque: &mut dyn Controller,
    integrator: Integrator,
    substeps: usize,
) -> [f64; 4] {
    let s = Scenario::default();
    let cfg = PlantConfig {
        control_period: HC,
        // The demo profile peaks at 4 N·m on joint 0: far below any clamp.
        torque_limit: vec![1e3; 2],
        surface: None,
        q0: s.robot.q0.clone().unwrap(),
        qd0: qd0.to_vec(),
        joint_friction: Vec::new(),
        link_collisions: false,
    };
    let mut plant = AnalyticPlant::new(
        model.clone(),
        cfg,
        AnalyticConfig {
            integrator,
            substeps: Some(substeps),
        },
    )
    .unwrap();
    let steps = (T / HC).round() as usize;
    let mut tau = [0.0; 2];
    for _ in 0..steps {
        torque.compute(plant.observation(), &mut tau);
        plant.step(&tau).unwrap();
    }
    let o = plant.observation();
    assert!((o.t - T).abs() < 1e-12);
    [o.q[0], o.q[1], o.qd[0], o.qd[1]]
}

fn max_diff(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The torque profile: the demo sinusoids held per period, or none.
fn profile(held: bool) -> SinusoidTorque {
    if held {
        SinusoidTorque::demo(2)
    } else {
        SinusoidTorque { terms: Vec::new() }
    }
}

/// Errors at substeps 2, 4, 8, 16 against the RK4 × 256 reference, and the
/// ratios of consecutive errors, from `q0` of the paper and `qd0`.
fn ratios(integrator: Integrator, qd0: [f64; 2], held: bool) -> (Vec<f64>, Vec<f64>) {
    let m = model();
    let reference = integrate(&m, qd0, &mut profile(held), Integrator::Rk4, 256);
    let errors: Vec<f64> = [2, 4, 8, 16]
        .iter()
        .map(|&k| {
            max_diff(
                &integrate(&m, qd0, &mut profile(held), integrator, k),
                &reference,
            )
        })
        .collect();
    let r: Vec<f64> = errors.windows(2).map(|w| w[0] / w[1]).collect();
    (errors, r)
}

/// `e(h)/e(h/2)` must lie in `[lo, hi]` at each of the three halvings. The
/// bands asked for, 6.5–9.5 and 13–19, are ±19 % about 2^p: wide against the
/// O(h) correction (a few per cent, see [`HC`]) and the round-off (< 0.2 %),
/// and narrow enough to reject the neighbouring orders (4 or 16 for ode3,
/// 8 or 32 for RK4) by a factor of ~2.
fn check(integrator: Integrator, held: bool, lo: f64, hi: f64) {
    // Both cases start moving (qd0 ≠ 0) so the errors are well above round-off.
    let (errors, r) = ratios(integrator, [1.0, -1.5], held);
    let what = if held {
        "held sinusoids"
    } else {
        "zero torque"
    };
    let shown: Vec<String> = errors.iter().map(|e| format!("{e:.3e}")).collect();
    eprintln!("{integrator:?}, {what}: errors {shown:?}, ratios {r:.3?}");
    // The coarsest run has an error far above round-off (~1e−14).
    assert!(errors[0] > 1e-8, "{errors:?}");
    for (i, ratio) in r.iter().enumerate() {
        assert!(
            (lo..=hi).contains(ratio),
            "{integrator:?}, {what}: e(h)/e(h/2) = {ratio} at h = {} s (errors {errors:?})",
            HC / (2 << i) as f64
        );
    }
}

#[test]
fn ode3_is_third_order_under_a_held_torque() {
    check(Integrator::Ode3, true, 6.5, 9.5);
}

#[test]
fn rk4_is_fourth_order_under_a_held_torque() {
    check(Integrator::Rk4, true, 13.0, 19.0);
}

#[test]
fn ode3_is_third_order_in_free_motion() {
    check(Integrator::Ode3, false, 6.5, 9.5);
}

#[test]
fn rk4_is_fourth_order_in_free_motion() {
    check(Integrator::Rk4, false, 13.0, 19.0);
}

#[test]
fn the_reference_itself_is_converged() {
    // RK4 × 256 against RK4 × 512: their difference bounds the reference's
    // own error (truncation ~(1/16)^4 of RK4 × 16's, i.e. ~1e−16, so what
    // is left is round-off). It must be below 1 % of the smallest error
    // compared (RK4 × 16): then it moves an error by < 1 % and a ratio by
    // < 2 %, far inside the ±19 % band.
    let m = model();
    let mk = || SinusoidTorque::demo(2);
    let qd0 = [1.0, -1.5];
    let r256 = integrate(&m, qd0, &mut mk(), Integrator::Rk4, 256);
    let r512 = integrate(&m, qd0, &mut mk(), Integrator::Rk4, 512);
    let r16 = integrate(&m, qd0, &mut mk(), Integrator::Rk4, 16);
    let self_err = max_diff(&r256, &r512);
    let smallest = max_diff(&r16, &r512);
    eprintln!("reference self-difference {self_err:.2e}, RK4 × 16 error {smallest:.2e}");
    assert!(self_err < 1e-2 * smallest, "{self_err} vs {smallest}");
}
