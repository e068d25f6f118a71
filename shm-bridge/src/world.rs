//! Perception's stand-in: a shipped scenario replayed in real time, closed over the plans the
//! node sends back, and the faults a test asks it to inject.
//!
//! The obstacles move as the host simulator moves them (`rocmpc_host::sim::obstacle_at`) at
//! the wall-clock time since start; the host integrates eq. 1 under the control of the newest
//! plan received (none yet: it holds its speed). Timestamps are the monotonic time the frame
//! is measured, so jitter in the sender is jitter in the data, as in a car.

use crate::frame::{
    AxisFrame, ForecastFrame, ObstacleFrame, PlanFrame, SensorFrame, FRAME_OBSTACLES, FRAME_VERSION,
};
use rocmpc_core::{AxisState, Control, EgoState};
use rocmpc_host::scenario::{Class, Scenario};
use rocmpc_host::sim::{obstacle_at, road_and_target};
use std::str::FromStr;

/// A fault injected into one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// A wrong layout version.
    Version,
    /// An obstacle count beyond capacity.
    Count,
    /// A NaN in the host's speed.
    Nan,
    /// A timestamp 100 ms before the previous frame's.
    ClockBack,
    /// Sent 100 ms after it was measured (a lagging pipeline).
    Stale,
    /// The frame repeated (same sequence) right after it.
    Duplicate,
    /// Fifty extra frames sent back to back after it.
    Burst,
}

/// `frame:kind`, e.g. `120:nan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    /// Frame index (0 = first frame sent).
    pub frame: u64,
    /// What to do to it.
    pub kind: FaultKind,
}

impl FromStr for Fault {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected =
            "FRAME:KIND with KIND one of version, count, nan, clock-back, stale, duplicate, burst";
        let (frame, kind) = s
            .split_once(':')
            .ok_or_else(|| format!("fault {s:?}: expected {expected}"))?;
        let frame = frame.parse().map_err(|_| {
            format!("fault {s:?}: frame {frame:?} is not a frame index; expected {expected}")
        })?;
        let kind = match kind {
            "version" => FaultKind::Version,
            "count" => FaultKind::Count,
            "nan" => FaultKind::Nan,
            "clock-back" => FaultKind::ClockBack,
            "stale" => FaultKind::Stale,
            "duplicate" => FaultKind::Duplicate,
            "burst" => FaultKind::Burst,
            _ => {
                return Err(format!(
                    "fault {s:?}: unknown kind {kind:?}; expected {expected}"
                ))
            }
        };
        Ok(Fault { frame, kind })
    }
}

/// Frames a burst adds.
pub const BURST: u64 = 50;

/// The simulated world perception measures.
#[derive(Debug, Clone)]
pub struct World {
    scenario: Scenario,
    ego: EgoState<f64>,
    control: Control<f64>,
    /// Seconds since start.
    time: f64,
}

impl World {
    /// The scenario at time 0: the host in its lane at its cruise speed.
    pub fn new(scenario: Scenario) -> Self {
        let (road, target) = road_and_target(&scenario, 0.0);
        let ego = EgoState {
            s: AxisState {
                p: 0.0,
                v: target.speed,
            },
            d: AxisState {
                p: road.lane_centre(target.lane),
                v: 0.0,
            },
        };
        World {
            scenario,
            ego,
            control: Control::default(),
            time: 0.0,
        }
    }

    /// Apply a plan's control from now on. Non-finite controls are ignored (held).
    pub fn apply(&mut self, plan: &PlanFrame) {
        if plan.a_s.is_finite() && plan.a_d.is_finite() {
            self.control = Control {
                a_s: plan.a_s,
                a_d: plan.a_d,
            };
        }
    }

    /// Advance to `time` seconds since start under the control in force; the host does not
    /// reverse.
    pub fn advance_to(&mut self, time: f64) {
        let dt = time - self.time;
        if dt > 0.0 {
            self.ego = self.ego.step(self.control, dt);
            if self.ego.s.v < 0.0 {
                self.ego.s.v = 0.0;
            }
            self.time = time;
        }
    }

