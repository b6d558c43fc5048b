/* Independent black-box client of a syncgen-generated controller with a `sensors` section: it feeds
 * the controller raw encoder counter values (<name>_step_counts) from an encoder model of its own.
 *
 * It uses only the generated C API (<name>.h: init, step_counts, set_position, the state's
 * `position` field) and drives the controller on a plant of its own, not syncgen's <name>_sim.c:
 * n rigid axes whose true inertia differs from the nominal one (x1.25 / 0.8 / 1.1 / 0.9), viscous
 * friction, smooth Coulomb friction (tanh, width 5e-3 rad/s), a constant load torque, integrated with
 * 10 substeps of semi-implicit (symplectic) Euler per control sample with the torque held.
 * Its encoder: count = floor(q x counts_per_unit) of the true position (the encoder's edges), and a
 * hardware counter holding (initial value + direction x count) mod 2^bits in a uint32_t: the 16-bit
 * counter wraps several times during the move; its initial value is not zero; the direction is the
 * spec's (-1: the counter counts down as the axis moves forward). Homing: before the first step,
 * set_position(axis, centre of the current count's cell), so that the controller's measured position
 * is within half a count of the true one.
 * The reference: a smooth move (10 s^3 - 15 s^4 + 6 s^5, with its derivative as dref) by move[i] from
 * the start position over move_time s, then held.
 *
 * Two controllers are linked in: the spec's, with 16-bit counters (HDR, PFX, UPFX), and its twin with
 * 32-bit counters (HDR32, PFX32, UPFX32: the same spec but for counter_bits and the name). The loop is
 * run with each, the first reading a 16-bit counter, the second a 32-bit counter that starts just
 * before its own wrap: the trajectories (torques, position estimates, true positions) must be
 * bit-identical, since both see the same counts moved.
 *
 * Build (strict C99):
 *   cc -std=c99 -Wall -Wextra -Wpedantic -Werror -I B16 -I B32 -DHDR='"n16.h"' -DPFX=n16 -DUPFX=N16 \
 *      -DHDR32='"n32.h"' -DPFX32=n32 -DUPFX32=N32 counts_client.c B16/n16.c B32/n32.c -lm
 * Run:
 *   ./counts_client inertia=a0,.. limit=l0,.. cpu=c0,.. dir=d0,.. move=m0,.. [bits=16] [duration=2.5]
 *                   [move_time=0.8] [window=0.5] [sse_counts=2] [pos_counts=1]
 *   inertia, limit: the spec's nominal inertias and torque limits; cpu, dir: its sensors'
 *   counts_per_unit and direction per axis; bits: the 16-bit controller's counter_bits.
 * Promises checked (exit 0 only if all hold, 1 if one fails, 2 on a usage error):
 *   max |q - ref| over the last `window` s <= sse_counts counts on every axis (true position);
 *   |tau| <= torque_limit at every sample on every axis;
 *   |position estimate - true position| <= pos_counts counts on every axis at the last sample;
 *   the 16-bit and 32-bit runs bit-identical, and each counter wrapped on every axis;
 *   a non-finite ref or dref (NaN, +inf, -inf, on each axis; and all at once) mid-move: status
 *   NOT_FINITE (1), zero torque, a byte-identical state (the counter value not taken either);
 *   set_position with an axis out of range or a non-finite position: a byte-identical state.
 * Prints one JSON line with the measured figures.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include HDR
#include HDR32

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(x) CAT(PFX, x)
#define U(x) CAT(UPFX, x)
#define G(x) CAT(PFX32, x)
#define V(x) CAT(UPFX32, x)
#define N U(N_AXES)
#define TS ((double)U(SAMPLE_TIME))

typedef F(real) real_t;
typedef F(state) state16_t;
typedef G(state) state32_t;

/* the twin is the same controller but for its counters: the same real type, axes, sample time */
typedef char same_real[(sizeof(F(real)) == sizeof(G(real))) ? 1 : -1];
typedef char same_axes[(U(N_AXES) == V(N_AXES)) ? 1 : -1];
/* the counts go in as uint32_t (the state keeps the last ones) */
typedef char counts_are_uint32[(sizeof(((state16_t *)0)->counts[0]) == sizeof(uint32_t)) ? 1 : -1];

