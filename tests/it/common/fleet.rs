//! A seeded fleet of physical serial arms (issue 25, item 9), and the table
//! task placed under each: a test utility, not a tuning loop. Every arm runs
//! the shipped table task's settings (scenarios/arm7_table.toml); only what
//! the arm itself decides changes: its URDF, its tip and where the table
//! stands in its reach. (An arm with fewer than 6 joints holds no
//! orientation: `reference.orientation = "auto"` takes `none` there, as 6
//! task rows on 5 joints have no solution.)
//!
//! The arms are built like real ones (urdf/arm7.urdf, a Franka, is the model):
//! a base, a first joint about the vertical, then shoulder, elbow and wrist
//! joints whose axes lie along the link frame's x, y or z (frames turned by
//! quarter turns, as DH-style URDFs are), straight up at q = 0. Each link is a
//! segment from its joint to the next, 0.05–0.45 m; its mass (10 kg at the
//! base down to 0.2 kg at the wrist) sits on the segment with the inertia of
//! a solid aluminium cylinder of that mass and length, so every tensor is
//! one a body has. Efforts: 1.5–3 × the gravity torque of everything beyond
//! the joint at full reach (the chain's length to each centre of mass, which
//! no pose exceeds), at least 3 N·m.

#![allow(dead_code)]

use crate::common::Rng;
use adpsim::control::clik::{inverse_kinematics_pose, TaskSpace};
use adpsim::model::Model;
use adpsim::scenario::Scenario;
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write as _;
use std::path::Path;

/// Gravity, m/s², as the scenario has it.
pub const G: f64 = 9.81;
/// The smallest effort the generator gives a joint, N·m.
pub const MIN_EFFORT: f64 = 3.0;
/// The smallest factor of an effort over its full-reach gravity torque.
pub const EFFORT_MARGIN: f64 = 1.5;

/// What a joint does in the arm: turn the arm about the vertical (the first
/// joint), bend it (an axis across the link) or turn the link about itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// About the base's vertical (joint 1).
    Yaw,
    /// About an axis across the link (shoulder, elbow, wrist pitch).
    Pitch,
    /// About the link's own direction.
    Roll,
}

/// One generated arm.
#[derive(Debug, Clone)]
pub struct FleetArm {
    /// The seed it was made from.
    pub seed: u64,
    /// The URDF text.
    pub urdf: String,
    /// The tip link's name.
    pub tip: &'static str,
    /// Moving joints.
    pub joints: usize,
    /// The joints' roles, e.g. `YPPRPR` (yaw, pitch, roll).
    pub layout: String,
    /// Each link's mass, kg, base to tip.
    pub masses: Vec<f64>,
    /// Each link's segment length (joint to next joint, or to the tip), m.
    pub lengths: Vec<f64>,
    /// Each joint's effort limit, N·m.
    pub efforts: Vec<f64>,
    /// Each joint's gravity torque bound at full reach, N·m (what the
    /// effort is a multiple of).
    pub reach_torques: Vec<f64>,
    /// What the tip touches with, e.g. `sphere r=0.014`.
    pub tip_shape: String,
}

/// `v` to `step` (a power of ten), as the text writes it: the value the
/// URDF's reader gets back is this one, to the bit.
fn round(v: f64, step: f64) -> f64 {
    let decimals = (-step.log10()).round() as usize;
    let r: f64 = format!("{v:.decimals$}").parse().unwrap();
    r + 0.0
}

/// A unit basis vector of a link frame, as its index and sign.
#[derive(Debug, Clone, Copy)]
struct Basis(usize, f64);

impl Basis {
    fn vec(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.0] = self.1;
        v
    }
    fn of(v: &Vector3<f64>) -> Basis {
        let i = v.iamax();
        Basis(i, v[i].signum())
    }
}

/// `rpy` of a URDF origin for rotation `r` (URDF's `Rz(y) Ry(p) Rx(r)`,
/// nalgebra's Euler angles).
fn rpy(r: &Rotation3<f64>) -> [f64; 3] {
    let (a, b, c) = r.euler_angles();
    [a, b, c].map(|x| round(x, 1e-12) + 0.0)
}

