//! What is drawn: the model's visuals posed by forward kinematics, the plate,
//! markers, force arrow and ground, as a list of mesh instances.

use super::mesh::{self, MeshData};
use super::mesh_file::load_mesh_file;
use super::{RenderConfig, RenderError};
use crate::model::{forward_kinematics, Data, Geometry, Model};
use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::PathBuf;

/// What one frame shows: the state of the run at time `t`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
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

// Mesh slots of the built-in primitives; loaded mesh files follow.
/// Slot of the unit cube ([`mesh::cube`]).
pub(crate) const CUBE: usize = 0;
/// Slot of the unit cylinder ([`mesh::cylinder`]).
pub(crate) const CYLINDER: usize = 1;
/// Slot of the unit sphere ([`mesh::sphere`]).
pub(crate) const SPHERE: usize = 2;
/// Slot of the unit cone ([`mesh::cone`]).
pub(crate) const CONE: usize = 3;

/// Colour of the desired-point marker `x_d` (green).
pub const X_D_COLOR: [f32; 4] = [0.1, 0.75, 0.2, 1.0];
/// Colour of the modified-reference marker `x_r` (magenta).
pub const X_R_COLOR: [f32; 4] = [0.85, 0.15, 0.85, 1.0];
/// Colour of the force arrow (yellow).
pub const FORCE_COLOR: [f32; 4] = [0.95, 0.8, 0.05, 1.0];
/// Colour of the line marking the surface's face at rest (in the inset).
pub const REST_LINE_COLOR: [f32; 4] = [0.15, 0.2, 0.45, 1.0];
/// Colour of the dot at the end-effector point (the point whose `x` meets
/// the surface's `x0`).
pub const EE_DOT_COLOR: [f32; 4] = [0.08, 0.08, 0.1, 1.0];
/// Colour of the minor (0.1 m) ground grid lines.
const GRID_MINOR_COLOR: [f32; 4] = [0.72, 0.73, 0.76, 1.0];
/// Colour of the major (0.5 m) ground grid lines and the axes through the base.
const GRID_MAJOR_COLOR: [f32; 4] = [0.5, 0.52, 0.56, 1.0];
/// Grid line spacing on the ground, m; every 5th line is a major one.
const GRID_SPACING: f64 = 0.1;

/// Per-instance data as the vertex shader reads it (128 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct InstanceRaw {
    /// Model matrix, column-major.
    pub model: [[f32; 4]; 4],
    /// Normal matrix (inverse transpose of the model's 3×3), columns padded to 4.
    pub normal: [[f32; 4]; 3],
    /// RGBA colour.
    pub color: [f32; 4],
}

/// How an instance is drawn; passes run in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Pass {
    /// Opaque triangles, depth written.
    Opaque,
    /// Opaque line list (the ground grid), depth written.
    Lines,
    /// Alpha-blended triangles, depth tested but not written.
    Translucent,
    /// Opaque triangles drawn last without the depth test (markers, the
    /// force arrow, the end-effector dot: never hidden inside the arm).
    OnTop,
}

/// How one view draws the markers and the force arrow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ViewStyle {
    /// Size of the markers and thickness of the arrow, relative to the
    /// full view's (1: a 0.07 m cross).
    pub size: f64,
    /// Arrow length per newton, m/N.
    pub force_scale: f64,
    /// Longest arrow, m.
    pub force_max: f64,
    /// Opacity of the arm's visuals (below 1: see-through, so that the
    /// contact shows through the link over it).
    pub arm_alpha: f32,
    /// Mark the surface's face at rest with a line at this world `x`, m.
    pub rest_line: Option<f64>,
}

/// One instance to draw.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Item {
    /// Mesh slot.
    pub mesh: usize,
    /// The pass that draws it.
    pub pass: Pass,
    /// Its transform and colour.
    pub inst: InstanceRaw,
}

#[derive(Debug, Clone)]
struct Part {
    mesh: usize,
    /// Transform in the visual's frame, scale included.
    local: Matrix4<f64>,
    /// Its own colour (a mesh file's material, for a visual whose URDF
    /// gives none); `None`: the visual's.
    color: Option<[f32; 4]>,
}

impl Part {
    fn new(mesh: usize, local: Matrix4<f64>) -> Part {
        Part {
            mesh,
            local,
            color: None,
        }
    }
}

#[derive(Debug, Clone)]
struct PreparedVisual {
    body: Option<usize>,
    origin: Isometry3<f64>,
    color: [f32; 4],
    parts: Vec<Part>,
}

