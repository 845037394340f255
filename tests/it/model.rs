//! The URDF model against the closed form of the paper's 2-link rods, and
//! the model's algorithms against each other.

use adpsim::model::{self, Data, LockedJoint, Model, ModelError};
use nalgebra::DMatrix;

fn two_link() -> Model {
    Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
}

fn three_link() -> Model {
    Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/three_link_planar.urdf"
    ))
    .unwrap()
}

use crate::common;
use common::Rng;

const L: f64 = 0.5;
const MASS: f64 = 5.0;

fn closed_form_m(q: &[f64]) -> DMatrix<f64> {
    let lc = L / 2.0;
    let i = MASS * L * L / 12.0;
    let c2 = q[1].cos();
    let m11 = MASS * lc * lc + i + MASS * (L * L + lc * lc + 2.0 * L * lc * c2) + i;
    let m12 = MASS * (lc * lc + L * lc * c2) + i;
    let m22 = MASS * lc * lc + i;
    DMatrix::from_row_slice(2, 2, &[m11, m12, m12, m22])
}

fn closed_form_c(q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let h = -MASS * L * (L / 2.0) * q[1].sin();
    DMatrix::from_row_slice(2, 2, &[h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0])
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

#[test]
fn two_link_reads_as_the_paper_arm() {
    let m = two_link();
    assert_eq!(m.dof(), 2);
    assert_eq!(m.joint_names(), ["joint1", "joint2"]);
    assert_eq!(m.effort_limits(), [6.0, 6.0]);
    assert_eq!(m.ee.link, "ee_link");
    assert_eq!(m.ee.sphere_radius, Some(0.02));
    for j in &m.joints {
        assert_eq!(j.inertia.mass, 5.0);
        assert!((j.inertia.inertia[(2, 2)] - MASS * L * L / 12.0).abs() < 1e-15);
    }
}

#[test]
fn mass_coriolis_gravity_match_closed_form() {
    let m = two_link();
    let mut d = Data::new(&m);
    let mut rng = Rng(7);
    for _ in 0..200 {
        let q = rng.vec(2, -3.0, 3.0);
        let qd = rng.vec(2, -5.0, 5.0);
        let mm = model::crba(&m, &mut d, &q).clone();
        assert!(max_abs(&(&mm - closed_form_m(&q))) < 1e-10, "M at {q:?}");
        let c = model::coriolis_matrix(&m, &mut d, &q, &qd).clone();
        assert!(
            max_abs(&(&c - closed_form_c(&q, &qd))) < 1e-10,
            "C at {q:?} {qd:?}"
        );
        let g = model::gravity_torques(&m, &mut d, &q);
        assert!(g.amax() < 1e-10, "G must vanish for vertical axes, got {g}");
    }
}

/// `½ Σ (m v·v + ω·I ω)` over the two rods, from each rod's COM velocity
/// and angular velocity written out for the planar arm (COM at `L/2` along
/// each rod, vertical axes, so `ω·I ω = I_zz ω²`).
fn closed_form_kinetic_energy(q: &[f64], qd: &[f64]) -> f64 {
    let lc = L / 2.0;
    let izz = MASS * L * L / 12.0;
    let (s1, c1) = q[0].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let (w1, w2) = (qd[0], qd[0] + qd[1]);
    let v1 = [-lc * s1 * w1, lc * c1 * w1];
    let v2 = [-L * s1 * w1 - lc * s12 * w2, L * c1 * w1 + lc * c12 * w2];
    let dot = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    0.5 * (MASS * dot(v1) + izz * w1 * w1) + 0.5 * (MASS * dot(v2) + izz * w2 * w2)
}

#[test]
fn kinetic_energy_matches_the_sum_over_the_links() {
    let m = two_link();
    let mut d = Data::new(&m);
    let mut rng = Rng(23);
    for _ in 0..200 {
        let q = rng.vec(2, -3.0, 3.0);
        let qd = rng.vec(2, -5.0, 5.0);
        let got = model::kinetic_energy(&m, &mut d, &q, &qd);
        let want = closed_form_kinetic_energy(&q, &qd);
        assert!(
            (got - want).abs() < 1e-12,
            "T at {q:?} {qd:?}: {got} ≠ {want}"
        );
    }
}

#[test]
fn forward_kinematics_at_paper_start() {
    let m = two_link();
    let mut d = Data::new(&m);
    model::forward_kinematics(&m, &mut d, &[0.08211, 1.897]);
    // The paper prints four decimals, truncated: (0.29978, 0.49990) here.
    assert!(
        (d.ee_position.x - 0.2997).abs() < 1e-4,
        "x = {}",
        d.ee_position.x
    );
    assert!(
        (d.ee_position.y - 0.4999).abs() < 1e-4,
        "y = {}",
        d.ee_position.y
    );
    assert!(d.ee_position.z.abs() < 1e-12);
    // And exactly the closed form x = l1 cos q1 + l2 cos(q1 + q2), y likewise.
    let (q1, q2) = (0.08211f64, 1.897f64);
    assert!((d.ee_position.x - (L * q1.cos() + L * (q1 + q2).cos())).abs() < 1e-12);
    assert!((d.ee_position.y - (L * q1.sin() + L * (q1 + q2).sin())).abs() < 1e-12);
}

#[test]
fn jacobian_matches_finite_differences() {
    for m in [two_link(), three_link()] {
        let n = m.dof();
        let mut d = Data::new(&m);
        let mut rng = Rng(11);
        for _ in 0..50 {
            let q = rng.vec(n, -3.0, 3.0);
            model::ee_jacobian(&m, &mut d, &q);
            let j = d.jacobian.clone();
            for k in 0..n {
                let h = 1e-6;
                let mut qp = q.clone();
                qp[k] += h;
                let mut qm = q.clone();
                qm[k] -= h;
                model::forward_kinematics(&m, &mut d, &qp);
                let xp = d.ee_position;
                model::forward_kinematics(&m, &mut d, &qm);
                let xm = d.ee_position;
                let fd = (xp - xm) / (2.0 * h);
                assert!((fd - j.column(k)).amax() < 1e-8, "column {k} at {q:?}");
            }
        }
    }
}

/// `Ṁ − 2C` is skew-symmetric; Ṁ by central differences along q̇.
#[test]
fn m_dot_minus_two_c_is_skew() {
    for m in [two_link(), three_link()] {
        let n = m.dof();
        let mut d = Data::new(&m);
        let mut rng = Rng(3);
        for _ in 0..50 {
            let q = rng.vec(n, -3.0, 3.0);
            let qd = rng.vec(n, -4.0, 4.0);
            let h = 1e-6;
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let mp = model::crba(&m, &mut d, &qp).clone();
            let mm = model::crba(&m, &mut d, &qm).clone();
            let mdot = (mp - mm) / (2.0 * h);
            let c = model::coriolis_matrix(&m, &mut d, &q, &qd).clone();
            let s = mdot - c * 2.0;
            let sym = &s + s.transpose();
            assert!(max_abs(&sym) < 1e-6, "Ṁ − 2C not skew at {q:?}: {sym}");
            assert!(max_abs(&s) > 1e-3 || qd.iter().all(|v| v.abs() < 1e-3));
        }
    }
}

/// Three algorithms, one answer: CRBA vs the Jacobian-sum mass matrix,
/// RNEA vs `M q̈ + C q̇ + G`.
#[test]
fn rnea_crba_and_coriolis_agree() {
    for m in [two_link(), three_link()] {
        let n = m.dof();
        let mut d = Data::new(&m);
        let mut rng = Rng(5);
        for _ in 0..100 {
            let q = rng.vec(n, -3.0, 3.0);
            let qd = rng.vec(n, -4.0, 4.0);
            let qdd = rng.vec(n, -10.0, 10.0);
            let crba = model::crba(&m, &mut d, &q).clone();
            let jac = model::mass_matrix_from_jacobians(&m, &mut d, &q).clone();
            assert!(max_abs(&(&crba - &jac)) < 1e-12);
            let c = model::coriolis_matrix(&m, &mut d, &q, &qd).clone();
            let g = model::gravity_torques(&m, &mut d, &q).clone();
            let tau = model::rnea(&m, &mut d, &q, &qd, &qdd).clone();
            let expect = &crba * nalgebra::DVector::from_row_slice(&qdd)
                + c * nalgebra::DVector::from_row_slice(&qd)
                + g;
            assert!((tau - expect).amax() < 1e-10);
        }
    }
}

/// A tilted arm feels gravity: RNEA's G(q) is the gradient of the potential.
#[test]
fn gravity_is_gradient_of_potential_when_axes_are_horizontal() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/three_link_planar.urdf"
    ))
    .unwrap()
    .replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 1 0"/>"#);
    let m = Model::from_urdf_str(&text, None).unwrap();
    let mut d = Data::new(&m);
    let potential = |d: &mut Data, q: &[f64]| {
        model::forward_kinematics(&m, d, q);
        (0..m.dof())
            .map(|i| m.joints[i].inertia.mass * 9.81 * d.com[i].z)
            .sum::<f64>()
    };
    let q = [0.3, -0.7, 1.1];
    let g = model::gravity_torques(&m, &mut d, &q).clone();
    assert!(g.amax() > 1.0, "gravity must act: {g}");
    for k in 0..3 {
        let h = 1e-6;
        let mut qp = q;
        qp[k] += h;
        let mut qm = q;
        qm[k] -= h;
        let fd = (potential(&mut d, &qp) - potential(&mut d, &qm)) / (2.0 * h);
        assert!((fd - g[k]).abs() < 1e-6, "joint {k}: {fd} vs {}", g[k]);
    }
}

