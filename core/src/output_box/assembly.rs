//! The box of one cycle assembled from its parts (eq. 8, rules 1-5 of the module above):
//! the obstacles' sides cut the nominal box about the previous plan along the road, then
//! across it where the longitudinal box meets their tubes; the cut box is pushed and relaxed
//! to what the host can reach. The planners call these with the sides they chose.

use super::{push, relax, OutputBox, Side, Tube};
use crate::real::Real;

/// How far inside the corridor the obstacles leave the lateral reference is put where the
/// corridor excludes the target lane's centre, m ([`Cuts::reference`]): room for a pass's
/// drift (the bicycle plant's one-cycle tracking error stays under 4 cm, but a pass lasts
/// seconds). In recorded traffic the corridor's middle instead brought one run of hard
/// braking the situation did not require (US-101, a start 2 m behind a slower car).
const CORRIDOR_INSET: f64 = 0.5;

/// The side of every obstacle and, for a pass, the step from which it applies: before it
/// the host stays behind the obstacle (a pass that begins by following, so that a host
/// close behind a slower vehicle can still overtake it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sides<const M: usize> {
    pub side: [Side; M],
    pub from: [usize; M],
    /// For an obstacle followed because its pass was given up: the id of the vehicle beside
    /// the host's path that the pass left no side (ROCMPC remembers it, so that the pass is
    /// not begun again next cycle only to be given up once more).
    pub blocked_by: [Option<(u32, Side)>; M],
}

impl<const M: usize> Sides<M> {
    /// Every pass from the first step.
    pub fn of(side: [Side; M]) -> Self {
        Sides {
            side,
            from: [0; M],
            blocked_by: [None; M],
        }
    }
}

/// What one cycle's box is assembled from, in the planning frame (`s` relative to the host):
/// the obstacles' tubes, the box's centre and half size (rule 1), the road's limits (rule 2)
/// and what the host can reach (rule 5). Prepared once per cycle, shared by every box the
/// cycle tries.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoxInputs<'a, T, const N: usize, const M: usize> {
    /// The obstacles' tubes, in scene order (`None` past the scene's obstacles), built in
    /// the caller's buffer: the frame refers to them rather than moving 6.7 kB (f64, eight
    /// obstacles) out of the function that builds it and out of a `Result`, twice a call.
    pub tubes: &'a [Option<Tube<T, N>>; M],
    /// Rule 1: the centre of the box at each step, the previous plan or the free response.
    pub centre_s: [T; N],
    /// Rule 1, across the road.
    pub centre_d: [T; N],
    /// Half the box's nominal length.
    pub half_s: T,
    /// Half the box's nominal width.
    pub half_d: T,
    /// Rule 2: road limits of the host centre, with the edge margin.
    pub d_min: T,
    /// Rule 2, the left edge.
    pub d_max: T,
    /// Road limits of the host centre where it would leave the road.
    pub d_min_hard: T,
    /// The left edge's.
    pub d_max_hard: T,
    /// What the host can reach across the road at each step (lower, upper).
    pub reach_d: ([T; N], [T; N]),
    /// What the host can reach along the road braking at most at the margin deceleration
    /// and no further than standstill: where a margin asks for more, it gives (rule 5),
    /// down to the hard set.
    pub reach_s: ([T; N], [T; N]),
    /// Share of a rear margin the host is in that is restored per step (`ts` over
    /// `margin_recovery_time`).
    pub fade: T,
}

