//! Links touching the surface through their URDF `<collision>` shapes
//! (`robot.link_collisions`), on both plants, against the statics of law
//! (48): a one-joint arm pushed by a constant torque leans a sphere on its
//! link against the wall and comes to rest where the torque balances the
//! surface's force.

use adpsim::model::{Convex, Geometry, Model};
use adpsim::plant::{
    AnalyticConfig, AnalyticPlant, Plant, PlantConfig, RapierConfig, RapierPlant, Surface,
};
use std::sync::Arc;

/// Distance of the link's contact shape from the joint axis, m.
const ARM: f64 = 0.3;
/// Radius of the link's contact sphere, m.
const R_LINK: f64 = 0.02;
/// Radius of the tip's ball, m.
const R_TIP: f64 = 0.01;
/// The wall: the face at `x0 − r_tip` = 0.1 m.
const X0: f64 = 0.11;
/// Surface stiffness, N/m (no surface damping: the joint's damps).
const G_E: f64 = 200.0;
/// Constant joint torque, N·m.
const TAU: f64 = 1.0;

/// One revolute joint about z at the origin; the link along x carries
/// `shape` (a `<geometry>` body) at `(ARM, 0, 0)`, and the tip link, 0.5 m
/// out, the end-effector ball. Joint damping 2 N·m·s/rad settles the arm.
fn urdf(shape: &str) -> String {
    format!(
        r#"<robot name="lean">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.25 0 0"/><mass value="1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="{ARM} 0 0"/><geometry>{shape}</geometry></collision>
  </link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
    <dynamics damping="2"/>
  </joint>
  <link name="tip">
    <collision><geometry><sphere radius="{R_TIP}"/></geometry></collision>
  </link>
  <joint name="tip_joint" type="fixed">
    <origin xyz="0.5 0 0"/><parent link="arm"/><child link="tip"/>
  </joint>
</robot>"#
    )
}

fn model(shape: &str) -> Arc<Model> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/meshes");
    Arc::new(Model::from_urdf_str(&urdf(shape), Some(std::path::Path::new(dir))).unwrap())
}

fn config(link_collisions: bool) -> PlantConfig {
    PlantConfig {
        control_period: 1e-3,
        torque_limit: vec![10.0],
        surface: Some(Surface::wall(X0, G_E, 0.0)),
        q0: vec![1.0],
        qd0: vec![0.0],
        joint_friction: Vec::new(),
        link_collisions,
    }
}

/// Rest angle of the sphere's arm: the torque balances the moment of the
/// surface force `G_E δ` at the sphere's deepest point `(ARM cos θ − r,
/// ARM sin θ)`, `δ = face − (ARM cos θ − r)`: `τ = ARM sin θ · G_E δ`.
/// Found by bisection (the moment grows with θ over the bracket).
fn rest_angle() -> f64 {
    let face = X0 - R_TIP;
    rest_where(|th| ARM * th.sin() * G_E * (face - (ARM * th.cos() - R_LINK)) - TAU)
}