fn err(text: &str) -> ModelError {
    Model::from_urdf_str(text, None).unwrap_err()
}

const GOOD_LINK: &str = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#;

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="6" velocity="1"/></joint>"#
    )
}

fn link(name: &str) -> String {
    GOOD_LINK.replace(r#"name="a""#, &format!(r#"name="{name}""#))
}

#[test]
fn malformed_urdfs_give_errors_naming_the_problem() {
    // Not XML at all.
    assert!(matches!(
        err("this is not xml <<<"),
        ModelError::Parse { .. }
    ));
    // Truncated document.
    assert!(matches!(
        err(r#"<robot name="r"><link name="a">"#),
        ModelError::Parse { .. }
    ));
    // Empty robot.
    assert!(matches!(
        err(r#"<robot name="r"></robot>"#),
        ModelError::Parse { .. } | ModelError::NoMovingJoint
    ));
    // Unsupported joint type.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("slide", "planar", "a", "b")
    ));
    assert_eq!(
        e,
        ModelError::UnsupportedJoint {
            joint: "slide".into(),
            kind: "planar".into()
        }
    );
    assert!(e.to_string().contains("slide"));
    // Branching tree.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}{}{}</robot>"#,
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "a", "c")
    ));
    assert!(
        matches!(&e, ModelError::AmbiguousTip { candidates } if candidates == &["b", "c"]),
        "{e}"
    );
    // Unknown link.
    let e = err(&format!(
        r#"<robot name="r">{}{}</robot>"#,
        link("a"),
        joint("j1", "revolute", "a", "ghost")
    ));
    assert!(
        matches!(e, ModelError::UnknownLink { ref link, .. } if link == "ghost"),
        "{e}"
    );
    // Moving link without inertial.
    let e = err(&format!(
        r#"<robot name="r">{}<link name="b"/>{}</robot>"#,
        link("a"),
        joint("j1", "revolute", "a", "b")
    ));
    assert_eq!(
        e,
        ModelError::MissingInertial {
            link: "b".into(),
            joint: "j1".into()
        }
    );
    // Disconnected link.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}{}</robot>"#,
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "revolute", "a", "b")
    ));
    assert!(matches!(e, ModelError::NotSerialChain { .. }), "{e}");
    // Zero axis.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("j1", "revolute", "a", "b").replace(r#"xyz="0 0 1""#, r#"xyz="0 0 0""#)
    ));
    assert!(matches!(e, ModelError::BadAxis { .. }), "{e}");
    // Lower limit above upper.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("j1", "revolute", "a", "b").replace(r#"lower="-1""#, r#"lower="2""#)
    ));
    assert!(matches!(e, ModelError::BadLimits { .. }), "{e}");
    // Negative mass / indefinite inertia.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b").replace(r#"izz="1""#, r#"izz="-5""#),
        joint("j1", "revolute", "a", "b")
    ));
    assert!(
        matches!(e, ModelError::BadInertia { ref link, .. } if link == "b"),
        "{e}"
    );
    // A number that is not a number.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("j1", "revolute", "a", "b").replace(r#"upper="1""#, r#"upper="abc""#)
    ));
    assert!(
        matches!(&e, ModelError::BadNumber { element, attribute, value, .. }
            if element == "joint `j1`" && attribute == "<limit upper>" && value == "abc"),
        "{e}"
    );
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b").replace(r#"<mass value="1""#, "<mass value=\"abc\""),
        joint("j1", "revolute", "a", "b")
    ));
    assert!(
        matches!(&e, ModelError::BadNumber { element, attribute, .. }
            if element == "link `b`" && attribute == "<mass value>"),
        "{e}"
    );
    assert!(e.to_string().contains("`abc` is not a number"), "{e}");
    // A joint type URDF does not have: named, with the types listed.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("j1", "hinge", "a", "b")
    ));
    assert!(
        matches!(&e, ModelError::UnknownJointType { joint, kind, line: 1 } if joint == "j1" && kind == "hinge"),
        "{e}"
    );
    assert!(e.to_string().contains("prismatic"), "{e}");
    // A loop: a → b → a.
    let e = err(&format!(
        r#"<robot name="r">{}{}{}{}</robot>"#,
        link("a"),
        link("b"),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a")
    ));
    assert!(matches!(e, ModelError::NotSerialChain { .. }), "{e}");
    // Missing file.
    assert!(matches!(
        Model::from_urdf_file("/no/such/robot.urdf"),
        Err(ModelError::Io { .. })
    ));
}

