//! DAQP (Arnström, Bemporad and Axehill's dense dual active-set solver, in C) on the identical
//! ROCMPC axis QPs, against the in-house solver, QP by QP in one process.
//!
//! DAQP is run as an MPC user runs it: one workspace per axis and scenario, set up once with
//! the constant Hessian and rows (untimed), then per QP the linear term and bounds updated in
//! place (`daqp_update_ldp`) and solved from an empty working set (`daqp_solve`). The first
//! block of rows, the inputs themselves, are DAQP's simple bounds. It runs twice: as set up,
//! and with its unconstrained-optimum test (`DAQP_UPDATE_unconstrained`) on every update.
//!
//! The in-house figure is `AxisQp::solve` from an empty working set, with the planner's
//! settings: the bare active-set solve plus the check of the solved point against every row
//! (skipped when the floor scan cleared every row), no KKT residuals. Both sides get the same
//! QPs interleaved, and each QP's time is the fastest of its passes, so a preemption lands in
//! one pass of one QP, not in the figures.

#![allow(unsafe_code)] // the C boundary: DAQP's shim, nothing else

use crate::{pct, replay_qps, sorted, N};
use rocmpc_core::qp::AxisQp;
use rocmpc_core::qp::INPUT;
use rocmpc_core::solver::{SolveStatus, WorkingSet, BLOCKS};
use rocmpc_core::Planner;
use std::ffi::{c_int, c_void};
use std::hint::black_box;
use std::time::Instant;

unsafe extern "C" {
    fn rocmpc_daqp_new(
        n: c_int,
        m: c_int,
        ms: c_int,
        h: *const f64,
        a: *const f64,
        unconstrained: c_int,
    ) -> *mut c_void;
    fn rocmpc_daqp_solve(
        handle: *mut c_void,
        f: *mut f64,
        bu: *mut f64,
        bl: *mut f64,
        x: *mut f64,
    ) -> c_int;
}

/// DAQP's bound for "absent" (`DAQP_INF`).
const DAQP_INF: f64 = 1e30;
/// DAQP's exit flag for a proved infeasible problem.
const DAQP_EXIT_INFEASIBLE: c_int = -1;

/// One DAQP workspace for one axis (leaked at the end of the run: a harness, not a library).
struct Workspace(*mut c_void);

impl Workspace {
    fn new(axis: &AxisQp<f64, N>, unconstrained: bool) -> Self {
        let h = axis.hessian();
        let h: Vec<f64> = (0..N)
            .flat_map(|i| (0..N).map(move |j| h[(i, j)]))
            .collect();
        // The rows after the input block, row-major, in block order.
        let a: Vec<f64> = (0..BLOCKS)
            .filter(|b| *b != INPUT)
            .flat_map(|b| (0..N).flat_map(move |i| axis.row(b, i)))
            .collect();
        let (n, m) = (N as c_int, (BLOCKS * N) as c_int);
        // SAFETY: the shim copies `h` and `a` (n*n and (m-ms)*n values, as sized above).
        let ptr = unsafe { rocmpc_daqp_new(n, m, n, h.as_ptr(), a.as_ptr(), unconstrained.into()) };
        assert!(!ptr.is_null(), "DAQP set-up failed");
        Workspace(ptr)
    }

    /// Solve with the QP's linear term and bounds (`bu`, `bl`: all rows, input block first).
    fn solve(&self, f: &mut [f64; N], bu: &mut [f64], bl: &mut [f64]) -> (c_int, [f64; N]) {
        let mut x = [0.0; N];
        // SAFETY: `self.0` came from `rocmpc_daqp_new` with n = N, m = BLOCKS * N; `f` has N
        // values, `bu` and `bl` BLOCKS * N (checked), `x` N. DAQP may use the arrays only
        // during the call (the shim points its problem back at its own after).
        assert!(bu.len() == BLOCKS * N && bl.len() == BLOCKS * N);
        let flag = unsafe {
            rocmpc_daqp_solve(
                self.0,
                f.as_mut_ptr(),
                bu.as_mut_ptr(),
                bl.as_mut_ptr(),
                x.as_mut_ptr(),
            )
        };
        (flag, x)
    }
}

