//! The command line, as a user runs it.

use crate::common;

use std::process::Command;

fn adpsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_adpsim"))
}

fn tmp(name: &str) -> common::OutDir {
    common::OutDir::new("cli", name)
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
    // 6 × n: linear rows, then angular: both joints turn the tip about z.
    assert_eq!(v["jacobian"].as_array().unwrap().len(), 6);
    assert_eq!(v["jacobian"][0].as_array().unwrap().len(), 2);
    assert_eq!(v["jacobian"][5], serde_json::json!([1.0, 1.0]));
    assert_eq!(v["jacobian"][3], serde_json::json!([0.0, 0.0]));
    // The tip is turned by q1 + q2 about z.
    let th: f64 = 0.08211 + 1.897;
    let r = &v["ee_rotation"];
    assert!((r[0][0].as_f64().unwrap() - th.cos()).abs() < 1e-12, "{r}");
    assert!((r[1][0].as_f64().unwrap() - th.sin()).abs() < 1e-12, "{r}");
    assert!((r[2][2].as_f64().unwrap() - 1.0).abs() < 1e-12, "{r}");
    assert_eq!(v["tip"], "ee_link");
    assert_eq!(v["locked"], serde_json::json!([]));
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
        1 + common::steps(5.0) / 10,
        "header + every 10th step of 5 s"
    );
    let header = csv.lines().next().unwrap();
    // Labels carry units; what is constant for the planar arm is not written.
    for c in [
        "t_s",
        "q0_rad",
        "qd1_rad_per_s",
        "tau0_Nm",
        "x_m",
        "x_d_m",
        "x_r_m",
        "fx_N",
        "contact",
        "w_norm",
        "h",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "column {c} missing from {header}"
        );
    }
    for c in ["z_m", "vz_m_per_s", "fz_N"] {
        assert!(!header.split(',').any(|h| h == c), "{c} in {header}");
    }
    assert!(
        !csv.split([',', '\n']).any(|v| v == "-0"),
        "no negative zeros"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["plant"], "analytic");
    assert_eq!(summary["steps"], common::steps(5.0));
    for key in [
        "duration_s",
        "control_period_s",
        "stop_reason",
        "max_abs_torque",
        "saturated_fraction",
        "contact_onset_s",
        "contact_transitions",
        "peak_force_n",
        "task",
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
    // Contact at 4.2 s in a 5 s run, and the lift-off as the modification
    // starts (touch, lift-off, contact again: 3 transitions over a whole
    // run) still under way at 5 s: out of contact at the last sample. No
    // steady contact, so no steady penetration (absent, not a mean over
    // the approach).
    assert_eq!(summary["task"], "contact_lost");
    assert_eq!(summary["contact_transitions"], 2);
    assert!(summary.get("steady_penetration_m").is_none());
    // No temporary files left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            !name.contains(".tmp") && !name.contains(".partial"),
            "{name}"
        );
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

