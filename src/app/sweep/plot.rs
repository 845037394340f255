//! `sweep.png`: the headline numbers against the first swept key, one
//! marker per run, on a log axis where the swept values span decades.

use super::{RunRow, RunStatus, NUMBER_COLUMNS};
use crate::app::plot::{self, axis, Marker, Panel, Series, COLORS};
use plotters::style::BLACK;
use std::path::Path;

/// The unit of a scenario key that a sweep may vary, as the README's key
/// tables give it; `None` for dimensionless keys and keys not listed.
pub fn key_unit(key: &str) -> Option<&'static str> {
    Some(match key {
        "robot.torque_limit" => "N·m",
        "robot.q0" => "rad",
        "robot.qd0" => "rad/s",
        "timing.control_period" | "timing.duration" => "s",
        "timing.max_joint_speed" => "rad/s",
        "surface.x0" => "m",
        "surface.stiffness" => "N/m",
        "surface.damping" => "N·s/m",
        "rapier.plate_mass" => "kg",
        "rapier.contact_frequency" => "Hz",
        "reference.x_start" | "reference.y" => "m",
        "reference.u_d" => "1/s",
        "admittance.filter_time_constant" => "s",
        "admittance.workspace_margin" => "m",
        "learning.duration" | "learning.sample_period" => "s",
        "clik.kf" => "1/s",
        "clik.rho" => "m²",
        "clik.accel_filter" => "s",
        "controller.lambda" => "1/s",
        "computed_torque.natural_frequency" => "rad/s",
        "fixed_admittance.mass" => "kg",
        "fixed_admittance.damping" => "N·s/m",
        "fixed_admittance.stiffness" => "N/m",
        "sensor.noise_std" | "sensor.bias" => "N",
        "sensor.filter_time_constant" => "s",
        "actuator.joint_friction" => "N·m·s/rad",
        _ => return None,
    })
}

/// The x-axis title of a swept key: the key and its unit.
pub fn key_label(key: &str) -> String {
    match key_unit(key) {
        Some(u) => format!("{key} ({u})"),
        None => key.to_string(),
    }
}

/// The runs of `sweep.png` in plotting order, against the first swept key.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoints<'r> {
    /// The runs, sorted by their value of the key (by index for a
    /// categorical key).
    pub rows: Vec<&'r RunRow>,
    /// Each run's `x`: its value of the key, or for a categorical key the
    /// position of its category.
    pub x: Vec<f64>,
    /// The categories of a key whose values are not all numbers (a string
    /// as `controller.kind`, a list, a flag), in the sweep's order (as they
    /// first come in run order); `None` for a numeric key.
    pub categories: Option<Vec<String>>,
}

/// The runs of `rows` against the first of their values (the first swept
/// key): numbers where every value is one, else categories (a TOML string
/// without its quotes).
pub fn sweep_points(rows: &[RunRow]) -> SweepPoints<'_> {
    let value = |r: &RunRow| r.values.first().cloned().unwrap_or_default();
    let numeric: Option<Vec<f64>> = rows.iter().map(|r| value(r).parse::<f64>().ok()).collect();
    let mut sorted: Vec<&RunRow> = rows.iter().collect();
    sorted.sort_by_key(|r| r.index);
    match numeric {
        Some(_) => {
            let x_of = |r: &RunRow| value(r).parse::<f64>().unwrap_or(f64::NAN);
            sorted.sort_by(|a, b| x_of(a).total_cmp(&x_of(b)));
            SweepPoints {
                x: sorted.iter().map(|r| x_of(r)).collect(),
                rows: sorted,
                categories: None,
            }
        }
        None => {
            let name = |r: &RunRow| {
                let v = value(r);
                match v.strip_prefix('"').and_then(|v| v.strip_suffix('"')) {
                    Some(inner) => inner.to_string(),
                    None => v,
                }
            };
            let mut categories: Vec<String> = Vec::new();
            let mut x = Vec::new();
            for r in &sorted {
                let n = name(r);
                let i = match categories.iter().position(|c| *c == n) {
                    Some(i) => i,
                    None => {
                        categories.push(n);
                        categories.len() - 1
                    }
                };
                x.push(i as f64);
            }
            SweepPoints {
                rows: sorted,
                x,
                categories: Some(categories),
            }
        }
    }
}

