//! An agent's thread priorities, for agents that share a host (a lab on one host: 8 plants and
//! their controllers beside the dashboard on 2 cores; docs/performance.md, "A lab on one
//! host").
//!
//! - [`lower_priority`]: a recording agent below the loops. Every ms its threads keep a core
//!   from a loop's receive thread comes back as a late command; lowered, the dashboard takes the
//!   cores the loops leave (its queue is bounded and what it drops is counted).
//! - [`realtime_thread`]: a loop's pacing thread above everything ordinary.
//! - [`realtime_threads`]: a loop's agent above everything ordinary. Its messages go through
//!   zenoh's receive and transmit threads, not only through its pacing thread; in the ordinary
//!   class they wait behind any thread on their core.

/// The lowest priority a thread can have (the highest nice value).
pub const LOWEST: u8 = 19;

/// Lowers every thread of this process to nice value `nice` (at most [`LOWEST`]); threads they
/// spawn later inherit it. Returns how many threads were set. Lowering needs no privilege;
/// a process already below `nice` keeps its own (raising it back needs `CAP_SYS_NICE`, and the
/// error says so).
pub fn lower_priority(nice: u8) -> std::io::Result<usize> {
    if nice > LOWEST {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("a nice value is 0 to {LOWEST}, not {nice}"),
        ));
    }
    // SAFETY: `setpriority` takes plain integers and touches no memory of ours.
    #[allow(unsafe_code)]
    let set =
        |tid| Some(unsafe { libc::setpriority(libc::PRIO_PROCESS, tid, libc::c_int::from(nice)) });
    each_thread(set, |e| {
        format!(
            "cannot set nice {nice}: this process runs at a lower priority already, and \
             raising it needs CAP_SYS_NICE ({e})"
        )
    })
}

/// Applies `set` to every thread of this process (it returns the system call's result, or
/// `None` to leave the thread as it is) and returns how many were set. A thread that ended
/// since it was listed is passed over; a refusal (`EACCES`, `EPERM`) is an error whose message
/// is `refused`'s.
fn each_thread(
    mut set: impl FnMut(libc::id_t) -> Option<libc::c_int>,
    refused: impl Fn(&std::io::Error) -> String,
) -> std::io::Result<usize> {
    let mut n = 0;
    for tid in threads()? {
        match set(tid) {
            None => continue,
            Some(0) => {
                n += 1;
                continue;
            }
            Some(_) => {}
        }
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() != Some(libc::ESRCH) {
            return Err(explained(e, &refused));
        }
    }
    Ok(n)
}

/// `e` (a system call's error), its message `refused`'s where it is a refusal (`EACCES`,
/// `EPERM`): the right the caller lacks and how to get it.
fn explained(e: std::io::Error, refused: impl Fn(&std::io::Error) -> String) -> std::io::Error {
    match e.raw_os_error() {
        Some(libc::EACCES | libc::EPERM) => std::io::Error::new(e.kind(), refused(&e)),
        _ => e,
    }
}

/// Puts the calling thread in the `SCHED_FIFO` class at `priority` (1–99): a loop's pacing
/// thread, so that no ordinary thread (a zenoh worker, another agent on its core) delays its
/// wake-ups. Needs what [`realtime_threads`] needs; the error says so.
#[cfg(target_os = "linux")]
pub fn realtime_thread(priority: u8) -> std::io::Result<()> {
    let param = fifo_param(priority)?;
    match fifo(0, &param) {
        0 => Ok(()),
        _ => Err(explained(std::io::Error::last_os_error(), |e| fifo_refused(priority, e))),
    }
}

