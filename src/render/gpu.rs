//! The headless wgpu renderer: adapter choice, pipelines, per-frame draw and
//! readback.

use super::camera::Camera;
use super::mesh::{self, MeshData, Vertex};
use super::scene::{InstanceRaw, Item, Pass, Scene};
use super::{overlay, AdapterSummary, FrameState, RenderConfig, RenderError};
use crate::model::Model;
use image::RgbaImage;
use std::sync::{Arc, Mutex};
use std::time::Instant;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Uniforms shared by every draw (96 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light_dir: [f32; 4],
    shading: [f32; 4],
}

#[derive(Debug, Clone, Copy)]
struct MeshRange {
    first_index: u32,
    index_count: u32,
    base_vertex: i32,
}

#[derive(Debug, Clone, Copy)]
struct Draw {
    mesh: usize,
    pass: Pass,
    first_instance: u32,
    instance_count: u32,
}

/// Where [`Renderer`]'s time went, summed over the frames rendered, s.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderTimings {
    /// Frames rendered.
    pub frames: u64,
    /// Posing the scene (forward kinematics, instances) and uploading it, s.
    pub scene_s: f64,
    /// Drawing on the adapter and waiting for the readback buffer, s.
    pub gpu_s: f64,
    /// Copying the mapped rows into the image, s.
    pub copy_s: f64,
    /// Drawing the text overlay, s.
    pub overlay_s: f64,
}

/// Off-screen renderer of one model's scene.
///
/// Created once per run ([`Renderer::new`]): it picks the adapter, builds
/// the pipelines, uploads the meshes and allocates the render targets and
/// the readback buffer. Each [`Renderer::render`] only poses the scene,
/// writes the per-instance transforms into a persistent buffer, draws,
/// and copies the image back.
pub struct Renderer {
    model: Model,
    cfg: RenderConfig,
    scene: Scene,
    camera: Camera,
    summary: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    opaque: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    translucent: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    vertex_buf: wgpu::Buffer,
    index_buf: wgpu::Buffer,
    meshes: Vec<MeshRange>,
    instance_buf: wgpu::Buffer,
    instance_cap: usize,
    color_tex: wgpu::Texture,
    color_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    items: Vec<Item>,
    instances: Vec<InstanceRaw>,
    draws: Vec<Draw>,
    errors: Arc<Mutex<Vec<String>>>,
    timings: RenderTimings,
}

/// Parse the `backends` setting.
fn parse_backends(s: &str) -> Result<(wgpu::Backends, String), RenderError> {
    let mut s = s.trim().to_ascii_lowercase();
    if s.is_empty() || s == "auto" {
        s = std::env::var("WGPU_BACKEND")
            .ok()
            .map(|v| v.trim().to_ascii_lowercase())
            .filter(|v| !v.is_empty())
            .unwrap_or_else(|| "all".to_string());
    }
    if s == "all" {
        return Ok((wgpu::Backends::all(), s));
    }
    let mut b = wgpu::Backends::empty();
    for name in s.split(',').map(str::trim) {
        b |= match name {
            "vulkan" | "vk" => wgpu::Backends::VULKAN,
            "gl" | "gles" | "opengl" => wgpu::Backends::GL,
            "metal" | "mtl" => wgpu::Backends::METAL,
            "dx12" | "d3d12" => wgpu::Backends::DX12,
            other => {
                return Err(RenderError::Config(format!(
                    "unknown backend '{other}' in backends = '{s}' (use all, vulkan, gl, metal, dx12, or a comma list)"
                )))
            }
        };
    }
    Ok((b, s))
}

fn backend_name(b: wgpu::Backend) -> String {
    match b {
        wgpu::Backend::Vulkan => "vulkan",
        wgpu::Backend::Gl => "gl",
        wgpu::Backend::Metal => "metal",
        wgpu::Backend::Dx12 => "dx12",
        wgpu::Backend::BrowserWebGpu => "webgpu",
        _ => "other",
    }
    .to_string()
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete_gpu",
        wgpu::DeviceType::IntegratedGpu => "integrated_gpu",
        wgpu::DeviceType::VirtualGpu => "virtual_gpu",
        wgpu::DeviceType::Cpu => "cpu",
        _ => "other",
    }
}

