//! Ctrl-C / SIGTERM: the handler only sets a flag (async-signal-safe); every station's radio
//! thread polls it each exchange, commands zero speed to all robots at once, and keeps sending
//! zeros until the process unwinds and the station is dropped (which sends a final zero round).

use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_signal: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Install the SIGINT and SIGTERM handlers (the process no longer dies on Ctrl-C: the control
/// loop must poll [`interrupted`] and return so that Drop runs).
pub fn install_interrupt_handler() -> std::io::Result<()> {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        let previous =
            unsafe { libc::signal(signal, on_signal as *const () as libc::sighandler_t) };
        if previous == libc::SIG_ERR {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Has SIGINT or SIGTERM arrived?
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// Raise the flag by hand (tests, or a supervisor that wants every station stopped).
pub fn request_interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}