/// Whether a run failed: it did not complete (diverged, or could not run).
pub fn failed(r: &RunRow) -> bool {
    r.status != RunStatus::Ok
}

/// Whether a run that completed did not hold its contact (its `task` not
/// `contact_held`: lost, unsteady, never touched; a sweep without a
/// surface has no contact to hold).
pub fn lost_contact(r: &RunRow) -> bool {
    !failed(r) && r.task != "contact_held" && r.task != "no_surface"
}

/// The panels of `sweep.png` over the runs of `pts` (see [`sweep_points`])
/// against `key`: a log x axis when its values are positive and span two
/// decades or more, a categorical one (a tick per category) when they are
/// not numbers; every run a marker. A failed run has no values plotted
/// (what it wrote stopped early) and one that did not hold its contact no
/// steady ones: each is marked along every panel's bottom, a black triangle
/// for a failed run, an orange × for a lost contact, with its legend entry.
pub fn sweep_panels<'a>(key: &str, pts: &SweepPoints<'_>, xs: &'a [f64]) -> Vec<Panel<'a>> {
    let scale = match &pts.categories {
        None if axis::wants_log(xs) => axis::Scale::Log,
        _ => axis::Scale::Linear,
    };
    let x_label = key_label(key);
    let col = |name: &str| -> Vec<f64> {
        let i = NUMBER_COLUMNS.iter().position(|c| *c == name);
        pts.rows
            .iter()
            .map(|r| match i {
                Some(i) if !failed(r) => r.numbers.get(i).copied().unwrap_or(f64::NAN),
                _ => f64::NAN,
            })
            .collect()
    };
    let categorical = pts.categories.is_some();
    let s = |label: &str, name: &str, c: usize| {
        let line = Series::line(label, xs, col(name), COLORS[c]);
        // Categories have no order to join along.
        if categorical {
            line.points()
        } else {
            line.markers()
        }
    };
    let mark = |which: fn(&RunRow) -> bool| -> Vec<f64> {
        pts.rows
            .iter()
            .map(|r| if which(r) { 0.0 } else { f64::NAN })
            .collect()
    };
    let (failed_y, lost_y) = (mark(failed), mark(lost_contact));
    let marks = || {
        let mut v = Vec::new();
        if failed_y.iter().any(|y| y.is_finite()) {
            v.push(
                Series::line("failed (did not complete)", xs, failed_y.clone(), BLACK)
                    .shape(Marker::Triangle)
                    .at_bottom(),
            );
        }
        if lost_y.iter().any(|y| y.is_finite()) {
            v.push(
                Series::line("contact not held", xs, lost_y.clone(), COLORS[3])
                    .shape(Marker::Cross)
                    .at_bottom(),
            );
        }
        v
    };
    let with_marks = |mut v: Vec<Series<'a>>| {
        v.extend(marks());
        v
    };
    [
        Panel::new(
            "Steady penetration x0 − c_n (over the steady-contact window)",
            x_label.clone(),
            "penetration (m)",
            // The prediction first, under the measurement where they agree.
            with_marks(vec![
                s("law (16) prediction", "predicted_penetration_m", 1).dashed(),
                s("measured", "steady_penetration_m", 0),
            ]),
        ),
        Panel::new(
            "Steady normal force F_n (over the steady-contact window)",
            x_label.clone(),
            "F_n = F·n (N)",
            with_marks(vec![s("measured", "steady_force_n", 4)]),
        ),
        Panel::new(
            "Tracking RMS from first contact, in the task frame",
            x_label.clone(),
            "RMS error (m)",
            with_marks(vec![
                s("normal (p − p_r)·n", "tracking_rms_normal_m", 0),
                s("tangential |p − p_r|_t", "tracking_rms_tangential_m", 2),
            ]),
        ),
        Panel::new(
            "Cost (9) over the run",
            x_label,
            "cost (9)",
            // Not orange: the lost runs' marks are.
            with_marks(vec![s("cost (9)", "cost_admittance", 5)]),
        ),
    ]
    .into_iter()
    .map(|p| match &pts.categories {
        Some(c) => p.x_categories(c.clone()),
        None => p.x_scale(scale),
    })
    .collect()
}

