//! The paper's facts (its Sec. 4.2) on both plants, each with a tolerance
//! derived from the scenario, not copied from a run.

use adpsim::analysis::Summary;
use adpsim::control::inner::InitialWeights;
use adpsim::experiment::{self, TaskRun};
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::sim::CancelToken;

fn paper_run(kind: PlantKind) -> TaskRun {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    experiment::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap()
}

/// The reference `x_d = x_start e^(U_d t)` reaches the face `x0` at
/// `t_c = ln(x0 / x_start) / U_d` (= 2 ln(0.3 / 0.0367) = 4.2020 s).
fn contact_time(s: &Scenario) -> f64 {
    (s.surface.x0 / s.reference.x_start).ln() / s.reference.u_d
}

/// Steady penetration the law predicts over the summary's averaging window
/// (the last 5 s). In steady contact the tip sits on `x_r` of law (16),
/// `x = −F/K1 − (K2/K1) x_d`, with the surface's `F = G_E (x0 − x)` (the
/// damping term `C_E ẋ` is `K2/(G_E − K1) · U_d x_d · C_E`, below 1e−6 of
/// the force here): `x = (G_E x0 + K2 x_d) / (G_E − K1)`. `x_d` has not
/// reached 0 in the window; its mean there is
/// `x_start (e^(U_d t1) − e^(U_d t0)) / (U_d (t1 − t0))`.
fn predicted_penetration(s: &Scenario, k: [f64; 2]) -> f64 {
    let (t0, t1) = (s.timing.duration - 5.0, s.timing.duration);
    let u = s.reference.u_d;
    let xd_mean = s.reference.x_start * ((u * t1).exp() - (u * t0).exp()) / (u * (t1 - t0));
    let g = s.surface.stiffness;
    let x = (g * s.surface.x0 + k[1] * xd_mean) / (g - k[0]);
    s.surface.x0 - x
}

fn check_paper_facts(kind: PlantKind, sum: &Summary) {
    let s = Scenario::default();
    let k = sum.ke;
    assert!(sum.completed, "{kind:?}: {:?}", sum.stop_reason);
    // Before contact the tip follows x_r to better than 0.2 mm (checked
    // below); at the approach speed |U_d| x0 = 18.4 mm/s a lag of 0.2 mm
    // is 11 ms, so first contact is within 10 ms of t_c.
    let tc = contact_time(&s);
    assert!((tc - 4.2020).abs() < 1e-4, "{tc}");
    let onset = sum.contact_onset_s.expect("the arm reaches the surface");
    assert!(
        (onset - tc).abs() <= 0.010,
        "{kind:?}: first contact at {onset} s, the reference reaches the face at {tc:.4} s"
    );
    let before = sum.tracking_rms_before_contact_m.unwrap();
    assert!(
        before[0] < 2e-4 && before[1] < 2e-4,
        "{kind:?}: RMS before contact {before:?} m"
    );
    // Touch, a brief lift-off as the modification starts, then contact to
    // the end: three changes of the contact flag.
    assert_eq!(sum.contact_transitions, 3, "{kind:?}");
    // Steady penetration within 0.5 % of the law over the averaging window.
    let pred = predicted_penetration(&s, k);
    assert!((pred - 0.010720).abs() < 1e-6, "{pred}");
    let pen = sum.steady_penetration_m.expect("steady contact");
    let rel = (pen - pred).abs() / pred;
    assert!(
        rel < 0.005,
        "{kind:?}: steady penetration {pen} m, the law predicts {pred} m"
    );
    assert_eq!(sum.task, adpsim::analysis::TaskOutcome::ContactHeld);
    // Tracking in contact. Upper bound: the paper's "acceptable" tracking,
    // the 2.5 mm scale of its Fig. 4. Lower bound: at first contact law
    // (16) moves x_r by −(K_e2/K_e1 + 1) x0 ≈ 24 mm, low-passed over
    // τ_f = 50 ms; a sliding-variable loop with Λ = 10/s lags such a
    // reference by millimetres for tens of milliseconds, which alone is a
    // few tenths of a millimetre RMS over the 16 s in contact. Less than
    // 0.25 mm means the modification never reached the arm.
    let [ex, ey, ez] = sum.tracking_rms_m.unwrap();
    // The planar arm tracks no z: its error is exactly 0.
    assert_eq!(ez, 0.0);
    assert!(
        (2.5e-4..2.5e-3).contains(&ex),
        "{kind:?}: tracking RMS x in contact {ex} m"
    );
    assert!(
        (2e-5..2.5e-3).contains(&ey),
        "{kind:?}: tracking RMS y in contact {ey} m"
    );
    // The critic's command stays within ±A (the actuator never had to clamp
    // it): the URDF's effort limit, 6 N·m (Table 1).
    let a = 6.0;
    assert!(
        sum.max_abs_torque_command.iter().all(|&t| t <= a),
        "{kind:?}: {:?}",
        sum.max_abs_torque_command
    );
    assert!(
        sum.weights_rate_final < 1e-4,
        "{kind:?}: weights still moving: {}",
        sum.weights_rate_final
    );
}

