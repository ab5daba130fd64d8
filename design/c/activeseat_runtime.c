/* activeseat reference runtime (C99), every controller kind in one source: see
 * activeseat_runtime.h. */
#include "activeseat_runtime.h"
#include "activeseat_kinds.h"

#include <math.h>
#include <stdint.h>

/* params header (design/controllers/common.py) */
#define P_KIND 0
#define P_FS 2
#define P_UMAX 3
#define P_EMAX 4
#define P_WMAX 5
#define P_SHRINK 6
#define S_EVENTS 0
#define S_COUNT 1
/* narrow-band block (design/controllers/fxlms.py) */
#define NB_M 8
#define NB_L 9
#define NB_MODE 10
#define NB_NORM 11
#define NB_FLOOR 12
#define NB_CH 14
#define ST_F0 2
#define ST_VERSION 3
#define ST_PH 4
#define RESYNC_SAMPLES 128.0
#define ANTI_WINDUP_GAIN 0.01
/* broadband block (design/controllers/broadband.py, weighting.py) */
#define BB_LW 8
#define BB_LS 9
#define BB_NORM 10
#define BB_MU 11
#define BB_KEEP 12
#define BB_LAMBDA 13
#define BB_FLOOR 14
#define BB_TAPS 15
#define BB_ST_PX 2
#define BB_ST_PF 3
#define BB_ST_POW 4
#define BB_ST_W 5
/* FBLMS (sysid/adaptive.py) */
#define FB_HEADER 4
#define FB_DIVERGED_LEVEL 1e100

static const double TWO_PI = 6.283185307179586;

static int as_error_ok(const double *params, double error)
{
    return fabs(error) <= params[P_EMAX];
}

static void as_trip(double *state, const double *params, long lo, long hi)
{
    long i;
    double shrink = params[P_SHRINK];
    state[S_EVENTS] += 1.0;
    for (i = lo; i < hi; i++) {
        double w = state[i] * shrink;
        state[i] = (fabs(w) < INFINITY) ? w : 0.0;
    }
}

static int as_weights_bad(const double *state, const double *params, long lo, long hi)
{
    long i;
    double limit = params[P_WMAX];
    for (i = lo; i < hi; i++) {
        if (!(fabs(state[i]) <= limit)) {
            return 1;
        }
    }
    return 0;
}

static double as_clip(const double *params, double u)
{
    double limit = params[P_UMAX];
    if (!(fabs(u) < INFINITY)) {
        return 0.0;
    }
    if (u > limit) {
        return limit;
    }
    if (u < -limit) {
        return -limit;
    }
    return u;
}

/* design/controllers/fxlms.py: anti_windup (leak the weights while |u| > limit). */
static void anti_windup(double *state, const double *params, long lo, long hi, double u)
{
    double limit = params[P_UMAX], size = fabs(u);
    long i;
    if (size > limit && size < INFINITY) {
        double shrink = 1.0 - ANTI_WINDUP_GAIN * (size - limit) / size;
        for (i = lo; i < hi; i++) {
            state[i] *= shrink;
        }
    }
}

/* design/controllers/fxlms.py: _refresh (response at f, step and rotation of sub-controller m) */
static void refresh(double *state, const double *params, const double *taps, long t0, long m,
                    double f, long rb, long ob)
{
    double fs = params[P_FS];
    long n_taps = (long)params[NB_L];
    long s0 = NB_CH + 3 * (long)params[NB_M], k;
    double w = TWO_PI * f / fs;
    double cw = cos(w), sw = sin(w), ck = 1.0, sk = 0.0;
    double a = 0.0, b = 0.0, a0 = 0.0, b0 = 0.0, p_now, p_init, mu;
    for (k = 0; k < n_taps; k++) {
        double nc;
        a += taps[t0 + k] * ck;
        b -= taps[t0 + k] * sk;
        a0 += params[s0 + k] * ck;
        b0 -= params[s0 + k] * sk;
        nc = ck * cw - sk * sw;
        sk = sk * cw + ck * sw;
        ck = nc;
    }
    state[rb] = a;
    state[rb + 1] = b;
    p_now = a * a + b * b;
    p_init = a0 * a0 + b0 * b0;
    mu = params[NB_CH + 3 * m + 1];
    if (params[NB_NORM] != 0.0) {
        mu = mu / ((p_now > p_init ? p_now : p_init) + params[NB_FLOOR]);
    }
    state[rb + 2] = mu;
    state[rb + 3] = f;
    state[ob + 2] = cw;
    state[ob + 3] = sw;
    state[ob + 4] = f / fs;
}