#[test]
fn fixed_joints_fold_mass_into_the_parent_body() {
    // A 1 kg point mass on a fixed joint 0.5 m out on the last link of the 2-link arm.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/two_link_planar.urdf"))
        .unwrap()
        .replace(
            r#"<link name="ee_link">"#,
            r#"<link name="ee_link"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        );
    let m = Model::from_urdf_str(&text, None).unwrap();
    let body = &m.joints[1].inertia;
    assert!((body.mass - 6.0).abs() < 1e-12);
    assert!((body.com.x - (5.0 * 0.25 + 0.5) / 6.0).abs() < 1e-12);
    // Izz about the new COM: rod + point, parallel axis.
    let c = body.com.x;
    let izz = MASS * L * L / 12.0 + MASS * (0.25 - c).powi(2) + 1.0 * (0.5 - c).powi(2);
    assert!((body.inertia[(2, 2)] - izz).abs() < 1e-12);
}

/// A branch off the chain (`jb`, revolute, limits [0.3, 1]) and one on
/// the last link (`jp`, prismatic, limits [−0.5, −0.1]), with a heavy link
/// each; the same arm with the branches written as fixed joints at the
/// locked values (0 clamped: 0.3 rad and −0.1 m).
fn arm_with_branches(fixed: bool) -> String {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    let heavy = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.2 0.03 -0.01"/><mass value="2"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>"#
        )
    };
    let branches = if fixed {
        r#"<joint name="jb" type="fixed"><origin xyz="0.1 0.05 0" rpy="0 0 0.3"/><parent link="link1"/><child link="lb"/></joint>
           <joint name="jp" type="fixed"><origin xyz="0.1 0 0.02"/><parent link="link2"/><child link="lp"/></joint>"#
    } else {
        r#"<joint name="jb" type="revolute"><origin xyz="0.1 0.05 0"/><parent link="link1"/><child link="lb"/><axis xyz="0 0 1"/><limit lower="0.3" upper="1" effort="1" velocity="1"/></joint>
           <joint name="jp" type="prismatic"><origin xyz="0.2 0 0.02"/><parent link="link2"/><child link="lp"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="-0.1" effort="1" velocity="1"/></joint>"#
    };
    base.replace(
        "</robot>",
        &format!("{}{}{branches}</robot>", heavy("lb"), heavy("lp")),
    )
}

