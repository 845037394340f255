//! The probing episode and policy iteration (12)–(14) end to end on the
//! analytic plant, and the interval data (12) on a hand-made record.

use adpsim::analysis::interval_data;
use adpsim::control::admittance::pi::policy_iteration;
use adpsim::control::admittance::{Coordinates, LearningConfig};
use adpsim::control::TaskFrame;
use adpsim::experiment::learn_gain;
use adpsim::plant::PlantKind;
use adpsim::scenario::Scenario;
use adpsim::setup::Setup;
use adpsim::sim::{self, CancelToken, Record};
use nalgebra::DMatrix;

/// The control period of the default scenario and of the hand-made records, s.
const DT: f64 = 1e-3;

/// `interval_data` on the paper's wall (the world frame).
fn on_the_wall(
    rec: &Record,
    learning: &LearningConfig,
    coords: Coordinates,
) -> Result<
    (adpsim::control::admittance::pi::IntervalData, Option<f64>),
    adpsim::analysis::AnalysisError,
> {
    // The record's own period: the paper's probing episode runs at the
    // scenario's, the synthetic records below at `DT`.
    let t = rec.column("t").unwrap();
    let dt = if t.len() > 1 { t[1] - t[0] } else { DT };
    interval_data(rec, learning, dt, coords, &TaskFrame::world())
}

fn max_abs_diff(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).abs().max((a[1] - b[1]).abs())
}

/// The probing episode's record on the analytic plant (the paper's scene).
fn probing_record(s: &Scenario) -> Record {
    let model = adpsim::setup::load_model(s).unwrap();
    let (mut plant, mut ctrl, opts) =
        Setup::probing(s, PlantKind::Analytic, &model, &CancelToken::new()).unwrap();
    let run = sim::run(plant.as_mut(), ctrl.as_controller(), &opts);
    assert!(run.completed);
    run.record
}

/// Why the learnt gain should be `K_e^opt`, and to what precision, on data
/// where the design model holds exactly.
///
/// In `ξ = [x − x0, x_d]` the analytic plant's surface (48) *is* the design
/// model (6), `C_E ξ̇1 = −G_E ξ1 − F`, wherever the force is not clipped by
/// (48)'s `max(0, ·)` (the surface never pulls); and `ξ2 = x_d` obeys
/// `ẋ_d = U_d x_d` exactly. The policy iteration is off-policy (the probe's
/// input does not matter), so on such data it returns `K_e^opt` up to the
/// error of the integrals of (12): the trapezoid rule on the 0.5 ms control
/// steps, whose relative error for the fastest part of the signal (the
/// 3.3 Hz probe) is `(ω dt)²/12 ≈ 1e−5`, and ode3's at that step, far
/// smaller. 1e−4 (against
/// |K| ≈ 0.4–0.7) bounds it.
///
/// The shift by the true `x0` and the removal of intervals whose ends read
/// a clipped force (`F = 0` while in contact) are done here on the record,
/// so this checks plant → probing → interval data → policy iteration where
/// the answer is known exactly.
#[test]
fn probing_data_give_k_opt_where_the_surface_law_is_the_design_model() {
    let s = Scenario::default();
    let d = adpsim::setup::design(&s);
    let k_opt = adpsim::setup::optimal_gain(&s).unwrap();
    let mut rec = probing_record(&s);
    let (xi, fi, ci) = (
        rec.require("x").unwrap(),
        rec.require("fx").unwrap(),
        rec.require("contact").unwrap(),
    );
    let w = rec.names.len();
    let mut clipped = 0;
    for row in rec.values.chunks_exact_mut(w) {
        row[xi] -= s.surface.x0;
        if row[ci] > 0.5 && row[fi] == 0.0 {
            row[ci] = 0.0;
            clipped += 1;
        }
    }
    // Absolute coordinates of the shifted record: ξ1 = x − x0.
    let (data, _) = on_the_wall(&rec, &s.learning, Coordinates::Absolute).unwrap();
    let pi = policy_iteration(&data, &d.q_e(), &d.r_e(), &DMatrix::zeros(1, 2), 1e-8, 50).unwrap();
    let k = [pi.k[(0, 0)], pi.k[(0, 1)]];
    let err = max_abs_diff(k, k_opt);
    eprintln!(
        "exact data: K = {k:?}, max |K − K_opt| = {err:.2e}; {} intervals, {clipped} clipped rows",
        data.intervals()
    );
    assert!(err < 1e-4, "K = {k:?} vs K_opt = {k_opt:?}");
    // And P, the critic of (14), is the ARE's (11), to the same precision
    // relative to its largest entry.
    let p_opt = d.optimal_gain().unwrap().p;
    let perr = (&pi.p - &p_opt).amax();
    assert!(
        perr < 1e-4 * p_opt.amax(),
        "P = {} vs P_opt = {p_opt}",
        pi.p
    );
    // Clipping happens (the arm leaves faster than the surface relaxes at
    // the first touches), so the removal above is not vacuous.
    assert!(clipped > 0);
}

