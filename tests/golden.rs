//! The same numbers on every machine: the offline trace of every paper run, digested, against
//! the digests committed in `tests/golden/offline-traces.sha256`.
//!
//! A lockstep loop whose plant and controller run on two hosts is bit-identical to an offline
//! run on a third only if all three compute the same floating-point results. The cores take
//! their transcendental functions from the pure-Rust `libm` crate (not the platform's C
//! library) for that reason; this test is what notices a platform, compiler or dependency
//! that still computes different bits, or a change that moved the numbers.
//!
//! **The trace** of a run is, for every sample `k` in order, the little-endian bytes of `k` as
//! a `u64` followed by those of `f64::to_bits` of `t_k`, `q1`, `q2`, `q̇1`, `q̇2`, `τ_cmd1`,
//! `τ_cmd2`, `τ_applied1`, `τ_applied2` (the numeric columns of `--trace`, as bits: 80 bytes a
//! sample). The raw bits, not the CSV text, so the digest depends on the arithmetic only, never
//! on how a Rust version prints a float. Its SHA-256 is compared, per run.
//!
//! The runs are those of `slidewire compare` ([`paper_studies`]): the six controllers on the
//! paper's scenario, ANFSMC-AS (and ANFSMC once more) with the ±50 N·m actuator.
//!
//! Regenerate deliberately (a law, a parameter, the scenario or the `libm` version changed):
//! `SLIDEWIRE_BLESS_GOLDEN=1 cargo test --release --workspace --test golden`, then commit the
//! file with the reason in the message.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use sha2::{Digest, Sha256};
use slidewire::sim::offline::LoopSample;
use slidewire::sim::scenario::Scenario;
use slidewire::sim::studies::{paper_studies, run_offline};
use slidewire_controller::ParamSet;

/// Set to regenerate the golden file instead of checking it.
const BLESS_VAR: &str = "SLIDEWIRE_BLESS_GOLDEN";
/// How to regenerate, for the failure messages.
const BLESS_HOW: &str = "SLIDEWIRE_BLESS_GOLDEN=1 cargo test --release --workspace --test golden";

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/offline-traces.sha256")
}

/// Appends one sample of the trace (module docs) to the digest.
fn digest_sample(h: &mut Sha256, s: &LoopSample) {
    h.update(s.k.to_le_bytes());
    let values = [
        s.t_s,
        s.x.q[0],
        s.x.q[1],
        s.x.qdot[0],
        s.x.qdot[1],
        s.tau_cmd_nm[0],
        s.tau_cmd_nm[1],
        s.tau_applied_nm[0],
        s.tau_applied_nm[1],
    ];
    for v in values {
        h.update(v.to_bits().to_le_bytes());
    }
}

/// `(run name, controller, hex SHA-256 of its trace)` for every paper run, in order.
fn digests() -> Vec<(String, String, String)> {
    let (scenario, params) = (Scenario::paper(), ParamSet::defaults());
    paper_studies()
        .iter()
        .map(|spec| {
            let mut h = Sha256::new();
            let mut samples = 0u64;
            run_offline(spec, &scenario, &params, 0, &mut |s| {
                digest_sample(&mut h, s);
                samples += 1;
            })
            .unwrap();
            assert_eq!(samples, scenario.samples(), "{}", spec.name);
            let hex = h.finalize().iter().fold(String::new(), |mut out, b| {
                let _ = write!(out, "{b:02x}");
                out
            });
            (spec.name.clone(), spec.law.name().to_owned(), hex)
        })
        .collect()
}

/// The golden file: `<hex>  <run name>` per line, `#` comments.
fn render(digests: &[(String, String, String)]) -> String {
    let mut out = String::from(
        "# SHA-256 of the offline trace of each `slidewire compare` run: for every sample, the\n\
         # little-endian bytes of k (u64) and of f64::to_bits of t, q1, q2, qdot1, qdot2,\n\
         # tau_cmd1, tau_cmd2, tau_applied1, tau_applied2 (tests/golden.rs).\n\
         # Regenerate only deliberately, with the reason in the commit:\n",
    );
    let _ = writeln!(out, "#   {BLESS_HOW}");
    for (name, _, hex) in digests {
        let _ = writeln!(out, "{hex}  {name}");
    }
    out
}

fn parse(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .filter_map(|l| l.split_once("  "))
        .map(|(hex, name)| (name.trim().to_owned(), hex.trim().to_owned()))
        .collect()
}

#[test]
fn offline_traces_match_the_golden_digests() {
    let got = digests();
    let path = golden_path();
    if std::env::var_os(BLESS_VAR).is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, render(&got)).unwrap();
        eprintln!("{BLESS_VAR}: wrote {}; commit it with the reason", path.display());
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "cannot read the golden digests {}: {e}; create them with `{BLESS_HOW}`",
            path.display()
        )
    });
    let golden = parse(&text);
    let platform = format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS);
    let mut problems = Vec::new();
    for (name, controller, hex) in &got {
        match golden.get(name) {
            None => problems.push(format!("run `{name}` ({controller}) has no golden digest")),
            Some(want) if want != hex => problems.push(format!(
                "controller `{controller}` (run `{name}`): trace digest {hex}, golden {want}"
            )),
            Some(_) => {}
        }
    }
    for name in golden.keys().filter(|n| !got.iter().any(|(g, _, _)| g == *n)) {
        problems.push(format!("golden digest for `{name}`, which is no longer a paper run"));
    }
    assert!(
        problems.is_empty(),
        "offline traces differ from {}:\n  {}\n\
         This platform ({platform}) computes different floating-point numbers from the machine \
         that blessed the file (or a change moved them), so a lockstep loop with its plant or \
         controller here would not be bit-identical to an offline run elsewhere. If the change \
         is deliberate (a law, a parameter, the scenario, the libm version), regenerate with \
         `{BLESS_HOW}` and commit the file with the reason.",
        path.display(),
        problems.join("\n  "),
    );
}

#[test]
fn the_trace_digest_sees_the_last_bit() {
    // One ulp in one torque of one sample changes the digest: the comparison is of bits.
    let spec = paper_studies().remove(0);
    let (scenario, params) = (Scenario::paper(), ParamSet::defaults());
    let (mut exact, mut nudged) = (Sha256::new(), Sha256::new());
    run_offline(&spec, &scenario, &params, 0, &mut |s| {
        digest_sample(&mut exact, s);
        let mut s = *s;
        if s.k == 5_000 {
            s.tau_applied_nm[1] = f64::from_bits(s.tau_applied_nm[1].to_bits() ^ 1);
        }
        digest_sample(&mut nudged, &s);
    })
    .unwrap();
    assert_ne!(exact.finalize(), nudged.finalize());
}
