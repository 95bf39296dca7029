//! The Python package (`python/`): its pytest suite, run against the workspace's own binaries.
//!
//! Needs the package installed in the interpreter [`common::needs::python`] names (`pip install
//! './python[agent]' pytest pandas distributed`); skips visibly without it, and fails under `SLIDEWIRE_REQUIRE=python` (CI,
//! whose `.ci/run` installs it from the clone before the suite).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::Path;
use std::process::Command;

use common::needs::{Piece, needs, python};

/// Whether `python` imports the package, pytest, pandas and dask's `distributed`
/// (python/examples) and zenoh (the Python controller agent's tests against the Rust plant).
fn installed() -> bool {
    Command::new(python())
        .args(["-c", "import slidewire, pytest, pandas, zenoh, dask.distributed"])
        .output()
        .is_ok_and(|o| o.status.success())
}

include!("../python/source_hash.rs");

/// Whether the package is there (else the test skips, visibly); panics when it is installed
/// from other sources than this tree's: its tests would pass (or fail) for code that is not here.
fn ready(test: &str) -> bool {
    if !needs(test, Piece::Python, installed()) {
        return false;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tree = package_source_hash(root).map(|h| format!("{h:016x}")).expect("the tree is whole");
    let out = Command::new(python())
        .args(["-c", "import slidewire._core as c; print(c.__source_hash__)"])
        .output()
        .expect("python runs");
    let installed = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    assert_eq!(
        installed, tree,
        "the installed slidewire package was built from other sources than this tree's: run \
         `pip install './python[agent]'` again (with the python of SLIDEWIRE_PYTHON)"
    );
    true
}

#[test]
fn the_python_package_passes_its_tests() {
    if !ready("the_python_package_passes_its_tests") {
        return;
    }
    let slidewire = Path::new(env!("CARGO_BIN_EXE_slidewire"));
    // examples/pd-gravity's binary, built beside ours by the workspace's test build.
    let pd_gravity = slidewire.with_file_name("pd-gravity");
    assert!(pd_gravity.is_file(), "{} is built by `cargo test --workspace`", pd_gravity.display());
    let tests = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/tests");
    let out = Command::new(python())
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs"])
        .arg(&tests)
        .env("SLIDEWIRE_BIN", slidewire)
        .env("PD_GRAVITY_BIN", &pd_gravity)
        .output()
        .expect("python runs");
    let text =
        format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "pytest failed:\n{text}");
    // Every test ran: none skipped for a missing binary.
    assert!(!text.contains("skipped"), "pytest skipped tests:\n{text}");
    assert!(text.contains(" passed"), "{text}");
}

/// `slidewire.simulate(rrd=…)` writes the recording `slidewire simulate --rrd` writes: the same
/// entities, rows, properties and the metrics they imply, read with Rerun's own reader.
#[test]
fn simulate_writes_the_clis_recording() {
    if !ready("simulate_writes_the_clis_recording") {
        return;
    }
    let dir = common::temp_dir("py-rrd");
    let (cli, py) = (dir.join("cli.rrd"), dir.join("py.rrd"));
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["simulate", "-c", "anfsmc-as", "--saturation", "50", "--duration", "2", "--rrd"])
        .arg(&cli)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = "import sys, slidewire; \
                  slidewire.simulate('anfsmc-as', saturation=50.0, duration=2.0, rrd=sys.argv[1])";
    let out = Command::new(python()).args(["-c", script]).arg(&py).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A file's blueprints come in no fixed order: compare their layouts as a set.
    let read = |rrd: &Path| {
        let mut seen = common::inspect(rrd, &["anfsmc_as"]);
        if let Some(layouts) = seen["layouts"].as_array_mut() {
            layouts.sort_by_key(ToString::to_string);
        }
        seen
    };
    let (theirs, ours) = (read(&cli), read(&py));
    assert_eq!(theirs["entities"]["/anfsmc_as/joints/e"]["rows"], 2000, "{theirs}");
    assert_eq!(theirs["layouts"].as_array().map(Vec::len), Some(2), "{theirs}");
    assert_eq!(ours, theirs);
    let _ = std::fs::remove_dir_all(dir);
}
