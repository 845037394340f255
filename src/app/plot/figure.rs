//! Laying out and drawing panels: the plot area, axes, tick labels,
//! titles and the legend column; a figure is a grid of panels.

use super::axis::{self, Axis, Scale};
use super::text::{self, HAlign, VAlign};
use super::{Marker, Panel, PlotError, Series};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Font sizes, px (descent to ascent).
const TITLE_SIZE: f32 = 20.0;
const AXIS_TITLE_SIZE: f32 = 16.0;
const TICK_SIZE: f32 = 14.0;
const LEGEND_SIZE: f32 = 14.0;
/// Legend rows, px apart.
const LEGEND_ROW: i32 = 20;
/// Length of a legend's line sample, px.
const LEGEND_SAMPLE: i32 = 26;

fn draw_err<E: std::fmt::Debug>(plot: &str) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        plot: plot.to_string(),
        message: format!("{e:?}"),
    }
}

/// A pixel rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    /// Left edge, px.
    pub x: i32,
    /// Top edge, px.
    pub y: i32,
    /// Width, px.
    pub w: i32,
    /// Height, px.
    pub h: i32,
}

impl Rect {
    /// Right edge (exclusive), px.
    pub fn right(&self) -> i32 {
        self.x + self.w
    }
    /// Bottom edge (exclusive), px.
    pub fn bottom(&self) -> i32 {
        self.y + self.h
    }
    /// Whether the two overlap.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.right() && o.x < self.right() && self.y < o.bottom() && o.y < self.bottom()
    }
    /// Whether `o` lies inside this one.
    pub fn contains(&self, o: &Rect) -> bool {
        o.x >= self.x && o.y >= self.y && o.right() <= self.right() && o.bottom() <= self.bottom()
    }
}

/// Where a panel's parts go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PanelLayout {
    /// The panel.
    pub area: Rect,
    /// The plot area (inside the axes' frame).
    pub plot: Rect,
    /// The legend column, to the right of the plot area (`None`: no legend).
    pub legend: Option<Rect>,
}

/// Space above the plot area for the title, px.
const TITLE_SPACE: i32 = 36;
/// Space below the plot area for tick labels and the axis title, px.
const X_AXIS_SPACE: i32 = 50;
/// Space left of the tick labels for the rotated axis title, px.
const Y_TITLE_SPACE: i32 = 30;

/// Lay out a panel in `area`: `y_ticks_w` px of y tick labels left of the
/// plot area, and a legend column `legend_w` px wide (0: none) to its
/// right, outside the frame.
pub fn panel_layout(area: Rect, y_ticks_w: i32, legend_w: i32) -> PanelLayout {
    let left = area.x + Y_TITLE_SPACE + y_ticks_w + 10;
    let right_pad = if legend_w > 0 { legend_w + 16 } else { 0 } + 18;
    let plot = Rect {
        x: left,
        y: area.y + TITLE_SPACE,
        w: (area.right() - right_pad - left).max(10),
        h: (area.h - TITLE_SPACE - X_AXIS_SPACE).max(10),
    };
    let legend = (legend_w > 0).then(|| Rect {
        x: plot.right() + 12,
        y: plot.y,
        w: legend_w,
        h: plot.h,
    });
    PanelLayout { area, plot, legend }
}

/// Width of the legend column for these panels' entries, px (0: none).
fn legend_width(panels: &[&Panel]) -> i32 {
    panels
        .iter()
        .flat_map(|p| p.legend_entries())
        .map(|s| text::width(&s.label, LEGEND_SIZE).ceil() as i32 + LEGEND_SAMPLE + 22)
        .max()
        .unwrap_or(0)
}

/// The points of `s` in plotted units on the two axes (those an axis
/// cannot show dropped), at most ~3000 of them (plenty for a 1200 px
/// figure), as segments: a gap where a point was dropped.
fn plotted(s: &Series, xa: &Axis, ya: &Axis) -> Vec<Vec<(f64, f64)>> {
    let stride = (s.x.len() / 3000).max(1);
    let mut segments = vec![Vec::new()];
    // Marks along the bottom: a little above the frame, so that they show whole.
    let bottom = ya.lo + 0.05 * (ya.hi - ya.lo);
    for (&x, &y) in s.x.iter().zip(&s.y).step_by(stride) {
        let y = if s.at_bottom {
            ya.to_plot(y).map(|_| bottom)
        } else {
            ya.to_plot(y)
        };
        let p = xa.to_plot(x).zip(y);
        match p {
            Some((px, py)) if py >= ya.lo && py <= ya.hi && px >= xa.lo && px <= xa.hi => {
                if let Some(seg) = segments.last_mut() {
                    seg.push((px, py));
                }
            }
            _ => {
                if segments.last().is_some_and(|s| !s.is_empty()) {
                    segments.push(Vec::new());
                }
            }
        }
    }
    segments.retain(|s| !s.is_empty());
    segments
}

