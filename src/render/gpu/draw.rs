//! Each frame: pose the scene into instances for each view, draw them in
//! one render pass (each view in its viewport), copy the image to the
//! readback buffer and from there into an image; then the overlays and
//! the live plots on the CPU.

use super::{Renderer, ViewKind};
use crate::render::layout::PxRect;
use crate::render::overlay::{self, ViewText};
use crate::render::scene::Pass;
use crate::render::{FrameState, RenderError};
use image::RgbaImage;
use std::time::Instant;

/// One instanced draw call: `instance_count` instances of one mesh in one pass.
#[derive(Debug, Clone, Copy)]
pub(super) struct Draw {
    mesh: usize,
    pass: Pass,
    first_instance: u32,
    instance_count: u32,
}

impl Renderer {
    /// Render `frame` into a new `width × height` RGBA image (opaque).
    pub fn render(&mut self, frame: &FrameState) -> Result<RgbaImage, RenderError> {
        let mut img = RgbaImage::new(self.cfg.width, self.cfg.height);
        self.render_into(frame, &mut img)?;
        Ok(img)
    }

    /// Render `frame` into `img`, which is resized to `width × height` if
    /// it has another size (reusing its allocation otherwise).
    pub fn render_into(
        &mut self,
        frame: &FrameState,
        img: &mut RgbaImage,
    ) -> Result<(), RenderError> {
        let t0 = Instant::now();
        self.prepare_draws(frame)?;
        let t1 = Instant::now();
        self.draw_and_copy();
        self.wait_for_readback()?;
        let t2 = Instant::now();
        self.copy_into(img)?;
        let t3 = Instant::now();
        self.draw_overlays(img, frame);
        let t = &mut self.timings;
        t.frames += 1;
        t.scene_s += (t1 - t0).as_secs_f64();
        t.gpu_s += (t2 - t1).as_secs_f64();
        t.copy_s += (t3 - t2).as_secs_f64();
        t.overlay_s += t3.elapsed().as_secs_f64();
        Ok(())
    }

    /// Pose the scene for `frame` in each view, group its instances into
    /// draws (opaque, then lines, then translucent, then on top; by mesh
    /// within a pass, for instancing), point the inset's camera at the end
    /// effector, and upload them.
    fn prepare_draws(&mut self, frame: &FrameState) -> Result<(), RenderError> {
        self.instances.data.clear();
        for v in 0..self.views.len() {
            let kind = self.views[v].kind;
            let style = self.style(kind);
            let at = self
                .scene
                .build(&self.model, frame, &style, &mut self.items)?;
            self.last_ee = Some(at);
            if kind == ViewKind::Inset {
                let cam = self.inset_camera(at, self.views[v].rect);
                self.views[v].uniforms.update(&self.gpu.queue, &cam);
                self.views[v].camera = cam;
            }
            self.items.sort_by_key(|it| (it.pass, it.mesh));
            let instances = &mut self.instances.data;
            let draws = &mut self.views[v].draws;
            draws.clear();
            for it in &self.items {
                match draws.last_mut() {
                    Some(d) if d.mesh == it.mesh && d.pass == it.pass => d.instance_count += 1,
                    _ => draws.push(Draw {
                        mesh: it.mesh,
                        pass: it.pass,
                        first_instance: instances.len() as u32,
                        instance_count: 1,
                    }),
                }
                instances.push(it.inst);
            }
        }
        self.instances.upload(&self.gpu.device, &self.gpu.queue);
        Ok(())
    }

    /// The text of each view, the frames between the views and the live plots.
    /// The normal of a turned face (not the paper's wall), for the texts.
    fn turned_normal(&self) -> Option<[f64; 3]> {
        self.cfg
            .face
            .map(|f| f.1)
            .filter(|n| !crate::plant::Surface::is_x_normal(n))
    }

    fn draw_overlays(&self, img: &mut RgbaImage, frame: &FrameState) {
        let composed = self.views.len() > 1 || self.strip.is_some();
        if self.cfg.overlay {
            let size = overlay::text_size(img.height());
            for v in &self.views {
                let style = self.style(v.kind);
                let (lines, legend) = match v.kind {
                    ViewKind::Full => (overlay::time_and_force(frame, self.turned_normal()), true),
                    ViewKind::Inset => {
                        let mut l = vec![format!(
                            "zoom: {:.0} mm across, on the tip",
                            2e3 * self.cfg.inset_radius
                        )];
                        let x0 = self.surface_rest_x.or(frame.surface_x);
                        if let (Some(x0), Some(ee), Some(_)) = (x0, self.last_ee, frame.surface_x) {
                            // From the face at rest (the dark line): how far
                            // the tip is into the surface, or off it.
                            let (d, into, off) = match self.turned_normal() {
                                Some(n) => (
                                    (x0 - ee.dot(&nalgebra::Vector3::from(n))) * 1e3,
                                    "along n into the surface",
                                    "along n off the surface",
                                ),
                                None => ((x0 - ee.x) * 1e3, "x0 − x =", "x − x0 ="),
                            };
                            l.push(match (self.turned_normal(), d >= 0.0) {
                                (None, true) => format!("{into} {d:.2} mm into the surface"),
                                (None, false) => format!("{off} {:.2} mm off the surface", -d),
                                (Some(_), true) => format!("{d:.2} mm {into}"),
                                (Some(_), false) => format!("{:.2} mm {off}", -d),
                            });
                        }
                        (l, false)
                    }
                };
                let bar = self.scale_bar(v, &style, frame);
                overlay::draw_view_text(
                    img,
                    v.rect,
                    &ViewText {
                        lines,
                        legend,
                        scale_bar: bar,
                        size,
                    },
                );
            }
        }
        if composed {
            for v in &self.views {
                overlay::frame_view(img, v.rect, [150, 150, 160, 255]);
            }
        }
        if let Some(s) = &self.strip {
            s.draw(img, frame.t);
        }
    }

