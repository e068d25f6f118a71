//! Sensor and plan frames.

use iceoryx2::prelude::ZeroCopySend;
use rocmpc_core::{
    AxisState, CurvatureProfile, Dimensions, EgoState, Forecast, Obstacle, Road, Scene, Target,
    CURVATURE_POINTS,
};

/// Frame layout version; a frame of another version is refused (2: the curvature ahead;
/// 3: the obstacles' forecasts).
pub const FRAME_VERSION: u32 = 3;
/// Obstacles a sensor frame carries at most.
pub const FRAME_OBSTACLES: usize = 8;
/// Horizon of a plan frame.
pub const FRAME_HORIZON: usize = 20;

/// One axis' position and velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct AxisFrame {
    /// Position, m.
    pub p: f64,
    /// Velocity, m/s.
    pub v: f64,
}

/// A prediction module's forecast of one obstacle over the planner's steps 1..=
/// [`FRAME_HORIZON`] (the core's [`Forecast`]): its centre, and the extent of the region it
/// may occupy (below the obstacle's size, 0 included: its size).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct ForecastFrame {
    /// 1: the forecast is given and replaces constant velocity; 0: constant velocity.
    pub given: u32,
    /// Centre along the road at steps 1..=20, m.
    pub s: [f64; FRAME_HORIZON],
    /// Centre across the road at steps 1..=20, m.
    pub d: [f64; FRAME_HORIZON],
    /// Extent along the road at steps 1..=20, m.
    pub length: [f64; FRAME_HORIZON],
    /// Extent across the road at steps 1..=20, m.
    pub width: [f64; FRAME_HORIZON],
}

/// An obstacle as perception reports it.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct ObstacleFrame {
    /// Track id.
    pub id: u32,
    /// Vehicle class as perception labels it (0 unknown, 1 car, 2 sedan, 3 van); informative.
    pub class: u32,
    /// Footprint, m.
    pub length: f64,
    /// Footprint, m.
    pub width: f64,
    /// Along the road.
    pub s: AxisFrame,
    /// Across the road.
    pub d: AxisFrame,
    /// The prediction module's forecast, if `forecast.given` is 1.
    pub forecast: ForecastFrame,
}

/// What perception publishes every cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct SensorFrame {
    /// Must be [`FRAME_VERSION`].
    pub version: u32,
    /// Obstacles used in `obstacles`.
    pub obstacle_count: u32,
    /// Increases by one per frame.
    pub sequence: u64,
    /// Monotonic time of the measurement, ns.
    pub timestamp_ns: u64,
    /// Host state along and across the road.
    pub ego_s: AxisFrame,
    /// Host state across the road.
    pub ego_d: AxisFrame,
    /// Road: lanes, target lane.
    pub lanes: u32,
    /// Lane to keep.
    pub target_lane: u32,
    /// Lane width, m.
    pub lane_width: f64,
    /// Curvature at the host, 1/m, positive turning left.
    pub curvature: f64,
    /// Points of the curvature ahead in use, at most [`CURVATURE_POINTS`].
    pub curvature_points: u32,
    /// Distances of those points ahead of the host along the road, m, increasing.
    pub curvature_distance: [f64; CURVATURE_POINTS],
    /// Curvature at those points, 1/m; linear in between and from the host's.
    pub curvature_ahead: [f64; CURVATURE_POINTS],
    /// Cruise speed, m/s.
    pub target_speed: f64,
    /// Obstacles.
    pub obstacles: [ObstacleFrame; FRAME_OBSTACLES],
}

/// Why a sensor frame was refused before planning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// `version` is not [`FRAME_VERSION`].
    Version(u32),
    /// `obstacle_count` is beyond [`FRAME_OBSTACLES`].
    ObstacleCount(u32),
    /// `lanes` or `target_lane` does not fit a `u8` lane index.
    Lanes(u32),
}

