//! The `rocmpc` command as a script uses it: its exit status says whether the runs did what
//! their scenario expects.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use std::process::Command;

const UNAVOIDABLE: &str = r#"
name = "too-close"
description = "a stationary van 20 m ahead at 120 km/h on a single lane: no room to stop"
family = "stationary"
steps = 20

[road]
length_m = 500.0
lanes = 1
lane_width_m = 3.5

[host]
class = "passenger_car"
speed_kmh = 120
lane = 0

[[obstacles]]
class = "van"
s_m = 20.0
lane = 0
speed_kmh = 0.0
behaviour = "stationary"
"#;

fn simulate(scenario: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rocmpc"))
        .args(["simulate", scenario, "--controller", "rocmpc"])
        .output()
        .expect("rocmpc runs")
}

#[test]
fn simulate_exits_non_zero_on_a_collision_and_says_so() {
    let dir = std::env::temp_dir().join(format!("rocmpc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("too-close.toml");
    std::fs::write(&file, UNAVOIDABLE).expect("write");
    let out = simulate(file.to_str().expect("utf-8"));
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(
        stderr.contains("too-close") && stderr.contains("collision"),
        "{stderr}"
    );
}

#[test]
fn simulate_exits_zero_when_the_run_meets_its_expectations() {
    let out = simulate("s1-stationary-van");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
}

#[test]
fn simulate_exits_two_on_an_unknown_scenario() {
    let out = simulate("no-such-scenario");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("no-such-scenario: no such file"),
        "{stderr}"
    );
}
