//! Closed loop with the planner's own model as the plant: both planners pass a stationary
//! obstacle and a slower vehicle without collision and return to their lane.

use super::*;
use crate::model::{nanoseconds, Cast, CurvatureProfile, Road, Target};

const N: usize = 20;
const M: usize = 4;

struct Outcome {
    min_clearance: f64,
    final_d: f64,
    final_vd: f64,
    fallbacks: usize,
    steered: usize,
    braked: usize,
    max_abs_lat_accel: f64,
    min_speed: f64,
    /// Largest change of the control between calls over the call period (s, d), m/s^3.
    max_jerk: (f64, f64),
}

/// Signed clearance of two rectangles: > 0 apart, <= 0 touching or overlapping.
fn clearance(a: (f64, f64), da: Dimensions<f64>, b: (f64, f64), db: Dimensions<f64>) -> f64 {
    let gs = (a.0 - b.0).abs() - 0.5 * (da.length + db.length);
    let gd = (a.1 - b.1).abs() - 0.5 * (da.width + db.width);
    if gs > 0.0 && gd > 0.0 {
        (gs * gs + gd * gd).sqrt()
    } else {
        gs.max(gd)
    }
}

fn run<P: Planner<f64, N, M>>(
    planner: &mut P,
    ego0: EgoState<f64>,
    obstacles: &[Obstacle<f64>],
    steps: usize,
) -> Outcome {
    let ts = planner.settings().ts;
    run_every(planner, ego0, obstacles, steps, ts)
}

/// Closed loop with the planner called every `period` (the model's step stays `ts`).
fn run_every<P: Planner<f64, N, M>>(
    planner: &mut P,
    ego0: EgoState<f64>,
    obstacles: &[Obstacle<f64>],
    steps: usize,
    period: f64,
) -> Outcome {
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    };
    let target = Target {
        lane: 0,
        speed: ego0.s.v,
    };
    let ts = period;
    let host = planner.settings().host;
    let mut ego = ego0;
    let mut obs: heapless::Vec<Obstacle<f64>, M> = obstacles.iter().copied().collect();
    let mut out = Outcome {
        min_clearance: f64::INFINITY,
        final_d: 0.0,
        final_vd: 0.0,
        fallbacks: 0,
        steered: 0,
        braked: 0,
        max_abs_lat_accel: 0.0,
        min_speed: f64::INFINITY,
        max_jerk: (0.0, 0.0),
    };
    let mut last = Control::<f64>::default();
    for step in 0..steps {
        let scene = Scene {
            time_ns: nanoseconds(step as f64 * ts),
            ego,
            road,
            target,
            obstacles: &obs,
        };
        let plan = planner.plan(&scene).expect("valid scene");
        if plan.status != PlanStatus::Solved {
            out.fallbacks += 1;
        }
        match plan.decision {
            Decision::Steer => out.steered += 1,
            Decision::Brake => out.braked += 1,
            Decision::Cruise => {}
        }
        out.max_abs_lat_accel = out.max_abs_lat_accel.max(plan.control.a_d.abs());
        if step > 0 {
            out.max_jerk.0 = out.max_jerk.0.max((plan.control.a_s - last.a_s).abs() / ts);
            out.max_jerk.1 = out.max_jerk.1.max((plan.control.a_d - last.a_d).abs() / ts);
        }
        last = plan.control;
        // Check clearance at ten instants per step: the motion within a step is exact.
        for sub in 1..=10 {
            let dt = ts * sub as f64 / 10.0;
            let e = ego.step(plan.control, dt);
            for o in &obs {
                let (s, d) = o.predict(dt);
                out.min_clearance =
                    out.min_clearance
                        .min(clearance((e.s.p, e.d.p), host, (s, d), o.size));
            }
        }
        ego = ego.step(plan.control, ts);
        for o in obs.iter_mut() {
            o.s.p += o.s.v * ts;
            o.d.p += o.d.v * ts;
        }
        out.min_speed = out.min_speed.min(ego.s.v);
    }
    out.final_d = ego.d.p;
    out.final_vd = ego.d.v;
    out
}

fn ego(speed: f64) -> EgoState<f64> {
    EgoState {
        s: AxisState { p: 0.0, v: speed },
        d: AxisState { p: 1.5, v: 0.0 },
    }
}

fn obstacle(s: f64, speed: f64, class: VehicleClass) -> Obstacle<f64> {
    Obstacle {
        id: 7,
        size: class.dimensions(),
        s: AxisState { p: s, v: speed },
        d: AxisState { p: 1.5, v: 0.0 },
    }
}

fn assert_passed(name: &str, o: &Outcome) {
    std::println!("{name}: clearance {:.3} final d {:.3} vd {:.4} fallbacks {} steer {} brake {} max a_d {:.3} min v {:.2}", o.min_clearance, o.final_d, o.final_vd, o.fallbacks, o.steered, o.braked, o.max_abs_lat_accel, o.min_speed);
    assert!(
        o.min_clearance > 0.0,
        "{name}: collision, clearance {}",
        o.min_clearance
    );
    assert_eq!(o.fallbacks, 0, "{name}: fallback steps");
    assert!(o.steered > 0, "{name}: never steered");
    assert_eq!(o.braked, 0, "{name}: braked");
    assert!(
        (o.final_d - 1.5).abs() < 0.1,
        "{name}: not back in lane, d = {}",
        o.final_d
    );
    assert!(
        o.final_vd.abs() < 0.05,
        "{name}: still moving laterally, vd = {}",
        o.final_vd
    );
    assert!(
        o.max_abs_lat_accel <= 1.98 + 1e-9,
        "{name}: lateral accel {}",
        o.max_abs_lat_accel
    );
}

#[test]
fn rocmpc_passes_a_stationary_obstacle_and_returns_to_lane() {
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let o = run(
        &mut p,
        ego(80.0 / 3.6),
        &[obstacle(150.0, 0.0, VehicleClass::Van)],
        160,
    );
    assert_passed("rocmpc stationary", &o);
}

#[test]
fn rocmpc_called_at_40_hz_passes_a_stationary_obstacle() {
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let o = run_every(
        &mut p,
        ego(80.0 / 3.6),
        &[obstacle(150.0, 0.0, VehicleClass::Van)],
        1600,
        0.025,
    );
    assert_passed("rocmpc stationary at 40 Hz", &o);
    // Replanning every 25 ms must not multiply the jerk the 250 ms model allows.
    let set = Settings::<f64>::paper();
    assert!(
        o.max_jerk.0 <= set.longitudinal_limits.jerk + 1e-6,
        "{:?}",
        o.max_jerk
    );
    assert!(
        o.max_jerk.1 <= set.lateral_limits.jerk + 1e-6,
        "{:?}",
        o.max_jerk
    );
}

#[test]
fn a_planner_called_faster_than_ts_reads_its_previous_plan_between_points() {
    let set = Settings::<f64>::paper();
    let ts = set.ts;
    let mut p = Rocmpc::<f64, N, M>::new(set).unwrap();
    let mut e0 = ego(22.0);
    e0.d.v = 0.3;
    let sc = |time: f64, ego: EgoState<f64>| Scene {
        target: Target {
            lane: 0,
            speed: 27.0,
        },
        ..scene_with(time, ego, &[])
    };
    let first = p.plan(&sc(0.0, e0)).unwrap();
    let dt = 0.025;
    // The previous plan's exact position at time `t`: its inputs held step by step.
    let on_plan = |t: f64| {
        let mut z = e0;
        let mut left = t;
        for u in &first.inputs {
            if left <= ts {
                return z.step(*u, left);
            }
            z = z.step(*u, ts);
            left -= ts;
        }
        let last = first.states[N - 1];
        EgoState {
            s: AxisState {
                p: last.s.p + last.s.v * left,
                v: last.s.v,
            },
            d: AxisState {
                p: last.d.p + last.d.v * left,
                v: last.d.v,
            },
        }
    };
    let second = p.plan(&sc(dt, on_plan(dt))).unwrap();
    let bx = &second.output_box;
    for k in 0..N {
        let want = on_plan(dt + (k + 1) as f64 * ts).s.p;
        let centre = 0.5 * (bx.s_lo[k] + bx.s_hi[k]);
        assert!(
            (centre - want).abs() < 1e-9,
            "step {k}: box centre {centre}, previous plan {want}"
        );
    }
}

#[test]
fn rocmpc_passes_a_slower_vehicle_and_returns_to_lane() {
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let o = run(
        &mut p,
        ego(80.0 / 3.6),
        &[obstacle(60.0, 50.0 / 3.6, VehicleClass::Sedan)],
        200,
    );
    assert_passed("rocmpc slower", &o);
}

#[test]
fn enumerated_passes_a_stationary_obstacle_and_returns_to_lane() {
    let mut p = EnumeratedMpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let o = run(
        &mut p,
        ego(80.0 / 3.6),
        &[obstacle(150.0, 0.0, VehicleClass::Van)],
        160,
    );
    assert_passed("mpc stationary", &o);
}

#[test]
fn enumerated_passes_a_slower_vehicle_and_returns_to_lane() {
    let mut p = EnumeratedMpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let o = run(
        &mut p,
        ego(80.0 / 3.6),
        &[obstacle(60.0, 50.0 / 3.6, VehicleClass::Sedan)],
        200,
    );
    assert_passed("mpc slower", &o);
}

