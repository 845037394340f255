//! The online summariser: `summary.json`'s numbers computed row by row.

use super::summary::{LinkContact, Summary, SummaryParams, TaskOutcome, STEADY_WINDOW_S};
use super::{AnalysisError, LearnedGain};
use crate::sim::{MissingSignal, RunResult};

/// Column positions the summary reads, found in the header.
#[derive(Debug, Clone)]
struct Columns {
    t: usize,
    tau_cmd: Vec<usize>,
    tau: Vec<usize>,
    contact: usize,
    fx: usize,
    fy: usize,
    fz: usize,
    x: usize,
    y: usize,
    z: usize,
    /// `x_r`, `y_r`, `z_r`, `x_d`, `y_d`, `z_d` (`z` for the z's of a planar
    /// task, which tracks none): absent for a controller without a
    /// task-space reference (open loop), which tracks nothing.
    reference: Option<[usize; 6]>,
    /// `orientation_error`, when the task holds an orientation.
    orientation: Option<usize>,
    /// `psi`, `control_cost`: the critic's costs (19).
    critic: Option<[usize; 2]>,
    /// `q{i}`, `q_r{i}` per joint, when holding a pose.
    hold: Option<Vec<(usize, usize)>>,
    /// `link_contact`, with link collisions on.
    link_contact: Option<usize>,
}

/// The summary computed online as the rows arrive (a [`RowSink`]): running
/// sums and extrema, the steady window and the second before contact in
/// ring buffers, the critic's weights of the last second. It stores no run
/// of rows, so its memory does not grow with the run's length;
/// [`Summariser::finish`] gives the [`Summary`].
///
/// [`RowSink`]: crate::sim::RowSink
#[derive(Debug, Clone)]
pub struct Summariser {
    p: SummaryParams,
    cols: Result<Columns, MissingSignal>,
    width: usize,
    rows: usize,
    t_first: Option<f64>,
    t_last: f64,
    max_abs_torque: Vec<f64>,
    max_abs_torque_command: Vec<f64>,
    saturated: usize,
    /// Row index and time of the first contact.
    onset: Option<(usize, f64)>,
    last_contact: Option<bool>,
    transitions: u64,
    peak_force: f64,
    cost9: f64,
    cost_critic: f64,
    /// From onset on: Σ e², max |e| of `x − x_r`, `y − y_r`, `z − z_r`.
    in_contact: ([f64; 3], [f64; 3]),
    /// From onset on: Σ e_n², Σ |e_t|² (along the normal, along the face).
    in_contact_nt: [f64; 2],
    /// The errors of the last `before_rows` rows before contact.
    before: std::collections::VecDeque<[f64; 3]>,
    before_rows: usize,
    before_stats: Option<[f64; 3]>,
    /// Largest orientation error so far, rad.
    orientation_max: f64,
    /// `(t, contact, x0 − c_n, F·n)` of the rows that may fall in the
    /// final [`STEADY_WINDOW_S`] window.
    window: std::collections::VecDeque<(f64, bool, f64, f64)>,
    /// Holding a pose: Σ e², max |e| and the last e of `q − q_r` per joint.
    hold: (Vec<f64>, Vec<f64>, Vec<f64>),
    log_width: usize,
    /// Weight rows `[t, ŵ…]` of the last second, the front being the latest
    /// row at least 1 s before the newest (or the first row).
    log_recent: std::collections::VecDeque<Vec<f64>>,
    /// Link contacts: the bodies seen touching (mask), the first time, the
    /// rows with any.
    links: (u64, Option<f64>, usize),
    /// The last two rows' commands, `τ_{k−1}` then `τ_{k−2}` (2n; valid
    /// once two rows are seen).
    cmd_prev: Vec<f64>,
    /// Rows that may fall in the final window, flat: `t`, then per joint
    /// `((τ_k − 2 τ_{k−1} + τ_{k−2}) / 4)²` (stride n + 1).
    chatter: std::collections::VecDeque<f64>,
}

