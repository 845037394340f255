//! Rigid-body dynamics of the serial chain, all in world-frame vectors.
//!
//! The equation of motion is (paper eq. 1, with the contact term)
//! `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Jᵀ F_ext`.

use super::kinematics::{forward_kinematics, velocities};
use super::linalg::per_dof;
use super::planar;
use super::{Data, Model};
use nalgebra::{Matrix3, Vector3};

fn cross_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Recursive Newton–Euler inverse dynamics with the model's gravity:
/// `τ = M(q) q̈ + C(q, q̇) q̇ + G(q)`.
///
/// In: `q` (rad), `qd` (rad/s), `qdd` (rad/s²), each n. Out: `data.tau`
/// (n, N·m), returned; also runs [`forward_kinematics`].
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'a nalgebra::DVector<f64> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, Some(qd), Some(qdd), model.gravity);
    &data.tau
}

/// Velocity-product and gravity torques `C(q, q̇) q̇ + G(q)` (RNEA with
/// `q̈ = 0`) into `data.tau` (n, N·m), returned.
pub fn bias_torques<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
) -> &'a nalgebra::DVector<f64> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, Some(qd), None, model.gravity);
    &data.tau
}

/// Gravity torques `G(q)` (n, N·m) into `data.tau`, returned.
pub fn gravity_torques<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> &'a nalgebra::DVector<f64> {
    forward_kinematics(model, data, q);
    rnea_after_fk(model, data, None, None, model.gravity);
    &data.tau
}

/// RNEA over the poses already in `data`. `None` rates are zero.
pub(crate) fn rnea_after_fk(
    model: &Model,
    data: &mut Data,
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    gravity: Vector3<f64>,
) {
    if data.planar_chain(model) {
        per_dof!(model.dof(), planar::rnea, model, data, qd, qdd, gravity)
    } else {
        per_dof!(model.dof(), rnea_n, model, data, qd, qdd, gravity)
    }
}

#[inline(always)]
pub(super) fn rnea_n(
    n: usize,
    model: &Model,
    data: &mut Data,
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    gravity: Vector3<f64>,
) {
    debug_assert_eq!(n, model.dof());
    let mut w_prev = Vector3::zeros();
    let mut alpha_prev = Vector3::zeros();
    let mut a_prev = -gravity; // the fixed base accelerates at −g in the gravity-free picture
    let mut o_prev = Vector3::zeros();
    for i in 0..n {
        let z = data.joint_axis[i];
        let o = data.joint_origin[i];
        let rate = qd.map_or(0.0, |v| v[i]);
        let acc = qdd.map_or(0.0, |v| v[i]);
        let d = o - o_prev;
        let a_rigid = a_prev + alpha_prev.cross(&d) + w_prev.cross(&w_prev.cross(&d));
        let (a_o, w, alpha) = if model.joints[i].kind.slides() {
            // The body slides along z (which turns with the parent): the
            // relative acceleration and the Coriolis term 2 ω × ż.
            let a = a_rigid + z * acc + w_prev.cross(&z) * (2.0 * rate);
            (a, w_prev, alpha_prev)
        } else {
            let w = w_prev + z * rate;
            (a_rigid, w, alpha_prev + w_prev.cross(&z) * rate + z * acc)
        };
        let r = data.com[i] - o;
        let a_c = a_o + alpha.cross(&r) + w.cross(&w.cross(&r));
        let inertia = data.inertia_world[i];
        data.force[i] = a_c * model.joints[i].inertia.mass;
        data.moment[i] = inertia * alpha + w.cross(&(inertia * w));
        data.omega[i] = w;
        data.alpha[i] = alpha;
        data.acc_origin[i] = a_o;
        w_prev = w;
        alpha_prev = alpha;
        a_prev = a_o;
        o_prev = o;
    }
    // Backward pass: force and moment (about o_i) transmitted through joint i.
    let mut f_next = Vector3::zeros();
    let mut m_next = Vector3::zeros();
    let mut o_next = Vector3::zeros();
    for i in (0..n).rev() {
        let o = data.joint_origin[i];
        let r = data.com[i] - o;
        let f = data.force[i] + f_next;
        let m = data.moment[i] + r.cross(&data.force[i]) + m_next + (o_next - o).cross(&f_next);
        // A revolute joint carries the moment about its axis, a prismatic
        // one the force along it.
        data.tau[i] = if model.joints[i].kind.slides() {
            data.joint_axis[i].dot(&f)
        } else {
            data.joint_axis[i].dot(&m)
        };
        f_next = f;
        m_next = m;
        o_next = o;
    }
}

