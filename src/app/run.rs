//! `adpsim run`: one scenario on one plant, and its files.

use super::output::{run_into_folder, write_json};
use super::AppError;
use crate::analysis::{Summary, Verdict, SATURATION_WARNING, STEADY_WINDOW_S};
use crate::experiment;
use crate::plant::PlantKind;
use crate::scenario::Scenario;
use crate::setup;
use crate::sim::{CancelToken, Record};
use std::path::Path;

/// `adpsim run`: the scenario on one plant, outputs into `out`, streamed
/// as the run goes ([`run_into_folder`]): a crash keeps the rows up to the
/// last second in `.timeseries.csv.partial`.
pub fn run(
    s: &Scenario,
    kind: PlantKind,
    out: &Path,
    render: RenderRequest,
    cancel: &CancelToken,
) -> Result<Summary, AppError> {
    let model = setup::load_model(s)?;
    for w in &model.inertia_warnings {
        eprintln!("warning: {w}");
    }
    // A mesh the frames need and cannot have is refused before the run.
    #[cfg(feature = "render")]
    if render.frames || render.video {
        crate::render::Renderer::check(&model, &s.render)?;
    }
    let gain = experiment::resolve_gain(s, kind, &model, cancel)?;
    let ctrl = setup::build_controller(s, &model, setup::Purpose::Task { k: gain.0 })?;
    let mut columns = crate::sim::base_signals(model.dof());
    columns.extend(crate::sim::link_signals(s.robot.link_collisions));
    columns.extend(ctrl.signals());
    let written = crate::sim::TableLayout::new(&columns, &setup::constant_columns(&model));
    let (rows, bytes) = timeseries_size_estimate(s, written.keep.len());
    if bytes >= SIZE_WARNING_BYTES {
        eprintln!(
            "{}: about {} ({rows:.0} rows of {} columns); --log-every K keeps every K-th row{}",
            s.output.format.file_name(),
            human_bytes(bytes),
            written.keep.len(),
            if s.output.format == crate::scenario::TimeseriesFormat::Csv {
                ", output.format = \"arrow\" takes about 40 % of the space"
            } else {
                ""
            }
        );
    }
    let frames = (render.frames || render.video).then_some(render.from);
    let mut run = run_into_folder(s, kind, &model, gain, cancel, out, frames, None)?;
    if let Some(rows) = &run.frames {
        let report = render_run(s, &model, rows, &run.plot, out, render, cancel);
        // Ctrl-C after the simulation: the data are whole, the run is not.
        if run.run.summary.completed && cancel.is_cancelled() {
            run.run.summary.completed = false;
            run.run.summary.stop_reason = Some(interrupted_rendering(&report));
        }
        run.run.summary.render = Some(report);
        write_json(&out.join("summary.json"), &run.run.summary)?;
    }
    Ok(run.run.summary)
}

/// A timeseries estimated at this size or more is announced before the run.
pub const SIZE_WARNING_BYTES: f64 = 100e6;

/// The rows and bytes of the timeseries a run of `s` writes with `columns`
/// columns: an estimate (about 16 characters a value in CSV, as in the 20 s
/// paper run's 11.7 MB; 8 bytes in Arrow), for the notice before a long run.
pub fn timeseries_size_estimate(s: &Scenario, columns: usize) -> (f64, f64) {
    let rows =
        (s.timing.duration / s.timing.control_period / s.output.log_every.max(1) as f64).ceil();
    let per_value = match s.output.format {
        crate::scenario::TimeseriesFormat::Csv => 16.0,
        crate::scenario::TimeseriesFormat::Arrow => 8.0,
    };
    (rows, rows * columns as f64 * per_value)
}

/// `1.2 GB`, `350 MB`.
fn human_bytes(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", b / 1e6)
    }
}

/// What to render after a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderRequest {
    /// Keep PNG frames in `frames/`.
    pub frames: bool,
    /// Write `video.mp4`.
    pub video: bool,
    /// The first frame's time, s (0: from the start).
    pub from: f64,
}

/// The stop reason of a run whose simulation completed and whose
/// rendering Ctrl-C stopped (`report`: what [`render_run`] returned).
fn interrupted_rendering(report: &serde_json::Value) -> String {
    let n = |k: &str| report.get(k).and_then(serde_json::Value::as_u64);
    let done = match (n("frames"), n("frames_planned")) {
        (Some(d), Some(p)) => format!(", after {d} of {p} frames"),
        _ => String::new(),
    };
    format!("interrupted while rendering{done} (the simulation completed: its data are whole)")
}

