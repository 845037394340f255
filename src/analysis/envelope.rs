//! The bounded record that plots and the video's live strip are drawn
//! from: every recorded signal's envelope plus the derived signals they
//! show, computed row by row before decimation.

use super::task_signals::{Affine, TaskSignal};
use crate::control::TaskFrame;
use crate::sim::envelope::{DeriveFn, Derived};
use crate::sim::{Envelope, ENVELOPE_BUCKETS};

/// Name of the derived column holding the running cost (9).
pub const COST9: &str = "cost9";
/// Name of the derived column holding `|F|`.
pub const FORCE_NORM: &str = "force_norm";

/// The envelope plots read ([`ENVELOPE_BUCKETS`] buckets): the record's
/// columns, then `x-x_r`, the task-frame signals of `frame` (each
/// [`TaskSignal`] by its [`name`](TaskSignal::name)), the running cost (9)
/// [`COST9`] with weights `q_e1`, `r_e` at period `dt` (along the normal,
/// `(p − p_d)·n` and `F·n`, as the summary's `cost_admittance`; on the
/// paper's wall [`cost9_running`](super::cost9_running) of `x`, `x_d`,
/// `F_x`), `|F|` [`FORCE_NORM`], and `q{i}-q_r{i}` for the `n` joints (each
/// where its signals are recorded).
pub fn plot_envelope(q_e1: f64, r_e: f64, dt: f64, n: usize, frame: &TaskFrame) -> Envelope {
    let find = |names: &[String], c: &str| names.iter().position(|n| n == c);
    let fr = *frame;
    let cost = Derived {
        name: COST9.into(),
        make: Box::new(move |names| {
            let e = Affine::new(TaskSignal::ErrorDesiredNormal, &fr, names)?;
            let f = Affine::new(TaskSignal::ForceNormal, &fr, names)?;
            let mut cost = 0.0;
            let f: DeriveFn = Box::new(move |row: &[f64]| {
                let (e, f) = (e.eval(row), f.eval(row));
                cost += (q_e1 * e * e + r_e * f * f) * dt;
                cost
            });
            Some(f)
        }),
    };
    let norm = Derived {
        name: FORCE_NORM.into(),
        make: Box::new(move |names| {
            let fx = find(names, "fx")?;
            let (fy, fz) = (find(names, "fy"), find(names, "fz"));
            let f: DeriveFn = Box::new(move |row: &[f64]| {
                let g = |i: Option<usize>| i.map_or(0.0, |i| row[i]);
                (row[fx] * row[fx] + g(fy) * g(fy) + g(fz) * g(fz)).sqrt()
            });
            Some(f)
        }),
    };
    // `x-x_r` for the video's strip on the paper's wall.
    let mut derived = vec![Derived::difference("x", "x_r")];
    derived.extend(TaskSignal::ALL.map(|s| Derived {
        name: s.name().into(),
        make: Box::new(move |names| {
            let a = Affine::new(s, &fr, names)?;
            let f: DeriveFn = Box::new(move |row: &[f64]| a.eval(row));
            Some(f)
        }),
    }));
    derived.extend([cost, norm]);
    derived.extend((0..n).map(|i| Derived::difference(&format!("q{i}"), &format!("q_r{i}"))));
    Envelope::new(ENVELOPE_BUCKETS, derived)
}