/// The scene of one model, ready to be posed frame by frame.
pub(crate) struct Scene {
    visuals: Vec<PreparedVisual>,
    data: Data,
    dof: usize,
    /// Centre of the workspace disc (first joint origin), world, m.
    pub base: Point3<f64>,
    /// Reach of the arm, m.
    pub reach: f64,
    /// Height of the ground grid, m.
    pub ground_z: f64,
    cfg: RenderConfig,
    /// The ground grid's line instances (fixed).
    grid: Vec<Item>,
}

/// A mesh file's parts in the scene: `(mesh slot, the file's colour)`.
type FileParts = Vec<(usize, Option<[f32; 4]>)>;

fn scale_translate(t: Vector3<f64>, s: Vector3<f64>) -> Matrix4<f64> {
    Matrix4::new_translation(&t) * Matrix4::new_nonuniform_scaling(&s)
}

impl Scene {
    /// Prepare the scene. Mesh files are loaded into `meshes` (after the
    /// built-in primitives, which the caller has already put there), each
    /// file once. Errors: [`RenderError::MeshNotFound`] for a mesh visual
    /// whose file was not found, [`RenderError::MeshRead`] for one that
    /// cannot be read.
    pub fn new(
        model: &Model,
        cfg: &RenderConfig,
        meshes: &mut Vec<MeshData>,
    ) -> Result<Scene, RenderError> {
        let mut visuals = Vec::new();
        let mut files: HashMap<PathBuf, FileParts> = HashMap::new();
        for v in &model.visuals {
            let parts = match &v.geometry {
                Geometry::Box { size } => {
                    vec![Part::new(CUBE, scale_translate(Vector3::zeros(), *size))]
                }
                Geometry::Cylinder { radius, length } => vec![Part::new(
                    CYLINDER,
                    scale_translate(Vector3::zeros(), Vector3::new(*radius, *radius, *length)),
                )],
                Geometry::Capsule { radius, length } => {
                    let r = Vector3::repeat(*radius);
                    vec![
                        Part::new(
                            CYLINDER,
                            scale_translate(
                                Vector3::zeros(),
                                Vector3::new(*radius, *radius, *length),
                            ),
                        ),
                        Part::new(
                            SPHERE,
                            scale_translate(Vector3::new(0.0, 0.0, 0.5 * length), r),
                        ),
                        Part::new(
                            SPHERE,
                            scale_translate(Vector3::new(0.0, 0.0, -0.5 * length), r),
                        ),
                    ]
                }
                Geometry::Sphere { radius } => vec![Part::new(
                    SPHERE,
                    scale_translate(Vector3::zeros(), Vector3::repeat(*radius)),
                )],
                Geometry::Mesh {
                    filename,
                    resolved,
                    scale,
                } => {
                    let path = resolved.as_ref().map_err(|why| RenderError::MeshNotFound {
                        link: v.link.clone(),
                        filename: filename.clone(),
                        why: why.clone(),
                    })?;
                    if !files.contains_key(path) {
                        let loaded =
                            load_mesh_file(path).map_err(|message| RenderError::MeshRead {
                                link: v.link.clone(),
                                filename: filename.clone(),
                                path: path.clone(),
                                message,
                            })?;
                        let slots = loaded
                            .into_iter()
                            .map(|p| {
                                meshes.push(p.mesh);
                                (meshes.len() - 1, p.color)
                            })
                            .collect();
                        files.insert(path.clone(), slots);
                    }
                    let local = scale_translate(Vector3::zeros(), *scale);
                    files[path]
                        .iter()
                        .map(|&(mesh, file_color)| Part {
                            mesh,
                            local,
                            color: if v.color_given { None } else { file_color },
                        })
                        .collect()
                }
            };
            visuals.push(PreparedVisual {
                body: v.body,
                origin: v.origin,
                color: v.color,
                parts,
            });
        }

        let base = model
            .joints
            .first()
            .map(|j| Point3::from(j.origin.translation.vector))
            .unwrap_or_else(Point3::origin);
        let reach = model.reach_radii().1.max(0.2);

        let mut scene = Scene {
            visuals,
            data: Data::new(model),
            dof: model.dof(),
            base,
            reach,
            ground_z: 0.0,
            cfg: cfg.clone(),
            grid: Vec::new(),
        };
        // Ground: just below the lowest point of the model at q = 0.
        let mut items = Vec::new();
        let zero = vec![0.0; model.dof()];
        scene.pose_visuals(model, &zero, 1.0, &mut items);
        let mut min_z = f64::INFINITY;
        for it in &items {
            let m = &meshes[it.mesh];
            let mm = Matrix4::from_fn(|r, c| it.inst.model[c][r] as f64);
            for v in &m.vertices {
                let p = mm.transform_point(&Point3::new(
                    v.pos[0] as f64,
                    v.pos[1] as f64,
                    v.pos[2] as f64,
                ));
                min_z = min_z.min(p.z);
            }
        }
        if !min_z.is_finite() {
            min_z = base.z;
        }
        scene.ground_z = min_z - 0.01;
        let (minor, major) = grid_meshes(scene.reach * 1.1);
        let at =
            Matrix4::new_translation(&Vector3::new(scene.base.x, scene.base.y, scene.ground_z));
        for (m, color, dz) in [
            (minor, GRID_MINOR_COLOR, 0.0),
            (major, GRID_MAJOR_COLOR, 0.0005),
        ] {
            if m.indices.is_empty() {
                continue;
            }
            meshes.push(m);
            let mut it = item(
                meshes.len() - 1,
                Matrix4::new_translation(&Vector3::new(0.0, 0.0, dz)) * at,
                color,
            );
            it.pass = Pass::Lines;
            scene.grid.push(it);
        }
        Ok(scene)
    }

