//! The strip of live plots below the 3-D views: the force `F_x` (mN) and
//! the tracking error `x − x_r` (mm) over the video's time span, the past
//! in colour, the future in grey, a cursor at the frame's time. Drawn on
//! the CPU into the frame, after the 3-D views are read back; the static
//! part (axes, labels, the grey curves) is drawn once.

use super::layout::PxRect;
use super::overlay::{blend, draw_label, fill_rect};
use crate::font::{HAlign, VAlign};
use crate::ticks;
use image::RgbaImage;

/// The run over time, for the live plots and the automatic force scale.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timeline {
    /// Times, s, increasing.
    pub t: Vec<f64>,
    /// Sensed force along x, N, one per time.
    pub force_x: Vec<f64>,
    /// Magnitude of the sensed force, N, one per time.
    pub force_norm: Vec<f64>,
    /// The tracking error `x − x_r`, m, one per time (`None`: the run has
    /// no reference, as an open-loop one).
    pub error_x: Option<Vec<f64>>,
    /// Whether the sensor read contact, one per time (`None`: unknown;
    /// then every sample with a force counts).
    pub contact: Option<Vec<bool>>,
    /// The times the plots span (the video's), s: `[start, end]`.
    pub span: [f64; 2],
    /// Where the surface's face is at rest, world `x`, m (`None`: no
    /// surface); the inset marks it, so that the surface's give shows. On a
    /// turned face: its offset along the normal.
    pub surface_rest_x: Option<f64>,
    /// The face is turned (not the paper's wall): `force_x` and `error_x`
    /// are along its normal, and the plots say `n` for `x`.
    pub turned: bool,
}

impl Timeline {
    /// The run's steady contact force: the median of `|F|` over the samples
    /// in contact (with a force above zero); `None` when there are none.
    pub fn steady_force(&self) -> Option<f64> {
        let mut f: Vec<f64> = self
            .force_norm
            .iter()
            .enumerate()
            .filter(|(i, v)| {
                v.is_finite()
                    && **v > 0.0
                    && self
                        .contact
                        .as_ref()
                        .is_none_or(|c| c.get(*i).copied().unwrap_or(false))
            })
            .map(|(_, v)| *v)
            .collect();
        if f.is_empty() {
            return None;
        }
        f.sort_by(f64::total_cmp);
        Some(f[f.len() / 2])
    }
}

const BG: [u8; 4] = [250, 250, 252, 255];
const FRAME: [u8; 4] = [120, 120, 128, 255];
const GRID: [u8; 4] = [226, 226, 232, 255];
const TEXT: [u8; 4] = [30, 30, 34, 255];
const FUTURE: [u8; 4] = [196, 196, 204, 255];
const CURSOR: [u8; 4] = [220, 40, 40, 255];
/// Colours of the two plots' curves: purple (force, as Fig. 4c), blue.
const CURVES: [[u8; 4]; 2] = [[120, 60, 170, 255], [31, 119, 180, 255]];

/// One plot of the strip: its area, its data in pixels, its axes.
struct Plot {
    area: PxRect,
    inner: PxRect,
    title: &'static str,
    unit: &'static str,
    /// Times and values (in the plot's unit), decimated.
    t: Vec<f64>,
    v: Vec<f64>,
    t_range: [f64; 2],
    v_range: [f64; 2],
}

impl Plot {
    fn px(&self, t: f64, v: f64) -> (f32, f32) {
        let r = &self.inner;
        let fx = (t - self.t_range[0]) / (self.t_range[1] - self.t_range[0]).max(1e-12);
        let fy = (v - self.v_range[0]) / (self.v_range[1] - self.v_range[0]).max(1e-300);
        (
            r.x as f32 + fx as f32 * (r.w as f32 - 1.0),
            r.bottom() as f32 - 1.0 - fy as f32 * (r.h as f32 - 1.0),
        )
    }

    /// The value at time `t` (the last sample at or before it).
    fn value_at(&self, t: f64) -> Option<f64> {
        let i = self.t.partition_point(|&s| s <= t);
        (i > 0).then(|| self.v[i - 1])
    }
}

