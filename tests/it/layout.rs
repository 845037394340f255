//! The layout is the architecture: these checks keep it so.
//!
//! - The layers depend one way: model → plant → control → sim → analysis,
//!   with scenario (data) → setup (build) → experiment above them and app
//!   on top; a module never names a layer above it.
//! - The library prints nothing (only `app` and the binary do).
//! - No source file grows past 700 lines.
//! - The project stands alone: nothing points to notes outside the repo.

use std::path::{Path, PathBuf};

fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sources() -> Vec<(String, String)> {
    let mut v = Vec::new();
    files(&root().join("src"), "rs", &mut v);
    v.into_iter()
        .map(|p| {
            let rel = p
                .strip_prefix(root())
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (rel, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// The top module of a source file (`src/control/clik.rs` → `control`).
fn layer(rel: &str) -> &str {
    let rest = rel.trim_start_matches("src/");
    rest.split('/').next().unwrap().trim_end_matches(".rs")
}

#[test]
fn layers_depend_one_way() {
    // What each layer may not name.
    let above: &[(&str, &[&str])] = &[
        (
            "model",
            &[
                "plant",
                "control",
                "sim",
                "analysis",
                "scenario",
                "setup",
                "experiment",
                "app",
                "render",
            ],
        ),
        (
            "plant",
            &[
                "control",
                "sim",
                "analysis",
                "scenario",
                "setup",
                "experiment",
                "app",
                "render",
            ],
        ),
        (
            "control",
            &[
                "sim",
                "analysis",
                "scenario",
                "setup",
                "experiment",
                "app",
                "render",
            ],
        ),
        (
            "sim",
            &[
                "analysis",
                "scenario",
                "setup",
                "experiment",
                "app",
                "render",
            ],
        ),
        (
            "analysis",
            &["scenario", "setup", "experiment", "app", "render"],
        ),
        // The scenario is data: it names the settings types of the layers
        // below it (the plants', the blocks', the verdict's thresholds in
        // analysis), never the runner.
        ("scenario", &["setup", "experiment", "app", "sim"]),
        ("setup", &["experiment", "app"]),
        ("experiment", &["app"]),
        (
            "config",
            &[
                "model",
                "plant",
                "control",
                "sim",
                "analysis",
                "scenario",
                "setup",
                "experiment",
                "app",
            ],
        ),
    ];
    let mut bad = Vec::new();
    for (rel, text) in sources() {
        let l = layer(&rel);
        // Code only: a doc link upward (`[crate::setup::load_model]`) is fine.
        let code: String = text
            .lines()
            .filter(|line| !line.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        if let Some((_, banned)) = above.iter().find(|(name, _)| *name == l) {
            for b in *banned {
                if code.contains(&format!("crate::{b}::")) || code.contains(&format!("crate::{b};"))
                {
                    bad.push(format!("{rel} ({l}) names crate::{b}"));
                }
            }
        }
    }
    assert!(bad.is_empty(), "layering broken:\n{}", bad.join("\n"));
}

#[test]
fn the_library_prints_nothing() {
    let mut bad = Vec::new();
    for (rel, text) in sources() {
        if rel.starts_with("src/app/") || rel == "src/main.rs" {
            continue;
        }
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if ["println!", "eprintln!", "print!(", "eprint!(", "dbg!("]
                .iter()
                .any(|m| code.contains(m))
            {
                bad.push(format!("{rel}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(bad.is_empty(), "the library prints:\n{}", bad.join("\n"));
}

#[test]
fn no_source_file_is_over_700_lines() {
    let mut bad = Vec::new();
    for (rel, text) in sources() {
        let n = text.lines().count();
        if n > 700 {
            bad.push(format!("{rel}: {n} lines"));
        }
    }
    assert!(bad.is_empty(), "split these:\n{}", bad.join("\n"));
}

#[test]
fn nothing_points_outside_the_repo() {
    // Built from pieces so that this file does not match itself.
    let banned = [
        ["ALGORITHMS", ".md"].concat(),
        ["RAPIER_", "NOTES"].concat(),
        ["STIFFNESS_", "NOTES"].concat(),
        ["RENDER_", "NOTES"].concat(),
        ["spec ", "§"].concat(),
        ["shared/", "spec"].concat(),
    ];
    let mut all = Vec::new();
    for (dir, ext) in [
        ("src", "rs"),
        ("tests", "rs"),
        ("benches", "rs"),
        ("docs", "md"),
        ("scenarios", "toml"),
        ("sweeps", "toml"),
    ] {
        if root().join(dir).exists() {
            files(&root().join(dir), ext, &mut all);
        }
    }
    all.push(root().join("README.md"));
    let mut bad = Vec::new();
    for p in all {
        let text = std::fs::read_to_string(&p).unwrap();
        for b in &banned {
            if text.contains(b.as_str()) {
                bad.push(format!("{} mentions `{b}`", p.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
