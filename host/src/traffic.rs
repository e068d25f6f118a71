//! Recorded traffic in the simulator: CommonRoad scenarios replayed around an ego that takes
//! the place of one recorded car, and the measures a planning team reads off such runs.
//!
//! # The insertion
//! Every recorded car with at least 1 s of track, starting at least 2 s before the scenario
//! ends, with its centre on the road, is replaced in turn by the ego. The ego starts from the
//! car's first recorded state and lane, wants the larger of its initial and its mean
//! recorded speed, and drives until the scenario ends. The other vehicles replay their tracks
//! (interpolated linearly between the recorded steps) and do not react. The planner sees the
//! nearest [`CAPACITY`] vehicles within 150 m ahead and 60 m behind, every `Ts`.
//!
//! # Who is at fault
//! At the first contact of the footprints the run ends and the contact is judged as a
//! planning team would (the ego answers for the space ahead and beside it):
//! - at fault: it ran into a vehicle ahead; it sideswiped one (its own lateral motion closed
//!   the gap); it changed lanes within the last 3 s and was hit from behind in the new lane
//!   (cut in); or it was rear-ended within 3 s of braking harder than 3 m/s^2 without a
//!   vehicle ahead that required it;
//! - not at fault: rear-ended, or struck from the side, while holding its lane without such
//!   braking.
//!
//! Braking is *required* by a vehicle ahead when one in the ego's path (its footprint
//! overlapping the ego's laterally now or within 1 s at constant lateral speed) needs it: the
//! deceleration that cancels the closing speed within the bumper gap less 1 m,
//! `c^2 / (2 (gap - 1))`, is at least 3 m/s^2, or the vehicle is itself braking harder than
//! 3 m/s^2 within a 2 s headway.

use crate::comfort::{score, Comfort, Factors};
use crate::commonroad::{CommonRoad, ReadError};
use crate::geometry::{clearance, Footprint, ReferenceLine};
use crate::plant::{Bicycle, Linear, PlantKind, Reference};
use crate::road_frame::{FrameError, RoadFrame};
use crate::scenario::CAPACITY;
use crate::sim::{Controller, Percentiles, DT, RECORD_EVERY};
use rocmpc_core::planner::{PlanStatus, Planner, Settings};
use rocmpc_core::{
    nanoseconds, AxisState, CurvatureProfile, Dimensions, EgoState, EnumeratedMpc, Forecast,
    Obstacle, Road, Rocmpc, Scene, Target, CURVATURE_POINTS,
};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Horizon of the planners in the benchmark (the paper's N = 20).
pub const HORIZON: usize = 20;
/// What the planner sees ahead and behind, m.
pub const SEE_AHEAD: f64 = 150.0;
/// What the planner sees behind, m.
pub const SEE_BEHIND: f64 = 60.0;
/// Braking harder than this needs a reason ahead, m/s^2.
pub const HARD_BRAKING: f64 = 3.0;
/// What braking must exceed [`HARD_BRAKING`] by to count, m/s^2: the planner brakes at
/// exactly 3 m/s^2 where a margin gives way (`comfortable_braking`), and its solver meets
/// that bound to within 1e-9 relative, which is rounding, not harder braking; the bicycle
/// plant's body, commanded that, reads up to 3.02 m/s^2 (its tracking and tyres: recorded
/// US-101-3, car 399: passing its braking lead from 0.2 s behind, held behind it by the box
/// until the lateral move clears it; the recorded driver braked at 3.6 m/s^2 on average
/// there), which is the plant, not harder braking either. 0.05 m/s^2 covers both and is a
/// sixtieth of the threshold.
pub const HARD_BRAKING_ROUNDING: f64 = 0.05;
/// How far back a collision looks for a lane change or unjustified braking, s.
pub const LOOK_BACK: f64 = 3.0;

/// A recorded vehicle in the road frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Recorded id.
    pub id: u32,
    /// CommonRoad type.
    pub kind: String,
    /// Footprint.
    pub size: Dimensions<f64>,
    /// Time of the first state, s.
    pub t0: f64,
    /// Time between states, s.
    pub dt: f64,
    /// `(s, d)` states in the road frame, one per recorded step.
    pub states: Vec<(AxisState<f64>, AxisState<f64>)>,
    /// Recorded heading relative to the road, rad, per step.
    pub headings: Vec<f64>,
}