    /// The host's state now.
    pub fn ego(&self) -> EgoState<f64> {
        self.ego
    }

    /// Measure the world into a loaned frame, in place.
    pub fn measure(&self, sequence: u64, timestamp_ns: u64, f: &mut SensorFrame) {
        let (road, target) = road_and_target(&self.scenario, self.ego.s.p);
        f.version = FRAME_VERSION;
        f.sequence = sequence;
        f.timestamp_ns = timestamp_ns;
        f.ego_s = AxisFrame {
            p: self.ego.s.p,
            v: self.ego.s.v,
        };
        f.ego_d = AxisFrame {
            p: self.ego.d.p,
            v: self.ego.d.v,
        };
        f.lanes = u32::from(road.lanes);
        f.target_lane = u32::from(target.lane);
        f.lane_width = road.lane_width;
        f.curvature = road.curvature;
        let ahead = &road.curvature_ahead;
        f.curvature_points = u32::from(ahead.len);
        f.curvature_distance = ahead.distance;
        f.curvature_ahead = ahead.curvature;
        f.target_speed = target.speed;
        let n = self.scenario.obstacles.len().min(FRAME_OBSTACLES);
        f.obstacle_count = n as u32;
        for (i, slot) in f.obstacles.iter_mut().enumerate() {
            *slot = if i < n {
                let o = obstacle_at(&self.scenario, i, self.time);
                ObstacleFrame {
                    id: o.id,
                    class: class_code(self.scenario.obstacles[i].class),
                    length: o.size.length,
                    width: o.size.width,
                    s: AxisFrame { p: o.s.p, v: o.s.v },
                    d: AxisFrame { p: o.d.p, v: o.d.v },
                    // The scenarios' vehicles keep constant velocity: the planner's own
                    // prediction.
                    forecast: ForecastFrame::default(),
                }
            } else {
                ObstacleFrame::default()
            };
        }
    }
}

/// Apply a layout fault to a frame already measured (clock faults need the sender's clock
/// and are applied by the sender).
pub fn corrupt(kind: FaultKind, f: &mut SensorFrame) {
    match kind {
        FaultKind::Version => f.version = FRAME_VERSION + 1,
        FaultKind::Count => f.obstacle_count = FRAME_OBSTACLES as u32 + 1,
        FaultKind::Nan => f.ego_s.v = f64::NAN,
        _ => {}
    }
}

fn class_code(c: Option<Class>) -> u32 {
    match c {
        None => 0,
        Some(Class::PassengerCar) => 1,
        Some(Class::Sedan) => 2,
        Some(Class::Van) => 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_refuse_nonsense_by_name() {
        assert_eq!(
            "12:nan".parse::<Fault>(),
            Ok(Fault {
                frame: 12,
                kind: FaultKind::Nan
            })
        );
        let e = "x:nan".parse::<Fault>().unwrap_err();
        assert!(e.contains("not a frame index"), "{e}");
        let e = "3:melt".parse::<Fault>().unwrap_err();
        assert!(e.contains("unknown kind \"melt\""), "{e}");
    }

    #[test]
    fn the_world_measures_the_scenario_and_follows_the_plan() {
        let sc = rocmpc_host::scenario::resolve("s1-stationary-van").expect("shipped");
        let mut w = World::new(sc);
        let mut f = SensorFrame::default();
        w.measure(0, 1, &mut f);
        assert_eq!(f.obstacle_count, 1);
        assert_eq!(f.ego_s.p, 0.0);
        let v0 = f.ego_s.v;
        w.apply(&PlanFrame {
            a_s: -2.0,
            ..PlanFrame::default()
        });
        w.advance_to(1.0);
        assert!((w.ego().s.v - (v0 - 2.0)).abs() < 1e-12);
    }
}
