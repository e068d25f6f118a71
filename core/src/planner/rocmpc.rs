//! ROCMPC (eq. 5, 8): one side per obstacle, chosen by rule, so one convex QP per axis.

use super::{
    firm_braking, in_path, Engine, Frame, OutputBox, Plan, PlanStats, Planner, Settings,
    SettingsError, Side, WarmStart,
};
use crate::input::InputError;
use crate::model::Scene;
use crate::model::{Control, Forecast, Obstacle};
use crate::output_box::{assemble, longitudinal_box, reachable_steps, traversable, Cuts, Sides};
use crate::qp::{AxisQp, AxisStep, QpData};
use crate::real::{seconds_between, Real};

/// How much faster than the vehicles in the host's path, m/s, a vehicle in the next lane must
/// be for the host to pass them and follow it there, when passing it is impossible: a lane
/// change that buys no speed is not worth making (two parked vans staggered over both lanes:
/// swerving round the first only to stop behind the second).
pub const FASTER_LANE: f64 = 1.0;

/// The most axis QPs one ROCMPC call solves: three attempts (the plan, the retry with whole
/// margins and the braking second chance, each only if the one before failed), each a
/// lateral QP and one or two longitudinal ones (`Engine::solve`: the second at the physical
/// floor). With the cap per QP it bounds a call's changes where
/// [`Settings::max_call_iterations`] is larger.
pub const QPS_PER_CALL: u16 = 9;

/// How long, s, a pass given up because the lane it leads into is blocked stays given up while
/// the two vehicles move apart or together (relative speed along the road above
/// [`STEADY_GAP`]): then the gap between them has changed, and the pass is tried again.
pub const BLOCKED_HOLD: f64 = 2.0;

/// Relative speed along the road, m/s, below which the gap between a vehicle in the host's
/// path and the one that blocks its pass is taken as steady: the pass stays given up for as
/// long as both are ahead of the host, the first in its path.
pub const STEADY_GAP: f64 = 0.5;

/// A pass given up: `passed` (in the host's path) on `side` leaves `by` (beside the path)
/// no side. Ids, the side, and the time it was given up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Blocked {
    passed: u32,
    side: Side,
    by: u32,
    since_ns: u64,
}

/// A side choice and the box it leaves ([`Rocmpc::choose_sides_from`]): the choice builds
/// the box as it goes (each pass is tried on the lateral box it would leave), so the box is
/// not assembled a second time. The cuts stay for the lateral reference.
#[derive(Clone, Copy, Debug)]
struct Choice<T, const N: usize, const M: usize> {
    sides: Sides<M>,
    output_box: OutputBox<T, N>,
    cuts: Cuts<T, N>,
}

/// One cycle's QPs, as [`Rocmpc::problems`] returns them.
#[derive(Clone, Copy, Debug)]
pub struct Problems<T, const N: usize, const M: usize> {
    /// Longitudinal QP data (`f`, bounds, constant).
    pub lon: QpData<T, N>,
    /// Lateral QP data.
    pub lat: QpData<T, N>,
    /// The longitudinal problem before condensing (for solvers that keep the states).
    pub lon_step: AxisStep<T, N>,
    /// The lateral problem before condensing.
    pub lat_step: AxisStep<T, N>,
    /// The box, in the planning frame (`s` relative to the host).
    pub output_box: super::OutputBox<T, N>,
    /// Side per obstacle, in slice order.
    pub sides: [Side; M],
}