/// The range of the values an axis of `scale` can show: finite ones on a
/// linear axis; positive ones on a log axis, from at most six decades below
/// the largest.
fn value_range(values: impl Iterator<Item = f64>, scale: Scale) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        let ok = match scale {
            Scale::Linear => v.is_finite(),
            Scale::Log => v.is_finite() && v > 0.0,
        };
        if ok {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return None;
    }
    if scale == Scale::Log {
        lo = lo.max(hi * 1e-6);
    }
    Some((lo, hi))
}

/// The two axes of a panel whose plot area is `plot_w × plot_h` px: x over
/// the data exactly (padded where markers would sit on the frame), y padded
/// by 6 %; at most one labelled tick per 80 px across and 32 px up.
fn panel_axes(p: &Panel, plot_w: i32, plot_h: i32) -> (Axis, Axis) {
    let xs = value_range(p.series.iter().flat_map(|s| s.x.iter().copied()), p.x_scale);
    let ys = value_range(
        p.series
            .iter()
            .filter(|s| !s.at_bottom)
            .flat_map(|s| s.y.iter().copied()),
        p.y_scale,
    );
    let markers = p.series.iter().any(|s| s.markers);
    let nx = (plot_w / 80).clamp(2, 14) as usize;
    let ny = (plot_h / 32).clamp(2, 10) as usize;
    let x = match (p.x_scale, xs) {
        // One tick per category, half a step of room either side.
        _ if p.x_categories.is_some() => {
            let names = p.x_categories.clone().unwrap_or_default();
            Axis {
                scale: Scale::Linear,
                lo: -0.5,
                hi: names.len().max(1) as f64 - 0.5,
                ticks: (0..names.len()).map(|i| i as f64).collect(),
                labels: names,
                minor: Vec::new(),
                multiplier: None,
            }
        }
        (Scale::Log, Some((a, b))) => axis::log(a, b, if markers { 0.04 } else { 0.0 }),
        (_, Some((a, b))) => {
            let pad = if markers { (b - a) * 0.04 } else { 0.0 };
            axis::linear(a - pad, b + pad, nx)
        }
        (_, None) => axis::linear(0.0, 1.0, nx),
    };
    let y = match (p.y_scale, ys) {
        (Scale::Log, Some((a, b))) => axis::log(a, b, 0.04),
        (_, Some((a, b))) => {
            let pad = ((b - a) * 0.06).max(1e-9 * b.abs().max(a.abs())).max(1e-12);
            axis::linear(a - pad, b + pad, ny)
        }
        (_, None) => axis::linear(0.0, 1.0, ny),
    };
    (x, y)
}

/// Width of an axis's widest tick label, px.
fn ticks_width(a: &Axis) -> i32 {
    a.labels
        .iter()
        .map(|l| text::width(l, TICK_SIZE).ceil() as i32)
        .max()
        .unwrap_or(0)
}

fn axis_title(label: &str, a: &Axis) -> String {
    match &a.multiplier {
        Some(m) => format!("{label}   {m}"),
        None => label.to_string(),
    }
}

const FRAME: RGBColor = RGBColor(90, 90, 90);
const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(242, 242, 242);
const TEXT: RGBColor = RGBColor(20, 20, 20);

