//! The jobs behind the command-line commands, as library functions.

use super::{task, PlantKind, Scenario, ScenarioError};
use crate::control::SinusoidTorque;
use crate::model::{self, Data, Model};
use crate::sim::{self, RunOptions, RunResult};
use serde::Serialize;
use std::path::Path;

/// What `adpsim inspect` prints: the model's view of one state.
#[derive(Debug, Clone, Serialize)]
pub struct Inspection {
    /// Joint names, root to tip.
    pub joints: Vec<String>,
    /// Joint angles, rad.
    pub q: Vec<f64>,
    /// Joint rates, rad/s.
    pub qd: Vec<f64>,
    /// `M(q)`, n × n, kg·m².
    pub mass_matrix: Vec<Vec<f64>>,
    /// `C(q, q̇)`, n × n, N·m·s/rad.
    pub coriolis: Vec<Vec<f64>>,
    /// `G(q)`, n, N·m.
    pub gravity: Vec<f64>,
    /// End-effector point, m.
    pub ee_position: [f64; 3],
    /// End-effector point Jacobian, 3 × n, m/rad.
    pub jacobian: Vec<Vec<f64>>,
}

/// Evaluate the model at `(q, q̇)`; `None` means the zero pose / at rest.
pub fn inspect(
    model: &Model,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
) -> Result<Inspection, ScenarioError> {
    let n = model.dof();
    let q = q.unwrap_or_else(|| vec![0.0; n]);
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    for (key, v) in [("--q", &q), ("--qd", &qd)] {
        if v.len() != n || v.iter().any(|x| !x.is_finite()) {
            return Err(ScenarioError::OutOfRange {
                key: key.into(),
                value: format!("{v:?}"),
                expected: format!("{n} finite comma-separated numbers (the URDF has {n} joints)"),
            });
        }
    }
    let mut d = Data::new(model);
    let rows = |m: &nalgebra::DMatrix<f64>| {
        (0..m.nrows())
            .map(|i| m.row(i).iter().copied().collect())
            .collect()
    };
    let mass_matrix = rows(model::crba(model, &mut d, &q));
    let coriolis = rows(model::coriolis_matrix(model, &mut d, &q, &qd));
    let gravity = model::gravity_torques(model, &mut d, &q)
        .iter()
        .copied()
        .collect();
    model::ee_jacobian(model, &mut d, &q);
    let jacobian = (0..3)
        .map(|i| d.jacobian.row(i).iter().copied().collect())
        .collect();
    Ok(Inspection {
        joints: model.joint_names(),
        q,
        qd,
        mass_matrix,
        coriolis,
        gravity,
        ee_position: [d.ee_position.x, d.ee_position.y, d.ee_position.z],
        jacobian,
    })
}

/// One plant's part of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PlantSummary {
    /// `analytic` or `rapier`.
    pub plant: String,
    /// Steps taken.
    pub steps: u64,
    /// Reached the end.
    pub completed: bool,
    /// Why not, if not.
    pub stop_reason: Option<String>,
    /// Final joint angles, rad.
    pub q_final: Vec<f64>,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

/// `comparison.json` of the open-loop demo.
#[derive(Debug, Clone, Serialize)]
pub struct DemoComparison {
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Largest `|q_rapier − q_analytic|` over all steps and joints, rad.
    pub max_joint_angle_difference_rad: f64,
    /// RMS of the same over all steps and joints, rad.
    pub rms_joint_angle_difference_rad: f64,
    /// Each plant.
    pub plants: Vec<PlantSummary>,
}

/// Joint-angle difference between two runs' records: (max, RMS) over
/// every common row and joint, rad.
pub fn joint_difference(a: &RunResult, b: &RunResult, n: usize) -> (f64, f64) {
    let rows = a.record.rows().min(b.record.rows());
    let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0usize);
    for i in 0..n {
        let (ca, cb) = (
            a.record.column(&format!("q{i}")).unwrap_or_default(),
            b.record.column(&format!("q{i}")).unwrap_or_default(),
        );
        for r in 0..rows {
            let d = ca[r] - cb[r];
            max = max.max(d.abs());
            sum += d * d;
            count += 1;
        }
    }
    (
        max,
        if count > 0 {
            (sum / count as f64).sqrt()
        } else {
            0.0
        },
    )
}

fn summarise(plant: PlantKind, r: &RunResult, duration: f64, n: usize) -> PlantSummary {
    let last = r.record.rows().saturating_sub(1);
    PlantSummary {
        plant: plant.as_str().into(),
        steps: r.steps,
        completed: r.completed,
        stop_reason: r.stop_reason.clone(),
        q_final: if r.record.rows() > 0 {
            r.record.row(last)[1..1 + n].to_vec()
        } else {
            vec![]
        },
        wall_time_s: r.wall_time_s,
        real_time_factor: duration / r.wall_time_s.max(1e-12),
    }
}