/// Puts every thread of this process that is not real-time already in the `SCHED_FIFO` class at
/// `priority` (1–99); threads they spawn later inherit it. Returns how many threads were set.
/// A thread already `SCHED_FIFO` or `SCHED_RR` (a plant's pacing thread) keeps its own.
/// Needs root, `CAP_SYS_NICE` or `ulimit -r` at least `priority`; the error says so.
#[cfg(target_os = "linux")]
pub fn realtime_threads(priority: u8) -> std::io::Result<usize> {
    let param = fifo_param(priority)?;
    let set = |tid| {
        let pid = libc::pid_t::try_from(tid).ok()?;
        // SAFETY: plain integer in; no memory of ours is touched.
        #[allow(unsafe_code)]
        let policy = unsafe { libc::sched_getscheduler(pid) };
        if policy == libc::SCHED_FIFO || policy == libc::SCHED_RR {
            return None;
        }
        Some(fifo(pid, &param))
    };
    each_thread(set, |e| fifo_refused(priority, e))
}

#[cfg(target_os = "linux")]
fn fifo_param(priority: u8) -> std::io::Result<libc::sched_param> {
    if !(1..=99).contains(&priority) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("a SCHED_FIFO priority is 1 to 99, not {priority}"),
        ));
    }
    Ok(libc::sched_param { sched_priority: libc::c_int::from(priority) })
}

/// `sched_setscheduler(pid, SCHED_FIFO, param)` (`pid` 0: the calling thread).
#[cfg(target_os = "linux")]
fn fifo(pid: libc::pid_t, param: &libc::sched_param) -> libc::c_int {
    // SAFETY: `sched_setscheduler` reads `param` (a valid, initialised struct that outlives the
    // call) and changes only the scheduling class of thread `pid`.
    #[allow(unsafe_code)]
    unsafe {
        libc::sched_setscheduler(pid, libc::SCHED_FIFO, param)
    }
}

#[cfg(target_os = "linux")]
fn fifo_refused(priority: u8, e: &std::io::Error) -> String {
    format!(
        "cannot put the threads in SCHED_FIFO at {priority}: run as root, give the binary \
         CAP_SYS_NICE (setcap cap_sys_nice+ep), or raise the real-time priority limit \
         (ulimit -r {priority}) ({e})"
    )
}

/// Elsewhere: not offered.
#[cfg(not(target_os = "linux"))]
pub fn realtime_threads(_priority: u8) -> std::io::Result<usize> {
    Err(linux_only())
}

/// Elsewhere: not offered.
#[cfg(not(target_os = "linux"))]
pub fn realtime_thread(_priority: u8) -> std::io::Result<()> {
    Err(linux_only())
}

#[cfg(not(target_os = "linux"))]
fn linux_only() -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "real-time threads are offered on Linux only",
    )
}

/// The ids of this process's threads (Linux: each has a nice value of its own).
#[cfg(target_os = "linux")]
fn threads() -> std::io::Result<Vec<libc::id_t>> {
    let mut ids = Vec::new();
    for entry in std::fs::read_dir("/proc/self/task")? {
        if let Some(id) = entry?.file_name().to_str().and_then(|s| s.parse().ok()) {
            ids.push(id);
        }
    }
    Ok(ids)
}

