//! The core as Cortex-M4F firmware: `tests/firmware` is built for `thumbv7em-none-eabihf`
//! (no std, no allocator), run under QEMU (`mps2-an386`, Cortex-M4), and every control it
//! prints is compared with the host's f32 planner on the same closed loop. Both compute in
//! IEEE single precision with the same operations in the same order (Rust does not fuse
//! multiply-adds on its own), so the controls must be bit-identical. Also bounds the
//! planner state and the stack of one planning call, and counts the instructions of each
//! call under QEMU's `-icount` against a committed reference (issue 17). Fails, saying what to install, when
//! QEMU or the target is missing (the README's test command, `bash tests/run`, installs both):
//! a test that cannot run does not pass.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use object::{Object, ObjectSymbol};
use rocmpc_core::solver::{SolveStatus, WorkingSet};
use rocmpc_core::{
    AxisState, Cast, EgoState, Obstacle, PlanStatus, Planner, Road, Rocmpc, Scene, Settings,
    Target, VehicleClass,
};
use rocmpc_host::traffic::obstacle_from_record;
use rocmpc_host::{scenario, sim};
use std::path::Path;
use std::process::Command;

#[path = "../benches/envelope.rs"]
mod envelope;
#[path = "firmware/src/frame.rs"]
mod frame;
#[path = "../benches/searched_scene.rs"]
mod searched_scene;
use envelope::envelope;
use frame::{Group, CAPACITY, RECORD};

/// Bounds the test holds the firmware to.
const MAX_STACK_BYTES: usize = 20 * 1024;
/// 36 KiB: each axis keeps `H^-1 a_i` for every row beside `M` (core/src/solver.rs, `Ldp::q`),
/// 6.4 kB more than with `R^-1` and `H^-1` (28472 B), for 5 % fewer instructions per call.
const MAX_STATE_F32_N20_M4: usize = 36 * 1024;

fn missing() -> Option<String> {
    if Command::new("qemu-system-arm")
        .arg("--version")
        .output()
        .is_err()
    {
        return Some("qemu-system-arm is not installed (apt-get install qemu-system-arm)".into());
    }
    let targets = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output();
    match targets {
        Ok(o) if String::from_utf8_lossy(&o.stdout).contains("thumbv7em-none-eabihf") => None,
        _ => Some("the thumbv7em-none-eabihf target is not installed (rustup target add thumbv7em-none-eabihf)".into()),
    }
}

/// A routine of the ARM run-time ABI or of compiler-builtins that computes in double
/// precision (`__aeabi_dadd`, `__aeabi_f2d`, `__adddf3`, `__truncdfsf2`, ...). Matched on the
/// name without a legacy-mangled symbol's hash (`17h` and 16 hex digits, then `E`): the hash
/// of a crate's symbols changes with the path it is built at, and one spelled `df3`
/// (`..lateral_box17hf0f4676ed8fddf3dE`, in a clone at another path) was taken for a helper.
fn is_double_helper(name: &str) -> bool {
    let unhashed = name
        .strip_suffix('E')
        .and_then(|body| {
            let cut = body.len().checked_sub(19)?;
            let hash = body.get(cut..)?;
            let hex = hash.strip_prefix("17h")?;
            hex.chars()
                .all(|c| c.is_ascii_hexdigit())
                .then(|| &body[..cut])
        })
        .unwrap_or(name);
    let aeabi = unhashed
        .strip_prefix("__aeabi_")
        .is_some_and(|r| r.starts_with('d') || r.ends_with("2d"));
    let builtin = [
        "df3", "dfsf", "sfdf", "sidf", "didf", "tidf", "dfsi", "dfdi", "dfti",
    ]
    .iter()
    .any(|p| unhashed.contains(p));
    aeabi || builtin
}