#[test]
fn paper_facts_on_the_analytic_plant() {
    let run = paper_run(PlantKind::Analytic);
    check_paper_facts(PlantKind::Analytic, &run.summary);
    assert_eq!(run.summary.workspace_clamped_steps, 0);
    assert_eq!(run.nodes, 49);
}

#[test]
fn paper_facts_on_the_rapier_plant() {
    let run = paper_run(PlantKind::Rapier);
    check_paper_facts(PlantKind::Rapier, &run.summary);
}

#[test]
fn the_plants_agree_on_the_facts() {
    let (a, r) = (
        paper_run(PlantKind::Analytic).summary,
        paper_run(PlantKind::Rapier).summary,
    );
    // The same law (48) on both: the steady penetration agrees to the 0.5 %
    // each has to the prediction, cost (9) (dominated by the approach, the
    // same reference on both) to 1 %.
    let (pa, pr) = (
        a.steady_penetration_m.unwrap(),
        r.steady_penetration_m.unwrap(),
    );
    assert!((pa - pr).abs() / pa < 0.01, "{pa} vs {pr}");
    let (ca, cr) = (a.cost_admittance.unwrap(), r.cost_admittance.unwrap());
    assert!((ca - cr).abs() / ca < 0.01, "{ca} vs {cr}");
    assert_eq!(a.contact_transitions, r.contact_transitions);
    let onset = (a.contact_onset_s.unwrap() - r.contact_onset_s.unwrap()).abs();
    assert!(onset <= 0.010, "{onset}");
}

#[test]
fn the_same_scenario_gives_the_same_numbers() {
    let a = paper_run(PlantKind::Rapier);
    let b = paper_run(PlantKind::Rapier);
    assert_eq!(a.result.record, b.result.record);
    assert_eq!(a.result.log, b.result.log);
}