/// `sweep.png`: headline numbers against the first swept key.
pub(super) fn plot_sweep(
    path: &Path,
    keys: &[String],
    rows: &[RunRow],
) -> Result<(), plot::PlotError> {
    let Some(key) = keys.first() else {
        return Ok(());
    };
    let pts = sweep_points(rows);
    plot::figure(path, 1000, 320, &sweep_panels(key, &pts, &pts.x))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of run `index` at `value` of the key, its numbers all `v`.
    fn row(index: usize, value: &str, status: RunStatus, task: &str, v: f64) -> RunRow {
        RunRow {
            index,
            values: vec![value.to_string()],
            status,
            message: String::new(),
            task: task.to_string(),
            verdict: String::new(),
            numbers: vec![v; NUMBER_COLUMNS.len()],
            scenario: String::new(),
        }
    }

    fn ok(index: usize, value: &str, v: f64) -> RunRow {
        row(index, value, RunStatus::Ok, "contact_held", v)
    }

    fn panels_of<'a>(key: &str, pts: &SweepPoints<'_>, xs: &'a [f64]) -> Vec<Panel<'a>> {
        sweep_panels(key, pts, xs)
    }

    #[test]
    fn decades_get_a_log_axis_with_markers_and_units() {
        let rows: Vec<RunRow> = ["1.0", "10.0", "100.0", "1000.0", "10000.0"]
            .iter()
            .enumerate()
            .map(|(i, v)| ok(i, v, 0.0))
            .collect();
        let pts = sweep_points(&rows);
        let panels = panels_of("surface.stiffness", &pts, &pts.x);
        assert_eq!(panels.len(), 4);
        for p in &panels {
            assert_eq!(p.x_scale, axis::Scale::Log, "{}", p.title);
            assert_eq!(p.x_label, "surface.stiffness (N/m)");
            assert!(p.series.iter().all(|s| s.markers), "{}", p.title);
            assert!(p.x_categories.is_none());
        }
        // The y axes say what they measure, with units.
        assert_eq!(panels[0].y_label, "penetration (m)");
        assert_eq!(panels[1].y_label, "F_n = F·n (N)");
    }

    #[test]
    fn a_narrow_sweep_stays_linear() {
        let rows: Vec<RunRow> = ["0.5", "1.0", "2.0", "5.0"]
            .iter()
            .enumerate()
            .map(|(i, v)| ok(i, v, 0.0))
            .collect();
        let pts = sweep_points(&rows);
        let panels = panels_of("surface.damping", &pts, &pts.x);
        assert!(panels.iter().all(|p| p.x_scale == axis::Scale::Linear));
        assert_eq!(panels[0].x_label, "surface.damping (N·s/m)");
        // Zero or negative values cannot go on a log axis.
        let rows: Vec<RunRow> = ["0.0", "1.0", "1000.0"]
            .iter()
            .enumerate()
            .map(|(i, v)| ok(i, v, 0.0))
            .collect();
        let pts = sweep_points(&rows);
        let panels = panels_of("sensor.noise_std", &pts, &pts.x);
        assert!(panels.iter().all(|p| p.x_scale == axis::Scale::Linear));
    }

    #[test]
    fn numeric_runs_are_plotted_in_the_order_of_their_values() {
        let rows = [ok(0, "5.0", 5.0), ok(1, "0.5", 0.5), ok(2, "1.0", 1.0)];
        let pts = sweep_points(&rows);
        assert_eq!(pts.x, [0.5, 1.0, 5.0]);
        let idx: Vec<usize> = pts.rows.iter().map(|r| r.index).collect();
        assert_eq!(idx, [1, 2, 0]);
        let panels = panels_of("surface.stiffness", &pts, &pts.x);
        assert_eq!(
            panels[0].series[1].y,
            [0.5, 1.0, 5.0],
            "each run's own number"
        );
    }

    /// A string key (`controller.kind`): one tick per category in the
    /// sweep's order, each run's numbers at its category (a string key
    /// once parsed as NaN and drew three empty panels).
    #[test]
    fn a_string_key_gets_a_categorical_axis_with_every_runs_numbers() {
        // Two keys: the first (the plotted one) outermost, as a grid runs.
        let rows = [
            ok(0, "\"fixed_admittance\"", 1.0),
            ok(1, "\"fixed_admittance\"", 2.0),
            ok(2, "\"adp\"", 3.0),
            ok(3, "\"adp\"", 4.0),
        ];
        let pts = sweep_points(&rows);
        assert_eq!(
            pts.categories.as_deref(),
            Some(&["fixed_admittance".to_string(), "adp".to_string()][..])
        );
        assert_eq!(pts.x, [0.0, 0.0, 1.0, 1.0]);
        let panels = panels_of("controller.kind", &pts, &pts.x);
        for p in &panels {
            assert_eq!(p.x_label, "controller.kind");
            assert_eq!(p.x_categories, pts.categories, "{}", p.title);
            assert_eq!(p.x_scale, axis::Scale::Linear);
            for s in p.series.iter().filter(|s| !s.at_bottom) {
                assert_eq!(s.x, [0.0, 0.0, 1.0, 1.0], "{}", s.label);
                assert_eq!(s.y, [1.0, 2.0, 3.0, 4.0], "{}: {}", p.title, s.label);
                assert!(s.markers && !s.line, "{}", s.label);
            }
        }
        // Nothing failed or lost: no marks.
        assert!(panels.iter().all(|p| p.series.iter().all(|s| !s.at_bottom)));
    }

    #[test]
    fn failed_and_lost_runs_are_marked_along_every_panels_bottom() {
        let rows = [
            ok(0, "1.0", 1.0),
            row(1, "2.0", RunStatus::Diverged, "contact_lost", 2.0),
            row(2, "3.0", RunStatus::Error, "", f64::NAN),
            row(3, "4.0", RunStatus::Ok, "contact_lost", f64::NAN),
            row(4, "5.0", RunStatus::Ok, "never_touched", f64::NAN),
            row(5, "6.0", RunStatus::Ok, "contact_unsteady", 6.0),
            row(6, "7.0", RunStatus::Ok, "no_surface", 7.0),
        ];
        let pts = sweep_points(&rows);
        let panels = panels_of("surface.stiffness", &pts, &pts.x);
        let at = |s: &Series| -> Vec<f64> {
            s.x.iter()
                .zip(&s.y)
                .filter(|(_, y)| y.is_finite())
                .map(|(x, _)| *x)
                .collect()
        };
        for p in &panels {
            let marks: Vec<&Series> = p.series.iter().filter(|s| s.at_bottom).collect();
            assert_eq!(marks.len(), 2, "{}", p.title);
            let (f, l) = (marks[0], marks[1]);
            assert!(f.label.contains("failed") && l.label.contains("contact"));
            assert!(f.shape != l.shape && f.shape != Marker::Circle && l.shape != Marker::Circle);
            assert!(!f.line && !l.line && f.markers && l.markers);
            assert_eq!(at(f), [2.0, 3.0], "{}", p.title);
            assert_eq!(at(l), [4.0, 5.0, 6.0], "{}", p.title);
            // A failed run's numbers (its run stopped early) are not plotted.
            for s in p.series.iter().filter(|s| !s.at_bottom) {
                assert_eq!(at(s), [1.0, 6.0, 7.0], "{}: {}", p.title, s.label);
            }
        }
    }

    #[test]
    fn dimensionless_keys_have_no_unit() {
        assert_eq!(key_label("critic.alpha_h"), "critic.alpha_h");
        assert_eq!(key_unit("surface.x0"), Some("m"));
        assert_eq!(key_unit("timing.control_period"), Some("s"));
    }
}
