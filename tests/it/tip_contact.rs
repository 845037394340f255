//! The tip touches the surface with its link's own geometry (a box, a
//! mesh as its convex hull, …) on both plants, with no URDF edit; without
//! any, the error names the link and `robot.tip_radius`.

use crate::common;
use adpsim::model::{Convex, Model};
use adpsim::plant::tip::TipContact;
use adpsim::plant::{PlantConfig, PlantError, PlantKind, RapierConfig, RapierPlant, Surface};
use adpsim::scenario::Scenario;
use std::sync::Arc;

/// The paper's arm with its tip's sphere (collision and visual) replaced by
/// `geometry` (URDF text), both elements.
fn two_link_with_tip(geometry: &str) -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap();
    text.replace("<geometry><sphere radius=\"0.02\"/></geometry>", geometry)
}

/// A cube of side `2h` about the origin as an ASCII STL: 12 triangles.
fn cube_stl(h: f64) -> String {
    let v = |i: usize| {
        [
            if i & 1 == 0 { -h } else { h },
            if i & 2 == 0 { -h } else { h },
            if i & 4 == 0 { -h } else { h },
        ]
    };
    let faces = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let mut s = String::from("solid cube\n");
    for f in faces {
        for tri in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            s += "facet normal 0 0 0\nouter loop\n";
            for k in tri {
                let p = v(k);
                s += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
            }
            s += "endloop\nendfacet\n";
        }
    }
    s + "endsolid cube\n"
}

fn plant_config(model: &Model, surface: Option<Surface>) -> PlantConfig {
    PlantConfig {
        control_period: 5e-4,
        torque_limit: model.effort_limits(),
        surface,
        q0: vec![0.08211, 1.897],
        qd0: vec![0.0; 2],
        joint_friction: Vec::new(),
        link_collisions: false,
    }
}

/// A cube's reach against the wall's normal `+x` when the tip link is
/// turned by `θ` about z: `h (|cos θ| + |sin θ|)`, its corner's depth
/// below the tip's origin.
fn cube_reach(h: f64, theta: f64) -> f64 {
    h * (theta.cos().abs() + theta.sin().abs())
}

#[test]
fn a_tip_with_a_box_touches_with_the_box_and_reaches_its_corner() {
    let h = 0.02;
    let model = Model::from_urdf_str(
        &two_link_with_tip(&format!(
            "<geometry><box size=\"{} {} {}\"/></geometry>",
            2.0 * h,
            2.0 * h,
            2.0 * h
        )),
        None,
    )
    .unwrap();
    assert_eq!(model.ee.sphere_radius, None);
    let c = model
        .ee
        .contact
        .as_ref()
        .expect("the box is the tip's contact");
    assert_eq!(c.link, "ee_link");
    // It is not a link shape too.
    assert!(model.collisions.iter().all(|c| c.link != "ee_link"));
    let tip = TipContact::of(&model, &plant_config(&model, Some(Surface::default()))).unwrap();
    let theta = 0.08211 + 1.897;
    let want = cube_reach(h, theta);
    assert!((tip.reach - want).abs() < 1e-12, "{} vs {want}", tip.reach);
    assert!(matches!(
        tip.shape.unwrap().shape,
        Convex::Box { half } if half == nalgebra::Vector3::new(h, h, h)
    ));
}

