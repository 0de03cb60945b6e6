//! SIGINT, SIGTERM and SIGHUP as a flag the runner reads every control period
//! ([`crate::Runner::interrupted_by`]): the run then ends like a safety stop (zero volts,
//! the stop flag sent, the record committed; `amca drive` exits with code 5).
#![allow(unsafe_code)]

use std::sync::atomic::{AtomicI32, Ordering};

/// The last of SIGINT, SIGTERM, SIGHUP received (0: none).
pub static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    // Async-signal-safe: one atomic store.
    RECEIVED.store(sig, Ordering::Relaxed);
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP (replacing the default, which ends
/// the process without a word) for the first such signal; a second one ends the process.
/// Returns the flag.
pub fn install() -> std::io::Result<&'static AtomicI32> {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction is valid; the handler only stores to an atomic.
        let rc = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            // SA_RESETHAND: a second signal ends the process the default way (a commit
            // that hangs can still be interrupted).
            sa.sa_flags = libc::SA_RESTART | libc::SA_RESETHAND;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(&RECEIVED)
}
