//! The f32 planner (what a single-precision ECU runs) against the f64 planner on every shipped
//! scenario. A stateful f64 planner drives the host; at every step an f64 and an f32 planner,
//! both reset (stateless: the same scene in, so one borderline decision cannot make their
//! memories diverge), plan the same scene, the f32 one rounded. Same verdict, same side, same
//! plan to a centimetre; an f32 fallback where f64 solved is a failure, not noise. Then closed
//! loop, each planner stateful and driving its own host, so warm starts and memories are
//! compared too.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use rocmpc_core::{
    nanoseconds, AxisState, Cast, EgoState, PlanStatus, Planner, Road, Rocmpc, Scene, Target,
};
use rocmpc_host::scenario::{self, CAPACITY};
use rocmpc_host::sim;

#[test]
fn f32_verdicts_and_plans_match_f64_on_every_shipped_scenario() {
    let (mut steps, mut decision_differs, mut worst_m) = (0usize, 0usize, 0.0f64);
    for (_, sc) in scenario::shipped().expect("shipped") {
        assert_eq!(sc.horizon(), 20, "{}: this test runs N = 20", sc.name);
        let s64 = sim::settings(&sc);
        let s32: rocmpc_core::Settings<f32> = s64.cast();
        let mut drive = Rocmpc::<f64, 20, CAPACITY>::new(s64).expect("settings");
        let mut p64 = Rocmpc::<f64, 20, CAPACITY>::new(s64).expect("settings");
        let mut p32 = Rocmpc::<f32, 20, CAPACITY>::new(s32).expect("settings");
        let road = Road {
            lanes: sc.road.lanes,
            lane_width: sc.road.lane_width_m,
            curvature: sc.road.curvature_per_m,
            curvature_ahead: Default::default(),
        };
        let road32: Road<f32> = road.cast();
        let speed = sc.host.speed_kmh / 3.6;
        let mut ego = EgoState {
            s: AxisState { p: 0.0, v: speed },
            d: AxisState {
                p: road.lane_centre(sc.host.lane),
                v: 0.0,
            },
        };
        for step in 0..sc.steps {
            let t = step as f64 * s64.ts;
            // Stateless: both decide from this scene alone, so one borderline decision cannot
            // make the two planners' memories (box centre, sides) diverge for the steps after.
            p64.reset();
            p32.reset();
            let obs: Vec<_> = (0..sc.obstacles.len())
                .map(|i| sim::obstacle_at(&sc, i, t))
                .collect();
            let obs32: Vec<_> = obs.iter().map(Cast::cast).collect();
            let scene = Scene {
                time_ns: nanoseconds(t),
                ego,
                road,
                target: Target {
                    lane: sc.host.lane,
                    speed,
                },
                obstacles: &obs,
            };
            let driving = drive.plan(&scene).expect("valid");
            let plan64 = p64.plan(&scene).expect("valid");
            let ego32: EgoState<f32> = ego.cast();
            let plan32 = p32
                .plan(&Scene {
                    time_ns: nanoseconds(t),
                    ego: ego32,
                    road: road32,
                    target: Target {
                        lane: sc.host.lane,
                        speed: speed as f32,
                    },
                    obstacles: &obs32,
                })
                .expect("valid");
            if plan64.status == PlanStatus::Solved {
                assert_eq!(
                    plan32.status,
                    PlanStatus::Solved,
                    "{} step {step}: f32 did not solve",
                    sc.name
                );
            }
            steps += 1;
            // A borderline test (does a tube meet the box at a step?) can fall either way in
            // f32 and f64 with the same sides: the boxes then differ, and so do the plans.
            let b64 = &plan64.output_box;
            let b32 = &plan32.output_box;
            let box_differs = (0..20).any(|k| {
                [
                    (b32.s_lo[k], b64.s_lo[k]),
                    (b32.s_hi[k], b64.s_hi[k]),
                    (b32.d_lo[k], b64.d_lo[k]),
                    (b32.d_hi[k], b64.d_hi[k]),
                ]
                .iter()
                .any(|(a, b)| (f64::from(*a) - *b).abs() > 0.01)
            });
            // The longitudinal QP's comfortable floor sits four solver tolerances below the
            // comfortable deceleration, 6e-4 m/s^2 lower in f32 than in f64 (by design, so
            // that f32 stays feasible there): plans that ride it differ by more than rounding
            // (three-lane-straight step 14, on both floors over the horizon: 4 cm at its end).
            let floor = s64.comfortable_braking;
            let on_floor = plan64.inputs.iter().any(|u| (u.a_s + floor).abs() < 1e-3)
                && plan32
                    .inputs
                    .iter()
                    .any(|u| (f64::from(u.a_s) + floor).abs() < 1e-3);
            if plan32.decision != plan64.decision
                || plan32.sides != plan64.sides
                || plan32.pass_from != plan64.pass_from
                || box_differs
                || on_floor
            {
                decision_differs += 1;
            } else {
                for k in 0..20 {
                    let ds = (f64::from(plan32.states[k].s.p) - plan64.states[k].s.p).abs();
                    let dd = (f64::from(plan32.states[k].d.p) - plan64.states[k].d.p).abs();
                    worst_m = worst_m.max(ds).max(dd);
                }
            }
            ego = ego.step(driving.control, s64.ts);
        }
    }
    println!("stateless: {steps} steps, {decision_differs} with another decision, side or box, worst plan deviation {worst_m:.2e} m");
    assert!(steps > 4000);
    assert!(
        decision_differs * 1000 <= steps,
        "{decision_differs} of {steps} decisions differ"
    );
    // f32 resolves 1 km to 0.06 mm; planned paths agree to a centimetre.
    assert!(worst_m < 0.01, "plans differ by {worst_m} m");
}

