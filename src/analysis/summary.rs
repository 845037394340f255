//! `summary.json`: the headline numbers of a task run, from its record.

use super::{AnalysisError, LearnedGain, Summariser};
use crate::plant::PlantKind;
use crate::sim::RunResult;
use serde::Serialize;

/// What [`summarise`] needs to know about the task besides the record.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryParams {
    /// The plant that ran.
    pub plant: PlantKind,
    /// Scenario name.
    pub scenario: String,
    /// Controller kind (`controller.kind`).
    pub controller: String,
    /// The blocks that ran.
    pub controller_blocks: String,
    /// Duration asked for, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Joints `n`.
    pub joints: usize,
    /// Actuator bound `A` per joint, N·m, n.
    pub torque_limit: Vec<f64>,
    /// The start pose, rad, n, when inverse kinematics solved it
    /// (`robot.q0` omitted); `None` when the scenario gave it.
    pub q0_solved: Option<Vec<f64>>,
    /// Surface face `x0`, m: its normal coordinate `(point − o)·n` in the task frame.
    pub surface_x0: f64,
    /// The surface's unit normal (`[1, 0, 0]` for the paper's wall): the
    /// penetration is `x0 − (p − o)·n`.
    pub surface_normal: [f64; 3],
    /// The task frame's origin, world, m: the normal coordinate
    /// `(p − o)·n` of the tip is measured from it (`[0, 0, 0]`, the paper's).
    pub task_origin: [f64; 3],
    /// Surface stiffness `G_E`, N/m.
    pub surface_stiffness: f64,
    /// The reference's `(x_start, U_d)`, eq. (6) along the normal; absent
    /// when the task holds a pose and follows no path.
    pub reference_start: Option<(f64, f64)>,
    /// Cost (9) weights `Q_E1`, `R_E`.
    pub q_e1: f64,
    /// See [`SummaryParams::q_e1`].
    pub r_e: f64,
    /// The gain used.
    pub ke: [f64; 2],
    /// `K_e^opt` of the design.
    pub ke_opt: [f64; 2],
    /// The stiffness term of the outer loop's steady state, `K1` in
    /// `K1 x = −G_E (x0 − x)`: `K_e1` for the modifier (16), `−K_a` for the
    /// fixed admittance.
    pub k1_steady: f64,
    /// Whether the scenario has a surface.
    pub surface: bool,
    /// Whether the controller holds a pose (`controller.target = "hold"`):
    /// the summary then reports the joint error against it.
    pub hold: bool,
    /// Names of the bodies, n (the links whose collision shapes each body
    /// carries), for [`LinkContact::links`]; only read when the record
    /// has a `link_contact` column.
    pub body_names: Vec<String>,
    /// The thresholds the run's [`Verdict`](super::Verdict) judges by.
    pub verdict: super::VerdictConfig,
    /// The plant's integration step and why it was chosen.
    pub plant_step: crate::plant::stability::StepChoice,
}

/// Link shapes touching the surface (`robot.link_collisions`): when, how
/// long, which.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkContact {
    /// First time a link shape touched the surface, s; absent if none did.
    pub onset_s: Option<f64>,
    /// Time with at least one link shape touching, s (rows × control period).
    pub duration_s: f64,
    /// The bodies that touched, in body order (their links' names).
    pub links: Vec<String>,
}

/// Cost (9), `∫ (Q_E1 (x − x_d)² + R_E F²) dt`, by the rectangle rule over
/// samples `dt` apart: its running value at every sample.
pub fn cost9_running(
    x: &[f64],
    x_d: &[f64],
    force: &[f64],
    q_e1: f64,
    r_e: f64,
    dt: f64,
) -> Vec<f64> {
    let mut cost = 0.0;
    x.iter()
        .zip(x_d)
        .zip(force)
        .map(|((x, xd), f)| {
            let e = x - xd;
            cost += (q_e1 * e * e + r_e * f * f) * dt;
            cost
        })
        .collect()
}

