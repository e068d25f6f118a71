//! The scenario parser: every shipped file loads, and a bad file gets an error that names the
//! file, the field and what was expected.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use rocmpc_host::scenario::{self, Scenario, ScenarioError};

const GOOD: &str = r#"
name = "t"
description = "test"
family = "stationary"
steps = 10

[road]
length_m = 500.0
lanes = 2
lane_width_m = 3.0

[host]
class = "passenger_car"
speed_kmh = 80
lane = 0

[[obstacles]]
class = "van"
s_m = 100.0
lane = 0
speed_kmh = 0.0
behaviour = "stationary"
"#;

fn err(text: &str) -> String {
    match Scenario::parse(text, "bad.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_shipped_scenario_loads_and_names_are_unique() {
    let all = scenario::shipped().expect("shipped scenarios load");
    assert!(all.len() >= 28, "{} shipped", all.len());
    let mut names: Vec<_> = all.iter().map(|(_, s)| s.name.clone()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), all.len());
    for (path, sc) in &all {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        assert_eq!(stem, sc.name, "file name and name field differ");
    }
}

#[test]
fn the_good_text_parses() {
    let sc = Scenario::parse(GOOD, "good.toml").expect("parses");
    assert_eq!(sc.obstacles.len(), 1);
    assert_eq!(sc.horizon(), 20);
}

#[test]
fn missing_field_is_named() {
    let e = err(&GOOD.replace("lane_width_m = 3.0\n", ""));
    assert!(e.starts_with("bad.toml:"), "{e}");
    assert!(e.contains("lane_width_m"), "{e}");
}

#[test]
fn wrong_type_names_field_and_expectation() {
    let e = err(&GOOD.replace("s_m = 100.0", "s_m = \"far\""));
    assert!(
        e.contains("bad.toml") && e.contains("s_m") && e.contains("expected"),
        "{e}"
    );
}

#[test]
fn wrong_types_say_what_the_field_takes_not_the_rust_type() {
    // They said "expected u8", "expected usize", "expected f64".
    for (from, to, words) in [
        (
            "lanes = 2",
            "lanes = 2.5",
            "expected a whole number from 0 to 255",
        ),
        (
            "lanes = 2",
            "lanes = -1",
            "expected a whole number from 0 to 255",
        ),
        (
            "steps = 10",
            "steps = \"many\"",
            "expected a whole number, 0 or more",
        ),
        ("speed_kmh = 80", "speed_kmh = true", "expected a number"),
    ] {
        let e = err(&GOOD.replacen(from, to, 1));
        assert!(e.contains(words) && e.contains(to), "{to}: {e}");
        for rust in ["u8", "usize", "f64"] {
            assert!(!e.contains(&format!("expected {rust}")), "{to}: {e}");
        }
    }
}

#[test]
fn unknown_field_is_refused() {
    let e = err(&GOOD.replace("lanes = 2", "lanes = 2\nlane_count = 2"));
    assert!(e.contains("lane_count"), "{e}");
}

#[test]
fn unknown_enum_value_lists_the_choices() {
    let e = err(&GOOD.replace("behaviour = \"stationary\"", "behaviour = \"zigzag\""));
    assert!(e.contains("zigzag") && e.contains("cut-in"), "{e}");
}

#[test]
fn out_of_range_value_names_field_expected_and_found() {
    let e = err(&GOOD.replace("lane = 0\n\n[[obstacles]]", "lane = 5\n\n[[obstacles]]"));
    assert_eq!(
        e,
        "bad.toml: field `host.lane`: expected a lane of the road, found 5"
    );
    let e = err(&GOOD.replace("steps = 10", "steps = 0"));
    assert!(e.contains("`steps`"), "{e}");
    // Within the documented maximum, but the host would leave the planner's range of s
    // (it failed at step 18000 with `EgoS is out of its physical range`).
    let e = err(&GOOD.replace("steps = 10", "steps = 100000"));
    assert_eq!(
        e,
        "bad.toml: field `steps`: expected at most 17142 at 80 km/h and ts 0.25 s: the host would pass 100 km, the end of the planner's range of s, found 100000"
    );
    assert!(Scenario::parse(&GOOD.replace("steps = 10", "steps = 17142"), "ok.toml").is_ok());
    // The same for an obstacle: a car at 200 km/h from 10 km would pass 100 km by step
    // 6480 of 10000, where the planner refused the scene mid-run.
    let far = GOOD.replace("steps = 10", "steps = 10000").replace(
        "s_m = 100.0\nlane = 0\nspeed_kmh = 0.0\nbehaviour = \"stationary\"",
        "s_m = 10000.0\nlane = 0\nspeed_kmh = 200.0\nbehaviour = \"straight\"",
    );
    assert_ne!(
        far,
        GOOD.replace("steps = 10", "steps = 10000"),
        "the test edits the obstacle"
    );
    let e = err(&far);
    assert!(
        e.starts_with("bad.toml: field `obstacles[0].speed_kmh`: expected a speed that keeps it within 100 km"),
        "{e}"
    );
    let e = err(&GOOD.replace(
        "s_m = 100.0\nlane = 0\nspeed_kmh = 0.0",
        "s_m = 100.0\nlane = 0\nspeed_kmh = 30.0",
    ));
    assert!(
        e.contains("obstacles[0].speed_kmh") && e.contains("stationary"),
        "{e}"
    );
    let e = err(&GOOD
        .replace("behaviour = \"stationary\"", "behaviour = \"cut-in\"")
        .replace("speed_kmh = 0.0", "speed_kmh = 50.0"));
    assert!(e.contains("obstacles[0].target_lane"), "{e}");
}

