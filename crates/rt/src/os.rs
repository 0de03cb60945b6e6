//! The operating-system side of a real-time thread: SCHED_FIFO, memory locking, CPU
//! pinning and timer slack, each tried and its outcome recorded (never fatal).
#![allow(unsafe_code)]

use serde::{Deserialize, Serialize};

/// What the process was allowed to do (written to summary.json as `realtime`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RealtimeSetup {
    /// SCHED_FIFO at the requested priority: "granted", "refused: …" or "not requested".
    pub sched_fifo: String,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub mlockall: String,
    /// Pinned to this CPU.
    pub cpu_pinning: String,
    /// Timer slack of the thread set to 1 ns (normal threads otherwise sleep ~50 µs late).
    pub timer_slack: String,
}

fn outcome(rc: libc::c_int, ok: String) -> String {
    if rc == 0 {
        ok
    } else {
        format!("refused: {}", std::io::Error::last_os_error())
    }
}

/// The first CPU in the calling thread's affinity mask.
pub fn first_allowed_cpu() -> Option<usize> {
    allowed_cpus(false)
}

/// The last CPU in the calling thread's affinity mask.
pub fn last_allowed_cpu() -> Option<usize> {
    allowed_cpus(true)
}

fn allowed_cpus(last: bool) -> Option<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; the kernel fills it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        let mut cpus = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set));
        if last { cpus.next_back() } else { cpus.next() }
    }
}

/// Tries to make the calling thread real-time (when `enable`): mlockall, pinning to `cpu`
/// (default: the last allowed CPU), SCHED_FIFO at `priority`; always sets a 1 ns timer
/// slack. Returns what was granted.
pub fn make_realtime(enable: bool, priority: i32, cpu: Option<usize>) -> RealtimeSetup {
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes an integer and affects only this thread.
    let slack = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    let timer_slack = outcome(slack, "1 ns".into());
    if !enable {
        let off = "not requested".to_string();
        return RealtimeSetup {
            sched_fifo: off.clone(),
            mlockall: off.clone(),
            cpu_pinning: off,
            timer_slack,
        };
    }
    // SAFETY: plain system calls on the calling thread/process with valid arguments.
    let mlockall = outcome(
        unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) },
        "granted".into(),
    );
    let cpu_pinning = match cpu.or_else(last_allowed_cpu) {
        None => "refused: no allowed CPU found".to_string(),
        Some(c) if c >= libc::CPU_SETSIZE as usize => format!("refused: CPU {c} out of range"),
        Some(c) => {
            // SAFETY: a zeroed cpu_set_t is valid; c < CPU_SETSIZE.
            let rc = unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(c, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
            };
            outcome(rc, format!("CPU {c}"))
        }
    };
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self is always valid; param is initialised.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    let sched_fifo = if rc == 0 {
        format!("granted (priority {priority})")
    } else {
        format!("refused: {}", std::io::Error::from_raw_os_error(rc))
    };
    RealtimeSetup {
        sched_fifo,
        mlockall,
        cpu_pinning,
        timer_slack,
    }
}

/// Back to SCHED_OTHER for the calling thread (after a run, so a test thread does not
/// stay real-time).
pub fn make_normal() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as above.
    unsafe {
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param);
    }
}