impl Track {
    /// Time of the last state, s.
    pub fn end(&self) -> f64 {
        self.t0 + self.dt * (self.states.len().saturating_sub(1)) as f64
    }

    /// The vehicle at time `t` (linear interpolation between recorded states), or `None`
    /// outside its track.
    pub fn at(&self, t: f64) -> Option<Obstacle<f64>> {
        let x = (t - self.t0) / self.dt;
        let last = self.states.len().checked_sub(1)?;
        if !(-1e-9..=last as f64 + 1e-9).contains(&x) {
            return None;
        }
        let i = (x.floor().max(0.0) as usize).min(last);
        let j = (i + 1).min(last);
        let w = (x - i as f64).clamp(0.0, 1.0);
        let lerp = |a: AxisState<f64>, b: AxisState<f64>| AxisState {
            p: a.p + w * (b.p - a.p),
            v: a.v + w * (b.v - a.v),
        };
        let (s, d) = (
            lerp(self.states[i].0, self.states[j].0),
            lerp(self.states[i].1, self.states[j].1),
        );
        Some(Obstacle {
            id: self.id,
            size: self.size,
            s,
            d,
        })
    }

    /// Recorded heading relative to the road at `t` (nearest earlier step), rad.
    pub fn heading_at(&self, t: f64) -> f64 {
        let i = ((t - self.t0) / self.dt).floor().max(0.0) as usize;
        self.headings
            .get(i.min(self.headings.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    }

    /// Longitudinal acceleration at `t` from the recorded speeds, m/s^2: the speed change
    /// over the recorded second around `t` (NGSIM speeds are noisy step to step).
    pub fn accel_at(&self, t: f64) -> f64 {
        let n = self.states.len();
        if n < 2 {
            return 0.0;
        }
        let at = |x: f64| (((x - self.t0) / self.dt).round().max(0.0) as usize).min(n - 1);
        let (i, j) = (at(t - 0.5), at(t + 0.5));
        if j <= i {
            return 0.0;
        }
        (self.states[j].0.v - self.states[i].0.v) / ((j - i) as f64 * self.dt)
    }
}

/// A recorded scenario in the road frame.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Scenario name (`benchmarkID`).
    pub name: String,
    /// File it came from.
    pub file: String,
    /// The road.
    pub frame: RoadFrame,
    /// Every dynamic obstacle.
    pub tracks: Vec<Track>,
    /// Last recorded time, s.
    pub end: f64,
}

/// A scenario that cannot enter the benchmark.
#[derive(Debug, thiserror::Error)]
pub enum TrafficError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// No road could be built.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// A planner refused its settings.
    #[error("{0}")]
    Settings(String),
}

impl Recording {
    /// Read a CommonRoad file and project its traffic into the road frame.
    ///
    /// # Errors
    /// [`TrafficError`] naming the file and the element or what is missing.
    pub fn load(path: &Path) -> Result<Self, TrafficError> {
        let cr = CommonRoad::load(path)?;
        Self::new(&cr, &path.display().to_string())
    }

    /// Project a parsed scenario.
    ///
    /// # Errors
    /// [`TrafficError::Frame`] when no road can be built.
    pub fn new(cr: &CommonRoad, file: &str) -> Result<Self, TrafficError> {
        let frame = RoadFrame::new(cr)?;
        let tracks: Vec<Track> = cr
            .obstacles
            .iter()
            .map(|o| Track {
                id: o.id as u32,
                kind: o.kind.clone(),
                size: Dimensions {
                    length: o.length,
                    width: o.width,
                },
                t0: f64::from(o.states[0].step) * cr.dt,
                dt: cr.dt,
                states: o
                    .states
                    .iter()
                    .map(|st| {
                        let (s, d) = frame.project(st.x, st.y);
                        let (vs, vd) = frame.velocity(st.x, st.y, st.orientation, st.velocity);
                        (AxisState { p: s, v: vs }, AxisState { p: d, v: vd })
                    })
                    .collect(),
                headings: o
                    .states
                    .iter()
                    .map(|st| {
                        let (s, _) = frame.project(st.x, st.y);
                        let rel = st.orientation - frame.heading_at(s);
                        rel.sin().atan2(rel.cos())
                    })
                    .collect(),
            })
            .collect();
        let end = tracks.iter().map(Track::end).fold(0.0, f64::max);
        Ok(Recording {
            name: cr.name.clone(),
            file: file.to_owned(),
            frame,
            tracks,
            end,
        })
    }