/// The ROCMPC planner with horizon `N` and obstacle capacity `M`.
///
/// # How the sides are chosen
/// The side choice is what turns eq. 4's enumeration into eq. 5's single QP:
/// 1. An obstacle that Table 3 says to brake for (TTC below the threshold and overlap above
///    it) is followed: [`Side::Behind`]. A follower (behind the host, the footprints
///    overlapping across the road, or wholly behind it and predicted to end its lane change
///    in the host's lane) is [`Side::Followed`]: it answers for the gap (RSS).
/// 2. The others are taken in the order their tubes meet the longitudinal box, nearest
///    first among those meeting at the same step. One that never meets the longitudinal box is
///    [`Side::Clear`]. For one that does, the preferred side is the side it was passed on
///    last cycle (real-time feedback: no flip-flopping); failing that, the side of the
///    obstacle the box centre is on where they first meet; if the centre is within a tenth
///    of a lane of its centre line, the side with more room to the road edge, left on a tie
///    (within a centimetre, so that f32 and f64 break it alike).
/// 3. A side is taken only if the lateral box it leaves, cut, pushed and relaxed (rules 4
///    and 5 of [`output_box`](crate::output_box)), is non-empty at every step, within what
///    the lateral acceleration, jerk and speed limits can reach, and can be driven through
///    from one step to the next at the lateral speed bound
///    ([`traversable`](crate::output_box::traversable)) (O(N) tests). For an obstacle
///    ahead the pass may begin later ([`Plan::pass_from`]): the host stays behind it until
///    the step from which the side fits with its margins whole. Otherwise the other side is
///    tried. If neither fits, the obstacle is followed (`Behind`) when it is ahead, or left to
///    answer for the gap (`Followed`) when it is behind, and the choice of every pass
///    restarts, since the new longitudinal box changes which tubes it meets: at most `M + 1`
///    passes. A vehicle ahead beside the host's path that the passes of vehicles in the path
///    leave no side is followed instead of them only if it is [`FASTER_LANE`] faster and can
///    be followed comfortably; otherwise those passes are given up, and the side they were on
///    stays barred while the gap between the two vehicles holds ([`BLOCKED_HOLD`],
///    [`STEADY_GAP`]): a careful driver who has given up a pass does not begin it again the
///    next cycle.
///
/// If the single QP fails, the passes of obstacles ahead are chosen again with their margins
/// whole and a tenth of a lane to spare (rule 5 may have put a bound on the very edge of the
/// per-step reach, which the QP's limits, acting jointly over the steps, cannot meet): a pass
/// may then begin by following, no later than the previous plan's pass of it did. If that
/// fails too, the braking second chance follows the obstacles ahead in the host's path and
/// chooses the other sides anew; if that fails too,
/// the last solved plan is continued while it stays clear
/// ([`PlanStatus::Continued`](super::PlanStatus)), then the minimal-risk fallback.
#[derive(Clone, Debug)]
pub struct Rocmpc<T: Real, const N: usize, const M: usize> {
    engine: Engine<T, N, M>,
    warm: WarmStart<T, N>,
    blocked: heapless::Vec<Blocked, M>,
}

impl<T: Real, const N: usize, const M: usize> Rocmpc<T, N, M> {
    /// Build the planner: prediction matrices, Hessians and their factors, once.
    ///
    /// # Errors
    /// [`SettingsError`] naming the first invalid setting.
    pub fn new(settings: Settings<T>) -> Result<Self, SettingsError> {
        Ok(Rocmpc {
            engine: Engine::new(settings)?,
            warm: WarmStart::default(),
            blocked: heapless::Vec::new(),
        })
    }

    /// The two axis QPs that [`Planner::plan`] would solve first for this scene (before any
    /// braking second chance), with the box and sides they come from. Not on the planning
    /// path: for cross-checks and for dumping problems to other solvers. Call it before
    /// `plan`, which advances the planner's memory.
    ///
    /// # Errors
    /// The same [`InputError`]s as `plan`.
    pub fn problems(&self, scene: &Scene<'_, T>) -> Result<Problems<T, N, M>, InputError> {
        let mut tubes = [None; M];
        let f = self.engine.frame(scene, &mut tubes)?;
        let barred = self.barred(&f, scene.time_ns);
        let choice = self.choose_sides_from(&f, [None; M], &barred, false);
        let refs = self.engine.references(&f, &choice.sides, &choice.cuts);
        let (output_box, sides) = (choice.output_box, choice.sides.side);
        let lon_step = self.engine.lon_step(&f, &output_box, &refs);
        let lat_step = self.engine.lat_step(&f, &output_box, &refs);
        Ok(Problems {
            lon: self.engine.lon.data(&lon_step),
            lat: self.engine.lat.data(&lat_step),
            lon_step,
            lat_step,
            output_box,
            sides,
        })
    }

    /// The constant parts of the two axis QPs: Hessians and rows.
    pub fn axes(&self) -> (&AxisQp<T, N>, &AxisQp<T, N>) {
        (&self.engine.lon, &self.engine.lat)
    }

