//! The real-time output constraint box (eq. 8, Fig. 1, Fig. 7): the heart of ROCMPC.
//!
//! # The rule
//! For every step `k` of the horizon the box is an axis-aligned rectangle in (s, d) that the
//! host's centre must stay in: `s_lo[k] <= s_k <= s_hi[k]`, `d_lo[k] <= d_k <= d_hi[k]`.
//!
//! 1. **Centre (real-time feedback).** The box is centred on the previous plan's prediction
//!    for that instant (shifted by the time elapsed), or on the free response when there is
//!    no usable previous plan. Its initial size is 3.5 x host length by 2.5 x host width
//!    (section 2.4).
//! 2. **Road.** Laterally it is clipped to the road edges, less half the host width and an
//!    edge margin.
//! 3. **Obstacles.** Each obstacle is predicted at constant velocity (section 2.3), queued
//!    behind the vehicles ahead of it in its lane ([`queue_limit`]), and grown by the host's
//!    half size plus a safety margin proportional to its own size (Fig. 5): its *tube*. The obstacle is assigned one [`Side`]:
//!    - `Behind` / `Ahead` cut the longitudinal box at every step, so the host follows
//!      (brakes) or stays in front;
//!    - `Left` / `Right` cut the lateral box at the steps where the longitudinal box meets the
//!      tube, so the host passes on that side whatever `s` the QP picks inside its box.
//!
//!    Either way, at every step the box and the tube are disjoint, unless rule 5 gave up
//!    part of the margin, and never into the hard set where footprints touch: a plan's
//!    clearance is a property of the constraints, not of the tuning.
//! 4. **Push.** A cut box keeps its nominal size by growing on the far side, up to the road
//!    edge or another cut, so an obstacle pushes the box away instead of closing it.
//! 5. **Margins are a buffer.** Where the box asks for more than the host can reach (braking
//!    at the comfortable deceleration along the road, within the lateral limits across it), it
//!    asks for the most the host can reach, but never into the hard set where the footprints
//!    touch ([`relax`]).
//!
//! # What is guaranteed, exactly
//! A solved plan keeps the host's centre out of every constrained obstacle's hard set (the
//! footprints touching) at the horizon's steps `1..=N`, for obstacles that move as predicted
//! (constant velocity along the road up to the vehicle queued ahead of it, lateral motion
//! ending at the next lane centre, a lead's shown braking for the rear of its hard set), and for a host that follows the plan. It
//! does not cover: the instants between steps (the footprints are rectangles aligned with the
//! road, sampled every `ts`); obstacles that move otherwise; a plant that tracks the plan
//! imperfectly (the report measures the bicycle's per-cycle error); followers
//! ([`Side::Followed`]), which constrain nothing because, as in RSS, they answer for the gap.
//! (`Clear` obstacles are covered: their tubes never meet the longitudinal box, which the
//! plan's `s` stays in.)
//!
//! The box of one cycle is assembled from these parts in `output_box/assembly.rs`
//! (`assemble`, from `longitudinal_box`, `lateral_cuts` and `Cuts`), for the sides a planner chose.
//!
//! Choosing one side per obstacle leaves one convex region, hence one QP per axis (eq. 5),
//! where enumerated MPC solves one per combination of sides (eq. 4). How ROCMPC chooses
//! is in [`planner::Rocmpc`](crate::planner::Rocmpc); enumerated MPC uses the same cuts with
//! every combination and no feedback box.

mod assembly;
pub(crate) use assembly::{assemble, longitudinal_box, BoxInputs, Cuts, Sides};

use crate::model::{cast_real, AxisState, Cast, Dimensions, Forecast, Obstacle, Road};
use crate::real::Real;

/// How the host gets by an obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The obstacle never meets the box within the horizon.
    Clear,
    /// Pass it with the host on its left (larger `d`).
    Left,
    /// Pass it with the host on its right.
    Right,
    /// Stay behind it (follow or stop): the brake decision.
    Behind,
    /// Stay ahead of it.
    Ahead,
    /// It follows the host in the host's lane (its centre behind the host's, the footprints
    /// overlapping across the road): as in RSS, the follower answers for the gap, so it
    /// constrains nothing and the host brakes only as hard as what is ahead requires.
    Followed,
}

/// The box of every step of the horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputBox<T, const N: usize> {
    /// Longitudinal bounds of the host centre.
    pub s_lo: [T; N],
    /// Longitudinal bounds of the host centre.
    pub s_hi: [T; N],
    /// Lateral bounds of the host centre.
    pub d_lo: [T; N],
    /// Lateral bounds of the host centre.
    pub d_hi: [T; N],
}

/// A prediction module's forecast for [`Tube::new`], and the host's position along the road
/// to subtract from its `s` (the tube is in the planning frame).
pub type ForecastFrom<'a, 'b, T> = (&'a Forecast<'b, T>, T);

/// An obstacle's predicted footprint over the horizon, grown by the host's half size and the
/// safety margin: the set the host's centre must avoid at each step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tube<T, const N: usize> {
    /// Longitudinal extent at steps 1..=N.
    pub s_lo: [T; N],
    /// Longitudinal extent at steps 1..=N.
    pub s_hi: [T; N],
    /// Lateral extent at steps 1..=N.
    pub d_lo: [T; N],
    /// Lateral extent at steps 1..=N.
    pub d_hi: [T; N],
    /// The lateral safety margin included in `d_lo` / `d_hi`: without it the tube is the
    /// hard set where footprints overlap.
    pub margin_d: T,
    /// The longitudinal safety margin included in `s_lo` / `s_hi`.
    pub margin_s: T,
    /// Rear of the set where the footprints overlap, at steps 1..=N, for an obstacle that
    /// goes on braking as it has shown (`s_lo + margin_s` at constant velocity).
    pub hard_s_lo: [T; N],
    /// Extra room kept ahead of the obstacle, included in `s_hi` (the gap a host cutting in
    /// front of it must leave).
    pub room_ahead: T,
    /// How deep the host is inside the rear margin now, m (0 to `margin_s`): the margin
    /// it is asked to restore over `BoxSettings::margin_recovery_time`, not at once.
    pub rear_intrusion: T,
}

