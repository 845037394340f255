//! Sensor and actuator imperfections, the baselines, reproducibility of
//! noisy runs and Ctrl-C.

use crate::common;

use adpsim::experiment as task;
use adpsim::plant::PlantKind;
use adpsim::plant::{
    ActuatorConfig, AnalyticConfig, AnalyticPlant, Imperfect, Observation, Plant, SensorConfig,
};
use adpsim::scenario::{ControllerKind, Scenario};
use std::process::Command;
use std::sync::Arc;

/// Every knob of the wrapper in one value, for the tests below.
#[derive(Debug, Clone, Default)]
struct ImperfectConfig {
    force_noise_std: f64,
    force_bias: [f64; 3],
    force_filter_time_constant: f64,
    torque_delay_steps: usize,
    seed: u64,
}

fn wrap(
    plant: Box<dyn Plant + Send>,
    c: ImperfectConfig,
) -> Result<Imperfect, adpsim::plant::PlantError> {
    Imperfect::new(
        plant,
        SensorConfig {
            noise_std: c.force_noise_std,
            bias: c.force_bias,
            filter_time_constant: c.force_filter_time_constant,
            seed: c.seed,
        },
        &ActuatorConfig {
            delay_steps: c.torque_delay_steps,
            joint_friction: 0.0,
        },
    )
}

fn adpsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_adpsim"))
}

fn tmp(name: &str) -> common::OutDir {
    common::OutDir::new("realism", name)
}

/// A run folder's `summary.json`.
fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

fn model() -> Arc<adpsim::model::Model> {
    adpsim::setup::load_model(&Scenario::default()).unwrap()
}

/// The analytic arm at rest, pressed 10 mm into a stiff surface (so the
/// true force is a known constant `G_E · 0.01` while it holds still) or in
/// free space.
fn analytic(surface: bool) -> Box<dyn Plant + Send> {
    let m = model();
    let s = Scenario::default();
    let mut cfg = adpsim::setup::plant_config(&s, &m);
    if !surface {
        cfg.surface = None;
    }
    Box::new(AnalyticPlant::new(m, cfg, AnalyticConfig::default()).unwrap())
}

