//! The integration tests, one module per subject, built as one test binary:
//! each test binary links the whole library and its dependencies, so one
//! binary instead of thirty saves disk, link time, and the relink per
//! mutant under `cargo mutants`.
//!
//! Run one subject with `cargo test --test it paper::`, one test by its
//! name. Tests that change the process's environment live in binaries of
//! their own (`tests/ros_package_path.rs`).

mod admittance;
mod are_reference;
mod blocks;
mod chatter;
#[cfg(feature = "cli")]
mod cli;
mod clik;
mod common;
mod contact_force;
mod critic_basis;
mod docs;
mod fleet;
mod fuzz;
mod inertia;
mod integrators;
mod interaction3d;
mod layout;
mod learning;
mod link_collisions;
mod mesh_paths;
mod model;
mod model_fixtures;
mod outcomes;
#[cfg(feature = "cli")]
mod paper;
#[cfg(feature = "cli")]
mod pinned;
mod plant_step;
mod plants;
mod prismatic;
mod rapier_plant;
#[cfg(feature = "cli")]
mod realism;
#[cfg(all(feature = "render", feature = "cli"))]
mod render;
mod scenario;
mod start_pose;
mod stiffness;
#[cfg(feature = "cli")]
mod sweep;
#[cfg(all(feature = "render", feature = "cli"))]
mod tip_contact;
mod verdict;
mod video;
