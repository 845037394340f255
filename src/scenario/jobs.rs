//! The jobs behind the command-line commands, as library functions.

use super::{PlantKind, Scenario, ScenarioError};
use crate::control::SinusoidTorque;
use crate::model::{self, Data, Model};
use crate::sim::{self, RunOptions, RunResult};
use serde::Serialize;
use std::path::Path;

/// What `adpsim inspect` prints: the model's view of one state.
#[derive(Debug, Clone, Serialize)]
pub struct Inspection {
    /// Joint names, root to tip.
    pub joints: Vec<String>,
    /// Joint angles, rad.
    pub q: Vec<f64>,
    /// Joint rates, rad/s.
    pub qd: Vec<f64>,
    /// `M(q)`, n × n, kg·m².
    pub mass_matrix: Vec<Vec<f64>>,
    /// `C(q, q̇)`, n × n, N·m·s/rad.
    pub coriolis: Vec<Vec<f64>>,
    /// `G(q)`, n, N·m.
    pub gravity: Vec<f64>,
    /// End-effector point, m.
    pub ee_position: [f64; 3],
    /// End-effector point Jacobian, 3 × n, m/rad.
    pub jacobian: Vec<Vec<f64>>,
}

/// Evaluate the model at `(q, q̇)`; `None` means the zero pose / at rest.
pub fn inspect(model: &Model, q: Option<Vec<f64>>, qd: Option<Vec<f64>>) -> Result<Inspection, ScenarioError> {
    let n = model.dof();
    let q = q.unwrap_or_else(|| vec![0.0; n]);
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    for (key, v) in [("--q", &q), ("--qd", &qd)] {
        if v.len() != n || v.iter().any(|x| !x.is_finite()) {
            return Err(ScenarioError::OutOfRange {
                key: key.into(),
                value: format!("{v:?}"),
                expected: format!("{n} finite comma-separated numbers (the URDF has {n} joints)"),
            });
        }
    }
    let mut d = Data::new(model);
    let rows = |m: &nalgebra::DMatrix<f64>| (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect();
    let mass_matrix = rows(model::crba(model, &mut d, &q));
    let coriolis = rows(model::coriolis_matrix(model, &mut d, &q, &qd));
    let gravity = model::gravity_torques(model, &mut d, &q).iter().copied().collect();
    model::ee_jacobian(model, &mut d, &q);
    let jacobian = (0..3).map(|i| d.jacobian.row(i).iter().copied().collect()).collect();
    Ok(Inspection {
        joints: model.joint_names(),
        q,
        qd,
        mass_matrix,
        coriolis,
        gravity,
        ee_position: [d.ee_position.x, d.ee_position.y, d.ee_position.z],
        jacobian,
    })
}

/// One plant's part of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PlantSummary {
    /// `analytic` or `rapier`.
    pub plant: String,
    /// Steps taken.
    pub steps: u64,
    /// Reached the end.
    pub completed: bool,
    /// Why not, if not.
    pub stop_reason: Option<String>,
    /// Final joint angles, rad.
    pub q_final: Vec<f64>,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

/// `comparison.json` of the open-loop demo.
#[derive(Debug, Clone, Serialize)]
pub struct DemoComparison {
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// Largest `|q_rapier − q_analytic|` over all steps and joints, rad.
    pub max_joint_angle_difference_rad: f64,
    /// RMS of the same over all steps and joints, rad.
    pub rms_joint_angle_difference_rad: f64,
    /// Each plant.
    pub plants: Vec<PlantSummary>,
}

/// Joint-angle difference between two runs' records: (max, RMS) over
/// every common row and joint, rad.
pub fn joint_difference(a: &RunResult, b: &RunResult, n: usize) -> (f64, f64) {
    let rows = a.record.rows().min(b.record.rows());
    let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0usize);
    for i in 0..n {
        let (ca, cb) = (
            a.record.column(&format!("q{i}")).unwrap_or_default(),
            b.record.column(&format!("q{i}")).unwrap_or_default(),
        );
        for r in 0..rows {
            let d = ca[r] - cb[r];
            max = max.max(d.abs());
            sum += d * d;
            count += 1;
        }
    }
    (max, if count > 0 { (sum / count as f64).sqrt() } else { 0.0 })
}

fn summarise(plant: PlantKind, r: &RunResult, duration: f64, n: usize) -> PlantSummary {
    let last = r.record.rows().saturating_sub(1);
    PlantSummary {
        plant: plant.as_str().into(),
        steps: r.steps,
        completed: r.completed,
        stop_reason: r.stop_reason.clone(),
        q_final: if r.record.rows() > 0 { r.record.row(last)[1..1 + n].to_vec() } else { vec![] },
        wall_time_s: r.wall_time_s,
        real_time_factor: duration / r.wall_time_s.max(1e-12),
    }
}

/// The open-loop demo: the scenario's torque profile, no contact, on both
/// plants; writes `timeseries_<plant>.csv` and `comparison.json` into `out`.
pub fn demo(scenario: &Scenario, out: &Path) -> Result<DemoComparison, Box<dyn std::error::Error>> {
    let model = scenario.load_model()?;
    let n = model.dof();
    let mut s = scenario.clone();
    s.surface.enabled = false;
    let opts = RunOptions {
        duration: s.timing.duration,
        log_every: 1,
        max_joint_speed: s.timing.max_joint_speed,
    };
    let mut results = Vec::new();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut plant = s.build_plant(kind, &model)?;
        let mut ctrl = SinusoidTorque {
            terms: s.open_loop.terms.clone(),
        };
        results.push((kind, sim::run(plant.as_mut(), &mut ctrl, &opts)));
    }
    std::fs::create_dir_all(out)?;
    for (kind, r) in &results {
        r.record.write_csv(&out.join(format!("timeseries_{}.csv", kind.as_str())))?;
    }
    let (max, rms) = joint_difference(&results[0].1, &results[1].1, n);
    let cmp = DemoComparison {
        duration_s: opts.duration,
        control_period_s: s.timing.control_period,
        max_joint_angle_difference_rad: max,
        rms_joint_angle_difference_rad: rms,
        plants: results.iter().map(|(k, r)| summarise(*k, r, opts.duration, n)).collect(),
    };
    sim::write_atomic(&out.join("comparison.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &cmp)?;
        writeln!(w)
    })?;
    Ok(cmp)
}
