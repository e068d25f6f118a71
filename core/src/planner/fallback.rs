//! The fallbacks: what the host does when no QP gives a plan.
//!
//! [`minimal_risk`] is the planner's: brake only as hard as the nearest vehicle ahead in the
//! host's path requires (at least gently, [`GENTLE`]), reaching that deceleration at the
//! jerk limit and releasing to zero at standstill (never reversing); laterally, settle on the
//! nearest lane centre (the lane held, or the one a lane change has mostly reached) within the
//! lateral limits. A follower is not braked into: it answers for the gap (RSS), and a
//! self-inflicted emergency stop is what got the host rear-ended in recorded traffic.
//!
//! [`safe_stop`] is for callers with no scene to plan (a missed deadline, a refused frame): it
//! knows no obstacles, so it brakes at the limit and damps the lateral speed.
//!
//! Closed form, O(M + N), finite for every validated input.

use super::{Frame, Settings};
use crate::model::{Control, EgoState};
use crate::real::Real;

/// The smallest deceleration of the minimal-risk fallback, m/s^2: with nothing ahead that
/// asks for more, the host slows gently rather than hold a speed no plan vouches for.
pub const GENTLE: f64 = 1.0;
/// Gap the minimal-risk fallback keeps to a vehicle ahead at standstill, m.
const STANDSTILL_GAP: f64 = 2.0;
/// Gains of the lane hold: `a_d = K_P (d_lane - d) - K_D v_d` (critically damped at
/// 0.7 rad/s, slow enough to stay within the lateral jerk limit).
const K_P: f64 = 0.5;
const K_D: f64 = 1.4;

/// The minimal-risk fallback from the frame's state and obstacles.
pub(crate) fn minimal_risk<T: Real, const N: usize, const M: usize>(
    set: &Settings<T>,
    f: &Frame<'_, T, N, M>,
) -> [Control<T>; N] {
    let half = T::lit(0.5);
    let mut need = T::lit(GENTLE);
    for o in f.obstacles.iter().take(M) {
        let rel = o.s.p - f.s0;
        let beside = (o.d.p - f.ego.d.p).abs() >= half * (o.size.width + set.host.width);
        if rel <= T::zero() || beside {
            continue;
        }
        let gap = rel - half * (o.size.length + set.host.length) - T::lit(STANDSTILL_GAP);
        let closing = f.ego.s.v - o.s.v;
        if closing > T::zero() {
            need = need.max(closing * closing / (T::lit(2.0) * gap.max(T::lit(0.5))));
        }
    }
    let lon = &set.longitudinal_limits;
    let a_target = (-need).max(lon.a_min);
    let w = f.road.lane_width;
    let top = T::from_int(u32::from(f.road.lanes.max(1) - 1));
    // The lane the host is in, or mostly in after a second more of its lateral motion.
    let ahead = (f.ego.d.p + f.ego.d.v) / w - half;
    let lane = ahead.round().max(T::zero()).min(top);
    let lane_d = (lane + half) * w;
    // Keeping the footprint on the road comes before comfort: where cancelling the lateral
    // speed within the comfort limits would take it over an edge (a plant that overshot a
    // lane change into the edge margin), the fallback uses what the tyres can give, at once
    // (in `s3-cutin-van-50` on the bicycle the lane hold at 1.98 m/s^2 and the comfort jerk
    // left the road).
    let v_d = f.ego.d.v;
    // What the comfort limits leave to cancel the lateral speed with, > 0 (none, where a
    // curve takes the whole comfort interval to one side).
    let brake_d = if v_d > T::zero() {
        -f.curve.a_lo[0]
    } else {
        f.curve.a_hi[0]
    }
    .max(T::lit(1e-3));
    let stop_d = f.ego.d.p + v_d * v_d.abs() / (T::lit(2.0) * brake_d);
    let edge = half * set.host.width;
    let leaves = stop_d > f.boxing.d_max_hard - edge || stop_d < f.boxing.d_min_hard + edge;
    let (lat, lat_jerk, lane_d) = if leaves {
        // Cancel the lateral speed at the physical limit, reached within one step.
        let phys = set.lateral_physical_limit;
        let c = f.ego.s.v * f.ego.s.v * f.road.curvature;
        let lat = ((-phys - c).max(-phys), (phys - c).min(phys));
        (lat, phys / set.ts, None)
    } else {
        let lat = (f.curve.a_lo[0], f.curve.a_hi[0]);
        (lat, set.lateral_limits.jerk, Some(lane_d))
    };
    stop(
        set,
        f.ego,
        f.a_prev,
        f.rate_fraction,
        (lat, lat_jerk),
        a_target,
        lane_d,
    )
}

