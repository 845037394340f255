//! The figures: the paper's Figs. 4–6 and the plant comparison.

use super::axis::Scale;
use super::{column, figure, figure_grid, Panel, PlotError, Series, COLORS};
use crate::analysis::{task_column, TaskSignal};
use crate::control::TaskFrame;
use crate::sim::Record;
use plotters::prelude::*;
use std::path::Path;

/// Fig. 4 in the surface's task frame `frame` (on the paper's wall the
/// world's, where each signal is the paper's): (a) the normal coordinate
/// `c_n = (p − o)·n` of the desired, modified and actual tip with the face
/// `x0`; (b) the tracking error `p − p_r` along the normal and the
/// tangents; (c) the sensed normal force `F_n = F·n` in mN, the signal the
/// interaction control acts on.
pub fn fig4_tracking(
    path: &Path,
    rec: &Record,
    plant: &str,
    frame: &TaskFrame,
) -> Result<(), PlotError> {
    let t = column(rec, "t", "fig4_tracking.png")?;
    figure(path, 1200, 380, &fig4_panels(&t, rec, plant, frame)?)
}

/// `signal` of `rec` in `frame`: its column where the record has one (a
/// plot envelope computes it row by row before bucketing, in the same
/// frame), else computed from the world columns row by row.
pub fn task_signal(
    rec: &Record,
    signal: TaskSignal,
    frame: &TaskFrame,
    plot: &str,
) -> Result<Vec<f64>, PlotError> {
    if let Ok(c) = rec.column(signal.name()) {
        return Ok(c);
    }
    task_column(signal, frame, &rec.names, &rec.values).ok_or_else(|| PlotError::MissingColumn {
        plot: plot.into(),
        column: format!(
            "{} (or the world columns it is computed from)",
            signal.name()
        ),
    })
}

/// The three panels of [`fig4_tracking`] over the times `t` of `rec`.
pub fn fig4_panels<'a>(
    t: &'a [f64],
    rec: &Record,
    plant: &str,
    frame: &TaskFrame,
) -> Result<Vec<Panel<'a>>, PlotError> {
    let p = "fig4_tracking.png";
    let get = |s: TaskSignal| task_signal(rec, s, frame, p);
    let (x, xd, xr, f_n) = (
        get(TaskSignal::Normal)?,
        get(TaskSignal::NormalDesired)?,
        get(TaskSignal::NormalReference)?,
        get(TaskSignal::ForceNormal)?,
    );
    let mut xs = vec![
        Series::line("desired x_d", t, xd, COLORS[7]).dashed(),
        Series::line("modified x_r", t, xr, COLORS[1]),
        Series::line("actual x", t, x, COLORS[0]),
    ];
    // The face: the column is its offset along the normal from the world's
    // origin, `point·n`; in the task frame `(point − o)·n`. Without a
    // surface the column is absent or holds no number.
    if let Ok(sx) = rec.column("surface_x") {
        if sx.iter().any(|v| v.is_finite()) {
            let on = frame.origin.dot(&frame.normal);
            let x0 = if on == 0.0 {
                sx
            } else {
                sx.iter().map(|v| v - on).collect()
            };
            xs.insert(0, Series::line("surface x0", t, x0, BLACK).dashed());
        }
    }
    let mut errors = vec![
        Series::line(
            "normal (p − p_r)·n",
            t,
            get(TaskSignal::ErrorNormal)?,
            COLORS[0],
        ),
        Series::line(
            "tangent (p − p_r)·t₁",
            t,
            get(TaskSignal::ErrorTangent1)?,
            COLORS[2],
        ),
    ];
    // A planar task tracks no second tangent.
    if let Ok(e2) = get(TaskSignal::ErrorTangent2) {
        errors.push(Series::line("tangent (p − p_r)·t₂", t, e2, COLORS[3]));
    }
    let f_mn: Vec<f64> = f_n.iter().map(|f| f * 1e3).collect();
    Ok(vec![
        Panel::new(
            format!("Fig. 4a — normal coordinate (the paper's x) and the surface ({plant} plant)"),
            "time t (s)",
            "c_n = (p − o)·n (m)",
            xs,
        ),
        Panel::new(
            "Fig. 4b — tracking errors in the task frame (n, t₁, t₂)",
            "time t (s)",
            "error (m)",
            errors,
        ),
        Panel::new(
            "Fig. 4c — normal contact force (the signal of interaction control)",
            "time t (s)",
            "F_n = F·n (mN)",
            vec![Series::line("sensed F_n", t, f_mn, COLORS[4])],
        ),
    ])
}