#[test]
fn both_lanes_blocked_brakes_to_a_stop_behind() {
    for enumerated in [false, true] {
        let mut obs = [
            obstacle(120.0, 0.0, VehicleClass::Van),
            obstacle(120.0, 0.0, VehicleClass::Van),
        ];
        obs[1].d.p = 4.5;
        obs[1].id = 8;
        let o = if enumerated {
            run(
                &mut EnumeratedMpc::<f64, N, M>::new(Settings::paper()).unwrap(),
                ego(80.0 / 3.6),
                &obs,
                120,
            )
        } else {
            run(
                &mut Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap(),
                ego(80.0 / 3.6),
                &obs,
                120,
            )
        };
        assert!(
            o.min_clearance > 0.0,
            "enumerated={enumerated}: collision {}",
            o.min_clearance
        );
        assert!(o.braked > 0, "enumerated={enumerated}: never braked");
        assert!(
            o.min_speed < 0.05,
            "enumerated={enumerated}: did not stop, {}",
            o.min_speed
        );
        assert_eq!(o.fallbacks, 0, "enumerated={enumerated}: fallbacks");
    }
}

fn scene_with<'a>(time: f64, ego: EgoState<f64>, obstacles: &'a [Obstacle<f64>]) -> Scene<'a, f64> {
    scene_at(nanoseconds(time), ego, obstacles)
}

/// Two 3 m lanes, straight, cruising at 22 m/s in lane 0, at `time_ns`.
fn scene_at<T: Real>(time_ns: u64, ego: EgoState<T>, obstacles: &[Obstacle<T>]) -> Scene<'_, T> {
    Scene {
        time_ns,
        ego,
        road: Road {
            lanes: 2,
            lane_width: T::lit(3.0),
            curvature: T::zero(),
            curvature_ahead: Default::default(),
        },
        target: Target {
            lane: 0,
            speed: T::lit(22.0),
        },
        obstacles,
    }
}

#[test]
fn f32_planner_follows_the_f64_planner_closely() {
    let mut p64 = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut p32 = Rocmpc::<f32, N, M>::new(Settings::paper()).unwrap();
    let obs64 = [obstacle(120.0, 0.0, VehicleClass::Van)];
    let mut ego64 = ego(22.0);
    let mut worst = 0.0f64;
    let mut steered = 0;
    for step in 0..120 {
        let t = step as f64 * 0.25;
        let scene64 = scene_with(t, ego64, &obs64);
        let plan64 = p64.plan(&scene64).unwrap();
        // The f32 planner sees the same state, rounded.
        let obs32: [Obstacle<f32>; 1] = [obs64[0].cast()];
        let scene32 = Scene {
            time_ns: nanoseconds(t),
            ego: ego64.cast(),
            road: scene64.road.cast(),
            target: scene64.target.cast(),
            obstacles: &obs32,
        };
        let plan32 = p32.plan(&scene32).unwrap();
        assert_eq!(plan32.status, plan64.status, "step {step}: verdict");
        assert_eq!(plan32.decision, plan64.decision, "step {step}: decision");
        assert_eq!(plan32.sides[0].1, plan64.sides[0].1, "step {step}: side");
        steered += usize::from(plan64.decision == Decision::Steer);
        for k in 0..N {
            let ds = (plan32.states[k].s.p as f64 - plan64.states[k].s.p).abs();
            let dd = (plan32.states[k].d.p as f64 - plan64.states[k].d.p).abs();
            worst = worst.max(ds).max(dd);
        }
        ego64 = ego64.step(plan64.control, 0.25);
    }
    std::println!(
        "f32 worst deviation {worst:e} m, final s {}, {steered} steering steps",
        ego64.s.p
    );
    assert!(
        ego64.s.p > 200.0 && steered > 10,
        "the run must pass the obstacle"
    );
    // f32 carries ~7 digits; positions up to 700 m and a 5 s horizon of them.
    assert!(worst < 0.05, "f32 plan deviates by {worst} m");
}

#[test]
fn unavoidable_obstacle_gets_the_marked_braking_fallback() {
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    // Both lanes blocked 12 m ahead at 22 m/s: no plan can stop in time.
    let mut obs = [
        obstacle(17.0, 0.0, VehicleClass::Van),
        obstacle(17.0, 0.0, VehicleClass::Van),
    ];
    obs[1].d.p = 4.5;
    obs[1].id = 8;
    let plan = p.plan(&scene_with(0.0, ego(22.0), &obs)).unwrap();
    assert_eq!(
        plan.status,
        PlanStatus::Fallback(FallbackReason::Infeasible)
    );
    assert_eq!(plan.decision, Decision::Brake);
    // Maximum braking reached at the jerk limit, never reversing, lateral held.
    let lim = Settings::<f64>::paper().longitudinal_limits;
    assert!(plan.control.a_s < 0.0);
    assert!(plan
        .inputs
        .iter()
        .any(|u| (u.a_s - lim.a_min).abs() < 1e-12));
    assert!(plan.states.iter().all(|s| s.s.v >= 0.0 && s.d.p == 1.5));
    assert!(plan
        .states
        .iter()
        .all(|s| s.s.p.is_finite() && s.d.p.is_finite()));
}

#[test]
fn invalid_scenes_get_typed_errors_and_leave_memory_alone() {
    use crate::input::{Field, ObstacleField};
    let mut p = Rocmpc::<f64, N, 2>::new(Settings::paper()).unwrap();
    let good = [obstacle(80.0, 10.0, VehicleClass::Sedan)];
    p.plan(&scene_with(1.0, ego(22.0), &good)).unwrap();

    let mut e = ego(22.0);
    e.d.v = f64::NAN;
    assert_eq!(
        p.plan(&scene_with(1.25, e, &good)),
        Err(InputError::NonFinite(Field::EgoVd))
    );
    let mut e = ego(22.0);
    e.s.v = -1.5;
    assert_eq!(
        p.plan(&scene_with(1.25, e, &good)),
        Err(InputError::OutOfRange(Field::EgoVs))
    );
    let mut e = ego(22.0);
    e.d.p = -0.1;
    assert_eq!(
        p.plan(&scene_with(1.25, e, &good)),
        Err(InputError::EgoOffRoad)
    );
    // A track never seen valid cannot be held: the scene is refused naming it.
    let mut bad = good;
    bad[0].id = 8;
    bad[0].size.width = 0.0;
    assert_eq!(
        p.plan(&scene_with(1.25, ego(22.0), &bad)),
        Err(InputError::OutOfRange(Field::Obstacle {
            index: 0,
            field: ObstacleField::Width
        }))
    );
    let three = [good[0], good[0], good[0]];
    assert_eq!(
        p.plan(&scene_with(1.25, ego(22.0), &three)),
        Err(InputError::TooManyObstacles {
            given: 3,
            capacity: 2
        })
    );
    let mut touching = good;
    touching[0].s.p = 3.0;
    assert_eq!(
        p.plan(&scene_with(1.25, ego(22.0), &touching)),
        Err(InputError::ObstacleOverlapsHost { index: 0 })
    );
    assert_eq!(
        p.plan(&scene_with(1.0, ego(22.0), &good)),
        Err(InputError::TimeNotIncreasing)
    );
    let mut narrow = scene_with(1.25, ego(22.0), &good);
    narrow.road.lanes = 1;
    narrow.road.lane_width = 1.5;
    assert_eq!(p.plan(&narrow), Err(InputError::RoadTooNarrow));
    // Memory untouched: the next valid call still plans from the first one.
    let plan = p.plan(&scene_with(1.25, ego(22.0), &good)).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
}

#[test]
fn bad_settings_are_refused_by_name() {
    let mut s = Settings::<f64>::paper();
    s.ts = 0.0;
    assert_eq!(
        Rocmpc::<f64, N, M>::new(s).err(),
        Some(SettingsError::Invalid {
            field: SettingField::Ts,
            expected: "finite and > 0"
        })
    );
    // Each weight and limit by name, not by its axis alone.
    let mut s = Settings::<f64>::paper();
    s.lateral.r = 0.0;
    let e = EnumeratedMpc::<f64, N, M>::new(s).err();
    assert!(
        matches!(
            e,
            Some(SettingsError::Invalid {
                field: SettingField::Weight {
                    axis: 1,
                    term: WeightTerm::R
                },
                ..
            })
        ),
        "{e:?}"
    );
    assert_eq!(
        e.map(|e| e.to_string()).as_deref(),
        Some("setting lateral.r: expected finite and > 0")
    );
    let mut s = Settings::<f64>::paper();
    s.longitudinal.q_v = f64::NAN;
    let e = Rocmpc::<f64, N, M>::new(s).err().map(|e| e.to_string());
    assert_eq!(
        e.as_deref(),
        Some("setting longitudinal.q_v: expected finite and >= 0")
    );
    let mut s = Settings::<f64>::paper();
    s.lateral_limits.jerk = -1.0;
    let e = Rocmpc::<f64, N, M>::new(s).err().map(|e| e.to_string());
    assert_eq!(
        e.as_deref(),
        Some("setting lateral_limits.jerk: expected finite and > 0")
    );
    let mut s = Settings::<f64>::paper();
    s.output_box.edge_margin = -0.1;
    assert_eq!(
        s.validate().err(),
        Some(SettingsError::Invalid {
            field: SettingField::BoxEdgeMargin,
            expected: "finite and >= 0"
        })
    );
    let mut s = Settings::<f64>::paper();
    s.max_call_iterations = 0;
    let e = Rocmpc::<f64, N, M>::new(s).err();
    assert_eq!(
        e,
        Some(SettingsError::Invalid {
            field: SettingField::MaxCallIterations,
            expected: ">= 1"
        })
    );
    assert_eq!(
        e.map(|e| e.to_string()).as_deref(),
        Some("setting max_call_iterations: expected >= 1")
    );
    assert_eq!(Settings::<f64>::paper().validate(), Ok(()));
}

