// The fingerprint of the sources the Python package is built from, shared (by `include!`) by
// `python/build.rs`, which compiles it into the extension (`slidewire._core.__source_hash__`),
// and `tests/python_package.rs`, which computes it over the tree and refuses to test an
// installed package built from other sources ("pip install ./python again").

/// The directories and files (relative to the workspace root) whose content the package is:
/// the cores it links, its own Rust and Python, and the lock file.
const PACKAGE_SOURCES: &[&str] = &[
    "Cargo.lock",
    "protocol/src",
    "protocol/Cargo.toml",
    "plant/src",
    "plant/Cargo.toml",
    "controller/src",
    "controller/Cargo.toml",
    "sim/src",
    "sim/Cargo.toml",
    "sweep/src",
    "sweep/Cargo.toml",
    "dashboard/src",
    "dashboard/Cargo.toml",
    "python/src",
    "python/Cargo.toml",
    "python/slidewire",
];

/// FNV-1a (64 bits) over every file of [`PACKAGE_SOURCES`] under `root`, in sorted order, each
/// as its relative path, a 0 byte, its length and its bytes; `None` when one is missing (a
/// source distribution without the workspace).
fn package_source_hash(root: &std::path::Path) -> Option<u64> {
    fn files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) -> Option<()> {
        for entry in std::fs::read_dir(dir).ok()? {
            let path = entry.ok()?.path();
            let name = path.file_name()?.to_string_lossy().into_owned();
            if name == "__pycache__" || name.ends_with(".so") || name.starts_with('.') {
                continue;
            }
            if path.is_dir() {
                files(&path, out)?;
            } else {
                out.push(path);
            }
        }
        Some(())
    }
    let mut all = Vec::new();
    for source in PACKAGE_SOURCES {
        let path = root.join(source);
        if path.is_dir() {
            files(&path, &mut all)?;
        } else if path.is_file() {
            all.push(path);
        } else {
            return None;
        }
    }
    let mut names: Vec<(String, std::path::PathBuf)> = all
        .into_iter()
        .filter_map(|p| Some((p.strip_prefix(root).ok()?.to_string_lossy().replace('\\', "/"), p)))
        .collect();
    names.sort();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for (name, path) in names {
        let content = std::fs::read(&path).ok()?;
        eat(name.as_bytes());
        eat(&[0]);
        eat(&(content.len() as u64).to_le_bytes());
        eat(&content);
    }
    Some(hash)
}
