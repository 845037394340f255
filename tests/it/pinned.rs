//! The paper run's outputs, pinned by hash: `adpsim run` on both plants
//! (`timeseries.csv`, `weights.csv`, `summary.json` less its wall time) and
//! `adpsim reproduce --no-video` (`report.md` less its wall time).
//!
//! A change of results must be deliberate: whoever changes a hash here says
//! in the commit why the results moved. To see the new values, run
//! `cargo test --test it pinned:: -- --nocapture` and read the `got` lines.

use crate::common;

use std::path::Path;
use std::process::Command;

/// FNV-1a, 64 bit: enough to notice any change of bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn tmp(name: &str) -> common::OutDir {
    common::OutDir::new("pinned", name)
}

fn adpsim(args: &[&str], out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn file_hash(path: &Path) -> u64 {
    fnv1a(&std::fs::read(path).unwrap())
}

/// `summary.json` with the wall time removed, keys sorted.
fn summary_hash(path: &Path) -> u64 {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("wall_time_s");
    fnv1a(serde_json::to_string(&v).unwrap().as_bytes())
}

/// `report.md` with the job's wall time removed.
fn report_hash(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).unwrap();
    let kept: String = text
        .lines()
        .map(|l| match l.find("Wall time of the whole job:") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n");
    fnv1a(kept.as_bytes())
}

fn check(what: &str, got: u64, pinned: u64) -> bool {
    println!("{what}: got {got:#018x}, pinned {pinned:#018x}");
    got == pinned
}

fn run_outputs_are_pinned(plant: &str, pins: [u64; 3]) {
    let out = tmp(plant);
    adpsim(&["run", "--plant", plant], &out);
    let ok = [
        check(
            &format!("{plant} timeseries.csv"),
            file_hash(&out.join("timeseries.csv")),
            pins[0],
        ),
        check(
            &format!("{plant} weights.csv"),
            file_hash(&out.join("weights.csv")),
            pins[1],
        ),
        check(
            &format!("{plant} summary.json"),
            summary_hash(&out.join("summary.json")),
            pins[2],
        ),
    ];
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        ok.iter().all(|&b| b),
        "the {plant} paper run's outputs moved (see the lines above)"
    );
}

#[test]
fn the_paper_run_on_the_analytic_plant_is_pinned() {
    run_outputs_are_pinned(
        "analytic",
        [0x76fc7a0ddb89d165, 0x510a88b8cb8f57ce, 0xd48883aa7441ee46],
    );
}

#[test]
fn the_paper_run_on_the_rapier_plant_is_pinned() {
    run_outputs_are_pinned(
        "rapier",
        [0xe863febd880cc682, 0xe80be599595f4990, 0xc322c515d169121e],
    );
}

#[test]
fn the_reproduction_report_is_pinned() {
    let out = tmp("reproduce");
    adpsim(&["reproduce", "--no-video"], &out);
    let ok = check(
        "report.md",
        report_hash(&out.join("report.md")),
        0x32aa27d40d27c044,
    );
    let _ = std::fs::remove_dir_all(&out);
    assert!(ok, "report.md moved (see the line above)");
}
