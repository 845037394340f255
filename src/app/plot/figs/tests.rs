//! Tests of the figures' data: what each panel plots, in the task frame.

use super::*;

fn record(names: &[&str], rows: &[&[f64]]) -> Record {
    Record {
        names: names.iter().map(|s| s.to_string()).collect(),
        values: rows.iter().flat_map(|r| r.iter().copied()).collect(),
    }
}

const FIG4_COLUMNS: [&str; 12] = [
    "t",
    "x",
    "y",
    "z",
    "x_d",
    "y_d",
    "x_r",
    "y_r",
    "fx",
    "fy",
    "surface_x",
    "q0",
];

#[test]
fn fig4_shows_the_surface_and_the_force() {
    let rec = record(
        &FIG4_COLUMNS,
        &[
            &[
                0.0, 0.05, 0.5, 0.0, 0.05, 0.5, 0.05, 0.5, 0.0, 0.0, 0.0367, 0.0,
            ],
            &[
                1.0, 0.03, 0.5, 0.0, 0.02, 0.5, 0.03, 0.5, 0.004, 1.0, 0.0367, 0.0,
            ],
        ],
    );
    let t = rec.column("t").unwrap();
    let panels = fig4_panels(&t, &rec, "rapier", &TaskFrame::world()).unwrap();
    assert_eq!(panels.len(), 3);
    let x0 = panels[0]
        .series
        .iter()
        .find(|s| s.label == "surface x0")
        .expect("x0 in Fig. 4a");
    assert_eq!(x0.y, [0.0367, 0.0367]);
    // On the paper's wall, the paper's signals to the bit.
    let y = |p: usize, label: &str| {
        panels[p]
            .series
            .iter()
            .find(|s| s.label == label)
            .unwrap_or_else(|| panic!("{label}"))
            .y
            .clone()
    };
    assert_eq!(y(0, "actual x"), [0.05, 0.03]);
    assert_eq!(y(0, "desired x_d"), [0.05, 0.02]);
    assert_eq!(y(1, "tangent (p − p_r)·t₁"), [0.0, 0.0]);
    // A planar record has no second tangent.
    assert_eq!(panels[1].series.len(), 2);
    let f = &panels[2];
    assert!(f.title.contains("force"), "{}", f.title);
    assert_eq!(f.y_label, "F_n = F·n (mN)");
    assert_eq!(f.series[0].y, [0.0, 4.0], "in mN, fy not in it");
    // No surface: no x0 line.
    let rec = record(
        &FIG4_COLUMNS,
        &[&[
            0.0,
            0.05,
            0.5,
            0.0,
            0.05,
            0.5,
            0.05,
            0.5,
            0.0,
            0.0,
            f64::NAN,
            0.0,
        ]],
    );
    let t = rec.column("t").unwrap();
    let panels = fig4_panels(&t, &rec, "rapier", &TaskFrame::world()).unwrap();
    assert!(panels[0].series.iter().all(|s| s.label != "surface x0"));
}

/// A face tilted out of every world axis: normal `n = (0.6, 0, 0.8)`,
/// origin `o = (0.1, 0.2, 0.3)`, first tangent `t_1 = ŷ`, so `t_2 =
/// n × t_1 = (−0.8, 0, 0.6)`. At the tip `p = (0.5, 0.25, 0.9)`, `(p −
/// o)·n = 0.4·0.6 + 0.6·0.8 = 0.72`; the force `(3, 1, 4)` has
/// `F·n = 1.8 + 3.2 = 5 N`; `p − p_r = (0.05, 0.05, 0.05)` is `0.07`
/// along `n`, `0.05` along `t_1`, `−0.01` along `t_2`. The second row
/// is built from the frame: `p = o + 0.1 n`, `F = 2 n + 5 ŷ + t_2`.
/// (World x and F_x would read 0.5 and 3.) The face at `point·n =
/// 0.35` (the `surface_x` column) is `0.35 − o·n = 0.35 − 0.3 = 0.05`
/// along the normal from `o`.
#[test]
fn fig4_plots_the_normal_coordinate_and_force_of_a_tilted_face() {
    let frame = TaskFrame::new(
        nalgebra::Vector3::new(0.1, 0.2, 0.3),
        nalgebra::Vector3::new(0.6, 0.0, 0.8),
        Some(nalgebra::Vector3::y()),
    )
    .unwrap();
    let names = [
        "t",
        "x",
        "y",
        "z",
        "x_d",
        "y_d",
        "z_d",
        "x_r",
        "y_r",
        "z_r",
        "fx",
        "fy",
        "fz",
        "surface_x",
    ];
    let rows: [&[f64]; 2] = [
        &[
            0.0, 0.5, 0.25, 0.9, 0.4, 0.2, 0.8, 0.45, 0.2, 0.85, 3.0, 1.0, 4.0, 0.35,
        ],
        &[
            1.0, 0.16, 0.2, 0.38, 0.16, 0.2, 0.38, 0.16, 0.2, 0.38, 0.4, 5.0, 2.2, 0.35,
        ],
    ];
    let rec = record(&names, &rows);
    // Through the plots' envelope (the signals computed row by row before
    // bucketing), and straight from the world columns.
    let mut env = crate::analysis::plot_envelope(1.0, 1.0, 1e-3, 0, &frame);
    let signals: Vec<crate::control::Signal> = names
        .iter()
        .map(|n| crate::control::Signal::new(*n, "", ""))
        .collect();
    crate::sim::RowSink::header(&mut env, &signals);
    crate::sim::RowSink::rows(&mut env, &rec.values);
    let enveloped = env.record();
    assert!(enveloped.has("c_n") && enveloped.has("f_n"), "derived");
    for r in [&rec, &enveloped] {
        let t = r.column("t").unwrap();
        let panels = fig4_panels(&t, r, "analytic", &frame).unwrap();
        let y = |p: usize, label: &str| {
            panels[p]
                .series
                .iter()
                .find(|s| s.label == label)
                .unwrap_or_else(|| panic!("{label}"))
                .y
                .clone()
        };
        let close = |got: Vec<f64>, want: [f64; 2], what: &str| {
            assert!(
                got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-12),
                "{what}: {got:?}, want {want:?}"
            );
        };
        close(y(0, "actual x"), [0.72, 0.1], "c_n");
        close(y(0, "surface x0"), [0.05, 0.05], "the face's c_n");
        // p_r − o = (0.35, 0, 0.55), p_d − o = (0.3, 0, 0.5).
        close(y(0, "modified x_r"), [0.65, 0.1], "c_n of p_r");
        close(y(0, "desired x_d"), [0.58, 0.1], "c_n of p_d");
        close(y(1, "normal (p − p_r)·n"), [0.07, 0.0], "e_n");
        close(y(1, "tangent (p − p_r)·t₁"), [0.05, 0.0], "e_t1");
        close(y(1, "tangent (p − p_r)·t₂"), [-0.01, 0.0], "e_t2");
        close(y(2, "sensed F_n"), [5000.0, 2000.0], "F_n in mN");
        assert_eq!(panels[0].y_label, "c_n = (p − o)·n (m)");
    }
}

