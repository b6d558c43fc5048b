/* (a') syncgen's straight-line kernel alone (sg__law, static in sg.c), with the same state copy
 * as the CasADi and dense wrappers and without sg_step's finite checks: isolates what the emitter
 * produces from what the API wrapper adds. sg.c is included with its public names renamed so that
 * it links next to the real sg.c. */
#define sg_init bench_sglaw_unused_init
#define sg_step bench_sglaw_unused_step
#define sg_set_tracking_enabled bench_sglaw_unused_set_tracking_enabled
#include "sg.c"
#include "bench_common.h"

static sg_state st;
static volatile breal chk_sink;   /* keeps the kernel's chk output computed */

BENCH_STATE_ACCESS(sglaw, st.x, st.started, st.enabled)

int bench_sglaw_step(const breal *q, const breal *dq, const breal *ref, const breal *dref, breal *tau)
{
    breal xn[BNX];
    breal chk[1];
    int i;
    sg__law(st.x, st.started, st.enabled, q, dq, ref, dref, tau, xn, chk);
    chk_sink = chk[0];
    for (i = 0; i < BNX; i++) {
        st.x[i] = xn[i];
        st.started[i] = (breal)1;
    }
    return 0;
}
