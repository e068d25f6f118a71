//! The in-house solver against Clarabel on the planner's own QPs, and proof that the
//! comparison can fail.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use proptest::prelude::*;
use rocmpc_host::crosscheck::{self, Kind};
use rocmpc_host::reference_solver::{self, Answer, Deviation, Verdict};

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    /// A few hundred perturbed planner QPs per `cargo test` (8 per case): verdicts equal,
    /// objectives within 1e-6, our KKT residuals small.
    #[test]
    fn in_house_agrees_with_clarabel(seed in any::<u64>()) {
        let cases = crosscheck::perturbed(8, seed).expect("cases");
        prop_assert!(cases.len() == 8);
        for (kind, _, ours, theirs) in &cases {
            let d = Deviation::of(ours, theirs);
            prop_assert!(d.ok(), "{kind:?}: {d:?} ours {:?} clarabel {:?}", ours.status, theirs.status);
            if *kind == Kind::Infeasible {
                prop_assert_eq!(ours.status, Verdict::Infeasible);
            }
        }
    }
}

#[test]
fn a_broken_problem_copy_is_caught() {
    // Flip one sign, that of the largest entry of the linear term, in the copy Clarabel sees:
    // the comparison must fail on (nearly) every solved case where that term matters (a host
    // on its reference has f = 0, and flipping nothing changes nothing). Flipping all of f is
    // no test: with symmetric bounds the flipped problem has the mirrored solution and the
    // same objective.
    let cases = crosscheck::perturbed(400, 99).expect("cases");
    let (mut compared, mut caught) = (0, 0);
    for (kind, mut dense, ours, _) in cases {
        if ours.status != Verdict::Solved || kind != Kind::Perturbed {
            continue;
        }
        if dense.f.iter().all(|v| v.abs() < 0.1) {
            continue;
        }
        let big = (0..dense.f.len()).fold(0, |b, i| {
            if dense.f[i].abs() > dense.f[b].abs() {
                i
            } else {
                b
            }
        });
        dense.f[big] = -dense.f[big];
        let theirs = reference_solver::clarabel(&dense);
        compared += 1;
        let dev = Deviation::of(&ours, &theirs);
        caught += usize::from(!dev.ok());
    }
    assert!(compared > 50, "{compared} compared");
    assert!(
        caught * 100 >= compared * 95,
        "caught {caught} of {compared}"
    );
}

#[test]
fn another_minimiser_with_the_same_cost_is_caught() {
    // The primal points were reported, not judged: a solver returning another point of the
    // same cost passed. `H` is positive definite, so the minimiser is unique.
    let answer = |x: Vec<f64>| Answer {
        x,
        objective: 1.0,
        status: Verdict::Solved,
        stationarity: 0.0,
        primal: 0.0,
    };
    let theirs = answer(vec![0.5, -0.5, 0.0]);
    assert!(Deviation::of(&answer(vec![0.5, -0.5, 0.0]), &theirs).ok());
    let close = 0.5 * reference_solver::INPUT_TOL;
    assert!(Deviation::of(&answer(vec![0.5 + close, -0.5, 0.0]), &theirs).ok());
    let other = Deviation::of(&answer(vec![-0.5, 0.5, 0.0]), &theirs);
    assert!(!other.ok(), "{other:?}");
}

#[test]
fn every_step_of_a_scenario_matches_clarabel() {
    let sc = rocmpc_host::scenario::resolve("multi-s2").expect("shipped");
    let r = rocmpc_host::sim::run(
        &sc,
        rocmpc_host::sim::Options {
            controller: rocmpc_host::sim::Controller::Rocmpc,
            plant: rocmpc_host::plant::PlantKind::Bicycle,
            crosscheck: true,
            keep_qps: false,
        },
    )
    .expect("runs");
    let x = r.summary.crosscheck.expect("cross-checked");
    assert_eq!(x.qps, 2 * sc.steps);
    assert_eq!(x.failures, 0, "{:?}", x.worst);
    assert!(x.worst.objective_rel < 1e-6);
}

