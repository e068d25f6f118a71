//! End to end: one scenario per family, both controllers, both plants, with assertions that
//! can fail: no collision, clearance, lane return, no fallback, the expected decision.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use rocmpc_core::{Decision, Settings};
use rocmpc_host::decision_map::{self, Outcome};
use rocmpc_host::plant::PlantKind;
use rocmpc_host::report::meets_expectations;
use rocmpc_host::scenario::{self, Scenario};
use rocmpc_host::sim::{self, Controller, Options};

/// A closed-loop run of a shipped scenario, without cross-check or kept QPs.
fn simulate(sc: &Scenario, controller: Controller, plant: PlantKind) -> sim::Run {
    sim::run(
        sc,
        Options {
            controller,
            plant,
            crosscheck: false,
            keep_qps: false,
        },
    )
    .expect("runs")
}

/// The lateral comfort limit (1.98 m/s^2) as each plant must keep it: the planner's own model
/// obeys it exactly; the bicycle tracks it, with its tyres and tracking feedback, within a
/// tenth of it (the ceiling was 3.0, half as much again as the design limit, so it could not
/// catch a plan that asked for too much).
fn lateral_ceiling(plant: PlantKind) -> f64 {
    if plant == PlantKind::Linear {
        1.98 + 1e-6
    } else {
        1.98 * 1.1
    }
}

fn check(name: &str, lane_return: bool) {
    let sc = scenario::resolve(name).expect("shipped");
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        for controller in [Controller::Rocmpc, Controller::Mpc] {
            let r = simulate(&sc, controller, plant);
            let s = &r.summary;
            let tag = format!("{name} {controller:?} {plant:?}");
            assert!(!s.collision, "{tag}: collision");
            assert!(
                s.min_clearance_m > 0.2,
                "{tag}: clearance {}",
                s.min_clearance_m
            );
            assert_eq!(s.fallback_steps, 0, "{tag}: fallback steps");
            assert!(
                meets_expectations(&sc, s).is_empty(),
                "{tag}: {:?}",
                meets_expectations(&sc, s)
            );
            if lane_return {
                assert!(
                    s.final_lane_error_m < 0.3,
                    "{tag}: lane error {}",
                    s.final_lane_error_m
                );
            }
            let limit = lateral_ceiling(plant);
            assert!(
                s.max_abs_lateral_accel <= limit,
                "{tag}: lateral accel {}",
                s.max_abs_lateral_accel
            );
            assert!(
                r.samples.iter().all(|x| x.s.is_finite() && x.d.is_finite()),
                "{tag}: non-finite"
            );
        }
    }
}

#[test]
fn stationary_obstacle() {
    check("s1-stationary-van", true);
}

#[test]
fn slower_vehicle_ahead() {
    check("s2-straight-sedan-60", true);
}

#[test]
fn cut_in() {
    check("s3-cutin-car-60", false);
}

#[test]
fn cut_out() {
    check("s4-cutout-car-60", false);
}

#[test]
fn three_obstacles() {
    check("multi-s1", true);
}

#[test]
fn three_lanes() {
    check("three-lane-stationary", true);
}

#[test]
fn both_lanes_blocked_brakes_and_stops_short() {
    check("braking-blocked", false);
    let sc = scenario::resolve("braking-blocked").expect("shipped");
    let r = simulate(&sc, Controller::Rocmpc, PlantKind::Bicycle);
    let last = r.samples.last().expect("samples");
    assert!(last.vs < 0.05, "still moving at {}", last.vs);
    // Stopped behind the vans, not beside them: the front bumper short of their rear.
    assert!(
        last.s + 0.5 * 4.30 < 120.0 - 0.5 * 4.57,
        "stopped at s = {}",
        last.s
    );
}

#[test]
fn curved_road_cartesian_pass() {
    let sc = scenario::resolve("curved-s2-van").expect("shipped");
    for controller in [Controller::Rocmpc, Controller::Mpc] {
        let r = simulate(&sc, controller, PlantKind::Bicycle);
        assert!(!r.summary.collision, "{controller:?}");
        assert_eq!(r.summary.fallback_steps, 0, "{controller:?}");
        // The host really went round the curve: its heading turned by s * curvature.
        let last = r.samples.last().expect("samples");
        assert!(last.y > 100.0, "{controller:?}: y = {}", last.y);
    }
}

