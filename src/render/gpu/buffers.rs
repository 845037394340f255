//! Second stage: the scene's meshes in one vertex and one index buffer, and
//! the per-instance buffer each frame's transforms are written into.

use crate::model::Model;
use crate::render::mesh::{self, MeshData, Vertex};
use crate::render::scene::{InstanceRaw, Scene};
use crate::render::{RenderConfig, RenderError};
use wgpu::util::DeviceExt;

/// Where one mesh lies in the shared buffers.
#[derive(Debug, Clone, Copy)]
pub(super) struct MeshRange {
    /// First index in the index buffer.
    pub first_index: u32,
    /// Number of indices.
    pub index_count: u32,
    /// Offset added to each index: the mesh's first vertex.
    pub base_vertex: i32,
}

/// Every mesh of the scene, uploaded once.
pub(super) struct MeshBuffers {
    /// Every mesh's vertices, one after the other.
    pub vertex: wgpu::Buffer,
    /// Every mesh's indices, relative to its own first vertex.
    pub index: wgpu::Buffer,
    /// Indexed by the scene's mesh slots.
    pub ranges: Vec<MeshRange>,
}

impl MeshBuffers {
    /// Prepare the scene of `model` — the built-in primitives in their fixed
    /// slots, then the model's mesh files — on the CPU, before any device
    /// exists. Errors: a mesh file not found or unreadable ([`Scene::new`]).
    pub fn prepare(
        model: &Model,
        cfg: &RenderConfig,
    ) -> Result<(Scene, Vec<MeshData>), RenderError> {
        let mut mesh_data: Vec<MeshData> = vec![
            mesh::cube(),
            mesh::cylinder(32),
            mesh::sphere(16, 24),
            mesh::cone(24),
        ];
        let scene = Scene::new(model, cfg, &mut mesh_data)?;
        Ok((scene, mesh_data))
    }

    /// Concatenate `meshes` into one vertex and one index buffer.
    pub fn upload(device: &wgpu::Device, meshes: &[MeshData]) -> MeshBuffers {
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut ranges = Vec::new();
        for m in meshes {
            ranges.push(MeshRange {
                first_index: indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: vertices.len() as i32,
            });
            vertices.extend_from_slice(&m.vertices);
            indices.extend_from_slice(&m.indices);
        }
        let vertex = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        MeshBuffers {
            vertex,
            index,
            ranges,
        }
    }
}

/// Instances allocated for at first; the buffer grows to the next power of
/// two when a frame needs more.
const INITIAL_INSTANCES: usize = 256;

/// The per-instance vertex buffer and this frame's instances.
pub(super) struct InstanceBuffer {
    /// Per-instance vertex buffer (slot 1).
    pub buf: wgpu::Buffer,
    /// Instances `buf` holds.
    cap: usize,
    /// This frame's instances, in draw order.
    pub data: Vec<InstanceRaw>,
}

impl InstanceBuffer {
    /// A buffer for `INITIAL_INSTANCES` instances.
    pub fn new(device: &wgpu::Device) -> InstanceBuffer {
        InstanceBuffer {
            buf: create_instance_buffer(device, INITIAL_INSTANCES),
            cap: INITIAL_INSTANCES,
            data: Vec::new(),
        }
    }

    /// Copy `data` to the adapter, growing the buffer first if needed.
    pub fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) {
        if self.data.len() > self.cap {
            self.cap = self.data.len().next_power_of_two();
            self.buf = create_instance_buffer(device, self.cap);
        }
        if !self.data.is_empty() {
            queue.write_buffer(&self.buf, 0, bytemuck::cast_slice(&self.data));
        }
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
