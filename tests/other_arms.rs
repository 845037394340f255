//! The paper's scheme on arms other than its own: the shipped scenarios
//! `arm7_table.toml` (7 joints, gravity, a table and a wipe) and
//! `three_link_planar.toml` (a redundant planar arm at the paper's wall) hold
//! the task on both plants with the critic in decoupled coordinates, and do
//! not in the paper's joint coordinates (docs/findings.md §13). Tolerances
//! come from the scenario (the reference's contact time, the law's
//! penetration), not from a run.

use adpsim::analysis::Summary;
use adpsim::experiment;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;
use std::path::Path;

fn scenario(file: &str, overrides: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::load(Some(&path), &overrides).unwrap()
}

fn run(s: &Scenario, kind: PlantKind) -> Summary {
    let model = adpsim::setup::load_model(s).unwrap();
    let k = adpsim::setup::optimal_gain(s).unwrap();
    experiment::run_task(s, kind, &model, k, None, &CancelToken::new(), None)
        .unwrap()
        .summary
}

/// The facts of a held task: the run completes; first contact within
/// `lag / (|U_d| x0)` of the time the reference reaches the face,
/// `t_c = ln(x0 / x_start) / U_d` (the tip `lag` m off the reference along
/// the normal at the approach speed `|U_d| x0 = 18 mm/s`); touch, lift-off
/// as the modification starts, contact to the end (3 transitions); the
/// steady penetration within 1 % of the law's; along the face better than
/// `tangential` m RMS in contact; the torques at their bounds (never past,
/// by construction) for at most `saturated` of the run.
fn check_held(
    s: &Scenario,
    kind: PlantKind,
    sum: &Summary,
    lag: f64,
    tangential: f64,
    saturated: f64,
) {
    let label = format!("{} on {kind:?}", s.name);
    assert!(sum.completed, "{label}: {:?}", sum.stop_reason);
    let x0 = sum.predicted_penetration_m.unwrap() / (1.0 - 1.0 / 2f64.sqrt());
    let tc = (x0 / s.reference.x_start).ln() / s.reference.u_d;
    let onset = sum.contact_onset_s.expect("the tool reaches the surface");
    let slack = lag / (s.reference.u_d.abs() * x0);
    assert!(
        (onset - tc).abs() <= slack,
        "{label}: first contact {onset} s, t_c {tc:.4} s ± {slack:.4} s"
    );
    assert_eq!(sum.contact_transitions, 3, "{label}");
    let (pen, want) = (
        sum.steady_penetration_m.unwrap(),
        sum.predicted_penetration_m.unwrap(),
    );
    assert!(
        (pen - want).abs() <= 0.01 * want,
        "{label}: penetration {pen} m, the law's {want} m"
    );
    let t = sum.tracking_rms_tangential_m.unwrap();
    assert!(t < tangential, "{label}: {t} m RMS along the face");
    assert!(
        sum.saturated_fraction <= saturated,
        "{label}: saturated {}",
        sum.saturated_fraction
    );
    let model = adpsim::setup::load_model(s).unwrap();
    for (tau, a) in sum.max_abs_torque.iter().zip(&model.effort_limits()) {
        assert!(tau <= a, "{label}: |τ| {tau} against {a}");
    }
}

#[test]
fn arm7_table_holds_on_both_plants_with_decoupled_coordinates() {
    let s = scenario("arm7_table.toml", &[]);
    // x0 = 0.0367 m, as on the paper's wall.
    let face = s.surface.point.unwrap()[2];
    assert!((face - s.reference.origin[2] - 0.0367).abs() < 1e-12);
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        check_held(&s, kind, &run(&s, kind), 2e-4, 1e-4, 0.0);
    }
}

#[test]
fn arm7_table_diverges_in_joint_coordinates() {
    let s = scenario("arm7_table.toml", &["critic.coordinates=\"joint\""]);
    let sum = run(&s, PlantKind::Analytic);
    assert!(!sum.completed, "joint coordinates held: {sum:?}");
    assert!(sum.saturated_fraction > 0.3, "{}", sum.saturated_fraction);
}

#[test]
fn three_link_planar_holds_on_both_plants_with_decoupled_coordinates() {
    let s = scenario("three_link_planar.toml", &[]);
    // Its untrained start saturates briefly, as the paper's arm does (0.2 %).
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        check_held(&s, kind, &run(&s, kind), 5e-4, 5e-4, 0.005);
    }
    // The paper's joint coordinates never reach the wall.
    let joint = scenario("three_link_planar.toml", &["critic.coordinates=\"joint\""]);
    let sum = run(&joint, PlantKind::Analytic);
    assert_eq!(sum.contact_onset_s, None, "{sum:?}");
}