fn fmt3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// The rotation taking `z` onto the unit vector `d`.
fn z_onto(d: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::rotation_between(&Vector3::z(), d)
        .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), PI))
}

/// The arm of `seed`: 3 to 7 joints.
pub fn arm(seed: u64) -> FleetArm {
    let mut rng = Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0xF1EE_7A53);
    let n = 3 + (rng.unit() * 5.0) as usize;
    // (roles, segment classes): S short, U upper arm, F forearm, W wrist,
    // T the last link with the tool. The 7-joint one is a Franka/KUKA's, the
    // 6-joint ones a PUMA's and a UR's.
    let layouts: &[(&str, &str)] = match n {
        3 => &[("YPP", "SUF")],
        4 => &[("YPPP", "SUFT"), ("YPPR", "SUFT")],
        5 => &[("YPPPR", "SUFWT"), ("YPPRP", "SUSFT")],
        6 => &[("YPPRPR", "SUSFWT"), ("YPPPRP", "SUFWWT")],
        _ => &[("YPRPRPR", "SSUSFWT")],
    };
    let (roles, classes) = layouts[(rng.unit() * layouts.len() as f64) as usize];
    let roles: Vec<Role> = roles
        .chars()
        .map(|c| match c {
            'Y' => Role::Yaw,
            'P' => Role::Pitch,
            _ => Role::Roll,
        })
        .collect();
    let base_height = round(rng.uniform(0.1, 0.35), 1e-4);

    // The chain at q = 0: frame k's world rotation, its "up" (the arm's
    // direction, straight up), each joint's axis and segment.
    let mut world = Rotation3::identity();
    let mut turns = Vec::with_capacity(n);
    let mut axes = Vec::with_capacity(n);
    let mut world_axes: Vec<Vector3<f64>> = Vec::with_capacity(n);
    let mut segments: Vec<Vector3<f64>> = Vec::with_capacity(n);
    let mut last_pitch: Option<Vector3<f64>> = None;
    for (k, (role, class)) in roles.iter().zip(classes.chars()).enumerate() {
        // A quarter turn of the frame about one of its axes, half the time
        // (joint 1's frame is the base's).
        let turn = if k == 0 || rng.unit() < 0.5 {
            Rotation3::identity()
        } else {
            let axis = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()]
                [(rng.unit() * 3.0) as usize];
            let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
            Rotation3::from_axis_angle(&axis, sign * FRAC_PI_2)
        };
        world *= turn;
        turns.push(turn);
        let up = Basis::of(&(world.inverse() * Vector3::z()));
        let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
        let axis = match role {
            Role::Yaw => Vector3::z(),
            Role::Roll => sign * up.vec(),
            Role::Pitch => match (last_pitch, k > 0 && roles[k - 1] == Role::Pitch) {
                // Shoulder and elbow bend in one plane, as on every arm.
                (Some(w), true) => sign * (world.inverse() * w),
                _ => {
                    let others: Vec<usize> = (0..3).filter(|&i| i != up.0).collect();
                    sign * Basis(others[(rng.unit() * 2.0) as usize], 1.0).vec()
                }
            },
        };
        let axis = axis.map(|v| v.round() + 0.0);
        if *role == Role::Pitch {
            last_pitch = Some(world * axis);
        }
        axes.push(axis);
        world_axes.push(world * axis);
        let (lo, hi) = match class {
            'S' => (0.05, 0.15),
            'U' => (0.25, 0.45),
            'F' => (0.2, 0.45),
            'W' => (0.05, 0.15),
            _ => (0.08, 0.25),
        };
        let mut seg = rng.uniform(lo, hi) * up.vec();
        // An offset across the link (Franka's elbow, a UR's shoulder) on
        // some inner links, the segment kept within 0.45 m.
        if k > 0 && k + 1 < n && rng.unit() < 0.35 {
            let others: Vec<usize> = (0..3).filter(|&i| i != up.0).collect();
            let across = Basis(others[(rng.unit() * 2.0) as usize], sign).vec();
            let lateral = rng.uniform(0.02, 0.09);
            let along = seg.norm().min((0.45f64.powi(2) - lateral * lateral).sqrt());
            seg = along * up.vec() + lateral * across;
        }
        segments.push(seg.map(|v| round(v, 1e-4) + 0.0));
    }
    let lengths: Vec<f64> = segments.iter().map(|s| s.norm()).collect();

    // Masses from the base down, and where each sits on its segment.
    let m_first = rng.uniform(4.0, 10.0);
    let m_last = rng.uniform(0.2, 0.6);
    let mut masses = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64;
        let m = m_first * (m_last / m_first).powf(t) * rng.uniform(0.9, 1.1);
        let m = m.clamp(0.2, 10.0);
        let m = masses.last().map_or(m, |&p: &f64| m.min(p));
        masses.push(round(m, 1e-3));
    }
    let fractions: Vec<f64> = (0..n)
        .map(|_| round(rng.uniform(0.35, 0.65), 1e-3))
        .collect();
    let coms: Vec<Vector3<f64>> = segments
        .iter()
        .zip(&fractions)
        .map(|(s, f)| (s * *f).map(|v| round(v, 1e-6) + 0.0))
        .collect();

    // Efforts: the torque of everything beyond joint k with each centre of
    // mass as far from the joint as the chain allows.
    let reach_torques: Vec<f64> = (0..n)
        .map(|k| {
            (k..n)
                .map(|j| {
                    let lever: f64 = lengths[k..j].iter().sum::<f64>() + fractions[j] * lengths[j];
                    masses[j] * G * lever
                })
                .sum()
        })
        .collect();
    let efforts: Vec<f64> = reach_torques
        .iter()
        .map(|t| {
            let e = (rng.uniform(EFFORT_MARGIN, 3.0) * t).max(MIN_EFFORT);
            (e * 10.0).ceil() / 10.0
        })
        .collect();

    let mut pitches = 0;
    let mut urdf = String::new();
    let _ = writeln!(urdf, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        urdf,
        "<!-- adpsim test fleet, seed {seed}: {n} joints ({}); generated by \
         tests/it/common/fleet.rs -->",
        roles_text(&roles)
    );
    let _ = writeln!(urdf, "<robot name=\"fleet{seed}\">");
    let _ = writeln!(
        urdf,
        "  <link name=\"link0\">\n    <inertial>\n      <origin xyz=\"0 0 {}\" rpy=\"0 0 0\"/>\n      \
         <mass value=\"3\"/>\n      <inertia ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.01\"/>\n    \
         </inertial>\n{}  </link>",
        base_height / 2.0,
        shape_pair(
            &format!("0 0 {}", base_height / 2.0),
            "0 0 0",
            &format!("<cylinder radius=\"0.08\" length=\"{base_height}\"/>")
        )
    );
    for k in 0..n {
        let parent = format!("link{k}");
        let child = format!("link{}", k + 1);
        let origin = if k == 0 {
            Vector3::new(0.0, 0.0, base_height)
        } else {
            segments[k - 1]
        };
        let a = axes[k];
        // The elbow bends the way that reaches forward (+x, where the
        // table stands) with the base at 0, as real arms are built: its
        // one-sided range turns the forearm down in front of the shoulder.
        let ahead = (world_axes[k].cross(&Vector3::z())).x;
        let (kind, limit) = limits(&mut rng, roles[k], pitches, ahead);
        if roles[k] == Role::Pitch {
            pitches += 1;
        }
        let velocity = if k < 3 {
            rng.uniform(1.5, 2.5)
        } else {
            rng.uniform(2.5, 3.2)
        };
        let damping = if rng.unit() < 0.5 {
            0.0
        } else {
            round(rng.uniform(0.005, 0.1), 1e-4)
        };
        let limit = match limit {
            Some((lo, hi)) => format!("lower=\"{lo}\" upper=\"{hi}\" "),
            None => String::new(),
        };
        let _ = writeln!(
            urdf,
            "  <joint name=\"joint{}\" type=\"{kind}\">\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n    \
             <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    <axis xyz=\"{}\"/>\n    \
             <limit {limit}effort=\"{}\" velocity=\"{:.3}\"/>\n    <dynamics damping=\"{damping}\"/>\n  </joint>",
            k + 1,
            fmt3(origin.into()),
            fmt3(rpy(&turns[k])),
            fmt3(a.into()),
            efforts[k],
            velocity,
        );
        // The link: a solid cylinder along its segment.
        let seg = segments[k];
        let len = lengths[k];
        let m = masses[k];
        let radius = round((m / (PI * len * 2700.0)).sqrt().clamp(0.025, 0.09), 1e-4);
        let along = z_onto(&(seg / len));
        let i_axial = 0.5 * m * radius * radius;
        let i_across = m * (3.0 * radius * radius + len * len) / 12.0;
        let i = along.matrix()
            * Matrix3::from_diagonal(&Vector3::new(i_across, i_across, i_axial))
            * along.matrix().transpose();
        // Round-off of the rotation (1e-17) written as the zero it is.
        let e = |v: f64| {
            if v.abs() < 1e-12 {
                "0".to_string()
            } else {
                format!("{v:.6e}")
            }
        };
        let mid = seg / 2.0;
        let _ = writeln!(
            urdf,
            "  <link name=\"{child}\">\n    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      \
             <mass value=\"{m}\"/>\n      <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>\n    \
             </inertial>\n{}  </link>",
            fmt3(coms[k].into()),
            e(i[(0, 0)]),
            e(i[(0, 1)]),
            e(i[(0, 2)]),
            e(i[(1, 1)]),
            e(i[(1, 2)]),
            e(i[(2, 2)]),
            shape_pair(
                &fmt3(mid.into()),
                &fmt3(rpy(&along)),
                &format!("<cylinder radius=\"{radius}\" length=\"{}\"/>", round(len, 1e-4))
            )
        );
    }
    // The tool: a fixed frame at the end of the last segment, its z along
    // the arm (what `reference.orientation` points into the face).
    let up = Basis::of(&(world.inverse() * Vector3::z())).vec();
    let tool_rot = z_onto(&up);
    let shape = rng.unit();
    let (tip_shape, geometry) = if shape < 0.7 {
        let r = round(rng.uniform(0.01, 0.02), 1e-4);
        (format!("sphere r={r}"), format!("<sphere radius=\"{r}\"/>"))
    } else if shape < 0.85 {
        let a = round(rng.uniform(0.02, 0.04), 1e-4);
        (format!("box {a}"), format!("<box size=\"{a} {a} {a}\"/>"))
    } else {
        let r = round(rng.uniform(0.01, 0.02), 1e-4);
        let l = round(rng.uniform(0.02, 0.04), 1e-4);
        (
            format!("cylinder r={r} l={l}"),
            format!("<cylinder radius=\"{r}\" length=\"{l}\"/>"),
        )
    };
    let _ = writeln!(
        urdf,
        "  <joint name=\"tool_joint\" type=\"fixed\">\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n    \
         <parent link=\"link{n}\"/>\n    <child link=\"tool\"/>\n  </joint>\n  <link name=\"tool\">\n{}  </link>",
        fmt3(segments[n - 1].into()),
        fmt3(rpy(&tool_rot)),
        shape_pair("0 0 0", "0 0 0", &geometry)
    );
    let _ = writeln!(urdf, "</robot>");
    FleetArm {
        seed,
        urdf,
        tip: "tool",
        joints: n,
        layout: roles_text(&roles),
        masses,
        lengths,
        efforts,
        reach_torques,
        tip_shape,
    }
}

