//! First stage: which backends, which adapter, and the device on it.

use super::{COLOR_FORMAT, DEPTH_FORMAT};
use crate::config::InvalidSetting;
use crate::render::config::{parse_backends, Backend, BackendChoice};
use crate::render::{RenderConfig, RenderError};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// The graphics adapter a [`Renderer`](super::Renderer) uses, for logs and
/// `summary.json`.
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

/// The opened device, its queue, and the validation errors it reports.
pub(super) struct Gpu {
    /// The device every resource is created on.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What was opened, MSAA sample count included.
    pub summary: AdapterSummary,
    /// Uncaptured errors, collected by the device's callback (which may run
    /// on any thread) and turned into a [`RenderError::Gpu`] by
    /// [`take_errors`](Gpu::take_errors).
    errors: Arc<Mutex<Vec<String>>>,
}

impl Gpu {
    /// Pick the best adapter for `cfg.backends`, check that it can draw
    /// `cfg`'s images, choose the MSAA sample count and open a device.
    pub fn open(cfg: &RenderConfig) -> Result<Gpu, RenderError> {
        let (backends, backends_text) = requested_backends(&cfg.backends)?;
        let adapter = select_adapter(backends, backends_text)?;
        check_image_size(&adapter, cfg)?;
        let samples = msaa_samples(&adapter, cfg.msaa);
        let info = adapter.get_info();
        let (device, queue) = open_device(&adapter, &info)?;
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
        Ok(Gpu {
            device,
            queue,
            summary,
            errors,
        })
    }

    /// The errors the device reported since the last call, as one
    /// [`RenderError::Gpu`]; `Ok` if there were none.
    pub fn take_errors(&self) -> Result<(), RenderError> {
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
}

/// wgpu's flags for the `backends` setting (`auto`: `$WGPU_BACKEND`, else
/// all), and the setting as resolved, for the no-adapter message.
fn requested_backends(setting: &str) -> Result<(wgpu::Backends, String), RenderError> {
    let mut text = setting.trim().to_ascii_lowercase();
    let mut choice = parse_backends("backends", setting)?;
    if choice == BackendChoice::Auto {
        let env = std::env::var("WGPU_BACKEND")
            .ok()
            .map(|v| v.trim().to_ascii_lowercase())
            .filter(|v| !v.is_empty());
        (choice, text) = match env {
            Some(v) => (parse_backends("WGPU_BACKEND", &v)?, v),
            None => (BackendChoice::All, "all".to_string()),
        };
    }
    let flags = match choice {
        BackendChoice::Auto | BackendChoice::All => wgpu::Backends::all(),
        BackendChoice::Only(list) => list.iter().fold(wgpu::Backends::empty(), |b, n| {
            b | match n {
                Backend::Vulkan => wgpu::Backends::VULKAN,
                Backend::Gl => wgpu::Backends::GL,
                Backend::Metal => wgpu::Backends::METAL,
                Backend::Dx12 => wgpu::Backends::DX12,
            }
        }),
    };
    Ok((flags, text))
}

fn new_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends;
    wgpu::Instance::new(desc)
}

/// The best adapter on `backends` ([`rank`]); when there is none, the error
/// lists what other backends would offer.
fn select_adapter(backends: wgpu::Backends, text: String) -> Result<wgpu::Adapter, RenderError> {
    let instance = new_instance(backends);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
    adapters.sort_by_key(|a| rank(&a.get_info()));
    match adapters.into_iter().next() {
        Some(a) => Ok(a),
        None => Err(RenderError::NoAdapter {
            backends: text,
            found: adapters_elsewhere(backends),
        }),
    }
}

/// `" (available on other backends: …)"` when `backends` is not all of
/// them and other backends have adapters; empty otherwise.
fn adapters_elsewhere(backends: wgpu::Backends) -> String {
    if backends == wgpu::Backends::all() {
        return String::new();
    }
    let all = wgpu::Backends::all();
    let others = pollster::block_on(new_instance(all).enumerate_adapters(all));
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

/// The image must fit in one of the adapter's 2-D textures.
fn check_image_size(adapter: &wgpu::Adapter, cfg: &RenderConfig) -> Result<(), RenderError> {
    let max = adapter.limits().max_texture_dimension_2d;
    let expected = format!("≤ {max} pixels (the adapter's largest texture)");
    for (key, v) in [("width", cfg.width), ("height", cfg.height)] {
        if v > max {
            return Err(InvalidSetting::new(key, v, expected).into());
        }
    }
    Ok(())
}

/// 4 where asked for and both target formats support it, else 1.
fn msaa_samples(adapter: &wgpu::Adapter, msaa: u32) -> u32 {
    let c = adapter.get_texture_format_features(COLOR_FORMAT).flags;
    let d = adapter.get_texture_format_features(DEPTH_FORMAT).flags;
    if msaa >= 4 && c.sample_count_supported(4) && d.sample_count_supported(4) {
        4
    } else {
        1
    }
}

/// A device with the adapter's full limits (large images need them).
fn open_device(
    adapter: &wgpu::Adapter,
    info: &wgpu::AdapterInfo,
) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("adpsim-render"),
        required_features: wgpu::Features::empty(),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| RenderError::Device {
        adapter: info.name.clone(),
        message: e.to_string(),
    })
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