/// Holding a pose: `q_i − q_r,i` of each of the `n` joints over time, one
/// panel per joint (each on its own scale).
pub fn hold_errors(path: &Path, rec: &Record, plant: &str, n: usize) -> Result<(), PlotError> {
    let p = "hold_errors.png";
    let t = column(rec, "t", p)?;
    let mut panels = Vec::new();
    for i in 0..n {
        let e = difference(rec, &format!("q{i}"), &format!("q_r{i}"), p)?;
        panels.push(
            Panel::new(
                format!(
                    "joint {}: q{i} − q_r{i} holding the pose ({plant} plant)",
                    i + 1
                ),
                "time t (s)",
                "error (rad or m)",
                vec![Series::line(
                    format!("q{i} − q_r{i}"),
                    &t,
                    e,
                    COLORS[i % 10],
                )],
            )
            .without_legend(),
        );
    }
    figure(path, 1200, 200, &panels)
}

/// `a − b` of a record: its derived column `a-b` where it has one (an
/// [`Envelope`](crate::sim::Envelope) computes it row by row before
/// decimating), else computed from the two columns.
fn difference(rec: &Record, a: &str, b: &str, plot: &str) -> Result<Vec<f64>, PlotError> {
    if let Ok(d) = rec.column(&format!("{a}-{b}")) {
        return Ok(d);
    }
    let (va, vb) = (column(rec, a, plot)?, column(rec, b, plot)?);
    Ok(va.iter().zip(&vb).map(|(a, b)| a - b).collect())
}

/// Fig. 5: joint torques with the ±A bounds; the critic weights (when
/// `weights`, rows `[t, ŵ…]`, has any).
pub fn fig5_control(
    path: &Path,
    rec: &Record,
    weights: &Record,
    a: &[f64],
    n: usize,
) -> Result<(), PlotError> {
    let p = "fig5_control.png";
    let t = column(rec, "t", p)?;
    let mut torque = Vec::new();
    for i in 0..n {
        torque.push(Series::line(
            format!("τ{} (joint {})", i + 1, i + 1),
            &t,
            column(rec, &format!("tau{i}"), p)?,
            COLORS[i % 10],
        ));
    }
    // One dashed pair per distinct bound, naming its joints when they differ.
    let mut bounds: Vec<f64> = a.to_vec();
    bounds.sort_by(f64::total_cmp);
    bounds.dedup();
    for &b in &bounds {
        let label = if bounds.len() == 1 {
            format!("±A = ±{b} N·m")
        } else {
            let joints: Vec<String> = (0..a.len())
                .filter(|&i| a[i] == b)
                .map(|i| (i + 1).to_string())
                .collect();
            format!("±A = ±{b} N·m (joint {})", joints.join(", "))
        };
        torque.push(Series::line(label, &t, vec![b; t.len()], BLACK).dashed());
        torque.push(Series::line("", &t, vec![-b; t.len()], BLACK).dashed());
    }
    let nodes = weights.names.len().saturating_sub(1);
    let wt: Vec<f64> = if nodes > 0 {
        weights.column_at(0)
    } else {
        Vec::new()
    };
    let mut wseries = Vec::new();
    for j in 0..nodes {
        wseries.push(Series::line(
            "",
            &wt,
            weights.column_at(1 + j),
            COLORS[j % 10],
        ));
    }
    let mut panels = vec![Panel::new(
        "Fig. 5a — joint torques (actuator bound dashed)",
        "time t (s)",
        "torque (N·m)",
        torque,
    )];
    // A controller without the critic (computed torque) has no weights panel.
    if nodes > 0 {
        panels.push(
            Panel::new(
                format!("Fig. 5b — the {nodes} critic weights ŵ"),
                "time t (s)",
                "weight",
                wseries,
            )
            .without_legend(),
        );
    }
    figure(path, 1200, 420, &panels)
}

