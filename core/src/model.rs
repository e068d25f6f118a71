//! The vehicle model of eq. 1-3 and the things the planner reasons about: the host, the
//! obstacles and the road, all in a road-aligned frame.
//!
//! `s` runs along the road's reference line and `d` across it, positive to the left, with
//! `d = 0` on the right road edge. On a straight road this is the paper's Cartesian (x, y); on a
//! curved road the same double integrator holds in (s, d), and the curvature enters only through
//! the centripetal acceleration (see [`Road::curvature`]). The host crate converts to Cartesian.

use crate::real::Real;

/// Length and width of a vehicle's rectangular footprint, in metres.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dimensions<T> {
    /// Bumper to bumper, along `s`.
    pub length: T,
    /// Side to side, along `d`.
    pub width: T,
}

/// The vehicle classes of the paper's simulations (Fig. 8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleClass {
    /// Passenger car.
    PassengerCar,
    /// Luxury sedan.
    Sedan,
    /// Commercial van.
    Van,
}

impl VehicleClass {
    /// Footprint of the class. The paper took sizes from CarSim; these are the public
    /// parameter sets NOTES.md lists (4.30 x 1.67, 4.51 x 1.61, 4.57 x 1.84 m).
    pub fn dimensions<T: Real>(self) -> Dimensions<T> {
        let (l, w) = match self {
            VehicleClass::PassengerCar => (4.30, 1.67),
            VehicleClass::Sedan => (4.51, 1.61),
            VehicleClass::Van => (4.57, 1.84),
        };
        Dimensions {
            length: T::lit(l),
            width: T::lit(w),
        }
    }
}

/// State of one axis of the double integrator: position and velocity.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AxisState<T> {
    /// Position, m.
    pub p: T,
    /// Velocity, m/s.
    pub v: T,
}

impl<T: Real> AxisState<T> {
    /// One step of eq. 2 for one axis: the rows of `A_d`, `B_d` that belong to it, with the
    /// double-integrator `B_d` (NOTES.md corrects the paper's typo).
    #[inline]
    pub fn step(self, a: T, ts: T) -> Self {
        AxisState {
            p: self.p + ts * self.v + T::lit(0.5) * ts * ts * a,
            v: self.v + ts * a,
        }
    }
}

/// The host vehicle's state `X = [s, v_s, d, v_d]` (eq. 1, in the road frame).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EgoState<T> {
    /// Longitudinal position and speed.
    pub s: AxisState<T>,
    /// Lateral position (from the right road edge) and lateral speed.
    pub d: AxisState<T>,
}

impl<T: Real> EgoState<T> {
    /// Apply the control `U = [a_s, a_d]` for one sampling period (eq. 2).
    pub fn step(self, u: Control<T>, ts: T) -> Self {
        EgoState {
            s: self.s.step(u.a_s, ts),
            d: self.d.step(u.a_d, ts),
        }
    }
}

/// The control `U = [a_s, a_d]`: accelerations along and across the road, m/s^2.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Control<T> {
    /// Longitudinal acceleration (negative brakes).
    pub a_s: T,
    /// Lateral acceleration in the road frame (positive to the left).
    pub a_d: T,
}

/// An obstacle vehicle as perception reports it, in the road frame. The planner predicts it
/// with the constant-velocity model of section 2.3.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Obstacle<T> {
    /// Track identity, stable across cycles; the planner keeps its pass side per id.
    pub id: u32,
    /// Footprint.
    pub size: Dimensions<T>,
    /// Centre position and velocity along the road.
    pub s: AxisState<T>,
    /// Centre position and velocity across the road.
    pub d: AxisState<T>,
}

impl<T: Real> Obstacle<T> {
    /// Centre after `t` seconds under the constant-velocity model.
    #[inline]
    pub fn predict(&self, t: T) -> (T, T) {
        (self.s.p + self.s.v * t, self.d.p + self.d.v * t)
    }
}

