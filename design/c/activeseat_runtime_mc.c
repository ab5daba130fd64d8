/* activeseat reference runtime (C99), multichannel kinds: fxlms-mc (code 11) and
 * fxlms-mc-online (code 12); fxlms-broadband-mc (13) is in activeseat_runtime_mc_broadband.c,
 * lqg-mc (14) in activeseat_runtime_mc_lqg.c. Layouts: design/controllers/fxlms_mc_kernel.py, online_mc.py and
 * the multi-input FBLMS of sysid/adaptive_multi.py; the order of every floating-point operation
 * follows the numba kernels. See activeseat_runtime.h. */
#include "activeseat_runtime.h"
#include "activeseat_internal.h"
#include "activeseat_kinds.h"

#include <math.h>

#define P_KIND 0
#define P_FS 2
#define P_UMAX 3
#define P_NERR 8
#define P_NCMD 9
#define S_EVENTS 0
#define S_COUNT 1
#define MC_M 10
#define MC_L 11
#define MC_MODE 12
#define MC_RULE 13
#define MC_REG 14
#define MC_FLOOR 15
#define MC_CH 18
#define ST_F0 2
#define ST_VERSION 3
#define ST_W 4
#define RESYNC_SAMPLES 128.0
#define ANTI_WINDUP_GAIN 0.01
#define FB_HEADER 4
#define FB_DIVERGED_LEVEL 1e100

static const double TWO_PI = 6.283185307179586;

/* fxlms_mc_kernel.py: _cmul_into, _caxpy */
static void cmul_into(double *state, long k, double qr, double qi)
{
    double xr = state[k], xi = state[k + 1];
    state[k] = xr * qr - xi * qi;
    state[k + 1] = xr * qi + xi * qr;
}

static void caxpy(double *state, long k, long src, double fr, double fi)
{
    double sr = state[src], si = state[src + 1];
    state[k] -= fr * sr - fi * si;
    state[k + 1] -= fr * si + fi * sr;
}

/* fxlms_mc_kernel.py: _solve_newton (Gauss-Jordan on the refresh scratch at sc) */
static void solve_newton(double *state, long sc, long n_err, long n_cmd, double delta)
{
    long p = n_err * n_cmd, g0 = sc + 4 * p, x0 = g0 + 2 * n_cmd * n_cmd, r, q, i, j, c;
    for (r = 0; r < n_cmd; r++) {
        for (q = 0; q < n_cmd; q++) {
            double gr = 0.0, gi = 0.0;
            for (i = 0; i < n_err; i++) {
                double ar = state[sc + 2 * (i * n_cmd + r)];
                double ai = state[sc + 2 * (i * n_cmd + r) + 1];
                double br = state[sc + 2 * (i * n_cmd + q)];
                double bi = state[sc + 2 * (i * n_cmd + q) + 1];
                gr += ar * br + ai * bi;
                gi += ar * bi - ai * br;
            }
            if (r == q) {
                gr += delta;
            }
            state[g0 + 2 * (r * n_cmd + q)] = gr;
            state[g0 + 2 * (r * n_cmd + q) + 1] = gi;
        }
        for (i = 0; i < n_err; i++) {
            state[x0 + 2 * (r * n_err + i)] = state[sc + 2 * (i * n_cmd + r)];
            state[x0 + 2 * (r * n_err + i) + 1] = -state[sc + 2 * (i * n_cmd + r) + 1];
        }
    }
    for (c = 0; c < n_cmd; c++) {
        double pr = state[g0 + 2 * (c * n_cmd + c)], pi = state[g0 + 2 * (c * n_cmd + c) + 1];
        double den = pr * pr + pi * pi, qr = pr / den, qi = -pi / den;
        for (q = 0; q < n_cmd; q++) {
            cmul_into(state, g0 + 2 * (c * n_cmd + q), qr, qi);
        }
        for (i = 0; i < n_err; i++) {
            cmul_into(state, x0 + 2 * (c * n_err + i), qr, qi);
        }
        for (r = 0; r < n_cmd; r++) {
            double fr, fi;
            if (r == c) {
                continue;
            }
            fr = state[g0 + 2 * (r * n_cmd + c)];
            fi = state[g0 + 2 * (r * n_cmd + c) + 1];
            for (q = 0; q < n_cmd; q++) {
                caxpy(state, g0 + 2 * (r * n_cmd + q), g0 + 2 * (c * n_cmd + q), fr, fi);
            }
            for (i = 0; i < n_err; i++) {
                caxpy(state, x0 + 2 * (r * n_err + i), x0 + 2 * (c * n_err + i), fr, fi);
            }
        }
    }
    for (i = 0; i < n_err; i++) {
        for (j = 0; j < n_cmd; j++) {
            state[sc + 2 * (i * n_cmd + j)] = state[x0 + 2 * (j * n_err + i)];
            state[sc + 2 * (i * n_cmd + j) + 1] = -state[x0 + 2 * (j * n_err + i) + 1];
        }
    }
}

