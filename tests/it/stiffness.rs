//! The surface's stiffness range: with the force weighed as the penetration
//! it stands for (`admittance.r_e_scale = "stiffness"`, `R_E / G_E²`), the
//! design is the same on any surface, and the scheme holds contact where
//! weighing newtons (the paper's literal cost) throws the arm off.

use adpsim::analysis::TaskOutcome;
use adpsim::experiment;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;

fn scenario(sets: &[String]) -> Scenario {
    Scenario::from_toml_str("", sets).unwrap()
}

#[test]
fn the_scaled_design_settles_at_the_same_penetration_on_any_stiffness() {
    let x0 = Scenario::default().surface.x0;
    for g in [1.0, 10.0, 100.0, 1e4] {
        let s = scenario(&[format!("surface.stiffness={g}")]);
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        // K_e1 = −(√2 − 1) G_E: law (16) settles where K_e1 x = G_E (x0 − x),
        // at x0 (1 − 1/√2) inside, whatever G_E (the ARE's solution scales:
        // cost (9) in the penetration F/G_E is the paper's at 1 N/m).
        let want = -(2f64.sqrt() - 1.0) * g;
        assert!((k[0] - want).abs() < 1e-9 * g, "G_E {g}: K_e1 {}", k[0]);
        let pen = x0 - g * x0 / (g - k[0]);
        assert!((pen - x0 * (1.0 - 0.5f64.sqrt())).abs() < 1e-12, "{pen}");
        // Weighing newtons, the optimum penetrates ever less.
        let s = scenario(&[
            format!("surface.stiffness={g}"),
            "admittance.r_e_scale=\"none\"".into(),
        ]);
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        if g > 1.0 {
            assert!(k[0].abs() < 0.5 * 0.41421, "G_E {g}: K_e1 {}", k[0]);
        }
    }
}

#[test]
fn the_paper_arm_holds_a_hundred_times_stiffer_surface() {
    let run = |sets: &[String]| {
        let s = scenario(sets);
        let model = adpsim::setup::load_model(&s).unwrap();
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        experiment::run_task(
            &s,
            PlantKind::Analytic,
            &model,
            k,
            None,
            &CancelToken::new(),
            None,
        )
        .unwrap()
        .summary
    };
    let g = "surface.stiffness=100.0".to_string();
    let sum = run(std::slice::from_ref(&g));
    assert_eq!(sum.task, TaskOutcome::ContactHeld);
    let (steady, predicted) = (
        sum.steady_penetration_m.unwrap(),
        sum.predicted_penetration_m.unwrap(),
    );
    assert!(
        (steady - predicted).abs() < 0.01 * predicted,
        "{steady} vs {predicted}"
    );
    assert_eq!(sum.workspace_clamped_steps, 0);
    // The paper's literal weights lose it (docs/findings.md).
    let sum = run(&[g, "admittance.r_e_scale=\"none\"".into()]);
    assert_eq!(sum.task, TaskOutcome::ContactLost);
}
