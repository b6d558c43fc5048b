/* (c) The same control law written by hand the straightforward way: dense n x n matrices as
 * arrays and loops over them, no structure exploited. dense_params.h (written by run.py from the
 * design) holds the numbers: nominal inertia A, the error map G, A G^-1, G A^-1, T and lambda T^-1,
 * the loops' C, K and discrete observer gains, the torque limits.
 *
 * Per sample (../../docs and ../../../shared/DESIGN.md, "The control law, derived"):
 *   DOB           tauhat = xi_d - g_d a dq           (0 until started), xi_d = tauhat + g_d a dq
 *   error map     e_z = G (q - ref), de_z = G (dq - dref)
 *   sigma         sigma = C e_z + de_z
 *   observer      fhat = xi_z - g_z sigma            (0 until started), xi_z = fhat + g_z sigma
 *   linear law    f = fhat - K sigma
 *   torque        tau = sat(en * (A G^-1) f + tauhat)
 *   updates       xi_z' = xi_z + Ts g_z (G A^-1 (tau - tauhat) - xi_z + g_z sigma)
 *                 xi_d' = xi_d + Ts g_d (tau - xi_d + g_d a dq)
 * coupled_control: a tracking loop (G = I, f_q) and a sync loop (e_s = T e, f_s), with
 *   tau = sat(a en f_q + a lambda T^-1 f_s + tauhat); the sync observer is fed f_s, the tracking
 *   observer (tau - tauhat) / a (formulation neutral_free) or (tau - tauhat) / a - lambda T^-1 f_s
 *   (formulation paper, D_CC_PAPER).
 */
#include "bench_common.h"
#include "dense_params.h"

static breal x[BNX], started[BNX], en[BN];

BENCH_STATE_ACCESS(dense, x, started, en)

static void matvec(const breal M[BN][BN], const breal *v, breal *out)
{
    int i, j;
    for (i = 0; i < BN; i++) {
        breal s = (breal)0;
        for (j = 0; j < BN; j++) {
            s += M[i][j] * v[j];
        }
        out[i] = s;
    }
}

static breal saturate(breal t, breal limit)
{
    if (t > limit) {
        return limit;
    }
    if (t < -limit) {
        return -limit;
    }
    return t;
}

int bench_dense_step(const breal *q, const breal *dq, const breal *ref, const breal *dref, breal *tau)
{
    breal e[BN], de[BN], tauhat[BN], xid[BN];
    breal sigma[BN], xi[BN], f[BN], u[BN];
#if D_COUPLED_CONTROL
    breal es[BN], des[BN], sigma_s[BN], xi_s[BN], f_s[BN], acc_s[BN];
#else
    breal ez[BN], dez[BN], fa[BN];
#endif
    int i;

    /* disturbance observer */
    for (i = 0; i < BN; i++) {
        const breal gaw = D_GD[i] * D_A[i] * dq[i];
        tauhat[i] = started[i] != (breal)0 ? x[i] - gaw : (breal)0;
        xid[i] = tauhat[i] + gaw;
        e[i] = q[i] - ref[i];
        de[i] = dq[i] - dref[i];
    }

#if D_COUPLED_CONTROL
    /* tracking loop, G = I */
    for (i = 0; i < BN; i++) {
        breal fhat;
        sigma[i] = D_C[i] * e[i] + de[i];
        fhat = started[BN + i] != (breal)0 ? x[BN + i] - D_G_Z[i] * sigma[i] : (breal)0;
        xi[i] = fhat + D_G_Z[i] * sigma[i];
        f[i] = fhat - D_K[i] * sigma[i];
    }
    /* sync loop on e_s = T e */
    matvec(D_T, e, es);
    matvec(D_T, de, des);
    for (i = 0; i < BN; i++) {
        breal fhat;
        sigma_s[i] = D_C_S[i] * es[i] + des[i];
        fhat = started[2 * BN + i] != (breal)0 ? x[2 * BN + i] - D_G_S[i] * sigma_s[i] : (breal)0;
        xi_s[i] = fhat + D_G_S[i] * sigma_s[i];
        f_s[i] = fhat - D_K_S[i] * sigma_s[i];
    }
    matvec(D_LTINV, f_s, acc_s);                      /* lambda T^-1 f_s */
    for (i = 0; i < BN; i++) {
        tau[i] = saturate(D_A[i] * (en[i] * f[i]) + D_A[i] * acc_s[i] + tauhat[i], D_LIMIT[i]);
#if D_CC_PAPER
        u[i] = (tau[i] - tauhat[i]) / D_A[i] - acc_s[i];    /* applied tracking acceleration */
#else
        u[i] = (tau[i] - tauhat[i]) / D_A[i];               /* the whole applied acceleration */
#endif
    }
    for (i = 0; i < BN; i++) {
        x[BN + i] = xi[i] + D_TSG_Z[i] * (u[i] - xi[i] + D_G_Z[i] * sigma[i]);
        x[2 * BN + i] = xi_s[i] + D_TSG_S[i] * (f_s[i] - xi_s[i] + D_G_S[i] * sigma_s[i]);
        x[i] = xid[i] + D_TSG_D[i] * (tau[i] - xid[i] + D_GD[i] * D_A[i] * dq[i]);
    }
    for (i = 0; i < BNX; i++) {
        started[i] = (breal)1;
    }
#else
    /* the loop on e_z = G e */
    matvec(D_G, e, ez);
    matvec(D_G, de, dez);
    for (i = 0; i < BN; i++) {
        breal fhat;
        sigma[i] = D_C[i] * ez[i] + dez[i];
        fhat = started[BN + i] != (breal)0 ? x[BN + i] - D_G_Z[i] * sigma[i] : (breal)0;
        xi[i] = fhat + D_G_Z[i] * sigma[i];
        f[i] = fhat - D_K[i] * sigma[i];
    }
    matvec(D_M, f, u);                                /* A G^-1 f */
    for (i = 0; i < BN; i++) {
        tau[i] = saturate(en[i] * u[i] + tauhat[i], D_LIMIT[i]);
        u[i] = tau[i] - tauhat[i];
    }
    matvec(D_GAINV, u, fa);                           /* applied f_z = G A^-1 (tau - tauhat) */
    for (i = 0; i < BN; i++) {
        x[BN + i] = xi[i] + D_TSG_Z[i] * (fa[i] - xi[i] + D_G_Z[i] * sigma[i]);
        x[i] = xid[i] + D_TSG_D[i] * (tau[i] - xid[i] + D_GD[i] * D_A[i] * dq[i]);
    }
    for (i = 0; i < BNX; i++) {
        started[i] = (breal)1;
    }
#endif
    return 0;
}