/* fxlms_mc_kernel.py: _refresh */
static void mc_refresh(double *state, const double *params, const double *taps, long t0,
                       long m, double f, long tb, long sc)
{
    double fs = params[P_FS];
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD];
    long n_taps = (long)params[MC_L], p = n_err * n_cmd;
    long s0 = MC_CH + 3 * (long)params[MC_M], q, k;
    double w = TWO_PI * f / fs, cw = cos(w), sw = sin(w), ck = 1.0, sk = 0.0;
    double trace = 0.0, trace0 = 0.0, big, rule, mu;
    for (q = 0; q < 4 * p; q++) {
        state[sc + q] = 0.0;
    }
    for (k = 0; k < n_taps; k++) {
        double nc;
        for (q = 0; q < p; q++) {
            double h = taps[t0 + q * n_taps + k], h0 = params[s0 + q * n_taps + k];
            state[sc + 2 * q] += h * ck;
            state[sc + 2 * q + 1] -= h * sk;
            state[sc + 2 * p + 2 * q] += h0 * ck;
            state[sc + 2 * p + 2 * q + 1] -= h0 * sk;
        }
        nc = ck * cw - sk * sw;
        sk = sk * cw + ck * sw;
        ck = nc;
    }
    for (q = 0; q < p; q++) {
        double a = state[sc + 2 * q], b = state[sc + 2 * q + 1];
        double a0 = state[sc + 2 * p + 2 * q], b0 = state[sc + 2 * p + 2 * q + 1];
        trace += a * a + b * b;
        trace0 += a0 * a0 + b0 * b0;
    }
    big = trace > trace0 ? trace : trace0;
    rule = params[MC_RULE];
    mu = params[MC_CH + 3 * m + 1];
    if (rule == 1.0) {
        mu = mu / (big + params[MC_FLOOR]);
    } else if (rule == 2.0) {
        solve_newton(state, sc, n_err, n_cmd, params[MC_REG] * big + params[MC_FLOOR]);
    }
    for (q = 0; q < 2 * p; q++) {
        state[tb + 8 + q] = state[sc + q];
    }
    state[tb + 3] = cw;
    state[tb + 4] = sw;
    state[tb + 5] = f / fs;
    state[tb + 6] = f;
    state[tb + 7] = mu;
}

