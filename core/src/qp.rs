//! The condensed QP of one axis (QP-STRUCTURE.md): the cost of eq. 5 in the inputs, and the
//! rows of eq. 6-8 plus the speed limits, all constant; only `f` and the bounds change per
//! step.

use crate::model::{cast_real, AxisState, Cast};
use crate::prediction::{free_response, Prediction};
use crate::real::{dot, Real};
use crate::solver::{Ldp, Rows, Solution, SolveStatus, SolverSettings, WorkingSet, BLOCKS};
use nalgebra::SMatrix;

/// Block index of the input bounds (eq. 6): rows of the identity.
pub const INPUT: usize = 0;
/// Block index of the rate bounds (eq. 7): rows of the difference matrix `D`.
pub const RATE: usize = 1;
/// Block index of the output box (eq. 8): rows of `G_p`.
pub const POSITION: usize = 2;
/// Block index of the speed limits: rows of `G_v`.
pub const VELOCITY: usize = 3;

/// Weights of one axis' cost: `sum q (p - p_ref)^2 + q_v (v - v_ref)^2 + r a^2 + s (da)^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisWeights<T> {
    /// Position tracking.
    pub q: T,
    /// Velocity tracking.
    pub q_v: T,
    /// Input (acceleration).
    pub r: T,
    /// Input rate (jerk times `Ts`).
    pub s: T,
}

impl<T: Real, U: Real> Cast<AxisWeights<U>> for AxisWeights<T> {
    fn cast(&self) -> AxisWeights<U> {
        AxisWeights {
            q: cast_real(self.q),
            q_v: cast_real(self.q_v),
            r: cast_real(self.r),
            s: cast_real(self.s),
        }
    }
}

impl<T: Real, U: Real> Cast<AxisLimits<U>> for AxisLimits<T> {
    fn cast(&self) -> AxisLimits<U> {
        AxisLimits {
            a_min: cast_real(self.a_min),
            a_max: cast_real(self.a_max),
            jerk: cast_real(self.jerk),
            v_min: cast_real(self.v_min),
            v_max: cast_real(self.v_max),
        }
    }
}

/// Per-axis limits: input (6), rate (7) and speed bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits<T> {
    /// Acceleration bounds, m/s^2.
    pub a_min: T,
    /// Acceleration bounds, m/s^2.
    pub a_max: T,
    /// Largest change of acceleration per second (jerk), m/s^3.
    pub jerk: T,
    /// Speed bounds, m/s.
    pub v_min: T,
    /// Speed bounds, m/s.
    pub v_max: T,
}

/// Per-step data of one axis: where it starts, what it tracks, what bounds its output.
#[derive(Clone, Copy, Debug)]
pub struct AxisStep<T, const N: usize> {
    /// Initial state.
    pub z0: AxisState<T>,
    /// Input applied in the previous cycle (the rate bound of step 0 refers to it).
    pub a_prev: T,
    /// Reference positions of steps 1..=N.
    pub p_ref: [T; N],
    /// Reference velocity of steps 1..=N.
    pub v_ref: [T; N],
    /// Output box, positions of steps 1..=N.
    pub p_lo: [T; N],
    /// Output box, positions of steps 1..=N.
    pub p_hi: [T; N],
    /// Input bounds of steps 0..N (already shifted, e.g. by the curvature each step
    /// meets).
    pub a_lo: [T; N],
    /// Input bounds of steps 0..N.
    pub a_hi: [T; N],
    /// Speed bounds of this step (within the axis' `v_min`/`v_max`; across the road they
    /// shrink with the forward speed).
    pub v_lo: T,
    /// Speed bounds of this step.
    pub v_hi: T,
    /// Largest change of the first input from `a_prev`: `jerk * ts` when `a_prev` was
    /// commanded a whole step ago, `jerk * elapsed` when the planner is called faster (the
    /// actuator has had only `elapsed` to change it). The other steps' rate rows stay
    /// `jerk * ts`.
    pub first_rate: T,
}

/// Magnitude of a linear-term entry below which it is treated as zero (see [`AxisQp::data`]):
/// 1e-20, against solver tolerances of 1e-9 (f64) and 5e-5 (f32).
pub const NEGLIGIBLE: f64 = 1e-20;

/// One axis' QP in the form a solver takes: `min 1/2 a'Ha + f'a, lo <= A a <= hi`.
#[derive(Clone, Copy, Debug)]
pub struct QpData<T, const N: usize> {
    /// Linear term.
    pub f: [T; N],
    /// Row bounds per block (`-inf`/`+inf` where absent).
    pub lo: [[T; N]; BLOCKS],
    /// Row bounds per block.
    pub hi: [[T; N]; BLOCKS],
    /// Constant term, so that `J = 1/2 a'Ha + f'a + c` is the full cost of eq. 5.
    pub c: T,
}

/// The constant part of one axis QP, built once.
#[derive(Clone, Debug)]
pub struct AxisQp<T: Real, const N: usize> {
    /// Sampling time, s.
    pub ts: T,
    /// Cost weights.
    pub weights: AxisWeights<T>,
    /// Limits.
    pub limits: AxisLimits<T>,
    h: SMatrix<T, N, N>,
    rows: AxisRows<T>,
    ldp: Ldp<T, N>,
}

/// The rows `[I; D; G_p; G_v]` of every axis QP, applied through their structure: the
/// input itself, its differences, and the double integrator's running sums. O(N).
#[derive(Clone, Copy, Debug)]
pub struct AxisRows<T> {
    ts: T,
}

impl<T: Real, const N: usize> Rows<T, N> for AxisRows<T> {
    #[inline]
    fn apply(&self, a: &[T; N]) -> [[T; N]; BLOCKS] {
        let ts = self.ts;
        let half_ts2 = T::lit(0.5) * ts * ts;
        let mut y = [[T::zero(); N]; BLOCKS];
        // The input and its differences vectorise; only the running sums are a chain.
        y[INPUT] = *a;
        let mut prev = T::zero();
        for (r, ak) in y[RATE].iter_mut().zip(a) {
            *r = *ak - prev;
            prev = *ak;
        }
        let (mut p, mut v) = (T::zero(), T::zero());
        for k in 0..N {
            p += ts * v + half_ts2 * a[k];
            v += ts * a[k];
            y[POSITION][k] = p;
            y[VELOCITY][k] = v;
        }
        y
    }

    fn dense(&self) -> [SMatrix<T, N, N>; BLOCKS] {
        let pr = Prediction::<T, N>::new(self.ts);
        let mut d = SMatrix::<T, N, N>::identity();
        for k in 1..N {
            d[(k, k - 1)] = -T::one();
        }
        [SMatrix::<T, N, N>::identity(), d, pr.g_p, pr.g_v]
    }
}

impl<T: Real, const N: usize> AxisQp<T, N> {
    /// Build `H`, the rows `A = [I; D; G_p; G_v]` and their factorisation. `None` when `H`
    /// is not positive definite (non-positive input weight).
    pub fn new(ts: T, weights: AxisWeights<T>, limits: AxisLimits<T>) -> Option<Self> {
        let rows = AxisRows { ts };
        let a: [SMatrix<T, N, N>; BLOCKS] = rows.dense();
        let (d, g_p, g_v) = (a[RATE], a[POSITION], a[VELOCITY]);
        // H = G_p' Q G_p + G_v' Q_v G_v + R + D' S D, written out: generic nalgebra operators
        // on a `RealField` parameter resolve to the scalar product.
        let mut h = SMatrix::<T, N, N>::zeros();
        for i in 0..N {
            for j in 0..N {
                let mut acc = if i == j { weights.r } else { T::zero() };
                for k in 0..N {
                    acc += weights.q * g_p[(k, i)] * g_p[(k, j)]
                        + weights.q_v * g_v[(k, i)] * g_v[(k, j)]
                        + weights.s * d[(k, i)] * d[(k, j)];
                }
                h[(i, j)] = acc;
            }
        }
        let ldp = Ldp::new(&h, &rows)?;
        Some(AxisQp {
            ts,
            weights,
            limits,
            h,
            rows,
            ldp,
        })
    }

    /// The constant Hessian.
    pub fn hessian(&self) -> &SMatrix<T, N, N> {
        &self.h
    }

    /// Row `i` of block `b` of the constant constraint matrix, from its structure (the dense
    /// blocks are not kept: they would double the planner's memory for no use on the planning
    /// path).
    pub fn row(&self, b: usize, i: usize) -> [T; N] {
        let ts = self.ts;
        let mut out = [T::zero(); N];
        for j in 0..=i.min(N - 1) {
            out[j] = match b {
                INPUT => T::from_int(u32::from(j == i)),
                RATE if j == i => T::one(),
                RATE if j + 1 == i => -T::one(),
                RATE => T::zero(),
                POSITION => ts * ts * (T::from_int((i - j) as u32) + T::lit(0.5)),
                _ => ts,
            };
        }
        out
    }