#[test]
fn safe_stop_brakes_at_the_jerk_limit_and_stops_without_reversing() {
    let set = Settings::<f64>::paper();
    let mut e = ego(20.0);
    e.d.v = 0.5;
    let u: [Control<f64>; N] = safe_stop(&set, e, Control::default(), set.ts, 0.0);
    let lim = &set.longitudinal_limits;
    let mut a = 0.0;
    let mut z = e;
    for c in &u {
        assert!(c.a_s >= lim.a_min - 1e-12 && c.a_s <= 0.0);
        assert!((c.a_s - a).abs() <= lim.jerk * set.ts + 1e-12);
        assert!(c.a_d.abs() <= set.lateral_limits.a_max + 1e-12);
        a = c.a_s;
        z = z.step(*c, set.ts);
        assert!(z.s.v >= -1e-12, "reversed: v = {}", z.s.v);
    }
    assert!(
        z.s.v.abs() < 1e-9,
        "not stopped within the horizon: v = {}",
        z.s.v
    );
    assert!(z.d.v.abs() < 1e-9, "still drifting: vd = {}", z.d.v);
    assert_eq!(u[1].a_s, lim.a_min.max(-2.0 * lim.jerk * set.ts));
    // Commanded 25 ms ago, the first step moves by a tenth of a step's jerk budget.
    let quick: [Control<f64>; N] = safe_stop(&set, e, Control::default(), 0.025, 0.0);
    assert!(
        (quick[0].a_s + lim.jerk * 0.025).abs() < 1e-12,
        "{}",
        quick[0].a_s
    );
    let nan: [Control<f64>; N] = safe_stop(
        &set,
        e,
        Control {
            a_s: f64::NAN,
            a_d: 0.0,
        },
        set.ts,
        0.0,
    );
    assert!(nan.iter().all(|c| c.a_s == 0.0 && c.a_d == 0.0));
}

/// After a safe stop commanded by someone else, the first plan ramps from it within the jerk
/// of the time that has passed since, not within a whole step's budget.
#[test]
fn reset_from_ramps_within_the_jerk_of_the_time_since() {
    let set = Settings::<f64>::paper();
    let (jerk_s, jerk_d) = (set.longitudinal_limits.jerk, set.lateral_limits.jerk);
    let stop = Control {
        a_s: -3.0,
        a_d: 0.5,
    };
    let mut p = Rocmpc::<f64, N, M>::new(set).unwrap();
    for dt in [0.025, 0.1, 0.25, 1.0] {
        p.reset_from(stop, nanoseconds(10.0)).unwrap();
        let plan = p.plan(&scene_with(10.0 + dt, ego(22.0), &[])).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved);
        let budget = dt.min(set.ts);
        let (ds, dd) = (plan.control.a_s - stop.a_s, plan.control.a_d - stop.a_d);
        std::println!(
            "dt {dt}: change a_s {ds:.4} (budget {:.4}), a_d {dd:.4} (budget {:.4})",
            jerk_s * budget,
            jerk_d * budget
        );
        assert!(
            ds.abs() <= jerk_s * budget + 1e-9,
            "a_s moved {ds} in {dt} s"
        );
        assert!(
            dd.abs() <= jerk_d * budget + 1e-9,
            "a_d moved {dd} in {dt} s"
        );
        if dt < set.ts {
            // Cruising on the lane centre, the plan leaves the stop as fast as it may: the
            // rate row binds, and only the time since limits it.
            assert!(ds > 0.99 * jerk_s * budget, "a_s moved only {ds}");
        }
        if dt == 0.025 {
            assert!(dd < -0.99 * jerk_d * budget, "a_d moved only {dd}");
        }
    }
    // Timed at or before `since`, the stop stays in force for the first input.
    p.reset_from(stop, nanoseconds(10.0)).unwrap();
    let plan = p.plan(&scene_with(9.99, ego(22.0), &[])).unwrap();
    assert!(
        (plan.control.a_s - stop.a_s).abs() < 1e-9 && (plan.control.a_d - stop.a_d).abs() < 1e-9
    );

    use crate::input::Field;
    let bad = |a_s, a_d| {
        let mut q = Rocmpc::<f64, N, M>::new(set).unwrap();
        q.reset_from(Control { a_s, a_d }, 0).unwrap_err()
    };
    assert_eq!(bad(f64::NAN, 0.0), InputError::NonFinite(Field::AppliedAs));
    assert_eq!(bad(0.0, 25.0), InputError::OutOfRange(Field::AppliedAd));
    // Refused, the planner starts from zero as after `reset`.
    let _ = p.reset_from(
        Control {
            a_s: f64::NAN,
            a_d: 0.0,
        },
        0,
    );
    let plan = p.plan(&scene_with(1.0, ego(22.0), &[])).unwrap();
    assert!(plan.control.a_s.is_finite() && plan.control.a_s.abs() <= jerk_s * set.ts + 1e-9);
}

#[test]
fn a_vehicle_merging_in_behind_is_followed_and_does_not_push_the_host_aside() {
    // Three lanes; the host in the middle one. 15 m behind in the right lane, slower, a car
    // moves into the host's lane at 1 m/s: it merges behind the host and answers for the gap
    // (RSS). A careful driver holds lane and speed; the free left lane is no reason to
    // swerve (in recorded US-101 traffic, being pushed that way squeezed the host against a
    // slow car in the left lane and made it brake).
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let mut ego = EgoState {
        s: AxisState { p: 0.0, v: 20.0 },
        d: AxisState { p: 4.5, v: 0.0 },
    };
    let mut other = Obstacle {
        id: 3,
        size: VehicleClass::Sedan.dimensions(),
        s: AxisState { p: -15.0, v: 18.0 },
        d: AxisState { p: 1.5, v: 1.0 },
    };
    for step in 0..12 {
        let obs = [other];
        let scene = Scene {
            time_ns: nanoseconds(step as f64 * ts),
            ego,
            road: Road {
                lanes: 3,
                lane_width: 3.0,
                curvature: 0.0,
                curvature_ahead: Default::default(),
            },
            target: Target {
                lane: 1,
                speed: 20.0,
            },
            obstacles: &obs,
        };
        let plan = p.plan(&scene).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved, "step {step}");
        assert_eq!(plan.sides[0], (3, Side::Followed), "step {step}");
        assert!(
            plan.control.a_s > -0.5,
            "step {step}: braked {}",
            plan.control.a_s
        );
        ego = ego.step(plan.control, ts);
        assert!(
            (ego.d.p - 4.5).abs() < 0.05,
            "step {step}: pushed to d = {}",
            ego.d.p
        );
        other.s.p += other.s.v * ts;
        other.d.p = (other.d.p + other.d.v * ts).min(4.5);
        if other.d.p >= 4.5 {
            other.d.v = 0.0;
        }
    }
}

/// The host at `v` and a vehicle of `size` and speed `v_other` whose rear bumper is `gap`
/// ahead of the host's front, both at the centre of a 3.5 m lane.
fn in_one_lane(
    host: Dimensions<f64>,
    v: f64,
    id: u32,
    size: Dimensions<f64>,
    gap: f64,
    v_other: f64,
) -> (EgoState<f64>, Obstacle<f64>) {
    let ego = EgoState {
        s: AxisState { p: 0.0, v },
        d: AxisState { p: 1.75, v: 0.0 },
    };
    let other = Obstacle {
        id,
        size,
        s: AxisState {
            p: gap + 0.5 * (size.length + host.length),
            v: v_other,
        },
        d: AxisState { p: 1.75, v: 0.0 },
    };
    (ego, other)
}

/// A scene on a straight one-lane road with the target speed `speed`.
fn one_lane<'a>(
    time: f64,
    ego: EgoState<f64>,
    obstacles: &'a [Obstacle<f64>],
    speed: f64,
) -> Scene<'a, f64> {
    Scene {
        time_ns: nanoseconds(time),
        ego,
        road: Road {
            lanes: 1,
            lane_width: 3.5,
            curvature: 0.0,
            curvature_ahead: Default::default(),
        },
        target: Target { lane: 0, speed },
        obstacles,
    }
}

#[test]
fn a_truck_that_cut_in_close_and_pulls_away_is_not_braked_for() {
    // One lane. A 15 m truck has cut in 2.5 m ahead of the host and pulls away at 2 m/s:
    // the host is deep inside its rear margin (half its length, 7.5 m). A careful driver
    // lifts off and lets the gap grow; nothing calls for braking. Asking for the whole
    // margin at the next step made rule 5 brake at 3 m/s^2 and more (recorded US-101
    // traffic, a truck cutting in ahead of car 464).
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let host = p.settings().host;
    let truck = Dimensions {
        length: 15.0,
        width: 2.5,
    };
    let (mut ego, mut other) = in_one_lane(host, 20.0, 7, truck, 2.5, 22.0);
    let gap = |ego: &EgoState<f64>, o: &Obstacle<f64>| {
        o.s.p - ego.s.p - 0.5 * (o.size.length + host.length)
    };
    let mut last_gap = gap(&ego, &other);
    for step in 0..16 {
        let obs = [other];
        let scene = one_lane(step as f64 * ts, ego, &obs, 25.0);
        let plan = p.plan(&scene).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved, "step {step}");
        assert!(
            plan.control.a_s > -1.0,
            "step {step}: braked at {} behind a truck pulling away",
            plan.control.a_s
        );
        ego = ego.step(plan.control, ts);
        other.s.p += other.s.v * ts;
        let g = gap(&ego, &other);
        // The margin is restored, never eaten further.
        assert!(
            g >= last_gap - 1e-9,
            "step {step}: gap {g} after {last_gap}"
        );
        last_gap = g;
    }
    // Replanned every cycle, restoring over 3 s decays the intrusion (5 m) with a time
    // constant of about 3 s: more than half of it is gone after 4 s.
    assert!(
        last_gap > 5.0,
        "margin not being restored: gap {last_gap} m"
    );
}