    /// Points the camera must keep in frame: the workspace disc (or the
    /// configured region) at arm and ground height, and the plate.
    pub fn fit_points(&self) -> Vec<Point3<f64>> {
        let center = self.cfg.view_center.map(Point3::from).unwrap_or(self.base);
        let radius = self.cfg.view_radius.unwrap_or(self.reach);
        let mut pts = Vec::new();
        let zs = if self.cfg.view_radius.is_some() {
            vec![center.z - 0.25 * radius, center.z + 0.25 * radius]
        } else {
            vec![self.ground_z, center.z + 0.1]
        };
        for k in 0..48 {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            for &z in &zs {
                pts.push(Point3::new(
                    center.x + radius * a.cos(),
                    center.y + radius * a.sin(),
                    z,
                ));
            }
        }
        if self.cfg.view_center.is_none() && self.cfg.view_radius.is_none() {
            let [y0, y1] = self.cfg.surface_y;
            let [z0, z1] = self.cfg.surface_z;
            let turned = self.turned_face();
            for x in [-self.cfg.surface_thickness - 0.05, 0.05] {
                for y in [y0, y1] {
                    for z in [z0, z1] {
                        pts.push(match turned {
                            // Centred on the face's point.
                            Some((r, p, _)) => Point3::from(
                                p + r * Vector3::new(x, y - 0.5 * (y0 + y1), z - 0.5 * (z0 + z1)),
                            ),
                            None => Point3::new(x, y, z),
                        });
                    }
                }
            }
        }
        pts
    }

    /// A turned face (not the paper's wall): its rotation taking the
    /// plate's `x, y, z` to the normal and its turned axes, the point, and
    /// the face's rest offset along the normal.
    fn turned_face(&self) -> Option<(nalgebra::Rotation3<f64>, Vector3<f64>, f64)> {
        let (point, normal) = self.cfg.face?;
        if crate::plant::Surface::is_x_normal(&normal) {
            return None;
        }
        let n = Vector3::from(normal);
        // As the Rapier plate: x along n, y and z along the face's tangents.
        let (t1, t2) = crate::plant::Surface::tangents_of(&n);
        let r = nalgebra::Rotation3::from_basis_unchecked(&[n, t1, t2]);
        let p = Vector3::from(point);
        Some((r, p, p.dot(&n)))
    }

    /// A box of the plate's frame: centre `c` and size `s` in plate
    /// coordinates (`x` along the normal, from the face point), drawn turned.
    fn plate_box(
        &self,
        (r, p, rest): (nalgebra::Rotation3<f64>, Vector3<f64>, f64),
        offset: f64,
        c: Vector3<f64>,
        s: Vector3<f64>,
    ) -> Matrix4<f64> {
        let n = r * Vector3::x();
        let origin = p + n * (offset - rest);
        Matrix4::new_translation(&(origin + r * c))
            * r.to_homogeneous()
            * Matrix4::new_nonuniform_scaling(&s)
    }

    fn pose_visuals(&mut self, model: &Model, q: &[f64], alpha: f32, out: &mut Vec<Item>) {
        forward_kinematics(model, &mut self.data, q);
        for v in &self.visuals {
            let pose = match v.body {
                Some(b) => self.data.body_pose(b) * v.origin,
                None => v.origin,
            };
            let pm = pose.to_homogeneous();
            for p in &v.parts {
                let mut c = p.color.unwrap_or(v.color);
                c[3] *= alpha;
                out.push(item(p.mesh, pm * p.local, c));
            }
        }
    }