/// Running integral of cost (9) of a record along the normal of `frame`:
/// its derived column [`COST9`](crate::analysis::COST9) where it has one,
/// else computed from `(p − p_d)·n` and `F·n`.
fn cumulative_cost9(
    rec: &Record,
    frame: &TaskFrame,
    (q_e1, r_e, dt): (f64, f64, f64),
    plot: &str,
) -> Result<Vec<f64>, PlotError> {
    if let Ok(c) = rec.column(crate::analysis::COST9) {
        return Ok(c);
    }
    let e = task_signal(rec, TaskSignal::ErrorDesiredNormal, frame, plot)?;
    let f = task_signal(rec, TaskSignal::ForceNormal, frame, plot)?;
    Ok(crate::analysis::cost9_running(
        &e,
        &vec![0.0; e.len()],
        &f,
        q_e1,
        r_e,
        dt,
    ))
}

/// Fig. 6: (a) cost (9) accumulated over time, every gain on one log axis
/// (their costs differ by decades; where two coincide the earlier line is
/// wider and the later one dashed over it); (b…) the tracking error along
/// the normal of `frame`, `(p − p_d)·n` (the paper's `x − x_d`), one panel
/// per gain on its own scale, so that each gain's curve is seen.
pub fn fig6_gains(
    path: &Path,
    runs: &[(&str, &Record)],
    frame: &TaskFrame,
    q_e1: f64,
    r_e: f64,
    dt: f64,
) -> Result<(), PlotError> {
    let ts: Vec<Vec<f64>> = runs
        .iter()
        .map(|(_, r)| column(r, "t", "fig6_gains.png"))
        .collect::<Result<_, _>>()?;
    let with_t: Vec<(&str, &Record, &[f64])> = runs
        .iter()
        .zip(&ts)
        .map(|((l, r), t)| (*l, *r, t.as_slice()))
        .collect();
    figure(
        path,
        1200,
        340,
        &fig6_panels(&with_t, frame, q_e1, r_e, dt)?,
    )
}

/// The panels of [`fig6_gains`]: each run by its gain's label, with its times.
pub fn fig6_panels<'a>(
    runs: &[(&str, &Record, &'a [f64])],
    frame: &TaskFrame,
    q_e1: f64,
    r_e: f64,
    dt: f64,
) -> Result<Vec<Panel<'a>>, PlotError> {
    let p = "fig6_gains.png";
    let mut cost = Vec::new();
    let mut errors = Vec::new();
    for (i, &(label, rec, t)) in runs.iter().enumerate() {
        let c = cumulative_cost9(rec, frame, (q_e1, r_e, dt), p)?;
        let last = c.last().copied().unwrap_or(f64::NAN);
        let mut line = Series::line(
            format!("K_e^{label}: {} at the end", significant(last, 3)),
            t,
            c,
            COLORS[i % 10],
        )
        .width((2 * (runs.len() - i) as u32).saturating_sub(1).max(2));
        if i > 0 {
            line = line.dashed();
        }
        cost.push(line);
        let e = task_signal(rec, TaskSignal::ErrorDesiredNormal, frame, p)?;
        errors.push(Panel::new(
            format!(
                "Fig. 6{} — normal tracking error (p − p_d)·n with K_e^{label}",
                letter(i + 1)
            ),
            "time t (s)",
            "(p − p_d)·n (m)",
            vec![Series::line(format!("K_e^{label}"), t, e, COLORS[i % 10])],
        ));
    }
    let mut panels = vec![Panel::new(
        "Fig. 6a — cost (9) accumulated over time (log scale)",
        "time t (s)",
        "∫ Q_E1 x_e² + R_E F² dt",
        cost,
    )
    .y_scale(Scale::Log)];
    panels.extend(errors);
    Ok(panels)
}

/// `v` to `digits` significant digits, in plain decimals.
fn significant(v: f64, digits: i32) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `a`, `b`, … for panel `i` (from 0).
fn letter(i: usize) -> char {
    (b'a' + (i % 26) as u8) as char
}

/// Colour of the first plant of a comparison (the analytic one): blue, solid.
pub const PLANT_A_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Colour of the second plant (Rapier): orange, dashed.
pub const PLANT_B_COLOR: RGBColor = RGBColor(230, 97, 1);
/// Colour of the difference `b − a`.
pub const DIFFERENCE_COLOR: RGBColor = RGBColor(120, 40, 140);