/// The open-loop demo: the scenario's torque profile, no contact, on both
/// plants; writes `timeseries_<plant>.csv` and `comparison.json` into `out`.
pub fn demo(scenario: &Scenario, out: &Path) -> Result<DemoComparison, Box<dyn std::error::Error>> {
    let model = scenario.load_model()?;
    let n = model.dof();
    let mut s = scenario.clone();
    s.surface.enabled = false;
    let opts = RunOptions {
        duration: s.timing.duration,
        log_every: 1,
        max_joint_speed: s.timing.max_joint_speed,
    };
    let mut results = Vec::new();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut plant = s.build_plant(kind, &model)?;
        let mut ctrl = SinusoidTorque {
            terms: s.open_loop.terms.clone(),
        };
        results.push((kind, sim::run(plant.as_mut(), &mut ctrl, &opts)));
    }
    std::fs::create_dir_all(out)?;
    for (kind, r) in &results {
        r.record
            .write_csv(&out.join(format!("timeseries_{}.csv", kind.as_str())))?;
    }
    let (max, rms) = joint_difference(&results[0].1, &results[1].1, n);
    let cmp = DemoComparison {
        duration_s: opts.duration,
        control_period_s: s.timing.control_period,
        max_joint_angle_difference_rad: max,
        rms_joint_angle_difference_rad: rms,
        plants: results
            .iter()
            .map(|(k, r)| summarise(*k, r, opts.duration, n))
            .collect(),
    };
    sim::write_atomic(&out.join("comparison.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &cmp)?;
        writeln!(w)
    })?;
    Ok(cmp)
}

/// Write a weight log (`[t, ŵ_1 … ŵ_l]` rows) as `weights.csv`.
pub fn write_weights(path: &Path, weights: &[f64], nodes: usize) -> std::io::Result<()> {
    sim::write_atomic(path, |w| {
        let mut header = vec!["t".to_string()];
        header.extend((0..nodes).map(|j| format!("w{j}")));
        writeln!(w, "{}", header.join(","))?;
        if nodes > 0 {
            for row in weights.chunks_exact(nodes + 1) {
                let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
                writeln!(w, "{}", line.join(","))?;
            }
        }
        Ok(())
    })
}

/// Write any serialisable value as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    sim::write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        writeln!(w)
    })
}

/// `adpsim run`: the scenario on one plant, outputs into `out`.
pub fn run(
    s: &Scenario,
    kind: PlantKind,
    out: &Path,
    render: RenderRequest,
) -> Result<task::Summary, Box<dyn std::error::Error>> {
    let model = s.load_model()?;
    let (k, learned) = task::resolve_gain(s, kind, &model)?;
    // timeseries.csv is written as the run goes (a crash keeps the rows up
    // to the last second in `.timeseries.csv.partial`).
    let fresh = !out.exists();
    std::fs::create_dir_all(out)?;
    let path = out.join("timeseries.csv");
    let mut stream = crate::sim::CsvStream::create(&path, s.output.log_every)?;
    let mut run = match task::run_task_with_sink(s, kind, &model, k, learned, Some(&mut stream)) {
        Ok(r) => r,
        Err(e) => {
            drop(stream);
            let _ = std::fs::remove_file(path.with_file_name(".timeseries.csv.partial"));
            if fresh {
                let _ = std::fs::remove_dir(out);
            }
            return Err(e.into());
        }
    };
    stream.finish()?;
    write_run_files(s, &run, out)?;
    if render.frames || render.video {
        run.summary.render = Some(render_run(s, &model, &run.result.record, out, render));
        write_json(&out.join("summary.json"), &run.summary)?;
    }
    Ok(run.summary)
}

/// What to render after a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RenderRequest {
    /// Keep PNG frames in `frames/`.
    pub frames: bool,
    /// Write `video.mp4`.
    pub video: bool,
}

/// Render a run's record; a renderer failure (no adapter, …) is reported in
/// the returned value and on stderr, and the run's data stay as written.
pub fn render_run(
    s: &Scenario,
    model: &crate::model::Model,
    record: &crate::sim::Record,
    out: &Path,
    render: RenderRequest,
) -> serde_json::Value {
    #[cfg(feature = "render")]
    {
        match super::video::render_record(s, model, record, out, render.frames, render.video) {
            Ok(rep) => {
                eprintln!(
                    "  rendered {} frames in {:.1} s ({:.1} frames/s) on {}",
                    rep.frames, rep.wall_time_s, rep.frames_per_second, rep.adapter.name
                );
                serde_json::to_value(&rep).unwrap_or(serde_json::Value::Null)
            }
            Err(e) => {
                eprintln!("warning: no frames or video: {e}");
                serde_json::json!({ "error": e.to_string() })
            }
        }
    }
    #[cfg(not(feature = "render"))]
    {
        let _ = (s, model, record, out, render);
        let msg =
            "this adpsim was built without the `render` feature: rebuild with `--features render`";
        eprintln!("warning: no frames or video: {msg}");
        serde_json::json!({ "error": msg })
    }
}

