/* Independent black-box client of a syncgen-generated controller with a `supervision` section.
 *
 * It uses only the generated C API (<name>.h: init, step, fault_flags, fault_axis, clear_fault, the
 * FAULT status and FAULT_* bits) and a plant of its own: two carriages of mass m (the spec's nominal
 * inertia x 1.1 and x 0.9) joined by a beam of stiffness k, viscous drag b, integrated with 10
 * substeps of semi-implicit Euler per sample with the force held; q and dq measured exactly. The
 * reference: 0.2 - 0.2 cos(pi t) m (from rest, 0.63 m/s at mid-stroke).
 * At `lose` s drive 0 stops producing force. Promises (exit 0 only if all hold, 1 if one fails, 2 on a
 * usage error), printed as one JSON line with the measured figures:
 *   status 0 at every step before the loss (no false trip);
 *   status FAULT (3) within `trip_ms` ms of the loss, and at every step after it (latched);
 *   fault_flags then has FAULT_SYNC_ERROR or FAULT_FOLLOWING_ERROR, and no FAULT_ENCODER (step has no counts);
 *   fault_axis of an axis out of range is 0;
 *   every |tau| <= the torque limit, and after the trip tau_k = -sat(m_k r dq_k): the brake;
 *   both carriages at rest (|dq| < 1% of the top speed) `rest` s after the trip;
 *   a NaN reference while latched: status NOT_FINITE (1), zero torque, the flags unchanged;
 *   clear_fault: fault_flags 0, and the next step with the axes at rest on the reference is status 0.
 * Build: cc -std=c99 -Wall -Wextra -Wpedantic -Werror -I B -DHDR='"n.h"' -DPFX=n -DUPFX=N \
 *           supervision_client.c B/n.c -lm
 * Run:   ./supervision_client mass=10 limit=600 rate=20 [lose=1.5] [trip_ms=5] [rest=0.5] [k=1e6] [b=150]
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
#define TS ((double)U(SAMPLE_TIME))
#define PI 3.141592653589793

typedef F(real) real_t;

static double arg(int argc, char **argv, const char *key, double fallback, int required)
{
    size_t len = strlen(key);
    int i;
    for (i = 1; i < argc; i++) {
        if (strncmp(argv[i], key, len) == 0 && argv[i][len] == '=') {
            return atof(argv[i] + len + 1);
        }
    }
    if (required) {
        fprintf(stderr, "missing %s=\n", key);
        exit(2);
    }
    return fallback;
}

int main(int argc, char **argv)
{
    static F(state) ctl;
    const double mass = arg(argc, argv, "mass", 0, 1), limit = arg(argc, argv, "limit", 0, 1);
    const double rate = arg(argc, argv, "rate", 0, 1), lose = arg(argc, argv, "lose", 1.5, 0);
    const double trip_ms = arg(argc, argv, "trip_ms", 5.0, 0), rest = arg(argc, argv, "rest", 0.5, 0);
    const double k = arg(argc, argv, "k", 1e6, 0), b = arg(argc, argv, "b", 150.0, 0);
    const double m[2] = {1.1 * mass, 0.9 * mass};
    const long steps = (long)(2.0 / TS), lose_step = (long)(lose / TS);
    double q[2] = {0, 0}, w[2] = {0, 0}, top = 0, sync_at_trip = 0;
    long trip = -1, rest_step = -1, k_step;
    int ok = 1, i, s;
    unsigned flags = 0U;
    real_t cq[2], cdq[2], cref[2], cdref[2], tau[2];
    if (U(N_AXES) != 2) {
        fprintf(stderr, "a 2-axis spec\n");
        return 2;
    }
    F(init)(&ctl);
    for (k_step = 0; k_step < steps; k_step++) {
        const double t = (double)k_step * TS;
        int status;
        for (i = 0; i < 2; i++) {
            cq[i] = (real_t)q[i];
            cdq[i] = (real_t)w[i];
            cref[i] = (real_t)(0.2 - 0.2 * cos(PI * t));
            cdref[i] = (real_t)(0.2 * PI * sin(PI * t));
        }
        status = F(step)(&ctl, cq, cdq, cref, cdref, tau);
        if (k_step < lose_step && status != 0) {
            ok = 0;                                        /* a false trip */
        }
        if (k_step >= lose_step && trip < 0 && status == U(FAULT)) {
            trip = k_step;
            flags = F(fault_flags)(&ctl);
            sync_at_trip = fabs(q[0] - q[1]);
        }
        if (trip >= 0) {
            if (status != U(FAULT)) {
                ok = 0;                                    /* not latched */
            }
            for (i = 0; i < 2; i++) {
                double brake = -mass * rate * (double)cdq[i];     /* the nominal inertia x r x the measured dq */
                brake = brake > limit ? limit : (brake < -limit ? -limit : brake);
                if (fabs((double)tau[i] - brake) > 1e-9 * (1.0 + fabs(brake))) {
                    ok = 0;                                /* not the brake */
                }
            }
            if (fabs(w[0]) >= 0.01 * top || fabs(w[1]) >= 0.01 * top) {
                rest_step = -1;
            } else if (rest_step < 0) {
                rest_step = k_step;
            }
        } else {
            top = fmax(top, fmax(fabs(w[0]), fabs(w[1])));
        }
        for (i = 0; i < 2; i++) {
            if (fabs((double)tau[i]) > limit) {
                ok = 0;
            }
        }
        for (s = 0; s < 10; s++) {                         /* the plant: 10 semi-implicit Euler substeps */
            const double h = TS / 10.0, spring = k * (q[0] - q[1]);
            const double f0 = (k_step >= lose_step ? 0.0 : (double)tau[0]) - b * w[0] - spring;
            const double f1 = (double)tau[1] - b * w[1] + spring;
            w[0] += h * f0 / m[0];
            w[1] += h * f1 / m[1];
            q[0] += h * w[0];
            q[1] += h * w[1];
        }
    }
    if (trip < 0 || (double)(trip - lose_step) * TS > trip_ms * 1e-3) {
        ok = 0;
    }
    if ((flags & (U(FAULT_SYNC_ERROR) | U(FAULT_FOLLOWING_ERROR))) == 0U || (flags & U(FAULT_ENCODER)) != 0U) {
        ok = 0;
    }
    if (F(fault_axis)(&ctl, 2) != 0U || F(fault_axis)(&ctl, -1) != 0U) {
        ok = 0;
    }
    if (rest_step < 0 || (double)(rest_step - trip) * TS > rest) {
        ok = 0;
    }
    {   /* a NaN reference while latched */
        const unsigned before = F(fault_flags)(&ctl);
        real_t nan_ref[2];
        int status;
        nan_ref[0] = (real_t)NAN;
        nan_ref[1] = cref[1];
        status = F(step)(&ctl, cq, cdq, nan_ref, cdref, tau);
        if (status != U(NOT_FINITE) || tau[0] != (real_t)0 || tau[1] != (real_t)0 || F(fault_flags)(&ctl) != before) {
            ok = 0;
        }
    }
    F(clear_fault)(&ctl);
    if (F(fault_flags)(&ctl) != 0U) {
        ok = 0;
    }
    {   /* at rest on the reference: runs again */
        int status;
        cq[0] = cq[1] = cref[0] = cref[1] = (real_t)0.1;
        cdq[0] = cdq[1] = cdref[0] = cdref[1] = (real_t)0;
        status = F(step)(&ctl, cq, cdq, cref, cdref, tau);
        if (status != 0) {
            ok = 0;
        }
    }
    printf("{\"ok\": %s, \"trip_ms\": %.4f, \"flags\": %u, \"sync_at_trip\": %.6g, \"rest_after\": %.4f, \"top_speed\": %.4f}\n",
           ok ? "true" : "false", trip >= 0 ? (double)(trip - lose_step) * TS * 1e3 : -1.0, flags, sync_at_trip,
           (rest_step >= 0 && trip >= 0) ? (double)(rest_step - trip) * TS : -1.0, top);
    return ok ? 0 : 1;
}
