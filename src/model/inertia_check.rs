//! Is a link's inertia tensor one a rigid body can have? The checks MuJoCo
//! makes when it compiles a model, made on every URDF `<inertial>`, and
//! its `balanceinertia` repair (`robot.balance_inertia`).
//!
//! A rigid body's rotational inertia about its centre of mass has
//! principal moments (the tensor's eigenvalues: a tensor written with
//! products of inertia is judged in its principal frame) that are
//!
//! - not negative, and positive for the link a moving joint carries (a
//!   moment of 0 about its axis would make the mass matrix singular), and
//! - a triangle: `λ_i + λ_j ≥ λ_k` for every permutation, since with the
//!   density `ρ ≥ 0` and the principal axes `x_k`,
//!   `λ_i + λ_j − λ_k = 2 ∫ ρ x_k² dV ≥ 0`.
//!
//! Both are judged to [`RELATIVE_TOLERANCE`] of the moments' sum plus
//! [`MIN_MOMENT`] (MuJoCo's `mjMINVAL`), so that values printed to six
//! significant digits, as URDF exporters do, and the eigen-solver's
//! round-off pass. The zero tensor (a point mass, or no `<inertial>`)
//! passes, except on a moving joint's own link.
//!
//! The repair ([`nearest_physical`]) is the physical tensor nearest in the
//! Frobenius norm: the principal moments projected onto the set that
//! passes (each at least a small floor, none above the sum of the other
//! two) in the principal frame, rotated back. (The nearest symmetric
//! matrix whose spectrum lies in a permutation-invariant convex set keeps
//! the eigenvectors, so projecting the moments is the whole problem.)

use super::ModelError;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::cell::RefCell;
use std::fmt;

/// The round-off allowance, as a fraction of the sum of the absolute
/// principal moments: a value printed with six significant digits is off
/// by up to half a unit of its sixth digit, 5·10⁻⁶ of itself, so a thin
/// plate (`λ1 + λ2 = λ3` exactly) written that way passes whichever way
/// its three values were rounded.
pub const RELATIVE_TOLERANCE: f64 = 1e-5;

/// The smallest principal moment a moving joint's own link may have, and
/// the absolute part of the allowance, kg·m² (MuJoCo's `mjMINVAL`).
pub const MIN_MOMENT: f64 = 1e-15;

/// A link off the chain, or welded to the world, is of negligible mass
/// below this fraction of the mass the chain's joints move (every link
/// below the first moving joint): a non-physical inertia there is warned
/// about, not refused.
pub const NEGLIGIBLE_MASS_FRACTION: f64 = 1e-3;

/// What is wrong with a tensor, with its principal moments (ascending),
/// kg·m².
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "flaw", rename_all = "snake_case")]
pub enum InertiaFlaw {
    /// A moment is not positive (`definite`: the link a moving joint
    /// carries, which needs all three above [`MIN_MOMENT`]) or is
    /// negative (any other link).
    NotPositive {
        /// The principal moments, ascending, kg·m².
        moments: [f64; 3],
        /// Whether all three had to be positive.
        definite: bool,
    },
    /// The largest moment exceeds the sum of the other two.
    Triangle {
        /// The principal moments, ascending, kg·m².
        moments: [f64; 3],
    },
}

impl InertiaFlaw {
    /// The principal moments, ascending, kg·m².
    pub fn moments(&self) -> [f64; 3] {
        match *self {
            InertiaFlaw::NotPositive { moments, .. } | InertiaFlaw::Triangle { moments } => moments,
        }
    }
}

impl fmt::Display for InertiaFlaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b, c] = self.moments();
        write!(f, "principal moments {} kg·m² ", list(&[a, b, c]))?;
        match self {
            InertiaFlaw::NotPositive { definite: true, .. } => f.write_str(
                "are not all positive (the link a moving joint carries needs a positive-definite inertia)",
            ),
            InertiaFlaw::NotPositive { .. } => {
                f.write_str("include a negative one (not positive semi-definite)")
            }
            InertiaFlaw::Triangle { .. } => write!(
                f,
                "break the triangle inequality ({} + {} < {})",
                num(a),
                num(b),
                num(c)
            ),
        }
    }
}