/// `learn_gain` in contact coordinates on the analytic plant: within 1e−3 of
/// `K_e^opt`. Regression test for a bug: `interval_data` once kept
/// intervals whose ends read contact but whose force was clipped to 0 by
/// (48)'s `max(0, ·)` (60 of 15 834 contact rows in this episode, at the
/// first touches, where the probe pulls the arm out faster than the surface
/// relaxes); there the linear law the fit assumes is off by the size of
/// the contact force itself, and K_e2 was 4.4e−3 off. With them dropped,
/// what is left is the first-contact offset `x0 − x̂0` (at most one
/// period's travel, 53 µm here), worth ~9e−4.
#[test]
fn probing_learns_k_opt_to_1e_3_in_contact_coordinates() {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k_opt = adpsim::setup::optimal_gain(&s).unwrap();
    let (g, _) = learn_gain(
        &s,
        PlantKind::Analytic,
        &model,
        Coordinates::Contact,
        &CancelToken::new(),
    )
    .unwrap();
    assert!(
        max_abs_diff(g.k, k_opt) < 1e-3,
        "K_e^pro = {:?} vs {k_opt:?}",
        g.k
    );
}

/// What `learn_gain` in contact coordinates does achieve. The shift by
/// `x̂0` removes the affine term `G_E x0` (which costs 0.66 in absolute
/// coordinates, below); what is left are two model violations, each a
/// small fraction of the data: the first-contact offset `x0 − x̂0`, at most
/// one period's travel `|ẋ| dt` (checked), relative to a penetration that
/// grows to 30+ mm; and the clipped-force rows (0.4 % of the contact rows,
/// with a residual of the size of the force). Each biases the fit by
/// (fraction of data) × (relative residual) ≲ a few 1e−3, so 1e−2 is the
/// bound — still 60 times below the absolute-coordinates error.
#[test]
fn probing_learns_k_opt_in_contact_coordinates_on_the_analytic_plant() {
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k_opt = adpsim::setup::optimal_gain(&s).unwrap();
    let (g, run) = learn_gain(
        &s,
        PlantKind::Analytic,
        &model,
        Coordinates::Contact,
        &CancelToken::new(),
    )
    .unwrap();
    let err = max_abs_diff(g.k, k_opt);
    eprintln!(
        "K_e^pro (contact) = {:?}, K_e^opt = {k_opt:?}, max |Δ| = {err:.2e}; {} intervals, {} iterations, x̂0 = {:?}",
        g.k, g.intervals, g.iterations, g.first_contact_x
    );
    assert!(err < 1e-2, "K_e^pro = {:?} vs K_e^opt = {k_opt:?}", g.k);
    assert_eq!(g.distance_to_opt, err);
    assert_eq!((g.rank, g.rank_needed), (5, 5));
    // The first-contact offset is within one period's travel.
    let x0_hat = g.first_contact_x.unwrap();
    let vx = run.record.column("vx").unwrap();
    let vmax = vx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let offset = s.surface.x0 - x0_hat;
    assert!(
        (0.0..=vmax * s.timing.control_period).contains(&offset),
        "x0 − x̂0 = {offset} vs |ẋ| dt = {}",
        vmax * s.timing.control_period
    );
    // Most of the episode after the first contact (at 4.2 s) is used.
    let after_contact = s.learning.duration - 4.2;
    assert!(
        g.intervals as f64 > 0.8 * after_contact / s.learning.sample_period,
        "{}",
        g.intervals
    );
}

#[test]
fn probing_in_absolute_coordinates_misses_k_opt() {
    // In ξ = [x, x_d] the surface law carries the affine term G_E x0
    // (x0 = 36.7 mm, of the order of the penetration itself), which no
    // linear gain represents: the paper's literal scheme learns something
    // else. More than 0.1 away (a quarter of |K_e1|) is far, not noise.
    let s = Scenario::default();
    let model = adpsim::setup::load_model(&s).unwrap();
    let k_opt = adpsim::setup::optimal_gain(&s).unwrap();
    let (g, _) = learn_gain(
        &s,
        PlantKind::Analytic,
        &model,
        Coordinates::Absolute,
        &CancelToken::new(),
    )
    .unwrap();
    let err = max_abs_diff(g.k, k_opt);
    eprintln!(
        "K_e^pro (absolute) = {:?}, K_e^opt = {k_opt:?}, max |Δ| = {err:.3}",
        g.k
    );
    assert!(err > 0.1, "K_e^pro = {:?} vs K_e^opt = {k_opt:?}", g.k);
}

