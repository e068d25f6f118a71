//! Robustness of the planning core: every input answered with a plan or a typed error, no
//! panic, no NaN reaching the actuator, solved plans within their limits; degenerate traffic
//! with a defined outcome each; randomized closed-loop traffic.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use proptest::prelude::*;
use rocmpc_core::input::{validate, InputError};
use rocmpc_core::output_box::{queue_limit, LANE_KEEPING};
use rocmpc_core::planner::{Decision, FallbackReason, Side};
use rocmpc_core::{
    nanoseconds, AxisState, CurvatureProfile, Dimensions, EgoState, EnumeratedMpc, Obstacle, Plan,
    PlanStatus, Planner, Road, Rocmpc, Scene, Settings, Target, VehicleClass,
};
use rocmpc_host::crosscheck::Rng;
use rocmpc_host::traffic;

const N: usize = 20;
const M: usize = 8;
/// Plans the arbitrary-input test must have checked (both planners, every cycle), and a
/// third as many solved: 40 runs of its 300 random cases gave 76 to 152 plans, 28 to 71 solved.
const MIN_PLANNED: usize = 30;

fn road(lanes: u8) -> Road<f64> {
    Road {
        lanes,
        lane_width: 3.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    }
}

fn ego(s: f64, v: f64, d: f64) -> EgoState<f64> {
    EgoState {
        s: AxisState { p: s, v },
        d: AxisState { p: d, v: 0.0 },
    }
}

fn car(id: u32, s: f64, v: f64, d: f64) -> Obstacle<f64> {
    Obstacle {
        id,
        size: VehicleClass::PassengerCar.dimensions(),
        s: AxisState { p: s, v },
        d: AxisState { p: d, v: 0.0 },
    }
}

/// Where the planner predicts obstacle `j` at `t` s, as `core/src/output_box.rs` states its
/// guarantee: constant velocity along the road, up to the vehicles queued ahead of it in its
/// lane ([`queue_limit`]); a lateral speed under [`LANE_KEEPING`] kept in place, a larger one
/// ending at the next lane centre.
fn predicted(
    obstacles: &[Obstacle<f64>],
    j: usize,
    road: &Road<f64>,
    k: usize,
    ts: f64,
) -> (f64, f64) {
    let o = obstacles[j];
    let t = (k + 1) as f64 * ts;
    let queue: [f64; N] = queue_limit(obstacles, j, ts);
    let s = (o.s.p + o.s.v * t).min(queue[k]);
    let w = road.lane_width;
    let top = f64::from(road.lanes.max(1) - 1);
    let centre = |lane: f64| (lane.clamp(0.0, top) + 0.5) * w;
    let rel = o.d.p / w - 0.5;
    let d = if o.d.v.abs() < LANE_KEEPING {
        o.d.p
    } else if o.d.v > 0.0 {
        (o.d.p + o.d.v * t).min(centre(rel.floor() + 1.0).max(o.d.p))
    } else {
        (o.d.p + o.d.v * t).max(centre(rel.ceil() - 1.0).min(o.d.p))
    };
    (s, d)
}

/// A solved plan keeps the host's footprint off every obstacle's at every horizon step, for
/// obstacles that move as predicted ([`predicted`]): the output box is built to guarantee it
/// (eq. 8, "What is guaranteed, exactly" in `core/src/output_box.rs`), so an overlap is a
/// planned collision. Followers constrain nothing (they answer for the gap, as in RSS).
fn assert_clear(plan: &Plan<f64, N, M>, settings: &Settings<f64>, scene: &Scene<'_, f64>) {
    let host = settings.host;
    for (j, o) in scene.obstacles.iter().enumerate() {
        if plan
            .sides
            .get(j)
            .is_some_and(|(_, side)| *side == Side::Followed)
        {
            continue;
        }
        for (k, z) in plan.states.iter().enumerate() {
            let (s, d) = predicted(scene.obstacles, j, &scene.road, k, settings.ts);
            let ds = (s - z.s.p).abs() - 0.5 * (host.length + o.size.length);
            let dd = (d - z.d.p).abs() - 0.5 * (host.width + o.size.width);
            assert!(
                ds > -1e-6 || dd > -1e-6,
                "step {k}: footprints overlap {ds:.3} m along and {dd:.3} m across obstacle {}: {:?} {:?}",
                o.id,
                plan.sides,
                scene
            );
        }
    }
}

