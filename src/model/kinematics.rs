//! Forward kinematics, the end-effector point Jacobian and the tool frame's
//! 6-D Jacobian.

use super::linalg::per_dof;
use super::planar;
use super::Model;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix3xX, Matrix6xX, Rotation3, Translation3,
    UnitQuaternion, Vector3,
};

/// Per-state buffers for one [`Model`] (MuJoCo's `mjData`). Sized once by
/// [`Data::new`]; no algorithm allocates after that. `n` is the model's
/// number of joints. All vectors are world-frame unless stated.
#[derive(Debug, Clone)]
pub struct Data {
    /// World orientation of each body frame (joint frame after its
    /// motion), n; the frame's origin is [`Data::joint_origin`]. As
    /// matrices, since every algorithm rotates vectors and inertias with
    /// them ([`Data::body_pose`] gives the pose as an isometry).
    pub body_rotation: Vec<Matrix3<f64>>,
    /// World position of each body's reference point `o_i`, m, n: the joint
    /// frame's origin, on the axis, for a revolute joint; the body frame's
    /// origin (the joint frame's moved by `q_i` along the axis) for a
    /// prismatic one. A point fixed in body `i` either way.
    pub joint_origin: Vec<Vector3<f64>>,
    /// World direction of each joint axis `z_i`, unit, n.
    pub joint_axis: Vec<Vector3<f64>>,
    /// World position of each body's centre of mass `c_i`, m, n.
    pub com: Vec<Vector3<f64>>,
    /// Each body's rotational inertia about its COM in world axes, kg·m², n.
    pub inertia_world: Vec<Matrix3<f64>>,
    /// End-effector point in the world, m (set by [`forward_kinematics`]).
    pub ee_position: Vector3<f64>,
    /// World orientation of the tool frame, `body_rotation[ee.body] *
    /// ee.rotation` (set by [`forward_kinematics`]); identity until then.
    /// [`Data::ee_orientation`] gives it as a unit quaternion.
    pub ee_rotation: Rotation3<f64>,
    /// End-effector point Jacobian `∂x/∂q`, 3 × n, m/rad (set by [`ee_jacobian`]).
    pub jacobian: Matrix3xX<f64>,
    /// The tool frame's Jacobian, 6 × n (set by [`ee_frame_jacobian`];
    /// zeros until then): rows 0–2 the point Jacobian ([`Data::jacobian`],
    /// m/rad), rows 3–5 the angular velocity per joint rate (rad/s per
    /// rad/s): `z_j` for a revolute or continuous joint at or before the
    /// end-effector body, zero for a prismatic joint or one after it.
    pub frame_jacobian: Matrix6xX<f64>,
    /// Joint-space mass matrix `M(q)`, n × n, kg·m² (set by `crba`).
    pub mass_matrix: DMatrix<f64>,
    /// Coriolis matrix `C(q, q̇)`, n × n, N·m·s/rad (set by `coriolis_matrix`).
    pub coriolis: DMatrix<f64>,
    /// Generalised force output of `rnea` / `gravity_torques`, n, N·m.
    pub tau: DVector<f64>,
    // Scratch for the recursive algorithms, n each.
    pub(crate) omega: Vec<Vector3<f64>>,
    pub(crate) vel_origin: Vec<Vector3<f64>>,
    pub(crate) vel_com: Vec<Vector3<f64>>,
    pub(crate) alpha: Vec<Vector3<f64>>,
    pub(crate) acc_origin: Vec<Vector3<f64>>,
    pub(crate) force: Vec<Vector3<f64>>,
    /// Each joint axis's moment `o_i × z_i` about the world origin, n
    /// (filled by `crba`).
    pub(crate) axis_moment: Vec<Vector3<f64>>,
    pub(crate) moment: Vec<Vector3<f64>>,
    pub(crate) jac_v: Matrix3xX<f64>,
    pub(crate) jac_w: Matrix3xX<f64>,
    pub(crate) jac_v_dot: Matrix3xX<f64>,
    pub(crate) jac_w_dot: Matrix3xX<f64>,
    /// Whether the model is a planar chain (`planar`'s algorithms serve
    /// it), found once by [`Data::new`].
    planar: bool,
}