/// Run the binary; `(exit code, stderr)`.
fn run_args(args: &[&str]) -> (Option<i32>, String) {
    let out = adpsim().args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn every_command_reports_bad_input_by_name_and_writes_nothing() {
    let dir = tmp("errors");
    std::fs::create_dir_all(&dir).unwrap();
    let bad_urdf = dir.join("bad.urdf");
    std::fs::write(&bad_urdf, "<robot name='x'><link name='a'/>").unwrap();
    let malformed = dir.join("malformed.toml");
    std::fs::write(&malformed, "[timing\nduration = ").unwrap();
    let urdf_set = format!("robot.urdf=\"{}\"", bad_urdf.display());
    // Weights files: none there, not a weights.csv, one of another basis.
    let weights = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        format!("critic.w0=\"{}\"", p.display())
    };
    let no_weights = format!("critic.w0=\"{}\"", dir.join("none.csv").display());
    let not_weights = weights("ts.csv", "t,q0,q1\n0,1,2\n");
    let short_weights = weights("w2.csv", "t,w0,w1\n0,1,2\n0.1,3,4\n");
    let bad_row = weights("w_nan.csv", "t,w0,w1\n0,1,2\n0.1,3\n");
    let malformed_s = malformed.display().to_string();
    // Two shards of a 4-run sweep holding runs 1 and 2: merge must name
    // runs 0 and 3.
    let shard = |name: &str, k: usize, runs: &[usize]| {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join("plan.json"),
            format!(r#"{{"name": "small", "total_runs": 4, "shard": [{k}, 2]}}"#),
        )
        .unwrap();
        let rows: String = runs.iter().map(|i| format!("{i},ok\n")).collect();
        std::fs::write(d.join("sweep.csv"), format!("run,status\n{rows}")).unwrap();
        d.display().to_string()
    };
    let shard_odd = shard("odd", 1, &[1]);
    let shard_even_but_0 = shard("even", 0, &[2]);
    let out = dir.join("out");
    let out_s = out.display().to_string();
    // (arguments, a piece of the message that names the problem)
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", "--set", &urdf_set, "--out", &out_s], "bad.urdf"),
        (
            vec!["run", "--set", "timing.duration=-1", "--out", &out_s],
            "timing.duration",
        ),
        (vec!["run", &malformed_s, "--out", &out_s], "line"),
        (
            vec!["run", "--set", "critic.w0=[0.1, 0.2]", "--out", &out_s],
            "critic.w0",
        ),
        (
            vec!["run", "--set", &no_weights, "--out", &out_s],
            "none.csv",
        ),
        (
            vec!["run", "--set", &not_weights, "--out", &out_s],
            "header t, w0",
        ),
        (vec!["run", "--set", &short_weights, "--out", &out_s], "49"),
        (vec!["run", "--set", &bad_row, "--out", &out_s], "line 3"),
        (
            vec!["compare", "--set", "surface.stiffness=-1", "--out", &out_s],
            "surface.stiffness",
        ),
        (
            vec!["demo", "--duration=-1", "--out", &out_s],
            "timing.duration",
        ),
        (
            vec![
                "reproduce",
                "--no-video",
                "--set",
                "learning.eps=0",
                "--out",
                &out_s,
            ],
            "learning.eps",
        ),
        (
            vec![
                "sweep",
                "sweeps/surface_stiffness.toml",
                "--shard",
                "3/2",
                "--out",
                &out_s,
            ],
            "--shard 3/2",
        ),
        (
            vec!["merge", "/no/such/shard", "--out", &out_s],
            "/no/such/shard",
        ),
        // README: `--jobs 0` is refused (before any run or folder).
        (
            vec![
                "sweep",
                "sweeps/surface_stiffness.toml",
                "--jobs",
                "0",
                "--out",
                &out_s,
            ],
            "--jobs 0",
        ),
        // README: merge refuses shards that miss runs, naming them (run 0
        // among them: the first index is checked too).
        (
            vec!["merge", &shard_odd, &shard_even_but_0, "--out", &out_s],
            "(runs 0, 3)",
        ),
    ];
    for (args, names) in cases {
        let (code, err) = run_args(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        let msg = err
            .lines()
            .find(|l| l.starts_with("error: "))
            .unwrap_or_else(|| panic!("{args:?}: no error line in {err}"));
        assert!(msg.contains(names), "{args:?} should name `{names}`: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left an output folder");
    }
}