/// The planner's view of a valid frame: the scene (time in seconds) over the frame's
/// obstacles, converted into `buf`. Field-level checks (NaN, ranges, overlap) are the core's
/// `InputError`s, reported when the scene is planned.
///
/// # Errors
/// [`FrameError`] for a frame the core cannot even be shown.
pub fn scene<'a>(
    f: &SensorFrame,
    buf: &'a mut [Obstacle<f64>; FRAME_OBSTACLES],
) -> Result<Scene<'a, f64>, FrameError> {
    if f.version != FRAME_VERSION {
        return Err(FrameError::Version(f.version));
    }
    let n = f.obstacle_count as usize;
    if n > FRAME_OBSTACLES {
        return Err(FrameError::ObstacleCount(f.obstacle_count));
    }
    let (Ok(lanes), Ok(target_lane)) = (u8::try_from(f.lanes), u8::try_from(f.target_lane)) else {
        return Err(FrameError::Lanes(f.lanes.max(f.target_lane)));
    };
    for (o, src) in buf.iter_mut().zip(&f.obstacles).take(n) {
        *o = Obstacle {
            id: src.id,
            size: Dimensions {
                length: src.length,
                width: src.width,
            },
            s: AxisState {
                p: src.s.p,
                v: src.s.v,
            },
            d: AxisState {
                p: src.d.p,
                v: src.d.v,
            },
        };
    }
    Ok(Scene {
        time_ns: f.timestamp_ns,
        ego: EgoState {
            s: AxisState {
                p: f.ego_s.p,
                v: f.ego_s.v,
            },
            d: AxisState {
                p: f.ego_d.p,
                v: f.ego_d.v,
            },
        },
        road: Road {
            lanes,
            lane_width: f.lane_width,
            curvature: f.curvature,
            curvature_ahead: CurvatureProfile {
                distance: f.curvature_distance,
                curvature: f.curvature_ahead,
                // More than the profile holds is refused by the planner, naming the field.
                len: u8::try_from(f.curvature_points).unwrap_or(u8::MAX),
            },
        },
        target: Target {
            lane: target_lane,
            speed: f.target_speed,
        },
        obstacles: &buf[..n.min(FRAME_OBSTACLES)],
    })
}

/// The forecasts a valid frame gives (obstacles `0..obstacle_count` whose
/// `forecast.given` is not 0), borrowed from the frame into `buf`. A forecast the core
/// cannot use (a NaN, out of range) is the core's to refuse: it predicts that obstacle at
/// constant velocity and flags the plan ([`FLAG_DEGRADED`]). O(obstacles).
pub fn forecasts<'a, 'b>(
    f: &'a SensorFrame,
    buf: &'b mut [Forecast<'a, f64>; FRAME_OBSTACLES],
) -> &'b [Forecast<'a, f64>] {
    let mut used = 0;
    let n = (f.obstacle_count as usize).min(FRAME_OBSTACLES);
    for o in f.obstacles.iter().take(n) {
        if o.forecast.given != 0 {
            if let Some(slot) = buf.get_mut(used) {
                *slot = Forecast {
                    id: o.id,
                    s: &o.forecast.s,
                    d: &o.forecast.d,
                    length: &o.forecast.length,
                    width: &o.forecast.width,
                };
                used += 1;
            }
        }
    }
    &buf[..used]
}

/// What a plan frame is: an optimal plan, or a safe plan and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Answer {
    /// The core planner solved the frame.
    Solved = 0,
    /// The core planner answered with its marked minimal-risk fallback (no feasible QP).
    Fallback = 1,
    /// The frame was refused (see [`Refusal`]); the plan is the safe stop.
    Refused = 2,
    /// No frame arrived within the deadline; the plan is the safe stop. `sequence` is the
    /// last frame received.
    DeadlineMissed = 3,
    /// The frame was older than the node's maximum age; the plan is the safe stop.
    Stale = 4,
    /// No feasible QP; the core planner continued its last optimal plan, still clear.
    Continued = 5,
}

impl Answer {
    /// From the wire code; `None` for a code no node writes.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Answer::Solved,
            1 => Answer::Fallback,
            2 => Answer::Refused,
            3 => Answer::DeadlineMissed,
            4 => Answer::Stale,
            5 => Answer::Continued,
            _ => return None,
        })
    }

    /// True when the plan is a safe stop rather than an optimal plan.
    pub fn is_safe_stop(self) -> bool {
        self != Answer::Solved
    }
}

