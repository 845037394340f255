//! Speed of the model algorithms, one control period on each plant, and
//! the 20 s paper scenario end to end (headless, no plots).
//!
//! `cargo bench --bench plants`; filter with e.g. `cargo bench --bench plants -- scenario`.

use adpsim::control::SinusoidTorque;
use adpsim::experiment as task;
use adpsim::model::{self, Data, Model};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn load(name: &str) -> Model {
    Model::from_urdf_file(format!("{}/urdf/{name}.urdf", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn dynamics(c: &mut Criterion) {
    for (name, q) in [
        ("two_link_planar", vec![0.3, 1.2]),
        ("three_link_planar", vec![0.3, 1.2, -0.4]),
    ] {
        let m = load(name);
        let mut d = Data::new(&m);
        let qd: Vec<f64> = q.iter().map(|v| v * 0.5).collect();
        let qdd: Vec<f64> = q.iter().map(|v| v * -2.0).collect();
        c.bench_function(&format!("rnea/{name}"), |b| {
            b.iter(|| {
                model::rnea(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd));
            })
        });
        c.bench_function(&format!("crba/{name}"), |b| {
            b.iter(|| {
                model::crba(&m, &mut d, black_box(&q));
            })
        });
    }
}

fn control_period(c: &mut Criterion) {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let mut ctrl = SinusoidTorque::demo(2);
        let mut tau = [0.0; 2];
        c.bench_function(&format!("control_period/{}", kind.as_str()), |b| {
            b.iter(|| {
                use adpsim::control::Controller;
                ctrl.compute(plant.observation(), &mut tau);
                plant.step(black_box(&tau)).unwrap();
            })
        });
    }
}

/// One control period (plant step plus a small open-loop torque) for arms
/// of n = 2, 3 and 7 joints, gravity on, no surface: how the plants' cost
/// grows with the arm (Pinocchio-style O(n) RNEA, O(n²) CRBA on the
/// analytic plant; Rapier's multibody). The arm swings freely under
/// gravity and the torque; with no damping its energy, and so its speed,
/// stays bounded.
fn control_period_by_size(c: &mut Criterion) {
    let arms: [(&str, &[&str]); 3] = [
        ("n2", &["robot.gravity=[0.0, -9.81, 0.0]"]),
        (
            "n3",
            &[
                "robot.urdf=three_link_planar",
                "robot.gravity=[0.0, -9.81, 0.0]",
                "robot.q0=[0.3, 1.2, -0.5]",
                "robot.qd0=[0.0, 0.0, 0.0]",
            ],
        ),
        (
            "n7",
            &[
                "robot.urdf=arm7",
                "robot.tip=tool",
                "robot.q0=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]",
                "robot.qd0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                // As measured before per-joint bounds: one bound for all.
                "robot.torque_limit=87.0",
            ],
        ),
    ];
    for (label, sets) in arms {
        let mut all: Vec<String> = sets.iter().map(|v| v.to_string()).collect();
        all.push("surface.enabled=false".into());
        let s = Scenario::from_toml_str("", &all).unwrap();
        let model = adpsim::setup::load_model(&s).unwrap();
        let n = model.dof();
        for kind in [PlantKind::Analytic, PlantKind::Rapier] {
            let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
            let mut ctrl = SinusoidTorque::demo(n);
            let mut tau = vec![0.0; n];
            c.bench_function(
                &format!("control_period_by_size/{label}/{}", kind.as_str()),
                |b| {
                    b.iter(|| {
                        use adpsim::control::Controller;
                        // A free swing left for thousands of seconds drifts
                        // off (the seven-joint one diverged at 1616 s): start
                        // it again every 100 s, once in 1e5 periods.
                        if plant.observation().t > 100.0 {
                            plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
                        }
                        ctrl.compute(plant.observation(), &mut tau);
                        plant.step(black_box(&tau)).unwrap();
                    })
                },
            );
        }
    }
}

/// The paper's controller alone (modifier → CLIK → critic, weight update
/// included) on a fixed observation in contact.
fn controller(c: &mut Criterion) {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let mut built =
        adpsim::setup::build_controller(&s, &model, adpsim::setup::Purpose::Task { k }).unwrap();
    let ctrl = built.as_controller();
    let mut obs = adpsim::plant::Observation::zeros(2);
    obs.q = vec![0.3, 1.9];
    obs.qd = vec![0.05, -0.1];
    obs.force.x = 0.01;
    obs.contact = true;
    let mut tau = [0.0; 2];
    c.bench_function("controller/adp_stack", |b| {
        b.iter(|| {
            obs.t += 1e-3;
            ctrl.compute(black_box(&obs), &mut tau);
        })
    });
}

/// A shipped scenario file, `scenarios/NAME.toml`.
fn shipped(name: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    let mut s = Scenario::load(Some(&path), &[]).unwrap();
    s.output.plots = false;
    s
}

/// The 7-joint scheme's controller alone (modifier → 6-row CLIK with its
/// null space → critic with gravity fed forward) on a fixed observation in
/// contact: the arm at its start pose, moving a little.
fn controller_arm7(c: &mut Criterion) {
    let s = shipped("arm7_table");
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let mut built =
        adpsim::setup::build_controller(&s, &model, adpsim::setup::Purpose::Task { k }).unwrap();
    let ctrl = built.as_controller();
    let mut obs = adpsim::plant::Observation::zeros(7);
    obs.q = s.robot.q0.clone().unwrap();
    obs.qd = vec![0.01, -0.02, 0.01, 0.02, -0.01, 0.01, 0.0];
    obs.force = nalgebra::Vector3::from(s.surface.normal) * 0.01;
    obs.contact = true;
    let mut tau = [0.0; 7];
    c.bench_function("controller/arm7_stack", |b| {
        b.iter(|| {
            obs.t += 1e-3;
            ctrl.compute(black_box(&obs), &mut tau);
        })
    });
}

/// One whole 20 s run of a scenario on each plant.
fn run_20s(c: &mut Criterion, group: &str, s: &Scenario) {
    let model = adpsim::setup::load_model(s).unwrap();
    let k = adpsim::setup::optimal_gain(s).unwrap();
    let mut g = c.benchmark_group(group);
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        g.bench_function(kind.as_str(), |b| {
            b.iter_batched(
                || (),
                |_| {
                    let run = task::run_task(
                        s,
                        kind,
                        &model,
                        k,
                        None,
                        &adpsim::sim::CancelToken::new(),
                        None,
                    )
                    .unwrap();
                    assert!(run.summary.completed);
                    black_box(run.summary.steady_penetration_m)
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// The 20 s run of the 7-joint arm pressing the table and wiping.
fn arm7_scenario(c: &mut Criterion) {
    run_20s(c, "scenario_20s_arm7_table", &shipped("arm7_table"));
}

fn paper_scenario(c: &mut Criterion) {
    let mut s = Scenario::default();
    s.output.plots = false;
    run_20s(c, "scenario_20s", &s);
}

criterion_group!(
    benches,
    dynamics,
    control_period,
    control_period_by_size,
    controller,
    controller_arm7,
    paper_scenario,
    arm7_scenario
);
criterion_main!(benches);
