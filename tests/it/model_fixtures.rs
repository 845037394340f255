//! The model against an independent rigid-body library: Pinocchio's values
//! for the shipped arms, stored once in `tests/fixtures/arm7_pinocchio.json`
//! by `tests/fixtures/make_arm7_fixture.py` (no Python at test time).
//!
//! `arm7` is a tree (hand, two prismatic fingers, fixed flange and tool
//! frames); loaded with the tip `tool`, its fingers are locked at 0 and fold
//! into joint 7's body, which is the reduction the script asks of Pinocchio
//! (`buildReducedModel`). The two-link arm is the sanity anchor.

use adpsim::model::{self, Data, LockedJoint, Model, ModelError};
use adpsim::setup::{resolve_urdf, SetupError};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Deserialize;

/// Agreement required of every quantity (absolute; M in kg·m², torques in
/// N·m, positions in m, Jacobians in m/rad).
const TOL: f64 = 1e-9;

#[derive(Deserialize)]
struct Fixture {
    pinocchio: String,
    arms: Vec<Arm>,
}

#[derive(Deserialize)]
struct Arm {
    name: String,
    urdf: String,
    tip: String,
    joints: Vec<String>,
    locked: Vec<Locked>,
    gravity: [f64; 3],
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Locked {
    name: String,
    value: f64,
}

#[derive(Deserialize)]
struct Case {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    gravity: Vec<f64>,
    coriolis: Vec<Vec<f64>>,
    nle: Vec<f64>,
    rnea: Vec<f64>,
    tip_position: [f64; 3],
    tip_rotation: [[f64; 3]; 3],
    tip_jacobian: Vec<Vec<f64>>,
}

fn fixture() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/arm7_pinocchio.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let (r, c) = (rows.len(), rows[0].len());
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

fn rotation(rows: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| rows[i][j])
}

/// The larger of two differences; NaN (a non-finite result) wins.
fn worse(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

fn max_abs<'a>(it: impl IntoIterator<Item = &'a f64>) -> f64 {
    it.into_iter().fold(0.0f64, |a, v| worse(a, v.abs()))
}

/// Largest difference per quantity over all cases of one arm.
#[derive(Default, Debug)]
struct Worst {
    mass_matrix: f64,
    gravity: f64,
    coriolis: f64,
    nle: f64,
    rnea: f64,
    tip_position: f64,
    tip_rotation: f64,
    jacobian_linear: f64,
    jacobian_angular: f64,
}

