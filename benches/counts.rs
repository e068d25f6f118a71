//! Instructions per planning call, counted by valgrind's callgrind: the figures that do not
//! move with the load on a shared machine. `cargo bench --bench counts [-- --check]`.
//!
//! The scenes ROCMPC saw in its own closed loop on the linear plant (every step of every
//! shipped scenario, as in `benches/latency.rs`) are recorded natively and written to a file.
//! Then this binary runs itself under callgrind once per planner (ROCMPC f64 and f32,
//! enumerated MPC f64), with collection switched on only inside `counted_plan` (the call to
//! `Planner::plan`) and a dump each time it returns: one count per call. A second pass per
//! planner counts each axis QP solve on its own (`counted_solve`, the dense in-house solver
//! on the planner's first box of every step) beside the solver's active-set iterations, and
//! fits instructions = fixed + per-iteration x iterations, so the cost of one iteration is
//! measured, not derived from times. A third pass counts ROCMPC's call (f64, and f32 on the
//! same scenes) on each scene `cargo bench --bench search` kept (`benches/search-worst.json`),
//! with the planner in the state its closed loop left: the worst call found, in instructions.
//!
//! Writes `benches/COUNTS.md`. With `--check` it writes nothing and compares against
//! `benches/counts-reference.json`, exiting non-zero when a median or a maximum grew by more
//! than `TOLERANCE`; with `--update` it rewrites the reference from this run. Counts depend on the compiler and its
//! flags: the reference records the `rustc` that wrote it, and `--check` says when another
//! one runs it.
//!
//! Counts also depend on the instruction set the build may use. The default target's baseline
//! (x86-64, SSE2: two f64 lanes) keeps `COUNTS.md` and `counts-reference.json`; a build with
//! `-C target-cpu=x86-64-v3` (AVX2 and FMA: four lanes, every x86-64 core since 2013-2015)
//! keeps `COUNTS-x86-64-v3.md` and `counts-reference-x86-64-v3.json`. The code and its
//! results are the same: Rust contracts no `a * b + c` into an FMA, so the planner's
//! arithmetic is bit for bit the same at both levels, and only the instructions differ.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // a harness that cannot run should stop

use rocmpc_core::planner::QPS_PER_CALL;
use rocmpc_core::solver::{SolverSettings, WorkingSet};
use rocmpc_core::{
    AxisState, Cast, EgoState, EnumeratedMpc, Obstacle, Planner, Real, Road, Rocmpc, Scene, Target,
};
use rocmpc_host::scenario::{self, Scenario, CAPACITY};
use rocmpc_host::sim;
use rocmpc_host::traffic::{obstacle_from_record, obstacle_record, ObstacleRecord};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;

mod envelope;
mod searched_scene;
use envelope::envelope;
use searched_scene::SearchedScene;

const N: usize = 20;
/// Growth of a median or a maximum, against the reference, that fails `--check`.
const TOLERANCE: f64 = 0.05;

/// One recorded step: time, ego `(s, v_s, d, v_d)`, obstacles.
type Step = (f64, [f64; 4], Vec<ObstacleRecord>);

#[derive(Serialize, Deserialize)]
struct Recording {
    /// Scenario name and its steps.
    scenarios: Vec<(String, Vec<Step>)>,
}

/// One counted call.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Call {
    scenario: String,
    step: usize,
    instructions: u64,
    /// Active-set changes of the call's largest QP.
    iterations: u16,
    qps: u16,
    /// Active-set changes summed over the call's QPs.
    changes: u16,
}