/* fxlms_mc_kernel.py: mc_narrowband_step */
static void mc_narrowband_step(double *state, const double *params, const double *taps,
                               long t0, double version, const double *errors,
                               double frequency_hz, int update, double *y_out)
{
    double fs = params[P_FS], f0, nyquist = 0.5 * fs;
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD];
    long m_count = (long)params[MC_M], block = 8 + 2 * n_err * n_cmd;
    long b0 = ST_W + 2 * m_count * n_cmd, sc = b0 + m_count * block, m, i, j;
    int harmonics = params[MC_MODE] != 0.0, stale, resync;
    if (harmonics && frequency_hz > 0.0 && frequency_hz < INFINITY) {
        state[ST_F0] = frequency_hz;
    }
    f0 = state[ST_F0];
    stale = version != state[ST_VERSION];
    resync = fmod(state[S_COUNT], RESYNC_SAMPLES) == 0.0;
    for (j = 0; j < n_cmd; j++) {
        y_out[j] = 0.0;
    }
    for (m = 0; m < m_count; m++) {
        long pb = MC_CH + 3 * m, tb = b0 + m * block;
        double f = harmonics ? params[pb] * f0 : params[pb];
        double phase, s, c, mu, keep, cd, sd;
        int fresh;
        if (!(f > 0.0 && f < nyquist)) {
            continue;
        }
        fresh = stale || f != state[tb + 6];
        if (fresh) {
            mc_refresh(state, params, taps, t0, m, f, tb, sc);
        }
        phase = state[tb];
        if (fresh || resync) {
            s = sin(TWO_PI * phase);
            c = cos(TWO_PI * phase);
        } else {
            s = state[tb + 1];
            c = state[tb + 2];
        }
        mu = state[tb + 7];
        keep = params[pb + 2];
        for (j = 0; j < n_cmd; j++) {
            long wi = ST_W + 2 * (m * n_cmd + j);
            double w_s = state[wi], w_c = state[wi + 1];
            if (update) {
                double gs = 0.0, gc = 0.0;
                for (i = 0; i < n_err; i++) {
                    long fb = tb + 8 + 2 * (i * n_cmd + j);
                    double a = state[fb], b = state[fb + 1];
                    gs += errors[i] * (a * s + b * c);
                    gc += errors[i] * (a * c - b * s);
                }
                w_s = keep * w_s - mu * gs;
                w_c = keep * w_c - mu * gc;
                state[wi] = w_s;
                state[wi + 1] = w_c;
            }
            y_out[j] += w_s * s + w_c * c;
        }
        cd = state[tb + 3];
        sd = state[tb + 4];
        state[tb + 1] = s * cd + c * sd;
        state[tb + 2] = c * cd - s * sd;
        phase += state[tb + 5];
        if (phase >= 1.0) {
            phase -= 1.0;
        }
        state[tb] = phase;
    }
    state[ST_VERSION] = version;
}

static int errors_ok(const double *params, const double *errors)
{
    long i, n_err = (long)params[P_NERR];
    for (i = 0; i < n_err; i++) {
        if (!as_error_ok(params, errors[i])) {
            return 0;
        }
    }
    return 1;
}

/* fxlms_mc_kernel.py: limit_outputs (per actuator anti-windup, then the clip) */
static void limit_outputs(double *state, const double *params, double *y_out)
{
    long n_cmd = (long)params[P_NCMD], m_count = (long)params[MC_M], j, m;
    double limit = params[P_UMAX];
    for (j = 0; j < n_cmd; j++) {
        double size = fabs(y_out[j]);
        if (size > limit && size < INFINITY) {
            double shrink = 1.0 - ANTI_WINDUP_GAIN * (size - limit) / size;
            for (m = 0; m < m_count; m++) {
                long wi = ST_W + 2 * (m * n_cmd + j);
                state[wi] *= shrink;
                state[wi + 1] *= shrink;
            }
        }
        y_out[j] = as_clip(params, y_out[j]);
    }
}

static void fxlms_mc_step(double *state, const double *params, const double *errors,
                          double frequency_hz, double *commands_out)
{
    long n_cmd = (long)params[P_NCMD], m_count = (long)params[MC_M], j;
    long lo = ST_W, hi = ST_W + 2 * m_count * n_cmd;
    int ok;
    state[S_COUNT] += 1.0;
    ok = errors_ok(params, errors);
    if (!ok) {
        as_trip(state, params, lo, hi);
    }
    mc_narrowband_step(state, params, params, MC_CH + 3 * m_count, 0.0, errors, frequency_hz,
                       ok, commands_out);
    if (as_weights_bad(state, params, lo, hi)) {
        as_trip(state, params, lo, hi);
        for (j = 0; j < n_cmd; j++) {
            commands_out[j] = 0.0;
        }
        return;
    }
    limit_outputs(state, params, commands_out);
}

