//! Scenario files: the shipped paper scenario equals the built-in default,
//! overrides work, bad values are refused with the key named.

use adpsim::control::inner::InitialWeights;
use adpsim::scenario::{Scenario, ScenarioError};
use adpsim::setup::SetupError;

#[test]
fn shipped_paper_toml_equals_the_builtin_default() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml"))
            .unwrap();
    let s = Scenario::from_toml_str(&text, &[]).unwrap();
    assert_eq!(s, Scenario::default());
    // And the printed form round-trips.
    assert_eq!(
        Scenario::from_toml_str(&Scenario::default().to_toml(), &[]).unwrap(),
        Scenario::default()
    );
}

#[test]
fn defaults_are_the_papers_values() {
    let s = Scenario::default();
    assert_eq!(s.robot.q0, Some(vec![0.08211, 1.897]));
    // The bound comes from the URDF's effort limits: 6 N·m (Table 1).
    assert_eq!(s.robot.torque_limit, None);
    let m = adpsim::setup::load_model(&s).unwrap();
    assert_eq!(m.effort_limits(), [6.0, 6.0]);
    assert_eq!(
        (s.surface.x0, s.surface.stiffness, s.surface.damping),
        (0.0367, 1.0, 0.1)
    );
    assert_eq!(
        (s.critic.eta, s.critic.alpha_h, s.critic.q, s.critic.r),
        (0.6, 30.0, 200.0, 0.006)
    );
    assert_eq!(s.critic.centres, [-1.5, -0.5, -0.1, 0.0, 0.1, 0.5, 1.5]);
    assert_eq!((s.clik.kf, s.clik.rho), (30.0, 1e-6));
    assert_eq!(
        (s.reference.x_start, s.reference.u_d, s.reference.y),
        (0.3, -0.5, 0.5)
    );
    assert_eq!(s.timing.duration, 20.0);
}

#[test]
fn set_overrides_go_through_the_same_checks() {
    let s = Scenario::from_toml_str(
        "",
        &[
            "surface.stiffness=5".into(),
            "analytic.integrator=rk4".into(),
        ],
    )
    .unwrap();
    assert_eq!(s.surface.stiffness, 5.0);
    assert_eq!(s.analytic.integrator, adpsim::plant::Integrator::Rk4);
    let e = Scenario::from_toml_str("", &["surface.stiffness=-1".into()]).unwrap_err();
    assert!(
        matches!(e, ScenarioError::OutOfRange { ref key, .. } if key == "surface.stiffness"),
        "{e}"
    );
    let e = Scenario::from_toml_str("", &["nonsense".into()]).unwrap_err();
    assert!(matches!(e, ScenarioError::BadOverride { .. }), "{e}");
}

#[test]
fn unknown_keys_are_refused_with_a_suggestion() {
    let e = Scenario::from_toml_str("[surface]\nstifness = 2.0\n", &[]).unwrap_err();
    assert_eq!(
        e,
        ScenarioError::UnknownKey {
            key: "surface.stifness".into(),
            suggestion: Some("surface.stiffness".into())
        }
    );
    assert!(e.to_string().contains("did you mean `surface.stiffness`"));
    let e = Scenario::from_toml_str("[critc]\neta = 1.0\n", &[]).unwrap_err();
    assert!(
        matches!(e, ScenarioError::UnknownKey { ref suggestion, .. } if suggestion.as_deref() == Some("critic")),
        "{e}"
    );
    let e = Scenario::from_toml_str("", &["timing.contol_period=0.002".into()]).unwrap_err();
    assert!(e.to_string().contains("timing.control_period"), "{e}");
}

