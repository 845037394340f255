//! The verdict: whether a run did its task, as a list of checks, each a
//! measured value against a threshold that is a setting (`[verdict]`).
//!
//! Contact alone is not the task: a run that keeps touching the face while
//! tracking at centimetres, pressing with the wrong force or holding the
//! tool askew has failed it. Each check applies only where its quantity
//! exists (a held pose tracks no path in contact; a planar task holds no
//! orientation); a check that does not apply is absent, not passed.

use super::summary::{Summary, TaskOutcome};
use crate::config::{check, InvalidSetting};
use serde::{Deserialize, Serialize};

/// The thresholds the verdict judges a run by; the scenario's `[verdict]`
/// section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct VerdictConfig {
    /// Largest RMS tracking error along the surface's normal, `(p − p_r)·n`,
    /// from first contact to the end, m, ≥ 0. Default 0.005.
    pub tracking_normal_rms_m: f64,
    /// Largest RMS tracking error along the face (the error's part normal
    /// to `n`) over the same span, m, ≥ 0. Default 0.005.
    pub tracking_tangential_rms_m: f64,
    /// Largest relative difference between the steady penetration and the
    /// law's prediction for the gain used (`|d − d_law| / d_law`); with
    /// [`penetration_floor_m`](Self::penetration_floor_m), the tolerance is
    /// the larger of the two. ≥ 0, default 0.1.
    pub penetration_relative: f64,
    /// Absolute tolerance on the steady penetration, m: what a
    /// near-zero prediction is judged by, ≥ 0. Default 1e-4.
    pub penetration_floor_m: f64,
    /// Largest angle between the tool's orientation and its target over the
    /// run, rad, when the task holds one; in [0, π]. Default 0.1.
    pub orientation_max_rad: f64,
    /// Largest fraction of (step, joint) torque samples at the actuator's
    /// bound (`|τ| ≥ 0.99 A`), in [0, 1]. Default 0.05.
    pub saturated_fraction: f64,
    /// Largest torque-command oscillation at half the control rate, as a
    /// fraction of each joint's bound (see `command_chatter_nm`), ≥ 0.
    /// Default 0.01.
    pub chatter_fraction: f64,
}

impl Default for VerdictConfig {
    fn default() -> Self {
        Self {
            tracking_normal_rms_m: 0.005,
            tracking_tangential_rms_m: 0.005,
            penetration_relative: 0.1,
            penetration_floor_m: 1e-4,
            orientation_max_rad: 0.1,
            saturated_fraction: super::SATURATION_WARNING,
            chatter_fraction: super::CHATTER_WARNING,
        }
    }
}

impl VerdictConfig {
    /// Check every field against its range; the error's key is the bare
    /// field name.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let at_least_0 = |v: f64| v >= 0.0;
        for (key, v) in [
            ("tracking_normal_rms_m", self.tracking_normal_rms_m),
            ("tracking_tangential_rms_m", self.tracking_tangential_rms_m),
            ("penetration_relative", self.penetration_relative),
            ("penetration_floor_m", self.penetration_floor_m),
            ("chatter_fraction", self.chatter_fraction),
        ] {
            check(key, v, at_least_0, "a number >= 0")?;
        }
        check(
            "orientation_max_rad",
            self.orientation_max_rad,
            |v| (0.0..=std::f64::consts::PI).contains(&v),
            "an angle in [0, π] rad",
        )?;
        check(
            "saturated_fraction",
            self.saturated_fraction,
            |v| (0.0..=1.0).contains(&v),
            "a fraction in [0, 1]",
        )
    }
}

/// What a check measured: a number, or (for the contact) the outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Measured {
    /// A number in the check's unit.
    Number(f64),
    /// A word, e.g. the contact's outcome `contact_lost`.
    Text(String),
}

/// One check of the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Its name, e.g. `tracking_normal`.
    pub name: String,
    /// What was measured.
    pub measured: Measured,
    /// What it is judged against: the largest value that passes, or the
    /// outcome that does.
    pub threshold: Measured,
    /// The unit of `measured` and `threshold` (empty for a word or a ratio).
    pub unit: String,
    /// The setting that sets the threshold (`verdict.…`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
    /// Whether the run passed it.
    pub passed: bool,
}

