//! Fuzzing the loaders: random bytes, random TOML and mutated URDF must
//! give `Ok` or a clear error, never a panic — 10,000 cases each. Past the
//! loaders: every accepted scenario and URDF is built into both plants and
//! a controller and stepped; a run that completes has finite states and
//! commands (a NaN is never accepted silently).
//!
//! Property tests with `proptest` (a failing case is shrunk and printed).
//! Each case calls the loader inside `catch_unwind`, so a panic is reported
//! as the failing input rather than aborting the run.

use adpsim::model::Model;
use adpsim::scenario::Scenario;
use proptest::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

const CASES: u32 = 10_000;
/// Cases that build plants and step them (each costs a Rapier world).
const DEEP_CASES: u32 = 1_500;
/// Control steps each accepted input is run for.
const STEPS: f64 = 10.0;

const URDF: &str = include_str!("../../urdf/two_link_planar.urdf");
/// Trees with fixed frames and prismatic joints: the shipped 7-joint arm
/// (a hand with two sliding fingers, a `tool` frame) and the test arm with
/// a slide on its chain.
const TREES: [&str; 2] = [
    include_str!("../../urdf/arm7.urdf"),
    include_str!("../fixtures/prismatic_arm.urdf"),
];

/// Every `section.key` of the default scenario, with its default value.
fn scenario_keys() -> Vec<(String, String, toml::Value)> {
    let t: toml::Table = toml::Value::try_from(Scenario::default())
        .unwrap()
        .as_table()
        .unwrap()
        .clone();
    let mut out = Vec::new();
    for (sec, v) in &t {
        match v {
            toml::Value::Table(sub) => {
                for (k, v) in sub {
                    out.push((sec.clone(), k.clone(), v.clone()));
                }
            }
            other => out.push((String::new(), sec.clone(), other.clone())),
        }
    }
    out
}

/// A random TOML value: numbers of every sign and size (NaN and inf
/// included), strings, booleans, arrays, tables.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| {
            if v.is_nan() {
                "nan".to_string()
            } else if v.is_infinite() {
                if v > 0.0 { "inf" } else { "-inf" }.to_string()
            } else {
                format!("{v:e}")
            }
        }),
        (-10.0..10.0f64).prop_map(|v| format!("{v}")),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e308".to_string()),
        any::<bool>().prop_map(|b| b.to_string()),
        "[a-z_]{0,12}".prop_map(|s| format!("{s:?}")),
        Just("\"two_link_planar\"".to_string()),
        Just("\"three_link_planar\"".to_string()),
        Just("\"rk4\"".to_string()),
        Just("\"computed_torque\"".to_string()),
    ];
    leaf.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-z_]{1,10}", inner), 0..3).prop_map(|kv| {
                let body: Vec<String> = kv.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                format!("{{ {} }}", body.join(", "))
            }),
        ]
    })
}

/// A random scenario: some real keys (sometimes misspelt) with random
/// values, grouped under their sections, plus sometimes unknown sections.
fn scenario_text() -> impl Strategy<Value = String> {
    let keys = scenario_keys();
    let n = keys.len();
    prop::collection::vec((0..n, value(), 0..10u8), 0..8).prop_map(move |entries| {
        let mut by_section: std::collections::BTreeMap<String, Vec<String>> = Default::default();
        for (i, v, twist) in entries {
            let (sec, key, default) = &keys[i];
            let key = match twist {
                0 => format!("{key}x"),
                1 => key.chars().rev().collect(),
                _ => key.clone(),
            };
            // Half the time a value of the right kind: the default, scaled.
            let v = match (twist, default) {
                (2..=4, toml::Value::Float(f)) => format!("{:e}", f * (twist as f64 - 3.0) * 7.3),
                (2..=4, toml::Value::Integer(i)) => format!("{}", i * (twist as i64 - 3) * 1000),
                _ => v,
            };
            let sec = if twist == 9 {
                format!("{sec}s")
            } else {
                sec.clone()
            };
            by_section
                .entry(sec)
                .or_default()
                .push(format!("{key} = {v}"));
        }
        let mut text = String::new();
        if let Some(top) = by_section.remove("") {
            for l in top {
                text += &l;
                text += "\n";
            }
        }
        for (sec, lines) in by_section {
            text += &format!("[{sec}]\n");
            for l in lines {
                text += &l;
                text += "\n";
            }
        }
        text
    })
}

