//! The headless wgpu renderer, built in stages: the adapter and device
//! ([`adapter`]), the mesh and instance buffers ([`buffers`]), the pipelines
//! ([`pipeline`]), the render targets and readback buffer ([`targets`]);
//! then each frame is drawn and read back ([`draw`]).

mod adapter;
mod buffers;
mod draw;
mod pipeline;
mod targets;

pub use adapter::AdapterSummary;

use super::camera::Camera;
use super::layout::{frame_layout, FrameLayout, PxRect};
use super::scene::{Item, Scene, ViewStyle};
use super::strip::{Strip, Timeline};
use super::{RenderConfig, RenderError};
use crate::model::Model;
use adapter::Gpu;
use buffers::{InstanceBuffer, MeshBuffers};
use draw::Draw;
use pipeline::{Pipelines, ViewUniforms};
use targets::Targets;

/// Format of the colour target and of the images read back.
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the depth buffer.
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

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

/// Which 3-D view of the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ViewKind {
    /// The whole arm and the plate, from the configured camera.
    Full,
    /// Zoomed on the end effector, looking down, following it.
    Inset,
}

/// One 3-D view: where it goes in the frame, its camera and its draws.
struct View {
    kind: ViewKind,
    rect: PxRect,
    camera: Camera,
    uniforms: ViewUniforms,
    /// This frame's draw calls (ranges of the shared instance buffer).
    draws: Vec<Draw>,
}

/// Off-screen renderer of one model's scene.
///
/// Created once per run ([`Renderer::new`]): it picks the adapter, builds
/// the pipelines, uploads the meshes and allocates the render targets and
/// the readback buffer, so that each [`Renderer::render`] only poses the
/// scene, writes the per-instance transforms into a persistent buffer,
/// draws, and copies the image back.
///
/// A frame holds the full view and, with `inset` (and a frame of at least
/// 480×270 px), beside it an inset looking down on the end effector, which
/// it follows; given the run's [`Timeline`] ([`Renderer::set_timeline`]),
/// with `plots` also a strip of live plots below both, and the force
/// arrows scaled to the run's steady contact force (`force_scale = 0`).
/// The views are drawn in one render pass, each in its viewport.
pub struct Renderer {
    model: Model,
    cfg: RenderConfig,
    scene: Scene,
    gpu: Gpu,
    pipelines: Pipelines,
    meshes: MeshBuffers,
    instances: InstanceBuffer,
    targets: Targets,
    layout: FrameLayout,
    /// The full view first, then the inset if any.
    views: Vec<View>,
    strip: Option<Strip>,
    /// The run's steady contact force, N (from the timeline).
    steady_force: Option<f64>,
    /// The surface's face at rest, world `x`, m (from the timeline).
    surface_rest_x: Option<f64>,
    /// The end effector in the last frame posed, world, m.
    last_ee: Option<nalgebra::Vector3<f64>>,
    /// This frame's instances of one view (kept to reuse the allocation).
    items: Vec<Item>,
    timings: RenderTimings,
}

impl Renderer {
    /// What [`Renderer::new`] would say of `model`'s visuals and of `cfg`,
    /// without a device: every mesh file found and read, the settings in
    /// range. For a command to refuse a render before a long run rather than
    /// after it. Errors: [`RenderError::Config`], [`RenderError::MeshNotFound`],
    /// [`RenderError::MeshRead`].
    pub fn check(model: &Model, cfg: &RenderConfig) -> Result<(), RenderError> {
        cfg.validate()?;
        MeshBuffers::prepare(model, cfg).map(|_| ())
    }

    /// Set up the renderer for `model` with `cfg`.
    ///
    /// Errors: [`RenderError::NoAdapter`] when no adapter exists for
    /// `cfg.backends` (the message says what to install),
    /// [`RenderError::Config`] for bad settings, [`RenderError::Device`] /
    /// [`RenderError::Gpu`] when the adapter fails,
    /// [`RenderError::MeshNotFound`] / [`RenderError::MeshRead`] for a mesh
    /// visual whose file is not found or cannot be read (naming the link,
    /// the filename and every place looked). Never panics on a missing
    /// adapter or a bad mesh file.
    pub fn new(model: &Model, cfg: &RenderConfig) -> Result<Renderer, RenderError> {
        cfg.validate()?;
        // The scene first: a bad mesh file is reported with or without an adapter.
        let (scene, mesh_data) = MeshBuffers::prepare(model, cfg)?;
        let gpu = Gpu::open(cfg)?;
        let meshes = MeshBuffers::upload(&gpu.device, &mesh_data);
        let pipelines = Pipelines::new(&gpu.device, gpu.summary.msaa_samples);
        let targets = Targets::new(&gpu.device, cfg.width, cfg.height, gpu.summary.msaa_samples);
        let instances = InstanceBuffer::new(&gpu.device);
        let mut r = Renderer {
            model: model.clone(),
            cfg: cfg.clone(),
            scene,
            gpu,
            pipelines,
            meshes,
            instances,
            targets,
            layout: frame_layout(cfg.width, cfg.height, false, false),
            views: Vec::new(),
            strip: None,
            steady_force: None,
            surface_rest_x: None,
            last_ee: None,
            items: Vec::new(),
            timings: RenderTimings::default(),
        };
        r.lay_out(None);
        r.gpu.take_errors()?;
        Ok(r)
    }