fn roles_text(roles: &[Role]) -> String {
    roles
        .iter()
        .map(|r| match r {
            Role::Yaw => 'Y',
            Role::Pitch => 'P',
            Role::Roll => 'R',
        })
        .collect()
}

/// A `<visual>` and the same `<collision>`.
fn shape_pair(xyz: &str, rpy: &str, geometry: &str) -> String {
    let mut s = String::new();
    for tag in ["visual", "collision"] {
        let _ = writeln!(
            s,
            "    <{tag}>\n      <origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>\n      <geometry>{geometry}</geometry>\n    </{tag}>"
        );
    }
    s
}

/// A joint's type and range, as real arms have them: ±2.6–2.97 rad on the
/// base and rolls (some rolls continuous), the shoulder ±1.6–2.2 rad, the
/// elbow (the second bend) one-sided, wrists ±1.9–2.9 rad.
/// `ahead`: how far a positive turn of the joint at q = 0 moves the arm's
/// top toward +x (the x of `axis × z`).
fn limits(
    rng: &mut Rng,
    role: Role,
    pitches_before: usize,
    ahead: f64,
) -> (&'static str, Option<(f64, f64)>) {
    let r = |x: f64| round(x, 1e-4);
    let sym = |rng: &mut Rng, lo: f64, hi: f64| {
        let a = r(rng.uniform(lo, hi));
        ("revolute", Some((-a, a)))
    };
    match (role, pitches_before) {
        (Role::Yaw, _) => sym(rng, 2.6, 2.97),
        (Role::Roll, _) if rng.unit() < 0.3 => ("continuous", None),
        (Role::Roll, _) => sym(rng, 2.6, 2.97),
        (Role::Pitch, 0) => sym(rng, 1.6, 2.2),
        (Role::Pitch, 1) => {
            let a = r(rng.uniform(2.6, 3.0));
            let coin = rng.unit() < 0.5;
            if ahead < -0.5 || (ahead.abs() <= 0.5 && coin) {
                ("revolute", Some((-a, -0.05)))
            } else {
                ("revolute", Some((0.05, a)))
            }
        }
        (Role::Pitch, _) => sym(rng, 1.9, 2.9),
    }
}