/// The principal moments of a symmetric tensor, ascending.
pub fn principal_moments(tensor: &Matrix3<f64>) -> [f64; 3] {
    let mut e: [f64; 3] = tensor.symmetric_eigenvalues().into();
    e.sort_by(f64::total_cmp);
    e
}

/// The round-off allowance for moments `m`, kg·m².
fn tolerance(m: &[f64; 3]) -> f64 {
    RELATIVE_TOLERANCE * m.iter().map(|v| v.abs()).sum::<f64>() + MIN_MOMENT
}

/// Check a symmetric, finite tensor about the centre of mass. `definite`:
/// every moment must exceed [`MIN_MOMENT`] (the link a moving joint
/// carries); otherwise none may be negative.
pub fn check(tensor: &Matrix3<f64>, definite: bool) -> Result<(), InertiaFlaw> {
    let moments = principal_moments(tensor);
    let tol = tolerance(&moments);
    let [a, b, c] = moments;
    if (definite && a <= MIN_MOMENT) || a < -tol {
        return Err(InertiaFlaw::NotPositive { moments, definite });
    }
    // Ascending, so `a + b ≥ c` is the only one of the three that can fail.
    if a + b < c - tol {
        return Err(InertiaFlaw::Triangle { moments });
    }
    Ok(())
}

/// The physical tensor nearest `tensor` in the Frobenius norm (see the
/// module's text): principal moments each at least `floor(λ)` =
/// [`RELATIVE_TOLERANCE`] × (the sum of their absolute values) +
/// [`MIN_MOMENT`] (so the result passes [`check`] with `definite`) and
/// none above the sum of the other two; with its principal moments
/// before and after, ascending.
pub fn nearest_physical(tensor: &Matrix3<f64>) -> (Matrix3<f64>, [f64; 3], [f64; 3]) {
    let eig = tensor.symmetric_eigen();
    let before: [f64; 3] = eig.eigenvalues.into();
    // Twice the allowance: the rotation back adds round-off of its own.
    let floor = 2.0 * tolerance(&before);
    let after = project_moments(Vector3::from(before), floor);
    let repaired = eig.eigenvectors * Matrix3::from_diagonal(&after) * eig.eigenvectors.transpose();
    // Symmetric to the bit, as a URDF tensor is.
    let repaired = (repaired + repaired.transpose()) * 0.5;
    let sorted = |v: [f64; 3]| {
        let mut v = v;
        v.sort_by(f64::total_cmp);
        v
    };
    (repaired, sorted(before), sorted(after.into()))
}

/// Euclidean projection of `y` onto `{x : x_i ≥ floor, x_i + x_j ≥ x_k}`,
/// by active sets: the projection onto the affine hull of each
/// independent set of at most three constraints, the nearest one that is
/// feasible. (The true projection is one of them: the projection onto the
/// face it lies in; every feasible candidate is at least as far.)
fn project_moments(y: Vector3<f64>, floor: f64) -> Vector3<f64> {
    let rows: [(Vector3<f64>, f64); 6] = [
        (Vector3::new(1.0, 0.0, 0.0), floor),
        (Vector3::new(0.0, 1.0, 0.0), floor),
        (Vector3::new(0.0, 0.0, 1.0), floor),
        (Vector3::new(1.0, 1.0, -1.0), 0.0),
        (Vector3::new(1.0, -1.0, 1.0), 0.0),
        (Vector3::new(-1.0, 1.0, 1.0), 0.0),
    ];
    let scale = y.abs().max().max(floor);
    let feasible = |x: &Vector3<f64>| rows.iter().all(|(g, h)| g.dot(x) >= h - 1e-12 * scale);
    if feasible(&y) {
        return y;
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for mask in 1u32..(1 << rows.len()) {
        if mask.count_ones() > 3 {
            continue;
        }
        let active: Vec<&(Vector3<f64>, f64)> = rows
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, r)| r)
            .collect();
        let k = active.len();
        // x = y − Aᵀ μ with (A Aᵀ) μ = A y − h.
        let gram = nalgebra::DMatrix::from_fn(k, k, |i, j| active[i].0.dot(&active[j].0));
        let rhs = nalgebra::DVector::from_fn(k, |i, _| active[i].0.dot(&y) - active[i].1);
        let Some(mu) = gram.lu().solve(&rhs) else {
            continue;
        };
        let x = active
            .iter()
            .zip(mu.iter())
            .fold(y, |x, ((g, _), m)| x - g * *m);
        if !x.iter().all(|v| v.is_finite()) || !feasible(&x) {
            continue;
        }
        let d = (x - y).norm_squared();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, x));
        }
    }
    // The set is a non-empty convex cone shifted by the floor: (f, f, f)
    // is always in it, so some candidate is feasible.
    best.map_or(Vector3::repeat(floor), |(_, x)| x)
}

