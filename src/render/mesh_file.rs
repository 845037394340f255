//! Mesh files of URDF `<mesh>` visuals — STL (binary or ASCII), Wavefront
//! OBJ (with its `.mtl` materials) and COLLADA `.dae` — read with the
//! `mesh-loader` crate into the renderer's triangle lists.
//!
//! Positions are in the file's own units (a COLLADA `<unit>` and its node
//! transforms applied); the URDF `scale` is applied by the scene's transform.
//! Each triangle gets its own three vertices. A vertex normal is the file's
//! where it has a usable one, turned to the side the triangle's winding
//! faces, and otherwise the triangle's own normal from its winding (flat
//! shading): so STL facet normals, often zero or wrong, are never used.

use super::mesh::{cross, normalize, sub, MeshData};
use std::path::Path;

/// One part of a mesh file: the triangles of one material.
#[derive(Debug, Clone)]
pub(crate) struct MeshPart {
    /// Its triangles.
    pub mesh: MeshData,
    /// The file's diffuse colour for it (opaque), if the file gives one.
    pub color: Option<[f32; 4]>,
}

/// Read a mesh file: its parts, each with at least one triangle. Errors
/// (as text): unreadable file, unknown format, malformed content, no
/// triangles. Never panics, whatever the file holds.
pub(crate) fn load_mesh_file(path: &Path) -> Result<Vec<MeshPart>, String> {
    let scene = crate::model::read_mesh_scene(path)?;
    // STL facet normals are often zero or stale: STL is shaded from winding.
    let stl = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("stl"));
    let mut parts = Vec::new();
    for (i, m) in scene.meshes.iter().enumerate() {
        let mesh = triangles(m, !stl)?;
        if mesh.indices.is_empty() {
            continue;
        }
        let color = scene
            .materials
            .get(i)
            .and_then(|mat| mat.color.diffuse)
            .filter(|c| c.iter().all(|v| v.is_finite()))
            .map(|[r, g, b, _]| [r, g, b, 1.0].map(|v| v.clamp(0.0, 1.0)));
        parts.push(MeshPart { mesh, color });
    }
    if parts.is_empty() {
        return Err("the file holds no triangles".into());
    }
    Ok(parts)
}

/// One loaded mesh as a triangle list, every triangle with its own
/// vertices; `file_normals`: use the file's vertex normals where usable.
fn triangles(m: &mesh_loader::Mesh, file_normals: bool) -> Result<MeshData, String> {
    let mut out = MeshData::default();
    let use_file_normals = file_normals && m.normals.len() == m.vertices.len();
    for face in &m.faces {
        let mut pos = [[0.0f32; 3]; 3];
        for (k, &i) in face.iter().enumerate() {
            pos[k] = *m
                .vertices
                .get(i as usize)
                .ok_or_else(|| format!("a face names vertex {i} of {}", m.vertices.len()))?;
        }
        if pos.iter().flatten().any(|v| !v.is_finite()) {
            return Err("a vertex position is not finite".into());
        }
        let face_normal = cross(sub(pos[1], pos[0]), sub(pos[2], pos[0]));
        let flat = normalize(face_normal);
        let mut idx = [0u32; 3];
        for (k, &i) in face.iter().enumerate() {
            let normal = if use_file_normals {
                usable(m.normals[i as usize])
                    .map(|n| if dot(n, face_normal) < 0.0 { neg(n) } else { n })
                    .unwrap_or(flat)
            } else {
                flat
            };
            idx[k] = out.push(pos[k], normal);
        }
        out.tri(idx[0], idx[1], idx[2]);
    }
    Ok(out)
}