fn readings(p: &mut dyn Plant, steps: usize) -> Vec<[f64; 3]> {
    let zero = vec![0.0; p.dof()];
    (0..steps)
        .map(|_| {
            let f = p.observation().force;
            p.step(&zero).unwrap();
            [f.x, f.y, f.z]
        })
        .collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

#[test]
fn force_noise_has_its_std_bias_its_mean_and_the_filter_its_variance_ratio() {
    let (sigma, bias) = (0.01, [0.003, -0.002, 0.0]);
    let cfg = ImperfectConfig {
        force_noise_std: sigma,
        force_bias: bias,
        seed: 42,
        ..ImperfectConfig::default()
    };
    let mut p = wrap(analytic(false), cfg.clone()).unwrap();
    let r = readings(&mut p, 20_000);
    for a in 0..3 {
        let (m, s) = mean_std(&r.iter().map(|v| v[a]).collect::<Vec<_>>());
        // Mean within 4 standard errors, std within 3 %.
        assert!(
            (m - bias[a]).abs() < 4.0 * sigma / 20_000f64.sqrt(),
            "axis {a}: mean {m}"
        );
        assert!((s / sigma - 1.0).abs() < 0.03, "axis {a}: std {s}");
    }
    // Axes are independent: correlation of x and y noise is small.
    let (mx, sx) = mean_std(&r.iter().map(|v| v[0]).collect::<Vec<_>>());
    let (my, sy) = mean_std(&r.iter().map(|v| v[1]).collect::<Vec<_>>());
    let corr =
        r.iter().map(|v| (v[0] - mx) * (v[1] - my)).sum::<f64>() / (r.len() as f64 * sx * sy);
    assert!(corr.abs() < 0.05, "correlation {corr}");
    // Same seed: the same sequence; another seed: another one.
    let again = readings(&mut wrap(analytic(false), cfg.clone()).unwrap(), 100);
    assert_eq!(&again[..], &r[..100]);
    let other = readings(
        &mut wrap(
            analytic(false),
            ImperfectConfig {
                seed: 43,
                ..cfg.clone()
            },
        )
        .unwrap(),
        100,
    );
    assert_ne!(&other[..], &r[..100]);
    // A first-order filter y += α (u − y) on white noise leaves variance
    // α / (2 − α) of it; α = 1 − e^(−dt/τ).
    let tau = 0.01;
    let mut p = wrap(
        analytic(false),
        ImperfectConfig {
            force_filter_time_constant: tau,
            ..cfg
        },
    )
    .unwrap();
    let r = readings(&mut p, 40_000);
    let dt = Scenario::default().timing.control_period;
    let alpha: f64 = 1.0 - (-dt / tau).exp();
    let (_, s) = mean_std(&r[1000..].iter().map(|v| v[0]).collect::<Vec<_>>());
    let expect = sigma * (alpha / (2.0 - alpha)).sqrt();
    assert!(
        (s / expect - 1.0).abs() < 0.06,
        "filtered std {s}, expected {expect}"
    );
}

/// A plant whose sensed force steps from 0 to `F` at `t_step`: the input a
/// first-order filter is defined by.
struct ForceStep {
    obs: Observation,
    tau: Vec<f64>,
    t_step: f64,
    force: f64,
}

impl Plant for ForceStep {
    fn name(&self) -> &'static str {
        "force_step"
    }
    fn dof(&self) -> usize {
        2
    }
    fn control_period(&self) -> f64 {
        1e-3
    }
    fn observation(&self) -> &Observation {
        &self.obs
    }
    fn applied_torque(&self) -> &[f64] {
        &self.tau
    }
    fn step(&mut self, _tau: &[f64]) -> Result<(), adpsim::plant::PlantError> {
        self.obs.t += 1e-3;
        self.obs.force.x = if self.obs.t >= self.t_step - 1e-9 {
            self.force
        } else {
            0.0
        };
        Ok(())
    }
}

#[test]
fn the_force_filter_answers_a_step_as_a_first_order_lag() {
    // The defining facts of y' = (u − y)/τ: after a step of u, y reaches
    // 1 − e^(−1) = 63.2 % one τ later and 1 − e^(−3) = 95.0 % at 3τ. The
    // discrete filter with α = 1 − e^(−dt/τ) meets them exactly at the
    // sample times, (1 − α)^k = e^(−k dt/τ), counting the sample of the
    // step itself as its first update (the reading includes the current
    // sample): so 63.2 % at t_step + τ − dt. The only tolerance is round-off.
    let (tau, t_step, f) = (0.02, 0.1, 0.5);
    let inner = ForceStep {
        obs: Observation::zeros(2),
        tau: vec![0.0; 2],
        t_step,
        force: f,
    };
    let mut p = wrap(
        Box::new(inner),
        ImperfectConfig {
            force_filter_time_constant: tau,
            ..ImperfectConfig::default()
        },
    )
    .unwrap();
    let mut at = |t: f64| {
        while p.observation().t < t - 1e-9 {
            p.step(&[0.0, 0.0]).unwrap();
        }
        p.observation().force.x / f
    };
    assert_eq!(at(t_step - 1e-3), 0.0, "nothing before the step");
    let one = at(t_step + tau - 1e-3);
    assert!(
        (one - (1.0 - (-1.0f64).exp())).abs() < 1e-12,
        "{one} at t = τ"
    );
    let three = at(t_step + 3.0 * tau - 1e-3);
    assert!(
        (three - (1.0 - (-3.0f64).exp())).abs() < 1e-12,
        "{three} at t = 3τ"
    );
}

