/* activeseat reference runtime (C99), multichannel LQG (lqg-mc, code 14). Layout:
 * design/controllers/lqg_mc.py; the order of every floating-point operation follows the numba
 * kernel. Dispatched by as_step_multichannel. */
#include "activeseat_internal.h"

#include <math.h>

#define P_NERR 8
#define P_NCMD 9
#define S_COUNT 1
#define LQ_N 10
#define LQ_A 11
#define ST_XP 2

void as_lqg_mc_step(double *state, const double *params, const double *errors,
                    double *commands_out)
{
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD], n = (long)params[LQ_N];
    long b0 = LQ_A + n * n, c0 = b0 + n * n_cmd, m0 = c0 + n_err * n, k0 = m0 + n * n_err;
    long xp = ST_XP, xf = ST_XP + n, i, j, q, r;
    int ok = 1;
    state[S_COUNT] += 1.0;
    for (r = 0; r < n_err; r++) {
        if (!as_error_ok(params, errors[r])) {
            ok = 0;
            break;
        }
    }
    if (!ok) {
        as_trip(state, params, xp, xp + n);
    }
    for (i = 0; i < n; i++) {
        state[xf + i] = state[xp + i];
    }
    if (ok) {
        for (r = 0; r < n_err; r++) {
            double innovation = errors[r];
            for (i = 0; i < n; i++) {
                innovation -= params[c0 + r * n + i] * state[xp + i];
            }
            for (i = 0; i < n; i++) {
                state[xf + i] += params[m0 + i * n_err + r] * innovation;
            }
        }
    }
    for (j = 0; j < n_cmd; j++) {
        double u = 0.0;
        for (i = 0; i < n; i++) {
            u -= params[k0 + j * n + i] * state[xf + i];
        }
        commands_out[j] = as_clip(params, u);
    }
    for (i = 0; i < n; i++) {
        double acc = 0.0;
        long row = LQ_A + i * n;
        for (j = 0; j < n_cmd; j++) {
            acc += params[b0 + i * n_cmd + j] * commands_out[j];
        }
        for (q = 0; q < n; q++) {
            acc += params[row + q] * state[xf + q];
        }
        state[xp + i] = acc;
    }
    if (as_weights_bad(state, params, xp, xp + n)) {
        as_trip(state, params, xp, xf + n);
        for (j = 0; j < n_cmd; j++) {
            commands_out[j] = 0.0;
        }
    }
}
