/* activeseat reference runtime (C99): every controller kind of design/controllers (codes in
 * activeseat_kinds.h, generated from the registry) in one source, activeseat_runtime.c,
 * running the flat params/state arrays exported by
 * `activeseat export CONTROLLER.json --format c-header` (AS_PARAMS, AS_STATE_INIT).
 *
 * The layouts are those of design/controllers/common.py, the kinds' modules, weighting.py,
 * sysid/adaptive.py and sysid/adaptive_multi.py; the order of every floating-point operation
 * follows the numba kernels so that the commands agree to rounding. No allocation: the caller
 * owns state and work space.
 *
 * One interface for every kind, as in Python: errors (n_err) in, commands (n_cmd) out; a
 * single-channel kind is the (1, 1) case. The exported header gives AS_N_ERR, AS_N_CMD and
 * AS_N_REF (references the kind reads) for every kind.
 */
#ifndef ACTIVESEAT_RUNTIME_H
#define ACTIVESEAT_RUNTIME_H

#include <stddef.h>

/* Number of doubles of work space as_step_array needs for these params (FFT buffers of the
 * on-line FBLMS kinds). */
size_t as_work_length(const double *params);

/* Copy the initial state (AS_STATE_INIT) into state: the runtime's reset. */
void as_reset(double *state, const double *state_init, size_t state_len);

/* One sample of any kind: errors (AS_N_ERR), reference (AS_N_REF; may be NULL when it is 0),
 * frequency_hz (measured fundamental, NaN if none); commands_out (AS_N_CMD) receives the
 * limited commands. A kind this runtime does not implement counts a watchdog event and
 * leaves commands_out as it was. */
void as_step_array(double *state, const double *params, const double *errors,
                   const double *reference, double frequency_hz, double *commands_out,
                   double *work);

/* The (1, 1) case of as_step_array: error (error sensor), reference (NaN if none),
 * frequency_hz (NaN if none); returns the limited command (0 for a kind not implemented). */
double as_step(double *state, const double *params, double error, double reference,
               double frequency_hz, double *work);

/* Watchdog events since the last reset. */
double as_watchdog_events(const double *state);

#endif /* ACTIVESEAT_RUNTIME_H */
