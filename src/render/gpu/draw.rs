//! Each frame: pose the scene into instances, draw them in one render pass,
//! copy the image to the readback buffer and from there into an image.

use super::Renderer;
use crate::render::scene::Pass;
use crate::render::{overlay, FrameState, RenderError};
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
        if self.cfg.overlay {
            overlay::draw_overlay(img, frame);
        }
        let t = &mut self.timings;
        t.frames += 1;
        t.scene_s += (t1 - t0).as_secs_f64();
        t.gpu_s += (t2 - t1).as_secs_f64();
        t.copy_s += (t3 - t2).as_secs_f64();
        t.overlay_s += t3.elapsed().as_secs_f64();
        Ok(())
    }

    /// Pose the scene for `frame`, group its instances into draws (opaque,
    /// then lines, then translucent; by mesh within a pass, for instancing)
    /// and upload them.
    fn prepare_draws(&mut self, frame: &FrameState) -> Result<(), RenderError> {
        self.scene.build(&self.model, frame, &mut self.items)?;
        self.items.sort_by_key(|it| (it.pass, it.mesh));
        let instances = &mut self.instances.data;
        instances.clear();
        self.draws.clear();
        for it in &self.items {
            match self.draws.last_mut() {
                Some(d) if d.mesh == it.mesh && d.pass == it.pass => d.instance_count += 1,
                _ => self.draws.push(Draw {
                    mesh: it.mesh,
                    pass: it.pass,
                    first_instance: instances.len() as u32,
                    instance_count: 1,
                }),
            }
            instances.push(it.inst);
        }
        self.instances.upload(&self.gpu.device, &self.gpu.queue);
        Ok(())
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
            pass.set_bind_group(0, &self.pipelines.bind_group, &[]);
            pass.set_vertex_buffer(0, self.meshes.vertex.slice(..));
            pass.set_vertex_buffer(1, self.instances.buf.slice(..));
            pass.set_index_buffer(self.meshes.index.slice(..), wgpu::IndexFormat::Uint32);
            let mut current: Option<Pass> = None;
            for d in &self.draws {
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