impl Data {
    /// Buffers for `model`, all zero.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        let v = vec![Vector3::zeros(); n];
        Self {
            body_rotation: vec![Matrix3::identity(); n],
            joint_origin: v.clone(),
            joint_axis: v.clone(),
            com: v.clone(),
            inertia_world: vec![Matrix3::zeros(); n],
            ee_position: Vector3::zeros(),
            ee_rotation: Rotation3::identity(),
            jacobian: Matrix3xX::zeros(n),
            frame_jacobian: Matrix6xX::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            coriolis: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            omega: v.clone(),
            vel_origin: v.clone(),
            vel_com: v.clone(),
            alpha: v.clone(),
            acc_origin: v.clone(),
            force: v.clone(),
            axis_moment: v.clone(),
            moment: v,
            jac_v: Matrix3xX::zeros(n),
            jac_w: Matrix3xX::zeros(n),
            jac_v_dot: Matrix3xX::zeros(n),
            jac_w_dot: Matrix3xX::zeros(n),
            planar: planar::is_planar_chain(model),
        }
    }

    /// Whether `model`, the model these buffers were made for, is a planar
    /// chain.
    #[inline(always)]
    pub(crate) fn planar_chain(&self, model: &Model) -> bool {
        debug_assert_eq!(self.planar, planar::is_planar_chain(model));
        self.planar
    }

    /// World pose of body `i`'s frame (joint frame after its motion), from
    /// [`Data::body_rotation`] and [`Data::joint_origin`].
    pub fn body_pose(&self, i: usize) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.joint_origin[i]),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                self.body_rotation[i],
            )),
        )
    }

    /// [`Data::ee_rotation`] as a unit quaternion.
    pub fn ee_orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&self.ee_rotation)
    }
}

/// Forward kinematics of every body and of the end-effector point.
///
/// In: `q` (n, rad). Out: `data.body_rotation`, `joint_origin`,
/// `joint_axis`, `com`, `inertia_world`, `ee_position`, `ee_rotation`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    if data.planar_chain(model) {
        per_dof!(model.dof(), planar::kinematics, model, data, q, true)
    } else {
        per_dof!(model.dof(), forward_kinematics_n, model, data, q)
    }
}

#[inline(always)]
pub(super) fn forward_kinematics_n(n: usize, model: &Model, data: &mut Data, q: &[f64]) {
    frame_kinematics_n(n, model, data, q);
    for (i, joint) in model.joints[..n].iter().enumerate() {
        let r = &data.body_rotation[i];
        data.com[i] = data.joint_origin[i] + r * joint.inertia.com;
        data.inertia_world[i] = rotate_inertia(r, &joint.inertia.inertia);
    }
}

/// [`forward_kinematics`] of the frames alone, for what needs no masses
/// (the end effector's kinematics).
///
/// In: `q` (n, rad). Out: `data.body_rotation`, `joint_origin`,
/// `joint_axis`, `ee_position`, `ee_rotation`.
pub(crate) fn frame_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    if data.planar_chain(model) {
        per_dof!(model.dof(), planar::kinematics, model, data, q, false)
    } else {
        per_dof!(model.dof(), frame_kinematics_n, model, data, q)
    }
}

#[inline(always)]
pub(super) fn frame_kinematics_n(n: usize, model: &Model, data: &mut Data, q: &[f64]) {
    debug_assert_eq!((q.len(), model.dof()), (n, n));
    // The parent body's frame: rotation and origin (the world's for joint 0).
    let mut r_parent = Matrix3::identity();
    let mut p_parent = Vector3::zeros();
    for (i, joint) in model.joints[..n].iter().enumerate() {
        // The joint frame: the parent's composed with the joint's origin.
        let o = &joint.origin;
        let r_frame = if o.rotation == UnitQuaternion::identity() {
            r_parent
        } else {
            r_parent * o.rotation.to_rotation_matrix().matrix()
        };
        let p_frame = p_parent + r_parent * o.translation.vector;
        let a = joint.axis.into_inner();
        let axis_world = r_frame * a;
        let (r, p) = if joint.kind.slides() {
            (r_frame, p_frame + axis_world * q[i])
        } else {
            (turn_about_axis(&r_frame, &a, q[i]), p_frame)
        };
        data.joint_origin[i] = p;
        data.joint_axis[i] = axis_world;
        data.body_rotation[i] = r;
        r_parent = r;
        p_parent = p;
    }
    let b = model.ee.body;
    let r_tip = &data.body_rotation[b];
    data.ee_position = data.joint_origin[b] + r_tip * model.ee.offset;
    data.ee_rotation =
        Rotation3::from_matrix_unchecked(r_tip * model.ee.rotation.to_rotation_matrix().matrix());
}