#[test]
fn a_lead_stopping_close_ahead_is_not_braked_for_harder_than_comfortably() {
    // One lane, stop-and-go. The lead, 3.3 m ahead bumper to bumper, brakes from 3 m/s to a
    // stop at 1.5 m/s^2; the host, at 4 m/s, is inside its rear margin. Stopping behind it
    // needs about 1.6 m/s^2: a careful driver brakes gently, and never harder than the
    // comfortable 3 m/s^2 that the margin is worth. Without a floor on the QP's braking
    // where a margin gives, the QP front-loaded a little beyond it for a smoother release
    // (-3.26 m/s^2 behind a lead stopping in recorded US-101 traffic, car 527). And once
    // the lead stands, its shown braking must not predict it backwards onto the host (the
    // QP was infeasible at the step the lead stopped, and the plan fell back).
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let host = p.settings().host;
    let comfortable = p.settings().comfortable_braking;
    let car = Dimensions {
        length: 4.9,
        width: 2.5,
    };
    let (mut ego, mut lead) = in_one_lane(host, 4.0, 3, car, 3.3, 3.0);
    let mut hardest = 0.0f64;
    for step in 0..24 {
        let obs = [lead];
        let scene = one_lane(step as f64 * ts, ego, &obs, 15.0);
        let plan = p.plan(&scene).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved, "step {step}");
        hardest = hardest.min(plan.control.a_s);
        ego = ego.step(plan.control, ts);
        ego.s.v = ego.s.v.max(0.0);
        let a = (-1.5f64).max(-lead.s.v / ts);
        lead.s = lead.s.step(a, ts);
        let gap = lead.s.p - ego.s.p - 0.5 * (car.length + host.length);
        assert!(gap > 0.5, "step {step}: gap {gap} m");
    }
    assert!(
        // 1e-6: the floor is four solver tolerances below comfortable (rounding, 1.2e-8).
        hardest >= -comfortable - 1e-6,
        "braked at {hardest} m/s^2 behind a lead stopping at 1.5 m/s^2"
    );
}

/// A recorded car (id, length, width, s, v_s, d, v_d).
/// Lane width of USA_US101-3_3_T-1 (five lanes).
const US101_3_LANE: f64 = 3.4811;

/// The cars around lanes 1-4 of USA_US101-3_3_T-1 at t = 0 (recorded stop-and-go): id,
/// length, width, s, v_s, d, v_d.
const US101_3_AT_0: [(u32, [f64; 6]); 9] = [
    (408, [4.7244, 2.1031, 44.4743, 12.7182, 5.7539, 0.2667]),
    (401, [6.5532, 2.5603, 44.5213, 14.2838, 8.5425, -0.0277]),
    (405, [5.0292, 1.4935, 50.6911, 12.5548, 12.3755, 0.1382]),
    (399, [5.6388, 2.4079, 62.0981, 12.6243, 12.1683, -0.0379]),
    (402, [4.2672, 1.4935, 68.9131, 17.6306, 1.5111, -0.1680]),
    (395, [4.5720, 1.9507, 70.2012, 13.3523, 12.3282, -0.1674]),
    (376, [3.5052, 1.6764, 73.6430, 9.2808, 16.1944, 0.0550]),
    (394, [4.2672, 2.1031, 75.0991, 15.6837, 9.5315, 0.6285]),
    (400, [5.3340, 1.7983, 31.0869, 14.3388, 5.5206, 0.0223]),
];

/// The first plan of a fresh ROCMPC in USA_US101-3_3_T-1 at t = 0, the ego in place of car
/// `ego` (its footprint and state), wanting `lane` at its own speed; the host's footprint.
fn us101_3_first_plan(ego: u32, lane: u8) -> (Plan<f64, N, 8>, Dimensions<f64>) {
    let size = |r: &[f64; 6]| Dimensions {
        length: r[0],
        width: r[1],
    };
    let state = |r: &[f64; 6]| {
        (
            AxisState { p: r[2], v: r[3] },
            AxisState { p: r[4], v: r[5] },
        )
    };
    let mut obstacles = [Obstacle::default(); 8];
    let mut n = 0;
    let mut host = None;
    for (id, r) in &US101_3_AT_0 {
        let (s, d) = state(r);
        if *id == ego {
            host = Some((size(r), EgoState { s, d }));
        } else if n < obstacles.len() {
            obstacles[n] = Obstacle {
                id: *id,
                size: size(r),
                s,
                d,
            };
            n += 1;
        }
    }
    let (host, state) = host.expect("the ego is one of the recorded cars");
    let mut set = Settings::paper();
    set.host = host;
    let mut p = Rocmpc::<f64, N, 8>::new(set).unwrap();
    let scene = Scene {
        time_ns: 0,
        ego: state,
        road: Road {
            lanes: 5,
            lane_width: US101_3_LANE,
            curvature: 0.0,
            curvature_ahead: Default::default(),
        },
        target: Target {
            lane,
            speed: state.s.v,
        },
        obstacles: &obstacles[..n],
    };
    let plan = p.plan(&scene).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
    (plan, host)
}

fn side_of(plan: &Plan<f64, N, 8>, id: u32) -> Option<Side> {
    plan.sides.iter().find(|(i, _)| *i == id).map(|(_, s)| *s)
}

