//! Conversions between nalgebra's types (the model's) and Rapier's own math
//! types, and URDF inertia to Rapier mass properties.

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::MassProperties;

/// nalgebra isometry → Rapier pose.
pub(super) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// Rapier pose → nalgebra isometry.
pub(super) fn to_iso(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::new_unchecked(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// nalgebra vector → Rapier vector.
pub(super) fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// Rapier vector → nalgebra vector.
pub(super) fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Mass properties from a mass, a body-frame COM and the inertia tensor about
/// it; diagonal tensors are passed exactly, others diagonalised by Rapier.
pub(super) fn mass_properties(
    mass: f64,
    com: &Vector3<f64>,
    inertia: &Matrix3<f64>,
) -> MassProperties {
    let c = to_vec(com);
    let off = inertia[(0, 1)] != 0.0
        || inertia[(0, 2)] != 0.0
        || inertia[(1, 2)] != 0.0
        || inertia[(1, 0)] != 0.0
        || inertia[(2, 0)] != 0.0
        || inertia[(2, 1)] != 0.0;
    if off {
        let m = rapier3d_f64::math::Matrix::from_cols(
            Vector::new(inertia[(0, 0)], inertia[(1, 0)], inertia[(2, 0)]),
            Vector::new(inertia[(0, 1)], inertia[(1, 1)], inertia[(2, 1)]),
            Vector::new(inertia[(0, 2)], inertia[(1, 2)], inertia[(2, 2)]),
        );
        MassProperties::with_inertia_matrix(c, mass, m)
    } else {
        MassProperties::new(
            c,
            mass,
            Vector::new(inertia[(0, 0)], inertia[(1, 1)], inertia[(2, 2)]),
        )
    }
}
