//! The adpsim side of the MuJoCo anchor (`benches/anchors/mujoco_anchor.py`
//! runs it and MuJoCo in one process tree, on one core, and prints the
//! ratios): the 20 s paper run's closed loop on each plant, and each
//! plant's own stepping under the same torques replayed open loop.
//!
//! `cargo bench --bench anchor [-- --repeats N] [--torques FILE] [--only PLANT]
//! [--rapier-iterations N] [--scenario FILE]`
//! prints `model M_q0 …` and `model G_q0 …` (the model's `M` and `G` at the
//! start pose), then one `anchor NAME SECONDS` line per measurement (the best of N,
//! the measurements interleaved so that a slow spell of the machine hits
//! them alike) and, with `--torques`, writes the analytic closed loop's
//! applied torques (one `τ0 τ1 …` row per control period) for MuJoCo to
//! replay; with `--angles FILE`, its joint angles `q0 q1 …` at each period's
//! start (MuJoCo's servo follows them for the 7-joint arm, whose open-loop
//! replay under gravity drifts off the path).
//!
//! - `closed_loop/PLANT`: `experiment::run_task` of the paper scenario, or
//!   of `--scenario FILE` (`scenarios/arm7_table.toml` for the 7-joint arm)
//!   (plant, controller, sensor, the kept record, the online summary; no
//!   files, no plots).
//! - `plant_only/PLANT`: the same plant stepped 20 000 times with the
//!   applied torques of that plant's closed loop, nothing else.
//! - `with_controller/PLANT`: as `plant_only`, with the scenario's
//!   controller computing its command from each observation (the command
//!   dropped, the torques replayed): the plant and the controller, without
//!   the runner, the record and the summary. So `with_controller −
//!   plant_only` is the controller's time on the run's own states, and
//!   `closed_loop − with_controller` the loop's (sensor, record, summary).

use adpsim::experiment as task;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let repeats: usize = value("--repeats").map_or(5, |v| v.parse().expect("--repeats N"));
    let torques_out = value("--torques");
    let angles_out = value("--angles");
    // `--only analytic|rapier` (for profiling one plant).
    let only = value("--only");
    // `--rapier-iterations N` (for choosing the default).
    let iterations =
        value("--rapier-iterations").map(|v| v.parse().expect("--rapier-iterations N"));

    let mut s = match value("--scenario") {
        Some(path) => {
            Scenario::load(Some(std::path::Path::new(&path)), &[]).expect("--scenario FILE")
        }
        None => Scenario::default(),
    };
    s.output.plots = false;
    if let Some(it) = iterations {
        s.rapier.solver_iterations = Some(it);
    }
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    // The model at the start pose, for the anchor to check that MuJoCo read
    // the same arm: `M(q0)` row-major, `G(q0)`.
    let mut data = adpsim::model::Data::new(&model);
    let q0 = adpsim::setup::start_pose(&s, &model).to_vec();
    let g: Vec<f64> = adpsim::model::gravity_torques(&model, &mut data, &q0)
        .iter()
        .copied()
        .collect();
    let m = adpsim::model::crba(&model, &mut data, &q0).transpose();
    let line = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!("model M_q0 {}", line(m.as_slice()));
    println!("model G_q0 {}", line(&g));
    let kinds: Vec<PlantKind> = [PlantKind::Analytic, PlantKind::Rapier]
        .into_iter()
        .filter(|k| only.as_deref().is_none_or(|o| o == k.as_str()))
        .collect();

    // The applied torques of each plant's closed loop, n per period, and
    // where it ended, q(T).
    let mut angles = Vec::new();
    let (applied, q_end): (Vec<Vec<f64>>, Vec<Vec<f64>>) = kinds
        .iter()
        .map(|&kind| {
            let run = task::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap();
            assert!(run.summary.completed);
            let rec = &run.result.record;
            let col = |name: String| rec.column(&name).unwrap();
            let cols: Vec<Vec<f64>> = (0..model.dof()).map(|i| col(format!("tau{i}"))).collect();
            let q: Vec<Vec<f64>> = (0..model.dof()).map(|i| col(format!("q{i}"))).collect();
            let q_end = q.iter().map(|c| *c.last().unwrap()).collect();
            if angles.is_empty() {
                angles = (0..rec.rows())
                    .flat_map(|r| q.iter().map(move |c| c[r]))
                    .collect();
            }
            let torques = (0..rec.rows())
                .flat_map(|r| cols.iter().map(move |c| c[r]))
                .collect();
            (torques, q_end)
        })
        .unzip();
    let n = model.dof();
    let rows = |values: &[f64]| -> String {
        values
            .chunks(n)
            .map(|row| {
                let cells: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
                cells.join(" ") + "\n"
            })
            .collect()
    };
    if let Some(path) = &torques_out {
        std::fs::write(path, rows(&applied[0])).expect("write the torques");
    }
    if let Some(path) = &angles_out {
        std::fs::write(path, rows(&angles)).expect("write the angles");
    }

    let mut best = vec![f64::INFINITY; 3 * kinds.len()];
    let mut drift = vec![0.0; kinds.len()];
    for _ in 0..repeats {
        for (j, &kind) in kinds.iter().enumerate() {
            let t = Instant::now();
            let run = task::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap();
            black_box(run.summary.steady_penetration_m);
            best[3 * j] = best[3 * j].min(t.elapsed().as_secs_f64());

            let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
            let n = model.dof();
            let t = Instant::now();
            for tau in applied[j].chunks(n) {
                plant.step(tau).unwrap();
            }
            let q = plant.observation().q.clone();
            best[3 * j + 1] = best[3 * j + 1].min(t.elapsed().as_secs_f64());
            let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
            let mut ctrl =
                adpsim::setup::build_controller(&s, &model, adpsim::setup::Purpose::Task { k })
                    .unwrap();
            let ctrl = ctrl.as_controller();
            let mut command = vec![0.0; n];
            let t = Instant::now();
            for tau in applied[j].chunks(n) {
                ctrl.compute(plant.observation(), &mut command);
                plant.step(tau).unwrap();
            }
            black_box(&command);
            best[3 * j + 2] = best[3 * j + 2].min(t.elapsed().as_secs_f64());
            // How far the replay drifted from the closed loop's path (open
            // loop under gravity drifts; the timing then covers other work).
            drift[j] = q_end[j]
                .iter()
                .zip(&q)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        }
    }
    for (j, kind) in kinds.iter().enumerate() {
        println!("anchor closed_loop/{} {:.6}", kind.as_str(), best[3 * j]);
        println!("anchor plant_only/{} {:.6}", kind.as_str(), best[3 * j + 1]);
        println!(
            "anchor with_controller/{} {:.6}",
            kind.as_str(),
            best[3 * j + 2]
        );
        println!(
            "replay plant_only/{} ends {:.3e} rad from the closed loop's q(T)",
            kind.as_str(),
            drift[j]
        );
    }
}
