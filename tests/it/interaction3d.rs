//! The paper's scheme on other arms and faces: the shipped scenarios
//! `arm7_wall.toml` (a wall along no world axis), `arm7_table.toml` (a table
//! and a wipe) and `three_link_planar.toml` (a redundant planar arm at the
//! paper's wall), with the ADP critic, on both plants, judged on the facts:
//! first contact when the reference reaches the face, the law's steady
//! penetration, tracking along the face, the tool's orientation, the torque
//! bounds, and the two plants agreeing. Tolerances come from the scenario
//! (the reference's contact time, the law's penetration), not from a run.

use adpsim::analysis::{Summary, TaskOutcome};
use adpsim::experiment;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;
use nalgebra::Vector3;
use std::path::Path;

fn scenario(file: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::load(Some(&path), &sets).unwrap()
}

fn run(s: &Scenario, kind: PlantKind) -> experiment::TaskRun {
    let model = adpsim::setup::load_model(s).unwrap();
    let k = adpsim::setup::optimal_gain(s).unwrap();
    experiment::run_task(s, kind, &model, k, None, &CancelToken::new(), None).unwrap()
}

/// The face's normal coordinate `x0 = (point − o)·n` and the time the
/// reference `c_n = x_start e^(U_d t)` reaches it.
fn face_and_contact_time(s: &Scenario) -> (f64, f64) {
    let f = s.surface.surface().unwrap();
    let x0 = adpsim::setup::task_frame(s).coords(&Vector3::from(f.point))[0];
    (x0, (x0 / s.reference.x_start).ln() / s.reference.u_d)
}

/// The facts of a held task on `kind`: the run completes; first contact
/// within `lag / (|U_d| x0)` of the time the reference reaches the face (the
/// tip `lag` m off the reference along the normal at the approach speed
/// `|U_d| x0 = 18 mm/s`); touch, lift-off as the modification starts,
/// contact to the end (3 transitions); the law's steady penetration (x_d → 0:
/// `K1 x = G_E (x0 − x)`) within 1 %; along the face better than
/// `tangential` m RMS in contact; the tool's orientation, where one is held,
/// within 0.01 rad; the torques at their bounds for at most `saturated` of
/// the run and the commands never past them.
fn holds_the_task(
    s: &Scenario,
    kind: PlantKind,
    lag: f64,
    tangential: f64,
    saturated: f64,
) -> Summary {
    let r = run(s, kind);
    let sum = r.summary;
    let what = format!("{} on {}", s.name, kind.as_str());
    assert!(sum.completed, "{what}: {:?}", sum.stop_reason);
    assert_eq!(sum.task, TaskOutcome::ContactHeld, "{what}");
    let (x0, tc) = face_and_contact_time(s);
    let onset = sum.contact_onset_s.unwrap();
    let expected = sum.contact_onset_predicted_s.unwrap();
    assert!(
        (expected - tc).abs() < 1e-12,
        "{what}: the summary expects {expected} s"
    );
    let slack = lag / (s.reference.u_d.abs() * x0);
    assert!(
        (onset - tc).abs() <= slack,
        "{what}: onset {onset} s, reference {tc} s ± {slack} s"
    );
    assert_eq!(sum.contact_transitions, 3, "{what}");
    let (steady, predicted) = (
        sum.steady_penetration_m.unwrap(),
        sum.predicted_penetration_m.unwrap(),
    );
    let k1 = sum.ke[0];
    let g = s.surface.stiffness;
    assert!((predicted - (x0 - g * x0 / (g - k1))).abs() < 1e-15);
    assert!(
        (steady - predicted).abs() <= 0.01 * predicted,
        "{what}: steady {steady} m vs the law's {predicted} m"
    );
    let along = sum.tracking_rms_tangential_m.unwrap();
    assert!(along < tangential, "{what}: tangential RMS {along} m");
    if let Some(orientation) = sum.orientation_error_max_rad {
        // Not zero either: contact forces turn the tool a little, and a
        // column never written would read 0.
        assert!(
            orientation < 0.01 && orientation > 0.0,
            "{what}: orientation error {orientation} rad"
        );
    }
    assert!(
        sum.saturated_fraction <= saturated,
        "{what}: saturated {}",
        sum.saturated_fraction
    );
    let model = adpsim::setup::load_model(s).unwrap();
    for (i, (t, a)) in sum
        .max_abs_torque_command
        .iter()
        .zip(model.effort_limits())
        .enumerate()
    {
        assert!(*t <= a, "{what}: joint {i} commanded {t} N·m, bound {a}");
    }
    sum
}

/// Both plants hold the task, and agree on the facts: first contact within
/// the same `lag` of approach of each other, steady penetration within 1 %
/// (each is within 1 % of the law).
fn the_plants_agree(s: &Scenario, lag: f64, tangential: f64, saturated: f64) {
    let a = holds_the_task(s, PlantKind::Analytic, lag, tangential, saturated);
    let b = holds_the_task(s, PlantKind::Rapier, lag, tangential, saturated);
    let (oa, ob) = (a.contact_onset_s.unwrap(), b.contact_onset_s.unwrap());
    let (x0, _) = face_and_contact_time(s);
    let slack = lag / (s.reference.u_d.abs() * x0);
    assert!((oa - ob).abs() <= slack, "{oa} vs {ob} (± {slack} s)");
    let (pa, pb) = (
        a.steady_penetration_m.unwrap(),
        b.steady_penetration_m.unwrap(),
    );
    assert!((pa - pb).abs() <= 0.01 * pa, "{pa} vs {pb}");
}

#[test]
fn the_arm_presses_a_tilted_wall_along_its_normal() {
    the_plants_agree(&scenario("arm7_wall.toml", &[]), 2e-4, 1e-4, 0.0);
}