/// The invariants of every answer: finite everywhere; when solved, inputs within their limits
/// and the host's centre on the road.
fn check_plan(plan: &Plan<f64, N, M>, settings: &Settings<f64>, road: &Road<f64>, speed: f64) {
    for (k, (z, u)) in plan.states.iter().zip(&plan.inputs).enumerate() {
        for x in [z.s.p, z.s.v, z.d.p, z.d.v, u.a_s, u.a_d] {
            assert!(x.is_finite(), "non-finite value at step {k}: {plan:?}");
        }
        if matches!(plan.status, PlanStatus::Solved | PlanStatus::Continued(_)) {
            let lon = &settings.longitudinal_limits;
            // Each step's bounds are those at the curvature the host meets there (on the
            // profile: between the extremes of its points and the host's own) and at a speed
            // no higher than the present one (README): within the hull of those. The
            // bounds move monotonically with v^2 curvature on either side of zero, so the
            // hull is reached at the extremes and at zero.
            let ahead = &road.curvature_ahead;
            let kappas = (0..usize::from(ahead.len)).map(|i| ahead.curvature[i]);
            let (k_lo, k_hi) = kappas.fold((road.curvature, road.curvature), |(a, b), x| {
                (a.min(x), b.max(x))
            });
            let (lo, hi) = [(speed, k_lo), (speed, k_hi), (0.0, 0.0)]
                .iter()
                .map(|&(v, k)| settings.lateral_bounds(v, k))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (l, h)| {
                    (a.min(l), b.max(h))
                });
            assert!(
                u.a_s >= lon.a_min - 1e-6 && u.a_s <= lon.a_max + 1e-6,
                "a_s {} at {k}",
                u.a_s
            );
            assert!(
                u.a_d >= lo - 1e-6 && u.a_d <= hi + 1e-6,
                "a_d {} at {k} outside [{lo}, {hi}]",
                u.a_d
            );
            assert!(
                z.d.p >= -1e-6 && z.d.p <= road.width() + 1e-6,
                "d {} off the road at {k}",
                z.d.p
            );
            assert!(z.s.v >= -1e-6, "reversing at {k}");
        }
    }
    assert_eq!(plan.control, plan.inputs[0]);
}

fn both(scene: &Scene<'_, f64>) -> [Plan<f64, N, M>; 2] {
    let mut r = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut e = EnumeratedMpc::<f64, N, M>::new(Settings::paper()).unwrap();
    [r.plan(scene).expect("valid"), e.plan(scene).expect("valid")]
}

fn scene<'a>(e: EgoState<f64>, lanes: u8, obstacles: &'a [Obstacle<f64>]) -> Scene<'a, f64> {
    Scene {
        time_ns: 0,
        ego: e,
        road: road(lanes),
        target: Target {
            lane: 0,
            speed: 25.0,
        },
        obstacles,
    }
}

// Degenerate traffic, one defined outcome each.

#[test]
fn obstacle_appearing_close_ahead_gets_an_emergency_answer() {
    // 9 m ahead at 25 m/s closing on a stationary car: no side is reachable in time.
    let obs = [car(1, 9.0, 0.0, 1.5)];
    for plan in both(&scene(ego(0.0, 25.0, 1.5), 2, &obs)) {
        check_plan(&plan, &Settings::paper(), &road(2), 25.0);
        assert_eq!(plan.decision, Decision::Brake);
        assert!(plan.control.a_s < -1.0, "must brake: {:?}", plan.control);
    }
}