/// A table of bad values: each is refused, naming its key.
#[test]
fn bad_values_name_their_key() {
    let cases: &[(&str, &str)] = &[
        ("timing.control_period=0", "timing.control_period"),
        ("timing.control_period=-0.001", "timing.control_period"),
        ("timing.duration=0", "timing.duration"),
        ("timing.duration=nan", "timing.duration"),
        ("surface.stiffness=-1", "surface.stiffness"),
        ("surface.damping=-0.1", "surface.damping"),
        ("surface.x0=inf", "surface.x0"),
        ("robot.torque_limit=0", "robot.torque_limit"),
        ("robot.torque_limit=-6", "robot.torque_limit"),
        ("rapier.plate_mass=0", "rapier.plate_mass"),
        ("rapier.substeps=0", "rapier.substeps"),
        ("analytic.substeps=0", "analytic.substeps"),
        ("critic.eta=0", "critic.eta"),
        ("critic.r=0", "critic.r"),
        ("controller.lambda=-1", "controller.lambda"),
        ("clik.kf=0", "clik.kf"),
        ("admittance.r_e=0", "admittance.r_e"),
        ("learning.sample_period=0.0001", "learning.sample_period"),
        ("reference.u_d=0.5", "reference.u_d"),
        ("critic.centres=[]", "critic.centres"),
        ("critic.w0=nan", "critic.w0"),
        ("critic.w0=[0.0, inf]", "critic.w0[1]"),
        ("sensor.noise_std=-0.001", "sensor.noise_std"),
        ("sensor.bias=[0.0, nan, 0.0]", "sensor.bias[1]"),
        (
            "sensor.filter_time_constant=-1",
            "sensor.filter_time_constant",
        ),
        ("actuator.joint_friction=-0.1", "actuator.joint_friction"),
        ("render.surface_thickness=0", "render.surface_thickness"),
        ("render.surface_y=[1.0, 0.0]", "render.surface_y"),
        (
            "render.background=[2.0, 0.0, 0.0, 1.0]",
            "render.background[0]",
        ),
        (
            "render.view_center=[0.0, inf, 0.0]",
            "render.view_center[1]",
        ),
        ("fixed_admittance.mass=0", "fixed_admittance.mass"),
        (
            "fixed_admittance.stiffness=-1",
            "fixed_admittance.stiffness",
        ),
        (
            "computed_torque.natural_frequency=0",
            "computed_torque.natural_frequency",
        ),
        (
            "computed_torque.damping_ratio=-1",
            "computed_torque.damping_ratio",
        ),
    ];
    for (set, key) in cases {
        let e = Scenario::from_toml_str("", &[set.to_string()]).unwrap_err();
        match &e {
            ScenarioError::OutOfRange { key: k, .. } => assert_eq!(k, key, "{set}: {e}"),
            other => panic!("{set}: expected OutOfRange for {key}, got {other}"),
        }
        assert!(e.to_string().contains(key));
    }
}

#[test]
fn robot_dependent_values_are_checked_against_the_urdf() {
    let s = Scenario::from_toml_str("", &["robot.q0=[0.1, 0.2, 0.3]".into()]).unwrap();
    let e = adpsim::setup::load_model(&s).unwrap_err();
    assert!(
        matches!(e, SetupError::OutOfRange { ref key, .. } if key == "robot.q0"),
        "{e}"
    );
    let s = Scenario::from_toml_str("", &["robot.q0=[0.1, 4.0]".into()]).unwrap();
    let e = adpsim::setup::load_model(&s).unwrap_err();
    assert!(e.to_string().contains("limits"), "{e}");
    // A desired trajectory out of reach names the key that puts it there.
    for (set, want) in [
        ("reference.y=5.0", "reference.y"),
        ("reference.x_start=1.5", "reference.x_start"),
    ] {
        let s = Scenario::from_toml_str("", &[set.into()]).unwrap();
        let e = adpsim::setup::load_model(&s).unwrap_err();
        assert!(
            matches!(e, SetupError::OutOfRange { ref key, .. } if key == want),
            "{set}: {e}"
        );
        assert!(
            e.to_string().contains(want) && e.to_string().contains("reach"),
            "{set}: {e}"
        );
    }
    let s = Scenario::from_toml_str("", &["robot.urdf=\"no_such_arm\"".into()]).unwrap();
    assert!(adpsim::setup::load_model(&s).is_err());
    let s = Scenario::from_toml_str(
        "",
        &[
            "robot.urdf=\"three_link_planar\"".into(),
            "robot.q0=[0.1, 0.5, 0.5]".into(),
            "robot.qd0=[0, 0, 0]".into(),
        ],
    )
    .unwrap();
    assert_eq!(adpsim::setup::load_model(&s).unwrap().dof(), 3);
}

