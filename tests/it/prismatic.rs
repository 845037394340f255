//! Prismatic joints on the chain, against Pinocchio: a spatial arm with a
//! slide between two revolute joints and a locked prismatic finger
//! (fixture made by `tests/fixtures/make_prismatic_fixture.py`), plus the
//! identities that need no fixture.

use adpsim::model::{self, Data, JointKind, Model};
use nalgebra::{DMatrix, DVector};

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/prismatic_arm.urdf"
);
const FIXTURE: &str = include_str!("../fixtures/prismatic_pinocchio.json");

fn arm() -> Model {
    Model::from_urdf_file_with_tip(URDF, Some("tool")).unwrap()
}

fn vec(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vec).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn the_model_of_an_arm_with_a_slide_equals_pinocchios() {
    let m = arm();
    assert_eq!(m.joint_names(), ["j1", "slide", "j3"]);
    assert_eq!(m.joints[1].kind, JointKind::Prismatic);
    assert_eq!(m.joints[1].limits, Some((-0.2, 0.4)));
    assert_eq!(m.locked.len(), 1);
    assert_eq!(m.locked[0].value, 0.01);
    let fx: serde_json::Value = serde_json::from_str(FIXTURE).unwrap();
    let mut d = Data::new(&m);
    let mut worst = [0.0f64; 6];
    for case in fx["cases"].as_array().unwrap() {
        let (q, qd, qdd) = (vec(&case["q"]), vec(&case["qd"]), vec(&case["qdd"]));
        let mm = model::crba(&m, &mut d, &q).clone();
        worst[0] = worst[0].max((mm - mat(&case["mass_matrix"])).abs().max());
        let g = model::gravity_torques(&m, &mut d, &q).clone();
        worst[1] = worst[1].max((g - DVector::from(vec(&case["gravity"]))).abs().max());
        let c = model::coriolis_matrix(&m, &mut d, &q, &qd).clone() * DVector::from(qd.clone());
        worst[2] = worst[2].max(
            (c - DVector::from(vec(&case["velocity_product"])))
                .abs()
                .max(),
        );
        let tau = model::rnea(&m, &mut d, &q, &qd, &qdd).clone();
        worst[3] = worst[3].max((tau - DVector::from(vec(&case["rnea"]))).abs().max());
        model::ee_jacobian(&m, &mut d, &q);
        let p = vec(&case["tool_position"]);
        worst[4] = worst[4].max(
            (d.ee_position - nalgebra::Vector3::from_column_slice(&p))
                .abs()
                .max(),
        );
        let j = mat(&case["jacobian"]);
        worst[5] = worst[5].max((&d.jacobian - j.rows(0, 3)).abs().max());
    }
    eprintln!(
        "max |ours − Pinocchio|: M {:.1e}, G {:.1e}, C q̇ {:.1e}, RNEA {:.1e}, x {:.1e}, J {:.1e}",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]
    );
    for (what, w) in ["M", "G", "C qd", "RNEA", "tool position", "Jacobian"]
        .iter()
        .zip(worst)
    {
        assert!(w < 1e-9, "{what}: {w:e}");
    }
}

#[test]
fn with_a_slide_the_dynamics_keep_their_identities() {
    let m = arm();
    let mut d = Data::new(&m);
    let q = [0.4, 0.15, -0.7];
    let qd = [0.8, -0.3, 1.1];
    // Ṁ − 2C is skew-symmetric (Ṁ by central differences along q̇).
    let h = 1e-6;
    let at = |s: f64, d: &mut Data| {
        let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
        model::crba(&m, d, &qs).clone()
    };
    let mdot = (at(h, &mut d) - at(-h, &mut d)) / (2.0 * h);
    let c = model::coriolis_matrix(&m, &mut d, &q, &qd).clone();
    let s = &mdot - &c * 2.0;
    assert!((&s + s.transpose()).abs().max() < 1e-7, "{s}");
    // The Jacobian is the derivative of the tip position, slide included.
    model::ee_jacobian(&m, &mut d, &q);
    let j = d.jacobian.clone();
    for k in 0..3 {
        let mut qp = q;
        let mut qm = q;
        qp[k] += h;
        qm[k] -= h;
        model::forward_kinematics(&m, &mut d, &qp);
        let xp = d.ee_position;
        model::forward_kinematics(&m, &mut d, &qm);
        let fd = (xp - d.ee_position) / (2.0 * h);
        assert!((fd - j.column(k)).abs().max() < 1e-8, "column {k}");
    }
    // Kinetic energy ½ q̇ᵀ M q̇ equals the bodies' own ½ m v² + ½ ωᵀ I ω:
    // the mass matrix assembled from the body Jacobians.
    let mj = model::mass_matrix_from_jacobians(&m, &mut d, &q).clone();
    let mc = model::crba(&m, &mut d, &q).clone();
    assert!((mj - mc).abs().max() < 1e-12);
}

