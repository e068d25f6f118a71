//! Closed loop with the planner's own model as the plant: both planners pass a stationary
//! obstacle and a slower vehicle without collision and return to their lane.

use super::*;
use crate::model::{Road, Target};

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
    let road = Road {
        lanes: 2,
        lane_width: 3.0,
        curvature: 0.0,
    };
    let target = Target {
        lane: 0,
        speed: ego0.s.v,
    };
    let ts = planner.settings().ts;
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
    };
    for step in 0..steps {
        let scene = Scene {
            time: step as f64 * ts,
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
