//! The bounded record that plots and the video's live strip are drawn
//! from: every recorded signal's envelope plus the derived signals they
//! show, computed row by row before decimation.

use crate::sim::envelope::{DeriveFn, Derived};
use crate::sim::{Envelope, ENVELOPE_BUCKETS};

/// Name of the derived column holding the running cost (9).
pub const COST9: &str = "cost9";
/// Name of the derived column holding `|F|`.
pub const FORCE_NORM: &str = "force_norm";

/// The envelope plots read ([`ENVELOPE_BUCKETS`] buckets): the record's
/// columns, then `x-x_r`, `y-y_r`, `x-x_d`, the running cost (9)
/// [`COST9`] with weights `q_e1`, `r_e` at period `dt` (as
/// [`cost9_running`](super::cost9_running) computes it), `|F|`
/// [`FORCE_NORM`], and `q{i}-q_r{i}` for the `n` joints (each where its
/// signals are recorded).
pub fn plot_envelope(q_e1: f64, r_e: f64, dt: f64, n: usize) -> Envelope {
    let find = |names: &[String], c: &str| names.iter().position(|n| n == c);
    let cost = Derived {
        name: COST9.into(),
        make: Box::new(move |names| {
            let (x, xd, f) = (find(names, "x")?, find(names, "x_d")?, find(names, "fx")?);
            let mut cost = 0.0;
            let f: DeriveFn = Box::new(move |row: &[f64]| {
                let e = row[x] - row[xd];
                cost += (q_e1 * e * e + r_e * row[f] * row[f]) * dt;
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
    let mut derived = vec![
        Derived::difference("x", "x_r"),
        Derived::difference("y", "y_r"),
        Derived::difference("x", "x_d"),
        cost,
        norm,
    ];
    derived.extend((0..n).map(|i| Derived::difference(&format!("q{i}"), &format!("q_r{i}"))));
    Envelope::new(ENVELOPE_BUCKETS, derived)
}
