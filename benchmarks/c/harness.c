/* Timing, checking and instruction-counting harness of the step benchmark.
 *
 *   harness check            < cases    prints every implementation's tau and next state
 *   harness time REPS MS     [IMPL...]  per repetition and implementation: ns per step
 *   harness count IMPL K                K steps of one implementation (run under callgrind with
 *                                        --toggle-collect=bench_IMPL_step)
 *
 * All implementations are called through the same function-pointer loop on the same inputs; the
 * repetitions interleave them (rotating order) so that drifts of a noisy machine hit all alike.
 * Times are thread CPU time (BENCH_CLOCK below).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_common.h"

typedef void (*set_fn)(const breal *, const breal *, const breal *);
typedef void (*get_fn)(breal *);
typedef int (*step_fn)(const breal *, const breal *, const breal *, const breal *, breal *);

struct impl {
    const char *name;
    set_fn set;
    get_fn get;
    step_fn step;
};

static const struct impl impls[] = {
    {"sg", bench_sg_set, bench_sg_get, bench_sg_step},
    {"sglaw", bench_sglaw_set, bench_sglaw_get, bench_sglaw_step},
    {"cas", bench_cas_set, bench_cas_get, bench_cas_step},
    {"casd", bench_casd_set, bench_casd_get, bench_casd_step},
    {"dense", bench_dense_set, bench_dense_get, bench_dense_step},
};
#define N_IMPLS ((int)(sizeof impls / sizeof impls[0]))

#define RING 8   /* input sets cycled through while timing */
static breal ring_q[RING][BN], ring_dq[RING][BN], ring_ref[RING][BN], ring_dref[RING][BN];
static volatile double sink;

static const struct impl *find(const char *name)
{
    int i;
    for (i = 0; i < N_IMPLS; i++) {
        if (strcmp(impls[i].name, name) == 0) {
            return &impls[i];
        }
    }
    fprintf(stderr, "unknown implementation %s\n", name);
    exit(2);
}

static unsigned long long lcg_state = 0x2545F4914F6CDD1DULL;
static double uniform(void)   /* in [-1, 1) */
{
    lcg_state = lcg_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(lcg_state >> 11) / 4503599627370496.0 - 1.0;
}

static void make_inputs(void)
{
    int r, i;
    for (r = 0; r < RING; r++) {
        for (i = 0; i < BN; i++) {
            ring_ref[r][i] = (breal)(1.0 + 0.5 * i);
            ring_q[r][i] = (breal)(ring_ref[r][i] + 1e-3 * uniform());
            ring_dref[r][i] = (breal)0;
            ring_dq[r][i] = (breal)(0.05 * uniform());
        }
    }
}

static void reset(const struct impl *m)
{
    breal x[BNX], started[BNX], en[BN];
    int i;
    for (i = 0; i < BNX; i++) {
        x[i] = (breal)0;
        started[i] = (breal)1;
    }
    for (i = 0; i < BN; i++) {
        en[i] = (breal)1;
    }
    m->set(x, started, en);
}

/* Thread CPU time: the time this thread actually ran, so that being preempted by other processes on a
 * busy machine does not count (cache pollution and a shared core still do). -DBENCH_CLOCK=CLOCK_MONOTONIC
 * for wall time. */
#ifndef BENCH_CLOCK
#define BENCH_CLOCK CLOCK_THREAD_CPUTIME_ID
#endif

static double now(void)
{
    struct timespec ts;
    clock_gettime(BENCH_CLOCK, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double run(const struct impl *m, long iters)
{
    breal tau[BN];
    double acc = 0.0, t0, t1;
    long k;
    const step_fn step = m->step;
    t0 = now();
    for (k = 0; k < iters; k++) {
        const int r = (int)(k & (RING - 1));
        step(ring_q[r], ring_dq[r], ring_ref[r], ring_dref[r], tau);
        acc += (double)tau[0];
    }
    t1 = now();
    sink = acc;
    return t1 - t0;
}

static int read_reals(breal *v, int count)
{
    int i;
    for (i = 0; i < count; i++) {
        double d;
        if (scanf("%lf", &d) != 1) {
            return 0;
        }
        v[i] = (breal)d;
    }
    return 1;
}

static int check(void)
{
    int cases, steps, c, s, m, i;
    if (scanf("%d %d", &cases, &steps) != 2) {
        return 2;
    }
    for (c = 0; c < cases; c++) {
        breal x[BNX], started[BNX], en[BN], q[BN], dq[BN], ref[BN], dref[BN];
        if (!read_reals(x, BNX) || !read_reals(started, BNX) || !read_reals(en, BN)) {
            return 2;
        }
        for (m = 0; m < N_IMPLS; m++) {
            impls[m].set(x, started, en);
        }
        for (s = 0; s < steps; s++) {
            if (!read_reals(q, BN) || !read_reals(dq, BN) || !read_reals(ref, BN) || !read_reals(dref, BN)) {
                return 2;
            }
            for (m = 0; m < N_IMPLS; m++) {
                breal tau[BN], xn[BNX];
                int status = impls[m].step(q, dq, ref, dref, tau);
                impls[m].get(xn);
                printf("%s %d %d %d", impls[m].name, c, s, status);
                for (i = 0; i < BN; i++) printf(" %.17g", (double)tau[i]);
                for (i = 0; i < BNX; i++) printf(" %.17g", (double)xn[i]);
                printf("\n");
            }
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    make_inputs();
    if (argc >= 2 && strcmp(argv[1], "check") == 0) {
        return check();
    }
    if (argc >= 4 && strcmp(argv[1], "time") == 0) {
        const int reps = atoi(argv[2]);
        const double target = atof(argv[3]) * 1e-3;
        const struct impl *sel[N_IMPLS];
        long iters[N_IMPLS];
        int count = 0, m, r;
        if (argc > 4) {
            for (m = 4; m < argc && count < N_IMPLS; m++) sel[count++] = find(argv[m]);
        } else {
            for (m = 0; m < N_IMPLS; m++) sel[count++] = &impls[m];
        }
        for (m = 0; m < count; m++) {   /* calibrate: iterations for about `target` seconds */
            long it = 16;
            double t;
            reset(sel[m]);
            run(sel[m], it);   /* warm caches and branch predictors */
            while ((t = run(sel[m], it)) < 0.25 * target) it *= 2;
            iters[m] = (long)(it * target / t) + 1;
        }
        for (r = 0; r < reps; r++) {
            for (m = 0; m < count; m++) {
                const int j = (m + r) % count;
                double t;
                reset(sel[j]);
                run(sel[j], iters[j] / 16 + 1);   /* re-warm after the other implementations ran */
                t = run(sel[j], iters[j]);
                printf("%s %d %.4f\n", sel[j]->name, r, 1e9 * t / (double)iters[j]);
            }
        }
        return 0;
    }
    if (argc == 4 && strcmp(argv[1], "count") == 0) {
        const struct impl *m = find(argv[2]);
        reset(m);
        run(m, atol(argv[3]));
        return 0;
    }
    fprintf(stderr, "usage: %s check | time REPS MS [IMPL...] | count IMPL K\n", argv[0]);
    return 2;
}