/// The arm's model, tip `tool`.
pub fn model(arm: &FleetArm) -> Model {
    Model::from_urdf_str_with_tip(&arm.urdf, None, Some(arm.tip)).unwrap()
}

/// The shipped table task's text (scenarios/arm7_table.toml) without its
/// start pose and rates: both are the arm's (the pose solved by inverse
/// kinematics, the rates zero).
pub fn table_text() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/arm7_table.toml");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| {
            let l = l.trim_start();
            !l.starts_with("q0 =") && !l.starts_with("qd0 =")
        })
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The table task for one arm: the shipped scenario's text and the
/// overrides that put this arm under it.
#[derive(Debug, Clone)]
pub struct TableTask {
    /// The scenario, loaded.
    pub scenario: Scenario,
    /// The overrides on [`table_text`].
    pub sets: Vec<String>,
    /// The task origin chosen, world, m.
    pub origin: [f64; 3],
    /// Placements tried before this one.
    pub rejected: usize,
}

/// Steps the placement check takes along the approach and the wipe, m.
const APPROACH_STEP: f64 = 0.05;
const WIPE_STEP: f64 = 0.02;
/// The largest joint change between neighbouring checked points, rad: more
/// is the inverse kinematics switching branches (a singularity between).
const BRANCH_JUMP: f64 = 0.35;
/// How far inside its limits each joint must stay along the path, rad.
const LIMIT_MARGIN: f64 = 0.05;