/// The summary is computed online as the rows go (ring buffers for the
/// windows); computed here directly over the stored rows, column by
/// column, every metric is the same to the last bit.
#[test]
fn the_online_summary_equals_a_direct_computation_over_the_stored_rows() {
    let s = Scenario::default();
    let run = paper_run(PlantKind::Analytic);
    let (rec, sum) = (&run.result.record, &run.summary);
    let c = |n: &str| rec.column(n).unwrap();
    let (t, x, y, fx) = (c("t"), c("x"), c("y"), c("fx"));
    let (xr, yr, xd) = (c("x_r"), c("y_r"), c("x_d"));
    let contact: Vec<bool> = c("contact").iter().map(|&v| v > 0.5).collect();
    let rows = t.len();
    let dt = s.timing.control_period;
    let onset = contact.iter().position(|&v| v).unwrap();
    assert_eq!(sum.contact_onset_s, Some(t[onset]));
    let transitions = contact.windows(2).filter(|w| w[0] != w[1]).count() as u64;
    assert_eq!(sum.contact_transitions, transitions);
    // The steady window: the last 5 s, every sample in contact.
    let te = t[rows - 1];
    let window: Vec<usize> = (0..rows).filter(|&i| t[i] >= te - 5.0).collect();
    assert!(window.iter().all(|&i| contact[i]));
    let mut pen = 0.0;
    for &i in &window {
        pen += s.surface.x0 - x[i];
    }
    assert_eq!(sum.steady_penetration_m, Some(pen / window.len() as f64));
    assert_eq!(sum.steady_window_s, Some([te - 5.0, te]));
    // Tracking from contact on, and over the second before it.
    let stats = |from: usize, to: usize| {
        let (mut s2, mut mx) = ([0.0; 2], [0.0f64; 2]);
        for i in from..to {
            let e = [x[i] - xr[i], y[i] - yr[i]];
            for j in 0..2 {
                s2[j] += e[j] * e[j];
                mx[j] = mx[j].max(e[j].abs());
            }
        }
        let n = (to - from) as f64;
        (
            [(s2[0] / n).sqrt(), (s2[1] / n).sqrt(), 0.0],
            [mx[0], mx[1], 0.0],
        )
    };
    let (rms, max) = stats(onset, rows);
    assert_eq!(sum.tracking_rms_m, Some(rms));
    assert_eq!(sum.tracking_max_m, Some(max));
    let before = stats(onset - (1.0 / dt) as usize, onset).0;
    assert_eq!(sum.tracking_rms_before_contact_m, Some(before));
    // On the paper's wall the normal is x and the face's tangents y and z.
    assert_eq!(sum.tracking_rms_normal_m, Some(rms[0]));
    assert_eq!(sum.tracking_rms_tangential_m, Some(rms[1]));
    assert_eq!(sum.orientation_error_max_rad, None);
    // Cost (9) and the critic's cost (19), by the rectangle rule.
    let (q, r) = (s.admittance.q_e1, s.admittance.r_e);
    let mut cost = 0.0;
    for i in 0..rows {
        let e = x[i] - xd[i];
        cost += (q * e * e + r * fx[i] * fx[i]) * dt;
    }
    assert_eq!(sum.cost_admittance, Some(cost));
    let (psi, u) = (c("psi"), c("control_cost"));
    let critic: f64 = (0..rows).map(|i| (psi[i] + u[i]) * dt).sum();
    assert_eq!(sum.cost_critic, Some(critic));
    assert_eq!(sum.peak_force_n, fx.iter().cloned().fold(0.0, f64::max));
    // Torques: the largest and the samples at the bound.
    let a = 6.0; // the URDF's effort limit, Table 1
    let mut saturated = 0;
    for i in 0..2 {
        let tau = c(&format!("tau{i}"));
        let tau_cmd = c(&format!("tau_cmd{i}"));
        let m = tau.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mc = tau_cmd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert_eq!(
            (sum.max_abs_torque[i], sum.max_abs_torque_command[i]),
            (m, mc)
        );
        saturated += tau.iter().filter(|v| v.abs() >= 0.99 * a).count();
    }
    assert_eq!(sum.saturated_fraction, saturated as f64 / (2 * rows) as f64);
    // The command's second difference over 4, RMS over the final window.
    let cmd = [c("tau_cmd0"), c("tau_cmd1")];
    let mut chatter = [0.0; 2];
    for &i in &window {
        for j in 0..2 {
            let d = (cmd[j][i] - 2.0 * cmd[j][i - 1] + cmd[j][i - 2]) / 4.0;
            chatter[j] += d * d;
        }
    }
    let chatter = chatter.map(|v| (v / window.len() as f64).sqrt());
    assert_eq!(sum.command_chatter_nm, Some(chatter.to_vec()));
    // The weights at the end and a second before.
    let log = &run.result.log;
    let w = log.names.len();
    let last = log.row(log.rows() - 1);
    let earlier = (0..log.rows())
        .rev()
        .map(|i| log.row(i))
        .find(|row| row[0] <= last[0] - 1.0 + 1e-9)
        .unwrap();
    assert!((last[0] - earlier[0] - 1.0).abs() < 1e-9, "rows 1 s apart");
    let norm = last[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
    let rate = (1..w)
        .map(|j| (last[j] - earlier[j]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert_eq!(
        (sum.weights_norm_final, sum.weights_rate_final),
        (norm, rate)
    );
}

/// A run that keeps no rows (the command line's) gives the same summary
/// as one that keeps them all.
#[test]
fn a_streamed_run_summarises_as_a_kept_one() {
    let mut s = Scenario::default();
    s.timing.duration = 6.0;
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let cancel = CancelToken::new();
    let kept = experiment::run_task(&s, PlantKind::Rapier, &model, k, None, &cancel, None).unwrap();
    let mut none = adpsim::sim::Fanout(Vec::new());
    let streamed =
        experiment::run_task_streamed(&s, PlantKind::Rapier, &model, k, None, &cancel, &mut none)
            .unwrap();
    assert_eq!(streamed.result.record.rows(), 0, "no rows kept");
    assert_eq!(streamed.result.rows, kept.result.rows);
    let json = |sm: &Summary| {
        let mut v = serde_json::to_value(sm).unwrap();
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    assert_eq!(json(&streamed.summary), json(&kept.summary));
}

/// The paper's start pose with `q0[1]` moved by `k` units in the last place.
fn nudged(k: i64) -> Scenario {
    let mut s = Scenario::default();
    let q0 = s.robot.q0.as_mut().unwrap();
    q0[1] = f64::from_bits((q0[1].to_bits() as i64 + k) as u64);
    s
}

/// Regression: at the 1 kHz period the paper's default once had, starts one
/// unit in the last place from `q0` (a perturbation below any physical
/// meaning) ended, more often than not, with the learnt critic's gain past
/// what the sampled loop holds: the command flipped by 2–6 N·m every
/// period in steady contact, and the facts then moved (penetration up to
/// 7 % off the law on Rapier, extra lift-offs), while the default start
/// happened to be calm (docs/findings.md, "The untrained transient is
/// sensitive to round-off"). The facts are the scheme's only if every such
/// neighbour keeps them: at the default period each one here passes the
/// paper's checks, does not chatter, and lands on the same steady
/// penetration to 1e−5 of it (a fiftieth of the 0.5 % the law is held to).
#[test]
fn the_paper_facts_hold_for_starts_one_ulp_apart_without_chatter() {
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let mut pens = Vec::new();
        for k in [-3, -1, 2, 4] {
            let s = nudged(k);
            let model = adpsim::setup::load_model(&s).unwrap();
            let ke = adpsim::setup::optimal_gain(&s).unwrap();
            let sum = experiment::run_task(&s, kind, &model, ke, None, &CancelToken::new(), None)
                .unwrap()
                .summary;
            check_paper_facts(kind, &sum);
            assert!(
                sum.chattering_joints().is_empty(),
                "{kind:?}, q0[1] {k} ulp away: {:?}",
                sum.command_chatter_nm
            );
            pens.push(sum.steady_penetration_m.unwrap());
        }
        let (lo, hi) = pens
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((hi - lo) / lo < 1e-5, "{kind:?}: {pens:?}");
    }
}

/// The paper run's critic weights at its end (the weight log's last row,
/// `w0 … w{l−1}` after `t`), trained on the analytic plant.
fn trained_weights() -> Vec<f64> {
    let log = paper_run(PlantKind::Analytic).result.log;
    let w = log.names.len();
    log.values[log.values.len() - w + 1..].to_vec()
}

/// The joint angles of the paper's closed loop with the critic frozen at
/// `w` (`alpha_h = 0`) over the first 4 s, free motion (the reference
/// reaches the face at 4.202 s), on `kind` with `sets` (substeps); every
/// row `[q0, q1]`. Checks that the weights stayed at `w` bit for bit.
fn frozen_run(kind: PlantKind, w: &[f64], sets: &[&str]) -> Vec<[f64; 2]> {
    let sets: Vec<String> = ["critic.alpha_h=0", "timing.duration=4"]
        .iter()
        .chain(sets)
        .map(|s| s.to_string())
        .collect();
    let mut s = Scenario::from_toml_str("", &sets).unwrap();
    s.critic.w0 = InitialWeights::PerNode(w.to_vec());
    let model = adpsim::setup::load_model(&s).unwrap();
    let k = adpsim::setup::optimal_gain(&s).unwrap();
    let run = experiment::run_task(&s, kind, &model, k, None, &CancelToken::new(), None).unwrap();
    assert!(run.summary.completed, "{kind:?} {sets:?}");
    assert!(run.summary.contact_onset_s.is_none(), "{kind:?} {sets:?}");
    let log = &run.result.log;
    let cols = log.names.len();
    for row in log.values.chunks_exact(cols) {
        assert_eq!(
            &row[1..],
            w,
            "{kind:?} {sets:?}: the weights moved at t = {}",
            row[0]
        );
    }
    let rec = &run.result.record;
    let q0 = rec.column("q0").unwrap();
    let q1 = rec.column("q1").unwrap();
    q0.into_iter().zip(q1).map(|(a, b)| [a, b]).collect()
}

fn max_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| [(x[0] - y[0]).abs(), (x[1] - y[1]).abs()])
        .fold(0.0, f64::max)
}

/// Issue 14's judge for trajectories the loop is not sensitive to: with the
/// critic's weights frozen at trained values nothing in the loop learns, so
/// the closed loop's joint angles converge, as the plants' integrators are
/// refined, to one trajectory at the integrators' orders. Reference: the
/// analytic plant, RK4 at 32 substeps (h = 15.6 µs; its error, O(h⁴), is
/// far below every other here). Rapier's symplectic Euler, one solver
/// iteration per substep, is first order: halving h halves the error.
/// The analytic plant's `ode3` (Bogacki–Shampine) is third order: halving
/// h divides it by 8. Each ratio within 10 % of 2ᵖ (the next term's share
/// at these h; the open-loop test sees up to 15 % at 2 s), and closer to
/// 2ᵖ at the finest h than at the coarsest.
#[test]
fn with_frozen_trained_weights_the_plants_converge_at_their_integrators_orders() {
    let w = trained_weights();
    assert!(w.iter().any(|&v| v != 0.0));
    let reference = frozen_run(
        PlantKind::Analytic,
        &w,
        &["analytic.integrator=\"rk4\"", "analytic.substeps=32"],
    );
    let order = |kind, sets: &dyn Fn(usize) -> Vec<String>, subs: &[usize]| -> Vec<f64> {
        subs.iter()
            .map(|&n| {
                let sets = sets(n);
                let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
                max_diff(&frozen_run(kind, &w, &sets), &reference)
            })
            .collect()
    };
    let rapier = order(
        PlantKind::Rapier,
        &|n| {
            vec![
                format!("rapier.substeps={n}"),
                "rapier.solver_iterations=1".into(),
            ]
        },
        &[1, 2, 4, 8],
    );
    let ode3 = order(
        PlantKind::Analytic,
        &|n| vec![format!("analytic.substeps={n}")],
        &[1, 2, 4],
    );
    eprintln!("frozen weights, 4 s: max |Δq| Rapier h = 1/2 … 1/16 ms {rapier:?}, ode3 h = 1/2 … 1/8 ms {ode3:?} rad");
    for (errs, p) in [(&rapier, 1), (&ode3, 3)] {
        let want = f64::from(1 << p);
        let devs: Vec<f64> = errs
            .windows(2)
            .map(|e| (e[0] / e[1] / want - 1.0).abs())
            .collect();
        for (i, d) in devs.iter().enumerate() {
            assert!(
                *d < 0.1,
                "order {p}: ratio {} at step {i} ({errs:?})",
                errs[i] / errs[i + 1]
            );
        }
        // The next term's share shrinks with h; a difference between the
        // plants' models, which no refinement removes, takes a growing
        // share (0.1 % more mass on one Rapier link: ratios 2.04, 2.08,
        // 2.18). 1 %: round-off, ~1e−15 rad, on the smallest error here.
        assert!(
            devs[devs.len() - 1] <= devs[0] + 0.01,
            "order {p}: the ratios leave 2^{p} as h shrinks: {devs:?} ({errs:?})"
        );
    }
}
