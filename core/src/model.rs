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
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forecast<'a, T> {
    /// The [`Obstacle::id`] it is for.
    pub id: u32,
    /// Centre along the road at steps `1..=N`, m.
    pub s: &'a [T],
    /// Centre across the road at steps `1..=N`, m.
    pub d: &'a [T],
}

/// The road: lanes of equal width between two edges, and its curvature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road<T> {
    /// Number of lanes, counted from the right edge (lane 0).
    pub lanes: u8,
    /// Width of each lane, m.
    pub lane_width: T,
    /// Curvature of the reference line, 1/m, positive when the road turns left. In the road
    /// frame it adds the centripetal acceleration `v_s^2 * curvature` to what the passenger
    /// feels laterally, so the lateral acceleration limit is shifted by it.
    pub curvature: T,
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

impl<T: Real, U: Real> Cast<Road<U>> for Road<T> {
    fn cast(&self) -> Road<U> {
        Road {
            lanes: self.lanes,
            lane_width: U::lit(self.lane_width.to_f64()),
            curvature: U::lit(self.curvature.to_f64()),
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