/// The table task for `arm`, its URDF written into `dir`: the shipped
/// table (face along +z, tangent world x, the wipe) with its task origin
/// moved to the first of a fixed list of placements in the arm's reach
/// (fractions of its reach out from the base and below its shoulder) where
/// the start pose solves and the tool, held as the task holds it, reaches
/// every point of the approach and the wipe on one branch of the inverse
/// kinematics, inside the joint limits. An error lists each placement's
/// reason.
pub fn table_task(arm: &FleetArm, dir: &Path) -> Result<TableTask, String> {
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let path = dir.join(format!("fleet{}.urdf", arm.seed));
    std::fs::write(&path, &arm.urdf).map_err(|e| e.to_string())?;
    let text = table_text();
    let base = Scenario::from_toml_str(&text, &[]).unwrap();
    let n_hat = Vector3::from(base.surface.normal);
    let x0 = (Vector3::from(base.surface.point.unwrap()) - Vector3::from(base.reference.origin))
        .dot(&n_hat);
    let m = model(arm);
    let mut d = adpsim::model::Data::new(&m);
    adpsim::model::forward_kinematics(&m, &mut d, &vec![0.0; m.dof()]);
    let shoulder = d.joint_origin[1];
    let reach: f64 = m
        .joints
        .iter()
        .skip(2)
        .map(|j| j.origin.translation.vector.norm())
        .sum::<f64>()
        + m.ee.offset.norm();
    let mut why = Vec::new();
    for below in [0.3, 0.15, 0.45, 0.0, 0.6] {
        for out in [0.5, 0.4, 0.6, 0.3, 0.7] {
            let origin = [
                round(out * reach, 1e-3),
                0.0,
                round(shoulder.z - below * reach, 1e-3),
            ];
            let sets = vec![
                format!("robot.urdf={:?}", path.to_string_lossy()),
                format!("robot.tip={:?}", arm.tip),
                format!("reference.origin={origin:?}"),
                format!(
                    "surface.point={:?}",
                    [origin[0], origin[1], round(origin[2] + x0, 1e-6)]
                ),
            ];
            match check_placement(&text, &sets, x0) {
                Ok(scenario) => {
                    return Ok(TableTask {
                        scenario,
                        sets,
                        origin,
                        rejected: why.len(),
                    })
                }
                Err(e) => why.push(format!("origin {origin:?}: {e}")),
            }
        }
    }
    Err(format!(
        "no placement of the table in reach of seed {} ({} joints): {}",
        arm.seed,
        arm.joints,
        why.join("; ")
    ))
}