    /// Give the renderer the run over time: the strip of live plots (with
    /// `plots`) and the scale of the force arrows (with `force_scale = 0`)
    /// come from it. The frame is laid out again.
    pub fn set_timeline(&mut self, timeline: &Timeline) {
        self.steady_force = timeline.steady_force();
        self.surface_rest_x = timeline.surface_rest_x;
        self.lay_out(Some(timeline));
    }

    /// Where the parts of each frame go.
    pub fn layout(&self) -> &FrameLayout {
        &self.layout
    }

    /// Lay the frame out (the strip only with a timeline) and set up its views.
    fn lay_out(&mut self, timeline: Option<&Timeline>) {
        let cfg = &self.cfg;
        self.layout = frame_layout(
            cfg.width,
            cfg.height,
            cfg.inset,
            cfg.plots && timeline.is_some(),
        );
        let full = self.layout.main;
        let camera = Camera::fit(cfg.camera, &self.scene.fit_points(), full.w, full.h);
        let mut views = vec![View {
            kind: ViewKind::Full,
            rect: full,
            uniforms: ViewUniforms::new(&self.gpu.device, &self.pipelines, &camera),
            camera,
            draws: Vec::new(),
        }];
        if let Some(rect) = self.layout.inset {
            let camera = self.inset_camera(self.scene.base.coords, rect);
            views.push(View {
                kind: ViewKind::Inset,
                rect,
                uniforms: ViewUniforms::new(&self.gpu.device, &self.pipelines, &camera),
                camera,
                draws: Vec::new(),
            });
        }
        self.views = views;
        self.strip = match (self.layout.strip, timeline) {
            (Some(rect), Some(tl)) => Some(Strip::new(tl, rect)),
            _ => None,
        };
    }

    /// The inset's camera centred on `ee` (world, m).
    fn inset_camera(&self, ee: nalgebra::Vector3<f64>, rect: PxRect) -> Camera {
        Camera::looking_down_at(
            ee.into(),
            self.cfg.inset_radius,
            (self.scene.ground_z - 0.05, ee.z + 0.5),
            self.cfg.camera == super::CameraKind::Perspective,
            rect.w,
            rect.h,
        )
    }

    /// Radius of the full view's region, m.
    fn full_radius(&self) -> f64 {
        self.cfg.view_radius.unwrap_or(self.scene.reach)
    }

    /// The full view's arrow length per newton, m/N: `force_scale`, or with
    /// 0 the steady contact force's arrow `force_fraction` of the view's
    /// radius (5 m/N without a timeline or contact).
    pub fn force_scale(&self) -> f64 {
        if self.cfg.force_scale > 0.0 {
            return self.cfg.force_scale;
        }
        match self.steady_force {
            Some(f) if f > 0.0 => self.cfg.force_fraction * self.full_radius() / f,
            _ => 5.0,
        }
    }

    /// How `kind` draws markers and arrows: the inset's are the same
    /// fraction of its radius as the full view's of its own.
    fn style(&self, kind: ViewKind) -> ViewStyle {
        let full = ViewStyle {
            size: 1.0,
            force_scale: self.force_scale(),
            force_max: self.cfg.force_max_length,
            arm_alpha: 1.0,
            rest_line: None,
        };
        match kind {
            ViewKind::Full => full,
            ViewKind::Inset => {
                let k = self.cfg.inset_radius / self.full_radius();
                ViewStyle {
                    size: 4.0 * self.cfg.inset_radius,
                    force_scale: full.force_scale * k,
                    force_max: full.force_max * k,
                    arm_alpha: 0.4,
                    rest_line: self.surface_rest_x,
                }
            }
        }
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.gpu.summary
    }

    /// The (fixed) camera of the full view; its pixels are the view's,
    /// which starts at [`FrameLayout::main`]'s corner (the image's, unless
    /// laid out with a timeline and `plots`: then the strip is below it).
    pub fn camera(&self) -> &Camera {
        &self.views[0].camera
    }

    /// The configuration the renderer was built with.
    pub fn config(&self) -> &RenderConfig {
        &self.cfg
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
        let v = &self.views[0];
        v.camera
            .project(p)
            .map(|q| [q[0] + v.rect.x as f64, q[1] + v.rect.y as f64])
    }
}