/* ------------------------------------------------------------------ configuration */
static double nominal[N], limit[N], cpu[N], dirs[N], move[N];
static int bits16 = 16;
static double duration = 2.5, move_time = 0.8, window = 0.5, sse_counts = 2.0, pos_counts = 1.0;

static const double q_start[4] = {0.30007, -0.20011, 0.10013, 0.05003}; /* rad, inside a count's cell */
static const double scale_pattern[4] = {1.25, 0.8, 1.1, 0.9};
static const double load_pattern[4] = {0.05, -0.03, 0.02, -0.04}; /* N m */
#define VISCOUS 2.0e-3   /* N m s/rad */
#define COULOMB 0.02     /* N m */
#define TANH_W 5.0e-3    /* rad/s */
#define SUBSTEPS 10
/* the 16-bit counters' values at start (not zero; a1's wraps after a few counts) */
static const uint32_t start16_pattern[4] = {0xFFF0u, 0x0010u, 0x7FFFu, 0xFF00u};

static int failures = 0;
static char fail_msg[4096];
static void fail(const char *what) {
    size_t used = strlen(fail_msg);
    failures++;
    if (used + strlen(what) + 4 < sizeof fail_msg) {
        if (used) strcat(fail_msg, "; ");
        strcat(fail_msg, what);
    }
}

static int parse_list(const char *text, double out[N]) {
    int i = 0;
    const char *p = text;
    while (*p && i < N) {
        char *end;
        out[i++] = strtod(p, &end);
        if (end == p) return 0;
        p = end;
        if (*p == ',') p++;
    }
    return i == N && *p == '\0';
}

static int parse_args(int argc, char **argv) {
    int i, got = 0;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *eq = strchr(a, '=');
        size_t klen;
        const char *v;
        if (!eq) return 0;
        klen = (size_t)(eq - a);
        v = eq + 1;
#define KEY(s) (klen == strlen(s) && strncmp(a, s, klen) == 0)
        if (KEY("inertia")) { if (!parse_list(v, nominal)) return 0; got |= 1; }
        else if (KEY("limit")) { if (!parse_list(v, limit)) return 0; got |= 2; }
        else if (KEY("cpu")) { if (!parse_list(v, cpu)) return 0; got |= 4; }
        else if (KEY("dir")) { if (!parse_list(v, dirs)) return 0; got |= 8; }
        else if (KEY("move")) { if (!parse_list(v, move)) return 0; got |= 16; }
        else if (KEY("bits")) bits16 = atoi(v);
        else if (KEY("duration")) duration = atof(v);
        else if (KEY("move_time")) move_time = atof(v);
        else if (KEY("window")) window = atof(v);
        else if (KEY("sse_counts")) sse_counts = atof(v);
        else if (KEY("pos_counts")) pos_counts = atof(v);
        else return 0;
#undef KEY
    }
    for (i = 0; i < N; i++)
        if (!(cpu[i] > 0) || (dirs[i] != 1.0 && dirs[i] != -1.0)) return 0;
    return got == 31 && bits16 >= 2 && bits16 < 32 && move_time > 0 && duration > move_time + window;
}

/* ------------------------------------------------------------------ plant and encoder */
typedef struct {
    double q[N], w[N];
} plant_t;

static double true_inertia(int i) { return nominal[i] * scale_pattern[i % 4]; }

static void plant_init(plant_t *p) {
    int i;
    for (i = 0; i < N; i++) { p->q[i] = q_start[i % 4]; p->w[i] = 0.0; }
}

/* semi-implicit Euler, SUBSTEPS per sample, torque held */
static void plant_advance(plant_t *p, const real_t tau[N]) {
    const double h = TS / SUBSTEPS;
    int i, k;
    for (i = 0; i < N; i++) {
        const double J = true_inertia(i);
        for (k = 0; k < SUBSTEPS; k++) {
            const double w = p->w[i];
            const double fr = VISCOUS * w + COULOMB * tanh(w / TANH_W);
            p->w[i] = w + h * ((double)tau[i] - fr - load_pattern[i % 4]) / J;
            p->q[i] += h * p->w[i];
        }
    }
}

