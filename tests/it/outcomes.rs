//! Every value of the task's outcome (`summary.json`'s `task`, the verdict's
//! contact check), each produced exactly by a record written here row by
//! row and fed to the summary, without a plant: the contact flag's pattern
//! decides the outcome, and the boundaries between outcomes (the last
//! sample, the final window's start) are where the rows change.

use adpsim::analysis::verdict::Measured;
use adpsim::analysis::{
    summarise, Summary, SummaryParams, TaskOutcome, VerdictConfig, STEADY_WINDOW_S,
};
use adpsim::plant::stability::StepChoice;
use adpsim::plant::PlantKind;
use adpsim::sim::{Record, RunResult};

/// Control period of the records, s.
const DT: f64 = 0.01;
/// The face's normal coordinate, m.
const X0: f64 = 0.0367;
/// How deep the tip sits in the face while the flag reads contact, m.
const DEPTH: f64 = 0.001;
/// `G_E`, N/m.
const STIFFNESS: f64 = 1.0;

fn params(surface: bool) -> SummaryParams {
    SummaryParams {
        plant: PlantKind::Analytic,
        scenario: "outcomes".into(),
        controller: "adp".into(),
        controller_blocks: "synthetic".into(),
        duration_s: 10.0,
        control_period_s: DT,
        joints: 1,
        torque_limit: vec![6.0],
        q0_solved: None,
        surface_x0: X0,
        surface_normal: [1.0, 0.0, 0.0],
        task_origin: [0.0; 3],
        surface_stiffness: STIFFNESS,
        reference_start: None,
        q_e1: 1.0,
        r_e: 1.0,
        ke: [-0.41421, 0.68296],
        ke_opt: [-0.41421, 0.68296],
        k1_steady: -0.41421,
        surface,
        hold: false,
        body_names: vec!["link".into()],
        verdict: VerdictConfig::default(),
        plant_step: StepChoice {
            substeps: 1,
            step_s: DT,
            automatic: false,
            longest_stable_step_s: None,
            natural_frequency_rad_s: 0.0,
            damping_rate_per_s: 0.0,
            stable: true,
        },
    }
}

/// The summary of `rows` rows `DT` apart whose contact flag is
/// `contact(i)`: in contact the tip sits `DEPTH` inside the face and the
/// sensor reads `G_E · DEPTH`; out of it the tip is 1 cm off the face.
fn summary_of(surface: bool, rows: usize, contact: impl Fn(usize) -> bool) -> Summary {
    let names: Vec<String> = [
        "t", "tau_cmd0", "tau0", "contact", "fx", "fy", "fz", "x", "y", "z",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut values = Vec::with_capacity(rows * names.len());
    for i in 0..rows {
        let c = contact(i);
        let (x, fx) = if c {
            (X0 - DEPTH, STIFFNESS * DEPTH)
        } else {
            (X0 + 0.01, 0.0)
        };
        values.extend_from_slice(&[
            i as f64 * DT,
            0.1,
            0.1,
            if c { 1.0 } else { 0.0 },
            fx,
            0.0,
            0.0,
            x,
            0.5,
            0.0,
        ]);
    }
    let r = RunResult {
        record: Record { names, values },
        log: Record {
            names: Vec::new(),
            values: Vec::new(),
        },
        rows: rows as u64,
        columns: Vec::new(),
        steps: rows as u64,
        completed: true,
        stop_reason: None,
        wall_time_s: 0.0,
    };
    summarise(&params(surface), &r, 0, None).unwrap()
}

/// Row index of time `t` on the grid.
fn row(t: f64) -> usize {
    (t / DT).round() as usize
}

/// The outcome, and the verdict's contact check saying the same word,
/// passed only when the contact was held.
fn outcome(s: &Summary) -> TaskOutcome {
    let check = s.verdict.checks.iter().find(|c| c.name == "contact");
    match s.task {
        TaskOutcome::NoSurface => assert!(check.is_none(), "{:?}", s.verdict),
        task => {
            let c = check.unwrap();
            assert_eq!(c.measured, Measured::Text(task.as_str().into()));
            assert_eq!(c.passed, task == TaskOutcome::ContactHeld);
        }
    }
    s.task
}

/// 10 s, in contact from 1 s to the end: held, and the steady penetration
/// is the mean of `x0 − x` over the final window, `DEPTH` exactly.
#[test]
fn contact_to_the_end_is_contact_held() {
    let s = summary_of(true, 1000, |i| i >= row(1.0));
    assert_eq!(outcome(&s), TaskOutcome::ContactHeld);
    assert!((s.steady_penetration_m.unwrap() - DEPTH).abs() < 1e-15);
    let [a, b] = s.steady_window_s.unwrap();
    assert_eq!(b, 999.0 * DT);
    assert!((b - a - STEADY_WINDOW_S).abs() < 1e-12);
    // A break before the final window does not count against it.
    let s = summary_of(true, 1000, |i| {
        i >= row(1.0) && !(row(3.0)..row(3.5)).contains(&i)
    });
    assert_eq!(outcome(&s), TaskOutcome::ContactHeld);
    assert_eq!(s.contact_transitions, 3);
}

/// In contact at the end but not throughout the final window: a break of
/// half a second inside it, or a run shorter than the window. (Judging
/// "lost" from the window instead of the last sample read this
/// `contact_lost`.)
#[test]
fn contact_at_the_end_but_not_throughout_the_window_is_contact_unsteady() {
    let broken = |i: usize| i >= row(1.0) && !(row(6.0)..row(6.5)).contains(&i);
    let s = summary_of(true, 1000, broken);
    assert_eq!(outcome(&s), TaskOutcome::ContactUnsteady);
    assert_eq!(s.contact_transitions, 3);
    assert_eq!(s.steady_penetration_m, None);
    assert_eq!(s.steady_window_s, None);
    // Regained at the very last sample only.
    let s = summary_of(true, 1000, |i| {
        (row(1.0)..row(8.0)).contains(&i) || i == 999
    });
    assert_eq!(outcome(&s), TaskOutcome::ContactUnsteady);
    // 3 s of run, in contact from 1 s: too short to tell.
    let s = summary_of(true, 300, |i| i >= row(1.0));
    assert_eq!(outcome(&s), TaskOutcome::ContactUnsteady);
    assert_eq!(s.steady_penetration_m, None);
}

/// Touched, then out of contact at the last sample: lost, however long
/// the contact lasted.
#[test]
fn out_of_contact_at_the_last_sample_is_contact_lost() {
    let s = summary_of(true, 1000, |i| (row(1.0)..row(8.0)).contains(&i));
    assert_eq!(outcome(&s), TaskOutcome::ContactLost);
    assert_eq!(s.contact_transitions, 2);
    assert_eq!(s.steady_penetration_m, None);
    // In contact throughout the window but its last sample.
    let s = summary_of(true, 1000, |i| (row(1.0)..999).contains(&i));
    assert_eq!(outcome(&s), TaskOutcome::ContactLost);
}

/// A surface never touched, and no surface at all (whose verdict has no
/// contact check).
#[test]
fn no_contact_is_never_touched_and_no_face_is_no_surface() {
    let s = summary_of(true, 1000, |_| false);
    assert_eq!(outcome(&s), TaskOutcome::NeverTouched);
    assert_eq!(s.contact_onset_s, None);
    let s = summary_of(false, 1000, |_| false);
    assert_eq!(outcome(&s), TaskOutcome::NoSurface);
    assert!(s.verdict.passed, "{:?}", s.verdict);
    assert_eq!(s.predicted_penetration_m, None);
}
