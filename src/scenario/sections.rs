//! The scenario's own sections: those that are not one library block's
//! settings (the robot, timing, the surface, which controller, what to write).

use crate::config::{check, check_count, check_each, InvalidSetting};
use crate::plant::Surface;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[robot]`: which arm, where it starts, its actuator bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSection {
    /// URDF file path (relative to the working directory), or the name of a
    /// built-in arm (`two_link_planar`, `three_link_planar`, `arm7`: a
    /// Franka Panda with a gripper, used with `tip = "tool"`).
    /// Default `two_link_planar` (the paper's arm, Table 1).
    pub urdf: String,
    /// Initial joint angles, rad (m for a slide), one per moving joint,
    /// finite and inside the URDF limits. Omitted from a `[robot]` table:
    /// solved by inverse kinematics of the start pose (the tool at the
    /// desired trajectory's start `x_d(0)`, with the orientation the task
    /// holds), from the middle of each joint's range, inside the limits; the
    /// run says so (`summary.json`'s `q0_solved_rad`). The built-in default
    /// (no `[robot]` table) is the paper's `[0.08211, 1.897]`, that solution
    /// for its arm rounded to 4 digits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0: Option<Vec<f64>>,
    /// Initial joint rates, rad/s (m/s for a slide), one per moving joint,
    /// finite. Omitted from a `[robot]` table: zeros. Default `[0, 0]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qd0: Option<Vec<f64>>,
    /// Actuator bound `A`, N·m (N for a slide), > 0: one number for every
    /// joint, or a list with one per joint. Default unset: each joint's URDF
    /// `<limit effort>` (6 N·m on the paper's arm); a joint with none is an
    /// error that names it.
    pub torque_limit: Option<TorqueLimit>,
    /// The link that ends the chain, any link of the URDF. Default unset:
    /// the description's one end with a moving joint above it (an error
    /// lists the candidates when there are several). Joints off the path
    /// from the root to it are locked at 0 (clamped into their limits).
    pub tip: Option<String>,
    /// Radius of a ball about the tip link's origin that touches the
    /// surface, m, > 0. Default unset: the tip touches with a sphere about
    /// its origin in its URDF geometry, else with its first `<collision>`
    /// element (a mesh as its convex hull), else its first `<visual>` one;
    /// a tip with none of these needs this key when there is a surface.
    /// Set, the ball replaces the link's own geometry.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_radius: Option<f64>,
    /// Gravity, world frame `[x, y, z]`, m/s², finite. Default `[0, 0, −9.81]`
    /// (the paper's arm moves in the horizontal plane, so it feels none).
    pub gravity: [f64; 3],
    /// Folders holding ROS packages, for the URDF's `package://NAME/…` mesh
    /// filenames: a package is a folder named `NAME` directly inside one of
    /// them, or any folder below one holding a `package.xml` whose `<name>`
    /// is `NAME`. Searched after the folders of `ROS_PACKAGE_PATH` and before
    /// the folders above the URDF file. Relative to the working directory.
    /// Only rendering needs the meshes. Default `[]`.
    pub package_paths: Vec<String>,
    /// Whether every link also touches the surface through its URDF
    /// `<collision>` shapes (primitives as they are, meshes as their convex
    /// hulls), besides the end-effector ball. The run reports each link
    /// contact (the `link_contact` column, `summary.json`'s `link_contact`).
    /// Default `false`: only the ball touches.
    pub link_collisions: bool,
    /// Whether a link inertia no rigid body can have (a principal moment
    /// not positive, or one above the sum of the other two: `izz > ixx +
    /// iyy` for a diagonal tensor) is repaired to the nearest physical one
    /// (its principal moments projected onto the physical set, in its
    /// principal frame) instead of refused; the run warns with each
    /// repair's largest change of a principal moment, kg·m² and relative,
    /// and records it in `provenance.json`. A link of negligible mass (under
    /// 1/1000 of the mass the joints move) off the chain or welded to the
    /// world is never refused: it is warned about either way. Default
    /// `false` (MuJoCo's `balanceinertia`).
    pub balance_inertia: bool,
}

impl Default for RobotSection {
    fn default() -> Self {
        Self {
            urdf: "two_link_planar".into(),
            q0: Some(vec![0.08211, 1.897]),
            qd0: Some(vec![0.0, 0.0]),
            torque_limit: None,
            tip: None,
            tip_radius: None,
            gravity: [0.0, 0.0, -9.81],
            package_paths: Vec::new(),
            link_collisions: false,
            balance_inertia: false,
        }
    }
}