/// A loader's refusal must say what is wrong: a message with text that
/// is not a panic's. (`Ok` for an accepted input.)
fn refusal(e: impl std::fmt::Display) -> Result<(), String> {
    let msg = e.to_string();
    if msg.trim().is_empty() || msg.contains("panicked") {
        Err(format!("refused without a message: {msg:?}"))
    } else {
        Ok(())
    }
}

/// The scenario's loading: `Err` for a panic or a refusal that says
/// nothing; `named`, when given, must appear in a refusal of the
/// scenario itself (the key a `--set` changed).
fn load_scenario_naming(text: &str, sets: &[String], named: Option<&str>) -> Result<(), String> {
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<(), String> {
        match Scenario::from_toml_str(text, sets) {
            Err(e) => {
                refusal(&e)?;
                match named {
                    Some(key) if !e.to_string().contains(key) => {
                        Err(format!("the refusal does not name `{key}`: {e}"))
                    }
                    _ => Ok(()),
                }
            }
            Ok(s) => match adpsim::setup::load_model(&s) {
                Err(e) => refusal(e),
                Ok(m) => {
                    adpsim::setup::plant_config(&s, &m);
                    Ok(())
                }
            },
        }
    }));
    match outcome {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(format!("{e} on scenario {text:?} with {sets:?}")),
        Err(_) => Err(format!("panic on scenario {text:?} with {sets:?}")),
    }
}

fn load_scenario(text: &str, sets: &[String]) -> Result<(), String> {
    load_scenario_naming(text, sets, None)
}

fn load_urdf(text: &str) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| Model::from_urdf_str(text, None))) {
        Ok(Ok(_)) => Ok(()),
        Ok(Err(e)) => refusal(e).map_err(|m| format!("{m} on URDF {text:?}")),
        Err(_) => Err(format!("panic on URDF {text:?}")),
    }
}

/// Build an accepted scenario's task on both plants and run it a few steps.
/// `Err` only for a panic or a completed run with a non-finite value; `Ok`
/// counts the runs that completed (so that a sample can show the cases
/// reach the plants at all).
fn exercise_scenario(text: &str, sets: &[String]) -> Result<usize, String> {
    use adpsim::plant::PlantKind;
    use adpsim::setup::{self, Setup};
    use adpsim::sim::{self, CancelToken};
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<usize, String> {
        let Ok(mut s) = Scenario::from_toml_str(text, sets) else {
            return Ok(0);
        };
        let Ok(model) = setup::load_model(&s) else {
            return Ok(0);
        };
        s.timing.duration = STEPS * s.timing.control_period;
        let Ok(k) = setup::optimal_gain(&s) else {
            return Ok(0);
        };
        let mut completed = 0;
        for kind in [PlantKind::Analytic, PlantKind::Rapier] {
            let Ok(mut run) = Setup::task(&s, kind, &model, k, &CancelToken::new()) else {
                continue;
            };
            let r = sim::run(
                run.plant.as_mut(),
                run.controller.as_controller(),
                &run.options,
            );
            if r.completed && r.record.values.iter().any(|v| v.is_nan()) {
                return Err(format!("{kind:?}: a completed run recorded NaN"));
            }
            completed += usize::from(r.completed);
        }
        Ok(completed)
    }));
    match outcome {
        Ok(Ok(n)) => Ok(n),
        Ok(Err(e)) => Err(format!("{e} on scenario {text:?} with {sets:?}")),
        Err(_) => Err(format!("panic building or stepping {text:?} with {sets:?}")),
    }
}

