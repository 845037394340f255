//! Outer loops: the block that turns the desired trajectory `x_d` and the
//! sensed force into the reference `x_r` the arm tracks (the paper's Fig. 1,
//! "trajectory modifier").
//!
//! - [`OptimalModifier`]: the paper's law (16) with an ARE-optimal or
//!   learnt gain, latched at first contact and low-pass filtered.
//! - [`FixedAdmittance`]: a fixed mass–damper–spring admittance (baseline).
//! - [`Passthrough`]: `x_r = x_d` (the probing episode, joint-space runs).
//!
//! Each is an [`OuterLoop`]: fixed inputs in, an [`OuterOutput`] out, testable
//! with no plant.

mod fixed;
mod optimal;

pub use fixed::{FixedAdmittance, FixedAdmittanceConfig, PerAxis};
pub use optimal::{ModifierSettings, OptimalModifier};

use nalgebra::Vector3;

/// What an outer loop reads at one control step, in task-frame
/// coordinates `[c_n, c_1, c_2]` (normal, two tangents; on the paper's wall
/// `[x, y, z]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterInput {
    /// Time, s.
    pub t: f64,
    /// Desired position, m.
    pub x_d: [f64; 3],
    /// Desired velocity, m/s.
    pub xd_dot: [f64; 3],
    /// Sensed force on the end effector, N: along the normal (+ pushes the
    /// end effector back, out of the surface), then along each tangent.
    pub force: [f64; 3],
    /// Whether the sensor reads contact.
    pub contact: bool,
}

/// What an outer loop gives at one control step (task-frame coordinates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OuterOutput {
    /// Modified reference `x_r`, m.
    pub x_r: [f64; 3],
    /// Its rate `ẋ_r`, m/s.
    pub xr_dot: [f64; 3],
    /// The unfiltered law's value of the normal coordinate of `x_r` (= that
    /// of `x_d` while the law is off), m.
    pub x_r_law: f64,
    /// The modification is on (first contact has happened).
    pub active: bool,
}

/// A block `(x_d, ẋ_d, F, contact) → (x_r, ẋ_r)`, stepped once per control
/// period, in the task frame. The composed controller keeps the result in
/// the arm's reach ([`clamp_to_workspace`]).
pub trait OuterLoop: Send {
    /// Short name (`optimal_modifier`, `fixed_admittance`, `passthrough`).
    fn name(&self) -> &'static str;
    /// One control step.
    fn step(&mut self, input: &OuterInput) -> OuterOutput;
}

/// `x_r = x_d`, `ẋ_r = ẋ_d`: the reference the probing episode tracks.
#[derive(Debug, Clone, Default)]
pub struct Passthrough;

impl OuterLoop for Passthrough {
    fn name(&self) -> &'static str {
        "passthrough"
    }

    fn step(&mut self, i: &OuterInput) -> OuterOutput {
        // `+ 0.0`: the same arithmetic as a modifier whose law is off, so a
        // probing run is bit-identical to one through a disabled modifier.
        OuterOutput {
            x_r: [i.x_d[0] + 0.0, i.x_d[1], i.x_d[2]],
            xr_dot: [i.xd_dot[0] + 0.0, i.xd_dot[1], i.xd_dot[2]],
            x_r_law: i.x_d[0],
            active: false,
        }
    }
}

/// The reachable region about the arm's base: the shell `r_min ≤ ‖p − c‖ ≤
/// r_max`, measured in the `x–y` plane for a planar arm (which does not
/// move its tip in z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Centre `c` (the first joint's origin), world, m.
    pub centre: Vector3<f64>,
    /// `(r_min, r_max)`, m.
    pub radii: (f64, f64),
    /// Distances in the `x–y` plane only.
    pub planar: bool,
}

impl Workspace {
    /// How far `p` (world, m) is from the centre: in the `x–y` plane for a
    /// planar arm.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        let d = p - self.centre;
        if self.planar {
            d.x.hypot(d.y)
        } else {
            d.x.hypot(d.y).hypot(d.z)
        }
    }
}

/// Pull a reference point `p` (world, m) that lies outside the workspace
/// back onto it, radially about its centre; a clamped reference gets zero
/// rate. Returns `(p, ṗ, clamped)`. A non-finite `p` is clamped to `c +
/// (r_min, 0, 0)`.
pub fn clamp_to_workspace(
    p: Vector3<f64>,
    v: Vector3<f64>,
    w: &Workspace,
) -> (Vector3<f64>, Vector3<f64>, bool) {
    let d = p - w.centre;
    let radius = w.distance(&p);
    let (lo, hi) = w.radii;
    if (lo..=hi).contains(&radius) {
        return (p, v, false);
    }
    let target_r = radius.clamp(lo, hi);
    let scale = if radius > 1e-12 && radius.is_finite() {
        target_r / radius
    } else {
        0.0
    };
    let moved = if scale > 0.0 {
        let z = if w.planar { d.z } else { d.z * scale };
        Vector3::new(d.x * scale, d.y * scale, z)
    } else {
        Vector3::new(if target_r.is_finite() { target_r } else { lo }, 0.0, 0.0)
    };
    (w.centre + moved, Vector3::zeros(), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passthrough_gives_x_d() {
        let mut p = Passthrough;
        let i = OuterInput {
            t: 0.0,
            x_d: [0.3, 0.5, 0.1],
            xd_dot: [-0.1, 0.0, 0.2],
            force: [5.0, 1.0, 0.0],
            contact: true,
        };
        let o = p.step(&i);
        assert_eq!(
            (o.x_r, o.xr_dot, o.x_r_law, o.active),
            ([0.3, 0.5, 0.1], [-0.1, 0.0, 0.2], 0.3, false)
        );
    }

    fn planar(radii: (f64, f64)) -> Workspace {
        Workspace {
            centre: Vector3::zeros(),
            radii,
            planar: true,
        }
    }

    #[test]
    fn clamp_keeps_inside_points_and_maps_outside_ones_radially() {
        let v = Vector3::new(1.0, 2.0, 0.0);
        let w = planar((0.1, 1.0));
        let p = Vector3::new(0.3, 0.4, 7.0);
        assert_eq!(clamp_to_workspace(p, v, &w), (p, v, false));
        let (x, v2, c) = clamp_to_workspace(Vector3::new(0.03, 0.04, 7.0), v, &w);
        assert!(c && v2 == Vector3::zeros());
        // A planar arm's height is neither measured nor moved.
        assert!((x - Vector3::new(0.06, 0.08, 7.0)).norm() < 1e-15, "{x}");
        let (x, _, c) = clamp_to_workspace(Vector3::new(f64::NAN, 0.0, 0.0), v, &w);
        assert!(c && x == Vector3::new(0.1, 0.0, 0.0));
        // In space, about the centre, the height counts.
        let w = Workspace {
            centre: Vector3::new(0.0, 0.0, 0.5),
            radii: (0.0, 1.0),
            planar: false,
        };
        let (x, _, c) = clamp_to_workspace(Vector3::new(0.0, 1.2, 2.1), v, &w);
        assert!(c && (x - Vector3::new(0.0, 0.6, 1.3)).norm() < 1e-15, "{x}");
        let p = Vector3::new(0.0, 0.6, 1.2);
        assert!(!clamp_to_workspace(p, v, &w).2);
    }
}
