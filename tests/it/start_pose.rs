//! `robot.q0` omitted: the start pose solved by inverse kinematics, with the
//! tool at the desired trajectory's start, and the run saying so. Judged by
//! forward kinematics (independent of the solver), the joint limits, the
//! paper's own start pose, and the task then held on both plants.

use adpsim::analysis::TaskOutcome;
use adpsim::control::OrientationChoice;
use adpsim::experiment;
use adpsim::model::{self, Data};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::setup::{self, SetupError};
use adpsim::sim::CancelToken;
use nalgebra::Vector3;
use std::path::Path;

/// A shipped scenario with `robot.q0` taken out of its text, `sets` applied.
fn without_q0(file: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let text: String = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("q0 ="))
        .map(|l| format!("{l}\n"))
        .collect();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = Scenario::from_toml_str(&text, &sets).unwrap();
    assert_eq!(s.robot.q0, None, "{file}");
    s
}

/// The solved pose puts the tool at `x_d(0)` to the solver's 1e−9 m, inside
/// every joint's limits, and, for a spatial arm, points the tool's z axis
/// into the face (`reference.orientation` `auto` is `normal` then).
fn check_solved(s: &Scenario) -> Vec<f64> {
    let m = setup::load_model(s).unwrap();
    let q0 = m.q0.clone();
    let mut d = Data::new(&m);
    model::forward_kinematics(&m, &mut d, &q0);
    let frame = setup::task_frame(s);
    let want = frame.point(s.reference.at(0.0).0);
    let miss = (d.ee_position - want).norm();
    assert!(miss < 1e-9, "{}: tool {miss} m from x_d(0)", s.name);
    for (j, q) in m.joints.iter().zip(&q0) {
        if let Some((lo, hi)) = j.limits {
            assert!((lo..=hi).contains(q), "{}: {} at {q}", s.name, j.name);
        }
    }
    if !model::is_planar(&m) {
        let z = d.ee_rotation * Vector3::z();
        let off = z.cross(&-frame.normal).norm();
        assert!(
            z.dot(&-frame.normal) > 0.0 && off < 1e-9,
            "{}: {off}",
            s.name
        );
    }
    q0
}

#[test]
fn an_omitted_q0_puts_the_tool_at_the_references_start() {
    check_solved(&without_q0("arm7_table.toml", &[]));
    check_solved(&without_q0(
        "arm7_wall.toml",
        &["reference.orientation=\"normal\""],
    ));
    check_solved(&without_q0("three_link_planar.toml", &[]));
}

/// The paper gives its start pose to 4 significant figures: the solution
/// for its arm is that pose, within half a unit of the last digit.
#[test]
fn the_solved_start_of_the_papers_arm_is_the_papers_q0() {
    let q0 = check_solved(&without_q0("paper.toml", &[]));
    let paper = [0.08211, 1.897];
    assert!((q0[0] - paper[0]).abs() <= 5e-6, "{q0:?}");
    assert!((q0[1] - paper[1]).abs() <= 5e-4, "{q0:?}");
}

/// The built-in default (no `[robot]` table) is the paper's pose as given; a
/// `[robot]` table without `q0` or `qd0` leaves both to be solved (zeros for
/// the rates), and saving keeps them omitted.
#[test]
fn a_robot_table_without_q0_asks_for_it_to_be_solved() {
    let d = Scenario::default();
    assert_eq!(d.robot.q0, Some(vec![0.08211, 1.897]));
    let s = Scenario::from_toml_str("[robot]\nurdf = \"three_link_planar\"\n", &[]).unwrap();
    assert_eq!((s.robot.q0.as_ref(), s.robot.qd0.as_ref()), (None, None));
    let again = Scenario::from_toml_str(&s.to_toml(), &[]).unwrap();
    assert_eq!(again.robot.q0, None);
    let m = setup::load_model(&s).unwrap();
    assert_eq!(setup::plant_config(&s, &m).qd0, vec![0.0; 3]);
    // An override naming another arm works the same on the default.
    let s = Scenario::from_toml_str("", &["robot.urdf=\"three_link_planar\"".into()]).unwrap();
    assert_eq!(s.robot.q0, None);
    check_solved(&s);
}