#[test]
fn a_tree_loads_as_the_chain_to_its_tip_with_the_branches_locked_as_rigid_mass() {
    let tree =
        Model::from_urdf_str_with_tip(&arm_with_branches(false), None, Some("ee_link")).unwrap();
    let folded =
        Model::from_urdf_str_with_tip(&arm_with_branches(true), None, Some("ee_link")).unwrap();
    assert_eq!(tree.joint_names(), ["joint1", "joint2"]);
    assert_eq!(
        tree.locked,
        [
            LockedJoint {
                name: "jb".into(),
                value: 0.3
            },
            LockedJoint {
                name: "jp".into(),
                value: -0.1
            },
        ]
    );
    assert!(folded.locked.is_empty());
    // The branches' mass is there: heavier than the bare arm.
    assert!((tree.joints[0].inertia.mass - 7.0).abs() < 1e-12);
    assert!((tree.joints[1].inertia.mass - 7.0).abs() < 1e-12);
    let (mut a, mut b) = (Data::new(&tree), Data::new(&folded));
    for q in [[0.1, 0.7], [-1.2, 2.3], [2.9, -0.4]] {
        let qd = [0.3, -0.8];
        let m1 = adpsim::model::crba(&tree, &mut a, &q).clone();
        let m2 = adpsim::model::crba(&folded, &mut b, &q).clone();
        assert!((m1 - m2).abs().max() < 1e-12);
        let t1 = adpsim::model::rnea(&tree, &mut a, &q, &qd, &[0.5, 0.2]).clone();
        let t2 = adpsim::model::rnea(&folded, &mut b, &q, &qd, &[0.5, 0.2]).clone();
        assert!(
            (t1 - t2).abs().max() < 1e-12,
            "gravity and Coriolis of the branches"
        );
        adpsim::model::forward_kinematics(&tree, &mut a, &q);
        adpsim::model::forward_kinematics(&folded, &mut b, &q);
        assert!((a.ee_position - b.ee_position).norm() < 1e-14);
    }
    // The branches' visuals ride on their bodies (none here: no <visual>).
    assert_eq!(tree.visuals.len(), folded.visuals.len());
}