#[test]
fn unreadable_file_names_the_file() {
    match Scenario::load(std::path::Path::new("/nonexistent/x.toml")) {
        Err(ScenarioError::Io { file, .. }) => assert_eq!(file, "/nonexistent/x.toml"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_name_must_be_a_file_stem() {
    // The name becomes the stem of every output file: `../escaped` wrote into the parent of
    // `--out`, `sub/dir/x` failed after running, and an empty name wrote `-rocmpc-linear.csv`.
    for name in [
        "../escaped",
        "sub/dir/x",
        "",
        ".hidden",
        "a\\b",
        &"x".repeat(65),
    ] {
        let e = err(&GOOD.replace("name = \"t\"", &format!("name = {name:?}")));
        assert!(
            e.starts_with("bad.toml: field `name`: expected"),
            "{name:?}: {e}"
        );
    }
    for name in ["s1-stationary-van", "my_case.2"] {
        let sc = Scenario::parse(
            &GOOD.replace("name = \"t\"", &format!("name = {name:?}")),
            "ok",
        )
        .expect("a file stem");
        assert_eq!(sc.name, name);
    }
}

/// A fresh directory for one test's files.
fn scratch(test: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rocmpc-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn only_regular_files_of_scenario_size_are_read() {
    // A FIFO hung the command for ever and /dev/zero was read until memory ran out.
    let dir = scratch("nonregular");
    let fifo = dir.join("fifo.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success(), "mkfifo {}", fifo.display());
    for path in [
        fifo.as_path(),
        std::path::Path::new("/dev/zero"),
        dir.as_path(),
    ] {
        match Scenario::load(path) {
            Err(e @ ScenarioError::NotAFile { .. }) => {
                assert_eq!(
                    e.to_string(),
                    format!("{}: not a regular file", path.display())
                )
            }
            other => panic!("{}: {other:?}", path.display()),
        }
    }
    let big = dir.join("big.toml");
    let size = scenario::MAX_FILE_BYTES as usize + 1;
    std::fs::write(&big, format!("{GOOD}{}", "#".repeat(size))).expect("write");
    match Scenario::load(&big) {
        Err(e @ ScenarioError::TooLarge { .. }) => {
            assert!(e.to_string().contains("expected at most 1048576"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_is_named_as_the_user_wrote_it() {
    // `simulate missing.toml` reported `missing.toml.toml`, and a relative typo a path under
    // the build's source tree.
    for given in ["missing.toml", "host/scenarios/s1-stationary-vn.toml"] {
        match scenario::resolve(given) {
            Err(ScenarioError::Io { file, .. }) => assert_eq!(file, given),
            other => panic!("{given}: {other:?}"),
        }
    }
    let e = scenario::resolve("s1-stationary-vn").expect_err("no such scenario");
    assert!(matches!(e, ScenarioError::Unknown { .. }), "{e:?}");
    assert!(e.to_string().contains("rocmpc scenarios"), "{e}");
    let sc = scenario::resolve("s1-stationary-van").expect("shipped");
    assert_eq!(sc.name, "s1-stationary-van");
    // A symlink loop is a loop, not a missing file.
    let dir = scratch("symlink-loop");
    let (a, b) = (dir.join("a.toml"), dir.join("b.toml"));
    std::os::unix::fs::symlink(&b, &a).expect("symlink");
    std::os::unix::fs::symlink(&a, &b).expect("symlink");
    match scenario::resolve(a.to_str().expect("utf-8")) {
        Err(e @ ScenarioError::Io { .. }) => {
            assert!(!e.to_string().contains("No such file"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_start_the_planner_would_refuse_is_refused_with_the_field() {
    // An obstacle overlapping the host at t = 0, or a host 1e9 m long, ran with exit 0 and
    // "collision YES", though the planner refuses such a scene as an input error.
    let e = err(&GOOD.replace("s_m = 100.0", "s_m = 2.0"));
    assert!(
        e.starts_with("bad.toml: field `obstacles[0].s_m`: expected a footprint clear"),
        "{e}"
    );
    let e = err(&GOOD.replace("class = \"passenger_car\"", "length_m = 1e9\nwidth_m = 1.8"));
    assert!(e.starts_with("bad.toml: field `host.length_m`"), "{e}");
    let e = err(&GOOD.replace("class = \"passenger_car\"", "length_m = 4.5\nwidth_m = 6.5"));
    assert!(
        e.starts_with("bad.toml: field `host.width_m`: expected less than the road's width"),
        "{e}"
    );
    // Beside the host in the next lane is a start, not a collision.
    let beside = GOOD
        .replace("lane = 0\nspeed_kmh = 0.0", "lane = 1\nspeed_kmh = 0.0")
        .replace("s_m = 100.0", "s_m = 0.0");
    Scenario::parse(&beside, "ok").expect("a van beside the host");
}

#[test]
fn a_scene_refused_mid_run_names_the_scene_field_and_the_file_fields_it_came_from() {
    // It said `scenario x: step 3: Obstacle { index: 0, field: S } is out of its physical
    // range`: neither the file's field nor what the planner takes.
    use rocmpc_core::input::{Field, InputError, ObstacleField};
    let e = rocmpc_host::sim::SimError::Input {
        scenario: "x".into(),
        step: 3,
        error: InputError::OutOfRange(Field::Obstacle {
            index: 1,
            field: ObstacleField::S,
        }),
    };
    assert_eq!(
        e.to_string(),
        "scenario x: step 3: the planner refused obstacles[1].s.p: expected -100000 to 100000 m (the scene's value comes from the file's obstacles[1].s_m and speed_kmh, after the steps run so far)"
    );
}