/// `cargo bench --bench search`'s first run found this scene, 0.3 m and a few tenths of a m/s
/// off `braking-60` step 5 (the lead 10 m ahead braking, the host moving left at 2.7 m/s): its
/// longitudinal QP was infeasible (Clarabel; kept in `data/infeasible_lon_qp.rs`), and the in-house solver, cold, swapped the input
/// and rate rows of step 0 at multipliers near 1e15 until the cap of 100 changes, so the plan
/// took three QPs and 122 changes. A dependent step that long is the proof of infeasibility.
#[test]
fn an_infeasible_qp_whose_rows_cancel_in_rounding_is_proved_so_not_run_to_the_cap() {
    use rocmpc_core::solver::{SolveStatus, SolverSettings, WorkingSet};
    use rocmpc_core::{AxisState, Dimensions, EgoState, Obstacle, Planner, Rocmpc, Scene};
    use rocmpc_host::{scenario, sim};
    let sc = scenario::resolve("braking-60").expect("shipped");
    let runs = sim::closed_loop_scenes(vec![sc]).expect("simulates");
    let (sc, scenes) = &runs[0];
    let mut p: Rocmpc<f64, 20, 8> = Rocmpc::new(sim::settings(sc)).expect("settings");
    for (t, ego, obs) in scenes.iter().take(5) {
        let (road, target) = sim::road_and_target(sc, ego.s.p);
        let scene = Scene {
            time_ns: rocmpc_core::nanoseconds(*t),
            ego: *ego,
            road,
            target,
            obstacles: obs,
        };
        p.plan(&scene).expect("valid");
    }
    let lead = [Obstacle {
        id: 0,
        size: Dimensions {
            length: 4.3,
            width: 1.67,
        },
        s: AxisState {
            p: 37.744820824160264,
            v: 16.067419639431225,
        },
        d: AxisState {
            p: 2.0729413150244382,
            v: -0.24521700328934837,
        },
    }];
    let (road, target) = sim::road_and_target(sc, 27.777777777778063);
    let scene = Scene {
        time_ns: rocmpc_core::nanoseconds(1.25),
        ego: EgoState {
            s: AxisState {
                p: 27.777777777778063,
                v: 23.642350183766233,
            },
            d: AxisState {
                p: 3.0216300279461543,
                v: 2.657375813442077,
            },
        },
        road,
        target,
        obstacles: &lead,
    };
    // The QP itself, as the planner built it then: the planner now closes the lead's margin
    // at a firmer deceleration there, and its QP of this scene is feasible. The solver's
    // proof is what is tested, on the data that once ran it to the cap.
    use rocmpc_core::qp::QpData;
    let infeasible: QpData<f64, 20> = include!("data/infeasible_lon_qp.rs");
    let (lon, _) = p.axes();
    let theirs =
        reference_solver::clarabel(&reference_solver::DenseQp::from_axis(lon, &infeasible));
    assert_eq!(theirs.status, Verdict::Infeasible);
    let settings = SolverSettings::default();
    let ours = lon.solve(&infeasible, &mut WorkingSet::default(), &settings);
    assert_eq!(ours.status, SolveStatus::Infeasible);
    assert!(
        ours.iterations < settings.max_iterations / 4,
        "{} changes to prove it",
        ours.iterations
    );
    let plan = p.plan(&scene).expect("valid");
    assert!(
        plan.stats.max_iterations < settings.max_iterations / 2,
        "{:?}",
        plan.stats
    );
}

/// A scene `cargo bench --bench search` found 0.2 m and a few tenths of a m/s off
/// `s3-cutin-car-50` step 11 (the car cutting in ahead, a pass to the left begun 1 s out):
/// its first lateral QP is infeasible (Clarabel; kept in `data/infeasible_lat_qp.rs`), and the
/// in-house solver's multipliers grew through independent entries to 1e15, where rounding
/// undid every dual step, and two rows of step 15 swapped to the cap, warm and cold. A
/// multiplier past the dual bound is the proof of infeasibility, as a dependent step past it
/// is.
#[test]
fn a_qp_whose_multipliers_outgrow_the_dual_bound_is_proved_infeasible() {
    use rocmpc_core::qp::QpData;
    use rocmpc_core::solver::{SolveStatus, SolverSettings, WorkingSet};
    use rocmpc_core::Rocmpc;
    use rocmpc_host::{scenario, sim};
    let sc = scenario::resolve("s3-cutin-car-50").expect("shipped");
    let p: Rocmpc<f64, 20, 8> = Rocmpc::new(sim::settings(&sc)).expect("settings");
    let (_, lat) = p.axes();
    let infeasible: QpData<f64, 20> = include!("data/infeasible_lat_qp.rs");
    let theirs =
        reference_solver::clarabel(&reference_solver::DenseQp::from_axis(lat, &infeasible));
    assert_eq!(theirs.status, Verdict::Infeasible);
    let settings = SolverSettings::default();
    let ours = lat.solve(&infeasible, &mut WorkingSet::default(), &settings);
    assert_eq!(ours.status, SolveStatus::Infeasible);
    assert!(
        ours.iterations < settings.max_iterations / 4,
        "{} changes to prove it",
        ours.iterations
    );
}

/// Clarabel set up once and updated in place (how the latency harness times it as its users
/// run it) gives the answer of Clarabel set up per QP on every QP of a shipped closed loop,
/// both axes, and refuses a QP of another shape rather than solve the wrong problem.
#[test]
fn clarabel_updated_in_place_answers_as_clarabel_set_up_per_qp() {
    let sc = rocmpc_host::scenario::resolve("multi-s2").expect("shipped");
    let r = rocmpc_host::sim::run(
        &sc,
        rocmpc_host::sim::Options {
            controller: rocmpc_host::sim::Controller::Rocmpc,
            plant: rocmpc_host::plant::PlantKind::Linear,
            crosscheck: true,
            keep_qps: true,
        },
    )
    .expect("runs");
    assert_eq!(r.qps.len(), 2 * sc.steps);
    // The QPs alternate longitudinal, lateral.
    let mut solvers: Vec<reference_solver::Persistent> = r.qps[..2]
        .iter()
        .map(|(qp, _, _)| reference_solver::Persistent::new(qp).expect("set up"))
        .collect();
    let mut solved = 0;
    for (i, (qp, _, per_qp)) in r.qps.iter().enumerate() {
        let updated = solvers[i % 2].solve(qp);
        assert_eq!(updated.status, per_qp.status, "QP {i}");
        let d = Deviation::of(&updated, per_qp);
        assert!(d.ok(), "QP {i}: {d:?}");
        solved += usize::from(updated.status == Verdict::Solved);
    }
    assert!(solved > sc.steps, "{solved} of {} solved", r.qps.len());
    // The lateral QP has other rows than the longitudinal one.
    let other = solvers[0].solve(&r.qps[1].0);
    assert_eq!(other.status, Verdict::Failed);
}
