//! The paper's task: learn `K_e^pro` in a probing episode, run the task
//! with a chosen gain, and summarise the run (`summary.json`).

use super::{Coordinates, GainChoice, PlantKind, Scenario, ScenarioError};
use crate::control::admittance::pi::{policy_iteration, IntervalData};
use crate::control::admittance::{AdmittanceDesign, FixedAdmittanceConfig, ModifierConfig};
use crate::control::clik::ClikConfig;
use crate::control::stack::{InnerLoop, OuterLoop};
use crate::control::{AdpAdmittance, SinusoidTorque, StackConfig};
use crate::model::Model;
use crate::sim::{self, Record, RunOptions, RunResult};
use serde::Serialize;
use std::sync::Arc;

/// What the policy iteration learnt, and from what.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LearnedGain {
    /// `absolute` or `contact`.
    pub coordinates: String,
    /// `K_e^pro = [K_e1, K_e2]`.
    pub k: [f64; 2],
    /// The learnt `P` (2 × 2).
    pub p: [[f64; 2]; 2],
    /// `rank [I_ξξ, I_ξF]` (eq. 13) and the rank it needs.
    pub rank: usize,
    /// The rank condition's target, `n(n+1)/2 + nm` = 5.
    pub rank_needed: usize,
    /// Data intervals used.
    pub intervals: usize,
    /// Iterations to convergence.
    pub iterations: usize,
    /// `‖p̂^(k) − p̂^(k−1)‖` per iteration.
    pub residuals: Vec<f64>,
    /// `x̂0`, the first-contact position (m), used by `contact` coordinates.
    pub first_contact_x: Option<f64>,
    /// `‖K_e^pro − K_e^opt‖_max`.
    pub distance_to_opt: f64,
}

/// Errors of the task jobs.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// Scenario or model problem.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The controller could not be built (IK, gain).
    #[error("controller: {0}")]
    Controller(String),
    /// The ARE for `K_e^opt` failed.
    #[error("K_e^opt: {0}")]
    Are(#[from] crate::control::admittance::are::AreError),
    /// The probing episode gave no usable gain.
    #[error("learning K_e^pro ({coordinates} coordinates): {message}")]
    Learning {
        coordinates: String,
        message: String,
    },
    /// Writing outputs failed.
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
}

/// The design model of the scenario (true `C_E, G_E`, the cost weights).
pub fn design(s: &Scenario) -> AdmittanceDesign {
    AdmittanceDesign {
        damping: s.surface.damping,
        stiffness: s.surface.stiffness,
        u_d: s.reference.u_d,
        q_e1: s.admittance.q_e1,
        r_e: s.admittance.r_e,
    }
}

/// `K_e^opt` of the scenario.
pub fn optimal_gain(s: &Scenario) -> Result<[f64; 2], TaskError> {
    let sol = design(s).optimal_gain()?;
    Ok([sol.k[(0, 0)], sol.k[(0, 1)]])
}

/// Build the paper's controller for the scenario with gain `k` — or, by
/// `controller.kind`, one of its baselines (computed torque in place of the
/// critic, a fixed admittance in place of (16)); `probing` turns the
/// modification off and adds the probe to the x reference.
pub fn build_stack(
    s: &Scenario,
    model: &Arc<Model>,
    k: [f64; 2],
    probing: bool,
) -> Result<AdpAdmittance, TaskError> {
    let (inner, reach) = model.reach_radii();
    let margin = s.admittance.workspace_margin;
    let mut critic = s.critic.clone();
    critic.torque_bound = s.robot.torque_limit;
    let cfg = StackConfig {
        reference: s.reference,
        modifier: ModifierConfig {
            k,
            filter_time_constant: s.admittance.filter_time_constant,
            feedforward: s.admittance.modification_feedforward,
            dt: s.timing.control_period,
            workspace: (inner + margin, (reach - margin).max(inner + margin)),
            enabled: !probing,
        },
        outer: match s.controller.kind {
            super::ControllerKind::FixedAdmittance if !probing => {
                OuterLoop::Fixed(FixedAdmittanceConfig {
                    mass: s.fixed_admittance.mass,
                    damping: s.fixed_admittance.damping,
                    stiffness: s.fixed_admittance.stiffness,
                    dt: s.timing.control_period,
                    workspace: (inner + margin, (reach - margin).max(inner + margin)),
                })
            }
            _ => OuterLoop::Optimal,
        },
        inner: match s.controller.kind {
            super::ControllerKind::ComputedTorque => InnerLoop::ComputedTorque {
                natural_frequency: s.computed_torque.natural_frequency,
                damping_ratio: s.computed_torque.damping_ratio,
            },
            _ => InnerLoop::Critic,
        },
        clik: ClikConfig {
            kf: s.clik.kf,
            rho: s.clik.rho,
            dt: s.timing.control_period,
            accel_filter: s.clik.accel_filter,
        },
        critic,
        lambda: s.controller.lambda,
        probe: if probing {
            s.learning.probe.clone()
        } else {
            Vec::new()
        },
        weight_log_every: s.output.weight_log_every,
    };
    AdpAdmittance::new(model.clone(), cfg, &s.robot.q0).map_err(TaskError::Controller)
}

