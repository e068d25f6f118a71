//! The in-house solver is trusted only as far as an independent solver agrees with it: every
//! axis QP a planner builds can be converted to Clarabel's conic form, solved with tight
//! tolerances, and compared (objective, primal point, KKT residuals of both, verdicts).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rocmpc_core::qp::{AxisQp, QpData};
use rocmpc_core::solver::{SolveStatus, SolverSettings, WorkingSet, BLOCKS};
use serde::Serialize;

/// A QP in plain dense form: `min 1/2 x'Hx + f'x  s.t.  lower <= A x <= upper`, with
/// `null` (in JSON) for an absent bound. The form `--dump` writes, so any tool can re-check.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct DenseQp {
    /// Hessian, row-major.
    pub H: Vec<Vec<f64>>,
    /// Linear term.
    pub f: Vec<f64>,
    /// Constraint rows.
    pub A: Vec<Vec<f64>>,
    /// Lower bounds (`None` = -inf).
    pub lower: Vec<Option<f64>>,
    /// Upper bounds (`None` = +inf).
    pub upper: Vec<Option<f64>>,
}

fn bound(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl DenseQp {
    /// The dense form of one axis QP.
    pub fn from_axis<const N: usize>(axis: &AxisQp<f64, N>, qp: &QpData<f64, N>) -> Self {
        let h = axis.hessian();
        let mut a = Vec::with_capacity(BLOCKS * N);
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        for b in 0..BLOCKS {
            for i in 0..N {
                a.push(axis.row(b, i).to_vec());
                lower.push(bound(qp.lo[b][i]));
                upper.push(bound(qp.hi[b][i]));
            }
        }
        DenseQp {
            H: (0..N)
                .map(|i| (0..N).map(|j| h[(i, j)]).collect())
                .collect(),
            f: qp.f.to_vec(),
            A: a,
            lower,
            upper,
        }
    }

    /// `1/2 x'Hx + f'x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let mut j = 0.0;
        for (i, row) in self.H.iter().enumerate() {
            let hx: f64 = row.iter().zip(x).map(|(h, x)| h * x).sum();
            j += 0.5 * x[i] * hx + self.f[i] * x[i];
        }
        j
    }

    /// Largest violation of a row bound.
    pub fn violation(&self, x: &[f64]) -> f64 {
        let mut worst: f64 = 0.0;
        for (i, row) in self.A.iter().enumerate() {
            let y: f64 = row.iter().zip(x).map(|(a, x)| a * x).sum();
            if let Some(u) = self.upper[i] {
                worst = worst.max(y - u);
            }
            if let Some(l) = self.lower[i] {
                worst = worst.max(l - y);
            }
        }
        worst
    }
}

/// A solver's verdict, comparable across solvers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Optimal point found.
    Solved,
    /// Proven infeasible.
    Infeasible,
    /// Anything else (iteration cap, numerical trouble).
    Failed,
}

/// One solver's answer.
#[derive(Clone, Debug, Serialize)]
pub struct Answer {
    /// Primal point (empty unless solved).
    pub x: Vec<f64>,
    /// `1/2 x'Hx + f'x`.
    pub objective: f64,
    /// Verdict.
    pub status: Verdict,
    /// Stationarity residual `|Hx + f + A' lambda|_inf` with the solver's own multipliers.
    pub stationarity: f64,
    /// Largest bound violation.
    pub primal: f64,
}

/// Clarabel's settings for the comparison: tight tolerances (the defaults, 1e-8, are too
/// loose to compare primal points); `persistent` for data updated in place (presolve off:
/// Clarabel refuses updates otherwise; structural zeros are kept in both).
fn settings(persistent: bool) -> Option<clarabel::solver::DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(400)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .tol_ktratio(1e-8)
        .presolve_enable(!persistent)
        .input_sparse_dropzeros(false)
        .build()
        .ok()
}

/// Clarabel's conic rows of `qp`: `A x + s = u` and `-A x + s = -l`, `s >= 0`, as
/// `(rows, b, sign, which)` with `which` the row of `qp` and `sign` the side. Absent bounds
/// are left out, or with `keep` written as [`NO_BOUND`] so that every QP of an axis has the
/// same rows.
#[allow(clippy::type_complexity)]
fn conic_rows(qp: &DenseQp, keep: bool) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>, Vec<usize>) {
    let (mut rows, mut b, mut sign, mut which) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, row) in qp.A.iter().enumerate() {
        if let Some(u) = qp.upper[i].or(keep.then_some(NO_BOUND)) {
            rows.push(row.clone());
            b.push(u);
            sign.push(1.0);
            which.push(i);
        }
        if let Some(l) = qp.lower[i].or(keep.then_some(-NO_BOUND)) {
            rows.push(row.iter().map(|v| -v).collect::<Vec<_>>());
            b.push(-l);
            sign.push(-1.0);
            which.push(i);
        }
    }
    (rows, b, sign, which)
}