/// Elsewhere the nice value is the process's: `0` names it.
#[cfg(not(target_os = "linux"))]
fn threads() -> std::io::Result<Vec<libc::id_t>> {
    Ok(vec![0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs test `name` of this module alone in a child process and returns its output, or
    /// `None` in that child (where the test's body runs).
    #[cfg(target_os = "linux")]
    fn in_child(name: &str) -> Option<String> {
        if std::env::var_os("SLIDEWIRE_PRIORITY_CHILD").is_some() {
            return None;
        }
        let exe = std::env::current_exe().unwrap();
        let out = std::process::Command::new(exe)
            .args(["--exact", &format!("session::priority::tests::{name}"), "--nocapture"])
            .env("SLIDEWIRE_PRIORITY_CHILD", "1")
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{stdout}");
        assert!(stdout.contains("1 passed"), "{stdout}");
        Some(stdout)
    }

    #[test]
    fn a_nice_value_beyond_the_lowest_is_refused() {
        let e = lower_priority(20).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        assert!(e.to_string().contains("0 to 19"), "{e}");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn every_thread_is_lowered_and_a_thread_spawned_after_inherits_it() {
        // In a child process: the test harness's own threads must not be lowered.
        if in_child("every_thread_is_lowered_and_a_thread_spawned_after_inherits_it").is_some() {
            return;
        }
        let nice_of = |tid: libc::id_t| {
            // SAFETY: as above; errno is cleared first, as getpriority's -1 is a valid value.
            #[allow(unsafe_code)]
            unsafe {
                *libc::__errno_location() = 0;
                libc::getpriority(libc::PRIO_PROCESS, tid)
            }
        };
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let before = std::thread::spawn(move || {
            let _ = rx.recv();
            // SAFETY: gettid has no arguments.
            #[allow(unsafe_code)]
            let tid = unsafe { libc::gettid() };
            nice_of(libc::id_t::try_from(tid).unwrap())
        });
        let start = nice_of(0);
        assert!(lower_priority(10).unwrap() >= 2);
        let _ = tx.send(());
        assert_eq!(before.join().unwrap(), 10.max(start), "a thread that ran before");
        let after = std::thread::spawn(move || nice_of(0)).join().unwrap();
        assert_eq!(after, 10.max(start), "a thread spawned after");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn every_ordinary_thread_goes_real_time_and_a_real_time_one_keeps_its_priority() {
        // In a child process: the test harness's own threads must not be changed.
        let test = "every_ordinary_thread_goes_real_time_and_a_real_time_one_keeps_its_priority";
        if let Some(stdout) = in_child(test) {
            if stdout.contains("skipped:") {
                // Straight to stderr, as tests/common/needs.rs does: a skip must show.
                let line = "SKIPPED every_ordinary_thread_goes_real_time_and_a_real_time_one_keeps_its_priority: needs root (or CAP_SYS_NICE)\n";
                let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
            }
            return;
        }
        let class_of = |tid: libc::pid_t| {
            let mut param = libc::sched_param { sched_priority: 0 };
            // SAFETY: plain integers in, `param` written (valid, outlives the call).
            #[allow(unsafe_code)]
            let policy = unsafe {
                libc::sched_getparam(tid, &mut param);
                libc::sched_getscheduler(tid)
            };
            (policy, param.sched_priority)
        };
        // A thread that is real-time already (as a plant's pacing thread is) keeps its class.
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let (ready_tx, ready) = std::sync::mpsc::channel::<bool>();
        let pacing = std::thread::spawn(move || {
            let set = realtime_thread(30);
            if let Err(e) = &set {
                assert!(e.to_string().contains("CAP_SYS_NICE"), "{e}");
            }
            let _ = ready_tx.send(set.is_ok());
            let _ = rx.recv();
            class_of(0)
        });
        let allowed = ready.recv().unwrap();
        let needs_root = std::env::var("SLIDEWIRE_REQUIRE")
            .is_ok_and(|r| r.split(',').any(|p| matches!(p.trim(), "root" | "all")));
        if !allowed {
            let e = realtime_threads(20).unwrap_err();
            assert!(e.to_string().contains("CAP_SYS_NICE"), "{e}");
            let _ = tx.send(());
            let _ = pacing.join();
            assert!(!needs_root, "SCHED_FIFO refused, and SLIDEWIRE_REQUIRE names root");
            println!(
                "skipped: SCHED_FIFO needs root or CAP_SYS_NICE (the refusal's message checked)"
            );
            return;
        }
        assert!(realtime_threads(20).unwrap() >= 1);
        let _ = tx.send(());
        assert_eq!(pacing.join().unwrap(), (libc::SCHED_FIFO, 30), "kept its own");
        assert_eq!(class_of(0), (libc::SCHED_FIFO, 20), "this thread");
        let after = std::thread::spawn(move || class_of(0)).join().unwrap();
        assert_eq!(after, (libc::SCHED_FIFO, 20), "a thread spawned after");
        assert_eq!(realtime_threads(0).unwrap_err().kind(), std::io::ErrorKind::InvalidInput);
        assert_eq!(realtime_thread(100).unwrap_err().kind(), std::io::ErrorKind::InvalidInput);
    }
}
