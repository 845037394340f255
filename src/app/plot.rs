//! PNG plots of runs (the paper's Figs. 4–6 and the plant comparison),
//! drawn with `plotters` and a bundled DejaVu Sans font.

use crate::sim::{MissingSignal, Record};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Errors while plotting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// A column the plot needs is not in the record.
    #[error("plot `{plot}`: the record has no column `{column}`")]
    MissingColumn {
        /// The plot's file name.
        plot: String,
        /// The column(s).
        column: String,
    },
    /// The drawing backend failed.
    #[error("plot `{plot}`: {message}")]
    Draw {
        /// The plot's file name.
        plot: String,
        /// What the backend said.
        message: String,
    },
    /// Writing the file failed.
    #[error("plot `{plot}`: {0}", plot = .1)]
    Io(std::io::Error, String),
}

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a panel.
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// x values.
    pub x: &'a [f64],
    /// y values.
    pub y: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (for bounds and references).
    pub dashed: bool,
}

/// A panel: title, axis labels and its lines.
pub struct Panel<'a> {
    /// Caption.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series<'a>>,
    /// Draw a legend.
    pub legend: bool,
}

/// Palette for up to 10 distinguishable lines.
pub const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn draw_err<E: std::fmt::Debug>(plot: &str) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        plot: plot.to_string(),
        message: format!("{e:?}"),
    }
}

fn range(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.06).max(1e-9 * y1.abs().max(1.0)).max(1e-12);
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    p: &Panel,
    plot: &str,
) -> Result<(), PlotError> {
    let ((x0, x1), (y0, y1)) = range(&p.series);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err(plot))?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .y_label_formatter(&|v| format_tick(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err(plot))?;
    for s in &p.series {
        // At most ~3000 points per line: plenty for a 1200 px wide figure.
        let stride = (s.x.len() / 3000).max(1);
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .step_by(stride)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| (x, y))
                .collect();
        let color = s.color;
        // Thick strokes on dense, vertical-jumping data draw spikes past
        // the plot area in plotters' bitmap backend: use 1 px there.
        let width = if pts.len() > 400 && !s.dashed { 1 } else { 2 };
        let style = ShapeStyle::from(&color).stroke_width(width);
        let drawn = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 8, 6, style))
                .map_err(draw_err(plot))?
        } else {
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(draw_err(plot))?
        };
        if p.legend && !s.label.is_empty() {
            drawn.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    ShapeStyle::from(&color).stroke_width(2),
                )
            });
        }
    }
    if p.legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(draw_err(plot))?;
    }
    Ok(())
}

fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.1e}")
    } else if a < 0.1 {
        format!("{v:.4}")
    } else {
        format!("{v:.3}")
    }
}

/// Draw panels stacked vertically into a PNG at `path` (written to a
/// temporary name and renamed).
pub fn figure(
    path: &Path,
    width: u32,
    panel_height: u32,
    panels: &[Panel],
) -> Result<(), PlotError> {
    ensure_font();
    let plot = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (width, panel_height * panels.len() as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(&plot))?;
        let areas = root.split_evenly((panels.len(), 1));
        for (a, p) in areas.iter().zip(panels) {
            draw_panel(a, p, &plot)?;
        }
        root.present().map_err(draw_err(&plot))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| PlotError::Io(e, plot))
}

/// A column of `rec` or a [`PlotError::MissingColumn`].
pub fn column(rec: &Record, name: &str, plot: &str) -> Result<Vec<f64>, PlotError> {
    rec.column(name).map_err(|_| PlotError::MissingColumn {
        plot: plot.into(),
        column: name.into(),
    })
}

/// Fig. 4: reference, modified and actual x; x and y tracking errors.
pub fn fig4_tracking(path: &Path, rec: &Record, plant: &str) -> Result<(), PlotError> {
    let p = "fig4_tracking.png";
    let t = column(rec, "t", p)?;
    let (x, y, xd, xr, yr) = (
        column(rec, "x", p)?,
        column(rec, "y", p)?,
        column(rec, "x_d", p)?,
        column(rec, "x_r", p)?,
        column(rec, "y_r", p)?,
    );
    let ex: Vec<f64> = x.iter().zip(&xr).map(|(a, b)| a - b).collect();
    let ey: Vec<f64> = y.iter().zip(&yr).map(|(a, b)| a - b).collect();
    let s = |label: &str, y: Vec<f64>, c: usize, dashed: bool| Series {
        label: label.into(),
        x: &t,
        y,
        color: COLORS[c],
        dashed,
    };
    figure(
        path,
        1200,
        420,
        &[
            Panel {
                title: format!("Fig. 4a — end-effector x ({plant} plant)"),
                x_label: "time t (s)".into(),
                y_label: "x (m)".into(),
                series: vec![
                    s("desired x_d", xd, 7, true),
                    s("modified x_r", xr, 1, false),
                    s("actual x", x, 0, false),
                ],
                legend: true,
            },
            Panel {
                title: "Fig. 4b — tracking errors".into(),
                x_label: "time t (s)".into(),
                y_label: "error (m)".into(),
                series: vec![s("x − x_r", ex, 0, false), s("y − y_r", ey, 2, false)],
                legend: true,
            },
        ],
    )
}