/// Composite-rigid-body algorithm: the joint-space mass matrix `M(q)`.
///
/// In: `q` (n, rad). Out: `data.mass_matrix` (n × n, kg·m², symmetric
/// positive definite), returned; also runs [`forward_kinematics`].
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> &'a nalgebra::DMatrix<f64> {
    forward_kinematics(model, data, q);
    crba_after_fk(model, data);
    &data.mass_matrix
}

/// Kinetic energy of the chain, `T = ½ q̇ᵀ M(q) q̇`, J (Pinocchio's
/// `computeKineticEnergy`): the quantity a torque-free, undamped plant must
/// conserve, which is how the plants' integrators are checked.
///
/// In: `q` (rad), `qd` (rad/s), each n. Out: `T`; `data.mass_matrix` holds
/// `M(q)` afterwards (it runs [`crba`]).
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
    let m = crba(model, data, q);
    let n = model.dof();
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            e += 0.5 * qd[i] * m[(i, j)] * qd[j];
        }
    }
    e
}

/// Whether gravity can do work on the chain: `false` when every revolute
/// axis is parallel to the model's gravity and every slide perpendicular
/// to it (at `q = 0`, which for such a chain holds at every `q`: the arm
/// moves in a plane normal to gravity, as the paper's does), so that
/// `G(q) ≡ 0`; also `false` without gravity.
pub fn gravity_acts(model: &Model) -> bool {
    let g = model.gravity;
    let gn = g.norm();
    if gn == 0.0 {
        return false;
    }
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.dof()]);
    !model.joints.iter().zip(&data.joint_axis).all(|(j, a)| {
        let c = a.dot(&g) / (a.norm() * gn);
        if j.kind.slides() {
            c.abs() < 1e-12
        } else {
            (c.abs() - 1.0).abs() < 1e-12
        }
    })
}

/// Potential energy of the chain in the model's gravity,
/// `V = −Σ_i m_i g · c_i(q)` with `c_i` each body's world centre of mass, J
/// (Pinocchio's `computePotentialEnergy`; zero at the world origin), so
/// that `T + V` is what a torque-free, undamped plant conserves under
/// gravity.
///
/// In: `q`, n. Out: `V`; `data` holds the poses of `q` afterwards (it runs
/// [`forward_kinematics`]).
pub fn potential_energy(model: &Model, data: &mut Data, q: &[f64]) -> f64 {
    forward_kinematics(model, data, q);
    model
        .joints
        .iter()
        .zip(&data.com)
        .map(|(j, c)| -j.inertia.mass * model.gravity.dot(c))
        .sum()
}

/// [`crba`] over the poses already in `data`.
pub(crate) fn crba_after_fk(model: &Model, data: &mut Data) {
    if data.planar_chain(model) {
        per_dof!(model.dof(), planar::crba, model, data)
    } else {
        per_dof!(model.dof(), crba_n, model, data)
    }
}

#[inline(always)]
pub(super) fn crba_n(n: usize, model: &Model, data: &mut Data) {
    debug_assert_eq!(n, model.dof());
    // Each joint's axis as a line in the world (Plücker): direction z_i,
    // moment o_i × z_i. The momentum of a composite moving at unit rate of
    // joint j, taken about the world origin, then projects on line i with
    // two dot products: M_ij = z_i · n_j + (o_i × z_i) · f_j for a revolute
    // joint i, z_i · f_j for a slide.
    for i in 0..n {
        data.axis_moment[i] = data.joint_origin[i].cross(&data.joint_axis[i]);
    }
    // Composite of bodies j..n: mass, first moment Σ m c, rotational
    // inertia about the world origin.
    let mut mass = 0.0;
    let mut first = Vector3::zeros();
    let mut inertia_o = Matrix3::zeros();
    for j in (0..n).rev() {
        let m = model.joints[j].inertia.mass;
        let c = data.com[j];
        mass += m;
        first += c * m;
        inertia_o += data.inertia_world[j]
            + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let zj = data.joint_axis[j];
        // The composite's motion at unit rate: angular velocity ω, velocity
        // v of the material point at the world origin; its momentum
        // f = m v + ω × h, angular momentum n = Ī ω + h × v (h the first
        // moment, Ī the inertia about the origin).
        let (f, ang) = if model.joints[j].kind.slides() {
            (zj * mass, first.cross(&zj))
        } else {
            let v = data.axis_moment[j];
            (
                v * mass + zj.cross(&first),
                inertia_o * zj + first.cross(&v),
            )
        };
        for i in 0..=j {
            let zi = data.joint_axis[i];
            let v = if model.joints[i].kind.slides() {
                zi.dot(&f)
            } else {
                zi.dot(&ang) + data.axis_moment[i].dot(&f)
            };
            data.mass_matrix[(i, j)] = v;
            data.mass_matrix[(j, i)] = v;
        }
    }
}