    /// Indices of the tracks the ego may replace (see the module doc).
    pub fn insertions(&self) -> Vec<usize> {
        (0..self.tracks.len())
            .filter(|&i| {
                let t = &self.tracks[i];
                let d = t.states[0].1.p;
                t.kind == "car"
                    && t.end() - t.t0 >= 1.0 - 1e-9
                    && t.t0 <= self.end - 2.0 + 1e-9
                    && d > 0.0
                    && d < self.frame.width()
            })
            .collect()
    }

    /// The road the planner sees at `s`: the curvature there and at [`CURVATURE_POINTS`]
    /// points spread evenly over the `ahead` metres the horizon covers, as a map's horizon
    /// gives them.
    pub fn road_at(&self, s: f64, ahead: f64) -> Road<f64> {
        let kappa = |s: f64| self.frame.curvature_at(s).clamp(-0.1, 0.1);
        let mut profile = CurvatureProfile::default();
        for i in 0..CURVATURE_POINTS {
            let ds = ahead * (i + 1) as f64 / CURVATURE_POINTS as f64;
            profile.distance[i] = ds;
            profile.curvature[i] = kappa(s + ds);
        }
        profile.len = CURVATURE_POINTS as u8;
        Road {
            lanes: self.frame.lanes,
            lane_width: self.frame.lane_width,
            curvature: kappa(s),
            curvature_ahead: profile,
        }
    }
}

/// How a collision came about, and who answers for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CollisionKind {
    /// At fault: the ego ran into a vehicle ahead.
    RanIntoVehicleAhead,
    /// At fault: the ego's own lateral motion closed the gap to a vehicle beside it.
    Sideswiped,
    /// At fault: the ego changed lanes within the last 3 s and was hit from behind there.
    CutIn,
    /// At fault: rear-ended within 3 s of braking harder than 3 m/s^2 with no reason ahead.
    BrakedWithoutReason,
    /// Not at fault: hit from behind while holding its lane without such braking.
    RearEnded,
    /// Not at fault: struck from the side by a vehicle moving into it.
    StruckFromSide,
}

impl CollisionKind {
    /// Whether the ego answers for it.
    pub fn at_fault(self) -> bool {
        !matches!(
            self,
            CollisionKind::RearEnded | CollisionKind::StruckFromSide
        )
    }
}

/// One 40 Hz sample of the ego, as the classifier needs it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EgoSample {
    /// Time, s.
    pub t: f64,
    /// Road-frame state.
    pub s: f64,
    /// Road-frame state.
    pub d: f64,
    /// Road-frame state.
    pub vs: f64,
    /// Road-frame state.
    pub vd: f64,
    /// Longitudinal acceleration felt, m/s^2.
    pub ax: f64,
    /// Lateral acceleration felt, m/s^2.
    pub ay: f64,
    /// Braking harder than [`HARD_BRAKING`].
    pub hard_braking: bool,
    /// ... and a vehicle ahead required it.
    pub required: bool,
}

/// The deceleration the vehicles ahead in the ego's path ask for, m/s^2 (see the module
/// doc), and the smallest time headway to one of them, s.
pub fn demand_ahead(
    ego: &EgoState<f64>,
    host: &Dimensions<f64>,
    others: &[(Obstacle<f64>, f64)],
) -> (f64, f64) {
    let (mut need, mut headway) = (0.0f64, f64::INFINITY);
    for (o, accel) in others {
        let gap = o.s.p - ego.s.p - 0.5 * (o.size.length + host.length);
        if o.s.p <= ego.s.p || gap > SEE_AHEAD {
            continue;
        }
        let half = 0.5 * (o.size.width + host.width);
        let in_path = |dt: f64| ((o.d.p + o.d.v * dt) - (ego.d.p + ego.d.v * dt)).abs() < half;
        if !(in_path(0.0) || in_path(1.0)) {
            continue;
        }
        if in_path(0.0) && ego.s.v > 1.0 {
            headway = headway.min(gap.max(0.0) / ego.s.v);
        }
        let room = (gap - 1.0).max(0.1);
        let closing = ego.s.v - o.s.v;
        if closing > 0.0 {
            need = need.max(closing * closing / (2.0 * room));
        }
        // A braking lead: stop within the room plus the lead's own stopping distance.
        if *accel < -0.5 {
            let lead_stop = o.s.v.max(0.0).powi(2) / (2.0 * -accel);
            need = need.max(ego.s.v.max(0.0).powi(2) / (2.0 * (room + lead_stop)));
        }
    }
    (need, headway)
}