fn highest_d(plan: &Plan<f64, N, 8>) -> f64 {
    plan.states
        .iter()
        .map(|x| x.d.p)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn a_car_holding_the_next_lane_is_not_passed_on_its_far_side() {
    // Recorded US-101 stop-and-go (USA_US101-3_3_T-1, the ego in place of car 400, t = 0):
    // the host in lane 1 (its target) at 14.3 m/s, a slower lead (408) 13 m ahead, and
    // beside it in lane 2 a van (401) holding its lane; lanes 3 and 4 are full of braking
    // cars. Passing the van on its left would take the host across lane 2 into lane 3, away
    // from its target, behind a near-stopped car: a careful driver stays right of the van
    // (or behind it), whatever the lead does.
    let (plan, host) = us101_3_first_plan(400, 1);
    assert_ne!(
        side_of(&plan, 401),
        Some(Side::Left),
        "sides {:?}",
        plan.sides
    );
    // The plan stays within lanes 1 and 2.
    let top = highest_d(&plan) + 0.5 * host.width;
    assert!(
        top < 3.0 * US101_3_LANE,
        "plan reaches {top} m, into lane 3"
    );
}

#[test]
fn a_car_beside_the_path_is_not_braked_for() {
    // The same instant with the ego in place of car 405, in lane 3 (its target) 6 m behind
    // a lead (399) that is about to brake; in lane 4 a near-stopped car (376) 20 m ahead.
    // Passing the lead on the left would take the host into lane 4 onto that car, so a
    // careful driver follows the lead; the car in lane 4 is beside the path, not braked
    // for. Choosing the pass first left lane 4's car no side, and the host was made to
    // stay behind it (braking for a car in another lane) while crossing into its lane.
    let (plan, host) = us101_3_first_plan(405, 3);
    assert_ne!(
        side_of(&plan, 376),
        Some(Side::Behind),
        "sides {:?}",
        plan.sides
    );
    assert_eq!(
        side_of(&plan, 399),
        Some(Side::Behind),
        "sides {:?}",
        plan.sides
    );
    let top = highest_d(&plan) + 0.5 * host.width;
    assert!(
        top < 4.0 * US101_3_LANE,
        "plan reaches {top} m, into lane 4"
    );
}

#[test]
fn the_minimal_risk_fallback_keeps_the_host_on_the_road() {
    // A plant that overshot a lane change carries the host towards the road edge at 1.2 m/s
    // sideways, its footprint 0.25 m inside the edge, when no QP gives a plan. Cancelling that
    // within the comfort limits (1.98 m/s^2, reached at the comfort jerk) would take it over
    // the edge; a careful driver steers as hard as the tyres allow before leaving the road.
    let set = Settings::<f64>::paper();
    let engine = Engine::<f64, N, M>::new(set).unwrap();
    let edge = 6.0; // scene_with: two lanes of 3.0 m
    for side in [1.0, -1.0] {
        let mut e = ego(25.0);
        let inside = edge / 2.0 - 0.5 * set.host.width - 0.25;
        e.d.p = edge / 2.0 + side * inside;
        e.d.v = side * 1.2;
        let mut tubes = [None; M];
        let frame = engine.frame(&scene_with(0.0, e, &[]), &mut tubes).unwrap();
        let u: [Control<f64>; N] = fallback::minimal_risk(&set, &frame);
        let mut z = e;
        for (k, c) in u.iter().enumerate() {
            assert!(
                c.a_d.abs() <= set.lateral_physical_limit + 1e-9,
                "step {k}: {c:?}"
            );
            z = z.step(*c, set.ts);
            let far = z.d.p.max(edge - z.d.p) + 0.5 * set.host.width;
            assert!(
                far <= edge,
                "side {side} step {k}: footprint to {far} m on a {edge} m road"
            );
        }
        assert!(
            z.d.v.abs() < 0.1,
            "side {side}: still {} m/s sideways",
            z.d.v
        );
    }
}

#[test]
fn settings_cast_to_f32_carry_every_override() {
    // The f32 set-ups of the harnesses copied only the host and the lateral limits: an
    // override of `ts` or a threshold would have diverged silently between f32 and f64.
    let mut s = Settings::<f64>::paper();
    s.ts = 0.1;
    s.decision.ttc_threshold = 2.5;
    s.output_box.margin_recovery_time = 4.0;
    s.longitudinal.q_v = 0.7;
    s.lateral_limits.jerk = 1.5;
    s.solver.max_iterations = 60;
    let f: Settings<f32> = s.cast();
    let back: Settings<f64> = f.cast();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(1.0);
    assert!(close(back.ts, 0.1) && close(back.decision.ttc_threshold, 2.5));
    assert!(close(back.output_box.margin_recovery_time, 4.0));
    assert!(close(back.longitudinal.q_v, 0.7) && close(back.lateral_limits.jerk, 1.5));
    assert!(close(back.comfortable_braking, s.comfortable_braking));
    assert!(close(back.host.length, s.host.length));
    assert_eq!(f.solver.max_iterations, 60);
    // f64's tolerances are below f32's resolution: the f32 defaults stand.
    assert_eq!(f.solver.primal_tol, f32::PRIMAL_TOL);
    assert_eq!(f.solver.verify_tol, f32::VERIFY_TOL);
    Rocmpc::<f32, N, M>::new(f).expect("valid f32 settings");
}

#[test]
fn one_bad_track_does_not_stop_the_car() {
    // A refused scene is a safe stop at the braking limit: one perception track with a NaN
    // must not do that while the last valid track of it is fresh. For HOLD_STEPS steps the
    // obstacle is planned around its last track at constant velocity and the plan says so;
    // then the scene is refused, naming the obstacle. The other obstacle's track is used as
    // measured throughout.
    use crate::input::{Field, ObstacleField};
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let van = obstacle(60.0, 10.0, VehicleClass::Van);
    let mut other = obstacle(-40.0, 22.0, VehicleClass::Sedan);
    other.id = 9;
    other.d.p = 4.5;
    // Held, the van is where its last valid track puts it at constant velocity, however
    // many frames it has been held for.
    let mut engine = Engine::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut buf = [Obstacle::default(); M];
    let mut tubes = [None; M];
    engine
        .accept(
            &scene_with(0.0, ego(22.0), &[van]),
            &[],
            &mut buf,
            &mut tubes,
        )
        .unwrap();
    for k in 1..=HOLD_STEPS {
        let t = f64::from(k) * ts;
        let mut seen = van;
        seen.d.v = f64::INFINITY;
        let mut buf = [Obstacle::default(); M];
        let mut tubes = [None; M];
        let (held, _) = engine
            .accept(
                &scene_with(t, ego(22.0), &[seen]),
                &[],
                &mut buf,
                &mut tubes,
            )
            .unwrap();
        let expected = van.s.p + van.s.v * t;
        assert!(
            (held.obstacles[0].s.p - expected).abs() < 1e-9,
            "held {k}: {:?}",
            held.obstacles[0]
        );
    }
    let mut e = ego(22.0);
    let first = p.plan(&scene_with(0.0, e, &[van, other])).unwrap();
    assert_eq!(first.held, [false; M]);
    e = e.step(first.control, ts);
    for k in 1..=HOLD_STEPS + 1 {
        let t = f64::from(k) * ts;
        let mut seen = van;
        seen.s.p = f64::NAN;
        let mut o = other;
        o.s.p += 22.0 * t;
        let result = p.plan(&scene_with(t, e, &[seen, o]));
        if k <= HOLD_STEPS {
            let plan = result.unwrap_or_else(|err| panic!("step {k}: {err:?}"));
            assert_eq!(plan.status, PlanStatus::Solved, "step {k}");
            assert!(
                plan.held[0] && !plan.held[1],
                "step {k}: held {:?}",
                plan.held
            );
            // The van is where its last track puts it: the host still keeps clear of it.
            assert_ne!(
                plan.decision,
                Decision::Cruise,
                "step {k}: the van was forgotten"
            );
            e = e.step(plan.control, ts);
        } else {
            assert_eq!(
                result,
                Err(InputError::NonFinite(Field::Obstacle {
                    index: 0,
                    field: ObstacleField::S
                })),
                "step {k}: a track older than HOLD_STEPS is not held"
            );
        }
    }
}

/// USA_US101-5_1_T-1 at t = 4.75 s, the ego in place of car 527 (5.64 x 2.41 m) at
/// s 102.89, v_s 4.21, d 15.70, v_d 0.03, wanting lane 4 at 9.08 m/s; five lanes 3.498 m wide,
/// curvature 7.1e-4: the cars it saw (id, length, width, s, v_s, d, v_d).
const US101_5_AT_4_75: [(u32, [f64; 6]); 8] = [
    (456, [4.4196, 1.6459, 101.8669, 9.3628, 12.4310, -0.0061]),
    (447, [4.2672, 1.4935, 102.0305, 10.3488, 8.2785, -0.0575]),
    (523, [4.8768, 2.5603, 112.6255, 2.9370, 15.7943, -0.0953]),
    (450, [4.2672, 1.6459, 113.0287, 8.9167, 11.7853, 0.0435]),
    (445, [4.7244, 1.6459, 117.4548, 9.1639, 5.0514, -0.1019]),
    (449, [14.6304, 2.5908, 88.9191, 12.1279, 1.8974, -0.6358]),
    (507, [5.1816, 2.4079, 123.2825, 0.0, 16.2977, 0.0]),
    (462, [4.4196, 1.6459, 83.3168, 9.8017, 5.4915, 0.2130]),
];

#[test]
fn a_lead_closing_on_a_standing_car_is_followed_as_a_queue() {
    // Recorded stop-and-go (US-101-5, car 527). The lead (523, 2.9 m/s) is 4.5 m ahead; 5.6 m
    // beyond it car 507 stands in the same lane, 0.5 m towards the left. The next lane flows
    // at 9 m/s. A careful driver sees a queue: the lead will stop behind the standing car, and
    // the host brakes for the pair, keeping its lane. Predicted at constant velocity the lead
    // drove through 507, whose tube then met the box beyond the lead: the host was told to
    // pass 507 on its right (a_d -0.32 m/s^2 at 4 m/s), the next cycle's QP was infeasible
    // and the comfortable braking came late (-3.07 m/s^2 on the bicycle plant).
    let mut settings = Settings::paper();
    settings.host = Dimensions {
        length: 5.6388,
        width: 2.4079,
    };
    let mut p = Rocmpc::<f64, N, 8>::new(settings).unwrap();
    let obstacles: heapless::Vec<Obstacle<f64>, 8> = US101_5_AT_4_75
        .iter()
        .map(|&(id, [length, width, s, vs, d, vd])| Obstacle {
            id,
            size: Dimensions { length, width },
            s: AxisState { p: s, v: vs },
            d: AxisState { p: d, v: vd },
        })
        .collect();
    let scene = Scene {
        time_ns: nanoseconds(4.75),
        ego: EgoState {
            s: AxisState {
                p: 102.8931,
                v: 4.2085,
            },
            d: AxisState {
                p: 15.6959,
                v: 0.0309,
            },
        },
        road: Road {
            lanes: 5,
            lane_width: 3.4979,
            curvature: 7.0787e-4,
            curvature_ahead: Default::default(),
        },
        target: Target {
            lane: 4,
            speed: 9.0772,
        },
        obstacles: &obstacles,
    };
    let plan = p.plan(&scene).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
    assert_eq!(side_of(&plan, 523), Some(Side::Behind), "{:?}", plan.sides);
    assert!(
        matches!(side_of(&plan, 507), Some(Side::Clear | Side::Behind)),
        "asked to get by the standing car beyond the lead: {:?}",
        plan.sides
    );
    assert!(
        plan.control.a_d.abs() < 0.1,
        "steered at {} m/s^2 in a queue",
        plan.control.a_d
    );
    // Stopping 2.4 m (its margin) behind where the lead will stand, 5.6 m behind 507's rear,
    // asks for about 2 m/s^2 now: within comfort.
    let comfortable = p.settings().comfortable_braking;
    assert!(
        plan.control.a_s < -1.0 && plan.control.a_s > -comfortable,
        "a_s {}",
        plan.control.a_s
    );
}

#[test]
fn a_bad_ego_state_is_named_before_a_bad_track() {
    // A bad ego state refuses the scene whatever the obstacles, and the error says so: it is
    // the host's estimate that the integrator must look at, not a track that would be held.
    use crate::input::{Field, ObstacleField};
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let van = obstacle(60.0, 10.0, VehicleClass::Van);
    p.plan(&scene_with(0.0, ego(22.0), &[van])).unwrap();
    let mut bad_track = van;
    bad_track.s.v = f64::NAN;
    let mut bad_ego = ego(22.0);
    bad_ego.d.v = f64::NAN;
    let ts = p.settings().ts;
    let mut stranger = bad_track;
    stranger.id = 99;
    for obstacles in [[bad_track], [stranger]] {
        assert_eq!(
            p.plan(&scene_with(ts, bad_ego, &obstacles)),
            Err(InputError::NonFinite(Field::EgoVd))
        );
    }
    // A track never seen valid is refused naming it, once the ego and road checks pass.
    assert_eq!(
        p.plan(&scene_with(ts, ego(22.0), &[stranger])),
        Err(InputError::NonFinite(Field::Obstacle {
            index: 0,
            field: ObstacleField::Vs
        }))
    );
    // A held track is checked where it is predicted to be: one that would now overlap the
    // host is refused as such, not planned around.
    let mut host_there = ego(22.0);
    host_there.s.p = van.s.p + van.s.v * ts;
    assert_eq!(
        p.plan(&scene_with(ts, host_there, &[bad_track])),
        Err(InputError::ObstacleOverlapsHost { index: 0 })
    );
}

#[test]
fn a_planner_up_for_a_month_plans_as_one_just_started() {
    // The clock is the ECU's uptime. In f32 seconds a 25 ms frame was 7.8 ms of rounding after
    // 28 h and vanished after 11 days (consecutive frames refused as TimeNotIncreasing). In
    // integer nanoseconds only differences reach the scalar: an f32 planner at 40 Hz plans
    // bit for bit the same after a month, or a century, of uptime as after a second.
    const FRAME_NS: u64 = 25_000_000;
    let run = |epoch_ns: u64| {
        let mut p = Rocmpc::<f32, N, M>::new(Settings::paper()).unwrap();
        let obs = [obstacle(60.0, 5.0, VehicleClass::Van).cast()];
        let mut ego: EgoState<f32> = ego(22.0).cast();
        let mut controls = std::vec::Vec::new();
        for frame in 0..160u64 {
            let scene = scene_at(epoch_ns + frame * FRAME_NS, ego, &obs);
            let plan = p
                .plan(&scene)
                .unwrap_or_else(|e| panic!("epoch {epoch_ns} ns, frame {frame}: {e:?}"));
            assert_eq!(plan.time_ns, scene.time_ns);
            controls.push((plan.control.a_s.to_bits(), plan.control.a_d.to_bits()));
            ego = ego.step(plan.control, 0.025);
        }
        controls
    };
    let fresh = run(1_000_000_000);
    let steered = fresh
        .iter()
        .filter(|(_, a_d)| f32::from_bits(*a_d) != 0.0)
        .count();
    assert!(
        steered > 10,
        "the closed loop never steered: the test shows nothing"
    );
    let month = 30 * 86_400 * 1_000_000_000u64;
    assert_eq!(run(month), fresh, "after a month of uptime");
    assert_eq!(
        run(100 * 365 * 86_400 * 1_000_000_000),
        fresh,
        "after a century"
    );
}

#[test]
fn an_f32_plan_reports_its_cost_to_f32_precision() {
    // Plan::cost is eq. 5 of the plan. Computed as the solver's 1/2 a'Ha + f'a plus the
    // constant, its terms cancel to the size of the cost, and f32 kept few of its digits;
    // summed stage by stage, every term is a weighted square.
    let mut p64 = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let mut p32 = Rocmpc::<f32, N, M>::new(Settings::paper()).unwrap();
    let mut worst = 0.0f64;
    for (k, gap) in [40.0, 60.0, 90.0, 130.0].into_iter().enumerate() {
        let mut e = ego(26.0);
        e.d.p = 1.2 + 0.1 * k as f64;
        let obs = [obstacle(gap, 8.0, VehicleClass::Sedan)];
        let plan64 = p64.plan(&scene_with(k as f64, e, &obs)).unwrap();
        let obs32: [Obstacle<f32>; 1] = [obs[0].cast()];
        let plan32 = p32
            .plan(&scene_at(nanoseconds(k as f64), e.cast(), &obs32))
            .unwrap();
        assert_eq!(plan64.status, PlanStatus::Solved);
        assert_eq!(plan32.status, PlanStatus::Solved);
        assert!(plan64.cost > 1.0, "cost {}", plan64.cost);
        worst = worst.max((f64::from(plan32.cost) - plan64.cost).abs() / plan64.cost);
    }
    std::println!("worst relative cost difference f32 vs f64: {worst:.2e}");
    assert!(worst < 1e-3, "f32 cost off by {worst:.2e} relative");
}

#[test]
fn a_lane_barely_wider_than_the_host_is_driven_without_fallback() {
    // One lane 2.0 m wide, empty, for a 1.67 m wide host: less than the host plus its two
    // edge margins (0.3 m each). The band the centre may use is where the host already is,
    // not an empty one (a 2.0-2.25 m lane once fell back on every step).
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let road = Road {
        lanes: 1,
        lane_width: 2.0,
        curvature: 0.0,
        curvature_ahead: Default::default(),
    };
    let mut e = EgoState {
        s: AxisState { p: 0.0, v: 16.7 },
        d: AxisState { p: 1.05, v: 0.0 },
    };
    for step in 0..40 {
        let scene = Scene {
            time_ns: nanoseconds(step as f64 * ts),
            ego: e,
            road,
            target: Target {
                lane: 0,
                speed: 16.7,
            },
            obstacles: &[],
        };
        let plan = p.plan(&scene).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved, "step {step}");
        e = e.step(plan.control, ts);
        let half = 0.5 * p.settings().host.width;
        assert!(
            e.d.p - half >= 0.0 && e.d.p + half <= 2.0,
            "step {step}: d {}",
            e.d.p
        );
    }
    assert!(
        (e.d.p - 1.0).abs() < 0.05,
        "not back on the lane centre: {}",
        e.d.p
    );
}

