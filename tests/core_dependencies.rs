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
    // The offline loop, metrics and studies and the lockstep sweep bring no middleware; the
    // link emulator is TCP and tokio only.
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
fn the_recorder_and_the_python_extension_build_without_zenoh() {
    // The dashboard without its agent is the recorder (rerun) and nothing of the network's;
    // the Python extension links it for simulate(rrd=…), and its controller agent is
    // eclipse-zenoh's, in Python: no zenoh of ours in the extension.
    let recorder = dependencies("slidewire-dashboard", &[]);
    assert!(recorder.iter().any(|d| d == "rerun"), "{recorder:?}");
    let python = dependencies("slidewire-python", &[]);
    assert!(python.iter().any(|d| d == "slidewire-dashboard"), "read {python:?}");
    assert!(!python.iter().any(|d| d == "zenoh" || d.starts_with("zenoh-")), "{python:?}");
    assert!(!recorder.iter().any(|d| d == "zenoh" || d.starts_with("zenoh-")), "{recorder:?}");
    let with_agent = dependencies("slidewire-dashboard", &["agent"]);
    assert!(with_agent.iter().any(|d| d == "zenoh"), "the agent feature brings zenoh in");
}

#[test]
fn the_realtime_feature_is_what_brings_zenoh_into_the_sweep() {
    let deps = dependencies("slidewire-sweep", &["realtime"]);
    assert!(deps.iter().any(|d| d == "zenoh") && deps.iter().any(|d| d == "slidewire-link"));
}

/// Every crate of a resolved graph with the union of the features it is built with, as
/// `cargo tree` prints them (`args` select the graph; run in `dir`).
fn features(
    dir: &std::path::Path,
    args: &[&str],
) -> std::collections::BTreeMap<String, Vec<String>> {
    let cargo = option_env!("CARGO").unwrap_or("cargo");
    let out = Command::new(cargo)
        .current_dir(dir)
        .args(["tree", "--offline", "--prefix", "none", "--format", "{p} {f}"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    let mut graph = std::collections::BTreeMap::<String, Vec<String>>::new();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let mut words = line.split_whitespace();
        let (Some(name), Some(version)) = (words.next(), words.next()) else { continue };
        let set = graph.entry(format!("{name} {version}")).or_default();
        // `{f}` comes last; a path package prints its directory before it, "(*)" marks a repeat.
        if let Some(f) = words.rfind(|w| !w.starts_with('(')) {
            set.extend(f.split(',').map(str::to_owned));
        }
        set.sort();
        set.dedup();
    }
    graph
}

#[test]
fn a_crate_outside_the_workspace_resolves_the_features_of_the_suite() {
    // .ci/outside-crate builds examples/outside-crate, after the suite, into the suite's target
    // directory. Where a crate both graphs share is resolved with other features, cargo compiles
    // it, and everything above it, again (the zenoh and arrow chains: 8 min 42 s on 2 cores).
    // The root crate's alignment dependencies (Cargo.toml, [workspace.dependencies]) keep the
    // graphs equal; this check says which crate to add there when a dependency change breaks it.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let outside = std::env::temp_dir().join(format!("slidewire-outside-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&outside);
    std::fs::create_dir_all(&outside).unwrap();
    // As .ci/outside-crate does: the `../..` paths pointed at this checkout, its lock file.
    let manifest = std::fs::read_to_string(root.join("examples/outside-crate/Cargo.toml")).unwrap();
    assert!(manifest.contains("\"../../"), "the example's paths changed: update this test");
    let manifest = manifest.replace("\"../..", &format!("\"{}", root.display()));
    std::fs::write(outside.join("Cargo.toml"), manifest).unwrap();
    std::fs::create_dir_all(outside.join("src")).unwrap();
    std::fs::copy(root.join("examples/outside-crate/src/main.rs"), outside.join("src/main.rs"))
        .unwrap();
    std::fs::copy(root.join("Cargo.lock"), outside.join("Cargo.lock")).unwrap();

    let suite = features(root, &["--locked", "--workspace", "-e", "normal,build,dev"]);
    // Not `--locked`: the lock file gains the outside crate itself, nothing else (offline).
    let user = features(&outside, &["-e", "normal,build"]);
    let _ = std::fs::remove_dir_all(&outside);
    assert!(user.keys().any(|k| k.starts_with("zenoh ")), "the outside graph was read: {user:?}");
    // slidewire's own crates differ by their `default` feature (the suite builds every member
    // with it); they are compiled again either way, being path packages of another root.
    let differ: Vec<String> = user
        .iter()
        .filter(|(k, _)| !k.starts_with("slidewire"))
        .filter_map(|(k, f)| {
            let s = suite.get(k)?;
            (s != f).then(|| format!("{k}: suite {s:?}, outside {f:?}"))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "features differ (align them in Cargo.toml):\n{}",
        differ.join("\n")
    );
}