/// The live plots of one video: built once from the timeline, drawn into
/// every frame.
pub(crate) struct Strip {
    rect: PxRect,
    plots: Vec<Plot>,
    /// The static part, `rect`'s size.
    background: RgbaImage,
    label_size: f32,
}

impl Strip {
    /// The plots for `tl` in `rect` of the frame.
    pub fn new(tl: &Timeline, rect: PxRect) -> Strip {
        let label_size = (rect.h as f32 / 14.0).clamp(10.0, 20.0);
        let [t0, t1] = tl.span;
        let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
        // Each plot: title, unit, values in that unit, the least span of
        // its axis (so that a short or quiet stretch is not blown up).
        let (force, error) = if tl.turned {
            ("force F_n", "tracking error (x − x_r)·n")
        } else {
            ("force F_x", "tracking error x − x_r")
        };
        let mut series: Vec<(&'static str, &'static str, Vec<f64>, f64)> = vec![(
            force,
            "mN",
            tl.force_x.iter().map(|f| f * 1e3).collect(),
            1.0,
        )];
        if let Some(e) = &tl.error_x {
            series.push((error, "mm", e.iter().map(|v| v * 1e3).collect(), 0.5));
        }
        let n = series.len() as u32;
        let w = rect.w / n;
        let mut plots = Vec::new();
        for (k, (title, unit, values, least)) in series.into_iter().enumerate() {
            let area = PxRect {
                x: rect.x + k as u32 * w,
                y: rect.y,
                w: if k as u32 == n - 1 {
                    rect.w - k as u32 * w
                } else {
                    w
                },
                h: rect.h,
            };
            // Samples in the span, at most ~3 per pixel column.
            let idx: Vec<usize> = (0..tl.t.len().min(values.len()))
                .filter(|&i| tl.t[i] >= t0 - 1e-12 && tl.t[i] <= t1 + 1e-12)
                .collect();
            let stride = (idx.len() / (3 * area.w as usize).max(1)).max(1);
            let (mut ts, mut vs) = (Vec::new(), Vec::new());
            for &i in idx.iter().step_by(stride) {
                if values[i].is_finite() {
                    ts.push(tl.t[i]);
                    vs.push(values[i]);
                }
            }
            let (lo, hi) = vs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let (lo, hi) = if hi - lo < least {
                let mid = 0.5 * (lo + hi);
                (mid - 0.5 * least, mid + 0.5 * least)
            } else {
                (lo, hi)
            };
            let pad = (hi - lo) * 0.08;
            let left = (label_size * 4.2) as u32;
            let top = (label_size * 1.6) as u32;
            let bottom = (label_size * 1.5) as u32;
            let inner = PxRect {
                x: area.x + left,
                y: area.y + top,
                w: area.w.saturating_sub(left + 12).max(10),
                h: area.h.saturating_sub(top + bottom).max(10),
            };
            plots.push(Plot {
                area,
                inner,
                title,
                unit,
                t: ts,
                v: vs,
                t_range: [t0, t1],
                v_range: [lo - pad, hi + pad],
            });
        }
        let mut strip = Strip {
            rect,
            plots,
            background: RgbaImage::new(rect.w.max(1), rect.h.max(1)),
            label_size,
        };
        strip.background = strip.draw_background();
        strip
    }

