//! Triangle meshes: the unit primitives every shape is drawn from (mesh
//! files for URDF `<mesh>` visuals are read in `mesh_file.rs`).

use std::f32::consts::{PI, TAU};

/// One vertex: position and outward unit normal, in the mesh's own frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Vertex {
    /// Position, mesh frame.
    pub pos: [f32; 3],
    /// Outward unit normal, mesh frame.
    pub normal: [f32; 3],
}

/// An indexed triangle list, counter-clockwise seen from outside.
#[derive(Debug, Clone, Default)]
pub(crate) struct MeshData {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices into `vertices` per triangle.
    pub indices: Vec<u32>,
}

impl MeshData {
    pub(super) fn push(&mut self, pos: [f32; 3], normal: [f32; 3]) -> u32 {
        self.vertices.push(Vertex { pos, normal });
        (self.vertices.len() - 1) as u32
    }

    pub(super) fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }
}

pub(super) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(super) fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(super) fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// Unit cube centred at the origin, side 1.
pub(crate) fn cube() -> MeshData {
    let mut m = MeshData::default();
    // For each axis and sign: a face with normal n and two in-plane axes u, v
    // such that u × v = n (counter-clockwise seen from outside).
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut n = [0.0; 3];
            n[axis] = sign;
            let mut u = [0.0; 3];
            u[(axis + 1) % 3] = 1.0;
            let mut v = [0.0; 3];
            v[(axis + 2) % 3] = sign;
            let corner = |a: f32, b: f32| {
                [
                    0.5 * n[0] + a * u[0] + b * v[0],
                    0.5 * n[1] + a * u[1] + b * v[1],
                    0.5 * n[2] + a * u[2] + b * v[2],
                ]
            };
            let i0 = m.push(corner(-0.5, -0.5), n);
            let i1 = m.push(corner(0.5, -0.5), n);
            let i2 = m.push(corner(0.5, 0.5), n);
            let i3 = m.push(corner(-0.5, 0.5), n);
            m.tri(i0, i1, i2);
            m.tri(i0, i2, i3);
        }
    }
    m
}

/// Cylinder of radius 1 along z, `z ∈ [−0.5, 0.5]`, with caps.
pub(crate) fn cylinder(segments: u32) -> MeshData {
    let mut m = MeshData::default();
    let ring = |k: u32| {
        let a = k as f32 / segments as f32 * TAU;
        (a.cos(), a.sin())
    };
    // Side.
    let base = m.vertices.len() as u32;
    for k in 0..=segments {
        let (c, s) = ring(k);
        m.push([c, s, -0.5], [c, s, 0.0]);
        m.push([c, s, 0.5], [c, s, 0.0]);
    }
    for k in 0..segments {
        let b0 = base + 2 * k;
        let t0 = b0 + 1;
        let b1 = b0 + 2;
        let t1 = b0 + 3;
        m.tri(b0, b1, t1);
        m.tri(b0, t1, t0);
    }
    // Caps.
    for (z, nz) in [(0.5f32, 1.0f32), (-0.5, -1.0)] {
        let centre = m.push([0.0, 0.0, z], [0.0, 0.0, nz]);
        let first = m.vertices.len() as u32;
        for k in 0..=segments {
            let (c, s) = ring(k);
            m.push([c, s, z], [0.0, 0.0, nz]);
        }
        for k in 0..segments {
            if nz > 0.0 {
                m.tri(centre, first + k, first + k + 1);
            } else {
                m.tri(centre, first + k + 1, first + k);
            }
        }
    }
    m
}

/// Sphere of radius 1 centred at the origin.
pub(crate) fn sphere(stacks: u32, slices: u32) -> MeshData {
    let mut m = MeshData::default();
    for i in 0..=stacks {
        let theta = i as f32 / stacks as f32 * PI; // from +z down to −z
        let (st, ct) = theta.sin_cos();
        for j in 0..=slices {
            let phi = j as f32 / slices as f32 * TAU;
            let (sp, cp) = phi.sin_cos();
            let p = [st * cp, st * sp, ct];
            m.push(p, p);
        }
    }
    let row = slices + 1;
    for i in 0..stacks {
        for j in 0..slices {
            let a = i * row + j; // upper
            let b = a + row; // lower
            if i != 0 {
                m.tri(a, b, a + 1);
            }
            if i != stacks - 1 {
                m.tri(a + 1, b, b + 1);
            }
        }
    }
    m
}

/// Cone with its base (radius 1) at `z = 0` and apex at `z = 1`, with a base cap.
pub(crate) fn cone(segments: u32) -> MeshData {
    let mut m = MeshData::default();
    let k_n = 1.0 / 2.0f32.sqrt(); // side normal: (cos, sin, 1)/√2
    for k in 0..segments {
        let a0 = k as f32 / segments as f32 * TAU;
        let a1 = (k + 1) as f32 / segments as f32 * TAU;
        let am = 0.5 * (a0 + a1);
        let p0 = m.push(
            [a0.cos(), a0.sin(), 0.0],
            [a0.cos() * k_n, a0.sin() * k_n, k_n],
        );
        let p1 = m.push(
            [a1.cos(), a1.sin(), 0.0],
            [a1.cos() * k_n, a1.sin() * k_n, k_n],
        );
        let apex = m.push([0.0, 0.0, 1.0], [am.cos() * k_n, am.sin() * k_n, k_n]);
        m.tri(p0, p1, apex);
    }
    let centre = m.push([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
    let first = m.vertices.len() as u32;
    for k in 0..=segments {
        let a = k as f32 / segments as f32 * TAU;
        m.push([a.cos(), a.sin(), 0.0], [0.0, 0.0, -1.0]);
    }
    for k in 0..segments {
        m.tri(centre, first + k + 1, first + k);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle is counter-clockwise seen from outside: its geometric
    /// normal agrees with the vertex normals.
    fn check_winding(m: &MeshData, name: &str) {
        assert!(!m.indices.is_empty());
        for t in m.indices.chunks(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.vertices[i as usize]);
            let n = cross(sub(b.pos, a.pos), sub(c.pos, a.pos));
            let avg = [
                a.normal[0] + b.normal[0] + c.normal[0],
                a.normal[1] + b.normal[1] + c.normal[1],
                a.normal[2] + b.normal[2] + c.normal[2],
            ];
            let d = n[0] * avg[0] + n[1] * avg[1] + n[2] * avg[2];
            assert!(d > 0.0, "{name}: triangle {t:?} wound inwards");
        }
    }

    #[test]
    fn primitives_wind_outwards() {
        check_winding(&cube(), "cube");
        check_winding(&cylinder(16), "cylinder");
        check_winding(&sphere(8, 12), "sphere");
        check_winding(&cone(16), "cone");
    }
}
