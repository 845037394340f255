//! Triangle meshes: the unit primitives every shape is drawn from, and STL /
//! OBJ files for URDF `<mesh>` visuals.

use std::f32::consts::{PI, TAU};
use std::path::Path;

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
    fn push(&mut self, pos: [f32; 3], normal: [f32; 3]) -> u32 {
        self.vertices.push(Vertex { pos, normal });
        (self.vertices.len() - 1) as u32
    }

    fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }

    /// Flat-shaded mesh from a triangle soup; normals from the winding.
    fn from_triangles(tris: &[[[f32; 3]; 3]]) -> MeshData {
        let mut m = MeshData::default();
        for t in tris {
            let e1 = sub(t[1], t[0]);
            let e2 = sub(t[2], t[0]);
            let n = normalize(cross(e1, e2));
            let a = m.push(t[0], n);
            let b = m.push(t[1], n);
            let c = m.push(t[2], n);
            m.tri(a, b, c);
        }
        m
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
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

/// Read an STL (binary or ASCII) or Wavefront OBJ file as a flat-shaded mesh
/// in the file's own units (the URDF `scale` is applied by the caller).
pub(crate) fn load_mesh_file(path: &Path) -> Result<MeshData, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let tris = match ext.as_str() {
        "stl" => parse_stl(&bytes)?,
        "obj" => parse_obj(&String::from_utf8_lossy(&bytes))?,
        other => {
            return Err(format!(
                "unsupported mesh format '.{other}' (STL and OBJ are supported)"
            ))
        }
    };
    if tris.is_empty() {
        return Err("mesh has no triangles".to_string());
    }
    Ok(MeshData::from_triangles(&tris))
}

fn parse_stl(bytes: &[u8]) -> Result<Vec<[[f32; 3]; 3]>, String> {
    let binary_len = |n: usize| 84 + 50 * n;
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == binary_len(n) {
            let f =
                |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
            return Ok((0..n)
                .map(|i| {
                    let o = 84 + 50 * i + 12;
                    let v = |k: usize| [f(o + 12 * k), f(o + 12 * k + 4), f(o + 12 * k + 8)];
                    [v(0), v(1), v(2)]
                })
                .collect());
        }
    }
    let text = String::from_utf8_lossy(bytes);
    if !text.trim_start().starts_with("solid") {
        return Err("not a binary STL (size mismatch) nor an ASCII STL".to_string());
    }
    let mut verts = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        if it.next() == Some("vertex") {
            let c: Vec<f32> = it.filter_map(|s| s.parse().ok()).collect();
            if c.len() != 3 {
                return Err(format!("bad STL vertex line '{}'", line.trim()));
            }
            verts.push([c[0], c[1], c[2]]);
        }
    }
    if verts.len() % 3 != 0 {
        return Err("ASCII STL vertex count is not a multiple of 3".to_string());
    }
    Ok(verts.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

fn parse_obj(text: &str) -> Result<Vec<[[f32; 3]; 3]>, String> {
    let mut pos: Vec<[f32; 3]> = Vec::new();
    let mut tris = Vec::new();
    for (lineno, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it.take(3).filter_map(|s| s.parse().ok()).collect();
                if c.len() != 3 {
                    return Err(format!("line {}: bad vertex", lineno + 1));
                }
                pos.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| format!("line {}: bad face index '{tok}'", lineno + 1))?;
                    let i = if i < 0 { pos.len() as i64 + i } else { i - 1 };
                    if i < 0 || i as usize >= pos.len() {
                        return Err(format!("line {}: face index out of range", lineno + 1));
                    }
                    idx.push(i as usize);
                }
                for k in 1..idx.len().saturating_sub(1) {
                    tris.push([pos[idx[0]], pos[idx[k]], pos[idx[k + 1]]]);
                }
            }
            _ => {}
        }
    }
    Ok(tris)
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

    #[test]
    fn stl_and_obj() {
        let mut bin = vec![0u8; 80];
        bin.extend_from_slice(&1u32.to_le_bytes());
        for v in [
            0.0f32, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin.extend_from_slice(&[0, 0]);
        assert_eq!(
            parse_stl(&bin).unwrap(),
            vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]
        );
        let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert_eq!(parse_stl(ascii.as_bytes()).unwrap().len(), 1);
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\n";
        assert_eq!(parse_obj(obj).unwrap().len(), 2);
        assert!(parse_obj("v 0 0 0\nf 1 2 3\n").is_err());
    }
}