impl Summariser {
    /// A summary of a run of the task `p` describes, before any row.
    pub fn new(p: &SummaryParams) -> Self {
        let n = p.joints;
        Summariser {
            p: p.clone(),
            cols: Err(MissingSignal {
                name: "t".into(),
                available: String::new(),
            }),
            width: 0,
            rows: 0,
            t_first: None,
            t_last: f64::NAN,
            max_abs_torque: vec![0.0; n],
            max_abs_torque_command: vec![0.0; n],
            saturated: 0,
            onset: None,
            last_contact: None,
            transitions: 0,
            peak_force: 0.0,
            cost9: 0.0,
            cost_critic: -0.0,
            in_contact: ([0.0; 3], [0.0; 3]),
            in_contact_nt: [0.0; 2],
            orientation_max: 0.0,
            before: std::collections::VecDeque::new(),
            before_rows: (1.0 / p.control_period_s) as usize,
            before_stats: None,
            window: std::collections::VecDeque::new(),
            hold: (vec![0.0; n], vec![0.0; n], vec![0.0; n]),
            log_width: 0,
            log_recent: std::collections::VecDeque::new(),
            links: (0, None, 0),
            cmd_prev: vec![0.0; 2 * n],
            chatter: std::collections::VecDeque::new(),
        }
    }

