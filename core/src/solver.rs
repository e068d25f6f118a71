//! The dense dual active-set QP solver (Goldfarb-Idnani family, in the least-distance form
//! that DAQP uses), specialised to the planner's fixed shapes.
//!
//! The problem of one axis is `min 1/2 a'Ha + f'a  s.t.  lo <= A a <= hi` with `N` variables
//! and `BLOCKS * N` two-sided rows. With `H = R'R`, `M = A R^-1` and `u = R a + R^-T f` it is
//! the least-distance problem `min 1/2 |u|^2  s.t.  lo + Mv <= M u <= hi + Mv`, `v = R^-T f`.
//! Its dual is solved by adding the most violated row (with it, when it is an input row, the
//! other input rows that miss their bounds) and dropping rows whose multiplier would turn
//! negative, keeping an `L D L'` factor of the Gram matrix `M_W M_W'` of the working set `W`.
//! `H` and `A` are constant (QP-STRUCTURE.md), so what the method needs of them is computed
//! once in [`Ldp::new`]: the rows `m_i` of `M` for the Gram matrix, and
//! `q_i = H^-1 a_i = R^-1 m_i` for the point, `a = R^-1 u - H^-1 f = sum_W w_k q_k - H^-1 f`,
//! which then needs no product with `R^-1`. Because the rows never change, the factor left by
//! one solve is exact for the next, which makes a warm start on the same rows free; one whose
//! rows have moved a step along the horizon ([`Ldp::shift`]) rebuilds it, in
//! `O(|W|^2 N)`, no more than a few iterations cost.
//!
//! # Cost bound
//! Per call: one product with the stored `H^-1`, `O(N^2)` (no division), and one `A x`. Per
//! iteration: the point from the working set, `O(|W| N)`; one `A a` ([`Rows::apply`], O(N)
//! for the planner's rows); and `O(|W|^2)` for the factor, with `|W| <= N`; an entering row
//! costs `O(|W| N)` more for its Gram column. Iterations are capped by
//! [`SolverSettings::max_iterations`], so the worst case is `max_iterations * O(N^2)`: the
//! real-time bound.

use crate::model::{cast_real, Cast};
use crate::real::{abs_or_one, dot, smaller, Real};
use nalgebra::SMatrix;

/// Row blocks of every axis QP: input bounds (eq. 6), rate bounds (eq. 7), output box (eq. 8)
/// and speed limits.
pub const BLOCKS: usize = 4;

/// How many primal tolerances a row may miss by and still count as met, when it is the row a
/// dependent entry has just swapped out (a two-row cycle of degenerate rows; see `solve`).
const NEAR_MISS: f64 = 10.0;

/// The constant constraint rows `A` of a problem: what the solver needs besides the
/// factor. The products `A x` are the inner loop of every iteration; a problem whose rows
/// have structure (the planner's are identity, differences and running sums: O(N) instead
/// of O(BLOCKS N^2)) says so here, the way Clarabel takes its problem data through traits.
/// Block 0 is the identity (every axis QP bounds its inputs, eq. 6), so that the rows' own
/// `H^-1 a_i` there are the columns of `H^-1` ([`Ldp::new`] refuses other rows).
pub trait Rows<T: Real, const N: usize> {
    /// `A x`, block-wise.
    fn apply(&self, x: &[T; N]) -> [[T; N]; BLOCKS];
    /// `A` as dense blocks, for the factorisation at construction.
    fn dense(&self) -> [SMatrix<T, N, N>; BLOCKS];
}

/// Index of a constraint row: block and row within the block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RowId {
    /// Block, `< BLOCKS`.
    pub block: u8,
    /// Row within the block, `< N`.
    pub row: u8,
}

impl RowId {
    /// `(block, row)` as indices, clamped into range: a `RowId` is only ever made in range,
    /// and the clamp lets the compiler drop the bounds checks (and their panic paths).
    #[inline(always)]
    pub fn at<const N: usize>(self) -> (usize, usize) {
        (
            (self.block as usize).min(BLOCKS - 1),
            (self.row as usize).min(N.saturating_sub(1)),
        )
    }
}

/// How a solve ended. Every outcome has a status; only `Solved` carries a usable point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    /// All rows hold within tolerance and the multipliers are non-negative.
    Solved,
    /// The iteration cap was reached; the iterate is not primal feasible.
    IterationLimit,
    /// No point satisfies the rows: a bound pair is crossed, the dual is unbounded, or the
    /// point found does not hold in the original rows at this precision.
    Infeasible,
    /// A NaN reached the problem data.
    InvalidInput,
}

/// Settings of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings<T> {
    /// Hard cap on active-set changes per solve.
    pub max_iterations: u16,
    /// Primal feasibility tolerance: the largest amount by which a solved point may miss a
    /// row's bound, both relative to `max(1, |bound|)` in the problem's own units and as a
    /// distance in the least-distance variables.
    pub primal_tol: T,
    /// Relative pivot under which a row counts as dependent on the working set.
    pub pivot_tol: T,
    /// Largest violation of an original row, relative to `max(1, |bound|)`, that a solved
    /// point may show when checked in the problem's own units.
    pub verify_tol: T,
}

