//! `adpsim merge`: the `sweep.csv` of shard folders joined into one.

use super::{PlanInfo, SweepError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What `merge` found: the runs it joined and those of the plan it did not find.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeOutcome {
    /// Rows written.
    pub rows: usize,
    /// Runs of the whole sweep in no shard, by index.
    pub missing: Vec<usize>,
}

/// Join the `sweep.csv` of shard folders into `out/sweep.csv`. Every run of
/// the plan (from each folder's `plan.json`) must be there, or it is an
/// error naming the missing ones and nothing is written — unless `partial`.
/// Rows are sorted by run index (a run present in two folders is kept once).
pub fn merge(dirs: &[PathBuf], out: &Path, partial: bool) -> Result<MergeOutcome, SweepError> {
    let mut header: Option<String> = None;
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    let mut total: Option<usize> = None;
    for d in dirs {
        let plan = d.join("plan.json");
        let info: PlanInfo = std::fs::read_to_string(&plan)
            .map_err(|e| SweepError::File(format!("{}: {e}", plan.display())))
            .and_then(|t| {
                serde_json::from_str(&t)
                    .map_err(|e| SweepError::File(format!("{}: {e}", plan.display())))
            })?;
        match total {
            Some(t) if t != info.total_runs => {
                return Err(SweepError::File(format!(
                    "{}: a sweep of {} runs, but the first folder's has {t}",
                    plan.display(),
                    info.total_runs
                )))
            }
            _ => total = Some(info.total_runs),
        }
        let p = d.join("sweep.csv");
        let text = std::fs::read_to_string(&p)
            .map_err(|e| SweepError::File(format!("{}: {e}", p.display())))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or_default().to_string();
        match &header {
            None => header = Some(h),
            Some(existing) if *existing != h => {
                return Err(SweepError::File(format!(
                    "{}: its columns differ from the first shard's",
                    p.display()
                )))
            }
            Some(_) => {}
        }
        for line in lines.filter(|l| !l.is_empty()) {
            let idx: usize = line
                .split(',')
                .next()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| {
                    SweepError::File(format!("{}: a row without a run index", p.display()))
                })?;
            rows.insert(idx, line.to_string());
        }
    }
    let missing: Vec<usize> = (0..total.unwrap_or(0))
        .filter(|i| !rows.contains_key(i))
        .collect();
    if !missing.is_empty() && !partial {
        let shown: Vec<String> = missing.iter().take(20).map(|i| i.to_string()).collect();
        return Err(SweepError::File(format!(
            "{} of {} runs are in none of the folders (runs {}{}): merge the missing shards too, or pass --partial",
            missing.len(),
            total.unwrap_or(0),
            shown.join(", "),
            if missing.len() > 20 { ", …" } else { "" }
        )));
    }
    std::fs::create_dir_all(out)?;
    let header = header.unwrap_or_default();
    crate::sim::write_atomic(&out.join("sweep.csv"), |w| {
        writeln!(w, "{header}")?;
        for line in rows.values() {
            writeln!(w, "{line}")?;
        }
        Ok(())
    })?;
    Ok(MergeOutcome {
        rows: rows.len(),
        missing,
    })
}
