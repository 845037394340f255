//! A link inertia no rigid body can have is refused by name with its
//! principal moments, judged in the principal frame; `balance_inertia`
//! repairs it to the nearest physical one; a link of negligible mass off
//! the chain or welded to the world loads with a warning; the shipped
//! arms load as they are.

use adpsim::model::inertia_check::{self, MIN_MOMENT, RELATIVE_TOLERANCE};
use adpsim::model::{InertiaAction, InertiaFlaw, Model, ModelError, UrdfOptions};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn two_link() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
}

const ROD: &str = r#"<inertia ixx="0.0015625" ixy="0" ixz="0" iyy="0.10416666666666667" iyz="0" izz="0.10416666666666667"/>"#;

/// The two-link arm with link2's inertia tensor written as `m` (kg·m²).
fn with_link2(m: &Matrix3<f64>) -> String {
    let text = two_link();
    // link2's is the second of the two identical rods.
    let at = text.rfind(ROD).unwrap();
    format!(
        "{}{}{}",
        &text[..at],
        inertia_element(m),
        &text[at + ROD.len()..]
    )
}

fn inertia_element(m: &Matrix3<f64>) -> String {
    format!(
        r#"<inertia ixx="{:e}" ixy="{:e}" ixz="{:e}" iyy="{:e}" iyz="{:e}" izz="{:e}"/>"#,
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)]
    )
}

fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(a, b, c))
}

fn rot() -> Matrix3<f64> {
    *Rotation3::from_euler_angles(0.4, -0.9, 0.7).matrix()
}

/// `diag(a, b, c)` turned by [`rot`]: products of inertia, same moments.
fn rotated(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    rot() * diag(a, b, c) * rot().transpose()
}

fn load(text: &str) -> Result<Model, ModelError> {
    Model::from_urdf_str(text, None)
}

fn balanced(text: &str, tip: Option<&str>) -> Result<Model, ModelError> {
    Model::from_urdf_str_with_options(
        text,
        None,
        &UrdfOptions {
            tip: tip.map(str::to_string),
            balance_inertia: true,
            ..UrdfOptions::default()
        },
    )
}

#[test]
fn izz_above_ixx_plus_iyy_is_refused_naming_the_link_and_its_moments() {
    let e = load(&with_link2(&diag(0.1, 0.2, 0.5))).unwrap_err();
    assert_eq!(
        e,
        ModelError::BadInertia {
            link: "link2".into(),
            flaw: InertiaFlaw::Triangle {
                moments: [0.1, 0.2, 0.5]
            }
        }
    );
    assert_eq!(
        e.to_string(),
        "link `link2`: inertia is not physical: principal moments 0.1, 0.2, 0.5 kg·m² \
         break the triangle inequality (0.1 + 0.2 < 0.5); set robot.balance_inertia = true \
         (adpsim inspect: --balance-inertia) to repair it"
    );
}

