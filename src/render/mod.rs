//! Off-screen rendering of a run: frames as images, PNG files and H.264/MP4 video.
//!
//! The settings ([`RenderConfig`], [`CameraKind`]) are always compiled, so a
//! scenario's `[render]` section is read and checked by any build; the
//! renderer itself needs the cargo feature `render` (wgpu, openh264, image).
//! Nothing here opens a window or needs a display: [`Renderer`] draws into a
//! wgpu texture and reads it back. On a machine without a GPU it uses Mesa's
//! software rasteriser (llvmpipe) through wgpu's GL (EGL) or Vulkan
//! (lavapipe) backend; [`Renderer::adapter`] says which adapter was used.
//!
//! - [`Renderer`]: the scene for one [`Model`](crate::model::Model) — its
//!   visuals posed by forward kinematics, the contact plate, markers for the
//!   desired point `x_d` ([`X_D_COLOR`], green) and the modified reference
//!   `x_r` ([`X_R_COLOR`], magenta), the sensed force as an arrow
//!   ([`FORCE_COLOR`], yellow), a ground grid (0.1 m lines just below the
//!   model) and a text overlay — rendered for a
//!   [`FrameState`] into an [`image::RgbaImage`]. The markers, the arrow
//!   and a dot at the end-effector point are drawn over the arm, never
//!   hidden in it. URDF `<mesh>` visuals (STL, OBJ, COLLADA) are read with
//!   the `mesh-loader` crate; one whose file cannot be found or read is an
//!   error naming the link, the filename and every place looked
//!   ([`RenderError::MeshNotFound`], [`RenderError::MeshRead`];
//!   [`Renderer::check`] says so without a device).
//! - The frame ([`frame_layout`]): the full view and, beside it, an inset
//!   looking down on the end effector and following it (the contact in
//!   millimetres, the surface's face at rest marked); given the run's
//!   [`Timeline`] ([`Renderer::set_timeline`]), a strip of live plots of
//!   `F_x` and `x − x_r` below, with a cursor at the frame's time, and force
//!   arrows scaled so that the run's steady contact force spans a fixed
//!   fraction of each view (a scale bar in each view says how long a round
//!   force is).
//! - [`VideoWriter`]: RGBA frames → H.264 (openh264, YUV 4:2:0) → MP4 (`avc1`,
//!   moov before mdat), written under a temporary name and renamed on
//!   [`VideoWriter::finish`].
//! - [`FrameSink`]: PNG writing and/or video encoding on a second thread fed
//!   through a bounded channel, so they overlap with the simulation.
//! - [`use_private_runtime_dir`]: keeps Mesa's Wayland probe off stderr on
//!   machines without `XDG_RUNTIME_DIR`; for `main`, before threads start.
//!
//! Conventions: world frame = the URDF root frame, SI units (m, N, s);
//! colours are RGBA in 0–1, written to the image as given (no sRGB
//! conversion), so a background of `[0.5, 0.5, 0.5, 1]` reads back as
//! `(128, 128, 128, 255)`.

mod config;
mod runtime_dir;

pub use config::{CameraKind, RenderConfig, BACKEND_NAMES};
pub use runtime_dir::{use_private_runtime_dir, UNCREATABLE_RUNTIME_DIR};

#[cfg(feature = "render")]
mod camera;
#[cfg(feature = "render")]
mod error;
#[cfg(feature = "render")]
mod gpu;
#[cfg(feature = "render")]
mod layout;
#[cfg(feature = "render")]
mod mesh;
#[cfg(feature = "render")]
mod mesh_file;
#[cfg(feature = "render")]
mod overlay;
#[cfg(feature = "render")]
mod scene;
#[cfg(feature = "render")]
mod sink;
#[cfg(feature = "render")]
mod strip;
#[cfg(feature = "render")]
mod video;

#[cfg(feature = "render")]
pub use camera::Camera;
#[cfg(feature = "render")]
pub use error::RenderError;
#[cfg(feature = "render")]
pub use gpu::{AdapterSummary, RenderTimings, Renderer};
#[cfg(feature = "render")]
pub use layout::{frame_layout, FrameLayout, PxRect, MIN_COMPOSED};
#[cfg(feature = "render")]
pub use overlay::draw_text;
#[cfg(feature = "render")]
pub use scene::{FrameState, FORCE_COLOR, X_D_COLOR, X_R_COLOR};
#[cfg(feature = "render")]
pub use sink::{FrameSink, SinkSummary, DEFAULT_SINK_CAPACITY};
#[cfg(feature = "render")]
pub use strip::Timeline;
#[cfg(feature = "render")]
pub use video::{VideoInfo, VideoWriter};