#[test]
fn an_input_error_names_the_field_as_the_scene_spells_it_and_what_is_taken() {
    // It said `Obstacle { index: 0, field: Length } is out of its physical range`: a Rust
    // debug dump, and no range.
    use crate::input::{Field, ObstacleField};
    let length = Field::Obstacle {
        index: 0,
        field: ObstacleField::Length,
    };
    assert_eq!(
        InputError::OutOfRange(length).to_string(),
        "obstacles[0].size.length: expected 0.1 to 30 m"
    );
    assert_eq!(
        InputError::OutOfRange(Field::EgoS).to_string(),
        "ego.s.p: expected -100000 to 100000 m"
    );
    assert_eq!(
        InputError::NonFinite(Field::EgoVs).to_string(),
        "ego.s.v is NaN or infinite"
    );
    assert_eq!(
        InputError::OutOfRange(Field::TargetLane).to_string(),
        "target.lane: expected a lane of the road"
    );
    // The stated range is the one checked: just outside it is refused, its ends are not.
    for (x, ok) in [(0.1, true), (30.0, true), (0.099, false), (30.01, false)] {
        let o = Obstacle {
            size: crate::model::Dimensions {
                length: x,
                width: 1.8,
            },
            s: AxisState { p: 50.0, v: 0.0 },
            d: AxisState { p: 1.5, v: 0.0 },
            ..Obstacle::default()
        };
        let r = crate::input::validate_obstacle(&o, 0);
        assert_eq!(r.is_ok(), ok, "length {x}: {r:?}");
    }
}

/// A car in the next lane, 15 m ahead and slower, that the prediction module says will cut in
/// over the next two seconds. At constant velocity it stays in its lane and the host's plan
/// drives on into where the forecast puts it; with the forecast the plan keeps the
/// footprints apart at every step.
#[test]
fn a_forecast_cut_in_is_kept_clear_of_where_constant_velocity_is_not() {
    let ts = Settings::<f64>::paper().ts;
    let mut car = obstacle(15.0, 18.0, VehicleClass::Sedan);
    car.d.p = 4.5;
    let (mut s, mut d) = ([0.0; N], [0.0; N]);
    for k in 0..N {
        let t = (k + 1) as f64 * ts;
        s[k] = car.s.p + car.s.v * t;
        d[k] = 4.5 - 3.0 * (t / 2.0).min(1.0);
    }
    let forecast = [Forecast::centre(car.id, &s, &d)];
    let scene = scene_with(0.0, ego(22.0), core::slice::from_ref(&car));
    let cv = Rocmpc::<f64, N, M>::new(Settings::paper())
        .unwrap()
        .plan(&scene)
        .unwrap();
    let host = Settings::<f64>::paper().host;
    let gaps = |plan: &Plan<f64, N, M>| -> [f64; N] {
        let mut g = [0.0; N];
        for k in 0..N {
            let x = &plan.states[k];
            g[k] = clearance((x.s.p, x.d.p), host, (s[k], d[k]), car.size);
        }
        g
    };
    // At constant velocity the car stays in its lane, and the plan drives where the forecast
    // puts it.
    assert!(
        gaps(&cv).iter().any(|g| *g <= 0.0),
        "at constant velocity: {:?}",
        gaps(&cv)
    );
    let plan = Rocmpc::<f64, N, M>::new(Settings::paper())
        .unwrap()
        .plan_forecast(&scene, &forecast)
        .unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
    assert_eq!(plan.forecast_refused, [false; M]);
    let g = gaps(&plan);
    assert!(g.iter().all(|g| *g > 0.0), "with the forecast: {g:?}");
}

