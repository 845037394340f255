//! Off-screen rendering of a run: frames as images, PNG files and H.264/MP4 video.
//!
//! Enabled by the cargo feature `render`. Nothing here opens a window or needs
//! a display: [`Renderer`] draws into a wgpu texture and reads it back. On a
//! machine without a GPU it uses Mesa's software rasteriser (llvmpipe) through
//! wgpu's GL (EGL) or Vulkan (lavapipe) backend; [`Renderer::adapter`] says
//! which adapter was used.
//!
//! - [`Renderer`]: the scene for one [`Model`](crate::model::Model) — its
//!   visuals posed by forward kinematics, the contact plate, markers for the
//!   desired point `x_d` ([`X_D_COLOR`], green) and the modified reference
//!   `x_r` ([`X_R_COLOR`], magenta), the sensed force as an arrow
//!   ([`FORCE_COLOR`], yellow), a ground grid (0.1 m lines just below the
//!   model) and a text overlay — rendered for a
//!   [`FrameState`] into an [`image::RgbaImage`].
//! - [`VideoWriter`]: RGBA frames → H.264 (openh264, YUV 4:2:0) → MP4 (`avc1`,
//!   moov before mdat), written under a temporary name and renamed on
//!   [`VideoWriter::finish`].
//! - [`FrameSink`]: PNG writing and/or video encoding on a second thread fed
//!   through a bounded channel, so they overlap with the simulation.
//!
//! Conventions: world frame = the URDF root frame, SI units (m, N, s);
//! colours are RGBA in 0–1, written to the image as given (no sRGB
//! conversion), so a background of `[0.5, 0.5, 0.5, 1]` reads back as
//! `(128, 128, 128, 255)`.

mod camera;
mod gpu;
mod mesh;
mod overlay;
mod scene;
mod sink;
mod video;

pub use camera::Camera;
pub use gpu::{RenderTimings, Renderer};
pub use overlay::draw_text;
pub use scene::{FORCE_COLOR, X_D_COLOR, X_R_COLOR};
pub use sink::{FrameSink, SinkSummary, DEFAULT_SINK_CAPACITY};
pub use video::{VideoInfo, VideoWriter};

use serde::{Deserialize, Serialize};

/// Which camera the renderer uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraKind {
    /// Perspective view from above and in front of the arm — from the side it
    /// reaches towards in the task (`+x`, `+y`, `+z` of the base), looking
    /// back at the base, so the end effector's outer half and the plate's
    /// `+x` face are in view — framing the whole workspace (a disc of the
    /// arm's reach around its base) and the contact plate. World `+x` points
    /// to the left of the image. The default.
    #[default]
    Perspective,
    /// Orthographic view straight down the `−z` axis: world `+x` to the right
    /// of the image, `+y` up, framing the same region.
    TopDown,
}

/// Settings of the renderer and of the frames it writes.
///
/// Every field has a default, so an empty JSON object `{}` is a valid
/// configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Image width, pixels. Default 1280. Must be even for video output.
    pub width: u32,
    /// Image height, pixels. Default 720. Must be even for video output.
    pub height: u32,
    /// Frames per second of simulated time (frame spacing `1/fps` s), also
    /// the video's frame rate. Default 50.
    pub fps: f64,
    /// Camera: `"perspective"` (default) or `"top_down"`.
    pub camera: CameraKind,
    /// Length of the force arrow per newton of sensed force, m/N. Default 5
    /// (forces here are ~0.01–0.05 N).
    pub force_scale: f64,
    /// Longest force arrow drawn, m; longer ones are clipped to this. Default 0.4.
    pub force_max_length: f64,
    /// Graphics backends to try: `"auto"` (default: `$WGPU_BACKEND` if set,
    /// else all), `"all"`, or a comma list of `vulkan`/`vk`, `gl`/`gles`/
    /// `opengl`, `metal`, `dx12`. The best adapter found is used (a real GPU
    /// before a software one, Vulkan before GL).
    pub backends: String,
    /// Background (clear) colour, RGBA 0–1; alpha is ignored (images are
    /// opaque). Default `[0.96, 0.97, 0.99, 1]`.
    pub background: [f32; 4],
    /// Draw the text overlay (time and force) in the top-left corner. Default true.
    pub overlay: bool,
    /// Multisample anti-aliasing samples: 1 or 4. Default 4 (falls back to 1
    /// where the adapter lacks 4×).
    pub msaa: u32,
    /// Extent of the contact plate along world `y`, `[min, max]`, m. Default `[0, 1]`.
    pub surface_y: [f64; 2],
    /// Extent of the contact plate along world `z`, `[min, max]`, m. Default `[-0.1, 0.1]`.
    pub surface_z: [f64; 2],
    /// Thickness of the plate behind its face (towards `−x`), m. Default 0.02.
    pub surface_thickness: f64,
    /// Plate colour, RGBA 0–1; alpha below 1 draws it translucent. Default
    /// `[0.72, 0.74, 0.78, 0.55]`.
    pub surface_color: [f32; 4],
    /// Centre of the region the camera keeps in frame, world, m. Default
    /// `None`: the arm's base (first joint origin).
    pub view_center: Option<[f64; 3]>,
    /// Radius of the region the camera keeps in frame, m. Default `None`: the
    /// arm's reach (sum of link lengths), plus the plate.
    pub view_radius: Option<f64>,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            fps: 50.0,
            camera: CameraKind::Perspective,
            force_scale: 5.0,
            force_max_length: 0.4,
            backends: "auto".to_string(),
            background: [0.96, 0.97, 0.99, 1.0],
            overlay: true,
            msaa: 4,
            surface_y: [0.0, 1.0],
            surface_z: [-0.1, 0.1],
            surface_thickness: 0.02,
            surface_color: [0.72, 0.74, 0.78, 0.55],
            view_center: None,
            view_radius: None,
        }
    }
}