/// What a prediction module forecasts for one obstacle: its centre in the road frame at the
/// planner's steps `1..=N` (the times `time_ns + k ts` of the scene), used in place of the
/// constant-velocity model of section 2.3 for the obstacle's tube (the set the box keeps the
/// host out of). The planner reads the first `N` points of each slice; the obstacle's present
/// state still decides which vehicles are followed and the time to collision.
///
/// The extent (`length`, `width`) is the size of the region the obstacle occupies along and
/// across the road at each step: its footprint as it turns into a lane change (a 4.5 m car
/// at a 5 degree heading is 2.2 m wide across the road, not 1.8 m) grown by the forecast's
/// uncertainty. The tube at step `k` is built on it in place of the present size. A forecast
/// never shrinks the footprint the track measures: a value below the obstacle's
/// [`Obstacle::size`] (0 included) stands for that size, and empty slices for the present
/// size at every step. The safety margins stay those of the present size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forecast<'a, T> {
    /// The [`Obstacle::id`] it is for.
    pub id: u32,
    /// Centre along the road at steps `1..=N`, m.
    pub s: &'a [T],
    /// Centre across the road at steps `1..=N`, m.
    pub d: &'a [T],
    /// Extent along the road at steps `1..=N`, m; empty: the present length.
    pub length: &'a [T],
    /// Extent across the road at steps `1..=N`, m; empty: the present width.
    pub width: &'a [T],
}

impl<T> Forecast<'_, T> {
    /// A forecast of the centre only, the obstacle keeping its present size.
    pub fn centre<'a>(id: u32, s: &'a [T], d: &'a [T]) -> Forecast<'a, T> {
        Forecast {
            id,
            s,
            d,
            length: &[],
            width: &[],
        }
    }
}

/// Points a [`CurvatureProfile`] holds at most.
pub const CURVATURE_POINTS: usize = 4;

/// The road's curvature ahead of the host, as a map's electronic horizon gives it (ADASIS
/// curvature spots) or a camera's lane model sampled along the road: points at increasing
/// distances ahead, between which (and from the host's [`Road::curvature`] at distance 0)
/// the curvature changes linearly, as along a clothoid; beyond the last it holds. A highway
/// goes from straight to a curve through such a transition within the 100-150 m a horizon
/// covers. Capacity is fixed ([`CURVATURE_POINTS`]) so that a scene stays `Copy` and its
/// size known to the firmware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvatureProfile<T> {
    /// Distance of each point ahead of the host along the road, m, increasing.
    pub distance: [T; CURVATURE_POINTS],
    /// Curvature there, 1/m, positive when the road turns left.
    pub curvature: [T; CURVATURE_POINTS],
    /// Points in use, from the first; 0: the curvature at the host holds over the horizon.
    pub len: u8,
}

impl<T: Real> Default for CurvatureProfile<T> {
    /// No points: the curvature at the host holds (an arc or a straight).
    fn default() -> Self {
        CurvatureProfile {
            distance: [T::zero(); CURVATURE_POINTS],
            curvature: [T::zero(); CURVATURE_POINTS],
            len: 0,
        }
    }
}

impl<T: Real> CurvatureProfile<T> {
    /// The profile through `points`, `(distance ahead, curvature)`; `None` when there are
    /// more than [`CURVATURE_POINTS`] (the planner checks the values themselves).
    pub fn from_points(points: &[(T, T)]) -> Option<Self> {
        if points.len() > CURVATURE_POINTS {
            return None;
        }
        let mut p = CurvatureProfile::default();
        for (i, (ds, kappa)) in points.iter().enumerate() {
            p.distance[i] = *ds;
            p.curvature[i] = *kappa;
        }
        p.len = points.len() as u8;
        Some(p)
    }
}

/// The road: lanes of equal width between two edges, and its curvature at the host and ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road<T> {
    /// Number of lanes, counted from the right edge (lane 0).
    pub lanes: u8,
    /// Width of each lane, m.
    pub lane_width: T,
    /// Curvature of the reference line at the host, 1/m, positive when the road turns left.
    /// In the road frame it adds the centripetal acceleration `v_s^2 * curvature` to what
    /// the passenger feels laterally, so the lateral acceleration limit is shifted by it.
    pub curvature: T,
    /// The curvature ahead ([`Road::curvature_at`]); none: `curvature` holds.
    pub curvature_ahead: CurvatureProfile<T>,
}

