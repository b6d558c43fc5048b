/* (b0) CasADi's CodeGenerator output of the same law with its matrix products built dense
 *      (syncgen.structure.dense(): CasADi without syncgen's structure), the function dstep,
 *      called through its generated API
 *     int dstep(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)
 * with the work arrays sized by the generated dstep_SZ_* macros. */
#include "bench_common.h"
#include "casd_step.h"

#define POS(n) ((n) > 0 ? (n) : 1)

static breal x[BNX], started[BNX], en[BN], xn[BNX];
static const casadi_real *arg[POS(dstep_SZ_ARG)];
static casadi_real *res[POS(dstep_SZ_RES)];
static casadi_int iw[POS(dstep_SZ_IW)];
static casadi_real w[POS(dstep_SZ_W)];

void bench_casd_set(const breal *x0, const breal *started0, const breal *en0)
{
    int i;
    for (i = 0; i < BNX; i++) {
        x[i] = x0[i];
        started[i] = started0[i];
    }
    for (i = 0; i < BN; i++) {
        en[i] = en0[i];
    }
}

void bench_casd_get(breal *x0)
{
    int i;
    for (i = 0; i < BNX; i++) {
        x0[i] = x[i];
    }
}

int bench_casd_step(const breal *q, const breal *dq, const breal *ref, const breal *dref, breal *tau)
{
    int i, status;
    arg[0] = x;
    arg[1] = started;
    arg[2] = en;
    arg[3] = q;
    arg[4] = dq;
    arg[5] = ref;
    arg[6] = dref;
    res[0] = tau;
    res[1] = xn;
    status = dstep(arg, res, iw, w, 0);
    for (i = 0; i < BNX; i++) {
        x[i] = xn[i];
        started[i] = (breal)1;
    }
    return status;
}