#[test]
fn torque_delay_applies_each_command_k_steps_late() {
    let k = 3;
    let mut p = wrap(
        analytic(false),
        ImperfectConfig {
            torque_delay_steps: k,
            ..ImperfectConfig::default()
        },
    )
    .unwrap();
    let cmds: Vec<Vec<f64>> = (0..20)
        .map(|i| vec![0.1 * i as f64, -0.05 * i as f64])
        .collect();
    for (i, c) in cmds.iter().enumerate() {
        p.step(c).unwrap();
        let expect = if i >= k {
            cmds[i - k].clone()
        } else {
            vec![0.0, 0.0]
        };
        assert_eq!(p.applied_torque(), &expect[..], "step {i}");
    }
}

#[test]
fn out_of_range_imperfections_are_refused() {
    for (cfg, key) in [
        (
            ImperfectConfig {
                force_noise_std: -1.0,
                ..ImperfectConfig::default()
            },
            "`sensor.noise_std`",
        ),
        (
            ImperfectConfig {
                force_bias: [f64::NAN, 0.0, 0.0],
                ..ImperfectConfig::default()
            },
            "`sensor.bias[0]`",
        ),
        (
            ImperfectConfig {
                force_filter_time_constant: f64::INFINITY,
                ..ImperfectConfig::default()
            },
            "`sensor.filter_time_constant`",
        ),
    ] {
        let e = wrap(analytic(false), cfg).err().expect("refused");
        assert!(e.to_string().contains(key), "{e}");
    }
}

/// Free swing from a start rate with joint friction, on both plants.
fn swing(kind: PlantKind, friction: f64) -> (Vec<f64>, f64) {
    let s = Scenario::from_toml_str(
        "",
        &[
            "surface.enabled=false".into(),
            "robot.qd0=[2.0, -3.0]".into(),
            format!("actuator.joint_friction={friction}"),
        ],
    )
    .unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    let mut p = adpsim::setup::build_plant(&s, kind, &m).unwrap();
    let zero = vec![0.0; 2];
    for _ in 0..2000 {
        p.step(&zero).unwrap();
    }
    let o: &Observation = p.observation();
    let ke: f64 = o.qd.iter().map(|v| v * v).sum();
    (o.q.clone(), ke)
}

#[test]
fn joint_friction_slows_both_plants_alike() {
    let (qa0, ka0) = swing(PlantKind::Analytic, 0.0);
    let (qa, ka) = swing(PlantKind::Analytic, 0.05);
    let (qr, kr) = swing(PlantKind::Rapier, 0.05);
    // Friction matters: the swing ends elsewhere, slower.
    let moved: f64 = qa0
        .iter()
        .zip(&qa)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.05, "friction changed q(2 s) by only {moved} rad");
    assert!(ka < 0.8 * ka0, "rates² {ka} with friction vs {ka0} without");
    // And the two plants agree on it (as they do without friction).
    let diff: f64 = qa
        .iter()
        .zip(&qr)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff < 5e-3, "analytic vs Rapier with friction: {diff} rad");
    assert!((ka - kr).abs() < 0.02 * ka, "{ka} vs {kr}");
}