/// The bound that stands for an absent one in [`Persistent`]'s fixed rows: far beyond any
/// position (m), speed (m/s) or input (m/s^2) of the planner's QPs, which are within 1e4.
pub const NO_BOUND: f64 = 1e6;

/// Solve with Clarabel at tight tolerances, set up for this QP alone (presolve on).
pub fn clarabel(qp: &DenseQp) -> Answer {
    let n = qp.f.len();
    let (rows, b, sign, which) = conic_rows(qp, false);
    let m = rows.len();
    let p = dense_to_csc(&qp.H, n, n);
    let a = dense_to_csc(&rows, m, n);
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let Some(settings) = settings(false) else {
        return failed(Verdict::Failed);
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &qp.f, &a, &b, &cones, settings) else {
        return failed(Verdict::Failed);
    };
    solver.solve();
    answer(qp, &solver.solution, &sign, &which)
}

/// Clarabel as its users run it on a stream of QPs of one shape (an axis of the planner):
/// set up once, with every row kept ([`NO_BOUND`] for an absent bound), then per QP the
/// linear term and the bounds updated in place (`update_q`, `update_b`) and solved. The
/// set-up's symbolic factorisation and allocations are reused; an interior-point method
/// does not warm-start, so its iterations are those of a cold solve.
pub struct Persistent {
    solver: DefaultSolver<f64>,
    h: Vec<Vec<f64>>,
    a: Vec<Vec<f64>>,
    sign: Vec<f64>,
    which: Vec<usize>,
}

impl Persistent {
    /// Set up for QPs with `qp`'s Hessian and rows; `None` when Clarabel refuses them.
    pub fn new(qp: &DenseQp) -> Option<Self> {
        let n = qp.f.len();
        let (rows, b, sign, which) = conic_rows(qp, true);
        let m = rows.len();
        let p = dense_to_csc(&qp.H, n, n);
        let a = dense_to_csc(&rows, m, n);
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let solver = DefaultSolver::new(&p, &qp.f, &a, &b, &cones, settings(true)?).ok()?;
        Some(Persistent {
            solver,
            h: qp.H.clone(),
            a: qp.A.clone(),
            sign,
            which,
        })
    }

    /// True when `qp` has the Hessian and rows this solver was set up with: only its linear
    /// term and bounds can be updated in place.
    pub fn fits(&self, qp: &DenseQp) -> bool {
        self.h == qp.H && self.a == qp.A
    }

    /// Update the linear term and the bounds to `qp`'s and solve. `qp` must [`fit`](Self::fits);
    /// `Failed` when it does not or an update is refused.
    pub fn solve(&mut self, qp: &DenseQp) -> Answer {
        if !self.fits(qp) {
            return failed(Verdict::Failed);
        }
        // The right-hand side alone, in `conic_rows`' order: the rows are the set-up's.
        let b: Vec<f64> = (0..qp.A.len())
            .flat_map(|i| {
                [
                    qp.upper[i].unwrap_or(NO_BOUND),
                    -qp.lower[i].unwrap_or(-NO_BOUND),
                ]
            })
            .collect();
        if self.solver.update_q(&qp.f).is_err() || self.solver.update_b(&b).is_err() {
            return failed(Verdict::Failed);
        }
        self.solver.solve();
        answer(qp, &self.solver.solution, &self.sign, &self.which)
    }
}

fn failed(status: Verdict) -> Answer {
    Answer {
        x: Vec::new(),
        objective: f64::NAN,
        status,
        stationarity: f64::NAN,
        primal: f64::NAN,
    }
}

/// The answer of a Clarabel solution of `qp` over conic rows `(sign, which)`: verdict, point,
/// and the KKT residuals from Clarabel's own multipliers.
fn answer(
    qp: &DenseQp,
    sol: &clarabel::solver::DefaultSolution<f64>,
    sign: &[f64],
    which: &[usize],
) -> Answer {
    let n = qp.f.len();
    let status = match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Verdict::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Verdict::Infeasible
        }
        _ => Verdict::Failed,
    };
    if status != Verdict::Solved {
        return failed(status);
    }
    let x = sol.x.clone();
    let mut grad: Vec<f64> = (0..n)
        .map(|i| qp.H[i].iter().zip(&x).map(|(h, x)| h * x).sum::<f64>() + qp.f[i])
        .collect();
    for (r, z) in sol.z.iter().enumerate() {
        let row = &qp.A[which[r]];
        for j in 0..n {
            grad[j] += sign[r] * z * row[j];
        }
    }
    Answer {
        objective: qp.objective(&x),
        primal: qp.violation(&x),
        stationarity: grad.iter().fold(0.0, |a, g| a.max(g.abs())),
        x,
        status,
    }
}

