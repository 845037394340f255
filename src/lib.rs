//! adpsim: a simulation testbed for robot–environment interaction control.
//!
//! It implements, runs and verifies the scheme of Zhan, Huang, Yang (2021),
//! *Adaptive dynamic programming enhanced admittance control for robots with
//! environment interaction and actuator saturation*, on two plants behind one
//! interface: the Rapier physics engine with a real contact surface, and the
//! analytic model the paper's proofs assume.
//!
//! The layers depend one way: [`model`] (URDF → kinematics and dynamics) →
//! [`plant`] (the two plants) → [`control`] (controller blocks) → [`sim`]
//! (the runner and its record) → [`analysis`] (record → summary). A
//! [`scenario`] is data; [`setup`] builds it once into a model, plant and
//! controller; [`experiment`] runs the task and the probing episode. The
//! commands live in `app` (feature `cli`), the renderer in [`render`]
//! (its GPU parts behind feature `render`).
//!
//! # Example
//!
//! Build the paper's arm, the analytic plant and the paper's controller,
//! run one second and read the summary:
//!
//! ```
//! use adpsim::plant::PlantKind;
//! use adpsim::scenario::Scenario;
//! use adpsim::sim::CancelToken;
//! use adpsim::{analysis, setup, sim};
//!
//! let mut s = Scenario::default(); // the paper's values
//! s.timing.duration = 1.0;
//! let model = setup::load_model(&s)?;
//! let k = setup::optimal_gain(&s)?; // K_e^opt from the ARE (11)
//! let mut run = setup::Setup::task(&s, PlantKind::Analytic, &model, k, &CancelToken::new())?;
//! let result = sim::run(run.plant.as_mut(), run.controller.as_controller(), &run.options);
//! let summary = analysis::summarise(&run.summary, &result, 0, None)?;
//! assert!(summary.completed && summary.steps == 2000); // 1 s of 0.5 ms periods
//! assert_eq!(run.controller.nodes(), 49); // the critic's 7 × 7 grid
//! assert_eq!(result.log.names.len(), 1 + 49); // its weight log: t, w0 … w48
//! assert!(summary.contact_onset_s.is_none()); // the surface is reached at 4.2 s
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]
#![forbid(unsafe_code)]
// Numerical code indexes several arrays with one index; iterators would hide that.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
#[cfg(feature = "cli")]
pub mod app;
pub mod config;
pub mod control;
pub mod experiment;
#[cfg(any(feature = "cli", feature = "render"))]
pub mod font;
pub mod model;
pub mod plant;
pub mod render;
pub mod scenario;
pub mod setup;
pub mod sim;
#[cfg(any(feature = "cli", feature = "render"))]
pub mod ticks;