/// The iteration cap carries over; each tolerance is the larger of the cast value and the
/// target scalar's default, since a tolerance set for f64 (1e-9) is below what f32 resolves
/// and would make f32 solves fail for rounding.
impl<T: Real, U: Real> Cast<SolverSettings<U>> for SolverSettings<T> {
    fn cast(&self) -> SolverSettings<U> {
        let floor = |x: T, d: U| cast_real::<T, U>(x).max(d);
        SolverSettings {
            max_iterations: self.max_iterations,
            primal_tol: floor(self.primal_tol, U::PRIMAL_TOL),
            pivot_tol: floor(self.pivot_tol, U::PIVOT_TOL),
            verify_tol: floor(self.verify_tol, U::VERIFY_TOL),
        }
    }
}

impl<T: Real> Default for SolverSettings<T> {
    fn default() -> Self {
        SolverSettings {
            max_iterations: 100,
            primal_tol: T::PRIMAL_TOL,
            pivot_tol: T::PIVOT_TOL,
            verify_tol: T::VERIFY_TOL,
        }
    }
}

/// What one solve returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution<T, const N: usize> {
    /// The minimiser; meaningful only when `status` is `Solved`.
    pub x: [T; N],
    /// Outcome.
    pub status: SolveStatus,
    /// Active-set changes made.
    pub iterations: u16,
    /// Rows active at the end.
    pub active: u8,
    /// `1/2 a'Ha + f'a` at `x`, when solved.
    pub objective: T,
}

/// The constant part of one axis QP in least-distance form.
#[derive(Clone, Debug)]
pub struct Ldp<T: Real, const N: usize> {
    /// `m[b][i] = M[(b, i), ..]`, `M = A R^-1`, row by row: the Gram entries `m_p . m_q`
    /// walk along rows, so they read contiguous memory. (`a_p . q_q` is the same entry
    /// mathematically, and would give a whole Gram column as one structured `A q`, but in
    /// f32 it carries `q`'s rounding, up to `cond(R)` times larger: on random lateral QPs
    /// f32 then ran 10 of 742 infeasible problems to the iteration cap, against none. For
    /// an input row, `a_p` is a unit vector and the entry one load of `q`: taken where
    /// [`Real::INPUT_GRAM_FROM_Q`], see `gram`.)
    m: [[[T; N]; N]; BLOCKS],
    /// `q[b][i] = H^-1 a_(b, i) = R^-1 m[b][i]`, row by row. The point of a working set is
    /// the sum of its rows' `q` scaled by their multipliers, `O(|W| N)`: with `R^-1` stored
    /// instead (as DAQP does), every iteration paid an `N x N` product `R^-1 u` besides
    /// (the Cortex-M4 image's median call 38760 instructions against 36800 now, x86-64's
    /// mean 28.3k against 26.8k), for `BLOCKS - 2` matrices of `N x N` more memory.
    ///
    /// Block 0 is the identity ([`Rows`]), so `q[0]` is `H^-1` column by column (symmetric:
    /// its rows are its columns). The least-distance shift `v = R^-T f` enters a solve only
    /// as `R^-1 v = H^-1 f` (the bounds' shift `M v = A H^-1 f`, the point's `- R^-1 v`) and
    /// as `|v|^2 = f' H^-1 f` (the objective), so one product with `q[0]` replaces the
    /// forward and back substitutions, with a division per entry, that a solve began with.
    q: [[[T; N]; N]; BLOCKS],
    /// `min(1, |m[b][i]|)`: a row's miss threshold `tol * min(max(1, |bound|), |m|)` is never
    /// below `tol` times this, so the scan of every solved point tests against it, and
    /// computes a threshold (and `|m|`, from `norm2`) only for a row it does not clear.
    floor: [[T; N]; BLOCKS],
    /// `|m[b][i]|^2`.
    norm2: [[T; N]; BLOCKS],
}

impl<T: Real, const N: usize> Ldp<T, N> {
    /// Factor `H` and transform the rows `A` (block `b` is `rows.dense()[b]`).
    /// Returns `None` when `H` is not positive definite, a row of `A` is zero or block 0 of
    /// `A` is not the identity.
    pub fn new(h: &SMatrix<T, N, N>, rows: &impl Rows<T, N>) -> Option<Self> {
        let a = rows.dense();
        if a[0] != SMatrix::<T, N, N>::identity() {
            return None;
        }
        let chol = nalgebra::Cholesky::new(*h)?;
        let l = chol.l();
        // R^-T y, forward substitution with L = R'.
        let forward = |y: &dyn Fn(usize) -> T| -> [T; N] {
            let mut m = [T::zero(); N];
            for j in 0..N {
                let mut acc = y(j);
                for c in 0..j {
                    acc -= l[(j, c)] * m[c];
                }
                m[j] = acc / l[(j, j)];
            }
            m
        };
        // R^-1 m, back substitution with R = L'.
        let back = |m: &[T; N]| -> [T; N] {
            let mut x = [T::zero(); N];
            for j in (0..N).rev() {
                let mut acc = m[j];
                for k in j + 1..N {
                    acc -= l[(k, j)] * x[k];
                }
                x[j] = acc / l[(j, j)];
            }
            x
        };
        let mut m = [[[T::zero(); N]; N]; BLOCKS];
        let mut q = [[[T::zero(); N]; N]; BLOCKS];
        let mut floor = [[T::zero(); N]; BLOCKS];
        let mut norm2 = [[T::zero(); N]; BLOCKS];
        for b in 0..BLOCKS {
            for i in 0..N {
                let mi = forward(&|j| a[b][(i, j)]);
                let n2 = dot(&mi, &mi);
                if n2 <= T::zero() || !n2.is_finite() {
                    return None;
                }
                q[b][i] = back(&mi);
                m[b][i] = mi;
                norm2[b][i] = n2;
                floor[b][i] = smaller(T::one(), n2.sqrt());
            }
        }
        Some(Ldp { m, q, floor, norm2 })
    }