/// `r · Rot(a, angle)`: the frame `r` turned by `angle` (rad) about its
/// own unit axis `a`. For an axis along a coordinate axis, which is most
/// URDF joints', only two columns of `r` mix; otherwise Rodrigues'
/// formula `Rot = I + sin K + (1 − cos) K²`, `K = [a]×`.
#[inline(always)]
fn turn_about_axis(r: &Matrix3<f64>, a: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    // Columns j, k of r mixed as a turn by σ·angle in their plane.
    let mix = |j: usize, k: usize, sigma: f64| {
        let s = sigma * s;
        let (cj, ck) = (r.column(j).into_owned(), r.column(k).into_owned());
        let mut out = *r;
        out.set_column(j, &(cj * c + ck * s));
        out.set_column(k, &(ck * c - cj * s));
        out
    };
    // Exactly along a coordinate axis (the other components exactly 0).
    let along = |v: f64, u: f64, w: f64| (v == 1.0 || v == -1.0) && u == 0.0 && w == 0.0;
    if along(a.z, a.x, a.y) {
        mix(0, 1, a.z)
    } else if along(a.x, a.y, a.z) {
        mix(1, 2, a.x)
    } else if along(a.y, a.z, a.x) {
        mix(2, 0, a.y)
    } else {
        let k = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
        r * (Matrix3::identity() + k * s + k * k * (1.0 - c))
    }
}