impl<T: Real> Road<T> {
    /// Total width between the edges.
    #[inline]
    pub fn width(&self) -> T {
        T::from_int(u32::from(self.lanes)) * self.lane_width
    }

    /// Lateral position of the centre of `lane`.
    #[inline]
    pub fn lane_centre(&self, lane: u8) -> T {
        (T::from_int(u32::from(lane)) + T::lit(0.5)) * self.lane_width
    }

    /// Curvature `ds` metres ahead of the host, 1/m: the profile's, linear between its
    /// points. O([`CURVATURE_POINTS`]).
    pub fn curvature_at(&self, ds: T) -> T {
        let p = &self.curvature_ahead;
        let (mut d0, mut k0) = (T::zero(), self.curvature);
        for i in 0..usize::from(p.len).min(CURVATURE_POINTS) {
            let (d1, k1) = (p.distance[i], p.curvature[i]);
            if ds <= d1 {
                // Validated distances increase, so the span is positive.
                let w = ((ds - d0) / (d1 - d0)).max(T::zero()).min(T::one());
                return k0 + (k1 - k0) * w;
            }
            (d0, k0) = (d1, k1);
        }
        k0
    }
}

/// What the host wants when nothing is in the way: its lane and its speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target<T> {
    /// Lane to keep and return to.
    pub lane: u8,
    /// Cruise speed, m/s.
    pub speed: T,
}

/// Everything one planning cycle sees.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a, T> {
    /// Monotonic time of the measurement, ns (any epoch: uptime, say). Must increase from call
    /// to call. An integer so that it keeps its resolution however long the clock has run
    /// (584 years); the planner computes only differences of it in `T`.
    pub time_ns: u64,
    /// Host state.
    pub ego: EgoState<T>,
    /// Road geometry.
    pub road: Road<T>,
    /// Lane and speed to hold.
    pub target: Target<T>,
    /// Obstacles present, at most the planner's capacity `M`.
    pub obstacles: &'a [Obstacle<T>],
}

/// `seconds` as nanoseconds of [`Scene::time_ns`], rounded to nearest, for a caller whose
/// clock counts seconds (a simulation, a log). Saturates: negative and NaN give 0. Not for
/// the planning path of f32 firmware (it computes in `f64`).
pub fn nanoseconds(seconds: f64) -> u64 {
    libm::round(seconds * 1e9) as u64
}

/// Conversion between scalars: perception often runs in f64, an ECU's planner in f32.
pub trait Cast<U> {
    /// The same value in scalar `U` (rounded to nearest when narrowing).
    fn cast(&self) -> U;
}

impl<T: Real, U: Real> Cast<AxisState<U>> for AxisState<T> {
    fn cast(&self) -> AxisState<U> {
        AxisState {
            p: U::lit(self.p.to_f64()),
            v: U::lit(self.v.to_f64()),
        }
    }
}

impl<T: Real, U: Real> Cast<EgoState<U>> for EgoState<T> {
    fn cast(&self) -> EgoState<U> {
        EgoState {
            s: self.s.cast(),
            d: self.d.cast(),
        }
    }
}

/// One scalar in another precision (rounded to nearest when narrowing).
pub(crate) fn cast_real<T: Real, U: Real>(x: T) -> U {
    U::lit(x.to_f64())
}

impl<T: Real, U: Real> Cast<Dimensions<U>> for Dimensions<T> {
    fn cast(&self) -> Dimensions<U> {
        Dimensions {
            length: cast_real(self.length),
            width: cast_real(self.width),
        }
    }
}

impl<T: Real, U: Real> Cast<Obstacle<U>> for Obstacle<T> {
    fn cast(&self) -> Obstacle<U> {
        Obstacle {
            id: self.id,
            size: self.size.cast(),
            s: self.s.cast(),
            d: self.d.cast(),
        }
    }
}