fn searched_scenes() -> Vec<SearchedScene> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("search-worst.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
struct Figures {
    calls: usize,
    median: u64,
    p99: u64,
    max: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Reference {
    /// `rustc -V` of the run.
    rustc: String,
    /// Planner name -> figures per planning call.
    planners: BTreeMap<String, Figures>,
}

const PLANNERS: [&str; 3] = ["rocmpc-f64", "rocmpc-f32", "mpc-f64"];

// valgrind 3.19 stops at the first AVX-512 instruction: counts need a level below it.
#[cfg(target_feature = "avx512f")]
compile_error!("built with AVX-512, which valgrind does not run: build with -C target-cpu=x86-64-v3 or without a target-cpu");

/// The instruction-set level this binary was built for: its name as written in the files'
/// names (empty for the baseline) and as described in `COUNTS.md`.
fn level() -> (&'static str, &'static str) {
    if cfg!(all(target_feature = "avx2", target_feature = "fma")) {
        (
            "-x86-64-v3",
            "x86-64-v3 (AVX2 and FMA, `-C target-cpu=x86-64-v3`)",
        )
    } else {
        ("", "x86-64 (the default target's baseline, SSE2)")
    }
}

fn record() -> Recording {
    let runs = sim::shipped_closed_loops(N).expect("simulates");
    let scenarios = runs
        .into_iter()
        .map(|(sc, scenes)| {
            let steps = scenes
                .iter()
                .map(|(t, e, obs)| {
                    let ego = [e.s.p, e.s.v, e.d.p, e.d.v];
                    (*t, ego, obs.iter().map(obstacle_record).collect())
                })
                .collect();
            (sc.name, steps)
        })
        .collect();
    Recording { scenarios }
}

/// Call `visit` with the step `(t, e, obs)` of `sc` as a scene in scalar `T`.
fn with_scene<T: Real, R>(
    sc: &Scenario,
    (t, e, obs): &Step,
    visit: impl FnOnce(&Scene<'_, T>) -> R,
) -> R {
    let (road, target) = sim::road_and_target(sc, e[0]);
    let (road, target): (Road<T>, Target<T>) = (road.cast(), target.cast());
    let ego = EgoState {
        s: AxisState { p: e[0], v: e[1] },
        d: AxisState { p: e[2], v: e[3] },
    };
    let obstacles: Vec<Obstacle<T>> = obs.iter().map(|o| obstacle_from_record(o).cast()).collect();
    visit(&Scene {
        time_ns: rocmpc_core::nanoseconds(*t),
        ego: ego.cast(),
        road,
        target,
        obstacles: &obstacles,
    })
}

/// Call `visit` with each recorded step of `sc` as a scene in scalar `T`.
fn each_scene<T: Real>(sc: &Scenario, steps: &[Step], mut visit: impl FnMut(usize, &Scene<'_, T>)) {
    for (k, step) in steps.iter().enumerate() {
        with_scene(sc, step, |scene| visit(k, scene));
    }
}

/// The measured call: callgrind collects only inside it and dumps when it returns. The
/// `Result` is the caller's to open: `p.plan`'s return slot is this function's, so the plan
/// is written once, where the caller reads it. Opened here, its move out of the `Result`
/// (1.7 kB in f64) was counted as the planner's, 196 instructions a call.
#[inline(never)]
fn counted_plan<T: rocmpc_core::Real, P: Planner<T, N, CAPACITY>>(
    p: &mut P,
    scene: &Scene<'_, T>,
) -> Result<rocmpc_core::Plan<T, N, CAPACITY>, rocmpc_core::input::InputError> {
    p.plan(black_box(scene))
}

/// One axis QP solved cold by the in-house solver: callgrind collects only inside it. Cold
/// as the planner starts cold, by `clear` on a working set it keeps: a `WorkingSet::default()`
/// here counted its zeroing too (f64: 3.2 kB, which glibc's memset clears with `rep stosb`,
/// one instruction per byte under callgrind), half the fixed part of a solve.
#[inline(never)]
fn counted_solve<T: rocmpc_core::Real>(
    qp: &rocmpc_core::qp::AxisQp<T, N>,
    data: &rocmpc_core::qp::QpData<T, N>,
    settings: &SolverSettings<T>,
    ws: &mut WorkingSet<T, N>,
) -> u16 {
    ws.clear();
    black_box(qp.solve(black_box(data), ws, settings)).iterations
}

/// Write `name step iterations qps a_s a_d changes` for one counted call: the largest QP's
/// active-set changes, the QPs, the control's bits in hex and the changes of all QPs (the
/// instructions come from callgrind's dumps, in the same order). Builds for two x86-64 levels
/// must write the same lines: CI compares them.
fn line<T: Real>(
    lines: &mut String,
    name: &str,
    k: usize,
    plan: &rocmpc_core::Plan<T, N, CAPACITY>,
) {
    let s = &plan.stats;
    let (a_s, a_d) = (plan.control.a_s.to_f64(), plan.control.a_d.to_f64());
    writeln!(
        lines,
        "{name} {k} {} {} {:016x} {:016x} {}",
        s.max_iterations,
        s.qps,
        a_s.to_bits(),
        a_d.to_bits(),
        s.iterations
    )
    .unwrap();
}

/// Replay `steps` through `p`, one counted call per step.
fn plans<T: Real, P: Planner<T, N, CAPACITY>>(
    mut p: P,
    name: &str,
    steps: &[Step],
    sc: &Scenario,
    lines: &mut String,
) {
    each_scene(sc, steps, |k, scene| {
        let plan = counted_plan(&mut p, scene).expect("recorded scenes are valid");
        line(lines, name, k, &plan);
    });
}

/// One counted call on the searched scene `found`. The search costed it with the planner in
/// the state its closed loop left (memory, warm start), so the scenario's recorded steps
/// before it are replayed first, uncounted.
fn searched<T: Real, P: Planner<T, N, CAPACITY>>(
    mut p: P,
    found: &SearchedScene,
    steps: &[Step],
    sc: &Scenario,
    lines: &mut String,
) {
    for step in &steps[..found.step] {
        with_scene(sc, step, |scene| {
            p.plan(scene).expect("recorded scenes are valid");
        });
    }
    let step = (found.time_s, found.ego, found.obstacles.clone());
    let plan = with_scene(sc, &step, |scene| counted_plan(&mut p, scene))
        .expect("searched scenes are valid");
    line(lines, &found.scenario, found.step, &plan);
}

/// Replay `steps` through `p`, counting the cold solve of each step's first box on both
/// axes, writing `name step iterations 1` per solve.
fn solves<T: Real>(
    mut p: Rocmpc<T, N, CAPACITY>,
    name: &str,
    steps: &[Step],
    sc: &Scenario,
    lines: &mut String,
) {
    let s = SolverSettings::default();
    let mut ws = WorkingSet::default();
    each_scene(sc, steps, |k, scene| {
        let problems = p.problems(scene).unwrap();
        let (lon, lat) = p.axes();
        for (axis, data) in [(lon, &problems.lon), (lat, &problems.lat)] {
            let it = counted_solve(axis, data, &s, &mut ws);
            writeln!(lines, "{name} {k} {it} 1").unwrap();
        }
        // Keep the planner's memory as in the closed loop.
        let _ = p.plan(scene);
    });
}

/// Worker: replay every recorded scenario through `planner`, counting its calls (`Plans`), its
/// axis solves (`Solves`), or its calls on the searched scenes only (`Searched`).
fn worker(planner: &str, mode: Mode, recording: &Path, out: &Path) {
    let rec: Recording =
        serde_json::from_str(&std::fs::read_to_string(recording).unwrap()).unwrap();
    let shipped: BTreeMap<String, Scenario> = scenario::shipped()
        .unwrap()
        .into_iter()
        .map(|(_, s)| (s.name.clone(), s))
        .collect();
    let mut lines = String::new();
    let l = &mut lines;
    let roc64 = |sc| Rocmpc::<f64, N, CAPACITY>::new(sim::settings(sc)).unwrap();
    let roc32 = |sc| Rocmpc::<f32, N, CAPACITY>::new(sim::settings_f32(sc)).unwrap();
    if mode == Mode::Searched {
        let steps: BTreeMap<&str, &[Step]> = rec
            .scenarios
            .iter()
            .map(|(name, steps)| (name.as_str(), steps.as_slice()))
            .collect();
        for found in &searched_scenes() {
            let (sc, steps) = (&shipped[&found.scenario], steps[found.scenario.as_str()]);
            match planner {
                "rocmpc-f64" => searched(roc64(sc), found, steps, sc, l),
                "rocmpc-f32" => searched(roc32(sc), found, steps, sc, l),
                other => panic!("no searched scenes for {other}"),
            }
        }
    }
    for (name, steps) in rec.scenarios.iter().filter(|_| mode != Mode::Searched) {
        let sc = &shipped[name];
        match (planner, mode) {
            ("rocmpc-f64", Mode::Plans) => plans(roc64(sc), name, steps, sc, l),
            ("rocmpc-f32", Mode::Plans) => plans(roc32(sc), name, steps, sc, l),
            ("mpc-f64", Mode::Plans) => plans(
                EnumeratedMpc::<f64, N, CAPACITY>::new(sim::settings(sc)).unwrap(),
                name,
                steps,
                sc,
                l,
            ),
            ("rocmpc-f64", Mode::Solves) => solves(roc64(sc), name, steps, sc, l),
            ("rocmpc-f32", Mode::Solves) => solves(roc32(sc), name, steps, sc, l),
            (other, _) => panic!("unknown planner {other}"),
        }
    }
    std::fs::write(out, lines).unwrap();
}

/// Instructions of every dump `dir/<stem>.<n>` in order of the dump number (callgrind numbers
/// them from 1), and each function's own instructions summed over all of them.
fn dumps(dir: &Path, stem: &str) -> (Vec<u64>, BTreeMap<String, u64>) {
    let mut files: Vec<(usize, PathBuf)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            let name = p.file_name()?.to_str()?.to_string();
            let n = name.strip_prefix(&format!("{stem}."))?.parse().ok()?;
            Some((n, p))
        })
        .collect();
    files.sort();
    let mut own: BTreeMap<String, u64> = BTreeMap::new();
    let totals = files
        .iter()
        .map(|(_, p)| {
            let text = std::fs::read_to_string(p).unwrap();
            let _ = std::fs::remove_file(p);
            // Callgrind's format: `fn=(id) name` opens a function (the name only the first
            // time), cost lines are `position cost`, and the line after `calls=` is the
            // inclusive cost of a call, not the function's own.
            let mut names: BTreeMap<String, String> = BTreeMap::new();
            let mut current: Option<String> = None;
            let mut after_call = false;
            let mut total = None;
            for l in text.lines() {
                if let Some(v) = l.strip_prefix("summary: ") {
                    total = v.trim().parse::<u64>().ok();
                } else if let Some(rest) = l.strip_prefix("fn=") {
                    let (id, name) = rest.split_once(' ').unwrap_or((rest, ""));
                    if !name.is_empty() {
                        names.insert(id.to_string(), name.to_string());
                    }
                    current = names.get(id).cloned();
                    after_call = false;
                } else if let Some(rest) = l.strip_prefix("cfn=") {
                    let (id, name) = rest.split_once(' ').unwrap_or((rest, ""));
                    if !name.is_empty() {
                        names.insert(id.to_string(), name.to_string());
                    }
                } else if l.starts_with("calls=") {
                    after_call = true;
                } else if l.starts_with(|c: char| c.is_ascii_digit() || "+-*".contains(c)) {
                    if after_call {
                        after_call = false;
                        continue;
                    }
                    let cost = l
                        .split_whitespace()
                        .nth(1)
                        .and_then(|c| c.parse::<u64>().ok());
                    if let (Some(f), Some(c)) = (&current, cost) {
                        *own.entry(f.clone()).or_default() += c;
                    }
                }
            }
            total.unwrap_or_else(|| panic!("{}: no summary line", p.display()))
        })
        .collect();
    (totals, own)
}

/// What a worker counts.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    /// Every planning call of the recorded closed loops.
    Plans,
    /// The cold solve of every step's first box, per axis.
    Solves,
    /// The planning calls on the searched scenes.
    Searched,
}

impl Mode {
    /// The worker's argument and the stem of its files.
    fn name(self) -> &'static str {
        match self {
            Mode::Plans => "plan",
            Mode::Solves => "solve",
            Mode::Searched => "searched",
        }
    }
}

