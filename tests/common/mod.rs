//! Helpers shared by the integration tests.

/// The library's seeded generator, under the name the tests use.
pub use adpsim::sim::SplitMix64 as Rng;