    /// `X y` for a stored `N x N` matrix `X` given by its columns (`cols[j]` = column `j`):
    /// a sum of columns scaled by `y`, which vectorises along the contiguous columns with the
    /// result held in registers (a dot product per row was vectorised across rows, two
    /// gathered entries per load).
    #[inline]
    fn times(cols: &[[T; N]; N], y: &[T; N]) -> [T; N] {
        let mut out = [T::zero(); N];
        for (col, yj) in cols.iter().zip(y) {
            for (o, c) in out.iter_mut().zip(col) {
                *o += *c * *yj;
            }
        }
        out
    }

    /// Move the working set `ws` one step earlier, for a horizon that has advanced by one
    /// step: a row of step `k` becomes the same row of step `k - 1` (a row of step 0
    /// leaves), and a row of the last step also stays where it is, since the end of the
    /// horizon looks the same from one cycle to the next (a plan resting on a box edge rests
    /// on it at the last step too). Rows keep their multipliers, which are the dual-feasible
    /// point the next solve starts from. A row that has become dependent on those before it
    /// is left out. The factor is rebuilt, since `M`'s rows do not shift with the horizon.
    ///
    /// Without it, the set a cycle ended with was dropped row by row, in working-set order,
    /// wherever the box had moved by a step (the end of a pass coming closer each cycle):
    /// twenty changes and more for a plan that had barely changed. O(|W|^2 N): at most `2 N`
    /// border computations of O(|W| N), and no iteration.
    pub fn shift(&self, ws: &mut WorkingSet<T, N>, pivot_tol: T) {
        // Most cycles end with no row active: nothing to move, and the copies of the set's
        // rows below cost more than the rest of an empty shift (174 instructions a QP).
        if ws.is_empty() {
            return;
        }
        let (ids, uppers, lambdas, n) = (ws.id, ws.upper, ws.lambda, ws.n());
        let last = N.saturating_sub(1);
        ws.clear();
        // Bound: two passes over at most N rows.
        for stays in [false, true] {
            for ((id, upper), lambda) in ids.iter().zip(uppers).zip(lambdas).take(n) {
                let (b, i) = id.at::<N>();
                let i = match (stays, i) {
                    (false, 0) => continue,
                    (false, i) => i - 1,
                    (true, i) if i == last => i,
                    (true, _) => continue,
                };
                if ws.len >= N {
                    return;
                }
                let id = RowId {
                    block: b as u8,
                    row: i as u8,
                };
                let n2 = self.norm2[b][i];
                let (l_new, d_new) = ws.border(|k| self.gram(ws, k, id, upper), n2);
                if d_new > pivot_tol * n2 {
                    ws.push(id, upper, l_new, d_new, lambda);
                }
            }
        }
    }

    /// The first block with a row of `ax` that does not clear the floor of its thresholds
    /// (`tol * floor`) against `lo`, `hi`, or `BLOCKS` when every row clears it. Not inlined:
    /// inlined into the solve's loop, the bounds and thresholds it reads were hoisted out of
    /// the loop into copies on the stack (x86-64-v3: 145 instructions a solve, most solves
    /// making one pass). O(BLOCKS N).
    #[inline(never)]
    fn first_missed_block(
        &self,
        ax: &[[T; N]; BLOCKS],
        lo: &[[T; N]; BLOCKS],
        hi: &[[T; N]; BLOCKS],
        tol: T,
    ) -> usize {
        for b in 0..BLOCKS {
            for base in (0..N).step_by(32) {
                if Self::floor_misses(&ax[b], &lo[b], &hi[b], &self.floor[b], tol, base) != 0 {
                    return b;
                }
            }
        }
        BLOCKS
    }

    /// Bit `i - base` set for each row `i` of `base..base + 32` (within `N`) of one block's
    /// `ax` that does not clear the floor of its thresholds (`tol * floor`) against `lo`,
    /// `hi`: the floor test of both scans of a point. Branch-free, so it vectorises. O(32).
    #[inline(always)]
    fn floor_misses(
        ax: &[T; N],
        lo: &[T; N],
        hi: &[T; N],
        floor: &[T; N],
        tol: T,
        base: usize,
    ) -> u32 {
        let mut hits = 0;
        for (bit, i) in (base..N).take(32).enumerate() {
            let th = tol * floor[i];
            let hit = (ax[i] - hi[i] > th) | (lo[i] - ax[i] > th);
            hits |= u32::from(hit) << bit;
        }
        hits
    }

