/* Shared declarations of the step benchmark (benchmarks/run.py compiles these per configuration).
 * -DBENCH_REAL=double|float, -DBN=<axes>, -DBNX=<observer states>.
 *
 * Every implementation keeps its own controller state (observer states x, started flags, enabled
 * flags) and exposes the same three functions, so that the timing loop treats them alike:
 *   bench_<impl>_set   set the state (x, started, en)
 *   bench_<impl>_get   read the observer states x
 *   bench_<impl>_step  one complete control step: torque out, state advanced
 */
#ifndef BENCH_COMMON_H
#define BENCH_COMMON_H

#ifndef BENCH_REAL
#define BENCH_REAL double
#endif
typedef BENCH_REAL breal;

#define BENCH_DECLARE(X)                                                                         \
    void bench_##X##_set(const breal *x, const breal *started, const breal *en);                \
    void bench_##X##_get(breal *x);                                                              \
    int bench_##X##_step(const breal *q, const breal *dq, const breal *ref, const breal *dref,  \
                         breal *tau);

BENCH_DECLARE(sg)      /* (a) syncgen: the generated sg_step (finite checks included) */
BENCH_DECLARE(sglaw)   /* (a') syncgen: its straight-line kernel sg__law only, plus the state copy */
BENCH_DECLARE(cas)     /* (b) CasADi CodeGenerator: step(arg, res, iw, w, mem), plus the state copy */
BENCH_DECLARE(casd)    /* (b0) the same of the law built with dense matrix products: dstep(...) */
BENCH_DECLARE(dense)   /* (c) hand-written dense loops, plus the state update */

/* bench_<X>_set and bench_<X>_get over an implementation's state: the observer states XS, the
 * started flags STARTED (BNX each) and the enabled flags EN (BN). X may itself be a macro. */
#define BENCH_STATE_ACCESS(X, XS, STARTED, EN) BENCH_STATE_ACCESS_(X, XS, STARTED, EN)
#define BENCH_STATE_ACCESS_(X, XS, STARTED, EN)                                                  \
    void bench_##X##_set(const breal *x0, const breal *started0, const breal *en0)              \
    {                                                                                            \
        int i_;                                                                                  \
        for (i_ = 0; i_ < BNX; i_++) {                                                           \
            (XS)[i_] = x0[i_];                                                                   \
            (STARTED)[i_] = started0[i_];                                                        \
        }                                                                                        \
        for (i_ = 0; i_ < BN; i_++) {                                                            \
            (EN)[i_] = en0[i_];                                                                  \
        }                                                                                        \
    }                                                                                            \
    void bench_##X##_get(breal *x0)                                                              \
    {                                                                                            \
        int i_;                                                                                  \
        for (i_ = 0; i_ < BNX; i_++) {                                                           \
            x0[i_] = (XS)[i_];                                                                   \
        }                                                                                        \
    }

#endif
