/* Helpers shared by the single-channel (activeseat_runtime.c) and the multichannel
 * (activeseat_runtime_mc.c) parts of the runtime; not part of its interface. */
#ifndef ACTIVESEAT_INTERNAL_H
#define ACTIVESEAT_INTERNAL_H

/* design/controllers/common.py: error_ok, trip, weights_bad, clip */
int as_error_ok(const double *params, double error);
void as_trip(double *state, const double *params, long lo, long hi);
int as_weights_bad(const double *state, const double *params, long lo, long hi);
double as_clip(const double *params, double u);
/* In-place complex FFT of n = 2^k points, sign -1 forward, +1 inverse (unscaled). */
void as_fft(double *re, double *im, long n, int sign);
/* Hermitian extension of bins 0 .. n/2 (the input of an inverse real FFT). */
void as_hermitian(double *re, double *im, long n);
/* design/noise.py: next_uniform (xorshift64*). */
double as_next_uniform(double *state, long i);

/* activeseat_runtime_mc_broadband.c: one sample of fxlms-broadband-mc (code 13). */
void as_broadband_mc_step(double *state, const double *params, const double *errors,
                          const double *reference, double *commands_out);

/* activeseat_runtime_mc_lqg.c: one sample of lqg-mc (code 14). */
void as_lqg_mc_step(double *state, const double *params, const double *errors,
                    double *commands_out);

#endif /* ACTIVESEAT_INTERNAL_H */