/// Build both plants from an accepted URDF and step them with zero torque:
/// in free space, and with the links' collision shapes against a turned
/// surface. `Ok` counts the plants built.
fn exercise_urdf(text: &str) -> Result<usize, String> {
    use adpsim::plant::{
        AnalyticConfig, AnalyticPlant, Plant, PlantConfig, RapierConfig, RapierPlant, Surface,
    };
    use std::sync::Arc;
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<usize, String> {
        // A tree needs its tip (`tool` in the shipped trees); a chain has one.
        let Ok(model) = Model::from_urdf_str(text, None)
            .or_else(|_| Model::from_urdf_str_with_tip(text, None, Some("tool")))
        else {
            return Ok(0);
        };
        let model = Arc::new(model);
        let mut built = 0;
        let n = model.dof();
        let turned = Surface {
            point: [0.2, 0.1, 0.0],
            normal: [0.6, 0.0, 0.8],
            stiffness: 50.0,
            damping: 1.0,
            // Stepped with friction too: the tip slides on the turned face.
            friction: 0.5,
            size: Surface::SIZE,
        };
        for (surface, link_collisions) in [(None, false), (Some(turned), true)] {
            let cfg = PlantConfig {
                control_period: 1e-3,
                torque_limit: vec![6.0; n],
                surface,
                q0: vec![0.0; n],
                qd0: vec![0.0; n],
                joint_friction: Vec::new(),
                link_collisions,
            };
            let plants: Vec<Box<dyn Plant>> = [
                AnalyticPlant::new(model.clone(), cfg.clone(), AnalyticConfig::default())
                    .ok()
                    .map(|p| Box::new(p) as Box<dyn Plant>),
                RapierPlant::new(model.clone(), cfg, RapierConfig::default())
                    .ok()
                    .map(|p| Box::new(p) as Box<dyn Plant>),
            ]
            .into_iter()
            .flatten()
            .collect();
            built += plants.len();
            for mut p in plants {
                for _ in 0..STEPS as usize {
                    if p.step(&vec![0.0; n]).is_err() {
                        break;
                    }
                    let o = p.observation();
                    if o.q.iter().chain(&o.qd).any(|v| v.is_nan()) {
                        return Err(format!("{}: NaN state accepted", p.name()));
                    }
                }
            }
        }
        Ok(built)
    }));
    match outcome {
        Ok(Ok(n)) => Ok(n),
        Ok(Err(e)) => Err(format!("{e} on URDF {text:?}")),
        Err(_) => Err(format!("panic building or stepping URDF {text:?}")),
    }
}

/// Structural mutations of the shipped two-link URDF and of the trees
/// ([`TREES`]): a whole element removed or duplicated, a joint's type
/// changed, a link reference renamed.
fn urdf_structure() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => structure_of(URDF),
        1 => structure_of(TREES[0]),
        1 => structure_of(TREES[1]),
    ]
}

/// [`urdf_structure`] of one description.
fn structure_of(base: &'static str) -> impl Strategy<Value = String> {
    let blocks = move |tag: &str| -> Vec<(usize, usize)> {
        let (open, close) = (format!("<{tag} "), format!("</{tag}>"));
        let mut v = Vec::new();
        let mut from = 0;
        while let Some(a) = base[from..].find(&open).map(|i| i + from) {
            let Some(b) = base[a..].find(&close).map(|i| i + a + close.len()) else {
                break;
            };
            v.push((a, b));
            from = b;
        }
        v
    };
    let elements: Vec<(usize, usize)> = [blocks("link"), blocks("joint")].concat();
    let k = elements.len();
    let (e1, e2) = (elements.clone(), elements);
    prop_oneof![
        (0..k).prop_map(move |i| {
            let (a, b) = e1[i];
            format!("{}{}", &base[..a], &base[b..])
        }),
        (0..k).prop_map(move |i| {
            let (a, b) = e2[i];
            format!("{}{}{}", &base[..b], &base[a..b], &base[b..])
        }),
        prop::sample::select(vec![
            "fixed",
            "prismatic",
            "continuous",
            "floating",
            "planar",
            "bogus",
            "",
        ])
        .prop_map(move |t| base.replacen(
            "type=\"revolute\"",
            &format!("type=\"{t}\""),
            1
        )),
        prop::sample::select(vec!["base_link", "link1", "link2", "ghost", ""]).prop_flat_map(
            move |name| {
                (0..3usize).prop_map(move |which| {
                    let pat = ["<parent link=\"", "<child link=\"", "<parent link=\""][which];
                    let mut text = base.to_string();
                    let mut seen = 0;
                    let mut at = 0;
                    while let Some(i) = text[at..].find(pat).map(|i| i + at) {
                        if seen == which / 2 {
                            let start = i + pat.len();
                            let end = start + text[start..].find('"').unwrap();
                            text.replace_range(start..end, name);
                            break;
                        }
                        seen += 1;
                        at = i + 1;
                    }
                    text
                })
            }
        ),
    ]
}

