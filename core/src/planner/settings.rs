//! What configures a planner, and why a configuration is refused.

use super::*;

/// Everything that configures a planner. [`Settings::paper`] gives the paper's set-up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings<T> {
    /// Sampling time `Ts`, s (paper: 250 ms).
    pub ts: T,
    /// The host's footprint.
    pub host: Dimensions<T>,
    /// Cost weights along the road. Longitudinally the host tracks a speed, not a position.
    pub longitudinal: AxisWeights<T>,
    /// Cost weights across the road.
    pub lateral: AxisWeights<T>,
    /// Acceleration, jerk and speed limits along the road.
    pub longitudinal_limits: AxisLimits<T>,
    /// Limits across the road; `a_min`/`a_max` bound the manoeuvre part of the lateral
    /// acceleration, the comfort limit (paper: 1.98 m/s^2); in a curve the cruise speed
    /// adapts so that the curve alone takes no more than `a_max`.
    pub lateral_limits: AxisLimits<T>,
    /// What the tyres can give across the road, m/s^2: bounds the total lateral
    /// acceleration, centripetal part included, and the lateral command itself (0.6 g).
    pub lateral_physical_limit: T,
    /// Deceleration the host uses before it gives up part of a longitudinal margin, m/s^2
    /// (3 m/s^2, the hard-braking threshold of the traffic benchmark): a host inside a
    /// vehicle's margin closes the margin at this deceleration rather than restore it at
    /// the limit, or at the firmer one that still leaves a gap when it closes fast on a
    /// slower vehicle ahead (`Frame::margin_braking`), and brakes harder only to keep out
    /// of the set where footprints touch.
    pub comfortable_braking: T,
    /// Time headway a host that moves in front of a vehicle leaves it, s (1 s): together
    /// with the gap in which the vehicle cancels its closing speed at
    /// `comfortable_braking`, the room ahead of every obstacle.
    pub cut_in_headway: T,
    /// Largest heading of the host relative to the road, rad: the lateral speed is bounded
    /// by `v_s tan(heading_limit)` (0.15 rad, 8.6 degrees).
    pub heading_limit: T,
    /// Box size and safety margins.
    pub output_box: BoxSettings<T>,
    /// Steer-or-brake thresholds (Table 3).
    pub decision: DecisionSettings<T>,
    /// QP solver settings.
    pub solver: SolverSettings<T>,
}

/// Every field in the other precision: what an f32 ECU runs when configured like an f64
/// host, overrides included (`ts`, limits, thresholds). The solver's tolerances never go
/// below the target scalar's defaults ([`SolverSettings`]'s `Cast`).
impl<T: Real, U: Real> Cast<Settings<U>> for Settings<T> {
    fn cast(&self) -> Settings<U> {
        Settings {
            ts: cast_real(self.ts),
            host: self.host.cast(),
            longitudinal: self.longitudinal.cast(),
            lateral: self.lateral.cast(),
            longitudinal_limits: self.longitudinal_limits.cast(),
            lateral_limits: self.lateral_limits.cast(),
            lateral_physical_limit: cast_real(self.lateral_physical_limit),
            comfortable_braking: cast_real(self.comfortable_braking),
            cut_in_headway: cast_real(self.cut_in_headway),
            heading_limit: cast_real(self.heading_limit),
            output_box: self.output_box.cast(),
            decision: self.decision.cast(),
            solver: self.solver.cast(),
        }
    }
}

impl<T: Real> Settings<T> {
    /// The paper's set-up: 250 ms steps, a passenger car, lateral acceleration within
    /// 1.98 m/s^2, box 3.5 x length by 2.5 x width, TTC 1.0 s and overlap 50 %. Weights,
    /// jerk and margins are ours (the paper does not give them).
    pub fn paper() -> Self {
        let l = T::lit;
        Settings {
            ts: l(0.25),
            host: VehicleClass::PassengerCar.dimensions(),
            longitudinal: AxisWeights {
                q: l(0.0),
                q_v: l(1.0),
                r: l(1.0),
                s: l(1.0),
            },
            lateral: AxisWeights {
                q: l(1.0),
                q_v: l(1.0),
                r: l(2.0),
                s: l(4.0),
            },
            longitudinal_limits: AxisLimits {
                a_min: l(-8.0),
                a_max: l(2.0),
                jerk: l(20.0),
                v_min: l(0.0),
                v_max: l(45.0),
            },
            lateral_limits: AxisLimits {
                a_min: l(-1.98),
                a_max: l(1.98),
                jerk: l(4.0),
                v_min: l(-3.0),
                v_max: l(3.0),
            },
            lateral_physical_limit: l(6.0),
            heading_limit: l(0.15),
            comfortable_braking: l(3.0),
            cut_in_headway: l(1.0),
            output_box: BoxSettings {
                length_factor: l(3.5),
                width_factor: l(2.5),
                margin_length_factor: l(0.5),
                margin_width_factor: l(0.25),
                edge_margin: l(0.3),
                margin_recovery_time: l(3.0),
            },
            decision: DecisionSettings {
                ttc_threshold: l(1.0),
                overlap_threshold: l(0.5),
            },
            solver: SolverSettings::default(),
        }
    }
}

/// Why a planner could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingsError {
    /// A setting is out of range.
    Invalid {
        /// The field of [`Settings`].
        field: &'static str,
        /// What it must be.
        expected: &'static str,
    },
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingsError::Invalid { field, expected } => {
                write!(f, "setting {field}: expected {expected}")
            }
        }
    }
}

impl core::error::Error for SettingsError {}

pub(super) fn positive<T: Real>(x: T, field: &'static str) -> Result<(), SettingsError> {
    if x.finite() && x > T::zero() {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite and > 0",
        })
    }
}

pub(super) fn non_negative<T: Real>(x: T, field: &'static str) -> Result<(), SettingsError> {
    if x.finite() && x >= T::zero() {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite and >= 0",
        })
    }
}

pub(super) fn ordered<T: Real>(lo: T, hi: T, field: &'static str) -> Result<(), SettingsError> {
    if lo.finite() && hi.finite() && lo <= T::zero() && hi >= T::zero() && lo < hi {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite, min <= 0 <= max, min < max",
        })
    }
}