    /// Entry `k` of the Gram column of a row `id` at its `upper` or lower bound: `m_k . m_id`
    /// with both rows' sides. Where [`Real::INPUT_GRAM_FROM_Q`] allows, an entry of an input
    /// row is read from `q` (block 0 is the identity: `m_(0,i) . m_(b,j) = q[b][j][i]`): the
    /// warm start's rebuild of a factor of 20 rows, most of them inputs at the braking floor,
    /// was 22277 of the 75552 instructions of `staggered-parked-vans` step 7 (f64).
    #[inline]
    fn gram(&self, ws: &WorkingSet<T, N>, k: usize, id: RowId, upper: bool) -> T {
        // Clamped like `RowId::at`: `k < len <= N` always, and the clamp drops the bounds
        // check (and its panic path) where this is not inlined.
        let k = k.min(N.saturating_sub(1));
        let ((bk, ik), (b, i)) = (ws.id[k].at::<N>(), id.at::<N>());
        let c = if T::INPUT_GRAM_FROM_Q && bk == 0 {
            self.q[b][i][ik]
        } else if T::INPUT_GRAM_FROM_Q && b == 0 {
            self.q[bk][ik][i]
        } else {
            dot(&self.m[bk][ik], &self.m[b][i])
        };
        if ws.upper[k] == upper {
            c
        } else {
            -c
        }
    }

