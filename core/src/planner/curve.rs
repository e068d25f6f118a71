//! The road's curvature over the horizon: the cruise speed and the lateral input bounds at
//! each step.

use super::*;

/// The cruise speed over the horizon and the bounds of the lateral input, with the road's
/// curvature as each step meets it. O(N).
///
/// Step `k` is taken `v0 t_k` ahead (no slower than now: a curve ahead is seen no later than
/// the host can reach it). A curve's speed is the one at which the curve alone takes the
/// comfort limit, `sqrt(a_max / |curvature|)`. The cruise speed is `cruise` held to the
/// curve speed at the host; below the present speed it is approached at half the
/// comfortable deceleration, not as fast as the cost would brake for it. Where the curve
/// tightens ahead, step `k` is also held to the curve speed of every later step `j` raised by
/// the comfortable deceleration over `t_j - t_k` (a careful driver is at a curve's speed when
/// it begins, not after), but never below the present speed less that deceleration: braking
/// harder than comfort for a curve is left to the lateral limits. The lateral bounds of step
/// `k` are [`Settings::lateral_bounds`] at that step's curvature and the speed the host slows to (the
/// cruise speed where it is below the present one), not the one it has, so that the far
/// steps of a curve it brakes for stay within reach of the lane. They shift only where the
/// curve alone takes more than the physical limit less the comfort limit
/// (`v^2 |curvature| > 4.02 m/s^2` with the paper's settings).
pub(crate) fn curve_ahead<T: Real, const N: usize>(
    set: &Settings<T>,
    road: &Road<T>,
    v0: T,
    cruise: T,
) -> CurveAhead<T, N> {
    let ts = set.ts;
    let v0 = v0.at_least(T::zero());
    let b = set.comfortable_braking;
    let v_max = set.longitudinal_limits.v_max;
    let a_max = set.lateral_limits.a_max;
    let t = |k: usize| T::from_int(k as u32 + 1) * ts;
    let curve_speed = |kappa: T| {
        let kappa = kappa.abs();
        if kappa > T::lit(1e-9) {
            (a_max / kappa).sqrt().at_most(v_max)
        } else {
            v_max
        }
    };
    let here = curve_speed(road.curvature);
    let held = cruise.at_most(v_max).at_most(here);
    let mut speed = [held; N];
    if held < v0 {
        for (k, v) in speed.iter_mut().enumerate() {
            *v = (v0 - T::lit(0.5) * b * t(k)).at_least(held);
        }
    }
    // Without points ahead the curvature is the host's at every step: the backward pass
    // finds nothing tighter, and the bounds change only with the speed (the f32 firmware
    // spent 15 % more per call computing them step by step on a straight road).
    let profiled = road.curvature_ahead.len > 0;
    let mut kappa = [road.curvature; N];
    if profiled {
        let mut later = v_max;
        for k in (0..N).rev() {
            kappa[k] = road.curvature_at(v0 * t(k));
            let own = curve_speed(road.curvature_at(v0 * (t(k) + T::lit(CURVE_LEAD))));
            if own < here {
                later = later.at_most(own);
            }
            speed[k] = speed[k].at_most(later.at_least(v0 - b * t(k)));
            later += T::lit(0.5) * b * ts;
        }
    }
    // The bounds are written into the value returned, not into locals copied into it.
    if !profiled && held >= v0 {
        let (lo, hi) = set.lateral_bounds(v0, road.curvature);
        CurveAhead {
            speed,
            a_lo: [lo; N],
            a_hi: [hi; N],
        }
    } else {
        let mut out = CurveAhead {
            speed,
            a_lo: [T::zero(); N],
            a_hi: [T::zero(); N],
        };
        for k in 0..N {
            (out.a_lo[k], out.a_hi[k]) = set.lateral_bounds(v0.at_most(speed[k]), kappa[k]);
        }
        out
    }
}

/// The loosest of per-step bounds: for a test whose `false` must prove the QP infeasible
/// under all of them ([`settles`]). O(N).
pub(super) fn hull<T: Real, const N: usize>(lo: &[T; N], hi: &[T; N]) -> (T, T) {
    let lo = lo.iter().fold(lo[0], |m, x| m.at_most(*x));
    let hi = hi.iter().fold(hi[0], |m, x| m.at_least(*x));
    (lo, hi)
}

/// How long before a tighter curve the cruise speed is at its curve speed, s: the QP tracks
/// a falling speed reference about this much behind (its cost weighs the deceleration and
/// the jerk against the speed error). Without it the host met the end of a clothoid into a
/// 150 m radius at 17.8 m/s against the 17.2 m/s the comfort limit allows there.
pub(super) const CURVE_LEAD: f64 = 1.0;

/// What [`curve_ahead`] finds, per step `0..N`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CurveAhead<T, const N: usize> {
    /// Cruise speed, m/s: the speed reference where nothing is in the way.
    pub speed: [T; N],
    /// Bounds of the lateral input, m/s^2.
    pub a_lo: [T; N],
    /// Bounds of the lateral input, m/s^2.
    pub a_hi: [T; N],
}