/// Judge a contact between the ego (`history`'s last sample, footprint `host`) and `other`.
pub fn classify(
    history: &[EgoSample],
    host: &Dimensions<f64>,
    other: &Obstacle<f64>,
    lane_width: f64,
) -> CollisionKind {
    let Some(now) = history.last() else {
        return CollisionKind::RearEnded;
    };
    let gap_s = (other.s.p - now.s).abs() - 0.5 * (other.size.length + host.length);
    let gap_d = (other.d.p - now.d).abs() - 0.5 * (other.size.width + host.width);
    let recent: Vec<&EgoSample> = history
        .iter()
        .filter(|h| h.t >= now.t - LOOK_BACK - 1e-9)
        .collect();
    if gap_d < gap_s {
        // Longitudinal contact: the lateral overlap came first.
        if other.s.p > now.s {
            return CollisionKind::RanIntoVehicleAhead;
        }
        let lane = |d: f64| (d / lane_width).floor();
        let changed = recent.first().is_some_and(|h| lane(h.d) != lane(now.d));
        if changed {
            return CollisionKind::CutIn;
        }
        if recent.iter().any(|h| h.hard_braking && !h.required) {
            return CollisionKind::BrakedWithoutReason;
        }
        return CollisionKind::RearEnded;
    }
    // Lateral contact: whoever moved towards the other.
    let toward = (other.d.p - now.d).signum();
    let ego_in = now.vd * toward;
    let other_in = -other.d.v * toward;
    if ego_in > other_in {
        CollisionKind::Sideswiped
    } else {
        CollisionKind::StruckFromSide
    }
}

/// A contact, as the run records it.
#[derive(Clone, Debug, Serialize)]
pub struct Collision {
    /// Time, s.
    pub t: f64,
    /// The recorded vehicle hit.
    pub other: u32,
    /// How.
    pub kind: CollisionKind,
    /// Whether the ego answers for it.
    pub at_fault: bool,
}

/// An obstacle as traces store it: `(id, length, width, s, v_s, d, v_d)`.
pub type ObstacleRecord = (u32, f64, f64, f64, f64, f64, f64);

/// `o` as traces store it.
pub fn obstacle_record(o: &Obstacle<f64>) -> ObstacleRecord {
    (
        o.id,
        o.size.length,
        o.size.width,
        o.s.p,
        o.s.v,
        o.d.p,
        o.d.v,
    )
}

/// The obstacle a trace stored as `r`.
pub fn obstacle_from_record(r: &ObstacleRecord) -> Obstacle<f64> {
    let &(id, length, width, s, vs, d, vd) = r;
    Obstacle {
        id,
        size: Dimensions { length, width },
        s: AxisState { p: s, v: vs },
        d: AxisState { p: d, v: vd },
    }
}

/// What the planner saw at one step, for traces that reproduce a run.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct SceneRecord {
    /// Planning step.
    pub step: usize,
    /// Scene time, s.
    pub time: f64,
    /// Ego `(s, v_s, d, v_d)`.
    pub ego: [f64; 4],
    /// Road `(lanes, lane width, curvature)` given to the planner.
    pub road: (u8, f64, f64),
    /// The road's curvature ahead given to the planner, `(distance, curvature)` (none in
    /// traces written before the profile).
    #[serde(default)]
    pub curvature_ahead: Vec<(f64, f64)>,
    /// Target `(lane, speed)`.
    pub target: (u8, f64),
    /// Obstacles.
    pub obstacles: Vec<ObstacleRecord>,
    /// `solved` or `fallback`.
    pub status: String,
    /// The control commanded `(a_s, a_d)`.
    pub control: [f64; 2],
}

/// A trace of a run, as `rocmpc traffic` writes it for an at-fault collision.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Trace {
    /// Scenario.
    pub scenario: String,
    /// The recorded car the ego replaced.
    pub replaced: u32,
    /// Controller.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// The ego's footprint `(length, width)`.
    pub host: (f64, f64),
    /// Every planning step's scene up to the collision.
    pub scenes: Vec<SceneRecord>,
}