typedef struct {
    int bits;
    uint32_t init[N];    /* the counter's value at count 0 */
    int64_t count0[N];   /* the count at homing */
    uint32_t last[N];
    long wraps[N];
} encoder_t;

static int64_t encoder_count(int i, double q) { return (int64_t)floor(q * cpu[i]); }

/* the hardware counter's value for count c: (init + direction x c) mod 2^bits */
static uint32_t encoder_raw(const encoder_t *e, int i, int64_t c) {
    const uint64_t mask = e->bits >= 32 ? 0xFFFFFFFFu : (((uint64_t)1 << e->bits) - 1u);
    const int64_t signed_c = dirs[i] > 0 ? c : -c;
    return (uint32_t)(((uint64_t)e->init[i] + (uint64_t)signed_c) & mask);
}

static void encoder_read(encoder_t *e, const plant_t *p, uint32_t counts[N]) {
    int i;
    for (i = 0; i < N; i++) {
        const uint32_t raw = encoder_raw(e, i, encoder_count(i, p->q[i]));
        const uint32_t jump = raw > e->last[i] ? raw - e->last[i] : e->last[i] - raw;
        if (jump > ((uint32_t)1 << (e->bits - 1))) e->wraps[i]++;
        e->last[i] = raw;
        counts[i] = raw;
    }
}

static void reference(long k, real_t r[N], real_t dr[N]) {
    const double t = k * TS;
    const double s = t < move_time ? t / move_time : 1.0;
    const double shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    const double slope = t < move_time ? 30.0 * s * s * (1.0 - s) * (1.0 - s) / move_time : 0.0;
    int i;
    for (i = 0; i < N; i++) {
        r[i] = (real_t)(q_start[i % 4] + move[i] * shape);
        dr[i] = (real_t)(move[i] * slope);
    }
}

/* ------------------------------------------------------------------ the two controllers */
typedef struct {
    void *s;
    size_t size;
    int (*step)(void *s, const uint32_t counts[N], const real_t r[N], const real_t dr[N], real_t tau[N]);
    void (*home)(void *s, int axis, real_t q);
    real_t (*position)(const void *s, int axis);
} ctl_t;

static int step16(void *s, const uint32_t c[N], const real_t r[N], const real_t dr[N], real_t tau[N]) {
    return F(step_counts)((state16_t *)s, c, r, dr, tau);
}
static void home16(void *s, int axis, real_t q) { F(set_position)((state16_t *)s, axis, q); }
static real_t pos16(const void *s, int axis) { return ((const state16_t *)s)->position[axis]; }
static int step32(void *s, const uint32_t c[N], const real_t r[N], const real_t dr[N], real_t tau[N]) {
    return G(step_counts)((state32_t *)s, c, r, dr, tau);
}
static void home32(void *s, int axis, real_t q) { G(set_position)((state32_t *)s, axis, q); }
static real_t pos32(const void *s, int axis) { return ((const state32_t *)s)->position[axis]; }

/* ------------------------------------------------------------------ rejections */
static long nf_cases = 0, nf_failures = 0, nf_status1 = 0, home_cases = 0, home_failures = 0;
static int resume_identical = 0;

/* a rejected step on c: status NOT_FINITE (1), zero torque, a byte-identical state */
static void expect_rejected(const ctl_t *c, const uint32_t counts[N], const real_t r[N], const real_t dr[N]) {
    static unsigned char snap[sizeof(state16_t) > sizeof(state32_t) ? sizeof(state16_t) : sizeof(state32_t)];
    real_t tau[N];
    int i, rc, ok = 1;
    memcpy(snap, c->s, c->size);
    for (i = 0; i < N; i++) tau[i] = (real_t)1;
    rc = c->step(c->s, counts, r, dr, tau);
    if (rc == 1 && U(NOT_FINITE) == 1) nf_status1++;
    else ok = 0;
    for (i = 0; i < N; i++) if (tau[i] != 0) ok = 0;
    if (memcmp(snap, c->s, c->size) != 0) ok = 0;
    nf_cases++;
    if (!ok) nf_failures++;
}