#[test]
fn malformed_toml_is_an_error() {
    assert!(matches!(
        Scenario::from_toml_str("[robot\nq0 = ", &[]),
        Err(ScenarioError::Toml { .. })
    ));
    assert!(matches!(
        Scenario::from_toml_str("[robot]\nq0 = \"abc\"\n", &[]),
        Err(ScenarioError::Toml { .. })
    ));
}

#[test]
fn a_weights_file_in_a_scenario_file_resolves_beside_the_file() {
    let dir = std::env::temp_dir().join(format!("adpsim-scenario-w0-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("trained")).unwrap();
    std::fs::write(dir.join("trained/weights.csv"), "t,w0\n0,1\n").unwrap();
    let file = dir.join("s.toml");
    std::fs::write(&file, "[critic]\nw0 = \"trained/weights.csv\"\n").unwrap();
    let s = Scenario::load(Some(&file), &[]).unwrap();
    let want = dir.join("trained/weights.csv").display().to_string();
    assert_eq!(s.critic.w0, InitialWeights::File(want));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_urdf_path_in_a_scenario_file_resolves_beside_the_file() {
    let dir = std::env::temp_dir().join(format!("adpsim-scenario-rel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("arms")).unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/two_link_planar.urdf"),
        dir.join("arms/mine.urdf"),
    )
    .unwrap();
    let file = dir.join("s.toml");
    std::fs::write(&file, "[robot]\nurdf = \"arms/mine.urdf\"\n").unwrap();
    let s = Scenario::load(Some(&file), &[]).unwrap();
    assert_eq!(
        std::path::Path::new(&s.robot.urdf),
        dir.join("arms/mine.urdf")
    );
    assert!(adpsim::setup::load_model(&s).is_ok());
    // A built-in name is left alone.
    std::fs::write(
        &file,
        "[robot]\nurdf = \"three_link_planar\"\nq0 = [0.1, 0.2, 0.3]\nqd0 = [0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    assert_eq!(
        Scenario::load(Some(&file), &[]).unwrap().robot.urdf,
        "three_link_planar"
    );
}

/// The comment block just above each `key = value` line of the
/// documented scenario, keyed `section.key` (arrays of tables once).
fn documented_keys(text: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut section = String::new();
    let mut comment = String::new();
    for line in text.lines() {
        let t = line.trim();
        if let Some(c) = t.strip_prefix('#') {
            if let Some((k, _)) = c.trim().split_once(" = (unset)") {
                out.push((format!("{section}.{k}"), comment.clone()));
                comment.clear();
            } else {
                comment.push_str(c.trim());
                comment.push(' ');
            }
            continue;
        }
        if let Some(h) = t.strip_prefix('[') {
            section = h.trim_matches(|c| c == '[' || c == ']').to_string();
            comment.clear();
            continue;
        }
        if let Some((k, _)) = t.split_once(" = ") {
            let key = if section.is_empty() {
                k.to_string()
            } else {
                format!("{section}.{k}")
            };
            if !out.iter().any(|(seen, _)| *seen == key) {
                out.push((key, comment.clone()));
            }
        }
        comment.clear();
    }
    out
}

#[test]
fn the_documented_scenario_loads_as_the_defaults_and_explains_every_key() {
    let text = adpsim::scenario::commented_toml();
    assert_eq!(
        Scenario::from_toml_str(&text, &[]).unwrap(),
        Scenario::default()
    );
    let keys = documented_keys(&text);
    // Every setting of the scenario is there, the optional ones too.
    let defaults = toml::Value::try_from(Scenario::default()).unwrap();
    for (section, table) in defaults.as_table().unwrap() {
        match table {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    if !matches!(v, toml::Value::Array(a) if a.first().is_some_and(toml::Value::is_table))
                    {
                        let key = format!("{section}.{k}");
                        assert!(keys.iter().any(|(d, _)| *d == key), "{key} is not printed");
                    }
                }
            }
            _ => assert!(keys.iter().any(|(d, _)| d == section)),
        }
    }
    for optional in ["render.view_center", "render.view_radius"] {
        assert!(keys.iter().any(|(d, _)| d == optional), "{optional}");
    }
    for (key, comment) in &keys {
        assert!(comment.len() > 10, "`{key}` has no comment: {comment:?}");
    }
    let comment_of = |key: &str| {
        keys.iter()
            .find(|(k, _)| k == key)
            .map(|(_, c)| c.clone())
            .unwrap_or_else(|| panic!("{key} missing"))
    };
    // Numbers say what they accept.
    for (key, value) in documented_values(&text) {
        if value.parse::<f64>().is_ok() {
            let c = comment_of(&key);
            let ranged = [
                "≥", ">", "≤", "<", "..=", "in (", "in [", "finite", "any", "≠",
            ]
            .iter()
            .any(|m| c.contains(m));
            assert!(ranged, "`{key}` does not say its range: {c}");
        }
    }
    // The keys a user cannot guess carry the paper's symbol.
    for (key, symbol) in [
        ("reference.u_d", "U_d"),
        ("critic.f1", "F1"),
        ("critic.f2", "F2"),
        ("critic.eta", "η"),
        ("critic.alpha_h", "α_H"),
        ("clik.kf", "K_f"),
        ("clik.rho", "ρ"),
        ("surface.stiffness", "G_E"),
        ("surface.damping", "C_E"),
    ] {
        assert!(comment_of(key).contains(symbol), "{key}: {symbol}");
    }
    // Enumerations list their choices.
    for kind in ["adp", "computed_torque", "fixed_admittance", "open_loop"] {
        assert!(comment_of("controller.kind").contains(&format!("`{kind}`")));
    }
    for camera in ["perspective", "top_down"] {
        assert!(comment_of("render.camera").contains(&format!("`{camera}`")));
    }
    for g in ["opt", "pro", "pro-contact", "manual"] {
        assert!(comment_of("admittance.gain").contains(&format!("`{g}`")));
    }
}

/// `(section.key, value text)` of every set key.
fn documented_values(text: &str) -> Vec<(String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('#') {
            continue;
        }
        if let Some(h) = line.strip_prefix('[') {
            section = h.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((k, v)) = line.split_once(" = ") {
            out.push((format!("{section}.{k}"), v.to_string()));
        }
    }
    out
}

/// Regression: the known keys were those of the defaults, so an optional
/// setting whose default is "unset" (`render.view_center`) was refused as
/// an unknown key.
#[test]
fn regression_optional_keys_without_a_default_are_accepted() {
    let s = Scenario::from_toml_str(
        "[render]\nview_center = [0.1, 0.2, 0.0]\nview_radius = 0.5\n",
        &[],
    )
    .unwrap();
    assert_eq!(s.render.view_center, Some([0.1, 0.2, 0.0]));
    let s = Scenario::from_toml_str("", &["render.view_radius=0.4".into()]).unwrap();
    assert_eq!(s.render.view_radius, Some(0.4));
}

#[test]
fn every_problem_of_a_scenario_is_reported_at_once() {
    let text = "\
[timing]
duration = -1.0
control_period = 0.0

[surface]
stiffnes = 5.0

[critic]
eta = \"wide\"

[clik]
kf = -3.0
";
    let e = Scenario::from_toml_str(text, &["reference.u_d=0.5".into(), "nonsense".into()])
        .unwrap_err();
    let ScenarioError::Many { errors } = &e else {
        panic!("expected every error, got {e}");
    };
    let message = e.to_string();
    for needle in [
        "timing.duration",
        "timing.control_period",
        "surface.stiffnes",
        "did you mean `surface.stiffness`",
        "wide",
        "clik.kf",
        "reference.u_d",
        "--set nonsense",
    ] {
        assert!(
            message.contains(needle),
            "`{needle}` missing from:\n{message}"
        );
    }
    assert_eq!(errors.len(), 7, "{message}");
    assert!(
        message.starts_with("7 problems in the scenario:"),
        "{message}"
    );
    // One problem is reported as itself.
    let one = Scenario::from_toml_str("[clik]\nkf = -3.0\n", &[]).unwrap_err();
    assert!(matches!(one, ScenarioError::OutOfRange { .. }), "{one}");
}

#[test]
fn every_enumerated_setting_refuses_a_wrong_value_naming_the_choices() {
    for (key, choices) in [
        ("analytic.integrator", &["ode3", "rk4"][..]),
        ("admittance.gain", &["opt", "pro", "pro-contact", "manual"]),
        (
            "controller.kind",
            &["adp", "computed_torque", "fixed_admittance", "open_loop"],
        ),
        ("render.camera", &["perspective", "top_down"]),
        ("output.format", &["csv", "arrow"]),
        ("critic.coordinates", &["joint", "decoupled"]),
    ] {
        let e = Scenario::from_toml_str("", &[format!("{key}=bogus")]).unwrap_err();
        let m = e.to_string();
        assert!(m.contains(key) && m.contains("bogus"), "{m}");
        for c in choices {
            assert!(
                m.contains(&format!("`{c}`")),
                "{key}: `{c}` not named in {m}"
            );
        }
    }
}

#[test]
fn a_surface_of_another_pose_is_read_and_checked() {
    let set = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::from_toml_str("", &sets)
    };
    // The point replaces x0; the normal is normalised.
    let s = set(&[
        "surface.point=[0.1, 0.2, 0.3]",
        "surface.normal=[0.0, 0.0, 2.0]",
        "controller.target=\"hold\"",
    ])
    .unwrap();
    let f = s.surface.surface().unwrap();
    assert_eq!(f.point, [0.1, 0.2, 0.3]);
    assert_eq!(f.normal, [0.0, 0.0, 1.0]);
    assert_eq!(s.surface.offset(), 0.3);
    // The default is the paper's wall.
    let f = set(&[]).unwrap().surface.surface().unwrap();
    assert_eq!((f.point, f.normal), ([0.0367, 0.0, 0.0], [1.0, 0.0, 0.0]));
    // A zero or non-finite normal names the key.
    for bad in ["[0.0, 0.0, 0.0]", "[1.0, nan, 0.0]"] {
        let e = set(&[&format!("surface.normal={bad}")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface.normal"), "{bad}: {e}");
    }
    // The paper's planar arm moves its tip in x–y: a face whose normal leaves
    // the plane is refused by name when the model is loaded, with the reason.
    let s = set(&["surface.normal=[0.0, 0.0, 1.0]"]).unwrap();
    let e = adpsim::setup::load_model(&s).unwrap_err().to_string();
    assert!(e.contains("surface.normal") && e.contains("plane"), "{e}");
    // A turned face in the plane is a task for the planar arm.
    let s = set(&[
        "surface.normal=[1.0, 0.2, 0.0]",
        "surface.point=[0.0367, 0.0, 0.0]",
    ])
    .unwrap();
    assert!(adpsim::setup::load_model(&s).is_ok());
    // Open loop and holding take any surface.
    for other in [
        "controller.kind=\"open_loop\"",
        "controller.target=\"hold\"",
    ] {
        let s = set(&["surface.normal=[0.0, 0.0, 1.0]", other]).unwrap();
        assert!(adpsim::setup::load_model(&s).is_ok(), "{other}");
    }
}

#[test]
fn the_torque_limit_is_one_number_a_list_or_the_urdf_effort() {
    let load = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        adpsim::setup::load_model(&Scenario::from_toml_str("", &sets).unwrap())
    };
    assert_eq!(
        load(&["robot.torque_limit=2.5"]).unwrap().effort_limits(),
        [2.5, 2.5]
    );
    assert_eq!(
        load(&["robot.torque_limit=[1.0, 4.0]"])
            .unwrap()
            .effort_limits(),
        [1.0, 4.0]
    );
    // The wrong count, or a bad entry, names the key.
    let e = load(&["robot.torque_limit=[1.0, 4.0, 5.0]"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot.torque_limit") && e.contains('2'), "{e}");
    let e = Scenario::from_toml_str("", &["robot.torque_limit=[1.0, -4.0]".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot.torque_limit[1]"), "{e}");
    // arm7's URDF has its own: 87 N·m on the shoulder, 12 on the wrist.
    let m = load(&[
        "robot.urdf=\"arm7\"",
        "robot.tip=\"tool\"",
        "robot.q0=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]",
        "robot.qd0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "controller.kind=\"open_loop\"",
    ])
    .unwrap();
    assert_eq!(
        m.effort_limits(),
        [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    );
    // A URDF joint without an effort limit, and no override: named.
    let dir = std::env::temp_dir().join(format!("adpsim-effort-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
    .replacen("effort=\"6\"", "", 1);
    let path = dir.join("no_effort.urdf");
    std::fs::write(&path, text).unwrap();
    let urdf = format!("robot.urdf={:?}", path.display().to_string());
    let e = load(&[&urdf]).unwrap_err().to_string();
    assert!(
        e.contains("robot.torque_limit") && e.contains("`joint1`"),
        "{e}"
    );
    assert_eq!(
        load(&[&urdf, "robot.torque_limit=6.0"])
            .unwrap()
            .effort_limits(),
        [6.0, 6.0]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_critic_basis_is_named_and_checked() {
    use adpsim::control::inner::CriticBasis;
    assert_eq!(Scenario::default().critic.basis, CriticBasis::Auto);
    for (v, want) in [
        ("auto", CriticBasis::Auto),
        ("grid", CriticBasis::Grid),
        ("additive", CriticBasis::Additive),
    ] {
        let s = Scenario::from_toml_str("", &[format!("critic.basis=\"{v}\"")]).unwrap();
        assert_eq!(s.critic.basis, want);
    }
    let e = Scenario::from_toml_str("[critic]\nbasis = \"sparse\"\n", &[]).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("basis") && text.contains("sparse"), "{text}");
    assert!(text.contains("additive"), "the choices are listed: {text}");
}

#[test]
fn a_negative_friction_is_refused_by_name() {
    let e = Scenario::from_toml_str("", &["surface.friction=-0.1".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("surface.friction"), "{e}");
    let s = Scenario::from_toml_str("", &["surface.friction=0.4".into()]).unwrap();
    assert_eq!(s.surface.surface().unwrap().friction, 0.4);
}

#[test]
fn a_waypoint_file_is_read_beside_the_scenario_and_its_faults_named() {
    let dir = std::env::temp_dir().join(format!("adpsim-waypoints-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("s.toml");
    std::fs::write(
        &scenario,
        "[reference.path]\nkind = \"waypoints\"\nstart_s = 1.0\nfile = \"w.csv\"\n",
    )
    .unwrap();
    std::fs::write(dir.join("w.csv"), "t,c1,c2\n1.0,0.0,0.01\n2.0,0.01,0.01\n").unwrap();
    let s = Scenario::load(Some(&scenario), &[]).unwrap();
    let r = adpsim::setup::reference(&s).unwrap();
    let (c, _) = r.at(3.0);
    // τ = 2 s: the last waypoint, off the held (0.5, 0) by (0.01, 0.01).
    assert!(
        (c[1] - 0.51).abs() < 1e-15 && (c[2] - 0.01).abs() < 1e-15,
        "{c:?}"
    );
    // A bad line is named with the key and the file.
    std::fs::write(dir.join("w.csv"), "t,c1,c2\n1.0,0.0,0.01\n0.5,0.01,0.01\n").unwrap();
    let e = adpsim::setup::reference(&Scenario::load(Some(&scenario), &[]).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("reference.path.file") && e.contains("w.csv") && e.contains("line 3"),
        "{e}"
    );
    std::fs::remove_file(dir.join("w.csv")).unwrap();
    let e = adpsim::setup::reference(&Scenario::load(Some(&scenario), &[]).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("w.csv"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
