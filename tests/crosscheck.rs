//! The in-house solver against Clarabel on the planner's own QPs, and proof that the
//! comparison can fail.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use proptest::prelude::*;
use rocmpc_host::crosscheck::{self, Deviation, Verdict};
use rocmpc_host::xcheck::{self, Kind};

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    /// A few hundred perturbed planner QPs per `cargo test` (8 per case): verdicts equal,
    /// objectives within 1e-6, our KKT residuals small.
    #[test]
    fn in_house_agrees_with_clarabel(seed in any::<u64>()) {
        let cases = xcheck::perturbed(8, seed).expect("cases");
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
    let cases = xcheck::perturbed(400, 99).expect("cases");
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
        let theirs = crosscheck::clarabel(&dense);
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
