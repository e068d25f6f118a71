//! Validation of what perception hands the planner, with typed errors that name the field.
//!
//! A planner in a car receives whatever perception sends; it must answer every input with a
//! plan or one of these errors, never a panic or a NaN.

use crate::model::{Dimensions, Obstacle, Scene};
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

impl core::error::Error for InputError {}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::NonFinite(field) => write!(f, "{field:?} is NaN or infinite"),
            InputError::OutOfRange(field) => write!(f, "{field:?} is out of its physical range"),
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

pub(crate) fn check_range<T: Real>(x: T, lo: f64, hi: f64, field: Field) -> Result<(), InputError> {
    if !x.finite() {
        return Err(InputError::NonFinite(field));
    }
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
    check_range(scene.ego.s.p, -MAX_POSITION, MAX_POSITION, Field::EgoS)?;
    // A stopped car's measured speed jitters about zero; only clear reversing is refused.
    check_range(scene.ego.s.v, -1.0, MAX_SPEED, Field::EgoVs)?;
    check_range(scene.ego.d.p, -100.0, 100.0, Field::EgoD)?;
    check_range(scene.ego.d.v, -20.0, 20.0, Field::EgoVd)?;
    let road = &scene.road;
    if road.lanes == 0 || road.lanes > 8 {
        return Err(InputError::OutOfRange(Field::RoadLanes));
    }
    check_range(road.lane_width, 0.5, 10.0, Field::RoadLaneWidth)?;
    check_range(road.curvature, -0.1, 0.1, Field::RoadCurvature)?;
    if scene.target.lane >= road.lanes {
        return Err(InputError::OutOfRange(Field::TargetLane));
    }
    check_range(scene.target.speed, 0.0, MAX_SPEED, Field::TargetSpeed)?;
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

/// The field checks of one obstacle (`index` names it in the error).
pub(crate) fn validate_obstacle<T: Real>(o: &Obstacle<T>, index: u8) -> Result<(), InputError> {
    let f = |field| Field::Obstacle { index, field };
    // Sizes must be positive: a zero-size obstacle would vanish from the box.
    check_range(o.size.length, 0.1, MAX_SIZE, f(ObstacleField::Length))?;
    check_range(o.size.width, 0.1, MAX_SIZE, f(ObstacleField::Width))?;
    check_range(o.s.p, -MAX_POSITION, MAX_POSITION, f(ObstacleField::S))?;
    check_range(o.s.v, -MAX_SPEED, MAX_SPEED, f(ObstacleField::Vs))?;
    check_range(o.d.p, -100.0, 100.0, f(ObstacleField::D))?;
    check_range(o.d.v, -20.0, 20.0, f(ObstacleField::Vd))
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