/// Instructions per planning call of the canned closed loop on the Cortex-M4 image
/// (`rustc 1.95.0`, release, fat LTO), the reference the test holds the image to: it fails
/// when the median or the maximum grows by more than [`COUNT_TOLERANCE`]. QEMU's `-icount`
/// makes them deterministic, so they hold on a loaded machine; a new compiler may move them
/// (then update them with the commit that says so).
const REFERENCE_MEDIAN: u64 = 28_360;
const REFERENCE_MAX: u64 = 41_360;
const COUNT_TOLERANCE: f64 = 0.05;
/// The same over the replayed closed loops of the shipped scenarios (the counts harness's
/// recorded calls, f32, capacity 8) and over the searched scenes of `benches/search-worst.json`.
const REFERENCE_RECORDED_MEDIAN: u64 = 28_920;
const REFERENCE_RECORDED_MAX: u64 = 132_280;
const REFERENCE_SEARCHED_MEDIAN: u64 = 276_040;
const REFERENCE_SEARCHED_MAX: u64 = 482_520;
/// The envelope's cost of an active-set change on the image, and its bound of a call at the
/// default budget of changes (`benches/envelope.rs`), held like the figures above.
const REFERENCE_PER_CHANGE: u64 = 6_996;
const REFERENCE_BOUND: u64 = 798_768;
/// The Cortex-M4F's clock on the parts this is for (STM32F4), Hz.
const CLOCK_HZ: f64 = 168e6;

/// Instructions per SysTick tick, from the image's calibration line.
fn instructions_per_tick(text: &str) -> u64 {
    let cal = text
        .lines()
        .find_map(|l| l.strip_prefix("calibration "))
        .expect("a calibration line");
    let f: Vec<&str> = cal.split_whitespace().collect();
    let (known, cal_ticks): (u64, u64) = (f[0].parse().unwrap(), f[2].parse().unwrap());
    assert!(cal_ticks > 0, "SysTick did not count: {cal}");
    let per_tick = known as f64 / cal_ticks as f64;
    // One tick is a whole number of instructions under -icount (40 on mps2-an386's 25 MHz
    // SysTick clock at 1 ns per instruction): anything else means icount is off.
    assert!(
        (per_tick - per_tick.round()).abs() < 1e-3,
        "{per_tick} instructions per tick: QEMU's -icount is not in effect"
    );
    per_tick.round() as u64
}

/// The calibration line gives instructions per SysTick tick; turn the per-call ticks of
/// `what` into instructions, report them with what they are at 168 MHz, and hold their
/// median and maximum to `reference`.
fn instructions_per_call(text: &str, ticks: &[u64], what: &str, reference: (u64, u64)) {
    let per_tick = instructions_per_tick(text);
    assert!(!ticks.is_empty(), "{what}: no calls");
    let mut n: Vec<u64> = ticks.iter().map(|t| t * per_tick).collect();
    n.sort_unstable();
    let at = |q: f64| n[((n.len() - 1) as f64 * q).round() as usize];
    let (median, p99, max) = (at(0.5), at(0.99), n[n.len() - 1]);
    let us = |i: u64, cpi: f64| i as f64 * cpi / CLOCK_HZ * 1e6;
    println!(
        "firmware: {what}: instructions per planning call (QEMU -icount, {} calls, resolution {per_tick}): median {median}, p99 {p99}, max {max}",
        n.len()
    );
    println!(
        "firmware: {what}: at 168 MHz and 1.0 to 2.0 cycles per instruction: median {:.0}-{:.0} us, max {:.0}-{:.0} us",
        us(median, 1.0),
        us(median, 2.0),
        us(max, 1.0),
        us(max, 2.0)
    );
    held_to(&format!("{what}: median"), reference.0, median);
    held_to(&format!("{what}: max"), reference.1, max);
}

