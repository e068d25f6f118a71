//! Worst-case latency of one planning step, side by side with the solvers a user would pick
//! instead. `cargo bench --bench latency [-- --quick] [-- --json FILE]`.
//!
//! Every step of every shipped scenario is replayed (the scenes ROCMPC saw in its own closed
//! loop on the linear plant) and each planning call is timed on its own, after a warm-up
//! replay. In the same run: ROCMPC in f64 and f32, enumerated MPC, and the identical ROCMPC QPs
//! solved by Clarabel. A counting global allocator checks that the in-house planning step
//! allocates nothing. The full mode writes `benches/RESULTS.md` and `benches/latency.svg`.
//!
//! Exit status: non-zero when an in-house step allocates, when Clarabel disagrees with the
//! in-house solver, or when f32 fails where f64 solved. Never on timing: the machine is shared.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // a harness that cannot run should stop

use plotters::prelude::*;
use rocmpc_core::planner::{Problems, QPS_PER_CALL};
use rocmpc_core::{
    nanoseconds, AxisState, Cast, EgoState, EnumeratedMpc, Obstacle, PlanStatus, Planner, Road,
    Rocmpc, Scene, Settings, Target,
};
use rocmpc_host::reference_solver::{self, DenseQp, Deviation, Persistent, NO_BOUND};
use rocmpc_host::scenario::{self, Family, Scenario, CAPACITY};
use rocmpc_host::sim;
use serde::Serialize;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

#[cfg(feature = "daqp")]
mod daqp;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

const N: usize = 20;

struct Recorded {
    sc: Scenario,
    target: Target<f64>,
    scenes: Vec<(f64, EgoState<f64>, Vec<Obstacle<f64>>)>,
}

/// One step's planner input, in scalar `T`.
type Input<T> = (u64, EgoState<T>, Vec<Obstacle<T>>, Road<T>, Target<T>);
/// Scaling row: horizon, obstacles, (ROCMPC p50, p99, MPC p50, p99).
type ScalingRow = (usize, usize, (f64, f64, f64, f64));

/// One timed sample.
#[derive(Clone, Debug)]
struct Sample {
    us: f64,
    family: Family,
    scenario: usize,
    step: usize,
    obstacles: usize,
    iterations: u16,
    qps: u16,
    /// Obstacles that constrain the plan (side not `Clear`).
    in_range: usize,
}

#[derive(Clone, Debug, Serialize)]
struct Stats {
    name: String,
    steps: usize,
    p50_us: f64,
    p99_us: f64,
    p999_us: f64,
    max_us: f64,
    allocations: Option<usize>,
    /// Median of this over median of ROCMPC f64, per family and overall.
    ratios: BTreeMap<String, f64>,
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    sim::nearest_rank(sorted, p).unwrap_or(f64::NAN)
}

fn sorted(xs: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = xs.collect();
    v.sort_by(f64::total_cmp);
    v
}

/// What one replay of all scenarios yields per step: time, iterations, QPs, verdict.
struct Replay {
    samples: Vec<Sample>,
    allocations: usize,
    statuses: Vec<bool>,
}

/// Replay every recorded scenario through a fresh planner made by `make`, timing each call.
/// `count` wraps every call in an allocation region instead of timing it.
fn replay<T, P, F>(
    rec: &[Recorded],
    mut make: F,
    convert: impl Fn(&Recorded, usize) -> Input<T>,
    count: bool,
) -> Replay
where
    T: rocmpc_core::Real,
    P: Planner<T, N, CAPACITY>,
    F: FnMut(&Scenario) -> P,
{
    let mut out = Replay {
        samples: Vec::new(),
        allocations: 0,
        statuses: Vec::new(),
    };
    for (si, r) in rec.iter().enumerate() {
        let mut planner = make(&r.sc);
        for step in 0..r.scenes.len() {
            let (time_ns, ego, obstacles, road, target) = convert(r, step);
            let scene = Scene {
                time_ns,
                ego,
                road,
                target,
                obstacles: &obstacles,
            };
            let (plan, us) = if count {
                let region = Region::new(GLOBAL);
                let plan = planner.plan(&scene);
                out.allocations += region.change().allocations;
                (plan, 0.0)
            } else {
                let t0 = Instant::now();
                let plan = planner.plan(&scene);
                (plan, t0.elapsed().as_secs_f64() * 1e6)
            };
            let plan = plan.expect("recorded scenes are valid");
            // A continued plan (the last solved one, still clear) is not a fallback.
            out.statuses
                .push(!matches!(plan.status, PlanStatus::Fallback(_)));
            out.samples.push(Sample {
                us,
                family: r.sc.family,
                scenario: si,
                step,
                obstacles: obstacles.len(),
                iterations: plan.stats.max_iterations,
                qps: plan.stats.qps,
                in_range: plan
                    .sides
                    .iter()
                    .filter(|(_, s)| *s != rocmpc_core::planner::Side::Clear)
                    .count(),
            });
        }
    }
    out
}

fn conv64(r: &Recorded, k: usize) -> Input<f64> {
    let (t, e, o) = &r.scenes[k];
    let road = sim::road_and_target(&r.sc, e.s.p).0;
    (nanoseconds(*t), *e, o.clone(), road, r.target)
}

fn conv32(r: &Recorded, k: usize) -> Input<f32> {
    let (t, e, o) = &r.scenes[k];
    (
        nanoseconds(*t),
        e.cast(),
        o.iter().map(Cast::cast).collect(),
        sim::road_and_target(&r.sc, e.s.p).0.cast(),
        r.target.cast(),
    )
}

fn timed<T, P, F>(
    name: &str,
    rec: &[Recorded],
    mut make: F,
    convert: impl Fn(&Recorded, usize) -> Input<T> + Copy,
    reps: usize,
) -> (Vec<Sample>, usize, Vec<bool>)
where
    T: rocmpc_core::Real,
    P: Planner<T, N, CAPACITY>,
    F: FnMut(&Scenario) -> P,
{
    // Warm-up replay (caches, branch predictors, page faults), then the allocation pass.
    let _ = replay(rec, &mut make, convert, false);
    let counted = replay(rec, &mut make, convert, true);
    let mut samples = Vec::new();
    for _ in 0..reps {
        samples.extend(replay(rec, &mut make, convert, false).samples);
    }
    eprintln!("  {name}: {} timed steps", samples.len());
    (samples, counted.allocations, counted.statuses)
}