// ------------------------------------------------------ interval data ----

/// A record of `rows` rows with columns t, x, x_d, fx, contact, and the
/// contact flag given per row.
fn record(rows: usize, contact: impl Fn(usize) -> bool) -> Record {
    let names = ["t", "x", "x_d", "fx", "contact"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut values = Vec::new();
    for k in 0..rows {
        let t = k as f64 * DT;
        values.extend([
            t,
            x_of(k),
            0.3 * (-0.5 * t).exp(),
            0.01 + 1e-4 * k as f64,
            if contact(k) { 1.0 } else { 0.0 },
        ]);
    }
    Record { names, values }
}

fn x_of(k: usize) -> f64 {
    0.04 - 1e-4 * k as f64 + 1e-6 * (k as f64).powi(2)
}

fn learning(fine: bool) -> LearningConfig {
    LearningConfig {
        sample_period: 0.01,
        fine_integration: fine,
        ..LearningConfig::default()
    }
}

/// Contact from row 20; lost at rows 60–62 (so the interval [50, 60] ends
/// and [60, 70] starts off contact); lost at rows 73–74 inside [70, 80],
/// whose ends both read contact (an interval the linear law does not hold
/// over, so it is skipped too).
fn contact_pattern(k: usize) -> bool {
    k >= 20 && !(60..63).contains(&k) && !(73..75).contains(&k)
}

#[test]
fn interval_data_counts_intervals_from_first_contact_and_skips_lost_ends() {
    let rec = record(100, contact_pattern);
    let (data, x0_hat) = on_the_wall(&rec, &learning(true), Coordinates::Contact).unwrap();
    // The first row that reads contact.
    assert_eq!(x0_hat, Some(x_of(20)));
    // Intervals of 10 rows from row 20: [20,30] [30,40] [40,50] used;
    // [50,60] and [60,70] skipped (an end off contact); [70,80] skipped (off
    // contact inside); [80,90] used; [90,100] does not fit in 100 rows.
    // Four in all.
    assert_eq!(data.intervals(), 4);
    assert_eq!((data.n, data.m), (2, 1));
    // The first interval by hand, in contact coordinates ξ = [x − x̂0, x_d]:
    // δ = ξ̄(t30) − ξ̄(t20), ξ̄ = [ξ1², ξ1ξ2, ξ2²]; the integrals by the
    // trapezoid rule over rows 20..=30 at h = dt.
    let xi = |k: usize| {
        let t = k as f64 * DT;
        [x_of(k) - x_of(20), 0.3 * (-0.5 * t).exp()]
    };
    let f = |k: usize| 0.01 + 1e-4 * k as f64;
    let bar = |v: [f64; 2]| [v[0] * v[0], v[0] * v[1], v[1] * v[1]];
    let (b0, b1) = (bar(xi(20)), bar(xi(30)));
    let mut ixx = [0.0; 4];
    let mut ixu = [0.0; 2];
    for k in 20..=30 {
        let w = if k == 20 || k == 30 { 0.5 * DT } else { DT };
        let v = xi(k);
        for i in 0..2 {
            for j in 0..2 {
                ixx[i * 2 + j] += w * v[i] * v[j];
            }
            ixu[i] += w * v[i] * f(k);
        }
    }
    // Sums of 11 terms: round-off ≤ ~1e−15 of the largest entry.
    let close = |a: &[f64], b: &[f64]| {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-13 * scale)
    };
    let delta: Vec<f64> = (0..3).map(|i| b1[i] - b0[i]).collect();
    assert!(
        close(&data.delta_xx[..3], &delta),
        "{:?} vs {delta:?}",
        &data.delta_xx[..3]
    );
    assert!(
        close(&data.i_xx[..4], &ixx),
        "{:?} vs {ixx:?}",
        &data.i_xx[..4]
    );
    assert!(
        close(&data.i_xu[..2], &ixu),
        "{:?} vs {ixu:?}",
        &data.i_xu[..2]
    );
    // The fourth interval is [80, 90] (after the three skipped ones).
    let xi4 = |k: usize| x_of(k) - x_of(20);
    let d4 = xi4(90) * xi4(90) - xi4(80) * xi4(80);
    assert!((data.delta_xx[9] - d4).abs() < 1e-13 * d4.abs().max(1e-12));
}