#[test]
fn the_tip_is_the_one_obvious_end_or_must_be_chosen() {
    // A fixed frame on the base (as UR descriptions ship it) is no candidate:
    // the end with the most moving joints above it is the tip.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/two_link_planar.urdf"))
        .unwrap()
        .replace(
            "</robot>",
            r#"<link name="base"/><joint name="base_fixed" type="fixed"><parent link="base_link"/><child link="base"/></joint></robot>"#,
        );
    let m = Model::from_urdf_str(&text, None).unwrap();
    assert_eq!(m.ee.link, "ee_link");
    // Two ends with as many moving joints: the error lists them.
    let e = Model::from_urdf_str(&arm_with_branches(false), None).unwrap_err();
    assert!(
        matches!(&e, ModelError::AmbiguousTip { candidates } if candidates == &["ee_link", "lb", "lp"]),
        "{e}"
    );
    // A tip that is not there: named, with the candidates.
    let e = Model::from_urdf_str_with_tip(&text, None, Some("tool0")).unwrap_err();
    assert!(
        matches!(&e, ModelError::UnknownTip { tip, candidates } if tip == "tool0" && candidates == &["ee_link"]),
        "{e}"
    );
    // A tip part-way up the chain: the chain ends there.
    let m = Model::from_urdf_str_with_tip(&text, None, Some("link2")).unwrap();
    assert_eq!(m.joint_names(), ["joint1", "joint2"]);
    let m = Model::from_urdf_str_with_tip(&text, None, Some("link1")).unwrap();
    assert_eq!(m.joint_names(), ["joint1"]);
    assert_eq!(
        m.locked,
        [LockedJoint {
            name: "joint2".into(),
            value: 0.0
        }]
    );
}

/// The Christoffel-consistent `C` is the one factorisation with
/// `C(q, x) y = C(q, y) x`; a spatial arm tells it from the others (a
/// planar one does not).
#[test]
fn coriolis_of_arm7_has_symmetric_christoffel_symbols() {
    let m = Model::from_urdf_file_with_tip(
        concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm7.urdf"),
        Some("tool"),
    )
    .unwrap();
    let mut d = Data::new(&m);
    let mut rng = Rng(11);
    for _ in 0..50 {
        let q = rng.vec(7, -2.0, 2.0);
        let x = rng.vec(7, -2.0, 2.0);
        let y = rng.vec(7, -2.0, 2.0);
        let cx = model::coriolis_matrix(&m, &mut d, &q, &x).clone();
        let cy = model::coriolis_matrix(&m, &mut d, &q, &y).clone();
        let diff = cx * nalgebra::DVector::from_vec(y) - cy * nalgebra::DVector::from_vec(x);
        assert!(
            diff.iter().all(|v| v.abs() < 1e-12),
            "C(q, x) y − C(q, y) x = {diff}"
        );
    }
}

/// `gravity_acts` is false exactly when `G(q) ≡ 0`: every revolute axis
/// along gravity and every slide normal to it (the planar arms lying flat),
/// or no gravity at all.
#[test]
fn gravity_acts_exactly_when_some_axis_is_not_aligned_with_it() {
    let mut flat = two_link();
    assert!(!model::gravity_acts(&flat));
    for g in [[0.0, 0.0, -1.0], [0.0, 0.0, 3.0]] {
        flat.gravity = nalgebra::Vector3::from(g);
        assert!(!model::gravity_acts(&flat), "axes along {g:?}");
    }
    flat.gravity = nalgebra::Vector3::zeros();
    assert!(!model::gravity_acts(&flat));
    // Tilt gravity off the axes: G(q) ≠ 0 at some q.
    flat.gravity = nalgebra::Vector3::new(0.0, -9.81, 0.0);
    assert!(model::gravity_acts(&flat));
    let arm7 = Model::from_urdf_file_with_tip(
        concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm7.urdf"),
        Some("tool"),
    )
    .unwrap();
    assert!(model::gravity_acts(&arm7));
}

