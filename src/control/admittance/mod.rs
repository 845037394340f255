//! The optimal admittance trajectory modifier (paper §3.1, eq. 7–16).
//!
//! - [`AdmittanceDesign`]: the design model (8) and cost (9–10), and its
//!   optimal gain `K_e^opt` from the ARE (11).
//! - [`pi`]: the data-driven policy iteration (12)–(14) that learns
//!   `K_e^pro` from measured `ξ` and `F`.
//! - [`TrajectoryModifier`]: the law (16), latched at first contact and
//!   low-pass filtered.
//! - [`FixedAdmittance`]: the baseline a reviewer asks for, a fixed
//!   mass–damper–spring admittance in place of (16).

pub mod are;
pub mod fixed;
pub mod pi;

pub use fixed::{FixedAdmittance, FixedAdmittanceConfig};

use nalgebra::DMatrix;

/// The design model (eq. 6–8) and the cost weights (eq. 9–10), scalar
/// case `m = 1` as in the paper: `ξ = [x, x_d]`,
/// `A_e = [[−G_E/C_E, 0], [0, U_d]]`, `B_e = [−1/C_E, 0]ᵀ`,
/// `Q_E = [[Q_E1, −Q_E1], [−Q_E1, Q_E1]]`, `R_E`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdmittanceDesign {
    /// Environment damping `C_E`, N·s/m (default 0.1). > 0.
    pub damping: f64,
    /// Environment stiffness `G_E`, N/m (default 1.0).
    pub stiffness: f64,
    /// Reference generator `ẋ_d = U_d x_d`, 1/s (default −0.5).
    pub u_d: f64,
    /// Tracking weight `Q_E1` (default 1.0).
    pub q_e1: f64,
    /// Force weight `R_E` (default 1.0). > 0.
    pub r_e: f64,
}

impl Default for AdmittanceDesign {
    fn default() -> Self {
        Self {
            damping: 0.1,
            stiffness: 1.0,
            u_d: -0.5,
            q_e1: 1.0,
            r_e: 1.0,
        }
    }
}

impl AdmittanceDesign {
    /// `A_e` (2 × 2), eq. (8).
    pub fn a_e(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 2, &[-self.stiffness / self.damping, 0.0, 0.0, self.u_d])
    }
    /// `B_e` (2 × 1), eq. (8).
    pub fn b_e(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 1, &[-1.0 / self.damping, 0.0])
    }
    /// `Q_E` (2 × 2), eq. (10).
    pub fn q_e(&self) -> DMatrix<f64> {
        let q = self.q_e1;
        DMatrix::from_row_slice(2, 2, &[q, -q, -q, q])
    }
    /// `R_E` (1 × 1).
    pub fn r_e(&self) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, self.r_e)
    }
    /// `K_e^opt = R_E⁻¹ B_eᵀ P` from the ARE (11) with these parameters.
    pub fn optimal_gain(&self) -> Result<are::AreSolution, are::AreError> {
        are::solve_care(&self.a_e(), &self.b_e(), &self.q_e(), &self.r_e())
    }
}

/// Settings of the trajectory modifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModifierConfig {
    /// The gain `K_e = [K_e1, K_e2]` used in (16). `K_e1 ≠ 0`.
    pub k: [f64; 2],
    /// Time constant of the low-pass filter on `x_r − x_d`, s (default 0.05). ≥ 0 (0: no filter).
    pub filter_time_constant: f64,
    /// Feed the filtered modification's derivative into `ẋ_r` (default true).
    pub feedforward: bool,
    /// Control period, s.
    pub dt: f64,
    /// Reachable annulus about the base: `(r_min, r_max)`, m. A modified
    /// reference outside it is pulled back onto it and counted.
    pub workspace: (f64, f64),
    /// Whether the modification is on at all (off: `x_r = x_d` always, as
    /// in the probing episode). Default true.
    pub enabled: bool,
}

/// Output of one modifier step, task space `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModifierOutput {
    /// Modified reference `x_r`, m.
    pub x_r: [f64; 2],
    /// Its rate `ẋ_r`, m/s.
    pub xr_dot: [f64; 2],
    /// The unfiltered law (16) value of `x_r`'s x component (= `x_d` before contact), m.
    pub x_r_law: f64,
    /// The law is latched on (first contact has happened).
    pub active: bool,
    /// `x_r` was clamped to the workspace this step.
    pub clamped: bool,
}

/// The trajectory modifier, eq. (16): `x_r = −K_e1⁻¹ F − K_e1⁻¹ K_e2 x_d`.
///
/// In: desired `x_d, ẋ_d` (m, m/s, task space), sensed force `F` along x
/// (N, + pushes the end effector back) and the contact flag. Out:
/// [`ModifierOutput`]. Before the first contact `x_r = x_d`; from the first
/// step with contact the law holds for the rest of the run; the modification
/// `x_r − x_d` passes a first-order low-pass filter (spec §3 [choice]).
#[derive(Debug, Clone)]
pub struct TrajectoryModifier {
    cfg: ModifierConfig,
    latched: bool,
    filtered: f64,
    clamped_steps: u64,
    latched_at: Option<f64>,
}

