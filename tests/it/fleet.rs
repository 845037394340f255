//! The fleet (issue 25, item 9): seeded physical arms of 3 to 7 joints and
//! the shipped arms, each in the table task on both plants with the
//! scenario's settings. The generator is judged here against physics
//! (inertias a body can have, efforts that hold the arm in any pose); the
//! runs are judged by the verdict.

use crate::common::fleet::{self, FleetArm, EFFORT_MARGIN, MIN_EFFORT};
use crate::common::{OutDir, Rng};
use adpsim::analysis::Summary;
use adpsim::model::{self, Data, Model};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use nalgebra::{SymmetricEigen, Vector3};
use std::path::Path;

/// Seeds the quick test checks.
const QUICK_SEEDS: u64 = 40;

/// A moving body's inertia is one a body can have: principal moments
/// positive, each at most the sum of the other two.
fn check_inertia(arm: &FleetArm, m: &Model) {
    for (k, j) in m.joints.iter().enumerate() {
        let i = j.inertia.inertia;
        assert!(
            (i - i.transpose()).norm() == 0.0,
            "seed {} body {k}",
            arm.seed
        );
        let e = SymmetricEigen::new(i).eigenvalues;
        let (a, b, c) = (e[0], e[1], e[2]);
        assert!(
            a > 0.0 && b > 0.0 && c > 0.0,
            "seed {} body {k}: {e:?}",
            arm.seed
        );
        // Round-off of the six written digits aside.
        let tol = 1e-9 * (a + b + c);
        assert!(
            a <= b + c + tol && b <= a + c + tol && c <= a + b + tol,
            "seed {} body {k}: {e:?} breaks the triangle inequality",
            arm.seed
        );
    }
}

/// The links are real arms' sizes and masses: segments 0.05–0.45 m, masses
/// 10 kg down to 0.2 kg, not rising toward the tip, each centre of mass on
/// its segment (from the joint to the next joint, or to the tool).
fn check_links(arm: &FleetArm, m: &Model) {
    let n = m.dof();
    for k in 0..n {
        let end = if k + 1 < n {
            m.joints[k + 1].origin.translation.vector
        } else {
            m.ee.offset
        };
        let len = end.norm();
        assert!(
            (0.05 - 1e-9..=0.45 + 1e-9).contains(&len),
            "seed {} segment {k}: {len} m",
            arm.seed
        );
        let body = &m.joints[k].inertia;
        assert!(
            (0.2..=10.0).contains(&body.mass),
            "seed {} body {k}: {} kg",
            arm.seed,
            body.mass
        );
        if k > 0 {
            assert!(
                body.mass <= m.joints[k - 1].inertia.mass,
                "seed {}",
                arm.seed
            );
        }
        let t = body.com.dot(&end) / (len * len);
        let off = (body.com - t * end).norm();
        assert!(
            (0.0..=1.0).contains(&t) && off < 1e-6,
            "seed {} body {k}: centre of mass {:?} off its segment {end:?}",
            arm.seed,
            body.com
        );
    }
}

/// In any pose, no joint needs more than its effort over the margin to hold
/// the arm against gravity: the efforts are at least that multiple of the
/// full-reach torque, which no pose exceeds.
fn check_efforts(arm: &FleetArm, m: &Model) {
    let mut m = m.clone();
    m.gravity = Vector3::new(0.0, 0.0, -fleet::G);
    let mut d = Data::new(&m);
    let mut rng = Rng(arm.seed);
    for j in &m.joints {
        let e = j.effort_limit.unwrap();
        assert!(e >= MIN_EFFORT, "seed {}: {} {e}", arm.seed, j.name);
    }
    for _ in 0..200 {
        let q: Vec<f64> = m
            .joints
            .iter()
            .map(|j| {
                let (lo, hi) = j
                    .limits
                    .unwrap_or((-std::f64::consts::PI, std::f64::consts::PI));
                rng.uniform(lo, hi)
            })
            .collect();
        let g = model::gravity_torques(&m, &mut d, &q).clone();
        for (k, j) in m.joints.iter().enumerate() {
            let bound = j.effort_limit.unwrap() / EFFORT_MARGIN;
            assert!(
                g[k].abs() <= bound * (1.0 + 1e-9),
                "seed {}: {} needs {:.3} N·m at {q:?}, its effort {} over {EFFORT_MARGIN} is {bound:.3}",
                arm.seed,
                j.name,
                g[k],
                j.effort_limit.unwrap()
            );
        }
    }
}

