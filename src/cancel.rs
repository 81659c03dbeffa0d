//! Cancellation of a running simulation: a request shared between whoever may ask for the stop
//! (the command line's Ctrl-C / SIGTERM handler, a test, a program embedding the solver) and
//! the run, which hands it to its engine. Each run has its own, so that one of several runs in
//! a process can be stopped alone.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A stop request: clones share it. The engine polls it between steps and ends its frame early;
/// the driver (`sim::run`) writes that state as a final frame with its checkpoint, marks
/// run.json "interrupted" and returns, so that `--resume` continues the run.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A request not yet made.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ask the run to stop (safe from a signal handler's thread).
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
