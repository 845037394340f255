//! Which plant a run uses.

use serde::{Deserialize, Serialize};

/// Which plant to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    /// The model's own dynamics, integrated.
    Analytic,
    /// The Rapier multibody with a real plate.
    Rapier,
}

impl PlantKind {
    /// `"analytic"` or `"rapier"`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Analytic => "analytic",
            PlantKind::Rapier => "rapier",
        }
    }
}