/// The planner's fallback from a state alone, for a caller that has no scene it can plan
/// this cycle (a missed deadline, a refused frame) but must still command something: brake
/// at the limit, damp the lateral speed. `applied` is the control in force (the start of the
/// jerk ramp), commanded `elapsed` seconds ago (the first step moves from it by at most
/// `jerk * min(elapsed, ts)`); `curvature` is the road's, for the lateral acceleration the
/// passenger feels. The lateral command never leaves the physical limit
/// ([`Settings::lateral_physical_limit`]), whatever the curvature. O(N), no allocation.
///
/// Non-finite inputs give zero controls rather than NaN: a caller in that state knows nothing
/// better than to hold.
pub fn safe_stop<T: Real, const N: usize>(
    settings: &Settings<T>,
    ego: EgoState<T>,
    applied: Control<T>,
    elapsed: T,
    curvature: T,
) -> [Control<T>; N] {
    let finite = ego.s.v.is_finite()
        && ego.d.v.is_finite()
        && applied.a_s.is_finite()
        && applied.a_d.is_finite()
        && elapsed.is_finite()
        && curvature.is_finite();
    if !finite {
        return [Control::default(); N];
    }
    let fraction = (elapsed / settings.ts).min(T::one()).max(T::zero());
    stop(
        settings,
        ego,
        applied,
        fraction,
        (
            settings.lateral_bounds(ego.s.v, curvature),
            settings.lateral_limits.jerk,
        ),
        settings.longitudinal_limits.a_min,
        None,
    )
}

/// Ramp the longitudinal acceleration to `a_target` at the jerk limit (stopping at
/// standstill), and the lateral one towards `lane_d` (or to cancel the lateral speed) within
/// `lat.0` and the lateral jerk `lat.1`. O(N).
fn stop<T: Real, const N: usize>(
    set: &Settings<T>,
    ego: EgoState<T>,
    a_prev: Control<T>,
    first_fraction: T,
    lat: ((T, T), T),
    a_target: T,
    lane_d: Option<T>,
) -> [Control<T>; N] {
    let ts = set.ts;
    let lon = &set.longitudinal_limits;
    let du_s = lon.jerk * ts;
    let ((lat_lo, lat_hi), lat_jerk) = lat;
    let du_d = lat_jerk * ts;
    let mut out = [Control::default(); N];
    let mut z = ego;
    let mut a = a_prev;
    for k in 0..N {
        // The first step has had only part of a step to move from what was commanded.
        let (du_s, du_d) = if k == 0 {
            (du_s * first_fraction, du_d * first_fraction)
        } else {
            (du_s, du_d)
        };
        let mut a_s = a_target
            .min(a.a_s + du_s)
            .max(a.a_s - du_s)
            .max(lon.a_min)
            .min(lon.a_max);
        // Stop at standstill rather than reverse.
        if z.s.v + ts * a_s < T::zero() {
            a_s = -z.s.v / ts;
        }
        // No sideways motion without forward speed: a car cannot move across the road at a
        // standstill, so below 2 m/s the lateral speed is only cancelled.
        let want_d = match lane_d {
            Some(c) if z.s.v > T::lit(2.0) => T::lit(K_P) * (c - z.d.p) - T::lit(K_D) * z.d.v,
            _ => -z.d.v / ts,
        };
        let a_d = want_d
            .min(a.a_d + du_d)
            .max(a.a_d - du_d)
            .min(lat_hi)
            .max(lat_lo);
        a = Control { a_s, a_d };
        out[k] = a;
        z = z.step(a, ts);
    }
    out
}
