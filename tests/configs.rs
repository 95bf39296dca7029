//! Every shipped zenoh configuration under `config/` loads, through the same path the agents
//! use (`--zenoh-config`), and is run by an integration test, so none can rot unnoticed.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};

use slidewire_protocol::session::SessionOptions;

fn json5_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            json5_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "json5") {
            out.push(path);
        }
    }
}

#[test]
fn every_shipped_configuration_loads_and_is_run_by_a_test() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    json5_files(&root.join("config"), &mut files);
    files.sort();
    assert!(files.len() >= 14, "config/ holds {} files: {files:?}", files.len());
    // The tests that start agents with these files.
    let runners: String = ["tests/netns.rs", "tests/secure.rs"]
        .iter()
        .map(|t| std::fs::read_to_string(root.join(t)).unwrap())
        .collect();
    for file in &files {
        let opts = SessionOptions { config_file: Some(file.clone()), ..SessionOptions::default() };
        let config = opts.to_config().unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mode = config.get_json("mode").unwrap();
        assert!(
            ["\"peer\"", "\"client\"", "\"router\""].contains(&mode.as_str()),
            "{}: mode {mode}",
            file.display()
        );
        // Scouting stays off whatever a file says (the agents find peers by endpoint only).
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        let rel = file.strip_prefix(root.join("config")).unwrap().to_string_lossy().into_owned();
        let (group, name) = rel.split_once('/').unwrap();
        let used = match group {
            // tests/secure.rs reads config/secure/<agent>.json5 through `secure_config`.
            "secure" => runners.contains(&format!("\"{}\"", name.trim_end_matches(".json5"))),
            _ => runners.contains(&format!("config(\"{rel}\")")),
        };
        assert!(used, "config/{rel} is not run by tests/netns.rs or tests/secure.rs");
    }
}

/// Whether `tests/secure.rs` (its text) starts an agent with `config/secure/<name>.json5`: a
/// `secure_config(…, "<name>", …)` call, or `<name>` in its `AGENTS` array, which the test walks
/// with `secure_config(…, agent, …)`. A `"<name>"` literal anywhere else does not count.
fn secure_file_is_run(secure_rs: &str, name: &str) -> bool {
    let literal_call = secure_rs.match_indices("secure_config(").any(|(i, _)| {
        let args = &secure_rs[i..];
        let args = &args[..args.find(')').unwrap_or(args.len())];
        args.split(',').nth(1).is_some_and(|a| a.trim() == format!("\"{name}\""))
    });
    let walked = secure_rs.contains("secure_config(&s.dir, agent,")
        && secure_rs.lines().any(|l| {
            l.trim_start().starts_with("const AGENTS")
                && l.split_once('=').is_some_and(|(_, v)| v.contains(&format!("\"{name}\"")))
        });
    literal_call || walked
}

#[test]
fn every_secure_file_is_started_by_tests_secure() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let secure_rs = std::fs::read_to_string(root.join("tests/secure.rs")).unwrap();
    let mut files = Vec::new();
    json5_files(&root.join("config/secure"), &mut files);
    assert!(files.len() >= 4, "config/secure holds {files:?}");
    for f in &files {
        let name = f.file_stem().unwrap().to_string_lossy();
        assert!(
            secure_file_is_run(&secure_rs, &name),
            "config/secure/{name}.json5 is run by no test"
        );
    }
    // The check can fail: a name that only appears as a literal elsewhere is not run.
    let fake = "fn f() { let role = \"observer\"; secure_config(&dir, \"router\", None, true); }";
    assert!(secure_file_is_run(fake, "router"));
    assert!(!secure_file_is_run(fake, "observer"));
    assert!(!secure_file_is_run("const AGENTS: [&str; 1] = [\"plant\"];", "plant"));
}

/// The patched zenoh crates (`[patch.crates-io]` in Cargo.toml, why: third_party/README.md):
/// the lock file must resolve each to its path copy, at zenoh's version. A zenoh bump without a
/// matching patch would otherwise build the published crate without a word (the racy TLS link;
/// a router log of refused logins without user or address).
#[test]
fn the_patched_zenoh_crates_are_the_ones_in_the_dependency_graph() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lock = std::fs::read_to_string(root.join("Cargo.lock")).unwrap();
    let packages: Vec<&str> = lock.split("[[package]]").collect();
    let find = |name: &str| -> Vec<&str> {
        packages.iter().copied().filter(|p| p.contains(&format!("name = \"{name}\"\n"))).collect()
    };
    let version = |p: &str| {
        p.lines().find_map(|l| l.strip_prefix("version = ")).map(|v| v.trim_matches('"').to_owned())
    };
    let zenoh = find("zenoh");
    assert_eq!(zenoh.len(), 1, "{zenoh:?}");
    let workspace = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let outside = std::fs::read_to_string(root.join("examples/outside-crate/Cargo.toml")).unwrap();
    for name in ["zenoh-link-tls", "zenoh-transport"] {
        let found = find(name);
        assert_eq!(found.len(), 1, "one {name} in Cargo.lock: {found:?}");
        // A path dependency has no `source` in the lock file; the published crate has one.
        assert!(!found[0].contains("source = "), "{name} comes from a registry: {}", found[0]);
        assert_eq!(version(found[0]), version(zenoh[0]), "the patch of {name} is zenoh's version");
        let manifest =
            std::fs::read_to_string(root.join(format!("third_party/{name}/Cargo.toml"))).unwrap();
        assert!(manifest.contains(&format!("version = \"{}\"", version(zenoh[0]).unwrap())));
        // The outside crate (a user's own, examples/outside-crate) builds the same patches.
        let line = format!("{name} = {{ path = \"third_party/{name}\" }}");
        assert!(workspace.contains(&line), "Cargo.toml has no `{line}`");
        let line = format!("{name} = {{ path = \"../../third_party/{name}\" }}");
        assert!(outside.contains(&line), "examples/outside-crate/Cargo.toml has no `{line}`");
    }
}

/// `SLIDEWIRE_REQUIRE` names pieces by id; `all` requires every one; a missing piece that is
/// required fails its test instead of skipping it.
#[test]
fn a_required_piece_fails_instead_of_skipping() {
    use common::needs::{Piece, required_by};
    // What its own skip line says (it prints one when nothing is required).
    const SELF_CHECK: &str = "(the skip rule's own check: nothing is skipped)";
    assert!(required_by("vulkan,root", Piece::Root) && required_by(" all ", Piece::Zenohd));
    assert!(!required_by("vulkan,root", Piece::Zenohd) && !required_by("", Piece::Vulkan));
    // Present: runs, whatever is required.
    assert!(common::needs::needs(SELF_CHECK, Piece::Vulkan, true));
    // Missing and required (CI): a failure that names the piece and how to get it. The panic is
    // caught here; the variable is read by `needs` itself, so it is set for this check only when
    // the suite does not set it already.
    let required = std::env::var(common::needs::REQUIRE).unwrap_or_default();
    if required_by(&required, Piece::Vulkan) {
        let failed =
            std::panic::catch_unwind(|| common::needs::needs(SELF_CHECK, Piece::Vulkan, false));
        let message = failed.expect_err("a required piece that is missing fails");
        let text = message.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(text.contains("needs vulkan") && text.contains("mesa-vulkan-drivers"), "{text}");
    } else {
        assert!(
            !common::needs::needs(SELF_CHECK, Piece::Vulkan, false),
            "missing, not required: skipped"
        );
    }
}
