//! Two runs of the same scenario on different plants, compared.

use crate::sim::RunResult;

/// The joint-angle difference of two runs, accumulated row by row (so two
/// runs going side by side need not be kept): the largest `|q_a − q_b|`
/// and the RMS over every row and joint added.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointDifference {
    max: f64,
    sum: f64,
    count: usize,
}

impl JointDifference {
    /// Add one row's joint angles of each run.
    pub fn add(&mut self, qa: &[f64], qb: &[f64]) {
        for (a, b) in qa.iter().zip(qb) {
            let d = a - b;
            self.max = self.max.max(d.abs());
            self.sum += d * d;
            self.count += 1;
        }
    }

    /// `(max, RMS)`, rad; `None` when nothing was added (a comparison over
    /// nothing is not a zero difference).
    pub fn result(&self) -> Option<(f64, f64)> {
        (self.count > 0).then(|| (self.max, (self.sum / self.count as f64).sqrt()))
    }
}

/// Joint-angle difference between two runs' kept records: `(max, RMS)` over
/// every common row and joint, rad; `None` when the runs share no row.
pub fn joint_difference(a: &RunResult, b: &RunResult, n: usize) -> Option<(f64, f64)> {
    let rows = a.record.rows().min(b.record.rows());
    let (ia, ib): (Vec<usize>, Vec<usize>) = (0..n)
        .map(|i| {
            let name = format!("q{i}");
            Some((a.record.column_index(&name)?, b.record.column_index(&name)?))
        })
        .collect::<Option<Vec<_>>>()?
        .into_iter()
        .unzip();
    let mut d = JointDifference::default();
    let (mut qa, mut qb) = (vec![0.0; n], vec![0.0; n]);
    for r in 0..rows {
        let (ra, rb) = (a.record.row(r), b.record.row(r));
        for j in 0..n {
            (qa[j], qb[j]) = (ra[ia[j]], rb[ib[j]]);
        }
        d.add(&qa, &qb);
    }
    d.result()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Record;

    fn run(rows: &[[f64; 3]]) -> RunResult {
        RunResult {
            record: Record {
                names: vec!["t".into(), "q0".into(), "q1".into()],
                values: rows.iter().flatten().copied().collect(),
            },
            log: Record {
                names: Vec::new(),
                values: Vec::new(),
            },
            rows: rows.len() as u64,
            columns: Vec::new(),
            steps: rows.len() as u64,
            completed: true,
            stop_reason: None,
            wall_time_s: 0.0,
        }
    }

    #[test]
    fn a_comparison_over_no_rows_is_no_answer() {
        assert_eq!(
            joint_difference(&run(&[]), &run(&[[0.0, 1.0, 2.0]]), 2),
            None
        );
        let (max, rms) =
            joint_difference(&run(&[[0.0, 1.0, 2.0]]), &run(&[[0.0, 1.5, 2.0]]), 2).unwrap();
        assert_eq!(max, 0.5);
        assert!((rms - (0.25f64 / 2.0).sqrt()).abs() < 1e-15);
    }
}