/// A tube of zeros, to be written over by [`Tube::predict`].
impl<T: Real, const N: usize> Default for Tube<T, N> {
    fn default() -> Self {
        Tube {
            s_lo: [T::zero(); N],
            s_hi: [T::zero(); N],
            d_lo: [T::zero(); N],
            d_hi: [T::zero(); N],
            margin_d: T::zero(),
            margin_s: T::zero(),
            hard_s_lo: [T::zero(); N],
            room_ahead: T::zero(),
            rear_intrusion: T::zero(),
        }
    }
}

/// Lateral speed below which an obstacle is predicted to keep its lateral position, m/s.
pub const LANE_KEEPING: f64 = 0.5;

/// Safety margins and the box's initial size (section 2.4, Fig. 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxSettings<T> {
    /// Box length over host length (paper: 3.5).
    pub length_factor: T,
    /// Box width over host width (paper: 2.5).
    pub width_factor: T,
    /// Longitudinal margin over obstacle length, added front and rear.
    pub margin_length_factor: T,
    /// Lateral margin over obstacle width, added on both sides.
    pub margin_width_factor: T,
    /// Distance the host's side keeps from a road edge, m.
    pub edge_margin: T,
    /// Time over which a host found inside the rear margin of a vehicle ahead restores it,
    /// s (ours: 3 s). A vehicle that cut in close or a truck whose margin (half its length)
    /// the host is in would otherwise ask for the whole margin at the next step, which rule 5
    /// turns into braking at `comfortable_braking` even behind a vehicle pulling away.
    pub margin_recovery_time: T,
}

impl<T: Real, U: Real> Cast<BoxSettings<U>> for BoxSettings<T> {
    fn cast(&self) -> BoxSettings<U> {
        BoxSettings {
            length_factor: cast_real(self.length_factor),
            width_factor: cast_real(self.width_factor),
            margin_length_factor: cast_real(self.margin_length_factor),
            margin_width_factor: cast_real(self.margin_width_factor),
            edge_margin: cast_real(self.edge_margin),
            margin_recovery_time: cast_real(self.margin_recovery_time),
        }
    }
}

impl<T: Real, const N: usize> Tube<T, N> {
    /// Predict `o` at steps 1..=N and grow it. O(N).
    ///
    /// Longitudinally the prediction is the paper's constant velocity (section 2.3), up to the
    /// vehicle ahead of it in its lane (`queue`).
    /// Laterally it is constant velocity *until the centre of the next lane in the direction of
    /// motion*, where it stops: a vehicle changing lanes ends in a lane, it does not cross the
    /// road. Pure constant velocity would sweep a cut-in or cut-out across every lane within
    /// the horizon and leave no side to pass on.
    ///
    /// `braking` (<= 0, m/s^2) is a deceleration the obstacle has shown. The tube with its
    /// margins stays the paper's constant velocity; only the rear of the hard set
    /// (`hard_s_lo`) assumes it goes on braking until it stops, so a host already inside the
    /// margin of a braking lead is not let onto where the lead will be.
    ///
    /// `queue[k]` caps the centre's constant-velocity position at step `k`: a vehicle does not
    /// drive through the one ahead of it in its lane ([`queue_limit`]).
    ///
    /// `room_ahead` (>= 0, m) grows the tube's front: the gap a host that moves in front of
    /// the obstacle must leave it (see `Frame`'s cut-in room).
    ///
    /// `forecast`, a prediction module's [`Forecast`] (validated by
    /// [`forecast_usable`](crate::input::forecast_usable)) with `s` in the road frame and the
    /// host's `s0` to subtract, replaces all of the above: constant velocity, the queue, the
    /// lateral stop and the braking shown. Its extent, where given, replaces the obstacle's
    /// size at each step, never below it.
    pub fn new(
        o: &Obstacle<T>,
        shown: (T, &[T; N], Option<ForecastFrom<'_, '_, T>>),
        room_ahead: T,
        host: &Dimensions<T>,
        set: &BoxSettings<T>,
        road: &Road<T>,
        ts: T,
    ) -> Self {
        let mut t = Tube::default();
        t.predict(o, shown, room_ahead, host, set, road, ts);
        t
    }