#[test]
fn baselines_complete_and_settle_where_their_laws_say() {
    let m = model();
    for kind in [
        ControllerKind::ComputedTorque,
        ControllerKind::FixedAdmittance,
    ] {
        let mut s = Scenario::default();
        s.controller.kind = kind;
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        let run = task::run_task(
            &s,
            PlantKind::Analytic,
            &m,
            k,
            None,
            &adpsim::sim::CancelToken::new(),
            None,
        )
        .unwrap();
        let sm = &run.summary;
        assert!(sm.completed, "{kind:?}: {:?}", sm.stop_reason);
        assert_eq!(sm.controller, kind.as_str());
        let onset = sm.contact_onset_s.expect("contact");
        assert!((onset - 4.2).abs() < 0.05, "{kind:?}: onset {onset}");
        // Law (16) with K_e^opt: x0 (1 − 1/√2); fixed admittance: x0 K_a / (K_a + G_E).
        let x0 = s.surface.x0;
        let expect = match kind {
            ControllerKind::FixedAdmittance => {
                let (ka, ge) = (s.fixed_admittance.stiffness.axis(0), s.surface.stiffness);
                x0 * ka / (ka + ge)
            }
            _ => x0 * (1.0 - 0.5f64.sqrt()),
        };
        let pen = sm.steady_penetration_m.expect("steady contact");
        assert!(
            ((pen - expect) / expect).abs() < 0.05,
            "{kind:?}: {pen} vs {expect}"
        );
        assert!(
            sm.max_abs_torque.iter().all(|t| *t <= 6.0),
            "the URDF bound"
        );
        assert!(
            sm.tracking_rms_m.unwrap()[0] < 2e-3,
            "{kind:?}: {:?}",
            sm.tracking_rms_m
        );
    }
    // Computed torque does not use the critic: no cost (19), no weights.
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::ComputedTorque;
    let run = task::run_task(
        &s,
        PlantKind::Analytic,
        &m,
        adpsim::setup::optimal_gain(&s).unwrap(),
        None,
        &adpsim::sim::CancelToken::new(),
        None,
    )
    .unwrap();
    assert!(run.summary.cost_critic.is_none());
    assert_eq!(run.nodes, 0);
}

#[test]
fn computed_torque_alone_cancels_the_dynamics_on_the_reference() {
    // The block alone, fixed inputs, no plant: with the arm on its joint
    // reference (q = q_r, q̇ = q̇_r of the first step), computed torque
    // commands C q̇ + G + M q̈_r (the PD terms vanish), and q̈_r starts
    // near zero (filtered), so τ ≈ C(q, q̇) q̇ + G(q).
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::ComputedTorque;
    let m = model();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let xd0 = s.reference.at(0.0).0;
    let q_r0 = adpsim::control::clik::inverse_kinematics(
        &m,
        [xd0[0], xd0[1]],
        s.robot.q0.as_deref().unwrap(),
    )
    .unwrap();
    let first = |obs: &Observation| {
        let mut built =
            adpsim::setup::build_controller(&s, &m, adpsim::setup::Purpose::Task { k }).unwrap();
        let ctrl = built.as_controller();
        let names: Vec<String> = ctrl.signals().into_iter().map(|s| s.name).collect();
        let mut tau = vec![0.0; 2];
        ctrl.compute(obs, &mut tau);
        let mut sig = vec![0.0; names.len()];
        ctrl.write_signals(&mut sig);
        let at = |n: &str| sig[names.iter().position(|x| x == n).unwrap()];
        (tau, [at("q_r0"), at("q_r1")], [at("qd_r0"), at("qd_r1")])
    };
    let mut obs = Observation::zeros(2);
    obs.q = q_r0.clone();
    let (_, qr, qdr) = first(&obs);
    obs.q = qr.to_vec();
    obs.qd = qdr.to_vec();
    let (tau, qr2, qdr2) = first(&obs);
    assert_eq!(
        (qr, qdr),
        (qr2, qdr2),
        "the first CLIK step depends only on the reference"
    );
    let mut data = adpsim::model::Data::new(&m);
    let bias = adpsim::model::bias_torques(&m, &mut data, &obs.q, &obs.qd).clone();
    assert!(
        bias.iter().any(|b| b.abs() > 1e-3),
        "a test with C q̇ + G = 0 proves little"
    );
    for i in 0..2 {
        assert!(
            (tau[i] - bias[i]).abs() < 0.02,
            "joint {i}: τ {} vs C q̇ + G = {}",
            tau[i],
            bias[i]
        );
    }
    // Far off the reference, the command saturates at exactly ±A.
    obs.q = vec![q_r0[0] + 1.0, q_r0[1] - 1.0];
    obs.qd = vec![0.0; 2];
    let (tau, _, _) = first(&obs);
    assert!(
        tau.iter().all(|t| t.abs() == 6.0), // the URDF bound
        "{tau:?}"
    );
}