/// Why a frame was refused (the `reason` of a plan frame whose answer is
/// [`Answer::Refused`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Refusal {
    /// Not refused.
    None = 0,
    /// `version` is not [`FRAME_VERSION`].
    Version = 1,
    /// `obstacle_count` is beyond [`FRAME_OBSTACLES`].
    ObstacleCount = 2,
    /// `lanes` or `target_lane` out of range.
    Lanes = 3,
    /// `sequence` not above the last one from the same publisher (duplicate or reordered).
    Sequence = 4,
    /// `timestamp_ns` not above the last frame's: the sender's clock went backwards.
    ClockBackwards = 5,
    /// `timestamp_ns` later than the node's clock: a clock that runs ahead.
    ClockAhead = 6,
    /// The core refused the scene (a NaN, a value out of range, an overlap...).
    Input = 7,
}

impl Refusal {
    /// From the wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Refusal::None,
            1 => Refusal::Version,
            2 => Refusal::ObstacleCount,
            3 => Refusal::Lanes,
            4 => Refusal::Sequence,
            5 => Refusal::ClockBackwards,
            6 => Refusal::ClockAhead,
            7 => Refusal::Input,
            _ => return None,
        })
    }
}

impl From<FrameError> for Refusal {
    fn from(e: FrameError) -> Self {
        match e {
            FrameError::Version(_) => Refusal::Version,
            FrameError::ObstacleCount(_) => Refusal::ObstacleCount,
            FrameError::Lanes(_) => Refusal::Lanes,
        }
    }
}

/// `flags` bit: the planner's memory was reset before this plan (first frame, or after a
/// safe stop), so the plan does not continue the previous one.
pub const FLAG_FRESH: u32 = 1;
/// `flags` bit: planning took longer than the node's budget.
pub const FLAG_LATE: u32 = 2;
/// `flags` bit: an obstacle of the frame had a bad field and was planned around its last
/// valid track (`rocmpc_core::planner::HOLD_STEPS`), or its forecast was refused and it was
/// predicted at constant velocity: degraded, not refused.
pub const FLAG_DEGRADED: u32 = 4;

/// What the planner node publishes for every sensor frame it receives, and for every
/// deadline it misses.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct PlanFrame {
    /// `sequence` of the sensor frame answered (for a missed deadline: the last one received).
    pub sequence: u64,
    /// `timestamp_ns` of the sensor frame answered.
    pub sensor_timestamp_ns: u64,
    /// Monotonic time the node took the frame, ns.
    pub received_ns: u64,
    /// Monotonic time the plan was published, ns.
    pub published_ns: u64,
    /// Control to apply, m/s^2.
    pub a_s: f64,
    /// Control to apply, m/s^2.
    pub a_d: f64,
    /// An [`Answer`] code.
    pub answer: u32,
    /// A [`Refusal`] code.
    pub reason: u32,
    /// [`FLAG_FRESH`], [`FLAG_LATE`], [`FLAG_DEGRADED`].
    pub flags: u32,
    /// 0 cruise, 1 steer, 2 brake.
    pub decision: u32,
    /// Axis QPs solved.
    pub qps: u32,
    /// Active-set changes, summed over the QPs.
    pub iterations: u32,
    /// Largest active-set changes of one QP.
    pub max_iterations: u32,
    /// Planning time, ns (saturating).
    pub planning_ns: u32,
    /// Predicted host states (s, vs, d, vd) at steps 1..=N.
    pub trajectory: [[f64; 4]; FRAME_HORIZON],
}

