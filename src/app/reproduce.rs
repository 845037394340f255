//! `adpsim reproduce`: the paper's Sec. 4.2 on the physics engine, with a
//! report of each claim beside what was measured.

use super::output::{run_into_folder, write_json, FolderRun};
use super::run::{render_run, RenderRequest};
use super::{plot, AppError};
use crate::analysis::{LearnedGain, Summary};
use crate::control::admittance::Coordinates;
use crate::experiment;
use crate::plant::PlantKind;
use crate::scenario::{ControllerKind, Scenario};
use crate::setup;
use crate::sim::{CancelToken, MissingSignal};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One row of the report's claim table.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// Where the paper says it.
    pub source: String,
    /// What the paper claims.
    pub claim: String,
    /// What we measured.
    pub measured: String,
    /// The test applied.
    pub criterion: String,
    /// Whether it holds.
    pub holds: bool,
}

/// Everything `reproduce` measured (`reproduce.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    /// Plant used.
    pub plant: String,
    /// `K_e^opt`.
    pub ke_opt: [f64; 2],
    /// What the probing episode learnt in each coordinate choice (or why it failed).
    pub learned: Vec<Result<LearnedGain, String>>,
    /// Each task run's summary, by gain label.
    pub runs: Vec<(String, Summary)>,
    /// The claim table.
    pub claims: Vec<Claim>,
    /// Each gain's Fig. 6 numbers over its run and the same run from the
    /// two starts one ulp from `q0`, by gain label: the spread round-off
    /// alone gives them, which Fig. 6's claims compare.
    pub spreads: Vec<(String, Spread)>,
    /// The baselines (`computed_torque`, `fixed_admittance`) on the same
    /// plant and task, beside the ADP scheme with `K_e^opt`, by controller
    /// kind; a baseline that failed to run holds its error.
    pub baselines: Vec<(String, Result<Summary, String>)>,
    /// The video of the K_e^opt run (or why there is none).
    pub render: Option<serde_json::Value>,
    /// The actuator bound `A` per joint, N·m.
    pub torque_limit: Vec<f64>,
    /// Wall time of the whole job, s.
    pub wall_time_s: f64,
}

/// A per-joint bound as one number when every joint has it.
fn bound_text(a: &[f64]) -> String {
    match a.first() {
        Some(first) if a.iter().all(|v| v == first) => first.to_string(),
        _ => format!("{a:?}"),
    }
}

/// A metric scaled and formatted, or `—` where it does not apply.
fn num(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map(|v| format!("{:.prec$}", v * scale))
        .unwrap_or_else(|| "—".into())
}

/// A metric in `{:.6e}`, or `—` where it does not apply.
fn sci(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6e}")).unwrap_or_else(|| "—".into())
}

/// An `(x, y)` metric scaled and formatted as `x, y`, or `—`.
fn pair(v: Option<[f64; 2]>, scale: f64, prec: usize) -> String {
    v.map(|[a, b]| format!("{:.prec$}, {:.prec$}", a * scale, b * scale))
        .unwrap_or_else(|| "—".into())
}

fn fmt_k(k: [f64; 2]) -> String {
    format!("[{:.5}, {:.5}]", k[0], k[1])
}

