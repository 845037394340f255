//! The paper's whole controller (its Fig. 1) as a composition of blocks:
//! desired trajectory → outer loop → CLIK (17)–(18) → inner loop → torques.

use super::clik::{Clik, ClikTarget};
use super::inner::{InnerLoop, JointTarget};
use super::outer::{OuterInput, OuterLoop, OuterOutput};
use super::reference::{probe_at, ProbeTerm, ReferenceConfig};
use super::{Controller, Signal};
use crate::plant::Observation;

/// A task-space interaction controller: an [`OuterLoop`] turns the desired
/// trajectory and the sensed force into `x_r`, [`Clik`] turns `x_r` into the
/// joint reference, an [`InnerLoop`] turns that into torques.
///
/// In: the observation (`q`, `q̇`, sensed `F`, contact). Out: `τ` (n, N·m).
/// Its [`Controller::name`] lists the blocks, e.g.
/// `optimal_modifier+clik+adp_critic`. Signals: `x_d, y_d, x_r, y_r,
/// x_r_law`, `q_r{i}`, `qd_r{i}`, the inner loop's, then `modified`,
/// `clamped`.
pub struct Stack {
    name: String,
    reference: ReferenceConfig,
    probe: Vec<ProbeTerm>,
    outer: Box<dyn OuterLoop>,
    clik: Clik,
    inner: Box<dyn InnerLoop>,
    n: usize,
    /// Number of the inner loop's signals.
    inner_signals: usize,
    // The last step's values, for the signals (n each for q_r, qd_r).
    q_r: Vec<f64>,
    qd_r: Vec<f64>,
    last_xd: [f64; 2],
    last_outer: OuterOutput,
}

impl Stack {
    /// Compose the blocks; `probe` (empty for a task run) is added to the x
    /// component of `x_r` after the outer loop.
    pub fn new(
        reference: ReferenceConfig,
        probe: Vec<ProbeTerm>,
        outer: Box<dyn OuterLoop>,
        clik: Clik,
        inner: Box<dyn InnerLoop>,
    ) -> Self {
        let n = clik.dof();
        let (xd0, _) = reference.at(0.0);
        Self {
            name: format!("{}+clik+{}", outer.name(), inner.name()),
            inner_signals: inner.signals().len(),
            reference,
            probe,
            outer,
            clik,
            inner,
            n,
            q_r: vec![0.0; n],
            qd_r: vec![0.0; n],
            last_xd: xd0,
            last_outer: OuterOutput::default(),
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
}

impl Controller for Stack {
    fn name(&self) -> &str {
        &self.name
    }

    fn compute(&mut self, obs: &Observation, tau: &mut [f64]) {
        let t = obs.t;
        let (x_d, xd_dot) = self.reference.at(t);
        self.last_xd = x_d;
        let mo = self.outer.step(&OuterInput {
            t,
            x_d,
            xd_dot,
            force: obs.force.x,
            contact: obs.contact,
        });
        let (p, pdot) = probe_at(&self.probe, t);
        let x_r = [mo.x_r[0] + p, mo.x_r[1]];
        let xr_dot = [mo.xr_dot[0] + pdot, mo.xr_dot[1]];
        self.last_outer = OuterOutput { x_r, xr_dot, ..mo };
        let out = self.clik.step(&ClikTarget::planar(x_r, xr_dot));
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
            Signal::new("x_d", "m", "desired x, eq. (6)"),
            Signal::new("y_d", "m", "desired y"),
            Signal::new(
                "x_r",
                "m",
                "modified reference x (outer loop, plus the probe)",
            ),
            Signal::new("y_r", "m", "modified reference y"),
            Signal::new(
                "x_r_law",
                "m",
                "the outer loop's law before its filter (x_d while it is off)",
            ),
        ];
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
        v
    }

    fn write_signals(&self, out: &mut [f64]) {
        let n = self.n;
        out[0] = self.last_xd[0];
        out[1] = self.last_xd[1];
        out[2] = self.last_outer.x_r[0];
        out[3] = self.last_outer.x_r[1];
        out[4] = self.last_outer.x_r_law;
        out[5..5 + n].copy_from_slice(&self.q_r);
        out[5 + n..5 + 2 * n].copy_from_slice(&self.qd_r);
        let o = 5 + 2 * n;
        let k = self.inner_signals;
        self.inner.write_signals(&mut out[o..o + k]);
        out[o + k] = if self.last_outer.active { 1.0 } else { 0.0 };
        out[o + k + 1] = if self.last_outer.clamped { 1.0 } else { 0.0 };
    }
}
