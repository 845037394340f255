//! The integration step a plant needs, from the model: the arm linearised
//! about its start pose with the torque held (as a plant holds it over a
//! control period), its eigenvalues, and the longest step each integrator
//! keeps stable on them.
//!
//! With the torque held, the controller's gains do not enter a plant's
//! step: what makes the integration stiff is the arm's own dynamics — the
//! joints' viscous damping against a light link's inertia, gravity's
//! stiffness, and the surface's stiffness and damping seen through the
//! tip — all of them scaled by `M(q)⁻¹`. Linearised at rest (`q̇ = 0`, where
//! the velocity products vanish) about `q`:
//!
//! ```text
//! ẏ = A y,   A = [ 0            I           ]
//!                [ −M⁻¹(K_g+K_c)  −M⁻¹(D+D_c) ]
//! ```
//!
//! with `K_g = ∂G/∂q` (central differences of the gravity torques), `D`
//! the joints' damping, and the surface's law seen along the normal at the
//! tip, `K_c = G_E J_nᵀ J_n`, `D_c = C_E J_nᵀ J_n`, `J_n = nᵀ J_p`.
//! An explicit Runge–Kutta step `h` is stable on a mode `λ` where
//! `|R(h λ)| ≤ 1`, `R` the method's stability function
//! ([`stability_function`]).

use super::integrator::Tableau;
use super::{PlantConfig, PlantError};
use crate::model::{self, Data, Model};
use nalgebra::{Complex, DMatrix, Vector3};

/// The margin kept below the longest stable step: the linearisation holds
/// at the start pose, and the arm's inertia and gravity stiffness change
/// as it moves (a factor of two in `|λ|` over the workspace is allowed for).
pub const STEP_MARGIN: f64 = 0.5;

/// The most substeps a plant takes per control period before the step is
/// refused as too costly.
pub const MAX_SUBSTEPS: usize = 10_000;

/// The linearised arm's modes at a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// Eigenvalues of `A` (2n), 1/s.
    pub eigenvalues: Vec<Complex<f64>>,
    /// The highest undamped natural frequency, `max √eig(M⁻¹(K_g + K_c))`
    /// over the stiffening modes, rad/s.
    pub natural_frequency: f64,
    /// The fastest damping rate, `max eig(M⁻¹(D + D_c))`, 1/s.
    pub damping_rate: f64,
    /// The highest natural frequency of gravity's stiffness alone,
    /// `max √eig(M⁻¹ K_g)`, rad/s: what an integrator that treats damping
    /// and contact implicitly (Rapier's) is left with explicitly.
    pub gravity_frequency: f64,
}

/// The stability function `R(z) = 1 + z bᵀ (I − z A)⁻¹ 𝟙` of an explicit
/// method: one step of `ẏ = λ y` multiplies `y` by `R(h λ)`.
pub fn stability_function(t: &Tableau, z: Complex<f64>) -> Complex<f64> {
    let s = t.stages;
    let mut g = vec![Complex::new(1.0, 0.0); s];
    for i in 0..s {
        let mut acc = Complex::new(0.0, 0.0);
        for (j, gj) in g.iter().enumerate().take(i) {
            acc += gj * t.a[i * s + j];
        }
        g[i] = Complex::new(1.0, 0.0) + z * acc;
    }
    let sum: Complex<f64> = g.iter().zip(t.b).map(|(gi, b)| gi * (b / t.b_den)).sum();
    Complex::new(1.0, 0.0) + z * sum
}

/// The longest step `h` for which `|R(h' λ)| ≤ 1` for every `h' ≤ h`, s:
/// infinite for `λ = 0` and for growing modes (`Re λ > 0`, an arm falling
/// under gravity, which no step makes decay).
pub fn stable_step(t: &Tableau, lambda: Complex<f64>) -> f64 {
    let r = lambda.norm();
    if r == 0.0 || lambda.re > 0.0 {
        return f64::INFINITY;
    }
    let unit = lambda / r;
    // Explicit methods' regions end within |z| ≤ 2 s (s stages); scan the
    // ray in steps of 1 % then bisect the first crossing.
    let stable = |x: f64| stability_function(t, unit * x).norm() <= 1.0 + 1e-12;
    let top = 2.0 * t.stages as f64 + 1.0;
    let mut lo = 0.0;
    let mut x = 0.01;
    while x <= top && stable(x) {
        lo = x;
        x += 0.01;
    }
    let mut hi = x;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo / r
}