impl RobotSection {
    /// Range checks that need no URDF (keys `torque_limit`, `q0[i]`, `qd0[i]`);
    /// the sizes are checked against the model when it is loaded.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        match &self.torque_limit {
            Some(TorqueLimit::All(a)) => check("torque_limit", *a, |v| v > 0.0, "> 0 N·m")?,
            Some(TorqueLimit::PerJoint(a)) => {
                check_each("torque_limit", a, |v| v > 0.0, "> 0 N·m")?
            }
            None => {}
        }
        if let Some(q0) = &self.q0 {
            check_each("q0", q0, |_| true, "a finite angle, rad")?;
        }
        if let Some(qd0) = &self.qd0 {
            check_each("qd0", qd0, |_| true, "a finite rate, rad/s")?;
        }
        check_each("gravity", &self.gravity, |_| true, "finite, m/s²")?;
        if let Some(r) = self.tip_radius {
            check("tip_radius", r, |v| v > 0.0, "a radius > 0 m")?;
        }
        match self.package_paths.iter().position(|p| p.trim().is_empty()) {
            Some(i) => Err(InvalidSetting::new(
                format!("package_paths[{i}]"),
                "\"\"",
                "a folder path",
            )),
            None => Ok(()),
        }
    }
}

/// `robot.torque_limit`: one bound for every joint, or one per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum TorqueLimit {
    /// The same bound on every joint, N·m.
    All(f64),
    /// One bound per joint, in joint order, N·m (N for a slide).
    PerJoint(Vec<f64>),
}

/// `[timing]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSection {
    /// Control period, s, in (0, 0.1]. Default 0.0005 (a 2 kHz torque
    /// loop): the paper's critic learns a gain close to what a 1 kHz loop
    /// can hold, and at 1 ms most starts within round-off of the paper's
    /// flip the torque every period in steady contact (docs/findings.md).
    pub control_period: f64,
    /// Simulated duration, s, in (0, 3600]. Default 20 (paper).
    pub duration: f64,
    /// A joint speed past this stops the run as diverged, rad/s, > 0. Default 100.
    pub max_joint_speed: f64,
}

impl Default for TimingSection {
    fn default() -> Self {
        Self {
            control_period: 0.0005,
            duration: 20.0,
            max_joint_speed: 100.0,
        }
    }
}

impl TimingSection {
    /// Range checks (keys `control_period`, `duration`, `max_joint_speed`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check(
            "control_period",
            self.control_period,
            |v| v > 0.0 && v <= 0.1,
            "0 < value ≤ 0.1 s",
        )?;
        check(
            "duration",
            self.duration,
            |v| v > 0.0 && v <= 3600.0,
            "0 < value ≤ 3600 s",
        )?;
        check(
            "max_joint_speed",
            self.max_joint_speed,
            |v| v > 0.0,
            "> 0 rad/s",
        )
    }
}

/// `[surface]`: the environment, law (48).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSection {
    /// Whether there is a surface at all (`true`/`false`). Default true.
    pub enabled: bool,
    /// Face position `x0`, m, finite: the surface occupies `x ≤ x0`. Default
    /// 0.0367 (= 0.3 e^(−0.5 · 4.2): first contact at 4.2 s, as in the paper's Fig. 4).
    pub x0: f64,
    /// Stiffness `G_E` of law (48), N/m, ≥ 0. Default 1.0 (paper).
    pub stiffness: f64,
    /// Damping `C_E` of law (48), N·s/m, ≥ 0. Default 0.1 (paper).
    pub damping: f64,
    /// A point of the face, world frame, m, finite. Default unset: `[x0, 0,
    /// 0]`. When set, `x0` is not read.
    pub point: Option<[f64; 3]>,
    /// The face's normal, out of the material toward the robot, finite and
    /// nonzero (normalised). Default `[1, 0, 0]`, the paper's wall. The task
    /// runs in the face's frame; a planar arm needs a normal in its plane.
    pub normal: [f64; 3],
    /// Coulomb friction coefficient `μ` on the face, ≥ 0: the tip feels
    /// `−μ F_n` along its sliding direction (regularised below 1 mm/s), the
    /// same law on both plants. Default 0 (the paper's frictionless wall).
    pub friction: f64,
    /// The face's extent, m, both > 0: a rectangle centred on the face's
    /// point, `[along t_1, along t_2]`, where `t_1` is world `y` projected
    /// onto the face (world `x` when the normal is within 25° of `y`) and
    /// `t_2 = n × t_1`. Past its edges nothing pushes, on both plants.
    /// Default `[3, 0.4]` (the paper's wall: `|y| ≤ 1.5`, `|z| ≤ 0.2`).
    pub size: [f64; 2],
}

impl Default for SurfaceSection {
    fn default() -> Self {
        let s = Surface::default();
        Self {
            enabled: true,
            x0: s.point[0],
            stiffness: s.stiffness,
            damping: s.damping,
            point: None,
            normal: s.normal,
            friction: s.friction,
            size: s.size,
        }
    }
}