static void rejections(const ctl_t *c, const uint32_t counts[N], const real_t r[N], const real_t dr[N]) {
    static unsigned char snap[sizeof(state16_t) > sizeof(state32_t) ? sizeof(state16_t) : sizeof(state32_t)];
    const real_t bad[3] = {(real_t)NAN, (real_t)INFINITY, (real_t)-INFINITY};
    real_t in[2][N];
    int which, i, b;
    for (which = 0; which < 2; which++) {
        for (i = 0; i < N; i++) {
            for (b = 0; b < 3; b++) {
                memcpy(in[0], r, sizeof in[0]);
                memcpy(in[1], dr, sizeof in[1]);
                in[which][i] = bad[b];
                expect_rejected(c, counts, in[0], in[1]);
            }
        }
    }
    for (i = 0; i < N; i++) { in[0][i] = (real_t)NAN; in[1][i] = (real_t)NAN; }
    expect_rejected(c, counts, in[0], in[1]);
    /* homing that must be ignored */
    memcpy(snap, c->s, c->size);
    c->home(c->s, -1, (real_t)1);
    c->home(c->s, N, (real_t)1);
    c->home(c->s, N + 1000, (real_t)1);
    c->home(c->s, 0, (real_t)NAN);
    c->home(c->s, N - 1, (real_t)INFINITY);
    c->home(c->s, 0, (real_t)-INFINITY);
    home_cases += 6;
    if (memcmp(snap, c->s, c->size) != 0) home_failures++;
}

/* ------------------------------------------------------------------ closed-loop run */
#define MAX_STEPS 60000
typedef struct {
    long steps, bad_status, limit_violations, saturated_samples;
    int finite;
    double tail_err[N];      /* max |q - ref| over the last `window` s, in counts */
    double settle[N];        /* the last time |q - ref| exceeded sse_counts counts */
    double max_err[N];       /* max |q - ref| over the run, in counts */
    double max_tau[N];
    double pos_err[N];       /* |position estimate - true position| at the last sample, in counts */
    double tail_pos_err[N];  /* its max over the last `window` s */
    double final_q[N];
    long wraps[N];
} run_t;

static real_t trace_tau[2][MAX_STEPS][N], trace_pos[2][MAX_STEPS][N];

static void run(const ctl_t *c, int bits, int which, long k_rejections, run_t *r) {
    plant_t p;
    encoder_t e;
    uint32_t counts[N];
    real_t rr[N], dr[N], tau[N];
    const long steps = lround(duration / TS);
    const long tail0 = steps - lround(window / TS);
    long k;
    int i;
    memset(r, 0, sizeof *r);
    r->steps = steps;
    r->finite = 1;
    plant_init(&p);
    e.bits = bits;
    for (i = 0; i < N; i++) {
        /* the counter's value at start: the 16-bit pattern, or a 32-bit counter 100 counts before
         * its own wrap in the direction the move takes it */
        const int forward = (dirs[i] > 0) == (move[i] > 0);   /* the counter's value increases */
        const uint32_t start = bits >= 32 ? (forward ? 0xFFFFFFFFu - 100u - (uint32_t)i : 100u + (uint32_t)i)
                                          : (start16_pattern[i % 4] & (((uint32_t)1 << bits) - 1u));
        e.count0[i] = encoder_count(i, p.q[i]);
        e.init[i] = 0u;
        e.init[i] = start - encoder_raw(&e, i, e.count0[i]);     /* mod 2^32; the raw value is masked below */
        e.last[i] = encoder_raw(&e, i, e.count0[i]);
        if (e.last[i] != start) { fprintf(stderr, "encoder model: start value\n"); exit(2); }
        e.wraps[i] = 0;
        /* homing at the current count's cell centre */
        c->home(c->s, i, (real_t)(((double)e.count0[i] + 0.5) / cpu[i]));
    }
    for (k = 0; k < steps; k++) {
        int rc;
        encoder_read(&e, &p, counts);
        reference(k, rr, dr);
        if (k == k_rejections) {
            static unsigned char before[sizeof(state16_t) > sizeof(state32_t) ? sizeof(state16_t) : sizeof(state32_t)];
            memcpy(before, c->s, c->size);
            rejections(c, counts, rr, dr);
            resume_identical = memcmp(before, c->s, c->size) == 0;
        }
        rc = c->step(c->s, counts, rr, dr, tau);
        if (rc != 0) r->bad_status++;
        for (i = 0; i < N; i++) {
            const double err = fabs(p.q[i] - (double)rr[i]) * cpu[i];
            const double t = fabs((double)tau[i]);
            const double pe = fabs((double)c->position(c->s, i) - p.q[i]) * cpu[i];
            if (!isfinite(t) || !isfinite(err)) r->finite = 0;
            if (err > r->max_err[i]) r->max_err[i] = err;
            if (err > sse_counts) r->settle[i] = k * TS;
            if (k >= tail0) {
                if (err > r->tail_err[i]) r->tail_err[i] = err;
                if (pe > r->tail_pos_err[i]) r->tail_pos_err[i] = pe;
            }
            if (k == steps - 1) r->pos_err[i] = pe;
            if (t > r->max_tau[i]) r->max_tau[i] = t;
            if (!(t <= (double)(real_t)limit[i])) r->limit_violations++;
            if (t == (double)(real_t)limit[i]) r->saturated_samples++;
            if (k < MAX_STEPS) {
                trace_tau[which][k][i] = tau[i];
                trace_pos[which][k][i] = c->position(c->s, i);
            }
        }
        plant_advance(&p, tau);
        for (i = 0; i < N; i++) if (!isfinite(p.q[i]) || !isfinite(p.w[i])) r->finite = 0;
        if (!r->finite) break;
    }
    for (i = 0; i < N; i++) {
        r->final_q[i] = p.q[i];
        r->wraps[i] = e.wraps[i];
    }
}

