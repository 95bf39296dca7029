//! The pinned Rerun Python SDK in a virtual environment under the target directory, installed
//! on first use: its `rerun` CLI and reader check recordings (`tests/recording.rs`, and
//! `examples/pd-gravity`'s tests, which include this file by path).

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The pinned Rerun Python SDK (it ships the `rerun` CLI and the reader).
pub const RERUN_SDK: &str = "rerun-sdk[datafusion]==0.36.3";

/// The virtual environment's `bin/` directory, created and filled once.
pub fn python_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rerun-sdk-0.36.3");
        let bin = venv.join("bin");
        let marker = venv.join(".installed");
        if !marker.exists() {
            let ok = Command::new("python3")
                .arg("-m")
                .arg("venv")
                .arg(&venv)
                .status()
                .unwrap()
                .success();
            assert!(ok, "python3 -m venv failed");
            let ok = Command::new(bin.join("python"))
                .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", RERUN_SDK])
                .status()
                .unwrap()
                .success();
            assert!(ok, "pip install {RERUN_SDK} failed");
            std::fs::write(&marker, RERUN_SDK).unwrap();
        }
        bin
    })
}