    /// Axes, grid, tick labels, titles and the whole curves in grey, in a
    /// `rect`-sized image (drawn at the frame's coordinates, then cut out).
    fn draw_background(&self) -> RgbaImage {
        let r = self.rect;
        let mut full = RgbaImage::new(r.right(), r.bottom());
        fill_rect(&mut full, r, BG);
        for p in &self.plots {
            let i = p.inner;
            fill_rect(&mut full, i, [255, 255, 255, 255]);
            let ny = (i.h / 28).clamp(2, 6) as usize;
            let ya = ticks::linear(p.v_range[0], p.v_range[1], ny);
            for (v, label) in ya.ticks.iter().zip(&ya.labels) {
                let (_, y) = p.px(p.t_range[0], *v);
                line(
                    &mut full,
                    (i.x as f32, y),
                    (i.right() as f32 - 1.0, y),
                    GRID,
                );
                draw_label(
                    &mut full,
                    label,
                    (i.x as i32 - 4, y.round() as i32),
                    (HAlign::Right, VAlign::Middle),
                    self.label_size,
                    TEXT,
                );
            }
            let nx = (i.w / 70).clamp(2, 12) as usize;
            let xa = ticks::linear(p.t_range[0], p.t_range[1], nx);
            for (t, label) in xa.ticks.iter().zip(&xa.labels) {
                let (x, _) = p.px(*t, p.v_range[0]);
                line(
                    &mut full,
                    (x, i.y as f32),
                    (x, i.bottom() as f32 - 1.0),
                    GRID,
                );
                draw_label(
                    &mut full,
                    label,
                    (x.round() as i32, i.bottom() as i32 + 2),
                    (HAlign::Center, VAlign::Top),
                    self.label_size,
                    TEXT,
                );
            }
            frame_rect(&mut full, i, FRAME);
            draw_label(
                &mut full,
                &format!("{} ({}{}) against t (s)", p.title, p.unit, multiplier(&ya)),
                (i.x as i32, p.area.y as i32 + 3),
                (HAlign::Left, VAlign::Top),
                self.label_size * 1.1,
                TEXT,
            );
            polyline(&mut full, p, f64::INFINITY, FUTURE);
        }
        image::imageops::crop_imm(&full, r.x, r.y, r.w, r.h).to_image()
    }

    /// Draw the strip for time `t` into `img` (the frame).
    pub fn draw(&self, img: &mut RgbaImage, t: f64) {
        image::imageops::replace(
            img,
            &self.background,
            self.rect.x as i64,
            self.rect.y as i64,
        );
        for (k, p) in self.plots.iter().enumerate() {
            let color = CURVES[k % CURVES.len()];
            polyline(img, p, t, color);
            let (x, _) = p.px(t.clamp(p.t_range[0], p.t_range[1]), p.v_range[0]);
            let i = p.inner;
            line(img, (x, i.y as f32), (x, i.bottom() as f32 - 1.0), CURSOR);
            if let Some(v) = p.value_at(t) {
                let (_, y) = p.px(t, v);
                for d in [-1.5f32, 0.0, 1.5] {
                    line(img, (x - 3.0, y + d), (x + 3.0, y + d), color);
                }
                let value = format!("{v:.2}");
                let value = match value.strip_prefix('-') {
                    Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
                    _ => value,
                };
                draw_label(
                    img,
                    &format!("{value} {}", p.unit),
                    (i.right() as i32 - 4, i.y as i32 + 3),
                    (HAlign::Right, VAlign::Top),
                    self.label_size,
                    color,
                );
            }
        }
    }
}

/// ` ×10ⁿ` where the axis labels share a power of ten.
fn multiplier(a: &ticks::Axis) -> String {
    a.multiplier
        .as_ref()
        .map(|m| format!(" {m}"))
        .unwrap_or_default()
}

/// The curve of `p` up to time `until`, in `color`.
fn polyline(img: &mut RgbaImage, p: &Plot, until: f64, color: [u8; 4]) {
    let mut prev: Option<(f32, f32)> = None;
    for (&t, &v) in p.t.iter().zip(&p.v) {
        if t > until {
            break;
        }
        let q = p.px(t, v);
        if let Some(a) = prev {
            line(img, a, q, color);
        }
        prev = Some(q);
    }
}

fn frame_rect(img: &mut RgbaImage, r: PxRect, color: [u8; 4]) {
    let (x0, y0) = (r.x as f32, r.y as f32);
    let (x1, y1) = (r.right() as f32 - 1.0, r.bottom() as f32 - 1.0);
    line(img, (x0, y0), (x1, y0), color);
    line(img, (x0, y1), (x1, y1), color);
    line(img, (x0, y0), (x0, y1), color);
    line(img, (x1, y0), (x1, y1), color);
}