    pub(super) fn header_names(&mut self, names: &[String]) {
        self.width = names.len();
        let find = |name: &str| {
            names
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| MissingSignal {
                    name: name.to_string(),
                    available: names.join(", "),
                })
        };
        let has = |name: &str| names.iter().any(|c| c == name);
        let n = self.p.joints;
        self.cols = (|| {
            Ok(Columns {
                t: find("t")?,
                tau_cmd: (0..n)
                    .map(|i| find(&format!("tau_cmd{i}")))
                    .collect::<Result<_, _>>()?,
                tau: (0..n)
                    .map(|i| find(&format!("tau{i}")))
                    .collect::<Result<_, _>>()?,
                contact: find("contact")?,
                fx: find("fx")?,
                fy: find("fy")?,
                fz: find("fz")?,
                x: find("x")?,
                y: find("y")?,
                z: find("z")?,
                reference: if has("x_r") {
                    let z = find("z")?;
                    let or_z = |name: &str| if has(name) { find(name) } else { Ok(z) };
                    Some([
                        find("x_r")?,
                        find("y_r")?,
                        or_z("z_r")?,
                        find("x_d")?,
                        find("y_d")?,
                        or_z("z_d")?,
                    ])
                } else {
                    None
                },
                orientation: has("orientation_error")
                    .then(|| find("orientation_error"))
                    .transpose()?,
                critic: if has("psi") {
                    Some([find("psi")?, find("control_cost")?])
                } else {
                    None
                },
                hold: if self.p.hold {
                    Some(
                        (0..n)
                            .map(|i| Ok((find(&format!("q{i}"))?, find(&format!("q_r{i}"))?)))
                            .collect::<Result<_, MissingSignal>>()?,
                    )
                } else {
                    None
                },
                link_contact: has("link_contact")
                    .then(|| find("link_contact"))
                    .transpose()?,
            })
        })();
    }

    fn row(&mut self, c: &Columns, row: &[f64]) {
        self.chatter_row(c, row, row[c.t]);
        let p = &self.p;
        let dt = p.control_period_s;
        let i = self.rows;
        let t = row[c.t];
        self.t_first.get_or_insert(t);
        self.t_last = t;
        for (m, &k) in self.max_abs_torque_command.iter_mut().zip(&c.tau_cmd) {
            let v = row[k];
            if v.is_finite() {
                *m = m.max(v.abs());
            }
        }
        for ((m, &k), &a) in self
            .max_abs_torque
            .iter_mut()
            .zip(&c.tau)
            .zip(&p.torque_limit)
        {
            let v = row[k];
            if v.is_finite() {
                *m = m.max(v.abs());
                if v.abs() >= 0.99 * a {
                    self.saturated += 1;
                }
            }
        }
        let contact = row[c.contact] > 0.5;
        if let Some(last) = self.last_contact {
            if last != contact {
                self.transitions += 1;
            }
        }
        self.last_contact = Some(contact);
        // The sensed force along the surface's normal (F_x on the paper's
        // wall, where the other terms are exact zeros).
        let [n0, n1, n2] = p.surface_normal;
        let (x, y) = (row[c.x], row[c.y]);
        let fx = row[c.fx] * n0 + row[c.fy] * n1 + row[c.fz] * n2;
        self.peak_force = self.peak_force.max(fx);
        let z = row[c.z];
        let (r, d) = match c.reference {
            Some([xr, yr, zr, xd, yd, zd]) => {
                ([row[xr], row[yr], row[zr]], [row[xd], row[yd], row[zd]])
            }
            None => ([x, y, z], [x, y, z]),
        };
        // (p − p_d)·n: x − x_d on the paper's wall.
        let ex = (x - d[0]) * n0 + (y - d[1]) * n1 + (z - d[2]) * n2;
        self.cost9 += (p.q_e1 * ex * ex + p.r_e * fx * fx) * dt;
        if let Some([psi, u]) = c.critic {
            self.cost_critic += (row[psi] + row[u]) * dt;
        }
        let e = [x - r[0], y - r[1], z - r[2]];
        if self.onset.is_none() && contact {
            self.onset = Some((i, t));
            if i > 0 {
                self.before_stats = Some(rms(self.before.iter(), self.before.len()));
            }
            self.before = std::collections::VecDeque::new();
        }
        if self.onset.is_some() {
            let (sum, max) = &mut self.in_contact;
            for j in 0..3 {
                sum[j] += e[j] * e[j];
                max[j] = max[j].max(e[j].abs());
            }
            let en = e[0] * n0 + e[1] * n1 + e[2] * n2;
            let et = [e[0] - en * n0, e[1] - en * n1, e[2] - en * n2];
            self.in_contact_nt[0] += en * en;
            self.in_contact_nt[1] += et[0] * et[0] + et[1] * et[1] + et[2] * et[2];
        } else if self.before_rows > 0 {
            if self.before.len() == self.before_rows {
                self.before.pop_front();
            }
            self.before.push_back(e);
        }
        // A row older than the newest by more than the window is older than
        // the final row by more still: it cannot be in the final window.
        while self
            .window
            .front()
            .is_some_and(|w| w.0 < t - STEADY_WINDOW_S)
        {
            self.window.pop_front();
        }
        // The normal coordinate (p − o)·n: x on the paper's wall.
        let [o0, o1, o2] = p.task_origin;
        let along = (x - o0) * n0 + (y - o1) * n1 + (z - o2) * n2;
        self.window
            .push_back((t, contact, p.surface_x0 - along, fx));
        if let Some(k) = c.orientation {
            if row[k].is_finite() {
                self.orientation_max = self.orientation_max.max(row[k]);
            }
        }
        if let Some(h) = &c.hold {
            let (sum, max, last) = &mut self.hold;
            for (j, &(q, qr)) in h.iter().enumerate() {
                let e = row[q] - row[qr];
                sum[j] += e * e;
                max[j] = max[j].max(e.abs());
                last[j] = e;
            }
        }
        if let Some(k) = c.link_contact {
            let mask = row[k];
            if mask.is_finite() && mask > 0.0 {
                self.links.0 |= mask as u64;
                self.links.1.get_or_insert(t);
                self.links.2 += 1;
            }
        }
        self.rows += 1;
    }

    /// The command's second difference (see `Summary::command_chatter_nm`)
    /// into the final-window buffer.
    fn chatter_row(&mut self, c: &Columns, row: &[f64], t: f64) {
        let n = c.tau_cmd.len();
        let stride = n + 1;
        while self
            .chatter
            .front()
            .is_some_and(|&t0| t0 < t - STEADY_WINDOW_S)
        {
            self.chatter.drain(..stride);
        }
        let (p1, p2) = self.cmd_prev.split_at_mut(n);
        if self.rows >= 2 {
            self.chatter.push_back(t);
            for (j, &k) in c.tau_cmd.iter().enumerate() {
                let d = (row[k] - 2.0 * p1[j] + p2[j]) / 4.0;
                // A non-finite command stops the run; it is not chatter.
                self.chatter
                    .push_back(if d.is_finite() { d * d } else { 0.0 });
            }
        }
        p2.copy_from_slice(p1);
        for (v, &k) in p1.iter_mut().zip(&c.tau_cmd) {
            *v = row[k];
        }
    }

    /// The summary of the rows seen, `r` the run they came from (its steps,
    /// stop and wall time), `clamped` the outer loop's workspace-clamp
    /// count, `learned` what taught the gain; the error names a signal the
    /// summary needs that the record lacks.
    pub fn finish(
        self,
        r: &RunResult,
        clamped: u64,
        learned: Option<LearnedGain>,
    ) -> Result<Summary, AnalysisError> {
        let c = self.cols?;
        let p = &self.p;
        let n = p.joints;
        let dt = p.control_period_s;
        let rows = self.rows;
        // Steady contact: the run covers the whole window and the sensor
        // reads contact at every sample in it.
        let window = match self.t_first {
            Some(t0) if self.t_last - STEADY_WINDOW_S >= t0 => {
                Some([self.t_last - STEADY_WINDOW_S, self.t_last])
            }
            _ => None,
        };
        let in_window: Vec<&(f64, bool, f64, f64)> = match window {
            Some([a, _]) => self.window.iter().filter(|w| w.0 >= a).collect(),
            None => Vec::new(),
        };
        let steady_contact = window.is_some() && in_window.iter().all(|w| w.1);
        let steady_window = window.filter(|_| steady_contact);
        let steady = steady_window
            .map(|_| in_window.iter().map(|w| w.2).sum::<f64>() / in_window.len() as f64);
        let steady_force = steady_window
            .map(|_| in_window.iter().map(|w| w.3).sum::<f64>() / in_window.len() as f64);
        let task = if !p.surface {
            TaskOutcome::NoSurface
        } else if self.onset.is_none() {
            TaskOutcome::NeverTouched
        } else if self.last_contact == Some(false) {
            TaskOutcome::ContactLost
        } else if steady_contact {
            TaskOutcome::ContactHeld
        } else {
            TaskOutcome::ContactUnsteady
        };
        let in_contact = self.onset.map(|(i, _)| {
            let cnt = (rows - i).max(1) as f64;
            let (sum, max) = self.in_contact;
            let [en, et] = self.in_contact_nt;
            (
                sum.map(|v| (v / cnt).sqrt()),
                max,
                (en / cnt).sqrt(),
                (et / cnt).sqrt(),
            )
        });
        // Over the final window (every buffered row when the run is
        // shorter than it).
        let chatter = {
            let stride = n + 1;
            let from = window.map_or(f64::NEG_INFINITY, |[a, _]| a);
            let mut sum = vec![0.0; n];
            let mut cnt = 0usize;
            for k in (0..self.chatter.len()).step_by(stride) {
                if self.chatter[k] >= from {
                    cnt += 1;
                    for (j, s) in sum.iter_mut().enumerate() {
                        *s += self.chatter[k + 1 + j];
                    }
                }
            }
            (cnt > 0).then(|| sum.iter().map(|s| (s / cnt as f64).sqrt()).collect())
        };
        let cost_critic = match c.critic {
            Some(_) if self.log_width > 1 => Some(self.cost_critic),
            _ => None,
        };
        let (wn, wr) = match (self.log_recent.front(), self.log_recent.back()) {
            (Some(earlier), Some(last)) if self.log_width > 1 => {
                let norm = last[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
                let rate = last[1..]
                    .iter()
                    .zip(&earlier[1..])
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
                (norm, rate)
            }
            _ => (0.0, 0.0),
        };
        let k1 = p.k1_steady;
        // No surface, no penetration to predict.
        let predicted = if p.surface && p.surface_stiffness - k1 != 0.0 {
            let xs = p.surface_stiffness * p.surface_x0 / (p.surface_stiffness - k1);
            Some(p.surface_x0 - xs)
        } else {
            None
        };
        let mut summary = Summary {
            plant: p.plant,
            scenario: p.scenario.clone(),
            controller: p.controller.clone(),
            controller_blocks: p.controller_blocks.clone(),
            duration_s: p.duration_s,
            control_period_s: dt,
            steps: r.steps,
            plant_step: p.plant_step.clone(),
            q0_solved_rad: p.q0_solved.clone(),
            completed: r.completed,
            stop_reason: r.stop_reason.clone(),
            torque_limit_nm: p.torque_limit.clone(),
            max_abs_torque: self.max_abs_torque,
            max_abs_torque_command: self.max_abs_torque_command,
            saturated_fraction: self.saturated as f64 / (rows * n).max(1) as f64,
            command_chatter_nm: chatter,
            contact_onset_s: self.onset.map(|(_, t)| t),
            // When the path reaches the face; a held pose has no path.
            contact_onset_predicted_s: p.reference_start.and_then(|(x_start, u_d)| {
                let x0 = p.surface_x0;
                (p.surface && x0 > 0.0 && x0 < x_start && u_d < 0.0)
                    .then(|| (x0 / x_start).ln() / u_d)
            }),
            contact_transitions: self.transitions,
            peak_force_n: self.peak_force,
            task,
            verdict: super::Verdict {
                passed: false,
                checks: Vec::new(),
            },
            steady_penetration_m: steady,
            steady_force_n: steady_force,
            steady_window_s: steady_window,
            predicted_penetration_m: predicted,
            tracking_rms_m: in_contact.map(|s| s.0),
            tracking_max_m: in_contact.map(|s| s.1),
            tracking_rms_before_contact_m: self.before_stats,
            tracking_rms_normal_m: in_contact.map(|s| s.2),
            tracking_rms_tangential_m: in_contact.map(|s| s.3),
            orientation_error_max_rad: c.orientation.map(|_| self.orientation_max),
            hold_error_rms: c.hold.as_ref().map(|_| {
                let cnt = rows.max(1) as f64;
                self.hold.0.iter().map(|s| (s / cnt).sqrt()).collect()
            }),
            hold_error_max: c.hold.as_ref().map(|_| self.hold.1.clone()),
            hold_error_final: c.hold.as_ref().map(|_| self.hold.2.clone()),
            link_contact: c.link_contact.map(|_| LinkContact {
                onset_s: self.links.1,
                duration_s: self.links.2 as f64 * dt,
                links: (0..64)
                    .filter(|b| self.links.0 & (1u64 << b) != 0)
                    .map(|b| {
                        p.body_names
                            .get(b)
                            .cloned()
                            .unwrap_or_else(|| format!("body {b}"))
                    })
                    .collect(),
            }),
            cost_admittance: c.reference.map(|_| self.cost9),
            cost_critic,
            ke: p.ke,
            ke_opt: p.ke_opt,
            ke_learned: learned,
            weights_norm_final: wn,
            weights_rate_final: wr,
            workspace_clamped_steps: clamped,
            wall_time_s: r.wall_time_s,
            render: None,
        };
        summary.verdict = super::judge(&summary, &p.verdict);
        Ok(summary)
    }
}

