//! Criterion benches for regressions: one axis QP solve, and one planning step per scenario
//! family (the step where it has most obstacles in range).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)] // criterion_group! generates an undocumented fn

use criterion::{criterion_group, criterion_main, Criterion};
use rocmpc_core::{Planner, Rocmpc};
use rocmpc_host::plant::PlantKind;
use rocmpc_host::scenario::{self, CAPACITY};
use rocmpc_host::sim::{self, Controller, Options};

fn benches(c: &mut Criterion) {
    let shipped = scenario::shipped().unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for (_, sc) in &shipped {
        if !seen.insert(sc.family) {
            continue;
        }
        let run = sim::run(
            sc,
            Options {
                controller: Controller::Rocmpc,
                plant: PlantKind::Linear,
                crosscheck: false,
                keep_qps: false,
            },
        )
        .unwrap();
        let road_at = |s: f64| sim::road_and_target(sc, s).0;
        let target = sim::road_and_target(sc, 0.0).1;
        // The middle of the run, where the obstacles are in range; the planner is warmed up to
        // that step so the warm start is the one the run had.
        let k = run.scenes.len() / 6;
        let mut planner = Rocmpc::<f64, 20, CAPACITY>::new(sim::settings(sc)).unwrap();
        for (t, ego, obs) in &run.scenes[..k] {
            planner
                .plan(&rocmpc_core::Scene {
                    time_ns: rocmpc_core::nanoseconds(*t),
                    ego: *ego,
                    road: road_at(ego.s.p),
                    target,
                    obstacles: obs,
                })
                .unwrap();
        }
        let (t, ego, obs) = run.scenes[k].clone();
        let road = road_at(ego.s.p);
        c.bench_function(&format!("rocmpc step, {:?}", sc.family), |b| {
            b.iter_batched(
                || planner.clone(),
                |mut p| {
                    p.plan(&rocmpc_core::Scene {
                        time_ns: rocmpc_core::nanoseconds(t),
                        ego,
                        road,
                        target,
                        obstacles: &obs,
                    })
                    .unwrap()
                    .control
                },
                criterion::BatchSize::SmallInput,
            )
        });
        if sc.family == scenario::Family::Stationary {
            let pr = planner
                .problems(&rocmpc_core::Scene {
                    time_ns: rocmpc_core::nanoseconds(t),
                    ego,
                    road,
                    target,
                    obstacles: &obs,
                })
                .unwrap();
            let (_, lat) = planner.axes();
            c.bench_function("lateral axis QP, cold start", |b| {
                b.iter(|| {
                    let mut ws = rocmpc_core::solver::WorkingSet::default();
                    lat.solve(
                        &pr.lat,
                        &mut ws,
                        &rocmpc_core::solver::SolverSettings::default(),
                    )
                    .objective
                })
            });
        }
    }
}

criterion_group!(group, benches);
criterion_main!(group);
