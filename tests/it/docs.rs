//! The documentation lists what the program writes: every column of
//! `timeseries.csv`, for every controller, with its unit and meaning.

use adpsim::scenario::Scenario;
use adpsim::setup::{self, Purpose};
use adpsim::sim::{base_signals, column_label, link_signals};

/// `| label | unit | meaning |` for every written column of every controller.
fn column_rows() -> Vec<String> {
    let mut rows: Vec<String> = Vec::new();
    for kind in ["adp", "computed_torque", "fixed_admittance", "open_loop"] {
        let s = Scenario::from_toml_str("", &[format!("controller.kind={kind}")]).unwrap();
        let model = setup::load_model(&s).unwrap();
        let k = setup::optimal_gain(&s).unwrap();
        let mut ctrl = setup::build_controller(&s, &model, Purpose::Task { k }).unwrap();
        let mut cols = base_signals(model.dof());
        cols.extend(link_signals(true));
        cols.extend(ctrl.as_controller().signals());
        let omit = setup::constant_columns(&model);
        for c in cols.iter().filter(|c| !omit.contains(&c.name)) {
            let row = format!("| `{}` | {} | {} |", column_label(c), c.unit, c.meaning);
            if !rows.contains(&row) {
                rows.push(row);
            }
        }
    }
    // A spatial task's own columns (its per-joint ones repeat the above).
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_wall.toml");
    let s = Scenario::load(Some(std::path::Path::new(path)), &[]).unwrap();
    let model = setup::load_model(&s).unwrap();
    let k = setup::optimal_gain(&s).unwrap();
    let mut ctrl = setup::build_controller(&s, &model, Purpose::Task { k }).unwrap();
    let mut cols = base_signals(model.dof());
    cols.extend(ctrl.as_controller().signals());
    for c in cols
        .iter()
        .filter(|c| !c.name.ends_with(|d: char| d.is_ascii_digit()))
    {
        let row = format!("| `{}` | {} | {} |", column_label(c), c.unit, c.meaning);
        if !rows.contains(&row) {
            rows.push(row);
        }
    }
    rows
}

#[test]
fn every_timeseries_column_is_documented() {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/outputs.md")).unwrap();
    let missing: Vec<String> = column_rows()
        .into_iter()
        .filter(|r| !doc.contains(r.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/outputs.md lacks these rows of its column table:\n{}",
        missing.join("\n")
    );
}