/// The signals of the plant comparison: the tip's normal coordinate
/// `c_n = (p − o)·n` and the sensed normal force `F_n` (by their
/// [`TaskSignal`] names; the paper's `x` and `F_x` on its wall), each joint
/// angle `q0 …` of `n`.
pub fn comparison_signals(n: usize) -> Vec<String> {
    let mut v = vec![
        TaskSignal::Normal.name().to_string(),
        TaskSignal::ForceNormal.name().to_string(),
    ];
    v.extend((0..n).map(|i| format!("q{i}")));
    v
}

/// Each plant's times and the difference's, for [`comparison_panels`].
pub struct ComparisonTimes {
    /// Times of `a`'s record.
    pub a: Vec<f64>,
    /// Times of `b`'s record.
    pub b: Vec<f64>,
    /// Times of the difference record.
    pub diff: Vec<f64>,
}

impl ComparisonTimes {
    /// The `t` columns of the three records.
    pub fn of(a: &Record, b: &Record, diff: &Record) -> Result<Self, PlotError> {
        let p = "comparison.png";
        Ok(ComparisonTimes {
            a: column(a, "t", p)?,
            b: column(b, "t", p)?,
            diff: column(diff, "t", p)?,
        })
    }
}

/// The panels of the plant comparison, two per signal
/// ([`comparison_signals`], in the task frame `frame`): the signal on both
/// plants (`a` solid blue, `b` dashed orange) and beside it the difference
/// `b − a`, from `diff` (its columns named as the signals, the difference
/// taken row by row as the runs went). For a grid of two columns.
pub fn comparison_panels<'a>(
    t: &'a ComparisonTimes,
    a: (&str, &Record),
    b: (&str, &Record),
    diff: &Record,
    n: usize,
    frame: &TaskFrame,
) -> Result<Vec<Panel<'a>>, PlotError> {
    let p = "comparison.png";
    let mut signals = vec![
        (
            Some(TaskSignal::Normal),
            "End-effector normal coordinate c_n".to_string(),
            "c_n = (p − o)·n (m)",
            1.0,
        ),
        (
            Some(TaskSignal::ForceNormal),
            "Normal contact force F_n".to_string(),
            "F_n = F·n (mN)",
            1e3,
        ),
    ];
    for i in 0..n {
        signals.push((None, format!("Joint angle q{}", i + 1), "angle (rad)", 1.0));
    }
    let mut panels = Vec::new();
    for ((signal, what, unit, scale), col) in signals.into_iter().zip(comparison_signals(n)) {
        let of = |r: &Record| match signal {
            Some(s) => task_signal(r, s, frame, p),
            None => column(r, &col, p),
        };
        let va: Vec<f64> = of(a.1)?.iter().map(|v| v * scale).collect();
        let vb: Vec<f64> = of(b.1)?.iter().map(|v| v * scale).collect();
        let d: Vec<f64> = column(diff, &col, p)?.iter().map(|v| v * scale).collect();
        panels.push(Panel::new(
            format!("{what}: {} and {}", a.0, b.0),
            "time t (s)",
            unit,
            vec![
                Series::line(a.0, &t.a, va, PLANT_A_COLOR),
                Series::line(b.0, &t.b, vb, PLANT_B_COLOR).dashed(),
            ],
        ));
        panels.push(Panel::new(
            format!("{what}: difference {} − {}", b.0, a.0),
            "time t (s)",
            unit,
            vec![Series::line(
                format!("{} − {}", b.0, a.0),
                &t.diff,
                d,
                DIFFERENCE_COLOR,
            )],
        ));
    }
    Ok(panels)
}

/// The plant comparison (`comparison.png`): [`comparison_panels`] in two
/// columns, the signals on the left, their differences on the right.
pub fn comparison(
    path: &Path,
    a: (&str, &Record),
    b: (&str, &Record),
    diff: &Record,
    n: usize,
    frame: &TaskFrame,
) -> Result<(), PlotError> {
    let t = ComparisonTimes::of(a.1, b.1, diff)?;
    let panels = comparison_panels(&t, a, b, diff, n, frame)?;
    figure_grid(path, 1600, 300, 2, &panels)
}

#[cfg(test)]
mod tests;
