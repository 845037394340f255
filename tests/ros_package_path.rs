//! `ROS_PACKAGE_PATH` itself, read from the environment. This binary holds
//! one test and sets the variable before anything else runs in it, so no
//! other test can race with the change (the other tests of `package://`
//! resolution give the value as a parameter instead).

use adpsim::model::{Geometry, Model};

#[test]
fn package_uris_are_found_through_the_ros_package_path_variable() {
    let d = std::env::temp_dir().join(format!("adpsim-ros-env-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let (empty, ws) = (d.join("empty_ws"), d.join("ws"));
    std::fs::create_dir_all(&empty).unwrap();
    let mesh = ws.join("adpsim_no_such_package/meshes/link2.stl");
    std::fs::create_dir_all(mesh.parent().unwrap()).unwrap();
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/meshes/cube.stl"
        ),
        &mesh,
    )
    .unwrap();
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/meshes/missing_mesh.urdf"
    );
    // Without the variable the package is nowhere.
    std::env::remove_var("ROS_PACKAGE_PATH");
    assert_eq!(
        Model::from_urdf_file(urdf)
            .unwrap()
            .unresolved_meshes()
            .len(),
        1
    );
    let value = std::env::join_paths([&empty, &ws]).unwrap();
    std::env::set_var("ROS_PACKAGE_PATH", &value);
    let m = Model::from_urdf_file(urdf).unwrap();
    assert!(
        m.unresolved_meshes().is_empty(),
        "{:?}",
        m.unresolved_meshes()
    );
    let found = m.visuals.iter().find_map(|v| match &v.geometry {
        Geometry::Mesh { resolved, .. } => resolved.clone().ok(),
        _ => None,
    });
    assert_eq!(found, Some(mesh));
    std::env::remove_var("ROS_PACKAGE_PATH");
    let _ = std::fs::remove_dir_all(&d);
}