/// Where a link sits, for the check of its inertia.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Place {
    /// The link a moving joint of the chain carries: positive definite.
    JointLink,
    /// On the chain, fixed to the link a moving joint carries.
    Chain,
    /// Moved by no joint of the chain: the root, the links fixed to it
    /// before the first moving joint, and the branches off those.
    World,
    /// Off the chain, folded into the chain body it hangs from.
    OffChain,
}

/// How the inertias are judged, and what was let pass.
pub(super) struct InertiaPolicy {
    /// `robot.balance_inertia`: repair rather than refuse.
    balance: bool,
    /// The mass the chain's joints move, kg: the scale of "negligible".
    moving_mass: f64,
    warnings: RefCell<Vec<InertiaWarning>>,
}

impl InertiaPolicy {
    /// Refuse (or, with `balance`, repair) what fails; `moving_mass`, kg.
    pub(super) fn new(balance: bool, moving_mass: f64) -> Self {
        InertiaPolicy {
            balance,
            moving_mass,
            warnings: RefCell::new(Vec::new()),
        }
    }

    /// What was let pass, in the order met.
    pub(super) fn into_warnings(self) -> Vec<InertiaWarning> {
        self.warnings.into_inner()
    }

    /// The tensor the model uses for `link`'s, or the error: a
    /// non-physical tensor is refused, except on a link of negligible mass
    /// that no joint moves or that is off the chain (it does not matter
    /// there; warned about), and except with `balance` (repaired, warned).
    pub(super) fn admit(
        &self,
        link: &str,
        mass: f64,
        tensor: Matrix3<f64>,
        place: Place,
    ) -> Result<Matrix3<f64>, ModelError> {
        let Err(flaw) = check(&tensor, place == Place::JointLink) else {
            // As written, to the bit.
            return Ok(tensor);
        };
        let negligible = matches!(place, Place::World | Place::OffChain)
            && mass < NEGLIGIBLE_MASS_FRACTION * self.moving_mass;
        let (used, action, moments) = if negligible && place == Place::World {
            (tensor, InertiaAction::Unused, flaw.moments())
        } else if negligible {
            (Matrix3::zeros(), InertiaAction::PointMass, [0.0; 3])
        } else if self.balance {
            let (fixed, _, after) = nearest_physical(&tensor);
            (fixed, InertiaAction::Repaired, after)
        } else {
            return Err(ModelError::BadInertia {
                link: link.to_string(),
                flaw,
            });
        };
        self.warnings.borrow_mut().push(InertiaWarning::new(
            link,
            mass,
            flaw,
            action,
            moments,
            self.moving_mass,
        ));
        Ok(used)
    }
}

/// What loading did about a link whose inertia failed [`check`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InertiaAction {
    /// Replaced by the nearest physical tensor ([`nearest_physical`]):
    /// `robot.balance_inertia`.
    Repaired,
    /// A link off the chain of negligible mass: it rides as a point mass
    /// at its centre of mass (its rotational inertia, not to be trusted and
    /// negligible for any body of that mass, dropped).
    PointMass,
    /// A link welded to the world of negligible mass: its inertia is never
    /// used.
    Unused,
}

/// A link whose inertia was not physical and which loaded anyway: what
/// was wrong, what was done, and by how much its principal moments moved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InertiaWarning {
    /// The URDF link.
    pub link: String,
    /// Its mass, kg.
    pub mass: f64,
    /// What failed the check (with the principal moments as written).
    #[serde(flatten)]
    pub flaw: InertiaFlaw,
    /// What was done.
    pub action: InertiaAction,
    /// The principal moments the model uses, ascending, kg·m² (as written
    /// for [`InertiaAction::Unused`], zeros for [`InertiaAction::PointMass`]).
    pub moments_used: [f64; 3],
    /// The largest change of a principal moment, kg·m².
    pub largest_change: f64,
    /// `largest_change` over the largest absolute moment as written.
    pub relative_change: f64,
    /// The mass the chain's joints move, kg (the scale of "negligible").
    pub moving_mass: f64,
}

