//! Validation of what perception hands the planner, with typed errors that name the field.
//!
//! A planner in a car receives whatever perception sends; it must answer every input with a
//! plan or one of these errors, never a panic or a NaN.

use crate::model::{CurvatureProfile, Dimensions, Forecast, Obstacle, Scene, CURVATURE_POINTS};
use crate::real::Real;
use core::fmt;

/// A quantity of an obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObstacleField {
    /// Length of the footprint.
    Length,
    /// Width of the footprint.
    Width,
    /// Longitudinal position.
    S,
    /// Longitudinal speed.
    Vs,
    /// Lateral position.
    D,
    /// Lateral speed.
    Vd,
}

/// The input field an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `Scene::ego.s.p`.
    EgoS,
    /// `Scene::ego.s.v`.
    EgoVs,
    /// `Scene::ego.d.p`.
    EgoD,
    /// `Scene::ego.d.v`.
    EgoVd,
    /// `Scene::road.lanes`.
    RoadLanes,
    /// `Scene::road.lane_width`.
    RoadLaneWidth,
    /// `Scene::road.curvature`.
    RoadCurvature,
    /// `Scene::road.curvature_ahead.len`: more points than the profile holds.
    RoadCurvaturePoints,
    /// A distance of `Scene::road.curvature_ahead`: each beyond the one before (the first
    /// beyond the host), up to 1 km.
    RoadCurvatureDistance,
    /// A curvature of `Scene::road.curvature_ahead`.
    RoadCurvatureAhead,
    /// `Scene::target.lane`.
    TargetLane,
    /// `Scene::target.speed`.
    TargetSpeed,
    /// `applied.a_s` of [`Planner::reset_from`](crate::planner::Planner::reset_from).
    AppliedAs,
    /// `applied.a_d` of [`Planner::reset_from`](crate::planner::Planner::reset_from).
    AppliedAd,
    /// A field of `Scene::obstacles[index]`.
    Obstacle {
        /// Position in the slice.
        index: u8,
        /// Which quantity.
        field: ObstacleField,
    },
}

/// Why an input was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputError {
    /// The field is NaN or infinite.
    NonFinite(Field),
    /// The field is finite but outside its physical range (see [`Field`] and the limits in
    /// [`validate`]).
    OutOfRange(Field),
    /// More obstacles than the planner's capacity `M`.
    TooManyObstacles {
        /// Obstacles given.
        given: usize,
        /// Capacity.
        capacity: usize,
    },
    /// The road is not wider than the host.
    RoadTooNarrow,
    /// The host's centre is off the road (a footprint partly over an edge is still planned
    /// for: that is when a plan back is needed most).
    EgoOffRoad,
    /// The obstacle's footprint already intersects the host's.
    ObstacleOverlapsHost {
        /// Position in the slice.
        index: u8,
    },
    /// `time` did not increase since the previous call.
    TimeNotIncreasing,
}

impl Field {
    /// What the planner accepts for this field: the closed range and its unit. For the
    /// integer fields, the range of the count (`RoadLanes`) or "a lane of the road"
    /// (`TargetLane`: 0 to lanes - 1, given as the widest, 0 to 7).
    pub const fn range(self) -> (f64, f64, &'static str) {
        match self {
            Field::EgoS => (-MAX_POSITION, MAX_POSITION, "m"),
            // A stopped car's measured speed jitters about zero; only clear reversing is
            // refused.
            Field::EgoVs => (-1.0, MAX_SPEED, "m/s"),
            Field::EgoD => (-MAX_LATERAL, MAX_LATERAL, "m"),
            Field::EgoVd => (-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED, "m/s"),
            Field::RoadLanes => (1.0, 8.0, "lanes"),
            Field::RoadLaneWidth => (0.5, 10.0, "m"),
            Field::RoadCurvature => (-MAX_CURVATURE, MAX_CURVATURE, "1/m"),
            Field::RoadCurvaturePoints => (0.0, CURVATURE_POINTS as f64, "points"),
            Field::RoadCurvatureDistance => (0.0, MAX_AHEAD, "m, increasing"),
            Field::RoadCurvatureAhead => (-MAX_CURVATURE, MAX_CURVATURE, "1/m"),
            Field::TargetLane => (0.0, 7.0, "(a lane of the road)"),
            Field::TargetSpeed => (0.0, MAX_SPEED, "m/s"),
            Field::AppliedAs | Field::AppliedAd => (-MAX_APPLIED, MAX_APPLIED, "m/s^2"),
            Field::Obstacle { field, .. } => match field {
                // Sizes must be positive: a zero-size obstacle would vanish from the box.
                ObstacleField::Length | ObstacleField::Width => (0.1, MAX_SIZE, "m"),
                ObstacleField::S => (-MAX_POSITION, MAX_POSITION, "m"),
                ObstacleField::Vs => (-MAX_SPEED, MAX_SPEED, "m/s"),
                ObstacleField::D => (-MAX_LATERAL, MAX_LATERAL, "m"),
                ObstacleField::Vd => (-MAX_LATERAL_SPEED, MAX_LATERAL_SPEED, "m/s"),
            },
        }
    }
}