    /// [`Tube::new`] written over this tube, every field and step of it: the planner builds
    /// its tubes where they are kept (built and then moved there, each cost a copy of 832
    /// bytes in f64). O(N).
    pub fn predict(
        &mut self,
        o: &Obstacle<T>,
        (braking, queue, forecast): (T, &[T; N], Option<ForecastFrom<'_, '_, T>>),
        room_ahead: T,
        host: &Dimensions<T>,
        set: &BoxSettings<T>,
        road: &Road<T>,
        ts: T,
    ) {
        let half = T::lit(0.5);
        let margin_s = set.margin_length_factor * o.size.length;
        let margin_d = set.margin_width_factor * o.size.width;
        let hs = half * (o.size.length + host.length) + margin_s;
        let hd = half * (o.size.width + host.width) + margin_d;
        let t = self;
        t.margin_d = margin_d;
        t.margin_s = margin_s;
        t.room_ahead = room_ahead.at_least(T::zero());
        // `o` is in the planning frame: the host's centre is at 0.
        t.rear_intrusion = (hs - o.s.p).at_least(T::zero()).at_most(margin_s);
        let w = road.lane_width;
        let top = T::from_int(u32::from(road.lanes.max(1) - 1));
        let rel = o.d.p / w - half;
        // Below LANE_KEEPING a lateral speed is a vehicle wandering in its lane (recorded
        // tracks wander by a few tenths of a m/s), not a lane change: predicted in place.
        let mut o = *o;
        if o.d.v.abs() < T::lit(LANE_KEEPING) {
            o.d.v = T::zero();
        }
        let lane_centre = |lane: T| (lane.at_least(T::zero()).at_most(top) + half) * w;
        let stop = if o.d.v > T::zero() {
            Some(lane_centre(rel.floor() + T::one()))
        } else if o.d.v < T::zero() {
            Some(lane_centre(rel.ceil() - T::one()))
        } else {
            None
        };
        let braking = braking.at_most(T::zero());
        // Time at which a braking obstacle stops (it does not reverse): now, if it stands
        // already (a stopped lead whose filtered braking has not yet decayed was predicted
        // backwards, onto the host, and the QP declared infeasible).
        let t_stop = if braking < T::zero() {
            (-o.s.v / braking).at_least(T::zero())
        } else {
            T::one() / T::zero()
        };
        // The forecast's steps first: steps it has no point for (a short forecast, which the
        // planner refuses but a caller of `Tube` may pass) are constant velocity, as are all
        // steps without one.
        let forecast_steps = forecast.map_or(0, |(fc, _)| fc.s.len().min(fc.d.len()).min(N));
        if let Some((fc, s0)) = forecast {
            for k in 0..forecast_steps {
                let s = fc.s[k] - s0;
                let d = fc.d[k];
                let grow = |e: &[T], size: T| {
                    e.get(k)
                        .map_or(T::zero(), |e| half * (e.at_least(size) - size))
                };
                let hs = hs + grow(fc.length, o.size.length);
                let hd = hd + grow(fc.width, o.size.width);
                t.hard_s_lo[k] = s - (hs - t.margin_s);
                t.s_lo[k] = s - hs;
                t.s_hi[k] = s + hs + t.room_ahead;
                t.d_lo[k] = d - hd;
                t.d_hi[k] = d + hd;
            }
        }
        // A lane change stops at the next lane's centre (never short of where it is now): a
        // cap from above moving left, from below moving right, none in lane.
        let inf = T::one() / T::zero();
        let (d_floor, d_cap) = match stop {
            Some(c) if o.d.v > T::zero() => (-inf, c.at_least(o.d.p)),
            Some(c) => (c.at_most(o.d.p), inf),
            None => (-inf, inf),
        };
        let braked = braking < T::zero();
        // Constant velocity (section 2.3), without a branch on `k`: it vectorises.
        for k in forecast_steps..N {
            let t_k = T::from_int(k as u32 + 1) * ts;
            let (s, d) = o.predict(t_k);
            let s = s.at_most(queue[k]);
            let tb = t_k.at_most(t_stop);
            let s_braking = if braked {
                o.s.p + o.s.v * tb + T::lit(0.5) * braking * tb * tb
            } else {
                s
            };
            t.hard_s_lo[k] = s_braking.at_most(s) - (hs - t.margin_s);
            let d = d.at_most(d_cap).at_least(d_floor);
            t.s_lo[k] = s - hs;
            t.s_hi[k] = s + hs + t.room_ahead;
            t.d_lo[k] = d - hd;
            t.d_hi[k] = d + hd;
        }
    }

    /// True when a host centre at `(s, d)` at step `k` makes the footprints overlap (the
    /// tube without its margins).
    pub fn hits(&self, k: usize, s: T, d: T) -> bool {
        s > self.hard_s_lo[k]
            && s < self.s_hi[k] - self.margin_s - self.room_ahead
            && d > self.d_lo[k] + self.margin_d
            && d < self.d_hi[k] - self.margin_d
    }

    /// Steps at which the longitudinal interval `[s_lo, s_hi]` of a box meets the tube.
    pub fn meets(&self, s_lo: &[T; N], s_hi: &[T; N]) -> [bool; N] {
        let mut m = [false; N];
        for k in 0..N {
            // `&`, not `&&`: no branch per step, so the loop vectorises.
            m[k] = (s_lo[k] < self.s_hi[k]) & (s_hi[k] > self.s_lo[k]);
        }
        m
    }
}

/// The furthest the centre of `obstacles[j]` can get at each step of the horizon when it does
/// not drive through the vehicles queued ahead of it in its lane: each of them at constant
/// velocity (never reversing), bumper to bumper, the chain followed to its head. A lead
/// predicted at constant velocity otherwise passes through a stopped car beyond it, and the
/// host is asked to pass that car on a side or brakes for the lead only when it stops.
/// Only a lane-keeping vehicle ([`LANE_KEEPING`]) queues, behind one whose footprint overlaps
/// its own across the road now; the limit is never behind where it is now, so a vehicle that
/// already overlaps the next (recorded tracks do) is not predicted backwards. `+inf` where
/// nothing is ahead. O(M^2 + M N): the chain has at most `M - 1` links, each strictly ahead.
pub fn queue_limit<T: Real, const N: usize>(obstacles: &[Obstacle<T>], j: usize, ts: T) -> [T; N] {
    let half = T::lit(0.5);
    let mut limit = [T::one() / T::zero(); N];
    let Some(o) = obstacles.get(j) else {
        return limit;
    };
    if o.d.v.abs() >= T::lit(LANE_KEEPING) {
        return limit;
    }
    let mut last = *o;
    let mut gap = T::zero();
    for _ in 1..obstacles.len() {
        let mut next: Option<&Obstacle<T>> = None;
        for q in obstacles {
            let in_lane = (q.d.p - last.d.p).abs() < half * (q.size.width + last.size.width);
            if q.s.p > last.s.p && in_lane && next.is_none_or(|n| q.s.p < n.s.p) {
                next = Some(q);
            }
        }
        let Some(q) = next else { break };
        gap += half * (q.size.length + last.size.length);
        for (k, l) in limit.iter_mut().enumerate() {
            let t = T::from_int(k as u32 + 1) * ts;
            *l = l.at_most(q.s.p + q.s.v.at_least(T::zero()) * t - gap);
        }
        last = *q;
    }
    for l in &mut limit {
        *l = l.at_least(o.s.p);
    }
    limit
}

