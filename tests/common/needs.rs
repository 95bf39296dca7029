//! Tests that need a piece of the machine a newcomer may lack (software Vulkan, root for
//! network namespaces, `zenohd`) run where it is present and print a `SKIPPED` line where it is
//! not, naming the piece and how to get it, so `cargo test --release --workspace` passes on a
//! fresh machine. `.ci/run` installs the pieces and sets [`REQUIRE`]: there a missing piece
//! fails its test, so CI never passes vacuously.

/// Comma-separated pieces that must be present (`vulkan`, `root`, `zenohd`, `python`, or `all`); set by
/// `.ci/run`.
pub const REQUIRE: &str = "SLIDEWIRE_REQUIRE";

/// A piece of the machine some tests need.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Piece {
    /// Software Vulkan (Mesa's lavapipe): the headless Rerun viewer renders with it.
    Vulkan,
    /// Root with iproute2: network namespaces and veth pairs.
    Root,
    /// The `zenohd` 1.10.2 router on `PATH`.
    Zenohd,
    /// The `slidewire` Python package with its agent's Zenoh (`pip install "./python[agent]"`),
    /// pytest, pandas and dask's `distributed` (python/examples), in the interpreter
    /// [`python`] names.
    Python,
}

impl Piece {
    /// The name [`REQUIRE`] lists it by.
    pub fn id(self) -> &'static str {
        match self {
            Self::Vulkan => "vulkan",
            Self::Root => "root",
            Self::Zenohd => "zenohd",
            Self::Python => "python",
        }
    }

    /// How to get it.
    pub fn how(self) -> &'static str {
        match self {
            Self::Vulkan => "Debian: `apt-get install mesa-vulkan-drivers`, as .ci/run does",
            Self::Root => "run the tests as root with iproute2 (`ip netns`), as CI does",
            Self::Zenohd => "`cargo install zenohd --version 1.10.2 --locked`",
            Self::Python => {
                "`python3 -m pip install './python[agent]' pytest pandas distributed` (in a venv: \
                 set SLIDEWIRE_PYTHON to its python), as .ci/run does"
            }
        }
    }
}

/// Whether `list` (the value of [`REQUIRE`]) requires `piece`.
pub fn required_by(list: &str, piece: Piece) -> bool {
    list.split(',').map(str::trim).any(|p| p == "all" || p == piece.id())
}

/// `true` if `test` may run (`present`); otherwise prints why it is skipped and returns
/// `false`, or panics when [`REQUIRE`] requires the piece.
pub fn needs(test: &str, piece: Piece, present: bool) -> bool {
    if present {
        return true;
    }
    let required = std::env::var(REQUIRE).is_ok_and(|list| required_by(&list, piece));
    assert!(
        !required,
        "{test}: needs {} ({}), and {REQUIRE} requires it here",
        piece.id(),
        piece.how()
    );
    // Straight to the process's stderr: the test harness captures `eprintln!` of a passing
    // test, and a skip must show in `cargo test`'s output.
    let line = format!("SKIPPED {test}: needs {} ({})\n", piece.id(), piece.how());
    let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
    false
}

/// Whether this process runs as root (Linux: the effective uid of `/proc/self/status`).
pub fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("Uid:"))
            .and_then(|ids| ids.split_whitespace().nth(1))
            .is_some_and(|euid| euid == "0")
    })
}

/// Whether `program` is an executable file on `PATH`.
pub fn on_path(program: &str) -> Option<std::path::PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(program)).find(|p| p.is_file())
}

/// The Python interpreter of the Python tests: `SLIDEWIRE_PYTHON`, else `python3`.
pub fn python() -> std::ffi::OsString {
    std::env::var_os("SLIDEWIRE_PYTHON").unwrap_or_else(|| "python3".into())
}