/// Cost (9) over the whole record: the last value of [`cost9_running`].
pub fn cost9(x: &[f64], x_d: &[f64], force: &[f64], q_e1: f64, r_e: f64, dt: f64) -> f64 {
    cost9_running(x, x_d, force, q_e1, r_e, dt)
        .last()
        .copied()
        .unwrap_or(0.0)
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `analytic` or `rapier`.
    pub plant: PlantKind,
    /// Scenario name.
    pub scenario: String,
    /// Controller kind (`controller.kind`).
    pub controller: String,
    /// The blocks that ran, e.g. `optimal_modifier+clik+adp_critic`.
    pub controller_blocks: String,
    /// Simulated duration asked for, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Control steps taken.
    pub steps: u64,
    /// The plant's integration step: substeps per control period (on
    /// Rapier, physics steps × solver iterations), whether chosen from the
    /// model, and the arm's fastest modes at the start pose that set it.
    pub plant_step: crate::plant::stability::StepChoice,
    /// The start pose `q(0)`, rad (m for a slide), per joint, solved by
    /// inverse kinematics because the scenario omitted `robot.q0`; absent
    /// when the scenario gave it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q0_solved_rad: Option<Vec<f64>>,
    /// Reached the end.
    pub completed: bool,
    /// Why not.
    pub stop_reason: Option<String>,
    /// The actuators' bounds `A_i`, N·m, per joint: what
    /// `saturated_fraction` and `command_chatter_nm` are judged against.
    pub torque_limit_nm: Vec<f64>,
    /// Largest applied `|τ_i|`, N·m, per joint.
    pub max_abs_torque: Vec<f64>,
    /// Largest commanded `|τ_i|` (before the actuator's clamp), N·m, per
    /// joint: what the controller's own bound is judged by.
    pub max_abs_torque_command: Vec<f64>,
    /// Fraction of (step, joint) samples with `|τ| ≥ 0.99 A`.
    pub saturated_fraction: f64,
    /// The commanded torque's oscillation at half the control rate, per
    /// joint, N·m: the RMS of `(τ_k − 2 τ_{k−1} + τ_{k−2}) / 4` over the
    /// last [`STEADY_WINDOW_S`] seconds (the whole run if shorter). A
    /// sampled loop whose gain is too high for its period flips its command
    /// every period, `τ_k = τ̄ + a (−1)^k`, and this reads `a`; a command
    /// that varies smoothly reads its second derivative times `dt²/4`,
    /// orders below. Absent with fewer than three rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_chatter_nm: Option<Vec<f64>>,
    /// First time the sensor read contact, s.
    pub contact_onset_s: Option<f64>,
    /// When the desired trajectory reaches the face, `ln(x0 / x_start) /
    /// U_d`, s: where first contact is expected; absent when it never does
    /// (no surface, the face not between the start and the task origin, or
    /// a held pose, which follows no path).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_onset_predicted_s: Option<f64>,
    /// Number of contact ↔ no-contact changes.
    pub contact_transitions: u64,
    /// Largest sensed force along the surface normal (x for the paper's
    /// wall), N.
    pub peak_force_n: f64,
    /// What happened to the contact (held, lost, never made).
    pub task: TaskOutcome,
    /// Whether the run did its task: every check (contact, tracking along
    /// the normal and the face, penetration against the law, orientation,
    /// saturation, chatter, link contact) with its measured value and
    /// threshold (`[verdict]`).
    pub verdict: super::Verdict,
    /// Mean of `x0 − x` over the steady-contact window, m; absent when the
    /// sensor did not read contact throughout the last
    /// [`STEADY_WINDOW_S`] seconds of the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady_penetration_m: Option<f64>,
    /// Mean of the sensed force along the surface's normal, `F·n` (`F_x`
    /// on the paper's wall), over the same window, N; absent as
    /// `steady_penetration_m` is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady_force_n: Option<f64>,
    /// The window `steady_penetration_m` averages over, `[start, end]`, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steady_window_s: Option<[f64; 2]>,
    /// `x0 (1 − 1/√2)`-style prediction of the law for the gain used:
    /// the `x` where `K_e1 x = G_E (x0 − x)`, as penetration, m.
    pub predicted_penetration_m: Option<f64>,
    /// RMS of `x − x_r`, `y − y_r`, `z − z_r` (world frame) from contact
    /// onset to the end, m; absent without contact. A planar arm tracks no
    /// `z`: its entry is 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_rms_m: Option<[f64; 3]>,
    /// Max of `|x − x_r|`, `|y − y_r|`, `|z − z_r|` over the same span, m;
    /// absent without contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_max_m: Option<[f64; 3]>,
    /// RMS of `x − x_r`, `y − y_r`, `z − z_r` over the 1 s before contact, m;
    /// absent without contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_rms_before_contact_m: Option<[f64; 3]>,
    /// RMS of the tracking error along the surface's normal, `(p − p_r)·n`,
    /// from contact onset to the end, m; absent without contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_rms_normal_m: Option<f64>,
    /// RMS of the tracking error's length along the face (the part normal
    /// to `n`) over the same span, m; absent without contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_rms_tangential_m: Option<f64>,
    /// Largest angle between the tool's orientation and its target over the
    /// run, rad; absent when the task holds no orientation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation_error_max_rad: Option<f64>,
    /// Holding a pose: RMS of `q_i − q_r,i` over the run, rad (m for a
    /// slide), per joint; absent for the contact task.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_error_rms: Option<Vec<f64>>,
    /// Holding a pose: largest `|q_i − q_r,i|` over the run, per joint.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_error_max: Option<Vec<f64>>,
    /// Holding a pose: `q_i − q_r,i` at the end, per joint.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_error_final: Option<Vec<f64>>,
    /// Link shapes touching the surface; present with
    /// `robot.link_collisions` on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_contact: Option<LinkContact>,
    /// `∫ (Q_E1 (x − x_d)² + R_E F²) dt` over the run, eq. (9), with `x − x_d`
    /// along the surface's normal; absent when the task tracks no path
    /// (holding a pose), where there is no `x_d`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_admittance: Option<f64>,
    /// `∫ (ψ(s) + U(τ)) dt` over the run, eq. (19); absent for controllers
    /// without the critic.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_critic: Option<f64>,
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

/// Length of the window at the end of a run over which steady contact is
/// judged and `steady_penetration_m` averaged, s.
pub const STEADY_WINDOW_S: f64 = 5.0;

/// Fraction of torque samples at the bound above which a run is said to
/// have saturated (its verdict warns).
pub const SATURATION_WARNING: f64 = 0.05;

/// [`Summary::command_chatter_nm`] as a fraction of a joint's torque limit
/// above which the run is said to chatter (its verdict warns): a command
/// flipping by 1 % of the bound every period, sustained over the final
/// window, is the sampled loop oscillating, not a task's torque.
pub const CHATTER_WARNING: f64 = 0.01;

impl Summary {
    /// The joints whose command chatters ([`CHATTER_WARNING`]), with the
    /// amplitude, N·m.
    pub fn chattering_joints(&self) -> Vec<(usize, f64)> {
        let Some(c) = &self.command_chatter_nm else {
            return Vec::new();
        };
        c.iter()
            .zip(&self.torque_limit_nm)
            .enumerate()
            .filter(|(_, (&a, &lim))| a > CHATTER_WARNING * lim)
            .map(|(i, (&a, _))| (i, a))
            .collect()
    }
}

/// What happened to the contact task, from the sensor's contact flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskOutcome {
    /// No surface in the scenario: there was no contact task.
    NoSurface,
    /// The end effector never touched the surface.
    NeverTouched,
    /// In contact throughout the last [`STEADY_WINDOW_S`] seconds.
    ContactHeld,
    /// Touched, but out of contact at the end: lost or thrown off.
    ContactLost,
    /// In contact at the end, but not throughout the steady window
    /// (chattering, or the run too short to tell).
    ContactUnsteady,
}