impl SurfaceSection {
    /// The law (48) of this section, or `None` when there is no surface.
    pub fn surface(&self) -> Option<Surface> {
        self.enabled.then_some(self.law())
    }

    /// Range checks (the law's own; `normal` must be nonzero).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("x0", self.x0, |_| true, "a finite position, m")?;
        check_each("normal", &self.normal, |_| true, "finite")?;
        if Vector3::from(self.normal).norm() == 0.0 {
            return Err(InvalidSetting::new(
                "normal",
                format!("{:?}", self.normal),
                "a nonzero vector (out of the material, toward the robot)",
            ));
        }
        self.law().validate()
    }

    /// The face's offset along its normal, m: `x0` for the paper's wall.
    pub fn offset(&self) -> f64 {
        self.law().offset()
    }

    fn law(&self) -> Surface {
        let n = Vector3::from(self.normal);
        let len = n.norm();
        let normal = if len > 0.0 && len != 1.0 {
            (n / len).into()
        } else {
            self.normal
        };
        Surface {
            point: self.point.unwrap_or([self.x0, 0.0, 0.0]),
            normal,
            stiffness: self.stiffness,
            damping: self.damping,
            friction: self.friction,
            size: self.size,
        }
    }
}

/// Where the inner loop's joint target comes from (`controller.target`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    /// The paper's task: the outer loop modifies the reference, CLIK turns
    /// it into joint targets.
    #[default]
    Task,
    /// Hold the start pose `robot.q0`: the inner loop alone, `q_r = q0`,
    /// `q̇_r = q̈_r = 0` (a joint-space controller holding a pose, against
    /// gravity where it acts).
    Hold,
}

/// Which controller drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's scheme: optimal admittance + CLIK + saturated ADP critic.
    Adp,
    /// Baseline: optimal admittance + CLIK + computed torque
    /// (`[computed_torque]`), saturated at `±A`.
    ComputedTorque,
    /// Baseline: fixed mass–damper–spring admittance (`[fixed_admittance]`)
    /// + CLIK + the ADP critic.
    FixedAdmittance,
    /// `[open_loop]` torque profile.
    OpenLoop,
}

impl ControllerKind {
    /// The scenario spelling (`adp`, `computed_torque`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Adp => "adp",
            ControllerKind::ComputedTorque => "computed_torque",
            ControllerKind::FixedAdmittance => "fixed_admittance",
            ControllerKind::OpenLoop => "open_loop",
        }
    }
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `adp` (default, the paper's), `computed_torque`, `fixed_admittance`
    /// (the baselines) or `open_loop`.
    pub kind: ControllerKind,
    /// Where the inner loop's joint target comes from: `task` (default, the
    /// paper's: the outer loop and CLIK) or `hold` (`robot.q0`, held: the
    /// inner loop alone, for `adp` and `computed_torque`).
    pub target: TargetKind,
    /// `Λ = λ I` of the sliding variable `s = ė + Λ e`, 1/s, > 0. Default 10 (our choice: the paper gives no value).
    pub lambda: f64,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Adp,
            target: TargetKind::Task,
            lambda: 10.0,
        }
    }
}

impl ControllerSection {
    /// Range checks (key `lambda`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check("lambda", self.lambda, |v| v > 0.0, "> 0 1/s")
    }
}

/// The file format of the timeseries.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TimeseriesFormat {
    /// `timeseries.csv`: text, one line per row.
    #[default]
    Csv,
    /// `timeseries.arrow`: Arrow IPC file, `Float64` columns with the same
    /// labels, unit and meaning in each field's metadata.
    Arrow,
}

impl TimeseriesFormat {
    /// The file name it is written under.
    pub fn file_name(self) -> &'static str {
        match self {
            TimeseriesFormat::Csv => "timeseries.csv",
            TimeseriesFormat::Arrow => "timeseries.arrow",
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Write every k-th control step to `timeseries.csv`, 1..=1000000. Default 1.
    pub log_every: usize,
    /// Record the critic weights every this many steps (`weights.csv`),
    /// 0..=1000000 (0: never). Default 10.
    pub weight_log_every: usize,
    /// Write the PNG plots. Default true.
    pub plots: bool,
    /// Format of the timeseries: `csv` (default) or `arrow` (binary, for
    /// long runs; needs the `arrow` cargo feature, on in the command line).
    pub format: TimeseriesFormat,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            log_every: 1,
            weight_log_every: 10,
            plots: true,
            format: TimeseriesFormat::Csv,
        }
    }
}

impl OutputSection {
    /// Range checks (keys `log_every`, `weight_log_every`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_count("log_every", self.log_every, 1, 1_000_000)?;
        check_count("weight_log_every", self.weight_log_every, 0, 1_000_000)
    }
}
