/* (a) syncgen's generated controller, called through its public API sg_step. */
#include "bench_common.h"
#include "sg.h"

static sg_state st;

BENCH_STATE_ACCESS(sg, st.x, st.started, st.enabled)

int bench_sg_step(const breal *q, const breal *dq, const breal *ref, const breal *dref, breal *tau)
{
    return sg_step(&st, q, dq, ref, dref, tau);
}
