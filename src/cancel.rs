//! Cancellation of a running simulation (Ctrl-C, SIGTERM): one process-wide flag that the
//! command line sets and the engines poll between steps, below the driver that reports it.

static INTERRUPT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Ask the running simulation to stop (Ctrl-C, SIGTERM): the engines end the frame early and
/// the driver writes that state as a final frame, marks run.json "interrupted" and returns.
pub fn request_interrupt() {
    INTERRUPT.store(true, std::sync::atomic::Ordering::SeqCst);
}

pub fn interrupted() -> bool {
    INTERRUPT.load(std::sync::atomic::Ordering::Relaxed)
}