    /// The side each obstacle may not be passed on this cycle, because a pass on it was given
    /// up ([`Blocked`]) and stays given up: while both vehicles are present and ahead of the
    /// host, the passed one still overlapping the host's footprint across the road, and the
    /// gap between them steady or the hold ([`BLOCKED_HOLD`]) not yet over. The other side
    /// may still be taken. Without it the pass is begun again at once: a box that follows the
    /// first vehicle (rule 1: about the previous plan) does not reach the second, so the pass
    /// looks open; one cycle into it the box reaches the second, and the pass is given up
    /// again (the staggered parked vans: steer, steer, brake, every 0.75 s for 6 s, drifting
    /// sideways at walking pace). O(M^2).
    fn barred(&self, f: &Frame<'_, T, N, M>, time_ns: u64) -> [Option<Side>; M] {
        let mut barred = [None; M];
        let host = &self.engine.settings.host;
        let find = |id: u32| f.obstacles.iter().position(|o| o.id == id);
        for b in &self.blocked {
            let (Some(i), Some(j)) = (find(b.passed), find(b.by)) else {
                continue;
            };
            let (Some(passed), Some(by)) = (f.obstacles.get(i), f.obstacles.get(j)) else {
                continue;
            };
            let ahead = passed.s.p > f.s0 && by.s.p > f.s0;
            let in_path =
                (passed.d.p - f.ego.d.p).abs() < T::lit(0.5) * (passed.size.width + host.width);
            let steady = (by.s.v - passed.s.v).abs() <= T::lit(STEADY_GAP);
            let recent = seconds_between::<T>(time_ns, b.since_ns)
                .is_some_and(|age| age < T::lit(BLOCKED_HOLD));
            if ahead && in_path && (steady || recent) {
                if let Some(slot) = barred.get_mut(i) {
                    *slot = Some(b.side);
                }
            }
        }
        barred
    }

    /// True when the host, rather than give up the passes of the vehicles in its path
    /// (the slowest at `slowest`, m/s), should follow `by`, the vehicle beside its path that
    /// those passes leave no side: it is at least [`FASTER_LANE`] faster, and following it
    /// asks for no more than the comfortable deceleration. O(1).
    fn follow_instead(&self, f: &Frame<'_, T, N, M>, by: &Obstacle<T>, slowest: T) -> bool {
        let set = &self.engine.settings;
        let mut rel = *by;
        rel.s.p -= f.s0;
        by.s.v >= slowest + T::lit(FASTER_LANE)
            && firm_braking(set, &f.ego, &rel) <= set.comfortable_braking
    }

    /// Remember the passes given up this cycle, and keep those still held (`held`: this
    /// cycle's [`Rocmpc::barred`]). O(M^2).
    fn remember_blocked(
        &mut self,
        f: &Frame<'_, T, N, M>,
        sides: &Sides<M>,
        held: &[Option<Side>; M],
        time_ns: u64,
    ) {
        let mut kept: heapless::Vec<Blocked, M> = heapless::Vec::new();
        for b in &self.blocked {
            let i = f.obstacles.iter().position(|o| o.id == b.passed);
            if i.is_some_and(|i| held.get(i).is_some_and(|h| h.is_some())) {
                // Capacity: at most one entry per obstacle of the scene, at most M.
                let _ = kept.push(*b);
            }
        }
        for (o, blocked) in f.obstacles.iter().zip(sides.blocked_by) {
            let Some((by, side)) = blocked else { continue };
            if kept.iter().all(|b| b.passed != o.id) {
                let _ = kept.push(Blocked {
                    passed: o.id,
                    side,
                    by,
                    since_ns: time_ns,
                });
            }
        }
        self.blocked = kept;
    }