fn check_placement(text: &str, sets: &[String], x0: f64) -> Result<Scenario, String> {
    let s = Scenario::from_toml_str(text, sets).map_err(|e| e.to_string())?;
    let model = adpsim::setup::load_model(&s).map_err(|e| e.to_string())?;
    let frame = adpsim::setup::task_frame(&s);
    let held = adpsim::setup::held_orientation(&s, &model, &frame);
    let task = TaskSpace::Spatial {
        orientation: held.is_some(),
    };
    // The approach from c_n = x_start down to the face and the task origin,
    // then the wipe along the face.
    let mut points = Vec::new();
    let mut c = s.reference.x_start;
    while c > x0 {
        points.push([c, s.reference.y, s.reference.z]);
        c -= APPROACH_STEP;
    }
    points.push([x0, s.reference.y, s.reference.z]);
    points.push([0.0, s.reference.y, s.reference.z]);
    let (wipe, dir) = match &s.reference.path {
        Some(adpsim::control::PathConfig::Line {
            length, direction, ..
        }) => (*length, *direction),
        _ => (0.0, [1.0, 0.0]),
    };
    let norm = dir[0].hypot(dir[1]);
    let mut t = WIPE_STEP;
    while t <= wipe + 1e-9 {
        points.push([
            x0,
            s.reference.y + t * dir[0] / norm,
            s.reference.z + t * dir[1] / norm,
        ]);
        t += WIPE_STEP;
    }
    let mut q = model.q0.clone();
    for [cn, ct, cb] in points {
        let p = frame.point([cn, ct, cb]);
        let next = inverse_kinematics_pose(&model, task, p.into(), held, &q)
            .map_err(|e| format!("at c = ({cn:.3}, {ct:.3}): {e}"))?;
        let jump = next
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if jump > BRANCH_JUMP {
            return Err(format!(
                "at c = ({cn:.3}, {ct:.3}) the pose jumps by {jump:.2} rad (a branch switch)"
            ));
        }
        for (j, v) in model.joints.iter().zip(&next) {
            if let Some((lo, hi)) = j.limits {
                if *v < lo + LIMIT_MARGIN || *v > hi - LIMIT_MARGIN {
                    return Err(format!(
                        "at c = ({cn:.3}, {ct:.3}) joint {} at {v:.3} rad, within {LIMIT_MARGIN} of [{lo}, {hi}]",
                        j.name
                    ));
                }
            }
        }
        q = next;
    }
    Ok(s)
}
