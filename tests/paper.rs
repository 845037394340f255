//! The paper's facts (its Sec. 4.2) on both plants, each with a tolerance
//! derived from the scenario, not copied from a run.

use adpsim::analysis::Summary;
use adpsim::experiment::{self, TaskRun};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;

fn paper_run(kind: PlantKind) -> TaskRun {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    experiment::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap()
}

/// The reference `x_d = x_start e^(U_d t)` reaches the face `x0` at
/// `t_c = ln(x0 / x_start) / U_d` (= 2 ln(0.3 / 0.0367) = 4.2020 s).
fn contact_time(s: &Scenario) -> f64 {
    (s.surface.x0 / s.reference.x_start).ln() / s.reference.u_d
}

/// Steady penetration the law predicts over the summary's averaging window
/// (the last 5 s). In steady contact the tip sits on `x_r` of law (16),
/// `x = −F/K1 − (K2/K1) x_d`, with the surface's `F = G_E (x0 − x)` (the
/// damping term `C_E ẋ` is `K2/(G_E − K1) · U_d x_d · C_E`, below 1e−6 of
/// the force here): `x = (G_E x0 + K2 x_d) / (G_E − K1)`. `x_d` has not
/// reached 0 in the window; its mean there is
/// `x_start (e^(U_d t1) − e^(U_d t0)) / (U_d (t1 − t0))`.
fn predicted_penetration(s: &Scenario, k: [f64; 2]) -> f64 {
    let (t0, t1) = (s.timing.duration - 5.0, s.timing.duration);
    let u = s.reference.u_d;
    let xd_mean = s.reference.x_start * ((u * t1).exp() - (u * t0).exp()) / (u * (t1 - t0));
    let g = s.surface.stiffness;
    let x = (g * s.surface.x0 + k[1] * xd_mean) / (g - k[0]);
    s.surface.x0 - x
}

fn check_paper_facts(kind: PlantKind, sum: &Summary) {
    let s = Scenario::default();
    let k = sum.ke;
    assert!(sum.completed, "{kind:?}: {:?}", sum.stop_reason);
    // Before contact the tip follows x_r to better than 0.2 mm (checked
    // below); at the approach speed |U_d| x0 = 18.4 mm/s a lag of 0.2 mm
    // is 11 ms, so first contact is within 10 ms of t_c.
    let tc = contact_time(&s);
    assert!((tc - 4.2020).abs() < 1e-4, "{tc}");
    let onset = sum.contact_onset_s.expect("the arm reaches the surface");
    assert!(
        (onset - tc).abs() <= 0.010,
        "{kind:?}: first contact at {onset} s, the reference reaches the face at {tc:.4} s"
    );
    let before = sum.tracking_rms_before_contact_m.unwrap();
    assert!(
        before[0] < 2e-4 && before[1] < 2e-4,
        "{kind:?}: RMS before contact {before:?} m"
    );
    // Touch, a brief lift-off as the modification starts, then contact to
    // the end: three changes of the contact flag.
    assert_eq!(sum.contact_transitions, 3, "{kind:?}");
    // Steady penetration within 0.5 % of the law over the averaging window.
    let pred = predicted_penetration(&s, k);
    assert!((pred - 0.010720).abs() < 1e-6, "{pred}");
    let pen = sum.steady_penetration_m.expect("steady contact");
    let rel = (pen - pred).abs() / pred;
    assert!(
        rel < 0.005,
        "{kind:?}: steady penetration {pen} m, the law predicts {pred} m"
    );
    assert_eq!(sum.task, adpsim::analysis::TaskOutcome::ContactHeld);
    // Tracking in contact. Upper bound: the paper's "acceptable" tracking,
    // the 2.5 mm scale of its Fig. 4. Lower bound: at first contact law
    // (16) moves x_r by −(K_e2/K_e1 + 1) x0 ≈ 24 mm, low-passed over
    // τ_f = 50 ms; a sliding-variable loop with Λ = 10/s lags such a
    // reference by millimetres for tens of milliseconds, which alone is a
    // few tenths of a millimetre RMS over the 16 s in contact. Less than
    // 0.25 mm means the modification never reached the arm.
    let [ex, ey] = sum.tracking_rms_m.unwrap();
    assert!(
        (2.5e-4..2.5e-3).contains(&ex),
        "{kind:?}: tracking RMS x in contact {ex} m"
    );
    assert!(
        (2e-5..2.5e-3).contains(&ey),
        "{kind:?}: tracking RMS y in contact {ey} m"
    );
    // The critic's command stays within ±A (the actuator never had to clamp it).
    let a = s.robot.torque_limit;
    assert!(
        sum.max_abs_torque_command.iter().all(|&t| t <= a),
        "{kind:?}: {:?}",
        sum.max_abs_torque_command
    );
    assert!(
        sum.weights_rate_final < 1e-4,
        "{kind:?}: weights still moving: {}",
        sum.weights_rate_final
    );
}

#[test]
fn paper_facts_on_the_analytic_plant() {
    let run = paper_run(PlantKind::Analytic);
    check_paper_facts(PlantKind::Analytic, &run.summary);
    assert_eq!(run.summary.workspace_clamped_steps, 0);
    assert_eq!(run.nodes, 49);
}

#[test]
fn paper_facts_on_the_rapier_plant() {
    let run = paper_run(PlantKind::Rapier);
    check_paper_facts(PlantKind::Rapier, &run.summary);
}

#[test]
fn the_plants_agree_on_the_facts() {
    let (a, r) = (
        paper_run(PlantKind::Analytic).summary,
        paper_run(PlantKind::Rapier).summary,
    );
    // The same law (48) on both: the steady penetration agrees to the 0.5 %
    // each has to the prediction, cost (9) (dominated by the approach, the
    // same reference on both) to 1 %.
    let (pa, pr) = (
        a.steady_penetration_m.unwrap(),
        r.steady_penetration_m.unwrap(),
    );
    assert!((pa - pr).abs() / pa < 0.01, "{pa} vs {pr}");
    let cost = (a.cost_admittance - r.cost_admittance).abs() / a.cost_admittance;
    assert!(
        cost < 0.01,
        "{} vs {}",
        a.cost_admittance,
        r.cost_admittance
    );
    assert_eq!(a.contact_transitions, r.contact_transitions);
    let onset = (a.contact_onset_s.unwrap() - r.contact_onset_s.unwrap()).abs();
    assert!(onset <= 0.010, "{onset}");
}

#[test]
fn the_same_scenario_gives_the_same_numbers() {
    let a = paper_run(PlantKind::Rapier);
    let b = paper_run(PlantKind::Rapier);
    assert_eq!(a.result.record, b.result.record);
    assert_eq!(a.result.log, b.result.log);
}