/// `R I Rᵀ`: an inertia `I` (symmetric) in the axes that `r` turns into
/// the world's.
#[inline(always)]
fn rotate_inertia(r: &Matrix3<f64>, inertia: &Matrix3<f64>) -> Matrix3<f64> {
    let ri = r * inertia;
    let mut out = Matrix3::zeros();
    for i in 0..3 {
        for j in i..3 {
            let v = ri.row(i).dot(&r.row(j));
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// The end-effector point and its Jacobian from the frames alone
/// ([`frame_kinematics`], then the Jacobian): what [`ee_jacobian`] gives
/// of the end effector, without placing the masses.
pub(crate) fn frame_jacobian(model: &Model, data: &mut Data, q: &[f64]) {
    frame_kinematics(model, data, q);
    jacobian_after_fk(model, data);
}

/// The end-effector point Jacobian `J = ∂x/∂q` (3 × n, world frame).
///
/// In: `q` (n, rad). Out: `data.jacobian`, and everything
/// [`forward_kinematics`] sets. Column `j` is `z_j × (x − o_j)` for a
/// revolute joint and `z_j` for a prismatic one at or before the
/// end-effector body, zero after it.
pub fn ee_jacobian(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    jacobian_after_fk(model, data);
}

/// [`ee_jacobian`] over the poses already in `data`.
pub(crate) fn jacobian_after_fk(model: &Model, data: &mut Data) {
    let p = data.ee_position;
    for j in 0..model.dof() {
        let col = if j > model.ee.body {
            Vector3::zeros()
        } else if model.joints[j].kind.slides() {
            data.joint_axis[j]
        } else {
            data.joint_axis[j].cross(&(p - data.joint_origin[j]))
        };
        data.jacobian.set_column(j, &col);
    }
}

/// The tool frame's 6-D Jacobian ([`Data::frame_jacobian`], world frame):
/// linear rows `∂x/∂q` of the end-effector point, angular rows `z_j` (zero
/// for a prismatic joint and after the end-effector body).
///
/// In: `q` (n, rad). Out: `data.frame_jacobian`, `data.jacobian`, and
/// everything [`forward_kinematics`] sets (`ee_rotation` among them).
pub fn ee_frame_jacobian(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    frame_jacobian_after_fk(model, data);
}

/// [`ee_frame_jacobian`] from the frames alone ([`frame_kinematics`]),
/// without placing the masses.
pub(crate) fn frame_jacobian6(model: &Model, data: &mut Data, q: &[f64]) {
    frame_kinematics(model, data, q);
    frame_jacobian_after_fk(model, data);
}

/// [`ee_frame_jacobian`] over the poses already in `data`; sets
/// `data.jacobian` too.
pub(crate) fn frame_jacobian_after_fk(model: &Model, data: &mut Data) {
    jacobian_after_fk(model, data);
    for j in 0..model.dof() {
        let w = if j > model.ee.body || model.joints[j].kind.slides() {
            Vector3::zeros()
        } else {
            data.joint_axis[j]
        };
        for r in 0..3 {
            data.frame_jacobian[(r, j)] = data.jacobian[(r, j)];
            data.frame_jacobian[(r + 3, j)] = w[r];
        }
    }
}

/// End-effector velocity `ẋ = J(q) q̇`, m/s. Runs [`ee_jacobian`].
pub fn ee_velocity(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> Vector3<f64> {
    ee_jacobian(model, data, q);
    let mut v = Vector3::zeros();
    for (j, &w) in qd.iter().enumerate() {
        v += data.jacobian.column(j) * w;
    }
    v
}

/// Angular velocity of each body and linear velocity of each joint origin
/// and COM. Needs [`forward_kinematics`] at the same `q` first.
/// In: `qd` (n, rad/s). Out: `data.omega`, `vel_origin`, `vel_com`.
pub(crate) fn velocities(model: &Model, data: &mut Data, qd: &[f64]) {
    let mut w_prev = Vector3::zeros();
    let mut v_prev = Vector3::zeros(); // velocity of the previous joint origin
    let mut o_prev = Vector3::zeros();
    for i in 0..model.dof() {
        let o = data.joint_origin[i];
        let z = data.joint_axis[i];
        let (v_o, w) = if model.joints[i].kind.slides() {
            (v_prev + w_prev.cross(&(o - o_prev)) + z * qd[i], w_prev)
        } else {
            (v_prev + w_prev.cross(&(o - o_prev)), w_prev + z * qd[i])
        };
        data.omega[i] = w;
        data.vel_origin[i] = v_o;
        data.vel_com[i] = v_o + w.cross(&(data.com[i] - o));
        w_prev = w;
        v_prev = v_o;
        o_prev = o;
    }
}

/// Whether the arm moves its tip in the world `x–y` plane only: every
/// revolute axis along world `z` and every slide in the plane (checked at
/// `q = 0`, which for such a chain holds at every `q`). The paper's arm is.
pub fn is_planar(model: &Model) -> bool {
    let mut data = Data::new(model);
    frame_kinematics(model, &mut data, &vec![0.0; model.dof()]);
    model.joints.iter().zip(&data.joint_axis).all(|(j, a)| {
        if j.kind.slides() {
            a.z.abs() < 1e-12
        } else {
            a.x.abs() < 1e-12 && a.y.abs() < 1e-12
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `turn_about_axis` is `r · Rot(a, θ)` for every axis case it takes a
    /// shortcut on (±x, ±y, ±z), for a general axis and for one a hair off
    /// z (which must not take the shortcut): entries of unit size, so a
    /// few ulps.
    #[test]
    fn turning_a_frame_about_its_axis_matches_the_axis_angle_rotation() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let axes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
            Vector3::new(0.2, -0.5, 0.7).normalize(),
            Vector3::new(1e-9, 0.0, 1.0).normalize(),
        ];
        for a in axes {
            for angle in [0.0, 0.7, -2.9, 4.0] {
                let want = r * Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(a), angle)
                    .into_inner();
                let got = turn_about_axis(&r, &a, angle);
                let err = (got - want).amax();
                assert!(err < 2e-15, "axis {a:?}, angle {angle}: {err:e}");
            }
        }
    }

    /// `rotate_inertia` is `R I Rᵀ`, symmetric.
    #[test]
    fn an_inertia_rotates_as_r_i_rt() {
        let r = Rotation3::from_euler_angles(-0.4, 0.9, 1.7).into_inner();
        let i = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.1);
        let got = rotate_inertia(&r, &i);
        assert!((got - r * i * r.transpose()).amax() < 1e-16);
        assert_eq!(got, got.transpose());
    }
}
