/* Closed-loop driver of a syncgen-generated controller, the same source for the host (gcc, clang,
 * tcc) and for a Cortex-M4F under QEMU (tests/test_embedded_target.py).
 *
 * The plant is in double and uses only + - * / (no libm), so it is bit-exact on every IEEE 754
 * target built with -ffp-contract=off; any difference between two builds comes from the
 * controller (and only its libm calls may differ between libms). Plant: n rigid axes, true
 * inertia 1.2 / 0.85 / 1.3 / 0.9 x nominal (repeating), viscous friction, a constant load,
 * springs between neighbouring axes, semi-implicit Euler with the torque held over the sample.
 * Reference: a smooth move (3 s^2 - 2 s^3) of 0.5 rad per axis over the run from the offset
 * SG_OFFSET (rad); axis 0's tracking controller is lost for the middle third of the run.
 *
 * Build: cc -std=c99 -ffp-contract=off -I BUILD -DSG_HEADER='"name.h"' -DSG_NAME=name
 *           -DSG_UPPER=NAME driver.c BUILD/name.c -lm
 * Prints "k status tau_0 .. tau_n-1" every SG_EVERY steps, torques as the hex bits of their IEEE
 * representation (float: 8 digits, double: 16), then "q q_0 .. q_n-1" of the final positions as
 * double bits. Exit status 0 if every step returned OK (or, with SG_FAULT_OK, a supervised build's FAULT), 1
 * otherwise.
 */
#include <stdio.h>
#include <string.h>
#include SG_HEADER

#define SG_CAT_(a, b) a##_##b
#define SG_CAT(a, b) SG_CAT_(a, b)
#define F(x) SG_CAT(SG_NAME, x)
#define U(x) SG_CAT(SG_UPPER, x)
#define N U(N_AXES)

#ifndef SG_STEPS
#define SG_STEPS 3000
#endif
#ifndef SG_EVERY
#define SG_EVERY 10
#endif
#ifndef SG_OFFSET
#define SG_OFFSET 0.0
#endif

typedef F(real) real_t;

/* Task builds (the harness defines SG_Q0 and SG_REF0): start at rest inside the domain and move the
 * task reference by a small amount; otherwise start at SG_OFFSET and move each axis by 0.5 rad. */
#ifdef SG_Q0
static const double q_start[] = {SG_Q0};
static const double ref_start[] = {SG_REF0};
#define SG_MOVE 0.02
#define Q_START(i) q_start[i]
#define REF_START(i) ref_start[i]
#else
#define SG_MOVE 0.5
#define Q_START(i) 0.0
#define REF_START(i) (0.01 * (i))
#endif

static void print_bits(const void *p, unsigned size)
{
    unsigned char b[8];
    unsigned i;
    memcpy(b, p, size);
    /* most significant byte first; the targets here are little-endian */
    for (i = size; i > 0u; i--) {
        printf("%02x", (unsigned)b[i - 1u]);
    }
}

int main(void)
{
    static const double scale[4] = {1.2, 0.85, 1.3, 0.9};
    const double ts = (double)U(SAMPLE_TIME);
    const double duration = SG_STEPS * ts;
    F(state) st;
    double q[N], w[N], inertia[N];
    real_t qr[N], wr[N], ref[N], dref[N], tau[N];
    int k, i, failed = 0;

    for (i = 0; i < N; i++) {
        q[i] = SG_OFFSET + Q_START(i);
        w[i] = 0.0;
        inertia[i] = 1.0e-3 * scale[i % 4];
    }
    F(init)(&st);
    for (k = 0; k < SG_STEPS; k++) {
        const double s = (k * ts) / duration;
        int status;
        if (k == SG_STEPS / 3) {
            F(set_tracking_enabled)(&st, 0, 0);
        }
        if (k == (2 * SG_STEPS) / 3) {
            F(set_tracking_enabled)(&st, 0, 1);
        }
        for (i = 0; i < N; i++) {
            qr[i] = (real_t)q[i];
            wr[i] = (real_t)w[i];
            ref[i] = (real_t)(SG_OFFSET + SG_MOVE * (3.0 * s * s - 2.0 * s * s * s) + REF_START(i));
            dref[i] = (real_t)(SG_MOVE * (6.0 * s - 6.0 * s * s) / duration);
        }
        status = F(step)(&st, qr, wr, ref, dref, tau);
#ifdef SG_FAULT_OK
        failed |= (status != U(OK)) && (status != U(FAULT));   /* a supervised build's trip is a defined outcome */
#else
        failed |= status != U(OK);
#endif
        if (k % SG_EVERY == 0) {
            printf("%d %d", k, status);
            for (i = 0; i < N; i++) {
                printf(" ");
                print_bits(&tau[i], (unsigned)sizeof tau[i]);
            }
            printf("\n");
        }
        for (i = 0; i < N; i++) {
            double spring = 0.0;
            double acc;
            if (i > 0) {
                spring -= 0.05 * (q[i] - q[i - 1]);
            }
            if (i < N - 1) {
                spring -= 0.05 * (q[i] - q[i + 1]);
            }
            acc = ((double)tau[i] - 2.0e-3 * w[i] - 0.01 * ((i % 2 == 0) ? 1.0 : -1.0) + spring) / inertia[i];
            w[i] += ts * acc;
        }
        for (i = 0; i < N; i++) {
            q[i] += ts * w[i];
        }
    }
    printf("q");
    for (i = 0; i < N; i++) {
        printf(" ");
        print_bits(&q[i], (unsigned)sizeof q[i]);
    }
    printf("\n");
    return failed ? 1 : 0;
}
