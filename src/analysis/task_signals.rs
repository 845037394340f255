//! The task-frame signals the plots show, from a record's world-frame
//! columns: the normal coordinate `c_n = (p − o)·n` of the tip, of the
//! desired and of the modified reference, the sensed normal force `F·n`,
//! and the tracking error `p − p_r` (and `p − p_d`) resolved in the frame.
//!
//! Each is an affine function of a row's world columns (`x, y, z`, `x_r …`,
//! `fx …`), so it is computed row by row, before a record is bucketed (the
//! envelope of `F·n` is not `n` dotted with the envelopes of `F`'s
//! components). On the paper's wall (`o = 0`, `n = x̂`, `t_1 = ŷ`) every
//! signal is its world column, or the difference of two, to the last bit:
//! a coefficient of zero drops its column and one of one leaves it as it is.

use crate::control::TaskFrame;
use nalgebra::Vector3;

/// A signal of the task frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskSignal {
    /// The tip's normal coordinate `(p − o)·n`, m (the paper's `x`).
    Normal,
    /// The desired trajectory's, `(p_d − o)·n`, m (the paper's `x_d`).
    NormalDesired,
    /// The modified reference's, `(p_r − o)·n`, m (the paper's `x_r`).
    NormalReference,
    /// The sensed force along the normal, `F·n`, N (the paper's `F_x`).
    ForceNormal,
    /// The tracking error along the normal, `(p − p_r)·n`, m.
    ErrorNormal,
    /// The tracking error along the first tangent, `(p − p_r)·t_1`, m.
    ErrorTangent1,
    /// The tracking error along the second tangent, `(p − p_r)·t_2`, m
    /// (only where the task tracks `z`: a planar task has no `z_r`).
    ErrorTangent2,
    /// The error from the desired trajectory along the normal,
    /// `(p − p_d)·n`, m: cost (9)'s `x − x_d`.
    ErrorDesiredNormal,
}

impl TaskSignal {
    /// Every signal, in the envelope's column order.
    pub const ALL: [TaskSignal; 8] = [
        TaskSignal::Normal,
        TaskSignal::NormalDesired,
        TaskSignal::NormalReference,
        TaskSignal::ForceNormal,
        TaskSignal::ErrorNormal,
        TaskSignal::ErrorTangent1,
        TaskSignal::ErrorTangent2,
        TaskSignal::ErrorDesiredNormal,
    ];

    /// Its column name in a plot record.
    pub fn name(self) -> &'static str {
        match self {
            TaskSignal::Normal => "c_n",
            TaskSignal::NormalDesired => "c_n_d",
            TaskSignal::NormalReference => "c_n_r",
            TaskSignal::ForceNormal => "f_n",
            TaskSignal::ErrorNormal => "e_r_n",
            TaskSignal::ErrorTangent1 => "e_r_t1",
            TaskSignal::ErrorTangent2 => "e_r_t2",
            TaskSignal::ErrorDesiredNormal => "e_d_n",
        }
    }
}

/// `Σ c_k row[i_k] + offset`: one task signal of a record's rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Affine {
    terms: Vec<(usize, f64)>,
    offset: f64,
}

