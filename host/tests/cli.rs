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

#[test]
fn leaving_the_road_is_a_result_with_its_csv_not_an_input_error() {
    // A 50 m radius at 120 km/h asks for 22 m/s^2 sideways, more than the tyres give: the
    // host leaves the road. That is what the run shows, with the CSV to see how; it was
    // reported as an input error ("host centre is off the road") and nothing was written.
    let dir = std::env::temp_dir().join(format!("rocmpc-cli-curve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("tight-curve.toml");
    std::fs::write(
        &file,
        UNAVOIDABLE
            .replace("name = \"too-close\"", "name = \"tight-curve\"")
            .replace(
                "lane_width_m = 3.5",
                "lane_width_m = 3.5\ncurvature_per_m = 0.02",
            )
            .replace("s_m = 20.0", "s_m = 900.0"),
    )
    .expect("write");
    let out_dir = dir.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_rocmpc"))
        .args([
            "simulate",
            file.to_str().expect("utf-8"),
            "--controller",
            "rocmpc",
        ])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .expect("rocmpc runs");
    let csv = out_dir.join("tight-curve-rocmpc-linear.csv").exists();
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(stderr.contains("left the road at step"), "{stderr}");
    assert!(stdout.contains("LEFT THE ROAD"), "{stdout}");
    assert!(csv, "no CSV written");
}

#[test]
fn scenarios_lists_families_as_files_write_them() {
    // Families were printed as `cutin` while a file must say `cut-in`.
    let out = Command::new(env!("CARGO_BIN_EXE_rocmpc"))
        .arg("scenarios")
        .output()
        .expect("rocmpc runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    let families: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().nth(1))
        .collect();
    for f in ["cut-in", "cut-out", "three-lane"] {
        assert!(families.contains(&f), "no {f}: {text}");
    }
    assert!(!families.iter().any(|f| f.contains("cutin")), "{text}");
}

#[test]
fn report_off_a_terminal_says_how_far_it_is() {
    // The progress bar is hidden when stderr is not a terminal (CI, a log file), and the
    // report said nothing for its whole run.
    let dir = std::env::temp_dir().join(format!("rocmpc-cli-report-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_rocmpc"))
        .arg("report")
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("rocmpc runs");
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let n = rocmpc_host::scenario::shipped().expect("shipped").len();
    assert!(stderr.contains("report: scenario 1/"), "{stderr}");
    assert!(
        stderr.contains(&format!("report: scenario {n}/{n}")),
        "{stderr}"
    );
}

#[test]
fn a_copied_binary_finds_the_shipped_scenarios_without_the_source_tree() {
    // They were read from the build's source path at run time: a binary copied to another
    // machine found none. Here the binary is copied away and, in a private mount namespace,
    // the source directory is covered by an empty tmpfs, so only what is embedded remains.
    let dir = std::env::temp_dir().join(format!("rocmpc-copied-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("rocmpc");
    std::fs::copy(env!("CARGO_BIN_EXE_rocmpc"), &exe).unwrap();
    let source = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let script = format!(
        "mount -t tmpfs none {src} && test -z \"$(ls -A {src})\" && cd {dir} \
         && {exe} scenarios && {exe} simulate braking-60 --controller rocmpc --out {dir}/out",
        src = source.display(),
        dir = dir.display(),
        exe = exe.display()
    );
    // `unshare` needs root or user namespaces; CI runs as root. It fails, not skips, without.
    let out = Command::new("unshare")
        .args(["--mount", "sh", "-c", &script])
        .output()
        .expect("unshare (util-linux) runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listed = text.lines().filter(|l| l.starts_with("braking-")).count();
    assert!(listed >= 3, "{text}");
    assert!(
        dir.join("out/braking-60-rocmpc-linear.csv").is_file(),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_output_that_cannot_be_written_is_named() {
    // `--out /proc/x` and an `--out` that is an existing file failed with the OS's words
    // alone ("No such file or directory (os error 2)"), naming no path.
    let file = std::env::temp_dir().join(format!("rocmpc-cli-out-{}", std::process::id()));
    std::fs::write(&file, "a file, not a directory").expect("write");
    let existing = file.to_str().expect("utf-8").to_string();
    for out in ["/proc/rocmpc-x", existing.as_str()] {
        let run = Command::new(env!("CARGO_BIN_EXE_rocmpc"))
            .args(["simulate", "s1-stationary-van", "--controller", "rocmpc"])
            .args(["--out", out])
            .output()
            .expect("rocmpc runs");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{out}: {stderr}");
        assert!(
            stderr.contains(&format!("cannot write {out}")),
            "{out}: {stderr}"
        );
    }
    let _ = std::fs::remove_file(&file);
}
