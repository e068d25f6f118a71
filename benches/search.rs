//! The costliest planning calls a search can find: `cargo bench --bench search`.
//!
//! The shipped scenarios' recorded steps (ROCMPC's own closed loop on the linear plant, as in
//! `benches/latency.rs`) are the starting points. Each step is replayed with the planner in
//! the state the closed loop left it in (memory, warm start), and its active-set changes are
//! counted. The `SEEDS` costliest steps are then searched: `ROUNDS` random perturbations of
//! the host's and the obstacles' states within a few decimetres and a few m/s, each kept when
//! the call it gives costs more active-set changes than the best so far (hill climbing; the
//! count is deterministic, so the search is too). A perturbed scene the planner refuses as
//! invalid is skipped.
//!
//! Writes `benches/SEARCH.md` (the worst calls found against the iteration cap, with their
//! times) and `benches/search-worst.json` (the scenes, for replay). ROCMPC f64, N = 20.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // a harness that cannot run should stop

use rocmpc_core::planner::QPS_PER_CALL;
use rocmpc_core::qp::AxisQp;
use rocmpc_core::solver::{SolveStatus, WorkingSet};
use rocmpc_core::{Obstacle, Plan, PlanStatus, Planner, Rocmpc, Scene};
use rocmpc_host::crosscheck::Rng;
use rocmpc_host::scenario::CAPACITY;
use rocmpc_host::sim;
use rocmpc_host::traffic::obstacle_record;
use searched_scene::SearchedScene;
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

mod searched_scene;

const N: usize = 20;
/// Recorded steps the search starts from (the costliest).
const SEEDS: usize = 24;
/// Perturbations tried per seed.
const ROUNDS: usize = 400;
/// Timed calls per found scene; the fastest is reported (a preemption lands in one).
const TIMED: usize = 15;

type Ego = rocmpc_core::EgoState<f64>;

/// One searched call: where it started, and the scene that cost most.
struct Found {
    scenario: String,
    step: usize,
    planner: Rocmpc<f64, N, CAPACITY>,
    scene_at: (f64, Ego, Vec<Obstacle<f64>>),
    recorded: Cost,
    worst: Cost,
}

/// What one call cost: active-set changes summed over its QPs, the largest of one QP, QPs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Default)]
struct Cost {
    iterations: u16,
    max_iterations: u16,
    qps: u16,
}

/// The scene of a recorded (or perturbed) step of `sc`.
fn scene_of<'a>(
    sc: &rocmpc_host::scenario::Scenario,
    (t, ego, obs): &'a (f64, Ego, Vec<Obstacle<f64>>),
) -> Scene<'a, f64> {
    let (road, target) = sim::road_and_target(sc, ego.s.p);
    Scene {
        time_ns: rocmpc_core::nanoseconds(*t),
        ego: *ego,
        road,
        target,
        obstacles: obs,
    }
}

fn plan_of(
    p: &Rocmpc<f64, N, CAPACITY>,
    sc: &rocmpc_host::scenario::Scenario,
    seen: &(f64, Ego, Vec<Obstacle<f64>>),
) -> Option<Plan<f64, N, CAPACITY>> {
    p.clone().plan(&scene_of(sc, seen)).ok()
}

fn cost(plan: &Plan<f64, N, CAPACITY>) -> Cost {
    Cost {
        iterations: plan.stats.iterations,
        max_iterations: plan.stats.max_iterations,
        qps: plan.stats.qps,
    }
}

