//! Forward kinematics, RNEA and CRBA of a planar chain in two dimensions.
//!
//! A chain is planar here when every joint frame is turned about z alone
//! and every revolute axis is ±z, every slide in the frame's x–y plane:
//! then every body turns about world z only, by one angle `φ_i`, and moves
//! in planes of constant z. What the three-dimensional algorithms compute
//! with 3-vectors and 3 × 3 inertias then reduces to the x–y components,
//! scalar rates about z and each body's `I_zz`: a turn is a complex
//! product, a cross product with z a quarter turn. The outputs are the
//! same quantities ([`Data`]'s fields, `data.tau`, `data.mass_matrix`), equal
//! to the general algorithms' up to round-off (tested against them and
//! against Pinocchio). The paper's arm is such a chain.
//!
//! Out of the plane, the general algorithms' forces along z and moments
//! about x and y (gravity along z, products of inertia) reach no joint: a
//! revolute joint takes the moment about its axis z, a slide the force
//! along an axis in the plane. So they are left out, and gravity enters
//! through its x–y components.

use super::{Data, JointKind, Model};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Whether `model`'s chain is planar in the sense of this module (checked
/// on the model's exact values: a URDF `rpy = "0 0 θ"` and `axis = "0 0 1"`
/// are).
pub(crate) fn is_planar_chain(model: &Model) -> bool {
    model.joints.iter().all(|j| {
        let r = &j.origin.rotation;
        let a = j.axis.into_inner();
        let about_z = r.i == 0.0 && r.j == 0.0;
        about_z
            && match j.kind {
                JointKind::Prismatic => a.z == 0.0,
                JointKind::Revolute | JointKind::Continuous => a.x == 0.0 && a.y == 0.0,
            }
    })
}

/// A turn about z as `(cos, sin)`.
type Turn = (f64, f64);

#[inline(always)]
fn compose((c1, s1): Turn, (c2, s2): Turn) -> Turn {
    (c1 * c2 - s1 * s2, s1 * c2 + c1 * s2)
}

/// `v`'s x–y part turned by `(c, s)`.
#[inline(always)]
fn turn((c, s): Turn, v: &Vector3<f64>) -> (f64, f64) {
    (c * v.x - s * v.y, s * v.x + c * v.y)
}

