//! `command_chatter_nm`: the command's oscillation at half the control rate,
//! the mode a sampled loop with too much gain for its period falls into.
//! Checked on commands whose answer is known in closed form.

use adpsim::analysis::{Summary, CHATTER_WARNING};
use adpsim::experiment;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;
use std::process::Command;

fn scenario(sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_toml_str("", &sets).unwrap()
}

/// An open-loop run of `terms` (`τ_j = a sin(2π f t + φ)`), `duration` s at
/// 1 ms, no surface.
fn open_loop(terms: &str, duration: f64) -> Summary {
    let s = scenario(&[
        "controller.kind=\"open_loop\"",
        &format!("open_loop.terms={terms}"),
        &format!("timing.duration={duration}"),
        "timing.control_period=0.001",
        "surface.enabled=false",
    ]);
    let model = adpsim::setup::load_model(&s).unwrap();
    experiment::run_task(
        &s,
        PlantKind::Analytic,
        &model,
        [-0.4, 0.7],
        None,
        &CancelToken::new(),
        None,
    )
    .unwrap()
    .summary
}

/// At `t_k = k Δt` a sine at half the control rate with phase π/2 is
/// `a cos(π k) = a (−1)^k`: the second difference over 4 reads `a`. A
/// 1 Hz sine of amplitude `b` reads `b ω² Δt² / 4` in amplitude, RMS over
/// the window `b ω² Δt² / (4√2)` = 2.5e−5 N·m for `b` = 4 N·m (its second
/// difference is `−4 sin²(ω Δt / 2)` times the sine, `ω Δt` small).
#[test]
fn a_command_flipping_every_period_reads_its_amplitude_and_a_smooth_one_does_not() {
    let sum = open_loop(
        "[{joint = 0, amplitude = 0.3, frequency = 500.0, phase = 1.5707963267948966}, \
          {joint = 1, amplitude = 4.0, frequency = 1.0, phase = 0.0}]",
        6.0,
    );
    assert!(sum.completed, "{:?}", sum.stop_reason);
    let c = sum.command_chatter_nm.clone().unwrap();
    assert!((c[0] - 0.3).abs() < 1e-9, "{c:?}");
    let dt: f64 = 1e-3;
    let w = 2.0 * std::f64::consts::PI;
    let smooth = 4.0 * (w * dt / 2.0).sin().powi(2) / 4.0 * 4.0 / 2f64.sqrt();
    assert!(
        (c[1] - smooth).abs() < 0.01 * smooth,
        "{} vs {smooth}",
        c[1]
    );
    // 0.3 N·m is 5 % of the 6 N·m bound: joint 0 is reported, joint 1 not.
    assert!(0.3 > CHATTER_WARNING * 6.0 && smooth < CHATTER_WARNING * 6.0);
    let flagged: Vec<usize> = sum.chattering_joints().iter().map(|j| j.0).collect();
    assert_eq!(flagged, [0]);
}

/// A joint whose command never moves reads exactly 0, and a run shorter
/// than the 5 s window is read whole.
#[test]
fn a_still_joint_reads_zero_and_a_short_run_is_read_whole() {
    let flip = "[{joint = 0, amplitude = 0.3, frequency = 500.0, phase = 1.5707963267948966}]";
    let c = open_loop(flip, 6.0).command_chatter_nm.unwrap();
    assert!((c[0] - 0.3).abs() < 1e-9 && c[1] == 0.0, "{c:?}");
    let c = open_loop(flip, 2.0).command_chatter_nm.unwrap();
    assert!((c[0] - 0.3).abs() < 1e-9, "{c:?}");
}

/// `adpsim run` says so, and `--strict` fails the run.
#[test]
fn run_reports_chatter_and_strict_fails_it() {
    let out = std::env::temp_dir().join(format!("adpsim-chatter-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args([
            "run",
            "--plant",
            "analytic",
            "--strict",
            "--set",
            "controller.kind=\"open_loop\"",
            "--set",
            "open_loop.terms=[{joint = 1, amplitude = 0.3, frequency = 500.0, phase = 1.5707963267948966}]",
            "--set",
            "timing.duration=1",
            "--set",
            "timing.control_period=0.001",
            "--set",
            "surface.enabled=false",
            "--set",
            "output.plots=false",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(2), "{text}");
    assert!(
        text.contains("torque command CHATTERS") && text.contains("joint 1 ±0.300 N·m"),
        "{text}"
    );
    let sum: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let c = sum["command_chatter_nm"].as_array().unwrap();
    assert!((c[1].as_f64().unwrap() - 0.3).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&out);
}