/// `summary.json`'s `verdict`: every check that applies to the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Whether every check passed.
    pub passed: bool,
    /// The checks, in a fixed order: completed, contact, tracking along
    /// the normal and the face, penetration, orientation, saturation,
    /// chatter, link contact.
    pub checks: Vec<Check>,
}

impl Verdict {
    /// The checks that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.passed)
    }
}

fn number(name: &str, measured: f64, threshold: f64, unit: &str, key: &str) -> Check {
    Check {
        name: name.into(),
        measured: Measured::Number(measured),
        threshold: Measured::Number(threshold),
        unit: unit.into(),
        key: Some(format!("verdict.{key}")),
        // NaN fails.
        passed: measured <= threshold,
    }
}

/// Judge the run `s` summarises by `cfg`.
pub fn judge(s: &Summary, cfg: &VerdictConfig) -> Verdict {
    let mut checks = vec![Check {
        name: "completed".into(),
        measured: Measured::Text(if s.completed { "yes" } else { "no" }.into()),
        threshold: Measured::Text("yes".into()),
        unit: String::new(),
        key: None,
        passed: s.completed,
    }];
    if s.task != TaskOutcome::NoSurface {
        checks.push(Check {
            name: "contact".into(),
            measured: Measured::Text(s.task.as_str().into()),
            threshold: Measured::Text(TaskOutcome::ContactHeld.as_str().into()),
            unit: String::new(),
            key: None,
            passed: s.task == TaskOutcome::ContactHeld,
        });
    }
    // Tracking is judged only where there is a path to track in contact.
    if s.cost_admittance.is_some() {
        if let Some(e) = s.tracking_rms_normal_m {
            checks.push(number(
                "tracking_normal",
                e,
                cfg.tracking_normal_rms_m,
                "m",
                "tracking_normal_rms_m",
            ));
        }
        if let Some(e) = s.tracking_rms_tangential_m {
            checks.push(number(
                "tracking_tangential",
                e,
                cfg.tracking_tangential_rms_m,
                "m",
                "tracking_tangential_rms_m",
            ));
        }
    }
    if let (Some(d), Some(law)) = (s.steady_penetration_m, s.predicted_penetration_m) {
        let tol = (cfg.penetration_relative * law.abs()).max(cfg.penetration_floor_m);
        checks.push(number(
            "penetration_vs_law",
            (d - law).abs(),
            tol,
            "m",
            "penetration_relative",
        ));
    }
    if let Some(a) = s.orientation_error_max_rad {
        checks.push(number(
            "orientation",
            a,
            cfg.orientation_max_rad,
            "rad",
            "orientation_max_rad",
        ));
    }
    checks.push(number(
        "saturation",
        s.saturated_fraction,
        cfg.saturated_fraction,
        "",
        "saturated_fraction",
    ));
    if let Some(chatter) = &s.command_chatter_nm {
        // The worst joint, as a fraction of its bound.
        let worst = chatter
            .iter()
            .zip(&s.torque_limit_nm)
            .map(|(a, lim)| a / lim)
            .fold(0.0, f64::max);
        checks.push(number(
            "chatter",
            worst,
            cfg.chatter_fraction,
            "",
            "chatter_fraction",
        ));
    }
    if let Some(l) = &s.link_contact {
        checks.push(Check {
            name: "link_contact".into(),
            measured: Measured::Number(l.duration_s),
            threshold: Measured::Number(0.0),
            unit: "s".into(),
            key: Some("robot.link_collisions".into()),
            passed: l.onset_s.is_none(),
        });
    }
    Verdict {
        passed: checks.iter().all(|c| c.passed),
        checks,
    }
}

impl std::fmt::Display for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let show = |m: &Measured| match m {
            Measured::Number(v) => format!("{v:.3e}"),
            Measured::Text(t) => t.clone(),
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let (m, t) = (show(&self.measured), show(&self.threshold));
        match (&self.measured, self.passed) {
            (Measured::Text(_), true) => write!(f, "{}: {m}", self.name),
            (Measured::Text(_), false) => write!(f, "{}: {m} (needs {t})", self.name),
            (Measured::Number(_), true) => write!(f, "{}: {m}{unit} <= {t}{unit}", self.name),
            (Measured::Number(_), false) => {
                write!(f, "{}: {m}{unit} > {t}{unit}", self.name)?;
                match &self.key {
                    Some(k) => write!(f, " ({k})"),
                    None => Ok(()),
                }
            }
        }
    }
}