/// Intersect the nominal interval `[lo, hi]` with the cuts `[cut_lo, cut_hi]` and push it
/// back to `width` where the cuts allow (rule 4). Returns an empty interval (`lo > hi`) when
/// the cuts cross.
#[inline]
pub fn push<T: Real>(lo: T, hi: T, cut_lo: T, cut_hi: T, width: T) -> (T, T) {
    let mut l = lo.at_least(cut_lo);
    let mut h = hi.at_most(cut_hi);
    if h - l < width {
        l = cut_lo.at_least(l.at_most(h - width));
        h = cut_hi.at_most(h.at_least(l + width));
    }
    if cut_lo > cut_hi {
        return (cut_lo, cut_hi);
    }
    (l, h)
}

/// The positions one axis can reach at each step from `z0`, given its input bounds at each
/// step, rate bounds (`du0` for the first step, `du` after) and speed bounds `v`: the greedy
/// extreme input sequences, which maximise (minimise) every position at once because
/// positions grow with every input; at a speed bound the input holds the speed there. A box
/// step outside this envelope makes the QP infeasible, so the side choice tests it first. O(N).
pub fn reach<T: Real, const N: usize>(
    z0: AxisState<T>,
    a_prev: T,
    a: (&[T; N], &[T; N]),
    du0: T,
    du: T,
    v: (T, T),
    ts: T,
) -> ([T; N], [T; N]) {
    // One local returned whole: it is the return slot itself, so the envelopes are written
    // where the caller reads them (a pair built from two arrays was copied there).
    let mut env = ([T::zero(); N], [T::zero(); N]);
    let (mut zl, mut zh) = (z0, z0);
    let (mut al, mut ah) = (a_prev, a_prev);
    for k in 0..N {
        // The first step's change is the QP's first rate row (`AxisStep::first_rate`).
        let du = if k == 0 { du0 } else { du };
        let (a_lo, a_hi) = (a.0[k], a.1[k]);
        al = (al - du).at_least(a_lo).at_most(a_hi);
        ah = (ah + du).at_most(a_hi).at_least(a_lo);
        if zl.v + ts * al < v.0 {
            al = ((v.0 - zl.v) / ts).at_most(ah);
        }
        if zh.v + ts * ah > v.1 {
            ah = ((v.1 - zh.v) / ts).at_least(al);
        }
        zl = zl.step(al, ts);
        zh = zh.step(ah, ts);
        env.0[k] = zl.p;
        env.1[k] = zh.p;
    }
    env
}

/// Where a box bound asks for more than the host can reach, ask for the most it can reach,
/// but never past the hard bound (rule 5, below). O(N).
///
/// Rule 5 (ours, not the paper's): the safety margin and the road's edge margin are a buffer,
/// not a wall. When the host has ended up inside one (a plant that tracks its plan
/// imperfectly will, at the very boundary the plan rides on), a hard box would make the QP
/// infeasible and throw the host onto the fallback mid-manoeuvre. Instead the bound at those
/// steps becomes the reachable extreme, clipped to the hard set (footprints touching); only a
/// host that cannot even stay out of the hard set gets an infeasible QP.
pub fn relax<T: Real, const N: usize>(
    lo: &mut [T; N],
    hi: &mut [T; N],
    hard_lo: &[T; N],
    hard_hi: &[T; N],
    r_lo: &[T; N],
    r_hi: &[T; N],
) {
    for k in 0..N {
        if lo[k] > r_hi[k] {
            lo[k] = r_hi[k].at_least(hard_lo[k]);
        }
        if hi[k] < r_lo[k] {
            hi[k] = r_lo[k].at_most(hard_hi[k]);
        }
    }
}

/// At each step: is the interval `[lo, hi]` non-empty and does it meet `[r_lo, r_hi]`?
pub fn reachable_steps<T: Real, const N: usize>(
    lo: &[T; N],
    hi: &[T; N],
    r_lo: &[T; N],
    r_hi: &[T; N],
) -> [bool; N] {
    let mut ok = [false; N];
    for k in 0..N {
        // `&`, not `&&`: no branch per step, so the loop vectorises.
        ok[k] = (lo[k] <= hi[k]) & (lo[k] <= r_hi[k]) & (hi[k] >= r_lo[k]);
    }
    ok
}

/// True when a path that moves at most `v.0 * ts` / `v.1 * ts` per step can start at `p0`
/// and be inside `[lo[k], hi[k]]` at every step `k`. The forward sweep of the interval of
/// such positions is exact for the speed bound alone, so `false` proves the QP (which adds
/// acceleration and jerk) infeasible. It sees what the per-step reach cannot: a box that
/// jumps from one side of the road to the other between two steps (the end of one pass's
/// cut and the start of the next). O(N).
pub fn traversable<T: Real, const N: usize>(
    p0: T,
    lo: &[T; N],
    hi: &[T; N],
    v: (T, T),
    ts: T,
) -> bool {
    // A millimetre of slack: rule 5 puts bounds on the very edge of the reachable set.
    let tol = T::lit(1e-3);
    let (mut a, mut b) = (p0, p0);
    for k in 0..N {
        a = (a + v.0 * ts).at_least(lo[k]);
        b = (b + v.1 * ts).at_most(hi[k]);
        if a > b + tol {
            return false;
        }
    }
    true
}

/// The slack of [`settles`], m: rule 5 puts bounds on the very edge of reach.
const SETTLE_TOL: f64 = 1e-3;

/// How many of the steps after one that must rise cap its speed in [`settles`].
const SETTLE_STEPS: usize = 4;

