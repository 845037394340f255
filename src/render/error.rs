//! The renderer's one error type.

use crate::config::InvalidSetting;
use crate::model::Unresolved;

/// What went wrong while rendering or writing frames.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// A setting is out of range or malformed ([`RenderConfig::validate`]'s
    /// checks, and the adapter's texture size limit), or `$WGPU_BACKEND`
    /// names an unknown backend.
    ///
    /// [`RenderConfig::validate`]: super::RenderConfig::validate
    #[error("invalid render configuration: {0}")]
    Config(#[from] InvalidSetting),
    /// A mesh visual's file was not found (or its filename is not a form
    /// adpsim reads); `why` lists every place looked.
    #[error("link `{link}`: mesh `{filename}`: {why}")]
    MeshNotFound {
        /// The URDF link the visual belongs to.
        link: String,
        /// The `<mesh filename>` as the URDF writes it.
        filename: String,
        /// Why: every place looked ([`Unresolved::looked`]), or what is
        /// wrong with the filename.
        why: Unresolved,
    },
    /// A mesh visual's file was found but cannot be read as a mesh.
    #[error("link `{link}`: mesh `{filename}` ({}): {message}", path.display())]
    MeshRead {
        /// The URDF link the visual belongs to.
        link: String,
        /// The `<mesh filename>` as the URDF writes it.
        filename: String,
        /// The file it resolved to.
        path: std::path::PathBuf,
        /// What is wrong with it (unreadable, unknown format, malformed, no
        /// triangles).
        message: String,
    },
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
    /// [`FrameSink::finish`](super::FrameSink::finish)) or panicked.
    #[error("frame sink worker stopped: {0}")]
    Sink(String),
}

impl RenderError {
    /// An [`Io`](RenderError::Io) error about `path`.
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RenderError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