/// The side choice hands the solver boxes it can solve: in a slalom between a slow car and a
/// van (three lanes) and between two parked vans, the first QP of a cycle fails (and the
/// braking second chance runs, four QPs instead of two) in at most a few cycles. Before the
/// choice restarted cleanly and tested the speed bound across steps
/// (`output_box::traversable`), it failed in 149 of 180 cycles and 49 of 120.
#[test]
fn the_side_choice_rarely_needs_the_second_chance() {
    for name in ["three-lane-straight", "staggered-parked-vans", "multi-s2"] {
        let sc = scenario::resolve(name).expect("shipped");
        for plant in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = simulate(&sc, Controller::Rocmpc, plant);
            let second = r.steps.iter().filter(|s| s.qps >= 4).count();
            assert!(
                second <= 3,
                "{name} {plant:?}: second chance in {second} of {} cycles",
                r.steps.len()
            );
        }
    }
}

/// Issue 13, item 4, measured: one planning step after a plan, the linear plant is exactly
/// where the plan put it, and the bicycle (lag, tyres) within a tenth of the smallest lateral
/// margin of the shipped obstacles (0.25 x 1.61 m, the sedan): the per-cycle tracking error
/// is not what eats the margin (an overshoot built over several cycles can be).
#[test]
fn the_plants_track_each_plan_within_the_margin_for_one_cycle() {
    let margin = Settings::<f64>::paper().output_box.margin_width_factor
        * rocmpc_core::VehicleClass::Sedan.dimensions::<f64>().width;
    for name in [
        "s1-stationary-van",
        "s3-cutin-car-80",
        "multi-s2",
        "curved-s2-van",
    ] {
        let sc = scenario::resolve(name).expect("shipped");
        for plant in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = simulate(&sc, Controller::Rocmpc, plant);
            let e = r.summary.tracking_error_d_m;
            match plant {
                PlantKind::Linear => {
                    assert!(e.max < 1e-9, "{name}: linear off its plan by {}", e.max)
                }
                PlantKind::Bicycle => {
                    assert!(e.max > 0.0, "{name}: the bicycle cannot track exactly");
                    assert!(
                        e.max < 0.1 * margin,
                        "{name}: bicycle off its plan by {} m",
                        e.max
                    );
                }
            }
        }
    }
}

/// Hysteresis: once moving sideways to get past a vehicle that cut in (|v_d| > 0.5 m/s),
/// ROCMPC does not drop to following it for a single cycle and steer again (a steer / brake /
/// steer flip-flop, with a hard brake in the middle). Before the retry with whole margins, the
/// bicycle plant did so in `s3-cutin-sedan-50` (steps 10-12, -4.3 m/s^2). Not covered: the
/// cycle the cut-in begins (step 6 of these runs still brakes at about -5 m/s^2 for one cycle
/// between keeping its lane and passing on the other side).
#[test]
fn no_steer_brake_steer_flip_flop_after_a_cut_in() {
    for name in ["s3-cutin-car-50", "s3-cutin-sedan-50", "s3-cutin-van-50"] {
        let sc = scenario::resolve(name).expect("shipped");
        for plant in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = simulate(&sc, Controller::Rocmpc, plant);
            let d: Vec<Decision> = r.steps.iter().map(|s| s.decision).collect();
            let flips: Vec<usize> = (1..d.len().saturating_sub(1))
                .filter(|&k| {
                    d[k] == Decision::Brake
                        && d[k - 1] == Decision::Steer
                        && d[k + 1] == Decision::Steer
                        && r.scenes[k].1.d.v.abs() > 0.5
                })
                .collect();
            assert!(
                flips.is_empty(),
                "{name} {plant:?}: flip-flops at steps {flips:?}"
            );
        }
    }
}

