//! The critic's settings and the layout of its basis.

use crate::config::{check, check_each, InvalidSetting};

/// The layout of the critic's radial basis (`critic.basis`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CriticBasis {
    /// `grid` for n ≤ 2 joints (the paper's), `additive` for more (a first
    /// rule, to be tuned by measurement).
    #[default]
    Auto,
    /// The n-fold product grid of `centres` (k values per axis): kⁿ nodes
    /// `S_j(s) = exp(−‖s − c_j‖²/η²)`.
    Grid,
    /// One grid of `centres` per joint: k·n nodes
    /// `S_{i,c}(s) = exp(−(s_i − c)²/η²)`, each on one joint's `s_i` alone
    /// (the value `Ĵ` is a sum of per-joint terms).
    Additive,
}

impl CriticBasis {
    /// The layout `n` joints get: [`CriticBasis::Auto`] resolved (grid for
    /// n ≤ 2, additive above), the others as they are.
    pub fn resolve(self, n: usize) -> CriticBasis {
        match self {
            CriticBasis::Auto if n <= 2 => CriticBasis::Grid,
            CriticBasis::Auto => CriticBasis::Additive,
            other => other,
        }
    }

    /// The node count `l` for `k` values per axis and `n` joints (`kⁿ` for
    /// the grid, `k·n` additive); `None` if it overflows `usize`.
    pub fn nodes(self, k: usize, n: usize) -> Option<usize> {
        match self.resolve(n) {
            CriticBasis::Additive => k.checked_mul(n),
            _ => u32::try_from(n).ok().and_then(|e| k.checked_pow(e)),
        }
    }
}

/// The coordinates of the error dynamics the critic works in
/// (`critic.coordinates`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CriticCoordinates {
    /// The paper's: the sliding variable `s` (rad/s) and the joint torques
    /// `τ` (N·m) as they come, input matrix `g = M⁻¹`.
    #[default]
    Joint,
    /// With `M(q) = U D Uᵀ` (`U` unit lower triangular, `D` diagonal,
    /// from the Cholesky factor), every control step the critic
    /// works on `s̃ = Uᵀ s` (rad/s) and commands `u = D⁻¹ U⁻¹ τ` (rad/s²),
    /// so its error dynamics `ds̃/dt = Uᵀ f + u` are n decoupled
    /// integrators: input matrix `I` on any arm, in any pose. The paper's
    /// uniform `Q`, `R`, centres and `η` then weigh every joint alike. The
    /// bound on `u_k` is chosen so that `|τ_i| ≤ A_i` still holds by
    /// construction (see `AdpCritic`).
    Decoupled,
}

/// Critic settings (paper Sec. 4.1 values as defaults). Scenario section `[critic]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CriticConfig {
    /// Torque bounds `A_i`, N·m, each > 0: n entries (one per joint) or one
    /// for every joint (default `[6]`). Not a scenario key: the scenario
    /// sets it from `robot.torque_limit`, the actuator's bound.
    #[serde(skip)]
    pub torque_bound: Vec<f64>,
    /// Node layout: `auto` (default), `grid` (the paper's) or `additive`.
    pub basis: CriticBasis,
    /// Per-axis node coordinates; the centres are their n-fold grid, or one
    /// copy per joint with `basis = "additive"`
    /// (default `[−1.5, −0.5, −0.1, 0, 0.1, 0.5, 1.5]`: 49 nodes for n = 2).
    pub centres: Vec<f64>,
    /// RBF width `η` of `S_j(s) = exp(−‖s − c_j‖²/η²)`, > 0 (default 0.6).
    pub eta: f64,
    /// Learning rate `α_H` of the update (45), ≥ 0 (default 30).
    pub alpha_h: f64,
    /// State weight: `Q = q I` in `ψ(s) = sᵀ Q s`, ≥ 0 (default 200).
    pub q: f64,
    /// Control weight: `R = r I` in `U(τ)` (21), > 0 (default 0.006).
    pub r: f64,
    /// Robustifying term `F1` of (45), every entry, finite (default 1e−6).
    pub f1: f64,
    /// Robustifying term `F2 = f2 I` of (45), finite (default 1e−8).
    pub f2: f64,
    /// Initial weights `ŵ(0)`, finite: one number for every node (default
    /// 0, the paper's untrained start), a list of one per node in the
    /// order of `weights.csv`'s columns `w0, w1, …`, or the name of a
    /// `weights.csv` an earlier run wrote, whose last row is taken (a
    /// relative name is read beside the scenario file when it is there,
    /// else from the working directory). With `alpha_h = 0` the weights
    /// stay where they start.
    pub w0: InitialWeights,
    /// The coordinates of the error dynamics the critic works in: `joint`
    /// (default, the paper's) or `decoupled` (input matrix `I` on any arm,
    /// in any pose: for arms whose inertias are far from the paper's arm's
    /// or differ widely between joints; docs/scheme.md §7).
    pub coordinates: CriticCoordinates,
}

