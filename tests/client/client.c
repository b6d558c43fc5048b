/* Independent black-box client of a syncgen-generated controller.
 *
 * It uses only the documented C API (DESIGN.md, "Generated C API (contract)") and drives the
 * controller on a plant of its own, written here without looking at syncgen's <name>_sim.c:
 * n rigid axes whose true inertia differs from the nominal one (x1.25 / x0.8 alternately),
 * viscous friction, smooth Coulomb friction (tanh, width 5e-3 rad/s), a constant load torque,
 * integrated with 10 substeps of semi-implicit (symplectic) Euler per control sample with the
 * torque held; ideal sensors; a constant reference.
 *
 * Build (strict C99), once per generated controller:
 *   cc -std=c99 -Wall -Wextra -Wpedantic -Werror -I BUILD -DHDR='"name.h"' -DPFX=name -DUPFX=NAME \
 *      client.c BUILD/name.c -lm
 * Run:
 *   ./client inertia=a0,a1,.. ref=r0,r1,.. [limit=l0,..] p0=b0,.. [spike=s0,..]
 *            [duration=4] [window=0.5] [sse_max=1e-5]
 *            [loss_at=2.51 loss_axis=0 loss_duration=6 loss_tol=1e-3 [step_at=4 step_torque=0.1]]
 *            [load_share=f0,.. stiffness=k0,.. [damping=d0,..]]
 *   inertia: the spec's nominal inertias; ref: the constant reference; limit: the spec's torque
 *   limits (absent: none); p0: per axis, the torque a plain P-part (K C e0, mapped to torque)
 *   would command at the first sample: the first-step torque must not exceed it; spike: the
 *   first-step torque of a start that is not bumpless (observer states at zero), reported only.
 *   loss_*: a second run in which axis loss_axis's tracking controller is lost at loss_at;
 *   step_*: in that run, a load step of step_torque on the lost axis at step_at, so that the
 *   lost axis must be brought back by what remains of the controller (the sync loop).
 *   load_share, stiffness, damping: a compliant plant. Axis i's true inertia J splits into a load
 *   J_l = load_share_i J and a motor J_m = J - J_l (load_share 0: that axis stays rigid) joined by a
 *   shaft of torque k (q_m - q_l) + d (w_m - w_l). Drive torque and friction act on the motor, the
 *   load torque on the load, the controller reads the motor (a motor encoder). Integrated by
 *   semi-implicit Euler with at least 50 substeps per 1/omega_r. Promise: the motor settles as
 *   above, and the load settles at ref - load / k (the shaft's static twist under the load torque)
 *   within sse_max.
 * Prints one JSON line with the measured figures; exit 0 only if every promise holds,
 * 1 if one fails, 2 on a usage error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include HDR

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(x) CAT(PFX, x)
#define U(x) CAT(UPFX, x)
#define N U(N_AXES)
#define TS ((double)U(SAMPLE_TIME))

typedef F(real) real_t;
typedef F(state) state_t;

/* relative rounding allowance when comparing a torque with a figure worked out in double */
#define REL_TOL (1000.0 * (sizeof(real_t) < sizeof(double) ? 1.1920928955078125e-07 : 2.220446049250313e-16))

/* ------------------------------------------------------------------ configuration */
static double nominal[N], ref[N], limit[N], p0[N], spike[N];
static int has_limit = 0, has_spike = 0;
static double duration = 4.0, window = 0.5, sse_max = 1e-5;
static double loss_at = -1.0, loss_duration = 6.0, loss_tol = 1e-3;
static int loss_axis = 0;
static double step_at = -1.0, step_torque = 0.0; /* loss run: a load step on the lost axis */
static double extra_load[N];                     /* added to the plant's load (the step) */
static double load_share[N], stiffness[N], damping[N]; /* a compliant plant (all zero: rigid) */
static int compliant = 0;

