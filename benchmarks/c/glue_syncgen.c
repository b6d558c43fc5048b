/* (a) syncgen's generated controller, called through its public API sg_step. */
#include "bench_common.h"
#include "sg.h"

static sg_state st;

void bench_sg_set(const breal *x, const breal *started, const breal *en)
{
    int i;
    sg_init(&st);
    for (i = 0; i < BNX; i++) {
        st.x[i] = x[i];
        st.started[i] = started[i];
    }
    for (i = 0; i < BN; i++) {
        st.enabled[i] = en[i];
    }
}

void bench_sg_get(breal *x)
{
    int i;
    for (i = 0; i < BNX; i++) {
        x[i] = st.x[i];
    }
}

int bench_sg_step(const breal *q, const breal *dq, const breal *ref, const breal *dref, breal *tau)
{
    return sg_step(&st, q, dq, ref, dref, tau);
}
