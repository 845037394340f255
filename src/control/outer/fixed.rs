//! A fixed-parameter admittance, the baseline for the optimal modifier (16):
//! the reference yields to the sensed force like a mass–damper–spring, as in
//! ROS 2's `admittance_controller`.

use super::{OuterInput, OuterLoop, OuterOutput};
use crate::config::{check, check_each, InvalidSetting};
use crate::control::ControlError;

/// One value for the normal axis, or one per task-frame axis `[normal,
/// t_1, t_2]`.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(untagged)]
pub enum PerAxis {
    /// The normal axis's value (the tangential axes take the same, if selected).
    One(f64),
    /// `[normal, t_1, t_2]`.
    Three([f64; 3]),
}

impl std::fmt::Display for PerAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PerAxis::One(v) => write!(f, "{v}"),
            PerAxis::Three([a, b, c]) => write!(f, "[{a}, {b}, {c}]"),
        }
    }
}

impl PerAxis {
    /// The value for axis `k` (0 normal, 1 and 2 the tangents).
    pub fn axis(&self, k: usize) -> f64 {
        match self {
            PerAxis::One(v) => *v,
            PerAxis::Three(v) => v[k],
        }
    }

    /// [`check`] of the one value (key `key`) or each (`key[k]`).
    fn check(
        &self,
        key: &str,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<(), InvalidSetting> {
        match self {
            PerAxis::One(v) => check(key, *v, ok, expected),
            PerAxis::Three(v) => check_each(key, v, ok, expected),
        }
    }
}

/// Parameters of the admittance `M_a ë + D_a ė + K_a e = F`, per axis of
/// the task frame as in ROS 2's `admittance_controller`. Scenario section
/// `[fixed_admittance]`.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct FixedAdmittanceConfig {
    /// Virtual mass `M_a`, kg, > 0: a number (every axis) or `[normal, t_1,
    /// t_2]`. Default 0.1.
    pub mass: PerAxis,
    /// Virtual damping `D_a`, N·s/m, ≥ 0, likewise. Default 0.7 (damping
    /// ratio about 1.1 with the default mass and stiffness).
    pub damping: PerAxis,
    /// Virtual stiffness `K_a`, N/m, ≥ 0, likewise. Default 1.
    pub stiffness: PerAxis,
    /// Which axes yield to the force, `[normal, t_1, t_2]`; an axis not
    /// selected passes `x_d`. Default `[true, false, false]` (the paper's
    /// baseline: the normal only).
    pub selected_axes: [bool; 3],
}

impl Default for FixedAdmittanceConfig {
    fn default() -> Self {
        Self {
            mass: PerAxis::One(0.1),
            damping: PerAxis::One(0.7),
            stiffness: PerAxis::One(1.0),
            selected_axes: [true, false, false],
        }
    }
}

impl FixedAdmittanceConfig {
    /// Range checks (keys `mass`, `damping`, `stiffness`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.mass.check("mass", |v| v > 0.0, "> 0 kg")?;
        self.damping.check("damping", |v| v >= 0.0, "≥ 0 N·s/m")?;
        self.stiffness.check("stiffness", |v| v >= 0.0, "≥ 0 N/m")
    }
}

/// The fixed admittance trajectory modifier.
///
/// In: desired `x_d, ẋ_d` (m, m/s, task frame), the sensed force `F` (N,
/// task frame; along the normal + pushes the end effector back) and the
/// contact flag. Out: [`OuterOutput`] with `x_r = x_d + e`, `ẋ_r = ẋ_d + ė`,
/// where on each selected axis `M_a ë + D_a ė + K_a e = F` is integrated by
/// semi-implicit Euler at the control period from `e = ė = 0` (`e = 0` on
/// the others). It acts from the first step (with no force it leaves `x_r =
/// x_d`); `active` reports that contact has been seen. In steady contact
/// with `x_d → 0` the normal axis settles where `K_a x = G_E (x0 − x)`.
#[derive(Debug, Clone)]
pub struct FixedAdmittance {
    cfg: FixedAdmittanceConfig,
    dt: f64,
    /// Displacement `e` per axis, m.
    e: [f64; 3],
    /// Its rate `ė`, m/s.
    edot: [f64; 3],
    contact_seen: bool,
}

impl FixedAdmittance {
    /// A fixed admittance at control period `dt` (s); settings out of range
    /// are refused.
    pub fn new(cfg: FixedAdmittanceConfig, dt: f64) -> Result<Self, ControlError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            dt,
            e: [0.0; 3],
            edot: [0.0; 3],
            contact_seen: false,
        })
    }

    /// The displacement `e` (m) and its rate `ė` (m/s) along the normal.
    pub fn state(&self) -> (f64, f64) {
        (self.e[0], self.edot[0])
    }
}

