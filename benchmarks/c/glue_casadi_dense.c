/* (b0) CasADi's CodeGenerator output of the same law with its matrix products built dense
 *      (syncgen.synthesis.structure.dense(): CasADi without syncgen's structure), the function dstep
 *      (glue_casadi_body.h has the wrapper). */
#include "casd_step.h"
#define CAS_FN dstep
#define CAS_IMPL casd
#include "glue_casadi_body.h"