/// Run the reproduction into `out` on `kind` (the Rapier plant by default).
pub fn reproduce(
    s: &Scenario,
    kind: PlantKind,
    out: &Path,
    video: bool,
    cancel: &CancelToken,
) -> Result<Reproduction, AppError> {
    let start = std::time::Instant::now();
    let model = setup::load_model(s)?;
    // A mesh the video needs and cannot have is refused before the runs.
    #[cfg(feature = "render")]
    if video {
        crate::render::Renderer::check(&model, &s.render)?;
    }
    let k_opt = setup::optimal_gain(s)?;
    std::fs::create_dir_all(out)?;
    // 1. Learn K_e^pro in both coordinate choices.
    let mut learned = Vec::new();
    let mut runs: Vec<(String, FolderRun)> = Vec::new();
    let mut labels = vec![("opt".to_string(), k_opt, None)];
    for (coords, label) in [
        (Coordinates::Absolute, "pro"),
        (Coordinates::Contact, "pro-contact"),
    ] {
        match experiment::learn_gain(s, kind, &model, coords, cancel) {
            Ok((g, _)) => {
                labels.push((label.to_string(), g.k, Some(g.clone())));
                learned.push(Ok(g));
            }
            Err(e) => learned.push(Err(e.to_string())),
        }
    }
    // 2. The task with each gain, the numbers the claims need taken as it goes.
    let mut stats = Vec::new();
    for (i, (label, k, g)) in labels.into_iter().enumerate() {
        let mut st = ClaimStats::default();
        // The video shows the K_e^opt run.
        let frames = (video && i == 0).then_some(0.0);
        let run = run_into_folder(
            s,
            kind,
            &model,
            (k, g),
            cancel,
            &out.join(&label),
            frames,
            Some(&mut st),
        )?;
        runs.push((label, run));
        stats.push(st.finish()?);
    }
    // 3. The paper's figures: Figs. 4–5 of the K_e^opt run at the top level, Fig. 6 across gains.
    if s.output.plots {
        for name in ["fig4_tracking.png", "fig5_control.png"] {
            std::fs::copy(out.join(&runs[0].0).join(name), out.join(name))?;
        }
        let recs: Vec<(&str, &crate::sim::Record)> =
            runs.iter().map(|(l, r)| (l.as_str(), &r.plot)).collect();
        plot::fig6_gains(
            &out.join("fig6_gains.png"),
            &recs,
            &setup::task_frame(s),
            s.admittance.q_e1,
            s.admittance.force_weight(s.surface.stiffness),
            s.timing.control_period,
        )?;
    }
    // The spread round-off alone gives each gain's Fig. 6 numbers: the same
    // run from starts one unit in the last place away (the untrained
    // transient amplifies such differences), so that one gain is called
    // better than another only when their spreads do not overlap.
    let mut spreads = Vec::new();
    for ((_, run), st) in runs.iter().zip(&stats) {
        let mut spread = Spread::of(&run.run.summary, st);
        for ulp in [-1i64, 1] {
            let mut sn = s.clone();
            let mut q0 = setup::start_pose(s, &model).to_vec();
            if let Some(last) = q0.last_mut() {
                *last = f64::from_bits((last.to_bits() as i64 + ulp) as u64);
            }
            sn.robot.q0 = Some(q0);
            let mut cs = ClaimStats::default();
            let learned = run.run.summary.ke_learned.clone();
            let n = experiment::run_task_streamed(
                &sn,
                kind,
                &model,
                run.run.summary.ke,
                learned,
                cancel,
                &mut cs,
            )
            .map_err(AppError::from)?;
            spread.add(&n.summary, &cs.finish()?);
        }
        spreads.push(spread);
    }
    let claims = claims(s, &model.effort_limits(), &runs, &stats, &spreads);
    // 4. The baselines a reviewer asks for, on the same plant and task.
    let mut baselines = Vec::new();
    for kind_b in [
        ControllerKind::ComputedTorque,
        ControllerKind::FixedAdmittance,
    ] {
        let mut sb = s.clone();
        sb.controller.kind = kind_b;
        let label = kind_b.as_str().to_string();
        let dir = out.join("baselines").join(&label);
        let r = run_into_folder(&sb, kind, &model, (k_opt, None), cancel, &dir, None, None)
            .map(|run| run.run.summary)
            .map_err(|e| e.to_string());
        baselines.push((label, r));
    }
    let render = runs[0].1.frames.as_ref().map(|frames| {
        render_run(
            s,
            &model,
            frames,
            &runs[0].1.plot,
            out,
            RenderRequest {
                frames: false,
                video: true,
                from: 0.0,
            },
            cancel,
        )
    });
    let rep = Reproduction {
        plant: kind.as_str().into(),
        ke_opt: k_opt,
        learned,
        runs: runs
            .iter()
            .map(|(l, r)| (l.clone(), r.run.summary.clone()))
            .collect(),
        claims,
        spreads: runs
            .iter()
            .map(|(l, _)| l.clone())
            .zip(spreads.iter().copied())
            .collect(),
        baselines,
        render,
        torque_limit: model.effort_limits(),
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    write_json(&out.join("reproduce.json"), &rep)?;
    let md = report_markdown(s, &rep);
    crate::sim::write_atomic(&out.join("report.md"), |w| w.write_all(md.as_bytes()))?;
    Ok(rep)
}

/// The numbers of a task run the claims need besides its summary, taken
/// row by row as the run goes.
#[derive(Debug, Clone, Default)]
struct ClaimStats {
    /// `t, x, y, x_r, y_r, x_d, modified` in the record.
    idx: Option<Result<[usize; 7], MissingSignal>>,
    width: usize,
    /// Peak `|(x − x_r, y − y_r)|` over `t < 0.5` s.
    early: f64,
    /// First time the modifier was on.
    mod_onset: Option<f64>,
    /// `Σ (x − x_d)²` and the rows.
    sum_xd: f64,
    rows: usize,
}

/// [`ClaimStats`] at the end of a run.
#[derive(Debug, Clone, Copy)]
struct Stats {
    early: f64,
    mod_onset: Option<f64>,
    /// RMS `x − x_d` over the run.
    rms_xd: f64,
}

impl ClaimStats {
    fn finish(self) -> Result<Stats, MissingSignal> {
        if let Some(Err(e)) = self.idx {
            return Err(e);
        }
        Ok(Stats {
            early: self.early,
            mod_onset: self.mod_onset,
            rms_xd: (self.sum_xd / self.rows.max(1) as f64).sqrt(),
        })
    }
}

impl crate::sim::RowSink for ClaimStats {
    fn header(&mut self, columns: &[crate::control::Signal]) {
        self.width = columns.len();
        let find = |n: &str| {
            columns
                .iter()
                .position(|c| c.name == n)
                .ok_or_else(|| MissingSignal {
                    name: n.into(),
                    available: columns
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
        };
        self.idx = Some((|| {
            Ok([
                find("t")?,
                find("x")?,
                find("y")?,
                find("x_r")?,
                find("y_r")?,
                find("x_d")?,
                find("modified")?,
            ])
        })());
        self.sum_xd = -0.0;
    }

    fn rows(&mut self, rows: &[f64]) {
        let Some(Ok([t, x, y, xr, yr, xd, m])) = self.idx else {
            return;
        };
        for r in rows.chunks_exact(self.width.max(1)) {
            if r[t] < 0.5 {
                self.early = self.early.max((r[x] - r[xr]).hypot(r[y] - r[yr]));
            }
            if self.mod_onset.is_none() && r[m] > 0.5 {
                self.mod_onset = Some(r[t]);
            }
            let e = r[x] - r[xd];
            self.sum_xd += e * e;
            self.rows += 1;
        }
    }
}

/// A gain's cost (9) and RMS `x − x_d` over its run and the same run from
/// the starts one ulp away: `[min, max]` of each.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Cost (9), `[min, max]`.
    pub cost: [f64; 2],
    /// RMS of `x − x_d` over the run, m, `[min, max]`.
    pub rms_xd: [f64; 2],
}

impl Spread {
    fn of(sum: &Summary, st: &Stats) -> Self {
        Self {
            cost: [sum.cost_admittance.unwrap_or(f64::NAN); 2],
            rms_xd: [st.rms_xd; 2],
        }
    }

    fn add(&mut self, sum: &Summary, st: &Stats) {
        let widen = |r: &mut [f64; 2], v: f64| *r = [r[0].min(v), r[1].max(v)];
        widen(&mut self.cost, sum.cost_admittance.unwrap_or(f64::NAN));
        widen(&mut self.rms_xd, st.rms_xd);
    }
}

/// The measured text of gain `label`'s value `v` (spread `r`) against
/// K_e^opt's `o` (spread `ro`), each written by `fmt`.
fn with_spreads(
    label: &str,
    (v, r): (f64, [f64; 2]),
    (o, ro): (f64, [f64; 2]),
    fmt: fn(f64) -> String,
) -> String {
    let range = |r: [f64; 2]| format!("{}–{}", fmt(r[0]), fmt(r[1]));
    let overlap = r[0] <= ro[1] && ro[0] <= r[1];
    format!(
        "{} with K_e^{label} ({} from starts one ulp apart), {} with K_e^opt ({}){}",
        fmt(v),
        range(r),
        fmt(o),
        range(ro),
        if overlap {
            "; the spreads overlap: no difference is measured"
        } else {
            ""
        }
    )
}

fn claims(
    s: &Scenario,
    bound: &[f64],
    runs: &[(String, FolderRun)],
    stats: &[Stats],
    spreads: &[Spread],
) -> Vec<Claim> {
    let sum = &runs[0].1.run.summary;
    let early = stats[0].early;
    let before = sum.tracking_rms_before_contact_m.unwrap_or([f64::NAN; 3]);
    let before_norm = before[0].hypot(before[1]);
    let mod_onset = stats[0].mod_onset;
    let pen_pred = s.surface.x0 * (1.0 - 1.0 / 2f64.sqrt());
    let mut c = vec![
        Claim {
            source: "Fig. 4".into(),
            claim: "a large transient while the weights are untrained".into(),
            measured: format!("peak |x − x_r| in the first 0.5 s: {:.2} mm", early * 1e3),
            criterion: "peak > 5 × the RMS error of the second before contact".into(),
            holds: early > 5.0 * before_norm,
        },
        Claim {
            source: "Fig. 4".into(),
            claim: "tracking error reduced to an acceptable range before t = 4.2 s".into(),
            measured: format!(
                "RMS |x − x_r| over the second before contact: {:.3} mm",
                before_norm * 1e3
            ),
            criterion: "< 1 mm".into(),
            holds: before_norm < 1e-3,
        },
        Claim {
            source: "Fig. 4".into(),
            claim: "the modified trajectory departs from the reference at about t = 4.2 s".into(),
            measured: mod_onset
                .map(|t| format!("modification starts at t = {t:.3} s"))
                .unwrap_or("never".into()),
            criterion: "within 0.05 s of 4.2 s".into(),
            holds: mod_onset.map(|t| (t - 4.2).abs() <= 0.05).unwrap_or(false),
        },
        Claim {
            source: "Fig. 4".into(),
            claim: "the actual trajectory follows the modified one".into(),
            measured: format!(
                "RMS x − x_r {:.3} mm, y − y_r {:.3} mm from contact to the end",
                sum.tracking_rms_m.map_or(f64::NAN, |v| v[0]) * 1e3,
                sum.tracking_rms_m.map_or(f64::NAN, |v| v[1]) * 1e3
            ),
            criterion: "both < 2 mm".into(),
            holds: sum
                .tracking_rms_m
                .is_some_and(|v| v[0] < 2e-3 && v[1] < 2e-3),
        },
        Claim {
            source: "Fig. 5".into(),
            claim: format!("the torques stay inside ±{} N·m", bound_text(bound)),
            measured: format!(
                "max |τ_cmd| = {:?} N·m (the controller's command, before the actuator's clamp), {:.2} % of samples within 1 % of the bound",
                sum.max_abs_torque_command
                    .iter()
                    .map(|v| (v * 1e4).round() / 1e4)
                    .collect::<Vec<_>>(),
                sum.saturated_fraction * 100.0
            ),
            criterion: "max |τ_cmd| ≤ A".into(),
            holds: sum
                .max_abs_torque_command
                .iter()
                .zip(bound)
                .all(|(v, a)| v <= a),
        },
        Claim {
            source: "Fig. 5".into(),
            claim: "the weights settle to constants".into(),
            measured: format!(
                "‖ŵ(T) − ŵ(T − 1 s)‖ = {:.2e} (‖ŵ(T)‖ = {:.4})",
                sum.weights_rate_final, sum.weights_norm_final
            ),
            criterion: "< 1e−4".into(),
            holds: sum.weights_rate_final < 1e-4,
        },
        Claim {
            source: "law (16) with (48)".into(),
            claim: "in steady contact with K_e^opt the penetration is x0 (1 − 1/√2)".into(),
            measured: format!(
                "{:.3} mm over the last 5 s (predicted {:.3} mm)",
                sum.steady_penetration_m.map_or(f64::NAN, |v| v * 1e3),
                pen_pred * 1e3
            ),
            criterion: "within 5 %".into(),
            holds: sum
                .steady_penetration_m
                .is_some_and(|v| ((v - pen_pred) / pen_pred).abs() < 0.05),
        },
    ];
    let opt = &spreads[0];
    for (((label, run), st), spread) in runs.iter().zip(stats).zip(spreads).skip(1) {
        let p = &run.run.summary;
        c.push(Claim {
            source: "Fig. 6".into(),
            claim: format!("with K_e^{label} the cost (9) is smaller than with K_e^opt"),
            measured: format!(
                "cost (9): {} (K_e^{label} = {}){}",
                with_spreads(
                    label,
                    (p.cost_admittance.unwrap_or(f64::NAN), spread.cost),
                    (sum.cost_admittance.unwrap_or(f64::NAN), opt.cost),
                    |v| format!("{v:.6e}")
                ),
                fmt_k(p.ke),
                if p.completed {
                    String::new()
                } else {
                    " (the K_e^pro run stopped early)".into()
                }
            ),
            criterion: "every K_e^pro run below every K_e^opt run (each from the start and its two neighbours one ulp away), run completed".into(),
            holds: p.completed && spread.cost[1] < opt.cost[0],
        });
        let eo = stats[0].rms_xd;
        c.push(Claim {
            source: "Fig. 6".into(),
            claim: format!(
                "with K_e^{label} the tracking error x − x_d is smaller than with K_e^opt"
            ),
            measured: format!(
                "RMS x − x_d, mm: {}",
                with_spreads(
                    label,
                    (st.rms_xd, spread.rms_xd),
                    (eo, opt.rms_xd),
                    |v| format!("{:.4}", v * 1e3)
                )
            ),
            criterion: "every K_e^pro run below every K_e^opt run (as above), run completed".into(),
            holds: p.completed && spread.rms_xd[1] < opt.rms_xd[0],
        });
    }
    c
}

/// The report's "completed" cell: `yes`, or `no: <stop reason>`.
fn completed_cell(sm: &Summary) -> String {
    if sm.completed {
        "yes".to_string()
    } else {
        format!("no: {}", sm.stop_reason.clone().unwrap_or_default())
    }
}

/// The report's contact-onset cell, s, or `—`.
fn onset_cell(sm: &Summary) -> String {
    sm.contact_onset_s
        .map(|t| format!("{t:.3}"))
        .unwrap_or("—".into())
}

fn report_markdown(s: &Scenario, r: &Reproduction) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# adpsim reproduction of Zhan, Huang, Yang (2021), Sec. 4.2\n"
    );
    let _ = writeln!(
        o,
        "Plant: **{}**; control period {} ms; {} s per run; A = {} N·m; surface x0 = {} m, G_E = {} N/m, C_E = {} N·s/m. \
         Wall time of the whole job: {:.1} s.\n",
        r.plant,
        s.timing.control_period * 1e3,
        s.timing.duration,
        bound_text(&r.torque_limit),
        s.surface.x0,
        s.surface.stiffness,
        s.surface.damping,
        r.wall_time_s
    );
    let _ = writeln!(o, "## The paper's claims beside what we measured\n");
    let _ = writeln!(
        o,
        "Figs. 4–5 and the first rows are the run with K_e^opt; Fig. 6 compares the gains.\n"
    );
    let _ = writeln!(o, "| source | claim | measured | criterion | holds |");
    let _ = writeln!(o, "|---|---|---|---|---|");
    let cell = |s: &str| s.replace('|', "\\|");
    for c in &r.claims {
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} |",
            cell(&c.source),
            cell(&c.claim),
            cell(&c.measured),
            cell(&c.criterion),
            if c.holds { "yes" } else { "**no**" }
        );
    }
    let _ = writeln!(o, "\n## Gains\n");
    let _ = writeln!(
        o,
        "- K_e^opt (ARE with the true C_E, G_E): {}",
        fmt_k(r.ke_opt)
    );
    for l in &r.learned {
        match l {
            Ok(g) => {
                let _ = writeln!(
                    o,
                    "- K_e^pro, {} coordinates: {} — rank {} of {} needed, {} intervals, {} iterations, max |K − K_opt| = {:.2e}{}",
                    g.coordinates.as_str(),
                    fmt_k(g.k),
                    g.rank,
                    g.rank_needed,
                    g.intervals,
                    g.iterations,
                    g.distance_to_opt,
                    g.first_contact_x.map(|x| format!(", x̂0 = {x:.5} m")).unwrap_or_default()
                );
            }
            Err(e) => {
                let _ = writeln!(o, "- learning failed: {e}");
            }
        }
    }
    let _ = writeln!(o, "\n## Runs\n");
    let _ = writeln!(o, "| gain | K_e | completed | contact onset (s) | steady penetration (mm) | tracking RMS x, y (mm) | cost (9) | cost (19) | ‖ŵ(T)‖ |");
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|");
    for (label, sm) in &r.runs {
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.4} |",
            label,
            fmt_k(sm.ke),
            completed_cell(sm),
            onset_cell(sm),
            num(sm.steady_penetration_m, 1e3, 3),
            pair(sm.tracking_rms_m.map(|v| [v[0], v[1]]), 1e3, 3),
            sci(sm.cost_admittance),
            sm.cost_critic
                .map(|c| format!("{c:.4e}"))
                .unwrap_or_else(|| "—".into()),
            sm.weights_norm_final
        );
    }
    let _ = writeln!(o, "\n## Baselines\n");
    let _ = writeln!(
        o,
        "The same task on the same plant with the ADP scheme's blocks swapped for the usual alternatives: \
         `computed_torque` keeps the optimal modifier (K_e^opt) and CLIK but replaces the critic by computed torque \
         (ω = {} rad/s, ζ = {}) saturated at ±A; `fixed_admittance` keeps CLIK and the critic but replaces (16) by \
         M_a ë + D_a ė + K_a e = F (M_a = {} kg, D_a = {} N·s/m, K_a = {} N/m). Outputs in `baselines/<kind>/`.\n",
        s.computed_torque.natural_frequency,
        s.computed_torque.damping_ratio,
        s.fixed_admittance.mass,
        s.fixed_admittance.damping,
        s.fixed_admittance.stiffness
    );
    let _ = writeln!(o, "| controller | completed | contact onset (s) | steady penetration (mm) | predicted (mm) | tracking RMS x, y (mm) | peak F (N) | cost (9) | max \\|τ\\| (N·m) | saturated (%) |");
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|");
    let adp = r
        .runs
        .first()
        .map(|(_, sm)| ("adp (K_e^opt)".to_string(), Ok(sm.clone())));
    for (label, res) in adp.into_iter().chain(r.baselines.iter().cloned()) {
        match res {
            Ok(sm) => {
                let _ = writeln!(
                    o,
                    "| {} | {} | {} | {} | {} | {} | {:.4} | {} | {} | {:.2} |",
                    label,
                    completed_cell(&sm),
                    onset_cell(&sm),
                    num(sm.steady_penetration_m, 1e3, 3),
                    num(sm.predicted_penetration_m, 1e3, 3),
                    pair(sm.tracking_rms_m.map(|v| [v[0], v[1]]), 1e3, 3),
                    sm.peak_force_n,
                    sci(sm.cost_admittance),
                    sm.max_abs_torque
                        .iter()
                        .map(|v| format!("{v:.3}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    sm.saturated_fraction * 100.0
                );
            }
            Err(e) => {
                let _ = writeln!(
                    o,
                    "| {label} | failed: {} | | | | | | | | |",
                    e.replace('|', "\\|")
                );
            }
        }
    }
    let _ = writeln!(
        o,
        "\nFigures: `fig4_tracking.png`, `fig5_control.png` (K_e^opt run), `fig6_gains.png` (all gains). \
         Each gain's run is in its own folder with `timeseries.csv`, `weights.csv`, `summary.json` and its own Figs. 4–5.\n"
    );
    let _ = writeln!(
        o,
        "On reading the results: learning in absolute coordinates `ξ = [x, x_d]` fits a linear gain to a surface law with an \
         affine term (`x0 ≠ 0`), so what it learns depends on the probe (docs/scheme.md, the design model); contact coordinates remove the \
         affine term. Whether Fig. 6's claim holds is measured above, not assumed."
    );
    o
}