/* design/controllers/fxlms.py: narrowband_step; current S_hat = taps[t0 .. t0+L-1]. */
static double narrowband_step(double *state, const double *params, const double *taps,
                              long t0, double version, double error, double frequency_hz,
                              int update)
{
    double fs = params[P_FS];
    long m_count = (long)params[NB_M];
    int harmonics = params[NB_MODE] != 0.0;
    double f0, nyquist = 0.5 * fs, y = 0.0;
    long w_base, r_base, o_base, m;
    int stale, resync;
    if (harmonics && frequency_hz > 0.0 && frequency_hz < INFINITY) {
        state[ST_F0] = frequency_hz;
    }
    f0 = state[ST_F0];
    w_base = ST_PH + m_count;
    r_base = ST_PH + 3 * m_count;
    o_base = ST_PH + 7 * m_count;
    stale = version != state[ST_VERSION];
    resync = fmod(state[S_COUNT], RESYNC_SAMPLES) == 0.0;
    for (m = 0; m < m_count; m++) {
        long pb = NB_CH + 3 * m;
        double f = harmonics ? params[pb] * f0 : params[pb];
        long rb = r_base + 4 * m, wi = w_base + 2 * m, ob = o_base + 5 * m;
        double phase, s, c, a, b, w_s, w_c, cd, sd;
        int fresh;
        if (!(f > 0.0 && f < nyquist)) {
            continue;
        }
        fresh = stale || f != state[rb + 3];
        if (fresh) {
            refresh(state, params, taps, t0, m, f, rb, ob);
        }
        phase = state[ST_PH + m];
        if (fresh || resync) {
            s = sin(TWO_PI * phase);
            c = cos(TWO_PI * phase);
        } else {
            s = state[ob];
            c = state[ob + 1];
        }
        a = state[rb];
        b = state[rb + 1];
        w_s = state[wi];
        w_c = state[wi + 1];
        if (update) {
            double g = state[rb + 2] * error, keep = params[pb + 2];
            w_s = keep * w_s - g * (a * s + b * c);
            w_c = keep * w_c - g * (a * c - b * s);
            state[wi] = w_s;
            state[wi + 1] = w_c;
        }
        y += w_s * s + w_c * c;
        cd = state[ob + 2];
        sd = state[ob + 3];
        state[ob] = s * cd + c * sd;
        state[ob + 1] = c * cd - s * sd;
        phase += state[ob + 4];
        if (phase >= 1.0) {
            phase -= 1.0;
        }
        state[ST_PH + m] = phase;
    }
    state[ST_VERSION] = version;
    return y;
}

static double fxlms_step(double *state, const double *params, double error,
                         double frequency_hz)
{
    long m_count = (long)params[NB_M];
    long lo = ST_PH + m_count, hi = ST_PH + 3 * m_count;
    int ok;
    double y;
    state[S_COUNT] += 1.0;
    ok = as_error_ok(params, error);
    if (!ok) {
        as_trip(state, params, lo, hi);
    }
    y = narrowband_step(state, params, params, NB_CH + 3 * m_count, 0.0, error, frequency_hz,
                        ok);
    if (as_weights_bad(state, params, lo, hi)) {
        as_trip(state, params, lo, hi);
        return 0.0;
    }
    anti_windup(state, params, lo, hi, y);
    return as_clip(params, y);
}

