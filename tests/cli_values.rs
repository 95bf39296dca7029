//! No CLI value makes `slidewire` panic or abort: out-of-range durations, sample counts,
//! jitters and probabilities give one clear error line and a non-zero exit.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::process::{Command, Stdio};

/// Runs `slidewire <args>` (no network needed: every case fails before a session opens) and
/// returns its exit code and stderr.
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn absurd_values_are_refused_with_an_error_not_a_panic() {
    let cases: [&[&str]; 12] = [
        &["plant", "--watchdog", "99999999999999999999s"],
        &["plant", "--lockstep-timeout", "1e400s"],
        &["plant", "--inject-jitter", "18446744073709551615"],
        &["demo", "--inject-jitter", "18446744073709551615"],
        &["demo", "--inject-delay", "99999999999999999999ms"],
        &["controller", "--inject-in-delay", "3600001samples"],
        &["dashboard", "--flush-every", "1e30s"],
        &["simulate", "-c", "anfsmc", "--duration", "1e16"],
        &["simulate", "-c", "anfsmc", "--duration", "NaN"],
        &["compare", "--duration", "inf"],
        &["plant", "--duration", "1e16"],
        &["demo", "--inject-loss", "2"],
    ];
    for args in cases {
        let (code, stderr) = run(args);
        assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
        assert!(code.is_some_and(|c| c != 0), "{args:?} exited with {code:?}: {stderr}");
        assert!(stderr.contains("error"), "{args:?}: no error message: {stderr}");
        assert!(stderr.lines().count() <= 6, "{args:?}: one clear message, not a dump: {stderr}");
    }
}

/// `--saturation 0` (or below, or not finite) is refused where it is typed, saying how to ask
/// for an ideal actuator (before, a message about a scenario field the user never wrote).
#[test]
fn a_limit_of_zero_says_how_to_ask_for_an_ideal_actuator() {
    for args in [
        &["simulate", "-c", "anfsmc", "--saturation", "0"][..],
        &["demo", "--saturation=-1"],
        &["plant", "--saturation", "nan"],
        &["dashboard", "--flush-every", "0"],
    ] {
        let (code, stderr) = run(args);
        assert!(code.is_some_and(|c| c != 0), "{args:?}: {code:?} {stderr}");
        let hint =
            if args[0] == "dashboard" { "at most every 10ms" } else { "leave --saturation out" };
        assert!(stderr.contains(hint), "{args:?}: {stderr}");
    }
}

/// A command delay as long as the run or longer is refused: no command would reach the plant,
/// which would spend the run on the safe torque while an adaptive law winds up. One sample
/// shorter runs.
#[test]
fn a_delay_longer_than_the_run_is_refused() {
    for delay in ["99999999999999", "200"] {
        let (code, stderr) =
            run(&["simulate", "-c", "anfsmc", "--duration", "0.2", "--delay-samples", delay]);
        assert!(code.is_some_and(|c| c != 0), "--delay-samples {delay}: {code:?} {stderr}");
        assert!(stderr.contains("not shorter than the run (200 samples)"), "{stderr}");
    }
    let (code, stderr) =
        run(&["simulate", "-c", "anfsmc", "--duration", "0.2", "--delay-samples", "199"]);
    assert_eq!(code, Some(0), "{stderr}");
}

/// The plant refuses injected delays (both directions together) of the whole run or more, in
/// either mode, before its loop starts: it opened its session, but declared nothing.
#[test]
fn a_plant_delay_longer_than_the_run_is_refused() {
    let cases: [&[&str]; 3] = [
        &["--inject-delay", "200"],
        &["--inject-delay", "100", "--inject-in-delay", "150ms"],
        &["--realtime", "--inject-in-delay", "10s"],
    ];
    for inject in cases {
        let mut args = vec!["plant", "--duration", "0.2", "--listen", "tcp/127.0.0.1:0"];
        args.extend_from_slice(inject);
        let (code, stderr) = run(&args);
        assert!(code.is_some_and(|c| c != 0), "{inject:?}: {code:?} {stderr}");
        assert!(stderr.contains("not shorter than the run (200 samples)"), "{inject:?}: {stderr}");
    }
}

/// A scenario no plant agent would describe (a 5 µs period: the wire's bounds are 10 µs to 1 s)
/// is refused by every command that reads it, offline too, with the bound (before, `scenario`
/// and `simulate` ran it and only `plant` refused it).
#[test]
fn a_scenario_beyond_the_wire_s_bounds_is_refused_offline_too() {
    let dir = std::env::temp_dir().join(format!("slidewire-wire-bounds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (code, paper) = {
        let out = Command::new(env!("CARGO_BIN_EXE_slidewire")).arg("scenario").output().unwrap();
        (out.status.code(), String::from_utf8(out.stdout).unwrap())
    };
    assert_eq!(code, Some(0));
    let fast = paper.replace("control_period_s = 0.001", "control_period_s = 5e-6");
    assert_ne!(fast, paper, "the paper's scenario names its period: {paper}");
    let file = dir.join("fast.toml");
    std::fs::write(&file, fast.replace("duration_s = 10.0", "duration_s = 0.01")).unwrap();
    let file = file.to_str().unwrap();
    for args in [
        &["scenario", "--scenario", file][..],
        &["simulate", "-c", "anfsmc", "--scenario", file],
        &["plant", "--scenario", file],
    ] {
        let (code, stderr) = run(args);
        assert!(code.is_some_and(|c| c != 0), "{args:?}: {code:?} {stderr}");
        assert!(
            stderr.contains("control_period_s = 5e-6 outside the plausible [1e-5, 1e0]"),
            "{args:?}: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}