    /// All instances of one frame, appended to `out` (cleared first).
    /// Returns the end-effector position, m.
    pub fn build(
        &mut self,
        model: &Model,
        frame: &FrameState,
        style: &ViewStyle,
        out: &mut Vec<Item>,
    ) -> Result<Vector3<f64>, RenderError> {
        if frame.q.len() != self.dof {
            return Err(RenderError::Frame(format!(
                "q has {} entries, the model has {} joints",
                frame.q.len(),
                self.dof
            )));
        }
        if let Some(i) = frame.q.iter().position(|v| !v.is_finite()) {
            return Err(RenderError::Frame(format!("q[{i}] is not finite")));
        }
        out.clear();
        out.extend_from_slice(&self.grid);
        self.pose_visuals(model, &frame.q, style.arm_alpha, out);
        let ee = self.data.ee_position;

        if let Some(xs) = frame.surface_x.filter(|x| x.is_finite()) {
            let t = self.cfg.surface_thickness.max(1e-4);
            let [y0, y1] = self.cfg.surface_y;
            let [z0, z1] = self.cfg.surface_z;
            let s = Vector3::new(t, (y1 - y0).abs().max(1e-4), (z1 - z0).abs().max(1e-4));
            let pose = match self.turned_face() {
                Some(face) => self.plate_box(face, xs, Vector3::new(-0.5 * t, 0.0, 0.0), s),
                None => {
                    let c = Vector3::new(xs - 0.5 * t, 0.5 * (y0 + y1), 0.5 * (z0 + z1));
                    scale_translate(c, s)
                }
            };
            out.push(item(CUBE, pose, self.cfg.surface_color));
        }
        let first_on_top = out.len();
        for (p, color) in [(frame.x_d, X_D_COLOR), (frame.x_r, X_R_COLOR)] {
            if let Some(p) = p.filter(|p| p.iter().all(|v| v.is_finite())) {
                push_cross(out, Vector3::from(p), color, style.size);
            }
        }
        let f = Vector3::from(frame.force);
        let len = (f.norm() * style.force_scale).min(style.force_max);
        if f.iter().all(|v| v.is_finite()) && len > 1e-3 * style.size {
            push_arrow(out, ee, f.normalize(), len, FORCE_COLOR, style.size);
        }
        out.push(item(
            SPHERE,
            scale_translate(ee, Vector3::repeat(0.006 * style.size)),
            EE_DOT_COLOR,
        ));
        if let Some(x) = style.rest_line.filter(|x| x.is_finite()) {
            let [y0, y1] = self.cfg.surface_y;
            let [z0, z1] = self.cfg.surface_z;
            let s = Vector3::new(0.004 * style.size, (y1 - y0).abs().max(1e-4), 1e-4);
            let pose = match self.turned_face() {
                Some(face) => {
                    let c = Vector3::new(0.0, 0.0, 0.5 * (z1 - z0).abs());
                    self.plate_box(face, x, c, s)
                }
                None => scale_translate(Vector3::new(x, 0.5 * (y0 + y1), z1.max(z0)), s),
            };
            out.push(item(CUBE, pose, REST_LINE_COLOR));
        }
        for it in &mut out[first_on_top..] {
            it.pass = Pass::OnTop;
        }
        Ok(ee)
    }
}

fn item(mesh: usize, m: Matrix4<f64>, color: [f32; 4]) -> Item {
    let m3: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let nm = m3
        .try_inverse()
        .map(|i| i.transpose())
        .unwrap_or_else(Matrix3::identity);
    let mut model = [[0.0f32; 4]; 4];
    for (c, col) in model.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = m[(r, c)] as f32;
        }
    }
    let mut normal = [[0.0f32; 4]; 3];
    for (c, col) in normal.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().take(3).enumerate() {
            *v = nm[(r, c)] as f32;
        }
    }
    Item {
        mesh,
        pass: if color[3] < 0.999 {
            Pass::Translucent
        } else {
            Pass::Opaque
        },
        inst: InstanceRaw {
            model,
            normal,
            color,
        },
    }
}

