//! What is drawn into the image on the CPU after readback: the text of
//! each view (the bundled DejaVu Sans, [`crate::font`]), the force scale
//! bars, the frames around the views; and [`draw_text`], an 8×8 bitmap font.

use super::layout::PxRect;
use super::scene::{FORCE_COLOR, X_D_COLOR, X_R_COLOR};
use super::FrameState;
use crate::font::{self, HAlign, VAlign};
use font8x8::UnicodeFonts;
use image::{Rgba, RgbaImage};

/// Draw `text` into `img` with its top-left corner at pixel `(x, y)`, each
/// glyph 8×8 font pixels magnified `scale` times (so `8·scale` pixels per
/// character), in `color` (RGBA 0–255, alpha blended over the image).
/// Characters outside the basic Latin range are drawn as `?`; whatever falls
/// outside the image is clipped.
pub fn draw_text(img: &mut RgbaImage, x: i64, y: i64, text: &str, scale: u32, color: [u8; 4]) {
    let s = scale.max(1) as i64;
    let a = color[3] as u32;
    let (w, h) = (img.width() as i64, img.height() as i64);
    for (i, ch) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        let gx = x + i as i64 * 8 * s;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let px = gx + col * s + dx;
                        let py = y + row as i64 * s + dy;
                        if px < 0 || py < 0 || px >= w || py >= h {
                            continue;
                        }
                        let p = img.get_pixel_mut(px as u32, py as u32);
                        for k in 0..3 {
                            p.0[k] =
                                ((color[k] as u32 * a + p.0[k] as u32 * (255 - a)) / 255) as u8;
                        }
                    }
                }
            }
        }
    }
}

/// Blend `color` over the pixel with coverage `c` (0–1) times its alpha.
pub(crate) fn blend(p: &mut Rgba<u8>, color: [u8; 4], c: f32) {
    let a = c * color[3] as f32 / 255.0;
    for k in 0..3 {
        p.0[k] = (color[k] as f32 * a + p.0[k] as f32 * (1.0 - a)).round() as u8;
    }
    p.0[3] = p.0[3].max((255.0 * a).round() as u8);
}

/// Fill a rectangle, clipped to the image.
pub(crate) fn fill_rect(img: &mut RgbaImage, r: PxRect, color: [u8; 4]) {
    for y in r.y..r.bottom().min(img.height()) {
        for x in r.x..r.right().min(img.width()) {
            img.put_pixel(x, y, Rgba(color));
        }
    }
}

/// Darken a rectangle (for text legibility), clipped to the image.
fn shade_rect(img: &mut RgbaImage, r: PxRect, amount: f32) {
    let keep = (1.0 - amount).clamp(0.0, 1.0);
    for py in r.y..r.bottom().min(img.height()) {
        for px in r.x..r.right().min(img.width()) {
            let p = img.get_pixel_mut(px, py);
            for k in 0..3 {
                p.0[k] = (p.0[k] as f32 * keep) as u8;
            }
        }
    }
}

/// Draw `text` at `size` px (anti-aliased, the bundled font) anchored at
/// `at` as `align` says; returns its width, px.
pub(crate) fn draw_label(
    img: &mut RgbaImage,
    text: &str,
    at: (i32, i32),
    align: (HAlign, VAlign),
    size: f32,
    color: [u8; 4],
) -> f32 {
    let line = font::layout(text, size);
    let cov = line.rasterise();
    let (left, top) = line.top_left(at, align, false);
    for y in 0..cov.h {
        for x in 0..cov.w {
            let c = cov.data[y * cov.w + x];
            let (px, py) = (left + x as i32, top + y as i32);
            if c > 0.0
                && px >= 0
                && py >= 0
                && (px as u32) < img.width()
                && (py as u32) < img.height()
            {
                blend(img.get_pixel_mut(px as u32, py as u32), color, c);
            }
        }
    }
    line.width
}

fn to_u8(c: [f32; 4]) -> [u8; 4] {
    [
        (c[0].clamp(0.0, 1.0) * 255.0).round() as u8,
        (c[1].clamp(0.0, 1.0) * 255.0).round() as u8,
        (c[2].clamp(0.0, 1.0) * 255.0).round() as u8,
        255,
    ]
}

/// A round force near `f` for a scale bar: 1, 2 or 5 × 10ᵏ N, at most `f`.
pub(crate) fn round_force(f: f64) -> f64 {
    if !(f.is_finite() && f > 0.0) {
        return 0.0;
    }
    let mag = 10f64.powi(f.log10().floor() as i32);
    let m = f / mag;
    let nice = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    nice * mag
}

/// A force for people: `10 mN`, `2 N`, `500 µN`.
pub(crate) fn force_text(f: f64) -> String {
    let a = f.abs();
    let (v, unit) = if a >= 1.0 {
        (f, "N")
    } else if a >= 1e-3 || a == 0.0 {
        (f * 1e3, "mN")
    } else {
        (f * 1e6, "µN")
    };
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} {unit}")
}