impl<T: Real, U: Real> Cast<Control<U>> for Control<T> {
    fn cast(&self) -> Control<U> {
        Control {
            a_s: cast_real(self.a_s),
            a_d: cast_real(self.a_d),
        }
    }
}

impl<T: Real, U: Real> Cast<CurvatureProfile<U>> for CurvatureProfile<T> {
    fn cast(&self) -> CurvatureProfile<U> {
        CurvatureProfile {
            distance: self.distance.map(cast_real),
            curvature: self.curvature.map(cast_real),
            len: self.len,
        }
    }
}

impl<T: Real, U: Real> Cast<Road<U>> for Road<T> {
    fn cast(&self) -> Road<U> {
        Road {
            lanes: self.lanes,
            lane_width: U::lit(self.lane_width.to_f64()),
            curvature: U::lit(self.curvature.to_f64()),
            curvature_ahead: self.curvature_ahead.cast(),
        }
    }
}

impl<T: Real, U: Real> Cast<Target<U>> for Target<T> {
    fn cast(&self) -> Target<U> {
        Target {
            lane: self.lane,
            speed: U::lit(self.speed.to_f64()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{validate, Field, InputError};

    fn road(points: &[(f64, f64)]) -> Road<f64> {
        Road {
            lanes: 2,
            lane_width: 3.5,
            curvature: 0.001,
            curvature_ahead: CurvatureProfile::from_points(points).unwrap(),
        }
    }

    #[test]
    fn the_curvature_ahead_is_linear_between_points_and_holds_beyond_the_last() {
        // An arc of 0.001 for 40 m, a clothoid to 0.011 at 100 m, then the tighter arc.
        let r = road(&[(40.0, 0.001), (100.0, 0.011)]);
        assert_eq!(r.curvature_at(0.0), 0.001);
        assert_eq!(r.curvature_at(20.0), 0.001);
        assert!((r.curvature_at(70.0) - 0.006).abs() < 1e-12);
        assert_eq!(r.curvature_at(100.0), 0.011);
        assert_eq!(r.curvature_at(500.0), 0.011);
        // No points: the curvature at the host holds.
        assert_eq!(road(&[]).curvature_at(300.0), 0.001);
        assert!(CurvatureProfile::<f64>::from_points(&[(1.0, 0.0); 5]).is_none());
    }

    #[test]
    fn a_bad_curvature_profile_is_refused_naming_what_is_wrong() {
        let ego = EgoState {
            s: AxisState { p: 0.0, v: 20.0 },
            d: AxisState { p: 1.75, v: 0.0 },
        };
        let host = Dimensions {
            length: 4.3,
            width: 1.8,
        };
        let refused = |r: Road<f64>| {
            let scene = Scene {
                time_ns: 0,
                ego,
                road: r,
                target: Target {
                    lane: 0,
                    speed: 20.0,
                },
                obstacles: &[],
            };
            validate(&scene, &host, 4).err()
        };
        assert_eq!(refused(road(&[(40.0, 0.001), (100.0, 0.011)])), None);
        let mut r = road(&[(40.0, 0.001)]);
        r.curvature_ahead.len = 5;
        assert_eq!(
            refused(r),
            Some(InputError::OutOfRange(Field::RoadCurvaturePoints))
        );
        for points in [[(40.0, 0.0), (40.0, 0.01)], [(0.0, 0.0), (40.0, 0.01)]] {
            assert_eq!(
                refused(road(&points)),
                Some(InputError::OutOfRange(Field::RoadCurvatureDistance)),
                "{points:?}"
            );
        }
        assert_eq!(
            refused(road(&[(f64::NAN, 0.0)])),
            Some(InputError::NonFinite(Field::RoadCurvatureDistance))
        );
        assert_eq!(
            refused(road(&[(40.0, 0.2)])),
            Some(InputError::OutOfRange(Field::RoadCurvatureAhead))
        );
        // Points past `len` are not read.
        let mut r = road(&[(40.0, 0.001)]);
        r.curvature_ahead.curvature[3] = f64::NAN;
        assert_eq!(refused(r), None);
    }
}
