/* activeseat reference runtime (C99), multichannel broadband FXLMS (fxlms-broadband-mc,
 * code 13). Layout: design/controllers/broadband_mc.py; the order of every floating-point
 * operation follows the numba kernel. Dispatched by as_step_multichannel. */
#include "activeseat_internal.h"

#include <math.h>

#define P_NERR 8
#define P_NCMD 9
#define S_COUNT 1
#define BM_NREF 10
#define BM_LW 11
#define BM_LS 12
#define BM_NORM 13
#define BM_MU 14
#define BM_KEEP 15
#define BM_LAMBDA 16
#define BM_FLOOR 17
#define BM_TAPS 18
#define ST_PX 2
#define ST_PF 3
#define ST_POW 4
#define ST_W 5

/* broadband_mc.py: _update */
static void update(double *state, const double *params, const double *errors, long n_err,
                   long n_cmd, long n_ref, long lw, long f_ring, long pf)
{
    double mu = params[BM_MU], keep = params[BM_KEEP];
    long j, r, k, i;
    if (params[BM_NORM] != 0.0) {
        mu = mu / (lw * state[ST_POW] + params[BM_FLOOR]);
    }
    for (j = 0; j < n_cmd; j++) {
        for (r = 0; r < n_ref; r++) {
            long w0 = ST_W + (j * n_ref + r) * lw, m = pf;
            for (k = 0; k < lw; k++) {
                double g = 0.0;
                for (i = 0; i < n_err; i++) {
                    g += errors[i] * state[f_ring + ((i * n_cmd + j) * n_ref + r) * lw + m];
                }
                state[w0 + k] = keep * state[w0 + k] - mu * g;
                m -= 1;
                if (m < 0) {
                    m = lw - 1;
                }
            }
        }
    }
}

/* broadband_mc.py: broadband_mc_kernel */
void as_broadband_mc_step(double *state, const double *params, const double *errors,
                          const double *reference, double *commands_out)
{
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD];
    long n_ref = (long)params[BM_NREF], lw = (long)params[BM_LW], ls = (long)params[BM_LS];
    long nx = lw > ls ? lw : ls, x_ring = ST_W + n_cmd * n_ref * lw, f_ring = x_ring + n_ref * nx;
    long px, pf, i, j, r, k, m;
    double power = 0.0, lam;
    int ok = 1;
    state[S_COUNT] += 1.0;
    for (i = 0; i < n_err; i++) {
        if (!as_error_ok(params, errors[i])) {
            ok = 0;
            break;
        }
    }
    px = (long)state[ST_PX] + 1;
    if (px >= nx) {
        px = 0;
    }
    state[ST_PX] = (double)px;
    for (r = 0; r < n_ref; r++) {
        double x = reference[r];
        if (!(fabs(x) < INFINITY)) {
            x = 0.0;
            ok = 0;
        }
        state[x_ring + r * nx + px] = x;
    }
    if (!ok) {
        as_trip(state, params, ST_W, x_ring);
    }
    pf = (long)state[ST_PF] + 1;
    if (pf >= lw) {
        pf = 0;
    }
    state[ST_PF] = (double)pf;
    for (i = 0; i < n_err; i++) {
        for (j = 0; j < n_cmd; j++) {
            long t0 = BM_TAPS + (i * n_cmd + j) * ls;
            for (r = 0; r < n_ref; r++) {
                double xf = 0.0;
                m = px;
                for (k = 0; k < ls; k++) {
                    xf += params[t0 + k] * state[x_ring + r * nx + m];
                    m -= 1;
                    if (m < 0) {
                        m = nx - 1;
                    }
                }
                state[f_ring + ((i * n_cmd + j) * n_ref + r) * lw + pf] = xf;
                power += xf * xf;
            }
        }
    }
    lam = params[BM_LAMBDA];
    state[ST_POW] = lam * state[ST_POW] + (1.0 - lam) * power;
    if (ok) {
        update(state, params, errors, n_err, n_cmd, n_ref, lw, f_ring, pf);
    }
    for (j = 0; j < n_cmd; j++) {
        double y = 0.0;
        for (r = 0; r < n_ref; r++) {
            long w0 = ST_W + (j * n_ref + r) * lw;
            m = px;
            for (k = 0; k < lw; k++) {
                y += state[w0 + k] * state[x_ring + r * nx + m];
                m -= 1;
                if (m < 0) {
                    m = nx - 1;
                }
            }
        }
        commands_out[j] = y;
    }
    if (as_weights_bad(state, params, ST_W, x_ring)) {
        as_trip(state, params, ST_W, x_ring);
        for (j = 0; j < n_cmd; j++) {
            commands_out[j] = 0.0;
        }
        return;
    }
    for (j = 0; j < n_cmd; j++) {
        commands_out[j] = as_clip(params, commands_out[j]);
    }
}