/// Preference order: real GPUs before software, Vulkan before GL.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let t = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        _ => 4,
    };
    let b = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (t, b)
}

fn new_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends;
    wgpu::Instance::new(desc)
}

impl Renderer {
    /// Set up the renderer for `model` with `cfg`.
    ///
    /// Errors: [`RenderError::NoAdapter`] when no adapter exists for
    /// `cfg.backends` (the message says what to install),
    /// [`RenderError::Config`] for bad settings, [`RenderError::Device`] /
    /// [`RenderError::Gpu`] when the adapter fails. Never panics on a
    /// missing adapter. Mesh files that cannot be read are skipped and listed
    /// in [`Renderer::warnings`].
    pub fn new(model: &Model, cfg: &RenderConfig) -> Result<Renderer, RenderError> {
        validate(cfg)?;
        let (backends, backends_text) = parse_backends(&cfg.backends)?;
        let instance = new_instance(backends);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        adapters.sort_by_key(|a| rank(&a.get_info()));
        let Some(adapter) = adapters.into_iter().next() else {
            let found = if backends != wgpu::Backends::all() {
                let others = pollster::block_on(
                    new_instance(wgpu::Backends::all()).enumerate_adapters(wgpu::Backends::all()),
                );
                let names: Vec<String> = others
                    .iter()
                    .map(|a| {
                        let i = a.get_info();
                        format!("{} ({})", i.name, backend_name(i.backend))
                    })
                    .collect();
                if names.is_empty() {
                    String::new()
                } else {
                    format!(" (available on other backends: {})", names.join(", "))
                }
            } else {
                String::new()
            };
            return Err(RenderError::NoAdapter {
                backends: backends_text,
                found,
            });
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let max_dim = limits.max_texture_dimension_2d;
        if cfg.width > max_dim || cfg.height > max_dim {
            return Err(RenderError::Config(format!(
                "image {}x{} exceeds the adapter's texture limit {max_dim}",
                cfg.width, cfg.height
            )));
        }
        let samples = {
            let c = adapter.get_texture_format_features(COLOR_FORMAT).flags;
            let d = adapter.get_texture_format_features(DEPTH_FORMAT).flags;
            if cfg.msaa >= 4 && c.sample_count_supported(4) && d.sample_count_supported(4) {
                4
            } else {
                1
            }
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("adpsim-render"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        {
            let errors = errors.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = errors.lock() {
                    v.push(e.to_string());
                }
            }));
        }
        let summary = AdapterSummary {
            name: info.name.clone(),
            backend: backend_name(info.backend),
            device_type: device_type_name(info.device_type).to_string(),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            msaa_samples: samples,
        };

        // Meshes: the primitives, then any mesh files of the model.
        let mut mesh_data: Vec<MeshData> = vec![
            mesh::cube(),
            mesh::cylinder(32),
            mesh::sphere(16, 24),
            mesh::cone(24),
        ];
        let scene = Scene::new(model, cfg, &mut mesh_data);
        for w in &scene.warnings {
            eprintln!("adpsim render: warning: {w}");
        }
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut meshes = Vec::new();
        for m in &mesh_data {
            meshes.push(MeshRange {
                first_index: indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: vertices.len() as i32,
            });
            vertices.extend_from_slice(&m.vertices);
            indices.extend_from_slice(&m.indices);
        }
        use wgpu::util::DeviceExt;
        let vertex_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });

        let camera = Camera::fit(cfg.camera, &scene.fit_points(), cfg.width, cfg.height);
        let light = nalgebra::Vector3::new(0.55, 0.35, 1.0).normalize();
        let vp = camera.view_proj();
        let mut view_proj = [[0.0f32; 4]; 4];
        for (c, col) in view_proj.iter_mut().enumerate() {
            for (r, v) in col.iter_mut().enumerate() {
                *v = vp[(r, c)] as f32;
            }
        }
        let globals = Globals {
            view_proj,
            light_dir: [light.x as f32, light.y as f32, light.z as f32, 0.0],
            shading: [0.4, 0.65, 0.0, 0.0],
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("globals"),
            contents: bytemuck::bytes_of(&globals),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![
            2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4,
            6 => Float32x4, 7 => Float32x4, 8 => Float32x4,
            9 => Float32x4
        ];
        let buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &vertex_attrs,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<InstanceRaw>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &instance_attrs,
            }),
        ];
        let make_pipeline = |pass: Pass| {
            let translucent = pass == Pass::Translucent;
            let blend = if translucent {
                wgpu::BlendState {
                    color: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::SrcAlpha,
                        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                        operation: wgpu::BlendOperation::Add,
                    },
                    alpha: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::Zero,
                        dst_factor: wgpu::BlendFactor::One,
                        operation: wgpu::BlendOperation::Add,
                    },
                }
            } else {
                wgpu::BlendState::REPLACE
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(match pass {
                    Pass::Opaque => "opaque",
                    Pass::Lines => "lines",
                    Pass::Translucent => "translucent",
                }),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: if pass == Pass::Lines {
                        wgpu::PrimitiveTopology::LineList
                    } else {
                        wgpu::PrimitiveTopology::TriangleList
                    },
                    front_face: wgpu::FrontFace::Ccw,
                    // Two-sided: loaded meshes may be wound either way; the
                    // shader flips back-facing normals.
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!translucent),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: Some(blend),
                        // Alpha stays as cleared (1): images are opaque.
                        write_mask: wgpu::ColorWrites::COLOR,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = make_pipeline(Pass::Opaque);
        let lines = make_pipeline(Pass::Lines);
        let translucent = make_pipeline(Pass::Translucent);

        let size = wgpu::Extent3d {
            width: cfg.width,
            height: cfg.height,
            depth_or_array_layers: 1,
        };
        let color_tex = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("color"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let color_view = color_tex.create_view(&Default::default());
        let msaa_view = (samples > 1).then(|| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("color-msaa"),
                    size,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format: COLOR_FORMAT,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        });
        let depth_view = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("depth"),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default());
        let padded_row = (cfg.width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * cfg.height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let instance_cap = 256;
        let instance_buf = create_instance_buffer(&device, instance_cap);

        let r = Renderer {
            model: model.clone(),
            cfg: cfg.clone(),
            scene,
            camera,
            summary,
            device,
            queue,
            opaque,
            lines,
            translucent,
            bind_group,
            vertex_buf,
            index_buf,
            meshes,
            instance_buf,
            instance_cap,
            color_tex,
            color_view,
            msaa_view,
            depth_view,
            readback,
            padded_row,
            items: Vec::new(),
            instances: Vec::new(),
            draws: Vec::new(),
            errors,
            timings: RenderTimings::default(),
        };
        r.take_errors()?;
        Ok(r)
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.summary
    }

    /// The (fixed) camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The configuration the renderer was built with.
    pub fn config(&self) -> &RenderConfig {
        &self.cfg
    }

    /// Problems met while preparing the scene (e.g. mesh files that could
    /// not be read, and were therefore not drawn). Also printed to stderr.
    pub fn warnings(&self) -> &[String] {
        &self.scene.warnings
    }

    /// Number of frames rendered so far.
    pub fn frames_rendered(&self) -> u64 {
        self.timings.frames
    }

    /// Time spent per stage so far (for benchmarks and progress reports).
    pub fn timings(&self) -> RenderTimings {
        self.timings
    }

    /// Pixel coordinates `[x, y]` (origin top-left, y down, pixel centres at
    /// `+0.5`) of the world point `p` (m) in the rendered image; `None` if
    /// it is behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        self.camera.project(p)
    }

    fn take_errors(&self) -> Result<(), RenderError> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| RenderError::Gpu("error log poisoned".into()))?;
        if v.is_empty() {
            Ok(())
        } else {
            let msg = v.join("; ");
            v.clear();
            Err(RenderError::Gpu(msg))
        }
    }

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
        self.scene.build(&self.model, frame, &mut self.items)?;
        // Opaque, then lines, then translucent; grouped by mesh for instancing.
        self.items.sort_by_key(|it| (it.pass, it.mesh));
        self.instances.clear();
        self.draws.clear();
        for it in &self.items {
            match self.draws.last_mut() {
                Some(d) if d.mesh == it.mesh && d.pass == it.pass => d.instance_count += 1,
                _ => self.draws.push(Draw {
                    mesh: it.mesh,
                    pass: it.pass,
                    first_instance: self.instances.len() as u32,
                    instance_count: 1,
                }),
            }
            self.instances.push(it.inst);
        }
        if self.instances.len() > self.instance_cap {
            self.instance_cap = self.instances.len().next_power_of_two();
            self.instance_buf = create_instance_buffer(&self.device, self.instance_cap);
        }
        if !self.instances.is_empty() {
            self.queue
                .write_buffer(&self.instance_buf, 0, bytemuck::cast_slice(&self.instances));
        }

        let t1 = Instant::now();
        let bg = self.cfg.background;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            let (view, resolve) = match &self.msaa_view {
                Some(m) => (m, Some(&self.color_view)),
                None => (&self.color_view, None),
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
                    view: &self.depth_view,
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
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, self.vertex_buf.slice(..));
            pass.set_vertex_buffer(1, self.instance_buf.slice(..));
            pass.set_index_buffer(self.index_buf.slice(..), wgpu::IndexFormat::Uint32);
            let mut current: Option<Pass> = None;
            for d in &self.draws {
                if current != Some(d.pass) {
                    pass.set_pipeline(match d.pass {
                        Pass::Opaque => &self.opaque,
                        Pass::Lines => &self.lines,
                        Pass::Translucent => &self.translucent,
                    });
                    current = Some(d.pass);
                }
                let m = self.meshes[d.mesh];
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
                texture: &self.color_tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);

        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(format!("waiting for the frame: {e}")))?;
        let mapped = rx
            .recv()
            .map_err(|_| RenderError::Gpu("readback callback never ran".into()))?;
        if let Err(e) = mapped {
            self.take_errors()?;
            return Err(RenderError::Gpu(format!(
                "mapping the readback buffer: {e}"
            )));
        }
        let t2 = Instant::now();
        if img.width() != w || img.height() != h {
            *img = RgbaImage::new(w, h);
        }
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(format!("reading the readback buffer: {e}")))?;
            let row = (w * 4) as usize;
            let dst: &mut [u8] = img;
            for (y, out) in dst.chunks_exact_mut(row).enumerate() {
                let start = y * self.padded_row as usize;
                out.copy_from_slice(&view[start..start + row]);
            }
        }
        self.readback.unmap();
        self.take_errors()?;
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
}