#[test]
fn the_comparison_has_a_difference_panel_per_signal() {
    let names = ["t", "c_n", "f_n", "q0", "q1"];
    let a = record(
        &names,
        &[&[0.0, 0.3, 0.0, 0.1, 1.9], &[1.0, 0.2, 0.001, 0.2, 2.0]],
    );
    let b = record(
        &names,
        &[&[0.0, 0.3, 0.0, 0.1, 1.9], &[1.0, 0.25, 0.003, 0.2, 2.1]],
    );
    // The difference as the comparison takes it, row by row.
    let diff = record(
        &names,
        &[&[0.0, 0.0, 0.0, 0.0, 0.0], &[1.0, 0.05, 0.002, 0.0, 0.1]],
    );
    let t = ComparisonTimes::of(&a, &b, &diff).unwrap();
    let panels = comparison_panels(
        &t,
        ("analytic", &a),
        ("rapier", &b),
        &diff,
        2,
        &TaskFrame::world(),
    )
    .unwrap();
    // x, F_x, q1, q2: the signal on both plants, then the difference.
    assert_eq!(panels.len(), 8);
    for pair in panels.chunks(2) {
        let (both, diff) = (&pair[0], &pair[1]);
        assert_eq!(both.series.len(), 2, "{}", both.title);
        let (sa, sb) = (&both.series[0], &both.series[1]);
        assert_eq!(
            (sa.label.as_str(), sb.label.as_str()),
            ("analytic", "rapier")
        );
        assert!(
            sa.color != sb.color && !sa.dashed && sb.dashed,
            "{}",
            both.title
        );
        assert!(
            diff.title.contains("difference rapier − analytic"),
            "{}",
            diff.title
        );
        assert_eq!(diff.series.len(), 1);
    }
    let dx = &panels[1].series[0].y;
    assert!((dx[1] - 0.05).abs() < 1e-12, "rapier − analytic: {dx:?}");
    let df = &panels[3].series[0].y;
    assert!((df[1] - 2.0).abs() < 1e-9, "in mN: {df:?}");
}

#[test]
fn every_gain_is_seen_in_fig6() {
    let names = ["t", "x", "x_d", "fx"];
    let rows_a: [&[f64]; 2] = [&[0.0, 0.1, 0.1, 0.0], &[1.0, 0.1, 0.09, 0.01]];
    let rows_b: [&[f64]; 2] = [&[0.0, 0.1, 0.1, 0.0], &[1.0, 0.5, 0.09, 0.01]];
    let (a, b) = (record(&names, &rows_a), record(&names, &rows_b));
    let t = a.column("t").unwrap();
    let runs = [
        ("opt", &a, t.as_slice()),
        ("pro", &b, &t),
        ("pro-contact", &a, &t),
    ];
    let panels = fig6_panels(&runs, &TaskFrame::world(), 1.0, 1.0, 1e-3).unwrap();
    // The costs on a log axis; one error panel per gain.
    assert_eq!(panels.len(), 4);
    assert_eq!(panels[0].y_scale, Scale::Log);
    for (p, (label, _, _)) in panels[1..].iter().zip(&runs) {
        assert_eq!(p.series.len(), 1);
        assert!(p.title.ends_with(&format!("K_e^{label}")), "{}", p.title);
    }
    // Coinciding costs (opt and pro-contact here) stay visible: the
    // first is the widest, the later ones narrower and dashed.
    let c = &panels[0].series;
    assert_eq!(c.len(), 3);
    assert!(c[0].width > c[1].width && c[1].width > c[2].width, "widths");
    assert!(!c[0].dashed && c[1].dashed && c[2].dashed);
    assert!(c[0].label.starts_with("K_e^opt: "), "{}", c[0].label);
}

#[test]
fn significant_digits() {
    assert_eq!(significant(0.010594, 3), "0.0106");
    assert_eq!(significant(3.8412, 3), "3.84");
    assert_eq!(significant(1234.7, 3), "1235");
    assert_eq!(significant(0.0, 3), "0");
}