/// A prediction module that is unsure where a car in the next lane will be across the road
/// widens its forecast's extent: from 1 s on, the region it may occupy reaches 1.1 m into the
/// host's lane. A careful driver does not drive beside it there: the plan keeps the host's
/// footprint clear of the widened region at every step. Given only the centre, the plan
/// drives into that region (the test sees the difference).
#[test]
fn a_forecast_extent_keeps_the_host_clear_of_where_the_car_may_be() {
    let ts = Settings::<f64>::paper().ts;
    let mut car = obstacle(12.0, 16.0, VehicleClass::Sedan);
    car.d.p = 4.5;
    let (mut s, d, mut width) = ([0.0; N], [car.d.p; N], [0.0; N]);
    for k in 0..N {
        let t = (k + 1) as f64 * ts;
        s[k] = car.s.p + car.s.v * t;
        // 1.7 m more on each side from 1 s on: the near side 1.1 m into the host's lane.
        width[k] = car.size.width + if t >= 1.0 { 3.4 } else { 0.0 };
    }
    let scene = scene_with(0.0, ego(22.0), core::slice::from_ref(&car));
    let host = Settings::<f64>::paper().host;
    let gaps = |plan: &Plan<f64, N, M>| -> [f64; N] {
        let mut g = [0.0; N];
        for k in 0..N {
            let x = &plan.states[k];
            let region = Dimensions {
                length: car.size.length,
                width: width[k],
            };
            g[k] = clearance((x.s.p, x.d.p), host, (s[k], d[k]), region);
        }
        g
    };
    let plan_with = |forecast: &[Forecast<'_, f64>]| {
        Rocmpc::<f64, N, M>::new(Settings::paper())
            .unwrap()
            .plan_forecast(&scene, forecast)
            .unwrap()
    };
    let centre = plan_with(&[Forecast::centre(car.id, &s, &d)]);
    assert!(
        gaps(&centre).iter().any(|g| *g <= 0.0),
        "centre only: {:?}",
        gaps(&centre)
    );
    let plan = plan_with(&[Forecast {
        width: &width,
        ..Forecast::centre(car.id, &s, &d)
    }]);
    assert_eq!(plan.status, PlanStatus::Solved);
    assert_eq!(plan.forecast_refused, [false; M]);
    let g = gaps(&plan);
    assert!(g.iter().all(|g| *g > 0.0), "with the extent: {g:?}");
}

/// A forecast the planner cannot use (too short, or a NaN in it) does not stop the car: its
/// obstacle is predicted at constant velocity, as with no forecast, and the plan says so.
#[test]
fn an_unusable_forecast_falls_back_to_constant_velocity_and_is_flagged() {
    let car = obstacle(40.0, 10.0, VehicleClass::Van);
    let scene = scene_with(0.0, ego(22.0), core::slice::from_ref(&car));
    let without = Rocmpc::<f64, N, M>::new(Settings::paper())
        .unwrap()
        .plan(&scene)
        .unwrap();
    let short = [car.s.p; N - 1];
    let mut nan = [car.s.p; N];
    nan[3] = f64::NAN;
    let d = [car.d.p; N];
    for s in [&short[..], &nan[..]] {
        let forecast = [Forecast::centre(car.id, s, &d)];
        let plan = Rocmpc::<f64, N, M>::new(Settings::paper())
            .unwrap()
            .plan_forecast(&scene, &forecast)
            .unwrap();
        assert!(plan.forecast_refused[0], "{} points", s.len());
        assert_eq!(plan.control, without.control, "{} points", s.len());
        assert_eq!(plan.decision, without.decision);
    }
    // An extent that is too short, NaN or negative refuses the forecast as a whole.
    let s = [car.s.p; N];
    let wide = [3.0; N];
    let mut bad_width = [3.0; N];
    bad_width[5] = -1.0;
    let mut nan_width = [3.0; N];
    nan_width[5] = f64::NAN;
    for width in [&wide[..N - 1], &bad_width[..], &nan_width[..]] {
        let forecast = [Forecast {
            width,
            ..Forecast::centre(car.id, &s, &d)
        }];
        let plan = Rocmpc::<f64, N, M>::new(Settings::paper())
            .unwrap()
            .plan_forecast(&scene, &forecast)
            .unwrap();
        assert!(plan.forecast_refused[0], "width {width:?}");
        assert_eq!(plan.control, without.control);
    }
    // A forecast for an id the scene does not hold is not used, and flags nothing.
    let forecast = [Forecast::centre(car.id + 1, &nan, &d)];
    let plan = Rocmpc::<f64, N, M>::new(Settings::paper())
        .unwrap()
        .plan_forecast(&scene, &forecast)
        .unwrap();
    assert_eq!(plan.forecast_refused, [false; M]);
    assert_eq!(plan.control, without.control);
}

/// Curvature of a road that is straight for 100 m, turns in along a 60 m clothoid and goes
/// on as a 150 m radius, 1/m.
fn curve_entry(s: f64) -> f64 {
    ((s - 100.0) / 60.0).clamp(0.0, 1.0) / 150.0
}

/// The closed loop on [`curve_entry`] entered at 90 km/h in the middle of three lanes. The
/// road each cycle carries the curvature at the host and, unless `blind`, the profile's
/// points ahead (the clothoid's ends) as a map gives them. Returns the largest lateral
/// acceleration the passenger feels (`a_d + v^2 curvature`), the speed where the curve
/// reaches its full curvature, the largest distance from the lane centre and the hardest
/// braking.
fn drive_into_the_curve(blind: bool) -> (f64, f64, f64, f64) {
    let mut p = Rocmpc::<f64, N, M>::new(Settings::paper()).unwrap();
    let ts = p.settings().ts;
    let lane_d = 1.5 * 3.5;
    let mut ego = EgoState {
        s: AxisState { p: 0.0, v: 25.0 },
        d: AxisState { p: lane_d, v: 0.0 },
    };
    let (mut felt, mut at_full, mut off_centre, mut braking) = (0.0_f64, None, 0.0_f64, 0.0_f64);
    for step in 0..80 {
        let s = ego.s.p;
        let points: Vec<(f64, f64)> = [100.0, 160.0]
            .iter()
            .filter(|&&at| at > s && !blind)
            .map(|&at| (at - s, curve_entry(at)))
            .collect();
        let scene = Scene {
            time_ns: nanoseconds(step as f64 * ts),
            ego,
            road: Road {
                lanes: 3,
                lane_width: 3.5,
                curvature: curve_entry(s),
                curvature_ahead: CurvatureProfile::from_points(&points).unwrap(),
            },
            target: Target {
                lane: 1,
                speed: 25.0,
            },
            obstacles: &[],
        };
        let plan = p.plan(&scene).unwrap();
        assert_eq!(plan.status, PlanStatus::Solved, "step {step}");
        // The passenger over the step, at its start and its end.
        let next = ego.step(plan.control, ts);
        for z in [ego, next] {
            felt = felt.max((plan.control.a_d + z.s.v * z.s.v * curve_entry(z.s.p)).abs());
        }
        if at_full.is_none() && next.s.p >= 160.0 {
            at_full = Some(next.s.v);
        }
        ego = next;
        off_centre = off_centre.max((ego.d.p - lane_d).abs());
        braking = braking.max(-plan.control.a_s);
    }
    (
        felt,
        at_full.expect("reached the curve"),
        off_centre,
        braking,
    )
}

#[test]
fn a_curve_ahead_is_entered_at_its_speed() {
    // [expect] A careful driver sees the curve coming and is at the speed the curve allows
    // (the comfort limit 1.98 m/s^2 at 1/150 m is 17.2 m/s) when it reaches its full
    // curvature, braking no harder than comfortably, and keeps the lane.
    let limit = Settings::<f64>::paper().lateral_limits.a_max;
    let curve_speed = (limit * 150.0_f64).sqrt();
    let (felt, at_full, off_centre, braking) = drive_into_the_curve(false);
    assert!(
        at_full <= curve_speed + 0.3,
        "{at_full} m/s at the curve against {curve_speed}"
    );
    assert!(felt <= 1.05 * limit, "felt {felt} m/s^2");
    assert!(off_centre < 0.1, "{off_centre} m from the lane centre");
    let comfortable = Settings::<f64>::paper().comfortable_braking;
    assert!(braking <= comfortable, "braked at {braking} m/s^2");
    // Told only the curvature where it is, the host finds the curve as it enters it and is
    // still too fast there: the profile is what the gain above comes from.
    let (felt_blind, at_full_blind, _, _) = drive_into_the_curve(true);
    assert!(
        at_full_blind > curve_speed + 1.0 && felt_blind > 1.3 * limit,
        "blind: {at_full_blind} m/s, felt {felt_blind}"
    );
}