/// The arm with its slide on a plant, gravity along −z, moving from a
/// state with every joint in motion under a torque on each revolute joint
/// and a force on the slide.
fn slide_run(kind: adpsim::plant::PlantKind, substeps: usize) -> Vec<Vec<f64>> {
    let s = adpsim::scenario::Scenario::from_toml_str(
        "",
        &[
            format!("robot.urdf={URDF}"),
            "robot.tip=tool".into(),
            "robot.q0=[0.3, 0.1, -0.4]".into(),
            "robot.qd0=[0.5, 0.2, -0.3]".into(),
            "surface.enabled=false".into(),
            format!("rapier.substeps={substeps}"),
            "rapier.solver_iterations=1".into(),
        ],
    )
    .unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    let mut plant = adpsim::setup::build_plant(&s, kind, &m).unwrap();
    // 1 N·m, 15 N along the slide (against gravity's pull on it), 0.5 N·m.
    let tau = [1.0, 15.0, 0.5];
    let mut q = Vec::new();
    for _ in 0..400 {
        plant.step(&tau).unwrap();
        q.push(plant.observation().q.clone());
    }
    q
}

/// Regression: the Rapier plant refused a prismatic joint on the chain.
/// Now it slides the joint by a force pair along its axis, and its
/// trajectory converges on the analytic plant's at first order in the
/// physics step (semi-implicit Euler): halving the step halves the
/// difference, which a wrong force (direction, point, sign) would not do.
#[test]
fn the_rapier_plant_slides_a_prismatic_joint_as_the_model_says() {
    use adpsim::plant::PlantKind;
    let a = slide_run(PlantKind::Analytic, 1);
    let diff = |r: &[Vec<f64>]| {
        r.iter()
            .zip(&a)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
            .fold(0.0f64, f64::max)
    };
    let (e4, e8, e16) = (
        diff(&slide_run(PlantKind::Rapier, 4)),
        diff(&slide_run(PlantKind::Rapier, 8)),
        diff(&slide_run(PlantKind::Rapier, 16)),
    );
    eprintln!("max |q_rapier − q_analytic| over 0.4 s: {e4:.3e}, {e8:.3e}, {e16:.3e}");
    for (coarse, fine) in [(e4, e8), (e8, e16)] {
        let ratio = fine / coarse;
        assert!(
            (0.35..0.65).contains(&ratio),
            "first order: ratio {ratio} ({coarse} → {fine})"
        );
    }
    // The slide moved: the test does not pass on a still joint.
    let travel = (a.last().unwrap()[1] - 0.1).abs();
    assert!(travel > 0.01, "slide travel {travel} m");
}

/// A planar slide against its closed form, through the planar algorithms
/// (every axis along z or in the plane): a telescoping arm, turning about
/// z by `θ` (a hub of inertia `I_1` about its axis) and sliding a link of
/// mass `m_2` (centre `c` past the slide, inertia `I_2`) out along its
/// turned x by `r`. With `ρ = r + c` and gravity `g = (g_x, g_y, 0)` in the
/// plane: `M = diag(I_1 + I_2 + m_2 ρ², m_2)`, `C q̇ = (2 m_2 ρ ṙ θ̇, −m_2 ρ
/// θ̇²)` (the slide's Coriolis and centripetal terms), `G = (m_2 ρ (g_x sin θ
/// − g_y cos θ), −m_2 (g_x cos θ + g_y sin θ))` (`∂V/∂q` of `V = −Σ m g·p`).
#[test]
fn a_planar_telescoping_arm_has_the_closed_form_dynamics() {
    let (m1, i1, m2, c, i2) = (3.0, 0.1, 1.5, 0.2, 0.02);
    let urdf = format!(
        r#"<robot name="telescope">
  <link name="base"/>
  <link name="hub"><inertial><mass value="{m1}"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="{i1}"/></inertial></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="hub"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="boom"><inertial><origin xyz="{c} 0 0"/><mass value="{m2}"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="{i2}"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="hub"/><child link="boom"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="10" velocity="1"/></joint>
  <link name="tip"/>
  <joint name="t" type="fixed"><origin xyz="0.5 0 0"/><parent link="boom"/><child link="tip"/></joint>
</robot>"#
    );
    let mut m = Model::from_urdf_str(&urdf, None).unwrap();
    let (gx, gy) = (1.0, -9.81);
    m.gravity = nalgebra::Vector3::new(gx, gy, 0.0);
    assert!(model::is_planar(&m));
    assert!(matches!(m.joints[1].kind, JointKind::Prismatic));
    let mut d = Data::new(&m);
    for (q, qd, qdd) in [
        ([0.7f64, 0.3], [-1.3, 0.5], [0.9, 0.2]),
        ([-2.2, 0.6], [2.0, -1.0], [0.1, -0.7]),
    ] {
        let (th, r) = (q[0], q[1]);
        let (s, co) = th.sin_cos();
        let rho = r + c;
        let mass = DMatrix::from_row_slice(2, 2, &[i1 + i2 + m2 * rho * rho, 0.0, 0.0, m2]);
        let crba = model::crba(&m, &mut d, &q).clone();
        assert!((&crba - &mass).amax() < 1e-12, "M {crba} vs {mass}");
        let bias = DVector::from_row_slice(&[
            2.0 * m2 * rho * qd[1] * qd[0] + m2 * rho * (gx * s - gy * co),
            -m2 * rho * qd[0] * qd[0] - m2 * (gx * co + gy * s),
        ]);
        let tau = model::rnea(&m, &mut d, &q, &qd, &qdd).clone();
        let want = &mass * DVector::from_row_slice(&qdd) + &bias;
        assert!((&tau - &want).amax() < 1e-12, "τ {tau} vs {want}");
    }
}
