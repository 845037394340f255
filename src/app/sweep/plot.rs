//! `sweep.png`.

use super::{RunRow, RunStatus, NUMBER_COLUMNS};
use crate::app::plot;
use std::path::Path;

/// `sweep.png`: headline numbers against the first swept key.
pub(super) fn plot_sweep(
    path: &Path,
    keys: &[String],
    rows: &[RunRow],
) -> Result<(), plot::PlotError> {
    use plot::{Panel, Series, COLORS};
    let Some(key) = keys.first() else {
        return Ok(());
    };
    let mut ok: Vec<&RunRow> = rows.iter().filter(|r| r.status == RunStatus::Ok).collect();
    let x_of = |r: &RunRow| {
        r.values
            .first()
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    ok.sort_by(|a, b| x_of(a).total_cmp(&x_of(b)));
    let xs: Vec<f64> = ok.iter().map(|r| x_of(r)).collect();
    let col = |name: &str| {
        let i = NUMBER_COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
        ok.iter().map(|r| r.numbers[i]).collect::<Vec<f64>>()
    };
    fn panel<'a>(key: &str, title: &str, y_label: &str, series: Vec<Series<'a>>) -> Panel<'a> {
        Panel {
            title: title.into(),
            x_label: key.into(),
            y_label: y_label.into(),
            series,
            legend: true,
        }
    }
    let s = |label: &str, y: Vec<f64>, c: usize| Series {
        label: label.into(),
        x: &xs,
        y,
        color: COLORS[c],
        dashed: false,
    };
    plot::figure(
        path,
        1000,
        320,
        &[
            panel(
                key,
                "Steady penetration (last 5 s)",
                "m",
                vec![
                    s("measured", col("steady_penetration_m"), 0),
                    s("law (16) prediction", col("predicted_penetration_m"), 1),
                ],
            ),
            panel(
                key,
                "Tracking RMS from contact",
                "m",
                vec![
                    s("x − x_r", col("tracking_rms_x_m"), 0),
                    s("y − y_r", col("tracking_rms_y_m"), 2),
                ],
            ),
            panel(
                key,
                "Cost (9)",
                "cost",
                vec![s("cost (9)", col("cost_admittance"), 3)],
            ),
        ],
    )
}