/// Per-body COM Jacobians (and, with `qd`, their time derivatives) into the
/// scratch buffers of `data`; columns past `b` are zero.
fn body_jacobians(model: &Model, data: &mut Data, b: usize, n: usize, with_rates: bool) {
    let c = data.com[b];
    for j in 0..n {
        if j <= b && model.joints[j].kind.slides() {
            let z = data.joint_axis[j];
            data.jac_v.set_column(j, &z);
            data.jac_w.set_column(j, &Vector3::zeros());
            if with_rates {
                // z turns with the parent body (ω_j = ω_{j−1} here).
                data.jac_v_dot.set_column(j, &data.omega[j].cross(&z));
                data.jac_w_dot.set_column(j, &Vector3::zeros());
            }
        } else if j <= b {
            let z = data.joint_axis[j];
            let r = c - data.joint_origin[j];
            data.jac_v.set_column(j, &z.cross(&r));
            data.jac_w.set_column(j, &z);
            if with_rates {
                let z_dot = data.omega[j].cross(&z);
                let r_dot = data.vel_com[b] - data.vel_origin[j];
                data.jac_v_dot
                    .set_column(j, &(z_dot.cross(&r) + z.cross(&r_dot)));
                data.jac_w_dot.set_column(j, &z_dot);
            }
        } else {
            data.jac_v.set_column(j, &Vector3::zeros());
            data.jac_w.set_column(j, &Vector3::zeros());
            data.jac_v_dot.set_column(j, &Vector3::zeros());
            data.jac_w_dot.set_column(j, &Vector3::zeros());
        }
    }
}

/// The mass matrix assembled body by body, `M = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ I_b J_ωb`:
/// an independent check on [`crba`] (as Pinocchio checks `aba` against `rnea`).
/// In: `q` (n, rad). Out: `data.mass_matrix`, returned.
pub fn mass_matrix_from_jacobians<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> &'a nalgebra::DMatrix<f64> {
    forward_kinematics(model, data, q);
    let n = model.dof();
    data.mass_matrix.fill(0.0);
    for b in 0..n {
        body_jacobians(model, data, b, n, false);
        let m = model.joints[b].inertia.mass;
        let jv = &data.jac_v;
        let jw = &data.jac_w;
        data.mass_matrix += jv.transpose() * jv * m + jw.transpose() * data.inertia_world[b] * jw;
    }
    &data.mass_matrix
}

/// The Coriolis/centrifugal matrix `C(q, q̇)` in the Christoffel-consistent
/// form, `C_ij = Σ_k Γ_ijk q̇_k` with the Christoffel symbols of `M`, so that
/// `C q̇` is the velocity-product torque and `Ṁ − 2C` is skew-symmetric (the
/// property the paper's Lyapunov proof uses):
///
/// `C = Σ_b m_b J_vbᵀ J̇_vb + J_ωbᵀ I_b J̇_ωb + J_ωbᵀ B_b J_ωb`,
/// `B_b = ½ ([ω_b]× I_b − I_b [ω_b]× − [I_b ω_b]×)`.
///
/// Other factorisations have both properties (`B_b = [ω_b]× I_b` has, and
/// gives the same `C` on a planar arm); they differ from this one by a skew
/// `S` with `S q̇ = 0`. This one is singled out by `C(q, x) y = C(q, y) x`
/// (the Christoffel symbols are symmetric), and it is what Pinocchio's
/// `computeCoriolisMatrix` returns.
///
/// In: `q` (rad), `qd` (rad/s), each n. Out: `data.coriolis` (n × n,
/// N·m·s/rad), returned.
pub fn coriolis_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
) -> &'a nalgebra::DMatrix<f64> {
    forward_kinematics(model, data, q);
    velocities(model, data, qd);
    let n = model.dof();
    data.coriolis.fill(0.0);
    for b in 0..n {
        body_jacobians(model, data, b, n, true);
        let m = model.joints[b].inertia.mass;
        let inertia = data.inertia_world[b];
        let w = cross_matrix(&data.omega[b]);
        let b_rot = (w * inertia - inertia * w - cross_matrix(&(inertia * data.omega[b]))) * 0.5;
        let jv = &data.jac_v;
        let jw = &data.jac_w;
        data.coriolis += jv.transpose() * &data.jac_v_dot * m
            + jw.transpose() * inertia * &data.jac_w_dot
            + jw.transpose() * b_rot * jw;
    }
    &data.coriolis
}
