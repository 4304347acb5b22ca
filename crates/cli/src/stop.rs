//! Ctrl-C: long commands (map, record, train, simulate-glove) finish
//! their current step, keep what they have, and exit cleanly.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Installs the handler; without one (another already installed), Ctrl-C
/// ends the process the usual way.
pub(crate) fn install() {
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));
}

/// Whether Ctrl-C was pressed.
pub(crate) fn requested() -> bool {
    STOP.load(Ordering::SeqCst)
}