impl InertiaWarning {
    /// A warning for `link` whose moments went from `flaw`'s to `used`.
    pub fn new(
        link: &str,
        mass: f64,
        flaw: InertiaFlaw,
        action: InertiaAction,
        used: [f64; 3],
        moving_mass: f64,
    ) -> Self {
        let before = flaw.moments();
        let largest_change = before
            .iter()
            .zip(&used)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let scale = before.iter().map(|v| v.abs()).fold(0.0, f64::max);
        InertiaWarning {
            link: link.to_string(),
            mass,
            flaw,
            action,
            moments_used: used,
            largest_change,
            relative_change: if scale > 0.0 {
                largest_change / scale
            } else {
                0.0
            },
            moving_mass,
        }
    }
}

impl fmt::Display for InertiaWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let change = format!(
            "the largest change of a principal moment {} kg·m² ({:.3} % of the largest)",
            num(self.largest_change),
            self.relative_change * 100.0
        );
        let light = format!(
            "its mass {} kg is negligible (under {} of the {} kg the joints move)",
            num(self.mass),
            NEGLIGIBLE_MASS_FRACTION,
            num(self.moving_mass)
        );
        write!(
            f,
            "link `{}`: inertia is not physical: {}; ",
            self.link, self.flaw
        )?;
        match self.action {
            InertiaAction::Repaired => write!(
                f,
                "repaired (robot.balance_inertia) to the nearest physical one, principal moments {} kg·m²: {change}",
                list(&self.moments_used)
            ),
            InertiaAction::PointMass => write!(
                f,
                "{light}: it rides as a point mass, its rotational inertia dropped ({change})"
            ),
            InertiaAction::Unused => write!(
                f,
                "{light} and it is welded to the world: its inertia is not used"
            ),
        }
    }
}

