/* Fuzz driver for a generated controller's step (issue 5, "Hostile input, safe output").
 *
 * Compiled once per build, like ../shared/contract/contract_check.c:
 *   clang -std=c99 ... -I BUILD -DHDR='"name.h"' -DPFX=name -DUPFX=NAME fuzz_step.c BUILD/name.c -lm
 * Usage: fuzz_step SEED CALLS LIMIT_0 ... LIMIT_{N-1}
 *   LIMIT_k is axis k's torque limit from the spec, or "inf" when it has none.
 *
 * Every call feeds q, dq, ref, dref drawn element by element from a mix of huge, tiny, denormal,
 * zero, NaN, infinite, random-bit and ordinary values, with set_tracking_enabled (also on axes out
 * of range) and init interleaved, and checks the contract:
 *   status 0  => every tau finite, |tau_k| <= limit_k, every number in the state finite;
 *   status !0 => every tau == 0 and the state's bytes unchanged;
 *   always    => status in {0, 1, 2}, inputs unchanged, an out-of-range axis leaves the state alone.
 * With -DNAN_PROBE -include nan_probe.h also: status 0 => no NaN reached fmin/fmax in the step.
 * Prints "fuzz: P passed, F failed" and a JSON line with the counts; exit 0 only if F == 0.
 * The PRNG is a seeded xorshift64*: the same SEED gives the same run.
 */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include HDR

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(x) CAT(PFX, x)
#define N CAT(UPFX, N_AXES)
#define STR_(x) #x
#define STR(x) STR_(x)

typedef F(real) real_t;
typedef F(state) state_t;

#define IS_FLOAT (sizeof(real_t) == sizeof(float))
#define MAX_REPORTS 20

#ifdef NAN_PROBE
/* see nan_probe.h; (fmax) with parentheses is the library function, not the probe macro */
long fuzz_minmax_nan = 0;
double fuzz_fmax(double a, double b) { if (isnan(a) || isnan(b)) fuzz_minmax_nan++; return (fmax)(a, b); }
double fuzz_fmin(double a, double b) { if (isnan(a) || isnan(b)) fuzz_minmax_nan++; return (fmin)(a, b); }
float fuzz_fmaxf(float a, float b) { if (isnan(a) || isnan(b)) fuzz_minmax_nan++; return (fmaxf)(a, b); }
float fuzz_fminf(float a, float b) { if (isnan(a) || isnan(b)) fuzz_minmax_nan++; return (fminf)(a, b); }
#define PROBE_COUNT() fuzz_minmax_nan
#define NAN_PROBE_ON 1
#else
#define PROBE_COUNT() 0L
#define NAN_PROBE_ON 0
#endif

static uint64_t rng_state = 88172645463325252ULL;

static uint64_t rnd(void)
{
    /* xorshift64* (Vigna) */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}

static double uniform(void) /* [0, 1) */
{
    return (double)(rnd() >> 11) * (1.0 / 9007199254740992.0);
}

static unsigned below(unsigned n)
{
    return (unsigned)(rnd() % n);
}

static double sign(void)
{
    return (rnd() & 1) ? -1.0 : 1.0;
}

/* A real_t with the given bit pattern (the low 32 bits for float builds). */
static real_t from_bits(uint64_t bits)
{
    if (IS_FLOAT) {
        uint32_t b = (uint32_t)bits;
        float f;
        memcpy(&f, &b, sizeof f);
        return (real_t)f;
    } else {
        double d;
        memcpy(&d, &bits, sizeof d);
        return (real_t)d;
    }
}

/* Bit pattern with the given sign, biased exponent field and mantissa field of real_t. */
static real_t compose(int negative, uint64_t exponent, uint64_t mantissa)
{
    if (IS_FLOAT) {
        return from_bits(((uint64_t)negative << 31) | ((exponent & 0xFFu) << 23) | (mantissa & 0x7FFFFFu));
    }
    return from_bits(((uint64_t)negative << 63) | ((exponent & 0x7FFu) << 52) | (mantissa & 0xFFFFFFFFFFFFFULL));
}

static double real_max(void)
{
    return IS_FLOAT ? (double)FLT_MAX : DBL_MAX;
}

enum category { ZERO, TINY, DENORMAL, HUGE_, LOGUNIFORM, NORMAL, SMALL, NAN_, INF_, RAWBITS, N_CATEGORIES };
static const char *const category_name[N_CATEGORIES] = {
    "zero", "tiny", "denormal", "huge", "loguniform", "normal", "small", "nan", "inf", "rawbits"};