/// An anti-aliased line (Xiaolin Wu's), about 1 px wide, blended into `img`.
pub(crate) fn line(img: &mut RgbaImage, a: (f32, f32), b: (f32, f32), color: [u8; 4]) {
    let (mut x0, mut y0, mut x1, mut y1) = (a.0, a.1, b.0, b.1);
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return;
    }
    let steep = (y1 - y0).abs() > (x1 - x0).abs();
    if steep {
        std::mem::swap(&mut x0, &mut y0);
        std::mem::swap(&mut x1, &mut y1);
    }
    if x0 > x1 {
        std::mem::swap(&mut x0, &mut x1);
        std::mem::swap(&mut y0, &mut y1);
    }
    let dx = x1 - x0;
    let grad = if dx.abs() < 1e-6 { 0.0 } else { (y1 - y0) / dx };
    let mut plot = |x: i64, y: i64, c: f32| {
        let (px, py) = if steep { (y, x) } else { (x, y) };
        if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
            blend(
                img.get_pixel_mut(px as u32, py as u32),
                color,
                c.clamp(0.0, 1.0),
            );
        }
    };
    let (xs, xe) = (x0.round() as i64, x1.round() as i64);
    for x in xs..=xe {
        let y = y0 + grad * (x as f32 - x0);
        let yf = y.floor();
        let frac = y - yf;
        plot(x, yf as i64, 1.0 - frac);
        plot(x, yf as i64 + 1, frac);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timeline() -> Timeline {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&t| if t > 4.0 { 0.01 } else { 0.0 })
            .collect();
        Timeline {
            force_norm: f.clone(),
            force_x: f,
            error_x: Some(t.iter().map(|&t| 1e-3 * (t - 5.0)).collect()),
            contact: Some(t.iter().map(|&t| t > 4.0).collect()),
            span: [0.0, 10.0],
            surface_rest_x: None,
            turned: false,
            t,
        }
    }

    #[test]
    fn the_steady_force_is_the_median_in_contact() {
        let mut tl = timeline();
        assert_eq!(tl.steady_force(), Some(0.01));
        // One spike does not move it.
        tl.force_norm[50] = 1.0;
        assert_eq!(tl.steady_force(), Some(0.01));
        tl.contact = Some(vec![false; tl.t.len()]);
        assert_eq!(tl.steady_force(), None);
    }

    #[test]
    fn the_cursor_moves_and_the_past_is_coloured() {
        let rect = PxRect {
            x: 0,
            y: 100,
            w: 640,
            h: 120,
        };
        let strip = Strip::new(&timeline(), rect);
        assert_eq!(strip.plots.len(), 2);
        let mut a = RgbaImage::new(640, 220);
        let mut b = a.clone();
        strip.draw(&mut a, 2.0);
        strip.draw(&mut b, 8.0);
        let cursor = |img: &RgbaImage| {
            let p = &strip.plots[0];
            let y = p.inner.y + p.inner.h / 3;
            (p.inner.x..p.inner.right())
                .filter(|&x| {
                    let c = img.get_pixel(x, y).0;
                    c[0] > 180 && c[1] < 110 && c[2] < 110
                })
                .collect::<Vec<_>>()
        };
        let (ca, cb) = (cursor(&a), cursor(&b));
        assert!(!ca.is_empty() && !cb.is_empty(), "a red cursor");
        assert!(
            cb[0] > ca[0] + 120,
            "the cursor moves right: {ca:?} → {cb:?}"
        );
        // Nothing is drawn above the strip.
        assert!(a.pixels().take(640 * 100).all(|p| p.0 == [0, 0, 0, 0]));
        // The force curve's colour appears once its step is past.
        let purple = |img: &RgbaImage| {
            img.pixels()
                .filter(|p| {
                    let c = p.0;
                    c[2] > 140 && c[0] > 90 && c[1] < 90
                })
                .count()
        };
        assert!(
            purple(&b) > purple(&a) + 50,
            "{} vs {}",
            purple(&b),
            purple(&a)
        );
    }
}
