//! Real-time hygiene of one process, applied once at start-up: a PM QoS
//! request (`/dev/cpu_dma_latency` held at 0 for the life of the process,
//! so an idle CPU polls instead of halting), SCHED_FIFO at a priority,
//! locked memory (`mlockall`, pages locked as they fault in), a 1 ns timer
//! slack and a CPU placement. Each item has an off switch; one that is not
//! permitted is reported once as a warning and the process carries on.
//! [`Applied::report`] says what is actually in force (for `summary.json`
//! and the Hello), read back from the kernel where it can be.

use crate::record::summary::{Hygiene, SchedPolicy};
use std::fs::File;

/// What a process asks for.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HygieneConfig {
    /// SCHED_FIFO at this priority (1..=99); None = SCHED_OTHER.
    pub fifo: Option<i32>,
    /// Hold a PM QoS request at 0 µs.
    pub pm_qos: bool,
    /// Lock memory.
    pub mlockall: bool,
    /// Timer slack 1 ns.
    pub timer_slack: bool,
    /// Run only on these CPUs (None = wherever the kernel likes).
    pub cpus: Option<Vec<usize>>,
}

/// The PM QoS device; `COSIM_PM_QOS_DEVICE` replaces it (tests use a path
/// that cannot be opened to see the warning).
pub(crate) const PM_QOS_DEVICE: &str = "/dev/cpu_dma_latency";

/// The hygiene in force; keeps the PM QoS request open while it lives.
#[derive(Debug)]
pub struct Applied {
    /// What is in force.
    pub report: Hygiene,
    /// Warning lines, one per item that could not be applied.
    pub warnings: Vec<String>,
    _qos: Option<File>,
}

/// Apply `cfg` to the calling process (all its threads created later
/// inherit the policy, affinity and slack).
pub fn apply(cfg: &HygieneConfig) -> Applied {
    let mut warnings = Vec::new();
    let last_os = || std::io::Error::last_os_error();
    if cfg.timer_slack && !set_timer_slack_1ns() {
        warnings.push(format!("could not reduce the timer slack ({})", last_os()));
    }
    if let Some(cpus) = &cfg.cpus {
        if let Err(e) = pin(cpus) {
            warnings.push(e);
        }
    }
    if let Some(prio) = cfg.fifo {
        if !set_fifo(prio) {
            warnings.push(format!(
                "SCHED_FIFO not permitted ({}); running SCHED_OTHER (--no-fifo silences this)",
                last_os()
            ));
        }
    }
    let mut locked = false;
    if cfg.mlockall {
        // Lock on fault: the record's large sparse mapping is locked page by
        // page as it is written, never all at once.
        // SAFETY: plain syscall with flag constants.
        let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE | libc::MCL_ONFAULT) };
        if r == 0 {
            locked = true;
        } else {
            warnings.push(format!(
                "mlockall not permitted ({}); pages may fault (--no-mlockall silences this)",
                last_os()
            ));
        }
    }
    let mut qos = None;
    if cfg.pm_qos {
        let dev = std::env::var("COSIM_PM_QOS_DEVICE").unwrap_or_else(|_| PM_QOS_DEVICE.into());
        match hold_pm_qos(&dev) {
            Ok(f) => qos = Some(f),
            Err(e) => warnings.push(format!(
                "cannot hold a PM QoS request on {dev} ({e}); idle CPUs may sleep deeply (--no-pm-qos silences this)"
            )),
        }
    }
    let report = current(locked, qos.is_some());
    Applied {
        report,
        warnings,
        _qos: qos,
    }
}

fn hold_pm_qos(dev: &str) -> std::io::Result<File> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new().write(true).open(dev)?;
    // The request is a 32-bit latency in µs; it holds while the file is open.
    f.write_all(&0i32.to_ne_bytes())?;
    Ok(f)
}

fn pin(cpus: &[usize]) -> Result<(), String> {
    if cpus.is_empty() {
        return Ok(());
    }
    if let [one] = cpus {
        let cores = core_affinity::get_core_ids().unwrap_or_default();
        return match cores.iter().find(|c| c.id == *one) {
            Some(core) if core_affinity::set_for_current(*core) => Ok(()),
            Some(_) => Err(format!("cannot pin to CPU {one}; not pinned")),
            None => Err(format!(
                "CPU {one} does not exist (CPUs: {:?}); not pinned",
                cores.iter().map(|c| c.id).collect::<Vec<_>>()
            )),
        };
    }
    if !set_affinity(&cpu_set(cpus)?) {
        return Err(format!(
            "cannot pin to CPUs {cpus:?} ({}); not pinned",
            std::io::Error::last_os_error()
        ));
    }
    Ok(())
}

// The kernel calls of a placement, on the calling process. They allocate
// nothing and take no lock, so a child may make them between fork and
// exec (the supervisor places a foreign process so). Each returns whether
// it took; errno says why not.

/// A 1 ns timer slack.
pub fn set_timer_slack_1ns() -> bool {
    // SAFETY: prctl with integer arguments only.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) == 0 }
}

/// Run only on the CPUs of `set` ([`cpu_set`]).
pub fn set_affinity(set: &libc::cpu_set_t) -> bool {
    // SAFETY: sched_setaffinity reads the set it is given, of its size.
    unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) == 0 }
}