/* the client's plant (not the spec's simulation section) */
static const double scale_pattern[2] = {1.25, 0.8};
static const double load_pattern[4] = {0.05, -0.03, 0.02, -0.04}; /* N m */
#define VISCOUS 2.0e-3   /* N m s/rad */
#define COULOMB 0.02     /* N m */
#define TANH_W 5.0e-3    /* rad/s */
#define SUBSTEPS 10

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
    int i, got_inertia = 0, got_ref = 0, got_p0 = 0;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *eq = strchr(a, '=');
        size_t klen;
        const char *v;
        if (!eq) return 0;
        klen = (size_t)(eq - a);
        v = eq + 1;
#define KEY(s) (klen == strlen(s) && strncmp(a, s, klen) == 0)
        if (KEY("inertia")) { if (!parse_list(v, nominal)) return 0; got_inertia = 1; }
        else if (KEY("ref")) { if (!parse_list(v, ref)) return 0; got_ref = 1; }
        else if (KEY("limit")) { if (!parse_list(v, limit)) return 0; has_limit = 1; }
        else if (KEY("p0")) { if (!parse_list(v, p0)) return 0; got_p0 = 1; }
        else if (KEY("spike")) { if (!parse_list(v, spike)) return 0; has_spike = 1; }
        else if (KEY("duration")) duration = atof(v);
        else if (KEY("window")) window = atof(v);
        else if (KEY("sse_max")) sse_max = atof(v);
        else if (KEY("loss_at")) loss_at = atof(v);
        else if (KEY("loss_axis")) loss_axis = atoi(v);
        else if (KEY("loss_duration")) loss_duration = atof(v);
        else if (KEY("loss_tol")) loss_tol = atof(v);
        else if (KEY("step_at")) step_at = atof(v);
        else if (KEY("step_torque")) step_torque = atof(v);
        else if (KEY("load_share")) { if (!parse_list(v, load_share)) return 0; compliant = 1; }
        else if (KEY("stiffness")) { if (!parse_list(v, stiffness)) return 0; }
        else if (KEY("damping")) { if (!parse_list(v, damping)) return 0; }
        else return 0;
#undef KEY
    }
    if (compliant) {
        for (i = 0; i < N; i++)
            if (load_share[i] < 0 || load_share[i] >= 1 || (load_share[i] > 0 && !(stiffness[i] > 0)) || damping[i] < 0)
                return 0;
    }
    return got_inertia && got_ref && got_p0;
}

/* ------------------------------------------------------------------ plant */
typedef struct {
    double q[N], w[N];        /* the motor (a rigid axis: the whole axis) */
    double ql[N], wl[N];      /* the load behind the shaft (a rigid axis: q, w) */
} plant_t;

static void plant_init(plant_t *p) {
    int i;
    for (i = 0; i < N; i++) { p->q[i] = 0.0; p->w[i] = 0.0; p->ql[i] = 0.0; p->wl[i] = 0.0; }
}

static double true_inertia(int i) { return nominal[i] * scale_pattern[i % 2]; }
static double load(int i) { return load_pattern[i % 4] + extra_load[i]; }
static int is_compliant(int i) { return compliant && load_share[i] > 0; }

/* rad/s: the compliant axis's first resonance, sqrt(k / J_m + k / J_l) */
static double resonance(int i) {
    const double J = true_inertia(i), Jl = load_share[i] * J;
    return sqrt(stiffness[i] / (J - Jl) + stiffness[i] / Jl);
}

/* semi-implicit Euler of the two masses joined by the shaft, torque held */
static void advance_compliant(plant_t *p, int i, double tau) {
    const double J = true_inertia(i), Jl = load_share[i] * J, Jm = J - Jl;
    const int sub = (int)ceil(50.0 * resonance(i) * TS) > SUBSTEPS ? (int)ceil(50.0 * resonance(i) * TS) : SUBSTEPS;
    const double h = TS / sub;
    int k;
    for (k = 0; k < sub; k++) {
        const double fr = VISCOUS * p->w[i] + COULOMB * tanh(p->w[i] / TANH_W);
        const double shaft = stiffness[i] * (p->q[i] - p->ql[i]) + damping[i] * (p->w[i] - p->wl[i]);
        p->w[i] += h * (tau - fr - shaft) / Jm;
        p->wl[i] += h * (shaft - load(i)) / Jl;
        p->q[i] += h * p->w[i];
        p->ql[i] += h * p->wl[i];
    }
}

