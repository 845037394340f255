//! The paper's trajectory modifier, eq. (16): `x_r = −K_e1⁻¹ F − K_e1⁻¹ K_e2 x_d`.

use super::{OuterInput, OuterLoop, OuterOutput};
use crate::control::admittance::AdmittanceConfig;
use crate::control::ControlError;

/// What the optimal modifier needs beyond its gain: the filter and
/// feed-forward choices of `[admittance]` and the control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModifierSettings {
    /// Time constant of the low-pass filter on `x_r − x_d`, s (0: no filter).
    pub filter_time_constant: f64,
    /// Feed the filtered modification's derivative into `ẋ_r`.
    pub feedforward: bool,
    /// Control period, s.
    pub dt: f64,
}

impl ModifierSettings {
    /// The settings of `[admittance]` at control period `dt`.
    pub fn from_config(cfg: &AdmittanceConfig, dt: f64) -> Self {
        Self {
            filter_time_constant: cfg.filter_time_constant,
            feedforward: cfg.modification_feedforward,
            dt,
        }
    }
}

/// The trajectory modifier (16), along the task frame's normal: `x` is the
/// normal coordinate `c_n` and `F` the sensed force along the normal; the
/// tangential coordinates pass unchanged.
///
/// In: [`OuterInput`]. Out: [`OuterOutput`]. Before the first contact
/// `x_r = x_d`; from the first step with contact the law holds for the rest
/// of the run (a contact lost for a step does not switch it off, which would
/// make `x_r` jump back); the modification `x_r − x_d` passes a first-order
/// low-pass filter so the law's step at first contact does not reach the
/// torque loop as an impulse.
#[derive(Debug, Clone)]
pub struct OptimalModifier {
    k: [f64; 2],
    cfg: ModifierSettings,
    latched: bool,
    filtered: f64,
    latched_at: Option<f64>,
}

impl OptimalModifier {
    /// A modifier with gain `k = [K_e1, K_e2]`; `K_e1 = 0` is refused.
    pub fn new(k: [f64; 2], cfg: ModifierSettings) -> Result<Self, ControlError> {
        if !(k[0].is_finite() && k[1].is_finite()) || k[0] == 0.0 {
            return Err(ControlError::UnusableGain { k });
        }
        Ok(Self {
            k,
            cfg,
            latched: false,
            filtered: 0.0,
            latched_at: None,
        })
    }

    /// Time of the first contact, when the law latched on (s).
    pub fn latched_at(&self) -> Option<f64> {
        self.latched_at
    }
}

impl OuterLoop for OptimalModifier {
    fn name(&self) -> &'static str {
        "optimal_modifier"
    }

    fn step(&mut self, i: &OuterInput) -> OuterOutput {
        let (x_d, xd_dot) = (i.x_d, i.xd_dot);
        let [k1, k2] = self.k;
        if i.contact && !self.latched {
            self.latched = true;
            self.latched_at = Some(i.t);
        }
        let law = if self.latched {
            -i.force[0] / k1 - k2 / k1 * x_d[0]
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
        OuterOutput {
            x_r: [x_d[0] + self.filtered, x_d[1], x_d[2]],
            xr_dot: [xd_dot[0] + rate, xd_dot[1], xd_dot[2]],
            x_r_law: law,
            active: self.latched,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: [f64; 2] = [-0.41421, 0.68296];

    fn cfg() -> ModifierSettings {
        ModifierSettings {
            filter_time_constant: 0.05,
            feedforward: true,
            dt: 1e-3,
        }
    }

    fn input(t: f64, x_d: [f64; 2], force: f64, contact: bool) -> OuterInput {
        OuterInput {
            t,
            x_d: [x_d[0], x_d[1], 0.25],
            xd_dot: [0.0, 0.0, 0.0],
            // The tangential forces do not enter the law.
            force: [force, 3.0, -4.0],
            contact,
        }
    }

    #[test]
    fn modifier_passes_x_d_until_contact_then_follows_law_16() {
        let mut m = OptimalModifier::new(K, cfg()).unwrap();
        let out = m.step(&OuterInput {
            xd_dot: [-0.1, 0.0, 0.0],
            ..input(0.0, [0.2, 0.5], 0.0, false)
        });
        assert_eq!(out.x_r, [0.2, 0.5, 0.25]);
        assert_eq!(out.xr_dot, [-0.1, 0.0, 0.0]);
        assert!(!out.active);
        // Contact: the law's target is −F/K1 − K2/K1 x_d; filtered, it converges there.
        let (f, xd) = (0.02, 0.03);
        let law = -f / K[0] - K[1] / K[0] * xd;
        let mut last = out;
        for k in 0..2000 {
            last = m.step(&input(1.0 + k as f64 * 1e-3, [xd, 0.5], f, k == 0));
        }
        assert!(last.active, "latched even after contact is lost");
        assert!((last.x_r[0] - law).abs() < 1e-9, "{} vs {law}", last.x_r[0]);
        assert_eq!([last.x_r[1], last.x_r[2]], [0.5, 0.25]);
        assert_eq!(m.latched_at(), Some(1.0));
        // One filter time constant after latching, 63.2 % of the step (the
        // discrete filter at dt/τ = 0.02 is within 0.3 % of the continuous one).
        let mut m = OptimalModifier::new(K, cfg()).unwrap();
        let mut x = 0.0;
        for k in 0..50 {
            x = m.step(&input(k as f64 * 1e-3, [xd, 0.5], f, true)).x_r[0];
        }
        let frac = (x - xd) / (law - xd);
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 0.003, "{frac}");
    }

    #[test]
    fn feedforward_is_the_rate_of_the_filtered_modification() {
        let mut m = OptimalModifier::new(K, cfg()).unwrap();
        let (f, xd) = (0.02, 0.03);
        let a = m.step(&input(0.0, [xd, 0.5], f, true));
        let b = m.step(&input(1e-3, [xd, 0.5], f, true));
        assert!((b.xr_dot[0] - (b.x_r[0] - a.x_r[0]) / 1e-3).abs() < 1e-9);
        let mut m = OptimalModifier::new(
            K,
            ModifierSettings {
                feedforward: false,
                ..cfg()
            },
        )
        .unwrap();
        assert_eq!(
            m.step(&input(0.0, [xd, 0.5], f, true)).xr_dot,
            [0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn an_unusable_gain_is_refused() {
        assert!(OptimalModifier::new([0.0, 1.0], cfg()).is_err());
        assert!(OptimalModifier::new([f64::NAN, 1.0], cfg()).is_err());
    }
}