/// Decision changes from steering to braking and back within a second (four 0.25 s cycles):
/// a pass begun, given up and begun again.
fn reversals(d: &[Decision]) -> Vec<usize> {
    (1..d.len())
        .filter(|&k| d[k - 1] == Decision::Steer && d[k] == Decision::Brake)
        .filter(|&k| d[k..].iter().take(4).any(|x| *x == Decision::Steer))
        .collect()
}

/// A careful driver commits: a pass given up because the lane it leads into is blocked is not
/// begun again the next cycle. Before the planner remembered why it gave a pass up, ROCMPC
/// steered, steered and braked every 0.75 s for 6 s behind the staggered parked vans (the box
/// that follows the first van does not reach the second, so the pass looked open again),
/// drifted into lane 1 at walking pace and stopped there behind the second van; in multi-s2 it
/// began and gave up the pass of the 50 km/h car into the lane of the 60 km/h van on
/// alternate cycles for 1.5 s. A pass is not broken off for one cycle either: on multi-s2's
/// return to lane 0 (step 149, 37.25 s, linear plant) one cycle's QP failed, its retry with
/// whole margins started the pass one step later than the previous plan had, and the braking
/// second chance followed the van at 3 m/s^2 while the host moved right ("reversals at
/// [149]"); the retry now keeps the previous plan's start.
#[test]
fn a_pass_given_up_for_a_blocked_lane_stays_given_up() {
    for (name, steps) in [("staggered-parked-vans", 120), ("multi-s2", usize::MAX)] {
        let sc = scenario::resolve(name).expect("shipped");
        for plant in [PlantKind::Linear, PlantKind::Bicycle] {
            let r = simulate(&sc, Controller::Rocmpc, plant);
            let d: Vec<Decision> = r.steps.iter().take(steps).map(|s| s.decision).collect();
            let flips = reversals(&d);
            assert!(flips.is_empty(), "{name} {plant:?}: reversals at {flips:?}");
            assert!(!r.summary.collision, "{name} {plant:?}: collision");
        }
    }
    // The scenario's own words: 25 m is too short to swerve round both at 80 km/h, so the
    // host stops behind the first van, in its lane.
    let sc = scenario::resolve("staggered-parked-vans").expect("shipped");
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        let s = simulate(&sc, Controller::Rocmpc, plant).summary;
        assert!(
            s.final_lane_error_m < 0.3,
            "{plant:?}: ends {} m off its lane's centre",
            s.final_lane_error_m
        );
        assert_eq!(
            s.steer_steps, 0,
            "{plant:?}: steered {} steps",
            s.steer_steps
        );
        // From 80 km/h to a stop at the first van's margin is 3.4 m/s^2 held evenly. With the
        // cruise speed as the only speed reference each plan reached the margin still moving
        // and the next braked harder, up to 7.8 m/s^2; the reference now falls at the
        // deceleration that stops it there (`Engine::speed_reference`).
        assert!(
            s.max_braking_mps2 < 5.0,
            "{plant:?}: braked at {} m/s^2",
            s.max_braking_mps2
        );
    }
}

#[test]
fn closing_fast_on_a_slower_car_leaves_a_gap_to_pass_from() {
    // The decision map's one avoidable collision: host at 80 km/h, a car at 40 km/h from
    // 14 m. ROCMPC steered, braked (closing the car's rear margin at the comfortable
    // 3 m/s^2, which carried it to 0.9 m of the bumper with the closing speed not yet
    // cancelled), then began its pass from there; on the bicycle, whose footprint yaws and
    // lags the plan, a corner touched (-0.01 m). A careful driver brakes as firmly as keeps
    // a gap, then passes: clear on both plants, by more than a hand's width.
    let base = scenario::resolve("braking-70").expect("shipped");
    for plant in [PlantKind::Linear, PlantKind::Bicycle] {
        let c = decision_map::cell(&base, Controller::Rocmpc, plant, 40.0, 14.0).expect("runs");
        assert_eq!(c.outcome, Outcome::SteeredClear, "{plant:?}: {c:?}");
        assert!(c.min_clearance_m > 0.3, "{plant:?}: {c:?}");
    }
}