/// Rows active at the optima of the two QPs a call solves first ([`Rocmpc::problems`]), each
/// solved from an empty working set, when both solve: `(lateral, longitudinal)`. A dual
/// active-set solve from an empty set adds every one of them at least once, so a call that
/// plans with these two QPs cannot take fewer changes cold. `None` for a call of more than
/// two QPs, whose first QPs are not the ones it planned with, for one whose box is not the
/// first QPs' box, and where a cold solve does not solve.
fn active_at_optima(
    p: &Rocmpc<f64, N, CAPACITY>,
    sc: &rocmpc_host::scenario::Scenario,
    seen: &(f64, Ego, Vec<Obstacle<f64>>),
    plan: &Plan<f64, N, CAPACITY>,
) -> Option<(u8, u8)> {
    if plan.stats.qps != 2 || plan.status != PlanStatus::Solved {
        return None;
    }
    let problems = p.problems(&scene_of(sc, seen)).ok()?;
    // A first box can be refused before its QPs (the O(N) tests of `Engine::solve`), and
    // the call then plans both axes in the retry's box: its QPs are not the first ones.
    // The plan's box is in the road frame, the QPs' in the host's (`s` from the host).
    let mut own = problems.output_box;
    for (lo, hi) in own.s_lo.iter_mut().zip(&mut own.s_hi) {
        *lo += seen.1.s.p;
        *hi += seen.1.s.p;
    }
    if own != plan.output_box {
        return None;
    }
    let (lon, lat) = p.axes();
    let settings = &p.settings().solver;
    let cold = |axis: &AxisQp<f64, N>, qp| {
        let sol = axis.solve(qp, &mut WorkingSet::default(), settings);
        (sol.status == SolveStatus::Solved).then_some(sol.active)
    };
    Some((cold(lat, &problems.lat)?, cold(lon, &problems.lon)?))
}

fn perturb(
    rng: &mut Rng,
    (t, ego, obs): &(f64, Ego, Vec<Obstacle<f64>>),
) -> (f64, Ego, Vec<Obstacle<f64>>) {
    let mut e = *ego;
    e.d.p = rng.around(e.d.p, 0.3);
    e.d.v = rng.around(e.d.v, 0.3);
    e.s.v = rng.around(e.s.v, 1.0).max(0.0);
    let obs = obs
        .iter()
        .map(|o| {
            let mut o = *o;
            o.s.p = rng.around(o.s.p, 2.0);
            o.s.v = rng.around(o.s.v, 1.0);
            o.d.p = rng.around(o.d.p, 0.3);
            o.d.v = rng.around(o.d.v, 0.2);
            o
        })
        .collect();
    (*t, e, obs)
}

