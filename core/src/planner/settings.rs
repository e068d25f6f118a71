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
    /// Active-set changes one planning call may take over all its QPs (100), on top of
    /// `solver.max_iterations` per QP. A call solves up to [`QPS_PER_CALL`] axis QPs (the
    /// plan, the retry with whole margins and the braking second chance, each a lateral QP
    /// and one or two longitudinal ones), so the cap alone let one call take 900 changes;
    /// this budget is what bounds the solver's work in a call, and so the instructions of
    /// the call. A QP that would start with nothing left, or that uses up what was left,
    /// ends the call in its fallback, marked [`FallbackReason::IterationLimit`]. The default
    /// is the cap of one QP: the recorded calls take at most 20 changes, the costliest
    /// scenes the search found 85 (`benches/SEARCH.md`).
    pub max_call_iterations: u16,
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
            max_call_iterations: self.max_call_iterations,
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
            max_call_iterations: 100,
        }
    }
}

/// A field of [`Settings`] (or of the planner's shape), as a [`SettingsError`] names it.
/// Displayed as the settings spell it (`lateral.r`, `output_box.edge_margin`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingField {
    /// The horizon `N`, a const generic.
    Horizon,
    /// The obstacle capacity `M`, a const generic.
    Capacity,
    /// [`Settings::ts`].
    Ts,
    /// `host.length`.
    HostLength,
    /// `host.width`.
    HostWidth,
    /// A weight of [`Settings::longitudinal`] (`axis` 0) or [`Settings::lateral`] (1).
    Weight {
        /// 0 along the road, 1 across it.
        axis: u8,
        /// Which weight.
        term: WeightTerm,
    },
    /// A limit of [`Settings::longitudinal_limits`] (`axis` 0) or
    /// [`Settings::lateral_limits`] (1).
    Limit {
        /// 0 along the road, 1 across it.
        axis: u8,
        /// Which limit.
        term: LimitTerm,
    },
    /// The weights together: the QP's Hessian is not positive definite.
    Weights,
    /// [`Settings::lateral_physical_limit`].
    LateralPhysicalLimit,
    /// [`Settings::comfortable_braking`].
    ComfortableBraking,
    /// [`Settings::cut_in_headway`].
    CutInHeadway,
    /// [`Settings::heading_limit`].
    HeadingLimit,
    /// `output_box.length_factor`.
    BoxLengthFactor,
    /// `output_box.width_factor`.
    BoxWidthFactor,
    /// `output_box.margin_length_factor`.
    BoxMarginLengthFactor,
    /// `output_box.margin_width_factor`.
    BoxMarginWidthFactor,
    /// `output_box.edge_margin`.
    BoxEdgeMargin,
    /// `output_box.margin_recovery_time`.
    BoxMarginRecoveryTime,
    /// `decision.ttc_threshold`.
    TtcThreshold,
    /// `decision.overlap_threshold`.
    OverlapThreshold,
    /// `solver.max_iterations`.
    SolverMaxIterations,
    /// [`Settings::max_call_iterations`].
    MaxCallIterations,
}

/// A weight of [`AxisWeights`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightTerm {
    /// `q`, position.
    Q,
    /// `q_v`, speed.
    QV,
    /// `r`, input.
    R,
    /// `s`, input rate.
    S,
}

/// A limit of [`AxisLimits`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitTerm {
    /// `a_min` and `a_max` together.
    Acceleration,
    /// `jerk`.
    Jerk,
    /// `v_min` and `v_max` together.
    Speed,
}

impl fmt::Display for SettingField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axis = |a: u8| if a == 0 { "longitudinal" } else { "lateral" };
        match self {
            SettingField::Weight { axis: a, term } => {
                let t = match term {
                    WeightTerm::Q => "q",
                    WeightTerm::QV => "q_v",
                    WeightTerm::R => "r",
                    WeightTerm::S => "s",
                };
                write!(f, "{}.{t}", axis(*a))
            }
            SettingField::Limit { axis: a, term } => {
                let t = match term {
                    LimitTerm::Acceleration => "a_min, a_max",
                    LimitTerm::Jerk => "jerk",
                    LimitTerm::Speed => "v_min, v_max",
                };
                write!(f, "{}_limits.{t}", axis(*a))
            }
            SettingField::Horizon => f.write_str("N"),
            SettingField::Capacity => f.write_str("M"),
            SettingField::Ts => f.write_str("ts"),
            SettingField::HostLength => f.write_str("host.length"),
            SettingField::HostWidth => f.write_str("host.width"),
            SettingField::Weights => f.write_str("weights"),
            SettingField::LateralPhysicalLimit => f.write_str("lateral_physical_limit"),
            SettingField::ComfortableBraking => f.write_str("comfortable_braking"),
            SettingField::CutInHeadway => f.write_str("cut_in_headway"),
            SettingField::HeadingLimit => f.write_str("heading_limit"),
            SettingField::BoxLengthFactor => f.write_str("output_box.length_factor"),
            SettingField::BoxWidthFactor => f.write_str("output_box.width_factor"),
            SettingField::BoxMarginLengthFactor => f.write_str("output_box.margin_length_factor"),
            SettingField::BoxMarginWidthFactor => f.write_str("output_box.margin_width_factor"),
            SettingField::BoxEdgeMargin => f.write_str("output_box.edge_margin"),
            SettingField::BoxMarginRecoveryTime => f.write_str("output_box.margin_recovery_time"),
            SettingField::TtcThreshold => f.write_str("decision.ttc_threshold"),
            SettingField::OverlapThreshold => f.write_str("decision.overlap_threshold"),
            SettingField::SolverMaxIterations => f.write_str("solver.max_iterations"),
            SettingField::MaxCallIterations => f.write_str("max_call_iterations"),
        }
    }
}