/// What the pass measured.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Axis QPs timed.
    pub qps: usize,
    /// Passes per QP (each QP's time is its fastest).
    pub passes: usize,
    /// In-house: median and worst QP, us.
    pub ours: (f64, f64),
    /// DAQP as set up: median and worst QP, us.
    pub daqp: (f64, f64),
    /// DAQP with its unconstrained-optimum test: median and worst QP, us.
    pub daqp_unconstrained: (f64, f64),
    /// QPs on which DAQP, the faster of its two ways on that QP, beat the in-house solver.
    pub daqp_faster: usize,
    /// The in-house solver's smallest lead on one QP: DAQP's better time over ours.
    pub smallest_lead: f64,
    /// Answers (of DAQP's two ways, on each QP) whose verdict, solved or infeasible, differs
    /// from ours.
    pub verdicts_differ: usize,
    /// Largest `|x_ours - x_daqp|` where both solved.
    pub worst_x_diff: f64,
}

impl Outcome {
    /// The stronger of DAQP's two ways: (median, worst) us, the smaller of each.
    pub fn daqp_best(&self) -> (f64, f64) {
        (
            self.daqp.0.min(self.daqp_unconstrained.0),
            self.daqp.1.min(self.daqp_unconstrained.1),
        )
    }
}

/// Time the in-house solver and DAQP (both ways) on every ROCMPC axis QP of the replay.
pub fn pass(rec: &[crate::Recorded], quick: bool) -> Outcome {
    let passes = if quick { 3 } else { 19 };
    let mut times: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut o = Outcome {
        passes,
        smallest_lead: f64::INFINITY,
        ..Outcome::default()
    };
    // Two workspaces (plain, unconstrained test) per axis, set up anew per scenario.
    let mut axes: Option<(usize, [[Workspace; 2]; 2])> = None;
    let mut ws = WorkingSet::<f64, N>::default();
    replay_qps(rec, quick, |s| {
        let pr = s.problems;
        let (lon, lat) = s.planner.axes();
        let settings = s.planner.settings().solver;
        if axes.as_ref().is_none_or(|(si, _)| *si != s.scenario) {
            let both = |a| [Workspace::new(a, false), Workspace::new(a, true)];
            axes = Some((s.scenario, [both(lon), both(lat)]));
        }
        let Some((_, axes)) = axes.as_ref() else {
            return;
        };
        for (k, (axis, data)) in [(lon, &pr.lon), (lat, &pr.lat)].into_iter().enumerate() {
            let clamp = |x: f64| x.clamp(-DAQP_INF, DAQP_INF);
            let mut bu: Vec<f64> = data.hi.iter().flat_map(|b| b.map(clamp)).collect();
            let mut bl: Vec<f64> = data.lo.iter().flat_map(|b| b.map(clamp)).collect();
            let mut f = data.f;
            let mut best = [f64::INFINITY; 3];
            let mut ours = None;
            let mut theirs = [None; 2];
            for _ in 0..passes {
                let t = Instant::now();
                ws.clear();
                let sol = black_box(axis.solve(black_box(data), &mut ws, &settings));
                best[0] = best[0].min(t.elapsed().as_secs_f64() * 1e6);
                ours = Some(sol);
                for (j, w) in axes[k].iter().enumerate() {
                    let t = Instant::now();
                    let r = black_box(w.solve(black_box(&mut f), &mut bu, &mut bl));
                    best[1 + j] = best[1 + j].min(t.elapsed().as_secs_f64() * 1e6);
                    theirs[j] = Some(r);
                }
            }
            for (v, b) in times.iter_mut().zip(best) {
                v.push(b);
            }
            let theirs_best = best[1].min(best[2]);
            o.daqp_faster += usize::from(theirs_best < best[0]);
            o.smallest_lead = o.smallest_lead.min(theirs_best / best[0]);
            o.qps += 1;
            let Some(ours) = ours else {
                continue;
            };
            // Both of DAQP's ways against ours.
            for (flag, x) in theirs.into_iter().flatten() {
                let ours_solved = ours.status == SolveStatus::Solved;
                let theirs_solved = flag > 0;
                let theirs_infeasible = flag == DAQP_EXIT_INFEASIBLE;
                if ours_solved != theirs_solved
                    || (ours.status == SolveStatus::Infeasible) != theirs_infeasible
                {
                    o.verdicts_differ += 1;
                } else if ours_solved {
                    let d = ours
                        .x
                        .iter()
                        .zip(&x)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    o.worst_x_diff = o.worst_x_diff.max(d);
                }
            }
        }
    });
    let summary = |v: &[f64]| {
        let v = sorted(v.iter().copied());
        (pct(&v, 0.5), v.last().copied().unwrap_or(f64::NAN))
    };
    o.ours = summary(&times[0]);
    o.daqp = summary(&times[1]);
    o.daqp_unconstrained = summary(&times[2]);
    eprintln!("  daqp: {o:?}");
    o
}
