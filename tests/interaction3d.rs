//! The paper's scheme in 3-D: the shipped spatial scenarios on both plants,
//! judged on the facts the issue names: first contact when the reference
//! reaches the face, the law's steady penetration, tracking along the face,
//! the tool's orientation, the torque bounds, and the two plants agreeing.

use adpsim::analysis::{Summary, TaskOutcome};
use adpsim::control::TaskFrame;
use adpsim::experiment;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;
use nalgebra::Vector3;
use std::path::Path;

fn scenario(file: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::load(Some(&path), &sets).unwrap()
}

fn run(s: &Scenario, kind: PlantKind) -> experiment::TaskRun {
    let model = adpsim::setup::load_model(s).unwrap();
    let k = adpsim::setup::optimal_gain(s).unwrap();
    experiment::run_task(s, kind, &model, k, None, &CancelToken::new(), None).unwrap()
}

/// The face's normal coordinate `x0 = (point − o)·n` and the time the
/// reference `c_n = x_start e^(U_d t)` reaches it.
fn face_and_contact_time(s: &Scenario) -> (f64, f64) {
    let f = s.surface.surface().unwrap();
    let frame = TaskFrame::new(
        Vector3::from(s.reference.origin),
        Vector3::from(f.normal),
        s.reference.tangent.map(Vector3::from),
    )
    .unwrap();
    let x0 = frame.coords(&Vector3::from(f.point))[0];
    (x0, (x0 / s.reference.x_start).ln() / s.reference.u_d)
}

/// The facts every spatial scenario must show on `kind`.
fn holds_the_task(s: &Scenario, kind: PlantKind) -> Summary {
    let r = run(s, kind);
    let sum = r.summary;
    let what = format!("{} on {}", s.name, kind.as_str());
    assert!(sum.completed, "{what}: {:?}", sum.stop_reason);
    assert_eq!(sum.task, TaskOutcome::ContactHeld, "{what}");
    // At the approach speed |U_d| x0 = 18 mm/s, a 0.2 mm lag is 10 ms.
    let (x0, tc) = face_and_contact_time(s);
    let onset = sum.contact_onset_s.unwrap();
    let expected = sum.contact_onset_predicted_s.unwrap();
    assert!(
        (expected - tc).abs() < 1e-12,
        "{what}: the summary expects {expected} s"
    );
    assert!(
        (onset - tc).abs() <= 0.010,
        "{what}: onset {onset} s, reference {tc} s"
    );
    // The law's steady penetration (x_d → 0: K1 x = G_E (x0 − x)) within 1 %.
    let (steady, predicted) = (
        sum.steady_penetration_m.unwrap(),
        sum.predicted_penetration_m.unwrap(),
    );
    let k1 = sum.ke[0];
    let g = s.surface.stiffness;
    assert!((predicted - (x0 - g * x0 / (g - k1))).abs() < 1e-15);
    assert!(
        (steady - predicted).abs() <= 0.01 * predicted,
        "{what}: steady {steady} m vs the law's {predicted} m"
    );
    let tangential = sum.tracking_rms_tangential_m.unwrap();
    assert!(tangential < 1e-3, "{what}: tangential RMS {tangential} m");
    let orientation = sum.orientation_error_max_rad.unwrap();
    assert!(
        orientation < 0.01,
        "{what}: orientation error {orientation} rad"
    );
    let model = adpsim::setup::load_model(s).unwrap();
    for (i, (t, a)) in sum
        .max_abs_torque_command
        .iter()
        .zip(model.effort_limits())
        .enumerate()
    {
        assert!(*t <= a, "{what}: joint {i} commanded {t} N·m, bound {a}");
    }
    sum
}

/// The two plants agree on the facts: first contact within 10 ms (0.2 mm
/// of approach), steady penetration within 1 % (each is within 1 % of the law).
fn the_plants_agree(s: &Scenario) -> [Summary; 2] {
    let a = holds_the_task(s, PlantKind::Analytic);
    let b = holds_the_task(s, PlantKind::Rapier);
    let (oa, ob) = (a.contact_onset_s.unwrap(), b.contact_onset_s.unwrap());
    assert!((oa - ob).abs() <= 0.010, "{oa} vs {ob}");
    let (pa, pb) = (
        a.steady_penetration_m.unwrap(),
        b.steady_penetration_m.unwrap(),
    );
    assert!((pa - pb).abs() <= 0.01 * pa, "{pa} vs {pb}");
    [a, b]
}

#[test]
fn the_arm_presses_a_tilted_wall_along_its_normal() {
    let s = scenario("arm7_wall.toml", &["controller.kind=\"computed_torque\""]);
    the_plants_agree(&s);
}

