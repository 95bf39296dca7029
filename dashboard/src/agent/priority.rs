//! The dashboard's CPU priority. A recording agent shares its host with control loops (a lab on
//! one host: 8 plants and their controllers beside the dashboard on 2 cores), and every ms its
//! threads keep a core from a loop's receive thread comes back as a late command. Lowered, the
//! dashboard takes the cores the loops leave; its queue is bounded and what it drops is counted
//! (docs/performance.md, "A lab on one host").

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
    let mut set = 0;
    for tid in threads()? {
        // SAFETY: `setpriority` takes plain integers and touches no memory of ours.
        #[allow(unsafe_code)]
        let r = unsafe { libc::setpriority(libc::PRIO_PROCESS, tid, libc::c_int::from(nice)) };
        if r == 0 {
            set += 1;
            continue;
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            // The thread ended since it was listed.
            Some(libc::ESRCH) => {}
            Some(libc::EACCES | libc::EPERM) => {
                return Err(std::io::Error::new(
                    e.kind(),
                    format!(
                        "cannot set nice {nice}: this process runs at a lower priority already, \
                         and raising it needs CAP_SYS_NICE ({e})"
                    ),
                ));
            }
            _ => return Err(e),
        }
    }
    Ok(set)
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
        if std::env::var_os("SLIDEWIRE_PRIORITY_CHILD").is_none() {
            let exe = std::env::current_exe().unwrap();
            let out = std::process::Command::new(exe)
                .args(["--exact", "agent::priority::tests::every_thread_is_lowered_and_a_thread_spawned_after_inherits_it", "--nocapture"])
                .env("SLIDEWIRE_PRIORITY_CHILD", "1")
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
            assert!(String::from_utf8_lossy(&out.stdout).contains("1 passed"));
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
}