/// The generator is deterministic and its arms are physical, load, and hold
/// themselves in their table task's start pose.
#[test]
fn fleet_arms_are_deterministic_physical_and_hold_their_start_pose() {
    let dir = OutDir::new("fleet", "quick");
    let mut counts = [0usize; 8];
    let mut unplaced = Vec::new();
    for seed in 0..QUICK_SEEDS {
        let arm = fleet::arm(seed);
        assert_eq!(arm.urdf, fleet::arm(seed).urdf, "seed {seed}");
        assert_ne!(arm.urdf, fleet::arm(seed + 1).urdf, "seed {seed}");
        let m = fleet::model(&arm);
        assert_eq!(m.dof(), arm.joints, "seed {seed}");
        assert!((3..=7).contains(&arm.joints));
        counts[arm.joints] += 1;
        check_inertia(&arm, &m);
        check_links(&arm, &m);
        check_efforts(&arm, &m);
        // The start pose, where the library solves one (an arm it does
        // not is the report's miss, not the generator's): held within the
        // efforts.
        let Ok(task) = fleet::table_task(&arm, &dir) else {
            unplaced.push(seed);
            continue;
        };
        let mut loaded = (*adpsim::setup::load_model(&task.scenario).unwrap()).clone();
        loaded.gravity = Vector3::new(0.0, 0.0, -fleet::G);
        let mut d = Data::new(&loaded);
        let g = model::gravity_torques(&loaded, &mut d, &loaded.q0).clone();
        for (k, j) in loaded.joints.iter().enumerate() {
            assert!(
                g[k].abs() < j.effort_limit.unwrap(),
                "seed {seed}: {} needs {} N·m at the start",
                j.name,
                g[k]
            );
        }
    }
    println!("no table placement for seeds {unplaced:?}");
    // Every joint count is in the fleet.
    assert!(counts[3..].iter().all(|&c| c > 0), "{counts:?}");
}

/// One (arm, plant) run of the fleet.
struct Row {
    name: String,
    joints: usize,
    plant: PlantKind,
    /// The run's summary, or why there was none (setup, placement).
    result: Result<Summary, String>,
}

impl Row {
    fn passed(&self) -> bool {
        matches!(&self.result, Ok(s) if s.verdict.passed)
    }

    fn failed_checks(&self) -> String {
        match &self.result {
            Ok(s) => s
                .verdict
                .failed()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join("; "),
            Err(e) => format!("setup: {e}"),
        }
    }
}

fn fmt_mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{:.3}", v * 1e3))
}

/// The run's numbers in one line.
fn summary_line(s: &Summary) -> String {
    // The worst joint's chatter as a fraction of its bound, and which.
    let chatter = s.command_chatter_nm.as_ref().map(|c| {
        c.iter()
            .zip(&s.torque_limit_nm)
            .enumerate()
            .map(|(j, (a, l))| (a / l, j + 1, *l))
            .fold((0.0, 0, 0.0), |b, x| if x.0 > b.0 { x } else { b })
    });
    format!(
        "{} onset {} s, rms n/t {}/{} mm, pen {}/{} mm (law), orient {}, sat {:.4}, chatter {}, peak {:.2} N{}",
        s.task.as_str(),
        s.contact_onset_s.map_or("-".into(), |t| format!("{t:.2}")),
        fmt_mm(s.tracking_rms_normal_m),
        fmt_mm(s.tracking_rms_tangential_m),
        fmt_mm(s.steady_penetration_m),
        fmt_mm(s.predicted_penetration_m),
        s.orientation_error_max_rad
            .map_or("-".into(), |a| format!("{a:.2e} rad")),
        s.saturated_fraction,
        chatter.map_or("-".into(), |(c, j, l)| format!("{c:.2e} (joint {j}, bound {l} N·m)")),
        s.peak_force_n,
        s.stop_reason
            .as_ref()
            .map_or(String::new(), |r| format!(", stopped: {r}")),
    )
}

fn run(s: &Scenario, plant: PlantKind) -> Result<Summary, String> {
    let model = adpsim::setup::load_model(s).map_err(|e| e.to_string())?;
    let ke = adpsim::setup::optimal_gain(s).map_err(|e| e.to_string())?;
    adpsim::experiment::run_task_streamed(
        s,
        plant,
        &model,
        ke,
        None,
        &adpsim::sim::CancelToken::new(),
        &mut adpsim::sim::Fanout(Vec::new()),
    )
    .map(|r| r.summary)
    .map_err(|e| e.to_string())
}