fn run_cli(dir: &std::path::Path, sets: &[&str]) -> std::process::Output {
    let mut c = adpsim();
    c.args(["run", "--plant", "analytic", "--out"]).arg(dir);
    for s in sets {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

#[test]
fn seeded_noisy_runs_are_byte_identical_alone_and_in_a_parallel_sweep() {
    let sets = [
        "timing.duration=5.0",
        "sensor.noise_std=0.002",
        "sensor.filter_time_constant=0.005",
        "sensor.bias=[0.001, 0.0, 0.0]",
        "actuator.delay_steps=2",
        "actuator.joint_friction=0.01",
        "output.plots=false",
    ];
    let (a, b, c) = (tmp("noisy-a"), tmp("noisy-b"), tmp("noisy-c"));
    let seeded = |seed: u64| {
        let mut v: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        v.push(format!("sensor.seed={seed}"));
        v
    };
    for (dir, seed) in [(&a, 7), (&b, 7), (&c, 8)] {
        let v = seeded(seed);
        let out = run_cli(dir, &v.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let ts = |d: &std::path::Path| std::fs::read(d.join("timeseries.csv")).unwrap();
    assert_eq!(ts(&a), ts(&b), "same seed, different bytes");
    assert_ne!(ts(&a), ts(&c), "another seed gave the same run");
    // The noise reaches the controller: the sensed force differs between
    // seeds while the arm is still in free space.
    let text = String::from_utf8(ts(&a)).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let fx = header.iter().position(|h| *h == "fx_N").unwrap();
    let first: f64 = text
        .lines()
        .nth(10)
        .unwrap()
        .split(',')
        .nth(fx)
        .unwrap()
        .parse()
        .unwrap();
    assert!(first != 0.0 && first.abs() < 0.02, "fx = {first}");
    // The same two seeds inside a parallel sweep give the same bytes.
    let sweep_dir = tmp("noisy-sweep");
    std::fs::create_dir_all(&sweep_dir).unwrap();
    let file = sweep_dir.join("noisy.toml");
    let set_list = sets
        .iter()
        .map(|s| format!("{s:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    std::fs::write(
        &file,
        format!(
            "name = \"noisy\"\nplant = \"analytic\"\ntimeseries = true\nset = [{set_list}]\n[grid]\n\"sensor.seed\" = [7, 8]\n"
        ),
    )
    .unwrap();
    let out = adpsim()
        .args(["sweep"])
        .arg(&file)
        .args(["--jobs", "2", "--out"])
        .arg(sweep_dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // Without a terminal each finished run is a line counting them.
    for i in [1, 2] {
        assert!(err.contains(&format!("({i}/2) ok")), "{err}");
    }
    let mut found = Vec::new();
    for e in std::fs::read_dir(sweep_dir.join("out").join("runs")).unwrap() {
        let p = e.unwrap().path().join("timeseries.csv");
        if p.exists() {
            found.push(std::fs::read(p).unwrap());
        }
    }
    assert_eq!(found.len(), 2, "one timeseries per run");
    assert!(
        found.contains(&ts(&a)),
        "seed 7 in the sweep differs from the run alone"
    );
    assert!(
        found.contains(&ts(&c)),
        "seed 8 in the sweep differs from the run alone"
    );
}

/// Collect the child's stderr on a thread; `wait_for(prefix)` blocks until a
/// line starting with `prefix` has been printed (the program prints one
/// once its Ctrl-C handler is in place), so no test sleeps and hopes.
#[cfg(unix)]
struct Stderr {
    lines: std::sync::mpsc::Receiver<String>,
    seen: Vec<String>,
}

#[cfg(unix)]
impl Stderr {
    fn of(child: &mut std::process::Child) -> Stderr {
        use std::io::BufRead;
        let pipe = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(pipe).lines() {
                if tx.send(line.unwrap_or_default()).is_err() {
                    break;
                }
            }
        });
        Stderr {
            lines: rx,
            seen: Vec::new(),
        }
    }

    fn wait_for(&mut self, prefix: &str) {
        loop {
            let line = self
                .lines
                .recv_timeout(std::time::Duration::from_secs(120))
                .unwrap_or_else(|_| panic!("no line `{prefix}…` in {:?}", self.seen));
            let hit = line.starts_with(prefix);
            self.seen.push(line);
            if hit {
                return;
            }
        }
    }

    fn rest(mut self) -> String {
        self.seen.extend(self.lines.iter());
        self.seen.join("\n")
    }
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_run_and_keeps_what_it_recorded() {
    let dir = tmp("ctrl-c");
    let mut child = adpsim()
        .args([
            "run",
            "--plant",
            "rapier",
            "--set",
            "timing.duration=600",
            "--out",
        ])
        .arg(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = Stderr::of(&mut child);
    stderr.wait_for("Ctrl-C ");
    // The run is under way once its first chunk of rows reaches the partial file.
    // A run that dies first fails the test rather than hanging it.
    let partial = dir.join(".timeseries.csv.partial");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while std::fs::read_to_string(&partial)
        .map(|t| t.lines().count() < 2)
        .unwrap_or(true)
    {
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "the run ended ({status}) before any rows: {}",
                stderr.rest()
            );
        }
        assert!(std::time::Instant::now() < deadline, "no rows after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // SAFETY: sending SIGINT to our own child process.
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr.rest());
    let sum = summary(&dir);
    assert_eq!(sum["completed"], false);
    let reason = sum["stop_reason"].as_str().unwrap();
    assert!(reason.starts_with("interrupted at t ="), "{reason}");
    let rows = std::fs::read_to_string(dir.join("timeseries.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(rows > 10 && rows < 600_000, "{rows} rows");
    assert_eq!(rows as u64, sum["steps"].as_u64().unwrap());
    // No temporary files left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            !name.ends_with(".tmp") && !name.contains("partial"),
            "{name}"
        );
    }
}

#[test]
fn timeseries_streams_while_running_and_matches_the_record_byte_for_byte() {
    use adpsim::control::Signal;
    use adpsim::sim::{CsvStream, Record, RowSink, TableLayout};
    let dir = tmp("stream");
    std::fs::create_dir_all(&dir).unwrap();
    let columns = [
        Signal::new("t", "s", ""),
        Signal::new("a", "m", ""),
        Signal::new("b", "1", ""),
    ];
    let names: Vec<String> = columns.iter().map(|s| s.name.clone()).collect();
    let values: Vec<f64> = (0..3000)
        .flat_map(|i| [i as f64 * 1e-3, (i as f64).sin(), 1.0 / (i as f64 + 0.7)])
        .collect();
    // A "crash": rows handed over, the stream never finished.
    let path = dir.join("crash.csv");
    let mut st = CsvStream::create(&path, 1, &[]).unwrap();
    st.header(&columns);
    st.rows(&values[..1024 * 3]);
    let partial = dir.join(".crash.csv.partial");
    let mut lines = 0;
    for _ in 0..500 {
        lines = std::fs::read_to_string(&partial)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if lines == 1025 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert_eq!(
        lines, 1025,
        "header + the first chunk are on disk before the run ends"
    );
    drop(st);
    assert!(
        !path.exists(),
        "an unfinished stream never takes the final name"
    );
    assert_eq!(
        std::fs::read_to_string(&partial).unwrap().lines().count(),
        1025
    );
    // Finished, in uneven chunks, keeping every 3rd row and leaving out
    // column `a`: the bytes of write_table.
    let path = dir.join("whole.csv");
    let omit = ["a".to_string()];
    let mut st = CsvStream::create(&path, 3, &omit).unwrap();
    st.header(&columns);
    for chunk in values.chunks(3 * 777) {
        st.rows(chunk);
    }
    st.finish().unwrap();
    let kept: Vec<f64> = values
        .chunks_exact(3)
        .step_by(3)
        .flatten()
        .copied()
        .collect();
    let rec = Record {
        names: names.clone(),
        values: kept,
    };
    let expect = dir.join("expect.csv");
    rec.write_table(&expect, &TableLayout::new(&columns, &omit))
        .unwrap();
    assert!(std::fs::read_to_string(&expect)
        .unwrap()
        .starts_with("t_s,b\n0,1.4285714285714286\n"));
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&expect).unwrap()
    );
    assert!(!dir.join(".whole.csv.partial").exists());
    // `adpsim run` streams its timeseries: the same bytes as the record.
    let s = Scenario::from_toml_str(
        "",
        &["timing.duration=3.0".into(), "output.log_every=7".into()],
    )
    .unwrap();
    let m = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let run = task::run_task(
        &s,
        PlantKind::Analytic,
        &m,
        k,
        None,
        &adpsim::sim::CancelToken::new(),
        None,
    )
    .unwrap();
    let lib = dir.join("lib.csv");
    adpsim::app::output::logged_record(&s, &run)
        .write_table(&lib, &run.table_layout())
        .unwrap();
    let cli = dir.join("cli");
    let out = run_cli(
        &cli,
        &[
            "timing.duration=3.0",
            "output.log_every=7",
            "output.plots=false",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = std::fs::read(cli.join("timeseries.csv")).unwrap();
    assert_eq!(a, std::fs::read(&lib).unwrap());
    assert_eq!(
        String::from_utf8(a.clone()).unwrap().lines().count(),
        1 + common::steps(3.0).div_ceil(7)
    );
    // The size announced before long runs: right to within a third.
    let columns = String::from_utf8(a.clone())
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .split(',')
        .count();
    let (rows, bytes) = adpsim::app::run::timeseries_size_estimate(&s, columns);
    assert_eq!(rows as usize, common::steps(3.0).div_ceil(7));
    let ratio = a.len() as f64 / bytes;
    assert!(
        (0.67..1.5).contains(&ratio),
        "{} bytes, estimated {bytes}",
        a.len()
    );
}

#[test]
fn a_diverging_run_stops_at_once_keeps_its_rows_and_exits_non_zero() {
    // A huge critic learning rate: the weights blow up within a fraction of
    // a second and the torque command becomes non-finite.
    let dir = tmp("diverge");
    let out = run_cli(&dir, &["critic.alpha_h=1e9", "output.plots=false"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sum = summary(&dir);
    assert_eq!(sum["completed"], false);
    let reason = sum["stop_reason"].as_str().unwrap();
    assert!(
        reason.contains("not finite") && reason.contains("t = "),
        "{reason}"
    );
    let steps = sum["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 20_000, "{steps}");
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert_eq!(
        csv.lines().count() as u64,
        1 + steps,
        "every row up to the stop"
    );
    // A joint speed past the bound: an open-loop push with a huge torque bound.
    let dir = tmp("overspeed");
    let out = run_cli(
        &dir,
        &[
            "controller.kind=\"open_loop\"",
            "robot.torque_limit=1e6",
            "open_loop.terms=[{joint = 0, amplitude = 1e5, frequency = 0.0, phase = 1.5707963}]",
            "timing.max_joint_speed=50",
            "surface.enabled=false",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sum = summary(&dir);
    let reason = sum["stop_reason"].as_str().unwrap();
    assert!(reason.contains("exceeds the bound 50"), "{reason}");
}

#[cfg(unix)]
#[test]
fn a_second_ctrl_c_stops_a_sweeps_runs_in_progress_and_they_stay_to_do() {
    let dir = tmp("sweep-ctrl-c");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("long.toml");
    std::fs::write(
        &file,
        "name = \"long\"\nplant = \"rapier\"\nset = [\"timing.duration=600\"]\n[grid]\n\"surface.stiffness\" = [0.5, 1.0, 2.0]\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let mut child = adpsim()
        .args(["sweep"])
        .arg(&file)
        .args(["--jobs", "2", "--out"])
        .arg(&out_dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut lines = Stderr::of(&mut child);
    lines.wait_for("Ctrl-C ");
    // Runs are in progress once one says it started.
    lines.wait_for("run ");
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    lines.wait_for("interrupted: finishing");
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let out = child.wait_with_output().unwrap();
    let stderr = lines.rest();
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted again"), "{stderr}");
    // No run finished, so none is marked complete: a resume reruns them all.
    let done = std::fs::read_dir(out_dir.join("runs"))
        .map(|d| {
            d.filter(|e| e.as_ref().unwrap().path().join("row.json").exists())
                .count()
        })
        .unwrap_or(0);
    assert_eq!(done, 0);
    let csv = std::fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1, "header only: {csv}");
}

#[test]
fn a_force_bias_shifts_the_contact_equilibrium_as_the_law_says() {
    // Law (16) reads F + b: K1 x = −(F + b) − K2 x_d with F = G_E (x0 − x),
    // so the equilibrium moves out of the surface by b / (G_E − K1). Both
    // runs average over the same window, so what the prediction leaves out
    // (x_d not yet 0, the tracking error) cancels in the difference. The
    // computed-torque inner loop tracks x_r alike in both runs; the untrained
    // critic's tracking error differs between runs by tens of µm, more than
    // the 1 % of the 1.4 mm shift judged here.
    let penetration = |sets: &[&str]| {
        let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        sets.push("controller.kind=\"computed_torque\"".into());
        let s = Scenario::from_toml_str("", &sets).unwrap();
        let m = adpsim::setup::load_model(&s).unwrap();
        let k = adpsim::setup::optimal_gain(&s).unwrap();
        let run = task::run_task(
            &s,
            PlantKind::Analytic,
            &m,
            k,
            None,
            &adpsim::sim::CancelToken::new(),
            None,
        )
        .unwrap();
        assert!(run.summary.completed);
        (
            run.summary.steady_penetration_m.unwrap(),
            k,
            s.surface.stiffness,
        )
    };
    let b = 0.002;
    let (p0, k, g) = penetration(&[]);
    let (pb, _, _) = penetration(&["sensor.bias=[0.002, 0.0, 0.0]"]);
    let want = b / (g - k[0]);
    let shift = p0 - pb;
    assert!(
        (shift / want - 1.0).abs() < 0.01,
        "shift {shift} m, the law predicts {want} m"
    );
}

#[cfg(unix)]
#[test]
fn one_ctrl_c_lets_a_sweeps_run_in_progress_finish_and_starts_no_other() {
    let dir = tmp("sweep-one-ctrl-c");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two.toml");
    std::fs::write(
        &file,
        "name = \"two\"\nplant = \"rapier\"\nset = [\"timing.duration=60\"]\n[grid]\n\"surface.stiffness\" = [0.5, 1.0]\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let mut child = adpsim()
        .args(["sweep"])
        .arg(&file)
        .args(["--jobs", "1", "--out"])
        .arg(&out_dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = Stderr::of(&mut child);
    lines.wait_for("Ctrl-C ");
    lines.wait_for("run     0 started");
    // SAFETY: signalling our own child process.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) },
        0
    );
    let out = child.wait_with_output().unwrap();
    let stderr = lines.rest();
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted: finishing"), "{stderr}");
    assert!(!stderr.contains("run     1 started"), "{stderr}");
    // The run in progress finished and is recorded; the other never ran.
    assert!(out_dir.join("runs/run_00000/row.json").is_file());
    assert!(!out_dir.join("runs/run_00001/row.json").exists());
    let csv = std::fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "header and run 0: {csv}");
}