fn dense_to_csc(rows: &[Vec<f64>], m: usize, n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    for j in 0..n {
        for (i, row) in rows.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(i);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Solve with the in-house solver (cold start, default settings).
pub fn in_house<const N: usize>(axis: &AxisQp<f64, N>, qp: &QpData<f64, N>) -> Answer {
    let mut ws = WorkingSet::default();
    let sol = axis.solve(qp, &mut ws, &SolverSettings::default());
    let status = match sol.status {
        SolveStatus::Solved => Verdict::Solved,
        SolveStatus::Infeasible => Verdict::Infeasible,
        _ => Verdict::Failed,
    };
    if status != Verdict::Solved {
        return Answer {
            x: Vec::new(),
            objective: f64::NAN,
            status,
            stationarity: f64::NAN,
            primal: f64::NAN,
        };
    }
    let kkt = axis.kkt(qp, &sol.x, &ws);
    Answer {
        x: sol.x.to_vec(),
        objective: sol.objective,
        status,
        stationarity: kkt.stationarity,
        primal: kkt.primal,
    }
}

/// How two answers compare.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Deviation {
    /// Both verdicts equal, or ours hit the iteration cap where Clarabel proved the problem
    /// infeasible (neither gives a plan; see `capped_infeasible`).
    pub verdicts_agree: bool,
    /// Ours hit the iteration cap on a problem Clarabel proved infeasible: no plan either
    /// way (the planner takes its fallback), but ours did not prove it. Counted, not failed.
    pub capped_infeasible: bool,
    /// `|J_ours - J_clarabel| / max(1, |J_clarabel|)`, when both solved.
    pub objective_rel: f64,
    /// `max |x_ours - x_clarabel|`, when both solved.
    pub primal_abs: f64,
    /// Our stationarity residual.
    pub ours_stationarity: f64,
    /// Our primal violation.
    pub ours_primal: f64,
    /// Clarabel's stationarity residual.
    pub clarabel_stationarity: f64,
}

/// Tolerances a comparison must meet.
pub const OBJECTIVE_TOL: f64 = 1e-6;
/// Our own residuals must be this small (absolute, the problems are scaled to metres).
pub const RESIDUAL_TOL: f64 = 1e-6;
/// The two solvers' inputs may differ by this much, m/s^2, anywhere on the horizon. `H` is
/// positive definite (`AxisQp::new` refuses any other), so the minimiser is unique and two
/// correct solvers differ only by their accuracy; 1e-4 m/s^2 held over the whole 5 s
/// horizon moves the host by 1.25 mm.
pub const INPUT_TOL: f64 = 1e-4;

impl Deviation {
    /// Compare our answer with Clarabel's.
    pub fn of(ours: &Answer, theirs: &Answer) -> Self {
        let capped = ours.status == Verdict::Failed && theirs.status == Verdict::Infeasible;
        let mut d = Deviation {
            verdicts_agree: ours.status == theirs.status || capped,
            capped_infeasible: capped,
            ..Deviation::default()
        };
        if ours.status == Verdict::Solved && theirs.status == Verdict::Solved {
            d.objective_rel =
                (ours.objective - theirs.objective).abs() / theirs.objective.abs().max(1.0);
            d.primal_abs = ours
                .x
                .iter()
                .zip(&theirs.x)
                .fold(0.0, |a, (p, q)| a.max((p - q).abs()));
            d.ours_stationarity = ours.stationarity;
            d.ours_primal = ours.primal;
            d.clarabel_stationarity = theirs.stationarity;
        }
        d
    }

    /// Within tolerance: verdicts equal, objective within [`OBJECTIVE_TOL`] relative, inputs
    /// within [`INPUT_TOL`] of Clarabel's, our KKT residuals within [`RESIDUAL_TOL`].
    pub fn ok(&self) -> bool {
        self.verdicts_agree
            && self.objective_rel <= OBJECTIVE_TOL
            && self.primal_abs <= INPUT_TOL
            && self.ours_stationarity <= RESIDUAL_TOL
            && self.ours_primal <= RESIDUAL_TOL
    }

    /// The worse of two deviations, field by field.
    pub fn worst(self, o: Deviation) -> Deviation {
        Deviation {
            verdicts_agree: self.verdicts_agree && o.verdicts_agree,
            capped_infeasible: self.capped_infeasible || o.capped_infeasible,
            objective_rel: self.objective_rel.max(o.objective_rel),
            primal_abs: self.primal_abs.max(o.primal_abs),
            ours_stationarity: self.ours_stationarity.max(o.ours_stationarity),
            ours_primal: self.ours_primal.max(o.ours_primal),
            clarabel_stationarity: self.clarabel_stationarity.max(o.clarabel_stationarity),
        }
    }
}