#[test]
fn obstacles_side_by_side_block_the_road_and_the_host_brakes() {
    let obs = [car(1, 60.0, 5.0, 1.5), car(2, 60.0, 5.0, 4.5)];
    for plan in both(&scene(ego(0.0, 25.0, 1.5), 2, &obs)) {
        check_plan(&plan, &Settings::paper(), &road(2), 25.0);
        assert_eq!(plan.status, PlanStatus::Solved);
        assert_eq!(plan.decision, Decision::Brake);
        assert!(plan.sides.iter().any(|(_, s)| *s == Side::Behind));
    }
}

#[test]
fn a_faster_obstacle_ahead_needs_nothing() {
    let obs = [car(1, 30.0, 35.0, 1.5)];
    for plan in both(&scene(ego(0.0, 25.0, 1.5), 2, &obs)) {
        check_plan(&plan, &Settings::paper(), &road(2), 25.0);
        assert_eq!(plan.status, PlanStatus::Solved);
        assert!(
            plan.threat.is_none_or(|t| t.ttc.is_none()),
            "no time to collision with a faster car"
        );
        assert!(
            plan.control.a_d.abs() < 0.1,
            "no swerve for a car pulling away: {:?}",
            plan.control
        );
    }
}

#[test]
fn a_last_moment_cut_in_is_answered_by_braking() {
    // Cutting in 12 m ahead from the left lane at 2 m/s lateral speed.
    let mut o = car(1, 14.0, 15.0, 4.0);
    o.d.v = -2.0;
    for plan in both(&scene(ego(0.0, 25.0, 1.5), 2, &[o])) {
        check_plan(&plan, &Settings::paper(), &road(2), 25.0);
        assert!(plan.control.a_s < 0.0, "must brake: {:?}", plan.control);
    }
}

#[test]
fn full_capacity_of_obstacles_is_planned_in_bounded_effort() {
    let obs: Vec<_> = (0..M)
        .map(|i| {
            car(
                i as u32,
                40.0 + 25.0 * i as f64,
                10.0,
                if i % 2 == 0 { 1.5 } else { 4.5 },
            )
        })
        .collect();
    let cap = Settings::<f64>::paper().solver.max_iterations;
    for plan in both(&scene(ego(0.0, 25.0, 1.5), 2, &obs)) {
        check_plan(&plan, &Settings::paper(), &road(2), 25.0);
        assert_eq!(plan.sides.len(), M);
        assert!(plan.stats.max_iterations <= cap);
        assert!(plan.stats.iterations <= Settings::<f64>::paper().max_call_iterations);
        // ROCMPC: at most the plan and the braking second chance; MPC: 2^k paths plus one.
        assert!(plan.stats.qps as usize <= 2 * ((1 << M) + 1));
    }
    let mut r = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    assert!(
        r.plan(&scene(ego(0.0, 25.0, 1.5), 2, &obs))
            .unwrap()
            .stats
            .qps
            <= 4
    );
}

#[test]
fn an_obstacle_on_the_road_edge_is_passed_on_the_free_side() {
    // A car straddling the right edge of the right lane.
    let obs = [car(1, 70.0, 0.0, 0.6)];
    let mut r = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let plan = r.plan(&scene(ego(0.0, 22.0, 1.5), 2, &obs)).unwrap();
    check_plan(&plan, &Settings::paper(), &road(2), 22.0);
    assert_eq!(plan.sides[0].1, Side::Left);
}

#[test]
fn host_off_centre_or_at_standstill_is_planned() {
    for (v, d) in [
        (0.0, 1.5),
        (25.0, 0.9),
        (25.0, 5.2),
        (0.0, 0.9),
        (-0.3, 1.5),
    ] {
        for plan in both(&scene(ego(0.0, v, d), 2, &[])) {
            check_plan(&plan, &Settings::paper(), &road(2), v);
            assert_eq!(plan.status, PlanStatus::Solved, "v {v} d {d}");
        }
    }
}

