//! The scalar the planner computes in: `f64` on a workstation, `f32` on an ECU whose FPU is
//! single precision.

use nalgebra::RealField;

/// A floating-point scalar the planner and its QP solver are generic over.
///
/// Implemented for `f32` and `f64`. The tolerances differ because the dual active-set solver
/// compares slacks and pivots against them (QP-STRUCTURE.md, "f32").
pub trait Real: RealField + Copy + Default {
    /// Primal feasibility tolerance of the QP solver, in the units of the constraint rows.
    const PRIMAL_TOL: Self;
    /// Relative pivot below which a new active row counts as linearly dependent. In f64 1e-10,
    /// not 1e-12: a row let in at a relative pivot of 5e-13 left a factor whose multipliers
    /// were rounding, and the next row to enter was dropped at once with a zero step and
    /// entered again, to the iteration cap, in a cold solve of a random lateral QP (qp.rs's
    /// random KKT test, case 2692, once `H^-1 f` was summed column by column).
    const PIVOT_TOL: Self;
    /// Largest multiplier the solver keeps, and largest step along a dependent entry's dual
    /// direction that it takes: past it the dual is unbounded to working precision, so the
    /// problem is infeasible (a row cancelled by rounding alone still blocks a dependent step,
    /// at a step near `1 / PIVOT_TOL` and more, and multipliers near `1e15` are moved by
    /// rounding alone; either way two rows then swap for ever).
    const DUAL_BOUND: Self;
    /// Relative violation of an original row that a solved point may show.
    const VERIFY_TOL: Self;
    /// Whether the solver reads a Gram entry of an input row from the stored `H^-1 a`
    /// (`m_(0,i) . m_q = e_i' H^-1 a_q`, one load) instead of computing it as a dot product
    /// of `m` rows (`N` products). The stored `H^-1 a` carries the rounding of a back
    /// substitution, up to `cond(R)` times that of `m`: in f64 far below every tolerance,
    /// in f32 enough to swap degenerate rows (the staggered-parked-vans closed loop then
    /// took 2 changes a step where it took none: 43 more over the recorded f32 calls).
    const INPUT_GRAM_FROM_Q: bool;
    /// The machine epsilon: the spacing of the numbers just above one.
    const EPSILON: Self;
    /// Convert a literal or a setting given in `f64`.
    fn lit(x: f64) -> Self;
    /// Convert an integer (one conversion instruction on an FPU; no double precision on
    /// the way, so f32 firmware calls no software `f64` helper).
    fn from_int(x: u32) -> Self;
    /// The integer part, saturating: negative values and NaN give 0 (one conversion
    /// instruction, no `f64` on the way).
    fn whole(self) -> u32;
    /// Widen to `f64` (for reporting and cross-checks).
    fn to_f64(self) -> f64;
    /// The larger of `self` and `lo` by one comparison (`lo` at a tie and when `self` is
    /// NaN, as `max` gives it): one `maxsd` on x86-64 and a compare and select on the
    /// Cortex-M4, where `max`'s NaN rules cost several instructions or a call to `fmaxf`.
    /// The planning path takes bounds from validated input, so `lo` is never NaN there.
    #[inline(always)]
    fn at_least(self, lo: Self) -> Self {
        if self > lo {
            self
        } else {
            lo
        }
    }
    /// The smaller of `self` and `hi` by one comparison; see [`Real::at_least`].
    #[inline(always)]
    fn at_most(self, hi: Self) -> Self {
        if self < hi {
            self
        } else {
            hi
        }
    }
}

impl Real for f64 {
    const PRIMAL_TOL: Self = 1e-9;
    const PIVOT_TOL: Self = 1e-10;
    const DUAL_BOUND: Self = 1e10;
    const VERIFY_TOL: Self = 1e-7;
    const INPUT_GRAM_FROM_Q: bool = true;
    const EPSILON: Self = f64::EPSILON;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn from_int(x: u32) -> Self {
        f64::from(x)
    }
    #[inline(always)]
    fn whole(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const PRIMAL_TOL: Self = 5e-5;
    const PIVOT_TOL: Self = 1e-4;
    const DUAL_BOUND: Self = 1e10;
    const VERIFY_TOL: Self = 1e-3;
    const INPUT_GRAM_FROM_Q: bool = false;
    const EPSILON: Self = f32::EPSILON;
    #[inline(always)]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn from_int(x: u32) -> Self {
        x as f32
    }
    #[inline(always)]
    fn whole(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

/// Seconds from `earlier` to `later` (nanoseconds of [`Scene::time_ns`](crate::Scene)'s
/// clock), or `None` when `later` is not after `earlier` or more than `u32::MAX` ns (4.29 s)
/// later: for the planner's memory that is long ago. Integer time keeps its resolution
/// however long the clock has run; only the difference, which is small, becomes `T` (an
/// f32 time of day lost a 25 ms step to rounding after 11 days).
#[inline]
pub fn seconds_between<T: Real>(later: u64, earlier: u64) -> Option<T> {
    let ns = later.checked_sub(earlier).filter(|&d| d > 0)?;
    let ns = u32::try_from(ns).ok()?;
    Some(T::from_int(ns) * T::lit(1e-9))
}

/// Dot product of two fixed-size vectors; the inner kernel of every solver iteration.
#[inline(always)]
pub(crate) fn dot<T: Real, const N: usize>(a: &[T; N], b: &[T; N]) -> T {
    // Four running sums, not one: the compiler may not reorder floating-point additions, so
    // a single chain is scalar and latency-bound; four independent ones fill SIMD lanes.
    let mut acc = [T::zero(); 4];
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        acc[i % 4] += *x * *y;
    }
    // Summed as pairs of lanes, (0, 1) + (2, 3): summed as (0 + 1) + (2 + 3), the x86-64
    // build put sums 0 and 2 in one register and shuffled both operands into that order for
    // every four products (a Gram entry of N = 20 cost 75 instructions; the mean planning
    // call fell by 97, the costliest by 4 %).
    (acc[0] + acc[2]) + (acc[1] + acc[3])
}

/// `max(1, |x|)`, the scale of a relative tolerance (plain comparisons: no NaN reaches it).
#[inline(always)]
pub(crate) fn abs_or_one<T: Real>(x: T) -> T {
    let a = x.abs();
    if a > T::one() {
        a
    } else {
        T::one()
    }
}

/// The smaller of two numbers that are not NaN (one comparison, not `min`'s NaN handling).
#[inline(always)]
pub(crate) fn smaller<T: Real>(a: T, b: T) -> T {
    if a < b {
        a
    } else {
        b
    }
}