/// The longitudinal box for `sides`: nominal about the centre, cut by `Behind` / `Ahead`
/// obstacles at every step, pushed (rules 1, 3, 4). O(M N).
pub(crate) fn longitudinal_box<T: Real, const N: usize, const M: usize>(
    b: &BoxInputs<'_, T, N, M>,
    sides: &Sides<M>,
) -> ([T; N], [T; N]) {
    let inf = T::one() / T::zero();
    // One local returned whole, as in `reach`: written in the return slot, not copied there.
    let mut bx = ([T::zero(); N], [T::zero(); N]);
    let mut hard_lo = [-inf; N];
    let mut hard_hi = [inf; N];
    let mut cut_lo = [-inf; N];
    let mut cut_hi = [inf; N];
    // A rear margin the host is in now is restored linearly over
    // `margin_recovery_time`: the share still given up falls by `fade` per step.
    let fade = b.fade;
    // Obstacle by obstacle, each a pass over the steps (O(M N)).
    for ((tube, side), from) in b.tubes.iter().zip(&sides.side).zip(&sides.from) {
        let Some(tube) = tube else { continue };
        // A pass that begins by following (`from > 0`) is behind the obstacle until then.
        let behind_until = match side {
            Side::Behind => N,
            Side::Left | Side::Right => (*from).min(N),
            _ => 0,
        };
        let mut share = T::one();
        for k in 0..behind_until {
            share = (share - fade).at_least(T::zero());
            let soft = tube.s_lo[k] + tube.rear_intrusion * share;
            cut_hi[k] = cut_hi[k].at_most(soft);
            hard_hi[k] = hard_hi[k].at_most(tube.hard_s_lo[k]);
        }
        if *side == Side::Ahead {
            for k in 0..N {
                cut_lo[k] = cut_lo[k].at_least(tube.s_hi[k]);
                hard_lo[k] = hard_lo[k].at_least(tube.s_hi[k] - tube.margin_s);
            }
        }
    }
    for k in 0..N {
        let c = b.centre_s[k];
        (bx.0[k], bx.1[k]) = push(
            c - b.half_s,
            c + b.half_s,
            cut_lo[k],
            cut_hi[k],
            b.half_s + b.half_s,
        );
    }
    // Rule 5 along the road too: a host already inside a margin (a lead that braked, a
    // vehicle that cut in close) closes the margin at the comfortable deceleration
    // rather than give up the plan or restore the margin at the limit; the hard set
    // where the footprints touch stays, and may ask for more, up to the limit.
    relax(
        &mut bx.0,
        &mut bx.1,
        &hard_lo,
        &hard_hi,
        &b.reach_s.0,
        &b.reach_s.1,
    );
    // Where an upper bound now rides the comfortable reach, the nominal box's lower
    // bound (the previous plan's centre less half the box) gives way down to that reach
    // too, so that closing the margin at the comfortable deceleration is a plan the box
    // admits; an obstacle's cut from below stays.
    if (0..N).any(|k| bx.1[k] == b.reach_s.0[k]) {
        for k in 0..N {
            bx.0[k] = bx.0[k].at_most(b.reach_s.0[k]).at_least(cut_lo[k]);
        }
    }
    bx
}

/// The whole box `sides` leave, with the lateral cuts it was built from (rules 1-5): with
/// `feedback` (ROCMPC) the lateral box is the nominal box about the previous plan, cut and
/// pushed; without it (enumerated MPC) the road between the cuts. O(M N).
pub(crate) fn assemble<T: Real, const N: usize, const M: usize>(
    b: &BoxInputs<'_, T, N, M>,
    sides: &Sides<M>,
    feedback: bool,
) -> (OutputBox<T, N>, Cuts<T, N>) {
    let (s_lo, s_hi) = longitudinal_box(b, sides);
    let cuts = lateral_cuts(b, sides, &s_lo, &s_hi);
    let (d_lo, d_hi) = cuts.lateral_box(b, feedback);
    let bx = OutputBox {
        s_lo,
        s_hi,
        d_lo,
        d_hi,
    };
    (bx, cuts)
}

/// The lateral cuts of the road edges and of the `Left` / `Right` obstacles, at the steps
/// where the longitudinal box meets their tubes. O(M N).
pub(crate) fn lateral_cuts<T: Real, const N: usize, const M: usize>(
    b: &BoxInputs<'_, T, N, M>,
    sides: &Sides<M>,
    s_lo: &[T; N],
    s_hi: &[T; N],
) -> Cuts<T, N> {
    let mut c = Cuts::road(b);
    for (j, tube) in b.tubes.iter().enumerate() {
        if let Some(tube) = tube {
            let mut meets = tube.meets(s_lo, s_hi);
            for m in meets.iter_mut().take(sides.from[j]) {
                *m = false;
            }
            c.cut(tube, &meets, sides.side[j]);
        }
    }
    c
}

/// The lateral cuts of the road and the obstacles: with their margins (`lo`, `hi`) and
/// without (`hard_lo`, `hard_hi`, where footprints would touch or leave the road).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cuts<T, const N: usize> {
    pub lo: [T; N],
    pub hi: [T; N],
    pub hard_lo: [T; N],
    pub hard_hi: [T; N],
}

