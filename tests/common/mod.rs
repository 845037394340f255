//! Helpers shared by the integration tests.

/// The library's seeded generator, under the name the tests use.
#[allow(unused_imports)]
pub use adpsim::sim::SplitMix64 as Rng;

/// Control steps in `duration` seconds at the built-in control period.
#[allow(dead_code)]
pub fn steps(duration: f64) -> usize {
    (duration / adpsim::scenario::Scenario::default().timing.control_period).round() as usize
}