fn stats(name: &str, s: &[Sample], allocations: Option<usize>, base: Option<&[Sample]>) -> Stats {
    let all = sorted(s.iter().map(|x| x.us));
    let mut ratios = BTreeMap::new();
    if let Some(base) = base {
        let fams: Vec<Family> = {
            let mut f: Vec<Family> = s.iter().map(|x| x.family).collect();
            f.sort();
            f.dedup();
            f
        };
        for f in fams {
            let a = sorted(s.iter().filter(|x| x.family == f).map(|x| x.us));
            let b = sorted(base.iter().filter(|x| x.family == f).map(|x| x.us));
            ratios.insert(format!("{f:?}").to_lowercase(), pct(&a, 0.5) / pct(&b, 0.5));
        }
        let b = sorted(base.iter().map(|x| x.us));
        ratios.insert("overall".into(), pct(&all, 0.5) / pct(&b, 0.5));
        // By the number of obstacles in range (constraining ROCMPC's plan on that step), on the
        // same steps for both: the replays visit the steps in the same order.
        if s.len() == base.len() {
            for k in [0usize, 1, 2, 3] {
                let idx: Vec<usize> = (0..base.len()).filter(|&i| base[i].in_range == k).collect();
                if idx.is_empty() {
                    continue;
                }
                let a = sorted(idx.iter().map(|&i| s[i].us));
                let b = sorted(idx.iter().map(|&i| base[i].us));
                ratios.insert(format!("{k} in range"), pct(&a, 0.5) / pct(&b, 0.5));
            }
        }
    }
    // Timings are whole nanoseconds and ratios are not meaningful past three digits: the JSON
    // carries what was measured, not binary-fraction noise (8.719999999999999).
    let ns = |us: f64| (us * 1e3).round() / 1e3;
    for r in ratios.values_mut() {
        *r = (*r * 1e3).round() / 1e3;
    }
    Stats {
        name: name.to_string(),
        steps: s.len(),
        p50_us: ns(pct(&all, 0.5)),
        p99_us: ns(pct(&all, 0.99)),
        p999_us: ns(pct(&all, 0.999)),
        max_us: ns(all.last().copied().unwrap_or(f64::NAN)),
        allocations,
        ratios,
    }
}

/// The samples of `base` at the steps `other` has (it may solve every `stride`-th step only).
fn roc64_every(roc64: &[Sample], osqp: &[Sample]) -> Vec<Sample> {
    osqp.iter()
        .filter_map(|o| {
            roc64
                .iter()
                .find(|r| r.scenario == o.scenario && r.step == o.step)
                .cloned()
        })
        .collect()
}

/// One replayed step handed to a pass over the ROCMPC QPs: the planner, the QPs it is about
/// to solve for this step, and where the step is.
struct QpStep<'a> {
    planner: &'a Rocmpc<f64, N, CAPACITY>,
    problems: &'a Problems<f64, N, CAPACITY>,
    recorded: &'a Recorded,
    scenario: usize,
    step: usize,
    obstacles: usize,
}

impl QpStep<'_> {
    /// A sample of `us` for this step's two axis QPs.
    fn sample(&self, us: f64) -> Sample {
        Sample {
            us,
            family: self.recorded.sc.family,
            scenario: self.scenario,
            step: self.step,
            obstacles: self.obstacles,
            iterations: 0,
            qps: 2,
            in_range: 0,
        }
    }
}