fn main() {
    let started = Instant::now();
    let runs = sim::shipped_closed_loops(N).expect("simulates");
    // Every recorded step, costed with the planner in its closed-loop state.
    let mut seeds: Vec<(usize, Found)> = Vec::new();
    for (i, (sc, scenes)) in runs.iter().enumerate() {
        let mut p: Rocmpc<f64, N, CAPACITY> = Rocmpc::new(sim::settings(sc)).expect("settings");
        for (k, seen) in scenes.iter().enumerate() {
            let before = p.clone();
            let c = cost(
                &p.plan(&scene_of(sc, seen))
                    .expect("recorded scenes are valid"),
            );
            seeds.push((
                i,
                Found {
                    scenario: sc.name.clone(),
                    step: k,
                    planner: before,
                    scene_at: seen.clone(),
                    recorded: c,
                    worst: c,
                },
            ));
        }
    }
    let steps = seeds.len();
    seeds.sort_by_key(|s| std::cmp::Reverse(s.1.recorded));
    seeds.truncate(SEEDS);
    // A fixed seed: the same search on every machine.
    let mut rng = Rng::from_state(0x9E37_79B9_7F4A_7C15);
    let mut tried = 0usize;
    let mut refused = 0usize;
    for (i, f) in seeds.iter_mut() {
        let sc = &runs[*i].0;
        for _ in 0..ROUNDS {
            let candidate = perturb(&mut rng, &f.scene_at);
            tried += 1;
            match plan_of(&f.planner, sc, &candidate) {
                Some(plan) if cost(&plan) > f.worst => {
                    f.worst = cost(&plan);
                    f.scene_at = candidate;
                }
                Some(_) => {}
                None => refused += 1,
            }
        }
    }
    seeds.sort_by_key(|s| std::cmp::Reverse(s.1.worst));
    let cap = rocmpc_core::solver::SolverSettings::<f64>::default().max_iterations;
    let budget = rocmpc_core::Settings::<f64>::paper().max_call_iterations;

    let mut md = String::new();
    writeln!(
        md,
        "# The costliest planning calls found\n\nWritten by `cargo bench --bench search`: ROCMPC f64 (N = {N}, capacity {CAPACITY}). The {steps} recorded steps of the shipped scenarios (ROCMPC's closed loop on the linear plant), each replayed with the planner in the state its closed loop left it in; the {SEEDS} costliest by active-set changes were searched, {ROUNDS} random perturbations each (host: d +-0.3 m, v_d +-0.3 m/s, v_s +-1 m/s; each obstacle: s +-2 m, v_s +-1 m/s, d +-0.3 m, v_d +-0.2 m/s), keeping a scene when its call cost more changes (hill climbing, fixed seed). {tried} scenes tried, {refused} refused as invalid. Times: the fastest of {TIMED} calls on this machine (shared: compare within the run).\n"
    )
    .unwrap();
    writeln!(
        md,
        "| scenario | step | recorded changes (largest QP) / QPs | found changes (largest QP) / QPs | rows active at the optima (lateral + longitudinal) | status | fastest call [us] |\n|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let mut saved = Vec::new();
    // (rows active at the optima, changes found) of each call planned with its first QPs.
    let mut optima: Vec<(u8, u16)> = Vec::new();
    for (i, f) in &seeds {
        let sc = &runs[*i].0;
        let plan = plan_of(&f.planner, sc, &f.scene_at).expect("kept scenes are valid");
        let mut fastest = f64::INFINITY;
        for _ in 0..TIMED {
            let mut p = f.planner.clone();
            let scene = scene_of(sc, &f.scene_at);
            let t0 = Instant::now();
            black_box(p.plan(black_box(&scene))).ok();
            fastest = fastest.min(t0.elapsed().as_secs_f64() * 1e6);
        }
        let active = active_at_optima(&f.planner, sc, &f.scene_at, &plan);
        if let Some((lat, lon)) = active {
            optima.push((lat + lon, f.worst.iterations));
        }
        let active = active.map_or("-".to_string(), |(lat, lon)| format!("{lat} + {lon}"));
        let status = match plan.status {
            PlanStatus::Solved => "solved".to_string(),
            other => format!("{other:?}"),
        };
        writeln!(
            md,
            "| {} | {} | {} ({}) / {} | {} ({}) / {} | {active} | {status} | {fastest:.2} |",
            f.scenario,
            f.step,
            f.recorded.iterations,
            f.recorded.max_iterations,
            f.recorded.qps,
            f.worst.iterations,
            f.worst.max_iterations,
            f.worst.qps
        )
        .unwrap();
        let (t, e, obs) = &f.scene_at;
        saved.push(SearchedScene {
            scenario: f.scenario.clone(),
            step: f.step,
            time_s: *t,
            ego: [e.s.p, e.s.v, e.d.p, e.d.v],
            obstacles: obs.iter().map(obstacle_record).collect(),
            iterations: f.worst.iterations,
            qps: f.worst.qps,
        });
    }
    optima.sort();
    if let (Some(least), Some(most)) = (optima.first(), optima.last()) {
        write!(
            md,
            "\nRows active at the optima: of the {} found calls that planned with the two QPs they solved first, {} to {} (median {}). Each of them enters a solve from an empty working set at least once, whatever the rule that picks the entering row, so a cold call in such a scene takes at least that many changes; warm from the set the closed loop left, these calls took {} to {}.\n",
            optima.len(),
            least.0,
            most.0,
            optima[optima.len() / 2].0,
            optima.iter().map(|o| o.1).min().unwrap_or_default(),
            optima.iter().map(|o| o.1).max().unwrap_or_default(),
        )
        .unwrap();
    }
    let worst = seeds.first().map(|s| s.1.worst).unwrap_or_default();
    let most_in_one_qp = seeds
        .iter()
        .map(|s| s.1.worst.max_iterations)
        .max()
        .unwrap_or_default();
    writeln!(
        md,
        "\nMost changes in one QP found: {} of the cap of {cap} per QP; most in one call: {} over {} QPs, of the budget of {budget} per call (`max_call_iterations`; at most {QPS_PER_CALL} QPs per call: the plan, the retry with whole margins and the braking second chance, each a lateral QP and one or two longitudinal ones). The scenes are in `benches/search-worst.json`, planner state aside (each was searched from the state its closed loop left), so a replay on a fresh planner is a cold start.\n\nSearch time: {:.0} s.",
        most_in_one_qp,
        worst.iterations,
        worst.qps,
        started.elapsed().as_secs_f64()
    )
    .unwrap();
    // This package is `benches/`.
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    std::fs::write(dir.join("SEARCH.md"), &md).expect("writes SEARCH.md");
    std::fs::write(
        dir.join("search-worst.json"),
        serde_json::to_string_pretty(&saved).unwrap(),
    )
    .expect("writes search-worst.json");
    print!("{md}");
}