    /// The side choice with some sides fixed beforehand (the braking second chance fixes
    /// the obstacles in the host's path to `Behind` and lets the others be chosen anew on
    /// the box that leaves), and some sides barred ([`Rocmpc::barred`]).
    ///
    /// With `whole_margins`, a pass of an obstacle ahead is planned only with its margins
    /// whole and a tenth of a lane to spare (the rule of a pass that begins by following),
    /// not on the edge of the reachable set that rule 5 leaves: the retry after a QP that
    /// failed on such an edge.
    ///
    /// Returns the box the sides leave with them: the longitudinal box and cuts of the last
    /// pass over the obstacles where every pass starts now (a pass that begins later moves
    /// the longitudinal box, which is then assembled anew, as
    /// [`Engine::output_box`](super::Engine::output_box) would).
    fn choose_sides_from(
        &self,
        f: &Frame<'_, T, N, M>,
        fixed: [Option<Side>; M],
        barred: &[Option<Side>; M],
        whole_margins: bool,
    ) -> Choice<T, N, M> {
        let mut sides = [Side::Clear; M];
        let mut from = [0usize; M];
        let mut blocked_by = [None; M];
        // `.at_most(M)`, `get` and the clamps below restate what validation guarantees (at most M
        // obstacles, indices below M) so that the compiler needs no bounds check: no panic
        // path (tests/firmware's panic-check links with panic-never).
        let n_obs = f.obstacles.len().min(M);
        let last = M.saturating_sub(1);
        for j in 0..n_obs {
            if f.followed[j] {
                sides[j] = Side::Followed;
            }
            if f.braking[j] {
                sides[j] = Side::Behind;
            }
            if let Some(side) = fixed[j] {
                sides[j] = side;
            }
        }
        // Soonest first: by the first step at which the tube meets the longitudinal box,
        // then nearest (a fast car coming up behind is decided before a slow one far ahead,
        // so the pass of the slow one must leave it room). Insertion sort of at most M.
        let mut order = [0usize; M];
        for (j, slot) in order.iter_mut().enumerate() {
            *slot = j;
        }
        // One key per obstacle, computed once; none for a single obstacle, which has no
        // order to find. Its box is the first pass's when no side is a pass yet.
        let mut first_box = None;
        if n_obs > 1 {
            let (b_lo, b_hi) = longitudinal_box(&f.boxing, &Sides::of(sides));
            let mut keys = [(N, T::zero()); M];
            for (j, key) in keys.iter_mut().enumerate().take(n_obs) {
                let meets = f
                    .boxing
                    .tubes
                    .get(j)
                    .and_then(|t| t.as_ref())
                    .map(|t| t.meets(&b_lo, &b_hi));
                let first = meets.and_then(|m| m.iter().position(|x| *x)).unwrap_or(N);
                let dist = f
                    .obstacles
                    .get(j)
                    .map_or(T::zero(), |o| (o.s.p - f.s0).abs());
                *key = (first, dist);
            }
            let key = |j: usize| keys[j.min(last)];
            let later = |a: (usize, T), b: (usize, T)| a.0 > b.0 || (a.0 == b.0 && a.1 > b.1);
            for i in 1..n_obs {
                let mut k = i;
                while k > 0 && later(key(order[k - 1]), key(order[k])) {
                    order.swap(k - 1, k);
                    k -= 1;
                }
            }
            if !sides.iter().any(|s| matches!(s, Side::Left | Side::Right)) {
                first_box = Some((b_lo, b_hi));
            }
        }
        let lane_tenth = T::lit(0.1) * (f.boxing.d_max - f.boxing.d_min).abs().at_most(T::lit(3.5));
        // Bound: every restart turns one more obstacle into Behind/Followed, at most M.
        'pass: for _ in 0..=M {
            // A restart chooses every pass anew: a pass that began by following (`from > 0`)
            // shapes the longitudinal box, and a side re-chosen on that box would inherit
            // meeting steps from the pass it replaces.
            for (side, k0) in sides.iter_mut().zip(from.iter_mut()) {
                if matches!(side, Side::Left | Side::Right) {
                    *side = Side::Clear;
                    *k0 = 0;
                }
            }
            let (s_lo, s_hi) = first_box.take().unwrap_or_else(|| {
                longitudinal_box(
                    &f.boxing,
                    &Sides {
                        side: sides,
                        from,
                        blocked_by,
                    },
                )
            });
            let mut cuts = Cuts::road(&f.boxing);
            // The lateral box of `cuts`, once it has been needed.
            let mut lateral: Option<([T; N], [T; N])> = None;
            for &j in order.iter().take(n_obs) {
                let j = j.min(last);
                let Some(obstacle) = f.obstacles.get(j) else {
                    continue;
                };
                if matches!(sides[j], Side::Behind | Side::Ahead | Side::Followed) {
                    continue;
                }
                let Some(tube) = &f.boxing.tubes[j] else {
                    continue;
                };
                let meets = tube.meets(&s_lo, &s_hi);
                let Some(first) = meets.iter().position(|m| *m) else {
                    sides[j] = Side::Clear;
                    continue;
                };
                let geometric = {
                    let obs_d = (tube.d_lo[first] + tube.d_hi[first]) * T::lit(0.5);
                    let c = f.boxing.centre_d[first];
                    if c > obs_d + lane_tenth {
                        Side::Left
                    } else if c < obs_d - lane_tenth {
                        Side::Right
                    } else if f.boxing.d_max - tube.d_hi[first] + T::lit(0.01)
                        >= tube.d_lo[first] - f.boxing.d_min
                    {
                        // Ties within a centimetre go left, in f32 as in f64.
                        Side::Left
                    } else {
                        Side::Right
                    }
                };
                let previous = self.engine.previous_side(obstacle.id);
                let first_choice = match previous {
                    Some(s @ (Side::Left | Side::Right)) => s,
                    _ => geometric,
                };
                let other = if first_choice == Side::Left {
                    Side::Right
                } else {
                    Side::Left
                };
                let ahead = obstacle.s.p > f.s0;
                let mut chosen = None;
                for side in [first_choice, other] {
                    if barred.get(j) == Some(&Some(side)) {
                        continue;
                    }
                    let prior = previous == Some(side);
                    let now = *lateral.get_or_insert_with(|| cuts.lateral_box(&f.boxing, true));
                    let trial = self.pass(
                        f,
                        (&cuts, &now),
                        tube,
                        &meets,
                        side,
                        ahead,
                        whole_margins,
                        prior,
                    );
                    if let Some((k0, trial, trial_box)) = trial {
                        cuts = trial;
                        lateral = Some(trial_box);
                        chosen = Some((side, k0));
                        break;
                    }
                }
                match chosen {
                    Some((side, k0)) => {
                        sides[j] = side;
                        from[j] = k0;
                    }
                    // Neither side fits. A vehicle ahead beside the host's path (the next
                    // lane) is not braked for unless it is worth following: the passes
                    // already chosen of vehicles in the path, which leave it no side, become
                    // following, and it is chosen anew (in US-101 stop-and-go, a pass of the
                    // lead into the next lane left a car two lanes over no side, and the
                    // host braked at 4 m/s^2 behind it); the planner remembers why
                    // ([`Rocmpc::barred`]). If it is faster than those vehicles and can be
                    // followed comfortably, the host passes them and follows it: the lane
                    // change a driver makes to leave a slow lane (multi-s2: the pass of a
                    // 50 km/h car into a lane with a 60 km/h van was begun and given up on
                    // alternate cycles). Otherwise follow it if it is ahead; if it is
                    // behind, the host will be in its lane, and it answers for the gap.
                    None => {
                        if ahead && !in_path(f, tube, &meets) {
                            let mut in_path_passes = [false; M];
                            let mut slowest = None;
                            for (i, side) in sides.iter().enumerate().take(n_obs) {
                                let passed = matches!(side, Side::Left | Side::Right);
                                if passed && i != j && self.passed_in_path(f, i, &s_lo, &s_hi) {
                                    in_path_passes[i] = true;
                                    let v = f.obstacles.get(i).map_or(T::zero(), |o| o.s.v);
                                    slowest = Some(slowest.map_or(v, |s: T| s.at_most(v)));
                                }
                            }
                            if let Some(slowest) = slowest {
                                if self.follow_instead(f, obstacle, slowest) {
                                    sides[j] = Side::Behind;
                                    from[j] = 0;
                                    continue 'pass;
                                }
                                let each = sides.iter_mut().zip(from.iter_mut());
                                for (i, (side, k0)) in each.enumerate().take(n_obs) {
                                    if in_path_passes[i] {
                                        blocked_by[i] = Some((obstacle.id, *side));
                                        *side = Side::Behind;
                                        *k0 = 0;
                                    }
                                }
                                continue 'pass;
                            }
                        }
                        sides[j] = if ahead { Side::Behind } else { Side::Followed };
                        from[j] = 0;
                        continue 'pass;
                    }
                }
            }
            let sides = Sides {
                side: sides,
                from,
                blocked_by,
            };
            // Every pass starts now: the box this pass built is the box the sides leave.
            if from.iter().all(|k| *k == 0) {
                let (d_lo, d_hi) = lateral.unwrap_or_else(|| cuts.lateral_box(&f.boxing, true));
                let output_box = OutputBox {
                    s_lo,
                    s_hi,
                    d_lo,
                    d_hi,
                };
                return Choice {
                    sides,
                    output_box,
                    cuts,
                };
            }
            // A pass that begins later moves the longitudinal box: assembled anew.
            let (output_box, cuts) = assemble(&f.boxing, &sides, true);
            return Choice {
                sides,
                output_box,
                cuts,
            };
        }
        // The bound ran out (every restart turns one more obstacle into Behind or Followed,
        // so M + 1 passes suffice): the sides as they stand, their box assembled anew.
        let sides = Sides {
            side: sides,
            from,
            blocked_by,
        };
        let (output_box, cuts) = assemble(&f.boxing, &sides, true);
        Choice {
            sides,
            output_box,
            cuts,
        }
    }

    /// A working set rests on the bounds of the sides it was solved for: where an obstacle
    /// seen last cycle is now passed on another side (or no longer passed), the lateral set
    /// holds the wrong bounds, and where one is newly or no longer followed, so does the
    /// longitudinal set. Such a set is forgotten: from a cold start the solver needs fewer
    /// changes than from the wrong bounds (`staggered-parked-vans` step 59, where one van
    /// turns from passed to followed and the other from followed to passed, was the costliest
    /// call of the counts harness). O(M^2).
    fn forget_moved_sides(&mut self, f: &Frame<'_, T, N, M>, sides: &Sides<M>) {
        let passed = |s: Side| matches!(s, Side::Left | Side::Right);
        let followed = |s: Side| matches!(s, Side::Behind | Side::Followed | Side::Ahead);
        let (mut lat, mut lon) = (false, false);
        for (o, side) in f.obstacles.iter().zip(sides.side) {
            if let Some(was) = self.engine.previous_side(o.id) {
                lat |= was != side && (passed(was) || passed(side));
                lon |= was != side && (followed(was) || followed(side));
            }
        }
        if lat {
            self.warm.lat.clear();
        }
        if lon {
            self.warm.lon.clear();
        }
    }

    /// True when obstacle `i` is ahead and in the host's path (see [`in_path`]) on the box
    /// `s_lo` / `s_hi`. O(N).
    fn passed_in_path(
        &self,
        f: &Frame<'_, T, N, M>,
        i: usize,
        s_lo: &[T; N],
        s_hi: &[T; N],
    ) -> bool {
        let ahead = f.obstacles.get(i).is_some_and(|o| o.s.p > f.s0);
        match f.boxing.tubes.get(i) {
            Some(Some(tube)) => ahead && in_path(f, tube, &tube.meets(s_lo, s_hi)),
            _ => false,
        }
    }

    /// Try passing `tube` on `side`: the cuts with it added and the first step `k0` of the
    /// pass, or `None`. A pass cut at every meeting step that leaves a lateral box within
    /// reach at every step starts now (`k0 = 0`). Otherwise, for an obstacle ahead, the
    /// pass may begin later: `k0` is the step after the last meeting step at which the cut,
    /// margins whole, is out of reach; the host stays behind the obstacle until `k0` (a
    /// pass that begins by following), provided some meeting step is left to pass at. With
    /// `whole_margins` an obstacle ahead gets only the latter kind (`k0` may be 0). Either
    /// kind must also be [`traversable`] at the lateral speed bound. O(N): the lateral box
    /// and its reach are per-step conditions. `(cuts, now)`: the cuts so far and their
    /// lateral box. The pass's cuts come back with the lateral box they leave.
    #[allow(clippy::type_complexity)]
    fn pass(
        &self,
        f: &Frame<'_, T, N, M>,
        (cuts, now): (&Cuts<T, N>, &([T; N], [T; N])),
        tube: &crate::output_box::Tube<T, N>,
        meets: &[bool; N],
        side: Side,
        ahead: bool,
        whole_margins: bool,
        prior: bool,
    ) -> Option<(usize, Cuts<T, N>, ([T; N], [T; N]))> {
        let (r_lo, r_hi) = (&f.boxing.reach_d.0, &f.boxing.reach_d.1);
        let without = reachable_steps(&now.0, &now.1, r_lo, r_hi);
        if without.iter().any(|ok| !*ok) {
            return None;
        }
        let mut all = *cuts;
        all.cut(tube, meets, side);
        let (bl, bh) = all.lateral_box(&f.boxing, true);
        let with = reachable_steps(&bl, &bh, r_lo, r_hi);
        let crossable = |bl: &[T; N], bh: &[T; N]| {
            traversable(f.ego.d.p, bl, bh, f.v_lat, self.engine.settings.ts)
        };
        if with.iter().all(|ok| *ok) && !(whole_margins && ahead) {
            return crossable(&bl, &bh).then_some((0, all, (bl, bh)));
        }
        if !ahead {
            return None;
        }
        // A pass that begins later is planned with its margins whole (rule 5 would put its
        // bound on the very edge of the reachable set, which a QP may not meet exactly), and
        // with a tenth of a lane to spare.
        let (nl, nh) = all.nominal_box(&f.boxing, true);
        let spare = T::lit(0.1) * f.road.lane_width;
        // The step after the last meeting step whose cut does not fit `spare` inside the reach.
        let start = |spare: T| {
            let mut k0 = 0;
            for k in 0..N {
                let fits = nl[k] <= nh[k] && nl[k] <= r_hi[k] - spare && nh[k] >= r_lo[k] + spare;
                if meets[k] && !fits {
                    k0 = k + 1;
                }
            }
            k0
        };
        let mut k0 = start(spare);
        // The pass the previous plan made on this side: it stayed behind the obstacle until
        // the first step at which it is not behind its tube, and met the cut from there on.
        // That plan, shifted, answers this cycle's box, so in the retry its start is kept
        // where the tenth to spare would put the start later and the host could no longer
        // stay behind until then (multi-s2, 37.25 s: the spare moved the start one step on,
        // the longitudinal QP failed, and the braking second chance braked at 3 m/s^2 for
        // one cycle on the return to the right lane). Not in the first choice: there it
        // started passes the cut's reach had put later (multi-s2 on the bicycle, 29.5 s:
        // full lateral acceleration, 1 m past lane 1's centre and a failed cycle).
        if prior && whole_margins {
            let held = (0..N)
                .find(|&k| meets[k] && f.boxing.centre_s[k] > tube.s_lo[k])
                .unwrap_or(N);
            k0 = k0.min(held.max(start(T::zero())));
        }
        // Something left to pass. Staying behind until `k0` asks for no more braking than
        // following all the way (`Behind`, the alternative), so a wait that needs more than
        // comfortable braking is no reason to refuse the pass: the box relaxes its margin by
        // rule 5 as it would for following.
        let later = meets.iter().skip(k0).any(|m| *m);
        if k0 >= N || !later {
            return None;
        }
        let mut masked = *meets;
        for m in masked.iter_mut().take(k0) {
            *m = false;
        }
        let mut trial = *cuts;
        trial.cut(tube, &masked, side);
        let (bl, bh) = trial.lateral_box(&f.boxing, true);
        crossable(&bl, &bh).then_some((k0, trial, (bl, bh)))
    }
}