#[test]
fn table_11_rocmpc_steers_past_from_a_gap_where_mpc_stays_behind() {
    // The paper's Table 11: with the obstacle's start position adjusted, ROCMPC steers where
    // enumerated MPC brakes, because it starts steering earlier. At 60 km/h ahead of a host
    // at 80 km/h: from 10 m ROCMPC passes and MPC stays behind; from 30 m both pass. No
    // contact in either (the closing stops within 1.9 m at full braking).
    let base = scenario::resolve("braking-70").expect("shipped");
    for (gap, rocmpc, mpc) in [
        (10.0, Outcome::SteeredClear, Outcome::BrakedClear),
        (30.0, Outcome::SteeredClear, Outcome::SteeredClear),
    ] {
        for (controller, want) in [(Controller::Rocmpc, rocmpc), (Controller::Mpc, mpc)] {
            let c =
                decision_map::cell(&base, controller, PlantKind::Linear, 60.0, gap).expect("runs");
            assert_eq!(c.outcome, want, "{controller:?} from {gap} m: {c:?}");
            assert!(
                c.min_clearance_m > 0.2,
                "{controller:?} from {gap} m: {c:?}"
            );
        }
    }
}

/// Every shipped scenario, both controllers, both plants (issue 16: the seven scenarios of the
/// tests above let a regression elsewhere stay green). What a careful driver would insist on in
/// each: the scenario's expectations (`meets_expectations`: no contact and a safe gap where it
/// can be avoided, the road kept, the decision, overtaking, fallback and braking limits), the
/// lateral comfort limit on the manoeuvre and the physical one on the total, and no NaN.
#[test]
fn every_shipped_scenario_on_both_plants_meets_its_expectations() {
    use rayon::prelude::*;
    let shipped = scenario::shipped().expect("shipped");
    let cases: Vec<(&Scenario, Controller, PlantKind)> = shipped
        .iter()
        .flat_map(|(_, sc)| {
            [PlantKind::Linear, PlantKind::Bicycle]
                .into_iter()
                .flat_map(move |p| {
                    [Controller::Rocmpc, Controller::Mpc]
                        .into_iter()
                        .map(move |c| (sc, c, p))
                })
        })
        .collect();
    let runs: Vec<(String, Vec<String>, f64, f64)> = cases
        .par_iter()
        .map(|&(sc, controller, plant)| {
            let r = simulate(sc, controller, plant);
            let s = &r.summary;
            let mut problems = meets_expectations(sc, s);
            // The comfort limit bounds the manoeuvre (the road frame's lateral acceleration
            // over a planning step, the curve's part removed); the total, the curve's part
            // included, is bounded by what the tyres can do. A curve tighter than comfort at
            // the host's speed (curve-too-fast) takes more than the comfort limit until the
            // host has slowed: physics wins there, by design.
            let comfort = lateral_ceiling(plant);
            if s.manoeuvre.a_peak > comfort {
                problems.push(format!("manoeuvre lateral accel {:.3}", s.manoeuvre.a_peak));
            }
            if s.max_abs_lateral_accel > sim::settings(sc).lateral_physical_limit {
                problems.push(format!("lateral accel {:.3}", s.max_abs_lateral_accel));
            }
            if !r.samples.iter().all(|x| x.s.is_finite() && x.d.is_finite()) {
                problems.push("non-finite state".into());
            }
            let tag = format!("{} {controller} {plant}", sc.name);
            (tag, problems, s.min_clearance_m, s.manoeuvre.a_peak)
        })
        .collect();
    let closest = runs
        .iter()
        .filter(|r| r.2.is_finite())
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .expect("runs with obstacles");
    let hardest = runs
        .iter()
        .max_by(|a, b| a.3.total_cmp(&b.3))
        .expect("runs");
    println!(
        "{} runs; closest {:.3} m ({}); largest manoeuvre lateral accel {:.3} m/s^2 ({})",
        runs.len(),
        closest.2,
        closest.0,
        hardest.3,
        hardest.0
    );
    let failures: Vec<String> = runs
        .iter()
        .filter(|r| !r.1.is_empty())
        .map(|r| format!("{}: {}", r.0, r.1.join(", ")))
        .collect();
    assert!(cases.len() >= 4 * 40, "{} runs", cases.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
