//! The paper's whole controller (its Fig. 1) as a composition of blocks:
//! desired trajectory → outer loop → CLIK (17)–(18) → inner loop → torques.

use super::clik::{orientation_error, Clik, ClikTarget};
use super::inner::{InnerLoop, JointTarget};
use super::outer::{clamp_to_workspace, OuterInput, OuterLoop, OuterOutput, Workspace};
use super::reference::{probe_at, ProbeTerm, ReferenceConfig};
use super::task::TaskFrame;
use super::{Controller, Signal};
use crate::model::{self, Data, Model};
use crate::plant::Observation;
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::Arc;

/// Where the stack's task runs and what it holds besides the position.
#[derive(Debug, Clone)]
pub struct TaskSetup {
    /// The task frame of the surface.
    pub frame: TaskFrame,
    /// The region `x_r` is kept in.
    pub workspace: Workspace,
    /// Whether the task tracks z (a spatial arm): the `z_d`, `z_r` signals.
    pub spatial: bool,
    /// The tool's orientation held (world), with the model to measure the
    /// arm's own; `None` when the task holds none.
    pub orientation: Option<(UnitQuaternion<f64>, Arc<Model>)>,
}

/// A task-space interaction controller: the desired trajectory in the
/// [`TaskFrame`] of the surface, an [`OuterLoop`] that turns it and the
/// sensed force into `x_r` (task frame), the workspace clamp, [`Clik`]
/// turning `x_r` (world) into the joint reference, and an [`InnerLoop`]
/// turning that into torques.
///
/// In: the observation (`q`, `q̇`, sensed `F`, contact). Out: `τ` (n, N·m).
/// Its [`Controller::name`] lists the blocks, e.g.
/// `optimal_modifier+clik+adp_critic`. Signals (world frame): `x_d, y_d,
/// x_r, y_r`, with `z_d, z_r` when the task is spatial, `x_r_law` (the
/// normal coordinate of the law), `q_r{i}`, `qd_r{i}`, the inner loop's,
/// then `modified`, `clamped`, and `orientation_error` when the task holds
/// the tool's orientation.
pub struct Stack {
    name: String,
    reference: ReferenceConfig,
    probe: Vec<ProbeTerm>,
    frame: TaskFrame,
    workspace: Workspace,
    /// The orientation held and the buffers to measure the arm's.
    orientation: Option<(UnitQuaternion<f64>, Arc<Model>, Data)>,
    /// The angle between the arm's tool orientation and the one held, rad.
    orientation_err: f64,
    outer: Box<dyn OuterLoop>,
    clik: Clik,
    inner: Box<dyn InnerLoop>,
    n: usize,
    /// Whether the task tracks z (the `z_d`, `z_r` signals).
    spatial: bool,
    /// Number of the inner loop's signals.
    inner_signals: usize,
    // The last step's values, for the signals (n each for q_r, qd_r).
    q_r: Vec<f64>,
    qd_r: Vec<f64>,
    last_pd: Vector3<f64>,
    last_pr: Vector3<f64>,
    last_outer: OuterOutput,
    last_clamped: bool,
    clamped_steps: u64,
}

impl Stack {
    /// Compose the blocks; the task runs as `task` says; `probe` (empty
    /// for a task run) is added to the normal coordinate of `x_r` after the
    /// outer loop.
    pub fn new(
        reference: ReferenceConfig,
        probe: Vec<ProbeTerm>,
        task: TaskSetup,
        outer: Box<dyn OuterLoop>,
        clik: Clik,
        inner: Box<dyn InnerLoop>,
    ) -> Self {
        let n = clik.dof();
        let (cd0, _) = reference.at(0.0);
        let TaskSetup {
            frame,
            workspace,
            spatial,
            orientation,
        } = task;
        let pd0 = frame.point(cd0);
        Self {
            name: format!("{}+clik+{}", outer.name(), inner.name()),
            inner_signals: inner.signals().len(),
            reference,
            probe,
            frame,
            workspace,
            spatial,
            orientation: orientation.map(|(r, m)| {
                let d = Data::new(&m);
                (r, m, d)
            }),
            orientation_err: 0.0,
            outer,
            clik,
            inner,
            n,
            q_r: vec![0.0; n],
            qd_r: vec![0.0; n],
            last_pd: pd0,
            last_pr: pd0,
            last_outer: OuterOutput::default(),
            last_clamped: false,
            clamped_steps: 0,
        }
    }

    /// The outer loop.
    pub fn outer(&self) -> &dyn OuterLoop {
        self.outer.as_ref()
    }

    /// The inner loop.
    pub fn inner(&self) -> &dyn InnerLoop {
        self.inner.as_ref()
    }

    /// The inner loop, mutable (e.g. to set a critic's trained weights).
    pub fn inner_mut(&mut self) -> &mut dyn InnerLoop {
        self.inner.as_mut()
    }

