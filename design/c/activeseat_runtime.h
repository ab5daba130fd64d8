/* activeseat reference runtime (C99): narrow-band FXLMS, FXLMS with on-line FBLMS
 * secondary path modelling and broadband FXLMS (with its comfort weighting), running the flat
 * params/state arrays exported by `activeseat export CONTROLLER.json --format c-header`
 * (AS_PARAMS, AS_STATE_INIT).
 *
 * The layouts are those of design/controllers/common.py, fxlms.py, online.py, broadband.py,
 * weighting.py and sysid/adaptive.py; the order of every floating-point operation follows the
 * numba kernels so that the commands agree to rounding. No allocation: the caller owns state
 * and work space.
 */
#ifndef ACTIVESEAT_RUNTIME_H
#define ACTIVESEAT_RUNTIME_H

#include <stddef.h>

/* Number of doubles of work space as_step needs for these params (FFT buffers of FBLMS). */
size_t as_work_length(const double *params);

/* Copy the initial state (AS_STATE_INIT) into state: the runtime's reset. */
void as_reset(double *state, const double *state_init, size_t state_len);

/* One sample: error (error sensor), reference (NaN if none), frequency_hz (measured
 * fundamental, NaN if none). Returns the limited command. Returns 0 and counts a watchdog
 * event for a controller kind this runtime does not implement. */
double as_step(double *state, const double *params, double error, double reference,
               double frequency_hz, double *work);

/* Multichannel kinds (fxlms-mc, fxlms-mc-online, fxlms-broadband-mc, lqg-mc;
 * activeseat_runtime_mc.c, activeseat_runtime_mc_broadband.c and activeseat_runtime_mc_lqg.c): the channel counts are params[8] (errors) and
 * params[9] (commands), AS_N_ERR, AS_N_CMD and AS_N_REF (references) in the exported header. Doubles of work space as_step_multichannel needs for these params. */
size_t as_work_length_multichannel(const double *params);

/* One multichannel sample: errors (n_err), reference (n_ref; may be NULL when n_ref is 0),
 * frequency_hz (measured fundamental, NaN if none); commands_out (n_cmd) receives the limited
 * commands. A kind this runtime does not implement counts a watchdog event and leaves
 * commands_out as it was. */
void as_step_multichannel(double *state, const double *params, const double *errors,
                          const double *reference, double frequency_hz, double *commands_out,
                          double *work);

/* Watchdog events since the last reset. */
double as_watchdog_events(const double *state);

#endif /* ACTIVESEAT_RUNTIME_H */