/// Fig. 5: joint torques with the ±A bounds; the critic weights (when `nodes > 0`).
pub fn fig5_control(
    path: &Path,
    rec: &Record,
    weights: &[f64],
    nodes: usize,
    a: f64,
    n: usize,
) -> Result<(), PlotError> {
    let p = "fig5_control.png";
    let t = column(rec, "t", p)?;
    let mut torque = Vec::new();
    for i in 0..n {
        torque.push(Series {
            label: format!("τ{} (joint {})", i + 1, i + 1),
            x: &t,
            y: column(rec, &format!("tau{i}"), p)?,
            color: COLORS[i % 10],
            dashed: false,
        });
    }
    torque.push(Series {
        label: format!("±A = ±{a} N·m"),
        x: &t,
        y: vec![a; t.len()],
        color: BLACK,
        dashed: true,
    });
    torque.push(Series {
        label: String::new(),
        x: &t,
        y: vec![-a; t.len()],
        color: BLACK,
        dashed: true,
    });
    let width = nodes + 1;
    let wt: Vec<f64> = weights.chunks_exact(width.max(1)).map(|r| r[0]).collect();
    let mut wseries = Vec::new();
    for j in 0..nodes {
        wseries.push(Series {
            label: String::new(),
            x: &wt,
            y: weights.chunks_exact(width).map(|r| r[1 + j]).collect(),
            color: COLORS[j % 10],
            dashed: false,
        });
    }
    let mut panels = vec![Panel {
        title: "Fig. 5a — joint torques (actuator bound dashed)".into(),
        x_label: "time t (s)".into(),
        y_label: "torque (N·m)".into(),
        series: torque,
        legend: true,
    }];
    // A controller without the critic (computed torque) has no weights panel.
    if nodes > 0 {
        panels.push(Panel {
            title: format!("Fig. 5b — the {nodes} critic weights ŵ"),
            x_label: "time t (s)".into(),
            y_label: "weight".into(),
            series: wseries,
            legend: false,
        });
    }
    figure(path, 1200, 420, &panels)
}

/// Running integral of cost (9) of a record.
fn cumulative_cost9(rec: &Record, q_e1: f64, r_e: f64, dt: f64) -> Result<Vec<f64>, MissingSignal> {
    let (x, xd, f) = (rec.column("x")?, rec.column("x_d")?, rec.column("fx")?);
    Ok(crate::analysis::cost9_running(&x, &xd, &f, q_e1, r_e, dt))
}

/// Fig. 6: cost (9) over time and tracking error `x − x_d`, one line per gain.
pub fn fig6_gains(
    path: &Path,
    runs: &[(&str, &Record)],
    q_e1: f64,
    r_e: f64,
    dt: f64,
) -> Result<(), PlotError> {
    let p = "fig6_gains.png";
    let ts: Vec<Vec<f64>> = runs
        .iter()
        .map(|(_, r)| column(r, "t", p))
        .collect::<Result<_, _>>()?;
    let mut cost = Vec::new();
    let mut err = Vec::new();
    for (i, ((label, rec), t)) in runs.iter().zip(&ts).enumerate() {
        cost.push(Series {
            label: format!("K_e^{label}"),
            x: t,
            y: cumulative_cost9(rec, q_e1, r_e, dt).map_err(|_| PlotError::MissingColumn {
                plot: p.into(),
                column: "x, x_d, fx".into(),
            })?,
            color: COLORS[i % 10],
            dashed: false,
        });
        let (x, xd) = (column(rec, "x", p)?, column(rec, "x_d", p)?);
        err.push(Series {
            label: format!("K_e^{label}"),
            x: t,
            y: x.iter().zip(&xd).map(|(a, b)| a - b).collect(),
            color: COLORS[i % 10],
            dashed: false,
        });
    }
    figure(
        path,
        1200,
        420,
        &[
            Panel {
                title: "Fig. 6a — cost (9) accumulated over time".into(),
                x_label: "time t (s)".into(),
                y_label: "∫ Q_E1 x_e² + R_E F² dt".into(),
                series: cost,
                legend: true,
            },
            Panel {
                title: "Fig. 6b — tracking error x − x_d".into(),
                x_label: "time t (s)".into(),
                y_label: "x − x_d (m)".into(),
                series: err,
                legend: true,
            },
        ],
    )
}

/// The plant comparison: each joint angle on both plants, and their difference.
pub fn comparison(
    path: &Path,
    a: (&str, &Record),
    b: (&str, &Record),
    n: usize,
) -> Result<(), PlotError> {
    let p = "comparison.png";
    let ta = column(a.1, "t", p)?;
    let mut angles = Vec::new();
    let mut diff = Vec::new();
    for i in 0..n {
        let qa = column(a.1, &format!("q{i}"), p)?;
        let qb = column(b.1, &format!("q{i}"), p)?;
        diff.push(Series {
            label: format!("q{} {} − {}", i + 1, b.0, a.0),
            x: &ta,
            y: qb.iter().zip(&qa).map(|(b, a)| b - a).collect(),
            color: COLORS[i % 10],
            dashed: false,
        });
        angles.push(Series {
            label: format!("q{} {}", i + 1, a.0),
            x: &ta,
            y: qa,
            color: COLORS[(2 * i) % 10],
            dashed: false,
        });
        angles.push(Series {
            label: format!("q{} {}", i + 1, b.0),
            x: &ta,
            y: qb,
            color: COLORS[(2 * i + 1) % 10],
            dashed: true,
        });
    }
    figure(
        path,
        1200,
        420,
        &[
            Panel {
                title: format!("Joint angles: {} (solid) and {} (dashed)", a.0, b.0),
                x_label: "time t (s)".into(),
                y_label: "angle (rad)".into(),
                series: angles,
                legend: true,
            },
            Panel {
                title: "Joint-angle difference between the plants".into(),
                x_label: "time t (s)".into(),
                y_label: "difference (rad)".into(),
                series: diff,
                legend: true,
            },
        ],
    )
}
