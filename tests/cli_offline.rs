//! The `slidewire` binary's offline commands, run as real processes.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::process::Command;

use common::temp_dir;

fn slidewire() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slidewire"))
}

#[test]
fn compare_writes_the_documented_json_schema_and_figures() {
    let dir = temp_dir("compare");
    let json = dir.join("compare.json");
    let plots = dir.join("plots");
    let out = slidewire()
        .args(["compare", "--json"])
        .arg(&json)
        .arg("--plots")
        .arg(&plots)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("anfsmc_saturated") && stdout.contains("Tr+Ts"), "{stdout}");

    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(v["scenario"].is_object());
    let runs = v["runs"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["anfsmc", "sfsmc", "anftsmc", "fntsmc", "nfsmc", "anfsmc_saturated", "anfsmc_as"]
    );
    for r in runs {
        for key in ["iae", "eci", "aice", "settling_time", "max_abs_tau"] {
            assert_eq!(r[key].as_array().map(Vec::len), Some(2), "{key} of {}", r["name"]);
        }
        assert!(r["controller"].is_string());
        assert!(r["saturation"].is_null() || r["saturation"].as_f64() == Some(50.0));
    }
    let by_name = |n: &str| runs.iter().find(|r| r["name"] == n).unwrap();
    assert_eq!(by_name("anfsmc_as")["controller"], "anfsmc-as");
    assert_eq!(by_name("anfsmc_as")["final_zeta"].as_array().map(Vec::len), Some(2));
    assert_eq!(by_name("anfsmc")["final_b_hat"].as_array().map(Vec::len), Some(3));
    assert!(by_name("sfsmc")["final_b_hat"].is_null() && by_name("sfsmc")["final_zeta"].is_null());
    assert_eq!(by_name("anfsmc_saturated")["saturation"].as_f64(), Some(50.0));

    for fig in [
        "fig14_errors_compared.png",
        "fig18_iae.png",
        "fig19_eci.png",
        "fig20_aice.png",
        "fig13_b_hat.png",
        "fig23_zeta.png",
        "fig26_aice_saturation.png",
        "anfsmc_torque.png",
    ] {
        let bytes = std::fs::read(plots.join(fig)).unwrap();
        assert!(bytes.len() > 5_000 && bytes.starts_with(b"\x89PNG"), "{fig}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn simulate_prints_metrics_and_honours_params_and_duration() {
    let dir = temp_dir("simulate");
    let params = dir.join("params.toml");
    std::fs::write(&params, "[anfsmc.design]\nkp = [10.0, 10.0]\n").unwrap();
    let json = dir.join("run.json");
    let out = slidewire()
        .args(["simulate", "--controller", "anfsmc", "--duration", "2", "--params"])
        .arg(&params)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["runs"][0]["samples"], 2000);
    assert_eq!(v["scenario"]["parameters"]["anfsmc"]["design"]["kp"][0], 10.0);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_parameters_fail_with_a_message_naming_the_parameter() {
    let dir = temp_dir("badparams");
    let params = dir.join("params.toml");
    std::fs::write(&params, "[anfsmc.design]\ndelta = 0.5\n").unwrap();
    let out = slidewire()
        .args(["simulate", "--controller", "anfsmc", "--params"])
        .arg(&params)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("anfsmc.design.delta") && stderr.contains("e⁻¹"), "{stderr}");
    let out = slidewire().args(["simulate", "--controller", "pid"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("anfsmc-as"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_printed_scenario_is_the_default_run_and_a_bad_one_is_refused_by_field() {
    let dir = temp_dir("scenario");
    let out = slidewire().arg("scenario").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let file = dir.join("s.toml");
    std::fs::write(&file, &out.stdout).unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let run = |extra: &[&std::ffi::OsStr], json: &std::path::Path| {
        let out = slidewire()
            .args(["simulate", "-c", "anfsmc-as", "--saturation", "50", "--json"])
            .arg(json)
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
        v
    };
    let default = run(&[], &dir.join("default.json"));
    let from_file = run(&["--scenario".as_ref(), file.as_os_str()], &dir.join("file.json"));
    assert_eq!(from_file["runs"], default["runs"]);
    assert_eq!(from_file["scenario"], default["scenario"]);
    assert_eq!(default["scenario"]["reference"]["kind"], "eq85");

    // A CSV reference next to the scenario file, by relative path.
    let csv = dir.join("ref.csv");
    let mut rows = String::from("q_d1,q_d2,qdot_d1,qdot_d2,qddot_d1,qddot_d2\n");
    for _ in 0..1000 {
        rows.push_str("1.25,1.25,0,0,0,0\n");
    }
    std::fs::write(&csv, rows).unwrap();
    let with_csv = dir.join("csv.toml");
    let edited = text
        .replace("duration_s = 10.0", "duration_s = 1.0")
        .replace("kind = \"eq85\"", "kind = \"csv\"\npath = \"ref.csv\"");
    std::fs::write(&with_csv, &edited).unwrap();
    let v = run(&["--scenario".as_ref(), with_csv.as_os_str()], &dir.join("csv.json"));
    assert_eq!(v["runs"][0]["samples"], 1000);
    let printed = slidewire().args(["scenario", "--scenario"]).arg(&with_csv).output().unwrap();
    assert!(String::from_utf8_lossy(&printed.stdout).contains("data = "), "the CSV goes inline");
    // --duration past the CSV's rows is refused, saying so.
    let out = slidewire()
        .args(["simulate", "-c", "anfsmc", "--duration", "2", "--scenario"])
        .arg(&with_csv)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("1000 rows, the run 2000 samples"), "{stderr}");

    // A bad field, a misspelt key: refused with the name.
    for (from, to, named) in [
        ("m1_kg = 0.5", "m1_kg = -0.5", "arm.m1_kg"),
        ("fast_frequency_hz = 100.0", "fast_frequency_hz = nan", "disturbance.fast_frequency_hz"),
        ("substeps = 10", "substeps = 10\nsubstep = 4", "substep"),
    ] {
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
        for command in [&["simulate", "-c", "anfsmc"][..], &["sweep", "--controllers", "anfsmc"]] {
            let out = slidewire().args(command).arg("--scenario").arg(&bad).output().unwrap();
            assert!(!out.status.success(), "{to} was accepted by {command:?}");
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(stderr.contains(named) && stderr.contains("--scenario"), "{stderr}");
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}