/// The linearised arm's modes about `q` at rest, the surface (if any) seen
/// at the tip as if in contact.
pub fn modes(model: &Model, cfg: &PlantConfig, q: &[f64]) -> Modes {
    let n = model.dof();
    let mut data = Data::new(model);
    let mass = model::crba(model, &mut data, q).clone();
    // K_g = ∂G/∂q by central differences; G is smooth (sines of q).
    let mut kg = DMatrix::zeros(n, n);
    let mut qp = q.to_vec();
    for j in 0..n {
        let h = 1e-6 * (1.0 + q[j].abs());
        qp[j] = q[j] + h;
        let gp = model::gravity_torques(model, &mut data, &qp).clone();
        qp[j] = q[j] - h;
        let gm = model::gravity_torques(model, &mut data, &qp).clone();
        qp[j] = q[j];
        kg.set_column(j, &((gp - gm) / (2.0 * h)));
    }
    let kg_alone = kg.clone();
    let mut damp = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        n,
        (0..n).map(|i| cfg.joint_damping(model, i)),
    ));
    if let Some(s) = &cfg.surface {
        model::ee_jacobian(model, &mut data, q);
        let normal = Vector3::from(s.normal).normalize();
        let jn = normal.transpose() * &data.jacobian;
        let jj = jn.transpose() * &jn;
        kg += &jj * s.stiffness;
        damp += &jj * s.damping;
    }
    // The mass matrix is positive definite for a physical arm; its inverse
    // through Cholesky, or, failing that, no modes to judge.
    let Some(chol) = mass.clone().cholesky() else {
        return Modes {
            eigenvalues: Vec::new(),
            natural_frequency: f64::INFINITY,
            damping_rate: f64::INFINITY,
            gravity_frequency: f64::INFINITY,
        };
    };
    let minv_k = chol.solve(&kg);
    let minv_d = chol.solve(&damp);
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = -minv_k[(i, j)];
            a[(n + i, n + j)] = -minv_d[(i, j)];
        }
    }
    let spectral = |m: &DMatrix<f64>| {
        m.clone()
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(0.0, f64::max)
    };
    Modes {
        eigenvalues: a.complex_eigenvalues().iter().copied().collect(),
        natural_frequency: spectral(&minv_k).max(0.0).sqrt(),
        damping_rate: spectral(&minv_d),
        gravity_frequency: spectral(&chol.solve(&kg_alone)).max(0.0).sqrt(),
    }
}

/// The longest stable step of `t` over `modes`, s (infinite when no mode
/// limits it).
pub fn longest_stable_step(t: &Tableau, modes: &Modes) -> f64 {
    modes
        .eigenvalues
        .iter()
        .map(|&l| stable_step(t, l))
        .fold(f64::INFINITY, f64::min)
}

/// The fewest substeps per control period `period` whose step is within
/// [`STEP_MARGIN`] of the longest stable step `h_max`: 1 when `h_max` is
/// infinite.
pub fn substeps_for(period: f64, h_max: f64) -> usize {
    let need = period / (STEP_MARGIN * h_max);
    if need <= 1.0 {
        1
    } else if need.is_finite() && need < MAX_SUBSTEPS as f64 {
        need.ceil() as usize
    } else {
        usize::MAX
    }
}

/// The integration step a plant takes, and why: `summary.json`'s and
/// `provenance.json`'s `plant_step`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepChoice {
    /// Substeps per control period.
    pub substeps: usize,
    /// The step, `control_period / substeps`, s.
    pub step_s: f64,
    /// Whether the count was chosen from the model (the setting left out).
    pub automatic: bool,
    /// The longest stable step of the arm linearised at its start pose, s;
    /// absent when no mode limits it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub longest_stable_step_s: Option<f64>,
    /// The highest undamped natural frequency at the start pose, rad/s
    /// ([`Modes::natural_frequency`]).
    pub natural_frequency_rad_s: f64,
    /// The fastest damping rate at the start pose, 1/s
    /// ([`Modes::damping_rate`]).
    pub damping_rate_per_s: f64,
    /// Whether the step is within the longest stable step (a set count
    /// may not be; the automatic one always is).
    pub stable: bool,
}

