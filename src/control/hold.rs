//! Holding a pose: an inner loop alone, driven to a fixed joint target.

use super::inner::{InnerLoop, JointTarget};
use super::{Controller, Signal};
use crate::plant::Observation;

/// `controller.target = "hold"`: the inner loop ([`InnerLoop`]: the ADP
/// critic or computed torque) with the constant joint target `q_r = q*`,
/// `q̇_r = q̈_r = 0` — no outer loop, no CLIK. In: the observation. Out:
/// the inner loop's torque. Signals: `q_r{i}`, then the inner loop's.
pub struct HoldPose {
    q_hold: Vec<f64>,
    zeros: Vec<f64>,
    inner: Box<dyn InnerLoop>,
    name: String,
}

impl HoldPose {
    /// Hold `q_hold` (rad or m per joint) with `inner`.
    pub fn new(q_hold: Vec<f64>, inner: Box<dyn InnerLoop>) -> Self {
        let name = format!("hold+{}", inner.name());
        HoldPose {
            zeros: vec![0.0; q_hold.len()],
            q_hold,
            inner,
            name,
        }
    }

    /// The inner loop.
    pub fn inner(&self) -> &dyn InnerLoop {
        self.inner.as_ref()
    }
}

impl Controller for HoldPose {
    fn name(&self) -> &str {
        &self.name
    }

    fn compute(&mut self, obs: &Observation, tau: &mut [f64]) {
        let target = JointTarget {
            q_r: &self.q_hold,
            qd_r: &self.zeros,
            qdd_r: &self.zeros,
        };
        self.inner.torque(obs, &target, tau);
    }

    fn signals(&self) -> Vec<Signal> {
        let mut v: Vec<Signal> = (0..self.q_hold.len())
            .map(|i| Signal::new(format!("q_r{i}"), "rad", "joint target held (robot.q0)"))
            .collect();
        v.extend(self.inner.signals());
        v
    }

    fn write_signals(&self, out: &mut [f64]) {
        let n = self.q_hold.len();
        out[..n].copy_from_slice(&self.q_hold);
        self.inner.write_signals(&mut out[n..]);
    }

    fn log_columns(&self) -> Vec<String> {
        self.inner.log_columns()
    }

    fn drain_log(&mut self, out: &mut Vec<f64>) {
        self.inner.drain_log(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An inner loop that answers `q_r − q` and records what it was given.
    struct Echo;

    impl InnerLoop for Echo {
        fn name(&self) -> &'static str {
            "echo"
        }
        fn torque(&mut self, obs: &Observation, t: &JointTarget<'_>, tau: &mut [f64]) {
            for i in 0..tau.len() {
                tau[i] = t.q_r[i] - obs.q[i] + 10.0 * (t.qd_r[i] + t.qdd_r[i]);
            }
        }
    }

    #[test]
    fn the_target_is_the_held_pose_at_rest() {
        let mut h = HoldPose::new(vec![0.5, -1.0], Box::new(Echo));
        assert_eq!(h.name(), "hold+echo");
        let mut obs = Observation::zeros(2);
        obs.q = vec![0.25, -0.5];
        let mut tau = [0.0; 2];
        h.compute(&obs, &mut tau);
        assert_eq!(tau, [0.25, -0.5]);
        let mut row = [0.0; 2];
        h.write_signals(&mut row);
        assert_eq!(row, [0.5, -1.0]);
        assert_eq!(h.signals()[1].name, "q_r1");
    }
}
