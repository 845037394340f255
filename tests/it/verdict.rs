//! The verdict judges the whole task: contact, tracking along the normal
//! and the face, the penetration against the law, the orientation,
//! saturation and chatter, each against its `[verdict]` setting.

use crate::common;
use adpsim::analysis::{judge, Summary, VerdictConfig};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use std::process::Command;

fn paper_summary(sets: &[&str], plant: PlantKind) -> Summary {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = Scenario::from_toml_str("", &sets).unwrap();
    let model = adpsim::setup::load_model(&s).unwrap();
    let ke = adpsim::setup::optimal_gain(&s).unwrap();
    let cancel = adpsim::sim::CancelToken::new();
    adpsim::experiment::run_task_streamed(
        &s,
        plant,
        &model,
        ke,
        None,
        &cancel,
        &mut adpsim::sim::Fanout(Vec::new()),
    )
    .unwrap()
    .summary
}

fn failed(s: &Summary, cfg: &VerdictConfig) -> Vec<String> {
    judge(s, cfg).failed().map(|c| c.name.clone()).collect()
}

/// One run of the paper's task, judged again under thresholds set just
/// below and just above each measured value: each check fails alone below
/// its value and passes at it.
#[test]
fn each_check_fails_alone_when_its_threshold_is_below_its_value() {
    let s = paper_summary(&[], PlantKind::Analytic);
    let d = VerdictConfig::default();
    assert!(s.verdict.passed, "{:?}", s.verdict);
    assert_eq!(s.verdict, judge(&s, &d));
    let names: Vec<&str> = s.verdict.checks.iter().map(|c| c.name.as_str()).collect();
    // The paper's task: a path tracked in contact, no orientation held
    // (a planar arm), no link collisions.
    assert_eq!(
        names,
        [
            "completed",
            "contact",
            "tracking_normal",
            "tracking_tangential",
            "penetration_vs_law",
            "saturation",
            "chatter"
        ]
    );
    let normal = s.tracking_rms_normal_m.unwrap();
    let tangential = s.tracking_rms_tangential_m.unwrap();
    let miss = (s.steady_penetration_m.unwrap() - s.predicted_penetration_m.unwrap()).abs();
    let law = s.predicted_penetration_m.unwrap();
    let chatter = s
        .command_chatter_nm
        .as_ref()
        .unwrap()
        .iter()
        .zip(&s.torque_limit_nm)
        .map(|(a, l)| a / l)
        .fold(0.0, f64::max);
    let below = |v: f64| v * (1.0 - 1e-9);
    let cases: [(VerdictConfig, VerdictConfig, &str); 5] = [
        (
            VerdictConfig {
                tracking_normal_rms_m: below(normal),
                ..d
            },
            VerdictConfig {
                tracking_normal_rms_m: normal,
                ..d
            },
            "tracking_normal",
        ),
        (
            VerdictConfig {
                tracking_tangential_rms_m: below(tangential),
                ..d
            },
            VerdictConfig {
                tracking_tangential_rms_m: tangential,
                ..d
            },
            "tracking_tangential",
        ),
        (
            VerdictConfig {
                penetration_relative: below(miss / law),
                penetration_floor_m: 0.0,
                ..d
            },
            VerdictConfig {
                penetration_relative: 0.0,
                penetration_floor_m: miss,
                ..d
            },
            "penetration_vs_law",
        ),
        (
            VerdictConfig {
                saturated_fraction: below(s.saturated_fraction),
                ..d
            },
            VerdictConfig {
                saturated_fraction: s.saturated_fraction,
                ..d
            },
            "saturation",
        ),
        (
            VerdictConfig {
                chatter_fraction: below(chatter),
                ..d
            },
            VerdictConfig {
                chatter_fraction: chatter,
                ..d
            },
            "chatter",
        ),
    ];
    for (tight, at, name) in cases {
        assert_eq!(failed(&s, &tight), [name], "{name} below its value");
        assert!(!judge(&s, &tight).passed);
        assert!(failed(&s, &at).is_empty(), "{name} at its value");
    }
    // The measured values are the summary's own numbers.
    let by_name = |n: &str| {
        s.verdict
            .checks
            .iter()
            .find(|c| c.name == n)
            .unwrap()
            .measured
            .clone()
    };
    use adpsim::analysis::verdict::Measured;
    assert_eq!(by_name("tracking_normal"), Measured::Number(normal));
    assert_eq!(by_name("penetration_vs_law"), Measured::Number(miss));
    assert_eq!(by_name("contact"), Measured::Text("contact_held".into()));
}