/* semi-implicit Euler, SUBSTEPS per sample, torque held */
static void plant_advance(plant_t *p, const real_t tau[N]) {
    const double h = TS / SUBSTEPS;
    int i, k;
    for (i = 0; i < N; i++) {
        const double J = true_inertia(i);
        if (is_compliant(i)) {
            advance_compliant(p, i, (double)tau[i]);
            continue;
        }
        for (k = 0; k < SUBSTEPS; k++) {
            const double w = p->w[i];
            const double fr = VISCOUS * w + COULOMB * tanh(w / TANH_W);
            p->w[i] = w + h * ((double)tau[i] - fr - load(i)) / J;
            p->q[i] += h * p->w[i];
        }
        p->ql[i] = p->q[i];
        p->wl[i] = p->w[i];
    }
}

static int plant_finite(const plant_t *p) {
    int i;
    for (i = 0; i < N; i++)
        if (!isfinite(p->q[i]) || !isfinite(p->w[i]) || !isfinite(p->ql[i]) || !isfinite(p->wl[i])) return 0;
    return 1;
}

static void sense(const plant_t *p, real_t q[N], real_t dq[N], real_t r[N], real_t dr[N]) {
    int i;
    for (i = 0; i < N; i++) {
        q[i] = (real_t)p->q[i];
        dq[i] = (real_t)p->w[i];
        r[i] = (real_t)ref[i];
        dr[i] = (real_t)0;
    }
}

/* ------------------------------------------------------------------ closed-loop run */
typedef struct {
    long steps, bad_status, limit_violations, saturated_samples;
    int finite;
    double tail_err[N];      /* max |e_k| over the last `window` s */
    double final_err[N];     /* |e_k| after the last sample */
    double max_tau[N];       /* max |tau_k| over the run */
    double first_tau[N];     /* tau_k at the first sample */
    double first10_max[N];   /* max |tau_k| over the first 10 samples */
    double tail_sync;        /* max over the tail of max_k e_k - min_k e_k */
    double peak_after_loss;  /* max |e_k| over all axes after the loss event */
    double tau_after_loss;   /* max |tau_k| over all axes after the loss event */
    double load_tail_err[N]; /* compliant: max |q_l - (ref - load / k)| over the last `window` s */
    double max_twist[N];     /* compliant: max |q_m - q_l| over the run */
} run_t;

