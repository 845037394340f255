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

pub use fixed::{FixedAdmittance, FixedAdmittanceConfig};
pub use optimal::{ModifierSettings, OptimalModifier};

/// What an outer loop reads at one control step (task space `(x, y)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterInput {
    /// Time, s.
    pub t: f64,
    /// Desired position `x_d`, m.
    pub x_d: [f64; 2],
    /// Desired velocity `ẋ_d`, m/s.
    pub xd_dot: [f64; 2],
    /// Sensed force along x, N (+ pushes the end effector back, out of the surface).
    pub force: f64,
    /// Whether the sensor reads contact.
    pub contact: bool,
}

/// What an outer loop gives at one control step (task space `(x, y)`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OuterOutput {
    /// Modified reference `x_r`, m.
    pub x_r: [f64; 2],
    /// Its rate `ẋ_r`, m/s.
    pub xr_dot: [f64; 2],
    /// The unfiltered law's value of `x_r`'s x component (= `x_d` while the
    /// law is off), m.
    pub x_r_law: f64,
    /// The modification is on (first contact has happened).
    pub active: bool,
    /// `x_r` was clamped to the workspace this step.
    pub clamped: bool,
}

/// A block `(x_d, ẋ_d, F, contact) → (x_r, ẋ_r)`, stepped once per control period.
pub trait OuterLoop: Send {
    /// Short name (`optimal_modifier`, `fixed_admittance`, `passthrough`).
    fn name(&self) -> &'static str;
    /// One control step.
    fn step(&mut self, input: &OuterInput) -> OuterOutput;
    /// Steps at which `x_r` had to be clamped to the workspace so far.
    fn clamped_steps(&self) -> u64;
}

/// `x_r = x_d`, `ẋ_r = ẋ_d`, clamped to the workspace like the other outer
/// loops: the reference the probing episode tracks.
#[derive(Debug, Clone)]
pub struct Passthrough {
    workspace: (f64, f64),
    clamped_steps: u64,
}

impl Passthrough {
    /// A passthrough that keeps `x_r` in the annulus `workspace = (r_min, r_max)`, m.
    pub fn new(workspace: (f64, f64)) -> Self {
        Self {
            workspace,
            clamped_steps: 0,
        }
    }
}

impl OuterLoop for Passthrough {
    fn name(&self) -> &'static str {
        "passthrough"
    }

    fn step(&mut self, i: &OuterInput) -> OuterOutput {
        // `+ 0.0`: the same arithmetic as a modifier whose law is off, so a
        // probing run is bit-identical to one through a disabled modifier.
        let (x_r, xr_dot, clamped) = clamp_to_workspace(
            [i.x_d[0] + 0.0, i.x_d[1]],
            [i.xd_dot[0] + 0.0, i.xd_dot[1]],
            self.workspace,
        );
        self.clamped_steps += u64::from(clamped);
        OuterOutput {
            x_r,
            xr_dot,
            x_r_law: i.x_d[0],
            active: false,
            clamped,
        }
    }

    fn clamped_steps(&self) -> u64 {
        self.clamped_steps
    }
}

/// Pull a task-space reference `x_r` (m) that lies outside the reachable
/// annulus `workspace = (r_min, r_max)` about the base (m) back onto it,
/// radially; a clamped reference gets zero rate. Returns `(x_r, ẋ_r,
/// clamped)`. A non-finite `x_r` is clamped to `(r_min, 0)`.
pub fn clamp_to_workspace(
    x_r: [f64; 2],
    xr_dot: [f64; 2],
    workspace: (f64, f64),
) -> ([f64; 2], [f64; 2], bool) {
    let radius = x_r[0].hypot(x_r[1]);
    let (lo, hi) = workspace;
    if (lo..=hi).contains(&radius) {
        return (x_r, xr_dot, false);
    }
    let target_r = radius.clamp(lo, hi);
    let scale = if radius > 1e-12 && radius.is_finite() {
        target_r / radius
    } else {
        0.0
    };
    let x = if scale > 0.0 {
        [x_r[0] * scale, x_r[1] * scale]
    } else {
        [if target_r.is_finite() { target_r } else { lo }, 0.0]
    };
    (x, [0.0, 0.0], true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passthrough_gives_x_d_and_clamps() {
        let mut p = Passthrough::new((0.1, 0.9));
        let i = OuterInput {
            t: 0.0,
            x_d: [0.3, 0.5],
            xd_dot: [-0.1, 0.0],
            force: 5.0,
            contact: true,
        };
        let o = p.step(&i);
        assert_eq!(
            (o.x_r, o.xr_dot, o.active, o.clamped),
            ([0.3, 0.5], [-0.1, 0.0], false, false)
        );
        let o = p.step(&OuterInput {
            x_d: [2.0, 0.0],
            ..i
        });
        assert!(o.clamped && (o.x_r[0] - 0.9).abs() < 1e-15 && o.xr_dot == [0.0, 0.0]);
        assert_eq!(p.clamped_steps(), 1);
    }

    #[test]
    fn clamp_keeps_inside_points_and_maps_outside_ones_radially() {
        let (x, v, c) = clamp_to_workspace([0.3, 0.4], [1.0, 2.0], (0.1, 1.0));
        assert_eq!((x, v, c), ([0.3, 0.4], [1.0, 2.0], false));
        let (x, _, c) = clamp_to_workspace([0.03, 0.04], [1.0, 2.0], (0.1, 1.0));
        assert!(c && (x[0] - 0.06).abs() < 1e-15 && (x[1] - 0.08).abs() < 1e-15);
        let (x, _, c) = clamp_to_workspace([f64::NAN, 0.0], [0.0, 0.0], (0.1, 1.0));
        assert!(c && x == [0.1, 0.0]);
    }
}