/// The ground grid as two line-list meshes (minor lines every
/// `GRID_SPACING` m, major ones every 5th), parallel to x and y, clipped to
/// a disc of `radius` around the origin in the plane `z = 0`. Drawn as lines
/// (1 pixel wide), which costs a software rasteriser far less than a filled
/// floor or thin quads.
fn grid_meshes(radius: f64) -> (MeshData, MeshData) {
    let (mut minor, mut major) = (MeshData::default(), MeshData::default());
    let n = (radius / GRID_SPACING).floor() as i64;
    let up = [0.0, 0.0, 1.0];
    for axis in 0..2 {
        for k in -n..=n {
            let off = k as f64 * GRID_SPACING;
            let half = (radius * radius - off * off).max(0.0).sqrt();
            if half < 0.5 * GRID_SPACING {
                continue;
            }
            let m = if k % 5 == 0 { &mut major } else { &mut minor };
            let (a, b) = if axis == 0 {
                ([off, -half], [off, half])
            } else {
                ([-half, off], [half, off])
            };
            for p in [a, b] {
                m.vertices.push(mesh::Vertex {
                    pos: [p[0] as f32, p[1] as f32, 0.0],
                    normal: up,
                });
                m.indices.push((m.vertices.len() - 1) as u32);
            }
        }
    }
    (minor, major)
}

fn push_cross(out: &mut Vec<Item>, p: Vector3<f64>, color: [f32; 4], size: f64) {
    let (l, w) = (0.07 * size, 0.007 * size);
    for s in [
        Vector3::new(l, w, w),
        Vector3::new(w, l, w),
        Vector3::new(w, w, l),
    ] {
        out.push(item(CUBE, scale_translate(p, s), color));
    }
    out.push(item(
        SPHERE,
        scale_translate(p, Vector3::repeat(0.011 * size)),
        color,
    ));
}

fn push_arrow(
    out: &mut Vec<Item>,
    from: Vector3<f64>,
    dir: Vector3<f64>,
    len: f64,
    color: [f32; 4],
    size: f64,
) {
    let rot = UnitQuaternion::rotation_between(&Vector3::z(), &dir).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let frame = Isometry3::from_parts(Translation3::from(from), rot).to_homogeneous();
    let head = (0.5 * len).min(0.045 * size);
    let shaft = len - head;
    let (r_shaft, r_head) = (0.006 * size, 0.016 * size);
    if shaft > 0.0 {
        out.push(item(
            CYLINDER,
            frame
                * scale_translate(
                    Vector3::new(0.0, 0.0, 0.5 * shaft),
                    Vector3::new(r_shaft, r_shaft, shaft),
                ),
            color,
        ));
    }
    out.push(item(
        CONE,
        frame
            * scale_translate(
                Vector3::new(0.0, 0.0, shaft),
                Vector3::new(r_head, r_head, head),
            ),
        color,
    ));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::FrameState;

    /// The plate's corners as drawn, for a scene with `face`.
    fn plate_bounds(face: Option<([f64; 3], [f64; 3])>, surface_x: f64) -> ([f64; 3], [f64; 3]) {
        let model = crate::setup::resolve_urdf("two_link_planar", None).unwrap();
        let cfg = RenderConfig {
            face,
            ..RenderConfig::default()
        };
        let mut meshes = vec![
            mesh::cube(),
            mesh::cylinder(8),
            mesh::sphere(4, 6),
            mesh::cone(8),
        ];
        let mut scene = Scene::new(&model, &cfg, &mut meshes).unwrap();
        let frame = FrameState {
            q: vec![0.0, 1.0],
            surface_x: Some(surface_x),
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
        scene.build(&model, &frame, &style, &mut items).unwrap();
        let plate = items
            .iter()
            .find(|it| it.mesh == CUBE && it.inst.color == cfg.surface_color)
            .unwrap();
        let m = Matrix4::from_fn(|r, c| plate.inst.model[c][r] as f64);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for v in &meshes[CUBE].vertices {
            let p = m.transform_point(&Point3::from(v.pos.map(f64::from)));
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    fn near(a: [f64; 3], b: [f64; 3]) -> bool {
        // The instance matrix is f32.
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6)
    }

    #[test]
    fn a_table_is_drawn_flat_under_its_point_and_the_wall_as_before() {
        // The paper's wall, given or not: its face at surface_x, y in [0, 1].
        for face in [None, Some(([0.0367, 0.0, 0.0], [1.0, 0.0, 0.0]))] {
            let (lo, hi) = plate_bounds(face, 0.03);
            assert!(
                near(lo, [0.01, 0.0, -0.1]) && near(hi, [0.03, 1.0, 0.1]),
                "{lo:?} {hi:?}"
            );
        }
        // A table (normal +z) at height 0.2: the plate lies under its face,
        // 2 cm thick, centred on the point, its face sunk as surface_x says.
        let (lo, hi) = plate_bounds(Some(([0.3, 0.1, 0.2], [0.0, 0.0, 1.0])), 0.195);
        let (a, b) = ([0.3 - 0.1, 0.1 - 0.5, 0.175], [0.3 + 0.1, 0.1 + 0.5, 0.195]);
        assert!(near(lo, a) && near(hi, b), "{lo:?} {hi:?}");
    }
}
