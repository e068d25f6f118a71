//! The shm sensor-frame validation on arbitrary bytes laid over a `SensorFrame` (every field,
//! counts and version included): a frame error or a scene, and a scene gets a plan or a typed
//! error from the planner, never a panic or a non-finite control.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rocmpc_core::{AxisState, Dimensions, Obstacle, Planner, Real, Rocmpc, Settings};
use rocmpc_shm_bridge::frame::{scene, AxisFrame, ObstacleFrame, SensorFrame, FRAME_OBSTACLES};

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut b = [0u8; K];
        for x in &mut b {
            if let Some((first, rest)) = self.0.split_first() {
                *x = *first;
                self.0 = rest;
            }
        }
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn axis(&mut self) -> AxisFrame {
        AxisFrame {
            p: self.f64(),
            v: self.f64(),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let mut planner = Rocmpc::<f64, 20, FRAME_OBSTACLES>::new(Settings::paper()).unwrap();
    for _ in 0..3 {
        let mut f = SensorFrame {
            version: b.u32() % 3,
            obstacle_count: b.u32() % 12,
            sequence: b.u64(),
            timestamp_ns: b.u64(),
            ego_s: b.axis(),
            ego_d: b.axis(),
            lanes: b.u32() % 300,
            target_lane: b.u32() % 6,
            lane_width: b.f64(),
            curvature: b.f64(),
            target_speed: b.f64(),
            ..SensorFrame::default()
        };
        for o in f.obstacles.iter_mut() {
            *o = ObstacleFrame {
                id: b.u32(),
                class: b.u32(),
                length: b.f64(),
                width: b.f64(),
                s: b.axis(),
                d: b.axis(),
            };
        }
        let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
        let Ok(sc) = scene(&f, &mut buf) else {
            continue;
        };
        if let Ok(plan) = planner.plan(&sc) {
            for (z, u) in plan.states.iter().zip(&plan.inputs) {
                for x in [z.s.p, z.s.v, z.d.p, z.d.v, u.a_s, u.a_d] {
                    assert!(x.finite(), "non-finite plan from a frame");
                }
            }
        }
    }
});