impl Affine {
    /// `signal` of rows with these column `names` in `frame`; `None` when
    /// a column it needs (with a nonzero coefficient) is not among them.
    /// A planar record's references have no `z_r`, `z_d`: the tip's `z`
    /// stands for them (its task tracks none), and it has no
    /// [`TaskSignal::ErrorTangent2`].
    pub fn new(signal: TaskSignal, frame: &TaskFrame, names: &[String]) -> Option<Affine> {
        let find = |c: &str| names.iter().position(|n| n == c);
        let has = |c: &str| find(c).is_some();
        let point = |x: &'static str, y: &'static str, z: &'static str| -> [&'static str; 3] {
            [x, y, if has(z) { z } else { "z" }]
        };
        let tip = ["x", "y", "z"];
        let (n, t1, t2) = (frame.normal, frame.t1, frame.t2);
        // (columns, vector): + v·p for the first, − v·p for the second.
        type Cols = [&'static str; 3];
        let (plus, minus, v, offset): (Cols, Option<Cols>, Vector3<f64>, f64) = match signal {
            TaskSignal::Normal => (tip, None, n, -frame.origin.dot(&n)),
            TaskSignal::NormalDesired => {
                (point("x_d", "y_d", "z_d"), None, n, -frame.origin.dot(&n))
            }
            TaskSignal::NormalReference => {
                (point("x_r", "y_r", "z_r"), None, n, -frame.origin.dot(&n))
            }
            TaskSignal::ForceNormal => (["fx", "fy", "fz"], None, n, 0.0),
            TaskSignal::ErrorNormal => (tip, Some(point("x_r", "y_r", "z_r")), n, 0.0),
            TaskSignal::ErrorTangent1 => (tip, Some(point("x_r", "y_r", "z_r")), t1, 0.0),
            TaskSignal::ErrorTangent2 if has("z_r") => (tip, Some(["x_r", "y_r", "z_r"]), t2, 0.0),
            TaskSignal::ErrorTangent2 => return None,
            TaskSignal::ErrorDesiredNormal => (tip, Some(point("x_d", "y_d", "z_d")), n, 0.0),
        };
        let mut terms: Vec<(usize, f64)> = Vec::new();
        let mut add = |cols: Cols, sign: f64| -> Option<()> {
            for (c, &vk) in cols.iter().zip(v.iter()) {
                if vk == 0.0 {
                    continue;
                }
                let i = find(c)?;
                match terms.iter_mut().find(|(j, _)| *j == i) {
                    Some(t) => t.1 += sign * vk,
                    None => terms.push((i, sign * vk)),
                }
            }
            Some(())
        };
        add(plus, 1.0)?;
        if let Some(m) = minus {
            add(m, -1.0)?;
        }
        // A column standing for itself and its reference (a planar task's
        // z) cancels.
        terms.retain(|t| t.1 != 0.0);
        Some(Affine { terms, offset })
    }

    /// Its value at `row` (a row of the record whose names built it).
    pub fn eval(&self, row: &[f64]) -> f64 {
        let mut terms = self.terms.iter();
        // The first term as it is: `1 · x` is `x`, bit for bit.
        let mut v = terms.next().map_or(0.0, |&(i, c)| c * row[i]);
        for &(i, c) in terms {
            v += c * row[i];
        }
        if self.offset != 0.0 {
            v += self.offset;
        }
        v
    }
}

/// `signal` at every row of a record with these `names` and row-major
/// `values`; `None` as [`Affine::new`].
pub fn task_column(
    signal: TaskSignal,
    frame: &TaskFrame,
    names: &[String],
    values: &[f64],
) -> Option<Vec<f64>> {
    let a = Affine::new(signal, frame, names)?;
    Some(
        values
            .chunks_exact(names.len().max(1))
            .map(|r| a.eval(r))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn on_the_papers_wall_each_signal_is_its_world_column_bit_for_bit() {
        let cols = names(&[
            "t", "x", "y", "z", "fx", "fy", "fz", "x_r", "y_r", "x_d", "y_d",
        ]);
        let row = [
            0.5,
            0.1 + 0.2,
            -0.7,
            0.0,
            3e-3,
            1e-9,
            0.0,
            0.3,
            0.25,
            0.29,
            0.1,
        ];
        let f = TaskFrame::world();
        let v = |s| Affine::new(s, &f, &cols).unwrap().eval(&row);
        assert_eq!(v(TaskSignal::Normal), row[1]);
        assert_eq!(v(TaskSignal::ForceNormal), row[4]);
        assert_eq!(v(TaskSignal::NormalReference), row[7]);
        assert_eq!(v(TaskSignal::NormalDesired), row[9]);
        assert_eq!(v(TaskSignal::ErrorNormal), row[1] - row[7]);
        assert_eq!(v(TaskSignal::ErrorTangent1), row[2] - row[8]);
        assert_eq!(v(TaskSignal::ErrorDesiredNormal), row[1] - row[9]);
        // A planar task tracks no z.
        assert!(Affine::new(TaskSignal::ErrorTangent2, &f, &cols).is_none());
    }

    #[test]
    fn a_missing_column_is_needed_only_where_its_coefficient_is_not_zero() {
        // A planar record read back from its CSV has no z.
        let cols = names(&["t", "x", "y", "fx"]);
        let f = TaskFrame::world();
        assert!(Affine::new(TaskSignal::Normal, &f, &cols).is_some());
        assert!(Affine::new(TaskSignal::ForceNormal, &f, &cols).is_some());
        let table = TaskFrame::new(Vector3::zeros(), Vector3::z(), None).unwrap();
        assert!(Affine::new(TaskSignal::Normal, &table, &cols).is_none());
        assert!(Affine::new(TaskSignal::ErrorNormal, &f, &cols).is_none());
    }
}
