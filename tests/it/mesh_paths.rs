//! Where a URDF `<mesh filename>` is found: `package://` through
//! `ROS_PACKAGE_PATH` (given here as a value, never set in this process),
//! `robot.package_paths` and the folders above the URDF; `file://`;
//! relative paths; and, when it is nowhere, every place looked. A model
//! whose meshes are missing still loads (only rendering needs them).

use adpsim::model::{Geometry, Looked, Model, PackagePaths, Unresolved, Via};
use adpsim::scenario::Scenario;
use std::path::{Path, PathBuf};

/// A fresh temporary folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("adpsim-paths-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Write `path` (folders made), with `text`.
fn put(path: &Path, text: &str) -> PathBuf {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
    path.to_path_buf()
}

fn package_xml(name: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<package format=\"3\">\n  <name>{name}</name>\n  <version>1.0.0</version>\n</package>\n")
}

/// `a:b:…` as `ROS_PACKAGE_PATH` writes it.
fn joined(dirs: &[&Path]) -> String {
    std::env::join_paths(dirs).unwrap().into_string().unwrap()
}

#[test]
fn a_package_is_a_folder_named_so_in_a_ros_package_path_folder() {
    let d = tmp("ros-named");
    let (a, b) = (d.join("ws_a"), d.join("ws_b"));
    std::fs::create_dir_all(&a).unwrap();
    let file = put(&b.join("arm_description/meshes/link.stl"), "solid x\n");
    let p = PackagePaths::new(Some(&joined(&[&a, &b])), Vec::new());
    assert_eq!(p.ros_package_path, [a.clone(), b.clone()]);
    assert_eq!(
        p.resolve("package://arm_description/meshes/link.stl", None),
        Ok(file)
    );
    // Searched in order: the first folder holding the package wins.
    let first = put(&a.join("arm_description/meshes/link.stl"), "solid y\n");
    assert_eq!(
        p.resolve("package://arm_description/meshes/link.stl", None),
        Ok(first)
    );
}

#[test]
fn a_package_is_a_folder_below_whose_package_xml_names_it() {
    let d = tmp("ros-xml");
    let ws = d.join("ws");
    // Folder name and package name differ; the package lies two levels down.
    put(
        &ws.join("src/robots/arm-desc-1.2/package.xml"),
        &package_xml("arm_description"),
    );
    let file = put(
        &ws.join("src/robots/arm-desc-1.2/meshes/visual/base.dae"),
        "<COLLADA/>",
    );
    // Noise the crawl must not trip on: another package, a hidden folder
    // and an ignored one with the same name.
    put(&ws.join("src/other/package.xml"), &package_xml("other_pkg"));
    put(
        &ws.join("src/.hidden/package.xml"),
        &package_xml("arm_description"),
    );
    put(&ws.join("src/ignored/CATKIN_IGNORE"), "");
    put(
        &ws.join("src/ignored/pkg/package.xml"),
        &package_xml("arm_description"),
    );
    let p = PackagePaths::new(Some(ws.to_str().unwrap()), Vec::new());
    assert_eq!(
        p.resolve("package://arm_description/meshes/visual/base.dae", None),
        Ok(file)
    );
    let e = p
        .resolve("package://arm_description/meshes/absent.dae", None)
        .unwrap_err();
    assert_eq!(
        e.looked(),
        [Looked::NoFile {
            via: Via::RosPackagePath,
            path: ws.join("src/robots/arm-desc-1.2/meshes/absent.dae"),
        }],
        "only the real package is a candidate"
    );
}

#[test]
fn robot_package_paths_are_searched_after_ros_package_path() {
    let d = tmp("extra");
    let ros = d.join("ros");
    let extra = d.join("extra");
    let in_extra = put(&extra.join("gripper/meshes/finger.obj"), "v 0 0 0\n");
    std::fs::create_dir_all(&ros).unwrap();
    let p = PackagePaths::new(Some(ros.to_str().unwrap()), vec![extra.clone()]);
    assert_eq!(
        p.resolve("package://gripper/meshes/finger.obj", None),
        Ok(in_extra.clone())
    );
    // Without ROS_PACKAGE_PATH at all, too.
    let p = PackagePaths::new(None, vec![extra.clone()]);
    assert_eq!(
        p.resolve("package://gripper/meshes/finger.obj", None),
        Ok(in_extra)
    );
    // ROS_PACKAGE_PATH comes first.
    let in_ros = put(&ros.join("gripper/meshes/finger.obj"), "v 0 0 0\n");
    let p = PackagePaths::new(Some(ros.to_str().unwrap()), vec![extra]);
    assert_eq!(
        p.resolve("package://gripper/meshes/finger.obj", None),
        Ok(in_ros)
    );
}