/// Replay every recorded step through ROCMPC f64, handing the QPs of every step (every
/// fourth in quick mode), taken before the step is planned, to `visit`: the other solvers
/// get exactly the problems ROCMPC solves in its own loop.
fn replay_qps(rec: &[Recorded], quick: bool, mut visit: impl FnMut(&QpStep<'_>)) {
    let stride = if quick { 4 } else { 1 };
    for (si, r) in rec.iter().enumerate() {
        let mut planner = Rocmpc::<f64, N, CAPACITY>::new(sim::settings(&r.sc)).unwrap();
        for step in 0..r.scenes.len() {
            let (time_ns, ego, obstacles, road, target) = conv64(r, step);
            let scene = Scene {
                time_ns,
                ego,
                road,
                target,
                obstacles: &obstacles,
            };
            if step % stride == 0 {
                let problems = planner.problems(&scene).unwrap();
                visit(&QpStep {
                    planner: &planner,
                    problems: &problems,
                    recorded: r,
                    scenario: si,
                    step,
                    obstacles: obstacles.len(),
                });
            }
            planner.plan(&scene).unwrap();
        }
    }
}

/// OSQP the way a user would run it: one problem per axis, set up once with the constant
/// Hessian and rows, then per step new linear term and bounds, warm-started.
#[cfg(feature = "osqp")]
fn osqp_pass(rec: &[Recorded], quick: bool) -> (Vec<Sample>, (f64, usize)) {
    use rocmpc_core::qp::{AxisQp, QpData};
    use rocmpc_core::solver::BLOCKS;
    const INF: f64 = 1e30;
    fn setup(axis: &AxisQp<f64, N>, qp: &QpData<f64, N>) -> osqp::Problem {
        let h = axis.hessian();
        let p = osqp::CscMatrix::from_row_iter_dense(
            N,
            N,
            (0..N).flat_map(|i| (0..N).map(move |j| h[(i, j)])),
        )
        .into_upper_tri();
        let rows: Vec<f64> = (0..BLOCKS)
            .flat_map(|b| (0..N).flat_map(move |i| axis.row(b, i)))
            .collect();
        let a = osqp::CscMatrix::from_row_iter_dense(BLOCKS * N, N, rows);
        let (l, u) = bounds(qp);
        let settings = osqp::Settings::default()
            .verbose(false)
            .eps_abs(1e-6)
            .eps_rel(1e-6)
            .polish(true)
            .warm_start(true);
        osqp::Problem::new(p, &qp.f, a, &l, &u, &settings).expect("osqp setup")
    }
    fn bounds(qp: &QpData<f64, N>) -> (Vec<f64>, Vec<f64>) {
        let c = |x: f64| x.clamp(-INF, INF);
        (
            (0..BLOCKS).flat_map(|b| qp.lo[b].map(c)).collect(),
            (0..BLOCKS).flat_map(|b| qp.hi[b].map(c)).collect(),
        )
    }
    let mut out = Vec::new();
    let (mut worst, mut verdicts) = (0.0f64, 0usize);
    // One OSQP problem per axis and scenario, set up at its first step, then updated.
    let mut problems: Option<(usize, [osqp::Problem; 2])> = None;
    replay_qps(rec, quick, |s| {
        let pr = s.problems;
        let (lon, lat) = s.planner.axes();
        if problems.as_ref().is_none_or(|(si, _)| *si != s.scenario) {
            problems = Some((s.scenario, [setup(lon, &pr.lon), setup(lat, &pr.lat)]));
        }
        let Some((_, probs)) = problems.as_mut() else {
            return;
        };
        let mut total = 0.0;
        for (k, (axis, data)) in [(lon, &pr.lon), (lat, &pr.lat)].into_iter().enumerate() {
            let (l, u) = bounds(data);
            let t0 = Instant::now();
            probs[k].update_lin_cost(&data.f);
            probs[k].update_bounds(&l, &u);
            let status = probs[k].solve();
            total += t0.elapsed().as_secs_f64() * 1e6;
            let ours = reference_solver::in_house(axis, data);
            match status {
                osqp::Status::Solved(sol) | osqp::Status::SolvedInaccurate(sol) => {
                    if ours.status == reference_solver::Verdict::Solved {
                        worst = worst.max(
                            (sol.obj_val() - ours.objective).abs() / ours.objective.abs().max(1.0),
                        );
                    } else {
                        verdicts += 1;
                    }
                }
                osqp::Status::PrimalInfeasible(_) | osqp::Status::PrimalInfeasibleInaccurate(_) => {
                    verdicts += usize::from(ours.status != reference_solver::Verdict::Infeasible);
                }
                _ => verdicts += 1,
            }
        }
        out.push(s.sample(total));
    });
    eprintln!("  osqp: {} steps", out.len());
    (out, (worst, verdicts))
}

/// What tinympc-rs did on the ROCMPC QPs.
#[derive(Debug, Default)]
struct TinyOutcome {
    /// Axis QPs it was given.
    qps: usize,
    /// QPs it stopped at the iteration cap instead of converging.
    max_iters: usize,
    /// QPs the in-house solver proved infeasible (TinyMPC has no infeasibility verdict).
    infeasible_skipped: usize,
    /// Worst cost excess over the in-house optimum, relative (our cost of its inputs).
    worst_cost: f64,
    /// Median of the same.
    median_cost: f64,
    /// Worst constraint violation of its inputs (rows scaled as the in-house check scales them).
    worst_violation: f64,
    /// Median of the same.
    median_violation: f64,
}

/// tinympc-rs (ADMM on the Riccati recursion, TinyMPC's formulation) on the ROCMPC axis QPs.
///
/// Each axis is written in TinyMPC's form by taking the acceleration into the state and its
/// change as the input: `x = [p, v, a]`, `u = Delta a`, so eq. 5's `r a^2` is a state cost,
/// `s Delta a^2` the input cost, eq. 7's rate rows an input box, and eq. 6's acceleration
/// bounds, the speed limits and the output box of eq. 8 a state box per knot. What it cannot
/// express: its terminal cost is the infinite-horizon LQR cost-to-go of the rho-augmented
/// cost, not eq. 5's last stage, so even converged it solves a neighbouring problem, the
/// further from ours the larger rho; and it has no infeasibility verdict, so QPs the in-house solver proves infeasible
/// are not given to it. The cost excess reported is our cost of its inputs against our
/// optimum, so it holds both the neighbouring problem and the iterations it did not finish.
fn tinympc_pass(rec: &[Recorded], quick: bool) -> (Vec<Sample>, TinyOutcome) {
    use nalgebra034::{SMatrix, SVector};
    use rocmpc_core::qp::AxisStep;
    use tinympc_rs::policy::FixedPolicy;
    use tinympc_rs::{Constraint, ProjectMulti, Solver, TerminationReason};
    const HX: usize = N + 1;
    type Tiny = Solver<f64, FixedPolicy<f64, 3, 1>, 3, 1, HX, N>;

    /// Box per knot (knot 0 is the fixed initial state).
    struct Knots {
        lo: [[f64; 3]; HX],
        hi: [[f64; 3]; HX],
    }
    impl ProjectMulti<f64, 3, HX> for Knots {
        fn project_multi(&self, points: &mut SMatrix<f64, 3, HX>) {
            for (k, mut c) in points.column_iter_mut().enumerate() {
                for i in 0..3 {
                    c[i] = c[i].max(self.lo[k][i]).min(self.hi[k][i]);
                }
            }
        }
    }
    struct Rate(f64);
    impl ProjectMulti<f64, 1, N> for Rate {
        fn project_multi(&self, points: &mut SMatrix<f64, 1, N>) {
            for x in points.iter_mut() {
                *x = x.clamp(-self.0, self.0);
            }
        }
    }
    fn solver(axis: &rocmpc_core::qp::AxisQp<f64, N>) -> Tiny {
        let ts = axis.ts;
        let w = &axis.weights;
        let a = SMatrix::<f64, 3, 3>::new(1.0, ts, 0.5 * ts * ts, 0.0, 1.0, ts, 0.0, 0.0, 1.0);
        let b = SMatrix::<f64, 3, 1>::new(0.5 * ts * ts, ts, 1.0);
        let q = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::new(w.q, w.q_v, w.r));
        let r = SMatrix::<f64, 1, 1>::new(w.s);
        let policy =
            FixedPolicy::new(1.0, 500, &a, &b, &q, &r, &SMatrix::zeros()).expect("tinympc policy");
        let mut s = Solver::new(a, b, policy);
        s.config.prim_tol = 1e-4;
        s.config.dual_tol = 1e-4;
        s.config.max_iter = 500;
        s
    }
    struct Axis {
        solver: Tiny,
        x_con: Constraint<f64, Knots, 3, HX>,
        u_con: Constraint<f64, Rate, 1, N>,
    }
    fn axis_of(qp: &rocmpc_core::qp::AxisQp<f64, N>) -> Axis {
        Axis {
            solver: solver(qp),
            x_con: Constraint::new(Knots {
                lo: [[f64::NEG_INFINITY; 3]; HX],
                hi: [[f64::INFINITY; 3]; HX],
            }),
            u_con: Constraint::new(Rate(qp.limits.jerk * qp.ts)),
        }
    }
    /// Solve one axis; its inputs (the accelerations of knots 1..=N) and whether it converged.
    fn solve(
        ax: &mut Axis,
        qp: &rocmpc_core::qp::AxisQp<f64, N>,
        st: &AxisStep<f64, N>,
    ) -> ([f64; N], bool) {
        let lim = &qp.limits;
        let k = ax.x_con.projector_mut();
        for i in 1..HX {
            k.lo[i] = [st.p_lo[i - 1], st.v_lo.max(lim.v_min), st.a_lo[i - 1]];
            k.hi[i] = [st.p_hi[i - 1], st.v_hi.min(lim.v_max), st.a_hi[i - 1]];
        }
        let mut x_ref = SMatrix::<f64, 3, HX>::zeros();
        for i in 1..HX {
            x_ref[(0, i)] = st.p_ref[i - 1];
            x_ref[(1, i)] = st.v_ref[i - 1];
        }
        let x0 = SVector::<f64, 3>::new(st.z0.p, st.z0.v, st.a_prev);
        let sol = ax
            .solver
            .initial_condition(x0)
            .x_reference(&x_ref)
            .x_constraints(core::slice::from_mut(&mut ax.x_con))
            .u_constraints(core::slice::from_mut(&mut ax.u_con))
            .solve();
        let mut u = [0.0; N];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = sol.x_prediction(i + 1)[2];
        }
        (u, sol.reason == TerminationReason::Converged)
    }

    let mut out = Vec::new();
    let mut o = TinyOutcome::default();
    let (mut costs, mut violations) = (Vec::new(), Vec::new());
    // One solver per axis and scenario, warm across its steps.
    let mut axes: Option<(usize, [Axis; 2])> = None;
    replay_qps(rec, quick, |s| {
        let pr = s.problems;
        let (lon, lat) = s.planner.axes();
        if axes.as_ref().is_none_or(|(si, _)| *si != s.scenario) {
            axes = Some((s.scenario, [axis_of(lon), axis_of(lat)]));
        }
        let Some((_, axes)) = axes.as_mut() else {
            return;
        };
        let mut total = 0.0;
        for (k, (qp, data, st)) in [(lon, &pr.lon, &pr.lon_step), (lat, &pr.lat, &pr.lat_step)]
            .into_iter()
            .enumerate()
        {
            let ours = reference_solver::in_house(qp, data);
            if ours.status != reference_solver::Verdict::Solved {
                o.infeasible_skipped += 1;
                continue;
            }
            let t0 = Instant::now();
            let (u, converged) = solve(&mut axes[k], qp, st);
            total += t0.elapsed().as_secs_f64() * 1e6;
            o.qps += 1;
            o.max_iters += usize::from(!converged);
            let optimum = ours.objective + data.c;
            let excess = (qp.cost(data, &u) - optimum) / optimum.abs().max(1.0);
            costs.push(excess);
            violations.push(qp.violation(data, &u));
        }
        out.push(s.sample(total));
    });
    let costs = sorted(costs.into_iter());
    let violations = sorted(violations.into_iter());
    o.worst_cost = costs.last().copied().unwrap_or(0.0);
    o.median_cost = pct(&costs, 0.5);
    o.worst_violation = violations.last().copied().unwrap_or(0.0);
    o.median_violation = pct(&violations, 0.5);
    eprintln!("  tinympc-rs: {} steps, {:?}", out.len(), o);
    (out, o)
}