/// What the planner node publishes once a second: its counters since it started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct HealthFrame {
    /// Monotonic time, ns.
    pub published_ns: u64,
    /// Sensor frames taken from the subscriber.
    pub received: u64,
    /// Plan frames published (answers and deadline stops).
    pub published: u64,
    /// Sequence numbers skipped (frames lost before the node: dropped or overflowed).
    pub gaps: u64,
    /// Frames refused for their sequence (duplicate or reordered).
    pub out_of_order: u64,
    /// Frames that arrived less than a quarter period after the previous one.
    pub flood: u64,
    /// Plans over the planning budget.
    pub late: u64,
    /// Frames older than the maximum age.
    pub stale: u64,
    /// Frames refused by validation (layout or core input).
    pub invalid: u64,
    /// Frames refused for their clock (backwards or ahead).
    pub clock_faults: u64,
    /// Deadlines missed (one per deadline period without a frame).
    pub deadline_missed: u64,
    /// Publishers seen (a restarted perception is a new one).
    pub sources: u64,
    /// Safe stops published.
    pub safe_stops: u64,
    /// Dead iceoryx2 nodes whose resources this node removed.
    pub cleaned_nodes: u64,
    /// Median planning time over the last 1024 plans, ns.
    pub planning_p50_ns: u64,
    /// Largest planning time since start, ns.
    pub planning_max_ns: u64,
    /// Deadline slack of a frame: the deadline less the time since the frame before, ns
    /// (negative when the deadline was missed first). Median over the last 1024 frames.
    pub slack_p50_ns: i64,
    /// Its 1st percentile over the last 1024 frames: how close the stream runs to the
    /// deadline.
    pub slack_p01_ns: i64,
    /// Its smallest over the last 1024 frames.
    pub slack_window_min_ns: i64,
    /// Its smallest since start.
    pub slack_min_ns: i64,
    /// Frames waiting when the node became ready, discarded unanswered: they were sent
    /// before there was a node to answer them (answered late, they were stale safe stops).
    pub skipped_at_start: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> SensorFrame {
        let mut f = SensorFrame {
            version: FRAME_VERSION,
            obstacle_count: 1,
            sequence: 7,
            timestamp_ns: 2_500_000_000,
            ego_s: AxisFrame { p: 0.0, v: 22.0 },
            ego_d: AxisFrame { p: 1.5, v: 0.0 },
            lanes: 2,
            target_lane: 0,
            lane_width: 3.0,
            curvature: 0.0,
            target_speed: 22.0,
            ..SensorFrame::default()
        };
        f.obstacles[0] = ObstacleFrame {
            id: 3,
            class: 3,
            length: 4.57,
            width: 1.84,
            s: AxisFrame { p: 80.0, v: 0.0 },
            d: AxisFrame { p: 1.5, v: 0.0 },
            forecast: ForecastFrame::default(),
        };
        f
    }

    #[test]
    fn a_valid_frame_becomes_the_scene_it_describes() {
        let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
        let f = frame();
        let sc = scene(&f, &mut buf).expect("valid");
        assert_eq!(sc.time_ns, 2_500_000_000);
        assert_eq!(sc.obstacles.len(), 1);
        assert_eq!(sc.obstacles[0].id, 3);
        assert_eq!(sc.road.lanes, 2);
    }

    #[test]
    fn the_given_forecasts_of_the_frames_obstacles_are_handed_on() {
        let mut f = frame();
        let mut buf = [Forecast::centre(0, &[], &[]); FRAME_OBSTACLES];
        assert!(forecasts(&f, &mut buf).is_empty(), "none given");
        f.obstacles[0].forecast.given = 1;
        f.obstacles[0].forecast.s[19] = 99.0;
        f.obstacles[0].forecast.width[3] = 2.5;
        // A forecast on a slot past `obstacle_count` is not an obstacle's.
        f.obstacles[1].forecast.given = 1;
        let mut buf = [Forecast::centre(0, &[], &[]); FRAME_OBSTACLES];
        let fc = forecasts(&f, &mut buf);
        assert_eq!(fc.len(), 1);
        assert_eq!(fc[0].id, 3);
        assert_eq!((fc[0].s.len(), fc[0].s[19]), (FRAME_HORIZON, 99.0));
        assert_eq!(fc[0].width[3], 2.5);
    }

    #[test]
    fn corrupted_frames_are_refused_by_cause() {
        let mut buf = [Obstacle::default(); FRAME_OBSTACLES];
        let mut f = frame();
        f.version = 9;
        assert_eq!(scene(&f, &mut buf).err(), Some(FrameError::Version(9)));
        let mut f = frame();
        f.obstacle_count = 9;
        assert_eq!(
            scene(&f, &mut buf).err(),
            Some(FrameError::ObstacleCount(9))
        );
        let mut f = frame();
        f.lanes = 300;
        assert_eq!(scene(&f, &mut buf).err(), Some(FrameError::Lanes(300)));
    }
}