/// Run the worker for `planner` under callgrind and pair its dumps with its lines.
fn count(
    planner: &str,
    mode: Mode,
    recording: &Path,
    dir: &Path,
) -> (Vec<Call>, BTreeMap<String, u64>) {
    let stem = format!("cg-{planner}-{}", mode.name());
    let lines = dir.join(format!("{stem}.txt"));
    // Exact demangled names: callgrind 3.19 takes no wildcard in `--dump-after`.
    let func = if mode == Mode::Solves {
        "counts::counted_solve"
    } else {
        "counts::counted_plan"
    };
    let exe = std::env::current_exe().unwrap();
    let status = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!(
            "--callgrind-out-file={}",
            dir.join(&stem).display()
        ))
        .arg("--collect-atstart=no")
        .arg(format!("--toggle-collect={func}"))
        .arg(format!("--dump-after={func}"))
        .arg("--dump-instr=no")
        .arg("--compress-strings=yes")
        .arg("--quiet")
        .arg(&exe)
        .arg("--worker")
        .arg(planner)
        .arg(mode.name())
        .arg(recording)
        .arg(&lines)
        .status()
        .expect("valgrind runs (apt-get install valgrind)");
    assert!(status.success(), "callgrind run of {planner} failed");
    let (counts, own) = dumps(dir, &stem);
    let _ = std::fs::remove_file(dir.join(&stem));
    let text = std::fs::read_to_string(&lines).unwrap();
    let calls: Vec<Call> = text
        .lines()
        .zip(&counts)
        .map(|(l, &instructions)| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let iterations = f[2].parse().unwrap();
            Call {
                scenario: f[0].to_string(),
                step: f[1].parse().unwrap(),
                instructions,
                iterations,
                qps: f[3].parse().unwrap(),
                changes: f.get(6).map_or(iterations, |c| c.parse().unwrap()),
            }
        })
        .collect();
    assert_eq!(
        calls.len(),
        text.lines().count(),
        "{planner}: {} dumps for {} calls",
        counts.len(),
        text.lines().count()
    );
    (calls, own)
}