    /// Solve with the bounds `lo`, `hi` (block-wise, `-inf` / `+inf` allowed for absent bounds)
    /// and linear term `f`, warm-started from `ws`, which is left holding the final working set
    /// and its multipliers. A `Solved` point meets every original row to `verify_tol`
    /// ([`within`]); a point that does not is reported `Infeasible`.
    pub fn solve(
        &self,
        rows: &impl Rows<T, N>,
        f: &[T; N],
        lo: &[[T; N]; BLOCKS],
        hi: &[[T; N]; BLOCKS],
        ws: &mut WorkingSet<T, N>,
        settings: &SolverSettings<T>,
    ) -> Solution<T, N> {
        let mut out = Solution {
            x: [T::zero(); N],
            status: SolveStatus::InvalidInput,
            iterations: 0,
            active: 0,
            objective: T::zero(),
        };
        // One comparison per row, without an early exit, so that the check vectorises: a
        // NaN and a crossed pair both fail `lo <= hi`, and only then are they told apart (a
        // NaN anywhere makes the input invalid, whatever else is wrong with it).
        let mut finite = true;
        for fi in f {
            finite &= fi.is_finite();
        }
        // Over the flattened rows: block by block, the x86-64-v3 build vectorised across the
        // blocks, gathering one entry of each into a vector (about 300 instructions a solve;
        // flattened, the mean planning call fell by 440).
        let mut ordered = true;
        for (l, h) in lo.as_flattened().iter().zip(hi.as_flattened()) {
            ordered &= l <= h;
        }
        if !(finite && ordered) {
            let nan = !finite
                || lo
                    .iter()
                    .flatten()
                    .zip(hi.iter().flatten())
                    .any(|(l, h)| l.partial_cmp(h).is_none());
            if nan {
                ws.clear();
            } else {
                out.status = SolveStatus::Infeasible;
            }
            return out;
        }

        // g = H^-1 f = R^-1 v with v = R^-T f; the least-distance bounds are the bounds
        // shifted by M v = A g, which only the working set's rows need. From an empty set it
        // waits until a row enters: the first point is then -g, whose rows are -M v (see
        // where a row is added), so a solve whose unconstrained optimum is feasible, the
        // commonest cold QP, evaluates the rows once, not twice.
        let g = Self::times(&self.q[0], f);
        let mut mv = [[T::zero(); N]; BLOCKS];
        let mut mv_known = !ws.is_empty();
        if mv_known {
            mv = rows.apply(&g);
        }
        let dlo = |mv: &[[T; N]; BLOCKS], b: usize, i: usize| lo[b][i] + mv[b][i];
        let dhi = |mv: &[[T; N]; BLOCKS], b: usize, i: usize| hi[b][i] + mv[b][i];
        // A warm-start row whose active bound has become infinite cannot stay active.
        let mut k = 0;
        while k < ws.n() {
            let id = ws.id[k];
            let (b, i) = id.at::<N>();
            let bound = if ws.upper[k] {
                dhi(&mv, b, i)
            } else {
                dlo(&mv, b, i)
            };
            if bound.is_finite() {
                k += 1;
            } else {
                ws.remove(k);
            }
        }

        // A row misses its bound when it does so by more than the tolerance both in the
        // problem's units (relative to max(1, |bound|)) and as a distance in u (`excess /
        // |m|`): by more than `tol * min(max(1, |bound|), |m|)`, never less than
        // `tol * min(1, |m|)`, the floor a first scan tests against.
        let tol = settings.primal_tol;
        let miss = |bound: T, norm: T| tol * smaller(abs_or_one(bound), norm);

        let mut iterations: u16 = 0;
        let mut status = SolveStatus::IterationLimit;
        // The point is built in `out.x`, and its `A x` lives within a pass: held over the
        // loop, it was zeroed before it (a memset a solve, 49 instructions at x86-64-v3).
        // Entry `k` of the equality-constrained problem's right-hand side on W.
        let rhs = |ws: &WorkingSet<T, N>, mv: &[[T; N]; BLOCKS], k: usize| {
            // Clamped as in `gram`.
            let k = k.min(N.saturating_sub(1));
            let (b, i) = ws.id[k].at::<N>();
            if ws.upper[k] {
                -dhi(mv, b, i)
            } else {
                dlo(mv, b, i)
            }
        };
        // `L^-1 rhs` of the working set's leading `z_valid` rows (`WorkingSet::solve_gram`);
        // every `ws.remove(k)` below lowers `z_valid` to `k`.
        let mut z = [T::zero(); N];
        let mut z_valid = 0;
        // The row the last dependent entry dropped (see below).
        let mut dropped_dependent: Option<RowId> = None;
        // Bound: every pass either ends the solve or makes at least one active-set change,
        // and `iterations` counts the changes (each input row that enters beside another,
        // too) up to the cap: at most `max_iterations + 1` passes. The cap is tested before a
        // change, not before a pass, so a QP that needs exactly `max_iterations` changes is
        // solved: its last pass only verifies the point (tested before a pass, such a solve
        // stopped at `IterationLimit` with its point found).
        loop {
            // Multipliers of the equality-constrained problem on W.
            let lam_star = ws.solve_gram(|k| rhs(ws, &mv, k), &mut z, &mut z_valid);

            // Step from the current dual point towards it, dropping the first blocking row.
            let mut t = T::one();
            let mut blocking = None;
            for k in 0..ws.n() {
                let p = lam_star[k] - ws.lambda[k];
                if p < T::zero() {
                    let tk = -ws.lambda[k] / p;
                    if tk < t {
                        t = tk;
                        blocking = Some(k);
                    }
                }
            }
            if let Some(kb) = blocking {
                if iterations >= settings.max_iterations {
                    break;
                }
                for k in 0..ws.n() {
                    ws.lambda[k] += t * (lam_star[k] - ws.lambda[k]);
                }
                ws.remove(kb);
                z_valid = z_valid.min(kb);
                iterations += 1;
                continue;
            }
            ws.lambda = lam_star;
            // Multipliers past the bound say the dual is unbounded to working precision, as a
            // dependent step past it does (below): the problem is infeasible. Without the test
            // an infeasible lateral QP the search found near s3-cutin-car-50 step 11
            // (tests/data/infeasible_lat_qp.rs) grew them through independent entries to 1e15,
            // where rounding undoes every dual step, and two rows of step 15 then swapped to the
            // cap, warm and cold (100 changes). O(|W|).
            let mut largest = T::zero();
            for lam in ws.lambda.iter().take(ws.n()) {
                largest = largest.at_least(*lam);
            }
            if largest > T::DUAL_BOUND {
                status = SolveStatus::Infeasible;
                break;
            }

            // Primal point u = sum w_k m_k, w_k = -lambda_k at an upper bound, lambda_k at a
            // lower, and a = R^-1 (u - v) = sum w_k q_k - g.
            let x = &mut out.x;
            *x = g;
            for xj in x.iter_mut() {
                *xj = -*xj;
            }
            for k in 0..ws.n() {
                let id = ws.id[k];
                let (b, i) = id.at::<N>();
                let w = if ws.upper[k] {
                    -ws.lambda[k]
                } else {
                    ws.lambda[k]
                };
                for (xj, qj) in x.iter_mut().zip(&self.q[b][i]) {
                    *xj += w * *qj;
                }
            }

            // A row is violated when it misses its bound by more than the tolerance, either in
            // the problem's own units (relative to max(1, |bound|)) or as a distance from its
            // half-space in u; of those, the one farthest in u enters. Since m_i u - (hi_i + m_i v) = a_i x - hi_i,
            // both are read off `A x`, evaluated through the rows' structure
            // (`Rows::apply`), not as a dense product with M.
            // Both tests in one threshold per bound (`miss`).
            let ax = rows.apply(x);
            // First a scan against the floor of every threshold: at a solved point it clears
            // every row, and only when a row is not cleared are the rows tested against their
            // own thresholds. Branch-free within a block (`|=`, which vectorises on x86-64),
            // stopping after the first block with a row not cleared. Branch-free over all rows
            // it cost the Cortex-M4 image 4 % of its median call in flag arithmetic; a branch
            // per row cost x86-64 the vectorised loop; per block, against a branch per row:
            // x86-64 cold axis solves -6.5 %, planning calls f64 -1.6 %, f32 -5.3 % (counts
            // worker), the Cortex-M4 median unchanged and its maximum -0.7 % (firmware_qemu).
            // The blocks before `first` cleared the floor: the full scan starts at `first`.
            let first = self.first_missed_block(&ax, lo, hi, tol);
            let suspect = first < BLOCKS;
            let mut worst = T::zero();
            let mut add: Option<(RowId, bool)> = None;
            let mut near = false;
            for b in first..BLOCKS {
                // The rows not cleared at the floor, 32 at a time as the bits of a mask
                // computed without a branch (vectorised on x86-64), then visited bit by bit
                // in row order: a row cleared at the floor needs no threshold (and no square
                // root). Against a branch per row (counts worker): the costliest f64 call
                // 128449 -> 117289 instructions, the mean call +4; the Cortex-M4 median
                // +0.4 % (firmware_qemu). Bound: `N / 32` rounded up chunks, each visiting
                // at most 32 rows.
                for base in (0..N).step_by(32) {
                    let mut hits =
                        Self::floor_misses(&ax[b], &lo[b], &hi[b], &self.floor[b], tol, base);
                    while hits != 0 {
                        let i = base + hits.trailing_zeros() as usize;
                        hits &= hits - 1;
                        let i = i.min(N.saturating_sub(1));
                        let over = ax[b][i] - hi[b][i];
                        let under = lo[b][i] - ax[b][i];
                        let norm = self.norm2[b][i].sqrt();
                        let (miss_hi, miss_lo) = (miss(hi[b][i], norm), miss(lo[b][i], norm));
                        let (excess, upper, miss) = if over > miss_hi {
                            (over, true, miss_hi)
                        } else if under > miss_lo {
                            (under, false, miss_lo)
                        } else {
                            continue;
                        };
                        // Only a row that misses its bound gets here: the division is rare.
                        let viol = excess / norm;
                        if viol > worst {
                            let id = RowId {
                                block: b as u8,
                                row: i as u8,
                            };
                            if !ws.contains(id) {
                                worst = viol;
                                add = Some((id, upper));
                                near = excess <= T::lit(NEAR_MISS) * miss;
                            }
                        }
                    }
                }
            }
            let Some((id, upper)) = add else {
                status = verified(&ax, lo, hi, suspect, settings);
                break;
            };
            // The first row to enter an empty set: the point was -g, and negation is exact,
            // so `M v = A g` is `-A x` bit for bit.
            if !mv_known {
                for (mvb, axb) in mv.iter_mut().zip(&ax) {
                    for (m, a) in mvb.iter_mut().zip(axb) {
                        *m = -*a;
                    }
                }
                mv_known = true;
            }
            // Two nearly dependent rows at one bound (a plan resting on a box edge for
            // several steps) can each miss by a hair once the other is in, and a dependent
            // entry swaps them for ever: in f32, `staggered-parked-vans` cycled position rows
            // 16 and 17 of the lateral QP to the cap, 5.1e-5 over a 5e-5 tolerance. When the
            // row to enter is the one the last dependent entry dropped and the worst miss is
            // within `NEAR_MISS` tolerances, this point is as good as the precision allows;
            // the KKT check (`verify_tol`) still has the last word.
            if near && dropped_dependent == Some(id) {
                status = verified(&ax, lo, hi, suspect, settings);
                break;
            }
            dropped_dependent = None;
            if iterations >= settings.max_iterations {
                break;
            }

            // Add it; when it depends on W, first move along the dual null-space direction
            // until a row of W leaves (or prove infeasibility: DAQP, Algorithm 1).
            let n2 = {
                let (b, i) = id.at::<N>();
                self.norm2[b][i]
            };
            let mut lam_new = T::zero();
            // Bound: each pass removes one row from W, and W holds at most N rows.
            loop {
                let (l_new, d_new) = ws.border(|k| self.gram(ws, k, id, upper), n2);
                if d_new > settings.pivot_tol * n2 && ws.len < N {
                    ws.push(id, upper, l_new, d_new, lam_new);
                    break;
                }
                let alpha = ws.combination(&l_new);
                let mut t = T::zero();
                let mut blocking = None;
                for k in 0..ws.n() {
                    if alpha[k] > T::zero() {
                        let tk = ws.lambda[k] / alpha[k];
                        if blocking.is_none() || tk < t {
                            t = tk;
                            blocking = Some(k);
                        }
                    }
                }
                let Some(kb) = blocking.filter(|_| lam_new + t <= T::DUAL_BOUND) else {
                    status = SolveStatus::Infeasible;
                    break;
                };
                for k in 0..ws.n() {
                    ws.lambda[k] -= t * alpha[k];
                }
                lam_new += t;
                dropped_dependent = ws.id.get(kb).copied();
                ws.remove(kb);
                z_valid = z_valid.min(kb);
                iterations = iterations.saturating_add(1);
                // The cap counts these changes too: it is the bound, not a target.
                if iterations >= settings.max_iterations {
                    break;
                }
            }
            if status == SolveStatus::Infeasible || iterations >= settings.max_iterations {
                break;
            }
            iterations = iterations.saturating_add(1);
            // The other input rows that miss their bound at this point enter with it, at
            // multiplier 0, each a change of its own: rows at a zero multiplier keep the
            // dual point feasible, and one whose multiplier on the new set would be negative
            // blocks the next step at once and leaves (also counted). Input rows are
            // columns of the identity, so only rows already in `W` can make one dependent.
            // Where a box forces the floor at every step (staggered-parked-vans step 3: the
            // longitudinal QP brakes at its floor throughout), each floor row took a pass of
            // its own, its point, Gram solve and scan of every row: 20 passes, now 7.
            if id.block == 0 {
                for i in 0..N {
                    if iterations >= settings.max_iterations || ws.len >= N {
                        break;
                    }
                    let norm = self.norm2[0][i].sqrt();
                    let upper = ax[0][i] - hi[0][i] > miss(hi[0][i], norm);
                    if !upper && lo[0][i] - ax[0][i] <= miss(lo[0][i], norm) {
                        continue;
                    }
                    let other = RowId {
                        block: 0,
                        row: i as u8,
                    };
                    if ws.contains(other) {
                        continue;
                    }
                    let n2 = self.norm2[0][i];
                    let (l_new, d_new) = ws.border(|k| self.gram(ws, k, other, upper), n2);
                    if d_new > settings.pivot_tol * n2 {
                        ws.push(other, upper, l_new, d_new, T::zero());
                        iterations = iterations.saturating_add(1);
                    }
                }
            }
        }

        out.status = status;
        out.iterations = iterations;
        out.active = ws.len as u8;
        if status == SolveStatus::Solved {
            // 1/2 a'Ha + f'a = 1/2 |u|^2 - 1/2 |v|^2, with |v|^2 = f'g and, since the
            // multipliers solve G_W lambda = rhs and u'u = lambda' G_W lambda, |u|^2 =
            // lambda . rhs: O(|W|).
            let mut uu = T::zero();
            for k in 0..ws.n() {
                uu += ws.lambda[k] * rhs(ws, &mv, k);
            }
            out.objective = T::lit(0.5) * (uu - dot(f, &g));
        } else {
            ws.clear();
            // Not meaningful, but defined: never a stale iterate.
            out.x = [T::zero(); N];
        }
        out
    }
}

