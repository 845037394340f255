//! Computed torque, the model-based baseline for the critic.

use super::{InnerLoop, JointTarget};
use crate::config::{check, check_each, InvalidSetting};
use crate::control::ControlError;
use crate::model::{self, Data, Model};
use crate::plant::Observation;
use std::sync::Arc;

/// Gains of the computed-torque baseline. Scenario section `[computed_torque]`.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct ComputedTorqueConfig {
    /// Natural frequency `ω` of the joint error dynamics, rad/s, > 0
    /// (`K_p = ω²`, `K_d = 2ζω`). Default 30.
    pub natural_frequency: f64,
    /// Damping ratio `ζ`, > 0. Default 1 (critical).
    pub damping_ratio: f64,
}

impl Default for ComputedTorqueConfig {
    fn default() -> Self {
        Self {
            natural_frequency: 30.0,
            damping_ratio: 1.0,
        }
    }
}

impl ComputedTorqueConfig {
    /// Range checks (keys `natural_frequency`, `damping_ratio`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check(
            "natural_frequency",
            self.natural_frequency,
            |v| v > 0.0,
            "> 0 rad/s",
        )?;
        check("damping_ratio", self.damping_ratio, |v| v > 0.0, "> 0")
    }
}

/// `τ = sat_A(M(q)(q̈_r − K_d q̇_e − K_p q_e) + C(q, q̇) q̇ + G(q))`, `q_e = q − q_r`,
/// each joint clamped to its own bound `A_i`.
///
/// In: observation and joint target. Out: `τ`, `|τ_i| ≤ A_i` (the command
/// may sit on the bound). No signals.
pub struct ComputedTorque {
    model: Arc<Model>,
    data: Data,
    kp: f64,
    kd: f64,
    /// `A_i` (n).
    torque_bound: Vec<f64>,
    col: Vec<f64>,
}

impl ComputedTorque {
    /// Computed torque for `model`, joint `i` saturated at `±torque_bound[i]`
    /// (N·m, each > 0): one entry per joint, or one for every joint.
    pub fn new(
        model: Arc<Model>,
        cfg: ComputedTorqueConfig,
        torque_bound: &[f64],
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        let n = model.dof();
        let torque_bound = match torque_bound.len() {
            1 => vec![torque_bound[0]; n],
            m if m == n => torque_bound.to_vec(),
            m => {
                return Err(InvalidSetting::new(
                    "torque_bound",
                    format!("{m} entries"),
                    format!("1 entry or {n} (one per joint)"),
                )
                .into())
            }
        };
        check_each("torque_bound", &torque_bound, |v| v > 0.0, "> 0 N·m")?;
        let (w, z) = (cfg.natural_frequency, cfg.damping_ratio);
        Ok(Self {
            data: Data::new(&model),
            kp: w * w,
            kd: 2.0 * z * w,
            torque_bound,
            col: vec![0.0; model.dof()],
            model,
        })
    }
}

impl InnerLoop for ComputedTorque {
    fn name(&self) -> &'static str {
        "computed_torque"
    }

    fn torque(&mut self, obs: &Observation, target: &JointTarget<'_>, tau: &mut [f64]) {
        let n = self.col.len();
        model::bias_torques(&self.model, &mut self.data, &obs.q, &obs.qd);
        model::crba_after_fk(&self.model, &mut self.data);
        for i in 0..n {
            let qe = obs.q[i] - target.q_r[i];
            let qde = obs.qd[i] - target.qd_r[i];
            self.col[i] = target.qdd_r[i] - self.kd * qde - self.kp * qe;
        }
        let m = &self.data.mass_matrix;
        for i in 0..n {
            let mut v = self.data.tau[i];
            for j in 0..n {
                v += m[(i, j)] * self.col[j];
            }
            let a = self.torque_bound[i];
            tau[i] = v.clamp(-a, a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_and_bound_out_of_range_are_refused_by_name() {
        let model = Arc::new(
            Model::from_urdf_str(include_str!("../../../urdf/two_link_planar.urdf"), None).unwrap(),
        );
        let ok = ComputedTorqueConfig::default();
        assert!(ComputedTorque::new(model.clone(), ok, &[6.0]).is_ok());
        assert!(ComputedTorque::new(model.clone(), ok, &[6.0, 2.0]).is_ok());
        for (cfg, a, key) in [
            (
                ComputedTorqueConfig {
                    natural_frequency: 0.0,
                    ..ok
                },
                vec![6.0],
                "natural_frequency",
            ),
            (
                ComputedTorqueConfig {
                    damping_ratio: f64::NAN,
                    ..ok
                },
                vec![6.0],
                "damping_ratio",
            ),
            (
                ComputedTorqueConfig {
                    damping_ratio: 0.0,
                    ..ok
                },
                vec![6.0],
                "damping_ratio",
            ),
            (ok, vec![-1.0], "torque_bound[0]"),
            (ok, vec![6.0, 0.0], "torque_bound[1]"),
            (ok, vec![6.0, f64::NAN], "torque_bound[1]"),
            (ok, vec![6.0; 3], "torque_bound"),
            (ok, vec![], "torque_bound"),
        ] {
            let e = ComputedTorque::new(model.clone(), cfg, &a)
                .err()
                .expect("refused");
            assert!(
                matches!(&e, ControlError::Setting(s) if s.key == key),
                "{e}"
            );
        }
    }

    #[test]
    fn each_joint_is_clamped_to_its_own_bound() {
        // Mutation seen caught: every joint clamped to torque_bound[0].
        let model = Arc::new(
            Model::from_urdf_str(include_str!("../../../urdf/two_link_planar.urdf"), None).unwrap(),
        );
        let cfg = ComputedTorqueConfig::default();
        let mut free = ComputedTorque::new(model.clone(), cfg, &[1e9]).unwrap();
        let mut ct = ComputedTorque::new(model, cfg, &[0.5, 1000.0]).unwrap();
        let mut obs = Observation::zeros(2);
        obs.q = vec![0.3, 1.2];
        obs.qd = vec![-0.4, 0.7];
        let (q_r, zero) = ([0.1, 1.0], [0.0; 2]);
        let target = JointTarget {
            q_r: &q_r,
            qd_r: &zero,
            qdd_r: &zero,
        };
        let (mut v, mut tau) = ([0.0; 2], [0.0; 2]);
        free.torque(&obs, &target, &mut v);
        ct.torque(&obs, &target, &mut tau);
        assert!(
            v[0].abs() > 0.5 && v[1].abs() > 0.5 && v[1].abs() < 1000.0,
            "{v:?}"
        );
        assert_eq!(tau, [0.5f64.copysign(v[0]), v[1]]);
    }
}