/// What a view's overlay says.
pub(crate) struct ViewText {
    /// Its lines, white on the shaded panel.
    pub lines: Vec<String>,
    /// With the marker legend (`x_d`, `x_r`, `F` in their colours).
    pub legend: bool,
    /// A force scale bar: this force, this many px long.
    pub scale_bar: Option<(f64, f32)>,
    /// The text size, px.
    pub size: f32,
}

/// A view's overlay: its lines on a darkened panel in its top-left corner,
/// the marker legend, and the force scale bar (a yellow bar as long as
/// the arrow of that force in the view, and the force).
pub(crate) fn draw_view_text(img: &mut RgbaImage, view: PxRect, t: &ViewText) {
    let s = t.size;
    let row = (s * 1.3).ceil();
    let pad = (s * 0.4).ceil();
    let mut rows = t.lines.len() as f32 + if t.legend { 1.0 } else { 0.0 };
    if t.scale_bar.is_some() {
        rows += 1.0;
    }
    let mut width = t
        .lines
        .iter()
        .map(|l| font::width(l, s))
        .fold(0.0f32, f32::max);
    if let Some((f, len)) = t.scale_bar {
        width = width.max(len + font::width(&format!("  = {}", force_text(f)), s));
    }
    if t.legend {
        width = width.max(font::width("x_d   x_r   F", s) * 1.2);
    }
    let panel = PxRect {
        x: view.x,
        y: view.y,
        w: ((width + 2.0 * pad).ceil() as u32).min(view.w),
        h: ((rows * row + 2.0 * pad).ceil() as u32).min(view.h),
    };
    shade_rect(img, panel, 0.55);
    let white = [255, 255, 255, 255];
    let x = (view.x as f32 + pad) as i32;
    let mut y = view.y as f32 + pad;
    for l in &t.lines {
        draw_label(img, l, (x, y as i32), (HAlign::Left, VAlign::Top), s, white);
        y += row;
    }
    if t.legend {
        let mut lx = x;
        for (name, color) in [("x_d", X_D_COLOR), ("x_r", X_R_COLOR), ("F", FORCE_COLOR)] {
            let w = draw_label(
                img,
                name,
                (lx, y as i32),
                (HAlign::Left, VAlign::Top),
                s,
                to_u8(color),
            );
            lx += (w + s * 1.2) as i32;
        }
        y += row;
    }
    if let Some((f, len)) = t.scale_bar {
        let yc = (y + 0.5 * s) as u32;
        let bar = PxRect {
            x: x as u32,
            y: yc.saturating_sub(2),
            w: len.round().max(1.0) as u32,
            h: 4,
        };
        fill_rect(img, bar, to_u8(FORCE_COLOR));
        draw_label(
            img,
            &format!("  = {}", force_text(f)),
            (x + len.round() as i32, y as i32),
            (HAlign::Left, VAlign::Top),
            s,
            white,
        );
    }
}

/// Text size for a frame `height` px tall: 12 px up to 360, 16 to 720, 22 above.
pub(crate) fn text_size(height: u32) -> f32 {
    if height <= 360 {
        12.0
    } else if height <= 720 {
        16.0
    } else {
        22.0
    }
}

/// `t = …` and `F = …` lines: the force along x, or along a turned
/// face's `normal`.
pub(crate) fn time_and_force(frame: &FrameState, normal: Option<[f64; 3]>) -> Vec<String> {
    let f = frame.force;
    let fnorm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    let along = match normal {
        Some(n) => format!(
            "F_n = {}",
            force_text(f[0] * n[0] + f[1] * n[1] + f[2] * n[2])
        ),
        None => format!("F_x = {}", force_text(f[0])),
    };
    vec![
        format!("t = {:.3} s", frame.t),
        format!("|F| = {}   {along}", force_text(fnorm)),
    ]
}

/// A 1 px frame around a view.
pub(crate) fn frame_view(img: &mut RgbaImage, r: PxRect, color: [u8; 4]) {
    for x in r.x..r.right().min(img.width()) {
        for y in [r.y, r.bottom().saturating_sub(1)] {
            if y < img.height() {
                img.put_pixel(x, y, Rgba(color));
            }
        }
    }
    for y in r.y..r.bottom().min(img.height()) {
        for x in [r.x, r.right().saturating_sub(1)] {
            if x < img.width() {
                img.put_pixel(x, y, Rgba(color));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forces_for_people() {
        assert_eq!(force_text(0.0107), "10.7 mN");
        assert_eq!(force_text(0.01), "10 mN");
        assert_eq!(force_text(2.0), "2 N");
        assert_eq!(force_text(5e-4), "500 µN");
        assert_eq!(force_text(0.0), "0 mN");
        assert_eq!(round_force(0.0107), 0.01);
        assert_eq!(round_force(0.0043), 0.002);
        assert_eq!(round_force(0.6), 0.5);
        assert_eq!(round_force(0.0), 0.0);
    }
}