fn draw_panel(
    root: &DrawingArea<BitMapBackend, Shift>,
    p: &Panel,
    lay: &PanelLayout,
    (xa, ya): (&Axis, &Axis),
    plot: &str,
) -> Result<(), PlotError> {
    let r = lay.plot;
    let area = root.clone().shrink((r.x, r.y), (r.w, r.h));
    let mut chart = ChartBuilder::on(&area)
        .build_cartesian_2d(xa.lo..xa.hi, ya.lo..ya.hi)
        .map_err(draw_err(plot))?;
    // Grid: minor lines, then the ticks' lines.
    for (lines, color) in [(&xa.minor, GRID_MINOR), (&xa.ticks, GRID_MAJOR)] {
        for &v in lines.iter() {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(v, ya.lo), (v, ya.hi)],
                    color,
                )))
                .map_err(draw_err(plot))?;
        }
    }
    for (lines, color) in [(&ya.minor, GRID_MINOR), (&ya.ticks, GRID_MAJOR)] {
        for &v in lines.iter() {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xa.lo, v), (xa.hi, v)],
                    color,
                )))
                .map_err(draw_err(plot))?;
        }
    }
    for s in &p.series {
        let color = s.color;
        let segments = plotted(s, xa, ya);
        let n: usize = segments.iter().map(Vec::len).sum();
        // Thick strokes on dense, vertical-jumping data draw spikes past
        // the plot area in plotters' bitmap backend: use 1 px there.
        let width = s.width.unwrap_or(if n > 400 && !s.dashed { 1 } else { 2 });
        let style = ShapeStyle::from(&color).stroke_width(width);
        for seg in &segments {
            if s.line && s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(seg.iter().copied(), 9, 5, style))
                    .map_err(draw_err(plot))?;
            } else if s.line && seg.len() > 1 {
                chart
                    .draw_series(LineSeries::new(seg.iter().copied(), style))
                    .map_err(draw_err(plot))?;
            }
            if s.markers {
                for &pt in seg {
                    let at = chart.backend_coord(&pt);
                    draw_marker(root, s, at, plot)?;
                }
            }
        }
    }
    // The frame and the ticks' marks, outside it.
    let frame = ShapeStyle::from(&FRAME).stroke_width(1);
    root.draw(&Rectangle::new(
        [(r.x, r.y), (r.right() - 1, r.bottom() - 1)],
        frame,
    ))
    .map_err(draw_err(plot))?;
    for (&v, label) in xa.ticks.iter().zip(&xa.labels) {
        let (px, _) = chart.backend_coord(&(v, ya.lo));
        let y = r.bottom() - 1;
        root.draw(&PathElement::new(vec![(px, y), (px, y + 5)], frame))
            .map_err(draw_err(plot))?;
        text::draw(
            root,
            label,
            (px, y + 8),
            (HAlign::Center, VAlign::Top),
            TICK_SIZE,
            TEXT,
            false,
        );
    }
    for (&v, label) in ya.ticks.iter().zip(&ya.labels) {
        let (_, py) = chart.backend_coord(&(xa.lo, v));
        root.draw(&PathElement::new(vec![(r.x - 5, py), (r.x, py)], frame))
            .map_err(draw_err(plot))?;
        text::draw(
            root,
            label,
            (r.x - 8, py),
            (HAlign::Right, VAlign::Middle),
            TICK_SIZE,
            TEXT,
            false,
        );
    }
    // Titles.
    text::draw(
        root,
        &p.title,
        (r.x + r.w / 2, lay.area.y + 8),
        (HAlign::Center, VAlign::Top),
        TITLE_SIZE,
        TEXT,
        false,
    );
    text::draw(
        root,
        &axis_title(&p.x_label, xa),
        (r.x + r.w / 2, r.bottom() + 27),
        (HAlign::Center, VAlign::Top),
        AXIS_TITLE_SIZE,
        TEXT,
        false,
    );
    text::draw(
        root,
        &axis_title(&p.y_label, ya),
        (lay.area.x + 6, r.y + r.h / 2),
        (HAlign::Left, VAlign::Middle),
        AXIS_TITLE_SIZE,
        TEXT,
        true,
    );
    if let Some(l) = lay.legend {
        draw_legend(root, p, &l, plot)?;
    }
    Ok(())
}

/// One marker of `s` at pixel `at`.
fn draw_marker(
    root: &DrawingArea<BitMapBackend, Shift>,
    s: &Series,
    at: (i32, i32),
    plot: &str,
) -> Result<(), PlotError> {
    let filled = ShapeStyle::from(&s.color).filled();
    match s.shape {
        Marker::Circle => root.draw(&Circle::new(at, 4, filled)),
        Marker::Cross => root.draw(&Cross::new(
            at,
            5,
            ShapeStyle::from(&s.color).stroke_width(2),
        )),
        Marker::Triangle => root.draw(&TriangleMarker::new(at, 6, filled)),
    }
    .map_err(draw_err(plot))
}

