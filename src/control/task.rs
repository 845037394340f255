//! The task frame: the surface's normal and two tangents, about an origin.
//!
//! The paper works in world `(x, y)` against a wall normal to x. On any
//! other face the same scheme works in the face's own coordinates: the
//! *normal coordinate* `c_n = (p − o)·n` (the paper's `x`), and two
//! tangential ones `c_1 = (p − o)·t_1`, `c_2 = (p − o)·t_2` (the paper's
//! `y`, and the height its planar arm never leaves). `(n, t_1, t_2)` is a
//! right-handed orthonormal basis.

use nalgebra::Vector3;

/// An orthonormal frame `(n, t_1, t_2)` about an origin `o`, world frame.
///
/// In: task coordinates `[c_n, c_1, c_2]` or world vectors. Out: the other.
/// For [`TaskFrame::world`] (the paper's: `o = 0`, `n = x̂`, `t_1 = ŷ`,
/// `t_2 = ẑ`) both maps are exact identities of the floating-point values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskFrame {
    /// Origin `o`, m, world.
    pub origin: Vector3<f64>,
    /// Normal `n`, unit: out of the surface's material, toward the robot.
    pub normal: Vector3<f64>,
    /// First tangent `t_1`, unit.
    pub t1: Vector3<f64>,
    /// Second tangent `t_2 = n × t_1`, unit.
    pub t2: Vector3<f64>,
}

impl TaskFrame {
    /// The world frame itself: the paper's task frame.
    pub fn world() -> Self {
        Self {
            origin: Vector3::zeros(),
            normal: Vector3::x(),
            t1: Vector3::y(),
            t2: Vector3::z(),
        }
    }

    /// The frame about `origin` with normal `normal` (normalised; nonzero)
    /// and first tangent along `tangent` projected onto the face
    /// (normalised). With no `tangent`, or one along the normal, world `ŷ`
    /// is projected, or world `x̂` when the normal is within 25° of `ŷ`.
    /// `None` when `normal` is zero or not finite.
    pub fn new(
        origin: Vector3<f64>,
        normal: Vector3<f64>,
        tangent: Option<Vector3<f64>>,
    ) -> Option<Self> {
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0) {
            return None;
        }
        let n = if len == 1.0 { normal } else { normal / len };
        let project = |v: Vector3<f64>| {
            let t = v - n * v.dot(&n);
            let l = t.norm();
            (l > 1e-6 * v.norm()).then(|| if l == 1.0 { t } else { t / l })
        };
        // With no tangent given, the face's own (so that the task's t_1 and
        // the plate's sides agree).
        let fallback = crate::plant::Surface::tangent_hint(&n);
        let t1 = tangent.and_then(project).or_else(|| project(fallback))?;
        Some(Self {
            origin,
            normal: n,
            t1,
            t2: n.cross(&t1),
        })
    }

    /// World point of task coordinates `c = [c_n, c_1, c_2]`, m.
    pub fn point(&self, c: [f64; 3]) -> Vector3<f64> {
        self.origin + self.normal * c[0] + self.t1 * c[1] + self.t2 * c[2]
    }

    /// World vector of task components `v = [v_n, v_1, v_2]` (a rate, a force).
    pub fn vector(&self, v: [f64; 3]) -> Vector3<f64> {
        self.normal * v[0] + self.t1 * v[1] + self.t2 * v[2]
    }

    /// Task coordinates of a world point `p`: `[(p − o)·n, (p − o)·t_1, (p − o)·t_2]`.
    pub fn coords(&self, p: &Vector3<f64>) -> [f64; 3] {
        self.components(&(p - self.origin))
    }

    /// Task components of a world vector `v`: `[v·n, v·t_1, v·t_2]`.
    pub fn components(&self, v: &Vector3<f64>) -> [f64; 3] {
        [v.dot(&self.normal), v.dot(&self.t1), v.dot(&self.t2)]
    }

    /// Whether this is exactly [`TaskFrame::world`].
    pub fn is_world(&self) -> bool {
        *self == Self::world()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_world_frame_maps_values_to_themselves_exactly() {
        let f = TaskFrame::world();
        for c in [[0.3, 0.5, 0.0], [-1e-300, 7.25, -3.5], [0.1, -0.2, 0.3]] {
            let p = f.point(c);
            assert_eq!([p.x, p.y, p.z], c);
            assert_eq!(f.coords(&p), c);
            assert_eq!(f.components(&f.vector(c)), c);
        }
        assert!(f.is_world());
        assert_eq!(
            TaskFrame::new(Vector3::zeros(), Vector3::x(), None),
            Some(f)
        );
    }

    #[test]
    fn a_turned_frame_is_orthonormal_right_handed_and_inverts() {
        let n = Vector3::new(1.0, 1.0, 0.5);
        let f = TaskFrame::new(Vector3::new(0.1, -0.2, 0.3), n, None).unwrap();
        assert!((f.normal - n.normalize()).norm() < 1e-15);
        for (a, b) in [(f.normal, f.t1), (f.t1, f.t2), (f.t2, f.normal)] {
            assert!(a.dot(&b).abs() < 1e-15);
            assert!((a.norm() - 1.0).abs() < 1e-15);
        }
        assert!((f.normal.cross(&f.t1) - f.t2).norm() < 1e-15);
        // t1 is world y projected on the face.
        assert!(f.t1.y > 0.0 && f.t1.dot(&Vector3::y()) > 0.5);
        let c = [0.05, -0.02, 0.4];
        let back = f.coords(&f.point(c));
        assert!((0..3).all(|i| (back[i] - c[i]).abs() < 1e-15), "{back:?}");
    }

    #[test]
    fn a_table_takes_the_given_tangent_or_falls_back() {
        let up = Vector3::z();
        let f = TaskFrame::new(Vector3::zeros(), up, Some(Vector3::x())).unwrap();
        assert_eq!((f.t1, f.t2), (Vector3::x(), Vector3::y()));
        // A tangent along the normal is no tangent: world y is projected.
        let f = TaskFrame::new(Vector3::zeros(), up, Some(up * 2.0)).unwrap();
        assert_eq!(f.t1, Vector3::y());
        // A normal along y takes x.
        let f = TaskFrame::new(Vector3::zeros(), -Vector3::y(), None).unwrap();
        assert_eq!(f.t1, Vector3::x());
        assert!(TaskFrame::new(Vector3::zeros(), Vector3::zeros(), None).is_none());
        assert!(TaskFrame::new(Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 1.0), None).is_none());
    }
}