/// What the fleet runs: the shipped arms in their shipped scenarios (arm7
/// in the table task; the planar arms cannot face a table along +z, their
/// task is their own wall), then `n` generated arms in the table task.
fn cases(n: u64, dir: &Path) -> Vec<(String, usize, Result<Scenario, String>)> {
    let mut out = Vec::new();
    for (file, joints) in [
        ("arm7_table.toml", 7),
        ("paper.toml", 2),
        ("three_link_planar.toml", 3),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(file);
        out.push((
            file.to_string(),
            joints,
            Scenario::load(Some(&path), &[]).map_err(|e| e.to_string()),
        ));
    }
    for seed in 0..n {
        let arm = fleet::arm(seed);
        out.push((
            format!("seed {seed} {} {}", arm.layout, arm.tip_shape),
            arm.joints,
            fleet::table_task(&arm, dir).map(|t| t.scenario),
        ));
    }
    out
}

/// Every case on both plants, on `ADPSIM_FLEET_THREADS` threads (default:
/// the machine's).
fn run_fleet(n: u64, dir: &Path) -> Vec<Row> {
    let jobs: Vec<(String, usize, Result<Scenario, String>, PlantKind)> = cases(n, dir)
        .into_iter()
        .flat_map(|(name, joints, s)| {
            [PlantKind::Analytic, PlantKind::Rapier].map(|p| (name.clone(), joints, s.clone(), p))
        })
        .collect();
    let threads = std::env::var("ADPSIM_FLEET_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let rows = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((name, joints, s, plant)) = jobs.get(i) else {
                    break;
                };
                let result = s.clone().and_then(|s| run(&s, *plant));
                rows.lock().unwrap().push((
                    i,
                    Row {
                        name: name.clone(),
                        joints: *joints,
                        plant: *plant,
                        result,
                    },
                ));
            });
        }
    });
    let mut rows = rows.into_inner().unwrap();
    rows.sort_by_key(|(i, _)| *i);
    rows.into_iter().map(|(_, r)| r).collect()
}

fn fleet_size() -> u64 {
    std::env::var("ADPSIM_FLEET")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20)
}

/// The fleet's table: `cargo test --test it fleet::fleet_report --
/// --ignored --nocapture` (`ADPSIM_FLEET` arms, default 20).
#[test]
#[ignore = "a report: minutes of runs"]
fn fleet_report() {
    let dir = OutDir::new("fleet", "report");
    let t = std::time::Instant::now();
    let rows = run_fleet(fleet_size(), &dir);
    println!("| arm | joints | plant | passed | failed checks | summary |");
    println!("|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {} | {} | {} | {} |",
            r.name,
            r.joints,
            r.plant.as_str(),
            if r.passed() { "yes" } else { "NO" },
            r.failed_checks(),
            r.result.as_ref().map_or("-".into(), summary_line),
        );
    }
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        let of: Vec<&Row> = rows.iter().filter(|r| r.plant == plant).collect();
        println!(
            "{}: {} of {} pass",
            plant.as_str(),
            of.iter().filter(|r| r.passed()).count(),
            of.len()
        );
    }
    println!("{} runs in {:.0} s", rows.len(), t.elapsed().as_secs_f64());
}

/// The acceptance test: at least 95 % of the (arm, plant) runs hold
/// every verdict check. Ignored until the scheme's settings come from the
/// model (the lead's work); docs/findings.md "The fleet" lists the misses.
#[test]
#[ignore = "issue 25 item 9's acceptance test: fails until the settings follow the arm"]
fn the_fleet_holds_the_table_task_on_both_plants() {
    let dir = OutDir::new("fleet", "acceptance");
    let rows = run_fleet(fleet_size(), &dir);
    let misses: Vec<String> = rows
        .iter()
        .filter(|r| !r.passed())
        .map(|r| format!("{} on {}: {}", r.name, r.plant.as_str(), r.failed_checks()))
        .collect();
    let passed = rows.len() - misses.len();
    assert!(
        passed * 100 >= 95 * rows.len(),
        "{passed} of {} runs hold every check; misses:\n{}",
        rows.len(),
        misses.join("\n")
    );
}