fn pct(sorted: &[u64], p: f64) -> u64 {
    sim::nearest_rank(sorted, p).unwrap_or(0)
}

fn figures(calls: &[Call]) -> Figures {
    let mut v: Vec<u64> = calls.iter().map(|c| c.instructions).collect();
    v.sort_unstable();
    Figures {
        calls: v.len(),
        median: pct(&v, 0.5),
        p99: pct(&v, 0.99),
        max: pct(&v, 1.0),
    }
}

/// Least-squares fit `instructions = a + b iterations`: `(a, b)`.
fn fit(calls: &[Call]) -> (f64, f64) {
    let n = calls.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for c in calls {
        let (x, y) = (f64::from(c.iterations), c.instructions as f64);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    ((sy - b * sx) / n, b)
}

/// Count ROCMPC's calls on the searched scenes (f64, and the same scenes in f32), write their
/// table to `md` and their figures to `reference` as `<planner>-searched`.
fn searched_section(
    md: &mut String,
    reference: &mut Reference,
    recording: &Path,
    dir: &Path,
) -> Vec<Vec<Call>> {
    let found = searched_scenes();
    writeln!(
        md,
        "\n## The searched scenes\n\nThe scenes `cargo bench --bench search` found costliest \
         (`benches/search-worst.json`, found for ROCMPC f64), each called once with the planner \
         in the state its closed loop left it in (the scenario's recorded steps before the scene \
         replayed first, uncounted), as the search costed them. f32 is called on the same \
         scenes, cast.\n\n| planner | scenes | median | max | most changes in a call |\n\
         |---|---|---|---|---|"
    )
    .unwrap();
    let mut counted = Vec::new();
    for planner in ["rocmpc-f64", "rocmpc-f32"] {
        eprintln!("counting {planner} on the searched scenes under callgrind");
        let (calls, _) = count(planner, Mode::Searched, recording, dir);
        assert_eq!(
            calls.len(),
            found.len(),
            "{planner}: one call per searched scene"
        );
        let f = figures(&calls);
        writeln!(
            md,
            "| {planner} | {} | {} | {} | {} |",
            f.calls,
            f.median,
            f.max,
            calls.iter().map(|c| c.changes).max().unwrap_or(0)
        )
        .unwrap();
        reference.planners.insert(format!("{planner}-searched"), f);
        counted.push(calls);
    }
    writeln!(
        md,
        "\n| scenario | step | changes (search) | f64 changes / QPs | f64 instructions | f32 changes / QPs | f32 instructions |\n|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let mut rows: Vec<(&SearchedScene, &Call, &Call)> = found
        .iter()
        .zip(&counted[0])
        .zip(&counted[1])
        .map(|((s, a), b)| (s, a, b))
        .collect();
    rows.sort_by_key(|(_, a, _)| std::cmp::Reverse(a.instructions));
    for (s, a, b) in rows {
        if (a.changes, a.qps) != (s.iterations, s.qps) {
            eprintln!(
                "note: {} step {}: the search counted {} changes over {} QPs, the replay {} over \
                 {}: the solver has changed since benches/search-worst.json was written (cargo \
                 bench --bench search rewrites it)",
                s.scenario, s.step, s.iterations, s.qps, a.changes, a.qps
            );
        }
        writeln!(
            md,
            "| {} | {} | {} | {} / {} | {} | {} / {} | {} |",
            s.scenario,
            s.step,
            s.iterations,
            a.changes,
            a.qps,
            a.instructions,
            b.changes,
            b.qps,
            b.instructions
        )
        .unwrap();
    }
    counted
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--worker") {
        let mode = [Mode::Plans, Mode::Solves, Mode::Searched]
            .into_iter()
            .find(|m| m.name() == args[i + 2])
            .expect("a mode: plan, solve or searched");
        worker(
            &args[i + 1],
            mode,
            Path::new(&args[i + 3]),
            Path::new(&args[i + 4]),
        );
        return;
    }
    let check = args.iter().any(|a| a == "--check");
    let update = args.iter().any(|a| a == "--update");
    // This package is `benches/`; the recordings go to the workspace's target directory.
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (suffix, isa) = level();
    let dir = here
        .join("..")
        .join("target")
        .join(format!("counts{suffix}"));
    std::fs::create_dir_all(&dir).unwrap();
    eprintln!("recording scenes from the shipped scenarios (ROCMPC, linear plant)");
    let recording = dir.join("scenes.json");
    std::fs::write(&recording, serde_json::to_string(&record()).unwrap()).unwrap();

    let mut md = String::new();
    writeln!(
        md,
        "# Instruction counts\n\nWritten by `cargo bench --bench counts`: valgrind's callgrind \
         counting the instructions of each planning call (`Planner::plan`, nothing around it) \
         over every step of every shipped scenario (the scenes ROCMPC saw in its own closed \
         loop on the linear plant; N = 20, capacity 8), {isa}, release profile. These do not \
         move with the machine's load; the times beside them are in `RESULTS.md` (a build for \
         the default target). Each x86-64 level has its own file and reference: `COUNTS.md` \
         for the baseline, `COUNTS-x86-64-v3.md` for x86-64-v3.\n"
    )
    .unwrap();
    writeln!(
        md,
        "| planner | calls | median | p99 | max | max iterations in a call |\n|---|---|---|---|---|---|"
    )
    .unwrap();
    let rustc = Command::new(std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into()))
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let mut reference = Reference {
        rustc,
        planners: BTreeMap::new(),
    };
    let mut slow_tables = String::new();
    // Every counted call of each planner, recorded and searched: the envelope of the bound.
    let mut counted: BTreeMap<&str, Vec<Call>> = BTreeMap::new();
    for planner in PLANNERS {
        eprintln!("counting {planner} under callgrind");
        let (calls, own) = count(planner, Mode::Plans, &recording, &dir);
        counted.insert(planner, calls.clone());
        let f = figures(&calls);
        let max_it = calls.iter().map(|c| c.iterations).max().unwrap_or(0);
        writeln!(
            md,
            "| {planner} | {} | {} | {} | {} | {max_it} |",
            f.calls, f.median, f.p99, f.max
        )
        .unwrap();
        let mut slow = calls.clone();
        slow.sort_by_key(|c| std::cmp::Reverse(c.instructions));
        writeln!(
            slow_tables,
            "\n## Costliest {planner} calls\n\n| instructions | scenario | step | iterations (largest QP) | QPs |\n|---|---|---|---|---|"
        )
        .unwrap();
        for c in slow.iter().take(6) {
            writeln!(
                slow_tables,
                "| {} | {} | {} | {} | {} |",
                c.instructions, c.scenario, c.step, c.iterations, c.qps
            )
            .unwrap();
        }
        // The slowest no-iteration calls on the clock (112 us once for f32 in an earlier
        // latency run) are explained by what they count: a call whose QPs take no
        // active-set change costs at most this many instructions, whatever the machine does.
        if let Some(c) = slow.iter().find(|c| c.iterations == 0) {
            writeln!(
                slow_tables,
                "\nCostliest {planner} call in which no QP took an active-set change: {} \
                 instructions ({} step {}, {} QPs), {:.2}x the median call. A call like it \
                 that takes tens of microseconds on the clock was preempted: its instruction \
                 count is fixed (subnormal operands would cost cycles, not instructions, and \
                 would slow every replay of the step, which the latency harness's \
                 fastest-of-replays figure shows they do not).",
                c.instructions,
                c.scenario,
                c.step,
                c.qps,
                c.instructions as f64 / f.median.max(1) as f64
            )
            .unwrap();
        }
        let all: u64 = own.values().sum();
        let mut by_share: Vec<(&String, &u64)> = own.iter().collect();
        by_share.sort_by_key(|(_, c)| std::cmp::Reverse(**c));
        writeln!(
            slow_tables,
            "\nWhere {planner}'s instructions go (each function's own, over all calls; inlined \
             code counts where it was inlined):\n\n| function | share | per call |\n|---|---|---|"
        )
        .unwrap();
        for (name, c) in by_share.iter().take(10) {
            writeln!(
                slow_tables,
                "| `{name}` | {:.1} % | {:.0} |",
                100.0 * **c as f64 / all as f64,
                **c as f64 / calls.len() as f64
            )
            .unwrap();
        }
        reference.planners.insert(planner.to_string(), f);
    }
    md.push_str(&slow_tables);
    let searched = searched_section(&mut md, &mut reference, &recording, &dir);
    for (planner, calls) in ["rocmpc-f64", "rocmpc-f32"].into_iter().zip(searched) {
        counted.entry(planner).or_default().extend(calls);
    }
    writeln!(
        md,
        "\n## One axis QP, solved cold\n\nThe in-house solver on each step's first box (both \
         axes, a fresh working set), counted per solve; the fit over all solves gives what an \
         active-set iteration costs.\n\n| scalar | QPs | median | max | fixed part | per iteration | most iterations |\n|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let paper = rocmpc_core::Settings::<f64>::paper();
    let cap = paper.solver.max_iterations;
    // The call's changes: its budget, or every QP at its cap if that is less.
    let changes = f64::from(paper.max_call_iterations.min(QPS_PER_CALL * cap));
    let mut bounds = String::new();
    for planner in ["rocmpc-f64", "rocmpc-f32"] {
        eprintln!("counting {planner} axis solves under callgrind");
        let (solves, _) = count(planner, Mode::Solves, &recording, &dir);
        let f = figures(&solves);
        let (a, b) = fit(&solves);
        let most = solves.iter().map(|c| c.iterations).max().unwrap_or(0);
        writeln!(
            md,
            "| {} | {} | {} | {} | {a:.0} | {b:.0} | {most} |",
            &planner[7..],
            f.calls,
            f.median,
            f.max
        )
        .unwrap();
        let calls = &counted[planner];
        let (per_change, rest) = envelope(
            &solves
                .iter()
                .map(|c| (c.iterations, c.instructions))
                .collect::<Vec<_>>(),
            &calls
                .iter()
                .map(|c| (c.changes, c.instructions))
                .collect::<Vec<_>>(),
        );
        let worst = calls.iter().map(|c| c.instructions).max().unwrap_or(0);
        writeln!(
            bounds,
            "- {planner}: a change costs at most {per_change:.0} instructions (of the fit's \
             {b:.0}); every counted call is within {rest:.0} + {per_change:.0} x its changes; \
             at the budget, {rest:.0} + {changes:.0} x {per_change:.0} = **{:.0}** \
             instructions per call, against the costliest call counted, {worst}.",
            rest + changes * per_change
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nThe bound of a call. A change's cost is the most any cold solve above took per \
         change beyond the costliest solve that took none (an iteration costs more with a \
         larger working set, so the fit's mean would not bound it); the rest is the largest \
         remainder of a counted call (recorded and searched, the non-solver work and the QPs' \
         fixed parts) after its changes at that cost; and a call takes at most its budget of \
         changes (`max_call_iterations`, {changes:.0} over all its QPs, where each of its up \
         to {QPS_PER_CALL} QPs at its cap of {cap} would allow {}). An envelope of what was counted, not \
         a proof: a call of more attempts than any counted one has more fixed work.\n\n{bounds}",
        QPS_PER_CALL * cap
    )
    .unwrap();
    // `--check` only compares: it leaves the committed figures alone.
    if !check {
        std::fs::write(here.join(format!("COUNTS{suffix}.md")), &md).unwrap();
        eprintln!("wrote benches/COUNTS{suffix}.md");
    }
    print!("{md}");

    let ref_path = here.join(format!("counts-reference{suffix}.json"));
    if update {
        std::fs::write(
            &ref_path,
            serde_json::to_string_pretty(&reference).unwrap() + "\n",
        )
        .unwrap();
        eprintln!("wrote {}", ref_path.display());
    }
    if check {
        let old: Reference =
            serde_json::from_str(&std::fs::read_to_string(&ref_path).unwrap()).unwrap();
        if old.rustc != reference.rustc {
            eprintln!(
                "note: the reference was written by {}, this run is {}",
                old.rustc, reference.rustc
            );
        }
        let mut failures = Vec::new();
        for (name, now) in &reference.planners {
            let Some(was) = old.planners.get(name) else {
                failures.push(format!("{name}: not in the reference"));
                continue;
            };
            for (what, a, b) in [
                ("median", was.median, now.median),
                ("max", was.max, now.max),
            ] {
                let growth = b as f64 / a as f64 - 1.0;
                eprintln!("{name} {what}: {a} -> {b} ({:+.1} %)", 100.0 * growth);
                if growth > TOLERANCE {
                    failures.push(format!(
                        "{name} {what}: {a} -> {b} instructions ({:+.1} %, tolerance {:.0} %)",
                        100.0 * growth,
                        100.0 * TOLERANCE
                    ));
                }
            }
        }
        if !failures.is_empty() {
            eprintln!("instruction counts grew:\n{}", failures.join("\n"));
            std::process::exit(1);
        }
        eprintln!(
            "instruction counts within {:.0} % of the reference",
            100.0 * TOLERANCE
        );
    }
}