impl<T: Real, const N: usize, const M: usize> Planner<T, N, M> for Rocmpc<T, N, M> {
    fn plan_forecast(
        &mut self,
        scene: &Scene<'_, T>,
        forecasts: &[Forecast<'_, T>],
    ) -> Result<Plan<T, N, M>, InputError> {
        let mut buf = [Obstacle::default(); M];
        let mut tubes = [None; M];
        let (held_scene, f) = self.engine.accept(scene, forecasts, &mut buf, &mut tubes)?;
        let scene = &held_scene;
        self.warm.advance(&self.engine, &f);
        let barred = self.barred(&f, scene.time_ns);
        let mut choice = self.choose_sides_from(&f, [None; M], &barred, false);
        let mut stats = PlanStats::default();
        self.forget_moved_sides(&f, &choice.sides);
        let refs = self.engine.references(&f, &choice.sides, &choice.cuts);
        let mut outcome =
            self.engine
                .solve(&f, &choice.output_box, &refs, &mut self.warm, &mut stats);
        if outcome.is_err() {
            // Before braking: the same passes planned with their margins whole (a pass rule 5
            // put on the very edge of the reachable set can be out of reach of the QP, whose
            // limits act jointly over the steps), which may mean beginning a pass by
            // following.
            let whole = self.choose_sides_from(&f, [None; M], &barred, true);
            if whole.sides != choice.sides {
                let refs = self.engine.references(&f, &whole.sides, &whole.cuts);
                let retry =
                    self.engine
                        .solve(&f, &whole.output_box, &refs, &mut self.warm, &mut stats);
                if retry.is_ok() {
                    (choice, outcome) = (whole, retry);
                }
            }
        }
        if outcome.is_err() {
            let braking = self.engine.braking_sides(&f, &choice.sides);
            if braking != choice.sides.side {
                let mut fixed = [None; M];
                for (slot, side) in fixed.iter_mut().zip(braking) {
                    if side == Side::Behind {
                        *slot = Some(side);
                    }
                }
                choice = self.choose_sides_from(&f, fixed, &barred, false);
                let refs = self.engine.references(&f, &choice.sides, &choice.cuts);
                outcome =
                    self.engine
                        .solve(&f, &choice.output_box, &refs, &mut self.warm, &mut stats);
            }
        }
        if outcome.is_err() {
            self.warm.clear();
        }
        self.remember_blocked(&f, &choice.sides, &barred, scene.time_ns);
        Ok(self
            .engine
            .finish(scene, &f, &choice.output_box, &choice.sides, outcome, stats))
    }

    fn reset(&mut self) {
        self.engine.reset();
        self.warm.clear();
        self.blocked.clear();
    }

    fn reset_from(&mut self, applied: Control<T>, since_ns: u64) -> Result<(), InputError> {
        self.warm.clear();
        self.blocked.clear();
        self.engine.reset_from(applied, since_ns)
    }

    fn settings(&self) -> &Settings<T> {
        &self.engine.settings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{nanoseconds, AxisState, EgoState, Road, Target, VehicleClass};

    fn vehicle(id: u32, s: f64, d: f64, speed: f64, class: VehicleClass) -> Obstacle<f64> {
        Obstacle {
            id,
            size: class.dimensions(),
            s: AxisState { p: s, v: speed },
            d: AxisState { p: d, v: 0.0 },
        }
    }

    /// The box a side choice returns is the one its sides assemble from scratch, bit for
    /// bit: [`Rocmpc::choose_sides_from`] hands the box it built to the QPs in place of
    /// [`assemble`]'s. Checked at every step of closed loops that pass, follow and
    /// begin passes late, for the first choice, the retry with whole margins and the braking
    /// second chance's fixed sides.
    #[test]
    fn the_box_a_side_choice_returns_is_the_box_its_sides_assemble() {
        let scenes: [&[Obstacle<f64>]; 3] = [
            &[vehicle(1, 60.0, 1.5, 0.0, VehicleClass::Van)],
            &[
                vehicle(1, 14.0, 1.5, 12.0, VehicleClass::Sedan),
                vehicle(2, -30.0, 4.5, 25.0, VehicleClass::Sedan),
            ],
            &[
                vehicle(1, 40.0, 1.5, 0.0, VehicleClass::Van),
                vehicle(2, 90.0, 4.5, 0.0, VehicleClass::Van),
                vehicle(3, 20.0, 4.5, 18.0, VehicleClass::PassengerCar),
            ],
        ];
        let road = Road {
            lanes: 2,
            lane_width: 3.0,
            curvature: 0.0,
            curvature_ahead: Default::default(),
        };
        let (mut reused, mut late) = (0, 0);
        for obstacles in scenes {
            let mut p = Rocmpc::<f64, 20, 4>::new(Settings::paper()).unwrap();
            let ts = p.engine.settings.ts;
            let target = Target {
                lane: 0,
                speed: 22.0,
            };
            let mut ego = EgoState {
                s: AxisState { p: 0.0, v: 22.0 },
                d: AxisState { p: 1.5, v: 0.0 },
            };
            let mut obs: heapless::Vec<Obstacle<f64>, 4> = obstacles.iter().copied().collect();
            for step in 0..120 {
                let scene = Scene {
                    time_ns: nanoseconds(step as f64 * ts),
                    ego,
                    road,
                    target,
                    obstacles: &obs,
                };
                let mut tubes = [None; 4];
                let f = p.engine.frame(&scene, &mut tubes).unwrap();
                let barred = p.barred(&f, scene.time_ns);
                let behind = [Some(Side::Behind); 4];
                for (fixed, whole) in [([None; 4], false), ([None; 4], true), (behind, false)] {
                    let c = p.choose_sides_from(&f, fixed, &barred, whole);
                    let (output_box, a) = assemble(&f.boxing, &c.sides, true);
                    assert_eq!(c.output_box, output_box, "step {step}");
                    let cuts = |x: &Cuts<f64, 20>| (x.lo, x.hi, x.hard_lo, x.hard_hi);
                    assert_eq!(cuts(&c.cuts), cuts(&a), "step {step}");
                    let passes = c
                        .sides
                        .side
                        .iter()
                        .any(|s| matches!(s, Side::Left | Side::Right));
                    if c.sides.from.iter().any(|k| *k > 0) {
                        late += 1;
                    } else if passes {
                        reused += 1;
                    }
                }
                let plan = p.plan(&scene).unwrap();
                ego = ego.step(plan.control, ts);
                for o in obs.iter_mut() {
                    o.s.p += o.s.v * ts;
                }
            }
        }
        std::println!("choices with passes from now: {reused}, with a pass begun later: {late}");
        assert!(reused > 0 && late > 0, "{reused} {late}");
    }
}
