//! The plants choose their step from the arm: a light link with joint
//! damping, whose explicit step is unstable at the control period, is
//! integrated stably by default, and the choice follows the closed form.

use adpsim::model::Model;
use adpsim::plant::stability::{self, STEP_MARGIN};
use adpsim::plant::{AnalyticConfig, AnalyticPlant, Integrator, Plant, PlantConfig, PlantError};
use adpsim::scenario::Scenario;
use std::path::Path;
use std::sync::Arc;

/// One revolute joint about world z (gravity does not turn it): inertia
/// `izz` about the axis, URDF damping `d`, `geometry` (URDF elements) on
/// its link.
fn wheel_urdf(izz: f64, d: f64, geometry: &str) -> String {
    format!(
        r#"<robot name="wheel">
  <link name="base"/>
  <link name="disc">
    <inertial><mass value="0.2"/><origin xyz="0 0 0"/>
      <inertia ixx="{izz}" ixy="0" ixz="0" iyy="{izz}" iyz="0" izz="{izz}"/></inertial>
    {geometry}
  </link>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="5" velocity="100"/>
    <dynamics damping="{d}"/>
  </joint>
</robot>"#
    )
}

fn wheel(izz: f64, d: f64) -> Arc<Model> {
    Arc::new(Model::from_urdf_str(&wheel_urdf(izz, d, ""), None).unwrap())
}

fn config(period: f64, qd0: f64) -> PlantConfig {
    PlantConfig {
        control_period: period,
        torque_limit: vec![5.0],
        surface: None,
        q0: vec![0.0],
        qd0: vec![qd0],
        joint_friction: Vec::new(),
        link_collisions: false,
    }
}

/// `I q̈ = −d q̇`: the eigenvalues are 0 and `−d/I`, and `ode3` is stable on
/// the negative real axis to `|hλ|` = 2.5127 (the real root of
/// `1 + z + z²/2 + z³/6 = −1`). At `d/I` = 5000 1/s and 1 ms the longest
/// stable step is 0.5025 ms, and the automatic count the fewest whose step
/// is within half of it: 4.
#[test]
fn a_light_damped_link_gets_the_substeps_its_damping_rate_needs() {
    let (izz, d, period) = (1e-4, 0.5, 1e-3);
    let model = wheel(izz, d);
    let cfg = config(period, 1.0);
    let rate = d / izz;
    let modes = stability::modes(&model, &cfg, &cfg.q0);
    assert!((modes.damping_rate - rate).abs() < 1e-9 * rate, "{modes:?}");
    let choice = AnalyticConfig::default().step_choice(&model, &cfg).unwrap();
    let h_max = 2.512_745_327 / rate;
    let h = choice.longest_stable_step_s.unwrap();
    assert!((h - h_max).abs() < 1e-6 * h_max, "{h} vs {h_max}");
    let expect = (period / (STEP_MARGIN * h_max)).ceil() as usize;
    assert_eq!(expect, 4);
    assert_eq!(choice.substeps, expect);
    assert!(choice.automatic && choice.stable);

    // The automatic plant decays as the exact q̇(t) = q̇0 e^{−(d/I) t} does
    // (ode3 at |hλ| = 1.25: R = 0.206 a step, monotone); one step per period
    // multiplies q̇ by R(−5) = 1 − 5 + 12.5 − 20.83 = −12.3 a period.
    let mut auto =
        AnalyticPlant::new(model.clone(), cfg.clone(), AnalyticConfig::default()).unwrap();
    let mut one = AnalyticPlant::new(
        model,
        cfg,
        AnalyticConfig {
            integrator: Integrator::Ode3,
            substeps: Some(1),
        },
    )
    .unwrap();
    let mut last = 1.0;
    for _ in 0..10 {
        auto.step(&[0.0]).unwrap();
        one.step(&[0.0]).unwrap();
        let qd = auto.observation().qd[0];
        assert!((0.0..last).contains(&qd), "{qd:e} after {last:e}");
        last = qd;
    }
    let r4 = (1.0f64 - 1.25 + 1.25f64.powi(2) / 2.0 - 1.25f64.powi(3) / 6.0).powi(4);
    let want = r4.powi(10);
    assert!((auto.observation().qd[0] - want).abs() < 1e-9 * want);
    let r1: f64 = 1.0 - 5.0 + 12.5 - 125.0 / 6.0;
    let blown = one.observation().qd[0];
    assert!(
        (blown - r1.powi(10)).abs() < 1e-9 * r1.powi(10).abs(),
        "{blown:e}"
    );
}