/* ------------------------------------------------------------------ JSON */
static void jarr(const char *key, const double *v, int comma) {
    int i;
    printf("\"%s\": [", key);
    for (i = 0; i < N; i++) printf("%s%.17g", i ? ", " : "", isfinite(v[i]) ? v[i] : 1e308);
    printf("]%s", comma ? ", " : "");
}

static void jlong(const char *key, const long *v, int comma) {
    int i;
    printf("\"%s\": [", key);
    for (i = 0; i < N; i++) printf("%s%ld", i ? ", " : "", v[i]);
    printf("]%s", comma ? ", " : "");
}

static void check_run(const char *label, const run_t *r) {
    char buf[256];
    int i;
    if (!r->finite) { sprintf(buf, "%s: plant or torque not finite", label); fail(buf); }
    if (r->bad_status) { sprintf(buf, "%s: %ld steps returned nonzero status", label, r->bad_status); fail(buf); }
    if (r->limit_violations) { sprintf(buf, "%s: %ld torque-limit violations", label, r->limit_violations); fail(buf); }
    for (i = 0; i < N; i++) {
        if (!(r->tail_err[i] <= sse_counts)) {
            sprintf(buf, "%s: axis %d steady-state error %.3g counts > %.3g", label, i, r->tail_err[i], sse_counts);
            fail(buf);
        }
        if (!(r->pos_err[i] <= pos_counts)) {
            sprintf(buf, "%s: axis %d position estimate %.3g counts from the true position", label, i, r->pos_err[i]);
            fail(buf);
        }
        if (r->wraps[i] < 1) { sprintf(buf, "%s: axis %d counter never wrapped", label, i); fail(buf); }
    }
}