#[test]
fn a_tensor_that_is_not_positive_definite_is_refused() {
    // A moment of 0 on a moving link (a rod of no thickness): the mass
    // matrix would be singular about that axis.
    let e = load(&with_link2(&diag(0.0, 0.1, 0.1))).unwrap_err();
    assert!(
        matches!(&e, ModelError::BadInertia { link, flaw: InertiaFlaw::NotPositive { definite: true, .. } } if link == "link2"),
        "{e}"
    );
    assert!(e.to_string().contains("not all positive"), "{e}");
    // A negative moment, hidden by products of inertia (every diagonal
    // entry positive).
    let neg = rotated(-0.01, 0.1, 0.1);
    assert!(neg.diagonal().iter().all(|v| *v > 0.0), "{neg}");
    let e = load(&with_link2(&neg)).unwrap_err();
    assert!(
        matches!(&e, ModelError::BadInertia { flaw: InertiaFlaw::NotPositive { moments, .. }, .. } if (moments[0] + 0.01).abs() < 1e-9),
        "{e}"
    );
    // A negative mass is its own error.
    let e =
        load(&two_link().replacen(r#"<mass value="5"/>"#, r#"<mass value="-5"/>"#, 1)).unwrap_err();
    assert_eq!(
        e,
        ModelError::NegativeMass {
            link: "link1".into(),
            mass: -5.0
        }
    );
}

#[test]
fn the_check_is_made_in_the_principal_frame() {
    // Valid moments 0.02, 0.03, 0.04 turned: products of inertia, accepted,
    // and the model keeps the tensor as written.
    let ok = rotated(0.02, 0.03, 0.04);
    assert!(
        [ok[(0, 1)], ok[(0, 2)], ok[(1, 2)]]
            .iter()
            .all(|v| v.abs() > 1e-4),
        "{ok}"
    );
    let m = load(&with_link2(&ok)).unwrap();
    assert!(m.inertia_warnings.is_empty());
    assert!((m.joints[1].inertia.inertia - ok).norm() < 1e-15);
    // Moments 0.01, 0.02, 0.05 turned: its diagonal satisfies the triangle
    // inequality (a check on the diagonal passes it), its moments do not.
    let bad = rotated(0.01, 0.02, 0.05);
    let d = bad.diagonal();
    assert!(
        d.x + d.y >= d.z && d.y + d.z >= d.x && d.x + d.z >= d.y,
        "{d}"
    );
    let e = load(&with_link2(&bad)).unwrap_err();
    match &e {
        ModelError::BadInertia {
            link,
            flaw: InertiaFlaw::Triangle { moments },
        } => {
            assert_eq!(link, "link2");
            for (got, want) in moments.iter().zip([0.01, 0.02, 0.05]) {
                assert!((got - want).abs() < 1e-12, "{moments:?}");
            }
        }
        other => panic!("{other}"),
    }
    // The same invalid diagonal turned by the <inertial><origin rpy>
    // instead: refused too (the rotation does not change the moments).
    let text = with_link2(&diag(0.01, 0.02, 0.05)).replacen(
        r#"<origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="1e-2""#,
        r#"<origin xyz="0.25 0 0" rpy="0.3 0.5 -0.2"/>
      <mass value="5"/>
      <inertia ixx="1e-2""#,
        1,
    );
    assert!(text.contains(r#"rpy="0.3 0.5 -0.2""#));
    assert!(matches!(
        load(&text),
        Err(ModelError::BadInertia { ref link, .. }) if link == "link2"
    ));
}

#[test]
fn balance_inertia_repairs_to_the_nearest_physical_tensor() {
    let (a, b, c) = (0.01, 0.02, 0.05);
    let m = balanced(&with_link2(&rotated(a, b, c)), None).unwrap();
    // The nearest (Frobenius) tensor with the triangle kept: the moments
    // projected onto the plane λ1 + λ2 = λ3, d/3 each along (1, 1, −1),
    // d = c − a − b; the principal axes kept.
    let d = c - a - b;
    let want = rotated(a + d / 3.0, b + d / 3.0, c - d / 3.0);
    let got = m.joints[1].inertia.inertia;
    assert!((got - want).norm() < 1e-15, "{got} vs {want}");
    assert_eq!(inertia_check::check(&got, true), Ok(()));
    assert_eq!(m.inertia_warnings.len(), 1);
    let w = &m.inertia_warnings[0];
    assert_eq!(
        (w.link.as_str(), w.action),
        ("link2", InertiaAction::Repaired)
    );
    assert!((w.largest_change - d / 3.0).abs() < 1e-15, "{w:?}");
    assert!((w.relative_change - d / 3.0 / c).abs() < 1e-12, "{w:?}");
    let text = w.to_string();
    assert!(
        text.contains("link `link2`") && text.contains("repaired"),
        "{text}"
    );
    assert!(text.contains("0.00666667 kg·m² (13.333 %"), "{text}");
    // Not positive definite: the zero moment raised to the floor,
    // 2 (RELATIVE_TOLERANCE Σ|λ| + MIN_MOMENT), the others kept.
    let m = balanced(&with_link2(&diag(0.0, 0.1, 0.1)), None).unwrap();
    let floor = 2.0 * (RELATIVE_TOLERANCE * 0.2 + MIN_MOMENT);
    let got = m.joints[1].inertia.inertia;
    assert!((got - diag(floor, 0.1, 0.1)).norm() < 1e-16, "{got}");
    assert_eq!(inertia_check::check(&got, true), Ok(()));
    // link1, physical, untouched to the bit.
    let plain = load(&two_link()).unwrap();
    assert_eq!(m.joints[0].inertia, plain.joints[0].inertia);
}

/// The two-link arm with a link `name` hanging from `parent` by a fixed
/// joint, of mass `mass` and a slightly non-positive tensor.
fn with_antenna(name: &str, parent: &str, mass: f64) -> String {
    two_link().replace(
        "</robot>",
        &format!(
            r#"<link name="{name}"><inertial><origin xyz="0.1 0 0.02"/><mass value="{mass:e}"/>
                 <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="-1e-14"/></inertial></link>
               <joint name="{name}_joint" type="fixed"><origin xyz="0.3 0 0"/><parent link="{parent}"/><child link="{name}"/></joint>
               </robot>"#
        ),
    )
}

fn with_tip(text: &str) -> Result<Model, ModelError> {
    Model::from_urdf_str_with_tip(text, None, Some("ee_link"))
}

#[test]
fn a_one_milligram_antenna_off_the_chain_loads_with_a_warning() {
    let m = with_tip(&with_antenna("antenna", "link2", 1e-6)).unwrap();
    assert_eq!(m.inertia_warnings.len(), 1, "{:?}", m.inertia_warnings);
    let w = &m.inertia_warnings[0];
    assert_eq!(
        (w.link.as_str(), w.action),
        ("antenna", InertiaAction::PointMass)
    );
    assert!((w.moving_mass - (10.0 + 1e-6)).abs() < 1e-12);
    let text = w.to_string();
    assert!(
        text.starts_with("link `antenna`: inertia is not physical"),
        "{text}"
    );
    assert!(text.contains("negligible"), "{text}");
    // It rides as a point mass 0.4 m out on link2's body: the body's
    // inertia about its com is the rod's plus the two masses' parallel
    // axis terms (about z: the x offsets only), and nothing of the
    // antenna's tensor.
    let plain = load(&two_link()).unwrap();
    let (m0, m1) = (5.0, 1e-6);
    let body = &m.joints[1].inertia;
    assert!((body.mass - (m0 + m1)).abs() < 1e-15);
    let c = (m0 * 0.25 + m1 * 0.4) / (m0 + m1);
    let izz =
        plain.joints[1].inertia.inertia[(2, 2)] + m0 * (0.25 - c).powi(2) + m1 * (0.4 - c).powi(2);
    assert!(
        (body.inertia[(2, 2)] - izz).abs() < 1e-15,
        "{}",
        body.inertia
    );
    // The same link at 0.5 kg, no longer negligible: refused by name,
    // repaired with balance_inertia.
    let heavy = with_antenna("antenna", "link2", 0.5);
    assert!(matches!(
        with_tip(&heavy),
        Err(ModelError::BadInertia { ref link, .. }) if link == "antenna"
    ));
    let m = balanced(&heavy, Some("ee_link")).unwrap();
    assert_eq!(m.inertia_warnings[0].action, InertiaAction::Repaired);
    // On the chain (ee_link, the tip, fixed to link2), even 1 mg is refused:
    // the chain is what the description is about.
    let on_chain = two_link().replace(
        r#"<link name="ee_link">"#,
        r#"<link name="ee_link"><inertial><mass value="1e-6"/><inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="-1e-14"/></inertial>"#,
    );
    assert!(matches!(
        load(&on_chain),
        Err(ModelError::BadInertia { ref link, .. }) if link == "ee_link"
    ));
}

#[test]
fn a_light_link_welded_to_the_world_loads_with_a_warning() {
    let m = with_tip(&with_antenna("mast", "base_link", 1e-6)).unwrap();
    assert_eq!(m.inertia_warnings.len(), 1);
    assert_eq!(m.inertia_warnings[0].action, InertiaAction::Unused);
    assert!(m.inertia_warnings[0]
        .to_string()
        .contains("welded to the world"));
    // 0.5 kg welded to the world: its inertia is wrong, and so refused.
    assert!(matches!(
        with_tip(&with_antenna("mast", "base_link", 0.5)),
        Err(ModelError::BadInertia { ref link, .. }) if link == "mast"
    ));
}

#[test]
fn the_shipped_arms_load_as_written() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "urdf") {
            continue;
        }
        let tip = path.ends_with("arm7.urdf").then_some("tool");
        let plain = Model::from_urdf_file_with_tip(&path, tip).unwrap();
        assert!(plain.inertia_warnings.is_empty(), "{path:?}");
        // Balancing changes nothing of a physical description, to the bit.
        let text = std::fs::read_to_string(&path).unwrap();
        let m = balanced(&text, tip).unwrap();
        assert!(m.inertia_warnings.is_empty(), "{path:?}");
        for (a, b) in plain.joints.iter().zip(&m.joints) {
            assert_eq!(a.inertia, b.inertia, "{path:?} {}", a.name);
        }
    }
}

#[cfg(feature = "cli")]
mod cli {
    use super::*;
    use crate::common::OutDir;
    use std::process::Command;

    fn adpsim() -> Command {
        Command::new(env!("CARGO_BIN_EXE_adpsim"))
    }

    #[test]
    fn run_refuses_then_repairs_and_records_the_repair() {
        let dir = OutDir::new("inertia", "run");
        std::fs::create_dir_all(&*dir).unwrap();
        let urdf = dir.join("bad.urdf");
        std::fs::write(&urdf, with_link2(&diag(0.01, 0.02, 0.05))).unwrap();
        let out = dir.join("out");
        let run = |extra: &[&str]| {
            adpsim()
                .args(["run", "--plant", "analytic", "--set"])
                .arg(format!("robot.urdf=\"{}\"", urdf.display()))
                .args([
                    "--set",
                    "timing.duration=0.02",
                    "--set",
                    "output.plots=false",
                ])
                .args(extra)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap()
        };
        let o = run(&[]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("link `link2`: inertia is not physical"),
            "{stderr}"
        );
        assert!(stderr.contains("robot.balance_inertia"), "{stderr}");
        let o = run(&["--set", "robot.balance_inertia=true"]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{stderr}");
        assert_eq!(
            stderr
                .lines()
                .filter(|l| l.starts_with("warning: link `link2`: inertia is not physical"))
                .count(),
            1,
            "{stderr}"
        );
        let p: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("provenance.json")).unwrap()).unwrap();
        let w = &p["inertia_warnings"][0];
        assert_eq!(w["link"], "link2");
        assert_eq!(w["action"], "repaired");
        assert_eq!(w["flaw"], "triangle");
        let d = 0.05 - 0.01 - 0.02;
        assert!(
            (w["largest_change"].as_f64().unwrap() - d / 3.0).abs() < 1e-15,
            "{w}"
        );
    }

    #[test]
    fn inspect_takes_balance_inertia_and_warns() {
        let dir = OutDir::new("inertia", "inspect");
        std::fs::create_dir_all(&*dir).unwrap();
        let urdf = dir.join("bad.urdf");
        std::fs::write(&urdf, with_link2(&diag(0.01, 0.02, 0.05))).unwrap();
        let o = adpsim().arg("inspect").arg(&urdf).output().unwrap();
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains("--balance-inertia"));
        let o = adpsim()
            .arg("inspect")
            .arg(&urdf)
            .arg("--balance-inertia")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{stderr}");
        assert!(stderr.contains("warning: link `link2`"), "{stderr}");
        // A clean description: no warning.
        let o = adpsim()
            .args(["inspect", "two_link_planar"])
            .output()
            .unwrap();
        assert!(o.status.success());
        assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
    }
}
