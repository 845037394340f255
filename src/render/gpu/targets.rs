//! Fourth stage: the textures a frame is drawn into and the buffer it is
//! read back through, allocated once for the image size.

use super::{COLOR_FORMAT, DEPTH_FORMAT};

/// The render targets and the readback buffer.
pub(super) struct Targets {
    /// Single-sampled colour: drawn into directly, or the MSAA resolve target.
    pub color_tex: wgpu::Texture,
    /// View of `color_tex`.
    pub color_view: wgpu::TextureView,
    /// Multisampled colour, when MSAA is on.
    pub msaa_view: Option<wgpu::TextureView>,
    /// Depth buffer, as many samples as the colour target drawn into.
    pub depth_view: wgpu::TextureView,
    /// `padded_row × height` bytes, mapped to copy the image out.
    pub readback: wgpu::Buffer,
    /// Bytes per image row in `readback`: `4 · width` rounded up to wgpu's
    /// copy alignment.
    pub padded_row: u32,
}

impl Targets {
    /// Targets for `width × height` images drawn with `samples` MSAA samples.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, samples: u32) -> Targets {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, sample_count, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color_tex = texture(
            "color",
            1,
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let color_view = color_tex.create_view(&Default::default());
        let msaa_view = (samples > 1).then(|| {
            texture(
                "color-msaa",
                samples,
                COLOR_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        });
        let depth_view = texture(
            "depth",
            samples,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Targets {
            color_tex,
            color_view,
            msaa_view,
            depth_view,
            readback,
            padded_row,
        }
    }
}
