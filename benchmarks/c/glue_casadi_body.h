/* The body of the two CasADi wrappers, (b) glue_casadi.c and (b0) glue_casadi_dense.c: CasADi's
 * CodeGenerator output of one step function CAS_FN, called through its generated API
 *     int CAS_FN(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)
 * with the work arrays sized by its CAS_FN_SZ_* macros, as benchmark implementation CAS_IMPL.
 * The including file defines CAS_FN and CAS_IMPL and includes the generated header first. */
#include "bench_common.h"

#define CAS_CAT2(a, b) a##b
#define CAS_CAT(a, b) CAS_CAT2(a, b)
#define CAS_SZ(what) CAS_CAT(CAS_FN, _SZ_##what)
#define POS(n) ((n) > 0 ? (n) : 1)

static breal x[BNX], started[BNX], en[BN], xn[BNX];
static const casadi_real *arg[POS(CAS_SZ(ARG))];
static casadi_real *res[POS(CAS_SZ(RES))];
static casadi_int iw[POS(CAS_SZ(IW))];
static casadi_real w[POS(CAS_SZ(W))];

BENCH_STATE_ACCESS(CAS_IMPL, x, started, en)

int CAS_CAT(CAS_CAT(bench_, CAS_IMPL), _step)(const breal *q, const breal *dq, const breal *ref, const breal *dref,
                                               breal *tau)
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
    status = CAS_FN(arg, res, iw, w, 0);
    for (i = 0; i < BNX; i++) {
        x[i] = xn[i];
        started[i] = (breal)1;
    }
    return status;
}
