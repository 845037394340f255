//! A fixed-parameter admittance, the baseline for the optimal modifier (16):
//! the reference yields to the sensed force like a mass–damper–spring, as in
//! ROS 2's `admittance_controller`.

use super::{clamp_to_workspace, ModifierOutput};

/// Parameters of the admittance `M_a ë + D_a ė + K_a e = F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedAdmittanceConfig {
    /// Virtual mass `M_a`, kg (> 0; scenario default 0.1).
    pub mass: f64,
    /// Virtual damping `D_a`, N·s/m (≥ 0; scenario default 0.7, about
    /// critical with the defaults).
    pub damping: f64,
    /// Virtual stiffness `K_a`, N/m (≥ 0; scenario default 1).
    pub stiffness: f64,
    /// Control period, s.
    pub dt: f64,
    /// Reachable annulus about the base `(r_min, r_max)`, m, as in
    /// [`ModifierConfig::workspace`](super::ModifierConfig::workspace).
    pub workspace: (f64, f64),
}

/// The fixed admittance trajectory modifier.
///
/// In: desired `x_d, ẋ_d` (m, m/s, task space), sensed force `F` along x
/// (N, + pushes the end effector back) and the contact flag. Out:
/// [`ModifierOutput`] with `x_r = x_d + [e, 0]`, `ẋ_r = ẋ_d + [ė, 0]`,
/// where `M_a ë + D_a ė + K_a e = F` is integrated by semi-implicit Euler at
/// the control period from `e = ė = 0`. It acts from the first step (with no
/// force it leaves `x_r = x_d`); `active` reports that contact has been seen.
/// In steady contact with `x_d → 0` it settles where `K_a x = G_E (x0 − x)`.
#[derive(Debug, Clone)]
pub struct FixedAdmittance {
    cfg: FixedAdmittanceConfig,
    /// Displacement `e`, m.
    e: f64,
    /// Its rate `ė`, m/s.
    edot: f64,
    contact_seen: bool,
    clamped_steps: u64,
}

impl FixedAdmittance {
    /// A fixed admittance; a non-positive mass or negative damping or
    /// stiffness is refused.
    pub fn new(cfg: FixedAdmittanceConfig) -> Result<Self, String> {
        let ok = |v: f64, pos: bool| v.is_finite() && if pos { v > 0.0 } else { v >= 0.0 };
        if !(ok(cfg.mass, true) && ok(cfg.damping, false) && ok(cfg.stiffness, false)) {
            return Err(format!(
                "fixed admittance M_a = {}, D_a = {}, K_a = {}: need M_a > 0, D_a ≥ 0, K_a ≥ 0",
                cfg.mass, cfg.damping, cfg.stiffness
            ));
        }
        Ok(Self {
            cfg,
            e: 0.0,
            edot: 0.0,
            contact_seen: false,
            clamped_steps: 0,
        })
    }

    /// Steps at which `x_r` had to be clamped to the workspace.
    pub fn clamped_steps(&self) -> u64 {
        self.clamped_steps
    }

    /// One control step.
    pub fn step(
        &mut self,
        x_d: [f64; 2],
        xd_dot: [f64; 2],
        force: f64,
        contact: bool,
    ) -> ModifierOutput {
        let c = &self.cfg;
        self.contact_seen |= contact;
        let edd = (force - c.damping * self.edot - c.stiffness * self.e) / c.mass;
        self.edot += c.dt * edd;
        self.e += c.dt * self.edot;
        let law = x_d[0] + self.e;
        let (x_r, xr_dot, clamped) = clamp_to_workspace(
            [law, x_d[1]],
            [xd_dot[0] + self.edot, xd_dot[1]],
            c.workspace,
        );
        if clamped {
            self.clamped_steps += 1;
        }
        ModifierOutput {
            x_r,
            xr_dot,
            x_r_law: law,
            active: self.contact_seen,
            clamped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> FixedAdmittanceConfig {
        FixedAdmittanceConfig {
            mass: 0.1,
            damping: 0.7,
            stiffness: 1.0,
            dt: 1e-3,
            workspace: (0.01, 0.99),
        }
    }

    #[test]
    fn no_force_leaves_the_reference_alone() {
        let mut a = FixedAdmittance::new(cfg()).unwrap();
        for _ in 0..100 {
            let o = a.step([0.3, 0.5], [-0.1, 0.0], 0.0, false);
            assert_eq!(o.x_r, [0.3, 0.5]);
            assert_eq!(o.xr_dot, [-0.1, 0.0]);
            assert!(!o.active);
        }
    }

    #[test]
    fn constant_force_settles_at_f_over_k_with_the_second_order_step_response() {
        let mut a = FixedAdmittance::new(cfg()).unwrap();
        let (f, xd) = (0.02, 0.03);
        let mut peak: f64 = 0.0;
        let mut o = ModifierOutput::default();
        for _ in 0..20_000 {
            o = a.step([xd, 0.5], [0.0, 0.0], f, true);
            peak = peak.max(o.x_r[0] - xd);
        }
        assert!(o.active);
        assert!((o.x_r[0] - xd - f / 1.0).abs() < 1e-9, "{}", o.x_r[0]);
        // ζ = 0.7 / (2 √(0.1 · 1)) = 1.107: overdamped, no overshoot.
        assert!(peak <= f / 1.0 * (1.0 + 1e-6), "peak {peak}");
        // Underdamped (D_a = 0.1, ζ = 0.158): overshoot e^(−πζ/√(1−ζ²)) ≈ 60 %.
        let mut a = FixedAdmittance::new(FixedAdmittanceConfig {
            damping: 0.1,
            ..cfg()
        })
        .unwrap();
        let mut peak: f64 = 0.0;
        for _ in 0..5_000 {
            peak = peak.max(a.step([xd, 0.5], [0.0, 0.0], f, true).x_r[0] - xd);
        }
        let zeta: f64 = 0.1 / (2.0 * 0.1f64.sqrt());
        let expect = 1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((peak / f - expect).abs() < 0.01, "{} vs {expect}", peak / f);
    }

    #[test]
    fn bad_parameters_and_runaway_references() {
        for (m, d, k) in [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, f64::NAN)] {
            let c = FixedAdmittanceConfig {
                mass: m,
                damping: d,
                stiffness: k,
                ..cfg()
            };
            assert!(FixedAdmittance::new(c).is_err(), "{m} {d} {k}");
        }
        // A huge force pushes x_r out of reach: clamped, finite, counted.
        let mut a = FixedAdmittance::new(cfg()).unwrap();
        let mut o = ModifierOutput::default();
        for _ in 0..5_000 {
            o = a.step([0.3, 0.5], [0.0, 0.0], 1e6, true);
        }
        assert!(o.clamped && o.x_r.iter().all(|v| v.is_finite()));
        assert!((o.x_r[0].hypot(o.x_r[1]) - 0.99).abs() < 1e-9);
        assert!(a.clamped_steps() > 0);
    }
}