/* sysid/adaptive_multi.py: _mfblms_errors */
static void mfblms_errors(double *st, long n_taps, long n_in, long n_out)
{
    long x0 = FB_HEADER + n_out * n_in * n_taps, e0 = x0 + 2 * n_taps * n_in, i, t, j, k;
    double biggest = 0.0;
    for (i = 0; i < n_out; i++) {
        for (t = 0; t < n_taps; t++) {
            double y = 0.0, e;
            for (j = 0; j < n_in; j++) {
                long w = FB_HEADER + (i * n_in + j) * n_taps;
                long cur = x0 + 2 * n_taps * j + n_taps + t;
                for (k = 0; k < n_taps; k++) {
                    y += st[w + k] * st[cur - k];
                }
            }
            e = st[e0 + n_taps * i + t] - y;
            st[e0 + n_taps * i + t] = e;
            if (!(fabs(e) < FB_DIVERGED_LEVEL)) {
                st[2] = 1.0;
            } else if (fabs(e) > biggest) {
                biggest = fabs(e);
            }
        }
    }
    st[3] = biggest;
}

/* sysid/adaptive_multi.py: _mfblms_update. work: (2 n_in + 4) * 2L doubles. */
static void mfblms_update(double *st, const double *fp, double *work)
{
    long n_taps = (long)fp[0], n_in = (long)fp[5], n_out = (long)fp[6], n = 2 * n_taps;
    double mu0 = fp[1], beta = fp[2], c = fp[3], eps = fp[4];
    long x0 = FB_HEADER + n_out * n_in * n_taps, e0 = x0 + 2 * n_taps * n_in;
    long px0 = e0 + n_taps * n_out, pe0 = px0 + (n_taps + 1) * n_in, i, j, b, k;
    double *er = work + 2 * n * n_in, *ei = er + n, *gr = ei + n, *gi = gr + n;
    int first = st[1] == 0.0;
    for (j = 0; j < n_in; j++) {
        double *xr = work + 2 * n * j, *xi = xr + n;
        for (k = 0; k < n; k++) {
            xr[k] = st[x0 + 2 * n_taps * j + k];
            xi[k] = 0.0;
        }
        as_fft(xr, xi, n, -1);
        for (b = 0; b <= n_taps; b++) {
            double px = xr[b] * xr[b] + xi[b] * xi[b];
            long slot = px0 + (n_taps + 1) * j + b;
            st[slot] = first ? px : beta * st[slot] + (1.0 - beta) * px;
        }
    }
    for (i = 0; i < n_out; i++) {
        for (k = 0; k < n; k++) {
            er[k] = k < n_taps ? 0.0 : st[e0 + n_taps * i + k - n_taps];
            ei[k] = 0.0;
        }
        as_fft(er, ei, n, -1);
        for (b = 0; b <= n_taps; b++) {
            double pe = er[b] * er[b] + ei[b] * ei[b];
            long slot = pe0 + (n_taps + 1) * i + b;
            st[slot] = first ? pe : beta * st[slot] + (1.0 - beta) * pe;
        }
        for (j = 0; j < n_in; j++) {
            const double *xr = work + 2 * n * j, *xi = xr + n;
            long w = FB_HEADER + (i * n_in + j) * n_taps;
            for (b = 0; b <= n_taps; b++) {
                double mu_b = mu0 / (st[px0 + (n_taps + 1) * j + b]
                                     + c * st[pe0 + (n_taps + 1) * i + b] + eps);
                double a = mu_b * xr[b], bb = mu_b * (-xi[b]);
                gr[b] = a * er[b] - bb * ei[b];
                gi[b] = a * ei[b] + bb * er[b];
            }
            as_hermitian(gr, gi, n);
            as_fft(gr, gi, n, 1);
            for (k = 0; k < n_taps; k++) {
                st[w + k] += gr[k] / (double)n;
            }
        }
    }
    st[1] += 1.0;
}

/* sysid/adaptive_multi.py: mfblms_push_deferred */
static void mfblms_push_deferred(double *st, const double *fp, const double *x,
                                 const double *d, double *work)
{
    long n_taps = (long)fp[0], n_in = (long)fp[5], n_out = (long)fp[6], i, j, k;
    long x0 = FB_HEADER + n_out * n_in * n_taps, e0 = x0 + 2 * n_taps * n_in;
    long pos = (long)st[0];
    for (j = 0; j < n_in; j++) {
        st[x0 + 2 * n_taps * j + n_taps + pos] = x[j];
    }
    for (i = 0; i < n_out; i++) {
        st[e0 + n_taps * i + pos] = d[i];
    }
    pos += 1;
    if (pos == n_taps) {
        pos = 0;
        if (st[2] == 0.0) {
            mfblms_errors(st, n_taps, n_in, n_out);
        }
        if (st[2] == 0.0) {
            mfblms_update(st, fp, work);
        }
        for (j = 0; j < n_in; j++) {
            for (k = 0; k < n_taps; k++) {
                st[x0 + 2 * n_taps * j + k] = st[x0 + 2 * n_taps * j + n_taps + k];
            }
        }
    }
    st[0] = (double)pos;
}