/// `start` holds the orientation of a pose that is not there yet; a start
/// out of reach names `robot.q0` and the point.
#[test]
fn a_start_pose_that_cannot_be_solved_is_an_error_naming_the_key() {
    let s = without_q0("arm7_wall.toml", &[]);
    assert_eq!(s.reference.orientation, OrientationChoice::Start);
    match setup::load_model(&s) {
        Err(SetupError::OutOfRange { key, .. }) => assert_eq!(key, "reference.orientation"),
        other => panic!("{:?}", other.map(|_| ())),
    }
    // Within the reach check (which looks at the distances of the desired
    // trajectory's ends alone) but not with the tool pointing into the
    // default wall (normal +x) inside the joint limits: the default
    // reference, in arm7's base plane.
    let s = Scenario::from_toml_str("[robot]\nurdf = \"arm7\"\ntip = \"tool\"\n", &[]).unwrap();
    let e = setup::load_model(&s).map(|_| ()).unwrap_err();
    assert!(matches!(e, SetupError::StartPose { .. }), "{e:?}");
    let text = e.to_string();
    assert!(text.contains("`robot.q0` is omitted"), "{text}");
    assert!(text.contains("(0.3000, 0.5000, 0.0000)"), "{text}");
}

/// From the solved start the table task holds on both plants as from the
/// shipped pose, and the summary reports the pose it solved (and no such key
/// when the scenario gives `q0`).
#[test]
fn the_table_task_holds_from_a_solved_start_and_the_run_says_so() {
    let s = without_q0("arm7_table.toml", &[]);
    let q0 = check_solved(&s);
    let model = setup::load_model(&s).unwrap();
    let k = setup::optimal_gain(&s).unwrap();
    let x0 = 0.0367;
    let tc = (x0 / s.reference.x_start).ln() / s.reference.u_d;
    let mut onsets = Vec::new();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let r = experiment::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap();
        let sum = r.summary;
        assert!(sum.completed, "{:?}", sum.stop_reason);
        assert_eq!(sum.task, TaskOutcome::ContactHeld, "{}", kind.as_str());
        assert_eq!(sum.q0_solved_rad.as_deref(), Some(&q0[..]));
        // Within 0.2 mm of approach at 18 mm/s of the reference's time.
        let onset = sum.contact_onset_s.unwrap();
        assert!((onset - tc).abs() < 2e-4 / (0.5 * x0), "{onset} vs {tc}");
        // The law's steady state in closed form (x_d → 0: K_e1 x = −G_E (x0
        // − x)), not the summary's own prediction of it: the penetration
        // x0 − x = −K_e1 x0 / (G_E − K_e1).
        let g = s.surface.stiffness;
        let law = -k[0] * x0 / (g - k[0]);
        let steady = sum.steady_penetration_m.unwrap();
        assert!((steady - law).abs() <= 0.01 * law, "{steady} vs {law}");
        assert!(sum.orientation_error_max_rad.unwrap() < 0.01);
        let json = serde_json::to_value(&sum).unwrap();
        assert!(json.get("q0_solved_rad").is_some());
        onsets.push(onset);
    }
    assert!((onsets[0] - onsets[1]).abs() < 2e-4 / (0.5 * x0));
    let given = Scenario::load(
        Some(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/arm7_table.toml")),
        &["timing.duration=0.01".into()],
    )
    .unwrap();
    let m = setup::load_model(&given).unwrap();
    let k = setup::optimal_gain(&given).unwrap();
    let sum = experiment::run_task(
        &given,
        PlantKind::Analytic,
        &m,
        k,
        None,
        &CancelToken::new(),
        None,
    )
    .unwrap()
    .summary;
    assert_eq!(sum.q0_solved_rad, None);
    assert!(serde_json::to_value(&sum)
        .unwrap()
        .get("q0_solved_rad")
        .is_none());
}