    /// Assemble `f`, `c` and the bounds for one step: O(N^2), no allocation.
    pub fn data(&self, st: &AxisStep<T, N>) -> QpData<T, N> {
        let w = &self.weights;
        let lim = &self.limits;
        let (fp, fv) = free_response::<T, N>(st.z0, self.ts);
        let mut ep = [T::zero(); N];
        let mut ev = [T::zero(); N];
        let mut c = T::lit(0.5) * w.s * st.a_prev * st.a_prev;
        // A zero position weight (the longitudinal axis) makes every position term a signed
        // zero, which adds nothing to `c` and, once `f` is cleaned of negligible entries
        // below, nothing to `f`: those terms are left out, with the same result bit for bit.
        let position = w.q != T::zero();
        if position {
            for k in 0..N {
                ep[k] = (fp[k] - st.p_ref[k]) * w.q;
                ev[k] = (fv[k] - st.v_ref[k]) * w.q_v;
                c += T::lit(0.5) * ((fp[k] - st.p_ref[k]) * ep[k] + (fv[k] - st.v_ref[k]) * ev[k]);
            }
        } else {
            for k in 0..N {
                ev[k] = (fv[k] - st.v_ref[k]) * w.q_v;
                c += T::lit(0.5) * ((fv[k] - st.v_ref[k]) * ev[k]);
            }
        }
        // f = G_p' Q e_p + G_v' Q_v e_v - D' S e_0 a_prev. Both G are Toeplitz, so
        // (G_p' e)_j = Ts^2 (S1_j + S0_j / 2) and (G_v' e)_j = Ts S0_j with the suffix sums
        // S0_j = sum_{k>=j} e_k and S1_j = sum_{k>=j} (k - j) e_k = S1_{j+1} + S0_{j+1}: O(N).
        let ts = self.ts;
        let mut f = [T::zero(); N];
        let (mut s0p, mut s1p, mut s0v) = (T::zero(), T::zero(), T::zero());
        if position {
            for j in (0..N).rev() {
                s1p += s0p;
                s0p += ep[j];
                s0v += ev[j];
                f[j] = ts * ts * (s1p + T::lit(0.5) * s0p) + ts * s0v;
            }
        } else {
            for j in (0..N).rev() {
                s0v += ev[j];
                f[j] = ts * s0v;
            }
        }
        f[0] -= w.s * st.a_prev;
        // A closed loop that has settled leaves speeds and accelerations decaying towards zero
        // (1e-36 and less), and products of those fall into the subnormal range of f32, where
        // every operation of the solve takes a microcode assist (measured on x86: the f32
        // step's p99 tripled). An entry this small moves the optimum by far less than any
        // solver tolerance, so it is zero; downstream of `f` nothing else gets that small.
        for fj in f.iter_mut() {
            if fj.abs() < T::lit(NEGLIGIBLE) {
                *fj = T::zero();
            }
        }

        let inf = T::one() / T::zero();
        let du = lim.jerk * ts;
        // Block by block, each a loop of its own that vectorises.
        let mut lo = [[-inf; N]; BLOCKS];
        let mut hi = [[inf; N]; BLOCKS];
        (lo[INPUT], hi[INPUT]) = (st.a_lo, st.a_hi);
        (lo[RATE], hi[RATE]) = ([-du; N], [du; N]);
        let (v_lo, v_hi) = (st.v_lo.at_least(lim.v_min), st.v_hi.at_most(lim.v_max));
        for k in 0..N {
            lo[POSITION][k] = st.p_lo[k] - fp[k];
            hi[POSITION][k] = st.p_hi[k] - fp[k];
        }
        for k in 0..N {
            lo[VELOCITY][k] = v_lo - fv[k];
            hi[VELOCITY][k] = v_hi - fv[k];
        }
        lo[RATE][0] = st.a_prev - st.first_rate;
        hi[RATE][0] = st.a_prev + st.first_rate;
        QpData { f, lo, hi, c }
    }

    /// Solve one step's data, warm-started from `ws`.
    ///
    /// A `Solved` point has been verified against the original rows, in physical units, by
    /// [`Ldp::solve`] (to `verify_tol`); one that fails is reported `Infeasible`, never used.
    ///
    /// A warm start gets half the iteration cap; one that has not converged by then starts
    /// again cold with the other half, so the cap still bounds the whole solve. From a warm
    /// start near a degenerate, infeasible problem the dual method can trade rows for long
    /// where a cold start proves infeasibility in a few changes (`cargo bench --bench
    /// search` found one near `s2-straight-van-80` step 50 that reached the cap warm and was
    /// proved infeasible cold in a tenth of it; Clarabel agreed).
    #[inline(always)]
    pub fn solve(
        &self,
        qp: &QpData<T, N>,
        ws: &mut WorkingSet<T, N>,
        settings: &SolverSettings<T>,
    ) -> Solution<T, N> {
        self.solve_within(qp, ws, settings, settings.max_iterations)
    }

    /// [`AxisQp::solve`] in at most `budget` active-set changes, warm start and cold restart
    /// together (what is left of a planning call's budget). The warm start's half is still
    /// half the cap, so a budget that does not run out changes nothing: a solve that would
    /// take more than `budget` changes stops at `IterationLimit`.
    #[inline(always)]
    pub fn solve_within(
        &self,
        qp: &QpData<T, N>,
        ws: &mut WorkingSet<T, N>,
        settings: &SolverSettings<T>,
        budget: u16,
    ) -> Solution<T, N> {
        let cap = settings.max_iterations.min(budget);
        let warm = !ws.is_empty();
        let first = SolverSettings {
            max_iterations: if warm {
                (settings.max_iterations / 2).min(cap)
            } else {
                cap
            },
            ..*settings
        };
        let mut sol = self
            .ldp
            .solve(&self.rows, &qp.f, &qp.lo, &qp.hi, ws, &first);
        if warm && sol.status == SolveStatus::IterationLimit {
            ws.clear();
            let rest = SolverSettings {
                max_iterations: cap.saturating_sub(sol.iterations),
                ..*settings
            };
            let spent = sol.iterations;
            sol = self.ldp.solve(&self.rows, &qp.f, &qp.lo, &qp.hi, ws, &rest);
            sol.iterations = sol.iterations.saturating_add(spent);
        }
        sol
    }

    /// The warm start `ws`, moved one step earlier for a horizon that has advanced by one
    /// step ([`Ldp::shift`]).
    pub fn shift(&self, ws: &mut WorkingSet<T, N>, settings: &SolverSettings<T>) {
        self.ldp.shift(ws, settings.pivot_tol);
    }

    /// Largest violation of a row by `a`, relative to `max(1, |bound|)`; O(N) through the
    /// structure of the rows (identity, differences, running sums).
    pub fn violation(&self, qp: &QpData<T, N>, a: &[T; N]) -> T {
        let y = self.rows.apply(a);
        let mut worst = T::zero();
        for b in 0..BLOCKS {
            for k in 0..N {
                let (lo, hi) = (qp.lo[b][k], qp.hi[b][k]);
                let over = (y[b][k] - hi) / T::one().at_least(hi.abs());
                let under = (lo - y[b][k]) / T::one().at_least(lo.abs());
                worst = worst.at_least(over).at_least(under);
            }
        }
        worst
    }

    /// True when `a` meets every row to within `tol` relative to `max(1, |bound|)`: the test
    /// [`violation`](Self::violation) answers, without its divisions. O(N).
    pub fn within(&self, qp: &QpData<T, N>, a: &[T; N], tol: T) -> bool {
        crate::solver::within(&self.rows.apply(a), &qp.lo, &qp.hi, tol)
    }

    fn h_times(&self, a: &[T; N]) -> [T; N] {
        let mut out = [T::zero(); N];
        for i in 0..N {
            for j in 0..N {
                out[i] += self.h[(i, j)] * a[j];
            }
        }
        out
    }

    /// Full cost `1/2 a'Ha + f'a + c` of an input sequence.
    pub fn cost(&self, qp: &QpData<T, N>, a: &[T; N]) -> T {
        let ha = self.h_times(a);
        let mut j = qp.c;
        for i in 0..N {
            j += T::lit(0.5) * a[i] * ha[i] + qp.f[i] * a[i];
        }
        j
    }