/// `n` normalised, if it is finite and not (nearly) zero.
fn usable(n: [f32; 3]) -> Option<[f32; 3]> {
    let len = dot(n, n).sqrt();
    (len.is_finite() && len > 1e-12).then(|| n.map(|v| v / len))
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn neg(a: [f32; 3]) -> [f32; 3] {
    a.map(|v| -v)
}

#[cfg(test)]
mod tests {
    //! Loading the fixture meshes of `tests/fixtures/meshes/` (written by
    //! `make_meshes.py` there), and what the scene makes of them.
    use super::*;
    use crate::model::{Geometry, Model, Unresolved};
    use crate::render::scene::{Pass, Scene, ViewStyle};
    use crate::render::{FrameState, RenderConfig, RenderError};
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/meshes")
            .join(name)
    }

    /// Lowest and highest corner of every vertex.
    fn bounds(m: &MeshData) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in &m.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v.pos[k]);
                hi[k] = hi[k].max(v.pos[k]);
            }
        }
        (lo, hi)
    }

    fn near(a: [f32; 3], b: [f32; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5)
    }

    /// Every vertex normal is unit length and points out of the convex
    /// shape: away from `inside`, along the triangle's winding normal.
    fn normals_point_out(m: &MeshData, inside: [f32; 3]) {
        for t in m.indices.chunks(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.vertices[i as usize]);
            let centre = [0, 1, 2].map(|k| (a.pos[k] + b.pos[k] + c.pos[k]) / 3.0);
            let out = sub(centre, inside);
            let wound = cross(sub(b.pos, a.pos), sub(c.pos, a.pos));
            assert!(dot(wound, out) > 0.0, "triangle {t:?} wound inwards");
            for v in [a, b, c] {
                assert!((dot(v.normal, v.normal) - 1.0).abs() < 1e-5, "{v:?}");
                assert!(dot(v.normal, out) > 0.0, "normal {v:?} points in");
            }
        }
    }

    #[test]
    fn stl_cube_loads_with_flat_normals_from_its_winding() {
        let parts = load_mesh_file(&fixture("cube.stl")).unwrap();
        assert_eq!(parts.len(), 1);
        let m = &parts[0].mesh;
        assert_eq!((m.vertices.len(), m.indices.len()), (36, 36));
        assert_eq!(bounds(m), ([-0.5; 3], [0.5; 3]));
        // The file's facet normals are all zero: these come from the winding.
        normals_point_out(m, [0.0; 3]);
        for v in &m.vertices {
            assert_eq!(v.normal.iter().filter(|c| c.abs() == 1.0).count(), 1);
        }
        assert_eq!(parts[0].color, None, "STL has no material");
    }

    #[test]
    fn obj_tetrahedron_loads_with_its_normals_and_mtl_colour() {
        let parts = load_mesh_file(&fixture("tetra.obj")).unwrap();
        assert_eq!(parts.len(), 1);
        let m = &parts[0].mesh;
        assert_eq!((m.vertices.len(), m.indices.len()), (12, 12));
        assert_eq!(bounds(m), ([0.0; 3], [1.0; 3]));
        normals_point_out(m, [0.2; 3]);
        let s = 3f32.powf(-0.5);
        assert!(m.vertices.iter().any(|v| near(v.normal, [s, s, s])));
        assert_eq!(parts[0].color, Some([0.1, 0.2, 0.8, 1.0]));
    }

    #[test]
    fn dae_box_loads_in_metres_with_its_material_colour() {
        let parts = load_mesh_file(&fixture("box.dae")).unwrap();
        assert_eq!(parts.len(), 1);
        let m = &parts[0].mesh;
        assert_eq!((m.vertices.len(), m.indices.len()), (36, 36));
        // Half-sides 1, 2, 3 in decimetres.
        let (lo, hi) = bounds(m);
        assert!(
            near(lo, [-0.1, -0.2, -0.3]) && near(hi, [0.1, 0.2, 0.3]),
            "{lo:?} {hi:?}"
        );
        normals_point_out(m, [0.0; 3]);
        assert_eq!(parts[0].color, Some([0.1, 0.8, 0.1, 1.0]));
    }

    #[test]
    fn file_normals_are_kept_and_turned_to_the_winding() {
        let dir = std::env::temp_dir().join(format!("adpsim-meshfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Two triangles wound towards +z with smooth normals tilted off
        // the face's: one as written, one written pointing in (−z side).
        let p = dir.join("smooth.obj");
        std::fs::write(
            &p,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0.6 0 0.8\nvn -0.6 0 -0.8\nf 1//1 2//1 3//1\nf 1//2 2//2 3//2\n",
        )
        .unwrap();
        let parts = load_mesh_file(&p).unwrap();
        let normals: Vec<[f32; 3]> = parts[0].mesh.vertices.iter().map(|v| v.normal).collect();
        assert_eq!(normals.len(), 6);
        assert!(
            normals.iter().all(|n| near(*n, [0.6, 0.0, 0.8])),
            "the file's normals, turned to the winding's side: {normals:?}"
        );
        // STL facet normals are not trusted, even non-zero ones: a triangle
        // wound towards +x with a stale facet normal along +z.
        let p = dir.join("stale.stl");
        std::fs::write(
            &p,
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\nendsolid s\n",
        )
        .unwrap();
        let parts = load_mesh_file(&p).unwrap();
        assert!(
            parts[0]
                .mesh
                .vertices
                .iter()
                .all(|v| v.normal == [1.0, 0.0, 0.0]),
            "{:?}",
            parts[0].mesh.vertices
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A COLLADA triangle whose indices run past its three positions.
    const BAD_INDEX_DAE: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_geometries><geometry id="g"><mesh>
    <source id="pos"><float_array id="pa" count="9">0 0 0 1 0 0 0 1 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 7</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;

    #[test]
    fn bad_files_are_errors_not_panics() {
        let dir = std::env::temp_dir().join(format!("adpsim-badmesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cases: &[(&str, &[u8])] = &[
            ("garbage.stl", b"\x00\x01 not a mesh"),
            ("truncated.stl", &[0u8; 90]),
            ("broken.dae", b"<COLLADA><library_geometries><geometry id='g'><mesh><triangles count='1'><input semantic='VERTEX' source='#nowhere' offset='0'/><p>0 1 2</p></triangles></mesh></geometry></library_geometries></COLLADA>"),
            ("not_xml.dae", b"<COLLADA"),
            // Indices past the positions: the reader itself panics on this.
            ("bad_index.dae", BAD_INDEX_DAE.as_bytes()),
            ("out_of_range.obj", b"v 0 0 0\nf 1 2 3\n"),
            ("empty.obj", b"# nothing\n"),
            ("mesh.ply", b"ply\nformat ascii 1.0\n"),
        ];
        for (name, bytes) in cases {
            let p = dir.join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = load_mesh_file(&p).map(|_| ()).unwrap_err();
            assert!(!e.is_empty(), "{name}");
        }
        assert!(load_mesh_file(&dir.join("absent.stl")).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A model whose root link holds one visual: `geometry` at `xyz`, with
    /// `material` (or none).
    fn one_visual(geometry: &str, xyz: &str, material: &str) -> Model {
        let urdf = format!(
            r#"<robot name="m"><material name="urdf_red"><color rgba="0.9 0.1 0.1 1"/></material>
            <link name="base"><visual><origin xyz="{xyz}"/><geometry>{geometry}</geometry>{material}</visual></link>
            <link name="l1"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
            <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint></robot>"#
        );
        Model::from_urdf_str(&urdf, Some(&fixture(""))).unwrap()
    }

    /// Lowest and highest world corner.
    type Bounds = ([f64; 3], [f64; 3]);

    /// The scene's file-mesh instances at the zero pose: world bounds of
    /// their vertices and their colours.
    fn posed(model: &Model) -> Result<(Bounds, Vec<[f32; 4]>), RenderError> {
        let mut meshes = vec![
            super::super::mesh::cube(),
            super::super::mesh::cylinder(8),
            super::super::mesh::sphere(4, 6),
            super::super::mesh::cone(8),
        ];
        let first_file = meshes.len();
        let mut scene = Scene::new(model, &RenderConfig::default(), &mut meshes)?;
        let frame = FrameState {
            q: vec![0.0],
            ..FrameState::default()
        };
        let style = ViewStyle {
            size: 1.0,
            force_scale: 0.0,
            force_max: 0.0,
            arm_alpha: 1.0,
            rest_line: None,
        };
        let mut items = Vec::new();
        scene.build(model, &frame, &style, &mut items)?;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut colors = Vec::new();
        // File meshes follow the primitives; the ground grid's lines follow them.
        let files = items
            .iter()
            .filter(|it| it.mesh >= first_file && it.pass != Pass::Lines);
        for it in files {
            let m = nalgebra::Matrix4::from_fn(|r, c| it.inst.model[c][r] as f64);
            for v in &meshes[it.mesh].vertices {
                let p = m.transform_point(&nalgebra::Point3::from(v.pos.map(f64::from)));
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            colors.push(it.inst.color);
        }
        Ok(((lo, hi), colors))
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6)
    }

    #[test]
    fn the_urdf_scale_and_origin_apply() {
        let m = one_visual(
            r#"<mesh filename="cube.stl" scale="0.5 0.05 0.02"/>"#,
            "1 2 3",
            "",
        );
        let ((lo, hi), colors) = posed(&m).unwrap();
        assert!(
            close(lo, [0.75, 1.975, 2.99]) && close(hi, [1.25, 2.025, 3.01]),
            "{lo:?} {hi:?}"
        );
        assert_eq!(colors, [[0.7, 0.7, 0.7, 1.0]], "no colour anywhere: grey");
        let m = one_visual(r#"<mesh filename="box.dae" scale="2 1 0.5"/>"#, "0 0 0", "");
        let ((lo, hi), _) = posed(&m).unwrap();
        assert!(
            close(lo, [-0.2, -0.2, -0.15]) && close(hi, [0.2, 0.2, 0.15]),
            "{lo:?} {hi:?}"
        );
    }

    #[test]
    fn the_urdf_colour_wins_over_the_files() {
        let dae = r#"<mesh filename="box.dae"/>"#;
        let (_, colors) = posed(&one_visual(dae, "0 0 0", "")).unwrap();
        assert_eq!(colors, [[0.1, 0.8, 0.1, 1.0]], "the file's colour");
        let (_, colors) =
            posed(&one_visual(dae, "0 0 0", r#"<material name="urdf_red"/>"#)).unwrap();
        assert_eq!(colors, [[0.9, 0.1, 0.1, 1.0]], "the URDF's colour");
    }

    #[test]
    fn a_missing_or_unreadable_mesh_is_an_error_naming_link_file_and_places() {
        let m = one_visual(
            r#"<mesh filename="package://no_such_pkg/meshes/arm.stl"/>"#,
            "0 0 0",
            "",
        );
        let Err(e) = posed(&m) else {
            panic!("a missing mesh rendered")
        };
        let RenderError::MeshNotFound {
            link,
            filename,
            why,
        } = &e
        else {
            panic!("{e}")
        };
        assert_eq!(link, "base");
        assert_eq!(filename, "package://no_such_pkg/meshes/arm.stl");
        assert!(matches!(why, Unresolved::NotFound { looked } if !looked.is_empty()));
        let text = e.to_string();
        for want in [
            "`base`",
            "package://no_such_pkg/meshes/arm.stl",
            "tests/fixtures/meshes",
        ] {
            assert!(text.contains(want), "{want} not in: {text}");
        }
        // Found, but not a mesh.
        let m = one_visual(r#"<mesh filename="make_meshes.py"/>"#, "0 0 0", "");
        let Geometry::Mesh { resolved, .. } = &m.visuals[0].geometry else {
            panic!()
        };
        assert!(resolved.is_ok());
        let Err(e) = posed(&m) else {
            panic!("a Python file rendered as a mesh")
        };
        assert!(
            matches!(&e, RenderError::MeshRead { link, filename, .. } if link == "base" && filename == "make_meshes.py"),
            "{e}"
        );
    }
}