/// A mode no count of substeps up to the bound can hold is refused before
/// the run, naming the setting and the control period that would do.
#[test]
fn a_step_no_substeps_can_hold_is_refused_naming_the_period_that_would() {
    let model = wheel(1e-9, 50.0);
    let err = AnalyticPlant::new(model, config(1e-3, 0.0), AnalyticConfig::default())
        .err()
        .expect("refused");
    let text = err.to_string();
    assert!(matches!(err, PlantError::Unstable { .. }), "{text}");
    assert!(text.contains("analytic.substeps") && text.contains("timing.control_period"));
    // The longest period 10 000 substeps of h_max/2 cover: 10⁴ · 2.5127 /
    // (2 · 5e10) s.
    let PlantError::Unstable { period_max_s, .. } = err else {
        unreachable!()
    };
    let expect = 1e4 * 2.512_745_327 / (2.0 * 5e10);
    assert!(
        (period_max_s - expect).abs() < 1e-6 * expect,
        "{period_max_s}"
    );
}

/// A count set by hand wins, and the choice says when it is past the
/// stable step.
#[test]
fn a_set_count_wins_and_is_marked_unstable_past_the_stable_step() {
    let model = wheel(1e-4, 0.5);
    let cfg = config(1e-3, 0.0);
    let set = AnalyticConfig {
        integrator: Integrator::Rk4,
        substeps: Some(1),
    };
    let c = set.step_choice(&model, &cfg).unwrap();
    assert_eq!(c.substeps, 1);
    assert!(!c.automatic && !c.stable);
    let c = AnalyticConfig {
        substeps: Some(3),
        ..set
    }
    .step_choice(&model, &cfg)
    .unwrap();
    // RK4: h_max = 2.7853 / 5000 = 0.557 ms ≥ 0.333 ms.
    assert!(c.stable);
}

/// The shipped arms keep one substep: their fastest modes are orders
/// slower than the control rate (the paper run's pinned outputs rely on it).
#[test]
fn the_shipped_scenarios_keep_one_analytic_substep() {
    for file in ["paper.toml", "arm7_table.toml", "three_link_planar.toml"] {
        let path = format!("{}/scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let s = Scenario::load(Some(Path::new(&path)), &[]).unwrap();
        let model = adpsim::setup::load_model(&s).unwrap();
        let c = adpsim::setup::plant_step(&s, adpsim::plant::PlantKind::Analytic, &model).unwrap();
        assert_eq!(c.substeps, 1, "{file}: {c:?}");
        assert!(c.automatic && c.stable, "{file}");
    }
}

/// `adpsim inspect` says what sets the scheme for an arm: for the wheel,
/// its mass, damping rate `d/I` and the substeps at the default 0.5 ms
/// period (`0.5 ms / (½ · 2.5127 / 5000 1/s)` = 1.99 → 2).
#[test]
fn inspect_reports_what_sets_the_plants_step() {
    let out = crate::common::OutDir::new("plant_step", "inspect");
    std::fs::create_dir_all(&*out).unwrap();
    let urdf = out.join("wheel.urdf");
    let model_text = wheel_urdf(
        1e-4,
        0.5,
        r#"<collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision>"#,
    );
    std::fs::write(&urdf, model_text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_adpsim"))
        .arg("inspect")
        .arg(&urdf)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let s = &v["scheme"];
    assert_eq!(s["body_mass_kg"][0].as_f64(), Some(0.2));
    assert_eq!(s["effort_limit"][0].as_f64(), Some(5.0));
    let rate = s["damping_rate_per_s"].as_f64().unwrap();
    assert!((rate - 5000.0).abs() < 1e-6, "{rate}");
    assert_eq!(s["control_period_s"].as_f64(), Some(5e-4));
    assert_eq!(s["analytic_substeps"].as_u64(), Some(2));
    assert_eq!(s["tip_contact"], "box");
}