/// What one frame shows: the state of the run at time `t`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameState {
    /// Simulated time, s (shown in the overlay).
    pub t: f64,
    /// Joint positions, rad; length = the model's number of joints.
    pub q: Vec<f64>,
    /// Position of the plate's face along world `x`, m (its normal is `+x`);
    /// `None`: no plate drawn.
    pub surface_x: Option<f64>,
    /// Desired end-effector point `x_d`, world, m; `None`: no marker.
    pub x_d: Option<[f64; 3]>,
    /// Modified reference `x_r`, world, m; `None`: no marker.
    pub x_r: Option<[f64; 3]>,
    /// Sensed contact force at the end effector, world, N; drawn as an arrow
    /// from the end effector, `force_scale` m/N long.
    pub force: [f64; 3],
}

/// The graphics adapter a [`Renderer`] uses, for logs and `summary.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AdapterSummary {
    /// Adapter name, e.g. `"llvmpipe (LLVM 15.0.6, 256 bits)"`.
    pub name: String,
    /// Backend: `"vulkan"`, `"gl"`, `"metal"`, `"dx12"`, …
    pub backend: String,
    /// Device type: `"cpu"` (software rasteriser), `"discrete_gpu"`,
    /// `"integrated_gpu"`, `"virtual_gpu"` or `"other"`.
    pub device_type: String,
    /// Driver name as reported by the backend (may be empty).
    pub driver: String,
    /// Driver version / details as reported by the backend (may be empty).
    pub driver_info: String,
    /// MSAA sample count in use (1 or 4).
    pub msaa_samples: u32,
}

/// What went wrong while rendering or writing frames.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter for the requested backends.
    #[error(
        "no graphics adapter found for backends '{backends}'{found}. Rendering needs a GPU driver or \
         Mesa's software rasteriser: on Debian/Ubuntu `apt-get install libegl1 libgl1-mesa-dri` \
         (GL backend) or `apt-get install mesa-vulkan-drivers` (Vulkan backend); or choose other \
         backends (`backends = \"all\"`, or unset WGPU_BACKEND)"
    )]
    NoAdapter {
        /// The backends that were asked for.
        backends: String,
        /// Adapters seen on other backends, if any, as `" (available: …)"`.
        found: String,
    },
    /// The adapter refused to create a device.
    #[error("could not create a device on adapter '{adapter}': {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The backend's message.
        message: String,
    },
    /// A GPU operation failed (validation error, lost device, failed readback).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A setting is out of range or malformed.
    #[error("invalid render configuration: {0}")]
    Config(String),
    /// The frame state does not fit the model (e.g. wrong number of joints).
    #[error("invalid frame state: {0}")]
    Frame(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("PNG {path}: {message}")]
    Png {
        /// The file.
        path: String,
        /// The encoder's message.
        message: String,
    },
    /// H.264 encoding or MP4 muxing failed.
    #[error("video {path}: {message}")]
    Video {
        /// The output file.
        path: String,
        /// What failed.
        message: String,
    },
    /// The frame sink's worker thread stopped (after an error, reported by
    /// [`FrameSink::finish`]) or panicked.
    #[error("frame sink worker stopped: {0}")]
    Sink(String),
}

impl RenderError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RenderError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