/// The angle in [1, 1.5] rad where the moment excess `g` (rising with θ)
/// crosses zero, by bisection.
fn rest_where(g: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (1.0f64, 1.5f64);
    assert!(g(lo) < 0.0 && g(hi) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

/// Push with `TAU` for 3 s (the damped arm settles in about 1 s).
fn settle(plant: &mut dyn Plant) -> adpsim::plant::Observation {
    for _ in 0..3000 {
        plant.step(&[TAU]).unwrap();
    }
    plant.observation().clone()
}

fn plants(m: &Arc<Model>, links: bool) -> Vec<Box<dyn Plant>> {
    vec![
        Box::new(AnalyticPlant::new(m.clone(), config(links), AnalyticConfig::default()).unwrap()),
        Box::new(RapierPlant::new(m.clone(), config(links), RapierConfig::default()).unwrap()),
    ]
}

#[test]
fn the_collision_shapes_are_read_and_the_tip_ball_is_not_one_of_them() {
    let m = model(&format!(r#"<sphere radius="{R_LINK}"/>"#));
    assert_eq!(m.ee.sphere_radius, Some(R_TIP));
    assert_eq!(m.collisions.len(), 1, "{:?}", m.collisions);
    let c = &m.collisions[0];
    assert_eq!((c.link.as_str(), c.body), ("arm", Some(0)));
    assert!((c.origin.translation.vector - nalgebra::Vector3::new(ARM, 0.0, 0.0)).norm() < 1e-15);
    assert_eq!(c.geometry, Geometry::Sphere { radius: R_LINK });
    let shapes = adpsim::model::link_shapes(&m).unwrap();
    assert_eq!(shapes[0].shape, Convex::Sphere { radius: R_LINK });
}

#[test]
fn a_link_leaning_on_the_wall_rests_where_the_torque_balances_the_surface_force() {
    let m = model(&format!(r#"<sphere radius="{R_LINK}"/>"#));
    let th = rest_angle();
    let depth = (X0 - R_TIP) - (ARM * th.cos() - R_LINK);
    for mut plant in plants(&m, true) {
        let o = settle(plant.as_mut());
        let name = plant.name();
        // The predicted rest angle's error in penetration: ARM sin θ Δθ.
        let err = ARM * th.sin() * (o.q[0] - th);
        eprintln!(
            "{name}: q = {:.6} rad (law {th:.6}), depth {depth:.5} m, error {err:.2e} m",
            o.q[0]
        );
        // The analytic plant is the law itself, settled to round-off. On
        // Rapier the plate rides the spring `G_E` behind a soft contact of
        // stiffness `m (2π f)²` (m the plate's mass, f the contact
        // frequency), which sinks the link further by `F / (m (2π f)²)`:
        // within twice that.
        let rc = RapierConfig::default();
        let contact_k = rc.plate_mass * (2.0 * std::f64::consts::PI * rc.contact_frequency).powi(2);
        let tol = if name == "analytic" {
            1e-9
        } else {
            2.0 * G_E * depth / contact_k
        };
        assert!(err.abs() < tol, "{name}: {err:.3e} m ≥ {tol:.1e} m");
        assert!(o.qd[0].abs() < 1e-4, "{name}: still moving, {}", o.qd[0]);
        assert_eq!(o.link_contacts, Some(1), "{name}: body 0 touches");
        // The tip's force sensor feels none of it: the tip is off the wall.
        assert!(!o.contact, "{name}");
        assert_eq!(o.force.x, 0.0, "{name}");
    }
}

#[test]
fn without_link_collisions_the_link_passes_the_wall_and_nothing_is_reported() {
    let m = model(&format!(r#"<sphere radius="{R_LINK}"/>"#));
    for mut plant in plants(&m, false) {
        assert_eq!(plant.observation().link_contacts, None);
        let o = settle(plant.as_mut());
        // Nothing stops the link: the arm turns past the rest angle until
        // the tip's ball meets the wall.
        assert!(o.q[0] > rest_angle() + 0.05, "{}: {}", plant.name(), o.q[0]);
        assert_eq!(o.link_contacts, None);
    }
}

/// A mesh collides as its convex hull: the unit cube's STL, scaled, leans
/// exactly as the `<box>` of the same size (the hull of a box's corners is
/// the box), on both plants.
#[test]
fn a_mesh_collides_as_its_convex_hull() {
    let boxed = model(r#"<box size="0.04 0.04 0.04"/>"#);
    let meshed = model(r#"<mesh filename="cube.stl" scale="0.04 0.04 0.04"/>"#);
    assert!(matches!(
        adpsim::model::link_shapes(&meshed).unwrap()[0].shape,
        Convex::Hull { ref points } if points.len() >= 8
    ));
    let rest: Vec<f64> = [&boxed, &meshed]
        .iter()
        .flat_map(|m| plants(m, true))
        .map(|mut p| {
            let o = settle(p.as_mut());
            assert_eq!(o.link_contacts, Some(1), "{}", p.name());
            o.q[0]
        })
        .collect();
    let [box_analytic, box_rapier, mesh_analytic, mesh_rapier] = rest[..] else {
        unreachable!()
    };
    eprintln!(
        "box {box_analytic:.6} / {box_rapier:.6}, mesh {mesh_analytic:.6} / {mesh_rapier:.6}"
    );
    // The analytic plant takes the same deepest corner either way.
    assert!((box_analytic - mesh_analytic).abs() < 1e-12);
    // Rapier's contact differs between a box and a polyhedron (its contact
    // points and their count): each within 0.5 % of the penetration of the
    // law's rest, as the sphere's.
    // The law at the cube's deepest corner: centre `ARM (cos θ, sin θ)`,
    // half side h; the corner `−h (cos θ + sin θ)` along x and
    // `h (cos θ − sin θ)` along y from it (0 < θ < π/2).
    let h = 0.02;
    let face = X0 - R_TIP;
    let corner = |th: f64| {
        let (s, c) = th.sin_cos();
        (ARM * c - h * (c + s), ARM * s + h * (c - s))
    };
    let th = rest_where(|th| {
        let (x, y) = corner(th);
        y * G_E * (face - x) - TAU
    });
    assert!(
        (box_analytic - th).abs() < 1e-9,
        "{box_analytic} vs the law's {th}"
    );
    let depth = face - corner(th).0;
    for q in [box_rapier, mesh_rapier] {
        let err = ARM * th.sin() * (q - th);
        assert!(err.abs() < 5e-3 * depth, "{err:.2e} m of {depth:.4} m");
    }
}

#[test]
fn a_collision_mesh_that_is_missing_is_an_error_naming_the_link_and_the_file() {
    let m = model(r#"<mesh filename="nowhere.stl"/>"#);
    for links in [false, true] {
        let a = AnalyticPlant::new(m.clone(), config(links), AnalyticConfig::default());
        let r = RapierPlant::new(m.clone(), config(links), RapierConfig::default());
        if links {
            for e in [a.err().unwrap().to_string(), r.err().unwrap().to_string()] {
                assert!(e.contains("`arm`") && e.contains("nowhere.stl"), "{e}");
            }
        } else {
            // Without link collisions the shapes are never read.
            assert!(a.is_ok() && r.is_ok());
        }
    }
}

/// A slide pushes its link's sphere into the wall: at rest the push equals
/// the surface force, `G_E δ = f` (the point Jacobian of a prismatic joint
/// is its axis).
#[test]
fn a_sliding_link_pressed_on_the_wall_rests_at_the_laws_depth() {
    let text = format!(
        r#"<robot name="slide">
  <link name="base"/>
  <link name="carriage">
    <inertial><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <collision><origin xyz="0 0.1 0"/><geometry><sphere radius="{R_LINK}"/></geometry></collision>
  </link>
  <joint name="s" type="prismatic">
    <origin xyz="0.3 0 0"/><parent link="base"/><child link="carriage"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
    <dynamics damping="20"/>
  </joint>
  <link name="tip"><collision><geometry><sphere radius="{R_TIP}"/></geometry></collision></link>
  <joint name="t" type="fixed"><origin xyz="0.2 0 0"/><parent link="carriage"/><child link="tip"/></joint>
</robot>"#
    );
    let m = Arc::new(Model::from_urdf_str(&text, None).unwrap());
    let push = 2.0;
    // The sphere's deepest point starts at 0.3 − 0.17 − r = 0.11 m, a
    // centimetre from the face at 0.1 m.
    let depth = push / G_E;
    let rest = (X0 - R_TIP) - depth - (0.3 - R_LINK);
    let mut cfg = config(true);
    cfg.q0 = vec![-0.17];
    for mut plant in [
        Box::new(AnalyticPlant::new(m.clone(), cfg.clone(), AnalyticConfig::default()).unwrap())
            as Box<dyn Plant>,
        Box::new(RapierPlant::new(m.clone(), cfg.clone(), RapierConfig::default()).unwrap()),
    ] {
        for _ in 0..3000 {
            plant.step(&[-push]).unwrap();
        }
        let o = plant.observation();
        let err = o.q[0] - rest;
        eprintln!(
            "{}: q = {:.9} m (law {rest:.9}), error {err:.2e} m",
            plant.name(),
            o.q[0]
        );
        let rc = RapierConfig::default();
        let contact_k = rc.plate_mass * (2.0 * std::f64::consts::PI * rc.contact_frequency).powi(2);
        let tol = if plant.name() == "analytic" {
            1e-9
        } else {
            2.0 * push / contact_k
        };
        assert!(err.abs() < tol, "{}: {err:.2e} m", plant.name());
        assert_eq!(o.link_contacts, Some(1));
    }
}