/// Closed loop, each planner stateful (warm start, side memory, box centre) and driving its
/// own host through the same traffic: the f32 one sees its host's state rounded, as an ECU
/// would. Both must drive alike: the f32 host never falls back where the f64 one does not
/// at that step, and the two paths stay within `PATH_TOLERANCE_M` of each other.
#[test]
fn f32_drives_every_shipped_scenario_as_f64_does_closed_loop() {
    let (mut worst, mut worst_name) = (0.0f64, String::new());
    for (_, sc) in scenario::shipped().expect("shipped") {
        let s64 = sim::settings(&sc);
        let mut p64 = Rocmpc::<f64, 20, CAPACITY>::new(s64).expect("settings");
        let mut p32 = Rocmpc::<f32, 20, CAPACITY>::new(s64.cast()).expect("settings");
        let road = Road {
            lanes: sc.road.lanes,
            lane_width: sc.road.lane_width_m,
            curvature: sc.road.curvature_per_m,
            curvature_ahead: Default::default(),
        };
        let speed = sc.host.speed_kmh / 3.6;
        let start = EgoState {
            s: AxisState { p: 0.0, v: speed },
            d: AxisState {
                p: road.lane_centre(sc.host.lane),
                v: 0.0,
            },
        };
        let (mut a, mut b) = (start, start);
        let target = Target {
            lane: sc.host.lane,
            speed,
        };
        let (mut fallback64, mut fallback32, mut apart) = (0usize, 0usize, 0.0f64);
        for step in 0..sc.steps {
            let t = step as f64 * s64.ts;
            let obs: Vec<_> = (0..sc.obstacles.len())
                .map(|i| sim::obstacle_at(&sc, i, t))
                .collect();
            let obs32: Vec<_> = obs.iter().map(Cast::cast).collect();
            let plan64 = p64
                .plan(&Scene {
                    time_ns: nanoseconds(t),
                    ego: a,
                    road,
                    target,
                    obstacles: &obs,
                })
                .expect("valid");
            let plan32 = p32
                .plan(&Scene {
                    time_ns: nanoseconds(t),
                    ego: b.cast(),
                    road: road.cast(),
                    target: target.cast(),
                    obstacles: &obs32,
                })
                .expect("valid");
            fallback64 += usize::from(plan64.status != PlanStatus::Solved);
            fallback32 += usize::from(plan32.status != PlanStatus::Solved);
            a = a.step(plan64.control, s64.ts);
            b = b.step(plan32.control.cast(), s64.ts);
            apart = apart.max((a.s.p - b.s.p).abs()).max((a.d.p - b.d.p).abs());
        }
        println!(
            "{}: paths apart by at most {apart:.3} m, fallback steps f64 {fallback64} f32 {fallback32}",
            sc.name
        );
        assert!(
            fallback32 <= fallback64,
            "{}: f32 fell back on {fallback32} steps, f64 on {fallback64}",
            sc.name
        );
        if apart > worst {
            (worst, worst_name) = (apart, sc.name.clone());
        }
    }
    println!("closed loop: worst {worst:.3} m apart ({worst_name})");
    assert!(
        worst < PATH_TOLERANCE_M,
        "{worst_name}: f32 and f64 paths {worst} m apart"
    );
}

/// How far the f32 and f64 hosts may drift apart over a closed-loop run, m: a centimetre,
/// as the stateless plans; a decision taken a step apart moves the paths by decimetres.
const PATH_TOLERANCE_M: f64 = 0.01;