fn options(s: &Scenario, duration: f64) -> RunOptions {
    RunOptions {
        duration,
        log_every: 1,
        max_joint_speed: s.timing.max_joint_speed,
    }
}

/// Interval data of eq. (12) from a probing record: intervals of
/// `learning.sample_period` whose two ends both read contact.
pub fn interval_data(
    s: &Scenario,
    record: &Record,
    coords: Coordinates,
) -> (IntervalData, Option<f64>) {
    let col = |n: &str| record.column(n).unwrap_or_default();
    let (x, xd, f, contact) = (col("x"), col("x_d"), col("fx"), col("contact"));
    let dt = s.timing.control_period;
    let per = ((s.learning.sample_period / dt).round() as usize).max(1);
    let first = contact.iter().position(|&c| c > 0.5);
    let x0_hat = first.map(|i| x[i]);
    let shift = match coords {
        Coordinates::Absolute => 0.0,
        Coordinates::Contact => x0_hat.unwrap_or(0.0),
    };
    let mut data = IntervalData::new(2, 1);
    let mut xs = Vec::new();
    let mut us = Vec::new();
    let rows = x.len();
    let mut k = first.unwrap_or(rows);
    while k + per < rows {
        if contact[k] > 0.5 && contact[k + per] > 0.5 {
            xs.clear();
            us.clear();
            let idx: Vec<usize> = if s.learning.fine_integration {
                (k..=k + per).collect()
            } else {
                vec![k, k + per]
            };
            for &i in &idx {
                xs.push(x[i] - shift);
                xs.push(xd[i]);
                us.push(f[i]);
            }
            let h = if s.learning.fine_integration {
                dt
            } else {
                dt * per as f64
            };
            data.push_interval(&xs, &us, h);
        }
        k += per;
    }
    (data, x0_hat)
}

/// The probing episode on the scenario's scene: the task reference plus
/// the probe, no modification; then the policy iteration on its data.
pub fn learn_gain(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    coords: Coordinates,
) -> Result<(LearnedGain, RunResult), TaskError> {
    let mut plant = s.build_plant(kind, model)?;
    let k_opt = optimal_gain(s)?;
    let mut ctrl = build_stack(s, model, k_opt, true)?;
    let result = sim::run(plant.as_mut(), &mut ctrl, &options(s, s.learning.duration));
    let name = match coords {
        Coordinates::Absolute => "absolute",
        Coordinates::Contact => "contact",
    };
    let fail = |message: String| TaskError::Learning {
        coordinates: name.into(),
        message,
    };
    if !result.completed {
        return Err(fail(format!(
            "the probing episode stopped: {}",
            result.stop_reason.clone().unwrap_or_default()
        )));
    }
    let (data, x0_hat) = interval_data(s, &result.record, coords);
    if x0_hat.is_none() {
        return Err(fail(
            "the end effector never touched the surface during probing".into(),
        ));
    }
    let d = design(s);
    let pi = policy_iteration(
        &data,
        &d.q_e(),
        &d.r_e(),
        &nalgebra::DMatrix::zeros(1, 2),
        s.learning.eps,
        s.learning.max_iterations,
    )
    .map_err(|e| fail(e.to_string()))?;
    let k = [pi.k[(0, 0)], pi.k[(0, 1)]];
    let (_, need) = data.rank();
    Ok((
        LearnedGain {
            coordinates: name.into(),
            k,
            p: [[pi.p[(0, 0)], pi.p[(0, 1)]], [pi.p[(1, 0)], pi.p[(1, 1)]]],
            rank: pi.rank,
            rank_needed: need,
            intervals: pi.intervals,
            iterations: pi.iterations,
            residuals: pi.residuals,
            first_contact_x: x0_hat,
            distance_to_opt: (k[0] - k_opt[0]).abs().max((k[1] - k_opt[1]).abs()),
        },
        result,
    ))
}