#[test]
fn a_tip_without_geometry_is_refused_naming_the_link_and_tip_radius() {
    // No collision and no visual on the tip link.
    let mut text = two_link_with_tip("<geometry><sphere radius=\"0.02\"/></geometry>");
    let start = text.find("<link name=\"ee_link\">").unwrap();
    let end = start + text[start..].find("</link>").unwrap();
    text.replace_range(start..end, "<link name=\"ee_link\">");
    let model = Arc::new(Model::from_urdf_str(&text, None).unwrap());
    assert!(model.ee.sphere_radius.is_none() && model.ee.contact.is_none());
    // Free space is fine without one.
    assert!(RapierPlant::new(
        model.clone(),
        plant_config(&model, None),
        RapierConfig::default()
    )
    .is_ok());
    let err = RapierPlant::new(
        model.clone(),
        plant_config(&model, Some(Surface::default())),
        RapierConfig::default(),
    )
    .err()
    .expect("refused");
    assert!(matches!(err, PlantError::NoTipGeometry { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("`ee_link`") && text.contains("robot.tip_radius"),
        "{text}"
    );
    // The analytic plant refuses it the same way.
    let err = adpsim::plant::AnalyticPlant::new(
        model.clone(),
        plant_config(&model, Some(Surface::default())),
        Default::default(),
    )
    .err()
    .expect("refused");
    assert!(matches!(err, PlantError::NoTipGeometry { .. }), "{err}");
}

/// The paper's task with the tip's sphere replaced by `geometry`, on
/// `plant`: the run's summary and its final tip angle `q0 + q1` and mean
/// normal force over the last 5 s.
fn run_paper_with_tip(
    dir: &std::path::Path,
    geometry: &str,
    plant: PlantKind,
) -> (serde_json::Value, f64, f64) {
    std::fs::create_dir_all(dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(&urdf, two_link_with_tip(geometry)).unwrap();
    let s = Scenario::from_toml_str(
        &format!(
            "[robot]\nurdf = \"{}\"\nq0 = [0.08211, 1.897]\nqd0 = [0.0, 0.0]\n",
            urdf.display()
        ),
        &[],
    )
    .unwrap();
    let model = adpsim::setup::load_model(&s).unwrap();
    let ke = adpsim::setup::optimal_gain(&s).unwrap();
    let cancel = adpsim::sim::CancelToken::new();
    let run = adpsim::experiment::run_task(&s, plant, &model, ke, None, &cancel, None)
        .unwrap_or_else(|e| panic!("{plant:?}: {e}"));
    let rec = &run.result.record;
    let col = |name: &str| rec.names.iter().position(|n| n == name).unwrap();
    let (q0, q1, fx, t) = (col("q0"), col("q1"), col("fx"), col("t"));
    let last = rec.row(rec.rows() - 1);
    let t_end = last[t];
    let steady: Vec<f64> = (0..rec.rows())
        .map(|i| rec.row(i))
        .filter(|r| r[t] >= t_end - 5.0)
        .map(|r| r[fx])
        .collect();
    let f = steady.iter().sum::<f64>() / steady.len() as f64;
    (
        serde_json::to_value(&run.summary).unwrap(),
        last[q0] + last[q1],
        f,
    )
}

/// Both plants, a box tip and a mesh tip (an STL cube, read as its convex
/// hull): the law acts at the shape's deepest corner, which has moved
/// `Δr = h (|cos θ| + |sin θ|) − h (|cos θ0| + |sin θ0|)` further out than at
/// the start as the tip turned. The modifier's steady state `K_e1 x = −F`
/// with `F = G_E (x0 + Δr − x)` (`x` the point's normal coordinate) gives
/// `F = G_E (x0 + Δr) (−K_e1) / (G_E − K_e1)`, the law's prediction for a
/// ball scaled by `(x0 + Δr) / x0`, and the point's penetration
/// `x0 − G_E (x0 + Δr) / (G_E − K_e1)`.
#[test]
fn box_and_mesh_tips_press_with_their_corner_on_both_plants() {
    let out = common::OutDir::new("tip_contact", "press");
    let h = 0.02;
    std::fs::create_dir_all(&*out).unwrap();
    let stl = out.join("cube.stl");
    std::fs::write(&stl, cube_stl(h)).unwrap();
    let side = 2.0 * h;
    let shapes = [
        format!("<geometry><box size=\"{side} {side} {side}\"/></geometry>"),
        format!(
            "<geometry><mesh filename=\"{}\"/></geometry>",
            stl.display()
        ),
    ];
    let theta0 = 0.08211 + 1.897;
    for (k, geometry) in shapes.iter().enumerate() {
        for plant in [PlantKind::Analytic, PlantKind::Rapier] {
            let dir = out.join(format!("{k}-{plant:?}"));
            let (sum, theta, force) = run_paper_with_tip(&dir, geometry, plant);
            assert_eq!(sum["task"], "contact_held", "{k} {plant:?}: {sum}");
            let (x0, g_e, k1) = (0.0367, 1.0, sum["ke"][0].as_f64().unwrap());
            let dr = cube_reach(h, theta) - cube_reach(h, theta0);
            assert!(
                dr.abs() > 0.02 * x0,
                "the corner must move for the test to tell: {dr}"
            );
            let f_law = g_e * (x0 + dr) * (-k1) / (g_e - k1);
            // The force is the law's (Rapier: within its soft contact's give).
            assert!(
                (force - f_law).abs() < 0.005 * f_law,
                "{k} {plant:?}: steady force {force} vs {f_law} (a ball's: {})",
                g_e * x0 * (-k1) / (g_e - k1)
            );
            let pen = sum["steady_penetration_m"].as_f64().unwrap();
            let pen_law = x0 - g_e * (x0 + dr) / (g_e - k1);
            assert!(
                (pen - pen_law).abs() < 0.005 * pen_law,
                "{k} {plant:?}: point penetration {pen} vs {pen_law}"
            );
        }
    }
}

/// The force on the arm acts at the box's deepest corner, not at the
/// end-effector point: the paper's arm at rest, its cube tip pushed 5 mm
/// into a stiff wall, no torque, no gravity. Over one very short period
/// `q̈ = M⁻¹ J_cᵀ n G_E δ`, `J_c` the corner's point Jacobian, worked out
/// here from the joint frames (`z × (p_c − o_i)`), `δ` the corner's depth.
/// The point's Jacobian would give another `q̈` (the corner is 2.8 cm off
/// the point): with the law at the point the test fails by 2 %.
#[test]
fn the_law_pushes_the_arm_at_the_shapes_deepest_point() {
    use adpsim::model::Data;
    use adpsim::plant::{AnalyticConfig, AnalyticPlant, Plant};
    let h = 0.02;
    let side = 2.0 * h;
    let model = Arc::new(
        Model::from_urdf_str(
            &two_link_with_tip(&format!(
                "<geometry><box size=\"{side} {side} {side}\"/></geometry>"
            )),
            None,
        )
        .unwrap(),
    );
    let q0 = [0.08211, 1.897];
    let mut data = Data::new(&model);
    adpsim::model::forward_kinematics(&model, &mut data, &q0);
    let theta: f64 = q0[0] + q0[1];
    let p = data.ee_position;
    // The corner 5 mm into the material: the material the tip meets lies
    // the reach behind the surface's point (tip.rs), and the reach at q0 is
    // the corner's depth below the point, so the point sits 5 mm past the
    // surface's point.
    let depth = 0.005;
    let stiffness = 1000.0;
    let wall = Surface {
        point: [p.x + depth, 0.0, 0.0],
        stiffness,
        damping: 0.0,
        ..Surface::wall(0.0, stiffness, 0.0)
    };
    let period = 1e-6;
    let cfg = PlantConfig {
        control_period: period,
        ..plant_config(&model, Some(wall))
    };
    let mut plant = AnalyticPlant::new(model.clone(), cfg, AnalyticConfig::default()).unwrap();
    assert!(plant.observation().contact);
    let f = plant.observation().force.x;
    assert!((f - stiffness * depth).abs() < 1e-9, "{f}");
    plant.step(&[0.0, 0.0]).unwrap();
    let qdd: Vec<f64> = plant.observation().qd.iter().map(|v| v / period).collect();
    // The corner deepest along −x: the box's axes are the tip link's,
    // e1 = (cos θ, sin θ), e2 = (−sin θ, cos θ); the corner p + h (a e1 + b e2)
    // with a = −sgn cos θ, b = sgn sin θ has x = p_x − h (|cos θ| + |sin θ|).
    let (c, s) = (theta.cos(), theta.sin());
    let (a, b) = (-c.signum(), s.signum());
    let corner = nalgebra::Vector3::new(p.x + h * (a * c - b * s), p.y + h * (a * s + b * c), 0.0);
    assert!((corner.x - (p.x - h * (c.abs() + s.abs()))).abs() < 1e-15);
    let jn: Vec<f64> = (0..2)
        .map(|i| data.joint_axis[i].cross(&(corner - data.joint_origin[i])).x)
        .collect();
    let m = adpsim::model::crba(&model, &mut data, &q0).clone();
    let rhs = nalgebra::DVector::from_vec(jn.iter().map(|j| j * stiffness * depth).collect());
    let want = m.cholesky().unwrap().solve(&rhs);
    for i in 0..2 {
        assert!(
            (qdd[i] - want[i]).abs() < 1e-4 * want.amax(),
            "joint {i}: q̈ {} vs corner's {}",
            qdd[i],
            want[i]
        );
    }
}