/* ------------------------------------------------------------------ FFT (radix 2) */
/* In-place complex FFT of n = 2^k points (re, im), sign -1 forward, +1 inverse (unscaled). */
static void as_fft(double *re, double *im, long n, int sign)
{
    long i, j, len;
    for (i = 1, j = 0; i < n; i++) {
        long bit = n >> 1;
        for (; j & bit; bit >>= 1) {
            j ^= bit;
        }
        j ^= bit;
        if (i < j) {
            double t = re[i];
            re[i] = re[j];
            re[j] = t;
            t = im[i];
            im[i] = im[j];
            im[j] = t;
        }
    }
    for (len = 2; len <= n; len <<= 1) {
        long half = len >> 1, start, k;
        for (k = 0; k < half; k++) {
            double angle = sign * TWO_PI * (double)k / (double)len;
            double wr = cos(angle), wi = sin(angle);
            for (start = 0; start < n; start += len) {
                long a = start + k, b = a + half;
                double tr = re[b] * wr - im[b] * wi;
                double ti = re[b] * wi + im[b] * wr;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
    }
}

/* irfft input: Hermitian extension of bins 0 .. n/2, imaginary parts of bins 0 and n/2 ignored */
static void as_hermitian(double *re, double *im, long n)
{
    long i, half = n / 2;
    im[0] = 0.0;
    im[half] = 0.0;
    for (i = 1; i < half; i++) {
        re[n - i] = re[i];
        im[n - i] = -im[i];
    }
}

/* sysid/adaptive.py: _fblms_adapt (block completed); work[0 .. 2n) holds FFT[x] (re, im),
 * work[2n .. 4n) is scratch. work: 4 * 2L doubles. */
static void fblms_adapt(double *st, const double *fp, double *work)
{
    long n_taps = (long)fp[0], n = 2 * n_taps, i, j;
    double mu0 = fp[1], beta = fp[2], c = fp[3], eps = fp[4];
    long w0 = FB_HEADER, x0 = w0 + n_taps, e0 = x0 + 2 * n_taps;
    long px0 = e0 + n_taps, pe0 = px0 + n_taps + 1;
    double *xr = work, *xi = work + n, *er = work + 2 * n, *ei = work + 3 * n;
    int first = st[1] == 0.0;
    for (i = 0; i < n; i++) {
        er[i] = i < n_taps ? 0.0 : st[e0 + i - n_taps];
        ei[i] = 0.0;
    }
    as_fft(er, ei, n, -1);
    for (i = 0; i <= n_taps; i++) {
        double px = xr[i] * xr[i] + xi[i] * xi[i];
        double pe = er[i] * er[i] + ei[i] * ei[i];
        double mu_i, a, b, gr, gi;
        if (first) {
            st[px0 + i] = px;
            st[pe0 + i] = pe;
        } else {
            st[px0 + i] = beta * st[px0 + i] + (1.0 - beta) * px;
            st[pe0 + i] = beta * st[pe0 + i] + (1.0 - beta) * pe;
        }
        mu_i = mu0 / (st[px0 + i] + c * st[pe0 + i] + eps);
        a = mu_i * xr[i];
        b = mu_i * (-xi[i]);
        gr = a * er[i] - b * ei[i];
        gi = a * ei[i] + b * er[i];
        er[i] = gr;
        ei[i] = gi;
    }
    as_hermitian(er, ei, n);
    as_fft(er, ei, n, 1);
    for (j = 0; j < n_taps; j++) {
        st[w0 + j] += er[j] / (double)n;
        st[x0 + j] = st[x0 + n_taps + j];
    }
    st[1] += 1.0;
}

/* FFT of the block's 2L inputs into work[0 .. 2n) (re, im). */
static void fblms_input_spectrum(const double *st, long n_taps, double *work)
{
    long n = 2 * n_taps, i, x0 = FB_HEADER + n_taps;
    for (i = 0; i < n; i++) {
        work[i] = st[x0 + i];
        work[n + i] = 0.0;
    }
    as_fft(work, work + n, n, -1);
}

static void fblms_shift(double *st, long n_taps)
{
    long j, x0 = FB_HEADER + n_taps;
    for (j = 0; j < n_taps; j++) {
        st[x0 + j] = st[x0 + n_taps + j];
    }
}

/* sysid/adaptive.py: _block_errors (four outputs at a time, each summed in order). */
static void block_errors(double *st, long n_taps)
{
    long w0 = FB_HEADER, x0 = w0 + n_taps, e0 = x0 + 2 * n_taps;
    long head = n_taps - n_taps % 4, j, k;
    for (j = 0; j < head; j += 4) {
        double y0 = 0.0, y1 = 0.0, y2 = 0.0, y3 = 0.0;
        long base = x0 + n_taps + j;
        for (k = 0; k < n_taps; k++) {
            double wk = st[w0 + k];
            long i = base - k;
            y0 += wk * st[i];
            y1 += wk * st[i + 1];
            y2 += wk * st[i + 2];
            y3 += wk * st[i + 3];
        }
        st[e0 + j] -= y0;
        st[e0 + j + 1] -= y1;
        st[e0 + j + 2] -= y2;
        st[e0 + j + 3] -= y3;
    }
    for (j = head; j < n_taps; j++) {
        double y = 0.0;
        for (k = 0; k < n_taps; k++) {
            y += st[w0 + k] * st[x0 + n_taps + j - k];
        }
        st[e0 + j] -= y;
    }
    for (j = 0; j < n_taps; j++) {
        if (!(fabs(st[e0 + j]) < FB_DIVERGED_LEVEL)) {
            st[2] = 1.0;
        }
    }
    st[3] = st[e0 + n_taps - 1];
}

/* sysid/adaptive.py: fblms_push_deferred (the block's model outputs at its end). */
static void fblms_push_deferred(double *st, const double *fp, double x, double d, double *work)
{
    long n_taps = (long)fp[0];
    long w0 = FB_HEADER, x0 = w0 + n_taps, e0 = x0 + 2 * n_taps;
    long pos = (long)st[0];
    st[x0 + n_taps + pos] = x;
    st[e0 + pos] = d;
    pos += 1;
    if (pos == n_taps) {
        pos = 0;
        if (st[2] == 0.0) {
            block_errors(st, n_taps);
        }
        if (st[2] == 0.0) {
            fblms_input_spectrum(st, n_taps, work);
            fblms_adapt(st, fp, work);
        } else {
            fblms_shift(st, n_taps);
        }
    }
    st[0] = (double)pos;
}

/* design/noise.py: next_uniform (xorshift64*). */
static double as_next_uniform(double *state, long i)
{
    uint64_t s = ((uint64_t)state[i] << 32) | (uint64_t)state[i + 1];
    uint64_t r;
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    state[i] = (double)(s >> 32);
    state[i + 1] = (double)(s & UINT64_C(0xFFFFFFFF));
    r = s * UINT64_C(0x2545F4914F6CDD1D);
    return (double)(r >> 11) * (1.0 / 9007199254740992.0);
}

static double online_step(double *state, const double *params, double error,
                          double frequency_hz, double *work)
{
    long m_count = (long)params[NB_M], n_taps = (long)params[NB_L];
    long t_init = NB_CH + 3 * m_count;
    long x_off = t_init + n_taps;
    long y_off = ST_PH + 12 * m_count;
    long lo = ST_PH + m_count, hi = ST_PH + 3 * m_count;
    long f_state = y_off + 4, taps0, k;
    int ok, bad;
    double v, d, y, version;
    state[S_COUNT] += 1.0;
    ok = as_error_ok(params, error);
    if (!ok) {
        as_trip(state, params, lo, hi);
    }
    v = params[x_off] * (2.0 * as_next_uniform(state, y_off) - 1.0);
    state[y_off + 2] = v;
    d = ok ? error : 0.0;
    fblms_push_deferred(state + f_state, params + x_off + 4, v, d, work);
    taps0 = f_state + FB_HEADER;
    bad = state[f_state + 2] != 0.0;
    if (state[f_state + 1] != state[ST_VERSION]) {
        for (k = 0; k < n_taps; k++) {
            if (!(fabs(state[taps0 + k]) < INFINITY)) {
                bad = 1;
            }
        }
    }
    if (bad) {
        state[S_EVENTS] += 1.0;
        for (k = 0; k < n_taps; k++) {
            state[taps0 + k] = params[t_init + k];
        }
        state[f_state + 2] = 0.0;
    }
    version = state[f_state + 1];
    if (bad) {
        version = -1.0 - state[S_EVENTS];
    }
    y = narrowband_step(state, params, state, taps0, version, error, frequency_hz, ok);
    if (as_weights_bad(state, params, lo, hi)) {
        as_trip(state, params, lo, hi);
        return as_clip(params, v);
    }
    anti_windup(state, params, lo, hi, y + v);
    return as_clip(params, y + v);
}

/* design/controllers/weighting.py: sos_step (transposed direct form II, section by section). */
static double sos_step(const double *params, long p0, double *state, long s0, double x)
{
    long i, count = (long)params[p0];
    double y = x;
    for (i = 0; i < count; i++) {
        long p = p0 + 1 + 5 * i, s = s0 + 2 * i;
        double u = y;
        y = params[p] * u + state[s];
        state[s] = params[p + 1] * u - params[p + 3] * y + state[s + 1];
        state[s + 1] = params[p + 2] * u - params[p + 4] * y;
    }
    return y;
}

/* design/controllers/broadband.py: broadband_kernel (with its comfort weighting). */
static double broadband_step(double *state, const double *params, double error,
                             double reference)
{
    long lw = (long)params[BB_LW], ls = (long)params[BB_LS];
    long nx = lw > ls ? lw : ls;
    long x_ring = BB_ST_W + lw, f_ring = x_ring + nx;
    long w0 = BB_TAPS + ls;
    long e_delays = f_ring + lw;
    long f_delays = e_delays + 2 * (long)params[w0];
    long k, j, px, pf;
    int ok;
    double x, xf = 0.0, lam, y = 0.0;
    state[S_COUNT] += 1.0;
    if (fabs(reference) < INFINITY) {
        x = reference;
        ok = as_error_ok(params, error);
    } else {
        x = 0.0;
        ok = 0;
    }
    if (!ok) {
        as_trip(state, params, BB_ST_W, BB_ST_W + lw);
    }
    px = (long)state[BB_ST_PX] + 1;
    if (px >= nx) {
        px = 0;
    }
    state[BB_ST_PX] = (double)px;
    state[x_ring + px] = x;
    j = px;
    for (k = 0; k < ls; k++) {
        xf += params[BB_TAPS + k] * state[x_ring + j];
        j -= 1;
        if (j < 0) {
            j = nx - 1;
        }
    }
    xf = sos_step(params, w0, state, f_delays, xf);
    pf = (long)state[BB_ST_PF] + 1;
    if (pf >= lw) {
        pf = 0;
    }
    state[BB_ST_PF] = (double)pf;
    state[f_ring + pf] = xf;
    lam = params[BB_LAMBDA];
    state[BB_ST_POW] = lam * state[BB_ST_POW] + (1.0 - lam) * xf * xf;
    if (ok) {
        double mu = params[BB_MU], g, keep = params[BB_KEEP];
        if (params[BB_NORM] != 0.0) {
            mu = mu / ((double)lw * state[BB_ST_POW] + params[BB_FLOOR]);
        }
        g = mu * sos_step(params, w0, state, e_delays, error);
        j = pf;
        for (k = 0; k < lw; k++) {
            state[BB_ST_W + k] = keep * state[BB_ST_W + k] - g * state[f_ring + j];
            j -= 1;
            if (j < 0) {
                j = lw - 1;
            }
        }
    }
    j = px;
    for (k = 0; k < lw; k++) {
        y += state[BB_ST_W + k] * state[x_ring + j];
        j -= 1;
        if (j < 0) {
            j = nx - 1;
        }
    }
    if (as_weights_bad(state, params, BB_ST_W, BB_ST_W + lw)) {
        as_trip(state, params, BB_ST_W, BB_ST_W + lw);
        return 0.0;
    }
    return as_clip(params, y);
}

/* ---------------------------------------------------------------- multichannel kinds
 * fxlms-mc and fxlms-mc-online: design/controllers/fxlms_mc_kernel.py, online_mc.py and the
 * multi-input FBLMS of sysid/adaptive_multi.py */
#define P_NERR 8
#define P_NCMD 9
#define MC_M 10
#define MC_L 11
#define MC_MODE 12
#define MC_RULE 13
#define MC_REG 14
#define MC_FLOOR 15
#define MC_CH 18
#define MC_ST_W 4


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
    long b0 = MC_ST_W + 2 * m_count * n_cmd, sc = b0 + m_count * block, m, i, j;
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
            long wi = MC_ST_W + 2 * (m * n_cmd + j);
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
                long wi = MC_ST_W + 2 * (m * n_cmd + j);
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
    long lo = MC_ST_W, hi = MC_ST_W + 2 * m_count * n_cmd;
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
    long y_off = MC_ST_W + 2 * m_count * n_cmd + m_count * (8 + 2 * p) + 6 * p + 2 * n_cmd * n_cmd;
    long lo = MC_ST_W, hi = MC_ST_W + 2 * m_count * n_cmd;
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

/* fxlms-broadband-mc: design/controllers/broadband_mc.py */
#define BM_NREF 10
#define BM_LW 11
#define BM_LS 12
#define BM_NORM 13
#define BM_MU 14
#define BM_KEEP 15
#define BM_LAMBDA 16
#define BM_FLOOR 17
#define BM_TAPS 18
#define BM_ST_PX 2
#define BM_ST_PF 3
#define BM_ST_POW 4
#define BM_ST_W 5

/* broadband_mc.py: _update */
static void broadband_mc_update(double *state, const double *params, const double *errors, long n_err,
                   long n_cmd, long n_ref, long lw, long f_ring, long pf)
{
    double mu = params[BM_MU], keep = params[BM_KEEP];
    long j, r, k, i;
    if (params[BM_NORM] != 0.0) {
        mu = mu / (lw * state[BM_ST_POW] + params[BM_FLOOR]);
    }
    for (j = 0; j < n_cmd; j++) {
        for (r = 0; r < n_ref; r++) {
            long w0 = BM_ST_W + (j * n_ref + r) * lw, m = pf;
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
static void broadband_mc_step(double *state, const double *params, const double *errors,
                          const double *reference, double *commands_out)
{
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD];
    long n_ref = (long)params[BM_NREF], lw = (long)params[BM_LW], ls = (long)params[BM_LS];
    long nx = lw > ls ? lw : ls, x_ring = BM_ST_W + n_cmd * n_ref * lw, f_ring = x_ring + n_ref * nx;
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
    px = (long)state[BM_ST_PX] + 1;
    if (px >= nx) {
        px = 0;
    }
    state[BM_ST_PX] = (double)px;
    for (r = 0; r < n_ref; r++) {
        double x = reference[r];
        if (!(fabs(x) < INFINITY)) {
            x = 0.0;
            ok = 0;
        }
        state[x_ring + r * nx + px] = x;
    }
    if (!ok) {
        as_trip(state, params, BM_ST_W, x_ring);
    }
    pf = (long)state[BM_ST_PF] + 1;
    if (pf >= lw) {
        pf = 0;
    }
    state[BM_ST_PF] = (double)pf;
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
    state[BM_ST_POW] = lam * state[BM_ST_POW] + (1.0 - lam) * power;
    if (ok) {
        broadband_mc_update(state, params, errors, n_err, n_cmd, n_ref, lw, f_ring, pf);
    }
    for (j = 0; j < n_cmd; j++) {
        double y = 0.0;
        for (r = 0; r < n_ref; r++) {
            long w0 = BM_ST_W + (j * n_ref + r) * lw;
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
    if (as_weights_bad(state, params, BM_ST_W, x_ring)) {
        as_trip(state, params, BM_ST_W, x_ring);
        for (j = 0; j < n_cmd; j++) {
            commands_out[j] = 0.0;
        }
        return;
    }
    for (j = 0; j < n_cmd; j++) {
        commands_out[j] = as_clip(params, commands_out[j]);
    }
}

/* lqg-mc: design/controllers/lqg_mc.py */
#define LM_N 10
#define LM_A 11
#define LM_ST_XP 2

static void lqg_mc_step(double *state, const double *params, const double *errors,
                    double *commands_out)
{
    long n_err = (long)params[P_NERR], n_cmd = (long)params[P_NCMD], n = (long)params[LM_N];
    long b0 = LM_A + n * n, c0 = b0 + n * n_cmd, m0 = c0 + n_err * n, k0 = m0 + n * n_err;
    long xp = LM_ST_XP, xf = LM_ST_XP + n, i, j, q, r;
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
        long row = LM_A + i * n;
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

/* ------------------------------------------------------------------------ lqg and ffpi */
/* lqg (design/controllers/lqg.py: lqg_sample) */
#define L1_N 8
#define L1_A 9
#define L1_ST_XP 2

static double lqg_step(double *state, const double *params, double error)
{
    long n = (long)params[L1_N];
    long a0 = L1_A, b0 = a0 + n * n, c0 = b0 + n, m0 = c0 + n, k0 = m0 + n;
    long xp = L1_ST_XP, xf = L1_ST_XP + n, i, j;
    double innovation = 0.0, u = 0.0;
    int ok;
    state[S_COUNT] += 1.0;
    ok = as_error_ok(params, error);
    if (!ok) {
        as_trip(state, params, xp, xp + n);
    }
    if (ok) {
        innovation = error;
        for (i = 0; i < n; i++) {
            innovation -= params[c0 + i] * state[xp + i];
        }
    }
    for (i = 0; i < n; i++) {
        state[xf + i] = state[xp + i] + params[m0 + i] * innovation;
        u -= params[k0 + i] * state[xf + i];
    }
    u = as_clip(params, u);
    for (i = 0; i < n; i++) {
        double acc = params[b0 + i] * u;
        long row = a0 + i * n;
        for (j = 0; j < n; j++) {
            acc += params[row + j] * state[xf + j];
        }
        state[xp + i] = acc;
    }
    if (as_weights_bad(state, params, xp, xp + n)) {
        as_trip(state, params, xp, xf + n);
        return 0.0;
    }
    return u;
}

/* ffpi (design/controllers/ffpi.py: ffpi_sample, common.py: reference_inputs) */
#define FF_K 8
#define FF_TZ 9
#define FF_TP 10
#define FF_KP 11
#define FF_KI 12
#define FF_ST_XPREV 2
#define FF_ST_YFF 3
#define FF_ST_INT 4

static double ffpi_step(double *state, const double *params, double error, double reference)
{
    double x = 0.0, y_ff, e, integral, u;
    int ok = 0;
    state[S_COUNT] += 1.0;
    if (fabs(reference) < INFINITY) {
        x = reference;
        ok = as_error_ok(params, error);
    }
    if (!ok) {
        as_trip(state, params, FF_ST_XPREV, FF_ST_INT + 1);
    }
    y_ff = params[FF_TP] * state[FF_ST_YFF]
           + params[FF_K] * (x - params[FF_TZ] * state[FF_ST_XPREV]);
    state[FF_ST_XPREV] = x;
    state[FF_ST_YFF] = y_ff;
    e = ok ? error : 0.0;
    integral = state[FF_ST_INT] + e;
    u = y_ff - (params[FF_KP] * e + params[FF_KI] * integral);
    if (fabs(u) > params[P_UMAX] && fabs(integral) > fabs(state[FF_ST_INT])) {
        integral = state[FF_ST_INT];
        u = y_ff - (params[FF_KP] * e + params[FF_KI] * integral);
    }
    state[FF_ST_INT] = integral;
    if (as_weights_bad(state, params, FF_ST_XPREV, FF_ST_INT + 1)) {
        as_trip(state, params, FF_ST_XPREV, FF_ST_INT + 1);
        return 0.0;
    }
    return as_clip(params, u);
}

/* ------------------------------------------------------------------------ the interface */
size_t as_work_length(const double *params)
{
    long kind = (long)params[P_KIND];
    if (kind == AS_KIND_FXLMS_ONLINE) {
        return (size_t)(8.0 * params[NB_L]);
    }
    if (kind == AS_KIND_FXLMS_MC_ONLINE) {
        return (size_t)((2.0 * params[P_NCMD] + 4.0) * 2.0 * params[MC_L]);
    }
    return 1;
}

void as_reset(double *state, const double *state_init, size_t state_len)
{
    size_t i;
    for (i = 0; i < state_len; i++) {
        state[i] = state_init[i];
    }
}

void as_step_array(double *state, const double *params, const double *errors,
                   const double *reference, double frequency_hz, double *commands_out,
                   double *work)
{
    long kind = (long)params[P_KIND];
    /* a single-channel kind that reads a reference takes its first channel (NaN: none) */
    double first_reference = reference != NULL ? reference[0] : NAN;
    switch (kind) {
    case AS_KIND_FXLMS:
        commands_out[0] = fxlms_step(state, params, errors[0], frequency_hz);
        return;
    case AS_KIND_FXLMS_ONLINE:
        commands_out[0] = online_step(state, params, errors[0], frequency_hz, work);
        return;
    case AS_KIND_FXLMS_BROADBAND:
        commands_out[0] = broadband_step(state, params, errors[0], first_reference);
        return;
    case AS_KIND_LQG:
        commands_out[0] = lqg_step(state, params, errors[0]);
        return;
    case AS_KIND_FFPI:
        commands_out[0] = ffpi_step(state, params, errors[0], first_reference);
        return;
    case AS_KIND_FXLMS_MC:
        fxlms_mc_step(state, params, errors, frequency_hz, commands_out);
        return;
    case AS_KIND_FXLMS_MC_ONLINE:
        online_mc_step(state, params, errors, frequency_hz, commands_out, work);
        return;
    case AS_KIND_FXLMS_BROADBAND_MC:
        broadband_mc_step(state, params, errors, reference, commands_out);
        return;
    case AS_KIND_LQG_MC:
        lqg_mc_step(state, params, errors, commands_out);
        return;
    default:
        state[S_EVENTS] += 1.0;
    }
}

double as_step(double *state, const double *params, double error, double reference,
               double frequency_hz, double *work)
{
    double command = 0.0;
    as_step_array(state, params, &error, &reference, frequency_hz, &command, work);
    return command;
}

double as_watchdog_events(const double *state)
{
    return state[S_EVENTS];
}