    /// The force scale bar of view `v`: a round force (the steady contact
    /// force rounded down to 1, 2 or 5 × 10ᵏ N, else this frame's force)
    /// and its arrow's length along `+x` at the end effector, in pixels.
    fn scale_bar(
        &self,
        v: &super::View,
        style: &crate::render::scene::ViewStyle,
        frame: &FrameState,
    ) -> Option<(f64, f32)> {
        let f = frame.force;
        let now = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let bar = overlay::round_force(self.steady_force.unwrap_or(now));
        if bar <= 0.0 {
            return None;
        }
        let len = (bar * style.force_scale).min(style.force_max);
        let ee = self.last_ee?;
        let a = v.camera.project([ee.x, ee.y, ee.z])?;
        let b = v.camera.project([ee.x + len, ee.y, ee.z])?;
        let px = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() as f32;
        (px >= 2.0).then_some((bar, px.min(v.rect.w as f32 * 0.6)))
    }

    /// Record and submit the render pass and the copy of the colour target
    /// into the readback buffer.
    fn draw_and_copy(&self) {
        let bg = self.cfg.background;
        let t = &self.targets;
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            // With MSAA: draw multisampled, resolve into the colour texture
            // and drop the samples.
            let (view, resolve) = match &t.msaa_view {
                Some(m) => (m, Some(&t.color_view)),
                None => (&t.color_view, None),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg[0] as f64,
                            g: bg[1] as f64,
                            b: bg[2] as f64,
                            a: 1.0,
                        }),
                        store: if resolve.is_some() {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &t.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_vertex_buffer(0, self.meshes.vertex.slice(..));
            pass.set_vertex_buffer(1, self.instances.buf.slice(..));
            pass.set_index_buffer(self.meshes.index.slice(..), wgpu::IndexFormat::Uint32);
            for v in &self.views {
                let r: PxRect = v.rect;
                pass.set_viewport(r.x as f32, r.y as f32, r.w as f32, r.h as f32, 0.0, 1.0);
                pass.set_scissor_rect(r.x, r.y, r.w, r.h);
                pass.set_bind_group(0, &v.uniforms.bind_group, &[]);
                let mut current: Option<Pass> = None;
                for d in &v.draws {
                    if current != Some(d.pass) {
                        pass.set_pipeline(self.pipelines.for_pass(d.pass));
                        current = Some(d.pass);
                    }
                    let m = self.meshes.ranges[d.mesh];
                    pass.draw_indexed(
                        m.first_index..m.first_index + m.index_count,
                        m.base_vertex,
                        d.first_instance..d.first_instance + d.instance_count,
                    );
                }
            }
            // Back to the whole frame before the pass ends: wgpu's GL
            // backend resolves MSAA with glBlitFramebuffer, which the
            // scissor test clips (the last view's scissor would leave the
            // other views unresolved).
            let (w, h) = (self.cfg.width, self.cfg.height);
            pass.set_viewport(0.0, 0.0, w as f32, h as f32, 0.0, 1.0);
            pass.set_scissor_rect(0, 0, w, h);
        }
        let (w, h) = (self.cfg.width, self.cfg.height);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &t.color_tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &t.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(t.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Map the readback buffer and wait until the frame is in it.
    fn wait_for_readback(&self) -> Result<(), RenderError> {
        let (tx, rx) = std::sync::mpsc::channel();
        self.targets
            .readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(format!("waiting for the frame: {e}")))?;
        let mapped = rx
            .recv()
            .map_err(|_| RenderError::Gpu("readback callback never ran".into()))?;
        if let Err(e) = mapped {
            self.gpu.take_errors()?;
            return Err(RenderError::Gpu(format!(
                "mapping the readback buffer: {e}"
            )));
        }
        Ok(())
    }

    /// Copy the mapped rows (without their padding) into `img`, resized to
    /// the frame size if needed, and unmap the buffer.
    fn copy_into(&self, img: &mut RgbaImage) -> Result<(), RenderError> {
        let (w, h) = (self.cfg.width, self.cfg.height);
        if img.width() != w || img.height() != h {
            *img = RgbaImage::new(w, h);
        }
        let t = &self.targets;
        {
            let view = t
                .readback
                .slice(..)
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(format!("reading the readback buffer: {e}")))?;
            let row = (w * 4) as usize;
            let dst: &mut [u8] = img;
            for (y, out) in dst.chunks_exact_mut(row).enumerate() {
                let start = y * t.padded_row as usize;
                out.copy_from_slice(&view[start..start + row]);
            }
        }
        t.readback.unmap();
        self.gpu.take_errors()
    }
}