/// How fast an axis' input may change: its QP's rate rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputRate<T> {
    /// The input in force before the first step.
    pub a_prev: T,
    /// Largest change of the first input from `a_prev`.
    pub first: T,
    /// Largest change from one input to the next (jerk times `ts`).
    pub step: T,
}

/// True unless a box bound that the host must rise to at some step comes so close under the
/// bounds that follow that it could only arrive too fast to stay under them (or the mirror
/// case, falling): the per-step reach ([`reach`]) grants each step its extreme position
/// alone, at full speed, and a pass whose box then closes right above it passed that test
/// while the QP was infeasible (`s3-cutin-*-50` step 6: the host asked to be 3.1 m to the
/// left within 1.75 s and then stay within 5 cm; four QPs failed before it braked).
///
/// For each step `k`, arriving at `lo[k]` or above, braking at `a.0` from then on keeps the
/// position at or above `lo[k] + v_k tau + a.0 tau^2 / 2` at `tau` later (exact for the
/// zero-order hold), so `v_k` must be at most `min_j (hi[k+j] - lo[k] - a.0 tau_j^2 / 2) /
/// tau_j`. The highest position at step `k` whose speed is below that cap puts `a.1` on
/// the earliest inputs and `a.0` on the rest (the earliest move the position most): a
/// fractional knapsack in closed form. Speed bounds are left out, so `false` proves the QP
/// infeasible and `true` proves nothing. A millimetre of slack covers rule 5's bounds on
/// the edge of reach.
///
/// One step that must rise is then tested again with the input's rate limits
/// (`arrives_and_settles`): the one whose floor rose most from the step before. In the
/// recorded calls that was the first such step each time the test refused. In the searched
/// scenes, whose floors climb over several steps, the first step refused none of the seven
/// lateral QPs the solver proved infeasible and the steepest five (the searched f64 sum
/// -20 %, the recorded mean +0.1 %; testing both steps cost the mean 0.6 %, every step 8 %).
///
/// The speed cap takes the next four steps' bounds only (`SETTLE_STEPS`): weaker, still
/// sound, and O(N) where the whole horizon was O(N^2). The whole horizon cost the costliest
/// recorded call (multi-s2 step 147, a longitudinal gap the QP then solves) 4062
/// instructions more (f64, x86-64) and refused nothing more: no recorded or searched plan
/// moved, and the lateral random test (qp.rs) refused the same 789 boxes.
pub fn settles<T: Real, const N: usize>(
    z0: AxisState<T>,
    lo: &[T; N],
    hi: &[T; N],
    a: (T, T),
    rate: InputRate<T>,
    ts: T,
) -> bool {
    // Most boxes ask no step to rise above, or fall below, where the present speed carries
    // the host: a half with no such step has nothing to test (these are its own first
    // comparisons; negation is exact, so the mirrored one is `hi >= coast - tol`), and the
    // mirrored bounds are built only for a fall. Branch-free, so it vectorises. O(N).
    let tol = T::lit(SETTLE_TOL);
    let (mut rises, mut falls) = (false, false);
    for k in 0..N {
        let coast = z0.p + z0.v * (ts * T::from_int(k as u32 + 1));
        rises |= (lo[k] > coast + tol) & lo[k].is_finite();
        falls |= (hi[k] < coast - tol) & hi[k].is_finite();
    }
    (!rises || rises_and_settles(z0, lo, hi, a, rate, ts))
        && (!falls
            || rises_and_settles(
                AxisState { p: -z0.p, v: -z0.v },
                &hi.map(|x| -x),
                &lo.map(|x| -x),
                (-a.1, -a.0),
                InputRate {
                    a_prev: -rate.a_prev,
                    ..rate
                },
                ts,
            ))
}

/// The rising half of [`settles`].
fn rises_and_settles<T: Real, const N: usize>(
    z0: AxisState<T>,
    lo: &[T; N],
    hi: &[T; N],
    a: (T, T),
    rate: InputRate<T>,
    ts: T,
) -> bool {
    let tol = T::lit(SETTLE_TOL);
    let (a_lo, a_hi) = a;
    let half = T::lit(0.5);
    // The rising step whose floor rose most from the step before (from the present position
    // at step 0), and by how much.
    let mut steepest: Option<(usize, T)> = None;
    let mut before = z0.p;
    for k in 0..N {
        let t_k = ts * T::from_int(k as u32 + 1);
        let jump = lo[k] - before;
        before = lo[k];
        // Coasting already gets there: the host need not arrive fast.
        if lo[k] <= z0.p + z0.v * t_k + tol || !lo[k].is_finite() {
            continue;
        }
        if steepest.is_none_or(|(_, most)| jump > most) {
            steepest = Some((k, jump));
        }
        let mut cap = None;
        for (j, h) in hi.iter().enumerate().skip(k + 1).take(SETTLE_STEPS) {
            if !h.is_finite() {
                continue;
            }
            let tau = ts * T::from_int((j - k) as u32);
            let v = (*h + tol - lo[k] - half * a_lo * tau * tau) / tau;
            cap = Some(cap.map_or(v, |c: T| c.at_most(v)));
        }
        let Some(v_cap) = cap else { continue };
        // Inputs 0..=k; input i acts on position k through weight (k - i + 1/2) ts^2 and on
        // the speed through ts. Budget: the sum of inputs that keeps v_k under the cap.
        let steps = k + 1;
        let budget = (v_cap - z0.v) / ts - a_lo * T::from_int(steps as u32);
        if budget < T::zero() {
            // Even braking all the way arrives too fast.
            return false;
        }
        let span = a_hi - a_lo;
        // Weights of inputs 0..n sum to n (k + 1) - n^2 / 2, ts^2 apart.
        let weight_sum = |n: T| n * T::from_int(steps as u32) - half * n * n;
        let full = if span > T::zero() {
            (budget / span).at_most(T::from_int(steps as u32))
        } else {
            T::zero()
        };
        let n_full = T::from_int(full.whole());
        let frac = full - n_full;
        let w_next = T::from_int(steps as u32) - n_full - half;
        let raise = span * (weight_sum(n_full) + frac * w_next.at_least(T::zero()));
        let best = z0.p
            + z0.v * t_k
            + ts * ts * (a_lo * half * T::from_int((steps * steps) as u32) + raise);
        if best + tol < lo[k] {
            return false;
        }
    }
    steepest.is_none_or(|(k, _)| arrives_and_settles(z0, lo, hi, a, rate, ts, k))
}

