//! adpsim: a simulation testbed for robot–environment interaction control.
//!
//! It implements, runs and verifies the scheme of Zhan, Huang, Yang (2021),
//! *Adaptive dynamic programming enhanced admittance control for robots with
//! environment interaction and actuator saturation*, on two plants behind one
//! interface: the Rapier physics engine with a real contact surface, and the
//! analytic model the paper's proofs assume.
//!
//! Layout: [`model`] (URDF → kinematics and dynamics), [`plant`] (the two
//! plants), [`control`] (controller blocks), [`sim`] (the runner and
//! recorder), [`scenario`] (scenario files and the commands' jobs).

// Numerical code indexes several arrays with one index; iterators would hide that.
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod control;
pub mod model;
pub mod plant;
pub mod plot;
pub mod render;
pub mod scenario;
pub mod sim;
