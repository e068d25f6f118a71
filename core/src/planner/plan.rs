//! What one planning call returns, and the trait both planners implement.

use super::*;

/// Why a plan is the fallback rather than an optimal plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FallbackReason {
    /// Neither the plan's QP nor the braking QP had a feasible point.
    Infeasible,
    /// A QP hit the iteration cap.
    IterationLimit,
    /// The QP data held a non-finite value (should not pass validation; kept total).
    InvalidProblem,
}

/// Whether the plan is an optimal solution or the safe fallback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanStatus {
    /// Both axis QPs solved; the plan satisfies every constraint.
    Solved,
    /// No QP gave a plan, but the last solved plan, time-shifted, still keeps the host's
    /// footprint clear of every obstacle ahead and beside it and on the road: it is followed
    /// for up to [`CONTINUE_CYCLES`] cycles (the reason is this cycle's).
    Continued(FallbackReason),
    /// The minimal-risk fallback: braking as hard as the nearest vehicle ahead in the host's
    /// path requires (at least gently, 1 m/s^2), within the jerk limit, while holding or
    /// finishing the lane.
    Fallback(FallbackReason),
}

/// How many cycles in a row a failed plan may continue the last solved one (1 s at the
/// paper's 250 ms) before the minimal-risk fallback takes over.
pub const CONTINUE_CYCLES: u8 = 4;

/// The obstacle closest in time this cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threat<T> {
    /// Its id.
    pub id: u32,
    /// Its time to collision (`None` when not being closed on).
    pub ttc: Option<T>,
    /// Its lateral overlap with the host, fraction of host width.
    pub overlap: T,
}

/// Solver effort of one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PlanStats {
    /// Axis QPs solved (two per combination tried).
    pub qps: u16,
    /// Active-set changes, summed over the QPs.
    pub iterations: u16,
    /// Largest number of active-set changes of a single QP.
    pub max_iterations: u16,
}

/// One cycle's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan<T, const N: usize, const M: usize> {
    /// The scene time it answers, ns ([`Scene::time_ns`]).
    pub time_ns: u64,
    /// Predicted host states at steps 1..=N (absolute road frame).
    pub states: [EgoState<T>; N],
    /// Planned inputs of steps 0..N-1.
    pub inputs: [Control<T>; N],
    /// The control to apply now: `inputs[0]`.
    pub control: Control<T>,
    /// The box the plan was computed in (absolute road frame).
    pub output_box: OutputBox<T, N>,
    /// Steer, brake or cruise.
    pub decision: Decision,
    /// Side chosen for each obstacle, in the order of the scene's slice.
    pub sides: heapless::Vec<(u32, Side), M>,
    /// For each obstacle in slice order, the step from which its `Left` / `Right` pass
    /// applies (0: now); before it the host stays behind it (a pass that begins by
    /// following). Entries past the scene's obstacles are 0.
    pub pass_from: [u8; M],
    /// The obstacle closest in time, if any.
    pub threat: Option<Threat<T>>,
    /// Optimal, or the fallback and why.
    pub status: PlanStatus,
    /// Full cost of eq. 5 of the plan (both axes).
    pub cost: T,
    /// Solver effort.
    pub stats: PlanStats,
    /// For each obstacle in slice order: its fields were bad in this scene, and it was
    /// planned around its last valid track ([`HOLD_STEPS`]). A plan with any is degraded:
    /// the caller should log it and the perception that sent it should be looked at.
    pub held: [bool; M],
    /// For each obstacle in slice order: a forecast was given for it and refused
    /// ([`Planner::plan_forecast`]), and it was predicted at constant velocity. A plan with
    /// any is degraded, as with `held`.
    pub forecast_refused: [bool; M],
}

/// A planner: one call per cycle.
pub trait Planner<T: Real, const N: usize, const M: usize> {
    /// Plan one cycle.
    ///
    /// # Errors
    /// An [`InputError`] naming the field when the scene is invalid; the planner's memory is
    /// then left as it was. An obstacle with a bad field whose last valid track is at most
    /// [`HOLD_STEPS`] steps old is not an error: it is planned around that track and
    /// flagged in [`Plan::held`].
    fn plan(&mut self, scene: &Scene<'_, T>) -> Result<Plan<T, N, M>, InputError> {
        self.plan_forecast(scene, &[])
    }

    /// Plan one cycle with a prediction module's forecasts of some obstacles ([`Forecast`],
    /// matched by id) in place of constant velocity. A forecast for an id not in the scene is
    /// not used; one that is not usable ([`forecast_usable`]: shorter than the horizon, a point
    /// non-finite or out of range) is not used either, its obstacle is predicted at constant
    /// velocity, and it is flagged in [`Plan::forecast_refused`]. O(M F) for F forecasts.
    ///
    /// # Errors
    /// As [`plan`](Planner::plan).
    fn plan_forecast(
        &mut self,
        scene: &Scene<'_, T>,
        forecasts: &[Forecast<'_, T>],
    ) -> Result<Plan<T, N, M>, InputError>;

    /// Forget the previous plan, the sides chosen and the warm start.
    fn reset(&mut self);

    /// As [`reset`](Planner::reset), but with `applied` as the control in force since time
    /// `since_ns` (the clock of [`Scene::time_ns`]): the first plan afterwards ramps from it,
    /// within the jerk budget of the time elapsed since then (at most one step), instead of
    /// jumping from zero. For a caller that commanded something else meanwhile, e.g. a safe
    /// stop. A first plan timed at or before `since_ns` keeps `applied` for its first input.
    ///
    /// # Errors
    /// [`InputError::NonFinite`] or [`InputError::OutOfRange`] naming
    /// [`Field::AppliedAs`] or `AppliedAd` (beyond 20 m/s^2). The planner is then reset as by
    /// [`reset`](Planner::reset).
    fn reset_from(&mut self, applied: Control<T>, since_ns: u64) -> Result<(), InputError>;

    /// The settings the planner was built with.
    fn settings(&self) -> &Settings<T>;
}
