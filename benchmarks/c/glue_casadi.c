/* (b) CasADi's CodeGenerator output of d.step (glue_casadi_body.h has the wrapper). */
#include "cas_step.h"
#define CAS_FN step
#define CAS_IMPL cas
#include "glue_casadi_body.h"
