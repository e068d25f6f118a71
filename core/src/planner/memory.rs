//! What a planner keeps from one call to the next.

use super::*;

/// Per obstacle id: its last valid track and when it was measured, ns.
pub(super) type Tracks<T, const M: usize> = heapless::Vec<(u32, Obstacle<T>, u64), M>;

/// What a planner remembers between cycles.
#[derive(Clone, Debug)]
pub(super) struct Memory<T, const N: usize, const M: usize> {
    /// The last accepted scene's time, ns.
    pub(super) time: Option<u64>,
    /// Since when `last` has been in force: the time of the plan that commanded it, or the
    /// `since` of `reset_from`. The first rate row of eq. 7 allows the jerk of the time
    /// elapsed from it.
    pub(super) applied_at: Option<u64>,
    /// Previous plan's predicted centres (absolute), for the box of rule 1.
    pub(super) plan_s: [AxisState<T>; N],
    pub(super) plan_d: [AxisState<T>; N],
    pub(super) has_plan: bool,
    pub(super) last: Control<T>,
    pub(super) sides: heapless::Vec<(u32, Side), M>,
    /// The inputs of the last solved plan and its time, for [`PlanStatus::Continued`].
    pub(super) solved_inputs: [Control<T>; N],
    pub(super) solved_at: Option<u64>,
    /// Cycles in a row that continued it.
    pub(super) continued: u8,
    /// Per obstacle id: longitudinal speed last cycle and the filtered deceleration it has
    /// shown, for the tubes of braking leads.
    pub(super) speeds: heapless::Vec<(u32, T, T), M>,
    /// Per obstacle id of the last scene: its last valid track and when it was measured,
    /// for an obstacle whose fields are bad in a later frame ([`HOLD_STEPS`]).
    pub(super) tracks: Tracks<T, M>,
    /// Which obstacles of the last scene were replaced by their held track.
    pub(super) held: [bool; M],
}

/// Steps (of `Settings::ts`) for which an obstacle with a bad field (NaN, out of range) is
/// replaced by its last valid track, predicted at constant velocity, instead of refusing
/// the whole scene: one bad track must not stop the car (a refused scene is a safe stop at
/// the braking limit). After that, or for an obstacle never seen valid, the scene is refused
/// with the obstacle's error.
pub const HOLD_STEPS: u32 = 2;

impl<T: Real, const N: usize, const M: usize> Memory<T, N, M> {
    /// [`Memory::plan_at`] at a whole number of steps, as it reads them (the plan's point,
    /// or past the horizon the last velocity continued), without the tests that find the
    /// step: the planner called every `ts` reads the whole horizon so. O(1).
    #[inline(always)]
    pub(super) fn plan_at_step(&self, tau: u32, ts: T) -> (T, T) {
        let (ps, pd) = (&self.plan_s, &self.plan_d);
        if tau == 0 {
            return self.plan_at(T::zero(), ts);
        }
        let i = tau as usize - 1;
        if i < N {
            return (ps[i].p, pd[i].p);
        }
        let last = N - 1;
        let extra = T::from_int(tau - N as u32) * ts;
        (
            ps[last].p + ps[last].v * extra,
            pd[last].p + pd[last].v * extra,
        )
    }

    /// The previous plan's centre (s, d) `tau` steps after it was made (`tau >= 0`). At a
    /// whole step it is the plan's point itself; between points it is the arc of eq. 1
    /// under that step's input, found backwards from the step's end; past the horizon the
    /// last velocity continues. O(1).
    pub(super) fn plan_at(&self, tau: T, ts: T) -> (T, T) {
        let (ps, pd) = (&self.plan_s, &self.plan_d);
        let last = N - 1;
        let horizon = T::from_int(N as u32);
        if tau >= horizon {
            let extra = (tau - horizon) * ts;
            return (
                ps[last].p + ps[last].v * extra,
                pd[last].p + pd[last].v * extra,
            );
        }
        // `round` and `floor` by conversion to an integer (`tau >= 0`): both are library
        // calls on x86-64's baseline and on the Cortex-M4, and this runs N + 1 times a call.
        // Truncating `tau + 1/2` differs from `round` only at a tie, which is not snapped.
        let whole = T::from_int((tau + T::lit(0.5)).whole());
        // Snapped so that a planner called every `ts` reads exactly the plan's points.
        if whole >= T::one() && (tau - whole).abs() < T::lit(1e-6) {
            let i = (whole.whole() as usize).saturating_sub(1).min(last);
            return (ps[i].p, pd[i].p);
        }
        let j = (tau.whole() as usize).min(last);
        let (a_s, a_d) = match j.checked_sub(1) {
            Some(i) => ((ps[j].v - ps[i].v) / ts, (pd[j].v - pd[i].v) / ts),
            None => (self.last.a_s, self.last.a_d),
        };
        let back = (T::from_int(j as u32 + 1) - tau) * ts;
        let arc = |end: AxisState<T>, a: T| end.p - end.v * back + T::lit(0.5) * a * back * back;
        (arc(ps[j], a_s), arc(pd[j], a_d))
    }
}
