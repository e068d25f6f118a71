//! The planner node's answer path allocates nothing: a frame stream with every kind of fault
//! and missed deadlines goes through `PlannerNode` under a counting global allocator. (Its own
//! test binary, so no other test's threads allocate in the region.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rocmpc_shm_bridge::frame::{Answer, PlanFrame, SensorFrame};
use rocmpc_shm_bridge::node::{NodeSettings, PlannerNode};
use rocmpc_shm_bridge::world::{corrupt, FaultKind, World};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn answering_frames_and_deadlines_allocates_nothing() {
    const PERIOD: u64 = 25_000_000;
    let sc = rocmpc_host::scenario::resolve("s3-cutin-van-80").unwrap();
    let settings = rocmpc_host::sim::settings(&sc);
    let mut world = World::new(sc);
    let mut node = PlannerNode::new(settings, NodeSettings::for_period(PERIOD)).unwrap();
    let faults = [FaultKind::Version, FaultKind::Count, FaultKind::Nan];
    let mut out = PlanFrame::default();
    let mut f = SensorFrame::default();
    let mut solved = 0;
    let region = Region::new(GLOBAL);
    // Closed loop at 40 Hz: the world measured, the node answering, the world applying.
    for k in 0..400u64 {
        world.advance_to(k as f64 * 0.025);
        world.measure(k, 1_000_000_000 + k * PERIOD, &mut f);
        if k % 50 == 49 {
            corrupt(faults[(k / 50) as usize % 3], &mut f);
        }
        let now = f.timestamp_ns + 200_000;
        if k % 97 == 96 {
            node.deadline_missed(now, &mut out);
        }
        node.answer(&f, 1, now, &mut out);
        solved += usize::from(out.answer == Answer::Solved as u32);
        world.apply(&out);
    }
    let h = node.health(0);
    let stats = region.change();
    assert_eq!(
        stats.allocations, 0,
        "allocations while answering: {stats:?}"
    );
    assert_eq!(h.received, 400);
    assert_eq!(h.invalid, 8);
    assert_eq!(h.deadline_missed, 4);
    assert!(solved >= 380, "solved {solved}: {h:?}");
}