/// The gain the scenario asks for (learning it if needed).
pub fn resolve_gain(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
) -> Result<([f64; 2], Option<LearnedGain>), TaskError> {
    match s.admittance.gain {
        GainChoice::Opt => Ok((optimal_gain(s)?, None)),
        GainChoice::Manual => Ok((s.admittance.manual_gain, None)),
        GainChoice::Pro | GainChoice::ProContact => {
            let coords = if s.admittance.gain == GainChoice::Pro {
                Coordinates::Absolute
            } else {
                Coordinates::Contact
            };
            let (g, _) = learn_gain(s, kind, model, coords)?;
            Ok((g.k, Some(g)))
        }
    }
}

/// Everything a task run produced.
pub struct TaskRun {
    /// The recorded run.
    pub result: RunResult,
    /// Its summary.
    pub summary: Summary,
    /// Weight log rows `[t, ŵ…]` (empty for non-ADP controllers).
    pub weights: Vec<f64>,
    /// Number of critic nodes `l` (0 for non-ADP controllers).
    pub nodes: usize,
}

/// Run the scenario's task on one plant with gain `k`.
pub fn run_task(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    k: [f64; 2],
    learned: Option<LearnedGain>,
) -> Result<TaskRun, TaskError> {
    run_task_with_sink(s, kind, model, k, learned, None)
}