/// Print `figure` (instructions) against its reference `was`, and fail when it grew by more
/// than [`COUNT_TOLERANCE`].
fn held_to(figure: &str, was: u64, now: u64) {
    let growth = now as f64 / was as f64 - 1.0;
    println!(
        "firmware: {figure} {was} -> {now} instructions ({:+.1} %)",
        100.0 * growth
    );
    assert!(
        growth <= COUNT_TOLERANCE,
        "{figure} grew {was} -> {now} instructions ({:+.1} %, tolerance {:.0} %)",
        100.0 * growth,
        100.0 * COUNT_TOLERANCE
    );
}

/// The records of the replay: every step of every shipped scenario's closed loop (ROCMPC
/// f64 on the linear plant, as `cargo bench --bench counts` records them, a fresh planner per
/// scenario), then each searched scene after its scenario's steps before it, all cast to
/// f32 as the counts harness casts them; with each record's scenario and step.
fn replay_records() -> (Vec<[u8; RECORD]>, Vec<String>) {
    const N: usize = 20;
    let runs = sim::shipped_closed_loops(N).expect("simulates");
    let record = |fresh: bool, group: Group, sc: &scenario::Scenario, seen: &sim::Seen| {
        let (t, ego, obstacles) = seen;
        let (road, target) = sim::road_and_target(sc, ego.s.p);
        let (road, target): (Road<f32>, Target<f32>) = (road.cast(), target.cast());
        let obstacles: Vec<Obstacle<f32>> = obstacles.iter().map(|o| o.cast()).collect();
        assert!(
            obstacles.len() <= CAPACITY,
            "{}: {} obstacles",
            sc.name,
            obstacles.len()
        );
        let settings = sim::settings_f32(sc);
        let r = frame::encode(
            fresh,
            group,
            &Scene {
                time_ns: rocmpc_core::nanoseconds(*t),
                ego: ego.cast(),
                road,
                target,
                obstacles: &obstacles,
            },
            &settings,
        );
        // The record carries only the fields a scenario may change: the image must plan with
        // exactly the settings the counts harness plans this scenario with.
        let decoded = frame::decode(&r, &mut [Obstacle::default(); CAPACITY]).expect("decodes");
        assert_eq!(
            decoded.settings, settings,
            "{}: settings the record cannot carry",
            sc.name
        );
        r
    };
    let (mut records, mut labels) = (Vec::new(), Vec::new());
    for (sc, seen) in &runs {
        for (k, step) in seen.iter().enumerate() {
            records.push(record(k == 0, Group::Recorded, sc, step));
            labels.push(format!("{} step {k}", sc.name));
        }
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/search-worst.json");
    let found: Vec<searched_scene::SearchedScene> =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("search-worst.json"))
            .expect("search-worst.json parses");
    for s in &found {
        let (sc, seen) = runs
            .iter()
            .find(|(sc, _)| sc.name == s.scenario)
            .unwrap_or_else(|| panic!("no shipped scenario {}", s.scenario));
        for (k, step) in seen[..s.step].iter().enumerate() {
            records.push(record(k == 0, Group::Prefix, sc, step));
            labels.push(format!("{} step {k}", sc.name));
        }
        let [sp, sv, dp, dv] = s.ego;
        let scene = (
            s.time_s,
            EgoState {
                s: AxisState { p: sp, v: sv },
                d: AxisState { p: dp, v: dv },
            },
            s.obstacles.iter().map(obstacle_from_record).collect(),
        );
        records.push(record(s.step == 0, Group::Searched, sc, &scene));
        labels.push(format!("{} step {} (searched)", sc.name, s.step));
    }
    (records, labels)
}

/// What the host's f32 planner (capacity 8) gives for one record, a fresh one where the
/// record says so: the line the image must print for the call, the call's active-set
/// changes, and the `solve` lines (without their ticks) of the cold solves of the two QPs
/// it would solve first, as the image prints them for a record flagged [`frame::SOLVES`].
struct Expected {
    line: String,
    changes: u16,
    solves: Vec<String>,
}