#[test]
fn the_arm_presses_a_table_and_wipes_a_line() {
    let s = scenario("arm7_table.toml", &[]);
    // x0 = 0.0367 m above the origin, as on the paper's wall.
    let face = s.surface.point.unwrap()[2];
    assert!((face - s.reference.origin[2] - 0.0367).abs() < 1e-12);
    the_plants_agree(&s, 2e-4, 1e-4, 0.0);
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let r = run(&s, kind);
        let x = r.result.record.column("x").unwrap();
        let xr = r.result.record.column("x_r").unwrap();
        // The stroke ended 10 cm along x, tracked to 1 mm.
        let (first, last) = (x[0], x[x.len() - 1]);
        assert!(
            (last - first - 0.1).abs() < 1e-3,
            "{}: {first} → {last}",
            kind.as_str()
        );
        assert!((xr[xr.len() - 1] - last).abs() < 1e-3);
    }
}

#[test]
fn the_redundant_planar_arm_holds_the_papers_wall() {
    // Its untrained start saturates briefly, as the paper's arm does (0.2 %).
    the_plants_agree(&scenario("three_link_planar.toml", &[]), 5e-4, 5e-4, 0.005);
}

/// In the paper's joint coordinates the critic loses both arms
/// (docs/findings.md §13): arm7 diverges, the three-link arm sits at its
/// bounds and never holds the wall. Whether that arm touches the wall at
/// all was once left to round-off (it did not, then did at 12.7 s once the
/// frames' arithmetic changed); the test holds the loss and the outcome it
/// now reads, `never_touched`: a change that makes it touch fails here, to
/// be looked at, rather than passing as "not held".
#[test]
fn the_papers_joint_coordinates_lose_the_other_arms() {
    let s = scenario("arm7_table.toml", &["critic.coordinates=\"joint\""]);
    let sum = run(&s, PlantKind::Analytic).summary;
    assert!(!sum.completed, "joint coordinates held: {sum:?}");
    assert!(sum.saturated_fraction > 0.3, "{}", sum.saturated_fraction);
    let s = scenario("three_link_planar.toml", &["critic.coordinates=\"joint\""]);
    let sum = run(&s, PlantKind::Analytic).summary;
    assert!(sum.saturated_fraction > 0.3, "{}", sum.saturated_fraction);
    assert_eq!(sum.task, TaskOutcome::NeverTouched, "{sum:?}");
    assert_eq!(sum.steady_penetration_m, None);
}

/// Coulomb friction on the face, the same law on both plants: while the tool
/// wipes, the sensed tangential force is `−μ F_n v_t / √(|v_t|² + V²)`.
#[test]
fn wiping_with_friction_feels_mu_times_the_normal_force() {
    let mu = 0.3;
    // The computed-torque baseline: both plants then follow nearly the same
    // path, so the friction's effect on the torques can be compared.
    let s = scenario(
        "arm7_table.toml",
        &[
            "controller.kind=\"computed_torque\"",
            "surface.friction=0.3",
        ],
    );
    let mut ratios = Vec::new();
    let mut effect: Vec<Vec<f64>> = Vec::new();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let r = run(&s, kind);
        // The friction acts on the arm: the torques that track the stroke
        // change by Jᵀ F_t (about 1 mN·m), the same on both plants.
        let mut frictionless = s.clone();
        frictionless.surface.friction = 0.0;
        let r0 = run(&frictionless, kind);
        let at = (10.5 / s.timing.control_period).round() as usize;
        effect.push(
            (0..7)
                .map(|j| {
                    let name = format!("tau{j}");
                    r.result.record.column(&name).unwrap()[at]
                        - r0.result.record.column(&name).unwrap()[at]
                })
                .collect(),
        );
        assert_eq!(r.summary.task, TaskOutcome::ContactHeld);
        let c = |n: &str| r.result.record.column(n).unwrap();
        let (t, fx, fy, fz, vx, vy) = (c("t"), c("fx"), c("fy"), c("fz"), c("vx"), c("vy"));
        let mut worst: f64 = 0.0;
        let mut mid = 0.0;
        for i in 0..t.len() {
            if !(9.0..12.0).contains(&t[i]) {
                continue;
            }
            // Sliding along x at up to 37.5 mm/s: the law, component by
            // component (the tool's own sideways creep included).
            let speed = (vx[i] * vx[i] + vy[i] * vy[i] + 1e-6).sqrt();
            let want = [-mu * fz[i] * vx[i] / speed, -mu * fz[i] * vy[i] / speed];
            worst = worst
                .max((fx[i] - want[0]).abs())
                .max((fy[i] - want[1]).abs());
            if (t[i] - 10.5).abs() < 1e-9 {
                mid = fx[i] / fz[i];
            }
        }
        // The analytic plant evaluates the law at the sensed state exactly;
        // Rapier from the last physics step's normal force and the tip's
        // velocity a period earlier: over 1 ms the normal force changes by
        // ≲ 1e−6 N here.
        let tol = match kind {
            PlantKind::Analytic => 1e-12,
            PlantKind::Rapier => 1e-5,
        };
        assert!(
            worst < tol,
            "{}: friction law off by {worst} N",
            kind.as_str()
        );
        assert!(
            (mid + mu).abs() < 0.01 * mu,
            "{}: F_t/F_n = {mid}",
            kind.as_str()
        );
        ratios.push(mid);
    }
    assert!((ratios[0] - ratios[1]).abs() < 1e-3, "{ratios:?}");
    let size = effect[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let apart = (0..7).fold(0.0f64, |m, j| m.max((effect[0][j] - effect[1][j]).abs()));
    assert!(size > 5e-4 && apart < 1e-5, "{effect:?}");
}