/// [`run_task`], handing the recorded rows to `sink` as the run goes (e.g.
/// a [`CsvStream`](crate::sim::CsvStream) writing `timeseries.csv`).
pub fn run_task_with_sink(
    s: &Scenario,
    kind: PlantKind,
    model: &Arc<Model>,
    k: [f64; 2],
    learned: Option<LearnedGain>,
    sink: Option<&mut dyn sim::RowSink>,
) -> Result<TaskRun, TaskError> {
    let mut plant = s.build_plant(kind, model)?;
    let opts = RunOptions {
        duration: s.timing.duration,
        log_every: 1,
        max_joint_speed: s.timing.max_joint_speed,
    };
    let (result, weights, nodes, clamped) = match s.controller.kind {
        super::ControllerKind::Adp
        | super::ControllerKind::ComputedTorque
        | super::ControllerKind::FixedAdmittance => {
            let mut ctrl = build_stack(s, model, k, false)?;
            ctrl.reserve_weight_log((s.timing.duration / s.timing.control_period) as u64);
            let r = sim::run_with_sink(plant.as_mut(), &mut ctrl, &opts, sink);
            (
                r,
                ctrl.weight_log().to_vec(),
                ctrl.critic_nodes(),
                ctrl.clamped_steps(),
            )
        }
        super::ControllerKind::OpenLoop => {
            let mut ctrl = SinusoidTorque {
                terms: s.open_loop.terms.clone(),
            };
            (
                sim::run_with_sink(plant.as_mut(), &mut ctrl, &opts, sink),
                Vec::new(),
                0,
                0,
            )
        }
    };
    let summary = summarise(s, kind, &result, k, learned, &weights, nodes, clamped)?;
    Ok(TaskRun {
        result,
        summary,
        weights,
        nodes,
    })
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `analytic` or `rapier`.
    pub plant: String,
    /// Scenario name.
    pub scenario: String,
    /// Controller kind.
    pub controller: String,
    /// Simulated duration asked for, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Control steps taken.
    pub steps: u64,
    /// Reached the end.
    pub completed: bool,
    /// Why not.
    pub stop_reason: Option<String>,
    /// Largest applied `|τ_i|`, N·m, per joint.
    pub max_abs_torque: Vec<f64>,
    /// Fraction of (step, joint) samples with `|τ| ≥ 0.99 A`.
    pub saturated_fraction: f64,
    /// First time the sensor read contact, s.
    pub contact_onset_s: Option<f64>,
    /// Number of contact ↔ no-contact changes.
    pub contact_transitions: u64,
    /// Largest sensed force along x, N.
    pub peak_force_n: f64,
    /// Mean of `x0 − x` over the last 5 s, m.
    pub steady_penetration_m: f64,
    /// `x0 (1 − 1/√2)`-style prediction of the law for the gain used:
    /// the `x` where `K_e1 x = G_E (x0 − x)`, as penetration, m.
    pub predicted_penetration_m: Option<f64>,
    /// RMS of `x − x_r`, `y − y_r` from contact onset to the end, m.
    pub tracking_rms_m: [f64; 2],
    /// Max of `|x − x_r|`, `|y − y_r|` over the same span, m.
    pub tracking_max_m: [f64; 2],
    /// RMS of `x − x_r`, `y − y_r` over the 1 s before contact, m.
    pub tracking_rms_before_contact_m: [f64; 2],
    /// `∫ (Q_E1 (x − x_d)² + R_E F²) dt` over the run, eq. (9).
    pub cost_admittance: f64,
    /// `∫ (ψ(s) + U(τ)) dt` over the run, eq. (19) (NaN, `null` in JSON,
    /// for controllers without the critic).
    pub cost_critic: f64,
    /// The gain used, `[K_e1, K_e2]`.
    pub ke: [f64; 2],
    /// `K_e^opt` for this scenario.
    pub ke_opt: [f64; 2],
    /// What was learnt, when the gain was learnt.
    pub ke_learned: Option<LearnedGain>,
    /// `‖ŵ(T)‖`.
    pub weights_norm_final: f64,
    /// `‖ŵ(T) − ŵ(T − 1 s)‖`.
    pub weights_rate_final: f64,
    /// Steps at which `x_r` was clamped to the workspace.
    pub workspace_clamped_steps: u64,
    /// Wall time of the control loop, s.
    pub wall_time_s: f64,
    /// Frames and video, when rendered: the adapter, frame count, video info
    /// (or `{"error": …}` when no adapter could render).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub render: Option<serde_json::Value>,
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    s: &Scenario,
    kind: PlantKind,
    r: &RunResult,
    k: [f64; 2],
    learned: Option<LearnedGain>,
    weights: &[f64],
    nodes: usize,
    clamped: u64,
) -> Result<Summary, TaskError> {
    let rec = &r.record;
    let n = s.robot.q0.len();
    let dt = s.timing.control_period;
    let col = |name: &str| rec.column(name).unwrap_or_default();
    let t = col("t");
    let rows = t.len();
    let a = s.robot.torque_limit;
    let mut max_abs_torque = vec![0.0f64; n];
    let mut saturated = 0usize;
    for (i, m) in max_abs_torque.iter_mut().enumerate() {
        for v in col(&format!("tau{i}")) {
            if v.is_finite() {
                *m = m.max(v.abs());
                if v.abs() >= 0.99 * a {
                    saturated += 1;
                }
            }
        }
    }
    let contact = col("contact");
    let onset_idx = contact.iter().position(|&c| c > 0.5);
    let transitions = contact
        .windows(2)
        .filter(|w| (w[0] > 0.5) != (w[1] > 0.5))
        .count() as u64;
    let fx = col("fx");
    let x = col("x");
    let y = col("y");
    let has = |c: &str| rec.column_index(c).is_some();
    let (xr, yr, xd) = if has("x_r") {
        (col("x_r"), col("y_r"), col("x_d"))
    } else {
        (x.clone(), y.clone(), x.clone())
    };
    let last5 = t.last().map(|&te| te - 5.0).unwrap_or(0.0);
    let pen: Vec<f64> = t
        .iter()
        .zip(&x)
        .filter(|(tt, _)| **tt >= last5)
        .map(|(_, x)| s.surface.x0 - x)
        .collect();
    let steady = if pen.is_empty() {
        f64::NAN
    } else {
        pen.iter().sum::<f64>() / pen.len() as f64
    };
    let stats = |from: usize, to: usize| {
        let mut sum = [0.0; 2];
        let mut max = [0.0f64; 2];
        let cnt = to.saturating_sub(from).max(1) as f64;
        for i in from..to {
            let e = [x[i] - xr[i], y[i] - yr[i]];
            for j in 0..2 {
                sum[j] += e[j] * e[j];
                max[j] = max[j].max(e[j].abs());
            }
        }
        ([(sum[0] / cnt).sqrt(), (sum[1] / cnt).sqrt()], max)
    };
    let (rms, max) = onset_idx
        .map(|i| stats(i, rows))
        .unwrap_or(([f64::NAN; 2], [f64::NAN; 2]));
    let before = onset_idx
        .map(|i| stats(i.saturating_sub((1.0 / dt) as usize), i))
        .map(|(r, _)| r)
        .unwrap_or([f64::NAN; 2]);
    let mut cost_adm = 0.0;
    for i in 0..rows {
        let e = x[i] - xd[i];
        cost_adm += (s.admittance.q_e1 * e * e + s.admittance.r_e * fx[i] * fx[i]) * dt;
    }
    let cost_critic = if has("psi") && nodes > 0 {
        col("psi")
            .iter()
            .zip(col("control_cost"))
            .map(|(p, u)| (p + u) * dt)
            .sum()
    } else {
        f64::NAN
    };
    let width = 1 + nodes;
    let (wn, wr) = if nodes > 0 && weights.len() >= width {
        let last = &weights[weights.len() - width..];
        let t_end = last[0];
        let earlier = weights
            .chunks_exact(width)
            .rev()
            .find(|row| row[0] <= t_end - 1.0 + 1e-9)
            .unwrap_or(&weights[..width]);
        let norm = last[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
        let rate = last[1..]
            .iter()
            .zip(&earlier[1..])
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        (norm, rate)
    } else {
        (0.0, 0.0)
    };
    let ke_opt = optimal_gain(s)?;
    // Steady contact with x_d → 0: K1 x = −F = −G_E (x0 − x)  ⇒  x = G_E x0 / (G_E − K1).
    // With the fixed admittance: K_a x = G_E (x0 − x)  ⇒  x = G_E x0 / (G_E + K_a).
    let k1 = if s.controller.kind == super::ControllerKind::FixedAdmittance {
        -s.fixed_admittance.stiffness
    } else {
        k[0]
    };
    let predicted = if s.surface.stiffness - k1 != 0.0 {
        let xs = s.surface.stiffness * s.surface.x0 / (s.surface.stiffness - k1);
        Some(s.surface.x0 - xs)
    } else {
        None
    };
    Ok(Summary {
        plant: kind.as_str().into(),
        scenario: s.name.clone(),
        controller: s.controller.kind.as_str().into(),
        duration_s: s.timing.duration,
        control_period_s: dt,
        steps: r.steps,
        completed: r.completed,
        stop_reason: r.stop_reason.clone(),
        max_abs_torque,
        saturated_fraction: saturated as f64 / (rows * n).max(1) as f64,
        contact_onset_s: onset_idx.map(|i| t[i]),
        contact_transitions: transitions,
        peak_force_n: fx.iter().cloned().fold(0.0, f64::max),
        steady_penetration_m: steady,
        predicted_penetration_m: predicted,
        tracking_rms_m: rms,
        tracking_max_m: max,
        tracking_rms_before_contact_m: before,
        cost_admittance: cost_adm,
        cost_critic,
        ke: k,
        ke_opt,
        ke_learned: learned,
        weights_norm_final: wn,
        weights_rate_final: wr,
        workspace_clamped_steps: clamped,
        wall_time_s: r.wall_time_s,
        render: None,
    })
}