static void run(double dur, double at, int axis, double sat, double storque, run_t *r) {
    state_t s;
    plant_t p;
    real_t q[N], dq[N], rr[N], dr[N], tau[N];
    const long steps = lround(dur / TS);
    const long tail0 = steps - lround(window / TS);
    const long k_loss = at >= 0 ? lround(at / TS) : -1;
    const long k_step = sat >= 0 ? lround(sat / TS) : -1;
    long k;
    int i;
    memset(r, 0, sizeof *r);
    r->steps = steps;
    r->finite = 1;
    F(init)(&s);
    plant_init(&p);
    for (i = 0; i < N; i++) extra_load[i] = 0.0;
    for (k = 0; k < steps; k++) {
        int rc;
        if (k == k_loss) F(set_tracking_enabled)(&s, axis, 0);
        if (k == k_step) extra_load[axis] = storque;
        sense(&p, q, dq, rr, dr);
        if (k >= tail0) {
            double emax = -HUGE_VAL, emin = HUGE_VAL;
            for (i = 0; i < N; i++) {
                const double e = p.q[i] - ref[i];
                if (fabs(e) > r->tail_err[i] || !isfinite(e)) r->tail_err[i] = fabs(e);
                if (e > emax) emax = e;
                if (e < emin) emin = e;
            }
            if (emax - emin > r->tail_sync || !isfinite(emax - emin)) r->tail_sync = emax - emin;
            for (i = 0; i < N; i++) {
                const double el = is_compliant(i) ? fabs(p.ql[i] - (ref[i] - load(i) / stiffness[i])) : 0.0;
                if (el > r->load_tail_err[i] || !isfinite(el)) r->load_tail_err[i] = el;
            }
        }
        for (i = 0; i < N; i++) {
            const double twist = fabs(p.q[i] - p.ql[i]);
            if (twist > r->max_twist[i] || !isfinite(twist)) r->max_twist[i] = twist;
        }
        if (k_loss >= 0 && k >= k_loss) {
            for (i = 0; i < N; i++) {
                const double e = fabs(p.q[i] - ref[i]);
                if (e > r->peak_after_loss || !isfinite(e)) r->peak_after_loss = e;
            }
        }
        rc = F(step)(&s, q, dq, rr, dr, tau);
        if (rc != 0) r->bad_status++;
        for (i = 0; i < N; i++) {
            const double t = fabs((double)tau[i]);
            if (!isfinite(t)) r->finite = 0;
            if (t > r->max_tau[i] || !isfinite(t)) r->max_tau[i] = t;
            if (k == 0) r->first_tau[i] = (double)tau[i];
            if (k < 10 && (t > r->first10_max[i] || !isfinite(t))) r->first10_max[i] = t;
            if (has_limit) {
                if (!(t <= (double)(real_t)limit[i])) r->limit_violations++;
                if (t == (double)(real_t)limit[i]) r->saturated_samples++;
            }
        }
        if (k_loss >= 0 && k >= k_loss) {
            for (i = 0; i < N; i++) {
                const double t = fabs((double)tau[i]);
                if (t > r->tau_after_loss || !isfinite(t)) r->tau_after_loss = t;
            }
        }
        plant_advance(&p, tau);
        if (!plant_finite(&p)) { r->finite = 0; break; }
    }
    for (i = 0; i < N; i++) r->final_err[i] = fabs(p.q[i] - ref[i]);
    for (i = 0; i < N; i++) extra_load[i] = 0.0;
}

/* ------------------------------------------------------------------ instance independence */
#define IND_STEPS 3000
static real_t trace_a[IND_STEPS][N], trace_b[IND_STEPS][N];

static int independence(void) {
    state_t a, a2, b;
    plant_t pa, pa2, pb;
    real_t q[N], dq[N], rr[N], dr[N], tau[N];
    long k;
    int i;
    /* A alone */
    F(init)(&a);
    plant_init(&pa);
    for (k = 0; k < IND_STEPS; k++) {
        sense(&pa, q, dq, rr, dr);
        F(step)(&a, q, dq, rr, dr, trace_a[k]);
        plant_advance(&pa, trace_a[k]);
    }
    /* A again, interleaved with B doing very different things */
    F(init)(&a2);
    F(init)(&b);
    plant_init(&pa2);
    plant_init(&pb);
    F(set_tracking_enabled)(&b, 0, 0);
    for (k = 0; k < IND_STEPS; k++) {
        sense(&pb, q, dq, rr, dr);
        for (i = 0; i < N; i++) rr[i] = (real_t)(-2.0 * ref[i] + 0.3);
        if (k % 97 == 5) q[N - 1] = (real_t)NAN;
        F(step)(&b, q, dq, rr, dr, tau);
        plant_advance(&pb, tau);
        if (k == IND_STEPS / 2) { F(set_tracking_enabled)(&b, 0, 1); F(init)(&b); }
        sense(&pa2, q, dq, rr, dr);
        F(step)(&a2, q, dq, rr, dr, trace_b[k]);
        plant_advance(&pa2, trace_b[k]);
        if (k % 3 == 0) { /* B steps twice sometimes */
            sense(&pb, q, dq, rr, dr);
            F(step)(&b, q, dq, rr, dr, tau);
            plant_advance(&pb, tau);
        }
    }
    return memcmp(trace_a, trace_b, sizeof trace_a) == 0;
}

/* ------------------------------------------------------------------ non-finite input */
static long nan_cases = 0, nan_failures = 0, overflow_cases = 0, overflow_failures = 0;