/// Why a planner could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingsError {
    /// A setting is out of range.
    Invalid {
        /// The setting.
        field: SettingField,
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

impl<T: Real> Settings<T> {
    /// Bounds of the lateral input `a_d` (road frame) at speed `v` on a road of `curvature`. The
    /// passenger feels `a_d + v^2 curvature`. The comfort limits of `lateral_limits` bound the
    /// manoeuvre part `a_d`; the physical limit bounds the total and the command itself. Where
    /// the two disagree (the curve alone asks for more than comfort leaves) physics wins: the
    /// bound nearest the comfort interval. Where the curve asks for more than the car can do at
    /// all, the result is the physical limit itself, never beyond. What a monitor or a test
    /// checks a plan's lateral input against. O(1).
    pub fn lateral_bounds(&self, v: T, curvature: T) -> (T, T) {
        let phys = self.lateral_physical_limit;
        let c = v * v * curvature;
        let clip = |x: T, lo: T, hi: T| x.at_least(lo).at_most(hi);
        // Physically possible: |a_d + c| <= phys and |a_d| <= phys.
        let (mut p_lo, mut p_hi) = ((-phys - c).at_least(-phys), (phys - c).at_most(phys));
        if p_lo > p_hi {
            let x = clip(-c, -phys, phys);
            (p_lo, p_hi) = (x, x);
        }
        let (ll, lh) = (self.lateral_limits.a_min, self.lateral_limits.a_max);
        let (lo, hi) = (ll.at_least(p_lo), lh.at_most(p_hi));
        if lo <= hi {
            (lo, hi)
        } else if p_hi < ll {
            (p_hi, p_hi)
        } else {
            (p_lo, p_lo)
        }
    }

    /// Check every field's range, in declaration order. O(1). Whether the weights make the
    /// QP's Hessian positive definite, and the horizon and capacity, are checked when a
    /// planner is built from them.
    ///
    /// # Errors
    /// [`SettingsError::Invalid`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        use SettingField as F;
        positive(self.ts, F::Ts)?;
        positive(self.host.length, F::HostLength)?;
        positive(self.host.width, F::HostWidth)?;
        for (axis, w) in [(0, &self.longitudinal), (1, &self.lateral)] {
            let weight = |term| F::Weight { axis, term };
            non_negative(w.q, weight(WeightTerm::Q))?;
            non_negative(w.q_v, weight(WeightTerm::QV))?;
            positive(w.r, weight(WeightTerm::R))?;
            non_negative(w.s, weight(WeightTerm::S))?;
        }
        for (axis, lim) in [(0, &self.longitudinal_limits), (1, &self.lateral_limits)] {
            let limit = |term| F::Limit { axis, term };
            ordered(lim.a_min, lim.a_max, limit(LimitTerm::Acceleration))?;
            positive(lim.jerk, limit(LimitTerm::Jerk))?;
            if !(lim.v_min.is_finite() && lim.v_max.is_finite() && lim.v_min < lim.v_max) {
                return Err(SettingsError::Invalid {
                    field: limit(LimitTerm::Speed),
                    expected: "finite speed limits, v_min < v_max",
                });
            }
        }
        positive(self.lateral_physical_limit, F::LateralPhysicalLimit)?;
        positive(self.comfortable_braking, F::ComfortableBraking)?;
        non_negative(self.cut_in_headway, F::CutInHeadway)?;
        let h = self.heading_limit;
        if !(h.is_finite() && h > T::zero() && h < T::one()) {
            return Err(SettingsError::Invalid {
                field: F::HeadingLimit,
                expected: "finite, 0 < heading_limit < 1 rad",
            });
        }
        let b = &self.output_box;
        positive(b.length_factor, F::BoxLengthFactor)?;
        positive(b.width_factor, F::BoxWidthFactor)?;
        non_negative(b.margin_length_factor, F::BoxMarginLengthFactor)?;
        non_negative(b.margin_width_factor, F::BoxMarginWidthFactor)?;
        non_negative(b.edge_margin, F::BoxEdgeMargin)?;
        positive(b.margin_recovery_time, F::BoxMarginRecoveryTime)?;
        non_negative(self.decision.ttc_threshold, F::TtcThreshold)?;
        non_negative(self.decision.overlap_threshold, F::OverlapThreshold)?;
        if self.solver.max_iterations == 0 {
            return Err(SettingsError::Invalid {
                field: F::SolverMaxIterations,
                expected: ">= 1",
            });
        }
        if self.max_call_iterations == 0 {
            return Err(SettingsError::Invalid {
                field: F::MaxCallIterations,
                expected: ">= 1",
            });
        }
        Ok(())
    }
}

fn positive<T: Real>(x: T, field: SettingField) -> Result<(), SettingsError> {
    if x.is_finite() && x > T::zero() {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite and > 0",
        })
    }
}

fn non_negative<T: Real>(x: T, field: SettingField) -> Result<(), SettingsError> {
    if x.is_finite() && x >= T::zero() {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite and >= 0",
        })
    }
}

fn ordered<T: Real>(lo: T, hi: T, field: SettingField) -> Result<(), SettingsError> {
    if lo.is_finite() && hi.is_finite() && lo <= T::zero() && hi >= T::zero() && lo < hi {
        Ok(())
    } else {
        Err(SettingsError::Invalid {
            field,
            expected: "finite, min <= 0 <= max, min < max",
        })
    }
}
