//! Child processes of the integration tests, their `--trace` files, and scratch directories.
//! Free of any one binary: `tests/common/mod.rs` starts `slidewire` with it, and
//! `examples/pd-gravity`'s tests start `pd-gravity` (they include this file by path).

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)] // not every test uses every helper

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// A scratch directory for one test (`<tmp>/slidewire-<tag>-<pid>`).
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slidewire-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A free TCP port on loopback (bound and released: a router restarted on it takes it again).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Waits (60 s at most) until the log file at `path` has a line containing `text`.
pub fn wait_for_line(path: &std::path::Path, text: &str) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !std::fs::read_to_string(path).unwrap_or_default().contains(text) {
        assert!(Instant::now() < deadline, "{} never said `{text}`", path.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A controller's id (16 hex digits), from its log's "controller running … id=…" line (waits
/// for it; the log needs `slidewire_controller=info`).
pub fn controller_id(log: &std::path::Path) -> String {
    wait_for_line(log, "controller running");
    let text = std::fs::read_to_string(log).unwrap();
    let at = text.find(" id=\"").expect("an id in the log") + 5;
    text[at..at + 16].to_owned()
}

/// A `slidewire` child process, killed when dropped, with its stdout lines on a channel.
pub struct Agent {
    /// The process.
    pub child: Child,
    lines: Receiver<String>,
}

impl Agent {
    /// Starts `program <args>` (`slidewire`, `zenohd`, a user's binary) with `RUST_LOG=rust_log`,
    /// its log (stderr) into `log` if given.
    pub fn spawn_program(
        program: &std::path::Path,
        args: &[&str],
        rust_log: &str,
        log: Option<&std::path::Path>,
    ) -> Self {
        let stderr = match log {
            Some(path) => Stdio::from(std::fs::File::create(path).unwrap()),
            None => Stdio::inherit(),
        };
        let mut child = Command::new(program)
            .args(args)
            .env("RUST_LOG", rust_log)
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self { child, lines }
    }

    /// The endpoint of its "listening on" line (readiness by message, bounded wait).
    pub fn endpoint(&self) -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line =
                self.lines.recv_timeout(left).expect("the agent never reported its endpoint");
            if let Some((_, ep)) = line.split_once("listening on ") {
                return ep.trim().to_owned();
            }
        }
    }

    /// Waits (bounded) for a stdout line containing `text`; returns it.
    pub fn line_with(&self, text: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = self
                .lines
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("no line with `{text}` within {timeout:?}"));
            if line.contains(text) {
                return line;
            }
        }
    }

    /// Waits (bounded) for the process to exit; returns whether it succeeded.
    pub fn wait(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.success();
            }
            assert!(Instant::now() < deadline, "the agent did not exit within {timeout:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// A dashboard's closing summary (after [`interrupt`](Self::interrupt)): `samples` of
    /// each of `robot`'s four streams, 0 gaps, 0 out of order (bounded waits).
    pub fn assert_recorded(&self, robot: &str, samples: usize) {
        for stream in ["state", "cmd", "telemetry/controller", "telemetry/plant"] {
            let line = self.line_with(&format!("{robot}/{stream}:"), Duration::from_secs(60));
            assert!(
                line.contains(&format!(": {samples} samples, 0 gaps, 0 out of order")),
                "{line}"
            );
        }
    }

    /// SIGKILL, and reap.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGINT (a clean stop).
    pub fn interrupt(&mut self) {
        let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
    }
}

impl Drop for Agent {
    fn drop(&mut self) {
        self.kill();
    }
}

// What the plant's `--trace` says, and the offline run to compare it with.

/// One row of the plant's `--trace`.
#[derive(Clone, Copy, Debug)]
pub struct Row {
    /// Sample index.
    pub k: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// Joint positions, rad.
    pub q: [f64; 2],
    /// Joint velocities, rad/s.
    pub qdot: [f64; 2],
    /// The command held over the period (or the safe torque), N·m.
    pub tau_cmd: [f64; 2],
    /// The torque applied, N·m.
    pub tau_applied: [f64; 2],
    /// The state the command was computed from (`None`: safe torque).
    pub from_k: Option<u64>,
    /// The controller that sent the command (`None`: safe torque).
    pub controller: Option<u64>,
}

/// Every row of a `--trace` file.
pub fn read_trace(path: &std::path::Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Row {
                k: f[0].parse().unwrap(),
                t_s: f[1].parse().unwrap(),
                q: [f[2].parse().unwrap(), f[3].parse().unwrap()],
                qdot: [f[4].parse().unwrap(), f[5].parse().unwrap()],
                tau_cmd: [f[6].parse().unwrap(), f[7].parse().unwrap()],
                tau_applied: [f[8].parse().unwrap(), f[9].parse().unwrap()],
                from_k: f[10].parse().ok(),
                controller: u64::from_str_radix(f[11], 16).ok(),
            }
        })
        .collect()
}

/// The applied torques of a `--trace` file.
pub fn applied_torques(path: &std::path::Path) -> Vec<[f64; 2]> {
    read_trace(path).iter().map(|r| r.tau_applied).collect()
}

/// Same length, and every torque the same to the bit.
pub fn assert_bit_identical(networked: &[[f64; 2]], offline: &[[f64; 2]], what: &str) {
    assert_eq!(networked.len(), offline.len(), "{what}");
    for (k, (a, b)) in networked.iter().zip(offline).enumerate() {
        assert!(
            a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits(),
            "{what}: k = {k}: {a:?} vs {b:?}"
        );
    }
}
