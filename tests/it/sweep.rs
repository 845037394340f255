//! Sweeps: parallel equals serial, shards merge to the whole, resume skips.

use crate::common;

use adpsim::app::sweep::{merge, run_sweep, RunStatus, SweepFile, SweepOptions};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

fn tmp(name: &str) -> common::OutDir {
    common::OutDir::new("sweep", name)
}

/// 8 short runs on both plants' cheaper one: 4 stiffnesses × 2 λ, 1.5 s each.
fn sweep_file() -> SweepFile {
    toml::from_str(
        r#"
        name = "small"
        plant = "analytic"
        set = ["timing.duration=1.5", "reference.x_start=0.05"]
        [grid]
        "surface.stiffness" = [0.5, 1.0, 5.0, 50.0]
        "controller.lambda" = [5.0, 10.0]
        "#,
    )
    .unwrap()
}

fn opts(jobs: usize, shard: (usize, usize)) -> SweepOptions {
    SweepOptions {
        jobs,
        shard,
        progress_bar: false,
    }
}

#[test]
fn parallel_sweep_equals_serial_and_shards_merge_to_the_whole() {
    let f = sweep_file();
    assert_eq!(f.plan().unwrap().len(), 8);
    let stop = AtomicBool::new(false);
    let (a, b) = (tmp("jobs2"), tmp("jobs1"));
    let par = run_sweep(
        &f,
        &a,
        opts(2, (0, 1)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    let ser = run_sweep(
        &f,
        &b,
        opts(1, (0, 1)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!(par.rows.len(), 8);
    assert!(
        par.rows.iter().all(|r| r.status == RunStatus::Ok),
        "{:?}",
        par.rows
    );
    // (Debug text: rows hold NaN for runs without contact, and NaN ≠ NaN.)
    assert_eq!(format!("{:?}", par.rows), format!("{:?}", ser.rows));
    let csv_a = std::fs::read_to_string(a.join("sweep.csv")).unwrap();
    assert_eq!(csv_a, std::fs::read_to_string(b.join("sweep.csv")).unwrap());
    assert_eq!(csv_a.lines().count(), 9);
    // The runs differ from each other: the sweep really changed the scenario.
    let ke1 = csv_a
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "ke1")
        .unwrap();
    let pen: Vec<String> = csv_a
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(ke1).unwrap().to_string())
        .collect();
    assert!(pen.windows(2).any(|w| w[0] != w[1]));

    let (s0, s1, merged) = (tmp("shard0"), tmp("shard1"), tmp("merged"));
    let o0 = run_sweep(
        &f,
        &s0,
        opts(1, (0, 2)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    let o1 = run_sweep(
        &f,
        &s1,
        opts(1, (1, 2)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!((o0.rows.len(), o1.rows.len()), (4, 4));
    // One shard alone is not the sweep: merge says which runs are missing
    // and writes nothing, unless told to write a partial table.
    let e = merge(&[s0.to_path_buf()], &merged, false).unwrap_err();
    assert!(
        e.to_string().contains("4 of 8 runs") && e.to_string().contains("runs 1, 3, 5, 7"),
        "{e}"
    );
    assert!(!merged.join("sweep.csv").exists());
    let part = merge(&[s0.to_path_buf()], &merged, true).unwrap();
    assert_eq!((part.rows, part.missing), (4, vec![1, 3, 5, 7]));
    let whole = merge(&[s0.to_path_buf(), s1.to_path_buf()], &merged, false).unwrap();
    assert_eq!((whole.rows, whole.missing.len()), (8, 0));
    assert_eq!(
        std::fs::read_to_string(merged.join("sweep.csv")).unwrap(),
        csv_a
    );

    // Resume: everything is complete, nothing runs again.
    let again = run_sweep(
        &f,
        &a,
        opts(2, (0, 1)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!((again.executed, again.skipped), (0, 8));
    assert_eq!(format!("{:?}", again.rows), format!("{:?}", par.rows));
    // Remove one run's summary: only that one runs.
    std::fs::remove_file(a.join("runs/run_00003/row.json")).unwrap();
    let again = run_sweep(
        &f,
        &a,
        opts(2, (0, 1)),
        &stop,
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!((again.executed, again.skipped), (1, 7));
    assert_eq!(format!("{:?}", again.rows), format!("{:?}", par.rows));
}

/// Shards that lack only the first run, 0, are not the sweep: merge names
/// it and writes nothing (a completeness check from run 1 merged them into
/// a table without run 0). Likewise for the last run alone. Synthetic
/// shard folders: merge reads only `plan.json` and `sweep.csv`.
#[test]
fn shards_lacking_only_the_first_or_the_last_run_do_not_merge() {
    let shard = |name: &str, k: usize, runs: &[usize]| {
        let d = tmp(name);
        std::fs::create_dir_all(&*d).unwrap();
        std::fs::write(
            d.join("plan.json"),
            format!(r#"{{"name": "small", "total_runs": 4, "shard": [{k}, 2]}}"#),
        )
        .unwrap();
        let rows: String = runs.iter().map(|i| format!("{i},ok\n")).collect();
        std::fs::write(d.join("sweep.csv"), format!("run,status\n{rows}")).unwrap();
        d
    };
    let merged = tmp("merged_first");
    for (even, odd, gone) in [(vec![2], vec![1, 3], 0), (vec![0, 2], vec![1], 3)] {
        let (a, b) = (shard("first_even", 0, &even), shard("first_odd", 1, &odd));
        let dirs = [a.to_path_buf(), b.to_path_buf()];
        let e = merge(&dirs, &merged, false).unwrap_err().to_string();
        assert!(
            e.contains("1 of 4 runs") && e.contains(&format!("(runs {gone})")),
            "{e}"
        );
        assert!(!merged.join("sweep.csv").exists());
        let part = merge(&dirs, &merged, true).unwrap();
        assert_eq!((part.rows, part.missing), (3, vec![gone]));
        std::fs::remove_dir_all(&*merged).unwrap();
    }
}

#[test]
fn a_bad_value_is_a_row_and_the_sweep_goes_on() {
    let f: SweepFile = toml::from_str(
        r#"
        plant = "analytic"
        set = ["timing.duration=0.2"]
        [grid]
        "surface.stiffness" = [-1.0, 1.0]
        "#,
    )
    .unwrap();
    let out = tmp("bad");
    let o = run_sweep(
        &f,
        &out,
        opts(2, (0, 1)),
        &AtomicBool::new(false),
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!(o.rows.len(), 2);
    assert_eq!(o.rows[0].status, RunStatus::Error);
    // A misspelt key fails the plan before any run, naming the key.
    let typo: SweepFile = toml::from_str(
        "name = \"t\"\nplant = \"analytic\"\n[grid]\n\"surface.stifness\" = [1.0]\n",
    )
    .unwrap();
    let e = run_sweep(
        &typo,
        &tmp("typo"),
        opts(1, (0, 1)),
        &AtomicBool::new(false),
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("surface.stiffness"), "{e}");
    assert!(
        o.rows[0].message.contains("surface.stiffness"),
        "{}",
        o.rows[0].message
    );
    assert_eq!(o.rows[1].status, RunStatus::Ok);
    // `sweep.csv` spells the statuses out.
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "status").unwrap();
    let statuses: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(k).unwrap())
        .collect();
    assert_eq!(statuses, ["error", "ok"], "{csv}");
    // And what happened to the contact task: nothing for the failed run.
    let k = header.iter().position(|h| *h == "task").unwrap();
    let tasks: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(k).unwrap())
        .collect();
    assert_eq!(tasks[0], "");
    assert_eq!(tasks[1], o.rows[1].task);
    assert!(!tasks[1].is_empty());
    // The failed run has no numbers: empty cells, not `NaN`; the run that
    // went through has its step count. (The numbers are the last columns:
    // counted from the end, a quoted message's commas do not shift them.)
    let n = adpsim::app::sweep::NUMBER_COLUMNS.len();
    let numbers = |l: &str| -> Vec<String> {
        let c: Vec<&str> = l.split(',').collect();
        c[c.len() - n..].iter().map(|s| s.to_string()).collect()
    };
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(numbers).collect();
    assert!(rows[0].iter().all(|c| c.is_empty()), "{csv}");
    assert_eq!(numbers(csv.lines().next().unwrap())[0], "steps");
    assert!(rows[1][0].parse::<u64>().unwrap() > 0, "{csv}");
}

#[test]
fn random_samples_are_seeded() {
    let f: SweepFile = toml::from_str(
        r#"
        [random]
        samples = 5
        seed = 7
        ranges = { "surface.stiffness" = [0.5, 50.0], "controller.lambda" = [5.0, 20.0] }
        "#,
    )
    .unwrap();
    let p1 = f.plan().unwrap();
    assert_eq!(p1, f.plan().unwrap());
    assert_eq!(p1.len(), 5);
    for r in &p1 {
        let v: f64 = r.values[1].1.parse().unwrap();
        assert!((0.5..=50.0).contains(&v));
    }
    let mut g = f.clone();
    g.random.as_mut().unwrap().seed = 8;
    assert_ne!(g.plan().unwrap(), p1);
}

#[test]
fn shipped_example_sweep_parses() {
    let f = SweepFile::load(&PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/surface_stiffness.toml"
    )))
    .unwrap();
    assert_eq!(f.plan().unwrap().len(), 7);
}

#[test]
fn a_resumed_sweep_reruns_the_runs_whose_scenario_changed() {
    let dir = tmp("stale");
    let stop = AtomicBool::new(false);
    let cancel = adpsim::sim::CancelToken::new();
    let first = run_sweep(&sweep_file(), &dir, opts(2, (0, 1)), &stop, &cancel).unwrap();
    assert_eq!((first.executed, first.skipped, first.stale), (8, 0, 0));
    // Each run folder holds what `adpsim run` writes: its summary in the
    // same format, the scenario that made it and the provenance.
    let run0 = dir.join("runs/run_00000");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run0.join("summary.json")).unwrap()).unwrap();
    for key in [
        "plant",
        "task",
        "steps",
        "completed",
        "contact_transitions",
        "cost_admittance",
    ] {
        assert!(summary.get(key).is_some(), "{key} missing from {summary}");
    }
    let saved = std::fs::read_to_string(run0.join("scenario.toml")).unwrap();
    let s = adpsim::scenario::Scenario::from_toml_str(&saved, &[]).unwrap();
    assert_eq!(s.timing.duration, 1.5);
    assert!(run0.join("provenance.json").is_file() && run0.join("row.json").is_file());
    // The same file again: nothing to do.
    let same = run_sweep(&sweep_file(), &dir, opts(2, (0, 1)), &stop, &cancel).unwrap();
    assert_eq!((same.executed, same.skipped, same.stale), (0, 8, 0));
    // A base setting edited: every recorded run is stale and runs again,
    // and the table holds the new results, not the old ones.
    let mut edited = sweep_file();
    edited.set = vec![
        "timing.duration=1.0".into(),
        "reference.x_start=0.05".into(),
    ];
    let again = run_sweep(&edited, &dir, opts(2, (0, 1)), &stop, &cancel).unwrap();
    assert_eq!((again.executed, again.skipped, again.stale), (8, 0, 8));
    assert!(
        again
            .rows
            .iter()
            .all(|r| r.numbers[0] == common::steps(1.0) as f64),
        "steps of a 1 s run"
    );
    // A grid value edited: only the runs it touches rerun.
    let mut grid = edited.clone();
    grid.grid.insert(
        "surface.stiffness".into(),
        vec![0.5.into(), 1.0.into(), 5.0.into(), 60.0.into()],
    );
    let some = run_sweep(&grid, &dir, opts(2, (0, 1)), &stop, &cancel).unwrap();
    assert_eq!((some.executed, some.skipped, some.stale), (2, 6, 2));
}

#[test]
fn the_commented_example_is_a_valid_sweep() {
    let f: SweepFile = toml::from_str(adpsim::app::sweep::EXAMPLE).unwrap();
    assert_eq!(f.plan().unwrap().len(), 6);
    assert!(
        adpsim::app::sweep::EXAMPLE
            .lines()
            .filter(|l| l.starts_with('#'))
            .count()
            > 10
    );
}

/// A sweep file's defaults and its `base`: a relative base is looked for
/// from the working directory first, then beside the sweep file.
#[test]
fn a_sweep_files_base_is_found_from_the_working_directory_then_beside_it() {
    let dir = tmp("base");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("s.toml");
    let write = |base: &str| {
        std::fs::write(
            &file,
            format!("base = \"{base}\"\n[grid]\n\"surface.stiffness\" = [1.0]\n"),
        )
        .unwrap();
        SweepFile::load(&file).unwrap()
    };
    // `cargo test` runs in the package root, where this path exists.
    let f = write("scenarios/paper.toml");
    assert_eq!(f.base, Some(PathBuf::from("scenarios/paper.toml")));
    // Unnamed, it is called `sweep` (its output folder `runs/sweep-sweep`).
    assert_eq!(f.name, "sweep");
    // Not there: beside the sweep file.
    std::fs::write(dir.join("mine.toml"), "").unwrap();
    let f = write("mine.toml");
    assert_eq!(f.base, Some(dir.join("mine.toml")));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The library refuses a shard outside the sweep, as the command line does;
/// and runs interrupted by a cancelled token are not rows (a resumed sweep
/// reruns them), not "diverged".
#[test]
fn a_bad_shard_is_refused_and_interrupted_runs_are_not_rows() {
    let stop = AtomicBool::new(false);
    let live = adpsim::sim::CancelToken::new();
    for shard in [(3, 2), (2, 2), (0, 0)] {
        let e = run_sweep(
            &sweep_file(),
            &tmp("shard-bad"),
            opts(1, shard),
            &stop,
            &live,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--shard"), "{shard:?}: {e}");
    }
    let cancelled = adpsim::sim::CancelToken::new();
    cancelled.cancel();
    let out = tmp("cancelled");
    let o = run_sweep(&sweep_file(), &out, opts(1, (0, 1)), &stop, &cancelled).unwrap();
    assert!(o.rows.is_empty(), "{} rows", o.rows.len());
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1, "header only: {csv}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A table of numbers: its header, its rows (an empty cell is NaN).
fn read_table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// A sweep over a string key on the table (normal along z; 12 s: the
/// contact, made at 4.2 s, has settled from 5.5 s on): `sweep.csv`'s
/// `steady_force_n`, `tracking_rms_normal_m` and `tracking_rms_tangential_m`
/// against the same numbers recomputed from each run's `timeseries.csv` —
/// the mean of `F·n = F_z` over the last 5 s (contact throughout them), the
/// RMS of `(p − p_r)·n = z − z_r` and of the error's length along the face,
/// `√((x − x_r)² + (y − y_r)²)`, from the first row in contact on. (World
/// x's force and error would give other numbers: the tangential friction
/// is zero, and `F_x` with it.)
#[test]
fn a_string_keyed_sweep_writes_the_normal_force_and_tracking_of_each_run() {
    let f: SweepFile = toml::from_str(&format!(
        r#"
        name = "table_kinds"
        base = "{}/scenarios/arm7_table.toml"
        plant = "analytic"
        set = ["timing.duration=12"]
        timeseries = true
        [grid]
        "controller.kind" = ["adp", "computed_torque"]
        "#,
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let out = tmp("table_kinds");
    let o = run_sweep(
        &f,
        &out,
        opts(2, (0, 1)),
        &AtomicBool::new(false),
        &adpsim::sim::CancelToken::new(),
    )
    .unwrap();
    assert_eq!(o.rows.len(), 2);
    assert!(out.join("sweep.png").exists());
    let (header, rows) = read_table(&out.join("sweep.csv"));
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    for (i, row) in rows.iter().enumerate() {
        let run = out.join("runs").join(format!("run_{i:05}"));
        let (h, ts) = read_table(&run.join("timeseries.csv"));
        let c = |name: &str| {
            h.iter()
                .position(|x| x == name)
                .unwrap_or_else(|| panic!("{name}"))
        };
        let col = |name: &str| -> Vec<f64> { ts.iter().map(|r| r[c(name)]).collect() };
        let (t, contact) = (col("t_s"), col("contact"));
        let end = t[t.len() - 1];
        let window: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= end - 5.0).collect();
        assert!(
            window.iter().all(|&k| contact[k] > 0.5),
            "run {i}: the table run holds its contact"
        );
        let fz = col("fz_N");
        let force = window.iter().map(|&k| fz[k]).sum::<f64>() / window.len() as f64;
        let (x, y, z) = (col("x_m"), col("y_m"), col("z_m"));
        let (xr, yr, zr) = (col("x_r_m"), col("y_r_m"), col("z_r_m"));
        let onset = contact.iter().position(|&v| v > 0.5).unwrap();
        let m = (t.len() - onset) as f64;
        let normal = ((onset..t.len())
            .map(|k| (z[k] - zr[k]).powi(2))
            .sum::<f64>()
            / m)
            .sqrt();
        let tangential = ((onset..t.len())
            .map(|k| (x[k] - xr[k]).powi(2) + (y[k] - yr[k]).powi(2))
            .sum::<f64>()
            / m)
            .sqrt();
        // The same sums in another order: round-off of ~10⁴ terms.
        for (name, want) in [
            ("steady_force_n", force),
            ("tracking_rms_normal_m", normal),
            ("tracking_rms_tangential_m", tangential),
        ] {
            let got = row[at(name)];
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "run {i} {name}: sweep.csv {got}, from the timeseries {want}"
            );
        }
        // The table's normal force holds the tool down: about the law's
        // steady force, far above the (zero) tangential friction's F_x.
        let fx = col("fx_N");
        let mean_fx = window.iter().map(|&k| fx[k]).sum::<f64>() / window.len() as f64;
        assert!(
            force > 1e-3 && mean_fx.abs() < 1e-3 * force,
            "run {i}: {force} {mean_fx}"
        );
        // The verdict cell is the run's summary.json verdict.
        let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
        let cells: Vec<&str> = text.lines().nth(i + 1).unwrap().split(',').collect();
        let sum: serde_json::Value =
            serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
        let failed: Vec<&str> = sum["verdict"]["checks"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["passed"] == false)
            .map(|c| c["name"].as_str().unwrap())
            .collect();
        let want = if failed.is_empty() {
            "passed".to_string()
        } else {
            format!("failed:{}", failed.join("+"))
        };
        assert_eq!(cells[at("verdict")], want, "run {i}");
    }
}
