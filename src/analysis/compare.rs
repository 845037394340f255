//! Two runs of the same scenario on different plants, compared.

use crate::sim::RunResult;

/// Joint-angle difference between two runs' records: `(max, RMS)` over
/// every common row and joint, rad; `None` when the runs share no row (a
/// comparison over nothing is not a zero difference).
pub fn joint_difference(a: &RunResult, b: &RunResult, n: usize) -> Option<(f64, f64)> {
    let rows = a.record.rows().min(b.record.rows());
    if rows == 0 || n == 0 {
        return None;
    }
    let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0usize);
    for i in 0..n {
        let name = format!("q{i}");
        let (ca, cb) = (a.record.column(&name).ok()?, b.record.column(&name).ok()?);
        for r in 0..rows {
            let d = ca[r] - cb[r];
            max = max.max(d.abs());
            sum += d * d;
            count += 1;
        }
    }
    Some((max, (sum / count as f64).sqrt()))
}
