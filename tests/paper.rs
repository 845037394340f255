//! The paper scenario end to end, on both plants.

use adpsim::analysis::joint_difference;
use adpsim::analysis::Summary;
use adpsim::experiment::{self as task, TaskRun};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;

fn paper_run(kind: PlantKind) -> TaskRun {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    task::run_task(
        &s,
        kind,
        &model,
        k,
        None,
        &adpsim::sim::CancelToken::new(),
        None,
    )
    .unwrap()
}

fn check_paper_facts(s: &Summary) {
    assert!(s.completed, "{:?}", s.stop_reason);
    let onset = s.contact_onset_s.expect("the arm reaches the surface");
    assert!((onset - 4.2).abs() <= 0.05, "first contact at {onset} s");
    let predicted = 0.0367 * (1.0 - 1.0 / 2f64.sqrt());
    let rel = (s.steady_penetration_m - predicted).abs() / predicted;
    assert!(
        rel < 0.05,
        "steady penetration {} m vs {predicted} m",
        s.steady_penetration_m
    );
    assert!(
        s.weights_rate_final < 1e-4,
        "weights still moving: {}",
        s.weights_rate_final
    );
    assert!(s.max_abs_torque.iter().all(|&t| t <= 6.0));
}

#[test]
fn paper_scenario_on_the_analytic_plant() {
    let run = paper_run(PlantKind::Analytic);
    eprintln!("{}", adpsim::app::run::describe(&run.summary));
    check_paper_facts(&run.summary);
    // The modifier latched at contact and the arm tracks the modified reference.
    assert!(run.summary.tracking_rms_m[0] < 2e-3 && run.summary.tracking_rms_m[1] < 2e-3);
    assert_eq!(run.summary.workspace_clamped_steps, 0);
    assert_eq!(run.nodes, 49);
}

#[test]
fn paper_scenario_on_the_rapier_plant_agrees_with_the_analytic_one() {
    let rapier = paper_run(PlantKind::Rapier);
    eprintln!("{}", adpsim::app::run::describe(&rapier.summary));
    check_paper_facts(&rapier.summary);
    let analytic = paper_run(PlantKind::Analytic);
    let (max, rms) = joint_difference(&analytic.result, &rapier.result, 2).unwrap();
    eprintln!("joint-angle difference: max {max:.3e} rad, RMS {rms:.3e} rad");
    assert!(rms < 1e-3, "RMS joint-angle difference {rms} rad");
}

#[test]
fn the_same_scenario_gives_the_same_numbers() {
    let a = paper_run(PlantKind::Rapier);
    let b = paper_run(PlantKind::Rapier);
    assert_eq!(a.result.record, b.result.record);
    assert_eq!(a.weights, b.weights);
}
