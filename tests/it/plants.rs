//! The same cases on both plants, through the `Plant` trait and the runner.

use crate::common;

use adpsim::control::clik::inverse_kinematics;
use adpsim::control::{JointPd, SinusoidTorque};
use adpsim::model::{self, Data};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::{self, RunOptions};

const KINDS: [PlantKind; 2] = [PlantKind::Analytic, PlantKind::Rapier];

fn scenario(sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_toml_str("", &sets).unwrap()
}

#[test]
fn zero_torque_conserves_kinetic_energy_on_both_plants() {
    let s = scenario(&["surface.enabled=false", "robot.qd0=[1.0, -1.5]"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let mut d = Data::new(&model);
    for kind in KINDS {
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let o = plant.observation();
        let e0 = model::kinetic_energy(&model, &mut d, &o.q, &o.qd);
        let mut worst = 0.0f64;
        for _ in 0..5000 {
            plant.step(&[0.0, 0.0]).unwrap();
            let o = plant.observation();
            let e = model::kinetic_energy(&model, &mut d, &o.q, &o.qd);
            worst = worst.max((e - e0).abs() / e0);
        }
        eprintln!(
            "{}: kinetic energy drift over 5 s: {:.2e} %",
            kind.as_str(),
            worst * 100.0
        );
        assert!(worst < 0.005, "{}: drift {worst}", kind.as_str());
    }
}

/// Rapier's integration step `h = control period / (substeps · solver
/// iterations)`, s: its joint-angle error is first order in it
/// (`tests/it/rapier_plant.rs` measures the order).
fn rapier_step(s: &Scenario) -> f64 {
    s.timing.control_period
        / (s.rapier.substeps * s.rapier.iterations(s.timing.control_period)) as f64
}

/// The open-loop agreement bound per second of Rapier's step, rad/s: the
/// first-order error constant of these 2 s and 0.3 s motions (measured
/// 2.24 rad/s for the torque profile and 2.15 rad/s in free fall, the same
/// at h = 0.5 and 0.25 ms), with 10 % to spare. At the default h = 0.5 ms
/// it allows 1.25e−3 rad.
const OPEN_LOOP_PER_STEP: f64 = 2.5;

#[test]
fn open_loop_profile_agrees_between_plants_at_every_step() {
    let s = scenario(&["surface.enabled=false", "timing.duration=2"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let opts = RunOptions {
        duration: 2.0,
        ..RunOptions::default()
    };
    let mut runs = Vec::new();
    for kind in KINDS {
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let mut c = SinusoidTorque {
            terms: s.open_loop.terms.clone(),
        };
        let r = sim::run(plant.as_mut(), &mut c, &opts);
        assert!(r.completed);
        assert_eq!(r.steps, common::steps(2.0) as u64);
        runs.push(r);
    }
    let (max, rms) = adpsim::analysis::joint_difference(&runs[0], &runs[1], 2).unwrap();
    eprintln!("open loop 2 s: max |Δq| = {max:.3e} rad, RMS {rms:.3e} rad");
    let bound = OPEN_LOOP_PER_STEP * rapier_step(&s);
    assert!(max < bound, "{max} ≥ {bound}");
    // The arm moved: the test is not trivially satisfied by a still arm.
    let q0 = runs[0].record.column("q0").unwrap();
    assert!(q0.iter().fold(0.0f64, |a, v| a.max((v - q0[0]).abs())) > 0.3);
}

#[test]
fn a_huge_command_moves_the_arm_exactly_as_the_bound_does() {
    let s = scenario(&["surface.enabled=false"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    for kind in KINDS {
        let mut a = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let mut b = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        for k in 0..500 {
            let sign = if (k / 100) % 2 == 0 { 1.0 } else { -1.0 };
            a.step(&[100.0 * sign, -100.0 * sign]).unwrap();
            b.step(&[6.0 * sign, -6.0 * sign]).unwrap();
            assert_eq!(a.applied_torque(), [6.0 * sign, -6.0 * sign]);
        }
        assert_eq!(a.observation(), b.observation(), "{}", kind.as_str());
    }
}

/// PD holding the end effector at `(x, 0.5)`; returns the final observation.
fn hold(kind: PlantKind, sets: &[&str], x: f64, seconds: f64) -> adpsim::plant::Observation {
    hold_at(kind, sets, [x, 0.5], seconds)
}

/// PD holding the end effector at `p`; returns the final observation.
fn hold_at(
    kind: PlantKind,
    sets: &[&str],
    p: [f64; 2],
    seconds: f64,
) -> adpsim::plant::Observation {
    let mut all = vec!["timing.max_joint_speed=1000"];
    all.extend_from_slice(sets);
    let s = scenario(&all);
    let model = adpsim::setup::load_model(&s).unwrap();
    let q_ref = inverse_kinematics(&model, p, s.robot.q0.as_deref().unwrap()).unwrap();
    let mut sets_q0: Vec<String> = all.iter().map(|v| v.to_string()).collect();
    sets_q0.push(format!("robot.q0=[{}, {}]", q_ref[0], q_ref[1]));
    let s = Scenario::from_toml_str("", &sets_q0).unwrap();
    let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
    let mut pd = JointPd::hold(vec![400.0, 400.0], vec![20.0, 20.0], q_ref);
    let r = sim::run(
        plant.as_mut(),
        &mut pd,
        &RunOptions {
            duration: seconds,
            ..RunOptions::default()
        },
    );
    assert!(r.completed, "{:?}", r.stop_reason);
    plant.observation().clone()
}

#[test]
fn holding_inside_the_surface_reads_the_spring_force() {
    let x0 = 0.0367;
    for kind in KINDS {
        for stiffness in [1.0, 200.0] {
            let o = hold(
                kind,
                &[&format!("surface.stiffness={stiffness}")],
                x0 - 0.01,
                2.0,
            );
            let depth = x0 - o.ee_position.x;
            assert!(
                o.contact && depth > 0.005,
                "{}: depth {depth}",
                kind.as_str()
            );
            let ratio = o.force.x / (stiffness * depth);
            eprintln!(
                "{} G_E = {stiffness}: depth {depth:.5} m, F/(G_E d) = {ratio:.6}",
                kind.as_str()
            );
            match kind {
                // The analytic plant evaluates law (48) itself: exact up to the residual velocity term.
                PlantKind::Analytic => assert!((ratio - 1.0).abs() < 1e-6, "{ratio}"),
                PlantKind::Rapier => assert!((ratio - 1.0).abs() < 0.02, "{ratio}"),
            }
        }
    }
}

/// A face turned 30° about z, through `(x0, 0.5, 0)`: held 10 mm inside it
/// along its normal, both plants sense `G_E d n`, the force along the
/// normal (law (48) along `n`, the Rapier plate turned and sliding on it).
#[test]
fn a_turned_surface_pushes_along_its_normal() {
    let (x0, g) = (0.0367, 200.0);
    let th = 30f64.to_radians();
    let n = nalgebra::Vector3::new(th.cos(), th.sin(), 0.0);
    let sets = [
        format!("surface.stiffness={g}"),
        format!("surface.normal=[{}, {}, 0.0]", n.x, n.y),
        format!("surface.point=[{x0}, 0.5, 0.0]"),
        "controller.target=\"hold\"".to_string(),
    ];
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let inside = nalgebra::Vector3::new(x0, 0.5, 0.0) - n * 0.01;
    let mut held = Vec::new();
    for kind in KINDS {
        let o = hold_at(kind, &sets, [inside.x, inside.y], 2.0);
        held.push(o.ee_position);
        let depth = (nalgebra::Vector3::new(x0, 0.5, 0.0) - o.ee_position).dot(&n);
        assert!(
            o.contact && depth > 0.005,
            "{}: depth {depth}",
            kind.as_str()
        );
        let want = n * (g * depth);
        let err = (o.force - want).norm() / want.norm();
        eprintln!(
            "{}: depth {depth:.5} m, F = {:?}, |F − G_E d n| / |G_E d| = {err:.2e}",
            kind.as_str(),
            o.force.as_slice()
        );
        // As the wall's: exact on the analytic plant, 2 % on Rapier.
        let tol = match kind {
            PlantKind::Analytic => 1e-6,
            PlantKind::Rapier => 0.02,
        };
        assert!(err < tol, "{}: {err:e}", kind.as_str());
        // The face's offset along the normal: fixed on the analytic plant;
        // on Rapier the plate, pushed in by the tip, has given way by d.
        let offset = nalgebra::Vector3::new(x0, 0.5, 0.0).dot(&n);
        let (face, tol) = match kind {
            PlantKind::Analytic => (offset, 1e-15),
            PlantKind::Rapier => (offset - depth, 0.02 * depth),
        };
        assert!(
            (o.surface_x - face).abs() < tol,
            "{}: face at {} along n, expected {face}",
            kind.as_str(),
            o.surface_x
        );
    }
    // The force acts on the arm along n: the PD yields to it the same way
    // on both plants (Rapier's contact pushes along the face's normal).
    let (give, apart) = ((held[0] - inside).norm(), (held[0] - held[1]).norm());
    eprintln!("the PD gives {give:.3e} m; the plants' tips {apart:.3e} m apart");
    assert!(give > 1e-4 && apart < 0.05 * give, "{give:e}, {apart:e}");
}

#[test]
fn pushing_in_at_constant_speed_shows_the_damping_term() {
    let (x0, g, c, v) = (0.0367, 50.0, 5.0, 0.02);
    for kind in KINDS {
        let s = scenario(&[
            &format!("surface.stiffness={g}"),
            &format!("surface.damping={c}"),
            "timing.max_joint_speed=1000",
        ]);
        let model = adpsim::setup::load_model(&s).unwrap();
        let start = x0 - 0.002;
        let q_start =
            inverse_kinematics(&model, [start, 0.5], s.robot.q0.as_deref().unwrap()).unwrap();
        let s = Scenario::from_toml_str(
            &s.to_toml(),
            &[format!("robot.q0=[{}, {}]", q_start[0], q_start[1])],
        )
        .unwrap();
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let m2 = model.clone();
        let mut data = Data::new(&m2);
        let mut guess = q_start.clone();
        // Joint reference tracking x(t) = start − v t, by IK, rate by the Jacobian.
        let mut pd = JointPd::new(
            vec![2000.0, 2000.0],
            vec![60.0, 60.0],
            Box::new(move |t, q, qd| {
                let x = start - v * t;
                let sol = inverse_kinematics(&m2, [x, 0.5], &guess).unwrap();
                guess.copy_from_slice(&sol);
                q.copy_from_slice(&sol);
                model::ee_jacobian(&m2, &mut data, &sol);
                let j = &data.jacobian;
                let det = j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)];
                qd[0] = (j[(1, 1)] * -v) / det;
                qd[1] = (-j[(1, 0)] * -v) / det;
            }),
        );
        let r = sim::run(
            plant.as_mut(),
            &mut pd,
            &RunOptions {
                duration: 0.5,
                ..RunOptions::default()
            },
        );
        assert!(r.completed);
        let o = plant.observation();
        let depth = x0 - o.ee_position.x;
        let extra = o.force.x - g * depth;
        let ratio = extra / (c * -o.ee_velocity.x);
        eprintln!(
            "{}: depth {depth:.5} m, speed {:.5} m/s, (F − G_E d)/(C_E v) = {ratio:.4}",
            kind.as_str(),
            -o.ee_velocity.x
        );
        assert!((-o.ee_velocity.x - v).abs() < 0.1 * v, "not moving at v");
        assert!((ratio - 1.0).abs() < 0.1, "{}: {ratio}", kind.as_str());
    }
}

#[test]
fn a_run_past_the_speed_bound_stops_with_its_rows_kept() {
    // Full torque open loop spins the free arm up past a 5 rad/s bound.
    let s = scenario(&[
        "controller.kind=\"open_loop\"",
        "open_loop.terms=[{joint = 0, amplitude = 6.0, frequency = 0.0, phase = 1.5707963267948966}]",
        "timing.max_joint_speed=5",
        "timing.duration=5",
        "surface.enabled=false",
    ]);
    let model = adpsim::setup::load_model(&s).unwrap();
    for kind in KINDS {
        let run = adpsim::experiment::run_task(
            &s,
            kind,
            &model,
            [-0.4, 0.7],
            None,
            &adpsim::sim::CancelToken::new(),
            None,
        )
        .unwrap();
        let sm = &run.summary;
        assert!(!sm.completed, "{}: expected a stop", kind.as_str());
        let reason = sm.stop_reason.clone().unwrap();
        assert!(reason.contains("qd") && reason.contains("t = "), "{reason}");
        assert!(sm.steps > 100 && sm.steps < 5000);
        assert_eq!(
            run.result.record.rows() as u64,
            sm.steps,
            "every step taken is recorded"
        );
        eprintln!("{}: {reason}", kind.as_str());
    }
}

struct NanAfter(f64);
impl adpsim::control::Controller for NanAfter {
    fn name(&self) -> &str {
        "nan"
    }
    fn compute(&mut self, obs: &adpsim::plant::Observation, tau: &mut [f64]) {
        let v = if obs.t >= self.0 { f64::NAN } else { 0.1 };
        tau.fill(v);
    }
}

#[test]
fn a_non_finite_command_stops_the_run() {
    let s = scenario(&["surface.enabled=false"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    for kind in KINDS {
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let r = sim::run(plant.as_mut(), &mut NanAfter(0.25), &RunOptions::default());
        assert!(!r.completed);
        assert_eq!(r.steps, common::steps(0.25) as u64);
        assert_eq!(r.record.rows(), common::steps(0.25));
        assert!(r
            .stop_reason
            .unwrap()
            .contains("tau_cmd0 is not finite at t = 0.2500"));
    }
}

/// A working plant whose step fails after `after` steps, as a diverging
/// integrator's does.
struct FailsAfter {
    inner: Box<dyn adpsim::plant::Plant>,
    after: u64,
    taken: u64,
}
impl adpsim::plant::Plant for FailsAfter {
    fn name(&self) -> &'static str {
        "fails"
    }
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn control_period(&self) -> f64 {
        self.inner.control_period()
    }
    fn observation(&self) -> &adpsim::plant::Observation {
        self.inner.observation()
    }
    fn applied_torque(&self) -> &[f64] {
        self.inner.applied_torque()
    }
    fn step(&mut self, tau: &[f64]) -> Result<(), adpsim::plant::PlantError> {
        if self.taken == self.after {
            return Err(adpsim::plant::PlantError::Diverged {
                signal: "the test's plant failed".into(),
                t: self.observation().t,
            });
        }
        self.taken += 1;
        self.inner.step(tau)
    }
}

/// The period whose step failed is kept as the record's last row: its
/// observation and command as they were, its applied torque NaN (none was
/// applied), every row before it whole.
#[test]
fn a_failed_plant_step_keeps_its_row_with_no_applied_torque() {
    let s = scenario(&["surface.enabled=false"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let mut plant = FailsAfter {
        inner: adpsim::setup::build_plant(&s, PlantKind::Analytic, &model).unwrap(),
        after: 10,
        taken: 0,
    };
    let r = sim::run(&mut plant, &mut NanAfter(1.0), &RunOptions::default());
    assert!(!r.completed);
    assert_eq!(r.steps, 10);
    assert_eq!(r.record.rows(), 11);
    assert!(r
        .stop_reason
        .unwrap()
        .contains("the test's plant failed at t = "));
    let rec = &r.record;
    for j in 0..2 {
        let (cmd, tau) = (
            rec.column(&format!("tau_cmd{j}")).unwrap(),
            rec.column(&format!("tau{j}")).unwrap(),
        );
        assert!(cmd.iter().all(|&v| v == 0.1), "{cmd:?}");
        assert!(tau[..10].iter().all(|&v| v == 0.1), "{tau:?}");
        assert!(tau[10].is_nan(), "{tau:?}");
    }
    let t = rec.column("t").unwrap();
    assert_eq!(t[10], plant.inner.observation().t);
    let (q, qd) = (rec.column("q0").unwrap(), rec.column("qd0").unwrap());
    assert_eq!(q[10], plant.inner.observation().q[0]);
    assert_eq!(qd[10], plant.inner.observation().qd[0]);
}

/// Counts what reaches a sink: the chunks' row counts.
#[derive(Default)]
struct Chunks {
    width: usize,
    rows: Vec<usize>,
}
impl adpsim::sim::RowSink for Chunks {
    fn header(&mut self, columns: &[adpsim::control::Signal]) {
        self.width = columns.len();
    }
    fn rows(&mut self, rows: &[f64]) {
        assert_eq!(rows.len() % self.width, 0);
        self.rows.push(rows.len() / self.width);
    }
}

/// The runner hands its rows to a sink in chunks of `SINK_CHUNK_ROWS` and
/// the rest at the end, and without `keep_record` holds none itself: what
/// keeps a long run's memory bounded.
#[test]
fn rows_reach_the_sink_in_whole_chunks_and_the_rest_at_the_end() {
    use adpsim::sim::SINK_CHUNK_ROWS;
    let s = scenario(&["surface.enabled=false"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let steps = common::steps(2.0);
    assert!(steps > 3 * SINK_CHUNK_ROWS);
    let mut plant = adpsim::setup::build_plant(&s, PlantKind::Analytic, &model).unwrap();
    let mut sink = Chunks::default();
    let opts = RunOptions {
        keep_record: false,
        ..RunOptions::default()
    };
    let r = sim::run_with_sink(plant.as_mut(), &mut NanAfter(10.0), &opts, Some(&mut sink));
    assert!(r.completed);
    assert_eq!(r.record.rows(), 0);
    let full = steps / SINK_CHUNK_ROWS;
    let mut expected = vec![SINK_CHUNK_ROWS; full];
    expected.push(steps - full * SINK_CHUNK_ROWS);
    assert_eq!(sink.rows, expected);
}
#[test]
fn plant_configs_read_as_sections_with_defaults_and_refuse_unknown_keys() {
    use adpsim::plant::{AnalyticConfig, Integrator, RapierConfig};
    let a: AnalyticConfig = toml::from_str("integrator = \"rk4\"").unwrap();
    assert_eq!(
        a,
        AnalyticConfig {
            integrator: Integrator::Rk4,
            ..AnalyticConfig::default()
        }
    );
    let r: RapierConfig = toml::from_str("plate_mass = 0.01").unwrap();
    assert_eq!(
        r,
        RapierConfig {
            plate_mass: 0.01,
            ..RapierConfig::default()
        }
    );
    assert!(toml::from_str::<RapierConfig>("plate_mas = 0.01").is_err());
    assert!(toml::from_str::<AnalyticConfig>("substep = 2").is_err());
    let back: RapierConfig = toml::from_str(&toml::to_string(&r).unwrap()).unwrap();
    assert_eq!(back, r);
    assert!(AnalyticConfig::default().validate().is_ok());
    assert!(RapierConfig::default().validate().is_ok());
}

#[test]
fn out_of_range_plant_settings_are_refused_with_their_key() {
    use adpsim::plant::{
        AnalyticConfig, AnalyticPlant, PlantConfig, PlantError, RapierConfig, RapierPlant,
    };
    let s = scenario(&["surface.enabled=false"]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let cfg = PlantConfig {
        control_period: 1e-3,
        torque_limit: model.effort_limits(),
        surface: None,
        q0: s.robot.q0.clone().unwrap(),
        qd0: vec![0.0; 2],
        joint_friction: Vec::new(),
        link_collisions: false,
    };
    let key = |e: PlantError| match e {
        PlantError::Setting(e) => e.key,
        other => panic!("expected a setting error, got {other}"),
    };
    for (substeps, bad) in [(0, true), (1, false), (10_000, false), (10_001, true)] {
        let acfg = AnalyticConfig {
            substeps: Some(substeps),
            ..AnalyticConfig::default()
        };
        assert_eq!(acfg.validate().is_err(), bad, "substeps {substeps}");
        if bad {
            assert_eq!(acfg.validate().unwrap_err().key, "substeps");
            let e = AnalyticPlant::new(model.clone(), cfg.clone(), acfg).err();
            assert_eq!(key(e.unwrap()), "analytic.substeps");
        }
    }
    let d = RapierConfig::default();
    for (rcfg, want) in [
        (RapierConfig { substeps: 0, ..d }, "substeps"),
        (
            RapierConfig {
                substeps: 10_001,
                ..d
            },
            "substeps",
        ),
        (
            RapierConfig {
                solver_iterations: Some(0),
                ..d
            },
            "solver_iterations",
        ),
        (
            RapierConfig {
                solver_iterations: Some(1_001),
                ..d
            },
            "solver_iterations",
        ),
        (
            RapierConfig {
                plate_mass: 0.0,
                ..d
            },
            "plate_mass",
        ),
        (
            RapierConfig {
                plate_mass: f64::NAN,
                ..d
            },
            "plate_mass",
        ),
        (
            RapierConfig {
                contact_frequency: -1.0,
                ..d
            },
            "contact_frequency",
        ),
        (
            RapierConfig {
                contact_frequency: f64::INFINITY,
                ..d
            },
            "contact_frequency",
        ),
    ] {
        assert_eq!(rcfg.validate().unwrap_err().key, want);
        let e = RapierPlant::new(model.clone(), cfg.clone(), rcfg).err();
        assert_eq!(key(e.unwrap()), format!("rapier.{want}"));
    }
    let edge = RapierConfig {
        substeps: 10_000,
        solver_iterations: Some(1_000),
        ..d
    };
    assert!(edge.validate().is_ok());
    // The plant's own settings, as the library takes them (a scenario
    // checks them before): a control period that is not positive and
    // finite, the surface's law.
    // Both plants refuse `bad`, naming `want`.
    let refused = |bad: PlantConfig, want: &str| {
        for e in [
            AnalyticPlant::new(model.clone(), bad.clone(), AnalyticConfig::default()).err(),
            RapierPlant::new(model.clone(), bad.clone(), d).err(),
        ] {
            assert!(
                matches!(&e, Some(PlantError::BadConfig { key, .. }) if *key == want),
                "{want}: {e:?}"
            );
        }
    };
    for period in [0.0, -1e-3, f64::INFINITY, f64::NAN] {
        let bad = PlantConfig {
            control_period: period,
            ..cfg.clone()
        };
        refused(bad, "control_period");
    }
    for limit in [
        vec![0.0, 6.0],
        vec![f64::NAN, 6.0],
        vec![-6.0, 6.0],
        vec![6.0],
    ] {
        let bad = PlantConfig {
            torque_limit: limit,
            ..cfg.clone()
        };
        refused(bad, "torque_limit");
    }
    for (friction, ok) in [
        (vec![0.1, 0.0], true),
        (vec![-0.1, 0.0], false),
        (vec![f64::NAN, 0.0], false),
        (vec![0.1], false),
    ] {
        let c = PlantConfig {
            joint_friction: friction.clone(),
            ..cfg.clone()
        };
        let e = AnalyticPlant::new(model.clone(), c, AnalyticConfig::default()).err();
        if ok {
            assert!(e.is_none(), "{friction:?}: {e:?}");
        } else {
            assert!(
                matches!(
                    e,
                    Some(PlantError::BadConfig {
                        key: "joint_friction",
                        ..
                    })
                ),
                "{friction:?}: {e:?}"
            );
        }
    }
    let mut turned = adpsim::plant::Surface::wall(0.0367, 1.0, 0.1);
    turned.normal = [0.0, 2.0, 0.0];
    let bad = PlantConfig {
        surface: Some(turned),
        ..cfg.clone()
    };
    let e = AnalyticPlant::new(model.clone(), bad, AnalyticConfig::default()).err();
    assert_eq!(key(e.unwrap()), "surface.normal");
}

#[test]
fn gravity_in_the_arms_plane_acts_on_both_plants_as_the_model_says() {
    // Gravity along −y, the arm stretched along +x: G(q) = g (m1 l1/2 +
    // m2 (l1 + l2/2)), g m2 l2/2 = 49.05, 12.2625 N·m (Table 1: 5 kg, 0.5 m).
    let s = scenario(&[
        "surface.enabled=false",
        "robot.gravity=[0.0, -9.81, 0.0]",
        "robot.q0=[0.0, 0.0]",
    ]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let mut d = Data::new(&model);
    let g = model::gravity_torques(&model, &mut d, &[0.0, 0.0]).clone();
    assert!(
        (g[0] - 49.05).abs() < 1e-12 && (g[1] - 12.2625).abs() < 1e-12,
        "{g}"
    );
    // The default gravity is along −z: nothing for the planar arm.
    let flat = adpsim::setup::load_model(&scenario(&[])).unwrap();
    let g0 = model::gravity_torques(&flat, &mut d, &[0.3, 1.0]).clone();
    assert!(g0.norm() < 1e-12, "{g0}");
    // Free fall from rest for 0.3 s: both plants swing the same way, within
    // the open-loop agreement bound.
    let opts = RunOptions {
        duration: 0.3,
        ..RunOptions::default()
    };
    let mut runs = Vec::new();
    for kind in KINDS {
        let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
        let mut c = SinusoidTorque { terms: Vec::new() };
        let r = sim::run(plant.as_mut(), &mut c, &opts);
        assert!(r.completed);
        let q0 = r.record.column("q0").unwrap();
        // Falling towards −y: q0 decreases, as ½ θ̈ t² with θ̈ = −(M⁻¹ G)_0 at rest.
        assert!(*q0.last().unwrap() < -0.05, "{}: {q0:?}", kind.as_str());
        runs.push(r);
    }
    let (max, _) = adpsim::analysis::joint_difference(&runs[0], &runs[1], 2).unwrap();
    let bound = OPEN_LOOP_PER_STEP * rapier_step(&s);
    assert!(
        max < bound,
        "plants differ by {max} rad in free fall (≥ {bound})"
    );
}

/// Regression: a run without a surface printed "law predicts 0.01075 m"
/// and wrote `predicted_penetration_m`: with no surface there is nothing
/// to predict, so the metric is absent.
#[test]
fn regression_no_surface_no_predicted_penetration() {
    for (surface, predicted) in [(false, false), (true, true)] {
        let s = scenario(&[&format!("surface.enabled={surface}"), "timing.duration=0.1"]);
        let m = adpsim::setup::load_model(&s).unwrap();
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        let cancel = adpsim::sim::CancelToken::new();
        let run = adpsim::experiment::run_task(&s, PlantKind::Analytic, &m, k, None, &cancel, None)
            .unwrap();
        assert_eq!(
            run.summary.predicted_penetration_m.is_some(),
            predicted,
            "surface {surface}"
        );
    }
}

/// One shipped arm falling freely under gravity from rest at `q0`, zero
/// torque, no damping, no surface, for 0.3 s: joint angles every step and the
/// total energy `T + V`.
fn free_fall(kind: PlantKind, sets: &[&str], substeps: usize) -> (Vec<Vec<f64>>, Vec<f64>, f64) {
    let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    all.extend([
        "surface.enabled=false".to_string(),
        format!("rapier.substeps={substeps}"),
        "rapier.solver_iterations=1".to_string(),
        "analytic.integrator=\"rk4\"".to_string(),
    ]);
    let s = Scenario::from_toml_str("", &all).unwrap();
    let model = adpsim::setup::load_model(&s).unwrap();
    let mut d = Data::new(&model);
    let mut plant = adpsim::setup::build_plant(&s, kind, &model).unwrap();
    let n = model.dof();
    let (mut q, mut e, mut t_max) = (Vec::new(), Vec::new(), 0.0f64);
    for _ in 0..300 {
        plant.step(&vec![0.0; n]).unwrap();
        let o = plant.observation();
        let t = model::kinetic_energy(&model, &mut d, &o.q, &o.qd);
        t_max = t_max.max(t);
        e.push(t + model::potential_energy(&model, &mut d, &o.q));
        q.push(o.q.clone());
    }
    (q, e, t_max)
}

/// Every shipped arm with gravity acting on it (in the plane of the planar
/// arms, along −z for arm7): with zero torque and no damping the analytic
/// plant (RK4, 1 ms: local error O(dt⁵)) keeps `T + V` to 1e−6 of the
/// kinetic energy the fall reaches; Rapier's semi-implicit Euler keeps it
/// to first order in its step (halving the step halves the drift), and its
/// joint angles converge on the analytic plant's at first order too, which
/// a wrong gravity, inertia or joint frame would not do.
#[test]
fn shipped_arms_under_gravity_keep_their_energy_and_the_plants_converge() {
    let arms: [&[&str]; 3] = [
        &[
            "robot.gravity=[0.0, -9.81, 0.0]",
            "robot.q0=[0.3, 1.2]",
            "robot.qd0=[0.0, 0.0]",
        ],
        &[
            "robot.urdf=three_link_planar",
            "robot.gravity=[0.0, -9.81, 0.0]",
            "robot.q0=[0.3, 1.2, -0.5]",
            "robot.qd0=[0.0, 0.0, 0.0]",
        ],
        &[
            "robot.urdf=arm7",
            "robot.tip=tool",
            "robot.q0=[0.0, -0.4, 0.2, -2.0, 0.1, 1.6, 0.7]",
            "robot.qd0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        ],
    ];
    for sets in arms {
        let name = sets[0];
        let (qa, ea, t_max) = free_fall(PlantKind::Analytic, sets, 1);
        assert!(t_max > 0.1, "{name}: the arm fell (T reached {t_max} J)");
        let drift = |e: &[f64]| e.iter().map(|v| (v - e[0]).abs()).fold(0.0f64, f64::max);
        let da = drift(&ea);
        assert!(
            da < 1e-6 * t_max,
            "{name}: analytic drift {da} J of {t_max} J"
        );
        let mut last = None;
        for sub in [4, 8, 16] {
            let (qr, er, _) = free_fall(PlantKind::Rapier, sets, sub);
            let dq = qr
                .iter()
                .zip(&qa)
                .flat_map(|(r, a)| r.iter().zip(a).map(|(x, y)| (x - y).abs()))
                .fold(0.0f64, f64::max);
            let de = drift(&er);
            eprintln!("{name}: {sub} substeps: max |Δq| {dq:.3e} rad, energy drift {de:.3e} J of T {t_max:.3} J");
            if let Some((dq0, de0)) = last {
                let (rq, re) = (dq / dq0, de / de0);
                assert!((0.35..0.65).contains(&rq), "{name}: |Δq| ratio {rq}");
                assert!((0.35..0.65).contains(&re), "{name}: drift ratio {re}");
            }
            last = Some((dq, de));
        }
    }
}

/// `controller.target = "hold"`: the inner loop alone on `robot.q0`. With
/// gravity acting, computed torque (`M v + C q̇ + G` of the exact model)
/// cancels gravity at the pose exactly, so the arm stays put to round-off
/// on both plants. The ADP critic with `G(q)` fed forward does the same on
/// the analytic plant (at `s = 0` its torque is `tanh(0) = 0`; without the
/// feed-forward the arm would sag); on Rapier the round-off of the engine
/// (q̇ ~ 1e−19) seeds the critic, which then chatters at its bound
/// (docs/findings.md), so that case is not asserted here.
#[test]
fn holding_a_pose_against_gravity_stays_put_on_both_plants() {
    let cases: [(&str, &[&str], &[PlantKind]); 3] = [
        (
            "two_link adp",
            &[
                "robot.gravity=[0.0, -9.81, 0.0]",
                "robot.q0=[0.3, 1.2]",
                "robot.torque_limit=100.0",
                "controller.kind=\"adp\"",
            ],
            &[PlantKind::Analytic],
        ),
        (
            "two_link computed_torque",
            &[
                "robot.gravity=[0.0, -9.81, 0.0]",
                "robot.q0=[0.3, 1.2]",
                "robot.torque_limit=100.0",
                "controller.kind=\"computed_torque\"",
            ],
            &KINDS,
        ),
        (
            "arm7 computed_torque",
            &[
                "robot.urdf=arm7",
                "robot.tip=tool",
                "robot.q0=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]",
                "robot.qd0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
                "robot.torque_limit=87.0",
                "controller.kind=\"computed_torque\"",
            ],
            &KINDS,
        ),
    ];
    for (name, sets, kinds) in cases {
        let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        all.extend([
            "surface.enabled=false".to_string(),
            "controller.target=\"hold\"".to_string(),
            "timing.duration=1.0".to_string(),
        ]);
        let s = Scenario::from_toml_str("", &all).unwrap();
        let model = adpsim::setup::load_model(&s).unwrap();
        let cancel = adpsim::sim::CancelToken::new();
        for &kind in kinds {
            let run =
                adpsim::experiment::run_task(&s, kind, &model, [0.0, 0.0], None, &cancel, None)
                    .unwrap();
            let sum = &run.summary;
            assert!(
                sum.completed,
                "{name} on {}: {:?}",
                kind.as_str(),
                sum.stop_reason
            );
            assert!(
                sum.controller_blocks.starts_with("hold+"),
                "{}",
                sum.controller_blocks
            );
            let worst = sum
                .hold_error_max
                .as_ref()
                .unwrap()
                .iter()
                .fold(0.0f64, |a, b| a.max(*b));
            assert!(
                worst < 1e-9,
                "{name} on {}: the pose moved {worst} rad",
                kind.as_str()
            );
            // A held pose tracks no path x_d: cost (9) does not apply.
            assert_eq!(sum.cost_admittance, None, "{name}");
            // Gravity was there to fight: the held torque is not zero.
            let tau = sum.max_abs_torque.iter().fold(0.0f64, |a, b| a.max(*b));
            assert!(tau > 1.0, "{name} on {}: max torque {tau}", kind.as_str());
        }
    }
}

/// The predicted first contact is where the path reaches the face
/// (`ln(x0 / x_start) / U_d`, eq. (6)), and absent without a surface to
/// reach.
#[test]
fn first_contact_is_predicted_only_with_a_surface() {
    let onset = |enabled: bool| {
        let s = scenario(&[
            &format!("surface.enabled={enabled}"),
            "timing.duration=0.01",
        ]);
        let model = adpsim::setup::load_model(&s).unwrap();
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        let cancel = adpsim::sim::CancelToken::new();
        let run =
            adpsim::experiment::run_task(&s, PlantKind::Analytic, &model, k, None, &cancel, None)
                .unwrap();
        let expected = (s.surface.x0 / s.reference.x_start).ln() / s.reference.u_d;
        (run.summary.contact_onset_predicted_s, expected)
    };
    let (with, expected) = onset(true);
    assert_eq!(with, Some(expected));
    assert_eq!(onset(false).0, None);
}

/// A held pose's summary against the stored rows: arm7 holding its ready
/// pose while a wall at x = 0.08 m presses its lower links (as in the CLI's
/// link-contact test), so the hold errors are not zero; the ADP critic holds
/// it, so that its weights are logged. Each hold metric and
/// the link contact's onset and duration, computed here from the record;
/// and the path's metrics absent, since a hold follows none.
#[test]
fn a_held_poses_summary_equals_a_direct_computation_over_the_stored_rows() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_hold.toml");
    let sets: Vec<String> = [
        "timing.duration=0.05",
        "surface.enabled=true",
        "surface.x0=0.08",
        "surface.size=[3.0, 2.0]",
        "robot.link_collisions=true",
        "controller.kind=\"adp\"",
    ]
    .map(String::from)
    .to_vec();
    let s = Scenario::load(Some(std::path::Path::new(path)), &sets).unwrap();
    let model = adpsim::setup::load_model(&s).unwrap();
    let cancel = adpsim::sim::CancelToken::new();
    let run = adpsim::experiment::run_task(
        &s,
        PlantKind::Analytic,
        &model,
        [0.0, 0.0],
        None,
        &cancel,
        None,
    )
    .unwrap();
    let (rec, sum) = (&run.result.record, &run.summary);
    let t = rec.column("t").unwrap();
    let rows = t.len();
    assert_eq!(rows as u64, sum.steps);
    let (mut rms, mut max, mut last) = (vec![], vec![], vec![]);
    for j in 0..7 {
        let q = rec.column(&format!("q{j}")).unwrap();
        let qr = rec.column(&format!("q_r{j}")).unwrap();
        let e: Vec<f64> = q.iter().zip(&qr).map(|(a, b)| a - b).collect();
        let mut s2 = 0.0;
        for v in &e {
            s2 += v * v;
        }
        rms.push((s2 / rows as f64).sqrt());
        max.push(e.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        last.push(e[rows - 1]);
    }
    // The wall moves the arm: the metrics measure something.
    assert!(max.iter().any(|&m| m > 1e-6), "{max:?}");
    assert_eq!(sum.hold_error_rms.as_ref(), Some(&rms));
    assert_eq!(sum.hold_error_max.as_ref(), Some(&max));
    assert_eq!(sum.hold_error_final.as_ref(), Some(&last));
    let mask = rec.column("link_contact").unwrap();
    let touching: Vec<usize> = (0..rows).filter(|&i| mask[i] > 0.0).collect();
    assert!(!touching.is_empty());
    let lc = sum.link_contact.as_ref().unwrap();
    assert_eq!(lc.onset_s, Some(t[touching[0]]));
    let dt = s.timing.control_period;
    assert_eq!(lc.duration_s, touching.len() as f64 * dt);
    // The critic under the hold logs its weights: `t` and one per node.
    let log = &run.result.log;
    let nodes = model.dof() * 7;
    assert_eq!(log.names.len(), 1 + nodes, "{:?}", log.names);
    assert_eq!(log.names[0], "t");
    assert_eq!(log.names[nodes], format!("w{}", nodes - 1));
    assert!(log.rows() > 0);
    // No path: no cost (9), no predicted onset, no tracking.
    assert_eq!(sum.cost_admittance, None);
    assert_eq!(sum.contact_onset_predicted_s, None);
    assert_eq!(sum.tracking_rms_m, None);
}

/// The summary measures the sensed force along the surface's normal: a face
/// with normal +y, 10 mm into which the paper's arm holds its start pose,
/// peaks near `G_E · 10 mm` (less what the held pose yields), not at the
/// `F_x` of the paper's wall, which is 0 here.
#[test]
fn the_summary_takes_the_force_along_the_normal() {
    // The tip at the default start pose, which the hold keeps.
    let s = scenario(&[]);
    let model = adpsim::setup::load_model(&s).unwrap();
    let mut d = Data::new(&model);
    model::forward_kinematics(&model, &mut d, s.robot.q0.as_deref().unwrap());
    let tip = d.ee_position;
    let sets = [
        "controller.kind=\"computed_torque\"".to_string(),
        "controller.target=\"hold\"".to_string(),
        "surface.stiffness=100.0".to_string(),
        "surface.normal=[0.0, 1.0, 0.0]".to_string(),
        format!("surface.point=[{}, {}, 0.0]", tip.x, tip.y + 0.01),
        "timing.duration=0.5".to_string(),
    ];
    let s = Scenario::from_toml_str("", &sets).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    for kind in KINDS {
        let run = adpsim::experiment::run_task(
            &s,
            kind,
            &model,
            k,
            None,
            &adpsim::sim::CancelToken::new(),
            None,
        )
        .unwrap();
        let peak = run.summary.peak_force_n;
        eprintln!(
            "{}: peak force along n {peak:.4} N (G_E d = 1 N)",
            kind.as_str()
        );
        assert!(peak > 0.9 && peak < 1.1, "{}: {peak}", kind.as_str());
    }
}

/// Regression: Rapier's plate felt gravity, so a table (normal +z) sank by
/// its weight over the law's stiffness, `m g / G_E` (1 mm at the paper's
/// 1 N/m), and the tool touched it 54 ms late. The face must stay at rest
/// with nothing touching it, whichever way it looks.
#[test]
fn a_table_does_not_sag_under_the_plates_weight() {
    for (normal, point) in [
        ([0.0, 0.0, 1.0], [0.3, 0.0, -0.2]),
        ([1.0, 0.0, 0.0], [0.0367, 0.0, 0.0]),
    ] {
        let s = scenario(&[
            &format!("surface.normal={normal:?}"),
            &format!("surface.point={point:?}"),
            "controller.target=\"hold\"",
            "robot.gravity=[0.0, 0.0, -9.81]",
        ]);
        let model = adpsim::setup::load_model(&s).unwrap();
        let mut plant = adpsim::setup::build_plant(&s, PlantKind::Rapier, &model).unwrap();
        let rest = plant.observation().surface_x;
        for _ in 0..2000 {
            plant.step(&[0.0, 0.0]).unwrap();
        }
        let o = plant.observation();
        assert!(!o.contact);
        // Nothing acts along the normal: the face does not move at all.
        assert_eq!(o.surface_x, rest, "normal {normal:?}");
    }
}

/// Rapier's solver iterations, left out, keep the solver's substep
/// `control_period / (substeps · iterations)` within 0.5 ms (one at 1 ms
/// loses the surface's damping term: `tests/it/rapier_plant.rs`); given, they
/// are taken as they are.
#[test]
fn omitted_solver_iterations_keep_the_solver_substep_within_half_a_millisecond() {
    use adpsim::plant::RapierConfig;
    let auto = RapierConfig::default();
    assert_eq!(auto.solver_iterations, None);
    for (period, substeps, want) in [
        (0.5e-3, 1, 1),
        (1e-3, 1, 2),
        (1e-3, 2, 1),
        (0.7e-3, 1, 2),
        (0.25e-3, 1, 1),
        (10e-3, 1, 20),
        (10e-3, 4, 5),
    ] {
        let cfg = RapierConfig { substeps, ..auto };
        let got = cfg.iterations(period);
        assert_eq!(got, want, "{period} s, {substeps} substeps");
        let h = period / (substeps * got) as f64;
        assert!(h <= 0.5e-3 * (1.0 + 1e-9), "{h}");
    }
    let given = RapierConfig {
        solver_iterations: Some(3),
        ..auto
    };
    assert_eq!(given.iterations(1e-3), 3);
    // A run records what it took.
    let out = std::env::temp_dir().join(format!("adpsim-iterations-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .args([
            "run",
            "--set",
            "timing.duration=0.01",
            "--set",
            "timing.control_period=0.001",
        ])
        .args(["--set", "output.plots=false", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("provenance.json")).unwrap()).unwrap();
    assert_eq!(p["plant_settings"]["solver_iterations"], 2);
    let _ = std::fs::remove_dir_all(&out);
}