#[test]
fn a_package_is_found_by_walking_up_from_the_urdf() {
    let d = tmp("walk-up");
    let urdf_dir = d.join("src/ur_description/urdf/inc");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    let file = put(&d.join("src/ur_description/meshes/base.stl"), "solid b\n");
    let p = PackagePaths::default();
    assert_eq!(
        p.resolve("package://ur_description/meshes/base.stl", Some(&urdf_dir)),
        Ok(file)
    );
    // An ancestor whose package.xml names the package counts too.
    let urdf_dir = d.join("checkout-7/urdf");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    put(
        &d.join("checkout-7/package.xml"),
        &package_xml("panda_description"),
    );
    let file = put(&d.join("checkout-7/meshes/hand.dae"), "<COLLADA/>");
    assert_eq!(
        p.resolve(
            "package://panda_description/meshes/hand.dae",
            Some(&urdf_dir)
        ),
        Ok(file)
    );
}

#[test]
fn file_uris_and_plain_paths() {
    let d = tmp("file");
    let abs = put(&d.join("meshes/a.stl"), "solid a\n");
    let p = PackagePaths::default();
    let uri = format!("file://{}", abs.display());
    assert_eq!(p.resolve(&uri, None), Ok(abs.clone()));
    assert_eq!(
        p.resolve(&uri, Some(Path::new("/elsewhere"))),
        Ok(abs.clone())
    );
    assert_eq!(p.resolve(abs.to_str().unwrap(), None), Ok(abs.clone()));
    // Relative: from the URDF's folder.
    let urdf_dir = d.join("urdf");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    assert_eq!(
        p.resolve("../meshes/a.stl", Some(&urdf_dir)),
        Ok(urdf_dir.join("../meshes/a.stl"))
    );
    assert_eq!(
        p.resolve("meshes/a.stl", Some(&d)),
        Ok(d.join("meshes/a.stl"))
    );
    let e = p.resolve("meshes/b.stl", Some(&d)).unwrap_err();
    assert_eq!(
        e.looked(),
        [Looked::NoFile {
            via: Via::UrdfFolder,
            path: d.join("meshes/b.stl")
        }]
    );
    let e = p.resolve(&format!("file://{}/nope.stl", d.display()), None);
    assert!(
        matches!(&e, Err(Unresolved::NotFound { looked }) if looked.len() == 1),
        "{e:?}"
    );
}

#[test]
fn not_found_lists_every_place_looked() {
    let d = tmp("nowhere");
    let (a, b, extra) = (d.join("a"), d.join("b"), d.join("extra"));
    for f in [&a, &b, &extra] {
        std::fs::create_dir_all(f).unwrap();
    }
    // In `b` the package exists but lacks the file.
    std::fs::create_dir_all(b.join("arm/meshes")).unwrap();
    let urdf_dir = d.join("robot/urdf");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    let p = PackagePaths::new(Some(&joined(&[&a, &b])), vec![extra.clone()]);
    let e = p
        .resolve("package://arm/meshes/link1.stl", Some(&urdf_dir))
        .unwrap_err();
    let no_pkg = |via, folder: &Path| Looked::NoPackage {
        via,
        folder: folder.to_path_buf(),
        package: "arm".into(),
    };
    assert_eq!(
        e.looked(),
        [
            no_pkg(Via::RosPackagePath, &a),
            Looked::NoFile {
                via: Via::RosPackagePath,
                path: b.join("arm/meshes/link1.stl")
            },
            no_pkg(Via::PackagePaths, &extra),
            no_pkg(Via::AboveUrdf, &urdf_dir),
        ]
    );
    let text = e.to_string();
    for place in [&a, &b.join("arm/meshes/link1.stl"), &extra, &urdf_dir] {
        assert!(
            text.contains(&place.display().to_string()),
            "{} not in: {text}",
            place.display()
        );
    }
    assert!(
        text.contains("ROS_PACKAGE_PATH") && text.contains("robot.package_paths"),
        "{text}"
    );
}

