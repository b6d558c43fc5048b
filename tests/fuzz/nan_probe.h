/* Forced into every translation unit of the fuzz build with `-include nan_probe.h -DNAN_PROBE`:
 * routes the generated step's fmin/fmax (the torque saturation) through probes that count NaN
 * arguments. fmin/fmax return the other argument when one is NaN, so a NaN computed inside the
 * step (0 * inf on a disabled axis, inf - inf) can leave the saturation as a finite, full-scale
 * torque that the step's final isfinite() check cannot see. fuzz_step.c defines the probes and
 * counts a status-0 step during which one saw a NaN as a failure ("masked NaN"). */
#ifndef SYNCGEN_FUZZ_NAN_PROBE_H
#define SYNCGEN_FUZZ_NAN_PROBE_H
#include <math.h>

extern long fuzz_minmax_nan;
double fuzz_fmax(double a, double b);
double fuzz_fmin(double a, double b);
float fuzz_fmaxf(float a, float b);
float fuzz_fminf(float a, float b);

#define fmax(a, b) fuzz_fmax((a), (b))
#define fmin(a, b) fuzz_fmin((a), (b))
#define fmaxf(a, b) fuzz_fmaxf((a), (b))
#define fminf(a, b) fuzz_fminf((a), (b))
#endif
