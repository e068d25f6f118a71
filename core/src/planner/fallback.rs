//! The safe fallback: what the host does when no QP gives a plan.
//!
//! Longitudinally, brake as hard as the limits allow, reaching `a_min` at the jerk limit
//! and releasing to zero at standstill (never reversing). Laterally, cancel the lateral speed
//! within the lateral acceleration and jerk limits, so the host holds its line instead of
//! drifting. Closed form, O(N), finite for every validated input.

use super::{Frame, Settings};
use crate::model::{Control, EgoState};
use crate::real::Real;

/// The fallback inputs from the frame's state.
pub(crate) fn braking<T: Real, const N: usize, const M: usize>(
    set: &Settings<T>,
    f: &Frame<'_, T, N, M>,
) -> [Control<T>; N] {
    stop(
        set,
        f.ego,
        f.a_prev,
        f.rate_fraction,
        f.a_lat_lo,
        f.a_lat_hi,
    )
}

/// The planner's fallback from a state alone, for a caller that has no scene it can plan
/// this cycle (a missed deadline, a refused frame) but must still command something.
/// `applied` is the control in force (the start of the jerk ramp), commanded `elapsed`
/// seconds ago (the first step moves from it by at most `jerk * min(elapsed, ts)`);
/// `curvature` is the road's, for the lateral acceleration the passenger feels. O(N), no
/// allocation.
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
    let finite = ego.s.v.finite()
        && ego.d.v.finite()
        && applied.a_s.finite()
        && applied.a_d.finite()
        && elapsed.finite()
        && curvature.finite();
    if !finite {
        return [Control::default(); N];
    }
    let centripetal = ego.s.v * ego.s.v * curvature;
    let ll = &settings.lateral_limits;
    let fraction = (elapsed / settings.ts).min(T::one()).max(T::zero());
    stop(
        settings,
        ego,
        applied,
        fraction,
        ll.a_min - centripetal,
        ll.a_max - centripetal,
    )
}

fn stop<T: Real, const N: usize>(
    set: &Settings<T>,
    ego: EgoState<T>,
    a_prev: Control<T>,
    first_fraction: T,
    a_lat_lo: T,
    a_lat_hi: T,
) -> [Control<T>; N] {
    let ts = set.ts;
    let lon = &set.longitudinal_limits;
    let lat = &set.lateral_limits;
    let du_s = lon.jerk * ts;
    let du_d = lat.jerk * ts;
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
        let mut a_s = (a.a_s - du_s).max(lon.a_min);
        // Stop at standstill rather than reverse.
        if z.s.v + ts * a_s < T::zero() {
            a_s = -z.s.v / ts;
        }
        let want_d = -z.d.v / ts;
        let a_d = want_d
            .min(a.a_d + du_d)
            .max(a.a_d - du_d)
            .min(a_lat_hi)
            .max(a_lat_lo);
        a = Control { a_s, a_d };
        out[k] = a;
        z = z.step(a, ts);
    }
    out
}
