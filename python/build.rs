//! Compiles the fingerprint of the package's sources into the extension
//! (`slidewire._core.__source_hash__`): `tests/python_package.rs` compares it with the tree's, so
//! the suite never tests an installed package built from other sources.

include!("source_hash.rs");

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for source in PACKAGE_SOURCES {
        println!("cargo:rerun-if-changed=../{source}");
    }
    let hash =
        package_source_hash(&root).map_or_else(|| "unknown".to_owned(), |h| format!("{h:016x}"));
    println!("cargo:rustc-env=SLIDEWIRE_SOURCE_HASH={hash}");
}
