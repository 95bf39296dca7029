//! The cores are pure in their dependencies, not only in their code: someone embedding a
//! control law in their own robot software depends on `slidewire-controller` (or the arm model
//! on `slidewire-plant`) without the `agent` feature and gets no middleware with it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::process::Command;

/// Crates that only the agents may bring in.
const MIDDLEWARE: [&str; 4] = ["zenoh", "tokio", "tracing", "rerun"];

/// The direct dependencies of the arm model without its agent: the math, the portable
/// transcendental functions (`libm`: the same bits on every host, `tests/golden.rs`), serde,
/// the error derive and the wire format. A new one is a decision: add it here with its reason.
const PLANT_DIRECT: [&str; 5] = ["libm", "nalgebra", "serde", "slidewire-protocol", "thiserror"];
/// The direct dependencies of the control laws without their agent: as the plant's, with the
/// arm model instead of the wire format, and toml for parameter files.
const CONTROLLER_DIRECT: [&str; 6] =
    ["libm", "nalgebra", "serde", "slidewire-plant", "thiserror", "toml"];

/// The normal (non-dev, non-build) dependencies of `package` without default features, one
/// crate name per line, as `cargo tree` resolves them from the committed lock file.
fn dependencies(package: &str, features: &[&str]) -> Vec<String> {
    tree(package, features, None)
}

/// As [`dependencies`], down to `depth` (`Some(1)`: the package and its direct dependencies).
fn tree(package: &str, features: &[&str], depth: Option<u32>) -> Vec<String> {
    let cargo = option_env!("CARGO").unwrap_or("cargo");
    let mut cmd = Command::new(cargo);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args([
        "tree",
        "--offline",
        "--locked",
        "-p",
        package,
        "-e",
        "normal",
        "--prefix",
        "none",
        "--format",
        "{p}",
        "--no-default-features",
    ]);
    if !features.is_empty() {
        cmd.args(["--features", &features.join(",")]);
    }
    if let Some(d) = depth {
        cmd.args(["--depth", &d.to_string()]);
    }
    let out = cmd.output().expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_owned)
        .collect()
}

fn middleware_in(deps: &[String]) -> Vec<&String> {
    deps.iter()
        .filter(|d| MIDDLEWARE.iter().any(|m| d == m || d.starts_with(&format!("{m}-"))))
        .collect()
}

#[test]
fn the_control_laws_build_without_middleware() {
    let deps = dependencies("slidewire-controller", &[]);
    assert!(deps.iter().any(|d| d == "nalgebra"), "the tree was read: {deps:?}");
    assert_eq!(middleware_in(&deps), Vec::<&String>::new());
}

#[test]
fn the_arm_model_builds_without_middleware() {
    let deps = dependencies("slidewire-plant", &[]);
    assert!(deps.iter().any(|d| d == "nalgebra"), "the tree was read: {deps:?}");
    assert_eq!(middleware_in(&deps), Vec::<&String>::new());
}

#[test]
fn the_agent_feature_is_what_brings_zenoh_in() {
    // The check above can only fail if the feature really gates zenoh: with it, zenoh is there.
    let deps = dependencies("slidewire-controller", &["agent"]);
    assert!(deps.iter().any(|d| d == "zenoh"), "{deps:?}");
}

/// The direct dependencies of `package` without default features, sorted, itself excluded.
fn direct(package: &str) -> Vec<String> {
    let mut deps: Vec<String> =
        tree(package, &[], Some(1)).into_iter().filter(|d| d != package).collect();
    deps.sort();
    deps.dedup();
    deps
}

#[test]
fn the_cores_depend_on_the_listed_crates_only() {
    assert_eq!(direct("slidewire-plant"), PLANT_DIRECT, "slidewire-plant");
    assert_eq!(direct("slidewire-controller"), CONTROLLER_DIRECT, "slidewire-controller");
}

/// The network crates: without them, a study or an embedded law runs no middleware at all.
const NETWORK: [&str; 2] = ["zenoh", "rerun"];

fn network_in(deps: &[String]) -> Vec<&String> {
    deps.iter()
        .filter(|d| NETWORK.iter().any(|m| d == m || d.starts_with(&format!("{m}-"))))
        .collect()
}

#[test]
fn the_offline_crates_build_without_zenoh_or_rerun() {
    // The offline loop, metrics and studies (a Python extension of them, say) and the lockstep
    // sweep bring no middleware; the link emulator is TCP and tokio only.
    for package in ["slidewire-sim", "slidewire-sweep", "slidewire-link"] {
        let deps = dependencies(package, &[]);
        assert!(deps.iter().any(|d| d == "slidewire-protocol"), "{package}: read {deps:?}");
        assert_eq!(network_in(&deps), Vec::<&String>::new(), "{package}");
    }
    // No async runtime in the offline crates: they run on rayon's threads.
    for package in ["slidewire-sim", "slidewire-sweep"] {
        let deps = dependencies(package, &[]);
        assert!(!deps.iter().any(|d| d == "tokio"), "{package}: {deps:?}");
    }
}

#[test]
fn the_realtime_feature_is_what_brings_zenoh_into_the_sweep() {
    let deps = dependencies("slidewire-sweep", &["realtime"]);
    assert!(deps.iter().any(|d| d == "zenoh") && deps.iter().any(|d| d == "slidewire-link"));
}