/// One step of a replayed trace.
#[derive(Clone, Debug)]
pub struct Replayed {
    /// The recorded step.
    pub record: SceneRecord,
    /// What the planner answers now.
    pub plan: Result<rocmpc_core::Plan<f64, HORIZON, CAPACITY>, rocmpc_core::planner::InputError>,
}

/// Feed a trace's scenes, in order, to a fresh planner of `controller` (the memory matters:
/// the same sequence gives the same plans).
///
/// # Errors
/// [`TrafficError::Settings`] when the planner refuses the trace's footprint.
pub fn replay(trace: &Trace, controller: Controller) -> Result<Vec<Replayed>, TrafficError> {
    let host = Dimensions {
        length: trace.host.0,
        width: trace.host.1,
    };
    let mut p = planner(controller, settings_for(host))?;
    let mut out = Vec::with_capacity(trace.scenes.len());
    for r in &trace.scenes {
        let obstacles: Vec<Obstacle<f64>> = r.obstacles.iter().map(obstacle_from_record).collect();
        let scene = Scene {
            time_ns: nanoseconds(r.time),
            ego: EgoState {
                s: AxisState {
                    p: r.ego[0],
                    v: r.ego[1],
                },
                d: AxisState {
                    p: r.ego[2],
                    v: r.ego[3],
                },
            },
            road: Road {
                lanes: r.road.0,
                lane_width: r.road.1,
                curvature: r.road.2,
                curvature_ahead: CurvatureProfile::from_points(&r.curvature_ahead)
                    .unwrap_or_default(),
            },
            target: Target {
                lane: r.target.0,
                speed: r.target.1,
            },
            obstacles: &obstacles,
        };
        out.push(Replayed {
            record: r.clone(),
            plan: p.plan(&scene),
        });
    }
    Ok(out)
}

/// One ego insertion's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct TrafficRun {
    /// Scenario.
    pub scenario: String,
    /// The recorded car the ego replaced.
    pub replaced: u32,
    /// Controller.
    pub controller: Controller,
    /// Plant.
    pub plant: PlantKind,
    /// Planning steps taken.
    pub steps: usize,
    /// Steps that returned the minimal-risk fallback.
    pub fallback_steps: usize,
    /// Steps that continued the last solved plan (no QP solved either).
    pub continued_steps: usize,
    /// The first contact, if any (the run ends there).
    pub collision: Option<Collision>,
    /// The run ended because the planner refused a scene (e.g. the ego left the road).
    pub refused: Option<String>,
    /// Time braking harder than 3 m/s^2 with a vehicle ahead that required it, s.
    pub hard_braking_required_s: f64,
    /// ... without one, s.
    pub hard_braking_unrequired_s: f64,
    /// Smallest clearance between footprints, m (400 Hz).
    pub min_clearance_m: f64,
    /// Smallest time headway to a vehicle ahead in the ego's path, s.
    pub min_headway_s: f64,
    /// Distance the ego covered over the recorded car's track duration, m (`None` when the
    /// run ended before).
    pub distance_m: Option<f64>,
    /// Distance the recorded driver covered over the same time, m.
    pub recorded_distance_m: f64,
    /// Mean ISO 2631-1 Table 2 score (standard mode).
    pub comfort_score: f64,
    /// Largest |lateral acceleration| felt, m/s^2.
    pub max_abs_lateral_accel: f64,
    /// Largest |longitudinal acceleration| felt, m/s^2.
    pub max_abs_longitudinal_accel: f64,
    /// The ego's footprint `(length, width)`.
    pub host: (f64, f64),
    /// Planning time per step, us.
    pub step_us: Percentiles,
    /// Every step's planning time, us (not in `summary.json`).
    #[serde(skip)]
    pub step_times: Vec<f64>,
    /// Ego samples at 40 Hz (not in `summary.json`).
    #[serde(skip)]
    pub samples: Vec<EgoSample>,
    /// Every planning step's scene (not in `summary.json`; written as the trace of an
    /// at-fault collision).
    #[serde(skip)]
    pub scenes: Vec<SceneRecord>,
}

/// Which settings the benchmark's planners use.
pub fn settings_for(host: Dimensions<f64>) -> Settings<f64> {
    let mut s = Settings::paper();
    s.host = host;
    s
}