/// [`rises_and_settles`]' test of step `k` with the input's rate limits: the host must
/// arrive at `lo[k]` and then stop rising under the bounds that follow, and the jerk
/// limit slows both the rise and the braking after it. Each of the six recorded calls in
/// which a lateral QP was proved infeasible had passed the test without rates (the box on
/// the edge of reach, then the host too fast to settle). This one refuses all six (8
/// active-set changes each in multi-s2 steps 121 and 147 and braking-60 step 5, 13 in
/// multi-s3 and s3-cutin-car-50 step 6, 15 in s3-cutin-sedan-50 step 6).
///
/// Its slack is the solver's, `5 PRIMAL_TOL` (f64 5 nm, f32 0.25 mm), at the arrival and
/// at the ceiling, with 64 ulps of the position compared for rounding (in f32 0.06 mm at
/// 8 m across the road, 1.5 mm at 200 m along it), not [`settles`]' millimetre:
/// s3-cutin-sedan-50 step 6 tops out 0.8 mm over its ceiling, which the millimetre at both
/// ends let through, and the solver then took 15 changes to prove it (the costliest
/// recorded call, on the host and on the Cortex-M4). The bounds on the edge of reach that
/// the millimetre is for are the per-step reach's, which [`reach`] computes with these rate
/// limits; f32 rounding moved them by at most 4e-6 m against f64 (100000 random lateral
/// states), a sixtieth of this slack. The random tests of the rate rows (qp.rs) saw no box
/// the solver solves refused, in 4000 lateral cases and in 600000 (four seeds, run once).
///
/// The inputs `0..=k` lie in `X`: `a.0 <= a_i <= up_i`, with `up_i` the fastest rise from
/// `a_prev` capped at `a.1`, and `a_i >= a_{i-1} - rate.step`. In `X` the sequences
/// `a_i(c) = min(up_i, max(a.0, c - i rate.step))` have, for their sum, the largest prefix
/// sums, and so the highest position at step `k`; and, for their last input, the highest
/// position too. So the least `c` that reaches `lo[k]` gives the least speed `v*` and the
/// least last input `b` of any sequence that gets there. From then on the inputs are at
/// least `max(a.0, b - j rate.step)`, and the positions at least those of that braking from
/// `lo[k]` at `v*`: one over a later `hi` proves the QP infeasible. `P(c)` is piecewise
/// linear and rises between the breakpoints `a.0 + i rate.step` (input `i` leaves the
/// floor) and `up_i + i rate.step` (it meets `up_i`), which are walked in order. O(N).
fn arrives_and_settles<T: Real, const N: usize>(
    z0: AxisState<T>,
    lo: &[T; N],
    hi: &[T; N],
    a: (T, T),
    rate: InputRate<T>,
    ts: T,
    k: usize,
) -> bool {
    let tol = T::PRIMAL_TOL * T::lit(5.0);
    // Rounding grows with the positions compared (to 200 m along the road). The edge tests
    // in qp.rs pass without this term too; it covers an accumulation of 20 steps' rounding
    // that they do not reach.
    let ulps = T::EPSILON * T::lit(64.0);
    let (a_lo, a_hi) = a;
    let du = rate.step;
    let half = T::lit(0.5);
    let n = (k + 1).min(N);
    let mut up = [a_lo; N];
    for (i, u) in up.iter_mut().enumerate().take(n) {
        // Clamped to the floor: a larger `X`, still sound, and `h_i >= f_i` below.
        *u = (rate.a_prev + rate.first + du * T::from_int(i as u32))
            .at_most(a_hi)
            .at_least(a_lo);
    }
    // Indexed without a panic path: the firmware links `panic-never`.
    let Some(&lo_k) = lo.get(k) else {
        return true;
    };
    let weight = |i: usize| ts * ts * (T::from_int(k as u32) - T::from_int(i as u32) + half);
    let need = lo_k - tol - ulps * lo_k.abs() - (z0.p + z0.v * ts * T::from_int(n as u32));
    // All inputs on the floor, c = a.0: the position's slope in c is 0.
    let mut reached = a_lo * (0..n).fold(T::zero(), |s, i| s + weight(i));
    let mut c = a_lo;
    if reached < need {
        let (mut slope, mut next_floor, mut next_cap) = (T::zero(), 0, 0);
        // At most 2 n breakpoints, each input leaving the floor before it meets its cap.
        loop {
            let leaves = (next_floor < n).then(|| a_lo + du * T::from_int(next_floor as u32));
            let meets = up
                .get(next_cap)
                .filter(|_| next_cap < n)
                .map(|u| *u + du * T::from_int(next_cap as u32));
            let (x, leaving) = match (leaves, meets) {
                (Some(f), Some(h)) if f <= h => (f, true),
                (_, Some(h)) => (h, false),
                (Some(f), None) => (f, true),
                // Every input at its cap: even the fastest rise falls short.
                (None, None) => return false,
            };
            let at_x = reached + slope * (x - c);
            if at_x >= need {
                if slope > T::zero() {
                    c += (need - reached) / slope;
                }
                break;
            }
            (reached, c) = (at_x, x);
            if leaving {
                slope += weight(next_floor);
                next_floor += 1;
            } else {
                slope -= weight(next_cap);
                next_cap += 1;
            }
        }
    }
    let (mut v, mut last) = (z0.v, a_lo);
    for (i, u) in up.iter().enumerate().take(n) {
        last = (c - du * T::from_int(i as u32)).at_least(a_lo).at_most(*u);
        v += ts * last;
    }
    let mut p = lo_k - tol - ulps * lo_k.abs();
    let mut braking = last;
    for h in hi.iter().skip(n) {
        braking = (braking - du).at_least(a_lo);
        p += ts * v + half * ts * ts * braking;
        v += ts * braking;
        if p > *h + tol + ulps * h.abs() {
            return false;
        }
    }
    true
}