#[test]
fn an_unavoidable_scene_is_a_marked_fallback_not_garbage() {
    let obs = [car(1, 7.0, 0.0, 1.5), car(2, 7.0, 0.0, 4.5)];
    let mut r = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let plan = r.plan(&scene(ego(0.0, 30.0, 1.5), 2, &obs)).unwrap();
    check_plan(&plan, &Settings::paper(), &road(2), 30.0);
    assert_eq!(
        plan.status,
        PlanStatus::Fallback(FallbackReason::Infeasible)
    );
}

// Arbitrary inputs.

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -200.0..200.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e12),
        1 => Just(0.0),
    ]
}

fn any_obstacle() -> impl Strategy<Value = Obstacle<f64>> {
    (
        0u32..4,
        -5.0..10.0f64,
        0.0..3.0f64,
        any_f64(),
        -60.0..60.0f64,
        -1.0..8.0f64,
        -3.0..3.0f64,
    )
        .prop_map(|(id, l, w, s, vs, d, vd)| Obstacle {
            id,
            size: Dimensions {
                length: l,
                width: w,
            },
            s: AxisState { p: s, v: vs },
            d: AxisState { p: d, v: vd },
        })
}

/// Any scene: a plan satisfying the invariants, or a typed error; never a panic. Several
/// cycles, so memory and warm starts are exercised, with time sometimes going backwards.
/// Most generated scenes are invalid (a NaN, a car on the host): the test also asserts that
/// enough of them were planned for the invariants to have been checked.
#[test]
fn every_input_gets_a_plan_or_a_typed_error() {
    use proptest::test_runner::TestRunner;
    use std::sync::atomic::{AtomicUsize, Ordering};
    const CASES: u32 = 300;
    let strategy = (
        0u8..5,
        -5.0..60.0f64,
        -1.0..12.0f64,
        -0.02..0.02f64,
        proptest::collection::vec((1.0..200.0f64, -0.03..0.03f64), 0..=4),
        proptest::collection::vec(any_obstacle(), 0..10),
        proptest::collection::vec(-0.1..0.6f64, 1..5),
    );
    let config = ProptestConfig {
        cases: CASES,
        // The regressions of tests/robustness.proptest-regressions are replayed first.
        source_file: Some(file!()),
        ..ProptestConfig::default()
    };
    let (planned, solved) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let result = TestRunner::new(config).run(
        &strategy,
        |(lanes, v, d, curvature, ahead, obstacles, dts)| {
            // Points in increasing order of distance, as a map gives them.
            let mut ahead = ahead;
            ahead.sort_by(|a, b| a.0.total_cmp(&b.0));
            ahead.dedup_by(|a, b| a.0 <= b.0);
            let curvature_ahead = CurvatureProfile::from_points(&ahead).unwrap();
            let r = Road {
                lanes,
                lane_width: 3.0,
                curvature,
                curvature_ahead,
            };
            let mut planners: (Rocmpc<f64, N, M>, EnumeratedMpc<f64, N, M>) = (
                Rocmpc::new(Settings::paper()).unwrap(),
                EnumeratedMpc::new(Settings::paper()).unwrap(),
            );
            let mut t = 0.0;
            let mut accepted: Option<u64> = None;
            for dt in dts {
                t += dt;
                let sc = Scene {
                    time_ns: nanoseconds(t),
                    ego: ego(0.0, v, d),
                    road: r,
                    target: Target {
                        lane: 0,
                        speed: 25.0,
                    },
                    obstacles: &obstacles,
                };
                // An error only for a scene that is invalid or does not advance the clock,
                // and a plan for every other: the errors were dropped unchecked.
                let valid = validate(&sc, &Settings::paper().host, M);
                let advancing = accepted.is_none_or(|a| sc.time_ns > a);
                for answer in [planners.0.plan(&sc), planners.1.plan(&sc)] {
                    match answer {
                        Ok(plan) => {
                            prop_assert!(
                                valid.is_ok() && advancing,
                                "planned {valid:?} {advancing}"
                            );
                            check_plan(&plan, &Settings::paper(), &r, v);
                            planned.fetch_add(1, Ordering::Relaxed);
                            if plan.status == PlanStatus::Solved {
                                assert_clear(&plan, &Settings::paper(), &sc);
                                solved.fetch_add(1, Ordering::Relaxed);
                            }
                        }
                        Err(e) => prop_assert!(
                            valid.is_err() || (!advancing && e == InputError::TimeNotIncreasing),
                            "{e} for a valid scene (advancing {advancing})"
                        ),
                    }
                }
                if valid.is_ok() && advancing {
                    accepted = Some(sc.time_ns);
                }
            }
            Ok(())
        },
    );
    if let Err(e) = result {
        panic!("{e}");
    }
    let (planned, solved) = (planned.into_inner(), solved.into_inner());
    eprintln!("{planned} plans ({solved} solved) over {CASES} cases");
    assert!(
        planned >= MIN_PLANNED && solved >= MIN_PLANNED / 3,
        "only {planned} plans ({solved} solved) over {CASES} cases: the invariants went unchecked"
    );
}