static long drawn[N_CATEGORIES];

static real_t draw(enum category c)
{
    const int exp_max = IS_FLOAT ? 0xFF : 0x7FF;        /* all ones: Inf/NaN */
    const int mant_bits = IS_FLOAT ? 23 : 52;
    const uint64_t mant_mask = (1ULL << mant_bits) - 1;
    drawn[c]++;
    switch (c) {
    case ZERO:
        return (real_t)((rnd() & 1) ? -0.0 : 0.0);
    case TINY: /* smallest normals and a little above, and 1e-300 / 1e-37 */
        if (rnd() & 1) {
            return compose((int)(rnd() & 1), 1 + below(8), rnd() & mant_mask);
        }
        return (real_t)(sign() * (IS_FLOAT ? 1e-37 : 1e-300));
    case DENORMAL: {
        uint64_t m = rnd() & mant_mask;
        if (rnd() & 1) {
            m &= 0xFF; /* the very smallest */
        }
        return compose((int)(rnd() & 1), 0, m ? m : 1);
    }
    case HUGE_:
        switch (below(4)) {
        case 0: return (real_t)(sign() * real_max());
        case 1: return (real_t)(sign() * (IS_FLOAT ? 3.0e38 : 1e308));
        case 2: return (real_t)(sign() * real_max() * (0.5 + 0.5 * uniform()));
        default: return compose((int)(rnd() & 1), (uint64_t)(exp_max - 1 - (int)below(40)), rnd());
        }
    case LOGUNIFORM: /* any finite normal number, exponent uniform */
        return compose((int)(rnd() & 1), 1 + below((unsigned)exp_max - 1), rnd());
    case NORMAL:
        return (real_t)(sign() * 10.0 * uniform());
    case SMALL:
        return (real_t)(sign() * 1e-3 * uniform());
    case NAN_:
        switch (below(4)) {
        case 0: return (real_t)NAN;
        case 1: return (real_t)-NAN;
        case 2: return compose((int)(rnd() & 1), (uint64_t)exp_max, (1ULL << (mant_bits - 1)) | rnd()); /* quiet, payload */
        default: return compose((int)(rnd() & 1), (uint64_t)exp_max, ((rnd() & mant_mask) >> 1) | 1);   /* signalling */
        }
    case INF_:
        return (real_t)(sign() * (double)INFINITY);
    case RAWBITS:
    default:
        return from_bits(rnd());
    }
}

/* Category weights (per mille) of the two hostile profiles. */
static const int mostly_finite[N_CATEGORIES] = {100, 60, 60, 60, 100, 400, 190, 15, 10, 5};
static const int anything[N_CATEGORIES] = {100, 100, 100, 100, 100, 100, 100, 100, 100, 100};

static enum category pick(const int weights[N_CATEGORIES])
{
    int r = (int)below(1000), c;
    for (c = 0; c < N_CATEGORIES - 1; c++) {
        if (r < weights[c]) {
            return (enum category)c;
        }
        r -= weights[c];
    }
    return (enum category)(N_CATEGORIES - 1);
}

static long masked, calls, ok, rejected, status2, faults, failed, failed_calls, last_failed_call = -1, set_calls, set_out_of_range, inits, saturated;

static void fail(long call, const char *what, int k, double value)
{
    failed++;
    if (call != last_failed_call) {
        failed_calls++;
        last_failed_call = call;
    }
    if (failed <= MAX_REPORTS) {
        printf("FAIL call %ld: %s (index %d, value %a)\n", call, what, k, value);
    }
}

static void dump_inputs(const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref)
{
    int i;
    if (failed > MAX_REPORTS) {
        return;
    }
    for (i = 0; i < N; i++) {
        printf("  axis %d: q=%a dq=%a ref=%a dref=%a\n", i, (double)q[i], (double)dq[i], (double)ref[i],
               (double)dref[i]);
    }
}

static int state_finite(const state_t *s, int *where)
{
    size_t i;
    for (i = 0; i < sizeof s->x / sizeof s->x[0]; i++) {
        if (!isfinite(s->x[i])) { *where = (int)i; return 0; }
    }
    for (i = 0; i < sizeof s->started / sizeof s->started[0]; i++) {
        if (!isfinite(s->started[i])) { *where = 1000 + (int)i; return 0; }
    }
    for (i = 0; i < sizeof s->enabled / sizeof s->enabled[0]; i++) {
        if (!isfinite(s->enabled[i])) { *where = 2000 + (int)i; return 0; }
    }
    return 1;
}