    /// Eq. 5's cost of an input sequence from step `st`, summed stage by stage from the
    /// predicted states: every term is a weighted square, so nothing cancels. The same
    /// value as [`AxisQp::cost`] (`1/2 a'Ha + f'a + c`, the solver's objective plus `c`), whose
    /// terms cancel to the size of the cost itself and leave f32 with a few digits of a
    /// cost that enumerated MPC ranks its combinations by. O(N).
    pub fn stage_cost(&self, st: &AxisStep<T, N>, a: &[T; N]) -> T {
        let w = &self.weights;
        let ts = self.ts;
        let half = T::lit(0.5);
        // Halved weights: scaling by a power of two commutes with rounding, so the sum is
        // the same bit for bit. A zero weight's term is +0 and is left out (the longitudinal
        // axis weighs no position): the same sum again.
        let (q, q_v, r, s) = (half * w.q, half * w.q_v, half * w.r, half * w.s);
        let position = w.q != T::zero();
        let mut z = st.z0;
        let mut prev = st.a_prev;
        let mut j = T::zero();
        for k in 0..N {
            let u = a[k];
            z.p += ts * z.v + half * ts * ts * u;
            z.v += ts * u;
            let (ev, du) = (z.v - st.v_ref[k], u - prev);
            let head = if position {
                let ep = z.p - st.p_ref[k];
                q * ep * ep + q_v * ev * ev
            } else {
                q_v * ev * ev
            };
            j += head + r * u * u + s * du * du;
            prev = u;
        }
        j
    }

    /// The cost of eq. 5 at a solved point `sol` of `qp` (built from `st`): the solver's
    /// objective plus the constant, O(1), where their sum keeps nine digits of the cost
    /// through its cancellation (f64, but for a cost a few millionths of the terms that
    /// cancel); otherwise [`AxisQp::stage_cost`], O(N), whose terms are weighted squares
    /// (f32 always: the cancellation left it few digits, and this is what enumerated MPC
    /// ranks its combinations by).
    pub fn plan_cost(&self, qp: &QpData<T, N>, st: &AxisStep<T, N>, sol: &Solution<T, N>) -> T {
        let fast = sol.objective + qp.c;
        if (sol.objective.abs() + qp.c.abs()) * T::EPSILON <= T::lit(1e-9) * fast.abs() {
            fast
        } else {
            self.stage_cost(st, &sol.x)
        }
    }

    /// KKT residuals of a solution, in the original variables, with the working set's
    /// multipliers (QP-STRUCTURE.md: every result is checkable).
    pub fn kkt(&self, qp: &QpData<T, N>, a: &[T; N], ws: &WorkingSet<T, N>) -> Kkt<T> {
        let mut grad = self.h_times(a);
        for i in 0..N {
            grad[i] += qp.f[i];
        }
        let mut dual_infeasibility = T::zero();
        let mut complementarity = T::zero();
        for (id, upper, lam) in ws.active() {
            let (b, i) = id.at::<N>();
            let row = self.row(b, i);
            let sgn = if upper { lam } else { -lam };
            for j in 0..N {
                grad[j] += sgn * row[j];
            }
            dual_infeasibility = dual_infeasibility.at_least(-lam);
            let y = dot(&row, a);
            let slack = if upper {
                qp.hi[b][i] - y
            } else {
                y - qp.lo[b][i]
            };
            complementarity = complementarity.at_least((lam * slack).abs());
        }
        let mut primal = T::zero();
        for b in 0..BLOCKS {
            for i in 0..N {
                let y = dot(&self.row(b, i), a);
                primal = primal.at_least(y - qp.hi[b][i]).at_least(qp.lo[b][i] - y);
            }
        }
        let mut stationarity = T::zero();
        for j in 0..N {
            stationarity = stationarity.at_least(grad[j].abs());
        }
        Kkt {
            stationarity,
            primal,
            dual: dual_infeasibility,
            complementarity,
        }
    }
}