impl OuterLoop for FixedAdmittance {
    fn name(&self) -> &'static str {
        "fixed_admittance"
    }

    fn step(&mut self, i: &OuterInput) -> OuterOutput {
        let c = &self.cfg;
        self.contact_seen |= i.contact;
        let mut x_r = i.x_d;
        let mut xr_dot = i.xd_dot;
        for k in 0..3 {
            if !c.selected_axes[k] {
                continue;
            }
            let (m, d, s) = (c.mass.axis(k), c.damping.axis(k), c.stiffness.axis(k));
            let edd = (i.force[k] - d * self.edot[k] - s * self.e[k]) / m;
            self.edot[k] += self.dt * edd;
            self.e[k] += self.dt * self.edot[k];
            x_r[k] = i.x_d[k] + self.e[k];
            xr_dot[k] = i.xd_dot[k] + self.edot[k];
        }
        OuterOutput {
            x_r,
            xr_dot,
            x_r_law: x_r[0],
            active: self.contact_seen,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> FixedAdmittanceConfig {
        FixedAdmittanceConfig::default()
    }

    fn new(c: FixedAdmittanceConfig) -> Result<FixedAdmittance, ControlError> {
        FixedAdmittance::new(c, 1e-3)
    }

    fn step(
        a: &mut FixedAdmittance,
        x_d: [f64; 2],
        xd_dot: [f64; 2],
        force: f64,
        contact: bool,
    ) -> OuterOutput {
        let o = a.step(&OuterInput {
            t: 0.0,
            x_d: [x_d[0], x_d[1], 0.0],
            xd_dot: [xd_dot[0], xd_dot[1], 0.0],
            // Unselected tangents ignore their forces.
            force: [force, 2.0, -2.0],
            contact,
        });
        assert_eq!((o.x_r[1], o.xr_dot[1]), (x_d[1], xd_dot[1]));
        o
    }

    #[test]
    fn no_force_leaves_the_reference_alone() {
        let mut a = new(cfg()).unwrap();
        for _ in 0..100 {
            let o = step(&mut a, [0.3, 0.5], [-0.1, 0.0], 0.0, false);
            assert_eq!(o.x_r, [0.3, 0.5, 0.0]);
            assert_eq!(o.xr_dot, [-0.1, 0.0, 0.0]);
            assert!(!o.active);
        }
    }

    #[test]
    fn constant_force_settles_at_f_over_k_with_the_second_order_step_response() {
        let mut a = new(cfg()).unwrap();
        let (f, xd) = (0.02, 0.03);
        let mut peak: f64 = 0.0;
        let mut o = OuterOutput::default();
        for _ in 0..20_000 {
            o = step(&mut a, [xd, 0.5], [0.0, 0.0], f, true);
            peak = peak.max(o.x_r[0] - xd);
        }
        assert!(o.active);
        assert!((o.x_r[0] - xd - f / 1.0).abs() < 1e-9, "{}", o.x_r[0]);
        // ζ = 0.7 / (2 √(0.1 · 1)) = 1.107: overdamped, no overshoot.
        assert!(peak <= f / 1.0 * (1.0 + 1e-6), "peak {peak}");
        // Underdamped (D_a = 0.1, ζ = 0.158): overshoot e^(−πζ/√(1−ζ²)) ≈ 60 %.
        let mut a = new(FixedAdmittanceConfig {
            damping: PerAxis::One(0.1),
            ..cfg()
        })
        .unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..5_000 {
            peak = peak.max(step(&mut a, [xd, 0.5], [0.0, 0.0], f, true).x_r[0] - xd);
        }
        let zeta: f64 = 0.1 / (2.0 * 0.1f64.sqrt());
        let expect = 1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((peak / f - expect).abs() < 0.01, "{} vs {expect}", peak / f);
    }

    #[test]
    fn bad_parameters_are_refused() {
        for (m, d, k) in [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, f64::NAN)] {
            let c = FixedAdmittanceConfig {
                mass: PerAxis::One(m),
                damping: PerAxis::One(d),
                stiffness: PerAxis::One(k),
                ..cfg()
            };
            assert!(new(c).is_err(), "{m} {d} {k}");
        }
        let c = FixedAdmittanceConfig {
            mass: PerAxis::Three([0.1, 0.1, -1.0]),
            ..cfg()
        };
        assert!(new(c).is_err());
    }

    #[test]
    fn a_selected_tangent_yields_to_its_own_force_with_its_own_stiffness() {
        let mut a = new(FixedAdmittanceConfig {
            mass: PerAxis::Three([0.1, 0.2, 0.1]),
            damping: PerAxis::Three([0.7, 2.0, 0.7]),
            stiffness: PerAxis::Three([1.0, 4.0, 1.0]),
            selected_axes: [true, true, false],
        })
        .unwrap();
        let mut o = OuterOutput::default();
        for _ in 0..20_000 {
            o = a.step(&OuterInput {
                t: 0.0,
                x_d: [0.03, 0.5, 0.1],
                xd_dot: [0.0; 3],
                force: [0.02, 0.2, 5.0],
                contact: true,
            });
        }
        // e = F / K_a on each selected axis; the third passes x_d.
        assert!((o.x_r[0] - 0.03 - 0.02).abs() < 1e-9, "{:?}", o.x_r);
        assert!((o.x_r[1] - 0.5 - 0.05).abs() < 1e-9, "{:?}", o.x_r);
        assert_eq!(o.x_r[2], 0.1);
    }
}