/// A short human summary of a run.
pub fn describe(s: &task::Summary) -> String {
    let mut o = String::new();
    let f = |v: Option<f64>| {
        v.map(|v| format!("{v:.3} s"))
            .unwrap_or_else(|| "never".into())
    };
    o += &format!(
        "{} on {}: {} steps of {} ms{}\n",
        s.scenario,
        s.plant,
        s.steps,
        s.control_period_s * 1e3,
        if s.completed {
            String::new()
        } else {
            format!(", STOPPED: {}", s.stop_reason.clone().unwrap_or_default())
        }
    );
    o += &format!(
        "  K_e = [{:.5}, {:.5}] (K_e^opt = [{:.5}, {:.5}])\n",
        s.ke[0], s.ke[1], s.ke_opt[0], s.ke_opt[1]
    );
    o += &format!(
        "  first contact {}, {} contact transitions, peak force {:.4} N\n",
        f(s.contact_onset_s),
        s.contact_transitions,
        s.peak_force_n
    );
    o += &format!(
        "  steady penetration {:.5} m (law predicts {:.5} m)\n",
        s.steady_penetration_m,
        s.predicted_penetration_m.unwrap_or(f64::NAN)
    );
    o +=
        &format!(
        "  tracking RMS in contact x {:.2e} m, y {:.2e} m; max |tau| {:?} N·m; saturated {:.1} %\n",
        s.tracking_rms_m[0],
        s.tracking_rms_m[1],
        s.max_abs_torque.iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
        s.saturated_fraction * 100.0
    );
    o += &format!(
        "  cost (9) {:.5}, cost (19) {:.3}; |w(T)| {:.4}, |w(T) - w(T-1s)| {:.2e}; wall {:.3} s\n",
        s.cost_admittance, s.cost_critic, s.weights_norm_final, s.weights_rate_final, s.wall_time_s
    );
    o
}

/// The rows of a run that `timeseries.csv` holds: every
/// `output.log_every`-th control step.
pub fn logged_record(s: &Scenario, run: &task::TaskRun) -> crate::sim::Record {
    let mut record = run.result.record.clone();
    let every = s.output.log_every;
    if every > 1 {
        let w = record.names.len();
        record.values = record
            .values
            .chunks_exact(w)
            .step_by(every)
            .flatten()
            .copied()
            .collect();
    }
    record
}

/// Write a task run's files (timeseries, weights, summary, Figs. 4–5) into `out`.
pub fn write_task_outputs(
    s: &Scenario,
    run: &task::TaskRun,
    out: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out)?;
    logged_record(s, run).write_csv(&out.join("timeseries.csv"))?;
    write_run_files(s, run, out)
}

/// Write a task run's files other than `timeseries.csv` (weights, summary,
/// Figs. 4–5) into `out`.
pub fn write_run_files(
    s: &Scenario,
    run: &task::TaskRun,
    out: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out)?;
    write_weights(&out.join("weights.csv"), &run.weights, run.nodes)?;
    write_json(&out.join("summary.json"), &run.summary)?;
    if s.output.plots && s.controller.kind != super::ControllerKind::OpenLoop {
        let rec = &run.result.record;
        crate::plot::fig4_tracking(&out.join("fig4_tracking.png"), rec, &run.summary.plant)?;
        crate::plot::fig5_control(
            &out.join("fig5_control.png"),
            rec,
            &run.weights,
            run.nodes,
            s.robot.torque_limit,
            s.robot.q0.len(),
        )?;
    }
    Ok(())
}

/// `comparison.json` of `adpsim compare`.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The gain both plants used.
    pub ke: [f64; 2],
    /// Largest `|q_rapier − q_analytic|` over all steps and joints, rad.
    pub max_joint_angle_difference_rad: f64,
    /// RMS of the same, rad.
    pub rms_joint_angle_difference_rad: f64,
    /// Each plant's summary, analytic first.
    pub plants: Vec<task::Summary>,
}

/// `adpsim compare`: the same scenario (and gain) on both plants.
pub fn compare(s: &Scenario, out: &Path) -> Result<Comparison, Box<dyn std::error::Error>> {
    let model = s.load_model()?;
    // A learnt gain is learnt once, on the physics engine, and used on both.
    let (k, learned) = task::resolve_gain(s, PlantKind::Rapier, &model)?;
    let runs: Vec<(PlantKind, task::TaskRun)> = [PlantKind::Analytic, PlantKind::Rapier]
        .into_iter()
        .map(|kind| task::run_task(s, kind, &model, k, learned.clone()).map(|r| (kind, r)))
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(out)?;
    for (kind, run) in &runs {
        write_task_outputs(s, run, &out.join(kind.as_str()))?;
    }
    let (max, rms) = joint_difference(&runs[0].1.result, &runs[1].1.result, model.dof());
    let cmp = Comparison {
        ke: k,
        max_joint_angle_difference_rad: max,
        rms_joint_angle_difference_rad: rms,
        plants: runs.iter().map(|(_, r)| r.summary.clone()).collect(),
    };
    write_json(&out.join("comparison.json"), &cmp)?;
    if s.output.plots {
        crate::plot::comparison(
            &out.join("comparison.png"),
            ("analytic", &runs[0].1.result.record),
            ("rapier", &runs[1].1.result.record),
            model.dof(),
        )?;
    }
    Ok(cmp)
}
