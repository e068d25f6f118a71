//! The planner node on arbitrary bytes laid over a stream of `SensorFrame`s (every field,
//! counts, version, sequence, clock and publisher included) and missed deadlines: every input
//! gets one plan frame with defined codes and finite values, a solved plan within the
//! acceleration limits, a safe stop that never accelerates; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rocmpc_core::{Obstacle, Settings};
use rocmpc_shm_bridge::frame::{
    scene, Answer, AxisFrame, ForecastFrame, ObstacleFrame, PlanFrame, Refusal, SensorFrame,
    FRAME_OBSTACLES,
};
use rocmpc_shm_bridge::node::{NodeSettings, PlannerNode};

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
    let mut node =
        PlannerNode::new(Settings::paper(), NodeSettings::for_period(25_000_000)).unwrap();
    let limits = Settings::<f64>::paper().longitudinal_limits;
    // The control in force before each answer: a stop ramps down from it at the jerk limit.
    let mut applied = 0.0f64;
    for _ in 0..4 {
        let source = u128::from(b.u32() % 3);
        let now = b.u64();
        let mut out = PlanFrame::default();
        if b.u32() % 8 == 0 {
            node.deadline_missed(now, &mut out);
        } else {
            let mut f = SensorFrame {
                version: b.u32() % 3,
                obstacle_count: b.u32() % 12,
                sequence: b.u64() % 8,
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
                    forecast: ForecastFrame::default(),
                };
                // Some obstacles with a forecast of arbitrary values.
                if b.u32() % 2 == 1 {
                    o.forecast.given = b.u32() % 3;
                    let fc = &mut o.forecast;
                    for x in
                        fc.s.iter_mut()
                            .chain(&mut fc.d)
                            .chain(&mut fc.length)
                            .chain(&mut fc.width)
                    {
                        *x = b.f64();
                    }
                }
            }
            // The validation alone must be total too.
            let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
            let _ = scene(&f, &mut buf);
            node.answer(&f, source, now, &mut out);
        }
        let answer = Answer::from_code(out.answer).expect("a defined answer code");
        assert!(
            Refusal::from_code(out.reason).is_some(),
            "undefined refusal code"
        );
        for x in out.trajectory.iter().flatten().chain([&out.a_s, &out.a_d]) {
            assert!(x.is_finite(), "non-finite plan frame: {out:?}");
        }
        // A continued plan is the last solved one, checked against this frame's limits.
        if matches!(answer, Answer::Solved | Answer::Continued) {
            assert!(out.a_s >= limits.a_min - 1e-6 && out.a_s <= limits.a_max + 1e-6);
        } else {
            // A stop never raises the command: it ramps down from the control in force (at
            // the jerk limit, so briefly still positive after an accelerating plan). Only a
            // host creeping backwards (validation allows -1 m/s) is pushed forward, exactly
            // to a standstill.
            let stops = out.trajectory[0][1].abs() < 1e-9;
            assert!(
                out.a_s <= applied.max(0.0) + 1e-9 || stops,
                "a safe stop that accelerates beyond {applied}: {out:?}"
            );
        }
        applied = out.a_s;
    }
    let h = node.health(0);
    assert_eq!(
        h.received + h.deadline_missed,
        h.published,
        "an input without its answer"
    );
});