// Randomized closed-loop traffic.

fn overlap(a: (f64, f64), da: Dimensions<f64>, b: (f64, f64), db: Dimensions<f64>) -> bool {
    (a.0 - b.0).abs() < 0.5 * (da.length + db.length)
        && (a.1 - b.1).abs() < 0.5 * (da.width + db.width)
}

/// The checker's definition of avoidable: braking as hard as the limits allow from the first
/// instant never touches an obstacle. A collision in an avoidable scenario is the planner's.
fn avoidable(e: EgoState<f64>, obs: &[Obstacle<f64>], steps: usize, ts: f64) -> bool {
    let host = Settings::<f64>::paper().host;
    let a_min = Settings::<f64>::paper().longitudinal_limits.a_min;
    let mut z = e;
    for k in 0..steps * 10 {
        let t = k as f64 * ts / 10.0;
        let a = if z.s.v > 0.0 { a_min } else { 0.0 };
        z.s = z.s.step(a, ts / 10.0);
        z.s.v = z.s.v.max(0.0);
        for o in obs {
            if overlap((z.s.p, z.d.p), host, o.predict(t + ts / 10.0), o.size) {
                return false;
            }
        }
    }
    true
}

#[test]
fn randomized_closed_loop_traffic() {
    let (mut runs, mut steps, mut collisions, mut fallbacks, mut unavoidable, mut max_it) =
        (0, 0, 0, 0, 0, 0u16);
    // Contacts the ego does not answer for (a non-reactive follower running into it while it
    // held its lane and braked only as the vehicles ahead required, as in RSS).
    let mut rear_ended = 0;
    let settings = Settings::<f64>::paper();
    let ts = settings.ts;
    let mut rng = Rng::from_state(0x5DEECE66D);
    let scenarios = 1000;
    for case in 0..scenarios {
        let lanes = if case % 2 == 0 { 2 } else { 3 };
        let r = road(lanes);
        let lane = (rng.unit() * lanes as f64) as u8;
        let speed = rng.range(15.0, 30.0);
        let e0 = EgoState {
            s: AxisState { p: 0.0, v: speed },
            d: AxisState {
                p: r.lane_centre(lane),
                v: 0.0,
            },
        };
        let n_obs = 1 + (rng.unit() * 4.0) as usize;
        let obs: Vec<_> = (0..n_obs)
            .map(|i| {
                let ol = (rng.unit() * lanes as f64) as u8;
                let mut o = car(
                    i as u32,
                    rng.range(30.0, 200.0),
                    rng.range(0.0, speed),
                    r.lane_centre(ol),
                );
                o.size = [
                    VehicleClass::PassengerCar,
                    VehicleClass::Sedan,
                    VehicleClass::Van,
                ][i % 3]
                    .dimensions();
                o
            })
            .filter(|o| !overlap((0.0, e0.d.p), settings.host, (o.s.p, o.d.p), o.size))
            .collect();
        let horizon_steps = 60;
        if !avoidable(e0, &obs, horizon_steps, ts) {
            unavoidable += 1;
            continue;
        }
        for enumerated in [false, true] {
            let mut p: Box<dyn Planner<f64, N, M>> = if enumerated {
                Box::new(EnumeratedMpc::<f64, N, M>::new(settings).unwrap())
            } else {
                Box::new(Rocmpc::<f64, N, M>::new(settings).unwrap())
            };
            let mut e = e0;
            let mut collided = false;
            let mut contact = None;
            let mut history = Vec::new();
            runs += 1;
            for k in 0..horizon_steps {
                let t = k as f64 * ts;
                let now: Vec<_> = obs
                    .iter()
                    .map(|o| {
                        let mut m = *o;
                        m.s.p += m.s.v * t;
                        m
                    })
                    .collect();
                let sc = Scene {
                    time_ns: nanoseconds(t),
                    ego: e,
                    road: r,
                    target: Target { lane, speed },
                    obstacles: &now,
                };
                let plan = match p.plan(&sc) {
                    Ok(plan) => plan,
                    Err(rocmpc_core::planner::InputError::ObstacleOverlapsHost { .. }) => {
                        panic!("case {case}: overlap reached the planner before the contact check")
                    }
                    Err(err) => panic!("case {case}: {err}"),
                };
                check_plan(&plan, &settings, &r, e.s.v);
                if plan.status == PlanStatus::Solved {
                    assert_clear(&plan, &settings, &sc);
                }
                steps += 1;
                fallbacks += usize::from(plan.status != PlanStatus::Solved);
                max_it = max_it.max(plan.stats.max_iterations);
                for sub in 1..=10 {
                    let dt = ts * sub as f64 / 10.0;
                    let z = e.step(plan.control, dt);
                    let others: Vec<_> = now
                        .iter()
                        .map(|o| {
                            let mut m = *o;
                            m.s.p += m.s.v * dt;
                            (m, 0.0)
                        })
                        .collect();
                    let (need, _) = traffic::demand_ahead(&z, &settings.host, &others);
                    let hard = plan.control.a_s < -traffic::HARD_BRAKING;
                    history.push(traffic::EgoSample {
                        t: t + dt,
                        s: z.s.p,
                        d: z.d.p,
                        vs: z.s.v,
                        vd: z.d.v,
                        ax: plan.control.a_s,
                        ay: plan.control.a_d,
                        hard_braking: hard,
                        required: need >= traffic::HARD_BRAKING,
                    });
                    if contact.is_none() {
                        contact = others.iter().map(|(o, _)| *o).find(|o| {
                            overlap((z.s.p, z.d.p), settings.host, (o.s.p, o.d.p), o.size)
                        });
                    }
                }
                if let Some(o) = contact {
                    let kind = traffic::classify(&history, &settings.host, &o, r.lane_width);
                    collided = kind.at_fault();
                    rear_ended += usize::from(!kind.at_fault());
                    if collided {
                        eprintln!("case {case}: {kind:?} with {o:?}");
                    }
                    break;
                }
                e = e.step(plan.control, ts);
                e.s.v = e.s.v.max(0.0);
            }
            if collided {
                collisions += 1;
                eprintln!("collision: case {case}, enumerated {enumerated}, obstacles {obs:?}");
            }
        }
    }
    println!(
        "randomized closed loop: {runs} runs ({scenarios} scenarios drawn, {unavoidable} unavoidable skipped), {steps} steps, {collisions} at-fault collisions, {rear_ended} rear-ended by a non-reactive follower, {fallbacks} fallback steps, max iterations {max_it}"
    );
    assert!(runs >= 1900, "{runs} runs");
    assert_eq!(collisions, 0);
    assert!(max_it <= settings.solver.max_iterations);
}
