//! Steer or brake (section 3.3, Table 3): time to collision and lateral overlap.
//!
//! | | narrow overlap | wide overlap |
//! |---|---|---|
//! | TTC above threshold | steer | steer |
//! | TTC below threshold | steer | **brake** |
//!
//! Steering is preferred; braking is chosen only when the obstacle is both close in time and
//! wide across the host's path. A brake decision becomes a real plan: the obstacle's side is
//! set to [`Side::Behind`](crate::output_box::Side::Behind), which closes the longitudinal box
//! behind it.

use crate::model::{cast_real, Cast, Dimensions, EgoState, Obstacle};
use crate::real::Real;

/// Thresholds of Table 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecisionSettings<T> {
    /// Brake only below this time to collision, s (paper: 1.00 s).
    pub ttc_threshold: T,
    /// Brake only above this overlap, as a fraction of the host width (paper: 50 %).
    pub overlap_threshold: T,
}

impl<T: Real, U: Real> Cast<DecisionSettings<U>> for DecisionSettings<T> {
    fn cast(&self) -> DecisionSettings<U> {
        DecisionSettings {
            ttc_threshold: cast_real(self.ttc_threshold),
            overlap_threshold: cast_real(self.overlap_threshold),
        }
    }
}

/// What the planner decided this cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// No obstacle constrains the horizon: lane and speed keeping.
    Cruise,
    /// At least one obstacle is passed on a side.
    Steer,
    /// At least one obstacle is followed or stopped behind.
    Brake,
}

/// Time until the host's front bumper reaches the obstacle's rear bumper at the current
/// speeds. `None` when the obstacle is not ahead or not being closed on: the paper's
/// "TTC = infinity" (its text writes minus infinity) when the obstacle is faster.
pub fn time_to_collision<T: Real>(
    ego: &EgoState<T>,
    host: &Dimensions<T>,
    obstacle: &Obstacle<T>,
) -> Option<T> {
    let gap = obstacle.s.p - ego.s.p - T::lit(0.5) * (host.length + obstacle.size.length);
    let closing = ego.s.v - obstacle.s.v;
    if gap < T::zero() || closing <= T::zero() {
        return None;
    }
    Some(gap / closing)
}

/// Lateral overlap of the two footprints as a fraction of the host width, in `[0, 1]`.
pub fn overlap<T: Real>(ego: &EgoState<T>, host: &Dimensions<T>, obstacle: &Obstacle<T>) -> T {
    let half = T::lit(0.5);
    let lo = (ego.d.p - half * host.width).at_least(obstacle.d.p - half * obstacle.size.width);
    let hi = (ego.d.p + half * host.width).at_most(obstacle.d.p + half * obstacle.size.width);
    ((hi - lo) / host.width)
        .at_least(T::zero())
        .at_most(T::one())
}

/// Table 3: brake when the TTC is below the threshold and the overlap above it.
pub fn must_brake<T: Real>(settings: &DecisionSettings<T>, ttc: Option<T>, overlap: T) -> bool {
    matches!(ttc, Some(t) if t < settings.ttc_threshold) && overlap > settings.overlap_threshold
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{AxisState, VehicleClass};

    fn obstacle(s: f64, vs: f64, d: f64) -> Obstacle<f64> {
        Obstacle {
            id: 1,
            size: VehicleClass::Van.dimensions(),
            s: AxisState { p: s, v: vs },
            d: AxisState { p: d, v: 0.0 },
        }
    }

    #[test]
    fn ttc_and_overlap_follow_their_definitions() {
        let host = VehicleClass::PassengerCar.dimensions::<f64>();
        let ego = EgoState {
            s: AxisState { p: 0.0, v: 22.0 },
            d: AxisState { p: 1.5, v: 0.0 },
        };
        // Gap 30 - (4.30 + 4.57) / 2 = 25.565 m at 22 - 12 = 10 m/s.
        let ttc = time_to_collision(&ego, &host, &obstacle(30.0, 12.0, 1.5)).unwrap();
        assert!((ttc - 2.5565).abs() < 1e-12);
        assert_eq!(
            time_to_collision(&ego, &host, &obstacle(30.0, 25.0, 1.5)),
            None
        );
        assert_eq!(
            time_to_collision(&ego, &host, &obstacle(-30.0, 12.0, 1.5)),
            None
        );
        assert_eq!(overlap(&ego, &host, &obstacle(30.0, 12.0, 1.5)), 1.0);
        // Obstacle 1.5 m to the left: overlap (0.835 + 0.92 - 1.5) / 1.67.
        let o = overlap(&ego, &host, &obstacle(30.0, 12.0, 3.0));
        assert!((o - 0.255 / 1.67).abs() < 1e-12);
        assert_eq!(overlap(&ego, &host, &obstacle(30.0, 12.0, 4.5)), 0.0);
    }

    #[test]
    fn table_3_truth_table() {
        let s = DecisionSettings {
            ttc_threshold: 1.0,
            overlap_threshold: 0.5,
        };
        assert!(!must_brake(&s, Some(2.0), 0.9));
        assert!(!must_brake(&s, Some(2.0), 0.1));
        assert!(!must_brake(&s, Some(0.5), 0.1));
        assert!(must_brake(&s, Some(0.5), 0.9));
        assert!(!must_brake(&s, None, 1.0));
    }
}