#[test]
fn the_arm_presses_a_table_and_wipes_a_line() {
    let s = scenario("arm7_wall.toml", &[
        "controller.kind=\"computed_torque\"",
        "surface.normal=[0.0, 0.0, 1.0]",
        "surface.point=[0.307, 0.0, 0.2237]",
        "reference.origin=[0.307, 0.0, 0.187]",
        "reference.tangent=[1.0, 0.0, 0.0]",
        "reference.path={ kind = \"line\", start_s = 8.0, direction = [1.0, 0.0], length = 0.1, speed = 0.02 }",
    ]);
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let r = run(&s, kind);
        let x = r.result.record.column("x").unwrap();
        let xr = r.result.record.column("x_r").unwrap();
        // The stroke ended 10 cm along x, tracked to 1 mm.
        let (first, last) = (x[0], x[x.len() - 1]);
        assert!(
            (last - first - 0.1).abs() < 1e-3,
            "{}: {first} → {last}",
            kind.as_str()
        );
        assert!((xr[xr.len() - 1] - last).abs() < 1e-3);
    }
    the_plants_agree(&s);
}

/// Coulomb friction on the face, the same law on both plants: while the tool
/// wipes, the sensed tangential force is `−μ F_n v_t / √(|v_t|² + V²)`.
#[test]
fn wiping_with_friction_feels_mu_times_the_normal_force() {
    let mu = 0.3;
    let s = scenario("arm7_wall.toml", &[
        "controller.kind=\"computed_torque\"",
        "surface.normal=[0.0, 0.0, 1.0]",
        "surface.point=[0.307, 0.0, 0.2237]",
        "surface.friction=0.3",
        "reference.origin=[0.307, 0.0, 0.187]",
        "reference.tangent=[1.0, 0.0, 0.0]",
        "reference.path={ kind = \"line\", start_s = 8.0, direction = [1.0, 0.0], length = 0.1, speed = 0.02 }",
    ]);
    let mut ratios = Vec::new();
    let mut effect: Vec<Vec<f64>> = Vec::new();
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let r = run(&s, kind);
        // The friction acts on the arm: the torques that track the stroke
        // change by Jᵀ F_t (about 1 mN·m), the same on both plants.
        let mut frictionless = s.clone();
        frictionless.surface.friction = 0.0;
        let r0 = run(&frictionless, kind);
        let at = (10.5 / s.timing.control_period).round() as usize;
        effect.push(
            (0..7)
                .map(|j| {
                    let name = format!("tau{j}");
                    r.result.record.column(&name).unwrap()[at]
                        - r0.result.record.column(&name).unwrap()[at]
                })
                .collect(),
        );
        assert_eq!(r.summary.task, TaskOutcome::ContactHeld);
        let c = |n: &str| r.result.record.column(n).unwrap();
        let (t, fx, fy, fz, vx, vy) = (c("t"), c("fx"), c("fy"), c("fz"), c("vx"), c("vy"));
        let mut worst: f64 = 0.0;
        let mut mid = 0.0;
        for i in 0..t.len() {
            if !(9.0..12.0).contains(&t[i]) {
                continue;
            }
            // Sliding along x at up to 37.5 mm/s: the law, component by
            // component (the tool's own sideways creep included).
            let speed = (vx[i] * vx[i] + vy[i] * vy[i] + 1e-6).sqrt();
            let want = [-mu * fz[i] * vx[i] / speed, -mu * fz[i] * vy[i] / speed];
            worst = worst
                .max((fx[i] - want[0]).abs())
                .max((fy[i] - want[1]).abs());
            if (t[i] - 10.5).abs() < 1e-9 {
                mid = fx[i] / fz[i];
            }
        }
        // The analytic plant evaluates the law at the sensed state exactly;
        // Rapier from the last physics step's normal force and the tip's
        // velocity a period earlier: over 1 ms the normal force changes by
        // ≲ 1e−6 N here.
        let tol = match kind {
            PlantKind::Analytic => 1e-12,
            PlantKind::Rapier => 1e-5,
        };
        assert!(
            worst < tol,
            "{}: friction law off by {worst} N",
            kind.as_str()
        );
        assert!(
            (mid + mu).abs() < 0.01 * mu,
            "{}: F_t/F_n = {mid}",
            kind.as_str()
        );
        ratios.push(mid);
    }
    assert!((ratios[0] - ratios[1]).abs() < 1e-3, "{ratios:?}");
    let size = effect[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let apart = (0..7).fold(0.0f64, |m, j| m.max((effect[0][j] - effect[1][j]).abs()));
    assert!(size > 5e-4 && apart < 1e-5, "{effect:?}");
}