/* design/controllers/online_mc.py: online_mc_kernel */
static void online_mc_step(double *state, const double *params, const double *errors,
                           double frequency_hz, double *commands_out, double *work)
{
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD];
    long m_count = (long)params[MC_M], n_taps = (long)params[MC_L], p = n_err * n_cmd;
    long t_init = MC_CH + 3 * m_count, x_off = t_init + p * n_taps;
    long y_off = ST_W + 2 * m_count * n_cmd + m_count * (8 + 2 * p) + 6 * p + 2 * n_cmd * n_cmd;
    long lo = ST_W, hi = ST_W + 2 * m_count * n_cmd;
    long v0 = y_off + 2 * n_cmd, d0 = y_off + 3 * n_cmd, f_state = d0 + n_err, taps0, i, j, k;
    int ok, bad;
    double version;
    state[S_COUNT] += 1.0;
    ok = errors_ok(params, errors);
    if (!ok) {
        as_trip(state, params, lo, hi);
    }
    for (j = 0; j < n_cmd; j++) {
        state[v0 + j] = params[x_off] * (2.0 * as_next_uniform(state, y_off + 2 * j) - 1.0);
    }
    for (i = 0; i < n_err; i++) {
        state[d0 + i] = ok ? errors[i] : 0.0;
    }
    mfblms_push_deferred(state + f_state, params + x_off + 2, state + v0, state + d0, work);
    taps0 = f_state + FB_HEADER;
    bad = state[f_state + 2] != 0.0;
    if (state[f_state + 1] != state[ST_VERSION]) {
        for (k = 0; k < p * n_taps; k++) {
            if (!(fabs(state[taps0 + k]) < INFINITY)) {
                bad = 1;
            }
        }
    }
    if (bad) {
        state[S_EVENTS] += 1.0;
        for (k = 0; k < p * n_taps; k++) {
            state[taps0 + k] = params[t_init + k];
        }
        state[f_state + 2] = 0.0;
    }
    version = state[f_state + 1];
    if (bad) {
        version = -1.0 - state[S_EVENTS];
    }
    mc_narrowband_step(state, params, state, taps0, version, errors, frequency_hz, ok,
                       commands_out);
    if (as_weights_bad(state, params, lo, hi)) {
        as_trip(state, params, lo, hi);
        for (j = 0; j < n_cmd; j++) {
            commands_out[j] = as_clip(params, state[v0 + j]);
        }
        return;
    }
    for (j = 0; j < n_cmd; j++) {
        commands_out[j] += state[v0 + j];
    }
    limit_outputs(state, params, commands_out);
}

size_t as_work_length_multichannel(const double *params)
{
    if ((long)params[P_KIND] == AS_KIND_FXLMS_MC_ONLINE) {
        return (size_t)((2.0 * params[P_NCMD] + 4.0) * 2.0 * params[MC_L]);
    }
    return 1;
}

void as_step_multichannel(double *state, const double *params, const double *errors,
                          const double *reference, double frequency_hz, double *commands_out,
                          double *work)
{
    long kind = (long)params[P_KIND];
    if (kind == AS_KIND_FXLMS_BROADBAND_MC) {
        as_broadband_mc_step(state, params, errors, reference, commands_out);
        return;
    }
    if (kind == AS_KIND_LQG_MC) {
        as_lqg_mc_step(state, params, errors, commands_out);
        return;
    }
    if (kind == AS_KIND_FXLMS_MC) {
        fxlms_mc_step(state, params, errors, frequency_hz, commands_out);
        return;
    }
    if (kind == AS_KIND_FXLMS_MC_ONLINE) {
        online_mc_step(state, params, errors, frequency_hz, commands_out, work);
        return;
    }
    state[S_EVENTS] += 1.0;
}