/// `Rz(c, s)`.
#[inline(always)]
fn rz((c, s): Turn) -> Matrix3<f64> {
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// [`super::kinematics`]'s frame kinematics for a planar chain: fills
/// `body_rotation`, `joint_origin`, `joint_axis`, `ee_position`,
/// `ee_rotation`; with `masses`, `com` and `inertia_world` too.
#[inline(always)]
pub(crate) fn kinematics(n: usize, model: &Model, data: &mut Data, q: &[f64], masses: bool) {
    debug_assert_eq!((q.len(), model.dof()), (n, n));
    let mut yaw: Turn = (1.0, 0.0);
    let mut p = Vector3::zeros();
    for (i, joint) in model.joints[..n].iter().enumerate() {
        let t = &joint.origin.translation.vector;
        let (tx, ty) = turn(yaw, t);
        let mut o = Vector3::new(p.x + tx, p.y + ty, p.z + t.z);
        let r = &joint.origin.rotation;
        if r.k != 0.0 {
            // The frame's own turn about z: (w² − k², 2wk) of its quaternion.
            yaw = compose(yaw, (r.w * r.w - r.k * r.k, 2.0 * r.w * r.k));
        }
        let a = joint.axis.into_inner();
        let axis = if joint.kind.slides() {
            let (x, y) = turn(yaw, &a);
            let axis = Vector3::new(x, y, 0.0);
            o += axis * q[i];
            axis
        } else {
            // About −z the turn is by −q: sin flips sign, exactly.
            let (s, c) = q[i].sin_cos();
            yaw = compose(yaw, (c, a.z * s));
            Vector3::new(0.0, 0.0, a.z)
        };
        data.joint_origin[i] = o;
        data.joint_axis[i] = axis;
        data.body_rotation[i] = rz(yaw);
        if masses {
            let c = &joint.inertia.com;
            let (cx, cy) = turn(yaw, c);
            data.com[i] = Vector3::new(o.x + cx, o.y + cy, o.z + c.z);
            data.inertia_world[i] = rotate_inertia(yaw, &joint.inertia.inertia);
        }
        p = o;
    }
    let b = model.ee.body;
    let (cb, sb) = (data.body_rotation[b][(0, 0)], data.body_rotation[b][(1, 0)]);
    let off = &model.ee.offset;
    let (ex, ey) = turn((cb, sb), off);
    let o = data.joint_origin[b];
    data.ee_position = Vector3::new(o.x + ex, o.y + ey, o.z + off.z);
    data.ee_rotation = Rotation3::from_matrix_unchecked(
        data.body_rotation[b] * model.ee.rotation.to_rotation_matrix().matrix(),
    );
}

/// `Rz I Rzᵀ` without the full products: the x–y block turns as a 2 × 2
/// similarity, the xz, yz column as a vector, `I_zz` stays.
#[inline(always)]
fn rotate_inertia((c, s): Turn, i: &Matrix3<f64>) -> Matrix3<f64> {
    let (xx, yy, xy) = (i[(0, 0)], i[(1, 1)], i[(0, 1)]);
    let (cc, ss, cs) = (c * c, s * s, c * s);
    let wxx = cc * xx - 2.0 * cs * xy + ss * yy;
    let wyy = ss * xx + 2.0 * cs * xy + cc * yy;
    let wxy = cs * (xx - yy) + (cc - ss) * xy;
    let (xz, yz) = (c * i[(0, 2)] - s * i[(1, 2)], s * i[(0, 2)] + c * i[(1, 2)]);
    Matrix3::new(wxx, wxy, xz, wxy, wyy, yz, xz, yz, i[(2, 2)])
}

/// `ẑ × (x, y)`: a quarter turn.
#[inline(always)]
fn perp((x, y): (f64, f64)) -> (f64, f64) {
    (-y, x)
}

/// The z component of `(a, 0) × (b, 0)`.
#[inline(always)]
fn cross_z(a: (f64, f64), b: (f64, f64)) -> f64 {
    a.0 * b.1 - a.1 * b.0
}

/// RNEA of a planar chain over the poses in `data`: `data.tau` (n).
/// `None` rates are zero; `gravity` enters by its x–y part.
#[inline(always)]
pub(crate) fn rnea(
    n: usize,
    model: &Model,
    data: &mut Data,
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    gravity: Vector3<f64>,
) {
    debug_assert_eq!(n, model.dof());
    // Forward: rate ω and acceleration α about z, the joint origin's
    // acceleration (x, y), in the picture where the base accelerates at −g.
    let (mut w_prev, mut al_prev) = (0.0, 0.0);
    let mut a_prev = (-gravity.x, -gravity.y);
    let mut o_prev = (0.0, 0.0);
    for i in 0..n {
        let z = data.joint_axis[i];
        let o = (data.joint_origin[i].x, data.joint_origin[i].y);
        let rate = qd.map_or(0.0, |v| v[i]);
        let acc = qdd.map_or(0.0, |v| v[i]);
        let d = (o.0 - o_prev.0, o.1 - o_prev.1);
        let pd = perp(d);
        let w2 = w_prev * w_prev;
        let mut a = (
            a_prev.0 + al_prev * pd.0 - w2 * d.0,
            a_prev.1 + al_prev * pd.1 - w2 * d.1,
        );
        let (w, al) = if model.joints[i].kind.slides() {
            // Along the axis, and the Coriolis term 2 ω ẑ × ż q̇.
            let pz = perp((z.x, z.y));
            a.0 += z.x * acc + 2.0 * w_prev * rate * pz.0;
            a.1 += z.y * acc + 2.0 * w_prev * rate * pz.1;
            (w_prev, al_prev)
        } else {
            (w_prev + z.z * rate, al_prev + z.z * acc)
        };
        let c = &data.com[i];
        let r = (c.x - o.0, c.y - o.1);
        let pr = perp(r);
        let ww = w * w;
        let m = model.joints[i].inertia.mass;
        let f = (
            m * (a.0 + al * pr.0 - ww * r.0),
            m * (a.1 + al * pr.1 - ww * r.1),
        );
        data.force[i] = Vector3::new(f.0, f.1, 0.0);
        // (I α + ω × I ω)_z = I_zz α: ω × I ω has no z part for ω along z.
        data.moment[i] = Vector3::new(0.0, 0.0, data.inertia_world[i][(2, 2)] * al);
        w_prev = w;
        al_prev = al;
        a_prev = a;
        o_prev = o;
    }
    // Backward: force (x, y) and moment about z at o_i.
    let (mut f_next, mut m_next) = ((0.0, 0.0), 0.0);
    let mut o_next = (0.0, 0.0);
    for i in (0..n).rev() {
        let o = (data.joint_origin[i].x, data.joint_origin[i].y);
        let c = &data.com[i];
        let fi = (data.force[i].x, data.force[i].y);
        let f = (fi.0 + f_next.0, fi.1 + f_next.1);
        let m = data.moment[i].z
            + cross_z((c.x - o.0, c.y - o.1), fi)
            + m_next
            + cross_z((o_next.0 - o.0, o_next.1 - o.1), f_next);
        let z = data.joint_axis[i];
        data.tau[i] = if model.joints[i].kind.slides() {
            z.x * f.0 + z.y * f.1
        } else {
            z.z * m
        };
        f_next = f;
        m_next = m;
        o_next = o;
    }
}

/// CRBA of a planar chain over the poses in `data`: `data.mass_matrix`.
/// The general algorithm's Plücker form in the plane: a revolute line
/// `(σ ẑ, σ ẑ⊥-moment)`, the composite's momentum about the origin
/// `(f_x, f_y)`, `n_z`.
#[inline(always)]
pub(crate) fn crba(n: usize, model: &Model, data: &mut Data) {
    debug_assert_eq!(n, model.dof());
    // Composite of bodies j..n: mass, first moment (x, y), inertia about
    // the world z axis.
    let mut mass = 0.0;
    let mut h = (0.0, 0.0);
    let mut izz = 0.0;
    for j in (0..n).rev() {
        let m = model.joints[j].inertia.mass;
        let c = &data.com[j];
        mass += m;
        h = (h.0 + c.x * m, h.1 + c.y * m);
        izz += data.inertia_world[j][(2, 2)] + (c.x * c.x + c.y * c.y) * m;
        let z = data.joint_axis[j];
        let o = &data.joint_origin[j];
        // At unit rate: ω (about z) and v, the velocity of the material
        // point at the origin; f = m v + ω ẑ × h, n_z = I ω + h × v.
        let (f, nz) = if model.joints[j].kind.slides() {
            ((z.x * mass, z.y * mass), cross_z(h, (z.x, z.y)))
        } else {
            // v = o × σẑ = σ (o_y, −o_x).
            let v = (z.z * o.y, -z.z * o.x);
            let ph = perp(h);
            (
                (v.0 * mass + z.z * ph.0, v.1 * mass + z.z * ph.1),
                izz * z.z + cross_z(h, v),
            )
        };
        for i in 0..=j {
            let zi = data.joint_axis[i];
            let v = if model.joints[i].kind.slides() {
                zi.x * f.0 + zi.y * f.1
            } else {
                // z_i · n + (o_i × z_i) · f, o_i × σẑ = σ (o_y, −o_x).
                let oi = &data.joint_origin[i];
                zi.z * (nz + oi.y * f.0 - oi.x * f.1)
            };
            data.mass_matrix[(i, j)] = v;
            data.mass_matrix[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{dynamics, kinematics};
    use super::*;

    /// A planar chain with every case the module takes: frames turned about
    /// z, an axis along −z, a continuous joint, a slide in the plane off the
    /// frame's axes, inertias with products and centres off the plane, a
    /// tool frame turned out of the plane.
    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="planar_test">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.2 0.03 0.05" rpy="0.1 0.2 0.3"/><mass value="2.1"/>
    <inertia ixx="0.03" ixy="0.002" ixz="-0.001" iyy="0.027" iyz="0.003" izz="0.012"/></inertial></link>
  <joint name="j1" type="revolute"><origin xyz="0.1 -0.2 0.3" rpy="0 0 0.3"/>
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name="l2"><inertial><origin xyz="0.05 -0.02 -0.04" rpy="0 0.2 0"/><mass value="1.3"/>
    <inertia ixx="0.004" ixy="0.0005" ixz="0.0002" iyy="0.011" iyz="-0.0004" izz="0.010"/></inertial></link>
  <joint name="slide" type="prismatic"><origin xyz="0.4 0.05 0.02" rpy="0 0 -0.5"/>
    <parent link="l1"/><child link="l2"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-0.2" upper="0.4" effort="50" velocity="0.5"/></joint>
  <link name="l3"><inertial><origin xyz="0.15 0.01 0" rpy="0 0 0"/><mass value="0.9"/>
    <inertia ixx="0.0008" ixy="0.0001" ixz="0" iyy="0.0051" iyz="0" izz="0.0049"/></inertial></link>
  <joint name="j3" type="revolute"><origin xyz="0.25 0 0" rpy="0 0 1.1"/>
    <parent link="l2"/><child link="l3"/><axis xyz="0 0 -1"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
  <link name="l4"><inertial><origin xyz="0.1 0 0.01" rpy="0 0 0"/><mass value="0.5"/>
    <inertia ixx="0.0004" ixy="0" ixz="0.00002" iyy="0.002" iyz="0" izz="0.0019"/></inertial></link>
  <joint name="j4" type="continuous"><origin xyz="0.3 0.02 0" rpy="0 0 0"/>
    <parent link="l3"/><child link="l4"/><axis xyz="0 0 1"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><origin xyz="0.2 0.01 -0.03" rpy="0.2 0.1 0.3"/>
    <parent link="l4"/><child link="tool"/></joint>
</robot>"#;

    fn diff(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        (a - b).amax()
    }

    /// The planar algorithms give the general ones' values, with gravity in
    /// the plane and out of it. Quantities of order 1 after a few dozen
    /// operations: agreement to 1e-13 is round-off; a wrong sign or term is
    /// of order 0.01 or more.
    #[test]
    fn the_planar_algorithms_agree_with_the_general_ones() {
        let mut model = Model::from_urdf_str(URDF, None).unwrap();
        model.gravity = Vector3::new(1.2, -9.81, -3.0);
        assert!(is_planar_chain(&model));
        let n = model.dof();
        let (mut a, mut b) = (Data::new(&model), Data::new(&model));
        let states = [
            (
                [0.3, 0.1, -1.2, 2.5],
                [0.7, -0.3, 1.1, -2.0],
                [1.5, 0.2, -0.8, 3.0],
            ),
            (
                [-2.0, 0.35, 0.9, -4.0],
                [-1.4, 0.5, -0.6, 0.9],
                [-0.4, -1.0, 2.2, 0.1],
            ),
        ];
        for (q, qd, qdd) in states {
            kinematics(n, &model, &mut a, &q, true);
            kinematics::forward_kinematics_n(n, &model, &mut b, &q);
            let mut err: f64 = 0.0;
            for i in 0..n {
                err = err.max((a.body_rotation[i] - b.body_rotation[i]).amax());
                err = err.max(diff(&a.joint_origin[i], &b.joint_origin[i]));
                err = err.max(diff(&a.joint_axis[i], &b.joint_axis[i]));
                err = err.max(diff(&a.com[i], &b.com[i]));
                err = err.max((a.inertia_world[i] - b.inertia_world[i]).amax() * 100.0);
            }
            err = err.max(diff(&a.ee_position, &b.ee_position));
            err = err.max((a.ee_rotation.matrix() - b.ee_rotation.matrix()).amax());
            assert!(err < 1e-13, "kinematics at {q:?}: {err:e}");
            for (qd, qdd) in [
                (None, None),
                (Some(&qd[..]), None),
                (Some(&qd[..]), Some(&qdd[..])),
            ] {
                rnea(n, &model, &mut a, qd, qdd, model.gravity);
                dynamics::rnea_n(n, &model, &mut b, qd, qdd, model.gravity);
                let e = (&a.tau - &b.tau).amax();
                assert!(e < 1e-12, "rnea at {q:?}: {e:e}\n{}\n{}", a.tau, b.tau);
            }
            crba(n, &model, &mut a);
            dynamics::crba_n(n, &model, &mut b);
            let e = (&a.mass_matrix - &b.mass_matrix).amax();
            assert!(e < 1e-13, "crba at {q:?}: {e:e}");
        }
    }

    #[test]
    fn a_chain_turned_out_of_the_plane_is_not_planar() {
        let planar = Model::from_urdf_str(URDF, None).unwrap();
        let tilted = URDF.replace(r#"rpy="0 0 1.1""#, r#"rpy="0 0.01 1.1""#);
        let off_axis = URDF.replace(r#"xyz="0 0 -1""#, r#"xyz="0 0.01 -1""#);
        let slide_up = URDF.replace(r#"xyz="0.6 0.8 0""#, r#"xyz="0.6 0.8 0.01""#);
        assert!(is_planar_chain(&planar));
        for text in [tilted, off_axis, slide_up] {
            assert!(!is_planar_chain(
                &Model::from_urdf_str(&text, None).unwrap()
            ));
        }
    }
}