/// The legend in its column: a line sample (dashed where the line is, with
/// its marker) and the label per entry, in a light box.
fn draw_legend(
    root: &DrawingArea<BitMapBackend, Shift>,
    p: &Panel,
    l: &Rect,
    plot: &str,
) -> Result<(), PlotError> {
    let entries: Vec<&Series> = p.legend_entries().collect();
    if entries.is_empty() {
        return Ok(());
    }
    let h = entries.len() as i32 * LEGEND_ROW + 10;
    root.draw(&Rectangle::new(
        [(l.x, l.y), (l.right(), l.y + h)],
        ShapeStyle::from(&RGBColor(200, 200, 200)).stroke_width(1),
    ))
    .map_err(draw_err(plot))?;
    for (i, s) in entries.iter().enumerate() {
        let y = l.y + 5 + i as i32 * LEGEND_ROW + LEGEND_ROW / 2;
        let (x0, x1) = (l.x + 8, l.x + 8 + LEGEND_SAMPLE);
        let style = ShapeStyle::from(&s.color).stroke_width(s.width.unwrap_or(2).max(2));
        if s.line && s.dashed {
            let mut x = x0;
            while x < x1 {
                root.draw(&PathElement::new(vec![(x, y), ((x + 7).min(x1), y)], style))
                    .map_err(draw_err(plot))?;
                x += 11;
            }
        } else if s.line {
            root.draw(&PathElement::new(vec![(x0, y), (x1, y)], style))
                .map_err(draw_err(plot))?;
        }
        if s.markers {
            draw_marker(root, s, ((x0 + x1) / 2, y), plot)?;
        }
        text::draw(
            root,
            &s.label,
            (x1 + 8, y),
            (HAlign::Left, VAlign::Middle),
            LEGEND_SIZE,
            TEXT,
            false,
        );
    }
    Ok(())
}

/// Draw panels stacked vertically into a PNG at `path` (written to a
/// temporary name and renamed).
pub fn figure(
    path: &Path,
    width: u32,
    panel_height: u32,
    panels: &[Panel],
) -> Result<(), PlotError> {
    figure_grid(path, width, panel_height, 1, panels)
}

/// The layout of a grid of panels: `columns` across, filled row by row,
/// each `width / columns` wide and `panel_height` tall. Every panel of a
/// column has the same plot-area edges (the widest tick labels and legend
/// of the column), so that their time axes line up.
pub fn grid_layout(
    width: u32,
    panel_height: u32,
    columns: usize,
    panels: &[Panel],
) -> Vec<(PanelLayout, Axis, Axis)> {
    let columns = columns.max(1);
    let col_w = width as i32 / columns as i32;
    let ph = panel_height as i32;
    let mut out = Vec::with_capacity(panels.len());
    for c in 0..columns {
        let col: Vec<(usize, &Panel)> = panels
            .iter()
            .enumerate()
            .filter(|(i, _)| i % columns == c)
            .collect();
        let legend_w = legend_width(&col.iter().map(|(_, p)| *p).collect::<Vec<_>>());
        // Tick widths depend on the axes, the axes on the plot area: size
        // the area with a first guess, then again with the labels' widths.
        let area = |i: usize| Rect {
            x: c as i32 * col_w,
            y: (i / columns) as i32 * ph,
            w: col_w,
            h: ph,
        };
        let mut ticks_w = 40;
        for _ in 0..2 {
            ticks_w = col
                .iter()
                .map(|(i, p)| {
                    let lay = panel_layout(area(*i), ticks_w, legend_w);
                    ticks_width(&panel_axes(p, lay.plot.w, lay.plot.h).1)
                })
                .max()
                .unwrap_or(40);
        }
        for (i, p) in col {
            let lay = panel_layout(area(i), ticks_w, legend_w);
            let (xa, ya) = panel_axes(p, lay.plot.w, lay.plot.h);
            out.push((i, (lay, xa, ya)));
        }
    }
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, l)| l).collect()
}

