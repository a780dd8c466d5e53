//! How the processes of a run take signals, so that every way of stopping a run ends it the same
//! way: robots brought to a safe stop, the recording finished, the summary written.
//!
//! - The launcher turns SIGINT (Ctrl-C), SIGTERM (`systemctl stop`, `docker stop`, `timeout`)
//!   and SIGHUP (the terminal went away) into a stop request ([`stop_requested`]) and shuts the
//!   run down in order; `coop run` then exits with 128 + the signal's number, as a shell reports
//!   a process killed by it, so scripts can tell a stopped run from a failed one.
//! - A child ignores SIGINT (the launcher, which got the same Ctrl-C, stops it in order) and
//!   takes SIGTERM and SIGHUP as a stop request too. It gets SIGTERM when the launcher dies
//!   (`PR_SET_PDEATHSIG`): the recorder then still finishes its file, every agent stops its
//!   robot.
//!
//! The handlers only store the signal's number. They are installed without `SA_RESTART`, so a
//! blocking wait returns early (EINTR) and its loop sees the request at once. SIGSTOP and SIGCONT
//! need nothing: every wait of the run treats an interrupted sleep as a spurious wake-up.

use std::sync::atomic::{AtomicI32, Ordering};

/// The signal that asked this process to stop (0: none yet).
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(signal: libc::c_int) {
    // Keep the first: a second Ctrl-C while stopping must not change the exit code.
    let _ = STOP_SIGNAL.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
}

/// Installs `handler` for `signal` without `SA_RESTART`.
fn install(signal: libc::c_int, handler: libc::sighandler_t) {
    // SAFETY: a zeroed sigaction with an empty mask is valid; the handler only touches an atomic.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = handler;
        action.sa_flags = 0;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(signal, &action, std::ptr::null_mut());
    }
}

fn stop_handler() -> libc::sighandler_t {
    on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t
}

/// The launcher: SIGINT, SIGTERM and SIGHUP request a stop.
pub fn install_launcher() {
    for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        install(s, stop_handler());
    }
}

/// A child process of a run: SIGINT ignored, SIGTERM and SIGHUP request a stop, and SIGTERM
/// arrives when the launcher dies.
pub fn install_child() {
    install(libc::SIGINT, libc::SIG_IGN);
    for s in [libc::SIGTERM, libc::SIGHUP] {
        install(s, stop_handler());
    }
    // SAFETY: plain prctl with constant arguments.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
    }
}

/// The signal that asked this process to stop, if one did.
pub fn stop_requested() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The conventional name of a stop signal, for messages.
pub fn name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT (Ctrl-C)",
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}