fn planner(
    controller: Controller,
    settings: Settings<f64>,
) -> Result<Box<dyn Planner<f64, HORIZON, CAPACITY> + Send>, TrafficError> {
    let err = |e: rocmpc_core::planner::SettingsError| TrafficError::Settings(e.to_string());
    Ok(match controller {
        Controller::Rocmpc => {
            Box::new(Rocmpc::<f64, HORIZON, CAPACITY>::new(settings).map_err(err)?)
        }
        Controller::Mpc => {
            Box::new(EnumeratedMpc::<f64, HORIZON, CAPACITY>::new(settings).map_err(err)?)
        }
    })
}

/// The vehicles the planner sees from `ego` at `t`: the nearest within range, at most
/// [`CAPACITY`].
pub fn visible(rec: &Recording, skip: usize, ego: &EgoState<f64>, t: f64) -> Vec<Obstacle<f64>> {
    let mut seen: Vec<(f64, Obstacle<f64>)> = rec
        .tracks
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != skip)
        .filter_map(|(_, tr)| tr.at(t))
        .filter(|o| {
            let ds = o.s.p - ego.s.p;
            (-SEE_BEHIND..=SEE_AHEAD).contains(&ds)
        })
        .map(|o| ((o.s.p - ego.s.p).hypot(o.d.p - ego.d.p), o))
        .collect();
    seen.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.id.cmp(&b.1.id)));
    seen.into_iter().take(CAPACITY).map(|(_, o)| o).collect()
}

/// How the planner predicts the recorded vehicles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Forecasting {
    /// The planner's own: constant velocity from each vehicle's present state.
    ConstantVelocity,
    /// Each vehicle's recorded future at the planner's steps, given as a
    /// [`rocmpc_core::Forecast`]: the ideal prediction (the recorded vehicles do not
    /// react to the ego), what a perfect prediction module would be worth. A vehicle whose
    /// recording ends within the horizon is predicted at constant velocity.
    Recorded,
}

/// Speed below which a recorded heading is differencing noise, m/s (see [`recorded_future`]).
const HEADING_MIN_SPEED: f64 = 5.0;

/// A vehicle's recorded future over the horizon: centre and extent at steps `1..=HORIZON`.
struct RecordedFuture {
    id: u32,
    s: [f64; HORIZON],
    d: [f64; HORIZON],
    length: [f64; HORIZON],
    width: [f64; HORIZON],
}

impl RecordedFuture {
    fn forecast(&self) -> Forecast<'_, f64> {
        Forecast {
            id: self.id,
            s: &self.s,
            d: &self.d,
            length: &self.length,
            width: &self.width,
        }
    }
}

/// The recorded future of each of `obstacles` at steps `1..=HORIZON` from `t`; vehicles
/// whose recording ends within the horizon are left out. The extent is the recorded
/// footprint turned by its recorded heading to the road, measured along and across it
/// (`L |cos h| + W |sin h|`, `L |sin h| + W |cos h|`): a car changing lanes is wider across
/// the road than its width. Below [`HEADING_MIN_SPEED`] the heading is taken as the road's:
/// NGSIM headings come from differenced positions, and in a queue at 2 m/s they swing by
/// 0.1 rad from one 0.1 s step to the next (US-101-4, car 468 at 7.2 s), which a prediction
/// module's filter would not pass on.
fn recorded_future(
    rec: &Recording,
    obstacles: &[Obstacle<f64>],
    t: f64,
    ts: f64,
) -> Vec<RecordedFuture> {
    let mut out = Vec::with_capacity(obstacles.len());
    for o in obstacles {
        let Some(tr) = rec.tracks.iter().find(|tr| tr.id == o.id) else {
            continue;
        };
        let mut f = RecordedFuture {
            id: o.id,
            s: [0.0; HORIZON],
            d: [0.0; HORIZON],
            length: [0.0; HORIZON],
            width: [0.0; HORIZON],
        };
        let (l, w) = (tr.size.length, tr.size.width);
        let whole = (0..HORIZON).all(|k| {
            let tk = t + (k + 1) as f64 * ts;
            match tr.at(tk) {
                Some(x) => {
                    let h = if x.s.v.hypot(x.d.v) >= HEADING_MIN_SPEED {
                        tr.heading_at(tk)
                    } else {
                        0.0
                    };
                    let (sin, cos) = h.sin_cos();
                    f.s[k] = x.s.p;
                    f.d[k] = x.d.p;
                    f.length[k] = l * cos.abs() + w * sin.abs();
                    f.width[k] = l * sin.abs() + w * cos.abs();
                    true
                }
                None => false,
            }
        });
        if whole {
            out.push(f);
        }
    }
    out
}