impl Worst {
    fn entries(&self) -> [(&'static str, f64); 9] {
        [
            ("M", self.mass_matrix),
            ("G", self.gravity),
            ("C", self.coriolis),
            ("C qd + G", self.nle),
            ("RNEA", self.rnea),
            ("tip position", self.tip_position),
            ("tip rotation", self.tip_rotation),
            ("J linear", self.jacobian_linear),
            ("J angular", self.jacobian_angular),
        ]
    }
}

/// Our model's values against Pinocchio's at every case of `arm`.
fn compare(arm: &Arm, model: &Model) -> Worst {
    let n = model.dof();
    let mut d = Data::new(model);
    let mut w = Worst::default();
    // The tip's rotation is compared as the change from the zero pose,
    // R(q) R(0)ᵀ, which does not depend on how the fixed frames between the
    // last joint and the tip are split (the model keeps only the tip point).
    let zero = vec![0.0; n];
    model::forward_kinematics(model, &mut d, &zero);
    let body_zero = d.body_rotation[model.ee.body];
    let tip_zero = rotation(&arm.cases[0].tip_rotation);
    assert!(
        arm.cases[0].q.iter().all(|v| *v == 0.0),
        "{}: the first case must be the zero pose",
        arm.name
    );
    for (k, c) in arm.cases.iter().enumerate() {
        let at = || format!("{} case {k} q = {:?}", arm.name, c.q);
        let m = model::crba(model, &mut d, &c.q).clone();
        w.mass_matrix = worse(w.mass_matrix, max_abs(&(m - matrix(&c.mass_matrix))));
        let g = model::gravity_torques(model, &mut d, &c.q).clone();
        w.gravity = worse(
            w.gravity,
            max_abs(&(g - DVector::from_vec(c.gravity.clone()))),
        );
        let cm = model::coriolis_matrix(model, &mut d, &c.q, &c.qd).clone();
        w.coriolis = worse(w.coriolis, max_abs(&(cm - matrix(&c.coriolis))));
        let nle = model::bias_torques(model, &mut d, &c.q, &c.qd).clone();
        w.nle = worse(w.nle, max_abs(&(nle - DVector::from_vec(c.nle.clone()))));
        let tau = model::rnea(model, &mut d, &c.q, &c.qd, &c.qdd).clone();
        w.rnea = worse(w.rnea, max_abs(&(tau - DVector::from_vec(c.rnea.clone()))));

        model::ee_jacobian(model, &mut d, &c.q);
        let p = d.ee_position - Vector3::from(c.tip_position);
        w.tip_position = worse(w.tip_position, max_abs(p.iter()));
        let ours = d.body_rotation[model.ee.body] * body_zero.transpose();
        let theirs = rotation(&c.tip_rotation) * tip_zero.transpose();
        w.tip_rotation = worse(w.tip_rotation, max_abs((ours - theirs).iter()));
        let jac = matrix(&c.tip_jacobian);
        assert_eq!(jac.shape(), (6, n), "{}", at());
        w.jacobian_linear = worse(w.jacobian_linear, max_abs(&(&d.jacobian - jac.rows(0, 3))));
        // The angular rows are the world joint axes up to the tip's body.
        let angular = DMatrix::from_fn(3, n, |i, j| {
            if j <= model.ee.body {
                d.joint_axis[j][i]
            } else {
                0.0
            }
        });
        w.jacobian_angular = worse(w.jacobian_angular, max_abs(&(angular - jac.rows(3, 3))));
    }
    w
}

fn load(arm: &Arm) -> Model {
    let path = format!("{}/{}", env!("CARGO_MANIFEST_DIR"), arm.urdf);
    let model = Model::from_urdf_file_with_tip(&path, Some(&arm.tip))
        .unwrap_or_else(|e| panic!("{}: {e}", arm.name));
    assert_eq!(model.joint_names(), arm.joints, "{}: joints", arm.name);
    let locked: Vec<LockedJoint> = arm
        .locked
        .iter()
        .map(|l| LockedJoint {
            name: l.name.clone(),
            value: l.value,
        })
        .collect();
    assert_eq!(model.locked, locked, "{}: locked joints", arm.name);
    assert_eq!(model.ee.link, arm.tip);
    assert_eq!(model.gravity, Vector3::from(arm.gravity), "{}", arm.name);
    model
}

#[test]
fn shipped_arms_match_pinocchio() {
    let fx = fixture();
    assert!(
        fx.arms.iter().any(|a| a.name == "arm7"),
        "the fixture must hold arm7"
    );
    let mut failures = Vec::new();
    for arm in &fx.arms {
        let model = load(arm);
        let w = compare(arm, &model);
        println!(
            "{} vs Pinocchio {} ({} cases), max |difference|:",
            arm.name,
            fx.pinocchio,
            arm.cases.len()
        );
        for (what, v) in w.entries() {
            println!("  {what:<13} {v:.3e}");
            if v.is_nan() || v >= TOL {
                failures.push(format!("{}: {what} differs by {v:e}", arm.name));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The comparison can fail: a model with one inertia entry changed, or a
/// flipped sign in the reference, is caught.
#[test]
fn the_comparison_catches_a_wrong_model() {
    let fx = fixture();
    let arm = fx.arms.iter().find(|a| a.name == "arm7").unwrap();
    let mut model = load(arm);
    model.joints[3].inertia.inertia[(0, 0)] += 1e-6;
    let w = compare(arm, &model);
    assert!(w.mass_matrix > 1e-7 && w.rnea > 1e-7, "{w:?}");
    let mut model = load(arm);
    model.joints[6].inertia.com.x += 1e-6;
    let w = compare(arm, &model);
    assert!(w.gravity > 1e-7 && w.coriolis > 1e-9, "{w:?}");
    let model = load(arm);
    let mut flipped = fixture();
    let arm = flipped.arms.iter_mut().find(|a| a.name == "arm7").unwrap();
    for c in &mut arm.cases {
        c.tip_jacobian[2][1] = -c.tip_jacobian[2][1];
    }
    assert!(compare(arm, &model).jacobian_linear > 1e-3);
}

#[test]
fn arm7_is_built_in_and_needs_its_tip() {
    let err = resolve_urdf("arm7", None).unwrap_err();
    match err {
        SetupError::Model(ModelError::AmbiguousTip { candidates }) => {
            assert_eq!(candidates, ["leftfinger", "rightfinger", "tool"]);
        }
        other => panic!("expected an ambiguous tip, got {other}"),
    }
    let m = resolve_urdf("arm7", Some("tool")).unwrap();
    assert_eq!(m.dof(), 7);
    assert_eq!(m.ee.link, "tool");
    assert_eq!(m.ee.sphere_radius, Some(0.01));
    assert_eq!(
        m.effort_limits(),
        [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    );
    let names: Vec<&str> = m.locked.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["finger_joint1", "finger_joint2"]);
    // Links 1–7 of Gaz et al. plus hand and fingers, welded base excluded.
    let mass: f64 = m.joints.iter().map(|j| j.inertia.mass).sum();
    let expected = 4.970684
        + 0.646926
        + 3.228604
        + 3.587895
        + 1.225946
        + 1.666555
        + 0.735522
        + 0.73
        + 2.0 * 0.015;
    assert!((mass - expected).abs() < 1e-12, "{mass}");
    // Every folded body inertia is positive definite.
    for j in &m.joints {
        let e = j.inertia.inertia.symmetric_eigenvalues();
        assert!(e.min() > 0.0, "{}: {e}", j.name);
    }
    // The built-in text is the file in urdf/.
    let file = Model::from_urdf_file_with_tip(
        concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/arm7.urdf"),
        Some("tool"),
    )
    .unwrap();
    assert_eq!(file.joint_names(), m.joint_names());
    // Franka's "ready" pose puts the TCP at (0.3069, 0, 0.4869) m.
    let mut d = Data::new(&m);
    let ready = [
        0.0,
        -std::f64::consts::FRAC_PI_4,
        0.0,
        -3.0 * std::f64::consts::FRAC_PI_4,
        0.0,
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_4,
    ];
    model::forward_kinematics(&m, &mut d, &ready);
    let p = d.ee_position;
    assert!(
        max_abs((p - Vector3::new(0.30689, 0.0, 0.48688)).iter()) < 1e-5,
        "{p}"
    );
}