/// A synthetic scene for the scaling study: `k` obstacles 40 m ahead and beyond, every 30 m,
/// alternating lanes, at 15 m/s; the host at 25 m/s.
fn scaling_scene(k: usize) -> Vec<Obstacle<f64>> {
    (0..k)
        .map(|i| Obstacle {
            id: i as u32,
            size: rocmpc_core::VehicleClass::Sedan.dimensions(),
            s: AxisState {
                p: 40.0 + 30.0 * i as f64,
                v: 15.0,
            },
            d: AxisState {
                p: if i % 2 == 0 { 1.5 } else { 4.5 },
                v: 0.0,
            },
        })
        .collect()
}

fn scaling_run<const H: usize, P: Planner<f64, H, 8>>(
    mut planner: P,
    k: usize,
    steps: usize,
) -> Vec<f64> {
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    };
    let target = Target {
        lane: 0,
        speed: 25.0,
    };
    let mut obs = scaling_scene(k);
    let mut ego = EgoState {
        s: AxisState { p: 0.0, v: 25.0 },
        d: AxisState { p: 1.5, v: 0.0 },
    };
    let ts = 0.25;
    let mut out = Vec::with_capacity(steps);
    for step in 0..steps {
        let scene = Scene {
            time_ns: nanoseconds(step as f64 * ts),
            ego,
            road,
            target,
            obstacles: &obs,
        };
        let t0 = Instant::now();
        let plan = planner.plan(&scene);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        let Ok(plan) = plan else { break };
        out.push(us);
        ego = ego.step(plan.control, ts);
        for o in &mut obs {
            o.s.p += o.s.v * ts;
        }
    }
    out
}

