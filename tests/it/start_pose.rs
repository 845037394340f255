//! `robot.q0` omitted: the start pose solved by inverse kinematics, with the
//! tool at the desired trajectory's start, and the run saying so. Judged by
//! forward kinematics (independent of the solver), the joint limits, the
//! paper's own start pose, and the task then held on both plants. Where the
//! middle of the joint ranges leads the solver nowhere, seeded restarts
//! (issue 25): found, the same every time, and a miss that says how close
//! it came.

use adpsim::analysis::TaskOutcome;
use adpsim::control::clik::{
    inverse_kinematics_pose, inverse_kinematics_pose_search, orientation_error, TaskSpace,
    POSE_SEARCH_RESTARTS,
};
use adpsim::control::{ControlError, OrientationChoice, PoseSearchMiss};
use adpsim::experiment;
use adpsim::model::{self, Data, Model};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::setup::{self, SetupError};
use adpsim::sim::CancelToken;
use nalgebra::{UnitQuaternion, Vector3};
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
    // What it tried and how close it came.
    assert!(text.contains("from 33 seeds"), "{text}");
    assert!(text.contains(" rad off, at q = ["), "{text}");
    println!("{text}");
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

/// arm7_table's task moved behind the base: x_d(0) = (−0.4, 0, 0.4) m, the
/// tool down at the table.
fn behind_the_base() -> Scenario {
    without_q0(
        "arm7_table.toml",
        &[
            "reference.origin=[-0.4, 0.0, 0.1]",
            "surface.point=[-0.4, 0.0, 0.1367]",
        ],
    )
}

/// The task's target from the model before its start is solved (`q0` the
/// middle of each joint's range): x_d(0) and the held orientation.
fn target(s: &Scenario) -> (Model, [f64; 3], Option<UnitQuaternion<f64>>) {
    let m = setup::resolve_urdf(&s.robot.urdf, s.robot.tip.as_deref()).unwrap();
    let frame = setup::task_frame(s);
    let p = frame.point(s.reference.at(0.0).0);
    let held = setup::held_orientation(s, &m, &frame);
    (m, p.into(), held)
}

/// Issue 25: "no start pose within the joint limits puts the tool at x_d(0)"
/// where one exists. From the middle of the joint ranges the solver stalls
/// 0.1 m off a tool-down pose behind the base (joint 1 cannot turn the half
/// turn); the restarts find one, judged by forward kinematics: the tool at
/// x_d(0) to 1e−9 m, its orientation the held one to 1e−9 rad, inside the
/// limits.
#[test]
fn a_start_pose_that_the_mid_range_seed_misses_is_found() {
    let s = behind_the_base();
    let (mid, p, held) = target(&s);
    let task = TaskSpace::Spatial { orientation: true };
    let e = inverse_kinematics_pose(&mid, task, p, held, &mid.q0).unwrap_err();
    assert!(
        matches!(e, ControlError::PoseOutOfReach { position_miss, .. } if position_miss > 1e-3),
        "{e}"
    );
    let q0 = check_solved(&s);
    let m = setup::load_model(&s).unwrap();
    let mut d = Data::new(&m);
    model::forward_kinematics(&m, &mut d, &q0);
    let off = orientation_error(&held.unwrap(), &d.ee_orientation()).norm();
    assert!(off < 1e-9, "{off} rad");
    assert!((d.ee_position - Vector3::from(p)).norm() < 1e-9);
}

/// The restarts are drawn from a fixed seed: the same scenario gives the
/// same start pose, bit for bit, each time it loads.
#[test]
fn the_restarts_give_the_same_start_pose_bit_for_bit() {
    let s = behind_the_base();
    let bits = |q: &[f64]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let a = setup::load_model(&s).unwrap().q0.clone();
    let b = setup::load_model(&s.clone()).unwrap().q0.clone();
    assert_eq!(bits(&a), bits(&b));
}