impl StepChoice {
    /// The choice for `key` (a plant's substeps setting, `set` its value if
    /// given) at `period`, with `h_max` the longest stable step over `modes`.
    ///
    /// Errors: [`PlantError::Unstable`] when the setting is left out and no
    /// count up to [`MAX_SUBSTEPS`] keeps the step within [`STEP_MARGIN`].
    pub fn new(
        key: &'static str,
        set: Option<usize>,
        period: f64,
        h_max: f64,
        modes: &Modes,
    ) -> Result<StepChoice, PlantError> {
        let substeps = match set {
            Some(k) => k,
            None => match substeps_for(period, h_max) {
                usize::MAX => {
                    return Err(PlantError::Unstable {
                        key,
                        step_s: STEP_MARGIN * h_max,
                        period_s: period,
                        max: MAX_SUBSTEPS,
                        period_max_s: STEP_MARGIN * h_max * MAX_SUBSTEPS as f64,
                        why: format!(
                        "natural frequency {:.3e} rad/s, damping rate {:.3e} 1/s at the start pose",
                        modes.natural_frequency, modes.damping_rate
                    ),
                    })
                }
                k => k,
            },
        };
        let step = period / substeps as f64;
        Ok(StepChoice {
            substeps,
            step_s: step,
            automatic: set.is_none(),
            longest_stable_step_s: h_max.is_finite().then_some(h_max),
            natural_frequency_rad_s: modes.natural_frequency,
            damping_rate_per_s: modes.damping_rate,
            stable: step <= h_max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::integrator::{ODE3, RK4};
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs()
    }

    /// `R(z)` is the truncated exponential for RK4 (`Σ_{k≤4} z^k/k!`) and
    /// for any 3-stage 3rd-order method (`Σ_{k≤3} z^k/k!`).
    #[test]
    fn stability_functions_are_the_truncated_exponentials() {
        for z in [
            Complex::new(-0.7, 0.3),
            Complex::new(0.2, -1.9),
            Complex::new(-2.5, 0.0),
        ] {
            let taylor = |order: u32| {
                let mut term = Complex::new(1.0, 0.0);
                let mut sum = term;
                for k in 1..=order {
                    term = term * z / k as f64;
                    sum += term;
                }
                sum
            };
            assert!((stability_function(&RK4, z) - taylor(4)).norm() < 1e-14);
            assert!((stability_function(&ODE3, z) - taylor(3)).norm() < 1e-14);
        }
    }

    /// The known boundaries: on the negative real axis RK4 is stable to
    /// |z| = 2.7853, a 3rd-order 3-stage method to 2.5127; on the imaginary
    /// axis RK4 to 2√2 and ode3 to √3 (where `|R(iy)|² = 1 − y⁴/12 + y⁶/36`).
    #[test]
    fn stable_steps_meet_the_known_boundaries() {
        let neg = Complex::new(-1000.0, 0.0);
        let im = Complex::new(0.0, 1000.0);
        assert!(close(stable_step(&RK4, neg), 2.785_293_563e-3, 1e-6));
        assert!(close(stable_step(&ODE3, neg), 2.512_745_327e-3, 1e-6));
        assert!(close(stable_step(&RK4, im), 8f64.sqrt() * 1e-3, 1e-6));
        assert!(close(stable_step(&ODE3, im), 3f64.sqrt() * 1e-3, 1e-6));
        assert_eq!(stable_step(&RK4, Complex::new(3.0, 1.0)), f64::INFINITY);
        assert_eq!(stable_step(&RK4, Complex::new(0.0, 0.0)), f64::INFINITY);
    }

    #[test]
    fn substeps_keep_the_margin() {
        assert_eq!(substeps_for(1e-3, f64::INFINITY), 1);
        assert_eq!(substeps_for(1e-3, 2e-3), 1);
        assert_eq!(substeps_for(1e-3, 1.9e-3), 2);
        assert_eq!(substeps_for(1e-3, 1e-4), 20);
        assert_eq!(substeps_for(1.0, 1e-9), usize::MAX);
    }
}