impl<T: Real, const N: usize> Cuts<T, N> {
    /// The road alone: edge margin soft, the road edge itself hard.
    pub fn road<const M: usize>(b: &BoxInputs<'_, T, N, M>) -> Self {
        Cuts {
            lo: [b.d_min; N],
            hi: [b.d_max; N],
            hard_lo: [b.d_min_hard; N],
            hard_hi: [b.d_max_hard; N],
        }
    }

    /// Apply one obstacle's side at the steps in `meets`.
    pub fn cut(&mut self, tube: &Tube<T, N>, meets: &[bool; N], side: Side) {
        for k in 0..N {
            if !meets[k] {
                continue;
            }
            match side {
                Side::Left => {
                    self.lo[k] = self.lo[k].at_least(tube.d_hi[k]);
                    self.hard_lo[k] = self.hard_lo[k].at_least(tube.d_hi[k] - tube.margin_d);
                }
                Side::Right => {
                    self.hi[k] = self.hi[k].at_most(tube.d_lo[k]);
                    self.hard_hi[k] = self.hard_hi[k].at_most(tube.d_lo[k] + tube.margin_d);
                }
                _ => {}
            }
        }
    }

    /// The lateral reference over the horizon: the target lane's centre, except at the steps
    /// where the corridor the obstacles leave excludes it; there the point nearest to it
    /// [`CORRIDOR_INSET`] inside the corridor (the corridor's middle where it is narrower than
    /// twice that). A driver passes with room to spare, not along the edge of the margin:
    /// with the target lane's centre as the reference throughout, ROCMPC's plans pressed on
    /// the margin's edge for the whole pass (s2-straight-car-50: at 3.59 m, the edge), so each
    /// cycle's tracking error on the bicycle took the host across it and the next plan pushed
    /// it back (a lateral jerk of 2.5 m/s^3 against MPC's 1.0). Enumerated MPC steered for the
    /// middle of its box wherever any cut narrowed it; both planners now use this rule. O(N).
    pub fn reference(&self, lane_d: T) -> [T; N] {
        let inset = T::lit(CORRIDOR_INSET);
        let mut d_ref = [lane_d; N];
        for (k, r) in d_ref.iter_mut().enumerate() {
            let (lo, hi) = (self.lo[k], self.hi[k]);
            if lane_d < lo || lane_d > hi {
                *r = if hi - lo < inset + inset {
                    (lo + hi) * T::lit(0.5)
                } else {
                    lane_d.at_least(lo + inset).at_most(hi - inset)
                };
            }
        }
        d_ref
    }

    /// The lateral box: with `feedback` (ROCMPC) the nominal box about the previous plan,
    /// cut and pushed (rules 1-4), else the road between the cuts; then relaxed to what the
    /// host can reach (rule 5).
    pub fn lateral_box<const M: usize>(
        &self,
        b: &BoxInputs<'_, T, N, M>,
        feedback: bool,
    ) -> ([T; N], [T; N]) {
        // One local returned whole, as in `reach`.
        let mut bx = self.nominal_box(b, feedback);
        relax(
            &mut bx.0,
            &mut bx.1,
            &self.hard_lo,
            &self.hard_hi,
            &b.reach_d.0,
            &b.reach_d.1,
        );
        bx
    }

    /// The lateral box before rule 5: with `feedback` the nominal box about the previous
    /// plan, cut and pushed (rules 1-4), else the road between the cuts.
    pub fn nominal_box<const M: usize>(
        &self,
        b: &BoxInputs<'_, T, N, M>,
        feedback: bool,
    ) -> ([T; N], [T; N]) {
        // One local returned whole, as in `reach`.
        let mut bx = ([T::zero(); N], [T::zero(); N]);
        if !feedback {
            bx = (self.lo, self.hi);
        } else {
            for k in 0..N {
                let c = b.centre_d[k];
                (bx.0[k], bx.1[k]) = push(
                    c - b.half_d,
                    c + b.half_d,
                    self.lo[k],
                    self.hi[k],
                    b.half_d + b.half_d,
                );
            }
        }
        bx
    }
}
