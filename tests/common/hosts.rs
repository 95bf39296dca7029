//! Three hosts on one machine (`robot` 10.77.0.1, `compute` 10.77.0.2, `ops` 10.77.0.3): network
//! namespaces, each with its own network stack and one veth into a bridge in a fourth namespace,
//! so nothing touches the machine's own network. Needs root and iproute2; without them
//! [`Hosts::build`] prints `SKIPPED … needs root` (a failure under `SLIDEWIRE_REQUIRE`).

use std::path::Path;
use std::process::Command;

use super::Agent;

/// The hosts and their addresses (those of `config/two-hosts/` and `config/router/`).
pub const HOSTS: [(&str, &str); 3] =
    [("robot", "10.77.0.1"), ("compute", "10.77.0.2"), ("ops", "10.77.0.3")];

/// Three namespaced hosts on a bridge; removed (with every process in them) when dropped.
pub struct Hosts {
    /// Namespace names start with this (unique per test and process).
    tag: String,
    /// Namespaces made so far (the switch last).
    made: Vec<String>,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("ip {args:?}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

impl Hosts {
    /// Builds the three hosts, or returns `None` (the test is skipped, visibly) when this
    /// process is not root or has no `ip`. Panics (the test fails) when root cannot make them.
    pub fn build(test: &str) -> Option<Self> {
        let can = super::needs::is_root() && super::needs::on_path("ip").is_some();
        // The harness names each test's thread after the test: the skip line names it.
        let name = std::thread::current().name().unwrap_or(test).to_owned();
        if !super::needs::needs(&name, super::needs::Piece::Root, can) {
            return None;
        }
        // Short names: interface names are at most 15 bytes.
        let tag = format!("sw{}{test}", std::process::id() % 100_000);
        let mut hosts = Self { tag, made: Vec::new() };
        if let Err(e) = hosts.make() {
            panic!(
                "cannot build the network-namespace hosts as root: {e}. This test needs \
                 iproute2 (`ip netns`, veth, bridge) and a kernel with network namespaces."
            );
        }
        Some(hosts)
    }

    pub fn ns(&self, host: &str) -> String {
        format!("{}-{host}", self.tag)
    }

    fn make(&mut self) -> Result<(), String> {
        let switch = self.ns("sw");
        ip(&["netns", "add", &switch])?;
        self.made.push(switch.clone());
        ip(&["-n", &switch, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &switch, "link", "set", "br0", "up"])?;
        for (i, (host, addr)) in HOSTS.iter().enumerate() {
            let ns = self.ns(host);
            ip(&["netns", "add", &ns])?;
            self.made.insert(0, ns.clone());
            let port = format!("p{i}");
            ip(&[
                "link", "add", "eth0", "netns", &ns, "type", "veth", "peer", "name", &port,
                "netns", &switch,
            ])?;
            ip(&["-n", &switch, "link", "set", &port, "master", "br0", "up"])?;
            ip(&["-n", &ns, "addr", "add", &format!("{addr}/24"), "dev", "eth0"])?;
            ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        }
        Ok(())
    }

    /// Starts `slidewire <args>` on `host`, its log into `log`.
    pub fn spawn(&self, host: &str, args: &[&str], log: &Path) -> Agent {
        self.spawn_logging(host, args, log, "info")
    }

    /// [`spawn`](Self::spawn) with the log filter `rust_log`.
    pub fn spawn_logging(&self, host: &str, args: &[&str], log: &Path, rust_log: &str) -> Agent {
        self.run(host, Path::new(env!("CARGO_BIN_EXE_slidewire")), args, log, rust_log)
    }

    /// Starts `program <args>` on `host` (a forger, `zenohd`), its log into `log`.
    pub fn spawn_program(&self, host: &str, program: &Path, args: &[&str], log: &Path) -> Agent {
        self.run(host, program, args, log, "info")
    }

    fn run(&self, host: &str, program: &Path, args: &[&str], log: &Path, rust_log: &str) -> Agent {
        let ns = self.ns(host);
        let program = program.to_str().expect("program paths are UTF-8");
        let mut all = vec!["netns", "exec", &ns, program];
        all.extend_from_slice(args);
        Agent::spawn_program(Path::new("ip"), &all, rust_log, Some(log))
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in &self.made {
            // Every process still in the namespace, then the namespace (its veths go with it).
            if let Ok(out) = Command::new("ip").args(["netns", "pids", ns]).output() {
                for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                    let _ = Command::new("kill").args(["-KILL", pid]).status();
                }
            }
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}