/// Draw panels in a grid of `columns` into a PNG at `path` (written to a
/// temporary name and renamed); see [`grid_layout`].
pub fn figure_grid(
    path: &Path,
    width: u32,
    panel_height: u32,
    columns: usize,
    panels: &[Panel],
) -> Result<(), PlotError> {
    let plot = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1) as u32;
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (width, panel_height * rows)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(&plot))?;
        for (p, (lay, xa, ya)) in
            panels
                .iter()
                .zip(grid_layout(width, panel_height, columns, panels))
        {
            draw_panel(&root, p, &lay, (&xa, &ya), &plot)?;
        }
        root.present().map_err(draw_err(&plot))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| PlotError::Io(e, plot))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legends_sit_beside_the_plot_area() {
        let t = [0.0, 1.0, 2.0];
        let panels = [
            Panel::new(
                "a",
                "t (s)",
                "x (m)",
                vec![
                    Series::line("a long label for a line", &t, vec![0.0, 1.0, 2.0], BLACK),
                    Series::line("short", &t, vec![2.0, 1.0, 0.0], BLACK),
                ],
            ),
            Panel::new(
                "b",
                "t (s)",
                "y (m)",
                vec![Series::line("", &t, vec![0.0; 3], BLACK)],
            )
            .without_legend(),
        ];
        let lays = grid_layout(1200, 400, 1, &panels);
        for (lay, _, _) in &lays {
            let l = lay.legend.expect("the column has a legend");
            assert!(!l.overlaps(&lay.plot), "{l:?} covers {:?}", lay.plot);
            assert!(l.x >= lay.plot.right(), "right of the plot area");
            assert!(lay.area.contains(&l), "inside the panel");
            assert!(lay.area.contains(&lay.plot));
            let need = text::width("a long label for a line", LEGEND_SIZE) as i32;
            assert!(l.w > need, "the label fits: {} ≤ {need}", l.w);
        }
        // Panels of one column share their plot area's edges.
        assert_eq!(lays[0].0.plot.x, lays[1].0.plot.x);
        assert_eq!(lays[0].0.plot.right(), lays[1].0.plot.right());
    }

    #[test]
    fn without_legends_the_plot_area_is_wider() {
        let t = [0.0, 1.0];
        let with = [Panel::new(
            "a",
            "t",
            "x",
            vec![Series::line("l", &t, vec![0.0, 1.0], BLACK)],
        )];
        let without = [Panel::new(
            "a",
            "t",
            "x",
            vec![Series::line("l", &t, vec![0.0, 1.0], BLACK)],
        )
        .without_legend()];
        let a = grid_layout(1000, 300, 1, &with)[0].0;
        let b = grid_layout(1000, 300, 1, &without)[0].0;
        assert!(b.legend.is_none());
        assert!(b.plot.w > a.plot.w);
    }

    /// A categorical axis: a tick per name at 0, 1, …, half a step of room
    /// either side; marks along the bottom set no range and sit at its foot.
    #[test]
    fn categories_get_a_tick_each_and_marks_sit_at_the_bottom() {
        let x = [0.0, 1.0, 1.0, 2.0];
        let p = Panel::new(
            "k",
            "controller.kind",
            "y",
            vec![
                Series::line("v", &x, vec![1.0, 2.0, 3.0, 4.0], BLACK).points(),
                Series::line("lost", &x, vec![f64::NAN, 0.0, f64::NAN, -50.0], BLACK)
                    .shape(Marker::Cross)
                    .at_bottom(),
            ],
        )
        .x_categories(vec!["adp".into(), "computed_torque".into(), "open".into()]);
        let (xa, ya) = panel_axes(&p, 800, 300);
        assert_eq!(xa.ticks, [0.0, 1.0, 2.0]);
        assert_eq!(xa.labels, ["adp", "computed_torque", "open"]);
        assert_eq!((xa.lo, xa.hi), (-0.5, 2.5));
        // The marks' y (−50) is not in the range; the values are.
        assert!(ya.lo > 0.0 && ya.lo < 1.0 && ya.hi > 4.0, "{ya:?}");
        let segs = plotted(&p.series[1], &xa, &ya);
        let pts: Vec<(f64, f64)> = segs.concat();
        assert_eq!(pts.len(), 2, "{pts:?}");
        for (px, py) in &pts {
            assert!([1.0, 2.0].contains(px));
            assert!(*py >= ya.lo && *py < ya.lo + 0.1 * (ya.hi - ya.lo), "{py}");
        }
    }

    #[test]
    fn log_panels_show_positive_values_only() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let p = Panel::new(
            "c",
            "t",
            "cost",
            vec![Series::line("", &t, vec![0.0, 1e-3, 1e-1, 4.0], BLACK)],
        )
        .y_scale(Scale::Log);
        let (_, y) = panel_axes(&p, 800, 300);
        assert_eq!(y.scale, Scale::Log);
        assert!(y.lo < (1e-3f64).log10() && y.hi > 4f64.log10(), "{y:?}");
        let segs = plotted(&p.series[0], &axis::linear(0.0, 3.0, 4), &y);
        assert_eq!(segs.len(), 1, "{segs:?}");
        let want = [(1.0, -3.0), (2.0, -1.0), (3.0, 4f64.log10())];
        assert_eq!(segs[0].len(), want.len(), "{segs:?}");
        for (got, want) in segs[0].iter().zip(want) {
            assert!((got.0 - want.0).abs() < 1e-12 && (got.1 - want.1).abs() < 1e-12);
        }
    }
}