impl TrajectoryModifier {
    /// A modifier with the given settings; `K_e1 = 0` is refused.
    pub fn new(cfg: ModifierConfig) -> Result<Self, String> {
        if !(cfg.k[0].is_finite() && cfg.k[1].is_finite()) || cfg.k[0] == 0.0 {
            return Err(format!(
                "gain K_e = {:?} cannot be used in law (16): K_e1 must be finite and non-zero",
                cfg.k
            ));
        }
        Ok(Self {
            cfg,
            latched: false,
            filtered: 0.0,
            clamped_steps: 0,
            latched_at: None,
        })
    }

    /// Steps at which `x_r` had to be clamped to the workspace.
    pub fn clamped_steps(&self) -> u64 {
        self.clamped_steps
    }

    /// Time of the first contact, when the law latched on (s).
    pub fn latched_at(&self) -> Option<f64> {
        self.latched_at
    }

    /// One control step at time `t` (s).
    pub fn step(
        &mut self,
        t: f64,
        x_d: [f64; 2],
        xd_dot: [f64; 2],
        force: f64,
        contact: bool,
    ) -> ModifierOutput {
        let [k1, k2] = self.cfg.k;
        if self.cfg.enabled && contact && !self.latched {
            self.latched = true;
            self.latched_at = Some(t);
        }
        let law = if self.latched {
            -force / k1 - k2 / k1 * x_d[0]
        } else {
            x_d[0]
        };
        let target = law - x_d[0];
        let prev = self.filtered;
        let tau = self.cfg.filter_time_constant;
        self.filtered = if tau > 0.0 {
            let a = 1.0 - (-self.cfg.dt / tau).exp();
            prev + a * (target - prev)
        } else {
            target
        };
        let rate = if self.cfg.feedforward {
            (self.filtered - prev) / self.cfg.dt
        } else {
            0.0
        };
        let x_r = [x_d[0] + self.filtered, x_d[1]];
        let xr_dot = [xd_dot[0] + rate, xd_dot[1]];
        let (x_r, xr_dot, clamped) = clamp_to_workspace(x_r, xr_dot, self.cfg.workspace);
        if clamped {
            self.clamped_steps += 1;
        }
        ModifierOutput {
            x_r,
            xr_dot,
            x_r_law: law,
            active: self.latched,
            clamped,
        }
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

    fn cfg() -> ModifierConfig {
        ModifierConfig {
            k: [-0.41421, 0.68296],
            filter_time_constant: 0.05,
            feedforward: true,
            dt: 1e-3,
            workspace: (0.01, 0.99),
            enabled: true,
        }
    }

    #[test]
    fn optimal_gain_for_the_paper_defaults() {
        let s = AdmittanceDesign::default().optimal_gain().unwrap();
        assert!((s.k[(0, 0)] - -0.41421).abs() < 1e-5, "{}", s.k);
        assert!((s.k[(0, 1)] - 0.68296).abs() < 1e-5, "{}", s.k);
        assert!(s.residual < 1e-10);
    }

    #[test]
    fn modifier_passes_x_d_until_contact_then_follows_law_16() {
        let mut m = TrajectoryModifier::new(cfg()).unwrap();
        let out = m.step(0.0, [0.2, 0.5], [-0.1, 0.0], 0.0, false);
        assert_eq!(out.x_r, [0.2, 0.5]);
        assert_eq!(out.xr_dot, [-0.1, 0.0]);
        assert!(!out.active);
        // Contact: the law's target is −F/K1 − K2/K1 x_d; filtered, it converges there.
        let (f, xd) = (0.02, 0.03);
        let law = -f / -0.41421 - 0.68296 / -0.41421 * xd;
        let mut last = out;
        for k in 0..2000 {
            last = m.step(1.0 + k as f64 * 1e-3, [xd, 0.5], [0.0, 0.0], f, k == 0);
        }
        assert!(last.active, "latched even after contact is lost");
        assert!((last.x_r[0] - law).abs() < 1e-9, "{} vs {law}", last.x_r[0]);
        assert_eq!(m.latched_at(), Some(1.0));
        // One filter time constant after latching, 63 % of the step.
        let mut m = TrajectoryModifier::new(cfg()).unwrap();
        let mut x = 0.0;
        for k in 0..50 {
            x = m.step(k as f64 * 1e-3, [xd, 0.5], [0.0, 0.0], f, true).x_r[0];
        }
        let frac = (x - xd) / (law - xd);
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 0.01, "{frac}");
    }

    #[test]
    fn modifier_clamps_to_the_workspace_and_counts() {
        let mut m = TrajectoryModifier::new(ModifierConfig {
            filter_time_constant: 0.0,
            ..cfg()
        })
        .unwrap();
        // A huge force drives the law far outside the reach.
        let out = m.step(0.0, [0.3, 0.5], [0.0, 0.0], 100.0, true);
        assert!(out.clamped);
        let r = out.x_r[0].hypot(out.x_r[1]);
        assert!((r - 0.99).abs() < 1e-12 && out.x_r.iter().all(|v| v.is_finite()));
        assert_eq!(m.clamped_steps(), 1);
        assert!(TrajectoryModifier::new(ModifierConfig {
            k: [0.0, 1.0],
            ..cfg()
        })
        .is_err());
    }
}
