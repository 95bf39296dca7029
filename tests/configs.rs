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