/// True when at every step the interval `[lo, hi]` is non-empty and meets `[r_lo, r_hi]`.
pub fn reachable<T: Real, const N: usize>(
    lo: &[T; N],
    hi: &[T; N],
    r_lo: &[T; N],
    r_hi: &[T; N],
) -> bool {
    (0..N).all(|k| lo[k] <= hi[k] && lo[k] <= r_hi[k] && hi[k] >= r_lo[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Forecast, VehicleClass};

    /// A car 30 m ahead in the right lane of three at 20 m/s, changing left at 1 m/s.
    fn tube_of(forecast: Option<ForecastFrom<'_, '_, f64>>, braking: f64) -> Tube<f64, 20> {
        tube_over(None, forecast, braking)
    }

    /// [`tube_of`] predicted over `start` with [`Tube::predict`], or built by [`Tube::new`].
    fn tube_over(
        start: Option<Tube<f64, 20>>,
        forecast: Option<ForecastFrom<'_, '_, f64>>,
        braking: f64,
    ) -> Tube<f64, 20> {
        let o = Obstacle {
            id: 1,
            size: VehicleClass::PassengerCar.dimensions(),
            s: AxisState { p: 30.0, v: 20.0 },
            d: AxisState { p: 1.75, v: 1.0 },
        };
        let road = Road {
            lanes: 3,
            lane_width: 3.5,
            curvature: 0.0,
            curvature_ahead: Default::default(),
        };
        let set = crate::Settings::<f64>::paper();
        let queue = [f64::INFINITY; 20];
        let shown = (braking, &queue, forecast);
        let Some(mut t) = start else {
            return Tube::new(&o, shown, 2.0, &set.host, &set.output_box, &road, 0.25);
        };
        t.predict(&o, shown, 2.0, &set.host, &set.output_box, &road, 0.25);
        t
    }

    /// The planner predicts each tube over the one its slot held: every field and step must
    /// be written, none left from before. Over a tube of NaNs, and over a different
    /// obstacle's tube, the result is [`Tube::new`]'s bit for bit, with a forecast that
    /// covers only some steps, and braking.
    #[test]
    fn a_tube_predicted_over_another_is_the_new_tube() {
        let nan = Tube {
            s_lo: [f64::NAN; 20],
            s_hi: [f64::NAN; 20],
            d_lo: [f64::NAN; 20],
            d_hi: [f64::NAN; 20],
            margin_d: f64::NAN,
            margin_s: f64::NAN,
            hard_s_lo: [f64::NAN; 20],
            room_ahead: f64::NAN,
            rear_intrusion: f64::NAN,
        };
        let (s, d) = ([70.0; 8], [1.75; 8]);
        let fc = Forecast::centre(1, &s, &d);
        for (forecast, braking) in [(None, 0.0), (Some((&fc, 10.0)), 0.0), (None, -4.0)] {
            let fresh = tube_of(forecast, braking);
            let other = tube_of(None, -1.0);
            for start in [nan, other] {
                let t = tube_over(Some(start), forecast, braking);
                // `==` is false for any NaN left behind.
                assert_eq!(t, fresh, "{forecast:?} {braking}");
            }
        }
    }

    #[test]
    fn a_tube_follows_a_short_forecast_then_constant_velocity() {
        let cv = tube_of(None, 0.0);
        let half_d = cv.d_hi[0] - 1.75 - 0.25;
        // Constant velocity: the lane change stops at the middle lane's centre, 5.25 m,
        // which it reaches after 3.5 s (step 14), and the footprint moves 5 m a step.
        for k in 0..20 {
            let d = (1.75 + 0.25 * (k as f64 + 1.0)).min(5.25);
            assert!((cv.d_hi[k] - half_d - d).abs() < 1e-12, "step {k}");
            if k > 0 {
                assert!(
                    (cv.s_lo[k] - cv.s_lo[k - 1] - 5.0).abs() < 1e-12,
                    "step {k}"
                );
            }
        }
        // A forecast with points for 8 steps: those steps are the forecast's (holding the
        // car in its lane 40 m ahead), the rest constant velocity as without one.
        let (s, d) = ([70.0; 8], [1.75; 8]);
        let fc = Forecast::centre(1, &s, &d);
        let t = tube_of(Some((&fc, 10.0)), 0.0);
        for k in 0..20 {
            if k < 8 {
                assert!(
                    (t.s_lo[k] - (cv.s_lo[0] - 35.0 + 60.0)).abs() < 1e-12,
                    "step {k}"
                );
                assert!((t.d_lo[k] - (1.75 - half_d)).abs() < 1e-12, "step {k}");
            } else {
                assert_eq!(
                    (t.s_lo[k], t.s_hi[k], t.d_lo[k], t.d_hi[k], t.hard_s_lo[k]),
                    (
                        cv.s_lo[k],
                        cv.s_hi[k],
                        cv.d_lo[k],
                        cv.d_hi[k],
                        cv.hard_s_lo[k]
                    ),
                    "step {k}"
                );
            }
        }
        // Braking at 4 m/s^2, the car stops after 5 s (step 20) and its hard rear is that of
        // the braking car; the tube (constant velocity) is not moved by it.
        let b = tube_of(None, -4.0);
        for k in 0..20 {
            let t_k = 0.25 * (k as f64 + 1.0);
            let braked = 30.0 + 20.0 * t_k - 2.0 * t_k * t_k;
            let hard_cv = cv.hard_s_lo[k] - (30.0 + 20.0 * t_k);
            assert!(
                (b.hard_s_lo[k] - (braked + hard_cv)).abs() < 1e-9,
                "step {k}"
            );
            assert_eq!(b.s_lo[k], cv.s_lo[k], "step {k}");
        }
    }

    #[test]
    fn push_keeps_the_width_away_from_a_cut() {
        // Nominal [-0.6, 3.6], an obstacle edge at 3.7 to pass on its left, road up to 5.165.
        let (l, h) = push(-0.6, 3.6, 3.7, 5.165, 4.2);
        assert_eq!((l, h), (3.7, 5.165));
        // Cut from below inside the box: it shrinks from below, then grows above.
        let (l, h) = push(0.0, 4.0, 1.0, 10.0, 4.0);
        assert_eq!((l, h), (1.0, 5.0));
        // Crossed cuts stay crossed.
        let (l, h) = push(0.0, 4.0, 3.0, 2.0, 4.0);
        assert!(l > h);
        // No cut: unchanged.
        assert_eq!(push(0.0, 4.0, -10.0, 10.0, 4.0), (0.0, 4.0));
    }

    #[test]
    fn traversable_sees_a_box_that_jumps_faster_than_the_speed_bound() {
        // From d = 4.1 at 0.75 m/s at most: right of 3.97 until step 14, then left of 3.04
        // from step 15 (the end of one pass and the start of the next, as in the staggered
        // vans): 0.93 m in one 0.25 s step.
        let mut lo = [3.97; 20];
        let mut hi = [5.87; 20];
        for k in 15..20 {
            lo[k] = 1.14;
            hi[k] = 3.04;
        }
        assert!(!traversable(4.1, &lo, &hi, (-0.75, 0.75), 0.25));
        // At 3.8 m/s the same jump is one step's travel.
        assert!(traversable(4.1, &lo, &hi, (-3.8, 3.8), 0.25));
        // A box that starts out of a step's travel from the host.
        let (lo, hi) = ([5.0; 20], [6.0; 20]);
        assert!(!traversable(4.1, &lo, &hi, (-0.75, 0.75), 0.25));
        // Exact at the boundary: 0.9 m needs 0.9 / (0.75 * 0.25) = 4.8 steps; reachable at
        // step 5 (index 4), not at step 4 (index 3).
        let (mut lo, hi) = ([0.0; 20], [10.0; 20]);
        lo[4] = 5.0;
        assert!(traversable(4.1, &lo, &hi, (-0.75, 0.75), 0.25));
        lo[3] = 5.0;
        assert!(!traversable(4.1, &lo, &hi, (-0.75, 0.75), 0.25));
    }

    #[test]
    fn reach_envelope_brackets_every_rollout() {
        let z0 = AxisState { p: 1.5, v: 0.3 };
        let (lo, hi) = reach::<f64, 20>(
            z0,
            0.2,
            (&[-1.98; 20], &[1.98; 20]),
            1.0,
            1.0,
            (-3.0, 3.0),
            0.25,
        );
        let mut z = z0;
        let mut a: f64 = 0.2;
        for k in 0..20 {
            a = (a + if k % 3 == 0 { 0.9 } else { -0.7 }).clamp(-1.98, 1.98);
            z = z.step(a, 0.25);
            assert!(lo[k] <= z.p + 1e-12 && z.p <= hi[k] + 1e-12, "step {k}");
        }
    }

    #[test]
    fn a_vehicle_queues_behind_the_chain_ahead_of_it_in_its_lane() {
        let car = |s: f64, v: f64, d: f64, length: f64| Obstacle {
            id: 0,
            size: Dimensions { length, width: 2.0 },
            s: AxisState { p: s, v },
            d: AxisState { p: d, v: 0.0 },
        };
        // 0 follows 1 (4 m long, 1 m/s) which follows 2 (standing, 6 m long, 0.5 m to the
        // side: the footprints still overlap). 3 is in the next lane.
        let cars = [
            car(0.0, 10.0, 1.75, 4.0),
            car(20.0, 1.0, 1.75, 4.0),
            car(30.0, 0.0, 2.25, 6.0),
            car(5.0, 0.0, 5.25, 4.0),
        ];
        let ts = 0.5;
        let l: [f64; 4] = queue_limit(&cars, 0, ts);
        // Behind 1 at its constant velocity, bumper to bumper (4 m): 20 + t - 4; behind 2
        // (standing) through 1: 30 - 5 - 4 = 21.
        assert_eq!(l, [16.5, 17.0, 17.5, 18.0]);
        let l: [f64; 4] = queue_limit(&cars, 1, ts);
        assert_eq!(l, [25.0; 4]);
        // Nothing ahead in its lane, or not lane keeping: unlimited.
        assert!(queue_limit::<f64, 4>(&cars, 2, ts)
            .iter()
            .all(|x| x.is_infinite()));
        assert!(queue_limit::<f64, 4>(&cars, 3, ts)
            .iter()
            .all(|x| x.is_infinite()));
        let mut changing = cars;
        changing[0].d.v = -0.6;
        assert!(queue_limit::<f64, 4>(&changing, 0, ts)
            .iter()
            .all(|x| x.is_infinite()));
        // Already overlapping the one ahead (recorded tracks do): held where it is, never
        // predicted backwards.
        let close = [car(0.0, 10.0, 1.75, 4.0), car(3.0, 0.0, 1.75, 4.0)];
        assert_eq!(queue_limit::<f64, 2>(&close, 0, ts), [0.0; 2]);
    }
}
