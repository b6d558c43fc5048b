/* Independent black-box client of a generated task-space controller: a 2-link planar arm of its
 * own (forward kinematics written here, not syncgen's), its own plant (true inertia off by
 * +25% / -20%, viscous and Coulomb friction, load; 10 semi-implicit Euler substeps per sample,
 * torque held), and an end-effector circle. Prints one JSON line; exit 0 when the end effector
 * stays within TOL of the circle after the transient and the step never fails.
 * Build: cc -std=c99 ... -DHDR='"arm.h"' -DPFX=arm -DUPFX=ARM task_client.c arm.c -lm */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include HDR

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define F(x) CAT(PFX, x)
#define N CAT(UPFX, N_AXES)
#define TS CAT(UPFX, SAMPLE_TIME)

static void fk(const double q[2], double p[2], double l1, double l2)
{
    p[0] = l1 * cos(q[0]) + l2 * cos(q[0] + q[1]);
    p[1] = l1 * sin(q[0]) + l2 * sin(q[0] + q[1]);
}

int main(int argc, char **argv)
{
    const double l1 = 0.3, l2 = 0.25, radius = 0.05, freq = 0.5, cx = 0.35, cy = 0.25;
    const double inertia[2] = {2.0e-3 * 1.25, 1.0e-3 * 0.8}, load[2] = {0.03, -0.02};
    const double duration = argc > 1 ? atof(argv[1]) : 4.0, settle = argc > 2 ? atof(argv[2]) : 2.0;
    const double tol = argc > 3 ? atof(argv[3]) : 1e-4;
    double q[2] = {0.2, 1.4}, w[2] = {0.0, 0.0}, worst = 0.0, max_tau = 0.0;
    long k, steps = (long)(duration / (double)TS + 0.5), failures = 0;
    F(state) s;
    F(init)(&s);
    for (k = 0; k <= steps; k++) {
        const double t = (double)k * (double)TS, om = 6.283185307179586 * freq;
        F(real) cq[2], cdq[2], ref[2], dref[2], tau[2];
        double p[2];
        int i, j, rc;
        ref[0] = (F(real))(cx + radius * cos(om * t));
        ref[1] = (F(real))(cy + radius * sin(om * t));
        dref[0] = (F(real))(-radius * om * sin(om * t));
        dref[1] = (F(real))(radius * om * cos(om * t));
        for (i = 0; i < 2; i++) { cq[i] = (F(real))q[i]; cdq[i] = (F(real))w[i]; }
        rc = F(step)(&s, cq, cdq, ref, dref, tau);
        if (rc != 0) failures++;
        fk(q, p, l1, l2);
        if (t >= settle) {
            double e = hypot(p[0] - (double)ref[0], p[1] - (double)ref[1]);
            if (e > worst) worst = e;
        }
        for (j = 0; j < 10; j++) {                       /* semi-implicit Euler, torque held */
            const double h = (double)TS / 10.0;
            for (i = 0; i < 2; i++) {
                double f = (double)tau[i] - 1e-3 * w[i] - 0.005 * tanh(w[i] / 0.005) - load[i];
                w[i] += h * f / inertia[i];
                q[i] += h * w[i];
            }
        }
        for (i = 0; i < 2; i++) if (fabs((double)tau[i]) > max_tau) max_tau = fabs((double)tau[i]);
    }
    printf("{\"steps\": %ld, \"failures\": %ld, \"worst_task_error\": %.6g, \"max_abs_tau\": %.6g}\n",
           steps + 1, failures, worst, max_tau);
    return (failures == 0 && worst < tol && isfinite(q[0] + q[1])) ? 0 : 1;
}