#[test]
fn interval_data_in_absolute_coordinates_and_with_end_samples_only() {
    let rec = record(100, contact_pattern);
    let (data, x0_hat) = on_the_wall(&rec, &learning(false), Coordinates::Absolute).unwrap();
    assert_eq!(x0_hat, Some(x_of(20)));
    assert_eq!(data.intervals(), 4);
    // Absolute: ξ1 = x. End samples only: the trapezoid over [t20, t30] is
    // ½ · 10 dt · (v(t20) + v(t30)).
    let v = |k: usize| [x_of(k), 0.3 * (-0.5 * k as f64 * DT).exp()];
    let h = 10.0 * DT;
    let i11 = 0.5 * h * (v(20)[0] * v(20)[0] + v(30)[0] * v(30)[0]);
    let i1u = 0.5 * h * (v(20)[0] * (0.01 + 20e-4) + v(30)[0] * (0.01 + 30e-4));
    assert!(
        (data.i_xx[0] - i11).abs() < 1e-15 * i11,
        "{} vs {i11}",
        data.i_xx[0]
    );
    assert!(
        (data.i_xu[0] - i1u).abs() < 1e-15 * i1u,
        "{} vs {i1u}",
        data.i_xu[0]
    );
    let d = v(30)[0] * v(30)[0] - v(20)[0] * v(20)[0];
    assert!((data.delta_xx[0] - d).abs() < 1e-15 * d.abs());
}

#[test]
fn interval_data_without_contact_is_empty() {
    let rec = record(100, |_| false);
    let (data, x0_hat) = on_the_wall(&rec, &learning(true), Coordinates::Contact).unwrap();
    assert_eq!(x0_hat, None);
    assert_eq!(data.intervals(), 0);
    // A record without the columns names the missing one.
    let bad = Record {
        names: vec!["t".into(), "x".into()],
        values: vec![0.0, 0.0],
    };
    let err = on_the_wall(&bad, &learning(true), Coordinates::Contact).unwrap_err();
    assert!(err.to_string().contains("x_d"), "{err}");
}

#[test]
fn interval_data_skips_intervals_where_the_force_is_clipped() {
    // In contact but not pushed (F = 0 where law (48)'s max(0, ·) clips):
    // the linear law does not hold there, so [40, 50] is skipped.
    let mut rec = record(100, |k| k >= 20);
    let w = rec.names.len();
    let fx = rec.require("fx").unwrap();
    rec.values[45 * w + fx] = 0.0;
    let (data, _) = on_the_wall(&rec, &learning(true), Coordinates::Contact).unwrap();
    // [20,30] … [80,90]: seven intervals, less the clipped one.
    assert_eq!(data.intervals(), 6);
}

/// On a turned face the probing episode and the fit work along the face's
/// normal: `x` is `(p − o)·n`, `F` is `F·n`. The table (normal +z) and the
/// tilted wall then learn `K_e^opt` in contact coordinates to 1e−3 on both
/// plants, as the paper's wall does (the same first-contact offset bounds
/// it), and `x̂0` is the face's normal coordinate less at most one period's
/// travel along `n`. Reading world `x` instead (the tip moves along the
/// table, not into it), the fit has no contact law to find.
#[test]
fn probing_learns_k_opt_along_a_turned_faces_normal() {
    for file in ["arm7_table.toml", "arm7_wall.toml"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(file);
        let s = Scenario::load(Some(&path), &[]).unwrap();
        let model = adpsim::setup::load_model(&s).unwrap();
        let k_opt = adpsim::setup::optimal_gain(&s).unwrap();
        let frame = adpsim::setup::task_frame(&s);
        let face = frame.coords(&nalgebra::Vector3::from(s.surface.point.unwrap()))[0];
        for kind in [PlantKind::Analytic, PlantKind::Rapier] {
            let what = format!("{file} on {}", kind.as_str());
            let (g, run) =
                learn_gain(&s, kind, &model, Coordinates::Contact, &CancelToken::new()).unwrap();
            assert!(
                max_abs_diff(g.k, k_opt) < 1e-3,
                "{what}: K_e^pro = {:?} vs {k_opt:?}",
                g.k
            );
            assert_eq!((g.rank, g.rank_needed), (5, 5), "{what}");
            let c = |n: &str| run.record.column(n).unwrap();
            let (vx, vy, vz) = (c("vx"), c("vy"), c("vz"));
            let vmax = (0..vx.len()).fold(0.0f64, |m, i| {
                let v = nalgebra::Vector3::new(vx[i], vy[i], vz[i]);
                m.max(frame.components(&v)[0].abs())
            });
            let offset = face - g.first_contact_x.unwrap();
            assert!(
                (0.0..=vmax * s.timing.control_period).contains(&offset),
                "{what}: x0 − x̂0 = {offset} vs |ẋ·n| dt = {}",
                vmax * s.timing.control_period
            );
        }
    }
}