/// Render a run from `frames` (its rows at the frame times, or every row)
/// with the live strip drawn from `timeline` (its envelope, or every row);
/// a renderer failure (no adapter, …) is reported in the returned value
/// and on stderr, and the run's data stay as written. `cancel` stops it
/// between frames, keeping those rendered; cancelled before, it renders
/// nothing.
pub fn render_run(
    s: &Scenario,
    model: &crate::model::Model,
    frames: &Record,
    timeline: &Record,
    out: &Path,
    render: RenderRequest,
    cancel: &CancelToken,
) -> serde_json::Value {
    if cancel.is_cancelled() {
        eprintln!("  no frames or video: the run was interrupted");
        return serde_json::json!({ "frames": 0, "interrupted": true });
    }
    #[cfg(feature = "render")]
    {
        match super::video::render_record(
            s,
            model,
            (frames, timeline),
            out,
            render.frames,
            render.video,
            render.from,
            cancel,
        ) {
            Ok(rep) => {
                if !rep.interrupted {
                    eprintln!(
                        "  rendered {} frames in {:.1} s ({:.1} frames/s) on {}",
                        rep.frames, rep.wall_time_s, rep.frames_per_second, rep.adapter.name
                    );
                }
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
        let _ = (s, model, frames, timeline, out, render);
        let msg =
            "this adpsim was built without the `render` feature: rebuild with `--features render`";
        eprintln!("warning: no frames or video: {msg}");
        serde_json::json!({ "error": msg })
    }
}

/// The verdict in one line: passed, or each check that failed.
fn verdict_line(v: &Verdict) -> String {
    if v.passed {
        format!("  verdict: PASSED ({} checks)\n", v.checks.len())
    } else {
        format!(
            "  verdict: FAILED: {}\n",
            v.failed()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        )
    }
}

/// A short human summary of a run.
pub fn describe(s: &Summary) -> String {
    let mut o = String::new();
    let f = |v: Option<f64>| {
        v.map(|v| format!("{v:.3} s"))
            .unwrap_or_else(|| "never".into())
    };
    o += &format!(
        "{} on {}: {} steps of {} ms{}\n",
        s.scenario,
        s.plant.as_str(),
        s.steps,
        s.control_period_s * 1e3,
        if s.completed {
            String::new()
        } else {
            format!(", STOPPED: {}", s.stop_reason.clone().unwrap_or_default())
        }
    );
    let st = &s.plant_step;
    o += &format!(
        "  plant step {:.4} ms: {} per control period ({}{})\n",
        st.step_s * 1e3,
        match s.plant {
            crate::plant::PlantKind::Analytic => format!("{} substeps", st.substeps),
            crate::plant::PlantKind::Rapier => format!("{} physics x solver steps", st.substeps),
        },
        if st.automatic {
            "chosen from the arm"
        } else {
            "as set"
        },
        st.longest_stable_step_s
            .map(|h| format!(
                "; longest stable step {:.4} ms at the start pose{}",
                h * 1e3,
                if st.stable {
                    ""
                } else {
                    ": UNSTABLE, the step is longer"
                }
            ))
            .unwrap_or_default()
    );
    if let Some(q0) = &s.q0_solved_rad {
        o += &format!(
            "  start pose q(0) = [{}] (robot.q0 omitted: solved by inverse kinematics of x_d(0))\n",
            q0.iter()
                .map(|v| format!("{v:.5}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    o += &format!(
        "  K_e = [{:.5}, {:.5}] (K_e^opt = [{:.5}, {:.5}])\n",
        s.ke[0], s.ke[1], s.ke_opt[0], s.ke_opt[1]
    );
    let expected = s
        .contact_onset_predicted_s
        .map(|t| format!(" (the reference reaches the face at {t:.3} s)"))
        .unwrap_or_default();
    o += &format!(
        "  first contact {}{expected}, {} contact transitions, peak force {:.4} N\n",
        f(s.contact_onset_s),
        s.contact_transitions,
        s.peak_force_n
    );
    let chatter = s.chattering_joints();
    o += &format!(
        "  task: {}{}{}\n",
        s.task.describe(),
        if s.saturated_fraction > SATURATION_WARNING {
            format!(
                "; torques SATURATED {:.1} % of the time",
                s.saturated_fraction * 100.0
            )
        } else {
            String::new()
        },
        if chatter.is_empty() {
            String::new()
        } else {
            format!(
                "; torque command CHATTERS at half the control rate over the last {STEADY_WINDOW_S} s ({})",
                chatter
                    .iter()
                    .map(|(j, a)| format!("joint {j} ±{a:.3} N·m"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    );
    o += &verdict_line(&s.verdict);
    if let Some(l) = &s.link_contact {
        o += &match l.onset_s {
            Some(t) => format!(
                "  LINKS TOUCHED the surface: {} (first at {t:.3} s, {:.3} s in all)\n",
                l.links.join(", "),
                l.duration_s
            ),
            None => "  no link shape touched the surface\n".into(),
        };
    }
    let law = s
        .predicted_penetration_m
        .map(|p| format!(" (law predicts {p:.5} m)"))
        .unwrap_or_default();
    o += &match (s.steady_penetration_m, s.steady_window_s) {
        (Some(pen), Some([a, b])) => {
            format!("  steady penetration {pen:.5} m over {a:.1}–{b:.1} s{law}\n")
        }
        _ => format!(
            "  steady penetration: none (no contact throughout the last {STEADY_WINDOW_S} s){law}\n"
        ),
    };
    let tracking = s
        .tracking_rms_m
        .map(|[x, y, z]| {
            let nt = match (s.tracking_rms_normal_m, s.tracking_rms_tangential_m) {
                (Some(n), Some(t)) => format!(" (normal {n:.2e} m, along the face {t:.2e} m)"),
                _ => String::new(),
            };
            format!("tracking RMS in contact x {x:.2e} m, y {y:.2e} m, z {z:.2e} m{nt}")
        })
        .unwrap_or_else(|| "no tracking in contact (no contact)".into());
    o += &format!(
        "  {tracking}; max |tau| {:?} N·m; saturated {:.1} %; x_r clamped to the workspace at {} steps\n",
        s.max_abs_torque
            .iter()
            .map(|v| (v * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>(),
        s.saturated_fraction * 100.0,
        s.workspace_clamped_steps
    );
    let critic = s
        .cost_critic
        .map(|c| format!(", cost (19) {c:.3}"))
        .unwrap_or_default();
    // Cost (9) needs the path x_d: a held pose has none.
    let cost9 = s
        .cost_admittance
        .map(|c| format!("cost (9) {c:.5}"))
        .unwrap_or_else(|| "cost (9): none (no path tracked)".into());
    o += &format!(
        "  {cost9}{critic}; |w(T)| {:.4}, |w(T) - w(T-1s)| {:.2e}; wall {:.3} s\n",
        s.weights_norm_final, s.weights_rate_final, s.wall_time_s
    );
    o
}