impl Default for CriticConfig {
    fn default() -> Self {
        Self {
            torque_bound: vec![6.0],
            basis: CriticBasis::Auto,
            centres: vec![-1.5, -0.5, -0.1, 0.0, 0.1, 0.5, 1.5],
            eta: 0.6,
            alpha_h: 30.0,
            q: 200.0,
            r: 0.006,
            f1: 1e-6,
            f2: 1e-8,
            w0: InitialWeights::All(0.0),
            coordinates: CriticCoordinates::Joint,
        }
    }
}

impl CriticConfig {
    /// Range checks (keys are the field names; `torque_bound[i]` per entry).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if self.torque_bound.is_empty() {
            return Err(InvalidSetting::new(
                "torque_bound",
                "[]",
                "one bound per joint, or one for all",
            ));
        }
        check_each("torque_bound", &self.torque_bound, |v| v > 0.0, "> 0 N·m")?;
        check("eta", self.eta, |v| v > 0.0, "> 0")?;
        check("alpha_h", self.alpha_h, |v| v >= 0.0, "≥ 0")?;
        check("q", self.q, |v| v >= 0.0, "≥ 0")?;
        check("r", self.r, |v| v > 0.0, "> 0")?;
        check("f1", self.f1, |_| true, "finite")?;
        check("f2", self.f2, |_| true, "finite")?;
        match &self.w0 {
            InitialWeights::All(w) => check("w0", *w, |_| true, "finite")?,
            InitialWeights::PerNode(w) => check_each("w0", w, |_| true, "finite")?,
            InitialWeights::File(f) if f.trim().is_empty() => {
                return Err(InvalidSetting::new("w0", "\"\"", "a weights.csv file name"))
            }
            InitialWeights::File(_) => {}
        }
        if self.centres.is_empty() || self.centres.iter().any(|v| !v.is_finite()) {
            return Err(InvalidSetting::new(
                "centres",
                format!("{:?}", self.centres),
                "a non-empty list of finite numbers",
            ));
        }
        Ok(())
    }

    /// [`validate`](Self::validate), and the checks that need the joint
    /// count `n`: `torque_bound` has 1 or n entries, the node count
    /// stays below 2²⁴, and a list `w0` has one entry per node.
    pub fn validate_for(&self, n: usize) -> Result<(), InvalidSetting> {
        self.validate()?;
        let nb = self.torque_bound.len();
        if nb != 1 && nb != n {
            return Err(InvalidSetting::new(
                "torque_bound",
                format!("{nb} entries"),
                format!("1 entry or {n} (one per joint)"),
            ));
        }
        match self.basis.nodes(self.centres.len(), n) {
            Some(l) if l <= MAX_NODES => match &self.w0 {
                InitialWeights::PerNode(w) if w.len() != l => Err(InvalidSetting::new(
                    "w0",
                    format!("{} entries", w.len()),
                    format!(
                        "one number for every node, or {l} (one per node of the {:?} basis)",
                        self.basis.resolve(n)
                    ),
                )),
                _ => Ok(()),
            },
            l => Err(InvalidSetting::new(
                "basis",
                format!(
                    "{:?} ({} nodes for {n} joints)",
                    self.basis.resolve(n),
                    l.map_or("too many".to_string(), |l| l.to_string())
                ),
                format!("at most {MAX_NODES} nodes: fewer centres, or basis = \"additive\""),
            )),
        }
    }
}

/// `critic.w0`: the initial weights `ŵ(0)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum InitialWeights {
    /// The same value on every node.
    All(f64),
    /// One value per node, in node order (`weights.csv`'s `w0, w1, …`).
    PerNode(Vec<f64>),
    /// A `weights.csv` file: its last row. Read when the controller is
    /// built (`setup`), which puts the row in its place.
    File(String),
}

impl InitialWeights {
    /// The `l` weights.
    ///
    /// # Panics
    ///
    /// If a list does not have `l` entries (refused with its key by
    /// [`CriticConfig::validate_for`]), or for a file not yet read.
    pub fn weights(&self, l: usize) -> Vec<f64> {
        match self {
            InitialWeights::File(f) => panic!("critic: the weights file {f} was not read"),
            InitialWeights::All(w) => vec![*w; l],
            InitialWeights::PerNode(w) => {
                assert_eq!(
                    w.len(),
                    l,
                    "critic: {} initial weights for {l} nodes",
                    w.len()
                );
                w.clone()
            }
        }
    }
}

/// The largest node count [`CriticConfig::validate_for`] accepts: 2²⁴
/// (7⁸ ≈ 5.8 million fits, 7⁹ does not); the grid's gradient alone is
/// 8·l·n bytes, and a step costs O(l·n).
const MAX_NODES: usize = 1 << 24;