/// The outcome of a solve that stopped at a point with no row left to add (`ax` its `A x`): a
/// solved point is verified against the original rows in the problem's units. Near an infeasible
/// problem the least-distance point can satisfy its own rows (the working set's are not
/// scanned) while `a = R^-1 u - g` loses the digits that made it feasible (seen in f32 with
/// multipliers near 1e6). Such a point is `Infeasible`, never used. A last scan that cleared
/// every row at the floor (`suspect` false) has proved it already when
/// `primal_tol <= verify_tol`. O(N).
fn verified<T: Real, const N: usize>(
    ax: &[[T; N]; BLOCKS],
    lo: &[[T; N]; BLOCKS],
    hi: &[[T; N]; BLOCKS],
    suspect: bool,
    settings: &SolverSettings<T>,
) -> SolveStatus {
    if (suspect || settings.primal_tol > settings.verify_tol)
        && !within(ax, lo, hi, settings.verify_tol)
    {
        SolveStatus::Infeasible
    } else {
        SolveStatus::Solved
    }
}

/// True when every row value `y` is within its bounds to `tol` relative to `max(1, |bound|)`;
/// infinite bounds pass (`inf <= inf`). Branch-free, `&` not `&&`, so it vectorises. O(N).
pub fn within<T: Real, const N: usize>(
    y: &[[T; N]; BLOCKS],
    lo: &[[T; N]; BLOCKS],
    hi: &[[T; N]; BLOCKS],
    tol: T,
) -> bool {
    let mut ok = true;
    for b in 0..BLOCKS {
        for k in 0..N {
            let (l, h) = (lo[b][k], hi[b][k]);
            ok &= y[b][k] - h <= tol * abs_or_one(h);
            ok &= l - y[b][k] <= tol * abs_or_one(l);
        }
    }
    ok
}

