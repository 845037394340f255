//! Sensor and actuator imperfections around any plant: a force sensor with
//! bias, seeded Gaussian noise and a low-pass filter, and a torque command
//! that reaches the actuator `k` control steps late.
//!
//! [`Imperfect`] wraps a plant and is itself a [`Plant`], so every
//! controller and the runner see it as one. With every knob off
//! ([`ImperfectConfig::is_ideal`]) the scenario layer does not wrap at all,
//! so ideal runs stay bit-identical to the bare plant.

use super::{Observation, Plant, PlantError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// Settings of the imperfections. All off by default.
#[derive(Debug, Clone, PartialEq)]
pub struct ImperfectConfig {
    /// Standard deviation of the Gaussian noise added to each axis of the
    /// sensed force, per control-step sample, N (default 0: none).
    pub force_noise_std: f64,
    /// Constant offset added to the sensed force, world frame, N
    /// (default `[0, 0, 0]`).
    pub force_bias: [f64; 3],
    /// Time constant of the first-order low-pass filter on the sensed force
    /// (after bias and noise), s (default 0: no filter). The filter starts
    /// at the first reading.
    pub force_filter_time_constant: f64,
    /// Control steps between a torque command and its application, ≥ 0
    /// (default 0). The first `k` steps apply zero torque.
    pub torque_delay_steps: usize,
    /// Seed of the noise generator (ChaCha8), default 0. The same seed gives
    /// the same noise sequence on every machine.
    pub seed: u64,
}

impl Default for ImperfectConfig {
    fn default() -> Self {
        Self {
            force_noise_std: 0.0,
            force_bias: [0.0; 3],
            force_filter_time_constant: 0.0,
            torque_delay_steps: 0,
            seed: 0,
        }
    }
}

impl ImperfectConfig {
    /// `true` when every knob is off (the wrapper would change nothing).
    pub fn is_ideal(&self) -> bool {
        self.force_noise_std == 0.0
            && self.force_bias == [0.0; 3]
            && self.force_filter_time_constant == 0.0
            && self.torque_delay_steps == 0
    }

    /// Range checks: non-negative finite noise and time constant, finite bias.
    pub fn validate(&self) -> Result<(), PlantError> {
        let bad = |key, value: String, expected: &str| {
            Err(PlantError::BadConfig {
                key,
                value,
                expected: expected.to_string(),
            })
        };
        if !(self.force_noise_std.is_finite() && self.force_noise_std >= 0.0) {
            return bad("force_noise_std", self.force_noise_std.to_string(), "≥ 0 N");
        }
        if self.force_bias.iter().any(|b| !b.is_finite()) {
            return bad(
                "force_bias",
                format!("{:?}", self.force_bias),
                "finite values, N",
            );
        }
        if !(self.force_filter_time_constant.is_finite() && self.force_filter_time_constant >= 0.0)
        {
            return bad(
                "force_filter_time_constant",
                self.force_filter_time_constant.to_string(),
                "≥ 0 s",
            );
        }
        Ok(())
    }
}

/// A plant seen through an imperfect force sensor and a delayed actuator.
///
/// In: torque commands (n, N·m), each applied `torque_delay_steps` steps
/// later (zeros first). Out: the inner plant's [`Observation`] with `force`
/// replaced by `lowpass(F + bias + noise)`; `contact` stays the inner
/// plant's (the contact solver's, or `x ≤ x0` on the analytic plant), so a
/// noisy reading does not by itself latch the trajectory modifier.
pub struct Imperfect {
    inner: Box<dyn Plant + Send>,
    cfg: ImperfectConfig,
    rng: ChaCha8Rng,
    /// Filter coefficient `1 − e^(−dt/τ)` (1: no filter).
    alpha: f64,
    /// Filter state, N, 3; `None` before the first reading.
    filtered: Option<[f64; 3]>,
    /// Commands waiting, oldest first; `torque_delay_steps` of them, n each.
    queue: VecDeque<Vec<f64>>,
    /// The command handed to the inner plant this step, n.
    current: Vec<f64>,
    obs: Observation,
}

impl Imperfect {
    /// Wrap `inner`. Errors if a setting is out of range.
    pub fn new(inner: Box<dyn Plant + Send>, cfg: ImperfectConfig) -> Result<Self, PlantError> {
        cfg.validate()?;
        let n = inner.dof();
        let dt = inner.control_period();
        let tau = cfg.force_filter_time_constant;
        let alpha = if tau > 0.0 {
            1.0 - (-dt / tau).exp()
        } else {
            1.0
        };
        let queue = (0..cfg.torque_delay_steps).map(|_| vec![0.0; n]).collect();
        let mut plant = Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            obs: inner.observation().clone(),
            inner,
            cfg,
            alpha,
            filtered: None,
            queue,
            current: vec![0.0; n],
        };
        plant.sense();
        Ok(plant)
    }

    fn sense(&mut self) {
        let src = self.inner.observation();
        self.obs.clone_from(src);
        let sigma = self.cfg.force_noise_std;
        let mut f = [0.0; 3];
        for (a, v) in f.iter_mut().enumerate() {
            let noise = if sigma > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                sigma * z
            } else {
                0.0
            };
            *v = src.force[a] + self.cfg.force_bias[a] + noise;
        }
        let out = match self.filtered {
            Some(prev) => {
                let mut y = prev;
                for a in 0..3 {
                    y[a] += self.alpha * (f[a] - prev[a]);
                }
                y
            }
            None => f,
        };
        self.filtered = Some(out);
        self.obs.force.x = out[0];
        self.obs.force.y = out[1];
        self.obs.force.z = out[2];
    }
}

impl Plant for Imperfect {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn control_period(&self) -> f64 {
        self.inner.control_period()
    }
    fn observation(&self) -> &Observation {
        &self.obs
    }
    fn applied_torque(&self) -> &[f64] {
        self.inner.applied_torque()
    }
    fn step(&mut self, tau: &[f64]) -> Result<(), PlantError> {
        match self.queue.pop_front() {
            Some(mut oldest) => {
                std::mem::swap(&mut self.current, &mut oldest);
                oldest.copy_from_slice(tau);
                self.queue.push_back(oldest);
            }
            None => self.current.copy_from_slice(tau),
        }
        let r = self.inner.step(&self.current);
        self.sense();
        r
    }
}