#[test]
fn malformed_uris_are_named_not_searched() {
    let p = PackagePaths::default();
    for uri in [
        "package://",
        "package://arm",
        "package:///meshes/a.stl",
        "http://example.org/a.stl",
        "",
    ] {
        assert!(
            matches!(p.resolve(uri, None), Err(Unresolved::BadUri { .. })),
            "{uri}"
        );
    }
}

#[test]
fn ros_package_path_values_are_split_like_ros_does() {
    let p = PackagePaths::new(Some("/opt/a::/opt/b:"), vec![PathBuf::new(), "x".into()]);
    assert_eq!(
        p.ros_package_path,
        [PathBuf::from("/opt/a"), PathBuf::from("/opt/b")]
    );
    assert_eq!(p.extra, [PathBuf::from("x")]);
    assert!(PackagePaths::new(None, Vec::new())
        .ros_package_path
        .is_empty());
    assert!(PackagePaths::new(Some(""), Vec::new())
        .ros_package_path
        .is_empty());
}

/// The two-link arm of `tests/fixtures/meshes/`, its visuals meshes.
fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/meshes")
        .join(name)
}

#[test]
fn a_model_records_each_mesh_resolved_or_where_it_looked() {
    let m = Model::from_urdf_file_with_packages(
        fixture("mesh_arm.urdf"),
        None,
        &PackagePaths::default(),
    )
    .unwrap();
    let meshes: Vec<(&str, &Result<PathBuf, Unresolved>)> = m
        .visuals
        .iter()
        .filter_map(|v| match &v.geometry {
            Geometry::Mesh {
                filename, resolved, ..
            } => Some((filename.as_str(), resolved)),
            _ => None,
        })
        .collect();
    assert_eq!(meshes.len(), 3, "{meshes:?}");
    for (filename, resolved) in &meshes {
        let path = resolved.as_ref().unwrap();
        assert!(path.is_file(), "{filename} → {}", path.display());
    }
    assert!(m.unresolved_meshes().is_empty());
}

#[test]
fn a_missing_mesh_does_not_stop_a_headless_load() {
    let packages = PackagePaths::new(Some("/no/such/ros/folder"), Vec::new());
    let m = Model::from_urdf_file_with_packages(fixture("missing_mesh.urdf"), None, &packages)
        .expect("a missing visual mesh is no load error");
    let missing = m.unresolved_meshes();
    assert_eq!(missing.len(), 1);
    let (link, filename, why) = missing[0];
    assert_eq!(link, "link2");
    assert_eq!(
        filename,
        "package://adpsim_no_such_package/meshes/link2.stl"
    );
    assert_eq!(
        why.looked().first().map(Looked::path),
        Some(Path::new("/no/such/ros/folder"))
    );
    // The scenario route loads it too.
    let s = Scenario::from_toml_str(
        "",
        &[format!(
            "robot.urdf=\"{}\"",
            fixture("missing_mesh.urdf").display()
        )],
    )
    .unwrap();
    assert_eq!(
        adpsim::setup::load_model(&s)
            .unwrap()
            .unresolved_meshes()
            .len(),
        1
    );
}

#[test]
fn the_scenario_key_robot_package_paths_is_searched() {
    let d = tmp("scenario");
    put(
        &d.join("pkgs/adpsim_no_such_package/meshes/link2.stl"),
        &std::fs::read_to_string(fixture("cube.stl")).unwrap(),
    );
    let urdf = fixture("missing_mesh.urdf");
    let s = Scenario::from_toml_str(
        &format!(
            "[robot]\nurdf = \"{}\"\npackage_paths = [\"{}\"]\n",
            urdf.display(),
            d.join("pkgs").display()
        ),
        &[],
    )
    .unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    assert!(
        m.unresolved_meshes().is_empty(),
        "{:?}",
        m.unresolved_meshes()
    );
    assert_eq!(adpsim::setup::package_paths(&s).extra, [d.join("pkgs")]);
    // An empty entry is refused with the key named.
    let e = Scenario::from_toml_str("", &["robot.package_paths=[\"\"]".into()]).unwrap_err();
    assert!(e.to_string().contains("robot.package_paths[0]"), "{e}");
}