/// A number to six significant digits, without an exponent where it
/// reads well.
fn num(v: f64) -> String {
    let r: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    if r == 0.0 || (1e-3..1e6).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

fn list(v: &[f64]) -> String {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    fn rot() -> Matrix3<f64> {
        *Rotation3::from_euler_angles(0.3, -0.7, 1.1).matrix()
    }

    fn rotated(d: [f64; 3]) -> Matrix3<f64> {
        rot() * Matrix3::from_diagonal(&Vector3::from(d)) * rot().transpose()
    }

    #[test]
    fn the_triangle_is_judged_in_the_principal_frame() {
        // Diagonal 0.1, 0.2, 0.5: izz > ixx + iyy.
        let bad = Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.5));
        assert_eq!(
            check(&bad, true),
            Err(InertiaFlaw::Triangle {
                moments: [0.1, 0.2, 0.5]
            })
        );
        // Rotated, its diagonal is far from (0.1, 0.2, 0.5) and by itself
        // satisfies the triangle: only the eigenvalues show the flaw.
        let r = rotated([0.1, 0.2, 0.5]);
        let d = r.diagonal();
        assert!(
            d.x + d.y >= d.z && d.x + d.z >= d.y && d.y + d.z >= d.x,
            "{d}"
        );
        assert!(matches!(check(&r, true), Err(InertiaFlaw::Triangle { .. })));
        // A valid rotated one: products of inertia, moments 0.2, 0.3, 0.4.
        let ok = rotated([0.2, 0.3, 0.4]);
        assert!(ok[(0, 1)].abs() > 0.01);
        assert_eq!(check(&ok, true), Ok(()));
    }

    #[test]
    fn positive_definite_only_for_a_moving_link() {
        let rod = Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0));
        assert!(matches!(
            check(&rod, true),
            Err(InertiaFlaw::NotPositive { definite: true, .. })
        ));
        assert_eq!(check(&rod, false), Ok(()));
        assert_eq!(check(&Matrix3::zeros(), false), Ok(()));
        let neg = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -5.0));
        assert!(matches!(
            check(&neg, false),
            Err(InertiaFlaw::NotPositive {
                definite: false,
                ..
            })
        ));
    }

    #[test]
    fn six_digit_values_of_a_thin_plate_pass() {
        // A plate: λ3 = λ1 + λ2 exactly for 0.1234564 and 0.2345674, each
        // written to six significant digits, the two rounded down and the
        // sum up: 10⁻⁶ short, 1.4·10⁻⁶ of the sum.
        let plate = Matrix3::from_diagonal(&Vector3::new(0.123456, 0.234567, 0.358024));
        assert_eq!(check(&plate, true), Ok(()));
        // Ten times that shortfall is not round-off.
        let short = Matrix3::from_diagonal(&Vector3::new(0.123456, 0.234567, 0.358033));
        assert!(check(&short, true).is_err());
    }

    #[test]
    fn the_repair_is_the_closed_form_projection() {
        // Triangle broken by d = c − a − b: the projection onto the plane
        // a + b = c moves each moment by d/3 along (1, 1, −1).
        let (a, b, c) = (0.1, 0.2, 0.5);
        let dd = c - a - b;
        let (fixed, before, after) = nearest_physical(&rotated([a, b, c]));
        let expect = [a + dd / 3.0, b + dd / 3.0, c - dd / 3.0];
        for k in 0..3 {
            assert!((before[k] - [a, b, c][k]).abs() < 1e-15);
            assert!((after[k] - expect[k]).abs() < 1e-15, "{after:?}");
        }
        assert_eq!(check(&fixed, true), Ok(()));
        // Same principal axes: the fixed tensor is rot · diag(expect) · rotᵀ.
        assert!((fixed - rotated(expect)).norm() < 1e-14);
        // A negative moment with the triangle otherwise fine: raised to the
        // floor, the others kept.
        let (fixed, _, after) = nearest_physical(&rotated([-0.01, 0.3, 0.3]));
        let floor = 2.0 * (RELATIVE_TOLERANCE * 0.61 + MIN_MOMENT);
        assert!((after[0] - floor).abs() < 1e-15, "{after:?}");
        assert!((after[1] - 0.3).abs() < 1e-15 && (after[2] - 0.3).abs() < 1e-15);
        assert_eq!(check(&fixed, true), Ok(()));
        // A physical tensor comes back as it was.
        let ok = rotated([0.2, 0.3, 0.4]);
        assert!((nearest_physical(&ok).0 - ok).norm() < 1e-15);
    }

    #[test]
    fn no_physical_tensor_is_nearer_than_the_repair() {
        // Sample physical tensors about the repair: none is nearer the
        // broken one (the repair is the Frobenius projection).
        let broken = rotated([0.05, 0.1, 0.4]);
        let (fixed, _, _) = nearest_physical(&broken);
        let best = (fixed - broken).norm();
        // A small LCG: the model layer uses nothing of `sim`.
        let mut state: u64 = 7;
        let mut unit = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut tried = 0;
        for _ in 0..20_000 {
            let mut p = Matrix3::from_fn(|_, _| unit() - 0.5) * 0.05;
            p = (p + p.transpose()) * 0.5;
            let x = fixed + p;
            if check(&x, true).is_ok() {
                tried += 1;
                assert!((x - broken).norm() >= best - 1e-12, "{x}");
            }
        }
        assert!(tried > 1000, "{tried}");
    }

    #[test]
    fn the_warning_says_how_much() {
        let flaw = InertiaFlaw::Triangle {
            moments: [0.1, 0.2, 0.5],
        };
        let w = InertiaWarning::new(
            "link3",
            1.0,
            flaw,
            InertiaAction::Repaired,
            [0.2, 0.3, 0.4],
            10.0,
        );
        assert!((w.largest_change - 0.1).abs() < 1e-12);
        assert!((w.relative_change - 0.2).abs() < 1e-12);
        let text = w.to_string();
        assert!(
            text.starts_with("link `link3`: inertia is not physical: principal moments 0.1, 0.2, 0.5 kg·m² break the triangle inequality (0.1 + 0.2 < 0.5)"),
            "{text}"
        );
        assert!(text.contains("0.1 kg·m² (20.000 %"), "{text}");
    }
}