/// SCHED_FIFO at priority `prio` (1..=99).
pub fn set_fifo(prio: i32) -> bool {
    let param = libc::sched_param {
        sched_priority: prio,
    };
    // SAFETY: sets this process's policy with a parameter we own.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 }
}

/// `cpus` as the kernel's CPU set (for `sched_setaffinity`); a CPU past
/// the set's size is refused.
pub fn cpu_set(cpus: &[usize]) -> Result<libc::cpu_set_t, String> {
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET only write inside
    // it, and every CPU set is below CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        for &c in cpus {
            if c >= libc::CPU_SETSIZE as usize {
                return Err(format!("CPU {c} out of range; not pinned"));
            }
            libc::CPU_SET(c, &mut set);
        }
        Ok(set)
    }
}

/// The CPU of `online` that has served the fewest device interrupts so far
/// (`/proc/interrupts`, the numbered lines; ties go to the highest CPU
/// number, as CPU 0 usually keeps the system's housekeeping). None if the
/// file cannot be read.
pub(crate) fn quietest_cpu(online: &[usize]) -> Option<usize> {
    let text = std::fs::read_to_string("/proc/interrupts").ok()?;
    quietest_of(&text, online)
}

/// [`quietest_cpu`] of a `/proc/interrupts` text.
pub(crate) fn quietest_of(text: &str, online: &[usize]) -> Option<usize> {
    let mut lines = text.lines();
    // "           CPU0       CPU1": the columns' CPU numbers.
    let cols: Vec<usize> = lines
        .next()?
        .split_whitespace()
        .map(|c| c.strip_prefix("CPU").and_then(|n| n.parse().ok()))
        .collect::<Option<_>>()?;
    let mut sums = vec![0u64; cols.len()];
    for l in lines {
        let Some((irq, rest)) = l.trim_start().split_once(':') else {
            continue;
        };
        // Device interrupts only: per-CPU ones (LOC, RES, …) are the kernel's.
        if irq.is_empty() || !irq.bytes().all(|b| b.is_ascii_digit()) {
            continue;
        }
        for (s, n) in sums.iter_mut().zip(rest.split_whitespace()) {
            let Ok(n) = n.parse::<u64>() else { break };
            *s += n;
        }
    }
    cols.iter()
        .zip(&sums)
        .filter(|(c, _)| online.contains(c))
        .min_by(|(ca, sa), (cb, sb)| sa.cmp(sb).then(cb.cmp(ca)))
        .map(|(c, _)| *c)
}

/// The CPUs this process may run on at start-up.
pub fn online_cpus() -> Vec<usize> {
    core_affinity::get_core_ids()
        .map(|c| c.into_iter().map(|c| c.id).collect())
        .unwrap_or_else(allowed_cpus)
}

fn allowed_cpus() -> Vec<usize> {
    // SAFETY: sched_getaffinity fills the set we own.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// What the kernel says is in force now.
fn current(locked: bool, pm_qos: bool) -> Hygiene {
    // SAFETY: queries of the calling process only.
    let (policy, prio, slack) = unsafe {
        let p = libc::sched_getscheduler(0);
        let mut param = libc::sched_param { sched_priority: 0 };
        libc::sched_getparam(0, &mut param);
        let slack = libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0);
        (p, param.sched_priority, slack)
    };
    Hygiene {
        policy: match policy {
            libc::SCHED_FIFO => SchedPolicy::Fifo,
            libc::SCHED_RR => SchedPolicy::RoundRobin,
            _ => SchedPolicy::Other,
        },
        priority: prio,
        cpus: allowed_cpus(),
        mlockall: locked,
        pm_qos,
        timer_slack_ns: u64::try_from(slack).unwrap_or(0),
    }
}

impl Applied {
    /// Nothing applied: what the process has now (tests that run the
    /// nodes as threads).
    pub fn none() -> Applied {
        Applied {
            report: current(false, false),
            warnings: Vec::new(),
            _qos: None,
        }
    }

    /// Whether this process runs SCHED_FIFO (its waits must not poll unbounded).
    pub(crate) fn is_fifo(&self) -> bool {
        self.report.policy == SchedPolicy::Fifo
    }
}

#[cfg(test)]
mod tests {
    use super::quietest_of;

    const TEXT: &str = "           CPU0       CPU1       CPU2
 24:          1          0          0  IO-APIC   5-edge      ACPI:Ged
 28:        900         40         40  PCI-MSIX   0-edge      virtio0
 29:          0          7          2  PCI-MSIX   1-edge      virtio1
NMI:          0          0          0   Non-maskable interrupts
LOC:     100000     200000     300000   Local timer interrupts
ERR:          0
";

    #[test]
    fn the_cpu_with_the_fewest_device_interrupts_wins() {
        assert_eq!(quietest_of(TEXT, &[0, 1, 2]), Some(2));
        assert_eq!(quietest_of(TEXT, &[0, 1]), Some(1));
        assert_eq!(quietest_of(TEXT, &[0]), Some(0));
        assert_eq!(quietest_of(TEXT, &[5]), None);
    }

    #[test]
    fn ties_go_to_the_highest_cpu() {
        let t = "  CPU0  CPU1\n 1:  5  5  IO-APIC x\n";
        assert_eq!(quietest_of(t, &[0, 1]), Some(1));
        assert_eq!(quietest_of("", &[0, 1]), None);
        assert_eq!(quietest_of("garbage\n", &[0, 1]), None);
    }
}
