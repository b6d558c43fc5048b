/* Closed-loop driver of a syncgen-generated controller built with a `sensors` section: the controller
 * reads raw encoder counter values (<name>_step_counts) instead of q and dq. The same source for the
 * host (gcc) and for a Cortex-M4F under QEMU (tests/test_embedded_counts.py).
 *
 * Like driver.c, everything outside the controller is in double and uses only + - * / and integer
 * arithmetic (no libm), so it is bit-exact on every IEEE 754 target built with -ffp-contract=off:
 * any difference between two builds comes from the controller.
 * Plant: n rigid axes, true inertia 1.2 / 0.85 / 1.3 / 0.9 x 1e-3 (repeating), viscous friction, a
 * constant load, semi-implicit Euler, SG_SUBSTEPS substeps per sample with the torque held.
 * Encoder: SG_CPU counts per rad (the spec's), count = floor(q SG_CPU) (floor done on integers);
 * each axis's counter holds (init[i] + SG_DIR[i] x count) mod 2^SG_BITS in a uint32_t, as a 16-bit
 * hardware counter read into a 32-bit register would, so it wraps during the move; init is such that
 * the counter reads SG_START[i] (not zero) at the start position.
 * Homing: before the first step, <name>_set_position(axis, centre of the current count's cell).
 * Reference: a smooth move (3 s^2 - 2 s^3) by SG_MOVE[i] rad over the first SG_MOVE_STEPS samples
 * from the start position, then held.
 *
 * Build: cc -std=c99 -ffp-contract=off -I BUILD -DSG_HEADER='"name.h"' -DSG_NAME=name -DSG_UPPER=NAME
 *           -DSG_CPU=... -DSG_BITS=16 -DSG_DIR=1,-1 -DSG_START=...,... -DSG_MOVE=...,...
 *           counts_driver.c BUILD/name.c -lm
 * Prints, every SG_EVERY steps, "k status tau_0 .. tau_n-1 | counts_0 .. | position_0 .." (torques
 * and the state's position estimates as the hex bits of their IEEE representation, the counter
 * values as 8 hex digits of the uint32_t passed in), then at the end
 *   "q q_0 .."            the final true positions (double bits),
 *   "travel t_0 .."       the state's travel counts (travel_hi x 2^24 + travel_lo as an int64_t, 16 hex digits, two's complement),
 *   "moved m_0 .."        the driver's own count of counts moved since homing (the same format),
 *   "wraps w_0 .."        how many times each axis's counter wrapped (decimal),
 *   "sizes c t"           sizeof the state's counts[0] and travel_hi[0].
 * Exit status 0 if every step returned OK, 1 otherwise.
 */
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include SG_HEADER

#define SG_CAT_(a, b) a##_##b
#define SG_CAT(a, b) SG_CAT_(a, b)
#define F(x) SG_CAT(SG_NAME, x)
#define U(x) SG_CAT(SG_UPPER, x)
#define N U(N_AXES)

#ifndef SG_STEPS
#define SG_STEPS 6000
#endif
#ifndef SG_MOVE_STEPS
#define SG_MOVE_STEPS 4000
#endif
#ifndef SG_EVERY
#define SG_EVERY 10
#endif
#ifndef SG_SUBSTEPS
#define SG_SUBSTEPS 4
#endif

typedef F(real) real_t;

static const double cpu[N] = {SG_CPU};
static const int32_t direction[N] = {SG_DIR};
static const uint32_t counter_start[N] = {SG_START};
static uint32_t counter_init[N];    /* the counter's value at count 0 */
static const double move[N] = {SG_MOVE};
static const double q_start[4] = {0.3, -0.2, 0.15, -0.05};

/* the counts must be handed over as uint32_t, and the state keeps its travel count in two 32-bit words */
typedef char sg_counts_are_uint32[(sizeof(((F(state) *)0)->counts[0]) == sizeof(uint32_t)) ? 1 : -1];
typedef char sg_travel_is_two_words[(sizeof(((F(state) *)0)->travel_hi[0]) == 4) ? 1 : -1];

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

/* floor(x) for |x| < 2^62 without libm: the conversion truncates toward zero */
static int64_t floor_to_int(double x)
{
    int64_t t = (int64_t)x;
    if ((double)t > x) {
        t -= 1;
    }
    return t;
}

/* the hardware counter: (init + direction x count) mod 2^SG_BITS */
static uint32_t counter_value(int i, int64_t count)
{
    const uint64_t mask = (SG_BITS >= 32) ? 0xFFFFFFFFull : ((1ull << SG_BITS) - 1ull);
    const uint64_t raw = (uint64_t)counter_init[i] + (uint64_t)(direction[i] > 0 ? count : -count);
    return (uint32_t)(raw & mask);
}