int main(int argc, char **argv) {
    static state16_t s16;
    static state32_t s32;
    static run_t r16, r32;
    ctl_t c16, c32;
    long steps, k_rej, first_diff = -1, k;
    int identical, i;
    char buf[256];
    if (!parse_args(argc, argv)) {
        fprintf(stderr, "usage: see the comment at the top of counts_client.c\n");
        return 2;
    }
    steps = lround(duration / TS);
    if (steps > MAX_STEPS) { fprintf(stderr, "duration above %d samples\n", MAX_STEPS); return 2; }
    k_rej = lround(0.5 * move_time / TS);     /* mid-move, where the counts change every sample */

    c16.s = &s16; c16.size = sizeof s16; c16.step = step16; c16.home = home16; c16.position = pos16;
    c32.s = &s32; c32.size = sizeof s32; c32.step = step32; c32.home = home32; c32.position = pos32;
    F(init)(&s16);
    G(init)(&s32);
    run(&c16, bits16, 0, k_rej, &r16);
    run(&c32, 32, 1, -1, &r32);
    check_run("16-bit", &r16);
    check_run("32-bit", &r32);

    identical = memcmp(trace_tau[0], trace_tau[1], (size_t)steps * sizeof trace_tau[0][0]) == 0 &&
                memcmp(trace_pos[0], trace_pos[1], (size_t)steps * sizeof trace_pos[0][0]) == 0 &&
                memcmp(r16.final_q, r32.final_q, sizeof r16.final_q) == 0;
    for (k = 0; k < steps && first_diff < 0; k++)
        if (memcmp(trace_tau[0][k], trace_tau[1][k], sizeof trace_tau[0][k]) != 0 ||
            memcmp(trace_pos[0][k], trace_pos[1][k], sizeof trace_pos[0][k]) != 0) first_diff = k;
    if (!identical) { sprintf(buf, "16-bit and 32-bit runs differ from sample %ld", first_diff); fail(buf); }
    if (nf_failures) { sprintf(buf, "%ld of %ld non-finite ref/dref cases not rejected cleanly", nf_failures, nf_cases); fail(buf); }
    if (!resume_identical) fail("the rejected steps changed the state");
    if (home_failures) fail("an ignored set_position changed the state");

    printf("{\"n_axes\": %d, \"real_bytes\": %d, \"counts_bytes\": %d, \"sample_time\": %.17g, \"duration\": %.17g, "
           "\"move_time\": %.17g, \"window\": %.17g, \"sse_counts_max\": %.17g, \"pos_counts_max\": %.17g, ",
           N, (int)sizeof(real_t), (int)sizeof s16.counts[0], TS, duration, move_time, window, sse_counts, pos_counts);
    jarr("counts_per_unit", cpu, 1);
    jarr("direction", dirs, 1);
    jarr("move", move, 1);
    jarr("steady_state_error_counts", r16.tail_err, 1);
    jarr("settled_at", r16.settle, 1);
    jarr("max_error_counts", r16.max_err, 1);
    jarr("max_abs_tau", r16.max_tau, 1);
    jarr("torque_limit", limit, 1);
    printf("\"limit_violations\": %ld, \"saturated_samples\": %ld, \"bad_status\": %ld, \"finite\": %s, ",
           r16.limit_violations, r16.saturated_samples, r16.bad_status, r16.finite ? "true" : "false");
    jarr("final_position_error_counts", r16.pos_err, 1);
    jarr("tail_position_error_counts", r16.tail_pos_err, 1);
    jlong("wraps16", r16.wraps, 1);
    jlong("wraps32", r32.wraps, 1);
    printf("\"run32\": {\"bad_status\": %ld, \"limit_violations\": %ld, \"finite\": %s, ", r32.bad_status,
           r32.limit_violations, r32.finite ? "true" : "false");
    jarr("steady_state_error_counts", r32.tail_err, 1);
    jarr("final_position_error_counts", r32.pos_err, 0);
    printf("}, \"identical_16_32\": %s, \"first_difference\": %ld, ", identical ? "true" : "false", first_diff);
    printf("\"nonfinite_at\": %.17g, \"nonfinite_cases\": %ld, \"nonfinite_status1\": %ld, \"nonfinite_failures\": %ld, "
           "\"resume_identical\": %s, \"homing_ignored_cases\": %ld, \"homing_failures\": %ld, ",
           k_rej * TS, nf_cases, nf_status1, nf_failures, resume_identical ? "true" : "false", home_cases, home_failures);
    printf("\"failures\": %d, \"failed\": \"", failures);
    for (i = 0; fail_msg[i]; i++) putchar(fail_msg[i] == '"' ? '\'' : fail_msg[i]);
    printf("\"}\n");
    return failures ? 1 : 0;
}