#[test]
fn reproduce_writes_its_report_with_every_claim() {
    let dir = tmp("reproduce");
    let out = adpsim()
        .args(["reproduce", "--plant", "analytic", "--no-video", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("reproduce.json")).unwrap()).unwrap();
    assert_eq!(rep["plant"], "analytic");
    let labels: Vec<&str> = rep["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r[0].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["opt", "pro", "pro-contact"]);
    for (_, b) in rep["baselines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b[0].clone(), b[1].clone()))
    {
        assert!(b.get("Ok").is_some(), "a baseline failed: {b}");
    }
    // Every claim of the table. The Sec. 4.2 facts hold; Fig. 6's (a learnt
    // gain beats K_e^opt) fails in absolute coordinates by orders of
    // magnitude. In contact coordinates the learnt gain is within 1e−3 of
    // K_e^opt, so its verdict is a close comparison: there the test checks
    // that the verdict is the comparison of the spreads in reproduce.json.
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| Fig.") || l.starts_with("| law"))
        .collect();
    let summary = |label: &str| {
        rep["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r[0] == label)
            .unwrap()[1]
            .clone()
    };
    let rms_x_xd = |label: &str| {
        let csv = std::fs::read_to_string(dir.join(label).join("timeseries.csv")).unwrap();
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let (ix, id) = (
            head.iter().position(|h| *h == "x_m").unwrap(),
            head.iter().position(|h| *h == "x_d_m").unwrap(),
        );
        let (mut sum, mut n) = (0.0, 0.0);
        for l in lines {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            sum += (v[ix] - v[id]).powi(2);
            n += 1.0;
        }
        (sum / n).sqrt()
    };
    let pc = summary("pro-contact");
    let done = pc["completed"] == true;
    let cost = |s: &serde_json::Value| s["cost_admittance"].as_f64().unwrap();
    // Each gain's spread over its start and the two one ulp away holds the
    // run from the start itself; a learnt gain is better only below all of
    // K_e^opt's spread.
    let spread = |label: &str, key: &str| -> [f64; 2] {
        let s = rep["spreads"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r[0] == label)
            .unwrap()[1][key]
            .clone();
        [s[0].as_f64().unwrap(), s[1].as_f64().unwrap()]
    };
    for label in ["opt", "pro-contact"] {
        let (c, r) = (spread(label, "cost"), spread(label, "rms_xd"));
        let (cn, rn) = (cost(&summary(label)), rms_x_xd(label));
        assert!(c[0] <= cn && cn <= c[1], "{label}: {cn} outside {c:?}");
        // The CSV's rows are rounded: the RMS from them to 1e−9 m.
        assert!(
            r[0] - 1e-9 <= rn && rn <= r[1] + 1e-9,
            "{label}: {rn} outside {r:?}"
        );
    }
    let verdict = |b: bool| if b { "yes" } else { "**no**" };
    let expect = [
        ("a large transient while the weights are untrained", "yes"),
        ("tracking error reduced to an acceptable range", "yes"),
        ("the modified trajectory departs from the reference", "yes"),
        ("the actual trajectory follows the modified one", "yes"),
        ("the torques stay inside ±6 N·m", "yes"),
        ("the weights settle to constants", "yes"),
        ("the penetration is x0 (1 − 1/√2)", "yes"),
        ("with K_e^pro the cost (9) is smaller", "**no**"),
        (
            "with K_e^pro the tracking error x − x_d is smaller",
            "**no**",
        ),
        (
            "with K_e^pro-contact the cost (9) is smaller",
            verdict(done && spread("pro-contact", "cost")[1] < spread("opt", "cost")[0]),
        ),
        (
            "with K_e^pro-contact the tracking error x − x_d is smaller",
            verdict(done && spread("pro-contact", "rms_xd")[1] < spread("opt", "rms_xd")[0]),
        ),
    ];
    assert_eq!(rows.len(), expect.len(), "{md}");
    for (claim, verdict) in expect {
        let row = rows
            .iter()
            .find(|r| r.contains(claim))
            .unwrap_or_else(|| panic!("no row for `{claim}` in {md}"));
        assert!(row.trim_end().ends_with(&format!("| {verdict} |")), "{row}");
    }
    assert_eq!(rep["claims"].as_array().unwrap().len(), expect.len());
    for f in ["fig4_tracking.png", "fig5_control.png", "fig6_gains.png"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    for d in [
        "opt",
        "pro",
        "pro-contact",
        "baselines/computed_torque",
        "baselines/fixed_admittance",
    ] {
        assert!(dir.join(d).join("summary.json").is_file(), "{d}");
    }
}

#[test]
fn a_run_owns_its_folder() {
    let dir = tmp("owned");
    let run = |extra: &[&str]| {
        let mut c = adpsim();
        c.args([
            "run",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=0.5",
            "--out",
        ])
        .arg(&dir)
        .args(extra);
        c.output().unwrap()
    };
    let first = run(&[]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // The folder holds the scenario that made it, which runs again as it is.
    let saved = std::fs::read_to_string(dir.join("scenario.toml")).unwrap();
    let s = adpsim::scenario::Scenario::from_toml_str(&saved, &[]).unwrap();
    assert_eq!(s.timing.duration, 0.5);
    // And what built it: the program, its version and commit, the plant.
    let p: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("provenance.json")).unwrap()).unwrap();
    assert_eq!(p["program"], "adpsim");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert!(!p["git_commit"].as_str().unwrap().is_empty());
    assert_eq!(p["plant"], "analytic");
    assert_eq!(p["plant_settings"]["integrator"], "ode3");
    // A second run into it is refused, names the folder, and changes nothing.
    let before = std::fs::read(dir.join("timeseries.csv")).unwrap();
    let again = run(&["--set", "timing.duration=0.2"]);
    assert_eq!(again.status.code(), Some(1));
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("--force") && err.contains("summary.json"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("timeseries.csv")).unwrap(), before);
    // With --force the earlier files go: no video or frames of the first
    // run survive beside the second's data.
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    std::fs::write(dir.join("video.mp4"), b"old").unwrap();
    let forced = run(&["--force", "--set", "timing.duration=0.2"]);
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    assert!(!dir.join("video.mp4").exists() && !dir.join("frames").exists());
    let rows = std::fs::read_to_string(dir.join("timeseries.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 1 + common::steps(0.2));
    // A folder with files adpsim did not write is never touched.
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    let foreign = run(&["--force"]);
    assert_eq!(foreign.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&foreign.stderr).contains("notes.txt"));
    assert!(dir.join("summary.json").exists());
    // A file where the folder should be is an error that says so.
    let file = tmp("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = adpsim().args(["run", "--out"]).arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("a file is there"));
}

#[test]
fn a_run_thrown_off_the_surface_says_so_and_strict_makes_it_fail() {
    // A −1 N bias makes law (16) pull x_r out of the surface right after
    // first contact: the run completes, the task does not.
    let run = |name: &str, extra: &[&str]| {
        let dir = tmp(name);
        let out = adpsim()
            .args([
                "run",
                "--plant",
                "analytic",
                "--set",
                "sensor.bias=[-1.0, 0.0, 0.0]",
                "--set",
                "timing.duration=10",
                "--out",
            ])
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap();
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        (out, summary)
    };
    let (out, summary) = run("thrown", &[]);
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["task"], "contact_lost");
    // No steady contact: the metric is absent, not a number.
    assert!(summary.get("steady_penetration_m").is_none(), "{summary}");
    assert!(summary.get("steady_window_s").is_none());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("contact LOST") && text.contains("steady penetration: none"),
        "{text}"
    );
    let (out, _) = run("thrown-strict", &["--strict"]);
    assert_eq!(out.status.code(), Some(2));
    // A run that never reaches the surface has no tracking-in-contact metric.
    let dir = tmp("short");
    let out = adpsim()
        .args([
            "run",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=2",
            "--strict",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["task"], "never_touched");
    for key in [
        "tracking_rms_m",
        "tracking_max_m",
        "tracking_rms_before_contact_m",
        "steady_penetration_m",
    ] {
        assert!(summary.get(key).is_none(), "{key} in {summary}");
    }
}

#[test]
fn input_errors_name_the_file_the_element_and_every_problem() {
    let dir = tmp("input-errors");
    std::fs::create_dir_all(&dir).unwrap();
    // Every problem of a scenario file at once.
    let scenario = dir.join("bad.toml");
    std::fs::write(
        &scenario,
        "[timing]\nduration = -1.0\n[surface]\nstiffnes = 5.0\n[clik]\nkf = -3.0\n",
    )
    .unwrap();
    let out_dir = dir.join("never");
    let (code, err) = run_args(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{err}");
    for needle in [
        "3 problems",
        "timing.duration",
        "surface.stiffnes",
        "clik.kf",
    ] {
        assert!(err.contains(needle), "`{needle}` missing: {err}");
    }
    assert!(!out_dir.exists());
    // --out naming a file.
    let file = dir.join("afile");
    std::fs::write(&file, "x").unwrap();
    let (code, err) = run_args(&[
        "run",
        "--set",
        "timing.duration=0.01",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("afile") && err.contains("not a folder"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    // A URDF with a bad number names the link, the element and the line.
    let urdf = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/two_link_planar.urdf"
    ))
    .unwrap()
    .replacen(r#"<mass value="5"/>"#, r#"<mass value="abc"/>"#, 1);
    let path = dir.join("bad_mass.urdf");
    std::fs::write(&path, urdf).unwrap();
    let (code, err) = run_args(&["inspect", path.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    for needle in [
        "bad_mass.urdf",
        "link `link1`",
        "<mass value>",
        "line 20",
        "`abc`",
    ] {
        assert!(err.contains(needle), "`{needle}` missing: {err}");
    }
}

#[test]
fn the_arrow_timeseries_holds_the_csv_columns_and_values_bit_for_bit() {
    use arrow_array::{Array, Float64Array};
    let dir = tmp("arrow");
    let args = |format: &str, out: &std::path::Path| {
        let out = adpsim()
            .args([
                "run",
                "--set",
                "timing.duration=1.0",
                "--set",
                "output.plots=false",
            ])
            .args([
                "--set",
                &format!("output.format={format}"),
                "--set",
                "output.log_every=3",
            ])
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    args("csv", &dir.join("csv"));
    args("arrow", &dir.join("arrow"));
    assert!(!dir.join("arrow").join("timeseries.csv").exists());
    let csv = std::fs::read_to_string(dir.join("csv").join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let labels: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let file = std::fs::File::open(dir.join("arrow").join("timeseries.arrow")).unwrap();
    let reader = arrow_ipc::reader::FileReader::try_new(file, None).unwrap();
    let schema = reader.schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(names, labels);
    let x = schema.field_with_name("x_m").unwrap();
    assert_eq!(x.metadata()["unit"], "m");
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); labels.len()];
    for batch in reader {
        let batch = batch.unwrap();
        for (c, col) in columns.iter_mut().enumerate() {
            let a = batch
                .column(c)
                .as_any()
                .downcast_ref::<Float64Array>()
                .unwrap();
            col.extend((0..a.len()).map(|i| a.value(i)));
        }
    }
    assert_eq!(columns[0].len(), rows.len());
    assert_eq!(rows.len(), common::steps(1.0).div_ceil(3));
    for (r, row) in rows.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            assert_eq!(
                columns[c][r].to_bits(),
                v.to_bits(),
                "{} row {r}",
                labels[c]
            );
        }
    }
}

#[test]
fn run_refuses_a_wrong_enumerated_value_naming_the_choices() {
    for (key, choices) in [
        ("analytic.integrator", &["ode3", "rk4"][..]),
        ("render.camera", &["perspective", "top_down"]),
        ("output.format", &["csv", "arrow"]),
        ("controller.kind", &["adp", "open_loop"]),
    ] {
        let out = tmp(&format!("enum-{key}"));
        let (code, err) = run_args(&[
            "run",
            "--set",
            &format!("{key}=bogus"),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains(key), "{err}");
        for c in choices {
            assert!(err.contains(&format!("`{c}`")), "{key}: {c} not in {err}");
        }
        assert!(!out.exists());
    }
}

#[test]
fn a_tree_runs_once_its_tip_is_chosen() {
    let dir = tmp("tree");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/two_link_planar.urdf"))
        .unwrap()
        .replace(
            "</robot>",
            r#"<link name="finger"><inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
               <joint name="finger_joint" type="prismatic"><parent link="link2"/><child link="finger"/><axis xyz="1 0 0"/><limit lower="0.01" upper="0.04" effort="20" velocity="0.2"/></joint></robot>"#,
        );
    let path = dir.join("gripper.urdf");
    std::fs::write(&path, urdf).unwrap();
    let p = path.to_str().unwrap();
    let (code, err) = run_args(&["inspect", p]);
    assert_eq!(code, Some(1));
    assert!(err.contains("ee_link") && err.contains("finger"), "{err}");
    let out = adpsim()
        .args(["inspect", p, "--tip", "ee_link"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["tip"], "ee_link");
    assert_eq!(v["locked"][0]["name"], "finger_joint");
    assert_eq!(v["locked"][0]["value"], 0.01);
    for plant in ["analytic", "rapier"] {
        let out_dir = dir.join(plant);
        let out = adpsim()
            .args(["run", "--plant", plant, "--set", &format!("robot.urdf={p}")])
            .args(["--set", "robot.tip=ee_link", "--set", "timing.duration=0.5"])
            .args(["--set", "output.plots=false", "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{plant}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["completed"], true, "{plant}");
    }
}

#[test]
fn the_built_in_arm7_is_inspected_at_its_tool() {
    let (code, err) = run_args(&["inspect", "arm7"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("leftfinger, rightfinger, tool"), "{err}");
    let out = adpsim()
        .args(["inspect", "arm7", "--tip", "tool", "--q"])
        .arg("0,-0.785398163397448,0,-2.356194490192345,0,1.570796326794897,0.785398163397448")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["tip"], "tool");
    assert_eq!(v["joints"].as_array().unwrap().len(), 7);
    assert_eq!(v["locked"][0]["name"], "finger_joint1");
    assert_eq!(v["locked"][1]["name"], "finger_joint2");
    assert_eq!(v["mass_matrix"].as_array().unwrap().len(), 7);
    assert_eq!(v["jacobian"][0].as_array().unwrap().len(), 7);
    // Franka's "ready" pose: the TCP at (0.3069, 0, 0.4869) m.
    let x = v["ee_position"][0].as_f64().unwrap();
    let z = v["ee_position"][2].as_f64().unwrap();
    assert!(
        (x - 0.30689).abs() < 1e-5 && (z - 0.48688).abs() < 1e-5,
        "{x} {z}"
    );
}

/// Regression: `inspect` gave a prismatic joint an angular Jacobian column
/// (its axis); a slide does not turn the tip. Checked against Pinocchio's
/// 6 × n Jacobian of tests/fixtures/prismatic_arm.urdf.
#[test]
fn regression_inspect_gives_a_slide_no_angular_jacobian() {
    let fx: serde_json::Value =
        serde_json::from_str(include_str!("../fixtures/prismatic_pinocchio.json")).unwrap();
    let case = &fx["cases"][0];
    let q: Vec<String> = case["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| format!("{}", v.as_f64().unwrap()))
        .collect();
    let out = adpsim()
        .args([
            "inspect",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/tests/fixtures/prismatic_arm.urdf"
            ),
            "--tip",
            "tool",
            "--q",
            &q.join(","),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for r in 0..6 {
        for c in 0..3 {
            let ours = v["jacobian"][r][c].as_f64().unwrap();
            let theirs = case["jacobian"][r][c].as_f64().unwrap();
            assert!(
                (ours - theirs).abs() < 1e-9,
                "J[{r}][{c}]: {ours} vs {theirs}"
            );
        }
    }
}

#[test]
fn a_link_touching_the_surface_is_reported() {
    // arm7 holding its ready pose with the wall's face at x = 0.07 m, 2 m
    // tall (|z| ≤ 1 m, over the whole arm): on the analytic plant the
    // surface is the region x ≤ 0.07 m behind it, which the first link's
    // column (radius 6 cm about the z axis) and the links above it, up to
    // link5 (bodies 0–4), reach into; the hand's links, out at x ≈ 0.3 m,
    // do not.
    let dir = tmp("elbow");
    let out = adpsim()
        .args([
            "run",
            "scenarios/arm7_hold.toml",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=0.05",
            "--set",
            "surface.enabled=true",
            "--set",
            "surface.x0=0.08",
            "--set",
            "surface.size=[3.0, 2.0]",
            "--set",
            "robot.link_collisions=true",
            "--out",
        ])
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("LINKS TOUCHED the surface: link1"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let lc = &summary["link_contact"];
    assert_eq!(lc["onset_s"], 0.0, "{summary}");
    assert_eq!(lc["links"][0], "link1", "{summary}");
    // A held pose tracks no path: cost (9) is absent, not 0.
    assert!(summary.get("cost_admittance").is_none(), "{summary}");
    assert!(text.contains("cost (9): none"), "{text}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let k = header.iter().position(|c| *c == "link_contact").unwrap();
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(
        first[k],
        "31",
        "bodies 0–4: {}",
        csv.lines().nth(1).unwrap()
    );
    // Without link collisions: no column, no report.
    let dir = tmp("no-links");
    let out = adpsim()
        .args([
            "run",
            "--plant",
            "analytic",
            "--set",
            "timing.duration=0.05",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert!(summary.get("link_contact").is_none(), "{summary}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert!(!csv.lines().next().unwrap().contains("link_contact"));
}

/// `critic.w0` names a run's `weights.csv`: the next run starts from its
/// last row, with `alpha_h = 0` keeps it through every row, and writes the
/// weights themselves into its `scenario.toml`, which runs it again to the
/// byte.
#[test]
fn a_run_starts_from_the_weights_an_earlier_run_wrote() {
    let dir = tmp("weights-file");
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    let run = |extra: &[&str], out: &std::path::Path| {
        let o = adpsim()
            .args(["run", "--plant", "analytic", "--set", "timing.duration=0.5"])
            .args(["--set", "output.plots=false"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[], &a);
    let rows = |d: &std::path::Path| -> Vec<Vec<f64>> {
        std::fs::read_to_string(d.join("weights.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').skip(1).map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let trained = rows(&a).pop().unwrap();
    assert_eq!(trained.len(), 49);
    assert!(trained.iter().any(|&w| w != 0.0));
    let from = format!("critic.w0=\"{}\"", a.join("weights.csv").display());
    run(&["--set", &from, "--set", "critic.alpha_h=0"], &b);
    for row in rows(&b) {
        assert_eq!(row, trained);
    }
    let written = std::fs::read_to_string(b.join("scenario.toml")).unwrap();
    assert!(!written.contains("weights.csv"), "{written}");
    let again = adpsim()
        .arg("run")
        .arg(b.join("scenario.toml"))
        .args(["--plant", "analytic", "--out"])
        .arg(&c)
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    for f in ["timeseries.csv", "weights.csv"] {
        assert!(
            std::fs::read(b.join(f)).unwrap() == std::fs::read(c.join(f)).unwrap(),
            "{f} differs"
        );
    }
}

/// One column of a `timeseries.csv`, by its label.
fn csv_column(path: &std::path::Path, label: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == label)
        .unwrap_or_else(|| panic!("no {label} in {}", path.display()));
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// `adpsim compare` pairs the two plants' rows as they run: its joint-angle
/// difference equals the one computed here from the two folders'
/// `timeseries.csv` (whose numbers read back to the same `f64`), over every
/// row and joint, in the same order.
#[test]
fn compare_reports_the_joint_difference_of_the_two_records() {
    let dir = tmp("compare");
    let out = adpsim()
        .args([
            "compare",
            "--set",
            "timing.duration=1",
            "--set",
            "output.plots=false",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cmp: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("comparison.json")).unwrap()).unwrap();
    let q = |plant: &str, j: usize| {
        csv_column(
            &dir.join(plant).join("timeseries.csv"),
            &format!("q{j}_rad"),
        )
    };
    let (a, b) = (
        [q("analytic", 0), q("analytic", 1)],
        [q("rapier", 0), q("rapier", 1)],
    );
    assert_eq!(a[0].len(), b[0].len());
    assert!(a[0].len() > 1000);
    let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0);
    for i in 0..a[0].len() {
        for j in 0..2 {
            let d = a[j][i] - b[j][i];
            max = max.max(d.abs());
            sum += d * d;
            count += 1;
        }
    }
    let rms = (sum / count as f64).sqrt();
    // The plants differ (their integrators do): the numbers measure something.
    assert!(max > 0.0);
    assert_eq!(cmp["max_joint_angle_difference_rad"].as_f64(), Some(max));
    assert_eq!(cmp["rms_joint_angle_difference_rad"].as_f64(), Some(rms));
}