/// True when `forecast` can stand for its obstacle over a horizon of `n` steps: at least `n`
/// points on each axis, every one finite and within the ranges of an obstacle's position
/// ([`ObstacleField::S`], [`ObstacleField::D`]); its extent empty, or at least `n` points
/// on each axis, every one finite, not negative and no larger than an obstacle may be
/// ([`ObstacleField::Length`]). O(n).
pub fn forecast_usable<T: Real>(forecast: &Forecast<'_, T>, n: usize) -> bool {
    let within = |x: T, limit: f64| x.is_finite() && x.abs() <= T::lit(limit);
    let extent = |e: &[T]| {
        e.is_empty()
            || e.get(..n)
                .is_some_and(|e| e.iter().all(|x| within(*x, MAX_SIZE) && *x >= T::zero()))
    };
    match (forecast.s.get(..n), forecast.d.get(..n)) {
        (Some(s), Some(d)) => {
            s.iter().all(|x| within(*x, MAX_POSITION))
                && d.iter().all(|x| within(*x, MAX_LATERAL))
                && extent(forecast.length)
                && extent(forecast.width)
        }
        _ => false,
    }
}

/// The field as the scene spells it (`ego.s.v`, `obstacles[2].size.length`).
impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Field::EgoS => "ego.s.p",
            Field::EgoVs => "ego.s.v",
            Field::EgoD => "ego.d.p",
            Field::EgoVd => "ego.d.v",
            Field::RoadLanes => "road.lanes",
            Field::RoadLaneWidth => "road.lane_width",
            Field::RoadCurvature => "road.curvature",
            Field::RoadCurvaturePoints => "road.curvature_ahead.len",
            Field::RoadCurvatureDistance => "road.curvature_ahead.distance",
            Field::RoadCurvatureAhead => "road.curvature_ahead.curvature",
            Field::TargetLane => "target.lane",
            Field::TargetSpeed => "target.speed",
            Field::AppliedAs => "applied.a_s",
            Field::AppliedAd => "applied.a_d",
            Field::Obstacle { index, field } => {
                let q = match field {
                    ObstacleField::Length => "size.length",
                    ObstacleField::Width => "size.width",
                    ObstacleField::S => "s.p",
                    ObstacleField::Vs => "s.v",
                    ObstacleField::D => "d.p",
                    ObstacleField::Vd => "d.v",
                };
                return write!(f, "obstacles[{index}].{q}");
            }
        };
        f.write_str(name)
    }
}

impl core::error::Error for InputError {}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::NonFinite(field) => write!(f, "{field} is NaN or infinite"),
            InputError::OutOfRange(field) => {
                let (lo, hi, unit) = field.range();
                match field {
                    Field::TargetLane => write!(f, "{field}: expected a lane of the road"),
                    _ => write!(f, "{field}: expected {lo} to {hi} {unit}"),
                }
            }
            InputError::TooManyObstacles { given, capacity } => {
                write!(f, "{given} obstacles given, capacity is {capacity}")
            }
            InputError::RoadTooNarrow => write!(f, "road is not wider than the host"),
            InputError::EgoOffRoad => write!(f, "host centre is off the road"),
            InputError::ObstacleOverlapsHost { index } => {
                write!(f, "obstacle {index} already overlaps the host")
            }
            InputError::TimeNotIncreasing => write!(f, "time did not increase"),
        }
    }
}

/// Largest speed accepted anywhere, m/s (360 km/h): beyond it a value is a sensor fault.
const MAX_SPEED: f64 = 100.0;
/// Largest vehicle dimension accepted, m.
const MAX_SIZE: f64 = 30.0;
/// Largest |position| accepted, m: keeps f32 resolution under a centimetre.
const MAX_POSITION: f64 = 1.0e5;
/// Largest |curvature| accepted, 1/m: a 10 m radius, tighter than any road a planner for
/// lanes is for.
const MAX_CURVATURE: f64 = 0.1;
/// Farthest point of a curvature profile accepted, m: twice what a horizon of 5 s covers at
/// the largest speed.
const MAX_AHEAD: f64 = 1000.0;
/// Largest |lateral position| accepted, m (a road of 8 lanes of 10 m, with room).
const MAX_LATERAL: f64 = 100.0;
/// Largest |lateral speed| accepted, m/s.
const MAX_LATERAL_SPEED: f64 = 20.0;
/// Largest |acceleration| `reset_from` accepts as the control in force, m/s^2 (2 g).
pub(crate) const MAX_APPLIED: f64 = 20.0;