/// RMS of each component of `count` error triples.
fn rms<'a>(e: impl Iterator<Item = &'a [f64; 3]>, count: usize) -> [f64; 3] {
    let mut sum = [0.0; 3];
    for e in e {
        for j in 0..3 {
            sum[j] += e[j] * e[j];
        }
    }
    let cnt = count.max(1) as f64;
    sum.map(|v| (v / cnt).sqrt())
}

impl crate::sim::RowSink for Summariser {
    fn header(&mut self, columns: &[crate::control::Signal]) {
        let names: Vec<String> = columns.iter().map(|s| s.name.clone()).collect();
        self.header_names(&names);
    }

    fn rows(&mut self, rows: &[f64]) {
        let Ok(c) = self.cols.clone() else { return };
        for row in rows.chunks_exact(self.width.max(1)) {
            self.row(&c, row);
        }
    }

    fn log_header(&mut self, names: &[String]) {
        self.log_width = names.len();
    }

    fn log_rows(&mut self, rows: &[f64]) {
        if self.log_width == 0 {
            return;
        }
        for row in rows.chunks_exact(self.log_width) {
            // The weight rate compares the last row with the latest one at
            // least 1 s before it (the first row if none is): a row with a
            // later such row behind it can no longer be that one.
            let threshold = row[0] - 1.0 + 1e-9;
            while self.log_recent.len() >= 2 && self.log_recent[1][0] <= threshold {
                self.log_recent.pop_front();
            }
            self.log_recent.push_back(row.to_vec());
        }
    }
}