/// KKT residuals, all in the infinity norm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kkt<T> {
    /// `|H a + f + A' lambda|`.
    pub stationarity: T,
    /// Largest bound violation.
    pub primal: T,
    /// Largest negative multiplier.
    pub dual: T,
    /// Largest `|lambda * slack|`.
    pub complementarity: T,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*: deterministic and dependency-free.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    const N: usize = 20;

    fn lateral_qp<T: Real, const L: usize>() -> AxisQp<T, L> {
        AxisQp::new(
            T::lit(0.25),
            AxisWeights {
                q: T::lit(1.0),
                q_v: T::lit(0.5),
                r: T::lit(1.0),
                s: T::lit(2.0),
            },
            AxisLimits {
                a_min: T::lit(-1.98),
                a_max: T::lit(1.98),
                jerk: T::lit(4.0),
                v_min: T::lit(-3.0),
                v_max: T::lit(3.0),
            },
        )
        .expect("positive definite")
    }

    /// Eq. 5's stage cost written plainly, as the reference for [`AxisQp::stage_cost`].
    fn plain_stage_cost<T: Real>(w: &AxisWeights<T>, ts: T, st: &AxisStep<T, N>, a: &[T; N]) -> T {
        let half = T::lit(0.5);
        let (mut z, mut prev, mut j) = (st.z0, st.a_prev, T::zero());
        for k in 0..N {
            let u = a[k];
            z.p += ts * z.v + half * ts * ts * u;
            z.v += ts * u;
            let (ep, ev, du) = (z.p - st.p_ref[k], z.v - st.v_ref[k], u - prev);
            j += half * (w.q * ep * ep + w.q_v * ev * ev + w.r * u * u + w.s * du * du);
            prev = u;
        }
        j
    }

    /// The halved weights and the left-out zero-weight term of `stage_cost` give the plain
    /// sum bit for bit, in f64 and f32, with and without a position weight.
    #[test]
    fn stage_cost_is_the_plain_sum_bit_for_bit() {
        let mut rng = Rng(0x9E3779B97F4A7C15);
        for case in 0..1000 {
            let mut st = random_step(&mut rng);
            st.v_ref = core::array::from_fn(|_| rng.range(-3.0, 3.0));
            let a: [f64; N] = core::array::from_fn(|_| rng.range(-2.0, 2.0));
            let mut qp = lateral_qp::<f64, N>();
            if case % 2 == 1 {
                qp.weights.q = 0.0;
            }
            let plain = plain_stage_cost(&qp.weights, qp.ts, &st, &a);
            assert_eq!(
                qp.stage_cost(&st, &a).to_bits(),
                plain.to_bits(),
                "case {case}"
            );
            let (st32, a32) = (convert(&st), a.map(|x| x as f32));
            let mut qp32 = lateral_qp::<f32, N>();
            qp32.weights.q = qp.weights.q as f32;
            let plain = plain_stage_cost(&qp32.weights, qp32.ts, &st32, &a32);
            assert_eq!(
                qp32.stage_cost(&st32, &a32).to_bits(),
                plain.to_bits(),
                "case {case}"
            );
        }
    }

    /// A lateral step on a two-lane road tracking the right lane's centre, from `z0` with
    /// `a_prev` in force.
    fn lane_step<T: Real, const L: usize>(z0: AxisState<T>, a_prev: T) -> AxisStep<T, L> {
        AxisStep {
            z0,
            a_prev,
            p_ref: [T::lit(1.5); L],
            v_ref: [T::zero(); L],
            p_lo: [T::lit(0.9); L],
            p_hi: [T::lit(5.1); L],
            a_lo: [T::lit(-1.98); L],
            a_hi: [T::lit(1.98); L],
            v_lo: T::lit(-3.0),
            v_hi: T::lit(3.0),
            first_rate: T::one(),
        }
    }

    /// A lateral step of the planner's shape: a lane-centre reference, a box that forces a
    /// pass on the left from a random step on, random initial state.
    fn random_step(rng: &mut Rng) -> AxisStep<f64, N> {
        let d0 = rng.range(0.9, 5.1);
        let vd0 = rng.range(-1.0, 1.0);
        let start = (rng.next() * N as f64) as usize;
        let stop = (start + 1 + (rng.next() * 8.0) as usize).min(N);
        let edge = rng.range(2.5, 4.5);
        let mut st = lane_step(AxisState { p: d0, v: vd0 }, rng.range(-1.0, 1.0));
        for k in start..stop {
            st.p_lo[k] = edge;
        }
        st
    }

    fn back(st: &AxisStep<f32, N>) -> AxisStep<f64, N> {
        let c = |a: &[f32; N]| a.map(f64::from);
        AxisStep {
            z0: AxisState {
                p: f64::from(st.z0.p),
                v: f64::from(st.z0.v),
            },
            a_prev: f64::from(st.a_prev),
            p_ref: c(&st.p_ref),
            v_ref: c(&st.v_ref),
            p_lo: c(&st.p_lo),
            p_hi: c(&st.p_hi),
            a_lo: c(&st.a_lo),
            a_hi: c(&st.a_hi),
            v_lo: f64::from(st.v_lo),
            v_hi: f64::from(st.v_hi),
            first_rate: f64::from(st.first_rate),
        }
    }

    fn convert(st: &AxisStep<f64, N>) -> AxisStep<f32, N> {
        let c = |a: &[f64; N]| a.map(|x| x as f32);
        AxisStep {
            z0: AxisState {
                p: st.z0.p as f32,
                v: st.z0.v as f32,
            },
            a_prev: st.a_prev as f32,
            p_ref: c(&st.p_ref),
            v_ref: c(&st.v_ref),
            p_lo: c(&st.p_lo),
            p_hi: c(&st.p_hi),
            a_lo: c(&st.a_lo),
            a_hi: c(&st.a_hi),
            v_lo: st.v_lo as f32,
            v_hi: st.v_hi as f32,
            first_rate: st.first_rate as f32,
        }
    }

    /// A QP of the lateral axis's limits with no position weight, as the longitudinal axis
    /// has: `data` leaves the position terms out.
    fn speed_only_qp() -> AxisQp<f64, N> {
        let qp = lateral_qp::<f64, N>();
        let weights = AxisWeights {
            q: 0.0,
            ..qp.weights
        };
        AxisQp::new(qp.ts, weights, qp.limits).expect("positive definite")
    }

    /// `data` with no position weight is eq. 5 too: `1/2 a'Ha + f'a + c` is the stage sum at
    /// random steps and inputs (1e-9 relative), so the position terms it leaves out were
    /// zeros.
    #[test]
    fn data_without_a_position_weight_is_eq_5() {
        let qp = speed_only_qp();
        let mut rng = Rng(0x2545F4914F6CDD1D);
        for case in 0..2000 {
            let mut st = random_step(&mut rng);
            st.v_ref = core::array::from_fn(|_| rng.range(20.0, 30.0));
            st.z0.v = rng.range(15.0, 35.0);
            let a: [f64; N] = core::array::from_fn(|_| rng.range(-3.0, 2.0));
            let (j, q) = (qp.stage_cost(&st, &a), qp.cost(&qp.data(&st), &a));
            assert!(
                (j - q).abs() <= 1e-9 * j.max(1.0),
                "case {case}: {j} vs {q}"
            );
        }
    }

    #[test]
    fn the_stage_cost_is_eq_5_without_cancellation() {
        // The same cost as 1/2 a'Ha + f'a + c in f64; in f32 closer to the f64 value than
        // that form, whose terms cancel.
        let qp64 = lateral_qp::<f64, N>();
        let qp32 = lateral_qp::<f32, N>();
        let mut rng = Rng(0x2545F4914F6CDD1D);
        let (mut err_stage, mut err_quadratic) = (0.0f64, 0.0f64);
        for case in 0..2000 {
            let st = random_step(&mut rng);
            // Half the cases at the optimum, where the cost is smallest against its terms
            // (a lane change far from the reference: 5 m at 3 m/s), half at random inputs.
            let mut st = st;
            if case % 2 == 0 {
                st.z0 = AxisState { p: 6.5, v: -3.0 };
                st.p_lo = [-10.0; N];
                st.p_hi = [10.0; N];
            }
            let data = qp64.data(&st);
            let mut a = [0.0f64; N];
            let sol = qp64.solve(
                &data,
                &mut WorkingSet::default(),
                &SolverSettings::default(),
            );
            if case % 2 == 0 && sol.status == SolveStatus::Solved {
                a = sol.x;
            } else {
                for x in a.iter_mut() {
                    *x = rng.range(-2.0, 2.0);
                }
            }
            let (j, q) = (qp64.stage_cost(&st, &a), qp64.cost(&data, &a));
            assert!(j >= 0.0, "case {case}: {j}");
            assert!(
                (j - q).abs() <= 1e-9 * j.max(1.0),
                "case {case}: {j} vs {q}"
            );
            let st32 = convert(&st);
            let a32 = a.map(|x| x as f32);
            // The f64 cost of exactly the f32 inputs and data, as the reference.
            let exact = qp64.stage_cost(&back(&st32), &a32.map(f64::from));
            let rel = |x: f32| (f64::from(x) - exact).abs() / exact.max(1.0);
            err_stage = err_stage.max(rel(qp32.stage_cost(&st32, &a32)));
            err_quadratic = err_quadratic.max(rel(qp32.cost(&qp32.data(&st32), &a32)));
        }
        std::println!("f32 relative cost error: stage sum {err_stage:.1e}, 1/2 a'Ha + f'a + c {err_quadratic:.1e}");
        assert!(err_stage < 1e-5, "stage sum {err_stage}");
        assert!(err_stage < err_quadratic, "{err_stage} vs {err_quadratic}");
    }

    /// The plan's cost from the solver's objective (f64) is the stage sum to nine digits,
    /// at optima whose cost is small against the terms that cancel too (a lane change far
    /// from the reference); f32 keeps the stage sum, bit for bit.
    #[test]
    fn the_plan_cost_is_the_stage_sum_to_nine_digits() {
        let qp64 = lateral_qp::<f64, N>();
        let qp32 = lateral_qp::<f32, N>();
        let mut rng = Rng(0x2545F4914F6CDD1D);
        let (mut fast, mut worst) = (0, 0.0f64);
        for case in 0..2000 {
            let mut st = random_step(&mut rng);
            if case % 2 == 0 {
                st.z0 = AxisState { p: 6.5, v: -3.0 };
                st.p_lo = [-10.0; N];
                st.p_hi = [10.0; N];
            }
            let data = qp64.data(&st);
            let sol = qp64.solve(
                &data,
                &mut WorkingSet::default(),
                &SolverSettings::default(),
            );
            if sol.status != SolveStatus::Solved {
                continue;
            }
            let (j, c) = (
                qp64.stage_cost(&st, &sol.x),
                qp64.plan_cost(&data, &st, &sol),
            );
            if c.to_bits() != j.to_bits() {
                fast += 1;
            }
            worst = worst.max((c - j).abs() / j.max(1e-300));
            let st32 = convert(&st);
            let d32 = qp32.data(&st32);
            let s32 = qp32.solve(&d32, &mut WorkingSet::default(), &SolverSettings::default());
            if s32.status == SolveStatus::Solved {
                assert_eq!(
                    qp32.plan_cost(&d32, &st32, &s32).to_bits(),
                    qp32.stage_cost(&st32, &s32.x).to_bits(),
                    "case {case}"
                );
            }
        }
        std::println!(
            "plan cost against the stage sum: {fast} from the objective, worst {worst:.1e}"
        );
        assert!(worst < 1e-9, "worst relative difference {worst:.1e}");
        assert!(fast > 1000, "{fast} costs from the objective");
    }

    #[test]
    fn kkt_holds_on_random_planner_shaped_qps_and_f32_agrees() {
        let qp64 = lateral_qp::<f64, N>();
        let qp32 = lateral_qp::<f32, N>();
        let settings = SolverSettings::default();
        let s32 = SolverSettings::<f32>::default();
        let mut rng = Rng(0x9E3779B97F4A7C15);
        let (mut solved, mut infeasible, mut warm, mut borderline, mut capped) = (0, 0, 0, 0, 0);
        let mut ws = WorkingSet::default();
        let mut ws32 = WorkingSet::default();
        for case in 0..4000 {
            let st = random_step(&mut rng);
            let data = qp64.data(&st);
            // Alternate cold and warm starts: the warm set comes from an unrelated case,
            // which is the hardest warm start there is.
            if case % 2 == 0 {
                ws.clear();
            } else {
                warm += 1;
            }
            let sol = qp64.solve(&data, &mut ws, &settings);
            let d32 = qp32.data(&convert(&st));
            let sol32 = qp32.solve(&d32, &mut ws32, &s32);
            match sol.status {
                SolveStatus::Solved => {
                    solved += 1;
                    let j = qp64.cost(&data, &sol.x) - data.c;
                    assert!(
                        (j - sol.objective).abs() < 1e-9 * (1.0 + j.abs()),
                        "case {case}: objective"
                    );
                    let k = qp64.kkt(&data, &sol.x, &ws);
                    assert!(k.stationarity < 1e-8, "case {case}: stationarity {k:?}");
                    assert!(k.primal < 1e-8, "case {case}: primal {k:?}");
                    assert!(k.dual <= 0.0, "case {case}: dual {k:?}");
                    assert!(k.complementarity < 1e-8, "case {case}: compl {k:?}");
                    assert_eq!(
                        sol32.status,
                        SolveStatus::Solved,
                        "case {case}: f32 verdict"
                    );
                    for i in 0..N {
                        assert!(
                            (sol.x[i] - sol32.x[i] as f64).abs() < 2e-3,
                            "case {case}: f32 input {i} {} vs {}",
                            sol.x[i],
                            sol32.x[i]
                        );
                    }
                }
                SolveStatus::Infeasible => {
                    infeasible += 1;
                    if sol32.status == SolveStatus::Solved {
                        // A borderline problem that f32 rounding makes feasible: allowed only
                        // when its point misses the f64 rows by no more than f32 resolution.
                        let x = sol32.x.map(|v| v as f64);
                        let k = qp64.kkt(&data, &x, &WorkingSet::default());
                        assert!(k.primal < 1e-4, "case {case}: f32 solved, violation {k:?}");
                        borderline += 1;
                    } else if sol32.status == SolveStatus::IterationLimit {
                        // Not solved either, but slower to say so: counted, and kept rare.
                        capped += 1;
                    } else {
                        assert_eq!(sol32.status, SolveStatus::Infeasible, "case {case}: f32");
                    }
                }
                other => panic!("case {case}: {other:?}"),
            }
        }
        // The generator must exercise both verdicts, or this test checks nothing.
        assert!(
            solved > 1000 && infeasible > 100,
            "{solved} solved, {infeasible} infeasible"
        );
        assert!(warm > 1000);
        assert!(
            borderline * 100 < infeasible,
            "{borderline} borderline of {infeasible}"
        );
        assert!(
            capped * 100 < infeasible,
            "{capped} f32 capped of {infeasible}"
        );
        std::println!("{solved} solved, {infeasible} infeasible ({borderline} f32 borderline, {capped} f32 capped), {warm} warm");
    }

    /// A horizon of 40 steps, longer than the 32 rows the solver's scan takes at a time
    /// (`floor_misses`): a box that lifts the position only at steps 34 to 38 is met there,
    /// with those rows active, and the KKT conditions hold. A scan that missed the rows past
    /// the first 32 of a block would leave them violated (a verified point is then
    /// `Infeasible`).
    #[test]
    fn rows_past_the_first_32_of_a_block_enter_and_the_kkt_holds() {
        const L: usize = 40;
        let qp = lateral_qp::<f64, L>();
        let mut st = lane_step::<f64, L>(AxisState { p: 1.5, v: 0.0 }, 0.0);
        for lo in &mut st.p_lo[34..39] {
            *lo = 3.5;
        }
        let data = qp.data(&st);
        let mut ws = WorkingSet::default();
        let sol = qp.solve(&data, &mut ws, &SolverSettings::default());
        assert_eq!(sol.status, SolveStatus::Solved);
        let k = qp.kkt(&data, &sol.x, &ws);
        assert!(k.stationarity < 1e-8, "stationarity {k:?}");
        assert!(k.primal < 1e-8, "primal {k:?}");
        assert!(k.dual <= 0.0, "dual {k:?}");
        assert!(k.complementarity < 1e-8, "complementarity {k:?}");
        // The output box is block 2 (eq. 8): some of its rows past 32 hold the position up.
        let lifted = ws
            .active()
            .filter(|(id, upper, _)| id.block == 2 && id.row >= 32 && !upper)
            .count();
        assert!(
            lifted >= 1,
            "no output-box row past 32 active: {:?}",
            ws.active().collect::<std::vec::Vec<_>>()
        );
    }

    #[test]
    fn crossed_or_unreachable_bounds_are_infeasible() {
        let qp = lateral_qp::<f64, N>();
        let mut st = AxisStep {
            z0: AxisState { p: 1.5, v: 0.0 },
            a_prev: 0.0,
            p_ref: [1.5; N],
            v_ref: [0.0; N],
            p_lo: [0.9; N],
            p_hi: [5.1; N],
            a_lo: [-1.98; N],
            a_hi: [1.98; N],
            v_lo: -3.0,
            v_hi: 3.0,
            first_rate: 1.0,
        };
        // 3 m across in 0.5 s needs far more than 1.98 m/s^2.
        st.p_lo[1] = 4.5;
        let mut ws = WorkingSet::default();
        let sol = qp.solve(&qp.data(&st), &mut ws, &SolverSettings::default());
        assert_eq!(sol.status, SolveStatus::Infeasible);
        st.p_lo[1] = 0.9;
        st.p_hi[3] = 0.5;
        st.p_lo[3] = 0.6;
        let sol = qp.solve(&qp.data(&st), &mut ws, &SolverSettings::default());
        assert_eq!(sol.status, SolveStatus::Infeasible);
    }

    #[test]
    fn nan_is_invalid_input_not_a_result() {
        let qp = lateral_qp::<f64, N>();
        let mut st = random_step(&mut Rng(7));
        st.z0.v = f64::NAN;
        let mut ws = WorkingSet::default();
        let sol = qp.solve(&qp.data(&st), &mut ws, &SolverSettings::default());
        assert_eq!(sol.status, SolveStatus::InvalidInput);
    }

    /// A settled axis: on the reference, speed and last input decayed to just above f32's
    /// smallest normal number. Products of those are subnormal, which costs a microcode
    /// assist per operation on x86 (the f32 step's p99 tripled before `data` flushed them).
    #[test]
    fn a_settled_axis_gives_the_solver_no_subnormal_operand() {
        let qp = lateral_qp::<f32, N>();
        let mut ws = WorkingSet::default();
        for tiny in [2e-38_f32, -5e-37, 3e-30, 1e-21] {
            let st = lane_step(AxisState { p: 1.5, v: tiny }, -tiny);
            let data = qp.data(&st);
            assert!(
                data.f.iter().all(|x| !x.is_subnormal()),
                "{tiny}: f = {:?}",
                data.f
            );
            let sol = qp.solve(&data, &mut ws, &SolverSettings::default());
            assert_eq!(sol.status, SolveStatus::Solved);
            assert!(
                sol.x.iter().all(|x| !x.is_subnormal() && x.abs() < 1e-15),
                "{tiny}: x = {:?}",
                sol.x
            );
        }
    }

    #[test]
    fn warm_start_reuses_the_active_set() {
        let qp = lateral_qp::<f64, N>();
        let mut rng = Rng(11);
        let st = random_step(&mut rng);
        let data = qp.data(&st);
        let mut ws = WorkingSet::default();
        let cold = qp.solve(&data, &mut ws, &SolverSettings::default());
        let warm = qp.solve(&data, &mut ws, &SolverSettings::default());
        assert_eq!(cold.status, SolveStatus::Solved);
        assert!(cold.iterations > 0);
        assert_eq!(
            warm.iterations, 0,
            "same problem, same set: no change needed"
        );
        assert_eq!(cold.x, warm.x);
    }

    /// The cap counts changes, not passes: a QP that needs `k` changes is solved with a cap
    /// of `k`, at the same point, and stops at `IterationLimit` with `k - 1`, having taken
    /// `k - 1`. A budget (`solve_within`) above what a warm start takes changes nothing,
    /// and one below it is what the warm start and the cold restart take together.
    #[test]
    fn a_qp_that_needs_the_whole_cap_is_solved_and_a_budget_bounds_warm_and_cold() {
        let qp = lateral_qp::<f64, N>();
        let mut rng = Rng(5);
        let mut tested = 0;
        for _ in 0..400 {
            let st = random_step(&mut rng);
            let data = qp.data(&st);
            let free = SolverSettings::default();
            let sol = qp.solve(&data, &mut WorkingSet::default(), &free);
            if sol.status != SolveStatus::Solved || sol.iterations < 3 {
                continue;
            }
            tested += 1;
            let k = sol.iterations;
            let at = |cap: u16| {
                let set = SolverSettings {
                    max_iterations: cap,
                    ..free
                };
                qp.solve(&data, &mut WorkingSet::default(), &set)
            };
            let exact = at(k);
            assert_eq!(
                (exact.status, exact.iterations, exact.x),
                (sol.status, k, sol.x)
            );
            let short = at(k - 1);
            assert_eq!(
                (short.status, short.iterations),
                (SolveStatus::IterationLimit, k - 1)
            );
            // Warm from a neighbouring step's set: the budget is the whole solve's.
            let mut seed = WorkingSet::default();
            qp.solve(&qp.data(&random_step(&mut rng)), &mut seed, &free);
            let mut ws = seed.clone();
            let warm = qp.solve(&data, &mut ws, &free);
            for budget in 1..=warm.iterations + 1 {
                let mut ws = seed.clone();
                let b = qp.solve_within(&data, &mut ws, &free, budget);
                assert!(b.iterations <= budget, "budget {budget}: {}", b.iterations);
                if budget >= warm.iterations {
                    assert_eq!(
                        (b.status, b.iterations, b.x),
                        (warm.status, warm.iterations, warm.x)
                    );
                } else {
                    assert_eq!(
                        (b.status, b.iterations),
                        (SolveStatus::IterationLimit, budget)
                    );
                }
            }
        }
        assert!(tested >= 50, "{tested} QPs of 3 changes or more");
    }

    /// `settles` is a proof of infeasibility: on random boxes of the planner's kind (bands
    /// that jump across the road between steps, from random lateral states), it never
    /// refuses a box whose QP the solver solves, and it refuses a good share of those the
    /// solver proves infeasible, without a solve.
    #[test]
    fn settles_refuses_no_feasible_box_and_many_infeasible_ones() {
        let qp = lateral_qp::<f64, N>();
        let set = SolverSettings::default();
        let mut rng = Rng(23);
        let (mut infeasible, mut refused) = (0, 0);
        for case in 0..4000 {
            let z0 = AxisState {
                p: rng.range(0.9, 5.1),
                v: rng.range(-1.5, 1.5),
            };
            let mut st = lane_step(z0, rng.range(-1.0, 1.0));
            for _ in 0..1 + (rng.next() * 3.0) as usize {
                let start = (rng.next() * N as f64) as usize;
                let stop = (start + 1 + (rng.next() * 10.0) as usize).min(N);
                let c = rng.range(0.9, 5.1);
                let w = rng.range(0.03, 1.0);
                for k in start..stop {
                    st.p_lo[k] = st.p_lo[k].max(c - w);
                    st.p_hi[k] = st.p_hi[k].min(c + w);
                }
            }
            if (0..N).any(|k| st.p_lo[k] > st.p_hi[k]) {
                continue;
            }
            let sol = qp.solve(&qp.data(&st), &mut WorkingSet::default(), &set);
            let (ok, ok32) = settles_both(&st);
            match sol.status {
                SolveStatus::Solved => {
                    assert!(ok && ok32, "case {case}: refused a solved box {st:?}")
                }
                SolveStatus::Infeasible => {
                    infeasible += 1;
                    refused += usize::from(!ok);
                }
                other => panic!("case {case}: {other:?}"),
            }
        }
        assert!(
            infeasible > 500,
            "{infeasible} infeasible boxes: the cases are too easy"
        );
        assert!(
            2 * refused > infeasible,
            "refused {refused} of {infeasible} infeasible"
        );
    }

    /// `s3-cutin-car-50` step 6, as the planner saw it: 3.1 m to the left within 1.75 s, then
    /// within 5 cm of the box's top. Every step's bound is within the per-step reach, but no
    /// input sequence arrives slowly enough to stay under the top.
    #[test]
    fn a_box_reachable_only_at_full_speed_is_refused_before_a_solve() {
        let qp = lateral_qp::<f64, N>();
        let mut st = lane_step(AxisState { p: 1.75, v: 0.0 }, 0.0);
        st.p_lo = [1.135; N];
        st.p_hi = [4.865; N];
        for (k, lo) in st.p_lo.iter_mut().enumerate().take(19).skip(7) {
            *lo = (4.816 - 0.196 * (k - 7) as f64).max(3.5875);
        }
        let (r_lo, r_hi) = crate::output_box::reach::<f64, N>(
            st.z0,
            st.a_prev,
            (&st.a_lo, &st.a_hi),
            1.0,
            1.0,
            (-3.0, 3.0),
            0.25,
        );
        assert!(crate::output_box::reachable(
            &st.p_lo, &st.p_hi, &r_lo, &r_hi
        ));
        let sol = qp.solve(
            &qp.data(&st),
            &mut WorkingSet::default(),
            &SolverSettings::default(),
        );
        assert_eq!(sol.status, SolveStatus::Infeasible);
        assert!(!settles_both(&st).0);
    }

    /// [`crate::output_box::settles`] on step `st` of [`lateral_qp`] (jerk 4 m/s^3), in f64
    /// and, as the f32 planner tests it, in f32.
    fn settles_both(st: &AxisStep<f64, N>) -> (bool, bool) {
        settles_both_with(st, (st.a_lo[0], st.a_hi[0]), 1.0)
    }

    /// `settles` of `st` with input bounds `a` and rate `step` after the first, in f64 and
    /// in f32.
    fn settles_both_with(st: &AxisStep<f64, N>, a: (f64, f64), step: f64) -> (bool, bool) {
        let rate = crate::output_box::InputRate {
            a_prev: st.a_prev,
            first: st.first_rate,
            step,
        };
        let ok = crate::output_box::settles(st.z0, &st.p_lo, &st.p_hi, a, rate, 0.25);
        let ok32 = crate::output_box::settles::<f32, N>(
            AxisState {
                p: st.z0.p as f32,
                v: st.z0.v as f32,
            },
            &st.p_lo.map(|x| x as f32),
            &st.p_hi.map(|x| x as f32),
            (a.0 as f32, a.1 as f32),
            crate::output_box::InputRate {
                a_prev: rate.a_prev as f32,
                first: rate.first as f32,
                step: step as f32,
            },
            0.25,
        );
        (ok, ok32)
    }

    /// The fastest rise the rate rows allow from `st`: each input the previous one plus the
    /// rate, capped at `a_hi`; its positions.
    fn fastest_rise(st: &AxisStep<f64, N>) -> [f64; N] {
        let (mut z, mut a) = (st.z0, st.a_prev + st.first_rate - 1.0);
        core::array::from_fn(|k| {
            a = (a + 1.0).min(st.a_hi[k]);
            z = z.step(a, 0.25);
            z.p
        })
    }

    /// Five of the recorded calls (the counts harness's closed loops, f32), and one searched
    /// scene, whose first lateral QP the solver proved infeasible after the test without
    /// rates had passed it,
    /// as the planner saw them: the box on the edge of reach at the first step that must
    /// rise (or fall),
    /// then too little room to stop rising with the brake applied no faster than the jerk
    /// limit allows. Each QP is infeasible, and `settles` now says so without a solve; with
    /// a rate of 1000 m/s^2 per step (no jerk limit to speak of) it passes, so the jerk is
    /// what proves them.
    #[test]
    fn a_box_the_host_cannot_settle_in_under_the_jerk_limit_is_refused_before_a_solve() {
        let qp = lateral_qp::<f64, N>();
        let falling_floor = |top: f64, floor: f64| -> [f64; N] {
            core::array::from_fn(|k| match k {
                0..=7 | 19 => 1.135,
                8..=13 => top - 0.196_35 * (k - 8) as f64,
                _ => floor,
            })
        };
        let with = |z: (f64, f64, f64), lo: [f64; N], hi: [f64; N]| {
            let mut st = lane_step(AxisState { p: z.0, v: z.1 }, z.2);
            (st.p_lo, st.p_hi) = (lo, hi);
            st
        };
        let first = |x: f64, rest: f64| -> [f64; N] {
            core::array::from_fn(|k| if k == 0 { x } else { rest })
        };
        let cases = [
            // multi-s3 step 6: 3.1 m to the left within 2.25 s, then under 4.865.
            (
                "multi-s3 6",
                with(
                    (1.5, 0.0, 0.0),
                    falling_floor(4.619_392, 3.5875),
                    [4.865; N],
                ),
            ),
            // s3-cutin-sedan-50 step 6: 3.07 m to the left within 2.25 s; the fastest way
            // there that then brakes at the jerk limit tops out 0.8 mm over 4.865.
            (
                "s3-cutin-sedan-50 6",
                with(
                    (1.5, 0.0, 0.0),
                    falling_floor(4.574_392_2, 3.5425),
                    [4.865; N],
                ),
            ),
            // The searched s3-cutin-sedan-50 step 12: moving left at 2.69 m/s, back under a
            // ceiling that comes down over four steps to 4.865 and stays, above 3.54. The
            // first step that must fall (4) proves nothing; the steepest (10) does.
            (
                "searched s3-cutin-sedan-50 12",
                with(
                    (
                        2.011_691_445_675_195,
                        2.690_838_254_513_603_4,
                        1.693_573_641_093_949_7,
                    ),
                    core::array::from_fn(|k| match k {
                        3..=16 => 3.5425,
                        _ => 1.135,
                    }),
                    core::array::from_fn(|k| match k {
                        4 => 5.051_646_965_785_104,
                        5 => 5.357_526_587_118_621,
                        6 => 5.539_656_208_452_138,
                        7 => 5.598_035_829_785_655,
                        8 => 5.532_665_451_119_171,
                        9 => 5.343_545_072_452_688,
                        10 => 5.030_674_693_786_205,
                        _ => 4.865,
                    }),
                ),
            ),
            // multi-s2 step 147: moving right at 1.54 m/s, under 2.59 next step, then
            // above 1.135.
            (
                "multi-s2 147",
                with(
                    (3.021_874_4, -1.540_481_6, -0.474_217_3),
                    [1.135; N],
                    first(2.590_684_7, 2.285),
                ),
            ),
            // multi-s2 step 121: moving left at 1.79 m/s, above 3.18 next step, then
            // under 4.865.
            (
                "multi-s2 121",
                with(
                    (2.684_182_4, 1.787_272_8, 0.716_720_6),
                    first(3.184_648, 3.5425),
                    [4.865; N],
                ),
            ),
            // braking-60 step 5: the same, one lane width wider.
            (
                "braking-60 5",
                with(
                    (2.697_647_6, 1.840_733_8, 0.822_040_1),
                    first(3.214_769_6, 3.5875),
                    [4.865; N],
                ),
            ),
        ];
        for (name, st) in cases {
            let sol = qp.solve(
                &qp.data(&st),
                &mut WorkingSet::default(),
                &SolverSettings::default(),
            );
            assert_eq!(sol.status, SolveStatus::Infeasible, "{name}");
            assert!(sol.iterations >= 5, "{name}: {} changes", sol.iterations);
            assert_eq!(settles_both(&st), (false, false), "{name}");
            let unlimited = crate::output_box::InputRate {
                a_prev: st.a_prev,
                first: 1e3,
                step: 1e3,
            };
            assert!(
                crate::output_box::settles(
                    st.z0,
                    &st.p_lo,
                    &st.p_hi,
                    (-1.98, 1.98),
                    unlimited,
                    0.25
                ),
                "{name}: refused without the jerk limit"
            );
        }
    }

    /// `settles` with the rate rows is still only a proof of infeasibility, on the boxes
    /// where they matter: a floor at a random step between where coasting and the fastest
    /// rise put the host (often on that rise's very edge), then a ceiling a little above it
    /// and a floor that falls away, from random lateral states with a random input in force
    /// and a random first rate; every other box mirrored, so the host must fall to it. It never refuses a box the solver solves, in f64 or f32, and
    /// it refuses more of the infeasible ones than the test without rates did.
    #[test]
    fn settles_with_the_jerk_limit_refuses_no_feasible_box() {
        let qp = lateral_qp::<f64, N>();
        let set = SolverSettings::default();
        let mut rng = Rng(41);
        let (mut infeasible, mut refused, mut refused_without) = (0, 0, 0);
        for case in 0..4000 {
            let z0 = AxisState {
                p: rng.range(1.0, 3.0),
                v: rng.range(-1.0, 2.0),
            };
            let mut st = lane_step(z0, rng.range(-1.98, 1.98));
            st.first_rate = if case % 3 == 0 {
                rng.range(0.0, 1.0)
            } else {
                1.0
            };
            let rise = fastest_rise(&st);
            let k = (rng.next() * 12.0) as usize;
            let coast = z0.p + z0.v * 0.25 * (k + 1) as f64;
            // A third of the floors on the fastest rise's edge.
            let share = if case % 3 == 1 { 1.0 } else { rng.next() };
            let floor = coast + share * (rise[k] - coast).max(0.0);
            let room = rng.range(0.02, 1.5);
            let fall = rng.range(0.0, 0.3);
            for j in k..N {
                st.p_lo[j] = st.p_lo[j].max(floor - fall * (j - k) as f64);
                st.p_hi[j] = floor + room;
            }
            if (0..N).any(|j| st.p_lo[j] > st.p_hi[j]) || floor < 0.9 || floor + room > 5.1 {
                continue;
            }
            if case % 2 == 1 {
                // The mirror image about the road's middle: a box the host must fall to,
                // the other half of `settles`.
                st.z0 = AxisState {
                    p: 6.0 - st.z0.p,
                    v: -st.z0.v,
                };
                st.a_prev = -st.a_prev;
                (st.p_lo, st.p_hi) = (st.p_hi.map(|x| 6.0 - x), st.p_lo.map(|x| 6.0 - x));
                st.p_ref = st.p_ref.map(|x| 6.0 - x);
            }
            let sol = qp.solve(&qp.data(&st), &mut WorkingSet::default(), &set);
            let (ok, ok32) = settles_both(&st);
            let without = crate::output_box::settles(
                st.z0,
                &st.p_lo,
                &st.p_hi,
                (-1.98, 1.98),
                crate::output_box::InputRate {
                    a_prev: st.a_prev,
                    first: 1e3,
                    step: 1e3,
                },
                0.25,
            );
            match sol.status {
                SolveStatus::Solved => {
                    assert!(ok && ok32, "case {case}: refused a solved box {st:?}")
                }
                SolveStatus::Infeasible => {
                    infeasible += 1;
                    refused += usize::from(!ok);
                    refused_without += usize::from(!without);
                }
                other => panic!("case {case}: {other:?}"),
            }
        }
        assert!(infeasible > 500, "{infeasible} infeasible boxes");
        assert!(
            refused > refused_without + infeasible / 10,
            "refused {refused} of {infeasible} infeasible, {refused_without} without rates"
        );
    }

    /// A QP pinned to its input floor at every step (the reference runs away faster than
    /// the floor allows, as `staggered-parked-vans` step 3 brakes at its floor throughout),
    /// and one that climbs from the floor to the ceiling through the rate rows. Cold, the
    /// point at which the first row enters misses every other input row, so `Ldp::solve`
    /// enters them with it at multiplier 0. Each QP ends at its solution with the KKT
    /// conditions met, the pinned one with one change per active row, every one at its
    /// lower bound. A row entered at the wrong bound breaks this (seen failing: with every
    /// joined row at its lower bound, this test and four others fail). The multiplier the
    /// rows enter at is not pinned: at 1 instead of 0 every test passes, since the dual
    /// step recovers it; it costs passes, which the count references hold.
    #[test]
    fn input_rows_pinned_at_their_bounds_enter_together_and_the_kkt_holds() {
        let base = speed_only_qp();
        let limits = AxisLimits {
            v_min: -1e3,
            v_max: 1e3,
            ..base.limits
        };
        let qp = AxisQp::<f64, N>::new(base.ts, base.weights, limits).expect("positive definite");
        let set = SolverSettings::default();
        let mut st = lane_step::<f64, N>(AxisState { p: 0.0, v: 0.0 }, -1.98);
        st.p_lo = [f64::NEG_INFINITY; N];
        st.p_hi = [f64::INFINITY; N];
        st.v_lo = -1e3;
        st.v_hi = 1e3;
        st.v_ref = [-100.0; N];
        let check = |st: &AxisStep<f64, N>| {
            let data = qp.data(st);
            let mut ws = WorkingSet::default();
            let sol = qp.solve(&data, &mut ws, &set);
            assert_eq!(sol.status, SolveStatus::Solved);
            let k = qp.kkt(&data, &sol.x, &ws);
            assert!(k.stationarity < 1e-8, "stationarity {k:?}");
            assert!(k.primal < 1e-8, "primal {k:?}");
            assert!(k.dual <= 0.0, "dual {k:?}");
            assert!(k.complementarity < 1e-8, "complementarity {k:?}");
            (sol, ws)
        };
        let (sol, ws) = check(&st);
        let floors = ws
            .active()
            .filter(|(id, upper, _)| id.block == 0 && !upper)
            .count();
        assert_eq!((floors, ws.len()), (N, N), "{:?}", sol.x);
        assert_eq!(usize::from(sol.iterations), N, "one change per floor row");
        for x in sol.x {
            assert!((x + 1.98).abs() < 1e-12, "{:?}", sol.x);
        }
        // From the floor to the ceiling: the first steps climb at the rate bound (jerk
        // 4 m/s^3, 1 m/s^2 a step), the rest stay at the ceiling.
        st.v_ref = [100.0; N];
        let (sol, ws) = check(&st);
        for (k, x) in sol.x.iter().enumerate() {
            let expected = (-0.98 + k as f64).min(1.98);
            assert!((x - expected).abs() < 1e-9, "step {k}: {:?}", sol.x);
        }
        for k in 0..3 {
            let rate = crate::solver::RowId { block: 1, row: k };
            assert!(
                ws.active().any(|(id, upper, _)| id == rate && upper),
                "rate row {k}"
            );
        }
    }

    /// The longitudinal axis' QP of the paper's settings (`Settings::paper`: -8 to 2 m/s^2,
    /// 20 m/s^3, 0 to 45 m/s).
    fn longitudinal_qp() -> AxisQp<f64, N> {
        AxisQp::new(
            0.25,
            AxisWeights {
                q: 0.0,
                q_v: 0.5,
                r: 1.0,
                s: 2.0,
            },
            AxisLimits {
                a_min: -8.0,
                a_max: 2.0,
                jerk: 20.0,
                v_min: 0.0,
                v_max: 45.0,
            },
        )
        .expect("positive definite")
    }

    /// `settles` of a longitudinal step (its limits from `longitudinal_qp`), f64 and f32.
    fn lon_settles(st: &AxisStep<f64, N>) -> (bool, bool) {
        settles_both_with(st, (-8.0, 2.0), 5.0)
    }

    /// A longitudinal step from `v0` with `a_prev` in force, tracking `v0`, with no box.
    fn road_step(v0: f64, a_prev: f64) -> AxisStep<f64, N> {
        AxisStep {
            z0: AxisState { p: 0.0, v: v0 },
            a_prev,
            p_ref: [0.0; N],
            v_ref: [v0; N],
            p_lo: [f64::NEG_INFINITY; N],
            p_hi: [f64::INFINITY; N],
            a_lo: [-8.0; N],
            a_hi: [2.0; N],
            v_lo: 0.0,
            v_hi: 45.0,
            first_rate: 5.0,
        }
    }

    /// The searched multi-s2 step 117 as the planner saw it: held behind one vehicle to step
    /// 4 (12.99 m ahead at most), then ahead of another from step 5 (15.18 m at least), from
    /// 14.25 m/s. Slowing under the first leaves too little speed to clear the second: the
    /// QP is infeasible, proved in 28 active-set changes, twice a call (the plan and the
    /// retry). `settles` says so without a solve, in f64 and f32.
    #[test]
    fn a_gap_the_host_cannot_slow_for_and_then_clear_is_refused_before_a_solve() {
        let qp = longitudinal_qp();
        let mut st = road_step(14.251_125_691_899_553, 1.121_383_958_555_754_6);
        st.v_ref = [27.777_777_777_777_78; N];
        st.p_lo = [
            -12.201_699_699_063_251,
            -9.353_399_398_126_504,
            -6.505_099_097_189_756,
            -3.656_798_796_253_008_6,
            -0.808_498_495_316_262_8,
            15.175_644_179_648_634,
            18.481_783_933_076_25,
            20.039_208_037_020_703,
            21.325_410_015_358_976,
            22.340_389_868_091_07,
            23.084_147_595_216_983,
            23.556_683_196_736_717,
            23.757_996_672_650_272,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
            23.790_847_879_205_504,
        ];
        st.p_hi = [
            3.441_574_671_679_755_5,
            6.626_331_529_261_288_5,
            9.190_676_025_529_354,
            11.217_779_090_608_422,
            12.994_882_155_687_49,
            30.225_644_179_648_633,
            34.165_718_976_613_356,
            38.130_712_764_726_72,
            42.117_071_370_980_646,
            46.122_644_880_681_51,
            50.146_558_238_209_33,
            54.189_155_775_384_07,
            58.252_018_886_784_775,
            62.338_053_006_598_35,
            66.451_632_026_687_24,
            70.598_762_984_307_34,
            74.787_162_338_951_84,
            79.025_944_675_337,
            83.324_130_256_796_4,
            87.654_112_579_594_8,
        ];
        let sol = qp.solve(
            &qp.data(&st),
            &mut WorkingSet::default(),
            &SolverSettings::default(),
        );
        assert_eq!(sol.status, SolveStatus::Infeasible);
        assert!(sol.iterations >= 20, "{} changes", sol.iterations);
        assert_eq!(lon_settles(&st), (false, false));
    }

    /// `settles` on longitudinal boxes of the merging kind, on the very edge of feasibility
    /// and at the distances along the road where f32 rounding is largest: held back under a
    /// bound that may cut into the coasting path until a random step, then ahead of a floor
    /// that jumps up there, from random speeds with a random input in force. How far ahead
    /// the floor may be is bisected with the solver to 1e-9 m; on the feasible side the
    /// test never refuses, in f64 or f32, and 1 cm past it on the other it refuses most.
    #[test]
    fn settles_refuses_no_feasible_gap_along_the_road() {
        let qp = longitudinal_qp();
        let set = SolverSettings::default();
        let mut rng = Rng(53);
        let (mut edges, mut refused) = (0, 0);
        for _ in 0..400 {
            let v0 = rng.range(3.0, 40.0);
            let a_prev = rng.range(-3.0, 2.0);
            let m = 1 + (rng.next() * 12.0) as usize;
            let back = rng.range(-2.0, 6.0);
            let room = rng.range(2.0, 40.0);
            let gap = |ahead: f64| {
                let mut st = road_step(v0, a_prev);
                for k in 0..N {
                    let coast = v0 * 0.25 * (k + 1) as f64;
                    if k < m {
                        st.p_hi[k] = coast - back * ((k + 1) as f64 / m as f64).powi(2);
                        st.p_lo[k] = coast - 40.0;
                    } else {
                        st.p_lo[k] = coast + ahead;
                        st.p_hi[k] = coast + room;
                    }
                }
                st
            };
            let solves = |st: &AxisStep<f64, N>| {
                qp.solve(&qp.data(st), &mut WorkingSet::default(), &set)
                    .status
                    == SolveStatus::Solved
            };
            let (mut lo, mut hi) = (-40.0, room);
            if !solves(&gap(lo)) || solves(&gap(hi)) {
                continue;
            }
            while hi - lo > 1e-9 {
                let mid = 0.5 * (lo + hi);
                if solves(&gap(mid)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            edges += 1;
            let st = gap(lo);
            assert_eq!(
                lon_settles(&st),
                (true, true),
                "refused a solved box {st:?}"
            );
            refused += usize::from(!lon_settles(&gap(lo + 0.1)).0);
        }
        assert!(edges > 200, "{edges} edges");
        assert!(
            2 * refused > edges,
            "refused {refused} of {edges} 10 cm past the edge"
        );
    }

    /// The end of a pass coming one step closer each cycle, in closed loop: the plan rests on
    /// the box edge until the end, then heads for the lane centre. Each cycle's problem is
    /// the last one moved a step along the horizon, so the last working set, moved with it
    /// (`shift`), should need only the changes at the box's end; the same set left in place
    /// sits on the wrong steps.
    #[test]
    fn a_working_set_moved_with_the_horizon_finds_the_next_plan_in_few_changes() {
        let qp = lateral_qp::<f64, N>();
        let set = SolverSettings::default();
        let mut z = AxisState { p: 3.7, v: 0.0 };
        let mut a_prev = 0.0;
        let (mut shifted, mut in_place) = (WorkingSet::default(), WorkingSet::default());
        let (mut total_shifted, mut total_in_place) = (0, 0);
        for end in (2..N).rev() {
            let mut st = lane_step(z, a_prev);
            for lo in st.p_lo.iter_mut().take(end) {
                *lo = 3.7;
            }
            let data = qp.data(&st);
            let cold = qp.solve(&data, &mut WorkingSet::default(), &set);
            qp.shift(&mut shifted, &set);
            let a = qp.solve(&data, &mut shifted, &set);
            let b = qp.solve(&data, &mut in_place, &set);
            assert_eq!(cold.status, SolveStatus::Solved);
            assert_eq!(
                (a.status, b.status),
                (SolveStatus::Solved, SolveStatus::Solved)
            );
            for k in 0..N {
                assert!((a.x[k] - cold.x[k]).abs() < 1e-9, "end {end} step {k}");
                assert!((b.x[k] - cold.x[k]).abs() < 1e-9, "end {end} step {k}");
            }
            total_shifted += a.iterations;
            total_in_place += b.iterations;
            // Once six steps or more of the way back lie inside the horizon, a cycle's plan is
            // mostly the last one moved a step; the first cycles still reshape its tail.
            if end <= 14 {
                assert!(a.iterations <= 2, "end {end}: {} changes", a.iterations);
            }
            z = z.step(cold.x[0], 0.25);
            a_prev = cold.x[0];
        }
        assert!(
            2 * total_shifted <= total_in_place,
            "{total_shifted} changes moved, {total_in_place} in place"
        );
    }
}

#[cfg(test)]
mod row_tests {
    use super::*;

    #[test]
    fn structured_rows_equal_the_dense_blocks() {
        let qp = AxisQp::<f64, 12>::new(
            0.25,
            AxisWeights {
                q: 1.0,
                q_v: 1.0,
                r: 1.0,
                s: 1.0,
            },
            AxisLimits {
                a_min: -1.0,
                a_max: 1.0,
                jerk: 1.0,
                v_min: -1.0,
                v_max: 1.0,
            },
        )
        .expect("positive definite");
        let dense: [SMatrix<f64, 12, 12>; BLOCKS] = AxisRows { ts: 0.25 }.dense();
        for b in 0..BLOCKS {
            for i in 0..12 {
                let row = qp.row(b, i);
                for j in 0..12 {
                    assert_eq!(row[j], dense[b][(i, j)], "block {b} row {i} col {j}");
                }
            }
        }
    }
}