/// `x` against [`Field::range`].
pub(crate) fn check_field<T: Real>(x: T, field: Field) -> Result<(), InputError> {
    if !x.is_finite() {
        return Err(InputError::NonFinite(field));
    }
    let (lo, hi, _) = field.range();
    if x < T::lit(lo) || x > T::lit(hi) {
        return Err(InputError::OutOfRange(field));
    }
    Ok(())
}

/// Check a scene against the capacity `capacity` and the host's footprint. The first problem
/// found is returned; checks run in the order of the fields in [`Field`].
///
/// # Errors
/// Every variant of [`InputError`] except `TimeNotIncreasing`, which the planner checks
/// against its own memory.
pub fn validate<T: Real>(
    scene: &Scene<'_, T>,
    host: &Dimensions<T>,
    capacity: usize,
) -> Result<(), InputError> {
    validate_scene(scene, host, capacity)?;
    for (i, o) in scene.obstacles.iter().enumerate() {
        validate_obstacle(o, i as u8)?;
        check_clear_of_host(scene, host, o, i as u8)?;
    }
    Ok(())
}

/// Everything [`validate`] checks but the obstacles' own fields and placement: ego, road,
/// target and the obstacle count. A scene failing these is refused whatever its
/// obstacles (one bad track is held; a bad ego state or road is not).
pub(crate) fn validate_scene<T: Real>(
    scene: &Scene<'_, T>,
    host: &Dimensions<T>,
    capacity: usize,
) -> Result<(), InputError> {
    check_field(scene.ego.s.p, Field::EgoS)?;
    check_field(scene.ego.s.v, Field::EgoVs)?;
    check_field(scene.ego.d.p, Field::EgoD)?;
    check_field(scene.ego.d.v, Field::EgoVd)?;
    let road = &scene.road;
    let (lo, hi, _) = Field::RoadLanes.range();
    if f64::from(road.lanes) < lo || f64::from(road.lanes) > hi {
        return Err(InputError::OutOfRange(Field::RoadLanes));
    }
    check_field(road.lane_width, Field::RoadLaneWidth)?;
    check_field(road.curvature, Field::RoadCurvature)?;
    check_profile(&road.curvature_ahead)?;
    if scene.target.lane >= road.lanes {
        return Err(InputError::OutOfRange(Field::TargetLane));
    }
    check_field(scene.target.speed, Field::TargetSpeed)?;
    if road.width() <= host.width {
        return Err(InputError::RoadTooNarrow);
    }
    if scene.ego.d.p < T::zero() || scene.ego.d.p > road.width() {
        return Err(InputError::EgoOffRoad);
    }
    if scene.obstacles.len() > capacity {
        return Err(InputError::TooManyObstacles {
            given: scene.obstacles.len(),
            capacity,
        });
    }
    Ok(())
}

/// The curvature profile: no more points than it holds, distances finite and increasing
/// from the host, curvatures in range. O([`CURVATURE_POINTS`]).
fn check_profile<T: Real>(p: &CurvatureProfile<T>) -> Result<(), InputError> {
    if usize::from(p.len) > CURVATURE_POINTS {
        return Err(InputError::OutOfRange(Field::RoadCurvaturePoints));
    }
    let mut before = T::zero();
    for i in 0..usize::from(p.len) {
        check_field(p.distance[i], Field::RoadCurvatureDistance)?;
        if p.distance[i] <= before {
            return Err(InputError::OutOfRange(Field::RoadCurvatureDistance));
        }
        before = p.distance[i];
        check_field(p.curvature[i], Field::RoadCurvatureAhead)?;
    }
    Ok(())
}

/// The field checks of one obstacle (`index` names it in the error).
pub(crate) fn validate_obstacle<T: Real>(o: &Obstacle<T>, index: u8) -> Result<(), InputError> {
    let f = |field| Field::Obstacle { index, field };
    check_field(o.size.length, f(ObstacleField::Length))?;
    check_field(o.size.width, f(ObstacleField::Width))?;
    check_field(o.s.p, f(ObstacleField::S))?;
    check_field(o.s.v, f(ObstacleField::Vs))?;
    check_field(o.d.p, f(ObstacleField::D))?;
    check_field(o.d.v, f(ObstacleField::Vd))
}

/// [`InputError::ObstacleOverlapsHost`] when obstacle `index`, `o`, overlaps the host's
/// footprint now.
pub(crate) fn check_clear_of_host<T: Real>(
    scene: &Scene<'_, T>,
    host: &Dimensions<T>,
    o: &Obstacle<T>,
    index: u8,
) -> Result<(), InputError> {
    let half = T::lit(0.5);
    let ds = (o.s.p - scene.ego.s.p).abs();
    let dd = (o.d.p - scene.ego.d.p).abs();
    if ds < half * (o.size.length + host.length) && dd < half * (o.size.width + host.width) {
        return Err(InputError::ObstacleOverlapsHost { index });
    }
    Ok(())
}