    /// Steps at which `x_r` had to be pulled back into the workspace so far.
    pub fn clamped_steps(&self) -> u64 {
        self.clamped_steps
    }
}

impl Controller for Stack {
    fn name(&self) -> &str {
        &self.name
    }

    fn compute(&mut self, obs: &Observation, tau: &mut [f64]) {
        let t = obs.t;
        let f = &self.frame;
        let (c_d, cd_dot) = self.reference.at(t);
        self.last_pd = f.point(c_d);
        let mo = self.outer.step(&OuterInput {
            t,
            x_d: c_d,
            xd_dot: cd_dot,
            force: f.components(&obs.force),
            contact: obs.contact,
        });
        let (p, pdot) = probe_at(&self.probe, t);
        let c_r = [mo.x_r[0] + p, mo.x_r[1], mo.x_r[2]];
        let cr_dot = [mo.xr_dot[0] + pdot, mo.xr_dot[1], mo.xr_dot[2]];
        let (p_r, v_r, clamped) =
            clamp_to_workspace(f.point(c_r), f.vector(cr_dot), &self.workspace);
        self.last_pr = p_r;
        self.last_outer = mo;
        self.last_clamped = clamped;
        self.clamped_steps += u64::from(clamped);
        let held = self.orientation.as_mut().map(|(r, m, d)| {
            model::frame_kinematics(m, d, &obs.q);
            (*r, orientation_error(r, &d.ee_orientation()).norm())
        });
        if let Some((_, e)) = held {
            self.orientation_err = e;
        }
        let out = self.clik.step(&ClikTarget {
            p: [p_r.x, p_r.y, p_r.z],
            p_dot: [v_r.x, v_r.y, v_r.z],
            r: held.map(|(r, _)| r),
            omega: [0.0; 3],
        });
        self.q_r.copy_from_slice(out.q_r);
        self.qd_r.copy_from_slice(out.qd_r);
        let target = JointTarget {
            q_r: out.q_r,
            qd_r: out.qd_r,
            qdd_r: out.qdd_r,
        };
        self.inner.torque(obs, &target, tau);
    }

    fn log_columns(&self) -> Vec<String> {
        self.inner.log_columns()
    }

    fn drain_log(&mut self, out: &mut Vec<f64>) {
        self.inner.drain_log(out);
    }

    fn signals(&self) -> Vec<Signal> {
        let mut v = vec![
            Signal::new("x_d", "m", "desired x, eq. (6) in the task frame"),
            Signal::new("y_d", "m", "desired y"),
            Signal::new(
                "x_r",
                "m",
                "modified reference x (outer loop, plus the probe)",
            ),
            Signal::new("y_r", "m", "modified reference y"),
        ];
        if self.spatial {
            v.push(Signal::new("z_d", "m", "desired z"));
            v.push(Signal::new("z_r", "m", "modified reference z"));
        }
        v.push(Signal::new(
            "x_r_law",
            "m",
            "the outer loop's law before its filter, normal coordinate (x_d's while it is off)",
        ));
        for i in 0..self.n {
            v.push(Signal::new(
                format!("q_r{i}"),
                "rad",
                "joint reference from CLIK",
            ));
        }
        for i in 0..self.n {
            v.push(Signal::new(
                format!("qd_r{i}"),
                "rad/s",
                "joint reference rate from CLIK",
            ));
        }
        v.extend(self.inner.signals());
        v.push(Signal::new(
            "modified",
            "1",
            "1 once the outer loop's modification is on",
        ));
        v.push(Signal::new(
            "clamped",
            "1",
            "1 when x_r was clamped to the workspace",
        ));
        if self.orientation.is_some() {
            v.push(Signal::new(
                "orientation_error",
                "rad",
                "angle between the tool's orientation and the one held",
            ));
        }
        v
    }

    fn write_signals(&self, out: &mut [f64]) {
        let n = self.n;
        let (d, r) = (self.last_pd, self.last_pr);
        out[..4].copy_from_slice(&[d.x, d.y, r.x, r.y]);
        let mut o = 4;
        if self.spatial {
            out[4] = d.z;
            out[5] = r.z;
            o = 6;
        }
        out[o] = self.last_outer.x_r_law;
        o += 1;
        out[o..o + n].copy_from_slice(&self.q_r);
        out[o + n..o + 2 * n].copy_from_slice(&self.qd_r);
        o += 2 * n;
        let k = self.inner_signals;
        self.inner.write_signals(&mut out[o..o + k]);
        out[o + k] = if self.last_outer.active { 1.0 } else { 0.0 };
        out[o + k + 1] = if self.last_clamped { 1.0 } else { 0.0 };
        if self.orientation.is_some() {
            out[o + k + 2] = self.orientation_err;
        }
    }
}