fn create_instance_buffer(device: &wgpu::Device, cap: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("instances"),
        size: (cap * std::mem::size_of::<InstanceRaw>()) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn validate(cfg: &RenderConfig) -> Result<(), RenderError> {
    let bad = |m: String| Err(RenderError::Config(m));
    if cfg.width == 0 || cfg.height == 0 {
        return bad(format!(
            "image size {}x{} must be positive",
            cfg.width, cfg.height
        ));
    }
    if !(cfg.fps.is_finite() && cfg.fps > 0.0) {
        return bad(format!("fps = {} must be positive", cfg.fps));
    }
    if !(cfg.force_scale.is_finite() && cfg.force_scale >= 0.0) {
        return bad(format!("force_scale = {} must be ≥ 0", cfg.force_scale));
    }
    if !(cfg.force_max_length.is_finite() && cfg.force_max_length >= 0.0) {
        return bad(format!(
            "force_max_length = {} must be ≥ 0",
            cfg.force_max_length
        ));
    }
    if cfg.msaa != 1 && cfg.msaa != 4 {
        return bad(format!("msaa = {} must be 1 or 4", cfg.msaa));
    }
    if let Some(r) = cfg.view_radius {
        if !(r.is_finite() && r > 0.0) {
            return bad(format!("view_radius = {r} must be positive"));
        }
    }
    Ok(())
}
