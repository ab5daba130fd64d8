/* activeseat reference runtime (C99): see activeseat_runtime.h. */
#include "activeseat_runtime.h"
#include "activeseat_internal.h"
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

int as_error_ok(const double *params, double error)
{
    return fabs(error) <= params[P_EMAX];
}

void as_trip(double *state, const double *params, long lo, long hi)
{
    long i;
    double shrink = params[P_SHRINK];
    state[S_EVENTS] += 1.0;
    for (i = lo; i < hi; i++) {
        double w = state[i] * shrink;
        state[i] = (fabs(w) < INFINITY) ? w : 0.0;
    }
}

int as_weights_bad(const double *state, const double *params, long lo, long hi)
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

double as_clip(const double *params, double u)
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
void as_fft(double *re, double *im, long n, int sign)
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
void as_hermitian(double *re, double *im, long n)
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
double as_next_uniform(double *state, long i)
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

size_t as_work_length(const double *params)
{
    if ((long)params[P_KIND] == AS_KIND_FXLMS_ONLINE) {
        return (size_t)(8.0 * params[NB_L]);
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

double as_step(double *state, const double *params, double error, double reference,
               double frequency_hz, double *work)
{
    long kind = (long)params[P_KIND];
    if (kind == AS_KIND_FXLMS) {
        return fxlms_step(state, params, error, frequency_hz);
    }
    if (kind == AS_KIND_FXLMS_ONLINE) {
        return online_step(state, params, error, frequency_hz, work);
    }
    if (kind == AS_KIND_FXLMS_BROADBAND) {
        return broadband_step(state, params, error, reference);
    }
    state[S_EVENTS] += 1.0;
    return 0.0;
}

double as_watchdog_events(const double *state)
{
    return state[S_EVENTS];
}