/* one rejected step on s: nonzero status, zero torque, state byte-identical */
static void expect_rejected(state_t *s, const real_t q[N], const real_t dq[N], const real_t r[N],
                            const real_t dr[N]) {
    state_t snap;
    real_t tau[N];
    int i, rc, ok = 1;
    memcpy(&snap, s, sizeof snap);
    for (i = 0; i < N; i++) tau[i] = (real_t)1;
    rc = F(step)(s, q, dq, r, dr, tau);
    if (rc == 0) ok = 0;
    for (i = 0; i < N; i++) if (tau[i] != 0) ok = 0;
    if (memcmp(&snap, s, sizeof snap) != 0) ok = 0;
    nan_cases++;
    if (!ok) nan_failures++;
}

static void nonfinite_on(state_t *s, const plant_t *p) {
    real_t in[4][N];
    const real_t bad[3] = {(real_t)NAN, (real_t)INFINITY, (real_t)-INFINITY};
    int which, i, b;
    for (which = 0; which < 4; which++) {
        for (i = 0; i < N; i++) {
            for (b = 0; b < 3; b++) {
                sense(p, in[0], in[1], in[2], in[3]);
                in[which][i] = bad[b];
                expect_rejected(s, in[0], in[1], in[2], in[3]);
            }
        }
    }
    /* all inputs NaN at once */
    for (which = 0; which < 4; which++) for (i = 0; i < N; i++) in[which][i] = (real_t)NAN;
    expect_rejected(s, in[0], in[1], in[2], in[3]);
}

/* a finite but huge input: either a clean rejection or a finite, limited result */
static void overflow_on(state_t *s, const plant_t *p) {
    real_t q[N], dq[N], rr[N], dr[N], tau[N];
    state_t snap;
    int i, rc, ok = 1;
    const real_t huge_v = sizeof(real_t) < sizeof(double) ? (real_t)1e38f : (real_t)1e300;
    sense(p, q, dq, rr, dr);
    q[0] = huge_v;
    memcpy(&snap, s, sizeof snap);
    for (i = 0; i < N; i++) tau[i] = (real_t)1;
    rc = F(step)(s, q, dq, rr, dr, tau);
    if (rc != 0) {
        for (i = 0; i < N; i++) if (tau[i] != 0) ok = 0;
        if (memcmp(&snap, s, sizeof snap) != 0) ok = 0;
    } else {
        for (i = 0; i < N; i++) {
            if (!isfinite((double)tau[i])) ok = 0;
            if (has_limit && !(fabs((double)tau[i]) <= (double)(real_t)limit[i])) ok = 0;
        }
        for (i = 0; i < (int)(sizeof s->x / sizeof s->x[0]); i++) if (!isfinite((double)s->x[i])) ok = 0;
        memcpy(s, &snap, sizeof snap); /* continue from the state before (it is ours to copy) */
    }
    overflow_cases++;
    if (!ok) overflow_failures++;
}

static int nonfinite(int *resume_ok, int *fresh_ok, int *range_ok) {
    state_t s, clone, fresh, fresh_ref;
    plant_t p;
    real_t q[N], dq[N], rr[N], dr[N], tau[N], tau2[N];
    long k;
    /* on a fresh state: a rejected first step must not consume the bumpless start */
    F(init)(&fresh);
    F(init)(&fresh_ref);
    plant_init(&p);
    nonfinite_on(&fresh, &p);
    sense(&p, q, dq, rr, dr);
    F(step)(&fresh, q, dq, rr, dr, tau);
    F(step)(&fresh_ref, q, dq, rr, dr, tau2);
    *fresh_ok = memcmp(tau, tau2, sizeof tau) == 0 && memcmp(&fresh, &fresh_ref, sizeof fresh) == 0;
    /* on a running state, mid-transient */
    F(init)(&s);
    for (k = 0; k < 500; k++) {
        sense(&p, q, dq, rr, dr);
        F(step)(&s, q, dq, rr, dr, tau);
        plant_advance(&p, tau);
    }
    memcpy(&clone, &s, sizeof s);
    nonfinite_on(&s, &p);
    overflow_on(&s, &p);
    /* after the rejections the instance continues exactly like one that never saw them */
    sense(&p, q, dq, rr, dr);
    F(step)(&s, q, dq, rr, dr, tau);
    F(step)(&clone, q, dq, rr, dr, tau2);
    *resume_ok = memcmp(tau, tau2, sizeof tau) == 0 && memcmp(&s, &clone, sizeof s) == 0;
    /* an axis out of range is ignored */
    memcpy(&clone, &s, sizeof s);
    F(set_tracking_enabled)(&s, -1, 0);
    F(set_tracking_enabled)(&s, N, 0);
    F(set_tracking_enabled)(&s, N + 1000, 1);
    *range_ok = memcmp(&s, &clone, sizeof s) == 0;
    return nan_failures == 0 && overflow_failures == 0;
}

