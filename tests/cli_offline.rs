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