fn replay_expected(records: &[[u8; RECORD]]) -> Vec<Expected> {
    let mut planner: Option<Rocmpc<f32, 20, CAPACITY>> = None;
    let mut obstacles = [Obstacle::default(); CAPACITY];
    records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let d = frame::decode(r, &mut obstacles).expect("a record the test wrote");
            if d.fresh || planner.is_none() {
                planner = Some(Rocmpc::new(d.settings).unwrap());
            }
            let p = planner.as_mut().unwrap();
            let g = d.group.letter();
            let scene = d.scene(&obstacles);
            let solves = match p.problems(&scene) {
                Ok(problems) => {
                    let (lon, lat) = p.axes();
                    [("lat", lat, &problems.lat), ("lon", lon, &problems.lon)]
                        .into_iter()
                        .map(|(name, axis, qp)| {
                            let sol =
                                axis.solve(qp, &mut WorkingSet::default(), &p.settings().solver);
                            format!(
                                "solve {g} {i} {name} {} {}",
                                sol.iterations,
                                u8::from(sol.status == SolveStatus::Solved)
                            )
                        })
                        .collect()
                }
                Err(_) => vec![format!("solve {g} {i} none")],
            };
            let (line, changes) = match p.plan(&scene) {
                Ok(plan) => (
                    format!(
                        "replay {g} {i} {:08x} {:08x} {}",
                        plan.control.a_s.to_bits(),
                        plan.control.a_d.to_bits(),
                        u8::from(plan.status != PlanStatus::Solved)
                    ),
                    plan.stats.iterations,
                ),
                Err(_) => (format!("replay {g} {i} error"), 0),
            };
            Expected {
                line,
                changes,
                solves,
            }
        })
        .collect()
}

#[test]
fn the_double_helper_names_are_recognised() {
    for n in [
        "__aeabi_dadd",
        "__aeabi_dcmplt",
        "__aeabi_d2f",
        "__aeabi_f2d",
        "__aeabi_ui2d",
        "_RNvNtNtCs7NhdfSRABLd_17compiler_builtins5float3add8___adddf3",
        "__truncdfsf2",
        "__floatunsidf",
    ] {
        assert!(is_double_helper(n), "{n}");
    }
    for n in [
        "__aeabi_memcpy",
        "__aeabi_fadd",
        "__aeabi_uidiv",
        "__aeabi_ldivmod",
        "__addsf3",
        "main",
        // A planner symbol whose hash spells `df3` (built in a clone at another path).
        "_ZN11rocmpc_core7planner17Cuts$LT$T$C$_$GT$11lateral_box17hf0f4676ed8fddf3dE",
    ] {
        assert!(!is_double_helper(n), "{n}");
    }
}