/// Mutations of the shipped URDF: numbers replaced by random ones,
/// attributes or elements cut out, bytes flipped.
fn urdf_text() -> impl Strategy<Value = String> {
    let nums: Vec<(usize, usize)> = {
        let b = URDF.as_bytes();
        let mut v = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit()
                || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit())
            {
                let s = i;
                while i < b.len() && (b[i].is_ascii_digit() || b"-.eE".contains(&b[i])) {
                    i += 1;
                }
                v.push((s, i));
            } else {
                i += 1;
            }
        }
        v
    };
    let k = nums.len();
    let len = URDF.len();
    prop_oneof![
        // Replace up to 4 numbers.
        prop::collection::vec((0..k, value()), 1..5).prop_map(move |reps| {
            let mut text = URDF.to_string();
            let mut reps = reps;
            reps.sort_by_key(|(i, _)| std::cmp::Reverse(*i));
            reps.dedup_by_key(|(i, _)| *i);
            for (i, v) in reps {
                let (a, b) = nums[i];
                text.replace_range(a..b, v.trim_matches('"'));
            }
            text
        }),
        // Cut a random span.
        (0..len, 0..400usize).prop_map(|(a, l)| {
            let b = (a + l).min(URDF.len());
            let (a, b) = (floor(a), floor(b));
            format!("{}{}", &URDF[..a], &URDF[b..])
        }),
        // Duplicate a random span (duplicate links, joints, attributes).
        (0..len, 0..400usize).prop_map(|(a, l)| {
            let b = (a + l).min(URDF.len());
            let (a, b) = (floor(a), floor(b));
            format!("{}{}{}", &URDF[..b], &URDF[a..b], &URDF[b..])
        }),
    ]
}

