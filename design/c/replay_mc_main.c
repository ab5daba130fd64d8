/* Replay a recorded run through the C runtime (any kind, the array interface): reads lines of
 * AS_N_ERR errors, AS_N_REF references and the measured frequency (C99 hex floats or nan),
 * writes the AS_N_CMD commands of each sample on one line (hex floats) to stdout and the
 * watchdog count to stderr. Build with the exported header as controller.h:
 *   gcc -std=c99 -Wall -Wextra -Werror -O2 -I. -I<dir of controller.h> replay_mc_main.c
 *       activeseat_runtime.c -lm */
#include <stdio.h>
#include <stdlib.h>

#include "activeseat_runtime.h"
#include "controller.h"

static double state[AS_STATE_LEN];
static double work[8 * AS_PARAMS_LEN];

int main(void)
{
    char line[4096];
    double errors[AS_N_ERR], references[AS_N_REF + 1], commands[AS_N_CMD];
    if (as_work_length(AS_PARAMS) > sizeof work / sizeof work[0]) {
        return 3;
    }
    as_reset(state, AS_STATE_INIT, AS_STATE_LEN);
    while (fgets(line, sizeof line, stdin)) {
        char *end = line;
        double f;
        int i;
        for (i = 0; i < AS_N_ERR; i++) {
            errors[i] = strtod(end, &end);
        }
        for (i = 0; i < AS_N_REF; i++) {
            references[i] = strtod(end, &end);
        }
        f = strtod(end, &end);
        as_step_array(state, AS_PARAMS, errors, references, f, commands, work);
        for (i = 0; i < AS_N_CMD; i++) {
            printf(i + 1 < AS_N_CMD ? "%a " : "%a\n", commands[i]);
        }
    }
    fprintf(stderr, "%.0f\n", as_watchdog_events(state));
    return 0;
}