impl TaskOutcome {
    /// Whether the contact task was done (or there was none).
    pub fn succeeded(self) -> bool {
        matches!(self, TaskOutcome::ContactHeld | TaskOutcome::NoSurface)
    }

    /// Its `summary.json` spelling (`contact_held`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            TaskOutcome::NoSurface => "no_surface",
            TaskOutcome::NeverTouched => "never_touched",
            TaskOutcome::ContactHeld => "contact_held",
            TaskOutcome::ContactLost => "contact_lost",
            TaskOutcome::ContactUnsteady => "contact_unsteady",
        }
    }

    /// A short phrase for the printed summary.
    pub fn describe(self) -> &'static str {
        match self {
            TaskOutcome::NoSurface => "no surface",
            TaskOutcome::NeverTouched => "never touched the surface",
            TaskOutcome::ContactHeld => "contact held",
            TaskOutcome::ContactLost => "contact LOST: out of contact at the end",
            TaskOutcome::ContactUnsteady => "contact unsteady over the final window",
        }
    }
}

/// Summarise a task run from its kept record: `r` its result (its `record`
/// and `log`, [`RunOptions::keep_record`](crate::sim::RunOptions::keep_record)),
/// `clamped` the outer loop's workspace-clamp count, `learned` what taught
/// the gain. The rows go through a [`Summariser`], as a run without a kept
/// record does online, so both give the same numbers to the last bit.
pub fn summarise(
    p: &SummaryParams,
    r: &RunResult,
    clamped: u64,
    learned: Option<LearnedGain>,
) -> Result<Summary, AnalysisError> {
    use crate::sim::RowSink;
    let mut s = Summariser::new(p);
    s.header_names(&r.record.names);
    s.log_header(&r.log.names);
    s.rows(&r.record.values);
    s.log_rows(&r.log.values);
    s.finish(r, clamped, learned)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the rectangle rule's closed form: with `x = t_i = i dt`,
    /// `x_d = 0` and a constant `F`, `Σ (Q t_i² + R F²) dt` is
    /// `Q dt³ Σ i² + R F² N dt`, and `Σ_{i<N} i² = (N − 1) N (2N − 1) / 6`.
    #[test]
    fn cost9_is_the_rectangle_rule_of_its_integrand() {
        let (n, dt, q, r, f) = (50usize, 0.01, 2.0, 0.5, 3.0);
        let x: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let run = cost9_running(&x, &vec![0.0; n], &vec![f; n], q, r, dt);
        let closed = |m: usize| {
            let m = m as f64;
            q * dt.powi(3) * (m - 1.0) * m * (2.0 * m - 1.0) / 6.0 + r * f * f * m * dt
        };
        for (i, c) in run.iter().enumerate() {
            assert!(
                (c - closed(i + 1)).abs() < 1e-12 * closed(i + 1),
                "{i}: {c}"
            );
        }
        // The error is x − x_d: shifting both leaves the cost as it was.
        let shifted: Vec<f64> = x.iter().map(|v| v + 0.3).collect();
        let c = cost9(&shifted, &vec![0.3; n], &vec![f; n], q, r, dt);
        assert!((c - closed(n)).abs() < 1e-12 * closed(n), "{c}");
        assert_eq!(cost9(&[], &[], &[], q, r, dt), 0.0);
    }
}
