//! The command line, as a user runs it.

use std::path::PathBuf;
use std::process::Command;

fn adpsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_adpsim"))
}

fn tmp(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("adpsim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

#[test]
fn inspect_prints_the_models_view_as_json() {
    let out = adpsim()
        .args([
            "inspect",
            concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/two_link_planar.urdf"),
            "--q",
            "0.08211,1.897",
            "--qd",
            "0.5,-1",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["joints"], serde_json::json!(["joint1", "joint2"]));
    let m = &v["mass_matrix"];
    // Closed form at q2 = 1.897: M22 = m lc² + I = 5/16 + 5/48.
    assert!((m[1][1].as_f64().unwrap() - (5.0 / 16.0 + 5.0 / 48.0)).abs() < 1e-12);
    assert_eq!(m[0][1], m[1][0]);
    let x = v["ee_position"][0].as_f64().unwrap();
    assert!((x - 0.29978).abs() < 1e-5);
    assert_eq!(v["jacobian"].as_array().unwrap().len(), 3);
    assert_eq!(v["jacobian"][0].as_array().unwrap().len(), 2);
    assert!(v["coriolis"][1][1].as_f64().unwrap().abs() < 1e-12);
    // Zero pose by default: the arm stretched along x.
    let out = adpsim()
        .args(["inspect", "three_link_planar"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["ee_position"][0].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(v["q"], serde_json::json!([0.0, 0.0, 0.0]));
}

#[test]
fn inspect_reports_bad_input_without_panicking() {
    let dir = tmp("bad-urdf");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, "<robot name='x'><link name='a'/><joint name='j' type='prismatic'><parent link='a'/><child link='b'/></joint><link name='b'/></robot>").unwrap();
    for args in [
        vec!["inspect".to_string(), bad.display().to_string()],
        vec!["inspect".into(), "/no/such/file.urdf".into()],
        vec![
            "inspect".into(),
            "two_link_planar".into(),
            "--q".into(),
            "1".into(),
        ],
    ] {
        let out = adpsim().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("error: "), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = adpsim()
        .args(["inspect", &bad.display().to_string()])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("`j`"));
}

#[test]
fn run_writes_its_files_and_a_bad_value_writes_nothing() {
    let dir = tmp("run");
    let out = adpsim()
        .args([
            "run",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=5",
            "--log-every",
            "10",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "timeseries.csv",
        "weights.csv",
        "summary.json",
        "fig4_tracking.png",
        "fig5_control.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 500,
        "header + every 10th of 5000 steps"
    );
    let header = csv.lines().next().unwrap();
    for c in [
        "t", "q0", "qd1", "tau0", "x", "x_d", "x_r", "fx", "contact", "w_norm", "h",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "column {c} missing from {header}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["plant"], "analytic");
    assert_eq!(summary["steps"], 5000);
    for key in [
        "duration_s",
        "control_period_s",
        "stop_reason",
        "max_abs_torque",
        "saturated_fraction",
        "contact_onset_s",
        "contact_transitions",
        "peak_force_n",
        "steady_penetration_m",
        "tracking_rms_m",
        "tracking_max_m",
        "cost_admittance",
        "cost_critic",
        "ke",
        "ke_opt",
        "ke_learned",
        "weights_norm_final",
        "weights_rate_final",
        "workspace_clamped_steps",
        "wall_time_s",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    // No temporary files left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains(".tmp"), "{name}");
    }
    let bad = tmp("bad-run");
    let out = adpsim()
        .args(["run", "--set", "surface.stifness=3", "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("did you mean `surface.stiffness`"));
    assert!(!bad.exists(), "no output folder for a bad scenario");
}

#[test]
fn scenario_prints_what_run_accepts() {
    let out = adpsim().arg("scenario").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let s = adpsim::scenario::Scenario::from_toml_str(&text, &[]).unwrap();
    assert_eq!(s, adpsim::scenario::Scenario::default());
}