fn scaling_row<const H: usize>(k: usize, steps: usize, reps: usize) -> (f64, f64, f64, f64) {
    let mut roc = Vec::new();
    let mut mpc = Vec::new();
    for _ in 0..reps {
        roc.extend(scaling_run::<H, _>(
            Rocmpc::<f64, H, 8>::new(Settings::paper()).unwrap(),
            k,
            steps,
        ));
        mpc.extend(scaling_run::<H, _>(
            EnumeratedMpc::<f64, H, 8>::new(Settings::paper()).unwrap(),
            k,
            steps,
        ));
    }
    let (r, m) = (sorted(roc.into_iter()), sorted(mpc.into_iter()));
    (pct(&r, 0.5), pct(&r, 0.99), pct(&m, 0.5), pct(&m, 0.99))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let json = args
        .iter()
        .position(|a| a == "--json")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let reps = if quick { 1 } else { 5 };
    let started = Instant::now();
    let mut failures: Vec<String> = Vec::new();

    eprintln!("recording scenes from the shipped scenarios (ROCMPC, linear plant)");
    let shipped = scenario::shipped().expect("shipped scenarios");
    let rec: Vec<Recorded> = sim::closed_loop_scenes(
        shipped
            .into_iter()
            .map(|(_, sc)| sc)
            .filter(|sc| sc.horizon() == N)
            .collect(),
    )
    .expect("simulates")
    .into_iter()
    .map(|(sc, scenes)| {
        let (_, target) = sim::road_and_target(&sc, 0.0);
        Recorded { sc, target, scenes }
    })
    .collect();

    eprintln!("timing");
    let (roc64, alloc64, ok64) = timed(
        "rocmpc-f64",
        &rec,
        |sc| Rocmpc::<f64, N, CAPACITY>::new(sim::settings(sc)).unwrap(),
        conv64,
        reps,
    );
    let (roc32, alloc32, ok32) = timed(
        "rocmpc-f32",
        &rec,
        |sc| Rocmpc::<f32, N, CAPACITY>::new(sim::settings_f32(sc)).unwrap(),
        conv32,
        reps,
    );
    let (mpc64, allocm, _) = timed(
        "mpc-f64",
        &rec,
        |sc| EnumeratedMpc::<f64, N, CAPACITY>::new(sim::settings(sc)).unwrap(),
        conv64,
        reps,
    );
    for (name, a) in [
        ("rocmpc-f64", alloc64),
        ("rocmpc-f32", alloc32),
        ("mpc-f64", allocm),
    ] {
        if a > 0 {
            failures.push(format!("{name}: {a} allocations in the planning step"));
        }
    }
    let steps: Vec<(&str, usize)> = rec
        .iter()
        .flat_map(|r| (0..r.scenes.len()).map(move |k| (r.sc.name.as_str(), k)))
        .collect();
    let f32_fail: Vec<String> = ok64
        .iter()
        .zip(&ok32)
        .zip(&steps)
        .filter(|((a, b), _)| **a && !**b)
        .map(|(_, (name, k))| format!("{name} step {k}"))
        .collect();
    if !f32_fail.is_empty() {
        failures.push(format!(
            "rocmpc-f32 took the minimal-risk fallback on {} steps that f64 planned: {}",
            f32_fail.len(),
            f32_fail.join(", ")
        ));
    }

    // Clarabel on the identical ROCMPC QPs: the QPs of each step, taken before the step.
    eprintln!("  clarabel: solving the identical ROCMPC QPs");
    let mut clar = Vec::new();
    let mut clar_updated = Vec::new();
    let mut disagreements = 0usize;
    let (mut updated_disagree, mut rebuilt) = (0usize, 0usize);
    let mut inhouse_qp = Vec::new();
    // Clarabel as its users run it: one solver per axis, set up on the axis's first QP and
    // updated in place after (a QP with another Hessian or rows, as a new scenario's, sets
    // it up anew, untimed).
    let mut persistent: [Option<Persistent>; 2] = [None, None];
    replay_qps(&rec, quick, |s| {
        let pr = s.problems;
        let (lon, lat) = s.planner.axes();
        let mut total = 0.0;
        let mut updated_total = 0.0;
        let mut ours_total = 0.0;
        for (slot, (axis, data)) in persistent.iter_mut().zip([(lon, &pr.lon), (lat, &pr.lat)]) {
            let dense = DenseQp::from_axis(axis, data);
            let t0 = Instant::now();
            let theirs = reference_solver::clarabel(&dense);
            total += t0.elapsed().as_secs_f64() * 1e6;
            if !slot.as_ref().is_some_and(|p| p.fits(&dense)) {
                *slot = Persistent::new(&dense);
                rebuilt += 1;
            }
            if let Some(p) = slot {
                let t2 = Instant::now();
                let again = p.solve(&dense);
                updated_total += t2.elapsed().as_secs_f64() * 1e6;
                if again.status != theirs.status || !Deviation::of(&again, &theirs).ok() {
                    updated_disagree += 1;
                }
            }
            let t1 = Instant::now();
            let ours = reference_solver::in_house(axis, data);
            ours_total += t1.elapsed().as_secs_f64() * 1e6;
            if !Deviation::of(&ours, &theirs).ok() {
                disagreements += 1;
            }
        }
        clar.push(s.sample(total));
        clar_updated.push(s.sample(updated_total));
        inhouse_qp.push(s.sample(ours_total));
    });
    if disagreements > 0 {
        failures.push(format!(
            "clarabel disagrees with the in-house solver on {disagreements} QPs"
        ));
    }
    #[cfg(feature = "osqp")]
    let (osqp_samples, osqp_worst) = osqp_pass(&rec, quick);
    let (tiny_samples, tiny) = tinympc_pass(&rec, quick);
    #[cfg(feature = "daqp")]
    let daqp_note = {
        let d = daqp::pass(&rec, quick);
        let (best_median, best_worst) = d.daqp_best();
        format!("DAQP 0.11 (dense dual active-set, C, from the PyPI sdist; built with its own Python package's flags) on the same {} axis QPs, each QP's fastest of {} interleaved passes: set up once per axis and scenario with the constant Hessian and rows, then per QP the linear term and bounds updated in place (`daqp_update_ldp`) and solved from an empty working set. Median QP: in-house {:.3} us, DAQP {:.3} us, DAQP with its unconstrained-optimum test {:.3} us: DAQP's better over the in-house **{:.2}x**. Worst QP: in-house {:.2} us, DAQP {:.2} us, with the test {:.2} us: **{:.2}x**. QP by QP, DAQP (the faster of its two ways on that QP) was the faster on {} of the {} QPs; the in-house solver's smallest lead on one QP was {:.2}x. The in-house figure is `AxisQp::solve` cold with the planner's settings: the active-set solve and its check of the point against every row, no KKT residuals. Verdicts (of both of its ways) differ from ours on {} answers; where both solved, the largest difference of an input is {:.1e}.", d.qps, d.passes, d.ours.0, d.daqp.0, d.daqp_unconstrained.0, best_median / d.ours.0, d.ours.1, d.daqp.1, d.daqp_unconstrained.1, best_worst / d.ours.1, d.daqp_faster, d.qps, d.smallest_lead, d.verdicts_differ, d.worst_x_diff)
    };
    #[cfg(not(feature = "daqp"))]
    let daqp_note = "DAQP was not in this run: `DAQP_SRC=<csrc of the PyPI sdist daqp==0.11.0> cargo bench --bench latency --features daqp` adds it (`.ci/run` shows how).".to_string();

    let mut all = vec![
        stats("rocmpc-f64 (in-house)", &roc64, Some(alloc64), Some(&roc64)),
        stats("rocmpc-f32 (in-house)", &roc32, Some(alloc32), Some(&roc64)),
        stats(
            "enumerated-mpc-f64 (in-house)",
            &mpc64,
            Some(allocm),
            Some(&roc64),
        ),
    ];
    // Clarabel is compared on the same QPs against the in-house solver of the same QPs (cold
    // start, two axes), not against whole planning steps.
    let mut cs = stats(
        "clarabel on the ROCMPC QPs (setup + solve, both axes)",
        &clar,
        None,
        Some(&inhouse_qp),
    );
    cs.ratios.insert(
        "note: ratios against in-house cold solves of the same QPs".into(),
        1.0,
    );
    all.push(cs);
    let mut cu = stats(
        "clarabel on the ROCMPC QPs (set up once per axis, q and b updated per step, presolve off)",
        &clar_updated,
        None,
        Some(&inhouse_qp),
    );
    cu.ratios.insert(
        "note: ratios against in-house cold solves of the same QPs".into(),
        1.0,
    );
    let cr_updated = cu.ratios.get("overall").copied().unwrap_or(f64::NAN);
    all.push(cu);
    all.push(stats(
        "in-house cold solve of the same QPs (both axes)",
        &inhouse_qp,
        None,
        None,
    ));
    #[cfg(feature = "osqp")]
    let osqp_note = {
        let base = roc64_every(&roc64, &osqp_samples);
        let mut os = stats(
            "osqp on the ROCMPC QPs (set up once per axis, warm-started, eps 1e-6, polished)",
            &osqp_samples,
            None,
            Some(&base),
        );
        let ratio = os.ratios.get("overall").copied().unwrap_or(f64::NAN);
        os.ratios
            .insert("note: ratios against ROCMPC in-house steps".into(), 1.0);
        all.push(os);
        format!("OSQP (`osqp` 0.6, C library built with cmake) on the identical QPs, set up once per axis and updated per step: median {ratio:.1}x the whole ROCMPC in-house step on the same steps; worst objective deviation from the in-house solver {:.1e} relative, {} QPs with another verdict (OSQP is a first-order method; it is reported, not judged).", osqp_worst.0, osqp_worst.1)
    };
    let tiny_note = {
        let qp_base = roc64_every(&inhouse_qp, &tiny_samples);
        let step_base = roc64_every(&roc64, &tiny_samples);
        let mut ts = stats(
            "tinympc-rs on the ROCMPC QPs (ADMM, rho 1, warm-started, tol 1e-4, cap 500)",
            &tiny_samples,
            None,
            Some(&qp_base),
        );
        let qp_ratio = ts.ratios.get("overall").copied().unwrap_or(f64::NAN);
        let step_ratio = stats("", &tiny_samples, None, Some(&step_base))
            .ratios
            .get("overall")
            .copied()
            .unwrap_or(f64::NAN);
        ts.ratios.insert(
            "note: ratios against in-house cold solves of the same QPs".into(),
            1.0,
        );
        ts.ratios.insert("whole ROCMPC step".into(), step_ratio);
        all.push(ts);
        format!("`tinympc-rs` 0.2 (TinyMPC's ADMM on a cached Riccati recursion) on the same axis QPs, written in its form with the acceleration as a state and its change as the input (so eq. 7's rate rows are an input box and eq. 6, the speed limits and the output box a state box per knot): median {qp_ratio:.1}x the in-house cold solve of the same QPs and {step_ratio:.1}x the whole ROCMPC step. Where it cannot express the problem: its terminal cost is the infinite-horizon LQR cost-to-go (of the rho-augmented cost) rather than eq. 5's last stage, so even converged its optimum is another problem's, and it has no infeasibility verdict ({} QPs the in-house solver proved infeasible were not given to it). On {} QPs it stopped at its cap on {}; our cost of its inputs exceeds the optimum by {:.1e} relative (median; worst {:.1e}), and its inputs violate the rows by {:.1e} (median; worst {:.1e}, in the in-house check's scaled units). Reported, not judged: it is a first-order method on a neighbouring problem.", tiny.infeasible_skipped, tiny.qps, tiny.max_iters, tiny.median_cost, tiny.worst_cost, tiny.median_violation, tiny.worst_violation)
    };
    #[cfg(not(feature = "osqp"))]
    let osqp_note = "OSQP was not in this run: `cargo bench --bench latency --features osqp` adds it (needs cmake: `apt-get install cmake`).".to_string();

    // Iterations and the bound.
    let mut hist: BTreeMap<u16, usize> = BTreeMap::new();
    for s in &roc64 {
        *hist.entry(s.iterations).or_default() += 1;
    }
    let cap = Settings::<f64>::paper().solver.max_iterations;
    let max_qps = roc64.iter().map(|s| s.qps).max().unwrap_or(0);
    // The bound is built from each step's fastest of its timed replays: a preemption of the
    // process on this shared machine lands in one replay of a step, not in all of them, and
    // would otherwise enter the bound as if the code could take that long. The raw maximum is
    // reported beside it.
    let fastest_of = |samples: &[Sample]| {
        let mut fastest: BTreeMap<(usize, usize), Sample> = BTreeMap::new();
        for s in samples {
            let e = fastest
                .entry((s.scenario, s.step))
                .or_insert_with(|| s.clone());
            if s.us < e.us {
                e.us = s.us;
            }
        }
        fastest
    };
    let fastest = fastest_of(&roc64);
    // The same percentiles over distinct steps, each at the fastest of its replays: what the
    // code takes, with the preemptions of this shared machine removed.
    let per_step: Vec<(&str, Vec<f64>)> = [
        ("rocmpc-f64 (in-house)", &roc64),
        ("rocmpc-f32 (in-house)", &roc32),
        ("enumerated-mpc-f64 (in-house)", &mpc64),
    ]
    .into_iter()
    .map(|(name, samples)| (name, sorted(fastest_of(samples).values().map(|s| s.us))))
    .collect();
    // Worst cost per iteration: steps with the most iterations, time over iterations.
    let per_iter = fastest
        .values()
        .filter(|s| s.iterations >= 4)
        .map(|s| s.us / f64::from(s.iterations))
        .fold(0.0, f64::max);
    let zero_iter_max = fastest
        .values()
        .filter(|s| s.iterations == 0)
        .map(|s| s.us)
        .fold(0.0, f64::max);
    let fastest_max = fastest.values().map(|s| s.us).fold(0.0, f64::max);
    // The slowest f32 call without an iteration on the clock against the fastest replay of
    // the same step: a large gap is a preemption of that one replay, not the code (whose
    // instructions `benches/counts.rs` counts).
    let zero_f32 = {
        let fastest32 = fastest_of(&roc32);
        roc32
            .iter()
            .filter(|s| s.iterations == 0)
            .max_by(|a, b| a.us.total_cmp(&b.us))
            .map(|s| {
                let best = fastest32.get(&(s.scenario, s.step)).map_or(s.us, |f| f.us);
                (s.us, best, rec[s.scenario].sc.name.clone(), s.step)
            })
    };
    // A call takes at most its budget of active-set changes over all its QPs, or every QP
    // at its cap if that is less.
    let budget = Settings::<f64>::paper().max_call_iterations;
    let changes = budget.min(QPS_PER_CALL * cap);
    let bound = zero_iter_max + f64::from(changes) * per_iter;

    // Scaling.
    eprintln!("scaling");
    let (steps, sreps) = if quick { (12, 1) } else { (60, 3) };
    let mut scaling = Vec::new();
    let ks: Vec<usize> = if quick {
        vec![0, 1, 3, 8]
    } else {
        (0..=8).collect()
    };
    for &k in &ks {
        scaling.push((10usize, k, scaling_row::<10>(k, steps, sreps)));
        scaling.push((20, k, scaling_row::<20>(k, steps, sreps)));
        scaling.push((30, k, scaling_row::<30>(k, steps, sreps)));
        scaling.push((50, k, scaling_row::<50>(k, steps, sreps)));
    }

    // Report.
    let mut md = String::new();
    let cmd = if quick {
        "cargo bench --bench latency -- --quick"
    } else {
        "cargo bench --bench latency"
    };
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    let date = std::process::Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%d %H:%M UTC")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    writeln!(md, "# Latency results\n\nWritten by `{cmd}` on {date}; {cpu}, {} cores; release profile (fat LTO). Each planning call timed on its own after a warm-up replay, {reps} timed replay(s) of every step of every shipped scenario (N = {N}, capacity {CAPACITY}). The machine is shared: compare ratios within this run.\n", std::thread::available_parallelism().map_or(0, |n| n.get())).unwrap();
    writeln!(md, "| planner / solver | steps | p50 [us] | p99 [us] | p99.9 [us] | max [us] | allocations in the step |\n|---|---|---|---|---|---|---|").unwrap();
    for s in &all {
        writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
            s.name,
            s.steps,
            s.p50_us,
            s.p99_us,
            s.p999_us,
            s.max_us,
            s.allocations.map_or("-".into(), |a| a.to_string())
        )
        .unwrap();
    }
    writeln!(md, "\nThe same, per distinct step at the fastest of its {reps} replays (a preemption lands in one replay, not in all; this is what the code takes on this machine):\n\n| planner | steps | p50 [us] | p99 [us] | p99.9 [us] | max [us] |\n|---|---|---|---|---|---|").unwrap();
    for (name, xs) in &per_step {
        writeln!(
            md,
            "| {name} | {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            xs.len(),
            pct(xs, 0.5),
            pct(xs, 0.99),
            pct(xs, 0.999),
            xs.last().copied().unwrap_or(f64::NAN)
        )
        .unwrap();
    }
    writeln!(md, "\n## Ratios of medians against ROCMPC in-house f64\n").unwrap();
    let keys: Vec<String> = all[0].ratios.keys().cloned().collect();
    writeln!(
        md,
        "| planner | {} |\n|---|{}",
        keys.join(" | "),
        "---|".repeat(keys.len())
    )
    .unwrap();
    for s in all.iter().take(3) {
        writeln!(
            md,
            "| {} | {} |",
            s.name,
            keys.iter()
                .map(|k| s.ratios.get(k).map_or("-".into(), |v| format!("{v:.2}")))
                .collect::<Vec<_>>()
                .join(" | ")
        )
        .unwrap();
    }
    let cr = all[3].ratios.get("overall").copied().unwrap_or(f64::NAN);
    writeln!(md, "\nClarabel on the identical QPs against the in-house solver's cold solve of the same QPs (both axes), median ratio: **{:.1}x**, the faster of the two ways of running it: set up and solved per QP {cr:.1}x; set up once per axis with the linear term and bounds updated in place (`update_q`, `update_b`; presolve off, absent bounds as +-{NO_BOUND:.0e}) {cr_updated:.1}x, {rebuilt} set-ups (untimed), {updated_disagree} QPs where the updated solver's answer differs from the per-QP one.\n\n{osqp_note}\n\n{daqp_note}\n\n{tiny_note}\n", cr.min(cr_updated)).unwrap();
    if let Some((raw, best, name, step)) = &zero_f32 {
        writeln!(md, "Slowest ROCMPC f32 call with no active-set iteration: {raw:.2} us ({name} step {step}); the fastest replay of the same step took {best:.2} us ({:.1}x less). The step's instructions do not change from replay to replay (`benches/counts.rs`), so the slow replay was the machine, not the code.\n", raw / best.max(1e-9)).unwrap();
    }
    writeln!(md, "## Iterations per step (ROCMPC f64, largest of the step's QPs)\n\n| iterations | steps |\n|---|---|").unwrap();
    for (it, n) in &hist {
        writeln!(md, "| {it} | {n} |").unwrap();
    }
    writeln!(md, "\nIteration cap per QP: {cap}. Largest per-step iteration count observed: {}. For the bound, each step's time is the fastest of its {reps} timed replays (a preemption lands in one replay, not all). Worst cost per iteration (step time over iterations, steps with >= 4): {per_iter:.3} us; slowest step with no iteration: {zero_iter_max:.2} us; at most {max_qps} QPs in a step seen, of {QPS_PER_CALL} a call can solve; at most {changes} active-set changes in a call (`max_call_iterations`, its budget over all its QPs). Bound: {zero_iter_max:.2} + {changes} x {per_iter:.3} = **{bound:.0} us** per step, against the slowest step {fastest_max:.2} us (fastest of its replays) and the raw maximum of all timed calls {:.2} us.\n", hist.keys().max().copied().unwrap_or(0), all[0].max_us).unwrap();
    for (title, samples) in [
        ("ROCMPC f64", &roc64),
        ("ROCMPC f32", &roc32),
        ("enumerated MPC f64", &mpc64),
    ] {
        // Distinct steps, each at the fastest of its replays: which inputs are slow (the
        // slowest replays are preemptions of whatever step was running).
        let mut slow: Vec<Sample> = fastest_of(samples).into_values().collect();
        slow.sort_by(|a, b| b.us.total_cmp(&a.us));
        writeln!(md, "## Slowest {title} steps (distinct steps, fastest of their replays)\n\n| us | scenario | step | obstacles | iterations | QPs |\n|---|---|---|---|---|---|").unwrap();
        for s in slow.iter().take(6) {
            writeln!(
                md,
                "| {:.2} | {} | {} | {} | {} | {} |",
                s.us, rec[s.scenario].sc.name, s.step, s.obstacles, s.iterations, s.qps
            )
            .unwrap();
        }
        writeln!(md).unwrap();
    }
    writeln!(md, "## Scaling (synthetic: obstacles every 30 m from 40 m ahead, alternating lanes, 15 m/s; host 25 m/s)\n\n| N | obstacles | ROCMPC p50 [us] | ROCMPC p99 [us] | MPC p50 [us] | MPC p99 [us] | MPC / ROCMPC (p50) |\n|---|---|---|---|---|---|---|").unwrap();
    for (n, k, (rp50, rp99, mp50, mp99)) in &scaling {
        writeln!(
            md,
            "| {n} | {k} | {rp50:.2} | {rp99:.2} | {mp50:.2} | {mp99:.2} | {:.2} |",
            mp50 / rp50
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nTotal harness time: {:.0} s.",
        started.elapsed().as_secs_f64()
    )
    .unwrap();
    println!("{md}");

    if !quick {
        std::fs::write(concat!(env!("CARGO_MANIFEST_DIR"), "/RESULTS.md"), &md)
            .expect("write RESULTS.md");
        plot_scaling(
            concat!(env!("CARGO_MANIFEST_DIR"), "/latency.svg"),
            &scaling,
        );
    }
    if let Some(path) = json {
        #[derive(Serialize)]
        struct Out<'a> {
            results: &'a [Stats],
            iteration_cap: u16,
            bound_us: f64,
            failures: &'a [String],
        }
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&Out {
                results: &all,
                iteration_cap: cap,
                bound_us: bound,
                failures: &failures,
            })
            .unwrap(),
        )
        .expect("write json");
    }
    if failures.is_empty() {
        println!("latency: PASS (no allocation in the in-house step, solvers agree, f32 plans where f64 does)");
    } else {
        for f in &failures {
            println!("latency: FAIL: {f}");
        }
        std::process::exit(1);
    }
}

fn plot_scaling(path: &str, rows: &[ScalingRow]) {
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let ymax = rows.iter().map(|r| r.2 .2).fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "planning step p50 vs obstacles, per horizon N",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0f64..8f64, (1f64..ymax).log_scale())
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("obstacles")
        .y_desc("p50 [us]")
        .draw()
        .unwrap();
    let colours = [
        RGBColor(0, 90, 181),
        RGBColor(220, 50, 32),
        RGBColor(0, 150, 70),
        RGBColor(120, 60, 160),
    ];
    for (i, n) in [10usize, 20, 30, 50].iter().enumerate() {
        let c = colours[i];
        let roc: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.0 == *n)
            .map(|r| (r.1 as f64, r.2 .0))
            .collect();
        let mpc: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.0 == *n)
            .map(|r| (r.1 as f64, r.2 .2))
            .collect();
        chart
            .draw_series(LineSeries::new(roc, c.stroke_width(2)))
            .unwrap()
            .label(format!("ROCMPC N={n}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(mpc, c.mix(0.5).stroke_width(1)))
            .unwrap()
            .label(format!("MPC N={n}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.5).stroke_width(1))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .unwrap();
    root.present().unwrap();
}