/// A pose out of any reach (2 m behind the base): every seed misses, and the
/// error says how many were tried and how close the best came, at which
/// pose (forward kinematics there gives the misses it names), with the
/// joints at a limit there. The miss is at least the distance beyond the
/// chain's length from joint 1 (the triangle inequality).
#[test]
fn an_unreachable_pose_lists_the_tries_and_the_closest_miss() {
    let m = setup::resolve_urdf("arm7", Some("tool")).unwrap();
    let task = TaskSpace::Spatial { orientation: true };
    let (p, r) = ([-2.0, 0.0, 0.5], UnitQuaternion::identity());
    let first = match inverse_kinematics_pose(&m, task, p, Some(r), &m.q0) {
        Err(ControlError::PoseOutOfReach {
            position_miss,
            orientation_miss,
            ..
        }) => position_miss.powi(2) + orientation_miss.unwrap().powi(2),
        other => panic!("{other:?}"),
    };
    let e = inverse_kinematics_pose_search(&m, task, p, Some(r), &m.q0).unwrap_err();
    let text = e.to_string();
    let ControlError::PoseNotFound(miss) = e else {
        panic!("{text}")
    };
    let PoseSearchMiss {
        target,
        seeds,
        position_miss,
        orientation_miss,
        closest,
        at_limits,
    } = *miss;
    assert_eq!((target, seeds), (p, 1 + POSE_SEARCH_RESTARTS));
    assert!(text.contains(&format!("from {seeds} seeds")), "{text}");
    let orientation_miss = orientation_miss.unwrap();
    let mut d = Data::new(&m);
    model::forward_kinematics(&m, &mut d, &closest);
    let p = Vector3::from(p);
    assert!(((d.ee_position - p).norm() - position_miss).abs() < 1e-12);
    let off = orientation_error(&r, &d.ee_orientation()).norm();
    assert!((off - orientation_miss).abs() < 1e-12);
    let chain: f64 = m.joints[1..]
        .iter()
        .map(|j| j.origin.translation.vector.norm())
        .sum::<f64>()
        + m.ee.offset.norm();
    let beyond = (p - m.joints[0].origin.translation.vector).norm() - chain;
    assert!(
        position_miss >= beyond && beyond > 0.5,
        "{position_miss} {beyond}"
    );
    // Behind the base, where the middle seed's joint 1 cannot make the half
    // turn, some restart comes closer than it.
    let cost = position_miss.powi(2) + orientation_miss.powi(2);
    assert!(cost < first, "{cost} vs {first}");
    assert!(text.contains(&format!(
        "{position_miss:.3e} m and {orientation_miss:.3e} rad"
    )));
    let mut limits = Vec::new();
    for (j, q) in m.joints.iter().zip(&closest) {
        let (lo, hi) = j.limits.unwrap();
        assert!((lo..=hi).contains(q), "{}: {q}", j.name);
        if *q == lo || *q == hi {
            limits.push(j.name.clone());
        }
    }
    assert!(!limits.is_empty(), "{closest:?}");
    assert_eq!(at_limits.len(), limits.len(), "{at_limits:?}");
    for (said, name) in at_limits.iter().zip(&limits) {
        assert!(said.starts_with(&format!("`{name}` at its ")), "{said}");
        assert!(text.contains(said.as_str()), "{text}");
    }
}

/// Where the middle seed reaches the pose, its answer stands: the shipped
/// scenarios with `q0` taken out start where they did before the restarts
/// (the poses pinned bit for bit, as printed before the change), which is
/// the one-seed solver's answer.
#[test]
fn a_start_pose_the_mid_range_seed_reaches_is_as_before() {
    let pinned: [(&str, &[&str], &[f64]); 4] = [
        (
            "arm7_table.toml",
            &[],
            &[
                2.0279573804072379e-16,
                -0.7849733710015171,
                2.8731289810449686e-16,
                -2.3556451234961013,
                5.384696371737829e-16,
                1.5706717524945841,
                -9.750742581239544e-17,
            ],
        ),
        (
            "arm7_wall.toml",
            &["reference.orientation=\"normal\""],
            &[
                0.14352475519300917,
                -1.4812590753439334,
                -0.31082992390486125,
                -3.0717566997358556,
                0.5411991911265259,
                2.6313790577063596,
                -0.4993467124865944,
            ],
        ),
        (
            "three_link_planar.toml",
            &[],
            &[-0.054401345157463456, 1.411122117956137, 0.9825717072697212],
        ),
        ("paper.toml", &[], &[0.08211391947949784, 1.896525814089593]),
    ];
    for (file, sets, before) in pinned {
        let s = without_q0(file, sets);
        let q0 = setup::load_model(&s).unwrap().q0.clone();
        assert_eq!(q0, before, "{file}");
        let (m, p, held) = target(&s);
        let task = if model::is_planar(&m) {
            TaskSpace::PAPER
        } else {
            TaskSpace::Spatial {
                orientation: held.is_some(),
            }
        };
        assert_eq!(
            inverse_kinematics_pose(&m, task, p, held, &m.q0).unwrap(),
            before,
            "{file}"
        );
    }
}

/// A solved start is the reference's start too: the first row's `q_r` is
/// the plant's `q`, bit for bit (no second solve of the same pose by
/// another solver), for the paper's two-link arm (whose `q_r(0)` from a
/// given `q0` is the closed form) and for arm7 behind its base.
#[test]
fn a_solved_start_is_the_references_start_bit_for_bit() {
    for s in [without_q0("paper.toml", &[]), behind_the_base()] {
        let mut s = s;
        s.timing.duration = 0.002;
        let m = setup::load_model(&s).unwrap();
        let k = setup::optimal_gain(&s).unwrap();
        let r = experiment::run_task(
            &s,
            PlantKind::Analytic,
            &m,
            k,
            None,
            &CancelToken::new(),
            None,
        )
        .unwrap();
        for j in 0..m.dof() {
            let q = r.result.record.column(&format!("q{j}")).unwrap()[0];
            let q_r = r.result.record.column(&format!("q_r{j}")).unwrap()[0];
            assert_eq!(
                (q.to_bits(), q_r.to_bits()),
                (m.q0[j].to_bits(), q.to_bits()),
                "{}: joint {j}",
                s.name
            );
        }
    }
}
