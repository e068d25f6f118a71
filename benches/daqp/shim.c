/* The latency harness's handle on DAQP (built from the PyPI sdist daqp==0.11.0, csrc/, which
 * `DAQP_SRC` names; see benches/build.rs): one workspace per axis, set up once with the
 * constant Hessian and rows, then per QP the linear term and bounds updated in place and
 * solved from an empty working set, as an MPC user of DAQP runs it. */
#include <stdlib.h>
#include <string.h>
#include "api.h"

typedef struct {
    DAQPProblem qp;
    DAQPWorkspace work;
    DAQPResult res;
    int mask;
    double *f_own, *bu_own, *bl_own; /* set-up's arrays, restored after each solve */
} RocmpcDaqp;

/* `a` holds the m - ms general rows, row-major; the first ms rows are simple bounds on x.
 * `unconstrained` asks DAQP to test the unconstrained optimum first on every update. */
void *rocmpc_daqp_new(int n, int m, int ms, const double *h, const double *a,
                      int unconstrained) {
    RocmpcDaqp *d = calloc(1, sizeof(RocmpcDaqp));
    if (d == NULL) return NULL;
    d->qp.n = n;
    d->qp.m = m;
    d->qp.ms = ms;
    d->qp.H = malloc(sizeof(double) * n * n);
    d->qp.f = calloc(n, sizeof(double));
    d->qp.A = malloc(sizeof(double) * (m - ms) * n);
    d->qp.bupper = malloc(sizeof(double) * m);
    d->qp.blower = malloc(sizeof(double) * m);
    d->qp.sense = calloc(m, sizeof(int));
    memcpy(d->qp.H, h, sizeof(double) * n * n);
    memcpy(d->qp.A, a, sizeof(double) * (m - ms) * n);
    for (int i = 0; i < m; i++) {
        d->qp.bupper[i] = DAQP_INF;
        d->qp.blower[i] = -DAQP_INF;
    }
    d->f_own = d->qp.f;
    d->bu_own = d->qp.bupper;
    d->bl_own = d->qp.blower;
    d->res.x = malloc(sizeof(double) * n);
    d->res.lam = malloc(sizeof(double) * m);
    if (setup_daqp(&d->qp, &d->work, NULL) < 0) return NULL;
    d->mask = DAQP_UPDATE_v | DAQP_UPDATE_d | (unconstrained ? DAQP_UPDATE_unconstrained : 0);
    return d;
}

/* One QP: DAQP's exit flag, and the solution in x (n values). The problem points at the
 * caller's arrays for the call only (DAQP reads them in the update and in its check of the
 * solution), so no copy is timed against DAQP; on every path out it points back at its own. */
int rocmpc_daqp_solve(void *handle, double *f, double *bu, double *bl, double *x) {
    RocmpcDaqp *d = handle;
    d->qp.f = f;
    d->qp.bupper = bu;
    d->qp.blower = bl;
    daqp_deactivate_constraints(&d->work);
    int flag = daqp_update_ldp(d->mask, &d->work, &d->qp);
    if (flag >= 0) {
        daqp_solve(&d->res, &d->work);
        memcpy(x, d->res.x, sizeof(double) * d->qp.n);
        flag = d->res.exitflag;
    }
    d->qp.f = d->f_own;
    d->qp.bupper = d->bu_own;
    d->qp.blower = d->bl_own;
    return flag;
}