/// The longitudinal QP is said infeasible without being solved (`Engine::stops_within`) only
/// where it is, in f64 and f32, from speeds of 0.5 to 35 m/s and a control in force of
/// -8 to +2 m/s^2 (many stop within the horizon, so the brake's release is jerk-limited):
/// - a box whose upper bound is cut below the hardest braking's positions at one step, each
///   step in turn (f64: by 0.1 mm to 1 m; f32: at one step, by 1 to 3 m, beyond what its
///   verification tolerance lets a solved point miss by), is refused with the lateral QP alone solved, and the longitudinal QP at
///   the physical floor, solved cold with ten times the cap, proves it infeasible too;
/// - a box on the hardest braking's positions (1 mm above them in f64, 1 cm in f32) passes,
///   and that QP is solved: the hardest braking is a sequence the QP allows, so the test is
///   as tight as it can be;
/// - a box that keeps above the hardest braking everywhere (halfway to the comfortable
///   braking's positions) passes;
/// - in f64, a box cut halfway between the hardest braking and [`reach`]'s lower envelope,
///   which releases the brake in one step, is refused and proved infeasible: the release's
///   jerk limit is what refuses it (staggered-parked-vans step 24 is such a box).
#[test]
fn a_box_the_hardest_braking_cannot_keep_is_refused_without_its_qp() {
    let f64_cases = refuses_what_hardest_braking_cannot_keep::<f64>((-4.0, 0.0), 1e-3);
    assert_eq!(f64_cases.0, 60 * N + 60);
    assert_eq!(f64_cases.1, 120);
    // The release is only jerk-limited for the cases that stop within the horizon: at least
    // a third of the 60 that try it.
    assert!(f64_cases.2 >= 20, "{f64_cases:?}");
    let f32_cases = refuses_what_hardest_braking_cannot_keep::<f32>((0.0, 0.5), 1e-2);
    assert_eq!(f32_cases, (120, 120, 0));
}

/// 240 states of `a_box_the_hardest_braking_cannot_keep_is_refused_without_its_qp`, cuts from
/// `10^cuts.0` m to `10^cuts.1` m, the box `on` m above the hardest braking: (refused, passed,
/// refused between the hardest braking and [`reach`]'s envelope). The last kind is tried in
/// f64 alone, where the two differ by more than 1 cm.
fn refuses_what_hardest_braking_cannot_keep<T: Real>(
    cuts: (f64, f64),
    on: f64,
) -> (usize, usize, usize) {
    let set: Settings<T> = Settings::<f64>::paper().cast();
    let lim = set.longitudinal_limits;
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut unit = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut refused, mut passed, mut between) = (0, 0, 0);
    let f64_only = core::mem::size_of::<T>() == 8;
    for case in 0..240 {
        let mut engine = Engine::<T, N, M>::new(set).unwrap();
        let speed = 0.5 + 34.5 * unit() * unit();
        // Braking harder than the jerk lets it release from before stopping leaves no
        // feasible sequence at all: below 3 m/s, no harder than -5 m/s^2.
        let floor = if speed < 3.0 { -5.0 } else { -8.0 };
        let a_prev = floor + (2.0 - floor) * unit();
        engine.memory.last = Control {
            a_s: T::lit(a_prev),
            a_d: T::zero(),
        };
        let e: EgoState<T> = ego(speed).cast();
        let mut tubes = [None; M];
        let f = engine.frame(&scene_at(0, e, &[]), &mut tubes).unwrap();
        let hardest = engine.hardest_braking(&f);
        let mut bx = OutputBox {
            s_lo: [T::lit(-1e3); N],
            s_hi: hardest,
            d_lo: [T::lit(1.2); N],
            d_hi: [T::lit(4.8); N],
        };
        let refs = References {
            d: [T::lit(1.5); N],
            v: [e.s.v; N],
        };
        let mut cold = set.solver;
        cold.max_iterations *= 10;
        let lon_at_floor = |bx: &OutputBox<T, N>| {
            let mut lon = engine.lon_step(&f, bx, &refs);
            lon.a_lo = [lim.a_min; N];
            engine
                .lon
                .solve(&engine.lon.data(&lon), &mut WorkingSet::default(), &cold)
                .status
        };
        let refuses = |bx: &OutputBox<T, N>| {
            assert!(!engine.stops_within(&f, &bx.s_hi), "case {case}");
            let mut stats = PlanStats::default();
            let out = engine.solve(&f, bx, &refs, &mut WarmStart::default(), &mut stats);
            assert!(
                matches!(out, Err(FallbackReason::Infeasible)),
                "case {case}"
            );
            assert_eq!(stats.qps, 1, "case {case}: only the lateral QP");
            assert_eq!(lon_at_floor(bx), SolveStatus::Infeasible, "case {case}");
        };
        match case % 4 {
            0 => {
                // In f64 every step in turn: the rollout is the lowest at each of them. In f32
                // one step: a box on the rollout at every other step is degenerate enough
                // that the solver can run out of its cap before it proves it.
                let one = ((unit() * N as f64) as usize).min(N - 1);
                let steps = if f64_only { 0..N } else { one..one + 1 };
                for k in steps {
                    let mut cut = bx;
                    cut.s_hi[k] -= T::lit(10f64.powf(cuts.0 + (cuts.1 - cuts.0) * unit()));
                    refuses(&cut);
                    refused += 1;
                }
            }
            1 => {
                for hi in &mut bx.s_hi {
                    *hi += T::lit(on);
                }
                assert!(engine.stops_within(&f, &bx.s_hi), "case {case}");
                assert_eq!(lon_at_floor(&bx), SolveStatus::Solved, "case {case}");
                passed += 1;
            }
            2 => {
                for (hi, r) in bx.s_hi.iter_mut().zip(&f.boxing.reach_s.0) {
                    *hi += T::lit(0.5) * (*r - *hi);
                }
                assert!(engine.stops_within(&f, &bx.s_hi), "case {case}");
                passed += 1;
            }
            _ => {
                let du = lim.jerk * set.ts;
                let (released, _) = reach(
                    f.ego.s,
                    f.a_prev.a_s,
                    (&[lim.a_min; N], &[lim.a_max; N]),
                    du * f.rate_fraction,
                    du,
                    (lim.v_min, lim.v_max),
                    set.ts,
                );
                let k = (0..N)
                    .max_by(|&i, &j| {
                        let gap = |k: usize| (hardest[k] - released[k]).to_f64();
                        gap(i).total_cmp(&gap(j))
                    })
                    .unwrap_or(0);
                if f64_only && (hardest[k] - released[k]).to_f64() > 1e-2 {
                    bx.s_hi[k] = T::lit(0.5) * (hardest[k] + released[k]);
                    refuses(&bx);
                    refused += 1;
                    between += 1;
                } else {
                    let k = ((unit() * N as f64) as usize).min(N - 1);
                    bx.s_hi[k] -= T::lit(10f64.powf(cuts.0 + (cuts.1 - cuts.0) * unit()));
                    refuses(&bx);
                    refused += 1;
                }
            }
        }
    }
    (refused, passed, between)
}

#[test]
fn a_call_takes_no_more_active_set_changes_than_its_budget() {
    // The scenes of a closed loop braking to a stop behind vans that block both lanes, each
    // planned by a fresh planner (a cold start): the costliest call its first attempt solved.
    let mut free = Settings::<f64>::paper();
    free.max_call_iterations = u16::MAX;
    let mut p = Rocmpc::<f64, N, M>::new(free).unwrap();
    let mut o = [
        obstacle(120.0, 0.0, VehicleClass::Van),
        obstacle(120.0, 0.0, VehicleClass::Van),
    ];
    o[1].d.p = 4.5;
    o[1].id = 8;
    let mut z = ego(80.0 / 3.6);
    let mut costliest: Option<(f64, EgoState<f64>, Plan<f64, N, M>)> = None;
    for step in 0..120 {
        let t = step as f64 * free.ts;
        let plan = p.plan(&scene_with(t, z, &o)).unwrap();
        let cold = Rocmpc::<f64, N, M>::new(free)
            .unwrap()
            .plan(&scene_with(t, z, &o))
            .unwrap();
        let first_attempt = cold.status == PlanStatus::Solved && cold.stats.qps <= 3;
        if first_attempt
            && costliest
                .as_ref()
                .is_none_or(|c| cold.stats.iterations > c.2.stats.iterations)
        {
            costliest = Some((t, z, cold));
        }
        z = z.step(plan.control, free.ts);
    }
    let (t, z, unbounded) = costliest.expect("a solved call");
    let needed = unbounded.stats.iterations;
    assert!(needed >= 6, "a call of {needed} changes tests little");
    std::println!(
        "costliest cold call: {needed} changes, {} QPs",
        unbounded.stats.qps
    );
    for budget in 1..=needed + 2 {
        let mut s = free;
        s.max_call_iterations = budget;
        let plan = Rocmpc::<f64, N, M>::new(s)
            .unwrap()
            .plan(&scene_with(t, z, &o))
            .unwrap();
        assert!(
            plan.stats.iterations <= budget,
            "budget {budget}: {:?}",
            plan.stats
        );
        if budget >= needed {
            // A budget that does not run out changes nothing, bit for bit.
            assert_eq!(plan, unbounded, "budget {budget}");
        } else {
            // It runs out in the attempt that would have solved: no later attempt has a
            // change left, and a fresh planner has no plan to continue.
            assert_eq!(plan.stats.iterations, budget);
            assert_eq!(
                plan.status,
                PlanStatus::Fallback(FallbackReason::IterationLimit),
                "budget {budget}"
            );
        }
    }
    // Enumerated MPC spends the same budget over all its combinations.
    let mpc = |budget: u16| {
        let mut s = free;
        s.max_call_iterations = budget;
        EnumeratedMpc::<f64, N, M>::new(s)
            .unwrap()
            .plan(&scene_with(t, z, &o))
            .unwrap()
    };
    let mpc_needed = mpc(u16::MAX).stats.iterations;
    assert!(mpc_needed >= 6, "{mpc_needed}");
    for budget in 1..=mpc_needed {
        assert!(
            mpc(budget).stats.iterations <= budget,
            "mpc budget {budget}"
        );
    }
}