fn floor(i: usize) -> usize {
    let mut i = i.min(URDF.len());
    while !URDF.is_char_boundary(i) {
        i -= 1;
    }
    i
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(20261215), ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic_either_loader(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(load_scenario(&text, &[]).is_ok(), "{}", load_scenario(&text, &[]).unwrap_err());
        prop_assert!(load_urdf(&text).is_ok(), "{}", load_urdf(&text).unwrap_err());
    }

    #[test]
    fn random_scenarios_never_panic(text in scenario_text()) {
        prop_assert!(load_scenario(&text, &[]).is_ok(), "{}", load_scenario(&text, &[]).unwrap_err());
    }

    #[test]
    fn random_set_overrides_never_panic(
        i in 0..scenario_keys().len(),
        v in value(),
        raw in "[ -~]{0,30}",
    ) {
        let keys = scenario_keys();
        let (sec, key, _) = &keys[i];
        let full = if sec.is_empty() { key.clone() } else { format!("{sec}.{key}") };
        // A refused `key=value` names its key.
        let named = format!("{full}={v}");
        let r = load_scenario_naming("", std::slice::from_ref(&named), Some(key.as_str()));
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
        for set in [raw.clone(), format!("{full}{raw}")] {
            let sets = vec![set];
            prop_assert!(load_scenario("", &sets).is_ok(), "{}", load_scenario("", &sets).unwrap_err());
        }
    }

    #[test]
    fn mutated_urdfs_never_panic(text in urdf_text()) {
        prop_assert!(load_urdf(&text).is_ok(), "{}", load_urdf(&text).unwrap_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: DEEP_CASES, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(20261215), ..ProptestConfig::default() })]

    #[test]
    fn accepted_scenarios_build_and_step_on_both_plants(text in scenario_text()) {
        let r = exercise_scenario(&text, &[]);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    #[test]
    fn accepted_overrides_build_and_step_on_both_plants(i in 0..scenario_keys().len(), v in value()) {
        let keys = scenario_keys();
        let (sec, key, _) = &keys[i];
        let full = if sec.is_empty() { key.clone() } else { format!("{sec}.{key}") };
        let r = exercise_scenario("", &[format!("{full}={v}")]);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    #[test]
    fn accepted_urdfs_build_and_step_on_both_plants(text in prop_oneof![urdf_text(), urdf_structure()]) {
        let r = exercise_urdf(&text);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

#[test]
fn the_fuzzers_reach_the_interesting_cases() {
    // The strategies are only worth their 10,000 cases if they produce both
    // valid and invalid inputs; count them on a sample.
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut ok, mut err) = (0, 0);
    for _ in 0..500 {
        let t = scenario_text().new_tree(&mut runner).unwrap().current();
        match Scenario::from_toml_str(&t, &[]) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok > 20 && err > 20, "scenarios: {ok} valid, {err} refused");
    let (mut ok, mut err) = (0, 0);
    for _ in 0..500 {
        let t = urdf_text().new_tree(&mut runner).unwrap().current();
        match Model::from_urdf_str(&t, None) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok > 20 && err > 20, "URDFs: {ok} valid, {err} refused");
    let (mut ok, mut err) = (0, 0);
    for _ in 0..500 {
        let t = urdf_structure().new_tree(&mut runner).unwrap().current();
        match Model::from_urdf_str(&t, None) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(
        ok > 20 && err > 20,
        "structural URDFs: {ok} valid, {err} refused"
    );
    // The trees' mutants reach both sides too, prismatic joints included.
    for base in TREES {
        let (mut ok, mut err) = (0, 0);
        for _ in 0..300 {
            let t = structure_of(base).new_tree(&mut runner).unwrap().current();
            match Model::from_urdf_str_with_tip(&t, None, Some("tool")) {
                Ok(_) => ok += 1,
                Err(_) => err += 1,
            }
        }
        assert!(
            ok > 20 && err > 20,
            "tree mutants: {ok} valid, {err} refused"
        );
    }
    let with_slide = (0..300)
        .filter(|_| {
            let t = structure_of(TREES[1])
                .new_tree(&mut runner)
                .unwrap()
                .current();
            Model::from_urdf_str_with_tip(&t, None, Some("tool"))
                .is_ok_and(|m| m.joints.iter().any(|j| j.kind.slides()))
        })
        .count();
    assert!(
        with_slide > 20,
        "accepted mutants with a slide on the chain: {with_slide}"
    );
    // Past the loaders: the deep tests' cases build plants and complete
    // runs (an `Ok` that never ran anything would pass them all).
    let runs: usize = (0..100)
        .map(|_| {
            let t = scenario_text().new_tree(&mut runner).unwrap().current();
            exercise_scenario(&t, &[]).unwrap()
        })
        .sum();
    // (Most random scenarios are refused or stop early: at this seed 18
    // of the 200 runs complete.)
    assert!(runs > 5, "runs completed from 100 scenarios: {runs}");
    let plants: usize = (0..100)
        .map(|_| {
            let t = urdf_text().new_tree(&mut runner).unwrap().current();
            exercise_urdf(&t).unwrap()
        })
        .sum();
    // (28 of the 400 plants at this seed.)
    assert!(plants > 10, "plants built from 100 URDFs: {plants}");
}

/// Regression: `sensor.noise_std = 1e308` passed validation, the sensed force
/// became infinite, and a run "completed" with NaN in its record. The
/// runner now stops it as diverged, naming the signal.
#[test]
fn an_infinite_sensed_force_stops_the_run_instead_of_recording_nan() {
    let sets = vec!["sensor.noise_std=1e308".to_string()];
    let r = exercise_scenario("", &sets);
    assert!(r.is_ok(), "{}", r.unwrap_err());
    let mut s = Scenario::from_toml_str("", &sets).unwrap();
    s.timing.duration = 0.01;
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let run = adpsim::experiment::run_task(
        &s,
        adpsim::plant::PlantKind::Analytic,
        &model,
        k,
        None,
        &adpsim::sim::CancelToken::new(),
        None,
    )
    .unwrap();
    assert!(!run.summary.completed);
    let reason = run.summary.stop_reason.unwrap();
    assert!(reason.contains("sensed force fx is not finite"), "{reason}");
}