/// Replace track `car` of `rec` by the ego and drive to the scenario's end, predicting the
/// other vehicles as `forecasting` says.
///
/// # Errors
/// [`TrafficError::Settings`] when the planner refuses the car's footprint.
pub fn run(
    rec: &Recording,
    car: usize,
    controller: Controller,
    plant: PlantKind,
    forecasting: Forecasting,
) -> Result<TrafficRun, TrafficError> {
    let track = &rec.tracks[car];
    let settings = settings_for(track.size);
    let host = settings.host;
    let ts = settings.ts;
    let mut planner = planner(controller, settings)?;
    let (s0, d0) = track.states[0];
    let ego0 = EgoState { s: s0, d: d0 };
    let lane = ((d0.p / rec.frame.lane_width).floor().max(0.0) as u8).min(rec.frame.lanes - 1);
    let mean_speed = track.states.iter().map(|(s, _)| s.v).sum::<f64>() / track.states.len() as f64;
    let target = Target {
        lane,
        speed: s0.v.max(mean_speed).clamp(0.0, 45.0),
    };
    // The plant's Cartesian frame is an arc of the line's mean curvature; the planner gets
    // the local curvature of the profile.
    let frame = ReferenceLine::arc(rec.frame.mean_curvature());
    let mut linear = Linear::new(ego0, frame);
    let mut bicycle = Bicycle::new(ego0, frame, 0.003);
    let output = |lin: &Linear, bic: &Bicycle| match plant {
        PlantKind::Linear => lin.output(),
        PlantKind::Bicycle => bic.output(),
    };
    let sub = (ts / DT).round().max(1.0) as usize;
    let steps = ((rec.end - track.t0) / ts).floor() as usize;
    let mut comfort = Comfort::new(1.0 / DT, crate::plant::VERTICAL_SUBSTEPS, Factors::COMFORT);
    let mut out = TrafficRun {
        scenario: rec.name.clone(),
        replaced: track.id,
        controller,
        plant,
        steps: 0,
        fallback_steps: 0,
        continued_steps: 0,
        collision: None,
        refused: None,
        hard_braking_required_s: 0.0,
        hard_braking_unrequired_s: 0.0,
        min_clearance_m: f64::INFINITY,
        min_headway_s: f64::INFINITY,
        distance_m: None,
        recorded_distance_m: track.states[track.states.len() - 1].0.p - s0.p,
        comfort_score: 0.0,
        max_abs_lateral_accel: 0.0,
        max_abs_longitudinal_accel: 0.0,
        host: (host.length, host.width),
        step_us: Percentiles::default(),
        step_times: Vec::new(),
        samples: Vec::new(),
        scenes: Vec::new(),
    };
    let mut times = Vec::with_capacity(steps);
    let mut score_sum = 0.0;
    let recorded_end = track.end();
    'steps: for step in 0..steps {
        let t = track.t0 + step as f64 * ts;
        let now = output(&linear, &bicycle);
        let obstacles = visible(rec, car, &now.ego, t);
        // The distance the horizon covers at the present speed.
        let ahead = (now.ego.s.v * HORIZON as f64 * ts).max(10.0);
        let road = rec.road_at(now.ego.s.p, ahead);
        let scene = Scene {
            time_ns: nanoseconds(t),
            ego: now.ego,
            road,
            target,
            obstacles: &obstacles,
        };
        // Built before the clock starts: the step time is the planner's alone.
        let future = match forecasting {
            Forecasting::ConstantVelocity => Vec::new(),
            Forecasting::Recorded => recorded_future(rec, &obstacles, t, ts),
        };
        let forecasts: Vec<Forecast<'_, f64>> =
            future.iter().map(RecordedFuture::forecast).collect();
        let t0 = Instant::now();
        let result = planner.plan_forecast(&scene, &forecasts);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        let plan = match result {
            Ok(p) => p,
            Err(e) => {
                out.refused = Some(format!("step {step}: {e}"));
                break;
            }
        };
        out.steps += 1;
        match plan.status {
            PlanStatus::Solved => {}
            PlanStatus::Continued(_) => out.continued_steps += 1,
            PlanStatus::Fallback(_) => out.fallback_steps += 1,
        }
        out.scenes.push(SceneRecord {
            step,
            time: t,
            ego: [now.ego.s.p, now.ego.s.v, now.ego.d.p, now.ego.d.v],
            road: (road.lanes, road.lane_width, road.curvature),
            curvature_ahead: (0..usize::from(road.curvature_ahead.len))
                .map(|i| {
                    let p = &road.curvature_ahead;
                    (p.distance[i], p.curvature[i])
                })
                .collect(),
            target: (target.lane, target.speed),
            obstacles: obstacles.iter().map(obstacle_record).collect(),
            status: format!("{:?}", plan.status).to_lowercase(),
            control: [plan.control.a_s, plan.control.a_d],
        });
        let reference = Reference {
            start: now.ego,
            inputs: &plan.inputs,
            ts,
        };
        for k in 0..sub {
            match plant {
                PlantKind::Linear => linear.step(plan.control, DT),
                PlantKind::Bicycle => bicycle.step(&reference, k as f64 * DT, DT),
            }
            let o = output(&linear, &bicycle);
            let tk = t + (k + 1) as f64 * DT;
            let c = comfort.push(o.ax, o.ay, &o.az);
            out.max_abs_lateral_accel = out.max_abs_lateral_accel.max(o.ay.abs());
            out.max_abs_longitudinal_accel = out.max_abs_longitudinal_accel.max(o.ax.abs());
            if out.distance_m.is_none() && tk >= recorded_end - 1e-9 {
                out.distance_m = Some(o.ego.s.p - s0.p);
            }
            let ego_fp = Footprint {
                x: o.x,
                y: o.y,
                heading: o.heading,
                length: host.length,
                width: host.width,
            };
            let record = (step * sub + k + 1) % RECORD_EVERY == 0;
            let mut others = Vec::new();
            let mut hit = None;
            for (i, tr) in rec.tracks.iter().enumerate() {
                if i == car {
                    continue;
                }
                let Some(ob) = tr.at(tk) else { continue };
                if (ob.s.p - o.ego.s.p).abs() > 40.0 && !record {
                    continue;
                }
                let (ox, oy) = frame.to_xy(ob.s.p, ob.d.p);
                let fp = Footprint {
                    x: ox,
                    y: oy,
                    heading: frame.heading(ob.s.p) + tr.heading_at(tk),
                    length: ob.size.length,
                    width: ob.size.width,
                };
                let gap = clearance(&ego_fp, &fp);
                out.min_clearance_m = out.min_clearance_m.min(gap);
                if gap <= 0.0 && hit.is_none() {
                    hit = Some(ob);
                }
                if record || hit.is_some() {
                    others.push((ob, tr.accel_at(tk)));
                }
            }
            if record || hit.is_some() {
                let (need, headway) = demand_ahead(&o.ego, &host, &others);
                out.min_headway_s = out.min_headway_s.min(headway);
                let hard = o.ax < -(HARD_BRAKING + HARD_BRAKING_ROUNDING);
                let required = need >= HARD_BRAKING;
                if hard {
                    let dt = RECORD_EVERY as f64 * DT;
                    if required {
                        out.hard_braking_required_s += dt;
                    } else {
                        out.hard_braking_unrequired_s += dt;
                    }
                }
                score_sum += f64::from(score(c.a_w));
                out.samples.push(EgoSample {
                    t: tk,
                    s: o.ego.s.p,
                    d: o.ego.d.p,
                    vs: o.ego.s.v,
                    vd: o.ego.d.v,
                    ax: o.ax,
                    ay: o.ay,
                    hard_braking: hard,
                    required,
                });
            }
            if let Some(ob) = hit {
                let kind = classify(&out.samples, &host, &ob, rec.frame.lane_width);
                out.collision = Some(Collision {
                    t: tk,
                    other: ob.id,
                    kind,
                    at_fault: kind.at_fault(),
                });
                break 'steps;
            }
        }
    }
    out.comfort_score = score_sum / out.samples.len().max(1) as f64;
    out.step_us = Percentiles::of(&times);
    out.step_times = times;
    Ok(out)
}