/// The shipped 7-joint arm holds an orientation: the check is there, and
/// its value is the summary's largest orientation error.
#[test]
fn a_spatial_task_judges_its_orientation() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_table.toml");
    let s = Scenario::load(
        Some(std::path::Path::new(path)),
        &["timing.duration=2".into(), "surface.enabled=false".into()],
    )
    .unwrap();
    let model = adpsim::setup::load_model(&s).unwrap();
    let ke = adpsim::setup::optimal_gain(&s).unwrap();
    let sum = adpsim::experiment::run_task_streamed(
        &s,
        PlantKind::Analytic,
        &model,
        ke,
        None,
        &adpsim::sim::CancelToken::new(),
        &mut adpsim::sim::Fanout(Vec::new()),
    )
    .unwrap()
    .summary;
    let o = sum.orientation_error_max_rad.unwrap();
    let c = sum
        .verdict
        .checks
        .iter()
        .find(|c| c.name == "orientation")
        .expect("an orientation check");
    assert_eq!(c.measured, adpsim::analysis::verdict::Measured::Number(o));
    // No surface: no contact check, no tracking in contact.
    assert!(sum.verdict.checks.iter().all(|c| c.name != "contact"));
    let tight = VerdictConfig {
        orientation_max_rad: o * 0.5,
        ..VerdictConfig::default()
    };
    assert_eq!(failed(&sum, &tight), ["orientation"]);
}

/// A run that keeps its contact but tracks at a centimetre has failed its
/// task: the printed summary says which check, and `--strict` exits 2.
#[test]
fn a_run_in_contact_tracking_at_a_centimetre_fails_and_strict_exits_2() {
    let out = common::OutDir::new("verdict", "ct1");
    let args = [
        "run",
        "--plant",
        "analytic",
        "--set",
        "controller.kind=\"computed_torque\"",
        "--set",
        "computed_torque.natural_frequency=1",
        "--strict",
        "--out",
    ];
    let o = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args(args)
        .arg(&*out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(2), "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("verdict:"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.contains("FAILED") && line.contains("tracking_normal"),
        "{line}"
    );
    let sum: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(sum["task"], "contact_held");
    assert_eq!(sum["verdict"]["passed"], false);
    let e = sum["tracking_rms_normal_m"].as_f64().unwrap();
    assert!(e > 0.005, "{e}");
    let check = sum["verdict"]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "tracking_normal")
        .unwrap()
        .clone();
    assert_eq!(check["measured"].as_f64(), Some(e));
    assert_eq!(check["threshold"].as_f64(), Some(0.005));
    assert_eq!(check["unit"], "m");
    assert_eq!(check["key"], "verdict.tracking_normal_rms_m");
    assert_eq!(check["passed"], false);
    // The threshold is a setting: loosened, the same run passes.
    let out2 = common::OutDir::new("verdict", "ct1-loose");
    let o = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args(&args[..args.len() - 2])
        .args([
            "--set",
            "verdict.tracking_normal_rms_m=0.05",
            "--set",
            "verdict.tracking_tangential_rms_m=0.05",
            "--strict",
            "--out",
        ])
        .arg(&*out2)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// A threshold out of range is refused by key.
#[test]
fn verdict_settings_are_range_checked_by_key() {
    for (set, key) in [
        (
            "verdict.tracking_normal_rms_m=-1",
            "verdict.tracking_normal_rms_m",
        ),
        (
            "verdict.saturated_fraction=1.5",
            "verdict.saturated_fraction",
        ),
        (
            "verdict.orientation_max_rad=4",
            "verdict.orientation_max_rad",
        ),
    ] {
        let e = Scenario::from_toml_str("", &[set.into()]).unwrap_err();
        assert!(e.to_string().contains(key), "{set}: {e}");
    }
    assert!(Scenario::from_toml_str("", &["verdict.tracking=1".into()]).is_err());
}
