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
use super::scene::{Item, Scene};
use super::{RenderConfig, RenderError};
use crate::model::Model;
use adapter::Gpu;
use buffers::{InstanceBuffer, MeshBuffers};
use draw::Draw;
use pipeline::Pipelines;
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

/// Off-screen renderer of one model's scene.
///
/// Created once per run ([`Renderer::new`]): it picks the adapter, builds
/// the pipelines, uploads the meshes and allocates the render targets and
/// the readback buffer, so that each [`Renderer::render`] only poses the
/// scene, writes the per-instance transforms into a persistent buffer,
/// draws, and copies the image back.
pub struct Renderer {
    model: Model,
    cfg: RenderConfig,
    scene: Scene,
    camera: Camera,
    gpu: Gpu,
    pipelines: Pipelines,
    meshes: MeshBuffers,
    instances: InstanceBuffer,
    targets: Targets,
    /// This frame's instances, sorted into draws (kept to reuse the allocation).
    items: Vec<Item>,
    /// This frame's draw calls.
    draws: Vec<Draw>,
    timings: RenderTimings,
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
        cfg.validate()?;
        let gpu = Gpu::open(cfg)?;
        let (scene, meshes) = MeshBuffers::for_scene(&gpu.device, model, cfg);
        let camera = Camera::fit(cfg.camera, &scene.fit_points(), cfg.width, cfg.height);
        let pipelines = Pipelines::new(&gpu.device, &camera, gpu.summary.msaa_samples);
        let targets = Targets::new(&gpu.device, cfg.width, cfg.height, gpu.summary.msaa_samples);
        let instances = InstanceBuffer::new(&gpu.device);
        let r = Renderer {
            model: model.clone(),
            cfg: cfg.clone(),
            scene,
            camera,
            gpu,
            pipelines,
            meshes,
            instances,
            targets,
            items: Vec::new(),
            draws: Vec::new(),
            timings: RenderTimings::default(),
        };
        r.gpu.take_errors()?;
        Ok(r)
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.gpu.summary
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
}