int main(void)
{
    static const double scale[4] = {1.2, 0.85, 1.3, 0.9};
    const double ts = (double)U(SAMPLE_TIME);
    const double h = ts / SG_SUBSTEPS;
    F(state) st;
    double q[N], w[N], inertia[N], q0[N];
    int64_t count0[N], moved[N];
    uint32_t counts[N], last[N];
    long wraps[N];
    real_t ref[N], dref[N], tau[N];
    int k, i, j, failed = 0;

    F(init)(&st);
    for (i = 0; i < N; i++) {
        q[i] = q_start[i % 4];
        q0[i] = q[i];
        w[i] = 0.0;
        inertia[i] = 1.0e-3 * scale[i % 4];
        count0[i] = floor_to_int(q[i] * cpu[i]);
        counter_init[i] = 0u;
        counter_init[i] = counter_start[i] - counter_value(i, count0[i]);   /* mod 2^32, masked below */
        last[i] = counter_value(i, count0[i]);
        if (last[i] != counter_start[i]) {
            printf("bad SG_START\n");
            return 2;
        }
        wraps[i] = 0;
        moved[i] = 0;
        /* homing: the current count's cell centre is the position */
        F(set_position)(&st, i, (real_t)(((double)count0[i] + 0.5) / cpu[i]));
    }
    for (k = 0; k < SG_STEPS; k++) {
        const double s = (k < SG_MOVE_STEPS) ? (double)k / SG_MOVE_STEPS : 1.0;
        const double duration = SG_MOVE_STEPS * ts;
        int status;
        for (i = 0; i < N; i++) {
            const int64_t c = floor_to_int(q[i] * cpu[i]);
            counts[i] = counter_value(i, c);
            /* a wrap: the raw value jumped by more than half the counter's range */
            if ((counts[i] > last[i] ? counts[i] - last[i] : last[i] - counts[i]) > (1ul << (SG_BITS - 1))) {
                wraps[i]++;
            }
            last[i] = counts[i];
            moved[i] = c - count0[i];
            ref[i] = (real_t)(q0[i] + move[i] * (3.0 * s * s - 2.0 * s * s * s));
            dref[i] = (real_t)((k < SG_MOVE_STEPS) ? move[i] * (6.0 * s - 6.0 * s * s) / duration : 0.0);
        }
        status = F(step_counts)(&st, counts, ref, dref, tau);
        failed |= status != U(OK);
        if (k % SG_EVERY == 0) {
            printf("%d %d", k, status);
            for (i = 0; i < N; i++) {
                printf(" ");
                print_bits(&tau[i], (unsigned)sizeof tau[i]);
            }
            printf(" |");
            for (i = 0; i < N; i++) {
                printf(" %08lx", (unsigned long)counts[i]);
            }
            printf(" |");
            for (i = 0; i < N; i++) {
                printf(" ");
                print_bits(&st.position[i], (unsigned)sizeof st.position[i]);
            }
            printf("\n");
        }
        for (i = 0; i < N; i++) {
            for (j = 0; j < SG_SUBSTEPS; j++) {
                const double acc = ((double)tau[i] - 2.0e-3 * w[i] - 0.01 * ((i % 2 == 0) ? 1.0 : -1.0)) / inertia[i];
                w[i] += h * acc;
                q[i] += h * w[i];
            }
        }
    }
    printf("q");
    for (i = 0; i < N; i++) {
        printf(" ");
        print_bits(&q[i], (unsigned)sizeof q[i]);
    }
    printf("\ntravel");
    for (i = 0; i < N; i++) {
        /* the driver's own 64-bit view of the state's two words: travel_hi x 2^24 + travel_lo */
        const int64_t travel = (int64_t)st.travel_hi[i] * 16777216 + (int64_t)st.travel_lo[i];
        printf(" ");
        print_bits(&travel, (unsigned)sizeof travel);
    }
    printf("\nmoved");
    for (i = 0; i < N; i++) {
        printf(" ");
        print_bits(&moved[i], (unsigned)sizeof moved[i]);
    }
    printf("\nwraps");
    for (i = 0; i < N; i++) {
        printf(" %ld", wraps[i]);
    }
    printf("\nsizes %u %u\n", (unsigned)sizeof st.counts[0], (unsigned)sizeof st.travel_hi[0]);
    return failed ? 1 : 0;
}
