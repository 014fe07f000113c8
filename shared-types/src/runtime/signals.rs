//! SIGINT/SIGTERM: one owner of the signals per process (iceoryx2's own
//! handler is disabled), a flag the loops check, and the liveness of a
//! peer process by pid (for the transports without nodes of their own).

use std::sync::atomic::{AtomicI32, Ordering};

static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    STOP_SIGNAL.store(sig, Ordering::Relaxed);
}

/// Install SIGINT and SIGTERM handlers that only set a flag (see
/// [`stop_requested`]); the loops check it and stop cleanly. iceoryx2's own
/// handler is disabled when its node is created, so there is one owner of
/// the signals.
pub fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: sigaction with a zeroed struct, an empty mask and a handler
        // that only performs an atomic store (async-signal-safe).
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The signal that asked us to stop, if any.
#[inline]
pub fn stop_requested() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// Whether process `pid` is still alive (not gone, not a zombie). Reads
/// `/proc/<pid>/stat` into stack buffers (no allocation: it may run inside
/// a real-time loop once a wait has stalled); used only on the slow path of
/// a wait.
pub fn process_alive(pid: u32) -> bool {
    use std::io::{Read, Write};
    use std::os::unix::ffi::OsStrExt;
    if pid == 0 {
        return true;
    }
    let mut path = [0u8; 32];
    let len = {
        let mut w = &mut path[..];
        if write!(w, "/proc/{pid}/stat").is_err() {
            return true;
        }
        32 - w.len()
    };
    let p = std::path::Path::new(std::ffi::OsStr::from_bytes(&path[..len]));
    let Ok(mut f) = std::fs::File::open(p) else {
        return false;
    };
    // "pid (comm) S ...": the state follows the last ')' of the first line;
    // the fields after it are numbers, so 512 bytes always contain it.
    let mut buf = [0u8; 512];
    let n = f.read(&mut buf).unwrap_or(0);
    let line = &buf[..n];
    let state = line
        .iter()
        .rposition(|&b| b == b')')
        .and_then(|i| line[i + 1..].iter().find(|b| !b.is_ascii_whitespace()));
    !matches!(state, Some(b'Z') | Some(b'X') | Some(b'x'))
}