/* ------------------------------------------------------------------ JSON */
static void jarr(const char *key, const double *v, int n, int comma) {
    int i;
    printf("\"%s\": [", key);
    for (i = 0; i < n; i++) printf("%s%.17g", i ? ", " : "", isfinite(v[i]) ? v[i] : 1e308);
    printf("]%s", comma ? ", " : "");
}

static double vmax(const double *v) {
    double m = 0;
    int i;
    for (i = 0; i < N; i++) if (v[i] > m || !isfinite(v[i])) m = v[i];
    return m;
}

int main(int argc, char **argv) {
    static run_t conv, loss;
    int i, indep, nf, resume_ok, fresh_ok, range_ok, do_loss;
    char buf[256];
    if (!parse_args(argc, argv)) {
        fprintf(stderr, "usage: see the comment at the top of client.c\n");
        return 2;
    }
    do_loss = loss_at >= 0;

    /* 1. convergence, torque limit, bumpless start */
    run(duration, -1.0, 0, -1.0, 0.0, &conv);
    if (!conv.finite) fail("plant or torque not finite");
    if (conv.bad_status) { sprintf(buf, "%ld steps returned nonzero status", conv.bad_status); fail(buf); }
    for (i = 0; i < N; i++) {
        if (!(conv.tail_err[i] < sse_max)) {
            sprintf(buf, "axis %d steady-state error %.3g >= %.3g", i, conv.tail_err[i], sse_max);
            fail(buf);
        }
        if (!(fabs(conv.first_tau[i]) <= fabs(p0[i]) * (1 + REL_TOL) + 1e-12)) {
            sprintf(buf, "axis %d first-step torque %.6g above the P-part %.6g", i, conv.first_tau[i], p0[i]);
            fail(buf);
        }
        if (has_limit && !(conv.first10_max[i] <= limit[i])) {
            sprintf(buf, "axis %d first-10-sample torque %.6g above the limit %.6g", i, conv.first10_max[i], limit[i]);
            fail(buf);
        }
        /* without a limit: the first 10 samples stay at the P-part's level (the disturbance
         * observer adds the x1.25 true inertia and the friction and load within ~1 ms) */
        if (!has_limit && !(conv.first10_max[i] <= 1.5 * fabs(p0[i]))) {
            sprintf(buf, "axis %d first-10-sample torque %.6g above 1.5 x the P-part %.6g", i, conv.first10_max[i], p0[i]);
            fail(buf);
        }
    }
    if (conv.limit_violations) { sprintf(buf, "%ld torque-limit violations", conv.limit_violations); fail(buf); }
    for (i = 0; i < N; i++) {
        if (is_compliant(i) && !(conv.load_tail_err[i] < sse_max)) {
            sprintf(buf, "axis %d load settled %.3g from ref - load / k, >= %.3g", i, conv.load_tail_err[i], sse_max);
            fail(buf);
        }
    }

    /* 2. losing one axis's tracking controller */
    if (do_loss) {
        run(loss_duration, loss_at, loss_axis, step_at, step_torque, &loss);
        if (!loss.finite) fail("loss run: plant or torque not finite");
        if (loss.bad_status) { sprintf(buf, "loss run: %ld steps returned nonzero status", loss.bad_status); fail(buf); }
        if (loss.limit_violations) { sprintf(buf, "loss run: %ld torque-limit violations", loss.limit_violations); fail(buf); }
        for (i = 0; i < N; i++) {
            if (!(loss.final_err[i] < loss_tol) || !(loss.tail_err[i] < loss_tol)) {
                sprintf(buf, "loss run: axis %d error %.3g (tail max %.3g) >= %.3g", i, loss.final_err[i], loss.tail_err[i], loss_tol);
                fail(buf);
            }
        }
    }

    /* 3. instances, non-finite input */
    indep = independence();
    if (!indep) fail("two instances interfere");
    nf = nonfinite(&resume_ok, &fresh_ok, &range_ok);
    if (!nf) fail("non-finite input not rejected cleanly");
    if (!resume_ok) fail("rejected steps changed what follows");
    if (!fresh_ok) fail("a rejected first step consumed the bumpless start");
    if (!range_ok) fail("an out-of-range axis changed the state");

    printf("{\"n_axes\": %d, \"real_bytes\": %d, \"rel_tol\": %.17g, \"sample_time\": %.17g, \"duration\": %.17g, \"window\": %.17g, ", N, (int)sizeof(real_t), REL_TOL, TS, duration, window);
    jarr("steady_state_error", conv.tail_err, N, 1);
    printf("\"steady_state_error_max\": %.17g, ", vmax(conv.tail_err));
    jarr("final_error", conv.final_err, N, 1);
    printf("\"sync_error\": %.17g, ", conv.tail_sync);
    jarr("max_abs_tau", conv.max_tau, N, 1);
    if (has_limit) jarr("torque_limit", limit, N, 1); else printf("\"torque_limit\": null, ");
    printf("\"limit_violations\": %ld, \"saturated_samples\": %ld, \"bad_status\": %ld, \"finite\": %s, ",
           conv.limit_violations, conv.saturated_samples, conv.bad_status, conv.finite ? "true" : "false");
    jarr("first_tau", conv.first_tau, N, 1);
    jarr("p_part", p0, N, 1);
    if (has_spike) jarr("spike_if_not_bumpless", spike, N, 1);
    jarr("first10_max_abs_tau", conv.first10_max, N, 1);
    if (compliant) {
        double wr[N];
        for (i = 0; i < N; i++) wr[i] = is_compliant(i) ? resonance(i) / (2.0 * 3.141592653589793) : 0.0;
        printf("\"compliant\": {");
        jarr("resonance_hz", wr, N, 1);
        jarr("load_tail_error", conv.load_tail_err, N, 1);
        jarr("max_twist", conv.max_twist, N, 0);
        printf("}, ");
    } else {
        printf("\"compliant\": null, ");
    }
    if (do_loss) {
        printf("\"loss\": {\"at\": %.17g, \"axis\": %d, \"duration\": %.17g, \"tol\": %.17g, ", loss_at, loss_axis, loss_duration, loss_tol);
        printf("\"load_step_at\": %.17g, \"load_step_torque\": %.17g, ", step_at, step_torque);
        jarr("final_error", loss.final_err, N, 1);
        jarr("tail_error", loss.tail_err, N, 1);
        printf("\"peak_error_after\": %.17g, \"max_abs_tau_after\": %.17g, \"sync_error\": %.17g, ",
               loss.peak_after_loss, loss.tau_after_loss, loss.tail_sync);
        jarr("max_abs_tau", loss.max_tau, N, 1);
        printf("\"limit_violations\": %ld, \"bad_status\": %ld, \"finite\": %s}, ", loss.limit_violations,
               loss.bad_status, loss.finite ? "true" : "false");
    } else {
        printf("\"loss\": null, ");
    }
    printf("\"independent\": %s, \"nonfinite_cases\": %ld, \"nonfinite_failures\": %ld, "
           "\"overflow_cases\": %ld, \"overflow_failures\": %ld, \"resume_identical\": %s, "
           "\"fresh_start_kept\": %s, \"out_of_range_ignored\": %s, ",
           indep ? "true" : "false", nan_cases, nan_failures, overflow_cases, overflow_failures,
           resume_ok ? "true" : "false", fresh_ok ? "true" : "false", range_ok ? "true" : "false");
    printf("\"failures\": %d, \"failed\": \"", failures);
    for (i = 0; fail_msg[i]; i++) putchar(fail_msg[i] == '"' ? '\'' : fail_msg[i]);
    printf("\"}\n");
    return failures ? 1 : 0;
}
