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
    /// step. O(1).
    #[inline(always)]
    pub(super) fn plan_at_step(&self, tau: u32, ts: T) -> (T, T) {
        if tau == 0 {
            return self.plan_at(T::zero(), ts);
        }
        let i = tau as usize - 1;
        if i < N {
            return (self.plan_s[i].p, self.plan_d[i].p);
        }
        self.plan_beyond(tau, ts)
    }

    /// Past the horizon (`tau > N`): the plan's last velocity continued.
    #[inline(always)]
    fn plan_beyond(&self, tau: u32, ts: T) -> (T, T) {
        let (s, d) = (self.plan_s[N - 1], self.plan_d[N - 1]);
        let extra = T::from_int(tau - N as u32) * ts;
        (s.p + s.v * extra, d.p + d.v * extra)
    }

    /// The plan at each step of the horizon `steps >= 1` whole steps after it was made, `s`
    /// less `s0`: [`Memory::plan_at_step`] at `steps + k + 1` into `centre_s[k]`,
    /// `centre_d[k]`. The planner called every `ts` reads the horizon so each cycle, here in
    /// two loops without a branch on the step: the plan's points, then its continuation.
    /// O(N).
    pub(super) fn plan_from_step(
        &self,
        steps: u32,
        ts: T,
        s0: T,
        centre_s: &mut [T; N],
        centre_d: &mut [T; N],
    ) {
        // Step k reads point `steps + k`, which the plan has while it is below N.
        let skip = steps as usize;
        let inside = N.saturating_sub(skip);
        let points = self.plan_s.iter().zip(&self.plan_d).skip(skip);
        for ((cs, cd), (ps, pd)) in centre_s.iter_mut().zip(centre_d.iter_mut()).zip(points) {
            *cs = ps.p - s0;
            *cd = pd.p;
        }
        for k in inside..N {
            let (s, d) = self.plan_beyond(steps + k as u32 + 1, ts);
            centre_s[k] = s - s0;
            centre_d[k] = d;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_horizon_read_at_whole_steps_is_the_plan_then_its_last_velocity() {
        let mut m = Memory::<f64, 20, 2> {
            time: Some(0),
            applied_at: Some(0),
            plan_s: [AxisState::default(); 20],
            plan_d: [AxisState::default(); 20],
            has_plan: true,
            last: Control::default(),
            sides: heapless::Vec::new(),
            solved_inputs: [Control::default(); 20],
            solved_at: None,
            continued: 0,
            speeds: heapless::Vec::new(),
            tracks: heapless::Vec::new(),
            held: [false; 2],
        };
        for k in 0..20 {
            let t = 0.25 * (k as f64 + 1.0);
            m.plan_s[k] = AxisState {
                p: 100.0 + 20.0 * t + 0.1 * t * t,
                v: 20.0 + 0.2 * t,
            };
            m.plan_d[k] = AxisState {
                p: 1.75 + 0.3 * t,
                v: 0.3,
            };
        }
        let (ts, s0) = (0.25, 100.0);
        for steps in 1..=20 {
            let (mut cs, mut cd) = ([f64::NAN; 20], [f64::NAN; 20]);
            m.plan_from_step(steps, ts, s0, &mut cs, &mut cd);
            for k in 0..20 {
                let tau = steps + k as u32 + 1;
                let (s, d) = m.plan_at(f64::from(tau), ts);
                // Bit for bit what the reader between points gives at the same whole step.
                assert_eq!((cs[k], cd[k]), (s - s0, d), "steps {steps}, k {k}");
                let i = tau as usize - 1;
                if i < 20 {
                    assert_eq!((cs[k], cd[k]), (m.plan_s[i].p - s0, m.plan_d[i].p));
                } else {
                    let extra = ts * f64::from(tau - 20);
                    let last = (m.plan_s[19], m.plan_d[19]);
                    assert!((cs[k] - (last.0.p + last.0.v * extra - s0)).abs() < 1e-12);
                    assert!((cd[k] - (last.1.p + last.1.v * extra)).abs() < 1e-12);
                }
            }
        }
    }
}
