//! Helpers shared by the integration tests.

pub mod fleet;

/// The library's seeded generator, under the name the tests use.
#[allow(unused_imports)]
pub use adpsim::sim::SplitMix64 as Rng;

/// Control steps in `duration` seconds at the built-in control period.
#[allow(dead_code)]
pub fn steps(duration: f64) -> usize {
    (duration / adpsim::scenario::Scenario::default().timing.control_period).round() as usize
}

/// An output folder under the system's temporary folder,
/// `adpsim-{prefix}-{pid}-{name}`, empty at the start (an earlier one is
/// removed) and removed when the test that made it passes: the tests'
/// outputs (a `reproduce` folder is over 100 MB) do not pile up on the
/// disk. A failing test's folder is kept, to be looked at.
#[allow(dead_code)]
pub struct OutDir(std::path::PathBuf);

#[allow(dead_code)]
impl OutDir {
    /// The folder for `name` in a test file's `prefix`.
    pub fn new(prefix: &str, name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("adpsim-{prefix}-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        OutDir(p)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

impl std::ops::Deref for OutDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for OutDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for OutDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}
