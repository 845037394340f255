//! Text overlay drawn into the image on the CPU after readback (8×8 bitmap font).

use super::scene::{FORCE_COLOR, X_D_COLOR, X_R_COLOR};
use super::FrameState;
use font8x8::UnicodeFonts;
use image::RgbaImage;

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

/// Darken a rectangle (for text legibility), clipped to the image.
fn shade_rect(img: &mut RgbaImage, x: u32, y: u32, w: u32, h: u32, amount: f32) {
    let keep = (1.0 - amount).clamp(0.0, 1.0);
    for py in y..(y + h).min(img.height()) {
        for px in x..(x + w).min(img.width()) {
            let p = img.get_pixel_mut(px, py);
            for k in 0..3 {
                p.0[k] = (p.0[k] as f32 * keep) as u8;
            }
        }
    }
}

fn to_u8(c: [f32; 4]) -> [u8; 4] {
    [
        (c[0].clamp(0.0, 1.0) * 255.0).round() as u8,
        (c[1].clamp(0.0, 1.0) * 255.0).round() as u8,
        (c[2].clamp(0.0, 1.0) * 255.0).round() as u8,
        255,
    ]
}

/// The standard overlay: time and force on a darkened panel in the top-left
/// corner, and a colour legend for the markers. Scale: 1 below 360 px of
/// height, 2 up to 1079, 3 above.
pub(crate) fn draw_overlay(img: &mut RgbaImage, frame: &FrameState) {
    let scale = (img.height() / 360).clamp(1, 3);
    let f = frame.force;
    let fnorm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    let line1 = format!("t = {:8.3} s", frame.t);
    let line2 = format!("F = {fnorm:.4} N  Fx = {:+.4} N", f[0]);
    let cw = 8 * scale;
    let pad = 3 * scale;
    let lines = 3;
    let width = (line2.len().max(line1.len()) as u32) * cw + 2 * pad;
    let height = lines * (cw + pad) + pad;
    shade_rect(img, 0, 0, width, height, 0.55);
    let white = [255, 255, 255, 255];
    let (p, c) = (pad as i64, (cw + pad) as i64);
    draw_text(img, p, p, &line1, scale, white);
    draw_text(img, p, p + c, &line2, scale, white);
    // Legend: coloured names of the markers.
    let y = p + 2 * c;
    let mut x = p;
    for (name, color) in [("x_d", X_D_COLOR), ("x_r", X_R_COLOR), ("F", FORCE_COLOR)] {
        draw_text(img, x, y, name, scale, to_u8(color));
        x += (name.len() as i64 + 2) * cw as i64;
    }
}