/// Nested locked branches, and a branch off a link that sits in its body
/// at an offset: `jb` (revolute about z, locked at 0.3) carries `jc`
/// (revolute about y, limits [0.2, 0.5]: locked at 0.2), and `jd`
/// (revolute about z, locked at −0.4) hangs off `ee_link`, 0.5 m out on
/// link 2's body. Each locked link must sit where the poses compose:
/// `lc` at `T_b R_z(0.3) T_c R_y(0.2)`, `ld` at `T(0.5, 0, 0) T_d
/// R_z(−0.4)`. The reference writes each as one fixed joint straight off
/// its chain link with that pose worked out here (rpy `(0, 0.2, 0.3)`: URDF's
/// `R_z(yaw) R_y(pitch) R_x(roll)`), so it folds no nesting and no offset.
#[test]
fn nested_branches_and_branches_off_an_offset_link_fold_at_their_composed_poses() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    let heavy = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.2 0.03 -0.01"/><mass value="2"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>"#
        )
    };
    let links = format!("{}{}{}", heavy("lb"), heavy("lc"), heavy("ld"));
    let tree = r#"
        <joint name="jb" type="revolute"><origin xyz="0.1 0.05 0"/><parent link="link1"/><child link="lb"/><axis xyz="0 0 1"/><limit lower="0.3" upper="1" effort="1" velocity="1"/></joint>
        <joint name="jc" type="revolute"><origin xyz="0.15 0 0.01"/><parent link="lb"/><child link="lc"/><axis xyz="0 1 0"/><limit lower="0.2" upper="0.5" effort="1" velocity="1"/></joint>
        <joint name="jd" type="revolute"><origin xyz="0.05 0.02 0"/><parent link="ee_link"/><child link="ld"/><axis xyz="0 0 1"/><limit lower="-1" upper="-0.4" effort="1" velocity="1"/></joint>"#;
    let (cx, cy) = (0.1 + 0.15 * 0.3f64.cos(), 0.05 + 0.15 * 0.3f64.sin());
    let flat = format!(
        r#"
        <joint name="jb" type="fixed"><origin xyz="0.1 0.05 0" rpy="0 0 0.3"/><parent link="link1"/><child link="lb"/></joint>
        <joint name="jc" type="fixed"><origin xyz="{cx:?} {cy:?} 0.01" rpy="0 0.2 0.3"/><parent link="link1"/><child link="lc"/></joint>
        <joint name="jd" type="fixed"><origin xyz="0.55 0.02 0" rpy="0 0 -0.4"/><parent link="link2"/><child link="ld"/></joint>"#
    );
    let load = |branches: &str| {
        let text = base.replace("</robot>", &format!("{links}{branches}</robot>"));
        Model::from_urdf_str_with_tip(&text, None, Some("ee_link")).unwrap()
    };
    let (tree, flat) = (load(tree), load(&flat));
    let locked: Vec<(String, f64)> = tree
        .locked
        .iter()
        .map(|l| (l.name.clone(), l.value))
        .collect();
    assert_eq!(
        locked,
        [("jb".into(), 0.3), ("jc".into(), 0.2), ("jd".into(), -0.4)]
    );
    // Link 1's 5 kg with lb and lc; link 2's with ld.
    for (b, mass) in [(0, 9.0), (1, 7.0)] {
        let (t, f) = (&tree.joints[b].inertia, &flat.joints[b].inertia);
        assert!((t.mass - mass).abs() < 1e-12, "body {b}: {}", t.mass);
        assert!(
            (t.com - f.com).norm() < 1e-12,
            "body {b}: {} vs {}",
            t.com,
            f.com
        );
        assert!(
            (t.inertia - f.inertia).abs().max() < 1e-12,
            "body {b}: {} vs {}",
            t.inertia,
            f.inertia
        );
    }
    let (mut a, mut b) = (Data::new(&tree), Data::new(&flat));
    for q in [[0.1, 0.7], [-1.2, 2.3]] {
        let m1 = adpsim::model::crba(&tree, &mut a, &q).clone();
        let m2 = adpsim::model::crba(&flat, &mut b, &q).clone();
        assert!((m1 - m2).abs().max() < 1e-12);
    }
}
