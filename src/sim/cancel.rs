//! Stopping a run from outside it (Ctrl-C in the app, a sweep's second
//! Ctrl-C), without process-wide state.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A shared stop flag. Clones share the flag: cancel one, and every run
/// holding a clone stops at its next check (every 64 control steps) with
/// `completed = false` and the stop reason `interrupted at t = … s`,
/// keeping the rows recorded so far.
///
/// ```
/// let token = adpsim::sim::CancelToken::new();
/// let seen_by_run = token.clone();
/// assert!(!seen_by_run.is_cancelled());
/// token.cancel();
/// assert!(seen_by_run.is_cancelled());
/// ```
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    /// A token not yet cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ask every run holding this token (or a clone) to stop. Safe to call
    /// from a signal-handler thread.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`CancelToken::cancel`] has been called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
