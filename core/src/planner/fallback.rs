//! The safe fallback: what the host does when no QP gives a plan.
//!
//! Longitudinally, brake as hard as the limits allow, reaching `a_min` at the jerk limit
//! and releasing to zero at standstill (never reversing). Laterally, cancel the lateral speed
//! within the lateral acceleration and jerk limits, so the host holds its line instead of
//! drifting. Closed form, O(N), finite for every validated input.

use super::{Frame, Settings};
use crate::model::Control;
use crate::real::Real;

/// The fallback inputs from the frame's state.
pub(crate) fn braking<T: Real, const N: usize, const M: usize>(
    set: &Settings<T>,
    f: &Frame<'_, T, N, M>,
) -> [Control<T>; N] {
    let ts = set.ts;
    let lon = &set.longitudinal_limits;
    let lat = &set.lateral_limits;
    let du_s = lon.jerk * ts;
    let du_d = lat.jerk * ts;
    let mut out = [Control::default(); N];
    let mut z = f.ego;
    let mut a = f.a_prev;
    for k in 0..N {
        let mut a_s = (a.a_s - du_s).max(lon.a_min);
        // Stop at standstill rather than reverse.
        if z.s.v + ts * a_s < T::zero() {
            a_s = -z.s.v / ts;
        }
        let want_d = -z.d.v / ts;
        let a_d = want_d
            .min(a.a_d + du_d)
            .max(a.a_d - du_d)
            .min(f.a_lat_hi)
            .max(f.a_lat_lo);
        a = Control { a_s, a_d };
        out[k] = a;
        z = z.step(a, ts);
    }
    out
}