/// The working set of the dual active-set method with the `L D L'` factor of its Gram matrix
/// and its multipliers. Kept between steps for the warm start; at most `N` rows, since more
/// rows than variables cannot be linearly independent.
#[derive(Clone, Debug)]
pub struct WorkingSet<T, const N: usize> {
    len: usize,
    id: [RowId; N],
    upper: [bool; N],
    /// Unit lower-triangular factor, row-major: `l[r][c]` for `c < r`.
    l: [[T; N]; N],
    dg: [T; N],
    lambda: [T; N],
}

impl<T: Real, const N: usize> Default for WorkingSet<T, N> {
    fn default() -> Self {
        WorkingSet {
            len: 0,
            id: [RowId::default(); N],
            upper: [false; N],
            l: [[T::zero(); N]; N],
            dg: [T::zero(); N],
            lambda: [T::zero(); N],
        }
    }
}

impl<T: Real, const N: usize> WorkingSet<T, N> {
    /// Forget every row (a cold start).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Rows in the set.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no row is active.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The active rows with their side (`true` = upper bound) and multiplier, after a solve.
    pub fn active(&self) -> impl Iterator<Item = (RowId, bool, T)> + '_ {
        (0..self.n()).map(move |k| (self.id[k], self.upper[k], self.lambda[k]))
    }

    /// `len`, with the invariant `len <= N` stated so that indexing below it needs no bounds
    /// check (and has no panic path).
    #[inline(always)]
    fn n(&self) -> usize {
        self.len.min(N)
    }

    fn contains(&self, id: RowId) -> bool {
        self.id[..self.n()].contains(&id)
    }

    /// Solve `(L D L') y = rhs` on the first `len` entries, `rhs(k)` giving entry `k`.
    /// `z[..*valid]` holds `L^-1 rhs` of the leading rows from an earlier call: an added row
    /// leaves those entries as they were and a dropped row `k` only those from `k` on
    /// (`remove` rewrites the factor's trailing rows alone), so the forward substitution
    /// resumes at `*valid` and an addition costs O(|W|) there instead of O(|W|^2 / 2).
    fn solve_gram(&self, rhs: impl Fn(usize) -> T, z: &mut [T; N], valid: &mut usize) -> [T; N] {
        let n = self.n();
        for r in (*valid).min(n)..n {
            let mut acc = rhs(r);
            for c in 0..r {
                acc -= self.l[r][c] * z[c];
            }
            z[r] = acc;
        }
        *valid = n;
        let mut y = [T::zero(); N];
        for r in 0..n {
            y[r] = z[r] / self.dg[r];
        }
        for r in (0..n).rev() {
            for c in r + 1..n {
                y[r] -= self.l[c][r] * y[c];
            }
        }
        y
    }

    /// The new factor row for a candidate row with Gram column `gram(k)` and squared norm
    /// `n2`: its `L` entries and its pivot. O(|W|^2 / 2) beside the |W| calls of `gram`.
    fn border(&self, gram: impl Fn(usize) -> T, n2: T) -> ([T; N], T) {
        let n = self.n();
        let mut r = [T::zero(); N];
        for k in 0..n {
            let mut acc = gram(k);
            for c in 0..k {
                acc -= self.l[k][c] * r[c];
            }
            r[k] = acc;
        }
        let mut l_new = [T::zero(); N];
        let mut d_new = n2;
        for k in 0..n {
            l_new[k] = r[k] / self.dg[k];
            d_new -= r[k] * l_new[k];
        }
        (l_new, d_new)
    }

    /// `alpha = G_W^-1 c` from a candidate's factor row `l_new = (L D)^-1 c` (`border`): the
    /// combination of `W` that reproduces the candidate when its pivot vanishes. Only a
    /// dependent candidate needs it, so it is not part of `border`.
    fn combination(&self, l_new: &[T; N]) -> [T; N] {
        let n = self.n();
        let mut alpha = *l_new;
        for k in (0..n).rev() {
            for c in k + 1..n {
                alpha[k] -= self.l[c][k] * alpha[c];
            }
        }
        alpha
    }

    fn push(&mut self, id: RowId, upper: bool, l_new: [T; N], d_new: T, lambda: T) {
        let n = self.n();
        // The caller adds only below capacity; the test makes that visible to the compiler.
        if n >= N {
            return;
        }
        self.l[n][..n].copy_from_slice(&l_new[..n]);
        self.dg[n] = d_new;
        self.id[n] = id;
        self.upper[n] = upper;
        self.lambda[n] = lambda;
        self.len = n + 1;
    }

    /// Drop row `k`: a rank-one update of the trailing factor with column `k`, then close
    /// the gap (Gill, Golub, Murray and Saunders, method C1).
    fn remove(&mut self, k: usize) {
        let n = self.n();
        if k >= n {
            return;
        }
        let mut w = [T::zero(); N];
        for (wr, row) in w.iter_mut().zip(&self.l).take(n).skip(k + 1) {
            *wr = row[k];
        }
        let mut alpha = self.dg[k];
        for i in k + 1..n {
            let p = w[i];
            let d_old = self.dg[i];
            let d_new = d_old + alpha * p * p;
            let beta = p * alpha / d_new;
            alpha = alpha * d_old / d_new;
            self.dg[i] = d_new;
            for (wr, row) in w.iter_mut().zip(self.l.iter_mut()).take(n).skip(i + 1) {
                *wr -= p * row[i];
                row[i] += beta * *wr;
            }
        }
        // Close the gap: rows below k move up one, and in them the columns right of k move
        // left one. Iterators, not indices: no bounds check, so no panic path.
        for r in k + 1..n {
            let (Some(row), Some(up)) = (self.l.get(r).copied(), self.l.get_mut(r - 1)) else {
                break;
            };
            for (dst, src) in up.iter_mut().zip(row.iter()).take(k) {
                *dst = *src;
            }
            for (dst, src) in up
                .iter_mut()
                .skip(k)
                .zip(row.iter().skip(k + 1))
                .take(r - k - 1)
            {
                *dst = *src;
            }
        }
        self.dg.copy_within(k + 1..n, k);
        self.id.copy_within(k + 1..n, k);
        self.upper.copy_within(k + 1..n, k);
        self.lambda.copy_within(k + 1..n, k);
        self.len = n - 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 6;

    /// Rows given densely: the identity, then three blocks of fixed pseudo-random entries.
    struct Dense([SMatrix<f64, N, N>; BLOCKS]);

    impl Rows<f64, N> for Dense {
        fn apply(&self, x: &[f64; N]) -> [[f64; N]; BLOCKS] {
            let mut y = [[0.0; N]; BLOCKS];
            for (yb, a) in y.iter_mut().zip(&self.0) {
                for (r, yr) in yb.iter_mut().enumerate() {
                    *yr = (0..N).map(|c| a[(r, c)] * x[c]).sum();
                }
            }
            y
        }
        fn dense(&self) -> [SMatrix<f64, N, N>; BLOCKS] {
            self.0
        }
    }

    /// An input row's Gram entry read from `q` is the entry `m . m` gives, with either row
    /// in the working set and either side: the one-load shortcut of `gram` (f64) reads the
    /// right element of `H^-1 a`.
    #[test]
    fn an_input_rows_gram_entries_from_q_are_the_dot_products_of_m() {
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut blocks = [SMatrix::<f64, N, N>::identity(); BLOCKS];
        for b in blocks.iter_mut().skip(1) {
            *b = SMatrix::from_fn(|_, _| next());
        }
        let g = SMatrix::<f64, N, N>::from_fn(|_, _| next());
        let h = g * g.transpose() + SMatrix::identity();
        let rows = Dense(blocks);
        let ldp = Ldp::new(&h, &rows).expect("positive definite");
        for ik in 0..N {
            let input = RowId {
                block: 0,
                row: ik as u8,
            };
            for b in 0..BLOCKS {
                for i in 0..N {
                    let other = RowId {
                        block: b as u8,
                        row: i as u8,
                    };
                    let want = dot(&ldp.m[0][ik], &ldp.m[b][i]);
                    for (held, entering) in [(input, other), (other, input)] {
                        for (held_upper, upper) in [(true, true), (true, false), (false, true)] {
                            let mut ws = WorkingSet::<f64, N>::default();
                            ws.push(held, held_upper, [0.0; N], 1.0, 0.0);
                            let got = ldp.gram(&ws, 0, entering, upper);
                            let signed = if held_upper == upper { want } else { -want };
                            assert!(
                                (got - signed).abs() <= 1e-12 * (1.0 + want.abs()),
                                "rows {held:?} and {entering:?}: {got} against {signed}"
                            );
                        }
                    }
                }
            }
        }
    }
}