#[test]
fn firmware_on_qemu_matches_the_host_f32_planner_bit_for_bit() {
    if let Some(why) = missing() {
        panic!("firmware_on_qemu cannot run: {why}");
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/firmware");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let build = |bin: &str| {
        Command::new(&cargo)
            .current_dir(&dir)
            .args(["build", "--release", "--bin", bin])
            .env_remove("CARGO_TARGET_DIR")
            .env_remove("RUSTFLAGS")
            .status()
            .expect("cargo runs")
            .success()
    };
    assert!(build("rocmpc-firmware"), "firmware build failed");
    // Panic freedom: this image links panic-never; it links only if no planning call
    // (ROCMPC f32 and f64, enumerated MPC f32) can reach a panic.
    assert!(
        build("panic-check"),
        "panic-check did not link: a panic path is reachable from a planning call"
    );
    println!(
        "firmware: panic-check linked with panic-never: no reachable panic in the planning calls"
    );
    let elf = dir.join("target/thumbv7em-none-eabihf/release/rocmpc-firmware");
    // The Cortex-M4F's FPU is single precision: a double on the planning path is a software
    // routine of tens of cycles per operation. The image plans in f32 and nothing else, so
    // any such routine linked into it comes from the planner.
    let image = std::fs::read(&elf).expect("firmware image");
    let file = object::File::parse(&*image).expect("an ELF image");
    let doubles: Vec<String> = file
        .symbols()
        .filter_map(|s| s.name().ok())
        .filter(|n| is_double_helper(n))
        .map(String::from)
        .collect();
    assert!(
        doubles.is_empty(),
        "the f32 firmware links software double precision: {doubles:?}"
    );
    println!("firmware: no software double-precision routine linked (f32 planning path)");
    // The scenes to replay, in a file the image reads through semihosting from QEMU's
    // working directory.
    let (mut records, labels) = replay_records();
    // The calls that take a change get their first QPs solved cold on the image too: the
    // cost of a change there.
    let expected = replay_expected(&records);
    for (r, e) in records.iter_mut().zip(&expected) {
        let d = frame::decode(r, &mut [Obstacle::default(); CAPACITY]).expect("decodes");
        if d.group != Group::Prefix && e.changes > 0 {
            r[0] |= frame::SOLVES;
        }
    }
    let flagged = |r: &[u8; RECORD]| {
        frame::decode(r, &mut [Obstacle::default(); CAPACITY])
            .expect("decodes")
            .solves
    };
    let work = std::env::temp_dir().join(format!("rocmpc-firmware-{}", std::process::id()));
    std::fs::create_dir_all(&work).expect("a scratch directory");
    std::fs::write(work.join("frames.bin"), records.concat()).expect("frames.bin written");
    let out = Command::new("timeout")
        .arg("120")
        .arg("qemu-system-arm")
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-nographic",
            "-semihosting-config",
            "enable=on,target=native",
            // Virtual time advances 2^0 ns per instruction: the image's SysTick readings
            // count instructions (QEMU is not cycle accurate; instructions are what it
            // counts exactly).
            "-icount",
            "shift=0,align=off,sleep=off",
            "-kernel",
        ])
        .arg(&elf)
        .current_dir(&work)
        .output()
        .expect("qemu runs");
    let _ = std::fs::remove_dir_all(&work);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "firmware failed: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.lines().any(|l| l == "done"),
        "firmware did not finish: {text}"
    );

    // The host's f32 planner on the same closed loop.
    let settings = Settings::<f32>::paper();
    let mut planner = Rocmpc::<f32, 20, 4>::new(settings).unwrap();
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    };
    let target = Target {
        lane: 0,
        speed: 80.0 / 3.6,
    };
    let mut ego = EgoState {
        s: AxisState {
            p: 0.0,
            v: 80.0 / 3.6,
        },
        d: AxisState { p: 1.5, v: 0.0 },
    };
    let obstacles = [Obstacle {
        id: 0,
        size: VehicleClass::Van.dimensions(),
        s: AxisState { p: 150.0, v: 0.0 },
        d: AxisState { p: 1.5, v: 0.0 },
    }];
    let plans: Vec<&str> = text.lines().filter(|l| l.starts_with("plan ")).collect();
    assert_eq!(plans.len(), 120, "{text}");
    let mut steered = 0;
    let mut ticks = Vec::new();
    for (step, line) in plans.iter().enumerate() {
        let (line, took) = line
            .split_once(" ticks ")
            .expect("a plan line ends in its ticks");
        ticks.push(took.parse::<u64>().expect("ticks"));
        let f: Vec<&str> = line.split_whitespace().collect();
        let plan = planner
            .plan(&Scene {
                time_ns: step as u64 * 250_000_000,
                ego,
                road,
                target,
                obstacles: &obstacles,
            })
            .unwrap();
        let want = format!(
            "plan {step} {:08x} {:08x} {}",
            plan.control.a_s.to_bits(),
            plan.control.a_d.to_bits(),
            u8::from(plan.status != PlanStatus::Solved)
        );
        assert_eq!(line, want, "step {step}: firmware vs host ({f:?})");
        steered += usize::from(plan.control.a_d != 0.0);
        ego = ego.step(plan.control, settings.ts);
    }
    assert!(
        steered > 10,
        "the canned scenario must make the planner work"
    );
    instructions_per_call(
        &text,
        &ticks,
        "canned closed loop",
        (REFERENCE_MEDIAN, REFERENCE_MAX),
    );

    // The replay: every line as the host's f32 planner plans it, bit for bit.
    let per_tick = instructions_per_tick(&text);
    let replayed: Vec<&str> = text.lines().filter(|l| l.starts_with("replay ")).collect();
    assert_eq!(replayed.len(), records.len(), "replayed calls");
    let (mut recorded, mut searched) = (Vec::new(), Vec::new());
    let mut costliest: [Vec<(u64, &str)>; 2] = [Vec::new(), Vec::new()];
    // (changes, instructions) of every counted call.
    let mut calls: Vec<(u16, u64)> = Vec::new();
    for ((line, want), label) in replayed.iter().zip(&expected).zip(&labels) {
        let (line, took) = line
            .split_once(" ticks ")
            .expect("a replay line ends in its ticks");
        assert_eq!(line, want.line, "firmware vs host ({label})");
        let took = took.parse::<u64>().expect("ticks");
        if line.as_bytes().get(7) != Some(&b'p') {
            calls.push((want.changes, took * per_tick));
        }
        let (group, slot) = match line.as_bytes().get(7) {
            Some(b'r') => (&mut recorded, 0),
            Some(b's') => (&mut searched, 1),
            _ => continue,
        };
        group.push(took);
        costliest[slot].push((took, label));
    }
    println!(
        "firmware: {} replayed calls planned as the host's f32 planner plans them, bit for bit",
        replayed.len()
    );
    for (what, mut calls) in ["recorded", "searched"].into_iter().zip(costliest) {
        calls.sort_by_key(|c| std::cmp::Reverse(c.0));
        let top: Vec<String> = calls
            .iter()
            .take(5)
            .map(|(t, label)| format!("{label} {}", t * per_tick))
            .collect();
        println!("firmware: the costliest {what} calls: {}", top.join(", "));
    }
    instructions_per_call(
        &text,
        &recorded,
        "shipped scenarios' closed loops",
        (REFERENCE_RECORDED_MEDIAN, REFERENCE_RECORDED_MAX),
    );
    instructions_per_call(
        &text,
        &searched,
        "searched scenes",
        (REFERENCE_SEARCHED_MEDIAN, REFERENCE_SEARCHED_MAX),
    );

    // The cold solves: the same changes and verdicts as on the host, and what a change costs.
    let want: Vec<&String> = expected
        .iter()
        .zip(&records)
        .filter(|(_, r)| flagged(r))
        .flat_map(|(e, _)| &e.solves)
        .collect();
    let solved: Vec<&str> = text.lines().filter(|l| l.starts_with("solve ")).collect();
    assert_eq!(solved.len(), want.len(), "cold solves on the image");
    let mut solves: Vec<(u16, u64)> = Vec::new();
    for (line, want) in solved.iter().zip(want) {
        let (line, took) = line
            .split_once(" ticks ")
            .expect("a solve line ends in its ticks");
        assert_eq!(line, want, "firmware vs host cold solve");
        let changes = line.split_whitespace().nth(4).expect("changes");
        solves.push((
            changes.parse().expect("changes"),
            took.parse::<u64>().expect("ticks") * per_tick,
        ));
    }
    // In whole instructions, rounded up.
    let (per_change, rest) = envelope(&solves, &calls);
    let (per_change, rest) = (per_change.ceil() as u64, rest.ceil() as u64);
    let budget = Settings::<f32>::paper().max_call_iterations;
    let bound = |budget: u16| rest + u64::from(budget) * per_change;
    let ms = |i: u64, cpi: f64| i as f64 * cpi / CLOCK_HZ * 1e3;
    println!(
        "firmware: a call at its budget of {budget} active-set changes is within {rest} + {budget} x {per_change} = {} instructions ({:.2}-{:.2} ms at 168 MHz and 1.0 to 2.0 cycles per instruction): an envelope of the {} counted calls and the {} cold solves of the first QPs of the {} that took a change, not a proof",
        bound(budget),
        ms(bound(budget), 1.0),
        ms(bound(budget), 2.0),
        calls.len(),
        solves.len(),
        records.iter().filter(|r| flagged(r)).count()
    );
    let smaller: Vec<String> = [10u16, 20, 50]
        .iter()
        .map(|&b| format!("{b}: {} ({:.2} ms at 1.0)", bound(b), ms(bound(b), 1.0)))
        .collect();
    println!(
        "firmware: the same envelope at smaller budgets (Settings::max_call_iterations): {}",
        smaller.join(", ")
    );
    held_to("a change", REFERENCE_PER_CHANGE, per_change);
    held_to("a call at the budget", REFERENCE_BOUND, bound(budget));

    let value = |key: &str| -> usize {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .unwrap_or_else(|| panic!("no `{key}` in {text}"))
    };
    let stack = value("stack");
    let state = value("state f32 N20 M4");
    println!("firmware: stack of one planning call {stack} bytes, planner state (f32, N 20, M 4) {state} bytes");
    for l in text.lines().filter(|l| l.starts_with("state ")) {
        println!("firmware: {l} bytes");
    }
    assert!(
        stack <= MAX_STACK_BYTES,
        "stack {stack} > {MAX_STACK_BYTES}"
    );
    assert!(
        state <= MAX_STATE_F32_N20_M4,
        "state {state} > {MAX_STATE_F32_N20_M4}"
    );
    // Flash and RAM of the image, from its section headers.
    if let Ok(o) = Command::new("readelf")
        .args(["-S", "-W"])
        .arg(&elf)
        .output()
    {
        let (mut flash, mut ram) = (0usize, 0usize);
        for l in String::from_utf8_lossy(&o.stdout).lines() {
            let cols: Vec<&str> = l.split_whitespace().collect();
            let Some(i) = cols.iter().position(|c| c.starts_with('.')) else {
                continue;
            };
            let (name, size) = (
                cols[i],
                cols.get(i + 4)
                    .and_then(|s| usize::from_str_radix(s, 16).ok())
                    .unwrap_or(0),
            );
            match name {
                ".vector_table" | ".text" | ".rodata" => flash += size,
                ".data" => {
                    flash += size;
                    ram += size;
                }
                ".bss" | ".uninit" => ram += size,
                _ => {}
            }
        }
        println!("firmware: image flash {flash} bytes, static RAM {ram} bytes");
    }
    // Panic paths left: calls to the bounds-check panic in the disassembly.
    // `tests/run` installs it; a check that cannot run fails, it does not skip.
    let o = Command::new("llvm-objdump")
        .args(["-d", "--no-show-raw-insn"])
        .arg(&elf)
        .output()
        .expect("llvm-objdump runs (Debian package llvm; tests/run installs it)");
    assert!(
        o.status.success(),
        "llvm-objdump failed on {}",
        elf.display()
    );
    let dis = String::from_utf8_lossy(&o.stdout);
    let sites = dis
        .lines()
        .filter(|l| l.contains("bl") && l.contains("panic_bounds_check"))
        .count();
    let fmt = dis
        .lines()
        .filter(|l| {
            l.contains("bl") && l.contains("<core::panicking::panic_fmt")
                || l.contains("panic_fmt>")
        })
        .count();
    println!(
        "firmware: {sites} call sites of panic_bounds_check, {fmt} of panic_fmt (llvm-objdump -d)"
    );
    assert_eq!(sites + fmt, 0, "panic paths are back in the firmware image");
}