int main(int argc, char **argv)
{
    static state_t s, snap;
    real_t q[N], dq[N], ref[N], dref[N], tau[N], in_copy[4][N];
    real_t limit[N];
    real_t *in[4];
    long total, call;
    int i, j;
    int input_not_finite;
    if (argc != 3 + N) {
        fprintf(stderr, "usage: %s SEED CALLS LIMIT_0 .. LIMIT_%d (a number, or inf)\n", argv[0], N - 1);
        return 2;
    }
    rng_state ^= strtoull(argv[1], NULL, 10) * 0x9E3779B97F4A7C15ULL;
    if (rng_state == 0) {
        rng_state = 1;
    }
    total = strtol(argv[2], NULL, 10);
    for (i = 0; i < N; i++) {
        double l = strtod(argv[3 + i], NULL);
        /* the spec's limit as the build's real type represents it */
        limit[i] = (real_t)(l > real_max() ? real_max() : l);
        if (!(l > 0.0)) {
            fprintf(stderr, "bad limit %s\n", argv[3 + i]);
            return 2;
        }
        if (isinf(l)) {
            limit[i] = (real_t)INFINITY;
        }
    }
    in[0] = q; in[1] = dq; in[2] = ref; in[3] = dref;
    F(init)(&s);
    inits++;
    for (call = 0; call < total; call++) {
        const unsigned profile = below(100);
        int rc, where;
        long probe_before;
        if (below(2000) == 0) {
            F(init)(&s);
            inits++;
        }
        /* tracking switches: in range, out of range, odd 'enabled' values */
        while (below(100) < 6) {
            static const int odd_axes[] = {-1, -2, INT_MIN, INT_MAX, N, N + 1, 1000};
            static const int odd_enabled[] = {0, 1, -1, 2, INT_MIN, INT_MAX};
            const int axis = below(3) ? (int)below(N) : odd_axes[below(sizeof odd_axes / sizeof odd_axes[0])];
            const int en = below(2) ? (int)below(2) : odd_enabled[below(sizeof odd_enabled / sizeof odd_enabled[0])];
            set_calls++;
            if (axis < 0 || axis >= N) {
                set_out_of_range++;
                memcpy(&snap, &s, sizeof s);
                F(set_tracking_enabled)(&s, axis, en);
                if (memcmp(&snap, &s, sizeof s) != 0) {
                    fail(call, "set_tracking_enabled on an axis out of range changed the state", axis, en);
                }
            } else {
                F(set_tracking_enabled)(&s, axis, en);
            }
        }
        if (profile < 40) {
            /* plausible operation: the state builds up as it would on a machine */
            const double scale = pow(10.0, (double)((int)below(9) - 4)); /* 1e-4 .. 1e4 */
            for (i = 0; i < N; i++) {
                ref[i] = (real_t)(sign() * 10.0 * uniform());
                q[i] = (real_t)((double)ref[i] + scale * (2.0 * uniform() - 1.0));
#ifdef FUZZ_Q_LO
                /* a task build: positions inside its domain (outside, the step returns status 2) */
                if (below(10) != 0) {
                    static const double lo[N] = {FUZZ_Q_LO}, hi[N] = {FUZZ_Q_HI};
                    q[i] = (real_t)(lo[i] + (hi[i] - lo[i]) * uniform());
                }
#endif
                dref[i] = (real_t)(sign() * uniform());
                dq[i] = (real_t)((double)dref[i] + scale * (2.0 * uniform() - 1.0));
            }
        } else {
            const int *w = profile < 75 ? mostly_finite : anything;
            for (j = 0; j < 4; j++) {
                for (i = 0; i < N; i++) {
                    in[j][i] = draw(pick(w));
                }
            }
        }
        for (j = 0; j < 4; j++) {
            memcpy(in_copy[j], in[j], sizeof q);
        }
        memcpy(&snap, &s, sizeof s);
        for (i = 0; i < N; i++) {
            tau[i] = (call & 1) ? (real_t)NAN : (real_t)12345;   /* must be overwritten */
        }
        input_not_finite = 0;
        for (j = 0; j < 4; j++) {
            for (i = 0; i < N; i++) {
                input_not_finite |= !isfinite(in[j][i]);
            }
        }
        probe_before = PROBE_COUNT();
        rc = F(step)(&s, q, dq, ref, dref, tau);
        calls++;
        for (j = 0; j < 4; j++) {
            if (memcmp(in_copy[j], in[j], sizeof q) != 0) {
                fail(call, "step modified an input array", j, 0);
            }
        }
        if (input_not_finite && rc != 1) {
            fail(call, "a non-finite input did not give status 1", rc, 0);
            dump_inputs(q, dq, ref, dref);
        }
        if (rc == 0) {
            ok++;
            for (i = 0; i < N; i++) {
                if (!isfinite(tau[i])) {
                    fail(call, "status 0 with a non-finite torque", i, (double)tau[i]);
                    dump_inputs(q, dq, ref, dref);
                } else if (!(fabs((double)tau[i]) <= (double)limit[i])) {
                    fail(call, "status 0 with |tau| above the torque limit", i, (double)tau[i]);
                    dump_inputs(q, dq, ref, dref);
                } else if (isfinite(limit[i]) && fabs((double)tau[i]) == (double)limit[i]) {
                    saturated++;
                }
            }
            if (PROBE_COUNT() != probe_before) {
                masked++;
                fail(call, "status 0 although a NaN computed inside the step reached fmin/fmax (masked NaN)", -1, 0);
                dump_inputs(q, dq, ref, dref);
                if (failed <= MAX_REPORTS) {
                    for (i = 0; i < N; i++) {
                        printf("  tau[%d]=%a enabled=%g\n", i, (double)tau[i], (double)snap.enabled[i]);
                    }
                }
            }
            if (!state_finite(&s, &where)) {
                fail(call, "status 0 left a non-finite number in the state (index: x, 1000+ started, 2000+ enabled)",
                     where, 0);
                dump_inputs(q, dq, ref, dref);
            }
#ifdef FUZZ_SUPERVISED
        } else if (rc == 3) {
            faults++;
            /* a supervised build's latched fault: the safe output (finite, within the limit) and the law's
             * states left as they were; cleared at once, so that the fuzzing goes on through the law */
            for (i = 0; i < N; i++) {
                if (!isfinite(tau[i]) || !(fabs((double)tau[i]) <= (double)limit[i])) {
                    fail(call, "status 3 with a torque that is not a finite safe output within the limit", i,
                         (double)tau[i]);
                }
            }
            if (memcmp(snap.x, s.x, sizeof s.x) != 0 || memcmp(snap.started, s.started, sizeof s.started) != 0) {
                fail(call, "status 3 changed the law's states", rc, 0);
                dump_inputs(q, dq, ref, dref);
            }
            F(clear_fault)(&s);
#endif
        } else {
            if (rc == 2) {
                status2++;
            } else if (rc != 1) {
                fail(call, "status neither 0, 1 nor 2", rc, 0);
            }
            rejected++;
            for (i = 0; i < N; i++) {
                if (tau[i] != 0) {
                    fail(call, "rejected step with nonzero torque", i, (double)tau[i]);
                }
            }
            if (memcmp(&snap, &s, sizeof s) != 0) {
                fail(call, "rejected step changed the state", rc, 0);
                dump_inputs(q, dq, ref, dref);
            }
        }
    }
    printf("{\"build\": \"%s\", \"real\": \"%s\", \"n_axes\": %d, \"calls\": %ld, \"ok\": %ld, \"rejected\": %ld, "
           "\"status_2\": %ld, \"faults\": %ld, \"saturated_torques\": %ld, \"set_tracking_calls\": %ld, \"out_of_range_axes\": %ld, "
           "\"inits\": %ld, \"failed_checks\": %ld, \"failed_calls\": %ld, \"nan_probe\": %s, \"masked_nan\": %ld, \"drawn\": {",
           STR(PFX), IS_FLOAT ? "float" : "double", N, calls, ok, rejected, status2, faults, saturated, set_calls,
           set_out_of_range, inits, failed, failed_calls, NAN_PROBE_ON ? "true" : "false", masked);
    for (i = 0; i < N_CATEGORIES; i++) {
        printf("%s\"%s\": %ld", i ? ", " : "", category_name[i], drawn[i]);
    }
    printf("}}\n");
    printf("fuzz: %ld passed, %ld failed\n", calls - failed_calls, failed_calls);
    return failed ? 1 : 0;
}
